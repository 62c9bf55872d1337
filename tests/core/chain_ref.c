/* chain_ref: see chain_ref.h (the design: the order-domain differentiation and why W is
 * periodic). FFTW directly for the transforms (single-threaded test code: the planner is
 * called from one thread). */
#include "chain_ref.h"
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int chain_ref_covers(int s) {
    return (s >= DT_SIG_VEL && s < DT_SIG_ACC + 13) || s == DT_SIG_DTE;
}

int chain_ref_band_limit(const double *v, const double *dv, size_t Np, double f, int differentiate,
                         size_t N, double *out) {
    const size_t M = (N - 1) / 2; /* the largest order below N/2 */
    if (Np < 8 || N < 8 || M > Np / 2 || !(f > 0)) return -1;
    double *w = fftw_alloc_real(Np > N ? Np : N);
    fftw_complex *C = fftw_alloc_complex(Np / 2 + 1), *B = fftw_alloc_complex(N / 2 + 1);
    int rc = -1;
    if (!w || !C || !B) goto done;
    /* V(1): the cubic Hermite of the last two points and their slopes dV/dphi = dv/f,
     * carried one point on (at t = 2 of the basis: 5, 2, -4, 4). The first-order step
     * v + h dv moved ser by 0.1 % (V'' h^2/2, a jerk of 10 kHz modes); this and a quadratic
     * or Adams-Bashforth 2 step agree to 0.005 %. */
    const double h = 1.0 / ((double)Np * f);
    const double D = 5 * v[Np - 2] + 2 * h * dv[Np - 2] - 4 * v[Np - 1] + 4 * h * dv[Np - 1] - v[0];
    for (size_t k = 0; k < Np; k++)
        w[k] = v[k] - D * (double)k / (double)Np;
    fftw_plan pf = fftw_plan_dft_r2c_1d((int)Np, w, C, FFTW_ESTIMATE);
    if (!pf) goto done;
    fftw_execute(pf);
    fftw_destroy_plan(pf);
    memset(B, 0, (N / 2 + 1) * sizeof *B);
    const double inv = 1.0 / (double)Np;
    for (size_t m = 0; m <= M; m++) {
        const double re = C[m][0] * inv, im = C[m][1] * inv, wm = 2 * M_PI * (double)m;
        if (differentiate) { /* c_m(A) = 2 pi i m f c_m(W); c_0(A) = f D */
            B[m][0] = m ? -wm * f * im : f * D;
            B[m][1] = m ? wm * f * re : 0;
        } else { /* c_m(V) = c_m(W) + D c_m(phi) */
            B[m][0] = m ? re : re + 0.5 * D;
            B[m][1] = m ? im + D / wm : 0;
        }
    }
    fftw_plan pb = fftw_plan_dft_c2r_1d((int)N, B, w, FFTW_ESTIMATE);
    if (!pb) goto done;
    fftw_execute(pb); /* unnormalised: w[k] = sum over the Hermitian bins of B[m] e^{+...} */
    fftw_destroy_plan(pb);
    memcpy(out, w, N * sizeof *out);
    rc = 0;
done:
    fftw_free(w);
    fftw_free(C);
    fftw_free(B);
    return rc;
}

static int fail(char *err, size_t len, const char *msg, const char *detail) {
    if (err && len) snprintf(err, len, "%s%s", msg, detail ? detail : "");
    return -1;
}

typedef struct {
    char *buf;
    size_t len;
} first_issue;

static void on_issue(const char *path, const char *message, void *ctx) {
    first_issue *f = ctx;
    if (f->buf[0] == 0) snprintf(f->buf, f->len, "%s: %s", path, message);
}

int chain_ref_make(const dt_job *job, int mult, int keep_hi, chain_ref *ref, char *err,
                   size_t errlen) {
    memset(ref, 0, sizeof *ref);
    ref->mult = mult;
    dt_job hj = *job;
    hj.output.sample_rate *= mult;
    hj.output.anti_alias = 0;
    hj.output.noise.on = 0;
    hj.output.skip_tsa = 0;
    char e[256] = "";
    first_issue fi = {e, sizeof e};
    if (dt_job_check(&hj, on_issue, &fi))
        return fail(err, errlen, "the high-rate job is invalid: ", e);
    if (dt_simulate(&hj, NULL, &ref->hi, e, sizeof e) != DT_OK)
        return fail(err, errlen, "the high-rate run failed: ", e);
    const dt_result *hi = ref->hi;
    const size_t n = dt_job_nsamples(job);
    const int th12 = dt_signal_find("theta12_dot"), th21 = dt_signal_find("theta21_dot");
    const double ratio = job->params.gear.Z21 / job->params.gear.Z12; /* dte = th12 + ratio th21 */
    int rc = 0;
    for (int h = 0; h < DT_NSHAFTS && rc == 0; h++) {
        const dt_tsa_set *t = &hi->tsa[h];
        chain_ref_tsa *o = &ref->tsa[h];
        long first = 0, hfirst = 0;
        const long R =
            dt_tsa_revolutions(t->f, job->output.discard, job->output.sample_rate, n, &first);
        dt_tsa_revolutions(t->f, hi->t0, hi->fs, hi->n, &hfirst);
        o->f = t->f;
        o->Z = t->Z;
        o->points = dt_tsa_points(t->f, job->output.sample_rate);
        o->revolutions = R;
        if (R < 2) continue; /* the job has no TSA on this shaft either */
        if (!t->data || t->revolutions != R || hfirst != first) {
            rc =
                fail(err, errlen, "the high-rate run does not average the job's revolutions", NULL);
            break;
        }
        const size_t N = o->points, Np = t->points;
        o->data = malloc((size_t)DT_NSIGNALS * N * sizeof *o->data);
        double *ddte = malloc(Np * sizeof *ddte);
        if (!o->data || !ddte) {
            free(ddte);
            rc = fail(err, errlen, "out of memory", NULL);
            break;
        }
        for (size_t i = 0; i < (size_t)DT_NSIGNALS * N; i++)
            o->data[i] = NAN;
        const double *a12 = dt_result_tsa(hi, h, th12), *a21 = dt_result_tsa(hi, h, th21);
        for (size_t k = 0; k < Np; k++)
            ddte[k] = a12[k] + ratio * a21[k];
        for (int j = 0; j < 13 && rc == 0; j++) {
            const double *v = dt_result_tsa(hi, h, DT_SIG_VEL + j);
            const double *a = dt_result_tsa(hi, h, DT_SIG_ACC + j);
            double *ov = o->data + (size_t)(DT_SIG_VEL + j) * N;
            double *oa = o->data + (size_t)(DT_SIG_ACC + j) * N;
            if (chain_ref_band_limit(v, a, Np, t->f, 0, N, ov) ||
                chain_ref_band_limit(v, a, Np, t->f, 1, N, oa))
                rc = fail(err, errlen, "band limit: bad sizes or out of memory", NULL);
        }
        if (rc == 0 && chain_ref_band_limit(dt_result_tsa(hi, h, DT_SIG_DTE), ddte, Np, t->f, 0, N,
                                            o->data + (size_t)DT_SIG_DTE * N))
            rc = fail(err, errlen, "band limit: bad sizes or out of memory", NULL);
        free(ddte);
    }
    if (!keep_hi || rc) {
        dt_result_free(ref->hi);
        ref->hi = NULL;
    }
    return rc;
}

void chain_ref_free(chain_ref *ref) {
    if (!ref) return;
    dt_result_free(ref->hi);
    for (int h = 0; h < DT_NSHAFTS; h++)
        free(ref->tsa[h].data);
    memset(ref, 0, sizeof *ref);
}
