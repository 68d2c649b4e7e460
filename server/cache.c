/* SPDX-License-Identifier: MIT
 * cache.c — the rendered answers' cache (see cache.h): a fixed table of entries, a
 * hash index of chains over it, and a use counter for the least recently used. */
#include "cache.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define N_BUCKETS 1024 /* a power of two, twice the entries: short chains */

typedef struct entry {
    char key[CACHE_KEY];
    char etag[CACHE_ETAG];
    int64_t group;
    char *body; /* NULL: a free slot */
    size_t len;
    uint64_t used;
    int next; /* the chain in its bucket, −1 at the end */
} entry;

struct cache {
    pthread_mutex_t lock;
    entry e[CACHE_ENTRIES];
    int bucket[N_BUCKETS];
    uint64_t tick, gen;
    size_t bytes;
    cache_stats stats;
};

static unsigned hash(const char *s)
{
    unsigned h = 2166136261u; /* FNV-1a */
    for (; *s; s++)
        h = (h ^ (unsigned char)*s) * 16777619u;
    return h & (N_BUCKETS - 1);
}

cache *cache_new(void)
{
    cache *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    pthread_mutex_init(&c->lock, NULL);
    for (int i = 0; i < N_BUCKETS; i++)
        c->bucket[i] = -1;
    return c;
}

void cache_free(cache *c)
{
    if (!c)
        return;
    for (int i = 0; i < CACHE_ENTRIES; i++)
        free(c->e[i].body);
    pthread_mutex_destroy(&c->lock);
    free(c);
}

static int find(cache *c, const char *key)
{
    for (int i = c->bucket[hash(key)]; i >= 0; i = c->e[i].next)
        if (!strcmp(c->e[i].key, key))
            return i;
    return -1;
}

/* Takes slot i out of its chain and frees its body. */
static void unlink_slot(cache *c, int i)
{
    for (int *p = &c->bucket[hash(c->e[i].key)]; *p >= 0; p = &c->e[*p].next)
        if (*p == i) {
            *p = c->e[i].next;
            break;
        }
    c->bytes -= c->e[i].len;
    c->stats.entries--;
    free(c->e[i].body);
    c->e[i].body = NULL;
    c->e[i].len = 0;
}

char *cache_get(cache *c, const char *key, size_t *len, char *etag)
{
    pthread_mutex_lock(&c->lock);
    int i = find(c, key);
    char *copy = NULL;
    if (i >= 0 && (copy = malloc(c->e[i].len + 1))) {
        memcpy(copy, c->e[i].body, c->e[i].len + 1);
        *len = c->e[i].len;
        memcpy(etag, c->e[i].etag, CACHE_ETAG);
        c->e[i].used = ++c->tick;
        c->stats.hits++;
    } else {
        c->stats.misses++;
    }
    pthread_mutex_unlock(&c->lock);
    return copy;
}

uint64_t cache_generation(cache *c)
{
    pthread_mutex_lock(&c->lock);
    uint64_t g = c->gen;
    pthread_mutex_unlock(&c->lock);
    return g;
}

void cache_put(cache *c, uint64_t gen, const char *key, int64_t group, const char *body, size_t len, const char *etag)
{
    if (len > CACHE_MAX_ITEM || strlen(key) >= CACHE_KEY || strlen(etag) >= CACHE_ETAG)
        return;
    char *copy = malloc(len + 1);
    if (!copy)
        return;
    memcpy(copy, body, len);
    copy[len] = '\0';
    pthread_mutex_lock(&c->lock);
    if (gen != c->gen) {
        pthread_mutex_unlock(&c->lock);
        free(copy);
        return;
    }
    int i = find(c, key);
    if (i >= 0)
        unlink_slot(c, i);
    /* room: a free slot, else the least recently used; then bytes */
    for (;;) {
        int slot = -1, lru = -1;
        for (int k = 0; k < CACHE_ENTRIES; k++) {
            if (!c->e[k].body) {
                slot = k;
                break;
            }
            if (lru < 0 || c->e[k].used < c->e[lru].used)
                lru = k;
        }
        if (slot >= 0 && c->bytes + len <= CACHE_BYTES) {
            i = slot;
            break;
        }
        if (lru < 0)
            break;
        unlink_slot(c, lru);
        c->stats.evictions++;
    }
    if (i < 0) {
        pthread_mutex_unlock(&c->lock);
        free(copy);
        return;
    }
    entry *e = &c->e[i];
    snprintf(e->key, sizeof e->key, "%s", key);
    snprintf(e->etag, sizeof e->etag, "%s", etag);
    e->group = group;
    e->body = copy;
    e->len = len;
    e->used = ++c->tick;
    unsigned h = hash(key);
    e->next = c->bucket[h];
    c->bucket[h] = i;
    c->bytes += len;
    c->stats.entries++;
    pthread_mutex_unlock(&c->lock);
}

void cache_drop_group(cache *c, int64_t group)
{
    pthread_mutex_lock(&c->lock);
    c->gen++;
    for (int i = 0; i < CACHE_ENTRIES; i++)
        if (c->e[i].body && c->e[i].group == group)
            unlink_slot(c, i);
    pthread_mutex_unlock(&c->lock);
}

void cache_get_stats(cache *c, cache_stats *out)
{
    pthread_mutex_lock(&c->lock);
    *out = c->stats;
    out->bytes = c->bytes;
    pthread_mutex_unlock(&c->lock);
}
