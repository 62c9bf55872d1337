/* api_detect_bank: the noise banks of api_detect, kept between comparisons. A bank (K draws
 * of unit noise: for a record u - ubar and the band's analytic signal z_u, float32; for a
 * shaft's TSA the noise's parts, api_detect.c's comps) depends only on what its key holds
 * (the role, base or job, the lengths, the band's bins or the TSA's masks), and making them
 * was half of a default comparison (1.3 million Gaussian deviates, 64 FFTs of 20 000 points
 * for the records). The last bank of each slot (a role and a kind, a shaft) is kept. Banks
 * are immutable once made; a reference count lets a comparison keep using a bank that a
 * newer one replaced meanwhile. The one mutex guards the slots and the counts only: making
 * a bank runs outside it. */
#include "api_detect_internal.h"
#include <pthread.h>
#include <stdlib.h>

struct api_detect_bank {
    int refs;
    api_detect_bank_key key;
    void *data; /* malloc'd by the maker, free()d here */
};

static pthread_mutex_t bank_lock = PTHREAD_MUTEX_INITIALIZER;
static api_detect_bank *slots[API_DETECT_BANK_SLOTS];

static void bank_free(api_detect_bank *b) {
    if (!b) return;
    free(b->data);
    free(b);
}

const void *api_detect_bank_get(int slot, const api_detect_bank_key *key, void *(*make)(void *ctx),
                                void *ctx, api_detect_bank **handle) {
    *handle = NULL;
    if (slot < 0 || slot >= API_DETECT_BANK_SLOTS) return NULL;
    pthread_mutex_lock(&bank_lock);
    api_detect_bank *b = slots[slot];
    if (b && !memcmp(&b->key, key, sizeof *key))
        b->refs++;
    else
        b = NULL;
    pthread_mutex_unlock(&bank_lock);
    if (!b) {
        b = calloc(1, sizeof *b);
        if (b) b->data = make(ctx);
        if (!b || !b->data) {
            free(b);
            return NULL;
        }
        b->key = *key;
        b->refs = 2; /* the caller's and the slot's */
        pthread_mutex_lock(&bank_lock);
        api_detect_bank *old = slots[slot];
        slots[slot] = b;
        const int drop = old && --old->refs == 0;
        pthread_mutex_unlock(&bank_lock);
        if (drop) bank_free(old);
    }
    *handle = b;
    return b->data;
}

void api_detect_bank_put(api_detect_bank *b) {
    if (!b) return;
    pthread_mutex_lock(&bank_lock);
    const int drop = --b->refs == 0;
    pthread_mutex_unlock(&bank_lock);
    if (drop) bank_free(b);
}
