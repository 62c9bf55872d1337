/* serve: `drivetrain serve`, the HTTP daemon. Configuration, start-up order, signals.
 *
 * Threads: the main thread only waits for SIGTERM/SIGINT (sigwait; the signals are blocked
 * in every thread, so no handler runs anywhere); MHD's pool threads answer HTTP (http.c);
 * N worker threads run jobs (queue.c); one keeper thread is the node's heartbeat (keeper.c).
 * Start: open + migrate the store (an SQLite file, or PostgreSQL shared with other nodes) ->
 * register this node (its claims' lease) -> SQLite: every interrupted job back to queued, all
 * queued single jobs into the queue oldest first; PostgreSQL: only lapsed leases rescued, the
 * workers claim from the store (study jobs always stay in the store) -> workers -> keeper ->
 * listen (so /healthz answers only when all are up) -> "listening on HOST:PORT" on stderr ->
 * --port-file: the bound port written to the file (temp file + rename: a reader sees all of
 * it or nothing), the machine-readable start contract the tests and scripts wait on.
 * Stop (SIGTERM/SIGINT): stop the HTTP daemon (no new requests; those in flight finish) ->
 * let running jobs finish within --grace seconds, then cancel them back to queued -> stop
 * the keeper (leases renewed through the grace) -> the node's row says it left -> close the
 * store -> remove the --port-file -> exit 0. A second signal during the grace period is not
 * needed: the grace is bounded. A node id is one live node's: a start under a live node's
 * --node-id exits 1 having changed nothing; a node whose id another start took over (it
 * looked dead: stopped, or cut off from the database past its lease) stops the same way as
 * on SIGTERM and exits 1. */
#include "commands.h"
#include "http.h"
#include "keeper.h"
#include "queue.h"
#include "render.h"
#include "store.h"
#include "util.h"
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <unistd.h>

typedef struct {
    char listen[256];
    char db[1024];
    char token_file[1024];
    char allow_hosts[1024]; /* comma-separated; --allow-hosts adds to it */
    int workers, http_threads, max_heavy;
    long queue_size;
    double grace, job_timeout, max_duration;
    long max_samples;
    long max_study_jobs;
    double lease;
    char node_id[40];
    char port_file[1024];
} config;

static void usage(FILE *f) {
    fprintf(
        f,
        "usage: drivetrain serve [options]\n"
        "\n"
        "The HTTP service of ../shared/API.md. Every option can also come from the\n"
        "environment variable named after it; a flag wins over the variable.\n"
        "\n"
        "  --listen HOST:PORT   DRIVETRAIN_LISTEN       address (127.0.0.1:8080; port 0 picks\n"
        "                                               a free one, printed on stderr and\n"
        "                                               written to --port-file)\n"
        "  --db PATH|URL        DRIVETRAIN_DB           SQLite file (./var/drivetrain.db), or\n"
        "                                               postgresql://user@host:port/db: a\n"
        "                                               PostgreSQL database that several nodes\n"
        "                                               (serve processes) share\n"
        "  --lease SECONDS      DRIVETRAIN_LEASE        how long a node's claim on a job lasts\n"
        "                                               without its heartbeat before another\n"
        "                                               node takes the job over (30)\n"
        "  --node-id ID         DRIVETRAIN_NODE_ID      this node's name in /v1/nodes\n"
        "                                               (HOST-PID-RANDOM)\n"
        "  --workers N          DRIVETRAIN_WORKERS      simulation threads (number of cores)\n"
        "  --token-file PATH    DRIVETRAIN_TOKEN_FILE   require Authorization: Bearer <the\n"
        "                                               file's first line> (not /healthz)\n"
        "  --grace SECONDS      DRIVETRAIN_GRACE        on SIGTERM, time running jobs get to\n"
        "                                               finish before going back to queued (10)\n"
        "  --queue-size N       DRIVETRAIN_QUEUE_SIZE   waiting jobs before 503 (1000)\n"
        "  --http-threads N     DRIVETRAIN_HTTP_THREADS HTTP thread pool (4)\n"
        "  --max-heavy N        DRIVETRAIN_MAX_HEAVY    study tables, rankings and plots\n"
        "                                               served at once; more get 503 with\n"
        "                                               Retry-After (2)\n"
        "  --job-timeout S      DRIVETRAIN_JOB_TIMEOUT  wall seconds per job, its simulation\n"
        "                                               and its results, then failed (300)\n"
        "  --max-duration S     DRIVETRAIN_MAX_DURATION simulated seconds per job (30)\n"
        "  --max-samples N      DRIVETRAIN_MAX_SAMPLES  kept samples per signal (600000)\n"
        "  --max-study-jobs N   DRIVETRAIN_MAX_STUDY_JOBS jobs one study may expand into\n"
        "                                               (100000)\n"
        "  --allow-hosts NAMES  DRIVETRAIN_ALLOW_HOSTS  more names the Host header may carry,\n"
        "                                               comma-separated (repeatable)\n"
        "  --port-file FILE     DRIVETRAIN_PORT_FILE    once listening, write the bound port\n"
        "                                               to FILE as one line \"PORT\\n\" (made\n"
        "                                               whole by a rename: it exists only\n"
        "                                               complete); removed at a clean stop\n"
        "\n"
        "Requests whose Host header is not localhost, an IP address, the --listen host or\n"
        "one of --allow-hosts get 421 (a web page reaching the service through a DNS name it\n"
        "controls, DNS rebinding); state-changing requests from another site's Origin get 403.\n"
        "Logs one line per request and per job transition on stderr (control bytes escaped).\n");
}

static int parse_long(const char *s, long lo, long hi, long *out) {
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (!*s || *end || errno || v < lo || v > hi) return -1;
    *out = v;
    return 0;
}

static int parse_double(const char *s, double lo, double hi, double *out) {
    char *end;
    double v = strtod(s, &end);
    if (!*s || *end || !(v >= lo && v <= hi)) return -1;
    *out = v;
    return 0;
}

/* Sets one option by name from text. 0 ok, -1 bad value. */
static int set_option(config *c, const char *name, const char *v) {
    long l;
    if (!strcmp(name, "listen")) return snprintf(c->listen, sizeof c->listen, "%s", v) > 0 ? 0 : -1;
    if (!strcmp(name, "db")) return snprintf(c->db, sizeof c->db, "%s", v) > 0 ? 0 : -1;
    if (!strcmp(name, "token-file"))
        return snprintf(c->token_file, sizeof c->token_file, "%s", v) >= 0 ? 0 : -1;
    if (!strcmp(name, "workers")) {
        if (parse_long(v, 1, 256, &l)) return -1;
        c->workers = (int)l;
        return 0;
    }
    if (!strcmp(name, "http-threads")) {
        if (parse_long(v, 1, 64, &l)) return -1;
        c->http_threads = (int)l;
        return 0;
    }
    if (!strcmp(name, "max-heavy")) {
        if (parse_long(v, 1, 64, &l)) return -1;
        c->max_heavy = (int)l;
        return 0;
    }
    if (!strcmp(name, "allow-hosts")) {
        size_t used = strlen(c->allow_hosts);
        int k = snprintf(c->allow_hosts + used, sizeof c->allow_hosts - used, "%s%s",
                         used ? "," : "", v);
        return k > 0 && (size_t)k < sizeof c->allow_hosts - used ? 0 : -1;
    }
    if (!strcmp(name, "queue-size")) return parse_long(v, 1, 1000000, &c->queue_size);
    if (!strcmp(name, "max-samples")) return parse_long(v, 1, 100000000, &c->max_samples);
    if (!strcmp(name, "max-study-jobs")) return parse_long(v, 1, 10000000, &c->max_study_jobs);
    if (!strcmp(name, "grace")) return parse_double(v, 0, 86400, &c->grace);
    if (!strcmp(name, "lease")) return parse_double(v, 1, 3600, &c->lease);
    if (!strcmp(name, "node-id")) {
        size_t n = strlen(v);
        if (n == 0 || n >= sizeof c->node_id ||
            strspn(v, "abcdefghijklmnopqrstuvwxyz"
                      "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
                      "0123456789._-") != n)
            return -1;
        memcpy(c->node_id, v, n + 1);
        return 0;
    }
    if (!strcmp(name, "port-file"))
        return snprintf(c->port_file, sizeof c->port_file, "%s", v) > 0 &&
                       strlen(v) < sizeof c->port_file - 16
                   ? 0
                   : -1;
    if (!strcmp(name, "job-timeout")) return parse_double(v, 0, 1e6, &c->job_timeout);
    if (!strcmp(name, "max-duration")) return parse_double(v, 0, 1e6, &c->max_duration);
    return -2;
}

static const char *const option_names[] = {
    "listen",       "db",          "workers",      "token-file",  "grace",          "queue-size",
    "http-threads", "job-timeout", "max-duration", "max-samples", "max-study-jobs", "allow-hosts",
    "lease",        "node-id",     "max-heavy",    "port-file"};

static int configure(config *c, int argc, char **argv) {
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    *c = (config){.listen = "127.0.0.1:8080",
                  .db = "./var/drivetrain.db",
                  .workers = cores > 0 ? (int)cores : 1,
                  .http_threads = 4,
                  .max_heavy = SRV_MAX_HEAVY_DEFAULT,
                  .queue_size = 1000,
                  .grace = 10,
                  .job_timeout = 300,
                  .max_duration = 30,
                  .max_samples = 600000,
                  .max_study_jobs = 100000,
                  .lease = 30};
    for (size_t i = 0; i < sizeof option_names / sizeof option_names[0]; i++) {
        char env[64] = "DRIVETRAIN_";
        size_t k = strlen(env);
        for (const char *p = option_names[i]; *p && k < sizeof env - 1; p++)
            env[k++] = *p == '-' ? '_' : (char)(*p >= 'a' && *p <= 'z' ? *p - 32 : *p);
        env[k] = 0;
        const char *v = getenv(env);
        if (v && *v && set_option(c, option_names[i], v)) {
            fprintf(stderr, "drivetrain serve: bad value '%s' in %s\n", v, env);
            return 2;
        }
    }
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            usage(stdout);
            return 1;
        }
        if (strncmp(argv[i], "--", 2)) {
            fprintf(stderr, "drivetrain serve: unexpected argument '%s'\n", argv[i]);
            return 2;
        }
        char name[64];
        const char *eq = strchr(argv[i], '='), *v;
        if (eq) {
            snprintf(name, sizeof name, "%.*s", (int)(eq - argv[i] - 2), argv[i] + 2);
            v = eq + 1;
        } else {
            snprintf(name, sizeof name, "%s", argv[i] + 2);
            if (i + 1 >= argc) {
                fprintf(stderr, "drivetrain serve: --%s needs a value\n", name);
                return 2;
            }
            v = argv[++i];
        }
        int rc = set_option(c, name, v);
        if (rc == -2) {
            fprintf(stderr, "drivetrain serve: unknown option --%s\n", name);
            usage(stderr);
            return 2;
        }
        if (rc) {
            fprintf(stderr, "drivetrain serve: bad value '%s' for --%s\n", v, name);
            return 2;
        }
    }
    return 0;
}

/* "HOST:PORT", "[v6]:PORT" or ":PORT". */
static int split_listen(const char *s, char *host, size_t hlen, int *port) {
    const char *colon = strrchr(s, ':');
    if (!colon) return -1;
    long p;
    if (parse_long(colon + 1, 0, 65535, &p)) return -1;
    const char *h = s;
    size_t n = (size_t)(colon - s);
    if (n >= 2 && h[0] == '[' && h[n - 1] == ']') {
        h++;
        n -= 2;
    }
    if (n == 0) {
        h = "0.0.0.0";
        n = strlen(h);
    }
    if (n >= hlen) return -1;
    memcpy(host, h, n);
    host[n] = 0;
    *port = (int)p;
    return 0;
}

/* The first line of the token file, trailing blanks cut. NULL with *why set when the file
 * cannot be opened or read (strerror) or holds no token ("it is empty"). */
static char *read_token(const char *path, const char **why) {
    FILE *f = fopen(path, "r");
    if (!f) {
        *why = strerror(errno);
        return NULL;
    }
    char buf[4096];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    int rerr = ferror(f) ? errno : 0;
    fclose(f);
    if (rerr) {
        *why = strerror(rerr);
        return NULL;
    }
    buf[n] = 0;
    if (n == sizeof buf - 1 && strcspn(buf, "\r\n") == n) { /* never cut a token */
        *why = "its first line is longer than 4095 bytes";
        return NULL;
    }
    buf[strcspn(buf, "\r\n")] = 0;
    size_t len = strlen(buf);
    while (len && (buf[len - 1] == ' ' || buf[len - 1] == '\t'))
        buf[--len] = 0;
    *why = "its first line is empty";
    return len ? strdup(buf) : NULL;
}

/* One daemon per database: two would both re-run the recovered jobs. A flock on a file beside
 * the database (not on the database itself: closing any descriptor of it would drop SQLite's
 * POSIX locks) held for the life of the process; the kernel drops it on kill -9. */
static int lock_db(const char *db) {
    char path[1100];
    snprintf(path, sizeof path, "%s.serve-lock", db);
    int fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return -1;
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        close(fd);
        return -2;
    }
    return fd;
}

/* The start contract: "PORT\n" into path, through a temp file beside it and a rename, so a
 * reader that sees the file sees all of it. 0, or -1 with errno's words in why. */
static int write_port_file(const char *path, int port, const char **why) {
    char tmp[1100];
    snprintf(tmp, sizeof tmp, "%s.%d.tmp", path, (int)getpid());
    FILE *f = fopen(tmp, "w");
    if (!f) {
        *why = strerror(errno);
        return -1;
    }
    int ok = fprintf(f, "%d\n", port) > 0;
    ok = fclose(f) == 0 && ok;
    if (!ok || rename(tmp, path) != 0) {
        *why = strerror(errno);
        unlink(tmp);
        return -1;
    }
    return 0;
}

static void push_recovered(const char *id, void *ctx) {
    srv_queue_push(ctx, id, 0);
}

/* --node-id, or HOST-PID-RANDOM (unique per start: a restarted node is a new node, and the
 * leases of its previous life lapse like a dead node's). */
static void node_identity(const config *c, srv_node_info *n) {
    char host[128] = "localhost";
    if (gethostname(host, sizeof host) != 0) snprintf(host, sizeof host, "localhost");
    host[sizeof host - 1] = 0;
    snprintf(n->host, sizeof n->host, "%s", host);
    if (c->node_id[0]) {
        snprintf(n->id, sizeof n->id, "%s", c->node_id);
    } else {
        char rnd[40];
        srv_new_id(rnd); /* random hex */
        snprintf(n->id, sizeof n->id, "%.20s-%d-%.6s", host, (int)getpid(), rnd);
    }
    srv_now_rfc3339(n->started_at);
}

int cmd_serve(int argc, char **argv) {
    config c;
    int rc = configure(&c, argc, argv);
    if (rc) return rc == 1 ? 0 : rc;
    char host[256];
    int port;
    if (split_listen(c.listen, host, sizeof host, &port)) {
        fprintf(stderr, "drivetrain serve: --listen wants HOST:PORT, got '%s'\n", c.listen);
        return 2;
    }
    /* A URL is never taken for a file path (it would become folders named after it). */
    const char *scheme_end = strstr(c.db, "://");
    int pg = !strncmp(c.db, "postgresql://", 13) || !strncmp(c.db, "postgres://", 11);
    if (scheme_end && !pg) {
        fprintf(stderr,
                "drivetrain serve: --db (DRIVETRAIN_DB) '%.*s://...' is a URL of a scheme no "
                "store speaks: give postgresql://... or the path of an SQLite file (default "
                "./var/drivetrain.db)\n",
                (int)(scheme_end - c.db > 20 ? 20 : scheme_end - c.db), c.db);
        return 2;
    }
    char *token = NULL;
    if (c.token_file[0]) {
        const char *why = "";
        token = read_token(c.token_file, &why);
        if (!token) {
            fprintf(stderr,
                    "drivetrain serve: cannot read a token from %s (DRIVETRAIN_TOKEN_FILE"
                    " or --token-file): %s\n",
                    c.token_file, why);
            return 2;
        }
    }

    /* Block the stop signals (and SIGPIPE) before any thread exists, so every thread
     * inherits the mask and only sigwait below sees them. */
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &set, NULL);

    char err[512] = "";
    srv_store *st = srv_store_open(c.db, c.workers + c.http_threads + 2, err, sizeof err);
    if (!st) {
        fprintf(stderr, "drivetrain serve: %s\n", err);
        free(token);
        return 1;
    }
    /* SQLite: one daemon per file. PostgreSQL: any number of nodes, the database arbitrates. */
    int lockfd = srv_store_shared(st) ? INT_MAX : lock_db(c.db);
    if (lockfd < 0) {
        fprintf(stderr, "drivetrain serve: %s\n",
                lockfd == -2 ? "another drivetrain serve uses this database"
                             : "cannot create the lock file beside the database");
        srv_store_close(st);
        free(token);
        return 1;
    }
    srv_queue_opts qo = {c.workers, (size_t)c.queue_size, c.job_timeout, (size_t)c.max_samples,
                         0.5};
    srv_node_info node = {.workers = c.workers, .lease = c.lease};
    node_identity(&c, &node);
    srv_node_live live;
    srv_status reg = srv_store_node_register(st, &node, &live);
    if (reg != SRV_OK) {
        if (reg == SRV_CONFLICT)
            fprintf(stderr,
                    "drivetrain serve: node id '%s' belongs to a live node (host %s, started "
                    "%s, last heartbeat %s): it counts as dead only %.1f s from now if it "
                    "stops; stop it first or give another --node-id (DRIVETRAIN_NODE_ID). "
                    "Nothing was changed\n",
                    node.id, live.host, live.started_at, live.heartbeat_at,
                    (double)(live.dead_in_ms > 0 ? live.dead_in_ms : 0) / 1000.0);
        else
            fprintf(stderr, "drivetrain serve: cannot register node %s in the store\n", node.id);
        srv_store_close(st);
        free(token);
        return 1;
    }
    /* The render threads (one OSMesa context each) start now, not on the first plot
     * request, so that request does not pay for their set-up. */
    if (render_init(NULL, err, sizeof err) != RENDER_OK)
        fprintf(stderr, "drivetrain serve: plots unavailable: %s\n", err);
    srv_queue *q = srv_queue_new(st, &qo);
    int n = 0;
    srv_status rec = q ? srv_store_recover(st, push_recovered, q, &n) : SRV_ERROR;
    if (rec != SRV_OK || srv_queue_start(q) != SRV_OK) {
        fprintf(stderr, "drivetrain serve: cannot start the queue\n");
        srv_queue_free(q);
        srv_store_close(st);
        free(token);
        return 1;
    }
    if (n > 0) fprintf(stderr, "queue: %d job(s) recovered from the store\n", n);
    srv_keeper *keeper = srv_keeper_start(q, st, c.lease);
    if (!keeper) {
        fprintf(stderr, "drivetrain serve: cannot start the node's heartbeat\n");
        srv_queue_stop(q, 0);
        srv_queue_free(q);
        srv_store_close(st);
        free(token);
        return 1;
    }
    srv_ctx ctx = {st,
                   q,
                   {(size_t)c.max_samples, c.max_duration, c.job_timeout, token,
                    (size_t)c.max_study_jobs, c.allow_hosts[0] ? c.allow_hosts : NULL, c.max_heavy},
                   node.id};
    int bound = 0;
    srv_http *h = srv_http_start(&ctx, host, port, c.http_threads, &bound, err, sizeof err);
    if (!h) {
        fprintf(stderr, "drivetrain serve: %s\n", err);
        srv_queue_stop(q, 0);
        srv_keeper_stop(keeper);
        srv_store_node_leave(st);
        srv_queue_free(q);
        srv_store_close(st);
        free(token);
        return 1;
    }
    fprintf(stderr, "drivetrain serve: node %s, %d worker(s), db %s%s\n", node.id, c.workers,
            srv_store_where(st), token ? ", token required" : "");
    fprintf(stderr, "listening on %s:%d\n", host, bound);
    fflush(stderr);
    const char *why = "";
    if (c.port_file[0] && write_port_file(c.port_file, bound, &why)) {
        fprintf(stderr,
                "drivetrain serve: cannot write the port to %s (--port-file or "
                "DRIVETRAIN_PORT_FILE): %s\n",
                c.port_file, why);
        srv_http_stop(h);
        render_shutdown();
        srv_queue_stop(q, 0);
        srv_keeper_stop(keeper);
        srv_store_node_leave(st);
        srv_queue_free(q);
        srv_store_close(st);
        if (lockfd != INT_MAX) close(lockfd);
        free(token);
        return 1;
    }

    int sig = 0;
    sigset_t stop;
    sigemptyset(&stop);
    sigaddset(&stop, SIGTERM);
    sigaddset(&stop, SIGINT);
    while (sigwait(&stop, &sig) != 0) {
    }
    int lost = srv_keeper_lost_id(keeper);
    if (lost)
        fprintf(stderr,
                "drivetrain serve: node id '%s' was taken over by another start; "
                "stopping (grace %g s)\n",
                node.id, c.grace);
    else
        fprintf(stderr, "drivetrain serve: %s, stopping (grace %g s)\n",
                sig == SIGTERM ? "SIGTERM" : "SIGINT", c.grace);
    srv_http_stop(h);
    render_shutdown();
    srv_queue_stop(q, c.grace);
    srv_keeper_stop(keeper); /* after the workers: leases renewed through the grace period */
    srv_store_node_leave(st);
    srv_queue_free(q);
    srv_store_close(st);
    if (lockfd != INT_MAX) close(lockfd);
    free(token);
    if (c.port_file[0]) unlink(c.port_file);
    fprintf(stderr, "drivetrain serve: stopped\n");
    return lost ? 1 : 0;
}
