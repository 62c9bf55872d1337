/* The drivetrain model of MODEL.md: assembly of M, K, L, C, the mesh stiffness with local
 * damage, the profile error, the friction laws, the static initial state and y' = f(t, y).
 * The right-hand side takes the mesh stiffness as an argument so that an integrator can
 * freeze it on each smooth piece between the jumps of k(t). */
#include "dt_model.h"
#include "dt_internal.h"
#include <math.h>
#include <string.h>

/* Breakpoint rounding margin, in mesh periods: times within it of a jump count as after it. */
#define BREAK_EPS 1e-9

void dt_model_init(dt_model *m, const dt_params *p) {
    memset(m, 0, sizeof *m);
    m->p = *p;
    const double a = p->gear.pressure_angle_deg * M_PI / 180;
    m->Rb12 = dt_base_radius12(p);
    m->Rb21 = dt_base_radius21(p);
    m->kbar = dt_mean_mesh_stiffness(p);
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

    const double mass[DT_NDOF] = {p->masses.mb1,   p->masses.mb1,   p->masses.mb2,
                                  p->masses.mb2,   p->masses.mb3,   p->masses.mb3,
                                  p->inertias.I1,  p->inertias.I2,  p->inertias.I3,
                                  p->inertias.I4,  p->inertias.I12, p->inertias.I21,
                                  p->inertias.Id};
    memcpy(m->m, mass, sizeof mass);

    const double kb[6] = {p->bearings.kx1, p->bearings.ky1, p->bearings.kx2,
                          p->bearings.ky2, p->bearings.kx3, p->bearings.ky3};
    for (int i = 0; i < 6; i++) m->K[i][i] = kb[i];
    struct { int i, j; double k; } springs[] = {{DT_TH1, DT_TH2, p->shafts.k12},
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
    const double L[DT_NDOF] = {0, 0, sin(a), cos(a), -sin(a), -cos(a), 0, 0, 0, 0,
                               m->Rb12, m->Rb21, 0};
    memcpy(m->L, L, sizeof L);
    for (int i = 0; i < DT_NDOF; i++)
        for (int j = 0; j < DT_NDOF; j++)
            m->C[i][j] = p->damping.eta * (m->K[i][j] + m->kbar * L[i] * L[j]) +
                         (i == j ? p->damping.lambda * mass[i] : 0);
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

/* sin(i w) and cos(i w), i = 1..n, by the Chebyshev recurrence from one sin and one cos. */
static void harmonics(double w, int n, double *sum_sin, double *sum_icos) {
    const double s1 = sin(w), c1 = cos(w);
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

double dt_model_friction(const dt_model *m, double v) {
    const dt_params *p = &m->p;
    return m->PAR * (p->clutch.mu_d + (p->clutch.mu_s - p->clutch.mu_d) *
                                          exp(-p->clutch.epsilon * fabs(v))) *
           tanh(p->clutch.sigma * v);
}

double dt_model_friction_slope(const dt_model *m, double v) {
    const dt_params *p = &m->p;
    const double ex = exp(-p->clutch.epsilon * fabs(v));
    const double th = tanh(p->clutch.sigma * v);
    const double g = p->clutch.mu_d + (p->clutch.mu_s - p->clutch.mu_d) * ex;
    const double dg = -(p->clutch.mu_s - p->clutch.mu_d) * p->clutch.epsilon * ex *
                      (v >= 0 ? 1.0 : -1.0);
    return m->PAR * (dg * th + g * p->clutch.sigma * (1 - th * th));
}

void dt_model_forces(const dt_model *m, double t, const double *qd, double F[DT_NDOF]) {
    const double d2 = qd[DT_TH2] - qd[DT_TH3], d3 = qd[DT_TH1] - qd[DT_TH3];
    const double tf2 = dt_model_friction(m, d2), tf3 = dt_model_friction(m, d3);
    const double vl = m->p.clutch.v_lat;
    const double ftx = -m->lat_force * tanh((qd[DT_X1] - qd[DT_X2]) / vl);
    const double fty = -m->lat_force * tanh((qd[DT_Y1] - qd[DT_Y2]) / vl);
    memset(F, 0, DT_NDOF * sizeof F[0]);
    F[DT_X1] = ftx;
    F[DT_Y1] = fty;
    F[DT_X2] = -ftx;
    F[DT_Y2] = -fty;
    F[DT_TH1] = dt_model_engine_torque(m, t) - tf3;
    F[DT_TH2] = -tf2;
    F[DT_TH3] = tf2 + tf3;
    F[DT_THD] = m->Td + m->Cbr;
}

/* out = K x for the sparse constant stiffness (bearings diagonal + four torsional springs). */
void dt_model_apply_K(const dt_model *m, const double *x, double *out) {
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

static double dot13(const double *a, const double *b) {
    double s = 0;
    for (int i = 0; i < DT_NDOF; i++) s += a[i] * b[i];
    return s;
}

void dt_model_rhs_k(const dt_model *m, double t, const double *y, double *dy, double k) {
    const double *q = y, *v = y + DT_NDOF;
    double F[DT_NDOF], Kq[DT_NDOF], Kv[DT_NDOF];
    dt_model_forces(m, t, v, F);
    dt_model_apply_K(m, q, Kq);
    dt_model_apply_K(m, v, Kv);
    const double fm = k * (dot13(m->L, q) - dt_model_profile_error(m, t));
    const double lv = m->p.damping.eta * m->kbar * dot13(m->L, v);
    const double lam = m->p.damping.lambda, eta = m->p.damping.eta;
    for (int i = 0; i < DT_NDOF; i++) {
        const double cv = lam * m->m[i] * v[i] + eta * Kv[i] + lv * m->L[i];
        dy[i] = v[i];
        dy[DT_NDOF + i] = (F[i] - cv - Kq[i] - fm * m->L[i]) / m->m[i];
    }
}

void dt_model_rhs(const dt_model *m, double t, const double *y, double *dy) {
    dt_model_rhs_k(m, t, y, dy, dt_model_mesh_stiffness(m, t));
}

void dt_model_initial_state(const dt_model *m, double y[DT_NSTATE]) {
    const dt_params *p = &m->p;
    const double a = p->gear.pressure_angle_deg * M_PI / 180, sa = sin(a), ca = cos(a);
    const double Tp = p->engine.Tp;
    const double Fm = Tp / m->Rb12;          /* mean mesh force */
    const double delta = Fm / m->kbar;       /* mean tooth deflection */
    memset(y, 0, DT_NSTATE * sizeof y[0]);
    /* bearings carry the mesh force components: K_b q_b = -Fm L_b */
    y[DT_X2] = -Fm * sa / p->bearings.kx2;
    y[DT_Y2] = -Fm * ca / p->bearings.ky2;
    y[DT_X3] = Fm * sa / p->bearings.kx3;
    y[DT_Y3] = Fm * ca / p->bearings.ky3;
    double lb = 0;
    for (int i = 0; i < 6; i++) lb += m->L[i] * y[i];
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
