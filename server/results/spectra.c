/* spectra: see spectra.h. A plan per call, made and freed under plan_lock; an FFT of a
 * 20 000-sample record takes well under a millisecond, the planner (FFTW_ESTIMATE inside the
 * core) about as much, so no cache is needed yet. */
#include "spectra.h"
#include <pthread.h>

static pthread_mutex_t plan_lock = PTHREAD_MUTEX_INITIALIZER;

dt_spectrum_plan *srv_spectrum_plan_new(size_t n) {
    pthread_mutex_lock(&plan_lock);
    dt_spectrum_plan *p = dt_spectrum_plan_new(n);
    pthread_mutex_unlock(&plan_lock);
    return p;
}

void srv_spectrum_plan_free(dt_spectrum_plan *p) {
    pthread_mutex_lock(&plan_lock);
    dt_spectrum_plan_free(p);
    pthread_mutex_unlock(&plan_lock);
}

int srv_spectrum(const double *x, size_t n, dt_window w, double *amp) {
    if (n < 1) return -1;
    pthread_mutex_lock(&plan_lock);
    dt_spectrum_plan *p = dt_spectrum_plan_new(n);
    pthread_mutex_unlock(&plan_lock);
    if (!p) return -1;
    dt_spectrum_exec(p, x, w, amp);
    pthread_mutex_lock(&plan_lock);
    dt_spectrum_plan_free(p);
    pthread_mutex_unlock(&plan_lock);
    return 0;
}

dt_diag_plan *srv_diag_plan_new(size_t n) {
    pthread_mutex_lock(&plan_lock);
    dt_diag_plan *p = dt_diag_plan_new(n);
    pthread_mutex_unlock(&plan_lock);
    return p;
}

void srv_diag_plan_free(dt_diag_plan *p) {
    pthread_mutex_lock(&plan_lock);
    dt_diag_plan_free(p);
    pthread_mutex_unlock(&plan_lock);
}
