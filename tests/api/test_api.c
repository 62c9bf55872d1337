/* test_api: the JSON face of the core.
 * - every class of bad input with its status and exact JSON path;
 * - scenario / defects switch semantics;
 * - canonical round trip parse(to_json(x)) == x;
 * - the float formatter: round trip (strtof) over millions of random bit patterns, subnormals,
 *   powers of ten, neighbours of each; shortest length against %.Ng; speed (printed only);
 * - spectrum / signal / problem / job / model / summary JSON parse back with cJSON. */
#include "api.h"
#include "api_internal.h"
#include "test.h"
#include <float.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static api_request req;
static api_errors errs;

static int parse(const char *body) {
    return api_request_parse(body, strlen(body), &req, &errs);
}

static int has_path(const char *path) {
    for (size_t i = 0; i < errs.n; i++)
        if (!strcmp(errs.items[i].path, path)) return 1;
    return 0;
}

static void dump_errs(void) {
    fprintf(stderr, "  status %d detail \"%s\" offset %ld\n", errs.status, errs.detail,
            errs.offset);
    for (size_t i = 0; i < errs.n; i++)
        fprintf(stderr, "    %s: %s\n", errs.items[i].path, errs.items[i].message);
}

#define EXPECT_ERR(body, st, path)                                                                 \
    do {                                                                                           \
        int s_ = parse(body);                                                                      \
        CHECK_MSG(s_ == (st) && errs.status == (st) && has_path(path),                             \
                  "body %s: want %d at \"%s\"", body, st, path);                                   \
        if (!(s_ == (st) && has_path(path))) dump_errs();                                          \
    } while (0)

static void test_malformed(void) {
    /* after the key ends at byte 11 and a space, byte 12 should be ':' */
    EXPECT_ERR("{\"scenario\" \"local\"}", 400, "");
    CHECK_EQ_INT(errs.offset, 12);
    CHECK(strstr(errs.detail, "byte 12") != NULL);
    EXPECT_ERR("{} x", 400, "");
    CHECK_EQ_INT(errs.offset, 3);
    EXPECT_ERR("", 400, "");
    CHECK_EQ_INT(errs.offset, 0);
    EXPECT_ERR("{\"params\": {\"engine\": {\"Tp\": 1,}}}", 400, "");
    CHECK(errs.offset > 20 && errs.offset <= 32);
    EXPECT_ERR("{\"label\": NaN}", 400, "");
    CHECK_EQ_INT(errs.offset, 10);
    /* a NUL byte inside the body (length-delimited) */
    const char nul[] = "{\"label\":\"a\0b\"}";
    CHECK_EQ_INT(api_request_parse(nul, sizeof nul - 1, &req, &errs), 400);
    CHECK_EQ_INT(errs.offset, 11);
    /* invalid UTF-8: lone continuation byte, overlong, surrogate */
    EXPECT_ERR("{\"label\": \"a\x80\"}", 400, "label");
    CHECK_EQ_INT(errs.offset, 12);
    EXPECT_ERR("{\"label\": \"\xc0\xaf\"}", 400, "label");
    EXPECT_ERR("{\"label\": \"\xed\xa0\x80\"}", 400, "label");
    CHECK_EQ_INT(parse("{\"label\": \"caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80\"}"), 0);
    CHECK(!strcmp(req.label, "caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80"));
    /* non-object top level */
    EXPECT_ERR("[1, 2]", 400, "");
    EXPECT_ERR("\"local\"", 400, "");
    EXPECT_ERR("null", 400, "");
}

/* RFC 8259 strictness cJSON lacks: only space, tab, LF, CR between tokens; number syntax;
 * no \u0000 in a string. Each a 400 at the JSON path where it is, with its byte offset. */
static void test_strict_json(void) {
    static const unsigned char bytes[] = {0x00, 0x07, 0x0b, 0x0c, 0x1b, 0x01, 0x1f, 0x7f};
    for (size_t i = 0; i < sizeof bytes; i++) {
        char body[64];
        /* {"params":{"engine":{"speed_rpm":<b>1200}}}: the byte at offset 33 */
        int n = snprintf(body, sizeof body, "{\"params\":{\"engine\":{\"speed_rpm\":X1200}}}");
        body[33] = (char)bytes[i];
        CHECK_EQ_INT(api_request_parse(body, (size_t)n, &req, &errs), 400);
        CHECK_EQ_INT(errs.offset, 33);
        CHECK_MSG(has_path("params.engine.speed_rpm"), "byte 0x%02x: path", bytes[i]);
        if (!has_path("params.engine.speed_rpm")) dump_errs();
        /* before the value and after it */
        char lead[8] = {(char)bytes[i], '{', '}'}, trail[8] = {'{', '}', (char)bytes[i]};
        CHECK_EQ_INT(api_request_parse(lead, 3, &req, &errs), 400);
        CHECK_EQ_INT(errs.offset, 0);
        CHECK_EQ_INT(api_request_parse(trail, 3, &req, &errs), 400);
        CHECK_EQ_INT(errs.offset, 2);
        /* the modal parser shares the scan */
        dt_params p;
        CHECK_EQ_INT(api_modal_request_parse(body, (size_t)n, &p, &errs), 400);
    }
    /* the four whitespace bytes are fine anywhere between tokens */
    CHECK_EQ_INT(
        parse(" \t\r\n{ \t\r\n\"params\" \t\r\n: {\"engine\":{\"speed_rpm\"\r\n:\t1200 }}\n}\r\n"),
        0);
    CHECK(req.job.params.engine.speed_rpm == 1200);
    /* numbers: the grammar -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)? */
    static const struct {
        const char *num, *why;
    } badnum[] = {
        {"01200", "leading zero"},  {"00", "leading zero"},      {"-01", "leading zero"},
        {"1200.", "decimal point"}, {"1.e3", "decimal point"},   {"-", "digit after its sign"},
        {"1e", "exponent"},         {"1e+", "exponent"},         {"1.5e-", "exponent"},
        {"1-2", "not one number"},  {"1.2.3", "not one number"}, {"--1", "digit after its sign"},
    };
    for (size_t i = 0; i < sizeof badnum / sizeof badnum[0]; i++) {
        char body[96];
        snprintf(body, sizeof body, "{\"params\": {\"engine\": {\"speed_rpm\": %s}}}",
                 badnum[i].num);
        EXPECT_ERR(body, 400, "params.engine.speed_rpm");
        CHECK_EQ_INT(errs.offset, 36);
        CHECK_MSG(errs.n && strstr(errs.items[0].message, badnum[i].why), "%s: message %s",
                  badnum[i].num, errs.n ? errs.items[0].message : "");
    }
    static const char *const goodnum[] = {"1200",   "1200.0",   "1.2e3",
                                          "1.2E+3", "12000e-1", "0.12e4"};
    for (size_t i = 0; i < sizeof goodnum / sizeof goodnum[0]; i++) {
        char body[96];
        snprintf(body, sizeof body, "{\"params\": {\"engine\": {\"speed_rpm\": %s}}}", goodnum[i]);
        CHECK_MSG(parse(body) == 0 && req.job.params.engine.speed_rpm == 1200, "%s", goodnum[i]);
    }
    CHECK_EQ_INT(parse("{\"params\": {\"load\": {\"Td\": -0}}}"), 0);
    CHECK_EQ_INT(parse("{\"params\": {\"load\": {\"Td\": 0}}}"), 0);
    /* a number in an array element is named by its index */
    EXPECT_ERR("{\"label\": [1, 02]}", 400, "label[1]");
    /* \u0000 cuts a C string: refused; an escaped backslash before u0000 text is fine */
    EXPECT_ERR("{\"label\": \"ab\\u0000cd\"}", 400, "label");
    CHECK_EQ_INT(errs.offset, 13);
    CHECK(strstr(errs.detail, "\\u0000") != NULL);
    CHECK_EQ_INT(parse("{\"label\": \"ab\\\\u0000cd\"}"), 0);
    CHECK(!strcmp(req.label, "ab\\u0000cd"));
    CHECK_EQ_INT(parse("{\"label\": \"a\\u0001b\"}"), 0);
    CHECK(req.label[1] == 1 && strlen(req.label) == 3);
    /* a key with a control character names the object it is in */
    EXPECT_ERR("{\"params\": {\"eng\x01ine\": {}}}", 400, "params");
}

/* api_request_parse_opts: a replaced scenario goes through the same validation as the body
 * (1e309 is not turned into null); a job object stands for its input. */
static void test_parse_opts(void) {
    const char *inf = "{\"scenario\":\"healthy\",\"params\":{\"defects\":{\"local\":1e309}}}";
    api_parse_opts po = {"local", 0};
    CHECK_EQ_INT(api_request_parse(inf, strlen(inf), &req, &errs), 400);
    CHECK(has_path("params.defects.local"));
    CHECK_EQ_INT(api_request_parse_opts(inf, strlen(inf), &po, &req, &errs), 400);
    CHECK(has_path("params.defects.local"));
    const char *h =
        "{\"scenario\":\"healthy\",\"params\":{\"engine\":{\"Tp\":300.00000000000006}}}";
    CHECK_EQ_INT(api_request_parse_opts(h, strlen(h), &po, &req, &errs), 0);
    CHECK(req.scenario == DT_LOCAL && req.job.params.defects.local_on);
    CHECK(req.job.params.engine.Tp == 300.00000000000006);
    /* the file's own scenario member, even a bad one, is replaced */
    const char *bs = "{\"scenario\":\"nosuch\"}";
    CHECK_EQ_INT(api_request_parse_opts(bs, strlen(bs), &po, &req, &errs), 0);
    po.scenario = "broken";
    CHECK_EQ_INT(api_request_parse_opts("{}", 2, &po, &req, &errs), 422);
    CHECK(has_path("scenario"));
    /* a job object */
    const char *job =
        "{\"id\":\"x\",\"state\":\"succeeded\",\"progress\":1,\"input\":{\"scenario\":"
        "\"local\",\"params\":{\"gear\":{\"Z12\":30.5}},\"label\":\"L\"},\"summary\":{},"
        "\"links\":{}}";
    api_parse_opts jo = {NULL, 1};
    CHECK_EQ_INT(api_request_parse_opts(job, strlen(job), &jo, &req, &errs), 422);
    CHECK(has_path("input.params.gear.Z12") && errs.n == 1);
    CHECK_EQ_INT(api_request_parse(job, strlen(job), &req, &errs), 400); /* the server's way */
    CHECK(has_path("input") && has_path("state"));
    const char *okjob = "{\"id\":\"x\",\"state\":\"succeeded\",\"input\":{\"scenario\":\"profile\","
                        "\"label\":\"L\"},\"summary\":null}";
    CHECK_EQ_INT(api_request_parse_opts(okjob, strlen(okjob), &jo, &req, &errs), 0);
    CHECK(req.scenario == DT_PROFILE && !strcmp(req.label, "L"));
}

/* The aliasing warning: fm = Z12 * rpm / 60; lines fm, 2fm, 3fm at or above fs/2 fold. */
static void test_aliasing(void) {
    char w[600];
    dt_job j;
    dt_job_default(&j);
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 0); /* 800 rpm: 3fm = 1200 Hz */
    CHECK(w[0] == '\0');
    /* output.anti_alias false: the point-sampled record folds what is at or above Nyquist
     * (the text from before the measurement chain, unchanged) */
    j.output.anti_alias = 0;
    j.params.engine.speed_rpm = 10000; /* fm = 30 * 10000 / 60 = 5000 Hz */
    j.params.gear.Z12 = 30;
    j.output.sample_rate = 20000; /* Nyquist 10 kHz = 2fm */
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 1);
    CHECK_MSG(!strcmp(w, "aliasing: 2fm = 10000 Hz, 3fm = 15000 Hz are at or above the Nyquist "
                         "frequency 10000 Hz (output.sample_rate 20000 Hz) and fold back into the "
                         "spectrum; output.sample_rate 31000 Hz or more holds fm's harmonics up "
                         "to 3fm and its sidebands up to fm + 3fp"),
              "%s", w);
    j.output.sample_rate = 30000; /* 3fm = 15 kHz = Nyquist: still folds */
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 1);
    CHECK_MSG(!strstr(w, "2fm") && strstr(w, "3fm = 15000 Hz"), "%s", w);
    j.output.sample_rate = 31000; /* the rate the warning names holds them */
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 0);
    /* anti_alias on (the default): what lies at or above 0.45 fs, in the transition band or
     * past it; 31 kHz (0.45 fs = 13950 Hz) no longer holds 3fm */
    j.output.anti_alias = 1;
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 1);
    CHECK_MSG(strstr(w, "aliasing: 3fm = 15000 Hz is at or above 0.45 x output.sample_rate = "
                        "13950 Hz (output.sample_rate 31000 Hz): the anti-alias filter "
                        "attenuates it in its transition band up to the Nyquist frequency "
                        "15500 Hz and removes it above; output.sample_rate 34000 Hz or more") &&
                  !strstr(w, "2fm"),
              "%s", w);
    j.output.sample_rate = 20000; /* 0.45 fs = 9 kHz: 2fm in the band's reach, fm below */
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 1);
    CHECK_MSG(strstr(w, "2fm = 10000 Hz, 3fm = 15000 Hz are at or above 0.45 x") &&
                  strstr(w, "attenuates them") && !strstr(w, " fm = "),
              "%s", w);
    j.output.sample_rate = 33000; /* 14850 Hz < 3fm */
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 1);
    j.output.sample_rate = 34000; /* 15300 Hz > 3fm = 15 kHz, > fm + 3fp = 5500 Hz */
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 0);
    /* a rate so low that fm itself is past 0.45 fs: every line named */
    dt_job_default(&j);
    j.output.sample_rate = 600; /* fm = 400 Hz > 270 Hz */
    CHECK_EQ_INT(api_aliasing_warning(&j, w, sizeof w), 1);
    CHECK_MSG(strstr(w, "aliasing: fm = 400 Hz, 2fm = 800 Hz, 3fm = 1200 Hz, fm + 3fp = 440 Hz "
                        "are at or above 0.45 x output.sample_rate = 270 Hz"),
              "%s", w);
    /* the transition band */
    double band[2];
    CHECK_EQ_INT(api_transition_band(&j, 600, band), 1);
    CHECK(band[0] == 270 && band[1] == 300);
    j.output.anti_alias = 0;
    CHECK_EQ_INT(api_transition_band(&j, 600, band), 0);
}

/* output.anti_alias (DIAGNOSTICS.md 8): a boolean, default true, always in the canonical form
 * (so a default job's physics key differs from a point-sampled one's, and from that of a job
 * stored before the member existed, whose canonical form had no anti_alias). */
static void test_anti_alias(void) {
    CHECK_EQ_INT(parse("{}"), 0);
    CHECK_EQ_INT(req.job.output.anti_alias, 1);
    cJSON *j = api_request_to_json(&req);
    const cJSON *aa = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "output"), "anti_alias");
    CHECK(cJSON_IsTrue(aa));
    char *on = cJSON_PrintUnformatted(j);
    CHECK(strstr(on, "\"sample_rate\":20000,\"anti_alias\":true") != NULL);
    cJSON_Delete(j);
    CHECK_EQ_INT(parse("{\"output\": {\"anti_alias\": false}}"), 0);
    CHECK_EQ_INT(req.job.output.anti_alias, 0);
    j = api_request_to_json(&req);
    aa = cJSON_GetObjectItem(cJSON_GetObjectItem(j, "output"), "anti_alias");
    CHECK(cJSON_IsFalse(aa));
    char *off = cJSON_PrintUnformatted(j);
    CHECK(strcmp(on, off) != 0);
    /* the canonical text without the member (a job from before it) is neither */
    cJSON_DeleteItemFromObject(cJSON_GetObjectItem(j, "output"), "anti_alias");
    char *old = cJSON_PrintUnformatted(j);
    CHECK(strcmp(old, on) && strcmp(old, off));
    /* and reads back as the default, true */
    CHECK_EQ_INT(parse(old), 0);
    CHECK_EQ_INT(req.job.output.anti_alias, 1);
    free(on), free(off), free(old);
    cJSON_Delete(j);
    CHECK_EQ_INT(parse("{\"output\": {\"anti_alias\": true, \"sample_rate\": 600}}"), 0);
    CHECK_EQ_INT(req.job.output.anti_alias, 1);
    /* not a boolean: 400 by path, naming what came */
    EXPECT_ERR("{\"output\": {\"anti_alias\": 1}}", 400, "output.anti_alias");
    CHECK_MSG(strstr(errs.items[0].message, "expected a boolean, got a number") != NULL, "%s",
              errs.items[0].message);
    EXPECT_ERR("{\"output\": {\"anti_alias\": \"false\"}}", 400, "output.anti_alias");
    CHECK_MSG(strstr(errs.items[0].message, "a string") != NULL, "%s", errs.items[0].message);
    EXPECT_ERR("{\"output\": {\"anti_alias\": null}}", 400, "output.anti_alias");
    EXPECT_ERR("{\"output\": {\"anti_alias\": true, \"anti_alias\": false}}", 400,
               "output.anti_alias");
    /* solver has no such member */
    EXPECT_ERR("{\"solver\": {\"anti_alias\": true}}", 400, "solver.anti_alias");
}

static void test_depth(void) {
    char body[256];
    /* API_MAX_DEPTH + 1 nested arrays inside label */
    int d = API_MAX_DEPTH; /* the top object is level 1 */
    size_t o = (size_t)snprintf(body, sizeof body, "{\"label\":");
    for (int i = 0; i < d; i++)
        body[o++] = '[';
    for (int i = 0; i < d; i++)
        body[o++] = ']';
    body[o++] = '}';
    body[o] = '\0';
    /* named by the JSON path of the array that goes one level too deep */
    EXPECT_ERR(body, 400, "label[0][0][0][0][0][0][0][0][0][0][0][0][0][0][0]");
    CHECK_EQ_INT(errs.offset, 9 + d - 1);
    CHECK(strstr(errs.detail, "nested") != NULL);
    /* exactly API_MAX_DEPTH levels is not a depth error (but a wrong type for label) */
    o = (size_t)snprintf(body, sizeof body, "{\"label\":");
    for (int i = 0; i < d - 1; i++)
        body[o++] = '[';
    for (int i = 0; i < d - 1; i++)
        body[o++] = ']';
    body[o++] = '}';
    body[o] = '\0';
    EXPECT_ERR(body, 400, "label");
    /* brackets inside strings do not count */
    CHECK_EQ_INT(parse("{\"label\":\"[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\"}"), 0);
    /* very deep (beyond cJSON's own limit) is still a clean 400 */
    size_t big = 200000;
    char *deep = malloc(big + 1);
    memset(deep, '[', big);
    deep[big] = '\0';
    CHECK_EQ_INT(api_request_parse(deep, big, &req, &errs), 400);
    free(deep);
}

/* prefix + 100 000 members "Tp": 1 + suffix is one 400 naming path. */
static void test_many_members(const char *prefix, const char *suffix, const char *path) {
    const size_t n = 100000;
    size_t cap = strlen(prefix) + strlen(suffix) + n * 10 + 1, len = 0;
    char *body = malloc(cap);
    if (!body) return;
    len += (size_t)snprintf(body, cap, "%s", prefix);
    for (size_t i = 0; i < n; i++)
        len += (size_t)snprintf(body + len, cap - len, "%s\"Tp\": 1", i ? "," : "");
    snprintf(body + len, cap - len, "%s", suffix);
    EXPECT_ERR(body, 400, path);
    CHECK(errs.n == 1 && strstr(errs.items[0].message, "members"));
    free(body);
}

static void test_unknown_and_types(void) {
    EXPECT_ERR("{\"params\": {\"engine\": {\"Tpp\": 250}}}", 400, "params.engine.Tpp");
    CHECK(errs.n == 1);
    EXPECT_ERR("{\"foo\": 1}", 400, "foo");
    EXPECT_ERR("{\"solver\": {\"method\": \"rk4\", \"tol\": 1}}", 400, "solver.tol");
    EXPECT_ERR("{\"output\": {\"rate\": 1}}", 400, "output.rate");
    EXPECT_ERR("{\"params\": {\"motor\": {}}}", 400, "params.motor");
    EXPECT_ERR("{\"params\": {\"engine.Tp\": 250}}", 400, "params.engine.Tp");
    EXPECT_ERR("{\"params\": {\"defects\": {\"local\": {\"teeth\": 3}}}}", 400,
               "params.defects.local.teeth");
    EXPECT_ERR("{\"params\": {\"defects\": {\"global\": {}}}}", 400, "params.defects.global");
    /* wrong types */
    EXPECT_ERR("{\"params\": {\"engine\": {\"Tp\": \"300\"}}}", 400, "params.engine.Tp");
    EXPECT_ERR("{\"params\": {\"engine\": 300}}", 400, "params.engine");
    EXPECT_ERR("{\"params\": []}", 400, "params");
    EXPECT_ERR("{\"params\": {\"gear\": {\"Z12\": true}}}", 400, "params.gear.Z12");
    EXPECT_ERR("{\"params\": {\"gear\": {\"Z12\": null}}}", 400, "params.gear.Z12");
    EXPECT_ERR("{\"params\": {\"gear\": {\"Z12\": [30]}}}", 400, "params.gear.Z12");
    EXPECT_ERR("{\"output\": {\"duration\": \"1.5\"}}", 400, "output.duration");
    EXPECT_ERR("{\"output\": 3}", 400, "output");
    EXPECT_ERR("{\"solver\": {\"method\": 1}}", 400, "solver.method");
    EXPECT_ERR("{\"scenario\": 1}", 400, "scenario");
    EXPECT_ERR("{\"label\": 5}", 400, "label");
    EXPECT_ERR("{\"params\": {\"defects\": {\"local\": true}}}", 400, "params.defects.local");
    EXPECT_ERR("{\"params\": {\"load\": {\"Td\": \"unbalanced\"}}}", 400, "params.load.Td");
    EXPECT_ERR("{\"params\": {\"load\": {\"Td\": false}}}", 400, "params.load.Td");
    /* NaN-like strings are strings, not numbers */
    EXPECT_ERR("{\"params\": {\"gear\": {\"ks\": \"NaN\"}}}", 400, "params.gear.ks");
    CHECK(strstr(errs.items[0].message, "NaN") != NULL);
    EXPECT_ERR("{\"params\": {\"gear\": {\"ks\": \"Infinity\"}}}", 400, "params.gear.ks");
    EXPECT_ERR("{\"params\": {\"load\": {\"Td\": \"-Infinity\"}}}", 400, "params.load.Td");
    EXPECT_ERR("{\"output\": {\"sample_rate\": \"nan\"}}", 400, "output.sample_rate");
    /* overflowing literal -> not finite -> 422 */
    EXPECT_ERR("{\"params\": {\"gear\": {\"ks\": 1e999}}}", 422, "params.gear.ks");
    /* duplicates */
    EXPECT_ERR("{\"label\": \"a\", \"label\": \"b\"}", 400, "label");
    EXPECT_ERR("{\"params\": {\"engine\": {\"Tp\": 1, \"Tp\": 2}}}", 400, "params.engine.Tp");
    /* an object of 100 000 members (1.2 MB): one error naming the object, not 100 000
     * duplicate checks against every earlier sibling */
    test_many_members("{\"params\": {\"engine\": {", "}}}", "params.engine");
    test_many_members("{\"output\": {", "}}", "output");
    test_many_members("{", "}", "");
}

static void test_values(void) {
    EXPECT_ERR("{\"params\": {\"masses\": {\"mb1\": -1}}}", 422, "params.masses.mb1");
    EXPECT_ERR("{\"params\": {\"gear\": {\"contact_ratio\": 2}}}", 422,
               "params.gear.contact_ratio");
    EXPECT_ERR("{\"params\": {\"gear\": {\"Z12\": 30.5}}}", 422, "params.gear.Z12");
    CHECK(strstr(errs.items[0].message, "integer") != NULL);
    EXPECT_ERR("{\"scenario\": \"local\", \"params\": {\"defects\": {\"local\": {\"tooth\": 30}}}}",
               422, "params.defects.local.tooth");
    EXPECT_ERR("{\"scenario\": \"local\", \"params\": {\"gear\": {\"Z12\": 20}, \"defects\": "
               "{\"local\": {\"tooth\": 25}}}}",
               422, "params.defects.local.tooth");
    CHECK_EQ_INT(
        parse("{\"scenario\": \"local\", \"params\": {\"defects\": {\"local\": {\"tooth\": 29}}}}"),
        0);
    EXPECT_ERR("{\"params\": {\"defects\": {\"local\": {\"tooth\": 1.5}}}}", 422,
               "params.defects.local.tooth");
    EXPECT_ERR("{\"params\": {\"defects\": {\"local\": {\"depth\": 1}}}}", 422,
               "params.defects.local.depth");
    EXPECT_ERR("{\"output\": {\"discard\": 2}}", 422, "output.discard");
    EXPECT_ERR("{\"output\": {\"sample_rate\": 0}}", 422, "output.sample_rate");
    EXPECT_ERR("{\"solver\": {\"method\": \"euler\"}}", 422, "solver.method");
    EXPECT_ERR("{\"solver\": {\"max_steps\": 10.5}}", 422, "solver.max_steps");
    EXPECT_ERR("{\"solver\": {\"rtol\": 0}}", 422, "solver.rtol");
    EXPECT_ERR("{\"scenario\": \"broken\"}", 422, "scenario");
    /* the label: 255 bytes fit, 256 do not */
    char body[1200];
    char lab[1000];
    memset(lab, 'x', 255);
    lab[255] = '\0';
    snprintf(body, sizeof body, "{\"label\": \"%s\"}", lab);
    CHECK_EQ_INT(parse(body), 0);
    CHECK_EQ_INT(strlen(req.label), 255);
    memset(lab, 'x', 999);
    lab[999] = '\0';
    snprintf(body, sizeof body, "{\"label\": \"%s\"}", lab);
    EXPECT_ERR(body, 422, "label");
    /* several bad fields at once: all listed */
    EXPECT_ERR("{\"params\": {\"masses\": {\"mb1\": -1, \"mb2\": 0}, \"gear\": {\"Z12\": 30.5, "
               "\"module\": -3}, \"clutch\": {\"mu_s\": 9}}, \"output\": {\"discard\": 5}, "
               "\"solver\": {\"atol\": -1}}",
               422, "params.masses.mb1");
    CHECK(has_path("params.masses.mb2"));
    CHECK(has_path("params.gear.Z12"));
    CHECK(has_path("params.gear.module"));
    CHECK(has_path("params.clutch.mu_s"));
    CHECK(has_path("output.discard"));
    CHECK(has_path("solver.atol"));
    CHECK_EQ_INT(errs.n, 7);
    CHECK(strstr(errs.detail, "7 invalid") != NULL);
    /* a structural error with value errors: 400, everything listed */
    EXPECT_ERR("{\"params\": {\"engine\": {\"Tpp\": 1}, \"masses\": {\"mb1\": -1}}}", 400,
               "params.engine.Tpp");
    CHECK(has_path("params.masses.mb1"));
    /* many errors: the list is capped and the rest counted */
    char many[20000];
    size_t o = (size_t)snprintf(many, sizeof many, "{\"params\": {\"engine\": {");
    for (int i = 0; i < 100; i++)
        o += (size_t)snprintf(many + o, sizeof many - o, "%s\"x%d\": 1", i ? "," : "", i);
    snprintf(many + o, sizeof many - o, "}}}");
    EXPECT_ERR(many, 400, "params.engine.x0");
    CHECK_EQ_INT(errs.n, API_MAX_ERRORS);
    CHECK_EQ_INT(errs.dropped, 100 - API_MAX_ERRORS);
}

static void test_semantics(void) {
    CHECK_EQ_INT(parse("{}"), 0);
    CHECK(req.scenario == DT_HEALTHY && !req.job.params.defects.local_on &&
          !req.job.params.defects.profile_on);
    CHECK(isnan(req.job.params.load.Td));
    CHECK_REL(req.job.output.duration, 1.5, 0);
    CHECK(req.job.solver.method == DT_METHOD_ROSENBROCK);
    CHECK_EQ_INT(parse("{\"scenario\": \"local\"}"), 0);
    CHECK(req.scenario == DT_LOCAL && req.job.params.defects.local_on &&
          !req.job.params.defects.profile_on);
    CHECK_EQ_INT(parse("{\"scenario\": \"both\"}"), 0);
    CHECK(req.job.params.defects.local_on && req.job.params.defects.profile_on);
    /* params override the scenario, whichever member comes first */
    CHECK_EQ_INT(parse("{\"params\": {\"defects\": {\"local\": null}}, \"scenario\": \"both\"}"),
                 0);
    CHECK(!req.job.params.defects.local_on && req.job.params.defects.profile_on);
    CHECK(req.scenario == DT_BOTH);
    /* presence switches on, with defaults for missing members */
    CHECK_EQ_INT(parse("{\"params\": {\"defects\": {\"local\": {\"depth\": 0.5}}}}"), 0);
    CHECK(req.job.params.defects.local_on && !req.job.params.defects.profile_on);
    CHECK_REL(req.job.params.defects.local.depth, 0.5, 0);
    CHECK_REL(req.job.params.defects.local.width, 1.0, 0);
    CHECK_EQ_INT((int)req.job.params.defects.local.tooth, 0);
    CHECK_EQ_INT(parse("{\"params\": {\"defects\": {\"profile\": {}}}}"), 0);
    CHECK(req.job.params.defects.profile_on);
    CHECK_REL(req.job.params.defects.profile.e12, 50e-6, 1e-15);
    CHECK_EQ_INT(parse("{\"params\": {\"defects\": {}}}"), 0);
    CHECK(!req.job.params.defects.local_on && !req.job.params.defects.profile_on);
    /* a value given while switching off is forgotten (off defects hold defaults) */
    CHECK_EQ_INT(
        parse("{\"scenario\":\"local\",\"params\":{\"defects\":{\"local\":{\"depth\":0.7}}}}"), 0);
    CHECK_REL(req.job.params.defects.local.depth, 0.7, 0);
    /* overrides, nested */
    CHECK_EQ_INT(parse("{\"params\": {\"engine\": {\"Tp\": 250, \"speed_rpm\": 1200}, \"load\": "
                       "{\"Td\": 300}}, \"solver\": {\"method\": \"rk4\", \"step\": 1e-7}, "
                       "\"output\": {\"duration\": 0.2, \"discard\": 0.1, \"sample_rate\": 10000}, "
                       "\"label\": \"run \\\"A\\\"\"}"),
                 0);
    CHECK_REL(req.job.params.engine.Tp, 250, 0);
    CHECK_REL(req.job.params.engine.speed_rpm, 1200, 0);
    CHECK_REL(req.job.params.load.Td, 300, 0);
    CHECK_REL(req.job.params.engine.Tpm, 250, 0);
    CHECK(req.job.solver.method == DT_METHOD_RK4);
    CHECK_REL(req.job.solver.step, 1e-7, 0);
    CHECK_REL(req.job.output.sample_rate, 10000, 0);
    CHECK(!strcmp(req.label, "run \"A\""));
    CHECK_EQ_INT(parse("{\"params\": {\"load\": {\"Td\": \"balanced\"}}}"), 0);
    CHECK(isnan(req.job.params.load.Td));
    /* modal bodies: params and scenario only */
    dt_params p;
    const char *mb = "{\"params\": {\"gear\": {\"ks\": 3e8}}}";
    CHECK_EQ_INT(api_modal_request_parse(mb, strlen(mb), &p, &errs), 0);
    CHECK_REL(p.gear.ks, 3e8, 0);
    mb = "{\"params\": {}, \"output\": {}}";
    CHECK_EQ_INT(api_modal_request_parse(mb, strlen(mb), &p, &errs), 400);
    CHECK(has_path("output"));
    mb = "{\"params\": {\"gear\": {\"ks\": -3}}}";
    CHECK_EQ_INT(api_modal_request_parse(mb, strlen(mb), &p, &errs), 422);
    CHECK(has_path("params.gear.ks"));
}

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static uint64_t rng(void) {
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}
static double urand(void) {
    return (double)(rng() >> 11) / 9007199254740992.0;
}

static int same_request(const api_request *a, const api_request *b) {
    size_t n;
    const dt_param_info *t = dt_param_table(&n);
    int ok = a->scenario == b->scenario &&
             a->job.params.defects.local_on == b->job.params.defects.local_on &&
             a->job.params.defects.profile_on == b->job.params.defects.profile_on;
    for (size_t i = 0; i < n; i++) {
        double x = dt_param_get(&a->job.params, &t[i]), y = dt_param_get(&b->job.params, &t[i]);
        if (!(x == y || (isnan(x) && isnan(y)))) {
            fprintf(stderr, "  %s: %.17g != %.17g\n", t[i].path, x, y);
            ok = 0;
        }
    }
    ok = ok && a->job.solver.method == b->job.solver.method &&
         a->job.solver.rtol == b->job.solver.rtol && a->job.solver.atol == b->job.solver.atol &&
         a->job.solver.step == b->job.solver.step &&
         a->job.solver.max_steps == b->job.solver.max_steps &&
         a->job.output.duration == b->job.output.duration &&
         a->job.output.discard == b->job.output.discard &&
         a->job.output.sample_rate == b->job.output.sample_rate &&
         a->job.output.anti_alias == b->job.output.anti_alias && !strcmp(a->label, b->label);
    return ok;
}

static void test_roundtrip(void) {
    size_t n;
    const dt_param_info *t = dt_param_table(&n);
    int failures = 0;
    for (int it = 0; it < 200; it++) {
        api_request a;
        memset(&a, 0, sizeof a);
        dt_job_default(&a.job);
        a.scenario = (dt_scenario)(it % DT_NSCENARIOS);
        dt_params_scenario(&a.job.params, a.scenario);
        if (it % 7 == 3) a.job.params.defects.local_on = !a.job.params.defects.local_on;
        /* random in-range values (awkward decimals), integers for integer kinds */
        for (size_t i = 0; i < n; i++) {
            if (rng() % 3) continue;
            if (!strncmp(t[i].path, "defects.", 8)) continue;
            double lo = isfinite(t[i].min) ? t[i].min : -1e3,
                   hi = isfinite(t[i].max) ? t[i].max : 1e3;
            double v = lo + (hi - lo) * (0.1 + 0.8 * urand());
            if (t[i].kind == DT_INT) v = floor(v);
            *dt_param_ref(&a.job.params, &t[i]) = v;
        }
        if (it % 5 == 1) a.job.params.load.Td = 123.456789;
        a.job.solver.method = it % 2 ? DT_METHOD_RK4 : DT_METHOD_ROSENBROCK;
        a.job.solver.rtol = 1e-6 * (1 + urand());
        a.job.output.duration = 0.1 + urand();
        a.job.output.discard = a.job.output.duration * urand() * 0.5;
        a.job.output.anti_alias = it % 3 != 0;
        snprintf(a.label, sizeof a.label, "label %d \"q\" \\ \xc3\xa9", it);
        cJSON *j = api_request_to_json(&a);
        char *txt = cJSON_PrintUnformatted(j);
        api_request b;
        int st = api_request_parse(txt, strlen(txt), &b, &errs);
        /* random values may break cross-field rules (clutch capacity, ...): compare anyway
         * when the only errors are 422 value checks */
        if (st == 400 || !same_request(&a, &b)) {
            if (failures++ < 3) {
                fprintf(stderr, "roundtrip %d: status %d\n%s\n", it, st, txt);
                dump_errs();
            }
        }
        /* and twice: to_json(parse(to_json(a))) is the same text */
        cJSON *j2 = api_request_to_json(&b);
        char *txt2 = cJSON_PrintUnformatted(j2);
        if (strcmp(txt, txt2) && failures++ < 3)
            fprintf(stderr, "text differs:\n%s\n%s\n", txt, txt2);
        free(txt);
        free(txt2);
        cJSON_Delete(j);
        cJSON_Delete(j2);
    }
    CHECK_EQ_INT(failures, 0);
    /* the canonical form of a default request has every parameter and the switches */
    CHECK_EQ_INT(parse("{\"scenario\": \"profile\"}"), 0);
    cJSON *j = api_request_to_json(&req);
    cJSON *params = cJSON_GetObjectItem(j, "params");
    for (size_t i = 0; i < n; i++) {
        if (!strncmp(t[i].path, "defects.local.", 14)) continue;
        char grp[64];
        snprintf(grp, sizeof grp, "%s", t[i].path);
        char *dot = strrchr(grp, '.');
        *dot = '\0';
        cJSON *g = params;
        for (char *tok = strtok(grp, "."); tok; tok = strtok(NULL, "."))
            g = cJSON_GetObjectItem(g, tok);
        CHECK_MSG(g && cJSON_GetObjectItem(g, dot + 1), "missing %s", t[i].path);
    }
    cJSON *def = cJSON_GetObjectItem(params, "defects");
    CHECK(cJSON_IsNull(cJSON_GetObjectItem(def, "local")));
    CHECK(cJSON_IsObject(cJSON_GetObjectItem(def, "profile")));
    CHECK(cJSON_IsString(cJSON_GetObjectItem(cJSON_GetObjectItem(params, "load"), "Td")));
    CHECK(!strcmp(cJSON_GetObjectItem(j, "scenario")->valuestring, "profile"));
    CHECK(cJSON_IsObject(cJSON_GetObjectItem(j, "solver")) &&
          cJSON_IsObject(cJSON_GetObjectItem(j, "output")));
    cJSON_Delete(j);
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Significant digits of a formatted number. */
static int sig_digits(const char *s) {
    while (*s == '-' || *s == '0' || *s == '.')
        s++;
    int n = 0, trailing = 0;
    for (; *s && *s != 'e'; s++)
        if (*s >= '0' && *s <= '9') {
            n++;
            trailing = *s == '0' ? trailing + 1 : 0;
        }
    return n - trailing;
}

static int shortest_g(float f) {
    char c[48];
    for (int p = 1; p <= 9; p++) {
        snprintf(c, sizeof c, "%.*g", p, (double)f);
        if (strtof(c, NULL) == f) return p;
    }
    return 10;
}

/* Is the text b the nearest to f of the texts with its number of digits that read back as
 * f? The two candidates are the correctly rounded %.Ne of f (glibc rounds the exact value)
 * and the one a unit in the last place beyond it, on f's other side; equally near ones (a
 * tie) may be either. */
static int nearest_of_its_length(float f, const char *b) {
    const int nd = sig_digits(b);
    char c0t[64], c1t[64];
    snprintf(c0t, sizeof c0t, "%.*e", nd - 1, (double)f);
    const long double v = (long double)f, x = strtold(b, NULL), c0 = strtold(c0t, NULL);
    const long double unit = powl(10, (long double)(atoi(strchr(c0t, 'e') + 1) - nd + 1));
    const long double c1 = c0 > v ? c0 - unit : c0 + unit;
    snprintf(c1t, sizeof c1t, "%.*Le", nd - 1, c1);
    const int ok0 = strtof(c0t, NULL) == f, ok1 = strtof(c1t, NULL) == f;
    if (!ok0 && !ok1) return 0;
    const long double d0 = fabsl(c0 - v), d1 = fabsl(c1 - v), dx = fabsl(x - v);
    const long double best = !ok1 || (ok0 && d0 <= d1) ? d0 : d1;
    return fabsl(dx - best) <= 1e-15L * fabsl(v);
}

static long check_float(float f, long *longer) {
    char b[API_FMT_BUF];
    int len = api_fmt_float(b, f);
    long bad = 0;
    if (len != (int)strlen(b) || len > 16) bad++;
    char *end;
    float g = strtof(b, &end);
    if (*end || !(g == f && signbit(g) == signbit(f) ? 1 : (g == f && f == 0))) {
        if (bad++ == 0) fprintf(stderr, "  float %a -> \"%s\" -> %a\n", (double)f, b, (double)g);
    }
    if (longer && sig_digits(b) > shortest_g(f)) (*longer)++;
    if (longer && f != 0 && !nearest_of_its_length(f, b)) {
        if (bad++ == 0)
            fprintf(stderr, "  float %a -> \"%s\": not the nearest of its length\n", (double)f, b);
    }
    return bad;
}

static void test_fmt_float(void) {
    char b[API_FMT_BUF];
    struct {
        float v;
        const char *want;
    } fixed[] = {
        {0.0f, "0"},
        {-0.0f, "-0"},
        {1.0f, "1"},
        {-2.5f, "-2.5"},
        {0.1f, "0.1"},
        {0.3f, "0.3"},
        {100.0f, "100"},
        {1e9f, "1e9"},
        {123456.0f, "123456"},
        {1e-5f, "0.00001"},
        {1.5e-6f, "1.5e-6"},
        {3.4028235e38f, "3.4028235e38"},
        {1.4e-45f, "1e-45"},
        {16777216.0f, "16777216"},
        {0.000123f, "0.000123"},
        /* each layout: whole with zeros to the point, the largest fixed exponent (8), the
         * smallest (-5), the exponent form on either side, one digit and many */
        {123456789.0f, "123456790"},
        {1e8f, "100000000"},
        {1.5e8f, "150000000"},
        {0.00001234f, "0.00001234"},
        {1.234e-6f, "1.234e-6"},
        {12.5f, "12.5"},
        {-0.5f, "-0.5"},
        {3e38f, "3e38"},
        {1.17549435e-38f, "1.1754944e-38"},
        {999999999.0f, "1e9"},
        {0.1234567f, "0.1234567"},
        {9.999999e-6f, "9.999999e-6"},
        {1e-6f, "1e-6"},
        {-123.456f, "-123.456"},
    };
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++) {
        api_fmt_float(b, fixed[i].v);
        /* "-0" is acceptable too for -0 (JSON allows it); we print "0" */
        if (fixed[i].v == 0 && signbit(fixed[i].v)) {
            CHECK_MSG(!strcmp(b, "0") || !strcmp(b, "-0"), "-0 -> %s", b);
            continue;
        }
        CHECK_MSG(!strcmp(b, fixed[i].want), "%.9g -> %s, want %s", (double)fixed[i].v, b,
                  fixed[i].want);
    }
    CHECK(api_fmt_float(b, NAN) == 4 && !strcmp(b, "null"));
    CHECK(api_fmt_float(b, INFINITY) == 4 && !strcmp(b, "null"));
    CHECK(api_fmt_float(b, -INFINITY) == 4 && !strcmp(b, "null"));
    long bad = 0, longer = 0, total = 0;
    /* random bit patterns: every exponent, subnormals included */
    for (long i = 0; i < 4000000; i++) {
        uint32_t u = (uint32_t)rng();
        if ((u & 0x7f800000u) == 0x7f800000u) continue;
        float f;
        memcpy(&f, &u, sizeof f);
        bad += check_float(f, i % 16 == 0 ? &longer : NULL);
        total++;
    }
    /* subnormals, the normal/subnormal boundary, the largest floats */
    for (uint32_t u = 1; u < 200000; u++) {
        float f;
        memcpy(&f, &u, sizeof f);
        bad += check_float(f, NULL);
        uint32_t w = 0x00800000u - u;
        memcpy(&f, &w, sizeof f);
        bad += check_float(f, NULL);
        w = 0x7f7fffffu - u;
        memcpy(&f, &w, sizeof f);
        bad += check_float(f, NULL);
        total += 3;
    }
    /* powers of ten and their neighbours, powers of two */
    for (int e = -45; e <= 38; e++) {
        float f = strtof((snprintf(b, sizeof b, "1e%d", e), b), NULL);
        for (int k = -3; k <= 3; k++) {
            float g = f;
            for (int j = 0; j < (k < 0 ? -k : k); j++)
                g = nextafterf(g, k < 0 ? 0.0f : INFINITY);
            bad += check_float(g, &longer) + check_float(-g, NULL);
            total += 2;
        }
    }
    for (int e = -149; e <= 127; e++) {
        bad += check_float(ldexpf(1.0f, e), &longer);
        total++;
    }
    /* typical signal values: doubles of every scale rounded to float */
    for (long i = 0; i < 1000000; i++) {
        double x = (urand() - 0.5) * pow(10, (double)(int)(rng() % 30) - 15);
        bad += check_float((float)x, NULL);
        total++;
    }
    printf("fmt_float: %ld values round-trip checked, %ld bad; %ld of a sample longer than "
           "the shortest %%.Ng\n",
           total, bad, longer);
    CHECK_EQ_INT(bad, 0);
    CHECK_EQ_INT(longer, 0);
}

static void test_fmt_double(void) {
    char b[API_FMT_BUF];
    struct {
        double v;
        const char *want;
    } fixed[] = {
        {0, "0"},
        {0.5, "0.5"},
        {0.5 + 1 / 20000.0, "0.50005"},
        {20000, "20000"},
        {400.0 / 3, "133.333333333333"},
        {0.1 + 0.2, "0.3"},
        {1e-7, "1e-7"},
        {-1e-5, "-0.00001"},
        {1e15, "1e15"},
        {123456789012345.0, "123456789012345"},
        {1.23456789012345678e17, "1.23456789012346e17"},
        {13.333333333333334, "13.3333333333333"},
        {5e-324, "4.94065645841247e-324"},
        {1e300, "1e+300"},
    };
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++) {
        int len = api_fmt_double(b, fixed[i].v);
        CHECK_MSG(!strcmp(b, fixed[i].want) && len == (int)strlen(b), "%.17g -> %s, want %s",
                  fixed[i].v, b, fixed[i].want);
    }
    CHECK(api_fmt_double(b, NAN) == 4 && !strcmp(b, "null"));
    long bad = 0;
    for (long i = 0; i < 1000000; i++) {
        double x = (urand() - 0.5) * pow(10, (double)(int)(rng() % 100) - 50);
        int len = api_fmt_double(b, x);
        double y = strtod(b, NULL);
        if (len > 24 || fabs(y - x) > 1e-14 * fabs(x)) {
            if (bad++ < 3) fprintf(stderr, "  double %.17g -> %s\n", x, b);
        }
    }
    /* every time stamp of a record reads back to 15 digits */
    for (long k = 0; k < 100000; k++) {
        double t = 0.5 + (double)k / 20000.0;
        api_fmt_double(b, t);
        if (fabs(strtod(b, NULL) - t) > 1e-15 * t) bad++;
    }
    CHECK_EQ_INT(bad, 0);
}

/* Speed, printed not asserted: best of 3 passes over 2M values into a reused 64 KiB buffer
 * (as the CLI's per-thread buffers are), so page faults are not counted. */
static void test_fmt_speed(void) {
    enum { N = 2000000, CHUNK = 4096 };
    float *v = malloc(N * sizeof *v);
    char *out = malloc(CHUNK * 40);
    for (int i = 0; i < N; i++)
        v[i] = (float)((urand() - 0.5) * 1e-3 * sin(i * 0.01));
    double bf = 1e9, bs = 1e9, bd = 1e9;
    size_t sink = 0;
    for (int rep = 0; rep < 3; rep++) {
        double t0 = now_s();
        size_t o = 0;
        for (int i = 0; i < N; i++) {
            if (i % CHUNK == 0) sink += o, o = 0;
            o += (size_t)api_fmt_float(out + o, v[i]);
            out[o++] = ',';
        }
        double t1 = now_s();
        for (int i = 0; i < N / 8; i++)
            sink += (size_t)snprintf(out, 40, "%.9g", (double)v[i]);
        double t2 = now_s();
        o = 0;
        for (int i = 0; i < N; i++) {
            if (i % CHUNK == 0) sink += o, o = 0;
            o += (size_t)api_fmt_double(out + o, 0.5 + i / 20000.0);
        }
        double t3 = now_s();
        if (t1 - t0 < bf) bf = t1 - t0;
        if (t2 - t1 < bs) bs = t2 - t1;
        if (t3 - t2 < bd) bd = t3 - t2;
    }
    printf("fmt speed: api_fmt_float %.1f ns/number, snprintf(%%.9g) %.1f ns/number, "
           "api_fmt_double (time stamps) %.1f ns/number\n",
           bf / N * 1e9, bs / (N / 8) * 1e9, bd / N * 1e9);
    CHECK(sink > 0);
    free(v);
    free(out);
}

static void test_spectrum_json(void) {
    /* a record of n samples at fs: bins at k*fs/n; a line of amplitude 2 at 400 Hz */
    size_t n = 2000, nb = dt_spectrum_bins(n);
    double fs = 4000, df = fs / (double)n;
    float *amp = calloc(nb, sizeof *amp);
    for (size_t k = 0; k < nb; k++)
        amp[k] = (float)(1e-6 * (1 + (double)(k % 7)));
    amp[200] = 2.0f; /* 400 Hz */
    amp[207] = 0.5f; /* 414 Hz */
    dt_params p;
    dt_params_default(&p);
    dt_kinematics kin;
    dt_kinematics_of(&p, &kin);
    size_t len;
    char *txt = api_spectrum_text("dte", "rad", DT_WIN_HANN, 0, fs, n, amp, 0, fs / 2, &kin, &len);
    CHECK(txt && strlen(txt) == len);
    { /* a freq text made once gives the same bytes (API.md: one spectrum text); one made
       * for another band or record is not used */
        api_freq_text f, g;
        CHECK(api_freq_text_make(&f, fs, n, 0, fs / 2) == 0);
        CHECK(api_freq_text_make(&g, fs, n, 100, 200) == 0);
        size_t l1, l2;
        char *t1 = api_spectrum_text_freq("dte", "rad", DT_WIN_HANN, 0, fs, n, amp, 0, fs / 2, &kin,
                                          &f, &l1);
        char *t2 = api_spectrum_text_freq("dte", "rad", DT_WIN_HANN, 0, fs, n, amp, 0, fs / 2, &kin,
                                          &g, &l2);
        CHECK(t1 && l1 == len && !memcmp(t1, txt, len));
        CHECK(t2 && l2 == len && !memcmp(t2, txt, len));
        free(t1);
        free(t2);
        api_freq_text_free(&f);
        api_freq_text_free(&g);
        CHECK(!f.text && !g.text);
    }
    { /* with a transition band: the same object with "transition_band":[lo,hi] last */
        const double band[2] = {0.45 * fs, fs / 2};
        size_t lb;
        char *tb = api_spectrum_text_band("dte", "rad", DT_WIN_HANN, 0, fs, n, amp, 0, fs / 2, &kin,
                                          NULL, band, &lb);
        const char *tail = ",\"transition_band\":[1800,2000]}";
        CHECK(tb && lb == strlen(tb) && lb == len + strlen(tail) - 1 && !memcmp(tb, txt, len - 1) &&
              !strcmp(tb + len - 1, tail));
        cJSON *jb = tb ? cJSON_ParseWithLength(tb, lb) : NULL;
        const cJSON *tr = cJSON_GetObjectItem(jb, "transition_band");
        CHECK(cJSON_GetArraySize(tr) == 2 && cJSON_GetArrayItem(tr, 0)->valuedouble == 1800 &&
              cJSON_GetArrayItem(tr, 1)->valuedouble == 2000);
        cJSON_Delete(jb);
        free(tb);
        /* no band: byte for byte api_spectrum_text's */
        tb = api_spectrum_text_band("dte", "rad", DT_WIN_HANN, 0, fs, n, amp, 0, fs / 2, &kin, NULL,
                                    NULL, &lb);
        CHECK(tb && lb == len && !memcmp(tb, txt, len));
        free(tb);
    }
    { /* the freq array (whole-number bins) is api_fmt_double's text of each k*df */
        char *want = malloc(nb * API_FMT_BUF + 16), *o = want;
        o += sprintf(o, "\"freq\":[");
        for (size_t k = 0; k < nb; k++) {
            if (k) *o++ = ',';
            o += api_fmt_double(o, (double)k * df);
        }
        *o++ = ']';
        *o = '\0';
        CHECK_MSG(txt && strstr(txt, want), "freq array differs from api_fmt_double's text");
        free(want);
    }
    { /* and so for a fractional df (fs/n = 0.75 Hz) and a large whole one (fs/n = 1e6 Hz) */
        const double cases[2][2] = {{3000, 4000}, {4e9, 4000}}; /* fs, n */
        for (int c = 0; c < 2; c++) {
            const size_t cn = (size_t)cases[c][1], cnb = dt_spectrum_bins(cn);
            const double cdf = cases[c][0] / cases[c][1];
            float *ca = calloc(cnb, sizeof *ca);
            size_t cl;
            char *ct = api_spectrum_text("x", "m", DT_WIN_HANN, 0, cases[c][0], cn, ca, 0,
                                         cases[c][0] / 2, &kin, &cl);
            char *want = malloc(cnb * API_FMT_BUF + 16), *o = want;
            o += sprintf(o, "\"freq\":[");
            for (size_t k = 0; k < cnb; k++) {
                if (k) *o++ = ',';
                o += api_fmt_double(o, (double)k * cdf);
            }
            *o++ = ']';
            *o = '\0';
            CHECK_MSG(ct && strstr(ct, want), "freq array (df %g) differs", cdf);
            free(want);
            free(ct);
            free(ca);
        }
    }
    cJSON *j = cJSON_ParseWithLength(txt, len);
    CHECK(j != NULL);
    if (j) {
        CHECK(!strcmp(cJSON_GetObjectItem(j, "name")->valuestring, "dte"));
        CHECK(!strcmp(cJSON_GetObjectItem(j, "unit")->valuestring, "rad"));
        CHECK(!strcmp(cJSON_GetObjectItem(j, "window")->valuestring, "hann"));
        CHECK(!strcmp(cJSON_GetObjectItem(j, "scale")->valuestring, "linear"));
        CHECK_REL(cJSON_GetObjectItem(j, "df")->valuedouble, df, 1e-15);
        cJSON *f = cJSON_GetObjectItem(j, "freq"), *a = cJSON_GetObjectItem(j, "amplitude");
        CHECK_EQ_INT(cJSON_GetArraySize(f), (int)nb);
        CHECK_EQ_INT(cJSON_GetArraySize(a), (int)nb);
        CHECK_REL(cJSON_GetArrayItem(f, 200)->valuedouble, 400, 1e-15);
        CHECK((float)cJSON_GetArrayItem(a, 13)->valuedouble == amp[13]);
        cJSON *pk = cJSON_GetObjectItem(j, "peaks");
        CHECK(cJSON_GetArraySize(pk) >= 1);
        cJSON *p0 = cJSON_GetArrayItem(pk, 0);
        CHECK_REL(cJSON_GetObjectItem(p0, "freq")->valuedouble, 400, 1e-3);
        CHECK_REL(cJSON_GetObjectItem(p0, "amplitude")->valuedouble, 2, 1e-7);
        cJSON *lab = cJSON_GetObjectItem(p0, "label");
        CHECK_MSG(cJSON_IsString(lab) && !strcmp(lab->valuestring, "fm"), "label %s",
                  cJSON_IsString(lab) ? lab->valuestring : "(null)");
        /* every peak has freq, amplitude, label (string or null) */
        cJSON *it;
        cJSON_ArrayForEach(it, pk) {
            CHECK(cJSON_IsNumber(cJSON_GetObjectItem(it, "freq")));
            CHECK(cJSON_IsNumber(cJSON_GetObjectItem(it, "amplitude")));
            cJSON *l = cJSON_GetObjectItem(it, "label");
            CHECK(cJSON_IsString(l) || cJSON_IsNull(l));
        }
        cJSON_Delete(j);
    }
    free(txt);
    /* band limits and dB */
    txt = api_spectrum_text("dte", "rad", DT_WIN_FLATTOP, 1, fs, n, amp, 300, 500, &kin, &len);
    j = cJSON_ParseWithLength(txt, len);
    CHECK(j != NULL);
    if (j) {
        cJSON *f = cJSON_GetObjectItem(j, "freq"), *a = cJSON_GetObjectItem(j, "amplitude");
        CHECK_EQ_INT(cJSON_GetArraySize(f), 101); /* 300, 302, ..., 500 */
        CHECK_REL(cJSON_GetArrayItem(f, 0)->valuedouble, 300, 0);
        CHECK_REL(cJSON_GetArrayItem(f, 100)->valuedouble, 500, 0);
        CHECK_REL(cJSON_GetArrayItem(a, 50)->valuedouble, 20 * log10(2.0), 1e-6);
        CHECK(!strcmp(cJSON_GetObjectItem(j, "scale")->valuestring, "db"));
        CHECK(!strcmp(cJSON_GetObjectItem(j, "window")->valuestring, "flattop"));
        cJSON *p0 = cJSON_GetArrayItem(cJSON_GetObjectItem(j, "peaks"), 0);
        CHECK(p0 && fabs(cJSON_GetObjectItem(p0, "amplitude")->valuedouble - 6.0206) < 1e-3);
        cJSON_Delete(j);
    }
    free(txt);
    /* the same input gives the same bytes (what the server relies on) */
    char *t1 = api_spectrum_text("x", "m", DT_WIN_HANN, 0, fs, n, amp, 0, fs / 2, &kin, &len);
    size_t len2;
    char *t2 = api_spectrum_text("x", "m", DT_WIN_HANN, 0, fs, n, amp, 0, fs / 2, &kin, &len2);
    CHECK(len == len2 && !memcmp(t1, t2, len));
    free(t1);
    free(t2);
    /* empty band */
    txt = api_spectrum_text("x", "m", DT_WIN_HANN, 0, fs, n, amp, 5000, 6000, &kin, &len);
    j = cJSON_ParseWithLength(txt, len);
    CHECK(j && cJSON_GetArraySize(cJSON_GetObjectItem(j, "freq")) == 0);
    cJSON_Delete(j);
    free(txt);
    free(amp);
}

static void test_signal_text(void) {
    float x[10];
    for (int i = 0; i < 10; i++)
        x[i] = (float)i * 0.25f;
    size_t len;
    char *csv = api_signal_csv("dte", 0.5, 20000, x, 10, 0, 10, 1, &len);
    CHECK(!strncmp(csv, "t,dte\n0.5,0\n0.50005,0.25\n", 25));
    int rows = 0;
    for (size_t i = 0; i < len; i++)
        rows += csv[i] == '\n';
    CHECK_EQ_INT(rows, 11);
    free(csv);
    csv = api_signal_csv("dte", 0.5, 20000, x, 10, 2, 100, 3, &len);
    CHECK(!strcmp(csv, "t,dte\n0.5001,0.5\n0.50025,1.25\n0.5004,2\n"));
    free(csv);
    char *js = api_signal_json("dte", "rad", 0.5, 20000, x, 10, 0, 10, 2, &len);
    cJSON *j = cJSON_ParseWithLength(js, len);
    CHECK(j && cJSON_GetArraySize(cJSON_GetObjectItem(j, "values")) == 5 &&
          cJSON_GetArraySize(cJSON_GetObjectItem(j, "t")) == 5);
    CHECK(j && fabs(cJSON_GetObjectItem(j, "dt")->valuedouble - 1e-4) < 1e-18);
    cJSON_Delete(j);
    free(js);
}

static void test_objects(void) {
    /* problem */
    parse("{\"params\": {\"masses\": {\"mb1\": -1, \"mb2\": -2}}}");
    char *pj = api_problem_json(errs.status, NULL, NULL, &errs);
    cJSON *j = cJSON_Parse(pj);
    CHECK(j && cJSON_GetObjectItem(j, "status")->valueint == 422);
    CHECK(j && cJSON_IsString(cJSON_GetObjectItem(j, "type")) &&
          cJSON_IsString(cJSON_GetObjectItem(j, "title")));
    CHECK(j && cJSON_IsString(cJSON_GetObjectItem(j, "detail")));
    cJSON *e = cJSON_GetObjectItem(j, "errors");
    CHECK(cJSON_GetArraySize(e) == 2);
    CHECK(!strcmp(cJSON_GetObjectItem(cJSON_GetArrayItem(e, 0), "path")->valuestring,
                  "params.masses.mb1"));
    CHECK(cJSON_IsString(cJSON_GetObjectItem(cJSON_GetArrayItem(e, 1), "message")));
    cJSON_Delete(j);
    free(pj);
    parse("{\"a\" 1}");
    pj = api_problem_json(400, NULL, NULL, &errs);
    j = cJSON_Parse(pj);
    CHECK(j && cJSON_GetObjectItem(j, "offset")->valueint == 5);
    CHECK(j && strstr(cJSON_GetObjectItem(j, "detail")->valuestring, "byte 5"));
    cJSON_Delete(j);
    free(pj);
    pj = api_problem_json(404, "Not Found", "no job abc", NULL);
    j = cJSON_Parse(pj);
    CHECK(j && cJSON_GetArraySize(cJSON_GetObjectItem(j, "errors")) == 0);
    cJSON_Delete(j);
    free(pj);

    /* job */
    parse("{\"scenario\": \"local\", \"label\": \"L\"}");
    cJSON *in = api_request_to_json(&req);
    api_job_meta m = {.id = "abc123",
                      .state = "queued",
                      .label = "L",
                      .progress = 0,
                      .created_at = "2026-01-01T00:00:00Z"};
    j = api_job_json(&m, in, NULL);
    const char *fields[] = {"id",         "state",      "progress",    "label",
                            "created_at", "started_at", "finished_at", "input",
                            "error",      "summary",    "links"};
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++)
        CHECK_MSG(cJSON_HasObjectItem(j, fields[i]), "job lacks %s", fields[i]);
    CHECK(cJSON_IsNull(cJSON_GetObjectItem(j, "started_at")) &&
          cJSON_IsNull(cJSON_GetObjectItem(j, "summary")));
    cJSON *links = cJSON_GetObjectItem(j, "links");
    CHECK(!strcmp(cJSON_GetObjectItem(links, "self")->valuestring, "/v1/jobs/abc123"));
    CHECK(!strcmp(cJSON_GetObjectItem(links, "cancel")->valuestring, "/v1/jobs/abc123/cancel"));
    CHECK(cJSON_HasObjectItem(links, "signals") && cJSON_HasObjectItem(links, "spectra"));
    CHECK(!strcmp(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "input"), "scenario")->valuestring,
                  "local"));
    cJSON_Delete(j);
    cJSON_Delete(in);

    /* model */
    j = api_model_json();
    size_t n;
    dt_param_table(&n);
    cJSON *ps = cJSON_GetObjectItem(j, "parameters");
    CHECK_EQ_INT(cJSON_GetArraySize(ps), (int)n);
    int saw_td = 0;
    cJSON *it;
    cJSON_ArrayForEach(it, ps) {
        CHECK(cJSON_IsString(cJSON_GetObjectItem(it, "path")) &&
              cJSON_IsString(cJSON_GetObjectItem(it, "unit")) &&
              cJSON_HasObjectItem(it, "default") && cJSON_HasObjectItem(it, "min") &&
              cJSON_HasObjectItem(it, "max") &&
              cJSON_IsString(cJSON_GetObjectItem(it, "description")) &&
              cJSON_IsString(cJSON_GetObjectItem(it, "kind")));
        if (!strcmp(cJSON_GetObjectItem(it, "path")->valuestring, "load.Td")) {
            saw_td = 1;
            CHECK(!strcmp(cJSON_GetObjectItem(it, "default")->valuestring, "balanced"));
        }
    }
    CHECK(saw_td);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(j, "signals")), DT_NSIGNALS);
    {
        /* the sensor classes, against DIAGNOSTICS.md 7's lists written out here */
        static const char *const acc[] = {"x1_ddot", "y1_ddot", "x2_ddot",
                                          "y2_ddot", "x3_ddot", "y3_ddot"};
        static const char *const prox[] = {"x1", "y1", "x2", "y2", "x3", "y3"};
        static const char *const enc[] = {"theta1",      "theta12",    "theta21",
                                          "thetad",      "theta1_dot", "theta12_dot",
                                          "theta21_dot", "thetad_dot", "dte"};
        int counts[4] = {0}, bad = 0;
        cJSON_ArrayForEach(it, cJSON_GetObjectItem(j, "signals")) {
            const char *name = cJSON_GetObjectItem(it, "name")->valuestring;
            const cJSON *sn = cJSON_GetObjectItem(it, "sensor");
            const char *want = "internal";
            for (size_t i = 0; i < 9; i++) {
                if (i < 6 && !strcmp(name, acc[i])) want = "accelerometer";
                if (i < 6 && !strcmp(name, prox[i])) want = "proximity";
                if (!strcmp(name, enc[i])) want = "encoder";
            }
            if (!cJSON_IsString(sn) || strcmp(sn->valuestring, want)) {
                fprintf(stderr, "  %s: sensor %s, want %s\n", name,
                        cJSON_IsString(sn) ? sn->valuestring : "(none)", want);
                bad++;
                continue;
            }
            int c = dt_sensor_parse(sn->valuestring);
            if (c >= 0) counts[c]++;
        }
        CHECK_EQ_INT(bad, 0);
        CHECK_EQ_INT(counts[DT_SENSOR_ACCELEROMETER], 6);
        CHECK_EQ_INT(counts[DT_SENSOR_PROXIMITY], 6);
        CHECK_EQ_INT(counts[DT_SENSOR_ENCODER], 9);
        CHECK_EQ_INT(counts[DT_SENSOR_INTERNAL], DT_NSIGNALS - 21);
        CHECK(cJSON_IsTrue(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "output"), "anti_alias")));
    }
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(j, "scenarios")), DT_NSCENARIOS);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(j, "windows")), 3);
    cJSON_Delete(j);

    /* modal */
    dt_mode modes[3] = {{219, 0.02, -27.5, 1376}, {503, 0.03, -95, 3160}, {0, 1, -5.7e7, 0}};
    j = api_modal_json(modes, 2, 1);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(j, "modes")), 2);
    CHECK_REL(cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(j, "modes"), 1), "freq_hz")
                  ->valuedouble,
              503, 0);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(j, "real_eigenvalues")), 1);
    cJSON_Delete(j);

    /* summary of a synthetic result: signal s is a 500 Hz sine of amplitude s+1 sampled 40 times a
     * period, 100 periods: rms (s+1)/sqrt 2, peak s+1 (hit exactly), kurtosis 3/2 */
    dt_result res;
    memset(&res, 0, sizeof res);
    res.n = 4000;
    res.fs = 20000;
    res.t0 = 0.5;
    res.data = malloc((size_t)DT_NSIGNALS * res.n * sizeof(double));
    for (int s = 0; s < DT_NSIGNALS; s++)
        for (size_t k = 0; k < res.n; k++)
            res.data[(size_t)s * res.n + k] = (s + 1) * sin(2 * M_PI * 500 * (double)k / res.fs);
    res.stats.method = DT_METHOD_ROSENBROCK;
    res.stats.steps = 1234;
    parse("{}");
    j = api_summary_json(&req, &res);
    cJSON *kin = cJSON_GetObjectItem(j, "kinematics");
    CHECK_REL(cJSON_GetObjectItem(kin, "fm")->valuedouble, 400, 1e-12);
    CHECK_REL(cJSON_GetObjectItem(kin, "fp")->valuedouble, 800.0 / 60, 1e-12);
    CHECK_REL(cJSON_GetObjectItem(kin, "fe")->valuedouble, 2 * 800.0 / 60, 1e-12);
    CHECK_REL(cJSON_GetObjectItem(kin, "fw")->valuedouble, 800.0 / 60 * 30 / 45, 1e-12);
    CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(kin, "fm_harmonics")), 4);
    CHECK_EQ_INT(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "solver"), "steps")->valueint, 1234);
    CHECK(!strcmp(cJSON_GetObjectItem(cJSON_GetObjectItem(j, "solver"), "method")->valuestring,
                  "rosenbrock"));
    CHECK_EQ_INT(cJSON_GetObjectItem(j, "samples")->valueint, 4000);
    cJSON *ind = cJSON_GetObjectItem(j, "indicators");
    CHECK_EQ_INT(cJSON_GetArraySize(ind), DT_NSIGNALS);
    const dt_signal_info *sig = dt_signal_table();
    for (int s = 0; s < DT_NSIGNALS; s += 10) {
        cJSON *o = cJSON_GetObjectItem(ind, sig[s].name);
        CHECK_REL(cJSON_GetObjectItem(o, "rms")->valuedouble, (s + 1) / sqrt(2.0), 1e-9);
        CHECK_REL(cJSON_GetObjectItem(o, "peak")->valuedouble, s + 1, 1e-6);
        CHECK_REL(cJSON_GetObjectItem(o, "crest")->valuedouble, sqrt(2.0), 1e-6);
        CHECK_REL(cJSON_GetObjectItem(o, "kurtosis")->valuedouble, 1.5, 1e-6);
    }
    cJSON_Delete(j);
    free(res.data);
}

/* Several threads parse good and bad bodies at once: each gets its own answer (no shared
 * error state; run under TSan by the server's TSan build too). */
typedef struct {
    int id, bad;
} par_ctx;
static void *par_main(void *arg) {
    par_ctx *c = arg;
    static const char *bodies[] = {
        "{\"scenario\": \"local\", \"params\": {\"engine\": {\"Tp\": 250}}}",
        "{\"scenario\" \"x\"}",
        "{\"params\": {\"gear\": {\"Z12\": 30.5}}}",
        "{\"params\": {\"engine\": {\"Tpp\": 1}}}",
    };
    static const int want[] = {0, 400, 422, 400};
    api_request *r = malloc(sizeof *r);
    api_errors *e = malloc(sizeof *e);
    for (int i = 0; i < 2000; i++) {
        int b = (i + c->id) % 4;
        int st = api_request_parse(bodies[b], strlen(bodies[b]), r, e);
        if (st != want[b] || (b == 1 && e->offset != 12) ||
            (b == 0 && r->job.params.engine.Tp != 250))
            c->bad++;
    }
    free(r);
    free(e);
    return NULL;
}

static void test_parallel(void) {
    pthread_t th[4];
    par_ctx ctx[4];
    for (int i = 0; i < 4; i++) {
        ctx[i] = (par_ctx){i, 0};
        pthread_create(&th[i], NULL, par_main, &ctx[i]);
    }
    int bad = 0;
    for (int i = 0; i < 4; i++) {
        pthread_join(th[i], NULL);
        bad += ctx[i].bad;
    }
    CHECK_EQ_INT(bad, 0);
}

/* test_api --json-check FILE MEMBER: prints the array size (or the string, or the number) of a
 * top-level member of a JSON file; exit 1 when the file does not parse. test_cli.sh uses it,
 * so the shell test needs no JSON tool. */
static int json_check(const char *path, const char *member) {
    FILE *f = fopen(path, "rb");
    if (!f) return 1;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    size_t got = fread(buf, 1, (size_t)n, f);
    fclose(f);
    const char *end = NULL;
    cJSON *j = api_json_parse(buf, got, &end);
    free(buf);
    if (!j) return 1;
    cJSON *m = cJSON_GetObjectItemCaseSensitive(j, member);
    if (cJSON_IsArray(m))
        printf("%d\n", cJSON_GetArraySize(m));
    else if (cJSON_IsString(m))
        printf("%s\n", m->valuestring);
    else if (cJSON_IsNumber(m))
        printf("%.17g\n", m->valuedouble);
    else
        printf("%s\n", m ? "other" : "absent");
    cJSON_Delete(j);
    return 0;
}

/* The one-line detail of a single error: the whole message when it fits, else its start and
 * "..." (never a cut that reads as another value: "=4" for "=40"). */
static void test_detail_cut(void) {
    api_errors e;
    api_errs_init(&e);
    api_err_add(&e, 422, "factors (point 2)", "short message");
    api_errs_finish(&e);
    CHECK(!strcmp(e.detail, "factors (point 2): short message"));
    char msg[160];
    memset(msg, 'x', 150);
    memcpy(msg + 140, "value=40", 9); /* 148 bytes */
    api_errs_init(&e);
    api_err_add(&e, 422, "factors (point 2)", "%s", msg);
    api_errs_finish(&e);
    size_t n = strlen(e.detail);
    CHECK_MSG(n > 3 && !strcmp(e.detail + n - 3, "..."), "detail: %s", e.detail);
    CHECK(strstr(e.detail, "value=4") == NULL);
    CHECK(!strcmp(e.items[0].message, msg)); /* errors[] keeps it whole */
}

int main(int argc, char **argv) {
    if (argc == 4 && !strcmp(argv[1], "--json-check")) return json_check(argv[2], argv[3]);
    test_malformed();
    test_strict_json();
    test_parse_opts();
    test_aliasing();
    test_anti_alias();
    test_depth();
    test_unknown_and_types();
    test_values();
    test_semantics();
    test_roundtrip();
    test_fmt_float();
    test_fmt_double();
    test_fmt_speed();
    test_spectrum_json();
    test_signal_text();
    test_objects();
    test_parallel();
    test_detail_cut();
    return test_summary("test_api");
}
