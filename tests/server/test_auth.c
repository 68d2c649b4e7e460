/* SPDX-License-Identifier: MIT
 * test_auth.c — auth.h on its own: SHA-256 against the FIPS 180-4 examples, the shape
 * of made tokens, the Bearer header, and the rate limiter's buckets. */
#include <stdio.h>
#include <string.h>

#include "../../server/auth.h"
#include "../test_util.h"

static void hex(const uint8_t *d, char *out)
{
    for (int i = 0; i < 32; i++)
        sprintf(out + 2 * i, "%02x", d[i]);
}

START_TEST(sha256_known_answers)
{
    /* FIPS 180-4's examples (NIST CSRC "SHA-256" example values; the 56-byte one puts
     * the length in a block of its own), and the empty text */
    const struct {
        const char *msg, *digest;
    } v[] = {
        {"", "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"},
        {"abc", "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"},
        {"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq",
         "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"},
    };
    uint8_t d[32];
    char h[65];
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++) {
        auth_sha256(v[i].msg, strlen(v[i].msg), d);
        hex(d, h);
        ck_assert_str_eq(h, v[i].digest);
    }
    /* a million 'a's: every padding path and many blocks */
    static char a[1000000];
    memset(a, 'a', sizeof a);
    auth_sha256(a, sizeof a, d);
    hex(d, h);
    ck_assert_str_eq(h, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}
END_TEST

START_TEST(tokens_bearer_and_limits)
{
    char t1[AUTH_TOKEN_LEN + 1], t2[AUTH_TOKEN_LEN + 1], p[AUTH_PREFIX_LEN + 1], h[AUTH_HASH_HEX + 1];
    char p2[AUTH_PREFIX_LEN + 1], h2[AUTH_HASH_HEX + 1];
    shl_err e;
    ck_assert_int_eq(auth_token_new(t1, p, h, &e), SHL_OK);
    ck_assert_int_eq(auth_token_new(t2, p2, h2, &e), SHL_OK);
    ck_assert_uint_eq(strlen(t1), AUTH_TOKEN_LEN);
    ck_assert_str_ne(t1, t2);
    ck_assert(!strncmp(t1 + 6, p, AUTH_PREFIX_LEN));
    char pp[AUTH_PREFIX_LEN + 1], hh[AUTH_HASH_HEX + 1];
    ck_assert(auth_token_digest(t1, pp, hh));
    ck_assert(auth_equal(hh, h, AUTH_HASH_HEX));
    ck_assert(!auth_equal(h2, h, AUTH_HASH_HEX));
    ck_assert(!auth_token_digest("shoal_XYZ", pp, hh));
    t2[20] = 'G';
    ck_assert(!auth_token_digest(t2, pp, hh));
    ck_assert_str_eq(auth_bearer("Bearer abc"), "abc");
    ck_assert_str_eq(auth_bearer("  bearer \tabc"), "abc");
    ck_assert_ptr_null(auth_bearer("Basic abc"));
    ck_assert_ptr_null(auth_bearer("Bearerabc"));
    ck_assert_int_eq(auth_role_parse("viewer"), AUTH_VIEWER);
    ck_assert_int_eq(auth_role_parse("admin"), AUTH_NONE);

    /* 2 a second in bursts of 4: four at once, then one every half second */
    ck_assert_ptr_null(auth_limiter_new(0, 4, &e));
    auth_limiter *l = auth_limiter_new(2, 4, &e);
    ck_assert_ptr_nonnull(l);
    double retry = 0;
    for (int i = 0; i < 4; i++)
        ck_assert(auth_limiter_take(l, "a", 10.0, &retry));
    ck_assert(!auth_limiter_take(l, "a", 10.0, &retry));
    ck_assert_double_eq_tol(retry, 0.5, 1e-9);
    ck_assert(auth_limiter_take(l, "b", 10.0, &retry)); /* another client has its own bucket */
    ck_assert(!auth_limiter_take(l, "a", 10.4, &retry));
    ck_assert(auth_limiter_take(l, "a", 10.6, &retry));
    ck_assert(auth_limiter_take(l, "a", 100.0, &retry)); /* refilled, never beyond the burst */
    for (int i = 0; i < 3; i++)
        ck_assert(auth_limiter_take(l, "a", 100.0, &retry));
    ck_assert(!auth_limiter_take(l, "a", 100.0, &retry));
    /* many more clients than slots: the table forgets the idlest, never refuses a newcomer */
    char key[32];
    for (int i = 0; i < 3 * AUTH_LIMIT_SLOTS; i++) {
        snprintf(key, sizeof key, "c%d", i);
        ck_assert(auth_limiter_take(l, key, 200.0 + i * 1e-3, &retry));
    }
    auth_limiter_free(l);
}
END_TEST

Suite *suite_auth(void)
{
    Suite *s = suite_create("auth");
    TCase *tc = tcase_create("auth");
    tcase_add_test(tc, sha256_known_answers);
    tcase_add_test(tc, tokens_bearer_and_limits);
    suite_add_tcase(s, tc);
    return s;
}
