/* metrics: Prometheus text format, version 0.0.4.
 *
 * HTTP counters are relaxed atomics indexed by status (100..599); the job run-time histogram
 * and the request-latency histogram sit under one mutex (a few adds per event). Jobs by
 * state are counted in the store at scrape time (the store is the truth, also across
 * restarts); queue depth and busy workers come from the queue. Those gauges are printed by the
 * HTTP side (routes_service.c), which knows the store and the queue; this module only keeps
 * the process's own counters and prints them. */
#include "metrics.h"
#include "util.h"
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static atomic_long http_by_status[600];
static atomic_long simulations, reused;

void srv_metrics_simulation(void) {
    atomic_fetch_add_explicit(&simulations, 1, memory_order_relaxed);
}
void srv_metrics_reused(void) {
    atomic_fetch_add_explicit(&reused, 1, memory_order_relaxed);
}

typedef struct {
    const double *bounds;
    int nb;
    long counts[16]; /* cumulative is computed when printed */
    long total;
    double sum;
} histo;

static const double job_bounds[] = {0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300};
static const double http_bounds[] = {0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 5};
static pthread_mutex_t hlock = PTHREAD_MUTEX_INITIALIZER;
/* The final states a run ends in (the store's names). */
static const char *const final_states[] = {"succeeded", "failed", "cancelled"};
enum { NFINAL = sizeof final_states / sizeof final_states[0] };
static histo job_h[NFINAL] = {
    [0 ... NFINAL - 1] = {job_bounds, (int)(sizeof job_bounds / sizeof job_bounds[0]), {0}, 0, 0}};
static histo http_h = {http_bounds, (int)(sizeof http_bounds / sizeof http_bounds[0]), {0}, 0, 0};

static void histo_add(histo *h, double v) {
    int i = 0;
    while (i < h->nb && v > h->bounds[i])
        i++;
    h->counts[i]++;
    h->total++;
    h->sum += v;
}

static void histo_print(srv_buf *b, const char *name, const char *labels, const histo *h) {
    long cum = 0;
    for (int i = 0; i < h->nb; i++) {
        cum += h->counts[i];
        srv_buf_printf(b, "%s_bucket{%s%sle=\"%g\"} %ld\n", name, labels, *labels ? "," : "",
                       h->bounds[i], cum);
    }
    srv_buf_printf(b, "%s_bucket{%s%sle=\"+Inf\"} %ld\n", name, labels, *labels ? "," : "",
                   h->total);
    srv_buf_printf(b, "%s_sum%s%s%s %.6f\n", name, *labels ? "{" : "", labels, *labels ? "}" : "",
                   h->sum);
    srv_buf_printf(b, "%s_count%s%s%s %ld\n", name, *labels ? "{" : "", labels, *labels ? "}" : "",
                   h->total);
}

void srv_metrics_http(int status, double seconds) {
    if (status >= 100 && status < 600)
        atomic_fetch_add_explicit(&http_by_status[status], 1, memory_order_relaxed);
    pthread_mutex_lock(&hlock);
    histo_add(&http_h, seconds);
    pthread_mutex_unlock(&hlock);
}

void srv_metrics_job(const char *state, double seconds) {
    for (int i = 0; i < NFINAL; i++) {
        if (strcmp(state, final_states[i])) continue;
        pthread_mutex_lock(&hlock);
        histo_add(&job_h[i], seconds);
        pthread_mutex_unlock(&hlock);
    }
}

void srv_metrics_put(srv_buf *b) {
    srv_buf_puts(b, "# HELP drivetrain_job_run_seconds Wall time of finished runs by final "
                    "state.\n# TYPE drivetrain_job_run_seconds histogram\n");
    pthread_mutex_lock(&hlock);
    for (int i = 0; i < NFINAL; i++) {
        char labels[48];
        snprintf(labels, sizeof labels, "state=\"%s\"", final_states[i]);
        histo_print(b, "drivetrain_job_run_seconds", labels, &job_h[i]);
    }
    srv_buf_puts(b, "# HELP drivetrain_http_request_duration_seconds Time to answer.\n"
                    "# TYPE drivetrain_http_request_duration_seconds histogram\n");
    histo_print(b, "drivetrain_http_request_duration_seconds", "", &http_h);
    pthread_mutex_unlock(&hlock);
    srv_buf_printf(b,
                   "# HELP drivetrain_simulations_total Simulations run by this process.\n"
                   "# TYPE drivetrain_simulations_total counter\n"
                   "drivetrain_simulations_total %ld\n"
                   "# HELP drivetrain_jobs_reused_total Jobs that shared the stored results "
                   "of an identical job instead of running.\n"
                   "# TYPE drivetrain_jobs_reused_total counter\n"
                   "drivetrain_jobs_reused_total %ld\n",
                   atomic_load(&simulations), atomic_load(&reused));
    srv_buf_puts(b, "# HELP drivetrain_http_requests_total HTTP requests answered, by "
                    "status.\n# TYPE drivetrain_http_requests_total counter\n");
    for (int s = 100; s < 600; s++) {
        long n = atomic_load_explicit(&http_by_status[s], memory_order_relaxed);
        if (n) srv_buf_printf(b, "drivetrain_http_requests_total{code=\"%d\"} %ld\n", s, n);
    }
}
