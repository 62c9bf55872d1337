/* FFT lengths (issue 20): a Hann spectrum and an envelope spectrum of records of a prime
 * length (599 999), of the 7-smooth length next to it (600 000) and of a length with a large
 * prime factor (599 986 = 2 x 299 993), as the core makes them (a length that is not
 * 7-smooth is zero-padded to dt_fft_len), beside FFTW's r2c at the record's own length (what
 * every length cost before the padding). Median of 5 per case, milliseconds.
 * Usage: fft_bench [N...] */
#define _DEFAULT_SOURCE /* M_PI */
#include "dt_diag.h"
#include "dt_spectrum.h"
#include <fftw3.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}

static int by_value(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

enum { REPS = 5 };

static void bench(size_t n) {
    double *x = malloc(n * sizeof *x), *amp = malloc(dt_spectrum_bins(n) * sizeof *amp);
    double *in = fftw_malloc(n * sizeof *in);
    fftw_complex *out = fftw_malloc((n / 2 + 1) * sizeof *out);
    for (size_t i = 0; i < n; i++)
        x[i] = sin(2 * M_PI * 1234.5 * (double)i / 600000.0) * (1 + 0.3 * cos(1e-2 * (double)i));
    dt_spectrum_plan *sp = dt_spectrum_plan_new(n);
    dt_diag_plan *dp = dt_diag_plan_new(n);
    fftw_plan raw = fftw_plan_dft_r2c_1d((int)n, in, out, FFTW_ESTIMATE);
    double t[3][REPS];
    for (int r = 0; r < REPS; r++) {
        double t0 = now_ms();
        dt_spectrum_exec(sp, x, DT_WIN_HANN, amp);
        double t1 = now_ms();
        dt_envelope_spectrum(dp, x, 600000, 50000, 70000, amp);
        double t2 = now_ms();
        for (size_t i = 0; i < n; i++)
            in[i] = x[i];
        fftw_execute(raw);
        double t3 = now_ms();
        t[0][r] = t1 - t0, t[1][r] = t2 - t1, t[2][r] = t3 - t2;
    }
    for (int k = 0; k < 3; k++)
        qsort(t[k], REPS, sizeof t[k][0], by_value);
    printf("n %8zu  fft length %8zu  spectrum %8.1f ms  envelope %8.1f ms  "
           "r2c at n itself %8.1f ms\n",
           n, dt_fft_len(n), t[0][REPS / 2], t[1][REPS / 2], t[2][REPS / 2]);
    fftw_destroy_plan(raw);
    dt_spectrum_plan_free(sp);
    dt_diag_plan_free(dp);
    fftw_free(in), fftw_free(out), free(x), free(amp);
}

int main(int argc, char **argv) {
    if (argc > 1) {
        for (int i = 1; i < argc; i++)
            bench((size_t)strtoul(argv[i], NULL, 10));
        return 0;
    }
    const size_t ns[] = {599999, 600000, 599986};
    for (size_t i = 0; i < sizeof ns / sizeof ns[0]; i++)
        bench(ns[i]);
    return 0;
}
