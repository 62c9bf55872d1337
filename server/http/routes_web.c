/* routes_web: GET / (the web page) and its assets, /app.js, /style.css and /favicon.svg.
 *
 * The files live in server/http/web/ and are embedded into the binary at build time
 * (server/http/embed_file.cmake), so the daemon serves them with no source tree and no network.
 * They hold no data: every number the page shows comes from the /v1 API, fetched by app.js
 * with the bearer token the user typed. So the page and its assets are public (http.c lets
 * srv_web_public() paths through the token check, like /healthz).
 *
 * Headers: Cache-Control: no-cache (the browser revalidates, so a new binary's page is seen at
 * once) and a Content-Security-Policy that allows scripts, styles and fetches from this origin
 * only, and images from this origin or blob: URLs (app.js fetches every plot with the token and
 * shows it through a blob: URL). No inline script or style anywhere in the page. */
#include "routes.h"
#include <stdlib.h>
#include <string.h>

extern const char srv_web_index_html[], srv_web_app_js[], srv_web_style_css[],
    srv_web_favicon_svg[];
extern const unsigned long srv_web_index_html_len, srv_web_app_js_len, srv_web_style_css_len,
    srv_web_favicon_svg_len;

static const char web_csp[] = "default-src 'self'; img-src 'self' blob:; object-src 'none'; "
                              "base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

typedef struct {
    const char *path, *content_type;
    const char *bytes;
    const unsigned long *len;
} web_file;

static const web_file web_files[] = {
    {"/", "text/html; charset=utf-8", srv_web_index_html, &srv_web_index_html_len},
    {"/app.js", "text/javascript; charset=utf-8", srv_web_app_js, &srv_web_app_js_len},
    {"/style.css", "text/css; charset=utf-8", srv_web_style_css, &srv_web_style_css_len},
    {"/favicon.svg", "image/svg+xml", srv_web_favicon_svg, &srv_web_favicon_svg_len},
};
enum { N_WEB_FILES = sizeof web_files / sizeof web_files[0] };

static const web_file *find(const char *url) {
    for (size_t i = 0; i < N_WEB_FILES; i++)
        if (!strcmp(url, web_files[i].path)) return &web_files[i];
    return NULL;
}

int srv_web_public(const char *url) {
    return find(url) != NULL;
}

static void serve(srv_resp *resp, const web_file *f) {
    size_t n = (size_t)*f->len;
    char *body = malloc(n + 1);
    if (!body) {
        srv_resp_problem(resp, 503, "out of memory", NULL, NULL);
        return;
    }
    memcpy(body, f->bytes, n + 1);
    srv_resp_text(resp, 200, f->content_type, body, n);
    resp->cache_control = "no-cache";
    resp->csp = web_csp;
}

void route_index(srv_req *r, srv_resp *resp) {
    (void)r;
    serve(resp, &web_files[0]);
}

void route_web_asset(srv_req *r, srv_resp *resp) {
    const web_file *f = find(r->path);
    if (!f) {
        srv_resp_problem(resp, 404, "no such resource", NULL, NULL);
        return;
    }
    serve(resp, f);
}
