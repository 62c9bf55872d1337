/* spectra: amplitude spectra for any thread (the workers, the CLI's writers). FFTW's planner
 * is not thread-safe, so plan creation and destruction go through one mutex here; execution
 * runs outside it on the caller's own plan. */
#ifndef JP_SPECTRA_H
#define JP_SPECTRA_H
#include "dt_diag.h"
#include "dt_spectrum.h"
#include <stddef.h>

/* dt_spectrum_plan_new / _free under the planner mutex. */
dt_spectrum_plan *jp_spectrum_plan_new(size_t n);
void jp_spectrum_plan_free(dt_spectrum_plan *p);
/* amp (n/2+1) = linear amplitude spectrum of x (n samples) with window w. 0 or -1. */
int jp_spectrum(const double *x, size_t n, dt_window w, double *amp);
/* A diagnostics plan of n points (from a small pool of idle ones, else dt_diag_plan_new
 * under the same mutex), and its return to the pool. Each plan is used by one thread at a
 * time, between these two calls. */
dt_diag_plan *jp_diag_plan_new(size_t n);
void jp_diag_plan_free(dt_diag_plan *p);
/* Takes (lock 1) or gives back (0) the planner mutex, for a caller that makes FFTW plans of
 * its own (api_detect_opts.plan_lock). */
void jp_plan_lock(int lock);
#endif
