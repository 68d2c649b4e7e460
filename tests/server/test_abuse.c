/* SPDX-License-Identifier: MIT
 * test_abuse.c — shoald behind a proxy and under abuse (issue 18), against the real
 * shoald on loopback like the rest of the server suite (tcase "abuse" of it, so
 * CK_RUN_CASE=abuse runs these alone): the client the limits see (a trusted proxy's
 * X-Forwarded-For / X-Real-IP, ignored from anyone else), health and metrics exempt
 * from the limiter, Retry-After and the message agreeing. No assertion here depends on
 * how fast the machine is: each limiter check either names a fresh client (a full
 * bucket whatever the time) or only counts what was answered. Early refusals: an
 * over-cap Content-Length or Expect: 100-continue answered 413 with no body sent and no
 * 100; slowloris: trickling connections from 127.0.0.2 (still loopback) are capped and
 * cut off while a client on 127.0.0.1 keeps getting answers. */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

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
    char buf[1024];
    ck_assert_int_ne(tu_capture(cmd, buf, sizeof buf), 0);
    ck_assert_msg(strstr(buf, "10.0.0.0/33") != NULL, "%s", buf);
    tu_cleanup(&s);
}
END_TEST

/* A TCP connection to shoald from loopback address src ("127.0.0.2"), or -1. */
static int connect_from(const tu_server *s, const char *src)
{
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_in me = {.sin_family = AF_INET};
    inet_pton(AF_INET, src, &me.sin_addr);
    struct sockaddr_in sa = {.sin_family = AF_INET, .sin_port = htons((uint16_t)s->port),
                             .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    if (fd < 0 || bind(fd, (struct sockaddr *)&me, sizeof me) || connect(fd, (struct sockaddr *)&sa, sizeof sa)) {
        if (fd >= 0)
            close(fd);
        return -1;
    }
    return fd;
}

/* Sends a request head (no body) and reads what comes back until shoald closes or
 * wait_s goes by: the answer (malloc'd). */
static char *head_only(const tu_server *s, const char *req, double wait_s)
{
    int fd = connect_from(s, "127.0.0.1");
    ck_assert_int_ge(fd, 0);
    ck_assert(send(fd, req, strlen(req), MSG_NOSIGNAL) == (ssize_t)strlen(req));
    size_t cap = 8192, got = 0;
    char *buf = calloc(1, cap);
    double t0 = tu_now_s();
    while (got < cap - 1 && tu_now_s() - t0 < wait_s) {
        struct pollfd pf = {fd, POLLIN, 0};
        if (poll(&pf, 1, 100) <= 0)
            continue;
        ssize_t r = recv(fd, buf + got, cap - 1 - got, 0);
        if (r <= 0)
            break;
        got += (size_t)r;
    }
    close(fd);
    return buf;
}

START_TEST(early_refusals)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    /* a terabyte announced: refused before any of it is sent (shoald would otherwise
     * wait for the body until its 30 s idle timeout, beyond this wait) */
    char *a = head_only(&s,
                        "POST /api/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                        "Content-Length: 1000000000000\r\n\r\n",
                        20 * tu_slack());
    ck_assert_msg(!strncmp(a, "HTTP/1.1 413", 12), "%.200s", a);
    ck_assert_msg(strstr(a, "\"field\":\"body\"") != NULL, "%s", a);
    free(a);
    /* Expect: 100-continue over the cap: the 413 and never a 100 */
    a = head_only(&s,
                  "PUT /api/missions/1 HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  "Content-Length: 9999999\r\nExpect: 100-continue\r\n\r\n",
                  20 * tu_slack());
    ck_assert_msg(!strncmp(a, "HTTP/1.1 413", 12) && !strstr(a, "100 Continue"), "%.300s", a);
    free(a);
    /* within the cap the client is told to go on */
    a = head_only(&s,
                  "POST /api/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  "Content-Length: 2\r\nExpect: 100-continue\r\n\r\n",
                  2 * tu_slack());
    ck_assert_msg(!strncmp(a, "HTTP/1.1 100", 12), "%.200s", a);
    free(a);
    /* counted under the API, not the static files */
    char *m = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/metrics", NULL, NULL, 0, NULL, &m), 200);
    ck_assert_msg(strstr(m, "route=\"api\",status=\"413\"") != NULL, "%s", m);
    free(m);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* A body that stops coming is cut off once the head deadline has gone by and its rate
 * is under the minimum (counted); the server still answers others meanwhile. */
START_TEST(slow_body_is_cut_off)
{
    tu_server s;
    tu_start(&s, 1, "--demo '' --head-timeout 2 --min-body-rate 1024");
    int fd = connect_from(&s, "127.0.0.1");
    ck_assert_int_ge(fd, 0);
    static const char head[] = "POST /api/missions HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                               "Content-Length: 100000\r\n\r\n{\"name\": ";
    ck_assert(send(fd, head, sizeof head - 1, MSG_NOSIGNAL) == (ssize_t)(sizeof head - 1));
    /* then nothing more: shoald must close it (bounded wait, far beyond the 2 s) */
    double t0 = tu_now_s();
    int closed = 0;
    while (!closed && tu_now_s() - t0 < 30 * tu_slack()) {
        struct pollfd pf = {fd, POLLIN, 0};
        if (poll(&pf, 1, 200) > 0) {
            char b[512];
            ssize_t r = recv(fd, b, sizeof b, 0);
            closed = r <= 0;
        }
        ck_assert_int_eq(tu_http(&s, "GET", "/api/health", NULL, NULL, 0, NULL, NULL), 200);
    }
    close(fd);
    ck_assert_msg(closed, "a body that stopped was not cut off");
    char *m = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/metrics", NULL, NULL, 0, NULL, &m), 200);
    ck_assert_msg(strstr(m, "\nshoal_http_slow_bodies_total ") && !strstr(m, "\nshoal_http_slow_bodies_total 0\n"), "%s",
                  m);
    free(m);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* The normal client beside the slowloris: GET /api/health on 127.0.0.1 until told to stop. */
typedef struct normal_client {
    const tu_server *s;
    volatile int stop;
    int ok, failed;
} normal_client;

static void *normal_loop(void *arg)
{
    normal_client *n = arg;
    while (!n->stop) {
        int st = tu_http(n->s, "GET", "/api/health", NULL, NULL, 0, NULL, NULL);
        if (st == 200)
            n->ok++;
        else
            n->failed++;
        usleep(50000);
    }
    return NULL;
}

#define LORIS 300
#define LORIS_CAP 32

START_TEST(slowloris_is_cut_off)
{
    tu_server s;
    char extra[128];
    snprintf(extra, sizeof extra, "--demo '' --head-timeout 2 --max-conns-per-ip %d", LORIS_CAP);
    tu_start(&s, 1, extra);
    normal_client n = {&s, 0, 0, 0};
    pthread_t th;
    ck_assert_int_eq(pthread_create(&th, NULL, normal_loop, &n), 0);
    /* LORIS connections from 127.0.0.2, each sending one more header line a second and
     * never the blank line; one the server closed is opened again a second later.
     * Bounded: LORIS sockets, 20 s. */
    int fd[LORIS];
    int opened = 0, closed_by_server = 0, held_max = 0;
    for (int i = 0; i < LORIS; i++)
        fd[i] = -1;
    double t0 = tu_now_s(), next[LORIS];
    for (int i = 0; i < LORIS; i++)
        next[i] = t0 + (double)i / LORIS;
    while (tu_now_s() - t0 < 20) {
        double now = tu_now_s();
        int held = 0;
        for (int i = 0; i < LORIS; i++) {
            if (fd[i] >= 0) {
                char b[512];
                ssize_t r = recv(fd[i], b, sizeof b, MSG_DONTWAIT);
                if (r == 0 || (r < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) {
                    close(fd[i]);
                    fd[i] = -1;
                    closed_by_server++;
                }
            }
            if (now >= next[i]) {
                next[i] += 1;
                if (fd[i] < 0) {
                    fd[i] = connect_from(&s, "127.0.0.2");
                    if (fd[i] >= 0) {
                        opened++;
                        static const char line[] = "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n";
                        send(fd[i], line, sizeof line - 1, MSG_NOSIGNAL);
                    }
                } else {
                    static const char more[] = "X-Slow: 1\r\n";
                    send(fd[i], more, sizeof more - 1, MSG_NOSIGNAL);
                }
            }
            held += fd[i] >= 0;
        }
        if (held > held_max)
            held_max = held;
        usleep(20000);
    }
    n.stop = 1;
    pthread_join(th, NULL);
    int still = 0;
    for (int i = 0; i < LORIS; i++)
        if (fd[i] >= 0) {
            still++;
            close(fd[i]);
        }
    char *m = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/metrics", NULL, NULL, 0, NULL, &m), 200);
    const char *ht = strstr(m, "\nshoal_http_head_timeouts_total "), *rf = strstr(m, "\nshoal_http_connections_refused_total ");
    fprintf(stderr,
            "slowloris: %d trickling sockets for 20 s: %d connections opened, %d closed by shoald (%lld at the head "
            "deadline, %lld refused at the address's cap), at most %d held at once, %d at the end; normal client: %d "
            "answered, %d failed\n",
            LORIS, opened, closed_by_server, ht ? atoll(ht + 32) : -1, rf ? atoll(rf + 38) : -1, held_max, still, n.ok,
            n.failed);
    /* the normal client was answered every time; shoald cut the trickles off */
    ck_assert_int_eq(n.failed, 0);
    ck_assert_int_gt(n.ok, 0);
    ck_assert_int_gt(closed_by_server, 0);
    ck_assert_msg(strstr(m, "shoal_http_head_timeouts_total ") && !strstr(m, "shoal_http_head_timeouts_total 0\n"), "%s", m);
    ck_assert_msg(!strstr(m, "shoal_http_connections_refused_total 0\n"), "%s", m); /* 300 > the cap of 32 */
    free(m);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* POST a run request; the status, and the error's field in *field (when given). */
static int run_request(const tu_server *s, int64_t plan, const char *body, char *field, size_t n)
{
    char url[96], *out = NULL;
    snprintf(url, sizeof url, "/api/plans/%lld/runs", (long long)plan);
    int st = tu_http(s, "POST", url, "application/json", body, strlen(body), NULL, &out);
    json_t *j = json_loads(out, 0, NULL);
    const char *f = json_string_value(json_object_get(json_object_get(j, "error"), "field"));
    if (field)
        snprintf(field, n, "%s", f ? f : "");
    json_decref(j);
    free(out);
    return st;
}

/* The CLI's fault list over the API (the README's form), or a JSON list; bad items
 * named; the faults happen (their events) and the run shows them. */
START_TEST(faults_over_the_api)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    int64_t plan = tu_mission_and_plan(&s, "examples/missions/three-areas.json", NULL); /* 2 vehicles */
    char field[64];
    ck_assert_int_eq(run_request(&s, plan, "{\"faults\": [\"thruster:2@60\", \"warp:1@3\"]}", field, sizeof field), 422);
    ck_assert_str_eq(field, "faults[1]");
    ck_assert_int_eq(run_request(&s, plan, "{\"faults\": [{\"kind\": \"nav\", \"vehicle\": 9, \"t_s\": 5}]}", field,
                                 sizeof field), 422);
    ck_assert_str_eq(field, "faults[0]");
    ck_assert_int_eq(run_request(&s, plan, "{\"faults\": [{\"kind\": \"nav\", \"vehicle\": 1}]}", field, sizeof field), 422);
    ck_assert_str_eq(field, "faults[0].t_s");
    ck_assert_int_eq(run_request(&s, plan, "{\"faults\": 7}", field, sizeof field), 422);
    ck_assert_str_eq(field, "faults");

    int64_t run = tu_start_run(&s, plan, "{\"seed\": 3, \"time_scale\": 0, \"faults\": \"thruster:2@60,comms:1@30\"}");
    int64_t run2 = tu_start_run(&s, plan, "{\"seed\": 3, \"time_scale\": 0, \"faults\": [{\"kind\": \"battery\", "
                                          "\"vehicle\": 2, \"t_s\": 40}, \"nav:1@20\"]}");
    json_t *r = tu_run_state(&s, run);
    ck_assert_str_eq(json_string_value(json_object_get(r, "faults")), "thruster:2@60,comms:1@30");
    json_decref(r);
    r = tu_run_state(&s, run2);
    ck_assert_str_eq(json_string_value(json_object_get(r, "faults")), "battery:2@40,nav:1@20");
    json_decref(r);
    /* the faults fly: their events come */
    int64_t runs[2] = {run, run2};
    for (int k = 0; k < 2; k++) {
        char url[96];
        snprintf(url, sizeof url, "/api/runs/%lld/events", (long long)runs[k]);
        int seen = 0;
        double t0 = tu_now_s();
        while (!seen) {
            char *ev = NULL;
            ck_assert_int_eq(tu_http(&s, "GET", url, NULL, NULL, 0, NULL, &ev), 200);
            seen = strstr(ev, k == 0 ? "thruster failed" : "battery down") != NULL;
            free(ev);
            ck_assert_msg(seen || tu_now_s() - t0 < 120 * tu_slack(), "no fault event in run %lld", (long long)runs[k]);
            if (!seen)
                usleep(200000);
        }
        snprintf(url, sizeof url, "/api/runs/%lld/stop", (long long)runs[k]);
        tu_http(&s, "POST", url, NULL, NULL, 0, NULL, NULL);
    }
    /* live: into a flying run, now */
    int64_t live = tu_start_run(&s, plan, "{\"seed\": 4, \"time_scale\": 5}");
    tu_wait_state(&s, live, "running", 60);
    char url[96], *out = NULL;
    snprintf(url, sizeof url, "/api/runs/%lld/faults", (long long)live);
    const char *bad[][2] = {{"{\"faults\": \"thruster:2@5\"}", "faults"},
                            {"{\"faults\": [\"comms:1\", {\"kind\": \"nav\", \"vehicle\": 3}]}", "faults[1]"},
                            {"{\"fault\": \"comms:1\"}", "fault"}};
    for (int i = 0; i < 3; i++) {
        ck_assert_int_eq(tu_http(&s, "POST", url, "application/json", bad[i][0], strlen(bad[i][0]), NULL, &out), 422);
        json_t *j = json_loads(out, 0, NULL);
        ck_assert_str_eq(json_string_value(json_object_get(json_object_get(j, "error"), "field")), bad[i][1]);
        json_decref(j);
        free(out);
    }
    const char *good = "{\"faults\": [\"comms:1\", {\"kind\": \"thruster\", \"vehicle\": 2}]}";
    ck_assert_int_eq(tu_http(&s, "POST", url, "application/json", good, strlen(good), NULL, &out), 202);
    ck_assert_msg(strstr(out, "\"kind\":\"thruster\",\"vehicle\":2") != NULL, "%s", out);
    free(out);
    snprintf(url, sizeof url, "/api/runs/%lld/events", (long long)live);
    double t0 = tu_now_s();
    for (int seen = 0; !seen;) {
        ck_assert_int_eq(tu_http(&s, "GET", url, NULL, NULL, 0, NULL, &out), 200);
        seen = strstr(out, "thruster failed") && strstr(out, "modem silent");
        free(out);
        ck_assert_msg(seen || tu_now_s() - t0 < 60 * tu_slack(), "the injected faults left no events");
        if (!seen)
            usleep(200000);
    }
    snprintf(url, sizeof url, "/api/runs/%lld/stop", (long long)live);
    ck_assert_int_eq(tu_http(&s, "POST", url, NULL, NULL, 0, NULL, NULL), 200);
    tu_wait_state(&s, live, "stopped", 60);
    snprintf(url, sizeof url, "/api/runs/%lld/faults", (long long)live);
    ck_assert_int_eq(tu_http(&s, "POST", url, "application/json", "{\"faults\": \"nav:1\"}", 19, NULL, NULL), 409);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* /metrics by promtool's rules (the Debian package prometheus); the route labels, the
 * process and build figures, and MHD's own refusals counted. */
START_TEST(metrics_promtool_clean)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    tu_http(&s, "GET", "/api/nosuch", NULL, NULL, 0, NULL, NULL);
    tu_http(&s, "GET", "/api/missions/abc", NULL, NULL, 0, NULL, NULL);
    tu_http(&s, "GET", "/index.html", NULL, NULL, 0, NULL, NULL);
    /* a request MHD refuses itself (a header line without a colon) */
    free(head_only(&s, "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nNo colon here\r\n\r\n", 5 * tu_slack()));
    char *m = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/metrics", NULL, NULL, 0, NULL, &m), 200);
    static const char *const want[] = {
        "shoal_http_requests_total{route=\"unmatched\",status=\"404\"} 1\n",
        "shoal_http_requests_total{route=\"GET /api/missions/{id}\",status=\"400\"} 1\n",
        "shoal_http_request_duration_seconds_bucket{route=\"GET /api/health\",le=\"+Inf\"} ",
        "shoal_http_request_duration_seconds_count{route=\"static\"} 1\n",
        "\nprocess_resident_memory_bytes ", "\nprocess_open_fds ", "\nprocess_cpu_seconds_total ",
        "\nprocess_start_time_seconds ", "\nshoal_build_info{version=\"1\",libmicrohttpd=\"", "\nshoal_http_library_errors_total "};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        ck_assert_msg(strstr(m, want[i]) != NULL, "no %s in\n%s", want[i], m);
    ck_assert_msg(!strstr(m, "\nshoal_http_library_errors_total 0\n"), "MHD's refusal not counted");
    char path[128], cmd[256];
    snprintf(path, sizeof path, "%s/metrics.txt", s.dir);
    tu_write_file(path, m);
    free(m);
    ck_assert_msg(system("command -v promtool >/dev/null") == 0,
                  "promtool is missing (Debian package prometheus): bash deploy/install-deps.sh");
    snprintf(cmd, sizeof cmd, "promtool check metrics < %s 2>&1", path);
    char said[2048];
    int rc = tu_capture(cmd, said, sizeof said);
    ck_assert_msg(rc == 0 && !said[0], "promtool check metrics (%d): %s", rc, said);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* The OpenAPI description: 0 problems by @redocly/cli (pinned in package-lock.json,
 * run offline), and answers of the routes without parameters carry what their
 * documented schema requires. */
START_TEST(openapi_lints_clean)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    char *doc = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/api/openapi.json", NULL, NULL, 0, NULL, &doc), 200);
    json_t *d = json_loads(doc, 0, NULL);
    ck_assert_ptr_nonnull(d);
    ck_assert_str_eq(json_string_value(json_object_get(d, "openapi")), "3.1.0");
    json_t *paths = json_object_get(d, "paths"), *schemas = json_object_get(json_object_get(d, "components"), "schemas");
    const char *path;
    json_t *item;
    int checked = 0;
    json_object_foreach(paths, path, item)
    {
        json_t *get = json_object_get(item, "get");
        const char *ref = json_string_value(json_object_get(
            json_object_get(json_object_get(json_object_get(json_object_get(json_object_get(get, "responses"), "200"),
                                                            "content"),
                                            "application/json"),
                            "schema"),
            "$ref"));
        if (!get || strchr(path, '{') || !ref)
            continue;
        json_t *schema = json_object_get(schemas, strrchr(ref, '/') + 1);
        char *out = NULL;
        ck_assert_int_eq(tu_http(&s, "GET", path, NULL, NULL, 0, NULL, &out), 200);
        json_t *a = json_loads(out, 0, NULL);
        ck_assert_msg(a != NULL, "%s: not JSON", path);
        size_t i;
        json_t *k;
        json_array_foreach(json_object_get(schema, "required"), i, k)
            ck_assert_msg(json_object_get(a, json_string_value(k)) != NULL, "%s: no %s in %.300s", path,
                          json_string_value(k), out);
        json_decref(a);
        free(out);
        checked++;
    }
    ck_assert_int_ge(checked, 6);
    json_decref(d);
    char file[128], cmd[512];
    snprintf(file, sizeof file, "%s/openapi.json", s.dir);
    tu_write_file(file, doc);
    free(doc);
    ck_assert_msg(access("node_modules/.bin/redocly", X_OK) == 0,
                  "node_modules/.bin/redocly is missing: bash deploy/install-deps.sh (npm ci)");
    snprintf(cmd, sizeof cmd,
             "cd %s && REDOCLY_TELEMETRY=off REDOCLY_SUPPRESS_UPDATE_NOTICE=true NO_UPDATE_NOTIFIER=1 "
             "%s/node_modules/.bin/redocly lint openapi.json --format=stylish 2>&1",
             s.dir, getenv("PWD") ? getenv("PWD") : ".");
    char said[16384];
    int rc = tu_capture(cmd, said, sizeof said);
    ck_assert_msg(rc == 0 && strstr(said, "Your API description is valid"), "redocly lint (%d):\n%s", rc, said);
    /* "You have N warnings" when there are (Node's own deprecation banner aside) */
    ck_assert_msg(!strstr(said, "You have"), "redocly lint warns:\n%s", said);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* The ETag of an answer's head (malloc'd), or NULL. */
static char *etag_of(const char *head)
{
    const char *e = strcasestr(head, "\r\nETag: ");
    return e ? strndup(e + 8, strcspn(e + 8, "\r\n")) : NULL;
}

/* Mission and plan GETs are kept rendered with a strong ETag: If-None-Match → 304; a
 * new revision or a delete is seen at once. */
START_TEST(cached_gets_and_etags)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    int64_t mission = 0;
    int64_t plan = tu_mission_and_plan(&s, "examples/missions/convex.json", &mission);
    char url[96], purl[96], inm[128], *head = NULL, *out = NULL;
    snprintf(url, sizeof url, "/api/missions/%lld", (long long)mission);
    snprintf(purl, sizeof purl, "/api/plans/%lld", (long long)plan);
    char *first = NULL;
    ck_assert_int_eq(tu_http_ex(&s, "GET", url, NULL, NULL, 0, NULL, &head, &first), 200);
    char *tag = etag_of(head);
    ck_assert_msg(tag && tag[0] == '"', "no strong ETag: %s", head);
    free(head);
    /* served again (from the cache): the same bytes; the stored document spliced in */
    ck_assert_int_eq(tu_http(&s, "GET", url, NULL, NULL, 0, NULL, &out), 200);
    ck_assert_str_eq(out, first);
    json_t *j = json_loads(out, 0, NULL);
    ck_assert(json_is_object(json_object_get(j, "document")));
    ck_assert_int_eq(json_integer_value(json_object_get(j, "current_revision")), 1);
    json_decref(j);
    free(out);
    snprintf(inm, sizeof inm, "If-None-Match: %s\r\n", tag);
    ck_assert_int_eq(tu_http_ex(&s, "GET", url, NULL, NULL, 0, inm, &head, &out), 304);
    ck_assert_str_eq(out, "");
    free(head);
    free(out);
    /* a new revision: a new tag, the old one no longer matches; the old revision's answer names the new current */
    char *doc = tu_file_text("examples/missions/convex.json");
    ck_assert_int_eq(tu_http(&s, "PUT", url, "application/json", doc, strlen(doc), NULL, NULL), 200);
    free(doc);
    ck_assert_int_eq(tu_http_ex(&s, "GET", url, NULL, NULL, 0, inm, &head, &out), 200);
    char *tag2 = etag_of(head);
    ck_assert_msg(tag2 && strcmp(tag, tag2), "the ETag did not change: %s", head);
    ck_assert_int_eq(json_integer_value(json_object_get(j = json_loads(out, 0, NULL), "revision")), 2);
    json_decref(j);
    free(head);
    free(out);
    char rurl[128];
    snprintf(rurl, sizeof rurl, "%s?revision=1", url);
    ck_assert_int_eq(tu_http(&s, "GET", rurl, NULL, NULL, 0, NULL, &out), 200);
    j = json_loads(out, 0, NULL);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "revision")), 1);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "current_revision")), 2);
    json_decref(j);
    free(out);
    /* the plan: tagged, 304 for its tag */
    ck_assert_int_eq(tu_http_ex(&s, "GET", purl, NULL, NULL, 0, NULL, &head, &out), 200);
    char *ptag = etag_of(head);
    ck_assert_ptr_nonnull(ptag);
    j = json_loads(out, 0, NULL);
    ck_assert(json_is_object(json_object_get(j, "plan")));
    json_decref(j);
    free(head);
    free(out);
    snprintf(inm, sizeof inm, "If-None-Match: \"x\", %s\r\n", ptag);
    ck_assert_int_eq(tu_http(&s, "GET", purl, NULL, NULL, 0, inm, NULL), 304);
    /* deleted: gone from the cache too */
    ck_assert_int_eq(tu_http(&s, "DELETE", url, NULL, NULL, 0, NULL, NULL), 200);
    ck_assert_int_eq(tu_http(&s, "GET", url, NULL, NULL, 0, NULL, NULL), 404);
    ck_assert_int_eq(tu_http(&s, "GET", purl, NULL, NULL, 0, NULL, NULL), 404);
    free(tag);
    free(tag2);
    free(ptag);
    free(first);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

TCase *tcase_abuse(void)
{
    TCase *tc = tcase_create("abuse");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, limits_see_the_client);
    tcase_add_test(tc, early_refusals);
    tcase_add_test(tc, slow_body_is_cut_off);
    tcase_add_test(tc, slowloris_is_cut_off);
    tcase_add_test(tc, faults_over_the_api);
    tcase_add_test(tc, metrics_promtool_clean);
    tcase_add_test(tc, openapi_lints_clean);
    tcase_add_test(tc, cached_gets_and_etags);
    return tc;
}
