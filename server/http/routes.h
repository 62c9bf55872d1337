/* The request handlers, by file: routes_jobs.c (jobs), routes_results.c (signals, spectra),
 * routes_service.c (model, modal, openapi, healthz, metrics, nodes), routes_web.c (the web page),
 * routes_plots.c (every kind of plot), routes_diag.c (diagnostics: TSA, lines, envelope and
 * order spectra, compare). */
#ifndef SRV_ROUTES_H
#define SRV_ROUTES_H
#include "http.h"

void route_jobs_create(srv_req *r, srv_resp *resp);
void route_jobs_list(srv_req *r, srv_resp *resp);
void route_job_get(srv_req *r, srv_resp *resp);
void route_job_delete(srv_req *r, srv_resp *resp);
void route_job_cancel(srv_req *r, srv_resp *resp);

void route_signals_list(srv_req *r, srv_resp *resp);
void route_signal_get(srv_req *r, srv_resp *resp);
void route_spectrum_get(srv_req *r, srv_resp *resp);
void route_plot(srv_req *r, srv_resp *resp);

/* routes_diag.c: /tsa, /lines, /v1/compare; spectra ?kind=envelope|order, which
 * route_spectrum_get hands over. */
void route_tsa_get(srv_req *r, srv_resp *resp);
void route_lines_get(srv_req *r, srv_resp *resp);
void route_compare(srv_req *r, srv_resp *resp);
void route_spectrum_diag(srv_req *r, srv_resp *resp, const char *kind);
/* The stored TSA of signal s and shaft of a succeeded job, as doubles (new memory, N points,
 * R turns), or NULL with the problem in resp: 422 naming output.duration when the job has no
 * TSA of that shaft (the summary's reason), 500 unreadable, 503 out of memory. */
double *route_load_tsa(srv_req *r, srv_resp *resp, const srv_job_row *row, const cJSON *summary,
                       int s, int shaft, size_t *N, long *R);

void route_model(srv_req *r, srv_resp *resp);
void route_modal(srv_req *r, srv_resp *resp);
void route_openapi(srv_req *r, srv_resp *resp);
void route_healthz(srv_req *r, srv_resp *resp);
void route_metrics(srv_req *r, srv_resp *resp);
/* GET /v1/nodes: the nodes sharing this store (API.md, Several nodes). */
void route_nodes(srv_req *r, srv_resp *resp);

/* Shared by the job routes: the stored row of {id} (404 problem in resp when absent), and
 * the job object of a row (live progress overlaid). */
int route_load_job(srv_req *r, srv_resp *resp, const char *id, int with_request, srv_job_row *row);
cJSON *route_job_object(srv_ctx *ctx, const srv_job_row *row);
/* The row of job id when it has succeeded, or an answer in resp (404, or 409 while it has
 * not); and a signal's table index, or -1 with a 404 in resp. */
int route_load_done(srv_req *r, srv_resp *resp, const char *id, int with_request, srv_job_row *row);
int route_find_signal(srv_resp *resp, const char *name);
/* The signals a job kept (bit s): every one, or for a study's job its study's keep.signals. */
unsigned long long route_kept_signals(srv_req *r, const srv_job_row *row);
/* The answer when signal s's stored data (what: "record", "spectrum", "TSA") of a succeeded
 * job cannot be read: 404 naming the study's keep.signals when the job is a point of a study
 * that kept no data of s, else 500 (the store lost or damaged it). */
void route_results_missing(srv_req *r, srv_resp *resp, const srv_job_row *row, int s,
                           const char *what);
/* Signal s's amplitude spectrum with window w (dt_spectrum_bins(n) floats) of the stored job
 * seq of n samples: the stored Hann one, else made from the stored record (another window,
 * or a Hann spectrum stored on another grid before records were padded). Returns new memory
 * (free()), NULL when the record is missing or out of memory. */
float *route_spectrum_load(srv_store *st, long long seq, int s, size_t n, dt_window w);

/* Paging of the list routes (jobs, studies): ?limit= (1..100, default 20) and ?page_token=,
 * the letter prefix + the seq of the last row of the previous page in hex, XOR-masked so
 * clients treat it as opaque. route_paging: 0 with *limit and *before (0: from the newest),
 * or -1 with a 400 naming the parameter in resp. route_page_token: the token after seq. */
int route_paging(srv_req *r, srv_resp *resp, char prefix, unsigned long long mask, int *limit,
                 long long *before);
void route_page_token(char prefix, unsigned long long mask, long long seq, char buf[40]);
/* The request's Idempotency-Key header (POST /v1/jobs, /v1/studies): 0 with *key (NULL when
 * absent; borrowed), or -1 with a 400 in resp (empty, over 200 bytes, not printable ASCII). */
int route_idem_key(srv_req *r, srv_resp *resp, const char **key);

/* routes_studies.c: the studies of API.md. */
void route_studies_create(srv_req *r, srv_resp *resp);
void route_studies_list(srv_req *r, srv_resp *resp);
void route_study_get(srv_req *r, srv_resp *resp);
void route_study_cancel(srv_req *r, srv_resp *resp);
void route_study_delete(srv_req *r, srv_resp *resp);
void route_study_plot(srv_req *r, srv_resp *resp);
/* The study {id}: its row and its parse, borrowed from the study cache until
 * srv_studies_release. NULL with an answer in resp (404, 500). */
struct api_study;
const struct api_study *route_study_acquire(srv_req *r, srv_resp *resp, srv_study_row *row);
/* routes_study_data.c: the table and the ranking (both streamed); and a study's values for the
 * chosen columns, its jobs read page by page (NULL with an answer in resp: 400 unknown
 * name, 422 too many cells, 500, 503). Returns new memory (api_study_data_free). */
void route_study_table(srv_req *r, srv_resp *resp);
void route_study_ranking(srv_req *r, srv_resp *resp);
struct api_study_data;
struct api_study_data *route_study_data_load(srv_req *r, srv_resp *resp, const srv_study_row *row,
                                             const struct api_study *s, const char *signals,
                                             const char *indicators, int ranking);
/* A study job's "study" member ({"id","index"|"baseline","href"}; NULL for a single job)
 * and its canonical input in *input (new memory, or NULL), regenerated from its study. */
cJSON *route_study_member(srv_ctx *ctx, const srv_job_row *row, cJSON **input);
/* A study job's request body, made from its study by index. Returns new memory (free()). */
char *route_study_job_request(srv_ctx *ctx, const srv_job_row *row);

/* routes_web.c: the web page (GET /) and its assets (/app.js, /style.css, /favicon.svg),
 * embedded from server/http/web/. srv_web_public: 1 when url is one of them (no token needed). */
void route_index(srv_req *r, srv_resp *resp);
void route_web_asset(srv_req *r, srv_resp *resp);
int srv_web_public(const char *url);
#endif
