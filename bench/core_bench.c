#define _DEFAULT_SOURCE /* wait4 */
/* Core benchmark: for each scenario's default job (1.5 s simulated, 1 s kept at 20 kHz),
 * the default solver and RK4 at its largest stable step side by side in one run, each in
 * its own child process (so peak memory is its own): wall time, steps, right-hand-side
 * evaluations, peak RSS, and the agreement of the two on the spectral lines of dte
 * (fe, k*fm, fm +- j*fp). Usage: core_bench [--quick] (quick: 0.3 s simulated). */
#include "dt_sim.h"
#include "dt_spectrum.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

typedef struct {
    double wall;
    long steps, rhs;
    double lines[32];
    int nlines;
} outcome;

static void line_freqs(double *f, int *n) {
    int k = 0;
    f[k++] = 80.0 / 3;
    for (int h = 1; h <= 4; h++)
        f[k++] = 400.0 * h;
    for (int j = 1; j <= 5; j++) {
        f[k++] = 400 + j * 40.0 / 3;
        f[k++] = 400 - j * 40.0 / 3;
    }
    *n = k;
}

static int measure(dt_scenario sc, dt_method method, double duration, outcome *o, long *rss_kb) {
    int fd[2];
    if (pipe(fd)) return -1;
    pid_t pid = fork();
    if (pid == 0) {
        close(fd[0]);
        dt_job job;
        dt_job_default(&job);
        dt_params_scenario(&job.params, sc);
        job.solver.method = method;
        job.output.duration = duration;
        job.output.discard = duration / 3;
        dt_result *r;
        char err[256];
        outcome out = {0};
        if (dt_simulate(&job, NULL, &r, err, sizeof err)) {
            fprintf(stderr, "%s\n", err);
            _exit(1);
        }
        out.wall = r->stats.wall_seconds;
        out.steps = r->stats.steps;
        out.rhs = r->stats.rhs_evals;
        dt_spectrum_plan *p = dt_spectrum_plan_new(r->n);
        double *a = malloc(dt_spectrum_bins(r->n) * sizeof *a);
        dt_spectrum_exec(p, dt_result_signal(r, DT_SIG_DTE), DT_WIN_HANN, a);
        double f[32];
        line_freqs(f, &out.nlines);
        for (int i = 0; i < out.nlines; i++)
            out.lines[i] = dt_spectrum_line(a, dt_spectrum_bins(r->n), r->fs / (double)r->n, f[i]);
        if (write(fd[1], &out, sizeof out) != (ssize_t)sizeof out) _exit(1);
        _exit(0);
    }
    close(fd[1]);
    ssize_t got = read(fd[0], o, sizeof *o);
    close(fd[0]);
    int status;
    struct rusage ru;
    wait4(pid, &status, 0, &ru);
    *rss_kb = ru.ru_maxrss;
    return (got == (ssize_t)sizeof *o && WIFEXITED(status) && WEXITSTATUS(status) == 0) ? 0 : -1;
}

int main(int argc, char **argv) {
    const double duration = (argc > 1 && !strcmp(argv[1], "--quick")) ? 0.3 : 1.5;
    printf("%-8s %-10s %9s %10s %12s %9s %8s  %s\n", "scenario", "solver", "wall s", "steps",
           "rhs evals", "peak MiB", "speedup", "max line diff vs rk4");
    for (int sc = 0; sc < DT_NSCENARIOS; sc++) {
        outcome d, r;
        long rss_d, rss_r;
        if (measure((dt_scenario)sc, DT_METHOD_ROSENBROCK, duration, &d, &rss_d) ||
            measure((dt_scenario)sc, DT_METHOD_RK4, duration, &r, &rss_r)) {
            printf("%s: run failed\n", dt_scenario_name(sc));
            return 1;
        }
        double worst = 0, top = 0;
        for (int i = 0; i < d.nlines; i++)
            top = fmax(top, r.lines[i]);
        for (int i = 0; i < d.nlines; i++)
            if (r.lines[i] > 1e-3 * top) /* lines that stand out of the floor */
                worst = fmax(worst, fabs(d.lines[i] - r.lines[i]) / r.lines[i]);
        printf("%-8s %-10s %9.3f %10ld %12ld %9.1f %7.1fx  %.3f %%\n", dt_scenario_name(sc),
               "rosenbrock", d.wall, d.steps, d.rhs, (double)rss_d / 1024, r.wall / d.wall,
               100 * worst);
        printf("%-8s %-10s %9.3f %10ld %12ld %9.1f\n", "", "rk4", r.wall, r.steps, r.rhs,
               (double)rss_r / 1024);
        fflush(stdout);
    }
    return 0;
}
