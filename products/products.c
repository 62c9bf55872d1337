/* products: see products.h. jp_make's order is the worker's of before: the TSA copies, then
 * per kept signal its record and spectrum (stop asked before each), then the summary and its
 * diagnostics (stop asked before each signal), then the text and the indicator vector read
 * back from it (cJSON prints 15 digits when they come within an ulp, so the text is what
 * every reader sees, and a study's table is read from it). With more threads (drivetrain
 * run's writers) the same tasks are taken from an atomic counter, the summary first: each
 * task writes only its own part of the products, so the bytes do not depend on the order. */
#include "products.h"
#include "api_study_data.h"
#include "spectra.h"
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

void jp_spectrum_f32(dt_spectrum_plan *plan, const double *x, size_t nbins, double *amp,
                     float *out) {
    dt_spectrum_exec(plan, x, DT_WIN_HANN, amp);
    for (size_t k = 0; k < nbins; k++)
        out[k] = (float)amp[k];
}

/* The summary with its diagnostics (p_rec of res->n points, p_tsa[h] of res->tsa[h].points
 * or NULL), new in *out. 0, JP_STOPPED (stop said so before a signal), -1 out of memory. */
static int make_summary(const api_request *req, const dt_result *res, dt_diag_plan *p_rec,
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

size_t jp_buf_size(size_t n, const size_t tsa_points[DT_NSHAFTS]) {
    size_t floats = (size_t)DT_NSIGNALS * dt_spectrum_bins(n);
    for (int h = 0; h < DT_NSHAFTS; h++)
        floats += (size_t)DT_NSIGNALS * tsa_points[h];
    return floats * sizeof(float);
}

/* The TSA copies as float32 into p (into tsa_buf[h] when given). 0 or -1. */
static int make_tsa(const dt_result *res, float *const tsa_buf[DT_NSHAFTS], job_products *p) {
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const dt_tsa_set *t = &res->tsa[h];
        if (!t->data) continue;
        float *f = tsa_buf[h] ? tsa_buf[h] : malloc((size_t)DT_NSIGNALS * t->points * sizeof *f);
        if (!f) return -1;
        for (size_t i = 0; i < (size_t)DT_NSIGNALS * t->points; i++)
            f[i] = (float)t->data[i];
        p->tsa[h] = (jp_tsa){t->revolutions, t->points, f};
    }
    return 0;
}

/* The makers: tasks from an atomic counter, the TSA copies, one per signal (its record and
 * spectrum, when kept) and the summary; the first failure (or stop) ends them all. */
enum { N_TASKS = DT_NSIGNALS + 2 };
typedef struct {
    const api_request *req;
    const dt_result *res;
    const jp_opts *o;
    job_products *p;
    dt_diag_plan *p_rec, *p_tsa[DT_NSHAFTS];
    float *tsa_buf[DT_NSHAFTS]; /* the TSA's place in o->buf, or NULL */
    int threads, spectra;       /* spectra: per kept signal its spectrum is made */
    atomic_int next, ret;       /* ret: 0, or the first nonzero of a task */
} maker;

typedef struct {
    maker *m;
    dt_spectrum_plan *plan; /* this maker's (spectra only) */
} maker_arg;

/* Signal s's float32 record (JP_RECORDS) and Hann spectrum into p. */
static void make_signal(const maker *m, dt_spectrum_plan *plan, double *amp, int s) {
    job_products *p = m->p;
    const size_t n = p->n, nb = p->nbins;
    const double *x = dt_result_signal(m->res, s);
    if (p->records) {
        float *rec = p->records + (size_t)s * n;
        for (size_t i = 0; i < n; i++)
            rec[i] = (float)x[i];
    }
    jp_spectrum_f32(plan, x, nb, amp, p->spectra + (size_t)s * nb);
}

/* Task t: what it makes (a signal, JP_MADE_TSA or JP_MADE_SUMMARY). Alone: the TSA, the
 * signals, then the summary; with others: the summary (the largest task) first. */
static int task_of(const maker *m, int t) {
    if (m->threads == 1) return t == 0 ? JP_MADE_TSA : t == N_TASKS - 1 ? JP_MADE_SUMMARY : t - 1;
    return t == 0 ? JP_MADE_SUMMARY : t == 1 ? JP_MADE_TSA : t - 2;
}

static void *maker_main(void *arg) {
    maker *m = ((maker_arg *)arg)->m;
    const jp_opts *o = m->o;
    double *amp = m->spectra ? malloc(m->p->nbins * sizeof *amp) : NULL;
    if (m->spectra && !amp) atomic_store(&m->ret, -1);
    for (;;) {
        const int t = atomic_fetch_add(&m->next, 1);
        if (t >= N_TASKS || atomic_load(&m->ret)) break;
        const int what = task_of(m, t);
        int r = 0, made = 1;
        if (what == JP_MADE_SUMMARY) {
            r = make_summary(m->req, m->res, m->p_rec, m->p_tsa, o->stop, o->ctx, &m->p->summary);
        } else if (what == JP_MADE_TSA) {
            made = o->what != JP_SUMMARY;
            if (made) r = make_tsa(m->res, m->tsa_buf, m->p);
        } else if ((made = m->spectra && o->keep >> what & 1)) { /* else no record, spectrum */
            if (o->stop && o->stop(o->ctx))
                r = JP_STOPPED;
            else
                make_signal(m, ((maker_arg *)arg)->plan, amp, what);
        }
        if (!r && made && o->made) r = o->made(o->made_ctx, what, m->p);
        if (r) {
            int zero = 0;
            atomic_compare_exchange_strong(&m->ret, &zero, r);
            break;
        }
    }
    free(amp);
    return NULL;
}

int jp_make(const api_request *req, const dt_result *res, const jp_opts *o, job_products *p) {
    memset(p, 0, sizeof *p);
    p->n = res->n;
    p->nbins = dt_spectrum_bins(res->n);
    p->t0 = res->t0;
    p->fs = res->fs;
    p->keep = o->what != JP_SUMMARY ? o->keep : 0;
    maker m = {.req = req, .res = res, .o = o, .p = p};
    m.threads = o->threads < 1 ? 1 : o->threads > JP_MAX_THREADS ? JP_MAX_THREADS : o->threads;
    m.spectra = o->what == JP_RECORDS || (o->what == JP_SPECTRA && o->keep);
    atomic_init(&m.next, 0);
    atomic_init(&m.ret, 0);
    m.p_rec = jp_diag_plan_new(res->n);
    int ret = m.p_rec ? 0 : -1;
    for (int h = 0; h < DT_NSHAFTS && ret == 0; h++)
        if (res->tsa[h].data && !(m.p_tsa[h] = jp_diag_plan_new(res->tsa[h].points))) ret = -1;
    const size_t n = p->n, nb = p->nbins;
    if (ret == 0 && o->what == JP_RECORDS &&
        !(p->records = malloc((size_t)DT_NSIGNALS * n * sizeof(float))))
        ret = -1;
    size_t pts[DT_NSHAFTS] = {0, 0};
    for (int h = 0; h < DT_NSHAFTS; h++)
        pts[h] = res->tsa[h].data ? res->tsa[h].points : 0;
    if (ret == 0 && o->buf && o->buf_len >= jp_buf_size(n, pts) && o->what != JP_SUMMARY) {
        float *f = o->buf; /* the spectra, then each shaft's TSA */
        p->borrowed = 1;
        p->spectra = m.spectra ? f : NULL;
        f += (size_t)DT_NSIGNALS * nb;
        for (int h = 0; h < DT_NSHAFTS; h++) {
            m.tsa_buf[h] = pts[h] ? f : NULL;
            f += (size_t)DT_NSIGNALS * pts[h];
        }
    } else if (ret == 0 && m.spectra &&
               !(p->spectra = malloc((size_t)DT_NSIGNALS * nb * sizeof(float)))) {
        ret = -1;
    }
    maker_arg args[JP_MAX_THREADS];
    int nargs = 0;
    for (; ret == 0 && nargs < m.threads; nargs++) {
        args[nargs] = (maker_arg){&m, NULL};
        if (!m.spectra) continue;
        args[nargs].plan = o->plans ? o->plans[nargs] : jp_spectrum_plan_new(n);
        if (!args[nargs].plan) ret = -1;
    }
    if (ret == 0) {
        pthread_t th[JP_MAX_THREADS];
        int started = 0;
        for (int i = 1; i < m.threads; i++) /* one that does not start: the others take more */
            if (!pthread_create(&th[started], NULL, maker_main, &args[i])) started++;
        maker_main(&args[0]);
        for (int i = 0; i < started; i++)
            pthread_join(th[i], NULL);
        ret = atomic_load(&m.ret);
    }
    for (int i = 0; i < nargs; i++)
        if (!o->plans && args[i].plan) jp_spectrum_plan_free(args[i].plan);
    if (ret == 0 && !(p->summary_text = cJSON_PrintUnformatted(p->summary))) ret = -1;
    if (ret == 0) {
        cJSON *back = api_json_parse(p->summary_text, strlen(p->summary_text), NULL);
        p->ind = back ? malloc(API_IND_VECTOR * sizeof *p->ind) : NULL;
        if (p->ind) api_indicator_vector(back, p->ind);
        cJSON_Delete(back);
    }
    jp_diag_plan_free(m.p_rec);
    for (int h = 0; h < DT_NSHAFTS; h++)
        jp_diag_plan_free(m.p_tsa[h]);
    return ret;
}

void jp_clear(job_products *p) {
    cJSON_Delete(p->summary);
    free(p->summary_text);
    free(p->ind);
    free(p->records);
    if (!p->borrowed) {
        free(p->spectra);
        for (int h = 0; h < DT_NSHAFTS; h++)
            free(p->tsa[h].data);
    }
    memset(p, 0, sizeof *p);
}
