/* render.c: the render thread pool and the public entry points.
 *
 * Threads: N render threads (render_config.threads; default min(cores, 4)), each owning an
 * OSMesa RGBA context, a framebuffer object, a frame buffer for the read-back, a PNG scratch
 * buffer and an rt_font (FreeType face + glyph cache). Nothing GL or FreeType is ever touched
 * by another thread.
 *
 * Sizes: Mesa 22's OSMesa keeps a drawable for every width x height a context was ever bound
 * to, in a process-wide list it never frees, and hands the same drawable to every context of
 * that size (so two threads drawing one size at once would share its pixels). So each context
 * is bound once, to a stub buffer of a size no other thread uses ((1 + thread index) x 1), and
 * plots are drawn into a framebuffer object: its colour renderbuffer only grows (to the
 * largest plot the thread has drawn, each side rounded up to 256, 512, 1024, 2048 or
 * RENDER_*_MAX) and each
 * plot uses its bottom-left w x h corner (viewport, scissored clear, glReadPixels of that
 * corner). The read-back frame grows the same way. Re-specifying the renderbuffer for every
 * new size would free and allocate tens of MB per request, which glibc's arenas do not give
 * back (RSS grew to ~1 GB over 1000 random sizes); grown-only buffers are allocated a few
 * times per thread. Bound per render thread: renderbuffer + frame <= 2 x 4000 x 3000 x 4 B
 * (96 MB), the PNG scratch the largest PNG seen; tests/server/test_http.c measures it.
 *
 * Errors: a plot that ends in a GL error (or any RENDER_EGL) makes its thread destroy its
 * context and build a new one before the next request, so no GL state outlives a failure.
 *
 * Queue: render_plot() validates the spec in the caller's thread, then appends a request (on
 * the caller's stack: the caller blocks until it is done, so the spec stays borrowed) to one
 * FIFO under G.mu. A free render thread takes the head, draws, encodes, stores the result in
 * the request and signals the request's own condition variable.
 *
 * Start and shutdown: the pool starts on the first render_plot() or render_init(). The font
 * file is read once into memory and shared read-only. render_shutdown() sets `stopping`; the
 * threads finish what is queued, destroy their contexts and exit; it joins them, frees the
 * font bytes and clears the PNG cache. Requests arriving while stopping get RENDER_ESHUTDOWN.
 */
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <math.h>
#include <png.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "render_internal.h"

#define DEFAULT_FONT "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"
#define MAX_THREADS 16

typedef struct req {
    const render_spec *spec;
    int w, h;
    unsigned char *png;
    size_t len;
    render_status st;
    char *err;
    size_t errlen;
    int done;
    pthread_cond_t cv;
    struct req *next;
} req;

typedef struct {
    pthread_t th;
    int index; /* 0..nw-1: the stub size */
    OSMesaContext ctx;
    unsigned char stub[4 * MAX_THREADS]; /* the context's own drawable, (1 + index) x 1 */
    GLuint fbo, rb;
    int rb_w, rb_h; /* the renderbuffer's current size; 0: none */
    rt_font *font;
    unsigned char *frame;
    size_t frame_cap;
    unsigned char *pngbuf;
    size_t pngbuf_cap;
    render_status init_st;
    char init_err[160];
} worker;

static struct {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    req *head, *tail;
    int running, stopping;
    pthread_cond_t ready_cv; /* a worker finished its setup */
    worker *w;
    int nw, nready;
    unsigned char *font_data;
    size_t font_len;
} G = {.mu = PTHREAD_MUTEX_INITIALIZER,
       .cv = PTHREAD_COND_INITIALIZER,
       .ready_cv = PTHREAD_COND_INITIALIZER};

const char *render_strerror(render_status st) {
    switch (st) {
    case RENDER_OK:
        return "ok";
    case RENDER_EINVAL:
        return "invalid plot specification";
    case RENDER_ENOMEM:
        return "out of memory";
    case RENDER_EGL:
        return "OpenGL (OSMesa) failure";
    case RENDER_EFONT:
        return "font could not be loaded";
    case RENDER_EPNG:
        return "PNG encoding failed";
    case RENDER_ESHUTDOWN:
        return "renderer is shutting down";
    }
    return "unknown render status";
}

void render_free(unsigned char *png) {
    free(png);
}

/* ---- per-thread work */

/* Creates the context, binds it to the thread's stub and makes the framebuffer object (no
 * storage yet). RENDER_OK or RENDER_EGL with a message in wk->init_err. */
static render_status gl_open(worker *wk) {
    /* One context creation at a time: the first one initialises Mesa's screen and LLVM's
     * global state, which ThreadSanitizer shows racing when two threads do it at once. */
    static pthread_mutex_t create_mu = PTHREAD_MUTEX_INITIALIZER;
    pthread_mutex_lock(&create_mu);
    wk->ctx = OSMesaCreateContextExt(OSMESA_RGBA, 0, 0, 0, NULL);
    pthread_mutex_unlock(&create_mu);
    if (!wk->ctx) {
        snprintf(wk->init_err, sizeof wk->init_err, "OSMesaCreateContextExt failed");
        return RENDER_EGL;
    }
    if (!OSMesaMakeCurrent(wk->ctx, wk->stub, GL_UNSIGNED_BYTE, 1 + wk->index, 1)) {
        snprintf(wk->init_err, sizeof wk->init_err, "OSMesaMakeCurrent failed");
        return RENDER_EGL;
    }
    glGenFramebuffers(1, &wk->fbo);
    glGenRenderbuffers(1, &wk->rb);
    glBindFramebuffer(GL_FRAMEBUFFER, wk->fbo);
    glBindRenderbuffer(GL_RENDERBUFFER, wk->rb);
    wk->rb_w = wk->rb_h = 0;
    if (glGetError() != GL_NO_ERROR || !wk->fbo || !wk->rb) {
        snprintf(wk->init_err, sizeof wk->init_err, "cannot make a framebuffer object");
        return RENDER_EGL;
    }
    return RENDER_OK;
}

static void gl_close(worker *wk) {
    if (!wk->ctx) return;
    if (wk->fbo) glDeleteFramebuffers(1, &wk->fbo);
    if (wk->rb) glDeleteRenderbuffers(1, &wk->rb);
    wk->fbo = wk->rb = 0;
    wk->rb_w = wk->rb_h = 0;
    OSMesaMakeCurrent(NULL, NULL, 0, 0, 0);
    OSMesaDestroyContext(wk->ctx);
    wk->ctx = NULL;
}

/* The next size step of a dimension: 256, 512, 1024, 2048, then max. Few steps mean few
 * large reallocations over a thread's life (each freed one may stay in glibc's arenas). */
static int round_up(int v, int max) {
    int r = 256;
    while (r < v && r < max)
        r *= 2;
    return r < max ? r : max;
}

/* Makes the renderbuffer at least w x h (grown only; its old storage is freed) and checks
 * the framebuffer is complete. */
static render_status gl_size(worker *wk, int w, int h, char *err, size_t errlen) {
    if (wk->rb_w >= w && wk->rb_h >= h) return RENDER_OK;
    int nw = round_up(w > wk->rb_w ? w : wk->rb_w, RENDER_WIDTH_MAX);
    int nh = round_up(h > wk->rb_h ? h : wk->rb_h, RENDER_HEIGHT_MAX);
    wk->rb_w = wk->rb_h = 0;
    for (int i = 0; i < 16 && glGetError() != GL_NO_ERROR; i++) {
    }
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, nw, nh);
    GLenum e = glGetError();
    if (e != GL_NO_ERROR) {
        rt_seterr(err, errlen, "no %dx%d renderbuffer (GL error 0x%x)", nw, nh, (unsigned)e);
        return e == GL_OUT_OF_MEMORY ? RENDER_ENOMEM : RENDER_EGL;
    }
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, wk->rb);
    glDrawBuffer(GL_COLOR_ATTACHMENT0);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE ||
        glGetError() != GL_NO_ERROR) {
        rt_seterr(err, errlen, "the %dx%d framebuffer is incomplete", nw, nh);
        return RENDER_EGL;
    }
    wk->rb_w = nw;
    wk->rb_h = nh;
    return RENDER_OK;
}

/* Room for a w x h frame (4 bytes a pixel) in wk->frame, grown like the renderbuffer. */
static int frame_room(worker *wk, int w, int h) {
    size_t need = (size_t)w * (size_t)h * 4;
    if (wk->frame_cap >= need) return 0;
    size_t cap = (size_t)round_up(w, RENDER_WIDTH_MAX) * (size_t)round_up(h, RENDER_HEIGHT_MAX) * 4;
    if (cap < wk->frame_cap) cap = wk->frame_cap;
    if (cap < need) cap = need;
    free(wk->frame);
    wk->frame = malloc(cap);
    wk->frame_cap = wk->frame ? cap : 0;
    return wk->frame ? 0 : -1;
}

static void worker_setup(worker *wk) {
    wk->font = rt_font_open(G.font_data, G.font_len, wk->init_err, sizeof wk->init_err);
    if (!wk->font) {
        wk->init_st = RENDER_EFONT;
        return;
    }
    if ((wk->init_st = gl_open(wk)) != RENDER_OK) return;
    /* Warm-up: llvmpipe compiles a shader variant per GL state on first use (~20-30 ms
     * each), so draw one small plot using every state a real plot uses (grid, dashed
     * markers, smooth lines, points, legend box) before taking requests. */
    static const double wx[4] = {0, 1, 2, 4}, wy[4] = {0, 1, NAN, 3};
    static const render_series ws = {wx, wy, 4, "w", {0, 70, 220}};
    static const render_marker wm = {1.5, "m"};
    static const render_spec spec = {
        .title = "w", .series = &ws, .nseries = 1, .markers = &wm, .nmarkers = 1};
    const int w = RENDER_WIDTH_MIN, h = RENDER_HEIGHT_MIN;
    if (frame_room(wk, w, h) || gl_size(wk, w, h, wk->init_err, sizeof wk->init_err) != RENDER_OK ||
        rp_draw(wk->font, &spec, w, h, wk->frame, wk->init_err, sizeof wk->init_err) != RENDER_OK) {
        wk->init_st = RENDER_EGL;
        if (!wk->init_err[0])
            snprintf(wk->init_err, sizeof wk->init_err, "OSMesa warm-up render failed");
    }
}

static void worker_teardown(worker *wk) {
    gl_close(wk);
    rt_font_close(wk->font);
    wk->font = NULL;
    free(wk->frame);
    free(wk->pngbuf);
    wk->frame = wk->pngbuf = NULL;
    wk->frame_cap = wk->pngbuf_cap = 0;
}

static render_status encode_png(worker *wk, int w, int h, req *r) {
    png_image img;
    memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    img.width = (png_uint_32)w;
    img.height = (png_uint_32)h;
    img.format = PNG_FORMAT_RGB;
    img.flags = PNG_IMAGE_FLAG_FAST; /* ~2x faster encode for ~25% more bytes */
    /* drop the (constant) alpha in place: RGBA rows become packed RGB rows, still bottom-up */
    size_t npx = (size_t)w * (size_t)h;
    unsigned char *fr = wk->frame;
    for (size_t i = 0; i < npx; i++) {
        fr[3 * i] = fr[4 * i];
        fr[3 * i + 1] = fr[4 * i + 1];
        fr[3 * i + 2] = fr[4 * i + 2];
    }
    /* The scratch grows to the largest PNG seen (plots compress to a few hundred kB), not
     * to the worst case of the frame size: a first try that does not fit says how much. */
    for (int attempt = 0; attempt < 3; attempt++) { /* none yet, too small, measured */
        png_alloc_size_t len = wk->pngbuf_cap;
        if (wk->pngbuf && png_image_write_to_memory(&img, wk->pngbuf, &len, 0, wk->frame,
                                                    -(png_int_32)(w * 3), NULL)) {
            r->png = malloc(len);
            if (!r->png) return RENDER_ENOMEM;
            memcpy(r->png, wk->pngbuf, len);
            r->len = len;
            return RENDER_OK;
        }
        if (wk->pngbuf && len <= wk->pngbuf_cap) { /* not for want of room */
            rt_seterr(r->err, r->errlen, "libpng: %s", img.message);
            png_image_free(&img);
            return RENDER_EPNG;
        }
        png_image_free(&img);
        size_t cap = wk->pngbuf ? (size_t)len + (size_t)len / 8 : 1u << 20;
        free(wk->pngbuf);
        wk->pngbuf = malloc(cap);
        wk->pngbuf_cap = wk->pngbuf ? cap : 0;
        if (!wk->pngbuf) return RENDER_ENOMEM;
    }
    rt_seterr(r->err, r->errlen, "libpng: the PNG did not fit its measured size");
    return RENDER_EPNG;
}

static render_status do_render(worker *wk, req *r) {
    if (wk->init_st != RENDER_OK) {
        rt_seterr(r->err, r->errlen, "%s", wk->init_err);
        return wk->init_st;
    }
    if (!wk->ctx) { /* the last plot failed in GL: a new context first */
        if (gl_open(wk) != RENDER_OK) {
            rt_seterr(r->err, r->errlen, "%s", wk->init_err);
            gl_close(wk);
            return RENDER_EGL;
        }
    }
    if (frame_room(wk, r->w, r->h)) {
        rt_seterr(r->err, r->errlen, "out of memory for a %dx%d frame", r->w, r->h);
        return RENDER_ENOMEM;
    }
    render_status st = gl_size(wk, r->w, r->h, r->err, r->errlen);
    if (st == RENDER_OK) st = rp_draw(wk->font, r->spec, r->w, r->h, wk->frame, r->err, r->errlen);
    if (st == RENDER_OK) st = encode_png(wk, r->w, r->h, r);
    if (st == RENDER_ENOMEM && r->err && r->errlen && !r->err[0])
        rt_seterr(r->err, r->errlen, "out of memory");
    if (st == RENDER_EGL) gl_close(wk); /* rebuilt on the next request */
    return st;
}

static void *worker_main(void *arg) {
    worker *wk = arg;
    worker_setup(wk);
    pthread_mutex_lock(&G.mu);
    G.nready++;
    pthread_cond_broadcast(&G.ready_cv);
    for (;;) {
        while (!G.head && !G.stopping)
            pthread_cond_wait(&G.cv, &G.mu);
        req *r = G.head;
        if (!r) break; /* stopping and nothing left */
        G.head = r->next;
        if (!G.head) G.tail = NULL;
        pthread_mutex_unlock(&G.mu);
        render_status st = do_render(wk, r);
        pthread_mutex_lock(&G.mu);
        r->st = st;
        r->done = 1;
        pthread_cond_signal(&r->cv);
    }
    pthread_mutex_unlock(&G.mu);
    worker_teardown(wk);
    return NULL;
}

static void stop_pool(void);

/* ---- start / stop (G.mu held) */
static render_status start_locked(const render_config *cfg, char *err, size_t errlen) {
    const char *path = cfg && cfg->font_path ? cfg->font_path : DEFAULT_FONT;
    int n = cfg && cfg->threads > 0 ? cfg->threads : 0;
    if (n == 0) {
        long c = sysconf(_SC_NPROCESSORS_ONLN);
        n = c < 1 ? 1 : c > 4 ? 4 : (int)c;
    }
    if (n > MAX_THREADS) n = MAX_THREADS;
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        rt_seterr(err, errlen, "cannot open font %s", path);
        return RENDER_EFONT;
    }
    unsigned char *data = NULL;
    size_t len = 0, cap = 0;
    for (;;) {
        if (len == cap) {
            size_t nc = cap ? 2 * cap : 1u << 20;
            unsigned char *nd = realloc(data, nc);
            if (!nd) {
                free(data);
                fclose(fp);
                rt_seterr(err, errlen, "out of memory reading the font");
                return RENDER_ENOMEM;
            }
            data = nd;
            cap = nc;
        }
        size_t got = fread(data + len, 1, cap - len, fp);
        len += got;
        if (got == 0) break;
    }
    int rerr = ferror(fp);
    fclose(fp);
    if (rerr || len == 0) {
        free(data);
        rt_seterr(err, errlen, "cannot read font %s", path);
        return RENDER_EFONT;
    }
    G.w = calloc((size_t)n, sizeof *G.w);
    if (!G.w) {
        free(data);
        rt_seterr(err, errlen, "out of memory");
        return RENDER_ENOMEM;
    }
    G.font_data = data;
    G.font_len = len;
    G.stopping = 0;
    G.nw = 0;
    G.nready = 0;
    for (int i = 0; i < n; i++) {
        G.w[i].index = i;
        if (pthread_create(&G.w[i].th, NULL, worker_main, &G.w[i]) != 0) break;
        G.nw++;
    }
    if (G.nw == 0) {
        free(G.w);
        G.w = NULL;
        free(G.font_data);
        G.font_data = NULL;
        rt_seterr(err, errlen, "cannot start a render thread");
        return RENDER_ENOMEM;
    }
    G.running = 1;
    return RENDER_OK;
}

render_status render_init(const render_config *cfg, char *err, size_t errlen) {
    pthread_mutex_lock(&G.mu);
    render_status st;
    if (G.running || G.stopping) {
        rt_seterr(err, errlen, "renderer already started");
        st = RENDER_EINVAL;
    } else {
        st = start_locked(cfg, err, errlen);
    }
    if (st == RENDER_OK) {
        /* wait for the contexts and the warm-up so failures show here, not on a request */
        while (G.nready < G.nw)
            pthread_cond_wait(&G.ready_cv, &G.mu);
        int ok = 0;
        for (int i = 0; i < G.nw; i++)
            if (G.w[i].init_st == RENDER_OK) ok = 1;
        if (!ok) {
            st = G.w[0].init_st;
            rt_seterr(err, errlen, "%s", G.w[0].init_err);
        }
    }
    int started = st != RENDER_OK && G.running;
    pthread_mutex_unlock(&G.mu);
    if (started) stop_pool();
    return st;
}

/* Stops and joins the render threads and frees the font; the cache is left alone. */
static void stop_pool(void) {
    pthread_mutex_lock(&G.mu);
    if (!G.running || G.stopping) {
        pthread_mutex_unlock(&G.mu);
        return;
    }
    G.stopping = 1;
    pthread_cond_broadcast(&G.cv);
    worker *w = G.w;
    int nw = G.nw;
    pthread_mutex_unlock(&G.mu);
    for (int i = 0; i < nw; i++)
        pthread_join(w[i].th, NULL);
    pthread_mutex_lock(&G.mu);
    free(G.w);
    G.w = NULL;
    G.nw = G.nready = 0;
    free(G.font_data);
    G.font_data = NULL;
    G.font_len = 0;
    G.running = 0;
    G.stopping = 0;
    pthread_mutex_unlock(&G.mu);
}

void render_shutdown(void) {
    stop_pool();
    rc_cache_free_all();
}

/* ---- validation */
/* A range is drawable when both ends and its span are finite and it is increasing. */
static int bad_range(double a, double b) {
    return !isfinite(a) || !isfinite(b) || !(a < b) || !isfinite(b - a);
}

static render_status validate(const render_spec *s, int *w, int *h, char *err, size_t errlen) {
    *w = s->width ? s->width : RENDER_DEFAULT_WIDTH;
    *h = s->height ? s->height : RENDER_DEFAULT_HEIGHT;
    if (*w < RENDER_WIDTH_MIN || *w > RENDER_WIDTH_MAX) {
        rt_seterr(err, errlen, "width %d outside %d..%d", *w, RENDER_WIDTH_MIN, RENDER_WIDTH_MAX);
        return RENDER_EINVAL;
    }
    if (*h < RENDER_HEIGHT_MIN || *h > RENDER_HEIGHT_MAX) {
        rt_seterr(err, errlen, "height %d outside %d..%d", *h, RENDER_HEIGHT_MIN,
                  RENDER_HEIGHT_MAX);
        return RENDER_EINVAL;
    }
    if (s->kind != RENDER_KIND_TIME && s->kind != RENDER_KIND_SPECTRUM) {
        rt_seterr(err, errlen, "unknown plot kind %d", (int)s->kind);
        return RENDER_EINVAL;
    }
    if (s->scale != RENDER_SCALE_LINEAR && s->scale != RENDER_SCALE_DB) {
        rt_seterr(err, errlen, "unknown scale %d", (int)s->scale);
        return RENDER_EINVAL;
    }
    if (s->nseries > RENDER_MAX_SERIES || (s->nseries && !s->series)) {
        rt_seterr(err, errlen, "%zu series (at most %d, and series must not be NULL)", s->nseries,
                  RENDER_MAX_SERIES);
        return RENDER_EINVAL;
    }
    for (size_t i = 0; i < s->nseries; i++)
        if (s->series[i].n && (!s->series[i].x || !s->series[i].y)) {
            rt_seterr(err, errlen, "series %zu: x or y is NULL", i);
            return RENDER_EINVAL;
        }
    if (s->has_x_range && bad_range(s->x_from, s->x_to)) {
        rt_seterr(err, errlen, "x range %g..%g is not finite and increasing (span included)",
                  s->x_from, s->x_to);
        return RENDER_EINVAL;
    }
    if (s->has_y_range && bad_range(s->y_min, s->y_max)) {
        rt_seterr(err, errlen, "y range %g..%g is not finite and increasing (span included)",
                  s->y_min, s->y_max);
        return RENDER_EINVAL;
    }
    if (s->nmarkers > RENDER_MAX_MARKERS || (s->nmarkers && !s->markers)) {
        rt_seterr(err, errlen, "%zu markers (at most %d, and markers must not be NULL)",
                  s->nmarkers, RENDER_MAX_MARKERS);
        return RENDER_EINVAL;
    }
    if (!(s->db_range >= 0) || !isfinite(s->db_range)) {
        rt_seterr(err, errlen, "db_range %g must be >= 0", s->db_range);
        return RENDER_EINVAL;
    }
    return RENDER_OK;
}

render_status render_plot(const render_spec *spec, unsigned char **png, size_t *len, char *err,
                          size_t errlen) {
    if (err && errlen) err[0] = 0;
    if (png) *png = NULL;
    if (len) *len = 0;
    if (!spec || !png || !len) {
        rt_seterr(err, errlen, "spec, png and len must not be NULL");
        return RENDER_EINVAL;
    }
    req r;
    memset(&r, 0, sizeof r);
    render_status st = validate(spec, &r.w, &r.h, err, errlen);
    if (st != RENDER_OK) return st;
    r.spec = spec;
    r.err = err;
    r.errlen = errlen;
    pthread_cond_init(&r.cv, NULL);

    pthread_mutex_lock(&G.mu);
    if (G.stopping) {
        st = RENDER_ESHUTDOWN;
        rt_seterr(err, errlen, "renderer is shutting down");
    } else if (!G.running) {
        st = start_locked(NULL, err, errlen);
    }
    if (st == RENDER_OK) {
        if (G.tail)
            G.tail->next = &r;
        else
            G.head = &r;
        G.tail = &r;
        pthread_cond_signal(&G.cv);
        while (!r.done)
            pthread_cond_wait(&r.cv, &G.mu);
        st = r.st;
    }
    pthread_mutex_unlock(&G.mu);
    pthread_cond_destroy(&r.cv);
    if (st == RENDER_OK) {
        *png = r.png;
        *len = r.len;
    } else {
        free(r.png);
        if (err && errlen && !err[0]) rt_seterr(err, errlen, "%s", render_strerror(st));
    }
    return st;
}
