/* Generic integrators: classical RK4 with a fixed step, and RODAS4 (Hairer & Wanner's
 * stiffly accurate, L-stable Rosenbrock method of order 4 with an embedded order-3 error
 * estimate) with step-size control.
 *
 * Both integrate piece by piece between the system's breakpoints: a step never crosses a
 * jump of the right-hand side, the system is told each piece (segment hook), and the
 * observer gets the left limit f(t1-) at the end of a piece for its dense output.
 * RODAS4 in the form G K_i = f(t0 + a_i h, y0 + sum A_ij K_j) + sum C_ij/h K_j + h g_i f_t,
 * G = I/(h gamma) - J; y1 = y0 + sum M_i K_i; error = K_6. */
#include "dt_ode.h"
#include "dt_status.h"
#include "dt_vector.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* RODAS4 tableau (E. Hairer, G. Wanner, Solving ODEs II, 2nd ed., rodas.f). */
static const double R_ALPHA[6] = {0, 0.386, 0.21, 0.63, 1, 1};
static const double R_GAMMA_I[6] = {0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0, 0};
static const double R_GAMMA = 0.25;
static const double R_A[6][5] = {
    {0},
    {0.1544000000000000e+01},
    {0.9466785280815826e+00, 0.2557011698983284e+00},
    {0.3314825187068521e+01, 0.2896124015972201e+01, 0.9986419139977817e+00},
    {0.1221224509226641e+01, 0.6019134481288629e+01, 0.1253708332932087e+02,
     -0.6878860361058950e+00},
    {0.1221224509226641e+01, 0.6019134481288629e+01, 0.1253708332932087e+02,
     -0.6878860361058950e+00, 1.0}};
static const double R_C[6][5] = {
    {0},
    {-0.5668800000000000e+01},
    {-0.2430093356833875e+01, -0.2063599157091915e+00},
    {-0.1073529058151375e+00, -0.9594562251023355e+01, -0.2047028614809616e+02},
    {0.7496443313967647e+01, -0.1024680431464352e+02, -0.3399990352819905e+02,
     0.1170890893206160e+02},
    {0.8083246795921522e+01, -0.7981132988064893e+01, -0.3152159432874371e+02,
     0.1631930543123136e+02, -0.6058818238834054e+01}};

void dt_hermite(size_t n, double t0, const double *y0, const double *f0, double t1,
                const double *y1, const double *f1, double t, double *out) {
    const double h = t1 - t0, s = h > 0 ? (t - t0) / h : 0;
    const double s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s;
    const double h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    for (size_t i = 0; i < n; i++)
        out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i];
}

void dt_hermite_deriv(size_t n, double t0, const double *y0, const double *f0, double t1,
                      const double *y1, const double *f1, double t, double *out) {
    const double h = t1 - t0;
    if (!(h > 0)) {
        memcpy(out, f0, n * sizeof *out);
        return;
    }
    const double s = (t - t0) / h, s2 = s * s;
    const double d00 = (6 * s2 - 6 * s) / h, d10 = 3 * s2 - 4 * s + 1, d11 = 3 * s2 - 2 * s;
    for (size_t i = 0; i < n; i++)
        out[i] = d00 * (y0[i] - y1[i]) + d10 * f0[i] + d11 * f1[i];
}

static int all_finite(size_t n, const double *y) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(y[i])) return 0;
    return 1;
}

/* Work space shared by both methods. */
typedef struct {
    size_t n;
    double *mem;
    double *f0, *f1, *y1, *ytmp, *ft, *k[6], *jac, *lu;
    int *piv;
} work;

static int work_init(work *w, size_t n) {
    w->n = n;
    size_t count = n * 11 + 2 * n * n;
    w->mem = calloc(count, sizeof(double));
    w->piv = calloc(n, sizeof(int));
    if (!w->mem || !w->piv) {
        free(w->mem);
        free(w->piv);
        return DT_ENOMEM;
    }
    double *p = w->mem;
    w->f0 = p;
    p += n;
    w->f1 = p;
    p += n;
    w->y1 = p;
    p += n;
    w->ytmp = p;
    p += n;
    w->ft = p;
    p += n;
    for (int i = 0; i < 6; i++) {
        w->k[i] = p;
        p += n;
    }
    w->jac = p;
    p += n * n;
    w->lu = p;
    return DT_OK;
}

static void work_free(work *w) {
    free(w->mem);
    free(w->piv);
}

/* ---- fallback linear algebra: finite-difference Jacobian and LU with partial pivoting ---- */

static int fd_jacobian(const dt_ode *sys, double t, const double *y, const double *f, work *w,
                       long *nrhs) {
    const size_t n = sys->n;
    memcpy(w->ytmp, y, n * sizeof *y);
    for (size_t j = 0; j < n; j++) {
        const double yj = w->ytmp[j];
        const double d = sqrt(2.2e-16) * fmax(fabs(yj), sys->scale ? sys->scale[j] : 1e-8);
        w->ytmp[j] = yj + d;
        int rc = sys->rhs(t, w->ytmp, w->f1, sys->ctx);
        (*nrhs)++;
        if (rc) return rc;
        for (size_t i = 0; i < n; i++)
            w->jac[i * n + j] = (w->f1[i] - f[i]) / d;
        w->ytmp[j] = yj;
    }
    return DT_OK;
}

static int lu_factor(work *w, double g) {
    const size_t n = w->n;
    double *a = w->lu;
    for (size_t i = 0; i < n * n; i++)
        a[i] = -g * w->jac[i];
    for (size_t i = 0; i < n; i++)
        a[i * n + i] += 1;
    for (size_t c = 0; c < n; c++) {
        size_t p = c;
        for (size_t r = c + 1; r < n; r++)
            if (fabs(a[r * n + c]) > fabs(a[p * n + c])) p = r;
        if (a[p * n + c] == 0) return DT_ESOLVER;
        w->piv[c] = (int)p;
        if (p != c)
            for (size_t j = 0; j < n; j++) {
                double tmp = a[c * n + j];
                a[c * n + j] = a[p * n + j];
                a[p * n + j] = tmp;
            }
        for (size_t r = c + 1; r < n; r++) {
            double l = a[r * n + c] /= a[c * n + c];
            for (size_t j = c + 1; j < n; j++)
                a[r * n + j] -= l * a[c * n + j];
        }
    }
    return DT_OK;
}

static void lu_solve(const work *w, double *x) {
    const size_t n = w->n;
    const double *a = w->lu;
    for (size_t c = 0; c < n; c++) {
        size_t p = (size_t)w->piv[c];
        if (p != c) {
            double tmp = x[c];
            x[c] = x[p];
            x[p] = tmp;
        }
        for (size_t r = c + 1; r < n; r++)
            x[r] -= a[r * n + c] * x[c];
    }
    for (size_t c = n; c-- > 0;) {
        for (size_t j = c + 1; j < n; j++)
            x[c] -= a[c * n + j] * x[j];
        x[c] /= a[c * n + c];
    }
}

/* ---- shared driver pieces ---- */

typedef struct {
    const dt_ode *sys;
    const dt_ode_opts *opt;
    dt_ode_stats *st;
    char *err;
    size_t errlen;
    long since_progress;
} run;

static int poll(run *r, double t) {
    if (r->opt->cancel && atomic_load_explicit(r->opt->cancel, memory_order_relaxed))
        return dt_seterr(r->err, r->errlen, DT_ECANCELLED, "cancelled at t = %.6g s", t);
    if (++r->since_progress >= 1000) {
        r->since_progress = 0;
        if (r->opt->progress && r->opt->progress(t, r->opt->progress_ctx))
            return dt_seterr(r->err, r->errlen, DT_ECANCELLED, "cancelled at t = %.6g s", t);
    }
    if (r->opt->max_steps > 0 && (double)r->st->steps >= r->opt->max_steps)
        return dt_seterr(r->err, r->errlen, DT_ESTEPCAP,
                         "step cap of %.0f steps reached at t = %.6g s", r->opt->max_steps, t);
    return DT_OK;
}

static double piece_end(const dt_ode *sys, double t, double t1) {
    double b = sys->next_break ? sys->next_break(t, sys->ctx) : INFINITY;
    return b < t1 ? b : t1;
}

static int eval(run *r, double t, const double *y, double *f) {
    r->st->rhs_evals++;
    int rc = r->sys->rhs(t, y, f, r->sys->ctx);
    if (rc) return dt_seterr(r->err, r->errlen, rc, "right-hand side failed at t = %.6g s", t);
    return DT_OK;
}

/* ---- RK4 ---- */

static int solve_rk4(run *r, double t0, double t1, double *y, work *w, dt_ode_observer obs,
                     void *octx) {
    const dt_ode *sys = r->sys;
    const size_t n = sys->n;
    const double hmax = r->opt->h;
    if (!(hmax > 0)) return dt_seterr(r->err, r->errlen, DT_EINVAL, "rk4 needs a step > 0");
    double t = t0;
    int rc;
    while (t < t1) {
        const double tb = piece_end(sys, t, t1);
        if (sys->segment) sys->segment(t, tb, sys->ctx);
        const double len = tb - t;
        const double steps = ceil(len / hmax - 1e-9);
        const long ns = steps < 1 ? 1 : (long)steps;
        const double h = len / (double)ns;
        const double ts = t;
        if ((rc = eval(r, t, y, w->f0))) return rc;
        for (long i = 0; i < ns; i++) {
            if ((rc = poll(r, t))) return rc;
            const double ta = ts + h * (double)i,
                         tn = (i == ns - 1) ? tb : ts + h * (double)(i + 1);
            double *k1 = w->f0, *k2 = w->k[1], *k3 = w->k[2], *k4 = w->k[3];
            for (size_t j = 0; j < n; j++)
                w->ytmp[j] = y[j] + 0.5 * h * k1[j];
            if ((rc = eval(r, ta + 0.5 * h, w->ytmp, k2))) return rc;
            for (size_t j = 0; j < n; j++)
                w->ytmp[j] = y[j] + 0.5 * h * k2[j];
            if ((rc = eval(r, ta + 0.5 * h, w->ytmp, k3))) return rc;
            for (size_t j = 0; j < n; j++)
                w->ytmp[j] = y[j] + h * k3[j];
            if ((rc = eval(r, tn, w->ytmp, k4))) return rc;
            for (size_t j = 0; j < n; j++)
                w->y1[j] = y[j] + h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
            if (!all_finite(n, w->y1))
                return dt_seterr(r->err, r->errlen, DT_ENONFINITE,
                                 "state non-finite at t = %.6g s (rk4 step %.3g s too large?)", tn,
                                 h);
            if ((rc = eval(r, tn, w->y1, w->f1))) return rc;
            r->st->steps++;
            if (obs && (rc = obs(ta, y, w->f0, tn, w->y1, w->f1, octx)))
                return dt_seterr(r->err, r->errlen, rc, "observer stopped at t = %.6g s", tn);
            memcpy(y, w->y1, n * sizeof *y);
            memcpy(w->f0, w->f1, n * sizeof *y);
        }
        t = tb;
    }
    return DT_OK;
}

/* ---- RODAS4 ---- */

/* out = b0 x0 + b1 x1 + sum_{q<m} c_q k_q, m <= 5, out distinct from every input: one pass
 * over j per term count, so each case is a single loop the compiler vectorises. */
DT_VECTOR_CLONES
static void lin_comb(size_t n, double *restrict out, double b0, const double *restrict x0,
                     double b1, const double *restrict x1, const double *c, double *const k[6],
                     int m) {
    const double *restrict k0 = k[0], *restrict k1 = k[1], *restrict k2 = k[2];
    const double *restrict k3 = k[3], *restrict k4 = k[4];
    switch (m) {
    case 0:
        for (size_t j = 0; j < n; j++)
            out[j] = b0 * x0[j] + b1 * x1[j];
        break;
    case 1:
        for (size_t j = 0; j < n; j++)
            out[j] = b0 * x0[j] + b1 * x1[j] + c[0] * k0[j];
        break;
    case 2:
        for (size_t j = 0; j < n; j++)
            out[j] = b0 * x0[j] + b1 * x1[j] + c[0] * k0[j] + c[1] * k1[j];
        break;
    case 3:
        for (size_t j = 0; j < n; j++)
            out[j] = b0 * x0[j] + b1 * x1[j] + c[0] * k0[j] + c[1] * k1[j] + c[2] * k2[j];
        break;
    case 4:
        for (size_t j = 0; j < n; j++)
            out[j] =
                b0 * x0[j] + b1 * x1[j] + c[0] * k0[j] + c[1] * k1[j] + c[2] * k2[j] + c[3] * k3[j];
        break;
    default:
        for (size_t j = 0; j < n; j++)
            out[j] = b0 * x0[j] + b1 * x1[j] + c[0] * k0[j] + c[1] * k1[j] + c[2] * k2[j] +
                     c[3] * k3[j] + c[4] * k4[j];
        break;
    }
}

/* Factors (I - gJ) at (t, y). Returns DT_OK, ROS_RETRY when the matrix could not be factored
 * at this step size (the caller cuts the step and tries again), or a failure status. */
enum { ROS_RETRY = -1 };
static int ros_setup(run *r, work *w, double t, const double *y, const double *f, double g) {
    const dt_ode *sys = r->sys;
    r->st->jac_evals++;
    if (sys->lsetup) return sys->lsetup(t, y, g, sys->ctx) ? ROS_RETRY : DT_OK;
    int rc = fd_jacobian(sys, t, y, f, w, &r->st->rhs_evals);
    if (rc) return dt_seterr(r->err, r->errlen, rc, "Jacobian failed at t = %.6g s", t);
    return lu_factor(w, g) ? ROS_RETRY : DT_OK;
}

static void ros_solve(run *r, work *w, double *x) {
    if (r->sys->lsolve)
        r->sys->lsolve(x, x, r->sys->ctx);
    else
        lu_solve(w, x);
}

DT_VECTOR_CLONES
static int solve_rosenbrock(run *r, double t0, double t1, double *y, work *w, dt_ode_observer obs,
                            void *octx) {
    const dt_ode *sys = r->sys;
    const size_t n = sys->n;
    const double rtol = r->opt->rtol, atol = r->opt->atol;
    const double hmax = r->opt->hmax > 0 ? r->opt->hmax : (t1 - t0);
    double h = r->opt->h > 0 ? r->opt->h : 1e-6 * (t1 - t0);
    double t = t0, h_acc = 0, err_acc = 1, h_first = 0;
    int rc;
    while (t < t1) {
        const double tb = piece_end(sys, t, t1);
        if (sys->segment) sys->segment(t, tb, sys->ctx);
        if ((rc = eval(r, t, y, w->f0))) return rc;
        /* A jump restarts the step control. The fast modes it excites (a clutch slip relaxes
         * in ~2e-8 s) make the first step's error almost independent of its size down to a
         * few of their time constants, so the piece begins with h_first, learnt from the
         * pieces before: the first step of each piece moves it by its own error (at most 2x
         * either way, as the controller's rule would), so it settles near the largest first
         * step that passes. The predictive controller forgets the last piece's step and error
         * (its ratio across the jump cut the next step 5x for nothing), and the step the
         * controller proposed before the piece's last step was cut to land on the jump is
         * the bound the piece grows back to. */
        if (h_first > 0 && h > h_first) h = h_first;
        h_acc = 0;
        int first = 1;
        int reject_streak = 0, last_rejected = 0;
        const char *why = "";
        while (t < tb) {
            if ((rc = poll(r, t))) return rc;
            if (h > hmax) h = hmax;
            const double h_prop = h; /* the controller's step, before landing on tb */
            const double left = tb - t;
            const double floor_h = 1e-14 * fmax(1.0, fabs(t));
            if (left < floor_h) {
                /* A sliver: the piece ends within rounding of where the last step landed (a
                 * jump that falls on the end time, say). One explicit Euler step crosses it,
                 * its error below rounding too, so the observer still sees [t, tb]. */
                for (size_t j = 0; j < n; j++)
                    w->y1[j] = y[j] + left * w->f0[j];
                if ((rc = eval(r, tb, w->y1, w->f1))) return rc;
                r->st->steps++;
                if (obs && (rc = obs(t, y, w->f0, tb, w->y1, w->f1, octx)))
                    return dt_seterr(r->err, r->errlen, rc, "observer stopped at t = %.6g s", tb);
                memcpy(y, w->y1, n * sizeof *y);
                memcpy(w->f0, w->f1, n * sizeof *y);
                t = tb;
                break;
            }
            if (h >= left * (1 - 1e-10))
                h = left;
            else if (2 * h > left)
                h = 0.5 * left;
            /* the one way a valid problem fails: the step shrinks to rounding level */
            if (h < floor_h)
                return dt_seterr(r->err, r->errlen, DT_ESOLVER,
                                 "step size collapsed below its floor (%.3g s) at t = %.9g s "
                                 "after %d rejected steps in a row (last: %s)",
                                 floor_h, t, reject_streak, why);
            const double g = R_GAMMA * h;
            rc = ros_setup(r, w, t, y, w->f0, g);
            if (rc == ROS_RETRY) { /* (I - gJ) not factorable at this h: a smaller one is */
                r->st->rejected++;
                reject_streak++;
                last_rejected = 1;
                why = "the stage matrix could not be factored";
                h *= 0.25;
                continue;
            }
            if (rc) return rc;
            if (sys->dfdt) {
                if ((rc = sys->dfdt(t, y, w->f0, w->ft, sys->ctx)))
                    return dt_seterr(r->err, r->errlen, rc, "df/dt failed");
            } else {
                const double dt = sqrt(2.2e-16) * fmax(fabs(t), h);
                if ((rc = eval(r, t + dt, y, w->ft))) return rc;
                for (size_t j = 0; j < n; j++)
                    w->ft[j] = (w->ft[j] - w->f0[j]) / dt;
            }
            /* stages: K_i = g * (I - gJ)^-1 [ f(Y_i) + sum C_ij/h K_j + h gamma_i f_t ] */
            for (int s = 0; s < 6; s++) {
                const double *fs = w->f0;
                if (s == 5) { /* A_6j = A_5j plus 1 on K_5, alpha_6 = alpha_5: Y6 = Y5 + K5 */
                    for (size_t j = 0; j < n; j++)
                        w->ytmp[j] += w->k[4][j];
                } else if (s > 0) {
                    lin_comb(n, w->ytmp, 1, y, 0, y, R_A[s], w->k, s);
                }
                if (s > 0) {
                    if ((rc = eval(r, t + R_ALPHA[s] * h, w->ytmp, w->f1))) return rc;
                    fs = w->f1;
                }
                double c[5];
                for (int q = 0; q < s; q++)
                    c[q] = g * R_C[s][q] / h;
                lin_comb(n, w->k[s], g, fs, g * h * R_GAMMA_I[s], w->ft, c, w->k, s);
                ros_solve(r, w, w->k[s]);
            }
            /* y1 = Y6 + K6 (stiffly accurate); error estimate K6 */
            /* ytmp holds Y6 = y0 + sum A6j K_j, the last stage's argument */
            for (size_t j = 0; j < n; j++)
                w->y1[j] = w->ytmp[j] + w->k[5][j];
            double err;
            if (sys->error_norm) {
                err = sys->error_norm(w->k[5], y, w->y1, rtol, atol, sys->ctx);
            } else {
                double errsum = 0;
                for (size_t j = 0; j < n; j++) {
                    const double sc = atol * (sys->scale ? sys->scale[j] : 1.0) +
                                      rtol * fmax(fabs(y[j]), fabs(w->y1[j]));
                    const double e = w->k[5][j] / sc;
                    errsum += e * e;
                }
                err = sqrt(errsum / (double)n);
            }
            /* step control: Gustafsson's predictive controller, as in Hairer's rodas */
            /* x^(1/4) as two square roots (a libm pow was ~3 % of a run) */
            double fac = isfinite(err) ? fmin(5.0, fmax(1.0 / 6, sqrt(sqrt(err)) / 0.9)) : 5.0;
            if (!(err <= 1) || !all_finite(n, w->y1)) {
                r->st->rejected++;
                reject_streak++;
                last_rejected = 1;
                why = all_finite(n, w->y1) ? "error test failed" : "non-finite stage values";
                /* err > 1 gives fac >= 1/0.9; past a few rejections shrink at least 2x, so
                 * a hopeless step reaches the floor in a bounded number of tries */
                h /= reject_streak > 3 ? fmax(fac, 2.0) : fac;
                continue;
            }
            reject_streak = 0;
            if (first) h_first = h * fmin(2.0, fmax(0.5, 1 / fac));
            first = 0;
            const double tn = (h == left) ? tb : t + h;
            if ((rc = eval(r, tn, w->y1, w->f1))) return rc;
            r->st->steps++;
            if (obs && (rc = obs(t, y, w->f0, tn, w->y1, w->f1, octx)))
                return dt_seterr(r->err, r->errlen, rc, "observer stopped at t = %.6g s", tn);
            memcpy(y, w->y1, n * sizeof *y);
            memcpy(w->f0, w->f1, n * sizeof *y);
            t = tn;
            if (h_acc > 0) {
                double fg = h_acc / h * sqrt(sqrt(err * err / err_acc)) / 0.9;
                fg = fmin(5.0, fmax(1.0 / 6, fg));
                fac = fmax(fac, fg);
            }
            h_acc = h;
            err_acc = fmax(1e-2, err);
            double hnew = h / fac;
            if (last_rejected && hnew > h) hnew = h;
            last_rejected = 0;
            /* a step cut short to land on the jump says little about the next piece's */
            if (t >= tb && h < h_prop && hnew < h_prop) hnew = h_prop;
            h = hnew;
        }
    }
    return DT_OK;
}

int dt_ode_solve(const dt_ode *sys, double t0, double t1, double *y, const dt_ode_opts *opt,
                 dt_ode_observer obs, void *obs_ctx, dt_ode_stats *stats, char *err,
                 size_t errlen) {
    dt_ode_stats local = {0};
    dt_ode_stats *st = stats ? stats : &local;
    memset(st, 0, sizeof *st);
    if (!sys || !sys->rhs || sys->n == 0 || !(t1 >= t0))
        return dt_seterr(err, errlen, DT_EINVAL, "bad ODE system or interval");
    if (!all_finite(sys->n, y))
        return dt_seterr(err, errlen, DT_ENONFINITE, "initial state is not finite");
    work w;
    if (work_init(&w, sys->n)) return dt_seterr(err, errlen, DT_ENOMEM, "out of memory");
    run r = {sys, opt, st, err, errlen, 0};
    int rc = opt->method == 1 ? solve_rk4(&r, t0, t1, y, &w, obs, obs_ctx)
                              : solve_rosenbrock(&r, t0, t1, y, &w, obs, obs_ctx);
    work_free(&w);
    return rc;
}
