/* text.c: real glyphs from FreeType, blended into the finished frame.
 *
 * Each render thread owns one rt_font: its own FT_Library and FT_Face (FreeType objects must
 * not be shared between threads) over font bytes loaded once and shared read-only. Glyphs are
 * rendered to 8-bit coverage (light hinting) on first use and cached per pixel size: an array
 * for ASCII and a small list for the rest (Greek letters, superscripts, the ellipsis). Text is
 * drawn after the frame is read back, by alpha-blending the coverage into it on the CPU, which
 * keeps glyph edges exact and allows the rotated y-axis title without textures.
 */
#include <ft2build.h>
#include FT_FREETYPE_H
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render_internal.h"

#define RT_PX_MIN 6
#define RT_PX_MAX 64

typedef struct {
    uint32_t cp;
    int loaded;
    int w, h, left, top, adv;
    unsigned char *bm; /* w*h coverage, rows top-down */
} rt_glyph;

typedef struct {
    int ascent, descent;
    rt_glyph ascii[128];
    rt_glyph *extra;
    size_t nextra, capextra;
} rt_size;

struct rt_font {
    FT_Library lib;
    FT_Face face;
    int cur_px;
    rt_size *sizes[RT_PX_MAX + 1];
};

void rt_seterr(char *err, size_t errlen, const char *fmt, ...) {
    if (!err || errlen == 0) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

rt_font *rt_font_open(const unsigned char *data, size_t len, char *err, size_t errlen) {
    rt_font *f = calloc(1, sizeof *f);
    if (!f) {
        rt_seterr(err, errlen, "out of memory");
        return NULL;
    }
    if (FT_Init_FreeType(&f->lib)) {
        rt_seterr(err, errlen, "FT_Init_FreeType failed");
        free(f);
        return NULL;
    }
    if (FT_New_Memory_Face(f->lib, data, (FT_Long)len, 0, &f->face)) {
        rt_seterr(err, errlen, "FreeType cannot read the font");
        FT_Done_FreeType(f->lib);
        free(f);
        return NULL;
    }
    return f;
}

static void size_free(rt_size *s) {
    if (!s) return;
    for (int i = 0; i < 128; i++)
        free(s->ascii[i].bm);
    for (size_t i = 0; i < s->nextra; i++)
        free(s->extra[i].bm);
    free(s->extra);
    free(s);
}

void rt_font_close(rt_font *f) {
    if (!f) return;
    for (int i = 0; i <= RT_PX_MAX; i++)
        size_free(f->sizes[i]);
    FT_Done_Face(f->face);
    FT_Done_FreeType(f->lib);
    free(f);
}

static int clamp_px(int px) {
    return px < RT_PX_MIN ? RT_PX_MIN : px > RT_PX_MAX ? RT_PX_MAX : px;
}

static void set_px(rt_font *f, int px) {
    if (f->cur_px != px) {
        FT_Set_Pixel_Sizes(f->face, 0, (FT_UInt)px);
        f->cur_px = px;
    }
}

static rt_size *get_size(rt_font *f, int px) {
    rt_size *s = f->sizes[px];
    if (s) return s;
    s = calloc(1, sizeof *s);
    if (!s) return NULL;
    set_px(f, px);
    s->ascent = (int)((f->face->size->metrics.ascender + 63) >> 6);
    s->descent = (int)((-f->face->size->metrics.descender + 63) >> 6);
    f->sizes[px] = s;
    return s;
}

static void load_glyph(rt_font *f, int px, rt_glyph *g) {
    g->loaded = 1;
    set_px(f, px);
    if (FT_Load_Char(f->face, g->cp, FT_LOAD_RENDER | FT_LOAD_TARGET_LIGHT))
        return; /* leaves an empty glyph */
    FT_GlyphSlot sl = f->face->glyph;
    g->adv = (int)((sl->advance.x + 32) >> 6);
    g->left = sl->bitmap_left;
    g->top = sl->bitmap_top;
    FT_Bitmap *b = &sl->bitmap;
    if (b->pixel_mode != FT_PIXEL_MODE_GRAY || b->width == 0 || b->rows == 0) return;
    g->w = (int)b->width;
    g->h = (int)b->rows;
    g->bm = malloc((size_t)g->w * (size_t)g->h);
    if (!g->bm) {
        g->w = g->h = 0;
        return;
    }
    for (int r = 0; r < g->h; r++)
        memcpy(g->bm + (size_t)r * (size_t)g->w, b->buffer + (ptrdiff_t)r * b->pitch, (size_t)g->w);
}

static const rt_glyph *get_glyph(rt_font *f, int px, uint32_t cp) {
    static const rt_glyph empty = {0};
    rt_size *s = get_size(f, px);
    if (!s) return &empty;
    rt_glyph *g = NULL;
    if (cp < 128) {
        g = &s->ascii[cp];
        g->cp = cp;
    } else {
        for (size_t i = 0; i < s->nextra; i++)
            if (s->extra[i].cp == cp) return &s->extra[i];
        if (s->nextra == s->capextra) {
            size_t cap = s->capextra ? 2 * s->capextra : 16;
            rt_glyph *n = realloc(s->extra, cap * sizeof *n);
            if (!n) return &empty;
            s->extra = n;
            s->capextra = cap;
        }
        g = &s->extra[s->nextra++];
        memset(g, 0, sizeof *g);
        g->cp = cp;
    }
    if (!g->loaded) load_glyph(f, px, g);
    return g;
}

/* Decodes one UTF-8 code point; malformed input gives U+FFFD and advances one byte. */
static uint32_t utf8_next(const char **ps) {
    const unsigned char *s = (const unsigned char *)*ps;
    uint32_t c = s[0];
    int n = c < 0x80             ? 0
            : (c & 0xE0) == 0xC0 ? 1
            : (c & 0xF0) == 0xE0 ? 2
            : (c & 0xF8) == 0xF0 ? 3
                                 : -1;
    if (n < 0) {
        *ps += 1;
        return 0xFFFD;
    }
    if (n == 0) {
        *ps += 1;
        return c;
    }
    c &= (uint32_t)(0x3F >> n);
    for (int i = 1; i <= n; i++) {
        if ((s[i] & 0xC0) != 0x80) {
            *ps += 1;
            return 0xFFFD;
        }
        c = (c << 6) | (s[i] & 0x3Fu);
    }
    *ps += n + 1;
    return c;
}

void rt_font_metrics(rt_font *f, int px, int *ascent, int *descent) {
    rt_size *s = get_size(f, clamp_px(px));
    *ascent = s ? s->ascent : px;
    *descent = s ? s->descent : px / 4;
}

int rt_text_width(rt_font *f, int px, const char *s) {
    px = clamp_px(px);
    int w = 0;
    while (s && *s)
        w += get_glyph(f, px, utf8_next(&s))->adv;
    return w;
}

static void blend(unsigned char *rgba, int w, int h, int x, int y, unsigned a, render_rgb c) {
    if (x < 0 || y < 0 || x >= w || y >= h || a == 0) return;
    unsigned char *p = rgba + ((size_t)(h - 1 - y) * (size_t)w + (size_t)x) * 4;
    unsigned inv = 255 - a;
    p[0] = (unsigned char)((c.r * a + p[0] * inv + 127) / 255);
    p[1] = (unsigned char)((c.g * a + p[1] * inv + 127) / 255);
    p[2] = (unsigned char)((c.b * a + p[2] * inv + 127) / 255);
}

void rt_text_draw(rt_font *f, int px, const char *s, unsigned char *rgba, int w, int h, int x,
                  int y, render_rgb rgb, int rotate) {
    px = clamp_px(px);
    int pen = 0;
    while (s && *s) {
        const rt_glyph *g = get_glyph(f, px, utf8_next(&s));
        for (int r = 0; r < g->h; r++)
            for (int c = 0; c < g->w; c++) {
                unsigned a = g->bm[(size_t)r * (size_t)g->w + (size_t)c];
                if (!a) continue;
                if (rotate)
                    blend(rgba, w, h, x - g->top + r, y - (pen + g->left + c), a, rgb);
                else
                    blend(rgba, w, h, x + pen + g->left + c, y - g->top + r, a, rgb);
            }
        pen += g->adv;
    }
}
