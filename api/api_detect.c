/* api_detect: the draws of DIAGNOSTICS.md 7. Noise is additive, and every filter of the
 * indicators (regular, residual, difference, the nb4 band, the envelope band) is linear, so
 * a noisy TSA s + a*u splits into the clean signal's components plus a times the noise's:
 * the noise's components are made once per draw (a bank, with FFTs), the clean signal's once
 * per signal, and each draw of an indicator is then one pass over N points (the moments,
 * maxima and the envelope's magnitude are what is not linear). The record indicators take
 * the same way (api_detect_rec.c).
 *
 * Noise: sigma = rms * 10^(-snr_db/20) with rms the baseline's summary value, which is
 * rms(x_b - mean x_b) of its record as the job computed it (so it holds where the record is
 * not stored, as for a study job); a TSA point of a job carries sigma/sqrt(R), R that job's
 * revolutions. A signal that either job records with its own noise (output.noise) is taken
 * as it is: one draw each, no noise added.
 *
 * Banks: the base's draws use one bank, every compared job's another (each job is compared
 * with the base only). A draw k is the same unit noise for every signal of a job, scaled by
 * that signal's sigma: each indicator sees independent draws of its own distribution, and
 * the cost of the Gaussian deviates and FFTs is paid once per draw, not once per signal. The
 * seeds are fixed by the role (base or job), the record's length or shaft and k: the same
 * request gives the same bytes, and so does the same pair of data under other ids. */
#include "api_detect_internal.h"
#include "dt_vector.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { K = API_DETECT_DRAWS, PER = API_DETECT_PER_SIGNAL, NR = API_NRECORD_IND };

const char *api_signal_sensor(int s) {
    return dt_sensor_name(dt_signal_table()[s].sensor);
}

int api_signal_measured(int s) {
    return dt_signal_table()[s].sensor != DT_SENSOR_INTERNAL;
}

/* ---- TSA: masks of DIAGNOSTICS.md 3 (as dt_tsa_analyse) and the components ---- */

typedef struct {
    size_t N, half, H, lo, hi; /* H mesh harmonics; nb4 band lo..hi */
    int Z;
    unsigned char *reg, *res, *dif; /* half + 1 each */
} masks;

static int masks_make(masks *m, size_t N, int Z, double fe_order) {
    memset(m, 0, sizeof *m);
    if (N < 8 || Z < 1) return -1;
    m->N = N, m->half = N / 2, m->Z = Z;
    m->H = (m->half - 1) / (size_t)Z;
    m->reg = calloc(3 * (m->half + 1), 1);
    if (!m->reg) return -1;
    m->res = m->reg + m->half + 1, m->dif = m->res + m->half + 1;
    for (size_t h = 1; h <= m->H; h++)
        m->reg[h * (size_t)Z] = 1;
    const double fo = round(fe_order);
    if (isfinite(fe_order) && fo >= 1 && fabs(fe_order - fo) < 1e-9 * fmax(1, fo) &&
        fo <= (double)m->half - 1 && (size_t)fo % (size_t)Z != 0)
        m->reg[(size_t)fo] = 1;
    for (size_t k = 1; k <= m->half; k++)
        m->dif[k] = m->res[k] = !m->reg[k];
    for (size_t h = 1; h <= m->H; h++) {
        const size_t c = h * (size_t)Z;
        if (c - 1 >= 1 && c - 1 <= m->half - 1) m->dif[c - 1] = 0;
        if (c + 1 <= m->half - 1) m->dif[c + 1] = 0;
    }
    m->lo = Z > 7 ? (size_t)Z - 6 : 1;
    m->hi = (size_t)Z + 6 > m->half ? m->half : (size_t)Z + 6;
    return 0;
}

/* One TSA's parts, padded to Np = N rounded up to W: s (the padding repeats s[0]), g, e, d,
 * zr, zi (the nb4 envelope's complex signal; padding zero), S (the half spectrum,
 * 2(N/2+1)). */
typedef struct {
    double *s, *g, *e, *d, *zr, *zi, *S;
} comp;

static size_t padded(size_t N) {
    return (N + W - 1) / W * W;
}

static size_t comp_size(size_t N) {
    return 6 * padded(N) + 2 * (N / 2 + 1);
}

static void comp_at(comp *c, double *mem, size_t N) {
    const size_t P = padded(N);
    c->s = mem, c->g = mem + P, c->e = mem + 2 * P, c->d = mem + 3 * P, c->zr = mem + 4 * P;
    c->zi = mem + 5 * P, c->S = mem + 6 * P;
}

static void filtered(api_detect_plan *p, const double *S, const unsigned char *keep, double *out) {
    const size_t N = p->n;
    for (size_t m = 0; m <= N / 2; m++) {
        p->c[m][0] = keep[m] ? S[2 * m] : 0;
        p->c[m][1] = keep[m] ? S[2 * m + 1] : 0;
    }
    fftw_execute(p->c2r);
    for (size_t i = 0; i < N; i++)
        out[i] = p->r[i] / (double)N;
    for (size_t i = N; i < padded(N); i++)
        out[i] = 0;
}

/* c's parts of x (c->s already holds x, N values). */
static void decompose(api_detect_plan *p, const masks *m, comp *c) {
    const size_t N = m->N;
    for (size_t i = N; i < padded(N); i++)
        c->s[i] = c->s[0];
    memcpy(p->r, c->s, N * sizeof *p->r);
    fftw_execute(p->r2c);
    memcpy(c->S, p->c, (N / 2 + 1) * sizeof *p->c);
    filtered(p, c->S, m->reg, c->g);
    filtered(p, c->S, m->res, c->e);
    filtered(p, c->S, m->dif, c->d);
    /* p->a is zero outside the nb4 band (plan_make; the backward transform keeps its input) */
    for (size_t k = m->lo; k <= m->hi; k++)
        p->a[k][0] = 2 * c->S[2 * k], p->a[k][1] = 2 * c->S[2 * k + 1];
    fftw_execute(p->bwd);
    for (size_t i = 0; i < padded(N); i++) {
        c->zr[i] = i < N ? p->b[i][0] / (double)N : 0;
        c->zi[i] = i < N ? p->b[i][1] / (double)N : 0;
    }
}

/* The sums of one draw c + a*u over the padded points: max and min of s, sum of g^2, of
 * e^2 and e^4, of d^2, d^4, d^6, d^8; env = |z| (the padding 0) and its sum. */
DT_VECTOR_CLONES
static void tsa_sums(size_t P, const comp *c, const comp *u, double a, double *env,
                     double out[10]) {
    const v4d av = {a, a, a, a}, z0 = {0, 0, 0, 0};
    v4d smax = loadd4(c->s) + av * loadd4(u->s), smin = smax, g2 = z0, e2 = z0, e4 = z0, d2 = z0,
        d4 = z0, d6 = z0, d8 = z0, zs = z0;
    for (size_t k = 0; k < P; k += W) {
        const v4d s = loadd4(c->s + k) + av * loadd4(u->s + k);
        const v4d g = loadd4(c->g + k) + av * loadd4(u->g + k);
        const v4d e = loadd4(c->e + k) + av * loadd4(u->e + k);
        const v4d d = loadd4(c->d + k) + av * loadd4(u->d + k);
        const v4d zr = loadd4(c->zr + k) + av * loadd4(u->zr + k);
        const v4d zi = loadd4(c->zi + k) + av * loadd4(u->zi + k);
        smax = select4(s > smax, s, smax);
        smin = select4(s < smin, s, smin);
        g2 += g * g;
        const v4d ee = e * e, dd = d * d, dq = dd * dd, q = zr * zr + zi * zi;
        e2 += ee, e4 += ee * ee;
        d2 += dd, d4 += dq, d6 += dq * dd, d8 += dq * dq;
        const v4d z = {sqrt(q[0]), sqrt(q[1]), sqrt(q[2]), sqrt(q[3])};
        memcpy(env + k, &z, sizeof z);
        zs += z;
    }
    out[0] = fmax(fmax(smax[0], smax[1]), fmax(smax[2], smax[3]));
    out[1] = fmin(fmin(smin[0], smin[1]), fmin(smin[2], smin[3]));
    const v4d *v[8] = {&g2, &e2, &e4, &d2, &d4, &d6, &d8, &zs};
    for (int i = 0; i < 8; i++)
        out[2 + i] = lanes_sum(*v[i]);
}

static double ratio(double num, double den) {
    return den > 0 && isfinite(num) ? num / den : NAN;
}

static double amp_at(const comp *c, const comp *u, double a, size_t k, size_t N) {
    return 2 * hypot(c->S[2 * k] + a * u->S[2 * k], c->S[2 * k + 1] + a * u->S[2 * k + 1]) /
           (double)N;
}

/* The TSA indicators of one draw, c + a*u, into out (api_tsa_indicators order; na4_star is
 * left for the caller) and the residual's sums of squares and fourth powers. env: N. */
static void tsa_draw(const masks *m, const comp *c, const comp *u, double a, double *env,
                     double out[API_NTSA_IND], double res[2]) {
    const size_t N = m->N;
    double sm[10];
    tsa_sums(padded(N), c, u, a, env, sm);
    const double smax = sm[0], smin = sm[1], g2 = sm[2], e2 = sm[3], e4 = sm[4], d2 = sm[5],
                 d4 = sm[6], d6 = sm[7], d8 = sm[8];
    const double zm = sm[9] / (double)N;
    double z2 = 0, z4 = 0;
    for (size_t k = 0; k < N; k++) {
        const double v = (env[k] - zm) * (env[k] - zm);
        z2 += v, z4 += v * v;
    }
    double mesh = 0;
    for (size_t h = 1; h <= m->H; h++)
        mesh += amp_at(c, u, a, h * (size_t)m->Z, N);
    const double Nd = (double)N;
    out[0] = ratio(smax - smin, mesh);
    out[1] = ratio(Nd * d4, d2 * d2);
    out[2] = ratio(Nd * Nd * d6, d2 * d2 * d2);
    out[3] = ratio(Nd * Nd * Nd * d8, d2 * d2 * d2 * d2);
    out[4] = ratio(Nd * e4, e2 * e2);
    out[5] = ratio(Nd * z4, z2 * z2);
    out[6] = ratio(sqrt(d2 / Nd), sqrt(g2 / Nd));
    out[7] = NAN;
    if ((size_t)m->Z <= m->half) {
        double side = 0;
        for (int j = 1; j <= 6; j++) {
            if ((size_t)(m->Z + j) <= m->half) side += amp_at(c, u, a, (size_t)(m->Z + j), N);
            if (m->Z - j >= 1) side += amp_at(c, u, a, (size_t)(m->Z - j), N);
        }
        out[7] = ratio(side, amp_at(c, u, a, (size_t)m->Z, N));
    }
    out[8] = NAN;
    res[0] = e2, res[1] = e4;
}

/* ---- banks and the evaluation ---- */

typedef struct {
    void (*lock)(int);
    const api_detect_kin *kin;
    api_detect_plan tp[DT_NSHAFTS], rp;
    masks mk[DT_NSHAFTS];
    envtab et;
    size_t N[DT_NSHAFTS], n;
    const double *tbank[DT_NSHAFTS]; /* K comps of the unit noise of each shaft */
    api_detect_bank *tb[DT_NSHAFTS]; /* their handles */
    const float *rbank;              /* K * 3np: u - ubar, z_u (re, im), of role rrole */
    api_detect_bank *rb;             /* its handle */
    int rrole;
    double *work; /* a comp of the clean TSA, then the envelope buffer */
    float *xc;    /* a record's parts: x - xbar, z (re, im): 3np */
    double *rec;  /* a record as doubles */
} ctx;

typedef struct {
    ctx *c;
    int role, h;
} bank_job;

static void *make_tsa_bank(void *v) {
    const bank_job *b = v;
    ctx *c = b->c;
    const int h = b->h;
    const size_t N = c->N[h];
    double *mem = malloc(K * comp_size(N) * sizeof *mem);
    for (int k = 0; mem && k < K; k++) {
        comp u;
        comp_at(&u, mem + (size_t)k * comp_size(N), N);
        dt_rng r;
        dt_rng_seed(&r, API_DETECT_SEED ^ (uint64_t)b->role, (uint64_t)h * 1000 + (uint64_t)k);
        for (size_t i = 0; i < N; i++)
            u.s[i] = dt_rng_gauss(&r);
        decompose(&c->tp[h], &c->mk[h], &u);
    }
    return mem;
}

/* The TSA banks of a role (from the cache when made for the same masks). 0 or -1. */
static int tsa_banks(ctx *c, int role) {
    for (int h = 0; h < DT_NSHAFTS; h++) {
        api_detect_bank_put(c->tb[h]);
        c->tb[h] = NULL, c->tbank[h] = NULL;
        if (c->N[h] < 8) continue;
        api_detect_bank_key key = {{0}};
        const masks *m = &c->mk[h];
        key.v[0] = (uint64_t)role, key.v[1] = m->N, key.v[2] = (uint64_t)m->Z;
        /* the masks follow from N, Z and the regular order beyond the mesh (a whole firing
         * order), if any */
        for (size_t k = 1; k <= m->half; k++)
            if (m->reg[k] && k % (size_t)m->Z) key.v[3] = k;
        bank_job b = {c, role, h};
        c->tbank[h] =
            api_detect_bank_get(2 + role * DT_NSHAFTS + h, &key, make_tsa_bank, &b, &c->tb[h]);
        if (!c->tbank[h]) return -1;
    }
    return 0;
}

static void rec_free(ctx *c) {
    api_detect_plan_free(&c->rp, c->lock);
    free(c->et.tab);
    api_detect_bank_put(c->rb);
    free(c->xc), free(c->rec);
    c->et.tab = NULL, c->rbank = NULL, c->rb = NULL, c->xc = NULL, c->rec = NULL;
    c->n = 0;
}

static void *make_rec_bank(void *v) {
    const bank_job *b = v;
    const envtab *t = &b->c->et;
    const size_t np = t->np;
    float *mem = malloc((size_t)K * 3 * np * sizeof *mem);
    double *x = malloc(t->n * sizeof *x);
    for (int k = 0; mem && x && k < K; k++) {
        dt_rng r;
        dt_rng_seed(&r, API_DETECT_SEED ^ (uint64_t)b->role, 2000 + (uint64_t)k);
        for (size_t i = 0; i < t->n; i++)
            x[i] = dt_rng_gauss(&r);
        float *o = mem + (size_t)k * 3 * np;
        api_detect_rec_parts(&b->c->rp, t, x, o, o + np, o + 2 * np);
    }
    if (!x) free(mem), mem = NULL;
    free(x);
    return mem;
}

/* The record bank of a role at n samples (taken again when n or the role changes; from the
 * cache when made for the same length and band). 0 or -1. */
static int rec_bank(ctx *c, size_t n, int role) {
    if (n == c->n && role == c->rrole && c->rbank) return 0;
    if (n != c->n) {
        rec_free(c);
        if (n < 4) return 0;
        c->n = n;
        if (api_detect_envtab_make(&c->et, c->kin, n) ||
            api_detect_plan_make(&c->rp, c->et.m, c->lock))
            return -1;
        c->xc = malloc(3 * c->et.np * sizeof *c->xc);
        c->rec = malloc(n * sizeof *c->rec);
        if (!c->xc || !c->rec) return -1;
    }
    api_detect_bank_put(c->rb);
    c->rb = NULL;
    c->rrole = role;
    const envtab *t = &c->et;
    api_detect_bank_key key = {{0}};
    key.v[0] = (uint64_t)role, key.v[1] = t->n, key.v[2] = t->m, key.v[3] = t->k1;
    key.v[4] = t->k2, key.v[5] = (uint64_t)t->ok;
    bank_job b = {c, role, 0};
    c->rbank = api_detect_bank_get(role, &key, make_rec_bank, &b, &c->rb);
    return c->rbank ? 0 : -1;
}

/* The draws of job j: out[(s * PER + i) * K + k]; nd draws for signal s (1: as it is).
 * base_res: the base's residual sums of squares per draw [(s * 2 + h) * K + k] (read for a
 * compared job, written for the base). sigma[s]: the record's noise. */
static int eval_job(ctx *c, const api_detect_job *j, const double *sigma, const int *nd,
                    const uint64_t want, double *out, double *base_res, int is_base) {
    int any_rec = 0;
    for (int s = 0; s < DT_NSIGNALS; s++)
        any_rec |= j->rec[s] != NULL && (want >> s & 1);
    if (any_rec && rec_bank(c, j->n, !is_base)) return -1;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        double *o = out + (size_t)s * PER * K;
        for (size_t i = 0; i < (size_t)PER * K; i++)
            o[i] = NAN;
        if (!(want >> s & 1)) continue;
        const int draws = nd[s];
        const double sig = draws == 1 ? 0 : sigma[s];
        if (j->rec[s] && c->rbank && isfinite(sig)) {
            for (size_t i = 0; i < c->n; i++)
                c->rec[i] = (double)j->rec[s][i];
            const size_t np = c->et.np;
            float *xc = c->xc;
            api_detect_rec_parts(&c->rp, &c->et, c->rec, xc, xc + np, xc + 2 * np);
            for (int k = 0; k < draws; k += DP) {
                int kd[DP];
                const float *b[DP];
                for (int d = 0; d < DP; d++) {
                    kd[d] = k + d < draws ? k + d : k;
                    b[d] = c->rbank + (size_t)kd[d] * 3 * np;
                }
                double v[DP][NR];
                api_detect_rec_draws(&c->et, xc, xc + np, xc + 2 * np, b, sig, v);
                for (int d = 0; d < DP; d++)
                    for (int i = 0; i < NR; i++)
                        o[(size_t)i * K + (size_t)kd[d]] = v[d][i];
            }
        }
        for (int h = 0; h < DT_NSHAFTS; h++) {
            const size_t N = c->N[h];
            double *rs = base_res + ((size_t)s * DT_NSHAFTS + (size_t)h) * K;
            if (is_base)
                for (int k = 0; k < K; k++)
                    rs[k] = NAN;
            if (!j->tsa[h] || !(j->tsa_have[h] >> s & 1) || j->N[h] != N || !c->tbank[h] ||
                j->R[h] < 1 || !isfinite(sig) || dt_signal_is_input(s))
                continue;
            comp cc;
            comp_at(&cc, c->work, N);
            for (size_t i = 0; i < N; i++)
                cc.s[i] = (double)j->tsa[h][(size_t)s * N + i];
            decompose(&c->tp[h], &c->mk[h], &cc);
            const double a = sig / sqrt((double)j->R[h]);
            double *env = c->work + comp_size(N);
            for (int k = 0; k < draws; k++) {
                comp u; /* read only (tsa_draw takes it const): the shared bank */
                comp_at(&u, (double *)(uintptr_t)(c->tbank[h] + (size_t)k * comp_size(N)), N);
                double v[API_NTSA_IND], res[2];
                tsa_draw(&c->mk[h], &cc, &u, a, env, v, res);
                /* na4_star: the job's fourth-power sum over the base's sum of squares, draw by
                 * draw (the base's own: its na4) */
                if (is_base) rs[k] = res[0];
                v[8] = ratio((double)N * res[1], rs[k] * rs[k]);
                for (int i = 0; i < API_NTSA_IND; i++)
                    o[(size_t)(NR + h * API_NTSA_IND + i) * K + (size_t)k] = v[i];
            }
        }
    }
    return 0;
}

static void ctx_free(ctx *c) {
    for (int h = 0; h < DT_NSHAFTS; h++) {
        api_detect_plan_free(&c->tp[h], c->lock);
        free(c->mk[h].reg);
        api_detect_bank_put(c->tb[h]);
    }
    rec_free(c);
    free(c->work);
}

int api_detect_eval(const api_detect_opts *o, const api_detect_kin *kin, const api_detect_job *base,
                    const api_detect_job *jobs, size_t njobs, double *const *out, int *nd,
                    uint64_t *own) {
    ctx c;
    memset(&c, 0, sizeof c);
    c.lock = o->plan_lock, c.kin = kin;
    uint64_t want = 0;
    *own = base->own_noise;
    for (size_t j = 0; j < njobs; j++)
        *own |= jobs[j].own_noise;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (o->all || api_signal_measured(s)) want |= (uint64_t)1 << s;
        nd[s] = *own >> s & 1 ? 1 : K;
    }
    *own &= want;
    int bad = 0;
    size_t maxN = 8;
    for (int h = 0; h < DT_NSHAFTS; h++) {
        c.N[h] = base->tsa[h] ? base->N[h] : 0;
        if (c.N[h] < 8) continue;
        maxN = c.N[h] > maxN ? c.N[h] : maxN;
        bad |= api_detect_plan_make(&c.tp[h], c.N[h], c.lock) ||
               masks_make(&c.mk[h], c.N[h], kin->Z[h], kin->fe_order[h]);
    }
    c.work = malloc((comp_size(maxN) + padded(maxN)) * sizeof *c.work);
    bad |= !c.work;
    double sigma[DT_NSIGNALS];
    for (int s = 0; s < DT_NSIGNALS; s++)
        sigma[s] = base->rms[s] * pow(10, -o->snr_db / 20);
    double *base_res = malloc((size_t)DT_NSIGNALS * DT_NSHAFTS * K * sizeof *base_res);
    bad |= !base_res;
    if (!bad) {
        bad |= tsa_banks(&c, 0) || eval_job(&c, base, sigma, nd, want, out[0], base_res, 1);
        bad |= tsa_banks(&c, 1);
        for (size_t j = 0; j < njobs && !bad; j++)
            bad |= eval_job(&c, &jobs[j], sigma, nd, want, out[j + 1], base_res, 0);
    }
    free(base_res);
    ctx_free(&c);
    return bad ? -1 : 0;
}

/* ---- statistics ---- */

static int by_value(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double api_detect_median(double *v, int n) {
    int m = 0;
    for (int i = 0; i < n; i++)
        if (isfinite(v[i])) v[m++] = v[i];
    if (m == 0) return NAN;
    qsort(v, (size_t)m, sizeof *v, by_value);
    return m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
}

double api_detect_auc(const double *j, int nj, const double *b, int nb) {
    double u = 0;
    long pairs = 0;
    for (int x = 0; x < nj; x++) {
        if (!isfinite(j[x])) continue;
        for (int y = 0; y < nb; y++) {
            if (!isfinite(b[y])) continue;
            u += j[x] > b[y] ? 1 : j[x] == b[y] ? 0.5 : 0;
            pairs++;
        }
    }
    return pairs ? u / (double)pairs : NAN;
}
