/* test_render: renders plots, decodes the PNGs with libpng and checks what is on them.
 *
 * The plot geometry is found from the image itself (the dark frame around the plot area), and
 * the tests fix the x and y ranges, so where a curve must be follows from the data alone:
 * x_from..x_to spans the frame's inner width, y_min..y_max its inner height. Nothing is
 * compared with an earlier output of the renderer, except that concurrent renders must give
 * the bytes of the same render done serially.
 */
#include <math.h>
#include <png.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "render.h"
#include "render_internal.h"
#include "test.h"

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#define LEAK_CHECK_NOW() __lsan_do_leak_check()
#else
#define LEAK_CHECK_NOW() ((void)0)
#endif

static const double PI = 3.14159265358979323846;

typedef struct {
    int w, h;
    unsigned char *rgb; /* top-down */
    int fl, fr, ft, fb; /* frame: left/right columns, top/bottom rows (-1 if not found) */
} image;

static int is_dark(const unsigned char *p) {
    return p[0] < 100 && p[1] < 100 && p[2] < 100;
}
static int is_blue(const unsigned char *p) {
    return p[2] > 150 && p[0] < 120 && p[2] > p[0] + 60;
}
static int is_red(const unsigned char *p) {
    return p[0] > 150 && p[1] < 120 && p[2] < 120 && p[0] > p[2] + 60;
}
static const unsigned char *px(const image *im, int x, int y) {
    return im->rgb + ((size_t)y * (size_t)im->w + (size_t)x) * 3;
}

static void find_frame(image *im) {
    im->fl = im->fr = im->ft = im->fb = -1;
    for (int y = 0; y < im->h; y++) {
        int n = 0;
        for (int x = 0; x < im->w; x++)
            n += is_dark(px(im, x, y));
        if (n > im->w / 2) {
            if (im->ft < 0) im->ft = y;
            im->fb = y;
        }
    }
    for (int x = 0; x < im->w; x++) {
        int n = 0;
        for (int y = 0; y < im->h; y++)
            n += is_dark(px(im, x, y));
        if (n > im->h / 2) {
            if (im->fl < 0) im->fl = x;
            im->fr = x;
        }
    }
}

static int decode(const unsigned char *png, size_t len, image *im) {
    png_image pi;
    memset(&pi, 0, sizeof pi);
    pi.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_memory(&pi, png, len)) return 0;
    pi.format = PNG_FORMAT_RGB;
    im->w = (int)pi.width;
    im->h = (int)pi.height;
    im->rgb = malloc(PNG_IMAGE_SIZE(pi));
    if (!im->rgb || !png_image_finish_read(&pi, NULL, im->rgb, 0, NULL)) {
        png_image_free(&pi);
        free(im->rgb);
        im->rgb = NULL;
        return 0;
    }
    find_frame(im);
    return 1;
}

/* Renders and decodes; returns 1 on success. */
static int render_image(const render_spec *s, image *im) {
    unsigned char *png = NULL;
    size_t len = 0;
    char err[256];
    memset(im, 0, sizeof *im);
    render_status st = render_plot(s, &png, &len, err, sizeof err);
    CHECK_MSG(st == RENDER_OK, "render_plot: %s: %s", render_strerror(st), err);
    if (st != RENDER_OK) return 0;
    CHECK(len > 8 && memcmp(png, "\x89PNG\r\n\x1a\n", 8) == 0);
    int ok = decode(png, len, im);
    CHECK_MSG(ok, "PNG does not decode");
    const char *dir = getenv("RENDER_TEST_OUT");
    if (dir) {
        static int seq;
        char path[512];
        snprintf(path, sizeof path, "%s/%02d-%s.png", dir, seq++, s->title ? s->title : "untitled");
        FILE *f = fopen(path, "wb");
        if (f) {
            fwrite(png, 1, len, f);
            fclose(f);
        }
    }
    render_free(png);
    return ok;
}

/* Pixel column of x and row of y inside the frame, for fixed ranges. */
static int col_of(const image *im, double x, double x0, double x1) {
    return (int)lround(im->fl + 1 + (x - x0) / (x1 - x0) * (im->fr - im->fl - 1));
}
static int row_of(const image *im, double y, double y0, double y1) {
    return (int)lround(im->fb - (y - y0) / (y1 - y0) * (im->fb - im->ft - 1));
}

/* Does column x hold a pixel of the class within tol rows of y? */
static int near(const image *im, int x, int y, int tol, int (*cls)(const unsigned char *)) {
    for (int dy = -tol; dy <= tol; dy++)
        for (int dx = -1; dx <= 1; dx++) {
            int xx = x + dx, yy = y + dy;
            if (xx >= 0 && yy >= 0 && xx < im->w && yy < im->h && cls(px(im, xx, yy))) return 1;
        }
    return 0;
}

static int count_in(const image *im, int x0, int y0, int x1, int y1,
                    int (*cls)(const unsigned char *)) {
    int n = 0;
    for (int y = y0 < 0 ? 0 : y0; y <= y1 && y < im->h; y++)
        for (int x = x0 < 0 ? 0 : x0; x <= x1 && x < im->w; x++)
            n += cls(px(im, x, y));
    return n;
}

/* ---- tests */
enum { NS = 2000 };
static double gx[NS], gsin[NS], gcos[NS];

static void fill_data(void) {
    for (int i = 0; i < NS; i++) {
        gx[i] = (double)i / (NS - 1);
        gsin[i] = sin(2 * PI * 2 * gx[i]);
        gcos[i] = cos(2 * PI * 2 * gx[i]);
    }
}

static void test_size_and_default(void) {
    render_series s = {gx, gsin, NS, NULL, RENDER_BLUE};
    render_spec spec = {.series = &s, .nseries = 1};
    image im;
    if (render_image(&spec, &im)) {
        CHECK_EQ_INT(im.w, 1200);
        CHECK_EQ_INT(im.h, 600);
        CHECK(im.fl > 0 && im.fr > im.fl + 800 && im.ft > 0 && im.fb > im.ft + 300);
    }
    free(im.rgb);
    spec.width = 640;
    spec.height = 300;
    if (render_image(&spec, &im)) {
        CHECK_EQ_INT(im.w, 640);
        CHECK_EQ_INT(im.h, 300);
        CHECK(im.fl > 0 && im.fr > im.fl && im.ft >= 0 && im.fb > im.ft);
    }
    free(im.rgb);
}

/* One series on the fixed ranges x 0..1, y -1.5..1.5 (col_of and row_of apply). */
static render_spec unit_spec(const render_series *s) {
    return (render_spec){.series = s,
                         .nseries = 1,
                         .has_x_range = 1,
                         .x_from = 0,
                         .x_to = 1,
                         .has_y_range = 1,
                         .y_min = -1.5,
                         .y_max = 1.5};
}

/* A sine: blue pixels where the data says, none far from it in the same column. */
static void test_sine_position(void) {
    render_series s = {gx, gsin, NS, NULL, RENDER_BLUE};
    render_spec spec = unit_spec(&s);
    spec.title = "sine";
    image im;
    if (!render_image(&spec, &im)) return;
    CHECK(im.fl >= 0 && im.ft >= 0);
    const double xs[] = {0.125, 0.375, 0.5, 0.6, 0.8, 0.95};
    for (size_t k = 0; k < sizeof xs / sizeof xs[0]; k++) {
        int c = col_of(&im, xs[k], 0, 1);
        int r = row_of(&im, sin(2 * PI * 2 * xs[k]), -1.5, 1.5);
        CHECK_MSG(near(&im, c, r, 3, is_blue), "x=%g: no blue near column %d row %d", xs[k], c, r);
        /* nothing blue in this column farther than 15 px (the slope is at most ~10 px/col) */
        int far = count_in(&im, c, im.ft + 1, c, r - 25, is_blue) +
                  count_in(&im, c, r + 25, c, im.fb - 1, is_blue);
        CHECK_MSG(far == 0, "x=%g: %d blue pixels far from the curve", xs[k], far);
    }
    /* no red anywhere */
    CHECK_EQ_INT(count_in(&im, 0, 0, im.w - 1, im.h - 1, is_red), 0);
    free(im.rgb);
}

/* A comparison: blue sine and red cosine, each where its data says. */
static void test_comparison(void) {
    render_series s[2] = {{gx, gsin, NS, "healthy", RENDER_BLUE},
                          {gx, gcos, NS, "local damage", RENDER_RED}};
    render_spec spec = unit_spec(s);
    spec.nseries = 2;
    spec.title = "comparison";
    image im;
    if (!render_image(&spec, &im)) return;
    /* x = 0.0625: sin = cos (crossing); pick points where they are well apart */
    const double xs[] = {0.2, 0.3, 0.45, 0.55, 0.7};
    for (size_t k = 0; k < sizeof xs / sizeof xs[0]; k++) {
        int c = col_of(&im, xs[k], 0, 1);
        int rb = row_of(&im, sin(2 * PI * 2 * xs[k]), -1.5, 1.5);
        int rr = row_of(&im, cos(2 * PI * 2 * xs[k]), -1.5, 1.5);
        CHECK_MSG(near(&im, c, rb, 3, is_blue), "x=%g: blue missing at row %d", xs[k], rb);
        CHECK_MSG(near(&im, c, rr, 3, is_red), "x=%g: red missing at row %d", xs[k], rr);
    }
    CHECK(count_in(&im, 0, 0, im.w - 1, im.h - 1, is_blue) > 1000);
    CHECK(count_in(&im, 0, 0, im.w - 1, im.h - 1, is_red) > 1000);
    free(im.rgb);
}

/* Text: dark pixels where the title, tick labels and axis titles go; none in empty space. */
static void test_text_regions(void) {
    double fy[NS];
    for (int i = 0; i < NS; i++)
        fy[i] = 0.75;
    render_series s = {gx, fy, NS, NULL, RENDER_BLUE};
    render_spec spec = {.title = "Title text",
                        .x_title = "Time [s]",
                        .y_title = "Velocity [m/s]",
                        .series = &s,
                        .nseries = 1,
                        .has_x_range = 1,
                        .x_from = 0,
                        .x_to = 1,
                        .has_y_range = 1,
                        .y_min = 0,
                        .y_max = 1};
    image im;
    if (!render_image(&spec, &im)) return;
    int mid = (im.fl + im.fr) / 2;
    /* title: above the frame, around the centre */
    CHECK_MSG(count_in(&im, mid - 200, 0, mid + 200, im.ft - 2, is_dark) > 50, "no title");
    /* x tick labels + x title: below the frame */
    int below_ticks = count_in(&im, im.fl, im.fb + 2, im.fr, im.fb + 25, is_dark);
    CHECK_MSG(below_ticks > 100, "no x tick labels (%d)", below_ticks);
    CHECK_MSG(count_in(&im, mid - 100, im.h - 30, mid + 100, im.h - 1, is_dark) > 50,
              "no x axis title");
    /* y tick labels: left of the frame; y title: near the left edge, mid height */
    CHECK_MSG(count_in(&im, im.fl - 45, im.ft, im.fl - 2, im.fb, is_dark) > 100,
              "no y tick labels");
    CHECK_MSG(count_in(&im, 0, (im.ft + im.fb) / 2 - 60, 25, (im.ft + im.fb) / 2 + 60, is_dark) >
                  50,
              "no y axis title");
    /* empty: the plot's lower half (the curve is at 0.75) and the right margin */
    CHECK_EQ_INT(count_in(&im, im.fl + 2, row_of(&im, 0.5, 0, 1), im.fr - 2, im.fb - 2, is_dark),
                 0);
    CHECK_EQ_INT(count_in(&im, im.fl + 2, row_of(&im, 0.5, 0, 1), im.fr - 2, im.fb - 2, is_blue),
                 0);
    CHECK_EQ_INT(count_in(&im, im.fr + 2, 0, im.w - 1, im.fb, is_dark), 0);
    /* the flat curve itself */
    CHECK(near(&im, col_of(&im, 0.3, 0, 1), row_of(&im, 0.75, 0, 1), 2, is_blue));
    free(im.rgb);
}

/* Degenerate data renders without crashing and shows what there is. */
static void test_degenerate(void) {
    image im;
    /* flat signal with automatic range: a horizontal line across the middle */
    double fy[100], fx[100];
    for (int i = 0; i < 100; i++) {
        fx[i] = i * 0.01;
        fy[i] = 3.0;
    }
    render_series flat = {fx, fy, 100, "flat", RENDER_BLUE};
    render_spec spec = {.title = "flat", .series = &flat, .nseries = 1};
    if (render_image(&spec, &im)) {
        int c = (im.fl + im.fr) / 2, r = (im.ft + im.fb) / 2;
        CHECK_MSG(near(&im, c, r, 3, is_blue), "flat line not in the middle");
        free(im.rgb);
    }
    /* zero flat */
    for (int i = 0; i < 100; i++)
        fy[i] = 0.0;
    if (render_image(&spec, &im)) {
        CHECK(near(&im, (im.fl + im.fr) / 2, (im.ft + im.fb) / 2, 3, is_blue));
        free(im.rgb);
    }
    /* one sample: drawn as a dot in the middle */
    double one_x = 0.5, one_y = 2.0;
    render_series one = {&one_x, &one_y, 1, "one", RENDER_RED};
    spec = (render_spec){.title = "one sample", .series = &one, .nseries = 1};
    if (render_image(&spec, &im)) {
        CHECK_MSG(near(&im, (im.fl + im.fr) / 2, (im.ft + im.fb) / 2, 3, is_red),
                  "one-sample dot missing");
        free(im.rgb);
    }
    /* zero samples, and no series at all */
    render_series none = {NULL, NULL, 0, NULL, RENDER_RED};
    spec = (render_spec){.title = "zero samples", .series = &none, .nseries = 1};
    if (render_image(&spec, &im)) {
        CHECK(im.fl > 0);
        CHECK_EQ_INT(count_in(&im, 0, 0, im.w - 1, im.h - 1, is_red), 0);
        free(im.rgb);
    }
    spec = (render_spec){0};
    if (render_image(&spec, &im)) free(im.rgb);
    /* NaN and inf values break the line but the rest is drawn */
    double ny[NS];
    for (int i = 0; i < NS; i++)
        ny[i] = i % 10 == 3 ? NAN : i % 97 == 5 ? INFINITY : gsin[i];
    render_series nan = {gx, ny, NS, "nan", RENDER_BLUE};
    spec = (render_spec){.title = "nan",
                         .series = &nan,
                         .nseries = 1,
                         .has_y_range = 1,
                         .y_min = -1.5,
                         .y_max = 1.5,
                         .has_x_range = 1,
                         .x_from = 0,
                         .x_to = 1};
    if (render_image(&spec, &im)) {
        CHECK(near(&im, col_of(&im, 0.125, 0, 1), row_of(&im, 1.0, -1.5, 1.5), 3, is_blue));
        free(im.rgb);
    }
    for (int i = 0; i < NS; i++)
        ny[i] = NAN;
    nan.label = NULL;
    spec.has_y_range = spec.has_x_range = 0;
    if (render_image(&spec, &im)) {
        CHECK_EQ_INT(count_in(&im, im.fl + 1, im.ft + 1, im.fr - 1, im.fb - 1, is_blue), 0);
        free(im.rgb);
    }
    /* dB with zeros: converted, zeros go to the floor, the rest where 20 log10 puts it */
    double dy[NS];
    for (int i = 0; i < NS; i++)
        dy[i] = i % 2 ? 0.0 : 0.1;
    render_series db = {gx, dy, NS, "db", RENDER_BLUE};
    spec =
        (render_spec){.title = "db zeros", .series = &db, .nseries = 1, .scale = RENDER_SCALE_DB};
    if (render_image(&spec, &im)) {
        CHECK(count_in(&im, im.fl, im.ft, im.fr, im.fb, is_blue) > 100);
        free(im.rgb);
    }
    for (int i = 0; i < NS; i++)
        dy[i] = 0.0; /* all zeros: nothing finite in dB */
    if (render_image(&spec, &im)) free(im.rgb);
}

/* The dB conversion puts 0.1 at -20 dB and 1e-3 at -60 dB. */
static void test_db_position(void) {
    double y1[NS], y2[NS];
    for (int i = 0; i < NS; i++) {
        y1[i] = 0.1;
        y2[i] = 1e-3;
    }
    render_series s[2] = {{gx, y1, NS, NULL, RENDER_BLUE}, {gx, y2, NS, NULL, RENDER_RED}};
    render_spec spec = {.title = "db position",
                        .kind = RENDER_KIND_SPECTRUM,
                        .scale = RENDER_SCALE_DB,
                        .series = s,
                        .nseries = 2,
                        .has_y_range = 1,
                        .y_min = -80,
                        .y_max = 0};
    image im;
    if (!render_image(&spec, &im)) return;
    int c = (im.fl + im.fr) / 2;
    CHECK(near(&im, c, row_of(&im, -20, -80, 0), 2, is_blue));
    CHECK(near(&im, c, row_of(&im, -60, -80, 0), 2, is_red));
    free(im.rgb);
    /* y given in dB already */
    spec.y_is_db = 1;
    for (int i = 0; i < NS; i++)
        y1[i] = -40;
    spec.nseries = 1;
    if (render_image(&spec, &im)) {
        CHECK(near(&im, (im.fl + im.fr) / 2, row_of(&im, -40, -80, 0), 2, is_blue));
        free(im.rgb);
    }
}

/* 30 000 samples, one-sample impulses: min/max decimation keeps every spike visible. */
static void test_impulses(void) {
    enum { N = 30000 };
    double *x = malloc(N * sizeof *x), *y = malloc(N * sizeof *y);
    for (int i = 0; i < N; i++) {
        x[i] = i / 20000.0;
        y[i] = 0.01 * sin(2 * PI * 400 * x[i]);
    }
    const int spikes[] = {1500, 7777, 15001, 22222, 29000};
    for (size_t k = 0; k < 5; k++)
        y[spikes[k]] = 1.0;
    render_series s = {x, y, N, "y2_dot", RENDER_RED};
    render_spec spec = {.title = "impulses",
                        .series = &s,
                        .nseries = 1,
                        .has_y_range = 1,
                        .y_min = -0.2,
                        .y_max = 1.2,
                        .has_x_range = 1,
                        .x_from = 0,
                        .x_to = x[N - 1]};
    image im;
    if (render_image(&spec, &im)) {
        for (size_t k = 0; k < 5; k++) {
            int c = col_of(&im, x[spikes[k]], 0, x[N - 1]);
            CHECK_MSG(near(&im, c, row_of(&im, 1.0, -0.2, 1.2), 3, is_red),
                      "spike %d not drawn at column %d", spikes[k], c);
        }
        /* between spikes nothing reaches half height */
        int c = col_of(&im, x[4000], 0, x[N - 1]);
        CHECK_EQ_INT(count_in(&im, c - 3, im.ft + 1, c + 3, row_of(&im, 0.5, -0.2, 1.2), is_red),
                     0);
        free(im.rgb);
    }
    free(x);
    free(y);
}

/* A marker line and its label. */
static void test_markers(void) {
    render_series s = {gx, gsin, NS, NULL, RENDER_BLUE};
    render_marker m[] = {{0.5, "fm"}, {0.51, "fm+fp"}, {2.0, "outside"}, {0.25, NULL}};
    render_spec spec = unit_spec(&s);
    spec.markers = m;
    spec.nmarkers = 4;
    image im;
    if (!render_image(&spec, &im)) return;
    int c = col_of(&im, 0.5, 0, 1);
    /* dashed grey: some grey pixels in that column, in the lower part away from the curve */
    int grey = 0;
    for (int x = c - 1; x <= c + 1; x++)
        for (int y = row_of(&im, -1.2, -1.5, 1.5); y < im.fb; y++) {
            const unsigned char *p = px(&im, x, y);
            grey += abs(p[0] - p[1]) < 10 && abs(p[1] - p[2]) < 10 && p[0] > 80 && p[0] < 160;
        }
    CHECK_MSG(grey > 5, "no dashed marker line (%d)", grey);
    /* its label: dark-ish pixels above the frame near the column */
    int lab = 0;
    for (int y = 0; y < im.ft - 1; y++)
        for (int x = c - 15; x <= c + 15; x++) {
            const unsigned char *p = px(&im, x, y);
            lab += p[0] < 140 && p[1] < 140 && p[2] < 140;
        }
    CHECK_MSG(lab > 10, "no marker label above the plot (%d)", lab);
    free(im.rgb);
}

/* A shaded x interval (the transition band of a spectrum): light grey pixels fill the plot
 * height in a column inside it, none in a column outside; clipped to the x range. */
static int is_shade(const unsigned char *p) {
    return p[0] > 228 && p[0] < 242 && p[0] == p[1] && p[1] == p[2];
}

static void test_shade(void) {
    render_series s = {gx, gsin, NS, NULL, RENDER_BLUE};
    render_spec spec = unit_spec(&s);
    spec.has_shade = 1;
    spec.shade_from = 0.65;
    spec.shade_to = 2.0;
    image im;
    if (!render_image(&spec, &im)) return;
    const int h = im.fb - im.ft - 1, in = col_of(&im, 0.8, 0, 1), out = col_of(&im, 0.3, 0, 1),
              last = im.fr - 2;
    const int n_in = count_in(&im, in, im.ft + 1, in, im.fb - 1, is_shade),
              n_last = count_in(&im, last, im.ft + 1, last, im.fb - 1, is_shade),
              n_out = count_in(&im, out, im.ft + 1, out, im.fb - 1, is_shade);
    CHECK_MSG(n_in > h * 3 / 4 && n_last > h * 3 / 4, "shade: %d and %d of %d rows", n_in, n_last,
              h);
    CHECK_MSG(n_out == 0, "shade outside the interval: %d rows", n_out);
    /* nothing right of the frame (the interval runs past x_to: clipped) */
    CHECK_EQ_INT(count_in(&im, im.fr + 2, im.ft, im.w - 1, im.fb, is_shade), 0);
    free(im.rgb);
}

static void test_invalid(void) {
    render_series s = {gx, gsin, NS, NULL, RENDER_BLUE};
    render_spec spec = {.series = &s, .nseries = 1};
    unsigned char *png = (unsigned char *)1;
    size_t len = 7;
    char err[128];
    struct {
        const char *what, *needle;
        render_spec sp;
    } bad[] = {
        {"narrow", "width", {.series = &s, .nseries = 1, .width = 100}},
        {"wide", "width", {.series = &s, .nseries = 1, .width = 5000}},
        {"tall", "height", {.series = &s, .nseries = 1, .height = 3001}},
        {"short", "height", {.series = &s, .nseries = 1, .height = -5}},
        {"xrange",
         "x range",
         {.series = &s, .nseries = 1, .has_x_range = 1, .x_from = 2, .x_to = 1}},
        {"yrange",
         "y range",
         {.series = &s, .nseries = 1, .has_y_range = 1, .y_min = NAN, .y_max = 1}},
        {"nseries", "series", {.series = &s, .nseries = RENDER_MAX_SERIES + 1}},
        {"markers", "markers", {.series = &s, .nseries = 1, .nmarkers = 3}},
        {"kind", "kind", {.series = &s, .nseries = 1, .kind = (render_kind)7}},
        /* both ends finite, the span not: a double cannot hold 2e308 */
        {"xspan",
         "x range",
         {.series = &s, .nseries = 1, .has_x_range = 1, .x_from = -1e308, .x_to = 1e308}},
        {"yspan",
         "y range",
         {.series = &s, .nseries = 1, .has_y_range = 1, .y_min = -1e308, .y_max = 1e308}},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = 0;
        render_status st = render_plot(&bad[i].sp, &png, &len, err, sizeof err);
        CHECK_MSG(st == RENDER_EINVAL, "%s: status %d", bad[i].what, (int)st);
        CHECK_MSG(png == NULL && len == 0, "%s: output not cleared", bad[i].what);
        CHECK_MSG(strstr(err, bad[i].needle) != NULL, "%s: message '%s'", bad[i].what, err);
    }
    render_series nullx = {NULL, gsin, 10, NULL, RENDER_BLUE};
    spec.series = &nullx;
    CHECK(render_plot(&spec, &png, &len, err, sizeof err) == RENDER_EINVAL);
    CHECK(render_plot(NULL, &png, &len, err, sizeof err) == RENDER_EINVAL);
    CHECK(render_plot(&spec, &png, &len, NULL, 0) == RENDER_EINVAL); /* no error buffer: ok */
    CHECK(strcmp(render_strerror(RENDER_EINVAL), "invalid plot specification") == 0);
    /* bounds themselves are fine */
    spec = (render_spec){
        .series = &s, .nseries = 1, .width = RENDER_WIDTH_MIN, .height = RENDER_HEIGHT_MIN};
    image im;
    if (render_image(&spec, &im)) {
        CHECK_EQ_INT(im.w, RENDER_WIDTH_MIN);
        CHECK_EQ_INT(im.h, RENDER_HEIGHT_MIN);
        free(im.rgb);
    }
}

/* ---- concurrency: 4 threads x 3 specs give the bytes of the serial renders */
enum { NSPEC = 3, NTHREAD = 4, ROUNDS = 3 };
static render_spec cspec[NSPEC];
static unsigned char *serial_png[NSPEC];
static size_t serial_len[NSPEC];
static int thread_mismatch[NTHREAD];

static void *conc_main(void *arg) {
    int id = (int)(size_t)arg;
    for (int r = 0; r < ROUNDS; r++)
        for (int k = 0; k < NSPEC; k++) {
            int j = (k + id) % NSPEC;
            unsigned char *png;
            size_t len;
            char err[128];
            if (render_plot(&cspec[j], &png, &len, err, sizeof err) != RENDER_OK) {
                thread_mismatch[id]++;
                continue;
            }
            if (len != serial_len[j] || memcmp(png, serial_png[j], len) != 0) thread_mismatch[id]++;
            render_free(png);
        }
    return NULL;
}

static void test_concurrent(void) {
    static render_series s1, s2[2];
    static render_marker mk[2] = {{0.25, "fm"}, {0.5, "2fm"}};
    s1 = (render_series){gx, gsin, NS, "sine", RENDER_BLUE};
    s2[0] = s1;
    s2[1] = (render_series){gx, gcos, NS, "cosine", RENDER_RED};
    cspec[0] = (render_spec){.title = "c0", .series = &s1, .nseries = 1};
    cspec[1] = (render_spec){.title = "c1",
                             .series = s2,
                             .nseries = 2,
                             .width = 800,
                             .height = 500,
                             .markers = mk,
                             .nmarkers = 2};
    cspec[2] = (render_spec){.title = "c2",
                             .series = s2,
                             .nseries = 2,
                             .scale = RENDER_SCALE_DB,
                             .kind = RENDER_KIND_SPECTRUM};
    char err[128];
    for (int k = 0; k < NSPEC; k++)
        CHECK(render_plot(&cspec[k], &serial_png[k], &serial_len[k], err, sizeof err) == RENDER_OK);
    pthread_t th[NTHREAD];
    for (int i = 0; i < NTHREAD; i++)
        pthread_create(&th[i], NULL, conc_main, (void *)(size_t)i);
    for (int i = 0; i < NTHREAD; i++) {
        pthread_join(th[i], NULL);
        CHECK_MSG(thread_mismatch[i] == 0, "thread %d: %d renders differ from serial", i,
                  thread_mismatch[i]);
    }
    for (int k = 0; k < NSPEC; k++)
        render_free(serial_png[k]);
}

/* ---- the LRU cache */
static void test_cache(void) {
    unsigned char a[100], b[200];
    memset(a, 'a', sizeof a);
    memset(b, 'b', sizeof b);
    unsigned char *got;
    size_t len;
    render_cache_clear();
    render_cache_set_limits(1000, 3);
    CHECK(render_cache_get("k1", &got, &len) == 0 && got == NULL);
    CHECK(render_cache_put("k1", a, sizeof a) == RENDER_OK);
    CHECK(render_cache_get("k1", &got, &len) == 1);
    CHECK(len == sizeof a && got && memcmp(got, a, len) == 0);
    render_free(got);
    /* replace */
    render_cache_put("k1", b, sizeof b);
    CHECK(render_cache_get("k1", &got, &len) == 1 && len == sizeof b && memcmp(got, b, len) == 0);
    render_free(got);
    /* entry bound with LRU order: touch k1, then k4 evicts k2 (least recent) */
    render_cache_put("k2", a, sizeof a);
    render_cache_put("k3", a, sizeof a);
    CHECK(render_cache_get("k1", &got, &len) == 1);
    render_free(got);
    render_cache_put("k4", a, sizeof a);
    size_t n, bytes;
    render_cache_stats(&n, &bytes, NULL, NULL);
    CHECK_EQ_INT(n, 3);
    CHECK_EQ_INT(bytes, 200 + 100 + 100);
    CHECK(render_cache_get("k2", &got, &len) == 0);
    CHECK(render_cache_get("k1", &got, &len) == 1);
    render_free(got);
    CHECK(render_cache_get("k3", &got, &len) == 1);
    render_free(got);
    /* byte bound: 1000 bytes, k5 of 700 evicts the least recent until it fits */
    unsigned char big[700];
    memset(big, 'c', sizeof big);
    render_cache_put("k5", big, sizeof big);
    render_cache_stats(&n, &bytes, NULL, NULL);
    CHECK(bytes <= 1000);
    CHECK(render_cache_get("k5", &got, &len) == 1 && len == 700);
    render_free(got);
    CHECK(render_cache_get("k4", &got, &len) == 0); /* k4 was least recent */
    /* larger than the bound: not stored */
    unsigned char *huge = calloc(2000, 1);
    CHECK(render_cache_put("huge", huge, 2000) == RENDER_OK);
    CHECK(render_cache_get("huge", &got, &len) == 0);
    free(huge);
    /* tightening the limits evicts at once */
    render_cache_set_limits(0, 1);
    render_cache_stats(&n, NULL, NULL, NULL);
    CHECK_EQ_INT(n, 1);
    CHECK(render_cache_get("k5", &got, &len) == 1); /* the most recent one stays */
    render_free(got);
    unsigned long hits, misses;
    render_cache_stats(NULL, NULL, &hits, &misses);
    CHECK(hits >= 7 && misses >= 4);
    render_cache_clear();
    render_cache_stats(&n, &bytes, NULL, NULL);
    CHECK(n == 0 && bytes == 0);
    render_cache_set_limits(32u << 20, 256);
}

/* Concurrent puts and gets under the entry bound never return a wrong value. */
static int cache_bad;
static void *cache_main(void *arg) {
    int id = (int)(size_t)arg;
    for (int i = 0; i < 2000; i++) {
        char key[32];
        unsigned char val[16];
        int k = (i * 7 + id) % 50;
        snprintf(key, sizeof key, "key%d", k);
        memset(val, k, sizeof val);
        render_cache_put(key, val, sizeof val);
        unsigned char *got;
        size_t len;
        if (render_cache_get(key, &got, &len)) {
            if (len != sizeof val || got[0] != (unsigned char)k)
                __atomic_add_fetch(&cache_bad, 1, __ATOMIC_RELAXED);
            render_free(got);
        }
    }
    return NULL;
}

static void test_cache_threads(void) {
    render_cache_set_limits(0, 20);
    pthread_t th[4];
    for (int i = 0; i < 4; i++)
        pthread_create(&th[i], NULL, cache_main, (void *)(size_t)i);
    for (int i = 0; i < 4; i++)
        pthread_join(th[i], NULL);
    CHECK_EQ_INT(cache_bad, 0);
    size_t n;
    render_cache_stats(&n, NULL, NULL, NULL);
    CHECK(n <= 20);
    render_cache_set_limits(0, 256);
    render_cache_clear();
}

/* One render thread, so every plot below is drawn by the same thread: its output must not
 * depend on what it drew before. A plot after a larger one (the thread's framebuffer has
 * grown: the plot uses its corner) and after a failed one (a GL error: the thread builds a
 * new context; a layout refusal: nothing reaches GL) gives the bytes of its first render. */
static void test_thread_state(void) {
    render_shutdown();
    char err[256];
    render_config one = {1, NULL};
    CHECK(render_init(&one, err, sizeof err) == RENDER_OK);
    render_series s = {gx, gsin, NS, "sine", RENDER_BLUE};
    render_spec small = {.title = "small", .series = &s, .nseries = 1, .width = 333, .height = 217};
    render_spec large = {.title = "large",
                         .series = &s,
                         .nseries = 1,
                         .width = RENDER_WIDTH_MAX,
                         .height = RENDER_HEIGHT_MAX};
    /* finite and increasing, but no tick layout fits it: refused inside the render thread */
    render_spec tiny = {
        .series = &s, .nseries = 1, .has_x_range = 1, .x_from = 4.9e-324, .x_to = 1e-323};
    unsigned char *ref = NULL, *png = NULL;
    size_t ref_len = 0, len = 0;
    CHECK(render_plot(&small, &ref, &ref_len, err, sizeof err) == RENDER_OK);
    struct {
        const char *what;
        const render_spec *before;
        render_status st;
        int inject;
    } steps[] = {
        {"after a larger plot", &large, RENDER_OK, 0},
        {"after a GL error", &small, RENDER_EGL, 1},
        {"after a refused layout", &tiny, RENDER_EINVAL, 0},
    };
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++) {
        if (steps[i].inject) rp_fail_next_draw();
        err[0] = 0;
        render_status st = render_plot(steps[i].before, &png, &len, err, sizeof err);
        CHECK_MSG(st == steps[i].st, "%s: the plot before gave %d (%s), expected %d", steps[i].what,
                  (int)st, err, (int)steps[i].st);
        render_free(png);
        st = render_plot(&small, &png, &len, err, sizeof err);
        CHECK_MSG(st == RENDER_OK, "%s: %s", steps[i].what, err);
        CHECK_MSG(st == RENDER_OK && len == ref_len && memcmp(png, ref, len) == 0,
                  "%s: the plot differs from its first render", steps[i].what);
        render_free(png);
    }
    render_free(ref);
    render_shutdown();
}

/* Shutdown, restart with explicit config, bad font path. */
static void test_lifecycle(void) {
    render_shutdown();
    char err[256];
    render_config bad = {1, "/nonexistent/font.ttf"};
    CHECK(render_init(&bad, err, sizeof err) == RENDER_EFONT);
    CHECK(strstr(err, "/nonexistent/font.ttf") != NULL);
    render_config one = {1, NULL};
    CHECK(render_init(&one, err, sizeof err) == RENDER_OK);
    CHECK(render_init(&one, err, sizeof err) == RENDER_EINVAL); /* already started */
    render_series s = {gx, gsin, NS, "sine", RENDER_BLUE};
    render_spec spec = {.series = &s, .nseries = 1};
    image im;
    if (render_image(&spec, &im)) free(im.rgb);
    render_shutdown();
    render_shutdown(); /* twice is fine */
}

int main(void) {
    fill_data();
    test_size_and_default();
    test_sine_position();
    test_comparison();
    test_text_regions();
    test_degenerate();
    test_db_position();
    test_impulses();
    test_markers();
    test_shade();
    test_invalid();
    test_concurrent();
    test_cache();
    test_cache_threads();
    test_thread_state();
    test_lifecycle();
    render_shutdown();
    /* Leak check now, after render_shutdown() and before libOSMesa's own atexit teardown: at
     * this point everything Mesa still holds is reachable from its globals, and everything of
     * ours must be freed. (Checked at exit instead, LSan would report Mesa's state; see
     * tests/lsan.supp.) */
    LEAK_CHECK_NOW();
    return test_summary("test_render");
}
