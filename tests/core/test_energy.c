/* Energy balance over a run, from the recorded states alone:
 *   E(T) - E(0) = engine work + load/brake work + profile-error work
 *                 - clutch, lateral-friction and viscous dissipation
 *                 + the energy each jump of k(t) adds or removes, 1/2 dk (Lq - e)^2,
 * with E = 1/2 v'Mv + 1/2 q'Kq + 1/2 k (Lq - e)^2. The powers are integrated by the
 * trapezoid rule on a 1 MHz record whose grid holds every jump time (Tm = 2500 samples,
 * (ec-1)Tm = 1750, ec Tm = 4250), each interval with its own k. The quadrature error is
 * O((w dt)^2/12) relative: 2.4e-4 for the fastest mode (8.5 kHz), which holds almost none
 * of the energy, and ~2e-6 for the 400-1200 Hz content that carries it; with the solver at
 * 1e-8 the balance must close to 1e-4 of the gross energy flow (measured: ~1e-6). Every
 * term, the jumps included, must weigh over 100x the residual, so none can be dropped.
 * The record is point-sampled (output.anti_alias 0): the balance holds for the states. */
#include "dt_internal.h"
#include "dt_model.h"
#include "dt_sim.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>

typedef struct {
    double engine, load, profile, clutch, lateral, viscous, jumps, dE;
} budget;

static double stored(const dt_model *m, const double *q, const double *v, double k, double e) {
    double Kq[DT_NDOF], E = 0, lq = 0;
    dt_model_apply_K(m, q, Kq);
    for (int i = 0; i < DT_NDOF; i++) {
        E += 0.5 * m->m[i] * v[i] * v[i] + 0.5 * q[i] * Kq[i];
        lq += m->L[i] * q[i];
    }
    return E + 0.5 * k * (lq - e) * (lq - e);
}

/* The powers at one sample, with the interval's k for the profile-error term. */
static void powers(const dt_model *m, double t, const double *q, const double *v, double k,
                   double P[6]) {
    double F[DT_NDOF], lq = 0, cv = 0;
    dt_model_forces(m, t, v, F);
    for (int i = 0; i < DT_NDOF; i++)
        lq += m->L[i] * q[i];
    for (int i = 0; i < DT_NDOF; i++)
        for (int j = 0; j < DT_NDOF; j++)
            cv += v[i] * m->C[i][j] * v[j];
    const double d2 = v[DT_TH2] - v[DT_TH3], d3 = v[DT_TH1] - v[DT_TH3];
    P[0] = dt_model_engine_torque(m, t) * v[DT_TH1];
    P[1] = F[DT_THD] * v[DT_THD];
    P[2] = -k * (lq - dt_model_profile_error(m, t)) * dt_model_profile_error_rate(m, t);
    P[3] = dt_model_friction(m, d2) * d2 + dt_model_friction(m, d3) * d3;
    P[4] = -(F[DT_X1] * (v[DT_X1] - v[DT_X2]) + F[DT_Y1] * (v[DT_Y1] - v[DT_Y2]));
    P[5] = cv;
}

static void balance(dt_scenario sc) {
    dt_job job;
    dt_job_default(&job);
    dt_params_scenario(&job.params, sc);
    job.output.duration = 0.03;
    job.output.discard = 0;
    job.output.sample_rate = 1e6;
    job.output.anti_alias = 0; /* the states themselves, sampled (not band-limited) */
    job.solver.rtol = job.solver.atol = 1e-8;
    dt_result *r;
    char err[256];
    if (dt_simulate(&job, NULL, &r, err, sizeof err)) {
        CHECK_MSG(0, "%s", err);
        return;
    }
    dt_model m;
    dt_model_init(&m, &job.params);
    const size_t n = r->n;
    double q[2][DT_NDOF], v[2][DT_NDOF];
    budget b = {0};
    double P0[6], P1[6], k_prev = 0;
    for (size_t i = 0; i + 1 < n; i++) {
        const double t0 = r->t0 + (double)i / r->fs, t1 = r->t0 + (double)(i + 1) / r->fs;
        for (int c = 0; c < 2; c++)
            for (int j = 0; j < DT_NDOF; j++) {
                q[c][j] = dt_result_signal(r, DT_SIG_DOF + j)[i + (size_t)c];
                v[c][j] = dt_result_signal(r, DT_SIG_VEL + j)[i + (size_t)c];
            }
        const double k = dt_model_mesh_stiffness(&m, 0.5 * (t0 + t1));
        if (i == 0)
            b.dE -= stored(&m, q[0], v[0], k, dt_model_profile_error(&m, t0));
        else if (k != k_prev) {
            const double defl = dt_result_signal(r, DT_SIG_MESH_DEFLECTION)[i];
            b.jumps += 0.5 * (k - k_prev) * defl * defl;
        }
        if (i + 2 == n) b.dE += stored(&m, q[1], v[1], k, dt_model_profile_error(&m, t1));
        powers(&m, t0, q[0], v[0], k, P0);
        powers(&m, t1, q[1], v[1], k, P1);
        double *acc[6] = {&b.engine, &b.load, &b.profile, &b.clutch, &b.lateral, &b.viscous};
        for (int j = 0; j < 6; j++)
            *acc[j] += 0.5 * (t1 - t0) * (P0[j] + P1[j]);
        k_prev = k;
    }
    const double residual =
        b.dE - (b.engine + b.load + b.profile - b.clutch - b.lateral - b.viscous + b.jumps);
    const double gross = fabs(b.engine) + fabs(b.load) + fabs(b.profile) + b.clutch + b.lateral +
                         b.viscous + fabs(b.jumps) + fabs(b.dE);
    printf("%-8s engine %.5g load %.5g profile %.5g clutch %.5g lateral %.5g viscous %.5g "
           "jumps %.5g dE %.5g -> residual %.3g of %.5g J\n",
           dt_scenario_name(sc), b.engine, b.load, b.profile, b.clutch, b.lateral, b.viscous,
           b.jumps, b.dE, residual, gross);
    CHECK_MSG(fabs(residual) <= 1e-4 * gross, "%s: energy residual %.3g J of %.3g J",
              dt_scenario_name(sc), residual, gross);
    CHECK(b.clutch > 0 && b.viscous > 0 && b.lateral >= 0);
    CHECK_MSG(fabs(b.jumps) > 100 * fabs(residual), "%s: jump energy %.3g J is not resolved",
              dt_scenario_name(sc), b.jumps);
    dt_result_free(r);
}

int main(void) {
    for (int s = 0; s < DT_NSCENARIOS; s++)
        balance((dt_scenario)s);
    return test_summary("test_energy");
}
