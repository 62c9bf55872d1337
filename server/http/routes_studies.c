/* routes_studies: POST/GET /v1/studies, GET/DELETE /v1/studies/{id}, cancel, table,
 * ranking and plots (API.md, Studies).
 *
 * Create: api_study_parse_opts validates everything (400/422 by JSON path, the job limit
 * --max-study-jobs, and every point of the design against the model's rules and this
 * server's per-job limits, --max-duration and --max-samples), then the study and all its job
 * rows go into the store in one transaction and the workers are told (they claim study jobs
 * from the store, never through the in-memory queue). An Idempotency-Key makes the same key
 * and the same canonical input answer 200 with the first study, another input 409, decided
 * in the store's insert transaction (two nodes racing with one key make one study). The
 * study object is computed from its jobs' states at each GET (counts by state, progress, an
 * estimate of the time left from the rate so far).
 * Table and ranking: routes_study_data.c; plots read the column they draw from there. */
#define _DEFAULT_SOURCE /* timegm */
#include "api.h"
#include "api_study_data.h"
#include "render.h"
#include "routes.h"
#include "study_plot.h"
#include "util.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void problem_from_errors(srv_resp *resp, const api_errors *e) {
    char *text = api_problem_json(
        e->status, e->status == 400 ? "Bad Request" : "Unprocessable Content", e->detail, e);
    if (!text) {
        srv_resp_problem(resp, 500, "out of memory", NULL, NULL);
        return;
    }
    srv_resp_text(resp, e->status, "application/problem+json", text, strlen(text));
}

/* "YYYY-MM-DDTHH:MM:SS.mmmZ" -> seconds since the epoch (NaN when malformed). */
static double rfc3339_seconds(const char *t) {
    struct tm tm = {0};
    int ms = 0;
    if (sscanf(t, "%d-%d-%dT%d:%d:%d.%dZ", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour,
               &tm.tm_min, &tm.tm_sec, &ms) < 6)
        return NAN;
    tm.tm_year -= 1900;
    tm.tm_mon -= 1;
    return (double)timegm(&tm) + ms / 1000.0;
}

static cJSON *study_object(srv_ctx *ctx, const srv_study_row *st) {
    srv_study_progress p;
    if (srv_store_study_progress(ctx->store, st->seq, &p) != SRV_OK) return NULL;
    long long total = 0, done = 0;
    for (int i = 0; i < SRV_NSTATES; i++)
        total += p.counts[i];
    done = p.counts[2] + p.counts[3] + p.counts[4];
    const long long waiting = p.counts[0] + p.counts[1];
    const char *state;
    if (waiting) /* a cancelled study's running jobs stop within a second */
        state = p.counts[1] || done ? "running" : "queued";
    else if (p.counts[2] == total) /* every job succeeded, a late cancel or not */
        state = "succeeded";
    else
        state = st->cancelled ? "cancelled" : "failed";
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    cJSON_AddStringToObject(o, "id", st->id);
    cJSON_AddStringToObject(o, "state", state);
    cJSON_AddStringToObject(o, "label", st->label ? st->label : "");
    cJSON_AddStringToObject(o, "created_at", st->created_at);
    if (!waiting && p.last_finished[0])
        cJSON_AddStringToObject(o, "finished_at", p.last_finished);
    else
        cJSON_AddNullToObject(o, "finished_at");
    cJSON *input = api_json_parse(st->input, strlen(st->input), NULL);
    cJSON_AddItemToObject(o, "input", input ? input : cJSON_CreateNull());
    cJSON *jobs = cJSON_AddObjectToObject(o, "jobs");
    cJSON_AddNumberToObject(jobs, "total", (double)total);
    for (int i = 0; i < SRV_NSTATES; i++)
        cJSON_AddNumberToObject(jobs, srv_state_names[i], (double)p.counts[i]);
    cJSON_AddNumberToObject(o, "progress", total ? (double)done / (double)total : 1.0);
    /* Time left: the rate since the first job started, over the jobs still to run. */
    double eta = NAN;
    if (!waiting) {
        eta = 0;
    } else if (done > 0 && p.first_started[0]) {
        char now[32];
        srv_now_rfc3339(now);
        double el = rfc3339_seconds(now) - rfc3339_seconds(p.first_started);
        if (el > 0) eta = el / (double)done * (double)waiting;
    }
    if (isfinite(eta))
        cJSON_AddNumberToObject(o, "eta_seconds", eta);
    else
        cJSON_AddNullToObject(o, "eta_seconds");
    cJSON *l = cJSON_AddObjectToObject(o, "links");
    char u[160];
    const char *names[] = {"self", "table", "ranking", "cancel"};
    const char *tails[] = {"", "/table", "/ranking", "/cancel"};
    for (int i = 0; i < 4; i++) {
        snprintf(u, sizeof u, "/v1/studies/%s%s", st->id, tails[i]);
        cJSON_AddStringToObject(l, names[i], u);
    }
    return o;
}

/* The stored study {id} (404 problem in resp when absent). 0 or -1. */
static int load_study(srv_req *r, srv_resp *resp, srv_study_row *row) {
    const char *id = r->params[0];
    memset(row, 0, sizeof *row);
    srv_status rc =
        srv_id_valid(id) ? srv_store_study_get(r->ctx->store, id, 0, row) : SRV_NOTFOUND;
    if (rc == SRV_OK) return 0;
    if (rc == SRV_NOTFOUND) {
        char d[200];
        snprintf(d, sizeof d, "no study with id '%.64s'", id);
        srv_resp_problem(resp, 404, d, "id", "unknown study");
    } else {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
    }
    return -1;
}

void route_studies_create(srv_req *r, srv_resp *resp) {
    srv_ctx *ctx = r->ctx;
    api_errors *errs = calloc(1, sizeof *errs);
    api_study *s = NULL;
    char *input = NULL;
    if (!errs) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    api_study_opts lim = {.max_jobs = ctx->limits.max_study_jobs,
                          .max_duration = ctx->limits.max_duration,
                          .max_samples = ctx->limits.max_samples};
    if (api_study_parse_opts(r->body, r->body_len, &lim, &s, errs) != 0) {
        problem_from_errors(resp, errs);
        goto out;
    }
    const size_t nj = api_study_jobs(s), nb = api_study_baselines(s);
    cJSON *canon = api_study_to_json(s);
    input = canon ? cJSON_PrintUnformatted(canon) : NULL;
    cJSON_Delete(canon);
    if (!input) {
        srv_resp_problem(resp, 500, "could not write the canonical input", NULL, NULL);
        goto out;
    }
    const char *key;
    if (route_idem_key(r, resp, &key)) goto out;
    srv_study_row row = {0};
    srv_new_id(row.id);
    srv_now_rfc3339(row.created_at);
    row.label = (char *)api_study_label(s);
    row.input = input;
    row.keep = api_study_keep_signals(s);
    double t0 = srv_monotonic();
    char existing[40] = "";
    srv_status rc =
        srv_store_study_insert_keyed(ctx->store, &row, (long long)nj, (long long)nb, key, existing);
    if (rc == SRV_CONFLICT) {
        char d[200];
        snprintf(d, sizeof d, "Idempotency-Key already used by study %s with a different request",
                 existing);
        srv_resp_problem(resp, 409, d, "Idempotency-Key", "key reused with another body");
        goto out;
    }
    if (rc != SRV_OK && rc != SRV_EXISTS) {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        goto out;
    }
    const char *id = rc == SRV_OK ? row.id : existing;
    if (rc == SRV_OK) {
        srv_log("study %s accepted: %zu jobs + %zu baseline (%.0f ms)", row.id, nj, nb,
                (srv_monotonic() - t0) * 1e3);
        srv_queue_studies_changed(ctx->queue);
    }
    srv_study_row got;
    if (srv_store_study_get(ctx->store, id, 0, &got) != SRV_OK) {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        goto out;
    }
    cJSON *o = study_object(ctx, &got);
    srv_study_row_clear(&got);
    if (!o) {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        goto out;
    }
    srv_resp_json(resp, rc == SRV_OK ? 202 : 200, o);
    snprintf(resp->location, sizeof resp->location, "/v1/studies/%s", id);
out:
    api_study_free(s);
    free(input);
    free(errs);
}

static const unsigned long long TOKEN_MASK = 0x57ed1e5c0ffee123ULL;

void route_studies_list(srv_req *r, srv_resp *resp) {
    int limit;
    long long before;
    if (route_paging(r, resp, 's', TOKEN_MASK, &limit, &before)) return;
    srv_study_row *rows = calloc((size_t)limit + 1, sizeof *rows);
    if (!rows) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    int n = 0;
    if (srv_store_study_list(r->ctx->store, before, limit + 1, rows, &n) != SRV_OK) {
        free(rows);
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        return;
    }
    cJSON *root = cJSON_CreateObject();
    cJSON *arr = cJSON_AddArrayToObject(root, "studies");
    int shown = n > limit ? limit : n;
    for (int i = 0; i < shown; i++) {
        cJSON *o = study_object(r->ctx, &rows[i]);
        if (o) cJSON_AddItemToArray(arr, o);
    }
    if (n > limit) {
        char t[40];
        route_page_token('s', TOKEN_MASK, rows[limit - 1].seq, t);
        cJSON_AddStringToObject(root, "next_page_token", t);
    }
    for (int i = 0; i < n; i++)
        srv_study_row_clear(&rows[i]);
    free(rows);
    srv_resp_json(resp, 200, root);
}

void route_study_get(srv_req *r, srv_resp *resp) {
    srv_study_row row;
    if (load_study(r, resp, &row)) return;
    cJSON *o = study_object(r->ctx, &row);
    srv_study_row_clear(&row);
    if (o)
        srv_resp_json(resp, 200, o);
    else
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
}

void route_study_cancel(srv_req *r, srv_resp *resp) {
    srv_study_row row;
    if (load_study(r, resp, &row)) return;
    char now[32];
    srv_now_rfc3339(now);
    /* Store first (flag + queued jobs), then the running ones' flags: a worker that claimed
     * a job just before sees the flag when it starts (worker.c). */
    int n = 0;
    srv_status rc = srv_store_study_cancel(r->ctx->store, row.seq, now, &n);
    int running = rc == SRV_OK ? srv_queue_cancel_study(r->ctx->queue, row.seq) : 0;
    if (rc == SRV_CONFLICT) {
        cJSON *o = study_object(r->ctx, &row);
        const cJSON *state = cJSON_GetObjectItemCaseSensitive(o, "state");
        char detail[160];
        snprintf(detail, sizeof detail, "study %s is already %s: every job is final", row.id,
                 cJSON_IsString(state) ? state->valuestring : "finished");
        cJSON_Delete(o);
        srv_study_row_clear(&row);
        srv_resp_problem(resp, 409, detail, "state", "no job queued or running");
        return;
    }
    if (rc != SRV_OK) {
        srv_study_row_clear(&row);
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        return;
    }
    srv_log("study %s cancelled: %d queued job(s), %d running", row.id, n, running);
    row.cancelled = 1;
    cJSON *o = study_object(r->ctx, &row);
    srv_study_row_clear(&row);
    if (o)
        srv_resp_json(resp, 202, o);
    else
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
}

void route_study_delete(srv_req *r, srv_resp *resp) {
    srv_study_row row;
    if (load_study(r, resp, &row)) return;
    char now[32];
    srv_now_rfc3339(now);
    srv_store_study_cancel(r->ctx->store, row.seq, now, NULL);
    srv_queue_cancel_study(r->ctx->queue, row.seq); /* running ones stop; results dropped */
    srv_status rc = srv_store_study_delete(r->ctx->store, row.seq); /* gone already: 204 too */
    srv_studies_forget(srv_queue_studies(r->ctx->queue), row.seq);
    srv_log("study %s deleted", row.id);
    srv_study_row_clear(&row);
    if (rc == SRV_ERROR) {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        return;
    }
    srv_resp_text(resp, 204, NULL, NULL, 0);
}

/* The study {id} parsed (borrowed from the cache until release). NULL with resp set. */
const api_study *route_study_acquire(srv_req *r, srv_resp *resp, srv_study_row *row) {
    if (load_study(r, resp, row)) return NULL;
    const api_study *s = srv_studies_acquire(srv_queue_studies(r->ctx->queue), row->seq);
    if (!s) {
        srv_study_row_clear(row);
        srv_resp_problem(resp, 500, "the stored study no longer parses", NULL, NULL);
    }
    return s;
}

char *route_study_job_request(srv_ctx *ctx, const srv_job_row *row) {
    srv_studies *cache = srv_queue_studies(ctx->queue);
    const api_study *s = srv_studies_acquire(cache, row->study_seq);
    cJSON *body = s ? srv_study_body(s, row->study_index) : NULL;
    srv_studies_release(cache, s);
    char *text = body ? cJSON_PrintUnformatted(body) : NULL;
    cJSON_Delete(body);
    return text;
}

cJSON *route_study_member(srv_ctx *ctx, const srv_job_row *row, cJSON **input) {
    *input = NULL;
    if (!row->study_seq) return NULL;
    cJSON *m = cJSON_CreateObject();
    if (!m) return NULL;
    cJSON_AddStringToObject(m, "id", row->study_id);
    if (row->study_index >= 0)
        cJSON_AddNumberToObject(m, "index", (double)row->study_index);
    else
        cJSON_AddNumberToObject(m, "baseline", (double)(-1 - row->study_index));
    char u[120];
    snprintf(u, sizeof u, "/v1/studies/%s", row->study_id);
    cJSON_AddStringToObject(m, "href", u);
    /* The job's canonical input, regenerated from its study (rows do not store it). */
    char *text = route_study_job_request(ctx, row);
    api_request *req = text ? malloc(sizeof *req) : NULL;
    api_errors *errs = req ? malloc(sizeof *errs) : NULL;
    if (errs && api_request_parse(text, strlen(text), req, errs) == 0)
        *input = api_request_to_json(req);
    free(text);
    free(req);
    free(errs);
    return m;
}

/* A whole number in [lo, hi] from a query value; 1 ok, 0 absent, -1 bad (400 in resp). */
static int query_int(srv_req *r, srv_resp *resp, const char *name, long lo, long hi, int *out) {
    const char *v = srv_query(r, name);
    if (!v) return 0;
    long x;
    if (srv_parse_whole(v, lo, hi, &x)) {
        char d[120];
        snprintf(d, sizeof d, "%s must be a whole number from %ld to %ld", name, lo, hi);
        srv_resp_problem(resp, 400, d, name, "out of range");
        return -1;
    }
    *out = (int)x;
    return 1;
}

void route_study_plot(srv_req *r, srv_resp *resp) {
    const char *sig = r->params[1], *file = r->params[2];
    size_t fl = strlen(file);
    if (fl <= 4 || strcmp(file + fl - 4, ".png")) {
        srv_resp_problem(resp, 404,
                         "study plots are PNG files: "
                         "/v1/studies/{id}/plots/{signal}/{indicator}.png",
                         "indicator", "not a .png name");
        return;
    }
    if (route_find_signal(resp, sig) < 0) return;
    char ind[128];
    snprintf(ind, sizeof ind, "%.*s", (int)(fl - 4), file);
    int width = 0, height = 0;
    if (query_int(r, resp, "width", RENDER_WIDTH_MIN, RENDER_WIDTH_MAX, &width) < 0 ||
        query_int(r, resp, "height", RENDER_HEIGHT_MIN, RENDER_HEIGHT_MAX, &height) < 0)
        return;
    srv_study_row row;
    const api_study *s = route_study_acquire(r, resp, &row);
    if (!s) return;
    const char *xq = srv_query(r, "x"), *gq = srv_query(r, "group");
    int x = xq ? api_study_factor_index(s, xq) : 0;
    int group =
        gq ? (*gq ? api_study_factor_index(s, gq) : -1) : (api_study_nfactors(s) > 1 ? 1 : -1);
    api_study_data *d = NULL;
    char err[200] = "";
    if (!api_study_nfactors(s) || x < 0 || !api_study_factor_numeric(s, (size_t)x)) {
        srv_resp_problem(resp, 400, "x must name a numeric factor of the study", "x",
                         "not a numeric factor");
        goto out;
    }
    if ((gq && *gq && group < 0) || group == x) {
        srv_resp_problem(resp, 400, "group must name another factor of the study (or be empty)",
                         "group", "not another factor");
        goto out;
    }
    /* a TSA indicator without its shaft is the pinion's */
    char colind[160];
    snprintf(colind, sizeof colind, "%s", ind);
    int oom = 0;
    d = api_study_data_new(s, sig, colind, 0, err, sizeof err, &oom);
    if (d && api_study_data_columns(d) > 1) {
        api_study_data_free(d);
        snprintf(colind, sizeof colind, "pinion.%s", ind);
        d = api_study_data_new(s, sig, colind, 0, err, sizeof err, &oom);
    }
    if (!d) {
        if (oom)
            srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        else
            srv_resp_problem(resp, 404, "no such indicator (fm4, pinion.fm4, wheel.na4, rms, ...)",
                             "indicator", "unknown indicator");
        goto out;
    }
    api_study_data_free(d);
    d = route_study_data_load(r, resp, &row, s, sig, colind, 0);
    if (!d) goto out;
    char column[300];
    snprintf(column, sizeof column, "%s.%s", sig, colind);
    unsigned char *png = NULL;
    size_t len = 0;
    render_status rs =
        srv_study_plot(d, s, column, x, group, width, height, &png, &len, err, sizeof err);
    if (rs == RENDER_OK) {
        char *body = malloc(len ? len : 1);
        if (body) {
            memcpy(body, png, len);
            srv_resp_text(resp, 200, "image/png", body, len);
        } else {
            srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        }
        render_free(png);
    } else if (rs == RENDER_EINVAL) {
        srv_resp_problem(resp, 422, err, "x", err);
    } else if (rs == RENDER_ENOMEM) {
        srv_resp_problem(resp, 503, "out of memory while rendering", NULL, NULL);
    } else {
        srv_resp_problem(resp, 500, err[0] ? err : render_strerror(rs), NULL, NULL);
    }
out:
    api_study_data_free(d);
    srv_studies_release(srv_queue_studies(r->ctx->queue), s);
    srv_study_row_clear(&row);
}
