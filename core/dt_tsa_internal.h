/* Core-internal: the TSA accumulator that dt_simulate feeds from its observer (tsa.c). */
#ifndef DT_TSA_INTERNAL_H
#define DT_TSA_INTERNAL_H
#include "dt_chain.h"
#include "dt_internal.h"
#include "dt_sim.h"

/* Every signal of MODEL.md 6 at time t and state y into sig[DT_NSIGNALS]. */
typedef void (*dt_signals_fn)(double t, const double *y, double *sig, void *ctx);

/* A chain frame (dt_chain.h, the caller's layout) into every signal sig[DT_NSIGNALS]: linear. */
typedef void (*dt_frame_fn)(const double *frame, double *sig, void *ctx);

typedef struct dt_tsa_acc dt_tsa_acc;
/* For a record of n samples from t0 at fs (tsa 0: no TSA, only the noise of finish).
 * Returns new memory (dt_tsa_acc_free) or NULL. */
dt_tsa_acc *dt_tsa_acc_new(const dt_params *p, double t0, double fs, size_t n, int tsa);
/* The band-limited TSA of DIAGNOSTICS.md 8 instead (output.anti_alias): P cells per point, the
 * steps given as chain channels of layout L (dt_tsa_acc_chain_step), fn turning frames into
 * signals at the finish. */
dt_tsa_acc *dt_tsa_acc_new_chain(const dt_params *p, double t0, double fs, size_t n, int tsa,
                                 const dt_chain_layout *L, int P, dt_frame_fn fn, void *ctx);
void dt_tsa_acc_free(dt_tsa_acc *acc);
/* The shafts whose TSA grid is the record chain's own take their nodes from r
 * (dt_chain_rec_attach); call before the first step. */
void dt_tsa_acc_attach(dt_tsa_acc *acc, dt_chain_rec *r);
/* One accepted step of a chain accumulator, in time order. */
void dt_tsa_acc_chain_step(dt_tsa_acc *acc, const dt_chain_step *st);
/* One accepted step [t0, t1] (states and slopes at both ends): adds the TSA points inside
 * that are not record samples, evaluated through fn on the Hermite interpolant. */
void dt_tsa_acc_observe(dt_tsa_acc *acc, double t0, const double *y0, const double *f0, double t1,
                        const double *y1, const double *f1, dt_signals_fn fn, void *ctx);
/* Points res->tsa[h].data (points = N) at the sums being accumulated, their place in the
 * result once finished, so that a caller told of the record (dt_samples_fn, ready = 0) may
 * prefault them; dt_simulate clears them again before dt_tsa_acc_finish. */
void dt_tsa_acc_expose(const dt_tsa_acc *acc, dt_result *res);
/* After the run: adds measurement noise nz (may be NULL) to res's record, completes the sums
 * with the record samples (a chain accumulator: band-limits the node sums, and adds to each
 * point the noise the rules of tsa.c give it), and moves the averages into res->tsa. 0, or -1
 * when points were missed (or, chained, out of memory). */
int dt_tsa_acc_finish(dt_tsa_acc *acc, dt_result *res, const dt_noise_opts *nz);
#endif
