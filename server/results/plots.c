/* plots: see plots.h. */
#include "plots.h"
#include "dt_sim.h"
#include "dt_spectrum.h"
#include "util.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const srv_plot_opt_names[] = {"kind", "from", "to",    "fmin",   "fmax",
                                          "scale", "width", "height", NULL};

void srv_plot_opts_default(srv_plot_opts *o) {
    memset(o, 0, sizeof *o);
    o->kind = RENDER_KIND_TIME;
    o->scale = RENDER_SCALE_LINEAR;
    o->width = RENDER_DEFAULT_WIDTH;
    o->height = RENDER_DEFAULT_HEIGHT;
}

static int set_number(const char *name, const char *v, double *out, int *has, char *err,
                      size_t errlen) {
    if (srv_parse_number(v, out)) {
        snprintf(err, errlen, "%s must be a finite decimal number, not '%.40s'", name, v);
        return -1;
    }
    *has = 1;
    return 0;
}

static int set_pixels(const char *name, const char *v, int lo, int hi, int *out, char *err,
                      size_t errlen) {
    long d;
    if (srv_parse_whole(v, lo, hi, &d)) {
        snprintf(err, errlen, "%s must be a whole number of pixels from %d to %d, not '%.40s'",
                 name, lo, hi, v);
        return -1;
    }
    *out = (int)d;
    return 0;
}

int srv_plot_opt_set(srv_plot_opts *o, const char *name, const char *v, char *err,
                     size_t errlen) {
    if (!strcmp(name, "kind")) {
        if (!strcmp(v, "time")) o->kind = RENDER_KIND_TIME;
        else if (!strcmp(v, "spectrum")) o->kind = RENDER_KIND_SPECTRUM;
        else {
            snprintf(err, errlen, "kind must be time or spectrum, not '%.40s'", v);
            return -1;
        }
        return 0;
    }
    if (!strcmp(name, "scale")) {
        if (!strcmp(v, "linear")) o->scale = RENDER_SCALE_LINEAR;
        else if (!strcmp(v, "db")) o->scale = RENDER_SCALE_DB;
        else {
            snprintf(err, errlen, "scale must be linear or db, not '%.40s'", v);
            return -1;
        }
        return 0;
    }
    if (!strcmp(name, "from")) return set_number(name, v, &o->from, &o->has_from, err, errlen);
    if (!strcmp(name, "to")) return set_number(name, v, &o->to, &o->has_to, err, errlen);
    if (!strcmp(name, "fmin")) return set_number(name, v, &o->fmin, &o->has_fmin, err, errlen);
    if (!strcmp(name, "fmax")) return set_number(name, v, &o->fmax, &o->has_fmax, err, errlen);
    if (!strcmp(name, "width"))
        return set_pixels(name, v, RENDER_WIDTH_MIN, RENDER_WIDTH_MAX, &o->width, err, errlen);
    if (!strcmp(name, "height"))
        return set_pixels(name, v, RENDER_HEIGHT_MIN, RENDER_HEIGHT_MAX, &o->height, err,
                          errlen);
    snprintf(err, errlen, "unknown plot option '%.40s'", name);
    return -1;
}

int srv_plot_opts_check(const srv_plot_opts *o, const char **bad, char *err, size_t errlen) {
    if (o->kind == RENDER_KIND_TIME && (o->has_fmin || o->has_fmax)) {
        *bad = o->has_fmin ? "fmin" : "fmax";
        snprintf(err, errlen, "%s applies to kind=spectrum; a time plot takes from and to "
                 "(seconds)", *bad);
        return -1;
    }
    if (o->kind == RENDER_KIND_SPECTRUM && (o->has_from || o->has_to)) {
        *bad = o->has_from ? "from" : "to";
        snprintf(err, errlen, "%s applies to kind=time; a spectrum plot takes fmin and fmax "
                 "(Hz)", *bad);
        return -1;
    }
    if (o->has_from && o->has_to && !(o->to > o->from)) {
        *bad = "to";
        snprintf(err, errlen, "to (%g s) must be after from (%g s)", o->to, o->from);
        return -1;
    }
    if (o->has_fmin && o->fmin < 0) {
        *bad = "fmin";
        snprintf(err, errlen, "fmin must be 0 Hz or more, not %g", o->fmin);
        return -1;
    }
    if (o->has_fmax && !(o->fmax > (o->has_fmin ? o->fmin : 0))) {
        *bad = "fmax";
        snprintf(err, errlen, "fmax (%g Hz) must be above fmin (%g Hz)", o->fmax,
                 o->has_fmin ? o->fmin : 0.0);
        return -1;
    }
    return 0;
}

void srv_plot_opts_key(const srv_plot_opts *o, char *buf, size_t len) {
    snprintf(buf, len, "k%d s%d f%d:%.17g t%d:%.17g a%d:%.17g b%d:%.17g %dx%d", (int)o->kind,
             (int)o->scale, o->has_from, o->has_from ? o->from : 0, o->has_to,
             o->has_to ? o->to : 0, o->has_fmin, o->has_fmin ? o->fmin : 0, o->has_fmax,
             o->has_fmax ? o->fmax : 0, o->width, o->height);
}

void srv_sample_range(double t0, double fs, size_t n, int has_from, double from, int has_to,
                      double to, size_t *k0, size_t *k1) {
    /* k from ceil((from-t0)*fs) to floor((to-t0)*fs), with a hair of slack for rounding. */
    *k0 = 0;
    *k1 = n;
    if (has_from) {
        double a = ceil((from - t0) * fs - 1e-6);
        *k0 = a <= 0 ? 0 : a >= (double)n ? n : (size_t)a;
    }
    if (has_to) {
        double b = floor((to - t0) * fs + 1e-6) + 1;
        *k1 = b <= 0 ? 0 : b >= (double)n ? n : (size_t)b;
    }
    if (*k1 < *k0) *k1 = *k0;
}

int srv_plot_defective(const dt_params *p) {
    return (p->defects.local_on && p->defects.local.depth > 0) ||
           (p->defects.profile_on && p->defects.profile.e12 > 0);
}

void srv_plot_job_set(srv_plot_job *pj, const char *id, const api_request *req, size_t n,
                      double t0, double fs, render_kind kind, const float *data) {
    memset(pj, 0, sizeof *pj);
    pj->id = id;
    pj->label = req->label[0] ? req->label : dt_scenario_name(req->scenario);
    pj->defective = srv_plot_defective(&req->job.params);
    pj->n = n;
    pj->t0 = t0;
    pj->fs = fs;
    pj->nbins = dt_spectrum_bins(n);
    pj->df = fs / (double)dt_fft_len(n);
    if (kind == RENDER_KIND_SPECTRUM) pj->amp = data;
    else pj->signal = data;
    dt_kinematics_of(&req->job.params, &pj->kin);
}

/* Kinematic markers in [x0, x1]: fp, fe, k*fm, and fm +- j*fp (j = 1..3) around each
 * harmonic when fp spans at least 14 pixels (otherwise their labels could only collide). */
static void add_markers(srv_plot *p, const dt_kinematics *k, double x0, double x1, int width) {
    size_t m = 0;
#define MARK(f, ...)                                                                        \
    do {                                                                                    \
        if ((f) >= x0 && (f) <= x1 && m < RENDER_MAX_MARKERS) {                             \
            snprintf(p->marker_text[m], sizeof p->marker_text[m], __VA_ARGS__);             \
            p->markers[m].x = (f);                                                          \
            p->markers[m].label = p->marker_text[m];                                        \
            m++;                                                                            \
        }                                                                                   \
    } while (0)
    if (!(k->fm > 0) || !(x1 > x0)) return;
    /* Harmonics first, so a marker cap drops sidebands, never a harmonic. */
    for (int h = 1; h * k->fm <= x1 && h <= 40; h++) {
        if (h == 1) MARK(k->fm, "fm");
        else MARK(h * k->fm, "%dfm", h);
    }
    MARK(k->fe, "fe");
    MARK(k->fp, "fp");
    double px_per_hz = 0.85 * width / (x1 - x0);
    if (k->fp * px_per_hz >= 14) {
        for (int h = 1; h * k->fm - k->fp <= x1 && h <= 40; h++)
            for (int j = 1; j <= 3; j++) {
                char hs[4] = "";
                if (h > 1) snprintf(hs, sizeof hs, "%d", h);
                char js[4] = "";
                if (j > 1) snprintf(js, sizeof js, "%d", j);
                MARK(h * k->fm - j * k->fp, "%sfm-%sfp", hs, js);
                MARK(h * k->fm + j * k->fp, "%sfm+%sfp", hs, js);
            }
    }
#undef MARK
    p->spec.markers = p->markers;
    p->spec.nmarkers = m;
}

int srv_plot_build(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                   int njobs, char *err, size_t errlen) {
    memset(p, 0, sizeof *p);
    if (signal < 0 || signal >= DT_NSIGNALS || njobs < 1 || njobs > 2) {
        snprintf(err, errlen, "bad plot request");
        return -1;
    }
    const dt_signal_info *info = &dt_signal_table()[signal];
    int spectrum = o->kind == RENDER_KIND_SPECTRUM;
    const char *unit = strcmp(info->unit, "-") ? info->unit : "";
    render_spec *s = &p->spec;
    s->kind = o->kind;
    s->scale = o->scale;
    s->width = o->width;
    s->height = o->height;

    /* The x range: asked for, or (spectra) 0 .. min(Nyquist, 5 fm) of the job asked for. */
    double x0 = 0, x1 = 0;
    if (spectrum) {
        double nyq = (double)(jobs[0].nbins ? jobs[0].nbins - 1 : 0) * jobs[0].df;
        x0 = o->has_fmin ? o->fmin : 0;
        double five = 5 * jobs[0].kin.fm;
        x1 = o->has_fmax ? o->fmax : (five > x0 && five < nyq) ? five : nyq;
        s->has_x_range = x1 > x0;
    } else if (o->has_from || o->has_to) {
        double lo = INFINITY, hi = -INFINITY;
        for (int i = 0; i < njobs; i++) {
            if (jobs[i].t0 < lo) lo = jobs[i].t0;
            double end = jobs[i].t0 + (double)(jobs[i].n ? jobs[i].n - 1 : 0) / jobs[i].fs;
            if (end > hi) hi = end;
        }
        x0 = o->has_from ? o->from : lo;
        x1 = o->has_to ? o->to : hi;
        s->has_x_range = x1 > x0;
    }
    if (s->has_x_range && !isfinite(x1 - x0)) { /* e.g. from=-1e308&to=1e308 */
        snprintf(err, errlen, "the range %g to %g %s is wider than a number can hold; ask for "
                 "a narrower one", x0, x1, spectrum ? "Hz" : "s");
        return -1;
    }
    s->x_from = x0;
    s->x_to = x1;

    for (int i = 0; i < njobs; i++) {
        const srv_plot_job *j = &jobs[i];
        size_t k0, k1;
        if (spectrum) {
            /* one bin beyond each edge so the line runs to the frame (the renderer clips) */
            double a = floor(x0 / j->df) - 1, b = ceil(x1 / j->df) + 2;
            k0 = a <= 0 ? 0 : a >= (double)j->nbins ? j->nbins : (size_t)a;
            k1 = b <= 0 ? 0 : b >= (double)j->nbins ? j->nbins : (size_t)b;
            if (k1 < k0) k1 = k0;
        } else {
            srv_sample_range(j->t0, j->fs, j->n, o->has_from, o->from, o->has_to, o->to, &k0,
                             &k1);
        }
        if (k1 <= k0) {
            snprintf(err, errlen, "%s%s has no %s between %g and %g %s", j->what ? "" : "job ",
                     j->what ? j->what : j->id ? j->id : "",
                     spectrum ? "spectrum bins" : "samples", x0, x1, spectrum ? "Hz" : "s");
            return -1;
        }
        size_t n = k1 - k0;
        double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
        p->xy[i][0] = x;
        p->xy[i][1] = y;
        if (!x || !y) {
            snprintf(err, errlen, "out of memory");
            return -2;
        }
        for (size_t k = 0; k < n; k++) {
            if (spectrum) {
                x[k] = (double)(k0 + k) * j->df;
                y[k] = (double)j->amp[k0 + k];
            } else {
                x[k] = j->t0 + (double)(k0 + k) / j->fs;
                y[k] = (double)j->signal[k0 + k];
            }
        }
        render_series *se = &p->series[i];
        se->x = x;
        se->y = y;
        se->n = n;
        /* Two jobs under one legend text are told apart by their ids. */
        if (njobs == 2 && !strcmp(jobs[0].label, jobs[1].label) && j->id)
            snprintf(p->legend[i], sizeof p->legend[i], "%.200s (%.8s)", j->label, j->id);
        else
            snprintf(p->legend[i], sizeof p->legend[i], "%.300s", j->label);
        se->label = p->legend[i];
    }
    /* The paper's colours: healthy blue, defective red; two of a kind: asked blue, other red. */
    if (njobs == 1) {
        p->series[0].color = jobs[0].defective ? RENDER_RED : RENDER_BLUE;
    } else {
        int red_first = jobs[0].defective && !jobs[1].defective;
        p->series[0].color = red_first ? RENDER_RED : RENDER_BLUE;
        p->series[1].color = red_first ? RENDER_BLUE : RENDER_RED;
    }
    s->series = p->series;
    s->nseries = (size_t)njobs;

    char what[160];
    dt_signal_describe(signal, what, sizeof what);
    snprintf(p->title, sizeof p->title, "%s: %s%s", info->name, what,
             spectrum ? ", amplitude spectrum (Hann)" : "");
    s->title = p->title;
    if (o->scale == RENDER_SCALE_DB)
        snprintf(p->y_title, sizeof p->y_title, "%s [dB re 1%s%s]", info->name, *unit ? " " : "",
                 unit);
    else if (spectrum)
        snprintf(p->y_title, sizeof p->y_title, "|%s| [%s]", info->name, *unit ? unit : "-");
    else
        snprintf(p->y_title, sizeof p->y_title, "%s [%s]", info->name, *unit ? unit : "-");
    s->y_title = p->y_title;
    if (spectrum) add_markers(p, &jobs[0].kin, x0, x1, o->width);
    return 0;
}

void srv_plot_free(srv_plot *p) {
    for (int i = 0; i < 2; i++) {
        free(p->xy[i][0]);
        free(p->xy[i][1]);
        p->xy[i][0] = p->xy[i][1] = NULL;
    }
}
