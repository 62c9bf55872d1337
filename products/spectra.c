/* spectra: see spectra.h. A plan per call, made and freed under plan_lock; an FFT of a
 * 20 000-sample record takes well under a millisecond, the planner (FFTW_ESTIMATE inside the
 * core) about as much, so no cache is needed yet. */
#include "spectra.h"
#include <pthread.h>
#include <string.h>

static pthread_mutex_t plan_lock = PTHREAD_MUTEX_INITIALIZER;

dt_spectrum_plan *jp_spectrum_plan_new(size_t n) {
    pthread_mutex_lock(&plan_lock);
    dt_spectrum_plan *p = dt_spectrum_plan_new(n);
    pthread_mutex_unlock(&plan_lock);
    return p;
}

void jp_spectrum_plan_free(dt_spectrum_plan *p) {
    pthread_mutex_lock(&plan_lock);
    dt_spectrum_plan_free(p);
    pthread_mutex_unlock(&plan_lock);
}

void jp_plan_lock(int lock) {
    if (lock)
        pthread_mutex_lock(&plan_lock);
    else
        pthread_mutex_unlock(&plan_lock);
}

int jp_spectrum(const double *x, size_t n, dt_window w, double *amp) {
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

/* Diagnostics plans are kept for reuse: planning a 20 000-point set costs ~3.5 ms, about a
 * tenth of the diagnostics of a job. A free plan of the asked size is handed out again; at
 * most POOL idle plans are kept (the oldest idle one is destroyed past that). */
enum { POOL = 12 };
static dt_diag_plan *pool[POOL];

dt_diag_plan *jp_diag_plan_new(size_t n) {
    pthread_mutex_lock(&plan_lock);
    dt_diag_plan *p = NULL;
    for (int i = 0; i < POOL && !p; i++)
        if (pool[i] && dt_diag_plan_size(pool[i]) == n) {
            p = pool[i];
            pool[i] = NULL;
        }
    if (!p) p = dt_diag_plan_new(n);
    pthread_mutex_unlock(&plan_lock);
    return p;
}

void jp_diag_plan_free(dt_diag_plan *p) {
    if (!p) return;
    pthread_mutex_lock(&plan_lock);
    int slot = -1;
    for (int i = 0; i < POOL && slot < 0; i++)
        if (!pool[i]) slot = i;
    if (slot < 0) { /* full: drop the first, shift, keep this one last */
        dt_diag_plan_free(pool[0]);
        memmove(pool, pool + 1, (POOL - 1) * sizeof pool[0]);
        slot = POOL - 1;
    }
    pool[slot] = p;
    pthread_mutex_unlock(&plan_lock);
}
