/* Study bodies (api_study.c): the expansion against what a grid and a Latin hypercube are by
 * definition (every combination exactly once; one sample per stratum of every factor), the
 * same seed giving the same design, every job passing the job parser, and each bad input
 * named by its path. */
#include "api_study.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

static api_study *parse(const char *body, size_t max_jobs, api_errors *e) {
    api_study *s = NULL;
    api_study_parse(body, strlen(body), max_jobs, &s, e);
    return s;
}

static double num_at(const cJSON *root, const char *a, const char *b, const char *c,
                     const char *d) {
    const cJSON *o = cJSON_GetObjectItemCaseSensitive(root, a);
    if (b) o = cJSON_GetObjectItemCaseSensitive(o, b);
    if (c) o = cJSON_GetObjectItemCaseSensitive(o, c);
    if (d) o = cJSON_GetObjectItemCaseSensitive(o, d);
    return cJSON_IsNumber(o) ? o->valuedouble : NAN;
}

/* Has errs an error at path whose message contains text? */
static int has_error(const api_errors *e, const char *path, const char *text) {
    for (size_t i = 0; i < e->n; i++)
        if (!strcmp(e->items[i].path, path) && (!text || strstr(e->items[i].message, text)))
            return 1;
    for (size_t i = 0; i < e->n; i++)
        fprintf(stderr, "  (have %s: %s)\n", e->items[i].path, e->items[i].message);
    return 0;
}

static int job_valid(const cJSON *body) {
    char *t = cJSON_PrintUnformatted(body);
    api_request r;
    api_errors e;
    int st = api_request_parse(t, strlen(t), &r, &e);
    free(t);
    return st == 0;
}

static void test_grid(void) {
    api_errors e;
    api_study *s = parse(
        "{\"base\":{\"scenario\":\"local\",\"output\":{\"duration\":0.3,\"discard\":0.1}},"
        "\"factors\":[{\"path\":\"params.defects.local.depth\",\"from\":0,\"to\":0.5,\"count\":3},"
        "{\"path\":\"params.engine.speed_rpm\",\"values\":[600,1200,1800,3000]}]}",
        1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    if (!s) return;
    CHECK_EQ_INT(api_study_points(s), 12);
    CHECK_EQ_INT(api_study_jobs(s), 12);
    const double depths[3] = {0, 0.25, 0.5}, speeds[4] = {600, 1200, 1800, 3000};
    int seen[3][4] = {{0}};
    for (size_t j = 0; j < 12; j++) {
        cJSON *b = api_study_job_body(s, j);
        CHECK(b && job_valid(b));
        double d = num_at(b, "params", "defects", "local", "depth");
        double v = num_at(b, "params", "engine", "speed_rpm", NULL);
        int di = -1, vi = -1;
        for (int k = 0; k < 3; k++)
            if (fabs(d - depths[k]) < 1e-15) di = k;
        for (int k = 0; k < 4; k++)
            if (v == speeds[k]) vi = k;
        CHECK_MSG(di >= 0 && vi >= 0, "job %zu: depth %g speed %g", j, d, v);
        if (di >= 0 && vi >= 0) seen[di][vi]++;
        /* the base is kept: the scenario and the output */
        CHECK(num_at(b, "output", "duration", NULL, NULL) == 0.3);
        cJSON_Delete(b);
    }
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 4; b++)
            CHECK_EQ_INT(seen[a][b], 1);
    /* first factor slowest */
    CHECK(api_study_value_number(s, 0, 0) == 0 && api_study_value_number(s, 3, 0) == 0);
    CHECK(api_study_value_number(s, 4, 0) == 0.25 && api_study_value_number(s, 1, 1) == 1200);
    /* the baseline: the base with the defects off */
    cJSON *bl = api_study_baseline_body(s, 0);
    const cJSON *loc = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(bl, "params"), "defects"),
        "local");
    CHECK(cJSON_IsNull(loc));
    CHECK(job_valid(bl));
    cJSON_Delete(bl);
    api_study_free(s);
}

/* output.anti_alias of a job body as the job parser reads it (-1: invalid); frees body. */
static int anti_alias_of(cJSON *body) {
    char *t = cJSON_PrintUnformatted(body);
    api_request r;
    api_errors e;
    const int aa = t && api_request_parse(t, strlen(t), &r, &e) == 0 ? r.job.output.anti_alias : -1;
    free(t);
    cJSON_Delete(body);
    return aa;
}

/* output.anti_alias set in the base goes to every job and, by default, to the baseline. */
static void test_anti_alias_base(void) {
    api_errors e;
    api_study *s = parse("{\"base\":{\"scenario\":\"local\",\"output\":{\"anti_alias\":false}},"
                         "\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"values\":[777,"
                         "2300]}]}",
                         1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    if (!s) return;
    CHECK_EQ_INT(api_study_jobs(s), 2);
    CHECK_EQ_INT(anti_alias_of(api_study_job_body(s, 0)), 0);
    CHECK_EQ_INT(anti_alias_of(api_study_job_body(s, 1)), 0);
    CHECK_EQ_INT(anti_alias_of(api_study_baseline_body(s, 0)), 0);
    api_study_free(s);
    /* an explicit baseline through the same chain is fine */
    s = parse("{\"base\":{\"output\":{\"anti_alias\":false}},\"baseline\":{\"output\":"
              "{\"anti_alias\":false}}}",
              1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    api_study_free(s);
}

static void test_log_and_integer(void) {
    api_errors e;
    api_study *s = parse("{\"factors\":[{\"path\":\"solver.rtol\",\"from\":1e-6,\"to\":1e-4,"
                         "\"count\":3,\"spacing\":\"log\"},"
                         "{\"path\":\"params.defects.local.tooth\",\"values\":[0,5,11]}],"
                         "\"base\":{\"scenario\":\"local\"}}",
                         1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    if (!s) return;
    CHECK_REL(api_study_value_number(s, 0, 0), 1e-6, 1e-12);
    CHECK_REL(api_study_value_number(s, 3, 0), 1e-5, 1e-12);
    CHECK_REL(api_study_value_number(s, 6, 0), 1e-4, 1e-12);
    CHECK(api_study_value_number(s, 2, 1) == 11);
    api_study_free(s);
}

/* One sample in each of the n strata of every factor; log spacing: strata of the log. */
static void check_strata(const api_study *s, size_t i, double from, double to, int lg) {
    size_t n = api_study_points(s);
    int *hit = calloc(n, sizeof *hit);
    for (size_t p = 0; p < n; p++) {
        double x = api_study_value_number(s, p, i);
        double u = lg ? (log(x) - log(from)) / (log(to) - log(from)) : (x - from) / (to - from);
        long k = (long)floor(u * (double)n);
        CHECK_MSG(k >= 0 && k < (long)n, "factor %zu point %zu: %g outside", i, p, x);
        if (k >= 0 && k < (long)n) hit[k]++;
    }
    for (size_t k = 0; k < n; k++)
        CHECK_MSG(hit[k] == 1, "factor %zu stratum %zu: %d", i, k, hit[k]);
    free(hit);
}

static void test_lhs(void) {
    const char *body =
        "{\"base\":{\"scenario\":\"local\"},\"design\":{\"kind\":\"random\",\"samples\":50,"
        "\"seed\":7},\"factors\":["
        "{\"path\":\"params.defects.local.depth\",\"from\":0.05,\"to\":0.5},"
        "{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000,\"spacing\":\"log\"},"
        "{\"path\":\"params.engine.Tp\",\"from\":100,\"to\":300}]}";
    api_errors e;
    api_study *a = parse(body, 1000, &e), *b = parse(body, 1000, &e);
    CHECK_MSG(a && b, "status %d: %s", e.status, e.detail);
    if (!a || !b) return;
    CHECK_EQ_INT(api_study_points(a), 50);
    check_strata(a, 0, 0.05, 0.5, 0);
    check_strata(a, 1, 600, 3000, 1);
    check_strata(a, 2, 100, 300, 0);
    int same = 1;
    for (size_t p = 0; p < 50; p++)
        for (size_t i = 0; i < 3; i++)
            same &= api_study_value_number(a, p, i) == api_study_value_number(b, p, i);
    CHECK(same);
    /* another seed, another design; the factors are not in lockstep */
    api_study *c = parse("{\"base\":{\"scenario\":\"local\"},\"design\":{\"kind\":\"random\","
                         "\"samples\":50,\"seed\":8},\"factors\":[{\"path\":"
                         "\"params.defects.local.depth\",\"from\":0.05,\"to\":0.5}]}",
                         1000, &e);
    CHECK(c);
    if (c) {
        int differ = 0;
        for (size_t p = 0; p < 50; p++)
            differ |= api_study_value_number(a, p, 0) != api_study_value_number(c, p, 0);
        CHECK(differ);
    }
    double r = 0; /* rank correlation of factors 0 and 2 stays small for independent perms */
    for (size_t p = 0; p < 50; p++)
        r += (api_study_value_number(a, p, 0) - 0.275) * (api_study_value_number(a, p, 2) - 200);
    CHECK(fabs(r) < 50 * 0.225 * 100 * 0.9);
    api_study_free(a);
    api_study_free(b);
    api_study_free(c);
}

static void test_replicates(void) {
    api_errors e;
    api_study *s =
        parse("{\"base\":{\"scenario\":\"local\",\"output\":{\"noise\":{\"snr_db\":20}}},"
              "\"factors\":[{\"path\":\"params.defects.local.depth\",\"values\":[0.1,0.2]}],"
              "\"replicates\":3}",
              1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    if (!s) return;
    CHECK_EQ_INT(api_study_jobs(s), 6);
    for (size_t j = 0; j < 6; j++) {
        cJSON *b = api_study_job_body(s, j);
        CHECK(num_at(b, "output", "noise", "seed", NULL) == (double)(j % 3 + 1));
        CHECK(num_at(b, "params", "defects", "local", "depth") == (j < 3 ? 0.1 : 0.2));
        CHECK(job_valid(b));
        cJSON_Delete(b);
    }
    cJSON *bl = api_study_baseline_body(s, 2);
    CHECK(num_at(bl, "output", "noise", "seed", NULL) == 3);
    cJSON_Delete(bl);
    api_study_free(s);
}

static void test_bad_input(void) {
    static const struct {
        const char *body;
        int status;
        const char *path, *text;
    } cases[] = {
        {"{\"factors\":[{\"path\":\"params.engine.rpm\",\"values\":[1]}]}", 422, "factors[0].path",
         "no job parameter"},
        {"{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"values\":[1200,-5]}]}", 422,
         "factors[0].values[1]", NULL},
        {"{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"values\":[1200,\"x\"]}]}", 400,
         "factors[0].values[1]", "expected a number"},
        {"{\"factors\":[{\"path\":\"params.gear.Z12\",\"values\":[20.5]}]}", 422,
         "factors[0].values[0]", "integer"},
        {"{\"base\":{\"scenario\":\"local\",\"params\":{\"defects\":{\"local\":{\"tooth\":15}}}},"
         "\"factors\":[{\"path\":\"params.gear.Z12\",\"values\":[20,10]}]}",
         422, "factors (point 1)", "params.defects.local.tooth"},
        {"{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000}]}", 422,
         "factors[0].count", "missing"},
        {"{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"from\":0,\"to\":3000,\"count\":3,"
         "\"spacing\":\"log\"}]}",
         422, "factors[0]", "log spacing"},
        {"{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000,"
         "\"count\":3,\"spacing\":\"cubic\"}]}",
         422, "factors[0].spacing", NULL},
        {"{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000,"
         "\"count\":100},{\"path\":\"params.engine.Tp\",\"from\":100,\"to\":300,\"count\":100}]}",
         422, "factors", "more than 1000 jobs"},
        {"{\"design\":{\"kind\":\"random\",\"samples\":5000},\"factors\":[{\"path\":"
         "\"params.engine.Tp\",\"from\":100,\"to\":300}]}",
         422, "design.samples", NULL},
        {"{\"design\":{\"kind\":\"random\"},\"factors\":[]}", 422, "design.samples", "missing"},
        {"{\"design\":{\"kind\":\"sobol\"}}", 422, "design.kind", NULL},
        {"{\"replicates\":3}", 422, "replicates", "noise"},
        {"{\"replicates\":0}", 422, "replicates", NULL},
        {"{\"keep\":{\"signals\":[\"dte\",\"DTE\"]}}", 422, "keep.signals[1]", "no signal"},
        {"{\"base\":{\"params\":{\"engine\":{\"speed\":1}}}}", 400, "base.params.engine.speed",
         "unknown member"},
        {"{\"factor\":[]}", 400, "factor", "unknown member"},
        {"{\"factors\":[{\"path\":\"scenario\",\"values\":[\"local\",\"broken\"]}]}", 422,
         "factors[0].values[1]", "unknown scenario"},
        {"{\"factors\":[{\"path\":\"scenario\",\"from\":1,\"to\":2,\"count\":2}]}", 422,
         "factors[0]", "values, not a range"},
        {"{\"factors\":[{\"path\":\"params.engine.Tp\",\"values\":[100]},"
         "{\"path\":\"params.engine.Tp\",\"values\":[200]}]}",
         422, "factors[1].path", "already varies"},
        {"[1]", 400, "", "object"},
        {"{\"factors\":[{\"path\":\"params.engine.Tp\",\"values\":[1e999]}]}", 422,
         "factors[0].values[0]", "finite"},
        {"{\"factors\":[{\"path\":\"output.anti_alias\",\"values\":[0,1]}]}", 422,
         "factors[0].path", "a boolean, not a numeric factor"},
        {"{\"base\":{\"output\":{\"anti_alias\":0}}}", 400, "base.output.anti_alias",
         "expected a boolean"},
        {"{\"base\":{\"output\":{\"anti_alias\":false}},\"baseline\":{}}", 422,
         "baseline.output.anti_alias", "true, but base's is false"},
        {"{\"baseline\":{\"output\":{\"anti_alias\":false}}}", 422, "baseline.output.anti_alias",
         "false, but base's is true"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        api_errors e;
        api_study *s = parse(cases[i].body, 1000, &e);
        CHECK_MSG(!s && e.status == cases[i].status, "case %zu: status %d, want %d", i, e.status,
                  cases[i].status);
        CHECK_MSG(has_error(&e, cases[i].path, cases[i].text), "case %zu: no error at '%s'", i,
                  cases[i].path);
        api_study_free(s);
    }
}

/* What only a combination breaks: found at its point, however large the design (the first
 * bad point of the second design is tooth 10 x Z12 10: index 10 * 21 * 10). */
static void test_combinations(void) {
    api_errors e;
    api_study *s = parse("{\"base\":{\"scenario\":\"local\"},\"factors\":["
                         "{\"path\":\"params.defects.local.tooth\",\"values\":[0,15]},"
                         "{\"path\":\"params.gear.Z12\",\"values\":[20,10]}]}",
                         1000, &e);
    CHECK(!s && e.status == 422);
    CHECK(has_error(&e, "factors (point 3)", "params.defects.local.tooth"));
    api_study_free(s);
    s = parse("{\"base\":{\"scenario\":\"local\"},\"factors\":["
              "{\"path\":\"params.defects.local.tooth\",\"from\":0,\"to\":15,\"count\":16},"
              "{\"path\":\"params.gear.Z12\",\"from\":10,\"to\":30,\"count\":21},"
              "{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000,\"count\":10}]}",
              100000, &e);
    CHECK(!s && e.status == 422);
    CHECK(
        has_error(&e, "factors (point 2100)", "params.defects.local.tooth=10, params.gear.Z12=10"));
    api_study_free(s);
}

static void test_round_trip(void) {
    api_errors e;
    api_study *s = parse("{\"label\":\"depth sweep\",\"keep\":{\"signals\":[\"dte\"]},"
                         "\"factors\":[{\"path\":\"params.defects.local.depth\",\"from\":0,"
                         "\"to\":0.5,\"count\":6}],\"base\":{\"scenario\":\"local\"}}",
                         1000, &e);
    CHECK(s);
    if (!s) return;
    CHECK(api_study_keep_signals(s) == (uint64_t)1 << dt_signal_find("dte"));
    cJSON *j = api_study_to_json(s);
    char *t = cJSON_PrintUnformatted(j);
    api_study *s2 = parse(t, 1000, &e);
    CHECK_MSG(s2, "the canonical input does not parse: %s", e.detail);
    if (s2) {
        CHECK_EQ_INT(api_study_points(s2), 6);
        for (size_t p = 0; p < 6; p++)
            CHECK(api_study_value_number(s, p, 0) == api_study_value_number(s2, p, 0));
        CHECK(!strcmp(api_study_label(s2), "depth sweep"));
    }
    free(t);
    cJSON_Delete(j);
    api_study_free(s);
    api_study_free(s2);
}

static api_study *parse_lim(const char *body, double max_duration, size_t max_samples,
                            api_errors *e) {
    api_study *s = NULL;
    api_study_opts o = {
        .max_jobs = 200000, .max_duration = max_duration, .max_samples = max_samples};
    api_study_parse_opts(body, strlen(body), &o, &s, e);
    return s;
}

/* A factor of one level: one point, also when loaded back from the canonical input (no job
 * limit there: the product of levels must not overflow). */
static void test_one_level(void) {
    const char *bodies[] = {
        "{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"values\":[800]}]}",
        "{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"from\":800,\"to\":900,"
        "\"count\":1}]}",
    };
    for (size_t k = 0; k < 2; k++) {
        api_errors e;
        api_study *s = parse(bodies[k], 1000, &e);
        CHECK_MSG(s, "case %zu: %s", k, e.detail);
        if (!s) continue;
        CHECK_EQ_INT(api_study_points(s), 1);
        cJSON *j = api_study_to_json(s);
        char *t = cJSON_PrintUnformatted(j);
        api_study *l = NULL;
        CHECK(api_study_load(t, strlen(t), &l, &e) == 0);
        if (l) {
            CHECK_EQ_INT(api_study_points(l), 1);
            CHECK(api_study_value_number(l, 0, 0) == 800);
        }
        free(t);
        cJSON_Delete(j);
        api_study_free(l);
        api_study_free(s);
    }
}

/* Every point against the server's limits, wherever it lies in the design. */
static void test_limits_per_point(void) {
    api_errors e;
    /* the middle point runs 40 s, over a limit of 30 */
    api_study *s = parse_lim("{\"factors\":[{\"path\":\"output.duration\",\"values\":[1,40,1]}]}",
                             30, 600000, &e);
    CHECK(!s && e.status == 422);
    CHECK(has_error(&e, "factors (point 1)", "output.duration=40"));
    CHECK(has_error(&e, "factors (point 1)", "max_duration"));
    api_study_free(s);
    /* (30 - 0.5) s x 1e6 Hz = 29.5 M samples at point 1 only; 30 s x 20 kHz and 1 s x 1 MHz
     * stay under 600 000 */
    s = parse_lim("{\"factors\":[{\"path\":\"output.duration\",\"values\":[30,1]},"
                  "{\"path\":\"output.sample_rate\",\"values\":[20000,1e6]}]}",
                  30, 600000, &e);
    CHECK(!s && e.status == 422);
    CHECK(has_error(&e, "factors (point 1)", "29500000 samples"));
    /* and its matched baseline (same duration and rate: neither is a defect path) */
    CHECK(has_error(&e, "baseline (matched baseline 1)", "29500000 samples"));
    CHECK_EQ_INT(e.n, 2);
    api_study_free(s);
    /* the same design without the bad pair passes */
    s = parse_lim("{\"factors\":[{\"path\":\"output.duration\",\"values\":[30,1]},"
                  "{\"path\":\"output.sample_rate\",\"values\":[20000]}]}",
                  30, 600000, &e);
    CHECK_MSG(s, "%s", e.detail);
    api_study_free(s);
    /* the base over the limit with every point overriding it: accepted; the baseline (the
     * base without defects by default) is a job of its own */
    s = parse_lim("{\"base\":{\"output\":{\"duration\":50}},\"baseline\":{},"
                  "\"factors\":[{\"path\":\"output.duration\",\"values\":[1,2]}]}",
                  30, 600000, &e);
    CHECK_MSG(s, "%s", e.detail);
    api_study_free(s);
    s = parse_lim("{\"base\":{\"output\":{\"duration\":50}},"
                  "\"factors\":[{\"path\":\"output.duration\",\"values\":[1,2]}]}",
                  30, 600000, &e);
    CHECK_MSG(s, "%s", e.detail); /* the matched baselines take the durations 1 and 2 */
    api_study_free(s);
    /* a defect factor leaves the baseline's own duration to the one baseline */
    s = parse_lim("{\"base\":{\"output\":{\"duration\":1}},\"baseline\":{\"output\":"
                  "{\"duration\":50}},"
                  "\"factors\":[{\"path\":\"params.defects.local.depth\",\"values\":[0.1]}]}",
                  30, 600000, &e);
    CHECK(!s && has_error(&e, "baseline.output.duration", "max_duration"));
    api_study_free(s);
    /* no factor: the base itself */
    s = parse_lim("{\"base\":{\"output\":{\"duration\":50}}}", 30, 600000, &e);
    CHECK(!s && has_error(&e, "base.output.duration", "max_duration"));
    api_study_free(s);
}

/* Values are checked alone and points as wholes: Z12 160..200 x tooth 0..150 has no bad point
 * (every tooth is below every Z12), and "balanced" is a value of load.Td. */
static void test_values_not_against_base(void) {
    api_errors e;
    api_study *s = parse("{\"base\":{\"scenario\":\"local\"},\"factors\":["
                         "{\"path\":\"params.gear.Z12\",\"values\":[160,200]},"
                         "{\"path\":\"params.defects.local.tooth\",\"values\":[0,150]}]}",
                         1000, &e);
    CHECK_MSG(s, "Z12 x tooth refused: %s", e.detail);
    if (s) {
        for (size_t j = 0; j < api_study_jobs(s); j++) {
            cJSON *b = api_study_job_body(s, j);
            CHECK(job_valid(b));
            cJSON_Delete(b);
        }
    }
    api_study_free(s);
    s = parse("{\"factors\":[{\"path\":\"params.load.Td\",\"values\":[\"balanced\",-120]}]}", 1000,
              &e);
    CHECK_MSG(s, "balanced refused: %s", e.detail);
    if (s) {
        cJSON *b = api_study_job_body(s, 0);
        const cJSON *td = cJSON_GetObjectItemCaseSensitive(
            cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(b, "params"), "load"),
            "Td");
        CHECK(cJSON_IsString(td) && !strcmp(td->valuestring, "balanced"));
        CHECK(job_valid(b));
        cJSON_Delete(b);
        CHECK(isnan(api_study_value_number(s, 0, 0)));
        CHECK(api_study_value_number(s, 1, 0) == -120);
    }
    api_study_free(s);
    s = parse("{\"factors\":[{\"path\":\"params.load.Td\",\"values\":[\"balance\"]}]}", 1000, &e);
    CHECK(!s && e.status == 400 && has_error(&e, "factors[0].values[0]", "balanced"));
    api_study_free(s);
}

/* A random design checks the samples it has: tooth in 0..150 against Z12 in 100..200 is
 * refused exactly when one of its samples has tooth >= Z12 (found here from the design's
 * values, loaded without checks), and the error names the first such sample. */
static void test_random_samples(void) {
    int refused = 0, accepted = 0;
    for (int seed = 1; seed <= 30; seed++) {
        char body[400];
        snprintf(body, sizeof body,
                 "{\"base\":{\"scenario\":\"local\"},\"design\":{\"kind\":\"random\","
                 "\"samples\":3,\"seed\":%d},\"factors\":["
                 "{\"path\":\"params.gear.Z12\",\"from\":100,\"to\":200},"
                 "{\"path\":\"params.defects.local.tooth\",\"from\":0,\"to\":150}]}",
                 seed);
        api_errors e;
        api_study *all = NULL;
        CHECK(api_study_load(body, strlen(body), &all, &e) == 0);
        if (!all) continue;
        long bad = -1;
        for (size_t p = 0; p < 3 && bad < 0; p++)
            if (api_study_value_number(all, p, 1) >= api_study_value_number(all, p, 0))
                bad = (long)p;
        api_study *s = parse(body, 1000, &e);
        if (bad < 0) {
            CHECK_MSG(s, "seed %d: refused without a bad sample: %s", seed, e.detail);
            accepted++;
        } else {
            char at[64];
            snprintf(at, sizeof at, "factors (point %ld)", bad);
            CHECK_MSG(!s && has_error(&e, at, "tooth"), "seed %d: point %ld not named", seed, bad);
            refused++;
        }
        api_study_free(s);
        api_study_free(all);
    }
    CHECK_MSG(refused && accepted, "refused %d, accepted %d: no case of each", refused, accepted);
}

/* The Latin hypercube of the compact form is the one the previous code held as a matrix:
 * the same splitmix64 stream, each factor's shuffle then its n positions (a reference
 * written out here). Stored studies keep their points. */
static uint64_t ref_next(uint64_t *s) {
    uint64_t z = (*s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}
static void test_lhs_reference(void) {
    enum { N = 37, NF = 3 };
    const char *body = "{\"design\":{\"kind\":\"random\",\"samples\":37,\"seed\":12345},"
                       "\"factors\":[{\"path\":\"params.engine.Tp\",\"from\":100,\"to\":300},"
                       "{\"path\":\"params.engine.speed_rpm\",\"from\":600,\"to\":3000},"
                       "{\"path\":\"params.engine.Tpm\",\"from\":0,\"to\":250}]}";
    api_errors e;
    api_study *s = parse(body, 1000, &e);
    CHECK(s);
    if (!s) return;
    double unit[N][NF];
    size_t perm[N];
    uint64_t st = 12345;
    for (size_t i = 0; i < NF; i++) {
        for (size_t k = 0; k < N; k++)
            perm[k] = k;
        for (size_t k = N; k > 1; k--) {
            size_t r = (size_t)(ref_next(&st) % k), t = perm[k - 1];
            perm[k - 1] = perm[r];
            perm[r] = t;
        }
        for (size_t k = 0; k < N; k++)
            unit[k][i] = ((double)perm[k] + (double)(ref_next(&st) >> 11) * 0x1.0p-53) / N;
    }
    const double lo[NF] = {100, 600, 0}, hi[NF] = {300, 3000, 250};
    int same = 1;
    for (size_t p = 0; p < N; p++)
        for (size_t i = 0; i < NF; i++)
            same &= api_study_value_number(s, p, i) == lo[i] + unit[p][i] * (hi[i] - lo[i]);
    CHECK(same);
    api_study_free(s);
}

/* The 160 KB study of issue 20 (8 factors x 10 000 values, random design): accepted, and
 * loaded back from its canonical input it makes the same jobs. */
static void test_big_values(void) {
    enum { NV = 10000 };
    size_t cap = 1 << 20, len = 0;
    char *b = malloc(cap);
    const char *paths[8] = {"params.engine.speed_rpm", "params.engine.Tp", "params.engine.Tpm",
                            "params.clutch.P",         "params.brake.N",   "params.damping.lambda",
                            "params.gear.ks",          "params.shafts.K1"};
    const double base[8] = {600, 100, 50, 2e5, 500, 5, 2e8, 2e5};
    len += (size_t)snprintf(b + len, cap - len,
                            "{\"design\":{\"kind\":\"random\",\"samples\":1000,\"seed\":3},"
                            "\"factors\":[");
    for (int i = 0; i < 8; i++) {
        len += (size_t)snprintf(b + len, cap - len, "%s{\"path\":\"%s\",\"values\":[", i ? "," : "",
                                paths[i]);
        for (int j = 0; j < NV; j++)
            len += (size_t)snprintf(b + len, cap - len, "%s%g", j ? "," : "",
                                    base[i] * (1 + (j % 9) / 10.0));
        len += (size_t)snprintf(b + len, cap - len, "]}");
    }
    len += (size_t)snprintf(b + len, cap - len, "]}");
    CHECK(len > 160000);
    api_errors e;
    api_study *s = parse(b, 100000, &e);
    CHECK_MSG(s, "%s", e.detail);
    if (s) {
        cJSON *j = api_study_to_json(s);
        char *t = cJSON_PrintUnformatted(j);
        api_study *l = NULL;
        CHECK(api_study_load(t, strlen(t), &l, &e) == 0);
        for (size_t k = 0; l && k < api_study_jobs(s); k += 97) {
            cJSON *x = api_study_job_body(s, k), *y = api_study_job_body(l, k);
            char *tx = cJSON_PrintUnformatted(x), *ty = cJSON_PrintUnformatted(y);
            CHECK_MSG(!strcmp(tx, ty), "job %zu differs", k);
            /* each value is one of the factor's own */
            for (size_t i = 0; i < 8; i++) {
                double v = api_study_value_number(s, k, i), r = v / base[i] - 1;
                CHECK(r >= -1e-12 && r < 0.9 && fabs(r * 10 - floor(r * 10 + 0.5)) < 1e-9);
            }
            free(tx);
            free(ty);
            cJSON_Delete(x);
            cJSON_Delete(y);
        }
        free(t);
        cJSON_Delete(j);
        api_study_free(l);
    }
    api_study_free(s);
    free(b);
}

/* Matched baselines (API.md Studies): one per combination of the non-defect factors' values
 * and replicate, each with those values and the defects off; every point maps to the one of
 * its own values. Counted by hand: depth (3) x speed (2) -> 2 baselines per replicate. */
static void test_matched(void) {
    api_errors e;
    api_study *s =
        parse("{\"base\":{\"scenario\":\"local\",\"output\":{\"duration\":0.3,\"discard\":0.1,"
              "\"noise\":{\"snr_db\":30}}},\"replicates\":2,"
              "\"factors\":[{\"path\":\"params.defects.local.depth\",\"values\":[0,0.1,0.2]},"
              "{\"path\":\"params.engine.speed_rpm\",\"values\":[800,1200]}]}",
              1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    if (!s) return;
    CHECK_EQ_INT(api_study_combinations(s), 2);
    CHECK_EQ_INT(api_study_baselines(s), 4);
    CHECK(api_study_factor_defect(s, 0) && !api_study_factor_defect(s, 1));
    for (size_t p = 0; p < 6; p++) {
        size_t c = api_study_matched(s, p);
        CHECK_EQ_INT(c, p % 2); /* speed is the fastest factor: 800, 1200, 800, ... */
        cJSON *pb = api_study_job_body(s, 2 * p);
        for (size_t r = 0; r < 2; r++) {
            cJSON *bl = api_study_baseline_body(s, c * 2 + r);
            CHECK(num_at(bl, "params", "engine", "speed_rpm", NULL) ==
                  num_at(pb, "params", "engine", "speed_rpm", NULL));
            CHECK(num_at(bl, "output", "noise", "seed", NULL) == (double)(r + 1));
            const cJSON *d = cJSON_GetObjectItemCaseSensitive(
                cJSON_GetObjectItemCaseSensitive(bl, "params"), "defects");
            CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(d, "local")));
            CHECK(job_valid(bl));
            cJSON_Delete(bl);
        }
        cJSON_Delete(pb);
    }
    api_study_free(s);
    /* speed first: points 0..2 at 800, 3..5 at 1200 */
    s = parse("{\"base\":{\"scenario\":\"local\"},\"factors\":[{\"path\":"
              "\"params.engine.speed_rpm\",\"values\":[800,1200]},{\"path\":"
              "\"params.defects.local.depth\",\"values\":[0,0.1,0.2]}]}",
              1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    for (size_t p = 0; s && p < 6; p++)
        CHECK_EQ_INT(api_study_matched(s, p), p / 3);
    api_study_free(s);
    /* every factor a defect path: one baseline, the baseline body as given */
    s = parse("{\"base\":{\"scenario\":\"local\"},\"factors\":[{\"path\":"
              "\"params.defects.local.depth\",\"values\":[0,0.1]}],\"baseline\":{\"params\":"
              "{\"engine\":{\"speed_rpm\":900}}}}",
              1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    if (s) {
        CHECK_EQ_INT(api_study_baselines(s), 1);
        cJSON *bl = api_study_baseline_body(s, 0);
        CHECK(num_at(bl, "params", "engine", "speed_rpm", NULL) == 900);
        cJSON_Delete(bl);
    }
    api_study_free(s);
    /* a random design with a speed range: each point its own baseline */
    s = parse("{\"design\":{\"kind\":\"random\",\"samples\":5},\"factors\":[{\"path\":"
              "\"params.engine.speed_rpm\",\"from\":700,\"to\":1300}]}",
              1000, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    for (size_t p = 0; s && p < 5; p++) {
        CHECK_EQ_INT(api_study_matched(s, p), p);
        cJSON *bl = api_study_baseline_body(s, p);
        CHECK(num_at(bl, "params", "engine", "speed_rpm", NULL) == api_study_value_number(s, p, 0));
        cJSON_Delete(bl);
    }
    api_study_free(s);
    /* the job limit counts the baselines: 6 points + 2 baselines = 8 > 7 */
    const char *b7 = "{\"factors\":[{\"path\":\"params.defects.local.depth\",\"values\":"
                     "[0,0.1,0.2]},{\"path\":\"params.engine.speed_rpm\",\"values\":"
                     "[800,1200]}]}";
    s = parse(b7, 7, &e);
    CHECK(!s && e.status == 422 && has_error(&e, "factors", "would need 8 jobs"));
    api_study_free(s);
    s = parse(b7, 8, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    cJSON *canon = s ? api_study_to_json(s) : NULL;
    const cJSON *mode = cJSON_GetObjectItemCaseSensitive(canon, "baselines");
    CHECK(cJSON_IsString(mode) && !strcmp(mode->valuestring, "matched"));
    cJSON_Delete(canon);
    api_study_free(s);
    /* "baselines": "single": one baseline at the base's values, 6 + 1 jobs */
    const char *single = "{\"baselines\":\"single\",\"factors\":[{\"path\":"
                         "\"params.defects.local.depth\",\"values\":[0,0.1,0.2]},{\"path\":"
                         "\"params.engine.speed_rpm\",\"values\":[800,1200]}]}";
    s = parse(single, 7, &e);
    CHECK_MSG(s, "status %d: %s", e.status, e.detail);
    if (s) {
        CHECK_EQ_INT(api_study_baselines(s), 1);
        CHECK_EQ_INT(api_study_matched(s, 5), 0);
        cJSON *bl = api_study_baseline_body(s, 0);
        CHECK(isnan(num_at(bl, "params", "engine", "speed_rpm", NULL)));
        cJSON_Delete(bl);
    }
    api_study_free(s);
    /* a stored input without the member (written before matched baselines): single */
    const char *old = "{\"factors\":[{\"path\":\"params.engine.speed_rpm\",\"values\":"
                      "[800,1200]}]}";
    api_errors le;
    CHECK(api_study_load(old, strlen(old), &s, &le) == 0);
    if (s) CHECK_EQ_INT(api_study_baselines(s), 1);
    api_study_free(s);
    s = parse("{\"baselines\":\"some\"}", 10, &e);
    CHECK(!s && e.status == 422 && has_error(&e, "baselines", "matched or single"));
    s = parse("{\"baselines\":1}", 10, &e);
    CHECK(!s && e.status == 400 && has_error(&e, "baselines", "expected a string"));
}

int main(void) {
    test_grid();
    test_anti_alias_base();
    test_log_and_integer();
    test_lhs();
    test_replicates();
    test_bad_input();
    test_combinations();
    test_round_trip();
    test_one_level();
    test_limits_per_point();
    test_values_not_against_base();
    test_random_samples();
    test_lhs_reference();
    test_big_values();
    test_matched();
    return test_summary("test_study");
}
