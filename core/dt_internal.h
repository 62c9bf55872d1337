/* Core-internal helpers shared between core files (not part of the public interface). */
#ifndef DT_INTERNAL_H
#define DT_INTERNAL_H
#include "dt_model.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* out = K x, K the constant sparse stiffness. */
void dt_model_apply_K(const dt_model *m, const double *x, double *out);
/* y' = f(t, y) with the mesh stiffness k given (frozen on a smooth piece). */
void dt_model_rhs_k(const dt_model *m, double t, const double *y, double *dy, double k);
/* The same with the time-only terms given: engine torque te = Te(t), profile error e = e(t);
 * F_out (may be NULL) receives the forces F(t, q') of the evaluation. */
void dt_model_rhs_te(const dt_model *m, const double *y, double *dy, double k, double te,
                     double e, double *F_out);
/* The stage matrix of a stiff step, S = M + g Ct + g^2 Kt (Kt = K + k L^T L, Ct = C plus the
 * friction slopes at the velocities v), factored in the model's own structure: the leaves
 * x1, y1, thetad and the chain theta1..theta4 eliminate onto the diagonal of the six mesh
 * coordinates without fill, leaving a diagonal plus the rank-one mesh term there, solved by
 * Sherman-Morrison. About 100 flops to factor and 80 to solve, against ~1100 and ~170 for a
 * dense 13x13 Cholesky and its inverse. */
typedef struct {
    double piv[DT_NDOF]; /* 1 / pivot of each eliminated coordinate; 1 / D on the mesh block */
    double l[DT_NDOF];   /* multiplier of each leaf or chain coordinate onto its one parent */
    double l13;          /* theta1's second multiplier, onto theta3 */
    double lb[6];        /* L on the mesh block x2, y2, x3, y3, theta12, theta21 */
    double u[6];         /* D^-1 L there */
    double c_beta;       /* c / (1 + c L^T D^-1 L), c the weight of L^T L in S */
} dt_stage_lu;
/* Factors S for the step weight g, mesh stiffness k and velocities v. 0, or -1 when S is not
 * positive definite (a too large g where a friction slope is negative). */
int dt_model_stage_factor(const dt_model *m, double g, double k, const double *v,
                          dt_stage_lu *f);
/* x = S^-1 r (x may alias r). */
void dt_model_stage_solve(const dt_stage_lu *f, const double *r, double *x);
/* Monotonic wall clock in seconds. */
double dt_wall_seconds(void);
#endif
