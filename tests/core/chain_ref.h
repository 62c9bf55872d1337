/* chain_ref: the band-limited reference of issue 22 ("How it is checked"), made with the
 * core's public API only (dt_simulate, dt_tsa_*), so it judges the measurement chain of
 * DIAGNOSTICS.md 8 without sharing any of its code.
 *
 * The job runs again with output.anti_alias = 0 at `mult` times its sample rate (same discard
 * and duration: the same whole revolutions). Its point-sampled TSA of a velocity (N' points)
 * converges fast: v is continuous, its synchronous average V(phi) has orders falling as 1/m^2
 * (kinks where the acceleration jumps), and V is not periodic: D = V(1) - V(0) is the drift
 * over a revolution, averaged. W(phi) = V(phi) - D*phi is periodic and continuous, so its
 * N'-point DFT gives c_m(W) with an alias error ~ (m/N')^2 of the acceleration's line. Then
 *   c_m(V) = c_m(W) + D * i/(2 pi m)          (m >= 1; c_0(V) = c_0(W) + D/2)
 *   c_m(A) = f * [D + 2 pi i m c_m(V)] = 2 pi i m f c_m(W)   (m >= 1; c_0(A) = f*D)
 * (A = f dV/dphi, integrated by parts over [0, 1]). V(1) is the TSA carried one point past
 * its last by the cubic Hermite of its last two points and their derivative's TSA (the
 * acceleration's, or for dte the velocities'): exact where V is a cubic over the last 2/N' of
 * a turn. Without D (V taken as periodic) thetad_ddot's m8a is off 690x at 777 rpm. Orders m < N/2
 * of the target N = round(fs/f) are kept, the rest zeroed, and the N-point inverse is the reference
 * TSA: the accelerations by differentiation, the velocities and dte band-limited the same
 * way without it. */
#ifndef CHAIN_REF_H
#define CHAIN_REF_H
#include "dt_diag.h"
#include "dt_sim.h"
#include <stddef.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* The signals the reference holds: the 13 velocities, the 13 accelerations and dte. */
int chain_ref_covers(int s);

/* The band-limited N-point TSA from a point-sampled Np-point one: v[Np] the TSA of the
 * signal, dv[Np] the TSA of its time derivative (for V(1)), f the shaft's Hz; differentiate:
 * out = the derivative's band-limited TSA, else the signal's own. out receives N values. 0, or
 * -1 (sizes, memory). */
int chain_ref_band_limit(const double *v, const double *dv, size_t Np, double f, int differentiate,
                         size_t N, double *out);

typedef struct {
    double f;
    int Z;
    size_t points; /* N of the job's own TSA */
    long revolutions;
    double *data; /* DT_NSIGNALS * points; signals not covered are NaN. NULL: absent */
} chain_ref_tsa;

typedef struct {
    int mult;
    chain_ref_tsa tsa[DT_NSHAFTS];
    dt_result *hi; /* the high-rate point-sampled run (its record for spectral lines) */
} chain_ref;

/* Runs job at mult x its sample rate with anti_alias 0 and makes the reference TSA of both
 * shafts. 0, or -1 with err (the run failed, or its revolutions are not the job's). Free with
 * chain_ref_free (also after a failure). keep_hi: keep ref->hi, else it is freed. */
int chain_ref_make(const dt_job *job, int mult, int keep_hi, chain_ref *ref, char *err,
                   size_t errlen);
void chain_ref_free(chain_ref *ref);

#endif
