/* store_studies: studies (migration 0003), on either engine through db.h. Design in
 * store.h.
 *
 * A study is one row of studies plus one small row of jobs per job (study_seq, study_index;
 * request and input empty: the worker regenerates a job's body from the study's input by
 * index). POST inserts them all in one transaction, BATCH rows per statement run (one
 * prepared statement reset per batch), so 100 000 rows take about a second on SQLite and a
 * few on PostgreSQL, and a study is either wholly accepted or not at all. The queue of study jobs
 * is the jobs table itself: srv_store_claim_next picks and claims the next queued job in one UPDATE
 * ... WHERE seq = (SELECT ... LIMIT 1), round robin between studies by study_seq (index jobs_queue
 * (state, study_seq, seq) makes each pick an index range scan); on PostgreSQL the pick skips rows
 * other nodes are claiming (FOR UPDATE SKIP LOCKED). Reuse: jobs carry a physics key (SHA-256 of
 * the canonical input without the label), and so does the result set a job stores when it succeeds;
 * a job whose key matches a set that kept what it needs refers to that set (jobs.result_seq)
 * instead of running, and a twin of a job still running waits for it (srv_store_reuse: SRV_BUSY).
 * Deleting jobs deletes the sets no job refers to any more (srv_store_delete_jobs_): nothing is
 * handed over. */
#include "store_internal.h"
#include "util.h"
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define r_begin srv_store_r_begin_
#define r_end srv_store_r_end_
#define w_begin srv_store_w_begin_
#define w_end srv_store_w_end_
#define log_db srv_store_log_db_
#define q srv_store_q_
#define run srv_store_run_

void srv_study_row_clear(srv_study_row *r) {
    free(r->label);
    free(r->input);
    memset(r, 0, sizeof *r);
}

static void copy_text(srv_stmt *s, int i, char *buf, size_t len) {
    const char *t = srv_stmt_col_text(s, i);
    snprintf(buf, len, "%s", t ? t : "");
}

static char *dup_text(srv_stmt *s, int i) {
    const char *t = srv_stmt_col_text(s, i);
    return strdup(t ? t : "");
}

/* SQLite's page cache of a connection while it writes a whole study (KiB, negative = KiB in
 * SQLite): 100 000 rows touch ~6 indexes, one of them (id) at random places; with the
 * default 2 MB the pages thrash. Set back to the default afterwards. */
#define BIG_CACHE "PRAGMA cache_size = -131072"
#define SMALL_CACHE "PRAGMA cache_size = -2000"

/* Rows of study jobs per INSERT statement (2 parameters each, after 4 shared). */
#define BATCH 256

/* The INSERT of `rows` study jobs. New memory, NULL when out of memory. */
static char *batch_sql(int rows) {
    static const char head[] = "INSERT INTO jobs (id, state, label, created_at, request, "
                               "input, study_seq, study_index) VALUES ";
    size_t cap = sizeof head + (size_t)rows * 64, len = sizeof head - 1;
    char *sql = malloc(cap);
    if (!sql) return NULL;
    memcpy(sql, head, len);
    for (int j = 0; j < rows; j++)
        len += (size_t)snprintf(sql + len, cap - len, "%s(?%d, 'queued', ?1, ?2, ?3, '', ?4, ?%d)",
                                j ? ", " : "", 5 + 2 * j, 6 + 2 * j);
    return sql;
}

/* The study created with idem_key: SRV_EXISTS (same input) / SRV_CONFLICT with its id, or
 * SRV_NOTFOUND, SRV_ERROR. */
static srv_status study_key_lookup(srv_db *db, const char *idem_key, const char *input,
                                   char existing_id[40]) {
    srv_stmt *s = q(db, "SELECT id, input FROM studies WHERE idem_key = ?", "s", idem_key);
    if (!s) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
    int rc = srv_stmt_step(s);
    if (rc == SRV_DB_ROW) {
        const char *in = srv_stmt_col_text(s, 1);
        copy_text(s, 0, existing_id, 40);
        ret = in && !strcmp(in, input) ? SRV_EXISTS : SRV_CONFLICT;
    } else if (rc == SRV_DB_DONE) {
        ret = SRV_NOTFOUND;
    }
    srv_stmt_free(s);
    return ret;
}

srv_status srv_store_study_insert(srv_store *st, const srv_study_row *r, long long njobs,
                                  long long nbase) {
    return srv_store_study_insert_keyed(st, r, njobs, nbase, NULL, NULL);
}

srv_status srv_store_study_insert_keyed(srv_store *st, const srv_study_row *r, long long njobs,
                                        long long nbase, const char *idem_key,
                                        char existing_id[40]) {
    srv_db *db = w_begin(st, 0);
    if (!db) return SRV_ERROR;
    const int keyed = idem_key && *idem_key;
    srv_status ret = SRV_ERROR;
    if (keyed && (ret = study_key_lookup(db, idem_key, r->input, existing_id)) != SRV_NOTFOUND) {
        if (ret == SRV_ERROR) log_db(st, db, "study insert lookup");
        w_end(st, db, 0, 0);
        return ret;
    }
    ret = SRV_ERROR;
    int sqlite = srv_db_kind(db) == SRV_DB_SQLITE;
    if (sqlite) srv_db_exec(db, BIG_CACHE);
    int ok = 0, began = srv_db_begin(db) == 0, taken = 0;
    srv_stmt *s = NULL;
    if (!began) goto done;
    const char *label = r->label ? r->label : "";
    /* Another node may insert the same key meanwhile: the insert then waits for its
     * transaction and does nothing (no row returned), and the key answers. */
    s = q(db,
          "INSERT INTO studies (id, label, created_at, input, njobs, keep, idem_key) VALUES "
          "(?, ?, ?, ?, ?, ?, ?) ON CONFLICT (idem_key) DO NOTHING RETURNING seq",
          "ssssiis", r->id, label, r->created_at, r->input, njobs + nbase, (long long)r->keep,
          keyed ? idem_key : NULL);
    int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
    if (rc == SRV_DB_DONE && keyed) taken = 1;
    if (rc != SRV_DB_ROW) goto done;
    long long sseq = srv_stmt_col_int(s, 0);
    if (srv_stmt_step(s) != SRV_DB_DONE) goto done;
    srv_stmt_free(s);
    s = NULL;
    /* Job ids: one random 80-bit prefix per study and the row's number in 48 bits, so the
     * rows go into the id index in order (random ids cost a random b-tree descent each). */
    char prefix[40];
    srv_new_id(prefix);
    /* The baseline first: it is what every comparison needs. Rows go BATCH to a statement
     * (the constants bound once as ?1-?4, each row's id and index after them): one round
     * trip per BATCH rows on PostgreSQL, and fewer statement runs on SQLite. */
    long long total = njobs + nbase, done_rows = 0;
    int prepared_rows = 0;
    char *sql = NULL;
    while (done_rows < total) {
        int rows = total - done_rows < BATCH ? (int)(total - done_rows) : BATCH;
        if (rows != prepared_rows) {
            srv_stmt_free(s);
            s = NULL;
            free(sql);
            sql = batch_sql(rows);
            if (!sql || !(s = srv_db_prepare(db, sql))) break;
            prepared_rows = rows;
        }
        srv_stmt_reset(s);
        srv_stmt_text(s, 1, label);
        srv_stmt_text(s, 2, r->created_at);
        srv_stmt_blob(s, 3, "", 0);
        srv_stmt_int(s, 4, sseq);
        for (int j = 0; j < rows; j++) {
            long long k = done_rows + j - nbase; /* baseline replicate r: k = -1-r */
            char id[40];
            snprintf(id, sizeof id, "%.20s%012llx", prefix, (unsigned long long)(k + nbase));
            srv_stmt_text(s, 5 + 2 * j, id);
            srv_stmt_int(s, 6 + 2 * j, k);
        }
        if (srv_stmt_step(s) != SRV_DB_DONE) break;
        done_rows += rows;
    }
    free(sql);
    if (done_rows < total) goto done;
    ok = 1;
done:
    srv_stmt_free(s);
    if (ok && srv_db_commit(db) != 0) ok = 0;
    if (!ok) {
        if (!taken) log_db(st, db, "study insert");
        if (began) srv_db_rollback(db);
    }
    if (sqlite) srv_db_exec(db, SMALL_CACHE);
    if (ok)
        ret = SRV_OK;
    else if (taken && (ret = study_key_lookup(db, idem_key, r->input, existing_id)) == SRV_NOTFOUND)
        ret = SRV_ERROR;
    w_end(st, db, 0, ok); /* the transaction is over: only the lock and the connection */
    return ret;
}

#define STUDY_COLS "seq, id, label, created_at, input, njobs, keep, cancelled"

static void read_study(srv_stmt *s, srv_study_row *r) {
    memset(r, 0, sizeof *r);
    r->seq = srv_stmt_col_int(s, 0);
    copy_text(s, 1, r->id, sizeof r->id);
    r->label = dup_text(s, 2);
    copy_text(s, 3, r->created_at, sizeof r->created_at);
    r->input = dup_text(s, 4);
    r->njobs = srv_stmt_col_int(s, 5);
    r->keep = (unsigned long long)srv_stmt_col_int(s, 6);
    r->cancelled = srv_stmt_col_int(s, 7) != 0;
}

srv_status srv_store_study_get(srv_store *st, const char *id, long long seq, srv_study_row *out) {
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
    srv_stmt *s = id ? q(db, "SELECT " STUDY_COLS " FROM studies WHERE id = ?", "s", id)
                     : q(db, "SELECT " STUDY_COLS " FROM studies WHERE seq = ?", "i", seq);
    if (s) {
        int rc = srv_stmt_step(s);
        if (rc == SRV_DB_ROW) {
            read_study(s, out);
            ret = SRV_OK;
        } else if (rc == SRV_DB_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    if (ret == SRV_ERROR) log_db(st, db, "study get");
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

srv_status srv_store_study_list(srv_store *st, long long before, int limit, srv_study_row *rows,
                                int *count) {
    *count = 0;
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    int n = -1;
    srv_stmt *s = q(db,
                    "SELECT " STUDY_COLS " FROM studies WHERE seq < ? ORDER BY seq DESC "
                    "LIMIT ?",
                    "ii", before > 0 ? before : INT64_MAX, (long long)limit);
    if (s) {
        n = 0;
        int rc = SRV_DB_DONE;
        while (n < limit && (rc = srv_stmt_step(s)) == SRV_DB_ROW)
            read_study(s, &rows[n++]);
        if (rc == SRV_DB_ERR) {
            for (int i = 0; i < n; i++)
                srv_study_row_clear(&rows[i]);
            n = -1;
        }
    }
    if (n < 0) log_db(st, db, "study list");
    srv_stmt_free(s);
    r_end(st, db);
    if (n < 0) return SRV_ERROR;
    *count = n;
    return SRV_OK;
}

srv_status srv_store_study_progress(srv_store *st, long long seq, srv_study_progress *p) {
    memset(p, 0, sizeof *p);
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
    srv_stmt *s = q(db,
                    "SELECT state, count(*), min(started_at), max(finished_at), "
                    "coalesce(sum(run_seconds), 0) FROM jobs WHERE study_seq = ? GROUP BY "
                    "state",
                    "i", seq);
    if (s) {
        int rc;
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
            const char *name = srv_stmt_col_text(s, 0);
            int running = name && !strcmp(name, "running");
            for (int i = 0; i < SRV_NSTATES; i++)
                if (name && !strcmp(name, srv_state_names[i]))
                    p->counts[i] = srv_stmt_col_int(s, 1);
            char a[32], b[32];
            copy_text(s, 2, a, sizeof a);
            copy_text(s, 3, b, sizeof b);
            if (a[0] && (!p->first_started[0] || strcmp(a, p->first_started) < 0))
                memcpy(p->first_started, a, sizeof a);
            if (b[0] && strcmp(b, p->last_finished) > 0) memcpy(p->last_finished, b, sizeof b);
            if (name && !running) p->run_seconds += srv_stmt_col_double(s, 4);
        }
        if (rc == SRV_DB_DONE) ret = SRV_OK;
    }
    if (ret != SRV_OK) log_db(st, db, "study progress");
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

/* One statement with an int64 parameter ?1 and, when t is not NULL, a text ?2; changes or
 * -1 (logged). */
static int exec1(srv_store *st, srv_db *db, const char *sql, long long v, const char *t) {
    long long ret = run(t ? q(db, sql, "is", v, t) : q(db, sql, "i", v));
    if (ret < 0) log_db(st, db, sql);
    return ret < 0 ? -1 : (int)ret;
}

srv_status srv_store_study_cancel(srv_store *st, long long seq, const char *finished_at,
                                  int *cancelled) {
    if (cancelled) *cancelled = 0;
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    /* Only while a job of it is still to finish: a finished study keeps its state. */
    int n = exec1(st, db,
                  "UPDATE studies SET cancelled = 1 WHERE seq = ?1 AND EXISTS (SELECT 1 FROM "
                  "jobs WHERE study_seq = ?1 AND state IN ('queued', 'running'))",
                  seq, NULL);
    if (n == 0) {
        w_end(st, db, 1, 0);
        return SRV_CONFLICT;
    }
    /* Its running jobs on other nodes: their owners' heartbeats see it. */
    if (n >= 0)
        n = exec1(st, db,
                  "UPDATE jobs SET cancel_requested = 1 WHERE study_seq = ? AND "
                  "state = 'running'",
                  seq, NULL);
    if (n >= 0)
        n = exec1(st, db,
                  "UPDATE jobs SET state = 'cancelled', finished_at = ?2, "
                  "error = 'cancelled before it started' WHERE study_seq = ?1 AND "
                  "state = 'queued'",
                  seq, finished_at);
    w_end(st, db, 1, n >= 0);
    if (n < 0) return SRV_ERROR;
    if (cancelled) *cancelled = n;
    return SRV_OK;
}

srv_status srv_store_study_cancelled(srv_store *st, long long seq, int *cancelled) {
    *cancelled = 0; /* unknown: the job runs, its end decides */
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_OK;
    srv_stmt *s = q(db, "SELECT cancelled FROM studies WHERE seq = ?", "i", seq);
    int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
    if (rc == SRV_DB_ROW)
        *cancelled = srv_stmt_col_int(s, 0) != 0;
    else if (rc == SRV_DB_DONE)
        *cancelled = 1; /* gone */
    else {
        log_db(st, db, "study cancelled");
        ret = SRV_ERROR;
    }
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

/* Deletes the result sets of gone_sets that no job refers to any more (their results and
 * TSA rows go with them: ON DELETE CASCADE). On PostgreSQL a reuse on another node may
 * have referred to one since this statement's snapshot: its foreign key then fails the
 * delete (23503), which is undone to a savepoint and run again with a new snapshot that
 * sees the reference and keeps that set. 0 or -1. */
static int drop_unreferenced_sets(srv_store *st, srv_db *db) {
    static const char del[] = "DELETE FROM result_sets WHERE seq IN (SELECT seq FROM gone_sets) "
                              "AND NOT EXISTS (SELECT 1 FROM jobs j WHERE j.result_seq = "
                              "result_sets.seq)";
    for (int attempt = 0; attempt < 20; attempt++) {
        if (srv_db_exec(db, "SAVEPOINT sets") != 0) break;
        if (run(q(db, del, "")) >= 0) return srv_db_exec(db, "RELEASE SAVEPOINT sets");
        int f = srv_db_failure(db);
        if (f != SRV_DB_FAIL_FOREIGN && f != SRV_DB_FAIL_RETRY) break;
        if (srv_db_exec(db, "ROLLBACK TO SAVEPOINT sets") != 0) break;
    }
    log_db(st, db, "delete result sets");
    return -1;
}

long long srv_store_delete_jobs_(srv_store *st, srv_db *db, const char *where, const char *text,
                                 long long num) {
    /* PostgreSQL empties it at each commit (autovacuum never visits temp tables: a DELETE
     * there would leave its dead rows for good); SQLite's DELETE of all rows truncates. */
    const char *tmp = srv_db_kind(db) == SRV_DB_PG
                          ? "CREATE TEMP TABLE IF NOT EXISTS gone_sets (seq BIGINT PRIMARY "
                            "KEY) ON COMMIT DELETE ROWS"
                          : "CREATE TEMP TABLE IF NOT EXISTS gone_sets (seq BIGINT PRIMARY "
                            "KEY); DELETE FROM gone_sets";
    if (srv_db_exec(db, tmp) != 0) {
        log_db(st, db, "delete");
        return -1;
    }
    char sql[512];
    snprintf(sql, sizeof sql,
             "INSERT INTO gone_sets (seq) SELECT DISTINCT result_seq FROM jobs WHERE %s AND "
             "result_seq IS NOT NULL",
             where);
    long long ch = run(text ? q(db, sql, "s", text) : q(db, sql, "i", num));
    if (ch >= 0) {
        snprintf(sql, sizeof sql, "DELETE FROM jobs WHERE %s", where);
        ch = run(text ? q(db, sql, "s", text) : q(db, sql, "i", num));
    }
    if (ch < 0) {
        log_db(st, db, "delete");
        return -1;
    }
    return drop_unreferenced_sets(st, db) == 0 ? ch : -1;
}

srv_status srv_store_study_delete(srv_store *st, long long seq) {
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    int ch = -1;
    if (srv_store_delete_jobs_(st, db, "study_seq = ?1", NULL, seq) >= 0)
        ch = exec1(st, db, "DELETE FROM studies WHERE seq = ?", seq, NULL);
    w_end(st, db, 1, ch >= 0);
    return srv_store_changed_(ch, SRV_NOTFOUND);
}

srv_status srv_store_claim_next(srv_store *st, long long after, const char *started_at, char id[40],
                                long long *study_seq, long long *index, long long *claim) {
    srv_db *db = w_begin(st, 0);
    if (!db) return SRV_ERROR;
    char lease[160], sql[1024];
    srv_store_lease_sql_(st, db, lease, sizeof lease);
    /* The first queued job of the next study after `after` (pass 0), else of the first
     * study (pass 1), claimed in the same statement: each pick an index range scan of
     * jobs_queue. */
    snprintf(sql, sizeof sql,
             SRV_CLAIM_SET
             "WHERE seq = (SELECT seq FROM jobs WHERE state = 'queued' AND study_seq > ? "
             "ORDER BY study_seq, seq LIMIT 1%s) AND state = 'queued' "
             "RETURNING id, study_seq, study_index, attempts",
             lease, srv_store_skip_locked_(st));
    srv_status ret = SRV_NOTFOUND;
    for (int pass = 0; pass < 2 && ret == SRV_NOTFOUND; pass++) {
        srv_stmt *s = q(db, sql, "ssi", started_at, st->node, pass == 0 ? after : 0LL);
        int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
        if (rc == SRV_DB_ROW) {
            copy_text(s, 0, id, 40);
            *study_seq = srv_stmt_col_int(s, 1);
            *index = srv_stmt_col_int(s, 2);
            *claim = srv_stmt_col_int(s, 3);
            while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
            }
            ret = SRV_OK;
        }
        if (rc == SRV_DB_ERR) ret = SRV_ERROR;
        srv_stmt_free(s);
    }
    if (ret == SRV_ERROR) log_db(st, db, "claim next");
    srv_store_w_small_(); /* bookkeeping: says nothing of the space results need */
    w_end(st, db, 0, ret != SRV_ERROR);
    return ret;
}

/* The columns of one study job row: seq, id, state, index, summary (only for a succeeded row
 * without an indicator vector), indicator vector. ?1 the study, ?2 with_summary. */
/* The summary and indicators are the job's result set's. */
#define STUDY_JOB_COLS                                                                             \
    "SELECT j.seq, j.id, j.state, j.study_index, CASE WHEN ?2 <> 0 AND j.state = "                 \
    "'succeeded' AND r.indicators IS NULL THEN r.summary END, CASE WHEN ?2 <> 0 AND "              \
    "j.state = 'succeeded' THEN r.indicators END FROM jobs j LEFT JOIN result_sets r ON "          \
    "r.seq = j.result_seq WHERE j.study_seq = ?1 "

/* Appends the rows of s to *v (cap, count *k): 0 when all were read, -1. */
static int read_study_jobs(srv_stmt *s, srv_study_job **v, size_t *cap, size_t *k) {
    int rc = SRV_DB_ERR;
    while (s && (rc = srv_stmt_step(s)) == SRV_DB_ROW) {
        if (*k == *cap) {
            size_t nc = *cap ? *cap * 2 : 256;
            void *nv = realloc(*v, nc * sizeof **v);
            if (!nv) return -1;
            *v = nv;
            *cap = nc;
        }
        srv_study_job *j = &(*v)[(*k)++];
        j->seq = srv_stmt_col_int(s, 0);
        copy_text(s, 1, j->id, sizeof j->id);
        copy_text(s, 2, j->state, sizeof j->state);
        j->index = srv_stmt_col_int(s, 3);
        j->summary = srv_store_col_summary_(s, 4);
        j->ind = srv_store_col_doubles_(s, 5, &j->nind);
    }
    return rc == SRV_DB_DONE ? 0 : -1;
}

srv_study_job *srv_store_study_jobs_page(srv_store *st, long long seq, int with_summary,
                                         long long after, size_t limit, size_t *n) {
    *n = 0;
    srv_db *db = r_begin(st);
    if (!db) return NULL;
    srv_study_job *v = NULL;
    size_t cap = 0, k = 0;
    int ok = 1;
    const long long lim = limit > (size_t)LLONG_MAX ? LLONG_MAX : (long long)limit;
    /* Baseline (negative index, -1 first is replicate 0) then the design in order: one
     * range scan of jobs_study_index each. */
    if (after < 0) {
        srv_stmt *s =
            q(db,
              STUDY_JOB_COLS "AND study_index < ?3 ORDER BY study_index DESC "
                             "LIMIT ?4",
              "iiii", seq, (long long)with_summary, after == SRV_STUDY_FIRST ? 0LL : after, lim);
        ok = read_study_jobs(s, &v, &cap, &k) == 0;
        srv_stmt_free(s);
    }
    if (ok && k < limit) {
        srv_stmt *s =
            q(db, STUDY_JOB_COLS "AND study_index > ?3 ORDER BY study_index LIMIT ?4", "iiii", seq,
              (long long)with_summary, after < 0 ? -1LL : after, lim - (long long)k);
        ok = read_study_jobs(s, &v, &cap, &k) == 0;
        srv_stmt_free(s);
    }
    if (!ok) log_db(st, db, "study jobs");
    r_end(st, db);
    if (!ok) {
        srv_study_jobs_free(v, k);
        return NULL;
    }
    if (!v) v = calloc(1, sizeof *v);
    *n = k;
    return v;
}

srv_study_job *srv_store_study_jobs(srv_store *st, long long seq, int with_summary, size_t *n) {
    return srv_store_study_jobs_page(st, seq, with_summary, SRV_STUDY_FIRST, SIZE_MAX, n);
}

void srv_study_jobs_free(srv_study_job *j, size_t n) {
    if (!j) return;
    for (size_t i = 0; i < n; i++) {
        free(j[i].summary);
        free(j[i].ind);
    }
    free(j);
}

/* The advisory lock key of a physics key (FNV-1a, 64 bits): PostgreSQL serialises the
 * reuse decisions of one key with it (SQLite: the one-writer lock does). */
static long long physics_lock_key(const char *physics) {
    uint64_t h = 1469598103934665603ULL;
    for (const unsigned char *p = (const unsigned char *)physics; *p; p++)
        h = (h ^ *p) * 1099511628211ULL;
    long long k;
    memcpy(&k, &h, sizeof k);
    return k;
}

/* "signals `have` (a keep column: NULL all) cover ?2, the need (-1: all)". */
#define COVERS(have) "(" have " IS NULL OR (?2 <> -1 AND (" have " & ?2) = ?2))"

/* One try of srv_store_reuse in one transaction: SRV_OK, SRV_NOTFOUND, SRV_BUSY as there,
 * SRV_ERROR with *retry set when a set it referred to was deleted meanwhile (PostgreSQL: the
 * foreign key failed). */
static srv_status reuse_once(srv_store *st, const char *id, long long claim, const char *physics,
                             unsigned long long need, const char *finished_at, char source_id[40],
                             int *retry) {
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
    long long set = 0, origin = 0;
    srv_stmt *s = NULL;
    if (srv_db_kind(db) == SRV_DB_PG && run(q(db, "SELECT pg_advisory_xact_lock(CAST(? AS BIGINT))",
                                              "i", physics_lock_key(physics))) < 0)
        goto done;
    s = q(db,
          "SELECT seq, origin, coalesce((SELECT id FROM jobs WHERE seq = r.origin), '') FROM "
          "result_sets r WHERE physics = ?1 AND " COVERS("keep") " ORDER BY seq LIMIT 1",
          "si", physics, (long long)need);
    int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
    if (rc == SRV_DB_ROW) {
        set = srv_stmt_col_int(s, 0);
        origin = srv_stmt_col_int(s, 1);
        copy_text(s, 2, source_id, 40);
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
        }
    }
    if (rc != SRV_DB_DONE) goto done;
    srv_stmt_free(s);
    s = NULL;
    if (!set) {
        /* A twin in flight: running under a live claim, its key recorded before this one. */
        char sql[600];
        snprintf(sql, sizeof sql,
                 "SELECT id FROM jobs WHERE state = 'running' AND physics = ?1 AND "
                 "id <> ?3 AND " COVERS("keep") " AND lease_until > %s ORDER BY seq LIMIT 1",
                 srv_db_now_ms(db));
        s = q(db, sql, "sis", physics, (long long)need, id);
        rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
        if (rc == SRV_DB_ROW) {
            copy_text(s, 0, source_id, 40);
            ret = SRV_BUSY;
        } else if (rc != SRV_DB_DONE) {
            goto done;
        }
        srv_stmt_free(s);
        s = NULL;
        if (ret == SRV_BUSY) goto done;
    }
    long long ch;
    if (set)
        ch = run(q(db,
                   "UPDATE jobs SET state = 'succeeded', progress = 1, finished_at = ?1, "
                   "run_seconds = 0, error = NULL, result_seq = ?2, reused_from = ?3, "
                   "physics = ?4, keep = NULL, lease_until = NULL WHERE id = ?5 AND "
                   "state = 'running' AND node = ?6 AND attempts = ?7",
                   "siisssi", finished_at, set, origin, physics, id, st->node, claim));
    else
        ch = run(q(db,
                   "UPDATE jobs SET physics = ?1, keep = CASE WHEN ?2 = -1 THEN NULL ELSE "
                   "?2 END WHERE id = ?3 AND state = 'running' AND node = ?4 AND "
                   "attempts = ?5",
                   "sissi", physics, (long long)need, id, st->node, claim));
    if (ch < 0) {
        *retry = set && srv_db_failure(db) == SRV_DB_FAIL_FOREIGN;
        goto done;
    }
    ret = set && ch == 1 ? SRV_OK : SRV_NOTFOUND;
done:
    if (ret == SRV_ERROR && !*retry) log_db(st, db, "reuse");
    srv_stmt_free(s);
    w_end(st, db, 1, ret != SRV_ERROR);
    return ret;
}

srv_status srv_store_reuse(srv_store *st, const char *id, long long claim, const char *physics,
                           unsigned long long need, const char *finished_at, char source_id[40]) {
    srv_status ret = SRV_ERROR;
    int retry = 1;
    for (int attempt = 0; attempt < 5 && ret == SRV_ERROR && retry; attempt++) {
        retry = 0;
        source_id[0] = 0;
        ret = reuse_once(st, id, claim, physics, need, finished_at, source_id, &retry);
    }
    return ret;
}
