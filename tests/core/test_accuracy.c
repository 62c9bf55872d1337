/* Accuracy of the default solver against a converged reference: classical RK4 at 2e-8 s
 * (under half its stability limit of ~4.4e-8 s, error O(h^4) negligible; another method, so
 * no shared error) on a short horizon (0.12 s, 0.1 s kept, df = 10 Hz). The default run must
 * agree within 1e-3 relative L2 on the kept dte record (mean removed: the stricter measure),
 * within 1 % on the lines fe, fm, 2fm, 3fm of its spectrum, and within 0.1 % on every
 * labelled line of every signal (issue 15). One scenario per invocation. The records are
 * point-sampled (output.anti_alias 0): this is the integrator's accuracy, the chain's is
 * test_chain's. (Band-limited, the lines folding used to cover show: in profile and both the
 * 14 fm line of ftx, 46 dB under its top line, differs 0.22 % between the two solvers.) */
#include "dt_sim.h"
#include "dt_spectrum.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static dt_result *run(dt_scenario sc, int method) {
    dt_job job;
    dt_job_default(&job);
    dt_params_scenario(&job.params, sc);
    job.output.duration = 0.12;
    job.output.discard = 0.02;
    job.solver.method = method;
    job.solver.step = 2e-8;
    job.output.anti_alias = 0;
    dt_result *r = NULL;
    char err[256];
    int rc = dt_simulate(&job, NULL, &r, err, sizeof err);
    CHECK_MSG(rc == DT_OK, "%s", err);
    return r;
}

int main(int argc, char **argv) {
    int sc = argc > 1 ? dt_scenario_parse(argv[1]) : 0;
    if (sc < 0) return 2;
    dt_result *ref = run((dt_scenario)sc, DT_METHOD_RK4),
              *def = run((dt_scenario)sc, DT_METHOD_ROSENBROCK);
    if (!ref || !def) return test_summary("test_accuracy");
    const size_t n = ref->n;
    const double *a = dt_result_signal(def, DT_SIG_DTE), *b = dt_result_signal(ref, DT_SIG_DTE);
    double ma = 0, mb = 0, num = 0, den = 0;
    for (size_t i = 0; i < n; i++)
        ma += a[i], mb += b[i];
    ma /= (double)n, mb /= (double)n;
    for (size_t i = 0; i < n; i++) {
        const double d = (a[i] - ma) - (b[i] - mb);
        num += d * d;
        den += (b[i] - mb) * (b[i] - mb);
    }
    const double l2 = sqrt(num / den);
    printf("%s: dte relative L2 %.3g; default %ld steps, rk4 %ld steps (%.1fx fewer rhs)\n",
           argv[1] ? argv[1] : "healthy", l2, def->stats.steps, ref->stats.steps,
           (double)ref->stats.rhs_evals / (double)def->stats.rhs_evals);
    CHECK_MSG(l2 < 1e-3, "dte relative L2 %.3g", l2);
    dt_spectrum_plan *p = dt_spectrum_plan_new(n);
    const size_t nb = dt_spectrum_bins(n);
    double *sa = malloc(nb * sizeof *sa), *sb = malloc(nb * sizeof *sb);
    dt_spectrum_exec(p, a, DT_WIN_HANN, sa);
    dt_spectrum_exec(p, b, DT_WIN_HANN, sb);
    const double df = ref->fs / (double)n;
    const double lines[] = {80.0 / 3, 400, 800, 1200};
    for (int i = 0; i < 4; i++) {
        const double la = dt_spectrum_line(sa, nb, df, lines[i]);
        const double lb = dt_spectrum_line(sb, nb, df, lines[i]);
        CHECK_MSG(fabs(la - lb) <= 0.01 * lb, "line %.2f Hz: %.6g vs reference %.6g", lines[i], la,
                  lb);
    }
    /* every labelled line of every signal (the peaks a spectrum object lists: the 20
     * highest local maxima at least 1e-3 of the highest, with a kinematic label) within
     * 0.1 % of the reference's amplitude there */
    dt_params par;
    dt_params_scenario(&par, (dt_scenario)sc);
    dt_kinematics kin;
    dt_kinematics_of(&par, &kin);
    double worst = 0, worst_f = 0;
    int worst_s = -1;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        dt_spectrum_exec(p, dt_result_signal(ref, s), DT_WIN_HANN, sb);
        dt_spectrum_exec(p, dt_result_signal(def, s), DT_WIN_HANN, sa);
        dt_peak pk[20];
        const size_t np = dt_spectrum_peaks(sb, nb, df, 0, ref->fs / 2, &kin, 1e-3, pk, 20);
        for (size_t i = 0; i < np; i++) {
            if (!pk[i].label[0]) continue;
            const double lb = dt_spectrum_line(sb, nb, df, pk[i].freq);
            const double e = fabs(dt_spectrum_line(sa, nb, df, pk[i].freq) - lb) / lb;
            if (e > worst) worst = e, worst_f = pk[i].freq, worst_s = s;
        }
    }
    printf("%s: worst labelled line %.4f %% (%s at %.1f Hz)\n", argv[1] ? argv[1] : "healthy",
           100 * worst, worst_s >= 0 ? dt_signal_table()[worst_s].name : "-", worst_f);
    CHECK_MSG(worst <= 1e-3, "%s line at %.1f Hz off by %.4f %%",
              worst_s >= 0 ? dt_signal_table()[worst_s].name : "-", worst_f, 100 * worst);
    free(sa), free(sb);
    dt_spectrum_plan_free(p);
    dt_result_free(ref), dt_result_free(def);
    return test_summary("test_accuracy");
}
