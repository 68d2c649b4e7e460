/* SPDX-License-Identifier: MIT
 * auth.c — access tokens (their making, hashing and comparison) and the per-client
 * request rate limiter (see auth.h). SHA-256 is FIPS 180-4 §6.2, written out here so
 * shoald needs no crypto library for one hash. */
#define _GNU_SOURCE
#include "auth.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/random.h>

auth_role auth_role_parse(const char *s)
{
    return !s ? AUTH_NONE : !strcmp(s, "viewer") ? AUTH_VIEWER : !strcmp(s, "operator") ? AUTH_OPERATOR : AUTH_NONE;
}

const char *auth_role_name(auth_role r)
{
    return r == AUTH_VIEWER ? "viewer" : r == AUTH_OPERATOR ? "operator" : r == AUTH_OPEN ? "open" : "none";
}

/* ---- SHA-256 (FIPS 180-4) ---------------------------------------------------------- */

static const uint32_t K256[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5, 0xd807aa98,
    0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786,
    0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8,
    0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13,
    0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819,
    0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a,
    0x5b9cca4f, 0x682e6ff3, 0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
    0xc67178f2};

static uint32_t rotr(uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

static void sha256_block(uint32_t h[8], const uint8_t *p)
{
    uint32_t w[64];
    for (int t = 0; t < 16; t++)
        w[t] = (uint32_t)p[4 * t] << 24 | (uint32_t)p[4 * t + 1] << 16 | (uint32_t)p[4 * t + 2] << 8 | p[4 * t + 3];
    for (int t = 16; t < 64; t++) {
        uint32_t s0 = rotr(w[t - 15], 7) ^ rotr(w[t - 15], 18) ^ (w[t - 15] >> 3);
        uint32_t s1 = rotr(w[t - 2], 17) ^ rotr(w[t - 2], 19) ^ (w[t - 2] >> 10);
        w[t] = w[t - 16] + s0 + w[t - 7] + s1;
    }
    uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], k = h[7];
    for (int t = 0; t < 64; t++) {
        uint32_t t1 = k + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + K256[t] + w[t];
        uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
        k = g;
        g = f;
        f = e;
        e = d + t1;
        d = c;
        c = b;
        b = a;
        a = t1 + t2;
    }
    h[0] += a, h[1] += b, h[2] += c, h[3] += d, h[4] += e, h[5] += f, h[6] += g, h[7] += k;
}

void auth_sha256(const void *data, size_t n, uint8_t out[32])
{
    uint32_t h[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
    const uint8_t *p = data;
    size_t left = n;
    for (; left >= 64; left -= 64, p += 64)
        sha256_block(h, p);
    /* the padding: 0x80, zeros, the length in bits as 64-bit big-endian (§5.1.1) */
    uint8_t tail[128];
    memset(tail, 0, sizeof tail);
    memcpy(tail, p, left);
    tail[left] = 0x80;
    size_t tl = left + 1 + 8 <= 64 ? 64 : 128;
    uint64_t bits = (uint64_t)n * 8;
    for (int i = 0; i < 8; i++)
        tail[tl - 1 - i] = (uint8_t)(bits >> (8 * i));
    sha256_block(h, tail);
    if (tl == 128)
        sha256_block(h, tail + 64);
    for (int i = 0; i < 8; i++) {
        out[4 * i] = (uint8_t)(h[i] >> 24);
        out[4 * i + 1] = (uint8_t)(h[i] >> 16);
        out[4 * i + 2] = (uint8_t)(h[i] >> 8);
        out[4 * i + 3] = (uint8_t)h[i];
    }
}

/* ---- tokens ------------------------------------------------------------------------- */

static void to_hex(const uint8_t *b, size_t n, char *out)
{
    static const char digits[] = "0123456789abcdef";
    for (size_t i = 0; i < n; i++) {
        out[2 * i] = digits[b[i] >> 4];
        out[2 * i + 1] = digits[b[i] & 15];
    }
    out[2 * n] = '\0';
}

int auth_token_digest(const char *token, char *prefix, char *hash_hex)
{
    if (!token || strlen(token) != AUTH_TOKEN_LEN || strncmp(token, "shoal_", 6))
        return 0;
    for (const char *p = token + 6; *p; p++)
        if (!((*p >= '0' && *p <= '9') || (*p >= 'a' && *p <= 'f')))
            return 0;
    memcpy(prefix, token + 6, AUTH_PREFIX_LEN);
    prefix[AUTH_PREFIX_LEN] = '\0';
    uint8_t d[32];
    auth_sha256(token, AUTH_TOKEN_LEN, d);
    to_hex(d, sizeof d, hash_hex);
    return 1;
}

shl_code auth_token_new(char *out, char *prefix, char *hash_hex, shl_err *e)
{
    uint8_t r[24];
    size_t got = 0;
    while (got < sizeof r) {
        ssize_t n = getrandom(r + got, sizeof r - got, 0);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return shl_fail(e, SHL_ESTATE, "token", "no randomness from the system: %s", strerror(errno));
        got += (size_t)n;
    }
    memcpy(out, "shoal_", 6);
    to_hex(r, sizeof r, out + 6);
    return auth_token_digest(out, prefix, hash_hex) ? SHL_OK
                                                    : shl_fail(e, SHL_ESTATE, "token", "a made token is malformed");
}

int auth_equal(const char *a, const char *b, size_t n)
{
    /* volatile: the compiler must not turn the loop into an early-exit memcmp */
    volatile unsigned char diff = 0;
    for (size_t i = 0; i < n; i++)
        diff |= (unsigned char)(a[i] ^ b[i]);
    return diff == 0;
}

const char *auth_bearer(const char *authorization)
{
    if (!authorization)
        return NULL;
    authorization += strspn(authorization, " \t");
    if (strncasecmp(authorization, "Bearer", 6) || (authorization[6] != ' ' && authorization[6] != '\t'))
        return NULL;
    const char *t = authorization + 6;
    return t + strspn(t, " \t");
}

/* ---- rate limiter ------------------------------------------------------------------- */

typedef struct bucket {
    char key[64];
    double level, at; /* requests left, as of monotonic time `at` */
} bucket;

struct auth_limiter {
    pthread_mutex_t lock;
    double rate, burst;
    bucket slot[AUTH_LIMIT_SLOTS];
};

auth_limiter *auth_limiter_new(double rate, double burst, shl_err *e)
{
    if (!(rate > 0) || !(burst >= 1)) {
        shl_fail(e, SHL_EINVAL, "rate_limit", "rate must be > 0 and burst ≥ 1, got %g and %g", rate, burst);
        return NULL;
    }
    auth_limiter *l = calloc(1, sizeof *l);
    if (!l) {
        shl_fail(e, SHL_ENOMEM, "rate_limit", "out of memory");
        return NULL;
    }
    pthread_mutex_init(&l->lock, NULL);
    l->rate = rate;
    l->burst = burst;
    return l;
}

/* FNV-1a: a key's home slot; probing goes on from there */
static size_t home(const char *key)
{
    uint32_t h = 2166136261u;
    for (const unsigned char *p = (const unsigned char *)key; *p; p++)
        h = (h ^ *p) * 16777619u;
    return h % AUTH_LIMIT_SLOTS;
}

#define PROBES 16

int auth_limiter_take(auth_limiter *l, const char *key, double now_s, double *retry_s)
{
    pthread_mutex_lock(&l->lock);
    size_t h = home(key), pick = h;
    bucket *b = NULL;
    for (size_t i = 0; i < PROBES && !b; i++) {
        bucket *s = &l->slot[(h + i) % AUTH_LIMIT_SLOTS];
        if (!strncmp(s->key, key, sizeof s->key - 1))
            b = s;
        else if (!s->key[0] || s->at < l->slot[pick].at)
            pick = (h + i) % AUTH_LIMIT_SLOTS;
    }
    if (!b) {
        b = &l->slot[pick];
        snprintf(b->key, sizeof b->key, "%s", key);
        b->level = l->burst;
        b->at = now_s;
    }
    double level = b->level + (now_s - b->at) * l->rate;
    if (level > l->burst)
        level = l->burst;
    b->at = now_s;
    int ok = level >= 1;
    b->level = ok ? level - 1 : level;
    if (!ok && retry_s)
        *retry_s = (1 - level) / l->rate;
    pthread_mutex_unlock(&l->lock);
    return ok;
}

void auth_limiter_free(auth_limiter *l)
{
    if (!l)
        return;
    pthread_mutex_destroy(&l->lock);
    free(l);
}
