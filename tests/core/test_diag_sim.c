/* The TSA of dt_simulate (sampled from the dense output during the run) and the physics of
 * the indicators:
 * - default job with output.anti_alias 0 (fs/f whole for both shafts): the TSA equals the
 *   record's block average (point sampling: the TSA points are record samples; the
 *   band-limited TSA of anti_alias 1 is tested in test_chain.c);
 * - 777 rpm (fs/f not whole): it agrees with a linearly interpolated record's TSA on the low
 *   orders (where interpolation error is negligible);
 * - local damage on tooth j: the dte peak falls on pitch j or j+1; fm4, na4, er and ser of dte
 *   and y2_ddot rise several dB over healthy; a profile error raises the mesh line of dte but
 *   not fm4 much;
 * - noise at 20 dB (anti_alias 0): sigma within 2 % of rms * 0.1, the same seed gives the same
 *   bytes, another seed other bytes, and signals not named stay noise-free. */
#include "dt_diag.h"
#include "dt_internal.h"
#include "dt_sim.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static dt_result *run(const dt_job *job) {
    dt_result *r = NULL;
    char err[256];
    int rc = dt_simulate(job, NULL, &r, err, sizeof err);
    CHECK_MSG(rc == DT_OK, "%s", err);
    return r;
}

static dt_result *run_scenario(dt_scenario s, int tooth) {
    dt_job job;
    dt_job_default(&job);
    dt_params_scenario(&job.params, s);
    if (tooth >= 0) job.params.defects.local.tooth = tooth;
    return run(&job);
}

static void analyse(const dt_result *r, int shaft, int sig, dt_tsa_indicators *ind) {
    const dt_tsa_set *t = &r->tsa[shaft];
    dt_diag_plan *p = dt_diag_plan_new(t->points);
    const double fe_order = 2 * (shaft == DT_SHAFT_PINION ? 1 : 45.0 / 30.0);
    dt_tsa_analyse(p, dt_result_tsa(r, shaft, sig), t->Z, fe_order, t->revolutions, NULL, NULL,
                   NULL, NULL, ind);
    dt_diag_plan_free(p);
}

static double order_line(const dt_result *r, int sig, int m) {
    const dt_tsa_set *t = &r->tsa[DT_SHAFT_PINION];
    dt_diag_plan *p = dt_diag_plan_new(t->points);
    double *amp = malloc((t->points / 2 + 1) * sizeof *amp);
    dt_tsa_indicators ind;
    dt_tsa_analyse(p, dt_result_tsa(r, DT_SHAFT_PINION, sig), t->Z, 2, t->revolutions, NULL, NULL,
                   NULL, amp, &ind);
    const double a = amp[m];
    free(amp);
    dt_diag_plan_free(p);
    return a;
}

int main(void) {
    /* default job, point-sampled: block average of the record */
    dt_result *h = run_scenario(DT_HEALTHY, -1), *h0 = NULL;
    if (!h) return test_summary("test_diag_sim");
    {
        dt_job job;
        dt_job_default(&job);
        job.output.anti_alias = 0;
        h0 = run(&job);
        if (!h0) return test_summary("test_diag_sim");
    }
    const size_t n = h0->n;
    for (int sh = 0; sh < 2; sh++) {
        const dt_tsa_set *t = &h0->tsa[sh];
        CHECK(t->data != NULL);
        CHECK_EQ_INT(t->points, sh ? 2250 : 1500);
        CHECK_EQ_INT(t->revolutions, sh ? 8 : 13);
        const long r0 = sh ? 5 : 7;
        double worst = 0;
        for (int s = 0; s < DT_NSIGNALS; s++) {
            const double *x = dt_result_signal(h0, s), *ts = dt_result_tsa(h0, sh, s);
            double scale = 0, err = 0;
            for (size_t i = 0; i < n; i++)
                scale = fmax(scale, fabs(x[i]));
            for (size_t k = 0; k < t->points; k++) {
                double avg = 0;
                for (long r = r0; r < r0 + t->revolutions; r++)
                    avg += x[(size_t)r * t->points + k - 10000];
                avg /= (double)t->revolutions;
                err = fmax(err, fabs(avg - ts[k]));
            }
            worst = fmax(worst, scale > 0 ? err / scale : err);
        }
        CHECK_MSG(worst < 1e-13, "shaft %d: TSA differs from the block average by %.3g", sh, worst);
    }

    /* 777 rpm: no TSA point on the sample grid (fs/fp = 1544.4); low orders as interpolated */
    {
        dt_job job;
        dt_job_default(&job);
        job.params.engine.speed_rpm = 777;
        dt_result *r = run(&job);
        if (r) {
            /* signals smooth at the sample scale (measured 5e-6..1.2e-4). Linear interpolation
             * of mesh_force (jumps with k(t)) or y2_dot (4.5 and 8.5 kHz modes) aliases 2-4 %
             * into the low orders: the resampling error the dense output does not have */
            const int sigs[] = {DT_SIG_DTE,      DT_SIG_DOF + 11 /* theta21 */, DT_SIG_DOF + 12,
                                DT_SIG_VEL + 10, DT_SIG_ENGINE_TORQUE,          DT_SIG_DOF + 3};
            for (int sh = 0; sh < 2; sh++) {
                const dt_tsa_set *t = &r->tsa[sh];
                CHECK(t->data && t->points == (size_t)llround(r->fs / t->f));
                const size_t N = t->points;
                double *si = malloc(N * sizeof *si);
                dt_diag_plan *p = dt_diag_plan_new(N);
                double *ad = malloc((N / 2 + 1) * sizeof *ad),
                       *ai = malloc((N / 2 + 1) * sizeof *ai);
                for (size_t q = 0; q < sizeof sigs / sizeof *sigs; q++) {
                    CHECK_EQ_INT(dt_tsa_of_record(dt_result_signal(r, sigs[q]), r->n, r->t0, r->fs,
                                                  t->f, si),
                                 t->revolutions);
                    dt_tsa_indicators ind;
                    dt_tsa_analyse(p, dt_result_tsa(r, sh, sigs[q]), t->Z, 0.5, t->revolutions,
                                   NULL, NULL, NULL, ad, &ind);
                    dt_tsa_analyse(p, si, t->Z, 0.5, t->revolutions, NULL, NULL, NULL, ai, &ind);
                    double num = 0, den = 0;
                    for (int m = 1; m <= 10; m++) {
                        num += (ad[m] - ai[m]) * (ad[m] - ai[m]);
                        den += ad[m] * ad[m];
                    }
                    CHECK_MSG(sqrt(num / den) < 5e-4,
                              "shaft %d signal %d: low orders differ by %.3g", sh, sigs[q],
                              sqrt(num / den));
                }
                free(si), free(ad), free(ai);
                dt_diag_plan_free(p);
            }
            dt_result_free(r);
        }
    }

    /* local damage on tooth j: the peak pitch of dte, and the indicators' rise over healthy */
    dt_tsa_indicators hi[2], li[2];
    const int sig2[2] = {DT_SIG_DTE, DT_SIG_ACC + 3 /* y2_ddot */};
    for (int q = 0; q < 2; q++)
        analyse(h, DT_SHAFT_PINION, sig2[q], &hi[q]);
    const int teeth[] = {0, 7, 15, 29};
    for (size_t i = 0; i < sizeof teeth / sizeof *teeth; i++) {
        const int j = teeth[i];
        dt_result *l = run_scenario(DT_LOCAL, j);
        if (!l) continue;
        for (int q = 0; q < 2; q++)
            analyse(l, DT_SHAFT_PINION, sig2[q], &li[q]);
        CHECK_MSG(li[0].tooth == j || li[0].tooth == (j + 1) % 30,
                  "damage on tooth %d: dte peak on pitch %d (%.1f deg)", j, li[0].tooth,
                  li[0].peak_angle_deg);
        for (int q = 0; q < 2; q++) {
            const double *hv[4] = {&hi[q].fm4, &hi[q].na4, &hi[q].er, &hi[q].ser};
            const double *lv[4] = {&li[q].fm4, &li[q].na4, &li[q].er, &li[q].ser};
            const char *nm[4] = {"fm4", "na4", "er", "ser"};
            for (int k = 0; k < 4; k++) {
                const double db = dt_change_db(*lv[k], *hv[k]);
                /* measured at the defaults: fm4/na4 +9..16 dB, er of dte +12..14 dB, ser of
                 * dte +5..8.5 dB; y2_ddot's er +2.8..3.7 dB and ser only +1..2.2 dB */
                const double need = q == 0 ? (k == 3 ? 3 : 6) : (k < 2 ? 6 : k == 2 ? 2 : 0.5);
                CHECK_MSG(db > need, "tooth %d %s %s: %.3g -> %.3g (%.1f dB, want > %.1f)", j,
                          q ? "y2_ddot" : "dte", nm[k], *hv[k], *lv[k], db, need);
            }
        }
        dt_result_free(l);
    }

    /* profile error: the mesh line of dte rises, fm4 hardly */
    {
        dt_result *pr = run_scenario(DT_PROFILE, -1);
        if (pr) {
            dt_tsa_indicators pi;
            analyse(pr, DT_SHAFT_PINION, DT_SIG_DTE, &pi);
            const double up =
                dt_change_db(order_line(pr, DT_SIG_DTE, 30), order_line(h, DT_SIG_DTE, 30));
            CHECK_MSG(up > 3, "profile error: fm line of dte up %.1f dB", up);
            const double f4 = dt_change_db(pi.fm4, hi[0].fm4);
            CHECK_MSG(fabs(f4) < 3, "profile error: fm4 of dte changes %.1f dB (%.3g -> %.3g)", f4,
                      hi[0].fm4, pi.fm4);
            dt_result_free(pr);
        }
    }

    /* noise at 20 dB on two named signals, reproducible */
    {
        dt_job job;
        dt_job_default(&job);
        job.output.anti_alias = 0;
        job.output.noise.on = 1;
        job.output.noise.snr_db = 20;
        job.output.noise.seed = 5;
        const int a = DT_SIG_DTE, b = DT_SIG_ACC + 3;
        job.output.noise.signals = (1ull << a) | (1ull << b);
        dt_result *n1 = run(&job), *n2 = run(&job);
        job.output.noise.seed = 6;
        dt_result *n3 = run(&job);
        if (n1 && n2 && n3) {
            CHECK(!memcmp(n1->data, n2->data, (size_t)DT_NSIGNALS * n * sizeof(double)));
            for (int sh = 0; sh < 2; sh++)
                CHECK(!memcmp(n1->tsa[sh].data, n2->tsa[sh].data,
                              (size_t)DT_NSIGNALS * n1->tsa[sh].points * sizeof(double)));
            CHECK(memcmp(n1->data + (size_t)a * n, n3->data + (size_t)a * n, n * sizeof(double)));
            const int sigs[2] = {a, b};
            for (int q = 0; q < 2; q++) {
                const double *x = dt_result_signal(h0, sigs[q]), *y = dt_result_signal(n1, sigs[q]);
                double m2 = 0, d2 = 0, mean = 0;
                for (size_t i = 0; i < n; i++)
                    mean += x[i];
                mean /= (double)n;
                for (size_t i = 0; i < n; i++) {
                    m2 += (x[i] - mean) * (x[i] - mean);
                    d2 += (y[i] - x[i]) * (y[i] - x[i]);
                }
                CHECK_REL(sqrt(d2 / (double)n), 0.1 * sqrt(m2 / (double)n), 0.02);
                /* the TSA is of the noisy record: here every point is a record sample */
                double s[1500];
                dt_tsa_of_record(y, n, n1->t0, n1->fs, n1->tsa[0].f, s);
                double worst = 0;
                for (size_t k = 0; k < 1500; k++)
                    worst = fmax(worst, fabs(s[k] - dt_result_tsa(n1, 0, sigs[q])[k]));
                CHECK_MSG(worst <= 1e-12 * sqrt(m2 / (double)n) * 10, "noisy TSA off by %.3g",
                          worst);
            }
            CHECK(!memcmp(dt_result_signal(h0, DT_SIG_FTX), dt_result_signal(n1, DT_SIG_FTX),
                          n * sizeof(double)));
        }
        dt_result_free(n1), dt_result_free(n2), dt_result_free(n3);
    }

    /* a record of two revolutions' length is missing: TSA absent with the reason */
    {
        dt_job job;
        dt_job_default(&job);
        job.output.duration = 0.6;
        dt_result *r = run(&job);
        if (r) {
            CHECK(r->tsa[0].data == NULL && strstr(r->tsa[0].reason, "at least 2"));
            CHECK(r->tsa[0].min_duration > 0.6 && r->tsa[0].min_duration < 0.5 + 3 / r->tsa[0].f);
            dt_result_free(r);
        }
    }
    dt_result_free(h);
    dt_result_free(h0);
    return test_summary("test_diag_sim");
}
