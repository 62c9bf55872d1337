/* db_sqlite: db.h on one SQLite connection (the embedded default, one machine).
 *
 * A connection: WAL (readers never wait for the writer), synchronous=NORMAL (a commit
 * survives a kill -9 of this process; only an OS crash could lose the last ones),
 * foreign_keys on, busy_timeout 10 s as the backstop against other processes (the store
 * serialises its own writers). Transactions are BEGIN IMMEDIATE, so a writer takes the lock
 * up front instead of failing half-way. Failures are classified from the extended result
 * code and the OS errno (SQLITE_FULL, ENOSPC, EDQUOT: no space). Migrations are counted in
 * PRAGMA user_version, applied in one BEGIN IMMEDIATE transaction. The clock (srv_db_now_ms)
 * is this machine's, read by SQLite. */
#include "db_engine.h"
#include "util.h"
#include <errno.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

typedef struct {
    struct srv_db base;
    sqlite3 *h;
    int fail;
    char err[512];
} sq_db;

typedef struct {
    struct srv_stmt base;
    sqlite3_stmt *s;
    long long changes;
} sq_stmt;

static sq_db *DB(srv_db *d) {
    return (sq_db *)d;
}
static sq_stmt *ST(srv_stmt *s) {
    return (sq_stmt *)s;
}

/* Records the connection's last error and its class. */
static void note_failure(sq_db *d, const char *msg) {
    int ec = sqlite3_extended_errcode(d->h), sys = sqlite3_system_errno(d->h);
    int primary = ec & 0xff;
    if (primary == SQLITE_FULL || sys == ENOSPC || sys == EDQUOT)
        d->fail = SRV_DB_FAIL_FULL;
    else if (primary == SQLITE_BUSY || primary == SQLITE_LOCKED)
        d->fail = SRV_DB_FAIL_RETRY;
    else if (ec == SQLITE_CONSTRAINT_UNIQUE || ec == SQLITE_CONSTRAINT_PRIMARYKEY)
        d->fail = SRV_DB_FAIL_UNIQUE;
    else if (ec == SQLITE_CONSTRAINT_FOREIGNKEY)
        d->fail = SRV_DB_FAIL_FOREIGN;
    else
        d->fail = SRV_DB_FAIL_OTHER;
    snprintf(d->err, sizeof d->err, "%s", msg ? msg : sqlite3_errmsg(d->h));
}

/* Creates the parent folders of path. */
static int make_parent_dirs(const char *path) {
    char buf[1024];
    size_t len = strlen(path);
    if (len >= sizeof buf) return -1;
    memcpy(buf, path, len + 1);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/') continue;
        *p = 0;
        if (mkdir(buf, 0775) != 0 && errno != EEXIST) return -1;
        *p = '/';
    }
    return 0;
}

/* SQLite's "unable to open database file" does not say why. The usual reasons, for the
 * message: the file or its folder (a volume: root's, or read-only) is not writable by this
 * user. Empty when neither is the case. */
static void open_failure_reason(const char *path, char *out, size_t len) {
    out[0] = 0;
    char dir[512];
    const char *slash = strrchr(path, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == path)
        snprintf(dir, sizeof dir, "/");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - path) < 511 ? (int)(slash - path) : 511,
                 path);
    if (access(path, F_OK) == 0 && access(path, R_OK | W_OK) != 0) {
        snprintf(out, len, " (the file is not writable: %s)", strerror(errno));
        return;
    }
    /* The folder too: SQLite makes its -wal and -shm files beside the database. */
    if (access(dir, W_OK | X_OK) != 0)
        snprintf(out, len, " (its folder %s is not writable: %s)", dir, strerror(errno));
}

static int sq_exec(srv_db *db, const char *sql) {
    sq_db *d = DB(db);
    char *msg = NULL;
    if (sqlite3_exec(d->h, sql, NULL, NULL, &msg) != SQLITE_OK) {
        note_failure(d, msg);
        sqlite3_free(msg);
        return -1;
    }
    return 0;
}

static void sq_close(srv_db *db) {
    sqlite3_close(DB(db)->h);
    free(db);
}

static int sq_begin(srv_db *db) {
    return sq_exec(db, "BEGIN IMMEDIATE");
}
static int sq_commit(srv_db *db) {
    return sq_exec(db, "COMMIT");
}
static void sq_rollback(srv_db *db) {
    /* SQLite rolls a transaction back by itself on some errors (SQLITE_FULL among them). */
    if (!sqlite3_get_autocommit(DB(db)->h)) sqlite3_exec(DB(db)->h, "ROLLBACK", NULL, NULL, NULL);
}

static srv_stmt *sq_prepare(srv_db *db, const char *sql) {
    sq_db *d = DB(db);
    sq_stmt *s = calloc(1, sizeof *s);
    if (!s) {
        d->fail = SRV_DB_FAIL_OTHER;
        snprintf(d->err, sizeof d->err, "out of memory");
        return NULL;
    }
    s->base.db = db;
    if (sqlite3_prepare_v2(d->h, sql, -1, &s->s, NULL) != SQLITE_OK) {
        note_failure(d, NULL);
        sqlite3_finalize(s->s);
        free(s);
        return NULL;
    }
    return &s->base;
}

static void sq_stmt_free(srv_stmt *s) {
    sqlite3_finalize(ST(s)->s);
    free(s);
}
static void sq_stmt_reset(srv_stmt *s) {
    sqlite3_reset(ST(s)->s);
    ST(s)->changes = 0;
}
static void sq_bind_text(srv_stmt *s, int i, const char *t) {
    if (t)
        sqlite3_bind_text(ST(s)->s, i, t, -1, SQLITE_TRANSIENT);
    else
        sqlite3_bind_null(ST(s)->s, i);
}
static void sq_bind_int(srv_stmt *s, int i, long long v) {
    sqlite3_bind_int64(ST(s)->s, i, (sqlite3_int64)v);
}
static void sq_bind_double(srv_stmt *s, int i, double v) {
    sqlite3_bind_double(ST(s)->s, i, v);
}
static void sq_bind_blob(srv_stmt *s, int i, const void *p, size_t n) {
    /* a zero-length blob, not NULL */
    sqlite3_bind_blob64(ST(s)->s, i, n ? p : "", (sqlite3_uint64)n, SQLITE_TRANSIENT);
}
static void sq_bind_null(srv_stmt *s, int i) {
    sqlite3_bind_null(ST(s)->s, i);
}

static int sq_step(srv_stmt *st) {
    sq_stmt *s = ST(st);
    int rc = sqlite3_step(s->s);
    if (rc == SQLITE_ROW) return SRV_DB_ROW;
    if (rc == SQLITE_DONE) {
        s->changes = sqlite3_changes(DB(st->db)->h);
        return SRV_DB_DONE;
    }
    note_failure(DB(st->db), NULL);
    return SRV_DB_ERR;
}

static long long sq_changes(srv_stmt *s) {
    return ST(s)->changes;
}
static int sq_is_null(srv_stmt *s, int i) {
    return sqlite3_column_type(ST(s)->s, i) == SQLITE_NULL;
}
static long long sq_col_int(srv_stmt *s, int i) {
    return sqlite3_column_int64(ST(s)->s, i);
}
static double sq_col_double(srv_stmt *s, int i) {
    return sqlite3_column_double(ST(s)->s, i);
}
static const char *sq_col_text(srv_stmt *s, int i) {
    return (const char *)sqlite3_column_text(ST(s)->s, i);
}
static const void *sq_col_blob(srv_stmt *s, int i, size_t *n) {
    const void *p = sqlite3_column_blob(ST(s)->s, i);
    *n = p ? (size_t)sqlite3_column_bytes(ST(s)->s, i) : 0;
    return p;
}

static const char *sq_errmsg(srv_db *db) {
    return DB(db)->err;
}
static int sq_failure(srv_db *db) {
    return DB(db)->fail;
}
static int sq_alive(srv_db *db) {
    (void)db;
    return 1;
}
static const char *sq_now_ms(const srv_db *db) {
    (void)db;
    return "CAST((julianday('now') - 2440587.5) * 86400000.0 AS INTEGER)";
}

static int sq_migrate(srv_db *db, const srv_db_migration *files, int n, char *err, size_t errlen) {
    sq_db *d = DB(db);
    if (sq_exec(db, "BEGIN IMMEDIATE")) {
        snprintf(err, errlen, "migrations: %s", d->err);
        return -1;
    }
    sqlite3_stmt *s = NULL;
    int version = -1;
    if (sqlite3_prepare_v2(d->h, "PRAGMA user_version", -1, &s, NULL) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW)
        version = sqlite3_column_int(s, 0);
    sqlite3_finalize(s);
    if (version < 0 || version > n) {
        sq_rollback(db);
        snprintf(err, errlen,
                 "%s: database schema version %d is newer than the %d this binary knows", db->where,
                 version, n);
        return -1;
    }
    for (int i = version; i < n; i++) {
        if (sq_exec(db, files[i].sql)) {
            snprintf(err, errlen, "migration %s: %s", files[i].name, d->err);
            sq_rollback(db);
            return -1;
        }
        srv_log("store: applied migration %s", files[i].name);
    }
    char sql[64];
    snprintf(sql, sizeof sql, "PRAGMA user_version = %d", n);
    if (sq_exec(db, sql) || sq_exec(db, "COMMIT")) {
        snprintf(err, errlen, "migrations: %s", d->err);
        sq_rollback(db);
        return -1;
    }
    return 0;
}

static long long sq_bytes(srv_db *db) {
    sqlite3_stmt *s = NULL;
    long long b = -1;
    if (sqlite3_prepare_v2(DB(db)->h,
                           "SELECT page_count * page_size FROM pragma_page_count(), "
                           "pragma_page_size()",
                           -1, &s, NULL) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW)
        b = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    return b;
}

static const struct srv_db_ops sq_ops = {
    sq_close,     sq_exec,       sq_begin,     sq_commit,   sq_rollback,    sq_prepare,
    sq_stmt_free, sq_stmt_reset, sq_bind_text, sq_bind_int, sq_bind_double, sq_bind_blob,
    sq_bind_null, sq_step,       sq_changes,   sq_is_null,  sq_col_int,     sq_col_double,
    sq_col_text,  sq_col_blob,   sq_errmsg,    sq_failure,  sq_alive,       sq_now_ms,
    sq_migrate,   sq_bytes,
};

srv_db *srv_db_sqlite_open_(const char *path, char *err, size_t errlen) {
    if (make_parent_dirs(path)) {
        snprintf(err, errlen, "cannot create the folder of %s: %s", path, strerror(errno));
        return NULL;
    }
    sq_db *d = calloc(1, sizeof *d);
    if (!d) {
        snprintf(err, errlen, "%s: out of memory", path);
        return NULL;
    }
    d->base.ops = &sq_ops;
    d->base.kind = SRV_DB_SQLITE;
    snprintf(d->base.where, sizeof d->base.where, "%s", path);
    int rc = sqlite3_open_v2(
        path, &d->h, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc != SQLITE_OK) {
        char why[600];
        open_failure_reason(path, why, sizeof why);
        snprintf(err, errlen, "cannot open %s: %s%s", path,
                 d->h ? sqlite3_errmsg(d->h) : sqlite3_errstr(rc), why);
        sq_close(&d->base);
        return NULL;
    }
    sqlite3_extended_result_codes(d->h, 1);
    sqlite3_busy_timeout(d->h, 10000);
    if (sq_exec(&d->base, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; "
                          "PRAGMA foreign_keys=ON")) {
        char why[600];
        open_failure_reason(path, why, sizeof why);
        snprintf(err, errlen, "%s: %s%s", path, d->err, why);
        sq_close(&d->base);
        return NULL;
    }
    return &d->base;
}
