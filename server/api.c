/* SPDX-License-Identifier: MIT
 * api.c — the REST API's routes and handlers (see api.h). Handlers validate first and
 * write last, so a request that fails leaves the store as it was; planning and plan
 * exports rebuild the plan from its mission (the planner is deterministic) rather
 * than keep multi-megabyte plan structs. */
#define _GNU_SOURCE
#include "api.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../engine/mission.h"
#include "../engine/plan.h"
#include "export.h"
#include "relay.h"
#include "report.h"
#include "vdir.h"

#define MAX_SEGMENTS 8
#define MAX_JSON_DEPTH 64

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
        status = 503; /* the storage's trouble, not the request's */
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

/* Nesting depth of a JSON text, counted before jansson builds anything. */
static int json_depth(const char *s, size_t n)
{
    int depth = 0, max = 0, in_str = 0;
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
            if (++depth > max)
                max = depth;
        } else if (c == '}' || c == ']') {
            depth--;
        }
    }
    return max;
}

/* The body as a JSON object, or NULL after replying 415 / 400. */
static json_t *body_object(const http_req *rq, http_res *res)
{
    if (!is_json_type(rq->content_type)) {
        reply_error(res, 415, "EINVAL", "Content-Type", "send the body as application/json");
        return NULL;
    }
    if (json_depth(rq->body, rq->len) > MAX_JSON_DEPTH) {
        reply_error(res, 400, "EINVAL", "body", "JSON nested deeper than %d", MAX_JSON_DEPTH);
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

static json_t *mission_json(const db_mission *m)
{
    return json_pack("{s:I,s:s,s:I,s:s,s:s,s:o}", "id", (json_int_t)m->id, "name", m->name, "revision",
                     (json_int_t)m->revision, "created_at", m->created_at, "updated_at", m->updated_at, "document",
                     parsed_or_null(m->document));
}

static void mission_get(api *a, int64_t id, http_res *res)
{
    db_mission m;
    shl_err e;
    if (db_mission_get(a->d, id, &m, &e) != SHL_OK) {
        reply_shl(res, &e);
        return;
    }
    /* the stored document was validated JSON when it went in: spliced in as it is,
     * not parsed and printed again on every read */
    json_t *head = mission_json(&m);
    json_object_del(head, "document");
    char *h = json_dumps(head, JSON_COMPACT);
    json_decref(head);
    size_t hn = h ? strlen(h) : 0, dn = strlen(m.document);
    char *body = h ? malloc(hn + dn + 16) : NULL;
    if (!body) {
        free(h);
        db_mission_free(&m);
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    }
    memcpy(body, h, hn - 1); /* without its closing brace */
    int w = (int)(hn - 1);
    w += sprintf(body + w, ",\"document\":");
    memcpy(body + w, m.document, dn);
    w += (int)dn;
    body[w++] = '}';
    body[w] = '\0';
    free(h);
    db_mission_free(&m);
    reply_text(res, 200, body, "application/json");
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
        if (db_mission_update(a->d, id, m->name, rq->body, (int64_t)if_rev, &rev, &e) != SHL_OK)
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

static void plan_get(api *a, int64_t id, http_res *res)
{
    db_plan p;
    shl_err e;
    if (db_plan_get(a->d, id, &p, &e) != SHL_OK)
        return reply_shl(res, &e);
    reply_json(res, 200, json_pack("{s:I,s:I,s:I,s:s,s:o}", "id", (json_int_t)p.id, "mission_id", (json_int_t)p.mission_id,
                                   "revision", (json_int_t)p.mission_revision, "created_at", p.created_at, "plan",
                                   parsed_or_null(p.plan)));
    db_plan_free(&p);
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

static void plan_export(api *a, const http_req *rq, int64_t id, http_res *res)
{
    const char *fmt = http_query(rq, "format");
    if (!fmt)
        fmt = "geojson";
    if (strcmp(fmt, "geojson") && strcmp(fmt, "kml") && strcmp(fmt, "csv") && strcmp(fmt, "qgc"))
        return reply_error(res, 400, "EINVAL", "format", "\"%.20s\" is not geojson, kml, csv or qgc", fmt);
    char *mtext = plan_mission_text(a, id, NULL, res);
    if (!mtext)
        return;
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    if (m && p && plan_text(a, mtext, m, p, res)) {
        if (!strcmp(fmt, "geojson")) {
            reply_json(res, 200, exp_plan_geojson(m, p));
            res->content_type = "application/geo+json";
        } else if (!strcmp(fmt, "kml")) {
            reply_text(res, 200, exp_plan_kml(m, p), "application/vnd.google-earth.kml+xml");
        } else if (!strcmp(fmt, "csv")) {
            reply_text(res, 200, exp_plan_csv(m, p), "text/csv; charset=utf-8");
        } else {
            double v;
            if (query_num(rq, res, "vehicle", 1, p->n_vehicles, 1, &v))
                reply_json(res, 200, exp_plan_qgc(m, p, (int)v - 1));
        }
    } else if (!m || !p) {
        reply_error(res, 503, "ENOMEM", "", "out of memory");
    }
    free(m);
    free(p);
    free(mtext);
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

static void run_create(api *a, const http_req *rq, int64_t plan_id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    static const char *const keys[] = {"seed", "time_scale", "rate_hz", "faults", NULL};
    const char *key;
    json_t *val;
    json_object_foreach(j, key, val)
    {
        int known = 0;
        for (int i = 0; keys[i]; i++)
            known |= !strcmp(key, keys[i]);
        if (!known) {
            char k[64];
            snprintf(k, sizeof k, "%s", key); /* key dies with j */
            json_decref(j);
            return reply_error(res, 422, "EINVAL", k, "unknown field (seed, time_scale, rate_hz, faults)");
        }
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
    else if (faults && !json_is_string(faults) && !json_is_null(faults))
        bad = "faults", why = "must be a string KIND:VEHICLE@T_S,… (e.g. \"thruster:2@1800\")";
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
    const char *fs = faults && json_is_string(faults) ? json_string_value(faults) : NULL;
    shl_err e;
    if (fs && fs[0]) {
        grp_def d = grp_def_default(1);
        if (rep_parse_faults(fs, nv, &d, &e) != SHL_OK) {
            json_decref(j);
            return reply_shl(res, &e);
        }
    }
    uint64_t sd = seed ? (uint64_t)json_integer_value(seed) : 1;
    double tsv = ts ? json_number_value(ts) : 0, rv = rate ? json_number_value(rate) : 5;
    int64_t id;
    if (db_run_create(a->d, plan_id, sd, tsv, rv, fs && fs[0] ? fs : NULL, &id, &e) != SHL_OK ||
        rm_start(a->runs, id, &e) != SHL_OK) {
        json_decref(j);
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
    json_t *j = json_pack("{s:I,s:I,s:I,s:I,s:f,s:f,s:s,s:s,s:s,s:s}", "id", (json_int_t)r->id, "plan_id",
                          (json_int_t)r->plan_id, "mission_id", (json_int_t)r->mission_id, "seed", (json_int_t)r->seed,
                          "time_scale", r->time_scale, "rate_hz", r->rate_hz, "state", r->state, "created_at",
                          r->created_at, "started_at", r->started_at, "ended_at", r->ended_at);
    json_object_set_new(j, "faults", r->faults ? json_string(r->faults) : json_null());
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

static void run_command_post(api *a, const http_req *rq, int64_t id, http_res *res)
{
    json_t *j = body_object(rq, res);
    if (!j)
        return;
    const char *cmd = json_string_value(json_object_get(j, "command"));
    json_t *veh = json_object_get(j, "vehicle");
    int kind = cmd ? grp_command_from_name(cmd) : -1;
    int vehicle = json_is_integer(veh) ? (int)json_integer_value(veh) : 0;
    json_decref(j);
    if (kind < 0)
        return reply_error(res, 422, "EINVAL", "command", "must be abort, hold, resume or return");
    if (kind == GRP_CMD_RETURN && vehicle < 1)
        return reply_error(res, 422, "EINVAL", "vehicle", "return needs the vehicle number (1 is the leader)");
    shl_err e;
    if (!run_exists(a, id, res))
        return;
    if (rm_command(a->runs, id, (grp_command_kind)kind, vehicle - 1, &e) != SHL_OK)
        return reply_shl(res, &e);
    /* accepted: it reaches the leader after the links' delays (watch for the event) */
    reply_json(res, 202, json_pack("{s:I,s:s,s:i}", "run", (json_int_t)id, "command",
                                   grp_command_name((grp_command_kind)kind), "vehicle", vehicle));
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
    /* a time of day alone is dated by the clock here: the day whose such time is
     * nearest to now */
    time_t now = time(NULL);
    double day0 = floor((double)now / 86400) * 86400;
    char topic[HUB_TOPIC];
    snprintf(topic, sizeof topic, "relay:%.40s", name); /* rly_valid_name: at most 40 */
    int stored = 0;
    for (int i = 0; i < b.n; i++) {
        rly_fix *f = &b.fix[i];
        if (!(f->has & RLY_HAS_VEHICLE)) {
            snprintf(f->vehicle, sizeof f->vehicle, "%.32s", name);
            f->has |= RLY_HAS_VEHICLE;
        }
        double t = f->t_s;
        if (!(f->has & RLY_HAS_TIME)) {
            t = day0 + f->tod_s;
            if (t > (double)now + 43200)
                t -= 86400;
            else if (t < (double)now - 43200)
                t += 86400;
        }
        json_t *fj = rly_fix_json(f);
        char *ft = fj ? json_dumps(fj, JSON_COMPACT | JSON_REAL_PRECISION(15)) : NULL;
        json_decref(fj);
        if (!ft)
            continue;
        if (db_batch_telemetry(a->d, 0, name, t, 0, ft, &e) == SHL_OK)
            stored++;
        size_t n = strlen(ft) + 128;
        char *msg = malloc(n);
        if (msg) {
            int w = snprintf(msg, n, "{\"type\":\"frame\",\"relay\":\"%s\",\"t_s\":%.3f,\"vehicles\":[%s]}", name, t, ft);
            hub_publish(a->h, topic, msg, (size_t)w, 1, 0);
            free(msg);
        }
        free(ft);
    }
    int sentences = b.sentences, skipped = b.skipped;
    rly_batch_free(&b);
    if (db_relay_touch(a->d, name, stored, &e) != SHL_OK)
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

static void tile_serve(api *a, char segs[][128], http_res *res)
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
    if (tile_get(a->tiles, z, x, y, &data, &len, &type, &e) != SHL_OK)
        return reply_error(res, e.code == SHL_EINVAL ? 400 : 404, shl_code_name(e.code), "tile", "%s", e.msg);
    res->status = 200;
    res->body = data;
    res->len = len;
    res->content_type = type;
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
    reply_json(res, 200,
               json_pack("{s:s,s:s,s:f,s:f,s:f,s:f,s:f,s:o,s:i,s:i}", "name", name, "description", info.description,
                         "length_m", vm->def.length_m, "diameter_m", vm->def.diameter_m, "mass_kg", vm->def.mass_kg,
                         "weight_N", vm->W, "buoyancy_N", vm->B, "M", M, "parameters", info.n_params,
                         "parameters_marked", info.n_marked));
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
    char buf[4096];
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
    size_t add = n > 0 ? (size_t)n : 0;
    char *all = realloc(out, len + add + 1);
    if (!all) {
        free(out);
        return reply_error(res, 503, "ENOMEM", "", "out of memory");
    }
    memcpy(all + len, buf, add);
    all[len + add] = '\0';
    reply_text(res, 200, all, "text/plain; version=0.0.4; charset=utf-8");
}

/* ---- routing ---------------------------------------------------------------------------- */

typedef struct route {
    const char *method, *path, *summary;
} route;

/* The API as a table: what /api/openapi.json describes and what routing answers 405 from. */
static const route ROUTES[] = {
    {"GET", "/api/health", "Liveness and counts"},
    {"GET", "/api/config", "Where the telemetry websocket listens"},
    {"GET", "/api/vehicles", "The vehicle files"},
    {"GET", "/api/vehicles/{name}", "A vehicle's model data"},
    {"GET", "/api/missions", "Missions, newest first (offset, limit)"},
    {"POST", "/api/missions", "Store a mission document (validated; 422 lists every problem)"},
    {"GET", "/api/missions/{id}", "A mission with its current document"},
    {"PUT", "/api/missions/{id}", "A new revision (If-Match: revision for optimistic concurrency)"},
    {"DELETE", "/api/missions/{id}", "Delete a mission with its plans and runs"},
    {"GET", "/api/missions/{id}/plans", "The mission's plans"},
    {"POST", "/api/missions/{id}/plans", "Run the planners on the current revision"},
    {"GET", "/api/plans/{id}", "A plan (legs, summary and the mission it was made from)"},
    {"GET", "/api/plans/{id}/export", "The plan as geojson, kml, csv or qgc (format, vehicle)"},
    {"POST", "/api/plans/{id}/runs", "Fly the plan: {seed, time_scale, rate_hz, faults}"},
    {"GET", "/api/runs", "Runs, newest first (offset, limit)"},
    {"GET", "/api/runs/{id}", "A run's state and figures"},
    {"POST", "/api/runs/{id}/pause", "Pause a flying run"},
    {"POST", "/api/runs/{id}/resume", "Resume a paused run"},
    {"POST", "/api/runs/{id}/stop", "End a run where it is"},
    {"POST", "/api/runs/{id}/commands", "An operator command {command: abort|hold|resume|return, vehicle} sent over the modelled links"},
    {"GET", "/api/runs/{id}/events", "The run's events (after, limit)"},
    {"GET", "/api/runs/{id}/telemetry", "Stored frames (from, to, vehicle, limit)"},
    {"GET", "/api/runs/{id}/summary", "The run's summary (final once it ended)"},
    {"GET", "/api/runs/{id}/contacts", "Contacts the vehicles reported (from, to, limit)"},
    {"GET", "/api/relays", "Relays heard from"},
    {"GET", "/api/relays/{name}/telemetry", "A relay's stored fixes (from, to, limit)"},
    {"POST", "/api/relays/{name}/telemetry", "Relayed fixes: JSON frames or NMEA 0183 lines (GGA RMC HDT VTG DPT DBT)"},
    {"GET", "/api/openapi.json", "This description"},
    {"GET", "/tiles/{z}/{x}/{y}", "A chart tile (XYZ) from the server's MBTiles file (--tiles)"},
    {"GET", "/metrics", "Prometheus metrics"},
};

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

static void openapi(api *a, http_res *res)
{
    json_t *paths = json_object();
    for (size_t i = 0; i < sizeof ROUTES / sizeof ROUTES[0]; i++) {
        json_t *p = json_object_get(paths, ROUTES[i].path);
        if (!p) {
            p = json_object();
            json_object_set_new(paths, ROUTES[i].path, p);
        }
        char m[8];
        snprintf(m, sizeof m, "%s", ROUTES[i].method);
        for (char *c = m; *c; c++)
            *c = (char)(*c - 'A' + 'a');
        json_t *params = json_array();
        if (strstr(ROUTES[i].path, "{id}"))
            json_array_append_new(params, json_pack("{s:s,s:s,s:b,s:{s:s}}", "name", "id", "in", "path", "required", 1,
                                                    "schema", "type", "integer"));
        if (strstr(ROUTES[i].path, "{name}"))
            json_array_append_new(params, json_pack("{s:s,s:s,s:b,s:{s:s}}", "name", "name", "in", "path", "required", 1,
                                                    "schema", "type", "string"));
        json_t *op = json_pack("{s:s,s:o,s:{s:{s:s},s:{s:s,s:{s:{s:{s:s}}}}}}", "summary", ROUTES[i].summary,
                               "parameters", params, "responses", "2XX", "description", "success", "default",
                               "description", "an error", "content", "application/json", "schema", "$ref",
                               "#/components/schemas/Error");
        json_t *body = NULL;
        if (!strcmp(ROUTES[i].path, "/api/missions") || !strcmp(ROUTES[i].path, "/api/missions/{id}"))
            body = json_pack("{s:{s:{s:{s:s}}}}", "content", "application/json", "schema", "$ref",
                             "#/components/schemas/Mission");
        else if (!strcmp(ROUTES[i].path, "/api/plans/{id}/runs"))
            body = json_pack("{s:{s:{s:{s:s}}}}", "content", "application/json", "schema", "$ref",
                             "#/components/schemas/RunRequest");
        else if (!strcmp(ROUTES[i].path, "/api/relays/{name}/telemetry") && !strcmp(ROUTES[i].method, "POST"))
            body = json_pack("{s:{s:{s:{s:s}},s:{s:{s:s,s:s}}}}", "content", "application/json", "schema", "$ref",
                             "#/components/schemas/RelayFrames", "text/plain", "schema", "type", "string",
                             "description", "NMEA 0183 lines with checksums: GGA RMC HDT VTG DPT DBT");
        if (body && strcmp(ROUTES[i].method, "GET") && strcmp(ROUTES[i].method, "DELETE"))
            json_object_set_new(op, "requestBody", body);
        else
            json_decref(body);
        json_object_set_new(p, m, op);
    }
    json_t *schemas = json_pack(
        "{s:{s:s,s:{s:{s:s,s:{s:{s:s},s:{s:s},s:{s:s}}}}},"
        "s:{s:s,s:s,s:[s,s,s,s,s,s,s,s]},"
        "s:{s:s,s:b,s:{s:{s:s,s:i},s:{s:s,s:i,s:f},s:{s:s,s:f,s:f},s:{s:s,s:s}}},"
        "s:{s:s,s:s}}",
        "Error", "type", "object", "properties", "error", "type", "object", "properties", "code", "type", "string",
        "message", "type", "string", "field", "type", "string",
        "Mission", "type", "object", "description",
        "The mission document (README, engine/mission.c): areas as a GeoJSON FeatureCollection, transit hydrology, "
        "objects, requirements and fleet",
        "required", "name", "origin", "launch", "areas", "transit_hydrology", "objects", "requirements", "fleet",
        "RunRequest", "type", "object", "additionalProperties", 0, "properties", "seed", "type", "integer", "minimum", 0,
        "time_scale", "type", "number", "minimum", 0, "maximum", 1e6, "rate_hz", "type", "number", "minimum", 0.0,
        "maximum", 100.0, "faults", "type", "string", "example", "thruster:2@1800,comms:1@600",
        "RelayFrames", "type", "object", "description",
        "one frame {vehicle, t, lat, lon, depth_m, altitude_m, heading_deg, speed_mps, course_deg} or {\"frames\": [...]}");

    json_t *doc = json_pack(
        "{s:s,s:{s:s,s:s,s:s},s:o,s:{s:{s:s,s:s}}}", "openapi", "3.0.3", "info", "title", "Shoal", "version", "1",
        "description",
        "Planning, simulating and monitoring underwater search missions. Errors are {\"error\": {\"code\", "
        "\"message\", \"field\"}}; bodies are JSON up to 4 MiB. Telemetry streams over a websocket on the port "
        "GET /api/config gives: send {\"type\":\"subscribe\",\"run\":ID} or {\"type\":\"subscribe\",\"relay\":NAME}; "
        "the server sends JSON objects of type hello, subscribed, frame, event, status, summary or error. A watcher "
        "that does not keep up loses its oldest frames (never events, status or summaries).",
        "paths", paths, "x-websocket", "subscribe", "send", "{\"type\":\"subscribe\",\"run\":ID}", "messages",
        "hello, subscribed, frame, event, status, summary, error");
    json_object_set_new(doc, "components", json_pack("{s:o}", "schemas", schemas));
    (void)a;
    reply_json(res, 200, doc);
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
        if (n == MAX_SEGMENTS || len >= sizeof segs[0])
            return reply_error(res, 404, "ENOTFOUND", "path", "no such route");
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
    if (!hit) {
        if (allow[0]) {
            snprintf(res->allow, sizeof res->allow, "%s", allow);
            snprintf(res->route, sizeof res->route, "405");
            return reply_error(res, 405, "EINVAL", "method", "%s is not allowed here (%s)", rq->method, allow);
        }
        snprintf(res->route, sizeof res->route, "404");
        return reply_error(res, 404, "ENOTFOUND", "path", "no such route: %.200s", rq->path);
    }
    snprintf(res->route, sizeof res->route, "%s %s", hit->method, hit->path);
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
    else if (!strcmp(path, "/api/config"))
        reply_json(res, 200, json_pack("{s:i,s:s,s:o,s:s}", "ws_port", a->ws_port, "ws_path", "/", "ws_url",
                                       a->ws_url[0] ? json_string(a->ws_url) : json_null(), "api", "/api"));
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
        mission_get(a, id, res);
    else if (!strcmp(path, "/api/missions/{id}") && !strcmp(method, "PUT"))
        mission_put(a, rq, id, res);
    else if (!strcmp(path, "/api/missions/{id}")) {
        if (db_mission_delete(a->d, id, &e) != SHL_OK)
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
        plan_get(a, id, res);
    else if (!strcmp(path, "/api/plans/{id}/export"))
        plan_export(a, rq, id, res);
    else if (!strcmp(path, "/api/plans/{id}/runs"))
        run_create(a, rq, id, res);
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
    else if (!strcmp(path, "/api/runs/{id}/events"))
        run_events(a, rq, id, res);
    else if (!strcmp(path, "/api/runs/{id}/telemetry"))
        run_telemetry(a, rq, id, res);
    else if (!strcmp(path, "/api/runs/{id}/summary"))
        run_summary(a, id, res);
    else if (!strcmp(path, "/api/runs/{id}/contacts"))
        run_contacts(a, rq, id, res);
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
        tile_serve(a, segs, res);
    else if (!strcmp(path, "/api/openapi.json"))
        openapi(a, res);
    else if (!strcmp(path, "/metrics"))
        metrics(a, res);
    else
        reply_error(res, 404, "ENOTFOUND", "path", "no such route");
}
