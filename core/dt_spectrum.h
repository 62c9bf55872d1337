/* Amplitude spectra (MODEL.md section 6), peak picking with kinematic labels, and per-signal
 * indicators.
 *
 * A plan holds the FFTW plan and work buffers for one record length. Creating and freeing a
 * plan uses FFTW's planner, which is not thread-safe: callers serialise those two calls (the
 * server holds a mutex). dt_spectrum_exec on a plan is safe in one thread at a time per plan. */
#ifndef DT_SPECTRUM_H
#define DT_SPECTRUM_H
#include "dt_params.h"
#include <stddef.h>

typedef enum { DT_WIN_HANN = 0, DT_WIN_RECT, DT_WIN_FLATTOP } dt_window;
const char *dt_window_name(dt_window w);
int dt_window_parse(const char *name); /* -1 when unknown */

typedef struct dt_spectrum_plan dt_spectrum_plan;
/* Returns new memory (free with dt_spectrum_plan_free), NULL on failure. n >= 1. */
dt_spectrum_plan *dt_spectrum_plan_new(size_t n);
void dt_spectrum_plan_free(dt_spectrum_plan *p);
/* The FFT length of a record of n samples: n itself when it is 7-smooth (2^a 3^b 5^c 7^d,
 * where FFTW is fast), else the smallest 7-smooth length above n (a prime n costs FFTW
 * several times a smooth one): the windowed record is zero-padded to it. At most 1.4 n. */
size_t dt_fft_len(size_t n);
/* Bins of a spectrum of n samples: m/2 + 1 for m = dt_fft_len(n), at k*fs/m. */
static inline size_t dt_spectrum_bins(size_t n) {
    return dt_fft_len(n) / 2 + 1;
}

/* amp[k] (k < m/2+1, m = dt_fft_len(n)) = 2|X[k]|/sum(w) of the mean-removed, windowed
 * record x of plan's n, zero-padded to m (the window and its sum are of n samples, so a
 * sinusoid's line keeps its amplitude); DC and Nyquist without the 2. Bin k is at k*fs/m. */
void dt_spectrum_exec(dt_spectrum_plan *p, const double *x, dt_window w, double *amp);

/* 20*log10(a), floored at -400 dB for a = 0. */
double dt_db(double a);

typedef struct {
    double freq, amplitude;
    char label[16]; /* "fm", "2fm", "fe", "fm+fp", "fm-3fp", ... or "" */
} dt_peak;

/* Local maxima of amp (bins of width df) in [fmin, fmax], highest first, at most max of them,
 * each at least min_rel * the highest. Each gets a kinematic label when within tol of one
 * (tol = max(1.5 df, 0.3 fp)). Returns the count written. */
size_t dt_spectrum_peaks(const double *amp, size_t nbins, double df, double fmin, double fmax,
                         const dt_kinematics *kin, double min_rel, dt_peak *out, size_t max);

/* The kinematic label of frequency f (within tol) into buf, or "" (returns 0). */
int dt_kinematic_label(double f, double tol, const dt_kinematics *kin, char *buf, size_t len);

/* Amplitude at the bin nearest f (max over bins within +-1 of it). */
double dt_spectrum_line(const double *amp, size_t nbins, double df, double f);

typedef struct {
    double mean, rms, peak, crest, kurtosis;
} dt_indicators;
/* rms and kurtosis (m4/m2^2, 3 for a Gaussian) of the mean-removed record;
 * peak = max |x - mean|; crest = peak/rms. */
void dt_indicators_of(const double *x, size_t n, dt_indicators *out);

#endif
