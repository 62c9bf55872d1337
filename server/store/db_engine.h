/* db_engine: what db.c (the dispatch of db.h) and the two drivers (db_sqlite.c, db_pg.c)
 * share. Not for the store's logic, which sees only db.h.
 *
 * A driver's connection is a struct that begins with `struct srv_db` (its ops and the
 * common fields below), and its statement one that begins with `struct srv_stmt` (the
 * connection it belongs to). db.c turns every db.h call into a call through db->ops, so
 * each driver file is self-contained: it defines its ops table and its open function, and
 * nothing else is exported. srv_db_open picks the driver by the text: "postgresql://" or
 * "postgres://" -> srv_db_pg_open_ (only when built with libpq: DT_HAVE_PG), another
 * "scheme://" -> refused, anything else -> srv_db_sqlite_open_ (a file path).
 *
 * Contracts beyond db.h, for both drivers:
 * - open: err gets a full sentence naming the database (srv_db_where form: no password)
 *   and why; the returned connection has ops, kind and where filled.
 * - errmsg/failure describe the last failed call on the connection; a successful call
 *   need not clear them (the store reads them only right after a failure).
 * - step: the first step of a statement (after prepare or reset) runs it; SRV_DB_DONE
 *   after the last row; SRV_DB_ERR sets the connection's failure.
 * - column getters on a NULL value: 0, 0.0, NULL text, NULL blob with *n = 0. */
#ifndef SRV_DB_ENGINE_H
#define SRV_DB_ENGINE_H
#include "db.h"

struct srv_db_ops {
    void (*close)(srv_db *db);
    int (*exec)(srv_db *db, const char *sql);
    int (*begin)(srv_db *db);
    int (*commit)(srv_db *db);
    void (*rollback)(srv_db *db);
    srv_stmt *(*prepare)(srv_db *db, const char *sql);
    void (*stmt_free)(srv_stmt *s);
    void (*stmt_reset)(srv_stmt *s);
    void (*bind_text)(srv_stmt *s, int i, const char *t); /* t NULL: bind NULL */
    void (*bind_int)(srv_stmt *s, int i, long long v);
    void (*bind_double)(srv_stmt *s, int i, double v);
    void (*bind_blob)(srv_stmt *s, int i, const void *p, size_t n);
    void (*bind_null)(srv_stmt *s, int i);
    int (*step)(srv_stmt *s);
    long long (*changes)(srv_stmt *s);
    int (*is_null)(srv_stmt *s, int i);
    long long (*col_int)(srv_stmt *s, int i);
    double (*col_double)(srv_stmt *s, int i);
    const char *(*col_text)(srv_stmt *s, int i);
    const void *(*col_blob)(srv_stmt *s, int i, size_t *n);
    const char *(*errmsg)(srv_db *db);
    int (*failure)(srv_db *db);
    int (*alive)(srv_db *db);
    const char *(*now_ms)(const srv_db *db);
    int (*migrate)(srv_db *db, const srv_db_migration *files, int n, char *err, size_t errlen);
    long long (*bytes)(srv_db *db);
};

struct srv_db {
    const struct srv_db_ops *ops;
    int kind;        /* SRV_DB_SQLITE or SRV_DB_PG */
    char where[512]; /* the path, or the URL without its password */
};

struct srv_stmt {
    srv_db *db;
};

/* The drivers' open functions (db_sqlite.c, db_pg.c): NULL with err filled on failure. */
srv_db *srv_db_sqlite_open_(const char *path, char *err, size_t errlen);
srv_db *srv_db_pg_open_(const char *url, char *err, size_t errlen);

/* url without the password of its userinfo ("postgresql://u:secret@h/db" ->
 * "postgresql://u@h/db") and without a password=... query parameter, into out. */
void srv_db_url_redact_(const char *url, char *out, size_t len);
#endif
