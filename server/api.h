/* SPDX-License-Identifier: MIT
 * api.h — shoald's REST API (issue 6): missions with revisions, plans and their
 * exports, runs and their control, events, telemetry and summaries, relayed telemetry,
 * vehicles, health, the OpenAPI description and the Prometheus metrics. JSON in and
 * out; every error is {"error": {"code", "message", "field"}} with the status that
 * fits: 400 malformed JSON or arguments, 404 unknown thing or route, 405 wrong method
 * (with Allow), 409 a state conflict (a revision that moved on, a run that is not
 * flying), 413 a body over 4 MiB, 415 not application/json, 422 a document that does
 * not validate (with "errors", every problem naming its field), 429 over the rate
 * limit (with Retry-After), 503 storage trouble. A failed request never changes
 * stored data.
 *
 * Access (auth.h): every route but /api/health and /api/config needs a token once the
 * store holds one — "Authorization: Bearer TOKEN", or ?access_token=TOKEN where a
 * header cannot be set (websocket handshakes, image and download links). 401 (with
 * WWW-Authenticate) when the token is missing, malformed, unknown or revoked; 403 when
 * a viewer asks for a write. GET /api/whoami says which role a token has. While the
 * store holds no live token and shoald listens on loopback only, every request is
 * served as role "open" (operator rights).
 *
 * Ownership: the api borrows everything it points to. */
#ifndef SHOAL_SERVER_API_H
#define SHOAL_SERVER_API_H

#include "auth.h"
#include "cache.h"
#include "../db/db.h"
#include "http.h"
#include "hub.h"
#include "rehearsals.h"
#include "listen.h"
#include "runs.h"
#include "tiles.h"

typedef struct api {
    db *d;
    rm *runs;
    rj *rehearsals;
    hub *h;
    http_server *http;
    char vehicle_dir[4096];
    int ws_port;
    char ws_url[256]; /* the websocket as the browser should open it ("": ws://host:ws_port/) */
    double started;   /* monotonic seconds at start */
    double started_unix; /* the same moment in Unix seconds (process_start_time_seconds) */
    tile_set *tiles;  /* a chart for /tiles, or NULL */
    auth_limiter *limiter; /* requests per second per client, or NULL for none */
    double rate_limit;     /* the limiter's rate, for its message */
    int open_ok;      /* listening on loopback only: a store without tokens serves without them */
    int ws_per_token; /* websocket watchers one token may hold (told to the UI in /api/config) */
    cache *answers;   /* rendered mission and plan GETs (cache.h), or NULL for none */
    lsn *listen;      /* the vehicle listeners (listen.h): MAVLink uploads go through it; NULL: none */
} api;

/** Who presents token (NULL: no token): AUTH_OPERATOR or AUTH_VIEWER with *who filled
 *  (who may be NULL), AUTH_OPEN while the store holds no live token and open_ok, else
 *  AUTH_NONE with e saying why (field "token"; field "db" when the store failed). */
auth_role api_authenticate(api *a, const char *token, db_token *who, shl_err *e);

/** The http_handler for /api/… and /metrics; ctx is an api. */
void api_handle(void *ctx, const http_req *req, http_res *res);

#endif
