/* rundir: the run folder's files that every writer and reader of it shares (see rundir.h).
 * job.json: the job object; its input is the request, its summary gives the record's shape.
 * signals/NAME.csv: "t,NAME" and a row per sample; spectra/NAME.json: the spectrum object of
 * the API, of which the reader wants the amplitude array only (walked, not built as a tree).
 * The TSA files: tsa/pinion.csv and tsa/wheel.csv, header
 * "angle_deg,x1,y1,...,fty" (every signal, table order), one row per TSA point, values as
 * float32 text (api_fmt_float) like the records; the revolutions averaged are in job.json
 * (summary.indicators.{signal}.{shaft}.revolutions). A shaft whose record held fewer than two
 * turns has no file. drivetrain run and study write them; diagnose and plot read them.
 * The CSVs' t column is formatted once (jp_rundir_tcol) and copied into every signal's file. */
#include "rundir.h"
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *kind_of(mode_t m) {
    return S_ISFIFO(m)   ? "a FIFO"
           : S_ISSOCK(m) ? "a socket"
           : S_ISCHR(m)  ? "a character device"
           : S_ISBLK(m)  ? "a block device"
           : S_ISDIR(m)  ? "a folder"
                         : "not a plain file";
}

int jp_open_regular(const char *path, const char **what) {
    /* O_NONBLOCK: opening a FIFO without a writer would wait for one; it has no effect on
     * the regular file that passes, and is cleared for the reads anyway. */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) return -1;
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        errno = e;
        return -1;
    }
    if (!S_ISREG(st.st_mode)) {
        *what = kind_of(st.st_mode);
        close(fd);
        return -2;
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl != -1) fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    return fd;
}

int jp_write_all(int fd, const void *data, size_t len) {
    const char *buf = data;
    size_t off = 0;
    while (off < len) {
        ssize_t w = write(fd, buf + off, len - off);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            if (w == 0) errno = EIO;
            return -1;
        }
        off += (size_t)w;
    }
    return 0;
}

const char *const jp_rundir_entries[] = {JP_RUNDIR_MARKER, "job.json", "signals",
                                         "spectra",        "tsa",      NULL};

/* Is name BASE.ext with BASE a signal of the table? */
static int is_signal_file(const char *name, const char *ext) {
    const char *dot = strrchr(name, '.');
    if (!dot || strcmp(dot, ext)) return 0;
    char base[96];
    size_t l = (size_t)(dot - name);
    if (l >= sizeof base) return 0;
    memcpy(base, name, l);
    base[l] = '\0';
    return dt_signal_find(base) >= 0;
}

int jp_rundir_holds(const char *sub, const char *name) {
    if (!strcmp(sub, "signals")) return is_signal_file(name, ".csv");
    if (!strcmp(sub, "spectra")) return is_signal_file(name, ".json");
    if (strcmp(sub, "tsa")) return 0;
    for (int h = 0; h < DT_NSHAFTS; h++) {
        char b[64];
        snprintf(b, sizeof b, "%s.csv", dt_shaft_name(h));
        if (!strcmp(name, b)) return 1;
    }
    return 0;
}

int jp_rundir_write_file(int dfd, const char *name, const void *buf, size_t len, mode_t mode,
                         const char *where, char *err, size_t errlen) {
    int fd = openat(dfd, name, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode);
    if (fd < 0) {
        snprintf(err, errlen, "cannot create %s%s: %s", where, name, strerror(errno));
        return -1;
    }
    if (jp_write_all(fd, buf, len)) {
        snprintf(err, errlen, "cannot write %s%s: %s", where, name, strerror(errno));
        close(fd);
        return -1;
    }
    if (close(fd)) {
        snprintf(err, errlen, "cannot write %s%s: %s", where, name, strerror(errno));
        return -1;
    }
    return 0;
}

/* ---- signals/NAME.csv and spectra/NAME.json, written ------------------------------------ */

int jp_rundir_csv_header(char *out, int signal) {
    return snprintf(out, 64, "t,%s\n", dt_signal_table()[signal].name);
}

int jp_rundir_tcol(double t0, double fs, size_t n, char **tcol, size_t **toff) {
    *tcol = malloc(n * API_FMT_BUF + 1);
    *toff = malloc((n + 1) * sizeof **toff);
    if (!*tcol || !*toff) {
        free(*tcol);
        free(*toff);
        *tcol = NULL;
        *toff = NULL;
        return -1;
    }
    (*toff)[0] = 0;
    for (size_t k = 0; k < n; k++)
        (*toff)[k + 1] =
            (*toff)[k] + (size_t)api_fmt_double(*tcol + (*toff)[k], t0 + (double)k / fs);
    return 0;
}

/* The header, then per row its t text, ',', a value (at most 16 bytes) and '\n'. */
size_t jp_rundir_csv_cap(const size_t *toff, size_t n) {
    return 64 + toff[n] + n * 18 + API_FMT_BUF;
}

char *jp_rundir_csv_rows(char *o, const char *tcol, const size_t *toff, const double *x,
                         size_t from, size_t to) {
    for (size_t k = from; k < to; k++) {
        size_t tl = toff[k + 1] - toff[k];
        memcpy(o, tcol + toff[k], tl);
        o += tl;
        *o++ = ',';
        o += api_fmt_float(o, (float)x[k]);
        *o++ = '\n';
    }
    return o;
}

char *jp_rundir_spectrum_text(const job_products *p, int s, const dt_kinematics *kin,
                              const api_freq_text *freq, const double *band, size_t *len) {
    const dt_signal_info *sig = &dt_signal_table()[s];
    return api_spectrum_text_band(sig->name, sig->unit, DT_WIN_HANN, 0, p->fs, p->n,
                                  p->spectra + (size_t)s * p->nbins, 0, p->fs / 2, kin, freq, band,
                                  len);
}

/* ---- tsa/SHAFT.csv ------------------------------------------------------------------------ */

int jp_rundir_write_tsa(int dfd, const char *shown, const job_products *p, char *err,
                        size_t errlen) {
    int tfd = -1;
    if (mkdirat(dfd, "tsa", 0777) != 0 ||
        (tfd = openat(dfd, "tsa", O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC)) < 0) {
        snprintf(err, errlen, "cannot create %s/tsa: %s", shown, strerror(errno));
        return -1;
    }
    for (int h = 0; h < DT_NSHAFTS; h++) {
        const jp_tsa *t = &p->tsa[h];
        if (!t->data) continue;
        const size_t N = t->points;
        /* written a block of rows at a time from one small buffer: a whole file's buffer
         * (~2 MB) would cost a page fault per 4 KiB, dearer here than formatting it */
        enum { ROWS = 256 };
        const size_t row_cap = ((size_t)DT_NSIGNALS + 1) * 18;
        const size_t cap = 64 + (size_t)DT_NSIGNALS * 24 + ROWS * row_cap;
        char *buf = malloc(cap + API_FMT_BUF), *o = buf;
        char name[64];
        snprintf(name, sizeof name, "%s.csv", dt_shaft_name(h));
        int fd = buf ? openat(tfd, name, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666)
                     : -1;
        if (!buf || fd < 0) {
            if (buf)
                snprintf(err, errlen, "cannot create %s/tsa/%s: %s", shown, name, strerror(errno));
            else
                snprintf(err, errlen, "out of memory");
            free(buf);
            close(tfd);
            return -1;
        }
        o += sprintf(o, "angle_deg");
        for (int s = 0; s < DT_NSIGNALS; s++)
            o += sprintf(o, ",%s", dt_signal_table()[s].name);
        *o++ = '\n';
        int bad = 0, e = 0;
        for (size_t k = 0; k < N && !bad; k++) {
            o += api_fmt_double(o, 360.0 * (double)k / (double)N);
            for (int s = 0; s < DT_NSIGNALS; s++) {
                *o++ = ',';
                o += api_fmt_float(o, t->data[(size_t)s * N + k]);
            }
            *o++ = '\n';
            if ((size_t)(o - buf) > cap - row_cap || k + 1 == N) {
                if (jp_write_all(fd, buf, (size_t)(o - buf))) bad = 1, e = errno;
                o = buf;
            }
        }
        if (close(fd) && !bad) bad = 1, e = errno;
        free(buf);
        if (bad) {
            snprintf(err, errlen, "cannot write %s/tsa/%s: %s", shown, name, strerror(e));
            close(tfd);
            return -1;
        }
    }
    close(tfd);
    return 0;
}

int jp_rundir_read_tsa(const char *dir, int shaft, float **data, size_t *points, char *err,
                       size_t errlen) {
    char path[4300];
    snprintf(path, sizeof path, "%s/tsa/%s.csv", dir, dt_shaft_name(shaft));
    *data = NULL;
    *points = 0;
    const char *what = "";
    int fd = jp_open_regular(path, &what);
    if (fd == -2) {
        snprintf(err, errlen,
                 "%s is %s, not a regular file: a run folder holds plain files "
                 "only; nothing was read from it",
                 path, what);
        return -1;
    }
    FILE *f = fd >= 0 ? fdopen(fd, "rb") : NULL;
    if (!f) {
        if (fd >= 0) close(fd);
        snprintf(err, errlen,
                 "%s: %s (a run folder of drivetrain run holds tsa/ when its "
                 "record covers two turns of the shaft)",
                 path, strerror(errno));
        return 1;
    }
    size_t cap = 4096, n = 0;
    float *v = NULL;
    char *line = NULL;
    size_t lcap = 0;
    ssize_t len;
    int row = -1, ret = 0;
    while ((len = getline(&line, &lcap, f)) > 0) {
        row++;
        if (row == 0) continue; /* header */
        if (!v || n + DT_NSIGNALS > cap * DT_NSIGNALS) {
            cap *= 2;
            float *nv = realloc(v, cap * DT_NSIGNALS * sizeof *nv);
            if (!nv) {
                ret = -1;
                snprintf(err, errlen, "out of memory");
                break;
            }
            v = nv;
        }
        char *p = line, *end;
        strtod(p, &end); /* angle */
        int s = 0;
        for (; s < DT_NSIGNALS && *end == ','; s++) {
            p = end + 1;
            v[n++] = strtof(p, &end);
            if (end == p) break;
        }
        if (s != DT_NSIGNALS) {
            snprintf(err, errlen, "%s: line %d is not angle_deg and %d values", path, row + 1,
                     DT_NSIGNALS);
            ret = -1;
            break;
        }
    }
    free(line);
    fclose(f);
    if (ret) {
        free(v);
        return ret;
    }
    const size_t N = n / DT_NSIGNALS;
    if (N < 8) {
        free(v);
        snprintf(err, errlen, "%s: %zu rows, too few", path, N);
        return -1;
    }
    /* rows are points: transpose to signal-major */
    float *t = malloc(n * sizeof *t);
    if (!t) {
        free(v);
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    for (size_t k = 0; k < N; k++)
        for (int s = 0; s < DT_NSIGNALS; s++)
            t[(size_t)s * N + k] = v[k * DT_NSIGNALS + (size_t)s];
    free(v);
    *data = t;
    *points = N;
    return 0;
}

char *jp_rundir_job_text(const api_request *req, const char *id, const cJSON *summary,
                         const char *created_at, const char *started_at, const char *finished_at) {
    cJSON *input = summary ? api_request_to_json(req) : NULL;
    api_job_meta meta = {.id = id,
                         .state = "succeeded",
                         .label = req->label,
                         .error = NULL,
                         .progress = 1,
                         .created_at = created_at,
                         .started_at = started_at,
                         .finished_at = finished_at};
    cJSON *job = input ? api_job_json(&meta, input, summary) : NULL;
    char *text = job ? cJSON_Print(job) : NULL;
    cJSON_Delete(job);
    cJSON_Delete(input);
    return text;
}

static double num_member(const cJSON *o, const char *name) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
    return cJSON_IsNumber(v) ? v->valuedouble : NAN;
}

int jp_rundir_parse_job(const char *text, size_t len, const char *id_fallback, jp_rundir_job *j,
                        api_errors *errs) {
    memset(j, 0, sizeof *j);
    api_parse_opts po = {NULL, 1}; /* as run reads a job: the job object's input */
    j->job = api_json_parse(text, len, NULL);
    j->summary = cJSON_GetObjectItemCaseSensitive(j->job, "summary");
    const cJSON *id = cJSON_GetObjectItemCaseSensitive(j->job, "id");
    int ok = cJSON_IsObject(j->summary) &&
             cJSON_IsObject(cJSON_GetObjectItemCaseSensitive(j->job, "input")) &&
             api_request_parse_opts(text, len, &po, &j->req, errs) == 0;
    const double n = ok ? num_member(j->summary, "samples") : NAN;
    j->fs = ok ? num_member(j->summary, "sample_rate") : NAN;
    j->t0 = ok ? num_member(j->summary, "t0") : NAN;
    ok = ok && n >= 1 && n <= 1e9 && n == floor(n) && j->fs > 0 && isfinite(j->t0);
    if (!ok) {
        jp_rundir_job_clear(j);
        return -1;
    }
    j->n = (size_t)n;
    /* The canonical input names output.anti_alias since the measurement chain (issue 22); a
     * folder written before it holds point-sampled records, whatever the default says now. */
    const cJSON *out = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(j->job, "input"), "output");
    if (!cJSON_GetObjectItemCaseSensitive(out, "anti_alias")) j->req.job.output.anti_alias = 0;
    snprintf(j->id, sizeof j->id, "%s", cJSON_IsString(id) ? id->valuestring : id_fallback);
    const cJSON *dte = cJSON_GetObjectItemCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(j->summary, "indicators"), "dte");
    for (int h = 0; h < DT_NSHAFTS; h++)
        j->revolutions[h] = (long)num_member(
            cJSON_GetObjectItemCaseSensitive(dte, dt_shaft_name(h)), "revolutions");
    return 0;
}

void jp_rundir_job_clear(jp_rundir_job *j) {
    cJSON_Delete(j->job);
    memset(j, 0, sizeof *j);
}

/* ---- signals/NAME.csv ---------------------------------------------------------------------- */

/* One CSV field of [p, end): spaces around it and a pair of double quotes dropped. */
static void csv_field(const char **p, const char *end, const char **f, size_t *fl) {
    const char *a = *p, *b;
    while (a < end && (*a == ' ' || *a == '\t'))
        a++;
    b = a;
    if (b < end && *b == '"') {
        a = ++b;
        while (b < end && *b != '"')
            b++;
        *f = a;
        *fl = (size_t)(b - a);
        if (b < end) b++;
        while (b < end && *b != ',')
            b++;
    } else {
        while (b < end && *b != ',')
            b++;
        const char *e = b;
        while (e > a && (e[-1] == ' ' || e[-1] == '\t'))
            e--;
        *f = a;
        *fl = (size_t)(e - a);
    }
    *p = b < end ? b + 1 : b;
}

/* A float field: strtof of its whole text (the float the text was written from). */
static int field_float(const char *f, size_t fl, float *out) {
    char b[64];
    if (!fl || fl >= sizeof b) return -1;
    memcpy(b, f, fl);
    b[fl] = '\0';
    char *end;
    *out = strtof(b, &end);
    return *end ? -1 : 0;
}

const char *jp_rundir_parse_record(const char *text, size_t len, const char *name, size_t n,
                                   float *data, size_t *rows, size_t *lineno) {
    size_t k = 0, line = 0;
    const char *p = text, *end = text + len, *why = NULL;
    while (p < end && !why) {
        const char *nl = memchr(p, '\n', (size_t)(end - p));
        const char *le = nl ? nl : end;
        if (le > p && le[-1] == '\r') le--;
        line++;
        const char *q = p, *f1, *f2;
        size_t l1, l2;
        p = nl ? nl + 1 : end;
        if (le == q) { /* a blank line: only at the end */
            while (p < end && (*p == '\r' || *p == '\n'))
                p++;
            if (p < end) why = "a blank line";
            break;
        }
        csv_field(&q, le, &f1, &l1);
        csv_field(&q, le, &f2, &l2);
        if (q < le || (q == le && le > f2 + l2 && le[-1] == ',')) {
            why = "more than two fields";
        } else if (line == 1) {
            if (l1 != 1 || *f1 != 't' || l2 != strlen(name) || memcmp(f2, name, l2))
                why = "a header other than t,NAME";
        } else {
            float t, v;
            if (field_float(f1, l1, &t) || field_float(f2, l2, &v))
                why = "a field that is not a number";
            else if (k < n)
                data[k++] = v;
            else
                why = "more rows than summary.samples";
        }
    }
    *rows = k;
    *lineno = line;
    return why;
}

/* ---- spectra/NAME.json -------------------------------------------------------------------- */

/* A walk over JSON text cJSON has already accepted. */
static const char *j_ws(const char *p) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')
        p++;
    return p;
}
static const char *j_string_end(const char *p) { /* p at the opening quote */
    for (p++; *p && *p != '"'; p++)
        if (*p == '\\' && p[1]) p++;
    return *p ? p + 1 : p;
}
static const char *j_skip(const char *p) {
    p = j_ws(p);
    if (*p == '"') return j_string_end(p);
    if (*p == '{' || *p == '[') {
        int depth = 0;
        while (*p) {
            if (*p == '"') {
                p = j_string_end(p);
                continue;
            }
            if (*p == '{' || *p == '[')
                depth++;
            else if ((*p == '}' || *p == ']') && --depth == 0)
                return p + 1;
            p++;
        }
        return p;
    }
    while (*p && !strchr(",]} \t\r\n", *p))
        p++;
    return p;
}

int jp_rundir_parse_spectrum(const char *text, size_t len, float *data, size_t nb,
                             size_t *got_out) {
    size_t got = 0;
    cJSON *j = api_json_parse(text, len, NULL);
    int ok = cJSON_IsArray(cJSON_GetObjectItemCaseSensitive(j, "amplitude"));
    cJSON_Delete(j);
    const char *p = j_ws(text);
    if (ok && *p == '{') {
        ok = 0;
        p = j_ws(p + 1);
        while (*p == '"') {
            const char *k = p + 1, *ke = j_string_end(p);
            int amp = ke - k == 10 && !memcmp(k, "amplitude\"", 10);
            p = j_ws(ke);
            if (*p != ':') break;
            p = j_ws(p + 1);
            if (amp && *p == '[') {
                p = j_ws(p + 1);
                ok = 1;
                while (*p && *p != ']') {
                    char *e;
                    float v = strtof(p, &e);
                    if (e == p) {
                        ok = 0;
                        break;
                    }
                    if (got < nb) data[got] = v;
                    got++;
                    p = j_ws(e);
                    if (*p == ',') p = j_ws(p + 1);
                }
                break;
            }
            p = j_ws(j_skip(p));
            if (*p == ',') p = j_ws(p + 1);
        }
    } else {
        ok = 0;
    }
    *got_out = got;
    return ok ? 0 : -1;
}
