/* The request handlers, by file: routes_jobs.c (jobs), routes_results.c (signals, spectra),
 * routes_service.c (model, modal, openapi, healthz, metrics). */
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

void route_model(srv_req *r, srv_resp *resp);
void route_modal(srv_req *r, srv_resp *resp);
void route_openapi(srv_req *r, srv_resp *resp);
void route_healthz(srv_req *r, srv_resp *resp);
void route_metrics(srv_req *r, srv_resp *resp);

/* Shared by the job routes: the stored row of {id} (404 problem in resp when absent), and
 * the job object of a row (live progress overlaid). */
int route_load_job(srv_req *r, srv_resp *resp, const char *id, int with_request,
                   srv_job_row *row);
cJSON *route_job_object(srv_ctx *ctx, const srv_job_row *row);
#endif
