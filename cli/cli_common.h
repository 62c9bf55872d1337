/* Helpers shared by the CLI subcommands: reading a job (bounded, one validation path for
 * every way a job comes in), reporting validation errors, options, signals, standard output,
 * and the write-phase signal guard. (Ids, timestamps and clocks are the server's, util.h.) */
#ifndef CLI_COMMON_H
#define CLI_COMMON_H
#include "api.h"
#include "render.h"
#include "rundir.h" /* jp_open_regular */
#include <limits.h>
#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include <sys/stat.h>

/* The largest job text a command reads: the server's request body limit (1 MiB). */
enum { CLI_MAX_JOB = 1 << 20 };

/* Reads a whole file ("-" = standard input), at most max bytes (0: no limit; over it: a
 * message naming the limit). Returns new memory (free()), NUL-terminated, *len its length;
 * NULL with a message on stderr on failure. */
char *cli_read_file(const char *prog, const char *path, size_t max, size_t *len);
/* The same for a file of a run folder (job.json, signals/, spectra/, tsa/): only a regular
 * file is read; anything else (a FIFO, a device, a folder) is refused without waiting on it,
 * with a message naming the path and what it is. */
char *cli_read_run_file(const char *prog, const char *path, size_t max, size_t *len);

/* Reads and validates the job: JOB.json (may be NULL: "{}"; "-": standard input), at most
 * CLI_MAX_JOB bytes, through api_request_parse_opts with scenario (may be NULL) replacing the
 * file's and a job object (a run's job.json, GET /v1/jobs/{id}) standing for its input.
 * Returns 0 with *out new memory (free()); 2 for an unreadable JOB.json or an invalid job
 * (every error printed); 1 for a failure to read standard input or out of memory. */
int cli_load_request(const char *prog, const char *path, const char *scenario, api_request **out);

/* Prints every error of errs as "PROG: invalid job (STATUS): PATH: MESSAGE" lines. */
void cli_print_errors(const char *prog, const api_errors *errs);

/* Option argv[*i] against --name (and -s when s is not NULL): "--name VALUE", "--name=VALUE",
 * "-s VALUE". Returns 1 with *val set (and *i moved past a separate value), 0 when argv[*i]
 * is another option, -1 when the value is missing (message printed). */
int cli_opt(int argc, char **argv, int *i, const char *prog, const char *name, const char *s,
            const char **val);

/* A temporary name: prefix and 6 random letters and digits (never a predictable name). */
void cli_random_name(const char *prefix, char *name, size_t cap);

/* Prints the signal names, several to a line, indented. */
void cli_print_signals(FILE *f);

/* The record of signal name in a run folder, DIR/signals/NAME.csv (header t,NAME, then n rows
 * t,value; LF or CRLF; fields optionally quoted; blank lines at the end ignored), each value
 * the float its text was written from (strtof). Returns new memory (free()) with *st 0, or
 * NULL with a message and *st 2 (bad file) or 1 (out of memory). */
float *cli_read_record(const char *prog, const char *dir, const char *name, size_t n, int *st);

/* Where drivetrain plot writes its PNG (--out): see cli_png_plan. */
typedef enum { CLI_PNG_STDOUT, CLI_PNG_NEW, CLI_PNG_REPLACE, CLI_PNG_IN_PLACE } cli_png_way;
typedef struct {
    cli_png_way way;
    int follow;         /* CLI_PNG_IN_PLACE through a symbolic link */
    char dir[PATH_MAX]; /* the folder of the file */
    char base[NAME_MAX + 1];
    struct stat st; /* CLI_PNG_REPLACE, CLI_PNG_IN_PLACE: the file's */
} cli_png_target;
/* Looks at --out before anything is rendered: "-" standard output (not a terminal); a new
 * name: a temporary (O_EXCL, O_NOFOLLOW) in its folder renamed to it (RENAME_NOREPLACE); a
 * plain file (one link, folder writable): the same, with its mode and owner, renamed over it;
 * a symbolic link to a file or device, a hard-linked file, a file whose owner cannot be given,
 * a device, a FIFO: written in place, never renamed over; a folder, a dangling link or
 * anything else: refused. 0, or 2 with a message. */
int cli_png_plan(const char *prog, const char *out, cli_png_target *t);
/* Writes png as t says, with the signals guarded. 0, or 1 with a message; no temporary is
 * ever left. */
int cli_png_write(const char *prog, const char *out, cli_png_target *t, const unsigned char *png,
                  size_t len);
/* Renders spec (render/) and writes the PNG as t says (cli_png_write). 0, or 1 with a
 * message. */
int cli_png_render(const char *prog, const char *out, cli_png_target *t, const render_spec *spec);

/* The write phase's guard against SIGINT, SIGTERM and SIGHUP. Those at their default action
 * are caught (a handler notes the signal; any thread may take it: libraries start their own
 * threads, so blocking in one thread is not enough) so that a write can be undone;
 * cli_interrupted() tells whether one came; cli_guard_end() puts the old actions back and, when
 * one came, raises it again, so the process ends as it would have (status 128 + signal). An
 * ignored signal (nohup) stays ignored. One guard at a time. */
typedef struct {
    struct sigaction old[3];
    int caught[3];
} cli_guard;
void cli_guard_begin(cli_guard *g);
int cli_interrupted(const cli_guard *g); /* the signal number that came, or 0 */
void cli_guard_end(cli_guard *g);

#endif
