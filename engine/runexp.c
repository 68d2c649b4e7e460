/* SPDX-License-Identifier: MIT
 * runexp.c — a run's tracks, telemetry and contacts in interchange formats (see
 * runexp.h): the store's rows checked once into per-vehicle position lists, then
 * written as GeoJSON, KML, GPX or CSV. Text formats are built in one growing buffer. */
#include "runexp.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---- a growing text ---------------------------------------------------------------- */

typedef struct sbuf {
    char *s;
    size_t n, cap;
    int oom;
} sbuf;

static void sb_printf(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void sb_printf(sbuf *b, const char *fmt, ...)
{
    if (b->oom)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int w = vsnprintf(b->s ? b->s + b->n : NULL, b->s ? b->cap - b->n : 0, fmt, ap);
        va_end(ap);
        if (w < 0) {
            b->oom = 1;
            return;
        }
        if (b->s && b->n + (size_t)w < b->cap) {
            b->n += (size_t)w;
            return;
        }
        size_t cap = b->cap ? b->cap : 4096;
        while (cap <= b->n + (size_t)w)
            cap *= 2;
        char *t = realloc(b->s, cap);
        if (!t) {
            b->oom = 1;
            return;
        }
        b->s = t;
        b->cap = cap;
    }
}

/* XML character data or attribute text, escaped. */
static void sb_xml(sbuf *b, const char *s)
{
    for (; s && *s; s++)
        switch (*s) {
        case '&': sb_printf(b, "&amp;"); break;
        case '<': sb_printf(b, "&lt;"); break;
        case '>': sb_printf(b, "&gt;"); break;
        case '"': sb_printf(b, "&quot;"); break;
        default:
            /* control characters are not allowed in XML 1.0: a space instead */
            sb_printf(b, "%c", (unsigned char)*s < 0x20 && *s != '\t' && *s != '\n' ? ' ' : *s);
        }
}

/* A CSV field (RFC 4180): quoted when it holds a comma, a quote or a line break. */
static void sb_csv(sbuf *b, const char *s)
{
    if (!s)
        return;
    if (!strpbrk(s, ",\"\r\n")) {
        sb_printf(b, "%s", s);
        return;
    }
    sb_printf(b, "\"");
    for (; *s; s++) {
        if (*s == '"')
            sb_printf(b, "\"\"");
        else
            sb_printf(b, "%c", *s);
    }
    sb_printf(b, "\"");
}

static char *sb_done(sbuf *b, shl_err *e)
{
    if (b->oom || !b->s) {
        free(b->s);
        shl_fail(e, SHL_ENOMEM, "", "out of memory");
        return NULL;
    }
    return b->s;
}

/* ---- the rows, checked ----------------------------------------------------------------- */

typedef struct fix {
    double t, lon, lat, depth;
} fix;

typedef struct tracks {
    fix *f[RXP_MAX_VEHICLES];
    int n[RXP_MAX_VEHICLES];
} tracks;

static void tracks_free(tracks *t)
{
    for (int v = 0; v < RXP_MAX_VEHICLES; v++)
        free(t->f[v]);
}

static shl_code check_rows(const json_t *rows, shl_err *e)
{
    if (!json_is_array(rows))
        return shl_fail(e, SHL_EINVAL, "rows", "must be an array of stored rows");
    if ((long)json_array_size(rows) > RXP_MAX_ROWS)
        return shl_fail(e, SHL_ERANGE, "rows", "%zu rows: at most %ld", json_array_size(rows), RXP_MAX_ROWS);
    return SHL_OK;
}

/* A number member of o: 1 and *out, or 0 (absent or not a number). */
static int num(const json_t *o, const char *key, double *out)
{
    json_t *x = json_object_get(o, key);
    if (!json_is_number(x))
        return 0;
    *out = json_number_value(x);
    return isfinite(*out);
}

/* Row i's vehicle (1..RXP_MAX_VEHICLES) and time, or an error naming the field. */
static shl_code row_head(const json_t *row, size_t i, int *vehicle, double *t, shl_err *e)
{
    double v;
    if (!json_is_object(row))
        return shl_fail(e, SHL_EINVAL, "rows", "rows[%zu] is not an object", i);
    if (!num(row, "t_s", t) || *t < 0)
        return shl_fail(e, SHL_EINVAL, "rows", "rows[%zu].t_s must be a time ≥ 0 s", i);
    if (!num(row, "vehicle", &v) || v != floor(v) || v < 1 || v > RXP_MAX_VEHICLES)
        return shl_fail(e, SHL_EINVAL, "rows", "rows[%zu].vehicle must be 1..%d", i, RXP_MAX_VEHICLES);
    *vehicle = (int)v;
    return SHL_OK;
}

static shl_code lonlat_ok(double lon, double lat, size_t i, const char *what, shl_err *e)
{
    if (lon < -180 || lon > 180 || lat < -90 || lat > 90)
        return shl_fail(e, SHL_EINVAL, "rows", "rows[%zu].%s: (%g, %g) is not a WGS84 lon/lat", i, what, lon, lat);
    return SHL_OK;
}

/* The telemetry rows into one time-ordered position list per vehicle (the store's
 * order is t_s, then vehicle: each vehicle's rows stay in time order). */
static shl_code tracks_of(const json_t *rows, tracks *t, shl_err *e)
{
    memset(t, 0, sizeof *t);
    shl_code rc = check_rows(rows, e);
    if (rc)
        return rc;
    size_t n = json_array_size(rows);
    int cap[RXP_MAX_VEHICLES] = {0};
    for (size_t i = 0; i < n; i++) {
        const json_t *row = json_array_get(rows, i), *b;
        int v;
        fix f;
        if ((rc = row_head(row, i, &v, &f.t, e)))
            break;
        b = json_object_get(row, "body");
        if (!json_is_object(b)) {
            rc = shl_fail(e, SHL_EINVAL, "rows", "rows[%zu].body is not a vehicle's frame", i);
            break;
        }
        const char *mode = json_string_value(json_object_get(b, "mode"));
        if (mode && !strcmp(mode, "deck"))
            continue; /* before launch: not yet a track */
        if (!num(b, "lon", &f.lon) || !num(b, "lat", &f.lat)) {
            rc = shl_fail(e, SHL_EINVAL, "rows", "rows[%zu].body.lon/lat: a position is needed", i);
            break;
        }
        if ((rc = lonlat_ok(f.lon, f.lat, i, "body", e)))
            break;
        if (!num(b, "depth_m", &f.depth))
            f.depth = 0;
        int k = v - 1;
        if (t->n[k] == cap[k]) {
            int c = cap[k] ? 2 * cap[k] : 256;
            fix *g = realloc(t->f[k], (size_t)c * sizeof *g);
            if (!g) {
                rc = shl_fail(e, SHL_ENOMEM, "", "out of memory");
                break;
            }
            t->f[k] = g;
            cap[k] = c;
        }
        if (t->n[k] && f.t < t->f[k][t->n[k] - 1].t) {
            rc = shl_fail(e, SHL_EINVAL, "rows", "rows[%zu].t_s goes back in time for vehicle %d", i, v);
            break;
        }
        t->f[k][t->n[k]++] = f;
    }
    if (rc)
        tracks_free(t);
    return rc;
}

/* ISO 8601 UTC of start + t, or "" when the start is not known. */
static void iso_time(const rxp_run *r, double t, char out[96])
{
    out[0] = '\0';
    if (!r || !(r->start_unix_s >= 0))
        return;
    double s = r->start_unix_s + t;
    time_t whole = (time_t)floor(s);
    struct tm tm;
    if (!gmtime_r(&whole, &tm))
        return;
    int ms = (int)floor((s - floor(s)) * 1000 + 0.5);
    if (ms > 999)
        ms = 999;
    if (ms < 0)
        ms = 0;
    snprintf(out, 96, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday, tm.tm_hour,
             tm.tm_min, tm.tm_sec, ms);
}

static const char *title_of(const rxp_run *r) { return r && r->title && r->title[0] ? r->title : "run"; }

/* ---- tracks ---------------------------------------------------------------------------- */

json_t *rxp_tracks_geojson(const json_t *rows, const rxp_run *r, shl_err *e)
{
    tracks t;
    if (tracks_of(rows, &t, e))
        return NULL;
    json_t *feats = json_array();
    json_t *fc = json_pack("{s:s,s:o}", "type", "FeatureCollection", "features", feats);
    int oom = !fc;
    for (int k = 0; k < RXP_MAX_VEHICLES && !oom; k++) {
        if (t.n[k] < 2)
            continue;
        json_t *coords = json_array();
        for (int i = 0; i < t.n[k] && coords; i++) {
            const fix *f = &t.f[k][i];
            /* 1e-7° is about 1 cm; depths to the cm */
            json_t *p = json_pack("[f,f,f]", round(f->lon * 1e7) / 1e7, round(f->lat * 1e7) / 1e7,
                                  round(-f->depth * 100) / 100 + 0.0);
            if (!p || json_array_append_new(coords, p)) {
                json_decref(coords);
                coords = NULL;
            }
        }
        json_t *feat = coords ? json_pack("{s:s,s:{s:s,s:I,s:i,s:i,s:f,s:f},s:{s:s,s:o}}", "type", "Feature",
                                          "properties", "kind", "track", "run", (json_int_t)(r ? r->id : 0), "vehicle",
                                          k + 1, "points", t.n[k], "t_start_s", t.f[k][0].t, "t_end_s",
                                          t.f[k][t.n[k] - 1].t, "geometry", "type", "LineString", "coordinates", coords)
                              : NULL;
        oom = !feat || json_array_append_new(feats, feat);
    }
    tracks_free(&t);
    if (oom) {
        json_decref(fc);
        shl_fail(e, SHL_ENOMEM, "", "out of memory");
        return NULL;
    }
    return fc;
}

/* KML colours are aabbggrr; the post's first vehicle colours (web/js/map.js) so the
 * tracks look alike in Google Earth and on the post. */
static const char *const KML_COLOURS[8] = {"ffb4771f", "ff2827d6", "ff2ca02c", "ffbd6794",
                                           "ff0e7fff", "ffcfbe17", "ff4b568c", "ffc277e3"};

char *rxp_tracks_kml(const json_t *rows, const rxp_run *r, shl_err *e)
{
    tracks t;
    if (tracks_of(rows, &t, e))
        return NULL;
    sbuf b = {0};
    sb_printf(&b, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n"
                  "<Document>\n<name>");
    sb_xml(&b, title_of(r));
    sb_printf(&b, " — run %lld tracks</name>\n", (long long)(r ? r->id : 0));
    for (int k = 0; k < 8; k++)
        sb_printf(&b, "<Style id=\"v%d\"><LineStyle><color>%s</color><width>2</width></LineStyle></Style>\n", k + 1,
                  KML_COLOURS[k]);
    for (int k = 0; k < RXP_MAX_VEHICLES; k++) {
        if (t.n[k] < 2)
            continue;
        char t0[96], t1[96];
        iso_time(r, t.f[k][0].t, t0);
        iso_time(r, t.f[k][t.n[k] - 1].t, t1);
        sb_printf(&b, "<Placemark>\n<name>Vehicle %d</name>\n<description>run %lld, %d positions, t %.0f–%.0f s</description>\n",
                  k + 1, (long long)(r ? r->id : 0), t.n[k], t.f[k][0].t, t.f[k][t.n[k] - 1].t);
        if (t0[0])
            sb_printf(&b, "<TimeSpan><begin>%s</begin><end>%s</end></TimeSpan>\n", t0, t1);
        sb_printf(&b, "<styleUrl>#v%d</styleUrl>\n<LineString><altitudeMode>absolute</altitudeMode><coordinates>\n",
                  k % 8 + 1);
        for (int i = 0; i < t.n[k]; i++)
            sb_printf(&b, "%.7f,%.7f,%.2f\n", t.f[k][i].lon, t.f[k][i].lat, -t.f[k][i].depth + 0.0);
        sb_printf(&b, "</coordinates></LineString>\n</Placemark>\n");
    }
    sb_printf(&b, "</Document>\n</kml>\n");
    tracks_free(&t);
    return sb_done(&b, e);
}

char *rxp_tracks_gpx(const json_t *rows, const rxp_run *r, shl_err *e)
{
    tracks t;
    if (tracks_of(rows, &t, e))
        return NULL;
    sbuf b = {0};
    sb_printf(&b, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
                  "<gpx version=\"1.1\" creator=\"shoal\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n<metadata><name>");
    sb_xml(&b, title_of(r));
    sb_printf(&b, " — run %lld</name>", (long long)(r ? r->id : 0));
    char t0[96];
    iso_time(r, 0, t0);
    if (t0[0])
        sb_printf(&b, "<time>%s</time>", t0);
    sb_printf(&b, "</metadata>\n");
    for (int k = 0; k < RXP_MAX_VEHICLES; k++) {
        if (t.n[k] < 2)
            continue;
        sb_printf(&b, "<trk><name>Vehicle %d</name><number>%d</number><trkseg>\n", k + 1, k + 1);
        for (int i = 0; i < t.n[k]; i++) {
            const fix *f = &t.f[k][i];
            char ts[96];
            iso_time(r, f->t, ts);
            /* <ele> is metres above the surface (GPX 1.1 elevation): −depth */
            sb_printf(&b, "<trkpt lat=\"%.7f\" lon=\"%.7f\"><ele>%.2f</ele>", f->lat, f->lon, -f->depth + 0.0);
            if (ts[0])
                sb_printf(&b, "<time>%s</time>", ts);
            sb_printf(&b, "</trkpt>\n");
        }
        sb_printf(&b, "</trkseg></trk>\n");
    }
    sb_printf(&b, "</gpx>\n");
    tracks_free(&t);
    return sb_done(&b, e);
}

/* ---- telemetry ------------------------------------------------------------------------- */

/* The columns after t_s and vehicle: the body's key and the decimals it is written with
 * (−1: a string or boolean, as it is). */
static const struct {
    const char *key;
    int dec;
} COLS[] = {
    {"mode", -1},        {"lon", 7},        {"lat", 7},         {"depth_m", 2},     {"altitude_m", 2},
    {"heading_deg", 2},  {"pitch_deg", 2},  {"roll_deg", 2},    {"u_mps", 3},       {"sog_mps", 3},
    {"rpm", 0},          {"rudder_deg", 2}, {"stern_deg", 2},   {"battery_wh", 1},  {"energy_wh", 1},
    {"threat", -1},      {"threat_value", 3}, {"comm_ok", -1},  {"leader_age_s", 1}, {"swath_m", 1},
    {"tau_s", 1},        {"est_lon", 7},    {"est_lat", 7},     {"est_depth_m", 2},
};

char *rxp_telemetry_csv(const json_t *rows, shl_err *e)
{
    if (check_rows(rows, e))
        return NULL;
    sbuf b = {0};
    sb_printf(&b, "t_s,vehicle");
    for (size_t c = 0; c < sizeof COLS / sizeof COLS[0]; c++)
        sb_printf(&b, ",%s", COLS[c].key);
    sb_printf(&b, "\n");
    for (size_t i = 0; i < json_array_size(rows); i++) {
        const json_t *row = json_array_get(rows, i);
        int v;
        double t;
        if (row_head(row, i, &v, &t, e)) {
            free(b.s);
            return NULL;
        }
        const json_t *body = json_object_get(row, "body");
        sb_printf(&b, "%.2f,%d", t, v);
        for (size_t c = 0; c < sizeof COLS / sizeof COLS[0]; c++) {
            json_t *x = json_object_get(body, COLS[c].key);
            sb_printf(&b, ",");
            if (json_is_string(x))
                sb_csv(&b, json_string_value(x));
            else if (json_is_boolean(x))
                sb_printf(&b, "%d", json_is_true(x));
            else if (json_is_number(x) && isfinite(json_number_value(x)))
                sb_printf(&b, "%.*f", COLS[c].dec < 0 ? 3 : COLS[c].dec, json_number_value(x));
        }
        sb_printf(&b, "\n");
    }
    return sb_done(&b, e);
}

/* ---- contacts -------------------------------------------------------------------------- */

/* Contact i checked: vehicle, time, position, class and whether documented. */
static shl_code contact_of(const json_t *row, size_t i, int *v, double *t, double *lon, double *lat, const char **obj,
                           int *doc, shl_err *e)
{
    shl_code rc = row_head(row, i, v, t, e);
    if (rc)
        return rc;
    if (!num(row, "lon", lon) || !num(row, "lat", lat))
        return shl_fail(e, SHL_EINVAL, "rows", "rows[%zu].lon/lat: a position is needed", i);
    if ((rc = lonlat_ok(*lon, *lat, i, "lon/lat", e)))
        return rc;
    *obj = json_string_value(json_object_get(row, "object"));
    if (!*obj)
        *obj = "false alarm";
    json_t *d = json_object_get(row, "documented");
    *doc = json_is_true(d) || (json_is_integer(d) && json_integer_value(d) != 0);
    return SHL_OK;
}

json_t *rxp_contacts_geojson(const json_t *rows, const rxp_run *r, shl_err *e)
{
    if (check_rows(rows, e))
        return NULL;
    json_t *feats = json_array();
    json_t *fc = json_pack("{s:s,s:o}", "type", "FeatureCollection", "features", feats);
    if (!fc) {
        shl_fail(e, SHL_ENOMEM, "", "out of memory");
        return NULL;
    }
    for (size_t i = 0; i < json_array_size(rows); i++) {
        int v, doc;
        double t, lon, lat;
        const char *obj;
        if (contact_of(json_array_get(rows, i), i, &v, &t, &lon, &lat, &obj, &doc, e)) {
            json_decref(fc);
            return NULL;
        }
        json_t *f = json_pack("{s:s,s:{s:s,s:I,s:f,s:i,s:s,s:b,s:b},s:{s:s,s:[f,f]}}", "type", "Feature", "properties",
                              "kind", "contact", "run", (json_int_t)(r ? r->id : 0), "t_s", t, "vehicle", v, "object",
                              obj, "documented", doc, "false_alarm", !strcmp(obj, "false alarm"), "geometry", "type",
                              "Point", "coordinates", round(lon * 1e7) / 1e7, round(lat * 1e7) / 1e7);
        if (!f || json_array_append_new(feats, f)) {
            json_decref(fc);
            shl_fail(e, SHL_ENOMEM, "", "out of memory");
            return NULL;
        }
    }
    return fc;
}

char *rxp_contacts_csv(const json_t *rows, shl_err *e)
{
    if (check_rows(rows, e))
        return NULL;
    sbuf b = {0};
    sb_printf(&b, "t_s,vehicle,lon,lat,object,documented\n");
    for (size_t i = 0; i < json_array_size(rows); i++) {
        int v, doc;
        double t, lon, lat;
        const char *obj;
        if (contact_of(json_array_get(rows, i), i, &v, &t, &lon, &lat, &obj, &doc, e)) {
            free(b.s);
            return NULL;
        }
        sb_printf(&b, "%.2f,%d,%.7f,%.7f,", t, v, lon, lat);
        sb_csv(&b, obj);
        sb_printf(&b, ",%d\n", doc);
    }
    return sb_done(&b, e);
}
