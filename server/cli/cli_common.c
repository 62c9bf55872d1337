/* See cli_common.h. */
#include "cli_common.h"
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

char *cli_read_file(const char *prog, const char *path, size_t *len) {
    int fd = strcmp(path, "-") ? open(path, O_RDONLY | O_CLOEXEC) : 0;
    if (fd < 0) {
        fprintf(stderr, "%s: cannot open %s: %s\n", prog, path, strerror(errno));
        return NULL;
    }
    size_t cap = 65536, n = 0;
    char *buf = malloc(cap);
    for (;;) {
        if (!buf) break;
        if (n + 1 >= cap) {
            char *nb = realloc(buf, cap *= 2);
            if (!nb) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
        }
        ssize_t r = read(fd, buf + n, cap - n - 1);
        if (r < 0 && errno == EINTR) continue;
        if (r < 0) {
            fprintf(stderr, "%s: cannot read %s: %s\n", prog, path, strerror(errno));
            free(buf);
            buf = NULL;
            break;
        }
        if (r == 0) break;
        n += (size_t)r;
    }
    if (fd) close(fd);
    if (!buf) return NULL;
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* Turns every number of the tree into raw text that reads back exactly (cJSON's printer only
 * round-trips within an epsilon). */
static void exact_numbers(cJSON *item) {
    for (cJSON *c = item ? item->child : NULL; c; c = c->next) {
        if (cJSON_IsNumber(c) && isfinite(c->valuedouble)) {
            char b[40];
            for (int prec = 15; prec <= 17; prec++) {
                snprintf(b, sizeof b, "%.*g", prec, c->valuedouble);
                if (strtod(b, NULL) == c->valuedouble) break;
            }
            char *raw = strdup(b);
            if (!raw) continue;
            c->type = cJSON_Raw;
            c->valuestring = raw;
        } else {
            exact_numbers(c);
        }
    }
}

char *cli_job_text(const char *prog, const char *path, const char *scenario, size_t *len) {
    if (path && !scenario) return cli_read_file(prog, path, len);
    if (!path) {
        cJSON *o = cJSON_CreateObject();
        if (scenario) cJSON_AddStringToObject(o, "scenario", scenario);
        char *t = cJSON_PrintUnformatted(o);
        cJSON_Delete(o);
        if (t) *len = strlen(t);
        return t;
    }
    size_t n;
    char *file = cli_read_file(prog, path, &n);
    if (!file) return NULL;
    const char *end = NULL;
    cJSON *root = api_json_parse(file, n, &end);
    if (!cJSON_IsObject(root)) { /* keep the text: the parser reports what is wrong */
        cJSON_Delete(root);
        *len = n;
        return file;
    }
    /* Only the scenario member changes; numbers keep their exact value (exact_numbers). */
    exact_numbers(root);
    cJSON_DeleteItemFromObjectCaseSensitive(root, "scenario");
    cJSON_AddStringToObject(root, "scenario", scenario);
    char *t = cJSON_PrintUnformatted(root);
    cJSON_Delete(root);
    free(file);
    if (t) *len = strlen(t);
    return t;
}

void cli_print_errors(const char *prog, const api_errors *errs) {
    fprintf(stderr, "%s: invalid job (%d): %s\n", prog, errs->status, errs->detail);
    for (size_t i = 0; i < errs->n; i++)
        fprintf(stderr, "  %s: %s\n", errs->items[i].path[0] ? errs->items[i].path : "(body)",
                errs->items[i].message);
    if (errs->dropped) fprintf(stderr, "  ... and %zu more\n", errs->dropped);
}

int cli_load_request(const char *prog, const char *path, const char *scenario,
                     api_request **out) {
    *out = NULL;
    size_t len;
    char *text = cli_job_text(prog, path, scenario, &len);
    if (!text) return path && strcmp(path, "-") ? 2 : 1;
    api_request *req = malloc(sizeof *req);
    api_errors *errs = malloc(sizeof *errs);
    int st = 1;
    if (!req || !errs) fprintf(stderr, "%s: out of memory\n", prog);
    else if (api_request_parse(text, len, req, errs)) {
        cli_print_errors(prog, errs);
        st = 2;
    } else {
        *out = req;
        req = NULL;
        st = 0;
    }
    free(text);
    free(req);
    free(errs);
    return st;
}
