/* Study table and ranking (api_study_data.c) on summaries made up here, whose answers are
 * worked by hand: rms = 1 + depth (+-0.01 for the two noise replicates), the baseline 1 +-
 * 0.01; so change_db = 20 log10(1 + depth) (medians), Spearman's rho = the rank correlation
 * of the made-up values, each point's AUC against its matched baseline by counting pairs,
 * detected where that AUC >= 0.95 and the change >= 1 dB (20 log10(1.1) = 0.83 dB is not,
 * 20 log10(1.3) = 2.28 dB is). A depth x speed study whose baseline doubles with the speed:
 * against its matched baseline every depth-0 point reads 0 dB at both speeds (against one
 * baseline at 800 rpm the 1200 rpm points would read +6 dB). */
#include "api_detect.h"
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
        const cJSON *bl = cJSON_GetObjectItemCaseSensitive(rms, "baseline");
        CHECK(cJSON_GetArraySize(bl) == 1 && cJSON_GetArrayItem(bl, 0)->valuedouble == 1.0);
        /* per point: pos {d + 0.99, d + 1.01} against neg {0.99, 1.01}: at depth 0 two ties
         * and one pair each way, (1 + 1) / 4; above, every pair */
        const double pauc[4] = {0.5, 1, 1, 1};
        const int det[4] = {0, 0, 1, 1};
        const cJSON *pa = cJSON_GetObjectItemCaseSensitive(rms, "point_auc");
        const cJSON *de = cJSON_GetObjectItemCaseSensitive(rms, "detected");
        for (int p = 0; p < 4; p++) {
            CHECK_REL(cJSON_GetArrayItem(pa, p)->valuedouble, pauc[p], 1e-12);
            CHECK_EQ_INT(cJSON_IsTrue(cJSON_GetArrayItem(de, p)), det[p]);
        }
        /* depth ranks 1.5,1.5,3.5,..,7.5 (ties), values ranks 1..8: sum dx*dy = 40,
         * sum dx^2 = 40, sum dy^2 = 42, rho = 40 / sqrt(40 * 42) */
        CHECK_REL(
            num(cJSON_GetObjectItemCaseSensitive(rms, "spearman"), "params.defects.local.depth"),
            40 / sqrt(1680.0), 1e-12);
        CHECK_REL(num(rms, "auc"), 1.0, 1e-12); /* the best point's */
        CHECK_REL(num(rms, "detects_from"), 0.3, 0);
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
    /* sorted by the best detector: rms (auc 1) before fm4 (0.5) */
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

    /* Matched baselines: depth (0, 0.5) x speed (800, 1200), 2 replicates; the baseline's rms
     * is 1 at 800 and 2 at 1200 (+-1 %), a point's that times (1 + depth). */
    {
        const char *mb =
            "{\"base\": {\"scenario\": \"local\", \"output\": {\"noise\": {\"snr_db\": 40}}},"
            " \"factors\": [{\"path\": \"params.defects.local.depth\", \"values\": [0, 0.5]},"
            " {\"path\": \"params.engine.speed_rpm\", \"values\": [800, 1200]}],"
            " \"replicates\": 2}";
        CHECK(api_study_parse(mb, strlen(mb), 1000, &s, &e) == 0);
        d = s ? api_study_data_new(s, "dte", "rms", 1, err, sizeof err, &oom) : NULL;
        CHECK(d && s && api_study_baselines(s) == 4);
        for (int b = 0; d && b < 4; b++) { /* baseline job b: speed b / 2, replicate b % 2 */
            cJSON *sm = summary((b / 2 ? 2 : 1) * (b % 2 ? 1.01 : 0.99), 3.0);
            CHECK(api_study_data_add(d, "b", "succeeded", -1 - b, sm) == 0);
            cJSON_Delete(sm);
        }
        for (int q = 0; d && q < 8; q++) { /* point q / 2: depth p / 2, speed p % 2 */
            const int p = q / 2;
            cJSON *sm = summary((p % 2 ? 2 : 1) * (1 + 0.5 * (p / 2)) * (q % 2 ? 1.01 : 0.99), 3);
            CHECK(api_study_data_add(d, "j", "succeeded", q, sm) == 0);
            cJSON_Delete(sm);
        }
        cJSON *mr = d ? api_study_data_ranking(d, "M", 0) : NULL;
        const cJSON *me = entry(mr, NULL, "rms");
        const cJSON *db = cJSON_GetObjectItemCaseSensitive(me, "change_db");
        const cJSON *bl = cJSON_GetObjectItemCaseSensitive(me, "baseline");
        CHECK_EQ_INT(num(mr, "matched_baselines"), 2);
        CHECK(cJSON_GetArraySize(bl) == 2);
        CHECK_REL(cJSON_GetArrayItem(bl, 1)->valuedouble, 2.0, 1e-12);
        CHECK_EQ_INT(cJSON_GetArraySize(db), 4);
        for (int p = 0; p < 4 && cJSON_GetArraySize(db) == 4; p++) {
            const double want = p / 2 ? 20 * log10(1.5) : 0;
            CHECK(fabs(cJSON_GetArrayItem(db, p)->valuedouble - want) < 1e-12);
        }
        CHECK_REL(num(me, "detects_from"), 0.5, 0);
        cJSON_Delete(mr);
        api_study_data_free(d);
        api_study_free(s);
    }
    /* A ranking covers the measurable channels (dte, not engine_torque) unless asked all. */
    {
        const char *one = "{\"factors\": [{\"path\": \"params.defects.local.depth\", "
                          "\"values\": [0.1]}]}";
        CHECK(api_study_parse(one, strlen(one), 1000, &s, &e) == 0);
        int n_meas = 0, n_all = 0, et_meas = 0, et_all = 0;
        for (int all = 0; s && all < 2; all++) {
            d = api_study_data_new(s, NULL, "rms",
                                   all ? API_STUDY_RANK_ALL : API_STUDY_RANK_MEASURED, err,
                                   sizeof err, &oom);
            for (size_t c = 0; d && c < api_study_data_columns(d); c++) {
                int sg, sh;
                const char *nm;
                api_study_data_column(d, c, &sg, &sh, &nm);
                const int et = sg == dt_signal_find("engine_torque");
                if (all)
                    n_all++, et_all += et;
                else
                    n_meas++, et_meas += et;
            }
            api_study_data_free(d);
        }
        int measured = 0;
        for (int k = 0; k < DT_NSIGNALS; k++)
            measured += api_signal_measured(k);
        CHECK_EQ_INT(n_meas, measured);
        CHECK_EQ_INT(n_all, DT_NSIGNALS);
        CHECK_EQ_INT(et_meas, 0);
        CHECK_EQ_INT(et_all, 1);
        api_study_free(s);
    }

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
