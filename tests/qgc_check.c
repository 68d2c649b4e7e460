/* SPDX-License-Identifier: MIT
 * qgc_check.c — QGroundControl plan-file rules for the suites (see qgc_check.h). The
 * rules, from QGC's format description and its loader's key checks:
 *  - root: fileType "Plan", version 1, groundStation (string), and the objects mission,
 *    geoFence, rallyPoints;
 *  - mission: version 2, firmwareType (number), plannedHomePosition [lat, lon, alt] and
 *    items (array) required; vehicleType, cruiseSpeed, hoverSpeed numbers when present;
 *  - a SimpleItem: type, command and frame (numbers), params (7 numbers or nulls: null
 *    is QGC's NaN), autoContinue (boolean), doJumpId (number when present; Shoal
 *    promises 1, 2, … increasing); Altitude, AltitudeMode and AMSLAltAboveTerrain come
 *    as a set — once one is there all three must be, each a number (null allowed);
 *  - geoFence: version 2, circles and polygons arrays; each polygon version 1,
 *    inclusion (boolean) and polygon, at least 3 [lat, lon] vertices;
 *  - rallyPoints: version 2, points (array).
 * Beyond QGC's rules, what Shoal's exports promise: a NAV_WAYPOINT's params[4..6] are
 * lat, lon, Altitude; the frame matches AltitudeMode (relative: 3, absolute: 0); no
 * two consecutive items at the same place and altitude. */
#include "qgc_check.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static int fail(char *why, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

static int fail(char *why, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, n, fmt, ap);
    va_end(ap);
    return -1;
}

static int is_num_or_null(const json_t *v)
{
    return json_is_number(v) || json_is_null(v);
}

/* Key k of o must have the JSON type `type` ('n' number, 'N' number or null, 's'
 * string, 'b' boolean, 'a' array, 'o' object). */
static int need(const json_t *o, const char *base, const char *k, char type, char *why, size_t n)
{
    const json_t *v = json_object_get(o, k);
    if (!v)
        return fail(why, n, "%s.%s: missing", base, k);
    int ok = type == 'n' ? json_is_number(v) : type == 'N' ? is_num_or_null(v) : type == 's' ? json_is_string(v)
           : type == 'b' ? json_is_boolean(v) : type == 'a' ? json_is_array(v) : json_is_object(v);
    return ok ? 0 : fail(why, n, "%s.%s: wrong type", base, k);
}

static int int_is(const json_t *o, const char *k, int want)
{
    const json_t *v = json_object_get(o, k);
    return json_is_number(v) && json_number_value(v) == want;
}

static int check_item(const json_t *it, int i, double *prev_id, qgc_counts *c, double prev[3], char *why, size_t n)
{
    char b[48];
    snprintf(b, sizeof b, "mission.items[%d]", i);
    if (!json_is_object(it))
        return fail(why, n, "%s: not an object", b);
    if (need(it, b, "type", 's', why, n) || need(it, b, "command", 'n', why, n) || need(it, b, "frame", 'n', why, n) ||
        need(it, b, "params", 'a', why, n) || need(it, b, "autoContinue", 'b', why, n))
        return -1;
    if (strcmp(json_string_value(json_object_get(it, "type")), "SimpleItem"))
        return fail(why, n, "%s.type: not SimpleItem", b);
    const json_t *prm = json_object_get(it, "params");
    if (json_array_size(prm) != 7)
        return fail(why, n, "%s.params: %zu values, not 7", b, json_array_size(prm));
    for (size_t k = 0; k < 7; k++)
        if (!is_num_or_null(json_array_get(prm, k)))
            return fail(why, n, "%s.params[%zu]: not a number or null", b, k);
    const json_t *id = json_object_get(it, "doJumpId");
    if (id) {
        if (!json_is_number(id))
            return fail(why, n, "%s.doJumpId: not a number", b);
        if (json_number_value(id) <= *prev_id)
            return fail(why, n, "%s.doJumpId: %g does not increase", b, json_number_value(id));
        *prev_id = json_number_value(id);
    }
    int has = !!json_object_get(it, "Altitude") + !!json_object_get(it, "AltitudeMode") +
              !!json_object_get(it, "AMSLAltAboveTerrain");
    if (has && (need(it, b, "Altitude", 'N', why, n) || need(it, b, "AltitudeMode", 'N', why, n) ||
                need(it, b, "AMSLAltAboveTerrain", 'N', why, n)))
        return -1;
    if (json_number_value(json_object_get(it, "command")) != 16)
        return 0;
    /* NAV_WAYPOINT: Shoal's promises */
    if (has != 3)
        return fail(why, n, "%s: a waypoint without Altitude, AltitudeMode, AMSLAltAboveTerrain", b);
    double lat = json_number_value(json_array_get(prm, 4)), lon = json_number_value(json_array_get(prm, 5));
    double alt = json_number_value(json_array_get(prm, 6));
    if (!json_is_number(json_array_get(prm, 4)) || !json_is_number(json_array_get(prm, 5)) ||
        !json_is_number(json_array_get(prm, 6)) || fabs(lat) > 90 || fabs(lon) > 180)
        return fail(why, n, "%s.params: lat/lon/alt missing or out of range", b);
    if (fabs(alt - json_number_value(json_object_get(it, "Altitude"))) > 1e-6)
        return fail(why, n, "%s.Altitude: %g is not params[6] %g", b, json_number_value(json_object_get(it, "Altitude")),
                    alt);
    int mode = (int)json_number_value(json_object_get(it, "AltitudeMode"));
    int frame = (int)json_number_value(json_object_get(it, "frame"));
    if ((mode == 1 && frame != 3) || (mode == 2 && frame != 0) || (mode != 1 && mode != 2))
        return fail(why, n, "%s: AltitudeMode %d with frame %d", b, mode, frame);
    if (i > 0 && lat == prev[0] && lon == prev[1]) {
        if (alt == prev[2])
            return fail(why, n, "%s: the same as the item before", b);
        c->depth_changes++;
    }
    prev[0] = lat;
    prev[1] = lon;
    prev[2] = alt;
    c->min_alt = fmin(c->min_alt, alt);
    c->max_alt = fmax(c->max_alt, alt);
    return 0;
}

static int check_fence(const json_t *g, qgc_counts *c, char *why, size_t n)
{
    if (need(g, "geoFence", "version", 'n', why, n) || need(g, "geoFence", "circles", 'a', why, n) ||
        need(g, "geoFence", "polygons", 'a', why, n))
        return -1;
    if (!int_is(g, "version", 2))
        return fail(why, n, "geoFence.version: not 2");
    const json_t *ps = json_object_get(g, "polygons");
    for (size_t i = 0; i < json_array_size(ps); i++) {
        const json_t *p = json_array_get(ps, i);
        char b[48];
        snprintf(b, sizeof b, "geoFence.polygons[%zu]", i);
        if (need(p, b, "version", 'n', why, n) || need(p, b, "inclusion", 'b', why, n) ||
            need(p, b, "polygon", 'a', why, n))
            return -1;
        if (!int_is(p, "version", 1))
            return fail(why, n, "%s.version: not 1", b);
        const json_t *v = json_object_get(p, "polygon");
        if (json_array_size(v) < 3)
            return fail(why, n, "%s.polygon: %zu vertices", b, json_array_size(v));
        for (size_t k = 0; k < json_array_size(v); k++) {
            const json_t *q = json_array_get(v, k);
            if (json_array_size(q) < 2 || !json_is_number(json_array_get(q, 0)) ||
                !json_is_number(json_array_get(q, 1)) || fabs(json_number_value(json_array_get(q, 0))) > 90 ||
                fabs(json_number_value(json_array_get(q, 1))) > 180)
                return fail(why, n, "%s.polygon[%zu]: not [lat, lon]", b, k);
        }
        if (json_is_true(json_object_get(p, "inclusion")))
            c->fences_incl++;
        else
            c->fences_excl++;
    }
    return 0;
}

int qgc_check(const json_t *plan, qgc_counts *out, char *why, size_t n)
{
    qgc_counts c = {0, 0, 0, 0, INFINITY, -INFINITY};
    if (!json_is_object(plan))
        return fail(why, n, "not a JSON object");
    if (need(plan, "", "fileType", 's', why, n) || need(plan, "", "version", 'n', why, n) ||
        need(plan, "", "groundStation", 's', why, n) || need(plan, "", "mission", 'o', why, n) ||
        need(plan, "", "geoFence", 'o', why, n) || need(plan, "", "rallyPoints", 'o', why, n))
        return -1;
    if (strcmp(json_string_value(json_object_get(plan, "fileType")), "Plan"))
        return fail(why, n, "fileType: not Plan");
    if (!int_is(plan, "version", 1))
        return fail(why, n, "version: not 1");
    const json_t *m = json_object_get(plan, "mission");
    if (need(m, "mission", "version", 'n', why, n) || need(m, "mission", "firmwareType", 'n', why, n) ||
        need(m, "mission", "plannedHomePosition", 'a', why, n) || need(m, "mission", "items", 'a', why, n))
        return -1;
    if (!int_is(m, "version", 2))
        return fail(why, n, "mission.version: not 2");
    static const char *const opt[] = {"vehicleType", "cruiseSpeed", "hoverSpeed", "globalPlanAltitudeMode"};
    for (int i = 0; i < 4; i++)
        if (json_object_get(m, opt[i]) && need(m, "mission", opt[i], 'n', why, n))
            return -1;
    const json_t *home = json_object_get(m, "plannedHomePosition");
    if (json_array_size(home) != 3)
        return fail(why, n, "mission.plannedHomePosition: not [lat, lon, alt]");
    for (size_t i = 0; i < 3; i++)
        if (!json_is_number(json_array_get(home, i)))
            return fail(why, n, "mission.plannedHomePosition[%zu]: not a number", i);
    const json_t *items = json_object_get(m, "items");
    double prev_id = 0, prev[3] = {NAN, NAN, NAN};
    for (size_t i = 0; i < json_array_size(items); i++)
        if (check_item(json_array_get(items, i), (int)i, &prev_id, &c, prev, why, n))
            return -1;
    c.items = (int)json_array_size(items);
    if (check_fence(json_object_get(plan, "geoFence"), &c, why, n))
        return -1;
    const json_t *r = json_object_get(plan, "rallyPoints");
    if (need(r, "rallyPoints", "version", 'n', why, n) || need(r, "rallyPoints", "points", 'a', why, n))
        return -1;
    if (!int_is(r, "version", 2))
        return fail(why, n, "rallyPoints.version: not 2");
    if (out)
        *out = c;
    return 0;
}
