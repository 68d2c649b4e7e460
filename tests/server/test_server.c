/* SPDX-License-Identifier: MIT
 * test_server.c — the real shoald ($SHOALD_BIN, default build/shoald) on free loopback
 * ports with a database in a temp directory, driven over HTTP and a websocket (a
 * small RFC 6455 client written here): the whole flow mission → plan → run → frames
 * → summary, every error status, persistence across a restart and a kill, concurrent
 * runs, a slow watcher beside a fast one, relayed NMEA, static files. Starting shoald
 * and the HTTP client are test_util's, shared with test_crash.c. */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../qgc_check.h"
#include "../test_util.h"

/* ---- a websocket client ---------------------------------------------------------------- */

typedef struct ws {
    int fd;
    char buf[1 << 20];
    size_t len;
} ws;

/* A handshake on path with extra header lines: the client, or NULL (with *head the
 * server's answer's first line when head is given) when the server did not upgrade. */
static ws *ws_try(const tu_server *s, int rcvbuf, const char *path, const char *headers, char *status_line, size_t n_line)
{
    ws *w = calloc(1, sizeof *w);
    w->fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (rcvbuf)
        setsockopt(w->fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    struct sockaddr_in sa = {.sin_family = AF_INET, .sin_port = htons((uint16_t)s->ws_port),
                             .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    ck_assert_int_eq(connect(w->fd, (struct sockaddr *)&sa, sizeof sa), 0);
    char req[1024];
    int rn = snprintf(req, sizeof req,
                      "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n%s\r\n",
                      path, headers);
    ck_assert(write(w->fd, req, (size_t)rn) == rn);
    /* the answer's head: a 101 and its headers, or a refusal (or a close) */
    char head[2048];
    size_t got = 0;
    while (got < sizeof head - 1) {
        ssize_t r = read(w->fd, head + got, 1);
        if (r != 1)
            break;
        got++;
        if (got >= 4 && !memcmp(head + got - 4, "\r\n\r\n", 4))
            break;
    }
    head[got] = '\0';
    if (status_line)
        snprintf(status_line, n_line, "%.*s", (int)strcspn(head, "\r\n"), head);
    if (!strstr(head, " 101 ")) {
        close(w->fd);
        free(w);
        return NULL;
    }
    /* RFC 6455's own example key and accept value */
    ck_assert(strstr(head, "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=") != NULL);
    return w;
}

static ws *ws_open(const tu_server *s, int rcvbuf)
{
    char line[256];
    ws *w = ws_try(s, rcvbuf, "/", "", line, sizeof line);
    ck_assert_msg(w != NULL, "no upgrade: %s", line);
    return w;
}

static void ws_send_op(ws *w, int op, const char *text)
{
    size_t n = strlen(text);
    unsigned char f[16 + 1024];
    ck_assert(n < 1024);
    int h = 0;
    f[h++] = (unsigned char)(0x80 | op);
    if (n < 126) {
        f[h++] = (unsigned char)(0x80 | n);
    } else {
        f[h++] = 0x80 | 126;
        f[h++] = (unsigned char)(n >> 8);
        f[h++] = (unsigned char)n;
    }
    unsigned char mask[4] = {0x12, 0x34, 0x56, 0x78};
    memcpy(f + h, mask, 4);
    h += 4;
    for (size_t i = 0; i < n; i++)
        f[h + (int)i] = (unsigned char)text[i] ^ mask[i % 4];
    ck_assert(write(w->fd, f, (size_t)h + n) == (ssize_t)((size_t)h + n));
}

/* The next text message (malloc'd), or NULL after timeout_s. */
static char *ws_recv(ws *w, double timeout_s)
{
    timeout_s *= tu_slack();
    double t0 = tu_now_s();
    for (;;) {
        if (w->len >= 2) {
            size_t n = w->buf[1] & 0x7f, h = 2;
            if (n == 126 && w->len >= 4) {
                n = ((size_t)(unsigned char)w->buf[2] << 8) | (unsigned char)w->buf[3];
                h = 4;
            } else if (n == 127 && w->len >= 10) {
                n = 0;
                for (int i = 0; i < 8; i++)
                    n = (n << 8) | (unsigned char)w->buf[2 + i];
                h = 10;
            } else if (n >= 126) {
                h = 0;
            }
            if (h && w->len >= h + n) {
                int op = w->buf[0] & 0x0f;
                char *m = strndup(w->buf + h, n);
                memmove(w->buf, w->buf + h + n, w->len - h - n);
                w->len -= h + n;
                if (op == 1)
                    return m;
                if (op == 9) /* a ping: a watcher that keeps up answers it (RFC 6455 §5.5.2) */
                    ws_send_op(w, 10, m);
                free(m);
                if (op == 8)
                    return NULL;
                continue;
            }
        }
        double left = timeout_s - (tu_now_s() - t0);
        if (left <= 0)
            return NULL;
        struct pollfd p = {w->fd, POLLIN, 0};
        if (poll(&p, 1, (int)(left * 1000) + 1) <= 0)
            return NULL;
        ssize_t r = read(w->fd, w->buf + w->len, sizeof w->buf - w->len);
        if (r <= 0)
            return NULL;
        w->len += (size_t)r;
    }
}

static void ws_send(ws *w, const char *text) { ws_send_op(w, 1, text); }

static void ws_subscribe(ws *w, int64_t run)
{
    char sub[64];
    snprintf(sub, sizeof sub, "{\"type\":\"subscribe\",\"run\":%lld}", (long long)run);
    ws_send(w, sub);
}

/* Waits for a frame of opcode op (skipping others); 1 when it came. */
static int ws_wait_op(ws *w, int op, double timeout_s)
{
    timeout_s *= tu_slack();
    double t0 = tu_now_s();
    while (tu_now_s() - t0 < timeout_s) {
        if (w->len >= 2 && (w->buf[1] & 0x7f) < 126 && w->len >= 2 + (size_t)(w->buf[1] & 0x7f)) {
            int got = w->buf[0] & 0x0f;
            size_t n = 2 + (size_t)(w->buf[1] & 0x7f);
            memmove(w->buf, w->buf + n, w->len - n);
            w->len -= n;
            if (got == op)
                return 1;
            continue;
        }
        struct pollfd p = {w->fd, POLLIN, 0};
        if (poll(&p, 1, 100) > 0) {
            ssize_t r = read(w->fd, w->buf + w->len, sizeof w->buf - w->len);
            if (r <= 0)
                return op == 8; /* closed outright counts as closed */
            w->len += (size_t)r;
        }
    }
    return 0;
}

static void ws_close(ws *w)
{
    close(w->fd);
    free(w);
}

static const char *type_of(json_t *j) { return json_string_value(json_object_get(j, "type")); }

/* ---- tests ---------------------------------------------------------------------------------- */

START_TEST(mission_plan_run_frames_summary)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    int64_t mission;
    int64_t plan = tu_mission_and_plan(&s, "examples/missions/convex.json", &mission);
    int64_t run = tu_start_run(&s, plan, "{\"seed\": 4, \"time_scale\": 0, \"rate_hz\": 20}");
    ws *w = ws_open(&s, 0);
    char *m = ws_recv(w, 5);
    json_t *j = json_loads(m, 0, NULL);
    ck_assert_str_eq(type_of(j), "hello");
    json_decref(j);
    free(m);
    ws_subscribe(w, run);
    int frames = 0, events = 0, statuses = 0, subscribed = 0, summary = 0, vehicles = 0;
    double last_t = -1;
    while (!summary && (m = ws_recv(w, 60))) {
        j = json_loads(m, 0, NULL);
        ck_assert_msg(j != NULL, "not JSON: %.200s", m);
        const char *t = type_of(j);
        if (!strcmp(t, "frame")) {
            frames++;
            double ts = json_real_value(json_object_get(j, "t_s"));
            ck_assert(ts >= last_t); /* in order */
            last_t = ts;
            vehicles = (int)json_array_size(json_object_get(j, "vehicles"));
        } else if (!strcmp(t, "event")) {
            events++;
        } else if (!strcmp(t, "status")) {
            statuses++;
        } else if (!strcmp(t, "subscribed")) {
            subscribed++;
        } else if (!strcmp(t, "summary")) {
            summary = 1;
            json_t *sm = json_object_get(j, "summary");
            ck_assert(json_is_true(json_object_get(sm, "finished")));
            ck_assert(json_real_value(json_object_get(sm, "coverage_fraction")) > 0.97);
        }
        json_decref(j);
        free(m);
    }
    ws_close(w);
    fprintf(stderr, "server flow: %d frames, %d events, %d status messages over the websocket\n", frames, events,
            statuses);
    ck_assert_int_eq(subscribed, 1);
    ck_assert(summary);
    ck_assert(frames > 5 && events > 5 && statuses >= 1);
    ck_assert_int_eq(vehicles, 1);
    tu_wait_state(&s, run, "finished", 10);
    char url[128];
    snprintf(url, sizeof url, "/api/runs/%lld/summary", (long long)run);
    j = tu_http_json(&s, "GET", url, NULL, 200);
    ck_assert(json_is_true(json_object_get(j, "final")));
    json_decref(j);
    snprintf(url, sizeof url, "/api/runs/%lld/events?limit=5", (long long)run);
    j = tu_http_json(&s, "GET", url, NULL, 200);
    ck_assert_int_eq(json_array_size(j), 5);
    json_decref(j);
    snprintf(url, sizeof url, "/api/runs/%lld/contacts", (long long)run);
    j = tu_http_json(&s, "GET", url, NULL, 200);
    ck_assert(json_array_size(j) >= 1); /* convex: two objects and a false alarm rate */
    json_decref(j);
    snprintf(url, sizeof url, "/api/runs/%lld/telemetry?vehicle=1&from=0&to=1000", (long long)run);
    j = tu_http_json(&s, "GET", url, NULL, 200);
    /* stored down-sampled: one a vehicle every 10 simulated seconds */
    ck_assert_msg(json_array_size(j) >= 99 && json_array_size(j) <= 101, "%zu rows", json_array_size(j));
    json_decref(j);
    static const char *const fmts[][2] = {{"geojson", "application/geo+json"},
                                           {"kml", "application/vnd.google-earth.kml+xml"},
                                           {"csv", "text/csv"},
                                           {"qgc", "application/json"}};
    for (int i = 0; i < 4; i++) {
        snprintf(url, sizeof url, "/api/plans/%lld/export?format=%s", (long long)plan, fmts[i][0]);
        char *out = NULL;
        ck_assert_int_eq(tu_http(&s, "GET", url, NULL, NULL, 0, NULL, &out), 200);
        ck_assert(strlen(out) > 100);
        free(out);
    }
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

static void expect_error(const tu_server *s, const char *method, const char *path, const char *type, const char *body,
                         size_t len, const char *headers, int status, const char *field)
{
    char *out = NULL;
    int st = tu_http(s, method, path, type, body, len, headers, &out);
    ck_assert_msg(st == status, "%s %s: %d, want %d: %.300s", method, path, st, status, out);
    json_t *j = json_loads(out, 0, NULL);
    ck_assert_msg(j != NULL, "%s %s: error body not JSON: %.200s", method, path, out);
    json_t *err = json_object_get(j, "error");
    ck_assert_ptr_nonnull(json_object_get(err, "code"));
    ck_assert_ptr_nonnull(json_object_get(err, "message"));
    if (field)
        ck_assert_msg(!strcmp(json_string_value(json_object_get(err, "field")), field), "%s %s: field %s, want %s",
                      method, path, json_string_value(json_object_get(err, "field")), field);
    json_decref(j);
    free(out);
}

START_TEST(every_error_status)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    int64_t mission;
    int64_t plan = tu_mission_and_plan(&s, "examples/missions/convex.json", &mission);
    json_t *before = tu_http_json(&s, "GET", "/api/missions", NULL, 200);
    const char *J = "application/json";
    expect_error(&s, "POST", "/api/missions", J, "{\"name\": ", 9, NULL, 400, "body");
    expect_error(&s, "POST", "/api/missions", "text/plain", "{}", 2, NULL, 415, "Content-Type");
    expect_error(&s, "POST", "/api/missions", J, "{\"name\": \"x\"}", 13, NULL, 422, NULL);
    /* a 422 lists every problem, each with its field */
    char *out = NULL;
    ck_assert_int_eq(tu_http(&s, "POST", "/api/missions", J, "{\"name\": \"x\"}", 13, NULL, &out), 422);
    json_t *j = json_loads(out, 0, NULL);
    ck_assert(json_array_size(json_object_get(j, "errors")) >= 3);
    json_decref(j);
    free(out);
    char *doc = tu_file_text("examples/missions/convex.json");
    char *bad = strdup(doc);
    char *veh = strstr(bad, "\"remus100\"");
    ck_assert_ptr_nonnull(veh);
    memcpy(veh, "\"nosuch00\"", 10);
    expect_error(&s, "POST", "/api/missions", J, bad, strlen(bad), NULL, 422, "fleet.vehicle");
    free(bad);
    size_t big = (4u << 20) + 10;
    char *huge = malloc(big);
    memset(huge, ' ', big);
    expect_error(&s, "POST", "/api/missions", J, huge, big, NULL, 413, "body");
    free(huge);
    expect_error(&s, "GET", "/api/missions/999", NULL, NULL, 0, NULL, 404, "id");
    expect_error(&s, "GET", "/api/missions/abc", NULL, NULL, 0, NULL, 400, "id");
    expect_error(&s, "GET", "/api/nosuch", NULL, NULL, 0, NULL, 404, "path");
    expect_error(&s, "DELETE", "/api/health", NULL, NULL, 0, NULL, 405, "method");
    /* a revision that moved on */
    char url[128];
    snprintf(url, sizeof url, "/api/missions/%lld", (long long)mission);
    ck_assert_int_eq(tu_http(&s, "PUT", url, J, doc, strlen(doc), "If-Match: 1\r\n", NULL), 200);
    expect_error(&s, "PUT", url, J, doc, strlen(doc), "If-Match: 1\r\n", 409, "revision");
    /* runs: bad parameters name their field */
    snprintf(url, sizeof url, "/api/plans/%lld/runs", (long long)plan);
    expect_error(&s, "POST", url, J, "{\"seed\": -1}", 12, NULL, 422, "seed");
    expect_error(&s, "POST", url, J, "{\"rate_hz\": 0}", 14, NULL, 422, "rate_hz");
    expect_error(&s, "POST", url, J, "{\"faults\": \"warp:1@3\"}", 22, NULL, 422, "faults");
    expect_error(&s, "POST", url, J, "{\"faults\": \"thruster:2@3\"}", 26, NULL, 422, "faults");
    expect_error(&s, "POST", url, J, "{\"sead\": 1}", 11, NULL, 422, "sead");
    expect_error(&s, "POST", "/api/plans/77/runs", J, "{}", 2, NULL, 404, NULL);
    expect_error(&s, "POST", "/api/runs/1/pause", NULL, NULL, 0, NULL, 404, "id");
    expect_error(&s, "GET", "/api/runs/1/summary", NULL, NULL, 0, NULL, 404, "id");
    expect_error(&s, "GET", "/api/missions?limit=0", NULL, NULL, 0, NULL, 400, "limit");
    expect_error(&s, "GET", "/api/plans/1/export?format=pdf", NULL, NULL, 0, NULL, 400, "format");
    /* nothing stored changed but the one good PUT */
    json_t *after = tu_http_json(&s, "GET", "/api/missions", NULL, 200);
    ck_assert_int_eq(json_integer_value(json_object_get(after, "total")), json_integer_value(json_object_get(before, "total")));
    json_t *runs = tu_http_json(&s, "GET", "/api/runs", NULL, 200);
    ck_assert_int_eq(json_integer_value(json_object_get(runs, "total")), 0);
    json_decref(runs);
    json_decref(before);
    json_decref(after);
    free(doc);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

START_TEST(restart_keeps_everything_and_interrupts_runs)
{
    tu_server s;
    tu_start(&s, 1, NULL); /* with the demo mission */
    json_t *ms = tu_http_json(&s, "GET", "/api/missions", NULL, 200);
    ck_assert_int_eq(json_integer_value(json_object_get(ms, "total")), 1);
    json_decref(ms);
    int64_t mission;
    int64_t plan = tu_mission_and_plan(&s, "tests/data/mc-box.json", &mission);
    /* paced: still flying when the server goes */
    int64_t run = tu_start_run(&s, plan, "{\"seed\": 2, \"time_scale\": 100, \"rate_hz\": 2}");
    tu_wait_state(&s, run, "running", 10);
    usleep(3000000); /* a few lanes flown: events to keep */
    tu_stop(&s, SIGTERM);
    tu_start(&s, 0, NULL);
    json_t *r = tu_run_state(&s, run);
    ck_assert_str_eq(json_string_value(json_object_get(r, "state")), "interrupted");
    json_decref(r);
    /* what the run said and where it went before the stop is still there */
    char eurl[96];
    snprintf(eurl, sizeof eurl, "/api/runs/%lld/telemetry?vehicle=1", (long long)run);
    json_t *tel = tu_http_json(&s, "GET", eurl, NULL, 200);
    ck_assert(json_array_size(tel) >= 1);
    json_decref(tel);
    snprintf(eurl, sizeof eurl, "/api/runs/%lld/events", (long long)run);
    json_t *evs = tu_http_json(&s, "GET", eurl, NULL, 200);
    ck_assert(json_array_size(evs) >= 1); /* at least the launch-time events */
    json_decref(evs);
    ms = tu_http_json(&s, "GET", "/api/missions", NULL, 200);
    ck_assert_int_eq(json_integer_value(json_object_get(ms, "total")), 2); /* the demo is not loaded twice */
    json_decref(ms);
    char url[64];
    snprintf(url, sizeof url, "/api/plans/%lld", (long long)plan);
    json_decref(tu_http_json(&s, "GET", url, NULL, 200));
    /* killed outright mid-run: the same after the restart */
    int64_t run2 = tu_start_run(&s, plan, "{\"seed\": 3, \"time_scale\": 20}");
    tu_wait_state(&s, run2, "running", 10);
    tu_stop(&s, SIGKILL);
    tu_start(&s, 0, NULL);
    r = tu_run_state(&s, run2);
    ck_assert_str_eq(json_string_value(json_object_get(r, "state")), "interrupted");
    json_decref(r);
    /* and it can be flown again from its seed */
    int64_t run3 = tu_start_run(&s, plan, "{\"seed\": 3, \"time_scale\": 0}");
    tu_wait_state(&s, run3, "finished", 60);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

START_TEST(concurrent_runs_and_control)
{
    tu_server s;
    tu_start(&s, 1, "--demo '' --workers 2");
    int64_t mission;
    int64_t plan = tu_mission_and_plan(&s, "tests/data/mc-box.json", &mission);
    int64_t a = tu_start_run(&s, plan, "{\"seed\": 1}"), b = tu_start_run(&s, plan, "{\"seed\": 2}"),
            c = tu_start_run(&s, plan, "{\"seed\": 3, \"time_scale\": 50}");
    tu_wait_state(&s, a, "finished", 60);
    tu_wait_state(&s, b, "finished", 60);
    tu_wait_state(&s, c, "running", 60);
    char url[64];
    snprintf(url, sizeof url, "/api/runs/%lld/pause", (long long)c);
    json_decref(tu_http_json(&s, "POST", url, NULL, 200));
    tu_wait_state(&s, c, "paused", 10);
    json_t *r1 = tu_run_state(&s, c);
    usleep(500000);
    json_t *r2 = tu_run_state(&s, c);
    ck_assert(json_real_value(json_object_get(r1, "t_s")) == json_real_value(json_object_get(r2, "t_s")));
    json_decref(r1);
    json_decref(r2);
    /* an operator command goes over the modelled links: accepted now, acted on later */
    snprintf(url, sizeof url, "/api/runs/%lld/resume", (long long)c);
    json_decref(tu_http_json(&s, "POST", url, NULL, 200));
    snprintf(url, sizeof url, "/api/runs/%lld/commands", (long long)c);
    json_decref(tu_http_json(&s, "POST", url, "{\"command\": \"hold\"}", 202));
    expect_error(&s, "POST", url, "application/json", "{\"command\": \"dive\"}", 19, NULL, 422, "command");
    expect_error(&s, "POST", url, "application/json", "{\"command\": \"return\"}", 21, NULL, 422, "vehicle");
    snprintf(url, sizeof url, "/api/runs/%lld/stop", (long long)c);
    json_decref(tu_http_json(&s, "POST", url, NULL, 200));
    tu_wait_state(&s, c, "stopped", 10);
    expect_error(&s, "POST", url, NULL, NULL, 0, NULL, 409, "id");
    /* the two seeds flew different runs */
    snprintf(url, sizeof url, "/api/runs/%lld/summary", (long long)a);
    json_t *sa = tu_http_json(&s, "GET", url, NULL, 200);
    snprintf(url, sizeof url, "/api/runs/%lld/summary", (long long)b);
    json_t *sb = tu_http_json(&s, "GET", url, NULL, 200);
    ck_assert(json_real_value(json_object_get(json_object_get(sa, "summary"), "nav_error_rms_m")) !=
              json_real_value(json_object_get(json_object_get(sb, "summary"), "nav_error_rms_m")));
    json_decref(sa);
    json_decref(sb);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

START_TEST(slow_watcher_does_not_stall_others)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    int64_t mission;
    int64_t plan = tu_mission_and_plan(&s, "tests/data/mc-box.json", &mission);
    /* a slow watcher with a tiny receive buffer that stops reading, and a fast one */
    ws *slow = ws_open(&s, 2048), *fast = ws_open(&s, 0);
    free(ws_recv(slow, 5));
    free(ws_recv(fast, 5));
    int64_t run = tu_start_run(&s, plan, "{\"seed\": 5, \"time_scale\": 150, \"rate_hz\": 100}");
    ws_subscribe(slow, run);
    ws_subscribe(fast, run);
    int frames = 0, summary = 0;
    double t0 = tu_now_s();
    char *m;
    while (!summary && (m = ws_recv(fast, 60))) {
        json_t *j = json_loads(m, 0, NULL);
        frames += !strcmp(type_of(j), "frame");
        summary = !strcmp(type_of(j), "summary");
        json_decref(j);
        free(m);
    }
    double wall = tu_now_s() - t0;
    ck_assert(summary);
    /* the fast watcher got its frames at the asked rate (give or take the pace) */
    fprintf(stderr, "server fan-out: fast watcher %d frames in %.1f s\n", frames, wall);
    ck_assert_msg(frames > 40 * wall, "%d frames in %.1f s", frames, wall);
    char *out = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/metrics", NULL, NULL, 0, NULL, &out), 200);
    char *d = strstr(out, "\nshoal_ws_frames_dropped_total ");
    ck_assert_ptr_nonnull(d);
    long dropped = atol(d + strlen("\nshoal_ws_frames_dropped_total "));
    fprintf(stderr, "server fan-out: %ld frames dropped for the slow watcher\n", dropped);
    ck_assert(dropped > 0);
    ck_assert(strstr(out, "shoal_http_requests_total{route=\"POST /api/plans/{id}/runs\",status=\"201\"} 1"));
    free(out);
    ws_close(slow);
    ws_close(fast);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* The next frame's first vehicle (a new reference), or NULL after timeout_s. */
static json_t *next_vehicle(ws *w, double timeout_s)
{
    double t0 = tu_now_s();
    char *m;
    while (tu_now_s() - t0 < timeout_s && (m = ws_recv(w, timeout_s))) {
        json_t *j = json_loads(m, 0, NULL);
        free(m);
        json_t *v = j && !strcmp(type_of(j), "frame") ? json_incref(json_array_get(json_object_get(j, "vehicles"), 0)) : NULL;
        json_decref(j);
        if (v)
            return v;
    }
    return NULL;
}

static const char *mode_of(json_t *v) { return json_string_value(json_object_get(v, "mode")); }

START_TEST(vehicle_panel_commands)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    int64_t plan = tu_mission_and_plan(&s, "tests/data/mc-box.json", NULL);
    /* paced, so that it still flies while the commands travel the links */
    int64_t run = tu_start_run(&s, plan, "{\"seed\": 6, \"time_scale\": 20, \"rate_hz\": 10}");
    tu_wait_state(&s, run, "running", 10);
    ws *w = ws_open(&s, 0);
    free(ws_recv(w, 5));
    ws_subscribe(w, run);
    /* the frame carries the autopilot's set points and the swath */
    json_t *v = next_vehicle(w, 10);
    ck_assert_ptr_nonnull(v);
    ck_assert(json_is_number(json_object_get(v, "heading_sp_deg")) && json_is_number(json_object_get(v, "depth_sp_m")) &&
              json_is_number(json_object_get(v, "speed_sp_mps")) && json_is_number(json_object_get(v, "swath_m")));
    json_decref(v);
    char url[96], gurl[96];
    snprintf(url, sizeof url, "/api/runs/%lld/commands", (long long)run);
    snprintf(gurl, sizeof gurl, "/api/runs/%lld/vehicles/1/gains", (long long)run);
    json_t *g = tu_http_json(&s, "GET", gurl, NULL, 200);
    json_t *gains = json_object_get(g, "gains");
    ck_assert(json_real_value(json_object_get(json_object_get(gains, "heading"), "kp")) > 1);
    ck_assert(json_is_number(json_object_get(json_object_get(gains, "depth"), "kd")));
    ck_assert_ptr_null(json_object_get(json_object_get(gains, "speed"), "kd"));
    json_decref(g);
    /* new gains: accepted at once, flown once they have reached the vehicle */
    json_decref(tu_http_json(&s, "POST", url, "{\"command\":\"gains\",\"vehicle\":1,\"gains\":{\"heading\":{\"kp\":1.25}}}", 202));
    double t0 = tu_now_s(), kp = 0;
    while (kp != 1.25 && tu_now_s() - t0 < 20) {
        usleep(100000);
        g = tu_http_json(&s, "GET", gurl, NULL, 200);
        kp = json_real_value(json_object_get(json_object_get(json_object_get(g, "gains"), "heading"), "kp"));
        json_decref(g);
    }
    ck_assert_msg(kp == 1.25, "heading kp %g", kp);
    /* tele-operation shows in the frames, without set points; auto ends it */
    json_decref(tu_http_json(&s, "POST", url,
                          "{\"command\":\"teleop\",\"vehicle\":1,\"rudder_deg\":10,\"stern_deg\":-2,\"rpm\":1400}", 202));
    int teleop = 0;
    for (t0 = tu_now_s(); !teleop && tu_now_s() - t0 < 20 && (v = next_vehicle(w, 5));) {
        teleop = !strcmp(mode_of(v), "teleop");
        if (teleop)
            ck_assert(json_is_null(json_object_get(v, "heading_sp_deg")));
        json_decref(v);
    }
    ck_assert(teleop);
    json_decref(tu_http_json(&s, "POST", url, "{\"command\":\"auto\",\"vehicle\":1}", 202));
    for (t0 = tu_now_s(); teleop && tu_now_s() - t0 < 20 && (v = next_vehicle(w, 5));) {
        teleop = !strcmp(mode_of(v), "teleop");
        json_decref(v);
    }
    ck_assert(!teleop);
    json_decref(tu_http_json(&s, "POST", url,
                          "{\"command\":\"waypoints\",\"vehicle\":1,\"waypoints\":[{\"lon\":-122.006,\"lat\":36.9425,"
                          "\"depth_m\":5},{\"lon\":-122.0055,\"lat\":36.943,\"depth_m\":8}]}",
                          202));
    /* every bad value names its field */
    static const char *const bad[][2] = {
        {"{\"command\":\"gains\",\"vehicle\":1,\"gains\":{\"heading\":{\"kp\":-1}}}", "gains.heading.kp"},
        {"{\"command\":\"gains\",\"vehicle\":1,\"gains\":{\"yaw\":{\"kp\":1}}}", "gains.yaw"},
        {"{\"command\":\"gains\",\"vehicle\":2,\"gains\":{\"pitch\":{\"kd\":1}}}", "vehicle"},
        {"{\"command\":\"teleop\",\"vehicle\":1,\"rudder_deg\":45,\"stern_deg\":0,\"rpm\":1000}", "rudder_deg"},
        {"{\"command\":\"teleop\",\"vehicle\":1,\"rudder_deg\":0,\"stern_deg\":0}", "rpm"},
        {"{\"command\":\"auto\"}", "vehicle"},
        {"{\"command\":\"waypoints\",\"vehicle\":1,\"waypoints\":[]}", "waypoints"},
        {"{\"command\":\"waypoints\",\"vehicle\":1,\"waypoints\":[{\"lon\":-122.006,\"lat\":95,\"depth_m\":5}]}",
         "waypoints[0].lat"},
        {"{\"command\":\"waypoints\",\"vehicle\":1,\"waypoints\":[{\"lon\":-122.006,\"lat\":36.9425,\"depth_m\":5},"
         "{\"lon\":-122.006,\"lat\":36.9425,\"depth_m\":300}]}",
         "waypoints[1].depth_m"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        expect_error(&s, "POST", url, "application/json", bad[i][0], strlen(bad[i][0]), NULL, 422, bad[i][1]);
    snprintf(gurl, sizeof gurl, "/api/runs/%lld/vehicles/9/gains", (long long)run);
    expect_error(&s, "GET", gurl, NULL, NULL, 0, NULL, 404, "vehicle");
    snprintf(gurl, sizeof gurl, "/api/runs/%lld/vehicles/one/gains", (long long)run);
    expect_error(&s, "GET", gurl, NULL, NULL, 0, NULL, 400, "vehicle");
    snprintf(url, sizeof url, "/api/runs/%lld/stop", (long long)run);
    json_decref(tu_http_json(&s, "POST", url, NULL, 200));
    tu_wait_state(&s, run, "stopped", 10);
    /* once the pool has let the stopped run go, it has no gains to show */
    snprintf(gurl, sizeof gurl, "/api/runs/%lld/vehicles/1/gains", (long long)run);
    for (t0 = tu_now_s(); tu_now_s() - t0 < 5 && tu_http(&s, "GET", gurl, NULL, NULL, 0, NULL, NULL) == 200;)
        usleep(50000);
    expect_error(&s, "GET", gurl, NULL, NULL, 0, NULL, 409, "id");
    ws_close(w);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* A one-tile MBTiles chart made with the sqlite3 tool: z 1, x 1, XYZ y 0 (TMS row 1). */
static void make_chart(const char *path)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd,
             "sqlite3 %s \"CREATE TABLE metadata(name TEXT, value TEXT); INSERT INTO metadata VALUES('format','png');"
             " CREATE TABLE tiles(zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB);"
             " INSERT INTO tiles VALUES(1, 1, 1, X'89504E470D0A1A0A');\"",
             path);
    ck_assert_int_eq(system(cmd), 0);
}

START_TEST(relayed_nmea_and_static_files)
{
    tu_server s;
    char chart[] = "/tmp/shoal-chart-XXXXXX.mbtiles";
    int cfd = mkstemps(chart, 8);
    ck_assert(cfd >= 0);
    close(cfd);
    unlink(chart);
    make_chart(chart);
    char extra[128];
    snprintf(extra, sizeof extra, "--demo '' --tiles %s", chart);
    tu_start(&s, 1, extra);
    /* charts at sea: the tile comes from the MBTiles file, TMS rows flipped to XYZ */
    char *tile = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/tiles/1/1/0.png", NULL, NULL, 0, NULL, &tile), 200);
    ck_assert(memcmp(tile, "\x89PNG", 4) == 0);
    free(tile);
    expect_error(&s, "GET", "/tiles/1/0/0", NULL, NULL, 0, NULL, 404, "tile");
    expect_error(&s, "GET", "/tiles/1/5/0", NULL, NULL, 0, NULL, 400, "tile");
    /* the map's own requests: where the chart has no tile, a transparent one */
    ck_assert_int_eq(tu_http(&s, "GET", "/tiles/1/0/0?blank=1", NULL, NULL, 0, NULL, &tile), 200);
    ck_assert(memcmp(tile, "\x89PNG", 4) == 0);
    free(tile);
    expect_error(&s, "GET", "/tiles/1/5/0?blank=1", NULL, NULL, 0, NULL, 400, "tile");
    unlink(chart);
    ws *w = ws_open(&s, 0);
    free(ws_recv(w, 5));
    ws_send(w, "{\"type\":\"subscribe\",\"relay\":\"boat-1\"}");
    char *m = ws_recv(w, 5);
    ck_assert(strstr(m, "subscribed"));
    free(m);
    const char *nmea = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n"
                       "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A\r\n";
    char *out = NULL;
    ck_assert_int_eq(tu_http(&s, "POST", "/api/relays/boat-1/telemetry", "text/plain", nmea, strlen(nmea), NULL, &out), 202);
    ck_assert(strstr(out, "\"accepted\":1"));
    free(out);
    m = ws_recv(w, 5);
    ck_assert_msg(m && strstr(m, "\"relay\":\"boat-1\"") && strstr(m, "48.1173"), "%s", m ? m : "(none)");
    free(m);
    /* a ping gets its pong; a close its close */
    ws_send_op(w, 9, "hi");
    ck_assert(ws_wait_op(w, 10, 5));
    ws_send(w, "{\"type\":\"dance\"}");
    m = ws_recv(w, 5);
    ck_assert_msg(m && strstr(m, "\"error\""), "%s", m ? m : "(none)");
    free(m);
    ws_send_op(w, 8, "");
    ck_assert(ws_wait_op(w, 8, 5));
    ws_close(w);
    const char *bad = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*48\r\n";
    expect_error(&s, "POST", "/api/relays/boat-1/telemetry", "text/plain", bad, strlen(bad), NULL, 422, "line 1: checksum");
    expect_error(&s, "POST", "/api/relays/boat-1/telemetry", "image/png", "x", 1, NULL, 415, "Content-Type");
    json_t *t = tu_http_json(&s, "GET", "/api/relays/boat-1/telemetry", NULL, 200);
    ck_assert_int_eq(json_array_size(t), 1);
    json_decref(t);
    json_t *rl = tu_http_json(&s, "GET", "/api/relays", NULL, 200);
    ck_assert_int_eq(json_array_size(json_object_get(rl, "relays")), 1);
    json_decref(rl);
    /* static files: the UI, its type, no traversal, no listing */
    out = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/", NULL, NULL, 0, NULL, &out), 200);
    ck_assert(strstr(out, "Shoal"));
    free(out);
    expect_error(&s, "GET", "/../engine/vehicles/remus100.json", NULL, NULL, 0, NULL, 400, "path");
    expect_error(&s, "GET", "/%2e%2e/README.md", NULL, NULL, 0, NULL, 400, "path");
    expect_error(&s, "GET", "/nosuch.js", NULL, NULL, 0, NULL, 404, "path");
    expect_error(&s, "POST", "/index.html", NULL, NULL, 0, NULL, 405, "method");
    json_t *api = tu_http_json(&s, "GET", "/api/openapi.json", NULL, 200);
    ck_assert(json_object_get(json_object_get(api, "paths"), "/api/plans/{id}/runs"));
    json_decref(api);
    json_t *v = tu_http_json(&s, "GET", "/api/vehicles", NULL, 200);
    ck_assert(json_array_size(json_object_get(v, "vehicles")) >= 3);
    json_decref(v);
    json_decref(tu_http_json(&s, "GET", "/api/vehicles/remus100", NULL, 200));
    expect_error(&s, "GET", "/api/vehicles/..%2fx", NULL, NULL, 0, NULL, 404, NULL);
    json_t *c = tu_http_json(&s, "GET", "/api/config", NULL, 200);
    ck_assert_int_eq(json_integer_value(json_object_get(c, "ws_port")), s.ws_port);
    json_decref(c);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* Identification over the API: a first-order yaw plant's log fitted, the series thinned
 * for plotting, and every kind of refusal with its field. */
START_TEST(identify_over_the_api)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    /* r/δ = 0.4/(3 s + 1) under rudder steps, 10 Hz for 200 s, integrated exactly */
    size_t cap = 1 << 16, w = 0;
    char *csv = malloc(cap);
    w += (size_t)snprintf(csv + w, cap - w, "t,delta_r,r\n");
    double r = 0;
    for (int i = 0; i <= 2000; i++) {
        double t = 0.1 * i, d = ((int)(t / 25) % 2 ? -0.1 : 0.1) * (t >= 10);
        w += (size_t)snprintf(csv + w, cap - w, "%.1f,%.3f,%.6f\n", t, d, r);
        r = r * exp(-0.1 / 3) + 0.4 * d * (1 - exp(-0.1 / 3));
    }
    char *out = NULL;
    ck_assert_int_eq(tu_http(&s, "POST", "/api/identify/yaw?no_bias=1", "text/csv", csv, w, NULL, &out), 200);
    json_t *j = json_loads(out, 0, NULL);
    ck_assert_ptr_nonnull(j);
    ck_assert(fabs(json_number_value(json_object_get(j, "K")) - 0.4) < 0.01);
    ck_assert(fabs(json_number_value(json_object_get(j, "T")) - 3.0) < 0.1);
    size_t pts = json_array_size(json_object_get(json_object_get(j, "series"), "r_fit"));
    ck_assert_msg(pts > 900 && pts <= 2000, "%zu points", pts);
    json_decref(j);
    free(out);
    expect_error(&s, "POST", "/api/identify/yaw", "application/json", "{}", 2, NULL, 415, "Content-Type");
    expect_error(&s, "POST", "/api/identify/sway", "text/csv", csv, w, NULL, 404, "kind");
    expect_error(&s, "POST", "/api/identify/yaw?vehicle=nope", "text/csv", csv, w, NULL, 422, "vehicle");
    expect_error(&s, "POST", "/api/identify/yaw?speed=-1", "text/csv", csv, w, NULL, 400, "speed");
    expect_error(&s, "POST", "/api/identify/yaw?columns=r", "text/csv", csv, w, NULL, 422, "columns");
    expect_error(&s, "POST", "/api/identify/pitch", "text/csv", csv, w, NULL, 422, "delta_s");
    expect_error(&s, "POST", "/api/identify/validate", "text/csv", csv, w, NULL, 422, "vehicle");
    const char *bad = "t,delta_r,r\n0,0,0\n1,0.1,x\n";
    expect_error(&s, "POST", "/api/identify/yaw", "text/csv", bad, strlen(bad), NULL, 422, "row");
    free(csv);
    tu_stop(&s, SIGTERM);
}
END_TEST

START_TEST(configuration_from_file_and_environment)
{
    tu_server s;
    tu_server_init(&s);
    /* the ports from a config file, the websocket URL from the environment, the database
     * from the flags tu_start() adds: flags over environment over file */
    char conf[128], text[256];
    snprintf(conf, sizeof conf, "%s/shoald.conf", s.dir);
    FILE *f = fopen(conf, "w");
    ck_assert_ptr_nonnull(f);
    snprintf(text, sizeof text, "# test\nworkers = 3\nws_url = /from-file\ndemo =\n");
    fputs(text, f);
    fclose(f);
    char extra[256];
    snprintf(extra, sizeof extra, "--config %s", conf);
    setenv("SHOAL_WS_URL", "/ws", 1);
    tu_start(&s, 0, extra);
    unsetenv("SHOAL_WS_URL");
    json_t *c = tu_http_json(&s, "GET", "/api/config", NULL, 200);
    ck_assert_str_eq(json_string_value(json_object_get(c, "ws_url")), "/ws");
    json_decref(c);
    json_t *ms = tu_http_json(&s, "GET", "/api/missions", NULL, 200);
    ck_assert_int_eq(json_integer_value(json_object_get(ms, "total")), 0); /* demo = (none) */
    json_decref(ms);
    tu_stop(&s, SIGTERM);
    /* a bad key is refused with its line */
    f = fopen(conf, "w");
    fputs("port = 1\nwrokers = 2\n", f);
    fclose(f);
    const char *bin = getenv("SHOALD_BIN");
    char cmd[512];
    snprintf(cmd, sizeof cmd, "%s --config %s 2>&1 | grep -q 'shoald.conf:2: unknown key \"wrokers\"'",
             bin ? bin : "build/shoald", conf);
    ck_assert_int_eq(system(cmd), 0);
    tu_cleanup(&s);
}
END_TEST

/* ---- access, limits ------------------------------------------------------------------- */

/* `shoald token create` on the server's database, while it runs: the token. */
static int shoald_tool(const tu_server *s, const char *args)
{
    const char *bin = getenv("SHOALD_BIN");
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "%s %s --db %s/shoal.db >/dev/null 2>&1", bin ? bin : "build/shoald", args, s->dir);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int status_as(const tu_server *s, const char *method, const char *path, const char *token, const char *body)
{
    char hdr[128] = "";
    if (token)
        snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", token);
    char *out = NULL;
    int st = tu_http(s, method, path, body ? "application/json" : NULL, body, body ? strlen(body) : 0, hdr, &out);
    free(out);
    return st;
}

static const char *role_of(const tu_server *s, const char *path_with_token, const char *token, json_t **keep)
{
    char hdr[128] = "";
    if (token)
        snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", token);
    char *out = NULL;
    ck_assert_int_eq(tu_http(s, "GET", path_with_token, NULL, NULL, 0, hdr, &out), 200);
    *keep = json_loads(out, 0, NULL);
    free(out);
    return json_string_value(json_object_get(*keep, "role"));
}

START_TEST(access_tokens_and_roles)
{
    tu_server s;
    tu_start(&s, 1, "--demo '' --ws-per-token 2");
    json_t *j = tu_http_json(&s, "GET", "/api/config", NULL, 200);
    ck_assert_str_eq(json_string_value(json_object_get(j, "auth")), "none");
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(j, "limits"), "ws_clients_per_token")), 2);
    json_decref(j);
    json_t *k = NULL;
    ck_assert_str_eq(role_of(&s, "/api/whoami", NULL, &k), "open");
    json_decref(k);

    /* tokens made beside the running server take effect at once */
    char op[64], vw[64];
    tu_make_token(&s, "operator", "ops", op);
    tu_make_token(&s, "viewer", "screen", vw);
    ck_assert_int_ne(shoald_tool(&s, "token create --role viewer --name screen"), 0); /* a live name */
    ck_assert_int_ne(shoald_tool(&s, "token create --role admin --name x"), 0);
    j = tu_http_json(&s, "GET", "/api/config", NULL, 200);
    ck_assert_str_eq(json_string_value(json_object_get(j, "auth")), "token");
    json_decref(j);
    json_decref(tu_http_json(&s, "GET", "/api/health", NULL, 200));
    char *out = NULL, *head = NULL;
    ck_assert_int_eq(tu_http_ex(&s, "GET", "/index.html", NULL, NULL, 0, NULL, NULL, &out), 200); /* the UI loads to ask */
    free(out);
    ck_assert_int_eq(tu_http_ex(&s, "GET", "/api/missions", NULL, NULL, 0, NULL, &head, &out), 401);
    ck_assert_msg(strstr(head, "WWW-Authenticate: Bearer realm=\"shoal\"") != NULL, "%s", head);
    free(head);
    free(out);
    expect_error(&s, "GET", "/api/missions", NULL, NULL, 0, NULL, 401, "token");
    expect_error(&s, "GET", "/api/nosuch", NULL, NULL, 0, NULL, 401, "token"); /* no probing of routes */
    expect_error(&s, "GET", "/metrics", NULL, NULL, 0, NULL, 401, "token");
    expect_error(&s, "GET", "/api/missions", NULL, NULL, 0, "Authorization: Bearer nope\r\n", 401, "token");
    expect_error(&s, "GET", "/api/missions", NULL, NULL, 0,
                 "Authorization: Bearer shoal_000000000000000000000000000000000000000000000000\r\n", 401, "token");
    /* the viewer reads, and is refused every write with 403 */
    ck_assert_int_eq(status_as(&s, "GET", "/api/missions", vw, NULL), 200);
    ck_assert_int_eq(status_as(&s, "GET", "/metrics", vw, NULL), 200);
    ck_assert_int_eq(status_as(&s, "GET", "/api/nosuch", vw, NULL), 404);
    ck_assert_str_eq(role_of(&s, "/api/whoami", vw, &k), "viewer");
    ck_assert_str_eq(json_string_value(json_object_get(k, "name")), "screen");
    json_decref(k);
    char *doc = tu_file_text("examples/missions/convex.json");
    ck_assert_int_eq(status_as(&s, "POST", "/api/missions", vw, doc), 403);
    expect_error(&s, "DELETE", "/api/missions/1", NULL, NULL, 0, NULL, 401, "token");
    char hdr[128];
    snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", vw);
    expect_error(&s, "DELETE", "/api/missions/1", NULL, NULL, 0, hdr, 403, "token");
    /* the operator writes; the token may also come as ?access_token= */
    ck_assert_int_eq(status_as(&s, "POST", "/api/missions", op, doc), 201);
    ck_assert_int_eq(status_as(&s, "GET", "/api/missions/1", vw, NULL), 200);
    char path[160];
    snprintf(path, sizeof path, "/api/whoami?access_token=%s", op);
    ck_assert_str_eq(role_of(&s, path, NULL, &k), "operator");
    json_decref(k);
    /* a viewer may run an identification: it stores nothing */
    const char *csv = "t,u,force\n0,0.5,2\n1,1.0,6\n2,1.5,12\n3,2.0,20\n4,2.5,30\n5,3.0,42\n";
    snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", vw);
    ck_assert_int_eq(tu_http(&s, "POST", "/api/identify/surge", "text/csv", csv, strlen(csv), hdr, &out), 200);
    free(out);

    /* the websocket: no token, no upgrade; a token by header or by query; at most 2 each */
    char line[256];
    ck_assert_ptr_null(ws_try(&s, 0, "/", "", line, sizeof line));
    char wsh[128];
    snprintf(wsh, sizeof wsh, "Authorization: Bearer %s\r\n", vw);
    ws *w1 = ws_try(&s, 0, "/", wsh, line, sizeof line);
    ck_assert_msg(w1 != NULL, "viewer refused: %s", line);
    snprintf(path, sizeof path, "/?access_token=%s", vw);
    ws *w2 = ws_try(&s, 0, path, "", line, sizeof line);
    ck_assert_msg(w2 != NULL, "viewer by query refused: %s", line);
    char *hello = ws_recv(w2, 5);
    ck_assert_ptr_nonnull(hello);
    free(hello);
    ck_assert_ptr_null(ws_try(&s, 0, path, "", line, sizeof line)); /* a third for the viewer */
    snprintf(path, sizeof path, "/?access_token=%s", op);
    ws *w3 = ws_try(&s, 0, path, "", line, sizeof line);
    ck_assert_msg(w3 != NULL, "operator refused: %s", line);
    ws_close(w1);
    ws_close(w2);
    ws_close(w3);

    /* revoked: refused from the next request on */
    ck_assert_int_eq(shoald_tool(&s, "token revoke screen"), 0);
    ck_assert_int_ne(shoald_tool(&s, "token revoke screen"), 0);
    ck_assert_int_eq(status_as(&s, "GET", "/api/missions", vw, NULL), 401);
    ck_assert_int_eq(status_as(&s, "GET", "/api/missions", op, NULL), 200);
    free(doc);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* Issue 18: the websocket port answers plain HTTP (426 at /, 404 elsewhere, a handshake
 * to another path 404 too), a revoked token's watchers are closed, and a run's ended_at
 * is null until it ends. */
START_TEST(websocket_port_and_revocation)
{
    tu_server s;
    tu_start(&s, 1, "--demo ''");
    tu_server w = s;
    w.port = s.ws_port; /* plain HTTP to the websocket port */
    char *out = NULL, *head = NULL;
    ck_assert_int_eq(tu_http_ex(&w, "GET", "/", NULL, NULL, 0, NULL, &head, &out), 426);
    ck_assert_msg(strcasestr(head, "upgrade: websocket") != NULL, "%s", head);
    ck_assert_msg(strstr(out, "\"field\":\"Upgrade\"") != NULL, "%s", out);
    free(head);
    free(out);
    ck_assert_int_eq(tu_http_ex(&w, "GET", "/nosuch", NULL, NULL, 0, NULL, NULL, &out), 404);
    ck_assert_msg(strstr(out, "\"code\":\"ENOTFOUND\"") != NULL, "%s", out);
    free(out);
    char line[256] = "";
    ck_assert_ptr_null(ws_try(&s, 0, "/nosuch", "", line, sizeof line));
    ck_assert_msg(strstr(line, " 404") != NULL, "%s", line);

    /* ended_at: null while the run flies, a time once it has ended */
    int64_t plan = tu_mission_and_plan(&s, "examples/missions/convex.json", NULL);
    int64_t run = tu_start_run(&s, plan, "{\"time_scale\": 1}");
    tu_wait_state(&s, run, "running", 60);
    json_t *r = tu_run_state(&s, run);
    ck_assert(json_is_null(json_object_get(r, "ended_at")));
    ck_assert(json_is_string(json_object_get(r, "started_at")));
    json_decref(r);
    char url[96];
    snprintf(url, sizeof url, "/api/runs/%lld/stop", (long long)run);
    ck_assert_int_eq(tu_http(&s, "POST", url, NULL, NULL, 0, NULL, NULL), 200);
    tu_wait_state(&s, run, "stopped", 60);
    /* the stored row follows the live state a moment later */
    for (double t1 = tu_now_s();;) {
        r = tu_run_state(&s, run);
        int ended = json_is_string(json_object_get(r, "ended_at"));
        json_decref(r);
        if (ended)
            break;
        ck_assert_msg(tu_now_s() - t1 < 30 * tu_slack(), "a stopped run has no ended_at");
        usleep(100000);
    }

    /* revoking a token closes its watchers (policy violation), not the others' */
    char op[64], vw[64];
    tu_make_token(&s, "operator", "ops", op);
    tu_make_token(&s, "viewer", "screen", vw);
    char hdr[128];
    snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", vw);
    ws *gone = ws_try(&s, 0, "/", hdr, line, sizeof line);
    ck_assert_msg(gone != NULL, "%s", line);
    snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", op);
    ws *stays = ws_try(&s, 0, "/", hdr, line, sizeof line);
    ck_assert_msg(stays != NULL, "%s", line);
    free(ws_recv(gone, 5)); /* hello */
    free(ws_recv(stays, 5));
    ck_assert_int_eq(shoald_tool(&s, "token revoke screen"), 0);
    double t0 = tu_now_s();
    /* the close frame (opcode 8, code 1008) or the end of the stream */
    unsigned char b[64];
    ssize_t n = 0;
    struct pollfd pf = {gone->fd, POLLIN, 0};
    while (n <= 0 && tu_now_s() - t0 < 10 * tu_slack()) {
        if (poll(&pf, 1, 100) > 0) {
            n = read(gone->fd, b, sizeof b);
            if (n <= 0)
                break;
        }
    }
    double took = tu_now_s() - t0;
    fprintf(stderr, "websocket of a revoked token closed %.2f s after the revoke\n", took);
    ck_assert_msg(n == 0 || (n >= 4 && (b[0] & 0x0f) == 8 && ((b[2] << 8) | b[3]) == 1008),
                  "the revoked token's watcher was not closed (%zd bytes, first 0x%02x)", n, n > 0 ? b[0] : 0);
    ck_assert_msg(n != 0 || took < 10 * tu_slack(), "not closed");
    /* the operator's watcher is still served */
    ws_send_op(stays, 1, "{\"type\":\"subscribe\",\"run\":1}");
    char *m = ws_recv(stays, 5);
    ck_assert_msg(m && strstr(m, "subscribed"), "%s", m ? m : "(nothing)");
    free(m);
    ws_close(gone);
    ws_close(stays);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* Lines of a file that has at least want of them (waited for: shoald writes after it
 * answers), malloc'd. */
static char *log_lines(const char *path, int want)
{
    double t0 = tu_now_s();
    for (;;) {
        char *t = tu_read_file(path, NULL);
        int n = 0;
        for (const char *c = t; c && *c; c++)
            n += *c == '\n';
        if (n >= want || tu_now_s() - t0 > 10 * tu_slack())
            return t ? t : strdup("");
        free(t);
        usleep(50000);
    }
}

/* Issue 18: the access log — one line a request with the token's name, never the
 * token; a new file after SIGHUP. */
START_TEST(access_log_lines)
{
    tu_server s;
    tu_server_init(&s);
    char extra[256], logp[128], moved[140];
    snprintf(logp, sizeof logp, "%s/access.log", s.dir);
    snprintf(moved, sizeof moved, "%s.1", logp);
    snprintf(extra, sizeof extra, "--demo '' --access-log %s", logp);
    char op[64];
    tu_make_token(&s, "operator", "ops", op);
    tu_start(&s, 0, extra);
    char hdr[128], path[128];
    snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", op);
    snprintf(path, sizeof path, "/api/missions?access_token=%s", op);
    tu_http(&s, "GET", path, NULL, NULL, 0, NULL, NULL);
    tu_http(&s, "GET", "/api/missions/999", NULL, NULL, 0, hdr, NULL);
    tu_http(&s, "GET", "/api/missions", NULL, NULL, 0, NULL, NULL); /* 401 */
    tu_http(&s, "GET", "/index.html", NULL, NULL, 0, NULL, NULL);
    /* tu_start's health checks came first: at least 5 lines */
    char *t = log_lines(logp, 5);
    ck_assert_msg(strstr(t, op) == NULL, "the token is in the access log:\n%s", t);
    ck_assert_msg(strstr(t, " 127.0.0.1 ops GET /api/missions 200 "), "%s", t);
    ck_assert_msg(strstr(t, " 127.0.0.1 ops GET /api/missions/{id} 404 "), "%s", t);
    ck_assert_msg(strstr(t, " 127.0.0.1 - GET /api/missions 401 "), "%s", t);
    ck_assert_msg(strstr(t, " 127.0.0.1 - GET static 200 "), "%s", t);
    /* every line: time, client, token, method, route, status, bytes, µs */
    for (char *line = strtok(t, "\n"); line; line = strtok(NULL, "\n")) {
        char f[8][128];
        int got = sscanf(line, "%127s %127s %127s %127s %127s %127s %127s %127s", f[0], f[1], f[2], f[3], f[4], f[5],
                         f[6], f[7]);
        ck_assert_msg(got == 8 && strlen(f[0]) == 24 && f[0][23] == 'Z', "%s", line);
    }
    free(t);
    /* logrotate's move, then SIGHUP: a new file */
    ck_assert_int_eq(rename(logp, moved), 0);
    kill(s.pid, SIGHUP);
    double t0 = tu_now_s();
    while (access(logp, F_OK) != 0 && tu_now_s() - t0 < 10 * tu_slack())
        usleep(50000);
    tu_http(&s, "GET", "/api/health", NULL, NULL, 0, NULL, NULL);
    t = log_lines(logp, 1);
    ck_assert_msg(strstr(t, " GET /api/health 200 ") != NULL, "after SIGHUP: %s", t);
    free(t);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* shoald started by hand: its exit status when it stops by itself within 20 s, or -1
 * (it was still serving, and has been stopped). */
static int exit_status_of(const tu_server *s, const char *extra)
{
    const char *bin = getenv("SHOALD_BIN");
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "exec %s --port %d --ws-port %d --db %s/shoal.db --log-level error %s >/dev/null 2>&1",
             bin ? bin : "build/shoald", s->port, s->ws_port, s->dir, extra);
    pid_t pid = fork();
    ck_assert(pid >= 0);
    if (pid == 0) {
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    int status = 0;
    for (int i = 0; i < 200; i++) {
        if (waitpid(pid, &status, WNOHANG) == pid)
            return WIFEXITED(status) ? WEXITSTATUS(status) : -2;
        usleep(100000);
    }
    kill(pid, SIGTERM);
    waitpid(pid, &status, 0);
    return -1;
}

START_TEST(limits_rate_cors_and_bind)
{
    tu_server s;
    tu_start(&s, 1, "--demo '' --rate-limit 1 --cors-origin https://ops.example.org");
    /* 1 a second in bursts of 2. Whatever this machine's speed, no more is answered
     * than the burst plus one for each second gone by (and one in flight at the edge);
     * a client faster than that is refused, with Retry-After. */
    int ok = 0, slow = 0;
    char *out = NULL, *head = NULL;
    double t0 = tu_now_s();
    for (int i = 0; i < 40 && !slow; i++) {
        /* /api/config: health is never limited */
        int st = tu_http_ex(&s, "GET", "/api/config", NULL, NULL, 0, NULL, &head, &out);
        ck_assert_msg(st == 200 || st == 429, "status %d", st);
        if (st == 429) {
            ck_assert_msg(strstr(head, "Retry-After: ") != NULL, "%s", head);
            ck_assert_ptr_nonnull(strstr(out, "\"field\":\"rate\""));
        }
        free(head);
        free(out);
        head = out = NULL;
        ok += st == 200;
        slow += st == 429;
    }
    double took = tu_now_s() - t0;
    ck_assert_msg(ok <= 3 + (int)took, "%d answered in %.2f s at 1/s in bursts of 2", ok, took);
    ck_assert_msg(slow > 0 || took >= ok - 3, "40 requests in %.2f s were all answered", took);
    sleep(2); /* the bucket refills */
    /* CORS: the one origin allowed may preflight and read; another gets no grant */
    ck_assert_int_eq(tu_http_ex(&s, "OPTIONS", "/api/missions", NULL, NULL, 0,
                             "Origin: https://ops.example.org\r\nAccess-Control-Request-Method: POST\r\n", &head, &out),
                     204);
    ck_assert_msg(strstr(head, "Access-Control-Allow-Origin: https://ops.example.org") &&
                      strstr(head, "Access-Control-Allow-Headers: Authorization"),
                  "%s", head);
    free(head);
    free(out);
    ck_assert_int_eq(tu_http_ex(&s, "GET", "/api/health", NULL, NULL, 0, "Origin: https://elsewhere.example\r\n", &head, &out),
                     200);
    ck_assert_ptr_null(strstr(head, "Access-Control-Allow-Origin"));
    free(head);
    free(out);
    ck_assert_int_eq(tu_http_ex(&s, "GET", "/api/health", NULL, NULL, 0, "Origin: https://ops.example.org\r\n", &head, &out),
                     200);
    ck_assert_ptr_nonnull(strstr(head, "Access-Control-Allow-Origin: https://ops.example.org"));
    free(head);
    free(out);
    tu_stop(&s, SIGTERM);

    /* no token: other interfaces are refused at start-up; with one, allowed */
    ck_assert_int_eq(exit_status_of(&s, "--bind 0.0.0.0 --demo ''"), 2);
    char op[64];
    tu_make_token(&s, "operator", "ops", op);
    tu_start(&s, 0, "--bind 0.0.0.0 --demo '' --rate-limit 0 --workers 1");
    ck_assert_int_eq(status_as(&s, "GET", "/api/missions", NULL, NULL), 401);
    ck_assert_int_eq(status_as(&s, "GET", "/api/missions", op, NULL), 200);
    /* revoking the last token on a server bound beyond loopback does not open it */
    ck_assert_int_eq(shoald_tool(&s, "token revoke ops"), 0);
    expect_error(&s, "GET", "/api/missions", NULL, NULL, 0, NULL, 401, "token");
    tu_make_token(&s, "operator", "ops", op);

    /* a body of too many values is refused before it is parsed */
    size_t n = 400001;
    char *many = malloc(2 * n + 2);
    many[0] = '[';
    for (size_t i = 0; i < n; i++) {
        many[1 + 2 * i] = '0';
        many[2 + 2 * i] = i + 1 < n ? ',' : ']';
    }
    many[2 * n + 1] = '\0';
    char hdr[128];
    snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", op);
    expect_error(&s, "POST", "/api/missions", "application/json", many, strlen(many), hdr, 413, "body");
    free(many);
    char deep[160];
    memset(deep, '[', 70);
    memset(deep + 70, ']', 70);
    deep[140] = '\0';
    expect_error(&s, "POST", "/api/missions", "application/json", deep, strlen(deep), hdr, 400, "body");

    /* at most RM_MAX_RUNS (256) runs flying or waiting: the next is 429 and leaves no row */
    char *doc = tu_file_text("examples/missions/convex.json");
    ck_assert_int_eq(tu_http(&s, "POST", "/api/missions", "application/json", doc, strlen(doc), hdr, &out), 201);
    free(out);
    ck_assert_int_eq(tu_http(&s, "POST", "/api/missions/1/plans", "application/json", "{}", 2, hdr, &out), 201);
    json_t *pl = json_loads(out, 0, NULL);
    free(out);
    int64_t plan = json_integer_value(json_object_get(pl, "id"));
    json_decref(pl);
    char url[96];
    snprintf(url, sizeof url, "/api/plans/%lld/runs", (long long)plan);
    const char *slow_run = "{\"time_scale\": 0.01}";
    for (int i = 0; i < 256; i++)
        ck_assert_int_eq(tu_http(&s, "POST", url, "application/json", slow_run, strlen(slow_run), hdr, NULL), 201);
    ck_assert_int_eq(tu_http_ex(&s, "POST", url, "application/json", slow_run, strlen(slow_run), hdr, &head, &out), 429);
    ck_assert_ptr_nonnull(strstr(out, "\"field\":\"runs\""));
    ck_assert_ptr_nonnull(strstr(head, "Retry-After: "));
    free(head);
    free(out);
    ck_assert_int_eq(tu_http(&s, "GET", "/api/runs?limit=1", NULL, NULL, 0, hdr, &out), 200);
    json_t *runs = json_loads(out, 0, NULL);
    free(out);
    ck_assert_int_eq(json_integer_value(json_object_get(runs, "total")), 256);
    json_decref(runs);
    free(doc);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST


/* A web root of its own: a symlink out of it (to a file, to a directory) is never
 * followed, a directory is never listed, encoded dots and NULs are refused. */
START_TEST(static_files_hostile_paths)
{
    tu_server s;
    snprintf(s.dir, sizeof s.dir, "/tmp/shoald-test-XXXXXX");
    ck_assert_ptr_nonnull(mkdtemp(s.dir));
    char root[96], cmd[2048];
    snprintf(root, sizeof root, "%s/www", s.dir);
    snprintf(cmd, sizeof cmd,
             "mkdir -p %s/sub %s/docs && echo '<h1>Shoal</h1>' > %s/index.html && echo secret > %s/outside.txt && "
             "ln -s %s/outside.txt %s/link.txt && ln -s / %s/rootdir && ln -s /etc/passwd %s/docs/passwd && "
             "echo ok > %s/docs/readme.txt",
             root, root, root, s.dir, s.dir, root, root, root, root);
    ck_assert_int_eq(system(cmd), 0);
    s.port = tu_free_port();
    s.ws_port = tu_free_port();
    while (s.ws_port == s.port)
        s.ws_port = tu_free_port();
    char extra[256];
    snprintf(extra, sizeof extra, "--demo '' --web-root %s", root);
    tu_start(&s, 0, extra);
    char *out = NULL;
    ck_assert_int_eq(tu_http(&s, "GET", "/", NULL, NULL, 0, NULL, &out), 200);
    free(out);
    ck_assert_int_eq(tu_http(&s, "GET", "/docs/readme.txt", NULL, NULL, 0, NULL, &out), 200);
    free(out);
    expect_error(&s, "GET", "/link.txt", NULL, NULL, 0, NULL, 404, "path");           /* a file symlink out */
    expect_error(&s, "GET", "/rootdir/etc/passwd", NULL, NULL, 0, NULL, 404, "path"); /* a directory symlink out */
    expect_error(&s, "GET", "/docs/passwd", NULL, NULL, 0, NULL, 404, "path");
    expect_error(&s, "GET", "/sub/", NULL, NULL, 0, NULL, 404, "path"); /* no index, no listing */
    expect_error(&s, "GET", "/docs", NULL, NULL, 0, NULL, 404, "path");
    expect_error(&s, "GET", "/docs/./readme.txt", NULL, NULL, 0, NULL, 400, "path");
    expect_error(&s, "GET", "/docs/%2e%2e/%2e%2e/outside.txt", NULL, NULL, 0, NULL, 400, "path");
    expect_error(&s, "GET", "/docs%2f..%2f..%2foutside.txt", NULL, NULL, 0, NULL, 400, "path");
    expect_error(&s, "GET", "/docs/readme.txt%00.html", NULL, NULL, 0, NULL, 400, "path"); /* not readme.txt */
    expect_error(&s, "GET", "/docs\\..\\outside.txt", NULL, NULL, 0, NULL, 400, "path");
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

/* The exports over the API: a .plan per vehicle (1..N) and all of them as a zip that
 * unzip reads, each through QGC's rules; the options' errors; the GeoJSON layers; the
 * area import from the plan's own KML and GeoJSON, and what it refuses. */
START_TEST(exports_and_area_import)
{
    tu_server s;
    tu_start(&s, 1, NULL);
    int64_t plan = tu_mission_and_plan(&s, "examples/missions/three-areas.json", NULL);
    char url[256], why[200];
    qgc_counts c;
    snprintf(url, sizeof url, "/api/plans/%lld/export?format=qgc&vehicle=2", (long long)plan);
    json_t *j = tu_http_json(&s, "GET", url, NULL, 200);
    ck_assert_msg(qgc_check(j, &c, why, sizeof why) == 0, "%s", why);
    ck_assert(c.depth_changes >= 2 && c.fences_excl == 1);
    ck_assert_int_eq((int)json_integer_value(json_object_get(json_object_get(j, "mission"), "firmwareType")), 3);
    json_decref(j);
    snprintf(url, sizeof url, "/api/plans/%lld/export?format=qgc&vehicle=1&firmware=generic&fence=areas", (long long)plan);
    j = tu_http_json(&s, "GET", url, NULL, 200);
    ck_assert_msg(qgc_check(j, &c, why, sizeof why) == 0, "%s", why);
    ck_assert_int_eq(c.fences_incl, 3);
    ck_assert_int_eq((int)json_integer_value(json_object_get(json_object_get(j, "mission"), "firmwareType")), 0);
    json_decref(j);
    static const char *const bad[][2] = {{"vehicle=0", "vehicle"}, {"vehicle=3", "vehicle"}, {"vehicle=1.5", "vehicle"},
                                         {"firmware=px4", "firmware"}, {"fence=circles", "fence"}};
    for (int i = 0; i < 5; i++) {
        snprintf(url, sizeof url, "/api/plans/%lld/export?format=qgc&%s", (long long)plan, bad[i][0]);
        expect_error(&s, "GET", url, NULL, NULL, 0, NULL, 400, bad[i][1]);
    }
    snprintf(url, sizeof url, "/api/plans/%lld/export?format=geojson&layer=points", (long long)plan);
    expect_error(&s, "GET", url, NULL, NULL, 0, NULL, 400, "layer");
    snprintf(url, sizeof url, "/api/plans/%lld/export?format=geojson&layer=lines", (long long)plan);
    j = tu_http_json(&s, "GET", url, NULL, 200);
    json_t *fs = json_object_get(j, "features");
    for (size_t i = 0; i < json_array_size(fs); i++) {
        json_t *f = json_array_get(fs, i);
        ck_assert_str_eq(json_string_value(json_object_get(json_object_get(f, "geometry"), "type")), "MultiLineString");
        int v = (int)json_integer_value(json_object_get(json_object_get(f, "properties"), "vehicle"));
        ck_assert(v == 1 || v == 2);
    }
    json_decref(j);
    /* every vehicle: a zip, read by unzip */
    if (system("command -v curl >/dev/null 2>&1 && command -v unzip >/dev/null 2>&1") == 0) {
        char cmd[640];
        snprintf(cmd, sizeof cmd,
                 "curl -sf -o %1$s/all.zip 'http://127.0.0.1:%2$d/api/plans/%3$lld/export?format=qgc&vehicle=all' && "
                 "unzip -tq %1$s/all.zip >/dev/null && cd %1$s && unzip -oq all.zip",
                 s.dir, s.port, (long long)plan);
        ck_assert_msg(system(cmd) == 0, "%s", cmd);
        for (int k = 1; k <= 2; k++) {
            char path[160];
            snprintf(path, sizeof path, "%s/plan-%lld-vehicle-%d.plan", s.dir, (long long)plan, k);
            json_error_t je;
            j = json_load_file(path, 0, &je);
            ck_assert_msg(j != NULL, "%s: %s", path, je.text);
            ck_assert_msg(qgc_check(j, &c, why, sizeof why) == 0, "%s: %s", path, why);
            fprintf(stderr, "server: %s from the zip: %d items\n", path, c.items);
            json_decref(j);
        }
        snprintf(cmd, sizeof cmd, "unzip -Z1 %s/all.zip | wc -l | tr -d ' \\n' | grep -qx 2", s.dir);
        ck_assert_msg(system(cmd) == 0, "the zip does not hold 2 files");
    } else {
        fprintf(stderr, "server: the zip of plans not read: no curl or unzip (deploy/install-deps.sh installs them)\n");
    }
    /* the plan's own KML and GeoJSON give the mission's three areas back */
    static const char *const fmts[] = {"kml", "geojson"};
    for (int i = 0; i < 2; i++) {
        snprintf(url, sizeof url, "/api/plans/%lld/export?format=%s", (long long)plan, fmts[i]);
        char *body = NULL, *out = NULL;
        ck_assert_int_eq(tu_http(&s, "GET", url, NULL, NULL, 0, NULL, &body), 200);
        int st = tu_http(&s, "POST", "/api/import/areas", i ? "application/geo+json" : "application/vnd.google-earth.kml+xml",
                         body, strlen(body), NULL, &out);
        ck_assert_msg(st == 200, "import %s: %d %.300s", fmts[i], st, out);
        j = json_loads(out, 0, NULL);
        ck_assert_int_eq(json_array_size(json_object_get(json_object_get(j, "areas"), "features")), 3);
        ck_assert(json_array_size(json_object_get(j, "skipped")) >= 1); /* the exclusion, and the legs */
        json_decref(j);
        free(body);
        free(out);
    }
    const char *point = "{\"type\":\"Feature\",\"properties\":{\"name\":\"buoy\"},\"geometry\":{\"type\":\"Point\",\"coordinates\":[-4,50]}}";
    char *out = NULL;
    ck_assert_int_eq(tu_http(&s, "POST", "/api/import/areas", "application/json", point, strlen(point), NULL, &out), 422);
    j = json_loads(out, 0, NULL);
    ck_assert_str_eq(json_string_value(json_object_get(json_object_get(j, "error"), "field")), "geometry");
    ck_assert_int_eq(json_array_size(json_object_get(j, "skipped")), 1);
    json_decref(j);
    free(out);
    expect_error(&s, "POST", "/api/import/areas", "text/plain", "hello", 5, NULL, 422, "body");
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

Suite *suite_server(void)
{
    Suite *s = suite_create("server");
    TCase *tc = tcase_create("shoald");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, mission_plan_run_frames_summary);
    tcase_add_test(tc, every_error_status);
    tcase_add_test(tc, restart_keeps_everything_and_interrupts_runs);
    tcase_add_test(tc, concurrent_runs_and_control);
    tcase_add_test(tc, vehicle_panel_commands);
    tcase_add_test(tc, slow_watcher_does_not_stall_others);
    tcase_add_test(tc, relayed_nmea_and_static_files);
    tcase_add_test(tc, configuration_from_file_and_environment);
    tcase_add_test(tc, identify_over_the_api);
    tcase_add_test(tc, access_tokens_and_roles);
    tcase_add_test(tc, limits_rate_cors_and_bind);
    tcase_add_test(tc, static_files_hostile_paths);
    tcase_add_test(tc, exports_and_area_import);
    suite_add_tcase(s, tc);
    TCase *abuse = tcase_abuse();
    tcase_add_test(abuse, websocket_port_and_revocation);
    tcase_add_test(abuse, access_log_lines);
    suite_add_tcase(s, abuse);
    return s;
}
