/* pq_lazy: the libpq entry points db_pg.c uses, loaded on the first PostgreSQL connection.
 *
 * Why: libpq pulls in OpenSSL, Kerberos/GSSAPI, LDAP and SASL; linked directly, the dynamic
 * loader maps and relocates them at every start of every drivetrain command (~13.6 ms of CPU
 * here, three times an empty process), though only `serve --db postgresql://...` talks to
 * PostgreSQL. So dtstore does not link libpq, only uses its header: the definitions below
 * stand in for its functions and forward to the real ones, which are resolved all at once
 * (util/dl.c: dlopen of DT_PQ_SONAME, from CMake, then dlsym of each) on the first
 * srv_pq_load, under pthread_once, as render/gl_lazy.c does for OSMesa. The prototypes are the
 * header's own, so the compiler checks every signature.
 *
 * srv_db_pg_open_ calls srv_pq_load before anything else and fails the open with its reason
 * (the soname and dlerror()), so `serve` exits 1 saying so, as for an unreachable server;
 * every other entry point needs a connection, so none is reached without the library (they
 * would return 0/NULL if one were). */
#include "pq_lazy.h"
#include "dl.h"
#include <libpq-fe.h>
#include <pthread.h>
#include <stdio.h>

#ifndef DT_PQ_SONAME
#define DT_PQ_SONAME "libpq.so.5"
#endif

/* X(return type, name, parameter list, argument list) for every function returning a value,
 * V(name, parameter list, argument list) for those returning void: every one db_pg.c calls.
 * (A function missing here is an undefined symbol at link time, never a silent failure.) */
#define PQ_FUNCS(X, V)                                                                             \
    V(PQclear, (PGresult * res), (res))                                                            \
    X(char *, PQcmdTuples, (PGresult * res), (res))                                                \
    X(PGconn *, PQconnectdbParams,                                                                 \
      (const char *const *keywords, const char *const *values, int expand_dbname),                 \
      (keywords, values, expand_dbname))                                                           \
    V(PQconninfoFree, (PQconninfoOption * connOptions), (connOptions))                             \
    X(PQconninfoOption *, PQconninfoParse, (const char *conninfo, char **errmsg),                  \
      (conninfo, errmsg))                                                                          \
    X(char *, PQdb, (const PGconn *conn), (conn))                                                  \
    X(char *, PQerrorMessage, (const PGconn *conn), (conn))                                        \
    X(PGresult *, PQexec, (PGconn * conn, const char *query), (conn, query))                       \
    X(PGresult *, PQexecParams,                                                                    \
      (PGconn * conn, const char *command, int nParams, const Oid *paramTypes,                     \
       const char *const *paramValues, const int *paramLengths, const int *paramFormats,           \
       int resultFormat),                                                                          \
      (conn, command, nParams, paramTypes, paramValues, paramLengths, paramFormats, resultFormat)) \
    V(PQfinish, (PGconn * conn), (conn))                                                           \
    X(char *, PQfname, (const PGresult *res, int field_num), (res, field_num))                     \
    V(PQfreemem, (void *ptr), (ptr))                                                               \
    X(Oid, PQftype, (const PGresult *res, int field_num), (res, field_num))                        \
    X(int, PQgetisnull, (const PGresult *res, int tup_num, int field_num),                         \
      (res, tup_num, field_num))                                                                   \
    X(int, PQgetlength, (const PGresult *res, int tup_num, int field_num),                         \
      (res, tup_num, field_num))                                                                   \
    X(char *, PQgetvalue, (const PGresult *res, int tup_num, int field_num),                       \
      (res, tup_num, field_num))                                                                   \
    X(char *, PQhost, (const PGconn *conn), (conn))                                                \
    X(int, PQnfields, (const PGresult *res), (res))                                                \
    X(int, PQntuples, (const PGresult *res), (res))                                                \
    X(char *, PQport, (const PGconn *conn), (conn))                                                \
    V(PQreset, (PGconn * conn), (conn))                                                            \
    X(char *, PQresultErrorField, (const PGresult *res, int fieldcode), (res, fieldcode))          \
    X(char *, PQresultErrorMessage, (const PGresult *res), (res))                                  \
    X(ExecStatusType, PQresultStatus, (const PGresult *res), (res))                                \
    X(PQnoticeProcessor, PQsetNoticeProcessor, (PGconn * conn, PQnoticeProcessor proc, void *arg), \
      (conn, proc, arg))                                                                           \
    X(ConnStatusType, PQstatus, (const PGconn *conn), (conn))                                      \
    X(PGTransactionStatusType, PQtransactionStatus, (const PGconn *conn), (conn))

#define DECLARE_PTR(ret, name, params, args) ret(*name) params;
#define DECLARE_VPTR(name, params, args) void(*name) params;
static struct { PQ_FUNCS(DECLARE_PTR, DECLARE_VPTR) } fn;
static int loaded;    /* every symbol resolved (set once, under pthread_once) */
static char why[512]; /* else the reason */
static pthread_once_t once = PTHREAD_ONCE_INIT;

static void load(void) {
#define NAME_X(ret, name, params, args) #name,
#define NAME_V(name, params, args) #name,
    static const char *const names[] = {PQ_FUNCS(NAME_X, NAME_V)};
#define SLOT_X(ret, name, params, args) (void **)&fn.name,
#define SLOT_V(name, params, args) (void **)&fn.name,
    void **const slots[] = {PQ_FUNCS(SLOT_X, SLOT_V)};
    loaded = !srv_dl_load(DT_PQ_SONAME, "libpq", ", needed for PostgreSQL", names, slots,
                          sizeof names / sizeof names[0], why, sizeof why);
}

SRV_DL_LOAD_FN(srv_pq_load)

PQ_FUNCS(SRV_DL_FORWARD_X, SRV_DL_FORWARD_V)
