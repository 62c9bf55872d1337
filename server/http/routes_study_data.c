/* routes_study_data: GET /v1/studies/{id}/table and /ranking (API.md, Studies), and the
 * data a study plot reads.
 *
 * Both read the study's jobs from the store in pages (srv_store_study_jobs_page, keyset by
 * study index), so no request holds every job's row at once. The table is streamed: its
 * answer is written as it is sent (srv_resp_stream), a page of rows at a time, by the same
 * pieces api_study_data_csv/_json are made of (api_study_table_*), so the bytes are the
 * ones `drivetrain study` writes; its memory is one page of rows and its text, whatever the
 * study's size. The promised row count (JSON's "index") is the study's job count when the
 * table starts; should rows go away meanwhile (the study deleted), the connection is cut
 * rather than ending a short table that looks whole. The ranking keeps one double per job
 * and ranking column (api_study_data, its order statistics need them; the cell bound
 * below caps that), read page by page. http.c counts these routes against --max-heavy. */
#include "api.h"
#include "api_study_data.h"
#include "routes.h"
#include "util.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { TOP_DEFAULT = 20, PAGE = 64 };
/* Bound on the cells one ranking or plot request holds (jobs x columns, 8 bytes each). */
static const double MAX_CELLS = 60e6;

/* The values of a job's columns (vals) from its vector or, for rows stored before
 * migration 0004, its summary. 0, or -1 out of memory. */
static int job_values(const api_study_data *d, srv_study_job *j, double *vec, double *vals) {
    if (j->ind && j->nind == API_IND_VECTOR) {
        api_study_data_pick(d, j->ind, vals);
        return 0;
    }
    cJSON *sum = j->summary ? api_json_parse(j->summary, strlen(j->summary), NULL) : NULL;
    if (j->summary && !sum) return -1;
    if (sum) api_indicator_vector(sum, vec);
    cJSON_Delete(sum);
    api_study_data_pick(d, sum ? vec : NULL, vals);
    return 0;
}

/* The column set of signals= and indicators= (400 in resp when a name is unknown). */
static api_study_data *columns(srv_resp *resp, const api_study *s, const char *signals,
                               const char *indicators, int ranking) {
    char err[200];
    int oom = 0;
    api_study_data *d = api_study_data_new(s, signals, indicators, ranking, err, sizeof err, &oom);
    if (!d && oom)
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    else if (!d)
        srv_resp_problem(resp, 400, err, strncmp(err, "signals", 7) ? "indicators" : "signals",
                         err);
    return d;
}

api_study_data *route_study_data_load(srv_req *r, srv_resp *resp, const srv_study_row *row,
                                      const api_study *s, const char *signals,
                                      const char *indicators, int ranking) {
    api_study_data *d = columns(resp, s, signals, indicators, ranking);
    if (!d) return NULL;
    if ((double)row->njobs * (double)api_study_data_columns(d) > MAX_CELLS) {
        api_study_data_free(d);
        srv_resp_problem(resp, 422,
                         "the study is too large for one answer with these columns: choose "
                         "fewer signals= or indicators=",
                         "signals", "too many cells");
        return NULL;
    }
    double *vec = malloc(API_IND_VECTOR * sizeof *vec);
    double *vals = malloc((api_study_data_columns(d) + 1) * sizeof *vals);
    long long after = SRV_STUDY_FIRST;
    int ok = vec && vals, failed = 0;
    while (ok) {
        size_t n = 0;
        srv_study_job *jobs = srv_store_study_jobs_page(r->ctx->store, row->seq, 1, after, PAGE,
                                                        &n);
        if (!jobs) {
            failed = 1;
            break;
        }
        for (size_t i = 0; i < n && ok; i++) {
            ok = job_values(d, &jobs[i], vec, vals) == 0 &&
                 api_study_data_add_values(d, jobs[i].id, jobs[i].state, jobs[i].index,
                                           vals) == 0;
            after = jobs[i].index;
        }
        srv_study_jobs_free(jobs, n);
        if (n < PAGE) break;
    }
    free(vec);
    free(vals);
    if (failed || !ok) {
        api_study_data_free(d);
        if (failed)
            srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
        else
            srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return NULL;
    }
    return d;
}

/* ---- the streamed table ---- */

enum { T_HEAD, T_INDEX, T_MIDDLE, T_ROWS, T_TAIL, T_END };

typedef struct {
    srv_ctx *ctx;
    srv_study_row row;
    const api_study *s; /* held from the study cache until done */
    api_study_data *d;  /* the columns (no rows) */
    int json, phase;
    size_t total, indexed, rows; /* rows promised, index numbers written, rows written */
    long long after;             /* the study index of the last row read */
    api_text out;
    size_t sent; /* bytes of out already handed to MHD */
    double *vec, *vals;
} table_stream;

/* The next piece of the table into t->out. 0, or -1 (store failure, rows gone, memory). */
static int table_next(table_stream *t) {
    t->out.len = 0;
    if (t->out.p) t->out.p[0] = 0;
    switch (t->phase) {
    case T_HEAD:
        api_study_table_head(t->d, t->json, &t->out);
        t->phase = t->json ? T_INDEX : T_ROWS;
        break;
    case T_INDEX: { /* JSON's index numbers, 8192 at a time */
        size_t to = t->indexed + 8192 < t->total ? t->indexed + 8192 : t->total;
        api_study_table_index(1, t->indexed, to, &t->out);
        t->indexed = to;
        if (to == t->total) t->phase = T_MIDDLE;
        break;
    }
    case T_MIDDLE:
        api_study_table_middle(1, &t->out);
        t->phase = T_ROWS;
        break;
    case T_ROWS: {
        size_t n = 0;
        srv_study_job *jobs = srv_store_study_jobs_page(t->ctx->store, t->row.seq, 1, t->after,
                                                        PAGE, &n);
        if (!jobs) return -1;
        int ok = 1;
        for (size_t i = 0; i < n && ok && t->rows < t->total; i++) {
            ok = job_values(t->d, &jobs[i], t->vec, t->vals) == 0;
            if (ok)
                api_study_table_row(t->d, t->json, t->rows++, jobs[i].id, jobs[i].state,
                                    jobs[i].index, t->vals, &t->out);
            t->after = jobs[i].index;
        }
        srv_study_jobs_free(jobs, n);
        if (!ok) return -1;
        if (n < PAGE || t->rows == t->total) {
            if (t->rows != t->total) {
                srv_log("study %s: table cut at %zu of %zu rows (jobs went away)", t->row.id,
                        t->rows, t->total);
                return -1;
            }
            t->phase = T_TAIL;
        }
        break;
    }
    case T_TAIL:
        api_study_table_tail(t->json, &t->out);
        t->phase = T_END;
        break;
    default: break;
    }
    return t->out.oom ? -1 : 0;
}

static long table_fill(void *cls, char *buf, size_t max) {
    table_stream *t = cls;
    while (t->sent == t->out.len) {
        if (t->phase == T_END) return 0;
        t->sent = 0;
        if (table_next(t)) return -1;
    }
    size_t n = t->out.len - t->sent;
    if (n > max) n = max;
    memcpy(buf, t->out.p + t->sent, n);
    t->sent += n;
    return (long)n;
}

static void table_done(void *cls) {
    table_stream *t = cls;
    if (!t) return;
    api_study_data_free(t->d);
    if (t->s) srv_studies_release(srv_queue_studies(t->ctx->queue), t->s);
    srv_study_row_clear(&t->row);
    free(t->out.p);
    free(t->vec);
    free(t->vals);
    free(t);
}

void route_study_table(srv_req *r, srv_resp *resp) {
    const char *format = srv_query(r, "format");
    int json = format && !strcmp(format, "json");
    if (format && !json && strcmp(format, "csv")) {
        srv_resp_problem(resp, 400, "format must be csv or json", "format", "unknown format");
        return;
    }
    table_stream *t = calloc(1, sizeof *t);
    if (!t) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    t->ctx = r->ctx;
    t->json = json;
    t->after = SRV_STUDY_FIRST;
    t->s = route_study_acquire(r, resp, &t->row);
    if (!t->s) {
        free(t);
        return;
    }
    t->d = columns(resp, t->s, srv_query(r, "signals"), srv_query(r, "indicators"), 0);
    srv_study_progress p;
    if (t->d && srv_store_study_progress(r->ctx->store, t->row.seq, &p) != 0) {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
    } else if (t->d) {
        for (int i = 0; i < SRV_NSTATES; i++) t->total += (size_t)p.counts[i];
        t->vec = malloc(API_IND_VECTOR * sizeof *t->vec);
        t->vals = malloc((api_study_data_columns(t->d) + 1) * sizeof *t->vals);
        if (t->vec && t->vals) {
            srv_resp_stream(resp, 200, json ? "application/json" : "text/csv; charset=utf-8",
                            table_fill, table_done, t);
            return;
        }
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    }
    table_done(t);
}

/* ---- the ranking ---- */

void route_study_ranking(srv_req *r, srv_resp *resp) {
    const char *t = srv_query(r, "top");
    size_t top = TOP_DEFAULT;
    if (t) {
        long v;
        if (srv_parse_whole(t, 1, 100000, &v)) {
            srv_resp_problem(resp, 400, "top must be an integer from 1 to 100000", "top",
                             "out of range");
            return;
        }
        top = (size_t)v;
    }
    srv_study_row row;
    const api_study *s = route_study_acquire(r, resp, &row);
    if (!s) return;
    api_study_data *d = route_study_data_load(r, resp, &row, s, srv_query(r, "signals"),
                                              srv_query(r, "indicators"), 1);
    if (d) {
        cJSON *o = api_study_data_ranking(d, row.id, top);
        if (o)
            srv_resp_json(resp, 200, o);
        else
            srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        api_study_data_free(d);
    }
    srv_studies_release(srv_queue_studies(r->ctx->queue), s);
    srv_study_row_clear(&row);
}
