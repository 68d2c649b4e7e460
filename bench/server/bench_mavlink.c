/* SPDX-License-Identifier: MIT
 * bench_mavlink.c — `make bench`'s MAVLink figure (issue 20): GLOBAL_POSITION_INT frames
 * (one a datagram, as a vehicle sends them) into the real shoald's UDP listener on
 * loopback, as fast as this process can send for SEND_S seconds, with one websocket
 * watcher of the vehicle's relay reading every message; printed: the frames decoded and
 * stored per second (shoald's shoal_listen_fixes_stored_total over the time it took,
 * until the counter stops moving), what the kernel dropped before shoald read it, and
 * what the watcher got. Target ≥ 50,000 frames/s. Timing lives here, never in the tests. */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../../server/mavlink.h"

#define SEND_S 5.0
#define TARGET 50000.0

static int port, ws_port, udp_port;
static pid_t server_pid;
static char server_dir[] = "/tmp/shoal-bench-mav-XXXXXX";
static atomic_long ws_frames;
static atomic_int ws_stop;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int free_port(int type)
{
    int s = socket(AF_INET, type, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    socklen_t l = sizeof a;
    bind(s, (struct sockaddr *)&a, sizeof a);
    getsockname(s, (struct sockaddr *)&a, &l);
    close(s);
    return ntohs(a.sin_port);
}

static int connect_to(int p)
{
    int s = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)p), .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    if (connect(s, (struct sockaddr *)&a, sizeof a) != 0) {
        close(s);
        return -1;
    }
    return s;
}

/* GET path; the body into *out (malloc'd) when out; the status or -1. */
static int http_get(const char *path, char **out)
{
    int s = connect_to(port);
    if (s < 0)
        return -1;
    char req[256];
    int n = snprintf(req, sizeof req, "GET %s HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n", path);
    if (write(s, req, (size_t)n) != n) {
        close(s);
        return -1;
    }
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    ssize_t r;
    while (buf && (r = read(s, buf + len, cap - len - 1)) > 0) {
        len += (size_t)r;
        if (len + 1 == cap) {
            char *nb = realloc(buf, cap *= 2);
            if (!nb)
                break;
            buf = nb;
        }
    }
    close(s);
    if (!buf)
        return -1;
    buf[len] = '\0';
    int status = -1;
    sscanf(buf, "HTTP/1.1 %d", &status);
    if (out) {
        char *body = strstr(buf, "\r\n\r\n");
        *out = strdup(body ? body + 4 : "");
    }
    free(buf);
    return status;
}

static double metric(const char *text, const char *name)
{
    const char *p = strstr(text, name);
    return p ? atof(p + strlen(name)) : -1;
}

/* shoald's CPU seconds so far (user + system, /proc/PID/stat fields 14 and 15). */
static double server_cpu_s(void)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)server_pid);
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    char *p = strrchr(buf, ')');
    unsigned long ut = 0, st = 0;
    if (!p || sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &st) != 2)
        return -1;
    return (double)(ut + st) / (double)sysconf(_SC_CLK_TCK);
}

static const char *loadavg(void)
{
    static char b[64] = "?";
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (!fgets(b, sizeof b, f))
            b[0] = '\0';
        fclose(f);
        b[strcspn(b, " ")] = '\0';
    }
    return b;
}

static double stored_now(void)
{
    char *m = NULL;
    double v = -1;
    if (http_get("/metrics", &m) == 200)
        v = metric(m, "shoal_listen_fixes_stored_total{listener=\"mavlink-udp\"} ");
    free(m);
    return v;
}

/* One watcher: handshake, subscribe, then read every message (counting frames). */
static void *watch(void *arg)
{
    int s = *(int *)arg;
    unsigned char buf[1 << 16];
    size_t len = 0;
    while (!atomic_load(&ws_stop)) {
        struct pollfd pf = {s, POLLIN, 0};
        if (poll(&pf, 1, 100) <= 0)
            continue;
        ssize_t r = read(s, buf + len, sizeof buf - len);
        if (r <= 0)
            break;
        len += (size_t)r;
        size_t at = 0;
        for (;;) {
            if (len - at < 2)
                break;
            size_t n = buf[at + 1] & 127, off = 2;
            if (n == 126) {
                if (len - at < 4)
                    break;
                n = (size_t)buf[at + 2] << 8 | buf[at + 3], off = 4;
            } else if (n == 127) {
                break; /* no such message here */
            }
            if (len - at < off + n)
                break;
            if (memmem(buf + at + off, n, "\"type\":\"frame\"", 14))
                atomic_fetch_add(&ws_frames, 1);
            at += off + n;
        }
        memmove(buf, buf + at, len - at);
        len -= at;
    }
    return NULL;
}

static int ws_open(void)
{
    int s = connect_to(ws_port);
    if (s < 0)
        return -1;
    char req[256];
    int n = snprintf(req, sizeof req, "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                                      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
    if (write(s, req, (size_t)n) != n)
        return -1;
    char head[1024];
    size_t got = 0;
    while (got < sizeof head - 1) { /* to the end of the answer's head */
        ssize_t r = read(s, head + got, 1);
        if (r <= 0)
            return -1;
        got++;
        head[got] = '\0';
        if (got >= 4 && !memcmp(head + got - 4, "\r\n\r\n", 4))
            break;
    }
    if (!strstr(head, " 101 "))
        return -1;
    const char *msg = "{\"type\":\"subscribe\",\"relay\":\"mavlink-1\"}";
    unsigned char f[128] = {0x81, (unsigned char)(0x80 | strlen(msg)), 1, 2, 3, 4};
    for (size_t i = 0; i < strlen(msg); i++)
        f[6 + i] = (unsigned char)(msg[i] ^ f[2 + (i & 3)]);
    if (write(s, f, 6 + strlen(msg)) < 0)
        return -1;
    return s;
}

int main(void)
{
    signal(SIGPIPE, SIG_IGN);
    if (!mkdtemp(server_dir))
        return 1;
    port = free_port(SOCK_STREAM);
    ws_port = free_port(SOCK_STREAM);
    udp_port = free_port(SOCK_DGRAM);
    char cmd[640];
    snprintf(cmd, sizeof cmd,
             "exec build/shoald --port %d --ws-port %d --db %s/b.db --demo '' --log-level error --rate-limit 0 "
             "--mavlink-udp 127.0.0.1:%d --listen-rate 0",
             port, ws_port, server_dir, udp_port);
    server_pid = fork();
    if (server_pid == 0) {
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    int up = 0;
    for (int i = 0; i < 200 && !up; i++, usleep(50000))
        up = http_get("/api/health", NULL) == 200;
    int rc = 1;
    int us = socket(AF_INET, SOCK_DGRAM, 0);
    struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons((uint16_t)udp_port), .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    int ws = up ? ws_open() : -1;
    pthread_t wt;
    if (ws >= 0 && pthread_create(&wt, NULL, watch, &ws) == 0) {
        uint8_t p[MAV_MAX_PAYLOAD], frame[MAV_MAX_FRAME];
        mav_heartbeat hb = {3, MAV_TYPE_SUBMARINE, MAV_AUTOPILOT_ARDUPILOTMEGA, 0x81, 4, 3};
        size_t n = mav_encode(frame, 0, 1, 1, MAV_MSG_HEARTBEAT, p, mav_pack_heartbeat(p, &hb), NULL);
        sendto(us, frame, n, 0, (struct sockaddr *)&to, sizeof to);
        usleep(200000); /* the relay exists and the watcher is subscribed */
        long sent = 0;
        double cpu0 = server_cpu_s();
        double t0 = now_s();
        mav_global_position_int g = {0, 471234567, 87654321, -10000, -10000, 0, 120, 0, 9000};
        while (now_s() - t0 < SEND_S) {
            for (int k = 0; k < 256; k++, sent++) {
                g.time_boot_ms = (uint32_t)sent;
                g.lat = 471234567 + (int32_t)(sent % 1000);
                n = mav_encode(frame, (uint8_t)sent, 1, 1, MAV_MSG_GLOBAL_POSITION_INT, p,
                               mav_pack_global_position_int(p, &g), NULL);
                if (sendto(us, frame, n, 0, (struct sockaddr *)&to, sizeof to) < 0)
                    sent--;
            }
        }
        /* until the stored count stops moving: the last frame's store is the end */
        double last = -1, t_last = now_s(), v;
        while ((v = stored_now()) != last && v >= 0) {
            last = v;
            t_last = now_s();
            usleep(100000);
        }
        double secs = t_last - t0 - 0.1; /* the last look that saw it still moving */
        double cpu = server_cpu_s() - cpu0;
        char *m = NULL;
        http_get("/metrics", &m);
        double dgrams = m ? metric(m, "shoal_listen_datagrams_total{listener=\"mavlink-udp\"} ") : -1;
        free(m);
        atomic_store(&ws_stop, 1);
        pthread_join(wt, NULL);
        double rate = last / (secs > 0 ? secs : 1);
        printf("\nMAVLink in (loopback UDP, one GLOBAL_POSITION_INT a datagram, one websocket watcher)\n");
        printf("mavlink: %.0f frames decoded and stored in %.2f s = %.0f frames/s (%ld sent, %.0f dropped by the "
               "kernel before shoald read them; the watcher got %ld, at most 20 a second)  %s\n",
               last, secs, rate, sent, sent + 1 - dgrams, atomic_load(&ws_frames),
               rate >= TARGET ? "met (>= 50,000/s)" : "MISSED (>= 50,000/s)");
        /* the machine's other load takes its share of the two cores: shoald's own CPU
         * time says what the listener costs whatever else runs */
        printf("mavlink: shoald used %.2f CPU-s for them (all its threads: listener, store, websocket) = %.0f frames "
               "per CPU-second; load average now %s\n", cpu, cpu > 0 ? last / cpu : 0, loadavg());
        rc = 0;
    } else {
        fprintf(stderr, "bench_mavlink: shoald did not start or the websocket did not open\n");
    }
    kill(server_pid, SIGTERM);
    int st;
    waitpid(server_pid, &st, 0);
    snprintf(cmd, sizeof cmd, "rm -rf %s", server_dir);
    if (system(cmd) != 0)
        fprintf(stderr, "bench_mavlink: could not remove %s\n", server_dir);
    return rc;
}
