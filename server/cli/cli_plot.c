/* drivetrain plot DIR SIGNAL --out FILE.png [--kind ...] [--compare DIR2] [plot options]:
 * the PNG that GET /v1/jobs/{id}/plots/SIGNAL.png serves, from `drivetrain run` folders.
 *
 * A run folder holds the same float32 values the server stores, as shortest round-trip text:
 * signals/NAME.csv (the record) and spectra/NAME.json (the Hann linear amplitudes). They are
 * read back with strtof, which gives the stored floats bit for bit, and go through the same
 * builder (plots.c) and renderer, so the file equals the server's PNG of the same job.
 * job.json gives the request (parameters: kinematics, healthy or defective; label), the
 * record's t0, sample rate and length. The PNG is written to FILE.tmp-* and renamed. */
#include "cli_common.h"
#include "commands.h"
#include "plots.h"
#include "plots_diag.h"
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

static const char *PROG = "drivetrain plot";

static void usage(FILE *f) {
    fprintf(f,
            "usage: drivetrain plot DIR SIGNAL --out FILE.png [--kind time|spectrum]\n"
            "       (--kind tsa|envelope|order: see drivetrain plot DIR SIGNAL --out F --kind tsa)\n"
            "           [--compare DIR2] [--from S] [--to S] [--fmin HZ] [--fmax HZ]\n"
            "           [--scale linear|db] [--width PX] [--height PX]\n"
            "\n"
            "Renders SIGNAL of the run folder DIR (written by drivetrain run) as a PNG, the\n"
            "same image GET /v1/jobs/{id}/plots/SIGNAL.png serves for that job. --kind time\n"
            "(default) plots the record against seconds, --kind spectrum its Hann amplitude\n"
            "spectrum against Hz with the kinematic lines marked (default 0 .. min(Nyquist,\n"
            "5 fm)). --compare DIR2 overlays a second run (healthy blue, defective red).\n"
            "Width 200..4000, height 150..3000 pixels (default 1200 x 600).\n"
            "Exit status: 0 done, 1 failure, 2 bad usage or input.\n");
}

/* One run folder, loaded for a plot. */
typedef struct {
    api_request req;
    char id[64];
    long long n;
    double t0, fs;
    float *data;
    size_t ndata;
} run_dir;

static double num_member(const cJSON *o, const char *name) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

/* job.json: id, request, record shape. 0 or 2 (message printed). */
static int load_job(const char *dir, run_dir *rd) {
    char path[4200];
    snprintf(path, sizeof path, "%s/job.json", dir);
    size_t len;
    char *text = cli_read_file(PROG, path, &len);
    if (!text) return 2;
    cJSON *j = api_json_parse(text, len, NULL);
    free(text);
    const cJSON *input = j ? cJSON_GetObjectItemCaseSensitive(j, "input") : NULL;
    const cJSON *sum = j ? cJSON_GetObjectItemCaseSensitive(j, "summary") : NULL;
    const cJSON *id = j ? cJSON_GetObjectItemCaseSensitive(j, "id") : NULL;
    char *itext = cJSON_IsObject(input) ? cJSON_PrintUnformatted(input) : NULL;
    api_errors *errs = malloc(sizeof *errs);
    int ok = itext && errs && cJSON_IsObject(sum) &&
             api_request_parse(itext, strlen(itext), &rd->req, errs) == 0;
    free(itext);
    free(errs);
    if (ok) {
        snprintf(rd->id, sizeof rd->id, "%s", cJSON_IsString(id) ? id->valuestring : "");
        double n = num_member(sum, "samples");
        rd->fs = num_member(sum, "sample_rate");
        rd->t0 = num_member(sum, "t0");
        ok = n >= 1 && n <= 1e9 && n == floor(n) && rd->fs > 0 && isfinite(rd->t0);
        rd->n = ok ? (long long)n : 0;
    }
    cJSON_Delete(j);
    if (!ok) {
        fprintf(stderr, "%s: %s is not the job.json of a drivetrain run folder\n", PROG, path);
        return 2;
    }
    return 0;
}

/* A comma-separated list of numbers from p, as floats (strtof: the float the text was
 * written from). Stores up to cap in out, counts all in *n; returns where it stopped. */
static const char *scan_floats(const char *p, float *out, size_t cap, size_t *n) {
    *n = 0;
    for (;;) {
        while (*p == ' ' || *p == '\n' || *p == '\r' || *p == '\t') p++;
        char *end;
        float v = strtof(p, &end);
        if (end == p) return p;
        if (*n < cap) out[*n] = v;
        (*n)++;
        p = end;
        while (*p == ' ') p++;
        if (*p != ',') return p;
        p++;
    }
}

/* The record of signal name (signals/NAME.csv, "t,NAME" then n rows "t,value"). 0 or 2. */
static int load_signal(const char *dir, const char *name, run_dir *rd) {
    char path[4200];
    snprintf(path, sizeof path, "%s/signals/%s.csv", dir, name);
    size_t len;
    char *text = cli_read_file(PROG, path, &len);
    if (!text) return 2;
    size_t n = (size_t)rd->n, k = 0;
    rd->data = malloc(n * sizeof *rd->data);
    const char *p = strchr(text, '\n');
    while (rd->data && p && *++p && k < n) {
        const char *comma = strchr(p, ',');
        char *end;
        if (!comma) break;
        rd->data[k] = strtof(comma + 1, &end);
        if (end == comma + 1 || (*end != '\n' && *end)) break;
        k++;
        p = *end ? end : NULL;
    }
    free(text);
    if (!rd->data || k != n) {
        fprintf(stderr, "%s: %s: expected %lld samples, read %zu\n", PROG, path, rd->n, k);
        return 2;
    }
    rd->ndata = n;
    return 0;
}

/* The Hann linear amplitudes of signal name ("amplitude":[...] of spectra/NAME.json). */
static int load_spectrum(const char *dir, const char *name, run_dir *rd) {
    char path[4200];
    snprintf(path, sizeof path, "%s/spectra/%s.json", dir, name);
    size_t len;
    char *text = cli_read_file(PROG, path, &len);
    if (!text) return 2;
    size_t nb = dt_spectrum_bins((size_t)rd->n), got = 0;
    rd->data = malloc(nb * sizeof *rd->data);
    const char *a = strstr(text, "\"amplitude\":[");
    const char *end = a && rd->data ? scan_floats(a + 13, rd->data, nb, &got) : NULL;
    int ok = end && *end == ']' && got == nb;
    free(text);
    if (!ok) {
        fprintf(stderr, "%s: %s: expected an amplitude array of %zu bins\n", PROG, path, nb);
        return 2;
    }
    rd->ndata = nb;
    return 0;
}

static int load_run(const char *dir, const char *name, render_kind kind, run_dir *rd,
                    srv_plot_job *pj) {
    int st = load_job(dir, rd);
    if (!st) st = kind == RENDER_KIND_SPECTRUM ? load_spectrum(dir, name, rd)
                                               : load_signal(dir, name, rd);
    if (st) return st;
    srv_plot_job_set(pj, rd->id, &rd->req, (size_t)rd->n, rd->t0, rd->fs, kind, rd->data);
    return 0;
}

static int write_png(const char *out, const unsigned char *png, size_t len) {
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp-%ld", out, (long)getpid());
    FILE *f = fopen(tmp, "wb");
    int ok = f && fwrite(png, 1, len, f) == len;
    if (f && fclose(f)) ok = 0;
    if (ok && rename(tmp, out)) ok = 0;
    if (!ok) {
        fprintf(stderr, "%s: cannot write %s: %s\n", PROG, out, strerror(errno));
        unlink(tmp);
        return 1;
    }
    return 0;
}

int cmd_plot(int argc, char **argv) {
    for (int i = 1; i + 1 < argc; i++) /* the diagnostics kinds: cli_diagnose.c */
        if (!strcmp(argv[i], "--kind") && srv_dplot_kind_parse(argv[i + 1]) >= 0)
            return cmd_plot_diag(argc, argv);
    const char *dir = NULL, *name = NULL, *out = NULL, *cmp = NULL;
    srv_plot_opts o;
    srv_plot_opts_default(&o);
    char err[300];
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if (a[0] == '-' && a[1] == '-') {
            if (i + 1 >= argc) {
                fprintf(stderr, "%s: %s needs a value\n", PROG, a);
                return 2;
            }
            const char *v = argv[++i];
            if (!strcmp(a, "--out")) out = v;
            else if (!strcmp(a, "--compare")) cmp = v;
            else if (srv_plot_opt_set(&o, a + 2, v, err, sizeof err)) {
                fprintf(stderr, "%s: %s\n", PROG, err);
                usage(stderr);
                return 2;
            }
        } else if (!dir) {
            dir = a;
        } else if (!name) {
            name = a;
        } else {
            usage(stderr);
            return 2;
        }
    }
    if (!dir || !name || !out) {
        usage(stderr);
        return 2;
    }
    const char *bad;
    if (srv_plot_opts_check(&o, &bad, err, sizeof err)) {
        fprintf(stderr, "%s: --%s: %s\n", PROG, bad, err);
        return 2;
    }
    int sig = dt_signal_find(name);
    if (sig < 0) {
        fprintf(stderr, "%s: no signal named '%s' (drivetrain run --help lists them)\n", PROG,
                name);
        return 2;
    }
    run_dir *rd = calloc(2, sizeof *rd);
    if (!rd) return 1;
    srv_plot_job pj[2];
    int nj = cmp ? 2 : 1;
    int st = load_run(dir, name, o.kind, &rd[0], &pj[0]);
    if (!st && cmp) st = load_run(cmp, name, o.kind, &rd[1], &pj[1]);
    srv_plot plot = {0};
    int built = st ? 0 : srv_plot_build(&plot, &o, sig, pj, nj, err, sizeof err);
    if (built) {
        fprintf(stderr, "%s: %s\n", PROG, err);
        st = built == -2 ? 1 : 2;
    }
    if (!st) {
        unsigned char *png = NULL;
        size_t len = 0;
        render_status rs = render_plot(&plot.spec, &png, &len, err, sizeof err);
        if (rs != RENDER_OK) {
            fprintf(stderr, "%s: rendering failed: %s: %s\n", PROG, render_strerror(rs), err);
            st = 1;
        } else {
            st = write_png(out, png, len);
        }
        render_free(png);
    }
    srv_plot_free(&plot);
    render_shutdown();
    for (int i = 0; i < 2; i++) free(rd[i].data);
    free(rd);
#if defined(__SANITIZE_ADDRESS__)
    /* Under ASan: check for leaks now, before libOSMesa's atexit teardown makes Mesa's own
     * state unreachable (see tests/lsan.supp). */
    __lsan_do_leak_check();
#endif
    return st;
}
