/* Modal analysis (MODEL.md section 7): eigenvalues of the state matrix linearised about rest
 * with the mean mesh stiffness and the clutch friction as viscous couplings, by LAPACK. */
#ifndef DT_MODAL_H
#define DT_MODAL_H
#include "dt_params.h"
#include <stddef.h>

typedef struct {
    double freq_hz;       /* damped natural frequency |Im(s)|/2pi; 0 for a real eigenvalue */
    double damping_ratio; /* -Re(s)/|s| */
    double re, im;        /* the eigenvalue s (1/s) */
} dt_mode;

/* Fills modes (capacity 26) with the oscillating modes (Im > 0), by rising frequency, then the
 * real eigenvalues, by rising |s|. *n_osc and *n_real receive the counts. DT_OK or DT_ESOLVER. */
int dt_modal(const dt_params *p, dt_mode modes[26], size_t *n_osc, size_t *n_real, char *err,
             size_t errlen);

/* Conditioning: the uncoupled natural frequency of each DOF, sqrt(K_ii / m_i), may spread
 * over at most DT_MODAL_SPREAD_MAX (largest over smallest, free DOFs aside). Past it the
 * small eigenvalues drown in the rounding of the large ones (masses.mb1 = 1e-30 gave a mode
 * of damping ratio -0.79) and a run spends its steps on a mode it cannot resolve. 0 when
 * fine; else 1, reported to issue (may be NULL) under the mass or inertia of the stiffest
 * DOF. dt_params_check applies it, so jobs and POST /v1/modal refuse the same systems. */
#define DT_MODAL_SPREAD_MAX 1e6
int dt_modal_conditioning(const dt_params *p, dt_issue_fn issue, void *ctx);

/* Largest |s| over all eigenvalues: the stiffness that bounds an explicit step. */
double dt_modal_spectral_radius(const dt_params *p);

#endif
