/* Valid stiff jobs must succeed (issue 15): the profile scenario at 10 000 rpm with the
 * clutch law at its sharpest (sigma = 1e5, the top of its range), duration 0.6 s, discard
 * 0.5 s, once failed with "linear setup failed" (S = M + gC + g^2 K not positive definite on
 * a too large step, where the friction slope is negative); and a sweep of clutch.sigma up to
 * the top of its range at 10 000 rpm (shorter runs). Each must finish with every sample
 * finite. */
#include "dt_sim.h"
#include "test.h"
#include <math.h>

static void run(double sigma, double duration, double discard) {
    dt_job job;
    dt_job_default(&job);
    dt_params_scenario(&job.params, DT_PROFILE);
    job.params.engine.speed_rpm = 10000;
    job.params.clutch.sigma = sigma;
    job.output.duration = duration;
    job.output.discard = discard;
    CHECK(dt_job_check(&job, NULL, NULL) == 0);
    dt_result *r = NULL;
    char err[512];
    int rc = dt_simulate(&job, NULL, &r, err, sizeof err);
    CHECK_MSG(rc == DT_OK, "sigma %g: %s", sigma, err);
    if (rc) return;
    size_t bad = 0;
    for (size_t i = 0; i < (size_t)DT_NSIGNALS * r->n; i++)
        bad += isfinite(r->data[i]) ? 0u : 1u;
    CHECK_MSG(bad == 0, "sigma %g: %zu non-finite samples", sigma, bad);
    printf("sigma %-6g %.2f s: %ld steps, %ld rejected, %.2f s wall\n", sigma, duration,
           r->stats.steps, r->stats.rejected, r->stats.wall_seconds);
    dt_result_free(r);
}

/* A job whose end time falls on a mesh-stiffness jump (local scenario, 1000 rpm, 0.3 s: a
 * whole number of mesh periods) once failed with "step size collapsed" at its very end. */
static void end_on_a_jump(void) {
    dt_job job;
    dt_job_default(&job);
    dt_params_scenario(&job.params, DT_LOCAL);
    job.params.engine.speed_rpm = 1000;
    job.output.duration = 0.3;
    job.output.discard = 0.1;
    job.output.sample_rate = 10000;
    dt_result *r = NULL;
    char err[512];
    int rc = dt_simulate(&job, NULL, &r, err, sizeof err);
    CHECK_MSG(rc == DT_OK, "1000 rpm, end on a jump: %s", err);
    dt_result_free(r);
}

int main(void) {
    end_on_a_jump();
    run(1e5, 0.6, 0.5); /* the job of the issue, exactly */
    const double sweep[] = {1e3, 1e4, 3e4, 1e5};
    for (int i = 0; i < 4; i++)
        run(sweep[i], 0.1, 0.05);
    return test_summary("test_stiff");
}
