/* SPDX-License-Identifier: MIT
 * cache.h — rendered answers kept in memory (issue 18: GETs near the ceiling). A
 * mission revision is immutable and a plan never changes once made, so their JSON
 * answers are rendered once and served as bytes, with a strong ETag; the API drops a
 * mission's entries when it is changed or deleted (the one writer is this process).
 * Bounded: at most CACHE_ENTRIES answers and CACHE_BYTES bytes, the least recently
 * used going first; an answer larger than CACHE_MAX_ITEM is never kept.
 *
 * Keys are short strings the API makes ("m12.3" mission 12 at revision 3, "p7" plan
 * 7); entries belong to a group (the mission's id) that cache_drop_group forgets at once.
 *
 * Threads: every call takes the cache's lock; what cache_get returns is a copy.
 * Ownership: cache_new allocates, cache_free frees. */
#ifndef SHOAL_SERVER_CACHE_H
#define SHOAL_SERVER_CACHE_H

#include <stddef.h>
#include <stdint.h>

#define CACHE_ENTRIES 512
#define CACHE_BYTES (64u << 20)
#define CACHE_MAX_ITEM (8u << 20)
#define CACHE_KEY 32
#define CACHE_ETAG 48

typedef struct cache cache;

typedef struct cache_stats {
    uint64_t hits, misses, evictions;
    size_t entries, bytes;
} cache_stats;

cache *cache_new(void);
void cache_free(cache *c);

/** The answer under key: a malloc'd copy of its body (NUL-terminated, *len bytes)
 *  and its ETag into etag (CACHE_ETAG bytes); NULL when not kept. */
char *cache_get(cache *c, const char *key, size_t *len, char *etag);

/** A counter cache_drop_group moves on: read it before reading what will be put, so
 *  that an answer read before a change is not kept after it. */
uint64_t cache_generation(cache *c);

/** Keeps a copy of body (len bytes) under key with etag, in group — unless a group was
 *  dropped since generation gen was read. */
void cache_put(cache *c, uint64_t gen, const char *key, int64_t group, const char *body, size_t len, const char *etag);

/** Forgets every entry of group. */
void cache_drop_group(cache *c, int64_t group);

void cache_get_stats(cache *c, cache_stats *out);

#endif
