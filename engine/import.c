/* SPDX-License-Identifier: MIT
 * import.c — area import (see import.h). It owns what "an area from elsewhere" means:
 * which GeoJSON shapes and KML elements are read, which foreign members are tolerated,
 * how parts are named, and why a feature is refused. Each polygon goes through one
 * path whatever the format: positions cleaned (altitude dropped, closing and repeated
 * positions removed), checked by ply_check on a tangent plane at its first vertex (the
 * checks a mission applies, so an imported area does not fail later in msn_parse), and
 * written back with RFC 7946's winding. Coordinates are passed through as read, so an
 * export re-imported gives the same numbers. */
#include "import.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "geo.h"
#include "mission.h"
#include "poly.h"

#define DEG (M_PI / 180.0)

/* A polygon as read, lon/lat degrees, rings open. */
typedef struct ll_poly {
    int n_rings;
    int start[PLY_MAX_RINGS + 1];
    double lon[PLY_MAX_POINTS], lat[PLY_MAX_POINTS];
} ll_poly;

typedef struct ictx {
    json_t *features, *skipped;
    int n_skipped_more;
    int n_areas;
    ll_poly poly;
    ply_polygon ned;
} ictx;

static void skip(ictx *c, const char *where, const char *name, const char *fmt, ...) __attribute__((format(printf, 4, 5)));

static void skip(ictx *c, const char *where, const char *name, const char *fmt, ...)
{
    if (json_array_size(c->skipped) >= IMP_MAX_SKIPPED) {
        c->n_skipped_more++;
        return;
    }
    char why[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof why, fmt, ap);
    va_end(ap);
    json_t *s = json_object();
    json_object_set_new(s, "feature", json_string(where));
    json_object_set_new(s, "name", name && *name ? json_string(name) : json_null());
    json_object_set_new(s, "reason", json_string(why));
    json_array_append_new(c->skipped, s);
}

/* dst = src cut to at most n − 1 bytes on a UTF-8 character boundary; control
 * characters become spaces (a name is one line). */
static void copy_name(char *dst, size_t n, const char *src)
{
    size_t k = 0;
    for (; src[k] && k + 1 < n; k++)
        dst[k] = (unsigned char)src[k] < 0x20 ? ' ' : src[k];
    while (k > 0 && src[k] && ((unsigned char)src[k] & 0xC0) == 0x80)
        k--; /* do not end inside a multi-byte character */
    dst[k] = '\0';
}

static int name_taken(const ictx *c, const char *name)
{
    for (size_t i = 0; i < json_array_size(c->features); i++) {
        json_t *pr = json_object_get(json_array_get(c->features, i), "properties");
        if (!strcmp(json_string_value(json_object_get(pr, "name")), name))
            return 1;
    }
    return 0;
}

/* base, or base-2, base-3 … when taken; within MSN_NAME. */
static void unique_name(const ictx *c, const char *base, char *out)
{
    copy_name(out, MSN_NAME, base);
    for (int k = 2; name_taken(c, out); k++) {
        char tail[16];
        size_t t = (size_t)snprintf(tail, sizeof tail, "-%d", k);
        copy_name(out, MSN_NAME - t, base);
        memcpy(out + strlen(out), tail, t + 1);
    }
}

static double ring_area_ll(const ll_poly *p, int r)
{
    double s = 0;
    int a = p->start[r], n = p->start[r + 1] - a;
    for (int i = 0; i < n; i++) {
        int j = (i + 1) % n;
        s += p->lon[a + i] * p->lat[a + j] - p->lon[a + j] * p->lat[a + i];
    }
    return 0.5 * s;
}

/* The polygon in c->poly as an area: checked as a mission checks it, then written with
 * the shell counter-clockwise and holes clockwise, closed. */
static void emit(ictx *c, const char *where, const char *name, int priority)
{
    ll_poly *p = &c->poly;
    if (c->n_areas >= MSN_MAX_AREAS)
        return skip(c, where, name, "more than %d areas: a mission takes at most %d", MSN_MAX_AREAS, MSN_MAX_AREAS);
    geo_frame f;
    shl_err e;
    if (geo_frame_init(&f, p->lat[0] * DEG, p->lon[0] * DEG, 0, &e) != SHL_OK)
        return skip(c, where, name, "%s", e.msg);
    ply_clear(&c->ned);
    c->ned.n_rings = p->n_rings;
    for (int r = 0; r <= p->n_rings; r++)
        c->ned.ring_start[r] = p->start[r];
    for (int i = 0; i < p->start[p->n_rings]; i++) {
        double ned[3];
        geo_to_ned(&f, p->lat[i] * DEG, p->lon[i] * DEG, 0, ned);
        c->ned.pts[i] = (ply_pt){ned[0], ned[1]};
    }
    if (ply_check(&c->ned, "", &e) != SHL_OK)
        return skip(c, where, name, "%s", e.msg);
    if (ply_area(&c->ned) > MSN_MAX_AREA_M2)
        return skip(c, where, name, "%.1f km²: a mission area is at most %.0f km²", ply_area(&c->ned) / 1e6,
                    MSN_MAX_AREA_M2 / 1e6);
    json_t *coords = json_array();
    for (int r = 0; r < p->n_rings; r++) {
        int a = p->start[r], n = p->start[r + 1] - a;
        int ccw = ring_area_ll(p, r) > 0, want_ccw = r == 0;
        json_t *ring = json_array();
        for (int i = 0; i <= n; i++) {
            int k = ccw == want_ccw ? i % n : (n - i) % n;
            json_array_append_new(ring, json_pack("[f,f]", p->lon[a + k], p->lat[a + k]));
        }
        json_array_append_new(coords, ring);
    }
    char uname[MSN_NAME];
    unique_name(c, name, uname);
    json_t *pr = json_pack("{s:s}", "name", uname);
    if (priority >= 1 && priority <= 100)
        json_object_set_new(pr, "priority", json_integer(priority));
    json_array_append_new(c->features, json_pack("{s:s,s:{s:s,s:o},s:o}", "type", "Feature", "geometry", "type",
                                                 "Polygon", "coordinates", coords, "properties", pr));
    c->n_areas++;
}

/* Appends one ring to c->poly from n positions at lon[i·stride], lat[i·stride]: the
 * closing position and repeats dropped. 0, or −1 with *why set. */
static int add_ring(ictx *c, const double *lon, const double *lat, int n, int stride, char *why, size_t wn)
{
    ll_poly *p = &c->poly;
    if (p->n_rings >= PLY_MAX_RINGS) {
        snprintf(why, wn, "more than %d rings (the mission's limit)", PLY_MAX_RINGS);
        return -1;
    }
    int at = p->start[p->n_rings], first = at;
    for (int i = 0; i < n; i++) {
        double x = lon[i * stride], y = lat[i * stride];
        if (!isfinite(x) || !isfinite(y) || fabs(x) > 180 || fabs(y) > 90) {
            snprintf(why, wn, "ring %d position %d: [%g, %g] is not a lon/lat in degrees", p->n_rings, i, x, y);
            return -1;
        }
        if (at > first && x == p->lon[at - 1] && y == p->lat[at - 1])
            continue;
        if (at >= PLY_MAX_POINTS) {
            snprintf(why, wn, "more than %d vertices (the mission's limit)", PLY_MAX_POINTS);
            return -1;
        }
        p->lon[at] = x;
        p->lat[at] = y;
        at++;
    }
    if (at - first > 1 && p->lon[at - 1] == p->lon[first] && p->lat[at - 1] == p->lat[first])
        at--; /* closed, as RFC 7946 and KML want; an open ring is taken as well */
    if (at - first < 3) {
        snprintf(why, wn, "ring %d has %d distinct positions, fewer than 3", p->n_rings, at - first);
        return -1;
    }
    p->start[++p->n_rings] = at;
    return 0;
}

/* ---- GeoJSON --------------------------------------------------------------------------- */

/* A GeoJSON Polygon's coordinates into c->poly. */
static int read_json_polygon(ictx *c, json_t *rings, char *why, size_t wn)
{
    c->poly.n_rings = 0;
    c->poly.start[0] = 0;
    if (!json_is_array(rings) || json_array_size(rings) == 0) {
        snprintf(why, wn, "coordinates must be an array of rings");
        return -1;
    }
    double lon[PLY_MAX_POINTS], lat[PLY_MAX_POINTS];
    for (size_t r = 0; r < json_array_size(rings); r++) {
        json_t *ring = json_array_get(rings, r);
        size_t n = json_array_size(ring);
        if (!json_is_array(ring) || n > PLY_MAX_POINTS + 1) {
            snprintf(why, wn, json_is_array(ring) ? "ring %zu: more than %d vertices (the mission's limit)"
                                                  : "ring %zu is not an array of positions", r, PLY_MAX_POINTS);
            return -1;
        }
        size_t m = n > PLY_MAX_POINTS ? PLY_MAX_POINTS : n;
        for (size_t i = 0; i < m; i++) {
            json_t *q = json_array_get(ring, i);
            if (json_array_size(q) < 2 || !json_is_number(json_array_get(q, 0)) || !json_is_number(json_array_get(q, 1))) {
                snprintf(why, wn, "ring %zu position %zu is not [lon, lat]", r, i);
                return -1;
            }
            lon[i] = json_number_value(json_array_get(q, 0));
            lat[i] = json_number_value(json_array_get(q, 1));
        }
        if (n > m && !(json_number_value(json_array_get(json_array_get(ring, n - 1), 0)) == lon[0] &&
                       json_number_value(json_array_get(json_array_get(ring, n - 1), 1)) == lat[0])) {
            snprintf(why, wn, "ring %zu: more than %d vertices (the mission's limit)", r, PLY_MAX_POINTS);
            return -1;
        }
        if (add_ring(c, lon, lat, (int)m, 1, why, wn))
            return -1;
    }
    return 0;
}

static const char *geometry_kind(json_t *g)
{
    const char *t = json_string_value(json_object_get(g, "type"));
    return t ? t : "(no type)";
}

/* The polygons a geometry holds, so that a one-part MultiPolygon (what ogr2ogr
 * -nlt MULTIPOLYGON and Shapefiles make of every polygon) keeps its plain name. */
static int count_polygons(json_t *g, int depth)
{
    const char *t = json_string_value(json_object_get(g, "type"));
    if (!t)
        return 0;
    if (!strcmp(t, "Polygon"))
        return 1;
    if (!strcmp(t, "MultiPolygon"))
        return (int)json_array_size(json_object_get(g, "coordinates"));
    int n = 0;
    json_t *gs = json_object_get(g, "geometries");
    for (size_t i = 0; !strcmp(t, "GeometryCollection") && depth < 4 && i < json_array_size(gs); i++)
        n += count_polygons(json_array_get(gs, i), depth + 1);
    return n;
}

/* One geometry of a feature named `name`; when the feature has several polygons
 * (multi), they are named name-1, name-2, … in the order met, *part counting them. */
static void json_geometry(ictx *c, json_t *g, const char *where, const char *name, int priority, int multi, int *part,
                          int depth)
{
    char w[160], why[200], pname[MSN_NAME + 16];
    const char *t = geometry_kind(g);
    if (!json_is_object(g))
        return skip(c, where, name, "no geometry");
    if (!strcmp(t, "Polygon") || !strcmp(t, "MultiPolygon")) {
        json_t *co = json_object_get(g, "coordinates");
        int is_multi = !strcmp(t, "MultiPolygon");
        size_t n = is_multi ? json_array_size(co) : 1;
        if (is_multi && !json_is_array(co))
            return skip(c, where, name, "MultiPolygon coordinates must be an array of polygons");
        for (size_t i = 0; i < n; i++) {
            json_t *rings = is_multi ? json_array_get(co, i) : co;
            if (is_multi)
                snprintf(w, sizeof w, "%s.coordinates[%zu]", where, i);
            else
                snprintf(w, sizeof w, "%s", where);
            ++*part;
            if (multi)
                snprintf(pname, sizeof pname, "%.50s-%d", name, *part);
            else
                snprintf(pname, sizeof pname, "%s", name);
            if (read_json_polygon(c, rings, why, sizeof why))
                skip(c, w, pname, "%s", why);
            else
                emit(c, w, pname, priority);
        }
    } else if (!strcmp(t, "GeometryCollection") && depth < 4) {
        json_t *gs = json_object_get(g, "geometries");
        for (size_t i = 0; i < json_array_size(gs); i++) {
            snprintf(w, sizeof w, "%s.geometries[%zu]", where, i);
            json_geometry(c, json_array_get(gs, i), w, name, priority, multi, part, depth + 1);
        }
        if (!json_array_size(gs))
            skip(c, where, name, "an empty GeometryCollection");
    } else {
        skip(c, where, name, "a %s is not an area (Polygon or MultiPolygon)", t);
    }
}

/* The name a feature goes by: properties name (or Name, NAME, title, id), else the
 * feature's "id" member, else area-N. */
static void feature_name(json_t *f, int index, char *out, size_t n)
{
    json_t *pr = json_object_get(f, "properties");
    static const char *const keys[] = {"name", "Name", "NAME", "title"};
    for (int i = 0; i < 4; i++) {
        const char *s = json_string_value(json_object_get(pr, keys[i]));
        if (s && *s) {
            copy_name(out, n, s);
            return;
        }
    }
    json_t *id = json_object_get(f, "id");
    if (json_is_string(id) && *json_string_value(id))
        copy_name(out, n, json_string_value(id));
    else if (json_is_integer(id))
        snprintf(out, n, "area-%lld", (long long)json_integer_value(id));
    else
        snprintf(out, n, "area-%d", index + 1);
}

/* A "crs" member (GeoJSON 2008, still written by GDAL) must name WGS84 lon/lat. */
static int crs_ok(json_t *root, char *why, size_t n)
{
    json_t *crs = json_object_get(root, "crs");
    if (!crs || json_is_null(crs))
        return 1;
    const char *name = json_string_value(json_object_get(json_object_get(crs, "properties"), "name"));
    static const char *const ok[] = {"urn:ogc:def:crs:OGC:1.3:CRS84", "urn:ogc:def:crs:OGC::CRS84", "CRS84",
                                     "urn:ogc:def:crs:EPSG::4326", "EPSG:4326", "urn:ogc:def:crs:EPSG:4326",
                                     "http://www.opengis.net/def/crs/OGC/1.3/CRS84",
                                     "http://www.opengis.net/def/crs/EPSG/0/4326"};
    for (size_t i = 0; name && i < sizeof ok / sizeof ok[0]; i++)
        if (!strcasecmp(name, ok[i]))
            return 1;
    snprintf(why, n, "crs %.80s is not WGS84 lon/lat (CRS84 or EPSG:4326): reproject it, e.g. ogr2ogr -t_srs EPSG:4326",
             name ? name : "(unnamed)");
    return 0;
}

static shl_code import_geojson(ictx *c, const char *text, size_t len, shl_err *e)
{
    json_error_t je;
    json_t *root = json_loadb(text, len, 0, &je);
    if (!root)
        return shl_fail(e, SHL_EINVAL, "", "not JSON: %s at line %d", je.text, je.line);
    char why[200];
    shl_code rc = SHL_OK;
    const char *t = json_string_value(json_object_get(root, "type"));
    if (!json_is_object(root) || !t) {
        rc = shl_fail(e, SHL_EINVAL, "type", "not GeoJSON: no \"type\" member");
    } else if (!crs_ok(root, why, sizeof why)) {
        rc = shl_fail(e, SHL_EINVAL, "crs", "%s", why);
    } else if (!strcmp(t, "FeatureCollection")) {
        json_t *fs = json_object_get(root, "features");
        if (!json_is_array(fs)) {
            rc = shl_fail(e, SHL_EINVAL, "features", "a FeatureCollection needs a features array");
        } else {
            for (size_t i = 0; i < json_array_size(fs); i++) {
                char where[48], name[MSN_NAME];
                snprintf(where, sizeof where, "features[%zu]", i);
                json_t *f = json_array_get(fs, i);
                feature_name(f, (int)i, name, sizeof name);
                if (i >= IMP_MAX_FEATURES) {
                    skip(c, where, name, "beyond the first %d features", IMP_MAX_FEATURES);
                    continue;
                }
                const char *ft = json_string_value(json_object_get(f, "type"));
                if (!json_is_object(f) || !ft || strcmp(ft, "Feature")) {
                    skip(c, where, name, "not a Feature");
                    continue;
                }
                json_t *fp = json_object_get(f, "properties");
                const char *role = json_string_value(json_object_get(fp, "kind"));
                if (!role)
                    role = json_string_value(json_object_get(fp, "role"));
                if (role && !strcmp(role, "exclusion")) {
                    /* Shoal's own exports carry the keep-outs beside the areas */
                    skip(c, where, name, "an exclusion zone, not a search area");
                    continue;
                }
                json_t *pj = json_object_get(fp, "priority");
                int prio = json_is_integer(pj) ? (int)json_integer_value(pj) : 0;
                char gw[64];
                snprintf(gw, sizeof gw, "%s.geometry", where);
                int part = 0;
                json_t *g = json_object_get(f, "geometry");
                json_geometry(c, g, gw, name, prio, count_polygons(g, 0) > 1, &part, 0);
            }
        }
    } else if (!strcmp(t, "Feature")) {
        char name[MSN_NAME];
        feature_name(root, 0, name, sizeof name);
        json_t *pj = json_object_get(json_object_get(root, "properties"), "priority");
        int part = 0;
        json_t *g = json_object_get(root, "geometry");
        json_geometry(c, g, "geometry", name, json_is_integer(pj) ? (int)json_integer_value(pj) : 0,
                      count_polygons(g, 0) > 1, &part, 0);
    } else {
        int part = 0;
        json_geometry(c, root, "geometry", "area", 0, count_polygons(root, 0) > 1, &part, 0);
    }
    json_decref(root);
    return rc;
}

/* ---- KML ------------------------------------------------------------------------------- */

/* Where the local name of the element name at n starts: after a namespace prefix
 * ("kml:Polygon" → "Polygon"). */
static const char *local_name(const char *n, const char *end)
{
    const char *colon = NULL;
    for (const char *r = n; r < end && (isalnum((unsigned char)*r) || *r == '_' || *r == ':' || *r == '-'); r++)
        if (*r == ':')
            colon = r;
    return colon ? colon + 1 : n;
}

/* The next element `tag` (with or without attributes, any namespace prefix) in
 * [s, end): *body the start of its content, *body_end the start of its closing tag,
 * returns where the element ends; NULL when there is none. A self-closed element has
 * an empty body. */
static const char *kml_find(const char *s, const char *end, const char *tag, const char **body, const char **body_end)
{
    size_t tl = strlen(tag);
    for (const char *p = s; p && p < end; p++) {
        p = memchr(p, '<', (size_t)(end - p));
        if (!p)
            return NULL;
        const char *q = local_name(p + 1, end);
        if ((size_t)(end - q) <= tl || strncmp(q, tag, tl) ||
            !(q[tl] == '>' || q[tl] == '/' || isspace((unsigned char)q[tl])))
            continue;
        const char *gt = memchr(q, '>', (size_t)(end - q));
        if (!gt)
            return NULL;
        if (gt[-1] == '/') {
            *body = *body_end = gt + 1;
            return gt + 1;
        }
        /* the matching close: elements of one name do not nest in the KML we read */
        for (const char *r = gt + 1; r < end; r++) {
            r = memchr(r, '<', (size_t)(end - r));
            if (!r || r + 1 >= end)
                return NULL;
            if (r[1] != '/')
                continue;
            const char *n = local_name(r + 2, end);
            if ((size_t)(end - n) > tl && !strncmp(n, tag, tl) && (n[tl] == '>' || isspace((unsigned char)n[tl]))) {
                const char *close = memchr(n, '>', (size_t)(end - n));
                if (!close)
                    return NULL;
                *body = gt + 1;
                *body_end = r;
                return close + 1;
            }
        }
        return NULL;
    }
    return NULL;
}

/* The text of [s, end) with CDATA unwrapped, the five XML entities and numeric
 * references decoded, whitespace trimmed, cut to n − 1 bytes. */
static void kml_text(const char *s, const char *end, char *out, size_t n)
{
    size_t k = 0;
    while (s < end && isspace((unsigned char)*s))
        s++;
    while (end > s && isspace((unsigned char)end[-1]))
        end--;
    if (end - s >= 12 && !strncmp(s, "<![CDATA[", 9) && !strncmp(end - 3, "]]>", 3)) {
        s += 9;
        end -= 3;
    }
    static const struct { const char *ent; char c; } ents[] = {
        {"&lt;", '<'}, {"&gt;", '>'}, {"&amp;", '&'}, {"&quot;", '"'}, {"&apos;", '\''}};
    while (s < end && k + 1 < n) {
        int done = 0;
        for (int i = 0; *s == '&' && i < 5 && !done; i++) {
            size_t l = strlen(ents[i].ent);
            if ((size_t)(end - s) >= l && !strncmp(s, ents[i].ent, l)) {
                out[k++] = ents[i].c;
                s += l;
                done = 1;
            }
        }
        if (!done && *s == '&' && s + 2 < end && s[1] == '#') {
            char *stop;
            long v = s[2] == 'x' ? strtol(s + 3, &stop, 16) : strtol(s + 2, &stop, 10);
            if (stop < end && *stop == ';' && v > 0 && v < 0x80) {
                out[k++] = (char)v;
                s = stop + 1;
                done = 1;
            }
        }
        if (!done)
            out[k++] = *s++;
    }
    out[k] = '\0';
}

/* A <coordinates> body: tuples lon,lat[,alt] apart by whitespace; into ring buffers. */
static int kml_coords(const char *s, const char *end, double *lon, double *lat, int max, char *why, size_t wn)
{
    int n = 0;
    char buf[96];
    while (s < end) {
        while (s < end && isspace((unsigned char)*s))
            s++;
        const char *t = s;
        while (t < end && !isspace((unsigned char)*t))
            t++;
        if (t == s)
            break;
        if (n >= max) {
            snprintf(why, wn, "more than %d vertices (the mission's limit)", PLY_MAX_POINTS);
            return -1;
        }
        size_t l = (size_t)(t - s) < sizeof buf - 1 ? (size_t)(t - s) : sizeof buf - 1;
        memcpy(buf, s, l);
        buf[l] = '\0';
        char *p1, *p2;
        lon[n] = strtod(buf, &p1);
        if (p1 == buf || *p1 != ',') {
            snprintf(why, wn, "coordinate %d \"%.30s\" is not lon,lat[,alt]", n, buf);
            return -1;
        }
        lat[n] = strtod(p1 + 1, &p2);
        if (p2 == p1 + 1 || (*p2 && *p2 != ',')) {
            snprintf(why, wn, "coordinate %d \"%.30s\" is not lon,lat[,alt]", n, buf);
            return -1;
        }
        n++;
        s = t;
    }
    return n;
}

/* One <LinearRing> body's coordinates as a ring of c->poly. */
static int kml_ring(ictx *c, const char *s, const char *end, char *why, size_t wn)
{
    const char *b, *be;
    double lon[PLY_MAX_POINTS + 1], lat[PLY_MAX_POINTS + 1];
    if (!kml_find(s, end, "coordinates", &b, &be)) {
        snprintf(why, wn, "a boundary without coordinates");
        return -1;
    }
    int n = kml_coords(b, be, lon, lat, PLY_MAX_POINTS + 1, why, wn);
    if (n < 0)
        return -1;
    return add_ring(c, lon, lat, n, 1, why, wn);
}

static int kml_polygon(ictx *c, const char *s, const char *end, char *why, size_t wn)
{
    const char *b, *be, *after;
    c->poly.n_rings = 0;
    c->poly.start[0] = 0;
    if (!kml_find(s, end, "outerBoundaryIs", &b, &be)) {
        snprintf(why, wn, "a Polygon without outerBoundaryIs");
        return -1;
    }
    if (kml_ring(c, b, be, why, wn))
        return -1;
    for (const char *p = s; (after = kml_find(p, end, "innerBoundaryIs", &b, &be)); p = after)
        if (kml_ring(c, b, be, why, wn))
            return -1;
    return 0;
}

static shl_code import_kml(ictx *c, const char *text, size_t len, shl_err *e)
{
    const char *end = text + len, *b, *be, *after;
    if (!strstr(text, "<kml") && !strstr(text, ":kml"))
        return shl_fail(e, SHL_EINVAL, "", "XML but not KML: no kml element");
    int i = 0;
    for (const char *p = text; (after = kml_find(p, end, "Placemark", &b, &be)); p = after, i++) {
        char where[48], name[MSN_NAME], why[200];
        snprintf(where, sizeof where, "Placemark[%d]", i);
        const char *nb, *nbe, *g, *ge;
        name[0] = '\0';
        if (kml_find(b, be, "name", &nb, &nbe))
            kml_text(nb, nbe, name, sizeof name);
        if (!name[0])
            snprintf(name, sizeof name, "area-%d", i + 1);
        if (i >= IMP_MAX_FEATURES) {
            skip(c, where, name, "beyond the first %d placemarks", IMP_MAX_FEATURES);
            continue;
        }
        /* Shoal's KML styles its keep-outs #exclusion; GDAL keeps the kind field */
        size_t bl = (size_t)(be - b);
        char *body = malloc(bl + 1);
        int exclusion = 0;
        if (body) {
            memcpy(body, b, bl);
            body[bl] = '\0';
            exclusion = strstr(body, "#exclusion</styleUrl>") || strstr(body, "name=\"kind\">exclusion<") ||
                        strstr(body, "name=\"role\">exclusion<");
            free(body);
        }
        if (exclusion) {
            skip(c, where, name, "an exclusion zone, not a search area");
            continue;
        }
        int n_poly = 0;
        for (const char *q = b; kml_find(q, be, "Polygon", &g, &ge); q = ge)
            n_poly++;
        if (!n_poly) {
            static const char *const other[] = {"Point", "LineString", "LinearRing", "Model", "Track", "MultiTrack"};
            const char *what = NULL;
            for (int k = 0; k < 6 && !what; k++)
                if (kml_find(b, be, other[k], &g, &ge))
                    what = other[k];
            if (what)
                skip(c, where, name, "a %s is not an area (Polygon or MultiGeometry of Polygons)", what);
            else
                skip(c, where, name, "no geometry");
            continue;
        }
        int part = 0;
        for (const char *q = b; kml_find(q, be, "Polygon", &g, &ge); q = ge) {
            char pname[MSN_NAME + 16], pw[80];
            part++;
            if (n_poly > 1) {
                snprintf(pname, sizeof pname, "%.50s-%d", name, part);
                snprintf(pw, sizeof pw, "%s.Polygon[%d]", where, part - 1);
            } else {
                snprintf(pname, sizeof pname, "%s", name);
                snprintf(pw, sizeof pw, "%s", where);
            }
            if (kml_polygon(c, g, ge, why, sizeof why))
                skip(c, pw, pname, "%s", why);
            else
                emit(c, pw, pname, 0);
        }
    }
    if (i == 0)
        return shl_fail(e, SHL_EINVAL, "", "a KML without placemarks");
    return SHL_OK;
}

json_t *imp_areas(const char *text, size_t len, shl_err *e)
{
    if (len > IMP_MAX_BYTES) {
        shl_fail(e, SHL_ERANGE, "", "%zu bytes: at most %u", len, IMP_MAX_BYTES);
        return NULL;
    }
    if (memchr(text, '\0', len)) {
        shl_fail(e, SHL_EINVAL, "", "binary data: send GeoJSON or KML text");
        return NULL;
    }
    size_t i = 0;
    if (len >= 3 && !memcmp(text, "\xEF\xBB\xBF", 3))
        i = 3; /* a UTF-8 byte-order mark, as some Windows tools write */
    while (i < len && isspace((unsigned char)text[i]))
        i++;
    ictx *c = calloc(1, sizeof *c);
    if (!c) {
        shl_fail(e, SHL_ENOMEM, "", "out of memory");
        return NULL;
    }
    c->features = json_array();
    c->skipped = json_array();
    shl_code rc;
    if (i < len && text[i] == '<') {
        /* the scanner reads up to a NUL: hand it a terminated copy */
        char *copy = malloc(len - i + 1);
        if (!copy) {
            rc = shl_fail(e, SHL_ENOMEM, "", "out of memory");
        } else {
            memcpy(copy, text + i, len - i);
            copy[len - i] = '\0';
            rc = import_kml(c, copy, len - i, e);
            free(copy);
        }
    } else if (i < len && text[i] == '{') {
        rc = import_geojson(c, text + i, len - i, e);
    } else {
        rc = shl_fail(e, SHL_EINVAL, "", "neither GeoJSON nor KML");
    }
    json_t *out = NULL;
    if (rc == SHL_OK)
        out = json_pack("{s:{s:s,s:O},s:O,s:i}", "areas", "type", "FeatureCollection", "features", c->features,
                        "skipped", c->skipped, "skipped_more", c->n_skipped_more);
    if (rc == SHL_OK && !out)
        shl_fail(e, SHL_ENOMEM, "", "out of memory");
    json_decref(c->features);
    json_decref(c->skipped);
    free(c);
    return out;
}
