/* plots_record: the builders of the kinds that read the record as stored: time (the record
 * against seconds) and spectrum (its Hann amplitude spectrum against Hz, the kinematic
 * markers fp, fe, k*fm and, when there is room, the fm +- j*fp sidebands). See plots.h. */
#include "dt_sim.h"
#include "plots.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int srv_plot_check_record(const srv_plot_opts *o, const char **bad, char *err, size_t errlen) {
    if (o->kind == SRV_PLOT_TIME && (o->has_fmin || o->has_fmax)) {
        *bad = o->has_fmin ? "fmin" : "fmax";
        snprintf(err, errlen,
                 "%s applies to kind=spectrum; a time plot takes from and to "
                 "(seconds)",
                 *bad);
        return -1;
    }
    if (o->kind == SRV_PLOT_SPECTRUM && (o->has_from || o->has_to)) {
        *bad = o->has_from ? "from" : "to";
        snprintf(err, errlen,
                 "%s applies to kind=time; a spectrum plot takes fmin and fmax "
                 "(Hz)",
                 *bad);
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

/* Kinematic markers in [x0, x1]: fp, fe, k*fm, and fm +- j*fp (j = 1..3) around each
 * harmonic when fp spans at least 14 pixels (otherwise their labels could only collide). */
static void add_markers(srv_plot *p, const dt_kinematics *k, double x0, double x1, int width) {
    char text[16];
#define MARK(f, ...)                                                                               \
    do {                                                                                           \
        if ((f) >= x0 && (f) <= x1) {                                                              \
            snprintf(text, sizeof text, __VA_ARGS__);                                              \
            srv_plot_add_marker(p, (f), text);                                                     \
        }                                                                                          \
    } while (0)
    if (!(k->fm > 0) || !(x1 > x0)) return;
    /* Harmonics first, so a marker cap drops sidebands, never a harmonic. */
    for (int h = 1; h * k->fm <= x1 && h <= 40; h++) {
        if (h == 1)
            MARK(k->fm, "fm");
        else
            MARK(h * k->fm, "%dfm", h);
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
}

int srv_plot_build_record(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                          int njobs, char *err, size_t errlen) {
    const dt_signal_info *info = &dt_signal_table()[signal];
    int spectrum = o->kind == SRV_PLOT_SPECTRUM;
    const char *unit = strcmp(info->unit, "-") ? info->unit : "";
    render_spec *s = &p->spec;
    s->kind = spectrum ? RENDER_KIND_SPECTRUM : RENDER_KIND_TIME;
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
        snprintf(err, errlen,
                 "the range %g to %g %s is wider than a number can hold; ask for "
                 "a narrower one",
                 x0, x1, spectrum ? "Hz" : "s");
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
            srv_sample_range(j->t0, j->fs, j->n, o->has_from, o->from, o->has_to, o->to, &k0, &k1);
        }
        if (k1 <= k0) {
            snprintf(err, errlen, "%s%s has no %s between %g and %g %s", j->what ? "" : "job ",
                     j->what ? j->what
                     : j->id ? j->id
                             : "",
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
    srv_plot_colours(p, jobs, njobs);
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
    if (spectrum && jobs[0].has_band) {
        /* the anti-alias filter's transition band (DIAGNOSTICS.md 8) of the job asked for */
        s->has_shade = 1;
        s->shade_from = jobs[0].band[0];
        s->shade_to = jobs[0].band[1];
        srv_plot_add_marker(p, jobs[0].band[0], "0.45fs");
    }
    return 0;
}
