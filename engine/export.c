/* SPDX-License-Identifier: MIT
 * export.c — plan formats (see export.h): it owns how a plan and its mission look in
 * the formats other tools read — which features and items they hold, their names and
 * numbering, the vertical convention, the QGroundControl plan-file rules (the keys its
 * loader requires, the turn simplification, the fences) and the stored zip that carries
 * one .plan per vehicle. Everything is built in memory; the callers write it. */
#include "export.h"
#include "sonar.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define R2D (180.0 / M_PI)
#define EXP_SAME_M 0.01 /* waypoints closer than this (1 cm, horizontally and in depth) are one */
#define EXP_ROUND_M 0.02 /* what rounding to 1e-7° and 1 cm may move a waypoint, m */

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

/* [lon, lat, v] rounded to 1e-7° (about 1 cm) and 1 cm. */
static json_t *lonlat_z(double lon, double lat, double v)
{
    json_t *a = json_array();
    json_array_append_new(a, json_real(round(lon * 1e7) / 1e7));
    json_array_append_new(a, json_real(round(lat * 1e7) / 1e7));
    json_array_append_new(a, json_real(round(v * 100) / 100));
    return a;
}

/* A plan JSON path point: lon, lat and depth (positive down, as the planner works). */
static json_t *point(const msn_mission *m, double x, double y, double z)
{
    double lon, lat;
    exp_lonlat(m, x, y, &lon, &lat);
    return lonlat_z(lon, lat, z);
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
/* The comms-aware group plan (commsplan.h). */
static json_t *comms_json(const msn_mission *m, const pln_plan *p)
{
    const pln_comms *c = &p->comms;
    json_t *slots = json_array(), *win = json_array(), *ph = json_array();
    for (int i = 0; i < c->n_slots; i++)
        json_array_append_new(slots, json_pack("{s:s,s:i,s:o}", "node", i < p->n_vehicles ? "vehicle" : "buoy",
                                               "number", i < p->n_vehicles ? i + 1 : 0, "start_s", num(i * c->slot_s)));
    for (int i = 0; i < c->n_windows; i++)
        json_array_append_new(win, json_pack("{s:o,s:o}", "from_s", num(c->window[i][0]), "to_s", num(c->window[i][1])));
    for (int i = 0; i < c->n_phases; i++) {
        const pln_phase *f = &c->phase[i];
        if (!(f->vehicle_s > 0))
            continue;
        const char *name = f->area >= 0 ? m->areas[f->area].name : f->is_return ? "return" : "transit";
        json_array_append_new(ph, json_pack("{s:s,s:s,s:o,s:o}", "phase", f->area >= 0 ? "survey" : name, "name", name,
                                            "vehicle_h", num(f->vehicle_s / 3600), "picture_age_s", num(f->picture_age_s)));
    }
    /* the leader's reach: members beyond it at times, and the member relaying for each */
    json_t *sub = json_array();
    for (int k = 1; k < p->n_vehicles; k++) {
        if (!(c->beyond_s[k] > 0))
            continue;
        /* the main relay, and every member that relays for it in some stretch */
        json_t *all = json_array();
        int used[PLN_MAX_VEHICLES] = {0};
        for (int b = 0; b < PLN_RELAY_BINS && c->relay[k] >= 0; b++)
            if (c->relay_at[k][b] >= 0 && c->relay_at[k][b] < PLN_MAX_VEHICLES)
                used[c->relay_at[k][b]] = 1;
        for (int i = 0; i < p->n_vehicles; i++)
            if (used[i])
                json_array_append_new(all, json_integer(i + 1));
        json_array_append_new(sub, json_pack("{s:i,s:o,s:o,s:o,s:o,s:o}", "vehicle", k + 1, "relay",
                                             c->relay[k] >= 0 ? json_integer(c->relay[k] + 1) : json_null(), "relays", all,
                                             "beyond_leader_s", num(c->beyond_s[k]), "widest_from_relay_m",
                                             c->relay[k] >= 0 ? num(c->relay_spread_m[k]) : json_null(), "unreached_s",
                                             num(c->unreached_s[k])));
    }
    json_t *reform = c->reform_tile_m > 0
                         ? json_pack("{s:b,s:o,s:o,s:o,s:o,s:o,s:o,s:o,s:o}", "taken", c->reformed, "tile_m",
                                     num(c->reform_tile_m), "before_lead_spread_m", num(c->before_spread_m),
                                     "before_unreached_s", num(c->before_unreached_s), "before_duration_s",
                                     num(c->before_duration_s), "tiled_lead_spread_m", num(c->offer_spread_m),
                                     "tiled_unreached_s", num(c->offer_unreached_s), "tiled_duration_s",
                                     num(c->offer_duration_s), "tiled_energy_wh", num(c->offer_energy_wh))
                         : json_null();
    json_t *o = json_pack("{s:o,s:o,s:i,s:o,s:o,s:o}", "lead_spread_m", num(c->lead_spread_m), "lead_spread_t_s",
                          num(c->lead_spread_t_s), "lead_spread_vehicle", c->lead_spread_m > 0 ? c->lead_spread_vehicle + 1 : 0,
                          "sub_groups", sub, "unreached_s", num(c->unreached_total_s), "reform", reform);
    json_t *j = json_pack("{s:o,s:o,s:o,s:o,s:o,s:b,s:o,s:i,s:o,s:o,s:o,s:o,s:o,s:o,s:[i,i],s:b,s:o,s:o,s:o,s:o,s:o}",
                     "bitrate_bps", num(c->bitrate_bps), "sound_speed_mps", num(c->sound_speed_mps), "modem_range_m",
                     num(c->modem_range_m), "water_range_m", num(c->water_range_m), "range_m", num(c->range_m),
                     "water_limits", c->water_limits, "processing_s", num(c->processing_s), "max_message_bytes",
                     c->max_bytes, "slot_min_s", num(c->slot_min_s), "slot_s", num(c->slot_s), "cycle_s",
                     num(c->cycle_s), "slots", slots, "worst_range_m", num(c->worst_range_m), "worst_t_s",
                     num(c->worst_t_s), "worst_pair", c->worst_pair[0] + 1, c->worst_pair[1] + 1, "beyond_range",
                     c->beyond_range, "post_windows", win, "post_window_share", num(c->window_share),
                     "picture_age_s", num(c->picture_age_s), "picture_age_by_phase", ph, "loss_expected",
                     num(c->loss_expected));
    json_object_update(j, o);
    json_decref(o);
    /* whether the buoy relays (fleet.buoy); without it the windows are the leader's
     * surfacings */
    json_object_set_new(j, "buoy", json_boolean(m->fleet.buoy));
    return j;
}


json_t *exp_plan_json(const msn_mission *m, const pln_plan *p)
{
    json_t *root = json_object(), *vs = json_array();
    for (int k = 0; k < p->n_vehicles; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        json_t *jv = json_object(), *legs = json_array();
        json_object_set_new(jv, "id", json_integer(v->id));
        json_object_set_new(jv, "vehicle", json_integer(k + 1));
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
    /* the navigation budget (navplan.h) */
    json_t *nav = json_pack("{s:o,s:o,s:o,s:o,s:b,s:i,s:o,s:o}", "budget_m", num(p->nav.budget_m), "predicted_rms_m",
                            num(p->nav.predicted_rms_m), "predicted_max_m", num(p->nav.predicted_max_m), "usbl_share",
                            num(p->nav.usbl_share), "within_budget", p->nav.within_budget, "surfacings",
                            p->nav.n_surfacings, "surfacing_s", num(p->nav.surfacing_s), "surfacing_wh",
                            num(p->nav.surfacing_wh));
    json_t *vmax = json_array(), *sched = json_array();
    for (int k = 0; k < p->n_vehicles; k++)
        json_array_append_new(vmax, num(p->nav.vehicle_max_m[k]));
    for (int i = 0; i < p->nav.n_surfacings && i < PLN_MAX_SURFACINGS; i++) {
        const pln_surfacing *f = &p->nav.surfacing[i];
        double lon, lat;
        exp_lonlat(m, f->x, f->y, &lon, &lat);
        json_array_append_new(sched, json_pack("{s:i,s:o,s:o,s:o,s:o,s:o,s:o,s:s}", "vehicle", f->vehicle + 1, "t_s",
                                               num(f->t_s), "lon", json_real(lon), "lat", json_real(lat), "depth_m",
                                               num(f->depth_m), "cost_s", num(f->cost_s), "cost_wh", num(f->cost_wh),
                                               "reason", f->reason == PLN_SURFACE_RADIO ? "radio" : "gnss"));
    }
    json_object_set_new(nav, "vehicle_max_m", vmax);
    json_object_set_new(nav, "fix_schedule", sched);
    json_object_set_new(s, "navigation", nav);
    json_object_set_new(s, "comms", comms_json(m, p));
    json_t *as = json_array();
    for (int i = 0; i < p->n_areas; i++) {
        const pln_area_summary *a = &p->areas[i];
        json_t *ja = json_object();
        json_object_set_new(ja, "name", json_string(m->areas[a->area].name));
        json_object_set_new(ja, "area_m2", num(m->areas[a->area].area_m2));
        json_object_set_new(ja, "sweep_angle_deg", num(a->sweep_angle_rad * R2D));
        json_object_set_new(ja, "line_spacing_m", num(a->line_spacing_m));
        if (a->sonar_limit >= 0) {
            /* what the water lets the side-scan see here (sonar.h) */
            json_object_set_new(ja, "sonar", json_pack("{s:o,s:o,s:o,s:o,s:s,s:o}", "range_m", num(a->sonar_range_m),
                                                       "acoustic_range_m", num(a->sonar_acoustic_m), "geometric_range_m",
                                                       num(a->sonar_geometric_m), "absorption_db_km",
                                                       num(a->sonar_absorption_db_km), "limited_by",
                                                       son_limit_name((son_limit)a->sonar_limit), "planned_with_m",
                                                       num(a->range_planned_m)));
        }
        /* the navigation error here against what the lanes' overlap absorbs, and the
         * widening where no surfacing is allowed (plan.h step 9) */
        json_object_set_new(ja, "navigation",
                            json_pack("{s:o,s:o,s:o}", "predicted_max_m", num(p->nav.area_max_m[a->area]),
                                      "overlap_absorbs_m", num(0.5 * (pln_area_swath_m(m, p, i) - a->line_spacing_m)),
                                      "widened_by_m", num(a->nav_margin_m)));
        json_object_set_new(ja, "lanes", json_integer(a->lanes));
        json_object_set_new(ja, "cells", json_integer(a->cells));
        json_object_set_new(ja, "coverage_factor", num(a->coverage_factor));
        json_object_set_new(ja, "pod_expected", num(a->pod_expected));
        json_object_set_new(ja, "pod_interior", num(a->pod_interior));
        json_object_set_new(ja, "pod_shortfall", num(a->pod_shortfall));
        json_object_set_new(ja, "keepout_m2", num(a->keepout_m2));
        json_object_set_new(ja, "unreached_m2", num(a->unreached_m2));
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

/* ---- GeoJSON --------------------------------------------------------------------- */

int exp_layer_parse(const char *s)
{
    static const char *const names[] = {"all", "polygons", "lines"}; /* in exp_layer's order */
    for (int i = 0; s && i < 3; i++)
        if (!strcmp(s, names[i]))
            return i;
    return s ? -1 : EXP_LAYER_ALL;
}

static json_t *str_or_null(const char *s)
{
    return s && *s ? json_string(s) : json_null();
}

static json_t *feature(json_t *geometry, json_t *props)
{
    json_t *f = json_object();
    json_object_set_new(f, "type", json_string("Feature"));
    json_object_set_new(f, "geometry", geometry);
    json_object_set_new(f, "properties", props);
    return f;
}

/* The properties every feature has, so that a layer written from any subset keeps one
 * attribute table: kind, vehicle (1..N or null), area (its name or null), name. "role"
 * stays for the readers of the earlier exports (the post's import looks at it). */
static json_t *base_props(const char *role, const char *kind, int vehicle, const char *area, const char *name)
{
    json_t *pr = json_object();
    json_object_set_new(pr, "role", json_string(role));
    json_object_set_new(pr, "kind", json_string(kind));
    json_object_set_new(pr, "vehicle", vehicle > 0 ? json_integer(vehicle) : json_null());
    json_object_set_new(pr, "area", str_or_null(area));
    json_object_set_new(pr, "name", json_string(name));
    return pr;
}

/* A leg as a list of line parts: one, or more where it crosses the antimeridian
 * (RFC 7946 §3.1.9). The crossing is found where consecutive longitudes jump by more
 * than 180°; the latitude and elevation there are interpolated on the unwrapped
 * longitude, and each part ends (starts) exactly on ±180°. z is elevation: −depth. */
static json_t *leg_parts(const msn_mission *m, const pln_plan *p, const pln_leg *l)
{
    json_t *parts = json_array(), *cur = json_array();
    double plon = 0, plat = 0, pz = 0;
    for (int i = 0; i < l->n; i++) {
        double lon, lat, z = -p->pz[l->first + i];
        exp_lonlat(m, p->px[l->first + i], p->py[l->first + i], &lon, &lat);
        if (i > 0 && fabs(lon - plon) > 180.0) {
            double edge = plon > 0 ? 180.0 : -180.0;              /* the side we leave */
            double ulon = lon + (plon > 0 ? 360.0 : -360.0);      /* lon unwrapped next to plon */
            double t = (edge - plon) / (ulon - plon);
            double clat = plat + t * (lat - plat), cz = pz + t * (z - pz);
            json_array_append_new(cur, lonlat_z(edge, clat, cz));
            json_array_append_new(parts, cur);
            cur = json_array();
            json_array_append_new(cur, lonlat_z(-edge, clat, cz));
        }
        json_array_append_new(cur, lonlat_z(lon, lat, z));
        plon = lon;
        plat = lat;
        pz = z;
    }
    json_array_append_new(parts, cur);
    return parts;
}

static json_t *leg_geometry(const msn_mission *m, const pln_plan *p, const pln_leg *l, int multi)
{
    json_t *g = json_object(), *parts = leg_parts(m, p, l);
    if (!multi && json_array_size(parts) == 1) {
        json_object_set_new(g, "type", json_string("LineString"));
        json_object_set(g, "coordinates", json_array_get(parts, 0));
        json_decref(parts);
    } else {
        json_object_set_new(g, "type", json_string("MultiLineString"));
        json_object_set_new(g, "coordinates", parts);
    }
    return g;
}

/* "vehicle 2 lane 14": the placemark and feature name of leg j (0-based within its
 * vehicle's legs) — counted per kind, so lane 14 is the vehicle's fourteenth lane. */
static void leg_name(const pln_plan *p, int leg, char *dst, size_t n)
{
    const pln_leg *l = &p->legs[leg];
    const pln_vehicle *v = &p->vehicles[l->vehicle];
    int nth = 0;
    for (int i = v->first_leg; i <= leg; i++)
        nth += p->legs[i].kind == l->kind;
    snprintf(dst, n, "vehicle %d %s %d", l->vehicle + 1, pln_leg_kind_name(l->kind), nth);
}

static const char *exclusion_label(const msn_mission *m, int i, char *buf, size_t n)
{
    if (m->exclusion_info[i].name[0])
        return m->exclusion_info[i].name;
    snprintf(buf, n, "exclusion %d", i + 1);
    return buf;
}

json_t *exp_plan_geojson(const msn_mission *m, const pln_plan *p, exp_layer layer)
{
    json_t *fc = json_object(), *fs = json_array();
    json_object_set_new(fc, "type", json_string("FeatureCollection"));
    /* the layer name GDAL gives it (and ogr2ogr the table): what the layer holds */
    json_object_set_new(fc, "name", json_string(layer == EXP_LAYER_POLYGONS ? "areas" : layer == EXP_LAYER_LINES ? "legs" : "plan"));
    if (layer != EXP_LAYER_LINES) {
        for (int i = 0; i < m->n_areas; i++) {
            const msn_area *a = &m->areas[i];
            json_t *pr = base_props("area", "area", 0, a->name, a->name);
            json_object_set_new(pr, "priority", json_integer(a->priority));
            json_object_set_new(pr, "area_m2", num(a->area_m2));
            json_array_append_new(fs, feature(exp_polygon_geometry(m, &a->poly), pr));
        }
        for (int i = 0; i < m->n_exclusions; i++) {
            char buf[32];
            json_t *pr = base_props("exclusion", "exclusion", 0, NULL, exclusion_label(m, i, buf, sizeof buf));
            json_object_set_new(pr, "reason", str_or_null(m->exclusion_info[i].reason));
            json_array_append_new(fs, feature(exp_polygon_geometry(m, &m->exclusions[i]), pr));
        }
    }
    for (int i = 0; layer != EXP_LAYER_POLYGONS && i < p->n_legs; i++) {
        const pln_leg *l = &p->legs[i];
        char name[64];
        leg_name(p, i, name, sizeof name);
        json_t *pr = base_props("leg", pln_leg_kind_name(l->kind), l->vehicle + 1,
                                l->area >= 0 ? m->areas[l->area].name : NULL, name);
        json_object_set_new(pr, "leg", json_integer(i - p->vehicles[l->vehicle].first_leg + 1));
        json_object_set_new(pr, "length_m", num(l->length_m));
        json_object_set_new(pr, "t_start_s", num(l->t_start_s));
        json_object_set_new(pr, "t_end_s", num(l->t_end_s));
        json_array_append_new(fs, feature(leg_geometry(m, p, l, layer == EXP_LAYER_LINES), pr));
    }
    json_object_set_new(fc, "features", fs);
    return fc;
}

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


/* ---- KML ------------------------------------------------------------------------- */

/* The post's vehicle colours (web/js/map.js), as KML's aabbggrr. */
static const char *kml_colour(int k)
{
    static const char *const c[] = {"b4771f", "2827d6", "2ca02c", "bd6794", "0e7fff", "cfbe17", "4b568c", "c277e3"};
    return c[k % 8];
}

static void kml_styles(sbuf *b, const pln_plan *p)
{
    sb_printf(b, "<Style id=\"area\"><LineStyle><color>ff00a000</color><width>2</width></LineStyle>"
                 "<PolyStyle><color>3300a000</color></PolyStyle></Style>\n"
                 "<Style id=\"exclusion\"><LineStyle><color>ff0000d0</color><width>2</width></LineStyle>"
                 "<PolyStyle><color>550000d0</color></PolyStyle></Style>\n");
    /* lanes bold, turns thin, transits and documentation faint: KML has no dashes */
    static const struct { pln_leg_kind kind; const char *alpha; int width; } ks[] = {
        {PLN_LANE, "ff", 3}, {PLN_TURN, "ff", 1}, {PLN_TRANSIT, "99", 2}, {PLN_DOCUMENT, "99", 1}};
    for (int k = 0; k < p->n_vehicles; k++)
        for (int s = 0; s < 4; s++)
            sb_printf(b, "<Style id=\"v%d-%s\"><LineStyle><color>%s%s</color><width>%d</width></LineStyle></Style>\n",
                      k + 1, pln_leg_kind_name(ks[s].kind), ks[s].alpha, kml_colour(k), ks[s].width);
}

static void kml_ring(sbuf *b, const msn_mission *m, const ply_polygon *p, int r)
{
    int n = ply_ring_size(p, r);
    const ply_pt *q = p->pts + p->ring_start[r];
    sb_printf(b, "<LinearRing><coordinates>");
    for (int i = 0; i <= n; i++) { /* closed, counter-clockwise in lon/lat as in GeoJSON */
        double lon, lat;
        const ply_pt *v = &q[(n - i) % n];
        exp_lonlat(m, v->x, v->y, &lon, &lat);
        sb_printf(b, "%s%.7f,%.7f", i ? " " : "", lon, lat);
    }
    sb_printf(b, "</coordinates></LinearRing>");
}

static void kml_polygon(sbuf *b, const msn_mission *m, const ply_polygon *p, const char *name, const char *style,
                        const char *desc)
{
    sb_printf(b, "<Placemark><name>");
    xml_text(b, name);
    sb_printf(b, "</name>");
    if (desc && *desc) {
        sb_printf(b, "<description>");
        xml_text(b, desc);
        sb_printf(b, "</description>");
    }
    sb_printf(b, "<styleUrl>#%s</styleUrl><Polygon><outerBoundaryIs>", style);
    kml_ring(b, m, p, 0);
    sb_printf(b, "</outerBoundaryIs>");
    for (int r = 1; r < p->n_rings; r++) {
        sb_printf(b, "<innerBoundaryIs>");
        kml_ring(b, m, p, r);
        sb_printf(b, "</innerBoundaryIs>");
    }
    sb_printf(b, "</Polygon></Placemark>\n");
}

char *exp_plan_kml(const msn_mission *m, const pln_plan *p)
{
    sbuf b = {0};
    sb_printf(&b, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<kml xmlns=\"http://www.opengis.net/kml/2.2\">\n<Document>\n<name>");
    xml_text(&b, m->name);
    sb_printf(&b, "</name>\n");
    kml_styles(&b, p);
    sb_printf(&b, "<Folder><name>areas</name>\n");
    for (int i = 0; i < m->n_areas; i++) {
        char d[96];
        snprintf(d, sizeof d, "priority %d, %.0f m²", m->areas[i].priority, m->areas[i].area_m2);
        kml_polygon(&b, m, &m->areas[i].poly, m->areas[i].name, "area", d);
    }
    sb_printf(&b, "</Folder>\n");
    if (m->n_exclusions) {
        sb_printf(&b, "<Folder><name>exclusions</name>\n");
        for (int i = 0; i < m->n_exclusions; i++) {
            char buf[32];
            kml_polygon(&b, m, &m->exclusions[i], exclusion_label(m, i, buf, sizeof buf), "exclusion",
                        m->exclusion_info[i].reason);
        }
        sb_printf(&b, "</Folder>\n");
    }
    static const pln_leg_kind kinds[] = {PLN_LANE, PLN_TURN, PLN_TRANSIT, PLN_DOCUMENT};
    for (int k = 0; k < p->n_vehicles; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        sb_printf(&b, "<Folder><name>vehicle %d (%s)</name>\n", k + 1, v->leader ? "leader" : "follower");
        for (int s = 0; s < 4; s++) {
            int any = 0;
            for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
                const pln_leg *l = &p->legs[i];
                if (l->kind != kinds[s])
                    continue;
                if (!any++)
                    sb_printf(&b, "<Folder><name>vehicle %d %ss</name>\n", k + 1, pln_leg_kind_name(kinds[s]));
                char name[64];
                leg_name(p, i, name, sizeof name);
                sb_printf(&b, "<Placemark><name>%s</name>", name);
                if (l->area >= 0) {
                    sb_printf(&b, "<description>");
                    xml_text(&b, m->areas[l->area].name);
                    sb_printf(&b, ", %.0f m, t %.0f–%.0f s</description>", l->length_m, l->t_start_s, l->t_end_s);
                } else {
                    sb_printf(&b, "<description>%.0f m, t %.0f–%.0f s</description>", l->length_m, l->t_start_s,
                              l->t_end_s);
                }
                sb_printf(&b, "<styleUrl>#v%d-%s</styleUrl><LineString><altitudeMode>absolute</altitudeMode><coordinates>",
                          k + 1, pln_leg_kind_name(l->kind));
                for (int j = 0; j < l->n; j++) {
                    double lon, lat;
                    exp_lonlat(m, p->px[l->first + j], p->py[l->first + j], &lon, &lat);
                    sb_printf(&b, "%s%.7f,%.7f,%.2f", j ? " " : "", lon, lat, -p->pz[l->first + j]);
                }
                sb_printf(&b, "</coordinates></LineString></Placemark>\n");
            }
            if (any)
                sb_printf(&b, "</Folder>\n");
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
                sb_printf(&b, "%d,%d,%s,", k + 1, i - v->first_leg + 1, pln_leg_kind_name(l->kind));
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

/* ---- QGroundControl .plan ---------------------------------------------------------- */

/* Distance of point c from segment a–b, 3-D. */
static double seg_dist(const double a[3], const double b[3], const double c[3])
{
    double d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    double t = dd > 0 ? (w[0] * d[0] + w[1] * d[1] + w[2] * d[2]) / dd : 0;
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    double e[3] = {w[0] - t * d[0], w[1] - t * d[1], w[2] - t * d[2]};
    return sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
}

/* Fewest waypoints, not Douglas–Peucker's greedy split: a shortest path over the
 * points where j may follow i when every point between lies within tol of i–j (Imai and
 * Iri's formulation). A turn has tens of points, so the cubic cost does not matter, and
 * the count is the least any subset of the planned points can do. */
int exp_simplify(const double *x, const double *y, const double *z, int i0, int i1, double tol, int *idx)
{
    int n = i1 - i0 + 1;
    if (n <= 2) {
        for (int i = 0; i < n; i++)
            idx[i] = i0 + i;
        return n;
    }
    int *best = malloc(2 * (size_t)n * sizeof *best), *from = best + n;
    if (!best)
        return -1;
    best[0] = 1;
    from[0] = -1;
    for (int j = 1; j < n; j++) {
        best[j] = INT32_MAX;
        for (int i = j - 1; i >= 0; i--) {
            if (best[i] == INT32_MAX || best[i] + 1 >= best[j])
                continue;
            double a[3] = {x[i0 + i], y[i0 + i], z[i0 + i]}, b[3] = {x[i0 + j], y[i0 + j], z[i0 + j]};
            int ok = 1;
            for (int k = i + 1; k < j && ok; k++) {
                double c[3] = {x[i0 + k], y[i0 + k], z[i0 + k]};
                ok = seg_dist(a, b, c) <= tol;
            }
            if (ok) {
                best[j] = best[i] + 1;
                from[j] = i;
            }
        }
    }
    int m = best[n - 1];
    for (int j = n - 1, w = m - 1; j >= 0; j = from[j], w--)
        idx[w] = i0 + j;
    free(best);
    return m;
}

static json_t *latlon(double lat, double lon)
{
    json_t *c = json_array();
    json_array_append_new(c, json_real(round(lat * 1e7) / 1e7));
    json_array_append_new(c, json_real(round(lon * 1e7) / 1e7));
    return c;
}

/* QGC's fence polygons are open rings of [lat, lon]; any winding. */
static json_t *fence_ring(const msn_mission *m, const ply_polygon *p, int r, int inclusion)
{
    json_t *f = json_object(), *ring = json_array();
    int n = ply_ring_size(p, r);
    const ply_pt *q = p->pts + p->ring_start[r];
    for (int i = 0; i < n; i++) {
        double lon, lat;
        exp_lonlat(m, q[i].x, q[i].y, &lon, &lat);
        json_array_append_new(ring, latlon(lat, lon));
    }
    json_object_set_new(f, "inclusion", json_boolean(inclusion));
    json_object_set_new(f, "polygon", ring);
    json_object_set_new(f, "version", json_integer(1));
    return f;
}

void exp_qgc_fence_add(json_t *plan, const msn_mission *m, const ply_polygon *p, int inclusion)
{
    json_t *polys = json_object_get(json_object_get(plan, "geoFence"), "polygons");
    if (!polys || p->n_rings < 1)
        return;
    json_array_append_new(polys, fence_ring(m, p, 0, inclusion));
    /* an island inside a keep-out needs no fence of its own */
    for (int r = 1; inclusion && r < p->n_rings; r++)
        json_array_append_new(polys, fence_ring(m, p, r, 0));
}

typedef struct qgc_items {
    json_t *items;
    const msn_mission *m;
    int seq;
    double lx, ly, lz; /* the last item's position, NED */
} qgc_items;

static void qgc_waypoint(qgc_items *q, double x, double y, double z)
{
    if (q->seq > 1 && fabs(x - q->lx) < EXP_SAME_M && fabs(y - q->ly) < EXP_SAME_M && fabs(z - q->lz) < EXP_SAME_M)
        return; /* a leg starts where the last one ended; a change of depth is kept */
    q->lx = x;
    q->ly = y;
    q->lz = z;
    double lon, lat, alt = round(-z * 100) / 100;
    exp_lonlat(q->m, x, y, &lon, &lat);
    lat = round(lat * 1e7) / 1e7;
    lon = round(lon * 1e7) / 1e7;
    json_t *it = json_object(), *params = json_array();
    json_object_set_new(it, "AMSLAltAboveTerrain", json_null()); /* QGC's own value without terrain data */
    json_object_set_new(it, "Altitude", json_real(alt));
    json_object_set_new(it, "AltitudeMode", json_integer(1)); /* relative to the launch */
    json_object_set_new(it, "autoContinue", json_true());
    json_object_set_new(it, "command", json_integer(16)); /* MAV_CMD_NAV_WAYPOINT */
    json_object_set_new(it, "doJumpId", json_integer(q->seq++));
    json_object_set_new(it, "frame", json_integer(3)); /* MAV_FRAME_GLOBAL_RELATIVE_ALT */
    /* hold 0 s, acceptance radius 0 (the autopilot's WP_RADIUS), pass radius 0, yaw
     * unchanged (null is QGC's NaN), lat, lon, altitude */
    double prm[7] = {0, 0, 0, NAN, lat, lon, alt};
    for (int i = 0; i < 7; i++)
        json_array_append_new(params, isfinite(prm[i]) ? json_real(prm[i]) : json_null());
    json_object_set_new(it, "params", params);
    json_object_set_new(it, "type", json_string("SimpleItem"));
    json_array_append_new(q->items, it);
}

json_t *exp_plan_qgc(const msn_mission *m, const pln_plan *p, int k, const exp_qgc_opts *o)
{
    if (k < 0 || k >= p->n_vehicles)
        return NULL;
    exp_qgc_opts def = {0};
    if (!o)
        o = &def;
    /* the file's 1e-7° (≤ 1.1 cm) and 1 cm roundings come on top of the cut: keep them
     * inside the stated tolerance */
    double tol = (o->tol_m > 0 ? o->tol_m : EXP_QGC_TOL_M) - EXP_ROUND_M;
    const pln_vehicle *v = &p->vehicles[k];
    json_t *root = json_object(), *mission = json_object();
    qgc_items q = {json_array(), m, 1, 0, 0, 0};
    int *idx = malloc(sizeof *idx * (size_t)(p->n_points > 0 ? p->n_points : 1));
    if (!idx) {
        json_decref(root);
        json_decref(mission);
        json_decref(q.items);
        return NULL;
    }
    for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
        const pln_leg *l = &p->legs[i];
        if (l->n <= 0)
            continue;
        int n = l->n;
        if (l->kind == PLN_TURN) {
            /* only turns are cut: lanes are straight already, and a transit's and a
             * documentation's corners are there to clear a keep-out or a contact */
            n = exp_simplify(p->px, p->py, p->pz, l->first, l->first + l->n - 1, tol, idx);
        } else {
            for (int j = 0; j < n; j++)
                idx[j] = l->first + j;
        }
        if (n < 0)
            n = 0;
        for (int j = 0; j < n; j++)
            qgc_waypoint(&q, p->px[idx[j]], p->py[idx[j]], p->pz[idx[j]]);
    }
    free(idx);
    json_object_set_new(root, "fileType", json_string("Plan"));
    json_object_set_new(root, "groundStation", json_string("Shoal"));
    json_object_set_new(root, "version", json_integer(1));
    json_object_set_new(mission, "cruiseSpeed", json_real(m->fleet.cruise_speed_mps));
    /* MAV_AUTOPILOT_ARDUPILOTMEGA (ArduSub) or MAV_AUTOPILOT_GENERIC; MAV_TYPE_SUBMARINE */
    json_object_set_new(mission, "firmwareType", json_integer(o->generic ? 0 : 3));
    json_object_set_new(mission, "globalPlanAltitudeMode", json_integer(1));
    json_object_set_new(mission, "hoverSpeed", json_real(m->fleet.cruise_speed_mps));
    json_object_set_new(mission, "items", q.items);
    double hl, hlat;
    exp_lonlat(m, m->launch_x, m->launch_y, &hl, &hlat);
    json_t *home = latlon(hlat, hl);
    json_array_append_new(home, json_real(0)); /* the launch is at the surface */
    json_object_set_new(mission, "plannedHomePosition", home);
    json_object_set_new(mission, "vehicleType", json_integer(12));
    json_object_set_new(mission, "version", json_integer(2));
    json_object_set_new(root, "mission", mission);
    json_t *geo = json_object(), *rally = json_object();
    json_object_set_new(geo, "circles", json_array());
    json_object_set_new(geo, "polygons", json_array());
    json_object_set_new(geo, "version", json_integer(2));
    json_object_set_new(root, "geoFence", geo);
    json_object_set_new(rally, "points", json_array());
    json_object_set_new(rally, "version", json_integer(2));
    json_object_set_new(root, "rallyPoints", rally);
    for (int i = 0; o->area_fence && i < m->n_areas; i++)
        exp_qgc_fence_add(root, m, &m->areas[i].poly, 1);
    /* every keep-out is an exclusion fence (keepout.h): the exclusions, and the areas'
     * holes (which the inclusion fences above already carry) */
    for (int i = 0; i < m->n_exclusions; i++)
        exp_qgc_fence_add(root, m, &m->exclusions[i], 0);
    json_t *polys = json_object_get(geo, "polygons");
    for (int i = 0; !o->area_fence && i < m->n_areas; i++)
        for (int r = 1; r < m->areas[i].poly.n_rings; r++)
            json_array_append_new(polys, fence_ring(m, &m->areas[i].poly, r, 0));
    return root;
}

/* ---- stored zip ------------------------------------------------------------------------ */

uint32_t exp_crc32(const void *data, size_t n)
{
    /* bitwise, reflected polynomial 0xEDB88320: no table to keep, fast enough for the
     * few hundred kilobytes of a zip of plans */
    const unsigned char *s = data;
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= s[i];
        for (int b = 0; b < 8; b++)
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return c ^ 0xFFFFFFFFu;
}

static unsigned char *put16(unsigned char *o, unsigned v)
{
    o[0] = (unsigned char)(v & 0xFF);
    o[1] = (unsigned char)((v >> 8) & 0xFF);
    return o + 2;
}

static unsigned char *put32(unsigned char *o, uint32_t v)
{
    return put16(put16(o, v & 0xFFFF), v >> 16);
}

/* The fields a local header and a central-directory entry share (APPNOTE 4.3.7,
 * 4.3.12): version needed 1.0, flags (bit 11: UTF-8 names), method 0 (stored), the
 * DOS time and date of 1980-01-01 00:00 (the earliest: the contents, not the moment,
 * make the archive), CRC, sizes, name length. */
static unsigned char *zip_common(unsigned char *o, uint32_t crc, uint32_t size, size_t name_len)
{
    o = put16(o, 10);
    o = put16(o, 0x0800);
    o = put16(o, 0);
    o = put16(o, 0);
    o = put16(o, 0x21);
    o = put32(o, crc);
    o = put32(o, size);
    o = put32(o, size);
    return put16(o, (unsigned)name_len);
}

unsigned char *exp_zip(int n, const char *const *names, const char *const *data, const size_t *len,
                       size_t *out_len)
{
    if (n < 0 || n > 0xFFFF)
        return NULL;
    size_t total = 22;
    for (int i = 0; i < n; i++) {
        size_t nl = strlen(names[i]);
        if (nl > 0xFFFF || len[i] >= 0xFFFFFFFFu)
            return NULL;
        total += 30 + 46 + 2 * nl + len[i];
    }
    if (total >= 0xFFFFFFFFu)
        return NULL;
    unsigned char *z = malloc(total), *o = z;
    uint32_t *crc = malloc(sizeof *crc * (size_t)(n ? n : 1)), *off = malloc(sizeof *off * (size_t)(n ? n : 1));
    if (!z || !crc || !off) {
        free(z);
        free(crc);
        free(off);
        return NULL;
    }
    for (int i = 0; i < n; i++) {
        size_t nl = strlen(names[i]);
        crc[i] = exp_crc32(data[i], len[i]);
        off[i] = (uint32_t)(o - z);
        o = put32(o, 0x04034b50u);
        o = zip_common(o, crc[i], (uint32_t)len[i], nl);
        o = put16(o, 0); /* extra field length */
        memcpy(o, names[i], nl);
        o += nl;
        if (len[i])
            memcpy(o, data[i], len[i]);
        o += len[i];
    }
    uint32_t cd = (uint32_t)(o - z);
    for (int i = 0; i < n; i++) {
        size_t nl = strlen(names[i]);
        o = put32(o, 0x02014b50u);
        o = put16(o, 0x031E); /* made by: Unix, APPNOTE 3.0 */
        o = zip_common(o, crc[i], (uint32_t)len[i], nl);
        o = put16(o, 0);                   /* extra */
        o = put16(o, 0);                   /* comment */
        o = put16(o, 0);                   /* disk */
        o = put16(o, 0);                   /* internal attributes */
        o = put32(o, (uint32_t)0100644u << 16); /* a regular file, rw-r--r-- */
        o = put32(o, off[i]);
        memcpy(o, names[i], nl);
        o += nl;
    }
    uint32_t cd_size = (uint32_t)(o - z) - cd;
    o = put32(o, 0x06054b50u);
    o = put16(o, 0);
    o = put16(o, 0);
    o = put16(o, (unsigned)n);
    o = put16(o, (unsigned)n);
    o = put32(o, cd_size);
    o = put32(o, cd);
    o = put16(o, 0);
    free(crc);
    free(off);
    *out_len = (size_t)(o - z);
    return z;
}
