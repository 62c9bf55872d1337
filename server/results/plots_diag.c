/* plots_diag: see plots_diag.h. The curves are computed here from the stored float32 data
 * with the core's diagnostics (dt_tsa_analyse, dt_envelope_spectrum) on plans made under the
 * planner mutex (spectra.c). */
#include "plots_diag.h"
#include "plots.h"
#include "util.h"
#include "spectra.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const srv_dplot_opt_names[] = {"kind", "view", "shaft", "band", "scale",
                                           "width", "height", NULL};

int srv_dplot_kind_parse(const char *name) {
    if (!strcmp(name, "tsa")) return SRV_DPLOT_TSA;
    if (!strcmp(name, "envelope")) return SRV_DPLOT_ENVELOPE;
    if (!strcmp(name, "order")) return SRV_DPLOT_ORDER;
    return -1;
}

static const char *const view_names[] = {"tsa", "residual", "difference"};
static const char *const kind_names[] = {"tsa", "envelope", "order"};

void srv_dplot_opts_default(srv_dplot_opts *o) {
    memset(o, 0, sizeof *o);
    o->shaft = DT_SHAFT_PINION;
    o->scale = RENDER_SCALE_LINEAR;
    o->width = RENDER_DEFAULT_WIDTH;
    o->height = RENDER_DEFAULT_HEIGHT;
}

int srv_band_parse(const char *v, double fs, double *f1, double *f2, char *err,
                   size_t errlen) {
    const char *comma = strchr(v, ',');
    char first[64];
    double a, b;
    if (!comma || (size_t)(comma - v) >= sizeof first) goto bad;
    memcpy(first, v, (size_t)(comma - v));
    first[comma - v] = 0;
    if (srv_parse_number(first, &a) || srv_parse_number(comma + 1, &b)) goto bad;
    if (!(a < b)) {
        snprintf(err, errlen, "band %g,%g is %s: F1 must be below F2", a, b,
                 a == b ? "empty" : "reversed");
        return -1;
    }
    if (!(a > 0) || (fs > 0 && !(b < fs / 2))) {
        snprintf(err, errlen, "band %g,%g lies outside (0, %g) Hz (0 to half the sample rate)",
                 a, b, fs > 0 ? fs / 2 : INFINITY);
        return -1;
    }
    *f1 = a;
    *f2 = b;
    return 0;
bad:
    snprintf(err, errlen, "band must be F1,F2 (two numbers in Hz), not '%.40s'", v);
    return -1;
}

int srv_dplot_opt_set(srv_dplot_opts *o, const char *name, const char *v, char *err,
                      size_t errlen) {
    if (!strcmp(name, "kind")) {
        int k = srv_dplot_kind_parse(v);
        if (k < 0) {
            snprintf(err, errlen, "kind must be time, spectrum, tsa, envelope or order, not '%.40s'", v);
            return -1;
        }
        o->kind = (srv_dplot_kind)k;
        return 0;
    }
    if (!strcmp(name, "view")) {
        for (int i = 0; i < 3; i++)
            if (!strcmp(v, view_names[i])) {
                o->view = (srv_dplot_view)i;
                return 0;
            }
        snprintf(err, errlen, "view must be tsa, residual or difference, not '%.40s'", v);
        return -1;
    }
    if (!strcmp(name, "shaft")) {
        int s = dt_shaft_parse(v);
        if (s < 0) {
            snprintf(err, errlen, "shaft must be pinion or wheel, not '%.40s'", v);
            return -1;
        }
        o->shaft = s;
        return 0;
    }
    if (!strcmp(name, "band")) {
        if (srv_band_parse(v, 0, &o->f1, &o->f2, err, errlen)) return -1;
        o->has_band = 1;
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
    if (!strcmp(name, "width") || !strcmp(name, "height")) {
        const int lo = name[0] == 'w' ? RENDER_WIDTH_MIN : RENDER_HEIGHT_MIN;
        const int hi = name[0] == 'w' ? RENDER_WIDTH_MAX : RENDER_HEIGHT_MAX;
        long d;
        if (srv_parse_whole(v, lo, hi, &d)) {
            snprintf(err, errlen, "%s must be a whole number of pixels from %d to %d, not '%.40s'",
                     name, lo, hi, v);
            return -1;
        }
        *(name[0] == 'w' ? &o->width : &o->height) = (int)d;
        return 0;
    }
    snprintf(err, errlen, "unknown plot option '%.40s'", name);
    return -1;
}

void srv_dplot_opts_key(const srv_dplot_opts *o, char *buf, size_t len) {
    snprintf(buf, len, "%s %s %s %d %.17g %.17g %d %dx%d", kind_names[o->kind],
             view_names[o->view], dt_shaft_name(o->shaft), o->has_band, o->f1, o->f2,
             (int)o->scale, o->width, o->height);
}

void srv_dplot_job_set(srv_dplot_job *pj, const char *id, const api_request *req, int shaft,
                       double fs) {
    memset(pj, 0, sizeof *pj);
    pj->id = id;
    pj->label = req->label[0] ? req->label : dt_scenario_name(req->scenario);
    pj->defective = srv_plot_defective(&req->job.params);
    dt_kinematics_of(&req->job.params, &pj->kin);
    pj->Z = (int)(shaft == DT_SHAFT_WHEEL ? req->job.params.gear.Z21 : req->job.params.gear.Z12);
    pj->f = shaft == DT_SHAFT_WHEEL ? pj->kin.fw : pj->kin.fp;
    pj->fs = fs;
}

void srv_dplot_free(srv_dplot *p) {
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            free(p->xy[i][j]);
            p->xy[i][j] = NULL;
        }
}

static void add_marker(srv_dplot *p, double x, const char *fmt, int v) {
    const size_t m = p->spec.nmarkers;
    if (m >= RENDER_MAX_MARKERS) return;
    snprintf(p->marker_text[m], sizeof p->marker_text[m], fmt, v);
    p->markers[m].x = x;
    p->markers[m].label = p->marker_text[m];
    p->spec.nmarkers = m + 1;
}

/* One side's curve into p->xy[i]; returns its point count, 0 with err on failure (-2 in
 * *oom when out of memory). */
static size_t side_curve(srv_dplot *p, const srv_dplot_opts *o, const srv_dplot_job *j, int i,
                         double f1, double f2, char *err, size_t errlen, int *oom) {
    size_t cnt = 0;
    if (o->kind == SRV_DPLOT_ENVELOPE) {
        const size_t n = j->n, nb = dt_spectrum_bins(n);
        double *x = malloc(n * sizeof *x), *amp = malloc(nb * sizeof *amp);
        dt_diag_plan *pl = x && amp ? srv_diag_plan_new(n) : NULL;
        if (!pl) {
            free(x), free(amp);
            *oom = 1;
            return 0;
        }
        for (size_t k = 0; k < n; k++) x[k] = (double)j->signal[k];
        int rc = dt_envelope_spectrum(pl, x, j->fs, f1, f2, amp);
        srv_diag_plan_free(pl);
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
    dt_diag_plan *pl = s && out && amp ? srv_diag_plan_new(N) : NULL;
    if (!pl) {
        free(s), free(out), free(amp);
        *oom = 1;
        return 0;
    }
    for (size_t k = 0; k < N; k++) s[k] = (double)j->tsa[k];
    dt_tsa_indicators ind;
    dt_tsa_analyse(pl, s, j->Z, j->kin.fe / j->f, j->revolutions, NULL,
                   o->view == SRV_VIEW_RESIDUAL ? out : NULL,
                   o->view == SRV_VIEW_DIFFERENCE ? out : NULL, amp, &ind);
    srv_diag_plan_free(pl);
    if (o->kind == SRV_DPLOT_TSA) {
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

int srv_dplot_build(srv_dplot *p, const srv_dplot_opts *o, int signal, const srv_dplot_job *jobs,
                    int njobs, char *err, size_t errlen) {
    memset(p, 0, sizeof *p);
    const dt_signal_info *info = &dt_signal_table()[signal];
    const srv_dplot_job *j0 = &jobs[0];
    double f1 = 0, f2 = 0;
    if (o->kind == SRV_DPLOT_ENVELOPE) {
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
        s->color = njobs == 2 ? (jobs[i].defective ? RENDER_RED : RENDER_BLUE)
                              : (jobs[i].defective ? RENDER_RED : RENDER_BLUE);
        if (njobs == 2 && jobs[0].defective == jobs[1].defective)
            s->color = i ? RENDER_RED : RENDER_BLUE;
    }
    const char *shaft = dt_shaft_name(o->shaft);
    render_spec *sp = &p->spec;
    sp->series = p->series;
    sp->nseries = (size_t)njobs;
    sp->scale = o->scale;
    sp->width = o->width;
    sp->height = o->height;
    sp->markers = p->markers;
    sp->title = p->title;
    sp->x_title = p->x_title;
    sp->y_title = p->y_title;
    if (o->kind == SRV_DPLOT_TSA) {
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
        const int Z = j0->Z, step = Z > RENDER_MAX_MARKERS ? (Z + RENDER_MAX_MARKERS - 1) / RENDER_MAX_MARKERS : 1;
        for (int t = 0; t < Z; t += step) add_marker(p, 360.0 * t / Z, "%d", t);
    } else if (o->kind == SRV_DPLOT_ORDER) {
        sp->kind = RENDER_KIND_SPECTRUM;
        snprintf(p->title, sizeof p->title, "%s: order spectrum of the %s TSA (%ld turns)",
                 info->name, shaft, j0->revolutions);
        snprintf(p->x_title, sizeof p->x_title, "Order [1/rev of the %s]", shaft);
        snprintf(p->y_title, sizeof p->y_title, "Amplitude [%s]%s", info->unit,
                 o->scale == RENDER_SCALE_DB ? " [dB]" : "");
        for (int h = 1; h <= 4; h++) add_marker(p, h * j0->Z, h > 1 ? "%dfm" : "fm", h);
    } else {
        sp->kind = RENDER_KIND_SPECTRUM;
        snprintf(p->title, sizeof p->title, "%s: envelope spectrum, band %.1f-%.1f Hz",
                 info->name, f1, f2);
        snprintf(p->x_title, sizeof p->x_title, "Frequency [Hz]");
        snprintf(p->y_title, sizeof p->y_title, "Envelope amplitude [%s]%s", info->unit,
                 o->scale == RENDER_SCALE_DB ? " [dB]" : "");
        for (int h = 1; h <= 3; h++) add_marker(p, h * j0->kin.fp, h > 1 ? "%dfp" : "fp", h);
        add_marker(p, j0->kin.fe, "fe", 0);
    }
    return 0;
}
