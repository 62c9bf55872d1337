/* api_detect (DIAGNOSTICS.md 7) on synthetic data whose answers are known independently:
 * - the sensor classes: 6 accelerometers, 6 proximity probes, 9 encoder channels, 30 internal;
 * - Mann-Whitney and the median on constructed samples (exact U with ties);
 * - rms of a sinusoid under noise at 0 dB: change_db = 10 log10((rms_j^2 + s^2)/(rms_b^2 +
 *   s^2)) with s^2 = sigma^2 (L-1)/L (the mean removed), sigma = rms_b (0 dB); at 200 dB the
 *   noise-free ratio; auc against the normal-theory P(X_j > X_b) of the sums of squares
 *   (mean E + (L-1) sigma^2, variance 4 sigma^2 E + 2 (L-1) sigma^4);
 * - a TSA with a local pulse against a pure mesh tone: er's median against sqrt((sum d_c^2 +
 *   D st^2)/(sum g_c^2 + G st^2)) (d_c, g_c by a naive DFT here; D, G the degrees of freedom
 *   of the difference and regular bins; st = sigma/sqrt(R)), auc 1 and detected; the
 *   baseline's fm4 and na4 of pure noise near the Gaussian 3, m6a near 15;
 * - same input, same bytes; a signal carrying its own noise: one draw, never detected, ranked
 *   after the signals with draws; channels measured / all;
 * - four threads comparing records of two lengths at once (the cached noise banks replaced
 *   under each other) give each the bytes of the same comparison made alone. */
#include "api_detect.h"
#include "test.h"
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

enum { L = 20000, N = 600, Z = 20, R = 10 };
static const int S = DT_SIG_DTE;

static api_detect_kin kin(void) {
    api_detect_kin k = {{Z, 30}, {2, 3}, 20000, 20000.0 / N, {200, 600}};
    return k;
}

static double get(const cJSON *c, const char *key, const char *what, int j) {
    const cJSON *o = cJSON_GetObjectItem(
        cJSON_GetObjectItem(cJSON_GetObjectItem(c, "signals"), dt_signal_table()[S].name), key);
    const cJSON *v = cJSON_GetObjectItem(o, what);
    if (j >= 0) v = cJSON_GetArrayItem(v, j);
    return cJSON_IsNumber(v) ? v->valuedouble : cJSON_IsTrue(v) ? 1 : cJSON_IsFalse(v) ? 0 : NAN;
}

static void job_init(api_detect_job *j, const char *id) {
    memset(j, 0, sizeof *j);
    j->id = id;
    for (int s = 0; s < DT_NSIGNALS; s++)
        j->rms[s] = NAN;
}

static double rms_of(const float *x, size_t n) {
    double m = 0, s = 0;
    for (size_t i = 0; i < n; i++)
        m += x[i];
    m /= (double)n;
    for (size_t i = 0; i < n; i++)
        s += (x[i] - m) * (x[i] - m);
    return sqrt(s / (double)n);
}

static void test_classes(void) {
    int acc = 0, prox = 0, enc = 0, internal = 0;
    for (int s = 0; s < DT_NSIGNALS; s++) {
        const char *c = api_signal_sensor(s);
        acc += !strcmp(c, "accelerometer"), prox += !strcmp(c, "proximity");
        enc += !strcmp(c, "encoder"), internal += !strcmp(c, "internal");
        CHECK(api_signal_measured(s) == (strcmp(c, "internal") != 0));
    }
    CHECK_EQ_INT(acc, 6);
    CHECK_EQ_INT(prox, 6);
    CHECK_EQ_INT(enc, 9);
    CHECK_EQ_INT(internal, DT_NSIGNALS - 21);
    const char *want_enc[] = {"theta1",      "theta12",     "theta21",    "thetad", "theta1_dot",
                              "theta12_dot", "theta21_dot", "thetad_dot", "dte"};
    for (int i = 0; i < 9; i++)
        CHECK_MSG(!strcmp(api_signal_sensor(dt_signal_find(want_enc[i])), "encoder"), "%s",
                  want_enc[i]);
    CHECK(!strcmp(api_signal_sensor(dt_signal_find("y2_ddot")), "accelerometer"));
    CHECK(!strcmp(api_signal_sensor(dt_signal_find("x3")), "proximity"));
    CHECK(!strcmp(api_signal_sensor(dt_signal_find("theta2_dot")), "internal"));
    CHECK(!strcmp(api_signal_sensor(dt_signal_find("theta12_ddot")), "internal"));
    CHECK(!strcmp(api_signal_sensor(dt_signal_find("mesh_force")), "internal"));
}

static void test_stats(void) {
    /* U = #(j > b) + 1/2 #(j == b): j {1, 2, 3, 4}, b {2, 2}: 0 + 2 * 0.5 + 2 + 2 = 5 of 8 */
    const double j[] = {1, 2, 3, 4}, b[] = {2, 2};
    CHECK_REL(api_detect_auc(j, 4, b, 2), 5.0 / 8, 1e-15);
    const double b2[] = {0, NAN};
    CHECK_REL(api_detect_auc(j, 3, b2, 2), 1, 1e-15);
    CHECK(isnan(api_detect_auc(j, 3, b2 + 1, 1)));
    double m[] = {5, NAN, 1, 3, 2};
    CHECK_REL(api_detect_median(m, 5), 2.5, 1e-15);
    double m3[] = {7, 1, 4};
    CHECK_REL(api_detect_median(m3, 3), 4, 1e-15);
}

/* A sinusoid of rms a/sqrt(2) at 37 Hz over L samples. */
static void tone(float *x, double a) {
    for (int i = 0; i < L; i++)
        x[i] = (float)(a * sin(2 * M_PI * 37.0 * i / 20000.0 + 0.3));
}

/* The comparison of two records of signal S (n samples) at snr_db. */
static cJSON *compare_records(const float *xb, const float *xj, size_t n, double snr_db,
                              void (*lock)(int)) {
    api_detect_job b, j;
    job_init(&b, "b"), job_init(&j, "j");
    b.n = j.n = n;
    b.rec[S] = xb, j.rec[S] = xj;
    b.rms[S] = rms_of(xb, n), j.rms[S] = rms_of(xj, n);
    const api_detect_kin k = kin();
    api_detect_opts o = {snr_db, 0, 10, lock};
    return api_detect_compare(&o, &k, &b, &j, 1);
}

static void test_rms(void) {
    float *xb = malloc(L * sizeof *xb), *xj = malloc(L * sizeof *xj);
    tone(xb, 1), tone(xj, 2);
    cJSON *c = compare_records(xb, xj, L, 0, NULL);
    const double rb = rms_of(xb, L), rj = rms_of(xj, L);
    const double s2 = rb * rb * (L - 1) / L;
    const double want = 10 * log10((rj * rj + s2) / (rb * rb + s2));
    /* the median of 32 draws: sd 0.1 % on each rms (sd of one: sqrt(6/L)/4 = 0.43 %) */
    CHECK_MSG(fabs(get(c, "rms", "change_db", 0) - want) < 0.06, "rms change %.4f dB, want %.4f",
              get(c, "rms", "change_db", 0), want);
    CHECK_REL(get(c, "rms", "base", -1), sqrt(rb * rb + s2), 5e-3);
    CHECK_REL(get(c, "rms", "auc", 0), 1, 1e-15);
    CHECK(get(c, "rms", "detected", 0) == 1);
    CHECK(cJSON_GetObjectItem(c, "snr_db")->valuedouble == 0);
    CHECK_EQ_INT(cJSON_GetObjectItem(c, "draws")->valueint, API_DETECT_DRAWS);
    cJSON_Delete(c);

    /* 200 dB: the noise-free ratio */
    c = compare_records(xb, xj, L, 200, NULL);
    CHECK_MSG(fabs(get(c, "rms", "change_db", 0) - 20 * log10(rj / rb)) < 1e-6, "%.9f",
              get(c, "rms", "change_db", 0));
    CHECK_REL(cJSON_GetObjectItem(c, "snr_db")->valuedouble, 200, 1e-15);
    cJSON_Delete(c);

    /* normal theory at 0 dB: rms_j = rms_b (1 + delta), z = (mu_j - mu_b)/sqrt(v_j + v_b) */
    const double delta = 0.7 / sqrt(L / 3.0);
    tone(xj, 1 + delta);
    c = compare_records(xb, xj, L, 0, NULL);
    const double rj2 = rms_of(xj, L);
    const double sg2 = rb * rb, Eb = L * rb * rb, Ej = L * rj2 * rj2;
    const double vb = 4 * sg2 * Eb + 2 * (L - 1) * sg2 * sg2,
                 vj = 4 * sg2 * Ej + 2 * (L - 1) * sg2 * sg2;
    const double p = 0.5 * erfc(-(Ej - Eb) / sqrt(vb + vj) / sqrt(2));
    const double auc = get(c, "rms", "auc", 0);
    CHECK_MSG(fabs(auc - p) < 0.15, "auc %.3f, normal theory %.3f", auc, p);
    CHECK(get(c, "rms", "detected", 0) == 0); /* a 0.07 dB change is never detected */
    cJSON_Delete(c);
    free(xb), free(xj);
}

/* naive DFT: the part of x in the bins m (1..N/2) where keep[m] */
static void project(const double *x, const unsigned char *keep, double *out) {
    for (int k = 0; k < N; k++)
        out[k] = 0;
    for (int m = 1; m <= N / 2; m++) {
        if (!keep[m]) continue;
        double re = 0, im = 0;
        for (int k = 0; k < N; k++)
            re += x[k] * cos(2 * M_PI * m * k / N), im -= x[k] * sin(2 * M_PI * m * k / N);
        const double w = m == N / 2 ? 1.0 / N : 2.0 / N;
        for (int k = 0; k < N; k++)
            out[k] += w * (re * cos(2 * M_PI * m * k / N) - im * sin(2 * M_PI * m * k / N));
    }
}

static void test_tsa(void) {
    /* mesh tone at order Z; the job adds a pulse at k = 150 */
    float *tb = calloc((size_t)DT_NSIGNALS * N, sizeof *tb);
    float *tj = calloc((size_t)DT_NSIGNALS * N, sizeof *tj);
    double sb[N], sj[N];
    for (int k = 0; k < N; k++) {
        sb[k] = cos(2 * M_PI * Z * k / N);
        sj[k] = sb[k] + 0.4 * exp(-0.5 * (k - 150) * (k - 150) / 4.0);
        tb[S * N + k] = (float)sb[k], tj[S * N + k] = (float)sj[k];
        sb[k] = tb[S * N + k], sj[k] = tj[S * N + k];
    }
    api_detect_job b, j;
    job_init(&b, "b"), job_init(&j, "j");
    for (api_detect_job *x = &b; x; x = x == &b ? &j : NULL) {
        x->tsa[0] = x == &b ? tb : tj;
        x->tsa_have[0] = 1ull << S;
        x->N[0] = N;
        x->R[0] = R;
    }
    b.rms[S] = 1; /* sigma = 0.1 at 20 dB */
    const api_detect_kin k = kin();
    api_detect_opts o = {20, 0, 100, NULL};
    cJSON *c = api_detect_compare(&o, &k, &b, &j, 1);
    /* the masks of DIAGNOSTICS.md 3: H = 14 mesh orders, the firing order 2 */
    unsigned char reg[N / 2 + 1] = {0}, dif[N / 2 + 1] = {0};
    const int H = (N / 2 - 1) / Z;
    for (int h = 1; h <= H; h++)
        reg[h * Z] = 1;
    reg[2] = 1;
    for (int m = 1; m <= N / 2; m++)
        dif[m] = !reg[m];
    for (int h = 1; h <= H; h++)
        dif[h * Z - 1] = dif[h * Z + 1] = 0;
    int D = 0, G = 0;
    for (int m = 1; m <= N / 2; m++)
        D += dif[m] ? (m == N / 2 ? 1 : 2) : 0, G += reg[m] ? 2 : 0;
    const double st2 = 0.01 / R;
    double d[N], g[N], db2 = 0, dj2 = 0, gb2 = 0, gj2 = 0;
    project(sb, dif, d);
    project(sb, reg, g);
    for (int i = 0; i < N; i++)
        db2 += d[i] * d[i], gb2 += g[i] * g[i];
    project(sj, dif, d);
    project(sj, reg, g);
    for (int i = 0; i < N; i++)
        dj2 += d[i] * d[i], gj2 += g[i] * g[i];
    const double erb = sqrt((db2 + D * st2) / (gb2 + G * st2));
    const double erj = sqrt((dj2 + D * st2) / (gj2 + G * st2));
    CHECK_REL(get(c, "pinion.er", "base", -1), erb, 0.02);
    CHECK_REL(get(c, "pinion.er", "values", 0), erj, 0.02);
    CHECK_MSG(fabs(get(c, "pinion.er", "change_db", 0) - 20 * log10(erj / erb)) < 0.2,
              "er change %.3f dB, want %.3f", get(c, "pinion.er", "change_db", 0),
              20 * log10(erj / erb));
    CHECK_REL(get(c, "pinion.er", "auc", 0), 1, 1e-15);
    CHECK(get(c, "pinion.er", "detected", 0) == 1);
    CHECK(get(c, "pinion.fm4", "detected", 0) == 1);
    /* the baseline's difference and residual are Gaussian noise: kurtosis 3, m6a 15 */
    const double fm4 = get(c, "pinion.fm4", "base", -1), na4 = get(c, "pinion.na4", "base", -1);
    CHECK_MSG(fm4 > 2.6 && fm4 < 3.3, "fm4 of noise %.3f", fm4);
    CHECK_MSG(na4 > 2.6 && na4 < 3.3, "na4 of noise %.3f", na4);
    CHECK_REL(get(c, "pinion.m6a", "base", -1), 15, 0.25);
    /* no wheel TSA, no record: nulls, not ranked */
    CHECK(isnan(get(c, "wheel.fm4", "base", -1)) && isnan(get(c, "rms", "base", -1)));
    const cJSON *e;
    int ranked_er = 0;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(c, "ranking")) {
        CHECK(cJSON_IsString(cJSON_GetObjectItem(e, "shaft")));
        ranked_er |= !strcmp(cJSON_GetObjectItem(e, "indicator")->valuestring, "er");
    }
    CHECK(ranked_er);
    /* the ranking: auc, then change_db, highest first */
    double pa = INFINITY, pc = INFINITY;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(c, "ranking")) {
        const double a = cJSON_GetObjectItem(e, "auc")->valuedouble;
        const cJSON *ch = cJSON_GetObjectItem(e, "change_db");
        const double cd = cJSON_IsNumber(ch) ? ch->valuedouble : -INFINITY;
        CHECK(a < pa || (a == pa && cd <= pc));
        pa = a, pc = cd;
    }

    /* same input, same bytes */
    char *t1 = cJSON_PrintUnformatted(c);
    cJSON *c2 = api_detect_compare(&o, &k, &b, &j, 1);
    char *t2 = cJSON_PrintUnformatted(c2);
    CHECK(t1 && t2 && !strcmp(t1, t2));
    free(t1), free(t2);
    cJSON_Delete(c2);
    cJSON_Delete(c);

    /* the job carries its own noise on the signal: as it is, one draw, never detected, and
     * ranked after the signals with draws (here y2_ddot, the same TSAs, drawn) */
    const int Y = dt_signal_find("y2_ddot");
    memcpy(tb + Y * N, tb + S * N, N * sizeof *tb);
    memcpy(tj + Y * N, tj + S * N, N * sizeof *tj);
    b.tsa_have[0] |= 1ull << Y, j.tsa_have[0] |= 1ull << Y;
    b.rms[Y] = 1;
    j.own_noise = 1ull << S;
    c = api_detect_compare(&o, &k, &b, &j, 1);
    int seen_single = 0, order_ok = 1, ny = 0;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(c, "ranking")) {
        const int single = !strcmp(cJSON_GetObjectItem(e, "signal")->valuestring, "dte");
        order_ok &= single || !seen_single;
        seen_single |= single;
        ny += !single;
        CHECK(!single || cJSON_IsFalse(cJSON_GetObjectItem(e, "detected")));
    }
    CHECK(order_ok && seen_single && ny > 0);
    const cJSON *own = cJSON_GetObjectItem(c, "own_noise");
    CHECK(cJSON_GetArraySize(own) == 1 &&
          !strcmp(cJSON_GetArrayItem(own, 0)->valuestring, dt_signal_table()[S].name));
    CHECK_REL(get(c, "pinion.er", "auc", 0), 1, 1e-15);
    CHECK(get(c, "pinion.er", "detected", 0) == 0);
    CHECK(!isfinite(get(c, "pinion.er", "base", -1)) ||
          get(c, "pinion.er", "base", -1) < 1e-5); /* the pure tone: no difference signal */
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(c, "signals")), 21);
    cJSON_Delete(c);
    o.all = 1;
    c = api_detect_compare(&o, &k, &b, &j, 1);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(c, "signals")), DT_NSIGNALS);
    CHECK(!strcmp(cJSON_GetObjectItem(c, "channels")->valuestring, "all"));
    cJSON_Delete(c);
    free(tb), free(tj);
}

/* ---- threads: comparisons at two record lengths at once replace each other's cached banks;
 * each answer stays the bytes of the same comparison made alone ---- */

static pthread_mutex_t planner = PTHREAD_MUTEX_INITIALIZER;
static void plan_lock(int on) {
    if (on)
        pthread_mutex_lock(&planner);
    else
        pthread_mutex_unlock(&planner);
}

typedef struct {
    const float *xb, *xj;
    size_t n;
    const char *want; /* the answer made alone */
    int same;
} run_arg;

static char *compare_text(const float *xb, const float *xj, size_t n) {
    cJSON *c = compare_records(xb, xj, n, 30, plan_lock);
    char *t = c ? cJSON_PrintUnformatted(c) : NULL;
    cJSON_Delete(c);
    return t;
}

static void *runner(void *v) {
    run_arg *a = v;
    a->same = 1;
    for (int i = 0; i < 3; i++) {
        char *t = compare_text(a->xb, a->xj, a->n);
        a->same &= t && !strcmp(t, a->want);
        free(t);
    }
    return NULL;
}

static void test_threads(void) {
    float *xb = malloc(L * sizeof *xb), *xj = malloc(L * sizeof *xj);
    tone(xb, 1), tone(xj, 1.5);
    const size_t n2 = 12000;
    char *w1 = compare_text(xb, xj, L), *w2 = compare_text(xb, xj, n2);
    CHECK(w1 && w2 && strcmp(w1, w2));
    run_arg a[4];
    pthread_t th[4];
    for (int i = 0; i < 4; i++) {
        a[i] = (run_arg){xb, xj, i % 2 ? n2 : L, i % 2 ? w2 : w1, 0};
        CHECK(pthread_create(&th[i], NULL, runner, &a[i]) == 0);
    }
    for (int i = 0; i < 4; i++) {
        pthread_join(th[i], NULL);
        CHECK_MSG(a[i].same, "thread %d: another answer than alone", i);
    }
    free(w1), free(w2), free(xb), free(xj);
}

static void test_parse(void) {
    double v = 0;
    int all = -1;
    char err[200];
    CHECK(api_detect_parse_snr("12.5", &v, err, sizeof err) == 0 && v == 12.5);
    CHECK(api_detect_parse_snr("-20", &v, err, sizeof err) == 0 && v == -20);
    const char *bad[] = {"", "abc", "nan", "inf", "1e999", "-20.5", "201", "40dB"};
    for (int i = 0; i < 8; i++)
        CHECK_MSG(api_detect_parse_snr(bad[i], &v, err, sizeof err) == -1 && strstr(err, "snr_db"),
                  "'%s'", bad[i]);
    CHECK(api_detect_parse_channels("all", &all, err, sizeof err) == 0 && all == 1);
    CHECK(api_detect_parse_channels("measured", &all, err, sizeof err) == 0 && all == 0);
    CHECK(api_detect_parse_channels("some", &all, err, sizeof err) == -1 &&
          strstr(err, "channels"));
}

int main(void) {
    test_classes();
    test_stats();
    test_parse();
    test_rms();
    test_tsa();
    test_threads();
    return test_summary("test_api_detect");
}
