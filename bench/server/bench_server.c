/* SPDX-License-Identifier: MIT
 * bench_server.c — `make bench`, the server half: the real shoald on loopback ports
 * with a temp database, (1) GET /api/missions/{id} under wrk (2 threads, 64
 * connections, 10 s; the target is ≥ 10,000 requests/s with its p99), and (2) 200
 * websocket watchers of a 6-vehicle run at 10 frames per second, each measuring the
 * delay from a frame's sent_ms to its arrival (target: p99 under 100 ms, no drops for
 * watchers that keep up). Timing lives here, never in the tests. */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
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

#define WATCHERS 200
#define WATCH_S 20.0

static int port, ws_port;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static long long wall_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (long long)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

static int free_port(void)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in sa = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    bind(fd, (struct sockaddr *)&sa, sizeof sa);
    socklen_t l = sizeof sa;
    getsockname(fd, (struct sockaddr *)&sa, &l);
    close(fd);
    return ntohs(sa.sin_port);
}

static int connect_to(int p)
{
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    struct sockaddr_in sa = {.sin_family = AF_INET, .sin_port = htons((uint16_t)p), .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    if (connect(fd, (struct sockaddr *)&sa, sizeof sa) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

/* A request with Connection: close; the body of the answer into out (malloc'd). */
static int http(const char *method, const char *path, const char *body, char **out)
{
    int fd = connect_to(port);
    if (fd < 0)
        return -1;
    size_t len = body ? strlen(body) : 0;
    char head[512];
    int n = snprintf(head, sizeof head,
                     "%s %s HTTP/1.1\r\nHost: x\r\nConnection: close\r\n%sContent-Length: %zu\r\n\r\n", method, path,
                     body ? "Content-Type: application/json\r\n" : "", len);
    if (write(fd, head, (size_t)n) != n || (len && write(fd, body, len) != (ssize_t)len)) {
        close(fd);
        return -1;
    }
    size_t cap = 1 << 20, got = 0;
    char *buf = malloc(cap);
    ssize_t r;
    while (got + 1 < cap && (r = read(fd, buf + got, cap - got - 1)) > 0)
        got += (size_t)r;
    close(fd);
    buf[got] = '\0';
    int status = 0;
    sscanf(buf, "HTTP/1.1 %d", &status);
    char *b = strstr(buf, "\r\n\r\n");
    if (out)
        *out = strdup(b ? b + 4 : "");
    free(buf);
    return status;
}

static long id_in(const char *json)
{
    const char *p = strstr(json, "\"id\":");
    return p ? atol(p + 5) : -1;
}

static char *read_all(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *t = malloc(4 << 20);
    size_t n = fread(t, 1, (4 << 20) - 1, f);
    fclose(f);
    t[n] = '\0';
    return t;
}

static int cmp_ll(const void *a, const void *b)
{
    long long x = *(const long long *)a, y = *(const long long *)b;
    return x < y ? -1 : x > y;
}

typedef struct watcher {
    int fd;
    char buf[65536];
    size_t len;
    long frames;
} watcher;

static int ws_connect(watcher *w)
{
    w->fd = connect_to(ws_port);
    if (w->fd < 0)
        return -1;
    const char *req = "GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    if (write(w->fd, req, strlen(req)) != (ssize_t)strlen(req))
        return -1;
    char c[4] = {0};
    size_t seen = 0;
    while (seen < 8192) { /* up to the end of the 101's headers */
        char ch;
        if (read(w->fd, &ch, 1) != 1)
            return -1;
        memmove(c, c + 1, 3);
        c[3] = ch;
        seen++;
        if (!memcmp(c, "\r\n\r\n", 4))
            break;
    }
    fcntl(w->fd, F_SETFL, O_NONBLOCK);
    return 0;
}

static void ws_send(watcher *w, const char *text)
{
    size_t n = strlen(text);
    unsigned char f[256];
    f[0] = 0x81;
    f[1] = (unsigned char)(0x80 | n);
    unsigned char mask[4] = {1, 2, 3, 4};
    memcpy(f + 2, mask, 4);
    for (size_t i = 0; i < n; i++)
        f[6 + i] = (unsigned char)text[i] ^ mask[i % 4];
    (void)!write(w->fd, f, 6 + n);
}

/* Consumes whole frames in w->buf; delays of "frame" messages go into d. */
static void ws_parse(watcher *w, long long *d, long *nd, long cap)
{
    for (;;) {
        if (w->len < 2)
            return;
        size_t n = w->buf[1] & 0x7f, h = 2;
        if (n == 126) {
            if (w->len < 4)
                return;
            n = ((size_t)(unsigned char)w->buf[2] << 8) | (unsigned char)w->buf[3];
            h = 4;
        } else if (n == 127) {
            if (w->len < 10)
                return;
            n = 0;
            for (int i = 0; i < 8; i++)
                n = (n << 8) | (unsigned char)w->buf[2 + i];
            h = 10;
        }
        if (w->len < h + n)
            return;
        char *msg = w->buf + h;
        if (n > 20 && !memcmp(msg, "{\"type\":\"frame\"", 15)) {
            char save = msg[n - 1];
            msg[n - 1] = '\0';
            const char *s = strstr(msg, "\"sent_ms\":");
            if (s && *nd < cap)
                d[(*nd)++] = wall_ms() - atoll(s + 10);
            msg[n - 1] = save;
            w->frames++;
        }
        memmove(w->buf, w->buf + h + n, w->len - h - n);
        w->len -= h + n;
    }
}

static long metric(const char *text, const char *name)
{
    char key[96];
    snprintf(key, sizeof key, "\n%s ", name);
    const char *p = strstr(text, key);
    return p ? atol(p + strlen(key)) : -1;
}

int main(void)
{
    char dir[] = "/tmp/shoal-bench-XXXXXX";
    if (!mkdtemp(dir))
        return 1;
    port = free_port();
    ws_port = free_port();
    char cmd[512];
    snprintf(cmd, sizeof cmd, "exec build/shoald --port %d --ws-port %d --db %s/b.db --demo '' --log-level error --workers 2 --rate-limit 0",
             port, ws_port, dir);
    pid_t pid = fork();
    if (pid == 0) {
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    for (int i = 0; i < 200 && http("GET", "/api/health", NULL, NULL) != 200; i++)
        usleep(50000);
    char *doc = read_all("examples/missions/convex.json"), *out = NULL;
    int rc = 1;
    if (!doc || http("POST", "/api/missions", doc, &out) != 201)
        goto done;
    long mission = id_in(out);
    free(out);
    printf("\nshoald (loopback, 2 cores shared by server and clients)\n");
    /* (1) wrk */
    snprintf(cmd, sizeof cmd, "wrk -t2 -c64 -d10s --latency http://127.0.0.1:%d/api/missions/%ld 2>&1", port, mission);
    FILE *wp = popen(cmd, "r");
    char line[512];
    double rps = 0;
    char p99[32] = "?";
    while (wp && fgets(line, sizeof line, wp)) {
        if (!strncmp(line, "Requests/sec:", 13))
            rps = atof(line + 13);
        if (strstr(line, " 99%"))
            sscanf(line, " 99%% %31s", p99);
    }
    if (!wp || pclose(wp) != 0) {
        printf("GET /api/missions/{id}: wrk not available (deploy/install-deps.sh installs it)\n");
    } else {
        printf("GET /api/missions/{id}  %10.0f requests/s, p99 %s  %s\n", rps, p99,
               rps >= 10000 ? "met (target 10,000/s)" : "MISSED (target 10,000/s)");
    }
    /* (2) 200 watchers of a 6-vehicle run at 10 Hz */
    free(doc);
    doc = read_all("examples/missions/holes-20km2.json");
    long m2 = -1, plan = -1, run = -1;
    if (doc && http("POST", "/api/missions", doc, &out) == 201) {
        m2 = id_in(out);
        free(out);
        char url[64];
        snprintf(url, sizeof url, "/api/missions/%ld/plans", m2);
        if (http("POST", url, NULL, &out) == 201) {
            plan = id_in(out);
            free(out);
        }
    }
    static watcher w[WATCHERS];
    int connected = 0;
    for (int i = 0; i < WATCHERS; i++)
        connected += ws_connect(&w[i]) == 0;
    char url[64], body[128];
    snprintf(url, sizeof url, "/api/plans/%ld/runs", plan);
    snprintf(body, sizeof body, "{\"seed\": 1, \"time_scale\": 60, \"rate_hz\": 10}");
    if (plan < 0 || http("POST", url, body, &out) != 201)
        goto done;
    run = id_in(out);
    free(out);
    char sub[64];
    snprintf(sub, sizeof sub, "{\"type\":\"subscribe\",\"run\":%ld}", run);
    for (int i = 0; i < WATCHERS; i++)
        if (w[i].fd >= 0)
            ws_send(&w[i], sub);
    long cap = 2000000, nd = 0;
    long long *d = malloc(sizeof *d * (size_t)cap);
    struct pollfd pf[WATCHERS];
    double t0 = now_s();
    while (now_s() - t0 < WATCH_S) {
        for (int i = 0; i < WATCHERS; i++)
            pf[i] = (struct pollfd){w[i].fd, POLLIN, 0};
        if (poll(pf, WATCHERS, 100) <= 0)
            continue;
        for (int i = 0; i < WATCHERS; i++)
            if (pf[i].revents & POLLIN) {
                ssize_t r = read(w[i].fd, w[i].buf + w[i].len, sizeof w[i].buf - w[i].len);
                if (r > 0) {
                    w[i].len += (size_t)r;
                    ws_parse(&w[i], d, &nd, cap);
                }
            }
    }
    snprintf(url, sizeof url, "/api/runs/%ld/stop", run);
    http("POST", url, NULL, NULL);
    long lo = -1, hi = 0;
    for (int i = 0; i < WATCHERS; i++) {
        lo = lo < 0 || w[i].frames < lo ? w[i].frames : lo;
        hi = w[i].frames > hi ? w[i].frames : hi;
    }
    qsort(d, (size_t)nd, sizeof *d, cmp_ll);
    http("GET", "/metrics", NULL, &out);
    long dropped = out ? metric(out, "shoal_ws_frames_dropped_total") : -1;
    free(out);
    if (nd > 0)
        printf("websocket fan-out: %d watchers of a 6-vehicle run at 10 Hz for %.0f s: %ld frames (%ld..%ld per "
               "watcher), delay p50 %lld ms, p99 %lld ms, max %lld ms, %ld dropped  %s\n",
               connected, WATCH_S, nd, lo, hi, d[nd / 2], d[(long)(nd * 0.99)], d[nd - 1], dropped,
               d[(long)(nd * 0.99)] < 100 && dropped == 0 ? "met (p99 < 100 ms, no drops)" : "MISSED (p99 < 100 ms, no drops)");
    free(d);
    for (int i = 0; i < WATCHERS; i++)
        if (w[i].fd >= 0)
            close(w[i].fd);
    rc = 0;
done:
    free(doc);
    kill(pid, SIGTERM);
    waitpid(pid, NULL, 0);
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    if (system(cmd) != 0)
        rc = 1;
    return rc;
}
