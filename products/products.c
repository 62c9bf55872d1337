/* products: see products.h. jp_make's order is the worker's of before: the TSA copies, then
 * per kept signal its record and spectrum (stop asked before each), then the summary and its
 * diagnostics (stop asked before each signal), then the text and the indicator vector read
 * back from it (cJSON prints 15 digits when they come within an ulp, so the text is what
 * every reader sees, and a study's table is read from it). */
#include "products.h"
#include "api_study_data.h"
#include "spectra.h"
#include <stdlib.h>
#include <string.h>

void jp_spectrum_f32(dt_spectrum_plan *plan, const double *x, size_t nbins, double *amp,
                     float *out) {
    dt_spectrum_exec(plan, x, DT_WIN_HANN, amp);
    for (size_t k = 0; k < nbins; k++)
        out[k] = (float)amp[k];
}

int jp_summary(const api_request *req, const dt_result *res, dt_diag_plan *p_rec,
               dt_diag_plan *const p_tsa[DT_NSHAFTS], int (*stop)(void *ctx), void *ctx,
               cJSON **out) {
    *out = NULL;
    cJSON *sum = p_rec ? api_summary_json(req, res) : NULL;
    if (!sum) return -1;
    int dg = api_summary_diagnose_until(sum, req, res, p_rec, p_tsa, stop, ctx);
    if (dg != 0) {
        cJSON_Delete(sum);
        return dg == 1 ? JP_STOPPED : -1;
    }
    *out = sum;
    return 0;
}

/* Per kept signal its float32 record and Hann spectrum into p. 0, JP_STOPPED, -1. */
static int make_records(const dt_result *res, const jp_opts *o, job_products *p) {
    const size_t n = p->n, nb = p->nbins;
    p->records = malloc((size_t)DT_NSIGNALS * n * sizeof(float));
    p->spectra = malloc((size_t)DT_NSIGNALS * nb * sizeof(float));
    double *amp = malloc(nb * sizeof *amp);
    dt_spectrum_plan *plan = jp_spectrum_plan_new(n); /* one plan for the 51 signals */
    int ret = -1;
    if (!p->records || !p->spectra || !amp || !plan) goto done;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (!(o->keep >> s & 1)) continue; /* not kept: no record, no spectrum */
        if (o->stop && o->stop(o->ctx)) {
            ret = JP_STOPPED;
            goto done;
        }
        const double *x = dt_result_signal(res, s);
        float *rec = p->records + (size_t)s * n;
        for (size_t i = 0; i < n; i++)
            rec[i] = (float)x[i];
        jp_spectrum_f32(plan, x, nb, amp, p->spectra + (size_t)s * nb);
    }
    ret = 0;
done:
    if (plan) jp_spectrum_plan_free(plan);
    free(amp);
    return ret;
}

int jp_make(const api_request *req, const dt_result *res, const jp_opts *o, job_products *p) {
    memset(p, 0, sizeof *p);
    p->n = res->n;
    p->nbins = dt_spectrum_bins(res->n);
    p->t0 = res->t0;
    p->fs = res->fs;
    p->keep = o->what == JP_RECORDS ? o->keep : 0;
    dt_diag_plan *p_rec = jp_diag_plan_new(res->n), *p_tsa[DT_NSHAFTS] = {NULL, NULL};
    int ret = p_rec ? 0 : -1;
    for (int h = 0; h < DT_NSHAFTS && ret == 0; h++) {
        const dt_tsa_set *t = &res->tsa[h];
        if (!t->data) continue;
        p_tsa[h] = jp_diag_plan_new(t->points);
        if (!p_tsa[h]) ret = -1;
        if (ret || o->what != JP_RECORDS) continue;
        float *f = malloc((size_t)DT_NSIGNALS * t->points * sizeof *f);
        if (!f) {
            ret = -1;
            continue;
        }
        for (size_t i = 0; i < (size_t)DT_NSIGNALS * t->points; i++)
            f[i] = (float)t->data[i];
        p->tsa[h] = (jp_tsa){t->revolutions, t->points, f};
    }
    if (ret == 0 && o->what == JP_RECORDS) ret = make_records(res, o, p);
    if (ret == 0) ret = jp_summary(req, res, p_rec, p_tsa, o->stop, o->ctx, &p->summary);
    if (ret == 0 && !(p->summary_text = cJSON_PrintUnformatted(p->summary))) ret = -1;
    if (ret == 0) {
        cJSON *back = api_json_parse(p->summary_text, strlen(p->summary_text), NULL);
        p->ind = back ? malloc(API_IND_VECTOR * sizeof *p->ind) : NULL;
        if (p->ind) api_indicator_vector(back, p->ind);
        cJSON_Delete(back);
    }
    jp_diag_plan_free(p_rec);
    for (int h = 0; h < DT_NSHAFTS; h++)
        jp_diag_plan_free(p_tsa[h]);
    return ret;
}

void jp_clear(job_products *p) {
    cJSON_Delete(p->summary);
    free(p->summary_text);
    free(p->ind);
    free(p->records);
    free(p->spectra);
    for (int h = 0; h < DT_NSHAFTS; h++)
        free(p->tsa[h].data);
    memset(p, 0, sizeof *p);
}
