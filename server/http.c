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
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define MAX_ROUTES 64
#define N_BUCKETS 10

static const double BUCKETS[N_BUCKETS] = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.5, 1.0};

typedef struct route_stat {
    char route[64];
    unsigned status;
    uint64_t count;
} route_stat;

struct http_server {
    struct MHD_Daemon *d;
    char root[PATH_MAX];
    char cors[256]; /* "" none, "*" any, else the one origin allowed */
    http_handler handler;
    void *ctx;
    pthread_mutex_t lock;
    route_stat stats[MAX_ROUTES * 8];
    int n_stats;
    uint64_t lat_buckets[N_BUCKETS + 1];
    double lat_sum;
    uint64_t lat_count;
};

/* The per-request state MHD keeps in *con_cls. */
typedef struct pending {
    char *body;
    size_t len, cap;
    int too_large;
    double t0;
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
    int b = 0;
    while (b < N_BUCKETS && dt > BUCKETS[b])
        b++;
    s->lat_buckets[b]++;
    s->lat_sum += dt;
    s->lat_count++;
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
    appendf(out, len, cap, "# HELP shoal_http_request_duration_seconds Time to answer a request.\n"
                           "# TYPE shoal_http_request_duration_seconds histogram\n");
    uint64_t cum = 0;
    for (int b = 0; b < N_BUCKETS; b++) {
        cum += s->lat_buckets[b];
        appendf(out, len, cap, "shoal_http_request_duration_seconds_bucket{le=\"%g\"} %llu\n", BUCKETS[b],
                (unsigned long long)cum);
    }
    cum += s->lat_buckets[N_BUCKETS];
    appendf(out, len, cap, "shoal_http_request_duration_seconds_bucket{le=\"+Inf\"} %llu\n", (unsigned long long)cum);
    appendf(out, len, cap, "shoal_http_request_duration_seconds_sum %.6f\nshoal_http_request_duration_seconds_count %llu\n",
            s->lat_sum, (unsigned long long)s->lat_count);
    pthread_mutex_unlock(&s->lock);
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
    MHD_add_response_header(r, "Access-Control-Expose-Headers", "Location, Retry-After, WWW-Authenticate");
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
    MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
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

static enum MHD_Result serve_file(http_server *s, struct MHD_Connection *c, const char *url, unsigned *status)
{
    http_res res;
    memset(&res, 0, sizeof res);
    if (!safe_path(url)) {
        error_res(&res, 400, "EINVAL", "path", "not a plain path");
        *status = res.status;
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
        const char *cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
        if (cl && strtoull(cl, NULL, 10) > HTTP_MAX_BODY)
            p->too_large = 1;
        return MHD_YES;
    }
    if (*upload_size) {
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
    enum MHD_Result ok;
    snprintf(p->route, sizeof p->route, "static");
    if (p->too_large) {
        http_res res;
        memset(&res, 0, sizeof res);
        error_res(&res, 413, "ERANGE", "body", "the request body is larger than 4 MiB");
        status = 413;
        ok = send_res(s, c, &res);
    } else if (!strcmp(method, "OPTIONS") && cors_allowed(s, c)) {
        /* a preflight from the allowed origin: what it may send */
        struct MHD_Response *r = MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
        if (!r)
            return MHD_NO;
        add_cors(s, c, r);
        MHD_add_response_header(r, "Access-Control-Allow-Methods", "GET, HEAD, POST, PUT, DELETE");
        MHD_add_response_header(r, "Access-Control-Allow-Headers", "Authorization, Content-Type, If-Match");
        MHD_add_response_header(r, "Access-Control-Max-Age", "600");
        status = 204;
        ok = MHD_queue_response(c, 204, r);
        MHD_destroy_response(r);
    } else if (!strncmp(url, "/api/", 5) || !strcmp(url, "/api") || !strcmp(url, "/metrics") ||
               !strncmp(url, "/tiles/", 7)) {
        http_req rq = {method, url, p->body ? p->body : "", p->len,
                       MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE), c, ""};
        const union MHD_ConnectionInfo *ci = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
        if (ci && ci->client_addr && ci->client_addr->sa_family == AF_INET)
            inet_ntop(AF_INET, &((const struct sockaddr_in *)ci->client_addr)->sin_addr, rq.peer, sizeof rq.peer);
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
        ok = send_res(s, c, &res);
    } else if (strcmp(method, "GET") && strcmp(method, "HEAD")) {
        http_res res;
        memset(&res, 0, sizeof res);
        error_res(&res, 405, "EINVAL", "method", "static files are read with GET");
        snprintf(res.allow, sizeof res.allow, "GET, HEAD");
        status = 405;
        ok = send_res(s, c, &res);
    } else {
        ok = serve_file(s, c, url, &status);
    }
    record(s, p->route, status, now_s() - p->t0);
    return ok;
}

static void completed(void *cls, struct MHD_Connection *c, void **con_cls, enum MHD_RequestTerminationCode toe)
{
    (void)cls;
    (void)c;
    (void)toe;
    pending *p = *con_cls;
    if (p) {
        free(p->body);
        free(p);
        *con_cls = NULL;
    }
}

http_server *http_start(const char *iface, int port, int threads, const char *web_root, const char *cors_origin,
                        http_handler handler, void *ctx, shl_err *e)
{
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
    s->d = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_EPOLL | MHD_USE_ITC, (uint16_t)port, NULL, NULL,
                            handle, s, MHD_OPTION_THREAD_POOL_SIZE, (unsigned)(threads > 0 ? threads : 2),
                            MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)30, MHD_OPTION_CONNECTION_LIMIT, (unsigned)2000,
                            MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)1000, MHD_OPTION_CONNECTION_MEMORY_LIMIT,
                            (size_t)(64 * 1024), MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&sa,
                            MHD_OPTION_NOTIFY_COMPLETED, completed, s, MHD_OPTION_UNESCAPE_CALLBACK, unescape, s,
                            MHD_OPTION_END);
    if (!s->d) {
        pthread_mutex_destroy(&s->lock);
        free(s);
        shl_fail(e, SHL_ESTATE, "port", "cannot listen on %s:%d (in use?)", iface ? iface : "0.0.0.0", port);
        return NULL;
    }
    return s;
}

void http_stop(http_server *s)
{
    if (!s)
        return;
    MHD_stop_daemon(s->d);
    pthread_mutex_destroy(&s->lock);
    free(s);
}
