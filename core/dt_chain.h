/* Core-internal: the measurement chain of DIAGNOSTICS.md 8 (chain.c), what an acquisition
 * system would record of the integrator's dense output.
 *
 * Channels: nh "Hermite" channels, each a cubic Hermite polynomial on every accepted step
 * (values and slopes at both ends: the right limit at t0, the left limit at t1), and nd
 * derivative channels, the derivative of Hermite channel dsrc[d] (an acceleration is the
 * derivative of its velocity: its cell integral is a velocity difference, exact even where
 * the acceleration jumps). A grid of cells [t_j, t_j + dx) gets the exact integrals of every
 * channel against the triangle (linear B-spline) kernel of half width dx at each node t_j:
 * the node value w_j = (1/dx) * integral of x(t) * max(0, 1 - |t - t_j|/dx) dt, whose transfer
 * function is sinc^2(f*dx). A triangle of a signal with a 1/f tail folds (f/F)^3 of it back
 * from the grid rate F, a box (f/F)^2.
 * - Record (dt_chain_rec): nodes at P*fs streamed through a cascade of halfband FIR
 *   decimators (Kaiser-windowed sinc) and a short compensation FIR at fs (least squares,
 *   undoing the triangle's droop): flat to 0.45*fs within 0.01 dB, >= 100 dB from 0.55*fs,
 *   linear phase with its delay removed (centred), delivered sample by sample.
 * - TSA (dt_chain_fold): M = P*N nodes per revolution, summed over the revolutions (from the
 *   record's own nodes when the grids coincide, as where fs/f is whole); then
 *   dt_chain_bandlimit: M-point DFT, divided by the triangle's transfer function, orders
 *   m < N/2 kept, N-point inverse. The TSA folds hold the Hermite channels only: the
 *   accelerations' orders come from the velocities' (dt_chain_deriv). */
#ifndef DT_CHAIN_H
#define DT_CHAIN_H
#include <stddef.h>

/* The accuracy knob: cells per record sample and per TSA point (4, 8 or 16; 2 would leave the
 * droop compensation 0.026 dB of ripple). 4: the TSA's rms change to 8 is ~1.5e-4 of the
 * signal's on healthy accelerations at 800 rpm and ~4e-4 on local at 777 (tests/core/test_chain).
 */
enum { DT_CHAIN_CELLS = 4, DT_CHAIN_MAX_CH = 64 };

typedef struct {
    int nh, nd;      /* Hermite channels, derivative channels; nh + nd <= DT_CHAIN_MAX_CH */
    const int *dsrc; /* derivative channel d is the derivative of Hermite channel dsrc[d] */
} dt_chain_layout;
/* Doubles per node frame: nh + nd rounded up to a multiple of 4 (channel c of a frame at c, the
 * derivative channels after the Hermite ones). */
size_t dt_chain_stride(const dt_chain_layout *L);

typedef struct {
    double t0, t1;
    const double *y0, *f0, *y1, *f1; /* nh values and slopes at both ends */
} dt_chain_step;

/* ---- the FIR of the record ---- */
typedef struct {
    int stages;       /* halfband decimators by 2: log2(P) */
    int K[4];         /* stage s: taps h[k], |k| <= K[s], odd k only besides h[0] = 1/2 */
    double h[4][128]; /* h[s][i] = tap k = 2i+1 */
    int Kc;           /* compensation at fs: c[0] + sum c[k] (x[n-k] + x[n+k]) */
    double c[16];
    int half; /* half span of the whole cascade in nodes (at P*fs) */
} dt_chain_fir;
/* Designs the cascade for P cells per sample (a power of two, 2..16). */
void dt_chain_fir_design(int P, dt_chain_fir *fir);
/* Amplitude response of the whole chain (triangle kernel x cascade x compensation) at f/fs,
 * as the noble identities give it for the single-rate equivalent at P*fs. */
double dt_chain_fir_response(const dt_chain_fir *fir, int P, double f_over_fs);
/* The cascade alone (no triangle kernel), same convention. */
double dt_chain_fir_response_digital(const dt_chain_fir *fir, int P, double f_over_fs);

/* ---- the record ---- */
/* Told each output sample n's frame (stride doubles, channels as the layout's). */
typedef void (*dt_chain_emit_fn)(size_t n, const double *frame, void *ctx);
typedef struct dt_chain_rec dt_chain_rec;
/* For n samples at t0 + i/fs, P cells per sample. NULL when out of memory. */
dt_chain_rec *dt_chain_rec_new(const dt_chain_layout *L, double t0, double fs, size_t n, int P,
                               dt_chain_emit_fn emit, void *ctx);
void dt_chain_rec_free(dt_chain_rec *r);
/* The span of time the steps must cover: [t_start, t_stop] (t_start may be before 0: feed a
 * constant step there, see dt_chain_rec_add). */
double dt_chain_rec_t_start(const dt_chain_rec *r);
double dt_chain_rec_t_stop(const dt_chain_rec *r);
/* One step, in time order (steps may start before t_start and end after t_stop). */
void dt_chain_rec_add(dt_chain_rec *r, const dt_chain_step *st);
/* Samples emitted so far. */
size_t dt_chain_rec_done(const dt_chain_rec *r);

/* ---- the TSA ---- */
typedef struct dt_chain_fold dt_chain_fold;
/* M nodes per revolution of period M*dx from time origin, over R revolutions. */
dt_chain_fold *dt_chain_fold_new(const dt_chain_layout *L, double origin, double dx, size_t M,
                                 long R);
void dt_chain_fold_free(dt_chain_fold *g);
/* One step, in time order. The R revolutions wrap: node 0 takes the last cell's right half
 * (the synchronous average is the continuous average over the R revolutions made periodic, so
 * its orders are exact up to the grid's fold). */
void dt_chain_fold_add(dt_chain_fold *g, const dt_chain_step *st);
/* Adds node j's frame (complete: both cells) to the sums; nothing for j outside. */
void dt_chain_fold_add_node(dt_chain_fold *g, long j, const double *frame);
/* When g's nodes are nodes of r's grid: r feeds them (as they are final), returns 1, and the
 * caller must not add steps to g. Else 0. At most two. Where r's first halfband stage is not
 * its last and the grids' phases allow, g takes that stage's outputs (half the nodes; the
 * wrap made exact at the finish): dt_chain_fold_nodes then tells M/2. */
int dt_chain_rec_attach(dt_chain_rec *r, dt_chain_fold *g);
/* The summed node frames, M * stride doubles (node j at j * stride); *M and *stride told. */
double *dt_chain_fold_nodes(dt_chain_fold *g, size_t *M, size_t *stride);
/* Derivatives for dt_chain_bandlimit: output d (d < nd) is the derivative of sequence src[d],
 * whose signal ends the R revolutions jump[d] above where it began. The average of the
 * derivative has c_m = i 2 pi m f c_m(x) + (f/R) jump (integration by parts over the
 * revolutions, exact); c_m(x) taken from x less the ramp of slope jump/(R/f), which folds
 * continuous, so the derivative's orders fold as x's smooth part does (less than the
 * derivative's own nodes would, and without the wrap's jump). Into out[d*N + k]. */
typedef struct {
    int nd;
    const int *src;
    const double *jump;
    double f; /* the shaft's frequency, Hz */
    double *out;
} dt_chain_deriv;
/* The band-limited average of nseq sequences, in place: sequence q's node sums w[j*stride + q]
 * (j < M, summed over R revolutions) into w[k*stride + q], k < N: s[k] = sum over |m| < N/2
 * of c_m e^(2 pi i k m / N), c_m the M-point DFT of w/R divided by M sinc^2(m/M). M >= N.
 * dv (may be NULL): derivatives of some of them too. 0, or -1 out of memory. */
int dt_chain_bandlimit(double *w, size_t stride, int nseq, size_t M, long R, size_t N,
                       const dt_chain_deriv *dv);
/* dt_chain_bandlimit of g's summed nodes (sequence q is channel q, nseq <= its stride), over
 * its R revolutions, whatever its grid (a fold attached to a record may hold the first
 * halfband stage's outputs, M/2 a revolution: dt_chain_rec_attach); the results as there, in
 * dt_chain_fold_nodes' array. */
int dt_chain_fold_bandlimit(dt_chain_fold *g, int nseq, size_t N, const dt_chain_deriv *dv);

#endif
