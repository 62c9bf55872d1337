/* Prints a hash of every double a short run produces (the record of all 54 signals and both
 * shafts' TSA), one line per case, for two tests:
 * - test_vector_bits.sh: built once against dtcore and once against dtcore_novec (the same
 *   sources with -DDT_NO_VECTOR_CLONES: the baseline loops only), the two must print the
 *   same, so a run's bits do not depend on which version of the integrator's loops the CPU
 *   picked (core/dt_vector.h); for output.anti_alias 1 and 0.
 * - test_golden_bits.sh: with anti_alias 0 the lines must equal record_bits_aa0.txt, taken
 *   from main at commit 2e5dc8b (the code before the measurement chain of DIAGNOSTICS.md 8):
 *   anti_alias 0 gives today's point-sampled bytes.
 * Cases: each scenario's default job shortened (0.3 s, discard 0.1), then with noise, at
 * 777 rpm (fs/f not whole: no TSA point is a record sample), and with discard 0.
 * Usage: test_record_bits [0|1] (output.anti_alias, default 1). */
#include "dt_diag.h"
#include "dt_sim.h"
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static uint64_t fnv(uint64_t h, const double *x, size_t n) {
    const unsigned char *b = (const unsigned char *)x;
    for (size_t i = 0; i < n * sizeof *x; i++)
        h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

static int run(const char *name, const dt_job *job) {
    dt_result *r = NULL;
    char err[256];
    if (dt_simulate(job, NULL, &r, err, sizeof err)) {
        printf("%s: failed: %s\n", name, err);
        return 1;
    }
    uint64_t h = fnv(14695981039346656037ull, r->data, (size_t)DT_NSIGNALS * r->n);
    for (int k = 0; k < DT_NSHAFTS; k++)
        if (r->tsa[k].data) h = fnv(h, r->tsa[k].data, (size_t)DT_NSIGNALS * r->tsa[k].points);
    printf("%s %016llx %ld steps\n", name, (unsigned long long)h, r->stats.steps);
    dt_result_free(r);
    return 0;
}

int main(int argc, char **argv) {
    const int aa = argc > 1 ? atoi(argv[1]) : 1;
    int bad = 0;
    for (int s = 0; s < DT_NSCENARIOS; s++) {
        dt_job job;
        dt_job_default(&job);
        dt_params_scenario(&job.params, (dt_scenario)s);
        job.output.duration = 0.3;
        job.output.discard = 0.1;
        job.output.anti_alias = aa;
        char name[64];
        snprintf(name, sizeof name, "%s", dt_scenario_name((dt_scenario)s));
        bad |= run(name, &job);
        if (s > 1) continue;
        dt_job v = job;
        v.output.noise.on = 1;
        v.output.noise.snr_db = 20;
        v.output.noise.seed = 7;
        snprintf(name, sizeof name, "%s+noise", dt_scenario_name((dt_scenario)s));
        bad |= run(name, &v);
        v.params.engine.speed_rpm = 777;
        snprintf(name, sizeof name, "%s+noise@777", dt_scenario_name((dt_scenario)s));
        bad |= run(name, &v);
        v = job;
        v.params.engine.speed_rpm = 777;
        snprintf(name, sizeof name, "%s@777", dt_scenario_name((dt_scenario)s));
        bad |= run(name, &v);
        v = job;
        v.output.discard = 0;
        v.output.duration = 0.2;
        snprintf(name, sizeof name, "%s+discard0", dt_scenario_name((dt_scenario)s));
        bad |= run(name, &v);
    }
    return bad;
}
