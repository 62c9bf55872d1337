/* Solver benchmark: the default solver against SUNDIALS CVODE, both judged by a converged
 * reference, in one run.
 *
 * For each scenario's job (default: 1.5 s simulated, 1 s kept at 20 kHz) it runs
 *   - the reference: RODAS4 at rtol = atol = 1e-10, checked against RODAS4 at 1e-9 (its own
 *     line difference is printed: it bounds the reference's error),
 *   - the default solver at its default tolerance (and at any --tol given),
 *   - the CVODE peer: BDF (orders 1-5), dense direct linear solver, the exact Jacobian,
 *     restarted at every jump of k(t) (CVodeReInit; the mesh stiffness frozen on each piece,
 *     as the default solver does), the same error weights (atol * scale_i + rtol * |y_i|),
 *     its own dense output (CVode in CV_NORMAL mode at each sample time, stop time at each
 *     jump), every signal recorded the same way as dt_simulate does (the acceleration of a
 *     coordinate under a steep friction law is the interpolant's derivative, CVodeGetDky,
 *     the others f at the interpolated state with k(t) right-continuous; a sample on a jump
 *     ends the piece before it),
 * and prints CPU time (this thread's: on a shared machine it does not count the time other
 * processes hold the core, as wall time does), wall time, steps, and the worst line error
 * over every signal: the relative
 * difference from the reference's amplitude at each of the reference's labelled peaks (the
 * spectrum object's peaks: the 20 highest local maxima at least 1e-3 of the highest, Hann
 * window, whole band) that carries a kinematic label (fm, 2fm, fe, fm-3fp, ...).
 *
 * The solvers are compared on records sampled at the points (output.anti_alias = 0, as the
 * CVODE peer records them): the reference and the default row. The default job itself
 * (anti_alias = 1: the band-limited record and TSA of DIAGNOSTICS.md 8) has its own row,
 * default-aa1, judged by the reference run the same way (anti_alias = 1), and its own columns
 * in the last table (aa1: its simulation's CPU and CVODE's over it).
 *
 * Then, per scenario, the whole `drivetrain run --scenario NAME` (a fresh process writing
 * all its files into a new folder: start, simulation, CSVs, spectra, TSA, job.json), timed
 * --reps times (wall, and the process's CPU: user + system of all its threads), and a last
 * table side by side: CVODE at the loosest of its tolerances whose worst line is within
 * 0.1 % (equal accuracy: the default solver's lines are within 0.1 % by test_accuracy) against
 * the default solver's simulation and against the whole run, as ratios. Times are medians of
 * --reps runs (the CVODE run at that tolerance too).
 *
 * Usage: solver_bench [--quick] [--scenario NAME] [--tol T]... [--cvode-tol T]... [--verbose]
 *                     [--no-ref-check] [--time-only] [--reps N] [--run PATH | --no-run]
 *   --quick: 0.3 s simulated, 0.2 s kept; --verbose: every signal's worst line;
 *   --no-ref-check: skip the 1e-9 run that bounds the reference's own error;
 *   --time-only: the default solver and CVODE only, no reference (for callgrind);
 *   --cvode-tol 0: no CVODE run (default: 1e-7, 1e-8, 1e-9);
 *   --reps N: timed repetitions for the medians (default 5);
 *   --run PATH: the drivetrain binary (default: the one built beside this benchmark);
 *   --no-run: no whole runs (nor the last table). */
#define _GNU_SOURCE /* nftw's FTW_PHYS, wait4 */
#include "dt_internal.h"
#include "dt_model.h"
#include "dt_sim.h"
#include "dt_spectrum.h"
#include <cvode/cvode.h>
#include <ftw.h>
#include <math.h>
#include <nvector/nvector_serial.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

typedef struct {
    double wall, cpu;
    long steps;
    dt_result *r;
} outcome;

/* ---- the CVODE peer ---- */

typedef struct {
    dt_model m;
    double k;
} cv_ctx;

static int cv_rhs(sunrealtype t, N_Vector y, N_Vector dy, void *ud) {
    cv_ctx *c = ud;
    dt_model_rhs_k(&c->m, t, N_VGetArrayPointer(y), N_VGetArrayPointer(dy), c->k);
    return 0;
}

static void add_pair(double A[DT_NDOF][DT_NDOF], int i, int j, double v) {
    A[i][i] += v, A[j][j] += v, A[i][j] -= v, A[j][i] -= v;
}

/* J = [[0, I], [-M^-1 (K + k L L^T), -M^-1 (C + friction slopes)]] */
static int cv_jac(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void *ud, N_Vector t1,
                  N_Vector t2, N_Vector t3) {
    (void)t, (void)fy, (void)t1, (void)t2, (void)t3;
    cv_ctx *c = ud;
    const dt_model *m = &c->m;
    const double *v = N_VGetArrayPointer(y) + DT_NDOF;
    double Ct[DT_NDOF][DT_NDOF];
    memcpy(Ct, m->C, sizeof Ct);
    const double vl = m->p.clutch.v_lat;
    const double tx = tanh((v[DT_X1] - v[DT_X2]) / vl), ty = tanh((v[DT_Y1] - v[DT_Y2]) / vl);
    add_pair(Ct, DT_X1, DT_X2, m->lat_force / vl * (1 - tx * tx));
    add_pair(Ct, DT_Y1, DT_Y2, m->lat_force / vl * (1 - ty * ty));
    add_pair(Ct, DT_TH2, DT_TH3, dt_model_friction_slope(m, v[DT_TH2] - v[DT_TH3]));
    add_pair(Ct, DT_TH1, DT_TH3, dt_model_friction_slope(m, v[DT_TH1] - v[DT_TH3]));
    SUNMatZero(J);
    for (int i = 0; i < DT_NDOF; i++) {
        SM_ELEMENT_D(J, i, DT_NDOF + i) = 1;
        for (int j = 0; j < DT_NDOF; j++) {
            SM_ELEMENT_D(J, DT_NDOF + i, j) = -(m->K[i][j] + c->k * m->L[i] * m->L[j]) / m->m[i];
            SM_ELEMENT_D(J, DT_NDOF + i, DT_NDOF + j) = -Ct[i][j] / m->m[i];
        }
    }
    return 0;
}

/* Every signal at sample i, as dt_simulate's recorder computes them; the accelerations are
 * dy's velocity part (the derivative of CVODE's interpolant, as dt_simulate takes its own). */
static void record(const dt_model *m, double t, const double *y, const double *dy, dt_result *res,
                   size_t i) {
    const size_t n = res->n;
    double *d = res->data, F[DT_NDOF];
    const double k = dt_model_mesh_stiffness(m, t);
    for (int j = 0; j < DT_NSTATE; j++)
        d[(size_t)j * n + i] = y[j];
    for (int j = 0; j < DT_NDOF; j++)
        d[(size_t)(DT_SIG_ACC + j) * n + i] = dy[DT_NDOF + j];
    const double *q = y, *v = y + DT_NDOF;
    double lq = 0;
    for (int j = 0; j < DT_NDOF; j++)
        lq += m->L[j] * q[j];
    const double e = dt_model_profile_error(m, t);
    dt_model_forces(m, t, v, F);
    const double s2 = v[DT_TH2] - v[DT_TH3], s3 = v[DT_TH1] - v[DT_TH3];
    d[(size_t)DT_SIG_DTE * n + i] = q[DT_TH12] + m->p.gear.Z21 / m->p.gear.Z12 * q[DT_TH21];
    d[(size_t)DT_SIG_MESH_DEFLECTION * n + i] = lq - e;
    d[(size_t)DT_SIG_MESH_STIFFNESS * n + i] = k;
    d[(size_t)DT_SIG_MESH_FORCE * n + i] = k * (lq - e);
    d[(size_t)DT_SIG_PROFILE_ERROR * n + i] = e;
    d[(size_t)DT_SIG_ENGINE_TORQUE * n + i] = dt_model_engine_torque(m, t);
    d[(size_t)DT_SIG_CLUTCH_TORQUE2 * n + i] = dt_model_friction(m, s2);
    d[(size_t)DT_SIG_CLUTCH_TORQUE3 * n + i] = dt_model_friction(m, s3);
    d[(size_t)DT_SIG_SLIP2 * n + i] = s2;
    d[(size_t)DT_SIG_SLIP3 * n + i] = s3;
    d[(size_t)DT_SIG_FTX * n + i] = F[DT_X1];
    d[(size_t)DT_SIG_FTY * n + i] = F[DT_Y1];
}

static double cpu_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int run_cvode(const dt_job *job, double rtol, double atol, outcome *o) {
    const double t_start = dt_wall_seconds(), c_start = cpu_seconds();
    cv_ctx c;
    dt_model_init(&c.m, &job->params);
    const size_t n = dt_job_nsamples(job);
    dt_result *res = calloc(1, sizeof *res);
    res->n = n;
    res->t0 = job->output.discard;
    res->fs = job->output.sample_rate;
    res->data = malloc((size_t)DT_NSIGNALS * n * sizeof(double));
    SUNContext sun;
    if (SUNContext_Create(NULL, &sun)) return -1;
    N_Vector y = N_VNew_Serial(DT_NSTATE, sun), ab = N_VNew_Serial(DT_NSTATE, sun);
    N_Vector dky = N_VNew_Serial(DT_NSTATE, sun);
    double *yv = N_VGetArrayPointer(y), *abv = N_VGetArrayPointer(ab);
    double *dv = N_VGetArrayPointer(dky);
    dt_model_initial_state(&c.m, yv);
    /* the error weights of dt_simulate: one scale per kind of component */
    double sx = 0, sth = 0;
    for (int i = 0; i < 6; i++)
        sx = fmax(sx, fabs(yv[i]));
    for (int i = 6; i < DT_NDOF; i++)
        sth = fmax(sth, fabs(yv[i]));
    if (!(sx > 0)) sx = 1e-6;
    if (!(sth > 0)) sth = 1e-4;
    for (int i = 0; i < DT_NDOF; i++) {
        abv[i] = atol * (i < 6 ? sx : sth);
        abv[DT_NDOF + i] = 2 * M_PI * c.m.fm * abv[i];
    }
    void *mem = CVodeCreate(CV_BDF, sun);
    SUNMatrix A = SUNDenseMatrix(DT_NSTATE, DT_NSTATE, sun);
    SUNLinearSolver LS = SUNLinSol_Dense(y, A, sun);
    const double T = job->output.duration;
    double t = 0;
    c.k = dt_model_mesh_stiffness(&c.m, 0.5 * fmin(dt_model_next_break(&c.m, 0), T));
    int rc = CVodeInit(mem, cv_rhs, 0, y);
    rc = rc ? rc : CVodeSVtolerances(mem, rtol, ab);
    rc = rc ? rc : CVodeSetUserData(mem, &c);
    rc = rc ? rc : CVodeSetLinearSolver(mem, LS, A);
    rc = rc ? rc : CVodeSetJacFn(mem, cv_jac);
    rc = rc ? rc : CVodeSetMaxNumSteps(mem, 100000000L);
    size_t next = 0;
    long steps = 0;
    /* dt_simulate's rule: friction rate (largest slope / mass) above 2 pi fs */
    unsigned char interp[DT_NDOF] = {0};
    {
        const dt_params *p = &job->params;
        const double lat = c.m.lat_force / p->clutch.v_lat;
        const double cl = p->clutch.mu_s * p->clutch.sigma * c.m.PAR, w = 2 * M_PI * res->fs;
        interp[DT_X1] = interp[DT_Y1] = lat / p->masses.mb1 > w;
        interp[DT_X2] = interp[DT_Y2] = lat / p->masses.mb2 > w;
        interp[DT_TH1] = cl / p->inertias.I1 > w;
        interp[DT_TH2] = cl / p->inertias.I2 > w;
        interp[DT_TH3] = 2 * cl / p->inertias.I3 > w;
    }
    if (res->t0 == 0) {
        dt_model_rhs_k(&c.m, 0, yv, dv, c.k);
        record(&c.m, 0, yv, dv, res, next++);
    }
    while (!rc && t < T) {
        const double tb = fmin(dt_model_next_break(&c.m, t), T);
        c.k = dt_model_mesh_stiffness(&c.m, 0.5 * (t + tb));
        if (t > 0) rc = CVodeReInit(mem, t, y);
        rc = rc ? rc : CVodeSetStopTime(mem, tb);
        double tret = t;
        while (!rc && next < n) {
            const double ts = res->t0 + (double)next / res->fs;
            if (ts > tb) break;
            if (ts > tret + 1e-12 * fmax(1.0, ts)) { /* else y(tret) is y(ts) to rounding */
                int f = CVode(mem, ts, y, &tret, CV_NORMAL);
                if (f < 0) rc = f;
            }
            if (!rc) {
                /* the accelerations as dt_simulate takes them: the interpolant's derivative
                 * for a coordinate under a steep friction law, else f at (ts, y) */
                double f[DT_NSTATE];
                dt_model_rhs_k(&c.m, ts, yv, f, dt_model_mesh_stiffness(&c.m, ts));
                const int have = CVodeGetDky(mem, tret, 1, dky) == 0;
                for (int j = 0; j < DT_NDOF; j++)
                    if (!have || !interp[j]) dv[DT_NDOF + j] = f[DT_NDOF + j];
                record(&c.m, ts, yv, dv, res, next++);
            }
        }
        if (!rc && tret < tb) {
            int f = CVode(mem, tb, y, &tret, CV_NORMAL);
            if (f < 0) rc = f;
        }
        long ns = 0;
        CVodeGetNumSteps(mem, &ns);
        steps += ns;
        t = tb;
    }
    CVodeFree(&mem);
    SUNLinSolFree(LS);
    SUNMatDestroy(A);
    N_VDestroy(y);
    N_VDestroy(ab);
    N_VDestroy(dky);
    SUNContext_Free(&sun);
    if (rc || next < n) {
        fprintf(stderr, "cvode failed (%d) at t = %g\n", rc, t);
        dt_result_free(res);
        return -1;
    }
    o->wall = dt_wall_seconds() - t_start;
    o->cpu = cpu_seconds() - c_start;
    o->steps = steps;
    o->r = res;
    return 0;
}

static int run_ours(const dt_job *job, outcome *o) {
    char err[512];
    const double c_start = cpu_seconds();
    if (dt_simulate(job, NULL, &o->r, err, sizeof err)) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    o->cpu = cpu_seconds() - c_start;
    o->wall = o->r->stats.wall_seconds;
    o->steps = o->r->stats.steps;
    return 0;
}

/* ---- the whole drivetrain run ---- */

#ifndef DT_DRIVETRAIN_BIN
#define DT_DRIVETRAIN_BIN "drivetrain"
#endif
extern char **environ;

static int rm_entry(const char *path, const struct stat *sb, int flag, struct FTW *ftw) {
    (void)sb, (void)flag, (void)ftw;
    return remove(path);
}

static int cmp_double(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* One `drivetrain run --scenario NAME --out DIR --quiet` into a new folder: wall and CPU
 * (user + system of the process and its threads). 0, or -1 when it fails. */
static int whole_run(const char *bin, const char *scenario, const char *dir, double *wall,
                     double *cpu) {
    char *argv[] = {(char *)bin, "run",       "--scenario", (char *)scenario,
                    "--out",     (char *)dir, "--quiet",    NULL};
    const double t0 = dt_wall_seconds();
    pid_t pid;
    if (posix_spawn(&pid, bin, NULL, NULL, argv, environ)) return -1;
    int status;
    struct rusage ru;
    if (wait4(pid, &status, 0, &ru) != pid) return -1;
    *wall = dt_wall_seconds() - t0;
    *cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
           (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
    nftw(dir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
    return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? 0 : -1;
}

/* Median wall and CPU of reps whole runs, and the least wall (the least disturbed run on a
 * shared machine). 0 or -1. */
static int whole_runs(const char *bin, const char *scenario, int reps, double *wall,
                      double *wall_min, double *cpu) {
    char tmp[] = "/tmp/solver_bench-XXXXXX", dir[64];
    if (!mkdtemp(tmp)) return -1;
    snprintf(dir, sizeof dir, "%s/run", tmp);
    double w[64], c[64];
    int rc = 0;
    for (int i = 0; i < reps && !rc; i++)
        rc = whole_run(bin, scenario, dir, &w[i], &c[i]);
    rmdir(tmp);
    if (rc) {
        fprintf(stderr, "%s run --scenario %s failed\n", bin, scenario);
        return -1;
    }
    *wall = median(w, reps); /* sorts w */
    *wall_min = w[0];
    *cpu = median(c, reps);
    return 0;
}

/* ---- line errors ---- */

typedef struct {
    double worst;
    int signal;
    double freq;
} line_err;

static int verbose;

/* The labelled peaks of a spectrum object of the API (api/api.h: API_SPECTRUM_PEAKS,
 * API_PEAK_MIN_REL): the spectral lines a user reads. */
enum { LINE_PEAKS = 20 };
#define LINE_MIN_REL 1e-3

static line_err compare(const dt_job *job, const dt_result *ref, const dt_result *got) {
    line_err le = {0, -1, 0};
    dt_kinematics kin;
    dt_kinematics_of(&job->params, &kin);
    const size_t n = ref->n, nb = dt_spectrum_bins(n);
    const double df = ref->fs / (double)n;
    dt_peak pk[LINE_PEAKS];
    dt_spectrum_plan *p = dt_spectrum_plan_new(n);
    double *a = malloc(nb * sizeof *a), *b = malloc(nb * sizeof *b);
    for (int s = 0; s < DT_NSIGNALS; s++) {
        dt_spectrum_exec(p, dt_result_signal(ref, s), DT_WIN_HANN, a);
        dt_spectrum_exec(p, dt_result_signal(got, s), DT_WIN_HANN, b);
        double sw = 0, sf = 0;
        const size_t np =
            dt_spectrum_peaks(a, nb, df, 0, 0.5 * ref->fs, &kin, LINE_MIN_REL, pk, LINE_PEAKS);
        for (size_t i = 0; i < np; i++) {
            if (!pk[i].label[0]) continue; /* not a kinematic line */
            const double la = dt_spectrum_line(a, nb, df, pk[i].freq);
            const double e = fabs(dt_spectrum_line(b, nb, df, pk[i].freq) - la) / la;
            if (e > le.worst) le = (line_err){e, s, pk[i].freq};
            if (e > sw) sw = e, sf = pk[i].freq;
        }
        if (verbose)
            printf("    %-16s %10.4f %% @ %.1f Hz\n", dt_signal_table()[s].name, 100 * sw, sf);
    }
    free(a), free(b);
    dt_spectrum_plan_free(p);
    return le;
}

static double row(dt_scenario sc, const dt_job *job, const char *solver, double tol,
                  const outcome *o, const dt_result *ref) {
    line_err le = compare(job, ref, o->r);
    printf("%-8s %-11s %8.0e %8.3f %8.3f %10ld %10.4f %%  %s @ %.1f Hz\n", dt_scenario_name(sc),
           solver, tol, o->cpu, o->wall, o->steps, 100 * le.worst,
           le.signal >= 0 ? dt_signal_table()[le.signal].name : "-", le.freq);
    fflush(stdout);
    return le.worst;
}

/* The last table's row of a scenario. */
typedef struct {
    int have;
    double ours_cpu, ours_err, cv_tol, cv_cpu, cv_err, run_wall, run_cpu, run_wall_min;
    double aa1_cpu, aa1_err; /* the default job (anti_alias 1) */
} summary_row;

/* The median CPU of reps runs of job, the first given (c0). 0 or -1. */
static int median_cpu(const dt_job *job, int reps, double c0, double *out) {
    double c[64];
    c[0] = c0;
    for (int i = 1; i < reps; i++) {
        outcome oi;
        if (run_ours(job, &oi)) return -1;
        c[i] = oi.cpu;
        dt_result_free(oi.r);
    }
    *out = median(c, reps);
    return 0;
}

int main(int argc, char **argv) {
    double duration = 1.5, discard = 0.5;
    int only = -1, ntol = 0, ncv = 0, check_ref = 1, time_only = 0, reps = 5, whole = 1;
    const char *bin = DT_DRIVETRAIN_BIN;
    summary_row sum[DT_NSCENARIOS];
    memset(sum, 0, sizeof sum);
    double tols[8], cvtols[8];
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--quick"))
            duration = 0.3, discard = 0.1;
        else if (!strcmp(argv[i], "--verbose"))
            verbose = 1;
        else if (!strcmp(argv[i], "--no-ref-check"))
            check_ref = 0;
        else if (!strcmp(argv[i], "--time-only"))
            time_only = 1;
        else if (!strcmp(argv[i], "--scenario") && i + 1 < argc)
            only = dt_scenario_parse(argv[++i]);
        else if (!strcmp(argv[i], "--tol") && i + 1 < argc && ntol < 8)
            tols[ntol++] = atof(argv[++i]);
        else if (!strcmp(argv[i], "--cvode-tol") && i + 1 < argc && ncv < 8)
            cvtols[ncv++] = atof(argv[++i]);
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc)
            reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--run") && i + 1 < argc)
            bin = argv[++i];
        else if (!strcmp(argv[i], "--no-run"))
            whole = 0;
        else {
            fprintf(stderr, "usage: solver_bench [--quick] [--scenario NAME] [--tol T]... "
                            "[--cvode-tol T]... [--verbose] [--no-ref-check] [--time-only] "
                            "[--reps N] [--run PATH | --no-run]\n");
            return 2;
        }
    }
    if (reps < 1 || reps > 64) {
        fprintf(stderr, "solver_bench: --reps must be 1..64\n");
        return 2;
    }
    if (ncv == 0) cvtols[ncv++] = 1e-7, cvtols[ncv++] = 1e-8, cvtols[ncv++] = 1e-9;
    if (cvtols[0] == 0) ncv = 0; /* --cvode-tol 0: no CVODE runs */
    printf("%-8s %-11s %8s %8s %8s %10s %12s  %s\n", "scenario", "solver", "tol", "cpu s", "wall s",
           "steps", "worst line", "where");
    for (int sc = 0; sc < DT_NSCENARIOS; sc++) {
        if (only >= 0 && sc != only) continue;
        dt_job job;
        dt_job_default(&job);
        dt_params_scenario(&job.params, (dt_scenario)sc);
        job.output.duration = duration;
        job.output.discard = discard;
        /* point-sampled, as the CVODE peer records: the solvers' accuracy on the same record
         * (the measurement chain of DIAGNOSTICS.md 8 is the whole runs' default below) */
        job.output.anti_alias = 0;
        const double def_tol = job.solver.rtol;
        outcome ref = {0}, ref9, o;
        dt_job rj = job;
        rj.solver.rtol = rj.solver.atol = 1e-10;
        /* the default job, band-limited: its own row and columns, judged the same way */
        dt_job job1 = job;
        job1.output.anti_alias = 1;
        if (time_only) { /* no reference, no comparison: for instruction counts */
            if (run_ours(&job, &o)) return 1;
            printf("%-8s %-11s %8.0e %8.3f %8.3f %10ld\n", dt_scenario_name(sc), "default", def_tol,
                   o.cpu, o.wall, o.steps);
            dt_result_free(o.r);
            if (run_ours(&job1, &o)) return 1;
            printf("%-8s %-11s %8.0e %8.3f %8.3f %10ld\n", dt_scenario_name(sc), "default-aa1",
                   def_tol, o.cpu, o.wall, o.steps);
            dt_result_free(o.r);
            for (int i = 0; i < ncv; i++) {
                if (run_cvode(&job, cvtols[i], cvtols[i], &o)) return 1;
                printf("%-8s %-11s %8.0e %8.3f %8.3f %10ld\n", dt_scenario_name(sc), "cvode-bdf",
                       cvtols[i], o.cpu, o.wall, o.steps);
                dt_result_free(o.r);
            }
            continue;
        }
        if (run_ours(&rj, &ref)) return 1;
        rj.solver.rtol = rj.solver.atol = 1e-9;
        ref9.r = NULL;
        if (check_ref && run_ours(&rj, &ref9)) return 1;
        if (ref9.r)
            row((dt_scenario)sc, &job, "reference", 1e-10, &ref,
                ref9.r); /* its line difference from 1e-9 */
        dt_result_free(ref9.r);
        if (run_ours(&job, &o)) return 1;
        summary_row *sr = &sum[sc];
        sr->ours_err = row((dt_scenario)sc, &job, "default", def_tol, &o, ref.r);
        dt_result_free(o.r);
        if (median_cpu(&job, reps, o.cpu, &sr->ours_cpu)) return 1;
        { /* the default job, band-limited, judged by the reference run the same way */
            outcome ref1;
            dt_job rj1 = job1;
            rj1.solver.rtol = rj1.solver.atol = 1e-10;
            if (run_ours(&rj1, &ref1) || run_ours(&job1, &o)) return 1;
            sr->aa1_err = row((dt_scenario)sc, &job, "default-aa1", def_tol, &o, ref1.r);
            dt_result_free(ref1.r);
            dt_result_free(o.r);
            if (median_cpu(&job1, reps, o.cpu, &sr->aa1_cpu)) return 1;
        }
        for (int i = 0; i < ntol; i++) {
            dt_job tj = job;
            tj.solver.rtol = tj.solver.atol = tols[i];
            if (run_ours(&tj, &o)) return 1;
            row((dt_scenario)sc, &job, "rosenbrock", tols[i], &o, ref.r);
            dt_result_free(o.r);
        }
        for (int i = 0; i < ncv; i++) {
            if (run_cvode(&job, cvtols[i], cvtols[i], &o)) return 1;
            const double e = row((dt_scenario)sc, &job, "cvode-bdf", cvtols[i], &o, ref.r);
            dt_result_free(o.r);
            if (!sr->have && e <= 1e-3) { /* the loosest tolerance at equal accuracy */
                double c[64];
                c[0] = o.cpu;
                for (int k = 1; k < reps; k++) {
                    outcome ok;
                    if (run_cvode(&job, cvtols[i], cvtols[i], &ok)) return 1;
                    c[k] = ok.cpu;
                    dt_result_free(ok.r);
                }
                sr->have = 1;
                sr->cv_tol = cvtols[i];
                sr->cv_cpu = median(c, reps);
                sr->cv_err = e;
            }
        }
        dt_result_free(ref.r);
        if (whole && duration == 1.5 &&
            whole_runs(bin, dt_scenario_name((dt_scenario)sc), reps, &sr->run_wall,
                       &sr->run_wall_min, &sr->run_cpu))
            return 1;
    }
    if (!time_only) {
        printf("\nAt equal accuracy (CVODE at its loosest tolerance above with every line within "
               "0.1 %%), medians of %d:\n",
               reps);
        printf("%-8s %9s %9s %9s %8s %8s %9s %8s %8s %9s %9s %9s %9s %9s\n", "scenario",
               "cvode tol", "cvode s", "ours s", "sim x", "worst %", "aa1 s", "aa1 x", "aa1 %",
               "run wall", "run cpu", "x wall", "x cpu", "x wallmin");
        for (int sc = 0; sc < DT_NSCENARIOS; sc++) {
            const summary_row *r = &sum[sc];
            if (only >= 0 && sc != only) continue;
            if (!r->have) {
                printf("%-8s   (no CVODE tolerance reached 0.1 %%: add a tighter --cvode-tol)\n",
                       dt_scenario_name((dt_scenario)sc));
                continue;
            }
            printf("%-8s %9.0e %9.3f %9.3f %7.1fx %8.4f %9.3f %7.1fx %8.4f",
                   dt_scenario_name((dt_scenario)sc), r->cv_tol, r->cv_cpu, r->ours_cpu,
                   r->cv_cpu / r->ours_cpu, 100 * r->ours_err, r->aa1_cpu, r->cv_cpu / r->aa1_cpu,
                   100 * r->aa1_err);
            if (r->run_wall > 0)
                printf(" %9.3f %9.3f %8.1fx %8.1fx %8.1fx\n", r->run_wall, r->run_cpu,
                       r->cv_cpu / r->run_wall, r->cv_cpu / r->run_cpu,
                       r->cv_cpu / r->run_wall_min);
            else
                printf("  (no whole run)\n");
        }
        printf("cvode s, ours s: CPU seconds of the simulation alone (records sampled at the "
               "points, anti_alias 0, as CVODE's);\naa1 s, aa1 x, aa1 %%: the default job "
               "(anti_alias 1, band-limited): its simulation's CPU, CVODE's over it, its worst "
               "line\nagainst the reference run with anti_alias 1; run wall / run cpu: the "
               "whole drivetrain run (default job,\na new process writing all its files), wall "
               "and CPU (all threads); x: CVODE's simulation over each;\nx wallmin: over the "
               "least wall time of the runs (the least disturbed on a shared machine).\n");
    }
    return 0;
}
