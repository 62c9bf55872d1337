/* Helpers shared by the CLI subcommands run and modal: reading the job text and reporting
 * validation errors. (Ids, timestamps and clocks are the server's, util.h.) */
#ifndef CLI_COMMON_H
#define CLI_COMMON_H
#include "api.h"
#include <stddef.h>

/* Reads a whole file ("-" = standard input). Returns new memory (free()), NUL-terminated,
 * *len its length; NULL with a message on stderr on failure. */
char *cli_read_file(const char *prog, const char *path, size_t *len);

/* The job text from a JOB.json path (may be NULL) and a --scenario name (may be NULL):
 * the file, or {"scenario": NAME}, or "{}". Both given: the file with its scenario replaced
 * (done on the parsed tree; a file that is not a JSON object is kept as is, so the parser
 * reports it). Returns new memory (free()) or NULL with a message on stderr. */
char *cli_job_text(const char *prog, const char *path, const char *scenario, size_t *len);

/* Reads and parses the job (cli_job_text, then api_request_parse). Returns 0 with *out new
 * memory (free()); 2 for an unreadable JOB.json or an invalid job (every error printed);
 * 1 for a failure to read standard input or out of memory. */
int cli_load_request(const char *prog, const char *path, const char *scenario,
                     api_request **out);

/* Prints every error of errs as "PROG: invalid job (STATUS): PATH: MESSAGE" lines. */
void cli_print_errors(const char *prog, const api_errors *errs);

#endif
