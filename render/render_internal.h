/* Internal interfaces of render/: the text layer (text.c), the plot drawer (plot.c) and the
 * PNG cache (cache.c). Nothing here is public; the pool in render.c ties them together. */
#ifndef DT_RENDER_INTERNAL_H
#define DT_RENDER_INTERNAL_H
#include <stddef.h>

#include "render.h"

/* ---- text.c: one rt_font per render thread (FreeType is not shared between threads). */
typedef struct rt_font rt_font;

/* Opens a face on font bytes that stay alive (borrowed) until rt_font_close(). Returns NULL
 * with a message in err on failure. Returns new memory; free with rt_font_close(). */
rt_font *rt_font_open(const unsigned char *data, size_t len, char *err, size_t errlen);
void rt_font_close(rt_font *f);

/* Line metrics of size px: ascent and descent (both >= 0) in pixels. */
void rt_font_metrics(rt_font *f, int px, int *ascent, int *descent);

/* Advance width of UTF-8 text s at size px, in pixels. */
int rt_text_width(rt_font *f, int px, const char *s);

/* Blends UTF-8 text s in colour rgb into an RGBA frame of w x h stored bottom-up (OSMesa).
 * (x, y) is the pen's start on the baseline in top-down pixel coordinates. rotate = 1 draws
 * it rotated 90 degrees counter-clockwise (reading upward from (x, y)). */
void rt_text_draw(rt_font *f, int px, const char *s, unsigned char *rgba, int w, int h, int x,
                  int y, render_rgb rgb, int rotate);

/* ---- plot.c */
/* Draws spec (validated, width/height resolved to w, h) with GL into the framebuffer bound in
 * the current context (at least w x h), reads its w x h corner into rgba (bottom row first),
 * then blends the text into rgba. */
render_status rp_draw(rt_font *f, const render_spec *spec, int w, int h, unsigned char *rgba,
                      char *err, size_t errlen);

/* For tests: the next rp_draw (on any thread) fails with RENDER_EGL and leaves a GL error
 * flag set, as a draw gone wrong in GL would, so its render thread's recovery is checked. */
void rp_fail_next_draw(void);

/* ---- cache.c */
void rc_cache_free_all(void);

/* snprintf into err if there is room. */
void rt_seterr(char *err, size_t errlen, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
#endif
