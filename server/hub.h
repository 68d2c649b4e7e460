/* SPDX-License-Identifier: MIT
 * hub.h — the telemetry websocket (libwebsockets on its own port and its own service
 * thread; SERVER-NOTES §1): watchers subscribe to a run or a relay and get its frames,
 * events, status and summary as JSON text messages.
 *
 * Protocol (documented in the README and the OpenAPI description): the server sends
 * {"type":"hello","server":"shoald","version":…} on connect; a client sends
 * {"type":"subscribe","run":ID} or {"type":"subscribe","relay":"NAME"} (one topic at a
 * time; subscribing again switches) and {"type":"unsubscribe"}; the server answers
 * {"type":"subscribed",…} or {"type":"error","message":…}, then forwards every message
 * published on the topic: type "frame", "event", "status" or "summary". The latest
 * "status" of a topic is sent at once on subscribing, so a late watcher knows where
 * the run stands.
 *
 * Back-pressure: each client has a bounded queue (HUB_CLIENT_QUEUE messages); when a
 * client does not keep up, its oldest queued frames are dropped to make room (counted
 * per client and in the totals) — the newest always get through, and neither the run
 * nor the other clients wait. Events, status and summaries are never dropped for a
 * frame: when the queue is full of them the oldest of any kind goes.
 *
 * Access: the handshake carries a token as "Authorization: Bearer TOKEN" or as the
 * query ?access_token=TOKEN (browsers cannot set headers on a websocket); hub_start's
 * auth callback says whether it may connect and as which key (a token's id; 0 for no
 * token), and at most per_key watchers share a token (HUB_MAX_CLIENTS in all). A refused
 * handshake is closed before the upgrade. Every half second the keys of the connected
 * watchers are judged again (hub_alive_fn): a watcher whose token was revoked (or who
 * came in without one while the store held none, once it holds one) is closed with
 * 1008 "token revoked".
 *
 * Plain HTTP on this port: GET / without an upgrade is answered 426 Upgrade Required
 * (with Upgrade: websocket), any other path 404 — a handshake to another path too —
 * each with the API's JSON error shape.
 *
 * Threads: hub_publish may be called from any thread (it copies the message into an
 * inbox and wakes the service thread with lws_cancel_service, the only lws call other
 * threads make); everything else lws happens on the service thread.
 *
 * Ownership: hub_start allocates; hub_stop stops the thread and frees everything. */
#ifndef SHOAL_SERVER_HUB_H
#define SHOAL_SERVER_HUB_H

#include <stddef.h>
#include <stdint.h>

#include "../engine/shl.h"

#define HUB_CLIENT_QUEUE 256   /* messages waiting per client */
#define HUB_INBOX 8192         /* messages published and not yet fanned out */
#define HUB_MAX_MESSAGE 65536  /* bytes of one outgoing message */
#define HUB_MAX_INBOUND 4096   /* bytes of one client message */
#define HUB_MAX_CLIENTS 4096
#define HUB_TOPIC 48

typedef struct hub hub;

typedef struct hub_stats {
    long clients;
    uint64_t published, sent, dropped, inbox_dropped;
    uint64_t refused; /* handshakes refused: no or a bad token, or over the key's limit */
    uint64_t revoked; /* watchers closed because their token was revoked */
} hub_stats;

/** Whether a handshake presenting token (NULL: none) may connect: 1 with *key set (the
 *  token's id, 0 for none), else 0. Called on the service thread. */
typedef int (*hub_auth_fn)(void *ctx, const char *token, int64_t *key);

/** Which of the n keys (as hub_auth_fn gave them) may stay connected: alive[i] = 1 or
 *  0. Called on the service thread, twice a second while watchers are connected. */
typedef void (*hub_alive_fn)(void *ctx, const int64_t *keys, int n, unsigned char *alive);

/** Listens on iface:port ("127.0.0.1", or NULL for every interface; port 0 picks a
 *  free one, see hub_port) and starts the service thread. auth NULL: anyone connects;
 *  per_key ≤ 0: no limit but HUB_MAX_CLIENTS. NULL with e set. */
hub *hub_start(const char *iface, int port, hub_auth_fn auth, hub_alive_fn alive, void *auth_ctx, int per_key,
               shl_err *e);
int hub_port(const hub *h);

/** Queues a JSON text message for every watcher of topic ("run:12", "relay:boat") —
 *  a copy is taken. kind_frame: the message is a frame (may be dropped for a slow
 *  client); status messages also become the topic's latest status. */
void hub_publish(hub *h, const char *topic, const char *json, size_t len, int kind_frame, int is_status);

void hub_get_stats(hub *h, hub_stats *out);
void hub_stop(hub *h);

#endif
