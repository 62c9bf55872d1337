/* Study table and ranking (api_study_data.c) on summaries made up here, whose answers are
 * worked by hand: rms = 1 + depth (+-0.01 for the two noise replicates), the baseline 1 +-
 * 0.01; so change_db = 20 log10(1 + depth), Spearman's rho = the rank correlation of the
 * made-up values, the ROC AUC by counting pairs, detects_from the first depth with
 * 20 log10(1 + d) >= 3 dB (d >= 0.4125). */
#include "api_study_data.h"
#include "test.h"
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* {"indicators":{"dte":{"rms":v,"pinion":{"fm4":w}}}} */
static cJSON *summary(double v, double w) {
    cJSON *s = cJSON_CreateObject();
    cJSON *d = cJSON_AddObjectToObject(cJSON_AddObjectToObject(s, "indicators"), "dte");
    cJSON_AddNumberToObject(d, "rms", v);
    cJSON_AddNumberToObject(cJSON_AddObjectToObject(d, "pinion"), "fm4", w);
    return s;
}

static const cJSON *entry(const cJSON *rk, const char *shaft, const char *ind) {
    const cJSON *e;
    cJSON_ArrayForEach(e, cJSON_GetObjectItemCaseSensitive(rk, "ranking")) {
        const cJSON *sh = cJSON_GetObjectItemCaseSensitive(e, "shaft");
        const char *i = cJSON_GetObjectItemCaseSensitive(e, "indicator")->valuestring;
        if (strcmp(i, ind)) continue;
        if (shaft ? cJSON_IsString(sh) && !strcmp(sh->valuestring, shaft) : cJSON_IsNull(sh))
            return e;
    }
    return NULL;
}

static double num(const cJSON *o, const char *k) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, k);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

int main(void) {
    const char *body =
        "{\"base\": {\"scenario\": \"local\", \"output\": {\"noise\": {\"snr_db\": 40}}},"
        " \"factors\": [{\"path\": \"params.defects.local.depth\", \"values\": [0, 0.1, 0.3, "
        "0.5]}],"
        " \"replicates\": 2}";
    api_study *s = NULL;
    api_errors e;
    CHECK(api_study_parse(body, strlen(body), 1000, &s, &e) == 0);
    if (!s) return test_summary("test_study_data");
    const double depth[4] = {0, 0.1, 0.3, 0.5};
    char err[200];
    int oom;
    api_study_data *d = api_study_data_new(s, "dte", "rms,pinion.fm4", 1, err, sizeof err, &oom);
    CHECK(d != NULL);
    CHECK_EQ_INT(api_study_data_columns(d), 2);
    /* design jobs in reverse order, then the baseline: the data sorts them */
    for (int j = 7; j >= 0; j--) {
        double v = 1 + depth[j / 2] + (j % 2 ? 0.01 : -0.01);
        cJSON *sm = summary(v, 3.0); /* fm4 constant: no correlation, no change */
        char id[40];
        snprintf(id, sizeof id, "job%d", j);
        CHECK(api_study_data_add(d, id, "succeeded", j, sm) == 0);
        cJSON_Delete(sm);
    }
    for (int r = 0; r < 2; r++) {
        cJSON *sm = summary(r ? 1.01 : 0.99, 3.0);
        char id[40];
        snprintf(id, sizeof id, "base%d", r);
        CHECK(api_study_data_add(d, id, "succeeded", -1 - r, sm) == 0);
        cJSON_Delete(sm);
    }
    cJSON *rk = api_study_data_ranking(d, "S", 0);
    const cJSON *rms = entry(rk, NULL, "rms");
    CHECK(rms != NULL);
    if (rms) {
        const cJSON *db = cJSON_GetObjectItemCaseSensitive(rms, "change_db");
        CHECK_EQ_INT(cJSON_GetArraySize(db), 4);
        for (int p = 0; p < 4; p++)
            CHECK_REL(cJSON_GetArrayItem(db, p)->valuedouble + 1e-300,
                      20 * log10(1 + depth[p]) + 1e-300, 1e-12);
        CHECK_REL(num(rms, "baseline"), 1.0, 1e-12);
        /* depth ranks 1.5,1.5,3.5,..,7.5 (ties), values ranks 1..8: sum dx*dy = 40,
         * sum dx^2 = 40, sum dy^2 = 42, rho = 40 / sqrt(40 * 42) */
        CHECK_REL(
            num(cJSON_GetObjectItemCaseSensitive(rms, "spearman"), "params.defects.local.depth"),
            40 / sqrt(1680.0), 1e-12);
        /* AUC: neg {0.99, 1.01}; pos {0.99, 1.01, 1.09, 1.11, 1.29, ...}: of 16 pairs 13 are
         * pos > neg, 2 ties (0.99=0.99, 1.01=1.01), 1 pos < neg (0.99 vs 1.01): (13+1)/16 */
        CHECK_REL(num(rms, "auc"), 14.0 / 16.0, 1e-12);
        CHECK_REL(num(rms, "detects_from"), 0.5, 0);
        CHECK_REL(num(rms, "max_change_db"), 20 * log10(1.5), 1e-12);
    }
    const cJSON *fm4 = entry(rk, "pinion", "fm4");
    CHECK(fm4 != NULL);
    if (fm4) {
        CHECK(cJSON_IsNull(cJSON_GetObjectItemCaseSensitive(fm4, "detects_from")));
        CHECK(isnan(
            num(cJSON_GetObjectItemCaseSensitive(fm4, "spearman"), "params.defects.local.depth")));
        CHECK_REL(num(fm4, "auc"), 0.5, 1e-12);
    }
    /* sorted by the best detector: rms (auc 0.875) before fm4 (0.5) */
    const cJSON *first = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(rk, "ranking"), 0);
    CHECK(first == rms);
    cJSON_Delete(rk);

    /* Curves: rms against depth, one curve; means over the replicates. */
    double xs[16], ys[16], base;
    size_t npts[1];
    char labels[1][64];
    int nc = api_study_data_curves(d, "dte.rms", 0, -1, 1, 16, xs, ys, npts, labels, &base);
    CHECK_EQ_INT(nc, 1);
    CHECK_EQ_INT(npts[0], 4);
    for (int p = 0; p < 4 && nc == 1; p++) {
        CHECK_REL(xs[p] + 1, depth[p] + 1, 1e-15);
        CHECK_REL(ys[p], 1 + depth[p], 1e-12);
    }
    CHECK_REL(base, 1.0, 1e-12);
    CHECK_EQ_INT(
        api_study_data_curves(d, "dte.kurtosis", 0, -1, 1, 16, xs, ys, npts, labels, &base), -1);
    api_study_data_free(d);

    /* Table: header, baseline first, then jobs by index, factor values and seeds. */
    d = api_study_data_new(s, "dte", "rms", 0, err, sizeof err, &oom);
    for (int j = 0; j < 8; j++) {
        cJSON *sm = summary(1 + depth[j / 2], 3);
        char id[40];
        snprintf(id, sizeof id, "job%d", j);
        api_study_data_add(d, id, "succeeded", j, sm);
        cJSON_Delete(sm);
    }
    api_study_data_add(d, "b0", "queued", -1, NULL);
    size_t len;
    char *csv = api_study_data_csv(d, &len);
    CHECK(csv &&
          !strncmp(csv,
                   "job,state,baseline,replicate,matched_baseline,params.defects.local.depth,"
                   "dte.rms\r\n"
                   "b0,queued,1,1,0,,\r\njob0,succeeded,0,1,0,0,1\r\n"
                   "job1,succeeded,0,2,0,0,1\r\njob2,succeeded,0,1,0,0.1,1.1\r\n",
                   175));
    if (csv && strncmp(csv, "job,state", 9)) fprintf(stderr, "%s\n", csv);
    free(csv);
    char *js = api_study_data_json(d, &len);
    cJSON *j = js ? cJSON_Parse(js) : NULL;
    CHECK(j && cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "columns")) == 7);
    CHECK(j && cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "index")) == 9);
    CHECK(j && cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(j, "data")) == 9);
    cJSON_Delete(j);
    free(js);
    api_study_data_free(d);

    /* Unknown names are named. */
    CHECK(api_study_data_new(s, "nope", NULL, 0, err, sizeof err, &oom) == NULL && !oom &&
          strstr(err, "signals") && strstr(err, "nope"));
    CHECK(api_study_data_new(s, NULL, "tooth", 1, err, sizeof err, &oom) == NULL &&
          strstr(err, "indicators"));
    d = api_study_data_new(s, NULL, "wheel.fm4", 0, err, sizeof err, &oom);
    CHECK(d != NULL);
    api_study_data_free(d);
    api_study_free(s);

    /* Inputs are not responses (DIAGNOSTICS.md 1): a summary that holds TSA indicators of
     * engine_torque (one stored before the rule, fm0 3.8e7) gives none to the table and the
     * ranking; its record indicators, and a response's TSA indicators, stay. */
    {
        cJSON *sm = cJSON_CreateObject();
        cJSON *ind = cJSON_AddObjectToObject(sm, "indicators");
        const char *names[2] = {"engine_torque", "dte"};
        for (int i = 0; i < 2; i++) {
            cJSON *o = cJSON_AddObjectToObject(ind, names[i]);
            cJSON_AddNumberToObject(o, "rms", 2.0);
            cJSON_AddNumberToObject(cJSON_AddObjectToObject(o, "pinion"), "fm0", 3.8e7);
        }
        double *v = malloc(API_IND_VECTOR * sizeof *v);
        api_indicator_vector(sm, v);
        const int et = dt_signal_find("engine_torque") * API_IND_PER_SIGNAL,
                  dte = dt_signal_find("dte") * API_IND_PER_SIGNAL;
        int tsa_et = 0, tsa_dte = 0, rms_et = 0;
        for (int k = 0; k < API_IND_PER_SIGNAL; k++) {
            tsa_et += v[et + k] == 3.8e7;
            tsa_dte += v[dte + k] == 3.8e7;
            rms_et += v[et + k] == 2.0;
        }
        CHECK_EQ_INT(tsa_et, 0);
        CHECK_EQ_INT(tsa_dte, 1);
        CHECK_EQ_INT(rms_et, 1);
        free(v);
        cJSON_Delete(sm);
    }
    return test_summary("test_study_data");
}
