/* metrics: the process's Prometheus counters (HTTP requests by status, job run times) and
 * the text of GET /metrics. Counters are atomics or under one mutex: safe from any thread. */
#ifndef SRV_METRICS_H
#define SRV_METRICS_H
#include "util.h"

/* One answered HTTP request. */
void srv_metrics_http(int status, double seconds);
/* One job that left running, with its final state name and run time. */
void srv_metrics_job(const char *state, double seconds);
/* One simulation started (dt_simulate called), one job that reused a stored result. */
void srv_metrics_simulation(void);
void srv_metrics_reused(void);
/* Appends these counters in the Prometheus text format (the job run-time and HTTP latency
 * histograms, requests by status). GET /metrics adds the store's and queue's gauges. */
void srv_metrics_put(srv_buf *b);
#endif
