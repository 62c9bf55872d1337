/* plot.c: one plot, from a validated spec to a finished RGBA frame.
 *
 * Order of work: (1) data prepared (dB conversion into a scratch copy), x and y ranges found;
 * (2) layout: font sizes follow the image size, margins follow the measured tick labels,
 * ticks at 1-2-5 round values; (3) each curve reduced to at most two vertices per pixel
 * column (the min and the max of the samples falling in it, in time order) so a 30 000-sample
 * record costs ~2 400 vertices and one-sample impulses stay visible; (4) GL 1.x draws grid,
 * markers, curves (smoothed 1.5 px lines, scissored to the plot area), frame, ticks and legend
 * box; (5) the frame is read back (glReadPixels) and the text is blended in by text.c.
 * rp_draw runs the phases in that order, one small function each (prepare_data, find_ranges,
 * lay_out, build_curve, gl_begin, draw_grid_and_markers, draw_curves, draw_frame,
 * collect_labels, draw_legend, read_back).
 *
 * Coordinates: everything is laid out in top-down pixels (0,0 = top-left); glOrtho flips so
 * GL uses the same numbers, while the memory stays bottom-up as glReadPixels writes it. Alpha
 * writes are masked so the frame stays opaque under blending.
 *
 * GL state: every plot sets all the state it uses, and clears any error flag a failed plot
 * may have left, so one bad request cannot spoil the next on the same render thread.
 */
#include <GL/gl.h>
#include <math.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render_internal.h"

#define MAX_TICKS 64
#define DB_FLOOR_VALUE (-1e300) /* 20*log10(0): below any axis, drawn at the bottom */

typedef struct {
    double lo, hi, step;
    int nt, exp10, decimals, maxw;
    double t[MAX_TICKS];
    char lab[MAX_TICKS][32];
} axis;

typedef struct {
    int x, y, px, rot;
    render_rgb c;
    char s[256];
} text_item;

typedef struct {
    text_item *v;
    size_t n, cap;
} text_list;

typedef struct {
    float *v; /* x,y pairs */
    size_t n, cap;
    size_t *run; /* start, count pairs */
    size_t nrun, caprun;
    size_t run_start;
    int oom;
} vbuf;

typedef struct {
    rt_font *f;
    int W, H;
    int base, fs_tick, fs_lab, fs_title, fs_mark, fs_leg;
    int pad, ticklen;
    int left, right, top, bottom; /* plot rectangle edges in pixels */
    int band_rows;
    axis ax, ay;
    int mark_row[RENDER_MAX_MARKERS]; /* -1: no label shown */
} layout;

static const render_rgb PALETTE[RENDER_MAX_SERIES] = {{0, 70, 220},  {220, 30, 30},  {0, 150, 60},
                                                      {230, 130, 0}, {140, 60, 180}, {0, 160, 170},
                                                      {120, 80, 40}, {90, 90, 90}};
static const render_rgb TEXT_RGB = {25, 25, 25};
static const render_rgb MARK_TEXT_RGB = {70, 70, 70};

static int iround(double v) {
    return (int)lround(v);
}
static int imax(int a, int b) {
    return a > b ? a : b;
}
static int imin(int a, int b) {
    return a < b ? a : b;
}

/* ---- small growable buffers */

/* Room for one more item in array p of *cap items of `size` bytes, n of them in use: p
 * itself, or p moved to twice the room (`first` items at the start), *cap updated. NULL when
 * out of memory (p unchanged and still owned by the caller). */
static void *grow(void *p, size_t *cap, size_t n, size_t size, size_t first) {
    if (n < *cap) return p;
    size_t c = *cap ? 2 * *cap : first;
    void *q = realloc(p, c * size);
    if (q) *cap = c;
    return q;
}

static void vb_add(vbuf *b, double x, double y) {
    float *v = grow(b->v, &b->cap, b->n, 2 * sizeof *v, 1024);
    if (!v) {
        b->oom = 1;
        return;
    }
    b->v = v;
    b->v[2 * b->n] = (float)x;
    b->v[2 * b->n + 1] = (float)y;
    b->n++;
}

static void vb_break(vbuf *b) {
    if (b->n == b->run_start) return;
    size_t *run = grow(b->run, &b->caprun, b->nrun, 2 * sizeof *run, 16);
    if (!run) {
        b->oom = 1;
        return;
    }
    b->run = run;
    b->run[2 * b->nrun] = b->run_start;
    b->run[2 * b->nrun + 1] = b->n - b->run_start;
    b->nrun++;
    b->run_start = b->n;
}

static void vb_free(vbuf *b) {
    free(b->v);
    free(b->run);
}

/* Copies s (NULL: "") into dst of cap bytes, cut at a character boundary when too long, so
 * a long UTF-8 label never ends in half a character. */
static void copy_utf8(char *dst, size_t cap, const char *s) {
    size_t n = s ? strlen(s) : 0;
    if (n >= cap) {
        n = cap - 1;
        while (n > 0 && ((unsigned char)s[n] & 0xC0) == 0x80)
            n--;
    }
    if (n) memcpy(dst, s, n);
    dst[n] = 0;
}

static text_item *text_add(text_list *l, int px, int x, int y, int rot, render_rgb c,
                           const char *s) {
    text_item *v = grow(l->v, &l->cap, l->n, sizeof *v, 64);
    if (!v) return NULL;
    l->v = v;
    text_item *t = &l->v[l->n++];
    t->x = x;
    t->y = y;
    t->px = px;
    t->rot = rot;
    t->c = c;
    copy_utf8(t->s, sizeof t->s, s);
    return t;
}

/* Shortens s (UTF-8) into out with a trailing ellipsis until it fits maxw pixels. */
static void fit_text(rt_font *f, int px, const char *s, int maxw, char *out, size_t outlen) {
    copy_utf8(out, outlen, s);
    if (rt_text_width(f, px, out) <= maxw) return;
    size_t n = strlen(out);
    while (n > 0) {
        do
            n--;
        while (n > 0 && ((unsigned char)out[n] & 0xC0) == 0x80);
        char tmp[300];
        snprintf(tmp, sizeof tmp, "%.*s\xE2\x80\xA6", (int)n, out);
        if (rt_text_width(f, px, tmp) <= maxw || n == 0) {
            copy_utf8(out, outlen, tmp);
            return;
        }
    }
}

/* ---- ticks */
/* Smallest 1-2-5 x 10^k not below raw. */
static double nice_ceil(double raw) {
    double e = pow(10.0, floor(log10(raw)));
    double m = raw / e;
    double nm = m <= 1.0 + 1e-9 ? 1 : m <= 2.0 + 1e-9 ? 2 : m <= 5.0 + 1e-9 ? 5 : 10;
    return nm * e;
}

static double nice_next(double step) {
    return nice_ceil(step * 1.01);
}

/* Largest 1-2-5 x 10^k below step. */
static double nice_prev(double step) {
    double e = pow(10.0, floor(log10(step) + 1e-9));
    double m = step / e;
    return m > 5.5 ? 5 * e : m > 2.5 ? 2 * e : m > 1.5 ? e : 0.5 * e;
}

static const char *SUPER[10] = {"\xE2\x81\xB0", "\xC2\xB9",     "\xC2\xB2",     "\xC2\xB3",
                                "\xE2\x81\xB4", "\xE2\x81\xB5", "\xE2\x81\xB6", "\xE2\x81\xB7",
                                "\xE2\x81\xB8", "\xE2\x81\xB9"};

/* "(×10⁻⁶)" for e = -6. */
static void exp_suffix(int e, char *out, size_t outlen) {
    char digits[12];
    snprintf(digits, sizeof digits, "%d", abs(e));
    size_t k = (size_t)snprintf(out, outlen,
                                " (\xC3\x97"
                                "10%s",
                                e < 0 ? "\xE2\x81\xBB" : "");
    for (const char *d = digits; *d && k < outlen; d++)
        k += (size_t)snprintf(out + k, outlen - k, "%s", SUPER[*d - '0']);
    if (k < outlen) snprintf(out + k, outlen - k, ")");
}

static void axis_ticks(axis *a, rt_font *f, int px, double step, int allow_exp) {
    a->step = step;
    a->exp10 = 0;
    double m = fmax(fabs(a->lo), fabs(a->hi));
    if (allow_exp && m > 0 && isfinite(m) && (m >= 1e5 || m < 1e-2))
        a->exp10 = 3 * (int)floor(log10(m) / 3.0);
    double scale = pow(10.0, -a->exp10);
    double sstep = step * scale;
    /* Clamped as a double first: a zero, tiny or non-finite step must not reach (int). */
    double dec = sstep > 0 && isfinite(sstep) ? -floor(log10(sstep) + 1e-9) : 0;
    a->decimals = dec < 0 ? 0 : dec > 12 ? 12 : (int)dec;
    double k0 = ceil(a->lo / step - 1e-9), k1 = floor(a->hi / step + 1e-9);
    a->nt = 0;
    a->maxw = 0;
    for (double k = k0; k <= k1 && a->nt < MAX_TICKS; k += 1.0) {
        double v = k * step;
        if (fabs(v) < step * 1e-9) v = 0.0;
        a->t[a->nt] = v;
        snprintf(a->lab[a->nt], sizeof a->lab[0], "%.*f", a->decimals, v * scale);
        if (strcmp(a->lab[a->nt], "-0") == 0 ||
            strspn(a->lab[a->nt], "-0.") == strlen(a->lab[a->nt]))
            snprintf(a->lab[a->nt], sizeof a->lab[0], "%.*f", a->decimals, 0.0);
        a->maxw = imax(a->maxw, rt_text_width(f, px, a->lab[a->nt]));
        a->nt++;
    }
}

/* ---- data */
typedef struct {
    const double *x, *y; /* y may be the dB scratch copy */
    double *ydb;         /* owned scratch, or NULL */
    size_t n;
    int sorted;
    render_rgb color;
    const char *label;
} series_data;

static int finite(double v) {
    return isfinite(v);
}

/* x extent of all finite samples; returns 0 if there are none. */
static int data_x_extent(const series_data *sd, size_t ns, double *lo, double *hi) {
    int any = 0;
    for (size_t s = 0; s < ns; s++)
        for (size_t i = 0; i < sd[s].n; i++) {
            double x = sd[s].x[i];
            if (!finite(x) || !finite(sd[s].y[i])) continue;
            if (!any || x < *lo) *lo = x;
            if (!any || x > *hi) *hi = x;
            any = 1;
        }
    return any;
}

static int data_y_extent(const series_data *sd, size_t ns, double x0, double x1, double *lo,
                         double *hi) {
    int any = 0;
    for (size_t s = 0; s < ns; s++)
        for (size_t i = 0; i < sd[s].n; i++) {
            double x = sd[s].x[i], y = sd[s].y[i];
            if (!finite(x) || !finite(y) || x < x0 || x > x1 || y <= DB_FLOOR_VALUE) continue;
            if (!any || y < *lo) *lo = y;
            if (!any || y > *hi) *hi = y;
            any = 1;
        }
    return any;
}

/* Are there dB-converted zeros (the floor) within x0..x1? */
static int any_floor(const series_data *sd, size_t ns, double x0, double x1) {
    for (size_t s = 0; s < ns; s++)
        for (size_t i = 0; i < sd[s].n; i++)
            if (sd[s].y[i] <= DB_FLOOR_VALUE && sd[s].x[i] >= x0 && sd[s].x[i] <= x1) return 1;
    return 0;
}

/* ---- layout */
static void line_metrics(const layout *L, int px, int *asc, int *desc) {
    rt_font_metrics(L->f, px, asc, desc);
}

static int line_h(layout *L, int px) {
    int a, d;
    line_metrics(L, px, &a, &d);
    return a + d;
}

/* Lays out margins and ticks for the given number of marker label rows. */
static void do_layout(layout *L, const render_spec *sp, int band_rows) {
    L->band_rows = band_rows;
    L->top = L->pad;
    if (sp->title && *sp->title) L->top += line_h(L, L->fs_title) + L->pad / 2;
    L->top += band_rows * (line_h(L, L->fs_mark) + 1);
    if (band_rows == 0) L->top += L->pad / 2;
    int bottom_margin =
        L->pad + line_h(L, L->fs_lab) + L->pad / 2 + line_h(L, L->fs_tick) + L->ticklen + 2;
    L->bottom = L->H - bottom_margin;
    int ph = imax(10, L->bottom - L->top);

    /* y ticks: about one per 4 font heights */
    int ytarget = imax(2, ph / (L->base * 4));
    axis *ay = &L->ay;
    double ystep = nice_ceil((ay->hi - ay->lo) / ytarget);
    axis_ticks(ay, L->f, L->fs_tick, ystep, sp->scale != RENDER_SCALE_DB);
    /* small plots: at least three labels while they stay apart */
    while (ay->nt < 3 && nice_prev(ystep) / (ay->hi - ay->lo) * ph >= 1.3 * L->fs_tick) {
        ystep = nice_prev(ystep);
        axis_ticks(ay, L->f, L->fs_tick, ystep, sp->scale != RENDER_SCALE_DB);
    }
    L->left = L->pad + line_h(L, L->fs_lab) + L->pad / 2 + ay->maxw + L->ticklen + 4;

    /* x ticks: widen the step until labels are well apart; keep the last label inside */
    axis *ax = &L->ax;
    int rmargin = 2 * L->pad;
    for (int pass = 0; pass < 2; pass++) {
        L->right = L->W - rmargin;
        int pw = imax(10, L->right - L->left);
        double step = nice_ceil((ax->hi - ax->lo) / imax(2, pw / (L->base * 6)));
        for (int guard = 0; guard < 20; guard++) {
            axis_ticks(ax, L->f, L->fs_tick, step, 1);
            double spacing = step / (ax->hi - ax->lo) * pw;
            if (spacing >= ax->maxw + L->base * 1.5) break;
            step = nice_next(step);
        }
        if (ax->nt == 0) break;
        double xl = L->left + (ax->t[ax->nt - 1] - ax->lo) / (ax->hi - ax->lo) * pw;
        int half = rt_text_width(L->f, L->fs_tick, ax->lab[ax->nt - 1]) / 2;
        double overhang = ceil(xl + half + L->pad) - L->W; /* NaN for a degenerate axis */
        if (!(overhang > 0)) break;
        int need = overhang < L->W ? (int)overhang : L->W;
        rmargin += need;
    }
}

/* Places marker labels on up to two rows above the plot; earlier markers win. Returns the
 * number of rows used. */
static int place_markers(layout *L, const render_spec *sp) {
    int lo[RENDER_MAX_MARKERS], hi[RENDER_MAX_MARKERS], row[RENDER_MAX_MARKERS];
    int used = 0;
    int pw = L->right - L->left;
    for (size_t i = 0; i < sp->nmarkers; i++) {
        L->mark_row[i] = -1;
        const render_marker *m = &sp->markers[i];
        row[i] = -1;
        if (!m->label || !*m->label || !finite(m->x) || m->x < L->ax.lo || m->x > L->ax.hi)
            continue;
        double cx = L->left + (m->x - L->ax.lo) / (L->ax.hi - L->ax.lo) * pw;
        int w = rt_text_width(L->f, L->fs_mark, m->label);
        int a = iround(cx - w / 2.0), b = a + w;
        if (a < L->pad) {
            b += L->pad - a;
            a = L->pad;
        }
        if (b > L->W - L->pad) {
            a -= b - (L->W - L->pad);
            b = L->W - L->pad;
        }
        lo[i] = a - 3;
        hi[i] = b + 3;
        for (int r = 0; r < 2 && row[i] < 0; r++) {
            int ok = 1;
            for (size_t j = 0; j < i && ok; j++)
                if (row[j] == r && lo[i] < hi[j] && lo[j] < hi[i]) ok = 0;
            if (ok) row[i] = r;
        }
        L->mark_row[i] = row[i];
        if (row[i] >= 0) used = imax(used, row[i] + 1);
    }
    return used;
}

/* ---- curves */
typedef struct {
    double x0, sx, y0, sy;
    int bottom, left;
    double ymin_px, ymax_px;
} xform;

static double tx(const xform *t, double x) {
    return t->left + (x - t->x0) * t->sx;
}

static double ty(const xform *t, double y) {
    double p = t->bottom - (y - t->y0) * t->sy;
    return p < t->ymin_px ? t->ymin_px : p > t->ymax_px ? t->ymax_px : p;
}

static void build_curve(const series_data *d, const xform *t, double x0, double x1, int pw,
                        vbuf *b) {
    size_t n = d->n;
    if (n == 0) return;
    size_t i0 = 0, i1 = n; /* half-open range of samples to consider */
    size_t nin = n;
    if (d->sorted) {
        while (i0 < n && !(d->x[i0] >= x0))
            i0++;
        while (i1 > i0 && !(d->x[i1 - 1] <= x1))
            i1--;
        nin = i1 - i0;
    }
    if (!d->sorted || nin <= (size_t)(2 * pw)) {
        size_t a = d->sorted && i0 > 0 ? i0 - 1 : 0;
        size_t z = d->sorted && i1 < n ? i1 + 1 : n;
        for (size_t i = a; i < z; i++) {
            if (!finite(d->x[i]) || !finite(d->y[i])) {
                vb_break(b);
                continue;
            }
            vb_add(b, tx(t, d->x[i]), ty(t, d->y[i]));
        }
        vb_break(b);
        return;
    }
    /* min/max per pixel column, emitted in sample order */
    if (i0 > 0 && finite(d->x[i0 - 1]) && finite(d->y[i0 - 1]))
        vb_add(b, tx(t, d->x[i0 - 1]), ty(t, d->y[i0 - 1]));
    int col = -1;
    double mn = 0, mx = 0;
    size_t imn = 0, imx = 0;
    for (size_t i = i0; i <= i1; i++) {
        int c = -2;
        int bad = 0;
        if (i < i1) {
            bad = !finite(d->x[i]) || !finite(d->y[i]);
            if (!bad) {
                c = (int)((d->x[i] - x0) * t->sx);
                c = c < 0 ? 0 : c >= pw ? pw - 1 : c;
            }
        }
        if (col >= 0 && (c != col || bad || i == i1)) {
            double cx = t->left + col + 0.5;
            if (imn <= imx) {
                vb_add(b, cx, ty(t, mn));
                if (imx != imn) vb_add(b, cx, ty(t, mx));
            } else {
                vb_add(b, cx, ty(t, mx));
                vb_add(b, cx, ty(t, mn));
            }
            col = -1;
        }
        if (i == i1) break;
        if (bad) {
            vb_break(b);
            continue;
        }
        double y = d->y[i];
        if (col < 0) {
            col = c;
            mn = mx = y;
            imn = imx = i;
        } else {
            if (y < mn) {
                mn = y;
                imn = i;
            }
            if (y > mx) {
                mx = y;
                imx = i;
            }
        }
    }
    if (i1 < n && finite(d->x[i1]) && finite(d->y[i1])) vb_add(b, tx(t, d->x[i1]), ty(t, d->y[i1]));
    vb_break(b);
}

/* Marks 4x4-pixel cells the curves pass through, for the legend's placement. */
static void occupancy(const vbuf *b, const layout *L, unsigned char *grid, int gw, int gh) {
    for (size_t r = 0; r < b->nrun; r++) {
        size_t s = b->run[2 * r], c = b->run[2 * r + 1];
        for (size_t k = 0; k < c; k++) {
            const float *p = &b->v[2 * (s + k)];
            const float *q = k + 1 < c ? p + 2 : p;
            double dx = q[0] - p[0], dy = q[1] - p[1];
            int steps = imin(400, (int)(fmax(fabs(dx), fabs(dy)) / 3.0) + 1);
            for (int j = 0; j <= steps; j++) {
                double u = (double)j / steps;
                int gx = (int)((p[0] + u * dx - L->left) / 4.0);
                int gy = (int)((p[1] + u * dy - L->top) / 4.0);
                if (gx >= 0 && gy >= 0 && gx < gw && gy < gh) grid[gy * gw + gx] = 1;
            }
        }
    }
}

/* ---- GL helpers */
static void gl_rgb(render_rgb c, double a) {
    glColor4f((float)(c.r / 255.0), (float)(c.g / 255.0), (float)(c.b / 255.0), (float)a);
}

static void gl_line(double x0, double y0, double x1, double y1) {
    glVertex2d(x0, y0);
    glVertex2d(x1, y1);
}

static void gl_rect(double x0, double y0, double x1, double y1) {
    glBegin(GL_QUADS);
    glVertex2d(x0, y0);
    glVertex2d(x1, y0);
    glVertex2d(x1, y1);
    glVertex2d(x0, y1);
    glEnd();
}

static void draw_runs(const vbuf *b) {
    glVertexPointer(2, GL_FLOAT, 0, b->v);
    for (size_t r = 0; r < b->nrun; r++) {
        GLint s = (GLint)b->run[2 * r];
        GLsizei c = (GLsizei)b->run[2 * r + 1];
        glDrawArrays(c == 1 ? GL_POINTS : GL_LINE_STRIP, s, c);
    }
}

static atomic_int fail_next;

void rp_fail_next_draw(void) {
    atomic_store(&fail_next, 1);
}

/* ---- the phases of rp_draw */

/* (1) The series as drawn: colours, the dB copy (d->ydb), whether x is sorted. */
static render_status prepare_data(const render_spec *sp, series_data *sd) {
    const int is_db = sp->scale == RENDER_SCALE_DB;
    for (size_t s = 0; s < sp->nseries; s++) {
        const render_series *in = &sp->series[s];
        series_data *d = &sd[s];
        d->x = in->x;
        d->y = in->y;
        d->n = in->n;
        d->label = in->label;
        d->color = (in->color.r | in->color.g | in->color.b) ? in->color : PALETTE[s];
        if (is_db && !sp->y_is_db && d->n > 0) {
            d->ydb = malloc(d->n * sizeof *d->ydb);
            if (!d->ydb) return RENDER_ENOMEM;
            for (size_t i = 0; i < d->n; i++) {
                double y = fabs(in->y[i]);
                d->ydb[i] = isnan(y) ? y : y == 0 ? DB_FLOOR_VALUE : 20.0 * log10(y);
                if (isinf(d->ydb[i])) d->ydb[i] = d->ydb[i] < 0 ? DB_FLOOR_VALUE : d->ydb[i];
            }
            d->y = d->ydb;
        }
        d->sorted = 1;
        double prev = -INFINITY;
        for (size_t i = 0; i < d->n; i++) {
            if (isnan(d->x[i])) continue;
            if (d->x[i] < prev) {
                d->sorted = 0;
                break;
            }
            prev = d->x[i];
        }
    }
    return RENDER_OK;
}

/* (1) The x and y ranges: asked for, or the data's with a margin. RENDER_EINVAL with a
 * message for a range a double or the tick labels cannot hold. */
static render_status find_ranges(const render_spec *sp, const series_data *sd, double r[4],
                                 char *err, size_t errlen) {
    const int is_db = sp->scale == RENDER_SCALE_DB;
    const size_t ns = sp->nseries;
    double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
    int have_x = data_x_extent(sd, ns, &x0, &x1);
    if (sp->has_x_range) {
        x0 = sp->x_from;
        x1 = sp->x_to;
    } else if (have_x && x1 - x0 <= fmax(fabs(x0), 1.0) * 1e-12) {
        double h = x0 == 0 ? 0.5 : fabs(x0) * 0.05;
        x0 -= h;
        x1 += h;
    }
    int have_y = data_y_extent(sd, ns, x0, x1, &y0, &y1);
    if (sp->has_y_range) {
        y0 = sp->y_min;
        y1 = sp->y_max;
    } else if (!have_y) {
        y0 = is_db ? -120 : 0;
        y1 = is_db ? 0 : 1;
    } else {
        if (is_db) {
            double range = sp->db_range > 0 ? sp->db_range : 120.0;
            if (y0 < y1 - range) y0 = y1 - range;
        }
        if (is_db && any_floor(sd, ns, x0, x1)) /* zeros in the data: show the floor */
            y0 = y1 - (sp->db_range > 0 ? sp->db_range : 120.0);
        if (y1 - y0 <= fmax(fabs(y1), 1e-300) * 1e-9) {
            double h = is_db ? 5.0 : y0 == 0 ? 1.0 : fmax(fabs(y0) * 0.1, 1e-290);
            y0 -= h;
            y1 += h;
        } else {
            double m = 0.05 * (y1 - y0);
            y0 -= m;
            y1 += m;
        }
    }
    r[0] = x0, r[1] = x1, r[2] = y0, r[3] = y1;

    if (!isfinite(x1 - x0) || !isfinite(y1 - y0)) { /* data spanning beyond a double */
        rt_seterr(err, errlen, "the data's %s range is too wide to draw",
                  isfinite(x1 - x0) ? "y" : "x");
        return RENDER_EINVAL;
    }
    /* A range no tick labels can tell apart (denormal, or below 1e-12 of its magnitude). */
    const double xr = x1 - x0, yr = y1 - y0;
    if (!(xr >= 1e-300 && xr >= 1e-12 * fmax(fabs(x0), fabs(x1))) ||
        !(yr >= 1e-300 && yr >= 1e-12 * fmax(fabs(y0), fabs(y1)))) {
        int bad_x = !(xr >= 1e-300 && xr >= 1e-12 * fmax(fabs(x0), fabs(x1)));
        rt_seterr(err, errlen, "the %s range [%g, %g] is too narrow to draw", bad_x ? "x" : "y",
                  bad_x ? x0 : y0, bad_x ? x1 : y1);
        return RENDER_EINVAL;
    }
    return RENDER_OK;
}

/* (2) Font sizes from the image size, margins from the tick labels, the marker label rows.
 * RENDER_EINVAL when no plot area is left. */
static render_status lay_out(layout *L, rt_font *f, const render_spec *sp, int W, int H,
                             const double r[4], char *err, size_t errlen) {
    const double x0 = r[0], x1 = r[1];
    memset(L, 0, sizeof *L);
    L->f = f;
    L->W = W;
    L->H = H;
    L->base = imax(9, imin(32, iround(sqrt((double)W * H) / 65.0)));
    L->fs_tick = L->base;
    L->fs_lab = L->base + 1;
    L->fs_title = iround(L->base * 1.3);
    L->fs_mark = imax(8, L->base - 1);
    L->fs_leg = L->base;
    L->pad = imax(4, iround(L->base * 0.7));
    L->ticklen = imax(3, iround(L->base * 0.4));
    L->ax.lo = x0;
    L->ax.hi = x1;
    L->ay.lo = r[2];
    L->ay.hi = r[3];
    int any_mark_label = 0;
    for (size_t i = 0; i < sp->nmarkers; i++)
        if (sp->markers[i].label && *sp->markers[i].label && finite(sp->markers[i].x) &&
            sp->markers[i].x >= x0 && sp->markers[i].x <= x1)
            any_mark_label = 1;
    do_layout(L, sp, any_mark_label ? 2 : 0);
    if (any_mark_label) {
        int rows = place_markers(L, sp);
        if (rows < 2) {
            do_layout(L, sp, rows);
            place_markers(L, sp);
        }
    }
    if (L->right - L->left < 1 || L->bottom - L->top < 1) {
        /* a layout gone wrong must not reach GL (glScissor < 0) */
        rt_seterr(err, errlen, "no room for the plot area in %dx%d", W, H);
        return RENDER_EINVAL;
    }
    return RENDER_OK;
}

/* (4) GL state for one plot, and the W x H corner cleared to white. An error flag left set by
 * anything before must not fail this plot. */
static void gl_begin(int W, int H) {
    for (int i = 0; i < 16 && glGetError() != GL_NO_ERROR; i++) {
    }
    glViewport(0, 0, W, H);
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(0, W, H, 0, -1, 1);
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_SCISSOR_TEST); /* the framebuffer may be larger: clear only the W x H corner */
    glScissor(0, 0, W, H);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_TRUE);
    glClearColor(1, 1, 1, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    glDisable(GL_SCISSOR_TEST);
    glColorMask(GL_TRUE, GL_TRUE, GL_TRUE, GL_FALSE);
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glDisable(GL_LINE_SMOOTH);
    glDisable(GL_LINE_STIPPLE);
    glLineWidth(1.0f);
}

/* (4) The grid at the ticks, then the markers as dashed grey lines (under the curves). */
static void draw_grid_and_markers(const layout *L, const xform *T, const render_spec *sp, double x0,
                                  double x1) {
    if (sp->has_shade && finite(sp->shade_from) && finite(sp->shade_to) && sp->shade_from < x1 &&
        sp->shade_to > x0 && sp->shade_from < sp->shade_to) {
        const double a = floor(tx(T, fmax(sp->shade_from, x0))),
                     b = ceil(tx(T, fmin(sp->shade_to, x1)));
        glColor4f(0.92f, 0.92f, 0.92f, 1.0f);
        gl_rect(fmax(a, L->left), L->top, fmin(b, L->right), L->bottom);
    }
    glColor4f(0.88f, 0.88f, 0.88f, 1.0f);
    glBegin(GL_LINES);
    for (int i = 0; i < L->ax.nt; i++) {
        double px = floor(tx(T, L->ax.t[i])) + 0.5;
        gl_line(px, L->top, px, L->bottom);
    }
    for (int i = 0; i < L->ay.nt; i++) {
        double py = floor(L->bottom - (L->ay.t[i] - T->y0) * T->sy) + 0.5;
        gl_line(L->left, py, L->right, py);
    }
    glEnd();

    if (sp->nmarkers) {
        glEnable(GL_LINE_STIPPLE);
        glLineStipple(1, 0x3F3F);
        glColor4f(0.45f, 0.45f, 0.45f, 1.0f);
        glBegin(GL_LINES);
        for (size_t i = 0; i < sp->nmarkers; i++) {
            double mxv = sp->markers[i].x;
            if (!finite(mxv) || mxv < x0 || mxv > x1) continue;
            double px = floor(tx(T, mxv)) + 0.5;
            gl_line(px, L->top, px, L->bottom);
        }
        glEnd();
        glDisable(GL_LINE_STIPPLE);
    }
}

/* (4) The curves, smoothed and scissored to the plot area. */
static void draw_curves(const layout *L, const series_data *sd, const vbuf *vb, size_t ns) {
    const int pw = L->right - L->left, ph = L->bottom - L->top;
    glEnable(GL_SCISSOR_TEST);
    glScissor(L->left, L->H - L->bottom, pw, ph);
    glEnable(GL_LINE_SMOOTH);
    glHint(GL_LINE_SMOOTH_HINT, GL_NICEST);
    /* 1.5 px at the default size, thicker on large images */
    float lw = (float)(1.5 * fmax(1.0, L->base / 13.0));
    glLineWidth(lw);
    glPointSize(lw + 2.5f);
    glEnableClientState(GL_VERTEX_ARRAY);
    for (size_t s = 0; s < ns; s++) {
        gl_rgb(sd[s].color, 1.0);
        draw_runs(&vb[s]);
    }
    glDisableClientState(GL_VERTEX_ARRAY);
    glDisable(GL_LINE_SMOOTH);
    glDisable(GL_SCISSOR_TEST);
    glLineWidth(1.0f);
}

/* (4) The frame and the tick marks. */
static void draw_frame(const layout *L, const xform *T) {
    glColor4f(0.1f, 0.1f, 0.1f, 1.0f);
    glBegin(GL_LINES);
    double fl = L->left - 0.5, fr = L->right + 0.5, ft = L->top - 0.5, fb = L->bottom + 0.5;
    gl_line(fl, ft, fr + 0.5, ft);
    gl_line(fl, fb, fr + 0.5, fb);
    gl_line(fl, ft, fl, fb + 0.5);
    gl_line(fr, ft, fr, fb + 0.5);
    for (int i = 0; i < L->ax.nt; i++) {
        double px = floor(tx(T, L->ax.t[i])) + 0.5;
        gl_line(px, fb, px, fb + L->ticklen);
    }
    for (int i = 0; i < L->ay.nt; i++) {
        double py = floor(L->bottom - (L->ay.t[i] - T->y0) * T->sy) + 0.5;
        gl_line(fl - L->ticklen, py, fl, py);
    }
    glEnd();
}

/* (5) An axis title: its text with the axis's 10^n suffix, fitted into maxw. */
static void axis_title(const layout *L, const char *title, const axis *a, int maxw, char *buf,
                       size_t len) {
    char t2[300], suffix[40] = "";
    if (a->exp10) exp_suffix(a->exp10, suffix, sizeof suffix);
    snprintf(t2, sizeof t2, "%s%s", title, suffix);
    fit_text(L->f, L->fs_lab, t2, maxw, buf, len);
}

/* (5) The text items of the axes, titles and marker labels (and "no data"), collected into
 * tl to be blended in after the read-back. */
static void collect_labels(text_list *tl, const layout *L, const xform *T, const render_spec *sp,
                           int any_data) {
    rt_font *f = L->f;
    const int W = L->W, H = L->H, is_db = sp->scale == RENDER_SCALE_DB;
    int asc, desc;
    line_metrics(L, L->fs_tick, &asc, &desc);
    for (int i = 0; i < L->ax.nt; i++) {
        int w = rt_text_width(f, L->fs_tick, L->ax.lab[i]);
        int px = iround(tx(T, L->ax.t[i])) - w / 2;
        px = imax(1, imin(W - w - 1, px));
        text_add(tl, L->fs_tick, px, L->bottom + L->ticklen + 2 + asc, 0, TEXT_RGB, L->ax.lab[i]);
    }
    for (int i = 0; i < L->ay.nt; i++) {
        int w = rt_text_width(f, L->fs_tick, L->ay.lab[i]);
        double py = L->bottom - (L->ay.t[i] - T->y0) * T->sy;
        text_add(tl, L->fs_tick, L->left - L->ticklen - 4 - w, iround(py + (asc - desc) / 2.0), 0,
                 TEXT_RGB, L->ay.lab[i]);
    }
    char buf[300];
    int a2, d2;
    { /* x title */
        const char *xt = sp->x_title                        ? sp->x_title
                         : sp->kind == RENDER_KIND_SPECTRUM ? "Frequency [Hz]"
                                                            : "Time [s]";
        axis_title(L, xt, &L->ax, W - 2 * L->pad, buf, sizeof buf);
        int w = rt_text_width(f, L->fs_lab, buf);
        line_metrics(L, L->fs_lab, &a2, &d2);
        int px = imax(L->pad, imin(W - L->pad - w, (L->left + L->right) / 2 - w / 2));
        text_add(tl, L->fs_lab, px, H - L->pad - d2, 0, TEXT_RGB, buf);
    }
    { /* y title, rotated */
        const char *yt = sp->y_title ? sp->y_title : is_db ? "Amplitude [dB]" : "Amplitude";
        axis_title(L, yt, &L->ay, H - 2 * L->pad, buf, sizeof buf);
        int w = rt_text_width(f, L->fs_lab, buf);
        line_metrics(L, L->fs_lab, &a2, &d2);
        int py = imin(H - L->pad, imax(L->pad + w, (L->top + L->bottom) / 2 + w / 2));
        text_add(tl, L->fs_lab, L->pad + a2, py, 1, TEXT_RGB, buf);
    }
    if (sp->title && *sp->title) {
        fit_text(f, L->fs_title, sp->title, W - 2 * L->pad, buf, sizeof buf);
        int w = rt_text_width(f, L->fs_title, buf);
        line_metrics(L, L->fs_title, &a2, &d2);
        int px = imax(L->pad, imin(W - L->pad - w, (L->left + L->right) / 2 - w / 2));
        text_add(tl, L->fs_title, px, L->pad + a2, 0, TEXT_RGB, buf);
    }
    if (L->band_rows > 0) {
        line_metrics(L, L->fs_mark, &a2, &d2);
        int rowh = a2 + d2 + 1;
        for (size_t i = 0; i < sp->nmarkers; i++) {
            if (L->mark_row[i] < 0) continue;
            const render_marker *m = &sp->markers[i];
            int w = rt_text_width(f, L->fs_mark, m->label);
            int px = iround(tx(T, m->x)) - w / 2;
            px = imax(L->pad, imin(W - L->pad - w, px));
            int base_y = L->top - 2 - d2 - L->mark_row[i] * rowh;
            text_add(tl, L->fs_mark, px, base_y, 0, MARK_TEXT_RGB, m->label);
        }
    }
    if (!any_data) {
        const char *msg = "no data";
        int w = rt_text_width(f, L->fs_lab, msg);
        text_add(tl, L->fs_lab, (L->left + L->right - w) / 2, (L->top + L->bottom) / 2, 0,
                 (render_rgb){120, 120, 120}, msg);
    }
}

/* (4, 5) The legend: a box in the plot corner the curves cross least (counted on a 4-pixel
 * occupancy grid), a line sample and the fitted label of each labelled series. */
static render_status draw_legend(text_list *tl, const layout *L, const series_data *sd,
                                 const vbuf *vb, size_t ns) {
    rt_font *f = L->f;
    const int pw = L->right - L->left, ph = L->bottom - L->top;
    size_t nleg = 0;
    int maxlw = 0;
    char leglab[RENDER_MAX_SERIES][256];
    for (size_t s = 0; s < ns; s++) {
        leglab[s][0] = 0;
        if (sd[s].label && *sd[s].label) {
            fit_text(f, L->fs_leg, sd[s].label, pw / 2, leglab[s], sizeof leglab[s]);
            maxlw = imax(maxlw, rt_text_width(f, L->fs_leg, leglab[s]));
            nleg++;
        }
    }
    if (nleg == 0) return RENDER_OK;
    int a2, d2;
    line_metrics(L, L->fs_leg, &a2, &d2);
    int rowh = a2 + d2 + 3, inpad = imax(4, L->base / 2), sample = iround(L->base * 2.2);
    int bw = inpad * 3 + sample + maxlw, bh = inpad * 2 + (int)nleg * rowh - 3;
    int inset = imax(6, L->base / 2);
    int gw = pw / 4 + 1, gh = ph / 4 + 1;
    unsigned char *grid = calloc((size_t)gw * (size_t)gh, 1);
    if (!grid) return RENDER_ENOMEM;
    for (size_t s = 0; s < ns; s++)
        occupancy(&vb[s], L, grid, gw, gh);
    int cx[4] = {L->right - inset - bw, L->left + inset, L->right - inset - bw, L->left + inset};
    int cy[4] = {L->top + inset, L->top + inset, L->bottom - inset - bh, L->bottom - inset - bh};
    int best = 0;
    long bestc = -1;
    for (int k = 0; k < 4; k++) {
        long c = 0;
        for (int gy = (cy[k] - L->top) / 4; gy <= (cy[k] + bh - L->top) / 4 && gy < gh; gy++)
            for (int gx = (cx[k] - L->left) / 4; gx <= (cx[k] + bw - L->left) / 4 && gx < gw; gx++)
                if (gx >= 0 && gy >= 0) c += grid[gy * gw + gx];
        if (bestc < 0 || c < bestc) {
            bestc = c;
            best = k;
        }
    }
    free(grid);
    int bx = cx[best], by = cy[best];
    glColor4f(1, 1, 1, 0.88f);
    gl_rect(bx, by, bx + bw, by + bh);
    glColor4f(0.6f, 0.6f, 0.6f, 1.0f);
    glBegin(GL_LINE_LOOP);
    glVertex2d(bx + 0.5, by + 0.5);
    glVertex2d(bx + bw - 0.5, by + 0.5);
    glVertex2d(bx + bw - 0.5, by + bh - 0.5);
    glVertex2d(bx + 0.5, by + bh - 0.5);
    glEnd();
    glEnable(GL_LINE_SMOOTH);
    glLineWidth(2.0f);
    int row = 0;
    for (size_t s = 0; s < ns; s++) {
        if (!leglab[s][0]) continue;
        int ty0 = by + inpad + row * rowh;
        double ly = ty0 + (a2 + d2) / 2.0;
        gl_rgb(sd[s].color, 1.0);
        glBegin(GL_LINES);
        gl_line(bx + inpad, ly, bx + inpad + sample, ly);
        glEnd();
        text_add(tl, L->fs_leg, bx + 2 * inpad + sample, ty0 + a2, 0, TEXT_RGB, leglab[s]);
        row++;
    }
    glDisable(GL_LINE_SMOOTH);
    glLineWidth(1.0f);
    return RENDER_OK;
}

/* (5) The frame read back from the bound framebuffer (bottom row first, as rgba is laid out;
 * glReadPixels waits for the drawing to finish), then the text blended in. */
static render_status read_back(const text_list *tl, rt_font *f, int W, int H, unsigned char *rgba,
                               char *err, size_t errlen) {
    if (atomic_exchange(&fail_next, 0)) { /* GL_INVALID_VALUE, left set as a failure would */
        glScissor(0, 0, -1, -1);
        rt_seterr(err, errlen, "GL error injected for a test");
        return RENDER_EGL;
    }
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadPixels(0, 0, W, H, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
    if (glGetError() != GL_NO_ERROR) {
        rt_seterr(err, errlen, "OpenGL reported an error while drawing");
        return RENDER_EGL;
    }
    for (size_t i = 0; i < tl->n; i++)
        rt_text_draw(f, tl->v[i].px, tl->v[i].s, rgba, W, H, tl->v[i].x, tl->v[i].y, tl->v[i].c,
                     tl->v[i].rot);
    return RENDER_OK;
}

render_status rp_draw(rt_font *f, const render_spec *sp, int W, int H, unsigned char *rgba,
                      char *err, size_t errlen) {
    series_data sd[RENDER_MAX_SERIES];
    vbuf vb[RENDER_MAX_SERIES];
    text_list tl = {0};
    memset(sd, 0, sizeof sd);
    memset(vb, 0, sizeof vb);
    const size_t ns = sp->nseries;
    double r[4]; /* x0, x1, y0, y1 */
    layout L;
    render_status st = prepare_data(sp, sd);
    if (st == RENDER_OK) st = find_ranges(sp, sd, r, err, errlen);
    if (st == RENDER_OK) st = lay_out(&L, f, sp, W, H, r, err, errlen);
    if (st != RENDER_OK) goto out;

    /* (3) curves: at most two vertices per pixel column */
    const double x0 = r[0], x1 = r[1], y0 = r[2], y1 = r[3];
    const int pw = L.right - L.left, ph = L.bottom - L.top;
    xform T = {x0,
               pw / (x1 - x0),
               y0,
               ph / (y1 - y0),
               L.bottom,
               L.left,
               L.top - 4.0 * ph,
               L.bottom + 4.0 * ph};
    int any_data = 0;
    for (size_t s = 0; s < ns; s++) {
        build_curve(&sd[s], &T, x0, x1, pw, &vb[s]);
        if (vb[s].oom) {
            st = RENDER_ENOMEM;
            goto out;
        }
        any_data |= vb[s].n > 0;
    }

    /* (4) GL, (5) text collected now and blended after the read-back */
    gl_begin(W, H);
    draw_grid_and_markers(&L, &T, sp, x0, x1);
    draw_curves(&L, sd, vb, ns);
    draw_frame(&L, &T);
    collect_labels(&tl, &L, &T, sp, any_data);
    st = draw_legend(&tl, &L, sd, vb, ns);
    if (st == RENDER_OK) st = read_back(&tl, f, W, H, rgba, err, errlen);

out:
    if (st == RENDER_ENOMEM) rt_seterr(err, errlen, "out of memory");
    for (size_t s = 0; s < ns; s++) {
        free(sd[s].ydb);
        vb_free(&vb[s]);
    }
    free(tl.v);
    return st;
}
