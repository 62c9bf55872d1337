/* api of the diagnostics: output.noise parsing (422 by JSON path for a non-finite snr_db, a
 * negative seed, an unknown signal; 400 for a wrong type or unknown member), its canonical
 * form round-tripping, and the comparison's change_db and ranking on summaries with known
 * values (20 log10 of the ratio, highest first, nulls out of the ranking). */
#include "api.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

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

static cJSON *summary_with(double rms_dte, double fm4_dte, double er_y2) {
    cJSON *s = cJSON_CreateObject();
    cJSON *k = cJSON_AddObjectToObject(s, "kinematics");
    cJSON_AddNumberToObject(k, "fp", 40.0 / 3);
    cJSON_AddNumberToObject(k, "fw", 80.0 / 9);
    cJSON_AddNumberToObject(k, "fm", 400);
    cJSON_AddNumberToObject(k, "fe", 80.0 / 3);
    cJSON_AddNumberToObject(s, "sample_rate", 20000);
    cJSON *ind = cJSON_AddObjectToObject(s, "indicators");
    cJSON *d = cJSON_AddObjectToObject(ind, "dte");
    cJSON_AddNumberToObject(d, "rms", rms_dte);
    cJSON_AddNumberToObject(cJSON_AddObjectToObject(d, "pinion"), "fm4", fm4_dte);
    cJSON *y = cJSON_AddObjectToObject(ind, "y2_ddot");
    cJSON *yp = cJSON_AddObjectToObject(y, "pinion");
    if (er_y2 > 0)
        cJSON_AddNumberToObject(yp, "er", er_y2);
    else
        cJSON_AddNullToObject(yp, "er");
    return s;
}

int main(void) {
    CHECK_EQ_INT(parse("{\"output\":{\"noise\":{\"snr_db\":20,\"seed\":3,\"signals\":[\"dte\",\"y2_"
                       "ddot\"]}}}"),
                 0);
    CHECK(req.job.output.noise.on && req.job.output.noise.snr_db == 20 &&
          req.job.output.noise.seed == 3);
    CHECK(req.job.output.noise.signals == ((1ull << DT_SIG_DTE) | (1ull << (DT_SIG_ACC + 3))));
    /* canonical form round-trips */
    {
        cJSON *j = api_request_to_json(&req);
        char *t = cJSON_PrintUnformatted(j);
        api_request r2;
        CHECK_EQ_INT(api_request_parse(t, strlen(t), &r2, &errs), 0);
        CHECK(!memcmp(&r2.job.output.noise, &req.job.output.noise, sizeof r2.job.output.noise));
        CHECK(strstr(t, "\"noise\":{\"snr_db\":20,\"seed\":3,\"signals\":[\"y2_ddot\",\"dte\"]}") !=
              NULL);
        free(t);
        cJSON_Delete(j);
    }
    CHECK_EQ_INT(parse("{\"output\":{\"noise\":null}}"), 0);
    CHECK(!req.job.output.noise.on);
    CHECK_EQ_INT(parse("{}"), 0);
    CHECK(!req.job.output.noise.on);
    /* bad values: 422 by path, all listed */
    CHECK_EQ_INT(parse("{\"output\":{\"noise\":{\"snr_db\":1e999,\"seed\":-1,\"signals\":[\"dte\","
                       "\"nope\"]}}}"),
                 422);
    CHECK(has_path("output.noise.snr_db"));
    CHECK(has_path("output.noise.seed"));
    CHECK(has_path("output.noise.signals[1]"));
    CHECK_EQ_INT(errs.n, 3);
    CHECK_EQ_INT(parse("{\"output\":{\"noise\":{\"seed\":1}}}"), 422);
    CHECK(has_path("output.noise.snr_db"));
    CHECK_EQ_INT(parse("{\"output\":{\"noise\":{\"snr_db\":20,\"seed\":1.5}}}"), 422);
    CHECK(has_path("output.noise.seed"));
    /* structural: 400 */
    CHECK_EQ_INT(parse("{\"output\":{\"noise\":{\"snr_db\":\"20\"}}}"), 400);
    CHECK(has_path("output.noise.snr_db"));
    CHECK_EQ_INT(parse("{\"output\":{\"noise\":{\"snr_db\":20,\"sigma\":1}}}"), 400);
    CHECK(has_path("output.noise.sigma"));
    CHECK_EQ_INT(parse("{\"output\":{\"noise\":[1]}}"), 400);
    CHECK(has_path("output.noise"));

    /* comparison: change_db = 20 log10(v/base), ranking highest first */
    {
        cJSON *b = summary_with(1.0, 4.0, 0.1), *j1 = summary_with(10.0, 8.0, 0.2),
              *j2 = summary_with(0.5, 40.0, -1);
        CHECK(api_compare_kinematics_match(b, j1));
        const char *ids[2] = {"j1", "j2"};
        const cJSON *jobs[2] = {j1, j2};
        cJSON *c = api_compare_json("b", b, NULL, ids, jobs, NULL, 2, 20);
        const cJSON *rms = cJSON_GetObjectItem(
            cJSON_GetObjectItem(cJSON_GetObjectItem(c, "signals"), "dte"), "rms");
        CHECK_REL(cJSON_GetArrayItem(cJSON_GetObjectItem(rms, "change_db"), 0)->valuedouble, 20,
                  1e-12);
        CHECK_REL(cJSON_GetArrayItem(cJSON_GetObjectItem(rms, "change_db"), 1)->valuedouble,
                  20 * log10(0.5), 1e-12);
        const cJSON *er = cJSON_GetObjectItem(
            cJSON_GetObjectItem(cJSON_GetObjectItem(c, "signals"), "y2_ddot"), "pinion.er");
        CHECK(cJSON_IsNull(cJSON_GetArrayItem(cJSON_GetObjectItem(er, "change_db"), 1)));
        const cJSON *rk = cJSON_GetObjectItem(c, "ranking");
        CHECK_EQ_INT(cJSON_GetArraySize(rk), 5); /* dte rms x2, dte pinion.fm4 x2, y2 er x1 */
        const cJSON *r0 = cJSON_GetArrayItem(rk, 0);
        CHECK(!strcmp(cJSON_GetObjectItem(r0, "job")->valuestring, "j1") &&
              !strcmp(cJSON_GetObjectItem(r0, "indicator")->valuestring, "rms") &&
              cJSON_IsNull(cJSON_GetObjectItem(r0, "shaft")));
        const cJSON *r1 = cJSON_GetArrayItem(rk, 1);
        CHECK(!strcmp(cJSON_GetObjectItem(r1, "job")->valuestring, "j2") &&
              !strcmp(cJSON_GetObjectItem(r1, "indicator")->valuestring, "fm4") &&
              !strcmp(cJSON_GetObjectItem(r1, "shaft")->valuestring, "pinion"));
        CHECK_REL(cJSON_GetObjectItem(r1, "change_db")->valuedouble, 20, 1e-12);
        double prev = INFINITY;
        for (int i = 0; i < cJSON_GetArraySize(rk); i++) {
            double v = cJSON_GetObjectItem(cJSON_GetArrayItem(rk, i), "change_db")->valuedouble;
            CHECK(v <= prev);
            prev = v;
        }
        cJSON_Delete(c);
        c = api_compare_json("b", b, NULL, ids, jobs, NULL, 2, 2);
        CHECK_EQ_INT(cJSON_GetArraySize(cJSON_GetObjectItem(c, "ranking")), 2);
        cJSON_Delete(c);
        cJSON *k = cJSON_GetObjectItem(j2, "kinematics");
        cJSON_ReplaceItemInObject(k, "fm", cJSON_CreateNumber(410));
        CHECK(!api_compare_kinematics_match(b, j2));
        cJSON_Delete(b), cJSON_Delete(j1), cJSON_Delete(j2);
    }
    return test_summary("test_api_diag");
}
