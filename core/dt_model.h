/* The 13-DOF drivetrain model of MODEL.md, evaluated: matrices, mesh stiffness with both
 * defects, friction, external torques, the static initial state and the right-hand side.
 * A dt_model is a plain value built from dt_params (no allocation). The state is
 * y = [q (13), q' (13)]. Exposed for the simulator, the modal analysis and the tests. */
#ifndef DT_MODEL_H
#define DT_MODEL_H
#include "dt_params.h"

enum { DT_NDOF = 13, DT_NSTATE = 26 };
enum {
    DT_X1,
    DT_Y1,
    DT_X2,
    DT_Y2,
    DT_X3,
    DT_Y3,
    DT_TH1,
    DT_TH2,
    DT_TH3,
    DT_TH4,
    DT_TH12,
    DT_TH21,
    DT_THD
};

typedef struct {
    dt_params p;
    double m[DT_NDOF];                   /* diagonal of M */
    double inv_m[DT_NDOF], L_m[DT_NDOF]; /* 1/m_i and L_i/m_i, for the right-hand side */
    double K[DT_NDOF][DT_NDOF];          /* constant stiffness (bearings + shafts) */
    double L[DT_NDOF];                   /* line of action, eq. 3.8 */
    double C[DT_NDOF][DT_NDOF];          /* lambda*M + eta*(K + kbar L^T L) */
    double Rb12, Rb21, kbar, Cbr, Td, vstar, PAR, lat_force;
    double fp, fm, Tm, we_fire; /* Hz, Hz, s, rad/s of the firing harmonic */
    double dmg_start, dmg_len;  /* damage window offset in a pinion turn, and its length */
    int local_on, profile_on, nh;
} dt_model;

/* The whole check of a parameter set, the one every caller that validates a job or a
 * modal request uses: dt_params_check_memo (ranges, the cross-field rules, the clutch's
 * hold), then, only when those pass, the conditioning rule: the uncoupled natural
 * frequency of each DOF, sqrt(K_ii / m_i), may spread over at most DT_MODAL_SPREAD_MAX
 * (largest over smallest, free DOFs aside). Past it the small eigenvalues drown in the
 * rounding of the large ones (masses.mb1 = 1e-30 gave a mode of damping ratio -0.79) and a
 * run spends its steps on a mode it cannot resolve; reported under the mass or inertia of
 * the stiffest DOF.
 * Jobs and POST /v1/modal refuse the same systems. It needs the model's structure, not
 * LAPACK: params.c stays a leaf, and validating links no LAPACKE loader. Returns how many
 * issues were reported to issue (may be NULL); memo as dt_params_check_memo's (NULL: none). */
#define DT_MODAL_SPREAD_MAX 1e6
int dt_model_check(const dt_params *p, dt_issue_fn issue, void *ctx);
int dt_model_check_memo(const dt_params *p, dt_check_memo *memo, dt_issue_fn issue, void *ctx);

/* Builds the model; p must have passed dt_model_check. */
void dt_model_init(dt_model *m, const dt_params *p);
/* Only the structure of dt_model_init: p, Rb12, Rb21, kbar, m, inv_m, K, L, L_m (the rest
 * zero). Cheap: no slip speed, no damping matrix; for dt_model_check. */
void dt_model_init_structure(dt_model *m, const dt_params *p);

double dt_model_mesh_stiffness(const dt_model *m, double t);     /* k(t), right-continuous */
double dt_model_profile_error(const dt_model *m, double t);      /* e(t) */
double dt_model_profile_error_rate(const dt_model *m, double t); /* e'(t) */
double dt_model_engine_torque(const dt_model *m, double t);      /* Te(t) */
double dt_model_friction(const dt_model *m, double v);           /* Tf(v) */
double dt_model_friction_slope(const dt_model *m, double v);     /* dTf/dv */
/* Tf(v) (as dt_model_friction, to rounding) and dTf/dv into *slope, in one evaluation. */
double dt_model_friction_and_slope(const dt_model *m, double v, double *slope);
/* The lateral friction force on block 1 at slip dv = x1' - x2' (or y1' - y2'), as the model's
 * forces have it, and its slope d/d(dv) into *slope (may be NULL). */
double dt_model_lateral(const dt_model *m, double dv, double *slope);
/* The time terms Te(t), e(t) and their rates through cached phasors: cos and sin of the firing
 * and mesh angles are taken from libm at a base time and rotated from there by the small angle
 * to t (a Taylor series, exact to rounding for |angle| <= 0.05 rad); a farther t becomes the new
 * base. Within a couple of ulps of the dt_model_* functions above, at a fraction of their cost
 * (a step asks for them at five nearby times). One clock per thread. */
typedef struct {
    double w, phi, tb, cb, sb; /* angle w t + phi; cos and sin at the base time tb */
    int valid;
} dt_phasor;
typedef struct {
    dt_phasor engine, mesh;
} dt_model_clock;
void dt_model_clock_init(const dt_model *m, dt_model_clock *c);
/* Any output pointer may be NULL. */
void dt_model_time_terms(const dt_model *m, dt_model_clock *c, double t, double *te, double *e,
                         double *te_rate, double *e_rate);
/* First jump time of k(t) strictly after t (beyond a rounding margin). */
double dt_model_next_break(const dt_model *m, double t);

/* The loaded static state of section 6. */
void dt_model_initial_state(const dt_model *m, double y[DT_NSTATE]);
/* y' = f(t, y). */
void dt_model_rhs(const dt_model *m, double t, const double *y, double *dy);
/* External and friction forces F(t, q') of section 3. */
void dt_model_forces(const dt_model *m, double t, const double *qd, double F[DT_NDOF]);

#endif
