/* The measurement chain's cost in dt_simulate (DIAGNOSTICS.md 8): the default job of each
 * scenario asked (healthy by default) with output.anti_alias 0 and 1, side by side in one
 * run, alternating, each timed in CPU seconds of this process (CLOCK_PROCESS_CPUTIME_ID: the
 * machine is shared, wall time would count the others); the least of R runs of each is
 * printed with their ratio. Usage: chain_cost [runs] [scenario] [rpm]. */
#include "dt_sim.h"
#include "dt_params.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double cpu_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
    const int runs = argc > 1 ? atoi(argv[1]) : 5;
    dt_job job;
    dt_job_default(&job);
    if (argc > 2) {
        int found = 0;
        for (int s = 0; s < DT_NSCENARIOS; s++)
            if (!strcmp(argv[2], dt_scenario_name((dt_scenario)s)))
                dt_params_scenario(&job.params, (dt_scenario)s), found = 1;
        if (!found) return fprintf(stderr, "unknown scenario %s\n", argv[2]), 2;
    }
    if (argc > 3) job.params.engine.speed_rpm = atof(argv[3]);
    double best[2] = {1e30, 1e30};
    long steps[2] = {0, 0};
    for (int r = 0; r < runs; r++)
        for (int aa = 0; aa < 2; aa++) {
            job.output.anti_alias = aa;
            dt_result *res = NULL;
            char err[256];
            const double c0 = cpu_seconds();
            if (dt_simulate(&job, NULL, &res, err, sizeof err))
                return fprintf(stderr, "anti_alias %d: %s\n", aa, err), 1;
            const double c = cpu_seconds() - c0;
            if (c < best[aa]) best[aa] = c;
            steps[aa] = res->stats.steps;
            dt_result_free(res);
        }
    printf("anti_alias 0: %.4f s cpu (%ld steps)\nanti_alias 1: %.4f s cpu (%ld steps)\n"
           "ratio %.3f (least of %d runs each)\n",
           best[0], steps[0], best[1], steps[1], best[1] / best[0], runs);
    return 0;
}
