/* render_bench: times render_plot() on a 20 000-sample time plot (sine + impulses) and a
 * 10 001-bin dB spectrum comparison with kinematic markers, at 1200x600: the first call
 * (cold: thread start, OSMesa context, font, shader compilation) and the median of warm calls.
 * With --out DIR it also writes the two PNGs there for a look.
 * Usage: render_bench [--out DIR] [--reps N] [--size W H] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "render.h"

static const double PI = 3.14159265358979323846;

static double now_ms(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec / 1e6;
}

static int cmp_d(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double render_once(const render_spec *s, const char *path) {
    unsigned char *png;
    size_t len;
    char err[256];
    double t0 = now_ms();
    render_status st = render_plot(s, &png, &len, err, sizeof err);
    double dt = now_ms() - t0;
    if (st != RENDER_OK) {
        fprintf(stderr, "render failed: %s: %s\n", render_strerror(st), err);
        exit(1);
    }
    if (path) {
        FILE *f = fopen(path, "wb");
        if (f) {
            fwrite(png, 1, len, f);
            fclose(f);
        }
    }
    render_free(png);
    return dt;
}

int main(int argc, char **argv) {
    const char *out = NULL;
    int reps = 20, width = 0, height = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--out") && i + 1 < argc)
            out = argv[++i];
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc)
            reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--size") && i + 2 < argc) {
            width = atoi(argv[++i]);
            height = atoi(argv[++i]);
        }
    }
    if (reps < 1) reps = 1;
    /* time plot: 1 s at 20 kHz, a 400 Hz mesh tone, a 13.3 Hz shaft swing, an impulse every
     * 0.075 s as local damage gives in y2_dot */
    enum { NT = 20000, NF = 10001 };
    double *t = malloc(NT * sizeof *t), *y = malloc(NT * sizeof *y);
    for (int i = 0; i < NT; i++) {
        t[i] = 0.5 + i / 20000.0;
        y[i] = 0.02 * sin(2 * PI * 400 * t[i]) + 0.01 * sin(2 * PI * 13.333 * t[i]);
        double ph = fmod(t[i], 0.075);
        if (ph < 0.002) y[i] += 0.12 * exp(-ph / 0.0004) * sin(2 * PI * 2500 * ph);
    }
    render_series ts = {t, y, NT, "local damage", RENDER_RED};
    render_spec time = {.title = "Gear 2 vertical velocity y2_dot (local damage)",
                        .kind = RENDER_KIND_TIME,
                        .y_title = "y2_dot [m/s]",
                        .series = &ts,
                        .nseries = 1,
                        .width = width,
                        .height = height};

    /* spectrum comparison: 0..5000 Hz at df = 0.5 Hz, lines at fm harmonics, sidebands */
    double *f = malloc(NF * sizeof *f), *ah = malloc(NF * sizeof *ah),
           *ad = malloc(NF * sizeof *ad);
    const double fp = 13.333, fm = 400, fe = 50;
    unsigned seed = 1;
    for (int i = 0; i < NF; i++) {
        f[i] = i * 0.5;
        seed = seed * 1103515245u + 12345u;
        double noise = 1e-9 * (1 + (seed >> 16) % 1000 / 500.0);
        ah[i] = ad[i] = noise;
    }
    for (int k = 1; k <= 12; k++) {
        int b = (int)lround(k * fm / 0.5);
        if (b < NF) {
            ah[b] += 1e-6 / k;
            ad[b] += 1.2e-6 / k;
        }
        for (int s = -5; s <= 5; s++) {
            if (s == 0) continue;
            int bs = (int)lround((k * fm + s * fp) / 0.5);
            if (bs > 0 && bs < NF) ad[bs] += (abs(s) % 2 ? 2e-7 : 5e-8) / k;
        }
    }
    ah[(int)lround(fe / 0.5)] += 3e-7;
    ad[(int)lround(fe / 0.5)] += 3e-7;
    render_series ss[2] = {{f, ah, NF, "healthy", RENDER_BLUE},
                           {f, ad, NF, "local damage", RENDER_RED}};
    render_marker mk[] = {
        {fm, "fm"},         {2 * fm, "2fm"},    {3 * fm, "3fm"},         {fe, "fe"},
        {fm + fp, "fm+fp"}, {fm - fp, "fm-fp"}, {fm + 3 * fp, "fm+3fp"}, {fm - 3 * fp, "fm-3fp"}};
    render_spec spec = {.title = "DTE spectrum: healthy vs local damage",
                        .kind = RENDER_KIND_SPECTRUM,
                        .y_title = "DTE amplitude [dB re 1 m]",
                        .scale = RENDER_SCALE_DB,
                        .series = ss,
                        .nseries = 2,
                        .has_x_range = 1,
                        .x_from = 0,
                        .x_to = 1400,
                        .markers = mk,
                        .nmarkers = sizeof mk / sizeof mk[0],
                        .width = width,
                        .height = height};

    char p1[512], p2[512];
    if (out) {
        snprintf(p1, sizeof p1, "%s/render_time.png", out);
        snprintf(p2, sizeof p2, "%s/render_spectrum.png", out);
    }
    /* 1: a fresh process, no render_init(): the first call starts the pool */
    double cold_t = render_once(&time, out ? p1 : NULL);
    double cold_s = render_once(&spec, out ? p2 : NULL);
    render_shutdown();
    /* 2: render_init() first (starts and warms every render thread), then the first calls */
    double t0 = now_ms();
    char err[256];
    if (render_init(NULL, err, sizeof err) != RENDER_OK) {
        fprintf(stderr, "render_init: %s\n", err);
        return 1;
    }
    double init_ms = now_ms() - t0;
    double first_t = render_once(&time, NULL);
    double first_s = render_once(&spec, NULL);
    double *wt = malloc((size_t)reps * sizeof *wt), *ws = malloc((size_t)reps * sizeof *ws);
    for (int i = 0; i < reps; i++) {
        wt[i] = render_once(&time, NULL);
        ws[i] = render_once(&spec, NULL);
    }
    qsort(wt, (size_t)reps, sizeof *wt, cmp_d);
    qsort(ws, (size_t)reps, sizeof *ws, cmp_d);
    /* 3: a cache hit */
    unsigned char *png;
    size_t len;
    render_plot(&spec, &png, &len, err, sizeof err);
    render_cache_put("bench", png, len);
    render_free(png);
    double tc = now_ms();
    for (int i = 0; i < 100; i++) {
        render_cache_get("bench", &png, &len);
        render_free(png);
    }
    double hit_ms = (now_ms() - tc) / 100;
    printf("1200x600. Fresh process, first call (starts threads, OSMesa, font, shader JIT):\n"
           "  time plot %d samples: %.1f ms; then spectrum %d bins x2 dB: %.1f ms\n",
           NT, cold_t, NF, cold_s);
    printf("render_init() (threads + warm-up, blocking): %.1f ms; first calls after it: "
           "time %.1f ms, spectrum %.1f ms\n",
           init_ms, first_t, first_s);
    printf("warm, uncached (median of %d / min): time %.1f / %.1f ms, spectrum %.1f / %.1f "
           "ms\n",
           reps, wt[reps / 2], wt[0], ws[reps / 2], ws[0]);
    printf("cache hit (render_cache_get, %zu-byte PNG): %.3f ms\n", len, hit_ms);
    render_shutdown();
    free(t);
    free(y);
    free(f);
    free(ah);
    free(ad);
    free(wt);
    free(ws);
    return 0;
}
