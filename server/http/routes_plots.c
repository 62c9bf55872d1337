/* routes_plots: GET /v1/jobs/{id}/plots/{name}.png, a PNG of one signal of a succeeded job
 * (kind time: the record; kind spectrum: the stored Hann spectrum), optionally against the
 * same signal of another job (compare={id}).
 *
 * Order: options and ids are checked first (400/404/409 before any blob is read); then the
 * PNG cache is asked under a key made of both ids, the signal and the canonical options.
 * Results of a succeeded job never change and a deleted job fails the row lookup before the
 * cache is asked, so cached bytes are never stale. On a miss the float32 blobs are read,
 * plots.c builds the spec (the same builder `drivetrain plot` uses) and render/ draws it on
 * its own threads; the HTTP thread only waits. */
#include "api.h"
#include "plots.h"
#include "plots_diag.h"
#include "routes.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* One job's inputs for the plot builder, read from the store; freed by side_clear. */
typedef struct {
    srv_job_row row;
    api_request req;
    float *data;
} side;

static void side_clear(side *sd) {
    free(sd->data);
    srv_job_row_clear(&sd->row);
}

/* Reads the blob a plot of kind needs and the request's parameters. 0 or -1 (500 in resp). */
static int side_load(srv_req *r, srv_resp *resp, int sig, render_kind kind, side *sd,
                     srv_plot_job *pj) {
    size_t n = (size_t)sd->row.n_samples, got = 0;
    int spectrum = kind == RENDER_KIND_SPECTRUM;
    api_errors *errs = malloc(sizeof *errs);
    int ok = errs && api_request_parse(sd->row.request, sd->row.request_len, &sd->req, errs) == 0;
    free(errs);
    if (ok && spectrum)
        ok = (sd->data = route_spectrum_load(r->ctx->store, sd->row.seq, sig, n,
                                             DT_WIN_HANN)) != NULL;
    else if (ok)
        ok = srv_store_blob(r->ctx->store, sd->row.seq, sig, SRV_KIND_SIGNAL, &sd->data, &got) ==
                 SRV_OK &&
             got == n;
    if (!ok) {
        srv_resp_problem(resp, 500, "stored results of the job are missing or damaged", NULL,
                         NULL);
        return -1;
    }
    srv_plot_job_set(pj, sd->row.id, &sd->req, n, sd->row.t0, sd->row.fs, kind, sd->data);
    return 0;
}

void route_plot(srv_req *r, srv_resp *resp) {
    const char *file = r->params[1];
    size_t fl = strlen(file);
    char name[128];
    if (fl <= 4 || strcmp(file + fl - 4, ".png")) {
        srv_resp_problem(resp, 404, "plots are PNG files: /v1/jobs/{id}/plots/{signal}.png",
                         "name", "not a .png name");
        return;
    }
    snprintf(name, sizeof name, "%.*s", (int)(fl - 4), file);
    int sig = route_find_signal(resp, name);
    if (sig < 0) return;
    const char *kind = srv_query(r, "kind");
    if (kind && srv_dplot_kind_parse(kind) >= 0) {
        route_plot_diag(r, resp, sig, name); /* tsa, envelope, order (routes_diag.c) */
        return;
    }

    srv_plot_opts o;
    srv_plot_opts_default(&o);
    char err[200];
    for (const char *const *opt = srv_plot_opt_names; *opt; opt++) {
        const char *v = srv_query(r, *opt);
        if (v && srv_plot_opt_set(&o, *opt, v, err, sizeof err)) {
            srv_resp_problem(resp, 400, err, *opt, err);
            return;
        }
    }
    const char *bad = NULL;
    if (srv_plot_opts_check(&o, &bad, err, sizeof err)) {
        srv_resp_problem(resp, 400, err, bad, err);
        return;
    }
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
        snprintf(d, sizeof d, missing ? "no job with id '%.64s' to compare with"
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
        if (side_load(r, resp, sig, o.kind, &sd[i], &pj[i])) goto out;
    srv_plot plot;
    int built = srv_plot_build(&plot, &o, sig, pj, nj, err, sizeof err);
    if (built) {
        srv_plot_free(&plot);
        if (built == -2) srv_resp_problem(resp, 503, err, NULL, NULL);
        else srv_resp_problem(resp, 422, err, o.kind == RENDER_KIND_TIME ? "from" : "fmin", err);
        goto out;
    }
    render_status st = render_plot(&plot.spec, &png, &len, err, sizeof err);
    srv_plot_free(&plot);
    if (st == RENDER_EINVAL) { /* the options passed our checks but not the renderer's */
        char d[300];
        snprintf(d, sizeof d, "cannot draw this plot: %s", err);
        srv_resp_problem(resp, 422, d, o.kind == RENDER_KIND_TIME ? "from" : "fmin", err);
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
    for (int i = 0; i < 2; i++) side_clear(&sd[i]);
    free(sd);
}
