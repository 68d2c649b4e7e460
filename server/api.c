/* SPDX-License-Identifier: MIT
 * api.c — the REST API's routes and handlers (see api.h). Handlers validate first and
 * write last, so a request that fails leaves the store as it was; planning and plan
 * exports rebuild the plan from its mission (the planner is deterministic) rather
 * than keep multi-megabyte plan structs. */
#define _GNU_SOURCE
#include "api.h"

#include <dirent.h>
#include <errno.h>
#include <libwebsockets.h>
#include <math.h>
#include <microhttpd.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <unistd.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../engine/mission.h"
#include "../engine/plan.h"
#include "../engine/export.h"
#include "../engine/rehearse.h"
#include "../engine/gaps.h"
#include "../engine/runexp.h"
#include "../engine/import.h"
#include "../engine/idfit.h"
#include "apidoc.h"
#include "listen.h"
#include "relay.h"
#include "../engine/report.h"
#include "../runtime/vdir.h"

#define MAX_SEGMENTS 8
#define MAX_JSON_DEPTH 64
/* values in one body: 32 areas and 32 exclusions of PLY_MAX_POINTS vertices are ~131 000
 * numbers; jansson spends ~50 bytes a value, so this caps a body's tree near 20 MB */
#define MAX_JSON_VALUES 400000
#define R2D (180.0 / M_PI)

/* ---- replies ------------------------------------------------------------------------ */

static void reply_json(http_res *res, unsigned status, json_t *j)
{
    res->status = status;
    res->content_type = "application/json";
    res->body = j ? json_dumps(j, JSON_COMPACT | JSON_REAL_PRECISION(12)) : NULL;
    res->len = res->body ? strlen(res->body) : 0;
    json_decref(j);
    if (!res->body && status != 204) {
        res->status = 500;
        res->body = strdup("{\"error\":{\"code\":\"ENOMEM\",\"message\":\"out of memory\",\"field\":\"\"}}");
        res->len = res->body ? strlen(res->body) : 0;
    }
}

/* A stored JSON text as the body, as it is. */
static void reply_text(http_res *res, unsigned status, char *text, const char *type)
{
    res->status = status;
    res->content_type = type;
    res->body = text;
    res->len = text ? strlen(text) : 0;
}

static void reply_error(http_res *res, unsigned status, const char *code, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

static void reply_error(http_res *res, unsigned status, const char *code, const char *field, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    reply_json(res, status, json_pack("{s:{s:s,s:s,s:s}}", "error", "code", code, "message", msg, "field", field));
}

/* An engine or store error as its status. */
static void reply_shl(http_res *res, const shl_err *e)
{
    unsigned status;
    if (!strcmp(e->field, "db"))
        /* the storage's trouble, not the request's: a full disk is 507 (the operator
         * must free space), the rest 503 (busy, I/O: worth a retry) */
        status = e->code == SHL_ERANGE ? 507 : 503;
    else
        switch (e->code) {
        case SHL_EINVAL: status = 422; break;
        case SHL_ENOTFOUND: status = 404; break;
        case SHL_ESTATE: status = 409; break;
        case SHL_ERANGE: status = 413; break;
        case SHL_ENOMEM: status = 503; break;
        default: status = 500; break;
        }
    reply_error(res, status, shl_code_name(e->code), e->field, "%s", e->msg);
}

/* ---- request helpers ------------------------------------------------------------------ */

static int is_json_type(const char *ct)
{
    if (!ct)
        return 0;
    size_t n = strcspn(ct, ";");
    while (n > 0 && ct[n - 1] == ' ')
        n--;
    return n == strlen("application/json") && !strncasecmp(ct, "application/json", n);
}

/* Nesting depth and (an upper bound of) the number of values of a JSON text, counted
 * before jansson builds anything: every value but the first follows a ',' or ':' or
 * opens a container. */
static int json_shape(const char *s, size_t n, long *values)
{
    int depth = 0, max = 0, in_str = 0;
    long count = 1;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (in_str) {
            if (c == '\\')
                i++;
            else if (c == '"')
                in_str = 0;
        } else if (c == '"') {
            in_str = 1;
        } else if (c == '{' || c == '[') {
            count++;
            if (++depth > max)
                max = depth;
        } else if (c == '}' || c == ']') {
            depth--;
        } else if (c == ',' || c == ':') {
            count++;
        }
    }
    *values = count;
    return max;
}

/* The body as a JSON object, or NULL after replying 415 / 400. */
static json_t *body_object(const http_req *rq, http_res *res)
{
    if (!is_json_type(rq->content_type)) {
        reply_error(res, 415, "EINVAL", "Content-Type", "send the body as application/json");
        return NULL;
    }
    long values;
    if (json_shape(rq->body, rq->len, &values) > MAX_JSON_DEPTH) {
        reply_error(res, 400, "EINVAL", "body", "JSON nested deeper than %d", MAX_JSON_DEPTH);
        return NULL;
    }
    if (values > MAX_JSON_VALUES) {
        reply_error(res, 413, "ERANGE", "body", "JSON with more than %d values", MAX_JSON_VALUES);
        return NULL;
    }
    json_error_t je;
    json_t *j = json_loadb(rq->body, rq->len, JSON_REJECT_DUPLICATES, &je);
    if (!j) {
        reply_error(res, 400, "EINVAL", "body", "not valid JSON at line %d column %d: %s", je.line, je.column, je.text);
        return NULL;
    }
    if (!json_is_object(j)) {
        json_decref(j);
        reply_error(res, 400, "EINVAL", "body", "expected a JSON object");
        return NULL;
    }
    return j;
}

static int parse_id(const char *s, int64_t *id)
{
    if (!s || !*s || strlen(s) > 18)
        return 0;
    int64_t v = 0;
    for (const char *p = s; *p; p++) {
        if (*p < '0' || *p > '9')
            return 0;
        v = v * 10 + (*p - '0');
    }
    *id = v;
    return v > 0;
}

/* A numeric query argument in [lo, hi], def when absent; 0 after replying 400. */
static int query_num(const http_req *rq, http_res *res, const char *key, double lo, double hi, double def, double *out)
{
    const char *v = http_query(rq, key);
    if (!v) {
        *out = def;
        return 1;
    }
    char *end;
    errno = 0;
    double d = strtod(v, &end);
    if (errno || end == v || *end || !isfinite(d) || d < lo || d > hi) {
        reply_error(res, 400, "EINVAL", key, "expected a number in [%g, %g], got \"%.40s\"", lo, hi, v);
        return 0;
    }
    *out = d;
    return 1;
}

/* 1 when every key of j is in keys (NULL-ended); else replies 422 naming the first
 * stranger, with the list, and returns 0 (j is still the caller's). */
static int only_keys(json_t *j, const char *const *keys, http_res *res)
{
    const char *key;
    json_t *val;
    json_object_foreach(j, key, val)
    {
        int known = 0;
        char list[160] = "";
        size_t w = 0;
        for (int i = 0; keys[i]; i++) {
            known |= !strcmp(key, keys[i]);
            w += (size_t)snprintf(list + w, w < sizeof list ? sizeof list - w : 0, "%s%s", i ? ", " : "", keys[i]);
        }
        if (!known) {
            reply_error(res, 422, "EINVAL", key, "unknown field (%s)", list);
            return 0;
        }
    }
    return 1;
}

static json_t *parsed_or_null(const char *text)
{
    json_t *j = text ? json_loads(text, 0, NULL) : NULL;
    return j ? j : json_null();
}

/* ---- missions -------------------------------------------------------------------------- */

/* Validates a mission document: 1 when fine, else replies 422 with every problem. */
static int validate_mission(api *a, const char *text, size_t len, msn_mission *m, http_res *res)
{
    msn_errors errs;
    if (msn_parse(text, len, m, &errs) != SHL_OK) {
        json_t *list = json_array();
        for (int i = 0; i < errs.n; i++)
            json_array_append_new(list, json_pack("{s:s,s:s}", "field", errs.err[i].field, "message", errs.err[i].msg));
        reply_json(res, 422,
                   json_pack("{s:{s:s,s:s,s:s},s:o,s:b}", "error", "code", "EINVAL", "message",
                             errs.n ? errs.err[0].msg : "invalid mission", "field", errs.n ? errs.err[0].field : "",
                             "errors", list, "truncated", errs.truncated > 0));
        return 0;
    }
    static __thread veh_model vm;
    shl_err e;
    if (vdir_load_vehicle(a->vehicle_dir, m->fleet.vehicle, &vm, NULL, NULL, &e) != SHL_OK) {
        reply_error(res, 422, "EINVAL", "fleet.vehicle", "%s", e.msg);
        return 0;
    }
    return 1;
}

static void mission_create(api *a, const http_req *rq, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    json_decref(j);
    msn_mission *m = malloc(sizeof *m);
    if (!m) {
        reply_error(res, 503, "ENOMEM", "", "out of memory");
        return;
    }
    if (validate_mission(a, rq->body, rq->len, m, res)) {
        int64_t id;
        shl_err e;
        if (db_mission_create(a->d, m->name, rq->body, &id, &e) != SHL_OK) {
            reply_shl(res, &e);
        } else {
            snprintf(res->location, sizeof res->location, "/api/missions/%lld", (long long)id);
            reply_json(res, 201, json_pack("{s:I,s:s,s:I}", "id", (json_int_t)id, "name", m->name, "revision", (json_int_t)1));
        }
    }
    free(m);
}

/* ---- rendered answers (cache.h) ------------------------------------------------------------ */

/* Whether If-None-Match names etag (or is "*"): a list of tags, weak ones compared by
 * their opaque part as RFC 9110 §13.1.2 asks of If-None-Match. */
static int etag_matches(const http_req *rq, const char *etag)
{
    const char *inm = http_header(rq, "If-None-Match");
    if (!inm)
        return 0;
    if (!strcmp(inm, "*"))
        return 1;
    size_t n = strlen(etag);
    for (const char *p = inm; (p = strstr(p, etag)); p += n)
        if (p[n] == '\0' || p[n] == ',' || p[n] == ' ')
            return 1;
    return 0;
}

/* The answer under key when kept: 304 when the request already holds it, else its
 * bytes; 1 when replied. */
static int reply_cached(api *a, const http_req *rq, const char *key, http_res *res)
{
    if (!a->answers)
        return 0;
    size_t len;
    char etag[CACHE_ETAG];
    char *body = cache_get(a->answers, key, &len, etag);
    if (!body)
        return 0;
    snprintf(res->etag, sizeof res->etag, "%s", etag);
    if (etag_matches(rq, etag)) {
        free(body);
        reply_text(res, 304, strdup(""), "application/json");
        return 1;
    }
    res->status = 200;
    res->content_type = "application/json";
    res->body = body;
    res->len = len;
    return 1;
}

/* A rendered answer (res's body, 200) kept under key with etag (res gets it too), then
 * 304 instead when the request holds that tag already. */
static void keep_answer(api *a, const http_req *rq, uint64_t gen, const char *key, int64_t group, const char *etag,
                        http_res *res)
{
    if (res->status != 200 || !res->body)
        return;
    snprintf(res->etag, sizeof res->etag, "%s", etag);
    if (a->answers)
        cache_put(a->answers, gen, key, group, res->body, res->len, etag);
    if (etag_matches(rq, etag)) {
        free(res->body);
        reply_text(res, 304, strdup(""), "application/json");
    }
}

/* A JSON object's text (head, from json_dumps) with "key": raw spliced in before its
 * closing brace, raw being stored JSON taken as it is: malloc'd, or NULL. */
static char *splice(const char *head, const char *key, const char *raw)
{
    size_t hn = strlen(head), kn = strlen(key), rn = strlen(raw);
    if (hn < 2 || head[hn - 1] != '}')
        return NULL;
    char *body = malloc(hn + kn + rn + 8);
    if (!body)
        return NULL;
    memcpy(body, head, hn - 1); /* without its closing brace */
    size_t w = hn - 1;
    w += (size_t)sprintf(body + w, "%s\"%s\":", hn > 2 ? "," : "", key);
    memcpy(body + w, raw, rn);
    w += rn;
    body[w++] = '}';
    body[w] = '\0';
    return body;
}

/* ?revision=N: that revision's document, with "revision" saying which and
 * "current_revision" the present one. Rendered once per (id, revision) and kept: the
 * stored document was validated JSON when it went in and is spliced in as it is,
 * never parsed on the way out. */
static void mission_get(api *a, const http_req *rq, int64_t id, http_res *res)
{
    db_mission m;
    shl_err e;
    double rev;
    if (!query_num(rq, res, "revision", 1, 9e15, 0, &rev))
        return;
    char key[CACHE_KEY];
    if (rev > 0)
        snprintf(key, sizeof key, "m%lld.%lld", (long long)id, (long long)rev);
    else
        snprintf(key, sizeof key, "m%lld", (long long)id);
    if (reply_cached(a, rq, key, res))
        return;
    uint64_t gen = a->answers ? cache_generation(a->answers) : 0;
    if (db_mission_get(a->d, id, &m, &e) != SHL_OK) {
        reply_shl(res, &e);
        return;
    }
    int64_t current = m.revision;
    if (rev > 0 && (int64_t)rev != m.revision) {
        char *old = NULL;
        if (db_mission_revision(a->d, id, (int64_t)rev, &old, &e) != SHL_OK) {
            db_mission_free(&m);
            reply_shl(res, &e);
            return;
        }
        free(m.document);
        m.document = old;
        m.revision = (int64_t)rev;
    }
    json_t *head = json_pack("{s:I,s:s,s:I,s:s,s:s,s:I}", "id", (json_int_t)m.id, "name", m.name, "revision",
                             (json_int_t)m.revision, "created_at", m.created_at, "updated_at", m.updated_at,
                             "current_revision", (json_int_t)current);
    char *h = head ? json_dumps(head, JSON_COMPACT) : NULL;
    json_decref(head);
    char *body = h ? splice(h, "document", m.document) : NULL;
    free(h);
    char etag[CACHE_ETAG];
    snprintf(etag, sizeof etag, "\"m%lld.%lld.%lld\"", (long long)id, (long long)m.revision, (long long)current);
    db_mission_free(&m);
    if (!body)
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    reply_text(res, 200, body, "application/json");
    keep_answer(a, rq, gen, key, id, etag, res);
}

static void mission_put(api *a, const http_req *rq, int64_t id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    json_decref(j);
    /* optimistic concurrency: If-Match: <revision> (or ?revision=) must be current */
    double if_rev = 0;
    const char *im = http_header(rq, "If-Match");
    if (im) {
        char *end;
        if_rev = strtod(im[0] == '"' ? im + 1 : im, &end);
        if (!(if_rev >= 1))
            return reply_error(res, 400, "EINVAL", "If-Match", "expected a revision number");
    } else if (!query_num(rq, res, "revision", 1, 9e15, 0, &if_rev)) {
        return;
    }
    msn_mission *m = malloc(sizeof *m);
    if (!m)
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    if (validate_mission(a, rq->body, rq->len, m, res)) {
        int64_t rev;
        shl_err e;
        shl_code urc = db_mission_update(a->d, id, m->name, rq->body, (int64_t)if_rev, &rev, &e);
        if (a->answers)
            cache_drop_group(a->answers, id); /* its current answer (and the others' current_revision) moved on */
        if (urc != SHL_OK)
            reply_shl(res, &e);
        else
            reply_json(res, 200, json_pack("{s:I,s:s,s:I}", "id", (json_int_t)id, "name", m->name, "revision", (json_int_t)rev));
    }
    free(m);
}

static void list_reply(http_res *res, char *json, int64_t total, int64_t offset, int limit, const char *key)
{
    json_t *items = parsed_or_null(json);
    free(json);
    reply_json(res, 200, json_pack("{s:o,s:I,s:I,s:i}", key, items, "total", (json_int_t)total, "offset",
                                   (json_int_t)offset, "limit", limit));
}

static int paging(const http_req *rq, http_res *res, int64_t *offset, int *limit)
{
    double o, l;
    if (!query_num(rq, res, "offset", 0, 9e15, 0, &o) || !query_num(rq, res, "limit", 1, DB_MAX_LIMIT, 50, &l))
        return 0;
    *offset = (int64_t)o;
    *limit = (int)l;
    return 1;
}

/* ---- plans ------------------------------------------------------------------------------ */

/* Parses a mission text and plans it; 1 when done, else replies. */
static int plan_text(api *a, const char *text, msn_mission *m, pln_plan *p, http_res *res)
{
    msn_errors errs;
    if (msn_parse(text, strlen(text), m, &errs) != SHL_OK) {
        reply_error(res, 422, "EINVAL", errs.n ? errs.err[0].field : "", "the stored mission no longer validates: %s",
                    errs.n ? errs.err[0].msg : "");
        return 0;
    }
    veh_model *vm = malloc(sizeof *vm);
    shl_err e;
    shl_code rc = vm ? vdir_load_vehicle(a->vehicle_dir, m->fleet.vehicle, vm, NULL, NULL, &e)
                     : shl_fail(&e, SHL_ENOMEM, "", "out of memory");
    if (!rc)
        rc = pln_plan_mission(m, vm, p, &e);
    free(vm);
    if (rc) {
        reply_shl(res, &e);
        return 0;
    }
    return 1;
}

static void plan_create(api *a, int64_t mission_id, http_res *res)
{
    db_mission dm;
    shl_err e;
    if (db_mission_get(a->d, mission_id, &dm, &e) != SHL_OK)
        return reply_shl(res, &e);
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    if (m && p && plan_text(a, dm.document, m, p, res)) {
        json_t *pj = exp_plan_json(m, p);
        json_t *doc = json_loads(dm.document, 0, NULL);
        if (pj && doc)
            json_object_set_new(pj, "mission", doc);
        else
            json_decref(doc);
        json_t *summary = pj ? json_incref(json_object_get(pj, "summary")) : NULL;
        char *ptext = pj ? json_dumps(pj, JSON_COMPACT | JSON_REAL_PRECISION(12)) : NULL;
        char *stext = summary ? json_dumps(summary, JSON_COMPACT | JSON_REAL_PRECISION(12)) : NULL;
        int64_t id;
        if (!ptext || !stext)
            reply_error(res, 503, "ENOMEM", "", "out of memory");
        else if (db_plan_create(a->d, mission_id, dm.revision, stext, ptext, &id, &e) != SHL_OK)
            reply_shl(res, &e);
        else {
            snprintf(res->location, sizeof res->location, "/api/plans/%lld", (long long)id);
            reply_json(res, 201, json_pack("{s:I,s:I,s:I,s:O}", "id", (json_int_t)id, "mission_id", (json_int_t)mission_id,
                                           "revision", (json_int_t)dm.revision, "summary", summary));
        }
        json_decref(summary);
        json_decref(pj);
        free(ptext);
        free(stext);
    } else if (!m || !p) {
        reply_error(res, 503, "ENOMEM", "", "out of memory");
    }
    free(m);
    free(p);
    db_mission_free(&dm);
}

/* A plan never changes once made: rendered once and kept (in its mission's group, which
 * a delete drops), the stored plan spliced in unparsed. */
static void plan_get(api *a, const http_req *rq, int64_t id, http_res *res)
{
    char key[CACHE_KEY];
    snprintf(key, sizeof key, "p%lld", (long long)id);
    if (reply_cached(a, rq, key, res))
        return;
    uint64_t gen = a->answers ? cache_generation(a->answers) : 0;
    db_plan p;
    shl_err e;
    if (db_plan_get(a->d, id, &p, &e) != SHL_OK)
        return reply_shl(res, &e);
    json_t *head = json_pack("{s:I,s:I,s:I,s:s}", "id", (json_int_t)p.id, "mission_id", (json_int_t)p.mission_id,
                             "revision", (json_int_t)p.mission_revision, "created_at", p.created_at);
    char *h = head ? json_dumps(head, JSON_COMPACT) : NULL;
    json_decref(head);
    char *body = h ? splice(h, "plan", p.plan ? p.plan : "null") : NULL;
    free(h);
    int64_t group = p.mission_id;
    db_plan_free(&p);
    if (!body)
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    reply_text(res, 200, body, "application/json");
    char etag[CACHE_ETAG];
    snprintf(etag, sizeof etag, "\"p%lld\"", (long long)id);
    keep_answer(a, rq, gen, key, group, etag, res);
}

/* The mission document a stored plan carries, as text (malloc'd), or NULL after replying. */
static char *plan_mission_text(api *a, int64_t id, int *n_vehicles, http_res *res)
{
    db_plan p;
    shl_err e;
    if (db_plan_get(a->d, id, &p, &e) != SHL_OK) {
        reply_shl(res, &e);
        return NULL;
    }
    json_t *pj = json_loads(p.plan, 0, NULL);
    db_plan_free(&p);
    json_t *mj = pj ? json_object_get(pj, "mission") : NULL;
    char *t = mj ? json_dumps(mj, JSON_COMPACT) : NULL;
    if (n_vehicles)
        *n_vehicles = pj ? (int)json_array_size(json_object_get(pj, "vehicles")) : 0;
    json_decref(pj);
    if (!t)
        reply_error(res, 500, "ESTATE", "plan", "the stored plan carries no mission");
    return t;
}

/* The .plan options of the query: firmware=ardusub|generic, fence=areas; 0 after
 * replying 400. */
static int qgc_options(const http_req *rq, http_res *res, exp_qgc_opts *o)
{
    const char *fw = http_query(rq, "firmware"), *fence = http_query(rq, "fence");
    memset(o, 0, sizeof *o);
    if (fw && strcmp(fw, "ardusub") && strcmp(fw, "generic")) {
        reply_error(res, 400, "EINVAL", "firmware", "\"%.20s\" is not ardusub or generic", fw);
        return 0;
    }
    if (fence && strcmp(fence, "areas") && strcmp(fence, "none")) {
        reply_error(res, 400, "EINVAL", "fence", "\"%.20s\" is not areas or none", fence);
        return 0;
    }
    o->generic = fw && !strcmp(fw, "generic");
    o->area_fence = fence && !strcmp(fence, "areas");
    return 1;
}

/* ?vehicle=all: a zip of plan-{id}-vehicle-N.plan, one per vehicle (stored, no
 * compression: the browser saves it as it comes). */
static void reply_qgc_zip(http_res *res, int64_t id, const msn_mission *m, const pln_plan *p, const exp_qgc_opts *o)
{
    int n = p->n_vehicles, ok = 1;
    char names[PLN_MAX_VEHICLES][64];
    const char *np[PLN_MAX_VEHICLES] = {0}, *dp[PLN_MAX_VEHICLES] = {0};
    char *texts[PLN_MAX_VEHICLES] = {0};
    size_t lens[PLN_MAX_VEHICLES] = {0};
    for (int k = 0; k < n; k++) {
        json_t *j = exp_plan_qgc(m, p, k, o);
        texts[k] = j ? json_dumps(j, JSON_INDENT(1) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(12)) : NULL;
        json_decref(j);
        ok &= texts[k] != NULL;
        snprintf(names[k], sizeof names[k], "plan-%lld-vehicle-%d.plan", (long long)id, k + 1);
        np[k] = names[k];
        dp[k] = texts[k];
        lens[k] = texts[k] ? strlen(texts[k]) : 0;
    }
    size_t zlen = 0;
    unsigned char *z = ok ? exp_zip(n, np, dp, lens, &zlen) : NULL;
    for (int k = 0; k < n; k++)
        free(texts[k]);
    if (!z)
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    res->status = 200;
    res->content_type = "application/zip";
    res->body = (char *)z;
    res->len = zlen;
}

static void plan_export(api *a, const http_req *rq, int64_t id, http_res *res)
{
    const char *fmt = http_query(rq, "format"), *vq = http_query(rq, "vehicle");
    if (!fmt)
        fmt = "geojson";
    if (strcmp(fmt, "geojson") && strcmp(fmt, "kml") && strcmp(fmt, "csv") && strcmp(fmt, "qgc"))
        return reply_error(res, 400, "EINVAL", "format", "\"%.20s\" is not geojson, kml, csv or qgc", fmt);
    int layer = exp_layer_parse(http_query(rq, "layer"));
    if (layer < 0)
        return reply_error(res, 400, "EINVAL", "layer", "\"%.20s\" is not all, polygons or lines",
                           http_query(rq, "layer"));
    exp_qgc_opts qo;
    if (!strcmp(fmt, "qgc") && !qgc_options(rq, res, &qo))
        return;
    char *mtext = plan_mission_text(a, id, NULL, res);
    if (!mtext)
        return;
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    if (m && p && plan_text(a, mtext, m, p, res)) {
        if (!strcmp(fmt, "geojson")) {
            reply_json(res, 200, exp_plan_geojson(m, p, (exp_layer)layer));
            res->content_type = "application/geo+json";
        } else if (!strcmp(fmt, "kml")) {
            reply_text(res, 200, exp_plan_kml(m, p), "application/vnd.google-earth.kml+xml");
        } else if (!strcmp(fmt, "csv")) {
            reply_text(res, 200, exp_plan_csv(m, p), "text/csv; charset=utf-8");
        } else if (vq && !strcmp(vq, "all")) {
            reply_qgc_zip(res, id, m, p, &qo);
        } else {
            double v; /* vehicles 1..N, 1 the leader */
            if (query_num(rq, res, "vehicle", 1, p->n_vehicles, 1, &v)) {
                if (v != floor(v))
                    reply_error(res, 400, "EINVAL", "vehicle", "expected 1..%d or all, got \"%.20s\"", p->n_vehicles, vq);
                else
                    reply_json(res, 200, exp_plan_qgc(m, p, (int)v - 1, &qo));
            }
        }
    } else if (!m || !p) {
        reply_error(res, 503, "ENOMEM", "", "out of memory");
    }
    free(m);
    free(p);
    free(mtext);
}

/* POST /api/plans/{id}/upload {vehicle, target: {sysid, compid}, firmware?, fence?}: the
 * vehicle's .plan as the export makes it (one source), turned into mission items and a
 * fence (listen.h) and sent over the MAVLink mission protocol. A bounded wait: the answer
 * comes when the vehicle has accepted or refused, or after UPLOAD_WAIT_S with state
 * "running" (202) while the transfer goes on and its events reach the relay's stream. */
#define UPLOAD_WAIT_S 10.0
static void plan_upload(api *a, const http_req *rq, int64_t id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    const char *key, *bad = NULL, *why = NULL;
    json_t *val;
    json_object_foreach(j, key, val) {
        if (strcmp(key, "vehicle") && strcmp(key, "target") && strcmp(key, "firmware") && strcmp(key, "fence"))
            bad = key, why = "unknown field (vehicle, target, firmware, fence)";
    }
    json_t *vj = json_object_get(j, "vehicle"), *tj = json_object_get(j, "target");
    json_t *sj = json_object_get(tj, "sysid"), *cj = json_object_get(tj, "compid");
    const char *fw = json_string_value(json_object_get(j, "firmware")), *fe = json_string_value(json_object_get(j, "fence"));
    if (bad)
        ;
    else if (!json_is_integer(vj) || json_integer_value(vj) < 1)
        bad = "vehicle", why = "the plan's vehicle number 1..N is required";
    else if (!json_is_object(tj) || !json_is_integer(sj) || json_integer_value(sj) < 1 || json_integer_value(sj) > 255)
        bad = "target.sysid", why = "the vehicle's MAVLink system id 1..255 is required";
    else if (cj && (!json_is_integer(cj) || json_integer_value(cj) < 0 || json_integer_value(cj) > 255))
        bad = "target.compid", why = "a component id 0..255 (default 1, the autopilot)";
    else if (json_object_get(j, "firmware") && (!fw || (strcmp(fw, "ardusub") && strcmp(fw, "generic"))))
        bad = "firmware", why = "ardusub (home as item 0) or generic";
    else if (json_object_get(j, "fence") && (!fe || (strcmp(fe, "areas") && strcmp(fe, "none"))))
        bad = "fence", why = "areas (each area an inclusion fence) or none (the keep-outs only)";
    char badbuf[64] = "";
    if (bad) {
        snprintf(badbuf, sizeof badbuf, "%s", bad); /* key dies with j */
        json_decref(j);
        return reply_error(res, 422, "EINVAL", badbuf, "%s", why);
    }
    int vehicle = (int)json_integer_value(vj), sysid = (int)json_integer_value(sj);
    int compid = cj ? (int)json_integer_value(cj) : 1;
    exp_qgc_opts qo = {.generic = fw && !strcmp(fw, "generic"), .area_fence = fe && !strcmp(fe, "areas")};
    json_decref(j);
    int nv = 0;
    char *mtext = plan_mission_text(a, id, &nv, res);
    if (!mtext)
        return;
    if (vehicle > nv) {
        free(mtext);
        return reply_error(res, 422, "EINVAL", "vehicle", "the plan has vehicles 1..%d", nv);
    }
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    if (m && p && plan_text(a, mtext, m, p, res)) {
        json_t *qgc = exp_plan_qgc(m, p, vehicle - 1, &qo);
        mav_mission_item_int *mi = NULL, *fi = NULL;
        int nm = 0, nf = 0;
        shl_err e;
        json_t *answer = NULL;
        shl_code rc = !qgc ? shl_fail(&e, SHL_ENOMEM, "", "out of memory")
                           : lsn_items_from_qgc(qgc, &mi, &nm, &fi, &nf, &e);
        if (rc == SHL_OK)
            rc = lsn_upload(a->listen, sysid, compid, mi, nm, fi, nf, UPLOAD_WAIT_S, &answer, &e);
        json_decref(qgc);
        free(mi);
        free(fi);
        if (rc == SHL_ESTATE)
            reply_error(res, 409, "ESTATE", e.field, "%s", e.msg);
        else if (rc != SHL_OK)
            reply_shl(res, &e);
        else {
            const char *st = json_string_value(json_object_get(answer, "state"));
            json_object_set_new(answer, "plan", json_integer(id));
            json_object_set_new(answer, "plan_vehicle", json_integer(vehicle));
            json_object_set_new(answer, "mission_items", json_integer(nm));
            json_object_set_new(answer, "fence_items", json_integer(nf));
            /* 200 accepted, 502 the vehicle refused or never answered, 202 still going */
            reply_json(res, !strcmp(st, "accepted") ? 200 : !strcmp(st, "failed") ? 502 : 202, answer);
        }
    } else if (!m || !p) {
        reply_error(res, 503, "ENOMEM", "", "out of memory");
    }
    free(m);
    free(p);
    free(mtext);
}

/* POST /api/import/areas: GeoJSON or KML from another tool (the body as it is; the
 * type is told from the text) → area features for a mission document, and what was
 * left out with the reason (import.h). 422 when nothing was usable. Stores nothing. */
static void import_areas_post(const http_req *rq, http_res *res)
{
    shl_err e;
    json_t *r = imp_areas(rq->body ? rq->body : "", rq->body ? rq->len : 0, &e);
    if (!r) {
        if (e.code == SHL_ENOMEM)
            return reply_error(res, 503, "ENOMEM", "", "out of memory");
        return reply_error(res, e.code == SHL_ERANGE ? 413 : 422, e.code == SHL_ERANGE ? "ERANGE" : "EINVAL",
                           e.field[0] ? e.field : "body", "%s", e.msg);
    }
    if (json_array_size(json_object_get(json_object_get(r, "areas"), "features")) == 0) {
        json_t *sk = json_object_get(r, "skipped"), *first = json_array_get(sk, 0);
        json_t *err = json_pack("{s:s,s:s,s:s}", "code", "EINVAL", "message",
                                first ? json_string_value(json_object_get(first, "reason")) : "no features",
                                "field", first ? json_string_value(json_object_get(first, "feature")) : "body");
        json_t *body = json_pack("{s:o,s:O}", "error", err, "skipped", sk);
        json_decref(r);
        return reply_json(res, 422, body);
    }
    reply_json(res, 200, r);
}

/* ---- runs ------------------------------------------------------------------------------- */

/* 1 when run id is stored, else replies (404). */
static int run_exists(api *a, int64_t id, http_res *res)
{
    db_run r;
    shl_err e;
    if (db_run_get(a->d, id, &r, &e) != SHL_OK) {
        reply_shl(res, &e);
        return 0;
    }
    db_run_free(&r);
    return 1;
}

/* One fault of a request as the CLI's text into out (128 bytes), checked by
 * rep_parse_faults alone so that a bad one is named by field. live: a fault into a
 * flying run, which happens now: KIND:VEHICLE without @T (given "@0" for the parser).
 * 0 after replying 422. */
static int fault_item(const char *item, int nv, int live, const char *field, char *out, http_res *res)
{
    if (live && strchr(item, '@')) {
        reply_error(res, 422, "EINVAL", field, "\"%.40s\": a fault into a flying run happens now: KIND:VEHICLE, no @T", item);
        return 0;
    }
    snprintf(out, 128, "%.100s%s", item, live ? "@0" : "");
    grp_def d = grp_def_default(1);
    shl_err e;
    if (!item[0] || rep_parse_faults(out, nv, &d, &e) != SHL_OK) {
        reply_error(res, 422, "EINVAL", field, "%s", item[0] ? e.msg : "an empty fault");
        return 0;
    }
    return 1;
}

/* A request's "faults" as the CLI's text into out (REP_MAX_FAULT_SPEC + 1 bytes; "" for
 * none): a string KIND:VEHICLE@T,… (errors name "faults"), or a list of such strings
 * and {kind, vehicle, t_s} objects (errors name "faults[i]"); live as for fault_item
 * (objects then without t_s). The whole is checked once more (the count). 0 after
 * replying. */
static int faults_text(json_t *f, int nv, int live, char *out, http_res *res)
{
    out[0] = '\0';
    if (!f || json_is_null(f))
        return 1;
    size_t w = 0, n_items = json_is_array(f) ? json_array_size(f) : 0;
    char spec[REP_MAX_FAULT_SPEC + 1] = "";
    char *save = NULL, *tok = NULL;
    if (json_is_string(f)) {
        if (strlen(json_string_value(f)) > REP_MAX_FAULT_SPEC) {
            reply_error(res, 413, "ERANGE", "faults", "longer than %d characters", REP_MAX_FAULT_SPEC);
            return 0;
        }
        snprintf(spec, sizeof spec, "%s", json_string_value(f));
        tok = strtok_r(spec, ",", &save);
    }
    for (size_t i = 0; json_is_string(f) ? tok != NULL : i < n_items; i++) {
        char item[128], field[48], text[128];
        if (json_is_string(f)) {
            snprintf(field, sizeof field, "faults");
            snprintf(item, sizeof item, "%s", tok);
            tok = strtok_r(NULL, ",", &save);
        } else {
            json_t *it = json_array_get(f, i);
            snprintf(field, sizeof field, "faults[%zu]", i);
            if (json_is_string(it) && !strchr(json_string_value(it), ',')) {
                snprintf(item, sizeof item, "%s", json_string_value(it));
            } else if (json_is_object(it)) {
                const char *kind = json_string_value(json_object_get(it, "kind"));
                json_t *v = json_object_get(it, "vehicle"), *t = json_object_get(it, "t_s");
                const char *bad_key = !kind ? "kind" : !json_is_integer(v) ? "vehicle" : !live && !json_is_number(t) ? "t_s"
                                                                                                                    : NULL;
                if (bad_key || json_object_size(it) != (live ? 2u : 3u)) {
                    char ff[64];
                    snprintf(ff, sizeof ff, "%s%s%s", field, bad_key ? "." : "", bad_key ? bad_key : "");
                    reply_error(res, 422, "EINVAL", ff, "a fault is {kind: thruster|comms|nav|battery, vehicle: 1..%d%s}%s",
                                nv, live ? "" : ", t_s: seconds", bad_key ? "" : " and nothing else");
                    return 0;
                }
                if (live)
                    snprintf(item, sizeof item, "%.20s:%lld", kind, (long long)json_integer_value(v));
                else
                    snprintf(item, sizeof item, "%.20s:%lld@%.17g", kind, (long long)json_integer_value(v),
                             json_number_value(t));
            } else {
                reply_error(res, 422, "EINVAL", field, "must be one fault: a string KIND:VEHICLE%s or {kind, vehicle%s}",
                            live ? "" : "@T_S", live ? "" : ", t_s");
                return 0;
            }
        }
        if (!fault_item(item, nv, live, field, text, res))
            return 0;
        size_t n = strlen(text);
        if (w + n + 1 > REP_MAX_FAULT_SPEC) {
            reply_error(res, 413, "ERANGE", "faults", "longer than %d characters", REP_MAX_FAULT_SPEC);
            return 0;
        }
        w += (size_t)sprintf(out + w, "%s%s", w ? "," : "", text);
    }
    grp_def d = grp_def_default(1);
    shl_err e;
    if (out[0] && rep_parse_faults(out, nv, &d, &e) != SHL_OK) {
        reply_shl(res, &e);
        return 0;
    }
    return 1;
}

/* POST /api/runs/{id}/faults {"faults": …} (faults_text, live): into the flying run
 * now, in the order given; 202 with what went in. */
static void run_faults_post(api *a, const http_req *rq, int64_t id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    db_run r;
    shl_err e;
    char spec[REP_MAX_FAULT_SPEC + 1];
    static const char *const keys[] = {"faults", NULL};
    if (!only_keys(j, keys, res)) {
        json_decref(j);
        return;
    }
    json_t *f = json_object_get(j, "faults");
    if (!f || !(json_is_string(f) || json_is_array(f))) {
        json_decref(j);
        return reply_error(res, 422, "EINVAL", "faults",
                           "required: \"KIND:VEHICLE,…\" or a list of such strings or {kind, vehicle}");
    }
    if (db_run_get(a->d, id, &r, &e) != SHL_OK) {
        json_decref(j);
        return reply_shl(res, &e);
    }
    int nv = 0;
    char *mtext = plan_mission_text(a, r.plan_id, &nv, res);
    db_run_free(&r);
    int ok = mtext && faults_text(f, nv, 1, spec, res);
    free(mtext);
    json_decref(j);
    if (!ok)
        return;
    grp_def d = grp_def_default(1);
    if (rep_parse_faults(spec, nv, &d, &e) != SHL_OK)
        return reply_shl(res, &e);
    json_t *done = json_array();
    for (int i = 0; i < d.n_faults; i++) {
        /* rep_parse_faults sorted by time, and every time is 0: the order given */
        if (rm_fault(a->runs, id, d.faults[i].kind, d.faults[i].vehicle, &e) != SHL_OK) {
            json_decref(done);
            return reply_shl(res, &e);
        }
        json_array_append_new(done, json_pack("{s:s,s:i}", "kind", grp_fault_name(d.faults[i].kind), "vehicle",
                                              d.faults[i].vehicle + 1));
    }
    reply_json(res, 202, json_pack("{s:I,s:o}", "run", (json_int_t)id, "injected", done));
}

/* The stored faults column (a JSON string; older rows: the text itself) as the CLI's
 * text; 0 when there are none. */
static int run_faults_text(const char *stored, char *out, size_t n)
{
    if (!stored || !stored[0])
        return 0;
    json_t *j = json_loads(stored, JSON_DECODE_ANY, NULL);
    snprintf(out, n, "%s", json_is_string(j) ? json_string_value(j) : stored);
    json_decref(j);
    return out[0] != 0;
}

static void run_create(api *a, const http_req *rq, int64_t plan_id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    static const char *const keys[] = {"seed", "time_scale", "rate_hz", "faults", NULL};
    if (!only_keys(j, keys, res)) {
        json_decref(j);
        return;
    }
    json_t *seed = json_object_get(j, "seed"), *ts = json_object_get(j, "time_scale"), *rate = json_object_get(j, "rate_hz"),
           *faults = json_object_get(j, "faults");
    const char *bad = NULL, *why = NULL;
    if (seed && (!json_is_integer(seed) || json_integer_value(seed) < 0))
        bad = "seed", why = "must be an integer ≥ 0";
    else if (ts && (!json_is_number(ts) || !(json_number_value(ts) >= 0 && json_number_value(ts) <= 1e6)))
        bad = "time_scale", why = "must be simulated seconds per wall second in [0, 1e6] (0: as fast as it goes)";
    else if (rate && (!json_is_number(rate) || !(json_number_value(rate) > 0 && json_number_value(rate) <= 100)))
        bad = "rate_hz", why = "must be frames per wall second in (0, 100]";
    else if (faults && !json_is_string(faults) && !json_is_array(faults) && !json_is_null(faults))
        bad = "faults", why = "must be a string KIND:VEHICLE@T_S,… (e.g. \"thruster:2@1800\") or a list of such "
                              "strings or of {kind, vehicle, t_s}";
    if (bad) {
        json_decref(j);
        return reply_error(res, 422, "EINVAL", bad, "%s", why);
    }
    int nv = 0;
    char *mtext = plan_mission_text(a, plan_id, &nv, res);
    if (!mtext) {
        json_decref(j);
        return;
    }
    free(mtext);
    char fs[REP_MAX_FAULT_SPEC + 1];
    if (!faults_text(faults, nv, 0, fs, res)) {
        json_decref(j);
        return;
    }
    shl_err e;
    uint64_t sd = seed ? (uint64_t)json_integer_value(seed) : 1;
    double tsv = ts ? json_number_value(ts) : 0, rv = rate ? json_number_value(rate) : 5;
    int64_t id;
    int active, queued;
    rm_counts(a->runs, &active, &queued);
    if (active + queued >= RM_MAX_RUNS) {
        json_decref(j);
        res->retry_after = 10;
        return reply_error(res, 429, "ERANGE", "runs", "%d runs are flying or waiting (the most at once): try again later",
                           RM_MAX_RUNS);
    }
    /* stored as a JSON string (the store keeps the column as JSON): run_faults_text reads it back */
    json_t *fj = fs[0] ? json_string(fs) : NULL;
    char *fstored = fj ? json_dumps(fj, JSON_ENCODE_ANY) : NULL;
    json_decref(fj);
    shl_code crc = db_run_create(a->d, plan_id, sd, tsv, rv, fstored, &id, &e);
    free(fstored);
    if (crc != SHL_OK) {
        json_decref(j);
        return reply_shl(res, &e);
    }
    if (rm_start(a->runs, id, &e) != SHL_OK) {
        /* taken by runs that came in meanwhile: the row must not wait as queued forever */
        (void)db_run_set_state(a->d, id, "failed", NULL, e.msg, NULL);
        json_decref(j);
        if (!strcmp(e.field, "runs")) {
            res->retry_after = 10;
            return reply_error(res, 429, "ERANGE", "runs", "%s", e.msg);
        }
        return reply_shl(res, &e);
    }
    json_decref(j);
    snprintf(res->location, sizeof res->location, "/api/runs/%lld", (long long)id);
    reply_json(res, 201, json_pack("{s:I,s:I,s:s,s:I,s:f,s:f,s:{s:i,s:{s:s,s:I}}}", "id", (json_int_t)id, "plan_id",
                                   (json_int_t)plan_id, "state", "queued", "seed", (json_int_t)sd, "time_scale", tsv,
                                   "rate_hz", rv, "ws", "port", a->ws_port, "subscribe", "type", "subscribe", "run",
                                   (json_int_t)id));
}

static json_t *run_json(api *a, const db_run *r)
{
    /* a time not reached yet is null, not "" (the store keeps it empty) */
    json_t *j = json_pack("{s:I,s:I,s:I,s:I,s:f,s:f,s:s,s:s,s:s?,s:s?}", "id", (json_int_t)r->id, "plan_id",
                          (json_int_t)r->plan_id, "mission_id", (json_int_t)r->mission_id, "seed", (json_int_t)r->seed,
                          "time_scale", r->time_scale, "rate_hz", r->rate_hz, "state", r->state, "created_at",
                          r->created_at, "started_at", r->started_at[0] ? r->started_at : NULL,
                          "ended_at", r->ended_at[0] ? r->ended_at : NULL);
    char ft[REP_MAX_FAULT_SPEC + 1];
    json_object_set_new(j, "faults", run_faults_text(r->faults, ft, sizeof ft) ? json_string(ft) : json_null());
    json_object_set_new(j, "error", r->error ? json_string(r->error) : json_null());
    json_object_set_new(j, "summary", parsed_or_null(r->summary));
    json_t *live = rm_live(a->runs, r->id, 0);
    if (live) {
        json_object_set(j, "state", json_object_get(live, "state"));
        json_object_set_new(j, "t_s", json_incref(json_object_get(live, "t_s")));
        json_object_set_new(j, "planned_s", json_incref(json_object_get(live, "planned_s")));
        json_decref(live);
    }
    return j;
}

static void run_get(api *a, int64_t id, http_res *res)
{
    db_run r;
    shl_err e;
    if (db_run_get(a->d, id, &r, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_json(res, 200, run_json(a, &r));
    db_run_free(&r);
}

static void run_summary(api *a, int64_t id, http_res *res)
{
    db_run r;
    shl_err e;
    if (db_run_get(a->d, id, &r, &e) != SHL_OK)
        return reply_shl(res, &e);
    if (r.summary) {
        reply_json(res, 200, json_pack("{s:I,s:s,s:b,s:o}", "run", (json_int_t)id, "state", r.state, "final", 1, "summary",
                                       parsed_or_null(r.summary)));
    } else {
        json_t *live = rm_live(a->runs, id, 1);
        json_t *s = live ? json_object_get(live, "summary") : NULL;
        if (s)
            reply_json(res, 200, json_pack("{s:I,s:O,s:b,s:O}", "run", (json_int_t)id, "state",
                                           json_object_get(live, "state"), "final", 0, "summary", s));
        else
            reply_error(res, 409, "ESTATE", "id", "run %lld has no figures yet (%s)", (long long)id, r.state);
        json_decref(live);
    }
    db_run_free(&r);
}

static void run_control(api *a, int64_t id, const char *action, http_res *res)
{
    shl_err e;
    if (!run_exists(a, id, res))
        return;
    if (rm_control(a->runs, id, action, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_json(res, 200, json_pack("{s:I,s:s}", "id", (json_int_t)id, "requested", action));
}

/* The gains of an autopilot as the API shows them (and takes them, in "gains"): the
 * loops of ctl_autopilot_def by name, kp / ki / kd in its units. */
static const char *const LOOPS[4] = {"heading", "pitch", "depth", "speed"};
static const char *const TERMS[3] = {"kp", "ki", "kd"};

static json_t *gains_json(const ctl_autopilot_def *ap)
{
    return json_pack("{s:{s:f,s:f,s:f},s:{s:f,s:f,s:f},s:{s:f,s:f,s:f},s:{s:f,s:f}}", "heading", "kp", ap->heading.kp, "ki",
                     ap->heading.ki, "kd", ap->heading.kd, "pitch", "kp", ap->pitch.kp, "ki", ap->pitch.ki, "kd",
                     ap->pitch.kd, "depth", "kp", ap->depth_kp, "ki", ap->depth_ki, "kd", ap->depth_rate_kd, "speed", "kp",
                     ap->speed_kp, "ki", ap->speed_ki);
}

/* A bad field of a command body: its name and why, for the 422. */
typedef struct bad_field {
    char field[96], msg[200];
} bad_field;

static int bad(bad_field *b, const char *field, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

static int bad(bad_field *b, const char *field, const char *fmt, ...)
{
    snprintf(b->field, sizeof b->field, "%s", field);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(b->msg, sizeof b->msg, fmt, ap);
    va_end(ap);
    return 0;
}

/* A number field of o (absent: unless required, NAN; null: NAN) into *out. */
static int get_number(json_t *o, const char *key, const char *field, int required, double *out, bad_field *b)
{
    json_t *v = json_object_get(o, key);
    if (!v && required)
        return bad(b, field, "missing: a number is required");
    if (v && !json_is_number(v) && !(json_is_null(v) && !required))
        return bad(b, field, "must be a number");
    *out = json_is_number(v) ? json_number_value(v) : NAN;
    return 1;
}

static int parse_gains(json_t *g, grp_gains *out, bad_field *b)
{
    *out = grp_gains_unchanged();
    if (!json_is_object(g))
        return bad(b, "gains", "must be an object of loops (heading, pitch, depth, speed)");
    double *to[4] = {out->heading, out->pitch, out->depth, out->speed};
    const char *key;
    json_t *loop;
    json_object_foreach(g, key, loop)
    {
        int l = 0;
        while (l < 4 && strcmp(key, LOOPS[l]))
            l++;
        char f[96];
        snprintf(f, sizeof f, "gains.%.40s", key);
        if (l == 4)
            return bad(b, f, "not a loop: heading, pitch, depth or speed");
        if (!json_is_object(loop))
            return bad(b, f, "must be an object of kp, ki%s", l == 3 ? "" : ", kd");
        const char *term;
        json_t *val;
        json_object_foreach(loop, term, val)
        {
            int j = 0;
            while (j < (l == 3 ? 2 : 3) && strcmp(term, TERMS[j]))
                j++;
            snprintf(f, sizeof f, "gains.%s.%.40s", LOOPS[l], term);
            if (j == (l == 3 ? 2 : 3))
                return bad(b, f, "not a gain of the %s loop (%s)", LOOPS[l], l == 3 ? "kp, ki" : "kp, ki, kd");
            if (!get_number(loop, term, f, 0, &to[l][j], b))
                return 0;
        }
    }
    return 1;
}

static int parse_waypoints(json_t *list, grp_command_arg *c, double (*ll)[2], bad_field *b)
{
    size_t n = json_array_size(list);
    if (!json_is_array(list) || n < 1 || n > GRP_CMD_MAX_WAYPOINTS)
        return bad(b, "waypoints", "must be an array of 1 to %d {lon, lat, depth_m}", GRP_CMD_MAX_WAYPOINTS);
    for (size_t i = 0; i < n; i++) {
        json_t *w = json_array_get(list, i);
        char f[64];
        snprintf(f, sizeof f, "waypoints[%zu]", i);
        if (!json_is_object(w))
            return bad(b, f, "must be an object {lon, lat, depth_m}");
        const char *key;
        json_t *val;
        json_object_foreach(w, key, val)
        {
            if (strcmp(key, "lon") && strcmp(key, "lat") && strcmp(key, "depth_m")) {
                snprintf(f, sizeof f, "waypoints[%zu].%.30s", i, key);
                return bad(b, f, "unknown field (lon, lat, depth_m)");
            }
        }
        static const char *const keys[3] = {"lon", "lat", "depth_m"};
        static const double lim[2] = {180, 90};
        double v[3];
        for (int k = 0; k < 3; k++) {
            snprintf(f, sizeof f, "waypoints[%zu].%s", i, keys[k]);
            if (!get_number(w, keys[k], f, 1, &v[k], b))
                return 0;
            if (k < 2 && !(fabs(v[k]) <= lim[k]))
                return bad(b, f, "must be in [−%g, %g]°", lim[k], lim[k]);
        }
        ll[i][0] = v[0];
        ll[i][1] = v[1];
        c->waypoints[i].depth_m = v[2];
    }
    c->n_waypoints = (int)n;
    return 1;
}

/* Whether key is a field of a command of that kind. */
static int command_field(int kind, const char *key)
{
    if (!strcmp(key, "command") || !strcmp(key, "vehicle"))
        return 1;
    switch (kind) {
    case GRP_CMD_GAINS: return !strcmp(key, "gains");
    case GRP_CMD_TELEOP: return !strcmp(key, "rudder_deg") || !strcmp(key, "stern_deg") || !strcmp(key, "rpm");
    case GRP_CMD_WAYPOINTS: return !strcmp(key, "waypoints");
    default: return 0;
    }
}

/* A command body into c (waypoints' lon/lat into ll); 0 with b set when it is bad. */
static int parse_command(json_t *j, grp_command_arg *c, double (*ll)[2], bad_field *b)
{
    const char *cmd = json_string_value(json_object_get(j, "command"));
    int kind = cmd ? grp_command_from_name(cmd) : -1;
    if (kind < 0)
        return bad(b, "command", "must be abort, hold, resume, return, gains, teleop, auto or waypoints");
    c->kind = (grp_command_kind)kind;
    const char *key;
    json_t *val;
    json_object_foreach(j, key, val)
    {
        if (!command_field(kind, key))
            return bad(b, key, "not a field of the \"%s\" command", cmd);
    }
    json_t *veh = json_object_get(j, "vehicle");
    int vehicle = json_is_integer(veh) ? (int)json_integer_value(veh) : 0;
    if (kind >= GRP_CMD_RETURN && vehicle < 1)
        return bad(b, "vehicle", "%s needs the vehicle number (1 is the leader)", cmd);
    c->vehicle = vehicle - 1;
    if (kind == GRP_CMD_GAINS)
        return parse_gains(json_object_get(j, "gains"), &c->gains, b);
    if (kind == GRP_CMD_WAYPOINTS)
        return parse_waypoints(json_object_get(j, "waypoints"), c, ll, b);
    if (kind == GRP_CMD_TELEOP) {
        if (!get_number(j, "rudder_deg", "rudder_deg", 1, &c->rudder_rad, b) ||
            !get_number(j, "stern_deg", "stern_deg", 1, &c->stern_rad, b) || !get_number(j, "rpm", "rpm", 1, &c->rpm, b))
            return 0;
        c->rudder_rad /= R2D;
        c->stern_rad /= R2D;
    }
    return 1;
}

/* The engine's name of a command's field as the request named it. */
static void api_field(const char *engine, char *out, size_t n)
{
    static const char *const map[][2] = {{"teleop.rudder_rad", "rudder_deg"}, {"teleop.stern_rad", "stern_deg"},
                                         {"teleop.rpm", "rpm"}, {".x_m", ".lat"}, {".y_m", ".lon"}};
    for (size_t i = 0; i < sizeof map / sizeof map[0]; i++) {
        size_t el = strlen(engine), ml = strlen(map[i][0]);
        if (el >= ml && !strcmp(engine + el - ml, map[i][0])) {
            snprintf(out, n, "%.*s%s", map[i][0][0] == '.' ? (int)(el - ml) : 0, engine, map[i][1]);
            return;
        }
    }
    snprintf(out, n, "%s", engine);
}

static void run_command_post(api *a, const http_req *rq, int64_t id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    grp_command_arg *c = calloc(1, sizeof *c);
    double(*ll)[2] = calloc(GRP_CMD_MAX_WAYPOINTS, sizeof *ll);
    bad_field b;
    shl_err e;
    if (!c || !ll) {
        reply_error(res, 503, "ENOMEM", "", "out of memory");
    } else if (!parse_command(j, c, ll, &b)) {
        reply_error(res, 422, "EINVAL", b.field, "%s", b.msg);
    } else if (run_exists(a, id, res)) {
        if (rm_command(a->runs, id, c, c->kind == GRP_CMD_WAYPOINTS ? (const double(*)[2])ll : NULL, &e) != SHL_OK) {
            api_field(e.field, b.field, sizeof b.field);
            snprintf(e.field, sizeof e.field, "%s", b.field);
            reply_shl(res, &e);
        } else {
            /* accepted: it reaches the vehicles after the links' delays (watch for the
             * events) */
            reply_json(res, 202, json_pack("{s:I,s:s,s:i}", "run", (json_int_t)id, "command", grp_command_name(c->kind),
                                           "vehicle", c->vehicle + 1));
        }
    }
    json_decref(j);
    free(c);
    free(ll);
}

static void run_gains_get(api *a, int64_t id, const char *vs, http_res *res)
{
    int64_t v;
    if (!parse_id(vs, &v) || v > PLN_MAX_VEHICLES)
        return reply_error(res, 400, "EINVAL", "vehicle", "\"%.40s\" is not a vehicle number (1 is the leader)", vs);
    if (!run_exists(a, id, res))
        return;
    ctl_autopilot_def ap;
    shl_err e;
    if (rm_gains(a->runs, id, (int)v - 1, &ap, &e) != SHL_OK) {
        if (e.code == SHL_EINVAL)
            return reply_error(res, 404, "ENOTFOUND", "vehicle", "%s", e.msg);
        return reply_shl(res, &e);
    }
    reply_json(res, 200, json_pack("{s:I,s:I,s:o}", "run", (json_int_t)id, "vehicle", (json_int_t)v, "gains", gains_json(&ap)));
}

static void run_events(api *a, const http_req *rq, int64_t id, http_res *res)
{
    double after, limit;
    if (!query_num(rq, res, "after", 0, 9e15, 0, &after) || !query_num(rq, res, "limit", 1, DB_MAX_LIMIT, DB_MAX_LIMIT, &limit))
        return;
    shl_err e;
    if (!run_exists(a, id, res))
        return;
    char *json;
    (void)db_flush(a->d, NULL); /* what the run has said so far */
    if (db_events_json(a->d, id, (int64_t)after, (int)limit, &json, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_text(res, 200, json, "application/json");
}

static void run_telemetry(api *a, const http_req *rq, int64_t id, http_res *res)
{
    double from, to, vehicle, limit;
    if (!query_num(rq, res, "from", 0, 1e12, 0, &from) || !query_num(rq, res, "to", 0, 1e12, 1e12, &to) ||
        !query_num(rq, res, "vehicle", 1, PLN_MAX_VEHICLES, -1, &vehicle) ||
        !query_num(rq, res, "limit", 1, DB_MAX_LIMIT, DB_MAX_LIMIT, &limit))
        return;
    shl_err e;
    if (!run_exists(a, id, res))
        return;
    char *json;
    (void)db_flush(a->d, NULL);
    if (db_telemetry_json(a->d, id, from, to, (int)vehicle, (int)limit, &json, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_text(res, 200, json, "application/json");
}

static void run_contacts(api *a, const http_req *rq, int64_t id, http_res *res)
{
    double from, to, limit;
    if (!query_num(rq, res, "from", 0, 1e12, 0, &from) || !query_num(rq, res, "to", 0, 1e12, 1e12, &to) ||
        !query_num(rq, res, "limit", 1, DB_MAX_LIMIT, DB_MAX_LIMIT, &limit))
        return;
    shl_err e;
    if (!run_exists(a, id, res))
        return;
    char *json;
    (void)db_flush(a->d, NULL);
    if (db_contacts_json(a->d, id, from, to, (int)limit, &json, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_text(res, 200, json, "application/json");
}

/* ---- a run's exports, gaps and the replan of its gaps (issue 19) ------------------------ */

/* Every stored row of a run's telemetry (or contacts), page by page, as one array; NULL
 * after replying. At most RXP_MAX_ROWS rows (413 past them). */
static json_t *run_rows(api *a, int64_t id, int contacts, http_res *res)
{
    json_t *all = json_array();
    double from = 0;
    shl_err e;
    (void)db_flush(a->d, NULL);
    while (all) {
        char *text = NULL;
        shl_code rc = contacts ? db_contacts_json(a->d, id, from, INFINITY, DB_MAX_LIMIT, &text, &e)
                               : db_telemetry_json(a->d, id, from, INFINITY, -1, DB_MAX_LIMIT, &text, &e);
        if (rc != SHL_OK) {
            json_decref(all);
            reply_shl(res, &e);
            return NULL;
        }
        json_t *page = json_loads(text, 0, NULL);
        free(text);
        size_t n = json_array_size(page);
        if (!page) {
            json_decref(all);
            reply_error(res, 503, "ENOMEM", "", "out of memory");
            return NULL;
        }
        /* rows of the last instant may straddle the page: that instant again, whole */
        double last = n ? json_number_value(json_object_get(json_array_get(page, n - 1), "t_s")) : 0;
        size_t cut = n;
        if (n == DB_MAX_LIMIT)
            while (cut > 0 && json_number_value(json_object_get(json_array_get(page, cut - 1), "t_s")) == last)
                cut--;
        if (n == DB_MAX_LIMIT && cut == 0)
            cut = n; /* a thousand rows of one instant: take them, move past it */
        for (size_t i = 0; i < cut; i++)
            json_array_append(all, json_array_get(page, i));
        json_decref(page);
        if ((long)json_array_size(all) > RXP_MAX_ROWS) {
            json_decref(all);
            reply_error(res, 413, "ERANGE", "rows", "the run holds more than %ld rows: export it in parts with /telemetry",
                        RXP_MAX_ROWS);
            return NULL;
        }
        if (n < DB_MAX_LIMIT)
            return all;
        /* the JSON's t_s is the stored one rounded to 12 digits, maybe a hair above it:
         * from a microsecond before (instants are seconds apart), or the instant is lost */
        from = cut == n ? nextafter(last, INFINITY) : last - 1e-6;
    }
    reply_error(res, 503, "ENOMEM", "", "out of memory");
    return NULL;
}

/* "2026-12-17T23:10:49.123Z" as Unix seconds; −1 when it is not one. */
static double iso_unix(const char *s)
{
    int y, mo, d, h, mi;
    double sec;
    if (!s || sscanf(s, "%d-%d-%dT%d:%d:%lfZ", &y, &mo, &d, &h, &mi, &sec) != 6)
        return -1;
    struct tm tm = {.tm_year = y - 1900, .tm_mon = mo - 1, .tm_mday = d, .tm_hour = h, .tm_min = mi};
    time_t t = timegm(&tm);
    return t == (time_t)-1 ? -1 : (double)t + sec;
}

/* GET /api/runs/{id}/export?layer=tracks|telemetry|contacts&format=…: the run's stored
 * tracks (geojson, kml, gpx), telemetry (csv) or contacts (geojson, csv), as
 * engine/runexp.h writes them. Simulated time 0 is the run's start (started_at). */
static void run_export(api *a, const http_req *rq, int64_t id, http_res *res)
{
    const char *layer = http_query(rq, "layer"), *fmt = http_query(rq, "format");
    if (!layer)
        layer = "tracks";
    int tracks = !strcmp(layer, "tracks"), tele = !strcmp(layer, "telemetry"), cont = !strcmp(layer, "contacts");
    if (!tracks && !tele && !cont)
        return reply_error(res, 400, "EINVAL", "layer", "\"%.20s\" is not tracks, telemetry or contacts", layer);
    if (!fmt)
        fmt = tele ? "csv" : "geojson";
    int ok = (tracks && (!strcmp(fmt, "geojson") || !strcmp(fmt, "kml") || !strcmp(fmt, "gpx"))) ||
             (tele && !strcmp(fmt, "csv")) || (cont && (!strcmp(fmt, "geojson") || !strcmp(fmt, "csv")));
    if (!ok)
        return reply_error(res, 400, "EINVAL", "format", "%s: the formats are %s, not \"%.20s\"", layer,
                           tracks ? "geojson, kml or gpx" : tele ? "csv" : "geojson or csv", fmt);
    db_run run;
    shl_err e;
    if (db_run_get(a->d, id, &run, &e) != SHL_OK)
        return reply_shl(res, &e);
    /* the title: the mission's name as the plan has it */
    char title[MSN_NAME] = "";
    db_plan p;
    if (db_plan_get(a->d, run.plan_id, &p, NULL) == SHL_OK) {
        json_t *pj = json_loads(p.plan, 0, NULL);
        const char *nm = json_string_value(json_object_get(json_object_get(pj, "mission"), "name"));
        snprintf(title, sizeof title, "%s", nm ? nm : "");
        json_decref(pj);
        db_plan_free(&p);
    }
    rxp_run r = {.id = id, .title = title, .start_unix_s = iso_unix(run.started_at[0] ? run.started_at : NULL)};
    db_run_free(&run);
    json_t *rows = run_rows(a, id, cont, res);
    if (!rows)
        return;
    shl_err fe;
    shl_err_clear(&fe);
    json_t *j = NULL;
    char *text = NULL;
    const char *type = "application/geo+json";
    if (tracks && !strcmp(fmt, "geojson"))
        j = rxp_tracks_geojson(rows, &r, &fe);
    else if (tracks && !strcmp(fmt, "kml"))
        text = rxp_tracks_kml(rows, &r, &fe), type = "application/vnd.google-earth.kml+xml";
    else if (tracks)
        text = rxp_tracks_gpx(rows, &r, &fe), type = "application/gpx+xml";
    else if (tele)
        text = rxp_telemetry_csv(rows, &fe), type = "text/csv; charset=utf-8";
    else if (!strcmp(fmt, "geojson"))
        j = rxp_contacts_geojson(rows, &r, &fe);
    else
        text = rxp_contacts_csv(rows, &fe), type = "text/csv; charset=utf-8";
    json_decref(rows);
    if (!j && !text)
        /* the store's rows are the server's own: one that does not read is its fault */
        return fe.code == SHL_ENOMEM ? reply_error(res, 503, "ENOMEM", "", "out of memory")
                                     : reply_error(res, 500, shl_code_name(fe.code), fe.field, "%s", fe.msg);
    if (j)
        reply_json(res, 200, j);
    else
        reply_text(res, 200, text, "");
    res->content_type = type;
}

/* The stored gaps of an ended run as text (malloc'd), or NULL after replying: 409 while
 * it flies or when none were stored (it failed, or ended before they were kept). */
static char *run_gaps_text(api *a, int64_t id, http_res *res)
{
    db_run run;
    shl_err e;
    if (db_run_get(a->d, id, &run, &e) != SHL_OK) {
        reply_shl(res, &e);
        return NULL;
    }
    char state[16];
    snprintf(state, sizeof state, "%s", run.state);
    db_run_free(&run);
    char *text = NULL;
    if (db_run_gaps(a->d, id, &text, &e) != SHL_OK) {
        reply_shl(res, &e);
        return NULL;
    }
    if (!text)
        reply_error(res, 409, "ESTATE", "id",
                    !strcmp(state, "queued") || !strcmp(state, "running") || !strcmp(state, "paused")
                        ? "run %lld is %s: its gaps are known when it ends"
                        : "run %lld is %s and has no gaps stored (a failed run, or one from before they were kept)",
                    (long long)id, state);
    return text;
}

/* GET /api/runs/{id}/gaps: the parts of the areas the swaths missed (engine/gaps.h). */
static void run_gaps(api *a, int64_t id, http_res *res)
{
    char *text = run_gaps_text(a, id, res);
    if (text)
        reply_text(res, 200, text, "application/geo+json");
}

/* POST /api/runs/{id}/replan: a new mission whose areas are the run's gaps, everything
 * else (hydrology per area, requirements, objects, fleet, exclusions) the flown plan's
 * mission, named "<name> gaps r<id>" unless the body names it ({"name"}); then planned.
 * 201 {mission_id, plan_id, revision, summary}. A mission that stores but does not plan
 * stays, for the operator to edit: the reply is then the planner's error, with it named. */
static void run_replan(api *a, const http_req *rq, int64_t id, http_res *res)
{
    json_t *body = rq->len ? body_object(rq, res) : json_object();
    if (!body)
        return;
    json_t *nm = json_object_get(body, "name");
    if (nm && (!json_is_string(nm) || json_string_length(nm) == 0 || json_string_length(nm) >= MSN_NAME)) {
        json_decref(body);
        return reply_error(res, 422, "EINVAL", "name", "name must be a string of 1..%d bytes", MSN_NAME - 1);
    }
    db_run run;
    shl_err e;
    if (db_run_get(a->d, id, &run, &e) != SHL_OK) {
        json_decref(body);
        return reply_shl(res, &e);
    }
    int64_t plan_id = run.plan_id;
    db_run_free(&run);
    char *gtext = run_gaps_text(a, id, res);
    char *mtext = gtext ? plan_mission_text(a, plan_id, NULL, res) : NULL;
    json_t *gaps = mtext ? json_loads(gtext, 0, NULL) : NULL, *mission = gaps ? json_loads(mtext, 0, NULL) : NULL;
    free(gtext);
    free(mtext);
    json_t *doc = NULL;
    if (mission) {
        shl_err ge;
        shl_err_clear(&ge);
        doc = gap_splice(mission, gaps, &ge);
        if (!doc && ge.code == SHL_EINVAL)
            reply_error(res, 422, "EINVAL", ge.field,
                        !strcmp(ge.field, "gaps.features") ? "nothing to replan: the swaths saw every area of run %lld"
                                                           : "the gaps of run %lld cannot make a mission: %s",
                        (long long)id, ge.msg);
        else if (!doc)
            reply_error(res, 503, "ENOMEM", "", "out of memory");
    } else if (res->status == 0 || res->status == 200)
        reply_error(res, 503, "ENOMEM", "", "out of memory");
    if (doc) {
        char name[MSN_NAME];
        if (nm)
            snprintf(name, sizeof name, "%s", json_string_value(nm));
        else {
            const char *old = json_string_value(json_object_get(mission, "name"));
            char tail[32];
            int t = snprintf(tail, sizeof tail, " gaps r%lld", (long long)id);
            size_t keep = old ? strlen(old) : 0;
            if (keep + (size_t)t >= sizeof name)
                keep = sizeof name - 1 - (size_t)t;
            while (keep > 0 && old && ((unsigned char)old[keep] & 0xC0) == 0x80)
                keep--; /* at a UTF-8 boundary */
            snprintf(name, sizeof name, "%.*s%s", (int)keep, old ? old : "", tail);
        }
        json_object_set_new(doc, "name", json_string(name));
    }
    char *text = doc ? json_dumps(doc, JSON_COMPACT | JSON_REAL_PRECISION(12)) : NULL;
    json_decref(doc);
    json_decref(gaps);
    json_decref(mission);
    json_decref(body);
    if (doc && !text)
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    if (!text)
        return;
    msn_mission *m = malloc(sizeof *m);
    int64_t mid = 0;
    if (!m)
        reply_error(res, 503, "ENOMEM", "", "out of memory");
    else if (validate_mission(a, text, strlen(text), m, res) && db_mission_create(a->d, m->name, text, &mid, &e) != SHL_OK)
        reply_shl(res, &e);
    free(m);
    free(text);
    if (!mid)
        return;
    plan_create(a, mid, res);
    if (res->status == 201 && res->body) {
        /* the plan's answer, with the mission it made named as such */
        json_t *pj = json_loads(res->body, 0, NULL);
        free(res->body);
        res->body = NULL;
        json_t *out = pj ? json_pack("{s:I,s:O,s:O,s:O}", "mission_id", (json_int_t)mid, "plan_id",
                                     json_object_get(pj, "id"), "revision", json_object_get(pj, "revision"), "summary",
                                     json_object_get(pj, "summary"))
                         : NULL;
        json_decref(pj);
        reply_json(res, out ? 201 : 503, out);
        snprintf(res->location, sizeof res->location, "/api/missions/%lld", (long long)mid);
    }
}

/* ---- relays ------------------------------------------------------------------------------ */

static void relay_post(api *a, const http_req *rq, const char *name, http_res *res)
{
    if (!rly_valid_name(name, RLY_RELAY_NAME_MAX))
        return reply_error(res, 400, "EINVAL", "name", "a relay name is 1..40 of letters, digits, '-', '_', '.'");
    const char *ct = rq->content_type ? rq->content_type : "";
    int json = is_json_type(ct);
    int nmea = !strncasecmp(ct, "text/plain", 10) || !strncasecmp(ct, "application/nmea", 16) ||
               !strncasecmp(ct, "text/nmea", 9);
    if (!json && !nmea)
        return reply_error(res, 415, "EINVAL", "Content-Type",
                           "send application/json frames or NMEA 0183 lines as text/plain");
    rly_batch b = {0};
    shl_err e;
    shl_code rc = json ? rly_parse_json(rq->body, rq->len, &b, &e) : rly_parse_nmea(rq->body, rq->len, &b, &e);
    if (rc) {
        rly_batch_free(&b);
        return reply_error(res, rc == SHL_ERANGE ? 413 : 422, shl_code_name(rc), e.field, "%s", e.msg);
    }
    /* stored and streamed as the UDP and TCP listeners store theirs (listen.h) */
    int stored = 0, sentences = b.sentences, skipped = b.skipped;
    rc = lsn_store_batch(a->d, a->h, name, &b, &stored, &e);
    rly_batch_free(&b);
    if (rc != SHL_OK)
        return reply_shl(res, &e);
    reply_json(res, 202, json_pack("{s:s,s:i,s:i,s:i}", "relay", name, "accepted", stored, "sentences", sentences,
                                   "skipped", skipped));
}

static void relay_get(api *a, const http_req *rq, const char *name, http_res *res)
{
    double from, to, limit;
    if (!query_num(rq, res, "from", 0, 1e12, 0, &from) || !query_num(rq, res, "to", 0, 1e12, 1e12, &to) ||
        !query_num(rq, res, "limit", 1, DB_MAX_LIMIT, DB_MAX_LIMIT, &limit))
        return;
    char *json;
    shl_err e;
    (void)db_flush(a->d, NULL);
    if (db_relay_telemetry_json(a->d, name, from, to, (int)limit, &json, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_text(res, 200, json, "application/json");
}

/* A small non-negative integer (at most 8 digits). */
static int parse_small(const char *s, int *out)
{
    size_t n = strlen(s);
    if (n == 0 || n > 8 || strspn(s, "0123456789") != n)
        return 0;
    *out = atoi(s);
    return 1;
}

/* A 1×1 transparent PNG: what ?blank=1 gets for a tile the chart does not have, so a
 * map outside the chart's cover shows the graticule beneath, not a broken image. */
static const unsigned char BLANK_PNG[] = {
    0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52, 0x00,
    0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x06, 0x00, 0x00, 0x00, 0x1f, 0x15, 0xc4, 0x89, 0x00,
    0x00, 0x00, 0x0b, 0x49, 0x44, 0x41, 0x54, 0x78, 0xda, 0x63, 0x60, 0x00, 0x02, 0x00, 0x00, 0x05, 0x00,
    0x01, 0xe9, 0xfa, 0xdc, 0xd8, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};

static void tile_serve(api *a, const http_req *rq, char segs[][128], http_res *res)
{
    if (!a->tiles)
        return reply_error(res, 404, "ENOTFOUND", "tiles", "this server has no chart (start it with --tiles FILE.mbtiles)");
    char *ys = segs[3];
    size_t yl = strlen(ys);
    if (yl > 4 && (!strcmp(ys + yl - 4, ".png") || !strcmp(ys + yl - 4, ".jpg") || !strcmp(ys + yl - 4, ".pbf")))
        ys[yl - 4] = '\0'; /* {y}.png, as map libraries like to ask */
    int z, x, y;
    if (!parse_small(segs[1], &z) || !parse_small(segs[2], &x) || !parse_small(ys, &y))
        return reply_error(res, 400, "EINVAL", "tile", "expected /tiles/Z/X/Y with integers");
    char *data;
    size_t len;
    const char *type;
    shl_err e;
    if (tile_get(a->tiles, z, x, y, &data, &len, &type, &e) != SHL_OK) {
        const char *blank = http_query(rq, "blank");
        if (e.code == SHL_EINVAL || !blank || strcmp(blank, "1"))
            return reply_error(res, e.code == SHL_EINVAL ? 400 : 404, shl_code_name(e.code), "tile", "%s", e.msg);
        if (!(data = malloc(sizeof BLANK_PNG)))
            return reply_error(res, 503, "ENOMEM", "", "out of memory");
        memcpy(data, BLANK_PNG, sizeof BLANK_PNG);
        len = sizeof BLANK_PNG;
        type = "image/png";
    }
    res->status = 200;
    res->body = data;
    res->len = len;
    res->content_type = type;
}

/* ---- identification from trial logs (issue 8) ---------------------------------------------- */

/* POST /api/identify/{kind}: the CSV log as the body, the CLI's options as the query
 * (the same names, with _ for -); the summary with its series thinned for plotting. */
static void identify_post(api *a, const http_req *rq, const char *kind, http_res *res)
{
    const char *ct = rq->content_type ? rq->content_type : "";
    int geometry = !strcmp(kind, "geometry");
    if (!geometry && strncasecmp(ct, "text/csv", 8) && strncasecmp(ct, "text/plain", 10))
        return reply_error(res, 415, "EINVAL", "Content-Type", "send the trial log as text/csv");
    idf_params p = idf_params_default();
    static const struct {
        const char *key;
        double lo, hi;
        size_t at;
    } nums[] = {
        {"speed", 0.01, 20, offsetof(idf_params, speed)},          {"max_delay", 0, 30, offsetof(idf_params, max_delay)},
        {"settle", 0, 3600, offsetof(idf_params, settle)},         {"stern_moment", 0, 1e6, offsetof(idf_params, stern_moment)},
        {"length", 0.05, 100, offsetof(idf_params, length)},       {"diameter", 0.01, 20, offsetof(idf_params, diameter)},
        {"mass", 0.1, 1e6, offsetof(idf_params, mass)},            {"rho", 900, 1100, offsetof(idf_params, rho)},
        {"from", -1e12, 1e12, offsetof(idf_params, from)},         {"to", -1e12, 1e12, offsetof(idf_params, to)},
        {"current_n", -5, 5, offsetof(idf_params, current_n)},     {"current_e", -5, 5, offsetof(idf_params, current_e)},
    };
    for (size_t i = 0; i < sizeof nums / sizeof nums[0]; i++) {
        double *slot = (double *)((char *)&p + nums[i].at);
        if (!query_num(rq, res, nums[i].key, nums[i].lo, nums[i].hi, *slot, slot))
            return;
    }
    double no_bias;
    if (!query_num(rq, res, "no_bias", 0, 1, 0, &no_bias))
        return;
    p.no_bias = no_bias > 0;
    p.columns = http_query(rq, "columns");
    p.output = http_query(rq, "output");
    p.greybox = http_query(rq, "greybox");
    const char *vname = http_query(rq, "vehicle");
    veh_model *vm = NULL;
    shl_err e;
    if (vname) {
        if (!(vm = malloc(sizeof *vm)))
            return reply_error(res, 503, "ENOMEM", "", "out of memory");
        if (vdir_load_vehicle(a->vehicle_dir, vname, vm, NULL, NULL, &e) != SHL_OK) {
            free(vm);
            return reply_error(res, e.code == SHL_ENOTFOUND || !strcmp(e.field, "vehicle") ? 422 : 500,
                               shl_code_name(e.code), "vehicle", "%s", e.msg);
        }
    }
    json_t *j = idf_fit(kind, &p, rq->body, rq->len, vm, 2000, &e);
    free(vm);
    if (!j)
        return reply_error(res, !strcmp(e.field, "kind") ? 404 : e.code == SHL_ENOMEM ? 503 : 422,
                           shl_code_name(e.code), e.field, "%s", e.msg);
    reply_json(res, 200, j);
}

/* ---- vehicles, health, metrics, description ------------------------------------------------ */

static void vehicles_list(api *a, http_res *res)
{
    static char names[VDIR_MAX_VEHICLES][VDIR_MAX_NAME + 1];
    static __thread veh_model vm;
    char (*mine)[VDIR_MAX_NAME + 1] = malloc(sizeof names);
    if (!mine)
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    int n = vdir_list(a->vehicle_dir, mine, VDIR_MAX_VEHICLES);
    json_t *arr = json_array();
    for (int i = 0; i < n; i++) {
        vfile_info info;
        shl_err e;
        if (vdir_load_vehicle(a->vehicle_dir, mine[i], &vm, &info, NULL, &e) == SHL_OK)
            json_array_append_new(arr, json_pack("{s:s,s:s}", "name", mine[i], "description", info.description));
    }
    free(mine);
    reply_json(res, 200, json_pack("{s:o}", "vehicles", arr));
}

static void vehicle_get(api *a, const char *name, http_res *res)
{
    veh_model *vm = malloc(sizeof *vm);
    if (!vm)
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    vfile_info info;
    shl_err e;
    ctl_autopilot_def ap;
    if (vdir_load_vehicle(a->vehicle_dir, name, vm, &info, &ap, &e) != SHL_OK) {
        free(vm);
        if (e.code == SHL_EINVAL && !strcmp(e.field, "vehicle"))
            return reply_error(res, 404, "ENOTFOUND", "name", "%s", e.msg);
        return reply_shl(res, &e);
    }
    json_t *M = json_array();
    for (int i = 0; i < 36; i++)
        json_array_append_new(M, json_real(vm->M[i]));
    /* limits: what a tele-operation command may ask of the drives */
    const veh_def *d = &vm->def;
    reply_json(res, 200,
               json_pack("{s:s,s:s,s:f,s:f,s:f,s:f,s:f,s:o,s:i,s:i,s:{s:f,s:f,s:f}}", "name", name, "description",
                         info.description, "length_m", d->length_m, "diameter_m", d->diameter_m, "mass_kg", d->mass_kg,
                         "weight_N", vm->W, "buoyancy_N", vm->B, "M", M, "parameters", info.n_params,
                         "parameters_marked", info.n_marked, "limits", "rudder_deg", d->drive[VEH_RUDDER].max_rad * R2D,
                         "stern_deg", d->drive[VEH_STERN].max_rad * R2D, "rpm", d->prop.max_rpm));
    free(vm);
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void health(api *a, http_res *res)
{
    int active, queued;
    rm_counts(a->runs, &active, &queued);
    hub_stats hs;
    hub_get_stats(a->h, &hs);
    reply_json(res, 200, json_pack("{s:s,s:s,s:f,s:i,s:i,s:I}", "status", "ok", "server", "shoald", "uptime_s",
                                   mono_s() - a->started, "runs_active", active, "runs_queued", queued, "ws_clients",
                                   (json_int_t)hs.clients));
}

/* What the browser needs before it asks anything else: where the websocket is, whether
 * there is a chart, whether it must ask for a token, and the limits it will meet. */
static void config(api *a, http_res *res)
{
    int64_t live = 0;
    shl_err e;
    if (db_token_live(a->d, &live, &e) != SHL_OK)
        return reply_shl(res, &e);
    json_t *limits = json_pack(
        "{s:i,s:i,s:i,s:i,s:i,s:i,s:i,s:i,s:i,s:i,s:i,s:i}", "body_bytes", (int)HTTP_MAX_BODY, "json_depth",
        MAX_JSON_DEPTH, "json_values", MAX_JSON_VALUES, "areas", MSN_MAX_AREAS, "exclusions", MSN_MAX_EXCLUSIONS,
        "polygon_vertices", PLY_MAX_POINTS, "polygon_rings", PLY_MAX_RINGS, "runs_at_once", RM_MAX_RUNS,
        "ws_clients_per_token", a->ws_per_token, "ws_clients", HUB_MAX_CLIENTS, "ws_message_bytes", HUB_MAX_INBOUND,
        "requests_per_s", a->limiter ? (int)a->rate_limit : 0);
    reply_json(res, 200,
               json_pack("{s:i,s:s,s:o,s:s,s:b,s:s,s:o}", "ws_port", a->ws_port, "ws_path", "/", "ws_url",
                         a->ws_url[0] ? json_string(a->ws_url) : json_null(), "api", "/api", "tiles", a->tiles != NULL,
                         "auth", live > 0 || !a->open_ok ? "token" : "none", "limits", limits));
}

/* The process's own figures under the names Prometheus' client libraries use, and what
 * shoald was built from: appended to buf (n bytes); the length written. */
static int process_metrics(api *a, char *buf, size_t n)
{
    long pagesz = sysconf(_SC_PAGESIZE);
    unsigned long vm = 0, rss = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (f) {
        if (fscanf(f, "%lu %lu", &vm, &rss) != 2)
            vm = rss = 0;
        fclose(f);
    }
    long fds = 0;
    DIR *d = opendir("/proc/self/fd");
    for (struct dirent *de; d && (de = readdir(d));)
        fds += de->d_name[0] != '.';
    if (d) {
        closedir(d);
        fds--; /* the directory's own descriptor */
    }
    struct rlimit rl;
    double max_fds = getrlimit(RLIMIT_NOFILE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY ? (double)rl.rlim_cur : -1;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double cpu = ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
    int w = snprintf(buf, n,
                     "# HELP process_cpu_seconds_total User and system CPU time spent, s.\n# TYPE process_cpu_seconds_total counter\n"
                     "process_cpu_seconds_total %.3f\n"
                     "# HELP process_resident_memory_bytes Resident memory size.\n# TYPE process_resident_memory_bytes gauge\n"
                     "process_resident_memory_bytes %lu\n"
                     "# HELP process_virtual_memory_bytes Virtual memory size.\n# TYPE process_virtual_memory_bytes gauge\n"
                     "process_virtual_memory_bytes %lu\n"
                     "# HELP process_open_fds Open file descriptors.\n# TYPE process_open_fds gauge\nprocess_open_fds %ld\n"
                     "# HELP process_max_fds The limit of open file descriptors.\n# TYPE process_max_fds gauge\n"
                     "process_max_fds %.0f\n"
                     "# HELP process_start_time_seconds Start of the process, Unix seconds.\n"
                     "# TYPE process_start_time_seconds gauge\nprocess_start_time_seconds %.3f\n"
                     "# HELP shoal_build_info What shoald was built with (the value is always 1).\n"
                     "# TYPE shoal_build_info gauge\n"
                     "shoal_build_info{version=\"1\",libmicrohttpd=\"%s\",libwebsockets=\"%.20s\",sqlite=\"%s\","
                     "jansson=\"%s\",compiler=\"%.40s\"} 1\n",
                     cpu, rss * (unsigned long)pagesz, vm * (unsigned long)pagesz, fds, max_fds, a->started_unix,
                     MHD_get_version(), lws_get_library_version(), sqlite3_libversion(), JANSSON_VERSION, __VERSION__);
    return w > 0 && (size_t)w < n ? w : 0;
}

static void metrics(api *a, http_res *res)
{
    char *out = NULL;
    size_t len = 0, cap = 0;
    http_metrics_text(a->http, &out, &len, &cap);
    hub_stats hs;
    hub_get_stats(a->h, &hs);
    int active, queued;
    rm_counts(a->runs, &active, &queued);
    db_stats_t ds;
    db_stats(a->d, &ds);
    char buf[8192];
    int n = snprintf(buf, sizeof buf,
                     "# HELP shoal_ws_clients Websocket watchers connected.\n# TYPE shoal_ws_clients gauge\n"
                     "shoal_ws_clients %ld\n"
                     "# HELP shoal_ws_messages_sent_total Messages written to watchers.\n# TYPE shoal_ws_messages_sent_total counter\n"
                     "shoal_ws_messages_sent_total %llu\n"
                     "# HELP shoal_ws_frames_dropped_total Frames dropped for watchers that did not keep up.\n"
                     "# TYPE shoal_ws_frames_dropped_total counter\nshoal_ws_frames_dropped_total %llu\n"
                     "# HELP shoal_ws_published_total Messages published by runs and relays.\n"
                     "# TYPE shoal_ws_published_total counter\nshoal_ws_published_total %llu\n"
                     "# HELP shoal_runs_active Runs flying.\n# TYPE shoal_runs_active gauge\nshoal_runs_active %d\n"
                     "# HELP shoal_runs_queued Runs waiting for a worker.\n# TYPE shoal_runs_queued gauge\nshoal_runs_queued %d\n"
                     "# HELP shoal_db_rows_flushed_total Telemetry and event rows committed.\n"
                     "# TYPE shoal_db_rows_flushed_total counter\nshoal_db_rows_flushed_total %llu\n"
                     "# HELP shoal_db_commit_seconds Write transaction latency.\n# TYPE shoal_db_commit_seconds histogram\n",
                     hs.clients, (unsigned long long)hs.sent, (unsigned long long)hs.dropped,
                     (unsigned long long)hs.published, active, queued, (unsigned long long)ds.rows_flushed);
    if (n > 0 && (size_t)n < sizeof buf) {
        for (int b = 0; b < DB_COMMIT_BUCKETS; b++) {
            char le[32];
            if (isfinite(ds.bucket_le[b]))
                snprintf(le, sizeof le, "%g", ds.bucket_le[b]);
            else
                snprintf(le, sizeof le, "+Inf");
            n += snprintf(buf + n, sizeof buf - (size_t)n, "shoal_db_commit_seconds_bucket{le=\"%s\"} %llu\n", le,
                          (unsigned long long)ds.commit_buckets[b]);
        }
        n += snprintf(buf + n, sizeof buf - (size_t)n, "shoal_db_commit_seconds_sum %.6f\nshoal_db_commit_seconds_count %llu\n",
                      ds.commit_seconds_sum, (unsigned long long)ds.writes);
    }
    if (n > 0 && (size_t)n < sizeof buf)
        n += process_metrics(a, buf + n, sizeof buf - (size_t)n);
    lsn_metrics(a->listen, &out, &len, &cap); /* the vehicle listeners' counters */
    size_t add = n > 0 && (size_t)n < sizeof buf ? (size_t)n : 0;
    char *all = realloc(out, len + add + 1);
    if (!all) {
        free(out);
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    }
    memcpy(all + len, buf, add);
    all[len + add] = '\0';
    reply_text(res, 200, all, "text/plain; version=0.0.4; charset=utf-8");
}

/* ---- rehearsals (issue 25) -------------------------------------------------------------- */

static json_t *rehearsal_json(api *a, const db_rehearsal *r)
{
    json_t *j = json_pack("{s:I,s:I,s:I,s:i,s:I,s:s,s:s,s:i,s:s,s:s?,s:s?}", "id", (json_int_t)r->id, "plan_id",
                          (json_int_t)r->plan_id, "mission_id", (json_int_t)r->mission_id, "runs", r->runs,
                          "first_seed", (json_int_t)r->first_seed, "where", r->where, "state", r->state, "done",
                          r->done, "created_at", r->created_at, "started_at", r->started_at[0] ? r->started_at : NULL,
                          "ended_at", r->ended_at[0] ? r->ended_at : NULL);
    json_object_set_new(j, "faults", r->faults ? json_string(r->faults) : json_null());
    json_object_set_new(j, "error", r->error ? json_string(r->error) : json_null());
    json_object_set_new(j, "summary", parsed_or_null(r->summary));
    json_object_set_new(j, "eta_s", json_null());
    json_t *live = a->rehearsals ? rj_live(a->rehearsals, r->id) : NULL;
    if (live && !strcmp(json_string_value(json_object_get(live, "state")), "running")) {
        /* the seeds counted live: a row read mid-store may lag by one */
        json_object_set(j, "done", json_object_get(live, "done"));
        json_object_set(j, "eta_s", json_object_get(live, "eta_s"));
    }
    json_decref(live);
    return j;
}

static void rehearsal_get(api *a, int64_t id, http_res *res)
{
    db_rehearsal r;
    shl_err e;
    if (db_rehearsal_get(a->d, id, &r, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_json(res, 200, rehearsal_json(a, &r));
    db_rehearsal_free(&r);
}

/* A new rehearsal's answer (201): the row, and how to watch it. */
static void rehearsal_created(api *a, int64_t id, http_res *res)
{
    db_rehearsal r;
    shl_err e;
    if (db_rehearsal_get(a->d, id, &r, &e) != SHL_OK)
        return reply_shl(res, &e);
    json_t *j = rehearsal_json(a, &r);
    json_object_set_new(j, "ws", json_pack("{s:i,s:{s:s,s:I}}", "port", a->ws_port, "subscribe", "type", "subscribe",
                                           "rehearsal", (json_int_t)id));
    snprintf(res->location, sizeof res->location, "/api/rehearsals/%lld", (long long)id);
    reply_json(res, 201, j);
    db_rehearsal_free(&r);
}

/* POST /api/plans/{id}/rehearsals {runs, first_seed, faults}: queued for the job thread. */
static void rehearsal_create(api *a, const http_req *rq, int64_t plan_id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    static const char *const keys[] = {"runs", "first_seed", "faults", NULL};
    if (!only_keys(j, keys, res)) {
        json_decref(j);
        return;
    }
    json_t *runs = json_object_get(j, "runs"), *seed = json_object_get(j, "first_seed"),
           *faults = json_object_get(j, "faults");
    if (!json_is_integer(runs) || json_integer_value(runs) < 1 || json_integer_value(runs) > DB_MAX_REHEARSAL_RUNS) {
        json_decref(j);
        return reply_error(res, 422, "EINVAL", "runs", "must be an integer 1..%d (the seeds to fly)",
                           DB_MAX_REHEARSAL_RUNS);
    }
    if (seed && (!json_is_integer(seed) || json_integer_value(seed) < 0)) {
        json_decref(j);
        return reply_error(res, 422, "EINVAL", "first_seed", "must be an integer ≥ 0");
    }
    int nv = 0;
    char *mtext = plan_mission_text(a, plan_id, &nv, res);
    char fs[REP_MAX_FAULT_SPEC + 1];
    int ok = mtext && faults_text(faults, nv, 0, fs, res);
    free(mtext);
    if (!ok) {
        json_decref(j);
        return;
    }
    shl_err e;
    int64_t id;
    if (db_rehearsal_create(a->d, plan_id, (int)json_integer_value(runs), seed ? (uint64_t)json_integer_value(seed) : 1,
                            fs[0] ? fs : NULL, rj_where(a->rehearsals), &id, &e) != SHL_OK) {
        json_decref(j);
        return reply_shl(res, &e);
    }
    json_decref(j);
    if (rj_start(a->rehearsals, id, &e) != SHL_OK) {
        /* the row must not wait as queued for a thread that will never take it */
        (void)db_rehearsal_set_state(a->d, id, "failed", NULL, e.msg, NULL);
        res->retry_after = 30;
        return reply_error(res, 429, "ERANGE", e.field, "%s", e.msg);
    }
    rehearsal_created(a, id, res);
}

/* POST /api/plans/{id}/rehearsals/import: a batch flown elsewhere (`shoal montecarlo
 * --json-runs`), its seeds checked one by one against the plan, stored whole or not at
 * all, and summed up as the server's own jobs are. */
static void rehearsal_import(api *a, const http_req *rq, int64_t plan_id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    static const char *const keys[] = {"mission", "first_seed", "faults", "runs", NULL};
    json_t *list = json_object_get(j, "runs"), *seed = json_object_get(j, "first_seed");
    json_t *faults = json_object_get(j, "faults");
    size_t n = json_array_size(list);
    char field[48] = "";
    shl_err e;
    shl_err_clear(&e);
    /* the plan made once: its vehicle count checks the seeds, its figures the summary's */
    msn_mission *pm = malloc(sizeof *pm);
    pln_plan *pp = malloc(sizeof *pp);
    veh_model *pv = malloc(sizeof *pv);
    grp_summary *out = NULL;
    ctl_autopilot_def pap;
    if (!only_keys(j, keys, res))
        goto out;
    if (!json_is_integer(seed) || json_integer_value(seed) < 0) {
        reply_error(res, 422, "EINVAL", "first_seed", "must be an integer ≥ 0 (the batch's first seed)");
        goto out;
    }
    if (!json_is_array(list) || n < 1 || n > DB_MAX_REHEARSAL_RUNS) {
        reply_error(res, 422, "EINVAL", "runs", "must be a list of 1..%d seed results (shoal montecarlo --json-runs)",
                    DB_MAX_REHEARSAL_RUNS);
        goto out;
    }
    if (faults && !json_is_null(faults) && (!json_is_string(faults) || strlen(json_string_value(faults)) > REP_MAX_FAULT_SPEC)) {
        reply_error(res, 422, "EINVAL", "faults", "must be null or the CLI's fault text (at most %d characters)",
                    REP_MAX_FAULT_SPEC);
        goto out;
    }
    if (!pm || !pp || !pv || !(out = calloc(n, sizeof *out))) {
        reply_error(res, 503, "ENOMEM", "", "out of memory");
        goto out;
    }
    if (rm_load_plan(a->d, a->vehicle_dir, plan_id, pm, pp, pv, &pap, NULL, &e) != SHL_OK) {
        reply_shl(res, &e);
        goto out;
    }
    uint64_t first = (uint64_t)json_integer_value(seed);
    for (size_t i = 0; i < n && !field[0]; i++) {
        uint64_t s;
        if (reh_seed_parse(json_array_get(list, i), &s, &out[i], &e) != SHL_OK)
            snprintf(field, sizeof field, "runs[%zu].%.30s", i, e.field);
        else if (s != first + i)
            snprintf(field, sizeof field, "runs[%zu].seed", i), snprintf(e.msg, sizeof e.msg, "is %llu: seed %llu belongs here (the seeds run on from first_seed)",
                                                                       (unsigned long long)s, (unsigned long long)(first + i));
        else if (out[i].n_vehicles != pp->n_vehicles)
            snprintf(field, sizeof field, "runs[%zu].energy_wh", i), snprintf(e.msg, sizeof e.msg, "has %d vehicles: the plan has %d", out[i].n_vehicles, pp->n_vehicles);
    }
    int64_t id = 0;
    if (field[0]) {
        reply_error(res, 422, "EINVAL", field, "%s", e.msg);
    } else if (db_rehearsal_create(a->d, plan_id, (int)n, first, json_string_value(faults), "import", &id, &e) != SHL_OK) {
        reply_shl(res, &e);
    } else {
        shl_code rc = db_rehearsal_set_state(a->d, id, "running", NULL, NULL, &e);
        for (size_t i = 0; !rc && i < n; i++) {
            char *one = json_dumps(json_array_get(list, i), JSON_COMPACT | JSON_PRESERVE_ORDER);
            rc = one ? db_rehearsal_add_run(a->d, id, first + i, one, &e) : shl_fail(&e, SHL_ENOMEM, "db", "out of memory");
            free(one);
        }
        json_t *sum = rc ? NULL : reh_summary_json(pm->name, pp, (int)n, first, out, 1, 0, 0);
        char *text = sum ? json_dumps(sum, JSON_COMPACT | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(10)) : NULL;
        json_decref(sum);
        if (!rc && !text)
            rc = shl_fail(&e, SHL_ENOMEM, "db", "out of memory");
        if (!rc)
            rc = db_rehearsal_set_state(a->d, id, "finished", text, NULL, &e);
        free(text);
        if (rc) {
            /* nothing half-imported stays behind */
            shl_err de;
            (void)db_rehearsal_set_state(a->d, id, "failed", NULL, e.msg, &de);
            (void)db_rehearsal_delete(a->d, id, &de);
            reply_shl(res, &e);
        } else {
            rehearsal_created(a, id, res);
        }
    }
out:
    free(out);
    free(pm);
    free(pp);
    free(pv);
    json_decref(j);
}

/* GET /api/rehearsals/{id}/runs: the stored seeds' results, in seed order. */
static void rehearsal_runs(api *a, const http_req *rq, int64_t id, http_res *res)
{
    int64_t off;
    int lim;
    double l;
    if (!query_num(rq, res, "offset", 0, 9e15, 0, &l))
        return;
    off = (int64_t)l;
    if (!query_num(rq, res, "limit", 1, DB_MAX_REHEARSAL_RUNS, DB_MAX_REHEARSAL_RUNS, &l))
        return;
    lim = (int)l;
    char *json = NULL;
    shl_err e;
    if (db_rehearsal_runs(a->d, id, off, lim, &json, &e) != SHL_OK)
        return reply_shl(res, &e);
    /* the stored text as it is: every bit of each figure, as `--json-runs` writes it */
    size_t n = strlen(json) + 96;
    char *body = malloc(n);
    if (!body) {
        free(json);
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    }
    snprintf(body, n, "{\"rehearsal\":%lld,\"offset\":%lld,\"results\":%s}", (long long)id, (long long)off, json);
    free(json);
    reply_text(res, 200, body, "application/json");
}

static void rehearsal_stop(api *a, int64_t id, http_res *res)
{
    db_rehearsal r;
    shl_err e;
    if (db_rehearsal_get(a->d, id, &r, &e) != SHL_OK)
        return reply_shl(res, &e);
    db_rehearsal_free(&r);
    if (rj_stop(a->rehearsals, id, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_json(res, 200, json_pack("{s:I,s:s}", "id", (json_int_t)id, "requested", "stop"));
}

static void rehearsal_delete(api *a, int64_t id, http_res *res)
{
    shl_err e;
    if (db_rehearsal_delete(a->d, id, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_json(res, 200, json_pack("{s:I,s:b}", "id", (json_int_t)id, "deleted", 1));
}

/* ---- routing ---------------------------------------------------------------------------- */

/* The API as a table (apidoc.h): what routing answers 405 from and checks access with,
 * and what /api/openapi.json describes. */
typedef api_route route;

#define PAGE "offset:i:0:9007199254740991;limit:i:1:1000"
#define SPAN "from:n:0:1e12;to:n:0:1e12"
#define IDENT_Q                                                                                                   \
    "vehicle:s;speed:n:0.01:20;max_delay:n:0:30;settle:n:0:3600;stern_moment:n:0:1e6;length:n:0.05:100;"          \
    "diameter:n:0.01:20;mass:n:0.1:1e6;rho:n:900:1100;from:n:-1e12:1e12;to:n:-1e12:1e12;current_n:n:-5:5;"        \
    "current_e:n:-5:5;no_bias:b;columns:s;output:s;greybox:s"

static const route ROUTES[] = {
    {"GET", "/api/health", "Liveness and counts", 'P', NULL, NULL, 200, "Health", ""},
    {"GET", "/api/config", "Where the telemetry websocket listens; whether there is a chart (tiles); whether tokens are needed (auth); the limits", 'P', NULL, NULL, 200, "Config", ""},
    {"GET", "/api/whoami", "The role and name of the token the request carries, and the client address the server sees (behind a trusted proxy: the forwarded one)", 0, NULL, NULL, 200, "WhoAmI", ""},
    {"GET", "/api/vehicles", "The vehicle files", 0, NULL, NULL, 200, "VehicleList", ""},
    {"GET", "/api/vehicles/{name}", "A vehicle's model data", 0, NULL, NULL, 200, "Vehicle", "404"},
    {"GET", "/api/missions", "Missions, newest first", 0, PAGE, NULL, 200, "MissionList", "400"},
    {"POST", "/api/missions", "Store a mission document (validated; 422 lists every problem)", 0, NULL, "Mission", 201, "MissionSaved", "400 413 415 422"},
    {"GET", "/api/missions/{id}", "A mission with its current document (revision: an earlier one)", 0, "revision:i:1:9007199254740991", NULL, 200, "MissionWithDocument", "400 404"},
    {"GET", "/api/missions/{id}/revisions", "The mission's revisions, newest first", 0, PAGE, NULL, 200, "RevisionList", "400 404"},
    {"PUT", "/api/missions/{id}", "A new revision (If-Match: the revision it changes, or ?revision=)", 0, "revision:i:1:9007199254740991", "Mission", 200, "MissionSaved", "400 404 409 413 415 422"},
    {"DELETE", "/api/missions/{id}", "Delete a mission with its plans and runs", 0, NULL, NULL, 200, "Deleted", "400 404 409"},
    {"GET", "/api/missions/{id}/plans", "The mission's plans", 0, PAGE, NULL, 200, "PlanList", "400 404"},
    {"POST", "/api/missions/{id}/plans", "Run the planners on the current revision", 0, NULL, NULL, 201, "PlanCreated", "400 404 422"},
    {"GET", "/api/plans/{id}", "A plan (legs, summary and the mission it was made from)", 0, NULL, NULL, 200, "Plan", "400 404"},
    {"GET", "/api/plans/{id}/export", "The plan as geojson (layer), kml, csv or qgc (vehicle 1..N or all: a zip; firmware, fence)", 0, "format:e:geojson|kml|csv|qgc;layer:e:all|polygons|lines;vehicle:s;firmware:e:ardusub|generic;fence:e:areas", NULL, 200, "export", "400 404 422"},
    {"POST", "/api/plans/{id}/upload", "Send a vehicle's plan (the .plan export's items) and the keep-outs as a fence to a real vehicle over the MAVLink mission protocol: {vehicle, target: {sysid, compid}}; waits up to 10 s for its answer (202 while still going)", 0, NULL, "UploadRequest", 200, "UploadState", "400 404 409 413 415 422 502"},
    {"POST", "/api/plans/{id}/runs", "Fly the plan: {seed, time_scale, rate_hz, faults}", 0, NULL, "RunRequest", 201, "RunCreated", "400 404 413 415 422"},
    {"GET", "/api/plans/{id}/rehearsals", "The plan's rehearsals, newest first", 0, PAGE, NULL, 200, "RehearsalList", "400 404"},
    {"POST", "/api/plans/{id}/rehearsals", "Rehearse the plan: {runs, first_seed, faults} — a Monte Carlo batch queued for the server's rehearsal threads (or mpirun)", 0, NULL, "RehearsalRequest", 201, "Rehearsal", "400 404 413 415 422"},
    {"POST", "/api/plans/{id}/rehearsals/import", "A batch flown elsewhere: the file `shoal montecarlo --json-runs` writes", 0, NULL, "RehearsalImport", 201, "Rehearsal", "400 404 413 415 422"},
    {"GET", "/api/rehearsals/{id}", "A rehearsal's state, progress (done of runs, ETA) and, once finished, the montecarlo summary", 0, NULL, NULL, 200, "Rehearsal", "400 404"},
    {"GET", "/api/rehearsals/{id}/runs", "The rehearsal's stored per-seed results, in seed order", 0, "offset:i:0:9007199254740991;limit:i:1:10000", NULL, 200, "RehearsalRuns", "400 404"},
    {"POST", "/api/rehearsals/{id}/stop", "Stop a queued or flying rehearsal (the seeds already flown stay)", 0, NULL, NULL, 200, "Requested", "400 404 409"},
    {"DELETE", "/api/rehearsals/{id}", "Delete a rehearsal that has ended, with its results", 0, NULL, NULL, 200, "Deleted", "400 404 409"},
    {"GET", "/api/runs", "Runs, newest first", 0, PAGE, NULL, 200, "RunList", "400"},
    {"GET", "/api/runs/{id}", "A run's state and figures", 0, NULL, NULL, 200, "Run", "400 404"},
    {"POST", "/api/runs/{id}/pause", "Pause a flying run", 0, NULL, NULL, 200, "Requested", "400 404 409"},
    {"POST", "/api/runs/{id}/resume", "Resume a paused run", 0, NULL, NULL, 200, "Requested", "400 404 409"},
    {"POST", "/api/runs/{id}/stop", "End a run where it is", 0, NULL, NULL, 200, "Requested", "400 404 409"},
    {"POST", "/api/runs/{id}/commands",
     "An operator command sent over the modelled links (202): {command: abort|hold|resume}, {command: return|auto, "
     "vehicle}, {command: gains, vehicle, gains}, {command: teleop, vehicle, rudder_deg, stern_deg, rpm}, {command: "
     "waypoints, vehicle, waypoints: [{lon, lat, depth_m}]}", 0, NULL, "Command", 202, "CommandAccepted", "400 404 409 413 415 422"},
    {"POST", "/api/runs/{id}/faults", "Faults into a flying run now (202): {faults: \"KIND:VEHICLE,…\"} or a list of such strings or {kind, vehicle}; KIND thruster|comms|nav|battery, VEHICLE 1-based", 0, NULL, "LiveFaults", 202, "FaultsInjected", "400 404 409 413 415 422"},
    {"GET", "/api/runs/{id}/vehicles/{v}/gains", "The autopilot gains a vehicle of a flying run flies now", 0, NULL, NULL, 200, "VehicleGains", "400 404 409"},
    {"GET", "/api/runs/{id}/events", "The run's events after seq", 0, "after:i:0:9007199254740991;limit:i:1:1000", NULL, 200, "Events", "400 404"},
    {"GET", "/api/runs/{id}/telemetry", "Stored frames (from ≤ t_s < to; one vehicle or all)", 0, SPAN ";vehicle:i:1:16;limit:i:1:1000", NULL, 200, "Telemetry", "400 404"},
    {"GET", "/api/runs/{id}/summary", "The run's summary (final once it ended)", 0, NULL, NULL, 200, "RunSummary", "400 404 409"},
    {"GET", "/api/runs/{id}/contacts", "Contacts the vehicles reported (from ≤ t_s < to)", 0, SPAN ";limit:i:1:1000", NULL, 200, "Contacts", "400 404"},
    {"GET", "/api/runs/{id}/export", "The run's tracks (geojson, kml, gpx), telemetry (csv) or contacts (geojson, csv): vehicles 1..N, z = −depth", 0, "layer:e:tracks|telemetry|contacts;format:e:geojson|kml|gpx|csv", NULL, 200, "runexport", "400 404 413"},
    {"GET", "/api/runs/{id}/gaps", "The parts of the areas the run's swaths did not see, as mission areas (GeoJSON; once the run has ended)", 0, NULL, NULL, 200, "RunGaps", "400 404 409"},
    {"POST", "/api/runs/{id}/replan", "A new mission whose areas are the run's gaps (the rest as flown), planned: {name} optional", 0, NULL, "ReplanRequest", 201, "ReplanCreated", "400 404 409 413 415 422"},
    {"GET", "/api/relays", "Relays heard from", 0, NULL, NULL, 200, "RelayList", ""},
    {"GET", "/api/relays/{name}/telemetry", "A relay's stored fixes (from ≤ t_s < to)", 0, SPAN ";limit:i:1:1000", NULL, 200, "Telemetry", "400 404"},
    {"POST", "/api/relays/{name}/telemetry", "Relayed fixes: JSON frames or NMEA 0183 lines (GGA RMC HDT VTG DPT DBT)", 0, NULL, "relay", 202, "RelayAccepted", "400 413 415 422"},
    /* a computation that stores nothing: a viewer may run it */
    {"POST", "/api/import/areas", "Search areas from GeoJSON or KML (body as text): area features for a mission and what was skipped, with the reason", 'V', NULL, "areas", 200, "ImportedAreas", "400 413 415 422"},
    {"POST", "/api/identify/{kind}", "Identify from a trial log (text/csv body); the CLI's options as the query (_ for -)", 'V', IDENT_Q, "csv", 200, "Identification", "400 404 413 415 422"},
    {"GET", "/api/openapi.json", "This description", 0, NULL, NULL, 200, "OpenAPI", ""},
    {"GET", "/tiles/{z}/{x}/{y}", "A chart tile (XYZ) from the server's MBTiles file (--tiles); blank=1: a transparent tile where the chart has none", 0, "blank:b", NULL, 200, "tile", "400 404"},
    {"GET", "/metrics", "Prometheus metrics", 0, NULL, NULL, 200, "text", ""},
};

/* ---- access --------------------------------------------------------------------------- */

auth_role api_authenticate(api *a, const char *token, db_token *who, shl_err *e)
{
    char prefix[AUTH_PREFIX_LEN + 1], hash[AUTH_HASH_HEX + 1];
    int shaped = token && auth_token_digest(token, prefix, hash);
    db_token cand[DB_TOKEN_CANDIDATES];
    int n = 0;
    int64_t live = 0;
    if (db_token_find(a->d, shaped ? prefix : NULL, cand, &n, &live, e) != SHL_OK)
        return AUTH_NONE;
    if (live == 0 && a->open_ok)
        return AUTH_OPEN;
    /* every candidate is compared, whether or not an earlier one matched */
    int hit = -1;
    for (int i = 0; i < n; i++)
        if (auth_equal(cand[i].hash, hash, AUTH_HASH_HEX) && hit < 0)
            hit = i;
    if (hit >= 0) {
        if (who)
            *who = cand[hit];
        return auth_role_parse(cand[hit].role);
    }
    if (live == 0)
        shl_fail(e, SHL_EINVAL, "token",
                 "this server listens beyond loopback and holds no live token: create one with `shoald token create`");
    else if (!token)
        shl_fail(e, SHL_EINVAL, "token", "this server needs an access token: send Authorization: Bearer TOKEN");
    else if (!shaped)
        shl_fail(e, SHL_EINVAL, "token", "not an access token (shoal_ and 48 hex digits)");
    else
        shl_fail(e, SHL_EINVAL, "token", "unknown or revoked access token");
    return AUTH_NONE;
}

/* The rate limit, then who asks (401), then whether that role may (403): 1 when the
 * request may go on (*role and *who filled), else 0 with the reply made. */
static int gate(api *a, const http_req *rq, http_res *res, char need, auth_role *role, db_token *who)
{
    const char *token = auth_bearer(http_header(rq, "Authorization"));
    if (!token)
        token = http_query(rq, "access_token");
    shl_err e;
    shl_err_clear(&e);
    *role = need == 'P' ? AUTH_OPEN : api_authenticate(a, token, who, &e);
    if (who->id)
        snprintf(res->who, sizeof res->who, "%s", who->name); /* the access log's: the name, never the token */
    /* health and metrics are what monitoring polls, often from one address for many
     * checks: never limited, so a client over its limit cannot make shoald look down */
    int exempt = !strcmp(rq->path, "/api/health") || !strcmp(rq->path, "/metrics");
    if (a->limiter && !exempt) {
        /* a known token is one client wherever it comes from; others are their address
         * (the client's behind a trusted proxy: http.h) */
        char key[64];
        if (who->id)
            snprintf(key, sizeof key, "t%lld", (long long)who->id);
        else
            snprintf(key, sizeof key, "a%s", rq->peer);
        double retry = 0;
        if (!auth_limiter_take(a->limiter, key, mono_s(), &retry)) {
            /* whole seconds, at least 1: what Retry-After can say, and the message says the same */
            int secs = (int)ceil(retry);
            if (secs < 1)
                secs = 1;
            res->retry_after = secs;
            reply_error(res, 429, "ERANGE", "rate", "more than %g requests a second from this client: retry in %d s",
                        a->rate_limit, secs);
            return 0;
        }
    }
    if (*role == AUTH_NONE) {
        if (!strcmp(e.field, "db")) {
            reply_shl(res, &e);
            return 0;
        }
        snprintf(res->www_authenticate, sizeof res->www_authenticate, "Bearer realm=\"shoal\"%s",
                 token ? ", error=\"invalid_token\"" : "");
        reply_error(res, 401, "EAUTH", "token", "%s", e.msg);
        return 0;
    }
    if (need == 'O' && *role == AUTH_VIEWER) {
        reply_error(res, 403, "EPERM", "token", "token \"%s\" is a viewer's: %s needs an operator's", who->name,
                    rq->method);
        return 0;
    }
    return 1;
}

static int matches(const char *tmpl, char segs[][128], int n)
{
    char t[128];
    snprintf(t, sizeof t, "%s", tmpl);
    char *save = NULL;
    int i = 0;
    for (char *tok = strtok_r(t, "/", &save); tok; tok = strtok_r(NULL, "/", &save), i++)
        if (i >= n || (tok[0] != '{' && strcmp(tok, segs[i])))
            return 0;
    return i == n;
}

static void openapi(http_res *res)
{
    reply_json(res, 200, apidoc_openapi(ROUTES, sizeof ROUTES / sizeof ROUTES[0]));
}

void api_handle(void *ctx, const http_req *rq, http_res *res)
{
    api *a = ctx;
    char segs[MAX_SEGMENTS][128];
    int n = 0;
    const char *p = rq->path;
    while (*p) {
        while (*p == '/')
            p++;
        if (!*p)
            break;
        size_t len = strcspn(p, "/");
        if (n == MAX_SEGMENTS || len >= sizeof segs[0]) {
            snprintf(res->route, sizeof res->route, "unmatched");
            return reply_error(res, 404, "ENOTFOUND", "path", "no such route");
        }
        memcpy(segs[n], p, len);
        segs[n++][len] = '\0';
        p += len;
    }
    /* which route templates match the path, and with which method */
    const route *hit = NULL;
    char allow[64] = "";
    for (size_t i = 0; i < sizeof ROUTES / sizeof ROUTES[0]; i++)
        if (matches(ROUTES[i].path, segs, n)) {
            if (!strcmp(ROUTES[i].method, rq->method) || (!strcmp(rq->method, "HEAD") && !strcmp(ROUTES[i].method, "GET")))
                hit = &ROUTES[i];
            snprintf(allow + strlen(allow), sizeof allow - strlen(allow), "%s%s", allow[0] ? ", " : "", ROUTES[i].method);
        }
    /* who asks, before anything about the route is told: an unknown path answers 401
     * like a known one, so routes cannot be probed without a token */
    /* the metrics' and the access log's route: the template, refused or not; "unmatched"
     * for a path no route takes (its own text would let clients mint label values) */
    if (hit)
        snprintf(res->route, sizeof res->route, "%s %s", hit->method, hit->path);
    else
        snprintf(res->route, sizeof res->route, "unmatched");
    char need = hit ? (hit->need ? hit->need : (!strcmp(hit->method, "GET") ? 'V' : 'O')) : 'V';
    db_token who;
    memset(&who, 0, sizeof who);
    auth_role role = AUTH_OPEN;
    if (!gate(a, rq, res, need, &role, &who))
        return;
    if (!hit) {
        if (allow[0]) {
            snprintf(res->allow, sizeof res->allow, "%s", allow);
            return reply_error(res, 405, "EINVAL", "method", "%s is not allowed here (%s)", rq->method, allow);
        }
        return reply_error(res, 404, "ENOTFOUND", "path", "no such route: %.200s", rq->path);
    }
    int64_t id = 0;
    if (strstr(hit->path, "{id}") && !parse_id(segs[2], &id))
        return reply_error(res, 400, "EINVAL", "id", "\"%.40s\" is not an id (a positive integer)", segs[2]);
    const char *path = hit->path, *method = hit->method;
    int64_t off;
    int lim;
    char *json = NULL;
    int64_t total = 0;
    shl_err e;
    if (!strcmp(path, "/api/health"))
        health(a, res);
    else if (!strcmp(path, "/api/whoami"))
        reply_json(res, 200, json_pack("{s:s,s:s?,s:I,s:s}", "role", auth_role_name(role), "name", who.id ? who.name : NULL,
                                       "token_id", (json_int_t)who.id, "client", rq->peer));
    else if (!strcmp(path, "/api/config"))
        /* tiles: the UI offers the chart layer only when there is one */
        config(a, res);
    else if (!strcmp(path, "/api/vehicles"))
        vehicles_list(a, res);
    else if (!strcmp(path, "/api/vehicles/{name}"))
        vehicle_get(a, segs[2], res);
    else if (!strcmp(path, "/api/missions") && !strcmp(method, "GET")) {
        if (paging(rq, res, &off, &lim)) {
            if (db_mission_list(a->d, off, lim, &json, &total, &e) != SHL_OK)
                reply_shl(res, &e);
            else
                list_reply(res, json, total, off, lim, "missions");
        }
    } else if (!strcmp(path, "/api/missions"))
        mission_create(a, rq, res);
    else if (!strcmp(path, "/api/missions/{id}") && !strcmp(method, "GET"))
        mission_get(a, rq, id, res);
    else if (!strcmp(path, "/api/missions/{id}/revisions")) {
        if (paging(rq, res, &off, &lim)) {
            if (db_mission_revision_list(a->d, id, off, lim, &json, &total, &e) != SHL_OK)
                reply_shl(res, &e);
            else
                list_reply(res, json, total, off, lim, "revisions");
        }
    }
    else if (!strcmp(path, "/api/missions/{id}") && !strcmp(method, "PUT"))
        mission_put(a, rq, id, res);
    else if (!strcmp(path, "/api/missions/{id}")) {
        shl_code drc = db_mission_delete(a->d, id, &e);
        /* after the write: an answer read before it and kept after is refused (cache.h) */
        if (a->answers)
            cache_drop_group(a->answers, id); /* with its plans */
        if (drc != SHL_OK)
            reply_shl(res, &e);
        else
            reply_json(res, 200, json_pack("{s:I,s:b}", "id", (json_int_t)id, "deleted", 1));
    } else if (!strcmp(path, "/api/missions/{id}/plans") && !strcmp(method, "GET")) {
        db_mission m;
        if (db_mission_get(a->d, id, &m, &e) != SHL_OK)
            reply_shl(res, &e);
        else {
            db_mission_free(&m);
            if (paging(rq, res, &off, &lim)) {
                if (db_plan_list_for_mission(a->d, id, off, lim, &json, &total, &e) != SHL_OK)
                    reply_shl(res, &e);
                else
                    list_reply(res, json, total, off, lim, "plans");
            }
        }
    } else if (!strcmp(path, "/api/missions/{id}/plans"))
        plan_create(a, id, res);
    else if (!strcmp(path, "/api/plans/{id}"))
        plan_get(a, rq, id, res);
    else if (!strcmp(path, "/api/plans/{id}/export"))
        plan_export(a, rq, id, res);
    else if (!strcmp(path, "/api/plans/{id}/runs"))
        run_create(a, rq, id, res);
    else if (!strcmp(path, "/api/plans/{id}/rehearsals") && !strcmp(method, "GET")) {
        if (paging(rq, res, &off, &lim)) {
            if (db_rehearsal_list_for_plan(a->d, id, off, lim, &json, &total, &e) != SHL_OK)
                reply_shl(res, &e);
            else
                list_reply(res, json, total, off, lim, "rehearsals");
        }
    } else if (!strcmp(path, "/api/plans/{id}/rehearsals"))
        rehearsal_create(a, rq, id, res);
    else if (!strcmp(path, "/api/plans/{id}/rehearsals/import"))
        rehearsal_import(a, rq, id, res);
    else if (!strcmp(path, "/api/rehearsals/{id}") && !strcmp(method, "GET"))
        rehearsal_get(a, id, res);
    else if (!strcmp(path, "/api/rehearsals/{id}"))
        rehearsal_delete(a, id, res);
    else if (!strcmp(path, "/api/rehearsals/{id}/runs"))
        rehearsal_runs(a, rq, id, res);
    else if (!strcmp(path, "/api/rehearsals/{id}/stop"))
        rehearsal_stop(a, id, res);
    else if (!strcmp(path, "/api/plans/{id}/upload"))
        plan_upload(a, rq, id, res);
    else if (!strcmp(path, "/api/runs")) {
        if (paging(rq, res, &off, &lim)) {
            if (db_run_list(a->d, off, lim, &json, &total, &e) != SHL_OK)
                reply_shl(res, &e);
            else
                list_reply(res, json, total, off, lim, "runs");
        }
    } else if (!strcmp(path, "/api/runs/{id}"))
        run_get(a, id, res);
    else if (!strcmp(path, "/api/runs/{id}/pause") || !strcmp(path, "/api/runs/{id}/resume") ||
             !strcmp(path, "/api/runs/{id}/stop"))
        run_control(a, id, segs[3], res);
    else if (!strcmp(path, "/api/runs/{id}/commands"))
        run_command_post(a, rq, id, res);
    else if (!strcmp(path, "/api/runs/{id}/faults"))
        run_faults_post(a, rq, id, res);
    else if (!strcmp(path, "/api/runs/{id}/vehicles/{v}/gains"))
        run_gains_get(a, id, segs[4], res);
    else if (!strcmp(path, "/api/runs/{id}/events"))
        run_events(a, rq, id, res);
    else if (!strcmp(path, "/api/runs/{id}/telemetry"))
        run_telemetry(a, rq, id, res);
    else if (!strcmp(path, "/api/runs/{id}/summary"))
        run_summary(a, id, res);
    else if (!strcmp(path, "/api/runs/{id}/contacts"))
        run_contacts(a, rq, id, res);
    else if (!strcmp(path, "/api/runs/{id}/export"))
        run_export(a, rq, id, res);
    else if (!strcmp(path, "/api/runs/{id}/gaps"))
        run_gaps(a, id, res);
    else if (!strcmp(path, "/api/runs/{id}/replan"))
        run_replan(a, rq, id, res);
    else if (!strcmp(path, "/api/relays")) {
        if (db_relay_list(a->d, &json, &e) != SHL_OK)
            reply_shl(res, &e);
        else
            reply_json(res, 200, json_pack("{s:o}", "relays", parsed_or_null(json))), free(json);
    } else if (!strcmp(path, "/api/relays/{name}/telemetry") && !strcmp(method, "POST"))
        relay_post(a, rq, segs[2], res);
    else if (!strcmp(path, "/api/relays/{name}/telemetry"))
        relay_get(a, rq, segs[2], res);
    else if (!strcmp(path, "/tiles/{z}/{x}/{y}"))
        tile_serve(a, rq, segs, res);
    else if (!strcmp(path, "/api/identify/{kind}"))
        identify_post(a, rq, segs[2], res);
    else if (!strcmp(path, "/api/import/areas"))
        import_areas_post(rq, res);
    else if (!strcmp(path, "/api/openapi.json"))
        openapi(res);
    else if (!strcmp(path, "/metrics"))
        metrics(a, res);
    else
        reply_error(res, 404, "ENOTFOUND", "path", "no such route");
}
