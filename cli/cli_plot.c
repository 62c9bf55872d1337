/* drivetrain plot DIR SIGNAL --out FILE.png|- [--kind ...] [--compare DIR2] [plot options]:
 * the PNG that GET /v1/jobs/{id}/plots/SIGNAL.png serves, from `drivetrain run` folders.
 *
 * A run folder holds the same float32 values the server stores, as shortest round-trip text:
 * signals/NAME.csv (the record) and spectra/NAME.json (the Hann linear amplitudes). They are
 * read back with real parsers (the CSV by rows and fields, CRLF or LF, fields optionally
 * quoted; the JSON validated whole by cJSON, then walked for its "amplitude" member, whose
 * number texts go through strtof: the stored floats bit for bit, whatever the spacing), and
 * go through the same builder (plots.c) and renderer, so the file equals the server's PNG of
 * the same job. job.json gives the request (parameters: kinematics, healthy or defective;
 * label), the record's t0, sample rate and length; it is read as run reads a job
 * (cli_load_request's path: api_request_parse_opts, a job object standing for its input).
 *
 * --out is looked at before anything is loaded or rendered, and written as follows:
 *   "-"                                 standard output (refused when it is a terminal);
 *   a new name                          a temporary .drivetrain-plot-XXXXXX (O_EXCL,
 *                                       O_NOFOLLOW) in its folder, renamed to it without
 *                                       replacing anything (RENAME_NOREPLACE);
 *   a plain file (one link, its folder  the same temporary with the file's mode (and owner,
 *   writable)                           when it can be given) renamed over it: all or nothing;
 *   another file: a symbolic link to a  written in place (O_TRUNC for a file), never renamed
 *   file or device, a hard-linked file, over, so the link, the device, the other names stay;
 *   a device, a FIFO
 *   a folder, a dangling link, a socket refused (exit 2), untouched.
 * SIGINT/SIGTERM/SIGHUP are held while the file is written and let through once the
 * temporary is renamed or removed. */
#define _GNU_SOURCE /* renameat2 */
#include "cli_common.h"
#include "commands.h"
#include "plots.h"
#include "rundir.h"
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

static const char *PROG = "drivetrain plot";

static void usage(FILE *f) {
    fprintf(f, "usage: drivetrain plot DIR SIGNAL --out FILE.png|- [--kind KIND] [--compare DIR2]\n"
               "           [the options of KIND]\n"
               "\n"
               "Renders SIGNAL of the run folder DIR (written by drivetrain run) as a PNG, the\n"
               "same image GET /v1/jobs/{id}/plots/SIGNAL.png serves for that job. --compare DIR2\n"
               "overlays a second run (healthy blue, defective red). The kinds (default time)\n"
               "and the options each draws by:\n");
    for (int k = 0; k < SRV_PLOT_NKINDS; k++) {
        const srv_plot_kind_info *ki = &srv_plot_kinds[k];
        fprintf(f, "  %-9s %s\n           ", ki->name, ki->help);
        int col = 11;
        for (const char *const *o = ki->uses; *o; o++) {
            char one[80];
            int w = snprintf(one, sizeof one, " [--%s %s]", *o, srv_plot_opt_value(*o));
            if (col + w > 88) {
                fputs("\n           ", f);
                col = 11;
            }
            fputs(one, f);
            col += w;
        }
        fputc('\n', f);
    }
    fprintf(f, "Width 200..4000, height 150..3000 pixels (default 1200 x 600).\n"
               "--out - writes standard output; an existing file is replaced whole, a symbolic\n"
               "link, hard-linked file or device is written in place; a folder is refused.\n"
               "Options: -o FILE = --out FILE; --name=VALUE = --name VALUE.\n"
               "Exit status: 0 done, 1 failure, 2 bad usage or input.\n"
               "Signals by sensor class:\n");
    cli_print_signals(f);
}

/* One run folder, loaded for a plot. */
typedef struct {
    jp_rundir_job run;        /* job.json */
    char what[PATH_MAX + 16]; /* "run folder DIR", for messages */
    float *data;              /* what the kind reads */
    float *tsa;               /* data tsa: DT_NSIGNALS * points, signal-major */
    size_t ndata, points;
} run_dir;

/* job.json: id, request, record shape. 0 or 2 (message printed). */
static int load_job(const char *dir, run_dir *rd) {
    char path[PATH_MAX + 16];
    snprintf(path, sizeof path, "%s/job.json", dir);
    struct stat st;
    if (stat(dir, &st) || !S_ISDIR(st.st_mode)) {
        fprintf(stderr, "%s: %s: %s\n", PROG, dir,
                errno && !S_ISDIR(st.st_mode) ? strerror(errno) : "not a folder");
        return 2;
    }
    size_t len;
    char *text = cli_read_run_file(PROG, path, CLI_MAX_JOB, &len);
    if (!text) return 2;
    api_errors *errs = malloc(sizeof *errs);
    if (errs) errs->status = 0;
    int ok = errs && jp_rundir_parse_job(text, len, "", &rd->run, errs) == 0;
    free(text);
    if (!ok && errs && errs->status) cli_print_errors(PROG, errs);
    free(errs);
    if (!ok) {
        fprintf(stderr,
                "%s: %s is not the job.json of a drivetrain run folder (its input, "
                "summary.samples, sample_rate and t0 are needed)\n",
                PROG, path);
        return 2;
    }
    return 0;
}

/* The Hann linear amplitudes of signal name (the top-level "amplitude" array of
 * spectra/NAME.json). 0 or 2. */
static int load_spectrum(const char *dir, const char *name, run_dir *rd) {
    char path[PATH_MAX + 120];
    snprintf(path, sizeof path, "%s/spectra/%s.json", dir, name);
    size_t len;
    char *text = cli_read_run_file(PROG, path, 0, &len);
    if (!text) return 2;
    size_t nb = dt_spectrum_bins((size_t)rd->run.n), got = 0;
    rd->data = malloc(nb * sizeof *rd->data);
    int ok = rd->data && jp_rundir_parse_spectrum(text, len, rd->data, nb, &got) == 0;
    free(text);
    if (!ok || got != nb) {
        fprintf(stderr, "%s: %s: expected a JSON object with an amplitude array of %zu bins\n",
                PROG, path, nb);
        return 2;
    }
    rd->ndata = nb;
    return 0;
}

/* DIR/tsa/SHAFT.csv. 0 or 2 (message printed). */
static int load_tsa(const char *dir, int shaft, run_dir *rd) {
    char err[PATH_MAX + 300];
    int rc = jp_rundir_read_tsa(dir, shaft, &rd->tsa, &rd->points, err, sizeof err);
    if (rc < 0)
        fprintf(stderr, "%s: %s\n", PROG, err);
    else if (rc > 0)
        fprintf(stderr,
                "%s: %s has no tsa/%s.csv: its record holds fewer than two turns of the "
                "%s\n",
                PROG, dir, dt_shaft_name(shaft), dt_shaft_name(shaft));
    return rc ? 2 : 0;
}

/* job.json and what the kind of o reads, into pj. 0, 1 out of memory or 2 (message printed). */
static int load_run(const char *dir, const char *name, int sig, const srv_plot_opts *o, run_dir *rd,
                    srv_plot_job *pj) {
    const srv_plot_data data = srv_plot_kinds[o->kind].data;
    int st = load_job(dir, rd);
    if (st) return st;
    if (data == SRV_PLOT_DATA_SPECTRUM) {
        st = load_spectrum(dir, name, rd);
    } else if (data == SRV_PLOT_DATA_TSA) {
        st = load_tsa(dir, o->shaft, rd);
    } else {
        rd->data = cli_read_record(PROG, dir, name, (size_t)rd->run.n, &st);
        rd->ndata = (size_t)rd->run.n;
    }
    if (st) return st;
    srv_plot_job_set(pj, rd->run.id, &rd->run.req, o, (size_t)rd->run.n, rd->run.t0, rd->run.fs);
    if (data == SRV_PLOT_DATA_SPECTRUM) {
        pj->amp = rd->data;
    } else if (data == SRV_PLOT_DATA_TSA) {
        pj->tsa = rd->tsa + (size_t)sig * rd->points;
        pj->points = rd->points;
        pj->revolutions = rd->run.revolutions[o->shaft];
    } else {
        pj->signal = rd->data;
    }
    snprintf(rd->what, sizeof rd->what, "run folder %s", dir);
    pj->what = rd->what;
    return 0;
}

/* The kind asked for: the last --kind K or --kind=K (default time; a bad name is left to the
 * option parser, which names it). */
static srv_plot_kind find_kind(int argc, char **argv) {
    srv_plot_kind kind = SRV_PLOT_TIME;
    for (int i = 1; i < argc; i++) {
        const char *k = !strcmp(argv[i], "--kind") && i + 1 < argc ? argv[++i]
                        : !strncmp(argv[i], "--kind=", 7)          ? argv[i] + 7
                                                                   : NULL;
        int v = k ? srv_plot_kind_parse(k) : -1;
        if (v >= 0) kind = (srv_plot_kind)v;
    }
    return kind;
}

int cmd_plot(int argc, char **argv) {
    const char *dir = NULL, *name = NULL, *out = NULL, *cmp = NULL;
    srv_plot_opts o;
    srv_plot_opts_default(&o);
    const srv_plot_kind kind = find_kind(argc, argv);
    char err[300];
    for (int i = 1, r; i < argc; i++) {
        const char *a = argv[i], *v;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        if ((r = cli_opt(argc, argv, &i, PROG, "out", "-o", &out)) ||
            (r = cli_opt(argc, argv, &i, PROG, "compare", NULL, &cmp))) {
            if (r < 0) return 2;
            continue;
        }
        int known = 0;
        for (const char *const *n = srv_plot_opt_names; *n && !known; n++) {
            if ((r = cli_opt(argc, argv, &i, PROG, *n, NULL, &v)) < 0) return 2;
            if (r && !srv_plot_kind_takes(kind, *n)) {
                fprintf(stderr, "%s: --%s does not apply to --kind %s (it draws by", PROG, *n,
                        srv_plot_kinds[kind].name);
                for (const char *const *u = srv_plot_kinds[kind].uses; *u; u++)
                    fprintf(stderr, "%s --%s", u == srv_plot_kinds[kind].uses ? "" : ",", *u);
                fprintf(stderr, ")\n");
                return 2;
            }
            if (r && srv_plot_opt_set(&o, *n, v, err, sizeof err)) {
                fprintf(stderr, "%s: %s\n", PROG, err);
                return 2;
            }
            known = r;
        }
        if (known) continue;
        if (a[0] == '-' && a[1]) {
            fprintf(stderr, "%s: unknown option %s\n", PROG, a);
            usage(stderr);
            return 2;
        } else if (!dir) {
            dir = a;
        } else if (!name) {
            name = a;
        } else {
            fprintf(stderr, "%s: unexpected argument '%s'\n", PROG, a);
            usage(stderr);
            return 2;
        }
    }
    if (!dir || !name || !out) {
        fprintf(stderr, "%s: %s\n", PROG,
                !dir    ? "DIR, SIGNAL and --out FILE are needed"
                : !name ? "SIGNAL and --out FILE are needed"
                        : "--out FILE (or -) is needed");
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
        fprintf(stderr, "%s: no signal named '%s' (drivetrain plot --help lists them)\n", PROG,
                name);
        return 2;
    }
    cli_png_target pp;
    if (cli_png_plan(PROG, out, &pp)) return 2;
    run_dir *rd = calloc(2, sizeof *rd);
    if (!rd) return 1;
    srv_plot_job pj[2];
    int nj = cmp ? 2 : 1;
    int st = load_run(dir, name, sig, &o, &rd[0], &pj[0]);
    if (!st && cmp) st = load_run(cmp, name, sig, &o, &rd[1], &pj[1]);
    srv_plot plot = {0};
    int built = st ? 0 : srv_plot_build(&plot, &o, sig, pj, nj, err, sizeof err);
    if (built) {
        fprintf(stderr, "%s: %s\n", PROG, err);
        st = built == -2 ? 1 : 2;
    }
    if (!st) st = cli_png_render(PROG, out, &pp, &plot.spec);
    srv_plot_free(&plot);
    render_shutdown();
    for (int i = 0; i < 2; i++) {
        jp_rundir_job_clear(&rd[i].run);
        free(rd[i].data);
        free(rd[i].tsa);
    }
    free(rd);
#if defined(__SANITIZE_ADDRESS__)
    /* Under ASan: check for leaks now, before libOSMesa's atexit teardown makes Mesa's own
     * state unreachable (see tests/lsan.supp). */
    __lsan_do_leak_check();
#endif
    return st;
}
