/* SPDX-License-Identifier: MIT
 * test_abuse.c — shoald behind a proxy and under abuse (issue 18), against the real
 * shoald on loopback like the rest of the server suite (tcase "abuse" of it, so
 * CK_RUN_CASE=abuse runs these alone): the client the limits see (a trusted proxy's
 * X-Forwarded-For / X-Real-IP, ignored from anyone else), health and metrics exempt
 * from the limiter, Retry-After and the message agreeing. No assertion here depends on
 * how fast the machine is: each limiter check either names a fresh client (a full
 * bucket whatever the time) or only counts what was answered. */
#define _GNU_SOURCE
#include <jansson.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../test_util.h"

/* GET /api/whoami with extra headers: the client address shoald sees. */
static void expect_client(const tu_server *s, const char *headers, const char *want)
{
    char *out = NULL;
    int st = tu_http(s, "GET", "/api/whoami", NULL, NULL, 0, headers, &out);
    ck_assert_msg(st == 200, "whoami with [%s]: %d %s", headers ? headers : "", st, out);
    json_t *j = json_loads(out, 0, NULL);
    const char *got = json_string_value(json_object_get(j, "client"));
    ck_assert_msg(got && !strcmp(got, want), "with [%s] the client is %s, want %s", headers ? headers : "",
                  got ? got : "(none)", want);
    json_decref(j);
    free(out);
}

/* Requests for one client until the limiter refuses one (at most 40): then its 429
 * must carry Retry-After N and say "retry in N s" with the same N ≥ 1. 1 when refused. */
static int exhaust(const tu_server *s, const char *path, const char *headers)
{
    for (int i = 0; i < 40; i++) {
        char *out = NULL, *head = NULL;
        int st = tu_http_ex(s, "GET", path, NULL, NULL, 0, headers, &head, &out);
        ck_assert_msg(st == 200 || st == 429, "%s: %d", path, st);
        if (st == 429) {
            const char *ra = strstr(head, "Retry-After: ");
            ck_assert_msg(ra != NULL, "%s", head);
            int n = atoi(ra + 13);
            ck_assert_int_ge(n, 1);
            char want[64];
            snprintf(want, sizeof want, "retry in %d s\"", n);
            ck_assert_msg(strstr(out, want) != NULL, "Retry-After: %d but %s", n, out);
            ck_assert_ptr_nonnull(strstr(out, "\"field\":\"rate\""));
            free(out);
            free(head);
            return 1;
        }
        free(out);
        free(head);
    }
    return 0;
}

START_TEST(limits_see_the_client)
{
    tu_server s;
    tu_start(&s, 1, "--demo '' --rate-limit 1 --trusted-proxy '127.0.0.1/32, 2001:db8::/32'");
    /* the peer (127.0.0.1) is trusted: the forwarded client counts. Each client below
     * asks at most twice, within its burst of 2 */
    expect_client(&s, NULL, "127.0.0.1");
    expect_client(&s, "X-Forwarded-For: 198.51.100.7\r\n", "198.51.100.7");
    /* the rightmost hop not a trusted proxy; what the client itself wrote (left) is not believed */
    expect_client(&s, "X-Forwarded-For: 203.0.113.9, 198.51.100.7, 2001:db8::1\r\n", "198.51.100.7");
    expect_client(&s, "X-Forwarded-For: 2001:db8::5, 127.0.0.1\r\n", "2001:db8::5"); /* all trusted: the first */
    expect_client(&s, "X-Forwarded-For: 2001:db9::5\r\n", "2001:db9::5");
    expect_client(&s, "X-Forwarded-For: ::ffff:192.0.2.77\r\n", "192.0.2.77");
    expect_client(&s, "X-Real-IP: 192.0.2.4\r\n", "192.0.2.4");
    expect_client(&s, "X-Forwarded-For: not-an-address, 192.0.2.8\r\n", "192.0.2.8");

    /* one client over its limit: refused with Retry-After and the same figure in the
     * message; health and metrics still answer it; another client is not held back */
    const char *a = "X-Forwarded-For: 198.51.100.50\r\n";
    ck_assert_msg(exhaust(&s, "/api/config", a), "40 requests at 1/s in bursts of 2 were all answered");
    for (int i = 0; i < 4; i++) {
        ck_assert_int_eq(tu_http(&s, "GET", "/api/health", NULL, NULL, 0, a, NULL), 200);
        ck_assert_int_eq(tu_http(&s, "GET", "/metrics", NULL, NULL, 0, a, NULL), 200);
    }
    ck_assert_int_eq(tu_http(&s, "GET", "/api/config", NULL, NULL, 0, "X-Forwarded-For: 198.51.100.51\r\n", NULL), 200);
    tu_stop(&s, SIGTERM);

    /* no trusted proxy: the headers are anyone's to send, and ignored */
    tu_start(&s, 0, "--demo '' --rate-limit 1");
    expect_client(&s, "X-Forwarded-For: 198.51.100.7\r\n", "127.0.0.1");
    expect_client(&s, "X-Real-IP: 192.0.2.4\r\n", "127.0.0.1");
    tu_stop(&s, SIGTERM);

    /* a bad block is refused at start-up, naming it */
    char cmd[512];
    const char *bin = getenv("SHOALD_BIN");
    snprintf(cmd, sizeof cmd, "%s --db %s/shoal.db --port %d --ws-port %d --demo '' --trusted-proxy 10.0.0.0/33 2>&1",
             bin ? bin : "build/shoald", s.dir, s.port, s.ws_port);
    FILE *p = popen(cmd, "r");
    ck_assert_ptr_nonnull(p);
    char buf[1024] = "";
    size_t n = fread(buf, 1, sizeof buf - 1, p);
    buf[n] = '\0';
    ck_assert_int_ne(pclose(p), 0);
    ck_assert_msg(strstr(buf, "10.0.0.0/33") != NULL, "%s", buf);
    tu_cleanup(&s);
}
END_TEST

TCase *tcase_abuse(void)
{
    TCase *tc = tcase_create("abuse");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, limits_see_the_client);
    return tc;
}
