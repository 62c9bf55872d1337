/* Diagnostics benchmark: what the TSA and the indicators add to a job's compute, side by side
 * in one run. Per scenario, alternating, 7 times each (medians):
 *   base   dt_simulate without TSA (output.skip_tsa) + the work every job does with its record:
 *          51 float32 records, 51 Hann spectra, the record indicators;
 *   diag   the same with the TSA sampled during the run (both shafts, every signal), then
 *          dt_diag_signal for the 51 signals (envelope spectrum, env_fp, TSA analysis of both
 *          shafts) and the TSA as float32 (what the worker stores).
 * At 800 rpm (the default) fs/f is whole and every TSA point is a record sample; at 777 rpm
 * none is, and the points come from the dense output during the run. The diagnostics plans
 * are made once and reused, as the server's plan pool does; the record spectrum's plan is
 * made per job in both, as the worker does.
 * Usage: diag_bench [--quick] (quick: 3 runs each). */
#include "dt_diag.h"
#include "dt_sim.h"
#include "dt_spectrum.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* CPU seconds of this (single-threaded) process: steady on a shared machine, where wall
 * time mostly measures the other processes. */
static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_d(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return v[n / 2];
}

/* One job; returns its wall time, sim time in *sim, diagnostics time in *diag. */
static double one(const dt_job *job, int with_diag, double *sim, double *diag) {
    const double t0 = now();
    dt_job j = *job;
    j.output.skip_tsa = !with_diag;
    dt_result *r;
    char err[256];
    if (dt_simulate(&j, NULL, &r, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        exit(1);
    }
    *sim = now() - t0;
    const size_t n = r->n, nb = dt_spectrum_bins(n);
    float *f = malloc((size_t)DT_NSIGNALS * n * sizeof *f);
    double *amp = malloc(nb * sizeof *amp);
    dt_spectrum_plan *sp = dt_spectrum_plan_new(n);
    volatile double sink = 0;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        const double *x = dt_result_signal(r, s);
        for (size_t i = 0; i < n; i++)
            f[(size_t)s * n + i] = (float)x[i];
        dt_spectrum_exec(sp, x, DT_WIN_HANN, amp);
        dt_indicators ind;
        dt_indicators_of(x, n, &ind);
        sink += amp[1] + ind.rms;
    }
    dt_spectrum_plan_free(sp);
    free(amp);
    free(f);
    const double t1 = now();
    if (with_diag) {
        dt_kinematics kin;
        dt_kinematics_of(&job->params, &kin);
        /* plans made once and reused, as the server's pool does (spectra.c) */
        static dt_diag_plan *pr, *pt[2];
        if (!pr || dt_diag_plan_size(pr) != n) dt_diag_plan_free(pr), pr = dt_diag_plan_new(n);
        float *tf[2] = {NULL, NULL};
        for (int h = 0; h < 2; h++)
            if (r->tsa[h].data) {
                if (!pt[h] || dt_diag_plan_size(pt[h]) != r->tsa[h].points)
                    dt_diag_plan_free(pt[h]), pt[h] = dt_diag_plan_new(r->tsa[h].points);
                const size_t m = (size_t)DT_NSIGNALS * r->tsa[h].points;
                tf[h] = malloc(m * sizeof *tf[h]);
                for (size_t i = 0; i < m; i++)
                    tf[h][i] = (float)r->tsa[h].data[i];
            }
        for (int s = 0; s < DT_NSIGNALS; s++) {
            dt_signal_diag d;
            dt_diag_signal(r, &kin, s, pr, pt, &d);
            sink += d.env_fp;
        }
        for (int h = 0; h < 2; h++)
            free(tf[h]);
    }
    *diag = now() - t1;
    (void)sink;
    dt_result_free(r);
    return now() - t0;
}

int main(int argc, char **argv) {
    const int reps = argc > 1 && !strcmp(argv[1], "--quick") ? 3 : 7;
    const struct {
        const char *name;
        dt_scenario sc;
        double rpm;
    } cases[] = {{"healthy 800 rpm", DT_HEALTHY, 800},
                 {"local 800 rpm", DT_LOCAL, 800},
                 {"local 777 rpm", DT_LOCAL, 777}};
    printf("%-18s %10s %10s %9s   %s\n", "job (1.5 s, 20 kHz)", "base s", "diag s", "added",
           "CPU seconds, medians; diag = simulate with TSA + the same + indicators");
    for (size_t c = 0; c < sizeof cases / sizeof *cases; c++) {
        dt_job job;
        dt_job_default(&job);
        dt_params_scenario(&job.params, cases[c].sc);
        job.params.engine.speed_rpm = cases[c].rpm;
        double base[16], diag[16], sb[16], sd[16], pb[16], pd[16];
        for (int i = 0; i < reps; i++) {
            base[i] = one(&job, 0, &sb[i], &pb[i]);
            diag[i] = one(&job, 1, &sd[i], &pd[i]);
        }
        const double mb = median(base, reps), md = median(diag, reps);
        const double msb = median(sb, reps), msd = median(sd, reps), mpd = median(pd, reps);
        printf("%-18s %10.3f %10.3f %+8.1f %%   simulate %.3f -> %.3f s, indicators %.1f ms\n",
               cases[c].name, mb, md, 100 * (md - mb) / mb, msb, msd, 1e3 * mpd);
    }
    return 0;
}
