/* Shared inside api/ only: the error list and body parsing of api_request.c, for the other
 * parsers of this module (api_study.c), so every body is read the same strict way. */
#ifndef API_INTERNAL_H
#define API_INTERNAL_H
#include "api.h"

void api_errs_init(api_errors *e);
/* Sets the one-line detail from the list once it is complete. */
void api_errs_finish(api_errors *e);
/* Passes 1 and 2 of api_request.c (UTF-8, depth, strict JSON): the tree (cJSON_Delete), or
 * NULL with a 400 in e. */
cJSON *api_body_parse(const char *body, size_t len, api_errors *e);
/* "a number", "an object", ... */
const char *api_type_name(const cJSON *v);
/* Adds one error at path (first report of a path wins); status 400 (structural) or 422. */
void api_err_add(api_errors *e, int status, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
#endif
