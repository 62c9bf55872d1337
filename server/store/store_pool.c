/* store_pool: the store's connections, transactions and statement helpers, its open and
 * close, and the flags of its health (full, unavailable). The store's design is in store.h;
 * what the other store files share is in store_internal.h.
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
 * Unreachable database (PostgreSQL): a call on a lost connection fails at once
 * (SRV_ERROR) and srv_store_unavailable says so; the connection is tried again (reconnect)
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
long long srv_store_w_exec_small_(srv_store *st, const char *what, const char *sql,
                                  const char *types, ...) {
    va_list ap;
    va_start(ap, types);
    long long r = vw_exec(st, 1, what, sql, types, ap);
    va_end(ap);
    return r;
}
long long srv_store_w_exec_full_(srv_store *st, const char *what, const char *sql,
                                 const char *types, ...) {
    va_list ap;
    va_start(ap, types);
    long long r = vw_exec(st, 0, what, sql, types, ap);
    va_end(ap);
    return r;
}
