/* drivetrain modal [JOB.json|-] [--scenario NAME] [--json]: the damped natural frequencies
 * and damping ratios of MODEL.md section 7 for a job's parameters (defaults without a file).
 * The file has the job shape (as for run, read the same way: cli_load_request); only its params
 * (and scenario) matter here. Standard output is checked by main(): a write error exits 1. */
#include "cli_common.h"
#include "commands.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *PROG = "drivetrain modal";

static void usage(FILE *f) {
    fprintf(f, "usage: drivetrain modal [JOB.json|-] [--scenario NAME] [--json]\n"
               "\n"
               "Prints the modes of the model linearised about rest (mean mesh stiffness, clutch\n"
               "friction as viscous couplings): damped natural frequency in Hz and damping ratio,\n"
               "then the real eigenvalues. --json prints the POST /v1/modal answer instead.\n"
               "JOB.json has the job shape (as for run; a run's job.json stands for its input,\n"
               "at most 1 MiB); --scenario NAME replaces its scenario.\n"
               "Exit status: 0 done, 1 failure, 2 bad usage or invalid job.\n");
}

int cmd_modal(int argc, char **argv) {
    const char *job_path = NULL, *scenario = NULL;
    int json = 0;
    for (int i = 1, r; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--json")) {
            json = 1;
        } else if ((r = cli_opt(argc, argv, &i, PROG, "scenario", NULL, &scenario))) {
            if (r < 0) return 2;
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, "%s: unknown option %s\n", PROG, a);
            usage(stderr);
            return 2;
        } else if (!job_path) {
            job_path = a;
        } else {
            usage(stderr);
            return 2;
        }
    }
    api_request *req;
    int st = cli_load_request(PROG, job_path, scenario, &req);
    if (st) return st;
    dt_mode modes[26];
    size_t n_osc = 0, n_real = 0;
    char err[256];
    int rc = dt_modal(&req->job.params, modes, &n_osc, &n_real, err, sizeof err);
    free(req);
    if (rc != DT_OK) {
        fprintf(stderr, "%s: %s: %s\n", PROG, dt_strerror(rc), err);
        return 1;
    }
    if (json) {
        cJSON *j = api_modal_json(modes, n_osc, n_real);
        char *t = j ? cJSON_Print(j) : NULL;
        cJSON_Delete(j);
        if (!t) return 1;
        printf("%s\n", t);
        free(t);
        return 0;
    }
    printf("%4s  %12s  %13s\n", "mode", "freq_hz", "damping_ratio");
    for (size_t i = 0; i < n_osc; i++)
        printf("%4zu  %12.3f  %13.6f\n", i + 1, modes[i].freq_hz, modes[i].damping_ratio);
    if (n_real) {
        printf("\nreal eigenvalues (1/s):");
        for (size_t i = n_osc; i < n_osc + n_real; i++)
            printf(" %.4g", modes[i].re);
        printf("\n");
    }
    return 0;
}
