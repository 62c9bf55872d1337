/* The diagnostics routes of `drivetrain serve` over real HTTP (libcurl): a fresh daemon on
 * 127.0.0.1:0 with its own database, three jobs (healthy, local damage on tooth 7, a record
 * too short for two turns), then
 * - summary.indicators carry the TSA indicators; tooth of dte is 7 or 8 for the damage;
 * - /tsa equals the block average of the served record (fs/f whole at the defaults), its
 *   angles are 360 k/N; /lines' fm line equals 2|DFT|/N of the served TSA at order Z;
 *   spectra?kind=order agrees with it; kind=envelope answers over the default band;
 * - plots kind=tsa|envelope|order are PNGs of the asked size;
 * - /v1/compare at 40 dB: change_db of dte rms against rms^2 + sigma^2 from the summaries; the
 *   ranking by auc then change_db, measurable channels only, its top a pinion TSA indicator of
 *   y2_ddot, x2_ddot, y1_ddot or dte with auc 1; dte fm4, na4, er detected; the same bytes
 *   twice; channels=all ranks internal signals; healthy against healthy (another job, and two
 *   jobs with their own noise) detects nothing;
 * - noise: the same seed gives the same bytes, another seed other bytes;
 * - inputs (engine_torque, profile_error, mesh_stiffness) have null TSA indicators with the
 *   reason in the summary, /tsa and compare; amplitude spectra mark the transition band,
 *   envelope and order spectra do not; a point-sampled job is not reused for an
 *   anti-aliased one (drivetrain_jobs_reused_total), its twin is;
 * - every bad input of issue 12 by status and path.
 * Each check is against something computed here from other answers, not a stored output. */
#include "harness.h"
#include "test.h"
#include <cjson/cJSON.h>
#include <curl/curl.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#ifndef DT_BIN
#define DT_BIN "drivetrain"
#endif

static char base[128];
static pid_t daemon_pid = -1;

typedef struct {
    char *data;
    size_t len;
} buf;

/* One request; returns the status, body in *out (free()). */
static long http(const char *method, const char *path, const char *body, buf *out) {
    th_req q = {method, base, path, body, body ? strlen(body) : 0, NULL, NULL, 0, 60};
    th_resp r;
    th_http(&q, &r);
    out->data = r.body ? r.body : calloc(1, 1);
    out->len = r.len;
    return r.status > 0 ? r.status : 0;
}

static cJSON *get_json(const char *path, long want) {
    buf b;
    long st = http("GET", path, NULL, &b);
    CHECK_MSG(st == want, "GET %s: %ld, want %ld: %.300s", path, st, want, b.data);
    cJSON *j = cJSON_Parse(b.data);
    free(b.data);
    return j;
}

/* Status and the first error path of a problem answer. */
static void expect_problem(const char *path, long want, const char *want_path) {
    buf b;
    long st = http("GET", path, NULL, &b);
    cJSON *j = cJSON_Parse(b.data);
    const cJSON *e0 = cJSON_GetArrayItem(cJSON_GetObjectItem(j, "errors"), 0);
    const cJSON *p = cJSON_GetObjectItem(e0, "path");
    CHECK_MSG(st == want && cJSON_IsString(p) && !strcmp(p->valuestring, want_path),
              "GET %s: %ld path %s, want %ld %s (%.200s)", path, st,
              cJSON_IsString(p) ? p->valuestring : "-", want, want_path, b.data);
    cJSON_Delete(j);
    free(b.data);
}

static int has_error_path(const char *body, const char *path) {
    cJSON *j = cJSON_Parse(body);
    int found = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItem(j, "errors")) {
        const cJSON *p = cJSON_GetObjectItem(e, "path");
        if (cJSON_IsString(p) && !strcmp(p->valuestring, path)) found = 1;
    }
    cJSON_Delete(j);
    return found;
}

static void submit(const char *body, char id[64]) {
    buf b;
    long st = http("POST", "/v1/jobs", body, &b);
    CHECK_MSG(st == 202, "POST %s: %ld %.200s", body, st, b.data);
    cJSON *j = cJSON_Parse(b.data);
    const cJSON *v = cJSON_GetObjectItem(j, "id");
    snprintf(id, 64, "%s", cJSON_IsString(v) ? v->valuestring : "none");
    cJSON_Delete(j);
    free(b.data);
}

/* Waits for a final state; returns the job object (cJSON_Delete). */
static cJSON *wait_job(const char *id) {
    char path[128];
    snprintf(path, sizeof path, "/v1/jobs/%s", id);
    for (int i = 0; i < 1200; i++) {
        cJSON *j = get_json(path, 200);
        const cJSON *s = cJSON_GetObjectItem(j, "state");
        if (cJSON_IsString(s) && strcmp(s->valuestring, "queued") &&
            strcmp(s->valuestring, "running"))
            return j;
        cJSON_Delete(j);
        usleep(100000);
    }
    CHECK_MSG(0, "job %s did not finish", id);
    return NULL;
}

static double num_at(const cJSON *o, const char *a, const char *b, const char *c, const char *d) {
    const cJSON *x = cJSON_GetObjectItem(o, a);
    if (b) x = cJSON_GetObjectItem(x, b);
    if (c) x = cJSON_GetObjectItem(x, c);
    if (d) x = cJSON_GetObjectItem(x, d);
    return cJSON_IsNumber(x) ? x->valuedouble : NAN;
}

static int start_daemon(const char *dir) {
    char log[512], db[512];
    snprintf(log, sizeof log, "%s/log", dir);
    snprintf(db, sizeof db, "%s/db.sqlite", dir);
    const char *args[] = {"--workers", "2", NULL};
    th_daemon d;
    th_opts o = {
        .bin = DT_BIN, .db = db, .log = log, .truncate_log = 1, .args = args, .timeout = 30};
    if (th_start(&d, &o)) return -1;
    daemon_pid = d.pid;
    snprintf(base, sizeof base, "%s", d.url);
    return 0;
}

/* drivetrain_jobs_reused_total of /metrics, or -1. */
static double reused_count(void) {
    buf b;
    double v = -1;
    if (http("GET", "/metrics", NULL, &b) == 200 && b.data) {
        const char *p = strstr(b.data, "\ndrivetrain_jobs_reused_total ");
        if (p) v = strtod(p + strlen("\ndrivetrain_jobs_reused_total "), NULL);
    }
    free(b.data);
    return v;
}

static void check_png(const char *path, int w, int h) {
    buf b;
    long st = http("GET", path, NULL, &b);
    const unsigned char *p = (const unsigned char *)b.data;
    int ok = st == 200 && b.len > 24 && !memcmp(p, "\x89PNG\r\n\x1a\n", 8);
    int pw = ok ? (p[16] << 24 | p[17] << 16 | p[18] << 8 | p[19]) : 0;
    int ph = ok ? (p[20] << 24 | p[21] << 16 | p[22] << 8 | p[23]) : 0;
    CHECK_MSG(ok && pw == w && ph == h, "GET %s: %ld, %zu bytes, %dx%d", path, st, b.len, pw, ph);
    free(b.data);
}

int main(void) {
    char dir[] = "/tmp/dt_diag_http_XXXXXX";
    if (!mkdtemp(dir) || start_daemon(dir)) {
        fprintf(stderr, "could not start the daemon\n");
        return 1;
    }
    curl_global_init(CURL_GLOBAL_DEFAULT);
    char healthy[64], healthy2[64], local[64], shortj[64], n1[64], n2[64], n3[64];
    submit("{\"scenario\":\"healthy\"}", healthy);
    submit("{\"scenario\":\"healthy\",\"label\":\"again\"}", healthy2);
    submit("{\"scenario\":\"local\",\"params\":{\"defects\":{\"local\":{\"tooth\":7}}}}", local);
    submit("{\"scenario\":\"local\",\"output\":{\"duration\":0.6}}", shortj);
    const char *noisy = "{\"output\":{\"duration\":0.7,\"noise\":{\"snr_db\":10,\"seed\":4,"
                        "\"signals\":[\"dte\"]}}}";
    submit(noisy, n1);
    submit(noisy, n2);
    submit("{\"output\":{\"duration\":0.7,\"noise\":{\"snr_db\":10,\"seed\":5,\"signals\":[\"dte\"]"
           "}}}",
           n3);
    cJSON *jh = wait_job(healthy), *jl = wait_job(local), *js = wait_job(shortj);
    cJSON_Delete(wait_job(healthy2));
    cJSON_Delete(wait_job(n1)), cJSON_Delete(wait_job(n2)), cJSON_Delete(wait_job(n3));
    if (!jh || !jl || !js) goto end;
    const cJSON *sh = cJSON_GetObjectItem(jh, "summary"), *sl = cJSON_GetObjectItem(jl, "summary");

    /* summary: TSA indicators for every signal; the damaged tooth */
    {
        const cJSON *ind = cJSON_GetObjectItem(sl, "indicators");
        int all = 1;
        const cJSON *o;
        cJSON_ArrayForEach(o, ind) {
            all &= cJSON_IsNumber(cJSON_GetObjectItem(o, "p2p")) &&
                   cJSON_IsObject(cJSON_GetObjectItem(o, "pinion")) &&
                   cJSON_IsObject(cJSON_GetObjectItem(o, "wheel"));
        }
        CHECK(all && cJSON_GetArraySize(ind) == 51);
        const double tooth = num_at(sl, "indicators", "dte", "pinion", "tooth");
        CHECK_MSG(tooth == 7 || tooth == 8, "tooth %g", tooth);
        CHECK(num_at(sl, "indicators", "dte", "pinion", "fm4") >
              2 * num_at(sh, "indicators", "dte", "pinion", "fm4"));
        CHECK_EQ_INT(num_at(sl, "indicators", "dte", "pinion", "revolutions"), 13);
        CHECK_EQ_INT(num_at(sl, "indicators", "dte", "wheel", "points"), 2250);
        const cJSON *ss = cJSON_GetObjectItem(js, "summary");
        const cJSON *p = cJSON_GetObjectItem(
            cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(ss, "indicators"), "dte"),
                                "pinion"),
            "fm4");
        CHECK(cJSON_IsNull(p));
        const cJSON *why = cJSON_GetObjectItem(
            cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(ss, "indicators"), "dte"),
                                "pinion"),
            "reason");
        CHECK(cJSON_IsString(why) && strstr(why->valuestring, "output.duration"));
    }

    /* /tsa = block average of the served record; angles; lines and order spectrum */
    char path[512];
    {
        snprintf(path, sizeof path, "/v1/jobs/%s/tsa/dte?shaft=pinion", local);
        cJSON *t = get_json(path, 200);
        snprintf(path, sizeof path, "/v1/jobs/%s/signals/dte", local);
        cJSON *sg = get_json(path, 200);
        const cJSON *ts = cJSON_GetObjectItem(t, "tsa"), *ang = cJSON_GetObjectItem(t, "angle_deg");
        const cJSON *vals = cJSON_GetObjectItem(sg, "values");
        const int N = cJSON_GetArraySize(ts);
        CHECK_EQ_INT(N, 1500);
        CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(t, "difference")), 1500);
        CHECK_EQ_INT(num_at(t, "revolutions", NULL, NULL, NULL), 13);
        double *x = malloc(20000 * sizeof *x);
        int nx = cJSON_GetArraySize(vals);
        CHECK_EQ_INT(nx, 20000);
        int i = 0;
        const cJSON *v;
        cJSON_ArrayForEach(v, vals) if (i < 20000) x[i++] = v->valuedouble;
        /* revolutions 7..19 of the pinion: sample (r*1500 + k) - 10000 */
        double worst = 0, scale = 0, *s = malloc(1500 * sizeof *s);
        for (int k = 0; k < 1500 && nx == 20000 && N == 1500; k++) {
            double avg = 0;
            for (int r = 7; r < 20; r++)
                avg += x[r * 1500 + k - 10000];
            avg /= 13;
            s[k] = cJSON_GetArrayItem(ts, k)->valuedouble;
            worst = fmax(worst, fabs(avg - s[k]));
            scale = fmax(scale, fabs(avg));
            if (k == 1) CHECK_REL(cJSON_GetArrayItem(ang, k)->valuedouble, 0.24, 1e-12);
        }
        /* the job is anti-aliased (DIAGNOSTICS.md 8): the record went through the chain's FIR
         * (flat to 0.45 fs within 0.01 dB, 1.2e-3, a transition band to 0.55 fs), the TSA is
         * the ideal band limit below N/2, so they differ by that ripple and the dte content in
         * the transition band (measured 1.7e-4 of the scale; point-sampled, 1e-6 held) */
        CHECK_MSG(worst <= 2e-3 * scale, "TSA off the block average by %.3g (scale %.3g)", worst,
                  scale);
        /* order Z = 30: 2 |sum s e^{-2 pi i 30 k / N}| / N */
        double re = 0, im = 0;
        for (int k = 0; k < 1500; k++) {
            re += s[k] * cos(2 * M_PI * 30 * k / 1500.0);
            im -= s[k] * sin(2 * M_PI * 30 * k / 1500.0);
        }
        const double a30 = 2 * hypot(re, im) / 1500;
        snprintf(path, sizeof path, "/v1/jobs/%s/lines/dte", local);
        cJSON *ln = get_json(path, 200);
        const cJSON *l;
        int found = 0;
        cJSON_ArrayForEach(l, cJSON_GetObjectItem(ln, "lines")) {
            if (num_at(l, "order", NULL, NULL, NULL) == 30) {
                found = 1;
                CHECK(!strcmp(cJSON_GetObjectItem(l, "label")->valuestring, "fm"));
                CHECK_REL(num_at(l, "freq", NULL, NULL, NULL), 400, 1e-9);
                CHECK_REL(num_at(l, "amplitude", NULL, NULL, NULL), a30, 1e-5);
            }
            if (num_at(l, "order", NULL, NULL, NULL) == 57)
                CHECK(!strcmp(cJSON_GetObjectItem(l, "label")->valuestring, "2fm-3fp"));
        }
        CHECK(found);
        snprintf(path, sizeof path, "/v1/jobs/%s/spectra/dte?kind=order", local);
        cJSON *os = get_json(path, 200);
        CHECK_REL(cJSON_GetArrayItem(cJSON_GetObjectItem(os, "amplitude"), 30)->valuedouble, a30,
                  1e-5);
        CHECK_REL(cJSON_GetArrayItem(cJSON_GetObjectItem(os, "freq"), 30)->valuedouble, 400, 1e-9);
        snprintf(path, sizeof path, "/v1/jobs/%s/spectra/dte?kind=envelope", local);
        cJSON *es = get_json(path, 200);
        const cJSON *band = cJSON_GetObjectItem(es, "band");
        CHECK_REL(cJSON_GetArrayItem(band, 0)->valuedouble, 400 - 6.5 * 40.0 / 3, 1e-9);
        CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(es, "peaks")) > 0);
        snprintf(path, sizeof path, "/v1/jobs/%s/tsa/dte?format=csv", local);
        buf b;
        CHECK(http("GET", path, NULL, &b) == 200 &&
              !strncmp(b.data, "angle_deg,tsa,residual,difference\n0,", 36));
        free(b.data);
        free(x), free(s);
        cJSON_Delete(t), cJSON_Delete(sg), cJSON_Delete(ln), cJSON_Delete(os), cJSON_Delete(es);
    }

    /* inputs are not responses (DIAGNOSTICS.md 1): null TSA indicators with the reason in the
     * summary, /tsa (its average still served) and compare; record indicators stay */
    {
        static const char *const inputs[] = {"engine_torque", "profile_error", "mesh_stiffness"};
        for (int i = 0; i < 3; i++) {
            const cJSON *io = cJSON_GetObjectItem(cJSON_GetObjectItem(sl, "indicators"), inputs[i]);
            const cJSON *pin = cJSON_GetObjectItem(io, "pinion");
            const cJSON *why = cJSON_GetObjectItem(pin, "reason");
            CHECK_MSG(
                cJSON_IsNull(cJSON_GetObjectItem(pin, "fm0")) &&
                    cJSON_IsNull(cJSON_GetObjectItem(cJSON_GetObjectItem(io, "wheel"), "fm4")) &&
                    cJSON_IsNull(cJSON_GetObjectItem(pin, "tooth")) && cJSON_IsString(why) &&
                    strstr(why->valuestring, "an input of the model, not a response"),
                "%s: TSA indicators not null", inputs[i]);
            CHECK(num_at(sl, "indicators", inputs[i], "pinion", "revolutions") == 13);
            CHECK(cJSON_IsNumber(cJSON_GetObjectItem(io, "rms")));
        }
        CHECK(cJSON_IsNumber(cJSON_GetObjectItem(
            cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(sl, "indicators"), "dte"),
                                "pinion"),
            "fm0")));
        snprintf(path, sizeof path, "/v1/jobs/%s/tsa/engine_torque", local);
        cJSON *t = get_json(path, 200);
        const cJSON *ind = cJSON_GetObjectItem(t, "indicators");
        CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(t, "tsa")), 1500);
        CHECK(cJSON_IsNull(cJSON_GetObjectItem(ind, "fm0")) &&
              cJSON_IsString(cJSON_GetObjectItem(ind, "reason")));
        cJSON_Delete(t);
        /* inputs are internal signals: ranked with channels=all only */
        snprintf(path, sizeof path, "/v1/compare?base=%s&with=%s&top=100000&channels=all", healthy,
                 local);
        cJSON *c = get_json(path, 200);
        const cJSON *et = cJSON_GetObjectItem(cJSON_GetObjectItem(c, "signals"), "engine_torque");
        CHECK(
            cJSON_IsNull(cJSON_GetObjectItem(cJSON_GetObjectItem(et, "pinion.fm0"), "base")) &&
            cJSON_IsNull(cJSON_GetObjectItem(cJSON_GetObjectItem(et, "pinion.na4_star"), "base")) &&
            cJSON_IsNumber(cJSON_GetObjectItem(cJSON_GetObjectItem(et, "rms"), "base")));
        const cJSON *e;
        int tsa_of_input = 0;
        cJSON_ArrayForEach(e, cJSON_GetObjectItem(c, "ranking")) {
            const char *sg = cJSON_GetObjectItem(e, "signal")->valuestring;
            tsa_of_input += cJSON_IsString(cJSON_GetObjectItem(e, "shaft")) &&
                            (!strcmp(sg, "engine_torque") || !strcmp(sg, "profile_error") ||
                             !strcmp(sg, "mesh_stiffness"));
        }
        CHECK_EQ_INT(tsa_of_input, 0);
        cJSON_Delete(c);
    }

    /* the transition band: amplitude spectra of an anti-aliased job mark [0.45 fs, fs/2];
     * envelope and order spectra do not */
    {
        snprintf(path, sizeof path, "/v1/jobs/%s/spectra/y2_ddot", local);
        cJSON *sp = get_json(path, 200);
        const cJSON *tb = cJSON_GetObjectItem(sp, "transition_band");
        CHECK(cJSON_GetArraySize(tb) == 2 && cJSON_GetArrayItem(tb, 0)->valuedouble == 9000 &&
              cJSON_GetArrayItem(tb, 1)->valuedouble == 10000);
        cJSON_Delete(sp);
        snprintf(path, sizeof path, "/v1/jobs/%s/spectra/y2_ddot?window=rect&scale=db&fmax=500",
                 local);
        sp = get_json(path, 200);
        CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(sp, "transition_band")) == 2);
        cJSON_Delete(sp);
        const char *kinds[] = {"envelope", "order"};
        for (int i = 0; i < 2; i++) {
            snprintf(path, sizeof path, "/v1/jobs/%s/spectra/y2_ddot?kind=%s", local, kinds[i]);
            sp = get_json(path, 200);
            CHECK_MSG(sp && !cJSON_GetObjectItem(sp, "transition_band"), "kind=%s has a band",
                      kinds[i]);
            cJSON_Delete(sp);
        }
        snprintf(path, sizeof path, "/v1/jobs/%s/plots/y2_ddot.png?kind=spectrum&fmin=8000", local);
        check_png(path, 1200, 600);
    }

    /* output.anti_alias: a point-sampled job's results are not reused for an anti-aliased one
     * of the same physics otherwise (their canonical inputs differ), a twin's are */
    {
        char pa[64], pb[64], pc[64];
        submit("{\"output\":{\"duration\":0.65,\"anti_alias\":false},\"label\":\"pa\"}", pa);
        cJSON_Delete(wait_job(pa));
        const double r0 = reused_count();
        submit("{\"output\":{\"duration\":0.65},\"label\":\"pb\"}", pb);
        cJSON *jb = wait_job(pb);
        const double r1 = reused_count();
        submit("{\"output\":{\"duration\":0.65,\"anti_alias\":false},\"label\":\"pc\"}", pc);
        cJSON_Delete(wait_job(pc));
        const double r2 = reused_count();
        CHECK_MSG(r0 >= 0 && r1 == r0 && r2 == r1 + 1, "reused: %g, %g, %g", r0, r1, r2);
        CHECK(cJSON_IsTrue(cJSON_GetObjectItem(
            cJSON_GetObjectItem(cJSON_GetObjectItem(jb, "input"), "output"), "anti_alias")));
        cJSON_Delete(jb);
        snprintf(path, sizeof path, "/v1/jobs/%s/spectra/y2_ddot", pa);
        cJSON *sp = get_json(path, 200);
        CHECK(sp && !cJSON_GetObjectItem(sp, "transition_band"));
        cJSON_Delete(sp);
        snprintf(path, sizeof path, "/v1/jobs/%s/spectra/y2_ddot", pb);
        sp = get_json(path, 200);
        CHECK(cJSON_GetArraySize(cJSON_GetObjectItem(sp, "transition_band")) == 2);
        cJSON_Delete(sp);
        /* compared across measurement chains: 422 naming with */
        snprintf(path, sizeof path, "/v1/compare?base=%s&with=%s", healthy, pa);
        expect_problem(path, 422, "with");
        /* a job body with anti_alias not a boolean: 400 by path */
        buf b;
        CHECK(http("POST", "/v1/jobs", "{\"output\":{\"anti_alias\":1}}", &b) == 400 &&
              has_error_path(b.data, "output.anti_alias"));
        free(b.data);
    }

    /* plots */
    snprintf(path, sizeof path, "/v1/jobs/%s/plots/dte.png?kind=tsa&compare=%s", local, healthy);
    check_png(path, 1200, 600);
    snprintf(path, sizeof path,
             "/v1/jobs/%s/plots/dte.png?kind=tsa&view=difference&shaft=wheel&width=800&height=400",
             local);
    check_png(path, 800, 400);
    snprintf(path, sizeof path, "/v1/jobs/%s/plots/y2_ddot.png?kind=envelope&band=300,500", local);
    check_png(path, 1200, 600);
    snprintf(path, sizeof path, "/v1/jobs/%s/plots/dte.png?kind=order&scale=db&compare=%s", local,
             healthy);
    check_png(path, 1200, 600);

    /* compare at 40 dB (DIAGNOSTICS.md 7) */
    {
        snprintf(path, sizeof path, "/v1/compare?base=%s&with=%s&top=30", healthy, local);
        cJSON *c = get_json(path, 200);
        /* rms under noise: sqrt(rms^2 + sigma^2), sigma = rms_b 10^(-40/20), both jobs */
        const double rb = num_at(sh, "indicators", "dte", "rms", NULL),
                     rj = num_at(sl, "indicators", "dte", "rms", NULL), s2 = rb * rb * 1e-4;
        const double want = 10 * log10((rj * rj + s2) / (rb * rb + s2));
        const cJSON *db = cJSON_GetObjectItem(
            cJSON_GetObjectItem(cJSON_GetObjectItem(cJSON_GetObjectItem(c, "signals"), "dte"),
                                "rms"),
            "change_db");
        CHECK_MSG(fabs(cJSON_GetArrayItem(db, 0)->valuedouble - want) < 0.01, "dte rms %g, want %g",
                  cJSON_GetArrayItem(db, 0)->valuedouble, want);
        CHECK(num_at(c, "snr_db", NULL, NULL, NULL) == 40 &&
              num_at(c, "draws", NULL, NULL, NULL) == 32);
        CHECK(!strcmp(cJSON_GetObjectItem(c, "channels")->valuestring, "measured"));
        CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(c, "signals")), 21);
        const cJSON *rk = cJSON_GetObjectItem(c, "ranking");
        CHECK_EQ_INT(cJSON_GetArraySize(rk), 30);
        double pa = INFINITY, pc = INFINITY;
        int sorted = 1, internal = 0;
        const cJSON *e;
        cJSON_ArrayForEach(e, rk) {
            const double a = num_at(e, "auc", NULL, NULL, NULL),
                         v = num_at(e, "change_db", NULL, NULL, NULL);
            sorted &= a < pa || (a == pa && v <= pc);
            pa = a, pc = v;
            internal |= !strcmp(cJSON_GetObjectItem(e, "sensor")->valuestring, "internal");
        }
        CHECK(sorted && !internal);
        /* the top: a measurable channel's TSA indicator of the pinion's fault, always seen */
        const cJSON *r0 = cJSON_GetArrayItem(rk, 0);
        const char *sg0 = cJSON_GetObjectItem(r0, "signal")->valuestring;
        const char *in0 = cJSON_GetObjectItem(r0, "indicator")->valuestring;
        CHECK_MSG((!strcmp(sg0, "y2_ddot") || !strcmp(sg0, "x2_ddot") || !strcmp(sg0, "y1_ddot") ||
                   !strcmp(sg0, "dte")) &&
                      cJSON_IsString(cJSON_GetObjectItem(r0, "shaft")) &&
                      !strcmp(cJSON_GetObjectItem(r0, "shaft")->valuestring, "pinion") &&
                      (!strncmp(in0, "na4", 3) || !strcmp(in0, "fm4") || !strcmp(in0, "er") ||
                       !strcmp(in0, "m6a") || !strcmp(in0, "m8a")),
                  "top of the ranking: %s %s", sg0, in0);
        CHECK(num_at(r0, "auc", NULL, NULL, NULL) == 1 &&
              cJSON_IsTrue(cJSON_GetObjectItem(r0, "detected")));
        CHECK(!strcmp(cJSON_GetObjectItem(r0, "job")->valuestring, local));
        const char *seen[] = {"pinion.fm4", "pinion.na4", "pinion.er"};
        for (int i = 0; i < 3; i++) {
            const cJSON *io = cJSON_GetObjectItem(
                cJSON_GetObjectItem(cJSON_GetObjectItem(c, "signals"), "dte"), seen[i]);
            CHECK_MSG(cJSON_GetArrayItem(cJSON_GetObjectItem(io, "auc"), 0)->valuedouble == 1 &&
                          cJSON_IsTrue(cJSON_GetArrayItem(cJSON_GetObjectItem(io, "detected"), 0)),
                      "dte %s not detected", seen[i]);
        }
        /* the same request, the same bytes */
        buf b1, b2;
        http("GET", path, NULL, &b1);
        http("GET", path, NULL, &b2);
        CHECK(b1.len > 1000 && b1.len == b2.len && !memcmp(b1.data, b2.data, b1.len));
        free(b1.data), free(b2.data);
        cJSON_Delete(c);
        /* every channel: internal ones ranked too */
        snprintf(path, sizeof path, "/v1/compare?base=%s&with=%s&top=100000&channels=all", healthy,
                 local);
        c = get_json(path, 200);
        CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(c, "signals")), 51);
        internal = 0;
        cJSON_ArrayForEach(e, cJSON_GetObjectItem(c, "ranking")) internal |=
            !strcmp(cJSON_GetObjectItem(e, "sensor")->valuestring, "internal");
        CHECK(internal);
        cJSON_Delete(c);
    }
    /* healthy against healthy (another job of the same input; and two jobs with their own noise,
     * seeds 4 and 5, on dte): nothing detected */
    {
        const char *pairs[2][2] = {{healthy, healthy2}, {n1, n3}};
        for (int p = 0; p < 2; p++) {
            snprintf(path, sizeof path, "/v1/compare?base=%s&with=%s&top=100000&snr_db=40",
                     pairs[p][0], pairs[p][1]);
            cJSON *c = get_json(path, 200);
            int detected = 0, n = 0;
            const cJSON *e;
            cJSON_ArrayForEach(e, cJSON_GetObjectItem(c, "ranking")) {
                n++;
                if (cJSON_IsTrue(cJSON_GetObjectItem(e, "detected"))) {
                    detected++;
                    fprintf(stderr, "detected: %s %s %s auc %g %g dB\n",
                            cJSON_GetObjectItem(e, "signal")->valuestring,
                            cJSON_IsString(cJSON_GetObjectItem(e, "shaft"))
                                ? cJSON_GetObjectItem(e, "shaft")->valuestring
                                : "-",
                            cJSON_GetObjectItem(e, "indicator")->valuestring,
                            num_at(e, "auc", NULL, NULL, NULL),
                            num_at(e, "change_db", NULL, NULL, NULL));
                }
            }
            CHECK_MSG(n > 100 && detected == 0, "pair %d: %d of %d detected", p, detected, n);
            const cJSON *own = cJSON_GetObjectItem(c, "own_noise");
            CHECK(p == 0 ? cJSON_GetArraySize(own) == 0
                         : cJSON_GetArraySize(own) == 1 &&
                               !strcmp(cJSON_GetArrayItem(own, 0)->valuestring, "dte"));
            cJSON_Delete(c);
        }
    }

    /* noise: same seed, same bytes */
    {
        buf a, b2, c3;
        snprintf(path, sizeof path, "/v1/jobs/%s/signals/dte?format=csv", n1);
        http("GET", path, NULL, &a);
        snprintf(path, sizeof path, "/v1/jobs/%s/signals/dte?format=csv", n2);
        http("GET", path, NULL, &b2);
        snprintf(path, sizeof path, "/v1/jobs/%s/signals/dte?format=csv", n3);
        http("GET", path, NULL, &c3);
        CHECK(a.len > 1000 && a.len == b2.len && !memcmp(a.data, b2.data, a.len));
        CHECK(a.len != c3.len || memcmp(a.data, c3.data, a.len));
        free(a.data), free(b2.data), free(c3.data);
    }

    /* bad input, by status and path */
    {
        char p[512];
#define BAD(want, wpath, ...)                                                                      \
    do {                                                                                           \
        snprintf(p, sizeof p, __VA_ARGS__);                                                        \
        expect_problem(p, want, wpath);                                                            \
    } while (0)
        BAD(400, "shaft", "/v1/jobs/%s/tsa/dte?shaft=axle", local);
        BAD(400, "format", "/v1/jobs/%s/tsa/dte?format=xml", local);
        BAD(404, "name", "/v1/jobs/%s/tsa/nosuch", local);
        BAD(404, "id", "/v1/jobs/nosuchjob/tsa/dte");
        BAD(422, "output.duration", "/v1/jobs/%s/tsa/dte", shortj);
        BAD(422, "output.duration", "/v1/jobs/%s/lines/dte", shortj);
        BAD(400, "kind", "/v1/jobs/%s/spectra/dte?kind=cepstrum", local);
        BAD(400, "shaft", "/v1/jobs/%s/spectra/dte?kind=order&shaft=axle", local);
        BAD(400, "band", "/v1/jobs/%s/spectra/dte?kind=envelope&band=300,300", local);
        BAD(400, "band", "/v1/jobs/%s/spectra/dte?kind=envelope&band=500,300", local);
        BAD(400, "band", "/v1/jobs/%s/spectra/dte?kind=envelope&band=300,12000", local);
        BAD(400, "band", "/v1/jobs/%s/spectra/dte?kind=envelope&band=-5,300", local);
        BAD(400, "band", "/v1/jobs/%s/spectra/dte?kind=envelope&band=abc", local);
        BAD(400, "kind", "/v1/jobs/%s/plots/dte.png?kind=waterfall", local);
        BAD(400, "view", "/v1/jobs/%s/plots/dte.png?kind=tsa&view=sideways", local);
        BAD(400, "shaft", "/v1/jobs/%s/plots/dte.png?kind=tsa&shaft=axle", local);
        BAD(400, "band", "/v1/jobs/%s/plots/dte.png?kind=envelope&band=9,9", local);
        BAD(400, "band", "/v1/jobs/%s/plots/dte.png?kind=envelope&band=300,15000", local);
        BAD(404, "compare", "/v1/jobs/%s/plots/dte.png?kind=tsa&compare=nosuchjob", local);
        BAD(400, "base", "/v1/compare?with=%s", local);
        BAD(400, "with", "/v1/compare?base=%s", healthy);
        BAD(404, "base", "/v1/compare?base=nosuchjob&with=%s", local);
        BAD(404, "with", "/v1/compare?base=%s&with=%s,nosuchjob", healthy, local);
        BAD(400, "top", "/v1/compare?base=%s&with=%s&top=0", healthy, local);
        const char *snrs[] = {"abc", "1e999", "nan", "-21", "201", ""};
        for (int i = 0; i < 6; i++)
            BAD(400, "snr_db", "/v1/compare?base=%s&with=%s&snr_db=%s", healthy, local, snrs[i]);
        BAD(400, "channels", "/v1/compare?base=%s&with=%s&channels=some", healthy, local);
        /* a job not yet succeeded: 409 naming with */
        char slow[64];
        submit("{\"output\":{\"duration\":20}}", slow);
        BAD(409, "with", "/v1/compare?base=%s&with=%s", healthy, slow);
        snprintf(p, sizeof p, "/v1/jobs/%s/cancel", slow);
        buf b;
        http("POST", p, "", &b);
        free(b.data);
        /* other kinematics: 422 naming with */
        char fast[64];
        submit("{\"params\":{\"engine\":{\"speed_rpm\":1200}},\"output\":{\"duration\":0.7}}",
               fast);
        cJSON_Delete(wait_job(fast));
        BAD(422, "with", "/v1/compare?base=%s&with=%s", healthy, fast);
        /* noise in a job body: 422 by path, every one listed */
        long st = http("POST", "/v1/jobs",
                       "{\"output\":{\"noise\":{\"snr_db\":1e999,\"seed\":-3,\"signals\":[\"dte\","
                       "\"warp\"]}}}",
                       &b);
        CHECK_MSG(st == 422 && has_error_path(b.data, "output.noise.snr_db") &&
                      has_error_path(b.data, "output.noise.seed") &&
                      has_error_path(b.data, "output.noise.signals[1]"),
                  "noise: %ld %.300s", st, b.data);
        free(b.data);
    }
end:
    cJSON_Delete(jh), cJSON_Delete(jl), cJSON_Delete(js);
    if (daemon_pid > 0) {
        kill(daemon_pid, SIGTERM);
        int st = 0;
        waitpid(daemon_pid, &st, 0);
        CHECK_MSG(WIFEXITED(st) && WEXITSTATUS(st) == 0, "daemon exit status %d", st);
    }
    curl_global_cleanup();
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
    return test_summary("test_diag_http");
}
