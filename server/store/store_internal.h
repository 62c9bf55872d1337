/* store_internal: what the store's files share (not for other modules): the store's struct,
 * the connection pool and the one-writer lock of SQLite (store_pool.c), statement helpers,
 * the column codecs (store_codec.c), the job columns (store_jobs.c). */
#ifndef SRV_STORE_INTERNAL_H
#define SRV_STORE_INTERNAL_H
#include "db.h"
#include "store.h"
#include <pthread.h>
#include <stdatomic.h>

struct srv_store {
    int kind;             /* SRV_DB_SQLITE or SRV_DB_PG */
    pthread_mutex_t lock; /* guards the free list */
    pthread_cond_t freed;
    pthread_mutex_t wlock; /* SQLite: one writer at a time (PostgreSQL: none needed) */
    int nconns, nfree;
    srv_db **conns, **free_list;
    /* per connection (index in conns): lost (SRV_DB_FAIL_GONE) and when we last tried it */
    int *bad;
    double *last_try;
    /* Outages seen (a statement failed with SRV_DB_FAIL_GONE), and per connection the count
     * it was last checked at: an idle connection from before an outage looks fine to libpq
     * until used, so it is probed once (SELECT 1) before its next use. */
    atomic_uint gone_gen;
    unsigned *seen_gen;
    atomic_int full;        /* a write failed for lack of space; cleared by a write that went
                               in, or (SQLite) when the folder has room again */
    atomic_llong full_at;   /* srv_monotonic() ms of the last write that failed for space */
    atomic_int unavailable; /* the database could not be reached on the last call */
    char folder[1024];      /* SQLite: of the database file, for statvfs */
    /* This node: "local" and 30 s until srv_store_node_register (store_nodes.c). */
    char node[40];
    char node_host[128], node_started[32]; /* the nodes row's, while it is this process's */
    long long lease_ms;
    int registered;
};

/* The next w_end of this thread ends a small bookkeeping write (store_pool.c, tl_small). */
void srv_store_w_small_(void);
/* A connection for reads: NULL when the database cannot be reached (logged). */
srv_db *srv_store_r_begin_(srv_store *st);
void srv_store_r_end_(srv_store *st, srv_db *db);
/* A connection for writes (SQLite: under wlock) and with transaction a BEGIN; NULL when that
 * failed. w_end commits (commit) or rolls back, keeps the full flag, releases. */
srv_db *srv_store_w_begin_(srv_store *st, int transaction);
void srv_store_w_end_(srv_store *st, srv_db *db, int transaction, int commit);
/* Logs the connection's last failure and notes it for w_end/r_end (full, unavailable). */
void srv_store_log_db_(srv_store *st, srv_db *db, const char *what);

/* Prepares sql on db and binds its parameters in order by types: 's' text (NULL: NULL),
 * 'i' long long, 'd' double, 'b' blob (const void *, size_t), 'z' summary (const char *,
 * deflated, NULL: NULL), 'n' NULL. NULL on failure (not logged). */
srv_stmt *srv_store_q_(srv_db *db, const char *sql, const char *types, ...);
/* Steps a statement without result rows to its end: changes, or -1. Frees it. */
long long srv_store_run_(srv_stmt *s);
/* One whole write statement on its own connection (w_begin/w_end without a transaction):
 * changes, or -1 (logged as what). */
long long srv_store_w_exec_(srv_store *st, const char *what, const char *sql, const char *types,
                            ...);
/* The same, the full flag kept (a bookkeeping write: progress, markers) ... */
long long srv_store_w_exec_small_(srv_store *st, const char *what, const char *sql,
                                  const char *types, ...);
/* ... or judged by it (a write of what jobs need room for). */
long long srv_store_w_exec_full_(srv_store *st, const char *what, const char *sql,
                                 const char *types, ...);
/* The status of a write statement from its changes (the helpers above): SRV_ERROR when it
 * failed, `none` when it changed no row (SRV_LOST for a write guarded by a claim,
 * SRV_NOTFOUND otherwise), else SRV_OK. */
static inline srv_status srv_store_changed_(long long changes, srv_status none) {
    return changes < 0 ? SRV_ERROR : changes == 0 ? none : SRV_OK;
}
/* What every write about a running job is guarded by: its claim (id, node, claim number). */
#define SRV_STORE_GUARD "id = ? AND state = 'running' AND node = ? AND attempts = ?"

void srv_store_read_row_(srv_stmt *s, srv_job_row *r);
extern const char *const srv_store_job_cols_;
/* " FOR UPDATE SKIP LOCKED" on PostgreSQL (claims by several nodes), "" on SQLite. */
const char *srv_store_skip_locked_(const srv_store *st);
/* What every claim sets (queued -> running with this node's lease): the statement's format
 * takes the lease expression (srv_store_lease_sql_) for its %s, and started_at and the node
 * as its first two parameters. */
#define SRV_CLAIM_SET                                                                              \
    "UPDATE jobs SET state = 'running', started_at = ?, progress = 0, "                            \
    "attempts = attempts + 1, node = ?, lease_until = %s, cancel_requested = 0 "
/* Claims the one queued job `where` picks (SQL after WHERE; with id, one `?` bound to it)
 * and hands back its id, request and claim number. SRV_OK, SRV_NOTFOUND none, SRV_ERROR
 * store error or out of memory (a claim that went in is given back). what: for the log. */
srv_status srv_store_claim_one_(srv_store *st, const char *where, const char *id,
                                const char *started_at, char id_out[40], char **request,
                                size_t *request_len, long long *claim, const char *what);
/* The SQL of "lease_until" for a claim now: now_ms + this node's lease (a literal). */
void srv_store_lease_sql_(srv_store *st, srv_db *db, char *buf, size_t len);

/* Inside a write transaction on db: deletes the jobs `where` picks (SQL after WHERE with
 * one parameter ?1: text when text is not NULL, else num) and then every result set of
 * theirs that no other job refers to, with its results and TSA. No scan per deleted row:
 * two index range scans and one lookup per set. Jobs deleted, or -1 (logged). */
long long srv_store_delete_jobs_(srv_store *st, srv_db *db, const char *where, const char *text,
                                 long long num);
/* A job's summary JSON in the summary column: deflated (zlib) as a BLOB of 4 bytes of its
 * length (little-endian) and the stream, ~4x smaller than the text (41 kB -> 10 kB with
 * every signal's diagnostics); a TEXT value (SQLite rows written before) is read as it is.
 * col: new memory (free()), NULL when NULL or damaged. */
void srv_store_bind_summary_(srv_stmt *s, int i, const char *summary);
char *srv_store_col_summary_(srv_stmt *s, int i);
/* n doubles as a float64 little-endian blob (NULL or n = 0: NULL); and back: new memory
 * (free()) with *n, NULL when the column is NULL or not a whole number of doubles. */
void srv_store_bind_doubles_(srv_stmt *s, int i, const double *v, size_t n);
double *srv_store_col_doubles_(srv_stmt *s, int i, size_t *n);
#endif
