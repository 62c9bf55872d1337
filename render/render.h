/* render: arrays in, PNG bytes out.
 *
 * A plot spec (title, axes, up to RENDER_MAX_SERIES curves, optional markers) is drawn with
 * OpenGL 1.x into an OSMesa buffer, text is rasterised with FreeType (DejaVu Sans) and blended
 * in, and the frame is encoded with libpng. The module knows nothing of jobs, HTTP or files
 * beyond the font it loads.
 *
 * Threads: OSMesa contexts belong to one thread, so rendering happens on a small pool of
 * render threads that each own a context, a FreeType face and a glyph cache. render_plot()
 * may be called from any number of threads at once: it validates the spec, queues the
 * request and blocks until a render thread has produced the PNG. The pool starts on the first
 * render_plot() (or explicitly with render_init()) and stops with render_shutdown().
 *
 * A separate, thread-safe LRU cache (render_cache_*) keeps recent PNGs under a caller-chosen
 * key, bounded both in bytes and in entries. The renderer never consults it by itself.
 *
 * A spec zero-initialised ({0}) is valid and means: kind time, linear scale, 1200x600,
 * x range from the data, y range from the data (padded to round ticks), default axis titles.
 */
#ifndef DT_RENDER_H
#define DT_RENDER_H
#include <stddef.h>

typedef enum {
    RENDER_OK = 0,
    RENDER_EINVAL,    /* the spec is invalid (detail in the error buffer) */
    RENDER_ENOMEM,    /* out of memory */
    RENDER_EGL,       /* OSMesa/OpenGL context could not be created or used */
    RENDER_EFONT,     /* the font could not be loaded */
    RENDER_EPNG,      /* libpng failed to encode */
    RENDER_ESHUTDOWN, /* render_shutdown() is in progress */
} render_status;

/* Static English text for a status code; never NULL. */
const char *render_strerror(render_status st);

typedef enum { RENDER_KIND_TIME = 0, RENDER_KIND_SPECTRUM = 1 } render_kind;

/* RENDER_SCALE_DB: the y axis is in dB. If the spec's y_is_db is 0 the renderer converts
 * each y to 20*log10(|y|) (dB re 1 unit of the signal; zeros become -inf and sit on the
 * floor); if y_is_db is 1 the values are taken as dB already. */
typedef enum { RENDER_SCALE_LINEAR = 0, RENDER_SCALE_DB = 1 } render_scale;

typedef struct {
    unsigned char r, g, b;
} render_rgb;

/* The paper's colours: healthy in blue, defective in red. */
#define RENDER_BLUE ((render_rgb){0, 70, 220})
#define RENDER_RED ((render_rgb){220, 30, 30})

#define RENDER_MAX_SERIES 8
#define RENDER_MAX_MARKERS 64
#define RENDER_WIDTH_MIN 200
#define RENDER_WIDTH_MAX 4000
#define RENDER_HEIGHT_MIN 150
#define RENDER_HEIGHT_MAX 3000
#define RENDER_DEFAULT_WIDTH 1200
#define RENDER_DEFAULT_HEIGHT 600

/* One curve. x must be non-decreasing (time, frequency) for the per-pixel min/max
 * decimation; unsorted x is drawn point by point. NaN/inf samples break the line.
 * All pointers are borrowed for the duration of the call. */
typedef struct {
    const double *x, *y;
    size_t n;
    const char *label; /* legend text; NULL or "" keeps it out of the legend */
    render_rgb color;  /* {0,0,0} picks the palette: blue, red, green, orange, ... */
} render_series;

/* A vertical marker line (e.g. a kinematic frequency) with an optional label ("fm",
 * "2fm", "fm+fp", "fe"). Markers outside the x range are skipped; labels that would
 * overlap are stacked on a second row or dropped (the line is still drawn). */
typedef struct {
    double x;
    const char *label;
} render_marker;

typedef struct {
    const char *title;   /* NULL: no title */
    render_kind kind;    /* only picks default axis titles */
    const char *x_title; /* with unit, e.g. "Time [s]"; NULL: "Time [s]" / "Frequency [Hz]" */
    const char *y_title; /* with unit; NULL: "Amplitude" (+ " [dB]" on a dB scale) */
    render_scale scale;
    int y_is_db;       /* RENDER_SCALE_DB only: 1 = y already in dB, 0 = convert */
    double db_range;   /* dB scale, auto y range: show at most this many dB below the top
                          (0: 120 dB) */
    int width, height; /* pixels; 0 = default; must lie within the RENDER_*_MIN/MAX bounds */
    const render_series *series;
    size_t nseries;  /* 0..RENDER_MAX_SERIES; 2 for a healthy/defective comparison */
    int has_x_range; /* 1: show x_from..x_to (seconds or Hz) instead of the data's extent */
    double x_from, x_to;
    int has_y_range; /* 1: show y_min..y_max (in dB on a dB scale) exactly */
    double y_min, y_max;
    const render_marker *markers;
    size_t nmarkers; /* 0..RENDER_MAX_MARKERS */
    /* 1: shade the x interval [shade_from, shade_to] (clipped to the x range) light grey under
     * the grid and curves, e.g. an anti-alias filter's transition band; 0: none */
    int has_shade;
    double shade_from, shade_to;
} render_spec;

typedef struct {
    int threads;           /* render threads (each owns an OSMesa context); 0: min(cores, 4) */
    const char *font_path; /* NULL: /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf */
} render_config;

/* Starts the render threads now with cfg (NULL: defaults); optional, render_plot() starts
 * them with defaults on first use. Fails with RENDER_EINVAL if already started. */
render_status render_init(const render_config *cfg, char *err, size_t errlen);

/* Renders spec to a PNG. On success *png is new memory (free with render_free()) of *len
 * bytes; on failure *png is NULL and a message goes into err (errlen bytes, may be 0).
 * Thread-safe; blocks until done. */
render_status render_plot(const render_spec *spec, unsigned char **png, size_t *len, char *err,
                          size_t errlen);

/* Frees a PNG from render_plot() or render_cache_get(); NULL is a no-op. */
void render_free(unsigned char *png);

/* Stops the render threads (after the queued requests are done), destroys their contexts,
 * frees the font and empties the cache. Call at exit; rendering again restarts the pool. */
void render_shutdown(void);

/* ---- LRU cache of PNGs, keyed by a caller-given string (e.g. the request's canonical URL).
 * Thread-safe. Defaults: 32 MiB and 256 entries. */

/* Stores a copy of png[0..len) under key (copied), replacing an older entry and evicting the
 * least recently used ones to stay within bounds. An item larger than the byte bound is not
 * stored (RENDER_OK all the same). RENDER_ENOMEM if the copy fails. */
render_status render_cache_put(const char *key, const unsigned char *png, size_t len);

/* Looks key up: on a hit returns 1 and *png = new memory (a copy; free with render_free()),
 * *len its size, and marks the entry most recently used; on a miss returns 0, *png = NULL. */
int render_cache_get(const char *key, unsigned char **png, size_t *len);

/* Sets the bounds (0 keeps a bound unchanged) and evicts down to them at once. */
void render_cache_set_limits(size_t max_bytes, size_t max_entries);

/* Current content and hit/miss counters (any pointer may be NULL). */
void render_cache_stats(size_t *entries, size_t *bytes, unsigned long *hits, unsigned long *misses);

/* Drops every entry (counters are kept). */
void render_cache_clear(void);

#endif
