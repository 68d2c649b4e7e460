/* SPDX-License-Identifier: MIT
 * hub.c — the telemetry websocket (see hub.h). Producers hand messages to an inbox
 * under a mutex and wake the service thread; the service thread alone owns the
 * clients, their queues and the messages' reference counts, so no other lock is
 * needed. A message is shared by every queue it sits in and freed when the last
 * client has written (or dropped) it. */
#include "hub.h"

#include <jansson.h>
#include <libwebsockets.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

#include "auth.h"
#include "relay.h"

#define STATUS_CACHE 512 /* topics whose latest status is kept */

typedef struct hmsg {
    int refs;
    int frame;
    size_t len;
    char topic[HUB_TOPIC];
    unsigned char buf[]; /* LWS_PRE of headroom, then the text */
} hmsg;

typedef struct client {
    int64_t key; /* whose token: hub_auth_fn's key */
    struct lws *wsi;
    struct client *next;
    char topic[HUB_TOPIC];
    hmsg *q[HUB_CLIENT_QUEUE];
    int head, n;
    uint64_t dropped;
    int revoked;   /* closed at its next WRITEABLE: the token went */
    size_t rx_len;
    char rx[HUB_MAX_INBOUND + 1];
} client;

struct hub {
    struct lws_context *ctx;
    pthread_t thread;
    int started;
    pthread_mutex_t lock; /* inbox, stop flag and stats */
    hmsg *inbox[HUB_INBOX];
    int n_inbox;
    int stop;
    hub_stats stats;
    /* service thread only */
    client *clients;
    long n_clients;
    struct {
        char topic[HUB_TOPIC];
        hmsg *m;
    } status[STATUS_CACHE];
    int n_status;
    int port;
    lws_retry_bo_t retry;
    hub_auth_fn auth;
    hub_alive_fn alive;
    void *auth_ctx;
    int per_key;
    lws_sorted_usec_list_t recheck; /* the half-second judging of the watchers' keys */
};

#define RECHECK_US (500 * LWS_US_PER_MS)
#define RECHECK_KEYS 256 /* distinct keys judged at once; more wait for the next round */

static hmsg *msg_new(const char *topic, const char *json, size_t len, int frame)
{
    if (len > HUB_MAX_MESSAGE)
        return NULL;
    hmsg *m = malloc(sizeof *m + LWS_PRE + len + 1);
    if (!m)
        return NULL;
    m->refs = 1;
    m->frame = frame;
    m->len = len;
    snprintf(m->topic, sizeof m->topic, "%s", topic ? topic : "");
    memcpy(m->buf + LWS_PRE, json, len);
    m->buf[LWS_PRE + len] = '\0';
    return m;
}

static void msg_unref(hmsg *m)
{
    if (m && --m->refs == 0)
        free(m);
}

/* Appends to a client's queue, making room by dropping its oldest frame (or, when it
 * holds no frame, its oldest message). */
static void enqueue(hub *h, client *c, hmsg *m)
{
    if (c->n == HUB_CLIENT_QUEUE) {
        int victim = 0;
        for (int i = 0; i < c->n; i++)
            if (c->q[(c->head + i) % HUB_CLIENT_QUEUE]->frame) {
                victim = i;
                break;
            }
        msg_unref(c->q[(c->head + victim) % HUB_CLIENT_QUEUE]);
        for (int i = victim; i > 0; i--)
            c->q[(c->head + i) % HUB_CLIENT_QUEUE] = c->q[(c->head + i - 1) % HUB_CLIENT_QUEUE];
        c->head = (c->head + 1) % HUB_CLIENT_QUEUE;
        c->n--;
        c->dropped++;
        pthread_mutex_lock(&h->lock);
        h->stats.dropped++;
        pthread_mutex_unlock(&h->lock);
    }
    m->refs++;
    c->q[(c->head + c->n) % HUB_CLIENT_QUEUE] = m;
    c->n++;
    lws_callback_on_writable(c->wsi);
}

/* A message for one client only (hello, replies). */
static void reply(hub *h, client *c, json_t *j)
{
    char *t = json_dumps(j, JSON_COMPACT);
    json_decref(j);
    if (!t)
        return;
    hmsg *m = msg_new("", t, strlen(t), 0);
    free(t);
    if (m) {
        enqueue(h, c, m);
        msg_unref(m);
    }
}

static void remember_status(hub *h, hmsg *m)
{
    int i = 0;
    while (i < h->n_status && strcmp(h->status[i].topic, m->topic))
        i++;
    if (i == h->n_status) {
        if (h->n_status == STATUS_CACHE) {
            /* forget the oldest topic */
            msg_unref(h->status[0].m);
            memmove(&h->status[0], &h->status[1], sizeof h->status[0] * (STATUS_CACHE - 1));
            i = STATUS_CACHE - 1;
        } else {
            h->n_status++;
        }
        snprintf(h->status[i].topic, sizeof h->status[i].topic, "%s", m->topic);
    } else {
        msg_unref(h->status[i].m);
    }
    m->refs++;
    h->status[i].m = m;
}

static void fan_out(hub *h)
{
    hmsg *batch[HUB_INBOX];
    pthread_mutex_lock(&h->lock);
    int n = h->n_inbox;
    memcpy(batch, h->inbox, sizeof batch[0] * (size_t)n);
    h->n_inbox = 0;
    pthread_mutex_unlock(&h->lock);
    for (int i = 0; i < n; i++) {
        hmsg *m = batch[i];
        if (m->frame < 0) { /* a status: remembered too */
            m->frame = 0;
            remember_status(h, m);
        }
        for (client *c = h->clients; c; c = c->next)
            if (c->topic[0] && !strcmp(c->topic, m->topic))
                enqueue(h, c, m);
        msg_unref(m);
    }
}

static void on_message(hub *h, client *c)
{
    c->rx[c->rx_len] = '\0';
    json_error_t je;
    json_t *j = json_loadb(c->rx, c->rx_len, JSON_REJECT_DUPLICATES, &je);
    const char *type = j ? json_string_value(json_object_get(j, "type")) : NULL;
    char err[160] = "";
    if (!type) {
        snprintf(err, sizeof err, "expected a JSON object with a \"type\"");
    } else if (!strcmp(type, "unsubscribe")) {
        c->topic[0] = '\0';
        reply(h, c, json_pack("{s:s}", "type", "unsubscribed"));
    } else if (!strcmp(type, "subscribe")) {
        json_t *run = json_object_get(j, "run"), *relay = json_object_get(j, "relay"),
               *reh = json_object_get(j, "rehearsal");
        if (json_is_integer(reh) && !run && !relay && json_integer_value(reh) > 0) {
            snprintf(c->topic, sizeof c->topic, "rehearsal:%lld", (long long)json_integer_value(reh));
            reply(h, c, json_pack("{s:s,s:I}", "type", "subscribed", "rehearsal", json_integer_value(reh)));
        } else if (json_is_integer(run) && !relay && !reh && json_integer_value(run) > 0) {
            snprintf(c->topic, sizeof c->topic, "run:%lld", (long long)json_integer_value(run));
            reply(h, c, json_pack("{s:s,s:I}", "type", "subscribed", "run", json_integer_value(run)));
        } else if (json_is_string(relay) && !run && !reh && rly_valid_name(json_string_value(relay), RLY_RELAY_NAME_MAX)) {
            snprintf(c->topic, sizeof c->topic, "relay:%s", json_string_value(relay));
            reply(h, c, json_pack("{s:s,s:s}", "type", "subscribed", "relay", json_string_value(relay)));
        } else {
            snprintf(err, sizeof err, "subscribe needs one of \"run\" or \"rehearsal\": a positive id, or \"relay\": a name of letters, digits, '-', '_', '.'");
        }
        for (int i = 0; !err[0] && i < h->n_status; i++)
            if (!strcmp(h->status[i].topic, c->topic))
                enqueue(h, c, h->status[i].m);
    } else {
        snprintf(err, sizeof err, "unknown type \"%.40s\" (subscribe, unsubscribe)", type);
    }
    if (err[0])
        reply(h, c, json_pack("{s:s,s:s}", "type", "error", "message", err));
    json_decref(j);
    c->rx_len = 0;
}

static void unlink_client(hub *h, client *c)
{
    for (client **p = &h->clients; *p; p = &(*p)->next)
        if (*p == c) {
            *p = c->next;
            h->n_clients--;
            pthread_mutex_lock(&h->lock);
            h->stats.clients = h->n_clients;
            pthread_mutex_unlock(&h->lock);
            break;
        }
    while (c->n > 0) {
        msg_unref(c->q[c->head]);
        c->head = (c->head + 1) % HUB_CLIENT_QUEUE;
        c->n--;
    }
}

/* The handshake's token (header, else query) through the auth callback, and the key's
 * share of watchers: 1 to let it in, with c->key set. */
static int admit(hub *h, struct lws *wsi, client *c)
{
    int64_t key = 0;
    if (h->auth) {
        char buf[256];
        const char *token = NULL;
        if (lws_hdr_copy(wsi, buf, sizeof buf, WSI_TOKEN_HTTP_AUTHORIZATION) > 0)
            token = auth_bearer(buf);
        char arg[128];
        if (!token)
            token = lws_get_urlarg_by_name(wsi, "access_token=", arg, sizeof arg);
        if (!h->auth(h->auth_ctx, token, &key))
            return 0;
    }
    if (h->per_key > 0 && key != 0) {
        int n = 0;
        for (const client *o = h->clients; o; o = o->next)
            n += o->key == key;
        if (n >= h->per_key)
            return 0;
    }
    c->key = key;
    return 1;
}

/* The watchers' keys judged again (hub_alive_fn); those no longer alive are marked and
 * woken, to be closed in their WRITEABLE (lws closes a connection only from its own
 * callback). Reschedules itself. */
static void recheck(lws_sorted_usec_list_t *sul)
{
    hub *h = lws_container_of(sul, hub, recheck);
    if (h->alive && h->clients) {
        int64_t keys[RECHECK_KEYS];
        unsigned char alive[RECHECK_KEYS];
        int n = 0;
        for (const client *c = h->clients; c; c = c->next) {
            int i = 0;
            while (i < n && keys[i] != c->key)
                i++;
            if (i == n && n < RECHECK_KEYS)
                keys[n++] = c->key;
        }
        memset(alive, 1, sizeof alive);
        h->alive(h->auth_ctx, keys, n, alive);
        for (client *c = h->clients; c; c = c->next)
            for (int i = 0; i < n; i++)
                if (keys[i] == c->key && !alive[i] && !c->revoked) {
                    c->revoked = 1;
                    lws_callback_on_writable(c->wsi);
                }
    }
    lws_sul_schedule(h->ctx, 0, &h->recheck, recheck, RECHECK_US);
}

/* A plain HTTP answer on the websocket port: status, the API's JSON error, and an
 * Upgrade header for 426. -1: close the connection after it. */
static int http_answer(struct lws *wsi, unsigned status, const char *code, const char *field, const char *msg)
{
    unsigned char buf[LWS_PRE + 1024];
    unsigned char *start = buf + LWS_PRE, *p = start, *end = buf + sizeof buf;
    char body[384];
    int n = snprintf(body, sizeof body, "{\"error\":{\"code\":\"%s\",\"message\":\"%s\",\"field\":\"%s\"}}", code, msg, field);
    if (lws_add_http_common_headers(wsi, status, "application/json", (lws_filepos_t)n, &p, end))
        return -1;
    if (status == 426 &&
        lws_add_http_header_by_name(wsi, (const unsigned char *)"upgrade:", (const unsigned char *)"websocket", 9, &p, end))
        return -1;
    if (lws_add_http_header_by_token(wsi, WSI_TOKEN_CONNECTION, (const unsigned char *)"close", 5, &p, end))
        return -1;
    if (lws_finalize_write_http_header(wsi, start, &p, end))
        return -1;
    memcpy(start, body, (size_t)n);
    lws_write(wsi, start, (size_t)n, LWS_WRITE_HTTP_FINAL);
    return -1;
}

/* The handshake's path: "/" (with any query) is the one this port serves. */
static int path_ok(struct lws *wsi)
{
    char uri[256];
    if (lws_hdr_copy(wsi, uri, sizeof uri, WSI_TOKEN_GET_URI) <= 0)
        return 0;
    return !strcmp(uri, "/");
}

static int callback(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in, size_t len)
{
    struct lws_context *ctx = lws_get_context(wsi);
    hub *h = ctx ? lws_context_user(ctx) : NULL;
    client *c = user;
    if (!h)
        return 0;
    switch (reason) {
    case LWS_CALLBACK_HTTP:
        /* not an upgrade: say what this port is for */
        if (in && !strcmp(in, "/"))
            return http_answer(wsi, 426, "EINVAL", "Upgrade",
                               "this port speaks websockets only: open ws://HOST:PORT/ (GET /api/config says where)");
        return http_answer(wsi, 404, "ENOTFOUND", "path", "no such path: the telemetry websocket is at /");
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION:
        if (!path_ok(wsi)) {
            pthread_mutex_lock(&h->lock);
            h->stats.refused++;
            pthread_mutex_unlock(&h->lock);
            http_answer(wsi, 404, "ENOTFOUND", "path", "no such path: the telemetry websocket is at /");
            return 1;
        }
        if (!admit(h, wsi, c)) {
            pthread_mutex_lock(&h->lock);
            h->stats.refused++;
            pthread_mutex_unlock(&h->lock);
            return 1;
        }
        break;
    case LWS_CALLBACK_ESTABLISHED: {
        if (h->n_clients >= HUB_MAX_CLIENTS)
            return -1;
        int64_t key = c->key;
        memset(c, 0, sizeof *c);
        c->key = key;
        c->wsi = wsi;
        c->next = h->clients;
        h->clients = c;
        h->n_clients++;
        pthread_mutex_lock(&h->lock);
        h->stats.clients = h->n_clients;
        pthread_mutex_unlock(&h->lock);
        {
            /* bound what the kernel holds for a watcher: beyond it the watcher's own
             * queue fills and its oldest frames go, instead of megabytes of stale ones
             * waiting in a socket */
            int sndbuf = 64 * 1024;
            setsockopt(lws_get_socket_fd(wsi), SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
        }
        reply(h, c, json_pack("{s:s,s:s,s:i}", "type", "hello", "server", "shoald", "version", 1));
        break;
    }
    case LWS_CALLBACK_CLOSED:
        unlink_client(h, c);
        break;
    case LWS_CALLBACK_RECEIVE:
        if (c->rx_len + len > HUB_MAX_INBOUND) {
            lws_close_reason(wsi, LWS_CLOSE_STATUS_MESSAGE_TOO_LARGE, (unsigned char *)"message too large", 17);
            return -1;
        }
        memcpy(c->rx + c->rx_len, in, len);
        c->rx_len += len;
        if (lws_is_final_fragment(wsi) && !lws_remaining_packet_payload(wsi))
            on_message(h, c);
        break;
    case LWS_CALLBACK_SERVER_WRITEABLE: {
        if (c->revoked) {
            pthread_mutex_lock(&h->lock);
            h->stats.revoked++;
            pthread_mutex_unlock(&h->lock);
            lws_close_reason(wsi, LWS_CLOSE_STATUS_POLICY_VIOLATION, (unsigned char *)"token revoked", 13);
            return -1;
        }
        if (c->n == 0)
            break;
        hmsg *m = c->q[c->head];
        int w = lws_write(wsi, m->buf + LWS_PRE, m->len, LWS_WRITE_TEXT);
        c->head = (c->head + 1) % HUB_CLIENT_QUEUE;
        c->n--;
        msg_unref(m);
        if (w < (int)0)
            return -1;
        pthread_mutex_lock(&h->lock);
        h->stats.sent++;
        pthread_mutex_unlock(&h->lock);
        if (c->n > 0)
            lws_callback_on_writable(wsi);
        break;
    }
    case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
        fan_out(h);
        break;
    default:
        break;
    }
    return 0;
}

static const struct lws_protocols protocols[] = {
    {"shoal-telemetry", callback, sizeof(client), HUB_MAX_INBOUND, 0, NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0}};

static void *service(void *arg)
{
    hub *h = arg;
    for (;;) {
        pthread_mutex_lock(&h->lock);
        int stop = h->stop;
        pthread_mutex_unlock(&h->lock);
        if (stop)
            break;
        if (lws_service(h->ctx, 0) < 0)
            break;
    }
    return NULL;
}

hub *hub_start(const char *iface, int port, hub_auth_fn auth, hub_alive_fn alive, void *auth_ctx, int per_key,
               shl_err *e)
{
    if (port < 0 || port > 65535) {
        shl_fail(e, SHL_EINVAL, "ws_port", "must be in 0..65535, got %d", port);
        return NULL;
    }
    hub *h = calloc(1, sizeof *h);
    if (!h) {
        shl_fail(e, SHL_ENOMEM, "ws", "out of memory");
        return NULL;
    }
    pthread_mutex_init(&h->lock, NULL);
    h->auth = auth;
    h->alive = alive;
    h->auth_ctx = auth_ctx;
    h->per_key = per_key;
    lws_set_log_level(LLL_ERR, NULL);
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    info.port = port;
    info.iface = iface;
    info.protocols = protocols;
    info.user = h;
    info.options = LWS_SERVER_OPTION_VALIDATE_UTF8;
    /* an IPv4 address to bind (shoald binds IPv4 only): with IPv6 on, lws 4.1 took
     * "127.0.0.1" for an interface name it did not find and listened on every address */
    if (iface)
        info.options |= LWS_SERVER_OPTION_DISABLE_IPV6;
    info.fd_limit_per_thread = HUB_MAX_CLIENTS + 64; /* not ulimit -n: lws sizes a table by it */
    h->retry.secs_since_valid_ping = 20;
    h->retry.secs_since_valid_hangup = 60;
    info.retry_and_idle_policy = &h->retry;
    h->ctx = lws_create_context(&info);
    if (!h->ctx) {
        pthread_mutex_destroy(&h->lock);
        free(h);
        shl_fail(e, SHL_ESTATE, "ws_port", "cannot listen for websockets on %s:%d (in use?)", iface ? iface : "*", port);
        return NULL;
    }
    struct lws_vhost *vh = lws_get_vhost_by_name(h->ctx, "default");
    h->port = vh ? lws_get_vhost_listen_port(vh) : port;
    /* scheduled here, before the service thread exists to race it */
    lws_sul_schedule(h->ctx, 0, &h->recheck, recheck, RECHECK_US);
    if (pthread_create(&h->thread, NULL, service, h) != 0) {
        lws_context_destroy(h->ctx);
        pthread_mutex_destroy(&h->lock);
        free(h);
        shl_fail(e, SHL_ENOMEM, "ws", "cannot start the websocket thread");
        return NULL;
    }
    h->started = 1;
    return h;
}

int hub_port(const hub *h) { return h->port; }

void hub_publish(hub *h, const char *topic, const char *json, size_t len, int kind_frame, int is_status)
{
    hmsg *m = msg_new(topic, json, len, is_status ? -1 : kind_frame ? 1 : 0);
    pthread_mutex_lock(&h->lock);
    h->stats.published++;
    if (!m || h->n_inbox == HUB_INBOX) {
        h->stats.inbox_dropped++;
        pthread_mutex_unlock(&h->lock);
        free(m);
        return;
    }
    h->inbox[h->n_inbox++] = m;
    pthread_mutex_unlock(&h->lock);
    lws_cancel_service(h->ctx);
}

void hub_get_stats(hub *h, hub_stats *out)
{
    pthread_mutex_lock(&h->lock);
    *out = h->stats;
    pthread_mutex_unlock(&h->lock);
}

void hub_stop(hub *h)
{
    if (!h)
        return;
    pthread_mutex_lock(&h->lock);
    h->stop = 1;
    pthread_mutex_unlock(&h->lock);
    lws_cancel_service(h->ctx);
    if (h->started)
        pthread_join(h->thread, NULL);
    lws_sul_cancel(&h->recheck);
    lws_context_destroy(h->ctx); /* closes the clients: CLOSED unlinks them */
    for (int i = 0; i < h->n_inbox; i++)
        free(h->inbox[i]);
    for (int i = 0; i < h->n_status; i++)
        msg_unref(h->status[i].m);
    pthread_mutex_destroy(&h->lock);
    free(h);
}
