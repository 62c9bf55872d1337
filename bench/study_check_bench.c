/* api_study_parse_opts alone (issue 20): the time to parse and check every point of a grid
 * of 99 000 points (tooth x Z12 x speed: each point a cross-field check), of a random design
 * of 10 000 samples whose clutch law changes every point (the memo's worst case), at the
 * default Tp and at Tp = 800 N m (above 2 P A R mu_d: the coarse scan decides), and to load
 * the first one back from its canonical input (api_study_load: no checks). CPU seconds of
 * this process (clock()), best of 3. Usage: study_check_bench */
#include "api_study.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double best_of(const char *body, int load) {
    double best = 1e30;
    for (int k = 0; k < 3; k++) {
        api_study *s = NULL;
        api_errors *e = malloc(sizeof *e);
        api_study_opts o = {.max_jobs = 100000, .max_duration = 30, .max_samples = 600000};
        clock_t c0 = clock();
        int rc = load ? api_study_load(body, strlen(body), &s, e)
                      : api_study_parse_opts(body, strlen(body), &o, &s, e);
        double t = (double)(clock() - c0) / CLOCKS_PER_SEC;
        if (rc) fprintf(stderr, "refused: %s\n", e->detail);
        if (t < best) best = t;
        api_study_free(s);
        free(e);
    }
    return best;
}

int main(void) {
    const char *grid =
        "{\"base\":{\"scenario\":\"local\"},\"factors\":["
        "{\"path\":\"params.defects.local.tooth\",\"from\":0,\"to\":9,\"count\":10},"
        "{\"path\":\"params.gear.Z12\",\"from\":10,\"to\":109,\"count\":100},"
        "{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000,\"count\":99}]}";
    const char *clutch = "{\"design\":{\"kind\":\"random\",\"samples\":10000},\"factors\":["
                         "{\"path\":\"params.clutch.epsilon\",\"from\":1,\"to\":5},"
                         "{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000}]}";
    const char *clutch_tp = "{\"base\":{\"params\":{\"engine\":{\"Tp\":800}}},"
                            "\"design\":{\"kind\":\"random\",\"samples\":10000},\"factors\":["
                            "{\"path\":\"params.clutch.epsilon\",\"from\":1,\"to\":5},"
                            "{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000}]}";
    printf("grid, 99 000 points:      %.3f s CPU (%.2f us per point)\n", best_of(grid, 0),
           best_of(grid, 0) / 99000 * 1e6);
    printf("grid loaded back:         %.4f s CPU\n", best_of(grid, 1));
    printf("random, 10 000 clutch laws: %.3f s CPU\n", best_of(clutch, 0));
    printf("the same at Tp = 800 N m:   %.3f s CPU\n", best_of(clutch_tp, 0));
    return 0;
}
