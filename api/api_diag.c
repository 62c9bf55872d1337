/* The JSON of the diagnostics (API.md, section Diagnostics): the TSA indicators added to
 * summary.indicators, the /tsa and /lines objects (the comparison: api_detect_json.c).
 * Arrays of numbers are written with api_fmt_float / api_fmt_double into raw cJSON members
 * (cJSON's own printing is slow and does not round-trip floats by its shortest text). */
#include "api.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const api_record_indicators[API_NRECORD_IND] = {"rms",   "peak",     "p2p",
                                                            "crest", "kurtosis", "env_fp"};
const char *const api_tsa_indicators[API_NTSA_IND] = {"fm0", "fm4", "m6a", "m8a",     "na4",
                                                      "nb4", "er",  "ser", "na4_star"};

static void add_num(cJSON *o, const char *key, double v) {
    if (isfinite(v))
        cJSON_AddNumberToObject(o, key, v);
    else
        cJSON_AddNullToObject(o, key);
}

cJSON *api_tsa_indicators_json(const dt_tsa_indicators *t) {
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    cJSON_AddNumberToObject(o, "revolutions", (double)t->revolutions);
    cJSON_AddNumberToObject(o, "points", (double)t->points);
    const double v[] = {t->fm0, t->fm4, t->m6a, t->m8a,           t->na4,
                        t->nb4, t->er,  t->ser, t->peak_angle_deg};
    const char *k[] = {"fm0", "fm4", "m6a", "m8a", "na4", "nb4", "er", "ser", "peak_angle_deg"};
    for (int i = 0; i < 9; i++)
        add_num(o, k[i], t->ok ? v[i] : NAN);
    if (t->ok)
        cJSON_AddNumberToObject(o, "tooth", t->tooth);
    else {
        cJSON_AddNullToObject(o, "tooth");
        cJSON_AddStringToObject(o, "reason", t->reason);
    }
    return o;
}

void api_summary_add_diag(cJSON *summary, const dt_signal_diag *diag) {
    cJSON *ind = cJSON_GetObjectItemCaseSensitive(summary, "indicators");
    if (!ind) return;
    const dt_signal_info *sig = dt_signal_table();
    for (int s = 0; s < DT_NSIGNALS; s++) {
        cJSON *o = cJSON_GetObjectItemCaseSensitive(ind, sig[s].name);
        if (!o) continue;
        add_num(o, "p2p", diag[s].rec.p2p);
        add_num(o, "skewness", diag[s].rec.skewness);
        add_num(o, "env_fp", diag[s].env_fp);
        for (int h = 0; h < DT_NSHAFTS; h++)
            cJSON_AddItemToObject(o, dt_shaft_name(h), api_tsa_indicators_json(&diag[s].tsa[h]));
    }
}

/* "[v,v,...]" of n floats (as float), or of doubles when d is given. Returns new memory. */
static char *num_array(const float *f, const double *d, size_t n) {
    char *buf = malloc(n * 26 + 3 + API_FMT_BUF), *o = buf;
    if (!buf) return NULL;
    *o++ = '[';
    for (size_t i = 0; i < n; i++) {
        if (i) *o++ = ',';
        o += f ? api_fmt_float(o, f[i]) : api_fmt_double(o, d[i]);
    }
    *o++ = ']';
    *o = 0;
    return buf;
}

static int add_raw_array(cJSON *o, const char *key, const float *f, const double *d, size_t n) {
    char *a = num_array(f, d, n);
    if (!a) return -1;
    cJSON_AddRawToObject(o, key, a);
    free(a);
    return 0;
}

char *api_tsa_text(const char *name, const char *unit, int shaft, long revolutions, size_t N,
                   const float *tsa, const float *residual, const float *difference,
                   const dt_tsa_indicators *ind, int csv, size_t *len) {
    char *out = NULL;
    if (csv) {
        size_t cap = 64 + N * (4 * API_FMT_BUF + 4);
        char *o = out = malloc(cap);
        if (!out) return NULL;
        o += snprintf(o, cap, "angle_deg,tsa,residual,difference\n");
        for (size_t k = 0; k < N; k++) {
            o += api_fmt_double(o, 360.0 * (double)k / (double)N);
            *o++ = ',';
            o += api_fmt_float(o, tsa[k]);
            *o++ = ',';
            o += api_fmt_float(o, residual[k]);
            *o++ = ',';
            o += api_fmt_float(o, difference[k]);
            *o++ = '\n';
        }
        *o = 0;
        *len = (size_t)(o - out);
        return out;
    }
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    cJSON_AddStringToObject(root, "name", name);
    cJSON_AddStringToObject(root, "unit", unit);
    cJSON_AddStringToObject(root, "shaft", dt_shaft_name(shaft));
    cJSON_AddNumberToObject(root, "revolutions", (double)revolutions);
    cJSON_AddNumberToObject(root, "points", (double)N);
    double *ang = malloc(N * sizeof *ang);
    int bad = !ang;
    if (ang) {
        for (size_t k = 0; k < N; k++)
            ang[k] = 360.0 * (double)k / (double)N;
        bad |= add_raw_array(root, "angle_deg", NULL, ang, N);
    }
    free(ang);
    bad |= add_raw_array(root, "tsa", tsa, NULL, N);
    bad |= add_raw_array(root, "residual", residual, NULL, N);
    bad |= add_raw_array(root, "difference", difference, NULL, N);
    cJSON_AddItemToObject(root, "indicators", api_tsa_indicators_json(ind));
    if (!bad) out = cJSON_PrintUnformatted(root);
    cJSON_Delete(root);
    if (out) *len = strlen(out);
    return out;
}

cJSON *api_lines_json(const char *name, const char *unit, const dt_line *lines, size_t n) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    cJSON_AddStringToObject(root, "name", name);
    cJSON_AddStringToObject(root, "unit", unit);
    cJSON *arr = cJSON_AddArrayToObject(root, "lines");
    for (size_t i = 0; i < n; i++) {
        cJSON *l = cJSON_CreateObject();
        cJSON_AddStringToObject(l, "label", lines[i].label);
        cJSON_AddNumberToObject(l, "order", lines[i].order);
        cJSON_AddNumberToObject(l, "freq", lines[i].freq);
        add_num(l, "amplitude", lines[i].amplitude);
        cJSON_AddItemToArray(arr, l);
    }
    return root;
}

int api_compare_kinematics_match(const cJSON *a, const cJSON *b) {
    const char *k[] = {"fp", "fw", "fm", "fe"};
    const cJSON *ka = cJSON_GetObjectItemCaseSensitive(a, "kinematics");
    const cJSON *kb = cJSON_GetObjectItemCaseSensitive(b, "kinematics");
    for (int i = 0; i < 4; i++) {
        const cJSON *x = cJSON_GetObjectItemCaseSensitive(ka, k[i]);
        const cJSON *y = cJSON_GetObjectItemCaseSensitive(kb, k[i]);
        if (!cJSON_IsNumber(x) || !cJSON_IsNumber(y)) return 0;
        if (fabs(x->valuedouble - y->valuedouble) > 1e-9 * fabs(x->valuedouble)) return 0;
    }
    const cJSON *fa = cJSON_GetObjectItemCaseSensitive(a, "sample_rate");
    const cJSON *fb = cJSON_GetObjectItemCaseSensitive(b, "sample_rate");
    return cJSON_IsNumber(fa) && cJSON_IsNumber(fb) && fa->valuedouble == fb->valuedouble;
}

int api_summary_diagnose_until(cJSON *summary, const api_request *r, const dt_result *res,
                               dt_diag_plan *p_rec, dt_diag_plan *const p_tsa[DT_NSHAFTS],
                               int (*stop)(void *ctx), void *ctx) {
    dt_signal_diag *d = malloc((size_t)DT_NSIGNALS * sizeof *d);
    if (!d) return -1;
    dt_kinematics kin;
    dt_kinematics_of(&r->job.params, &kin);
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (stop && stop(ctx)) {
            free(d);
            return 1;
        }
        dt_diag_signal(res, &kin, s, p_rec, p_tsa, &d[s]);
    }
    api_summary_add_diag(summary, d);
    free(d);
    return 0;
}

int api_summary_diagnose(cJSON *summary, const api_request *r, const dt_result *res,
                         dt_diag_plan *p_rec, dt_diag_plan *const p_tsa[DT_NSHAFTS]) {
    return api_summary_diagnose_until(summary, r, res, p_rec, p_tsa, NULL, NULL);
}
