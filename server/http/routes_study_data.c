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
 * rather than ending a short table that looks whole. The ranking is streamed too
 * (api_study_rank.h): pass 1 over the pages in the handler (its errors are still statuses),
 * then its text as it is sent, each group of shown columns reading the study once more.
 * Plots read their one column into an api_study_data (the cell bound below caps it).
 * http.c counts these routes against --max-heavy. */
#include "api.h"
#include "api_detect.h"
#include "api_study_data.h"
#include "api_study_rank.h"
#include "routes.h"
#include "util.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { TOP_DEFAULT = 20, PAGE = 64 };
/* Bound on the cells a plot request holds (jobs x columns, 8 bytes each). */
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

/* Calls fn(cls, index, vals) for every job of the study in table order, a page at a time:
 * vals its values for d's columns. 0; -1 the store failed; -2 out of memory (or fn's -1). */
static int each_job(srv_ctx *ctx, long long seq, const api_study_data *d,
                    int (*fn)(void *cls, const srv_study_job *j, const double *vals), void *cls) {
    double *vec = malloc(API_IND_VECTOR * sizeof *vec);
    double *vals = malloc((api_study_data_columns(d) + 1) * sizeof *vals);
    long long after = SRV_STUDY_FIRST;
    int rc = vec && vals ? 0 : -2;
    while (rc == 0) {
        size_t n = 0;
        srv_study_job *jobs = srv_store_study_jobs_page(ctx->store, seq, 1, after, PAGE, &n);
        if (!jobs) {
            rc = -1;
            break;
        }
        for (size_t i = 0; i < n && rc == 0; i++) {
            if (job_values(d, &jobs[i], vec, vals) || fn(cls, &jobs[i], vals)) rc = -2;
            after = jobs[i].index;
        }
        srv_study_jobs_free(jobs, n);
        if (n < PAGE) break;
    }
    free(vec);
    free(vals);
    return rc;
}

/* The answer to each_job's failure rc in resp. */
static void each_job_failed(srv_resp *resp, int rc) {
    if (rc == -1)
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
    else
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
}

static int add_to_data(void *cls, const srv_study_job *j, const double *vals) {
    return api_study_data_add_values(cls, j->id, j->state, j->index, vals);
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
    int rc = each_job(r->ctx, row->seq, d, add_to_data, d);
    if (rc) {
        api_study_data_free(d);
        each_job_failed(resp, rc);
        return NULL;
    }
    return d;
}

/* ---- what both streams share: the study held, the piece being sent ---- */

enum { END = 100 }; /* the phase after the last piece */

typedef struct study_stream study_stream;
struct study_stream {
    srv_ctx *ctx;
    srv_study_row row;
    const api_study *s; /* held from the study cache until done */
    api_study_data *d;  /* the columns (no rows) */
    int phase;
    api_text out;                      /* the piece being sent */
    size_t sent;                       /* bytes of it already handed to MHD */
    int (*next)(study_stream *);       /* the next piece into out: 0, or -1 */
    void (*free_rest)(study_stream *); /* frees what the kind of stream adds */
};

static long stream_fill(void *cls, char *buf, size_t max) {
    study_stream *t = cls;
    while (t->sent == t->out.len) {
        if (t->phase == END) return 0;
        t->sent = 0;
        t->out.len = 0;
        if (t->out.p) t->out.p[0] = 0;
        if (t->next(t) || t->out.oom) return -1;
    }
    size_t n = t->out.len - t->sent;
    if (n > max) n = max;
    memcpy(buf, t->out.p + t->sent, n);
    t->sent += n;
    return (long)n;
}

static void stream_done(void *cls) {
    study_stream *t = cls;
    if (!t) return;
    if (t->free_rest) t->free_rest(t);
    api_study_data_free(t->d);
    if (t->s) srv_studies_release(srv_queue_studies(t->ctx->queue), t->s);
    srv_study_row_clear(&t->row);
    free(t->out.p);
    free(t);
}

/* A stream of `size` bytes (its study_stream first) for the study {id}: NULL with an answer
 * in resp (404, 500, 503). */
static study_stream *stream_new(srv_req *r, srv_resp *resp, size_t size,
                                int (*next)(study_stream *), void (*free_rest)(study_stream *)) {
    study_stream *t = calloc(1, size);
    if (!t) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return NULL;
    }
    t->ctx = r->ctx;
    t->next = next;
    t->free_rest = free_rest;
    t->s = route_study_acquire(r, resp, &t->row);
    if (!t->s) {
        free(t);
        return NULL;
    }
    return t;
}

/* ---- the streamed table ---- */

enum { T_HEAD, T_INDEX, T_MIDDLE, T_ROWS, T_TAIL };

typedef struct {
    study_stream b;
    int json;
    size_t total, indexed, rows; /* rows promised, index numbers written, rows written */
    long long after;             /* the study index of the last row read */
    double *vec, *vals;
} table_stream;

/* The next piece of the table into out. 0, or -1 (store failure, rows gone, memory). */
static int table_next(study_stream *b) {
    table_stream *t = (table_stream *)b;
    switch (b->phase) {
    case T_HEAD:
        api_study_table_head(b->d, t->json, &b->out);
        b->phase = t->json ? T_INDEX : T_ROWS;
        break;
    case T_INDEX: { /* JSON's index numbers, 8192 at a time */
        size_t to = t->indexed + 8192 < t->total ? t->indexed + 8192 : t->total;
        api_study_table_index(1, t->indexed, to, &b->out);
        t->indexed = to;
        if (to == t->total) b->phase = T_MIDDLE;
        break;
    }
    case T_MIDDLE:
        api_study_table_middle(1, &b->out);
        b->phase = T_ROWS;
        break;
    case T_ROWS: {
        size_t n = 0;
        srv_study_job *jobs =
            srv_store_study_jobs_page(b->ctx->store, b->row.seq, 1, t->after, PAGE, &n);
        if (!jobs) return -1;
        int ok = 1;
        for (size_t i = 0; i < n && ok && t->rows < t->total; i++) {
            ok = job_values(b->d, &jobs[i], t->vec, t->vals) == 0;
            if (ok)
                api_study_table_row(b->d, t->json, t->rows++, jobs[i].id, jobs[i].state,
                                    jobs[i].index, t->vals, &b->out);
            t->after = jobs[i].index;
        }
        srv_study_jobs_free(jobs, n);
        if (!ok) return -1;
        if (n < PAGE || t->rows == t->total) {
            if (t->rows != t->total) {
                srv_log("study %s: table cut at %zu of %zu rows (jobs went away)", b->row.id,
                        t->rows, t->total);
                return -1;
            }
            b->phase = T_TAIL;
        }
        break;
    }
    case T_TAIL:
        api_study_table_tail(t->json, &b->out);
        b->phase = END;
        break;
    default:
        break;
    }
    return 0;
}

static void table_free(study_stream *b) {
    table_stream *t = (table_stream *)b;
    free(t->vec);
    free(t->vals);
}

void route_study_table(srv_req *r, srv_resp *resp) {
    const char *format = srv_query(r, "format");
    int json = format && !strcmp(format, "json");
    if (format && !json && strcmp(format, "csv")) {
        srv_resp_problem(resp, 400, "format must be csv or json", "format", "unknown format");
        return;
    }
    table_stream *t = (table_stream *)stream_new(r, resp, sizeof *t, table_next, table_free);
    if (!t) return;
    t->json = json;
    t->after = SRV_STUDY_FIRST;
    study_stream *b = &t->b;
    b->d = columns(resp, b->s, srv_query(r, "signals"), srv_query(r, "indicators"), 0);
    srv_study_progress p;
    if (b->d && srv_store_study_progress(r->ctx->store, b->row.seq, &p) != SRV_OK) {
        srv_resp_problem(resp, 500, "the store failed", NULL, NULL);
    } else if (b->d) {
        for (int i = 0; i < SRV_NSTATES; i++)
            t->total += (size_t)p.counts[i];
        t->vec = malloc(API_IND_VECTOR * sizeof *t->vec);
        t->vals = malloc((api_study_data_columns(b->d) + 1) * sizeof *t->vals);
        if (t->vec && t->vals) {
            srv_resp_stream(resp, 200, json ? "application/json" : "text/csv; charset=utf-8",
                            stream_fill, stream_done, t);
            return;
        }
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    }
    stream_done(t);
}

/* ---- the ranking, streamed: pass 1 in the handler, pass 2 per group as it is sent ---- */

enum { R_HEAD, R_X, R_MID, R_ENTRIES, R_TAIL };

typedef struct {
    study_stream b;
    api_study_rank *k;
    size_t shown, next, group_end, px; /* entries shown, next entry, its group's end, x done */
} rank_stream;

static int rank_add(void *cls, const srv_study_job *j, const double *vals) {
    return api_study_rank_add(cls, j->index, vals);
}

static int rank_group_add(void *cls, const srv_study_job *j, const double *vals) {
    api_study_rank_group_add(cls, j->index, vals);
    return 0;
}

/* Appends item's text (then deletes it); a NULL item is out of memory. */
static void put_json(api_text *t, cJSON *item, size_t drop_tail) {
    char *text = item ? cJSON_PrintUnformatted(item) : NULL;
    cJSON_Delete(item);
    if (!text) {
        t->oom = 1;
        return;
    }
    size_t n = strlen(text);
    api_text_put(t, text, n > drop_tail ? n - drop_tail : 0);
    free(text);
}

static void put_text(api_text *t, const char *s) {
    api_text_put(t, s, strlen(s));
}

/* The next piece of the ranking into out. 0, or -1. */
static int rank_next(study_stream *b) {
    rank_stream *t = (rank_stream *)b;
    const size_t np = api_study_rank_points(t->k);
    switch (b->phase) {
    case R_HEAD: /* {"study",...,"factors":[...]} without its '}' */
        put_json(&b->out, api_study_rank_head(t->k, b->row.id), 1);
        put_text(&b->out, ",\"x\":[");
        b->phase = R_X;
        break;
    case R_X:
        for (size_t end = t->px + 4096 < np ? t->px + 4096 : np; t->px < end; t->px++) {
            if (t->px) api_text_put(&b->out, ",", 1);
            put_json(&b->out, api_study_rank_x(t->k, t->px), 0);
        }
        if (t->px == np) b->phase = R_MID;
        break;
    case R_MID:
        put_text(&b->out, "],\"sort\":");
        put_json(&b->out, cJSON_CreateString(api_study_rank_sort), 0);
        put_text(&b->out, ",\"ranking\":[");
        b->phase = t->shown ? R_ENTRIES : R_TAIL;
        break;
    case R_ENTRIES:
        if (t->next == t->group_end) { /* the next group's values: the study read again */
            size_t gn = api_study_rank_group(t->k, t->next);
            if (gn == SIZE_MAX || gn == 0 ||
                each_job(b->ctx, b->row.seq, b->d, rank_group_add, t->k))
                return -1;
            t->group_end = t->next + gn;
        }
        if (t->next) api_text_put(&b->out, ",", 1);
        put_json(&b->out, api_study_rank_entry(t->k, t->next), 0);
        if (++t->next == t->shown) b->phase = R_TAIL;
        break;
    case R_TAIL:
        put_text(&b->out, "]}");
        b->phase = END;
        break;
    default:
        break;
    }
    return 0;
}

static void rank_free(study_stream *b) {
    api_study_rank_free(((rank_stream *)b)->k);
}

void route_study_ranking(srv_req *r, srv_resp *resp) {
    const char *q = srv_query(r, "top");
    size_t top = TOP_DEFAULT;
    if (q) {
        long v;
        if (srv_parse_whole(q, 1, 100000, &v)) {
            srv_resp_problem(resp, 400, "top must be an integer from 1 to 100000", "top",
                             "out of range");
            return;
        }
        top = (size_t)v;
    }
    const char *chan = srv_query(r, "channels");
    int all = 0;
    char err[160];
    if (chan && api_detect_parse_channels(chan, &all, err, sizeof err)) {
        srv_resp_problem(resp, 400, err, "channels", "unknown channels");
        return;
    }
    rank_stream *t = (rank_stream *)stream_new(r, resp, sizeof *t, rank_next, rank_free);
    if (!t) return;
    study_stream *b = &t->b;
    b->d = columns(resp, b->s, srv_query(r, "signals"), srv_query(r, "indicators"),
                   all ? API_STUDY_RANK_ALL : API_STUDY_RANK_MEASURED);
    if (b->d) {
        t->k = api_study_rank_new(b->d);
        int rc = t->k ? each_job(r->ctx, b->row.seq, b->d, rank_add, t->k) : -2;
        t->shown = rc == 0 ? api_study_rank_finish(t->k, top) : 0;
        if (rc == 0 && t->shown == SIZE_MAX) rc = -2;
        if (rc == 0) {
            srv_resp_stream(resp, 200, "application/json", stream_fill, stream_done, t);
            return;
        }
        each_job_failed(resp, rc);
    }
    stream_done(t);
}
