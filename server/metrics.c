/* metrics: Prometheus text format, version 0.0.4.
 *
 * HTTP counters are relaxed atomics indexed by status (100..599); the job run-time histogram
 * and the request-latency histogram sit under one mutex (a few adds per event). Jobs by
 * state are counted in the store at scrape time (the store is the truth, also across
 * restarts); queue depth and busy workers come from the queue. */
#include "metrics.h"
#include "render.h"
#include "queue.h"
#include "store.h"
#include "util.h"
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static atomic_long http_by_status[600];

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
static histo job_h[SRV_NSTATES] = {
    [0 ... SRV_NSTATES - 1] = {job_bounds, (int)(sizeof job_bounds / sizeof job_bounds[0]),
                               {0}, 0, 0}};
static histo http_h = {http_bounds, (int)(sizeof http_bounds / sizeof http_bounds[0]), {0}, 0,
                       0};

static void histo_add(histo *h, double v) {
    int i = 0;
    while (i < h->nb && v > h->bounds[i]) i++;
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
    srv_buf_printf(b, "%s_sum%s%s%s %.6f\n", name, *labels ? "{" : "", labels,
                   *labels ? "}" : "", h->sum);
    srv_buf_printf(b, "%s_count%s%s%s %ld\n", name, *labels ? "{" : "", labels,
                   *labels ? "}" : "", h->total);
}

void srv_metrics_http(int status, double seconds) {
    if (status >= 100 && status < 600)
        atomic_fetch_add_explicit(&http_by_status[status], 1, memory_order_relaxed);
    pthread_mutex_lock(&hlock);
    histo_add(&http_h, seconds);
    pthread_mutex_unlock(&hlock);
}

void srv_metrics_job(const char *state, double seconds) {
    for (int i = 0; i < SRV_NSTATES; i++) {
        if (strcmp(state, srv_state_names[i])) continue;
        pthread_mutex_lock(&hlock);
        histo_add(&job_h[i], seconds);
        pthread_mutex_unlock(&hlock);
    }
}

char *srv_metrics_text(struct srv_store *st, struct srv_queue *q, size_t *len) {
    srv_buf b = {0};
    long long counts[SRV_NSTATES];
    int ok = srv_store_counts(st, counts) == 0;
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
    srv_buf_puts(&b, "# HELP drivetrain_job_run_seconds Wall time of finished runs by final "
                     "state.\n# TYPE drivetrain_job_run_seconds histogram\n");
    pthread_mutex_lock(&hlock);
    for (int i = 0; i < SRV_NSTATES; i++) {
        if (i < 2) continue; /* queued and running are never final states */
        char labels[48];
        snprintf(labels, sizeof labels, "state=\"%s\"", srv_state_names[i]);
        histo_print(&b, "drivetrain_job_run_seconds", labels, &job_h[i]);
    }
    srv_buf_puts(&b, "# HELP drivetrain_http_request_duration_seconds Time to answer.\n"
                     "# TYPE drivetrain_http_request_duration_seconds histogram\n");
    histo_print(&b, "drivetrain_http_request_duration_seconds", "", &http_h);
    pthread_mutex_unlock(&hlock);
    srv_buf_puts(&b, "# HELP drivetrain_http_requests_total HTTP requests answered, by "
                     "status.\n# TYPE drivetrain_http_requests_total counter\n");
    for (int s = 100; s < 600; s++) {
        long n = atomic_load_explicit(&http_by_status[s], memory_order_relaxed);
        if (n) srv_buf_printf(&b, "drivetrain_http_requests_total{code=\"%d\"} %ld\n", s, n);
    }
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
