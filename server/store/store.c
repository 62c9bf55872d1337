/* store: persistence of jobs and results, SQLite or PostgreSQL through db.h. Design in
 * store.h.
 *
 * Threads: any. A call takes a connection from the pool (blocking while all are busy) and
 * gives it back before returning. On SQLite a write also holds wlock for its whole
 * transaction, so there is at most one writer in this process and SQLite never answers BUSY
 * between our own connections; PostgreSQL takes concurrent writers (row locks).
 * The SQL is the subset both engines speak: ON CONFLICT instead of INSERT OR REPLACE,
 * RETURNING instead of last_insert_rowid, coalesce(sum()) instead of total(), integer flags
 * compared with <> 0, every statement's parameters numbered 1..n and all bound.
 * Every write about a running job is guarded by its claim: WHERE id = ? AND state =
 * 'running' AND node = ? AND attempts = ?, so a node whose lease lapsed loses cleanly.
 * Unreachable database (PostgreSQL): a call on a lost connection fails at once (-1 /
 * SRV_DBERR) and srv_store_unavailable says so; the connection is tried again (reconnect)
 * at most once a second; the first call that works clears the flag. */
#include "api_study_data.h"
#include "db.h"
#include "migrations.h"
#include "products.h"
#include "store_internal.h"
#include "util.h"
#include <errno.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/statvfs.h>

const char *const srv_state_names[SRV_NSTATES] = {"queued", "running", "succeeded", "failed",
                                                  "cancelled"};

/* Set by log_db when a call of this thread failed, and whether for lack of space; read by
 * w_end (which owns the store's full flag) and r_end (the unavailable flag). */
static _Thread_local int tl_failed, tl_failed_full;
/* Set by srv_store_w_small_ for the next w_end of this thread: a bookkeeping write (the
 * heartbeat, the rescue, claims, progress, cancel and node markers) says nothing of the space
 * results need, either way: going in, it is no sign that they fit, and failing it need not refuse
 * jobs (an insert that fails does that itself), so it leaves the full flag as it is. */
static _Thread_local int tl_small;

void srv_store_w_small_(void) {
    tl_small = 1;
}

static int conn_index(srv_store *st, srv_db *db) {
    for (int i = 0; i < st->nconns; i++)
        if (st->conns[i] == db) return i;
    return 0;
}

static srv_db *conn_get(srv_store *st) {
    pthread_mutex_lock(&st->lock);
    while (st->nfree == 0)
        pthread_cond_wait(&st->freed, &st->lock);
    srv_db *db = st->free_list[--st->nfree];
    pthread_mutex_unlock(&st->lock);
    return db;
}

static void conn_put(srv_store *st, srv_db *db) {
    pthread_mutex_lock(&st->lock);
    st->free_list[st->nfree++] = db;
    pthread_cond_signal(&st->freed);
    pthread_mutex_unlock(&st->lock);
}

/* A pooled connection that can be used now, or NULL (the database is unreachable). A lost
 * connection is tried again at most once a second. */
static srv_db *conn_usable(srv_store *st) {
    srv_db *db = conn_get(st);
    tl_failed = tl_failed_full = 0;
    if (st->kind != SRV_DB_PG) return db;
    int i = conn_index(st, db);
    unsigned gen = atomic_load(&st->gone_gen);
    pthread_mutex_lock(&st->lock);
    int stale = !st->bad[i] && st->seen_gen[i] != gen;
    st->seen_gen[i] = gen;
    pthread_mutex_unlock(&st->lock);
    /* The database went away since this connection last worked (a restart, say): probe it,
     * and when the probe fails reconnect now rather than fail the caller's statement. */
    if (stale && srv_db_exec(db, "SELECT 1") != 0) {
        pthread_mutex_lock(&st->lock);
        st->bad[i] = 1;
        st->last_try[i] = 0;
        pthread_mutex_unlock(&st->lock);
    }
    double now = srv_monotonic();
    pthread_mutex_lock(&st->lock);
    /* A lost connection is retried at most once a second while the database is away; once
     * another connection has reached it, at once. */
    int throttled = st->bad[i] && atomic_load(&st->unavailable) && now - st->last_try[i] < 1.0;
    if (st->bad[i] && !throttled) st->last_try[i] = now;
    pthread_mutex_unlock(&st->lock);
    if (!throttled && srv_db_alive(db)) {
        pthread_mutex_lock(&st->lock);
        st->bad[i] = 0;
        pthread_mutex_unlock(&st->lock);
        return db;
    }
    pthread_mutex_lock(&st->lock);
    if (!st->bad[i]) st->last_try[i] = now;
    st->bad[i] = 1;
    pthread_mutex_unlock(&st->lock);
    if (!atomic_exchange(&st->unavailable, 1))
        srv_log("store: database %s unavailable; retrying", srv_db_where(db));
    tl_failed = 1;
    conn_put(st, db);
    return NULL;
}

static void note_success(srv_store *st) {
    if (!tl_failed && atomic_load(&st->unavailable) && atomic_exchange(&st->unavailable, 0))
        srv_log("store: database reachable again");
}

static void log_db(srv_store *st, srv_db *db, const char *what) {
    int f = srv_db_failure(db);
    tl_failed = 1;
    int full = f == SRV_DB_FAIL_FULL;
    tl_failed_full |= full;
    if (f == SRV_DB_FAIL_GONE) {
        int i = conn_index(st, db);
        unsigned gen = atomic_fetch_add(&st->gone_gen, 1) + 1;
        pthread_mutex_lock(&st->lock);
        st->bad[i] = 1;
        st->seen_gen[i] = gen;
        st->last_try[i] = srv_monotonic();
        pthread_mutex_unlock(&st->lock);
        if (!atomic_exchange(&st->unavailable, 1))
            srv_log("store: database %s unavailable (%s: %s); retrying", srv_db_where(db), what,
                    srv_db_errmsg(db));
        return;
    }
    srv_log("store: %s: %s%s", what, srv_db_errmsg(db),
            full ? " (no space left for the database)" : "");
}

static srv_db *r_begin(srv_store *st) {
    return conn_usable(st);
}

static void r_end(srv_store *st, srv_db *db) {
    note_success(st);
    conn_put(st, db);
}

/* Write helpers: (SQLite: wlock) + a connection (+ BEGIN), and back. */
static srv_db *w_begin(srv_store *st, int transaction) {
    if (st->kind == SRV_DB_SQLITE) pthread_mutex_lock(&st->wlock);
    srv_db *db = conn_usable(st);
    if (db && transaction && srv_db_begin(db) != 0) {
        log_db(st, db, "begin");
        conn_put(st, db);
        db = NULL;
    }
    if (!db && st->kind == SRV_DB_SQLITE) pthread_mutex_unlock(&st->wlock);
    return db;
}

static void w_end(srv_store *st, srv_db *db, int transaction, int commit) {
    if (transaction) {
        if (commit) {
            if (srv_db_commit(db) != 0) {
                log_db(st, db, "commit");
                srv_db_rollback(db);
            }
        } else {
            srv_db_rollback(db);
        }
    }
    /* The storage state: a write that failed for space sets it, one that went in clears it. */
    if (tl_failed_full && !tl_small) {
        atomic_store(&st->full_at, (long long)(srv_monotonic() * 1e3));
        if (!atomic_exchange(&st->full, 1))
            srv_log("store: storage full: new jobs are refused (507) until there is space "
                    "again; finished results are kept and retried");
    } else if (commit && !tl_failed && !tl_small && atomic_exchange(&st->full, 0)) {
        srv_log("store: storage writable again");
    }
    tl_small = 0;
    note_success(st);
    conn_put(st, db);
    if (st->kind == SRV_DB_SQLITE) pthread_mutex_unlock(&st->wlock);
}

srv_stmt *srv_store_q_(srv_db *db, const char *sql, const char *types, ...) {
    srv_stmt *s = srv_db_prepare(db, sql);
    if (!s) return NULL;
    va_list ap;
    va_start(ap, types);
    for (int i = 0; types[i]; i++) {
        switch (types[i]) {
        case 's':
            srv_stmt_text(s, i + 1, va_arg(ap, const char *));
            break;
        case 'i':
            srv_stmt_int(s, i + 1, va_arg(ap, long long));
            break;
        case 'd':
            srv_stmt_double(s, i + 1, va_arg(ap, double));
            break;
        case 'z':
            srv_store_bind_summary_(s, i + 1, va_arg(ap, const char *));
            break;
        case 'b': {
            const void *p = va_arg(ap, const void *);
            size_t n = va_arg(ap, size_t);
            srv_stmt_blob(s, i + 1, p, n);
            break;
        }
        default:
            srv_stmt_null(s, i + 1);
            break;
        }
    }
    va_end(ap);
    return s;
}

long long srv_store_run_(srv_stmt *s) {
    if (!s) return -1;
    int rc;
    while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
    }
    long long n = rc == SRV_DB_DONE ? srv_stmt_changes(s) : -1;
    srv_stmt_free(s);
    return n;
}

/* Runs one parameterised write statement on its own (types as srv_store_q_). Returns
 * changes or -1. */
static long long vw_exec(srv_store *st, int small, const char *what, const char *sql,
                         const char *types, va_list ap) {
    srv_db *db = w_begin(st, 0);
    if (!db) return -1;
    srv_stmt *s = srv_db_prepare(db, sql);
    long long ret = -1;
    if (s) {
        for (int i = 0; types[i]; i++) {
            if (types[i] == 's')
                srv_stmt_text(s, i + 1, va_arg(ap, const char *));
            else if (types[i] == 'd')
                srv_stmt_double(s, i + 1, va_arg(ap, double));
            else
                srv_stmt_int(s, i + 1, va_arg(ap, long long));
        }
        ret = srv_store_run_(s);
    }
    if (ret < 0) log_db(st, db, what);
    if (small) tl_small = 1;
    w_end(st, db, 0, ret >= 0);
    return ret;
}

long long srv_store_w_exec_(srv_store *st, const char *what, const char *sql, const char *types,
                            ...) {
    va_list ap;
    va_start(ap, types);
    long long r = vw_exec(st, 1, what, sql, types, ap);
    va_end(ap);
    return r;
}

static int w_exec(srv_store *st, const char *what, const char *sql, const char *types, ...) {
    va_list ap;
    va_start(ap, types);
    long long r = vw_exec(st, 0, what, sql, types, ap);
    va_end(ap);
    return r < 0 ? -1 : (int)r;
}

/* The same for bookkeeping writes (progress, markers): they leave the full flag as it is. */
static int w_exec_small(srv_store *st, const char *what, const char *sql, const char *types, ...) {
    va_list ap;
    va_start(ap, types);
    long long r = vw_exec(st, 1, what, sql, types, ap);
    va_end(ap);
    return r < 0 ? -1 : (int)r;
}

srv_store *srv_store_open(const char *path, int nconns, char *err, size_t errlen) {
    if (nconns < 2) nconns = 2;
    srv_store *st = calloc(1, sizeof *st);
    if (!st) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    atomic_init(&st->full, 0);
    atomic_init(&st->full_at, 0);
    atomic_init(&st->gone_gen, 0);
    atomic_init(&st->unavailable, 0);
    snprintf(st->node, sizeof st->node, "local");
    st->lease_ms = 30000;
    pthread_mutex_init(&st->lock, NULL);
    pthread_mutex_init(&st->wlock, NULL);
    pthread_cond_init(&st->freed, NULL);
    st->conns = calloc((size_t)nconns, sizeof *st->conns);
    st->free_list = calloc((size_t)nconns, sizeof *st->free_list);
    st->bad = calloc((size_t)nconns, sizeof *st->bad);
    st->last_try = calloc((size_t)nconns, sizeof *st->last_try);
    st->seen_gen = calloc((size_t)nconns, sizeof *st->seen_gen);
    if (!st->conns || !st->free_list || !st->bad || !st->last_try || !st->seen_gen) {
        snprintf(err, errlen, "out of memory");
        goto fail;
    }
    for (int i = 0; i < nconns; i++) {
        srv_db *db = srv_db_open(path, err, errlen);
        if (!db) goto fail;
        st->conns[st->nconns++] = db;
        if (i > 0) continue;
        st->kind = srv_db_kind(db);
        if (st->kind == SRV_DB_SQLITE) {
            snprintf(st->folder, sizeof st->folder, "%s", path);
            char *slash = strrchr(st->folder, '/');
            if (slash && slash != st->folder)
                *slash = 0;
            else
                snprintf(st->folder, sizeof st->folder, "%s", slash ? "/" : ".");
        }
        const srv_db_migration *m =
            st->kind == SRV_DB_PG ? srv_migrations_pg : srv_migrations_sqlite;
        int n = st->kind == SRV_DB_PG ? srv_migrations_pg_n : srv_migrations_sqlite_n;
        if (srv_db_migrate(db, m, n, err, errlen)) goto fail;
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
    for (int i = 0; i < st->nconns; i++)
        srv_db_close(st->conns[i]);
    free(st->conns);
    free(st->free_list);
    free(st->bad);
    free(st->last_try);
    free(st->seen_gen);
    pthread_mutex_destroy(&st->lock);
    pthread_mutex_destroy(&st->wlock);
    pthread_cond_destroy(&st->freed);
    free(st);
}

int srv_store_shared(srv_store *st) {
    return st->kind == SRV_DB_PG;
}
int srv_store_unavailable(srv_store *st) {
    return atomic_load(&st->unavailable);
}
const char *srv_store_where(srv_store *st) {
    return st->nconns ? srv_db_where(st->conns[0]) : "";
}

const char *srv_store_skip_locked_(const srv_store *st) {
    return st->kind == SRV_DB_PG ? " FOR UPDATE SKIP LOCKED" : "";
}

void srv_store_lease_sql_(srv_store *st, srv_db *db, char *buf, size_t len) {
    snprintf(buf, len, "(%s + %lld)", srv_db_now_ms(db), st->lease_ms);
}

void srv_job_row_clear(srv_job_row *r) {
    free(r->label);
    free(r->input);
    free(r->error);
    free(r->summary);
    free(r->request);
    memset(r, 0, sizeof *r);
}

static char *col_dup(srv_stmt *s, int i) {
    const char *t = srv_stmt_col_text(s, i);
    return t ? strdup(t) : NULL;
}

static void col_copy(srv_stmt *s, int i, char *buf, size_t len) {
    const char *t = srv_stmt_col_text(s, i);
    snprintf(buf, len, "%s", t ? t : "");
}

/* The summary, n_samples, t0 and fs are the job's result set's (sqlite 0008; NULL until then). */
#define SET_COL(c) "(SELECT " c " FROM result_sets WHERE result_sets.seq = jobs.result_seq)"
#define JOB_COLS                                                                                   \
    "seq, id, state, progress, label, input, error, " SET_COL(                                     \
        "summary") ", created_at, "                                                                \
                   "started_at, finished_at, " SET_COL("n_samples") ", " SET_COL(                  \
                       "t0") ", " SET_COL("fs") ", run_seconds, study_seq, study_index, "          \
                                                "reused_from, "                                    \
                                                "(SELECT id FROM studies WHERE studies.seq = "     \
                                                "jobs.study_seq)"

static void read_row(srv_stmt *s, srv_job_row *r) {
    memset(r, 0, sizeof *r);
    r->seq = srv_stmt_col_int(s, 0);
    col_copy(s, 1, r->id, sizeof r->id);
    col_copy(s, 2, r->state, sizeof r->state);
    r->progress = srv_stmt_col_double(s, 3);
    r->label = col_dup(s, 4);
    r->input = col_dup(s, 5);
    r->error = col_dup(s, 6);
    r->summary = srv_store_col_summary_(s, 7);
    col_copy(s, 8, r->created_at, sizeof r->created_at);
    col_copy(s, 9, r->started_at, sizeof r->started_at);
    col_copy(s, 10, r->finished_at, sizeof r->finished_at);
    r->n_samples = srv_stmt_col_int(s, 11);
    r->t0 = srv_stmt_col_double(s, 12);
    r->fs = srv_stmt_col_double(s, 13);
    r->run_seconds = srv_stmt_col_double(s, 14);
    r->study_seq = srv_stmt_col_int(s, 15);
    r->study_index = srv_stmt_col_int(s, 16);
    r->reused_from = srv_stmt_col_int(s, 17);
    col_copy(s, 18, r->study_id, sizeof r->study_id);
    if (!r->label) r->label = strdup("");
    if (!r->input) r->input = strdup("{}");
}

int srv_store_full(srv_store *st) {
    if (!atomic_load(&st->full)) return 0;
    if (st->kind != SRV_DB_SQLITE) {
        /* The server's free space is not ours to see: cleared by the next write of results
         * that goes in (held results are retried every second), or, when nothing is held,
         * tentatively after SRV_STORE_FULL_RETRY s without a write failing for space (the
         * next job whose results do not fit sets it again; nothing is lost either way). */
        long long since = (long long)(srv_monotonic() * 1e3) - atomic_load(&st->full_at);
        if (since < (long long)(SRV_STORE_FULL_RETRY * 1e3)) return 1;
        if (atomic_exchange(&st->full, 0))
            srv_log("store: no write failed for space for %g s; taking jobs again",
                    SRV_STORE_FULL_RETRY);
        return 0;
    }
    struct statvfs v;
    if (statvfs(st->folder, &v) != 0) return 1;
    double free_bytes = (double)v.f_bavail * (double)v.f_frsize;
    double tenth = 0.1 * (double)v.f_blocks * (double)v.f_frsize;
    if (free_bytes >= (tenth < SRV_STORE_SPACE_BACK ? tenth : SRV_STORE_SPACE_BACK)) {
        if (atomic_exchange(&st->full, 0)) srv_log("store: storage has space again");
        return 0;
    }
    return 1;
}

/* The key lookup of an insert on db: SRV_EXISTS / SRV_CONFLICT / SRV_NOTFOUND, or SRV_DBERR
 * (not logged). */
static int key_lookup(srv_db *db, const char *idem_key, const char *input, char existing_id[40]) {
    srv_stmt *s = srv_store_q_(db, "SELECT id, input FROM jobs WHERE idem_key = ?", "s", idem_key);
    if (!s) return SRV_DBERR;
    int ret = SRV_DBERR;
    int rc = srv_stmt_step(s);
    if (rc == SRV_DB_ROW) {
        const char *in = srv_stmt_col_text(s, 1);
        col_copy(s, 0, existing_id, 40);
        ret = (in && !strcmp(in, input)) ? SRV_EXISTS : SRV_CONFLICT;
    } else if (rc == SRV_DB_DONE) {
        ret = SRV_NOTFOUND;
    }
    srv_stmt_free(s);
    return ret;
}

int srv_store_insert(srv_store *st, const srv_job_row *r, const char *idem_key,
                     char existing_id[40]) {
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_DBERR;
    int ret = SRV_DBERR;
    int keyed = idem_key && *idem_key;
    if (keyed) {
        ret = key_lookup(db, idem_key, r->input, existing_id);
        if (ret != SRV_NOTFOUND) goto done;
        ret = SRV_DBERR;
    }
    /* Another node may insert the same key between the lookup and here: the insert then
     * does nothing (ON CONFLICT waits for that transaction) and the key answers. */
    srv_stmt *s = srv_store_q_(db,
                               "INSERT INTO jobs (id, state, label, created_at, request, "
                               "input, idem_key) VALUES (?, 'queued', ?, ?, ?, ?, ?) "
                               "ON CONFLICT (idem_key) DO NOTHING",
                               "sssbss", r->id, r->label ? r->label : "", r->created_at,
                               r->request ? (const void *)r->request : (const void *)"",
                               r->request_len, r->input, keyed ? idem_key : NULL);
    long long ch = srv_store_run_(s);
    if (ch == 1)
        ret = SRV_OK;
    else if (ch == 0 && keyed)
        ret = key_lookup(db, idem_key, r->input, existing_id);
    if (ret == SRV_NOTFOUND) ret = SRV_DBERR;
done:
    if (ret == SRV_DBERR) log_db(st, db, "insert");
    w_end(st, db, 1, ret == SRV_OK);
    return ret;
}

int srv_store_insert_existing_only(srv_store *st, const char *idem_key, const char *input,
                                   char existing_id[40]) {
    srv_db *db = r_begin(st);
    if (!db) return SRV_DBERR;
    int ret = key_lookup(db, idem_key, input, existing_id);
    if (ret == SRV_DBERR) log_db(st, db, "insert lookup");
    r_end(st, db);
    return ret;
}

int srv_store_get(srv_store *st, const char *id, int with_request, srv_job_row *out) {
    srv_db *db = r_begin(st);
    if (!db) return SRV_DBERR;
    int ret = SRV_DBERR;
    srv_stmt *s = srv_store_q_(db, "SELECT " JOB_COLS ", request FROM jobs WHERE id = ?", "s", id);
    if (s) {
        int rc = srv_stmt_step(s);
        if (rc == SRV_DB_ROW) {
            read_row(s, out);
            if (with_request) {
                size_t n = 0;
                const void *b = srv_stmt_col_blob(s, 19, &n);
                out->request = malloc(n + 1);
                if (out->request) {
                    if (n) memcpy(out->request, b, n);
                    out->request[n] = 0;
                    out->request_len = n;
                }
            }
            ret = SRV_OK;
        } else if (rc == SRV_DB_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    if (ret == SRV_DBERR) log_db(st, db, "get");
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

int srv_store_list(srv_store *st, const char *state, long long before, int limit,
                   srv_job_row *rows) {
    srv_db *db = r_begin(st);
    if (!db) return -1;
    int n = -1;
    long long b = before > 0 ? before : INT64_MAX;
    srv_stmt *s = state ? srv_store_q_(db,
                                       "SELECT " JOB_COLS " FROM jobs WHERE seq < ? AND "
                                       "state = ? ORDER BY seq DESC LIMIT ?",
                                       "isi", b, state, (long long)limit)
                        : srv_store_q_(db,
                                       "SELECT " JOB_COLS " FROM jobs WHERE seq < ? "
                                       "ORDER BY seq DESC LIMIT ?",
                                       "ii", b, (long long)limit);
    if (s) {
        n = 0;
        int rc = SRV_DB_DONE;
        while (n < limit && (rc = srv_stmt_step(s)) == SRV_DB_ROW)
            read_row(s, &rows[n++]);
        if (rc == SRV_DB_ERR) {
            for (int i = 0; i < n; i++)
                srv_job_row_clear(&rows[i]);
            n = -1;
        }
    }
    if (n < 0) log_db(st, db, "list");
    srv_stmt_free(s);
    r_end(st, db);
    return n;
}

int srv_store_claim_one_(srv_store *st, const char *where, const char *id, const char *started_at,
                         char id_out[40], char **request, size_t *request_len, long long *claim,
                         const char *what) {
    *request = NULL;
    *request_len = 0;
    *claim = 0;
    srv_db *db = w_begin(st, 0);
    if (!db) return -1;
    char lease[160], sql[1200];
    srv_store_lease_sql_(st, db, lease, sizeof lease);
    snprintf(sql, sizeof sql, SRV_CLAIM_SET "WHERE %s RETURNING id, request, attempts", lease,
             where);
    srv_stmt *s = id ? srv_store_q_(db, sql, "sss", started_at, st->node, id)
                     : srv_store_q_(db, sql, "ss", started_at, st->node);
    int ret = -1;
    int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
    if (rc == SRV_DB_ROW) {
        const char *t = srv_stmt_col_text(s, 0);
        snprintf(id_out, 40, "%s", t ? t : "");
        size_t n = 0;
        const void *b = srv_stmt_col_blob(s, 1, &n);
        *claim = srv_stmt_col_int(s, 2);
        *request = malloc(n + 1);
        if (*request) {
            if (n) memcpy(*request, b, n);
            (*request)[n] = 0;
            *request_len = n;
        }
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
        }
        ret = rc == SRV_DB_DONE && *request ? 1 : -1;
    } else if (rc == SRV_DB_DONE) {
        ret = 0;
    }
    if (rc == SRV_DB_ERR) log_db(st, db, what);
    srv_stmt_free(s);
    tl_small = 1; /* bookkeeping: says nothing of the space results need */
    w_end(st, db, 0, ret >= 0);
    if (ret < 0 && *claim > 0) { /* out of memory after the claim went in: give it back */
        free(*request);
        *request = NULL;
        *request_len = 0;
        srv_store_requeue(st, id_out, *claim);
    }
    return ret;
}

/* The claim of a queued job by id, with this node's lease; the request comes back from the
 * same statement. */
int srv_store_claim(srv_store *st, const char *id, const char *started_at, char **request,
                    size_t *request_len, long long *claim) {
    char got[40];
    return srv_store_claim_one_(st, "id = ? AND state = 'queued'", id, started_at, got, request,
                                request_len, claim, "claim");
}

#define GUARD "id = ? AND state = 'running' AND node = ? AND attempts = ?"

int srv_store_progress(srv_store *st, const char *id, long long claim, double progress) {
    return w_exec_small(st, "progress", "UPDATE jobs SET progress = ? WHERE " GUARD, "dssi",
                        progress, id, st->node, claim);
}

int srv_store_past_cancelling(srv_store *st, const char *id, long long claim) {
    return w_exec_small(st, "past cancelling",
                        "UPDATE jobs SET progress = 1 WHERE " GUARD " AND cancel_requested = 0",
                        "ssi", id, st->node, claim);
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

int srv_store_succeed(srv_store *st, const char *id, long long claim, const char *finished_at,
                      const char *summary, double run_seconds, long long n, double t0, double fs,
                      int nsig, const float *signals, size_t nbins, const float *spectra,
                      const srv_tsa_blobs tsa[2]) {
    return srv_store_succeed_keep(st, id, claim, finished_at, summary, run_seconds, n, t0, fs, nsig,
                                  signals, nbins, spectra, tsa, SRV_KEEP_ALL, NULL, 0);
}

int srv_store_succeed_products(srv_store *st, const char *id, long long claim,
                               const char *finished_at, double run_seconds, const job_products *p) {
    srv_tsa_blobs blobs[2];
    for (int h = 0; h < 2; h++)
        blobs[h] = (srv_tsa_blobs){p->tsa[h].revolutions, p->tsa[h].points, p->tsa[h].data};
    return srv_store_succeed_keep(st, id, claim, finished_at, p->summary_text, run_seconds,
                                  (long long)p->n, p->t0, p->fs, DT_NSIGNALS, p->records, p->nbins,
                                  p->spectra, blobs, p->keep, p->ind,
                                  p->ind ? (size_t)API_IND_VECTOR : 0);
}

int srv_store_succeed_keep(srv_store *st, const char *id, long long claim, const char *finished_at,
                           const char *summary, double run_seconds, long long n, double t0,
                           double fs, int nsig, const float *signals, size_t nbins,
                           const float *spectra, const srv_tsa_blobs tsa[2],
                           unsigned long long keep, const double *ind, size_t nind) {
    srv_db *db = w_begin(st, 1);
    if (!db) return -1;
    int ret = -1;
    long long seq = 0, set = 0;
    srv_stmt *s = srv_db_prepare(db, "UPDATE jobs SET state = 'succeeded', progress = 1, "
                                     "finished_at = ?, run_seconds = ?, error = NULL, keep = ?, "
                                     "lease_until = NULL WHERE " GUARD " RETURNING seq");
    if (!s) goto done;
    srv_stmt_text(s, 1, finished_at);
    srv_stmt_double(s, 2, run_seconds);
    if (keep == SRV_KEEP_ALL)
        srv_stmt_null(s, 3);
    else
        srv_stmt_int(s, 3, (long long)keep);
    srv_stmt_text(s, 4, id);
    srv_stmt_text(s, 5, st->node);
    srv_stmt_int(s, 6, claim);
    int rc = srv_stmt_step(s);
    if (rc == SRV_DB_ROW) {
        seq = srv_stmt_col_int(s, 0);
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
        }
    }
    if (rc != SRV_DB_DONE) goto done;
    if (seq == 0) {
        ret = 0; /* cancelled, deleted, or claimed elsewhere meanwhile: drop the results */
        goto done;
    }
    srv_stmt_free(s);
    /* The job's result set (its physics key recorded by srv_store_reuse, if any). */
    s = srv_db_prepare(db, "INSERT INTO result_sets (origin, physics, keep, summary, "
                           "indicators, n_samples, t0, fs) SELECT seq, physics, keep, ?, ?, "
                           "?, ?, ? FROM jobs WHERE seq = ? RETURNING seq");
    if (!s) goto done;
    srv_store_bind_summary_(s, 1, summary);
    srv_store_bind_doubles_(s, 2, ind, nind);
    srv_stmt_int(s, 3, n);
    srv_stmt_double(s, 4, t0);
    srv_stmt_double(s, 5, fs);
    srv_stmt_int(s, 6, seq);
    rc = srv_stmt_step(s);
    if (rc == SRV_DB_ROW) {
        set = srv_stmt_col_int(s, 0);
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
        }
    }
    if (rc != SRV_DB_DONE || set == 0) goto done;
    srv_stmt_free(s);
    s = NULL;
    if (srv_store_run_(
            srv_store_q_(db, "UPDATE jobs SET result_seq = ? WHERE seq = ?", "ii", set, seq)) != 1)
        goto done;
    s = srv_db_prepare(db, "INSERT INTO results (set_seq, signal, kind, data) VALUES "
                           "(?, ?, ?, ?)");
    if (!s) goto done;
    for (int kind = 0; kind < 2; kind++) {
        size_t len = kind ? nbins : (size_t)n;
        const float *base = kind ? spectra : signals;
        for (int i = 0; i < nsig; i++) {
            if (!(keep >> i & 1)) continue;
            float *tmp;
            const void *bytes = le_floats(base + (size_t)i * len, len, &tmp);
            srv_stmt_reset(s);
            srv_stmt_int(s, 1, set);
            srv_stmt_int(s, 2, i);
            srv_stmt_int(s, 3, kind);
            srv_stmt_blob(s, 4, bytes, len * sizeof(float));
            rc = srv_stmt_step(s);
            free(tmp);
            if (rc != SRV_DB_DONE) goto done;
        }
    }
    srv_stmt_free(s);
    s = NULL;
    if (tsa) {
        s = srv_db_prepare(db, "INSERT INTO tsa (set_seq, signal, shaft, revolutions, points, "
                               "data) VALUES (?, ?, ?, ?, ?, ?)");
        if (!s) goto done;
    }
    for (int h = 0; tsa && h < 2; h++) {
        if (!tsa[h].data) continue;
        const size_t len = tsa[h].points;
        for (int i = 0; i < nsig; i++) {
            if (!(keep >> i & 1)) continue;
            float *tmp;
            const void *bytes = le_floats(tsa[h].data + (size_t)i * len, len, &tmp);
            srv_stmt_reset(s);
            srv_stmt_int(s, 1, set);
            srv_stmt_int(s, 2, i);
            srv_stmt_int(s, 3, h);
            srv_stmt_int(s, 4, tsa[h].revolutions);
            srv_stmt_int(s, 5, (long long)len);
            srv_stmt_blob(s, 6, bytes, len * sizeof(float));
            rc = srv_stmt_step(s);
            free(tmp);
            if (rc != SRV_DB_DONE) goto done;
        }
    }
    ret = 1;
done:
    if (ret < 0) log_db(st, db, "succeed");
    srv_stmt_free(s);
    w_end(st, db, 1, ret == 1);
    return ret;
}

int srv_store_end(srv_store *st, const char *id, long long claim, const char *state,
                  const char *error, const char *finished_at, double run_seconds) {
    return w_exec(st, "end",
                  "UPDATE jobs SET state = ?, error = ?, finished_at = ?, run_seconds = ?, "
                  "lease_until = NULL WHERE " GUARD,
                  "sssdssi", state, error, finished_at, run_seconds, id, st->node, claim);
}

int srv_store_cancel_queued(srv_store *st, const char *id, const char *finished_at) {
    return w_exec(st, "cancel",
                  "UPDATE jobs SET state = 'cancelled', finished_at = ?, "
                  "error = 'cancelled before it started' WHERE id = ? AND state = 'queued'",
                  "ss", finished_at, id);
}

int srv_store_requeue(srv_store *st, const char *id, long long claim) {
    return w_exec(st, "requeue",
                  "UPDATE jobs SET state = 'queued', progress = 0, started_at = NULL, "
                  "node = NULL, lease_until = NULL WHERE " GUARD,
                  "ssi", id, st->node, claim);
}

int srv_store_delete(srv_store *st, const char *id) {
    srv_db *db = w_begin(st, 1);
    if (!db) return -1;
    /* A study's jobs go with their study only (srv_store_study_delete). */
    long long ch = srv_store_delete_jobs_(st, db, "id = ?1 AND study_seq IS NULL", id, 0);
    int ret = ch < 0 ? -1 : ch > 0;
    if (ret == 0) {
        srv_stmt *s = srv_store_q_(db, "SELECT study_seq FROM jobs WHERE id = ?", "s", id);
        int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
        if (rc == SRV_DB_ROW)
            ret = SRV_STORE_STUDY_JOB;
        else if (rc != SRV_DB_DONE)
            ret = -1;
        srv_stmt_free(s);
    }
    if (ret < 0) log_db(st, db, "delete");
    w_end(st, db, 1, ret >= 0);
    return ret;
}

int srv_store_recover(srv_store *st, void (*fn)(const char *id, void *ctx), void *ctx) {
    if (st->kind == SRV_DB_PG) {
        /* Shared: other nodes' running jobs are theirs; only lapsed leases come back. */
        return srv_store_rescue(st) < 0 ? -1 : 0;
    }
    /* One node: whatever ran when it stopped was interrupted. A cancel asked meanwhile (or
     * a study cancelled) wins over running it again. */
    char now[32];
    srv_now_rfc3339(now);
    if (w_exec(st, "recover",
               "UPDATE jobs SET state = 'cancelled', error = 'cancelled by request', "
               "finished_at = ?, node = NULL, lease_until = NULL WHERE state = 'running' AND "
               "cancel_requested <> 0",
               "s", now) < 0)
        return -1;
    int back = w_exec(st, "recover",
                      "UPDATE jobs SET state = 'queued', progress = 0, started_at = NULL, "
                      "node = NULL, lease_until = NULL WHERE state = 'running'",
                      "");
    if (back < 0) return -1;
    if (back > 0) srv_log("store: %d interrupted job(s) back to queued", back);
    /* A study cancelled while its job ran: that job ends cancelled, not queued again. */
    if (w_exec(st, "recover",
               "UPDATE jobs SET state = 'cancelled', error = 'study cancelled' WHERE "
               "state = 'queued' AND study_seq IN (SELECT seq FROM studies WHERE "
               "cancelled <> 0)",
               "") < 0)
        return -1;
    srv_db *db = r_begin(st);
    if (!db) return -1;
    int n = -1;
    /* Study jobs stay in the store: the workers claim them from there (srv_store_claim_next). */
    srv_stmt *s = srv_db_prepare(db, "SELECT id FROM jobs WHERE state = 'queued' AND "
                                     "study_seq IS NULL ORDER BY seq");
    if (s) {
        n = 0;
        int rc;
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
            fn(srv_stmt_col_text(s, 0), ctx);
            n++;
        }
        if (rc != SRV_DB_DONE) n = -1;
    }
    if (n < 0) log_db(st, db, "recover");
    srv_stmt_free(s);
    r_end(st, db);
    return n;
}

/* The result set of job ? (results/tsa rows are keyed by it). */
#define RESULT_SEQ "(SELECT result_seq FROM jobs WHERE seq = ?)"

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

/* One float blob (and an integer beside it) of a query with parameters (seq, a, b). */
static int read_floats(srv_store *st, const char *what, const char *sql, long long seq, int a,
                       int b, float **out, size_t *n, long long *extra) {
    *out = NULL;
    *n = 0;
    srv_db *db = r_begin(st);
    if (!db) return SRV_DBERR;
    int ret = SRV_DBERR;
    srv_stmt *s = srv_store_q_(db, sql, "iii", seq, (long long)a, (long long)b);
    if (s) {
        int rc = srv_stmt_step(s);
        if (rc == SRV_DB_ROW) {
            size_t bytes = 0;
            const unsigned char *p = srv_stmt_col_blob(s, 0, &bytes);
            size_t cnt = bytes / sizeof(float);
            float *v = blob_floats(p, cnt);
            if (v) {
                *out = v;
                *n = cnt;
                if (extra) *extra = srv_stmt_col_int(s, 1);
                ret = SRV_OK;
            }
        } else if (rc == SRV_DB_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    if (ret == SRV_DBERR) log_db(st, db, what);
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

int srv_store_blob(srv_store *st, long long seq, int signal, int kind, float **out, size_t *n) {
    return read_floats(st, "blob",
                       "SELECT data FROM results WHERE set_seq = " RESULT_SEQ " AND "
                       "signal = ? AND kind = ?",
                       seq, signal, kind, out, n, NULL);
}

int srv_store_tsa(srv_store *st, long long seq, int signal, int shaft, float **out, size_t *n,
                  long *revolutions) {
    long long rev = 0;
    int ret = read_floats(st, "tsa",
                          "SELECT data, revolutions FROM tsa WHERE set_seq = " RESULT_SEQ
                          " AND signal = ? AND shaft = ?",
                          seq, signal, shaft, out, n, &rev);
    *revolutions = (long)rev;
    return ret;
}

int srv_store_tsa_each(srv_store *st, long long seq,
                       void (*fn)(int signal, int shaft, long revolutions, const float *v, size_t n,
                                  void *ctx),
                       void *ctx) {
    srv_db *db = r_begin(st);
    if (!db) return -1;
    int rows = -1;
    srv_stmt *s = srv_store_q_(db,
                               "SELECT signal, shaft, revolutions, data FROM tsa WHERE "
                               "set_seq = " RESULT_SEQ,
                               "i", seq);
    if (s) {
        rows = 0;
        int rc;
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
            size_t bytes = 0;
            const unsigned char *p = srv_stmt_col_blob(s, 3, &bytes);
            size_t cnt = bytes / sizeof(float);
            float *v = blob_floats(p, cnt);
            if (!v) {
                rows = -1;
                break;
            }
            fn((int)srv_stmt_col_int(s, 0), (int)srv_stmt_col_int(s, 1),
               (long)srv_stmt_col_int(s, 2), v, cnt, ctx);
            free(v);
            rows++;
        }
        if (rc == SRV_DB_ERR) rows = -1;
    }
    if (rows < 0) log_db(st, db, "tsa_each");
    srv_stmt_free(s);
    r_end(st, db);
    return rows;
}

int srv_store_counts(srv_store *st, long long counts[SRV_NSTATES]) {
    memset(counts, 0, SRV_NSTATES * sizeof counts[0]);
    srv_db *db = r_begin(st);
    if (!db) return -1;
    int ret = -1;
    srv_stmt *s = srv_db_prepare(db, "SELECT state, count(*) FROM jobs GROUP BY state");
    if (s) {
        int rc;
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
            const char *name = srv_stmt_col_text(s, 0);
            for (int i = 0; i < SRV_NSTATES; i++)
                if (name && !strcmp(name, srv_state_names[i])) counts[i] = srv_stmt_col_int(s, 1);
        }
        if (rc == SRV_DB_DONE) ret = 0;
    }
    if (ret < 0) log_db(st, db, "counts");
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

long long srv_store_result_bytes(srv_store *st, long long seq) {
    srv_db *db = r_begin(st);
    if (!db) return -1;
    long long total = -1;
    srv_stmt *s = srv_store_q_(db,
                               "SELECT CAST(sum(length(data)) AS BIGINT) FROM results WHERE "
                               "set_seq = " RESULT_SEQ,
                               "i", seq);
    if (s && srv_stmt_step(s) == SRV_DB_ROW) total = srv_stmt_col_int(s, 0);
    if (total < 0) log_db(st, db, "result bytes");
    srv_stmt_free(s);
    r_end(st, db);
    return total;
}

long long srv_store_db_bytes(srv_store *st) {
    srv_db *db = r_begin(st);
    if (!db) return -1;
    long long b = srv_db_bytes(db);
    r_end(st, db);
    return b;
}

/* ---- for store_studies.c and store_nodes.c (store_internal.h) ---- */
srv_db *srv_store_r_begin_(srv_store *st) {
    return r_begin(st);
}
void srv_store_r_end_(srv_store *st, srv_db *db) {
    r_end(st, db);
}
srv_db *srv_store_w_begin_(srv_store *st, int transaction) {
    return w_begin(st, transaction);
}
void srv_store_w_end_(srv_store *st, srv_db *db, int transaction, int commit) {
    w_end(st, db, transaction, commit);
}
void srv_store_log_db_(srv_store *st, srv_db *db, const char *what) {
    log_db(st, db, what);
}
void srv_store_read_row_(srv_stmt *s, srv_job_row *r) {
    read_row(s, r);
}
const char *const srv_store_job_cols_ = JOB_COLS;
