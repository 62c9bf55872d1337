/* store: SQLite persistence of jobs and results. Design in store.h.
 *
 * Threads: any. A call takes a connection from the pool (blocking while all are busy) and
 * gives it back before returning; a write also holds wlock for its whole transaction, so
 * there is at most one writer in this process and SQLite never answers BUSY between our own
 * connections. */
#include "store.h"
#include "migrations.h"
#include "store_internal.h"
#include "util.h"
#include <errno.h>
#include <stdatomic.h>
#include <sys/statvfs.h>
#include <stdarg.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

const char *const srv_state_names[SRV_NSTATES] = {"queued", "running", "succeeded", "failed",
                                                  "cancelled"};

struct srv_store {
    pthread_mutex_t lock; /* guards the free list */
    pthread_cond_t freed;
    pthread_mutex_t wlock; /* one writer at a time */
    int nconns, nfree;
    sqlite3 **conns, **free_list;
    atomic_int full;  /* a write failed for lack of space; cleared by a write that went in,
                         or when the folder has SRV_STORE_SPACE_BACK bytes free again */
    char folder[1024]; /* of the database file, for statvfs */
};

/* Set by log_db when a write of this thread failed, and whether for lack of space; read by
 * w_end, which owns the store's full flag. */
static _Thread_local int tl_failed, tl_failed_full;

static sqlite3 *conn_get(srv_store *st) {
    pthread_mutex_lock(&st->lock);
    while (st->nfree == 0) pthread_cond_wait(&st->freed, &st->lock);
    sqlite3 *db = st->free_list[--st->nfree];
    pthread_mutex_unlock(&st->lock);
    return db;
}

static void conn_put(srv_store *st, sqlite3 *db) {
    pthread_mutex_lock(&st->lock);
    st->free_list[st->nfree++] = db;
    pthread_cond_signal(&st->freed);
    pthread_mutex_unlock(&st->lock);
}

static void log_db(sqlite3 *db, const char *what) {
    int ec = sqlite3_errcode(db), sys = sqlite3_system_errno(db);
    tl_failed = 1;
    int full = ec == SQLITE_FULL || sys == ENOSPC || sys == EDQUOT;
    tl_failed_full |= full;
    srv_log("store: %s: %s%s", what, sqlite3_errmsg(db),
            full ? " (no space left for the database)" : "");
}

/* Creates the parent folder of path (one level, then recursively). */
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

static int exec_sql(sqlite3 *db, const char *sql, char *err, size_t errlen) {
    char *msg = NULL;
    if (sqlite3_exec(db, sql, NULL, NULL, &msg) != SQLITE_OK) {
        snprintf(err, errlen, "%s", msg ? msg : sqlite3_errmsg(db));
        sqlite3_free(msg);
        return -1;
    }
    return 0;
}

static int migrate(sqlite3 *db, char *err, size_t errlen) {
    char e[256];
    if (exec_sql(db, "BEGIN IMMEDIATE", e, sizeof e)) {
        snprintf(err, errlen, "migrations: %s", e);
        return -1;
    }
    sqlite3_stmt *s = NULL;
    int version = -1;
    if (sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &s, NULL) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW)
        version = sqlite3_column_int(s, 0);
    sqlite3_finalize(s);
    if (version < 0 || version > srv_migrations_sqlite_n) {
        exec_sql(db, "ROLLBACK", e, sizeof e);
        snprintf(err, errlen, "database schema version %d is not one this binary knows (%d)",
                 version, srv_migrations_sqlite_n);
        return -1;
    }
    for (int i = version; i < srv_migrations_sqlite_n; i++) {
        if (exec_sql(db, srv_migrations_sqlite[i].sql, e, sizeof e)) {
            exec_sql(db, "ROLLBACK", e + 128, sizeof e - 128);
            snprintf(err, errlen, "migration %s: %s", srv_migrations_sqlite[i].name, e);
            return -1;
        }
        srv_log("store: applied migration %s", srv_migrations_sqlite[i].name);
    }
    char sql[64];
    snprintf(sql, sizeof sql, "PRAGMA user_version = %d", srv_migrations_sqlite_n);
    if (exec_sql(db, sql, e, sizeof e) || exec_sql(db, "COMMIT", e, sizeof e)) {
        exec_sql(db, "ROLLBACK", e + 128, sizeof e - 128);
        snprintf(err, errlen, "migrations: %s", e);
        return -1;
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
    if (!slash) snprintf(dir, sizeof dir, ".");
    else if (slash == path) snprintf(dir, sizeof dir, "/");
    else snprintf(dir, sizeof dir, "%.*s", (int)(slash - path) < 511 ? (int)(slash - path) : 511, path);
    if (access(path, F_OK) == 0 && access(path, R_OK | W_OK) != 0) {
        snprintf(out, len, " (the file is not writable: %s)", strerror(errno));
        return;
    }
    /* The folder too: SQLite makes its -wal and -shm files beside the database. */
    if (access(dir, W_OK | X_OK) != 0)
        snprintf(out, len, " (its folder %s is not writable: %s)", dir, strerror(errno));
}

srv_store *srv_store_open(const char *path, int nconns, char *err, size_t errlen) {
    if (nconns < 2) nconns = 2;
    if (make_parent_dirs(path)) {
        snprintf(err, errlen, "cannot create the folder of %s: %s", path, strerror(errno));
        return NULL;
    }
    srv_store *st = calloc(1, sizeof *st);
    if (!st) return NULL;
    atomic_init(&st->full, 0);
    snprintf(st->folder, sizeof st->folder, "%s", path);
    char *slash = strrchr(st->folder, '/');
    if (slash && slash != st->folder) *slash = 0;
    else snprintf(st->folder, sizeof st->folder, "%s", slash ? "/" : ".");
    pthread_mutex_init(&st->lock, NULL);
    pthread_mutex_init(&st->wlock, NULL);
    pthread_cond_init(&st->freed, NULL);
    st->conns = calloc((size_t)nconns, sizeof *st->conns);
    st->free_list = calloc((size_t)nconns, sizeof *st->free_list);
    if (!st->conns || !st->free_list) goto fail;
    for (int i = 0; i < nconns; i++) {
        sqlite3 *db = NULL;
        int rc = sqlite3_open_v2(path, &db,
                                 SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE |
                                     SQLITE_OPEN_NOMUTEX,
                                 NULL);
        if (rc != SQLITE_OK) {
            char why[600];
            open_failure_reason(path, why, sizeof why);
            snprintf(err, errlen, "cannot open %s: %s%s", path,
                     db ? sqlite3_errmsg(db) : sqlite3_errstr(rc), why);
            sqlite3_close(db);
            goto fail;
        }
        st->conns[st->nconns++] = db;
        sqlite3_busy_timeout(db, 10000);
        char e[256];
        if (exec_sql(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; "
                         "PRAGMA foreign_keys=ON",
                     e, sizeof e)) {
            char why[600];
            open_failure_reason(path, why, sizeof why);
            snprintf(err, errlen, "%s: %s%s", path, e, why);
            goto fail;
        }
        if (i == 0 && migrate(db, err, errlen)) goto fail;
    }
    memcpy(st->free_list, st->conns, (size_t)st->nconns * sizeof *st->conns);
    st->nfree = st->nconns;
    return st;
fail:
    srv_store_close(st);
    return NULL;
}

void srv_store_close(srv_store *st) {
    if (!st) return;
    for (int i = 0; i < st->nconns; i++) sqlite3_close(st->conns[i]);
    free(st->conns);
    free(st->free_list);
    pthread_mutex_destroy(&st->lock);
    pthread_mutex_destroy(&st->wlock);
    pthread_cond_destroy(&st->freed);
    free(st);
}

void srv_job_row_clear(srv_job_row *r) {
    free(r->label);
    free(r->input);
    free(r->error);
    free(r->summary);
    free(r->request);
    memset(r, 0, sizeof *r);
}

static char *col_dup(sqlite3_stmt *s, int i) {
    const unsigned char *t = sqlite3_column_text(s, i);
    if (!t) return NULL;
    return strdup((const char *)t);
}

static void col_copy(sqlite3_stmt *s, int i, char *buf, size_t len) {
    const unsigned char *t = sqlite3_column_text(s, i);
    snprintf(buf, len, "%s", t ? (const char *)t : "");
}

#define JOB_COLS                                                                            \
    "seq, id, state, progress, label, input, error, summary, created_at, started_at, "     \
    "finished_at, n_samples, t0, fs, run_seconds, study_seq, study_index, reused_from, "     \
    "(SELECT id FROM studies WHERE studies.seq = jobs.study_seq)"

static void read_row(sqlite3_stmt *s, srv_job_row *r) {
    memset(r, 0, sizeof *r);
    r->seq = sqlite3_column_int64(s, 0);
    col_copy(s, 1, r->id, sizeof r->id);
    col_copy(s, 2, r->state, sizeof r->state);
    r->progress = sqlite3_column_double(s, 3);
    r->label = col_dup(s, 4);
    r->input = col_dup(s, 5);
    r->error = col_dup(s, 6);
    r->summary = srv_store_col_summary_(s, 7);
    col_copy(s, 8, r->created_at, sizeof r->created_at);
    col_copy(s, 9, r->started_at, sizeof r->started_at);
    col_copy(s, 10, r->finished_at, sizeof r->finished_at);
    r->n_samples = sqlite3_column_int64(s, 11);
    r->t0 = sqlite3_column_double(s, 12);
    r->fs = sqlite3_column_double(s, 13);
    r->run_seconds = sqlite3_column_double(s, 14);
    r->study_seq = sqlite3_column_int64(s, 15);
    r->study_index = sqlite3_column_int64(s, 16);
    r->reused_from = sqlite3_column_int64(s, 17);
    col_copy(s, 18, r->study_id, sizeof r->study_id);
    if (!r->label) r->label = strdup("");
    if (!r->input) r->input = strdup("{}");
}

static void bind_text_or_null(sqlite3_stmt *s, int i, const char *t) {
    if (t && *t)
        sqlite3_bind_text(s, i, t, -1, SQLITE_TRANSIENT);
    else
        sqlite3_bind_null(s, i);
}

/* Write helpers: wlock + a connection (+ BEGIN IMMEDIATE), and back. */
static sqlite3 *w_begin(srv_store *st, int transaction) {
    pthread_mutex_lock(&st->wlock);
    sqlite3 *db = conn_get(st);
    tl_failed = tl_failed_full = 0;
    if (transaction && sqlite3_exec(db, "BEGIN IMMEDIATE", NULL, NULL, NULL) != SQLITE_OK) {
        log_db(db, "begin");
        conn_put(st, db);
        pthread_mutex_unlock(&st->wlock);
        return NULL;
    }
    return db;
}

static void w_end(srv_store *st, sqlite3 *db, int transaction, int commit) {
    /* SQLite rolls a transaction back by itself on some errors (SQLITE_FULL among them). */
    if (transaction && !(!commit && sqlite3_get_autocommit(db))) {
        if (sqlite3_exec(db, commit ? "COMMIT" : "ROLLBACK", NULL, NULL, NULL) != SQLITE_OK) {
            log_db(db, commit ? "commit" : "rollback");
            if (commit) sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
        }
    }
    /* The storage state: a write that failed for space sets it, one that went in clears it. */
    if (tl_failed_full) {
        if (!atomic_exchange(&st->full, 1))
            srv_log("store: storage full: new jobs are refused (507) until there is space "
                    "again; finished results are kept and retried");
    } else if (commit && !tl_failed && atomic_exchange(&st->full, 0)) {
        srv_log("store: storage writable again");
    }
    conn_put(st, db);
    pthread_mutex_unlock(&st->wlock);
}

int srv_store_full(srv_store *st) {
    if (!atomic_load(&st->full)) return 0;
    struct statvfs v;
    if (statvfs(st->folder, &v) != 0) return 1;
    double free_bytes = (double)v.f_bavail * (double)v.f_frsize;
    double tenth = 0.1 * (double)v.f_blocks * (double)v.f_frsize;
    if (free_bytes >= (tenth < SRV_STORE_SPACE_BACK ? tenth : SRV_STORE_SPACE_BACK)) {
        if (atomic_exchange(&st->full, 0))
            srv_log("store: storage has space again");
        return 0;
    }
    return 1;
}

int srv_store_insert(srv_store *st, const srv_job_row *r, const char *idem_key,
                     char existing_id[40]) {
    sqlite3 *db = w_begin(st, 1);
    if (!db) return SRV_DBERR;
    int ret = SRV_DBERR;
    sqlite3_stmt *s = NULL;
    if (idem_key && *idem_key) {
        if (sqlite3_prepare_v2(db, "SELECT id, input FROM jobs WHERE idem_key = ?", -1, &s,
                               NULL) != SQLITE_OK)
            goto done;
        sqlite3_bind_text(s, 1, idem_key, -1, SQLITE_TRANSIENT);
        int rc = sqlite3_step(s);
        if (rc == SQLITE_ROW) {
            const char *in = (const char *)sqlite3_column_text(s, 1);
            snprintf(existing_id, 40, "%s", (const char *)sqlite3_column_text(s, 0));
            ret = (in && !strcmp(in, r->input)) ? SRV_EXISTS : SRV_CONFLICT;
            goto done;
        }
        if (rc != SQLITE_DONE) goto done;
        sqlite3_finalize(s);
        s = NULL;
    }
    if (sqlite3_prepare_v2(db,
                           "INSERT INTO jobs (id, state, label, created_at, request, input, "
                           "idem_key) VALUES (?, 'queued', ?, ?, ?, ?, ?)",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    sqlite3_bind_text(s, 1, r->id, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 2, r->label ? r->label : "", -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 3, r->created_at, -1, SQLITE_TRANSIENT);
    sqlite3_bind_blob(s, 4, r->request ? r->request : "", (int)r->request_len,
                      SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 5, r->input, -1, SQLITE_TRANSIENT);
    bind_text_or_null(s, 6, idem_key);
    if (sqlite3_step(s) == SQLITE_DONE) ret = SRV_OK;
done:
    if (ret == SRV_DBERR) log_db(db, "insert");
    sqlite3_finalize(s);
    w_end(st, db, 1, ret == SRV_OK);
    return ret;
}

int srv_store_insert_existing_only(srv_store *st, const char *idem_key, const char *input,
                                   char existing_id[40]) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int ret = SRV_DBERR;
    if (sqlite3_prepare_v2(db, "SELECT id, input FROM jobs WHERE idem_key = ?", -1, &s, NULL) ==
        SQLITE_OK) {
        sqlite3_bind_text(s, 1, idem_key, -1, SQLITE_TRANSIENT);
        int rc = sqlite3_step(s);
        if (rc == SQLITE_ROW) {
            const char *in = (const char *)sqlite3_column_text(s, 1);
            snprintf(existing_id, 40, "%s", (const char *)sqlite3_column_text(s, 0));
            ret = (in && !strcmp(in, input)) ? SRV_EXISTS : SRV_CONFLICT;
        } else if (rc == SQLITE_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    sqlite3_finalize(s);
    conn_put(st, db);
    return ret;
}

int srv_store_get(srv_store *st, const char *id, int with_request, srv_job_row *out) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int ret = SRV_DBERR;
    if (sqlite3_prepare_v2(db, "SELECT " JOB_COLS ", request FROM jobs WHERE id = ?", -1, &s,
                           NULL) == SQLITE_OK) {
        sqlite3_bind_text(s, 1, id, -1, SQLITE_TRANSIENT);
        int rc = sqlite3_step(s);
        if (rc == SQLITE_ROW) {
            read_row(s, out);
            if (with_request) {
                int n = sqlite3_column_bytes(s, 19);
                out->request = malloc((size_t)n + 1);
                if (out->request) {
                    if (n) memcpy(out->request, sqlite3_column_blob(s, 19), (size_t)n);
                    out->request[n] = 0;
                    out->request_len = (size_t)n;
                }
            }
            ret = SRV_OK;
        } else if (rc == SQLITE_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    if (ret == SRV_DBERR) log_db(db, "get");
    sqlite3_finalize(s);
    conn_put(st, db);
    return ret;
}

int srv_store_list(srv_store *st, const char *state, long long before, int limit,
                   srv_job_row *rows) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int n = -1;
    const char *sql = state ? "SELECT " JOB_COLS " FROM jobs WHERE seq < ? AND state = ? "
                              "ORDER BY seq DESC LIMIT ?"
                            : "SELECT " JOB_COLS " FROM jobs WHERE seq < ? "
                              "ORDER BY seq DESC LIMIT ?";
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK) {
        int k = 1;
        sqlite3_bind_int64(s, k++, before > 0 ? before : INT64_MAX);
        if (state) sqlite3_bind_text(s, k++, state, -1, SQLITE_TRANSIENT);
        sqlite3_bind_int(s, k, limit);
        n = 0;
        int rc;
        while (n < limit && (rc = sqlite3_step(s)) == SQLITE_ROW) read_row(s, &rows[n++]);
    }
    if (n < 0) log_db(db, "list");
    sqlite3_finalize(s);
    conn_put(st, db);
    return n;
}

/* Runs one parameterised write statement; binds: 's' text (NULL -> NULL), 'd' double,
 * 'i' int64. Returns changes or -1. */
static int w_exec(srv_store *st, const char *sql, const char *types, ...) {
    sqlite3 *db = w_begin(st, 0);
    sqlite3_stmt *s = NULL;
    int ret = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK) {
        va_list ap;
        va_start(ap, types);
        for (int i = 0; types[i]; i++) {
            if (types[i] == 's') {
                const char *t = va_arg(ap, const char *);
                if (t)
                    sqlite3_bind_text(s, i + 1, t, -1, SQLITE_TRANSIENT);
                else
                    sqlite3_bind_null(s, i + 1);
            } else if (types[i] == 'd') {
                sqlite3_bind_double(s, i + 1, va_arg(ap, double));
            } else {
                sqlite3_bind_int64(s, i + 1, va_arg(ap, long long));
            }
        }
        va_end(ap);
        if (sqlite3_step(s) == SQLITE_DONE) ret = sqlite3_changes(db);
    }
    if (ret < 0) log_db(db, sql);
    sqlite3_finalize(s);
    w_end(st, db, 0, 1);
    return ret;
}

int srv_store_claim(srv_store *st, const char *id, const char *started_at, char **request,
                    size_t *request_len) {
    int ch = w_exec(st,
                    "UPDATE jobs SET state = 'running', started_at = ?, progress = 0, "
                    "attempts = attempts + 1 WHERE id = ? AND state = 'queued'",
                    "ss", started_at, id);
    if (ch < 0) return -1;
    if (ch != 1) return 0;
    srv_job_row r;
    int rc = srv_store_get(st, id, 1, &r);
    if (rc == SRV_NOTFOUND) return 0;
    if (rc != SRV_OK) {
        srv_store_requeue(st, id);
        return -1;
    }
    *request = r.request;
    *request_len = r.request_len;
    r.request = NULL;
    srv_job_row_clear(&r);
    return 1;
}

void srv_store_progress(srv_store *st, const char *id, double progress) {
    w_exec(st, "UPDATE jobs SET progress = ? WHERE id = ? AND state = 'running'", "ds",
           progress, id);
}

/* float32 little-endian bytes of n floats (a copy on big-endian hosts). */
static const void *le_floats(const float *v, size_t n, float **tmp) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    *tmp = malloc(n * sizeof(float));
    for (size_t i = 0; i < n; i++) {
        uint32_t u;
        memcpy(&u, &v[i], 4);
        u = __builtin_bswap32(u);
        memcpy(&(*tmp)[i], &u, 4);
    }
    return *tmp;
#else
    (void)n;
    *tmp = NULL;
    return v;
#endif
}

int srv_store_succeed(srv_store *st, const char *id, const char *finished_at,
                      const char *summary, double run_seconds, long long n, double t0,
                      double fs, int nsig, const float *signals, size_t nbins,
                      const float *spectra, const srv_tsa_blobs tsa[2]) {
    return srv_store_succeed_keep(st, id, finished_at, summary, run_seconds, n, t0, fs, nsig,
                                  signals, nbins, spectra, tsa, SRV_KEEP_ALL, NULL, 0);
}

int srv_store_succeed_keep(srv_store *st, const char *id, const char *finished_at,
                           const char *summary, double run_seconds, long long n, double t0,
                           double fs, int nsig, const float *signals, size_t nbins,
                           const float *spectra, const srv_tsa_blobs tsa[2],
                           unsigned long long keep, const double *ind, size_t nind) {
    sqlite3 *db = w_begin(st, 1);
    if (!db) return -1;
    sqlite3_stmt *s = NULL;
    int ret = -1;
    if (sqlite3_prepare_v2(db,
                           "UPDATE jobs SET state = 'succeeded', progress = 1, finished_at = ?, "
                           "summary = ?, run_seconds = ?, n_samples = ?, t0 = ?, fs = ?, "
                           "error = NULL, keep = ?, indicators = ? WHERE id = ? AND "
                           "state = 'running'",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    sqlite3_bind_text(s, 1, finished_at, -1, SQLITE_TRANSIENT);
    srv_store_bind_summary_(s, 2, summary);
    sqlite3_bind_double(s, 3, run_seconds);
    sqlite3_bind_int64(s, 4, n);
    sqlite3_bind_double(s, 5, t0);
    sqlite3_bind_double(s, 6, fs);
    if (keep == SRV_KEEP_ALL)
        sqlite3_bind_null(s, 7);
    else
        sqlite3_bind_int64(s, 7, (sqlite3_int64)keep);
    srv_store_bind_doubles_(s, 8, ind, nind);
    sqlite3_bind_text(s, 9, id, -1, SQLITE_TRANSIENT);
    if (sqlite3_step(s) != SQLITE_DONE) goto done;
    if (sqlite3_changes(db) != 1) {
        ret = 0; /* cancelled or deleted meanwhile: drop the results */
        goto done;
    }
    sqlite3_finalize(s);
    s = NULL;
    if (sqlite3_prepare_v2(db,
                           "INSERT OR REPLACE INTO results (job_seq, signal, kind, data) "
                           "VALUES ((SELECT seq FROM jobs WHERE id = ?), ?, ?, ?)",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    for (int kind = 0; kind < 2; kind++) {
        size_t len = kind ? nbins : (size_t)n;
        const float *base = kind ? spectra : signals;
        for (int i = 0; i < nsig; i++) {
            if (!(keep >> i & 1)) continue;
            float *tmp;
            const void *bytes = le_floats(base + (size_t)i * len, len, &tmp);
            sqlite3_reset(s);
            sqlite3_bind_text(s, 1, id, -1, SQLITE_TRANSIENT);
            sqlite3_bind_int(s, 2, i);
            sqlite3_bind_int(s, 3, kind);
            sqlite3_bind_blob(s, 4, bytes, (int)(len * sizeof(float)), SQLITE_TRANSIENT);
            int rc = sqlite3_step(s);
            free(tmp);
            if (rc != SQLITE_DONE) goto done;
        }
    }
    sqlite3_finalize(s);
    s = NULL;
    if (tsa && sqlite3_prepare_v2(db,
                                  "INSERT OR REPLACE INTO tsa (job_seq, signal, shaft, "
                                  "revolutions, points, data) VALUES ((SELECT seq FROM jobs "
                                  "WHERE id = ?), ?, ?, ?, ?, ?)",
                                  -1, &s, NULL) != SQLITE_OK)
        goto done;
    for (int h = 0; tsa && h < 2; h++) {
        if (!tsa[h].data) continue;
        const size_t len = tsa[h].points;
        for (int i = 0; i < nsig; i++) {
            if (!(keep >> i & 1)) continue;
            float *tmp;
            const void *bytes = le_floats(tsa[h].data + (size_t)i * len, len, &tmp);
            sqlite3_reset(s);
            sqlite3_bind_text(s, 1, id, -1, SQLITE_TRANSIENT);
            sqlite3_bind_int(s, 2, i);
            sqlite3_bind_int(s, 3, h);
            sqlite3_bind_int64(s, 4, tsa[h].revolutions);
            sqlite3_bind_int64(s, 5, (sqlite3_int64)len);
            sqlite3_bind_blob(s, 6, bytes, (int)(len * sizeof(float)), SQLITE_TRANSIENT);
            int rc = sqlite3_step(s);
            free(tmp);
            if (rc != SQLITE_DONE) goto done;
        }
    }
    ret = 1;
done:
    if (ret < 0) log_db(db, "succeed");
    sqlite3_finalize(s);
    w_end(st, db, 1, ret == 1);
    return ret;
}

int srv_store_end(srv_store *st, const char *id, const char *state, const char *error,
                  const char *finished_at, double run_seconds) {
    return w_exec(st,
                  "UPDATE jobs SET state = ?, error = ?, finished_at = ?, run_seconds = ? "
                  "WHERE id = ? AND state = 'running'",
                  "sssds", state, error, finished_at, run_seconds, id);
}

int srv_store_cancel_queued(srv_store *st, const char *id, const char *finished_at) {
    return w_exec(st,
                  "UPDATE jobs SET state = 'cancelled', finished_at = ?, "
                  "error = 'cancelled before it started' WHERE id = ? AND state = 'queued'",
                  "ss", finished_at, id);
}

int srv_store_requeue(srv_store *st, const char *id) {
    return w_exec(st,
                  "UPDATE jobs SET state = 'queued', progress = 0, started_at = NULL "
                  "WHERE id = ? AND state = 'running'",
                  "s", id);
}

int srv_store_delete(srv_store *st, const char *id) {
    sqlite3 *db = w_begin(st, 1);
    if (!db) return -1;
    int ret = -1;
    sqlite3_stmt *s = NULL;
    if (srv_store_handover_(db, "SELECT seq FROM jobs WHERE id = ?1", id) != 0) goto done;
    /* Explicit delete of the results too, in case foreign_keys were ever off. */
    if (sqlite3_prepare_v2(db,
                           "DELETE FROM results WHERE job_seq = (SELECT seq FROM jobs WHERE "
                           "id = ?)",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    sqlite3_bind_text(s, 1, id, -1, SQLITE_TRANSIENT);
    if (sqlite3_step(s) != SQLITE_DONE) goto done;
    sqlite3_finalize(s);
    s = NULL;
    if (sqlite3_prepare_v2(db,
                           "DELETE FROM tsa WHERE job_seq = (SELECT seq FROM jobs WHERE id = ?)",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    sqlite3_bind_text(s, 1, id, -1, SQLITE_TRANSIENT);
    if (sqlite3_step(s) != SQLITE_DONE) goto done;
    sqlite3_finalize(s);
    s = NULL;
    if (sqlite3_prepare_v2(db, "DELETE FROM jobs WHERE id = ?", -1, &s, NULL) != SQLITE_OK)
        goto done;
    sqlite3_bind_text(s, 1, id, -1, SQLITE_TRANSIENT);
    if (sqlite3_step(s) != SQLITE_DONE) goto done;
    ret = sqlite3_changes(db);
done:
    if (ret < 0) log_db(db, "delete");
    sqlite3_finalize(s);
    w_end(st, db, 1, ret >= 0);
    return ret;
}

int srv_store_recover(srv_store *st, void (*fn)(const char *id, void *ctx), void *ctx) {
    int back = w_exec(st,
                      "UPDATE jobs SET state = 'queued', progress = 0, started_at = NULL "
                      "WHERE state = 'running'",
                      "");
    if (back < 0) return -1;
    if (back > 0) srv_log("store: %d interrupted job(s) back to queued", back);
    /* A study cancelled while its job ran: that job ends cancelled, not queued again. */
    if (w_exec(st,
               "UPDATE jobs SET state = 'cancelled', error = 'study cancelled' WHERE "
               "state = 'queued' AND study_seq IN (SELECT seq FROM studies WHERE cancelled)",
               "") < 0)
        return -1;
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int n = -1;
    /* Study jobs stay in the store: the workers claim them from there (srv_store_claim_next). */
    if (sqlite3_prepare_v2(db,
                           "SELECT id FROM jobs WHERE state = 'queued' AND study_seq IS NULL "
                           "ORDER BY seq",
                           -1, &s, NULL) == SQLITE_OK) {
        n = 0;
        while (sqlite3_step(s) == SQLITE_ROW) {
            fn((const char *)sqlite3_column_text(s, 0), ctx);
            n++;
        }
    }
    sqlite3_finalize(s);
    conn_put(st, db);
    return n;
}

/* The seq whose rows in results/tsa hold job ?'s results: its own, or the job it reuses. */
#define RESULT_SEQ "(SELECT coalesce(reused_from, seq) FROM jobs WHERE seq = ?)"

/* floats of a little-endian float32 blob. Returns new memory, NULL when out of memory. */
static float *blob_floats(const unsigned char *b, size_t cnt) {
    float *v = malloc(cnt ? cnt * sizeof(float) : 1);
    if (!v) return NULL;
    for (size_t i = 0; i < cnt; i++) {
        uint32_t u = (uint32_t)b[4 * i] | (uint32_t)b[4 * i + 1] << 8 |
                     (uint32_t)b[4 * i + 2] << 16 | (uint32_t)b[4 * i + 3] << 24;
        memcpy(&v[i], &u, 4);
    }
    return v;
}

int srv_store_blob(srv_store *st, long long seq, int signal, int kind, float **out,
                   size_t *n) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int ret = SRV_DBERR;
    *out = NULL;
    *n = 0;
    if (sqlite3_prepare_v2(db,
                           "SELECT data FROM results WHERE job_seq = " RESULT_SEQ " AND "
                           "signal = ? AND kind = ?",
                           -1, &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, seq);
        sqlite3_bind_int(s, 2, signal);
        sqlite3_bind_int(s, 3, kind);
        int rc = sqlite3_step(s);
        if (rc == SQLITE_ROW) {
            size_t cnt = (size_t)sqlite3_column_bytes(s, 0) / sizeof(float);
            float *v = blob_floats(sqlite3_column_blob(s, 0), cnt);
            if (v) {
                *out = v;
                *n = cnt;
                ret = SRV_OK;
            }
        } else if (rc == SQLITE_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    if (ret == SRV_DBERR) log_db(db, "blob");
    sqlite3_finalize(s);
    conn_put(st, db);
    return ret;
}

int srv_store_tsa(srv_store *st, long long seq, int signal, int shaft, float **out, size_t *n,
                  long *revolutions) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int ret = SRV_DBERR;
    *out = NULL;
    *n = 0;
    *revolutions = 0;
    if (sqlite3_prepare_v2(db,
                           "SELECT data, revolutions FROM tsa WHERE job_seq = " RESULT_SEQ
                           " AND signal = ? AND shaft = ?",
                           -1, &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, seq);
        sqlite3_bind_int(s, 2, signal);
        sqlite3_bind_int(s, 3, shaft);
        int rc = sqlite3_step(s);
        if (rc == SQLITE_ROW) {
            size_t cnt = (size_t)sqlite3_column_bytes(s, 0) / sizeof(float);
            float *v = blob_floats(sqlite3_column_blob(s, 0), cnt);
            if (v) {
                *out = v;
                *n = cnt;
                *revolutions = (long)sqlite3_column_int64(s, 1);
                ret = SRV_OK;
            }
        } else if (rc == SQLITE_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    if (ret == SRV_DBERR) log_db(db, "tsa");
    sqlite3_finalize(s);
    conn_put(st, db);
    return ret;
}

int srv_store_tsa_each(srv_store *st, long long seq,
                       void (*fn)(int signal, int shaft, long revolutions, const float *v,
                                  size_t n, void *ctx),
                       void *ctx) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int rows = -1;
    if (sqlite3_prepare_v2(db,
                           "SELECT signal, shaft, revolutions, data FROM tsa WHERE job_seq = ?",
                           -1, &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, seq);
        rows = 0;
        int rc;
        while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
            size_t cnt = (size_t)sqlite3_column_bytes(s, 3) / sizeof(float);
            float *v = blob_floats(sqlite3_column_blob(s, 3), cnt);
            if (!v) {
                rows = -1;
                break;
            }
            fn(sqlite3_column_int(s, 0), sqlite3_column_int(s, 1),
               (long)sqlite3_column_int64(s, 2), v, cnt, ctx);
            free(v);
            rows++;
        }
        if (rc != SQLITE_DONE && rc != SQLITE_ROW) rows = -1;
    }
    if (rows < 0) log_db(db, "tsa_each");
    sqlite3_finalize(s);
    conn_put(st, db);
    return rows;
}

int srv_store_counts(srv_store *st, long long counts[SRV_NSTATES]) {
    memset(counts, 0, SRV_NSTATES * sizeof counts[0]);
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int ret = -1;
    if (sqlite3_prepare_v2(db, "SELECT state, count(*) FROM jobs GROUP BY state", -1, &s,
                           NULL) == SQLITE_OK) {
        while (sqlite3_step(s) == SQLITE_ROW) {
            const char *name = (const char *)sqlite3_column_text(s, 0);
            for (int i = 0; i < SRV_NSTATES; i++)
                if (name && !strcmp(name, srv_state_names[i]))
                    counts[i] = sqlite3_column_int64(s, 1);
        }
        ret = 0;
    }
    sqlite3_finalize(s);
    conn_put(st, db);
    return ret;
}

long long srv_store_result_bytes(srv_store *st, long long seq) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    long long total = -1;
    if (sqlite3_prepare_v2(db, "SELECT sum(length(data)) FROM results WHERE job_seq = " RESULT_SEQ, -1,
                           &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, seq);
        if (sqlite3_step(s) == SQLITE_ROW) total = sqlite3_column_int64(s, 0);
    }
    sqlite3_finalize(s);
    conn_put(st, db);
    return total;
}

/* ---- for store_studies.c (store_internal.h) ---- */
sqlite3 *srv_store_conn_get_(srv_store *st) { return conn_get(st); }
void srv_store_conn_put_(srv_store *st, sqlite3 *db) { conn_put(st, db); }
sqlite3 *srv_store_w_begin_(srv_store *st, int transaction) { return w_begin(st, transaction); }
void srv_store_w_end_(srv_store *st, sqlite3 *db, int transaction, int commit) {
    w_end(st, db, transaction, commit);
}
void srv_store_log_db_(sqlite3 *db, const char *what) { log_db(db, what); }
void srv_store_read_row_(sqlite3_stmt *s, srv_job_row *r) { read_row(s, r); }
const char *const srv_store_job_cols_ = JOB_COLS;
