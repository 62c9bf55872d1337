/* dt_simulate: the model as a client of the generic integrators.
 *
 * The model supplies the (I - g J) solves in its own structure: with y = [q, v] and
 * J = [[0, I], [-M^-1 Kt, -M^-1 Ct]] (Kt = K + k L^T L on the current piece, Ct = C plus the
 * friction slopes), the 26x26 system reduces to the 13x13 symmetric positive definite
 * S = M + g Ct + g^2 Kt, factored once per step in the model's structure (dt_stage_lu: a
 * tree elimination onto the mesh coordinates and Sherman-Morrison for the mesh's rank-one
 * term). With output.anti_alias 0 the recorder interpolates each accepted step (cubic Hermite)
 * onto the sample grid and evaluates every signal there, the accelerations as the
 * interpolant's derivative. With anti_alias 1 (the default, DIAGNOSTICS.md 8) each step goes
 * to the measurement chain (chain.c) as 34 Hermite channels (the 26 states with their slopes,
 * and 8 signals that are not linear in the state, with their time derivatives at both ends)
 * and 13 derivative channels (the accelerations, as derivatives of the velocities); the
 * chain's frames become the 51 signals by linearity (dte, mesh_deflection and the slips are
 * linear in the states). The run goes on past output.duration by the chain's half length;
 * before t = 0 (discard 0) the chain sees the static state held, every signal at its t = 0
 * value. */
#include "dt_chain.h"
#include "dt_internal.h"
#include "dt_modal.h"
#include "dt_model.h"
#include "dt_ode.h"
#include "dt_sim.h"
#include "dt_tsa_internal.h"
#include "dt_vector.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

double dt_wall_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void dt_result_free(dt_result *r) {
    if (!r) return;
    free(r->data);
    free(r->tsa[0].data);
    free(r->tsa[1].data);
    free(r);
}

/* ---- the ODE system of the model ---- */

/* Error scale of the clutch slips, in units of the width 1/sigma of the friction law: the
 * loaded micro-slip is 0.35/sigma (tanh(sigma v*) = 1/3 at the defaults), and 0.03/sigma at
 * the default tolerance keeps every line of slip2, clutch_torque2 and theta3_ddot within
 * 0.1 % (bench/solver_bench; 0.1/sigma leaves them at ~1 %). */
#define SLIP_SCALE 0.03

typedef struct {
    dt_model m;
    double k;       /* mesh stiffness on the current piece */
    double g;       /* gamma*h of the factored matrix */
    dt_stage_lu lu; /* S = M + g Ct + g^2 Kt, factored */
    double scale[DT_NSTATE];
    double ascale[DT_NSTATE]; /* atol * scale */
    double slip_scale;        /* error scale of the clutch slips, rad/s */
    double t_cached, te, e;   /* Te(t) and e(t) at the last time f was evaluated */
    dt_model_clock clock;     /* the integrator's times */
} sys_ctx;

static int sys_rhs(double t, const double *y, double *dy, void *vctx) {
    sys_ctx *c = vctx;
    if (t != c->t_cached) { /* a step evaluates f at 4 distinct times over 6 calls */
        c->t_cached = t;
        dt_time_terms(&c->m, &c->clock, t, &c->te, &c->e, NULL, NULL);
    }
    dt_model_rhs_te(&c->m, y, dy, c->k, c->te, c->e, NULL);
    return 0;
}

static int sys_dfdt(double t, const double *y, const double *f, double *ft, void *vctx) {
    (void)y, (void)f;
    sys_ctx *c = vctx;
    const dt_model *m = &c->m;
    double te_rate, e_rate;
    dt_time_terms(m, &c->clock, t, NULL, NULL, &te_rate, &e_rate);
    const double de = c->k * e_rate;
    for (int i = 0; i < DT_NDOF; i++) {
        ft[i] = 0;
        ft[DT_NDOF + i] = de * m->L[i] / m->m[i];
    }
    ft[DT_NDOF + DT_TH1] += te_rate / m->m[DT_TH1];
    return 0;
}

static int sys_lsetup(double t, const double *y, double g, void *vctx) {
    (void)t;
    sys_ctx *c = vctx;
    c->g = g;
    return dt_model_stage_factor(&c->m, g, c->k, y + DT_NDOF, &c->lu);
}

DT_VECTOR_CLONES
static int sys_lsolve(double *x, const double *b, void *vctx) {
    sys_ctx *c = vctx;
    const dt_model *m = &c->m;
    const double g = c->g;
    double b1[DT_NDOF], kb[DT_NDOF], r[DT_NDOF];
    memcpy(b1, b, sizeof b1);
    dt_apply_K(m, b1, kb);
    const double lb = dt_dot_L(m, b1);
    for (int i = 0; i < DT_NDOF; i++)
        r[i] = m->m[i] * b[DT_NDOF + i] - g * (kb[i] + c->k * m->L[i] * lb);
    double x2[DT_NDOF];
    dt_model_stage_solve(&c->lu, r, x2);
    for (int i = 0; i < DT_NDOF; i++) {
        x[DT_NDOF + i] = x2[i];
        x[i] = b1[i] + g * x2[i];
    }
    return 0;
}

/* The error norm: the RMS over the 26 state components (weights atol*scale_i + rtol*|y_i|)
 * and the two clutch slips d2 = theta2' - theta3', d3 = theta1' - theta3' (weight
 * atol*slip_scale). A slip is a small difference of two large velocities and the friction
 * torque a steep function of it, so the velocity weights alone let the slips, the clutch
 * torques and the disc's acceleration wander (lines off by tens of percent at rtol 1e-5).
 * The lateral slips need no term of their own: their friction saturates (|x1' - x2'| is
 * mostly far above v_lat) and a term costs steps at every sign change for nothing seen. */
static double sys_error_norm(const double *e, const double *y0, const double *y1, double rtol,
                             double atol, void *vctx) {
    const sys_ctx *c = vctx;
    (void)atol; /* atol * scale_j is c->ascale[j] (the run's one atol) */
    double sum = 0;
    for (int j = 0; j < DT_NSTATE; j++) {
        const double a = fabs(y0[j]), b = fabs(y1[j]);
        const double r = e[j] / (c->ascale[j] + rtol * (a > b ? a : b));
        sum += r * r;
    }
    const double *ev = e + DT_NDOF, ws = 1 / (atol * c->slip_scale);
    const double r2 = (ev[DT_TH2] - ev[DT_TH3]) * ws, r3 = (ev[DT_TH1] - ev[DT_TH3]) * ws;
    sum += r2 * r2 + r3 * r3;
    return sqrt(sum / (DT_NSTATE + 2));
}

static double sys_next_break(double t, void *vctx) {
    return dt_model_next_break(&((sys_ctx *)vctx)->m, t);
}

static void sys_segment(double ta, double tb, void *vctx) {
    sys_ctx *c = vctx;
    c->k = dt_model_mesh_stiffness(&c->m, 0.5 * (ta + tb));
}

/* ---- recording ---- */

enum { CHAIN_BLOCK = 32 };

typedef struct {
    const dt_model *m;
    dt_result *res;
    size_t next;
    double t_first, fs;
    const dt_run_hooks *hooks;
    double duration;
    dt_tsa_acc *tsa;              /* TSA points off the sample grid (tsa.c) */
    const struct step_ends *step; /* the step being observed, or NULL */
    size_t told;                  /* samples reported final (to samples) */
    int tell;                     /* report as the record fills (no noise to add at the end) */
    dt_samples_fn samples;        /* or NULL */
    void *sctx;
    unsigned char acc_interp[DT_NDOF]; /* acceleration from the interpolant's derivative */
    dt_model_clock *clock;             /* the recorder's own (its times are not the solver's) */
    dt_chain_rec *chain;               /* anti_alias 1: the record's chain, else NULL */
    double chain_t0, chain_t1;         /* the steps the chain (record and TSA) needs */
    double cv[2][DT_CHAIN_MAX_CH], cs[2][DT_CHAIN_MAX_CH]; /* channels at a step's ends */
    double prev_t1, prev_k;                                /* the last chained step's end */
    double (*block)[CHAIN_BLOCK];                          /* chain_emit's samples */
} recorder;

/* The chain's channels (dt_chain.h): Hermite 0..25 the states, then the signals below; the
 * derivative channels after them are the accelerations (of channels DT_NDOF..). */
enum {
    CH_STIFFNESS = DT_NSTATE,
    CH_FORCE,
    CH_PROFILE,
    CH_ENGINE,
    CH_CLUTCH2,
    CH_CLUTCH3,
    CH_FTX,
    CH_FTY,
    CH_NH
};
static const int chain_dsrc[DT_NDOF] = {13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25};
static const dt_chain_layout chain_layout = {CH_NH, DT_NDOF, chain_dsrc};

/* The accepted step being observed. Inside it, the acceleration of a coordinate under a
 * steep friction law (acc_interp) is the derivative of its velocity's Hermite interpolant:
 * f at the interpolated state would multiply the interpolation error of a slip by the
 * friction slope over the mass (up to ~3e7 1/s, the friction disc). The others are f at the
 * interpolated state, one order more accurate than the derivative where nothing amplifies.
 * y0 == NULL before the first step (f is exact there). */
typedef struct step_ends {
    double t0, t1;
    const double *y0, *f0, *y1, *f1;
} step_ends;

/* Every signal of MODEL.md 6 at (t, y), in the signal table's order; ctx is the recorder. */
static void signals_at(double t, const double *y, double *out, void *vctx) {
    const recorder *rec = vctx;
    const dt_model *m = rec->m;
    const step_ends *st = rec->step;
    double F[DT_NDOF];
    const double k = dt_model_mesh_stiffness(m, t);
    for (int j = 0; j < DT_NSTATE; j++)
        out[j] = y[j];
    double dy[DT_NSTATE];
    double te, e;
    dt_time_terms(m, rec->clock, t, &te, &e, NULL, NULL);
    dt_model_rhs_te(m, y, dy, k, te, e, F); /* the forces once, for f and the signals */
    for (int j = 0; j < DT_NDOF; j++)
        out[DT_SIG_ACC + j] = dy[DT_NDOF + j];
    if (st && st->y0) {
        double a[DT_NDOF];
        dt_hermite_deriv(DT_NDOF, st->t0, st->y0 + DT_NDOF, st->f0 + DT_NDOF, st->t1,
                         st->y1 + DT_NDOF, st->f1 + DT_NDOF, t, a);
        for (int j = 0; j < DT_NDOF; j++)
            if (rec->acc_interp[j]) out[DT_SIG_ACC + j] = a[j];
    }
    const double *q = y, *v = y + DT_NDOF;
    double lq = 0;
    for (int j = 0; j < DT_NDOF; j++)
        lq += m->L[j] * q[j];
    const double s2 = v[DT_TH2] - v[DT_TH3], s3 = v[DT_TH1] - v[DT_TH3];
    out[DT_SIG_DTE] = q[DT_TH12] + m->p.gear.Z21 / m->p.gear.Z12 * q[DT_TH21];
    out[DT_SIG_MESH_DEFLECTION] = lq - e;
    out[DT_SIG_MESH_STIFFNESS] = k;
    out[DT_SIG_MESH_FORCE] = k * (lq - e);
    out[DT_SIG_PROFILE_ERROR] = e;
    out[DT_SIG_ENGINE_TORQUE] = te;
    out[DT_SIG_CLUTCH_TORQUE2] = -F[DT_TH2]; /* F[theta2] = -Tf(d2), exactly */
    out[DT_SIG_CLUTCH_TORQUE3] = dt_model_friction(m, s3);
    out[DT_SIG_SLIP2] = s2;
    out[DT_SIG_SLIP3] = s3;
    out[DT_SIG_FTX] = F[DT_X1];
    out[DT_SIG_FTY] = F[DT_Y1];
}

/* The Hermite channels past the states at (t, y) with slope f (the state's, right or left
 * limit as the step end needs) on a piece of stiffness k: values v and time derivatives d. */
static void chain_extras(const recorder *rec, double t, const double *y, const double *f, double k,
                         double *v, double *d) {
    const dt_model *m = rec->m;
    double te, e, te_rate, e_rate;
    dt_time_terms(m, rec->clock, t, &te, &e, &te_rate, &e_rate);
    const double *q = y, *w = y + DT_NDOF, *a = f + DT_NDOF;
    const double lq = dt_dot_L(m, q), lv = dt_dot_L(m, w);
    v[CH_STIFFNESS] = k, d[CH_STIFFNESS] = 0;
    v[CH_FORCE] = k * (lq - e), d[CH_FORCE] = k * (lv - e_rate);
    v[CH_PROFILE] = e, d[CH_PROFILE] = e_rate;
    v[CH_ENGINE] = te, d[CH_ENGINE] = te_rate;
    const double s2 = w[DT_TH2] - w[DT_TH3], s3 = w[DT_TH1] - w[DT_TH3];
    double g2, g3;
    v[CH_CLUTCH2] = dt_model_friction_and_slope(m, s2, &g2);
    d[CH_CLUTCH2] = g2 * (a[DT_TH2] - a[DT_TH3]);
    v[CH_CLUTCH3] = dt_model_friction_and_slope(m, s3, &g3);
    d[CH_CLUTCH3] = g3 * (a[DT_TH1] - a[DT_TH3]);
    double gx, gy;
    v[CH_FTX] = dt_model_lateral(m, w[DT_X1] - w[DT_X2], &gx);
    d[CH_FTX] = gx * (a[DT_X1] - a[DT_X2]);
    v[CH_FTY] = dt_model_lateral(m, w[DT_Y1] - w[DT_Y2], &gy);
    d[CH_FTY] = gy * (a[DT_Y1] - a[DT_Y2]);
}

/* A chain frame into the 51 signals (dt_frame_fn; ctx is the model). */
static void chain_frame_signals(const double *w, double *sig, void *vctx) {
    const dt_model *m = vctx;
    for (int j = 0; j < DT_NSTATE; j++)
        sig[j] = w[j];
    for (int j = 0; j < DT_NDOF; j++)
        sig[DT_SIG_ACC + j] = w[CH_NH + j];
    const double *v = w + DT_NDOF;
    sig[DT_SIG_DTE] = w[DT_TH12] + m->p.gear.Z21 / m->p.gear.Z12 * w[DT_TH21];
    sig[DT_SIG_MESH_DEFLECTION] = dt_dot_L(m, w) - w[CH_PROFILE];
    sig[DT_SIG_MESH_STIFFNESS] = w[CH_STIFFNESS];
    sig[DT_SIG_MESH_FORCE] = w[CH_FORCE];
    sig[DT_SIG_PROFILE_ERROR] = w[CH_PROFILE];
    sig[DT_SIG_ENGINE_TORQUE] = w[CH_ENGINE];
    sig[DT_SIG_CLUTCH_TORQUE2] = w[CH_CLUTCH2];
    sig[DT_SIG_CLUTCH_TORQUE3] = w[CH_CLUTCH3];
    sig[DT_SIG_SLIP2] = v[DT_TH2] - v[DT_TH3];
    sig[DT_SIG_SLIP3] = v[DT_TH1] - v[DT_TH3];
    sig[DT_SIG_FTX] = w[CH_FTX];
    sig[DT_SIG_FTY] = w[CH_FTY];
}

/* Sample i of the record from the chain (dt_chain_emit_fn), in order: CHAIN_BLOCK samples of
 * every signal gathered, then copied out signal by signal (whole cache lines; one store per
 * signal and sample would land on 51 lines every sample). */
static void chain_emit(size_t i, const double *frame, void *vctx) {
    recorder *rec = vctx;
    double sig[DT_NSIGNALS];
    chain_frame_signals(frame, sig, (void *)rec->m);
    const size_t n = rec->res->n, b = i % CHAIN_BLOCK;
    for (int j = 0; j < DT_NSIGNALS; j++)
        rec->block[j][b] = sig[j];
    if (b + 1 < CHAIN_BLOCK && i + 1 < n) return;
    double *d = rec->res->data;
    for (int j = 0; j < DT_NSIGNALS; j++)
        memcpy(d + (size_t)j * n + (i - b), rec->block[j], (b + 1) * sizeof(double));
    rec->next = i + 1;
}

/* The friction channels (clutch torques, lateral forces) are steep functions of a slip, and the
 * lateral slips cross zero inside a step (the error norm does not refine there): where the
 * step's Hermite polynomial of one of them misses its value at the step's middle by more than
 * CHAIN_FRICTION_TOL of its scale, the step goes to the chain in halves (down to 1/16). */
#define CHAIN_FRICTION_TOL 1e-4
enum { CHAIN_SPLIT_DEPTH = 4 };

/* The friction channels' values at the middle of [ta, tb] inside the step st: their slips
 * from the velocities' Hermite polynomial there. */
static void chain_frictions(const recorder *rec, const step_ends *st, double tm, double *v) {
    const dt_model *m = rec->m;
    const double h = st->t1 - st->t0, s = (tm - st->t0) / h, s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = (s3 - 2 * s2 + s) * h;
    const double h01 = -2 * s3 + 3 * s2, h11 = (s3 - s2) * h;
    const int pairs[4][2] = {{DT_TH2, DT_TH3}, {DT_TH1, DT_TH3}, {DT_X1, DT_X2}, {DT_Y1, DT_Y2}};
    double dv[4];
    for (int c = 0; c < 4; c++) {
        const int a = DT_NDOF + pairs[c][0], b = DT_NDOF + pairs[c][1];
        dv[c] = h00 * (st->y0[a] - st->y0[b]) + h10 * (st->f0[a] - st->f0[b]) +
                h01 * (st->y1[a] - st->y1[b]) + h11 * (st->f1[a] - st->f1[b]);
    }
    v[0] = dt_model_friction(m, dv[0]);
    v[1] = dt_model_friction(m, dv[1]);
    v[2] = dt_model_lateral(m, dv[2], NULL);
    v[3] = dt_model_lateral(m, dv[3], NULL);
}

/* The part [ta, tb] of the accepted step [st->t0, st->t1] into the chain, channels at its ends
 * in (va, da) and (vb, db); halved while a friction channel is not cubic enough on it. */
static void chain_part(recorder *rec, const step_ends *st, double k, double ta, const double *va,
                       const double *da, double tb, const double *vb, const double *db, int depth) {
    const double h = tb - ta, tm = 0.5 * (ta + tb);
    double fr[4];
    if (depth < CHAIN_SPLIT_DEPTH && h > 0) {
        chain_frictions(rec, st, tm, fr);
        const double scale[4] = {rec->m->PAR * rec->m->p.clutch.mu_s,
                                 rec->m->PAR * rec->m->p.clutch.mu_s, rec->m->lat_force,
                                 rec->m->lat_force};
        int split = 0;
        for (int c = 0; c < 4 && !split; c++) {
            const int j = CH_CLUTCH2 + c;
            const double mid = 0.5 * (va[j] + vb[j]) + 0.125 * h * (da[j] - db[j]);
            split = fabs(mid - fr[c]) > CHAIN_FRICTION_TOL * scale[c];
        }
        if (split) {
            double ym[DT_NSTATE], vm[DT_CHAIN_MAX_CH], dm[DT_CHAIN_MAX_CH];
            dt_hermite(DT_NSTATE, st->t0, st->y0, st->f0, st->t1, st->y1, st->f1, tm, ym);
            dt_hermite_deriv(DT_NSTATE, st->t0, st->y0, st->f0, st->t1, st->y1, st->f1, tm, dm);
            chain_extras(rec, tm, ym, dm, k, vm, dm);
            memcpy(vm, ym, sizeof ym);
            chain_part(rec, st, k, ta, va, da, tm, vm, dm, depth + 1);
            chain_part(rec, st, k, tm, vm, dm, tb, vb, db, depth + 1);
            return;
        }
    }
    const dt_chain_step cs = {ta, tb, va, da, vb, db};
    dt_chain_rec_add(rec->chain, &cs);
    if (rec->tsa) dt_tsa_acc_chain_step(rec->tsa, &cs);
}

/* One accepted step into the chain: the record's and the TSA's. The channels at t0 are those
 * at the previous step's end unless k jumped there (or the steps do not join). */
static void chain_observe(recorder *rec, double t0, const double *y0, const double *f0, double t1,
                          const double *y1, const double *f1) {
    if (t1 <= rec->chain_t0 || t0 >= rec->chain_t1) return;
    const double k = dt_model_mesh_stiffness(rec->m, 0.5 * (t0 + t1));
    double *v0 = rec->cv[0], *d0 = rec->cs[0], *v1 = rec->cv[1], *d1 = rec->cs[1];
    if (t0 == rec->prev_t1 && k == rec->prev_k) {
        memcpy(v0 + DT_NSTATE, v1 + DT_NSTATE, (CH_NH - DT_NSTATE) * sizeof *v0);
        memcpy(d0 + DT_NSTATE, d1 + DT_NSTATE, (CH_NH - DT_NSTATE) * sizeof *d0);
    } else {
        chain_extras(rec, t0, y0, f0, k, v0, d0);
    }
    memcpy(v0, y0, DT_NSTATE * sizeof *v0);
    memcpy(d0, f0, DT_NSTATE * sizeof *d0);
    memcpy(v1, y1, DT_NSTATE * sizeof *v1);
    memcpy(d1, f1, DT_NSTATE * sizeof *d1);
    chain_extras(rec, t1, y1, f1, k, v1, d1);
    const step_ends st = {t0, t1, y0, f0, y1, f1};
    chain_part(rec, &st, k, t0, v0, d0, t1, v1, d1, 0);
    rec->prev_t1 = t1, rec->prev_k = k;
}

/* Before t = 0 (discard 0): the static state y held, every channel at its t = 0 value. */
static void chain_lead_in(recorder *rec, const double *y) {
    if (!(rec->chain_t0 < 0)) return;
    double f[DT_NSTATE] = {0};
    const double k = dt_model_mesh_stiffness(rec->m, 0);
    double *v = rec->cv[0], *d = rec->cs[0];
    chain_extras(rec, 0, y, f, k, v, d);
    memcpy(v, y, DT_NSTATE * sizeof *v);
    memset(d, 0, sizeof rec->cs[0]);
    const dt_chain_step st = {rec->chain_t0 - 1, 0, v, d, v, d};
    dt_chain_rec_add(rec->chain, &st);
}

static void record_sample(recorder *rec, size_t i, double t, const double *y) {
    const size_t n = rec->res->n;
    double *d = rec->res->data, sig[DT_NSIGNALS];
    signals_at(t, y, sig, rec);
    for (int j = 0; j < DT_NSIGNALS; j++)
        d[(size_t)j * n + i] = sig[j];
}

static double sample_time(const recorder *rec, size_t i) {
    return rec->t_first + (double)i / rec->fs;
}

static int observe(double t0, const double *y0, const double *f0, double t1, const double *y1,
                   const double *f1, void *vctx) {
    recorder *rec = vctx;
    if (rec->chain) {
        chain_observe(rec, t0, y0, f0, t1, y1, f1);
        if (rec->tell && rec->next >= rec->told + DT_SAMPLES_BATCH) {
            rec->told = rec->next;
            rec->samples(rec->res, rec->told, rec->sctx);
        }
        return 0;
    }
    const step_ends st = {t0, t1, y0, f0, y1, f1};
    rec->step = &st;
    double ys[DT_NSTATE];
    const double tol = 1e-12 * fmax(1.0, t1);
    while (rec->next < rec->res->n) {
        const double ts = sample_time(rec, rec->next);
        if (ts > t1 + tol) break;
        if (ts >= t0 - tol) {
            dt_hermite(DT_NSTATE, t0, y0, f0, t1, y1, f1, ts, ys);
            record_sample(rec, rec->next, ts, ys);
        }
        rec->next++;
    }
    if (rec->tsa) dt_tsa_acc_observe(rec->tsa, t0, y0, f0, t1, y1, f1, signals_at, rec);
    rec->step = NULL;
    if (rec->tell && rec->next >= rec->told + DT_SAMPLES_BATCH) {
        rec->told = rec->next;
        rec->samples(rec->res, rec->told, rec->sctx);
    }
    return 0;
}

static int progress_t(double t, void *vctx) {
    recorder *rec = vctx;
    if (rec->hooks && rec->hooks->progress)
        return rec->hooks->progress(fmin(1.0, t / rec->duration), rec->hooks->ctx);
    return 0;
}

/* Appends to a solver failure the likely cause, the fastest of the model's stiff couplings
 * (clutch faces on the friction disc, lateral friction on block 1, the mesh), and what to try. */
static void explain_failure(const dt_model *m, char *err, size_t errlen) {
    if (!err || !errlen) return;
    const dt_params *p = &m->p;
    const double clutch = p->clutch.mu_s * p->clutch.sigma * m->PAR * 2 / p->inertias.I3;
    const double lateral = m->lat_force / p->clutch.v_lat * (1 / p->masses.mb1 + 1 / p->masses.mb2);
    const double mesh = sqrt(2 * p->gear.ks * m->Rb12 * m->Rb12 / p->inertias.I12);
    const size_t used = strlen(err);
    if (clutch >= lateral && clutch >= mesh)
        snprintf(err + used, errlen - used,
                 "; the likely cause is a very stiff clutch law (clutch.sigma = %g s/rad: the "
                 "friction disc's time scale is %.2g s); try a smaller clutch.sigma, a tighter "
                 "solver.rtol and solver.atol (e.g. 1e-6), or a higher output.sample_rate",
                 p->clutch.sigma, 1 / clutch);
    else if (lateral >= mesh)
        snprintf(err + used, errlen - used,
                 "; the likely cause is a very sharp lateral clutch friction (clutch.v_lat = %g "
                 "m/s: time scale %.2g s); try a larger clutch.v_lat or a tighter solver.rtol "
                 "and solver.atol (e.g. 1e-6)",
                 p->clutch.v_lat, 1 / lateral);
    else
        snprintf(err + used, errlen - used,
                 "; the likely cause is a very stiff mesh (gear.ks = %g N/m: period %.2g s); "
                 "try a tighter solver.rtol and solver.atol or a higher output.sample_rate",
                 p->gear.ks, 2 * M_PI / mesh);
}

int dt_simulate(const dt_job *job, const dt_run_hooks *hooks, dt_result **out, char *err,
                size_t errlen) {
    return dt_simulate_told(job, hooks, NULL, NULL, out, err, errlen);
}

int dt_simulate_told(const dt_job *job, const dt_run_hooks *hooks, dt_samples_fn samples,
                     void *sctx, dt_result **out, char *err, size_t errlen) {
    *out = NULL;
    if (dt_job_check(job, NULL, NULL))
        return dt_seterr(err, errlen, DT_EINVAL, "invalid job (see dt_job_check)");
    const size_t n = dt_job_nsamples(job);
    if (hooks && hooks->max_samples && n > hooks->max_samples)
        return dt_seterr(err, errlen, DT_ETOOLARGE, "%zu samples exceed the limit of %zu", n,
                         hooks->max_samples);
    sys_ctx *c = calloc(1, sizeof *c);
    dt_result *res = calloc(1, sizeof *res);
    if (res) res->data = malloc((size_t)DT_NSIGNALS * n * sizeof(double));
    if (!c || !res || !res->data) {
        free(c);
        dt_result_free(res);
        return dt_seterr(err, errlen, DT_ENOMEM, "out of memory for %zu samples", n);
    }
    const double t_start = dt_wall_seconds();
    dt_model_init(&c->m, &job->params);
    dt_model_clock_init(&c->m, &c->clock);
    res->n = n;
    res->t0 = job->output.discard;
    res->fs = job->output.sample_rate;
    res->drift_torque = c->m.Td + c->m.Cbr - job->params.engine.Tp * c->m.Rb21 / c->m.Rb12;

    double y[DT_NSTATE];
    dt_model_initial_state(&c->m, y);
    /* error weights: one scale per kind of component, from the static state */
    double sx = 0, sth = 0;
    for (int i = 0; i < 6; i++)
        sx = fmax(sx, fabs(y[i]));
    for (int i = 6; i < DT_NDOF; i++)
        sth = fmax(sth, fabs(y[i]));
    if (!(sx > 0)) sx = 1e-6;
    if (!(sth > 0)) sth = 1e-4;
    const double wref = 2 * M_PI * c->m.fm;
    for (int i = 0; i < DT_NDOF; i++) {
        c->scale[i] = i < 6 ? sx : sth;
        c->scale[DT_NDOF + i] = wref * c->scale[i];
    }

    for (int i = 0; i < DT_NSTATE; i++)
        c->ascale[i] = job->solver.atol * c->scale[i];
    c->slip_scale = SLIP_SCALE / job->params.clutch.sigma;
    c->t_cached = NAN;
    dt_ode sys = {DT_NSTATE,      sys_rhs,     sys_dfdt, sys_lsetup, sys_lsolve,
                  sys_next_break, sys_segment, c,        c->scale,   sys_error_norm};
    recorder rec = {&c->m,
                    res,
                    0,
                    job->output.discard,
                    job->output.sample_rate,
                    hooks,
                    job->output.duration,
                    NULL,
                    NULL,
                    0,
                    0,
                    samples,
                    sctx,
                    {0},
                    NULL,
                    NULL,
                    0,
                    0,
                    {{0}},
                    {{0}},
                    NAN,
                    0,
                    NULL};
    double block[DT_NSIGNALS][CHAIN_BLOCK];
    rec.block = block;
    dt_model_clock rec_clock;
    dt_model_clock_init(&c->m, &rec_clock);
    rec.clock = &rec_clock;
    const int tell = samples != NULL;
    rec.tell = tell && !job->output.noise.on;
    /* friction rate (largest slope / mass) of each coordinate, against the sample rate */
    {
        const dt_params *p = &job->params;
        const double lat = c->m.lat_force / p->clutch.v_lat;
        const double cl = p->clutch.mu_s * p->clutch.sigma * c->m.PAR;
        const double rate[7][2] = {{DT_X1, lat / p->masses.mb1},     {DT_Y1, lat / p->masses.mb1},
                                   {DT_X2, lat / p->masses.mb2},     {DT_Y2, lat / p->masses.mb2},
                                   {DT_TH1, cl / p->inertias.I1},    {DT_TH2, cl / p->inertias.I2},
                                   {DT_TH3, 2 * cl / p->inertias.I3}};
        for (int j = 0; j < 7; j++)
            rec.acc_interp[(int)rate[j][0]] = rate[j][1] > 2 * M_PI * job->output.sample_rate;
    }
    const int aa = job->output.anti_alias;
    const int cells = job->output.chain_cells ? job->output.chain_cells : DT_CHAIN_CELLS;
    if (aa && cells != 4 && cells != 8 && cells != 16) {
        free(c);
        dt_result_free(res);
        return dt_seterr(err, errlen, DT_EINVAL, "output.chain_cells must be 4, 8 or 16, not %d",
                         cells);
    }
    double t_end = job->output.duration;
    if (aa) {
        rec.chain = dt_chain_rec_new(&chain_layout, res->t0, res->fs, n, cells, chain_emit, &rec);
        rec.tsa = dt_tsa_acc_new_chain(&job->params, res->t0, res->fs, n, !job->output.skip_tsa,
                                       &chain_layout, cells, chain_frame_signals, &c->m);
        if (rec.chain && rec.tsa) dt_tsa_acc_attach(rec.tsa, rec.chain);
        if (rec.chain) {
            rec.chain_t0 = dt_chain_rec_t_start(rec.chain);
            rec.chain_t1 = dt_chain_rec_t_stop(rec.chain);
            t_end = fmax(t_end, rec.chain_t1);
        }
    } else {
        rec.tsa = dt_tsa_acc_new(&job->params, res->t0, res->fs, n, !job->output.skip_tsa);
    }
    if (tell) {
        dt_tsa_acc_expose(rec.tsa, res);
        samples(res, 0, sctx);
    }
    if (!rec.tsa || (aa && !rec.chain)) {
        if (tell) samples(NULL, 0, sctx);
        memset(res->tsa, 0, sizeof res->tsa); /* exposed sums: the accumulator's */
        dt_tsa_acc_free(rec.tsa);
        dt_chain_rec_free(rec.chain);
        free(c);
        dt_result_free(res);
        return dt_seterr(err, errlen, DT_ENOMEM, "out of memory for the TSA");
    }
    dt_ode_opts opt = {0};
    opt.method = job->solver.method == DT_METHOD_RK4 ? 1 : 0;
    opt.rtol = job->solver.rtol;
    opt.atol = job->solver.atol;
    opt.max_steps = job->solver.max_steps;
    opt.cancel = hooks ? hooks->cancel : NULL;
    opt.progress = progress_t;
    opt.progress_ctx = &rec;
    if (opt.method == 1) {
        opt.h =
            job->solver.step > 0 ? job->solver.step : 2.5 / dt_modal_spectral_radius(&job->params);
        if (!(opt.h > 0) || !isfinite(opt.h)) {
            /* no stable step without the modes (LAPACK missing, or the system unsolvable):
             * say so rather than guess one */
            if (tell) samples(NULL, 0, sctx);
            memset(res->tsa, 0, sizeof res->tsa); /* exposed sums: the accumulator's */
            dt_tsa_acc_free(rec.tsa);
            dt_chain_rec_free(rec.chain);
            free(c);
            dt_result_free(res);
            return dt_seterr(err, errlen, DT_ESOLVER,
                             "solver.method rk4 without solver.step takes its step from the "
                             "modal analysis, which failed; give solver.step (s)");
        }
    } else {
        opt.hmax = 1.0 / job->output.sample_rate;
    }
    if (rec.chain)
        chain_lead_in(&rec, y);
    else if (rec.t_first == 0)
        record_sample(&rec, rec.next++, 0, y);
    dt_ode_stats st;
    int rc = dt_ode_solve(&sys, 0, t_end, y, &opt, observe, &rec, &st, err, errlen);
    if (rc == DT_OK && rec.next < n)
        rc = dt_seterr(err, errlen, DT_ESOLVER, "only %zu of %zu samples recorded", rec.next, n);
    if (rc == DT_ESOLVER) explain_failure(&c->m, err, errlen);
    res->stats.steps = st.steps;
    res->stats.rejected = st.rejected;
    res->stats.rhs_evals = st.rhs_evals;
    res->stats.jac_evals = st.jac_evals;
    res->stats.method = job->solver.method;
    res->stats.step_used = opt.method == 1 ? opt.h : t_end / (double)(st.steps ? st.steps : 1);
    memset(res->tsa, 0, sizeof res->tsa); /* exposed sums: the accumulator's until finished */
    if (rc == DT_OK && dt_tsa_acc_finish(rec.tsa, res, &job->output.noise) != 0)
        rc = dt_seterr(err, errlen, DT_ESOLVER, "the run missed TSA points");
    dt_tsa_acc_free(rec.tsa);
    dt_chain_rec_free(rec.chain);
    res->stats.wall_seconds = dt_wall_seconds() - t_start;
    free(c);
    if (tell) samples(rc == DT_OK ? res : NULL, rc == DT_OK ? n : 0, sctx);
    if (rc != DT_OK) {
        dt_result_free(res);
        return rc;
    }
    *out = res;
    return DT_OK;
}
