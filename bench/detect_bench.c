/* Detection benchmark: api_detect_compare (what GET /v1/compare computes once the stored data
 * are read) of two default jobs, local damage on tooth 7 against healthy, at 40 dB with K = 32
 * draws: every signal (channels=all), the measurable ones (the default), and every signal
 * from the TSAs alone (no records stored, as for a study job). The jobs are
 * simulated once here and handed over as the server stores them (float32 TSA and records,
 * the summary's rms). CPU time of this single-threaded process, median of 7; the first call
 * also makes the noise banks (api_detect_bank.c keeps them for the next calls).
 * Usage: detect_bench [--quick] (quick: 3 runs each). */
#include "api_detect.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct {
    dt_job job;
    dt_result *res;
    float *tsa[DT_NSHAFTS], *rec;
    api_detect_job dj;
} sim;

static int simulate(sim *s, dt_scenario sc, const char *id) {
    memset(s, 0, sizeof *s);
    dt_job_default(&s->job);
    dt_params_scenario(&s->job.params, sc);
    if (sc == DT_LOCAL) s->job.params.defects.local.tooth = 7;
    char err[256];
    if (dt_simulate(&s->job, NULL, &s->res, err, sizeof err)) {
        fprintf(stderr, "simulation failed: %s\n", err);
        return -1;
    }
    const dt_result *r = s->res;
    api_detect_job *j = &s->dj;
    j->id = id;
    j->n = r->n;
    s->rec = malloc((size_t)DT_NSIGNALS * r->n * sizeof *s->rec);
    if (!s->rec) return -1;
    for (int g = 0; g < DT_NSIGNALS; g++) {
        const double *x = dt_result_signal(r, g);
        dt_record_indicators ri;
        dt_record_indicators_of(x, r->n, &ri);
        j->rms[g] = ri.rms;
        for (size_t i = 0; i < r->n; i++)
            s->rec[(size_t)g * r->n + i] = (float)x[i];
        j->rec[g] = s->rec + (size_t)g * r->n;
    }
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const dt_tsa_set *t = &r->tsa[h];
        if (!t->data) continue;
        const size_t m = (size_t)DT_NSIGNALS * t->points;
        s->tsa[h] = malloc(m * sizeof *s->tsa[h]);
        if (!s->tsa[h]) return -1;
        for (size_t i = 0; i < m; i++)
            s->tsa[h][i] = (float)t->data[i];
        j->tsa[h] = s->tsa[h];
        j->tsa_have[h] = (1ull << DT_NSIGNALS) - 1;
        j->N[h] = t->points;
        j->R[h] = t->revolutions;
    }
    return 0;
}

int main(int argc, char **argv) {
    const int runs = argc > 1 && !strcmp(argv[1], "--quick") ? 3 : 7;
    sim *s = calloc(2, sizeof *s);
    if (!s || simulate(&s[0], DT_HEALTHY, "healthy") || simulate(&s[1], DT_LOCAL, "local"))
        return 1;
    api_detect_kin kin;
    api_detect_kin_of(&s[0].job.params, s[0].res->fs, &kin);
    printf("== api_detect_compare, local (tooth 7) against healthy, 40 dB, K = %d, CPU ms,"
           " median of %d\n",
           API_DETECT_DRAWS, runs);
    /* every signal, the measurable ones, then every signal without the records (a study job
     * keeps none: TSA indicators only) */
    for (int pass = 0; pass < 3; pass++) {
        const int all = pass != 1;
        if (pass == 2)
            for (int i = 0; i < 2; i++)
                memset(s[i].dj.rec, 0, sizeof s[i].dj.rec);
        double t[16];
        char top[160] = "";
        for (int r = 0; r < runs; r++) {
            api_detect_opts o = {40, all, 1, NULL};
            const double t0 = now();
            cJSON *c = api_detect_compare(&o, &kin, &s[0].dj, &s[1].dj, 1);
            t[r] = 1e3 * (now() - t0);
            const cJSON *e = cJSON_GetArrayItem(cJSON_GetObjectItem(c, "ranking"), 0);
            if (e)
                snprintf(top, sizeof top, "%s %s %s auc %g %+.1f dB",
                         cJSON_GetObjectItem(e, "signal")->valuestring,
                         cJSON_IsString(cJSON_GetObjectItem(e, "shaft"))
                             ? cJSON_GetObjectItem(e, "shaft")->valuestring
                             : "-",
                         cJSON_GetObjectItem(e, "indicator")->valuestring,
                         cJSON_GetObjectItem(e, "auc")->valuedouble,
                         cJSON_GetObjectItem(e, "change_db")->valuedouble);
            cJSON_Delete(c);
        }
        const char *what[] = {"channels=all", "channels=measured", "channels=all, no records"};
        if (pass == 0) printf("%-26s %8.1f ms   (the noise banks made)\n", "first call", t[0]);
        printf("%-26s %8.1f ms   (top: %s)\n", what[pass], api_detect_median(t, runs), top);
    }
    for (int i = 0; i < 2; i++) {
        dt_result_free(s[i].res);
        free(s[i].rec), free(s[i].tsa[0]), free(s[i].tsa[1]);
    }
    free(s);
    return 0;
}
