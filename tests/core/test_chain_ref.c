/* test_chain_ref: the measurement chain of issue 22 (DIAGNOSTICS.md 8) judged by the
 * band-limited reference of chain_ref.h, which shares no code with it (public API only).
 * Cases: healthy and local (tooth 7) at 800, 777 (fs/f not whole) and 2300 rpm, fs 20 kHz,
 * defaults otherwise. Modes (one ctest each):
 *   closed  the reference's order-domain step on a closed form: a synthetic acceleration with
 *           two jumps per turn and a drift (V not periodic), its exact Fourier series, sampled
 *           at N' points that are no multiple of N: the band-limited TSA of A and of V;
 *   self    the reference converges: at 40x against 20x, every TSA indicator (fm0 fm4 na4 nb4
 *           m6a m8a er ser) of the 13 accelerations, 13 velocities and dte, both shafts, within
 *           TOL_IND, the damaged tooth found by y2_ddot and dte, each acceleration's mean
 *           (c_0 = f*(V(1)-V(0)), the drift) against the 40x record's velocity at the first
 *           turn's start and the last one's end, and the record's lines below 0.45 fs (the
 *           accelerations' as 2 pi f times the velocity's line) at 20x within TOL_LINE of 40x;
 *   chain   the default run (anti_alias 1) against the 40x reference, the same checks, the
 *           record's own lines against the 40x record's: fails until the chain is in the core
 *           (today's run is the point-sampled one: at 777 rpm y2_ddot finds tooth 17);
 *   table   (no checks) the table: y2_ddot fm4 and tooth today (anti_alias 0) and
 *           band-limited, and the worst indicator error of the default run.
 * An indicator is checked where the reference defines it: no NaN, and its denominator not
 * ~0/0 (the part it divides by at least REL_DEF of the TSA's rms: below that a component is
 * at the solver's error, rtol 1e-5, and its ratio means nothing). */
#include "chain_ref.h"
#include "dt_diag.h"
#include "dt_sim.h"
#include "dt_spectrum.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Tolerances. The reference's own convergence (self, 6 cases, 2592 indicators each way):
 * 20x vs 40x worst 0.56 % (x3_dot ser, 2300 rpm; 0.26 % at most for an acceleration), 25x vs
 * 50x worst 0.08 % (healthy 800, 777, 2300); lines 20x vs 40x worst 0.09 % (22fm at 800 rpm,
 * the velocity's fold ~(f/fs')^2). So the 40x reference is good to ~0.3 % and ~0.05 %: a
 * tenth of each bound or less. */
#define TOL_IND 0.03  /* TSA indicators: "within a few percent" */
#define TOL_LINE 0.01 /* record lines below 0.45 fs */
#define REL_DEF 1e-4  /* a denominator below this fraction of the TSA's rms: ~0/0, not checked */
#define LINE_REL 1e-3 /* lines at least this fraction of the signal's highest */
#define LINE_PEAKS 20

typedef struct {
    const char *name;
    dt_scenario sc;
    double rpm;
} case_t;
static const case_t cases[] = {
    {"healthy 800", DT_HEALTHY, 800},   {"local 800", DT_LOCAL, 800},
    {"healthy 777", DT_HEALTHY, 777},   {"local 777", DT_LOCAL, 777},
    {"healthy 2300", DT_HEALTHY, 2300}, {"local 2300", DT_LOCAL, 2300},
};
enum { NCASES = sizeof cases / sizeof cases[0], LOCAL_TOOTH = 7 };

static void case_job(const case_t *c, dt_job *job) {
    dt_job_default(job);
    dt_params_scenario(&job->params, c->sc);
    job->params.engine.speed_rpm = c->rpm;
    if (c->sc == DT_LOCAL) job->params.defects.local.tooth = LOCAL_TOOTH;
}

/* ---- closed form ---- */

/* A(phi) = a0 + [alpha <= phi < beta] (two jumps a turn), V = V0 + (1/f) int_0^phi A: not
 * periodic (V(1) - V(0) = (a0 + beta - alpha)/f). Exact orders:
 *   c_m(q) = (e^{-2 pi i m alpha} - e^{-2 pi i m beta}) / (2 pi i m),  c_0(q) = beta - alpha
 *   c_m(A) = c_m(q) (m >= 1),  c_0(A) = a0 + beta - alpha
 *   c_m(V) = (1/f) [a0 i/(2 pi m) + (c_m(q) - (beta - alpha))/(2 pi i m)]   (m >= 1)
 *   c_0(V) = V0 + (1/f) [a0/2 + (beta - alpha)^2/2 + (beta - alpha)(1 - beta)] */
typedef struct {
    double a0, alpha, beta, V0, f;
} square;

static double sq_A(const square *q, double x) {
    return q->a0 + (x >= q->alpha && x < q->beta);
}
static double sq_V(const square *q, double x) {
    const double Q = fmin(fmax(x - q->alpha, 0), q->beta - q->alpha);
    return q->V0 + (q->a0 * x + Q) / q->f;
}

/* The exact band-limited N-point signal (orders |m| < N/2) of A (diff) or V. */
static void sq_band(const square *q, int diff, size_t N, double *out) {
    const size_t M = (N - 1) / 2;
    const double w = q->beta - q->alpha;
    double *re = malloc((M + 1) * sizeof *re), *im = malloc((M + 1) * sizeof *im);
    re[0] = diff ? q->a0 + w : q->V0 + (q->a0 / 2 + w * w / 2 + w * (1 - q->beta)) / q->f;
    im[0] = 0;
    for (size_t m = 1; m <= M; m++) {
        const double tm = 2 * M_PI * (double)m;
        /* c_m(q) = (e^{-i tm alpha} - e^{-i tm beta}) / (i tm) */
        const double nr = cos(tm * q->alpha) - cos(tm * q->beta);
        const double ni = -sin(tm * q->alpha) + sin(tm * q->beta);
        const double cr = ni / tm, ci = -nr / tm; /* (nr + i ni) / (i tm) */
        if (diff) {
            re[m] = cr, im[m] = ci;
        } else { /* (1/f) [a0 i/tm + (c - w)/(i tm)] */
            re[m] = (ci / tm) / q->f;
            im[m] = (q->a0 / tm - (cr - w) / tm) / q->f;
        }
    }
    for (size_t k = 0; k < N; k++) {
        double s = re[0];
        for (size_t m = 1; m <= M; m++) {
            const double ph = 2 * M_PI * (double)((m * k) % N) / (double)N;
            s += 2 * (re[m] * cos(ph) - im[m] * sin(ph));
        }
        out[k] = s;
    }
    free(re), free(im);
}

static void test_closed(void) {
    /* 777 rpm's sizes: N = round(20000/12.95) = 1544, N' = round(40*20000/12.95) = 61776 */
    const square q = {0.3, 0.123456, 0.654321, 2.5, 777.0 / 60};
    const size_t N = 1544, Np = 61776;
    double *v = malloc(Np * sizeof *v), *a = malloc(Np * sizeof *a);
    double *got = malloc(N * sizeof *got), *want = malloc(N * sizeof *want);
    for (size_t k = 0; k < Np; k++) {
        const double x = (double)k / (double)Np;
        v[k] = sq_V(&q, x);
        a[k] = sq_A(&q, x);
    }
    for (int diff = 0; diff < 2; diff++) {
        CHECK(chain_ref_band_limit(v, a, Np, q.f, diff, N, got) == 0);
        sq_band(&q, diff, N, want);
        double err = 0, scale = 0, mean = 0;
        for (size_t k = 0; k < N; k++)
            mean += want[k] / (double)N;
        for (size_t k = 0; k < N; k++) {
            err = fmax(err, fabs(got[k] - want[k]));
            scale = fmax(scale, fabs(want[k] - mean));
        }
        /* alias of W's 1/m^2 tail: ~ (N/2)/N'^2 of A's unit jump per order, summed over N/2
         * orders: ~ (N/2N')^2 ~ 2e-4 of the jump; the jump is ~1 of scale */
        printf("closed form %s: worst |error| %.3g of %.3g\n", diff ? "A (differentiated)" : "V",
               err, scale);
        CHECK_MSG(err <= 1e-3 * scale, "%s: worst error %.3g of %.3g", diff ? "A" : "V", err,
                  scale);
    }
    /* the jump of A on the last point (beta in the last 1/N' of the turn): V(1) is then
     * carried on by the value after the jump; the error is at most one point's drift */
    free(v), free(a), free(got), free(want);
}

/* ---- indicators ---- */

enum { I_FM0, I_FM4, I_NA4, I_NB4, I_M6A, I_M8A, I_ER, I_SER, NIND };
static const char *const ind_name[NIND] = {"fm0", "fm4", "na4", "nb4", "m6a", "m8a", "er", "ser"};

typedef struct {
    dt_tsa_indicators ind;
    double v[NIND];
    unsigned char defined[NIND];
} analysed;

static double rms_of(const double *x, size_t n) {
    double m = 0, s = 0;
    for (size_t i = 0; i < n; i++)
        m += x[i];
    m /= (double)n;
    for (size_t i = 0; i < n; i++)
        s += (x[i] - m) * (x[i] - m);
    return sqrt(s / (double)n);
}

static void analyse(const double *s, size_t N, int Z, double fe, long R, analysed *o) {
    dt_diag_plan *p = dt_diag_plan_new(N);
    double *g = malloc(N * sizeof *g), *e = malloc(N * sizeof *e), *d = malloc(N * sizeof *d);
    double *amp = malloc((N / 2 + 1) * sizeof *amp);
    dt_tsa_analyse(p, s, Z, fe, R, g, e, d, amp, &o->ind);
    const dt_tsa_indicators *x = &o->ind;
    const double v[NIND] = {x->fm0, x->fm4, x->na4, x->nb4, x->m6a, x->m8a, x->er, x->ser};
    memcpy(o->v, v, sizeof v);
    const double rs = rms_of(s, N), floor_ = REL_DEF * rs;
    const size_t H = (N / 2 - 1) / (size_t)Z;
    double mesh = 0, side = 0;
    for (size_t h = 1; h <= H; h++)
        mesh += amp[h * (size_t)Z];
    for (int j = 1; j <= 6; j++)
        side += amp[(size_t)Z + (size_t)j] + (Z - j >= 1 ? amp[(size_t)(Z - j)] : 0);
    const double rd = rms_of(d, N), re = rms_of(e, N), rg = rms_of(g, N), aZ = amp[Z];
    const int ok[NIND] = {mesh > floor_,
                          rd > floor_,
                          re > floor_,
                          aZ > floor_ && side > floor_,
                          rd > floor_,
                          rd > floor_,
                          rd > floor_ && rg > floor_,
                          aZ > floor_ && side > floor_};
    for (int i = 0; i < NIND; i++)
        o->defined[i] = (unsigned char)(x->ok && rs > 0 && isfinite(v[i]) && ok[i]);
    free(g), free(e), free(d), free(amp);
    dt_diag_plan_free(p);
}

typedef struct {
    double worst;
    char where[160];
    int checked, failed;
} tally;

static void note(tally *t, double err, const char *what, double tol, double got, double want) {
    t->checked++;
    if (!(err <= tol)) t->failed++;
    if (!(err <= t->worst) || isnan(err)) {
        t->worst = isnan(err) ? INFINITY : err;
        snprintf(t->where, sizeof t->where, "%s (%.6g, want %.6g)", what, got, want);
    }
}

/* Every defined indicator of the covered signals of got (TSA sets of res, or a reference)
 * against ref, both shafts. */
static void compare_indicators(const char *label, const dt_job *job, const chain_ref_tsa *got,
                               const chain_ref_tsa *want, tally *t, int verbose) {
    dt_kinematics kin;
    dt_kinematics_of(&job->params, &kin);
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const chain_ref_tsa *g = &got[h], *w = &want[h];
        CHECK_MSG(g->data && w->data && g->points == w->points && g->revolutions == w->revolutions,
                  "%s %s: TSA present and of the same points and revolutions", label,
                  dt_shaft_name(h));
        if (!g->data || !w->data || g->points != w->points) continue;
        const double fe = kin.fe / w->f;
        for (int s = 0; s < DT_NSIGNALS; s++) {
            if (!chain_ref_covers(s)) continue;
            analysed ag, aw;
            analyse(g->data + (size_t)s * g->points, g->points, g->Z, fe, g->revolutions, &ag);
            analyse(w->data + (size_t)s * w->points, w->points, w->Z, fe, w->revolutions, &aw);
            for (int i = 0; i < NIND; i++) {
                if (!aw.defined[i]) continue;
                const double err = fabs(ag.v[i] - aw.v[i]) / fabs(aw.v[i]);
                char what[80];
                snprintf(what, sizeof what, "%s %s %s", dt_signal_table()[s].name, dt_shaft_name(h),
                         ind_name[i]);
                note(t, err, what, TOL_IND, ag.v[i], aw.v[i]);
                if (!(err <= TOL_IND) && verbose)
                    fprintf(stderr, "  %s: %s %.6g, reference %.6g (%.2f %%)\n", label, what,
                            ag.v[i], aw.v[i], 100 * err);
            }
        }
    }
}

/* The indicators of signal s on the TSA set t. */
static dt_tsa_indicators ind_of(const dt_job *job, const chain_ref_tsa *t, int s) {
    dt_kinematics kin;
    dt_kinematics_of(&job->params, &kin);
    analysed a;
    analyse(t->data + (size_t)s * t->points, t->points, t->Z, kin.fe / t->f, t->revolutions, &a);
    return a.ind;
}

static void check_tooth(const char *label, const case_t *c, const dt_job *job,
                        const chain_ref_tsa *pinion) {
    if (c->sc != DT_LOCAL) return;
    const int sig[2] = {dt_signal_find("y2_ddot"), DT_SIG_DTE};
    for (int i = 0; i < 2; i++) {
        const int k = ind_of(job, pinion, sig[i]).tooth;
        CHECK_MSG(k == LOCAL_TOOTH || k == LOCAL_TOOTH + 1,
                  "%s %s: %s finds tooth %d, the damage is on tooth %d (pitch %d or %d)", label,
                  c->name, dt_signal_table()[sig[i]].name, k, LOCAL_TOOTH, LOCAL_TOOTH,
                  LOCAL_TOOTH + 1);
    }
}

/* A result's TSA sets as chain_ref_tsa (borrowed data). */
static void tsa_view(const dt_result *r, chain_ref_tsa out[DT_NSHAFTS]) {
    for (int h = 0; h < DT_NSHAFTS; h++)
        out[h] = (chain_ref_tsa){r->tsa[h].f, r->tsa[h].Z, r->tsa[h].points, r->tsa[h].revolutions,
                                 r->tsa[h].data};
}

/* ---- record lines ---- */

/* The frequency of a Hann line peaking at bin k (a_k / a_{k+-1} = (2 - d)/(1 + d) for a line
 * d bins from k towards its larger neighbour). */
static double hann_line_freq(const double *amp, size_t nb, size_t k, double df) {
    const double l = k > 0 ? amp[k - 1] : 0, r = k + 1 < nb ? amp[k + 1] : 0;
    const double side = fmax(l, r), rho = side > 0 ? amp[k] / side : INFINITY;
    const double d = isfinite(rho) ? (2 - rho) / (1 + rho) : 0;
    return ((double)k + (r >= l ? d : -d)) * df;
}

/* A record's Hann spectra on the job's bins (nb, df): DT_NSIGNALS rows, those of the covered
 * signals set (vel_only: the velocities and dte alone, what a point-sampled high-rate record
 * answers for). So the checks keep these, not a 40x record of 300 MB. */
typedef struct {
    size_t nb;
    double df;
    double *amp;
} line_spectra;

static int line_spectra_of(const dt_result *rec, const dt_job *job, int vel_only, line_spectra *o) {
    const size_t nj = dt_job_nsamples(job), nr = dt_spectrum_bins(rec->n);
    o->nb = dt_spectrum_bins(nj);
    o->df = job->output.sample_rate / (double)dt_fft_len(nj);
    o->amp = calloc((size_t)DT_NSIGNALS * o->nb, sizeof *o->amp);
    const double dfr = rec->fs / (double)dt_fft_len(rec->n);
    CHECK_MSG(fabs(dfr - o->df) <= 1e-9 * o->df && nr >= o->nb, "the same bins (%g Hz, %g Hz)", dfr,
              o->df);
    double *a = malloc(nr * sizeof *a);
    dt_spectrum_plan *p = dt_spectrum_plan_new(rec->n);
    for (int s = 0; s < DT_NSIGNALS; s++) {
        const int acc = s >= DT_SIG_ACC && s < DT_SIG_ACC + 13;
        if (!chain_ref_covers(s) || (vel_only && acc)) continue;
        dt_spectrum_exec(p, dt_result_signal(rec, s), DT_WIN_HANN, a);
        memcpy(o->amp + (size_t)s * o->nb, a, o->nb * sizeof *a);
    }
    dt_spectrum_plan_free(p);
    free(a);
    return fabs(dfr - o->df) <= 1e-9 * o->df && nr >= o->nb ? 0 : -1;
}

/* The lines below 0.45 fs of got against the high-rate velocity spectra want: velocities and
 * dte line for line, accelerations against 2 pi f times their velocity's line (got's own
 * acceleration spectra, or with acc_from_vel 2 pi f times got's velocity's line too). The
 * lines: the reference spectrum's labelled peaks, at least LINE_REL of its highest. */
static void compare_lines(const char *label, const dt_job *job, const line_spectra *got,
                          int acc_from_vel, const line_spectra *want, tally *t, int verbose) {
    dt_kinematics kin;
    dt_kinematics_of(&job->params, &kin);
    const size_t nb = want->nb;
    const double df = want->df;
    double *r = malloc(nb * sizeof *r);
    dt_peak pk[LINE_PEAKS];
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (!chain_ref_covers(s)) continue;
        const int acc = s >= DT_SIG_ACC && s < DT_SIG_ACC + 13;
        const int from_vel = acc && acc_from_vel;
        const double *a = got->amp + (size_t)(from_vel ? s - 13 : s) * nb;
        const double *v = want->amp + (size_t)(acc ? s - 13 : s) * nb;
        for (size_t k = 0; k < nb; k++) /* the reference, for the peaks' places */
            r[k] = acc ? 2 * M_PI * (double)k * df * v[k] : v[k];
        const size_t np = dt_spectrum_peaks(r, nb, df, df, 0.45 * job->output.sample_rate, &kin,
                                            LINE_REL, pk, LINE_PEAKS);
        for (size_t i = 0; i < np; i++) {
            if (!pk[i].label[0]) continue;
            const size_t k = (size_t)llround(pk[i].freq / df);
            const double fl = hann_line_freq(v, nb, k, df);
            const double w = acc ? 2 * M_PI * fl * v[k] : v[k];
            const double g = from_vel ? 2 * M_PI * fl * a[k] : a[k];
            const double err = fabs(g - w) / w;
            char what[80];
            snprintf(what, sizeof what, "%s line %s %.2f Hz", dt_signal_table()[s].name,
                     pk[i].label, fl);
            note(t, err, what, TOL_LINE, g, w);
            if (!(err <= TOL_LINE) && verbose)
                fprintf(stderr, "  %s: %s %.6g, reference %.6g (%.2f %%)\n", label, what, g, w,
                        100 * err);
        }
    }
    free(r);
}

static void report(const char *label, const char *what, const tally *t, double tol) {
    printf("%-13s %-28s %4d checked, %3d over %.0f %%, worst %7.3f %%: %s\n", label, what,
           t->checked, t->failed, 100 * tol, 100 * t->worst, t->where);
    CHECK_MSG(t->failed == 0, "%s %s: %d of %d over %.0f %% (worst %.3f %%: %s)", label, what,
              t->failed, t->checked, 100 * tol, 100 * t->worst, t->where);
}

static dt_result *run(const dt_job *job) {
    dt_result *r = NULL;
    char err[256];
    const int rc = dt_simulate(job, NULL, &r, err, sizeof err);
    CHECK_MSG(rc == DT_OK, "%s", err);
    return r;
}

/* v of the high-rate record at time t: the cubic Hermite of the samples around it and their
 * derivatives (the acceleration record sa), exact on a sample. */
static double record_at(const dt_result *hi, int sv, int sa, double t) {
    const double u = (t - hi->t0) * hi->fs, tau = 1 / hi->fs;
    size_t i = (size_t)fmax(0, floor(u));
    if (i + 1 >= hi->n) i = hi->n - 2;
    const double x = u - (double)i, x2 = x * x, x3 = x2 * x;
    const double *v = dt_result_signal(hi, sv), *a = dt_result_signal(hi, sa);
    return (2 * x3 - 3 * x2 + 1) * v[i] + (x3 - 2 * x2 + x) * tau * a[i] +
           (-2 * x3 + 3 * x2) * v[i + 1] + (x3 - x2) * tau * a[i + 1];
}

/* c_0(A) of each acceleration's synchronous average over the reference's turns, per shaft:
 * f (V(1) - V(0)) = f (v(t_end) - v(t_start)) / R, the velocity's drift read from the
 * high-rate record at the first turn's start and the last one's end (NaN: no TSA). */
typedef struct {
    double c0[DT_NSHAFTS][13];
} drifts;

static void drifts_of(const chain_ref *r, drifts *o) {
    const dt_result *hi = r->hi;
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const chain_ref_tsa *t = &r->tsa[h];
        long first = 0;
        const long R = dt_tsa_revolutions(t->f, hi->t0, hi->fs, hi->n, &first);
        const double ts = (double)first / t->f, te = (double)(first + R) / t->f;
        for (int j = 0; j < 13; j++) {
            const int sv = DT_SIG_VEL + j, sa = DT_SIG_ACC + j;
            o->c0[h][j] =
                t->data && R == t->revolutions
                    ? t->f * (record_at(hi, sv, sa, te) - record_at(hi, sv, sa, ts)) / (double)R
                    : NAN;
        }
    }
}

/* The mean of each acceleration's band-limited TSA (tsa: the reference's or a run's) against
 * the drift: an independent answer for the order the integration by parts adds. */
static void check_means(const char *label, const chain_ref_tsa tsa[DT_NSHAFTS], const drifts *d) {
    double worst = 0;
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const chain_ref_tsa *t = &tsa[h];
        if (!t->data || isnan(d->c0[h][0])) continue;
        for (int j = 0; j < 13; j++) {
            const int sa = DT_SIG_ACC + j;
            const double *a = t->data + (size_t)sa * t->points;
            double ma = 0;
            for (size_t k = 0; k < t->points; k++)
                ma += a[k] / (double)t->points;
            const double rel = fabs(ma - d->c0[h][j]) / rms_of(a, t->points);
            worst = fmax(worst, rel);
            CHECK_MSG(rel <= 1e-4, "%s %s %s: mean %.6g, from the record %.6g (%.2g of the rms)",
                      label, dt_signal_table()[sa].name, dt_shaft_name(h), ma, d->c0[h][j], rel);
        }
    }
    printf("%-13s %-28s worst %.2g of the rms\n", label, "acceleration means (drift)", worst);
}

/* The reference at mult x, its record's velocity spectra and drifts kept, the record freed. */
static int reference(const dt_job *job, int mult, chain_ref *r, line_spectra *ls, drifts *d) {
    char err[256];
    const int rc = chain_ref_make(job, mult, 1, r, err, sizeof err);
    CHECK_MSG(rc == 0, "%s", err);
    ls->amp = NULL;
    if (rc) return -1;
    drifts_of(r, d);
    const int ok = line_spectra_of(r->hi, job, 1, ls);
    dt_result_free(r->hi);
    r->hi = NULL;
    return ok;
}

/* self: the reference at hi x (40) against lo x (20), and the lo x record's lines. */
static void test_self(const case_t *c, int lo, int hi, int verbose) {
    dt_job job;
    case_job(c, &job);
    chain_ref rh, rl;
    line_spectra sh, sl;
    drifts dh, dl;
    const int a = reference(&job, hi, &rh, &sh, &dh), b = reference(&job, lo, &rl, &sl, &dl);
    if (a == 0 && b == 0) {
        tally ti = {0, "", 0, 0}, tl = {0, "", 0, 0};
        compare_indicators(c->name, &job, rl.tsa, rh.tsa, &ti, verbose);
        char what[64];
        snprintf(what, sizeof what, "TSA indicators %dx vs %dx", lo, hi);
        report(c->name, what, &ti, TOL_IND);
        check_means(c->name, rh.tsa, &dh);
        check_tooth("reference hi", c, &job, &rh.tsa[DT_SHAFT_PINION]);
        check_tooth("reference lo", c, &job, &rl.tsa[DT_SHAFT_PINION]);
        /* the reference's own answer for the lines: 2 pi f times the point-sampled velocity's
         * line (its fold ~(f/fs')^2), at lo x against hi x */
        compare_lines(c->name, &job, &sl, 1, &sh, &tl, verbose);
        snprintf(what, sizeof what, "record lines %dx vs %dx", lo, hi);
        report(c->name, what, &tl, TOL_LINE);
    }
    free(sh.amp), free(sl.amp);
    chain_ref_free(&rh);
    chain_ref_free(&rl);
}

/* chain: the default run against the 40x reference. */
static void test_chain(const case_t *c, int verbose) {
    dt_job job;
    case_job(c, &job);
    chain_ref ref;
    line_spectra sr, sj = {0, 0, NULL};
    drifts dr;
    const int a = reference(&job, 40, &ref, &sr, &dr);
    dt_result *res = a == 0 ? run(&job) : NULL;
    if (res && line_spectra_of(res, &job, 0, &sj) == 0) {
        chain_ref_tsa got[DT_NSHAFTS];
        tsa_view(res, got);
        tally ti = {0, "", 0, 0}, tl = {0, "", 0, 0};
        compare_indicators(c->name, &job, got, ref.tsa, &ti, verbose);
        report(c->name, "TSA indicators vs reference", &ti, TOL_IND);
        check_tooth("default run", c, &job, &got[DT_SHAFT_PINION]);
        check_means(c->name, got, &dr);
        compare_lines(c->name, &job, &sj, 0, &sr, &tl, verbose);
        report(c->name, "record lines vs 40x", &tl, TOL_LINE);
    }
    free(sr.amp), free(sj.amp);
    dt_result_free(res);
    chain_ref_free(&ref);
}

/* table: the issue's, y2_ddot fm4 and tooth today and band-limited, and the worst error. */
static void print_table(const case_t *c) {
    dt_job job, j0;
    case_job(c, &job);
    j0 = job;
    j0.output.anti_alias = 0;
    chain_ref ref;
    char err[256];
    if (chain_ref_make(&job, 40, 0, &ref, err, sizeof err)) {
        printf("%s: %s\n", c->name, err);
        return;
    }
    dt_result *r0 = run(&j0), *r1 = run(&job);
    if (!r0 || !r1) return;
    const int y2 = dt_signal_find("y2_ddot");
    chain_ref_tsa t0[DT_NSHAFTS], t1[DT_NSHAFTS];
    tsa_view(r0, t0);
    tsa_view(r1, t1);
    tally w0 = {0, "", 0, 0}, w1 = {0, "", 0, 0};
    compare_indicators("", &job, t0, ref.tsa, &w0, 0);
    compare_indicators("", &job, t1, ref.tsa, &w1, 0);
    const chain_ref_tsa *p0 = &t0[0], *pr = &ref.tsa[0], *p1 = &t1[0];
    printf("%-13s | aa0 %6.2f . %2d | ref %6.2f . %2d | aa1 %6.2f . %2d | worst aa0 %8.1f %% "
           "(%s) | worst aa1 %8.1f %% (%s)\n",
           c->name, ind_of(&job, p0, y2).fm4, c->sc == DT_LOCAL ? ind_of(&job, p0, y2).tooth : -1,
           ind_of(&job, pr, y2).fm4, c->sc == DT_LOCAL ? ind_of(&job, pr, y2).tooth : -1,
           ind_of(&job, p1, y2).fm4, c->sc == DT_LOCAL ? ind_of(&job, p1, y2).tooth : -1,
           100 * w0.worst, w0.where, 100 * w1.worst, w1.where);
    fflush(stdout);
    dt_result_free(r0);
    dt_result_free(r1);
    chain_ref_free(&ref);
}

int main(int argc, char **argv) {
    const char *mode = argc > 1 ? argv[1] : "closed";
    const int verbose = getenv("CHAIN_REF_VERBOSE") != NULL;
    if (!strcmp(mode, "closed")) {
        test_closed();
    } else if (!strcmp(mode, "self") || !strcmp(mode, "chain") || !strcmp(mode, "table")) {
        for (int i = 0; i < NCASES; i++) {
            if (argc > 2 && !strstr(cases[i].name, argv[2])) continue; /* e.g. "777" */
            if (mode[0] == 's') /* self [CASE [LO HI]]: 20x against 40x by default */
                test_self(&cases[i], argc > 4 ? atoi(argv[3]) : 20, argc > 4 ? atoi(argv[4]) : 40,
                          verbose);
            if (mode[0] == 'c') test_chain(&cases[i], verbose);
            if (mode[0] == 't') print_table(&cases[i]);
        }
    } else {
        fprintf(stderr, "usage: test_chain_ref closed | self [CASE [LO HI]] | chain [CASE] | "
                        "table [CASE]\n");
        return 2;
    }
    return test_summary("test_chain_ref");
}
