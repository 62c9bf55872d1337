/* Measurement-chain benchmark (issue 22): what output.anti_alias = 1 (the default, the
 * band-limited record and TSA of DIAGNOSTICS.md 8) costs over anti_alias = 0 (the solution
 * sampled at the points), side by side in one run.
 *
 * Per case (healthy and local at 800 rpm, where fs/f is whole, and at 777 rpm, where it is
 * not; fs 20 kHz, defaults otherwise) and per setting, alternating 0 and 1 so both see the
 * same machine, --reps times each; the least CPU of the runs (this thread's: on a shared
 * machine the least is the run other processes disturbed least):
 *   sim    dt_simulate alone;
 *   job    dt_simulate + jp_make with every signal kept (what a service job does after the run:
 *          float32 records, Hann spectra, TSA copies, the summary with its diagnostics, its
 *          JSON text and the indicator vector read back), as the worker does;
 *   study  dt_simulate + jp_make of the summary alone (a study point that keeps no signal).
 * The plans come from products' pool, made by a first untimed job of each case.
 * Before the chain is in the core both settings run the same code: the ratios are ~1.00.
 * Usage: chain_bench [--quick] [--reps N] (quick: 3 reps). */
#define _GNU_SOURCE /* getloadavg */
#include "api.h"
#include "products.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

static double cpu(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

enum { SIM, JOB, STUDY, NWHAT };

/* One run of req's job with anti_alias aa: the CPU of dt_simulate (sim) and of the whole job
 * with jp_make of what (JP_RECORDS or JP_SUMMARY). 0, or -1 when it fails. */
static long faults(void) {
    struct rusage ru;
    return getrusage(RUSAGE_THREAD, &ru) == 0 ? ru.ru_minflt : 0;
}

static long sim_faults[2]; /* minor page faults of the last dt_simulate, per setting */

static int one(api_request *req, int aa, int what, double *sim, double *all) {
    req->job.output.anti_alias = aa;
    const long f0 = faults();
    const double c0 = cpu();
    dt_result *res = NULL;
    char err[256];
    if (dt_simulate(&req->job, NULL, &res, err, sizeof err) != DT_OK) {
        fprintf(stderr, "chain_bench: %s\n", err);
        return -1;
    }
    const double c1 = cpu();
    sim_faults[aa] = faults() - f0;
    job_products p;
    /* as the worker makes them: every signal kept, in this one thread */
    jp_opts o = {
        .what = what, .keep = what == JP_RECORDS ? ~0ULL >> (64 - DT_NSIGNALS) : 0, .threads = 1};
    const int rc = jp_make(req, res, &o, &p);
    jp_clear(&p);
    dt_result_free(res);
    *sim = c1 - c0;
    *all = cpu() - c0;
    if (rc != 0) fprintf(stderr, "chain_bench: jp_make failed\n");
    return rc ? -1 : 0;
}

int main(int argc, char **argv) {
    int reps = 5;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--quick"))
            reps = 3;
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc)
            reps = atoi(argv[++i]);
        else {
            fprintf(stderr, "usage: chain_bench [--quick] [--reps N]\n");
            return 2;
        }
    }
    if (reps < 1) reps = 1;
    static const struct {
        const char *name, *body;
    } cases[] = {
        {"healthy 800", "{\"scenario\": \"healthy\"}"},
        {"local 800", "{\"scenario\": \"local\"}"},
        {"healthy 777",
         "{\"scenario\": \"healthy\", \"params\": {\"engine\": {\"speed_rpm\": 777}}}"},
        {"local 777", "{\"scenario\": \"local\", \"params\": {\"engine\": {\"speed_rpm\": 777}}}"},
    };
    double load[3] = {0};
    if (getloadavg(load, 3) < 0) load[0] = load[1] = load[2] = -1;
    printf("load average at start %.2f %.2f %.2f; CPU s (this thread), least of %d runs each, "
           "anti_alias 0 and 1 alternating\n",
           load[0], load[1], load[2], reps);
    printf("%-12s | %8s %8s %6s | %8s %8s %6s | %8s %8s %6s | %7s %7s\n", "case", "sim aa0",
           "sim aa1", "x", "job aa0", "job aa1", "x", "study0", "study1", "x", "flt0", "flt1");
    api_request *req = malloc(sizeof *req);
    api_errors *errs = malloc(sizeof *errs);
    if (!req || !errs) return 1;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        if (api_request_parse(cases[c].body, strlen(cases[c].body), req, errs) != 0) {
            fprintf(stderr, "chain_bench: %s: %s\n", cases[c].name, errs->detail);
            return 1;
        }
        double best[2][NWHAT], s, a;
        for (int aa = 0; aa < 2; aa++)
            for (int w = 0; w < NWHAT; w++)
                best[aa][w] = 1e300;
        for (int aa = 0; aa < 2; aa++) /* untimed: the plan pool's plans, first faults */
            if (one(req, aa, JP_RECORDS, &s, &a) || one(req, aa, JP_SUMMARY, &s, &a)) return 1;
        for (int r = 0; r < reps; r++) {
            for (int aa = 0; aa < 2; aa++) {
                if (one(req, aa, JP_RECORDS, &s, &a)) return 1;
                if (s < best[aa][SIM]) best[aa][SIM] = s;
                if (a < best[aa][JOB]) best[aa][JOB] = a;
                if (one(req, aa, JP_SUMMARY, &s, &a)) return 1;
                if (s < best[aa][SIM]) best[aa][SIM] = s;
                if (a < best[aa][STUDY]) best[aa][STUDY] = a;
            }
        }
        printf("%-12s", cases[c].name);
        for (int w = 0; w < NWHAT; w++)
            printf(" | %8.4f %8.4f %5.2fx", best[0][w], best[1][w], best[1][w] / best[0][w]);
        printf(" | %7ld %7ld\n", sim_faults[0], sim_faults[1]);
        fflush(stdout);
    }
    if (getloadavg(load, 3) < 0) load[0] = load[1] = load[2] = -1;
    printf("load average at end %.2f %.2f %.2f\n", load[0], load[1], load[2]);
    printf("x: anti_alias 1 over 0. sim: dt_simulate; job: + jp_make of every signal (a service "
           "job's products);\nstudy: + jp_make of the summary alone (a study point keeping no "
           "signal);\nflt0, flt1: minor page faults of the last dt_simulate (fresh pages, ~12 us "
           "each on this kind of virtual machine).\n");
    free(req);
    free(errs);
    return 0;
}
