/* Study table and ranking (design in api_study_data.h). */
#include "api_study_data.h"
#include "api_detect.h"
#include "api_study_rank.h"
#include "dt_stats.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const table_record[] = {"mean",  "rms",      "peak",     "p2p",
                                           "crest", "kurtosis", "skewness", "env_fp"};
static const char *const table_tsa[] = {
    "fm0", "fm4", "m6a", "m8a", "na4", "nb4", "er", "ser", "peak_angle_deg", "tooth"};
enum { NTABLE_REC = 8, NTABLE_TSA = 10, RANK_TSA = API_NTSA_IND - 1 /* not na4_star */ };

typedef struct {
    int signal, shaft;
    const char *name; /* static */
    int layout;       /* its place in api_indicator_vector */
} column;

typedef struct {
    char id[40], state[16];
    long long index;
} row;

struct api_study_data {
    const api_study *s;
    column *col;
    size_t ncol;
    row *rows;
    double *v; /* nrows x ncol */
    size_t nrows, cap;
    int sorted;
    int channels; /* the ranking's default signals: API_STUDY_RANK_MEASURED or _ALL (0: table) */
};

/* ---- column selection ---- */

static int find_signal(const char *name, size_t len) {
    const dt_signal_info *t = dt_signal_table();
    for (int i = 0; i < DT_NSIGNALS; i++)
        if (strlen(t[i].name) == len && !strncmp(t[i].name, name, len)) return i;
    return -1;
}

/* Index of name (len bytes) in list, or -1. */
static int find_name(const char *const *list, size_t n, const char *name, size_t len) {
    for (size_t i = 0; i < n; i++)
        if (strlen(list[i]) == len && !strncmp(list[i], name, len)) return (int)i;
    return -1;
}

/* One indicator token: "rms", "fm4" (both shafts), "pinion.fm4". Adds its (shaft, name)
 * pairs to want[]. 0, or -1 unknown. */
static int parse_indicator(const char *tok, size_t len, int ranking, int *nw, int wshaft[],
                           const char *wname[]) {
    const char *const *rec = ranking ? api_record_indicators : table_record;
    const char *const *tsa = ranking ? api_tsa_indicators : table_tsa;
    size_t nrec = ranking ? API_NRECORD_IND : NTABLE_REC, ntsa = ranking ? RANK_TSA : NTABLE_TSA;
    int shaft = -2; /* -2: either */
    for (int h = 0; h < DT_NSHAFTS; h++) {
        size_t l = strlen(dt_shaft_name(h));
        if (len > l + 1 && !strncmp(tok, dt_shaft_name(h), l) && tok[l] == '.') {
            shaft = h;
            tok += l + 1;
            len -= l + 1;
        }
    }
    int r = shaft == -2 ? find_name(rec, nrec, tok, len) : -1;
    if (r >= 0) {
        wshaft[*nw] = -1;
        wname[(*nw)++] = rec[r];
        return 0;
    }
    int t = find_name(tsa, ntsa, tok, len);
    if (t < 0) return -1;
    for (int h = 0; h < DT_NSHAFTS; h++)
        if (shaft == -2 || shaft == h) {
            wshaft[*nw] = h;
            wname[(*nw)++] = tsa[t];
        }
    return 0;
}

/* Place of (signal, shaft, name) in the indicator vector (names from the table lists). */
static int layout_of(int signal, int shaft, const char *name) {
    int k = shaft < 0 ? find_name(table_record, NTABLE_REC, name, strlen(name))
                      : find_name(table_tsa, NTABLE_TSA, name, strlen(name));
    if (k < 0) return -1;
    return signal * API_IND_PER_SIGNAL + (shaft < 0 ? k : NTABLE_REC + shaft * NTABLE_TSA + k);
}

void api_indicator_vector(const cJSON *summary, double *v) {
    const cJSON *ind = cJSON_GetObjectItemCaseSensitive(summary, "indicators");
    const dt_signal_info *tab = dt_signal_table();
    for (int s = 0; s < DT_NSIGNALS; s++) {
        double *o = v + s * API_IND_PER_SIGNAL;
        const cJSON *so = ind ? cJSON_GetObjectItemCaseSensitive(ind, tab[s].name) : NULL;
        for (int k = 0; k < NTABLE_REC; k++) {
            const cJSON *x = so ? cJSON_GetObjectItemCaseSensitive(so, table_record[k]) : NULL;
            o[k] = cJSON_IsNumber(x) ? x->valuedouble : NAN;
        }
        for (int h = 0; h < DT_NSHAFTS; h++) {
            /* an input has no TSA indicators (DIAGNOSTICS.md 1), whatever a summary stored
             * before that rule holds */
            const cJSON *ho = so && !dt_signal_is_input(s)
                                  ? cJSON_GetObjectItemCaseSensitive(so, dt_shaft_name(h))
                                  : NULL;
            for (int k = 0; k < NTABLE_TSA; k++) {
                const cJSON *x = ho ? cJSON_GetObjectItemCaseSensitive(ho, table_tsa[k]) : NULL;
                o[NTABLE_REC + h * NTABLE_TSA + k] = cJSON_IsNumber(x) ? x->valuedouble : NAN;
            }
        }
    }
}

api_study_data *api_study_data_new(const api_study *s, const char *signals, const char *indicators,
                                   int ranking, char *err, size_t errlen, int *oom) {
    *oom = 0;
    int sig[DT_NSIGNALS], nsig = 0;
    if (signals && *signals) {
        for (const char *p = signals; *p;) {
            size_t l = strcspn(p, ",");
            int k = find_signal(p, l);
            if (k < 0) {
                snprintf(err, errlen, "signals: unknown signal '%.*s'", (int)(l > 60 ? 60 : l), p);
                return NULL;
            }
            int dup = 0;
            for (int i = 0; i < nsig; i++)
                dup |= sig[i] == k;
            if (!dup) sig[nsig++] = k;
            p += l;
            if (*p == ',') p++;
        }
    } else {
        /* a ranking covers the channels a rig can measure unless asked for all */
        for (int i = 0; i < DT_NSIGNALS; i++)
            if (ranking != API_STUDY_RANK_MEASURED || api_signal_measured(i)) sig[nsig++] = i;
    }
    enum { MAXW = 2 * (NTABLE_REC + 2 * NTABLE_TSA) };
    int wshaft[MAXW], nw = 0;
    const char *wname[MAXW];
    if (indicators && *indicators) {
        for (const char *p = indicators; *p;) {
            size_t l = strcspn(p, ",");
            if (nw + 2 > MAXW || parse_indicator(p, l, ranking, &nw, wshaft, wname) != 0) {
                snprintf(err, errlen, "indicators: unknown %sindicator '%.*s'",
                         ranking ? "ranking " : "", (int)(l > 60 ? 60 : l), p);
                return NULL;
            }
            p += l;
            if (*p == ',') p++;
        }
    } else {
        size_t nrec = ranking ? API_NRECORD_IND : NTABLE_REC;
        size_t ntsa = ranking ? RANK_TSA : NTABLE_TSA;
        for (size_t i = 0; i < nrec; i++) {
            wshaft[nw] = -1;
            wname[nw++] = ranking ? api_record_indicators[i] : table_record[i];
        }
        for (int h = 0; h < DT_NSHAFTS; h++)
            for (size_t i = 0; i < ntsa; i++) {
                wshaft[nw] = h;
                wname[nw++] = ranking ? api_tsa_indicators[i] : table_tsa[i];
            }
    }
    api_study_data *d = calloc(1, sizeof *d);
    if (d) d->col = malloc((size_t)(nsig * nw) * sizeof *d->col);
    if (!d || !d->col) {
        free(d);
        *oom = 1;
        return NULL;
    }
    d->s = s;
    d->channels = ranking;
    for (int i = 0; i < nsig; i++)
        for (int k = 0; k < nw; k++) {
            int dup = 0;
            for (size_t c = 0; c < d->ncol; c++)
                dup |= d->col[c].signal == sig[i] && d->col[c].shaft == wshaft[k] &&
                       d->col[c].name == wname[k];
            if (!dup)
                d->col[d->ncol++] =
                    (column){sig[i], wshaft[k], wname[k], layout_of(sig[i], wshaft[k], wname[k])};
        }
    return d;
}

void api_study_data_free(api_study_data *d) {
    if (!d) return;
    free(d->col);
    free(d->rows);
    free(d->v);
    free(d);
}

size_t api_study_data_columns(const api_study_data *d) {
    return d->ncol;
}

void api_study_data_column(const api_study_data *d, size_t c, int *signal, int *shaft,
                           const char **name) {
    *signal = d->col[c].signal;
    *shaft = d->col[c].shaft;
    *name = d->col[c].name;
}

const char *api_study_data_channels(const api_study_data *d) {
    return d->channels == API_STUDY_RANK_ALL ? "all" : "measured";
}

const api_study *api_study_data_study(const api_study_data *d) {
    return d->s;
}

int api_study_data_add_vector(api_study_data *d, const char *id, const char *state, long long index,
                              const double *vec) {
    if (api_study_data_add_values(d, id, state, index, NULL)) return -1;
    api_study_data_pick(d, vec, d->v + (d->nrows - 1) * d->ncol);
    return 0;
}

int api_study_data_add_values(api_study_data *d, const char *id, const char *state, long long index,
                              const double *vals) {
    if (d->nrows == d->cap) {
        size_t cap = d->cap ? d->cap * 2 : 64;
        row *nr = realloc(d->rows, cap * sizeof *nr);
        if (!nr) return -1;
        d->rows = nr;
        double *nv = realloc(d->v, cap * (d->ncol ? d->ncol : 1) * sizeof *nv);
        if (!nv) return -1;
        d->v = nv;
        d->cap = cap;
    }
    row *r = &d->rows[d->nrows];
    snprintf(r->id, sizeof r->id, "%s", id);
    snprintf(r->state, sizeof r->state, "%s", state);
    r->index = index;
    double *v = d->v + d->nrows * d->ncol;
    for (size_t c = 0; c < d->ncol; c++)
        v[c] = vals ? vals[c] : NAN;
    d->nrows++;
    d->sorted = 0;
    return 0;
}

int api_study_data_add(api_study_data *d, const char *id, const char *state, long long index,
                       const cJSON *summary) {
    if (!summary) return api_study_data_add_vector(d, id, state, index, NULL);
    double *vec = malloc(API_IND_VECTOR * sizeof *vec);
    if (!vec) return -1;
    api_indicator_vector(summary, vec);
    int rc = api_study_data_add_vector(d, id, state, index, vec);
    free(vec);
    return rc;
}

/* ---- order: baseline first (replicate 0, 1, ...), then the design by index ---- */

static int row_key_cmp(long long a, long long b) {
    int ba = a < 0, bb = b < 0;
    if (ba != bb) return ba ? -1 : 1;
    long long ka = ba ? -a : a, kb = bb ? -b : b;
    return ka < kb ? -1 : ka > kb;
}

static void sort_rows(api_study_data *d) {
    if (d->sorted) return;
    /* insertion by index into a permutation, then apply (rows arrive nearly sorted) */
    size_t n = d->nrows;
    for (size_t i = 1; i < n; i++) {
        if (row_key_cmp(d->rows[i - 1].index, d->rows[i].index) <= 0) continue;
        /* out of order: a full sort with a permutation */
        size_t *perm = malloc(n * sizeof *perm);
        row *nr = malloc(n * sizeof *nr);
        double *nv = malloc(n * (d->ncol ? d->ncol : 1) * sizeof *nv);
        if (!perm || !nr || !nv) {
            free(perm), free(nr), free(nv);
            return; /* unsorted: still correct, only in arrival order */
        }
        for (size_t k = 0; k < n; k++)
            perm[k] = k;
        for (size_t a = 1; a < n; a++) { /* shell-free insertion on indices */
            size_t x = perm[a], b = a;
            while (b > 0 && row_key_cmp(d->rows[perm[b - 1]].index, d->rows[x].index) > 0) {
                perm[b] = perm[b - 1];
                b--;
            }
            perm[b] = x;
        }
        for (size_t k = 0; k < n; k++) {
            nr[k] = d->rows[perm[k]];
            memcpy(nv + k * d->ncol, d->v + perm[k] * d->ncol, d->ncol * sizeof *nv);
        }
        free(d->rows), free(d->v), free(perm);
        d->rows = nr;
        d->v = nv;
        d->cap = n;
        break;
    }
    d->sorted = 1;
}

/* ---- table ---- */

static void column_name(const column *k, char *buf, size_t len) {
    const char *sig = dt_signal_table()[k->signal].name;
    if (k->shaft < 0)
        snprintf(buf, len, "%s.%s", sig, k->name);
    else
        snprintf(buf, len, "%s.%s.%s", sig, dt_shaft_name(k->shaft), k->name);
}

typedef api_text buf;

static void put(buf *b, const char *s, size_t n) {
    if (b->oom) return;
    if (b->len + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (b->len + n + 1 > cap)
            cap *= 2;
        char *np = realloc(b->p, cap);
        if (!np) {
            b->oom = 1;
            return;
        }
        b->p = np;
        b->cap = cap;
    }
    memcpy(b->p + b->len, s, n);
    b->len += n;
    b->p[b->len] = 0;
}

static void puts_(buf *b, const char *s) {
    put(b, s, strlen(s));
}

void api_text_put(api_text *t, const char *s, size_t n) {
    put(t, s, n);
}

static void put_num(buf *b, double v, int json) {
    if (!isfinite(v)) {
        if (json) puts_(b, "null");
        return;
    }
    char t[API_FMT_BUF];
    int n = api_fmt_double(t, v);
    put(b, t, (size_t)n);
}

/* A string cell: CSV quoted when it holds a comma, quote or line break; JSON escaped. */
static void put_str(buf *b, const char *s, int json) {
    if (json) {
        char *e = NULL;
        cJSON *j = cJSON_CreateString(s);
        if (j) e = cJSON_PrintUnformatted(j);
        cJSON_Delete(j);
        if (!e) {
            b->oom = 1;
            return;
        }
        puts_(b, e);
        free(e);
        return;
    }
    if (!strpbrk(s, ",\"\r\n")) {
        puts_(b, s);
        return;
    }
    put(b, "\"", 1);
    for (const char *p = s; *p; p++) {
        if (*p == '"') put(b, "\"", 1);
        put(b, p, 1);
    }
    put(b, "\"", 1);
}

/* Factor i's value at a row (index): number or string into the buffer; a baseline's row has
 * its combination's values outside params.defects. and none under it. */
static void put_factor(buf *b, const api_study_data *d, long long index, size_t i, int json) {
    const size_t reps = api_study_replicates(d->s);
    if (index < 0 && api_study_factor_defect(d->s, i)) {
        if (json) puts_(b, "null");
        return;
    }
    size_t p = index < 0 ? api_study_combination_point(d->s, (size_t)(-1 - index) / reps)
                         : (size_t)index / reps;
    if (api_study_factor_numeric(d->s, i)) {
        put_num(b, api_study_value_number(d->s, p, i), json);
        return;
    }
    cJSON *v = api_study_value(d->s, p, i);
    put_str(b, cJSON_IsString(v) ? v->valuestring : "", json);
    cJSON_Delete(v);
}

void api_study_table_head(const api_study_data *d, int json, api_text *b) {
    const size_t nf = api_study_nfactors(d->s);
    char name[160];
    puts_(b, json
                 ? "{\"columns\":[\"job\",\"state\",\"baseline\",\"replicate\",\"matched_baseline\""
                 : "job,state,baseline,replicate,matched_baseline");
    for (size_t i = 0; i < nf; i++) {
        put(b, ",", 1);
        put_str(b, api_study_factor_path(d->s, i), json);
    }
    for (size_t c = 0; c < d->ncol; c++) {
        column_name(&d->col[c], name, sizeof name);
        put(b, ",", 1);
        put_str(b, name, json);
    }
    puts_(b, json ? "],\"index\":[" : "\r\n");
}

void api_study_table_index(int json, size_t from, size_t to, api_text *b) {
    for (size_t r = from; json && r < to && !b->oom; r++) {
        char t[32];
        snprintf(t, sizeof t, "%s%zu", r ? "," : "", r);
        puts_(b, t);
    }
}

void api_study_table_middle(int json, api_text *b) {
    if (json) puts_(b, "],\"data\":[");
}

void api_study_table_row(const api_study_data *d, int json, size_t r, const char *id,
                         const char *state, long long index, const double *v, api_text *b) {
    const size_t nf = api_study_nfactors(d->s), reps = api_study_replicates(d->s);
    if (json) puts_(b, r ? ",[" : "[");
    put_str(b, id, json);
    put(b, ",", 1);
    put_str(b, state, json);
    puts_(b, index < 0 ? ",1," : ",0,");
    long long rep = index < 0 ? (-1 - index) % (long long)reps : index % (long long)reps;
    if (reps > 1)
        put_num(b, (double)(rep + 1), json);
    else if (json)
        puts_(b, "null");
    /* the matched baseline: the row's combination (a baseline's own) */
    size_t comb =
        index < 0 ? (size_t)(-1 - index) / reps : api_study_matched(d->s, (size_t)index / reps);
    put(b, ",", 1);
    put_num(b, (double)comb, json);
    for (size_t i = 0; i < nf; i++) {
        put(b, ",", 1);
        put_factor(b, d, index, i, json);
    }
    for (size_t c = 0; c < d->ncol; c++) {
        put(b, ",", 1);
        put_num(b, v[c], json);
    }
    puts_(b, json ? "]" : "\r\n");
}

void api_study_table_tail(int json, api_text *b) {
    if (json) puts_(b, "]}");
}

void api_study_data_pick(const api_study_data *d, const double *vec, double *v) {
    for (size_t c = 0; c < d->ncol; c++)
        v[c] = vec && d->col[c].layout >= 0 ? vec[d->col[c].layout] : NAN;
}

static char *table(api_study_data *d, int json, size_t *len) {
    sort_rows(d);
    buf b = {0};
    api_study_table_head(d, json, &b);
    api_study_table_index(json, 0, d->nrows, &b);
    api_study_table_middle(json, &b);
    for (size_t r = 0; r < d->nrows && !b.oom; r++) {
        const row *w = &d->rows[r];
        api_study_table_row(d, json, r, w->id, w->state, w->index, d->v + r * d->ncol, &b);
    }
    api_study_table_tail(json, &b);
    if (b.oom) {
        free(b.p);
        return NULL;
    }
    if (!b.p) puts_(&b, "");
    *len = b.len;
    return b.p;
}

char *api_study_data_csv(const api_study_data *d, size_t *len) {
    return table((api_study_data *)d, 0, len);
}
char *api_study_data_json(const api_study_data *d, size_t *len) {
    return table((api_study_data *)d, 1, len);
}

/* ---- ranking: api_study_rank over the rows held ---- */

cJSON *api_study_data_ranking(const api_study_data *dc, const char *study_id, size_t top) {
    api_study_data *d = (api_study_data *)dc;
    sort_rows(d);
    api_study_rank *k = api_study_rank_new(d);
    cJSON *root = k ? api_study_rank_head(k, study_id) : NULL;
    int ok = root != NULL;
    for (size_t r = 0; r < d->nrows && ok; r++)
        ok = api_study_rank_add(k, d->rows[r].index, d->v + r * d->ncol) == 0;
    size_t shown = ok ? api_study_rank_finish(k, top) : SIZE_MAX;
    cJSON *xa = shown != SIZE_MAX ? cJSON_AddArrayToObject(root, "x") : NULL;
    ok = xa != NULL;
    for (size_t p = 0; p < api_study_rank_points(k) && ok; p++) {
        cJSON *x = api_study_rank_x(k, p);
        ok = x && cJSON_AddItemToArray(xa, x);
    }
    cJSON *ra = ok && cJSON_AddStringToObject(root, "sort", api_study_rank_sort)
                    ? cJSON_AddArrayToObject(root, "ranking")
                    : NULL;
    ok = ra != NULL;
    for (size_t first = 0, gn; ok && first < shown; first += gn) {
        gn = api_study_rank_group(k, first);
        ok = gn != SIZE_MAX;
        for (size_t r = 0; r < d->nrows && ok; r++)
            api_study_rank_group_add(k, d->rows[r].index, d->v + r * d->ncol);
        for (size_t e = first; ok && e < first + gn; e++) {
            cJSON *o = api_study_rank_entry(k, e);
            ok = o && cJSON_AddItemToArray(ra, o);
        }
    }
    api_study_rank_free(k);
    if (!ok) {
        cJSON_Delete(root);
        return NULL;
    }
    return root;
}

/* ---- curves ---- */

int api_study_factor_index(const api_study *s, const char *path) {
    for (size_t i = 0; i < api_study_nfactors(s); i++)
        if (!strcmp(api_study_factor_path(s, i), path)) return (int)i;
    return -1;
}

/* The text of factor i at point p (number or string). */
static void level_text(const api_study *s, size_t p, size_t i, char out[64]) {
    if (api_study_factor_numeric(s, i)) {
        char t[API_FMT_BUF];
        api_fmt_double(t, api_study_value_number(s, p, i));
        snprintf(out, 64, "%s", t);
        return;
    }
    cJSON *v = api_study_value(s, p, i);
    snprintf(out, 64, "%s", cJSON_IsString(v) ? v->valuestring : "");
    cJSON_Delete(v);
}

int api_study_data_curves(const api_study_data *d, const char *colname, int xf, int group,
                          size_t max_curves, size_t npoints_max, double *xs, double *ys,
                          size_t *npts, char (*labels)[64], double *baseline) {
    size_t c = SIZE_MAX;
    char name[160];
    for (size_t k = 0; k < d->ncol && c == SIZE_MAX; k++) {
        column_name(&d->col[k], name, sizeof name);
        if (!strcmp(name, colname)) c = k;
    }
    if (c == SIZE_MAX) return -1;
    const api_study *s = d->s;
    const size_t reps = api_study_replicates(s), nc = d->ncol;
    double bsum = 0;
    size_t bn = 0;
    size_t ncur = 0;
    /* per curve and x: sum and count; curves found in row order */
    double *cnt = calloc(max_curves * npoints_max + 1, sizeof *cnt);
    if (!cnt) return 0;
    for (size_t r = 0; r < d->nrows; r++) {
        const row *w = &d->rows[r];
        double v = d->v[r * nc + c];
        if (!isfinite(v)) continue;
        if (w->index < 0) {
            bsum += v, bn++;
            continue;
        }
        size_t p = (size_t)w->index / reps;
        char lev[64] = "";
        if (group >= 0) level_text(s, p, (size_t)group, lev);
        size_t g = 0;
        while (g < ncur && strcmp(labels[g], lev))
            g++;
        if (g == ncur) {
            if (ncur == max_curves) continue;
            snprintf(labels[ncur], 64, "%s", lev);
            npts[ncur++] = 0;
        }
        double xv = api_study_value_number(s, p, (size_t)xf);
        double *gx = xs + g * npoints_max, *gy = ys + g * npoints_max, *gc = cnt + g * npoints_max;
        size_t k = 0;
        while (k < npts[g] && gx[k] < xv)
            k++;
        if (k < npts[g] && gx[k] == xv) {
            gy[k] += v;
            gc[k] += 1;
            continue;
        }
        if (npts[g] == npoints_max) continue;
        memmove(gx + k + 1, gx + k, (npts[g] - k) * sizeof *gx);
        memmove(gy + k + 1, gy + k, (npts[g] - k) * sizeof *gy);
        memmove(gc + k + 1, gc + k, (npts[g] - k) * sizeof *gc);
        gx[k] = xv, gy[k] = v, gc[k] = 1;
        npts[g]++;
    }
    for (size_t g = 0; g < ncur; g++)
        for (size_t k = 0; k < npts[g]; k++)
            ys[g * npoints_max + k] /= cnt[g * npoints_max + k];
    free(cnt);
    *baseline = bn ? bsum / (double)bn : NAN;
    return (int)ncur;
}
