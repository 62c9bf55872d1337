/* study_cache: parsed studies by seq, for the workers (a study job's body is made from its
 * study by index) and the HTTP routes (a study job's input, the table's factor values).
 *
 * A fixed number of entries under one mutex; an entry is loaded from the store's canonical
 * study input on a miss (api_study_load, outside the lock: the structure only, in time linear
 * in the input, no job or point checked again) and handed out with a reference count;
 * eviction takes the least recently used entry nobody holds. api_study is read-only after
 * parsing, so several threads may use one entry at once. */
#include "queue.h"
#include "util.h"
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { CACHE_SIZE = 16 };

typedef struct {
    long long seq;
    api_study *s;
    int refs;
    unsigned long used;
} entry;

struct srv_studies {
    srv_store *st;
    pthread_mutex_t lock;
    entry e[CACHE_SIZE];
    unsigned long clock;
};

srv_studies *srv_studies_new(srv_store *st) {
    srv_studies *c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->st = st;
    pthread_mutex_init(&c->lock, NULL);
    return c;
}

void srv_studies_free(srv_studies *c) {
    if (!c) return;
    for (int i = 0; i < CACHE_SIZE; i++)
        api_study_free(c->e[i].s);
    pthread_mutex_destroy(&c->lock);
    free(c);
}

static api_study *load(srv_store *st, long long seq) {
    srv_study_row row;
    if (srv_store_study_get(st, NULL, seq, &row) != SRV_OK) return NULL;
    api_errors *errs = malloc(sizeof *errs);
    api_study *s = NULL;
    if (errs && api_study_load(row.input, strlen(row.input), &s, errs) != 0) {
        srv_log("study %s: stored input no longer parses: %s", row.id, errs->detail);
        s = NULL;
    }
    free(errs);
    srv_study_row_clear(&row);
    return s;
}

const api_study *srv_studies_acquire(srv_studies *c, long long seq) {
    pthread_mutex_lock(&c->lock);
    for (int i = 0; i < CACHE_SIZE; i++)
        if (c->e[i].s && c->e[i].seq == seq) {
            c->e[i].refs++;
            c->e[i].used = ++c->clock;
            pthread_mutex_unlock(&c->lock);
            return c->e[i].s;
        }
    pthread_mutex_unlock(&c->lock);
    api_study *s = load(c->st, seq);
    if (!s) return NULL;
    pthread_mutex_lock(&c->lock);
    for (int i = 0; i < CACHE_SIZE; i++) /* another thread loaded it meanwhile */
        if (c->e[i].s && c->e[i].seq == seq) {
            c->e[i].refs++;
            c->e[i].used = ++c->clock;
            pthread_mutex_unlock(&c->lock);
            api_study_free(s);
            return c->e[i].s;
        }
    int victim = -1;
    for (int i = 0; i < CACHE_SIZE; i++) {
        if (c->e[i].refs) continue;
        if (!c->e[i].s) {
            victim = i;
            break;
        }
        if (victim < 0 || c->e[i].used < c->e[victim].used) victim = i;
    }
    if (victim < 0) { /* every entry held: hand out an uncached copy */
        pthread_mutex_unlock(&c->lock);
        return s;
    }
    api_study_free(c->e[victim].s);
    c->e[victim] = (entry){seq, s, 1, ++c->clock};
    pthread_mutex_unlock(&c->lock);
    return s;
}

void srv_studies_release(srv_studies *c, const api_study *s) {
    if (!s) return;
    pthread_mutex_lock(&c->lock);
    for (int i = 0; i < CACHE_SIZE; i++)
        if (c->e[i].s == s) {
            c->e[i].refs--;
            pthread_mutex_unlock(&c->lock);
            return;
        }
    pthread_mutex_unlock(&c->lock);
    api_study_free((api_study *)s); /* an uncached copy */
}

void srv_studies_forget(srv_studies *c, long long seq) {
    pthread_mutex_lock(&c->lock);
    for (int i = 0; i < CACHE_SIZE; i++)
        if (c->e[i].s && c->e[i].seq == seq && !c->e[i].refs) {
            api_study_free(c->e[i].s);
            c->e[i] = (entry){0, NULL, 0, 0};
        }
    pthread_mutex_unlock(&c->lock);
}

cJSON *srv_study_body(const api_study *s, long long index) {
    if (index >= 0) return api_study_job_body(s, (size_t)index);
    return api_study_baseline_body(s, (size_t)(-1 - index));
}
