/* routes_service: /v1/model (with the table of plot kinds), /v1/modal, /v1/openapi.json, /healthz,
 * /metrics, /v1/nodes. /v1/model's text is built once (pthread_once) and copied per answer; POST
 * /v1/modal is an eigenvalue problem of size 26 (LAPACK, about a millisecond), done on the HTTP
 * thread as API.md asks ("synchronously"); it is not a simulation. */
#include "api.h"
#include "dt_modal.h"
#include "metrics.h"
#include "plots.h"
#include "render.h"
#include "routes.h"
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

extern const char srv_openapi_json[];
extern const unsigned long srv_openapi_json_len;

static pthread_once_t model_once = PTHREAD_ONCE_INIT;
static char *model_text;

/* The model (api_model_json) and the table of plot kinds (plots.h), which the web page builds
 * its plot choices from. */
static void build_model(void) {
    cJSON *j = api_model_json(), *kinds = j ? srv_plot_kinds_json() : NULL;
    if (!kinds || !cJSON_AddItemToObject(j, "plot_kinds", kinds)) {
        cJSON_Delete(kinds);
        cJSON_Delete(j);
        j = NULL;
    }
    model_text = j ? cJSON_PrintUnformatted(j) : NULL;
    cJSON_Delete(j);
}

static char *dup_bytes(const char *p, size_t n) {
    char *d = malloc(n + 1);
    if (d) {
        memcpy(d, p, n);
        d[n] = 0;
    }
    return d;
}

void route_model(srv_req *r, srv_resp *resp) {
    (void)r;
    pthread_once(&model_once, build_model);
    char *t = model_text ? strdup(model_text) : NULL;
    if (!t) {
        srv_resp_problem(resp, 500, "could not describe the model", NULL, NULL);
        return;
    }
    srv_resp_text(resp, 200, "application/json", t, strlen(t));
}

void route_modal(srv_req *r, srv_resp *resp) {
    api_errors *errs = calloc(1, sizeof *errs);
    dt_params *p = malloc(sizeof *p);
    if (!errs || !p) {
        free(errs);
        free(p);
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    if (api_modal_request_parse(r->body, r->body_len, p, errs) != 0) {
        char *text = api_problem_json(errs->status,
                                      errs->status == 400 ? "Bad Request" : "Unprocessable Content",
                                      errs->detail, errs);
        if (text)
            srv_resp_text(resp, errs->status, "application/problem+json", text, strlen(text));
        else
            srv_resp_problem(resp, 500, "out of memory", NULL, NULL);
    } else {
        dt_mode modes[26];
        size_t n_osc = 0, n_real = 0;
        char err[256] = "";
        if (dt_modal(p, modes, &n_osc, &n_real, err, sizeof err) != DT_OK)
            srv_resp_problem(resp, 422, err[0] ? err : "modal analysis failed", "params",
                             "no modal solution");
        else
            srv_resp_json(resp, 200, api_modal_json(modes, n_osc, n_real));
    }
    free(errs);
    free(p);
}

void route_openapi(srv_req *r, srv_resp *resp) {
    (void)r;
    char *t = dup_bytes(srv_openapi_json, srv_openapi_json_len);
    if (!t) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    srv_resp_text(resp, 200, "application/json", t, srv_openapi_json_len);
}

void route_healthz(srv_req *r, srv_resp *resp) {
    srv_store *st = r->ctx->store;
    /* A node whose database is gone is not healthy (a balancer should send elsewhere). The
     * flag is fresh (the node's heartbeat touches the database twice a second); while it is
     * up, one query confirms it, so the first probe after the database is back says ok. */
    long long counts[SRV_NSTATES];
    if (srv_store_unavailable(st) && srv_store_counts(st, counts) != SRV_OK) {
        srv_resp_problem(resp, 503,
                         "database unavailable: this node reconnects by itself; requests "
                         "that need the store get 503 meanwhile",
                         NULL, NULL);
        resp->retry_after = 1;
        return;
    }
    if (srv_store_full(st)) {
        srv_resp_problem(resp, 503,
                         "storage full: the database cannot take writes; new jobs get 507 "
                         "until there is space again",
                         NULL, NULL);
        resp->retry_after = 30;
        return;
    }
    char *t = strdup("{\"status\":\"ok\"}");
    srv_resp_text(resp, 200, "application/json", t, t ? strlen(t) : 0);
}

/* The exposition text of GET /metrics: the store's jobs by state, the queue's gauges, the
 * process's counters (metrics.c) and the plot cache. Returns new memory, length in *len. */
static char *metrics_text(srv_store *st, srv_queue *q, const char *node, size_t *len) {
    srv_buf b = {0};
    /* Per node: each serve process answers for itself; a scraper tells them apart by this
     * label (the jobs gauges are the shared store's, the same on every node). */
    srv_buf_printf(&b,
                   "# HELP drivetrain_node_info The node answering (its id).\n"
                   "# TYPE drivetrain_node_info gauge\n"
                   "drivetrain_node_info{node=\"%s\"} 1\n",
                   node ? node : "");
    long long counts[SRV_NSTATES];
    int ok = srv_store_counts(st, counts) == SRV_OK;
    srv_buf_puts(&b, "# HELP drivetrain_jobs Jobs in the store by state.\n"
                     "# TYPE drivetrain_jobs gauge\n");
    for (int i = 0; i < SRV_NSTATES; i++)
        srv_buf_printf(&b, "drivetrain_jobs{state=\"%s\"} %lld\n", srv_state_names[i],
                       ok ? counts[i] : 0);
    srv_queue_stats qs;
    srv_queue_get_stats(q, &qs);
    srv_buf_printf(&b,
                   "# HELP drivetrain_queue_depth Jobs waiting for a worker.\n"
                   "# TYPE drivetrain_queue_depth gauge\n"
                   "drivetrain_queue_depth %zu\n"
                   "# HELP drivetrain_queue_capacity Waiting jobs accepted before 503.\n"
                   "# TYPE drivetrain_queue_capacity gauge\n"
                   "drivetrain_queue_capacity %zu\n"
                   "# HELP drivetrain_workers Worker threads.\n"
                   "# TYPE drivetrain_workers gauge\n"
                   "drivetrain_workers %d\n"
                   "# HELP drivetrain_workers_busy Workers running a job.\n"
                   "# TYPE drivetrain_workers_busy gauge\n"
                   "drivetrain_workers_busy %d\n",
                   qs.depth, qs.capacity, qs.workers, qs.busy);
    srv_metrics_put(&b);
    size_t entries = 0, bytes = 0;
    unsigned long hits = 0, misses = 0;
    render_cache_stats(&entries, &bytes, &hits, &misses);
    srv_buf_printf(&b,
                   "# HELP drivetrain_plot_cache_entries PNGs in the plot cache.\n"
                   "# TYPE drivetrain_plot_cache_entries gauge\n"
                   "drivetrain_plot_cache_entries %zu\n"
                   "# HELP drivetrain_plot_cache_bytes Bytes of PNGs in the plot cache.\n"
                   "# TYPE drivetrain_plot_cache_bytes gauge\n"
                   "drivetrain_plot_cache_bytes %zu\n"
                   "# HELP drivetrain_plot_cache_lookups_total Plot cache lookups by result.\n"
                   "# TYPE drivetrain_plot_cache_lookups_total counter\n"
                   "drivetrain_plot_cache_lookups_total{result=\"hit\"} %lu\n"
                   "drivetrain_plot_cache_lookups_total{result=\"miss\"} %lu\n",
                   entries, bytes, hits, misses);
    return srv_buf_take(&b, len);
}

void route_metrics(srv_req *r, srv_resp *resp) {
    size_t len = 0;
    char *t = metrics_text(r->ctx->store, r->ctx->queue, r->ctx->node_id, &len);
    if (!t) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    srv_resp_text(resp, 200, "text/plain; version=0.0.4; charset=utf-8", t, len);
}

void route_nodes(srv_req *r, srv_resp *resp) {
    enum { CAP = 256 };
    srv_node_row *rows = calloc(CAP, sizeof *rows);
    if (!rows) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    int n = 0;
    if (srv_store_nodes(r->ctx->store, rows, CAP, &n) != SRV_OK) {
        free(rows);
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        return;
    }
    cJSON *o = cJSON_CreateObject(), *arr = cJSON_AddArrayToObject(o, "nodes");
    for (int i = 0; i < n; i++) {
        const srv_node_row *x = &rows[i];
        cJSON *e = cJSON_CreateObject();
        cJSON_AddStringToObject(e, "id", x->id);
        cJSON_AddStringToObject(e, "host", x->host);
        cJSON_AddStringToObject(e, "started_at", x->started_at);
        cJSON_AddStringToObject(e, "heartbeat_at", x->heartbeat_at);
        cJSON_AddNumberToObject(e, "workers", x->workers);
        cJSON_AddNumberToObject(e, "busy", x->alive ? x->busy : 0); /* a dead node runs nothing */
        cJSON_AddNumberToObject(e, "jobs_done", (double)x->jobs_done);
        cJSON_AddBoolToObject(e, "alive", x->alive);
        cJSON_AddBoolToObject(e, "self", r->ctx->node_id && !strcmp(x->id, r->ctx->node_id));
        cJSON_AddItemToArray(arr, e);
    }
    free(rows);
    srv_resp_json(resp, 200, o);
}
