/* Job requests: JSON body -> api_request (strict, every error by JSON path), and back.
 *
 * Parsing runs in three passes so that one answer lists every problem:
 *  1. a byte scan before cJSON, which tracks the JSON path it is at: UTF-8 validity, raw
 *     control characters and \u0000 inside strings, RFC 8259 whitespace (space, tab, LF, CR:
 *     cJSON skips every byte <= 0x20) and number syntax (no 01200, 1200., -, 1e) outside
 *     them, and the nesting depth (bounded by API_MAX_DEPTH, so cJSON's recursion stays
 *     shallow);
 *  2. cJSON_ParseWithLengthOpts, whose end pointer gives the offset of a syntax error (never
 *     cJSON_GetErrorPtr, a global), then a check that nothing but whitespace follows;
 *  3. a walk of the tree against the parameter table: the scenario first (it sets the
 *     defaults), then params/solver/output/label on top. Structural problems (unknown or
 *     duplicate member, wrong type) are 400; bad values (non-integral integer, range checks of
 *     dt_job_check, unknown names) are 422. The answer is 400 when any problem is structural.
 * A parameter group is any proper prefix of a table path ("engine", "defects.local"); a member
 * is known exactly when its path is a table path or a group. defects.local/profile are
 * switches: an object turns the defect on (missing members at their defaults), null turns it
 * off. Off defects keep their default values, so parse(to_json(x)) == x. */
#include "api.h"
#include "dt_model.h"
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { CLS_400 = 400, CLS_422 = 422 };
/* Members one object may have. The largest valid object has 8, and 256 leaves room for a
 * list of mistakes reported one by one; the bound keeps the duplicate check (each member
 * against its earlier siblings) from turning a 1 MiB body of 100 000 members into seconds. */
enum { MAX_MEMBERS = 256 };

static void errs_init(api_errors *e) {
    memset(e, 0, sizeof *e);
    e->offset = -1;
}

/* Drops, in place, the bytes of any incomplete UTF-8 sequence. The body is valid UTF-8 (pass
 * 1), but a path or message copied into a fixed buffer, or a "%.40s" of a member's value, can
 * end inside a multi-byte character; the problem+json answer must stay valid UTF-8. */
static void utf8_scrub(char *s) {
    unsigned char *r = (unsigned char *)s, *w = r;
    while (*r) {
        size_t k = *r < 0x80 ? 0 : *r >= 0xf0 ? 3 : *r >= 0xe0 ? 2 : *r >= 0xc0 ? 1 : 4;
        size_t j = 1;
        while (k < 4 && j <= k && (r[j] & 0xc0) == 0x80)
            j++;
        if (k < 4 && j == k + 1)
            for (size_t i = 0; i <= k; i++)
                *w++ = *r++;
        else
            r += j; /* a lead byte without its continuation bytes, or a stray one */
    }
    *w = 0;
}

/* Adds one error (first report of a path wins). */
static void add_err(api_errors *e, int cls, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void add_err(api_errors *e, int cls, const char *path, const char *fmt, ...) {
    if (cls == CLS_400)
        e->status = 400;
    else if (e->status != 400)
        e->status = 422;
    char p[sizeof e->items[0].path];
    snprintf(p, sizeof p, "%s", path);
    utf8_scrub(p);
    for (size_t i = 0; i < e->n; i++)
        if (!strcmp(e->items[i].path, p)) return;
    if (e->n >= API_MAX_ERRORS) {
        e->dropped++;
        return;
    }
    api_error *it = &e->items[e->n++];
    memcpy(it->path, p, sizeof p);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(it->message, sizeof it->message, fmt, ap);
    va_end(ap);
    utf8_scrub(it->message);
}

static void finish_detail(api_errors *e) {
    if (!e->status || e->detail[0]) return;
    if (e->n == 1) {
        /* A message cut short says so: "=4" for "=40" would be a wrong value (errors[] keeps
         * the whole message). */
        const char *m = e->items[0].message;
        int cut = strlen(m) > 120;
        snprintf(e->detail, sizeof e->detail, "%.120s: %.*s%s",
                 e->items[0].path[0] ? e->items[0].path : "body", cut ? 117 : 120, m,
                 cut ? "..." : "");
    } else
        snprintf(e->detail, sizeof e->detail, "%zu invalid fields", e->n + e->dropped);
    utf8_scrub(e->detail);
}

/* Pass 1 keeps track of where it is, to name the JSON path of a bad byte: one frame per open
 * object or array (at most API_MAX_DEPTH), with the raw text of the object's current key or
 * the array's index. */
typedef struct {
    char obj;         /* 1 object, 0 array */
    char expect_key;  /* object: the next string is a key */
    size_t key, klen; /* the current key's raw bytes in the body */
    long index;       /* array: the current element */
} scan_frame;

static void scan_path(const unsigned char *s, const scan_frame *st, int depth, char *out,
                      size_t cap) {
    size_t o = 0;
    out[0] = '\0';
    for (int d = 0; d < depth && o + 1 < cap; d++) {
        int w;
        if (st[d].obj && st[d].klen)
            w = snprintf(out + o, cap - o, "%s%.*s", o ? "." : "",
                         (int)(st[d].klen > 60 ? 60 : st[d].klen), (const char *)s + st[d].key);
        else if (!st[d].obj)
            w = snprintf(out + o, cap - o, "[%ld]", st[d].index);
        else
            w = 0;
        if (w < 0) break;
        o += (size_t)w;
        if (o >= cap) o = cap - 1;
    }
}

/* Length of an RFC 8259 number at s (at most n bytes):
 * -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)? and why not, as text, when the maximal run of
 * number characters is not one. */
static size_t scan_number(const unsigned char *s, size_t n, const char **why) {
    size_t run = 0;
    while (run < n && (strchr("0123456789+-.eE", s[run]) && s[run]))
        run++;
    size_t i = 0;
    *why = NULL;
    if (i < run && s[i] == '-') i++;
    if (i >= run || s[i] < '0' || s[i] > '9') {
        *why = "a number needs a digit after its sign";
        return run;
    }
    if (s[i] == '0') {
        i++;
        if (i < run && s[i] >= '0' && s[i] <= '9') {
            *why = "a leading zero";
            return run;
        }
    } else {
        while (i < run && s[i] >= '0' && s[i] <= '9')
            i++;
    }
    if (i < run && s[i] == '.') {
        i++;
        if (i >= run || s[i] < '0' || s[i] > '9') {
            *why = "no digit after the decimal point";
            return run;
        }
        while (i < run && s[i] >= '0' && s[i] <= '9')
            i++;
    }
    if (i < run && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        if (i < run && (s[i] == '+' || s[i] == '-')) i++;
        if (i >= run || s[i] < '0' || s[i] > '9') {
            *why = "no digit in the exponent";
            return run;
        }
        while (i < run && s[i] >= '0' && s[i] <= '9')
            i++;
    }
    if (i != run) *why = "not one number";
    return run;
}

/* Pass 1: UTF-8, control characters in strings and \u0000, RFC 8259 whitespace and number
 * syntax outside strings (cJSON takes every byte <= 0x20 as whitespace and reads 01200 and
 * 1200.), depth. Returns 0 or sets a 400 at the JSON path where it happened. */
static int prescan(const unsigned char *s, size_t len, api_errors *e) {
    int depth = 0, in_str = 0;
    scan_frame st[API_MAX_DEPTH];
    char path[128], what[120];
    size_t at = 0;
    for (size_t i = 0; i < len; i++) {
        unsigned c = s[i];
        if (c >= 0x80) {
            size_t need;
            unsigned cp;
            if (c >= 0xc2 && c <= 0xdf)
                need = 1, cp = c & 0x1f;
            else if (c >= 0xe0 && c <= 0xef)
                need = 2, cp = c & 0x0f;
            else if (c >= 0xf0 && c <= 0xf4)
                need = 3, cp = c & 0x07;
            else
                goto bad_utf8;
            if (i + need >= len) goto bad_utf8;
            for (size_t k = 1; k <= need; k++) {
                unsigned d = s[i + k];
                if ((d & 0xc0) != 0x80) goto bad_utf8;
                cp = (cp << 6) | (d & 0x3f);
            }
            if ((need == 2 && (cp < 0x800 || (cp >= 0xd800 && cp <= 0xdfff))) ||
                (need == 3 && (cp < 0x10000 || cp > 0x10ffff)))
                goto bad_utf8;
            if (!in_str) {
                snprintf(what, sizeof what, "a byte outside a string that is not JSON");
                at = i;
                goto bad_json;
            }
            i += need;
            continue;
        bad_utf8:
            e->offset = (long)i;
            snprintf(e->detail, sizeof e->detail, "invalid UTF-8 at byte %zu", i);
            scan_path(s, st, depth, path, sizeof path);
            add_err(e, CLS_400, path, "invalid UTF-8 at byte %zu", i);
            return -1;
        }
        if (in_str) {
            if (c == '\\') {
                if (i + 5 < len && s[i + 1] == 'u' && !memcmp(s + i + 2, "0000", 4)) {
                    snprintf(what, sizeof what, "\\u0000 (NUL) in a string");
                    at = i;
                    goto bad_json;
                }
                i++;
            } else if (c == '"') {
                in_str = 0;
                if (depth && st[depth - 1].obj && st[depth - 1].expect_key) {
                    st[depth - 1].klen = i - st[depth - 1].key;
                    st[depth - 1].expect_key = 0;
                }
            } else if (c < 0x20) {
                snprintf(what, sizeof what, "control character 0x%02x in a string", c);
                at = i;
                goto bad_json;
            }
        } else if (c == '"') {
            in_str = 1;
            if (depth && st[depth - 1].obj && st[depth - 1].expect_key) {
                st[depth - 1].key = i + 1;
                st[depth - 1].klen = 0;
            }
        } else if (c == '{' || c == '[') {
            if (depth >= API_MAX_DEPTH) {
                e->offset = (long)i;
                snprintf(e->detail, sizeof e->detail,
                         "JSON nested deeper than %d levels at byte %zu", API_MAX_DEPTH, i);
                scan_path(s, st, depth, path, sizeof path);
                add_err(e, CLS_400, path, "nesting deeper than %d levels at byte %zu",
                        API_MAX_DEPTH, i);
                return -1;
            }
            st[depth] = (scan_frame){c == '{', c == '{', 0, 0, 0};
            depth++;
        } else if (c == '}' || c == ']') {
            if (depth) depth--;
        } else if (c == ',') {
            if (depth && st[depth - 1].obj)
                st[depth - 1].expect_key = 1;
            else if (depth)
                st[depth - 1].index++;
        } else if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == ':') {
            /* RFC 8259 whitespace; a colon ends the key (done at its closing quote) */
        } else if (c == '-' || (c >= '0' && c <= '9')) {
            const char *why;
            size_t n = scan_number(s + i, len - i, &why);
            if (why) {
                snprintf(what, sizeof what, "%.*s is not a JSON number (%s)",
                         (int)(n > 40 ? 40 : n), (const char *)s + i, why);
                at = i;
                goto bad_json;
            }
            i += n - 1;
        } else if (c < 0x20 || c == 0x7f) {
            snprintf(what, sizeof what, "byte 0x%02x is not JSON whitespace (space, tab, LF, CR)",
                     c);
            at = i;
            goto bad_json;
        }
        /* anything else (letters of true/false/null, stray bytes) is left to cJSON */
    }
    return 0;
bad_json:
    e->offset = (long)at;
    snprintf(e->detail, sizeof e->detail, "malformed JSON at byte %zu: %s", at, what);
    scan_path(s, st, depth, path, sizeof path);
    add_err(e, CLS_400, path, "malformed JSON at byte %zu: %s", at, what);
    return -1;
}

/* cJSON_ParseWithLengthOpts writes cJSON's global error record on every call (it resets it
 * first, then sets it on failure): harmless, but a data race between threads. One lock around
 * the parse makes that write ordered; parsing a request body takes microseconds. */
static pthread_mutex_t parse_lock = PTHREAD_MUTEX_INITIALIZER;

cJSON *api_json_parse(const char *text, size_t len, const char **end) {
    const char *e = NULL;
    pthread_mutex_lock(&parse_lock);
    cJSON *root = cJSON_ParseWithLengthOpts(text, len, &e, 0);
    pthread_mutex_unlock(&parse_lock);
    if (end) *end = e;
    return root;
}

/* Pass 2. Returns the tree (cJSON_Delete) or NULL with a 400 in e. */
static cJSON *parse_json(const char *body, size_t len, api_errors *e) {
    if (prescan((const unsigned char *)body, len, e)) return NULL;
    const char *end = NULL;
    cJSON *root = api_json_parse(body, len, &end);
    size_t off;
    const char *why = "syntax error";
    if (root) {
        off = (size_t)(end - body);
        while (off < len &&
               (body[off] == ' ' || body[off] == '\t' || body[off] == '\n' || body[off] == '\r'))
            off++;
        if (off == len) return root;
        cJSON_Delete(root);
        why = "unexpected data after the JSON value";
    } else {
        off = end && end >= body && end <= body + len ? (size_t)(end - body) : 0;
        if (len == 0) why = "empty body";
    }
    e->offset = (long)off;
    snprintf(e->detail, sizeof e->detail, "malformed JSON at byte %zu: %s", off, why);
    add_err(e, CLS_400, "", "malformed JSON at byte %zu: %s", off, why);
    return NULL;
}

static const char *type_name(const cJSON *v) {
    if (cJSON_IsNumber(v)) return "a number";
    if (cJSON_IsString(v)) return "a string";
    if (cJSON_IsBool(v)) return "a boolean";
    if (cJSON_IsNull(v)) return "null";
    if (cJSON_IsArray(v)) return "an array";
    if (cJSON_IsObject(v)) return "an object";
    return "an invalid value";
}

static void join(char *out, size_t cap, const char *prefix, const char *key) {
    if (prefix[0])
        snprintf(out, cap, "%s.%s", prefix, key);
    else
        snprintf(out, cap, "%s", key);
}

/* 1 (with one error at path) when obj has more than MAX_MEMBERS members. */
static int too_many_members(api_errors *e, const cJSON *obj, const char *path) {
    size_t n = 0;
    for (const cJSON *c = obj->child; c; c = c->next)
        if (++n > MAX_MEMBERS) {
            add_err(e, CLS_400, path, "more than %d members", MAX_MEMBERS);
            return 1;
        }
    return 0;
}

/* Reports duplicate members of obj (cJSON keeps them all); returns 1 when c repeats an
 * earlier sibling's key. */
static int is_duplicate(const cJSON *obj, const cJSON *c) {
    for (const cJSON *s = obj->child; s && s != c; s = s->next)
        if (s->string && c->string && !strcmp(s->string, c->string)) return 1;
    return 0;
}

static void wrong_type(api_errors *e, const char *path, const char *want, const cJSON *v) {
    if (cJSON_IsString(v) && want[0] == 'a' && strstr(want, "number"))
        add_err(e, CLS_400, path, "expected %s, got the string \"%.40s\"", want, v->valuestring);
    else
        add_err(e, CLS_400, path, "expected %s, got %s", want, type_name(v));
}

/* A number member: finite, integral when integer. Returns 1 and sets *out when usable. */
static int get_number(api_errors *e, const char *path, const cJSON *v, int integer, double *out) {
    if (!cJSON_IsNumber(v)) {
        wrong_type(e, path, "a number", v);
        return 0;
    }
    double x = v->valuedouble;
    if (!isfinite(x)) {
        add_err(e, CLS_422, path, "must be a finite number");
        return 0;
    }
    if (integer && x != floor(x)) {
        add_err(e, CLS_422, path, "must be an integer, got %.17g", x);
        return 0;
    }
    *out = x;
    return 1;
}

/* Is tpath ("engine", "defects.local") a proper prefix of some table path? */
static int is_group(const char *tpath) {
    size_t n, l = strlen(tpath);
    const dt_param_info *t = dt_param_table(&n);
    for (size_t i = 0; i < n; i++)
        if (!strncmp(t[i].path, tpath, l) && t[i].path[l] == '.') return 1;
    return 0;
}

/* Sets every table parameter under group prefix (e.g. "defects.local") to its default. */
static void reset_group(dt_params *p, const char *prefix) {
    size_t n, l = strlen(prefix);
    const dt_param_info *t = dt_param_table(&n);
    for (size_t i = 0; i < n; i++)
        if (!strncmp(t[i].path, prefix, l) && t[i].path[l] == '.')
            *dt_param_ref(p, &t[i]) = t[i].def;
}

static void walk_params(api_errors *e, dt_params *p, const cJSON *obj, const char *tprefix);

/* defects.local / defects.profile: object = on, null = off. */
static void walk_switch(api_errors *e, dt_params *p, const cJSON *v, const char *tpath,
                        const char *jpath, int *on) {
    if (cJSON_IsNull(v)) {
        *on = 0;
        return;
    }
    if (!cJSON_IsObject(v)) {
        add_err(e, CLS_400, jpath, "expected an object or null, got %s", type_name(v));
        return;
    }
    if (!*on) reset_group(p, tpath);
    *on = 1;
    walk_params(e, p, v, tpath);
}

static void walk_params(api_errors *e, dt_params *p, const cJSON *obj, const char *tprefix) {
    char gpath[200];
    snprintf(gpath, sizeof gpath, tprefix[0] ? "params.%s" : "params", tprefix);
    if (too_many_members(e, obj, gpath)) return;
    for (const cJSON *c = obj->child; c; c = c->next) {
        char tpath[192], jpath[200];
        join(tpath, sizeof tpath, tprefix, c->string ? c->string : "");
        snprintf(jpath, sizeof jpath, "params.%s", tpath);
        if (is_duplicate(obj, c)) {
            add_err(e, CLS_400, jpath, "duplicate member");
            continue;
        }
        const dt_param_info *info =
            (c->string && !strchr(c->string, '.')) ? dt_param_find(tpath) : NULL;
        if (info) {
            double x;
            if (!strcmp(info->path, "load.Td") && cJSON_IsString(c)) {
                if (!strcmp(c->valuestring, "balanced"))
                    *dt_param_ref(p, info) = NAN;
                else
                    add_err(e, CLS_400, jpath,
                            "expected a number or \"balanced\", got the string \"%.40s\"",
                            c->valuestring);
            } else if (!strcmp(info->path, "load.Td") && !cJSON_IsNumber(c)) {
                wrong_type(e, jpath, "a number or \"balanced\"", c);
            } else if (get_number(e, jpath, c, info->kind == DT_INT, &x)) {
                *dt_param_ref(p, info) = x;
            }
            continue;
        }
        if (!c->string || strchr(c->string, '.') || !is_group(tpath)) {
            add_err(e, CLS_400, jpath, "unknown member");
            continue;
        }
        if (!strcmp(tpath, "defects.local")) {
            walk_switch(e, p, c, tpath, jpath, &p->defects.local_on);
        } else if (!strcmp(tpath, "defects.profile")) {
            walk_switch(e, p, c, tpath, jpath, &p->defects.profile_on);
        } else if (!cJSON_IsObject(c)) {
            add_err(e, CLS_400, jpath, "expected an object, got %s", type_name(c));
        } else {
            walk_params(e, p, c, tpath);
        }
    }
}

typedef struct {
    const char *name;
    size_t offset; /* of the double in the options struct */
    int integer;
} opt_field;

/* output.noise (DIAGNOSTICS.md 6): {"snr_db" (required), "seed" (default 0), "signals"
 * (names; default every signal)} switches noise on; null leaves it off. */
static void walk_noise(api_errors *e, const cJSON *v, dt_noise_opts *nz) {
    const char *prefix = "output.noise";
    memset(nz, 0, sizeof *nz);
    if (cJSON_IsNull(v)) return;
    if (!cJSON_IsObject(v)) {
        add_err(e, CLS_400, prefix, "expected an object or null, got %s", type_name(v));
        return;
    }
    if (too_many_members(e, v, prefix)) return;
    nz->on = 1;
    int have_snr = 0;
    for (const cJSON *c = v->child; c; c = c->next) {
        char jpath[200];
        join(jpath, sizeof jpath, prefix, c->string ? c->string : "");
        double x;
        if (is_duplicate(v, c)) {
            add_err(e, CLS_400, jpath, "duplicate member");
        } else if (c->string && !strcmp(c->string, "snr_db")) {
            have_snr = 1;
            if (get_number(e, jpath, c, 0, &x))
                nz->snr_db = x;
            else
                nz->snr_db = 20; /* reported; keep dt_job_check from a second report */
        } else if (c->string && !strcmp(c->string, "seed")) {
            if (get_number(e, jpath, c, 1, &x)) nz->seed = x;
        } else if (c->string && !strcmp(c->string, "signals")) {
            if (!cJSON_IsArray(c)) {
                wrong_type(e, jpath, "an array of signal names", c);
                continue;
            }
            int i = 0;
            for (const cJSON *it = c->child; it; it = it->next, i++) {
                char ipath[220];
                snprintf(ipath, sizeof ipath, "%s[%d]", jpath, i);
                if (!cJSON_IsString(it)) {
                    wrong_type(e, ipath, "a signal name", it);
                    continue;
                }
                int s = dt_signal_find(it->valuestring);
                if (s < 0)
                    add_err(e, CLS_422, ipath, "unknown signal \"%.40s\"", it->valuestring);
                else
                    nz->signals |= 1ull << s;
            }
            if (i == 0) add_err(e, CLS_422, jpath, "names no signal (omit it for every signal)");
        } else {
            add_err(e, CLS_400, jpath, "unknown member");
        }
    }
    if (!have_snr) {
        add_err(e, CLS_422, "output.noise.snr_db", "required when output.noise is given");
        nz->snr_db = 20;
    }
}

static void walk_opts(api_errors *e, const cJSON *obj, const char *prefix, void *opts,
                      const opt_field *fields, size_t nfields, dt_solver_opts *solver) {
    if (!cJSON_IsObject(obj)) {
        add_err(e, CLS_400, prefix, "expected an object, got %s", type_name(obj));
        return;
    }
    if (too_many_members(e, obj, prefix)) return;
    for (const cJSON *c = obj->child; c; c = c->next) {
        char jpath[200];
        join(jpath, sizeof jpath, prefix, c->string ? c->string : "");
        if (is_duplicate(obj, c)) {
            add_err(e, CLS_400, jpath, "duplicate member");
            continue;
        }
        if (solver && c->string && !strcmp(c->string, "method")) {
            if (!cJSON_IsString(c)) {
                wrong_type(e, jpath, "a string", c);
            } else {
                int m = dt_method_parse(c->valuestring);
                if (m < 0)
                    add_err(e, CLS_422, jpath, "unknown method \"%.40s\" (rosenbrock or rk4)",
                            c->valuestring);
                else
                    solver->method = (dt_method)m;
            }
            continue;
        }
        if (!solver && c->string && !strcmp(c->string, "noise") && !strcmp(prefix, "output")) {
            walk_noise(e, c, &((dt_output_opts *)opts)->noise);
            continue;
        }
        if (!solver && c->string && !strcmp(c->string, "anti_alias") && !strcmp(prefix, "output")) {
            if (cJSON_IsBool(c))
                ((dt_output_opts *)opts)->anti_alias = cJSON_IsTrue(c) ? 1 : 0;
            else
                wrong_type(e, jpath, "a boolean", c);
            continue;
        }
        const opt_field *f = NULL;
        for (size_t i = 0; i < nfields && c->string; i++)
            if (!strcmp(fields[i].name, c->string)) f = &fields[i];
        if (!f) {
            add_err(e, CLS_400, jpath, "unknown member");
            continue;
        }
        double x;
        if (get_number(e, jpath, c, f->integer, &x)) *(double *)((char *)opts + f->offset) = x;
    }
}

static const opt_field solver_fields[] = {
    {"rtol", offsetof(dt_solver_opts, rtol), 0},
    {"atol", offsetof(dt_solver_opts, atol), 0},
    {"step", offsetof(dt_solver_opts, step), 0},
    {"max_steps", offsetof(dt_solver_opts, max_steps), 1},
};
static const opt_field output_fields[] = {
    {"duration", offsetof(dt_output_opts, duration), 0},
    {"discard", offsetof(dt_output_opts, discard), 0},
    {"sample_rate", offsetof(dt_output_opts, sample_rate), 0},
};

static void issue_cb(const char *path, const char *message, void *ctx) {
    add_err((api_errors *)ctx, CLS_422, path, "%s", message);
}

/* Passes 3: the tree into r (modal: only scenario and params allowed). */
static void walk_top(api_errors *e, const cJSON *root, api_request *r, int modal,
                     const char *scenario) {
    if (!cJSON_IsObject(root)) {
        add_err(e, CLS_400, "", "the body must be a JSON object, got %s", type_name(root));
        return;
    }
    if (too_many_members(e, root, "")) return;
    const cJSON *sc = NULL;
    for (const cJSON *c = root->child; c; c = c->next)
        if (c->string && !strcmp(c->string, "scenario") && !sc) sc = c;
    if (scenario) {
        int s = dt_scenario_parse(scenario);
        if (s < 0)
            add_err(e, CLS_422, "scenario",
                    "unknown scenario \"%.40s\" (healthy, local, profile or both)", scenario);
        else {
            r->scenario = (dt_scenario)s;
            dt_params_scenario(&r->job.params, r->scenario);
        }
    } else if (sc) {
        if (!cJSON_IsString(sc)) {
            wrong_type(e, "scenario", "a string", sc);
        } else {
            int s = dt_scenario_parse(sc->valuestring);
            if (s < 0)
                add_err(e, CLS_422, "scenario",
                        "unknown scenario \"%.40s\" (healthy, local, profile or both)",
                        sc->valuestring);
            else {
                r->scenario = (dt_scenario)s;
                dt_params_scenario(&r->job.params, r->scenario);
            }
        }
    }
    for (const cJSON *c = root->child; c; c = c->next) {
        const char *k = c->string ? c->string : "";
        if (is_duplicate(root, c)) {
            add_err(e, CLS_400, k, "duplicate member");
        } else if (!strcmp(k, "scenario")) {
            /* done above (or replaced by the caller's) */
        } else if (!strcmp(k, "params")) {
            if (!cJSON_IsObject(c))
                add_err(e, CLS_400, "params", "expected an object, got %s", type_name(c));
            else
                walk_params(e, &r->job.params, c, "");
        } else if (!modal && !strcmp(k, "solver")) {
            walk_opts(e, c, "solver", &r->job.solver, solver_fields,
                      sizeof solver_fields / sizeof solver_fields[0], &r->job.solver);
        } else if (!modal && !strcmp(k, "output")) {
            walk_opts(e, c, "output", &r->job.output, output_fields,
                      sizeof output_fields / sizeof output_fields[0], NULL);
        } else if (!modal && !strcmp(k, "label")) {
            if (!cJSON_IsString(c))
                wrong_type(e, "label", "a string", c);
            else if (strlen(c->valuestring) >= sizeof r->label)
                add_err(e, CLS_422, "label", "longer than %zu bytes", sizeof r->label - 1);
            else
                snprintf(r->label, sizeof r->label, "%s", c->valuestring);
        } else {
            add_err(e, CLS_400, k, "unknown member");
        }
    }
    /* Off defects hold their defaults: the canonical form does not carry them. */
    if (!r->job.params.defects.local_on) reset_group(&r->job.params, "defects.local");
    if (!r->job.params.defects.profile_on) reset_group(&r->job.params, "defects.profile");
}

/* A job object (GET /v1/jobs/{id}, the job.json of drivetrain run): an object with an
 * "input" object and a "state" string. */
static const cJSON *job_object_input(const cJSON *root) {
    const cJSON *in = cJSON_GetObjectItemCaseSensitive(root, "input");
    const cJSON *state = cJSON_GetObjectItemCaseSensitive(root, "state");
    return cJSON_IsObject(in) && cJSON_IsString(state) ? in : NULL;
}

/* Puts prefix before every error path from index from on. */
static void prefix_paths(api_errors *e, size_t from, const char *prefix) {
    for (size_t i = from; i < e->n; i++) {
        char p[sizeof e->items[0].path];
        snprintf(p, sizeof p, "%s%s%s", prefix, e->items[i].path[0] ? "." : "", e->items[i].path);
        utf8_scrub(p);
        memcpy(e->items[i].path, p, sizeof p);
    }
}

int api_request_parse_opts(const char *body, size_t len, const api_parse_opts *opts,
                           api_request *out, api_errors *errs) {
    api_errors local;
    if (!errs) errs = &local;
    errs_init(errs);
    memset(out, 0, sizeof *out);
    dt_job_default(&out->job);
    out->scenario = DT_HEALTHY;
    cJSON *root = parse_json(body ? body : "", body ? len : 0, errs);
    if (root) {
        const cJSON *in = opts && opts->job_object ? job_object_input(root) : NULL;
        walk_top(errs, in ? in : root, out, 0, opts ? opts->scenario : NULL);
        cJSON_Delete(root);
        dt_job_check(&out->job, issue_cb, errs);
        if (in) prefix_paths(errs, 0, "input");
    }
    finish_detail(errs);
    return errs->status;
}

int api_request_parse(const char *body, size_t len, api_request *out, api_errors *errs) {
    return api_request_parse_opts(body, len, NULL, out, errs);
}

static void prefix_issue_cb(const char *path, const char *message, void *ctx) {
    char p[200];
    snprintf(p, sizeof p, "params.%s", path);
    add_err((api_errors *)ctx, CLS_422, p, "%s", message);
}

int api_modal_request_parse(const char *body, size_t len, dt_params *p, api_errors *errs) {
    api_errors local;
    if (!errs) errs = &local;
    api_request r;
    errs_init(errs);
    memset(&r, 0, sizeof r);
    dt_job_default(&r.job);
    cJSON *root = parse_json(body ? body : "", body ? len : 0, errs);
    if (root) {
        walk_top(errs, root, &r, 1, NULL);
        cJSON_Delete(root);
        /* dt_model_check reports paths relative to params; make them full JSON paths. */
        dt_model_check(&r.job.params, prefix_issue_cb, errs);
    }
    finish_detail(errs);
    *p = r.job.params;
    return errs->status;
}

/* ---- canonical JSON ---------------------------------------------------------------------- */

/* The object at a dotted group path below root, created as needed. */
static cJSON *group_at(cJSON *root, const char *group, size_t glen) {
    cJSON *o = root;
    size_t i = 0;
    while (i < glen) {
        size_t j = i;
        while (j < glen && group[j] != '.')
            j++;
        char key[64];
        snprintf(key, sizeof key, "%.*s", (int)(j - i), group + i);
        cJSON *c = cJSON_GetObjectItemCaseSensitive(o, key);
        if (!c) c = cJSON_AddObjectToObject(o, key);
        o = c;
        i = j + 1;
    }
    return o;
}

/* Adds v with the fewest digits (15..17) that read back exactly: cJSON's own printing only
 * round-trips to within an epsilon, and the canonical input must reproduce the run bit for bit. */
static void add_exact(cJSON *o, const char *key, double v) {
    char b[40];
    if (!isfinite(v)) {
        cJSON_AddNullToObject(o, key);
        return;
    }
    for (int prec = 15; prec <= 17; prec++) {
        snprintf(b, sizeof b, "%.*g", prec, v);
        if (strtod(b, NULL) == v) break;
    }
    cJSON_AddRawToObject(o, key, b);
}

cJSON *api_request_to_json(const api_request *r) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    cJSON_AddStringToObject(root, "scenario", dt_scenario_name(r->scenario));
    cJSON *params = cJSON_AddObjectToObject(root, "params");
    size_t n;
    const dt_param_info *t = dt_param_table(&n);
    const dt_params *p = &r->job.params;
    for (size_t i = 0; i < n; i++) {
        const char *path = t[i].path, *dot = strrchr(path, '.');
        size_t glen = dot ? (size_t)(dot - path) : 0;
        int local = !strncmp(path, "defects.local.", 14),
            prof = !strncmp(path, "defects.profile.", 16);
        if ((local && !p->defects.local_on) || (prof && !p->defects.profile_on)) {
            cJSON *d = group_at(params, "defects", 7);
            const char *key = local ? "local" : "profile";
            if (!cJSON_GetObjectItemCaseSensitive(d, key)) cJSON_AddNullToObject(d, key);
            continue;
        }
        cJSON *g = group_at(params, path, glen);
        double v = dt_param_get(p, &t[i]);
        if (!strcmp(path, "load.Td") && isnan(v))
            cJSON_AddStringToObject(g, "Td", "balanced");
        else
            add_exact(g, dot ? dot + 1 : path, v);
    }
    cJSON *s = cJSON_AddObjectToObject(root, "solver");
    cJSON_AddStringToObject(s, "method", dt_method_name(r->job.solver.method));
    add_exact(s, "rtol", r->job.solver.rtol);
    add_exact(s, "atol", r->job.solver.atol);
    add_exact(s, "step", r->job.solver.step);
    add_exact(s, "max_steps", r->job.solver.max_steps);
    cJSON *o = cJSON_AddObjectToObject(root, "output");
    add_exact(o, "duration", r->job.output.duration);
    add_exact(o, "discard", r->job.output.discard);
    add_exact(o, "sample_rate", r->job.output.sample_rate);
    /* always echoed: the physics key (server/queue/worker.c) of a default job must differ from
     * that of a job from before the measurement chain, whose records were point-sampled */
    cJSON_AddBoolToObject(o, "anti_alias", r->job.output.anti_alias != 0);
    const dt_noise_opts *nz = &r->job.output.noise;
    if (nz->on) {
        cJSON *no = cJSON_AddObjectToObject(o, "noise");
        add_exact(no, "snr_db", nz->snr_db);
        add_exact(no, "seed", nz->seed);
        if (nz->signals) {
            cJSON *arr = cJSON_AddArrayToObject(no, "signals");
            for (int si = 0; si < DT_NSIGNALS; si++)
                if ((nz->signals >> si) & 1u)
                    cJSON_AddItemToArray(arr, cJSON_CreateString(dt_signal_table()[si].name));
        }
    }
    cJSON_AddStringToObject(root, "label", r->label);
    return root;
}

/* The pieces of this parser that api/study.c shares (api_internal.h). */
void api_errs_init(api_errors *e) {
    errs_init(e);
}
void api_errs_finish(api_errors *e) {
    finish_detail(e);
}
cJSON *api_body_parse(const char *body, size_t len, api_errors *e) {
    return parse_json(body ? body : "", body ? len : 0, e);
}
const char *api_type_name(const cJSON *v) {
    return type_name(v);
}
void api_err_add(api_errors *e, int status, const char *path, const char *fmt, ...) {
    char msg[sizeof e->items[0].message];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    add_err(e, status == 400 ? CLS_400 : CLS_422, path, "%s", msg);
}
