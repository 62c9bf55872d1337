/* Spectra of MODEL.md section 6 with FFTW (r2c, new-array execute on the plan's own
 * buffers), peak picking with kinematic labels, and indicators. A record whose length is not
 * 7-smooth is zero-padded to the next 7-smooth length (dt_fft_len): FFTW's prime-length
 * algorithms cost several times a smooth length's (n = 599 999: 5x n = 600 000), and the
 * padding only samples the same windowed spectrum on a finer grid. */
#include "dt_internal.h"
#include "dt_spectrum.h"
#include <fftw3.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct dt_spectrum_plan {
    size_t n, m; /* record length, FFT length (dt_fft_len) */
    fftw_plan plan;
    double *in;
    fftw_complex *out;
    double *win[3]; /* windows made on first use */
    double wsum[3];
};

static const char *const window_names[] = {"hann", "rect", "flattop"};

const char *dt_window_name(dt_window w) {
    return (unsigned)w < 3 ? window_names[w] : "unknown";
}

int dt_window_parse(const char *name) {
    for (int i = 0; i < 3; i++)
        if (!strcmp(name, window_names[i])) return i;
    return -1;
}

static const double *window(dt_spectrum_plan *p, dt_window w);

static int smooth7(size_t n) {
    static const size_t f[] = {2, 3, 5, 7};
    for (int i = 0; i < 4 && n > 1; i++)
        while (n % f[i] == 0)
            n /= f[i];
    return n == 1;
}

size_t dt_fft_len(size_t n) {
    if (n < 2 || smooth7(n)) return n;
    size_t best = SIZE_MAX; /* the smallest 2^a 3^b 5^c 7^d >= n: walk 7^d, 5^c, 3^b, then 2^a */
    for (size_t p7 = 1; p7 < best; p7 *= 7)
        for (size_t p5 = p7; p5 < best; p5 *= 5)
            for (size_t p3 = p5; p3 < best; p3 *= 3) {
                size_t v = p3;
                while (v < n)
                    v *= 2;
                if (v < best) best = v;
                if (p3 >= n) break;
            }
    return best;
}

dt_spectrum_plan *dt_spectrum_plan_new(size_t n) {
    if (n < 1 || n > (size_t)1 << 30) return NULL;
    dt_spectrum_plan *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    const size_t m = dt_fft_len(n);
    p->n = n;
    p->m = m;
    p->in = fftw_malloc(m * sizeof(double));
    p->out = fftw_malloc((m / 2 + 1) * sizeof(fftw_complex));
    if (p->in && p->out) {
        /* touched here, by whoever makes the plan (drivetrain run: its streamer, during the
         * simulation), not by the first transform: a fresh page is a fault (~12 us here); the
         * Hann window is made here too */
        memset(p->in, 0, m * sizeof(double));
        memset(p->out, 0, (m / 2 + 1) * sizeof(fftw_complex));
        p->plan = fftw_plan_dft_r2c_1d((int)m, p->in, p->out, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
    }
    if (!p->plan) {
        dt_spectrum_plan_free(p);
        return NULL;
    }
    window(p, DT_WIN_HANN); /* the usual one, made with the plan (else on first use) */
    return p;
}

void dt_spectrum_plan_free(dt_spectrum_plan *p) {
    if (!p) return;
    if (p->plan) fftw_destroy_plan(p->plan);
    fftw_free(p->in);
    fftw_free(p->out);
    for (int i = 0; i < 3; i++)
        free(p->win[i]);
    free(p);
}

/* Periodic (DFT-even) windows; flat top with the coefficients of ISO 18431-2 / MATLAB. */
static const double *window(dt_spectrum_plan *p, dt_window w) {
    if (p->win[w]) return p->win[w];
    const size_t n = p->n;
    double *x = malloc(n * sizeof *x);
    if (!x) return NULL;
    double sum = 0;
    for (size_t i = 0; i < n; i++) {
        const double a = 2 * M_PI * (double)i / (double)n;
        double v = 1;
        if (w == DT_WIN_HANN)
            v = 0.5 - 0.5 * cos(a);
        else if (w == DT_WIN_FLATTOP)
            v = 0.21557895 - 0.41663158 * cos(a) + 0.277263158 * cos(2 * a) -
                0.083578947 * cos(3 * a) + 0.006947368 * cos(4 * a);
        x[i] = v;
        sum += v;
    }
    p->win[w] = x;
    p->wsum[w] = sum;
    return x;
}

void dt_spectrum_exec(dt_spectrum_plan *p, const double *x, dt_window w, double *amp) {
    const size_t n = p->n, m = p->m, nb = m / 2 + 1;
    const double *win = window(p, w);
    if (!win) {
        for (size_t k = 0; k < nb; k++)
            amp[k] = NAN;
        return;
    }
    double mean = 0;
    for (size_t i = 0; i < n; i++)
        mean += x[i];
    mean /= (double)n;
    for (size_t i = 0; i < n; i++)
        p->in[i] = (x[i] - mean) * win[i];
    for (size_t i = n; i < m; i++)
        p->in[i] = 0; /* the input is destroyed by each transform */
    fftw_execute_dft_r2c(p->plan, p->in, p->out);
    const double s = p->wsum[w];
    for (size_t k = 0; k < nb; k++) {
        /* sqrt of the sum of squares, not hypot (5x the cost here): a bin's square cannot
         * overflow below 1e154, and one under 1e-154 is noise far below any line */
        const double re = p->out[k][0], im = p->out[k][1];
        const double mag = sqrt(re * re + im * im);
        const int edge = (k == 0) || (m % 2 == 0 && k == m / 2);
        amp[k] = (edge ? 1 : 2) * mag / s;
    }
}

double dt_db(double a) {
    return a > 0 ? fmax(20 * log10(a), -400) : -400;
}

/* Kinds of kinematic line, in order of preference: a tie keeps the earlier one. */
enum { L_NONE, L_FM, L_FE, L_FP, L_FW, L_SIDE };

int dt_kinematic_label(double f, double tol, const dt_kinematics *kin, char *buf, size_t len) {
    double best = tol;
    int kind = L_NONE, bh = 0, bj = 0, bs = 0;
#define TRY(freq, k_, h_, j_, s_)                                                                  \
    do {                                                                                           \
        double d_ = fabs(f - (freq));                                                              \
        if (d_ < best - 1e-12) best = d_, kind = (k_), bh = (h_), bj = (j_), bs = (s_);            \
    } while (0)
    /* every mesh harmonic that can be near f (not only the first eight), with its sidebands */
    int hmax = 8;
    if (kin->fm > 0 && isfinite(f)) {
        const double hf = ceil((f + tol + 10 * kin->fp) / kin->fm);
        hmax = hf < 1 ? 1 : hf > 100000 ? 100000 : (int)hf;
    }
    for (int h = 1; h <= hmax; h++)
        TRY(h * kin->fm, L_FM, h, 0, 0);
    for (int h = 1; h <= 8; h++)
        TRY(h * kin->fe, L_FE, h, 0, 0);
    TRY(kin->fp, L_FP, 1, 0, 0);
    TRY(kin->fw, L_FW, 1, 0, 0);
    for (int h = 1; h <= hmax; h++)
        for (int j = 1; j <= 10; j++) {
            TRY(h * kin->fm + j * kin->fp, L_SIDE, h, j, 1);
            TRY(h * kin->fm - j * kin->fp, L_SIDE, h, j, -1);
        }
#undef TRY
    char hs[12] = "", js[12] = "";
    if (bh > 1) snprintf(hs, sizeof hs, "%d", bh);
    if (bj > 1) snprintf(js, sizeof js, "%d", bj);
    switch (kind) {
    case L_FM:
        snprintf(buf, len, "%sfm", hs);
        break;
    case L_FE:
        snprintf(buf, len, "%sfe", hs);
        break;
    case L_FP:
        snprintf(buf, len, "fp");
        break;
    case L_FW:
        snprintf(buf, len, "fw");
        break;
    case L_SIDE:
        snprintf(buf, len, "%sfm%c%sfp", hs, bs > 0 ? '+' : '-', js);
        break;
    default:
        snprintf(buf, len, "%s", "");
        break;
    }
    return kind != L_NONE;
}

typedef struct {
    size_t k;
    double a;
} cand;

static int by_amp_desc(const void *x, const void *y) {
    const cand *a = x, *b = y;
    return a->a < b->a ? 1 : a->a > b->a ? -1 : (a->k > b->k) - (a->k < b->k);
}

size_t dt_spectrum_peaks(const double *amp, size_t nbins, double df, double f_lo, double f_hi,
                         const dt_kinematics *kin, double min_rel, dt_peak *out, size_t max) {
    if (nbins < 3 || max == 0) return 0;
    /* bin numbers from frequencies only below nbins: (size_t) of a larger double is UB */
    size_t k0 = !(f_lo > 0) ? 1 : f_lo / df < (double)nbins ? (size_t)ceil(f_lo / df) : nbins;
    size_t k1 = f_hi / df < (double)(nbins - 2) ? (size_t)floor(f_hi / df) : nbins - 2;
    if (k0 < 1) k0 = 1;
    if (k1 < k0) return 0;
    double top = 0;
    for (size_t k = k0; k <= k1; k++)
        top = fmax(top, amp[k]);
    if (!(top > 0)) return 0;
    cand *c = malloc((k1 - k0 + 1) * sizeof *c);
    if (!c) return 0;
    size_t nc = 0;
    for (size_t k = k0; k <= k1; k++)
        if (amp[k] > amp[k - 1] && amp[k] >= amp[k + 1] && amp[k] >= min_rel * top)
            c[nc++] = (cand){k, amp[k]};
    qsort(c, nc, sizeof *c, by_amp_desc);
    size_t n = nc < max ? nc : max;
    for (size_t i = 0; i < n; i++) {
        /* refine the frequency by the parabola through the three bins around the maximum */
        const size_t k = c[i].k;
        const double a = amp[k - 1], b = amp[k], g = amp[k + 1];
        const double den = a - 2 * b + g;
        const double shift = den != 0 ? 0.5 * (a - g) / den : 0;
        out[i].freq = ((double)k + (fabs(shift) <= 0.5 ? shift : 0)) * df;
        out[i].amplitude = b;
        out[i].label[0] = 0;
        if (kin) {
            const double tol = fmax(1.5 * df, 0.3 * kin->fp);
            dt_kinematic_label(out[i].freq, tol, kin, out[i].label, sizeof out[i].label);
        }
    }
    free(c);
    return n;
}

double dt_spectrum_line(const double *amp, size_t nbins, double df, double f) {
    const double kf = f / df;
    if (kf < 0 || kf > (double)(nbins - 1)) return 0;
    const size_t k = (size_t)llround(kf);
    double a = amp[k];
    if (k > 0) a = fmax(a, amp[k - 1]);
    if (k + 1 < nbins) a = fmax(a, amp[k + 1]);
    return a;
}

void dt_indicators_of(const double *x, size_t n, dt_indicators *o) {
    memset(o, 0, sizeof *o);
    if (n == 0) return;
    double mean = 0;
    for (size_t i = 0; i < n; i++)
        mean += x[i];
    mean /= (double)n;
    double m2 = 0, m4 = 0, peak = 0;
    for (size_t i = 0; i < n; i++) {
        const double d = x[i] - mean, d2 = d * d;
        m2 += d2;
        m4 += d2 * d2;
        const double a = fabs(d);
        peak = a > peak ? a : peak; /* fmax(peak, a) inline, NaN a ignored alike */
    }
    m2 /= (double)n;
    m4 /= (double)n;
    o->mean = mean;
    o->rms = sqrt(m2);
    o->peak = peak;
    o->crest = o->rms > 0 ? peak / o->rms : 0;
    o->kurtosis = m2 > 0 ? m4 / (m2 * m2) : 0;
}
