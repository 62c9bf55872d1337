/* A study's ranking against matched baselines (issue 23): api_study_data_ranking of a grid of
 * speed (S levels) x depth (D levels), R replicates, every job a made-up indicator vector,
 * over the measurable channels' ranking columns; "matched" (S baselines per replicate) beside
 * "single" (one baseline: the pass-1 work of before, plus the medians and per-point AUCs).
 * CPU seconds of this process (clock()), best of 3, and the doubles pass 1 holds for the
 * baselines (baselines x replicates x columns). Usage: rank_bench [S D R] (default 200 100 1) */
#include "api_study_data.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double run(const char *mode, int S, int D, int R, size_t *cells) {
    char body[600];
    snprintf(body, sizeof body,
             "{\"baselines\": \"%s\", \"base\": {\"scenario\": \"local\", \"output\": "
             "{\"noise\": {\"snr_db\": 40}}}, \"replicates\": %d, \"factors\": [{\"path\": "
             "\"params.defects.local.depth\", \"from\": 0, \"to\": 0.5, \"count\": %d}, "
             "{\"path\": \"params.engine.speed_rpm\", \"from\": 600, \"to\": 1600, "
             "\"count\": %d}]}",
             mode, R, D, S);
    api_study *s = NULL;
    api_errors *e = malloc(sizeof *e);
    if (api_study_parse(body, strlen(body), 10000000, &s, e)) {
        fprintf(stderr, "refused: %s\n", e->detail);
        exit(1);
    }
    free(e);
    char err[200];
    int oom;
    double *v = malloc(API_IND_VECTOR * sizeof *v), best = 1e30;
    for (int k = 0; k < 3; k++) {
        api_study_data *d =
            api_study_data_new(s, NULL, NULL, API_STUDY_RANK_MEASURED, err, sizeof err, &oom);
        const long long nb = (long long)api_study_baselines(s), nj = (long long)api_study_jobs(s);
        for (long long j = -nb; j < nj; j++) {
            for (int i = 0; i < API_IND_VECTOR; i++)
                v[i] = 1 + 0.01 * (double)((j * 7919 + i * 31) % 97) + (j >= 0 ? 0.001 * i : 0);
            api_study_data_add_vector(d, "j", "succeeded", j < 0 ? -1 - (j + nb) : j, v);
        }
        *cells = (size_t)nb * api_study_data_columns(d);
        clock_t c0 = clock();
        cJSON *rk = api_study_data_ranking(d, "B", 20);
        double t = (double)(clock() - c0) / CLOCKS_PER_SEC;
        if (!rk) fprintf(stderr, "out of memory\n");
        cJSON_Delete(rk);
        api_study_data_free(d);
        if (t < best) best = t;
    }
    free(v);
    api_study_free(s);
    return best;
}

int main(int argc, char **argv) {
    int S = argc > 3 ? atoi(argv[1]) : 200, D = argc > 3 ? atoi(argv[2]) : 100,
        R = argc > 3 ? atoi(argv[3]) : 1;
    printf("grid %d speeds x %d depths, %d replicate(s)\n", S, D, R);
    const char *modes[2] = {"single", "matched"};
    for (int m = 0; m < 2; m++) {
        size_t cells;
        double t = run(modes[m], S, D, R, &cells);
        printf("  %-8s ranking %.3f s CPU, baseline cells %zu (%.1f MB)\n", modes[m], t, cells,
               (double)cells * 8 / 1e6);
    }
    return 0;
}
