/* See cli_common.h. */
#define _GNU_SOURCE /* renameat2 */
#include "cli_common.h"
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

/* Reads fd (closed here unless 0) to its end, at most max bytes; name for the messages. */
static char *read_fd(const char *prog, int fd, const char *name, size_t max, size_t *len) {
    size_t cap = 65536, n = 0;
    char *buf = malloc(cap);
    for (;;) {
        if (!buf) {
            fprintf(stderr, "%s: out of memory reading %s\n", prog, name);
            break;
        }
        if (max && n > max) {
            fprintf(stderr, "%s: %s is larger than %zu bytes (%zu KiB), the limit for a job\n",
                    prog, name, max, max / 1024);
            free(buf);
            if (fd) close(fd);
            errno = EFBIG;
            return NULL;
        }
        if (n + 1 >= cap) {
            char *nb = realloc(buf, cap *= 2);
            if (!nb) free(buf);
            buf = nb;
            continue;
        }
        size_t want = cap - n - 1;
        if (max && want > max + 1 - n) want = max + 1 - n; /* one byte past max tells */
        ssize_t r = read(fd, buf + n, want);
        if (r < 0 && errno == EINTR) continue;
        if (r < 0) {
            fprintf(stderr, "%s: cannot read %s: %s\n", prog, name, strerror(errno));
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

char *cli_read_file(const char *prog, const char *path, size_t max, size_t *len) {
    int fd = strcmp(path, "-") ? open(path, O_RDONLY | O_CLOEXEC) : 0;
    if (fd < 0) {
        fprintf(stderr, "%s: cannot open %s: %s\n", prog, path, strerror(errno));
        return NULL;
    }
    return read_fd(prog, fd, strcmp(path, "-") ? path : "standard input", max, len);
}

char *cli_read_run_file(const char *prog, const char *path, size_t max, size_t *len) {
    const char *what = "";
    int fd = jp_open_regular(path, &what);
    if (fd == -2)
        fprintf(stderr,
                "%s: %s is %s, not a regular file: a run folder holds plain files "
                "only; nothing was read from it\n",
                prog, path, what);
    else if (fd < 0)
        fprintf(stderr, "%s: cannot open %s: %s\n", prog, path, strerror(errno));
    return fd < 0 ? NULL : read_fd(prog, fd, path, max, len);
}

void cli_print_errors(const char *prog, const api_errors *errs) {
    fprintf(stderr, "%s: invalid job (%d): %s\n", prog, errs->status, errs->detail);
    for (size_t i = 0; i < errs->n; i++)
        fprintf(stderr, "  %s: %s\n", errs->items[i].path[0] ? errs->items[i].path : "(body)",
                errs->items[i].message);
    if (errs->dropped) fprintf(stderr, "  ... and %zu more\n", errs->dropped);
}

int cli_load_request(const char *prog, const char *path, const char *scenario, api_request **out) {
    *out = NULL;
    size_t len = 2;
    char *text = path ? cli_read_file(prog, path, CLI_MAX_JOB, &len) : strdup("{}");
    if (!text) return (path && strcmp(path, "-")) || errno == EFBIG ? 2 : 1;
    api_request *req = malloc(sizeof *req);
    api_errors *errs = malloc(sizeof *errs);
    api_parse_opts po = {scenario, 1};
    int st = 1;
    if (!req || !errs)
        fprintf(stderr, "%s: out of memory\n", prog);
    else if (api_request_parse_opts(text, len, &po, req, errs)) {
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

int cli_opt(int argc, char **argv, int *i, const char *prog, const char *name, const char *s,
            const char **val) {
    const char *a = argv[*i];
    size_t l = strlen(name);
    if (!strncmp(a, "--", 2) && !strncmp(a + 2, name, l) && a[2 + l] == '=') {
        *val = a + 3 + l;
        return 1;
    }
    if ((!strncmp(a, "--", 2) && !strcmp(a + 2, name)) || (s && !strcmp(a, s))) {
        if (*i + 1 >= argc) {
            fprintf(stderr, "%s: %s needs a value\n", prog, a);
            return -1;
        }
        *val = argv[++*i];
        return 1;
    }
    return 0;
}

void cli_print_signals(FILE *f) {
    const dt_signal_info *sig = dt_signal_table();
    /* one group per sensor class (DIAGNOSTICS.md 7), names wrapped at 88 columns under it */
    for (int c = 0; c < DT_NSENSORS; c++) {
        size_t col = (size_t)fprintf(f, "  %-14s", dt_sensor_name((dt_sensor)c));
        int first = 1;
        for (int i = 0; i < DT_NSIGNALS; i++) {
            if (sig[i].sensor != (dt_sensor)c) continue;
            size_t l = strlen(sig[i].name);
            if (!first && col + 1 + l > 88) {
                fputc('\n', f);
                col = (size_t)fprintf(f, "  %-14s", "");
                first = 1;
            }
            col += (size_t)fprintf(f, "%s%s", first ? "" : " ", sig[i].name);
            first = 0;
        }
        fputc('\n', f);
    }
}

static const int guard_sigs[3] = {SIGINT, SIGTERM, SIGHUP};
static atomic_int guard_got;

static void guard_handler(int sig) {
    int zero = 0;
    atomic_compare_exchange_strong(&guard_got, &zero, sig); /* the first one counts */
}

void cli_guard_begin(cli_guard *g) {
    atomic_store(&guard_got, 0);
    for (int i = 0; i < 3; i++) {
        g->caught[i] = 0;
        if (sigaction(guard_sigs[i], NULL, &g->old[i]) || g->old[i].sa_handler != SIG_DFL) continue;
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = guard_handler;
        sa.sa_flags = SA_RESTART;
        sigemptyset(&sa.sa_mask);
        g->caught[i] = !sigaction(guard_sigs[i], &sa, NULL);
    }
}

int cli_interrupted(const cli_guard *g) {
    (void)g;
    return atomic_load(&guard_got);
}

void cli_guard_end(cli_guard *g) {
    for (int i = 0; i < 3; i++)
        if (g->caught[i]) sigaction(guard_sigs[i], &g->old[i], NULL);
    int sig = atomic_load(&guard_got);
    if (sig) raise(sig);
}

void cli_random_name(const char *prefix, char *name, size_t cap) {
    static const char abc[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    unsigned char rnd[6];
    if (getrandom(rnd, sizeof rnd, 0) != (ssize_t)sizeof rnd) {
        unsigned long x = (unsigned long)getpid() * 2654435761u ^ (unsigned long)rand();
        for (size_t i = 0; i < sizeof rnd; i++, x >>= 5)
            rnd[i] = (unsigned char)(x ^ (unsigned)rand());
    }
    int l = snprintf(name, cap, "%s", prefix);
    if (l < 0) l = 0;
    for (size_t i = 0; i < sizeof rnd && (size_t)l + 1 < cap; i++)
        name[l++] = abc[rnd[i] % 62];
    name[(size_t)l < cap ? (size_t)l : cap - 1] = '\0';
}

/* ---- the CSV of a signal ------------------------------------------------------------------ */

float *cli_read_record(const char *prog, const char *dir, const char *name, size_t n, int *st) {
    char path[PATH_MAX + 120];
    snprintf(path, sizeof path, "%s/signals/%s.csv", dir, name);
    size_t len;
    char *text = cli_read_run_file(prog, path, 0, &len);
    *st = 2;
    if (!text) return NULL;
    size_t k = 0, line = 0;
    float *data = malloc((n ? n : 1) * sizeof *data);
    const char *why = data ? jp_rundir_parse_record(text, len, name, n, data, &k, &line) : NULL;
    free(text);
    if (!data) {
        fprintf(stderr, "%s: out of memory\n", prog);
        *st = 1;
        return NULL;
    }
    if (why || k != n) {
        if (why)
            fprintf(stderr, "%s: %s: line %zu: %s\n", prog, path, line, why);
        else
            fprintf(stderr,
                    "%s: %s: expected %zu samples (summary.samples of job.json), read %zu\n", prog,
                    path, n, k);
        free(data);
        return NULL;
    }
    *st = 0;
    return data;
}

/* ---- the PNG of drivetrain plot ---------------------------------------------------------- */

int cli_png_plan(const char *prog, const char *out, cli_png_target *pp) {
    memset(pp, 0, sizeof *pp);
    if (!strcmp(out, "-")) {
        if (isatty(1)) {
            fprintf(stderr,
                    "%s: --out -: standard output is a terminal; redirect it to a file "
                    "or a pipe\n",
                    prog);
            return 2;
        }
        pp->way = CLI_PNG_STDOUT;
        return 0;
    }
    size_t ol = strlen(out);
    if (!ol || ol >= PATH_MAX || out[ol - 1] == '/') {
        fprintf(stderr, "%s: --out %s: %s\n", prog, out,
                ol >= PATH_MAX ? "the path is too long"
                : !ol          ? "empty"
                               : "names a folder, not a file");
        return 2;
    }
    const char *sl = strrchr(out, '/');
    const char *base = sl ? sl + 1 : out;
    if (strlen(base) > NAME_MAX) {
        fprintf(stderr, "%s: --out: the file name is %zu bytes long; a name has at most %d\n", prog,
                strlen(base), NAME_MAX);
        return 2;
    }
    snprintf(pp->base, sizeof pp->base, "%s", base);
    if (!sl)
        snprintf(pp->dir, sizeof pp->dir, ".");
    else if (sl == out)
        snprintf(pp->dir, sizeof pp->dir, "/");
    else
        snprintf(pp->dir, sizeof pp->dir, "%.*s", (int)(sl - out), out);
    struct stat st;
    if (lstat(out, &st)) {
        int err = errno;
        struct stat ds;
        if (err != ENOENT) {
            fprintf(stderr, "%s: cannot use %s: %s\n", prog, out, strerror(err));
            return 2;
        }
        if (stat(pp->dir, &ds) || !S_ISDIR(ds.st_mode)) {
            fprintf(stderr, "%s: cannot create %s: %s: %s\n", prog, out, pp->dir,
                    errno && !S_ISDIR(ds.st_mode) ? strerror(errno) : "not a folder");
            return 2;
        }
        if (access(pp->dir, W_OK | X_OK)) {
            fprintf(stderr, "%s: cannot create %s: cannot write into %s: %s\n", prog, out, pp->dir,
                    strerror(errno));
            return 2;
        }
        pp->way = CLI_PNG_NEW;
        return 0;
    }
    if (S_ISLNK(st.st_mode)) {
        char target[PATH_MAX];
        ssize_t tl = readlink(out, target, sizeof target - 1);
        target[tl > 0 ? tl : 0] = '\0';
        if (stat(out, &st)) {
            fprintf(stderr,
                    "%s: %s is a symbolic link to %s, which is missing: nothing was "
                    "written\n",
                    prog, out, target);
            return 2;
        }
        pp->follow = 1;
    }
    if (S_ISDIR(st.st_mode)) {
        fprintf(stderr, "%s: %s is a folder: give --out a file name\n", prog, out);
        return 2;
    }
    if (!S_ISREG(st.st_mode) && !S_ISCHR(st.st_mode) && !S_ISBLK(st.st_mode) &&
        !S_ISFIFO(st.st_mode)) {
        fprintf(stderr, "%s: %s is neither a file nor a device: nothing was written\n", prog, out);
        return 2;
    }
    if (access(out, W_OK)) {
        fprintf(stderr, "%s: cannot write %s: %s\n", prog, out, strerror(errno));
        return 2;
    }
    pp->st = st;
    pp->way =
        S_ISREG(st.st_mode) && !pp->follow && st.st_nlink == 1 && !access(pp->dir, W_OK | X_OK)
            ? CLI_PNG_REPLACE
            : CLI_PNG_IN_PLACE;
    return 0;
}

int cli_png_write(const char *prog, const char *out, cli_png_target *pp, const unsigned char *png,
                  size_t len) {
    if (pp->way == CLI_PNG_STDOUT) {
        if (jp_write_all(1, png, len)) {
            fprintf(stderr, "%s: cannot write standard output: %s\n", prog, strerror(errno));
            return 1;
        }
        return 0;
    }
    cli_guard g;
    cli_guard_begin(&g);
    int rc = 1, pfd = -1, fd = -1;
    char tmp[64] = "";
    if (pp->way == CLI_PNG_NEW || pp->way == CLI_PNG_REPLACE) {
        pfd = open(pp->dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        for (int tries = 0; pfd >= 0 && fd < 0 && tries < 100; tries++) {
            cli_random_name(".drivetrain-plot-", tmp, sizeof tmp);
            fd = openat(pfd, tmp, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
            if (fd < 0 && errno != EEXIST) break;
        }
        if (fd < 0) {
            fprintf(stderr, "%s: cannot create a file in %s: %s\n", prog, pp->dir, strerror(errno));
            tmp[0] = '\0';
            goto out;
        }
        if (pp->way == CLI_PNG_REPLACE) { /* the new file takes the old one's mode and owner */
            int own = pp->st.st_uid == geteuid() && pp->st.st_gid == getegid();
            if (!own && fchown(fd, pp->st.st_uid, pp->st.st_gid)) {
                /* not ours to give away: write into the file itself instead */
                close(fd);
                fd = -1;
                unlinkat(pfd, tmp, 0);
                tmp[0] = '\0';
                pp->way = CLI_PNG_IN_PLACE;
            } else {
                fchmod(fd, pp->st.st_mode & 07777);
            }
        }
    }
    if (pp->way == CLI_PNG_IN_PLACE) {
        int fl = O_WRONLY | O_CLOEXEC | (pp->follow ? 0 : O_NOFOLLOW) |
                 (S_ISREG(pp->st.st_mode) ? O_TRUNC : 0);
        fd = open(out, fl);
        if (fd < 0) {
            fprintf(stderr, "%s: cannot open %s: %s\n", prog, out, strerror(errno));
            goto out;
        }
    }
    if (jp_write_all(fd, png, len)) {
        fprintf(stderr, "%s: cannot write %s: %s\n", prog, out, strerror(errno));
        goto out;
    }
    int cl = close(fd);
    fd = -1;
    if (cl) {
        fprintf(stderr, "%s: cannot write %s: %s\n", prog, out, strerror(errno));
        goto out;
    }
    if (tmp[0] && cli_interrupted(&g)) goto out;
    if (tmp[0]) {
        int r = renameat2(pfd, tmp, pfd, pp->base, pp->way == CLI_PNG_NEW ? RENAME_NOREPLACE : 0);
        if (r && pp->way == CLI_PNG_NEW && (errno == EINVAL || errno == ENOSYS)) {
            struct stat st;
            if (fstatat(pfd, pp->base, &st, AT_SYMLINK_NOFOLLOW))
                r = renameat(pfd, tmp, pfd, pp->base);
            else
                errno = EEXIST;
        }
        if (r) {
            fprintf(stderr, "%s: cannot %s %s: %s\n", prog,
                    errno == EEXIST ? "create (it appeared meanwhile and was left as it is)"
                                    : "rename the new file to",
                    out, strerror(errno));
            goto out;
        }
        tmp[0] = '\0';
    }
    rc = 0;
out:
    if (fd >= 0) close(fd);
    if (tmp[0] && unlinkat(pfd, tmp, 0))
        fprintf(stderr, "%s: could not remove the temporary %s/%s: %s\n", prog, pp->dir, tmp,
                strerror(errno));
    if (pfd >= 0) close(pfd);
    if (rc && cli_interrupted(&g))
        fprintf(stderr, "%s: interrupted: %s was not written\n", prog, out);
    cli_guard_end(&g);
    return rc;
}

int cli_png_render(const char *prog, const char *out, cli_png_target *t, const render_spec *spec) {
    unsigned char *png = NULL;
    size_t len = 0;
    char err[300];
    render_status rs = render_plot(spec, &png, &len, err, sizeof err);
    int st;
    if (rs != RENDER_OK) {
        fprintf(stderr, "%s: rendering failed: %s: %s\n", prog, render_strerror(rs), err);
        st = 1;
    } else {
        st = cli_png_write(prog, out, t, png, len);
    }
    render_free(png);
    return st;
}
