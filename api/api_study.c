/* Study bodies: parse, validate, expand by index (api_study.h has the design).
 *
 * Validation runs in the order a user reads the errors: the structure of the body (400 for
 * unknown members and wrong types, as for jobs), then the base and baseline as jobs (their
 * errors prefixed "base." / "baseline."), then every factor value set into the base, as a
 * job (errors at factors[i].values[j], factors[i].from, ...), then the size of the design
 * against the job limit, then every point of the design. A factor's value is set at its path
 * in a copy of the base, objects created on the way; a defect switched off (null) in the base
 * is switched on by a factor under it, with its other members at their defaults. */
#include "api_study.h"
#include "api_internal.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char path[128];
    int range;          /* 1: from/to/count/spacing; 0: values */
    int log, numeric, integer;
    cJSON *values;      /* owned array (values kind) */
    size_t nvalues;
    double from, to;
    size_t count;       /* grid levels of a range */
    size_t levels;      /* grid levels: nvalues or count */
} factor;

struct api_study {
    cJSON *base, *baseline; /* owned job bodies */
    int baseline_given;
    factor f[API_STUDY_MAX_FACTORS];
    size_t nf;
    int random;
    size_t samples;
    double seed;
    size_t replicates;
    uint64_t keep;
    char label[256];
    size_t npoints;
    double *unit; /* random design: npoints x nf coordinates in [0, 1), stratified */
};

/* ---- small helpers ---- */

static int is_integral(double x) { return isfinite(x) && x == floor(x); }

/* The factor paths a study may vary: the scenario, every parameter, the solver and output
 * numbers, the noise level and seed. Sets *numeric and *integer. 0 when unknown. */
static int known_path(const char *path, int *numeric, int *integer) {
    static const struct { const char *path; int numeric, integer; } extra[] = {
        {"scenario", 0, 0},          {"solver.method", 0, 0},
        {"solver.rtol", 1, 0},       {"solver.atol", 1, 0},
        {"solver.step", 1, 0},       {"solver.max_steps", 1, 1},
        {"output.duration", 1, 0},   {"output.discard", 1, 0},
        {"output.sample_rate", 1, 0}, {"output.noise.snr_db", 1, 0},
        {"output.noise.seed", 1, 1},
    };
    for (size_t i = 0; i < sizeof extra / sizeof extra[0]; i++)
        if (!strcmp(path, extra[i].path)) {
            *numeric = extra[i].numeric;
            *integer = extra[i].integer;
            return 1;
        }
    if (strncmp(path, "params.", 7)) return 0;
    const dt_param_info *p = dt_param_find(path + 7);
    if (!p) return 0;
    *numeric = 1;
    *integer = p->kind == DT_INT;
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
static int check_job(const cJSON *body, api_errors *errs) {
    char *text = cJSON_PrintUnformatted(body);
    if (!text) return -1;
    api_request r;
    int st = api_request_parse(text, strlen(text), &r, errs);
    free(text);
    return st;
}

/* Copies the errors of a job check into e: an error at own_path becomes one at at; any other
 * one "at: with this value, PATH: message". prefix != NULL: every error as prefix.PATH. */
static void relay(api_errors *e, const api_errors *je, const char *own_path, const char *at,
                  const char *prefix) {
    for (size_t k = 0; k < je->n; k++) {
        const api_error *it = &je->items[k];
        int st = je->status == 400 ? 400 : 422;
        if (prefix) {
            char p[sizeof it->path + 16];
            snprintf(p, sizeof p, it->path[0] ? "%s.%s" : "%s", prefix, it->path);
            api_err_add(e, st, p, "%s", it->message);
        } else if (own_path && !strcmp(it->path, own_path)) {
            api_err_add(e, 422, at, "%s", it->message);
        } else {
            api_err_add(e, 422, at, "with this value, %s: %s", it->path[0] ? it->path : "the job",
                        it->message);
        }
    }
}

static cJSON *number_value(const factor *f, double x) {
    if (f->integer) x = floor(x + 0.5);
    return cJSON_CreateNumber(x);
}

/* splitmix64: the stream of the Latin hypercube, the same on every machine. */
static uint64_t splitmix64(uint64_t *s) {
    uint64_t z = (*s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}
static double unit_draw(uint64_t *s) { return (double)(splitmix64(s) >> 11) * 0x1.0p-53; }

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
        if (dup_member(fo, c)) api_err_add(e, 400, p, "duplicate member");
        else if (!strcmp(k, "path")) path = c;
        else if (!strcmp(k, "values")) values = c;
        else if (!strcmp(k, "from")) from = c;
        else if (!strcmp(k, "to")) to = c;
        else if (!strcmp(k, "count")) count = c;
        else if (!strcmp(k, "spacing")) spacing = c;
        else api_err_add(e, 400, p, "unknown member (path, values, from, to, count, spacing)");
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
    if (strlen(path->valuestring) >= sizeof f->path ||
        !known_path(path->valuestring, &f->numeric, &f->integer)) {
        api_err_add(e, 422, p,
                    "no job parameter at \"%.60s\" (scenario, solver.*, output.*, "
                    "output.noise.snr_db, output.noise.seed, or a params. path of /v1/model)",
                    path->valuestring);
        return;
    }
    snprintf(f->path, sizeof f->path, "%s", path->valuestring);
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
        size_t j = 0;
        int bad = 0;
        for (const cJSON *v = values->child; v; v = v->next, j++) {
            snprintf(p, sizeof p, "%s.values[%zu]", at, j);
            if (f->numeric && !cJSON_IsNumber(v)) {
                api_err_add(e, 400, p, "expected a number, got %s", api_type_name(v));
                bad = 1;
            } else if (f->numeric && !isfinite(v->valuedouble)) {
                api_err_add(e, 422, p, "must be a finite number");
                bad = 1;
            } else if (!f->numeric && !cJSON_IsString(v)) {
                api_err_add(e, 400, p, "expected a string, got %s", api_type_name(v));
                bad = 1;
            }
        }
        if (bad) return;
        f->values = cJSON_Duplicate(values, 1);
        f->nvalues = n;
        f->levels = n;
        return;
    }
    f->range = 1;
    if (!f->numeric) {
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
        api_err_add(e, 422, at, "log spacing needs from and to above 0, got %.17g..%.17g",
                    f->from, f->to);
}

/* Value of factor i at point p (new cJSON). */
cJSON *api_study_value(const api_study *s, size_t p, size_t i) {
    const factor *f = &s->f[i];
    if (s->random) {
        double u = s->unit[p * s->nf + i];
        if (!f->range) {
            size_t k = (size_t)(u * (double)f->nvalues);
            if (k >= f->nvalues) k = f->nvalues - 1;
            return cJSON_Duplicate(cJSON_GetArrayItem(f->values, (int)k), 1);
        }
        double x = f->log ? exp(log(f->from) + u * (log(f->to) - log(f->from)))
                          : f->from + u * (f->to - f->from);
        return number_value(f, x);
    }
    size_t stride = 1;
    for (size_t k = i + 1; k < s->nf; k++) stride *= s->f[k].levels;
    size_t idx = (p / stride) % f->levels;
    if (!f->range) return cJSON_Duplicate(cJSON_GetArrayItem(f->values, (int)idx), 1);
    if (f->count == 1) return number_value(f, f->from);
    double t = (double)idx / (double)(f->count - 1);
    double x = f->log ? f->from * pow(f->to / f->from, t) : f->from + t * (f->to - f->from);
    if (idx == f->count - 1) x = f->to; /* the end exactly */
    return number_value(f, x);
}

double api_study_value_number(const api_study *s, size_t p, size_t i) {
    cJSON *v = api_study_value(s, p, i);
    double x = cJSON_IsNumber(v) ? v->valuedouble : NAN;
    cJSON_Delete(v);
    return x;
}

/* The base with the values of point p (replicate seed when seed > 0). */
static cJSON *point_body(const api_study *s, const cJSON *base, size_t p, size_t seed) {
    cJSON *b = cJSON_Duplicate(base, 1);
    if (!b) return NULL;
    for (size_t i = 0; i < s->nf && p != (size_t)-1; i++) {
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

/* Every value of every factor, set into the base, must make a valid job. */
static void check_values(api_errors *e, api_study *s) {
    for (size_t i = 0; i < s->nf; i++) {
        factor *f = &s->f[i];
        size_t n = f->range ? 2 : f->nvalues;
        for (size_t j = 0; j < n && e->n < API_MAX_ERRORS; j++) {
            char at[64];
            cJSON *v;
            if (f->range) {
                snprintf(at, sizeof at, "factors[%zu].%s", i, j ? "to" : "from");
                v = number_value(f, j ? f->to : f->from);
            } else {
                snprintf(at, sizeof at, "factors[%zu].values[%zu]", i, j);
                v = cJSON_Duplicate(cJSON_GetArrayItem(f->values, (int)j), 1);
            }
            cJSON *b = cJSON_Duplicate(s->base, 1);
            api_errors je;
            if (!b || !v || set_path(b, f->path, v) || check_job(b, &je) < 0) {
                if (!b || !v) cJSON_Delete(v);
                cJSON_Delete(b);
                api_err_add(e, 422, at, "out of memory while checking this value");
                return;
            }
            cJSON_Delete(b);
            relay(e, &je, f->path, at, NULL);
        }
    }
}

/* Reports the first problem of job body b (a point described by vals) at "factors (what)". */
static int report_point(api_errors *e, cJSON *b, const char *what, const char *vals) {
    api_errors je;
    if (!b || check_job(b, &je) < 0) {
        cJSON_Delete(b);
        api_err_add(e, 422, "factors", "out of memory while checking the design");
        return -1;
    }
    cJSON_Delete(b);
    if (!je.status) return 0;
    char at[64];
    snprintf(at, sizeof at, "factors (%s)", what);
    api_err_add(e, 422, at, "the job at %s is invalid: %s: %s", vals,
                je.items[0].path[0] ? je.items[0].path : "body", je.items[0].message);
    return 1;
}

/* "path=value, ..." of the values v[nf] into buf. */
static void describe(const api_study *s, cJSON *const *v, char *buf, size_t cap) {
    buf[0] = 0;
    for (size_t i = 0; i < s->nf; i++) {
        char *t = v[i] ? cJSON_PrintUnformatted(v[i]) : NULL;
        size_t l = strlen(buf);
        snprintf(buf + l, cap - l, "%s%s=%s", i ? ", " : "", s->f[i].path, t ? t : "?");
        free(t);
    }
}

/* Combinations of values that only together break a job (a tooth factor against a Z12
 * factor, discard against duration). Up to EXHAUSTIVE points every point is checked. Beyond,
 * the corners of the design's box: each numeric factor at its least and greatest value, every
 * value of a string factor. That covers every point because each cross-field rule of the
 * model (tooth < Z12, width * contact ratio < Z12, Tp below what the clutch holds, discard <
 * duration, at least 2 kept samples) is monotone in each parameter, and each value alone was
 * checked. */
enum { EXHAUSTIVE = 2000, MAX_CORNERS = 4096 };
static void check_points(api_errors *e, const api_study *s) {
    cJSON *v[API_STUDY_MAX_FACTORS] = {0};
    char vals[200], what[48];
    size_t seed = s->replicates > 1 ? 1 : 0;
    if (s->npoints <= EXHAUSTIVE) {
        int reported = 0;
        for (size_t p = 0; p < s->npoints && reported < 8; p++) {
            for (size_t i = 0; i < s->nf; i++) v[i] = api_study_value(s, p, i);
            describe(s, v, vals, sizeof vals);
            for (size_t i = 0; i < s->nf; i++) cJSON_Delete(v[i]);
            snprintf(what, sizeof what, "point %zu", p);
            int r = report_point(e, point_body(s, s->base, p, seed), what, vals);
            if (r < 0) return;
            reported += r;
        }
        return;
    }
    /* corner levels of each factor: [lo, hi] (numeric) or every value (string) */
    size_t nlev[API_STUDY_MAX_FACTORS], total = 1;
    for (size_t i = 0; i < s->nf; i++) {
        nlev[i] = s->f[i].numeric ? 2 : s->f[i].nvalues;
        total = total > MAX_CORNERS / nlev[i] ? MAX_CORNERS + 1 : total * nlev[i];
    }
    if (total > MAX_CORNERS) total = MAX_CORNERS; /* 8 factors of 2 levels are 256 */
    for (size_t c = 0; c < total; c++) {
        cJSON *b = cJSON_Duplicate(s->base, 1);
        size_t rest = c;
        for (size_t i = s->nf; i-- > 0;) {
            const factor *f = &s->f[i];
            size_t k = rest % nlev[i];
            rest /= nlev[i];
            if (!f->numeric) {
                v[i] = cJSON_Duplicate(cJSON_GetArrayItem(f->values, (int)k), 1);
            } else if (f->range) {
                double lo = f->from < f->to ? f->from : f->to, hi = f->from < f->to ? f->to : f->from;
                v[i] = number_value(f, k ? hi : lo);
            } else {
                double lo = INFINITY, hi = -INFINITY;
                for (const cJSON *x = f->values->child; x; x = x->next) {
                    if (x->valuedouble < lo) lo = x->valuedouble;
                    if (x->valuedouble > hi) hi = x->valuedouble;
                }
                v[i] = cJSON_CreateNumber(k ? hi : lo);
            }
        }
        describe(s, v, vals, sizeof vals);
        for (size_t i = 0; i < s->nf; i++) {
            if (b && v[i] && !set_path(b, s->f[i].path, v[i])) continue;
            if (!b || !v[i]) cJSON_Delete(v[i]);
            for (size_t k = i + 1; k < s->nf; k++) cJSON_Delete(v[k]);
            cJSON_Delete(b);
            b = NULL;
            break;
        }
        if (b && seed) {
            cJSON *sv = cJSON_CreateNumber(1);
            if (!sv || set_path(b, "output.noise.seed", sv)) {
                cJSON_Delete(b);
                b = NULL;
            }
        }
        snprintf(what, sizeof what, "corner %zu of the design", c);
        if (report_point(e, b, what, vals)) return;
    }
}

/* Latin hypercube: for each factor an independent random permutation of the strata. */
static int make_lhs(api_study *s) {
    size_t n = s->npoints;
    s->unit = malloc((n * (s->nf ? s->nf : 1)) * sizeof *s->unit);
    size_t *perm = malloc(n * sizeof *perm);
    if (!s->unit || !perm) {
        free(perm);
        return -1;
    }
    uint64_t st = (uint64_t)s->seed;
    for (size_t i = 0; i < s->nf; i++) {
        for (size_t k = 0; k < n; k++) perm[k] = k;
        for (size_t k = n; k > 1; k--) {
            size_t r = (size_t)(splitmix64(&st) % k);
            size_t t = perm[k - 1];
            perm[k - 1] = perm[r];
            perm[r] = t;
        }
        for (size_t k = 0; k < n; k++)
            s->unit[k * s->nf + i] = ((double)perm[k] + unit_draw(&st)) / (double)n;
    }
    free(perm);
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
        if (dup_member(d, c)) api_err_add(e, 400, p, "duplicate member");
        else if (!strcmp(k, "kind")) kind = c;
        else if (!strcmp(k, "samples")) samples = c;
        else if (!strcmp(k, "seed")) seed = c;
        else api_err_add(e, 400, p, "unknown member (kind, samples, seed)");
    }
    if (kind && !cJSON_IsString(kind)) {
        api_err_add(e, 400, "design.kind", "expected a string, got %s", api_type_name(kind));
        return;
    }
    if (kind && !strcmp(kind->valuestring, "random")) s->random = 1;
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

int api_study_parse(const char *body, size_t len, size_t max_jobs, api_study **out,
                    api_errors *errs) {
    api_errors local;
    if (!errs) errs = &local;
    api_errs_init(errs);
    *out = NULL;
    if (max_jobs < 1) max_jobs = 1;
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
                *keep = NULL, *label = NULL;
    for (const cJSON *c = root->child; c; c = c->next) {
        const char *k = c->string ? c->string : "";
        if (dup_member(root, c)) api_err_add(errs, 400, k, "duplicate member");
        else if (!strcmp(k, "base")) base = c;
        else if (!strcmp(k, "factors")) factors = c;
        else if (!strcmp(k, "design")) design = c;
        else if (!strcmp(k, "replicates")) reps = c;
        else if (!strcmp(k, "baseline")) baseline = c;
        else if (!strcmp(k, "keep")) keep = c;
        else if (!strcmp(k, "label")) label = c;
        else
            api_err_add(errs, 400, k,
                        "unknown member (base, factors, design, replicates, baseline, keep, label)");
    }
    /* base and baseline: job bodies. */
    const cJSON *jobs[2] = {base, baseline};
    const char *names[2] = {"base", "baseline"};
    for (int k = 0; k < 2; k++) {
        if (!jobs[k]) continue;
        if (!cJSON_IsObject(jobs[k])) {
            api_err_add(errs, 400, names[k], "expected a job object, got %s",
                        api_type_name(jobs[k]));
            continue;
        }
        api_errors je;
        if (check_job(jobs[k], &je) < 0) api_err_add(errs, 422, names[k], "out of memory");
        relay(errs, &je, NULL, NULL, names[k]);
    }
    s->base = base && cJSON_IsObject(base) ? cJSON_Duplicate(base, 1) : cJSON_CreateObject();
    if (baseline && cJSON_IsObject(baseline)) {
        s->baseline = cJSON_Duplicate(baseline, 1);
        s->baseline_given = 1;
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
        else snprintf(s->label, sizeof s->label, "%s", label->valuestring);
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
                    api_err_add(errs, 422, p, "no signal named \"%.40s\" (GET /v1/model lists them)",
                                n->valuestring);
                else s->keep |= (uint64_t)1 << idx;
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
    for (size_t i = 0; i < s->nf; i++) {
        if (!strcmp(s->f[i].path, "output.noise.snr_db")) noise_factor = 1;
        if (!strcmp(s->f[i].path, "output.noise.seed") && s->replicates > 1)
            api_err_add(errs, 422, "replicates",
                        "replicates set output.noise.seed to 1..%zu; factors[%zu] varies it too",
                        s->replicates, i);
    }
    if (s->replicates > 1 && !noise_factor && !has_noise(s->base))
        api_err_add(errs, 422, "replicates",
                    "replicates repeat each point with noise seeds 1..k: give base an "
                    "output.noise (or vary output.noise.snr_db)");
    if (errs->status) goto fail;
    check_values(errs, s);
    if (errs->status) goto fail;
    /* The size of the design against the job limit, without overflow. */
    size_t points = 1;
    if (s->random) points = s->samples;
    for (size_t i = 0; !s->random && i < s->nf; i++) {
        if (points > max_jobs / s->f[i].levels + 1) {
            points = max_jobs + 1;
            break;
        }
        points *= s->f[i].levels;
    }
    if (points > max_jobs || points * s->replicates + s->replicates > max_jobs ||
        points > (size_t)-1 / (s->replicates + 1)) {
        api_err_add(errs, 422, s->random ? "design.samples" : "factors",
                    "the study expands into more than %zu jobs (points x replicates + baseline), "
                    "the limit of this server", max_jobs);
        goto fail;
    }
    s->npoints = points;
    if (s->random && make_lhs(s)) {
        api_err_add(errs, 422, "design", "out of memory");
        goto fail;
    }
    if (s->replicates > 1 && !has_noise(s->baseline))
        api_err_add(errs, 422, "baseline",
                    "replicates need noise in the baseline too: give it an output.noise");
    check_points(errs, s);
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

void api_study_free(api_study *s) {
    if (!s) return;
    for (size_t i = 0; i < API_STUDY_MAX_FACTORS; i++) cJSON_Delete(s->f[i].values);
    cJSON_Delete(s->base);
    cJSON_Delete(s->baseline);
    free(s->unit);
    free(s);
}

size_t api_study_points(const api_study *s) { return s->npoints; }
size_t api_study_replicates(const api_study *s) { return s->replicates; }
size_t api_study_jobs(const api_study *s) { return s->npoints * s->replicates; }
size_t api_study_nfactors(const api_study *s) { return s->nf; }
const char *api_study_factor_path(const api_study *s, size_t i) { return s->f[i].path; }
int api_study_factor_numeric(const api_study *s, size_t i) { return s->f[i].numeric; }
uint64_t api_study_keep_signals(const api_study *s) { return s->keep; }
const char *api_study_label(const api_study *s) { return s->label; }

cJSON *api_study_job_body(const api_study *s, size_t j) {
    size_t p = j / s->replicates, r = j % s->replicates;
    return point_body(s, s->base, p, s->replicates > 1 ? r + 1 : 0);
}

cJSON *api_study_baseline_body(const api_study *s, size_t r) {
    return point_body(s, s->baseline, (size_t)-1, s->replicates > 1 ? r + 1 : 0);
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
            cJSON_AddItemToObject(fo, "values", cJSON_Duplicate(f->values, 1));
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
    cJSON_AddStringToObject(o, "label", s->label);
    return o;
oom:
    cJSON_Delete(o);
    if (!o) cJSON_Delete(fs);
    return NULL;
}
