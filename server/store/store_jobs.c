/* store_jobs: job rows: insert (with idempotency keys), read, list, claim, progress, end,
 * cancel, requeue, delete, recovery at start, counts. The store's design is in store.h. */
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

#define r_begin srv_store_r_begin_
#define r_end srv_store_r_end_
#define w_begin srv_store_w_begin_
#define w_end srv_store_w_end_
#define log_db srv_store_log_db_
/* changes (int), or -1 */
#define w_exec(...) ((int)srv_store_w_exec_full_(__VA_ARGS__))
#define w_exec_small(...) ((int)srv_store_w_exec_small_(__VA_ARGS__))
#define changed srv_store_changed_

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
// clang-format off
#define JOB_COLS                                                        \
    "seq, id, state, progress, label, input, error, "                   \
    SET_COL("summary") ", "                                             \
    "created_at, started_at, finished_at, "                             \
    SET_COL("n_samples") ", " SET_COL("t0") ", " SET_COL("fs") ", "     \
    "run_seconds, study_seq, study_index, reused_from, "                \
    "(SELECT id FROM studies WHERE studies.seq = jobs.study_seq)"
// clang-format on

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

/* The key lookup of an insert on db: SRV_EXISTS / SRV_CONFLICT / SRV_NOTFOUND, or SRV_ERROR
 * (not logged). */
static srv_status key_lookup(srv_db *db, const char *idem_key, const char *input,
                             char existing_id[40]) {
    srv_stmt *s = srv_store_q_(db, "SELECT id, input FROM jobs WHERE idem_key = ?", "s", idem_key);
    if (!s) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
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

srv_status srv_store_insert(srv_store *st, const srv_job_row *r, const char *idem_key,
                            char existing_id[40]) {
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
    int keyed = idem_key && *idem_key;
    if (keyed) {
        ret = key_lookup(db, idem_key, r->input, existing_id);
        if (ret != SRV_NOTFOUND) goto done;
        ret = SRV_ERROR;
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
    if (ret == SRV_NOTFOUND) ret = SRV_ERROR;
done:
    if (ret == SRV_ERROR) log_db(st, db, "insert");
    w_end(st, db, 1, ret == SRV_OK);
    return ret;
}

srv_status srv_store_insert_existing_only(srv_store *st, const char *idem_key, const char *input,
                                          char existing_id[40]) {
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    srv_status ret = key_lookup(db, idem_key, input, existing_id);
    if (ret == SRV_ERROR) log_db(st, db, "insert lookup");
    r_end(st, db);
    return ret;
}

srv_status srv_store_get(srv_store *st, const char *id, int with_request, srv_job_row *out) {
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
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
    if (ret == SRV_ERROR) log_db(st, db, "get");
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

srv_status srv_store_list(srv_store *st, const char *state, long long before, int limit,
                          srv_job_row *rows, int *count) {
    *count = 0;
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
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
    if (n < 0) return SRV_ERROR;
    *count = n;
    return SRV_OK;
}

srv_status srv_store_claim_one_(srv_store *st, const char *where, const char *id,
                                const char *started_at, char id_out[40], char **request,
                                size_t *request_len, long long *claim, const char *what) {
    *request = NULL;
    *request_len = 0;
    *claim = 0;
    srv_db *db = w_begin(st, 0);
    if (!db) return SRV_ERROR;
    char lease[160], sql[1200];
    srv_store_lease_sql_(st, db, lease, sizeof lease);
    snprintf(sql, sizeof sql, SRV_CLAIM_SET "WHERE %s RETURNING id, request, attempts", lease,
             where);
    srv_stmt *s = id ? srv_store_q_(db, sql, "sss", started_at, st->node, id)
                     : srv_store_q_(db, sql, "ss", started_at, st->node);
    srv_status ret = SRV_ERROR;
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
        ret = rc == SRV_DB_DONE && *request ? SRV_OK : SRV_ERROR;
    } else if (rc == SRV_DB_DONE) {
        ret = SRV_NOTFOUND;
    }
    if (rc == SRV_DB_ERR) log_db(st, db, what);
    srv_stmt_free(s);
    srv_store_w_small_(); /* bookkeeping: says nothing of the space results need */
    w_end(st, db, 0, ret != SRV_ERROR);
    if (ret == SRV_ERROR && *claim > 0) { /* out of memory after the claim went in: give it back */
        free(*request);
        *request = NULL;
        *request_len = 0;
        srv_store_requeue(st, id_out, *claim);
    }
    return ret;
}

/* The claim of a queued job by id, with this node's lease; the request comes back from the
 * same statement. */
srv_status srv_store_claim(srv_store *st, const char *id, const char *started_at, char **request,
                           size_t *request_len, long long *claim) {
    char got[40];
    return srv_store_claim_one_(st, "id = ? AND state = 'queued'", id, started_at, got, request,
                                request_len, claim, "claim");
}

#define GUARD SRV_STORE_GUARD

srv_status srv_store_progress(srv_store *st, const char *id, long long claim, double progress) {
    return changed(w_exec_small(st, "progress", "UPDATE jobs SET progress = ? WHERE " GUARD, "dssi",
                                progress, id, st->node, claim),
                   SRV_LOST);
}

srv_status srv_store_past_cancelling(srv_store *st, const char *id, long long claim) {
    return changed(w_exec_small(st, "past cancelling",
                                "UPDATE jobs SET progress = 1 WHERE " GUARD
                                " AND cancel_requested = 0",
                                "ssi", id, st->node, claim),
                   SRV_LOST);
}

srv_status srv_store_end(srv_store *st, const char *id, long long claim, const char *state,
                         const char *error, const char *finished_at, double run_seconds) {
    return changed(w_exec(st, "end",
                          "UPDATE jobs SET state = ?, error = ?, finished_at = ?, run_seconds = ?, "
                          "lease_until = NULL WHERE " GUARD,
                          "sssdssi", state, error, finished_at, run_seconds, id, st->node, claim),
                   SRV_LOST);
}

srv_status srv_store_cancel_queued(srv_store *st, const char *id, const char *finished_at) {
    return changed(w_exec(st, "cancel",
                          "UPDATE jobs SET state = 'cancelled', finished_at = ?, "
                          "error = 'cancelled before it started' WHERE id = ? AND "
                          "state = 'queued'",
                          "ss", finished_at, id),
                   SRV_NOTFOUND);
}

srv_status srv_store_requeue(srv_store *st, const char *id, long long claim) {
    return changed(w_exec(st, "requeue",
                          "UPDATE jobs SET state = 'queued', progress = 0, started_at = NULL, "
                          "node = NULL, lease_until = NULL WHERE " GUARD,
                          "ssi", id, st->node, claim),
                   SRV_LOST);
}

srv_status srv_store_delete(srv_store *st, const char *id) {
    srv_db *db = w_begin(st, 1);
    if (!db) return SRV_ERROR;
    /* A study's jobs go with their study only (srv_store_study_delete). */
    long long ch = srv_store_delete_jobs_(st, db, "id = ?1 AND study_seq IS NULL", id, 0);
    srv_status ret = changed(ch, SRV_NOTFOUND);
    if (ret == SRV_NOTFOUND) {
        srv_stmt *s = srv_store_q_(db, "SELECT study_seq FROM jobs WHERE id = ?", "s", id);
        int rc = s ? srv_stmt_step(s) : SRV_DB_ERR;
        if (rc == SRV_DB_ROW)
            ret = SRV_CONFLICT;
        else if (rc != SRV_DB_DONE)
            ret = SRV_ERROR;
        srv_stmt_free(s);
    }
    if (ret == SRV_ERROR) log_db(st, db, "delete");
    w_end(st, db, 1, ret != SRV_ERROR);
    return ret;
}

srv_status srv_store_recover(srv_store *st, void (*fn)(const char *id, void *ctx), void *ctx,
                             int *count) {
    *count = 0;
    if (st->kind == SRV_DB_PG) {
        /* Shared: other nodes' running jobs are theirs; only lapsed leases come back. */
        return srv_store_rescue(st, NULL);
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
        return SRV_ERROR;
    int back = w_exec(st, "recover",
                      "UPDATE jobs SET state = 'queued', progress = 0, started_at = NULL, "
                      "node = NULL, lease_until = NULL WHERE state = 'running'",
                      "");
    if (back < 0) return SRV_ERROR;
    if (back > 0) srv_log("store: %d interrupted job(s) back to queued", back);
    /* A study cancelled while its job ran: that job ends cancelled, not queued again. */
    if (w_exec(st, "recover",
               "UPDATE jobs SET state = 'cancelled', error = 'study cancelled' WHERE "
               "state = 'queued' AND study_seq IN (SELECT seq FROM studies WHERE "
               "cancelled <> 0)",
               "") < 0)
        return SRV_ERROR;
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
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
    if (n < 0) return SRV_ERROR;
    *count = n;
    return SRV_OK;
}

srv_status srv_store_counts(srv_store *st, long long counts[SRV_NSTATES]) {
    memset(counts, 0, SRV_NSTATES * sizeof counts[0]);
    srv_db *db = r_begin(st);
    if (!db) return SRV_ERROR;
    srv_status ret = SRV_ERROR;
    srv_stmt *s = srv_db_prepare(db, "SELECT state, count(*) FROM jobs GROUP BY state");
    if (s) {
        int rc;
        while ((rc = srv_stmt_step(s)) == SRV_DB_ROW) {
            const char *name = srv_stmt_col_text(s, 0);
            for (int i = 0; i < SRV_NSTATES; i++)
                if (name && !strcmp(name, srv_state_names[i])) counts[i] = srv_stmt_col_int(s, 1);
        }
        if (rc == SRV_DB_DONE) ret = SRV_OK;
    }
    if (ret != SRV_OK) log_db(st, db, "counts");
    srv_stmt_free(s);
    r_end(st, db);
    return ret;
}

void srv_store_read_row_(srv_stmt *s, srv_job_row *r) {
    read_row(s, r);
}
const char *const srv_store_job_cols_ = JOB_COLS;
