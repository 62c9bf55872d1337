/* routes_plots: GET /v1/jobs/{id}/plots/{name}.png, a PNG of one signal of a succeeded job,
 * of any kind in the table of plot kinds (plots.h: time, the record; spectrum, the stored Hann
 * spectrum; tsa, envelope, order: the diagnostics, from the stored TSA or record), optionally
 * against the same signal of another job (compare={id}).
 *
 * Order: kind= and the options that kind reads are checked first (400 naming the option; an
 * option the kind does not read is ignored), then the ids (400/404/409 before any blob is
 * read); then the PNG cache is asked under a key made of both ids, the signal and the
 * canonical options. Results of a succeeded job never change and a deleted job fails the row
 * lookup before the cache is asked, so cached bytes are never stale. On a miss the data the
 * kind's row names is read, the kind's builder (the same one `drivetrain plot` uses) makes the
 * spec and render/ draws it on its own threads; the HTTP thread only waits. */
#include "api.h"
#include "plots.h"
#include "routes.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* One job's inputs for the plot builder, read from the store; freed by side_clear. */
typedef struct {
    srv_job_row row;
    api_request req;
    cJSON *summary; /* data tsa: the reason a shaft has no TSA */
    float *data;
} side;

static void side_clear(side *sd) {
    free(sd->data);
    cJSON_Delete(sd->summary);
    srv_job_row_clear(&sd->row);
}

/* The stored TSA of the shaft as float32, into pj. 0 or -1 (problem in resp). */
static int side_tsa(srv_req *r, srv_resp *resp, int sig, const srv_plot_opts *o, side *sd,
                    srv_plot_job *pj) {
    size_t N = 0;
    long R = 0;
    double *d = route_load_tsa(r, resp, &sd->row, sd->summary, sig, o->shaft, &N, &R);
    if (!d) return -1;
    sd->data = malloc((N ? N : 1) * sizeof *sd->data);
    if (!sd->data) {
        free(d);
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return -1;
    }
    for (size_t k = 0; k < N; k++)
        sd->data[k] = (float)d[k];
    free(d);
    pj->tsa = sd->data;
    pj->points = N;
    pj->revolutions = R;
    return 0;
}

/* Reads what a side of the kind needs (its row's data) and the request's parameters into pj.
 * 0 or -1 (problem in resp). */
static int side_load(srv_req *r, srv_resp *resp, int sig, const srv_plot_opts *o, side *sd,
                     srv_plot_job *pj) {
    const srv_plot_data data = srv_plot_kinds[o->kind].data;
    size_t n = (size_t)sd->row.n_samples, got = 0;
    api_errors *errs = malloc(sizeof *errs);
    int ok = errs && api_request_parse(sd->row.request, sd->row.request_len, &sd->req, errs) == 0;
    free(errs);
    if (ok && data == SRV_PLOT_DATA_TSA) {
        sd->summary =
            sd->row.summary ? api_json_parse(sd->row.summary, strlen(sd->row.summary), NULL) : NULL;
        ok = sd->summary != NULL;
    }
    if (ok) srv_plot_job_set(pj, sd->row.id, &sd->req, o, n, sd->row.t0, sd->row.fs);
    if (ok && data == SRV_PLOT_DATA_TSA) return side_tsa(r, resp, sig, o, sd, pj);
    const int parsed = ok; /* past here a failure is the stored data's */
    int spectrum = data == SRV_PLOT_DATA_SPECTRUM;
    if (ok && spectrum)
        ok = (sd->data = route_spectrum_load(r->ctx->store, sd->row.seq, sig, n, DT_WIN_HANN)) !=
             NULL;
    else if (ok)
        ok = srv_store_blob(r->ctx->store, sd->row.seq, sig, SRV_KIND_SIGNAL, &sd->data, &got) ==
                 SRV_OK &&
             got == n;
    if (!ok && parsed) {
        route_results_missing(r, resp, &sd->row, sig, spectrum ? "spectrum" : "record");
        return -1;
    }
    if (!ok) {
        srv_resp_problem(resp, 500, "stored results of the job are missing or damaged", NULL, NULL);
        return -1;
    }
    if (spectrum)
        pj->amp = sd->data;
    else
        pj->signal = sd->data;
    return 0;
}

/* The options of the kind asked for (kind= first: it says which options are read). 0, or -1
 * with a 400 in resp naming the option. */
static int read_opts(srv_req *r, srv_resp *resp, srv_plot_opts *o) {
    char err[200];
    const char *bad = NULL;
    srv_plot_opts_default(o);
    const char *kind = srv_query(r, "kind");
    if (kind && srv_plot_opt_set(o, "kind", kind, err, sizeof err)) bad = "kind";
    for (const char *const *opt = srv_plot_kinds[o->kind].opts; *opt && !bad; opt++) {
        const char *v = srv_query(r, *opt);
        if (v && srv_plot_opt_set(o, *opt, v, err, sizeof err)) bad = *opt;
    }
    if (!bad && srv_plot_opts_check(o, &bad, err, sizeof err) == 0) return 0;
    srv_resp_problem(resp, 400, err, bad, err);
    return -1;
}

void route_plot(srv_req *r, srv_resp *resp) {
    const char *file = r->params[1];
    size_t fl = strlen(file);
    char name[128];
    if (fl <= 4 || strcmp(file + fl - 4, ".png")) {
        srv_resp_problem(resp, 404, "plots are PNG files: /v1/jobs/{id}/plots/{signal}.png", "name",
                         "not a .png name");
        return;
    }
    snprintf(name, sizeof name, "%.*s", (int)(fl - 4), file);
    int sig = route_find_signal(resp, name);
    if (sig < 0) return;
    srv_plot_opts o;
    if (read_opts(r, resp, &o)) return;
    const srv_plot_kind_info *kind = &srv_plot_kinds[o.kind];
    char err[200];
    const char *cmp = srv_query(r, "compare");
    if (cmp && !*cmp) cmp = NULL;

    /* The two sides are large (a request each): on the heap, not the HTTP thread's stack. */
    side *sd = calloc(2, sizeof *sd);
    if (!sd) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    int nj = cmp ? 2 : 1;
    if (route_load_done(r, resp, r->params[0], 1, &sd[0].row)) goto out;
    if (cmp && route_load_done(r, resp, cmp, 1, &sd[1].row)) {
        /* Name the query parameter, not the path: it is the compare id that is wrong. */
        char d[200];
        int missing = resp->status == 404;
        if (resp->status != 404 && resp->status != 409) goto out;
        snprintf(d, sizeof d,
                 missing ? "no job with id '%.64s' to compare with"
                         : "job %.64s to compare with has no results yet",
                 cmp);
        srv_resp_problem(resp, missing ? 404 : 409, d, "compare",
                         missing ? "unknown job" : "no results yet");
        goto out;
    }

    char optkey[200], key[600];
    srv_plot_opts_key(&o, optkey, sizeof optkey);
    snprintf(key, sizeof key, "plot %s %s %s %s", sd[0].row.id, cmp ? sd[1].row.id : "-", name,
             optkey);
    resp->cache_control = "private, max-age=3600";
    unsigned char *png = NULL;
    size_t len = 0;
    if (render_cache_get(key, &png, &len)) {
        srv_resp_text(resp, 200, "image/png", (char *)png, len);
        goto out;
    }

    srv_plot_job pj[2];
    for (int i = 0; i < nj; i++)
        if (side_load(r, resp, sig, &o, &sd[i], &pj[i])) goto out;
    srv_plot plot;
    int built = srv_plot_build(&plot, &o, sig, pj, nj, err, sizeof err);
    if (built) {
        srv_plot_free(&plot);
        if (built == -2)
            srv_resp_problem(resp, 503, err, NULL, NULL);
        else
            srv_resp_problem(resp, kind->range_status, err, kind->range_opt, err);
        goto out;
    }
    render_status st = render_plot(&plot.spec, &png, &len, err, sizeof err);
    srv_plot_free(&plot);
    if (st == RENDER_EINVAL) { /* the options passed our checks but not the renderer's */
        char d[300];
        snprintf(d, sizeof d, "cannot draw this plot: %s", err);
        srv_resp_problem(resp, 422, d, kind->range_opt, err);
        goto out;
    }
    if (st != RENDER_OK) {
        char d[300];
        snprintf(d, sizeof d, "rendering failed: %s: %s", render_strerror(st), err);
        int busy = st == RENDER_ESHUTDOWN || st == RENDER_ENOMEM;
        srv_resp_problem(resp, busy ? 503 : 500, d, NULL, NULL);
        if (busy) resp->retry_after = 1;
        goto out;
    }
    render_cache_put(key, png, len); /* a copy; failure only means no caching */
    srv_resp_text(resp, 200, "image/png", (char *)png, len);
out:
    for (int i = 0; i < 2; i++)
        side_clear(&sd[i]);
    free(sd);
}
