/* plots_diag: the builders of the diagnostics kinds (see plots.h).
 *
 * tsa: the TSA, residual or difference (view) of one shaft against its angle in degrees,
 * with a marker at every tooth pitch (labelled by the tooth number), so a damaged tooth shows
 * as a peak above its pitch. envelope: the envelope spectrum of the record over the band
 * (default fm +- 6.5 fp) from 0 to the band's width, markers at fp, 2fp, 3fp and fe. order:
 * the TSA order spectrum up to four mesh harmonics, markers at the mesh orders. The curves are
 * computed here from the stored float32 data with the core's diagnostics (dt_tsa_analyse,
 * dt_envelope_spectrum) on plans made under the planner mutex (spectra.c). */
#include "plots.h"
#include "spectra.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const view_names[] = {"tsa", "residual", "difference"};

static void add_marker(srv_plot *p, double x, const char *fmt, int v) {
    char text[16];
    snprintf(text, sizeof text, fmt, v);
    srv_plot_add_marker(p, x, text);
}

/* One side's curve into p->xy[i]; returns its point count, 0 with err on failure (-2 in
 * *oom when out of memory). */
static size_t side_curve(srv_plot *p, const srv_plot_opts *o, const srv_plot_job *j, int i,
                         double f1, double f2, char *err, size_t errlen, int *oom) {
    size_t cnt = 0;
    if (o->kind == SRV_PLOT_ENVELOPE) {
        const size_t n = j->n, nb = dt_spectrum_bins(n);
        double *x = malloc(n * sizeof *x), *amp = malloc(nb * sizeof *amp);
        dt_diag_plan *pl = x && amp ? jp_diag_plan_new(n) : NULL;
        if (!pl) {
            free(x), free(amp);
            *oom = 1;
            return 0;
        }
        for (size_t k = 0; k < n; k++)
            x[k] = (double)j->signal[k];
        int rc = dt_envelope_spectrum(pl, x, j->fs, f1, f2, amp);
        jp_diag_plan_free(pl);
        free(x);
        if (rc) {
            free(amp);
            snprintf(err, errlen, "the band %g..%g Hz holds no frequency bin", f1, f2);
            return 0;
        }
        const double df = j->fs / (double)dt_fft_len(n), top = fmin(j->fs / 2, f2 - f1);
        cnt = (size_t)floor(top / df) + 1;
        if (cnt > nb) cnt = nb;
        p->xy[i][0] = malloc(cnt * sizeof(double));
        p->xy[i][1] = malloc(cnt * sizeof(double));
        if (!p->xy[i][0] || !p->xy[i][1]) {
            free(amp);
            *oom = 1;
            return 0;
        }
        for (size_t k = 0; k < cnt; k++) {
            p->xy[i][0][k] = (double)k * df;
            p->xy[i][1][k] = amp[k];
        }
        free(amp);
        return cnt;
    }
    const size_t N = j->points;
    double *s = malloc(N * sizeof *s), *out = malloc(N * sizeof *out),
           *amp = malloc((N / 2 + 1) * sizeof *amp);
    dt_diag_plan *pl = s && out && amp ? jp_diag_plan_new(N) : NULL;
    if (!pl) {
        free(s), free(out), free(amp);
        *oom = 1;
        return 0;
    }
    for (size_t k = 0; k < N; k++)
        s[k] = (double)j->tsa[k];
    dt_tsa_indicators ind;
    dt_tsa_analyse(pl, s, j->Z, j->kin.fe / j->f, j->revolutions, NULL,
                   o->view == SRV_VIEW_RESIDUAL ? out : NULL,
                   o->view == SRV_VIEW_DIFFERENCE ? out : NULL, amp, &ind);
    jp_diag_plan_free(pl);
    if (o->kind == SRV_PLOT_TSA) {
        cnt = N + 1; /* closed at 360 deg */
        p->xy[i][0] = malloc(cnt * sizeof(double));
        p->xy[i][1] = malloc(cnt * sizeof(double));
        const double *v = o->view == SRV_VIEW_TSA ? s : out;
        if (p->xy[i][0] && p->xy[i][1])
            for (size_t k = 0; k < cnt; k++) {
                p->xy[i][0][k] = 360.0 * (double)k / (double)N;
                p->xy[i][1][k] = v[k % N];
            }
    } else {
        cnt = N / 2 + 1;
        const size_t mmax = (size_t)(4 * j->Z + 10);
        if (cnt > mmax + 1) cnt = mmax + 1;
        p->xy[i][0] = malloc(cnt * sizeof(double));
        p->xy[i][1] = malloc(cnt * sizeof(double));
        if (p->xy[i][0] && p->xy[i][1])
            for (size_t k = 0; k < cnt; k++) {
                p->xy[i][0][k] = (double)k;
                p->xy[i][1][k] = k ? amp[k] : 0;
            }
    }
    free(s), free(out), free(amp);
    if (!p->xy[i][0] || !p->xy[i][1]) {
        *oom = 1;
        return 0;
    }
    return cnt;
}

int srv_plot_build_diag(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                        int njobs, char *err, size_t errlen) {
    const dt_signal_info *info = &dt_signal_table()[signal];
    const srv_plot_job *j0 = &jobs[0];
    double f1 = 0, f2 = 0;
    if (o->kind == SRV_PLOT_ENVELOPE) {
        if (o->has_band) {
            f1 = o->f1;
            f2 = o->f2;
            if (!(f2 < j0->fs / 2)) {
                snprintf(err, errlen, "band %g,%g lies outside (0, %g) Hz", f1, f2, j0->fs / 2);
                return -1;
            }
        } else {
            dt_envelope_band(&j0->kin, j0->fs, &f1, &f2);
        }
    }
    for (int i = 0; i < njobs; i++) {
        int oom = 0;
        size_t cnt = side_curve(p, o, &jobs[i], i, f1, f2, err, errlen, &oom);
        if (!cnt) {
            if (oom) snprintf(err, errlen, "out of memory");
            return oom ? -2 : -1;
        }
        render_series *s = &p->series[i];
        s->x = p->xy[i][0];
        s->y = p->xy[i][1];
        s->n = cnt;
        snprintf(p->legend[i], sizeof p->legend[i], "%s (%.12s)", jobs[i].label, jobs[i].id);
        s->label = p->legend[i];
    }
    srv_plot_colours(p, jobs, njobs);
    const char *shaft = dt_shaft_name(o->shaft);
    render_spec *sp = &p->spec;
    sp->series = p->series;
    sp->nseries = (size_t)njobs;
    sp->scale = o->scale;
    sp->width = o->width;
    sp->height = o->height;
    sp->title = p->title;
    sp->x_title = p->x_title;
    sp->y_title = p->y_title;
    if (o->kind == SRV_PLOT_TSA) {
        sp->kind = RENDER_KIND_TIME;
        snprintf(p->title, sizeof p->title, "%s: %s of the %s TSA (%ld turns)", info->name,
                 view_names[o->view], shaft, j0->revolutions);
        snprintf(p->x_title, sizeof p->x_title, "%s angle [deg] (markers: tooth pitches)",
                 o->shaft == DT_SHAFT_WHEEL ? "Wheel" : "Pinion");
        snprintf(p->y_title, sizeof p->y_title, "%s [%s]", info->name, info->unit);
        sp->has_x_range = 1;
        sp->x_from = 0;
        sp->x_to = 360;
        /* one marker per tooth pitch; with more teeth than markers, every k-th */
        const int Z = j0->Z, step = Z > RENDER_MAX_MARKERS
                                        ? (Z + RENDER_MAX_MARKERS - 1) / RENDER_MAX_MARKERS
                                        : 1;
        for (int t = 0; t < Z; t += step)
            add_marker(p, 360.0 * t / Z, "%d", t);
    } else if (o->kind == SRV_PLOT_ORDER) {
        sp->kind = RENDER_KIND_SPECTRUM;
        snprintf(p->title, sizeof p->title, "%s: order spectrum of the %s TSA (%ld turns)",
                 info->name, shaft, j0->revolutions);
        snprintf(p->x_title, sizeof p->x_title, "Order [1/rev of the %s]", shaft);
        snprintf(p->y_title, sizeof p->y_title, "Amplitude [%s]%s", info->unit,
                 o->scale == RENDER_SCALE_DB ? " [dB]" : "");
        for (int h = 1; h <= 4; h++)
            add_marker(p, h * j0->Z, h > 1 ? "%dfm" : "fm", h);
    } else {
        sp->kind = RENDER_KIND_SPECTRUM;
        snprintf(p->title, sizeof p->title, "%s: envelope spectrum, band %.1f-%.1f Hz", info->name,
                 f1, f2);
        snprintf(p->x_title, sizeof p->x_title, "Frequency [Hz]");
        snprintf(p->y_title, sizeof p->y_title, "Envelope amplitude [%s]%s", info->unit,
                 o->scale == RENDER_SCALE_DB ? " [dB]" : "");
        for (int h = 1; h <= 3; h++)
            add_marker(p, h * j0->kin.fp, h > 1 ? "%dfp" : "fp", h);
        add_marker(p, j0->kin.fe, "fe", 0);
    }
    return 0;
}
