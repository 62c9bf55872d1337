/* The daemon tests' harness (harness.h): fork + exec of `drivetrain serve` (or of
 * docker/entrypoint.sh), the port read from --port-file, and one libcurl request. argv and
 * envp are built before fork, so the child only dup2s and execs. */
#include "harness.h"
#include <curl/curl.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

double th_now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

void th_sleep_s(double s) {
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

/* The port once the file holds a whole line "PORT\n", else 0. */
static int read_port(const char *path) {
    FILE *f = fopen(path, "r");
    if (!f) return 0;
    char line[32] = "";
    int port = 0;
    if (fgets(line, sizeof line, f) && strchr(line, '\n')) port = atoi(line);
    fclose(f);
    return port > 0 && port < 65536 ? port : 0;
}

static int exit_code(int st) {
    return WIFEXITED(st) ? (WEXITSTATUS(st) ? WEXITSTATUS(st) : 128) : 128 + WTERMSIG(st);
}

int th_start(th_daemon *d, const th_opts *o) {
    memset(d, 0, sizeof *d);
    d->pid = -1;
    snprintf(d->log, sizeof d->log, "%s", o->log);
    if (o->port_file)
        snprintf(d->port_file, sizeof d->port_file, "%s", o->port_file);
    else
        snprintf(d->port_file, sizeof d->port_file, "%s.port", o->log);
    unlink(d->port_file); /* a kill -9'd daemon's file says nothing of this one */
    static char e_bin[1100], e_db[1100], e_pf[600], e_listen[] = "DRIVETRAIN_LISTEN=127.0.0.1:0";
    snprintf(e_bin, sizeof e_bin, "DRIVETRAIN_BIN=%s", o->bin);
    snprintf(e_db, sizeof e_db, "DRIVETRAIN_DB=%s", o->db);
    snprintf(e_pf, sizeof e_pf, "DRIVETRAIN_PORT_FILE=%s", d->port_file);
    const char *envp[512] = {e_db, e_listen, e_pf};
    int ne = 3;
    if (o->entrypoint) envp[ne++] = e_bin;
    for (int i = 0; o->env && o->env[i] && ne < 500; i++)
        envp[ne++] = o->env[i];
    for (char **p = environ; *p && ne < 510; p++)
        if (strncmp(*p, "DRIVETRAIN_", 11)) envp[ne++] = *p;
    envp[ne] = NULL;
    const char *argv[40];
    int k = 0;
    if (o->entrypoint) {
        argv[k++] = "/bin/sh";
        argv[k++] = o->entrypoint;
    } else {
        argv[k++] = o->bin;
        argv[k++] = "serve";
    }
    for (int i = 0; o->args && o->args[i] && k < 38; i++)
        argv[k++] = o->args[i];
    argv[k] = NULL;
    int flags = O_WRONLY | O_CREAT | (o->truncate_log ? O_TRUNC : O_APPEND);
    pid_t pid = fork();
    if (pid < 0) return 128;
    if (pid == 0) {
        int fd = open(o->log, flags, 0644);
        if (fd >= 0) dup2(fd, 2);
        execve(argv[0], (char *const *)argv, (char *const *)envp);
        _exit(127);
    }
    double until = th_now_s() + (o->timeout > 0 ? o->timeout : 60);
    while (th_now_s() < until) {
        int port = read_port(d->port_file);
        if (port) {
            d->pid = pid;
            d->port = port;
            snprintf(d->url, sizeof d->url, "http://127.0.0.1:%d", port);
            th_req q = {.method = "GET", .url = d->url, .path = "/healthz", .timeout = 10};
            th_resp r;
            th_http(&q, &r);
            long st = r.status;
            th_resp_free(&r);
            if (st == 200) return 0;
        }
        int st;
        if (waitpid(pid, &st, WNOHANG) == pid) {
            d->pid = -1;
            return exit_code(st);
        }
        th_sleep_s(0.02);
    }
    kill(pid, SIGKILL);
    waitpid(pid, NULL, 0);
    d->pid = -1;
    return 128;
}

int th_stop(th_daemon *d, int sig) {
    if (d->pid <= 0) return -1;
    kill(d->pid, sig);
    int st = 0;
    waitpid(d->pid, &st, 0);
    d->pid = -1;
    return st;
}

void th_resp_free(th_resp *r) {
    free(r->body);
    memset(r, 0, sizeof *r);
}

static size_t on_body(char *p, size_t sz, size_t n, void *ud) {
    th_resp *r = ud;
    size_t add = sz * n;
    char *b = realloc(r->body, r->len + add + 1);
    if (!b) return 0;
    memcpy(b + r->len, p, add);
    r->body = b;
    r->len += add;
    b[r->len] = 0;
    return add;
}

/* Copies the value of header name (with ": ") from line into out. */
static void header(const char *line, const char *name, char *out, size_t cap) {
    size_t n = strlen(name);
    if (!strncasecmp(line, name, n)) snprintf(out, cap, "%.*s", (int)(cap - 1), line + n);
}

static size_t on_header(char *p, size_t sz, size_t n, void *ud) {
    th_resp *r = ud;
    size_t len = sz * n;
    char line[512];
    size_t m = len < sizeof line - 1 ? len : sizeof line - 1;
    memcpy(line, p, m);
    line[m] = 0;
    line[strcspn(line, "\r\n")] = 0;
    header(line, "Location: ", r->location, sizeof r->location);
    header(line, "Retry-After: ", r->retry_after, sizeof r->retry_after);
    header(line, "Content-Type: ", r->ctype, sizeof r->ctype);
    return len;
}

int th_http(const th_req *q, th_resp *out) {
    memset(out, 0, sizeof *out);
    CURL *c = curl_easy_init();
    if (!c) {
        out->status = -1;
        return -1;
    }
    char url[1024];
    snprintf(url, sizeof url, "%s%s", q->url, q->path);
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_CUSTOMREQUEST, q->method);
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(c, CURLOPT_WRITEDATA, out);
    curl_easy_setopt(c, CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(c, CURLOPT_HEADERDATA, out);
    curl_easy_setopt(c, CURLOPT_TIMEOUT, q->timeout > 0 ? q->timeout : 60L);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    struct curl_slist *h = NULL;
    char line[512];
    if (q->auth && *q->auth) {
        snprintf(line, sizeof line, "Authorization: %s", q->auth);
        h = curl_slist_append(h, line);
    }
    if (q->idem) {
        snprintf(line, sizeof line, "Idempotency-Key: %s", q->idem);
        h = curl_slist_append(h, line);
    }
    if (q->body) {
        h = curl_slist_append(h, "Content-Type: application/json");
        /* A declared body over the service's 1 MiB limit asks first (Expect: 100-continue),
         * as clients do for large bodies: the 413 then comes before the body is sent. Sent
         * whole, the server's early 413 and close can reset the connection before the client
         * reads the answer (seen through docker's port proxy under load). */
        h = curl_slist_append(h, !q->chunked && q->len > ((size_t)1 << 20) ? "Expect: 100-continue"
                                                                           : "Expect:");
        curl_easy_setopt(c, CURLOPT_POSTFIELDS, q->body);
        if (q->chunked)
            h = curl_slist_append(h, "Transfer-Encoding: chunked");
        else
            curl_easy_setopt(c, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)q->len);
    }
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, h);
    CURLcode rc = curl_easy_perform(c);
    curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &out->status);
    curl_slist_free_all(h);
    curl_easy_cleanup(c);
    if (rc != CURLE_OK) {
        if (!out->status) out->status = -1;
        return -1;
    }
    return 0;
}
