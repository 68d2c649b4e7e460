/* SPDX-License-Identifier: MIT
 * auth.h — shoald's access tokens and request rate limits (issue 9), without the
 * storage (db.h keeps the tokens) or the HTTP (api.c and hub.c decide per request).
 *
 * Tokens. An access token is "shoal_" followed by 48 lower-case hex digits: the first 8
 * are its lookup prefix (stored in clear, so a request finds its row without scanning),
 * the other 40 are 160 random bits from getrandom(2). The store keeps only the prefix
 * and the SHA-256 of the whole token (FIPS 180-4) in hex; a presented token is hashed
 * and compared with auth_equal, whose time does not depend on where the texts differ.
 * A token is shown once, when it is made.
 *
 * Roles: AUTH_VIEWER reads, AUTH_OPERATOR reads and writes. AUTH_OPEN is what a request
 * gets while the store holds no token (shoald then listens on loopback only).
 *
 * Rate limits: a token bucket per client key (a token's id, or the peer address when
 * there is no token) refilled at `rate` requests a second up to `burst`. The table has
 * AUTH_LIMIT_SLOTS keys; when it is full the key idle longest is forgotten (it starts
 * again with a full bucket, which only ever errs towards letting a request through).
 *
 * Threads: the auth_ functions keep no state but the limiter's, which has its own lock.
 * Ownership: auth_limiter_new allocates, auth_limiter_free frees. */
#ifndef SHOAL_SERVER_AUTH_H
#define SHOAL_SERVER_AUTH_H

#include <stddef.h>
#include <stdint.h>

#include "../engine/shl.h"

#define AUTH_TOKEN_LEN 54  /* "shoal_" + 48 hex digits */
#define AUTH_PREFIX_LEN 8
#define AUTH_HASH_HEX 64
#define AUTH_LIMIT_SLOTS 4096

typedef enum { AUTH_NONE = 0, AUTH_VIEWER = 1, AUTH_OPERATOR = 2, AUTH_OPEN = 3 } auth_role;

/** "viewer" / "operator" → the role, else AUTH_NONE. */
auth_role auth_role_parse(const char *s);
/** The role's name: "viewer", "operator", "open" or "none". */
const char *auth_role_name(auth_role r);

/** SHA-256 of n bytes (FIPS 180-4). */
void auth_sha256(const void *data, size_t n, uint8_t out[32]);

/** A fresh token (out: AUTH_TOKEN_LEN + 1 bytes) with its prefix (AUTH_PREFIX_LEN + 1)
 *  and hash (AUTH_HASH_HEX + 1, hex). SHL_ESTATE when the system has no randomness. */
shl_code auth_token_new(char *out, char *prefix, char *hash_hex, shl_err *e);

/** A presented token's prefix and hash; 0 when the text is not shaped like a token
 *  (then nothing is worth looking up). */
int auth_token_digest(const char *token, char *prefix, char *hash_hex);

/** 1 when the n bytes of a and b are equal, in time independent of their contents. */
int auth_equal(const char *a, const char *b, size_t n);

/** The token of an "Authorization: Bearer …" header value, or NULL (the scheme's
 *  name is case-insensitive, RFC 6750 §2.1). */
const char *auth_bearer(const char *authorization);

typedef struct auth_limiter auth_limiter;

/** rate: requests per second per key (> 0); burst: the bucket's size (≥ 1). */
auth_limiter *auth_limiter_new(double rate, double burst, shl_err *e);
/** Takes one request for key at monotonic time now_s: 1 when allowed, else 0 with
 *  *retry_s the wait before one would be. */
int auth_limiter_take(auth_limiter *l, const char *key, double now_s, double *retry_s);
void auth_limiter_free(auth_limiter *l);

#endif
