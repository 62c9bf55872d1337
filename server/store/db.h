/* db: the seam between the store's logic (store_pool.c, store_jobs.c, store_results.c,
 * store_codec.c, store_studies.c, store_nodes.c) and its two engines, SQLite (db_sqlite.c) and
 * PostgreSQL through libpq (db_pg.c).
 *
 * The store writes its SQL once, in the subset both engines speak (ON CONFLICT, RETURNING,
 * CTEs, coalesce, CAST(... AS BIGINT)), with `?` or `?N` placeholders; db_pg.c rewrites them
 * to `$N`. What differs between the engines stays here: connecting, transactions (SQLite:
 * BEGIN IMMEDIATE; PostgreSQL: BEGIN), binding and reading values, the clock (srv_db_now_ms:
 * the database's, so that leases of several machines are judged by one clock), classifying
 * failures (no space, connection lost, a conflict worth retrying), and the migrations'
 * bookkeeping (PRAGMA user_version / a schema_version table under pg_advisory_lock).
 *
 * One srv_db is one connection, used by one thread at a time (the store pools them). A
 * statement is prepared, bound (1-based), stepped row by row, and freed; srv_stmt_reset
 * re-runs it with new bindings (loops of inserts). Column values are valid until the next
 * step, reset or free of their statement. */
#ifndef SRV_DB_H
#define SRV_DB_H
#include <stddef.h>

typedef struct srv_db srv_db;
typedef struct srv_stmt srv_stmt;

enum { SRV_DB_SQLITE = 1, SRV_DB_PG = 2 };
/* srv_stmt_step results */
enum { SRV_DB_DONE = 0, SRV_DB_ROW = 1, SRV_DB_ERR = -1 };
/* Why the last call on a connection failed (srv_db_failure). */
enum {
    SRV_DB_FAIL_NONE = 0,
    SRV_DB_FAIL_OTHER,  /* a bug or a constraint: log it, do not retry */
    SRV_DB_FAIL_FULL,   /* no space: SQLITE_FULL, ENOSPC, EDQUOT; SQLSTATE 53100, 53400 */
    SRV_DB_FAIL_GONE,   /* the connection is lost or the server is not there (class 08,
                           57P01..57P03, PQstatus bad): reconnect later */
    SRV_DB_FAIL_RETRY,  /* serialization failure or deadlock (40001, 40P01), SQLITE_BUSY */
    SRV_DB_FAIL_UNIQUE, /* unique violation (23505, SQLITE_CONSTRAINT_UNIQUE) */
    SRV_DB_FAIL_FOREIGN /* foreign key violation (23503, SQLITE_CONSTRAINT_FOREIGNKEY) */
};

/* "postgresql://..." or "postgres://..." (a libpq URI) opens PostgreSQL; anything else
 * without "://" is an SQLite file path (its folder created). Returns NULL with err filled
 * (what and why: "cannot connect to PostgreSQL at host:port: password authentication
 * failed for user ..."; the password never appears in messages). */
srv_db *srv_db_open(const char *where, char *err, size_t errlen);
void srv_db_close(srv_db *db);
int srv_db_kind(const srv_db *db);
/* The URL or path without any password, for logs and messages. */
const char *srv_db_where(const srv_db *db);

/* Runs SQL text of one or more statements without parameters or results (migrations,
 * settings). 0 or -1. */
int srv_db_exec(srv_db *db, const char *sql);
/* A write transaction (SQLite: BEGIN IMMEDIATE). 0 or -1. */
int srv_db_begin(srv_db *db);
int srv_db_commit(srv_db *db);
/* Safe when no transaction is open (SQLite ends one by itself on some errors). */
void srv_db_rollback(srv_db *db);

/* NULL on failure (srv_db_errmsg says why). */
srv_stmt *srv_db_prepare(srv_db *db, const char *sql);
void srv_stmt_free(srv_stmt *s); /* NULL: no-op */
/* Clears the bindings' results so the statement runs again on the next step. */
void srv_stmt_reset(srv_stmt *s);
/* Binding, i from 1; text is copied (NULL binds NULL). */
void srv_stmt_text(srv_stmt *s, int i, const char *t);
void srv_stmt_int(srv_stmt *s, int i, long long v);
void srv_stmt_double(srv_stmt *s, int i, double v);
void srv_stmt_blob(srv_stmt *s, int i, const void *p, size_t n); /* copied; n may be 0 */
void srv_stmt_null(srv_stmt *s, int i);
/* Runs the statement (on its first step) and moves to the next row. */
int srv_stmt_step(srv_stmt *s);
/* Rows changed by the statement (after SRV_DB_DONE). */
long long srv_stmt_changes(srv_stmt *s);
/* Columns of the current row, i from 0. NULL reads as 0 / 0.0 / NULL text / NULL blob. */
int srv_stmt_is_null(srv_stmt *s, int i);
long long srv_stmt_col_int(srv_stmt *s, int i);
double srv_stmt_col_double(srv_stmt *s, int i);
const char *srv_stmt_col_text(srv_stmt *s, int i);
const void *srv_stmt_col_blob(srv_stmt *s, int i, size_t *n);

/* The last failure of this connection: a message (engine's words) and its class. */
const char *srv_db_errmsg(srv_db *db);
int srv_db_failure(srv_db *db);
/* 1 when the connection is usable; else tries to reconnect once (PostgreSQL; SQLite is
 * always usable) and says whether it worked. */
int srv_db_alive(srv_db *db);

/* An SQL expression for "now" on the database's clock in milliseconds since the epoch, as
 * an integer, to paste into statements (leases, heartbeats). */
const char *srv_db_now_ms(const srv_db *db);

/* Migrations: applies files[version..n-1] in one transaction, where version is the one the
 * database records; the database is locked for the whole time (SQLite: BEGIN IMMEDIATE;
 * PostgreSQL: pg_advisory_xact_lock), so several nodes starting together apply them once.
 * A database newer than n is refused with a message naming both versions. 0 or -1. */
typedef struct {
    const char *name, *sql;
} srv_db_migration;
int srv_db_migrate(srv_db *db, const srv_db_migration *files, int n, char *err, size_t errlen);
/* Bytes of the whole database (SQLite page_count x page_size; pg_database_size). */
long long srv_db_bytes(srv_db *db);
#endif
