/* Unit tests of plots/plots*.c (what a plot shows), against values known independently:
 * the kinematic frequencies of MODEL.md (fm = Z12 n/60, fp = n/60, fe = cylinders/2 n/60),
 * sample positions t = t0 + k/fs, tooth pitches at 360 t/Z degrees, the paper's colour
 * convention, the option rules, and the table of plot kinds against the five kinds API.md
 * names and the kind enum of the OpenAPI document (server/http/openapi.json). */
#include "dt_sim.h"
#include "plots.h"
#include "test.h"
#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int has_marker(const srv_plot *p, const char *label, double f) {
    for (size_t i = 0; i < p->spec.nmarkers; i++)
        if (!strcmp(p->markers[i].label, label) && fabs(p->markers[i].x - f) < 1e-9 * f) return 1;
    return 0;
}

static int same_rgb(render_rgb a, render_rgb b) {
    return a.r == b.r && a.g == b.g && a.b == b.b;
}

static void test_options(void) {
    srv_plot_opts o;
    srv_plot_opts_default(&o);
    char err[200];
    const char *bad = NULL;
    CHECK(o.kind == SRV_PLOT_TIME && o.width == 1200 && o.height == 600);
    CHECK(srv_plot_opt_set(&o, "kind", "spectrum", err, sizeof err) == 0);
    CHECK(o.kind == SRV_PLOT_SPECTRUM);
    CHECK(srv_plot_opt_set(&o, "kind", "bode", err, sizeof err) == -1 && strstr(err, "kind"));
    CHECK(srv_plot_opt_set(&o, "scale", "log", err, sizeof err) == -1 && strstr(err, "scale"));
    CHECK(srv_plot_opt_set(&o, "width", "199", err, sizeof err) == -1 && strstr(err, "200"));
    CHECK(srv_plot_opt_set(&o, "width", "4000", err, sizeof err) == 0 && o.width == 4000);
    CHECK(srv_plot_opt_set(&o, "height", "12.5", err, sizeof err) == -1);
    CHECK(srv_plot_opt_set(&o, "fmin", "nan", err, sizeof err) == -1 && strstr(err, "finite"));
    CHECK(srv_plot_opt_set(&o, "colour", "red", err, sizeof err) == -1 && strstr(err, "colour"));
    /* strict text: what strtod/strtol would also take (sign, space, hex, inf) is refused */
    const char *not_numbers[] = {"+5", " 5", "5 ", "0x1p-1", "inf", "1e400", "", "1e", ".", "-"};
    for (size_t i = 0; i < sizeof not_numbers / sizeof not_numbers[0]; i++) {
        CHECK_MSG(srv_plot_opt_set(&o, "from", not_numbers[i], err, sizeof err) == -1 &&
                      strstr(err, "from"),
                  "from='%s' taken", not_numbers[i]);
        CHECK_MSG(srv_plot_opt_set(&o, "width", not_numbers[i], err, sizeof err) == -1,
                  "width='%s' taken", not_numbers[i]);
    }
    CHECK(srv_plot_opt_set(&o, "width", "+500", err, sizeof err) == -1);
    CHECK(srv_plot_opt_set(&o, "width", "99999999999999999999", err, sizeof err) == -1);
    CHECK(srv_plot_opt_set(&o, "from", "-.5e-1", err, sizeof err) == 0 && o.from == -0.05);
    CHECK(srv_plot_opt_set(&o, "from", "0.1", err, sizeof err) == 0);
    CHECK(srv_plot_opts_check(&o, &bad, err, sizeof err) == -1 && !strcmp(bad, "from"));
    srv_plot_opts_default(&o);
    srv_plot_opt_set(&o, "fmax", "100", err, sizeof err);
    CHECK(srv_plot_opts_check(&o, &bad, err, sizeof err) == -1 && !strcmp(bad, "fmax"));
    srv_plot_opt_set(&o, "kind", "spectrum", err, sizeof err);
    CHECK(srv_plot_opts_check(&o, &bad, err, sizeof err) == 0);
    srv_plot_opt_set(&o, "fmin", "100", err, sizeof err);
    CHECK(srv_plot_opts_check(&o, &bad, err, sizeof err) == -1 && !strcmp(bad, "fmax"));
    srv_plot_opts_default(&o);
    srv_plot_opt_set(&o, "from", "0.3", err, sizeof err);
    srv_plot_opt_set(&o, "to", "0.3", err, sizeof err);
    CHECK(srv_plot_opts_check(&o, &bad, err, sizeof err) == -1 && !strcmp(bad, "to"));

    /* Equal options give equal keys; any difference changes the key. */
    srv_plot_opts a, b;
    srv_plot_opts_default(&a);
    srv_plot_opts_default(&b);
    char ka[200], kb[200];
    srv_plot_opts_key(&a, ka, sizeof ka);
    srv_plot_opts_key(&b, kb, sizeof kb);
    CHECK(!strcmp(ka, kb));
    srv_plot_opt_set(&b, "to", "1.5", err, sizeof err);
    srv_plot_opts_key(&b, kb, sizeof kb);
    CHECK(strcmp(ka, kb) != 0);
}

/* A default-parameter job of 20 000 samples at 20 kHz from t0 = 0.5 s. */
static void make_job(srv_plot_job *j, float *x, float *amp, const char *label, int defective) {
    dt_params p;
    dt_params_scenario(&p, defective ? DT_LOCAL : DT_HEALTHY);
    memset(j, 0, sizeof *j);
    j->id = defective ? "dddddddd0000" : "hhhhhhhh0000";
    j->label = label;
    j->defective = srv_plot_defective(&p);
    j->signal = x;
    j->n = 20000;
    j->t0 = 0.5;
    j->fs = 20000;
    j->amp = amp;
    j->nbins = 10001;
    j->df = 1.0;
    dt_kinematics_of(&p, &j->kin);
}

static void test_spectrum_markers(float *x, float *amp) {
    srv_plot_job j;
    make_job(&j, x, amp, "local", 1);
    const double n = 800, fm = 30 * n / 60, fp = n / 60, fe = 4.0 / 2 * n / 60;
    srv_plot_opts o;
    srv_plot_opts_default(&o);
    o.kind = SRV_PLOT_SPECTRUM;
    srv_plot p;
    char err[200];
    CHECK(srv_plot_build(&p, &o, dt_signal_find("dte"), &j, 1, err, sizeof err) == 0);
    /* default band 0 .. 5 fm, one bin beyond each edge */
    CHECK(p.spec.has_x_range && p.spec.x_from == 0 && fabs(p.spec.x_to - 5 * fm) < 1e-9);
    CHECK_EQ_INT(p.series[0].n, 2002);
    CHECK(p.series[0].x[400] == 400.0 && p.series[0].y[400] == (double)amp[400]);
    CHECK(has_marker(&p, "fm", fm) && has_marker(&p, "2fm", 2 * fm) &&
          has_marker(&p, "5fm", 5 * fm) && has_marker(&p, "fp", fp) && has_marker(&p, "fe", fe));
    /* fp spans ~7 px at 1200 px over 2000 Hz: no sideband markers */
    CHECK(!has_marker(&p, "fm+fp", fm + fp));
    CHECK(same_rgb(p.series[0].color, RENDER_RED));
    CHECK(strstr(p.y_title, "rad") && strstr(p.title, "spectrum"));
    srv_plot_free(&p);

    /* A narrow band: the sidebands fm +- j fp are marked. */
    o.has_fmin = o.has_fmax = 1;
    o.fmin = 350;
    o.fmax = 450;
    o.scale = RENDER_SCALE_DB;
    CHECK(srv_plot_build(&p, &o, dt_signal_find("dte"), &j, 1, err, sizeof err) == 0);
    CHECK(has_marker(&p, "fm-fp", fm - fp) && has_marker(&p, "fm+3fp", fm + 3 * fp) &&
          has_marker(&p, "fm-2fp", fm - 2 * fp));
    CHECK(!has_marker(&p, "2fm", 2 * fm) && !has_marker(&p, "fe", fe));
    CHECK(p.spec.scale == RENDER_SCALE_DB && strstr(p.y_title, "dB"));
    srv_plot_free(&p);

    /* A low sample rate: the band stops at Nyquist. */
    j.fs = 600;
    j.n = 600;
    j.nbins = 301;
    o.has_fmin = o.has_fmax = 0;
    CHECK(srv_plot_build(&p, &o, dt_signal_find("dte"), &j, 1, err, sizeof err) == 0);
    CHECK(fabs(p.spec.x_to - 300) < 1e-9);
    srv_plot_free(&p);
}

static void test_time_and_compare(float *x, float *amp) {
    srv_plot_job j[2];
    make_job(&j[0], x, amp, "same", 0);
    make_job(&j[1], x, amp, "same", 1);
    srv_plot_opts o;
    srv_plot_opts_default(&o);
    o.has_from = o.has_to = 1;
    o.from = 0.6;
    o.to = 0.7;
    srv_plot p;
    char err[200];
    CHECK(srv_plot_build(&p, &o, dt_signal_find("y2_dot"), j, 2, err, sizeof err) == 0);
    /* t = 0.5 + k/20000 in [0.6, 0.7]: k = 2000 .. 4000 */
    CHECK_EQ_INT(p.series[0].n, 2001);
    CHECK(fabs(p.series[0].x[0] - 0.6) < 1e-12 && p.series[0].y[0] == (double)x[2000]);
    CHECK(p.spec.has_x_range && p.spec.x_from == 0.6 && p.spec.x_to == 0.7);
    CHECK(p.spec.nmarkers == 0);
    /* healthy asked, defective compared: blue then red; equal labels told apart by id */
    CHECK(same_rgb(p.series[0].color, RENDER_BLUE) && same_rgb(p.series[1].color, RENDER_RED));
    CHECK(strcmp(p.legend[0], p.legend[1]) != 0 && strstr(p.legend[0], "hhhhhhhh"));
    CHECK(strstr(p.title, "velocity") && strstr(p.y_title, "m/s"));
    srv_plot_free(&p);
    /* defective asked, healthy compared: still the healthy one blue */
    srv_plot_job k[2] = {j[1], j[0]};
    CHECK(srv_plot_build(&p, &o, dt_signal_find("y2_dot"), k, 2, err, sizeof err) == 0);
    CHECK(same_rgb(p.series[0].color, RENDER_RED) && same_rgb(p.series[1].color, RENDER_BLUE));
    srv_plot_free(&p);
    /* a window with no samples is an error that names the range */
    o.from = 5;
    o.to = 6;
    CHECK(srv_plot_build(&p, &o, dt_signal_find("y2_dot"), j, 1, err, sizeof err) == -1 &&
          strstr(err, "no samples"));
    srv_plot_free(&p);
    /* finite ends whose span a double cannot hold: refused, never handed to the renderer */
    o.from = -1e308;
    o.to = 1e308;
    CHECK(srv_plot_build(&p, &o, dt_signal_find("y2_dot"), j, 1, err, sizeof err) == -1 &&
          strstr(err, "wider"));
    srv_plot_free(&p);
}

/* The table: the five kinds of API.md in their order, what each reads, and one option parser
 * that accepts every option a kind names. */
static void test_kinds_table(void) {
    static const char *const want[] = {"time", "spectrum", "tsa", "envelope", "order"};
    static const srv_plot_data data[] = {SRV_PLOT_DATA_RECORD, SRV_PLOT_DATA_SPECTRUM,
                                         SRV_PLOT_DATA_TSA, SRV_PLOT_DATA_RECORD,
                                         SRV_PLOT_DATA_TSA};
    CHECK_EQ_INT(SRV_PLOT_NKINDS, 5);
    for (int k = 0; k < SRV_PLOT_NKINDS; k++) {
        CHECK(!strcmp(srv_plot_kinds[k].name, want[k]));
        CHECK_EQ_INT(srv_plot_kind_parse(want[k]), k);
        CHECK(srv_plot_kinds[k].data == data[k] && srv_plot_kinds[k].build);
        CHECK(!strcmp(srv_plot_kinds[k].opts[0], "kind"));
        for (const char *const *u = srv_plot_kinds[k].uses; *u; u++)
            CHECK_MSG(srv_plot_kind_takes((srv_plot_kind)k, *u),
                      "kind %s uses %s but does not read it", want[k], *u);
        /* every option a kind reads is known to the parser and to the option list */
        for (const char *const *n = srv_plot_kinds[k].opts; *n; n++) {
            int listed = 0;
            for (const char *const *m = srv_plot_opt_names; *m; m++)
                listed |= !strcmp(*m, *n);
            CHECK_MSG(listed, "%s of kind %s is not in srv_plot_opt_names", *n, want[k]);
            CHECK(srv_plot_kind_takes((srv_plot_kind)k, *n));
        }
    }
    CHECK_EQ_INT(srv_plot_kind_parse("waterfall"), -1);
    char buf[120], err[200];
    srv_plot_kind_list(buf, sizeof buf, ", ", " or ");
    CHECK(!strcmp(buf, "time, spectrum, tsa, envelope or order"));
    srv_plot_kind_list(buf, sizeof buf, "|", NULL);
    CHECK(!strcmp(buf, "time|spectrum|tsa|envelope|order"));
    srv_plot_opts o;
    srv_plot_opts_default(&o);
    CHECK(srv_plot_opt_set(&o, "kind", "bode", err, sizeof err) == -1 &&
          strstr(err, "time, spectrum, tsa, envelope or order"));
    /* today's rules, kept: time reads fmin to refuse it; tsa does not read from at all */
    CHECK(srv_plot_kind_takes(SRV_PLOT_TIME, "fmin") &&
          !srv_plot_kind_takes(SRV_PLOT_TIME, "band"));
    CHECK(!srv_plot_kind_takes(SRV_PLOT_TSA, "from") && srv_plot_kind_takes(SRV_PLOT_TSA, "band"));
    CHECK(srv_plot_opt_set(&o, "view", "residual", err, sizeof err) == 0 &&
          o.view == SRV_VIEW_RESIDUAL);
    CHECK(srv_plot_opt_set(&o, "shaft", "wheel", err, sizeof err) == 0 &&
          o.shaft == DT_SHAFT_WHEEL);
    CHECK(srv_plot_opt_set(&o, "band", "300,500", err, sizeof err) == 0 && o.has_band &&
          o.f1 == 300 && o.f2 == 500);
    CHECK(srv_plot_opt_set(&o, "band", "500,300", err, sizeof err) == -1 &&
          strstr(err, "reversed"));
    /* options of different kinds give different cache keys */
    srv_plot_opts a, b;
    srv_plot_opts_default(&a);
    srv_plot_opts_default(&b);
    b.kind = SRV_PLOT_ORDER;
    char ka[300], kb[300];
    srv_plot_opts_key(&a, ka, sizeof ka);
    srv_plot_opts_key(&b, kb, sizeof kb);
    CHECK(strcmp(ka, kb) != 0);
}

/* server/http/openapi.json parsed (NULL, a check failed, when it cannot be read). */
static cJSON *openapi_doc(void) {
    FILE *f = fopen(DT_OPENAPI_JSON, "rb");
    CHECK_MSG(f != NULL, "cannot open %s", DT_OPENAPI_JSON);
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)len + 1);
    size_t got = text ? fread(text, 1, (size_t)len, f) : 0;
    fclose(f);
    if (!text) return NULL;
    text[got] = 0;
    cJSON *doc = cJSON_Parse(text);
    free(text);
    CHECK_MSG(doc != NULL, "%s is not JSON", DT_OPENAPI_JSON);
    return doc;
}

/* The OpenAPI document's kind enum of the plot route is the table's kinds, in order, and every
 * option the table names is a query parameter there. */
static void test_openapi_kinds(void) {
    cJSON *doc = openapi_doc();
    if (!doc) return;
    const cJSON *get = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(doc, "paths"),
                                         "/v1/jobs/{id}/plots/{name}"),
        "get");
    CHECK_MSG(get != NULL, "openapi.json has no GET /v1/jobs/{id}/plots/{name}");
    const cJSON *params = cJSON_GetObjectItemCaseSensitive(get, "parameters"), *p;
    const cJSON *kinds = NULL, *def = NULL;
    cJSON_ArrayForEach(p, params) {
        const cJSON *n = cJSON_GetObjectItemCaseSensitive(p, "name");
        const cJSON *sc = cJSON_GetObjectItemCaseSensitive(p, "schema");
        if (cJSON_IsString(n) && !strcmp(n->valuestring, "kind")) {
            kinds = cJSON_GetObjectItemCaseSensitive(sc, "enum");
            def = cJSON_GetObjectItemCaseSensitive(sc, "default");
        }
    }
    CHECK_EQ_INT(cJSON_GetArraySize(kinds), SRV_PLOT_NKINDS);
    for (int k = 0; k < SRV_PLOT_NKINDS; k++) {
        const cJSON *e = cJSON_GetArrayItem(kinds, k);
        CHECK_MSG(cJSON_IsString(e) && !strcmp(e->valuestring, srv_plot_kinds[k].name),
                  "openapi kind enum [%d] is not %s", k, srv_plot_kinds[k].name);
    }
    CHECK(cJSON_IsString(def) && !strcmp(def->valuestring, srv_plot_kinds[SRV_PLOT_TIME].name));
    for (const char *const *n = srv_plot_opt_names; *n; n++) {
        int found = 0;
        cJSON_ArrayForEach(p, params) {
            const cJSON *nm = cJSON_GetObjectItemCaseSensitive(p, "name");
            found |= cJSON_IsString(nm) && !strcmp(nm->valuestring, *n);
        }
        CHECK_MSG(found, "openapi.json's plot route lacks the query parameter %s", *n);
    }
    cJSON_Delete(doc);
}

/* 1 when the JSON array of strings a holds exactly the names of list (NULL-terminated) in
 * order, "kind" left out. */
static int same_names(const cJSON *a, const char *const *list) {
    int i = 0;
    for (const char *const *n = list; *n; n++) {
        if (!strcmp(*n, "kind")) continue;
        const cJSON *e = cJSON_GetArrayItem(a, i++);
        if (!cJSON_IsString(e) || strcmp(e->valuestring, *n)) return 0;
    }
    return cJSON_GetArraySize(a) == i;
}

/* GET /v1/model's plot_kinds (srv_plot_kinds_json): a row per kind in table order with its
 * name, data, uses and accepts as the table has them; and the OpenAPI document's PlotKind
 * allows exactly those names and option names. */
static void test_kinds_json(void) {
    static const char *const data[] = {"record", "spectrum", "tsa"};
    cJSON *a = srv_plot_kinds_json();
    CHECK(cJSON_IsArray(a) && cJSON_GetArraySize(a) == SRV_PLOT_NKINDS);
    for (int k = 0; a && k < SRV_PLOT_NKINDS; k++) {
        const srv_plot_kind_info *ki = &srv_plot_kinds[k];
        const cJSON *o = cJSON_GetArrayItem(a, k);
        const cJSON *name = cJSON_GetObjectItemCaseSensitive(o, "name");
        const cJSON *d = cJSON_GetObjectItemCaseSensitive(o, "data");
        const cJSON *help = cJSON_GetObjectItemCaseSensitive(o, "help");
        CHECK_MSG(cJSON_IsString(name) && !strcmp(name->valuestring, ki->name), "row %d", k);
        CHECK(cJSON_IsString(d) && !strcmp(d->valuestring, data[ki->data]));
        CHECK(cJSON_IsString(help) && !strcmp(help->valuestring, ki->help));
        CHECK_MSG(same_names(cJSON_GetObjectItemCaseSensitive(o, "uses"), ki->uses), "%s: uses",
                  ki->name);
        CHECK_MSG(same_names(cJSON_GetObjectItemCaseSensitive(o, "accepts"), ki->opts),
                  "%s: accepts", ki->name);
    }
    cJSON_Delete(a);
    cJSON *doc = openapi_doc();
    if (!doc) return;
    const cJSON *pk = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(doc, "components"),
                                         "schemas"),
        "PlotKind");
    const cJSON *props = cJSON_GetObjectItemCaseSensitive(pk, "properties");
    const cJSON *names =
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(props, "name"), "enum");
    CHECK_MSG(cJSON_GetArraySize(names) == SRV_PLOT_NKINDS, "openapi PlotKind.name enum");
    for (int k = 0; k < SRV_PLOT_NKINDS; k++) {
        const cJSON *e = cJSON_GetArrayItem(names, k);
        CHECK(cJSON_IsString(e) && !strcmp(e->valuestring, srv_plot_kinds[k].name));
    }
    const cJSON *opt_enum = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(props, "accepts"),
                                         "items"),
        "enum");
    CHECK_MSG(same_names(opt_enum, srv_plot_opt_names),
              "openapi PlotKind.accepts enum is srv_plot_opt_names without kind");
    cJSON_Delete(doc);
}

/* kind tsa through the one builder: a TSA of Z = 4 teeth over N points is closed at 360 deg,
 * a marker per tooth pitch at 360 t / Z labelled t, the x range 0..360. */
static void test_tsa_build(void) {
    dt_params par;
    dt_params_scenario(&par, DT_LOCAL);
    api_request req;
    memset(&req, 0, sizeof req);
    req.job.params = par;
    req.scenario = DT_LOCAL;
    srv_plot_opts o;
    srv_plot_opts_default(&o);
    o.kind = SRV_PLOT_TSA;
    srv_plot_job j;
    srv_plot_job_set(&j, "0123456789abcdef", &req, &o, 20000, 0.5, 20000);
    CHECK_EQ_INT(j.Z, (int)par.gear.Z12);
    CHECK(fabs(j.f - j.kin.fp) < 1e-12 && j.defective == 1);
    enum { N = 512 };
    float tsa[N];
    for (int k = 0; k < N; k++)
        tsa[k] = (float)sin(2 * acos(-1.0) * 4 * k / N);
    j.tsa = tsa;
    j.points = N;
    j.revolutions = 7;
    j.Z = 4;
    srv_plot p;
    char err[200];
    CHECK(srv_plot_build(&p, &o, dt_signal_find("dte"), &j, 1, err, sizeof err) == 0);
    CHECK_EQ_INT(p.series[0].n, N + 1);
    CHECK(p.series[0].x[N] == 360.0 && p.series[0].y[N] == p.series[0].y[0]);
    CHECK(p.spec.has_x_range && p.spec.x_from == 0 && p.spec.x_to == 360);
    CHECK_EQ_INT(p.spec.nmarkers, 4);
    CHECK(has_marker(&p, "1", 90) && has_marker(&p, "3", 270));
    CHECK(same_rgb(p.series[0].color, RENDER_RED) && strstr(p.title, "7 turns"));
    srv_plot_free(&p);
}

int main(void) {
    float *x = malloc(20000 * sizeof *x), *amp = malloc(10001 * sizeof *amp);
    for (int k = 0; k < 20000; k++)
        x[k] = (float)sin(0.01 * k);
    for (int k = 0; k < 10001; k++)
        amp[k] = (float)(1.0 / (1 + k));
    test_options();
    test_spectrum_markers(x, amp);
    test_time_and_compare(x, amp);
    test_kinds_table();
    test_openapi_kinds();
    test_kinds_json();
    test_tsa_build();
    free(x);
    free(amp);
    return test_summary("test_plots");
}
