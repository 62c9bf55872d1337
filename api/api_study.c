/* Study bodies: parse, validate, expand by index (api_study.h has the design, and
 * api_study_internal.h the compact form).
 *
 * Validation runs in the order a user reads the errors: the structure of the body (400 for
 * unknown members and wrong types, as for jobs), then the base and baseline as jobs (their
 * errors prefixed "base." / "baseline."), then each factor value alone (errors at
 * factors[i].values[j], factors[i].from, ...), then the size of the design against the job
 * limit, then every point of the design (api_study_check.c). A factor's value is set at its
 * path in a copy of the base, objects created on the way; a defect switched off (null) in the
 * base is switched on by a factor under it, with its other members at their defaults.
 * api_study_load reads a stored canonical input the same way but skips every check of a job,
 * a value or a point: those held when the study was accepted. */
#include "api_study.h"
#include "api_internal.h"
#include "api_study_internal.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef api_factor factor;

/* ---- small helpers ---- */

static int is_integral(double x) {
    return isfinite(x) && x == floor(x);
}

/* The factor paths a study may vary: the scenario, every parameter, the solver and output
 * numbers, the noise level and seed. Sets the factor's kind, integer flag and table entry.
 * 0 when unknown. */
static int known_path(const char *path, factor *f) {
    static const struct {
        const char *path;
        api_factor_kind kind;
        int integer;
    } extra[] = {
        {"scenario", FK_SCENARIO, 0},      {"solver.method", FK_METHOD, 0},
        {"solver.rtol", FK_NUM, 0},        {"solver.atol", FK_NUM, 0},
        {"solver.step", FK_NUM, 0},        {"solver.max_steps", FK_NUM, 1},
        {"output.duration", FK_NUM, 0},    {"output.discard", FK_NUM, 0},
        {"output.sample_rate", FK_NUM, 0}, {"output.noise.snr_db", FK_NUM, 0},
        {"output.noise.seed", FK_NUM, 1},
    };
    for (size_t i = 0; i < sizeof extra / sizeof extra[0]; i++)
        if (!strcmp(path, extra[i].path)) {
            f->kind = extra[i].kind;
            f->integer = extra[i].integer;
            return 1;
        }
    if (strncmp(path, "params.", 7)) return 0;
    const dt_param_info *p = dt_param_find(path + 7);
    if (!p) return 0;
    f->param = p;
    f->kind = !strcmp(p->path, "load.Td") ? FK_TD : FK_NUM;
    f->integer = p->kind == DT_INT;
    return 1;
}

/* Sets value (taken) at a dotted path of root, making objects on the way (a non-object in the
 * way is replaced). Returns 0, -1 when out of memory (value freed). */
static int set_path(cJSON *root, const char *path, cJSON *value) {
    char seg[128];
    cJSON *o = root;
    const char *p = path;
    for (;;) {
        const char *dot = strchr(p, '.');
        size_t l = dot ? (size_t)(dot - p) : strlen(p);
        if (l >= sizeof seg) l = sizeof seg - 1;
        memcpy(seg, p, l);
        seg[l] = 0;
        if (!dot) {
            if (cJSON_GetObjectItemCaseSensitive(o, seg))
                return cJSON_ReplaceItemInObjectCaseSensitive(o, seg, value) ? 0 : -1;
            return cJSON_AddItemToObject(o, seg, value) ? 0 : -1;
        }
        cJSON *next = cJSON_GetObjectItemCaseSensitive(o, seg);
        if (!cJSON_IsObject(next)) {
            cJSON *obj = cJSON_CreateObject();
            if (!obj) break;
            int ok = next ? cJSON_ReplaceItemInObjectCaseSensitive(o, seg, obj)
                          : cJSON_AddItemToObject(o, seg, obj);
            if (!ok) {
                cJSON_Delete(obj);
                break;
            }
            next = obj;
        }
        o = next;
        p = dot + 1;
    }
    cJSON_Delete(value);
    return -1;
}

/* Runs body through the job parser; errs receives its errors. Returns its status (0 ok),
 * -1 when out of memory. */
static int check_job(const cJSON *body, api_errors *errs, int *anti_alias) {
    char *text = cJSON_PrintUnformatted(body);
    if (!text) return -1;
    api_request *r = malloc(sizeof *r);
    int st = r ? api_request_parse(text, strlen(text), r, errs) : -1;
    if (st == 0) *anti_alias = r->job.output.anti_alias;
    free(r);
    free(text);
    return st;
}

/* Copies the errors of a job check into e, each at prefix.PATH. */
static void relay(api_errors *e, const api_errors *je, const char *prefix) {
    for (size_t k = 0; k < je->n; k++) {
        const api_error *it = &je->items[k];
        char p[sizeof it->path + 16];
        snprintf(p, sizeof p, it->path[0] ? "%s.%s" : "%s", prefix, it->path);
        api_err_add(e, je->status == 400 ? 400 : 422, p, "%s", it->message);
    }
}

static double rounded(const factor *f, double x) {
    return f->integer ? floor(x + 0.5) : x;
}

/* splitmix64: the stream of the Latin hypercube, the same on every machine. Its k-th draw
 * (k = 1, 2, ...) from state s0 is mix(s0 + k * gamma), so any draw costs O(1). */
static const uint64_t GAMMA = 0x9e3779b97f4a7c15ULL;
static uint64_t mix(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}
static uint64_t splitmix64(uint64_t *s) {
    return mix(*s += GAMMA);
}
static double unit_of(uint64_t z) {
    return (double)(z >> 11) * 0x1.0p-53;
}

/* Point p's coordinate in [0, 1) along factor i of a random design: its stratum and the
 * (p+1)-th position draw after factor i's n - 1 shuffle draws (each factor takes 2n - 1). */
static double unit_at(const api_study *s, size_t p, size_t i) {
    const uint64_t n = s->npoints;
    const uint64_t k = (uint64_t)i * (2 * n - 1) + (n - 1) + (uint64_t)p + 1;
    const double u = unit_of(mix((uint64_t)s->seed + k * GAMMA));
    return ((double)s->stratum[p * s->nf + i] + u) / (double)n;
}

/* ---- parsing ---- */

static int get_count(api_errors *e, const char *path, const cJSON *v, double lo, double hi,
                     double *out) {
    if (!cJSON_IsNumber(v)) {
        api_err_add(e, 400, path, "expected a number, got %s", api_type_name(v));
        return 0;
    }
    double x = v->valuedouble;
    if (!is_integral(x)) {
        api_err_add(e, 422, path, "must be an integer, got %.17g", x);
        return 0;
    }
    if (x < lo || x > hi) {
        api_err_add(e, 422, path, "must be in %.0f..%.0f, got %.17g", lo, hi, x);
        return 0;
    }
    *out = x;
    return 1;
}

static int dup_member(const cJSON *obj, const cJSON *c) {
    for (const cJSON *s = obj->child; s && s != c; s = s->next)
        if (s->string && c->string && !strcmp(s->string, c->string)) return 1;
    return 0;
}

static void parse_factor(api_errors *e, api_study *s, const cJSON *fo, size_t i, int random) {
    char at[64], p[96];
    snprintf(at, sizeof at, "factors[%zu]", i);
    factor *f = &s->f[i];
    if (!cJSON_IsObject(fo)) {
        api_err_add(e, 400, at, "expected an object, got %s", api_type_name(fo));
        return;
    }
    const cJSON *path = NULL, *values = NULL, *from = NULL, *to = NULL, *count = NULL,
                *spacing = NULL;
    for (const cJSON *c = fo->child; c; c = c->next) {
        snprintf(p, sizeof p, "%s.%s", at, c->string ? c->string : "");
        const char *k = c->string ? c->string : "";
        if (dup_member(fo, c))
            api_err_add(e, 400, p, "duplicate member");
        else if (!strcmp(k, "path"))
            path = c;
        else if (!strcmp(k, "values"))
            values = c;
        else if (!strcmp(k, "from"))
            from = c;
        else if (!strcmp(k, "to"))
            to = c;
        else if (!strcmp(k, "count"))
            count = c;
        else if (!strcmp(k, "spacing"))
            spacing = c;
        else
            api_err_add(e, 400, p, "unknown member (path, values, from, to, count, spacing)");
    }
    snprintf(p, sizeof p, "%s.path", at);
    if (!path) {
        api_err_add(e, 422, p, "missing: the job path this factor varies");
        return;
    }
    if (!cJSON_IsString(path)) {
        api_err_add(e, 400, p, "expected a string, got %s", api_type_name(path));
        return;
    }
    if (!strcmp(path->valuestring, "output.anti_alias")) {
        /* a boolean: no range, no spacing, no Latin hypercube; a study compares the chain by
         * two studies (or a baseline body) with it set in base */
        api_err_add(e, 422, p,
                    "output.anti_alias is a boolean, not a numeric factor: set it in base "
                    "(and baseline) instead");
        return;
    }
    if (strlen(path->valuestring) >= sizeof f->path || !known_path(path->valuestring, f)) {
        api_err_add(e, 422, p,
                    "no job parameter at \"%.60s\" (scenario, solver.*, output.*, "
                    "output.noise.snr_db, output.noise.seed, or a params. path of /v1/model)",
                    path->valuestring);
        return;
    }
    snprintf(f->path, sizeof f->path, "%s", path->valuestring);
    f->defect = !strncmp(f->path, "params.defects.", 15);
    for (size_t j = 0; j < i; j++)
        if (!strcmp(s->f[j].path, f->path)) {
            api_err_add(e, 422, p, "factors[%zu] already varies %s", j, f->path);
            return;
        }
    if (values && (from || to || count || spacing)) {
        api_err_add(e, 422, at, "give either values or from/to (with count for a grid), not both");
        return;
    }
    if (values) {
        snprintf(p, sizeof p, "%s.values", at);
        if (!cJSON_IsArray(values)) {
            api_err_add(e, 400, p, "expected an array, got %s", api_type_name(values));
            return;
        }
        size_t n = (size_t)cJSON_GetArraySize(values);
        if (n == 0 || n > API_STUDY_MAX_VALUES) {
            api_err_add(e, 422, p, "must hold 1..%d values, got %zu", API_STUDY_MAX_VALUES, n);
            return;
        }
        int text = f->kind == FK_SCENARIO || f->kind == FK_METHOD;
        if (text)
            f->code = malloc(n);
        else
            f->x = malloc(n * sizeof *f->x);
        if (!f->code && !f->x) {
            api_err_add(e, 422, p, "out of memory");
            return;
        }
        size_t j = 0;
        int bad = 0;
        for (const cJSON *v = values->child; v; v = v->next, j++) {
            snprintf(p, sizeof p, "%s.values[%zu]", at, j);
            if (f->kind == FK_TD && cJSON_IsString(v) && !strcmp(v->valuestring, "balanced")) {
                f->x[j] = NAN;
            } else if (f->kind == FK_TD && !cJSON_IsNumber(v)) {
                api_err_add(e, 400, p, "expected a number or \"balanced\", got %s",
                            api_type_name(v));
                bad = 1;
            } else if (!text && !cJSON_IsNumber(v)) {
                api_err_add(e, 400, p, "expected a number, got %s", api_type_name(v));
                bad = 1;
            } else if (!text && !isfinite(v->valuedouble)) {
                api_err_add(e, 422, p, "must be a finite number");
                bad = 1;
            } else if (!text) {
                f->x[j] = v->valuedouble;
            } else if (!cJSON_IsString(v)) {
                api_err_add(e, 400, p, "expected a string, got %s", api_type_name(v));
                bad = 1;
            } else {
                int c = f->kind == FK_SCENARIO ? dt_scenario_parse(v->valuestring)
                                               : dt_method_parse(v->valuestring);
                if (c < 0) {
                    if (f->kind == FK_SCENARIO)
                        api_err_add(e, 422, p,
                                    "unknown scenario \"%.40s\" (healthy, local, profile or both)",
                                    v->valuestring);
                    else
                        api_err_add(e, 422, p, "unknown method \"%.40s\" (rosenbrock or rk4)",
                                    v->valuestring);
                    bad = 1;
                } else {
                    f->code[j] = (unsigned char)c;
                }
            }
        }
        if (bad) return;
        f->nvalues = n;
        f->levels = n;
        return;
    }
    f->range = 1;
    if (f->kind == FK_SCENARIO || f->kind == FK_METHOD) {
        api_err_add(e, 422, at, "%s takes values, not a range", f->path);
        return;
    }
    int ok = 1;
    const cJSON *ends[2] = {from, to};
    double *dst[2] = {&f->from, &f->to};
    for (int k = 0; k < 2; k++) {
        snprintf(p, sizeof p, "%s.%s", at, k ? "to" : "from");
        if (!ends[k]) {
            api_err_add(e, 422, p, "missing: a factor is values or a range from..to");
            ok = 0;
        } else if (!cJSON_IsNumber(ends[k])) {
            api_err_add(e, 400, p, "expected a number, got %s", api_type_name(ends[k]));
            ok = 0;
        } else if (!isfinite(ends[k]->valuedouble)) {
            api_err_add(e, 422, p, "must be a finite number");
            ok = 0;
        } else {
            *dst[k] = ends[k]->valuedouble;
        }
    }
    if (spacing) {
        snprintf(p, sizeof p, "%s.spacing", at);
        if (!cJSON_IsString(spacing)) {
            api_err_add(e, 400, p, "expected a string, got %s", api_type_name(spacing));
            ok = 0;
        } else if (!strcmp(spacing->valuestring, "log")) {
            f->log = 1;
        } else if (strcmp(spacing->valuestring, "linear")) {
            api_err_add(e, 422, p, "unknown spacing \"%.40s\" (linear or log)",
                        spacing->valuestring);
            ok = 0;
        }
    }
    snprintf(p, sizeof p, "%s.count", at);
    double cnt = 0;
    if (random) {
        if (count)
            api_err_add(e, 422, p,
                        "a random design draws design.samples points in the range: no count");
    } else if (!count) {
        api_err_add(e, 422, p, "missing: the number of levels of the range in a grid");
        ok = 0;
    } else if (get_count(e, p, count, 1, API_STUDY_MAX_VALUES, &cnt)) {
        f->count = (size_t)cnt;
        f->levels = f->count;
    } else {
        ok = 0;
    }
    if (!ok) return;
    if (f->log && (f->from <= 0 || f->to <= 0))
        api_err_add(e, 422, at, "log spacing needs from and to above 0, got %.17g..%.17g", f->from,
                    f->to);
}

size_t api_study_level(const api_study *s, size_t p, size_t i) {
    const factor *f = &s->f[i];
    if (!s->random) return (p / f->stride) % f->levels;
    if (f->range) return SIZE_MAX;
    size_t k = (size_t)(unit_at(s, p, i) * (double)f->nvalues);
    return k >= f->nvalues ? f->nvalues - 1 : k;
}

double api_study_raw(const api_study *s, size_t p, size_t i) {
    const factor *f = &s->f[i];
    if (!f->range) {
        size_t k = api_study_level(s, p, i);
        return f->x ? f->x[k] : (double)f->code[k];
    }
    if (s->random) {
        double u = unit_at(s, p, i);
        double x = f->log ? exp(log(f->from) + u * (log(f->to) - log(f->from)))
                          : f->from + u * (f->to - f->from);
        return rounded(f, x);
    }
    size_t idx = api_study_level(s, p, i);
    if (f->count == 1) return rounded(f, f->from);
    if (idx == f->count - 1) return rounded(f, f->to); /* the end exactly */
    double t = (double)idx / (double)(f->count - 1);
    double x = f->log ? f->from * pow(f->to / f->from, t) : f->from + t * (f->to - f->from);
    return rounded(f, x);
}

/* A value of factor f as JSON (new cJSON): its number, "balanced", or its name. */
static cJSON *value_json(const factor *f, double raw) {
    if (f->kind == FK_SCENARIO) return cJSON_CreateString(dt_scenario_name((dt_scenario)raw));
    if (f->kind == FK_METHOD) return cJSON_CreateString(dt_method_name((dt_method)raw));
    if (isnan(raw)) return cJSON_CreateString("balanced");
    return cJSON_CreateNumber(raw);
}

cJSON *api_study_value(const api_study *s, size_t p, size_t i) {
    return value_json(&s->f[i], api_study_raw(s, p, i));
}

double api_study_value_number(const api_study *s, size_t p, size_t i) {
    return s->f[i].x || s->f[i].range ? api_study_raw(s, p, i) : NAN;
}

/* The base with the values of point p (replicate seed when seed > 0); matched: only those of
 * the factors outside params.defects. (a matched baseline). */
static cJSON *point_body(const api_study *s, const cJSON *base, size_t p, size_t seed,
                         int matched) {
    cJSON *b = cJSON_Duplicate(base, 1);
    if (!b) return NULL;
    for (size_t i = 0; i < s->nf && !(matched && s->single); i++) {
        if (matched && s->f[i].defect) continue;
        cJSON *v = api_study_value(s, p, i);
        if (!v || set_path(b, s->f[i].path, v)) goto oom;
    }
    if (seed) {
        cJSON *v = cJSON_CreateNumber((double)seed);
        if (!v || set_path(b, "output.noise.seed", v)) goto oom;
    }
    return b;
oom:
    cJSON_Delete(b);
    return NULL;
}

/* Whether a job body carries output.noise. */
static int has_noise(const cJSON *body) {
    const cJSON *o = cJSON_GetObjectItemCaseSensitive(body, "output");
    return cJSON_IsObject(o) && cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(o, "noise"));
}

/* Latin hypercube: for each factor an independent random permutation of the strata (n - 1
 * draws of the stream), then n draws for the positions inside the strata, read by unit_at. */
static int make_lhs(api_study *s) {
    size_t n = s->npoints;
    s->stratum = malloc((n * (s->nf ? s->nf : 1)) * sizeof *s->stratum);
    if (!s->stratum) return -1;
    uint64_t st = (uint64_t)s->seed;
    for (size_t i = 0; i < s->nf; i++) {
        uint32_t *col = s->stratum + i; /* column i, stride nf */
        for (size_t k = 0; k < n; k++)
            col[k * s->nf] = (uint32_t)k;
        for (size_t k = n; k > 1; k--) {
            size_t r = (size_t)(splitmix64(&st) % k);
            uint32_t t = col[(k - 1) * s->nf];
            col[(k - 1) * s->nf] = col[r * s->nf];
            col[r * s->nf] = t;
        }
        st += (uint64_t)n * GAMMA; /* the n position draws of unit_at */
    }
    return 0;
}

static void parse_design(api_errors *e, api_study *s, const cJSON *d, size_t max_jobs) {
    s->seed = 1;
    if (!d) return;
    if (!cJSON_IsObject(d)) {
        api_err_add(e, 400, "design", "expected an object, got %s", api_type_name(d));
        return;
    }
    const cJSON *kind = NULL, *samples = NULL, *seed = NULL;
    for (const cJSON *c = d->child; c; c = c->next) {
        char p[96];
        snprintf(p, sizeof p, "design.%s", c->string ? c->string : "");
        const char *k = c->string ? c->string : "";
        if (dup_member(d, c))
            api_err_add(e, 400, p, "duplicate member");
        else if (!strcmp(k, "kind"))
            kind = c;
        else if (!strcmp(k, "samples"))
            samples = c;
        else if (!strcmp(k, "seed"))
            seed = c;
        else
            api_err_add(e, 400, p, "unknown member (kind, samples, seed)");
    }
    if (kind && !cJSON_IsString(kind)) {
        api_err_add(e, 400, "design.kind", "expected a string, got %s", api_type_name(kind));
        return;
    }
    if (kind && !strcmp(kind->valuestring, "random"))
        s->random = 1;
    else if (kind && strcmp(kind->valuestring, "grid")) {
        api_err_add(e, 422, "design.kind", "unknown design \"%.40s\" (grid or random)",
                    kind->valuestring);
        return;
    }
    double x;
    if (s->random) {
        if (!samples)
            api_err_add(e, 422, "design.samples", "missing: the points of a random design");
        else if (get_count(e, "design.samples", samples, 1, (double)max_jobs, &x))
            s->samples = (size_t)x;
        if (seed && get_count(e, "design.seed", seed, 0, 9007199254740992.0, &x)) s->seed = x;
    } else {
        if (samples) api_err_add(e, 422, "design.samples", "a grid has no samples (random has)");
        if (seed) api_err_add(e, 422, "design.seed", "a grid has no seed (random has)");
    }
}

/* Parses body; trusted (api_study_load): no check of a job, a value or a point, no limit. */
static int parse(const char *body, size_t len, const api_study_opts *o, int trusted,
                 api_study **out, api_errors *errs) {
    api_errors local;
    if (!errs) errs = &local;
    api_errs_init(errs);
    *out = NULL;
    size_t max_jobs = trusted            ? SIZE_MAX
                      : o && o->max_jobs ? o->max_jobs
                                         : API_STUDY_DEFAULT_MAX_JOBS;
    cJSON *root = api_body_parse(body, len, errs);
    if (!root) goto done;
    api_study *s = calloc(1, sizeof *s);
    if (!s) {
        api_err_add(errs, 422, "", "out of memory");
        goto done;
    }
    s->replicates = 1;
    if (!cJSON_IsObject(root)) {
        api_err_add(errs, 400, "", "the body must be a JSON object, got %s", api_type_name(root));
        goto fail;
    }
    const cJSON *base = NULL, *factors = NULL, *design = NULL, *reps = NULL, *baseline = NULL,
                *keep = NULL, *label = NULL, *baselines = NULL;
    for (const cJSON *c = root->child; c; c = c->next) {
        const char *k = c->string ? c->string : "";
        if (dup_member(root, c))
            api_err_add(errs, 400, k, "duplicate member");
        else if (!strcmp(k, "base"))
            base = c;
        else if (!strcmp(k, "factors"))
            factors = c;
        else if (!strcmp(k, "design"))
            design = c;
        else if (!strcmp(k, "replicates"))
            reps = c;
        else if (!strcmp(k, "baseline"))
            baseline = c;
        else if (!strcmp(k, "keep"))
            keep = c;
        else if (!strcmp(k, "label"))
            label = c;
        else if (!strcmp(k, "baselines"))
            baselines = c;
        else
            api_err_add(errs, 400, k,
                        "unknown member (base, factors, design, replicates, baseline, baselines, "
                        "keep, label)");
    }
    /* "matched" (the default) or "single"; a stored input without it was stored before
     * matched baselines: one baseline, as its jobs were made */
    if (baselines && !cJSON_IsString(baselines))
        api_err_add(errs, 400, "baselines", "expected a string, got %s", api_type_name(baselines));
    else if (baselines && !strcmp(baselines->valuestring, "single"))
        s->single = 1;
    else if (baselines && strcmp(baselines->valuestring, "matched"))
        api_err_add(errs, 422, "baselines", "unknown baselines \"%.40s\" (matched or single)",
                    baselines->valuestring);
    else if (!baselines && trusted)
        s->single = 1;
    /* base and baseline: job bodies. */
    const cJSON *jobs[2] = {base, baseline};
    const char *names[2] = {"base", "baseline"};
    int aa[2] = {-1, -1}; /* output.anti_alias of each, when it parsed */
    for (int k = 0; k < 2; k++) {
        if (!jobs[k]) continue;
        if (!cJSON_IsObject(jobs[k])) {
            api_err_add(errs, 400, names[k], "expected a job object, got %s",
                        api_type_name(jobs[k]));
            continue;
        }
        if (trusted) continue;
        api_errors *je = malloc(sizeof *je);
        if (!je || check_job(jobs[k], je, &aa[k]) < 0)
            api_err_add(errs, 422, names[k], "out of memory");
        else
            relay(errs, je, names[k]);
        free(je);
    }
    /* every point is compared with its matched baseline: both through one measurement chain */
    if (baseline && aa[1] >= 0 && aa[1] != (base ? aa[0] : 1) && (!base || aa[0] >= 0))
        api_err_add(errs, 422, "baseline.output.anti_alias",
                    "%s, but base's is %s: a point-sampled and an anti-aliased record are not "
                    "comparable (DIAGNOSTICS.md 8); set the same in both",
                    aa[1] ? "true" : "false", aa[1] ? "false" : "true");
    s->base = base && cJSON_IsObject(base) ? cJSON_Duplicate(base, 1) : cJSON_CreateObject();
    if (baseline && cJSON_IsObject(baseline)) {
        s->baseline = cJSON_Duplicate(baseline, 1);
    } else if (s->base && (s->baseline = cJSON_Duplicate(s->base, 1))) {
        /* the base with both defects off */
        if (set_path(s->baseline, "params.defects.local", cJSON_CreateNull()) ||
            set_path(s->baseline, "params.defects.profile", cJSON_CreateNull())) {
            cJSON_Delete(s->baseline);
            s->baseline = NULL;
        }
    }
    if (!s->base || !s->baseline) {
        api_err_add(errs, 422, "", "out of memory");
        goto fail;
    }
    if (label) {
        if (!cJSON_IsString(label))
            api_err_add(errs, 400, "label", "expected a string, got %s", api_type_name(label));
        else if (strlen(label->valuestring) >= sizeof s->label)
            api_err_add(errs, 422, "label", "longer than %zu bytes", sizeof s->label - 1);
        else
            snprintf(s->label, sizeof s->label, "%s", label->valuestring);
    }
    double x;
    if (reps && get_count(errs, "replicates", reps, 1, API_STUDY_MAX_REPLICATES, &x))
        s->replicates = (size_t)x;
    if (keep) {
        const cJSON *sig = cJSON_IsObject(keep) ? keep->child : NULL;
        if (!cJSON_IsObject(keep))
            api_err_add(errs, 400, "keep", "expected an object, got %s", api_type_name(keep));
        for (; sig; sig = sig->next) {
            if (!sig->string || strcmp(sig->string, "signals")) {
                char p[96];
                snprintf(p, sizeof p, "keep.%s", sig->string ? sig->string : "");
                api_err_add(errs, 400, p, "unknown member (signals)");
                continue;
            }
            if (!cJSON_IsArray(sig)) {
                api_err_add(errs, 400, "keep.signals", "expected an array of signal names, got %s",
                            api_type_name(sig));
                continue;
            }
            size_t j = 0;
            for (const cJSON *n = sig->child; n; n = n->next, j++) {
                char p[48];
                snprintf(p, sizeof p, "keep.signals[%zu]", j);
                int idx = cJSON_IsString(n) ? dt_signal_find(n->valuestring) : -1;
                if (!cJSON_IsString(n))
                    api_err_add(errs, 400, p, "expected a string, got %s", api_type_name(n));
                else if (idx < 0)
                    api_err_add(errs, 422, p,
                                "no signal named \"%.40s\" (GET /v1/model lists them)",
                                n->valuestring);
                else
                    s->keep |= (uint64_t)1 << idx;
            }
        }
    }
    parse_design(errs, s, design, max_jobs);
    if (factors && !cJSON_IsArray(factors)) {
        api_err_add(errs, 400, "factors", "expected an array, got %s", api_type_name(factors));
    } else if (factors) {
        size_t n = (size_t)cJSON_GetArraySize(factors);
        if (n > API_STUDY_MAX_FACTORS) {
            api_err_add(errs, 422, "factors", "at most %d factors, got %zu", API_STUDY_MAX_FACTORS,
                        n);
        } else {
            size_t i = 0;
            for (const cJSON *fo = factors->child; fo; fo = fo->next, i++)
                parse_factor(errs, s, fo, i, s->random);
            s->nf = n;
        }
    }
    if (errs->status) goto fail;
    /* Replicates are noise seeds: they need noise, and a seed factor would fight them. */
    int noise_factor = 0;
    for (size_t i = 0; i < s->nf; i++)
        if (!strcmp(s->f[i].path, "output.noise.snr_db")) noise_factor = 1;
    for (size_t i = 0; i < s->nf && !trusted; i++) {
        if (strcmp(s->f[i].path, "output.noise.seed")) continue;
        if (s->replicates > 1)
            api_err_add(errs, 422, "replicates",
                        "replicates set output.noise.seed to 1..%zu; factors[%zu] varies it too",
                        s->replicates, i);
        else if (!noise_factor && !has_noise(s->base)) {
            char p[48];
            snprintf(p, sizeof p, "factors[%zu].path", i);
            api_err_add(errs, 422, p,
                        "a noise seed needs noise: give base an output.noise (with snr_db) or "
                        "vary output.noise.snr_db too");
        }
    }
    if (!trusted && s->replicates > 1 && !noise_factor && !has_noise(s->base))
        api_err_add(errs, 422, "replicates",
                    "replicates repeat each point with noise seeds 1..k: give base an "
                    "output.noise (or vary output.noise.snr_db)");
    if (errs->status) goto fail;
    for (size_t i = 0; i < s->nf && !trusted; i++)
        api_study_check_values(errs, s, i);
    if (errs->status) goto fail;
    /* The size of the design against the job limit, without overflow: points x levels fits
     * under max_jobs exactly when points <= max_jobs / levels. */
    size_t points = 1;
    if (s->random) points = s->samples;
    for (size_t i = 0; !s->random && i < s->nf; i++) {
        if (points > max_jobs / s->f[i].levels) {
            points = SIZE_MAX;
            break;
        }
        points *= s->f[i].levels;
    }
    for (size_t i = s->nf, stride = 1; !s->random && points != SIZE_MAX && i-- > 0;) {
        s->f[i].stride = stride;
        stride *= s->f[i].levels;
    }
    /* The matched baselines: a grid's full factorial of its non-defect factors (strides as
     * the design's), a random design's points when one factor is not a defect. */
    size_t ncomb = 1;
    int matched = 0;
    for (size_t i = s->nf; points != SIZE_MAX && !s->single && i-- > 0;) {
        if (s->f[i].defect) continue;
        matched = 1;
        s->f[i].cstride = ncomb;
        if (!s->random) ncomb *= s->f[i].levels; /* <= points: no overflow */
    }
    if (s->random && matched) ncomb = points;
    const size_t nrep = s->replicates;
    if (points > max_jobs || ncomb > max_jobs || points > SIZE_MAX / (2 * nrep) ||
        (points + ncomb) * nrep > max_jobs) {
        if (points == SIZE_MAX || points > SIZE_MAX / (2 * nrep))
            api_err_add(errs, 422, s->random ? "design.samples" : "factors",
                        "the study expands into more than %zu jobs ((points + matched "
                        "baselines) x replicates), the limit of this server",
                        max_jobs);
        else
            api_err_add(errs, 422, s->random ? "design.samples" : "factors",
                        "the study would need %zu jobs ((%zu points + %zu matched baselines) x "
                        "%zu replicates), over this server's limit of %zu",
                        (points + ncomb) * nrep, points, ncomb, nrep, max_jobs);
        goto fail;
    }
    s->npoints = points;
    s->ncomb = ncomb;
    if (s->random && (points > UINT32_MAX || make_lhs(s))) {
        api_err_add(errs, 422, "design", "out of memory");
        goto fail;
    }
    if (!trusted && s->replicates > 1 && !has_noise(s->baseline))
        api_err_add(errs, 422, "baseline",
                    "replicates need noise in the baseline too: give it an output.noise");
    if (errs->status) goto fail;
    if (!trusted) api_study_check_points(errs, s, o);
    if (errs->status) goto fail;
    cJSON_Delete(root);
    *out = s;
    api_errs_finish(errs);
    return 0;
fail:
    api_study_free(s);
done:
    cJSON_Delete(root);
    if (!errs->status) errs->status = 422;
    api_errs_finish(errs);
    return errs->status;
}

int api_study_parse_opts(const char *body, size_t len, const api_study_opts *o, api_study **out,
                         api_errors *errs) {
    return parse(body, len, o, 0, out, errs);
}

int api_study_parse(const char *body, size_t len, size_t max_jobs, api_study **out,
                    api_errors *errs) {
    api_study_opts o = {.max_jobs = max_jobs ? max_jobs : 1};
    return parse(body, len, &o, 0, out, errs);
}

int api_study_load(const char *input, size_t len, api_study **out, api_errors *errs) {
    return parse(input, len, NULL, 1, out, errs);
}

void api_study_free(api_study *s) {
    if (!s) return;
    for (size_t i = 0; i < API_STUDY_MAX_FACTORS; i++) {
        free(s->f[i].x);
        free(s->f[i].code);
    }
    cJSON_Delete(s->base);
    cJSON_Delete(s->baseline);
    free(s->stratum);
    free(s);
}

size_t api_study_points(const api_study *s) {
    return s->npoints;
}
size_t api_study_replicates(const api_study *s) {
    return s->replicates;
}
size_t api_study_jobs(const api_study *s) {
    return s->npoints * s->replicates;
}
size_t api_study_nfactors(const api_study *s) {
    return s->nf;
}
const char *api_study_factor_path(const api_study *s, size_t i) {
    return s->f[i].path;
}
int api_study_factor_numeric(const api_study *s, size_t i) {
    return s->f[i].kind == FK_NUM || s->f[i].kind == FK_TD;
}
uint64_t api_study_keep_signals(const api_study *s) {
    return s->keep;
}
const char *api_study_label(const api_study *s) {
    return s->label;
}

size_t api_study_combinations(const api_study *s) {
    return s->ncomb;
}
size_t api_study_baselines(const api_study *s) {
    return s->ncomb * s->replicates;
}
int api_study_factor_defect(const api_study *s, size_t i) {
    return s->f[i].defect || s->single;
}

size_t api_study_matched(const api_study *s, size_t p) {
    if (s->ncomb <= 1) return 0;
    if (s->random) return p;
    size_t c = 0;
    for (size_t i = 0; i < s->nf; i++)
        if (!s->f[i].defect) c += api_study_level(s, p, i) * s->f[i].cstride;
    return c;
}

size_t api_study_combination_point(const api_study *s, size_t c) {
    if (s->ncomb <= 1) return 0;
    if (s->random) return c;
    size_t p = 0;
    for (size_t i = 0; i < s->nf; i++)
        if (!s->f[i].defect) p += (c / s->f[i].cstride) % s->f[i].levels * s->f[i].stride;
    return p;
}

cJSON *api_study_job_body(const api_study *s, size_t j) {
    size_t p = j / s->replicates, r = j % s->replicates;
    return point_body(s, s->base, p, s->replicates > 1 ? r + 1 : 0, 0);
}

cJSON *api_study_baseline_body(const api_study *s, size_t b) {
    size_t c = b / s->replicates, r = b % s->replicates;
    return point_body(s, s->baseline, api_study_combination_point(s, c),
                      s->replicates > 1 ? r + 1 : 0, 1);
}

cJSON *api_study_to_json(const api_study *s) {
    cJSON *o = cJSON_CreateObject(), *fs = cJSON_CreateArray();
    if (!o || !fs) goto oom;
    cJSON_AddItemToObject(o, "base", cJSON_Duplicate(s->base, 1));
    cJSON_AddItemToObject(o, "factors", fs);
    for (size_t i = 0; i < s->nf; i++) {
        const factor *f = &s->f[i];
        cJSON *fo = cJSON_CreateObject();
        if (!fo) goto oom;
        cJSON_AddItemToArray(fs, fo);
        cJSON_AddStringToObject(fo, "path", f->path);
        if (!f->range) {
            cJSON *vs = cJSON_AddArrayToObject(fo, "values");
            if (!vs) goto oom;
            for (size_t j = 0; j < f->nvalues; j++) {
                cJSON *v = value_json(f, f->x ? f->x[j] : (double)f->code[j]);
                if (!v) goto oom;
                cJSON_AddItemToArray(vs, v);
            }
            continue;
        }
        cJSON_AddNumberToObject(fo, "from", f->from);
        cJSON_AddNumberToObject(fo, "to", f->to);
        if (!s->random) cJSON_AddNumberToObject(fo, "count", (double)f->count);
        cJSON_AddStringToObject(fo, "spacing", f->log ? "log" : "linear");
    }
    cJSON *d = cJSON_AddObjectToObject(o, "design");
    if (!d) goto oom;
    cJSON_AddStringToObject(d, "kind", s->random ? "random" : "grid");
    if (s->random) {
        cJSON_AddNumberToObject(d, "samples", (double)s->samples);
        cJSON_AddNumberToObject(d, "seed", s->seed);
    }
    cJSON_AddNumberToObject(o, "replicates", (double)s->replicates);
    cJSON_AddItemToObject(o, "baseline", cJSON_Duplicate(s->baseline, 1));
    cJSON *keep = cJSON_AddObjectToObject(o, "keep");
    cJSON *names = keep ? cJSON_AddArrayToObject(keep, "signals") : NULL;
    if (!names) goto oom;
    const dt_signal_info *tab = dt_signal_table();
    for (int k = 0; k < DT_NSIGNALS; k++)
        if (s->keep >> k & 1) cJSON_AddItemToArray(names, cJSON_CreateString(tab[k].name));
    cJSON_AddStringToObject(o, "baselines", s->single ? "single" : "matched");
    cJSON_AddStringToObject(o, "label", s->label);
    return o;
oom:
    cJSON_Delete(o);
    if (!o) cJSON_Delete(fs);
    return NULL;
}
