/* Core-internal helpers shared between core files (not part of the public interface). */
#ifndef DT_INTERNAL_H
#define DT_INTERNAL_H
#include "dt_model.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* L . x. L is nonzero on the six mesh coordinates only (in this order), so this is the sum over
 * all thirteen bit for bit (the others add exact zeros) for any finite x. */
static inline double dt_dot_L(const dt_model *m, const double *x) {
    return ((((m->L[DT_X2] * x[DT_X2] + m->L[DT_Y2] * x[DT_Y2]) + m->L[DT_X3] * x[DT_X3]) +
             m->L[DT_Y3] * x[DT_Y3]) +
            m->L[DT_TH12] * x[DT_TH12]) +
           m->L[DT_TH21] * x[DT_TH21];
}

/* out = K x for the sparse constant stiffness (bearings diagonal + four torsional springs),
 * inline for the right-hand side and the stage solves. */
static inline void dt_apply_K(const dt_model *m, const double *x, double *out) {
    for (int i = 0; i < 6; i++) out[i] = m->K[i][i] * x[i];
    const dt_params *p = &m->p;
    const double s12 = p->shafts.k12 * (x[DT_TH1] - x[DT_TH2]);
    const double s1 = p->shafts.K1 * (x[DT_TH3] - x[DT_TH4]);
    const double s2 = p->shafts.K2 * (x[DT_TH4] - x[DT_TH12]);
    const double s3 = p->shafts.K3 * (x[DT_TH21] - x[DT_THD]);
    out[DT_TH1] = s12;
    out[DT_TH2] = -s12;
    out[DT_TH3] = s1;
    out[DT_TH4] = s2 - s1;
    out[DT_TH12] = -s2;
    out[DT_TH21] = s3;
    out[DT_THD] = -s3;
}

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
