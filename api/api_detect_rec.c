/* api_detect_rec: the records' draws of api_detect (DIAGNOSTICS.md 7): y = (x - xbar) +
 * sigma*(u - ubar) for rms, peak, p2p, crest and kurtosis, and env_fp's bins of the Hann
 * spectrum of |z_x + sigma*z_u| (z the band's analytic signal) as direct sums over the record,
 * DP draws per pass; the FFT plans api_detect uses. */
#include "api_detect_internal.h"
#include "dt_vector.h"
#include <math.h>
#include <stdlib.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
enum { NR = API_NRECORD_IND, W8 = 8, FLUSH = 512 }; /* W8, FLUSH: env_body */

void api_detect_plan_free(api_detect_plan *p, void (*lock)(int)) {
    if (lock) lock(1);
    if (p->r2c) fftw_destroy_plan(p->r2c);
    if (p->c2r) fftw_destroy_plan(p->c2r);
    if (p->bwd) fftw_destroy_plan(p->bwd);
    if (lock) lock(0);
    fftw_free(p->r), fftw_free(p->c), fftw_free(p->a), fftw_free(p->b);
    memset(p, 0, sizeof *p);
}

int api_detect_plan_make(api_detect_plan *p, size_t n, void (*lock)(int)) {
    memset(p, 0, sizeof *p);
    p->n = n;
    p->r = fftw_malloc(n * sizeof *p->r);
    p->c = fftw_malloc((n / 2 + 1) * sizeof *p->c);
    p->a = fftw_malloc(n * sizeof *p->a);
    p->b = fftw_malloc(n * sizeof *p->b);
    if (!p->r || !p->c || !p->a || !p->b) return -1;
    memset(p->a, 0, n * sizeof *p->a);
    if (lock) lock(1);
    p->r2c = fftw_plan_dft_r2c_1d((int)n, p->r, p->c, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
    p->c2r = fftw_plan_dft_c2r_1d((int)n, p->c, p->r, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
    p->bwd = fftw_plan_dft_1d((int)n, p->a, p->b, FFTW_BACKWARD, FFTW_ESTIMATE);
    if (lock) lock(0);
    return p->r2c && p->c2r && p->bwd ? 0 : -1;
}

int api_detect_envtab_make(envtab *t, const api_detect_kin *kin, size_t n) {
    memset(t, 0, sizeof *t);
    t->n = n, t->np = (n + W8 - 1) / W8 * W8, t->m = dt_fft_len(n);
    const size_t m = t->m, half = m / 2;
    const double fs = kin->fs, df = fs / (double)m;
    size_t k1, k2;
    const int none = dt_envelope_bins(fs, m, kin->band[0], kin->band[1], &k1, &k2);
    t->k1 = k1, t->k2 = k2;
    t->ok = n >= 4 && !none;
    /* the bins of dt_env_fp: |k df - fp| <= df (at most three) inside the spectrum */
    const size_t nb = half + 1;
    long bins[3] = {-1, -1, -1};
    const double lo = floor(kin->fp / df - 1), hi = ceil(kin->fp / df + 1);
    for (double kd = lo < 0 ? 0 : lo; kd <= hi && kd < (double)nb && t->nbins < 3; kd++)
        if (fabs(kd * df - kin->fp) <= df * (1 + 1e-9)) bins[t->nbins++] = (long)kd;
    t->ok &= t->nbins > 0;
    t->tab = calloc(6 * t->np, sizeof *t->tab);
    if (!t->tab) return -1;
    for (size_t i = 0; i < n; i++)
        t->wsum += 0.5 - 0.5 * cos(2 * M_PI * (double)i / (double)n);
    for (int b = 0; b < 3; b++) {
        t->Wc[b] = t->Ws[b] = 0;
        for (size_t i = 0; i < n && bins[b] >= 0; i++) {
            const double w = 0.5 - 0.5 * cos(2 * M_PI * (double)i / (double)n);
            const double ph = 2 * M_PI * (double)(((size_t)bins[b] * i) % m) / (double)m;
            float *o = t->tab + i / W8 * 6 * W8 + i % W8;
            o[2 * b * W8] = (float)(w * cos(ph));
            o[(2 * b + 1) * W8] = (float)(-w * sin(ph));
            t->Wc[b] += (double)o[2 * b * W8];
            t->Ws[b] += (double)o[(2 * b + 1) * W8];
        }
    }
    return 0;
}

void api_detect_rec_parts(api_detect_plan *p, const envtab *t, const double *x, float *xc,
                          float *zr, float *zi) {
    const size_t n = t->n, m = t->m;
    double mean = 0;
    for (size_t i = 0; i < n; i++)
        mean += x[i];
    mean /= (double)n;
    for (size_t i = n; i < t->np; i++)
        xc[i] = zr[i] = zi[i] = 0;
    for (size_t i = 0; i < n; i++)
        xc[i] = (float)(x[i] - mean);
    if (!t->ok) return;
    memcpy(p->r, x, n * sizeof *x);
    if (m > n) memset(p->r + n, 0, (m - n) * sizeof *p->r);
    fftw_execute(p->r2c);
    /* p->a is zero outside the band (plan_make; the backward transform keeps its input) */
    for (size_t k = t->k1; k <= t->k2; k++)
        p->a[k][0] = 2 * p->c[k][0], p->a[k][1] = 2 * p->c[k][1];
    fftw_execute(p->bwd);
    for (size_t i = 0; i < n; i++)
        zr[i] = (float)(p->b[i][0] / (double)m), zi[i] = (float)(p->b[i][1] / (double)m);
}

/* DP draws in one pass (the signal's parts and the table read once for them). u[d]: draw
 * d's bank (u - ubar, zu re, zu im; np each). Per draw: sums of y^2, y^4, the maximum and
 * minimum of y = xc + sig*u, then with env the sum of E = |z + sig*zu| and the 6 sums of E
 * times the table. E's square root is taken in single precision (the record is float32; a
 * relative 6e-8 on each E moves env_fp by far less than a draw does), four lanes at a time. */
DT_VECTOR_CLONES
static void rec_sums_n(size_t np, const float *xc, const float *const u[DP], double sig,
                       double out[DP][4]) {
    const v4d z0 = {0, 0, 0, 0}, sg = {sig, sig, sig, sig};
    v4d m2[DP], m4[DP], mx[DP], mn[DP];
    for (int d = 0; d < DP; d++)
        m2[d] = m4[d] = mx[d] = mn[d] = z0;
    for (size_t i = 0; i < np; i += W) {
        const v4d x = load4(xc + i);
        for (int d = 0; d < DP; d++) {
            const v4d y = x + sg * load4(u[d] + i), y2 = y * y;
            m2[d] += y2;
            m4[d] += y2 * y2;
            mx[d] = select4(y > mx[d], y, mx[d]);
            mn[d] = select4(y < mn[d], y, mn[d]);
        }
    }
    for (int d = 0; d < DP; d++) {
        out[d][0] = lanes_sum(m2[d]);
        out[d][1] = lanes_sum(m4[d]);
        out[d][2] = fmax(fmax(mx[d][0], mx[d][1]), fmax(mx[d][2], mx[d][3]));
        out[d][3] = fmin(fmin(mn[d][0], mn[d][1]), fmin(mn[d][2], mn[d][3]));
    }
}

typedef float v8f __attribute__((vector_size(8 * sizeof(float))));

static inline __attribute__((always_inline)) v8f load8(const float *p) {
    v8f f;
    memcpy(&f, p, sizeof f);
    return f;
}

static inline __attribute__((always_inline)) v8f sqrt8f(v8f q) {
    v4f h[2];
    memcpy(h, &q, sizeof q);
    h[0] = sqrt4f(h[0]), h[1] = sqrt4f(h[1]);
    memcpy(&q, h, sizeof q);
    return q;
}

/* adds the float lanes of v into the double lanes of acc (two vectors of W) */
static inline __attribute__((always_inline)) void flush8(v8f v, v4d acc[2]) {
    v4f h[2];
    memcpy(h, &v, sizeof v);
    acc[0] += __builtin_convertvector(h[0], v4d);
    acc[1] += __builtin_convertvector(h[1], v4d);
}

/* E and its products with the table in single precision, W8 lanes, summed in float over
 * FLUSH points at most and then in double: E = |z| (the record is float32) and each block
 * sum are good to a relative 1e-6, env_fp (a sum over the record) far better than a draw
 * moves it. nc of the table's 6 columns (2 per bin near fp), a constant once inlined; two
 * draws at a time (their 14 sums fit the vector registers). */
static inline __attribute__((always_inline)) void
env_body(size_t np, const float *zr, const float *zi, const float *u0, const float *u1, double sig,
         const float *tab, double out[2][7], const int nc) {
    const v4d z0 = {0, 0, 0, 0};
    const float sf = (float)sig;
    const v8f sg = {sf, sf, sf, sf, sf, sf, sf, sf}, f0 = sg - sg;
    v4d es[2][2] = {{z0, z0}, {z0, z0}}, a[2][6][2];
    for (int d = 0; d < 2; d++)
        for (int j = 0; j < 6; j++)
            a[d][j][0] = a[d][j][1] = z0;
    const float *u[2] = {u0, u1};
    for (size_t i0 = 0; i0 < np; i0 += FLUSH) {
        const size_t i1 = i0 + FLUSH < np ? i0 + FLUSH : np;
        v8f fe[2] = {f0, f0}, fa[2][6] = {{f0, f0, f0, f0, f0, f0}, {f0, f0, f0, f0, f0, f0}};
        for (size_t i = i0; i < i1; i += W8) {
            const float *tb = tab + i * 6;
            const v8f xr = load8(zr + i), xi = load8(zi + i);
            for (int d = 0; d < 2; d++) {
                const v8f r = xr + sg * load8(u[d] + np + i);
                const v8f im = xi + sg * load8(u[d] + 2 * np + i);
                const v8f e = sqrt8f(r * r + im * im);
                fe[d] += e;
                for (int j = 0; j < nc; j++)
                    fa[d][j] += load8(tb + j * W8) * e;
            }
        }
        for (int d = 0; d < 2; d++) {
            flush8(fe[d], es[d]);
            for (int j = 0; j < nc; j++)
                flush8(fa[d][j], a[d][j]);
        }
    }
    for (int d = 0; d < 2; d++) {
        out[d][0] = lanes_sum(es[d][0]) + lanes_sum(es[d][1]);
        for (int j = 0; j < 6; j++)
            out[d][1 + j] = lanes_sum(a[d][j][0]) + lanes_sum(a[d][j][1]);
    }
}

DT_VECTOR_CLONES
static void env_sums_n(size_t np, const float *zr, const float *zi, const float *const u[DP],
                       double sig, const float *tab, int nbins, double out[DP][7]) {
    for (int d = 0; d < DP; d += 2) {
        if (nbins == 1)
            env_body(np, zr, zi, u[d], u[d + 1], sig, tab, out + d, 2);
        else if (nbins == 2)
            env_body(np, zr, zi, u[d], u[d + 1], sig, tab, out + d, 4);
        else
            env_body(np, zr, zi, u[d], u[d + 1], sig, tab, out + d, 6);
    }
}

void api_detect_rec_draws(const envtab *t, const float *xc, const float *zr, const float *zi,
                          const float *const u[DP], double sig, double out[DP][NR]) {
    const size_t n = t->n;
    double s[DP][4], e[DP][7];
    rec_sums_n(t->np, xc, u, sig, s);
    if (t->ok) env_sums_n(t->np, zr, zi, u, sig, t->tab, t->nbins, e);
    for (int d = 0; d < DP; d++) {
        const double ms = s[d][0] / (double)n, rms = sqrt(ms), peak = fmax(s[d][2], -s[d][3]);
        out[d][0] = rms;
        out[d][1] = peak;
        out[d][2] = s[d][2] - s[d][3];
        out[d][3] = rms > 0 ? peak / rms : NAN;
        out[d][4] = ms > 0 ? (s[d][1] / (double)n) / (ms * ms) : NAN;
        out[d][5] = NAN;
        if (!t->ok) continue;
        const double eb = e[d][0] / (double)n;
        double best = 0;
        for (int b = 0; b < 3; b++)
            best = fmax(
                best, 2 * hypot(e[d][1 + 2 * b] - eb * t->Wc[b], e[d][2 + 2 * b] - eb * t->Ws[b]) /
                          t->wsum);
        out[d][5] = best;
    }
}
