/* Load benchmark of `drivetrain serve` over loopback (libcurl), bounded in count and time.
 *
 *  1. GET of a stored spectrum (/v1/jobs/{id}/spectra/dte of a default job): T client
 *     threads with keep-alive connections for S seconds (at most M requests in all):
 *     requests per second, p50/p99/max latency.
 *  2. Job throughput: J default jobs (1.5 s simulated, 20 kHz kept, the four scenarios in
 *     turn) submitted at once, timed until the last one succeeded: jobs per minute.
 * Usage: load BASE_URL [--threads T] [--seconds S] [--max M] [--jobs J] [--token TOKEN] */
#define _DEFAULT_SOURCE
#include <curl/curl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static const char *base;
static char auth[300];
static double seconds = 5;
static long max_total = 100000;
static long per_thread_cap;

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

typedef struct {
    char *p;
    size_t n;
} buf;
static size_t sink(char *d, size_t s, size_t n, void *ud) {
    buf *b = ud;
    if (!b) return s * n;
    char *p = realloc(b->p, b->n + s * n + 1);
    if (!p) return 0;
    memcpy(p + b->n, d, s * n);
    b->p = p;
    b->n += s * n;
    p[b->n] = 0;
    return s * n;
}

static long request(CURL *c, const char *method, const char *path, const char *body, buf *out) {
    char url[512];
    snprintf(url, sizeof url, "%s%s", base, path);
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, sink);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, out);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(c, CURLOPT_TIMEOUT, 30L);
    struct curl_slist *h = NULL;
    if (auth[0]) h = curl_slist_append(h, auth);
    if (body) {
        h = curl_slist_append(h, "Content-Type: application/json");
        curl_easy_setopt(c, CURLOPT_POSTFIELDS, body);
    } else {
        curl_easy_setopt(c, CURLOPT_HTTPGET, 1L);
        curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, method);
    }
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, h);
    long status = -1;
    if (curl_easy_perform(c) == CURLE_OK) curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &status);
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, NULL);
    curl_slist_free_all(h);
    return status;
}

/* "id":"..." out of a job object. */
static int job_id(const char *json, char id[64]) {
    const char *p = json ? strstr(json, "\"id\":\"") : NULL;
    if (!p) return -1;
    p += 6;
    size_t n = strcspn(p, "\"");
    if (n >= 64) return -1;
    memcpy(id, p, n);
    id[n] = 0;
    return 0;
}

static int state_is(const char *json, const char *st) {
    char want[64];
    snprintf(want, sizeof want, "\"state\":\"%s\"", st);
    return json && strstr(json, want) != NULL;
}

static int submit(CURL *c, const char *body, char id[64]) {
    buf b = {0};
    long s = request(c, "POST", "/v1/jobs", body, &b);
    int ok = s == 202 && job_id(b.p, id) == 0;
    if (!ok) fprintf(stderr, "submit -> %ld %s\n", s, b.p ? b.p : "");
    free(b.p);
    return ok ? 0 : -1;
}

/* 1 succeeded, -1 failed/cancelled/error, 0 not yet. */
static int poll_job(CURL *c, const char *id) {
    char path[128];
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    buf b = {0};
    long s = request(c, "GET", path, NULL, &b);
    int r = s != 200                                                  ? -1
            : state_is(b.p, "succeeded")                              ? 1
            : (state_is(b.p, "failed") || state_is(b.p, "cancelled")) ? -1
                                                                      : 0;
    free(b.p);
    return r;
}

typedef struct {
    char path[160];
    double *lat;
    long n, errors;
    size_t bytes;
} worker;

static void *get_loop(void *arg) {
    worker *w = arg;
    CURL *c = curl_easy_init();
    double until = now_s() + seconds;
    while (now_s() < until && w->n < per_thread_cap) {
        buf b = {0};
        double t0 = now_s();
        long s = request(c, "GET", w->path, NULL, &b);
        double dt = now_s() - t0;
        if (s != 200) w->errors++;
        w->bytes = b.n;
        free(b.p);
        w->lat[w->n++] = dt;
    }
    curl_easy_cleanup(c);
    return NULL;
}

static int cmp_d(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: load BASE_URL [--threads T] [--seconds S] [--max M] [--jobs J] "
                        "[--token TOKEN]\n");
        return 2;
    }
    base = argv[1];
    int threads = 4, jobs = 20;
    for (int i = 2; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--threads"))
            threads = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--seconds"))
            seconds = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--max"))
            max_total = atol(argv[i + 1]);
        else if (!strcmp(argv[i], "--jobs"))
            jobs = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--token"))
            snprintf(auth, sizeof auth, "Authorization: Bearer %s", argv[i + 1]);
    }
    if (threads < 1 || threads > 64) threads = 4;
    if (jobs < 1 || jobs > 200) jobs = 20;
    if (seconds <= 0 || seconds > 60) seconds = 5;
    curl_global_init(CURL_GLOBAL_DEFAULT);
    CURL *c = curl_easy_init();

    /* 1. a stored spectrum under load */
    char id[64];
    if (submit(c, "{\"scenario\":\"local\",\"label\":\"bench\"}", id)) return 1;
    int st;
    double until = now_s() + 120;
    while ((st = poll_job(c, id)) == 0 && now_s() < until)
        usleep(20000);
    if (st != 1) {
        fprintf(stderr, "bench job did not succeed\n");
        return 1;
    }
    per_thread_cap = max_total / threads;
    worker *ws = calloc((size_t)threads, sizeof *ws);
    pthread_t *th = calloc((size_t)threads, sizeof *th);
    for (int i = 0; i < threads; i++) {
        snprintf(ws[i].path, sizeof ws[i].path, "/v1/jobs/%s/spectra/dte", id);
        ws[i].lat = malloc((size_t)per_thread_cap * sizeof(double));
    }
    double t0 = now_s();
    for (int i = 0; i < threads; i++)
        pthread_create(&th[i], NULL, get_loop, &ws[i]);
    for (int i = 0; i < threads; i++)
        pthread_join(th[i], NULL);
    double wall = now_s() - t0;
    long total = 0, errors = 0;
    for (int i = 0; i < threads; i++)
        total += ws[i].n, errors += ws[i].errors;
    double *all = malloc((size_t)(total ? total : 1) * sizeof(double));
    long k = 0;
    for (int i = 0; i < threads; i++)
        for (long j = 0; j < ws[i].n; j++)
            all[k++] = ws[i].lat[j];
    qsort(all, (size_t)total, sizeof(double), cmp_d);
    printf("GET /v1/jobs/{id}/spectra/dte (default job, %zu-byte answer), %d threads, "
           "keep-alive, %.1f s:\n",
           ws[0].bytes, threads, wall);
    if (total > 0)
        printf("  %ld requests, %ld errors, %.0f requests/s, latency p50 %.2f ms, p99 %.2f ms, "
               "max %.2f ms\n",
               total, errors, (double)total / wall, all[total / 2] * 1e3,
               all[(long)((double)total * 0.99)] * 1e3, all[total - 1] * 1e3);
    for (int i = 0; i < threads; i++)
        free(ws[i].lat);
    free(ws);
    free(th);
    free(all);

    /* 2. job throughput */
    const char *sc[] = {"healthy", "local", "profile", "both"};
    char(*ids)[64] = calloc((size_t)jobs, sizeof *ids);
    int *done = calloc((size_t)jobs, sizeof *done);
    t0 = now_s();
    for (int i = 0; i < jobs; i++) {
        char body[128];
        snprintf(body, sizeof body, "{\"scenario\":\"%s\",\"label\":\"bench-%d\"}", sc[i % 4], i);
        if (submit(c, body, ids[i])) return 1;
    }
    int left = jobs, failed = 0;
    until = now_s() + 600;
    while (left > 0 && now_s() < until) {
        for (int i = 0; i < jobs; i++) {
            if (done[i]) continue;
            int s = poll_job(c, ids[i]);
            if (s != 0) {
                done[i] = 1;
                left--;
                failed += s < 0;
            }
        }
        usleep(20000);
    }
    wall = now_s() - t0;
    printf("job throughput: %d default jobs (1.5 s simulated, 20 kHz, 4 scenarios in turn), "
           "%d failed, %d unfinished, %.2f s: %.0f jobs/minute\n",
           jobs, failed, left, wall, (double)(jobs - left) / wall * 60);
    free(ids);
    free(done);
    curl_easy_cleanup(c);
    curl_global_cleanup();
    return failed || left ? 1 : 0;
}
