/* routes_diag: the diagnostics routes of API.md (section Diagnostics), from stored data only.
 *
 *   GET /v1/jobs/{id}/tsa/{name}?shaft=&format=   the TSA with its residual and difference
 *   GET /v1/jobs/{id}/lines/{name}                the line table (pinion TSA orders)
 *   GET /v1/jobs/{id}/spectra/{name}?kind=envelope|order   (amplitude: routes_results.c)
 *   GET /v1/compare?base=&with=&top=&snr_db=&channels=   detection at an SNR (api_detect.h)
 *
 * Order in each: every query parameter is checked first (400 naming it), then the ids
 * (404/409 naming base/with for compare), then the blobs are read. The TSA is stored; the
 * residual, difference, order spectrum and line table are computed from it on request (a few
 * FFTs of N points), the envelope spectrum from the stored record (three FFTs of n). */
#include "api.h"
#include "api_detect.h"
#include "plots.h"
#include "routes.h"
#include "spectra.h"
#include "util.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_COMPARE = 16, MAX_TOP = 100000 };

/* A succeeded job with its parsed request and summary. */
typedef struct {
    srv_job_row row;
    api_request req;
    cJSON *summary;
} djob;

static void djob_clear(djob *j) {
    cJSON_Delete(j->summary);
    j->summary = NULL;
    srv_job_row_clear(&j->row);
}

/* Loads a succeeded job (answers 404/409 in resp otherwise, or 500 when damaged). */
static int djob_load(srv_req *r, srv_resp *resp, const char *id, djob *j) {
    memset(j, 0, sizeof *j);
    if (route_load_done(r, resp, id, 1, &j->row)) return -1;
    api_errors *errs = malloc(sizeof *errs);
    int ok = errs && api_request_parse(j->row.request, j->row.request_len, &j->req, errs) == 0;
    free(errs);
    if (ok && j->row.summary)
        j->summary = api_json_parse(j->row.summary, strlen(j->row.summary), NULL);
    if (!ok || !j->summary) {
        srv_resp_problem(resp, 500, "stored job is damaged", NULL, NULL);
        djob_clear(j);
        return -1;
    }
    return 0;
}

static int query_shaft(srv_req *r, srv_resp *resp, int *shaft) {
    const char *v = srv_query(r, "shaft");
    *shaft = DT_SHAFT_PINION;
    if (!v) return 0;
    *shaft = dt_shaft_parse(v);
    if (*shaft < 0) {
        char d[120];
        snprintf(d, sizeof d, "shaft must be pinion or wheel, not '%.40s'", v);
        srv_resp_problem(resp, 400, d, "shaft", "unknown shaft");
        return -1;
    }
    return 0;
}

static int query_csv(srv_req *r, srv_resp *resp) {
    const char *f = srv_query(r, "format");
    if (!f || !strcmp(f, "json")) return 0;
    if (!strcmp(f, "csv")) return 1;
    srv_resp_problem(resp, 400, "format must be json or csv", "format", "unknown format");
    return -1;
}

/* The stored TSA (as doubles, new memory) of a job's signal and shaft. On a job whose record
 * was too short the answer is 422 with the summary's reason (how long the record must be). */
double *route_load_tsa(srv_req *r, srv_resp *resp, const srv_job_row *row, const cJSON *summary,
                       int s, int shaft, size_t *N, long *R) {
    float *f = NULL;
    srv_status rc = srv_store_tsa(r->ctx->store, row->seq, s, shaft, &f, N, R);
    if (rc == SRV_NOTFOUND && !(route_kept_signals(r, row) >> s & 1)) {
        route_results_missing(r, resp, row, s, "TSA");
        return NULL;
    }
    if (rc == SRV_NOTFOUND) {
        const cJSON *o = cJSON_GetObjectItemCaseSensitive(
            cJSON_GetObjectItemCaseSensitive(
                cJSON_GetObjectItemCaseSensitive(summary, "indicators"), dt_signal_table()[s].name),
            dt_shaft_name(shaft));
        const cJSON *why = cJSON_GetObjectItemCaseSensitive(o, "reason");
        char d[300];
        snprintf(d, sizeof d, "job %s has no TSA of the %s: %s", row->id, dt_shaft_name(shaft),
                 cJSON_IsString(why) ? why->valuestring
                                     : "it was run before the diagnostics were stored");
        srv_resp_problem(resp, 422, d, "output.duration", "record too short for two turns");
        return NULL;
    }
    double *d = rc == SRV_OK ? malloc((*N ? *N : 1) * sizeof *d) : NULL;
    if (!d) {
        free(f);
        srv_resp_problem(resp, rc == SRV_OK ? 503 : 500,
                         rc == SRV_OK ? "out of memory" : "stored TSA unreadable", NULL, NULL);
        return NULL;
    }
    for (size_t k = 0; k < *N; k++)
        d[k] = (double)f[k];
    free(f);
    return d;
}

static double *load_tsa(srv_req *r, srv_resp *resp, const djob *j, int s, int shaft, size_t *N,
                        long *R) {
    return route_load_tsa(r, resp, &j->row, j->summary, s, shaft, N, R);
}

static int shaft_teeth(const djob *j, int shaft) {
    return (int)(shaft == DT_SHAFT_WHEEL ? j->req.job.params.gear.Z21 : j->req.job.params.gear.Z12);
}

static double shaft_freq(const djob *j, int shaft) {
    dt_kinematics k;
    dt_kinematics_of(&j->req.job.params, &k);
    return shaft == DT_SHAFT_WHEEL ? k.fw : k.fp;
}

static double fe_order(const djob *j, int shaft) {
    dt_kinematics k;
    dt_kinematics_of(&j->req.job.params, &k);
    return k.fe / shaft_freq(j, shaft);
}

/* Analyses one stored TSA: g/e/d/amp may be NULL. 0 or -1 (answer in resp). */
static int analyse(srv_resp *resp, const djob *j, int shaft, const double *s, size_t N, long R,
                   double *e, double *d, double *amp, dt_tsa_indicators *ind) {
    dt_diag_plan *p = jp_diag_plan_new(N);
    if (!p) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return -1;
    }
    int rc =
        dt_tsa_analyse(p, s, shaft_teeth(j, shaft), fe_order(j, shaft), R, NULL, e, d, amp, ind);
    jp_diag_plan_free(p);
    if (rc) {
        srv_resp_problem(resp, 500, ind->reason, NULL, NULL);
        return -1;
    }
    return 0;
}

void route_tsa_get(srv_req *r, srv_resp *resp) {
    int s = route_find_signal(resp, r->params[1]);
    if (s < 0) return;
    int shaft, csv;
    if (query_shaft(r, resp, &shaft) || (csv = query_csv(r, resp)) < 0) return;
    djob j;
    if (djob_load(r, resp, r->params[0], &j)) return;
    size_t N;
    long R;
    double *ts = load_tsa(r, resp, &j, s, shaft, &N, &R);
    double *e = ts ? malloc(N * sizeof *e) : NULL, *d = ts ? malloc(N * sizeof *d) : NULL;
    float *f = ts ? malloc(3 * N * sizeof *f) : NULL;
    dt_tsa_indicators ind;
    if (ts && (!e || !d || !f))
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    else if (ts && analyse(resp, &j, shaft, ts, N, R, e, d, NULL, &ind) == 0) {
        dt_tsa_input_absent(s, &ind); /* the average is served, its indicators are not */
        for (size_t k = 0; k < N; k++) {
            f[k] = (float)ts[k];
            f[N + k] = (float)e[k];
            f[2 * N + k] = (float)d[k];
        }
        const dt_signal_info *info = &dt_signal_table()[s];
        size_t len = 0;
        char *text =
            api_tsa_text(info->name, info->unit, shaft, R, N, f, f + N, f + 2 * N, &ind, csv, &len);
        if (text)
            srv_resp_text(resp, 200, csv ? "text/csv; charset=utf-8" : "application/json", text,
                          len);
        else
            srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    }
    free(ts), free(e), free(d), free(f);
    djob_clear(&j);
}

void route_lines_get(srv_req *r, srv_resp *resp) {
    int s = route_find_signal(resp, r->params[1]);
    if (s < 0) return;
    djob j;
    if (djob_load(r, resp, r->params[0], &j)) return;
    size_t N;
    long R;
    double *ts = load_tsa(r, resp, &j, s, DT_SHAFT_PINION, &N, &R);
    double *amp = ts ? malloc((N / 2 + 1) * sizeof *amp) : NULL;
    dt_tsa_indicators ind;
    if (ts && !amp)
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    else if (ts && analyse(resp, &j, DT_SHAFT_PINION, ts, N, R, NULL, NULL, amp, &ind) == 0) {
        const int Z = shaft_teeth(&j, DT_SHAFT_PINION);
        size_t nl = dt_line_table(amp, N, Z, shaft_freq(&j, DT_SHAFT_PINION), NULL, 0);
        dt_line *lines = malloc((nl ? nl : 1) * sizeof *lines);
        if (lines) {
            dt_line_table(amp, N, Z, shaft_freq(&j, DT_SHAFT_PINION), lines, nl);
            const dt_signal_info *info = &dt_signal_table()[s];
            cJSON *o = api_lines_json(info->name, info->unit, lines, nl);
            cJSON_AddStringToObject(o, "shaft", "pinion");
            cJSON_AddNumberToObject(o, "revolutions", (double)R);
            srv_resp_json(resp, 200, o);
        } else {
            srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        }
        free(lines);
    }
    free(ts), free(amp);
    djob_clear(&j);
}

/* "[v,...]" of n doubles (as float when fl). */
static void put_array(srv_buf *b, const double *v, size_t n, int fl) {
    char num[API_FMT_BUF + 2];
    srv_buf_put(b, "[", 1);
    for (size_t i = 0; i < n; i++) {
        int m = fl ? api_fmt_float(num, (float)v[i]) : api_fmt_double(num, v[i]);
        if (i + 1 < n) num[m++] = ',';
        srv_buf_put(b, num, (size_t)m);
    }
    srv_buf_put(b, "]", 1);
}

/* ?kind=envelope|order of GET /v1/jobs/{id}/spectra/{name} (kind amplitude stays in
 * routes_results.c). Answers in resp; unknown kind: 400 naming kind. */
void route_spectrum_diag(srv_req *r, srv_resp *resp, const char *kind) {
    const int env = !strcmp(kind, "envelope"), ord = !strcmp(kind, "order");
    if (!env && !ord) {
        char d[120];
        snprintf(d, sizeof d, "kind must be amplitude, envelope or order, not '%.40s'", kind);
        srv_resp_problem(resp, 400, d, "kind", "unknown kind");
        return;
    }
    int s = route_find_signal(resp, r->params[1]);
    if (s < 0) return;
    int shaft, csv, db = 0;
    if (query_shaft(r, resp, &shaft) || (csv = query_csv(r, resp)) < 0) return;
    const char *sc = srv_query(r, "scale");
    if (sc && !(db = !strcmp(sc, "db")) && strcmp(sc, "linear")) {
        srv_resp_problem(resp, 400, "scale must be linear or db", "scale", "unknown scale");
        return;
    }
    const char *band = srv_query(r, "band");
    double f1 = 0, f2 = 0;
    char err[200];
    if (band && srv_band_parse(band, 0, &f1, &f2, err, sizeof err)) {
        srv_resp_problem(resp, 400, err, "band", "bad band");
        return;
    }
    djob j;
    if (djob_load(r, resp, r->params[0], &j)) return;
    const dt_signal_info *info = &dt_signal_table()[s];
    dt_kinematics kin;
    dt_kinematics_of(&j.req.job.params, &kin);
    if (env) {
        if (band && srv_band_parse(band, j.row.fs, &f1, &f2, err, sizeof err)) {
            srv_resp_problem(resp, 400, err, "band", "band outside (0, fs/2)");
            djob_clear(&j);
            return;
        }
        if (!band) dt_envelope_band(&kin, j.row.fs, &f1, &f2);
        float *x = NULL;
        size_t n = 0;
        const size_t want = (size_t)j.row.n_samples, nb = dt_spectrum_bins(want);
        double *xd = NULL, *amp = NULL;
        float *af = NULL;
        dt_diag_plan *p = NULL;
        int ok = srv_store_blob(r->ctx->store, j.row.seq, s, SRV_KIND_SIGNAL, &x, &n) == SRV_OK &&
                 n == want;
        if (!ok) route_results_missing(r, resp, &j.row, s, "record");
        if (ok) {
            xd = malloc(n * sizeof *xd);
            amp = malloc(nb * sizeof *amp);
            af = malloc(nb * sizeof *af);
            p = xd && amp && af ? jp_diag_plan_new(n) : NULL;
            if (!p) {
                ok = 0;
                srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
            }
        }
        if (ok) {
            for (size_t i = 0; i < n; i++)
                xd[i] = (double)x[i];
            if (dt_envelope_spectrum(p, xd, j.row.fs, f1, f2, amp)) {
                ok = 0;
                snprintf(err, sizeof err, "the band %g,%g Hz holds no frequency bin", f1, f2);
                srv_resp_problem(resp, 400, err, "band", "empty band");
            }
        }
        if (ok) {
            for (size_t k = 0; k < nb; k++)
                af[k] = (float)amp[k];
            size_t len = 0;
            char *text = NULL;
            if (csv) {
                srv_buf b = {0};
                srv_buf_printf(&b, "f,%s_envelope%s\n", info->name, db ? "_db" : "");
                char num[2 * API_FMT_BUF + 2];
                for (size_t k = 0; k < nb; k++) {
                    int m = api_fmt_double(num, (double)k * j.row.fs / (double)dt_fft_len(n));
                    num[m++] = ',';
                    m += api_fmt_float(num + m, db ? (float)dt_db(af[k]) : af[k]);
                    num[m++] = '\n';
                    srv_buf_put(&b, num, (size_t)m);
                }
                text = srv_buf_take(&b, &len);
            } else {
                /* the spectrum object of API.md, with kind and band in front */
                size_t l0 = 0;
                char *body = api_spectrum_text(info->name, info->unit, DT_WIN_HANN, db, j.row.fs, n,
                                               af, 0, INFINITY, &kin, &l0);
                if (body && body[0] == '{') {
                    srv_buf b = {0};
                    srv_buf_printf(&b, "{\"kind\":\"envelope\",\"band\":[%.17g,%.17g],", f1, f2);
                    srv_buf_put(&b, body + 1, l0 - 1);
                    text = srv_buf_take(&b, &len);
                }
                free(body);
            }
            if (text)
                srv_resp_text(resp, 200, csv ? "text/csv; charset=utf-8" : "application/json", text,
                              len);
            else
                srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        }
        if (p) jp_diag_plan_free(p);
        free(x), free(xd), free(amp), free(af);
        djob_clear(&j);
        return;
    }
    size_t N;
    long R;
    double *ts = load_tsa(r, resp, &j, s, shaft, &N, &R);
    double *amp = ts ? malloc((N / 2 + 1) * sizeof *amp) : NULL;
    double *ord_f = ts ? malloc((N / 2 + 1) * 2 * sizeof *ord_f) : NULL;
    dt_tsa_indicators ind;
    if (ts && (!amp || !ord_f))
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    else if (ts && analyse(resp, &j, shaft, ts, N, R, NULL, NULL, amp, &ind) == 0) {
        const size_t nb = N / 2 + 1;
        const double f = shaft_freq(&j, shaft);
        for (size_t m = 0; m < nb; m++) {
            ord_f[m] = (double)m;
            ord_f[nb + m] = (double)m * f;
            if (db) amp[m] = dt_db(amp[m]);
        }
        srv_buf b = {0};
        size_t len = 0;
        if (csv) {
            srv_buf_printf(&b, "order,freq,%s%s\n", info->name, db ? "_db" : "");
            char num[3 * API_FMT_BUF + 4];
            for (size_t m = 0; m < nb; m++) {
                int k = snprintf(num, sizeof num, "%zu,", m);
                k += api_fmt_double(num + k, ord_f[nb + m]);
                num[k++] = ',';
                k += api_fmt_float(num + k, (float)amp[m]);
                num[k++] = '\n';
                srv_buf_put(&b, num, (size_t)k);
            }
        } else {
            srv_buf_printf(&b,
                           "{\"name\":\"%s\",\"unit\":\"%s\",\"kind\":\"order\",\"shaft\":\"%s\","
                           "\"scale\":\"%s\",\"revolutions\":%ld,\"points\":%zu,\"order\":",
                           info->name, info->unit, dt_shaft_name(shaft), db ? "db" : "linear", R,
                           N);
            put_array(&b, ord_f, nb, 0);
            srv_buf_printf(&b, ",\"freq\":");
            put_array(&b, ord_f + nb, nb, 0);
            srv_buf_printf(&b, ",\"amplitude\":");
            put_array(&b, amp, nb, 1);
            srv_buf_put(&b, "}", 1);
        }
        char *text = srv_buf_take(&b, &len);
        if (text)
            srv_resp_text(resp, 200, csv ? "text/csv; charset=utf-8" : "application/json", text,
                          len);
        else
            srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    }
    free(ts), free(amp), free(ord_f);
    djob_clear(&j);
}

/* ---- compare ---- */

/* What a compared job brings to api_detect: its TSAs (one query), its records and summary rms
 * (the record of a signal only when asked; a study job keeps few), its own noise. */
typedef struct {
    float *tsa[DT_NSHAFTS];
    float *rec[DT_NSIGNALS];
    int oom;
} cdata;

typedef struct {
    cdata *d;
    api_detect_job *j;
} cdata_ctx;

static void cdata_row(int s, int h, long R, const float *f, size_t N, void *vctx) {
    cdata_ctx *c = vctx;
    if (s < 0 || s >= DT_NSIGNALS || h < 0 || h >= DT_NSHAFTS || N < 8) return;
    if (!c->d->tsa[h]) {
        c->d->tsa[h] = malloc((size_t)DT_NSIGNALS * N * sizeof *c->d->tsa[h]);
        c->j->N[h] = N;
        c->j->R[h] = R;
        if (!c->d->tsa[h]) c->d->oom = 1;
    }
    if (!c->d->tsa[h] || c->j->N[h] != N || c->j->R[h] != R) return;
    memcpy(c->d->tsa[h] + (size_t)s * N, f, N * sizeof *f);
    c->j->tsa_have[h] |= (uint64_t)1 << s;
}

static void cdata_clear(cdata *d) {
    for (int h = 0; h < DT_NSHAFTS; h++)
        free(d->tsa[h]);
    for (int s = 0; s < DT_NSIGNALS; s++)
        free(d->rec[s]);
    memset(d, 0, sizeof *d);
}

/* Fills j from the store for the signals asked (bit s of want). 0, or -1 (answer in resp). */
static int cdata_load(srv_req *r, srv_resp *resp, const djob *dj, uint64_t want, cdata *d,
                      api_detect_job *j) {
    memset(d, 0, sizeof *d);
    memset(j, 0, sizeof *j);
    j->id = dj->row.id;
    j->own_noise = api_detect_own_noise(&dj->req.job);
    cdata_ctx c = {d, j};
    int rows = 0;
    if (srv_store_tsa_each(r->ctx->store, dj->row.seq, cdata_row, &c, &rows) != SRV_OK || d->oom) {
        srv_resp_problem(resp, d->oom ? 503 : 500,
                         d->oom ? "out of memory" : "stored TSA unreadable", NULL, NULL);
        return -1;
    }
    for (int h = 0; h < DT_NSHAFTS; h++)
        j->tsa[h] = d->tsa[h];
    j->n = (size_t)dj->row.n_samples;
    const cJSON *ind = cJSON_GetObjectItemCaseSensitive(dj->summary, "indicators");
    for (int s = 0; s < DT_NSIGNALS; s++) {
        const cJSON *v = cJSON_GetObjectItemCaseSensitive(
            cJSON_GetObjectItemCaseSensitive(ind, dt_signal_table()[s].name), "rms");
        j->rms[s] = cJSON_IsNumber(v) ? v->valuedouble : NAN;
        if (!(want >> s & 1)) continue;
        size_t n = 0;
        if (srv_store_blob(r->ctx->store, dj->row.seq, s, SRV_KIND_SIGNAL, &d->rec[s], &n) !=
                SRV_OK ||
            n != j->n) {
            free(d->rec[s]);
            d->rec[s] = NULL;
        }
        j->rec[s] = d->rec[s];
    }
    return 0;
}

static void plan_lock(int lock) {
    jp_plan_lock(lock);
}

void route_compare(srv_req *r, srv_resp *resp) {
    const char *base = srv_query(r, "base"), *with = srv_query(r, "with"),
               *tops = srv_query(r, "top");
    if (!base || !*base) {
        srv_resp_problem(resp, 400, "base={id} names the baseline job (a healthy one)", "base",
                         "missing");
        return;
    }
    if (!with || !*with) {
        srv_resp_problem(resp, 400, "with={id}[,{id}...] names the jobs to compare", "with",
                         "missing");
        return;
    }
    api_detect_opts opt = {40, 0, 20, plan_lock};
    if (tops) {
        long v;
        if (srv_parse_whole(tops, 1, MAX_TOP, &v)) {
            srv_resp_problem(resp, 400, "top must be a whole number from 1 to 100000", "top",
                             "not a positive integer");
            return;
        }
        opt.top = (size_t)v;
    }
    char err[200];
    const char *snr = srv_query(r, "snr_db"), *chan = srv_query(r, "channels");
    if (snr && api_detect_parse_snr(snr, &opt.snr_db, err, sizeof err)) {
        srv_resp_problem(resp, 400, err, "snr_db", "not a number from -20 to 200");
        return;
    }
    if (chan && api_detect_parse_channels(chan, &opt.all, err, sizeof err)) {
        srv_resp_problem(resp, 400, err, "channels", "unknown channels");
        return;
    }
    char ids[MAX_COMPARE][128];
    size_t nw = 0;
    for (const char *p = with; *p;) {
        const char *c = strchr(p, ',');
        size_t l = c ? (size_t)(c - p) : strlen(p);
        if (l == 0 || l >= sizeof ids[0] || nw == MAX_COMPARE) {
            srv_resp_problem(resp, 400,
                             nw == MAX_COMPARE ? "with names more than 16 jobs"
                                               : "with must be job ids separated by commas",
                             "with", "bad list");
            return;
        }
        memcpy(ids[nw], p, l);
        ids[nw++][l] = 0;
        p = c ? c + 1 : p + l;
        if (c && !*p) {
            srv_resp_problem(resp, 400, "with must not end in a comma", "with", "bad list");
            return;
        }
    }
    djob *jobs = calloc(nw + 1, sizeof *jobs);
    cdata *data = calloc(nw + 1, sizeof *data);
    api_detect_job *dj = calloc(nw + 1, sizeof *dj);
    size_t loaded = 0;
    if (!jobs || !data || !dj) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        goto out;
    }
    for (size_t i = 0; i <= nw; i++) {
        const char *id = i == 0 ? base : ids[i - 1];
        if (djob_load(r, resp, id, &jobs[i])) {
            if (resp->status == 404 || resp->status == 409) {
                char d[200];
                const int missing = resp->status == 404;
                snprintf(d, sizeof d,
                         missing ? "no job with id '%.64s'"
                                 : "job %.64s has no results yet (not succeeded)",
                         id);
                free(resp->body);
                resp->body = NULL;
                srv_resp_problem(resp, missing ? 404 : 409, d, i == 0 ? "base" : "with",
                                 missing ? "unknown job" : "not succeeded");
            }
            goto out;
        }
        loaded = i + 1;
        if (i > 0 && !api_compare_kinematics_match(jobs[0].summary, jobs[i].summary)) {
            char d[300];
            snprintf(d, sizeof d,
                     "job %.64s has other kinematics or sample rate than the base %.64s: "
                     "its indicators are not comparable",
                     ids[i - 1], base);
            srv_resp_problem(resp, 422, d, "with", "other kinematics");
            goto out;
        }
        if (i > 0 && jobs[i].req.job.output.anti_alias != jobs[0].req.job.output.anti_alias) {
            char d[300];
            snprintf(d, sizeof d,
                     "job %.64s has output.anti_alias %s, the base %.64s %s: a point-sampled and "
                     "an anti-aliased record are not comparable",
                     ids[i - 1], jobs[i].req.job.output.anti_alias ? "true" : "false", base,
                     jobs[0].req.job.output.anti_alias ? "true" : "false");
            srv_resp_problem(resp, 422, d, "with", "other measurement chain");
            goto out;
        }
    }
    uint64_t want = 0;
    for (int s = 0; s < DT_NSIGNALS; s++)
        if (opt.all || api_signal_measured(s)) want |= (uint64_t)1 << s;
    for (size_t i = 0; i <= nw; i++)
        if (cdata_load(r, resp, &jobs[i], want, &data[i], &dj[i])) goto out;
    {
        api_detect_kin kin;
        api_detect_kin_of(&jobs[0].req.job.params, jobs[0].row.fs, &kin);
        cJSON *o = api_detect_compare(&opt, &kin, &dj[0], dj + 1, nw);
        if (o)
            srv_resp_json(resp, 200, o);
        else
            srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    }
out:
    for (size_t i = 0; i < loaded; i++) {
        djob_clear(&jobs[i]);
        if (data) cdata_clear(&data[i]);
    }
    free(jobs), free(data), free(dj);
}
