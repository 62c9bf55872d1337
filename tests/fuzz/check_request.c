/* Invariants of the job-request parser, known without the parser's own output:
 *
 * Accepted bodies (status 0): no errors listed; the request validates (dt_job_check) and
 * keeps at least 2 samples; the canonical JSON (api_request_to_json) is itself accepted and
 * canonicalises to the same bytes (a fixed point: a re-submitted canonical input reproduces
 * the run); the label fits its buffer and is valid UTF-8.
 * Rejected bodies (400 or 422): the status matches errs->status; at least one error, each with
 * a non-empty message, a non-empty path unless the status is 400 (the empty path names the
 * whole body, which only a structural error concerns); a non-empty detail; an offset, when
 * given, inside the body; every path, message and the detail valid UTF-8 (they go into the
 * problem+json answer), and the problem body (api_problem_json) parses as JSON and lists as
 * many errors as errs. POST /v1/modal's parser gets the same bytes and the same error checks.
 * Accepted bodies are also strict RFC 8259 (whitespace, leading zeros, a point without
 * digits, \u0000), by a scan of this file's own.
 * The UTF-8 check here is written independently of api_request.c's prescan. */
#include "check_request.h"
#include "api.h"
#include "dt_model.h"
#include <stdlib.h>
#include <string.h>

/* RFC 3629 UTF-8: no overlongs, no surrogates, nothing above U+10FFFF. */
static int utf8_ok(const unsigned char *s, size_t n) {
    size_t i = 0;
    while (i < n) {
        unsigned c = s[i];
        size_t k;
        unsigned cp, min;
        if (c < 0x80) {
            i++;
            continue;
        } else if ((c & 0xe0) == 0xc0) {
            k = 1, cp = c & 0x1f, min = 0x80;
        } else if ((c & 0xf0) == 0xe0) {
            k = 2, cp = c & 0x0f, min = 0x800;
        } else if ((c & 0xf8) == 0xf0) {
            k = 3, cp = c & 0x07, min = 0x10000;
        } else {
            return 0;
        }
        if (n - i <= k) return 0;
        for (size_t j = 1; j <= k; j++) {
            if ((s[i + j] & 0xc0) != 0x80) return 0;
            cp = (cp << 6) | (s[i + j] & 0x3fu);
        }
        if (cp < min || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return 0;
        i += k + 1;
    }
    return 1;
}

static int str_ok(const char *s, size_t cap) {
    size_t n = strnlen(s, cap);
    return n < cap && utf8_ok((const unsigned char *)s, n);
}

static const char *check_errors(int rc, const api_errors *e, size_t size) {
    if (rc != 400 && rc != 422) return "status is neither 0, 400 nor 422";
    if (e->status != rc) return "returned status differs from errs->status";
    if (e->n == 0) return "rejected with no error listed";
    if (e->n > API_MAX_ERRORS) return "more errors than API_MAX_ERRORS";
    if (!e->detail[0] || !str_ok(e->detail, sizeof e->detail)) return "detail empty or not UTF-8";
    if (e->offset < -1 || (e->offset >= 0 && (size_t)e->offset > size))
        return "error offset outside the body";
    for (size_t i = 0; i < e->n; i++) {
        const api_error *it = &e->items[i];
        if (!it->message[0]) return "an error with an empty message";
        if (rc == 422 && !it->path[0]) return "a 422 error without a path";
        if (!str_ok(it->path, sizeof it->path)) return "an error path is not valid UTF-8";
        if (!str_ok(it->message, sizeof it->message)) return "an error message is not valid UTF-8";
    }
    char *problem = api_problem_json(rc, "Invalid request", e->detail, e);
    if (!problem) return "api_problem_json returned NULL";
    size_t plen = strlen(problem);
    const char *why = NULL;
    cJSON *p =
        utf8_ok((const unsigned char *)problem, plen) ? api_json_parse(problem, plen, NULL) : NULL;
    if (!p)
        why = "the problem body is not valid JSON / UTF-8";
    else if (cJSON_GetArraySize(cJSON_GetObjectItemCaseSensitive(p, "errors")) != (int)e->n)
        why = "the problem body lists another number of errors";
    cJSON_Delete(p);
    free(problem);
    return why;
}

/* Canonical text of an accepted request; NULL when out of memory. free() it. */
static char *canonical(const api_request *r) {
    cJSON *j = api_request_to_json(r);
    char *s = j ? cJSON_PrintUnformatted(j) : NULL;
    cJSON_Delete(j);
    return s;
}

/* RFC 8259 outside strings, checked by a plain scan of its own: only space, tab, LF, CR as
 * whitespace; no number with a leading zero (0 then a digit) or a point without a digit after
 * it; and no \u0000 escape inside a string. NULL or what is wrong. */
static const char *strict_json(const unsigned char *s, size_t n) {
    int in_str = 0;
    for (size_t i = 0; i < n; i++) {
        unsigned c = s[i];
        if (in_str) {
            if (c == '\\') {
                if (i + 5 < n && s[i + 1] == 'u' && !memcmp(s + i + 2, "0000", 4))
                    return "accepted \\u0000 in a string";
                i++;
            } else if (c == '"') {
                in_str = 0;
            }
            continue;
        }
        if (c == '"')
            in_str = 1;
        else if (c < 0x20 && c != ' ' && c != '\t' && c != '\n' && c != '\r')
            return "accepted a control byte outside a string";
        else if (c == '0' && i + 1 < n && s[i + 1] >= '0' && s[i + 1] <= '9' &&
                 (i == 0 || !strchr("0123456789.eE+-", s[i - 1]) || !s[i - 1]))
            return "accepted a number with a leading zero";
        else if (c == '.' && (i + 1 >= n || s[i + 1] < '0' || s[i + 1] > '9'))
            return "accepted a number without a digit after its point";
    }
    return NULL;
}

static const char *check_accepted(const api_request *r, const api_errors *e) {
    if (e->status != 0 || e->n != 0 || e->dropped != 0) return "accepted with errors listed";
    if (dt_job_check(&r->job, NULL, NULL) != 0) return "accepted a job dt_job_check refuses";
    if (dt_job_nsamples(&r->job) < 2) return "accepted a record of fewer than 2 samples";
    if (!str_ok(r->label, sizeof r->label)) return "label not terminated or not UTF-8";
    char *c1 = canonical(r);
    if (!c1) return "api_request_to_json failed";
    if (!utf8_ok((const unsigned char *)c1, strlen(c1))) {
        free(c1);
        return "canonical JSON is not valid UTF-8";
    }
    api_request *r2 = malloc(sizeof *r2);
    api_errors *e2 = malloc(sizeof *e2);
    const char *why = NULL;
    if (!r2 || !e2) {
        why = "out of memory";
    } else if (api_request_parse(c1, strlen(c1), r2, e2) != 0) {
        why = "the canonical JSON of an accepted request is refused";
    } else {
        char *c2 = canonical(r2);
        if (!c2 || strcmp(c1, c2))
            why = "canonical JSON is not a fixed point";
        else if (strcmp(r->label, r2->label) || r->scenario != r2->scenario)
            why = "label or scenario changed through the canonical JSON";
        free(c2);
    }
    free(r2);
    free(e2);
    free(c1);
    return why;
}

const char *fuzz_check_request(const unsigned char *data, size_t size) {
    /* The parser takes (pointer, length): give it an exact-size copy, no terminator, so
     * ASan catches any read past the end. */
    char *body = malloc(size ? size : 1);
    api_request *r = malloc(sizeof *r);
    api_errors *e = malloc(sizeof *e);
    const char *why = NULL;
    if (!body || !r || !e) {
        why = "out of memory";
        goto out;
    }
    if (size) memcpy(body, data, size);
    int rc = api_request_parse(body, size, r, e);
    why = rc == 0 ? check_accepted(r, e) : check_errors(rc, e, size);
    if (!why && rc == 0) why = strict_json(data, size);
    if (why) goto out;
    dt_params p;
    rc = api_modal_request_parse(body, size, &p, e);
    if (rc == 0) {
        if (e->status != 0 || e->n != 0)
            why = "modal: accepted with errors listed";
        else if (dt_model_check(&p, NULL, NULL) != 0)
            why = "modal: accepted invalid params";
    } else {
        why = check_errors(rc, e, size);
    }
out:
    free(body);
    free(r);
    free(e);
    return why;
}
