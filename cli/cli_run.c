/* drivetrain run JOB.json|- --out DIR [--scenario NAME]: one simulation, its files on disk.
 *
 * Order: read and validate the job (bad input: exit 2, nothing touched); look at DIR and say
 * now, before simulating, anything that stands in the way (exit 2, nothing touched);
 * simulate; write; put in place.
 *
 * What DIR may be (nothing else is touched, ever):
 *  - missing: its missing parents are made (after the simulation), the run is written into a
 *    fresh .drivetrain-run-XXXXXX beside it and renamed to DIR (never over anything that
 *    appeared meanwhile); on failure the temporary folder and the parents made are removed;
 *  - an empty folder (a mount point, a folder the user may write under a parent they may
 *    not): written in place, so its mode, owner and group stay; on failure emptied again;
 *  - a previous run: a folder holding the marker .drivetrain-run (first line MARKER_LINE),
 *    which run writes last, and besides it only what run writes (job.json, signals/NAME.csv,
 *    spectra/NAME.json of known signals, tsa/pinion.csv, tsa/wheel.csv), all plain files
 *    and folders. It is replaced: the
 *    new run is built beside it and exchanged with it in one rename (RENAME_EXCHANGE), then
 *    the old one is removed; where DIR cannot be renamed (a mount point, a parent the user
 *    cannot write) the old run's files are removed and the new ones written in place.
 * Anything else (a file, a folder with other files, no marker) is refused with what was found.
 * Names are checked up front (a path of PATH_MAX bytes or more, a name over NAME_MAX); files
 * are created with O_EXCL | O_NOFOLLOW relative to an open folder, temporaries with random
 * names in DIR's parent (fixed length, whatever DIR's name).
 *
 * Signals: in the write phase SIGINT, SIGTERM and SIGHUP (those at their default action) are
 * blocked; the writers look for a pending one between files, the partial output is removed,
 * and the signal is then let through (status 128 + signal). Whatever could not be removed is
 * named, with exit 1.
 *
 * Files: the run folder's format is products/rundir.h's (signals/NAME.csv, spectra/NAME.json,
 * tsa/SHAFT.csv, job.json, the marker), made from the job's products (jp_make, products.h:
 * the summary with its diagnostics, the Hann spectra and the TSA as float32, as the worker
 * makes them), so the bytes are the service's. This file chooses the folder, streams, writes
 * in parallel and cleans up.
 *
 * Threads: jp_make runs on T makers (default 2) on the FFTW plans the streamer made during
 * the simulation, the summary beside the spectra, and each part is written by the maker that
 * made it as soon as it is made (jp_opts.made): one file formatted into one buffer and
 * written with one write(2) (the CSVs: already formatted by the streamer, linked in place). */
#define _GNU_SOURCE /* renameat2, statx */
#include "cli_common.h"
#include "commands.h"
#include "products.h"
#include "rundir.h"
#include "spectra.h"
#include "util.h"
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <malloc.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

static const char *PROG = "drivetrain run";

#define MARKER JP_RUNDIR_MARKER
#define MARKER_LINE JP_RUNDIR_MARKER_LINE
#define TMP_PREFIX ".drivetrain-run-"

static void usage(FILE *f) {
    fprintf(f,
            "usage: drivetrain run JOB.json|- --out DIR [--scenario NAME] [--signals NAMES]\n"
            "                      [--threads N] [--quiet]\n"
            "\n"
            "Simulates one job (the body of POST /v1/jobs: scenario, params, solver, output,\n"
            "label; at most 1 MiB; '-' reads standard input; a run's own job.json stands for\n"
            "its input) and writes into DIR:\n"
            "  job.json            the job object as GET /v1/jobs/{id} serves it\n"
            "  signals/NAME.csv    header t,NAME; one row per kept sample\n"
            "  spectra/NAME.json   Hann amplitude spectrum with labelled peaks\n"
            "  tsa/SHAFT.csv       time-synchronous average of every signal (pinion, wheel)\n"
            "  " MARKER "      the marker of a run folder\n"
            "for every signal (--signals NAME,NAME,...: for those only; tsa/ and job.json still\n"
            "cover every signal). --scenario NAME (healthy, local, profile, both) alone runs that\n"
            "scenario's defaults; with JOB.json it replaces the file's scenario.\n"
            "DIR must not exist (its missing parent folders are made), be an empty folder\n"
            "(written in place), or be a previous run: a folder with the marker and nothing but\n"
            "what drivetrain run writes (replaced). Anything else is refused, untouched.\n"
            "Records and TSA are of the anti-aliased signal (output.anti_alias, default true:\n"
            "flat to 0.45 x sample rate, the transition band up to the Nyquist frequency marked\n"
            "in spectra/NAME.json as transition_band); output.anti_alias false samples the\n"
            "solution at the points. A job whose kinematic lines (fm, 2fm, 3fm, fm +- 3fp)\n"
            "reach 0.45 x sample rate (without anti_alias: the Nyquist frequency) gets a\n"
            "warning on standard error and in its summary, and runs.\n"
            "Options: -o DIR = --out DIR; --name=VALUE = --name VALUE; --threads 1..16 writers.\n"
            "Exit status: 0 done, 1 simulation or I/O failure, 2 bad usage, invalid job or an\n"
            "unusable DIR (every bad field listed by JSON path on standard error; nothing\n"
            "written); killed by SIGINT/SIGTERM/SIGHUP: nothing of the run is left.\n"
            "Signals by sensor class (SIGNAL names for drivetrain plot):\n");
    cli_print_signals(f);
}

/* ---- removing what this run made -------------------------------------------------------- */

typedef struct {
    size_t failed;
    char first[PATH_MAX + 160];
} rm_report;

static void rm_note(rm_report *r, const char *shown, int err) {
    if (!r->failed++) snprintf(r->first, sizeof r->first, "%s: %s", shown, strerror(err));
}

/* Removes name in dfd, a whole tree when it is a folder (links are removed, never followed).
 * shown names it in the report. */
static void rm_at(int dfd, const char *name, const char *shown, rm_report *r) {
    struct stat st;
    if (fstatat(dfd, name, &st, AT_SYMLINK_NOFOLLOW)) {
        if (errno != ENOENT) rm_note(r, shown, errno);
        return;
    }
    if (S_ISDIR(st.st_mode)) {
        int fd = openat(dfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
        DIR *d = fd >= 0 ? fdopendir(fd) : NULL;
        if (!d) {
            rm_note(r, shown, errno);
            if (fd >= 0) close(fd);
            return;
        }
        struct dirent *e;
        while ((e = readdir(d))) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
            char sub[PATH_MAX + 300];
            snprintf(sub, sizeof sub, "%s/%s", shown, e->d_name);
            rm_at(dirfd(d), e->d_name, sub, r);
        }
        closedir(d);
        if (unlinkat(dfd, name, AT_REMOVEDIR)) rm_note(r, shown, errno);
    } else if (unlinkat(dfd, name, 0)) {
        rm_note(r, shown, errno);
    }
}

/* Removes what run writes from the folder dfd (shown as dir): the marker first, so that a
 * half-removed run is never taken for a whole one. */
static void rm_run_files(int dfd, const char *dir, rm_report *r) {
    for (const char *const *e = jp_rundir_entries; *e; e++) {
        char shown[PATH_MAX + 20];
        snprintf(shown, sizeof shown, "%s/%s", dir, *e);
        rm_at(dfd, *e, shown, r);
    }
}

/* mkdtemp relative to a folder: prefix + 6 random letters, mode 0700. 0 or -1 (errno). */
static int mkdtemp_at(int pfd, const char *prefix, char *name, size_t cap) {
    for (int tries = 0; tries < 100; tries++) {
        cli_random_name(prefix, name, cap);
        if (!mkdirat(pfd, name, 0700)) return 0;
        if (errno != EEXIST) return -1;
    }
    return -1;
}

/* ---- what --out names --------------------------------------------------------------------- */

typedef enum { OUT_ABSENT, OUT_EMPTY, OUT_RUN } out_kind;

typedef struct {
    out_kind kind;
    char dir[PATH_MAX];    /* the folder (a symbolic link to a folder: the folder) */
    char parent[PATH_MAX]; /* its parent */
    char base[NAME_MAX + 1];
    int swap;       /* OUT_RUN: build aside and exchange (else replace in place) */
    struct stat st; /* OUT_EMPTY, OUT_RUN: the folder's */
} out_plan;

static const char *const WHAT_TO_DO =
    "Nothing was touched: give --out a new folder, an empty one, or a previous run's.";

/* parent of path into out ("." or "/" at the top). */
static void parent_of(const char *path, char *out, size_t cap) {
    snprintf(out, cap, "%s", path);
    char *sl = strrchr(out, '/');
    if (!sl)
        snprintf(out, cap, ".");
    else if (sl == out)
        out[1] = '\0';
    else {
        *sl = '\0';
        for (size_t l = strlen(out); l > 1 && out[l - 1] == '/'; l--)
            out[l - 1] = '\0';
    }
}

/* Why DIR (missing or unreachable, lstat said err) cannot be made: the nearest ancestor that
 * exists must be a folder we may search and write. 0, or 2 with a message. */
static int check_makeable(const char *dir, int err) {
    char p[PATH_MAX], q[PATH_MAX];
    snprintf(p, sizeof p, "%s", dir);
    if (err != ENOENT && err != ENOTDIR && err != EACCES) {
        fprintf(stderr, "%s: cannot use %s: %s. %s\n", PROG, dir, strerror(err), WHAT_TO_DO);
        return 2;
    }
    struct stat st;
    for (;;) {
        parent_of(p, q, sizeof q);
        memcpy(p, q, sizeof p);
        if (!stat(p, &st)) break;
        if ((errno != ENOENT && errno != ENOTDIR && errno != EACCES) || !strcmp(p, ".") ||
            !strcmp(p, "/")) {
            fprintf(stderr, "%s: cannot make %s: %s: %s\n", PROG, dir, p, strerror(errno));
            return 2;
        }
    }
    if (!S_ISDIR(st.st_mode)) {
        fprintf(stderr, "%s: cannot make %s: %s is a file, not a folder\n", PROG, dir, p);
        return 2;
    }
    if (access(p, X_OK)) {
        fprintf(stderr, "%s: cannot make %s: cannot look into %s: %s\n", PROG, dir, p,
                strerror(errno));
        return 2;
    }
    if (err == ENOENT || err == ENOTDIR) {
        if (access(p, W_OK)) {
            fprintf(stderr, "%s: cannot make %s: cannot create folders in %s: %s\n", PROG, dir, p,
                    strerror(errno));
            return 2;
        }
        return 0;
    }
    fprintf(stderr, "%s: cannot use %s: %s\n", PROG, dir, strerror(err));
    return 2;
}

/* Does entry name (in dfd) belong to a run folder? Sets *marker for a valid marker. */
static int run_entry(int dfd, const char *name, int *marker, char *foreign, size_t cap,
                     size_t *nforeign);

static void note_foreign(const char *what, char *foreign, size_t cap, size_t *n) {
    if (!(*n)++) snprintf(foreign, cap, "%s", what);
}

/* Looks at the entries of folder dfd: *nentries, whether the marker is there, and the first
 * entry (of *nforeign) run does not write. -1 with errno when it cannot be read. */
static int scan_folder(int dfd, size_t *nentries, int *marker, char *foreign, size_t cap,
                       size_t *nforeign) {
    int fd = dup(dfd);
    DIR *d = fd >= 0 ? fdopendir(fd) : NULL;
    if (!d) {
        if (fd >= 0) close(fd);
        return -1;
    }
    *nentries = 0;
    struct dirent *e;
    errno = 0;
    while ((e = readdir(d))) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
        (*nentries)++;
        run_entry(dfd, e->d_name, marker, foreign, cap, nforeign);
    }
    int rc = errno ? -1 : 0;
    closedir(d);
    return rc;
}

static int run_entry(int dfd, const char *name, int *marker, char *foreign, size_t cap,
                     size_t *nforeign) {
    struct stat st;
    if (fstatat(dfd, name, &st, AT_SYMLINK_NOFOLLOW)) {
        note_foreign(name, foreign, cap, nforeign);
        return 0;
    }
    if (!strcmp(name, MARKER) && S_ISREG(st.st_mode)) {
        char line[64] = "";
        int fd = openat(dfd, name, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
        ssize_t r = fd >= 0 ? read(fd, line, sizeof line - 1) : -1;
        if (fd >= 0) close(fd);
        size_t ml = strlen(MARKER_LINE);
        if (r >= (ssize_t)ml + 1 && !memcmp(line, MARKER_LINE "\n", ml + 1)) {
            *marker = 1;
            return 1;
        }
        note_foreign(name, foreign, cap, nforeign);
        return 0;
    }
    if (!strcmp(name, "job.json") && S_ISREG(st.st_mode)) return 1;
    int sigs = !strcmp(name, "signals"), specs = !strcmp(name, "spectra"),
        tsa = !strcmp(name, "tsa");
    if ((sigs || specs || tsa) && S_ISDIR(st.st_mode)) {
        int fd = openat(dfd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
        DIR *d = fd >= 0 ? fdopendir(fd) : NULL;
        if (!d) {
            if (fd >= 0) close(fd);
            note_foreign(name, foreign, cap, nforeign);
            return 0;
        }
        struct dirent *e;
        while ((e = readdir(d))) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
            struct stat fs;
            if (fstatat(dirfd(d), e->d_name, &fs, AT_SYMLINK_NOFOLLOW) || !S_ISREG(fs.st_mode) ||
                !jp_rundir_holds(name, e->d_name)) {
                char what[NAME_MAX + 16];
                snprintf(what, sizeof what, "%.8s/%s", name, e->d_name);
                note_foreign(what, foreign, cap, nforeign);
            }
        }
        closedir(d);
        return 1;
    }
    note_foreign(name, foreign, cap, nforeign);
    return 0;
}

/* Is the folder a mount point (it cannot be renamed)? */
static int is_mount_point(const char *dir, const struct stat *st, const char *parent) {
    struct stat ps;
    if (!stat(parent, &ps) && ps.st_dev != st->st_dev) return 1;
#ifdef STATX_ATTR_MOUNT_ROOT
    struct statx sx;
    if (!statx(AT_FDCWD, dir, AT_SYMLINK_NOFOLLOW, 0, &sx) &&
        (sx.stx_attributes_mask & STATX_ATTR_MOUNT_ROOT) &&
        (sx.stx_attributes & STATX_ATTR_MOUNT_ROOT))
        return 1;
#endif
    return 0;
}

/* Looks at --out and says what stands in the way. 0 with pl filled, or 2 with a message. */
static int plan_out(const char *out, out_plan *pl) {
    memset(pl, 0, sizeof *pl);
    size_t ol = strlen(out);
    if (ol >= PATH_MAX) {
        fprintf(stderr, "%s: the --out path is %zu bytes long; a path has at most %d. %s\n", PROG,
                ol, PATH_MAX - 1, WHAT_TO_DO);
        return 2;
    }
    for (const char *c = out; *c;) {
        size_t l = strcspn(c, "/");
        if (l > NAME_MAX) {
            fprintf(stderr,
                    "%s: a name in the --out path is %zu bytes long (\"%.40s...\"); "
                    "a name has at most %d. %s\n",
                    PROG, l, c, NAME_MAX, WHAT_TO_DO);
            return 2;
        }
        c += l;
        while (*c == '/')
            c++;
    }
    snprintf(pl->dir, sizeof pl->dir, "%s", out);
    for (size_t l = strlen(pl->dir); l > 1 && pl->dir[l - 1] == '/'; l--)
        pl->dir[l - 1] = '\0';
    struct stat st;
    int absent = 0;
    if (lstat(pl->dir, &st)) {
        int err = errno;
        if (check_makeable(pl->dir, err)) return 2;
        absent = 1;
    } else if (S_ISLNK(st.st_mode)) {
        char target[PATH_MAX];
        ssize_t tl = readlink(pl->dir, target, sizeof target - 1);
        target[tl > 0 ? tl : 0] = '\0';
        if (stat(pl->dir, &st) || !S_ISDIR(st.st_mode)) {
            fprintf(stderr, "%s: %s is a symbolic link to %s, which is %s. %s\n", PROG, pl->dir,
                    target, errno == ENOENT ? "missing" : "not a folder", WHAT_TO_DO);
            return 2;
        }
        char real[PATH_MAX];
        if (!realpath(pl->dir, real)) {
            fprintf(stderr, "%s: cannot follow %s: %s\n", PROG, pl->dir, strerror(errno));
            return 2;
        }
        return plan_out(real, pl); /* the folder it names, as if given */
    } else if (!S_ISDIR(st.st_mode)) {
        fprintf(stderr, "%s: %s exists and is a file, not a folder. %s\n", PROG, pl->dir,
                WHAT_TO_DO);
        return 2;
    }
    parent_of(pl->dir, pl->parent, sizeof pl->parent);
    const char *b = strrchr(pl->dir, '/');
    snprintf(pl->base, sizeof pl->base, "%s", b && b[1] ? b + 1 : pl->dir);
    pl->kind = OUT_ABSENT;
    if (absent) return 0;
    pl->st = st;
    int dfd = open(pl->dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    size_t n = 0, nforeign = 0;
    int marker = 0;
    char foreign[NAME_MAX + 16] = "";
    if (dfd < 0 || scan_folder(dfd, &n, &marker, foreign, sizeof foreign, &nforeign)) {
        fprintf(stderr, "%s: cannot read the folder %s: %s. %s\n", PROG, pl->dir, strerror(errno),
                WHAT_TO_DO);
        if (dfd >= 0) close(dfd);
        return 2;
    }
    close(dfd);
    if (n == 0) {
        if (access(pl->dir, W_OK | X_OK)) {
            fprintf(stderr, "%s: cannot write into %s: %s\n", PROG, pl->dir, strerror(errno));
            return 2;
        }
        pl->kind = OUT_EMPTY;
        return 0;
    }
    if (!marker || nforeign) {
        char more[64] = "";
        if (nforeign > 1) snprintf(more, sizeof more, " and %zu more", nforeign - 1);
        if (!marker)
            fprintf(stderr,
                    "%s: %s is not empty and is not a previous run (it has no %s, the marker "
                    "drivetrain run writes): it holds '%s'%s. %s\n",
                    PROG, pl->dir, MARKER, nforeign ? foreign : "job.json", more, WHAT_TO_DO);
        else
            fprintf(stderr,
                    "%s: %s holds a previous run and also '%s'%s, which drivetrain run did not "
                    "write. Nothing was touched: move that away or give --out another folder.\n",
                    PROG, pl->dir, foreign, more);
        return 2;
    }
    /* A previous run: everything in it must be removable by us, checked now. */
    static const char *const subs[] = {"", "/signals", "/spectra", "/tsa"};
    for (size_t i = 0; i < 4; i++) {
        char p[PATH_MAX + 16];
        snprintf(p, sizeof p, "%s%s", pl->dir, subs[i]);
        if (access(p, F_OK)) continue;
        if (access(p, W_OK | X_OK)) {
            fprintf(stderr,
                    "%s: cannot replace the previous run in %s: cannot remove files "
                    "from %s: %s. Nothing was touched.\n",
                    PROG, pl->dir, p, strerror(errno));
            return 2;
        }
    }
    pl->kind = OUT_RUN;
    pl->swap = strcmp(pl->base, ".") && strcmp(pl->base, "..") &&
               !is_mount_point(pl->dir, &st, pl->parent) && !access(pl->parent, W_OK | X_OK);
    return 0;
}

/* Makes the missing parent folders of path, as mkdir -p would, remembering them (made[i]
 * the length of the i-th prefix made, at most cap). 0 or -1 with a message. */
static int make_parents(const char *path, size_t *made, size_t cap, size_t *nmade) {
    char p[PATH_MAX];
    snprintf(p, sizeof p, "%s", path);
    *nmade = 0;
    for (char *c = p + 1; *c; c++) {
        if (*c != '/' || c[-1] == '/') continue;
        *c = '\0';
        int rc = mkdir(p, 0777);
        if (!rc && *nmade < cap) made[(*nmade)++] = (size_t)(c - p);
        int err = errno;
        *c = '/';
        if (rc && err != EEXIST) {
            *c = '\0';
            fprintf(stderr, "%s: cannot create %s: %s\n", PROG, p, strerror(err));
            return -1;
        }
    }
    return 0;
}

/* Removes the parent folders make_parents made, deepest first (only while empty). */
static void unmake_parents(const char *path, const size_t *made, size_t nmade, rm_report *r) {
    char p[PATH_MAX];
    for (size_t i = nmade; i-- > 0;) {
        snprintf(p, sizeof p, "%.*s", (int)made[i], path);
        if (rmdir(p)) rm_note(r, p, errno);
    }
}

/* ---- the CSVs, formatted while the simulation runs --------------------------------------- */

/* The streamer thread turns the record into the 51 CSV files as dt_simulate_told reports
 * samples final, so their formatting and writing (most of the write phase's CPU) overlap
 * the simulation on the second core. Nothing visible is created while the simulation runs:
 * the files are unnamed (O_TMPFILE) in a folder on the file system DIR will be on (DIR, its
 * parent, or the nearest existing ancestor when DIR's parents are still to be made), written
 * a chunk at a time from one small buffer, and linked under their names in the write phase
 * (a failed or killed run leaves nothing: an unnamed file vanishes with its last
 * descriptor). Where O_TMPFILE is refused (a file system without it), the texts are kept in
 * memory instead, in 2 MiB pages, and written by the writers. It starts by prefaulting the
 * record (untouched while the run integrates its discarded lead-in), which takes its ~2000
 * page faults off the simulating thread. Whatever goes wrong here (memory, a write), the
 * writers make the CSVs themselves as if there had been no streamer, and report the error.
 * The bytes are the writers' own. */
typedef struct {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    const dt_result *res; /* the record being filled (from the first report) */
    size_t ready;         /* samples final in it */
    int gone;             /* the record is about to be freed: read nothing more */
    int busy;             /* the streamer is reading the record */
    int quit;             /* the run has ended: format what is final, then stop */
    int failed;           /* out of memory or a write failed: the writers do it all */
    size_t done;          /* rows formatted (the streamer's) */
    size_t n;
    int tmp_dirfd;       /* where the unnamed files go (-1: texts in memory) */
    char *tcol;          /* every t value's text, back to back */
    size_t *toff;        /* n+1 offsets into tcol */
    int fd[DT_NSIGNALS]; /* the unnamed files (file mode), else -1 */
    char *chunk;         /* file mode: one chunk's text */
    size_t chunk_cap;
    char *arena; /* memory mode: the 51 texts, back to back (huge pages) */
    size_t arena_len;
    char *csv[DT_NSIGNALS];
    size_t len[DT_NSIGNALS];
    /* the write phase's FFTW plans for the record (their buffers touched and Hann windows
     * made with them), made here while the simulation runs (the planner is not thread-safe:
     * while it runs, nothing else plans) */
    uint64_t keep; /* bit s: signal s is written (--signals) */
    int nplans;    /* the writers' spectrum plans to make */
    dt_spectrum_plan *plan[16];
    dt_diag_plan *p_rec, *p_tsa[DT_NSHAFTS]; /* the TSA's: its points per turn, foreseen */
    double f_shaft[DT_NSHAFTS];              /* the shafts' rotation frequencies */
    api_freq_text freq;                      /* the spectra's freq array, the same text in all 51 */
    char *pbuf;                              /* jp_opts.buf: the products' spectra and TSA */
    size_t pbuf_len;
} streamer;

/* Memory for large buffers that are filled once: anonymous, 2 MiB aligned and advised for
 * transparent huge pages. A first touch of a 4 KiB page costs ~14 us on this (virtual)
 * machine, so 21 MB of CSV texts would cost ~75 ms of CPU in page faults; in 2 MiB pages a
 * few ms. NULL when out of memory; free with big_free(p, len). */
enum { HUGE_SZ = 2 << 20 };
static char *big_alloc(size_t len) {
    const size_t span = len + HUGE_SZ;
    char *m = mmap(NULL, span, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) return NULL;
    char *a = (char *)(((uintptr_t)m + HUGE_SZ - 1) & ~((uintptr_t)HUGE_SZ - 1));
    if (a > m) munmap(m, (size_t)(a - m)); /* keep [a, a + len) only */
    const size_t keep = (len + 4095) & ~(size_t)4095;
    if ((size_t)(m + span - a) > keep) munmap(a + keep, (size_t)(m + span - a) - keep);
#ifdef MADV_HUGEPAGE
    madvise(a, keep, MADV_HUGEPAGE);
#endif
    return a;
}

static void big_free(char *p, size_t len) {
    if (p) munmap(p, (len + 4095) & ~(size_t)4095);
}

/* The same advice for the 2 MiB pages inside someone else's large allocation (the record
 * dt_simulate fills), before its first touch. */
static void advise_huge(const void *p, size_t len) {
#ifdef MADV_HUGEPAGE
    const uintptr_t a = ((uintptr_t)p + HUGE_SZ - 1) & ~((uintptr_t)HUGE_SZ - 1);
    const uintptr_t e = ((uintptr_t)p + len) & ~((uintptr_t)HUGE_SZ - 1);
    if (e > a) madvise((void *)a, e - a, MADV_HUGEPAGE);
#else
    (void)p, (void)len;
#endif
}

/* Faults in the pages of [p, p + len) ahead of their first write (best effort). */
static void prefault(const void *p, size_t len) {
#ifdef MADV_POPULATE_WRITE
    const uintptr_t pg = (uintptr_t)sysconf(_SC_PAGESIZE);
    const uintptr_t a = (uintptr_t)p & ~(pg - 1), e = (uintptr_t)p + len;
    if (len) madvise((void *)a, e - a, MADV_POPULATE_WRITE);
#else
    (void)p, (void)len;
#endif
}

enum { CHUNK_ROWS = 2048 };

static int stream_prepare(streamer *st, const dt_result *res) {
    st->n = res->n;
    prefault(res->data, (size_t)DT_NSIGNALS * res->n * sizeof *res->data);
    for (int h = 0; h < DT_NSHAFTS; h++) /* the TSA sums the run is accumulating */
        if (res->tsa[h].data)
            prefault(res->tsa[h].data, (size_t)DT_NSIGNALS * res->tsa[h].points * sizeof(double));
    for (int i = 0; i < st->nplans; i++)
        if (!(st->plan[i] = dt_spectrum_plan_new(st->n))) return -1;
    if (!(st->p_rec = dt_diag_plan_new(st->n))) return -1;
    for (int h = 0; h < DT_NSHAFTS; h++) { /* as dt_simulate's TSA will size them */
        long r0;
        const size_t N = dt_tsa_points(st->f_shaft[h], res->fs);
        if (dt_tsa_revolutions(st->f_shaft[h], res->t0, res->fs, res->n, &r0) >= 2 && N >= 8)
            st->p_tsa[h] = dt_diag_plan_new(N);
    }
    size_t pts[DT_NSHAFTS]; /* jp_make's spectra and TSA, in huge pages, faulted in now */
    for (int h = 0; h < DT_NSHAFTS; h++)
        pts[h] = res->tsa[h].data ? res->tsa[h].points : 0;
    st->pbuf_len = jp_buf_size(res->n, pts);
    if (!(st->pbuf = big_alloc(st->pbuf_len))) return -1;
    prefault(st->pbuf, st->pbuf_len);
    if (jp_rundir_tcol(res->t0, res->fs, res->n, &st->tcol, &st->toff)) return -1;
    if (api_freq_text_make(&st->freq, res->fs, res->n, 0, res->fs / 2)) return -1;
#ifdef O_TMPFILE
    if (st->tmp_dirfd >= 0) {
        size_t tmax = 0; /* the longest t text */
        for (size_t k = 0; k < st->n; k++)
            if (st->toff[k + 1] - st->toff[k] > tmax) tmax = st->toff[k + 1] - st->toff[k];
        st->chunk_cap = 64 + CHUNK_ROWS * (tmax + 18) + API_FMT_BUF;
        st->chunk = malloc(st->chunk_cap);
        int s = 0;
        for (; st->chunk && s < DT_NSIGNALS; s++) {
            if (!(st->keep >> s & 1)) continue;
            st->fd[s] = openat(st->tmp_dirfd, ".", O_TMPFILE | O_RDWR | O_CLOEXEC, 0666);
            if (st->fd[s] < 0) break;
            const int hl = jp_rundir_csv_header(st->chunk, s);
            if (jp_write_all(st->fd[s], st->chunk, (size_t)hl)) return -1;
        }
        if (s == DT_NSIGNALS) return 0;
        for (int i = 0; i < s; i++) { /* not here: keep the texts in memory */
            if (st->fd[i] >= 0) close(st->fd[i]);
            st->fd[i] = -1;
        }
        free(st->chunk);
        st->chunk = NULL;
    }
#endif
    const size_t cap = jp_rundir_csv_cap(st->toff, st->n);
    size_t nkeep = 0;
    for (int s = 0; s < DT_NSIGNALS; s++)
        nkeep += st->keep >> s & 1;
    st->arena_len = nkeep * cap;
    if (!(st->arena = big_alloc(st->arena_len))) return -1;
    prefault(st->arena, st->arena_len);
    for (int s = 0, i = 0; s < DT_NSIGNALS; s++) {
        if (!(st->keep >> s & 1)) continue;
        st->csv[s] = st->arena + (size_t)i++ * cap;
        st->len[s] = (size_t)jp_rundir_csv_header(st->csv[s], s);
    }
    return 0;
}

/* Rows [from, to) of every signal, into the files or the texts. 0 or -1. */
static int stream_rows(streamer *st, const dt_result *res, size_t from, size_t to) {
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (!(st->keep >> s & 1)) continue;
        const double *x = dt_result_signal(res, s);
        if (st->arena) {
            char *o = st->csv[s] + st->len[s];
            st->len[s] =
                (size_t)(jp_rundir_csv_rows(o, st->tcol, st->toff, x, from, to) - st->csv[s]);
            continue;
        }
        for (size_t a = from; a < to; a += CHUNK_ROWS) {
            const size_t b = to - a > CHUNK_ROWS ? a + CHUNK_ROWS : to;
            char *e = jp_rundir_csv_rows(st->chunk, st->tcol, st->toff, x, a, b);
            if (jp_write_all(st->fd[s], st->chunk, (size_t)(e - st->chunk))) return -1;
        }
    }
    return 0;
}

static void *stream_main(void *arg) {
    streamer *st = arg;
    int prepared = 0;
    pthread_mutex_lock(&st->mu);
    for (;;) {
        while (!st->gone && !st->quit && !(st->res && (!prepared || st->ready > st->done)))
            pthread_cond_wait(&st->cv, &st->mu);
        if (st->gone || st->failed || !st->res) break;
        const dt_result *res = st->res;
        const size_t from = st->done, to = st->ready;
        if (prepared && to == from) break; /* quit, and everything final is formatted */
        st->busy = 1;
        pthread_mutex_unlock(&st->mu);
        int bad, rows = 0;
        if (!prepared) { /* rows come on the next round (ready may have grown meanwhile) */
            bad = stream_prepare(st, res);
            prepared = 1;
        } else {
            bad = stream_rows(st, res, from, to);
            rows = 1;
        }
        pthread_mutex_lock(&st->mu);
        if (bad)
            st->failed = 1;
        else if (rows)
            st->done = to;
        st->busy = 0;
        pthread_cond_broadcast(&st->cv);
    }
    pthread_mutex_unlock(&st->mu);
    return NULL;
}

/* dt_samples_fn: runs in the simulating thread. */
static void on_samples(const dt_result *res, size_t ready, void *ctx) {
    streamer *st = ctx;
    pthread_mutex_lock(&st->mu);
    if (!res) {
        st->gone = 1;
        pthread_cond_broadcast(&st->cv);
        while (st->busy)
            pthread_cond_wait(&st->cv, &st->mu);
    } else {
        if (!st->res) advise_huge(res->data, (size_t)DT_NSIGNALS * res->n * sizeof *res->data);
        st->res = res;
        st->ready = ready;
        pthread_cond_broadcast(&st->cv);
    }
    pthread_mutex_unlock(&st->mu);
}

static void stream_init(streamer *st, int tmp_dirfd, int nplans, uint64_t keep,
                        const dt_params *p) {
    memset(st, 0, sizeof *st);
    dt_kinematics kin;
    dt_kinematics_of(p, &kin);
    st->f_shaft[DT_SHAFT_PINION] = kin.fp;
    st->f_shaft[DT_SHAFT_WHEEL] = kin.fw;
    st->keep = keep;
    pthread_mutex_init(&st->mu, NULL);
    pthread_cond_init(&st->cv, NULL);
    st->tmp_dirfd = tmp_dirfd;
    st->nplans = nplans;
    for (int s = 0; s < DT_NSIGNALS; s++)
        st->fd[s] = -1;
}

static void stream_free(streamer *st) {
    big_free(st->arena, st->arena_len);
    st->arena = NULL;
    big_free(st->pbuf, st->pbuf_len);
    st->pbuf = NULL;
    for (int s = 0; s < DT_NSIGNALS; s++)
        if (st->fd[s] >= 0) close(st->fd[s]);
    if (st->tmp_dirfd >= 0) close(st->tmp_dirfd);
    free(st->chunk);
    free(st->tcol);
    free(st->toff);
    for (int i = 0; i < st->nplans; i++)
        dt_spectrum_plan_free(st->plan[i]);
    dt_diag_plan_free(st->p_rec);
    for (int h = 0; h < DT_NSHAFTS; h++)
        dt_diag_plan_free(st->p_tsa[h]);
    api_freq_text_free(&st->freq);
    pthread_mutex_destroy(&st->mu);
    pthread_cond_destroy(&st->cv);
}

/* Names the unnamed file fd as name in dirfd (never over an existing entry). Through
 * /proc/self/fd; without /proc, a copy. 0, or -1 with err filled. */
static int link_tmpfile(int fd, int dirfd, const char *name, char *err, size_t errlen,
                        const char *where) {
    char path[64];
    snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
    if (!linkat(AT_FDCWD, path, dirfd, name, AT_SYMLINK_FOLLOW)) return 0;
    if (errno == EEXIST) {
        snprintf(err, errlen, "cannot create %s%s: %s", where, name, strerror(errno));
        return -1;
    }
    int out = openat(dirfd, name, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    if (out < 0) {
        snprintf(err, errlen, "cannot create %s%s: %s", where, name, strerror(errno));
        return -1;
    }
    char buf[1 << 16];
    off_t off = 0;
    for (;;) {
        ssize_t r = pread(fd, buf, sizeof buf, off);
        if (r < 0 && errno == EINTR) continue;
        if (r < 0 || (r > 0 && jp_write_all(out, buf, (size_t)r))) {
            snprintf(err, errlen, "cannot write %s%s: %s", where, name, strerror(errno));
            close(out);
            return -1;
        }
        if (r == 0) break;
        off += r;
    }
    if (close(out)) {
        snprintf(err, errlen, "cannot write %s%s: %s", where, name, strerror(errno));
        return -1;
    }
    return 0;
}

/* ---- the writer threads ------------------------------------------------------------------- */

/* job.json as the writers leave it: the summary, and the job's text printed by the writer
 * that made the summary (so cJSON's printing overlaps the spectra) with FIN_HOLD where
 * finished_at goes; write_job puts the time in when everything else is written (an RFC 3339
 * time of srv_now_rfc3339 is as long as FIN_HOLD). text NULL: write_job prints it all. */
#define FIN_HOLD "0000-00-00T00:00:00.000Z"
typedef struct {
    const char *created_at, *started_at;
    char id[40];
    cJSON *summary;
    char *text;
    size_t len, fin; /* text's length; FIN_HOLD's offset in it */
} job_out;

/* The job object of job.json printed (new), finished at finished_at, j's id made on the first
 * call; NULL when out of memory. */
static char *job_print(const api_request *req, job_out *j, const char *finished_at) {
    if (!j->id[0]) srv_new_id(j->id);
    return jp_rundir_job_text(req, j->id, j->summary, j->created_at, j->started_at, finished_at);
}

/* The job's text for job.json, with FIN_HOLD for finished_at, into j (text NULL when out of
 * memory, or when FIN_HOLD is not there exactly once: a label holding it). */
static void job_text(const api_request *req, job_out *j) {
    char *txt = job_print(req, j, FIN_HOLD);
    const char *at = txt ? strstr(txt, FIN_HOLD) : NULL;
    if (!at || strstr(at + 1, FIN_HOLD)) {
        free(txt);
        return;
    }
    j->text = txt;
    j->len = strlen(txt);
    j->fin = (size_t)(at - txt);
}

/* The write phase: the job's products made (jp_make, as the worker makes them) on nthreads
 * makers, each part written as soon as it is made, in the maker's thread (jp_opts.made): the
 * summary first (the largest task) and then job.json's text, the TSA files, per signal its
 * spectrum, then its CSV and its spectrum's text (the freq array's text made once, by the
 * streamer). The FFTW plans are the streamer's, made during the simulation. job.json (its
 * finished_at put in then) and the marker are written after them all. */
enum { WRITE_FAILED = 2 }; /* jp_make's return when a file could not be written */

typedef struct {
    const dt_result *res;
    const api_request *req;
    dt_kinematics kin;
    double band[2];     /* the spectra's transition band */
    int has_band;       /* output.anti_alias: band is marked in spectra/NAME.json */
    const char *tcol;   /* every t value's text, back to back */
    const size_t *toff; /* n+1 offsets into tcol */
    streamer *st;       /* the CSVs made during the simulation, or NULL */
    int dfd, sig_fd, spec_fd;
    const char *shown;                                        /* DIR, for messages */
    char sig_where[PATH_MAX + 16], spec_where[PATH_MAX + 16]; /* "DIR/signals/", for messages */
    const api_freq_text *freq; /* the spectra's freq array (NULL: each formats its own) */
    job_out *job;              /* the summary (the products') and job.json's text */
    gid_t sig_gid;             /* signals/'s group when it is setgid, else -1 */
    pthread_mutex_t lock;      /* err */
    int failed;
    char err[PATH_MAX + 200];
} writer;

/* Signal s's CSV into signals/: the streamer's unnamed file linked, its text written, or
 * formatted here. 0, or -1 with err filled. */
static int write_csv(writer *w, int s, char *err, size_t errlen) {
    char name[96];
    snprintf(name, sizeof name, "%s.csv", dt_signal_table()[s].name);
    if (w->st && w->st->fd[s] >= 0) {
        /* made outside signals/: take the group a file made in it would have */
        if (w->sig_gid != (gid_t)-1 && fchown(w->st->fd[s], (uid_t)-1, w->sig_gid)) {
            /* not ours to give: keep ours */
        }
        return link_tmpfile(w->st->fd[s], w->sig_fd, name, err, errlen, w->sig_where);
    }
    if (w->st)
        return jp_rundir_write_file(w->sig_fd, name, w->st->csv[s], w->st->len[s], 0666,
                                    w->sig_where, err, errlen);
    const size_t n = w->res->n;
    char *csv = malloc(jp_rundir_csv_cap(w->toff, n)); /* freed memory is reused (mallopt) */
    if (!csv) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    char *o = csv + jp_rundir_csv_header(csv, s);
    o = jp_rundir_csv_rows(o, w->tcol, w->toff, dt_result_signal(w->res, s), 0, n);
    int rc = jp_rundir_write_file(w->sig_fd, name, csv, (size_t)(o - csv), 0666, w->sig_where, err,
                                  errlen);
    free(csv);
    return rc;
}

/* jp_opts.made: writes the part of the products just made. */
static int on_made(void *ctx, int what, const job_products *p) {
    writer *w = ctx;
    char err[PATH_MAX + 200];
    int bad = 0;
    if (what == JP_MADE_SUMMARY) {
        w->job->summary = p->summary; /* write_results hands it over from p */
        job_text(w->req, w->job);
    } else if (what == JP_MADE_TSA) {
        bad = jp_rundir_write_tsa(w->dfd, w->shown, p, err, sizeof err);
    } else if (!(bad = write_csv(w, what, err, sizeof err))) {
        size_t len;
        char *txt = jp_rundir_spectrum_text(p, what, &w->kin, w->freq, w->has_band ? w->band : NULL,
                                            &len),
             name[96];
        snprintf(name, sizeof name, "%s.json", dt_signal_table()[what].name);
        bad = !txt || jp_rundir_write_file(w->spec_fd, name, txt, len, 0666, w->spec_where, err,
                                           sizeof err);
        if (!txt) snprintf(err, sizeof err, "out of memory");
        free(txt);
    }
    if (!bad) return 0;
    pthread_mutex_lock(&w->lock);
    if (!w->failed++) snprintf(w->err, sizeof w->err, "%s", err);
    pthread_mutex_unlock(&w->lock);
    return WRITE_FAILED;
}

/* jp_opts.stop: a SIGINT/SIGTERM/SIGHUP is pending. */
static int stop_on_signal(void *guard) {
    return cli_interrupted(guard) != 0;
}

/* Makes the job's products and writes signals/, spectra/ and tsa/ into the folder dfd on
 * nthreads makers; job->summary and job->text: new, write_job frees them, also on failure.
 * 0 or -1 with a message; stops early (-1) on a pending signal of guard. */
static int write_results(int dfd, const char *shown, const api_request *req, const dt_result *res,
                         int nthreads, uint64_t keep, const cli_guard *guard, streamer *st,
                         job_out *job) {
    const size_t n = res->n;
    int rc = -1;
    writer w;
    memset(&w, 0, sizeof w);
    w.job = job;
    w.res = res;
    w.req = req;
    w.dfd = dfd;
    w.shown = shown;
    snprintf(w.sig_where, sizeof w.sig_where, "%s/signals/", shown);
    snprintf(w.spec_where, sizeof w.spec_where, "%s/spectra/", shown);
    w.sig_fd = w.spec_fd = -1;
    dt_kinematics_of(&req->job.params, &w.kin);
    w.has_band = api_transition_band(&req->job, res->fs, w.band);
    pthread_mutex_init(&w.lock, NULL);
    char *tcol = NULL;
    size_t *toff = NULL;
    api_freq_text fq = {0, 0, 0, NULL, 0};
    job_products p;
    memset(&p, 0, sizeof p);
    if (st && (st->failed || st->done != n || !st->toff)) st = NULL; /* format them here */
    w.st = st;
    if (st) {
        w.tcol = st->tcol;
        w.toff = st->toff;
        w.freq = st->freq.text ? &st->freq : NULL;
    } else if (jp_rundir_tcol(res->t0, res->fs, n, &tcol, &toff)) {
        fprintf(stderr, "%s: out of memory\n", PROG);
        goto out;
    } else {
        w.tcol = tcol;
        w.toff = toff;
    }
    if (mkdirat(dfd, "signals", 0777) ||
        (w.sig_fd = openat(dfd, "signals", O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC)) < 0) {
        fprintf(stderr, "%s: cannot create %s/signals: %s\n", PROG, shown, strerror(errno));
        goto out;
    }
    struct stat sst;
    w.sig_gid = !fstat(w.sig_fd, &sst) && (sst.st_mode & S_ISGID) ? sst.st_gid : (gid_t)-1;
    if (mkdirat(dfd, "spectra", 0777) ||
        (w.spec_fd = openat(dfd, "spectra", O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC)) < 0) {
        fprintf(stderr, "%s: cannot create %s/spectra: %s\n", PROG, shown, strerror(errno));
        goto out;
    }
    if (!w.freq && !api_freq_text_make(&fq, res->fs, n, 0, res->fs / 2)) w.freq = &fq;
    jp_opts o = {.what = JP_SPECTRA,
                 .keep = keep,
                 .stop = stop_on_signal,
                 .ctx = (void *)guard,
                 .threads = nthreads,
                 .made = on_made,
                 .made_ctx = &w};
    if (st) { /* the streamer faulted it in meanwhile */
        o.buf = st->pbuf;
        o.buf_len = st->pbuf_len;
    }
    if (st && st->p_rec && st->nplans == nthreads) { /* the streamer made them meanwhile */
        o.plans = st->plan;
        jp_diag_plan_free(st->p_rec); /* into the pool jp_make takes its plans from */
        st->p_rec = NULL;
        for (int h = 0; h < DT_NSHAFTS; h++) {
            jp_diag_plan_free(st->p_tsa[h]);
            st->p_tsa[h] = NULL;
        }
    }
    const int made = jp_make(req, res, &o, &p);
    job->summary = p.summary; /* write_job's to free */
    p.summary = NULL;
    if (made == WRITE_FAILED)
        fprintf(stderr, "%s: %s\n", PROG, w.err);
    else if (made && made != JP_STOPPED)
        fprintf(stderr, "%s: out of memory\n", PROG);
    else if (!made)
        rc = 0;
out:
    if (w.sig_fd >= 0) close(w.sig_fd);
    if (w.spec_fd >= 0) close(w.spec_fd);
    jp_clear(&p);
    api_freq_text_free(&fq);
    pthread_mutex_destroy(&w.lock);
    free(tcol);
    free(toff);
    return rc;
}

/* ---- the command ------------------------------------------------------------------------- */

/* CPU seconds of the whole process so far (all its threads). */
static double cpu_seconds(void) {
    struct timespec ts;
    if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts)) return 0;
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

typedef struct {
    int show;
    double last;
} progress_ctx;

static int on_progress(double fraction, void *vctx) {
    progress_ctx *pc = vctx;
    double now = srv_monotonic();
    if (pc->show && now - pc->last > 0.1) {
        fprintf(stderr, "\r%s: simulating %3.0f%%", PROG, 100 * fraction);
        pc->last = now;
    }
    return 0;
}

static void job_out_free(job_out *j) {
    cJSON_Delete(j->summary);
    free(j->text);
    j->summary = NULL;
    j->text = NULL;
}

/* job.json and the marker into dfd, finished now: j's text with the time put in, or (no text)
 * the job printed here. 0 or -1 with a message. */
static int write_job(int dfd, const char *shown, const api_request *req, job_out *j) {
    char finished_at[40], err[PATH_MAX + 200], where[PATH_MAX + 2];
    snprintf(where, sizeof where, "%s/", shown);
    srv_now_rfc3339(finished_at);
    char *jtxt = NULL;
    size_t jl = 0;
    if (j->text && strlen(finished_at) == strlen(FIN_HOLD)) {
        jtxt = j->text;
        j->text = NULL;
        jl = j->len;
        memcpy(jtxt + j->fin, finished_at, strlen(FIN_HOLD));
    } else if ((jtxt = job_print(req, j, finished_at))) {
        jl = strlen(jtxt);
    }
    int rc = -1;
    if (!jtxt) {
        fprintf(stderr, "%s: out of memory\n", PROG);
    } else {
        jtxt[jl] = '\n'; /* cJSON_Print leaves room only for its NUL: write jl bytes + newline */
        if (jp_rundir_write_file(dfd, "job.json", jtxt, jl + 1, 0666, where, err, sizeof err) ||
            jp_rundir_write_file(dfd, MARKER, JP_RUNDIR_MARKER_TEXT, strlen(JP_RUNDIR_MARKER_TEXT),
                                 0666, where, err, sizeof err))
            fprintf(stderr, "%s: %s\n", PROG, err);
        else
            rc = 0;
    }
    free(jtxt);
    job_out_free(j);
    return rc;
}

/* Renames tmp (in pfd) onto base: RENAME_NOREPLACE for a new DIR, RENAME_EXCHANGE with a
 * previous run (which then sits at tmp). Kernels or file systems without renameat2: plain
 * renames, moving the previous run aside to a second temporary name (*old). 0 or -1 (errno). */
static int put_in_place(int pfd, const char *tmp, const char *base, int exchange, char *old,
                        size_t oldcap) {
    old[0] = '\0';
    if (!renameat2(pfd, tmp, pfd, base, exchange ? RENAME_EXCHANGE : RENAME_NOREPLACE)) return 0;
    if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP) return -1;
    if (!exchange) {
        struct stat st;
        if (!fstatat(pfd, base, &st, AT_SYMLINK_NOFOLLOW)) {
            errno = EEXIST;
            return -1;
        }
        return renameat(pfd, tmp, pfd, base);
    }
    if (mkdtemp_at(pfd, TMP_PREFIX "old-", old, oldcap)) return -1;
    if (renameat(pfd, base, pfd, old)) { /* over the empty folder just made */
        int e = errno;
        unlinkat(pfd, old, AT_REMOVEDIR);
        old[0] = '\0';
        errno = e;
        return -1;
    }
    if (renameat(pfd, tmp, pfd, base)) {
        int e = errno;
        renameat(pfd, old, pfd, base);
        old[0] = '\0';
        errno = e;
        return -1;
    }
    return 0;
}

static const char *sig_name(int s) {
    return s == SIGINT ? "SIGINT" : s == SIGTERM ? "SIGTERM" : s == SIGHUP ? "SIGHUP" : "a signal";
}

/* The write phase: everything from making DIR's parents to putting the run in place, with
 * the signals guarded. Returns the exit status (0, 1). */
static int write_phase(const out_plan *pl, const api_request *req, const dt_result *res,
                       int nthreads, uint64_t keep, const char *created_at, const char *started_at,
                       streamer *st) {
    cli_guard g;
    cli_guard_begin(&g);
    rm_report rr = {0, ""};
    job_out job;
    memset(&job, 0, sizeof job);
    job.created_at = created_at;
    job.started_at = started_at;
    size_t made[PATH_MAX / 2], nmade = 0;
    int pfd = -1, tfd = -1, status = 1, placed = 0;
    char tmp[64] = "", old[64] = "";
    const char *dir = pl->dir;
    mode_t um = umask(0);
    umask(um);
    if (pl->kind == OUT_ABSENT && make_parents(dir, made, sizeof made / sizeof made[0], &nmade))
        goto fail;
    if (pl->kind == OUT_ABSENT || (pl->kind == OUT_RUN && pl->swap)) {
        pfd = open(pl->parent, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (pfd < 0 || mkdtemp_at(pfd, TMP_PREFIX, tmp, sizeof tmp)) {
            fprintf(stderr, "%s: cannot create a folder in %s: %s\n", PROG, pl->parent,
                    strerror(errno));
            tmp[0] = '\0';
            goto fail;
        }
        tfd = openat(pfd, tmp, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
        if (tfd >= 0 && pl->kind == OUT_RUN) { /* the new run keeps the old folder's mode */
            if (fchown(tfd, pl->st.st_uid, pl->st.st_gid)) { /* not ours to give: keep ours */
            }
            fchmod(tfd, pl->st.st_mode & 07777);
        } else if (tfd >= 0) { /* as mkdir would have made it (a setgid parent's bit kept) */
            struct stat ts;
            mode_t gid_bit = !fstat(tfd, &ts) ? ts.st_mode & S_ISGID : 0;
            fchmod(tfd, gid_bit | (0777 & ~um));
        }
    } else {
        tfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (tfd >= 0 && pl->kind == OUT_RUN) {
            rm_run_files(tfd, dir, &rr);
            if (rr.failed) {
                fprintf(stderr, "%s: cannot remove the previous run in %s: %s\n", PROG, dir,
                        rr.first);
                close(tfd);
                cli_guard_end(&g);
                return 1;
            }
        }
    }
    if (tfd < 0) {
        fprintf(stderr, "%s: cannot open %s: %s\n", PROG, dir, strerror(errno));
        goto fail;
    }
    if (write_results(tfd, dir, req, res, nthreads, keep, &g, st, &job)) goto fail;
    if (cli_interrupted(&g) || write_job(tfd, dir, req, &job)) goto fail;
    if (cli_interrupted(&g)) goto fail;
    if (tmp[0]) {
        if (put_in_place(pfd, tmp, pl->base, pl->kind == OUT_RUN, old, sizeof old)) {
            if (errno == EEXIST || errno == ENOTEMPTY)
                fprintf(stderr,
                        "%s: %s appeared while this run was simulated; it was left "
                        "as it is\n",
                        PROG, dir);
            else
                fprintf(stderr, "%s: cannot rename the new run to %s: %s\n", PROG, dir,
                        strerror(errno));
            goto fail;
        }
        placed = 1;
        if (pl->kind == OUT_RUN) { /* the previous run is now at tmp (or old) */
            char shown[PATH_MAX + 80];
            const char *at = old[0] ? old : tmp;
            snprintf(shown, sizeof shown, "%s/%s", pl->parent, at);
            rm_at(pfd, at, shown, &rr);
            if (rr.failed) {
                fprintf(stderr,
                        "%s: the new run is in %s, but the previous one, moved to %s, "
                        "could not be removed whole (%zu left): %s\n",
                        PROG, dir, shown, rr.failed, rr.first);
                goto done;
            }
        }
    }
    status = 0;
    goto done;
fail:
    if (!placed) {
        if (tmp[0] && pfd >= 0) {
            char shown[PATH_MAX + 80];
            snprintf(shown, sizeof shown, "%s/%s", pl->parent, tmp);
            rm_at(pfd, tmp, shown, &rr);
        } else if (tfd >= 0) {
            rm_run_files(tfd, dir, &rr);
        }
        if (pfd >= 0) close(pfd);
        pfd = -1;
        unmake_parents(dir, made, nmade, &rr);
    }
    if (rr.failed)
        fprintf(stderr, "%s: could not remove what this run wrote (%zu left): %s\n", PROG,
                rr.failed, rr.first);
    if (pl->kind == OUT_RUN && !pl->swap)
        fprintf(stderr,
                "%s: the previous run in %s had been removed to make room (it could "
                "not be renamed aside)\n",
                PROG, dir);
done:
    job_out_free(&job);
    if (tfd >= 0) close(tfd);
    if (pfd >= 0) close(pfd);
    int sig = cli_interrupted(&g);
    if (sig && status) {
        fprintf(stderr, "%s: interrupted by %s while writing %s: %s\n", PROG, sig_name(sig), dir,
                rr.failed ? "see above for what is left" : "nothing of this run was kept");
        cli_guard_end(&g); /* the pending signal ends the process now */
        return 1;
    }
    cli_guard_end(&g);
    return status;
}

/* --signals NAME,NAME,...: the signals whose CSV and spectrum are written (at least one;
 * each a signal of the table). 0 with *keep set, or 2 with a message naming what is wrong. */
static int parse_signals(const char *list, uint64_t *keep) {
    uint64_t k = 0;
    for (const char *c = list;;) {
        const size_t l = strcspn(c, ",");
        char name[96];
        if (l == 0 || l >= sizeof name) {
            fprintf(stderr,
                    "%s: --signals '%s': %s; give signal names separated by commas "
                    "(drivetrain run --help lists them)\n",
                    PROG, list, l ? "a name is too long" : "an empty name");
            return 2;
        }
        memcpy(name, c, l);
        name[l] = '\0';
        const int s = dt_signal_find(name);
        if (s < 0) {
            fprintf(stderr,
                    "%s: --signals: unknown signal '%s' (drivetrain run --help lists "
                    "them)\n",
                    PROG, name);
            return 2;
        }
        k |= (uint64_t)1 << s;
        if (!c[l]) break;
        c += l + 1;
    }
    *keep = k;
    return 0;
}

/* The folder for the streamer's unnamed files: on the file system (and mount) where the
 * run's files will be. A new DIR is made in its nearest existing ancestor; a previous run
 * is replaced by one built in DIR's parent (swap) or in DIR itself. An open folder, or -1. */
static int open_tmp_home(const out_plan *pl) {
    char p[PATH_MAX], q[PATH_MAX];
    if (pl->kind == OUT_EMPTY || (pl->kind == OUT_RUN && !pl->swap))
        snprintf(p, sizeof p, "%s", pl->dir);
    else
        snprintf(p, sizeof p, "%s", pl->parent);
    for (;;) {
        int fd = open(p, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (fd >= 0 || pl->kind != OUT_ABSENT || errno != ENOENT || !strcmp(p, ".") ||
            !strcmp(p, "/"))
            return fd;
        parent_of(p, q, sizeof q);
        memcpy(p, q, sizeof p);
    }
}

int cmd_run(int argc, char **argv) {
    /* Freed memory stays in the process for the next allocation instead of going back to
     * the kernel (large blocks were mmap'd and unmapped each time): every fresh page costs a
     * fault, ~14 us here, and the write phase allocates and frees ~50 spectrum texts. */
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    const char *job_path = NULL, *out = NULL, *scenario = NULL, *threads = NULL;
    const char *signals = NULL;
    int quiet = 0, nthreads = 2;
    long np = sysconf(_SC_NPROCESSORS_ONLN);
    if (np >= 1 && np < nthreads) nthreads = (int)np;
    for (int i = 1, r; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if ((r = cli_opt(argc, argv, &i, PROG, "out", "-o", &out)) ||
                   (r = cli_opt(argc, argv, &i, PROG, "scenario", NULL, &scenario)) ||
                   (r = cli_opt(argc, argv, &i, PROG, "threads", NULL, &threads)) ||
                   (r = cli_opt(argc, argv, &i, PROG, "signals", NULL, &signals))) {
            if (r < 0) goto bad_usage;
        } else if (!strcmp(a, "--quiet") || !strcmp(a, "-q")) {
            quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, "%s: unknown option %s\n", PROG, a);
            goto bad_usage;
        } else if (!job_path) {
            job_path = a;
        } else {
            fprintf(stderr, "%s: one JOB.json only\n", PROG);
            goto bad_usage;
        }
    }
    if (threads) {
        char *end;
        long t = strtol(threads, &end, 10);
        if (!*threads || *end || t < 1 || t > 16) {
            fprintf(stderr, "%s: --threads must be a whole number from 1 to 16, not '%s'\n", PROG,
                    threads);
            return 2;
        }
        nthreads = (int)t;
    }
    uint64_t keep = ((uint64_t)1 << DT_NSIGNALS) - 1;
    if (signals && parse_signals(signals, &keep)) return 2;
    if (!out || !out[0]) {
        fprintf(stderr, "%s: --out DIR is needed\n", PROG);
        goto bad_usage;
    }
    if (!job_path && !scenario) {
        fprintf(stderr, "%s: give JOB.json, '-' or --scenario NAME\n", PROG);
        goto bad_usage;
    }

    char created_at[40], started_at[40];
    srv_now_rfc3339(created_at);
    api_request *req;
    int st = cli_load_request(PROG, job_path, scenario, &req);
    if (st) return st;
    out_plan *pl = malloc(sizeof *pl);
    if (!pl || plan_out(out, pl)) {
        if (!pl) fprintf(stderr, "%s: out of memory\n", PROG);
        free(pl);
        free(req);
        return pl ? 2 : 1;
    }
    char warn[600];
    if (api_aliasing_warning(&req->job, warn, sizeof warn))
        fprintf(stderr, "%s: warning: %s\n", PROG, warn);

    progress_ctx pc = {!quiet && isatty(2), 0};
    dt_run_hooks hooks = {on_progress, &pc, NULL, 0};
    dt_result *res = NULL;
    char err[512];
    srv_now_rfc3339(started_at);
    /* with two writers or more, one of them formats the CSVs during the simulation */
    streamer sm;
    stream_init(&sm, nthreads >= 2 ? open_tmp_home(pl) : -1, nthreads, keep, &req->job.params);
    pthread_t sth;
    const int streaming = nthreads >= 2 && !pthread_create(&sth, NULL, stream_main, &sm);
    double t_sim = srv_monotonic();
    int rc = dt_simulate_told(&req->job, &hooks, streaming ? on_samples : NULL, &sm, &res, err,
                              sizeof err);
    t_sim = srv_monotonic() - t_sim;
    if (streaming) {
        pthread_mutex_lock(&sm.mu);
        sm.quit = 1;
        pthread_cond_broadcast(&sm.cv);
        pthread_mutex_unlock(&sm.mu);
        pthread_join(sth, NULL);
    }
    if (pc.show) fprintf(stderr, "\r%*s\r", 40, "");
    if (rc != DT_OK) {
        fprintf(stderr, "%s: simulation failed (%s): %s\n", PROG, dt_strerror(rc), err);
        stream_free(&sm);
        free(pl);
        free(req);
        return 1;
    }
    double t_write = srv_monotonic(), c_write = cpu_seconds();
    int status =
        write_phase(pl, req, res, nthreads, keep, created_at, started_at, streaming ? &sm : NULL);
    t_write = srv_monotonic() - t_write;
    c_write = cpu_seconds() - c_write; /* the writers' (the streamer has ended) */
    stream_free(&sm);
    if (!status && !quiet)
        fprintf(stderr,
                "%s: wrote %s (%d signals and spectra, %zu samples): simulate %.3f s, write %.3f s "
                "(CPU %.3f s)\n",
                PROG, pl->dir, __builtin_popcountll(keep), res->n, t_sim, t_write, c_write);
    dt_result_free(res);
    free(pl);
    free(req);
    return status;

bad_usage:
    usage(stderr);
    return 2;
}
