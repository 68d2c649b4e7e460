/* SPDX-License-Identifier: MIT
 * bench_server.c — the server half of `make bench` and `make soak`, against the real
 * shoald on loopback ports with a temp database.
 * `make bench`: (1) GET /api/missions/{id} and GET /api/plans/{id} under wrk (2 threads,
 * 64 connections), each beside a bare libmicrohttpd responder with shoald's daemon
 * flags serving a body of the same bytes — the ceiling on this machine now — measured
 * in turns (shoald, bare, shoald, bare: 5 s each) in the same run, and the ratio
 * printed (targets: ≥ 50 % of the ceiling for missions, ≥ 30 % for plans; issue 18);
 * and (2) 1,000 websocket watchers of a
 * 6-vehicle run at 10 frames per second, each measuring the delay from a frame's sent_ms
 * to its arrival (target: p99 under 50 ms, no drops for watchers that keep up; p50,
 * p99, max and drops printed); and (3) a rehearsal of the demo mission on shoald's
 * two rehearsal threads against `shoal montecarlo --threads 2` on the same seeds (target:
 * within 10 %), then a live 6-vehicle run's frame delay to 10 watchers while a
 * rehearsal flies (target: p99 under 100 ms). $REHEARSAL_RUNS seeds (default 20; the
 * issue's figure is 200, about 25 minutes here).
 * `make soak` (--soak SECONDS): wrk on five GET routes and 200 watchers of 6-vehicle
 * runs flown one after another, for the whole period, shoald's VmRSS sampled; it fails
 * on any HTTP error, any message a watcher missed, any dropped frame, or memory growth
 * past SOAK_GROWTH_MIB after the warm-up. Timing lives here, never in the tests. */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <dirent.h>
#include <dlfcn.h>
#include <microhttpd.h>
#include <fcntl.h>
#include <math.h>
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

#define WATCHERS 1000     /* make bench: the 1,000 watchers of a 6-vehicle run */
#define SOAK_WATCHERS 200 /* make soak: beside its wrk load for the whole period */
#define WATCH_S 20.0
#define DELAY_MS_MAX 10000 /* a frame's delay is kept in 1 ms buckets up to here */

/* the soak's bounds and load */
#define SOAK_RUN_S 60.0       /* each run is stopped after this and the next started */
#define SOAK_TIME_SCALE 100   /* at most 10 × rate_hz: beyond, the stored 10-s grid sets the wire rate */
#define SOAK_WARMUP_S 30.0    /* memory after this is the baseline (a fifth of a shorter soak) */
#define SOAK_GROWTH_MIB 64.0  /* bound on VmRSS growth past the baseline */
#define SOAK_SAMPLE_S 2.0     /* VmRSS every */
#define SOAK_WRK "-t2 -c32"

static int port, ws_port;
static int n_watchers = WATCHERS; /* this run's (the soak's fewer) */
static pid_t server_pid;
static char server_dir[] = "/tmp/shoal-bench-XXXXXX";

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

/* POST that must answer 201: the new resource's id, or -1. */
static long post_id(const char *path, const char *body)
{
    char *out = NULL;
    long id = http("POST", path, body, &out) == 201 && out ? id_in(out) : -1;
    free(out);
    return id;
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

/* A mission file stored and planned: the plan's id (mission id in *mission), or -1. */
static long mission_plan(const char *file, long *mission)
{
    char *doc = read_all(file);
    long m = doc ? post_id("/api/missions", doc) : -1;
    free(doc);
    if (mission)
        *mission = m;
    char url[64];
    snprintf(url, sizeof url, "/api/missions/%ld/plans", m);
    return m < 0 ? -1 : post_id(url, NULL);
}

/* shoald on two free loopback ports and a temp database; 0 once it answers. */
static int start_server(void)
{
    if (!mkdtemp(server_dir))
        return -1;
    port = free_port();
    ws_port = free_port();
    char cmd[512];
    /* wrk and the watchers are one client from one address: shoald's per-client rate
     * limit off, or it would be what is measured */
    snprintf(cmd, sizeof cmd,
             "exec build/shoald --port %d --ws-port %d --db %s/b.db --demo '' --log-level error --workers 2 --rate-limit 0 "
             "--rehearsal-threads 2",
             port, ws_port, server_dir);
    server_pid = fork();
    if (server_pid == 0) {
        execl("/bin/sh", "sh", "-c", cmd, (char *)NULL);
        _exit(127);
    }
    for (int i = 0; i < 200; i++) {
        if (http("GET", "/api/health", NULL, NULL) == 200)
            return 0;
        usleep(50000);
    }
    return -1;
}

/* Stops shoald, removes the temp dir; the server's exit status (-1: it had died). */
static int stop_server(void)
{
    int st = 0, died = waitpid(server_pid, &st, WNOHANG) == server_pid;
    if (!died) {
        kill(server_pid, SIGTERM);
        waitpid(server_pid, &st, 0);
    }
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", server_dir);
    if (system(cmd) != 0)
        return -1;
    return died ? -1 : WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* ---- websocket watchers ------------------------------------------------------------- */

/* message kinds a watcher tells apart */
enum { K_HELLO, K_SUBSCRIBED, K_FRAME, K_EVENT, K_STATUS, K_SUMMARY, K_OTHER, K_N };

typedef struct watcher {
    int fd, closed, bad; /* bad: a frame this client does not read (fragment, oversized) */
    char buf[131072];    /* a whole message of shoald's largest (64 KiB) and its header */
    size_t len;
    long frames;         /* frame messages, all runs */
    long n[K_N];         /* messages by kind, all runs */
    long run_msgs;       /* messages on the current run's topic */
    long subscribed_to;  /* the run the last "subscribed" named */
    int ended, summary;  /* the current run's final status, its summary */
    long pings;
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

/* One masked client frame (opcode 0x1 text, 0xA pong) of up to 125 bytes. */
static void ws_send(watcher *w, int opcode, const char *data, size_t n)
{
    unsigned char f[6 + 125];
    if (n > 125)
        return;
    f[0] = (unsigned char)(0x80 | opcode);
    f[1] = (unsigned char)(0x80 | n);
    unsigned char mask[4] = {1, 2, 3, 4};
    memcpy(f + 2, mask, 4);
    for (size_t i = 0; i < n; i++)
        f[6 + i] = (unsigned char)data[i] ^ mask[i % 4];
    (void)!write(w->fd, f, 6 + n);
}

static void ws_text(watcher *w, const char *text) { ws_send(w, 0x1, text, strlen(text)); }

static int kind_of(const char *msg, size_t n)
{
    static const char *const names[] = {"hello", "subscribed", "frame", "event", "status", "summary"};
    if (n < 10 || memcmp(msg, "{\"type\":\"", 9))
        return K_OTHER;
    for (int k = 0; k < K_OTHER; k++) {
        size_t l = strlen(names[k]);
        if (n > 9 + l && !memcmp(msg + 9, names[k], l) && msg[9 + l] == '"')
            return k;
    }
    return K_OTHER;
}

/* One text message: counted by kind; a frame's delay into hist (1 ms buckets). */
static void on_text(watcher *w, char *msg, size_t n, long *hist)
{
    int k = kind_of(msg, n);
    w->n[k]++;
    if (k == K_FRAME || k == K_EVENT || k == K_STATUS || k == K_SUMMARY)
        w->run_msgs++;
    char save = msg[n - 1];
    msg[n - 1] = '\0';
    if (k == K_FRAME) {
        const char *s = strstr(msg, "\"sent_ms\":");
        if (s) {
            long long d = wall_ms() - atoll(s + 10);
            hist[d < 0 ? 0 : d > DELAY_MS_MAX ? DELAY_MS_MAX : d]++;
        }
        w->frames++;
    } else if (k == K_SUBSCRIBED) {
        const char *s = strstr(msg, "\"run\":");
        w->subscribed_to = s ? atol(s + 6) : -1;
    } else if (k == K_STATUS) {
        w->ended |= strstr(msg, "\"state\":\"finished\"") || strstr(msg, "\"state\":\"stopped\"") ||
                    strstr(msg, "\"state\":\"failed\"");
    } else if (k == K_SUMMARY) {
        w->summary = 1;
    }
    msg[n - 1] = save;
}

/* Consumes whole frames in w->buf: text messages, pings (answered), a close. */
static void ws_parse(watcher *w, long *hist)
{
    for (;;) {
        if (w->len < 2)
            return;
        int opcode = w->buf[0] & 0x0f, fin = (w->buf[0] & 0x80) != 0;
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
        if (h + n > sizeof w->buf || (!fin && opcode != 0x9)) {
            w->bad = 1;
            return;
        }
        if (w->len < h + n)
            return;
        char *msg = w->buf + h;
        if (opcode == 0x1 && n > 0)
            on_text(w, msg, n, hist);
        else if (opcode == 0x9) {
            w->pings++;
            ws_send(w, 0xA, msg, n);
        } else if (opcode == 0x8)
            w->closed = 1;
        memmove(w->buf, w->buf + h + n, w->len - h - n);
        w->len -= h + n;
    }
}

/* Reads whatever the watchers have for up to ms milliseconds. */
static void ws_pump(watcher *w, int n, int ms, long *hist)
{
    struct pollfd pf[WATCHERS];
    for (int i = 0; i < n; i++)
        pf[i] = (struct pollfd){w[i].closed || w[i].bad ? -1 : w[i].fd, POLLIN, 0};
    if (poll(pf, (nfds_t)n, ms) <= 0)
        return;
    for (int i = 0; i < n; i++)
        if (pf[i].revents & (POLLIN | POLLHUP | POLLERR)) {
            ssize_t r = read(w[i].fd, w[i].buf + w[i].len, sizeof w[i].buf - w[i].len);
            if (r > 0) {
                w[i].len += (size_t)r;
                ws_parse(&w[i], hist);
            } else if (r == 0) {
                w[i].closed = 1;
            }
        }
}

static int connect_watchers(watcher *w)
{
    int connected = 0;
    for (int i = 0; i < n_watchers; i++)
        connected += ws_connect(&w[i]) == 0;
    return connected;
}

static void close_watchers(watcher *w)
{
    for (int i = 0; i < n_watchers; i++)
        if (w[i].fd >= 0)
            close(w[i].fd);
}

static void subscribe_all(watcher *w, long run)
{
    char sub[64];
    snprintf(sub, sizeof sub, "{\"type\":\"subscribe\",\"run\":%ld}", run);
    for (int i = 0; i < n_watchers; i++)
        if (w[i].fd >= 0)
            ws_text(&w[i], sub);
}

/* The delay below which a fraction q of the histogram's frames fall (ms). */
static long hist_quantile(const long *hist, double q)
{
    long total = 0, seen = 0;
    for (int i = 0; i <= DELAY_MS_MAX; i++)
        total += hist[i];
    for (int i = 0; i <= DELAY_MS_MAX; i++)
        if ((seen += hist[i]) > (long)(total * q))
            return i;
    return total ? DELAY_MS_MAX : -1;
}

static long hist_max(const long *hist)
{
    for (int i = DELAY_MS_MAX; i >= 0; i--)
        if (hist[i])
            return i;
    return -1;
}

static long metric(const char *text, const char *name)
{
    char key[96];
    snprintf(key, sizeof key, "\n%s ", name);
    const char *p = strstr(text, key);
    return p ? atol(p + strlen(key)) : -1;
}

/* ---- make bench --------------------------------------------------------------------- */

typedef struct wrk_result {
    long requests, non2xx, sock_errors;
    double rps;
    char p50[32], p99[32];
    int ran;
} wrk_result;

static void wrk_parse(FILE *wp, wrk_result *r)
{
    char line[512];
    snprintf(r->p50, sizeof r->p50, "?");
    snprintf(r->p99, sizeof r->p99, "?");
    while (fgets(line, sizeof line, wp)) {
        long c, rd, wr, to;
        if (!strncmp(line, "Requests/sec:", 13))
            r->rps = atof(line + 13);
        else if (strstr(line, " requests in "))
            r->requests = atol(line);
        else if (sscanf(line, " Non-2xx or 3xx responses: %ld", &c) == 1)
            r->non2xx = c;
        else if (sscanf(line, " Socket errors: connect %ld, read %ld, write %ld, timeout %ld", &c, &rd, &wr, &to) == 4)
            r->sock_errors = c + rd + wr + to;
        else if (strstr(line, " 50%"))
            sscanf(line, " 50%% %31s", r->p50);
        else if (strstr(line, " 99%"))
            sscanf(line, " 99%% %31s", r->p99);
    }
}

/* ---- the ceiling: a bare libmicrohttpd responder ------------------------------------------ */

/* libmicrohttpd is reached through dlopen: the benchmark's build links nothing, and the
 * bare responder must be the same library shoald runs on. */
typedef struct MHD_Daemon *(*start_fn)(unsigned int, uint16_t, MHD_AcceptPolicyCallback, void *,
                                       MHD_AccessHandlerCallback, void *, ...);
typedef struct MHD_Response *(*buffer_fn)(size_t, void *, enum MHD_ResponseMemoryMode);
typedef enum MHD_Result (*queue_fn)(struct MHD_Connection *, unsigned int, struct MHD_Response *);
typedef void (*destroy_fn)(struct MHD_Response *);
typedef enum MHD_Result (*header_fn)(struct MHD_Response *, const char *, const char *);

static struct {
    buffer_fn buffer;
    queue_fn queue;
    destroy_fn destroy;
    header_fn header;
    char *body;
    size_t len;
} bare;

/* Every request answered 200 with the body, as shoald answers a cached GET: a response
 * made per request from the bytes (not copied), its content type and nosniff. */
static enum MHD_Result bare_handle(void *cls, struct MHD_Connection *c, const char *url, const char *method,
                                   const char *version, const char *upload, size_t *upload_size, void **con_cls)
{
    (void)cls, (void)url, (void)method, (void)version, (void)upload, (void)upload_size;
    if (!*con_cls) {
        *con_cls = (void *)1;
        return MHD_YES;
    }
    struct MHD_Response *r = bare.buffer(bare.len, bare.body, MHD_RESPMEM_PERSISTENT);
    bare.header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "application/json");
    bare.header(r, "X-Content-Type-Options", "nosniff");
    enum MHD_Result ok = bare.queue(c, 200, r);
    bare.destroy(r);
    return ok;
}

/* A child process serving body on 127.0.0.1:bport with shoald's daemon flags (http.c:
 * internal polling thread, epoll, a pool of 2, the same timeout and limits); its pid,
 * or -1. */
static pid_t bare_start(int bport, const char *body, size_t len)
{
    pid_t pid = fork();
    if (pid != 0)
        return pid;
    void *lib = dlopen("libmicrohttpd.so.12", RTLD_NOW);
    start_fn start = lib ? (start_fn)dlsym(lib, "MHD_start_daemon") : NULL;
    bare.buffer = lib ? (buffer_fn)dlsym(lib, "MHD_create_response_from_buffer") : NULL;
    bare.queue = lib ? (queue_fn)dlsym(lib, "MHD_queue_response") : NULL;
    bare.destroy = lib ? (destroy_fn)dlsym(lib, "MHD_destroy_response") : NULL;
    bare.header = lib ? (header_fn)dlsym(lib, "MHD_add_response_header") : NULL;
    bare.body = malloc(len + 1);
    if (!start || !bare.buffer || !bare.queue || !bare.destroy || !bare.header || !bare.body)
        _exit(3);
    memcpy(bare.body, body, len);
    bare.len = len;
    struct sockaddr_in sa = {.sin_family = AF_INET, .sin_port = htons((uint16_t)bport),
                             .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
    struct MHD_Daemon *d = start(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_USE_ITC, (uint16_t)bport, NULL,
                                 NULL, bare_handle, NULL, MHD_OPTION_THREAD_POOL_SIZE, (unsigned)2,
                                 MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)30, MHD_OPTION_CONNECTION_LIMIT, (unsigned)2000,
                                 MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)(64 * 1024), MHD_OPTION_SOCK_ADDR,
                                 (struct sockaddr *)&sa, MHD_OPTION_END);
    if (!d)
        _exit(4);
    for (;;)
        pause(); /* until the benchmark kills it */
}

/* wrk on url for seconds: requests/s and p99 (into p99, "?" when not given). */
static double wrk_once(const char *url, int seconds, char *p99, size_t n)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "wrk -t2 -c64 -d%ds --latency %s 2>&1", seconds, url);
    FILE *wp = popen(cmd, "r");
    wrk_result r = {0};
    if (wp) {
        wrk_parse(wp, &r);
        if (pclose(wp) != 0 || r.non2xx || r.sock_errors)
            r.rps = -1;
    }
    snprintf(p99, n, "%s", r.p99);
    return wp ? r.rps : -1;
}

/* GET path on shoald beside the bare responder with its answer's bytes, in turns. */
static void ceiling(const char *path, double target)
{
    char *body = NULL;
    if (http("GET", path, NULL, &body) != 200 || !body) {
        printf("GET %s: no answer to measure\n", path);
        free(body);
        return;
    }
    size_t len = strlen(body);
    int bport = free_port();
    pid_t bpid = bare_start(bport, body, len);
    free(body);
    char url_s[128], url_b[128], p99s[32] = "?", p99b[32] = "?";
    snprintf(url_s, sizeof url_s, "http://127.0.0.1:%d%s", port, path);
    snprintf(url_b, sizeof url_b, "http://127.0.0.1:%d/", bport);
    int up = 0;
    for (int i = 0; i < 100 && !up && bpid > 0; i++) {
        int fd = connect_to(bport);
        up = fd >= 0;
        if (fd >= 0)
            close(fd);
        else
            usleep(50000);
    }
    double s_sum = 0, b_sum = 0;
    int turns = 2, ok = up;
    for (int t = 0; t < turns && ok; t++) {
        double rs = wrk_once(url_s, 5, p99s, sizeof p99s), rb = wrk_once(url_b, 5, p99b, sizeof p99b);
        ok = rs > 0 && rb > 0;
        s_sum += rs;
        b_sum += rb;
    }
    if (bpid > 0) {
        kill(bpid, SIGKILL);
        waitpid(bpid, NULL, 0);
    }
    if (!ok) {
        printf("GET %s: %s\n", path, up ? "wrk failed or saw errors (deploy/install-deps.sh installs wrk)"
                                         : "the bare responder did not start");
        return;
    }
    double ratio = s_sum / b_sum;
    printf("GET %-22s %7zu B  shoald %8.0f req/s (p99 %s)  bare libmicrohttpd %8.0f req/s (p99 %s)  %5.1f %% of the "
           "ceiling  %s (target %.0f %%)\n",
           path, len, s_sum / turns, p99s, b_sum / turns, p99b, 100 * ratio, ratio >= target ? "met" : "MISSED",
           100 * target);
}

static int rehearsal_bench(void);

static int bench(void)
{
    long mission;
    /* the demo mission: a 4.2 KB answer, its plan ~110 KB (what the issue measured) */
    char *out = NULL, *doc = read_all("examples/missions/three-areas.json");
    mission = doc ? post_id("/api/missions", doc) : -1;
    free(doc);
    if (mission < 0)
        return 1;
    printf("\nshoald (loopback, 2 cores shared by server and clients)\n");
    /* (1) cached GETs beside the ceiling */
    long mplan = mission_plan("examples/missions/three-areas.json", NULL);
    char mpath[64], ppath[64];
    snprintf(mpath, sizeof mpath, "/api/missions/%ld", mission);
    snprintf(ppath, sizeof ppath, "/api/plans/%ld", mplan);
    ceiling(mpath, 0.5);
    if (mplan > 0)
        ceiling(ppath, 0.3);
    /* (2) 1,000 watchers of a 6-vehicle run at 10 Hz */
    long plan = mission_plan("examples/missions/holes-20km2.json", NULL);
    static watcher w[WATCHERS];
    int connected = connect_watchers(w);
    char url[64], body[128];
    snprintf(url, sizeof url, "/api/plans/%ld/runs", plan);
    snprintf(body, sizeof body, "{\"seed\": 1, \"time_scale\": 60, \"rate_hz\": 10}");
    long run = plan < 0 ? -1 : post_id(url, body);
    if (run < 0)
        return 1;
    subscribe_all(w, run);
    static long hist[DELAY_MS_MAX + 1];
    double t0 = now_s();
    while (now_s() - t0 < WATCH_S)
        ws_pump(w, n_watchers, 100, hist);
    snprintf(url, sizeof url, "/api/runs/%ld/stop", run);
    http("POST", url, NULL, NULL);
    long lo = -1, hi = 0, nd = 0;
    for (int i = 0; i < n_watchers; i++) {
        lo = lo < 0 || w[i].frames < lo ? w[i].frames : lo;
        hi = w[i].frames > hi ? w[i].frames : hi;
    }
    for (int i = 0; i <= DELAY_MS_MAX; i++)
        nd += hist[i];
    http("GET", "/metrics", NULL, &out);
    long dropped = out ? metric(out, "shoal_ws_frames_dropped_total") : -1;
    free(out);
    long p50 = hist_quantile(hist, 0.5), p99w = hist_quantile(hist, 0.99);
    if (nd > 0)
        printf("websocket fan-out: %d watchers of a 6-vehicle run at 10 Hz for %.0f s: %ld frames (%ld..%ld per "
               "watcher), delay p50 %ld ms, p99 %ld ms, max %ld ms, %ld dropped  %s\n",
               connected, WATCH_S, nd, lo, hi, p50, p99w, hist_max(hist), dropped,
               p99w < 50 && dropped == 0 ? "met (p99 < 50 ms, no drops)" : "MISSED (p99 < 50 ms, no drops)");
    close_watchers(w);
    return rehearsal_bench();
}

/* ---- (3) rehearsals ------------------------------------------------------------------- */

#define LIVE_WATCHERS 10

/* A number after "key": in a JSON text (NAN when absent). */
static double json_num(const char *text, const char *key)
{
    char k[64];
    snprintf(k, sizeof k, "\"%s\":", key);
    const char *p = text ? strstr(text, k) : NULL;
    return p ? atof(p + strlen(k)) : NAN;
}

static int rehearsal_state_is(long id, const char *state)
{
    char url[64], *out = NULL, want[48];
    snprintf(url, sizeof url, "/api/rehearsals/%ld", id);
    snprintf(want, sizeof want, "\"state\":\"%s\"", state);
    int ok = http("GET", url, NULL, &out) == 200 && out && strstr(out, want);
    free(out);
    return ok;
}

static int rehearsal_bench(void)
{
    const char *env = getenv("REHEARSAL_RUNS");
    int runs = env && atoi(env) > 0 ? atoi(env) : 20;
    const char *mission = "examples/missions/three-areas.json";
    long plan = mission_plan(mission, NULL);
    if (plan < 0)
        return 1;
    /* the CLI on the same seeds, two threads */
    char cmd[256];
    snprintf(cmd, sizeof cmd, "SHOAL_VEHICLE_DIR=engine/vehicles build/shoal montecarlo %s --runs %d --threads 2 "
             ">/dev/null", mission, runs);
    double t0 = now_s();
    if (system(cmd) != 0)
        return 1;
    double cli = now_s() - t0;
    char url[96], body[96], *out = NULL;
    snprintf(url, sizeof url, "/api/plans/%ld/rehearsals", plan);
    snprintf(body, sizeof body, "{\"runs\":%d,\"first_seed\":1}", runs);
    long id = post_id(url, body);
    if (id < 0)
        return 1;
    t0 = now_s();
    while (!rehearsal_state_is(id, "finished")) {
        if (now_s() - t0 > 36000)
            return 1;
        usleep(200000);
    }
    double poll_wall = now_s() - t0;
    snprintf(url, sizeof url, "/api/rehearsals/%ld", id);
    http("GET", url, NULL, &out);
    double wall = json_num(out ? strstr(out, "\"summary\"") : NULL, "wall_s");
    free(out);
    double ratio = wall / cli;
    printf("rehearsal: %d seeds of the demo mission (2 vehicles): shoald's 2 rehearsal threads %.1f s (%.1f s to "
           "the finished state by polling), shoal montecarlo --threads 2 %.1f s: %.2f×  %s\n",
           runs, wall, poll_wall, cli, ratio, ratio <= 1.10 ? "met (within 10 %)" : "MISSED (within 10 %)");

    /* a live run watched while a long rehearsal flies at its lowered priority */
    snprintf(url, sizeof url, "/api/plans/%ld/rehearsals", plan);
    long bg = post_id(url, "{\"runs\":10000}");
    long live_plan = mission_plan("examples/missions/holes-20km2.json", NULL);
    static watcher w[LIVE_WATCHERS];
    int n_saved = n_watchers, connected = 0;
    n_watchers = LIVE_WATCHERS;
    connected = connect_watchers(w);
    snprintf(url, sizeof url, "/api/plans/%ld/runs", live_plan);
    long run = bg < 0 || live_plan < 0 ? -1 : post_id(url, "{\"seed\": 1, \"time_scale\": 60, \"rate_hz\": 10}");
    static long hist[DELAY_MS_MAX + 1];
    if (run >= 0) {
        subscribe_all(w, run);
        t0 = now_s();
        while (now_s() - t0 < WATCH_S)
            ws_pump(w, n_watchers, 100, hist);
        snprintf(url, sizeof url, "/api/runs/%ld/stop", run);
        http("POST", url, NULL, NULL);
    }
    snprintf(url, sizeof url, "/api/rehearsals/%ld/stop", bg);
    http("POST", url, NULL, NULL);
    close_watchers(w);
    n_watchers = n_saved;
    long nd = 0;
    for (int i = 0; i <= DELAY_MS_MAX; i++)
        nd += hist[i];
    if (run < 0 || nd == 0)
        return 1;
    long p99 = hist_quantile(hist, 0.99);
    printf("rehearsal: a live 6-vehicle run at 60x, 10 Hz, to %d watchers while a rehearsal flies: %ld frames, delay "
           "p50 %ld ms, p99 %ld ms, max %ld ms  %s\n",
           connected, nd, hist_quantile(hist, 0.5), p99, hist_max(hist),
           p99 < 100 ? "met (p99 < 100 ms)" : "MISSED (p99 < 100 ms)");
    return 0;
}

/* ---- make soak ---------------------------------------------------------------------- */

/* VmRSS of the server in KiB (-1: gone); its open descriptors into *fds. */
static long server_rss_kib(int *fds)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)server_pid);
    FILE *f = fopen(path, "r");
    long kib = -1;
    while (f && fgets(line, sizeof line, f))
        if (!strncmp(line, "VmRSS:", 6))
            kib = atol(line + 6);
    if (f)
        fclose(f);
    snprintf(path, sizeof path, "/proc/%d/fd", (int)server_pid);
    DIR *d = opendir(path);
    *fds = 0;
    for (struct dirent *e; d && (e = readdir(d));)
        *fds += e->d_name[0] != '.';
    if (d)
        closedir(d);
    return kib;
}

/* Sum of shoal_http_requests_total over statuses of 400 and up. */
static long http_errors(const char *metrics)
{
    long n = 0;
    for (const char *p = metrics; (p = strstr(p, "\nshoal_http_requests_total{"));) {
        p++;
        const char *s = strstr(p, "status=\""), *v = strstr(p, "} ");
        const char *eol = strchr(p, '\n');
        if (s && v && (!eol || v < eol) && atoi(s + 8) >= 400)
            n += atol(v + 2);
    }
    return n;
}

typedef struct soak_state {
    watcher *w;
    long *hist;
    long plan, run, runs, failed_runs;
    double run_t0, ended_t;
    int stop_sent;
} soak_state;

/* Subscribes every watcher to the run about to be made, waits for all the replies (so
 * none misses its first messages), then makes it: 0, or -1 when that failed. */
static int soak_next_run(soak_state *s)
{
    long next = s->run + 1; /* a fresh database numbers runs 1, 2, … */
    for (int i = 0; i < n_watchers; i++) {
        s->w[i].ended = s->w[i].summary = 0;
        s->w[i].run_msgs = 0;
    }
    subscribe_all(s->w, next);
    double t = now_s();
    for (int all = 0; !all && now_s() - t < 10;) {
        ws_pump(s->w, n_watchers, 50, s->hist);
        all = 1;
        for (int i = 0; i < n_watchers; i++)
            all &= s->w[i].subscribed_to == next;
    }
    char url[64], body[128];
    snprintf(url, sizeof url, "/api/plans/%ld/runs", s->plan);
    snprintf(body, sizeof body, "{\"seed\": %ld, \"time_scale\": %d, \"rate_hz\": 10}", next, SOAK_TIME_SCALE);
    long id = post_id(url, body);
    if (id != next) {
        fprintf(stderr, "soak: run %ld expected, got %ld\n", next, id);
        return -1;
    }
    s->run = id;
    s->runs++;
    s->run_t0 = now_s();
    s->ended_t = 0;
    s->stop_sent = 0;
    return 0;
}

/* The current run is over for every watcher: its final status and summary seen (or the
 * summary 3 s overdue — then the message counts show what went missing). */
static int soak_run_over(soak_state *s)
{
    int ended = 1, summaries = 1;
    for (int i = 0; i < n_watchers; i++) {
        ended &= s->w[i].ended || s->w[i].closed;
        summaries &= s->w[i].summary || s->w[i].closed;
    }
    if (ended && !s->ended_t)
        s->ended_t = now_s();
    return ended && (summaries || now_s() - s->ended_t > 3);
}

static void soak_stop_run(soak_state *s)
{
    char url[64];
    snprintf(url, sizeof url, "/api/runs/%ld/stop", s->run);
    http("POST", url, NULL, NULL);
    s->stop_sent = 1;
}

static int soak(double seconds)
{
    static watcher w[WATCHERS];
    static long hist[DELAY_MS_MAX + 1];
    soak_state s = {.w = w, .hist = hist};
    long mission;
    s.plan = mission_plan("examples/missions/holes-20km2.json", &mission);
    char *out = NULL;
    http("GET", "/metrics", NULL, &out);
    long published0 = out ? metric(out, "shoal_ws_published_total") : -1, sent0 = out ? metric(out, "shoal_ws_messages_sent_total") : -1;
    free(out);
    int fds0 = 0, fds_end = 0;
    long rss0 = server_rss_kib(&fds0);
    int connected = connect_watchers(w);
    if (s.plan < 0 || connected < n_watchers || soak_next_run(&s)) {
        fprintf(stderr, "soak: set-up failed (plan %ld, %d watchers)\n", s.plan, connected);
        return 1;
    }
    char cmd[512];
    snprintf(cmd, sizeof cmd,
             "wrk %s -d%.0fs --latency -s bench/server/soak.lua http://127.0.0.1:%d -- %ld %ld 2>&1", SOAK_WRK,
             seconds, port, mission, s.run);
    FILE *wp = popen(cmd, "r");
    double t0 = now_s(), next_sample = t0, warmup = seconds / 5 < SOAK_WARMUP_S ? seconds / 5 : SOAK_WARMUP_S;
    long rss_warm = -1, rss_max = 0, rss_max_after = 0;
    float rss_at_30[64];
    int n_at_30 = 0, wrk_ok = wp != NULL;
    while (now_s() - t0 < seconds) {
        ws_pump(w, n_watchers, 100, hist);
        double t = now_s();
        if (t >= next_sample) {
            int fds;
            long kib = server_rss_kib(&fds);
            if (kib < 0)
                break; /* the server is gone */
            rss_max = kib > rss_max ? kib : rss_max;
            if (t - t0 >= warmup) {
                if (rss_warm < 0)
                    rss_warm = kib;
                rss_max_after = kib > rss_max_after ? kib : rss_max_after;
            }
            if (n_at_30 < 64 && t - t0 >= 30.0 * n_at_30)
                rss_at_30[n_at_30++] = (float)(kib / 1024.0);
            next_sample += SOAK_SAMPLE_S;
        }
        if (!s.stop_sent && t - s.run_t0 >= SOAK_RUN_S && t - t0 < seconds - 1)
            soak_stop_run(&s);
        if (soak_run_over(&s) && soak_next_run(&s))
            break;
    }
    /* the last run stopped; every watcher reads to its summary */
    soak_stop_run(&s);
    for (double t = now_s(); !soak_run_over(&s) && now_s() - t < 15;)
        ws_pump(w, n_watchers, 100, hist);
    wrk_result wr = {0};
    if (wp) {
        wrk_parse(wp, &wr);
        wrk_ok = pclose(wp) == 0 && wr.requests > 0;
    }
    long rss_end = server_rss_kib(&fds_end);
    close_watchers(w);
    usleep(500000); /* their closes reach the server */
    server_rss_kib(&fds_end);
    http("GET", "/metrics", NULL, &out);
    long published = out ? metric(out, "shoal_ws_published_total") - published0 : -1;
    long sent = out ? metric(out, "shoal_ws_messages_sent_total") - sent0 : -1;
    long dropped = out ? metric(out, "shoal_ws_frames_dropped_total") : -1;
    long errors = out ? http_errors(out) : -1;
    free(out);
    int runs_listed = http("GET", "/api/runs?limit=1000", NULL, &out) == 200;
    for (const char *p = out; p && (p = strstr(p, "\"state\":\"failed\"")); p++)
        s.failed_runs++;
    free(out);

    long lo = -1, hi = 0, frames = 0, received = 0, short_of = 0, closed = 0, bad = 0, pings = 0;
    for (int i = 0; i < n_watchers; i++) {
        lo = lo < 0 || w[i].frames < lo ? w[i].frames : lo;
        hi = w[i].frames > hi ? w[i].frames : hi;
        frames += w[i].frames;
        long topic = w[i].n[K_FRAME] + w[i].n[K_EVENT] + w[i].n[K_STATUS] + w[i].n[K_SUMMARY];
        for (int k = 0; k < K_N; k++)
            received += w[i].n[k];
        short_of += topic < published ? published - topic : 0;
        closed += w[i].closed;
        bad += w[i].bad;
        pings += w[i].pings;
    }
    double growth = rss_warm < 0 ? 0 : (rss_max_after - rss_warm) / 1024.0;
    int http_ok = wrk_ok && wr.non2xx == 0 && wr.sock_errors == 0 && errors == 0;
    int ws_ok = short_of == 0 && dropped == 0 && closed == 0 && bad == 0 && received == sent && runs_listed &&
                s.failed_runs == 0;
    int mem_ok = rss_warm >= 0 && growth <= SOAK_GROWTH_MIB;

    printf("\nsoak: shoald on loopback for %.0f s (2 cores shared by server and clients)\n", seconds);
    printf("load      wrk %s on GET /api/missions, /api/missions/{id}, /api/runs/{id}, /api/health, /metrics;\n"
           "          %d websocket watchers of 6-vehicle runs at 10 Hz (time scale %d), each run stopped after "
           "%.0f s and the next started (%ld runs)\n",
           SOAK_WRK, n_watchers, SOAK_TIME_SCALE, SOAK_RUN_S, s.runs);
    printf("http      %ld requests, %.0f/s, latency p50 %s, p99 %s; %ld non-2xx, %ld socket errors, %ld answers >= 400 "
           "in /metrics  %s\n",
           wr.requests, wr.rps, wr.p50, wr.p99, wr.non2xx, wr.sock_errors, errors, http_ok ? "ok" : "FAILED");
    printf("websocket %ld messages published, each received by all %d watchers (%ld short); %ld frames, %ld..%ld per "
           "watcher; delay p50 %ld ms, p99 %ld ms, max %ld ms; %ld dropped, %ld received of %ld sent, %ld closed, "
           "%ld pings answered, %ld failed runs  %s\n",
           published, n_watchers, short_of, frames, lo, hi, hist_quantile(hist, 0.5), hist_quantile(hist, 0.99),
           hist_max(hist), dropped, received, sent, closed, pings, s.failed_runs, ws_ok ? "ok" : "FAILED");
    printf("memory    VmRSS idle %.1f MiB, after the %.0f-s warm-up %.1f MiB, max %.1f MiB, end %.1f MiB; growth after "
           "the warm-up %.1f MiB (bound %.0f MiB)  %s\n",
           rss0 / 1024.0, warmup, rss_warm / 1024.0, rss_max / 1024.0, rss_end / 1024.0, growth, SOAK_GROWTH_MIB,
           mem_ok ? "ok" : "FAILED");
    printf("          VmRSS every 30 s (MiB):");
    for (int i = 0; i < n_at_30; i++)
        printf(" %.1f", rss_at_30[i]);
    printf("; descriptors %d idle, %d once the clients left\n", fds0, fds_end);
    int ok = http_ok && ws_ok && mem_ok;
    printf("soak      %s\n", ok ? "passed" : "FAILED");
    return ok ? 0 : 1;
}

int main(int argc, char **argv)
{
    double soak_s = 0;
    if (argc == 3 && !strcmp(argv[1], "--soak"))
        soak_s = atof(argv[2]);
    else if (argc != 1) {
        fprintf(stderr, "usage: bench_server [--soak SECONDS]\n");
        return 2;
    }
    if (argc == 3 && !(soak_s >= 10 && soak_s <= 86400)) {
        fprintf(stderr, "bench_server: --soak needs 10..86400 seconds, got \"%s\"\n", argv[2]);
        return 2;
    }
    if (start_server()) {
        fprintf(stderr, "bench_server: shoald did not start\n");
        stop_server();
        return 1;
    }
    if (soak_s > 0)
        n_watchers = SOAK_WATCHERS;
    int rc = soak_s > 0 ? soak(soak_s) : bench();
    int srv = stop_server();
    if (soak_s > 0 && srv != 0) {
        printf("soak      FAILED: shoald %s\n", srv < 0 ? "died during the soak" : "exited non-zero");
        rc = 1;
    }
    return rc;
}
