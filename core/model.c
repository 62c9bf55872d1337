/* The drivetrain model of MODEL.md: assembly of M, K, L, C, the mesh stiffness with local
 * damage, the profile error, the friction laws, the static initial state and y' = f(t, y).
 * The right-hand side takes the mesh stiffness as an argument so that an integrator can
 * freeze it on each smooth piece between the jumps of k(t). */
#include "dt_fastexp.h"
#include "dt_internal.h"
#include "dt_model.h"
#include "dt_vector.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

/* Breakpoint rounding margin, in mesh periods: times within it of a jump count as after it. */
#define BREAK_EPS 1e-9

void dt_model_init_structure(dt_model *m, const dt_params *p) {
    memset(m, 0, sizeof *m);
    m->p = *p;
    const double a = p->gear.pressure_angle_deg * M_PI / 180;
    m->Rb12 = dt_base_radius12(p);
    m->Rb21 = dt_base_radius21(p);
    m->kbar = dt_mean_mesh_stiffness(p);
    const double mass[DT_NDOF] = {p->masses.mb1,  p->masses.mb1,  p->masses.mb2,   p->masses.mb2,
                                  p->masses.mb3,  p->masses.mb3,  p->inertias.I1,  p->inertias.I2,
                                  p->inertias.I3, p->inertias.I4, p->inertias.I12, p->inertias.I21,
                                  p->inertias.Id};
    memcpy(m->m, mass, sizeof mass);
    for (int i = 0; i < DT_NDOF; i++)
        m->inv_m[i] = 1 / mass[i];

    const double kb[6] = {p->bearings.kx1, p->bearings.ky1, p->bearings.kx2,
                          p->bearings.ky2, p->bearings.kx3, p->bearings.ky3};
    for (int i = 0; i < 6; i++)
        m->K[i][i] = kb[i];
    struct {
        int i, j;
        double k;
    } springs[] = {{DT_TH1, DT_TH2, p->shafts.k12},
                   {DT_TH3, DT_TH4, p->shafts.K1},
                   {DT_TH4, DT_TH12, p->shafts.K2},
                   {DT_TH21, DT_THD, p->shafts.K3}};
    for (size_t s = 0; s < sizeof springs / sizeof springs[0]; s++) {
        int i = springs[s].i, j = springs[s].j;
        m->K[i][i] += springs[s].k;
        m->K[j][j] += springs[s].k;
        m->K[i][j] -= springs[s].k;
        m->K[j][i] -= springs[s].k;
    }
    const double L[DT_NDOF] = {0, 0, sin(a), cos(a),  -sin(a), -cos(a), 0,
                               0, 0, 0,      m->Rb12, m->Rb21, 0};
    memcpy(m->L, L, sizeof L);
    for (int i = 0; i < DT_NDOF; i++)
        m->L_m[i] = L[i] / mass[i];
}

void dt_model_init(dt_model *m, const dt_params *p) {
    dt_model_init_structure(m, p);
    m->Cbr = dt_brake_torque(p);
    m->Td = dt_load_torque(p);
    m->PAR = p->clutch.P * p->clutch.A * p->clutch.R;
    m->lat_force = p->clutch.mu_d * p->clutch.P * p->clutch.A;
    m->vstar = dt_steady_slip(p);
    m->fp = p->engine.speed_rpm / 60;
    m->fm = p->gear.Z12 * m->fp;
    m->Tm = 1 / m->fm;
    m->we_fire = p->engine.cylinders / 2 * 2 * M_PI * m->fp;
    m->local_on = p->defects.local_on;
    m->profile_on = p->defects.profile_on;
    m->nh = (int)p->defects.profile.harmonics;
    m->dmg_start = p->defects.local.tooth * m->Tm;
    m->dmg_len = p->defects.local.width * p->gear.contact_ratio * m->Tm;
    for (int i = 0; i < DT_NDOF; i++)
        for (int j = 0; j < DT_NDOF; j++)
            m->C[i][j] = p->damping.eta * (m->K[i][j] + m->kbar * m->L[i] * m->L[j]) +
                         (i == j ? p->damping.lambda * m->m[i] : 0);
}

/* Position of t inside its mesh period, in periods, with the rounding margin. */
static double mesh_phase(const dt_model *m, double t, double *period_index) {
    double u = t / m->Tm;
    double n = floor(u + BREAK_EPS);
    double f = u - n;
    if (f < 0) f = 0;
    if (period_index) *period_index = n;
    return f;
}

double dt_model_mesh_stiffness(const dt_model *m, double t) {
    const double ks = m->p.gear.ks;
    double k = mesh_phase(m, t, NULL) < m->p.gear.contact_ratio - 1 ? 2 * ks : ks;
    if (m->local_on) {
        const double turn = m->p.gear.Z12 * m->Tm;
        double s = fmod(t - m->dmg_start, turn);
        if (s < 0) s += turn;
        if (s > turn - BREAK_EPS * m->Tm) s -= turn; /* just before the tooth enters: enter */
        if (s >= -BREAK_EPS * m->Tm && s < m->dmg_len - BREAK_EPS * m->Tm)
            k -= m->p.defects.local.depth * ks;
    }
    return k;
}

double dt_model_next_break(const dt_model *m, double t) {
    double n;
    const double f = mesh_phase(m, t, &n);
    const double e1 = m->p.gear.contact_ratio - 1;
    /* healthy jumps at phase 0 and phase ec-1 of each period */
    double next = (f < e1 - BREAK_EPS) ? (n + e1) * m->Tm : (n + 1) * m->Tm;
    if (m->local_on) {
        const double turn = m->p.gear.Z12 * m->Tm;
        double s = fmod(t - m->dmg_start, turn);
        if (s < 0) s += turn;
        double base = t - s; /* start of the current damage window's turn */
        double cands[3] = {base + m->dmg_len, base + turn, base + turn + m->dmg_len};
        for (int i = 0; i < 3; i++)
            if (cands[i] > t + BREAK_EPS * m->Tm && cands[i] < next) next = cands[i];
    }
    return next;
}

static void harmonics(double w, int n, double *sum_sin, double *sum_icos) {
    dt_harmonics_sc(sin(w), cos(w), n, sum_sin, sum_icos);
}

double dt_model_profile_error(const dt_model *m, double t) {
    if (!m->profile_on) return 0;
    double ss, sc;
    harmonics(2 * M_PI * m->fm * t, m->nh, &ss, &sc);
    return m->p.defects.profile.e12 * (1 + ss);
}

double dt_model_profile_error_rate(const dt_model *m, double t) {
    if (!m->profile_on) return 0;
    double ss, sc;
    harmonics(2 * M_PI * m->fm * t, m->nh, &ss, &sc);
    return m->p.defects.profile.e12 * 2 * M_PI * m->fm * sc;
}

double dt_model_engine_torque(const dt_model *m, double t) {
    return m->p.engine.Tp + m->p.engine.Tpm * cos(m->we_fire * t + m->p.engine.phase);
}

static void phasor_init(dt_phasor *p, double w, double phi) {
    p->w = w, p->phi = phi, p->tb = 0, p->cb = 1, p->sb = 0, p->valid = 0;
}

void dt_model_clock_init(const dt_model *m, dt_model_clock *c) {
    phasor_init(&c->engine, m->we_fire, m->p.engine.phase);
    phasor_init(&c->mesh, 2 * M_PI * m->fm, 0);
}

void dt_model_time_terms(const dt_model *m, dt_model_clock *c, double t, double *te, double *e,
                         double *te_rate, double *e_rate) {
    dt_time_terms(m, c, t, te, e, te_rate, e_rate);
}

/* tanh through exp: exactly +-1 where it rounds there, else (1 - e)/(1 + e) with e = exp(-2|x|)
 * (dt_fastexp.h), within a few 1e-16 of tanh absolutely (near 0 its relative error grows; the
 * force's absolute error does not), at a third of libm's expm1 (the friction laws call it four
 * times per right-hand side). */
static inline double tanh_fast(double x) {
    const double a = fabs(x);
    if (a > 19.1) return copysign(1.0, x); /* 1 - tanh(19.1) < 2^-54 */
    const double e = dt_exp_nonpos(-2 * a);
    return copysign((1 - e) / (1 + e), x);
}

static inline double friction(const dt_model *m, double v) {
    const dt_params *p = &m->p;
    return m->PAR *
           (p->clutch.mu_d +
            (p->clutch.mu_s - p->clutch.mu_d) * dt_exp_nonpos(-p->clutch.epsilon * fabs(v))) *
           tanh_fast(p->clutch.sigma * v);
}

double dt_model_friction(const dt_model *m, double v) {
    return friction(m, v);
}

double dt_model_lateral(const dt_model *m, double dv, double *slope) {
    const double vl = m->p.clutch.v_lat, th = tanh_fast(dv / vl);
    if (slope) *slope = -m->lat_force * (1 - th * th) / vl;
    return -m->lat_force * th;
}

double dt_model_friction_and_slope(const dt_model *m, double v, double *slope) {
    const dt_params *p = &m->p;
    const double ex = dt_exp_nonpos(-p->clutch.epsilon * fabs(v));
    const double th = tanh_fast(p->clutch.sigma * v);
    const double g = p->clutch.mu_d + (p->clutch.mu_s - p->clutch.mu_d) * ex;
    const double dg =
        -(p->clutch.mu_s - p->clutch.mu_d) * p->clutch.epsilon * ex * (v >= 0 ? 1.0 : -1.0);
    *slope = m->PAR * (dg * th + g * p->clutch.sigma * (1 - th * th));
    return m->PAR * g * th;
}

double dt_model_friction_slope(const dt_model *m, double v) {
    double slope;
    dt_model_friction_and_slope(m, v, &slope);
    return slope;
}

/* F with the engine torque te given. The six exponentials of the friction laws (two tanh and
 * two Stribeck terms of the clutch faces, two tanh of the lateral friction) four at a time
 * (dt_exp_nonpos4), and the four tanh divisions as one vector division; the same formulas,
 * so the same bits, as friction() and tanh_fast() (for |x| > 19.1 (1 - e)/(1 + e) rounds to
 * exactly 1, as tanh_fast returns). */
DT_VECTOR_CLONES
static void forces_te(const dt_model *m, double te, const double *qd, double F[DT_NDOF]) {
    const dt_params *p = &m->p;
    const double d2 = qd[DT_TH2] - qd[DT_TH3], d3 = qd[DT_TH1] - qd[DT_TH3];
    const double vl = p->clutch.v_lat, sg = p->clutch.sigma, eps = p->clutch.epsilon;
    const double u[4] = {sg * d2, sg * d3, (qd[DT_X1] - qd[DT_X2]) / vl,
                         (qd[DT_Y1] - qd[DT_Y2]) / vl};
    const double x[8] = {-2 * fabs(u[0]),
                         -2 * fabs(u[1]),
                         -2 * fabs(u[2]),
                         -2 * fabs(u[3]),
                         -eps * fabs(d2),
                         -eps * fabs(d3),
                         0,
                         0};
    double e[8], th[4];
#ifdef DT_EXP4
    dt_exp_nonpos4(x, e);
    dt_exp_nonpos4(x + 4, e + 4);
    dt_v4d ev; /* the four divisions in one vector (their latency was a sixth of a run) */
    memcpy(&ev, e, sizeof ev);
    const dt_v4d q = (1 - ev) / (1 + ev);
    memcpy(th, &q, sizeof th);
#else
    for (int i = 0; i < 6; i++)
        e[i] = dt_exp_nonpos(x[i]);
    for (int i = 0; i < 4; i++)
        th[i] = (1 - e[i]) / (1 + e[i]);
#endif
    for (int i = 0; i < 4; i++)
        th[i] = copysign(th[i], u[i]);
    const double dmu = p->clutch.mu_s - p->clutch.mu_d;
    const double tf2 = m->PAR * (p->clutch.mu_d + dmu * e[4]) * th[0];
    const double tf3 = m->PAR * (p->clutch.mu_d + dmu * e[5]) * th[1];
    const double ftx = -m->lat_force * th[2];
    const double fty = -m->lat_force * th[3];
    memset(F, 0, DT_NDOF * sizeof F[0]);
    F[DT_X1] = ftx;
    F[DT_Y1] = fty;
    F[DT_X2] = -ftx;
    F[DT_Y2] = -fty;
    F[DT_TH1] = te - tf3;
    F[DT_TH2] = -tf2;
    F[DT_TH3] = tf2 + tf3;
    F[DT_THD] = m->Td + m->Cbr;
}

void dt_model_forces(const dt_model *m, double t, const double *qd, double F[DT_NDOF]) {
    forces_te(m, dt_model_engine_torque(m, t), qd, F);
}

void dt_model_apply_K(const dt_model *m, const double *x, double *out) {
    dt_apply_K(m, x, out);
}

DT_VECTOR_CLONES
void dt_model_rhs_te(const dt_model *m, const double *y, double *dy, double k, double te, double e,
                     double *F_out) {
    /* M a = F - K (q + eta v) - (k (L q - e) + eta kbar L v) L - lambda M v */
    const double *q = y, *v = y + DT_NDOF;
    const double lam = m->p.damping.lambda, eta = m->p.damping.eta;
    double Fl[DT_NDOF], w[DT_NDOF], Kw[DT_NDOF];
    double *F = F_out ? F_out : Fl;
    forces_te(m, te, v, F);
    for (int i = 0; i < DT_NDOF; i++)
        w[i] = q[i] + eta * v[i];
    const double lq = dt_dot_L(m, q), lv = dt_dot_L(m, v);
    dt_apply_K(m, w, Kw);
    const double fl = k * (lq - e) + eta * m->kbar * lv;
    for (int i = 0; i < DT_NDOF; i++) {
        dy[i] = v[i];
        dy[DT_NDOF + i] = (F[i] - Kw[i]) * m->inv_m[i] - fl * m->L_m[i] - lam * v[i];
    }
}

void dt_model_rhs_k(const dt_model *m, double t, const double *y, double *dy, double k) {
    dt_model_rhs_te(m, y, dy, k, dt_model_engine_torque(m, t), dt_model_profile_error(m, t), NULL);
}

void dt_model_rhs(const dt_model *m, double t, const double *y, double *dy) {
    dt_model_rhs_k(m, t, y, dy, dt_model_mesh_stiffness(m, t));
}

void dt_model_initial_state(const dt_model *m, double y[DT_NSTATE]) {
    const dt_params *p = &m->p;
    const double a = p->gear.pressure_angle_deg * M_PI / 180, sa = sin(a), ca = cos(a);
    const double Tp = p->engine.Tp;
    const double Fm = Tp / m->Rb12;    /* mean mesh force */
    const double delta = Fm / m->kbar; /* mean tooth deflection */
    memset(y, 0, DT_NSTATE * sizeof y[0]);
    /* bearings carry the mesh force components: K_b q_b = -Fm L_b */
    y[DT_X2] = -Fm * sa / p->bearings.kx2;
    y[DT_Y2] = -Fm * ca / p->bearings.ky2;
    y[DT_X3] = Fm * sa / p->bearings.kx3;
    y[DT_Y3] = Fm * ca / p->bearings.ky3;
    double lb = 0;
    for (int i = 0; i < 6; i++)
        lb += m->L[i] * y[i];
    y[DT_TH21] = 0;
    y[DT_TH12] = (delta - lb) / m->Rb12;
    y[DT_THD] = y[DT_TH21] + Fm * m->Rb21 / p->shafts.K3;
    y[DT_TH4] = y[DT_TH12] + Tp / p->shafts.K2;
    y[DT_TH3] = y[DT_TH4] + Tp / p->shafts.K1;
    y[DT_TH2] = y[DT_TH3];
    y[DT_TH1] = y[DT_TH2] + dt_model_friction(m, m->vstar) / p->shafts.k12;
    y[DT_NDOF + DT_TH1] = m->vstar;
    y[DT_NDOF + DT_TH2] = m->vstar;
}

/* ---- the stage matrix S = a M + b K + c L^T L + g (friction pairs), in its structure ---- */

static const int MESH[6] = {DT_X2, DT_Y2, DT_X3, DT_Y3, DT_TH12, DT_TH21};

int dt_model_stage_factor(const dt_model *m, double g, double k, const double *v, dt_stage_lu *f) {
    const dt_params *p = &m->p;
    const double lam = p->damping.lambda, eta = p->damping.eta;
    const double a = 1 + g * lam, b = g * eta + g * g, c = g * eta * m->kbar + g * g * k;
    const double vl = p->clutch.v_lat;
    const double tx = tanh((v[DT_X1] - v[DT_X2]) / vl), ty = tanh((v[DT_Y1] - v[DT_Y2]) / vl);
    const double cx = g * m->lat_force / vl * (1 - tx * tx);
    const double cy = g * m->lat_force / vl * (1 - ty * ty);
    const double s2 = g * dt_model_friction_slope(m, v[DT_TH2] - v[DT_TH3]);
    const double s3 = g * dt_model_friction_slope(m, v[DT_TH1] - v[DT_TH3]);
    double d[DT_NDOF];
    for (int i = 0; i < 6; i++)
        d[i] = a * m->m[i] + b * m->K[i][i];
    d[DT_X1] += cx, d[DT_X2] += cx, d[DT_Y1] += cy, d[DT_Y2] += cy;
    const double k12 = b * p->shafts.k12, K1 = b * p->shafts.K1, K2 = b * p->shafts.K2,
                 K3 = b * p->shafts.K3;
    d[DT_TH1] = a * m->m[DT_TH1] + k12 + s3;
    d[DT_TH2] = a * m->m[DT_TH2] + k12 + s2;
    d[DT_TH3] = a * m->m[DT_TH3] + K1 + s2 + s3;
    d[DT_TH4] = a * m->m[DT_TH4] + K1 + K2;
    d[DT_TH12] = a * m->m[DT_TH12] + K2;
    d[DT_TH21] = a * m->m[DT_TH21] + K3;
    d[DT_THD] = a * m->m[DT_THD] + K3;
    /* LDL^T by elimination order x1, y1, thetad, theta1, theta2, theta3, theta4: each has one
     * parent left (theta1 two), so the Schur updates stay on the diagonal (and theta2-theta3) */
#define ELIM(i, parent, off)                                                                       \
    do {                                                                                           \
        if (!(d[i] > 0)) return -1;                                                                \
        f->piv[i] = 1 / d[i];                                                                      \
        f->l[i] = (off)*f->piv[i];                                                                 \
        d[parent] -= f->l[i] * (off);                                                              \
    } while (0)
    ELIM(DT_X1, DT_X2, -cx);
    ELIM(DT_Y1, DT_Y2, -cy);
    ELIM(DT_THD, DT_TH21, -K3);
    if (!(d[DT_TH1] > 0)) return -1;
    f->piv[DT_TH1] = 1 / d[DT_TH1];
    f->l[DT_TH1] = -k12 * f->piv[DT_TH1]; /* onto theta2 */
    f->l13 = -s3 * f->piv[DT_TH1];        /* onto theta3 */
    d[DT_TH2] -= f->l[DT_TH1] * -k12;
    d[DT_TH3] -= f->l13 * -s3;
    const double o23 = -s2 - f->l[DT_TH1] * -s3; /* S_23 after theta1 */
    ELIM(DT_TH2, DT_TH3, o23);
    ELIM(DT_TH3, DT_TH4, -K1);
    ELIM(DT_TH4, DT_TH12, -K2);
#undef ELIM
    /* the mesh block: diag(d) + c L L^T, by Sherman-Morrison */
    double lu = 0;
    for (int j = 0; j < 6; j++) {
        const int i = MESH[j];
        if (!(d[i] > 0)) return -1;
        f->piv[i] = 1 / d[i];
        f->lb[j] = m->L[i];
        f->u[j] = m->L[i] * f->piv[i];
        lu += m->L[i] * f->u[j];
    }
    f->c_beta = c / (1 + c * lu);
    for (int i = 0; i < DT_NDOF; i++)
        if (!isfinite(f->piv[i])) return -1;
    return 0;
}

void dt_model_stage_solve(const dt_stage_lu *f, const double *r, double *x) {
    double y[DT_NDOF];
    memcpy(y, r, sizeof y);
    /* forward: L y = r */
    y[DT_X2] -= f->l[DT_X1] * y[DT_X1];
    y[DT_Y2] -= f->l[DT_Y1] * y[DT_Y1];
    y[DT_TH21] -= f->l[DT_THD] * y[DT_THD];
    y[DT_TH2] -= f->l[DT_TH1] * y[DT_TH1];
    y[DT_TH3] -= f->l13 * y[DT_TH1];
    y[DT_TH3] -= f->l[DT_TH2] * y[DT_TH2];
    y[DT_TH4] -= f->l[DT_TH3] * y[DT_TH3];
    y[DT_TH12] -= f->l[DT_TH4] * y[DT_TH4];
    /* the mesh block: z = D^-1 y - c_beta (L . D^-1 y) D^-1 L */
    double ly = 0;
    for (int j = 0; j < 6; j++)
        ly += f->lb[j] * f->piv[MESH[j]] * y[MESH[j]];
    for (int j = 0; j < 6; j++) {
        const int i = MESH[j];
        x[i] = f->piv[i] * y[i] - f->c_beta * ly * f->u[j];
    }
    /* backward: D L^T x = y */
    x[DT_TH4] = f->piv[DT_TH4] * y[DT_TH4] - f->l[DT_TH4] * x[DT_TH12];
    x[DT_TH3] = f->piv[DT_TH3] * y[DT_TH3] - f->l[DT_TH3] * x[DT_TH4];
    x[DT_TH2] = f->piv[DT_TH2] * y[DT_TH2] - f->l[DT_TH2] * x[DT_TH3];
    x[DT_TH1] = f->piv[DT_TH1] * y[DT_TH1] - f->l[DT_TH1] * x[DT_TH2] - f->l13 * x[DT_TH3];
    x[DT_THD] = f->piv[DT_THD] * y[DT_THD] - f->l[DT_THD] * x[DT_TH21];
    x[DT_X1] = f->piv[DT_X1] * y[DT_X1] - f->l[DT_X1] * x[DT_X2];
    x[DT_Y1] = f->piv[DT_Y1] * y[DT_Y1] - f->l[DT_Y1] * x[DT_Y2];
}

/* The parameter that sets the mass or inertia of each DOF (the order of dt_model.h). */
static const char *const dof_param[DT_NDOF] = {
    "masses.mb1",   "masses.mb1",   "masses.mb2",  "masses.mb2",  "masses.mb3",
    "masses.mb3",   "inertias.I1",  "inertias.I2", "inertias.I3", "inertias.I4",
    "inertias.I12", "inertias.I21", "inertias.Id"};

/* The conditioning rule of dt_model_check (dt_model.h): 0 when fine, else 1 reported. */
static int conditioning(const dt_params *p, dt_issue_fn issue, void *ctx) {
    dt_model m;
    dt_model_init_structure(&m, p);
    double lo = INFINITY, hi = 0;
    int ilo = -1, ihi = -1;
    for (int i = 0; i < DT_NDOF; i++) {
        const double k = m.K[i][i] + m.kbar * m.L[i] * m.L[i];
        const double w2 = k / m.m[i];
        if (!isfinite(w2)) {
            ihi = i;
            hi = INFINITY;
            break;
        }
        if (!(w2 > 0)) continue; /* a free DOF: no frequency of its own */
        if (w2 < lo) lo = w2, ilo = i;
        if (w2 > hi) hi = w2, ihi = i;
    }
    if (ihi < 0 || (isfinite(hi) && hi <= DT_MODAL_SPREAD_MAX * DT_MODAL_SPREAD_MAX * lo)) return 0;
    if (issue) {
        char msg[300];
        if (!isfinite(hi))
            snprintf(msg, sizeof msg,
                     "%.3g against the stiffness on it overflows its natural "
                     "frequency",
                     m.m[ihi]);
        else
            snprintf(msg, sizeof msg,
                     "%.3g gives a natural frequency of %.3g Hz, %.2g times that of %s "
                     "(%.3g Hz): ill-conditioned past %.0e",
                     m.m[ihi], sqrt(hi) / (2 * M_PI), sqrt(hi / lo), dof_param[ilo],
                     sqrt(lo) / (2 * M_PI), DT_MODAL_SPREAD_MAX);
        issue(dof_param[ihi], msg, ctx);
    }
    return 1;
}

int dt_model_check_memo(const dt_params *p, dt_check_memo *memo, dt_issue_fn issue, void *ctx) {
    int bad = dt_params_check_memo(p, memo, issue, ctx);
    if (!bad) bad += conditioning(p, issue, ctx);
    return bad;
}

int dt_model_check(const dt_params *p, dt_issue_fn issue, void *ctx) {
    return dt_model_check_memo(p, NULL, issue, ctx);
}
