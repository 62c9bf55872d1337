/* The test harness of the daemon tests (test_server, test_http, test_studies, test_diag_http):
 * start `drivetrain serve` on 127.0.0.1:0, learn its port from --port-file (the start
 * contract of server/serve.c: one line "PORT\n", written by a rename once it listens),
 * check /healthz, stop it; and one libcurl request. tests/lib/serve.sh is the same for the
 * shell tests and bench/. Not thread-safe to start from several threads; th_http is. */
#ifndef DT_TEST_HARNESS_H
#define DT_TEST_HARNESS_H
#include <stddef.h>
#include <sys/types.h>

typedef struct {
    const char *bin;         /* the drivetrain binary (required) */
    const char *entrypoint;  /* NULL: exec bin serve; else /bin/sh ENTRYPOINT with
                              * DRIVETRAIN_BIN=bin (docker/entrypoint.sh, the container's way) */
    const char *db;          /* DRIVETRAIN_DB (required) */
    const char *log;         /* the daemon's stderr, appended (required) */
    int truncate_log;        /* start the log afresh */
    const char *port_file;   /* DRIVETRAIN_PORT_FILE; NULL: LOG.port */
    const char *const *env;  /* "NAME=value" on top, NULL-terminated (may be NULL) */
    const char *const *args; /* after `serve`, NULL-terminated (may be NULL) */
    double timeout;          /* seconds to wait for the port file (0: 60) */
} th_opts;

typedef struct {
    pid_t pid; /* -1 when none runs */
    int port;
    char url[64]; /* http://127.0.0.1:PORT */
    char log[512], port_file[520];
} th_daemon;

/* Starts the daemon: DRIVETRAIN_LISTEN=127.0.0.1:0, DRIVETRAIN_DB and DRIVETRAIN_PORT_FILE
 * set, o->env on top, no other DRIVETRAIN_* inherited. Waits for the port file, then for
 * /healthz to answer 200. 0; the exit status (>= 1; 128 + signal) when it stopped first;
 * 128 when it did not come up in time (then it is killed). d->pid is -1 unless 0. */
int th_start(th_daemon *d, const th_opts *o);
/* Sends sig (SIGTERM, SIGINT, SIGKILL) and waits: the wait status, or -1 when none ran. */
int th_stop(th_daemon *d, int sig);

typedef struct {
    long status; /* -1: no answer */
    char *body;  /* NUL-terminated, free with th_resp_free */
    size_t len;
    char location[256], retry_after[32], ctype[128];
} th_resp;

typedef struct {
    const char *method, *url, *path; /* url: "http://127.0.0.1:PORT" */
    const char *body;                /* sent as application/json when not NULL */
    size_t len;
    const char *auth; /* Authorization header's value, or NULL / "" for none */
    const char *idem; /* Idempotency-Key or NULL */
    int chunked;      /* send the body with Transfer-Encoding: chunked */
    long timeout;     /* seconds (0: 60) */
} th_req;

/* One request; *out filled (status -1 when no answer). 0, or -1 when curl failed. */
int th_http(const th_req *q, th_resp *out);
void th_resp_free(th_resp *r);

double th_now_s(void); /* CLOCK_MONOTONIC */
void th_sleep_s(double s);
#endif
