/* metrics: the process's Prometheus counters (HTTP requests by status, job run times) and
 * the text of GET /metrics. Counters are atomics or under one mutex: safe from any thread. */
#ifndef SRV_METRICS_H
#define SRV_METRICS_H
#include <stddef.h>
struct srv_store;
struct srv_queue;

/* One answered HTTP request. */
void srv_metrics_http(int status, double seconds);
/* One job that left running, with its final state name and run time. */
void srv_metrics_job(const char *state, double seconds);
/* The exposition text. Returns new memory (free()), length in *len. */
char *srv_metrics_text(struct srv_store *st, struct srv_queue *q, size_t *len);
#endif
