/* Spectra against closed forms: a sinusoid of amplitude a reads a at its line (MODEL.md
 * section 6) with each window, DC is removed, peaks are found and labelled kinematically,
 * and the indicators of a sine (rms a/sqrt2, crest sqrt2, kurtosis 1.5). */
#include "dt_internal.h"
#include "dt_spectrum.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static int smooth(size_t m) {
    for (size_t f = 2; f <= 7; f++)
        while (m % f == 0)
            m /= f;
    return m == 1;
}

/* Records of a length that is not 7-smooth are zero-padded to the next 7-smooth length: the
 * length found by brute force, and a sinusoid's line at a prime length (its bins then at
 * fs/m) read at its frequency and amplitude within the window's known scalloping. */
static void test_padded(void) {
    int bad = 0;
    for (size_t n = 1; n <= 30000 && bad < 3; n++) {
        size_t m = dt_fft_len(n), want = n;
        while (!smooth(want))
            want++;
        if (m != want) {
            CHECK_MSG(0, "dt_fft_len(%zu) = %zu, want %zu", n, m, want);
            bad++;
        }
    }
    CHECK_EQ_INT(dt_fft_len(599999), 600000); /* a prime next to 2^6 3 5^5 */
    CHECK_EQ_INT(dt_fft_len(600000), 600000);
    CHECK_EQ_INT(dt_fft_len(1000003), 1000188); /* prime; 2^2 3^6 7^3 */
    const size_t n = 19997;                     /* prime */
    const double fs = 20000, f0 = 1234.56, a0 = 0.5;
    const size_t m = dt_fft_len(n), nb = dt_spectrum_bins(n);
    const double df = fs / (double)m;
    CHECK_EQ_INT(m, 20000);
    CHECK_EQ_INT(nb, 10001);
    double *x = malloc(n * sizeof *x), *amp = malloc(nb * sizeof *amp);
    dt_spectrum_plan *p = dt_spectrum_plan_new(n);
    CHECK(x && amp && p);
    if (!x || !amp || !p) return;
    for (size_t i = 0; i < n; i++)
        x[i] = 3 + a0 * sin(2 * M_PI * f0 * (double)i / fs + 0.3);
    dt_spectrum_exec(p, x, DT_WIN_HANN, amp);
    dt_peak pk[1];
    CHECK_EQ_INT(dt_spectrum_peaks(amp, nb, df, 0, fs / 2, NULL, 0.5, pk, 1), 1);
    CHECK_MSG(fabs(pk[0].freq - f0) < df, "peak at %.4f Hz, want %.4f", pk[0].freq, f0);
    /* Hann: at most 1.42 dB low half a bin off, never above the amplitude */
    CHECK_MSG(pk[0].amplitude > a0 * 0.84 && pk[0].amplitude < a0 * 1.001, "Hann line %.5f",
              pk[0].amplitude);
    CHECK_MSG(amp[0] < 1e-3 * a0, "DC %.3g (the offset 3 removed)", amp[0]);
    /* flat top: the amplitude within 0.1 % anywhere, so the normalisation is the window's */
    dt_spectrum_exec(p, x, DT_WIN_FLATTOP, amp);
    CHECK_REL(dt_spectrum_line(amp, nb, df, f0), a0, 1e-3);
    /* rectangular: the line of a sinusoid on the padded grid reads its amplitude (whole
     * periods of 500 Hz fit in neither n nor m: only the scalloping bound of the
     * rectangular window, 3.92 dB) */
    for (size_t i = 0; i < n; i++)
        x[i] = a0 * cos(2 * M_PI * 500 * (double)i / fs);
    dt_spectrum_exec(p, x, DT_WIN_RECT, amp);
    double line = dt_spectrum_line(amp, nb, df, 500);
    CHECK_MSG(line > a0 * 0.636 && line < a0 * 1.001, "rect line %.5f", line);
    dt_spectrum_plan_free(p);
    free(x), free(amp);
}

int main(void) {
    const size_t n = 20000;
    const double fs = 20000, df = fs / (double)n;
    double *x = malloc(n * sizeof *x), *amp = malloc(dt_spectrum_bins(n) * sizeof *amp);
    dt_spectrum_plan *p = dt_spectrum_plan_new(n);
    CHECK(p != NULL);
    /* on-bin sinusoids plus an offset: each window reads the amplitude */
    for (size_t i = 0; i < n; i++) {
        const double t = (double)i / fs;
        x[i] = 5 + 0.3 * sin(2 * M_PI * 400 * t) + 0.02 * cos(2 * M_PI * 1200 * t + 0.4);
    }
    for (int w = 0; w < 3; w++) {
        dt_spectrum_exec(p, x, (dt_window)w, amp);
        CHECK_REL(amp[400], 0.3, 1e-9);
        CHECK_REL(amp[1200], 0.02, 1e-9);
        CHECK_MSG(amp[0] < 1e-9, "DC %.3g with window %s", amp[0], dt_window_name(w));
    }
    /* off-bin: the flat top window keeps the amplitude within 0.1 % anywhere */
    for (size_t i = 0; i < n; i++)
        x[i] = 0.7 * sin(2 * M_PI * 413.37 * (double)i / fs);
    dt_spectrum_exec(p, x, DT_WIN_FLATTOP, amp);
    CHECK_REL(dt_spectrum_line(amp, dt_spectrum_bins(n), df, 413.37), 0.7, 1e-3);
    /* Nyquist without the factor 2 */
    for (size_t i = 0; i < n; i++)
        x[i] = (i % 2 ? -1.0 : 1.0);
    dt_spectrum_exec(p, x, DT_WIN_RECT, amp);
    CHECK_REL(amp[n / 2], 1.0, 1e-12);
    dt_spectrum_plan_free(p);

    /* peaks with kinematic labels at 800 rpm, 30 teeth */
    dt_params par;
    dt_params_default(&par);
    dt_kinematics kin;
    dt_kinematics_of(&par, &kin);
    const size_t m = 30000; /* 1.5 s: 13.33 Hz spacing resolved */
    const double df2 = fs / (double)m;
    double *y = malloc(m * sizeof *y), *a2 = malloc(dt_spectrum_bins(m) * sizeof *a2);
    const double fm = kin.fm, fp = kin.fp;
    for (size_t i = 0; i < m; i++) {
        const double t = (double)i / fs;
        y[i] = 1.0 * sin(2 * M_PI * fm * t) + 0.5 * sin(2 * M_PI * 2 * fm * t) +
               0.2 * sin(2 * M_PI * (fm + fp) * t) + 0.1 * sin(2 * M_PI * (fm - 3 * fp) * t) +
               0.3 * sin(2 * M_PI * kin.fe * t);
    }
    dt_spectrum_plan *p2 = dt_spectrum_plan_new(m);
    dt_spectrum_exec(p2, y, DT_WIN_HANN, a2);
    dt_peak pk[8];
    size_t np = dt_spectrum_peaks(a2, dt_spectrum_bins(m), df2, 0, 5000, &kin, 0.05, pk, 8);
    CHECK_EQ_INT(np, 5);
    const char *want[] = {"fm", "2fm", "fe", "fm+fp", "fm-3fp"};
    const double wantf[] = {fm, 2 * fm, kin.fe, fm + fp, fm - 3 * fp};
    for (size_t i = 0; i < 5 && i < np; i++) {
        CHECK_MSG(!strcmp(pk[i].label, want[i]), "peak %zu at %.2f Hz labelled '%s', want '%s'", i,
                  pk[i].freq, pk[i].label, want[i]);
        CHECK_MSG(fabs(pk[i].freq - wantf[i]) < df2, "peak %zu at %.3f, want %.3f", i, pk[i].freq,
                  wantf[i]);
    }
    CHECK_REL(pk[0].amplitude, 1.0, 0.16); /* Hann scalloping is at most 1.42 dB */
    char lab[16];
    CHECK(dt_kinematic_label(3 * fm - 5 * fp, 1, &kin, lab, sizeof lab) && !strcmp(lab, "3fm-5fp"));
    CHECK(!dt_kinematic_label(fm + 0.5 * fp, 1, &kin, lab, sizeof lab));
    dt_spectrum_plan_free(p2);

    /* indicators of a sine over whole periods */
    for (size_t i = 0; i < n; i++)
        x[i] = 2 + 3 * sin(2 * M_PI * 50 * (double)i / fs);
    dt_indicators ind;
    dt_indicators_of(x, n, &ind);
    CHECK_REL(ind.mean, 2, 1e-9);
    CHECK_REL(ind.rms, 3 / sqrt(2), 1e-9);
    CHECK_REL(ind.peak, 3, 1e-9);
    CHECK_REL(ind.crest, sqrt(2), 1e-9);
    CHECK_REL(ind.kurtosis, 1.5, 1e-9);
    dt_indicators_of(x, 1, &ind); /* one sample: no division by zero */
    CHECK(ind.rms == 0 && ind.crest == 0 && ind.kurtosis == 0);
    free(x), free(amp), free(y), free(a2);
    test_padded();
    return test_summary("test_spectrum");
}
