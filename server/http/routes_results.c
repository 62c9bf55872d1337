/* routes_results: the stored results of a succeeded job: signal list, signal samples, spectra.
 *
 * Everything is read from the store's float32 blobs, nothing is simulated again. The Hann
 * spectrum is stored; rect and flattop are computed from the stored record on request (one
 * FFT, well under a millisecond). The text comes from api/ (api_signal_*, api_spectrum_text),
 * the same functions `drivetrain run` writes its files with, so the default spectrum JSON is
 * byte-identical to the CLI's. */
#include "api.h"
#include "plots.h"
#include "routes.h"
#include "spectra.h"
#include "util.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int route_load_done(srv_req *r, srv_resp *resp, const char *id, int with_request,
                    srv_job_row *row) {
    if (route_load_job(r, resp, id, with_request, row)) return -1;
    if (strcmp(row->state, "succeeded") || row->n_samples <= 0) {
        char d[160];
        snprintf(d, sizeof d, "job %s is %s: results exist only once it has succeeded", row->id,
                 row->state);
        srv_resp_problem(resp, 409, d, "state", "no results yet");
        srv_job_row_clear(row);
        return -1;
    }
    return 0;
}

int route_find_signal(srv_resp *resp, const char *name) {
    int s = dt_signal_find(name);
    if (s < 0) {
        char d[200];
        snprintf(d, sizeof d, "no signal named '%.64s' (GET /v1/model lists them)", name);
        srv_resp_problem(resp, 404, d, "name", "unknown signal");
    }
    return s;
}

/* A finite number from a query value; 1 ok, 0 absent, -1 bad (answer in resp). */
static int query_number(srv_req *r, srv_resp *resp, const char *name, double *out) {
    const char *v = srv_query(r, name);
    if (!v) return 0;
    if (srv_parse_number(v, out)) {
        char msg[120];
        snprintf(msg, sizeof msg, "%s must be a finite decimal number", name);
        srv_resp_problem(resp, 400, msg, name, "not a finite decimal number");
        return -1;
    }
    return 1;
}

/* format=json|csv; 0 json, 1 csv, -1 bad. */
static int query_format(srv_req *r, srv_resp *resp) {
    const char *f = srv_query(r, "format");
    if (!f || !strcmp(f, "json")) return 0;
    if (!strcmp(f, "csv")) return 1;
    srv_resp_problem(resp, 400, "format must be json or csv", "format", "unknown format");
    return -1;
}

unsigned long long route_kept_signals(srv_req *r, const srv_job_row *row) {
    unsigned long long keep = SRV_KEEP_ALL;
    srv_study_row study;
    if (row->study_seq &&
        srv_store_study_get(r->ctx->store, NULL, row->study_seq, &study) == SRV_OK) {
        keep = study.keep;
        srv_study_row_clear(&study);
    }
    return keep;
}

void route_results_missing(srv_req *r, srv_resp *resp, const srv_job_row *row, int s,
                           const char *what) {
    if (route_kept_signals(r, row) >> s & 1) {
        char d[160];
        snprintf(d, sizeof d, "stored %s of %s missing or damaged", what,
                 dt_signal_table()[s].name);
        srv_resp_problem(resp, 500, d, NULL, NULL);
        return;
    }
    char d[400];
    snprintf(d, sizeof d,
             "job %s is a point of study %s, which kept no %s of %s (a study keeps the records, "
             "spectra and TSA of its keep.signals only): name %s in keep.signals of a new study, "
             "or run this point as a single job (POST /v1/jobs with its request)",
             row->id, row->study_id, what, dt_signal_table()[s].name, dt_signal_table()[s].name);
    srv_resp_problem(resp, 404, d, "keep.signals", "not kept by the study");
}

void route_signals_list(srv_req *r, srv_resp *resp) {
    srv_job_row row;
    if (route_load_done(r, resp, r->params[0], 0, &row)) return;
    const dt_signal_info *tab = dt_signal_table();
    cJSON *root = cJSON_CreateObject();
    cJSON_AddStringToObject(root, "job", row.id);
    /* Bytes of the stored blobs (records + Hann spectra): what a job costs in the store. */
    long long bytes = 0;
    if (srv_store_result_bytes(r->ctx->store, row.seq, &bytes) != SRV_OK) bytes = -1;
    cJSON_AddNumberToObject(root, "stored_bytes", (double)bytes);
    cJSON *arr = cJSON_AddArrayToObject(root, "signals");
    /* A study job keeps only its study's keep.signals: list those, not what would 404. */
    const unsigned long long keep = route_kept_signals(r, &row);
    char link[160];
    for (int s = 0; s < DT_NSIGNALS; s++) {
        if (!(keep >> s & 1)) continue;
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "name", tab[s].name);
        cJSON_AddStringToObject(o, "unit", tab[s].unit);
        cJSON_AddNumberToObject(o, "samples", (double)row.n_samples);
        cJSON_AddNumberToObject(o, "sample_rate", row.fs);
        cJSON_AddNumberToObject(o, "t0", row.t0);
        snprintf(link, sizeof link, "/v1/jobs/%s/signals/%s", row.id, tab[s].name);
        cJSON_AddStringToObject(o, "href", link);
        snprintf(link, sizeof link, "/v1/jobs/%s/spectra/%s", row.id, tab[s].name);
        cJSON_AddStringToObject(o, "spectrum", link);
        cJSON_AddItemToArray(arr, o);
    }
    srv_job_row_clear(&row);
    srv_resp_json(resp, 200, root);
}

void route_signal_get(srv_req *r, srv_resp *resp) {
    int s = route_find_signal(resp, r->params[1]);
    if (s < 0) return;
    double from = 0, to = 0;
    int has_from, has_to, csv;
    if ((has_from = query_number(r, resp, "from", &from)) < 0) return;
    if ((has_to = query_number(r, resp, "to", &to)) < 0) return;
    if (has_from && has_to && to < from) {
        srv_resp_problem(resp, 400, "to must not be before from", "to", "before from");
        return;
    }
    size_t step = 1;
    const char *st = srv_query(r, "step");
    if (st) {
        long v;
        if (srv_parse_whole(st, 1, 100000000L, &v)) {
            srv_resp_problem(resp, 400, "step must be a positive integer (samples)", "step",
                             "not a positive integer");
            return;
        }
        step = (size_t)v;
    }
    if ((csv = query_format(r, resp)) < 0) return;
    srv_job_row row;
    if (route_load_done(r, resp, r->params[0], 0, &row)) return;
    float *x = NULL;
    size_t n = 0;
    if (srv_store_blob(r->ctx->store, row.seq, s, SRV_KIND_SIGNAL, &x, &n) != SRV_OK ||
        (long long)n != row.n_samples) {
        free(x);
        route_results_missing(r, resp, &row, s, "record");
        srv_job_row_clear(&row);
        return;
    }
    size_t k0, k1;
    srv_sample_range(row.t0, row.fs, n, has_from, from, has_to, to, &k0, &k1);
    const dt_signal_info *info = &dt_signal_table()[s];
    size_t len = 0;
    char *text =
        csv ? api_signal_csv(info->name, row.t0, row.fs, x, n, k0, k1, step, &len)
            : api_signal_json(info->name, info->unit, row.t0, row.fs, x, n, k0, k1, step, &len);
    free(x);
    srv_job_row_clear(&row);
    if (!text) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    srv_resp_text(resp, 200, csv ? "text/csv; charset=utf-8" : "application/json", text, len);
}

static char *spectrum_csv(const char *name, int db, double df, const float *amp, size_t nb,
                          double fmin, double fmax, size_t *len) {
    srv_buf b = {0};
    srv_buf_printf(&b, "f,%s%s\n", name, db ? "_db" : "");
    char num[2 * API_FMT_BUF + 2];
    for (size_t k = 0; k < nb; k++) {
        double f = (double)k * df;
        if (f < fmin - 1e-9 * df || f > fmax + 1e-9 * df) continue;
        int m = api_fmt_double(num, f);
        num[m++] = ',';
        m += api_fmt_float(num + m, db ? (float)dt_db(amp[k]) : amp[k]);
        num[m++] = '\n';
        srv_buf_put(&b, num, (size_t)m);
    }
    return srv_buf_take(&b, len);
}

float *route_spectrum_load(srv_store *st, long long seq, int s, size_t n, dt_window w) {
    const size_t nb = dt_spectrum_bins(n);
    float *amp = NULL;
    size_t got = 0;
    /* The stored Hann spectrum; made again from the record when it is of another grid (a
     * record of a length that is not 7-smooth, stored before such records were padded) */
    if (w == DT_WIN_HANN && srv_store_blob(st, seq, s, SRV_KIND_SPECTRUM, &amp, &got) == SRV_OK &&
        got == nb)
        return amp;
    free(amp);
    float *x = NULL;
    int ok = srv_store_blob(st, seq, s, SRV_KIND_SIGNAL, &x, &got) == SRV_OK && got == n;
    double *xd = ok ? malloc(n * sizeof *xd) : NULL;
    double *ad = ok ? malloc(nb * sizeof *ad) : NULL;
    amp = ok ? malloc(nb * sizeof *amp) : NULL;
    ok = ok && xd && ad && amp;
    if (ok) {
        for (size_t i = 0; i < n; i++)
            xd[i] = (double)x[i];
        ok = jp_spectrum(xd, n, w, ad) == 0;
        for (size_t k = 0; ok && k < nb; k++)
            amp[k] = (float)ad[k];
    }
    free(x);
    free(xd);
    free(ad);
    if (!ok) {
        free(amp);
        amp = NULL;
    }
    return amp;
}

void route_spectrum_get(srv_req *r, srv_resp *resp) {
    const char *kind = srv_query(r, "kind");
    if (kind && strcmp(kind, "amplitude")) {
        route_spectrum_diag(r, resp, kind); /* envelope, order (routes_diag.c) */
        return;
    }
    int s = route_find_signal(resp, r->params[1]);
    if (s < 0) return;
    dt_window w = DT_WIN_HANN;
    const char *ws = srv_query(r, "window");
    if (ws) {
        int v = dt_window_parse(ws);
        if (v < 0) {
            srv_resp_problem(resp, 400, "window must be hann, rect or flattop", "window",
                             "unknown window");
            return;
        }
        w = (dt_window)v;
    }
    int db = 0;
    const char *sc = srv_query(r, "scale");
    if (sc) {
        if (!strcmp(sc, "db"))
            db = 1;
        else if (strcmp(sc, "linear")) {
            srv_resp_problem(resp, 400, "scale must be linear or db", "scale", "unknown scale");
            return;
        }
    }
    double fmin = 0, fmax = INFINITY;
    int has_min, has_max, csv;
    if ((has_min = query_number(r, resp, "fmin", &fmin)) < 0) return;
    if ((has_max = query_number(r, resp, "fmax", &fmax)) < 0) return;
    if (fmin < 0 || (has_max && fmax < fmin)) {
        srv_resp_problem(resp, 400, "need 0 <= fmin <= fmax", fmin < 0 ? "fmin" : "fmax",
                         "bad frequency range");
        return;
    }
    if ((csv = query_format(r, resp)) < 0) return;
    srv_job_row row;
    if (route_load_done(r, resp, r->params[0], 1, &row)) return;
    size_t n = (size_t)row.n_samples, nb = dt_spectrum_bins(n);
    /* Frequencies past the sample rate select the same (no) bins as the rate itself; clamped,
     * fmin/df and fmax/df stay far inside size_t wherever they are turned into bin numbers. */
    if (fmin > row.fs) fmin = row.fs;
    if (fmax > row.fs) fmax = row.fs;
    float *amp = route_spectrum_load(r->ctx->store, row.seq, s, n, w);
    int ok = amp != NULL;
    api_request *req = ok ? malloc(sizeof *req) : NULL;
    api_errors *errs = ok ? malloc(sizeof *errs) : NULL;
    const int mem = ok && req && errs;
    ok = mem && api_request_parse(row.request, row.request_len, req, errs) == 0;
    char *text = NULL;
    size_t len = 0;
    if (ok) {
        const dt_signal_info *info = &dt_signal_table()[s];
        if (csv) {
            text = spectrum_csv(info->name, db, row.fs / (double)dt_fft_len(n), amp, nb, fmin, fmax,
                                &len);
        } else {
            dt_kinematics kin;
            dt_kinematics_of(&req->job.params, &kin);
            double band[2];
            const int has_band = api_transition_band(&req->job, row.fs, band);
            text = api_spectrum_text_band(info->name, info->unit, w, db, row.fs, n, amp, fmin, fmax,
                                          &kin, NULL, has_band ? band : NULL, &len);
        }
    }
    free(req);
    free(errs);
    if (!amp)
        route_results_missing(r, resp, &row, s, "spectrum");
    else if (!mem)
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
    else if (!ok)
        srv_resp_problem(resp, 500, "stored request unreadable", NULL, NULL);
    free(amp);
    srv_job_row_clear(&row);
    if (!ok) return;
    if (!text) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    srv_resp_text(resp, 200, csv ? "text/csv; charset=utf-8" : "application/json", text, len);
}
