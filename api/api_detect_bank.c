/* api_detect_bank: the records' noise banks, kept between comparisons. A bank (K unit-noise
 * records: u - ubar and the band's analytic signal z_u, float32, 3 np each) depends only on
 * the role (base or job), the record's length and the envelope band's bins, and costs half
 * of a default comparison to make (1.3 million Gaussian deviates, 64 FFTs of 20 000 points);
 * the last bank of each role is kept. Banks are immutable once made; a reference count lets
 * a comparison keep using a bank that a newer one replaced meanwhile. The one mutex guards
 * the two slots and the counts only: making a bank runs outside it. */
#include "api_detect_internal.h"
#include <pthread.h>
#include <stdlib.h>

struct api_detect_rbank {
    int refs, role;
    size_t n, m, np, k1, k2;
    float *data;
};

static pthread_mutex_t bank_lock = PTHREAD_MUTEX_INITIALIZER;
static api_detect_rbank *slot[2];

static void bank_free(api_detect_rbank *b) {
    if (!b) return;
    free(b->data);
    free(b);
}

static int same(const api_detect_rbank *b, int role, const envtab *t) {
    return b && b->role == role && b->n == t->n && b->m == t->m && b->np == t->np &&
           b->k1 == t->k1 && b->k2 == t->k2;
}

static api_detect_rbank *bank_make(int role, const envtab *t, api_detect_plan *p) {
    api_detect_rbank *b = calloc(1, sizeof *b);
    double *x = malloc(t->n * sizeof *x);
    if (b) b->data = malloc((size_t)API_DETECT_DRAWS * 3 * t->np * sizeof *b->data);
    if (!b || !x || !b->data) {
        free(x);
        bank_free(b);
        return NULL;
    }
    b->role = role, b->n = t->n, b->m = t->m, b->np = t->np, b->k1 = t->k1, b->k2 = t->k2;
    const size_t np = t->np;
    for (int k = 0; k < API_DETECT_DRAWS; k++) {
        dt_rng r;
        dt_rng_seed(&r, API_DETECT_SEED ^ (uint64_t)role, 2000 + (uint64_t)k);
        for (size_t i = 0; i < t->n; i++)
            x[i] = dt_rng_gauss(&r);
        float *o = b->data + (size_t)k * 3 * np;
        api_detect_rec_parts(p, t, x, o, o + np, o + 2 * np);
    }
    free(x);
    return b;
}

const float *api_detect_rbank_get(int role, const envtab *t, api_detect_plan *p,
                                  api_detect_rbank **handle) {
    role = role ? 1 : 0;
    pthread_mutex_lock(&bank_lock);
    api_detect_rbank *b = slot[role];
    if (same(b, role, t))
        b->refs++;
    else
        b = NULL;
    pthread_mutex_unlock(&bank_lock);
    if (!b) {
        b = bank_make(role, t, p);
        if (!b) return NULL;
        b->refs = 2; /* the caller's and the slot's */
        pthread_mutex_lock(&bank_lock);
        api_detect_rbank *old = slot[role];
        slot[role] = b;
        const int drop = old && --old->refs == 0;
        pthread_mutex_unlock(&bank_lock);
        if (drop) bank_free(old);
    }
    *handle = b;
    return b->data;
}

void api_detect_rbank_put(api_detect_rbank *b) {
    if (!b) return;
    pthread_mutex_lock(&bank_lock);
    const int drop = --b->refs == 0;
    pthread_mutex_unlock(&bank_lock);
    if (drop) bank_free(b);
}
