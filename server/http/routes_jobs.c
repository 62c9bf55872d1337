/* routes_jobs: create, list, get, cancel, delete jobs.
 *
 * Create: parse and validate (api/), check this server's size limits (422 naming the limit),
 * reserve a queue slot (503 + Retry-After when full), insert the job as queued in the store
 * (so a 202 is never lost), then hand its id to the queue. An Idempotency-Key makes the same
 * key + same canonical input answer 200 with the first job, a different input 409; that
 * check happens in the store's insert transaction, so two racing retries cannot both insert. */
#include "api.h"
#include "routes.h"
#include "util.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { LIST_DEFAULT = 20, LIST_MAX = 100, KEY_MAX = 200 };

static cJSON *parse_stored(const char *text) {
    if (!text) return NULL;
    return api_json_parse(text, strlen(text), NULL); /* cJSON parse is not thread-safe */
}

cJSON *route_job_object(srv_ctx *ctx, const srv_job_row *row) {
    api_job_meta m = {0};
    m.id = row->id;
    m.state = row->state;
    m.label = row->label ? row->label : "";
    m.error = row->error;
    m.progress = row->progress;
    double live;
    if (!strcmp(row->state, "running") && srv_queue_progress(ctx->queue, row->id, &live) == SRV_OK)
        m.progress = live;
    m.created_at = row->created_at[0] ? row->created_at : NULL;
    m.started_at = row->started_at[0] ? row->started_at : NULL;
    m.finished_at = row->finished_at[0] ? row->finished_at : NULL;
    cJSON *input = NULL, *summary = parse_stored(row->summary);
    cJSON *study = route_study_member(ctx, row, &input); /* a study job: input from there */
    if (!study) input = parse_stored(row->input);
    cJSON *j = api_job_json(&m, input, summary);
    cJSON_Delete(input);
    cJSON_Delete(summary);
    if (study && j)
        cJSON_AddItemToObject(j, "study", study);
    else
        cJSON_Delete(study);
    return j;
}

int route_load_job(srv_req *r, srv_resp *resp, const char *id, int with_request, srv_job_row *row) {
    memset(row, 0, sizeof *row);
    srv_status rc =
        srv_id_valid(id) ? srv_store_get(r->ctx->store, id, with_request, row) : SRV_NOTFOUND;
    if (rc == SRV_OK && with_request && row->study_seq && row->request_len == 0) {
        free(row->request); /* a study job: its body is made from its study */
        row->request = route_study_job_request(r->ctx, row);
        row->request_len = row->request ? strlen(row->request) : 0;
    }
    if (rc == SRV_OK) return 0;
    if (rc == SRV_NOTFOUND) {
        char d[200];
        snprintf(d, sizeof d, "no job with id '%.64s'", id);
        srv_resp_problem(resp, 404, d, "id", "unknown job");
    } else {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
    }
    return -1;
}

static void problem_from_errors(srv_resp *resp, const api_errors *e) {
    const char *title = e->status == 400 ? "Bad Request" : "Unprocessable Content";
    char *text = api_problem_json(e->status, title, e->detail, e);
    if (!text) {
        srv_resp_problem(resp, 500, "out of memory", NULL, NULL);
        return;
    }
    srv_resp_text(resp, e->status, "application/problem+json", text, strlen(text));
}

static void add_error(api_errors *e, const char *path, const char *msg) {
    if (e->n >= API_MAX_ERRORS) return;
    snprintf(e->items[e->n].path, sizeof e->items[0].path, "%s", path);
    snprintf(e->items[e->n].message, sizeof e->items[0].message, "%s", msg);
    e->n++;
}

/* This server's limits on the size of one job. 0 or the count of errors added. */
static int check_limits(const srv_limits *lim, const dt_job *job, api_errors *e) {
    int bad = 0;
    char msg[200];
    if (lim->max_duration > 0 && job->output.duration > lim->max_duration) {
        snprintf(msg, sizeof msg,
                 "%g s exceeds this server's limit of %g s simulated per job (max_duration)",
                 job->output.duration, lim->max_duration);
        add_error(e, "output.duration", msg);
        bad++;
    }
    size_t n = dt_job_nsamples(job);
    if (lim->max_samples > 0 && n > lim->max_samples) {
        snprintf(msg, sizeof msg,
                 "the record would hold %zu samples per signal, over this server's limit of "
                 "%zu (max_samples)",
                 n, lim->max_samples);
        add_error(e, "output.sample_rate", msg);
        bad++;
    }
    if (bad) {
        e->status = 422;
        snprintf(e->detail, sizeof e->detail, "the job is larger than this server allows");
    }
    return bad;
}

void route_jobs_create(srv_req *r, srv_resp *resp) {
    srv_ctx *ctx = r->ctx;
    api_request *req = malloc(sizeof *req);
    api_errors *errs = calloc(1, sizeof *errs);
    char *input = NULL;
    if (!req || !errs) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        resp->retry_after = 1;
        goto out;
    }
    if (api_request_parse(r->body, r->body_len, req, errs) != 0) {
        problem_from_errors(resp, errs);
        goto out;
    }
    if (check_limits(&ctx->limits, &req->job, errs)) {
        problem_from_errors(resp, errs);
        goto out;
    }
    const char *key;
    if (route_idem_key(r, resp, &key)) goto out;
    cJSON *canon = api_request_to_json(req);
    input = canon ? cJSON_PrintUnformatted(canon) : NULL;
    cJSON_Delete(canon);
    if (!input) {
        srv_resp_problem(resp, 500, "could not write the canonical input", NULL, NULL);
        goto out;
    }
    if (srv_store_full(ctx->store)) {
        srv_resp_problem(resp, 507,
                         "the server's storage is full: no new job is accepted until there is "
                         "space again (accepted jobs are kept and finish then)",
                         NULL, NULL);
        resp->retry_after = 30;
        goto out;
    }
    srv_job_row row = {0};
    srv_new_id(row.id);
    srv_now_rfc3339(row.created_at);
    row.label = req->label;
    row.input = input;
    row.request = (char *)r->body;
    row.request_len = r->body_len;
    int reserved = srv_queue_reserve(ctx->queue) == SRV_OK;
    char existing[40] = "";
    srv_status rc;
    if (reserved) {
        rc = srv_store_insert(ctx->store, &row, key, existing);
    } else if (key) {
        /* Full: a retry of a job already accepted still gets its 200. */
        rc = srv_store_insert_existing_only(ctx->store, key, input, existing);
    } else {
        rc = SRV_NOTFOUND;
    }
    if (rc != SRV_OK && reserved) srv_queue_unreserve(ctx->queue);
    if (rc == SRV_OK) {
        srv_log("job %s accepted (queued)", row.id);
        srv_queue_push(ctx->queue, row.id, 1);
    }
    const char *id = rc == SRV_OK ? row.id : existing;
    if (rc == SRV_OK || rc == SRV_EXISTS) {
        srv_job_row got;
        if (route_load_job(r, resp, id, 0, &got) == 0) {
            srv_resp_json(resp, rc == SRV_OK ? 202 : 200, route_job_object(ctx, &got));
            snprintf(resp->location, sizeof resp->location, "/v1/jobs/%s", id);
            srv_job_row_clear(&got);
        }
    } else if (rc == SRV_CONFLICT) {
        char d[200];
        snprintf(d, sizeof d, "Idempotency-Key already used by job %s with a different request",
                 existing);
        srv_resp_problem(resp, 409, d, "Idempotency-Key", "key reused with another body");
    } else if (rc == SRV_NOTFOUND) {
        srv_resp_problem(resp, 503, "the job queue is full; retry later", NULL, NULL);
        resp->retry_after = 5;
    } else if (srv_store_full(ctx->store)) {
        srv_resp_problem(resp, 507, "the server's storage is full: the job was not accepted", NULL,
                         NULL);
        resp->retry_after = 30;
    } else {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
    }
out:
    free(input);
    free(req);
    free(errs);
}

int route_idem_key(srv_req *r, srv_resp *resp, const char **key) {
    *key = srv_header(r, "Idempotency-Key");
    if (*key && (!**key || strlen(*key) > KEY_MAX)) {
        srv_resp_problem(resp, 400, "Idempotency-Key must be 1 to 200 characters",
                         "Idempotency-Key", "bad length");
        return -1;
    }
    /* Printable ASCII only (a structured-field string): a key is compared byte for byte on
     * every node, and PostgreSQL refuses text that is not UTF-8. */
    for (const char *c = *key; c && *c; c++) {
        if ((unsigned char)*c < 0x20 || (unsigned char)*c > 0x7e) {
            srv_resp_problem(resp, 400,
                             "Idempotency-Key must be printable ASCII (bytes 0x20 to 0x7e)",
                             "Idempotency-Key", "not printable ASCII");
            return -1;
        }
    }
    return 0;
}

static const unsigned long long TOKEN_MASK = 0x5eedc0ffee15bad5ULL;

void route_page_token(char prefix, unsigned long long mask, long long seq, char buf[40]) {
    snprintf(buf, 40, "%c%016llx", prefix, (unsigned long long)seq ^ mask);
}

/* The seq in a token of ours, or -1. */
static long long parse_token(const char *t, char prefix, unsigned long long mask) {
    if (t[0] != prefix || strlen(t) != 17 || strspn(t + 1, "0123456789abcdef") != 16) return -1;
    char *end;
    unsigned long long v = strtoull(t + 1, &end, 16);
    if (*end) return -1;
    long long seq = (long long)(v ^ mask);
    return seq > 0 ? seq : -1;
}

int route_paging(srv_req *r, srv_resp *resp, char prefix, unsigned long long mask, int *limit,
                 long long *before) {
    const char *lim = srv_query(r, "limit"), *tok = srv_query(r, "page_token");
    *limit = LIST_DEFAULT;
    *before = 0;
    if (lim) {
        long v;
        if (srv_parse_whole(lim, 1, LIST_MAX, &v)) {
            srv_resp_problem(resp, 400, "limit must be an integer from 1 to 100", "limit",
                             "out of range");
            return -1;
        }
        *limit = (int)v;
    }
    if (tok && *tok) {
        *before = parse_token(tok, prefix, mask);
        if (*before < 0) {
            srv_resp_problem(resp, 400, "page_token is not one this server gave", "page_token",
                             "invalid token");
            return -1;
        }
    }
    return 0;
}

void route_jobs_list(srv_req *r, srv_resp *resp) {
    const char *state = srv_query(r, "state");
    const char *view = srv_query(r, "view");
    int brief = view && !strcmp(view, "brief");
    if (view && !brief && strcmp(view, "full")) {
        srv_resp_problem(resp, 400, "view must be full or brief", "view", "unknown view");
        return;
    }
    if (state) {
        int ok = 0;
        for (int i = 0; i < SRV_NSTATES; i++)
            ok |= !strcmp(state, srv_state_names[i]);
        if (!ok) {
            srv_resp_problem(resp, 400,
                             "state must be one of queued, running, succeeded, "
                             "failed, cancelled",
                             "state", "unknown state");
            return;
        }
    }
    int limit;
    long long before;
    if (route_paging(r, resp, 'p', TOKEN_MASK, &limit, &before)) return;
    srv_job_row *rows = calloc((size_t)limit + 1, sizeof *rows);
    if (!rows) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    int n = 0;
    if (srv_store_list(r->ctx->store, state, before, limit + 1, rows, &n) != SRV_OK) {
        free(rows);
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        return;
    }
    cJSON *root = cJSON_CreateObject();
    cJSON *arr = cJSON_AddArrayToObject(root, "jobs");
    int shown = n > limit ? limit : n;
    for (int i = 0; i < shown; i++) {
        cJSON *j = route_job_object(r->ctx, &rows[i]);
        /* brief: without the per-signal indicators (~8 KB of a job's ~10 KB), for pollers */
        cJSON *sum = brief ? cJSON_GetObjectItemCaseSensitive(j, "summary") : NULL;
        if (cJSON_IsObject(sum)) cJSON_DeleteItemFromObjectCaseSensitive(sum, "indicators");
        cJSON_AddItemToArray(arr, j);
    }
    if (n > limit) {
        char t[40];
        route_page_token('p', TOKEN_MASK, rows[limit - 1].seq, t);
        cJSON_AddStringToObject(root, "next_page_token", t);
    } /* no next_page_token: the last page (API.md) */
    for (int i = 0; i < n; i++)
        srv_job_row_clear(&rows[i]);
    free(rows);
    srv_resp_json(resp, 200, root);
}

void route_job_get(srv_req *r, srv_resp *resp) {
    srv_job_row row;
    if (route_load_job(r, resp, r->params[0], 0, &row)) return;
    srv_resp_json(resp, 200, route_job_object(r->ctx, &row));
    srv_job_row_clear(&row);
}

void route_job_delete(srv_req *r, srv_resp *resp) {
    const char *id = r->params[0];
    srv_job_row row;
    if (route_load_job(r, resp, id, 0, &row)) return;
    if (row.study_seq) { /* a study's jobs go with their study only */
        char d[256];
        snprintf(d, sizeof d,
                 "job %.64s belongs to study %.39s: delete the study (DELETE "
                 "/v1/studies/%.39s)",
                 id, row.study_id, row.study_id);
        srv_job_row_clear(&row);
        srv_resp_problem(resp, 409, d, "id", "a study's job");
        return;
    }
    srv_job_row_clear(&row);
    srv_queue_cancel(r->ctx->queue, id); /* a running job stops; its results are dropped */
    srv_status rc = srv_store_delete(r->ctx->store, id);
    if (rc == SRV_CONFLICT) {
        srv_resp_problem(resp, 409, "the job belongs to a study: delete the study", "id",
                         "a study's job");
        return;
    }
    if (rc == SRV_ERROR) {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        return;
    }
    if (rc == SRV_NOTFOUND) {
        srv_resp_problem(resp, 404, "no such job", "id", "unknown job");
        return;
    }
    srv_log("job %s deleted", id);
    srv_resp_text(resp, 204, NULL, NULL, 0);
}

void route_job_cancel(srv_req *r, srv_resp *resp) {
    const char *id = r->params[0];
    srv_ctx *ctx = r->ctx;
    srv_job_row row;
    if (route_load_job(r, resp, id, 0, &row)) return;
    int final = strcmp(row.state, "queued") && strcmp(row.state, "running");
    if (final) {
        char d[200];
        snprintf(d, sizeof d, "job %.64s is already %s", id, row.state);
        srv_job_row_clear(&row);
        srv_resp_problem(resp, 409, d, "state", "not queued or running");
        return;
    }
    srv_job_row_clear(&row);
    char now[32];
    srv_now_rfc3339(now);
    /* Queued: off the waiting list and cancelled in the store at once (a worker that popped
     * it meanwhile fails to claim it). Running here: the worker sees the flag within one
     * progress check and records the cancel; running elsewhere: the store carries it. */
    /* Running here: SRV_BUSY (flagged) or SRV_CONFLICT (past cancelling). */
    srv_status q = srv_queue_cancel(ctx->queue, id);
    int here = q == SRV_BUSY || q == SRV_CONFLICT;
    if (!here && srv_store_cancel_queued(ctx->store, id, now) == SRV_OK)
        srv_log("job %s queued -> cancelled", id);
    else if (!here)
        q = srv_queue_cancel(ctx->queue, id); /* it started between the two: flag it */
    here = q == SRV_BUSY || q == SRV_CONFLICT;
    /* Running on another node (a shared store): that node's heartbeat sees the request
     * within half a second and stops it there. */
    srv_status asked = SRV_ERROR;
    if (!here) {
        asked = srv_store_request_cancel(ctx->store, id);
        if (asked == SRV_OK) srv_log("job %s: cancel asked of the node running it", id);
    }
    if (route_load_job(r, resp, id, 0, &row)) return;
    /* Running elsewhere, and the store refused the request: that run is over (progress 1,
     * srv_store_past_cancelling) and its results are going in. */
    if (asked == SRV_NOTFOUND && !strcmp(row.state, "running")) q = SRV_CONFLICT;
    /* Past cancelling: its results are made and going into the store in one transaction
     * (worker.c passes that point only once they are all made), or already in. */
    if (q == SRV_CONFLICT || !strcmp(row.state, "succeeded") || !strcmp(row.state, "failed")) {
        char d[200];
        snprintf(d, sizeof d, "job %.64s is past cancelling: its run %s", id,
                 !strcmp(row.state, "failed")      ? "failed meanwhile"
                 : !strcmp(row.state, "succeeded") ? "is over and its results are stored"
                                                   : "is over and its results are being stored");
        srv_job_row_clear(&row);
        srv_resp_problem(resp, 409, d, "state", "past cancelling");
        return;
    }
    srv_resp_json(resp, 202, route_job_object(ctx, &row));
    srv_job_row_clear(&row);
}
