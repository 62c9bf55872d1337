/* The model against closed forms: MODEL.md's derived values, the mesh stiffness of Fig. 4/6,
 * the static initial state (an equilibrium), validation, the modes of section 7, and the
 * structured stage factorisation against a dense solve of the same matrix; the fast exp of the
 * friction laws against libm's, and the clock's Te(t), e(t) and rates against the closed forms. */
#include "dt_fastexp.h"
#include "dt_internal.h"
#include "dt_modal.h"
#include "dt_model.h"
#include "dt_sim.h"
#include "test.h"
#include <math.h>
#include <string.h>

typedef struct {
    int n;
    char paths[16][64];
} issues;
static void collect(const char *path, const char *msg, void *ctx) {
    issues *is = ctx;
    (void)msg;
    if (is->n < 16) snprintf(is->paths[is->n], 64, "%s", path);
    is->n++;
}
static int has(const issues *is, const char *path) {
    for (int i = 0; i < is->n && i < 16; i++)
        if (!strcmp(is->paths[i], path)) return 1;
    return 0;
}

/* S = M + g Ct + g^2 (K + k L^T L), written out densely from MODEL.md: Ct = C plus the
 * friction slopes (lateral x1-x2, y1-y2; clutch theta2-theta3, theta1-theta3) at v. */
static void dense_stage(const dt_model *m, double g, double k, const double *v,
                        double S[DT_NDOF][DT_NDOF]) {
    double Ct[DT_NDOF][DT_NDOF];
    memcpy(Ct, m->C, sizeof Ct);
    const double vl = m->p.clutch.v_lat;
    const double pairs[4][3] = {
        {DT_X1, DT_X2, m->lat_force / vl / pow(cosh((v[DT_X1] - v[DT_X2]) / vl), 2)},
        {DT_Y1, DT_Y2, m->lat_force / vl / pow(cosh((v[DT_Y1] - v[DT_Y2]) / vl), 2)},
        {DT_TH2, DT_TH3, dt_model_friction_slope(m, v[DT_TH2] - v[DT_TH3])},
        {DT_TH1, DT_TH3, dt_model_friction_slope(m, v[DT_TH1] - v[DT_TH3])}};
    for (int q = 0; q < 4; q++) {
        const int i = (int)pairs[q][0], j = (int)pairs[q][1];
        Ct[i][i] += pairs[q][2], Ct[j][j] += pairs[q][2];
        Ct[i][j] -= pairs[q][2], Ct[j][i] -= pairs[q][2];
    }
    for (int i = 0; i < DT_NDOF; i++)
        for (int j = 0; j < DT_NDOF; j++)
            S[i][j] = (i == j ? m->m[i] : 0) + g * Ct[i][j] +
                      g * g * (m->K[i][j] + k * m->L[i] * m->L[j]);
}

/* Gaussian elimination with partial pivoting: x = A^-1 b (A destroyed). */
static void dense_solve(double A[DT_NDOF][DT_NDOF], double *b, double *x) {
    for (int c = 0; c < DT_NDOF; c++) {
        int p = c;
        for (int r = c + 1; r < DT_NDOF; r++)
            if (fabs(A[r][c]) > fabs(A[p][c])) p = r;
        for (int j = 0; j < DT_NDOF; j++) {
            double t = A[c][j];
            A[c][j] = A[p][j], A[p][j] = t;
        }
        double t = b[c];
        b[c] = b[p], b[p] = t;
        for (int r = c + 1; r < DT_NDOF; r++) {
            const double l = A[r][c] / A[c][c];
            for (int j = c; j < DT_NDOF; j++)
                A[r][j] -= l * A[c][j];
            b[r] -= l * b[c];
        }
    }
    for (int c = DT_NDOF - 1; c >= 0; c--) {
        double s = b[c];
        for (int j = c + 1; j < DT_NDOF; j++)
            s -= A[c][j] * x[j];
        x[c] = s / A[c][c];
    }
}

/* 1 when the dense Cholesky of A succeeds (A symmetric positive definite). A destroyed. */
static int cholesky_ok(double A[DT_NDOF][DT_NDOF]) {
    for (int j = 0; j < DT_NDOF; j++) {
        double d = A[j][j];
        for (int k = 0; k < j; k++)
            d -= A[j][k] * A[j][k];
        if (!(d > 0)) return 0;
        d = sqrt(d);
        A[j][j] = d;
        for (int i = j + 1; i < DT_NDOF; i++) {
            double s = A[i][j];
            for (int k = 0; k < j; k++)
                s -= A[i][k] * A[j][k];
            A[i][j] = s / d;
        }
    }
    return 1;
}

/* The structured stage factorisation solves what the dense S solves, for step weights from
 * the stiffest to beyond the largest step, both mesh stiffnesses, sticking and sliding
 * clutch faces and lateral slips; and refuses a matrix that is not positive definite. */
static void stage_matrix(void) {
    dt_params p;
    dt_params_scenario(&p, DT_BOTH);
    dt_model m;
    dt_model_init(&m, &p);
    const double gs[] = {1e-9, 1e-7, 1e-6, 1e-5, 2.5e-5};
    const double vs[3][4] = {{0, 0, 0, 0}, {1e-3, -2e-4, 0.004, 0.009}, {0.3, -0.02, 2, -1.5}};
    unsigned seed = 12345;
    double worst = 0;
    for (int gi = 0; gi < 5; gi++)
        for (int vi = 0; vi < 3; vi++)
            for (int ki = 1; ki <= 2; ki++) {
                double v[DT_NDOF] = {0}, r[DT_NDOF], x[DT_NDOF], xd[DT_NDOF], S[DT_NDOF][DT_NDOF];
                v[DT_X1] = vs[vi][0], v[DT_Y1] = vs[vi][1];
                v[DT_TH1] = m.vstar + vs[vi][2], v[DT_TH2] = m.vstar + vs[vi][3];
                for (int i = 0; i < DT_NDOF; i++) {
                    seed = seed * 1103515245u + 12345u;
                    r[i] = (double)(seed >> 8) / (double)(1u << 24) - 0.5;
                }
                dt_stage_lu f;
                const double k = ki * p.gear.ks;
                CHECK_EQ_INT(dt_model_stage_factor(&m, gs[gi], k, v, &f), 0);
                dt_model_stage_solve(&f, r, x);
                dense_stage(&m, gs[gi], k, v, S);
                double rb[DT_NDOF], num = 0, den = 0;
                memcpy(rb, r, sizeof rb);
                dense_solve(S, rb, xd);
                for (int i = 0; i < DT_NDOF; i++)
                    num += (x[i] - xd[i]) * (x[i] - xd[i]), den += xd[i] * xd[i];
                worst = fmax(worst, sqrt(num / den));
            }
    CHECK_MSG(worst < 1e-10, "structured vs dense solve: relative difference %.3g", worst);
    /* sliding both faces fast: the friction slope is negative (mu falls with slip); on a
     * large enough step S is no longer positive definite and the factorisation says so */
    double v[DT_NDOF] = {0};
    v[DT_TH1] = 0.5, v[DT_TH2] = -0.5;
    dt_stage_lu f;
    double S[DT_NDOF][DT_NDOF];
    CHECK_EQ_INT(dt_model_stage_factor(&m, 1e-7, p.gear.ks, v, &f), 0);
    dense_stage(&m, 1e-7, p.gear.ks, v, S);
    CHECK(cholesky_ok(S));
    CHECK_EQ_INT(dt_model_stage_factor(&m, 1e-3, p.gear.ks, v, &f), -1);
    dense_stage(&m, 1e-3, p.gear.ks, v, S);
    CHECK(!cholesky_ok(S));
}

/* dt_exp_nonpos within 2 ulps of libm's exp over [-700, 0] (a million points, dense near 0
 * where the friction laws live), exact at 0, NaN kept, and the clamp below -700. */
static void fast_exp(void) {
    uint64_t st = 0x9e3779b97f4a7c15ull;
    double worst = 0, at = 0;
    for (int i = 0; i < 1000000; i++) {
        st ^= st << 13, st ^= st >> 7, st ^= st << 17;
        const double u = (double)(st >> 11) / 9007199254740992.0;
        const double x = i % 2 ? -700 * u * u : -40 * u;
        const double a = dt_exp_nonpos(x), b = exp(x);
        const double ulps = fabs(a - b) / (nextafter(b, INFINITY) - b);
        if (ulps > worst) worst = ulps, at = x;
    }
    CHECK_MSG(worst <= 2, "dt_exp_nonpos is %.2f ulps off exp at x = %.17g", worst, at);
    CHECK(dt_exp_nonpos(0) == 1 && dt_exp_nonpos(-0.0) == 1);
    CHECK(dt_exp_nonpos(-1e-300) == 1);
    CHECK(isnan(dt_exp_nonpos(NAN)));
    CHECK(dt_exp_nonpos(-800) > 0 && dt_exp_nonpos(-800) == dt_exp_nonpos(-700));
}

/* dt_model_time_terms (rotated phasors) against dt_model_engine_torque / profile_error and
 * the derivatives of the closed forms, at times near and far from each other and backwards. */
static void time_terms(void) {
    dt_params p;
    dt_params_default(&p);
    dt_params_scenario(&p, DT_PROFILE);
    p.engine.phase = 0.3;
    dt_model m;
    dt_model_init(&m, &p);
    dt_model_clock c;
    dt_model_clock_init(&m, &c);
    double worst_te = 0, worst_e = 0, worst_rate = 0, t = 0;
    uint64_t st = 12345;
    for (int i = 0; i < 200000; i++) {
        st ^= st << 13, st ^= st >> 7, st ^= st << 17;
        const double u = (double)(st >> 11) / 9007199254740992.0;
        t = i % 97 == 0 ? 1.5 * u : t + (u - 0.3) * 4e-5; /* mostly small steps, some jumps */
        if (t < 0) t = -t;
        double te, e, te_rate, e_rate;
        dt_model_time_terms(&m, &c, t, &te, &e, &te_rate, &e_rate);
        const double te_ref = dt_model_engine_torque(&m, t), e_ref = dt_model_profile_error(&m, t);
        const double a = m.we_fire * t + p.engine.phase;
        const double te_rate_ref = -p.engine.Tpm * m.we_fire * sin(a);
        worst_te = fmax(worst_te, fabs(te - te_ref) / p.engine.Tpm);
        worst_e = fmax(worst_e, fabs(e - e_ref) / p.defects.profile.e12);
        worst_rate = fmax(worst_rate, fabs(te_rate - te_rate_ref) / (p.engine.Tpm * m.we_fire));
        worst_rate = fmax(worst_rate, fabs(e_rate - dt_model_profile_error_rate(&m, t)) /
                                          (p.defects.profile.e12 * 2 * M_PI * m.fm * 10));
    }
    /* both sides carry the rounding of the angle w t itself (an ulp of 2 pi fm t ~ 3770 rad
     * at t = 1.5 s is 4.5e-13 rad), harmonic i of e times i: 1e-11 is a few of those */
    CHECK_MSG(worst_te < 1e-11, "Te off by %.3g of its amplitude", worst_te);
    CHECK_MSG(worst_e < 1e-11, "e off by %.3g of e12", worst_e);
    CHECK_MSG(worst_rate < 1e-11, "a rate off by %.3g of its scale", worst_rate);
}

int main(void) {
    fast_exp();
    time_terms();
    stage_matrix();
    dt_params p;
    dt_params_default(&p);
    CHECK_EQ_INT(dt_params_check(&p, NULL, NULL), 0);
    /* closed forms of the issue */
    CHECK_REL(dt_base_radius12(&p), 0.056382, 1e-5);
    CHECK_REL(dt_base_radius21(&p), 0.084572, 1e-5);
    CHECK_REL(dt_mean_mesh_stiffness(&p), 4.25e8, 1e-12);
    CHECK_REL(dt_brake_torque(&p), 95.504, 1e-5);
    CHECK_REL(dt_load_torque(&p), 354.496, 2e-6);
    CHECK_REL(dt_steady_slip(&p), 0.006966, 1e-4);
    CHECK_REL(2 * dt_clutch_torque(&p, dt_steady_slip(&p)), p.engine.Tp, 1e-9);
    dt_kinematics k;
    dt_kinematics_of(&p, &k);
    CHECK_REL(k.fp, 40.0 / 3, 1e-12);
    CHECK_REL(k.fm, 400, 1e-12);
    CHECK_REL(k.fe, 80.0 / 3, 1e-12);
    CHECK_REL(k.fw, 80.0 / 9, 1e-12);
    /* friction opposes slip and is odd */
    CHECK(dt_clutch_torque(&p, 0.1) > 0 &&
          dt_clutch_torque(&p, -0.1) == -dt_clutch_torque(&p, 0.1));

    /* mesh stiffness, healthy: 2ks for (ec-1) of each period, ks after; mean = kbar */
    dt_model m;
    dt_model_init(&m, &p);
    const double Tm = 1.0 / 400, ks = p.gear.ks;
    CHECK_REL(dt_model_mesh_stiffness(&m, 0.1 * Tm), 2 * ks, 1e-15);
    CHECK_REL(dt_model_mesh_stiffness(&m, 0.69 * Tm), 2 * ks, 1e-15);
    CHECK_REL(dt_model_mesh_stiffness(&m, 0.71 * Tm), ks, 1e-15);
    CHECK_REL(dt_model_mesh_stiffness(&m, 7 * Tm), 2 * ks, 1e-15); /* right-continuous */
    double sum = 0;
    const int N = 300000; /* 100 periods, midpoint rule: exact up to the jump cells */
    for (int i = 0; i < N; i++)
        sum += dt_model_mesh_stiffness(&m, (i + 0.5) * 100 * Tm / N);
    CHECK_REL(sum / N, dt_mean_mesh_stiffness(&p), 1e-4);
    /* breakpoints: 2 per period, strictly increasing, and k is constant between them */
    double t = 0;
    int jumps = 0, constant = 1;
    while ((t = dt_model_next_break(&m, t)) < 100 * Tm) {
        double tn = dt_model_next_break(&m, t);
        double k1 = dt_model_mesh_stiffness(&m, t + 1e-3 * (tn - t));
        double k2 = dt_model_mesh_stiffness(&m, tn - 1e-3 * (tn - t));
        if (k1 != k2) constant = 0;
        jumps++;
    }
    CHECK_EQ_INT(jumps, 200 - 1);
    CHECK(constant);

    /* local damage on tooth 3: k loses depth*ks during width*ec*Tm from (n*Z12 + 3)*Tm */
    dt_params pl;
    dt_params_scenario(&pl, DT_LOCAL);
    pl.defects.local.tooth = 3;
    pl.defects.local.width = 0.5;
    dt_model_init(&m, &pl);
    const double t_in = (30 + 3) * Tm, win = 0.5 * 1.7 * Tm, dk = 0.3 * ks;
    CHECK_REL(dt_model_mesh_stiffness(&m, t_in + 0.1 * Tm), 2 * ks - dk, 1e-15);
    CHECK_REL(dt_model_mesh_stiffness(&m, t_in + 0.8 * Tm), ks - dk, 1e-15);
    CHECK_REL(dt_model_mesh_stiffness(&m, t_in + 0.9 * Tm), ks, 1e-15); /* window over */
    CHECK_REL(dt_model_mesh_stiffness(&m, t_in - 0.1 * Tm), ks, 1e-15);
    CHECK_REL(dt_model_next_break(&m, t_in + 0.1 * Tm), t_in + 0.7 * Tm, 1e-12);
    CHECK_REL(dt_model_next_break(&m, t_in + 0.75 * Tm), t_in + win, 1e-12);
    CHECK_REL(dt_model_mesh_stiffness(&m, t_in + 30 * Tm + 0.2 * Tm), 2 * ks - dk, 1e-15);
    /* one pinion turn holds Z12 healthy periods and one damage window */
    double mean_turn = 0;
    for (int i = 0; i < N; i++)
        mean_turn += dt_model_mesh_stiffness(&m, (i + 0.5) * 30 * Tm / N);
    CHECK_REL(mean_turn / N, 1.7 * ks - dk * win / (30 * Tm), 1e-4);

    /* profile error, eq. 4.2: e = e12 (1 + sum sin(2 pi i fm t)) */
    dt_params pp;
    dt_params_scenario(&pp, DT_PROFILE);
    dt_model_init(&m, &pp);
    const double tt = 0.0123;
    double want = 1;
    for (int i = 1; i <= 3; i++)
        want += sin(2 * M_PI * i * 400 * tt);
    CHECK_REL(dt_model_profile_error(&m, tt), 50e-6 * want, 1e-12);
    const double de =
        (dt_model_profile_error(&m, tt + 1e-8) - dt_model_profile_error(&m, tt - 1e-8)) / 2e-8;
    CHECK_REL(dt_model_profile_error_rate(&m, tt), de, 1e-6);

    /* the static state is an equilibrium: with k = kbar, no firing harmonic and no defects,
     * every acceleration vanishes (up to the tiny damping of the micro-slip drift) */
    dt_params ps;
    dt_params_default(&ps);
    ps.engine.Tpm = 0;
    ps.gear.contact_ratio = 1.0; /* k = ks always */
    ps.gear.ks = 4.25e8;         /* = the default kbar */
    dt_model_init(&m, &ps);
    double y[DT_NSTATE], dy[DT_NSTATE];
    dt_model_initial_state(&m, y);
    dt_model_rhs(&m, 0, y, dy);
    for (int i = 0; i < DT_NDOF; i++) {
        /* residual torque allowed: damping of the drift, lambda*I*v* + eta*k12 terms */
        const double allow = (ps.damping.lambda * m.m[i] * m.vstar + 1e-6) / m.m[i];
        CHECK_MSG(fabs(dy[DT_NDOF + i]) <= allow, "dof %d: acceleration %.3g", i, dy[DT_NDOF + i]);
    }
    CHECK_REL(y[DT_NDOF + DT_TH1], 0.006966, 1e-4);

    /* validation names every bad path */
    issues is = {0};
    dt_params bad;
    dt_params_scenario(&bad, DT_LOCAL);
    bad.masses.mb1 = -1;
    bad.gear.contact_ratio = 2.0;
    bad.clutch.mu_s = NAN;
    bad.gear.Z21 = 44.5;
    CHECK_EQ_INT(dt_params_check(&bad, collect, &is), 4);
    CHECK(has(&is, "masses.mb1") && has(&is, "gear.contact_ratio") && has(&is, "clutch.mu_s") &&
          has(&is, "gear.Z21"));
    memset(&is, 0, sizeof is);
    dt_params_scenario(&bad, DT_LOCAL);
    bad.defects.local.tooth = 30;
    CHECK_EQ_INT(dt_params_check(&bad, collect, &is), 1);
    CHECK(has(&is, "defects.local.tooth"));
    memset(&is, 0, sizeof is);
    dt_params_scenario(&bad, DT_HEALTHY);
    bad.clutch.P = 1e4; /* cannot hold Tp */
    CHECK_EQ_INT(dt_params_check(&bad, collect, &is), 1);
    CHECK(has(&is, "engine.Tp"));
    dt_job job;
    dt_job_default(&job);
    job.output.discard = 2;
    job.solver.rtol = 0;
    memset(&is, 0, sizeof is);
    CHECK_EQ_INT(dt_job_check(&job, collect, &is), 2);
    CHECK(has(&is, "output.discard") && has(&is, "solver.rtol"));
    /* The clutch check with its shortcuts and memo answers as the whole scan written out
     * here (MODEL.md: the clutch holds 2 P A R sup g; the scan of params.c, 3001 slips):
     * just below and just above the cap, for more clutch laws than the memo has slots. */
    dt_check_memo memo = {0};
    int same = 1;
    for (int c = 0; c < 300; c++) {
        dt_params q;
        dt_params_scenario(&q, DT_HEALTHY);
        q.clutch.epsilon = 0.5 + 0.01 * c;
        q.clutch.mu_s = 0.2 + 0.001 * (c % 17);
        double sup = 0;
        for (int i = 0; i <= 3000; i++) {
            double v = 1e-3 / q.clutch.sigma * pow(1.005, i);
            double g =
                (q.clutch.mu_d + (q.clutch.mu_s - q.clutch.mu_d) * exp(-q.clutch.epsilon * v)) *
                tanh(q.clutch.sigma * v);
            if (g > sup) sup = g;
        }
        if (sup < q.clutch.mu_d) sup = q.clutch.mu_d;
        const double cap = 2 * q.clutch.P * q.clutch.A * q.clutch.R * sup;
        const double tp[4] = {cap * (1 - 1e-12), cap * (1 + 1e-12), 0.9 * cap, 610 + c};
        for (int w = 0; w < 4; w++) {
            q.engine.Tp = tp[w];
            const int slips = q.engine.Tp >= cap;
            same &= dt_params_check_memo(&q, &memo, NULL, NULL) == slips;
            same &= dt_params_check(&q, NULL, NULL) == slips;
        }
    }
    CHECK(same);
    /* One value alone: its range, not the rules that tie it to other fields. */
    char vmsg[200];
    CHECK(dt_param_value_check(dt_param_find("gear.Z12"), 7, vmsg, sizeof vmsg) == 1);
    CHECK(dt_param_value_check(dt_param_find("gear.Z12"), 20.5, vmsg, sizeof vmsg) == 1);
    CHECK(dt_param_value_check(dt_param_find("defects.local.tooth"), 150, vmsg, sizeof vmsg) == 0);
    CHECK(dt_param_value_check(dt_param_find("load.Td"), NAN, vmsg, sizeof vmsg) == 0);
    memset(&is, 0, sizeof is);
    CHECK_EQ_INT(dt_job_value_check("output.duration", 0, collect, &is), 1);
    CHECK(has(&is, "output.duration"));
    CHECK_EQ_INT(dt_job_value_check("output.discard", 50, NULL, NULL), 0); /* > duration: later */
    CHECK_EQ_INT(dt_job_value_check("output.noise.seed", 1.5, NULL, NULL), 1);
    CHECK_EQ_INT(dt_job_value_check("params.engine.speed_rpm", -5, NULL, NULL), 1);

    /* modes of MODEL.md section 7 within 0.5 % */
    dt_mode modes[26];
    size_t no, nr;
    char err[128];
    CHECK(dt_modal(&p, modes, &no, &nr, err, sizeof err) == DT_OK);
    const double expect[] = {219, 503, 546, 866, 1179, 1202, 4474, 8457};
    CHECK_EQ_INT(no, 8);
    for (size_t i = 0; i < 8 && i < no; i++)
        CHECK_REL(modes[i].freq_hz, expect[i], 5e-3);
    for (size_t i = 1; i < 6 && i < no; i++) /* 1-4 % damping on the 200-1200 Hz modes */
        CHECK_MSG(modes[i].damping_ratio > 0.01 && modes[i].damping_ratio < 0.04, "zeta %.4f",
                  modes[i].damping_ratio);
    /* the stiff real eigenvalues of section 8 */
    CHECK_REL(-modes[no + nr - 1].re, 5.7e7, 0.02);
    CHECK_REL(dt_modal_spectral_radius(&p), 5.7e7, 0.02);
    return test_summary("test_model");
}
