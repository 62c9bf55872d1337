/* Core-internal: the TSA accumulator that dt_simulate feeds from its observer (tsa.c). */
#ifndef DT_TSA_INTERNAL_H
#define DT_TSA_INTERNAL_H
#include "dt_internal.h"
#include "dt_sim.h"

/* Every signal of MODEL.md 6 at time t and state y into sig[DT_NSIGNALS]. */
typedef void (*dt_signals_fn)(double t, const double *y, double *sig, void *ctx);

typedef struct dt_tsa_acc dt_tsa_acc;
/* For a record of n samples from t0 at fs (tsa 0: no TSA, only the noise of finish).
 * Returns new memory (dt_tsa_acc_free) or NULL. */
dt_tsa_acc *dt_tsa_acc_new(const dt_params *p, double t0, double fs, size_t n, int tsa);
void dt_tsa_acc_free(dt_tsa_acc *acc);
/* One accepted step [t0, t1] (states and slopes at both ends): adds the TSA points inside
 * that are not record samples, evaluated through fn on the Hermite interpolant. */
void dt_tsa_acc_observe(dt_tsa_acc *acc, double t0, const double *y0, const double *f0, double t1,
                        const double *y1, const double *f1, dt_signals_fn fn, void *ctx);
/* Points res->tsa[h].data (points = N) at the sums being accumulated, their place in the
 * result once finished, so that a caller told of the record (dt_samples_fn, ready = 0) may
 * prefault them; dt_simulate clears them again before dt_tsa_acc_finish. */
void dt_tsa_acc_expose(const dt_tsa_acc *acc, dt_result *res);
/* After the run: adds measurement noise nz (may be NULL) to res's record, completes the sums
 * with the record samples, and moves the averages into res->tsa. 0, or -1 when points were
 * missed. */
int dt_tsa_acc_finish(dt_tsa_acc *acc, dt_result *res, const dt_noise_opts *nz);
#endif
