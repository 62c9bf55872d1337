/* The generic integrators against closed forms: a damped oscillator (RK4 converges at
 * order 4; RODAS4's error falls with its tolerance), a piecewise-constant forcing whose
 * jumps must be landed on, a linear solve refused on large steps (cut and retried), and the
 * cancel, step-cap, collapsed-step and non-finite exits. */
#include "dt_ode.h"
#include "dt_status.h"
#include "test.h"
#include <math.h>
#include <stdatomic.h>
#include <string.h>

static const double W = 2 * 3.141592653589793 * 5, ZETA = 0.05;

static int osc(double t, const double *y, double *dy, void *ctx) {
    (void)t, (void)ctx;
    dy[0] = y[1];
    dy[1] = -W * W * y[0] - 2 * ZETA * W * y[1];
    return 0;
}

static double osc_exact(double t) { /* x(0) = 1, x'(0) = 0 */
    const double wd = W * sqrt(1 - ZETA * ZETA);
    return exp(-ZETA * W * t) * (cos(wd * t) + ZETA * W / wd * sin(wd * t));
}

/* Largest error at the step ends over [0, 1]. */
static int track(double t0, const double *y0, const double *f0, double t1, const double *y1,
                 const double *f1, void *ctx) {
    (void)t0, (void)y0, (void)f0, (void)f1;
    double *emax = ctx;
    *emax = fmax(*emax, fabs(y1[0] - osc_exact(t1)));
    return 0;
}

static double run_osc(int method, double h, double tol, long *steps) {
    dt_ode sys = {.n = 2, .rhs = osc};
    dt_ode_opts o = {.method = method, .h = h, .rtol = tol, .atol = tol, .max_steps = 1e8};
    double y[2] = {1, 0}, emax = 0;
    dt_ode_stats st;
    char err[128];
    int rc = dt_ode_solve(&sys, 0, 1.0, y, &o, track, &emax, &st, err, sizeof err);
    CHECK_MSG(rc == DT_OK, "%s", err);
    if (steps) *steps = st.steps;
    return emax;
}

/* y' = a(t) with a = 1 on [0, 0.3), -2 on [0.3, 0.7), 0.5 after: y(1) = 0.3 - 0.8 + 0.15 */
static double jump_rhs_a(double t) {
    return t < 0.3 ? 1 : t < 0.7 ? -2 : 0.5;
}
typedef struct {
    double a;
} seg_ctx;
static int jump_rhs(double t, const double *y, double *dy, void *ctx) {
    (void)y, (void)t;
    dy[0] = ((seg_ctx *)ctx)->a;
    return 0;
}
static double jump_next(double t, void *ctx) {
    (void)ctx;
    return t < 0.3 - 1e-12 ? 0.3 : t < 0.7 - 1e-12 ? 0.7 : INFINITY;
}
static void jump_segment(double ta, double tb, void *ctx) {
    ((seg_ctx *)ctx)->a = jump_rhs_a(0.5 * (ta + tb));
}

/* The oscillator with a linear solve that cannot be factored above g = gmax (as the model's
 * S = M + gC + g^2 K stops being positive definite on too large a step where friction has a
 * negative slope): the solver must cut the step and go on, and fail only when no step can. */
typedef struct {
    double gmax;
    long refused;
    double g;
} lin_ctx;
static int osc_lsetup(double t, const double *y, double g, void *vctx) {
    (void)t, (void)y;
    lin_ctx *c = vctx;
    if (g > c->gmax) {
        c->refused++;
        return -1;
    }
    c->g = g;
    return 0;
}
static int osc_lsolve(double *x, const double *b, void *vctx) { /* (I - gJ) x = b, exactly */
    const double g = ((lin_ctx *)vctx)->g;
    const double a11 = 1, a12 = -g, a21 = g * W * W, a22 = 1 + g * 2 * ZETA * W;
    const double det = a11 * a22 - a12 * a21, b0 = b[0], b1 = b[1];
    x[0] = (a22 * b0 - a12 * b1) / det;
    x[1] = (a11 * b1 - a21 * b0) / det;
    return 0;
}

static int cancel_after(double t, void *ctx) {
    (void)t;
    return ++*(int *)ctx >= 3;
}

int main(void) {
    /* RK4: halving h divides the error by 2^4 */
    double e1 = run_osc(1, 1e-2, 0, NULL), e2 = run_osc(1, 5e-3, 0, NULL),
           e3 = run_osc(1, 2.5e-3, 0, NULL);
    double order1 = log2(e1 / e2), order2 = log2(e2 / e3);
    CHECK_MSG(fabs(order1 - 4) < 0.2 && fabs(order2 - 4) < 0.2, "observed orders %.3f %.3f", order1,
              order2);
    /* RODAS4: error falls with tolerance, and more steps are taken */
    long s4, s6, s8;
    double r4 = run_osc(0, 0, 1e-4, &s4), r6 = run_osc(0, 0, 1e-6, &s6),
           r8 = run_osc(0, 0, 1e-8, &s8);
    CHECK_MSG(r6 < r4 && r8 < r6, "errors %.3g %.3g %.3g", r4, r6, r8);
    CHECK_MSG(r4 < 1e-3 && r8 < 1e-7, "errors %.3g %.3g", r4, r8);
    CHECK(s4 < s6 && s6 < s8);

    /* a refused factorisation cuts the step (the answer stays right); a system no step can
     * factor fails once the step falls below its floor, saying so */
    {
        lin_ctx c = {1e-4, 0, 0};
        dt_ode sys = {.n = 2, .rhs = osc, .lsetup = osc_lsetup, .lsolve = osc_lsolve, .ctx = &c};
        dt_ode_opts o = {.method = 0, .rtol = 1e-6, .atol = 1e-6, .h = 0.1, .max_steps = 1e7};
        double y[2] = {1, 0};
        dt_ode_stats st;
        char err[256];
        int rc = dt_ode_solve(&sys, 0, 1, y, &o, NULL, NULL, &st, err, sizeof err);
        CHECK_MSG(rc == DT_OK, "%s", err);
        CHECK_MSG(c.refused > 0 && st.rejected >= c.refused, "refused %ld rejected %ld", c.refused,
                  st.rejected);
        CHECK_MSG(fabs(y[0] - osc_exact(1)) < 1e-4, "y(1) = %.9g, exact %.9g", y[0], osc_exact(1));
        lin_ctx never = {0, 0, 0};
        sys.ctx = &never;
        double y2[2] = {1, 0};
        rc = dt_ode_solve(&sys, 0, 1, y2, &o, NULL, NULL, &st, err, sizeof err);
        CHECK_EQ_INT(rc, DT_ESOLVER);
        CHECK_MSG(strstr(err, "collapsed below its floor") && strstr(err, "could not be factored"),
                  "message: %s", err);
    }

    /* breakpoints: both methods integrate the piecewise forcing exactly */
    for (int method = 0; method <= 1; method++) {
        seg_ctx c = {0};
        dt_ode sys = {
            .n = 1, .rhs = jump_rhs, .next_break = jump_next, .segment = jump_segment, .ctx = &c};
        dt_ode_opts o = {
            .method = method, .h = method ? 0.07 : 0, .rtol = 1e-6, .atol = 1e-6, .max_steps = 1e6};
        double y[1] = {0};
        char err[128];
        CHECK(dt_ode_solve(&sys, 0, 1, y, &o, NULL, NULL, NULL, err, sizeof err) == DT_OK);
        CHECK_MSG(fabs(y[0] - (0.3 - 0.8 + 0.15)) < 1e-12, "method %d: y(1) = %.15g", method, y[0]);
    }

    /* a breakpoint within rounding of the end (a mesh jump on the end time): the sliver
     * after it is crossed, not taken for a collapsed step */
    {
        seg_ctx c = {0};
        dt_ode sys = {
            .n = 1, .rhs = jump_rhs, .next_break = jump_next, .segment = jump_segment, .ctx = &c};
        dt_ode_opts o = {.method = 0, .rtol = 1e-6, .atol = 1e-6, .max_steps = 1e6};
        const double t1 = nextafter(0.7, 1) + 4e-16; /* 0.7 + a few ulps */
        double y[1] = {0};
        char err[256] = "";
        int rc = dt_ode_solve(&sys, 0, t1, y, &o, NULL, NULL, NULL, err, sizeof err);
        CHECK_MSG(rc == DT_OK, "end a sliver past a jump: %s", err);
        CHECK_MSG(fabs(y[0] - (0.3 - 0.8)) < 1e-12, "y(0.7+) = %.15g", y[0]);
    }

    /* cancel flag, progress cancel, step cap, non-finite state */
    {
        dt_ode sys = {.n = 2, .rhs = osc};
        atomic_int flag = 1;
        dt_ode_opts o = {.method = 1, .h = 1e-4, .max_steps = 1e9, .cancel = &flag};
        double y[2] = {1, 0};
        char err[128];
        CHECK_EQ_INT(dt_ode_solve(&sys, 0, 1, y, &o, NULL, NULL, NULL, err, sizeof err),
                     DT_ECANCELLED);
        int calls = 0;
        dt_ode_opts o2 = {.method = 1,
                          .h = 1e-6,
                          .max_steps = 1e9,
                          .progress = cancel_after,
                          .progress_ctx = &calls};
        CHECK_EQ_INT(dt_ode_solve(&sys, 0, 1, y, &o2, NULL, NULL, NULL, err, sizeof err),
                     DT_ECANCELLED);
        dt_ode_opts o3 = {.method = 0, .rtol = 1e-10, .atol = 1e-10, .max_steps = 10};
        double y3[2] = {1, 0};
        CHECK_EQ_INT(dt_ode_solve(&sys, 0, 1, y3, &o3, NULL, NULL, NULL, err, sizeof err),
                     DT_ESTEPCAP);
        /* RK4 far beyond its stability limit blows up: reported, not hung */
        dt_ode_opts o4 = {.method = 1, .h = 0.5, .max_steps = 1e9};
        double y4[2] = {1, 0};
        int rc = dt_ode_solve(&sys, 0, 1000, y4, &o4, NULL, NULL, NULL, err, sizeof err);
        CHECK_EQ_INT(rc, DT_ENONFINITE);
    }
    return test_summary("test_ode");
}
