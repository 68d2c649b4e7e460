/* SPDX-License-Identifier: MIT
 * api.h — shoald's REST API (issue 6): missions with revisions, plans and their
 * exports, runs and their control, events, telemetry and summaries, relayed telemetry,
 * vehicles, health, the OpenAPI description and the Prometheus metrics. JSON in and
 * out; every error is {"error": {"code", "message", "field"}} with the status that
 * fits: 400 malformed JSON or arguments, 404 unknown thing or route, 405 wrong method
 * (with Allow), 409 a state conflict (a revision that moved on, a run that is not
 * flying), 413 a body over 4 MiB, 415 not application/json, 422 a document that does
 * not validate (with "errors", every problem naming its field), 503 storage trouble.
 * A failed request never changes stored data.
 *
 * Ownership: the api borrows everything it points to. */
#ifndef SHOAL_SERVER_API_H
#define SHOAL_SERVER_API_H

#include "db.h"
#include "http.h"
#include "hub.h"
#include "runs.h"
#include "tiles.h"

typedef struct api {
    db *d;
    rm *runs;
    hub *h;
    http_server *http;
    char vehicle_dir[4096];
    int ws_port;
    char ws_url[256]; /* the websocket as the browser should open it ("": ws://host:ws_port/) */
    double started;   /* monotonic seconds at start */
    tile_set *tiles;  /* a chart for /tiles, or NULL */
} api;

/** The http_handler for /api/… and /metrics; ctx is an api. */
void api_handle(void *ctx, const http_req *req, http_res *res);

#endif
