#define _GNU_SOURCE /* mkdtemp */
/* Write-phase benchmark (issue 15): what `drivetrain run` spends after the simulation.
 *
 * 1. api_fmt_float beside the formatter it replaced (bench/fmt_old.h, kept verbatim): ns per
 *    value on the values a run writes (the healthy job's 51 Hann spectra and its record) and
 *    on random bit patterns, every text compared byte for byte. --exhaustive compares all
 *    2^32 floats (about two minutes).
 * 2. `drivetrain run --scenario S` for the four scenarios, --reps times (default 7): its own
 *    "write" figures (the write phase, from the simulation's end to the folder in place: wall
 *    and the CPU of its two threads) and the process's wall time, medians; with --baseline BIN
 *    the same for another build, runs interleaved so both see the same load.
 * Usage: write_bench [--exhaustive] [--reps N] [--baseline BIN] [--no-runs] */
#include "api.h"
#include "dt_sim.h"
#include "dt_spectrum.h"
#include "fmt_old.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifndef DT_DRIVETRAIN_BIN
#define DT_DRIVETRAIN_BIN "drivetrain"
#endif

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef int (*fmt_fn)(char *, float);

/* best of 5 passes over v[n] into a reused 64 KiB buffer (as the writers' buffers are) */
static double ns_per_value(fmt_fn f, const float *v, size_t n) {
    enum { CHUNK = 1024 };
    static char out[CHUNK * (API_FMT_BUF + 2)];
    double best = 1e9;
    size_t sink = 0;
    for (int rep = 0; rep < 5; rep++) {
        const double t0 = now_s();
        size_t o = 0;
        for (size_t i = 0; i < n; i++) {
            if (i % CHUNK == 0) sink += o, o = 0;
            o += (size_t)f(out + o, v[i]);
            out[o++] = ',';
        }
        const double t = now_s() - t0;
        if (t < best) best = t;
    }
    if (sink == 1) puts("");
    return best / (double)n * 1e9;
}

static long compare(const float *v, size_t n) {
    long bad = 0;
    for (size_t i = 0; i < n; i++) {
        char a[API_FMT_BUF], b[API_FMT_BUF];
        const int la = old_fmt_float(a, v[i]), lb = api_fmt_float(b, v[i]);
        if (la != lb || strcmp(a, b)) {
            if (bad++ < 5) fprintf(stderr, "  %a: old \"%s\", new \"%s\"\n", (double)v[i], a, b);
        }
    }
    return bad;
}

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static uint64_t rng(void) {
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static int formatter_part(int exhaustive) {
    dt_job job;
    dt_job_default(&job);
    dt_result *r;
    char err[256];
    if (dt_simulate(&job, NULL, &r, err, sizeof err)) {
        fprintf(stderr, "write_bench: %s\n", err);
        return 1;
    }
    const size_t n = r->n, nb = dt_spectrum_bins(n);
    float *spec = malloc((size_t)DT_NSIGNALS * nb * sizeof *spec);
    float *rec = malloc((size_t)DT_NSIGNALS * n * sizeof *rec);
    double *amp = malloc(nb * sizeof *amp);
    enum { NRAND = 4000000 };
    float *rnd = malloc(NRAND * sizeof *rnd);
    dt_spectrum_plan *p = dt_spectrum_plan_new(n);
    if (!spec || !rec || !amp || !rnd || !p) return 1;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        const double *x = dt_result_signal(r, s);
        dt_spectrum_exec(p, x, DT_WIN_HANN, amp);
        for (size_t k = 0; k < nb; k++)
            spec[(size_t)s * nb + k] = (float)amp[k];
        for (size_t k = 0; k < n; k++)
            rec[(size_t)s * n + k] = (float)x[k];
    }
    size_t nr = 0;
    while (nr < NRAND) {
        const uint32_t u = (uint32_t)rng();
        if ((u & 0x7f800000u) == 0x7f800000u) continue;
        memcpy(&rnd[nr++], &u, sizeof u);
    }
    struct {
        const char *what;
        const float *v;
        size_t n;
    } sets[] = {{"spectra (healthy, 51 x Hann)", spec, (size_t)DT_NSIGNALS * nb},
                {"record (healthy, 51 signals)", rec, (size_t)DT_NSIGNALS * n},
                {"random bit patterns", rnd, nr}};
    printf(
        "== api_fmt_float, ns per value (best of 5), old = before issue 15's write-phase work\n");
    printf("%-30s %10s %8s %8s %7s %10s\n", "values", "count", "old ns", "new ns", "speedup",
           "differ");
    long bad = 0;
    for (size_t i = 0; i < sizeof sets / sizeof sets[0]; i++) {
        const long b = compare(sets[i].v, sets[i].n);
        const double to = ns_per_value(old_fmt_float, sets[i].v, sets[i].n);
        const double tn = ns_per_value(api_fmt_float, sets[i].v, sets[i].n);
        printf("%-30s %10zu %8.1f %8.1f %6.2fx %10ld\n", sets[i].what, sets[i].n, to, tn, to / tn,
               b);
        bad += b;
    }
    if (exhaustive) {
        const double t0 = now_s();
        long eb = 0;
        for (uint64_t u = 0; u <= 0xffffffffull; u++) {
            float f;
            const uint32_t w = (uint32_t)u;
            memcpy(&f, &w, sizeof f);
            char a[API_FMT_BUF], b[API_FMT_BUF];
            const int la = old_fmt_float(a, f), lb = api_fmt_float(b, f);
            if (la != lb || memcmp(a, b, (size_t)la + 1)) {
                if (eb++ < 5) fprintf(stderr, "  %08x: old \"%s\", new \"%s\"\n", w, a, b);
            }
        }
        printf("all 2^32 floats: %ld texts differ (%.0f s)\n", eb, now_s() - t0);
        bad += eb;
    }
    dt_spectrum_plan_free(p);
    free(spec), free(rec), free(amp), free(rnd);
    dt_result_free(r);
    return bad ? 1 : 0;
}

/* One `BIN run --scenario S --out dir` into a new folder (as bench/solver_bench times it: a
 * previous run there would be replaced, its removal timed too): its "write X s (CPU Y s)"
 * figures (Y NaN from a build that does not print it) and the wall time. */
static int one_run(const char *bin, const char *scen, const char *dir, double *wr, double *cpu,
                   double *wall) {
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd)) return -1;
    snprintf(cmd, sizeof cmd, "'%s' run --scenario %s --out '%s' 2>&1 >/dev/null", bin, scen, dir);
    const double t0 = now_s();
    FILE *f = popen(cmd, "r");
    if (!f) return -1;
    char line[1024];
    *wr = *cpu = NAN;
    while (fgets(line, sizeof line, f)) {
        const char *w = strstr(line, ", write "), *c = strstr(line, "(CPU ");
        if (w) *wr = strtod(w + 8, NULL);
        if (c) *cpu = strtod(c + 5, NULL);
    }
    const int st = pclose(f);
    *wall = now_s() - t0;
    return st == 0 && isfinite(*wr) ? 0 : -1;
}

static int cmp_d(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static int runs_part(const char *baseline, int reps) {
    char tmpl[] = "/tmp/write_bench-XXXXXX";
    if (!mkdtemp(tmpl)) return 1;
    char dir[64];
    snprintf(dir, sizeof dir, "%s/run", tmpl);
    const char *bins[2] = {DT_DRIVETRAIN_BIN, baseline};
    const int nb = baseline ? 2 : 1;
    printf("== drivetrain run --scenario S (all files), median of %d: the write phase (wall, and\n"
           "   CPU of its threads where the build prints it), the whole process's wall\n",
           reps);
    printf("%-8s %-9s %9s %9s %9s\n", "scenario", "build", "write ms", "CPU ms", "wall ms");
    static const char *const scen[] = {"healthy", "local", "profile", "both"};
    int rc = 0;
    for (int s = 0; s < 4; s++) {
        double w[2][64], c[2][64], t[2][64];
        for (int i = 0; i < reps && i < 64; i++)
            for (int b = 0; b < nb; b++)
                if (one_run(bins[b], scen[s], dir, &w[b][i], &c[b][i], &t[b][i])) {
                    fprintf(stderr, "write_bench: %s run --scenario %s failed\n", bins[b], scen[s]);
                    rc = 1;
                    w[b][i] = c[b][i] = t[b][i] = NAN;
                }
        for (int b = 0; b < nb; b++)
            printf("%-8s %-9s %9.1f %9.1f %9.1f\n", b ? "" : scen[s], b ? "baseline" : "this",
                   1e3 * median(w[b], reps), 1e3 * median(c[b], reps), 1e3 * median(t[b], reps));
    }
    char rm[128];
    snprintf(rm, sizeof rm, "rm -rf '%s'", tmpl);
    if (system(rm)) rc = 1;
    return rc;
}

int main(int argc, char **argv) {
    int exhaustive = 0, runs = 1, reps = 7;
    const char *baseline = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--exhaustive"))
            exhaustive = 1;
        else if (!strcmp(argv[i], "--no-runs"))
            runs = 0;
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc)
            reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--baseline") && i + 1 < argc)
            baseline = argv[++i];
        else if (!strcmp(argv[i], "--quick"))
            reps = 3; /* bench/run.sh's flag */
        else {
            fprintf(stderr, "usage: write_bench [--exhaustive] [--reps N] [--baseline BIN] "
                            "[--no-runs]\n");
            return 2;
        }
    }
    if (reps < 1 || reps > 64) reps = 7;
    int rc = formatter_part(exhaustive);
    if (runs && runs_part(baseline, reps)) rc = 1;
    return rc;
}
