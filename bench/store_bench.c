/* store_bench: what a study of N identical points costs the store (issue 20), through
 * store.h only, so the same file builds against an older libdtstore for a before/after:
 *   - bytes per job row: the database's size (srv_store_db_bytes) after the N jobs
 *     succeeded by reuse, minus before the study was posted, over N;
 *   - the delete of the whole study (srv_store_study_delete), timed.
 * The study (keep: one signal) is posted; its first job runs and stores a real summary
 * (SUMMARY, a job JSON with a "summary" member as `drivetrain run` writes it in job.json),
 * its indicator vector (51 x 28 doubles) and the kept signal of 1 000 samples; every other
 * job is claimed (srv_store_claim_next) and reuses it (srv_store_reuse), THREADS at a time
 * on PostgreSQL (one on SQLite: one writer anyway).
 *   store_bench WHERE SUMMARY N [N...]     WHERE: an SQLite path or a postgresql:// URL
 * Prints one line per N: post, reuse and delete times, bytes per row, rows left. */
#include "store.h"
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { NSIG = 51, NIND = NSIG * 28, NSAMP = 1000, THREADS = 4 };
static const char *T = "2026-12-18T00:00:00.000Z";

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* The "summary" member of a job JSON file, as the text between its braces (the file is
 * `drivetrain run`'s job.json: one object; the summary is its last member). */
static char *read_summary(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *t = malloc((size_t)n + 1);
    if (!t || fread(t, 1, (size_t)n, f) != (size_t)n) {
        fclose(f);
        free(t);
        return NULL;
    }
    fclose(f);
    t[n] = 0;
    char *p = strstr(t, "\"summary\"");
    p = p ? strchr(p, '{') : NULL;
    if (!p) {
        free(t);
        return NULL;
    }
    int depth = 0;
    char *q = p;
    for (; *q; q++) {
        if (*q == '"') { /* skip strings */
            for (q++; *q && *q != '"'; q++)
                if (*q == '\\' && q[1]) q++;
            continue;
        }
        if (*q == '{') depth++;
        if (*q == '}' && --depth == 0) break;
    }
    if (!*q) {
        free(t);
        return NULL;
    }
    char *out = strndup(p, (size_t)(q - p + 1));
    free(t);
    return out;
}

typedef struct {
    srv_store *st;
    const char *physics;
    long long done, reused;
    pthread_mutex_t *lock;
} worker_arg;

static void *reuse_all(void *p) {
    worker_arg *a = p;
    for (;;) {
        char id[40], src[40];
        long long sseq, index, claim;
        srv_status rc = srv_store_claim_next(a->st, 0, T, id, &sseq, &index, &claim);
        if (rc != SRV_OK) break;
        srv_status ru;
        while ((ru = srv_store_reuse(a->st, id, claim, a->physics, 1, T, src)) == SRV_BUSY) {
        }
        pthread_mutex_lock(a->lock);
        a->done++;
        a->reused += ru == SRV_OK;
        pthread_mutex_unlock(a->lock);
    }
    return NULL;
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: store_bench WHERE SUMMARY_JOB_JSON N [N...]\n");
        return 2;
    }
    char *summary = read_summary(argv[2]);
    if (!summary) {
        fprintf(stderr, "%s: no \"summary\" object found\n", argv[2]);
        return 1;
    }
    char err[1024];
    srv_store *st = srv_store_open(argv[1], THREADS + 2, err, sizeof err);
    if (!st) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    int threads = srv_store_shared(st) ? THREADS : 1;
    double *ind = malloc(NIND * sizeof *ind);
    float *sig = calloc((size_t)NSIG * NSAMP, sizeof(float));
    float *spec = calloc((size_t)NSIG * (NSAMP / 2 + 1), sizeof(float));
    for (int i = 0; i < NIND; i++)
        ind[i] = 1.0 / (i + 3.0);
    for (int i = 0; i < NSIG * NSAMP; i++)
        sig[i] = (float)(i % 97) * 0.01f;
    printf("store_bench: %s, summary %zu bytes of JSON, %d thread(s)\n",
           srv_store_shared(st) ? "postgresql" : "sqlite", strlen(summary), threads);
    for (int k = 3; k < argc; k++) {
        long long n = atoll(argv[k]);
        char physics[64], sid[40], unused[40], first[40];
        snprintf(physics, sizeof physics, "bench-%lld-%ld", n, (long)time(NULL));
        snprintf(sid, sizeof sid, "bench-study-%lld-%ld", n, (long)time(NULL));
        long long b0 = 0, b1 = 0;
        srv_store_db_bytes(st, &b0);
        srv_study_row sr;
        memset(&sr, 0, sizeof sr);
        snprintf(sr.id, sizeof sr.id, "%s", sid);
        snprintf(sr.created_at, sizeof sr.created_at, "%s", T);
        sr.label = (char *)"bench study";
        sr.input = (char *)"{}";
        sr.keep = 1;
        double t0 = now_s();
        if (srv_store_study_insert(st, &sr, n, 0) != SRV_OK) {
            fprintf(stderr, "cannot post the study\n");
            return 1;
        }
        double t_post = now_s() - t0;
        srv_study_row g;
        if (srv_store_study_get(st, sid, 0, &g) != SRV_OK) return 1;
        long long sseq = g.seq, fseq, findex, claim;
        srv_study_row_clear(&g);
        /* its first job runs (the source of every other) */
        if (srv_store_claim_next(st, 0, T, first, &fseq, &findex, &claim) != SRV_OK ||
            srv_store_reuse(st, first, claim, physics, 1, T, unused) != SRV_NOTFOUND ||
            srv_store_succeed_keep(st, first, claim, T, summary, 1.0, NSAMP, 0.0, 1000.0, NSIG, sig,
                                   NSAMP / 2 + 1, spec, NULL, 1, ind, NIND) != SRV_OK) {
            fprintf(stderr, "cannot run the study's first job\n");
            return 1;
        }
        pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
        worker_arg a = {st, physics, 0, 0, &lock};
        pthread_t th[THREADS];
        t0 = now_s();
        for (int i = 0; i < threads; i++)
            pthread_create(&th[i], NULL, reuse_all, &a);
        for (int i = 0; i < threads; i++)
            pthread_join(th[i], NULL);
        double t_reuse = now_s() - t0;
        srv_store_db_bytes(st, &b1);
        printf("N %lld: post %.2f s, %lld reused of %lld in %.1f s, db +%.0f bytes/job, ", n,
               t_post, a.reused, a.done, t_reuse, (double)(b1 - b0) / (double)n);
        fflush(stdout); /* the delete may take long (the old one did) */
        t0 = now_s();
        srv_status del = srv_store_study_delete(st, sseq);
        double t_del = now_s() - t0;
        long long counts[SRV_NSTATES];
        srv_store_counts(st, counts);
        printf("study delete %.2f s (%s), jobs left %lld\n", t_del, srv_status_str(del),
               counts[0] + counts[1] + counts[2] + counts[3] + counts[4]);
        fflush(stdout);
    }
    free(ind);
    free(sig);
    free(spec);
    free(summary);
    srv_store_close(st);
    return 0;
}
