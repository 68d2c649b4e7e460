/* SPDX-License-Identifier: MIT
 * apidoc.h — the REST API's routes as one table (what api.c routes by, answers 405
 * from and checks access with) and the OpenAPI 3.1 description made from it (GET
 * /api/openapi.json, issue 18): every path and query parameter with its type and
 * range, the request body, the answer of each status with its schema, and the security
 * (a bearer token, or ?access_token= where no header can be set). The suite lints the
 * document with @redocly/cli.
 *
 * Ownership: apidoc_openapi returns a new reference the caller json_decref's. */
#ifndef SHOAL_SERVER_APIDOC_H
#define SHOAL_SERVER_APIDOC_H

#include <jansson.h>
#include <stddef.h>

/* need: who may call a route — 'P' anyone (no token), 'V' a viewer, 0 by the method:
 * reads (GET, HEAD) a viewer, everything else an operator.
 *
 * query: the query parameters, "name:T[:lo:hi]" separated by ';' — T i (integer), n
 * (number), s (string), e (lo is the values, '|' between them), b (0 or 1).
 * body: the request body — a schema of the document's components, "csv" (text/csv),
 * "relay" (frames as JSON, or NMEA as text/plain), NULL for none.
 * ok: the status of success; answer: its body — a schema of the components, "text"
 * (Prometheus text), "tile" (an image), "export" (geojson, kml, csv or a QGC plan).
 * errors: the statuses of failure the route may answer besides 401 and 403 (access),
 * 429 (rate) and 503 (storage), each with the Error schema (422 with Invalid when
 * body is a document). */
typedef struct api_route {
    const char *method, *path, *summary;
    char need;
    const char *query, *body;
    unsigned ok;
    const char *answer, *errors;
} api_route;

/** The OpenAPI 3.1 document of routes[0..n). */
json_t *apidoc_openapi(const api_route *routes, size_t n);

#endif
