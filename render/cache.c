/* cache.c: LRU cache of rendered PNGs, keyed by a caller-given string.
 *
 * One mutex guards everything. Entries sit in a chained hash table (FNV-1a, 1024 buckets) for
 * lookup and on a doubly linked list in recency order (head = most recent) for eviction.
 * put and get copy the bytes, so no caller ever holds memory the cache may free. Bounds are
 * enforced on every put and on set_limits: the tail is evicted until both the byte and the
 * entry bound hold.
 */
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "render_internal.h"

#define NBUCKETS 1024

typedef struct entry {
    char *key;
    unsigned char *data;
    size_t len;
    uint32_t hash;
    struct entry *hnext;       /* bucket chain */
    struct entry *prev, *next; /* recency list */
} entry;

static struct {
    pthread_mutex_t mu;
    entry *bucket[NBUCKETS];
    entry *head, *tail;
    size_t entries, bytes, max_bytes, max_entries;
    unsigned long hits, misses;
} C = {.mu = PTHREAD_MUTEX_INITIALIZER, .max_bytes = 32u << 20, .max_entries = 256};

static uint32_t fnv1a(const char *s) {
    uint32_t h = 2166136261u;
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return h;
}

static void list_unlink(entry *e) {
    if (e->prev)
        e->prev->next = e->next;
    else
        C.head = e->next;
    if (e->next)
        e->next->prev = e->prev;
    else
        C.tail = e->prev;
    e->prev = e->next = NULL;
}

static void list_push_front(entry *e) {
    e->prev = NULL;
    e->next = C.head;
    if (C.head) C.head->prev = e;
    C.head = e;
    if (!C.tail) C.tail = e;
}

static entry *find(const char *key, uint32_t h) {
    for (entry *e = C.bucket[h % NBUCKETS]; e; e = e->hnext)
        if (e->hash == h && strcmp(e->key, key) == 0) return e;
    return NULL;
}

static void remove_entry(entry *e) {
    entry **pp = &C.bucket[e->hash % NBUCKETS];
    while (*pp != e)
        pp = &(*pp)->hnext;
    *pp = e->hnext;
    list_unlink(e);
    C.entries--;
    C.bytes -= e->len;
    free(e->key);
    free(e->data);
    free(e);
}

static void evict_locked(void) {
    while (C.tail && (C.bytes > C.max_bytes || C.entries > C.max_entries))
        remove_entry(C.tail);
}

render_status render_cache_put(const char *key, const unsigned char *png, size_t len) {
    if (!key || (!png && len)) return RENDER_EINVAL;
    uint32_t h = fnv1a(key);
    pthread_mutex_lock(&C.mu);
    entry *old = find(key, h);
    if (old) remove_entry(old);
    if (len > C.max_bytes) {
        pthread_mutex_unlock(&C.mu);
        return RENDER_OK;
    }
    pthread_mutex_unlock(&C.mu);

    /* copy outside the lock */
    entry *e = calloc(1, sizeof *e);
    char *k = strdup(key);
    unsigned char *d = malloc(len ? len : 1);
    if (!e || !k || !d) {
        free(e);
        free(k);
        free(d);
        return RENDER_ENOMEM;
    }
    if (len) memcpy(d, png, len);
    e->key = k;
    e->data = d;
    e->len = len;
    e->hash = h;

    pthread_mutex_lock(&C.mu);
    old = find(key, h); /* another thread may have put the same key meanwhile */
    if (old) remove_entry(old);
    e->hnext = C.bucket[h % NBUCKETS];
    C.bucket[h % NBUCKETS] = e;
    list_push_front(e);
    C.entries++;
    C.bytes += len;
    evict_locked();
    pthread_mutex_unlock(&C.mu);
    return RENDER_OK;
}

int render_cache_get(const char *key, unsigned char **png, size_t *len) {
    if (png) *png = NULL;
    if (len) *len = 0;
    if (!key || !png || !len) return 0;
    uint32_t h = fnv1a(key);
    pthread_mutex_lock(&C.mu);
    entry *e = find(key, h);
    if (!e) {
        C.misses++;
        pthread_mutex_unlock(&C.mu);
        return 0;
    }
    unsigned char *copy = malloc(e->len ? e->len : 1);
    if (!copy) {
        C.misses++;
        pthread_mutex_unlock(&C.mu);
        return 0;
    }
    memcpy(copy, e->data, e->len);
    *png = copy;
    *len = e->len;
    list_unlink(e);
    list_push_front(e);
    C.hits++;
    pthread_mutex_unlock(&C.mu);
    return 1;
}

void render_cache_set_limits(size_t max_bytes, size_t max_entries) {
    pthread_mutex_lock(&C.mu);
    if (max_bytes) C.max_bytes = max_bytes;
    if (max_entries) C.max_entries = max_entries;
    evict_locked();
    pthread_mutex_unlock(&C.mu);
}

void render_cache_stats(size_t *entries, size_t *bytes, unsigned long *hits,
                        unsigned long *misses) {
    pthread_mutex_lock(&C.mu);
    if (entries) *entries = C.entries;
    if (bytes) *bytes = C.bytes;
    if (hits) *hits = C.hits;
    if (misses) *misses = C.misses;
    pthread_mutex_unlock(&C.mu);
}

void render_cache_clear(void) {
    pthread_mutex_lock(&C.mu);
    while (C.head)
        remove_entry(C.head);
    pthread_mutex_unlock(&C.mu);
}

void rc_cache_free_all(void) {
    render_cache_clear();
}
