/* Diagnostics of ../shared/DIAGNOSTICS.md on FFTW.
 *
 * Every filtered TSA signal is one pass of the same shape: the TSA's DFT S (computed once),
 * a mask of the bins m and N-m to keep, one inverse DFT, the real part. The envelope spectrum
 * keeps the positive-frequency bins of the band, doubled (an analytic signal), so |z| is the
 * envelope. Noise: xoshiro256** seeded through splitmix64, Box-Muller with both deviates, so
 * a seed gives the same bytes on every run. */
#include "dt_diag.h"
#include "dt_internal.h"
#include "dt_spectrum.h"
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *dt_shaft_name(int shaft) {
    return shaft == DT_SHAFT_WHEEL ? "wheel" : shaft == DT_SHAFT_PINION ? "pinion" : "unknown";
}

int dt_shaft_parse(const char *name) {
    if (!strcmp(name, "pinion")) return DT_SHAFT_PINION;
    if (!strcmp(name, "wheel")) return DT_SHAFT_WHEEL;
    return -1;
}

long dt_tsa_revolutions(double f, double t0, double fs, size_t n, long *first) {
    const double tol = 1e-9, t1 = t0 + (double)n / fs;
    const long r0 = (long)ceil((t0 - tol) * f);
    const long r1 = (long)floor((t1 + tol) * f) - 1; /* last r with (r+1)/f <= t1 + tol */
    if (first) *first = r0;
    return r1 - r0 + 1;
}

size_t dt_tsa_points(double f, double fs) {
    return (size_t)llround(fs / f);
}

struct dt_diag_plan {
    size_t n, m;         /* transform length (TSA), the envelope's (dt_fft_len(n)) */
    fftw_complex *a, *b; /* complex in/out of the inverse DFT, m */
    double *r;           /* real, m */
    fftw_complex *c;     /* half spectrum, m/2 + 1 */
    fftw_plan bwd, r2c, c2r;
    fftw_plan bwd_m, r2c_m; /* the envelope's, at m, when m > n (else bwd and r2c) */
    double *hann;           /* periodic Hann window, made on first use */
    double hann_sum;
};

static const double *hann(dt_diag_plan *p);

dt_diag_plan *dt_diag_plan_new(size_t n) {
    if (n < 1 || n > (size_t)1 << 28) return NULL;
    dt_diag_plan *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    const size_t m = dt_fft_len(n);
    p->n = n;
    p->m = m;
    p->a = fftw_malloc(m * sizeof(fftw_complex));
    p->b = fftw_malloc(m * sizeof(fftw_complex));
    p->r = fftw_malloc(m * sizeof(double));
    p->c = fftw_malloc((m / 2 + 1) * sizeof(fftw_complex));
    if (p->a && p->b && p->r && p->c) {
        /* touched by whoever makes the plan (drivetrain run: its streamer, during the
         * simulation) rather than by the first transform: a fresh page is a fault; its Hann
         * window is made with it too (below) */
        memset(p->a, 0, m * sizeof(fftw_complex));
        memset(p->b, 0, m * sizeof(fftw_complex));
        memset(p->r, 0, m * sizeof(double));
        memset(p->c, 0, (m / 2 + 1) * sizeof(fftw_complex));
        const int ni = (int)n, mi = (int)m;
        p->bwd = fftw_plan_dft_1d(ni, p->a, p->b, FFTW_BACKWARD, FFTW_ESTIMATE);
        p->r2c = fftw_plan_dft_r2c_1d(ni, p->r, p->c, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
        p->c2r = fftw_plan_dft_c2r_1d(ni, p->c, p->r, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
        if (m > n) {
            p->bwd_m = fftw_plan_dft_1d(mi, p->a, p->b, FFTW_BACKWARD, FFTW_ESTIMATE);
            p->r2c_m = fftw_plan_dft_r2c_1d(mi, p->r, p->c, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
        }
    }
    if (!p->bwd || !p->r2c || !p->c2r || (m > n && (!p->bwd_m || !p->r2c_m))) {
        dt_diag_plan_free(p);
        return NULL;
    }
    hann(p); /* else on first use */
    return p;
}

void dt_diag_plan_free(dt_diag_plan *p) {
    if (!p) return;
    if (p->bwd) fftw_destroy_plan(p->bwd);
    if (p->r2c) fftw_destroy_plan(p->r2c);
    if (p->c2r) fftw_destroy_plan(p->c2r);
    if (p->bwd_m) fftw_destroy_plan(p->bwd_m);
    if (p->r2c_m) fftw_destroy_plan(p->r2c_m);
    fftw_free(p->a);
    fftw_free(p->b);
    fftw_free(p->r);
    fftw_free(p->c);
    free(p->hann);
    free(p);
}

size_t dt_diag_plan_size(const dt_diag_plan *p) {
    return p->n;
}

static const double *hann(dt_diag_plan *p) {
    if (p->hann) return p->hann;
    double *w = malloc(p->n * sizeof *w);
    if (!w) return NULL;
    double sum = 0;
    for (size_t i = 0; i < p->n; i++) {
        w[i] = 0.5 - 0.5 * cos(2 * M_PI * (double)i / (double)p->n);
        sum += w[i];
    }
    p->hann = w;
    p->hann_sum = sum;
    return w;
}

static inline double cabs2(const fftw_complex z) {
    return sqrt(z[0] * z[0] + z[1] * z[1]);
}

/* p->c = the half spectrum (m = 0..n/2) of real x */
static void dft_real(dt_diag_plan *p, const double *x) {
    memcpy(p->r, x, p->n * sizeof *x);
    fftw_execute(p->r2c);
}

/* out = IDFT(S masked) (real: the mask keeps m and n-m together), S the half spectrum */
static void filtered(dt_diag_plan *p, const fftw_complex *spec, const unsigned char *keep,
                     double *out) {
    const size_t n = p->n;
    for (size_t m = 0; m <= n / 2; m++) {
        p->c[m][0] = keep[m] ? spec[m][0] : 0;
        p->c[m][1] = keep[m] ? spec[m][1] : 0;
    }
    fftw_execute(p->c2r);
    for (size_t i = 0; i < n; i++)
        out[i] = p->r[i] / (double)n;
}

/* sums of (v - vbar)^2, ^4, ^6, ^8 */
static void moments(const double *v, size_t n, double m[4]) {
    double mean = 0;
    for (size_t i = 0; i < n; i++)
        mean += v[i];
    mean /= (double)n;
    m[0] = m[1] = m[2] = m[3] = 0;
    for (size_t i = 0; i < n; i++) {
        const double x = v[i] - mean, x2 = x * x, x4 = x2 * x2;
        m[0] += x2;
        m[1] += x4;
        m[2] += x4 * x2;
        m[3] += x4 * x4;
    }
}

static double ratio(double num, double den) {
    return den > 0 && isfinite(num) ? num / den : NAN;
}

static double rms_of(const double *v, size_t n) {
    double s = 0;
    for (size_t i = 0; i < n; i++)
        s += v[i] * v[i];
    return sqrt(s / (double)n);
}

int dt_tsa_analyse(dt_diag_plan *p, const double *s, int Z, double fe_order, long revolutions,
                   double *g_out, double *e_out, double *d_out, double *amp_out,
                   dt_tsa_indicators *o) {
    memset(o, 0, sizeof *o);
    const size_t N = p->n;
    o->revolutions = revolutions;
    o->points = N;
    o->tooth = -1;
    if (N < 8 || Z < 1) {
        snprintf(o->reason, sizeof o->reason, "%zu points per revolution are too few", N);
        return -1;
    }
    const size_t half = N / 2;
    fftw_complex *S = fftw_malloc((N / 2 + 1) * sizeof *S);
    double *amp = malloc((half + 1) * sizeof *amp);
    double *buf = malloc(4 * N * sizeof *buf);
    unsigned char *keep = calloc(half + 1, 1);
    if (!S || !amp || !buf || !keep) {
        fftw_free(S), free(amp), free(buf), free(keep);
        snprintf(o->reason, sizeof o->reason, "out of memory");
        return -1;
    }
    double *g = buf, *e = buf + N, *d = buf + 2 * N, *env = buf + 3 * N;
    dft_real(p, s);
    memcpy(S, p->c, (half + 1) * sizeof *S);
    amp[0] = cabs2(S[0]) / (double)N;
    for (size_t m = 1; m <= half; m++)
        amp[m] = 2 * cabs2(S[m]) / (double)N;

    const size_t H = (half >= 1 ? half - 1 : 0) / (size_t)Z; /* floor((N/2 - 1)/Z) */
    /* regular: mesh orders h*Z (and firing order when whole and not a mesh order) */
    for (size_t h = 1; h <= H; h++)
        keep[h * (size_t)Z] = 1;
    const double fo = round(fe_order);
    if (isfinite(fe_order) && fo >= 1 && fabs(fe_order - fo) < 1e-9 * fmax(1, fo) &&
        fo <= (double)half - 1 && (size_t)fo % (size_t)Z != 0)
        keep[(size_t)fo] = 1;
    filtered(p, S, keep, g);
    /* residual: everything but DC and the regular orders */
    for (size_t m = 0; m <= half; m++)
        keep[m] = !keep[m];
    keep[0] = 0;
    filtered(p, S, keep, e);
    /* difference: the residual without the first-order sidebands h*Z +- 1 */
    for (size_t h = 1; h <= H; h++) {
        const size_t c = h * (size_t)Z;
        if (c - 1 >= 1 && c - 1 <= half - 1) keep[c - 1] = 0;
        if (c + 1 <= half - 1) keep[c + 1] = 0;
    }
    filtered(p, S, keep, d);
    /* nb4's envelope: z = IDFT(2 S[m]) over m = max(1, Z-6) .. Z+6, one-sided */
    {
        const size_t lo = Z > 7 ? (size_t)Z - 6 : 1;
        size_t hi = (size_t)Z + 6;
        if (hi > half) hi = half;
        for (size_t m = 0; m < N; m++)
            p->a[m][0] = p->a[m][1] = 0;
        for (size_t m = lo; m <= hi; m++) {
            p->a[m][0] = 2 * S[m][0];
            p->a[m][1] = 2 * S[m][1];
        }
        fftw_execute(p->bwd);
        for (size_t i = 0; i < N; i++)
            env[i] = cabs2(p->b[i]) / (double)N;
    }

    double smax = -INFINITY, smin = INFINITY;
    for (size_t i = 0; i < N; i++)
        smax = fmax(smax, s[i]), smin = fmin(smin, s[i]);
    double mesh = 0;
    for (size_t h = 1; h <= H; h++)
        mesh += amp[h * (size_t)Z];
    const double Nd = (double)N;
    double md[4], me[4], mz[4];
    moments(d, N, md);
    moments(e, N, me);
    moments(env, N, mz);
    o->fm0 = ratio(smax - smin, mesh);
    o->fm4 = ratio(Nd * md[1], md[0] * md[0]);
    o->m6a = ratio(Nd * Nd * md[2], md[0] * md[0] * md[0]);
    o->m8a = ratio(Nd * Nd * Nd * md[3], md[0] * md[0] * md[0] * md[0]);
    o->na4 = ratio(Nd * me[1], me[0] * me[0]);
    o->nb4 = ratio(Nd * mz[1], mz[0] * mz[0]);
    o->er = ratio(rms_of(d, N), rms_of(g, N));
    o->res_m2 = me[0];
    o->res_m4 = me[1];
    if ((size_t)Z <= half) {
        double side = 0;
        for (int j = 1; j <= 6; j++) {
            if ((size_t)(Z + j) <= half) side += amp[Z + j];
            if (Z - j >= 1) side += amp[Z - j];
        }
        o->ser = ratio(side, amp[Z]);
    } else {
        o->ser = NAN;
    }
    size_t kstar = 0;
    double dmax = -1;
    for (size_t k = 0; k < N; k++)
        if (fabs(d[k]) > dmax) dmax = fabs(d[k]), kstar = k;
    o->peak_angle_deg = 360.0 * (double)kstar / Nd;
    o->tooth = (int)((kstar * (size_t)Z / N) % (size_t)Z);
    o->ok = 1;

    if (g_out) memcpy(g_out, g, N * sizeof *g);
    if (e_out) memcpy(e_out, e, N * sizeof *e);
    if (d_out) memcpy(d_out, d, N * sizeof *d);
    if (amp_out) memcpy(amp_out, amp, (half + 1) * sizeof *amp);
    fftw_free(S), free(amp), free(buf), free(keep);
    return 0;
}

int dt_tsa_residual_sums(dt_diag_plan *p, const double *s, int Z, double fe_order, long revolutions,
                         dt_tsa_indicators *o) {
    memset(o, 0, sizeof *o);
    const size_t N = p->n, half = N / 2;
    o->revolutions = revolutions;
    o->points = N;
    o->tooth = -1;
    if (N < 8 || Z < 1) return -1;
    unsigned char *keep = malloc(half + 1);
    double *e = malloc(N * sizeof *e);
    if (!keep || !e) {
        free(keep), free(e);
        return -1;
    }
    /* the residual's mask of dt_tsa_analyse: all but DC, the mesh orders and a whole firing
     * order */
    memset(keep, 1, half + 1);
    keep[0] = 0;
    const size_t H = (half >= 1 ? half - 1 : 0) / (size_t)Z;
    for (size_t h = 1; h <= H; h++)
        keep[h * (size_t)Z] = 0;
    const double fo = round(fe_order);
    if (isfinite(fe_order) && fo >= 1 && fabs(fe_order - fo) < 1e-9 * fmax(1, fo) &&
        fo <= (double)half - 1 && (size_t)fo % (size_t)Z != 0)
        keep[(size_t)fo] = 0;
    dft_real(p, s);
    fftw_complex *S = fftw_malloc((half + 1) * sizeof *S);
    if (!S) {
        free(keep), free(e);
        return -1;
    }
    memcpy(S, p->c, (half + 1) * sizeof *S);
    filtered(p, S, keep, e);
    double m[4];
    moments(e, N, m);
    o->res_m2 = m[0];
    o->res_m4 = m[1];
    o->ok = 1;
    fftw_free(S), free(keep), free(e);
    return 0;
}

int dt_tsa_input_absent(int s, dt_tsa_indicators *o) {
    if (!dt_signal_is_input(s)) return 0;
    const long R = o->revolutions;
    const size_t N = o->points;
    memset(o, 0, sizeof *o);
    o->revolutions = R;
    o->points = N;
    o->tooth = -1;
    snprintf(o->reason, sizeof o->reason,
             "%s is an input of the model, not a response: no TSA indicators",
             dt_signal_table()[s].name);
    return 1;
}

double dt_na4_star(const dt_tsa_indicators *job, const dt_tsa_indicators *base) {
    if (!job->ok || !base->ok || job->points != base->points) return NAN;
    return ratio((double)job->points * job->res_m4, base->res_m2 * base->res_m2);
}

long dt_tsa_of_record(const double *x, size_t n, double t0, double fs, double f, double *s) {
    long r0;
    const long R = dt_tsa_revolutions(f, t0, fs, n, &r0);
    const size_t N = dt_tsa_points(f, fs);
    if (R < 2 || N < 1) return R;
    for (size_t k = 0; k < N; k++)
        s[k] = 0;
    for (long r = r0; r < r0 + R; r++)
        for (size_t k = 0; k < N; k++) {
            const double t = ((double)r + (double)k / (double)N) / f;
            const double u = (t - t0) * fs;
            double i0 = floor(u + 1e-6);
            if (i0 < 0) i0 = 0;
            double w = u - i0;
            if (fabs(w) < 1e-6) w = 0;
            size_t i = (size_t)i0;
            if (i >= n - 1) i = n - 1, w = 0;
            s[k] += w == 0 ? x[i] : (1 - w) * x[i] + w * x[i + 1];
        }
    for (size_t k = 0; k < N; k++)
        s[k] /= (double)R;
    return R;
}

void dt_envelope_band(const dt_kinematics *kin, double fs, double *f1, double *f2) {
    *f1 = fmax(kin->fm - 6.5 * kin->fp, 0);
    *f2 = fmin(kin->fm + 6.5 * kin->fp, fs / 2);
}

/* The rest of dt_envelope_spectrum for a record zero-padded to m: E over the record's n
 * samples, its mean removed directly (the two-bin shortcut below holds for the window's DFT
 * at n only), windowed, zero-padded, transformed at m. */
static int envelope_padded(dt_diag_plan *p, double *amp) {
    const size_t n = p->n, m = p->m;
    fftw_execute(p->bwd_m);
    double esum = 0;
    for (size_t i = 0; i < n; i++) {
        p->r[i] = cabs2(p->b[i]) / (double)m;
        esum += p->r[i];
    }
    const double ebar = esum / (double)n;
    for (size_t i = 0; i < n; i++)
        p->r[i] = p->hann[i] * (p->r[i] - ebar);
    memset(p->r + n, 0, (m - n) * sizeof *p->r);
    fftw_execute(p->r2c_m);
    for (size_t k = 0; k <= m / 2; k++)
        amp[k] = 2 * cabs2(p->c[k]) / p->hann_sum;
    return 0;
}

int dt_envelope_bins(double fs, size_t m, double f1, double f2, size_t *k1, size_t *k2) {
    const double df = fs / (double)m;
    size_t a = (size_t)ceil(fmax(f1, 0) / df), b = (size_t)floor(f2 / df);
    if (a < 1) a = 1;
    while (a <= b && (double)a * df < f1)
        a++;
    while (b >= a && (double)b * df > f2)
        b--;
    if (b > m / 2) b = m / 2;
    while (b >= a && !((double)b * df < fs / 2))
        b--;
    *k1 = a, *k2 = b;
    return b < a ? -1 : 0;
}

int dt_envelope_spectrum(dt_diag_plan *p, const double *x, double fs, double f1, double f2,
                         double *amp) {
    const size_t n = p->n, m = p->m, half = m / 2;
    const double *w = hann(p);
    if (!w || n < 4) return -1;
    /* X = DFT(x) (zero-padded to m): the mean only moves bin 0, which no band holds, so it
     * is not removed */
    memcpy(p->r, x, n * sizeof *x);
    if (m > n) memset(p->r + n, 0, (m - n) * sizeof *p->r);
    fftw_execute(m > n ? p->r2c_m : p->r2c);
    /* the analytic signal of the band: positive-frequency bins inside it, doubled */
    size_t k1, k2;
    if (dt_envelope_bins(fs, m, f1, f2, &k1, &k2)) return -1;
    memset(p->a, 0, m * sizeof *p->a);
    for (size_t k = k1; k <= k2; k++) {
        p->a[k][0] = 2 * p->c[k][0];
        p->a[k][1] = 2 * p->c[k][1];
    }
    if (m > n) return envelope_padded(p, amp);
    fftw_execute(p->bwd);
    /* E = |z|; DFT(w (E - Ebar)) = DFT(w E) - Ebar DFT(w), and the periodic Hann window's DFT
     * is n/2 at bin 0 and -n/4 at bins +-1, zero elsewhere: one pass over E, then two bins */
    double esum = 0;
    for (size_t i = 0; i < n; i++) {
        const double e = cabs2(p->b[i]) / (double)n;
        esum += e;
        p->r[i] = w[i] * e;
    }
    fftw_execute(p->r2c);
    const double ebar = esum / (double)n;
    p->c[0][0] -= ebar * p->hann_sum;
    p->c[1][0] -= ebar * (-0.25 * (double)n);
    for (size_t k = 0; k <= half; k++)
        amp[k] = 2 * cabs2(p->c[k]) / p->hann_sum;
    return 0;
}

double dt_env_fp(const double *amp, size_t nb, double df, double fp) {
    if (!(df > 0) || !isfinite(fp) || nb == 0) return NAN;
    const double lo = floor(fp / df - 1), hi = ceil(fp / df + 1);
    double a = NAN;
    for (double kd = lo < 0 ? 0 : lo; kd <= hi && kd < (double)nb; kd++)
        if (fabs(kd * df - fp) <= df * (1 + 1e-9)) {
            const double v = amp[(size_t)kd];
            a = isnan(a) || v > a ? v : a;
        }
    return a;
}

void dt_record_indicators_of(const double *x, size_t n, dt_record_indicators *o) {
    memset(o, 0, sizeof *o);
    if (n == 0) return;
    double mean = 0, mx = x[0], mn = x[0];
    for (size_t i = 0; i < n; i++) {
        mean += x[i];
        mx = x[i] > mx ? x[i] : mx;
        mn = x[i] < mn ? x[i] : mn;
    }
    mean /= (double)n;
    double m2 = 0, m3 = 0, m4 = 0, peak = 0;
    for (size_t i = 0; i < n; i++) {
        const double d = x[i] - mean, d2 = d * d;
        m2 += d2;
        m3 += d2 * d;
        m4 += d2 * d2;
        const double a = fabs(d);
        peak = a > peak ? a : peak;
    }
    m2 /= (double)n, m3 /= (double)n, m4 /= (double)n;
    o->mean = mean;
    o->rms = sqrt(m2);
    o->peak = peak;
    o->p2p = mx - mn;
    o->crest = o->rms > 0 ? peak / o->rms : 0;
    o->kurtosis = m2 > 0 ? m4 / (m2 * m2) : 0;
    o->skewness = m2 > 0 ? m3 / (m2 * sqrt(m2)) : 0;
}

void dt_mesh_label(int h, int j, char *buf, size_t len) {
    char hs[12] = "", js[12] = "";
    if (h > 1) snprintf(hs, sizeof hs, "%d", h);
    const int aj = j < 0 ? -j : j;
    if (aj > 1) snprintf(js, sizeof js, "%d", aj);
    if (h == 0) {
        snprintf(buf, len, "%sfp", js);
        return;
    }
    if (j == 0)
        snprintf(buf, len, "%sfm", hs);
    else
        snprintf(buf, len, "%sfm%c%sfp", hs, j > 0 ? '+' : '-', js);
}

size_t dt_line_table(const double *amp, size_t N, int Z, double f, dt_line *out, size_t max) {
    const size_t half = N / 2;
    if (Z < 1 || half < 1) return 0;
    const size_t H = (half - 1) / (size_t)Z;
    size_t cnt = 0;
    for (size_t h = 1; h <= H; h++)
        for (int j = -6; j <= 6; j++) {
            const long m = (long)(h * (size_t)Z) + j;
            if (m < 1 || m > (long)half - 1) continue;
            if (cnt < max) {
                dt_line *l = &out[cnt];
                dt_mesh_label((int)h, j, l->label, sizeof l->label);
                l->order = (int)m;
                l->freq = (double)m * f;
                l->amplitude = amp[m];
            }
            cnt++;
        }
    return cnt;
}

static uint64_t splitmix64(uint64_t *x) {
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

void dt_rng_seed(dt_rng *r, uint64_t seed, uint64_t stream) {
    uint64_t x = seed ^ (stream * 0xd1b54a32d192ed03ull);
    x = splitmix64(&x) ^ stream;
    for (int i = 0; i < 4; i++)
        r->s[i] = splitmix64(&x);
    r->have = 0;
    r->spare = 0;
}

static inline uint64_t rotl(uint64_t x, int k) {
    return (x << k) | (x >> (64 - k));
}

uint64_t dt_rng_next(dt_rng *r) {
    uint64_t *s = r->s;
    const uint64_t out = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return out;
}

double dt_rng_gauss(dt_rng *r) {
    if (r->have) {
        r->have = 0;
        return r->spare;
    }
    const double u1 = ((double)(dt_rng_next(r) >> 11) + 1.0) * 0x1p-53; /* (0, 1] */
    const double u2 = (double)(dt_rng_next(r) >> 11) * 0x1p-53;         /* [0, 1) */
    const double rad = sqrt(-2 * log(u1)), a = 2 * M_PI * u2;
    r->spare = rad * sin(a);
    r->have = 1;
    return rad * cos(a);
}

double dt_noise_sigma(const double *x, size_t n, double snr_db) {
    if (n == 0) return 0;
    double mean = 0, m2 = 0;
    for (size_t i = 0; i < n; i++)
        mean += x[i];
    mean /= (double)n;
    for (size_t i = 0; i < n; i++)
        m2 += (x[i] - mean) * (x[i] - mean);
    return sqrt(m2 / (double)n) * pow(10, -snr_db / 20);
}

double dt_change_db(double vj, double vb) {
    if (!(isfinite(vj) && isfinite(vb) && vj > 0 && vb > 0)) return NAN;
    return 20 * log10(vj / vb);
}

static int by_change(const void *pa, const void *pb) {
    const dt_rank_entry *a = pa, *b = pb;
    const int na = isnan(a->change_db), nb = isnan(b->change_db);
    if (na != nb) return na - nb;
    if (!na && a->change_db != b->change_db) return a->change_db < b->change_db ? 1 : -1;
    if (a->signal != b->signal) return a->signal - b->signal;
    if (a->shaft != b->shaft) return a->shaft - b->shaft;
    if (a->indicator != b->indicator) return a->indicator - b->indicator;
    return a->job - b->job;
}

void dt_rank_sort(dt_rank_entry *e, size_t n) {
    qsort(e, n, sizeof *e, by_change);
}

double dt_tsa_fe_order(const dt_result *res, const dt_kinematics *kin, int shaft) {
    return res->tsa[shaft].f > 0 ? kin->fe / res->tsa[shaft].f : NAN;
}

void dt_diag_signal(const dt_result *res, const dt_kinematics *kin, int s, dt_diag_plan *p_rec,
                    dt_diag_plan *const p_tsa[DT_NSHAFTS], dt_signal_diag *out) {
    memset(out, 0, sizeof *out);
    const double *x = dt_result_signal(res, s);
    dt_record_indicators_of(x, res->n, &out->rec);
    out->env_fp = NAN;
    if (p_rec && p_rec->n == res->n) {
        double f1, f2, *amp = malloc((p_rec->m / 2 + 1) * sizeof *amp);
        dt_envelope_band(kin, res->fs, &f1, &f2);
        if (amp && dt_envelope_spectrum(p_rec, x, res->fs, f1, f2, amp) == 0)
            out->env_fp = dt_env_fp(amp, p_rec->m / 2 + 1, res->fs / (double)p_rec->m, kin->fp);
        free(amp);
    }
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const dt_tsa_set *t = &res->tsa[h];
        dt_tsa_indicators *o = &out->tsa[h];
        if (!t->data || !p_tsa || !p_tsa[h] || p_tsa[h]->n != t->points) {
            memset(o, 0, sizeof *o);
            o->revolutions = t->revolutions;
            o->points = t->points;
            o->tooth = -1;
            snprintf(o->reason, sizeof o->reason, "%s",
                     t->reason[0] ? t->reason : "no TSA for this shaft");
            continue;
        }
        o->revolutions = t->revolutions;
        o->points = t->points;
        if (dt_tsa_input_absent(s, o)) continue;
        dt_tsa_analyse(p_tsa[h], dt_result_tsa(res, h, s), t->Z, dt_tsa_fe_order(res, kin, h),
                       t->revolutions, NULL, NULL, NULL, NULL, o);
    }
}
