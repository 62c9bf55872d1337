/* The paper's findings (MODEL.md section 7) on the default jobs of the four scenarios
 * (1.5 s simulated, 1 s kept at 20 kHz, default solver): kinematic lines, odd sidebands of
 * local damage at least 20 dB over healthy in dte, ftx and thetad, one y2_dot impulse per
 * pinion turn, and the profile error raising the fm line of dte. */
#include "dt_sim.h"
#include "dt_spectrum.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static dt_result *run(dt_scenario s) {
    dt_job job;
    dt_job_default(&job);
    dt_params_scenario(&job.params, s);
    dt_result *r = NULL;
    char err[256];
    int rc = dt_simulate(&job, NULL, &r, err, sizeof err);
    CHECK_MSG(rc == DT_OK, "%s: %s", dt_scenario_name(s), err);
    return r;
}

static dt_spectrum_plan *plan;
static double *spec(const dt_result *r, int sig) {
    double *a = malloc(dt_spectrum_bins(r->n) * sizeof *a);
    dt_spectrum_exec(plan, dt_result_signal(r, sig), DT_WIN_HANN, a);
    return a;
}

int main(void) {
    dt_result *res[DT_NSCENARIOS];
    for (int s = 0; s < DT_NSCENARIOS; s++) {
        res[s] = run((dt_scenario)s);
        if (!res[s]) return test_summary("test_physics");
    }
    const size_t n = res[0]->n, nb = dt_spectrum_bins(n);
    const double df = res[0]->fs / (double)n;
    plan = dt_spectrum_plan_new(n);
    dt_params p;
    dt_params_default(&p);
    dt_kinematics kin;
    dt_kinematics_of(&p, &kin);

    /* kinematic lines: fe, fm, 2fm, 3fm are labelled peaks of the healthy dte; fp of local */
    double *h_dte = spec(res[DT_HEALTHY], DT_SIG_DTE), *l_dte = spec(res[DT_LOCAL], DT_SIG_DTE);
    dt_peak pk[40];
    size_t np = dt_spectrum_peaks(h_dte, nb, df, 1, 2000, &kin, 1e-3, pk, 40);
    const char *lines[] = {"fe", "fm", "2fm", "3fm"};
    for (int i = 0; i < 4; i++) {
        int found = 0;
        for (size_t j = 0; j < np; j++)
            found |= !strcmp(pk[j].label, lines[i]);
        CHECK_MSG(found, "no '%s' peak in the healthy dte spectrum", lines[i]);
    }
    np = dt_spectrum_peaks(l_dte, nb, df, 5, 20, &kin, 0, pk, 1);
    CHECK_MSG(np == 1 && !strcmp(pk[0].label, "fp"), "local dte: %s at %.2f Hz",
              np ? pk[0].label : "none", np ? pk[0].freq : 0);

    /* local damage: fm +- j fp, j = 1, 3, 5, at least 20 dB over healthy in dte, ftx, thetad;
     * even j fall on fm +- fe, present when healthy too */
    const int sigs[] = {DT_SIG_DTE, DT_SIG_FTX, DT_SIG_DOF + 12};
    for (int s = 0; s < 3; s++) {
        for (int sc = DT_LOCAL; sc <= DT_BOTH; sc += 2) {
            double *h = spec(res[DT_HEALTHY], sigs[s]), *d = spec(res[sc], sigs[s]);
            for (int j = -5; j <= 5; j += 2) {
                const double f = kin.fm + j * kin.fp;
                const double gain =
                    dt_db(dt_spectrum_line(d, nb, df, f)) - dt_db(dt_spectrum_line(h, nb, df, f));
                CHECK_MSG(gain >= 20, "%s, %s: fm%+dfp only %.1f dB over healthy",
                          dt_scenario_name(sc), dt_signal_table()[sigs[s]].name, j, gain);
            }
            const double h2 = dt_spectrum_line(h, nb, df, kin.fm + kin.fe);
            CHECK_MSG(h2 > 100 * dt_spectrum_line(h, nb, df, kin.fm + kin.fp),
                      "fm+fe line missing when healthy in %s", dt_signal_table()[sigs[s]].name);
            free(h), free(d);
        }
    }

    /* an impulse in y2_dot every pinion turn (0.075 s): the largest |y2_dot| of each turn
     * stands out over the healthy level and comes at the same phase of every turn */
    const double turn = 1 / kin.fp;
    const size_t per = (size_t)llround(turn * res[0]->fs);
    const double *yh = dt_result_signal(res[DT_HEALTHY], DT_SIG_VEL + 3);
    double hmax = 0;
    for (size_t i = 0; i < n; i++)
        hmax = fmax(hmax, fabs(yh[i]));
    for (int sc = DT_LOCAL; sc <= DT_BOTH; sc += 2) {
        const double *yl = dt_result_signal(res[sc], DT_SIG_VEL + 3);
        double prev = -1;
        int turns = 0, steady = 1, strong = 1;
        for (size_t w0 = 0; w0 + per <= n; w0 += per, turns++) {
            size_t arg = w0;
            for (size_t i = w0; i < w0 + per; i++)
                if (fabs(yl[i]) > fabs(yl[arg])) arg = i;
            const double t = (double)arg / res[0]->fs;
            if (prev >= 0 && fabs(t - prev - turn) > 2 / res[0]->fs) steady = 0;
            if (sc == DT_LOCAL && fabs(yl[arg]) < 1.3 * hmax) strong = 0;
            prev = t;
        }
        CHECK_MSG(turns >= 13 && steady, "%s: y2_dot maxima not one per turn",
                  dt_scenario_name(sc));
        CHECK_MSG(strong, "%s: y2_dot impulse not above 1.3x the healthy peak %.3g",
                  dt_scenario_name(sc), hmax);
    }

    /* profile error: the fm line of dte and the overall level rise against healthy */
    for (int sc = DT_PROFILE; sc <= DT_BOTH; sc++) {
        double *d = spec(res[sc], DT_SIG_DTE);
        const double gain = dt_db(dt_spectrum_line(d, nb, df, kin.fm)) -
                            dt_db(dt_spectrum_line(h_dte, nb, df, kin.fm));
        CHECK_MSG(gain > 6, "%s: fm line of dte up only %.1f dB", dt_scenario_name(sc), gain);
        dt_indicators ih, id;
        dt_indicators_of(dt_result_signal(res[DT_HEALTHY], DT_SIG_VEL + 3), n, &ih);
        dt_indicators_of(dt_result_signal(res[sc], DT_SIG_VEL + 3), n, &id);
        CHECK_MSG(id.rms > 1.5 * ih.rms, "%s: y2_dot rms %.3g vs healthy %.3g",
                  dt_scenario_name(sc), id.rms, ih.rms);
        free(d);
    }
    /* local damage alone leaves the fm line of dte where it was (within 1 dB) */
    CHECK(fabs(dt_db(dt_spectrum_line(l_dte, nb, df, kin.fm)) -
               dt_db(dt_spectrum_line(h_dte, nb, df, kin.fm))) < 1);
    /* balanced load: no drift torque reported */
    CHECK(fabs(res[0]->drift_torque) < 1e-9);
    free(h_dte), free(l_dte);
    dt_spectrum_plan_free(plan);
    for (int s = 0; s < DT_NSCENARIOS; s++)
        dt_result_free(res[s]);
    return test_summary("test_physics");
}
