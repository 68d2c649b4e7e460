/* SPDX-License-Identifier: MIT
 * http.h — shoald's HTTP side on libmicrohttpd (SERVER-NOTES §1.2): an internal
 * polling thread pool with epoll, connection and per-IP limits and a timeout; request
 * bodies collected up to HTTP_MAX_BODY (413 beyond, checked on Content-Length before
 * reading and again while reading, so chunked uploads are capped too); /api/… and
 * /metrics handed to the API (api.h), everything else served from the web root.
 *
 * Static files: the path is already percent-decoded by MHD; a path with a NUL, a
 * backslash, or a "." / ".." segment is refused (400), the file is opened with
 * O_NOFOLLOW below a realpath-checked root (no symlink escapes), directories are not
 * listed (their index.html is served, or 404), and responses carry a content type by
 * extension, nosniff, a CSP, and caching (no-cache for HTML, an hour for assets).
 *
 * The client: the socket's peer address (IPv4, or IPv6 when the peer is one), unless
 * that peer is a trusted proxy (http_config.trusted_proxies, CIDR blocks of IPv4 and
 * IPv6); then X-Forwarded-For names it — the rightmost hop that is not itself a trusted
 * proxy, since every hop to the left of the first trusted one could be forged by the
 * client — or, without that header, X-Real-IP. From any other peer both headers are
 * ignored: anyone can send them.
 *
 * Early refusals (issue 18): a Content-Length over HTTP_MAX_BODY is answered 413 on the
 * handler's first call, before a byte of the body is read — so `Expect: 100-continue`
 * gets the 413 and never a `100 Continue`. MHD's connection timeout is an idle one
 * (every byte resets it), so a watchdog thread closes (shutdown(2); MHD then cleans up)
 * a connection whose request head is not complete head_timeout_s after it began, and
 * one whose body arrives slower than min_body_rate; an address holds at most
 * per_ip_connections at once (refused at accept). The counts are in the metrics.
 *
 * Access log: one line per request, written whole with one write(2) —
 *   2026-01-31T12:00:00.123Z CLIENT TOKEN METHOD ROUTE STATUS BYTES MICROSECONDS
 * CLIENT as above, TOKEN the token's name (http_res.who; "-" without one: never the
 * token itself), ROUTE the route template ("/api/missions/{id}", "static" for the web
 * root's files, the status for requests no route took), BYTES the body's length.
 * http_access_log_reopen opens the file again (shoald does on SIGHUP, after logrotate
 * has moved it).
 *
 * Ownership: http_start allocates; http_stop stops the daemon and frees. */
#ifndef SHOAL_SERVER_HTTP_H
#define SHOAL_SERVER_HTTP_H

#include <stddef.h>
#include <stdint.h>

#include "../engine/shl.h"

#define HTTP_MAX_BODY (4u << 20) /* documented request body limit: 4 MiB */

typedef struct http_req {
    const char *method;
    const char *path;        /* decoded, without the query */
    const char *body;        /* NUL-terminated copy, len bytes */
    size_t len;
    const char *content_type; /* NULL when absent */
    void *conn;              /* for http_query / http_header */
    char peer[48];           /* the client's address ("127.0.0.1", "2001:db8::1"): see above */
} http_req;

typedef struct http_res {
    unsigned status;
    char *body;              /* malloc'd; the server frees it */
    size_t len;
    const char *content_type;
    char location[128];      /* a Location header when not empty */
    char allow[64];          /* an Allow header when not empty (405) */
    char route[64];          /* the route template, for the metrics ("GET /api/missions/{id}") */
    char www_authenticate[96]; /* a WWW-Authenticate header when not empty (401) */
    char etag[48];           /* an ETag header when not empty (then Cache-Control: no-cache, not no-store) */
    char who[100];           /* the token's name for the access log ("": none); never the token */
    int retry_after;         /* a Retry-After header in seconds when > 0 (429) */
} http_res;

/** The request's query argument `key` (decoded), or NULL. */
const char *http_query(const http_req *r, const char *key);
/** A request header, or NULL. */
const char *http_header(const http_req *r, const char *name);

typedef void (*http_handler)(void *ctx, const http_req *req, http_res *res);

/** Request counts and latencies by route and status for /metrics. */
typedef struct http_metrics http_metrics;

typedef struct http_server http_server;

#define HTTP_MAX_PROXIES 32 /* CIDR blocks in trusted_proxies */

typedef struct http_config {
    const char *iface;           /* an IPv4 address to listen on; NULL: every interface */
    int port, threads;           /* threads: the pool (≤ 0: 2) */
    const char *web_root;
    const char *cors_origin;     /* see http_start */
    const char *trusted_proxies; /* "CIDR[,…]" ("127.0.0.1/32,::1/128"); NULL or "": none */
    unsigned head_timeout_s;     /* the whole request head, from the connection (or the last answer); 0: 10 */
    unsigned min_body_rate;      /* bytes a second a body must average once head_timeout_s has gone by; 0: 1024 */
    unsigned per_ip_connections; /* connections one address may hold (trusted proxies: any); 0: 64 */
    const char *access_log;      /* a file the access log is appended to; NULL: see access_log_stderr */
    int access_log_stderr;       /* without a file: 1 logs to stderr, 0 not at all */
} http_config;

/** Serves on cfg->iface:port with cfg->threads pool threads;
 *  requests under /api/, /tiles/ and /metrics go to handler(ctx, …), the rest to the
 *  files of web_root. cors_origin: NULL or "" for no cross-origin access (the default:
 *  browsers then refuse other origins' scripts the answers), "*" for any origin, or one
 *  origin ("https://ops.example.org") whose requests get Access-Control-Allow-Origin
 *  and whose preflight OPTIONS requests are answered 204 here, before any token check
 *  (browsers send none on a preflight). NULL with e set (a bad CIDR names it). */
http_server *http_start(const http_config *cfg, http_handler handler, void *ctx, shl_err *e);

/** Connections the watchdog closed: heads too slow, bodies too slow; and connections
 *  refused at accept for their address's cap. */
typedef struct http_guard_stats {
    uint64_t head_timeouts, slow_bodies, per_ip_refused;
    long open; /* connections open now */
} http_guard_stats;
void http_guard_stats_get(http_server *s, http_guard_stats *out);

/** Prometheus text for the request metrics (appended to out, a malloc'd growing
 *  buffer of *len bytes). */
void http_metrics_text(http_server *s, char **out, size_t *len, size_t *cap);

/** Opens the access log file again (a rotated one is let go). 0, or -1 with errno when
 *  it cannot be opened (the old one is kept). */
int http_access_log_reopen(http_server *s);

void http_stop(http_server *s);

#endif
