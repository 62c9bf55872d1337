/* The measurement chain of DIAGNOSTICS.md 8 (core/chain.c) against answers known independently:
 * - the FIR cascade's designed response, evaluated on a dense frequency grid: flat to 0.45 fs
 *   within 0.01 dB (the triangle kernel's droop compensated), >= 100 dB down from 0.55 fs to
 *   the grid's Nyquist P fs/2, for every knob level;
 * - a sawtooth x = frac(f t) and a triangle wave whose derivative is a square wave, fed as a
 *   piecewise-polynomial "dense output" whose steps end on the jumps: the band-limited TSA
 *   equals the truncated Fourier series (orders m < N/2, closed form) and the filtered record
 *   the series of the harmonics below 0.45 fs (those above 0.55 fs removed), at t_n (no delay);
 * - on the model (healthy and local, 800 and 777 rpm): the TSA's change between knob levels
 *   4 -> 8 -> 16 falls by the factor the triangle kernel predicts (>= 2^3 for a 1/f tail);
 * - noise on the band-limited TSA: a point that is a record sample carries that sample's
 *   noise (DIAGNOSTICS.md 6). */
#include "dt_chain.h"
#include "dt_internal.h"
#include "dt_sim.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static void fir_response(void) {
    for (int P = 4; P <= 16; P *= 2) {
        dt_chain_fir fir;
        dt_chain_fir_design(P, &fir);
        double ripple = 0, stop = 0;
        const int G = 20000;
        for (int g = 0; g <= G; g++) {
            const double a = fabs(dt_chain_fir_response(&fir, P, 0.45 * g / G));
            ripple = fmax(ripple, fabs(20 * log10(a)));
        }
        for (int g = 0; g <= 20 * G; g++) {
            const double f = 0.55 + (P / 2.0 - 0.55) * g / (20.0 * G);
            stop = fmax(stop, fabs(dt_chain_fir_response_digital(&fir, P, f)));
        }
        printf("P %2d: passband ripple %.4f dB, stopband %.1f dB, half span %d nodes\n", P, ripple,
               20 * log10(stop), fir.half);
        CHECK_MSG(ripple <= 0.01, "P %d: ripple %.4f dB", P, ripple);
        CHECK_MSG(20 * log10(stop) <= -100, "P %d: stopband %.1f dB", P, 20 * log10(stop));
    }
}

/* The synthetic dense output: Hermite channel 0 the sawtooth frac(f t) - 1/2 (slope f, a jump
 * of -1 at every whole f t), channel 1 a triangle wave of slope +1 on the first half of each
 * period and -1 on the second (continuous) plus a drift DRIFT t, derivative channel 0 its
 * derivative: the square wave +1 / -1 plus DRIFT (a velocity that does not come back to
 * where it began, as a disc's that speeds up). Steps of at most hmax, ending on every jump and
 * kink (multiples of 1/(2f)). */
#define DRIFT 0.3
typedef void (*step_fn)(const dt_chain_step *st, void *ctx);

static void synth_run(double f, double hmax, double t0, double t1, step_fn fn, void *ctx) {
    double t = t0;
    while (t < t1) {
        const double hp = floor(2 * f * t + 1e-9); /* half period holding [t, te) */
        const double end = (hp + 1) / (2 * f);
        const double te = fmin(t + hmax, end);
        const double base = floor(hp / 2); /* whole periods before */
        const double ua = fmax(0, f * t - base),
                     ub = te == end ? (hp + 1) / 2 - base : f * te - base;
        const int rising = fmod(hp, 2) == 0;
        const double tri_a = rising ? (ua - 0.25) / f : (0.75 - ua) / f;
        const double tri_b = rising ? (ub - 0.25) / f : (0.75 - ub) / f;
        const double y0[2] = {ua - 0.5, tri_a + DRIFT * t}, y1[2] = {ub - 0.5, tri_b + DRIFT * te};
        const double f0[2] = {f, (rising ? 1 : -1) + DRIFT}, f1[2] = {f, (rising ? 1 : -1) + DRIFT};
        const dt_chain_step st = {t, te, y0, f0, y1, f1};
        fn(&st, ctx);
        t = te;
    }
}

static void to_fold(const dt_chain_step *st, void *ctx) {
    dt_chain_fold_add(ctx, st);
}

static void to_rec(const dt_chain_step *st, void *ctx) {
    dt_chain_rec_add(ctx, st);
}

/* The series: sawtooth -sum sin(2 pi m u)/(pi m), square (4/pi) sum over odd m sin(2 pi m u)/m,
 * over 1 <= m <= mmax. */
static void series(double u, int mmax, double *saw, double *sq) {
    *saw = 0, *sq = 0;
    for (int m = 1; m <= mmax; m++) {
        const double s = sin(2 * M_PI * m * u);
        *saw -= s / (M_PI * m);
        if (m % 2) *sq += 4 * s / (M_PI * m);
    }
}

static const int synth_dsrc[1] = {1};
static const dt_chain_layout synth_layout = {2, 1, synth_dsrc};

/* Band-limited TSA of the synthetic signals with P cells per point: the worst error of the
 * sawtooth and of the square wave plus drift (the derivative of channel 1, from its orders:
 * dt_chain_deriv, the velocity ending the revolutions DRIFT R/f above where it began) against
 * their series truncated below N/2. */
static void synth_tsa(int P, double hmax, double *err_saw, double *err_sq) {
    const double f = 7.0;
    const size_t N = 200, M = (size_t)P * N;
    const long R = 5;
    const dt_chain_layout hermite = {2, 0, NULL};
    dt_chain_fold *g = dt_chain_fold_new(&hermite, 3 / f, 1 / (f * (double)M), M, R);
    synth_run(f, hmax, 0, (3.0 + (double)R) / f + 0.01, to_fold, g);
    size_t m, stride;
    double *w = dt_chain_fold_nodes(g, &m, &stride);
    const int src[1] = {1};
    const double jump[1] = {DRIFT * (double)R / f};
    double der[200];
    const dt_chain_deriv dv = {1, src, jump, f, der};
    CHECK(dt_chain_bandlimit(w, stride, 2, M, R, N, &dv) == 0);
    *err_saw = 0, *err_sq = 0;
    for (size_t k = 0; k < N; k++) {
        double saw, sq;
        series((double)k / (double)N, (int)(N - 1) / 2, &saw, &sq);
        *err_saw = fmax(*err_saw, fabs(w[k * stride] - saw));
        *err_sq = fmax(*err_sq, fabs(der[k] - (sq + DRIFT)));
    }
    dt_chain_fold_free(g);
}

static void synth_tsa_checks(void) {
    double es[3], eq[3];
    for (int i = 0; i < 3; i++) {
        synth_tsa(4 << i, i == 1 ? 3e-4 : 1.1e-4, &es[i], &eq[i]);
        printf("synthetic TSA, P %2d: sawtooth off by %.3g, square wave by %.3g\n", 4 << i, es[i],
               eq[i]);
    }
    /* the grid's fold: ~N^3/(24 pi M^3) = 1/(24 pi P^3) for the sawtooth; the square wave from
     * its triangle's orders folds less (its tail falls as 1/m^2) */
    CHECK_MSG(es[0] < 1e-3 && eq[0] < 4e-3, "P 4: %.3g, %.3g", es[0], eq[0]);
    for (int i = 0; i < 2; i++) {
        CHECK_MSG(es[i + 1] < es[i] / 5, "sawtooth: P doubled, error %.3g -> %.3g", es[i],
                  es[i + 1]);
        CHECK_MSG(eq[i + 1] < eq[i] / 5, "square: P doubled, error %.3g -> %.3g", eq[i], eq[i + 1]);
    }
}

static void rec_drop(size_t n, const double *frame, void *ctx) {
    (void)n, (void)frame, (void)ctx;
}

/* synth_tsa's fold (P 4) on a record's grid (fs = N f = 1400: the grids coincide), attached:
 * the record feeds it its first halfband stage's outputs (M/2 nodes a revolution, the wrap
 * made exact at the finish). The same series within synth_tsa's bounds, and the fold fed by
 * the steps within the halfband's stopband (1e-5) of the signals' size. */
static void synth_tsa_half(void) {
    const double f = 7.0, fs = 1400, t0 = 0.2;
    const size_t N = 200, M = 4 * N;
    const long R = 5;
    const dt_chain_layout hermite = {2, 0, NULL};
    dt_chain_fold *g = dt_chain_fold_new(&hermite, 3 / f, 1 / (f * (double)M), M, R);
    dt_chain_rec *r = dt_chain_rec_new(&synth_layout, t0, fs, 1400, 4, rec_drop, NULL);
    CHECK(g && r);
    if (!g || !r) return;
    CHECK_EQ_INT(dt_chain_rec_attach(r, g), 1);
    synth_run(f, 1.1e-4, dt_chain_rec_t_start(r) - 0.001, dt_chain_rec_t_stop(r) + 0.001, to_rec,
              r);
    size_t m, stride;
    double *w = dt_chain_fold_nodes(g, &m, &stride);
    CHECK_EQ_INT(m, M / 2);
    const int src[1] = {1};
    const double jump[1] = {DRIFT * (double)R / f};
    double der[200];
    const dt_chain_deriv dv = {1, src, jump, f, der};
    CHECK(dt_chain_fold_bandlimit(g, 2, N, &dv) == 0);
    double es = 0, eq = 0;
    for (size_t k = 0; k < N; k++) {
        double saw, sq;
        series((double)k / (double)N, (int)(N - 1) / 2, &saw, &sq);
        es = fmax(es, fabs(w[k * stride] - saw));
        eq = fmax(eq, fabs(der[k] - (sq + DRIFT)));
    }
    /* the same by the steps */
    dt_chain_fold *gs = dt_chain_fold_new(&hermite, 3 / f, 1 / (f * (double)M), M, R);
    CHECK(gs != NULL);
    if (!gs) return;
    synth_run(f, 1.1e-4, 0, (3.0 + (double)R) / f + 0.01, to_fold, gs);
    double ders[200], ds = 0, dq = 0;
    const dt_chain_deriv dvs = {1, src, jump, f, ders};
    CHECK(dt_chain_fold_bandlimit(gs, 2, N, &dvs) == 0);
    double *ws = dt_chain_fold_nodes(gs, &m, &stride);
    CHECK_EQ_INT(m, M);
    for (size_t k = 0; k < N; k++) {
        ds = fmax(ds, fabs(w[k * stride] - ws[k * stride]));
        dq = fmax(dq, fabs(der[k] - ders[k]));
    }
    printf("synthetic TSA, P  4, first halfband's outputs folded: sawtooth off by %.3g, square "
           "wave by %.3g; from the steps' fold by %.3g, %.3g\n",
           es, eq, ds, dq);
    CHECK_MSG(es < 1e-3 && eq < 4e-3, "half fold: %.3g, %.3g", es, eq);
    CHECK_MSG(ds < 1e-5 && dq < 1e-5, "half fold against the steps' fold: %.3g, %.3g", ds, dq);
    dt_chain_fold_free(gs);
    dt_chain_fold_free(g);
    dt_chain_rec_free(r);
}

/* The filtered record of the synthetic signals: fs = 1000, f = 110 Hz, so harmonics 1..4 lie
 * below 0.45 fs and the rest at or above 0.55 fs: the record is the series to m = 4 at t_n. */
typedef struct {
    double saw[600], sq[600];
    size_t count;
} rec_out;

static void rec_emit(size_t n, const double *frame, void *ctx) {
    rec_out *o = ctx;
    o->saw[n] = frame[0], o->sq[n] = frame[2];
    o->count++;
}

static void synth_record(void) {
    const double fs = 1000, f = 110, t0 = 0.2;
    const size_t n = 600;
    for (int P = 4; P <= 16; P *= 2) {
        rec_out o = {{0}, {0}, 0};
        dt_chain_rec *r = dt_chain_rec_new(&synth_layout, t0, fs, n, P, rec_emit, &o);
        CHECK(r != NULL);
        if (!r) return;
        synth_run(f, 0.37 / fs, dt_chain_rec_t_start(r) - 0.001, dt_chain_rec_t_stop(r) + 0.001,
                  to_rec, r);
        CHECK_EQ_INT(o.count, n);
        CHECK_EQ_INT(dt_chain_rec_done(r), n);
        double es = 0, eq = 0;
        for (size_t i = 0; i < n; i++) {
            double saw, sq;
            const double u = f * (t0 + (double)i / fs);
            series(u - floor(u), 4, &saw, &sq);
            es = fmax(es, fabs(o.saw[i] - saw));
            eq = fmax(eq, fabs(o.sq[i] - (sq + DRIFT)));
        }
        printf("synthetic record, P %2d: sawtooth off by %.3g, square wave by %.3g\n", P, es, eq);
        /* ripple 0.01 dB (1.2e-3) of the lines' sum (0.66 and 1.70), and the fold */
        CHECK_MSG(es < 1.2e-3 * 0.67 + 2e-4, "P %d: sawtooth record off by %.3g", P, es);
        CHECK_MSG(eq < 1.2e-3 * 1.70 + 8e-4, "P %d: square record off by %.3g", P, eq);
        dt_chain_rec_free(r);
    }
}

/* The model's TSA at knob levels 4, 8, 16 (the same steps: the knob does not touch the
 * solver): the rms change 4 -> 8 over the change 8 -> 16, per signal and shaft. */
static void model_convergence(dt_scenario sc, double rpm) {
    dt_job job;
    dt_job_default(&job);
    dt_params_scenario(&job.params, sc);
    job.params.engine.speed_rpm = rpm;
    job.output.duration = 0.45;
    job.output.discard = 0.1;
    dt_result *r[3] = {NULL, NULL, NULL};
    char err[256];
    for (int i = 0; i < 3; i++) {
        job.output.chain_cells = 4 << i;
        if (dt_simulate(&job, NULL, &r[i], err, sizeof err)) {
            CHECK_MSG(0, "%s", err);
            goto done;
        }
    }
    const int sigs[] = {DT_SIG_ACC + 3 /* y2_ddot */, DT_SIG_ACC + 10 /* theta12_ddot */,
                        DT_SIG_MESH_FORCE, DT_SIG_VEL + 10 /* theta12_dot */};
    for (int sh = 0; sh < 2; sh++) {
        const size_t N = r[0]->tsa[sh].points;
        for (size_t q = 0; q < sizeof sigs / sizeof *sigs; q++) {
            const double *a = dt_result_tsa(r[0], sh, sigs[q]),
                         *b = dt_result_tsa(r[1], sh, sigs[q]),
                         *c = dt_result_tsa(r[2], sh, sigs[q]);
            double mean = 0, var = 0, d1 = 0, d2 = 0;
            for (size_t k = 0; k < N; k++)
                mean += c[k];
            mean /= (double)N;
            for (size_t k = 0; k < N; k++) {
                var += (c[k] - mean) * (c[k] - mean);
                d1 += (a[k] - b[k]) * (a[k] - b[k]);
                d2 += (b[k] - c[k]) * (b[k] - c[k]);
            }
            const double c1 = sqrt(d1 / var), c2 = sqrt(d2 / var);
            printf("%s %4.0f rpm shaft %d %-13s change 4->8 %.2e, 8->16 %.2e (ratio %.1f)\n",
                   dt_scenario_name(sc), rpm, sh, dt_signal_table()[sigs[q]].name, c1, c2, c1 / c2);
            CHECK_MSG(c1 < 2e-3, "%s %g rpm shaft %d signal %d: change 4 -> 8 %.3g",
                      dt_scenario_name(sc), rpm, sh, sigs[q], c1);
            CHECK_MSG(c1 > 8 * c2, "%s %g rpm shaft %d signal %d: changes %.3g, %.3g",
                      dt_scenario_name(sc), rpm, sh, sigs[q], c1, c2);
        }
    }
done:
    for (int i = 0; i < 3; i++)
        dt_result_free(r[i]);
}

/* Noise: with fs/f whole every TSA point is a record sample and carries that sample's noise:
 * noisy TSA - clean TSA = the revolutions' average of (noisy record - clean record) there. */
static void noise_rule(void) {
    dt_job job;
    dt_job_default(&job);
    job.output.duration = 0.45;
    job.output.discard = 0.1;
    dt_result *c = NULL, *z = NULL;
    char err[256];
    CHECK(dt_simulate(&job, NULL, &c, err, sizeof err) == DT_OK);
    job.output.noise.on = 1;
    job.output.noise.snr_db = 10;
    job.output.noise.seed = 3;
    CHECK(dt_simulate(&job, NULL, &z, err, sizeof err) == DT_OK);
    if (c && z) {
        const int s = DT_SIG_ACC + 3;
        for (int sh = 0; sh < 2; sh++) {
            const dt_tsa_set *t = &c->tsa[sh];
            const size_t N = t->points;
            const long r0 = (long)ceil((c->t0 - 1e-9) * t->f);
            const size_t i0 = (size_t)llround(((double)r0 / t->f - c->t0) * c->fs);
            double worst = 0, scale = 0;
            for (size_t k = 0; k < N; k++) {
                double avg = 0;
                for (long r = 0; r < t->revolutions; r++) {
                    const size_t i = i0 + (size_t)r * N + k;
                    avg += dt_result_signal(z, s)[i] - dt_result_signal(c, s)[i];
                }
                avg /= (double)t->revolutions;
                const double d = dt_result_tsa(z, sh, s)[k] - dt_result_tsa(c, sh, s)[k];
                worst = fmax(worst, fabs(d - avg));
                scale = fmax(scale, fabs(dt_result_tsa(c, sh, s)[k]));
            }
            CHECK_MSG(worst <= 1e-12 * scale, "shaft %d: noisy TSA off the samples' noise by %.3g",
                      sh, worst);
        }
    }
    dt_result_free(c);
    dt_result_free(z);
}

int main(void) {
    fir_response();
    synth_tsa_checks();
    synth_tsa_half();
    synth_record();
    model_convergence(DT_HEALTHY, 800);
    model_convergence(DT_LOCAL, 777);
    noise_rule();
    return test_summary("test_chain");
}
