/* SPDX-License-Identifier: MIT
 * mission.c — the JSON mission document → msn_mission (see mission.h). jansson does the
 * lexing; this file owns the schema: the allowed keys of every object, required fields,
 * ranges and units, GeoJSON Polygon geometry (lon/lat degrees, RFC 7946) converted to
 * the NED plane of the mission origin and validated with ply_check.
 *
 * Unlike vfile.c, which stops at the first problem, a mission document is checked
 * whole: every helper records what is wrong in the msn_errors list and carries on, so
 * an operator fixing a hand-drawn survey plan sees all of its faults at once. A value
 * that fails its check is left at its default (zero or the documented default) and
 * checks that depend on it (e.g. altitude against water depth) are skipped, so one bad
 * value does not cascade into a string of consequential complaints.
 *
 * Geometry: each position is converted exactly through ECEF (geo_to_ned, height 0)
 * and only x (north) and y (east) are kept. The planners then work on that flat
 * tangent plane, whose distances shrink by about d²/(6 R²) relative to the geodesic —
 * 0.02 % at 100 km, growing fast beyond — so vertices and the launch point must lie
 * within MSN_MAX_RANGE_M (200 km) of the origin: put the origin near the work site.
 *
 * Schema (R = required; defaults in brackets; unknown keys are errors everywhere):
 *   name R · origin R {lat, lon} · launch R {lat, lon}
 *   areas R: FeatureCollection of 1..MSN_MAX_AREAS Polygon Features (holes allowed),
 *     properties R {name R (unique), priority [1] 1..100, hydrology R}
 *   exclusions: FeatureCollection of Polygons, properties null or {name, reason,
 *     clearance_m 0..2000 [the requirements']}; land is an exclusion too
 *   transit_hydrology R: a hydrology
 *   hydrology: depth_m R (0, 11000]; current {speed_mps, toward_deg} or current_profile
 *     [{depth_m, speed_mps, toward_deg}…] (depths increasing, not below the floor)
 *     [still water]; sound_speed_mps [1500, or the profile's mean over the column];
 *     sound_speed_profile [{depth_m, speed_mps}…]; sea_state [0] 0..9; bottom ["unknown"];
 *     temperature_c [10] −2..35 and salinity_psu [35] 0..42 (the sonar's absorption)
 *   objects R: 1..MSN_MAX_OBJECTS {class R, size_m R [l, w, h], expected_count R,
 *     areas [all], detectability [1] (0, 2], truth [none]: 1..MSN_MAX_TRUTH [lon, lat]
 *     inside the object's areas — where a simulated run places them; the planner
 *     never reads them}
 *   requirements R: sensor R, range_m R, altitude_m R (below every area's depth), pod R
 *     (0, 1), overlap R [0, 1), document_contacts R, energy_reserve R [0, 1),
 *     max_duration_h [0 = none], pod_law [exponential], nadir_gap_m [2·altitude for
 *     side-scan, else 0; below 2·range], margin_m [0; below range], camera_fov_deg
 *     [[60, 45]], clearance_m [derived from the vehicle: plan.h] 0..2000,
 *     range_from_water [false] (side-scan: plan with the range the water allows, sonar.h),
 *     max_position_error_m [where neighbouring swaths stop overlapping] (0, 10000] (navplan.h),
 *     surfacing [true] (GNSS surfacings for fixes allowed; navplan.h)
 *   fleet R: vehicle R (a file name), count R 1..16, formation R, cruise_speed_mps R
 *     (0, 10], endurance_wh R, hotel_w [15], payload_w [20], buoy [true] (the RHAB relay
 *     buoy), report_interval_s [1800] 120..86400 (without the buoy: the leader's radio
 *     surfacings) */
#include "mission.h"

#include <jansson.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define DEG (M_PI / 180.0)

#define MSN_MAX_DEPTH_M 11000.0 /* the deepest sea, as env.h and guidance.c */
#define MSN_MAX_SPEED_MPS 10.0
#define MSN_MIN_SOUND_MPS 1400.0 /* sea water spans roughly 1440..1570 m/s */
#define MSN_MAX_SOUND_MPS 1600.0

typedef struct ctx {
    msn_errors *errs;
    msn_mission *m;
    int frame_ok; /* origin valid: geometry can be converted */
} ctx;

/* ---- the error list ---------------------------------------------------------------- */

static void problem(ctx *c, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static void problem(ctx *c, const char *field, const char *fmt, ...)
{
    msn_errors *l = c->errs;
    if (l->n == MSN_MAX_ERRORS) {
        l->truncated++; /* counts the problems that did not fit */
        return;
    }
    shl_err *e = &l->err[l->n++];
    e->code = SHL_EINVAL;
    snprintf(e->field, sizeof e->field, "%s", field ? field : "");
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(e->msg, sizeof e->msg, fmt, ap);
    va_end(ap);
}

/* ---- paths ------------------------------------------------------------------------ */

/* "base.key", or "key" at the root. Paths of the schema stay far below the buffers
 * (and shl_err.field); an over-long key from a document is cut, which is harmless. */
static const char *path_key(char *dst, size_t n, const char *base, const char *key)
{
    int k = (base && *base) ? snprintf(dst, n, "%s.%s", base, key) : snprintf(dst, n, "%s", key);
    if (k < 0)
        dst[0] = '\0';
    return dst;
}

/* "base[i]". */
static const char *path_idx(char *dst, size_t n, const char *base, int i)
{
    if (snprintf(dst, n, "%s[%d]", base, i) < 0)
        dst[0] = '\0';
    return dst;
}

static const char *type_name(const json_t *v)
{
    switch (json_typeof(v)) {
    case JSON_OBJECT: return "an object";
    case JSON_ARRAY: return "an array";
    case JSON_STRING: return "a string";
    case JSON_INTEGER:
    case JSON_REAL: return "a number";
    case JSON_TRUE:
    case JSON_FALSE: return "a boolean";
    case JSON_NULL: return "null";
    }
    return "unknown";
}

/* ---- typed getters: each records its own problem and returns 1 when it stored a valid
 * value, 0 when the key is absent (and optional), −1 when it is wrong ---------------- */

enum { REQ = 1, LO_OPEN = 2, HI_OPEN = 4 };

/* Every unknown key of obj is a problem of its own, naming the allowed ones. */
static void check_keys(ctx *c, json_t *obj, const char *base, const char *const *allowed)
{
    const char *k;
    json_t *v;
    json_object_foreach(obj, k, v) {
        int ok = 0;
        for (const char *const *a = allowed; *a && !ok; a++)
            ok = strcmp(*a, k) == 0;
        if (ok)
            continue;
        char list[200] = "";
        for (const char *const *a = allowed; *a; a++) {
            strncat(list, a == allowed ? "" : ", ", sizeof list - strlen(list) - 1);
            strncat(list, *a, sizeof list - strlen(list) - 1);
        }
        char p[128];
        problem(c, path_key(p, sizeof p, base, k), "unknown field \"%s\" (expected one of: %s)", k, list);
    }
}

/* obj[key] with its field path written to p (128 bytes). When absent: NULL, and
 * *absent = −1 after reporting it if the field is required (REQ), else 0. */
static json_t *member(ctx *c, json_t *obj, const char *base, const char *key, unsigned flags, char *p, int *absent)
{
    path_key(p, 128, base, key);
    json_t *v = json_object_get(obj, key);
    *absent = 0;
    if (!v && (flags & REQ)) {
        problem(c, p, "missing required field");
        *absent = -1;
    }
    return v;
}

/* obj[key] as an object; NULL when absent (a problem when REQ) or not an object. */
static json_t *get_object(ctx *c, json_t *obj, const char *base, const char *key, unsigned flags)
{
    char p[128];
    json_t *v = json_object_get(obj, key);
    if (!v) {
        if (flags & REQ)
            problem(c, path_key(p, sizeof p, base, key), "missing required object");
        return NULL;
    }
    if (!json_is_object(v)) {
        problem(c, path_key(p, sizeof p, base, key), "must be an object, got %s", type_name(v));
        return NULL;
    }
    return v;
}

/* A JSON value as a finite number in the interval lo..hi (ends open or closed). */
static int check_num(ctx *c, json_t *v, const char *path, double *dst, double lo, double hi,
                     unsigned flags)
{
    if (!json_is_number(v)) {
        problem(c, path, "must be a number, got %s", type_name(v));
        return -1;
    }
    double x = json_number_value(v);
    if (!isfinite(x)) {
        problem(c, path, "must be a finite number");
        return -1;
    }
    int lo_bad = (flags & LO_OPEN) ? !(x > lo) : !(x >= lo);
    int hi_bad = (flags & HI_OPEN) ? !(x < hi) : !(x <= hi);
    if (lo_bad || hi_bad) {
        problem(c, path, "must be in %c%g, %g%c, got %g", (flags & LO_OPEN) ? '(' : '[', lo, hi,
                (flags & HI_OPEN) ? ')' : ']', x);
        return -1;
    }
    *dst = x;
    return 1;
}

static int get_num(ctx *c, json_t *obj, const char *base, const char *key, double *dst, double lo,
                   double hi, unsigned flags)
{
    char p[128];
    int absent;
    json_t *v = member(c, obj, base, key, flags, p, &absent);
    if (!v)
        return absent;
    return check_num(c, v, p, dst, lo, hi, flags);
}

/* An integer (a JSON integer, or a real with no fraction) in lo..hi. */
static int get_int(ctx *c, json_t *obj, const char *base, const char *key, int *dst, int lo, int hi,
                   unsigned flags)
{
    char p[128];
    int absent;
    json_t *v = member(c, obj, base, key, flags, p, &absent);
    if (!v)
        return absent;
    double x = json_number_value(v);
    if (!json_is_number(v) || !isfinite(x) || x != floor(x)) {
        problem(c, p, "must be an integer, got %s", json_is_number(v) ? "a fraction" : type_name(v));
        return -1;
    }
    if (x < lo || x > hi) {
        problem(c, p, "must be an integer in %d..%d, got %g", lo, hi, x);
        return -1;
    }
    *dst = (int)x;
    return 1;
}

/* A string of 1..cap−1 bytes copied into dst. */
static int get_string(ctx *c, json_t *obj, const char *base, const char *key, char *dst, size_t cap,
                      unsigned flags)
{
    char p[128];
    int absent;
    json_t *v = member(c, obj, base, key, flags, p, &absent);
    if (!v)
        return absent;
    if (!json_is_string(v)) {
        problem(c, p, "must be a string, got %s", type_name(v));
        return -1;
    }
    size_t n = json_string_length(v);
    if (n == 0 || n >= cap) {
        problem(c, p, "must be 1..%d characters long, got %zu", (int)cap - 1, n);
        return -1;
    }
    snprintf(dst, cap, "%s", json_string_value(v));
    return 1;
}

/* One of a NULL-terminated list of names; *dst = its index. */
static int get_enum(ctx *c, json_t *obj, const char *base, const char *key, const char *const *choices,
                    int *dst, unsigned flags)
{
    char p[128];
    int absent;
    json_t *v = member(c, obj, base, key, flags, p, &absent);
    if (!v)
        return absent;
    const char *s = json_string_value(v);
    for (int i = 0; s && choices[i]; i++)
        if (strcmp(s, choices[i]) == 0) {
            *dst = i;
            return 1;
        }
    char list[160] = "";
    for (int i = 0; choices[i]; i++) {
        strncat(list, i ? ", \"" : "\"", sizeof list - strlen(list) - 1);
        strncat(list, choices[i], sizeof list - strlen(list) - 1);
        strncat(list, "\"", sizeof list - strlen(list) - 1);
    }
    if (s)
        problem(c, p, "must be one of %s, got \"%s\"", list, s);
    else
        problem(c, p, "must be one of %s, got %s", list, type_name(v));
    return -1;
}

static int get_bool(ctx *c, json_t *obj, const char *base, const char *key, int *dst, unsigned flags)
{
    char p[128];
    int absent;
    json_t *v = member(c, obj, base, key, flags, p, &absent);
    if (!v)
        return absent;
    if (!json_is_boolean(v)) {
        problem(c, p, "must be true or false, got %s", type_name(v));
        return -1;
    }
    *dst = json_is_true(v);
    return 1;
}

/* obj[key] as an array of lo..hi elements; NULL when absent or wrong (with a problem). */
static json_t *get_array(ctx *c, json_t *obj, const char *base, const char *key, int lo, int hi,
                         unsigned flags)
{
    char p[128];
    int absent;
    json_t *v = member(c, obj, base, key, flags, p, &absent);
    if (!v)
        return NULL;
    if (!json_is_array(v)) {
        problem(c, p, "must be an array, got %s", type_name(v));
        return NULL;
    }
    int n = (int)json_array_size(v);
    if (n < lo || n > hi) {
        if (lo == hi)
            problem(c, p, "must have %d elements, got %d", lo, n);
        else
            problem(c, p, "must have %d..%d elements, got %d", lo, hi, n);
        return NULL;
    }
    return v;
}

/* ---- geometry ------------------------------------------------------------------------ */

/* A GeoJSON position [lon, lat] or [lon, lat, height]; 0 when fine, else a problem
 * written into why. */
static int read_position(json_t *pos, double *lon, double *lat, char *why, size_t n)
{
    int len = json_is_array(pos) ? (int)json_array_size(pos) : -1;
    if (len != 2 && len != 3) {
        snprintf(why, n, "must be [lon, lat] (or [lon, lat, height])");
        return -1;
    }
    double v[3] = {0, 0, 0};
    for (int k = 0; k < len; k++) {
        json_t *x = json_array_get(pos, k);
        v[k] = json_number_value(x);
        if (!json_is_number(x) || !isfinite(v[k])) {
            snprintf(why, n, "element %d must be a finite number", k);
            return -1;
        }
    }
    if (v[0] < -180 || v[0] > 180) {
        snprintf(why, n, "longitude %g outside [-180, 180]", v[0]);
        return -1;
    }
    if (v[1] < -90 || v[1] > 90) {
        snprintf(why, n, "latitude %g outside [-90, 90]", v[1]);
        return -1;
    }
    *lon = v[0];
    *lat = v[1];
    return 0;
}

static void to_ned(const ctx *c, double lat_deg, double lon_deg, double *x, double *y)
{
    double ned[3];
    geo_to_ned(&c->m->frame, lat_deg * DEG, lon_deg * DEG, 0.0, ned);
    *x = ned[0];
    *y = ned[1];
}

/* A GeoJSON Polygon geometry at path gpath → *poly in NED, validated and normalised,
 * with its area. Returns 1 when valid. Problems of the rings (type, closure, positions)
 * are all collected before the polygon itself is checked. */
static int parse_polygon(ctx *c, json_t *g, const char *gpath, ply_polygon *poly, double *area)
{
    char p[128];
    ply_clear(poly);
    *area = 0;
    if (!json_is_object(g)) {
        problem(c, gpath, "must be a GeoJSON Polygon object, got %s", g ? type_name(g) : "nothing");
        return 0;
    }
    static const char *const keys[] = {"type", "coordinates", "bbox", NULL};
    check_keys(c, g, gpath, keys);
    const char *type = json_string_value(json_object_get(g, "type"));
    if (!type) {
        problem(c, path_key(p, sizeof p, gpath, "type"), "missing: a geometry needs \"type\": \"Polygon\"");
        return 0;
    }
    if (strcmp(type, "MultiPolygon") == 0) {
        problem(c, gpath, "MultiPolygon is not supported: give each part as a Polygon feature of its own");
        return 0;
    }
    if (strcmp(type, "Polygon") != 0) {
        problem(c, gpath, "geometry type must be \"Polygon\", got \"%s\"", type);
        return 0;
    }
    json_t *rings = json_object_get(g, "coordinates");
    path_key(p, sizeof p, gpath, "coordinates");
    if (!json_is_array(rings) || json_array_size(rings) == 0) {
        problem(c, p, "must be an array of linear rings (the shell, then any holes)");
        return 0;
    }
    int nr = (int)json_array_size(rings);
    if (nr > PLY_MAX_RINGS) {
        problem(c, gpath, "polygon has %d rings; at most %d (a shell and %d holes)", nr, PLY_MAX_RINGS,
                PLY_MAX_RINGS - 1);
        return 0;
    }
    int ok = 1, total = 0;
    for (int r = 0; r < nr; r++) {
        json_t *ring = json_array_get(rings, r);
        int n = json_is_array(ring) ? (int)json_array_size(ring) : -1;
        if (n < 0) {
            problem(c, gpath, "ring %d must be an array of positions, got %s", r, type_name(ring));
            ok = 0;
            continue;
        }
        if (n < 4) {
            problem(c, gpath, "ring %d has %d positions; a closed ring needs at least 4 "
                    "(3 distinct vertices and the first repeated last)", r, n);
            ok = 0;
            continue;
        }
        int bad = 0, first_bad = -1;
        char why[128] = "";
        for (int i = 0; i < n; i++) {
            double lon, lat;
            char w[128];
            if (read_position(json_array_get(ring, i), &lon, &lat, w, sizeof w) != 0) {
                if (bad++ == 0) {
                    first_bad = i;
                    snprintf(why, sizeof why, "%s", w);
                }
            }
        }
        if (bad) {
            if (bad > 1)
                problem(c, gpath, "ring %d position %d: %s (and %d more bad positions)", r, first_bad, why,
                        bad - 1);
            else
                problem(c, gpath, "ring %d position %d: %s", r, first_bad, why);
            ok = 0;
            continue;
        }
        double lon0, lat0, lon1, lat1;
        read_position(json_array_get(ring, 0), &lon0, &lat0, why, sizeof why);
        read_position(json_array_get(ring, n - 1), &lon1, &lat1, why, sizeof why);
        if (lon0 != lon1 || lat0 != lat1) {
            problem(c, gpath, "ring %d is not closed: its last position must repeat the first", r);
            ok = 0;
            continue;
        }
        total += n - 1;
    }
    if (!ok)
        return 0;
    if (total > PLY_MAX_POINTS) {
        problem(c, gpath, "polygon has %d vertices; at most %d", total, PLY_MAX_POINTS);
        return 0;
    }
    if (!c->frame_ok)
        return 0; /* the origin is wrong (reported there): nothing to convert against */
    ply_pt pts[PLY_MAX_POINTS + 1];
    for (int r = 0; r < nr; r++) {
        json_t *ring = json_array_get(rings, r);
        int n = (int)json_array_size(ring);
        for (int i = 0; i < n; i++) {
            double lon, lat;
            char why[128];
            read_position(json_array_get(ring, i), &lon, &lat, why, sizeof why);
            to_ned(c, lat, lon, &pts[i].x, &pts[i].y);
            double d = hypot(pts[i].x, pts[i].y);
            if (d > MSN_MAX_RANGE_M) {
                problem(c, gpath, "ring %d position %d is %.1f km from the mission origin; areas must lie "
                        "within %.0f km of it (planning is on the flat plane at the origin)",
                        r, i, d / 1000, MSN_MAX_RANGE_M / 1000);
                return 0;
            }
        }
        shl_err e;
        shl_err_clear(&e);
        if (ply_add_ring(poly, pts, n, &e) != SHL_OK) {
            problem(c, gpath, "%s", e.msg);
            return 0;
        }
    }
    shl_err e;
    shl_err_clear(&e);
    if (ply_check(poly, gpath, &e) != SHL_OK) {
        problem(c, e.field[0] ? e.field : gpath, "%s", e.msg);
        return 0;
    }
    ply_normalise(poly);
    *area = ply_area(poly);
    return 1;
}

/* A FeatureCollection at root[key]: checks its envelope, returns the features array
 * (NULL when absent or wrong) and its size in *n, at most max (more is a problem). */
static json_t *get_features(ctx *c, json_t *root, const char *key, int max, unsigned flags, int *n)
{
    char p[128];
    *n = 0;
    json_t *fc = get_object(c, root, "", key, flags);
    if (!fc)
        return NULL;
    static const char *const keys[] = {"type", "features", "bbox", NULL};
    check_keys(c, fc, key, keys);
    const char *type = json_string_value(json_object_get(fc, "type"));
    if (!type || strcmp(type, "FeatureCollection") != 0)
        problem(c, path_key(p, sizeof p, key, "type"), "must be \"FeatureCollection\"");
    json_t *f = json_object_get(fc, "features");
    path_key(p, sizeof p, key, "features");
    if (!json_is_array(f)) {
        problem(c, p, f ? "must be an array of Features" : "missing required field");
        return NULL;
    }
    int len = (int)json_array_size(f);
    if (len == 0 && (flags & REQ)) {
        problem(c, p, "must hold at least one Feature");
        return NULL;
    }
    if (len > max) {
        problem(c, p, "%d features; at most %d", len, max);
        len = max; /* the first ones are still checked */
    }
    *n = len;
    return f;
}

/* A Feature's envelope; returns it when it is an object. */
static json_t *check_feature(ctx *c, json_t *f, const char *fpath)
{
    char p[128];
    if (!json_is_object(f)) {
        problem(c, fpath, "must be a GeoJSON Feature object, got %s", type_name(f));
        return NULL;
    }
    static const char *const keys[] = {"type", "id", "geometry", "properties", "bbox", NULL};
    check_keys(c, f, fpath, keys);
    const char *type = json_string_value(json_object_get(f, "type"));
    if (!type || strcmp(type, "Feature") != 0)
        problem(c, path_key(p, sizeof p, fpath, "type"), "must be \"Feature\"");
    if (!json_object_get(f, "geometry"))
        problem(c, path_key(p, sizeof p, fpath, "geometry"), "missing required field");
    return f;
}

/* ---- hydrology ----------------------------------------------------------------------- */

/* A list of {depth_m, …} rows with strictly increasing depths no deeper than the water
 * (depth_m ≤ 0 when the water depth itself is wrong: not compared then). */
static int check_profile_depth(ctx *c, const char *rpath, double z, double prev, int i, double depth_m)
{
    char p[128];
    path_key(p, sizeof p, rpath, "depth_m");
    if (i > 0 && !(z > prev)) {
        problem(c, p, "depths must increase down the profile, got %g after %g", z, prev);
        return -1;
    }
    if (depth_m > 0 && z > depth_m) {
        problem(c, p, "%g m is below the sea floor (depth_m %g)", z, depth_m);
        return -1;
    }
    return 0;
}

static double wrap_2pi(double a)
{
    a = fmod(a, 2 * M_PI);
    return a < 0 ? a + 2 * M_PI : a;
}

static void parse_hydrology(ctx *c, json_t *h, const char *base, msn_hydrology *hy)
{
    char p[128], rp[128];
    memset(hy, 0, sizeof *hy);
    hy->sound_speed_mps = 1500;
    hy->temperature_c = hy->salinity_psu = NAN;
    snprintf(hy->bottom, sizeof hy->bottom, "unknown");
    static const char *const keys[] = {"depth_m", "current", "current_profile", "sound_speed_mps",
                                       "sound_speed_profile", "sea_state", "bottom", "temperature_c",
                                       "salinity_psu", NULL};
    check_keys(c, h, base, keys);
    get_num(c, h, base, "depth_m", &hy->depth_m, 0, MSN_MAX_DEPTH_M, REQ | LO_OPEN);

    json_t *cur = json_object_get(h, "current");
    json_t *prof = json_object_get(h, "current_profile");
    if (cur && prof) {
        problem(c, path_key(p, sizeof p, base, "current_profile"),
                "give either \"current\" or \"current_profile\", not both");
    } else if (cur) {
        json_t *o = get_object(c, h, base, "current", 0);
        if (o) {
            path_key(p, sizeof p, base, "current");
            static const char *const ck[] = {"speed_mps", "toward_deg", NULL};
            check_keys(c, o, p, ck);
            double s = 0, t = 0;
            int a = get_num(c, o, p, "speed_mps", &s, 0, MSN_MAX_SPEED_MPS, REQ);
            int b = get_num(c, o, p, "toward_deg", &t, -360, 360, REQ);
            if (a > 0 && b > 0) {
                hy->n_layers = 1;
                hy->current[0] = (env_layer){0.0, s, wrap_2pi(t * DEG)};
            }
        }
    } else if (prof) {
        json_t *arr = get_array(c, h, base, "current_profile", 1, ENV_MAX_LAYERS, 0);
        path_key(p, sizeof p, base, "current_profile");
        int n = arr ? (int)json_array_size(arr) : 0, good = 1;
        double prev = 0;
        for (int i = 0; i < n; i++) {
            json_t *row = json_array_get(arr, i);
            path_idx(rp, sizeof rp, p, i);
            if (!json_is_object(row)) {
                problem(c, rp, "must be an object {depth_m, speed_mps, toward_deg}, got %s", type_name(row));
                good = 0;
                continue;
            }
            static const char *const rk[] = {"depth_m", "speed_mps", "toward_deg", NULL};
            check_keys(c, row, rp, rk);
            double z = 0, s = 0, t = 0;
            int a = get_num(c, row, rp, "depth_m", &z, 0, MSN_MAX_DEPTH_M, REQ);
            int b = get_num(c, row, rp, "speed_mps", &s, 0, MSN_MAX_SPEED_MPS, REQ);
            int d = get_num(c, row, rp, "toward_deg", &t, -360, 360, REQ);
            if (a > 0 && check_profile_depth(c, rp, z, prev, i, hy->depth_m) != 0)
                a = -1;
            if (a > 0)
                prev = z;
            good &= a > 0 && b > 0 && d > 0;
            hy->current[i] = (env_layer){z, s, wrap_2pi(t * DEG)};
        }
        hy->n_layers = good ? n : 0;
    }

    int have_c = get_num(c, h, base, "sound_speed_mps", &hy->sound_speed_mps, MSN_MIN_SOUND_MPS,
                         MSN_MAX_SOUND_MPS, 0);
    json_t *ssp = get_array(c, h, base, "sound_speed_profile", 1, MSN_MAX_SSP, 0);
    if (ssp) {
        path_key(p, sizeof p, base, "sound_speed_profile");
        int n = (int)json_array_size(ssp), good = 1;
        double prev = 0;
        for (int i = 0; i < n; i++) {
            json_t *row = json_array_get(ssp, i);
            path_idx(rp, sizeof rp, p, i);
            if (!json_is_object(row)) {
                problem(c, rp, "must be an object {depth_m, speed_mps}, got %s", type_name(row));
                good = 0;
                continue;
            }
            static const char *const rk[] = {"depth_m", "speed_mps", NULL};
            check_keys(c, row, rp, rk);
            double z = 0, s = 0;
            int a = get_num(c, row, rp, "depth_m", &z, 0, MSN_MAX_DEPTH_M, REQ);
            int b = get_num(c, row, rp, "speed_mps", &s, MSN_MIN_SOUND_MPS, MSN_MAX_SOUND_MPS, REQ);
            if (a > 0 && check_profile_depth(c, rp, z, prev, i, hy->depth_m) != 0)
                a = -1;
            if (a > 0)
                prev = z;
            good &= a > 0 && b > 0;
            hy->ssp_depth_m[i] = z;
            hy->ssp_speed_mps[i] = s;
        }
        hy->n_ssp = good ? n : 0;
        /* No scalar given: the profile's mean over the water column, held constant above
         * its first and below its last point (trapezoids between them). */
        if (good && have_c == 0) {
            double zmax = hy->depth_m > 0 ? hy->depth_m : hy->ssp_depth_m[n - 1];
            if (zmax > 0 && n > 1) {
                double sum = hy->ssp_speed_mps[0] * fmin(hy->ssp_depth_m[0], zmax);
                for (int i = 1; i < n && hy->ssp_depth_m[i - 1] < zmax; i++) {
                    double z0 = hy->ssp_depth_m[i - 1], z1 = fmin(hy->ssp_depth_m[i], zmax);
                    double c0 = hy->ssp_speed_mps[i - 1];
                    double c1 = c0 + (hy->ssp_speed_mps[i] - c0) * (z1 - z0) / (hy->ssp_depth_m[i] - z0);
                    sum += 0.5 * (c0 + c1) * (z1 - z0);
                }
                if (zmax > hy->ssp_depth_m[n - 1])
                    sum += hy->ssp_speed_mps[n - 1] * (zmax - hy->ssp_depth_m[n - 1]);
                hy->sound_speed_mps = sum / zmax;
            } else {
                hy->sound_speed_mps = hy->ssp_speed_mps[0];
            }
        }
    }
    get_int(c, h, base, "sea_state", &hy->sea_state, 0, 9, 0);
    get_string(c, h, base, "bottom", hy->bottom, sizeof hy->bottom, 0);
    /* the ranges Francois & Garrison fitted over (sonar.c) */
    get_num(c, h, base, "temperature_c", &hy->temperature_c, -2, 35, 0);
    get_num(c, h, base, "salinity_psu", &hy->salinity_psu, 0, 42, 0);
}

/* ---- sections ------------------------------------------------------------------------ */

/* {"lat", "lon"} at root[key] → degrees; 1 when valid. */
static int parse_latlon(ctx *c, json_t *root, const char *key, double *lat, double *lon)
{
    json_t *o = get_object(c, root, "", key, REQ);
    if (!o)
        return 0;
    static const char *const keys[] = {"lat", "lon", NULL};
    check_keys(c, o, key, keys);
    int a = get_num(c, o, key, "lat", lat, -90, 90, REQ);
    int b = get_num(c, o, key, "lon", lon, -180, 180, REQ);
    return a > 0 && b > 0;
}

static void parse_areas(ctx *c, json_t *root)
{
    msn_mission *m = c->m;
    int n;
    json_t *f = get_features(c, root, "areas", MSN_MAX_AREAS, REQ, &n);
    char fp[128], pp[128], p[128];
    for (int i = 0; i < n; i++) {
        msn_area *a = &m->areas[i];
        a->priority = 1;
        path_idx(fp, sizeof fp, "areas.features", i);
        json_t *feat = check_feature(c, json_array_get(f, i), fp);
        if (!feat)
            continue;
        json_t *props = get_object(c, feat, fp, "properties", REQ);
        path_key(pp, sizeof pp, fp, "properties");
        if (props) {
            static const char *const keys[] = {"name", "priority", "hydrology", NULL};
            check_keys(c, props, pp, keys);
            if (get_string(c, props, pp, "name", a->name, sizeof a->name, REQ) > 0) {
                for (int k = 0; k < i; k++)
                    if (strcmp(m->areas[k].name, a->name) == 0) {
                        problem(c, path_key(p, sizeof p, pp, "name"),
                                "duplicate area name \"%s\" (also areas.features[%d])", a->name, k);
                        break;
                    }
            }
            get_int(c, props, pp, "priority", &a->priority, 1, 100, 0);
            json_t *h = get_object(c, props, pp, "hydrology", REQ);
            if (h)
                parse_hydrology(c, h, path_key(p, sizeof p, pp, "hydrology"), &a->hydrology);
        }
        json_t *g = json_object_get(feat, "geometry");
        if (g && parse_polygon(c, g, path_key(p, sizeof p, fp, "geometry"), &a->poly, &a->area_m2) &&
            a->area_m2 > MSN_MAX_AREA_M2)
            problem(c, p, "area is %.1f km²; at most %.0f km² per area", a->area_m2 / 1e6,
                    MSN_MAX_AREA_M2 / 1e6);
    }
    m->n_areas = n;
}

static void parse_exclusions(ctx *c, json_t *root)
{
    msn_mission *m = c->m;
    int n;
    json_t *f = get_features(c, root, "exclusions", MSN_MAX_EXCLUSIONS, 0, &n);
    char fp[128], p[128];
    for (int i = 0; i < n; i++) {
        path_idx(fp, sizeof fp, "exclusions.features", i);
        m->exclusion_info[i] = (msn_exclusion){.clearance_m = NAN};
        json_t *feat = check_feature(c, json_array_get(f, i), fp);
        if (!feat)
            continue;
        /* properties are informative only: GeoJSON allows null */
        json_t *props = json_object_get(feat, "properties");
        if (props && !json_is_null(props)) {
            path_key(p, sizeof p, fp, "properties");
            if (!json_is_object(props)) {
                problem(c, p, "must be an object or null, got %s", type_name(props));
            } else {
                static const char *const keys[] = {"name", "reason", "clearance_m", NULL};
                check_keys(c, props, p, keys);
                get_string(c, props, p, "name", m->exclusion_info[i].name, sizeof m->exclusion_info[i].name, 0);
                get_string(c, props, p, "reason", m->exclusion_info[i].reason, sizeof m->exclusion_info[i].reason, 0);
                get_num(c, props, p, "clearance_m", &m->exclusion_info[i].clearance_m, 0, 2000, 0);
            }
        }
        double area;
        json_t *g = json_object_get(feat, "geometry");
        if (g)
            parse_polygon(c, g, path_key(p, sizeof p, fp, "geometry"), &m->exclusions[i], &area);
    }
    m->n_exclusions = n;
}

/* An object class's ground-truth positions: each inside one of its areas. */
static void parse_truth(ctx *c, json_t *obj, const char *op, msn_object *o)
{
    const msn_mission *m = c->m;
    json_t *arr = get_array(c, obj, op, "truth", 1, MSN_MAX_TRUTH, 0);
    int n = arr ? (int)json_array_size(arr) : 0;
    char p[128], ep[160], why[96];
    path_key(p, sizeof p, op, "truth");
    for (int k = 0; k < n; k++) {
        path_idx(ep, sizeof ep, p, k);
        double lon, lat, x, y;
        if (read_position(json_array_get(arr, k), &lon, &lat, why, sizeof why) != 0) {
            problem(c, ep, "%s", why);
            continue;
        }
        to_ned(c, lat, lon, &x, &y);
        int inside = 0;
        for (int a = 0; a < m->n_areas && !inside; a++) {
            int allowed = o->n_areas == 0;
            for (int q = 0; q < o->n_areas; q++)
                allowed |= o->area[q] == a;
            inside = allowed && ply_contains(&m->areas[a].poly, x, y);
        }
        if (!inside) {
            problem(c, ep, "[%g, %g] is not inside any area the object may be in", lon, lat);
            continue;
        }
        o->truth_x[o->n_truth] = x;
        o->truth_y[o->n_truth++] = y;
    }
}

static void parse_objects(ctx *c, json_t *root)
{
    msn_mission *m = c->m;
    json_t *arr = get_array(c, root, "", "objects", 1, MSN_MAX_OBJECTS, REQ);
    int n = arr ? (int)json_array_size(arr) : 0;
    char op[128], p[128], ep[128];
    for (int i = 0; i < n; i++) {
        msn_object *o = &m->objects[i];
        o->detectability = 1;
        path_idx(op, sizeof op, "objects", i);
        json_t *obj = json_array_get(arr, i);
        if (!json_is_object(obj)) {
            problem(c, op, "must be an object, got %s", type_name(obj));
            continue;
        }
        static const char *const keys[] = {"class", "size_m", "expected_count", "areas", "detectability",
                                           "truth", NULL};
        check_keys(c, obj, op, keys);
        get_string(c, obj, op, "class", o->cls, sizeof o->cls, REQ);
        json_t *sz = get_array(c, obj, op, "size_m", 3, 3, REQ);
        path_key(p, sizeof p, op, "size_m");
        for (int k = 0; sz && k < 3; k++)
            check_num(c, json_array_get(sz, k), path_idx(ep, sizeof ep, p, k), &o->size_m[k], 0, 1000,
                      LO_OPEN);
        get_int(c, obj, op, "expected_count", &o->expected_count, 1, 100000, REQ);
        get_num(c, obj, op, "detectability", &o->detectability, 0, 2, LO_OPEN);
        json_t *names = get_array(c, obj, op, "areas", 1, MSN_MAX_AREAS, 0);
        path_key(p, sizeof p, op, "areas");
        int na = names ? (int)json_array_size(names) : 0;
        for (int k = 0; k < na; k++) {
            json_t *s = json_array_get(names, k);
            path_idx(ep, sizeof ep, p, k);
            if (!json_is_string(s)) {
                problem(c, ep, "must be an area name, got %s", type_name(s));
                continue;
            }
            int idx = msn_find_area(m, json_string_value(s));
            if (idx < 0) {
                problem(c, ep, "unknown area \"%s\"", json_string_value(s));
                continue;
            }
            int dup = 0;
            for (int j = 0; j < o->n_areas; j++)
                dup |= o->area[j] == idx;
            if (dup) {
                problem(c, ep, "area \"%s\" is listed twice", json_string_value(s));
                continue;
            }
            o->area[o->n_areas++] = idx;
        }
        parse_truth(c, obj, op, o);
    }
    m->n_objects = n;
}

static void parse_requirements(ctx *c, json_t *root)
{
    msn_requirements *r = &c->m->req;
    const char *b = "requirements";
    r->law = MSN_LAW_EXPONENTIAL;
    r->camera_fov_deg[0] = 60;
    r->camera_fov_deg[1] = 45;
    r->clearance_m = NAN;
    r->max_position_error_m = NAN;
    r->surfacing = 1;
    json_t *o = get_object(c, root, "", b, REQ);
    if (!o)
        return;
    static const char *const keys[] = {"sensor", "range_m", "altitude_m", "pod", "overlap",
                                       "document_contacts", "max_duration_h", "energy_reserve", "pod_law",
                                       "nadir_gap_m", "margin_m", "camera_fov_deg", "clearance_m",
                                       "range_from_water", "max_position_error_m", "surfacing", NULL};
    check_keys(c, o, b, keys);
    static const char *const sensors[] = {"sidescan", "camera", "magnetometer", NULL};
    int sensor = 0;
    int have_sensor = get_enum(c, o, b, "sensor", sensors, &sensor, REQ);
    r->sensor = (msn_sensor)sensor;
    int have_range = get_num(c, o, b, "range_m", &r->range_m, 0, 5000, REQ | LO_OPEN);
    int have_alt = get_num(c, o, b, "altitude_m", &r->altitude_m, 0, 1000, REQ | LO_OPEN);
    get_num(c, o, b, "pod", &r->pod, 0, 1, REQ | LO_OPEN | HI_OPEN);
    get_num(c, o, b, "overlap", &r->overlap, 0, 1, REQ | HI_OPEN);
    get_bool(c, o, b, "document_contacts", &r->document_contacts, REQ);
    get_bool(c, o, b, "range_from_water", &r->range_from_water, 0);
    get_bool(c, o, b, "surfacing", &r->surfacing, 0);
    get_num(c, o, b, "max_position_error_m", &r->max_position_error_m, 0, 10000, LO_OPEN);
    get_num(c, o, b, "max_duration_h", &r->max_duration_h, 0, 10000, 0);
    get_num(c, o, b, "energy_reserve", &r->energy_reserve, 0, 1, REQ | HI_OPEN);
    static const char *const laws[] = {"exponential", "inverse-cube", "definite-range", NULL};
    int law = 0;
    get_enum(c, o, b, "pod_law", laws, &law, 0);
    r->law = (msn_pod_law)law;

    /* nadir gap: side-scan sees nothing under itself, g ≈ 2 h (PLANNING-NOTES §3); the
     * usable swath 2R − g must stay positive */
    int sidescan = have_sensor > 0 && r->sensor == MSN_SIDESCAN;
    double gap_max = have_range > 0 ? 2 * r->range_m : 2 * 5000.0;
    int have_gap = get_num(c, o, b, "nadir_gap_m", &r->nadir_gap_m, 0, gap_max, have_range > 0 ? HI_OPEN : 0);
    if (have_gap == 0 && sidescan && have_alt > 0) {
        r->nadir_gap_m = 2 * r->altitude_m;
        if (have_range > 0 && r->nadir_gap_m >= 2 * r->range_m)
            problem(c, "requirements.altitude_m",
                    "side-scan altitude %g m leaves no usable swath at range %g m (nadir gap 2 × altitude "
                    "must be below 2 × range)", r->altitude_m, r->range_m);
    }
    if (have_range > 0)
        get_num(c, o, b, "margin_m", &r->margin_m, 0, r->range_m, HI_OPEN);
    else
        get_num(c, o, b, "margin_m", &r->margin_m, 0, 5000, 0);
    get_num(c, o, b, "clearance_m", &r->clearance_m, 0, 2000, 0);
    json_t *fov = get_array(c, o, b, "camera_fov_deg", 2, 2, 0);
    char p[128], ep[128];
    path_key(p, sizeof p, b, "camera_fov_deg");
    for (int k = 0; fov && k < 2; k++)
        check_num(c, json_array_get(fov, k), path_idx(ep, sizeof ep, p, k), &r->camera_fov_deg[k], 0, 180,
                  LO_OPEN | HI_OPEN);
}

/* A vehicle file name: letters, digits, '.', '_', '-', not starting with '.', so it
 * can never name a path outside the vehicle directory. */
static int vehicle_name_ok(const char *s)
{
    if (!*s || *s == '.')
        return 0;
    for (; *s; s++)
        if (!((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || (*s >= '0' && *s <= '9') ||
              *s == '.' || *s == '_' || *s == '-'))
            return 0;
    return 1;
}

static void parse_fleet(ctx *c, json_t *root)
{
    msn_fleet *f = &c->m->fleet;
    const char *b = "fleet";
    f->hotel_w = 15;
    f->payload_w = 20;
    f->buoy = 1;
    f->report_interval_s = 1800;
    json_t *o = get_object(c, root, "", b, REQ);
    if (!o)
        return;
    static const char *const keys[] = {"vehicle", "count", "formation", "cruise_speed_mps", "endurance_wh",
                                       "hotel_w", "payload_w", "buoy", "report_interval_s", NULL};
    check_keys(c, o, b, keys);
    if (get_string(c, o, b, "vehicle", f->vehicle, sizeof f->vehicle, REQ) > 0 && !vehicle_name_ok(f->vehicle))
        problem(c, "fleet.vehicle", "must be a vehicle file name (letters, digits, '.', '_', '-'), got \"%s\"",
                f->vehicle);
    get_int(c, o, b, "count", &f->count, 1, 16, REQ);
    static const char *const forms[] = {"line-abreast", "echelon", "column", "partition", NULL};
    int form = 0;
    get_enum(c, o, b, "formation", forms, &form, REQ);
    f->formation = (msn_formation)form;
    get_num(c, o, b, "cruise_speed_mps", &f->cruise_speed_mps, 0, MSN_MAX_SPEED_MPS, REQ | LO_OPEN);
    get_num(c, o, b, "endurance_wh", &f->endurance_wh, 0, 1e5, REQ | LO_OPEN);
    get_num(c, o, b, "hotel_w", &f->hotel_w, 0, 1e5, 0);
    get_num(c, o, b, "payload_w", &f->payload_w, 0, 1e5, 0);
    get_bool(c, o, b, "buoy", &f->buoy, 0);
    get_num(c, o, b, "report_interval_s", &f->report_interval_s, 120, 86400, 0);
}

static void parse_root(ctx *c, json_t *root)
{
    msn_mission *m = c->m;
    static const char *const keys[] = {"name", "origin", "launch", "areas", "exclusions",
                                       "transit_hydrology", "objects", "requirements", "fleet", NULL};
    check_keys(c, root, "", keys);
    get_string(c, root, "", "name", m->name, sizeof m->name, REQ);

    if (parse_latlon(c, root, "origin", &m->origin_lat_deg, &m->origin_lon_deg)) {
        shl_err e;
        shl_err_clear(&e);
        if (geo_frame_init(&m->frame, m->origin_lat_deg * DEG, m->origin_lon_deg * DEG, 0.0, &e) == SHL_OK)
            c->frame_ok = 1;
        else
            problem(c, e.field, "%s", e.msg);
    }
    if (parse_latlon(c, root, "launch", &m->launch_lat_deg, &m->launch_lon_deg) && c->frame_ok) {
        to_ned(c, m->launch_lat_deg, m->launch_lon_deg, &m->launch_x, &m->launch_y);
        double d = hypot(m->launch_x, m->launch_y);
        if (d > MSN_MAX_RANGE_M)
            problem(c, "launch", "%.1f km from the mission origin; at most %.0f km", d / 1000,
                    MSN_MAX_RANGE_M / 1000);
    }
    parse_areas(c, root);
    parse_exclusions(c, root);
    json_t *t = get_object(c, root, "", "transit_hydrology", REQ);
    if (t)
        parse_hydrology(c, t, "transit_hydrology", &m->transit);
    parse_objects(c, root);
    parse_requirements(c, root);
    parse_fleet(c, root);

    /* the vehicle must fly above the sea floor of every area */
    if (m->req.altitude_m > 0)
        for (int i = 0; i < m->n_areas; i++) {
            double depth = m->areas[i].hydrology.depth_m;
            if (depth > 0 && m->req.altitude_m >= depth) {
                char p[128];
                snprintf(p, sizeof p, "areas.features[%d].properties.hydrology.depth_m", i);
                problem(c, p, "water depth %g m must exceed the survey altitude requirements.altitude_m = %g m",
                        depth, m->req.altitude_m);
            }
        }
}

shl_code msn_parse(const char *text, size_t len, msn_mission *m, msn_errors *errs)
{
    msn_errors local;
    if (!errs)
        errs = &local;
    memset(errs, 0, sizeof *errs);
    memset(m, 0, sizeof *m);
    ctx c = {errs, m, 0};
    if (!text) {
        problem(&c, "", "no document given");
        return SHL_EINVAL;
    }
    if (len > MSN_MAX_BYTES) {
        problem(&c, "", "document is %zu bytes; at most %u", len, MSN_MAX_BYTES);
        return SHL_EINVAL;
    }
    json_error_t je;
    json_t *root = json_loadb(text, len, JSON_REJECT_DUPLICATES, &je);
    if (!root) {
        problem(&c, "", "not valid JSON at line %d column %d: %s", je.line, je.column, je.text);
        return SHL_EINVAL;
    }
    if (!json_is_object(root))
        problem(&c, "", "a mission document is a JSON object, got %s", type_name(root));
    else
        parse_root(&c, root);
    json_decref(root);
    if (errs->n > 0) {
        memset(m, 0, sizeof *m); /* nothing half-filled escapes */
        return SHL_EINVAL;
    }
    return SHL_OK;
}

int msn_find_area(const msn_mission *m, const char *name)
{
    if (!m || !name)
        return -1;
    for (int i = 0; i < m->n_areas; i++)
        if (strcmp(m->areas[i].name, name) == 0)
            return i;
    return -1;
}
