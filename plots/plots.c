/* plots: the table of plot kinds, the one option parser and what every builder shares (see
 * plots.h). The builders are plots_record.c (time, spectrum) and plots_diag.c (tsa, envelope,
 * order). */
#include "plots.h"
#include "dt_sim.h"
#include "dt_spectrum.h"
#include "util.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* What each kind reads today. time and spectrum read each other's range options to refuse
 * them (srv_plot_check_record); the diagnostics kinds read view, shaft and band, whether or
 * not they use them (envelope ignores view and shaft; tsa and order ignore band). */
static const char *const time_opts[] = {"kind",  "from",  "to",     "fmin", "fmax",
                                        "scale", "width", "height", NULL};
static const char *const diag_opts[] = {"kind",  "view",  "shaft",  "band",
                                        "scale", "width", "height", NULL};
static const char *const time_uses[] = {"from", "to", "scale", "width", "height", NULL};
static const char *const spectrum_uses[] = {"fmin", "fmax", "scale", "width", "height", NULL};
static const char *const tsa_uses[] = {"view", "shaft", "scale", "width", "height", NULL};
static const char *const envelope_uses[] = {"band", "scale", "width", "height", NULL};
static const char *const order_uses[] = {"shaft", "scale", "width", "height", NULL};

const srv_plot_kind_info srv_plot_kinds[SRV_PLOT_NKINDS] = {
    [SRV_PLOT_TIME] = {"time", SRV_PLOT_DATA_RECORD, time_opts, time_uses, "from", 422,
                       "the record against seconds", srv_plot_check_record, srv_plot_build_record},
    [SRV_PLOT_SPECTRUM] = {"spectrum", SRV_PLOT_DATA_SPECTRUM, time_opts, spectrum_uses, "fmin",
                           422, "the Hann amplitude spectrum against Hz, kinematic lines marked",
                           srv_plot_check_record, srv_plot_build_record},
    [SRV_PLOT_TSA] = {"tsa", SRV_PLOT_DATA_TSA, diag_opts, tsa_uses, "band", 400,
                      "the TSA (or its residual or difference) against the shaft angle", NULL,
                      srv_plot_build_diag},
    [SRV_PLOT_ENVELOPE] = {"envelope", SRV_PLOT_DATA_RECORD, diag_opts, envelope_uses, "band", 400,
                           "the envelope spectrum of the band (default fm +- 6.5 fp)", NULL,
                           srv_plot_build_diag},
    [SRV_PLOT_ORDER] = {"order", SRV_PLOT_DATA_TSA, diag_opts, order_uses, "band", 400,
                        "the order spectrum of the shaft's TSA, mesh orders marked", NULL,
                        srv_plot_build_diag},
};

const char *const srv_plot_opt_names[] = {"kind",  "from", "to",    "fmin",  "fmax",   "view",
                                          "shaft", "band", "scale", "width", "height", NULL};

const char *srv_plot_opt_value(const char *name) {
    static const char *const v[][2] = {
        {"from", "S"},
        {"to", "S"},
        {"fmin", "HZ"},
        {"fmax", "HZ"},
        {"band", "F1,F2"},
        {"scale", "linear|db"},
        {"width", "PX"},
        {"height", "PX"},
        {"shaft", "pinion|wheel"},
        {"view", "tsa|residual|difference"},
    };
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        if (!strcmp(v[i][0], name)) return v[i][1];
    return "";
}

static const char *const view_names[] = {"tsa", "residual", "difference"};

int srv_plot_kind_parse(const char *name) {
    for (int k = 0; k < SRV_PLOT_NKINDS; k++)
        if (!strcmp(name, srv_plot_kinds[k].name)) return k;
    return -1;
}

void srv_plot_kind_list(char *buf, size_t len, const char *sep, const char *last) {
    size_t at = 0;
    if (len) buf[0] = 0;
    for (int k = 0; k < SRV_PLOT_NKINDS && at < len; k++) {
        const char *s = !k ? "" : k == SRV_PLOT_NKINDS - 1 && last ? last : sep;
        int w = snprintf(buf + at, len - at, "%s%s", s, srv_plot_kinds[k].name);
        at += w > 0 ? (size_t)w : 0;
    }
}

int srv_plot_kind_takes(srv_plot_kind kind, const char *name) {
    for (const char *const *n = srv_plot_kinds[kind].opts; *n; n++)
        if (!strcmp(*n, name)) return 1;
    return 0;
}

/* A NULL-terminated list of names as a JSON array of strings, "kind" left out. */
static cJSON *names_json(const char *const *names) {
    cJSON *a = cJSON_CreateArray();
    for (const char *const *n = names; a && *n; n++)
        if (strcmp(*n, "kind") && !cJSON_AddItemToArray(a, cJSON_CreateString(*n))) {
            cJSON_Delete(a);
            return NULL;
        }
    return a;
}

cJSON *srv_plot_kinds_json(void) {
    static const char *const data[] = {"record", "spectrum", "tsa"};
    cJSON *a = cJSON_CreateArray();
    for (int k = 0; a && k < SRV_PLOT_NKINDS; k++) {
        const srv_plot_kind_info *ki = &srv_plot_kinds[k];
        cJSON *o = cJSON_CreateObject(), *uses = names_json(ki->uses),
              *accepts = names_json(ki->opts);
        int ok = o && uses && accepts && cJSON_AddItemToArray(a, o);
        if (ok) { /* o is a's from here; uses and accepts are o's once added */
            ok = cJSON_AddStringToObject(o, "name", ki->name) &&
                 cJSON_AddStringToObject(o, "data", data[ki->data]);
            if (ok && (ok = cJSON_AddItemToObject(o, "uses", uses))) uses = NULL;
            if (ok && (ok = cJSON_AddItemToObject(o, "accepts", accepts))) accepts = NULL;
            ok = ok && cJSON_AddStringToObject(o, "help", ki->help);
        } else {
            cJSON_Delete(o);
        }
        cJSON_Delete(uses);
        cJSON_Delete(accepts);
        if (!ok) {
            cJSON_Delete(a);
            return NULL;
        }
    }
    return a;
}

void srv_plot_opts_default(srv_plot_opts *o) {
    memset(o, 0, sizeof *o);
    o->kind = SRV_PLOT_TIME;
    o->scale = RENDER_SCALE_LINEAR;
    o->view = SRV_VIEW_TSA;
    o->shaft = DT_SHAFT_PINION;
    o->width = RENDER_DEFAULT_WIDTH;
    o->height = RENDER_DEFAULT_HEIGHT;
}

int srv_band_parse(const char *v, double fs, double *f1, double *f2, char *err, size_t errlen) {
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
        snprintf(err, errlen, "band %g,%g lies outside (0, %g) Hz (0 to half the sample rate)", a,
                 b, fs > 0 ? fs / 2 : INFINITY);
        return -1;
    }
    *f1 = a;
    *f2 = b;
    return 0;
bad:
    snprintf(err, errlen, "band must be F1,F2 (two numbers in Hz), not '%.40s'", v);
    return -1;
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

int srv_plot_opt_set(srv_plot_opts *o, const char *name, const char *v, char *err, size_t errlen) {
    if (!strcmp(name, "kind")) {
        int k = srv_plot_kind_parse(v);
        if (k < 0) {
            char kinds[120];
            srv_plot_kind_list(kinds, sizeof kinds, ", ", " or ");
            snprintf(err, errlen, "kind must be %s, not '%.40s'", kinds, v);
            return -1;
        }
        o->kind = (srv_plot_kind)k;
        return 0;
    }
    if (!strcmp(name, "scale")) {
        if (!strcmp(v, "linear"))
            o->scale = RENDER_SCALE_LINEAR;
        else if (!strcmp(v, "db"))
            o->scale = RENDER_SCALE_DB;
        else {
            snprintf(err, errlen, "scale must be linear or db, not '%.40s'", v);
            return -1;
        }
        return 0;
    }
    if (!strcmp(name, "view")) {
        for (int i = 0; i < 3; i++)
            if (!strcmp(v, view_names[i])) {
                o->view = (srv_plot_view)i;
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
    if (!strcmp(name, "from")) return set_number(name, v, &o->from, &o->has_from, err, errlen);
    if (!strcmp(name, "to")) return set_number(name, v, &o->to, &o->has_to, err, errlen);
    if (!strcmp(name, "fmin")) return set_number(name, v, &o->fmin, &o->has_fmin, err, errlen);
    if (!strcmp(name, "fmax")) return set_number(name, v, &o->fmax, &o->has_fmax, err, errlen);
    if (!strcmp(name, "width"))
        return set_pixels(name, v, RENDER_WIDTH_MIN, RENDER_WIDTH_MAX, &o->width, err, errlen);
    if (!strcmp(name, "height"))
        return set_pixels(name, v, RENDER_HEIGHT_MIN, RENDER_HEIGHT_MAX, &o->height, err, errlen);
    snprintf(err, errlen, "unknown plot option '%.40s'", name);
    return -1;
}

int srv_plot_opts_check(const srv_plot_opts *o, const char **bad, char *err, size_t errlen) {
    const srv_plot_kind_info *k = &srv_plot_kinds[o->kind];
    return k->check ? k->check(o, bad, err, errlen) : 0;
}

void srv_plot_opts_key(const srv_plot_opts *o, char *buf, size_t len) {
    snprintf(buf, len, "%s s%d f%d:%.17g t%d:%.17g a%d:%.17g b%d:%.17g %s %s %d %.17g %.17g %dx%d",
             srv_plot_kinds[o->kind].name, (int)o->scale, o->has_from, o->has_from ? o->from : 0,
             o->has_to, o->has_to ? o->to : 0, o->has_fmin, o->has_fmin ? o->fmin : 0, o->has_fmax,
             o->has_fmax ? o->fmax : 0, view_names[o->view], dt_shaft_name(o->shaft), o->has_band,
             o->f1, o->f2, o->width, o->height);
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

void srv_plot_job_set(srv_plot_job *pj, const char *id, const api_request *req,
                      const srv_plot_opts *o, size_t n, double t0, double fs) {
    memset(pj, 0, sizeof *pj);
    pj->id = id;
    pj->label = req->label[0] ? req->label : dt_scenario_name(req->scenario);
    pj->defective = srv_plot_defective(&req->job.params);
    dt_kinematics_of(&req->job.params, &pj->kin);
    int wheel = o->shaft == DT_SHAFT_WHEEL;
    pj->Z = (int)(wheel ? req->job.params.gear.Z21 : req->job.params.gear.Z12);
    pj->f = wheel ? pj->kin.fw : pj->kin.fp;
    pj->n = n;
    pj->t0 = t0;
    pj->fs = fs;
    pj->nbins = dt_spectrum_bins(n);
    pj->df = fs / (double)dt_fft_len(n);
    pj->has_band = api_transition_band(&req->job, fs, pj->band);
}

int srv_plot_build(srv_plot *p, const srv_plot_opts *o, int signal, const srv_plot_job *jobs,
                   int njobs, char *err, size_t errlen) {
    memset(p, 0, sizeof *p);
    if (o->kind < 0 || o->kind >= SRV_PLOT_NKINDS || signal < 0 || signal >= DT_NSIGNALS ||
        njobs < 1 || njobs > 2) {
        snprintf(err, errlen, "bad plot request");
        return -1;
    }
    return srv_plot_kinds[o->kind].build(p, o, signal, jobs, njobs, err, errlen);
}

void srv_plot_free(srv_plot *p) {
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            free(p->xy[i][j]);
            p->xy[i][j] = NULL;
        }
}

void srv_plot_colours(srv_plot *p, const srv_plot_job *jobs, int njobs) {
    /* The paper's colours: healthy blue, defective red; two of a kind: asked blue, other red. */
    if (njobs == 1) {
        p->series[0].color = jobs[0].defective ? RENDER_RED : RENDER_BLUE;
    } else {
        int red_first = jobs[0].defective && !jobs[1].defective;
        p->series[0].color = red_first ? RENDER_RED : RENDER_BLUE;
        p->series[1].color = red_first ? RENDER_BLUE : RENDER_RED;
    }
}

void srv_plot_add_marker(srv_plot *p, double x, const char *label) {
    const size_t m = p->spec.nmarkers;
    if (m >= RENDER_MAX_MARKERS) return;
    snprintf(p->marker_text[m], sizeof p->marker_text[m], "%s", label);
    p->markers[m].x = x;
    p->markers[m].label = p->marker_text[m];
    p->spec.markers = p->markers;
    p->spec.nmarkers = m + 1;
}
