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

/* Largest |s| over all eigenvalues: the stiffness that bounds an explicit step. */
double dt_modal_spectral_radius(const dt_params *p);

#endif
