/* Diagnostics (DIAGNOSTICS.md) against synthetic records with answers known in closed form:
 * mesh-order sinusoids (difference signal zero, fm0 = p2p / sum of mesh amplitudes), an
 * impulse once per turn (peak angle and tooth), an amplitude-modulated mesh tone (ser = mu,
 * nb4 = 1.5, the envelope line at fp = a*mu), Gaussian noise (fm4 near 3, TSA noise falling
 * as 1/sqrt(R)), the line table's labels, every mesh harmonic labelled, the generator's
 * reproducibility, and the ranking order. */
#include "dt_diag.h"
#include "dt_internal.h"
#include "dt_spectrum.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { N = 1500, Z = 30 };

static double theta(size_t k) {
    return 2 * M_PI * (double)k / N;
}

/* x[n] at fs: a tone at fm of amplitude a, modulated by mu at fp (an envelope line a mu at
 * fp); the envelope band of these kinematics into f1, f2. */
static void am_record(double *x, size_t n, double fs, double a, double mu, const dt_kinematics *kin,
                      double *f1, double *f2) {
    for (size_t i = 0; i < n; i++) {
        const double t = (double)i / fs;
        x[i] = a * (1 + mu * cos(2 * M_PI * kin->fp * t)) * cos(2 * M_PI * kin->fm * t);
    }
    dt_envelope_band(kin, fs, f1, f2);
}

/* env_fp over the bins |k df - fp| <= df exactly (DIAGNOSTICS.md 5). With fs = n = 1000
 * (df = 1 Hz) and fp = 10.4 Hz the bins that count are 10 and 11 (0.4 and 0.6 df away); bin 9
 * (1.4 df away) does not, though the nearest-bin-and-neighbours rule took it. The record: a
 * carrier at fm = 200 Hz modulated by m1 at 8 Hz and m2 at 11 Hz, so the envelope is
 * 1 + m1 cos + m2 cos exactly and its Hann amplitude spectrum is m at each line and m/2 at
 * the bins either side (the periodic Hann window's DFT), zero elsewhere: A[9] = m1/2,
 * A[10] = m2/2, A[11] = m2. env_fp = m2 (not m1/2 = 2 m2, the old answer). */
static void test_env_fp(void) {
    const double am[] = {0, 1, 2, 3, 9};
    /* the selection alone: bins 1 df away count (both sides), 1.5 df away do not */
    CHECK_REL(dt_env_fp(am, 5, 1.0, 2.0), 3, 0); /* bins 1, 2, 3 */
    CHECK_REL(dt_env_fp(am, 5, 1.0, 2.5), 3, 0); /* bins 2, 3 */
    CHECK_REL(dt_env_fp(am, 5, 0.5, 1.0), 3, 0); /* 0.5 Hz bins 1..3, not 4 (2 Hz) */
    CHECK_REL(dt_env_fp(am, 5, 1.0, 4.9), 9, 0); /* bin 4 only, 5 absent */
    CHECK(isnan(dt_env_fp(am, 5, 1.0, 9.0)));    /* no bin in range */

    enum { n = 1000 };
    const double fs = 1000, m1 = 0.4, m2 = 0.1, f1 = 8, f2 = 11;
    dt_kinematics kin = {10.4, 10.4 * 0.5, 200, 20.8};
    dt_result res;
    memset(&res, 0, sizeof res);
    res.n = n;
    res.fs = fs;
    res.data = calloc((size_t)DT_NSIGNALS * n, sizeof *res.data);
    double *x = res.data + (size_t)DT_SIG_ACC * n;
    for (size_t i = 0; i < n; i++) {
        const double t = (double)i / fs;
        x[i] = (1 + m1 * cos(2 * M_PI * f1 * t) + m2 * cos(2 * M_PI * f2 * t)) *
               cos(2 * M_PI * kin.fm * t);
    }
    dt_diag_plan *pn = dt_diag_plan_new(n);
    double *env = malloc((n / 2 + 1) * sizeof *env), b1, b2;
    dt_envelope_band(&kin, fs, &b1, &b2); /* [132.4, 267.6]: every sideband inside */
    CHECK(pn && env && dt_envelope_spectrum(pn, x, fs, b1, b2, env) == 0);
    CHECK_REL(env[8], m1, 1e-9);
    CHECK_REL(env[9], m1 / 2, 1e-9);
    CHECK_REL(env[10], m2 / 2, 1e-9);
    CHECK_REL(env[11], m2, 1e-9);
    dt_signal_diag sd;
    dt_diag_signal(&res, &kin, DT_SIG_ACC, pn, NULL, &sd);
    CHECK_REL(sd.env_fp, m2, 1e-9);
    dt_diag_plan_free(pn);
    free(env);
    free(res.data);
}

/* Inputs are not responses (DIAGNOSTICS.md 1): engine_torque, profile_error and
 * mesh_stiffness get no TSA indicators, with the reason; a response on the same TSA does. */
static void test_inputs_no_tsa(void) {
    enum { n = 64, NP = 32 };
    dt_kinematics kin = {10, 5, 300, 20};
    dt_result res;
    memset(&res, 0, sizeof res);
    res.n = n;
    res.fs = 320;
    res.data = calloc((size_t)DT_NSIGNALS * n, sizeof *res.data);
    for (int h = 0; h < DT_NSHAFTS; h++) {
        res.tsa[h].f = h ? 5 : 10;
        res.tsa[h].Z = h ? 60 : 30;
        res.tsa[h].points = NP;
        res.tsa[h].revolutions = 2;
        res.tsa[h].data = calloc((size_t)DT_NSIGNALS * NP, sizeof(double));
        for (int sg = 0; sg < DT_NSIGNALS; sg++)
            for (size_t k = 0; k < NP; k++)
                res.tsa[h].data[(size_t)sg * NP + k] =
                    cos(2 * M_PI * 3 * (double)k / NP) + 0.1 * (k == 5);
    }
    dt_diag_plan *pt[DT_NSHAFTS] = {dt_diag_plan_new(NP), dt_diag_plan_new(NP)};
    int inputs = 0;
    for (int sg = 0; sg < DT_NSIGNALS; sg++) {
        dt_signal_diag sd;
        dt_diag_signal(&res, &kin, sg, NULL, pt, &sd);
        const int in =
            sg == DT_SIG_ENGINE_TORQUE || sg == DT_SIG_PROFILE_ERROR || sg == DT_SIG_MESH_STIFFNESS;
        CHECK_EQ_INT(dt_signal_is_input(sg), in);
        inputs += dt_signal_is_input(sg);
        for (int h = 0; h < DT_NSHAFTS; h++) {
            CHECK_MSG(sd.tsa[h].ok == !in, "signal %s shaft %d: ok %d", dt_signal_table()[sg].name,
                      h, sd.tsa[h].ok);
            CHECK_EQ_INT(sd.tsa[h].revolutions, 2);
            CHECK_EQ_INT(sd.tsa[h].points, NP);
            if (in)
                CHECK_MSG(strstr(sd.tsa[h].reason, "an input of the model, not a response") &&
                              strstr(sd.tsa[h].reason, dt_signal_table()[sg].name),
                          "reason '%s'", sd.tsa[h].reason);
        }
        CHECK(isfinite(sd.rec.rms)); /* record indicators stay */
    }
    CHECK_EQ_INT(inputs, 3);
    for (int h = 0; h < DT_NSHAFTS; h++) {
        dt_diag_plan_free(pt[h]);
        free(res.tsa[h].data);
    }
    free(res.data);
}

int main(void) {
    dt_diag_plan *p = dt_diag_plan_new(N);
    CHECK(p != NULL);
    double s[N], g[N], e[N], d[N], amp[N / 2 + 1];
    dt_tsa_indicators ind;

    /* mesh orders only: difference and residual vanish, fm0 in closed form. With B < A/4 the
     * extremes of A cos(Z th) + B cos(2 Z th) are A + B (th = 0) and -A + B. */
    const double A = 2.0, B = 0.3, C = 0.7;
    for (size_t k = 0; k < N; k++)
        s[k] = 5 + A * cos(Z * theta(k)) + B * cos(2 * Z * theta(k));
    CHECK(dt_tsa_analyse(p, s, Z, 2, 13, g, e, d, amp, &ind) == 0 && ind.ok);
    CHECK_REL(ind.fm0, 2 * A / (A + B), 1e-12);
    CHECK_REL(amp[Z], A, 1e-12);
    CHECK_REL(amp[2 * Z], B, 1e-12);
    double dmax = 0, emax = 0;
    for (size_t k = 0; k < N; k++)
        dmax = fmax(dmax, fabs(d[k])), emax = fmax(emax, fabs(e[k]));
    CHECK_MSG(dmax < 1e-12 && emax < 1e-12, "difference %.3g residual %.3g", dmax, emax);
    /* the firing order (whole: fe/fp = 2) belongs to the regular signal */
    for (size_t k = 0; k < N; k++)
        s[k] += C * cos(2 * theta(k) + 0.3);
    CHECK(dt_tsa_analyse(p, s, Z, 2, 13, g, e, d, amp, &ind) == 0);
    emax = 0;
    for (size_t k = 0; k < N; k++)
        emax = fmax(emax, fabs(e[k]));
    CHECK_MSG(emax < 1e-12, "residual %.3g with the firing order in", emax);
    /* not whole: it stays in the residual (and the difference) */
    CHECK(dt_tsa_analyse(p, s, Z, 2.5, 13, g, e, d, amp, &ind) == 0);
    CHECK_REL(sqrt(ind.res_m2 / N), C / sqrt(2), 1e-9);

    /* the residual sums alone equal dt_tsa_analyse's; na4_star over itself is na4 */
    {
        for (size_t k = 0; k < N; k++)
            s[k] = cos(Z * theta(k)) + 0.2 * cos(2 * theta(k)) + 0.05 * sin(7 * theta(k)) +
                   (k == 200 ? 0.5 : 0);
        dt_tsa_indicators full, light;
        CHECK(dt_tsa_analyse(p, s, Z, 2, 5, NULL, NULL, NULL, NULL, &full) == 0);
        CHECK(dt_tsa_residual_sums(p, s, Z, 2, 5, &light) == 0);
        CHECK_REL(light.res_m2, full.res_m2, 1e-12);
        CHECK_REL(light.res_m4, full.res_m4, 1e-12);
        CHECK_REL(dt_na4_star(&full, &light), full.na4, 1e-12);
    }

    /* an impulse once per turn at k0: peak angle 360 k0/N, tooth floor(k0 Z/N) */
    const size_t k0s[] = {0, 20, 370, 749, 1001, 1499};
    for (size_t i = 0; i < sizeof k0s / sizeof *k0s; i++) {
        const size_t k0 = k0s[i];
        for (size_t k = 0; k < N; k++)
            s[k] = 0.5 * cos(Z * theta(k)) + (k == k0 ? 1.0 : 0.0);
        CHECK(dt_tsa_analyse(p, s, Z, 2, 10, g, e, d, amp, &ind) == 0);
        CHECK_REL(ind.peak_angle_deg, 360.0 * (double)k0 / N, 1e-12);
        CHECK_EQ_INT(ind.tooth, (int)(k0 * Z / N));
        CHECK_MSG(ind.fm4 > 100, "fm4 of an impulse %.3g", ind.fm4);
    }

    /* AM mesh tone a (1 + mu cos th) cos(Z th): sidebands a mu / 2 at Z +- 1, ser = mu; the
     * envelope of the first mesh band is a (1 + mu cos th), a cosine's kurtosis 1.5 */
    const double a = 1.5, mu = 0.4;
    for (size_t k = 0; k < N; k++)
        s[k] = a * (1 + mu * cos(theta(k))) * cos(Z * theta(k));
    CHECK(dt_tsa_analyse(p, s, Z, 2, 13, g, e, d, amp, &ind) == 0);
    CHECK_REL(ind.ser, mu, 1e-12);
    CHECK_REL(ind.nb4, 1.5, 1e-9);
    /* extremes a (1 + mu) at th = 0 and -a (1 + mu cos(pi/Z)) at th = pi/Z */
    CHECK_REL(ind.fm0, 2 + mu + mu * cos(M_PI / Z), 1e-9);
    dt_diag_plan_free(p);

    /* the same tone as a record at 800 rpm: envelope spectrum line at fp = a mu */
    dt_params par;
    dt_params_default(&par);
    dt_kinematics kin;
    dt_kinematics_of(&par, &kin);
    {
        const size_t n = 30000;
        const double fs = 20000;
        double *x = malloc(n * sizeof *x), *env = malloc((n / 2 + 1) * sizeof *env);
        dt_diag_plan *pn = dt_diag_plan_new(n);
        double f1, f2;
        am_record(x, n, fs, a, mu, &kin, &f1, &f2);
        CHECK_REL(f1, kin.fm - 6.5 * kin.fp, 1e-12);
        CHECK(dt_envelope_spectrum(pn, x, fs, f1, f2, env) == 0);
        const double df = fs / (double)n;
        CHECK_REL(dt_spectrum_line(env, n / 2 + 1, df, kin.fp), a * mu, 1e-9);
        CHECK_MSG(dt_spectrum_line(env, n / 2 + 1, df, 2 * kin.fp) < 1e-9, "2fp %.3g",
                  dt_spectrum_line(env, n / 2 + 1, df, 2 * kin.fp));
        CHECK(dt_envelope_spectrum(pn, x, fs, 100.1, 100.2, env) == -1); /* no bin inside */
        dt_diag_plan_free(pn);
        free(x), free(env);
    }

    /* a record of prime length: zero-padded to dt_fft_len(n) for the envelope; the line at
     * fp is then a mu within the Hann window's scalloping (1.42 dB), at most */
    {
        const size_t n = 29983, m = dt_fft_len(n), nb = dt_spectrum_bins(n);
        const double fs = 20000, df = fs / (double)m;
        CHECK_EQ_INT(m, 30000);
        double *x = malloc(n * sizeof *x), *env = malloc(nb * sizeof *env);
        dt_diag_plan *pn = dt_diag_plan_new(n);
        double f1, f2;
        am_record(x, n, fs, a, mu, &kin, &f1, &f2);
        CHECK(pn && dt_envelope_spectrum(pn, x, fs, f1, f2, env) == 0);
        const double line = dt_spectrum_line(env, nb, df, kin.fp);
        CHECK_MSG(line > a * mu * 0.84 && line < a * mu * 1.01, "envelope line %.5f, want %.5f",
                  line, a * mu);
        CHECK_MSG(dt_spectrum_line(env, nb, df, 2 * kin.fp) < 0.02 * a * mu, "2fp %.3g",
                  dt_spectrum_line(env, nb, df, 2 * kin.fp));
        dt_diag_plan_free(pn);
        free(x), free(env);
    }

    /* Gaussian noise: the TSA of R turns has sigma/sqrt(R); its kurtosis is near 3 */
    {
        const double fs = 20000, f = kin.fp; /* fs/f = 1500 */
        const long Rs[] = {4, 16, 64};
        dt_diag_plan *pp = dt_diag_plan_new(N);
        double fm4sum = 0;
        for (int i = 0; i < 3; i++) {
            const size_t n = (size_t)Rs[i] * N;
            double *x = malloc(n * sizeof *x);
            dt_rng r;
            dt_rng_seed(&r, 42, (uint64_t)i);
            for (size_t j = 0; j < n; j++)
                x[j] = dt_rng_gauss(&r);
            CHECK_EQ_INT(dt_tsa_of_record(x, n, 0, fs, f, s), Rs[i]);
            double m2 = 0;
            for (size_t k = 0; k < N; k++)
                m2 += s[k] * s[k];
            /* rms of N = 1500 samples: relative spread 1/sqrt(2N) = 1.8 % */
            CHECK_REL(sqrt(m2 / N), 1 / sqrt((double)Rs[i]), 0.06);
            CHECK(dt_tsa_analyse(pp, s, Z, 2, Rs[i], g, e, d, amp, &ind) == 0);
            CHECK_MSG(fabs(ind.fm4 - 3) < 0.45 && fabs(ind.na4 - 3) < 0.45,
                      "fm4 %.3f na4 %.3f of Gaussian noise", ind.fm4, ind.na4);
            fm4sum += ind.fm4;
            free(x);
        }
        CHECK_MSG(fabs(fm4sum / 3 - 3) < 0.3, "mean fm4 %.3f", fm4sum / 3);
        dt_diag_plan_free(pp);
    }

    /* revolutions in the default record [0.5, 1.5): pinion turns 7..19, wheel 5..12 */
    long first;
    CHECK_EQ_INT(dt_tsa_revolutions(kin.fp, 0.5, 20000, 20000, &first), 13);
    CHECK_EQ_INT(first, 7);
    CHECK_EQ_INT(dt_tsa_revolutions(kin.fw, 0.5, 20000, 20000, &first), 8);
    CHECK_EQ_INT(first, 5);
    CHECK_EQ_INT(dt_tsa_points(kin.fp, 20000), 1500);
    CHECK_EQ_INT(dt_tsa_points(kin.fw, 20000), 2250);
    /* a record of 0.1 s holds one turn at most */
    CHECK(dt_tsa_revolutions(kin.fp, 0.5, 20000, 2000, &first) < 2);

    /* line table: h = 1..24, orders hZ +- 6, labels as the spectra's */
    {
        dt_line lines[400];
        for (size_t k = 0; k <= N / 2; k++)
            amp[k] = (double)k;
        size_t nl = dt_line_table(amp, N, Z, kin.fp, lines, 400);
        CHECK_EQ_INT(nl, 24 * 13);
        CHECK(!strcmp(lines[0].label, "fm-6fp") && lines[0].order == 24);
        CHECK(!strcmp(lines[6].label, "fm") && lines[6].order == 30);
        CHECK_REL(lines[6].freq, kin.fm, 1e-12);
        CHECK(!strcmp(lines[13 + 9].label, "2fm+3fp") && lines[13 + 9].order == 63);
        CHECK_REL(lines[13 + 9].amplitude, 63, 1e-12);
        CHECK(!strcmp(lines[nl - 1].label, "24fm+6fp"));
    }
    /* the spectra's peak labels reach every mesh harmonic (9fm, 10fm, ...) */
    {
        char lab[16];
        CHECK(dt_kinematic_label(9 * kin.fm, 1, &kin, lab, sizeof lab) && !strcmp(lab, "9fm"));
        CHECK(dt_kinematic_label(10 * kin.fm + 3 * kin.fp, 1, &kin, lab, sizeof lab) &&
              !strcmp(lab, "10fm+3fp"));
        CHECK(dt_kinematic_label(24 * kin.fm, 1, &kin, lab, sizeof lab) && !strcmp(lab, "24fm"));
    }

    /* generator: same seed and stream, same bytes; another stream, other numbers; N(0,1) */
    {
        dt_rng r1, r2, r3;
        dt_rng_seed(&r1, 7, 3);
        dt_rng_seed(&r2, 7, 3);
        dt_rng_seed(&r3, 7, 4);
        int same = 1, differ = 0;
        double m = 0, v = 0;
        const int M = 200000;
        for (int i = 0; i < M; i++) {
            const double x1 = dt_rng_gauss(&r1), x2 = dt_rng_gauss(&r2), x3 = dt_rng_gauss(&r3);
            same &= memcmp(&x1, &x2, sizeof x1) == 0;
            differ += x1 != x3;
            m += x1;
            v += x1 * x1;
        }
        CHECK(same);
        CHECK(differ > M - 10);
        CHECK_MSG(fabs(m / M) < 0.01, "mean %.4f", m / M);
        CHECK_REL(v / M, 1, 0.01);
        double x[1000];
        for (int i = 0; i < 1000; i++)
            x[i] = 3 + 2 * sin(2 * M_PI * i / 100.0);
        CHECK_REL(dt_noise_sigma(x, 1000, 20), 2 / sqrt(2) * 0.1, 1e-9);
    }

    /* record indicators of a sine; change in dB; ranking order */
    {
        double x[1000];
        for (int i = 0; i < 1000; i++)
            x[i] = 1 + 3 * sin(2 * M_PI * i / 100.0);
        dt_record_indicators ri;
        dt_record_indicators_of(x, 1000, &ri);
        CHECK_REL(ri.p2p, 6, 1e-6);
        CHECK(fabs(ri.skewness) < 1e-9);
        CHECK_REL(ri.kurtosis, 1.5, 1e-9);
        CHECK_REL(dt_change_db(10, 1), 20, 1e-12);
        CHECK(isnan(dt_change_db(-1, 1)) && isnan(dt_change_db(1, 0)) &&
              isnan(dt_change_db(NAN, 1)));
        dt_rank_entry re[4] = {
            {0, -1, 0, 0, 3}, {1, 0, 2, 0, NAN}, {2, 1, 1, 0, 12}, {3, 0, 0, 1, -4}};
        dt_rank_sort(re, 4);
        CHECK(re[0].signal == 2 && re[1].signal == 0 && re[2].signal == 3 && re[3].signal == 1);
    }
    test_env_fp();
    test_inputs_no_tsa();
    return test_summary("test_diag");
}
