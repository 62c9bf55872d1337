/* Core-internal helpers shared between core files (not part of the public interface). */
#ifndef DT_INTERNAL_H
#define DT_INTERNAL_H
#include "dt_model.h"
#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* sum of sin(i w) and of i cos(i w), i = 1..n, by the Chebyshev recurrence from s1 = sin w
 * and c1 = cos w. */
static inline void dt_harmonics_sc(double s1, double c1, int n, double *sum_sin, double *sum_icos) {
    double sp = 0, s = s1, cp = 1, c = c1, ss = 0, sc = 0;
    for (int i = 1; i <= n; i++) {
        ss += s;
        sc += i * c;
        const double sn = 2 * c1 * s - sp, cn = 2 * c1 * c - cp;
        sp = s, s = sn, cp = c, c = cn;
    }
    *sum_sin = ss;
    *sum_icos = sc;
}

/* cos and sin of w t + phi. The angle from the base, d = w (t - tb), is exact to rounding
 * (no large angle is formed); for |d| <= 0.05 the series' first omitted terms are below
 * 0.05^9/9! ~ 5e-18. */
static inline void dt_phasor_at(dt_phasor *p, double t, double *c, double *s) {
    const double d = p->w * (t - p->tb);
    if (!p->valid || !(fabs(d) <= 0.05)) {
        const double a = p->w * t + p->phi;
        p->tb = t, p->cb = cos(a), p->sb = sin(a), p->valid = 1;
        *c = p->cb, *s = p->sb;
        return;
    }
    const double d2 = d * d;
    const double sd =
        d + d * d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040 + d2 * (1.0 / 362880))));
    const double cd = 1 + d2 * (-0.5 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320))));
    *c = p->cb * cd - p->sb * sd;
    *s = p->sb * cd + p->cb * sd;
}

/* dt_model_time_terms, inline for the solver's right-hand side. */
static inline void dt_time_terms(const dt_model *m, dt_model_clock *c, double t, double *te,
                                 double *e, double *te_rate, double *e_rate) {
    if (te || te_rate) {
        double ce, se;
        dt_phasor_at(&c->engine, t, &ce, &se);
        if (te) *te = m->p.engine.Tp + m->p.engine.Tpm * ce;
        if (te_rate) *te_rate = -m->p.engine.Tpm * m->we_fire * se;
    }
    if (!m->profile_on) {
        if (e) *e = 0;
        if (e_rate) *e_rate = 0;
        return;
    }
    if (e || e_rate) {
        double cm, sm, ss, sc;
        dt_phasor_at(&c->mesh, t, &cm, &sm);
        dt_harmonics_sc(sm, cm, m->nh, &ss, &sc);
        if (e) *e = m->p.defects.profile.e12 * (1 + ss);
        if (e_rate) *e_rate = m->p.defects.profile.e12 * 2 * M_PI * m->fm * sc;
    }
}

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
    for (int i = 0; i < 6; i++)
        out[i] = m->K[i][i] * x[i];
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
void dt_model_rhs_te(const dt_model *m, const double *y, double *dy, double k, double te, double e,
                     double *F_out);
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
int dt_model_stage_factor(const dt_model *m, double g, double k, const double *v, dt_stage_lu *f);
/* x = S^-1 r (x may alias r). */
void dt_model_stage_solve(const dt_stage_lu *f, const double *r, double *x);
/* Monotonic wall clock in seconds. */
double dt_wall_seconds(void);
#endif
