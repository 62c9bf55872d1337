/* Generic ODE integrators y' = f(t, y): classical RK4 (fixed step) and an L-stable Rosenbrock
 * method with error control (RODAS4 coefficients, Hairer & Wanner). The model is one client.
 *
 * Both land a step on every breakpoint the system announces (next_break) and restart there,
 * so the jumps of a piecewise right-hand side cost no accuracy. After each accepted step the
 * observer sees both ends (t, y, f) of it, for dense output by Hermite interpolation. The
 * Rosenbrock method needs (I - g J) solves: the system gives lsetup/lsolve (the model solves
 * them in its own structure); without them a finite-difference dense Jacobian and LU are used. */
#ifndef DT_ODE_H
#define DT_ODE_H
#include <stdatomic.h>
#include <stddef.h>

typedef struct {
    size_t n;
    /* dy = f(t, y); nonzero return aborts the run with that status. */
    int (*rhs)(double t, const double *y, double *dy, void *ctx);
    /* Optional: ft = df/dt at (t, y); finite difference when NULL. */
    int (*dfdt)(double t, const double *y, const double *f, double *ft, void *ctx);
    /* Optional pair: factor (I - g*J(t, y)), then solve (I - g*J) x = b (x may alias b).
     * A nonzero lsetup means "not factorable at this g": the step is cut and retried. */
    int (*lsetup)(double t, const double *y, double g, void *ctx);
    int (*lsolve)(double *x, const double *b, void *ctx);
    /* Optional: first breakpoint strictly after t (INFINITY when none). */
    double (*next_break)(double t, void *ctx);
    /* Optional: called before integrating the smooth piece (ta, tb) between breakpoints, so the
     * system can freeze what is constant there (rhs is then only called inside [ta, tb]). */
    void (*segment)(double ta, double tb, void *ctx);
    void *ctx;
    const double *scale; /* optional per-component scale for the error norm (else |y|) */
    /* Optional: the error norm of a step's local error estimate e (<= 1 accepts the step),
     * given both ends y0, y1. When NULL: the RMS of e_i / (atol*scale_i + rtol*max|y0,y1|). */
    double (*error_norm)(const double *e, const double *y0, const double *y1, double rtol,
                         double atol, void *ctx);
} dt_ode;

typedef struct {
    int method;        /* 0 = rosenbrock, 1 = rk4 */
    double rtol, atol; /* rosenbrock: weights 1/(atol*scale_i + rtol*|y_i|) */
    double h;          /* rk4: step (required); rosenbrock: first step guess (0 = auto) */
    double hmax;       /* rosenbrock: largest step, 0 = none */
    double max_steps;
    const atomic_int *cancel;
    int (*progress)(double t, void *ctx); /* called every ~1000 steps; nonzero cancels */
    void *progress_ctx;
} dt_ode_opts;

typedef struct {
    long steps, rejected, rhs_evals, jac_evals;
} dt_ode_stats;

/* Observer of each accepted step [t0, t1]; nonzero return stops the run with that status. */
typedef int (*dt_ode_observer)(double t0, const double *y0, const double *f0, double t1,
                               const double *y1, const double *f1, void *ctx);

/* Integrates from t0 to t1 in place on y. Returns DT_OK or a dt_status with err filled. */
int dt_ode_solve(const dt_ode *sys, double t0, double t1, double *y, const dt_ode_opts *opt,
                 dt_ode_observer obs, void *obs_ctx, dt_ode_stats *stats, char *err, size_t errlen);

/* Cubic Hermite value at t in [t0, t1] of component data (y0, f0, y1, f1) into out (n). */
void dt_hermite(size_t n, double t0, const double *y0, const double *f0, double t1,
                const double *y1, const double *f1, double t, double *out);
/* Its time derivative at t (f0 and f1 at the ends, a quadratic between) into out (n). */
void dt_hermite_deriv(size_t n, double t0, const double *y0, const double *f0, double t1,
                      const double *y1, const double *f1, double t, double *out);

#endif
