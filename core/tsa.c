/* TSA accumulation during a run, and measurement noise (DIAGNOSTICS.md 2, 6 and 8).
 *
 * Point sampling (output.anti_alias 0): per shaft a cursor walks the TSA points
 * t_{r,k} = (r + k/N)/f of the whole revolutions in the record, in time order. The
 * integrator's observer hands each accepted step [t0, t1] with its end states and slopes;
 * every point inside is evaluated from the cubic Hermite dense output (the same interpolant
 * that fills the record) and added to the sums. A point that is a record sample (the case
 * where fs/f is whole) is not evaluated twice: the finish step adds the record's own value,
 * after the record's noise is in, so such a point carries that sample's noise exactly. Other
 * points get noise of their own from a separate stream.
 * Band-limited (anti_alias 1, chain.c): per shaft a folded grid of M = P*N cells per
 * revolution takes every step's exact triangle integrals; the finish band-limits them
 * (orders m < N/2 of the continuous average). The noise rules stay: a point that is a record
 * sample gets that sample's noise (the noise, not the filtered value: the TSA of a noisy
 * record is the band-limited TSA plus the average of the noise at those samples), any other
 * point noise of its own.
 * Streams: record noise of signal s is stream s; own noise of signal s on shaft h is stream
 * 64 + 64 h + s; each is drawn in time order, so a seed gives the same bytes every run. */
#include "dt_diag.h"
#include "dt_ode.h"
#include "dt_tsa_internal.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double f;
    int Z;
    size_t N;
    long r0, R;
    size_t p, total; /* next point, R*N */
    double *sum;     /* DT_NSIGNALS * N */
    double min_duration;
    int skipped;         /* the caller asked for no TSA */
    dt_chain_fold *fold; /* band-limited: the node sums (the Hermite channels) */
    int fed;             /* fold fed by the record's chain (its grid), not by the steps */
    double v_start[DT_CHAIN_MAX_CH], v_end[DT_CHAIN_MAX_CH]; /* derivative sources at the */
    int got_start, got_end;                                  /* revolutions' two ends */
} shaft_acc;

struct dt_tsa_acc {
    double t0, fs;
    size_t n;
    shaft_acc sh[2];
    int chained; /* band-limited (dt_tsa_acc_new_chain) */
    dt_frame_fn frame_fn;
    void *frame_ctx;
    int nh, nd; /* chain channels: Hermite, derivative */
    int dsrc[DT_CHAIN_MAX_CH];
};

/* The time of the point at angle k of revolution r. */
static double point_time_rk(const shaft_acc *a, long r, size_t k) {
    return ((double)r + (double)k / (double)a->N) / a->f;
}

static double point_time(const shaft_acc *a, size_t p) {
    return point_time_rk(a, a->r0 + (long)(p / a->N), p % a->N);
}

/* The record sample index a time falls on, or -1 (round and fmax written out: no libm call,
 * it runs for every TSA point). */
static long record_index(const dt_tsa_acc *acc, double t) {
    const double u = (t - acc->t0) * acc->fs;
    const double ui = u > -0.5 ? (double)(long)(u + 0.5) : -1;             /* round(u) for u >= 0 */
    const double d = u - ui, au = fabs(u), tol = 1e-7 * (au > 1 ? au : 1); /* u is finite */
    if (d > tol || -d > tol || ui < 0 || ui >= (double)acc->n) return -1;
    return (long)ui;
}

dt_tsa_acc *dt_tsa_acc_new(const dt_params *p, double t0, double fs, size_t n, int tsa) {
    dt_tsa_acc *acc = calloc(1, sizeof *acc);
    if (!acc) return NULL;
    acc->t0 = t0;
    acc->fs = fs;
    acc->n = n;
    dt_kinematics kin;
    dt_kinematics_of(p, &kin);
    const double f[2] = {kin.fp, kin.fw};
    const int Z[2] = {(int)p->gear.Z12, (int)p->gear.Z21};
    for (int h = 0; h < 2; h++) {
        shaft_acc *a = &acc->sh[h];
        a->f = f[h];
        a->Z = Z[h];
        a->N = dt_tsa_points(f[h], fs);
        a->R = dt_tsa_revolutions(f[h], t0, fs, n, &a->r0);
        a->min_duration = ((double)a->r0 + 2) / f[h] + 1e-9;
        if (!tsa) {
            a->R = 0;
            a->skipped = 1;
            continue;
        }
        if (a->R < 2 || a->N < 8) {
            a->R = a->R < 0 ? 0 : a->R;
            continue;
        }
        a->total = (size_t)a->R * a->N;
        a->sum = calloc((size_t)DT_NSIGNALS * a->N, sizeof *a->sum);
        if (!a->sum) {
            dt_tsa_acc_free(acc);
            return NULL;
        }
    }
    return acc;
}

dt_tsa_acc *dt_tsa_acc_new_chain(const dt_params *p, double t0, double fs, size_t n, int tsa,
                                 const dt_chain_layout *L, int P, dt_frame_fn fn, void *ctx) {
    dt_tsa_acc *acc = dt_tsa_acc_new(p, t0, fs, n, tsa);
    if (!acc) return NULL;
    acc->chained = 1;
    acc->frame_fn = fn;
    acc->frame_ctx = ctx;
    acc->nh = L->nh, acc->nd = L->nd;
    memcpy(acc->dsrc, L->dsrc, (size_t)L->nd * sizeof *L->dsrc);
    const dt_chain_layout hermite = {L->nh, 0, NULL}; /* the derivatives come at the finish */
    for (int h = 0; h < 2; h++) {
        shaft_acc *a = &acc->sh[h];
        if (!a->sum) continue;
        const size_t M = (size_t)P * a->N;
        a->fold =
            dt_chain_fold_new(&hermite, (double)a->r0 / a->f, 1 / (a->f * (double)M), M, a->R);
        if (!a->fold) {
            dt_tsa_acc_free(acc);
            return NULL;
        }
    }
    return acc;
}

void dt_tsa_acc_free(dt_tsa_acc *acc) {
    if (!acc) return;
    for (int h = 0; h < 2; h++) {
        free(acc->sh[h].sum);
        dt_chain_fold_free(acc->sh[h].fold);
    }
    free(acc);
}

void dt_tsa_acc_attach(dt_tsa_acc *acc, dt_chain_rec *r) {
    for (int h = 0; h < 2; h++)
        if (acc->sh[h].fold) acc->sh[h].fed = dt_chain_rec_attach(r, acc->sh[h].fold);
}

/* The derivative sources of the step st at t (inside it) into v. */
static void sources_at(const dt_tsa_acc *acc, const dt_chain_step *st, double t, double *v) {
    const double h = st->t1 - st->t0, s = h > 0 ? (t - st->t0) / h : 0, s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = (s3 - 2 * s2 + s) * h;
    const double h01 = -2 * s3 + 3 * s2, h11 = (s3 - s2) * h;
    for (int d = 0; d < acc->nd; d++) {
        const int c = acc->dsrc[d];
        v[d] = h00 * st->y0[c] + h10 * st->f0[c] + h01 * st->y1[c] + h11 * st->f1[c];
    }
}

void dt_tsa_acc_chain_step(dt_tsa_acc *acc, const dt_chain_step *st) {
    for (int h = 0; h < 2; h++) {
        shaft_acc *a = &acc->sh[h];
        if (!a->fold) continue;
        if (!a->fed) dt_chain_fold_add(a->fold, st);
        const double ts = (double)a->r0 / a->f, te = (double)(a->r0 + a->R) / a->f;
        if (!a->got_start && st->t0 <= ts && ts <= st->t1)
            sources_at(acc, st, ts, a->v_start), a->got_start = 1;
        if (!a->got_end && st->t0 <= te && te <= st->t1)
            sources_at(acc, st, te, a->v_end), a->got_end = 1;
        const double end = (double)(a->r0 + a->R) / a->f;
        if (st->t1 >= end - 1e-12 * fmax(1.0, end) && a->got_end) a->p = a->total; /* all in */
    }
}

void dt_tsa_acc_observe(dt_tsa_acc *acc, double t0, const double *y0, const double *f0, double t1,
                        const double *y1, const double *f1, dt_signals_fn fn, void *ctx) {
    const double tol = 1e-12 * fmax(1.0, t1);
    double ys[DT_NSTATE], sig[DT_NSIGNALS];
    for (int h = 0; h < 2; h++) {
        shaft_acc *a = &acc->sh[h];
        if (!a->sum) continue;
        while (a->p < a->total) {
            const double t = point_time(a, a->p);
            if (t > t1 + tol) break;
            if (record_index(acc, t) < 0) {
                dt_hermite(DT_NSTATE, t0, y0, f0, t1, y1, f1, t, ys);
                fn(t, ys, sig, ctx);
                const size_t k = a->p % a->N;
                for (int s = 0; s < DT_NSIGNALS; s++)
                    a->sum[(size_t)s * a->N + k] += sig[s];
            }
            a->p++;
        }
    }
}

static int noisy(const dt_noise_opts *nz, int s) {
    return nz && nz->on && (nz->signals == 0 || (nz->signals >> s) & 1u);
}

void dt_tsa_acc_expose(const dt_tsa_acc *acc, dt_result *res) {
    for (int h = 0; acc && h < 2; h++) {
        if (!acc->sh[h].sum) continue;
        res->tsa[h].data = acc->sh[h].sum;
        res->tsa[h].points = acc->sh[h].N;
    }
}

typedef struct {
    uint32_t k, i;
} point_pair;

/* res->tsa[h]'s header from the accumulator; 1 when the shaft has sums to finish, 0 when
 * absent (the reason written). */
static int shaft_header(const shaft_acc *a, int h, dt_tsa_set *out) {
    memset(out, 0, sizeof *out);
    out->f = a->f;
    out->Z = a->Z;
    out->points = a->N;
    out->revolutions = a->R;
    out->min_duration = a->min_duration;
    if (!a->sum && a->skipped) {
        snprintf(out->reason, sizeof out->reason, "not computed (skip_tsa)");
        return 0;
    }
    if (!a->sum) {
        snprintf(out->reason, sizeof out->reason,
                 "the record holds %ld whole %s revolution%s, at least 2 are needed: "
                 "output.duration must be at least %.6g s at this discard",
                 a->R, dt_shaft_name(h), a->R == 1 ? "" : "s", a->min_duration);
        return 0;
    }
    return 1;
}

/* The points that are record samples, in point order: their angle k and sample i into pairs,
 * and bit p of on set for each (on zeroed, a->total/8 + 1 bytes). Returns their count. */
static size_t record_pairs(const dt_tsa_acc *acc, const shaft_acc *a, point_pair *pairs,
                           unsigned char *on) {
    const size_t N = a->N;
    size_t m = 0;
    long r = a->r0; /* point_time(a, p), without a division per point */
    for (size_t p = 0, k = 0; p < a->total; p++) {
        const long i = record_index(acc, point_time_rk(a, r, k));
        if (i >= 0) {
            pairs[m].k = (uint32_t)k, pairs[m++].i = (uint32_t)i;
            on[p / 8] |= (unsigned char)(1u << (p % 8));
        }
        if (++k == N) k = 0, r++;
    }
    return m;
}

/* Own noise of every noisy signal at the points that are not record samples (stream
 * 64 + 64 h + s, in point order). */
static void own_noise(const shaft_acc *a, int h, const unsigned char *on, const double *sigma,
                      const dt_noise_opts *nz, uint64_t seed) {
    const size_t N = a->N;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (!noisy(nz, s)) continue;
        dt_rng rng;
        dt_rng_seed(&rng, seed, 64 + 64 * (uint64_t)h + (uint64_t)s);
        for (size_t p = 0, k = 0; p < a->total; p++, k = k + 1 == N ? 0 : k + 1)
            if (!(on[p / 8] >> (p % 8) & 1))
                a->sum[(size_t)s * N + k] += sigma[s] * dt_rng_gauss(&rng);
    }
}

static void scale_sums(shaft_acc *a) {
    const double inv = 1.0 / (double)a->R;
    for (size_t j = 0; j < (size_t)DT_NSIGNALS * a->N; j++)
        a->sum[j] *= inv;
}

/* The band-limited average of the node sums, added to a->sum (the noise averages); the
 * derivative channels' from their sources' orders. */
static int add_bandlimited(const dt_tsa_acc *acc, shaft_acc *a) {
    const size_t N = a->N;
    size_t M, stride;
    double *w = dt_chain_fold_nodes(a->fold, &M, &stride);
    double jump[DT_CHAIN_MAX_CH];
    for (int d = 0; d < acc->nd; d++)
        jump[d] = a->v_end[d] - a->v_start[d];
    double *der = malloc((size_t)(acc->nd ? acc->nd : 1) * N * sizeof *der);
    const dt_chain_deriv dv = {acc->nd, acc->dsrc, jump, a->f, der};
    if (!der || dt_chain_fold_bandlimit(a->fold, acc->nh, N, &dv)) {
        free(der);
        return -1;
    }
    double frame[DT_CHAIN_MAX_CH], sig[DT_NSIGNALS];
    for (size_t k = 0; k < N; k++) {
        memcpy(frame, w + k * stride, (size_t)acc->nh * sizeof *frame);
        for (int d = 0; d < acc->nd; d++)
            frame[acc->nh + d] = der[(size_t)d * N + k];
        acc->frame_fn(frame, sig, acc->frame_ctx);
        for (int s = 0; s < DT_NSIGNALS; s++)
            a->sum[(size_t)s * N + k] += sig[s];
    }
    free(der);
    return 0;
}

/* dt_tsa_acc_finish of a chain accumulator. */
static int finish_chain(dt_tsa_acc *acc, dt_result *res, const dt_noise_opts *nz) {
    const size_t n = res->n;
    point_pair *pairs[2] = {NULL, NULL};
    unsigned char *on[2] = {NULL, NULL};
    size_t np[2] = {0, 0};
    double sigma[DT_NSIGNALS] = {0};
    const int any = nz && nz->on;
    const uint64_t seed = any ? (uint64_t)nz->seed : 0;
    int rc = 0, live[2];
    for (int h = 0; h < 2; h++) {
        shaft_acc *a = &acc->sh[h];
        live[h] = shaft_header(a, h, &res->tsa[h]);
        if (!live[h]) continue;
        if (a->p != a->total) rc = -1; /* the run did not reach every cell */
        if (!any || rc) continue;
        pairs[h] = malloc(a->total * sizeof *pairs[h]);
        on[h] = calloc(a->total / 8 + 1, 1);
        if (!pairs[h] || !on[h])
            rc = -1;
        else
            np[h] = record_pairs(acc, a, pairs[h], on[h]);
    }
    double *z = any && !rc ? malloc(n * sizeof *z) : NULL;
    if (any && !z) rc = -1;
    for (int s = 0; !rc && s < DT_NSIGNALS; s++) {
        if (!noisy(nz, s)) continue;
        double *x = res->data + (size_t)s * n;
        sigma[s] = dt_noise_sigma(x, n, nz->snr_db);
        dt_rng rng;
        dt_rng_seed(&rng, seed, (uint64_t)s);
        for (size_t i = 0; i < n; i++) {
            z[i] = sigma[s] * dt_rng_gauss(&rng);
            x[i] += z[i];
        }
        for (int h = 0; h < 2; h++) {
            if (!live[h]) continue;
            double *sum = acc->sh[h].sum + (size_t)s * acc->sh[h].N;
            for (size_t j = 0; j < np[h]; j++)
                sum[pairs[h][j].k] += z[pairs[h][j].i];
        }
    }
    for (int h = 0; !rc && h < 2; h++) {
        shaft_acc *a = &acc->sh[h];
        if (!live[h]) continue;
        if (any) own_noise(a, h, on[h], sigma, nz, seed);
        scale_sums(a);
        if (add_bandlimited(acc, a)) rc = -1;
    }
    for (int h = 0; !rc && h < 2; h++)
        if (live[h]) {
            res->tsa[h].data = acc->sh[h].sum;
            acc->sh[h].sum = NULL;
        }
    free(z);
    for (int h = 0; h < 2; h++) {
        free(pairs[h]);
        free(on[h]);
    }
    return rc;
}

int dt_tsa_acc_finish(dt_tsa_acc *acc, dt_result *res, const dt_noise_opts *nz) {
    if (acc->chained) return finish_chain(acc, res, nz);
    const size_t n = res->n;
    point_pair *pairs = NULL;
    unsigned char *on = NULL; /* bit p: point p is a record sample (for the noise below) */
    size_t pairs_cap = 0;
    double sigma[DT_NSIGNALS] = {0};
    const uint64_t seed = nz && nz->on ? (uint64_t)nz->seed : 0;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (!noisy(nz, s)) continue;
        double *x = res->data + (size_t)s * n;
        sigma[s] = dt_noise_sigma(x, n, nz->snr_db);
        dt_rng rng;
        dt_rng_seed(&rng, seed, (uint64_t)s);
        for (size_t i = 0; i < n; i++)
            x[i] += sigma[s] * dt_rng_gauss(&rng);
    }
    for (int h = 0; h < 2; h++) {
        shaft_acc *a = &acc->sh[h];
        if (!shaft_header(a, h, &res->tsa[h])) continue;
        dt_tsa_set *out = &res->tsa[h];
        if (a->p != a->total) { /* the run did not reach every point */
            free(pairs);
            free(on);
            return -1;
        }
        const size_t N = a->N;
        /* the points that are record samples, in point order: their angle k and sample i
         * (a third of the points at the defaults; the sums below add in the same order).
         * One small array of pairs and a bit per point, sized for the larger shaft and kept
         * for both: every fresh page is a fault, ~12 us on this kind of virtual machine. */
        if (a->total > pairs_cap) {
            free(pairs);
            free(on);
            pairs_cap = a->total;
            pairs = malloc(pairs_cap * sizeof *pairs);
            on = malloc(pairs_cap / 8 + 1);
            if (!pairs || !on) {
                free(pairs);
                free(on);
                return -1;
            }
        }
        memset(on, 0, a->total / 8 + 1);
        const size_t m = record_pairs(acc, a, pairs, on);
        for (int s = 0; s < DT_NSIGNALS; s++) { /* signal by signal: both arrays in order */
            const double *x = res->data + (size_t)s * n;
            double *sum = a->sum + (size_t)s * N;
            for (size_t j = 0; j < m; j++)
                sum[pairs[j].k] += x[pairs[j].i];
        }
        own_noise(a, h, on, sigma, nz, seed);
        scale_sums(a);
        out->data = a->sum;
        a->sum = NULL;
    }
    free(pairs);
    free(on);
    return 0;
}
