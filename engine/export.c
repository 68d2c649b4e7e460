/* SPDX-License-Identifier: MIT
 * export.c — plan formats (see export.h). */
#include "export.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define R2D (180.0 / M_PI)

void exp_lonlat(const msn_mission *m, double x, double y, double *lon, double *lat)
{
    double ned[3] = {x, y, 0}, h;
    geo_from_ned(&m->frame, ned, lat, lon, &h);
    *lon *= R2D;
    *lat *= R2D;
}

void exp_ned(const msn_mission *m, double lon, double lat, double *x, double *y)
{
    double ned[3];
    geo_to_ned(&m->frame, lat / R2D, lon / R2D, 0.0, ned);
    *x = ned[0];
    *y = ned[1];
}

static json_t *point(const msn_mission *m, double x, double y, double z)
{
    double lon, lat;
    exp_lonlat(m, x, y, &lon, &lat);
    json_t *a = json_array();
    json_array_append_new(a, json_real(round(lon * 1e7) / 1e7));
    json_array_append_new(a, json_real(round(lat * 1e7) / 1e7));
    json_array_append_new(a, json_real(round(z * 100) / 100));
    return a;
}

static json_t *leg_path(const msn_mission *m, const pln_plan *p, const pln_leg *l)
{
    json_t *path = json_array();
    for (int i = 0; i < l->n; i++)
        json_array_append_new(path, point(m, p->px[l->first + i], p->py[l->first + i], p->pz[l->first + i]));
    return path;
}

static json_t *num(double v)
{
    return isfinite(v) ? json_real(round(v * 1000) / 1000) : json_null();
}

json_t *exp_plan_json(const msn_mission *m, const pln_plan *p)
{
    json_t *root = json_object(), *vs = json_array();
    for (int k = 0; k < p->n_vehicles; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        json_t *jv = json_object(), *legs = json_array();
        json_object_set_new(jv, "id", json_integer(v->id));
        json_object_set_new(jv, "role", json_string(v->leader ? "leader" : "follower"));
        for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
            const pln_leg *l = &p->legs[i];
            json_t *jl = json_object();
            json_object_set_new(jl, "kind", json_string(pln_leg_kind_name(l->kind)));
            json_object_set_new(jl, "path", leg_path(m, p, l));
            json_object_set_new(jl, "t_start_s", num(l->t_start_s));
            json_object_set_new(jl, "t_end_s", num(l->t_end_s));
            json_object_set_new(jl, "length_m", num(l->length_m));
            json_object_set_new(jl, "area", l->area >= 0 ? json_string(m->areas[l->area].name) : json_null());
            json_array_append_new(legs, jl);
        }
        json_object_set_new(jv, "legs", legs);
        json_array_append_new(vs, jv);
    }
    json_object_set_new(root, "vehicles", vs);
    json_t *s = json_object();
    json_object_set_new(s, "feasible", json_boolean(p->feasible));
    json_object_set_new(s, "meets_requirements", json_boolean(p->meets_requirements));
    json_object_set_new(s, "clearance_m", num(p->clearance_m));
    json_object_set_new(s, "keepout_m", num(p->keepout_m));
    json_object_set_new(s, "keepout_inside_m", num(p->keepout_inside_m));
    json_object_set_new(s, "keepout_legs", json_integer(p->keepout_legs));
    json_t *w = json_array();
    for (int i = 0; i < p->n_warnings; i++)
        json_array_append_new(w, json_string(p->warnings[i]));
    json_object_set_new(s, "warnings", w);
    json_object_set_new(s, "duration_s", num(p->duration_s));
    json_object_set_new(s, "coverage_length_m", num(p->coverage_length_m));
    json_object_set_new(s, "transit_length_m", num(p->transit_length_m));
    json_object_set_new(s, "turns", json_integer(p->turns));
    json_t *en = json_array();
    for (int k = 0; k < p->n_vehicles; k++)
        json_array_append_new(en, num(p->vehicles[k].energy_wh));
    json_object_set_new(s, "energy_wh", en);
    json_object_set_new(s, "energy_budget_wh", num(p->energy_budget_wh));
    json_object_set_new(s, "sweep_width_m", num(p->sweep_width_m));
    json_object_set_new(s, "turn_radius_m", num(p->turn_radius_m));
    json_object_set_new(s, "cruise_power_w", num(p->cruise_power_w));
    json_object_set_new(s, "pod_law", json_string(m->req.law == MSN_LAW_EXPONENTIAL ? "exponential"
                                                  : m->req.law == MSN_LAW_INVERSE_CUBE ? "inverse-cube"
                                                                                       : "definite-range"));
    json_object_set_new(s, "p_all_found", num(p->p_all_found));
    json_object_set_new(s, "documentation_m", num(p->documentation_m));
    json_object_set_new(s, "documentation_s", num(p->documentation_s));
    json_object_set_new(s, "expected_detections", num(p->expected_detections));
    if (!p->feasible) {
        json_t *fix = json_object();
        json_object_set_new(fix, "shortfall_wh", num(p->shortfall_wh));
        json_object_set_new(fix, "shortfall_s", num(p->shortfall_s));
        json_object_set_new(fix, "drop_lowest_priority_areas", p->fix_drop_areas ? json_integer(p->fix_drop_areas) : json_null());
        json_object_set_new(fix, "pod", p->fix_pod > 0 ? num(p->fix_pod) : json_null());
        json_object_set_new(fix, "vehicles", p->fix_vehicles ? json_integer(p->fix_vehicles) : json_null());
        json_object_set_new(s, "proposed_fix", fix);
    }
    json_t *as = json_array();
    for (int i = 0; i < p->n_areas; i++) {
        const pln_area_summary *a = &p->areas[i];
        json_t *ja = json_object();
        json_object_set_new(ja, "name", json_string(m->areas[a->area].name));
        json_object_set_new(ja, "sweep_angle_deg", num(a->sweep_angle_rad * R2D));
        json_object_set_new(ja, "line_spacing_m", num(a->line_spacing_m));
        json_object_set_new(ja, "lanes", json_integer(a->lanes));
        json_object_set_new(ja, "cells", json_integer(a->cells));
        json_object_set_new(ja, "coverage_factor", num(a->coverage_factor));
        json_object_set_new(ja, "pod_expected", num(a->pod_expected));
        json_object_set_new(ja, "pod_interior", num(a->pod_interior));
        json_object_set_new(ja, "pod_shortfall", num(a->pod_shortfall));
        json_object_set_new(ja, "keepout_m2", num(a->keepout_m2));
        json_object_set_new(ja, "coverage_length_m", num(a->coverage_m));
        json_object_set_new(ja, "path_length_m", num(a->path_m));
        json_object_set_new(ja, "lower_bound_m", num(a->lower_bound_m));
        json_object_set_new(ja, "path_to_bound_ratio", num(a->path_m / a->lower_bound_m));
        json_object_set_new(ja, "formation_makespan_m", num(a->formation_makespan_m));
        json_object_set_new(ja, "partition_makespan_m", num(a->partition_makespan_m));
        json_t *objs = json_array();
        for (int o = 0; o < a->n_objects; o++) {
            json_t *jo = json_object();
            json_object_set_new(jo, "class", json_string(m->objects[a->object[o]].cls));
            json_object_set_new(jo, "pod", num(a->object_pod[o]));
            json_object_set_new(jo, "pod_interior", num(a->object_pod_interior[o]));
            json_array_append_new(objs, jo);
        }
        json_object_set_new(ja, "objects", objs);
        json_array_append_new(as, ja);
    }
    json_object_set_new(s, "areas", as);
    json_object_set_new(root, "summary", s);
    return root;
}

/* Ring r closed, walked backwards: (north, east) → (lon, lat) is a reflection, so the
 * normalised rings (shell counter-clockwise in x, y) come out with the shell
 * counter-clockwise in lon/lat, RFC 7946's right-hand rule. */
static json_t *ring_coords(const msn_mission *m, const ply_polygon *p, int r)
{
    json_t *ring = json_array();
    int n = ply_ring_size(p, r);
    const ply_pt *q = p->pts + p->ring_start[r];
    for (int i = 0; i <= n; i++) {
        double lon, lat;
        const ply_pt *v = &q[(n - i) % n];
        exp_lonlat(m, v->x, v->y, &lon, &lat);
        json_t *c = json_array();
        json_array_append_new(c, json_real(round(lon * 1e7) / 1e7));
        json_array_append_new(c, json_real(round(lat * 1e7) / 1e7));
        json_array_append_new(ring, c);
    }
    return ring;
}

json_t *exp_polygon_geometry(const msn_mission *m, const ply_polygon *p)
{
    json_t *g = json_object(), *coords = json_array();
    for (int r = 0; r < p->n_rings; r++)
        json_array_append_new(coords, ring_coords(m, p, r));
    json_object_set_new(g, "type", json_string("Polygon"));
    json_object_set_new(g, "coordinates", coords);
    return g;
}

static json_t *polygon_feature(const msn_mission *m, const ply_polygon *p, const char *role, const char *name)
{
    json_t *f = json_object(), *pr = json_object();
    json_object_set_new(f, "type", json_string("Feature"));
    json_object_set_new(f, "geometry", exp_polygon_geometry(m, p));
    json_object_set_new(pr, "role", json_string(role));
    if (name)
        json_object_set_new(pr, "name", json_string(name));
    json_object_set_new(f, "properties", pr);
    return f;
}

json_t *exp_plan_geojson(const msn_mission *m, const pln_plan *p)
{
    json_t *fc = json_object(), *fs = json_array();
    json_object_set_new(fc, "type", json_string("FeatureCollection"));
    for (int i = 0; i < m->n_areas; i++)
        json_array_append_new(fs, polygon_feature(m, &m->areas[i].poly, "area", m->areas[i].name));
    for (int i = 0; i < m->n_exclusions; i++)
        json_array_append_new(fs, polygon_feature(m, &m->exclusions[i], "exclusion", NULL));
    for (int i = 0; i < p->n_legs; i++) {
        const pln_leg *l = &p->legs[i];
        json_t *f = json_object(), *g = json_object(), *pr = json_object();
        json_object_set_new(g, "type", json_string("LineString"));
        json_object_set_new(g, "coordinates", leg_path(m, p, l));
        json_object_set_new(f, "type", json_string("Feature"));
        json_object_set_new(f, "geometry", g);
        json_object_set_new(pr, "role", json_string("leg"));
        json_object_set_new(pr, "vehicle", json_integer(l->vehicle));
        json_object_set_new(pr, "kind", json_string(pln_leg_kind_name(l->kind)));
        json_object_set_new(pr, "t_start_s", num(l->t_start_s));
        json_object_set_new(pr, "t_end_s", num(l->t_end_s));
        json_object_set_new(f, "properties", pr);
        json_array_append_new(fs, f);
    }
    json_object_set_new(fc, "features", fs);
    return fc;
}

/* A growing string buffer for the text formats. */
typedef struct sbuf {
    char *s;
    size_t n, cap;
    int failed;
} sbuf;

static void sb_printf(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static void sb_printf(sbuf *b, const char *fmt, ...)
{
    if (b->failed)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int k = vsnprintf(b->s ? b->s + b->n : NULL, b->s ? b->cap - b->n : 0, fmt, ap);
        va_end(ap);
        if (k < 0) {
            b->failed = 1;
            return;
        }
        if (b->s && b->n + (size_t)k < b->cap) {
            b->n += (size_t)k;
            return;
        }
        size_t cap = (b->cap ? b->cap * 2 : 65536) + (size_t)k;
        char *ns = realloc(b->s, cap);
        if (!ns) {
            b->failed = 1;
            return;
        }
        b->s = ns;
        b->cap = cap;
    }
}

static char *sb_done(sbuf *b)
{
    if (b->failed) {
        free(b->s);
        return NULL;
    }
    return b->s;
}

static void xml_text(sbuf *b, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '<': sb_printf(b, "&lt;"); break;
        case '>': sb_printf(b, "&gt;"); break;
        case '&': sb_printf(b, "&amp;"); break;
        case '"': sb_printf(b, "&quot;"); break;
        default: sb_printf(b, "%c", *s);
        }
    }
}

char *exp_plan_kml(const msn_mission *m, const pln_plan *p)
{
    sbuf b = {0};
    sb_printf(&b, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n<name>");
    xml_text(&b, m->name);
    sb_printf(&b, "</name>\n");
    for (int k = 0; k < p->n_vehicles; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        sb_printf(&b, "<Folder><name>vehicle %d (%s)</name>\n", v->id, v->leader ? "leader" : "follower");
        for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
            const pln_leg *l = &p->legs[i];
            sb_printf(&b, "<Placemark><name>%s %d</name><LineString><altitudeMode>absolute</altitudeMode><coordinates>",
                      pln_leg_kind_name(l->kind), i - v->first_leg);
            for (int j = 0; j < l->n; j++) {
                double lon, lat;
                exp_lonlat(m, p->px[l->first + j], p->py[l->first + j], &lon, &lat);
                sb_printf(&b, "%s%.7f,%.7f,%.2f", j ? " " : "", lon, lat, -p->pz[l->first + j]);
            }
            sb_printf(&b, "</coordinates></LineString></Placemark>\n");
        }
        sb_printf(&b, "</Folder>\n");
    }
    sb_printf(&b, "</Document>\n</kml>\n");
    return sb_done(&b);
}

char *exp_plan_csv(const msn_mission *m, const pln_plan *p)
{
    sbuf b = {0};
    sb_printf(&b, "vehicle,leg,kind,area,point,lon,lat,depth_m,t_start_s,t_end_s\n");
    for (int k = 0; k < p->n_vehicles; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
            const pln_leg *l = &p->legs[i];
            for (int j = 0; j < l->n; j++) {
                double lon, lat;
                exp_lonlat(m, p->px[l->first + j], p->py[l->first + j], &lon, &lat);
                sb_printf(&b, "%d,%d,%s,", v->id, i - v->first_leg, pln_leg_kind_name(l->kind));
                if (l->area >= 0) { /* names are validated, but quote commas and quotes anyway */
                    sb_printf(&b, "\"");
                    for (const char *c = m->areas[l->area].name; *c; c++)
                        sb_printf(&b, *c == '"' ? "\"\"" : "%c", *c);
                    sb_printf(&b, "\"");
                }
                sb_printf(&b, ",%d,%.7f,%.7f,%.2f,%.1f,%.1f\n", j, lon, lat, p->pz[l->first + j],
                          l->t_start_s, l->t_end_s);
            }
        }
    }
    return sb_done(&b);
}

json_t *exp_plan_qgc(const msn_mission *m, const pln_plan *p, int vehicle)
{
    if (vehicle < 0 || vehicle >= p->n_vehicles)
        return NULL;
    const pln_vehicle *v = &p->vehicles[vehicle];
    json_t *root = json_object(), *mission = json_object(), *items = json_array();
    int seq = 1;
    double last_x = NAN, last_y = NAN;
    for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
        const pln_leg *l = &p->legs[i];
        for (int j = 0; j < l->n; j++) {
            double x = p->px[l->first + j], y = p->py[l->first + j];
            if (x == last_x && y == last_y)
                continue; /* a leg starts where the last one ended */
            last_x = x;
            last_y = y;
            double lon, lat;
            exp_lonlat(m, x, y, &lon, &lat);
            json_t *it = json_object(), *params = json_array();
            json_object_set_new(it, "type", json_string("SimpleItem"));
            json_object_set_new(it, "command", json_integer(16)); /* MAV_CMD_NAV_WAYPOINT */
            json_object_set_new(it, "frame", json_integer(0));    /* MAV_FRAME_GLOBAL */
            json_object_set_new(it, "doJumpId", json_integer(seq++));
            json_object_set_new(it, "autoContinue", json_true());
            double prm[7] = {0, 0, 0, NAN, lat, lon, -p->pz[l->first + j]};
            for (int q = 0; q < 7; q++)
                json_array_append_new(params, isfinite(prm[q]) ? json_real(prm[q]) : json_null());
            json_object_set_new(it, "params", params);
            json_object_set_new(it, "Altitude", json_real(-p->pz[l->first + j]));
            json_object_set_new(it, "AltitudeMode", json_integer(2));
            json_array_append_new(items, it);
        }
    }
    json_object_set_new(root, "fileType", json_string("Plan"));
    json_object_set_new(root, "version", json_integer(1));
    json_object_set_new(root, "groundStation", json_string("Shoal"));
    json_object_set_new(mission, "version", json_integer(2));
    json_object_set_new(mission, "firmwareType", json_integer(0));
    json_object_set_new(mission, "vehicleType", json_integer(12)); /* MAV_TYPE_SUBMARINE */
    json_object_set_new(mission, "cruiseSpeed", json_real(m->fleet.cruise_speed_mps));
    json_object_set_new(mission, "hoverSpeed", json_real(m->fleet.cruise_speed_mps));
    double hl, hlat;
    exp_lonlat(m, m->launch_x, m->launch_y, &hl, &hlat);
    json_t *home = json_array();
    json_array_append_new(home, json_real(hlat));
    json_array_append_new(home, json_real(hl));
    json_array_append_new(home, json_real(0));
    json_object_set_new(mission, "plannedHomePosition", home);
    json_object_set_new(mission, "items", items);
    json_object_set_new(root, "mission", mission);
    json_t *geo = json_object(), *rally = json_object();
    json_object_set_new(geo, "version", json_integer(2));
    json_object_set_new(geo, "circles", json_array());
    json_object_set_new(geo, "polygons", json_array());
    json_object_set_new(root, "geoFence", geo);
    json_object_set_new(rally, "version", json_integer(2));
    json_object_set_new(rally, "points", json_array());
    json_object_set_new(root, "rallyPoints", rally);
    return root;
}
