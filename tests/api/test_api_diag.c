/* api of the diagnostics: output.noise parsing (422 by JSON path for a non-finite snr_db, a
 * negative seed, an unknown signal; 400 for a wrong type or unknown member), its canonical
 * form round-tripping, and the comparison's kinematics check (the detection of DIAGNOSTICS.md
 * 7: test_api_detect.c). */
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

    /* comparison: the kinematics must match (the detection itself: test_api_detect.c) */
    {
        cJSON *b = summary_with(1.0, 4.0, 0.1), *j2 = summary_with(0.5, 40.0, -1);
        CHECK(api_compare_kinematics_match(b, j2));
        cJSON *k = cJSON_GetObjectItem(j2, "kinematics");
        cJSON_ReplaceItemInObject(k, "fm", cJSON_CreateNumber(410));
        CHECK(!api_compare_kinematics_match(b, j2));
        cJSON_Delete(b), cJSON_Delete(j2);
    }
    return test_summary("test_api_diag");
}
