/* SPDX-License-Identifier: MIT
 * http.c — libmicrohttpd glue, static files and request metrics (see http.h). */
#define _GNU_SOURCE
#include "http.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define MAX_ROUTES 64
#define N_BUCKETS 10

static const double BUCKETS[N_BUCKETS] = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.5, 1.0};

/* An address block: family AF_INET (4 bytes of a) or AF_INET6 (16), and its prefix. */
typedef struct cidr {
    int family, bits;
    unsigned char a[16];
} cidr;

/* What the watchdog knows of a connection (MHD's socket context): created when MHD
 * starts the connection, unlinked when it closes it (before it closes the fd, so the
 * watchdog never shuts down a recycled descriptor). Under the server's conn_lock. */
typedef struct conn_track {
    struct conn_track *prev, *next;
    int fd;
    int family;
    unsigned char addr[16];
    int phase;          /* 0 reading a head, 1 reading a body, 2 answering */
    double t0;          /* when the head (phase 0) or the body (phase 1) began */
    uint64_t body_bytes;
    int shut;           /* the watchdog closed it */
} conn_track;

typedef struct route_stat {
    char route[64];
    unsigned status;
    uint64_t count;
} route_stat;

/* A route's latency histogram (its statuses together). */
typedef struct route_lat {
    char route[64];
    uint64_t buckets[N_BUCKETS + 1];
    double sum;
    uint64_t count;
} route_lat;

struct http_server {
    struct MHD_Daemon *d;
    char root[PATH_MAX];
    char cors[256]; /* "" none, "*" any, else the one origin allowed */
    cidr proxies[HTTP_MAX_PROXIES]; /* peers whose forwarding headers are believed */
    int n_proxies;
    unsigned head_timeout_s, min_body_rate, per_ip;
    pthread_mutex_t conn_lock; /* conns, guard, stop_watchdog */
    conn_track *conns;
    http_guard_stats guard;
    int stop_watchdog;
    pthread_cond_t wake;
    pthread_t watchdog;
    int watchdog_started;
    pthread_mutex_t log_lock; /* log_fd */
    int log_fd;               /* −1: no access log; 2: stderr (not ours to close) */
    char log_path[PATH_MAX];
    http_handler handler;
    void *ctx;
    pthread_mutex_t lock;
    route_stat stats[MAX_ROUTES * 8];
    int n_stats;
    route_lat lat[MAX_ROUTES * 2];
    int n_lat;
    uint64_t library_errors; /* what MHD reported through its logger (see mhd_log) */
};

/* The per-request state MHD keeps in *con_cls. */
typedef struct pending {
    char *body;
    size_t len, cap;
    int too_large;
    int answered; /* refused on the first call: the rest is not looked at */
    double t0;
    char client[48];
    char route[64];
} pending;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

const char *http_query(const http_req *r, const char *key)
{
    return MHD_lookup_connection_value((struct MHD_Connection *)r->conn, MHD_GET_ARGUMENT_KIND, key);
}

const char *http_header(const http_req *r, const char *name)
{
    return MHD_lookup_connection_value((struct MHD_Connection *)r->conn, MHD_HEADER_KIND, name);
}

static void record(http_server *s, const char *route, unsigned status, double dt)
{
    pthread_mutex_lock(&s->lock);
    int i = 0;
    while (i < s->n_stats && (s->stats[i].status != status || strcmp(s->stats[i].route, route)))
        i++;
    if (i == s->n_stats && s->n_stats < (int)(sizeof s->stats / sizeof s->stats[0])) {
        snprintf(s->stats[i].route, sizeof s->stats[i].route, "%s", route);
        s->stats[i].status = status;
        s->n_stats++;
    }
    if (i < s->n_stats)
        s->stats[i].count++;
    int l = 0;
    while (l < s->n_lat && strcmp(s->lat[l].route, route))
        l++;
    if (l == s->n_lat && s->n_lat < (int)(sizeof s->lat / sizeof s->lat[0]))
        snprintf(s->lat[s->n_lat++].route, sizeof s->lat[0].route, "%s", route);
    if (l < s->n_lat) {
        int b = 0;
        while (b < N_BUCKETS && dt > BUCKETS[b])
            b++;
        s->lat[l].buckets[b]++;
        s->lat[l].sum += dt;
        s->lat[l].count++;
    }
    pthread_mutex_unlock(&s->lock);
}

static void appendf(char **out, size_t *len, size_t *cap, const char *fmt, ...) __attribute__((format(printf, 4, 5)));

static void appendf(char **out, size_t *len, size_t *cap, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(*out ? *out + *len : NULL, *out ? *cap - *len : 0, fmt, ap);
        va_end(ap);
        if (n < 0)
            return;
        if (*out && *len + (size_t)n < *cap) {
            *len += (size_t)n;
            return;
        }
        size_t ncap = (*cap ? *cap * 2 : 4096) + (size_t)n;
        char *nb = realloc(*out, ncap);
        if (!nb)
            return;
        *out = nb;
        *cap = ncap;
    }
}

void http_metrics_text(http_server *s, char **out, size_t *len, size_t *cap)
{
    pthread_mutex_lock(&s->lock);
    appendf(out, len, cap, "# HELP shoal_http_requests_total HTTP requests by route and status.\n"
                           "# TYPE shoal_http_requests_total counter\n");
    for (int i = 0; i < s->n_stats; i++)
        appendf(out, len, cap, "shoal_http_requests_total{route=\"%s\",status=\"%u\"} %llu\n", s->stats[i].route,
                s->stats[i].status, (unsigned long long)s->stats[i].count);
    appendf(out, len, cap, "# HELP shoal_http_request_duration_seconds Time to answer a request, by route.\n"
                           "# TYPE shoal_http_request_duration_seconds histogram\n");
    for (int l = 0; l < s->n_lat; l++) {
        const route_lat *r = &s->lat[l];
        uint64_t cum = 0;
        for (int b = 0; b <= N_BUCKETS; b++) {
            cum += r->buckets[b];
            char le[16];
            if (b < N_BUCKETS)
                snprintf(le, sizeof le, "%g", BUCKETS[b]);
            else
                snprintf(le, sizeof le, "+Inf");
            appendf(out, len, cap, "shoal_http_request_duration_seconds_bucket{route=\"%s\",le=\"%s\"} %llu\n", r->route, le,
                    (unsigned long long)cum);
        }
        appendf(out, len, cap,
                "shoal_http_request_duration_seconds_sum{route=\"%s\"} %.6f\n"
                "shoal_http_request_duration_seconds_count{route=\"%s\"} %llu\n",
                r->route, r->sum, r->route, (unsigned long long)r->count);
    }
    appendf(out, len, cap,
            "# HELP shoal_http_library_errors_total Errors libmicrohttpd reported: requests it refused itself "
            "(malformed, headers too large, unknown HTTP version: answered by it, not in the JSON shape) and connections "
            "it dropped.\n# TYPE shoal_http_library_errors_total counter\nshoal_http_library_errors_total %llu\n",
            (unsigned long long)s->library_errors);
    pthread_mutex_unlock(&s->lock);
    http_guard_stats g;
    http_guard_stats_get(s, &g);
    appendf(out, len, cap,
            "# HELP shoal_http_connections_open HTTP connections open.\n# TYPE shoal_http_connections_open gauge\n"
            "shoal_http_connections_open %ld\n"
            "# HELP shoal_http_head_timeouts_total Connections closed for a request head not complete in time.\n"
            "# TYPE shoal_http_head_timeouts_total counter\nshoal_http_head_timeouts_total %llu\n"
            "# HELP shoal_http_slow_bodies_total Connections closed for a request body slower than the minimum rate.\n"
            "# TYPE shoal_http_slow_bodies_total counter\nshoal_http_slow_bodies_total %llu\n"
            "# HELP shoal_http_connections_refused_total Connections refused at accept: their address held its cap.\n"
            "# TYPE shoal_http_connections_refused_total counter\nshoal_http_connections_refused_total %llu\n",
            g.open, (unsigned long long)g.head_timeouts, (unsigned long long)g.slow_bodies,
            (unsigned long long)g.per_ip_refused);
}

/* The Origin of a request CORS lets read the answer, or NULL. */
static const char *cors_allowed(const http_server *s, struct MHD_Connection *c)
{
    const char *origin = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Origin");
    if (!s->cors[0] || !origin)
        return NULL;
    return !strcmp(s->cors, "*") || !strcmp(s->cors, origin) ? origin : NULL;
}

static void add_cors(const http_server *s, struct MHD_Connection *c, struct MHD_Response *r)
{
    const char *origin = cors_allowed(s, c);
    if (!origin)
        return;
    MHD_add_response_header(r, "Access-Control-Allow-Origin", origin);
    MHD_add_response_header(r, "Vary", "Origin");
    MHD_add_response_header(r, "Access-Control-Expose-Headers", "ETag, Location, Retry-After, WWW-Authenticate");
}

static enum MHD_Result send_res(const http_server *s, struct MHD_Connection *c, http_res *res)
{
    struct MHD_Response *r = MHD_create_response_from_buffer(res->len, res->body, MHD_RESPMEM_MUST_FREE);
    if (!r) {
        free(res->body);
        return MHD_NO;
    }
    res->body = NULL;
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, res->content_type ? res->content_type : "application/json");
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    /* an answer with an ETag may be kept and revalidated (If-None-Match → 304); the
     * rest may hold what a token allows, and is not kept at all */
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, res->etag[0] ? "private, no-cache" : "no-store");
    if (res->etag[0])
        MHD_add_response_header(r, MHD_HTTP_HEADER_ETAG, res->etag);
    if (res->location[0])
        MHD_add_response_header(r, MHD_HTTP_HEADER_LOCATION, res->location);
    if (res->allow[0])
        MHD_add_response_header(r, MHD_HTTP_HEADER_ALLOW, res->allow);
    if (res->www_authenticate[0])
        MHD_add_response_header(r, MHD_HTTP_HEADER_WWW_AUTHENTICATE, res->www_authenticate);
    if (res->retry_after > 0) {
        char ra[16];
        snprintf(ra, sizeof ra, "%d", res->retry_after);
        MHD_add_response_header(r, MHD_HTTP_HEADER_RETRY_AFTER, ra);
    }
    add_cors(s, c, r);
    enum MHD_Result ok = MHD_queue_response(c, res->status, r);
    MHD_destroy_response(r);
    return ok;
}

static void error_res(http_res *res, unsigned status, const char *code, const char *field, const char *msg)
{
    char buf[512];
    /* the messages here are fixed texts: no escaping is needed */
    int n = snprintf(buf, sizeof buf, "{\"error\":{\"code\":\"%s\",\"message\":\"%s\",\"field\":\"%s\"}}", code, msg,
                     field);
    res->status = status;
    res->body = strndup(buf, (size_t)n);
    res->len = res->body ? (size_t)n : 0;
    res->content_type = "application/json";
}

static const char *content_type_of(const char *path)
{
    static const struct {
        const char *ext, *type;
    } types[] = {{".html", "text/html; charset=utf-8"}, {".js", "text/javascript; charset=utf-8"},
                 {".mjs", "text/javascript; charset=utf-8"}, {".css", "text/css; charset=utf-8"},
                 {".json", "application/json"}, {".svg", "image/svg+xml"}, {".png", "image/png"},
                 {".ico", "image/x-icon"}, {".woff2", "font/woff2"}, {".txt", "text/plain; charset=utf-8"},
                 {".map", "application/json"}, {".wasm", "application/wasm"}};
    const char *dot = strrchr(path, '.');
    for (size_t i = 0; dot && i < sizeof types / sizeof types[0]; i++)
        if (!strcmp(dot, types[i].ext))
            return types[i].type;
    return "application/octet-stream";
}

/* A path's segments are all plain names: no "", ".", ".." and no backslash. */
static int safe_path(const char *p)
{
    if (p[0] != '/' || strchr(p, '\\') || strlen(p) > 1024)
        return 0;
    const char *s = p + 1;
    while (*s) {
        const char *e = strchr(s, '/');
        size_t n = e ? (size_t)(e - s) : strlen(s);
        if ((n == 1 && s[0] == '.') || (n == 2 && s[0] == '.' && s[1] == '.') || (n == 0 && e))
            return 0;
        s += n + (e ? 1 : 0);
    }
    return 1;
}

static enum MHD_Result serve_file(http_server *s, struct MHD_Connection *c, const char *url, unsigned *status,
                                   uint64_t *bytes)
{
    http_res res;
    memset(&res, 0, sizeof res);
    if (!safe_path(url)) {
        error_res(&res, 400, "EINVAL", "path", "not a plain path");
        *status = res.status;
        *bytes = res.len;
        return send_res(s, c, &res);
    }
    char path[PATH_MAX + 1100]; /* the root, a path safe_path capped at 1024, an index */
    snprintf(path, sizeof path, "%s%s", s->root, url);
    size_t pl = strlen(path);
    if (pl > 0 && path[pl - 1] == '/')
        snprintf(path + pl, sizeof path - pl, "index.html");
    int fd = open(path, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    struct stat st;
    if (fd >= 0 && fstat(fd, &st) == 0 && S_ISDIR(st.st_mode)) {
        /* a directory: its index, never a listing */
        close(fd);
        snprintf(path + strlen(path), sizeof path - strlen(path), "/index.html");
        fd = open(path, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    }
    char real[PATH_MAX];
    size_t rl = strlen(s->root);
    if (fd < 0 || fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || !realpath(path, real) ||
        strncmp(real, s->root, rl) != 0 || real[rl] != '/') { /* below the root, not beside it */
        if (fd >= 0)
            close(fd);
        error_res(&res, 404, "ENOTFOUND", "path", "no such file");
        *status = res.status;
        *bytes = res.len;
        return send_res(s, c, &res);
    }
    struct MHD_Response *r = MHD_create_response_from_fd((uint64_t)st.st_size, fd);
    if (!r) {
        close(fd);
        return MHD_NO;
    }
    const char *type = content_type_of(path);
    MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(r, "Content-Security-Policy",
                            "default-src 'self'; connect-src 'self' ws: wss:; img-src 'self' data:; style-src 'self' 'unsafe-inline'");
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL,
                            strncmp(type, "text/html", 9) == 0 ? "no-cache" : "public, max-age=3600");
    *status = 200;
    *bytes = (uint64_t)st.st_size;
    enum MHD_Result ok = MHD_queue_response(c, 200, r);
    MHD_destroy_response(r);
    return ok;
}

/* MHD's own %-decoding, except that a decoded NUL would cut the path short behind the
 * checks ("readme.txt%00.html"): such a value becomes a lone backslash, which no path
 * check and no query parser accepts. */
static size_t unescape(void *cls, struct MHD_Connection *c, char *s)
{
    (void)cls;
    (void)c;
    size_t n = MHD_http_unescape(s);
    if (memchr(s, '\0', n)) {
        s[0] = '\\';
        s[1] = '\0';
        n = 1;
    }
    return n;
}

/* ---- the client behind the peer ------------------------------------------------------ */

/* An address as text (n bytes, spaces around it allowed) into family and a; an IPv4
 * address mapped into IPv6 (::ffff:a.b.c.d) is taken as the IPv4 one, so a block of
 * either spelling matches it. 0 when it is not an address. */
static int parse_ip(const char *txt, size_t n, int *family, unsigned char a[16])
{
    while (n && (*txt == ' ' || *txt == '\t'))
        txt++, n--;
    while (n && (txt[n - 1] == ' ' || txt[n - 1] == '\t'))
        n--;
    char buf[INET6_ADDRSTRLEN + 1];
    if (n == 0 || n >= sizeof buf)
        return 0;
    memcpy(buf, txt, n);
    buf[n] = '\0';
    if (inet_pton(AF_INET, buf, a) == 1) {
        *family = AF_INET;
        return 1;
    }
    if (inet_pton(AF_INET6, buf, a) != 1)
        return 0;
    static const unsigned char mapped[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
    if (!memcmp(a, mapped, 12)) {
        memmove(a, a + 12, 4);
        *family = AF_INET;
    } else {
        *family = AF_INET6;
    }
    return 1;
}

/* "ADDR[/BITS]" (no BITS: the one address) into c; 0 when malformed. */
static int parse_cidr(const char *txt, size_t n, cidr *c)
{
    const char *slash = memchr(txt, '/', n);
    size_t an = slash ? (size_t)(slash - txt) : n;
    if (!parse_ip(txt, an, &c->family, c->a))
        return 0;
    int max = c->family == AF_INET ? 32 : 128;
    c->bits = max;
    if (slash) {
        char b[8];
        size_t bn = n - an - 1;
        if (bn == 0 || bn >= sizeof b)
            return 0;
        memcpy(b, slash + 1, bn);
        b[bn] = '\0';
        char *end;
        long v = strtol(b, &end, 10);
        if (*end || v < 0 || v > max)
            return 0;
        c->bits = (int)v;
    }
    return 1;
}

static int cidr_has(const cidr *c, int family, const unsigned char *a)
{
    if (c->family != family)
        return 0;
    int full = c->bits / 8, rest = c->bits % 8;
    if (memcmp(c->a, a, (size_t)full))
        return 0;
    unsigned char mask = (unsigned char)(0xff << (8 - rest));
    return rest == 0 || (c->a[full] & mask) == (a[full] & mask);
}

static int trusted(const http_server *s, int family, const unsigned char *a)
{
    for (int i = 0; i < s->n_proxies; i++)
        if (cidr_has(&s->proxies[i], family, a))
            return 1;
    return 0;
}

/* The socket's peer as family and bytes; 0 when it has none we know. */
static int peer_of(struct MHD_Connection *c, int *family, unsigned char a[16])
{
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
    const struct sockaddr *sa = ci ? ci->client_addr : NULL;
    if (sa && sa->sa_family == AF_INET) {
        memcpy(a, &((const struct sockaddr_in *)sa)->sin_addr, 4);
        *family = AF_INET;
        return 1;
    }
    if (sa && sa->sa_family == AF_INET6) {
        char t[INET6_ADDRSTRLEN];
        inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)sa)->sin6_addr, t, sizeof t);
        return parse_ip(t, strlen(t), family, a); /* unmaps ::ffff:a.b.c.d */
    }
    return 0;
}

/* The client's address as text (see http.h): the peer, or from a trusted peer the
 * rightmost untrusted X-Forwarded-For hop (every hop trusted: the leftmost), else
 * X-Real-IP. A hop that is not an address stops the walk at the last good one: the
 * proxy that wrote it vouches for nothing after that. */
static void client_of(const http_server *s, struct MHD_Connection *c, char *out, size_t n)
{
    int fam;
    unsigned char a[16];
    snprintf(out, n, "unknown");
    if (!peer_of(c, &fam, a))
        return;
    if (s->n_proxies && trusted(s, fam, a)) {
        const char *xff = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "X-Forwarded-For");
        const char *xri = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "X-Real-IP");
        int f2;
        unsigned char a2[16];
        if (xff) {
            size_t end = strlen(xff);
            while (end > 0) {
                size_t start = end;
                while (start > 0 && xff[start - 1] != ',')
                    start--;
                if (!parse_ip(xff + start, end - start, &f2, a2))
                    break;
                fam = f2;
                memcpy(a, a2, 16);
                if (!trusted(s, fam, a))
                    break;
                end = start ? start - 1 : 0;
            }
        } else if (xri && parse_ip(xri, strlen(xri), &f2, a2)) {
            fam = f2;
            memcpy(a, a2, 16);
        }
    }
    inet_ntop(fam, a, out, (socklen_t)n);
}

/* ---- the watchdog: head deadline, body rate, connections per address ----------------- */

static conn_track *track_of(struct MHD_Connection *c)
{
    const union MHD_ConnectionInfo *ci = MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return ci ? ci->socket_context : NULL;
}

/* Moves a connection's request to phase (see conn_track), or counts body bytes. */
static void track_phase(http_server *s, struct MHD_Connection *c, int phase, size_t bytes)
{
    conn_track *t = track_of(c);
    if (!t)
        return;
    pthread_mutex_lock(&s->conn_lock);
    if (t->phase != phase) {
        t->phase = phase;
        t->t0 = now_s();
        t->body_bytes = 0;
    }
    t->body_bytes += bytes;
    pthread_mutex_unlock(&s->conn_lock);
}

static void notify_conn(void *cls, struct MHD_Connection *c, void **socket_context, enum MHD_ConnectionNotificationCode code)
{
    http_server *s = cls;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        conn_track *t = calloc(1, sizeof *t);
        if (!t)
            return; /* not watched: only ever errs towards serving */
        const union MHD_ConnectionInfo *ci = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
        t->fd = ci ? ci->connect_fd : -1;
        if (!peer_of(c, &t->family, t->addr))
            t->family = 0;
        t->t0 = now_s();
        pthread_mutex_lock(&s->conn_lock);
        t->next = s->conns;
        if (s->conns)
            s->conns->prev = t;
        s->conns = t;
        s->guard.open++;
        pthread_mutex_unlock(&s->conn_lock);
        *socket_context = t;
    } else if (*socket_context) {
        conn_track *t = *socket_context;
        pthread_mutex_lock(&s->conn_lock);
        if (t->prev)
            t->prev->next = t->next;
        else
            s->conns = t->next;
        if (t->next)
            t->next->prev = t->prev;
        s->guard.open--;
        pthread_mutex_unlock(&s->conn_lock);
        free(t);
        *socket_context = NULL;
    }
}

/* At accept: an address at its cap is refused (MHD closes the socket at once). Counted
 * from the open connections, so a connection that never started counts for nothing. */
static enum MHD_Result accept_policy(void *cls, const struct sockaddr *sa, socklen_t len)
{
    http_server *s = cls;
    (void)len;
    int fam;
    unsigned char a[16];
    if (sa->sa_family == AF_INET) {
        fam = AF_INET;
        memcpy(a, &((const struct sockaddr_in *)sa)->sin_addr, 4);
    } else if (sa->sa_family == AF_INET6) {
        char t[INET6_ADDRSTRLEN];
        inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)sa)->sin6_addr, t, sizeof t);
        if (!parse_ip(t, strlen(t), &fam, a))
            return MHD_YES;
    } else {
        return MHD_YES;
    }
    if (trusted(s, fam, a))
        return MHD_YES; /* a proxy carries many clients */
    unsigned n = 0;
    size_t al = fam == AF_INET ? 4 : 16;
    pthread_mutex_lock(&s->conn_lock);
    for (const conn_track *t = s->conns; t; t = t->next)
        n += t->family == fam && !memcmp(t->addr, a, al);
    int over = n >= s->per_ip;
    if (over)
        s->guard.per_ip_refused++;
    pthread_mutex_unlock(&s->conn_lock);
    return over ? MHD_NO : MHD_YES;
}

/* Every quarter second: heads older than the deadline and bodies slower than the rate
 * are cut off. shutdown(2), not close(2): MHD owns the descriptor, sees the socket end
 * and cleans up as for any client that went away. */
static void *watchdog(void *arg)
{
    http_server *s = arg;
    pthread_mutex_lock(&s->conn_lock);
    while (!s->stop_watchdog) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        ts.tv_nsec += 250000000L;
        if (ts.tv_nsec >= 1000000000L) {
            ts.tv_sec++;
            ts.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&s->wake, &s->conn_lock, &ts);
        double now = now_s();
        for (conn_track *t = s->conns; t; t = t->next) {
            if (t->shut || t->fd < 0)
                continue;
            double age = now - t->t0;
            int late_head = t->phase == 0 && age > s->head_timeout_s;
            int slow_body = t->phase == 1 && age > s->head_timeout_s && (double)t->body_bytes < s->min_body_rate * age;
            if (late_head || slow_body) {
                shutdown(t->fd, SHUT_RDWR);
                t->shut = 1;
                if (late_head)
                    s->guard.head_timeouts++;
                else
                    s->guard.slow_bodies++;
            }
        }
    }
    pthread_mutex_unlock(&s->conn_lock);
    return NULL;
}

void http_guard_stats_get(http_server *s, http_guard_stats *out)
{
    pthread_mutex_lock(&s->conn_lock);
    *out = s->guard;
    pthread_mutex_unlock(&s->conn_lock);
}

/* MHD's error log: counted (shoal_http_library_errors_total), not printed — a client
 * can make MHD say things at will. */
static void mhd_log(void *cls, const char *fmt, va_list ap)
{
    (void)fmt;
    (void)ap;
    http_server *s = cls;
    pthread_mutex_lock(&s->lock);
    s->library_errors++;
    pthread_mutex_unlock(&s->lock);
}

/* ---- the access log --------------------------------------------------------------------- */

/* The request's line of the access log (http.h) and its metrics. */
static void done(http_server *s, const pending *p, const char *method, unsigned status, uint64_t bytes, const char *who)
{
    double dt = now_s() - p->t0;
    record(s, p->route, status, dt);
    if (s->log_fd < 0)
        return;
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    struct tm tm;
    gmtime_r(&ts.tv_sec, &tm);
    char t[32];
    strftime(t, sizeof t, "%Y-%m-%dT%H:%M:%S", &tm);
    /* the method as MHD took it, which may be any token a client sent: letters only */
    char m[17];
    size_t i = 0;
    for (; method[i] && i < sizeof m - 1; i++)
        m[i] = (method[i] >= 'A' && method[i] <= 'Z') ? method[i] : '?';
    m[i] = '\0';
    const char *route = p->route;
    size_t ml = strlen(method);
    if (!strncmp(route, method, ml) && route[ml] == ' ')
        route += ml + 1; /* "GET /api/…": the method has its own field */
    char line[384];
    int n = snprintf(line, sizeof line, "%s.%03ldZ %s %s %s %s %u %llu %lld\n", t, ts.tv_nsec / 1000000, p->client,
                     who && who[0] ? who : "-", m, route, status, (unsigned long long)bytes, (long long)(dt * 1e6));
    if (n > (int)sizeof line - 1)
        n = (int)sizeof line - 1;
    pthread_mutex_lock(&s->log_lock);
    ssize_t w = write(s->log_fd, line, (size_t)n);
    (void)w; /* a full disk loses log lines, not answers */
    pthread_mutex_unlock(&s->log_lock);
}

int http_access_log_reopen(http_server *s)
{
    if (!s->log_path[0])
        return 0;
    int fd = open(s->log_path, O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0640);
    if (fd < 0)
        return -1;
    pthread_mutex_lock(&s->log_lock);
    int old = s->log_fd;
    s->log_fd = fd;
    pthread_mutex_unlock(&s->log_lock);
    if (old > 2)
        close(old);
    return 0;
}

static enum MHD_Result handle(void *cls, struct MHD_Connection *c, const char *url, const char *method,
                              const char *version, const char *upload, size_t *upload_size, void **con_cls)
{
    (void)version;
    http_server *s = cls;
    pending *p = *con_cls;
    if (!p) {
        p = calloc(1, sizeof *p);
        if (!p)
            return MHD_NO;
        p->t0 = now_s();
        *con_cls = p;
        track_phase(s, c, 1, 0);
        client_of(s, c, p->client, sizeof p->client);
        const char *cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
        if (cl && strtoull(cl, NULL, 10) > HTTP_MAX_BODY) {
            /* refused now, before the body: MHD sends no 100 Continue to a request
             * answered on this first call, and closes the connection after the answer
             * rather than read what was announced */
            track_phase(s, c, 2, 0);
            http_res res;
            memset(&res, 0, sizeof res);
            error_res(&res, 413, "ERANGE", "body", "the request body is larger than 4 MiB (Content-Length)");
            snprintf(p->route, sizeof p->route, "%s", !strncmp(url, "/api/", 5) ? "api" : "static");
            size_t bytes = res.len;
            enum MHD_Result r = send_res(s, c, &res);
            done(s, p, method, 413, bytes, NULL);
            p->answered = 1;
            return r;
        }
        return MHD_YES;
    }
    if (p->answered) {
        *upload_size = 0;
        return MHD_YES;
    }
    if (*upload_size) {
        track_phase(s, c, 1, *upload_size);
        if (!p->too_large && p->len + *upload_size <= HTTP_MAX_BODY) {
            if (p->len + *upload_size + 1 > p->cap) {
                size_t ncap = (p->len + *upload_size + 1) * 2;
                ncap = ncap > HTTP_MAX_BODY + 1 ? HTTP_MAX_BODY + 1 : ncap;
                char *nb = realloc(p->body, ncap);
                if (!nb)
                    return MHD_NO;
                p->body = nb;
                p->cap = ncap;
            }
            memcpy(p->body + p->len, upload, *upload_size);
            p->len += *upload_size;
        } else {
            p->too_large = 1;
        }
        *upload_size = 0;
        return MHD_YES;
    }
    unsigned status = 500;
    uint64_t bytes = 0;
    char who[100] = "";
    enum MHD_Result ok;
    track_phase(s, c, 2, 0);
    int api = !strncmp(url, "/api/", 5) || !strcmp(url, "/api") || !strcmp(url, "/metrics") || !strncmp(url, "/tiles/", 7);
    snprintf(p->route, sizeof p->route, "%s", api ? "api" : "static");
    if (p->too_large) {
        http_res res;
        memset(&res, 0, sizeof res);
        error_res(&res, 413, "ERANGE", "body", "the request body is larger than 4 MiB");
        status = 413;
        bytes = res.len;
        ok = send_res(s, c, &res);
    } else if (!strcmp(method, "OPTIONS") && cors_allowed(s, c)) {
        /* a preflight from the allowed origin: what it may send */
        struct MHD_Response *r = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
        if (!r)
            return MHD_NO;
        add_cors(s, c, r);
        MHD_add_response_header(r, "Access-Control-Allow-Methods", "GET, HEAD, POST, PUT, DELETE");
        MHD_add_response_header(r, "Access-Control-Allow-Headers", "Authorization, Content-Type, If-Match, If-None-Match");
        MHD_add_response_header(r, "Access-Control-Max-Age", "600");
        status = 204;
        ok = MHD_queue_response(c, 204, r);
        MHD_destroy_response(r);
    } else if (api) {
        http_req rq = {method, url, p->body ? p->body : "", p->len,
                       MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE), c, ""};
        snprintf(rq.peer, sizeof rq.peer, "%s", p->client);
        if (p->body)
            p->body[p->len] = '\0';
        http_res res;
        memset(&res, 0, sizeof res);
        res.status = 500;
        s->handler(s->ctx, &rq, &res);
        if (!res.body) {
            res.body = strdup("");
            res.len = 0;
        }
        status = res.status;
        snprintf(p->route, sizeof p->route, "%s", res.route[0] ? res.route : "api");
        snprintf(who, sizeof who, "%s", res.who);
        bytes = res.len;
        ok = send_res(s, c, &res);
    } else if (strcmp(method, "GET") && strcmp(method, "HEAD")) {
        http_res res;
        memset(&res, 0, sizeof res);
        error_res(&res, 405, "EINVAL", "method", "static files are read with GET");
        snprintf(res.allow, sizeof res.allow, "GET, HEAD");
        status = 405;
        bytes = res.len;
        ok = send_res(s, c, &res);
    } else {
        ok = serve_file(s, c, url, &status, &bytes);
    }
    done(s, p, method, status, bytes, who);
    return ok;
}

static void completed(void *cls, struct MHD_Connection *c, void **con_cls, enum MHD_RequestTerminationCode toe)
{
    (void)toe;
    /* a kept-alive connection's next head starts now, under the same deadline */
    track_phase(cls, c, 0, 0);
    pending *p = *con_cls;
    if (p) {
        free(p->body);
        free(p);
        *con_cls = NULL;
    }
}

/* The trusted proxies' list into s; 0 with e set naming the bad item. */
static int set_proxies(http_server *s, const char *list, shl_err *e)
{
    for (const char *p = list ? list : ""; *p;) {
        size_t n = strcspn(p, ",");
        const char *q = p;
        size_t m = n;
        while (m && *q == ' ')
            q++, m--;
        if (m) {
            if (s->n_proxies == HTTP_MAX_PROXIES) {
                shl_fail(e, SHL_ERANGE, "trusted_proxy", "more than %d blocks", HTTP_MAX_PROXIES);
                return 0;
            }
            if (!parse_cidr(q, m, &s->proxies[s->n_proxies])) {
                shl_fail(e, SHL_EINVAL, "trusted_proxy", "\"%.*s\" is not an address or a CIDR block (10.0.0.0/8, ::1/128)",
                         (int)(m > 60 ? 60 : m), q);
                return 0;
            }
            s->n_proxies++;
        }
        p += n + (p[n] == ',');
    }
    return 1;
}

http_server *http_start(const http_config *cfg, http_handler handler, void *ctx, shl_err *e)
{
    const char *iface = cfg->iface, *web_root = cfg->web_root, *cors_origin = cfg->cors_origin;
    int port = cfg->port, threads = cfg->threads;
    if (port < 1 || port > 65535) {
        shl_fail(e, SHL_EINVAL, "port", "must be 1..65535, got %d", port);
        return NULL;
    }
    http_server *s = calloc(1, sizeof *s);
    if (!s) {
        shl_fail(e, SHL_ENOMEM, "http", "out of memory");
        return NULL;
    }
    if (!realpath(web_root, s->root)) {
        free(s);
        shl_fail(e, SHL_ENOTFOUND, "web_root", "cannot open the web root %s: %s", web_root, strerror(errno));
        return NULL;
    }
    if (cors_origin && strlen(cors_origin) >= sizeof s->cors) {
        free(s);
        shl_fail(e, SHL_ERANGE, "cors_origin", "longer than %zu bytes", sizeof s->cors - 1);
        return NULL;
    }
    snprintf(s->cors, sizeof s->cors, "%s", cors_origin ? cors_origin : "");
    if (!set_proxies(s, cfg->trusted_proxies, e)) {
        free(s);
        return NULL;
    }
    s->handler = handler;
    s->ctx = ctx;
    pthread_mutex_init(&s->lock, NULL);
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons((uint16_t)port);
    sa.sin_addr.s_addr = htonl(INADDR_ANY);
    if (iface && inet_pton(AF_INET, iface, &sa.sin_addr) != 1) {
        pthread_mutex_destroy(&s->lock);
        free(s);
        shl_fail(e, SHL_EINVAL, "bind", "\"%s\" is not an IPv4 address", iface);
        return NULL;
    }
    pthread_mutex_init(&s->log_lock, NULL);
    s->log_fd = cfg->access_log_stderr ? 2 : -1;
    if (cfg->access_log && cfg->access_log[0]) {
        snprintf(s->log_path, sizeof s->log_path, "%s", cfg->access_log);
        if (http_access_log_reopen(s)) {
            shl_fail(e, SHL_ENOTFOUND, "access_log", "cannot open %s: %s", cfg->access_log, strerror(errno));
            pthread_mutex_destroy(&s->log_lock);
            pthread_mutex_destroy(&s->lock);
            free(s);
            return NULL;
        }
    }
    s->head_timeout_s = cfg->head_timeout_s ? cfg->head_timeout_s : 10;
    s->min_body_rate = cfg->min_body_rate ? cfg->min_body_rate : 1024;
    s->per_ip = cfg->per_ip_connections ? cfg->per_ip_connections : 64;
    pthread_mutex_init(&s->conn_lock, NULL);
    pthread_cond_init(&s->wake, NULL);
    /* the per-address cap is accept_policy's (it exempts trusted proxies), not MHD's */
    s->d = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_USE_ITC | MHD_USE_ERROR_LOG,
                            (uint16_t)port, accept_policy,
                            s, handle, s, MHD_OPTION_THREAD_POOL_SIZE, (unsigned)(threads > 0 ? threads : 2),
                            MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)30, MHD_OPTION_CONNECTION_LIMIT, (unsigned)2000,
                            MHD_OPTION_CONNECTION_MEMORY_LIMIT, (size_t)(64 * 1024), MHD_OPTION_SOCK_ADDR,
                            (struct sockaddr *)&sa, MHD_OPTION_NOTIFY_COMPLETED, completed, s,
                            MHD_OPTION_NOTIFY_CONNECTION, notify_conn, s, MHD_OPTION_UNESCAPE_CALLBACK, unescape, s,
                            MHD_OPTION_EXTERNAL_LOGGER, mhd_log, s,
                            MHD_OPTION_END);
    if (!s->d) {
        if (s->log_fd > 2)
            close(s->log_fd);
        pthread_mutex_destroy(&s->log_lock);
        pthread_cond_destroy(&s->wake);
        pthread_mutex_destroy(&s->conn_lock);
        pthread_mutex_destroy(&s->lock);
        free(s);
        shl_fail(e, SHL_ESTATE, "port", "cannot listen on %s:%d (in use?)", iface ? iface : "0.0.0.0", port);
        return NULL;
    }
    s->watchdog_started = pthread_create(&s->watchdog, NULL, watchdog, s) == 0;
    return s;
}

void http_stop(http_server *s)
{
    if (!s)
        return;
    if (s->watchdog_started) {
        pthread_mutex_lock(&s->conn_lock);
        s->stop_watchdog = 1;
        pthread_cond_signal(&s->wake);
        pthread_mutex_unlock(&s->conn_lock);
        pthread_join(s->watchdog, NULL);
    }
    MHD_stop_daemon(s->d);
    pthread_cond_destroy(&s->wake);
    pthread_mutex_destroy(&s->conn_lock);
    if (s->log_fd > 2)
        close(s->log_fd);
    pthread_mutex_destroy(&s->log_lock);
    pthread_mutex_destroy(&s->lock);
    free(s);
}
