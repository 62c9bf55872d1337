/* Prints a hash of every double a short run of each scenario produces (the record of all 51
 * signals and both shafts' TSA), for test_vector_bits.sh: built once against dtcore and once
 * against dtcore_novec (the same sources with -DDT_NO_VECTOR_CLONES: the baseline loops
 * only), the two must print the same, so a run's bits do not depend on which version of the
 * integrator's loops the CPU picked (core/dt_vector.h). */
#include "dt_diag.h"
#include "dt_sim.h"
#include <stdint.h>
#include <stdio.h>
#include <string.h>

static uint64_t fnv(uint64_t h, const double *x, size_t n) {
    const unsigned char *b = (const unsigned char *)x;
    for (size_t i = 0; i < n * sizeof *x; i++)
        h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

int main(void) {
    for (int s = 0; s < DT_NSCENARIOS; s++) {
        dt_job job;
        dt_job_default(&job);
        dt_params_scenario(&job.params, (dt_scenario)s);
        job.output.duration = 0.3;
        job.output.discard = 0.1;
        dt_result *r = NULL;
        char err[256];
        if (dt_simulate(&job, NULL, &r, err, sizeof err)) {
            printf("%s: failed: %s\n", dt_scenario_name((dt_scenario)s), err);
            return 1;
        }
        uint64_t h = fnv(14695981039346656037ull, r->data, (size_t)DT_NSIGNALS * r->n);
        for (int k = 0; k < DT_NSHAFTS; k++)
            if (r->tsa[k].data) h = fnv(h, r->tsa[k].data, (size_t)DT_NSIGNALS * r->tsa[k].points);
        printf("%s %016llx %ld steps\n", dt_scenario_name((dt_scenario)s), (unsigned long long)h,
               r->stats.steps);
        dt_result_free(r);
    }
    return 0;
}
