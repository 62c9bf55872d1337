/* store_studies: studies in SQLite (migration 0003). Design in store.h.
 *
 * A study is one row of studies plus one small row of jobs per job (study_seq, study_index;
 * request and input empty: the worker regenerates a job's body from the study's input by
 * index). POST inserts them all in one transaction with one prepared statement, so 100 000
 * rows take well under a second and a study is either wholly accepted or not at all.
 * The queue of study jobs is the jobs table itself: srv_store_claim_next picks and claims
 * the next queued job under the writer lock, round robin between studies by study_seq
 * (index jobs_queue (state, study_seq, seq) makes each pick an index range scan).
 * Reuse: jobs carry a physics key (SHA-256 of the canonical input without the label); a
 * job whose key matches a succeeded job that ran itself and kept what it needs shares its
 * stored results (reused_from) instead of running. Blob reads resolve reused_from
 * (store.c), and deleting a job others reuse hands its results over to one of them. */
#include "store_internal.h"
#include "util.h"
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#define conn_get srv_store_conn_get_
#define conn_put srv_store_conn_put_
#define w_begin srv_store_w_begin_
#define w_end srv_store_w_end_
#define log_db srv_store_log_db_

void srv_study_row_clear(srv_study_row *r) {
    free(r->label);
    free(r->input);
    memset(r, 0, sizeof *r);
}

static void copy_text(sqlite3_stmt *s, int i, char *buf, size_t len) {
    const unsigned char *t = sqlite3_column_text(s, i);
    snprintf(buf, len, "%s", t ? (const char *)t : "");
}

static char *dup_text(sqlite3_stmt *s, int i) {
    const unsigned char *t = sqlite3_column_text(s, i);
    return strdup(t ? (const char *)t : "");
}

/* Page cache of a connection while it writes a whole study (KiB, negative = KiB in SQLite):
 * 100 000 rows touch ~6 indexes, one of them (id) at random places; with the default 2 MB
 * the pages thrash. Set back to the default afterwards. */
#define BIG_CACHE "PRAGMA cache_size = -131072"
#define SMALL_CACHE "PRAGMA cache_size = -2000"

int srv_store_study_insert(srv_store *st, const srv_study_row *r, long long njobs,
                           long long nbase) {
    sqlite3 *db = w_begin(st, 1);
    if (!db) return SRV_DBERR;
    sqlite3_exec(db, BIG_CACHE, NULL, NULL, NULL);
    int ok = 0;
    sqlite3_stmt *s = NULL;
    if (sqlite3_prepare_v2(db,
                           "INSERT INTO studies (id, label, created_at, input, njobs, keep) "
                           "VALUES (?, ?, ?, ?, ?, ?)",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    sqlite3_bind_text(s, 1, r->id, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 2, r->label ? r->label : "", -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 3, r->created_at, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 4, r->input, -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(s, 5, njobs + nbase);
    sqlite3_bind_int64(s, 6, (sqlite3_int64)r->keep);
    if (sqlite3_step(s) != SQLITE_DONE) goto done;
    sqlite3_int64 sseq = sqlite3_last_insert_rowid(db);
    sqlite3_finalize(s);
    s = NULL;
    if (sqlite3_prepare_v2(db,
                           "INSERT INTO jobs (id, state, label, created_at, request, input, "
                           "study_seq, study_index) VALUES (?, 'queued', ?, ?, x'', '', ?, ?)",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    /* Job ids: one random 80-bit prefix per study and the row's number in 48 bits, so the
     * rows go into the id index in order (random ids cost a random b-tree descent each). */
    char prefix[40];
    srv_new_id(prefix);
    /* The baseline first: it is what every comparison needs. */
    for (long long k = -nbase; k < njobs; k++) {
        char id[40];
        snprintf(id, sizeof id, "%.20s%012llx", prefix, (unsigned long long)(k + nbase));
        sqlite3_reset(s);
        sqlite3_bind_text(s, 1, id, -1, SQLITE_TRANSIENT);
        sqlite3_bind_text(s, 2, r->label ? r->label : "", -1, SQLITE_STATIC);
        sqlite3_bind_text(s, 3, r->created_at, -1, SQLITE_STATIC);
        sqlite3_bind_int64(s, 4, sseq);
        sqlite3_bind_int64(s, 5, k); /* baseline replicate r: k = -1-r */
        if (sqlite3_step(s) != SQLITE_DONE) goto done;
    }
    ok = 1;
done:
    sqlite3_finalize(s);
    if (ok && sqlite3_exec(db, "COMMIT", NULL, NULL, NULL) != SQLITE_OK) ok = 0;
    if (!ok) {
        log_db(db, "study insert");
        sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
    }
    sqlite3_exec(db, SMALL_CACHE, NULL, NULL, NULL);
    w_end(st, db, 0, ok); /* the transaction is over: only the lock and the connection */
    return ok ? SRV_OK : SRV_DBERR;
}

#define STUDY_COLS "seq, id, label, created_at, input, njobs, keep, cancelled"

static void read_study(sqlite3_stmt *s, srv_study_row *r) {
    memset(r, 0, sizeof *r);
    r->seq = sqlite3_column_int64(s, 0);
    copy_text(s, 1, r->id, sizeof r->id);
    r->label = dup_text(s, 2);
    copy_text(s, 3, r->created_at, sizeof r->created_at);
    r->input = dup_text(s, 4);
    r->njobs = sqlite3_column_int64(s, 5);
    r->keep = (unsigned long long)sqlite3_column_int64(s, 6);
    r->cancelled = sqlite3_column_int(s, 7);
}

int srv_store_study_get(srv_store *st, const char *id, long long seq, srv_study_row *out) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int ret = SRV_DBERR;
    const char *sql = id ? "SELECT " STUDY_COLS " FROM studies WHERE id = ?"
                         : "SELECT " STUDY_COLS " FROM studies WHERE seq = ?";
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK) {
        if (id)
            sqlite3_bind_text(s, 1, id, -1, SQLITE_TRANSIENT);
        else
            sqlite3_bind_int64(s, 1, seq);
        int rc = sqlite3_step(s);
        if (rc == SQLITE_ROW) {
            read_study(s, out);
            ret = SRV_OK;
        } else if (rc == SQLITE_DONE) {
            ret = SRV_NOTFOUND;
        }
    }
    if (ret == SRV_DBERR) log_db(db, "study get");
    sqlite3_finalize(s);
    conn_put(st, db);
    return ret;
}

int srv_store_study_list(srv_store *st, long long before, int limit, srv_study_row *rows) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int n = -1;
    if (sqlite3_prepare_v2(db,
                           "SELECT " STUDY_COLS " FROM studies WHERE seq < ? ORDER BY seq DESC "
                           "LIMIT ?",
                           -1, &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, before > 0 ? before : INT64_MAX);
        sqlite3_bind_int(s, 2, limit);
        n = 0;
        while (n < limit && sqlite3_step(s) == SQLITE_ROW) read_study(s, &rows[n++]);
    }
    if (n < 0) log_db(db, "study list");
    sqlite3_finalize(s);
    conn_put(st, db);
    return n;
}

int srv_store_study_progress(srv_store *st, long long seq, srv_study_progress *p) {
    memset(p, 0, sizeof *p);
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int ret = -1;
    if (sqlite3_prepare_v2(db,
                           "SELECT state, count(*), min(started_at), max(finished_at), "
                           "total(run_seconds) FROM jobs WHERE study_seq = ? GROUP BY state",
                           -1, &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, seq);
        ret = 0;
        while (sqlite3_step(s) == SQLITE_ROW) {
            const char *name = (const char *)sqlite3_column_text(s, 0);
            for (int i = 0; i < SRV_NSTATES; i++)
                if (name && !strcmp(name, srv_state_names[i]))
                    p->counts[i] = sqlite3_column_int64(s, 1);
            char a[32], b[32];
            copy_text(s, 2, a, sizeof a);
            copy_text(s, 3, b, sizeof b);
            if (a[0] && (!p->first_started[0] || strcmp(a, p->first_started) < 0))
                memcpy(p->first_started, a, sizeof a);
            if (b[0] && strcmp(b, p->last_finished) > 0) memcpy(p->last_finished, b, sizeof b);
            if (name && strcmp(name, "running")) p->run_seconds += sqlite3_column_double(s, 4);
        }
    }
    if (ret < 0) log_db(db, "study progress");
    sqlite3_finalize(s);
    conn_put(st, db);
    return ret;
}

/* One statement with one int64 parameter on db; changes or -1. */
static int exec1(sqlite3 *db, const char *sql, long long v, const char *t) {
    sqlite3_stmt *s = NULL;
    int ret = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, v);
        if (t) sqlite3_bind_text(s, 2, t, -1, SQLITE_TRANSIENT);
        if (sqlite3_step(s) == SQLITE_DONE) ret = sqlite3_changes(db);
    }
    if (ret < 0) log_db(db, sql);
    sqlite3_finalize(s);
    return ret;
}

int srv_store_study_cancel(srv_store *st, long long seq, const char *finished_at) {
    sqlite3 *db = w_begin(st, 1);
    if (!db) return -1;
    int n = exec1(db, "UPDATE studies SET cancelled = 1 WHERE seq = ?", seq, NULL);
    if (n >= 0)
        n = exec1(db,
                  "UPDATE jobs SET state = 'cancelled', finished_at = ?2, "
                  "error = 'cancelled before it started' WHERE study_seq = ?1 AND "
                  "state = 'queued'",
                  seq, finished_at);
    w_end(st, db, 1, n >= 0);
    return n;
}

int srv_store_study_cancelled(srv_store *st, long long seq) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    int ret = 1;
    if (sqlite3_prepare_v2(db, "SELECT cancelled FROM studies WHERE seq = ?", -1, &s, NULL) ==
        SQLITE_OK) {
        sqlite3_bind_int64(s, 1, seq);
        if (sqlite3_step(s) == SQLITE_ROW) ret = sqlite3_column_int(s, 0) != 0;
    }
    sqlite3_finalize(s);
    conn_put(st, db);
    return ret;
}

int srv_store_handover_(sqlite3 *db, const char *select_sql, const char *param) {
    if (sqlite3_exec(db,
                     "CREATE TEMP TABLE IF NOT EXISTS gone (seq INTEGER PRIMARY KEY); "
                     "DELETE FROM temp.gone",
                     NULL, NULL, NULL) != SQLITE_OK) {
        log_db(db, "handover");
        return -1;
    }
    char sql[512];
    snprintf(sql, sizeof sql, "INSERT OR IGNORE INTO temp.gone %s", select_sql);
    sqlite3_stmt *s = NULL, *pairs = NULL;
    int ret = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &s, NULL) != SQLITE_OK) goto done;
    sqlite3_bind_text(s, 1, param, -1, SQLITE_TRANSIENT);
    if (sqlite3_step(s) != SQLITE_DONE) goto done;
    sqlite3_finalize(s);
    s = NULL;
    if (sqlite3_prepare_v2(db,
                           "SELECT g.seq, (SELECT min(j.seq) FROM jobs j WHERE j.reused_from = "
                           "g.seq AND j.seq NOT IN (SELECT seq FROM temp.gone)) AS heir FROM "
                           "temp.gone g WHERE heir IS NOT NULL",
                           -1, &pairs, NULL) != SQLITE_OK)
        goto done;
    static const char *const moves[] = {
        "UPDATE results SET job_seq = ?2 WHERE job_seq = ?1",
        "UPDATE tsa SET job_seq = ?2 WHERE job_seq = ?1",
        "UPDATE jobs SET reused_from = NULL, keep = (SELECT keep FROM jobs WHERE seq = ?1) "
        "WHERE seq = ?2",
        "UPDATE jobs SET reused_from = ?2 WHERE reused_from = ?1 AND seq != ?2 AND seq NOT IN "
        "(SELECT seq FROM temp.gone)",
    };
    /* Collect the pairs first: the moves change what the pair query reads. */
    long long (*pv)[2] = NULL;
    size_t np = 0, cap = 0;
    int rc;
    while ((rc = sqlite3_step(pairs)) == SQLITE_ROW) {
        if (np == cap) {
            cap = cap ? cap * 2 : 16;
            void *nv = realloc(pv, cap * sizeof *pv);
            if (!nv) break;
            pv = nv;
        }
        pv[np][0] = sqlite3_column_int64(pairs, 0);
        pv[np][1] = sqlite3_column_int64(pairs, 1);
        np++;
    }
    if (rc != SQLITE_DONE) {
        free(pv);
        goto done;
    }
    ret = 0;
    for (size_t i = 0; i < np && ret == 0; i++)
        for (size_t m = 0; m < sizeof moves / sizeof moves[0] && ret == 0; m++) {
            sqlite3_finalize(s);
            s = NULL;
            if (sqlite3_prepare_v2(db, moves[m], -1, &s, NULL) != SQLITE_OK) {
                ret = -1;
                break;
            }
            sqlite3_bind_int64(s, 1, pv[i][0]);
            sqlite3_bind_int64(s, 2, pv[i][1]);
            if (sqlite3_step(s) != SQLITE_DONE) ret = -1;
        }
    free(pv);
done:
    if (ret < 0) log_db(db, "handover");
    sqlite3_finalize(s);
    sqlite3_finalize(pairs);
    return ret;
}

int srv_store_study_delete(srv_store *st, long long seq) {
    sqlite3 *db = w_begin(st, 1);
    if (!db) return -1;
    char p[32];
    snprintf(p, sizeof p, "%lld", seq);
    int ret = -1;
    if (srv_store_handover_(db, "SELECT seq FROM jobs WHERE study_seq = CAST(?1 AS INTEGER)",
                            p) != 0)
        goto done;
    static const char *const dels[] = {
        "DELETE FROM results WHERE job_seq IN (SELECT seq FROM jobs WHERE study_seq = ?)",
        "DELETE FROM tsa WHERE job_seq IN (SELECT seq FROM jobs WHERE study_seq = ?)",
        "DELETE FROM jobs WHERE study_seq = ?",
    };
    for (size_t i = 0; i < sizeof dels / sizeof dels[0]; i++)
        if (exec1(db, dels[i], seq, NULL) < 0) goto done;
    ret = exec1(db, "DELETE FROM studies WHERE seq = ?", seq, NULL);
done:
    w_end(st, db, 1, ret >= 0);
    return ret;
}

int srv_store_claim_next(srv_store *st, long long after, const char *started_at,
                         char id[40], long long *study_seq, long long *index) {
    sqlite3 *db = w_begin(st, 1);
    if (!db) return -1;
    sqlite3_stmt *s = NULL;
    int ret = -1;
    long long seq = 0;
    for (int pass = 0; pass < 2 && seq == 0; pass++) {
        sqlite3_finalize(s);
        s = NULL;
        /* The first queued job of the next study after `after` (pass 0), else of the
         * first study (pass 1): each an index range scan of jobs_queue. */
        if (sqlite3_prepare_v2(db,
                               "SELECT seq, id, study_seq, study_index FROM jobs WHERE "
                               "state = 'queued' AND study_seq > ? ORDER BY study_seq, seq "
                               "LIMIT 1",
                               -1, &s, NULL) != SQLITE_OK)
            goto done;
        sqlite3_bind_int64(s, 1, pass == 0 ? after : 0);
        int rc = sqlite3_step(s);
        if (rc == SQLITE_ROW) {
            seq = sqlite3_column_int64(s, 0);
            copy_text(s, 1, id, 40);
            *study_seq = sqlite3_column_int64(s, 2);
            *index = sqlite3_column_int64(s, 3);
        } else if (rc != SQLITE_DONE) {
            goto done;
        }
    }
    sqlite3_finalize(s);
    s = NULL;
    if (seq == 0) {
        ret = 0;
        goto done;
    }
    if (sqlite3_prepare_v2(db,
                           "UPDATE jobs SET state = 'running', started_at = ?, progress = 0, "
                           "attempts = attempts + 1 WHERE seq = ? AND state = 'queued'",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    sqlite3_bind_text(s, 1, started_at, -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(s, 2, seq);
    if (sqlite3_step(s) != SQLITE_DONE) goto done;
    ret = sqlite3_changes(db) == 1;
done:
    if (ret < 0) log_db(db, "claim next");
    sqlite3_finalize(s);
    w_end(st, db, 1, ret >= 0);
    return ret;
}

srv_study_job *srv_store_study_jobs(srv_store *st, long long seq, int with_summary,
                                    size_t *n) {
    *n = 0;
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    srv_study_job *v = NULL;
    size_t cap = 0, k = 0;
    int ok = 0;
    /* Baseline (negative index, -1 first is replicate 0) then the design in order. */
    if (sqlite3_prepare_v2(db,
                           "SELECT seq, id, state, study_index, CASE WHEN ?2 AND state = "
                           "'succeeded' AND indicators IS NULL THEN summary END, CASE WHEN ?2 "
                           "AND state = 'succeeded' THEN indicators END FROM jobs WHERE "
                           "study_seq = ?1 ORDER BY study_index >= 0, abs(study_index)",
                           -1, &s, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(s, 1, seq);
        sqlite3_bind_int(s, 2, with_summary);
        int rc;
        while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
            if (k == cap) {
                cap = cap ? cap * 2 : 256;
                void *nv = realloc(v, cap * sizeof *v);
                if (!nv) break;
                v = nv;
            }
            srv_study_job *j = &v[k++];
            j->seq = sqlite3_column_int64(s, 0);
            copy_text(s, 1, j->id, sizeof j->id);
            copy_text(s, 2, j->state, sizeof j->state);
            j->index = sqlite3_column_int64(s, 3);
            j->summary = srv_store_col_summary_(s, 4);
            j->ind = srv_store_col_doubles_(s, 5, &j->nind);
        }
        ok = rc == SQLITE_DONE;
    }
    if (!ok) log_db(db, "study jobs");
    sqlite3_finalize(s);
    conn_put(st, db);
    if (!ok) {
        srv_study_jobs_free(v, k);
        return NULL;
    }
    if (!v) v = calloc(1, sizeof *v);
    *n = k;
    return v;
}

void srv_study_jobs_free(srv_study_job *j, size_t n) {
    if (!j) return;
    for (size_t i = 0; i < n; i++) {
        free(j[i].summary);
        free(j[i].ind);
    }
    free(j);
}

int srv_store_reuse(srv_store *st, const char *id, const char *physics,
                    unsigned long long need, const char *finished_at, char source_id[40]) {
    sqlite3 *db = w_begin(st, 1);
    if (!db) return -1;
    sqlite3_stmt *s = NULL;
    int ret = -1;
    long long src = 0;
    /* keep NULL: the job stored every signal. */
    if (sqlite3_prepare_v2(db,
                           "SELECT seq, id FROM jobs WHERE physics = ?1 AND state = 'succeeded' "
                           "AND reused_from IS NULL AND id != ?3 AND (keep IS NULL OR "
                           "(?2 != -1 AND (keep & ?2) = ?2)) ORDER BY seq LIMIT 1",
                           -1, &s, NULL) != SQLITE_OK)
        goto done;
    sqlite3_bind_text(s, 1, physics, -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(s, 2, (sqlite3_int64)need);
    sqlite3_bind_text(s, 3, id, -1, SQLITE_TRANSIENT);
    int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) {
        src = sqlite3_column_int64(s, 0);
        copy_text(s, 1, source_id, 40);
    } else if (rc != SQLITE_DONE) {
        goto done;
    }
    sqlite3_finalize(s);
    s = NULL;
    if (src) {
        if (sqlite3_prepare_v2(db,
                               "UPDATE jobs SET (state, progress, finished_at, summary, "
                               "run_seconds, n_samples, t0, fs, keep, error, indicators) = "
                               "(SELECT 'succeeded', 1, ?1, summary, 0, n_samples, t0, fs, keep, "
                               "NULL, indicators FROM jobs WHERE seq = ?2), reused_from = ?2, "
                               "physics = ?3 "
                               "WHERE id = ?4 AND state = 'running'",
                               -1, &s, NULL) != SQLITE_OK)
            goto done;
        sqlite3_bind_text(s, 1, finished_at, -1, SQLITE_TRANSIENT);
        sqlite3_bind_int64(s, 2, src);
    } else {
        if (sqlite3_prepare_v2(db, "UPDATE jobs SET physics = ?3 WHERE id = ?4", -1, &s,
                               NULL) != SQLITE_OK)
            goto done;
    }
    sqlite3_bind_text(s, 3, physics, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(s, 4, id, -1, SQLITE_TRANSIENT);
    if (sqlite3_step(s) != SQLITE_DONE) goto done;
    ret = src && sqlite3_changes(db) == 1 ? 1 : 0;
done:
    if (ret < 0) log_db(db, "reuse");
    sqlite3_finalize(s);
    w_end(st, db, 1, ret >= 0);
    return ret;
}

long long srv_store_db_bytes(srv_store *st) {
    sqlite3 *db = conn_get(st);
    sqlite3_stmt *s = NULL;
    long long b = -1;
    if (sqlite3_prepare_v2(db,
                           "SELECT page_count * page_size FROM pragma_page_count(), "
                           "pragma_page_size()",
                           -1, &s, NULL) == SQLITE_OK &&
        sqlite3_step(s) == SQLITE_ROW)
        b = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    conn_put(st, db);
    return b;
}

int srv_store_bind_summary_(sqlite3_stmt *s, int i, const char *summary) {
    if (!summary) return sqlite3_bind_null(s, i);
    size_t n = strlen(summary);
    uLongf cap = compressBound((uLong)n);
    unsigned char *z = malloc(cap + 4);
    if (!z || n > 0xffffffffu || compress2(z + 4, &cap, (const Bytef *)summary, (uLong)n, 6) != Z_OK) {
        free(z);
        return sqlite3_bind_text(s, i, summary, -1, SQLITE_TRANSIENT); /* stored as text */
    }
    for (int k = 0; k < 4; k++) z[k] = (unsigned char)(n >> (8 * k));
    return sqlite3_bind_blob(s, i, z, (int)(cap + 4), free);
}

char *srv_store_col_summary_(sqlite3_stmt *s, int i) {
    int type = sqlite3_column_type(s, i);
    if (type == SQLITE_NULL) return NULL;
    if (type != SQLITE_BLOB) {
        const unsigned char *t = sqlite3_column_text(s, i);
        return t ? strdup((const char *)t) : NULL;
    }
    const unsigned char *z = sqlite3_column_blob(s, i);
    size_t zl = (size_t)sqlite3_column_bytes(s, i);
    if (zl < 4) return NULL;
    uLongf n = (uLongf)z[0] | (uLongf)z[1] << 8 | (uLongf)z[2] << 16 | (uLongf)z[3] << 24;
    char *out = malloc((size_t)n + 1);
    uLongf got = n;
    if (!out || uncompress((Bytef *)out, &got, z + 4, (uLong)(zl - 4)) != Z_OK || got != n) {
        free(out);
        return NULL;
    }
    out[n] = 0;
    return out;
}

int srv_store_bind_doubles_(sqlite3_stmt *s, int i, const double *v, size_t n) {
    if (!v || !n) return sqlite3_bind_null(s, i);
    unsigned char *b = malloc(n * 8);
    if (!b) return sqlite3_bind_null(s, i);
    for (size_t k = 0; k < n; k++) {
        uint64_t u;
        memcpy(&u, &v[k], 8);
        for (int j = 0; j < 8; j++) b[8 * k + (size_t)j] = (unsigned char)(u >> (8 * j));
    }
    return sqlite3_bind_blob(s, i, b, (int)(n * 8), free);
}

double *srv_store_col_doubles_(sqlite3_stmt *s, int i, size_t *n) {
    *n = 0;
    if (sqlite3_column_type(s, i) != SQLITE_BLOB) return NULL;
    size_t bytes = (size_t)sqlite3_column_bytes(s, i);
    const unsigned char *b = sqlite3_column_blob(s, i);
    if (!bytes || bytes % 8) return NULL;
    double *v = malloc(bytes);
    if (!v) return NULL;
    for (size_t k = 0; k < bytes / 8; k++) {
        uint64_t u = 0;
        for (int j = 0; j < 8; j++) u |= (uint64_t)b[8 * k + (size_t)j] << (8 * j);
        memcpy(&v[k], &u, 8);
    }
    *n = bytes / 8;
    return v;
}
