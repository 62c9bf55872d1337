/* TSA accumulation during a run, and measurement noise (DIAGNOSTICS.md 2 and 6).
 *
 * Per shaft a cursor walks the TSA points t_{r,k} = (r + k/N)/f of the whole revolutions in
 * the record, in time order. The integrator's observer hands each accepted step [t0, t1] with
 * its end states and slopes; every point inside is evaluated from the cubic Hermite dense
 * output (the same interpolant that fills the record) and added to the sums. A point that is
 * a record sample (the case where fs/f is whole) is not evaluated twice: the finish step adds
 * the record's own value, after the record's noise is in, so such a point carries that
 * sample's noise exactly. Other points get noise of their own from a separate stream.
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
    int skipped; /* the caller asked for no TSA */
} shaft_acc;

struct dt_tsa_acc {
    double t0, fs;
    size_t n;
    shaft_acc sh[2];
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

void dt_tsa_acc_free(dt_tsa_acc *acc) {
    if (!acc) return;
    for (int h = 0; h < 2; h++)
        free(acc->sh[h].sum);
    free(acc);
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

int dt_tsa_acc_finish(dt_tsa_acc *acc, dt_result *res, const dt_noise_opts *nz) {
    const size_t n = res->n;
    struct {
        uint32_t k, i;
    } *pairs = NULL;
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
        dt_tsa_set *out = &res->tsa[h];
        memset(out, 0, sizeof *out);
        out->f = a->f;
        out->Z = a->Z;
        out->points = a->N;
        out->revolutions = a->R;
        out->min_duration = a->min_duration;
        if (!a->sum && a->skipped) {
            snprintf(out->reason, sizeof out->reason, "not computed (skip_tsa)");
            continue;
        }
        if (!a->sum) {
            snprintf(out->reason, sizeof out->reason,
                     "the record holds %ld whole %s revolution%s, at least 2 are needed: "
                     "output.duration must be at least %.6g s at this discard",
                     a->R, dt_shaft_name(h), a->R == 1 ? "" : "s", a->min_duration);
            continue;
        }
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
        for (int s = 0; s < DT_NSIGNALS; s++) { /* signal by signal: both arrays in order */
            const double *x = res->data + (size_t)s * n;
            double *sum = a->sum + (size_t)s * N;
            for (size_t j = 0; j < m; j++)
                sum[pairs[j].k] += x[pairs[j].i];
        }
        for (int s = 0; s < DT_NSIGNALS; s++) {
            if (!noisy(nz, s)) continue;
            dt_rng rng;
            dt_rng_seed(&rng, seed, 64 + 64 * (uint64_t)h + (uint64_t)s);
            for (size_t p = 0, k = 0; p < a->total; p++, k = k + 1 == N ? 0 : k + 1)
                if (!(on[p / 8] >> (p % 8) & 1))
                    a->sum[(size_t)s * N + k] += sigma[s] * dt_rng_gauss(&rng);
        }
        const double inv = 1.0 / (double)a->R;
        for (size_t j = 0; j < (size_t)DT_NSIGNALS * N; j++)
            a->sum[j] *= inv;
        out->data = a->sum;
        a->sum = NULL;
    }
    free(pairs);
    free(on);
    return 0;
}
