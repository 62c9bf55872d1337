/* The measurement chain of DIAGNOSTICS.md 8 (see dt_chain.h for the scheme).
 *
 * Cell integrals: inside an accepted step every channel is its cubic Hermite polynomial in
 * s = (t - t0)/h, so its integral against the triangle of a node is exact: per step and cell
 * overlap [sa, sb] four basis integrals and four first moments (scalars), then 8 products per
 * channel. Steps end on every jump of k(t) (the integrator's breakpoints), so nothing jumps
 * inside one; a jump between steps is integrated exactly on both sides.
 * Record: the node of cell j is final once a step has passed the end of cell j; it goes through
 * the cascade at once (a ring of frames per stage), so memory is a few hundred frames whatever
 * the record's length, and sample n is out as soon as the steps reach t_n + half / (P fs).
 * Halfband stage taps: the ideal half-band sinc times a Kaiser window (beta for 105 dB); the
 * last stage (2 fs -> fs) has its transition in (0.45, 0.55) fs, the earlier ones pass to
 * 0.55 fs and stop from their rate/2 - 0.55 fs, so that the single-rate equivalent of the
 * cascade is >= 100 dB down everywhere from 0.55 fs to P fs/2. The compensation at fs is the
 * least-squares fit of 1 / (triangle x cascade) on [0, 0.45] fs.
 * TSA: FFTW for the transforms (plans made with FFTW_ESTIMATE under FFTW's own planner lock,
 * fftw_make_planner_thread_safe: dt_simulate runs in several threads, beside callers that plan
 * too). */
#include "dt_chain.h"
#include "dt_internal.h"
#include "dt_vector.h"
#include <fftw3.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* Halfband half lengths (odd): the last stage (transition 0.1 fs at 2 fs) and the others
 * (transition >= 0.9 fs at 4 fs or more); tests/core/test_chain.c measures the response. */
enum { K_LAST = 67, K_EARLY = 13, K_COMP = 5 };
#define KAISER_BETA 10.61 /* 0.1102 (A - 8.7), A = 105 dB */

size_t dt_chain_stride(const dt_chain_layout *L) {
    return ((size_t)(L->nh + L->nd) + 3) / 4 * 4;
}

/* ---- FIR design ---- */

static double bessel_i0(double x) {
    double sum = 1, term = 1;
    for (int j = 1; j < 200 && term > 1e-17 * sum; j++) {
        term *= (x / (2 * j)) * (x / (2 * j));
        sum += term;
    }
    return sum;
}

static double sinc(double x) {
    return x == 0 ? 1 : sin(M_PI * x) / (M_PI * x);
}

/* Halfband amplitude at nu (cycles per sample of its input rate). */
static double halfband_at(const double *h, int K, double nu) {
    double a = 0.5;
    for (int i = 0; 2 * i + 1 <= K; i++)
        a += 2 * h[i] * cos(2 * M_PI * nu * (2 * i + 1));
    return a;
}

static double comp_at(const dt_chain_fir *fir, double f_over_fs) {
    double a = fir->c[0];
    for (int k = 1; k <= fir->Kc; k++)
        a += 2 * fir->c[k] * cos(2 * M_PI * k * f_over_fs);
    return a;
}

static double cascade_at(const dt_chain_fir *fir, int P, double f_over_fs) {
    double a = 1, rate = P; /* stage s's input rate in units of fs */
    for (int s = 0; s < fir->stages; s++, rate /= 2)
        a *= halfband_at(fir->h[s], fir->K[s], f_over_fs / rate);
    return a;
}

double dt_chain_fir_response_digital(const dt_chain_fir *fir, int P, double f_over_fs) {
    return cascade_at(fir, P, f_over_fs) * comp_at(fir, f_over_fs);
}

double dt_chain_fir_response(const dt_chain_fir *fir, int P, double f_over_fs) {
    const double tri = sinc(f_over_fs / P);
    return tri * tri * dt_chain_fir_response_digital(fir, P, f_over_fs);
}

/* Gaussian elimination with partial pivoting of the small system a x = b (n <= 16). */
static void solve_small(int n, double a[16][16], double *b) {
    for (int i = 0; i < n; i++) {
        int p = i;
        for (int r = i + 1; r < n; r++)
            if (fabs(a[r][i]) > fabs(a[p][i])) p = r;
        for (int c = 0; c < n; c++) {
            const double t = a[i][c];
            a[i][c] = a[p][c], a[p][c] = t;
        }
        const double t = b[i];
        b[i] = b[p], b[p] = t;
        for (int r = i + 1; r < n; r++) {
            const double q = a[r][i] / a[i][i];
            for (int c = i; c < n; c++)
                a[r][c] -= q * a[i][c];
            b[r] -= q * b[i];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        for (int c = i + 1; c < n; c++)
            b[i] -= a[i][c] * b[c];
        b[i] /= a[i][i];
    }
}

void dt_chain_fir_design(int P, dt_chain_fir *fir) {
    memset(fir, 0, sizeof *fir);
    int S = 0;
    while ((1 << S) < P)
        S++;
    fir->stages = S;
    const double i0b = bessel_i0(KAISER_BETA);
    for (int s = 0; s < S; s++) {
        const int K = s == S - 1 ? K_LAST : K_EARLY;
        fir->K[s] = K;
        for (int i = 0; 2 * i + 1 <= K; i++) {
            const int k = 2 * i + 1;
            const double r = (double)k / (K + 1);
            const double w = bessel_i0(KAISER_BETA * sqrt(1 - r * r)) / i0b;
            fir->h[s][i] = sin(M_PI * k / 2) / (M_PI * k) * w;
        }
    }
    /* compensation: least squares of c . phi(f) * D(f) = 1 on [0, 0.45] fs, D = triangle x
     * cascade, phi_0 = 1, phi_k = 2 cos(2 pi k f) */
    const int n = K_COMP + 1;
    double a[16][16] = {{0}}, b[16] = {0};
    const int G = 400;
    for (int g = 0; g <= G; g++) {
        const double f = 0.45 * g / G, tri = sinc(f / P);
        const double d = tri * tri * cascade_at(fir, P, f);
        double phi[16];
        phi[0] = d;
        for (int k = 1; k < n; k++)
            phi[k] = 2 * cos(2 * M_PI * k * f) * d;
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++)
                a[i][j] += phi[i] * phi[j];
            b[i] += phi[i];
        }
    }
    solve_small(n, a, b);
    fir->Kc = K_COMP;
    for (int k = 0; k < n; k++)
        fir->c[k] = b[k];
    long first = -K_COMP; /* the first input each level needs for output 0 */
    for (int s = S - 1; s >= 0; s--)
        first = 2 * first - fir->K[s];
    fir->half = (int)-first;
}

/* ---- cell integrals ---- */

/* Antiderivatives of the Hermite basis (H00, H10, H01, H11) and of s times each. */
static void basis_int(double s, double A[4], double B[4]) {
    const double s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
    A[0] = 0.5 * s4 - s3 + s;
    A[1] = 0.25 * s4 - (2.0 / 3) * s3 + 0.5 * s2;
    A[2] = -0.5 * s4 + s3;
    A[3] = 0.25 * s4 - s3 / 3;
    B[0] = 0.4 * s5 - 0.75 * s4 + 0.5 * s2;
    B[1] = 0.2 * s5 - 0.5 * s4 + s3 / 3;
    B[2] = -0.4 * s5 + 0.75 * s4;
    B[3] = 0.2 * s5 - 0.25 * s4;
}

/* A node's weights from one step: channel c gets w[0] y0[c] + w[1] f0[c] + w[2] y1[c] +
 * w[3] f1[c], derivative channel d the same with d[] of its source. */
typedef struct {
    double w[4], d[4];
} node_w;

/* Adds the part of step st inside cell [cl, cl + dx) to the weights of the nodes at its ends
 * (l at cl, r at cl + dx). Nothing when the overlap is empty. */
static void cell_weights(const dt_chain_step *st, double cl, double dx, node_w *l, node_w *r) {
    const double h = st->t1 - st->t0;
    const double a = st->t0 > cl ? st->t0 : cl, b = st->t1 < cl + dx ? st->t1 : cl + dx;
    if (!(b > a) || !(h > 0)) return;
    const double sa = (a - st->t0) / h, sb = (b - st->t0) / h;
    double Aa[4], Ba[4], Ab[4], Bb[4];
    basis_int(sa, Aa, Ba);
    basis_int(sb, Ab, Bb);
    const double g = h / dx, al = (st->t0 - cl) / dx, be = h / dx, idx = 1 / dx;
    const double scale[4] = {1, h, 1, h}; /* the slopes enter as h f */
    for (int i = 0; i < 4; i++) {
        const double dA = Ab[i] - Aa[i], dB = Bb[i] - Ba[i];
        const double wr = g * (al * dA + be * dB) * scale[i], wa = g * dA * scale[i];
        l->w[i] += wa - wr;
        r->w[i] += wr;
        l->d[i] += wa * idx; /* a derivative's cell integral: its source's difference */
        r->d[i] -= wa * idx;
    }
}

/* Adds step st's part with weights w to node frame n. d0: the derivative channels' sources
 * are the Hermite channels d0, d0 + 1, ... (vectorised), or -1 (L->dsrc, one by one). */
DT_VECTOR_CLONES
static void add_node(const dt_chain_layout *L, int d0, const dt_chain_step *st, const node_w *w,
                     double *restrict n) {
    const double *y0 = st->y0, *f0 = st->f0, *y1 = st->y1, *f1 = st->f1;
    const double w0 = w->w[0], w1 = w->w[1], w2 = w->w[2], w3 = w->w[3];
    const int nh = L->nh;
    for (int c = 0; c < nh; c++)
        n[c] += w0 * y0[c] + w1 * f0[c] + w2 * y1[c] + w3 * f1[c];
    const double e0 = w->d[0], e1 = w->d[1], e2 = w->d[2], e3 = w->d[3];
    double *restrict nd = n + nh;
    if (d0 >= 0) {
        const double *ya = y0 + d0, *fa = f0 + d0, *yb = y1 + d0, *fb = f1 + d0;
        for (int d = 0; d < L->nd; d++)
            nd[d] += e0 * ya[d] + e1 * fa[d] + e2 * yb[d] + e3 * fb[d];
        return;
    }
    for (int d = 0; d < L->nd; d++) {
        const int c = L->dsrc[d];
        nd[d] += e0 * y0[c] + e1 * f0[c] + e2 * y1[c] + e3 * f1[c];
    }
}

/* A layout kept with its own copy of dsrc (DT_CHAIN_MAX_CH ints); returns its stride, and in
 * *d0 add_node's d0 (dsrc[0] when dsrc runs on by ones, else -1). */
static size_t layout_copy(const dt_chain_layout *L, dt_chain_layout *to, int *dsrc, int *d0) {
    *to = *L;
    if (L->nd) memcpy(dsrc, L->dsrc, (size_t)L->nd * sizeof *L->dsrc); /* dsrc may be NULL */
    to->dsrc = dsrc;
    *d0 = L->nd ? dsrc[0] : 0;
    for (int d = 1; d < L->nd; d++)
        if (dsrc[d] != dsrc[0] + d) *d0 = -1;
    return dt_chain_stride(L);
}

/* ---- the record ---- */

struct dt_chain_fold {
    dt_chain_layout L;
    int dsrc[DT_CHAIN_MAX_CH], d0;
    size_t stride, M;
    long cells; /* R * M, from origin */
    double origin, dx;
    double *node;
    long next_j;   /* dt_chain_fold_add_node: the node expected next, */
    size_t next_k; /* and its place */
    /* fed the record's first halfband outputs (dt_chain_rec_attach): M and cells halved, K its half
     * length, hb its taps; edge the raw record nodes c in [-K, K] and [C - K, C + K] (C the
     * record cells of the R revolutions), wrap the wrap's correction of node 0 (see there) */
    int half, K, fixed;
    long C;
    double hb[128];
    double *edge, *wrap;
};

typedef struct {
    double *ring; /* size frames of stride doubles */
    long size;    /* a power of two */
    long first;   /* first input index used */
} level;

struct dt_chain_rec {
    dt_chain_layout L;
    int dsrc[DT_CHAIN_MAX_CH], d0;
    size_t stride;
    double t0, fs, dx;
    size_t n, done;
    int P;
    dt_chain_fir fir;
    long j_first, j_last; /* nodes pushed into the cascade */
    long next_node;       /* nodes below are complete */
    level lv[5];          /* lv[s]: input of stage s; lv[stages]: the compensation's */
    dt_chain_emit_fn emit;
    void *ctx;
    dt_chain_fold *fold[2]; /* folds on the record's grid, fed its nodes */
    long fold_off[2];       /* fold node = record node - fold_off */
    int nfold;
};

static double *frame(const level *v, long i, size_t stride) {
    return v->ring + (size_t)(i & (v->size - 1)) * stride;
}

/* out[k] = c0 x0[k] + sum over j < n of h[j] (a[j][k] + b[j][k]), k < st (a multiple of 4),
 * the terms in this order for every k (the bits do not depend on the vector width): 16
 * channels at a time, their sums held in registers across the taps (GCC's vectors: left to
 * itself it kept them in memory, stored and loaded again at every tap). */
#if defined(__GNUC__)
typedef double v4d __attribute__((vector_size(32), aligned(8))); /* frames align to 8 only */
#define v4_at(p) (*(const v4d *)(p))
DT_VECTOR_CLONES
static void fir_sym(double *out, size_t st, double c0, const double *x0, const double *h, int n,
                    const double *const *a, const double *const *b) {
    size_t k0 = 0;
    for (; k0 + 16 <= st; k0 += 16) {
        v4d s0 = c0 * v4_at(x0 + k0), s1 = c0 * v4_at(x0 + k0 + 4);
        v4d s2 = c0 * v4_at(x0 + k0 + 8), s3 = c0 * v4_at(x0 + k0 + 12);
        for (int j = 0; j < n; j++) {
            const double *pa = a[j] + k0, *pb = b[j] + k0, hj = h[j];
            s0 += hj * (v4_at(pa) + v4_at(pb));
            s1 += hj * (v4_at(pa + 4) + v4_at(pb + 4));
            s2 += hj * (v4_at(pa + 8) + v4_at(pb + 8));
            s3 += hj * (v4_at(pa + 12) + v4_at(pb + 12));
        }
        *(v4d *)(out + k0) = s0, *(v4d *)(out + k0 + 4) = s1;
        *(v4d *)(out + k0 + 8) = s2, *(v4d *)(out + k0 + 12) = s3;
    }
    for (; k0 < st; k0 += 4) {
        v4d s0 = c0 * v4_at(x0 + k0);
        for (int j = 0; j < n; j++)
            s0 += h[j] * (v4_at(a[j] + k0) + v4_at(b[j] + k0));
        *(v4d *)(out + k0) = s0;
    }
}
#else
static void fir_sym(double *out, size_t st, double c0, const double *x0, const double *h, int n,
                    const double *const *a, const double *const *b) {
    for (size_t k = 0; k < st; k++) {
        double s = c0 * x0[k];
        for (int j = 0; j < n; j++)
            s += h[j] * (a[j][k] + b[j][k]);
        out[k] = s;
    }
}
#endif

/* Input i of level s is x (NULL: already in its place, the first stage's nodes). */
static void push(dt_chain_rec *r, int s, long i, const double *x) {
    level *v = &r->lv[s];
    const size_t st = r->stride;
    if (x) memcpy(frame(v, i, st), x, st * sizeof *x);
    double out[DT_CHAIN_MAX_CH];
    const double *a[128], *b[128]; /* the taps' frames: K <= 255 (dt_chain_fir's h) */
    if (s == r->fir.stages) {      /* the compensation: output n = i - Kc */
        const int K = r->fir.Kc;
        const long o = i - K;
        if (o - K < v->first || o < 0 || o >= (long)r->n) return;
        for (int j = 1; j <= K; j++)
            a[j - 1] = frame(v, o - j, st), b[j - 1] = frame(v, o + j, st);
        fir_sym(out, st, r->fir.c[0], frame(v, o, st), r->fir.c + 1, K, a, b);
        r->emit((size_t)o, out, r->ctx);
        r->done = (size_t)o + 1;
        return;
    }
    const int K = r->fir.K[s];
    if ((i - K) & 1) return;
    const long o = (i - K) / 2; /* output o is at input 2o */
    if (2 * o - K < v->first) return;
    int n = 0;
    for (; 2 * n + 1 <= K; n++)
        a[n] = frame(v, 2 * o - 2 * n - 1, st), b[n] = frame(v, 2 * o + 2 * n + 1, st);
    fir_sym(out, st, 0.5, frame(v, 2 * o, st), r->fir.h[s], n, a, b);
    for (int f = 0; s == 0 && f < r->nfold; f++) /* folds of the first stage's outputs */
        if (r->fold[f]->half) dt_chain_fold_add_node(r->fold[f], o - r->fold_off[f] / 2, out);
    push(r, s + 1, o, out);
}

dt_chain_rec *dt_chain_rec_new(const dt_chain_layout *L, double t0, double fs, size_t n, int P,
                               dt_chain_emit_fn emit, void *ctx) {
    if (L->nh + L->nd > DT_CHAIN_MAX_CH || P < 2 || P > 16 || (P & (P - 1))) return NULL;
    dt_chain_rec *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    r->stride = layout_copy(L, &r->L, r->dsrc, &r->d0);
    r->t0 = t0, r->fs = fs, r->n = n, r->P = P;
    r->dx = 1 / (fs * P);
    r->emit = emit, r->ctx = ctx;
    dt_chain_fir_design(P, &r->fir);
    const int S = r->fir.stages;
    long first = -r->fir.Kc, last = (long)n - 1 + r->fir.Kc;
    r->lv[S].first = first;
    for (int s = S; s >= 0; s--) {
        const int K = s == S ? r->fir.Kc : r->fir.K[s];
        long size = 8;
        while (size < 2 * K + 4)
            size *= 2;
        r->lv[s].size = size;
        r->lv[s].ring = calloc((size_t)size * r->stride, sizeof(double));
        if (!r->lv[s].ring) {
            dt_chain_rec_free(r);
            return NULL;
        }
        if (s < S) {
            first = 2 * first - K, last = 2 * last + K;
            r->lv[s].first = first;
        }
    }
    r->j_first = first, r->j_last = last;
    r->next_node = first - 1;
    return r;
}

void dt_chain_rec_free(dt_chain_rec *r) {
    if (!r) return;
    for (int s = 0; s < 5; s++)
        free(r->lv[s].ring);
    free(r);
}

double dt_chain_rec_t_start(const dt_chain_rec *r) {
    return r->t0 + (double)(r->j_first - 1) * r->dx;
}

double dt_chain_rec_t_stop(const dt_chain_rec *r) {
    return r->t0 + (double)(r->j_last + 1) * r->dx;
}

size_t dt_chain_rec_done(const dt_chain_rec *r) {
    return r->done;
}

/* Record node c (from the fold's origin) of a fold on the record's grid: into its sums, or
 * (half) kept where the first stage's outputs reach past the revolutions (fold_fix). */
static void fold_take(dt_chain_fold *g, long c, const double *x) {
    if (!g->half) {
        dt_chain_fold_add_node(g, c, x);
        return;
    }
    const long K = g->K;
    long e = -1;
    if (c >= -K && c <= K) e = c + K;
    if (c >= g->C - K && c <= g->C + K) e = c - g->C + 3 * K + 1;
    if (e >= 0) memcpy(g->edge + (size_t)e * g->stride, x, g->stride * sizeof *x);
}

void dt_chain_rec_add(dt_chain_rec *r, const dt_chain_step *st) {
    const size_t sd = r->stride;
    /* from the first cell not complete: a step that ends within rounding of a cell's end may
     * leave it open; the next one closes it (its overlap there is empty or a sliver). Node j
     * takes this step's parts of cells j - 1 and j at once (wj). */
    const long j0 = r->next_node;
    long j = j0;
    node_w wj = {{0}, {0}};
    for (; j <= r->j_last; j++) {
        const double cl = r->t0 + (double)j * r->dx;
        /* nodes are summed in place in the first stage's ring (node j at its input j) */
        double *nl = frame(&r->lv[0], j, sd);
        if (cl >= st->t1) { /* the step ended on cell j - 1's end */
            if (j > j0) add_node(&r->L, r->d0, st, &wj, nl);
            break;
        }
        node_w wn = {{0}, {0}};
        cell_weights(st, cl, r->dx, &wj, &wn);
        add_node(&r->L, r->d0, st, &wj, nl);
        for (int f = 0; f < r->nfold; f++) {
            /* a fold wraps: its node 0 takes the right half of its last cell, not of the
             * cell before it (which the record's node has) */
            const long c = j - r->fold_off[f];
            if (c != -1 && c != r->fold[f]->C - 1) continue;
            double half[DT_CHAIN_MAX_CH] = {0};
            node_w wl = {{0}, {0}}, wr = {{0}, {0}};
            cell_weights(st, cl, r->dx, &wl, &wr);
            add_node(&r->L, r->d0, st, &wr, half);
            double *w0 = r->fold[f]->half ? r->fold[f]->wrap : r->fold[f]->node;
            for (size_t k = 0; k < r->fold[f]->stride; k++)
                w0[k] += c < 0 ? -half[k] : half[k];
        }
        wj = wn;
        if (r->t0 + (double)(j + 1) * r->dx > st->t1) { /* cell j goes on */
            add_node(&r->L, r->d0, st, &wj, frame(&r->lv[0], j + 1, sd));
            break;
        }
        if (j >= r->j_first) push(r, 0, j, NULL); /* node j has both its cells */
        for (int f = 0; f < r->nfold; f++)
            fold_take(r->fold[f], j - r->fold_off[f], nl);
        /* node j + 2 is summed next (its slot held node j + 2 - size, long used) */
        memset(frame(&r->lv[0], j + 2, sd), 0, sd * sizeof *nl);
        r->next_node = j + 1;
    }
}

/* ---- the TSA ---- */

dt_chain_fold *dt_chain_fold_new(const dt_chain_layout *L, double origin, double dx, size_t M,
                                 long R) {
    if (L->nh + L->nd > DT_CHAIN_MAX_CH || M < 2 || R < 1) return NULL;
    dt_chain_fold *g = calloc(1, sizeof *g);
    if (!g) return NULL;
    g->stride = layout_copy(L, &g->L, g->dsrc, &g->d0);
    g->M = M, g->cells = R * (long)M, g->C = g->cells;
    g->origin = origin, g->dx = dx;
    g->next_j = -1;
    g->node = calloc(M * g->stride, sizeof(double));
    if (!g->node) {
        free(g);
        return NULL;
    }
    return g;
}

void dt_chain_fold_free(dt_chain_fold *g) {
    if (!g) return;
    free(g->node);
    free(g->edge);
    free(g);
}

/* Raw record node c of a half fold (c in its edge windows). */
static const double *edge_at(const dt_chain_fold *g, long c) {
    const long e = c <= g->K ? c + g->K : c - g->C + 3 * g->K + 1;
    return g->edge + (size_t)e * g->stride;
}

/* A half fold's sums are of the first stage's outputs y_p = sum_d t_d x_(2p + d) (t_0 = 1/2,
 * t_d = h[(|d| - 1)/2] for odd d) over the record's nodes x; the synchronous average wants
 * them over the revolutions made periodic (period C, node 0 with its wrap). They differ only
 * where a window reaches c <= 0 or c >= C: there the difference, sum_d t_d (xp - x) at
 * c = 2p + d, is added (xp_c = x_(c + C) for c < 0, x_0 + wrap at 0 and C, x_(c - C) past C).
 * Then the sums are the circular halfband of the node sums, decimated by 2: exact. Once. */
static void fold_fix(dt_chain_fold *g) {
    if (!g->half || g->fixed) return;
    g->fixed = 1;
    const long K = g->K, C = g->C, P = C / 2;
    const size_t sd = g->stride;
    for (long p = 0; p < P; p++) {
        if (p > K / 2 && 2 * p + K < C) p = (C - K) / 2; /* the interior needs nothing */
        double *w = g->node + (size_t)(p % (long)g->M) * sd;
        for (long d = -K; d <= K; d++) {
            const long c = 2 * p + d;
            if ((d != 0 && !(d & 1)) || (c > 0 && c < C)) continue;
            const double t = d ? g->hb[(labs(d) - 1) / 2] : 0.5;
            const double *xa = c < 0   ? edge_at(g, c + C)
                               : c > C ? edge_at(g, c - C)
                                       : edge_at(g, 0);
            const double *x = edge_at(g, c);
            const int wr = c == 0 || c == C;
            for (size_t k = 0; k < sd; k++)
                w[k] += t * ((c == 0 ? 0 : xa[k] - x[k]) + (wr ? g->wrap[k] : 0));
        }
    }
}

double *dt_chain_fold_nodes(dt_chain_fold *g, size_t *M, size_t *stride) {
    fold_fix(g);
    *M = g->M;
    *stride = g->stride;
    return g->node;
}

void dt_chain_fold_add(dt_chain_fold *g, const dt_chain_step *st) {
    if (st->t1 <= g->origin) return;
    long j = (long)floor((st->t0 - g->origin) / g->dx);
    if (j < 0) j = 0;
    const size_t sd = g->stride, M = g->M;
    size_t k = (size_t)(j % (long)M);
    node_w wk = {{0}, {0}}; /* node k's from this step: cells j - 1 and j at once */
    for (; j < g->cells; j++) {
        const double cl = g->origin + (double)j * g->dx;
        if (cl >= st->t1) break;
        const size_t k1 = k + 1 == M ? 0 : k + 1;
        node_w wn = {{0}, {0}};
        cell_weights(st, cl, g->dx, &wk, &wn);
        add_node(&g->L, g->d0, st, &wk, g->node + k * sd);
        wk = wn, k = k1;
    }
    add_node(&g->L, g->d0, st, &wk, g->node + k * sd); /* the last cell's right node */
}

DT_VECTOR_CLONES
void dt_chain_fold_add_node(dt_chain_fold *g, long j, const double *frame) {
    if (j < 0 || j >= g->cells) return;
    /* j mod M without a division where the nodes come in order (the record's) */
    if (j != g->next_j) g->next_k = (size_t)(j % (long)g->M);
    double *w = g->node + g->next_k * g->stride;
    for (size_t c = 0; c < g->stride; c++)
        w[c] += frame[c];
    g->next_j = j + 1;
    g->next_k = g->next_k + 1 == g->M ? 0 : g->next_k + 1;
}

int dt_chain_rec_attach(dt_chain_rec *r, dt_chain_fold *g) {
    const double u = (g->origin - r->t0) / r->dx, off = floor(u + 0.5);
    if (r->nfold == 2 || fabs(g->dx - r->dx) > 1e-12 * r->dx || fabs(u - off) > 1e-6) return 0;
    if (off - 1 < (double)r->j_first || off + (double)g->cells > (double)r->j_last) return 0;
    /* the first stage's outputs when it is not the last (it passes the TSA's orders, to
     * 0.55 fs, and stops what would fold onto them): half the nodes and sums */
    const long K = r->fir.K[0], o = (long)off;
    if (r->fir.stages >= 2 && g->M % 2 == 0 && o % 2 == 0 && g->C > 2 * K + 2 &&
        o - K >= r->j_first && o + g->C + K <= r->j_last && !g->half) {
        g->edge = calloc((size_t)(4 * K + 3) * g->stride, sizeof(double));
        if (g->edge) {
            g->half = 1, g->K = (int)K, g->wrap = g->edge + (size_t)(4 * K + 2) * g->stride;
            memcpy(g->hb, r->fir.h[0], sizeof g->hb);
            g->M /= 2, g->cells = g->C / 2, g->next_j = -1;
        }
    }
    r->fold[r->nfold] = g;
    r->fold_off[r->nfold++] = o;
    return 1;
}

static pthread_once_t planner_once = PTHREAD_ONCE_INIT;
static void planner_safe(void) {
    fftw_make_planner_thread_safe();
}

/* dt_chain_bandlimit; hg: a half fold's halfband (its nodes are M of 2M cells, their
 * transfer the triangle's at 2M times the halfband's), or NULL. */
static int bandlimit(double *w, size_t stride, int nseq, size_t M, long R, size_t N,
                     const dt_chain_deriv *dv, const dt_chain_fold *hg) {
    pthread_once(&planner_once, planner_safe);
    const size_t nc = N / 2 + 1;
    double *in = fftw_malloc(M * sizeof *in), *out = fftw_malloc(N * sizeof *out);
    fftw_complex *X = fftw_malloc((M / 2 + 1) * sizeof *X);
    fftw_complex *C = fftw_malloc(nc * sizeof *C), *D = fftw_malloc(nc * sizeof *D);
    fftw_plan fwd = NULL, bwd = NULL;
    if (in && out && X && C && D) {
        fwd = fftw_plan_dft_r2c_1d((int)M, in, X, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
        bwd = fftw_plan_dft_c2r_1d((int)N, C, out, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
    }
    const size_t mk = (N + 1) / 2; /* orders m < N/2 */
    /* the grid's transfer undone, and the sawtooth of the derivatives' ramps (node 0: the
     * mean of its two sides) as the grid has it */
    double *gain = malloc(mk * sizeof *gain), *saw = malloc(M * sizeof *saw);
    const size_t Mc = hg ? 2 * M : M; /* cells per revolution */
    for (size_t m = 0; gain && m < mk; m++) {
        const double nu = (double)m / (double)Mc, tr = sinc(nu);
        gain[m] = 1 / ((double)M * tr * tr * (hg ? halfband_at(hg->hb, hg->K, nu) : 1));
    }
    for (size_t j = 0; saw && j < M; j++) {
        if (!hg) {
            saw[j] = j ? (double)j / (double)M : 0.5;
            continue;
        }
        double a = 0;
        for (long d = -hg->K; d <= hg->K; d++) {
            if (d != 0 && !(d & 1)) continue;
            const long c = ((long)(2 * j) + d + (long)Mc) % (long)Mc;
            a += (d ? hg->hb[(labs(d) - 1) / 2] : 0.5) * (c ? (double)c / (double)Mc : 0.5);
        }
        saw[j] = a;
    }
    const int ok = fwd && bwd && gain && saw;
    const double inv = 1.0 / (double)R;
    for (int q = 0; ok && q < nseq; q++) {
        for (size_t j = 0; j < M; j++)
            in[j] = w[j * stride + (size_t)q] * inv;
        fftw_execute(fwd);
        memset(C, 0, nc * sizeof *C);
        for (size_t m = 0; m < mk; m++) {
            const double g = gain[m];
            C[m][0] = X[m][0] * g;
            C[m][1] = m ? X[m][1] * g : 0;
        }
        for (int d = 0; dv && d < dv->nd; d++) {
            if (dv->src[d] != q) continue;
            /* the folded source jumps by jump/R at the wrap; its derivative's orders come from
             * it less the ramp of that slope (continuous there: its nodes fold as fast as the
             * source's own smooth part) and the ramp's derivative, the mean f jump / R */
            const double J = dv->jump[d] * inv;
            for (size_t j = 0; j < M; j++)
                in[j] = w[j * stride + (size_t)q] * inv - J * saw[j];
            fftw_execute(fwd);
            memset(D, 0, nc * sizeof *D);
            D[0][0] = dv->f * J;
            for (size_t m = 1; m < mk; m++) {
                const double g = gain[m];
                const double om = 2 * M_PI * (double)m * dv->f;
                D[m][0] = -om * X[m][1] * g;
                D[m][1] = om * X[m][0] * g;
            }
            fftw_execute_dft_c2r(bwd, D, out); /* arrays of the plan's alignment */
            memcpy(dv->out + (size_t)d * N, out, N * sizeof *out);
        }
        fftw_execute(bwd);
        for (size_t k = 0; k < N; k++) /* sequence q is read: its place takes the result */
            w[k * stride + (size_t)q] = out[k];
    }
    if (fwd) fftw_destroy_plan(fwd);
    if (bwd) fftw_destroy_plan(bwd);
    fftw_free(in);
    fftw_free(out);
    fftw_free(X);
    fftw_free(C);
    fftw_free(D);
    free(gain);
    free(saw);
    return ok ? 0 : -1;
}

int dt_chain_bandlimit(double *w, size_t stride, int nseq, size_t M, long R, size_t N,
                       const dt_chain_deriv *dv) {
    return bandlimit(w, stride, nseq, M, R, N, dv, NULL);
}

int dt_chain_fold_bandlimit(dt_chain_fold *g, int nseq, size_t N, const dt_chain_deriv *dv) {
    fold_fix(g);
    return bandlimit(g->node, g->stride, nseq, g->M, g->cells / (long)g->M, N, dv,
                     g->half ? g : NULL);
}
