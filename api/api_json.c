/* Core results -> the JSON objects of API.md: summary, job, problem, model, modal (cJSON; a
 * few hundred numbers each, so cJSON's printing is fine), and the large arrays (spectra,
 * signals) written by hand into one exactly sized buffer with api_fmt_float/api_fmt_double.
 * Spectra are float32 throughout: the CLI and the server both go through api_spectrum_text
 * on the same float amplitudes, so they produce the same bytes. */
#include "api.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int api_transition_band(const dt_job *job, double fs, double band[2]) {
    if (!job->output.anti_alias) return 0;
    band[0] = 0.45 * fs;
    band[1] = fs / 2;
    return 1;
}

int api_aliasing_warning(const dt_job *job, char *buf, size_t len) {
    dt_kinematics k;
    dt_kinematics_of(&job->params, &k);
    const int chain = job->output.anti_alias != 0;
    double fs = job->output.sample_rate, ny = fs / 2, edge = chain ? 0.45 * fs : ny;
    buf[0] = '\0';
    /* the highest line of interest: 3fm, or fm + 3fp when fp is more than fm (few teeth) */
    double top = fmax(3 * k.fm, k.fm + 3 * k.fp);
    if (!(top >= edge) || !isfinite(top)) return 0;
    char lines[160] = "";
    size_t o = 0;
    int nl = 0;
    for (int h = 1; h <= 3; h++)
        if (h * k.fm >= edge && ++nl)
            o += (size_t)snprintf(lines + o, sizeof lines - o, "%s%s = %.6g Hz", o ? ", " : "",
                                  h == 1   ? "fm"
                                  : h == 2 ? "2fm"
                                           : "3fm",
                                  h * k.fm);
    if (k.fm + 3 * k.fp >= edge && o < sizeof lines && ++nl)
        snprintf(lines + o, sizeof lines - o, "%sfm + 3fp = %.6g Hz", o ? ", " : "",
                 k.fm + 3 * k.fp);
    if (chain) {
        /* a rate whose 0.45 fs is above the top line, rounded up to whole kHz */
        double need = floor(top / 0.45 / 1000 + 1) * 1000;
        snprintf(buf, len,
                 "aliasing: %s %s at or above 0.45 x output.sample_rate = %.6g Hz "
                 "(output.sample_rate %.6g Hz): the anti-alias filter attenuates %s in its "
                 "transition band up to the Nyquist frequency %.6g Hz and removes %s above; "
                 "output.sample_rate %.0f Hz or more holds fm's harmonics up to 3fm and its "
                 "sidebands up to fm + 3fp",
                 lines, nl > 1 ? "are" : "is", edge, fs, nl > 1 ? "them" : "it", ny,
                 nl > 1 ? "them" : "it", need);
        return 1;
    }
    /* a rate above twice the top line, rounded up to whole kHz */
    double need = floor(2 * top / 1000 + 1) * 1000;
    snprintf(
        buf, len,
        "aliasing: %s %s at or above the Nyquist frequency %.6g Hz (output.sample_rate %.6g Hz) "
        "and %s back into the spectrum; output.sample_rate %.0f Hz or more holds fm's "
        "harmonics up to 3fm and its sidebands up to fm + 3fp",
        lines, nl > 1 ? "are" : "is", ny, fs, nl > 1 ? "fold" : "folds", need);
    return 1;
}

cJSON *api_summary_json(const api_request *r, const dt_result *res) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    dt_kinematics k;
    dt_kinematics_of(&r->job.params, &k);
    cJSON *kin = cJSON_AddObjectToObject(root, "kinematics");
    cJSON_AddNumberToObject(kin, "fp", k.fp);
    cJSON_AddNumberToObject(kin, "fw", k.fw);
    cJSON_AddNumberToObject(kin, "fm", k.fm);
    cJSON_AddNumberToObject(kin, "fe", k.fe);
    double h[4] = {k.fm, 2 * k.fm, 3 * k.fm, 4 * k.fm};
    cJSON_AddItemToObject(kin, "fm_harmonics", cJSON_CreateDoubleArray(h, 4));
    cJSON *s = cJSON_AddObjectToObject(root, "solver");
    cJSON_AddStringToObject(s, "method", dt_method_name(res->stats.method));
    cJSON_AddNumberToObject(s, "steps", (double)res->stats.steps);
    cJSON_AddNumberToObject(s, "rejected", (double)res->stats.rejected);
    cJSON_AddNumberToObject(s, "rhs_evals", (double)res->stats.rhs_evals);
    cJSON_AddNumberToObject(s, "jac_evals", (double)res->stats.jac_evals);
    cJSON_AddNumberToObject(s, "wall_seconds", res->stats.wall_seconds);
    cJSON_AddNumberToObject(s, "step", res->stats.step_used);
    cJSON_AddNumberToObject(root, "samples", (double)res->n);
    cJSON_AddNumberToObject(root, "sample_rate", res->fs);
    cJSON_AddNumberToObject(root, "t0", res->t0);
    cJSON_AddNumberToObject(root, "drift_torque", res->drift_torque);
    cJSON *warn = cJSON_AddArrayToObject(root, "warnings");
    char w[600];
    if (api_aliasing_warning(&r->job, w, sizeof w))
        cJSON_AddItemToArray(warn, cJSON_CreateString(w));
    cJSON *ind = cJSON_AddObjectToObject(root, "indicators");
    const dt_signal_info *sig = dt_signal_table();
    for (int i = 0; i < DT_NSIGNALS; i++) {
        dt_indicators d;
        dt_indicators_of(dt_result_signal(res, i), res->n, &d);
        cJSON *o = cJSON_AddObjectToObject(ind, sig[i].name);
        cJSON_AddNumberToObject(o, "mean", d.mean);
        cJSON_AddNumberToObject(o, "rms", d.rms);
        cJSON_AddNumberToObject(o, "peak", d.peak);
        cJSON_AddNumberToObject(o, "crest", d.crest);
        cJSON_AddNumberToObject(o, "kurtosis", d.kurtosis);
    }
    return root;
}

static const char *reason_phrase(int status) {
    switch (status) {
    case 400:
        return "Bad Request";
    case 401:
        return "Unauthorized";
    case 403:
        return "Forbidden";
    case 404:
        return "Not Found";
    case 405:
        return "Method Not Allowed";
    case 406:
        return "Not Acceptable";
    case 409:
        return "Conflict";
    case 411:
        return "Length Required";
    case 413:
        return "Content Too Large";
    case 415:
        return "Unsupported Media Type";
    case 422:
        return "Unprocessable Content";
    case 429:
        return "Too Many Requests";
    case 500:
        return "Internal Server Error";
    case 501:
        return "Not Implemented";
    case 503:
        return "Service Unavailable";
    case 507:
        return "Insufficient Storage";
    default:
        return status >= 500 ? "Server Error" : "Client Error";
    }
}

char *api_problem_json(int status, const char *title, const char *detail, const api_errors *errs) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    cJSON_AddStringToObject(root, "type", "about:blank");
    cJSON_AddStringToObject(root, "title", title ? title : reason_phrase(status));
    cJSON_AddNumberToObject(root, "status", status);
    if (!detail && errs && errs->detail[0]) detail = errs->detail;
    cJSON_AddStringToObject(root, "detail", detail ? detail : reason_phrase(status));
    cJSON *arr = cJSON_AddArrayToObject(root, "errors");
    if (errs) {
        for (size_t i = 0; i < errs->n; i++) {
            cJSON *o = cJSON_CreateObject();
            cJSON_AddStringToObject(o, "path", errs->items[i].path);
            cJSON_AddStringToObject(o, "message", errs->items[i].message);
            cJSON_AddItemToArray(arr, o);
        }
        if (errs->offset >= 0) cJSON_AddNumberToObject(root, "offset", (double)errs->offset);
        if (errs->dropped)
            cJSON_AddNumberToObject(root, "errors_not_listed", (double)errs->dropped);
    }
    char *txt = cJSON_PrintUnformatted(root);
    cJSON_Delete(root);
    return txt;
}

static void add_str_or_null(cJSON *o, const char *k, const char *v) {
    if (v)
        cJSON_AddStringToObject(o, k, v);
    else
        cJSON_AddNullToObject(o, k);
}

cJSON *api_job_json(const api_job_meta *m, const cJSON *input, const cJSON *summary) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    const char *id = m->id ? m->id : "";
    cJSON_AddStringToObject(root, "id", id);
    cJSON_AddStringToObject(root, "state", m->state ? m->state : "queued");
    cJSON_AddNumberToObject(root, "progress", m->progress);
    add_str_or_null(root, "label", m->label);
    add_str_or_null(root, "created_at", m->created_at);
    add_str_or_null(root, "started_at", m->started_at);
    add_str_or_null(root, "finished_at", m->finished_at);
    if (input)
        cJSON_AddItemToObject(root, "input", cJSON_Duplicate(input, 1));
    else
        cJSON_AddNullToObject(root, "input");
    add_str_or_null(root, "error", m->error);
    if (summary)
        cJSON_AddItemToObject(root, "summary", cJSON_Duplicate(summary, 1));
    else
        cJSON_AddNullToObject(root, "summary");
    cJSON *l = cJSON_AddObjectToObject(root, "links");
    static const struct {
        const char *k, *fmt;
    } links[] = {
        {"self", "/v1/jobs/%s"},
        {"signals", "/v1/jobs/%s/signals"},
        {"signal", "/v1/jobs/%s/signals/{name}"},
        {"spectra", "/v1/jobs/%s/spectra/{name}"},
        {"plots", "/v1/jobs/%s/plots/{name}.png"},
        {"cancel", "/v1/jobs/%s/cancel"},
    };
    for (size_t i = 0; i < sizeof links / sizeof links[0]; i++) {
        char buf[256];
        snprintf(buf, sizeof buf, links[i].fmt, id);
        cJSON_AddStringToObject(l, links[i].k, buf);
    }
    return root;
}

static void add_bound(cJSON *o, const char *k, double v) {
    if (isfinite(v))
        cJSON_AddNumberToObject(o, k, v);
    else
        cJSON_AddNullToObject(o, k); /* unbounded */
}

cJSON *api_model_json(void) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    cJSON *arr = cJSON_AddArrayToObject(root, "parameters");
    size_t n;
    const dt_param_info *t = dt_param_table(&n);
    for (size_t i = 0; i < n; i++) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "path", t[i].path);
        cJSON_AddStringToObject(o, "unit", t[i].unit);
        if (isnan(t[i].def))
            cJSON_AddStringToObject(o, "default", "balanced");
        else
            cJSON_AddNumberToObject(o, "default", t[i].def);
        add_bound(o, "min", t[i].min);
        add_bound(o, "max", t[i].max);
        cJSON_AddBoolToObject(o, "min_open", t[i].min_open);
        cJSON_AddBoolToObject(o, "max_open", t[i].max_open);
        cJSON_AddStringToObject(o, "kind", t[i].kind == DT_INT ? "integer" : "real");
        cJSON_AddStringToObject(o, "description", t[i].description);
        cJSON_AddItemToArray(arr, o);
    }
    cJSON *sc = cJSON_AddArrayToObject(root, "scenarios");
    for (int s = 0; s < DT_NSCENARIOS; s++) {
        dt_params p;
        dt_params_scenario(&p, (dt_scenario)s);
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "name", dt_scenario_name((dt_scenario)s));
        cJSON *d = cJSON_AddArrayToObject(o, "defects");
        if (p.defects.local_on) cJSON_AddItemToArray(d, cJSON_CreateString("local"));
        if (p.defects.profile_on) cJSON_AddItemToArray(d, cJSON_CreateString("profile"));
        cJSON_AddItemToArray(sc, o);
    }
    cJSON *sg = cJSON_AddArrayToObject(root, "signals");
    const dt_signal_info *sig = dt_signal_table();
    for (int i = 0; i < DT_NSIGNALS; i++) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "name", sig[i].name);
        cJSON_AddStringToObject(o, "unit", sig[i].unit);
        cJSON_AddStringToObject(o, "sensor", dt_sensor_name(sig[i].sensor));
        char what[160];
        dt_signal_describe(i, what, sizeof what);
        cJSON_AddStringToObject(o, "description", what);
        cJSON_AddItemToArray(sg, o);
    }
    dt_job def;
    dt_job_default(&def);
    cJSON *so = cJSON_AddObjectToObject(root, "solver");
    cJSON *ms = cJSON_AddArrayToObject(so, "methods");
    cJSON_AddItemToArray(ms, cJSON_CreateString(dt_method_name(DT_METHOD_ROSENBROCK)));
    cJSON_AddItemToArray(ms, cJSON_CreateString(dt_method_name(DT_METHOD_RK4)));
    cJSON *sd = cJSON_AddObjectToObject(so, "defaults");
    cJSON_AddStringToObject(sd, "method", dt_method_name(def.solver.method));
    cJSON_AddNumberToObject(sd, "rtol", def.solver.rtol);
    cJSON_AddNumberToObject(sd, "atol", def.solver.atol);
    cJSON_AddNumberToObject(sd, "step", def.solver.step);
    cJSON_AddNumberToObject(sd, "max_steps", def.solver.max_steps);
    cJSON *od = cJSON_AddObjectToObject(root, "output");
    cJSON_AddNumberToObject(od, "duration", def.output.duration);
    cJSON_AddNumberToObject(od, "discard", def.output.discard);
    cJSON_AddNumberToObject(od, "sample_rate", def.output.sample_rate);
    cJSON_AddBoolToObject(od, "anti_alias", def.output.anti_alias != 0);
    cJSON *w = cJSON_AddArrayToObject(root, "windows");
    for (int i = DT_WIN_HANN; i <= DT_WIN_FLATTOP; i++)
        cJSON_AddItemToArray(w, cJSON_CreateString(dt_window_name((dt_window)i)));
    cJSON *scl = cJSON_AddArrayToObject(root, "scales");
    cJSON_AddItemToArray(scl, cJSON_CreateString("linear"));
    cJSON_AddItemToArray(scl, cJSON_CreateString("db"));
    return root;
}

cJSON *api_modal_json(const dt_mode *modes, size_t n_osc, size_t n_real) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    cJSON *a = cJSON_AddArrayToObject(root, "modes");
    for (size_t i = 0; i < n_osc; i++) {
        cJSON *o = cJSON_CreateObject();
        cJSON_AddNumberToObject(o, "freq_hz", modes[i].freq_hz);
        cJSON_AddNumberToObject(o, "damping_ratio", modes[i].damping_ratio);
        cJSON_AddNumberToObject(o, "re", modes[i].re);
        cJSON_AddNumberToObject(o, "im", modes[i].im);
        cJSON_AddItemToArray(a, o);
    }
    cJSON *r = cJSON_AddArrayToObject(root, "real_eigenvalues");
    for (size_t i = n_osc; i < n_osc + n_real; i++)
        cJSON_AddItemToArray(r, cJSON_CreateNumber(modes[i].re));
    return root;
}

/* ---- large arrays by hand --------------------------------------------------------------- */

/* Appends s as a JSON string (quotes and escapes) at o; returns the new end. o must hold
 * 6*strlen(s)+2 bytes. */
static char *put_jstr(char *o, const char *s) {
    *o++ = '"';
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        if (*p == '"' || *p == '\\') {
            *o++ = '\\';
            *o++ = (char)*p;
        } else if (*p < 0x20) {
            o += sprintf(o, "\\u%04x", *p);
        } else {
            *o++ = (char)*p;
        }
    }
    *o++ = '"';
    return o;
}

static char *put_lit(char *o, const char *s) {
    size_t n = strlen(s);
    memcpy(o, s, n);
    return o + n;
}

/* The opening {"name":...,"unit":... of a signal or spectrum object. */
static char *put_head(char *o, const char *name, const char *unit) {
    o = put_lit(o, "{\"name\":");
    o = put_jstr(o, name ? name : "");
    o = put_lit(o, ",\"unit\":");
    return put_jstr(o, unit ? unit : "");
}

static size_t jstr_cap(const char *s) {
    return 6 * strlen(s ? s : "") + 2;
}

/* The decimal digits of v (what api_fmt_double writes for a whole number below 1e15). */
static char *put_u64(char *o, uint64_t v) {
    char t[24];
    char *e = t + sizeof t, *p = e;
    do {
        *--p = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    memcpy(o, p, (size_t)(e - p));
    return o + (e - p);
}

/* Bins [k0, k1) of nbins at k*df inside [fmin, fmax]. */
static void band_of(double df, size_t nbins, double fmin, double fmax, size_t *k0, size_t *k1) {
    *k0 = *k1 = 0;
    if (df > 0 && nbins) {
        double a = fmin > 0 ? ceil(fmin / df - 1e-9) : 0;
        double b = fmax >= 0 ? floor(fmax / df + 1e-9) + 1 : 0;
        if (a < (double)nbins)
            *k0 = (size_t)a;
        else
            *k0 = nbins;
        *k1 = b < (double)nbins ? (size_t)b : nbins;
        if (*k1 < *k0) *k1 = *k0;
    }
}

/* The freq array's numbers k*df, k in [k0, k1), comma-separated. */
static char *put_freqs(char *o, double df, size_t k0, size_t k1) {
    /* whole-number bins (df whole: fs a multiple of n) as plain digits, the same text as
     * api_fmt_double's for a whole number under 1e15, several times faster */
    const int whole = df >= 1 && df == floor(df) && (double)k1 * df < 1e15;
    for (size_t k = k0; k < k1; k++) {
        if (k > k0) *o++ = ',';
        if (whole)
            o = put_u64(o, (uint64_t)((double)k * df));
        else
            o += api_fmt_double(o, (double)k * df);
    }
    return o;
}

int api_freq_text_make(api_freq_text *f, double fs, size_t n, double fmin, double fmax) {
    memset(f, 0, sizeof *f);
    f->df = fs / (double)dt_fft_len(n);
    band_of(f->df, dt_spectrum_bins(n), fmin, fmax, &f->k0, &f->k1);
    if (!(f->text = malloc((f->k1 - f->k0) * API_FMT_BUF + 1))) return -1;
    f->len = (size_t)(put_freqs(f->text, f->df, f->k0, f->k1) - f->text);
    return 0;
}

void api_freq_text_free(api_freq_text *f) {
    free(f->text);
    memset(f, 0, sizeof *f);
}

static char *spectrum_json(const char *name, const char *unit, dt_window w, int db, double df,
                           const float *amp, size_t nbins, double fmin, double fmax,
                           const dt_peak *peaks, size_t npeaks, const api_freq_text *freq,
                           const double *band, size_t *len) {
    size_t k0, k1; /* bins [k0, k1) */
    band_of(df, nbins, fmin, fmax, &k0, &k1);
    size_t cap = 256 + jstr_cap(name) + jstr_cap(unit) + (k1 - k0) * (2 * API_FMT_BUF) +
                 npeaks * (3 * API_FMT_BUF + sizeof peaks[0].label * 6 + 64) +
                 (band ? 2 * API_FMT_BUF + 32 : 0);
    char *buf = malloc(cap), *o = buf;
    if (!buf) return NULL;
    o = put_head(o, name, unit);
    o = put_lit(o, ",\"window\":");
    o = put_jstr(o, dt_window_name(w));
    o = put_lit(o, db ? ",\"scale\":\"db\",\"df\":" : ",\"scale\":\"linear\",\"df\":");
    o += api_fmt_double(o, df);
    o = put_lit(o, ",\"freq\":[");
    if (freq && freq->text && freq->df == df && freq->k0 == k0 && freq->k1 == k1) {
        memcpy(o, freq->text, freq->len);
        o += freq->len;
    } else {
        o = put_freqs(o, df, k0, k1);
    }
    o = put_lit(o, "],\"amplitude\":[");
    for (size_t k = k0; k < k1; k++) {
        if (k > k0) *o++ = ',';
        o += api_fmt_float(o, amp[k]);
    }
    o = put_lit(o, "],\"peaks\":[");
    for (size_t i = 0; i < npeaks; i++) {
        if (i) *o++ = ',';
        o = put_lit(o, "{\"freq\":");
        o += api_fmt_double(o, peaks[i].freq);
        o = put_lit(o, ",\"amplitude\":");
        o += api_fmt_float(o, (float)peaks[i].amplitude);
        o = put_lit(o, ",\"label\":");
        char lab[sizeof peaks[i].label + 1];
        memcpy(lab, peaks[i].label, sizeof peaks[i].label);
        lab[sizeof peaks[i].label] = '\0';
        if (lab[0])
            o = put_jstr(o, lab);
        else
            o = put_lit(o, "null");
        *o++ = '}';
    }
    *o++ = ']';
    if (band) {
        o = put_lit(o, ",\"transition_band\":[");
        o += api_fmt_double(o, band[0]);
        *o++ = ',';
        o += api_fmt_double(o, band[1]);
        *o++ = ']';
    }
    o = put_lit(o, "}");
    *o = '\0';
    if (len) *len = (size_t)(o - buf);
    return buf;
}

char *api_spectrum_json(const char *name, const char *unit, dt_window w, int db, double df,
                        const float *amp, size_t nbins, double fmin, double fmax,
                        const dt_peak *peaks, size_t npeaks, size_t *len) {
    return spectrum_json(name, unit, w, db, df, amp, nbins, fmin, fmax, peaks, npeaks, NULL, NULL,
                         len);
}

char *api_spectrum_text_freq(const char *name, const char *unit, dt_window w, int db, double fs,
                             size_t n, const float *amp_linear, double fmin, double fmax,
                             const dt_kinematics *kin, const api_freq_text *freq, size_t *len) {
    return api_spectrum_text_band(name, unit, w, db, fs, n, amp_linear, fmin, fmax, kin, freq, NULL,
                                  len);
}

char *api_spectrum_text_band(const char *name, const char *unit, dt_window w, int db, double fs,
                             size_t n, const float *amp_linear, double fmin, double fmax,
                             const dt_kinematics *kin, const api_freq_text *freq,
                             const double *band, size_t *len) {
    size_t nb = dt_spectrum_bins(n);
    double df = fs / (double)dt_fft_len(n);
    double *wide = malloc(nb * sizeof *wide);
    float *scaled = db ? malloc(nb * sizeof *scaled) : NULL;
    if (!wide || (db && !scaled)) {
        free(wide);
        free(scaled);
        return NULL;
    }
    for (size_t k = 0; k < nb; k++)
        wide[k] = (double)amp_linear[k];
    dt_peak peaks[API_SPECTRUM_PEAKS];
    size_t np = dt_spectrum_peaks(wide, nb, df, fmin, fmax, kin, API_PEAK_MIN_REL, peaks,
                                  API_SPECTRUM_PEAKS);
    if (db) {
        for (size_t k = 0; k < nb; k++)
            scaled[k] = (float)dt_db(wide[k]);
        for (size_t i = 0; i < np; i++)
            peaks[i].amplitude = (double)(float)dt_db(peaks[i].amplitude);
    }
    char *txt = spectrum_json(name, unit, w, db, df, db ? scaled : amp_linear, nb, fmin, fmax,
                              peaks, np, freq, band, len);
    free(wide);
    free(scaled);
    return txt;
}

char *api_spectrum_text(const char *name, const char *unit, dt_window w, int db, double fs,
                        size_t n, const float *amp_linear, double fmin, double fmax,
                        const dt_kinematics *kin, size_t *len) {
    return api_spectrum_text_freq(name, unit, w, db, fs, n, amp_linear, fmin, fmax, kin, NULL, len);
}

static void clip_range(size_t n, size_t *from, size_t *to, size_t *step) {
    if (*step < 1) *step = 1;
    if (*to > n) *to = n;
    if (*from > *to) *from = *to;
}

char *api_signal_csv(const char *name, double t0, double fs, const float *x, size_t n, size_t from,
                     size_t to, size_t step, size_t *len) {
    clip_range(n, &from, &to, &step);
    size_t rows = (to - from + step - 1) / step;
    size_t cap = 16 + jstr_cap(name) + rows * (2 * API_FMT_BUF + 2);
    char *buf = malloc(cap), *o = buf;
    if (!buf) return NULL;
    o = put_lit(o, "t,");
    o = put_lit(o, name ? name : "");
    *o++ = '\n';
    for (size_t k = from; k < to; k += step) {
        o += api_fmt_double(o, t0 + (double)k / fs);
        *o++ = ',';
        o += api_fmt_float(o, x[k]);
        *o++ = '\n';
    }
    *o = '\0';
    if (len) *len = (size_t)(o - buf);
    return buf;
}

char *api_signal_json(const char *name, const char *unit, double t0, double fs, const float *x,
                      size_t n, size_t from, size_t to, size_t step, size_t *len) {
    clip_range(n, &from, &to, &step);
    size_t rows = (to - from + step - 1) / step;
    size_t cap = 256 + jstr_cap(name) + jstr_cap(unit) + rows * (2 * API_FMT_BUF + 2);
    char *buf = malloc(cap), *o = buf;
    if (!buf) return NULL;
    o = put_head(o, name, unit);
    o = put_lit(o, ",\"t0\":");
    o += api_fmt_double(o, t0 + (double)from / fs);
    o = put_lit(o, ",\"dt\":");
    o += api_fmt_double(o, (double)step / fs);
    o += sprintf(o, ",\"n\":%zu,\"t\":[", rows);
    for (size_t k = from; k < to; k += step) {
        if (k > from) *o++ = ',';
        o += api_fmt_double(o, t0 + (double)k / fs);
    }
    o = put_lit(o, "],\"values\":[");
    for (size_t k = from; k < to; k += step) {
        if (k > from) *o++ = ',';
        o += api_fmt_float(o, x[k]);
    }
    o = put_lit(o, "]}");
    *o = '\0';
    if (len) *len = (size_t)(o - buf);
    return buf;
}
