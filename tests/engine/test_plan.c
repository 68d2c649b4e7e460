/* SPDX-License-Identifier: MIT
 * test_plan.c — the global planner on the example missions: coverage against the lower
 * bound, transits around exclusion zones, timing and energy, infeasibility reported
 * with fixes, and the `shoal plan` command with its exports. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../../engine/detect.h"
#include "../../engine/plan.h"
#include "../../engine/commsplan.h"
#include "../../engine/navplan.h"
#include "../test_util.h"

typedef struct planned {
    msn_mission *m;
    pln_plan *p;
    veh_model *vm;
} planned;

/* An example mission's document (examples/missions/NAME.json, or a path). */
static json_t *load_example(const char *name)
{
    char path[256];
    snprintf(path, sizeof path, strchr(name, '/') ? "%s" : "examples/missions/%s.json", name);
    size_t len;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    json_error_t je;
    json_t *j = json_loads(text, 0, &je);
    free(text);
    ck_assert_msg(j != NULL, "%s: %s", path, je.text);
    return j;
}

/* Parses and plans document j (consumed). */
static planned plan_json(json_t *j, const char *name)
{
    char *doc = json_dumps(j, 0);
    json_decref(j);
    planned r = {malloc(sizeof(msn_mission)), malloc(sizeof(pln_plan)), NULL};
    msn_errors errs;
    ck_assert_msg(msn_parse(doc, strlen(doc), r.m, &errs) == SHL_OK, "%s: %s: %s", name, errs.err[0].field, errs.err[0].msg);
    free(doc);
    r.vm = tu_load_model(r.m->fleet.vehicle);
    shl_err e;
    ck_assert_msg(pln_plan_mission(r.m, r.vm, r.p, &e) == SHL_OK, "%s: %s: %s", name, e.field, e.msg);
    return r;
}

/* Plans an example mission; formation (when not NULL) and count (when > 0) replace the
 * fleet's before it is parsed. */
static planned plan_example_with(const char *name, const char *formation, int count)
{
    json_t *j = load_example(name);
    if (formation)
        json_object_set_new(json_object_get(j, "fleet"), "formation", json_string(formation));
    if (count > 0)
        json_object_set_new(json_object_get(j, "fleet"), "count", json_integer(count));
    return plan_json(j, name);
}

static planned plan_example(const char *name)
{
    return plan_example_with(name, NULL, 0);
}

static void done(planned *r)
{
    free(r->m);
    free(r->p);
    free(r->vm);
}

/* per vehicle: legs join up, times never run backwards, energy = power × time */
static void check_consistent(const planned *r)
{
    const pln_plan *p = r->p;
    for (int k = 0; k < p->n_vehicles; k++) {
        const pln_vehicle *v = &p->vehicles[k];
        ck_assert(v->n_legs > 0);
        double t = 0;
        for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
            const pln_leg *l = &p->legs[i];
            ck_assert_int_eq(l->vehicle, k);
            ck_assert(l->t_start_s >= t - 1e-6 && l->t_end_s >= l->t_start_s);
            t = l->t_end_s;
            if (i > v->first_leg) {
                const pln_leg *pl = &p->legs[i - 1];
                int a = pl->first + pl->n - 1, b = l->first;
                ck_assert_msg(hypot(p->px[a] - p->px[b], p->py[a] - p->py[b]) < 1e-6, "vehicle %d leg %d does not start where %d ended", k, i, i - 1);
            }
            /* a turn is the Dubins path it was costed as: its polyline as long, leaving
             * along the lane before and arriving along the lane after */
            if (l->kind == PLN_TURN && i > v->first_leg && i + 1 < v->first_leg + v->n_legs &&
                p->legs[i - 1].kind == PLN_LANE && p->legs[i + 1].kind == PLN_LANE) {
                double poly = 0;
                for (int q = l->first + 1; q < l->first + l->n; q++)
                    poly += hypot(p->px[q] - p->px[q - 1], p->py[q] - p->py[q - 1]);
                ck_assert(l->n >= 3 && poly <= l->length_m + 1e-6 && poly >= 0.99 * l->length_m);
                const pln_leg *in = &p->legs[i - 1], *out = &p->legs[i + 1];
                int f = l->first, e = l->first + l->n - 1;
                double h_in = atan2(p->py[in->first + 1] - p->py[in->first], p->px[in->first + 1] - p->px[in->first]);
                double h_out = atan2(p->py[out->first + 1] - p->py[out->first], p->px[out->first + 1] - p->px[out->first]);
                double h0 = atan2(p->py[f + 1] - p->py[f], p->px[f + 1] - p->px[f]);
                double h1 = atan2(p->py[e] - p->py[e - 1], p->px[e] - p->px[e - 1]);
                /* the first and last chords lie within half a sample step (7.5°) */
                ck_assert(cos(h0 - h_in) > cos(M_PI / 23) && cos(h1 - h_out) > cos(M_PI / 23));
            }
        }
        ck_assert_double_eq_tol(v->energy_wh, p->cruise_power_w * v->duration_s / 3600, 1e-6);
        /* the first and last legs are transits from and to the launch point */
        ck_assert_int_eq(p->legs[v->first_leg].kind, PLN_TRANSIT);
        if (!p->lost[k]) /* a lost vehicle's history ends where it was lost */
            ck_assert_int_eq(p->legs[v->first_leg + v->n_legs - 1].kind, PLN_TRANSIT);
    }
}

START_TEST(convex_example)
{
    planned r = plan_example("convex");
    check_consistent(&r);
    ck_assert(r.p->feasible);
    ck_assert_int_eq(r.p->n_areas, 1);
    const pln_area_summary *a = &r.p->areas[0];
    ck_assert_msg(a->path_m / a->lower_bound_m <= 1.05, "ratio %.4f", a->path_m / a->lower_bound_m);
    /* spacing meets the pod by the sonar's own curve (exponential law: one unit of
     * coverage per pass inside the 50 m swath, 10 m nadir gap), lanes spread evenly */
    ck_assert(a->line_spacing_m <= r.p->spacing_m + 1e-9);
    ck_assert_double_eq_tol(a->pod_interior, det_pod_sidescan(MSN_LAW_EXPONENTIAL, 50, 10, a->line_spacing_m, 1), 1e-12);
    ck_assert(a->pod_interior >= 0.9 - 1e-9);
    /* as laid the edge strips, reached by fewer swaths, pull the area's pod down a little */
    ck_assert_msg(a->pod_expected < a->pod_interior && a->pod_expected > a->pod_interior - 0.05, "laid %.4f interior %.4f",
                  a->pod_expected, a->pod_interior);
    /* cruise power of remus100 at 1.5 m/s: 1.62 × 1.5² N × 1.5 m/s / 0.5 + 15 + 20 W */
    ck_assert_double_eq_tol(r.p->cruise_power_w, 1.62 * 2.25 * 1.5 / 0.5 + 35, 1e-6);
    ck_assert(r.p->turn_radius_m > 2 && r.p->turn_radius_m < 20);
    /* one object class: P(all found) = pod^count */
    ck_assert_int_eq(r.p->areas[0].n_objects, 1);
    const msn_object *o = &r.m->objects[r.p->areas[0].object[0]];
    ck_assert_double_eq_tol(r.p->p_all_found, pow(r.p->areas[0].object_pod[0], o->expected_count), 1e-12);
    ck_assert_double_eq_tol(r.p->expected_detections, r.p->areas[0].object_pod[0] * o->expected_count, 1e-12);
    /* contacts are to be documented, the objects found and the side-scan's false
     * alarms over the swath swept: a pattern each plus the way back along a lane to it
     * and on to where the vehicle left off (one vehicle: the whole budget is its own) */
    ck_assert(r.m->req.document_contacts);
    const pln_area_summary *as = &r.p->areas[0];
    double n = r.p->expected_detections +
               PLN_FALSE_ALARMS_PER_KM2 * as->coverage_m * (2 * r.m->req.range_m - r.m->req.nadir_gap_m) * 1e-6;
    ck_assert_double_eq_tol(r.p->documentation_n, n, 1e-9);
    ck_assert_double_eq_tol(r.p->documentation_m, n * (r.p->doc_pattern_m + as->coverage_m / as->lanes), 1e-6);
    ck_assert(r.p->doc_pattern_m > 100 && r.p->doc_pattern_m < 1000);
    done(&r);
}
END_TEST

START_TEST(three_areas_route_around_the_exclusion)
{
    planned r = plan_example("three-areas");
    check_consistent(&r);
    ck_assert_int_eq(r.p->n_areas, 3);
    int transits_bent = 0;
    for (int i = 0; i < r.p->n_legs; i++) {
        const pln_leg *l = &r.p->legs[i];
        if (l->kind != PLN_TRANSIT)
            continue;
        transits_bent += l->n > 2;
        for (int j = 0; j + 1 < l->n; j++) {
            ply_pt a = {r.p->px[l->first + j], r.p->py[l->first + j]};
            ply_pt b = {r.p->px[l->first + j + 1], r.p->py[l->first + j + 1]};
            for (int z = 0; z < r.m->n_exclusions; z++)
                ck_assert_msg(ply_segment_clear(&r.m->exclusions[z], a, b), "transit %d crosses exclusion %d", i, z);
        }
    }
    /* the example is built so that going straight from the launch point to
     * south-ground would cross the zone; the planner's order may approach it from
     * another area instead, so bent transits are counted but not required */
    (void)transits_bent;
    int sg = msn_find_area(r.m, "south-ground");
    ck_assert(sg >= 0);
    const ply_polygon *ap = &r.m->areas[sg].poly;
    ply_pt launch = {r.m->launch_x, r.m->launch_y}, c = {0, 0};
    for (int i = 0; i < ply_ring_size(ap, 0); i++) {
        c.x += ap->pts[i].x / ply_ring_size(ap, 0);
        c.y += ap->pts[i].y / ply_ring_size(ap, 0);
    }
    ck_assert(!ply_segment_clear(&r.m->exclusions[0], launch, c));
    ck_assert_int_eq(r.p->n_vehicles, 2);
    done(&r);
}
END_TEST

START_TEST(holes_example_reports_infeasible_with_fixes)
{
    planned r = plan_example("holes-20km2");
    check_consistent(&r);
    ck_assert_int_eq(r.p->n_vehicles, 6);
    ck_assert(r.p->areas[0].cells > 1);
    /* neither lanes nor transits cross a hole (turns are sketches, not checked) */
    const ply_polygon *poly = &r.m->areas[0].poly;
    for (int i = 0; i < r.p->n_legs; i++) {
        const pln_leg *l = &r.p->legs[i];
        if (l->kind != PLN_LANE && l->kind != PLN_TRANSIT)
            continue;
        for (int j = 0; j + 1 < l->n; j++) {
            ply_pt a = {r.p->px[l->first + j], r.p->py[l->first + j]};
            ply_pt b = {r.p->px[l->first + j + 1], r.p->py[l->first + j + 1]};
            for (int h = 1; h < poly->n_rings; h++)
                ck_assert_msg(ply_segment_clear_of_ring(poly, h, a, b), "%s leg %d crosses hole %d",
                              pln_leg_kind_name(l->kind), i, h - 1);
        }
    }
    /* 1000 Wh at 15 % reserve is not enough for 20 km² with six REMUS 100s at pod 0.9:
     * said so, with how much and what would do */
    ck_assert(!r.p->feasible);
    ck_assert(r.p->shortfall_wh > 0);
    ck_assert(r.p->n_warnings > 0);
    ck_assert(r.p->fix_vehicles > 6);
    ck_assert(r.p->fix_pod > 0 && r.p->fix_pod < r.m->req.pod);
    ck_assert(!r.m->req.document_contacts && r.p->documentation_s == 0);
    done(&r);
}
END_TEST

START_TEST(large_fleet_flies_as_sub_groups)
{
    /* six vehicles asked to fly line abreast: two formations of three (PLN_FORMATION_MAX
     * 4), each on its own block of lanes; every lane flown exactly once */
    planned r = plan_example_with("holes-20km2", "line-abreast", 0);
    const pln_plan *p = r.p;
    int leaders = 0, lanes = 0;
    for (int k = 0; k < p->n_vehicles; k++) {
        leaders += p->vehicles[k].leader;
        for (int i = p->vehicles[k].first_leg; i < p->vehicles[k].first_leg + p->vehicles[k].n_legs; i++)
            lanes += p->legs[i].kind == PLN_LANE;
    }
    ck_assert_int_eq(leaders, 2);
    ck_assert_int_eq(lanes, p->areas[0].lanes);
    check_consistent(&r);
    done(&r);
}
END_TEST

START_TEST(column_gives_repeated_looks)
{
    /* two vehicles in column on the convex area: each flies every lane; the lanes are
     * set for the per-look pod 1 − √(1 − 0.9) and the cumulative pod meets 0.9 */
    planned r = plan_example_with("convex", "column", 2);
    const pln_plan *p = r.p;
    const msn_mission *m = r.m;
    /* the per-look pod 1 − √(1 − 0.9) = 0.684 is met at the widest spacing complete
     * coverage allows (R − g/2 = 45 m); two looks then give more than 0.9 */
    msn_requirements look = m->req;
    look.pod = 1 - sqrt(1 - 0.9);
    ck_assert_double_eq_tol(p->spacing_m, det_spacing_sidescan(&look, 1), 1e-9);
    double one = det_pod_sidescan(m->req.law, 50, 10, p->areas[0].line_spacing_m, 1);
    ck_assert_double_eq_tol(p->areas[0].pod_interior, 1 - (1 - one) * (1 - one), 1e-12);
    ck_assert(p->areas[0].pod_interior >= 0.9);
    /* both vehicles' lanes count as laid: two looks at every point */
    ck_assert(p->areas[0].pod_expected > 1 - (1 - one) && p->areas[0].pod_expected <= p->areas[0].pod_interior + 1e-9);
    int lanes[2] = {0, 0};
    for (int k = 0; k < 2; k++)
        for (int i = p->vehicles[k].first_leg; i < p->vehicles[k].first_leg + p->vehicles[k].n_legs; i++)
            lanes[k] += p->legs[i].kind == PLN_LANE;
    ck_assert_int_eq(lanes[0], p->areas[0].lanes);
    ck_assert_int_eq(lanes[1], p->areas[0].lanes);
    check_consistent(&r);
    done(&r);
}
END_TEST

START_TEST(three_areas_transit_keeps_bottom_lock)
{
    /* a transit over south-ground's 47 m at the usual 10 m is 37 m up, past the DVL's
     * 30 m: the legs over it go deep enough to keep the lock (47 − 30 + 3 = 20 m in the
     * transit's 35 m of water), so the predicted error stays within the budget without
     * a fix (it read 78.8 m at 2σ against 37.6 m) */
    planned r = plan_example("three-areas");
    const pln_plan *p = r.p;
    double dvl = nav_def_default().dvl_range_m;
    int deepened = 0;
    for (int i = 0; i < p->n_legs; i++) {
        const pln_leg *l = &p->legs[i];
        if (l->kind != PLN_TRANSIT)
            continue;
        double z = p->pz[l->first];
        /* the transits between areas (the links within one fly at its survey depth) */
        double lock_z = 47 - dvl + 3;
        int between = fabs(z - 10) < 1e-9 || fabs(z - lock_z) < 1e-9;
        deepened += fabs(z - lock_z) < 1e-9;
        for (int q = l->first; q + 1 < l->first + l->n; q++)
            for (int j = 0; j <= 50; j++) {
                double x = p->px[q] + j / 50.0 * (p->px[q + 1] - p->px[q]), y = p->py[q] + j / 50.0 * (p->py[q + 1] - p->py[q]);
                double w = pln_water_at(r.m, x, y);
                ck_assert_msg(w - z <= dvl, "leg %d at %.0f m over %.0f m of water", i, z, w);
                ck_assert_msg(!between || w - z >= 10, "leg %d at %.0f m over %.0f m of water", i, z, w);
            }
    }
    fprintf(stderr, "plan three-areas: %d transit legs deepened for the DVL, predicted error %.2f m rms, %.1f m at 2σ "
            "(budget %.1f m)\n", deepened, p->nav.predicted_rms_m, p->nav.predicted_max_m, p->nav.budget_m);
    ck_assert(deepened > 0);
    ck_assert(p->nav.within_budget);
    ck_assert_int_eq(p->nav.n_surfacings, 0);
    done(&r);
}
END_TEST

START_TEST(replan_after_losing_a_vehicle)
{
    planned r = plan_example("three-areas");
    double cov_before = r.p->coverage_length_m;
    double t_lost = 0.5 * r.p->vehicles[1].duration_s;
    double v0_before = r.p->vehicles[0].coverage_m;
    shl_err e;
    ck_assert_int_eq(pln_replan_lost(r.m, r.p, 1, t_lost, &e), SHL_OK);
    check_consistent(&r);
    /* nothing is lost: vehicle 0 takes the unfinished lanes */
    ck_assert_double_eq_tol(r.p->coverage_length_m, cov_before, 1e-6 * cov_before);
    ck_assert(r.p->vehicles[0].coverage_m > v0_before + 1000);
    const pln_vehicle *v1 = &r.p->vehicles[1];
    ck_assert(r.p->legs[v1->first_leg + v1->n_legs - 1].t_end_s <= t_lost);
    ck_assert(r.p->lost[1]);
    ck_assert(r.p->n_warnings >= 1 && strstr(r.p->warnings[0], "vehicle 1 lost"));
    ck_assert_int_eq(pln_replan_lost(r.m, r.p, 1, t_lost, &e), SHL_EINVAL);
    ck_assert_int_eq(pln_replan_lost(r.m, r.p, 0, t_lost, &e), SHL_ESTATE);
    done(&r);
}
END_TEST

START_TEST(documentation_leg_inserted)
{
    planned r = plan_example("convex");
    double before = r.p->duration_s;
    const msn_area *a = &r.m->areas[0];
    double cx = 0, cy = 0;
    for (int i = 0; i < ply_ring_size(&a->poly, 0); i++) {
        cx += a->poly.pts[i].x / ply_ring_size(&a->poly, 0);
        cy += a->poly.pts[i].y / ply_ring_size(&a->poly, 0);
    }
    shl_err e;
    ck_assert_int_eq(pln_insert_document(r.m, r.p, 0, cx, cy, 0.5 * before, &e), SHL_OK);
    check_consistent(&r);
    ck_assert(r.p->vehicles[0].document_m > 100);
    ck_assert(r.p->duration_s > before);
    int docs = 0;
    for (int i = 0; i < r.p->n_legs; i++)
        docs += r.p->legs[i].kind == PLN_DOCUMENT;
    ck_assert(docs >= 5);
    ck_assert_int_eq(pln_insert_document(r.m, r.p, 3, cx, cy, 0, &e), SHL_EINVAL);
    done(&r);
}
END_TEST

START_TEST(cli_plan_and_exports)
{
    char dir[] = "/tmp/shoal_planXXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    char args[1024];
    snprintf(args, sizeof args,
             "plan examples/missions/three-areas.json --out %s/p.json --geojson %s/p.geojson --kml %s/p.kml --csv %s/p.csv --qgc %s/v",
             dir, dir, dir, dir, dir);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    char path[256];
    json_error_t je;
    snprintf(path, sizeof path, "%s/p.json", dir);
    json_t *j = json_load_file(path, 0, &je);
    ck_assert_ptr_nonnull(j);
    json_t *s = json_object_get(j, "summary");
    const char *keys[] = {"feasible", "warnings", "duration_s", "coverage_length_m", "transit_length_m", "turns", "energy_wh", "areas"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        ck_assert_msg(json_object_get(s, keys[i]) != NULL, "summary lacks %s", keys[i]);
    json_t *a0 = json_array_get(json_object_get(s, "areas"), 0);
    const char *akeys[] = {"name", "sweep_angle_deg", "line_spacing_m", "lanes", "pod_expected"};
    for (size_t i = 0; i < sizeof akeys / sizeof akeys[0]; i++)
        ck_assert(json_object_get(a0, akeys[i]) != NULL);
    json_t *leg = json_array_get(json_object_get(json_array_get(json_object_get(j, "vehicles"), 0), "legs"), 0);
    ck_assert_str_eq(json_string_value(json_object_get(leg, "kind")), "transit");
    json_t *pt = json_array_get(json_object_get(leg, "path"), 0);
    ck_assert_int_eq((int)json_array_size(pt), 3); /* lon, lat, depth */
    ck_assert(fabs(json_real_value(json_array_get(pt, 0)) + 4.2) < 1.0); /* off Plymouth */
    json_decref(j);
    snprintf(path, sizeof path, "%s/p.geojson", dir);
    j = json_load_file(path, 0, &je);
    ck_assert_str_eq(json_string_value(json_object_get(j, "type")), "FeatureCollection");
    json_decref(j);
    snprintf(path, sizeof path, "%s/v-1.plan", dir);
    j = json_load_file(path, 0, &je);
    ck_assert_str_eq(json_string_value(json_object_get(j, "fileType")), "Plan");
    ck_assert(json_array_size(json_object_get(json_object_get(j, "mission"), "items")) > 10);
    json_decref(j);
    snprintf(path, sizeof path, "%s/p.kml", dir);
    char *kml = tu_read_file(path, NULL);
    ck_assert(kml && strstr(kml, "<kml") && strstr(kml, "<LineString>"));
    free(kml);
    snprintf(path, sizeof path, "%s/p.csv", dir);
    char *csv = tu_read_file(path, NULL);
    ck_assert(csv && !strncmp(csv, "vehicle,leg,kind,area,point,lon,lat,depth_m,t_start_s,t_end_s\n", 62));
    free(csv);
    snprintf(args, sizeof args, "rm -rf %s", dir);
    ck_assert_int_eq(system(args), 0);
}
END_TEST

START_TEST(cli_invalid_mission_lists_every_problem)
{
    char path[] = "/tmp/shoal_badmXXXXXX";
    int fd = mkstemp(path);
    ck_assert(fd >= 0);
    size_t len;
    char *text = tu_read_file("examples/missions/convex.json", &len);
    /* two problems: pod 1.2 and a bad formation */
    char *p1 = strstr(text, "\"pod\"");
    ck_assert_ptr_nonnull(p1);
    FILE *f = fdopen(fd, "w");
    json_error_t je;
    json_t *j = json_loads(text, 0, &je);
    free(text);
    json_object_set_new(json_object_get(j, "requirements"), "pod", json_real(1.2));
    json_object_set_new(json_object_get(j, "fleet"), "formation", json_string("vee"));
    json_dumpf(j, f, 0);
    fclose(f);
    json_decref(j);
    char args[256], *err = NULL;
    snprintf(args, sizeof args, "plan %s", path);
    ck_assert_int_eq(tu_run_shoal(args, NULL, &err), 2);
    unlink(path);
    ck_assert_msg(strstr(err, "requirements.pod: ") && strstr(err, "fleet.formation: "), "stderr: %s", err);
    int lines = 0;
    for (char *c = err; *c; c++)
        lines += *c == '\n';
    ck_assert_int_eq(lines, 2);
    free(err);
}
END_TEST

/* Issue 22, part 3: the comms-aware group plan. The TDMA slot is the largest message's
 * time on a 1 kbit/s modem, the modem's reach over the slowest water, the processing
 * and the guard (seed 000 eqs. 2.37–2.38); each vehicle and the buoy have a slot; the
 * coastal formation stays within the modem's range, the holes-20km2 partition does not
 * and is warned of; the picture age is given by phase; the water's reach falls with
 * the sea state (the noise rises). */
START_TEST(comms_plan)
{
    planned r = plan_example("coastal");
    const pln_comms *c = &r.p->comms;
    double slot = 8.0 * 64 / 1000 + 3000 / c->sound_speed_mps + 0.3 + CPL_GUARD_S;
    ck_assert_msg(fabs(c->slot_min_s - slot) < 1e-9, "slot %.3f s against %.3f s", c->slot_min_s, slot);
    ck_assert(c->slot_s >= c->slot_min_s && c->slot_s == COM_SLOT_S);
    ck_assert_int_eq(c->n_slots, r.p->n_vehicles + 1);
    ck_assert(fabs(c->cycle_s - c->slot_s * c->n_slots) < 1e-9);
    ck_assert(c->worst_range_m > 0 && !c->beyond_range);
    ck_assert(c->n_windows >= 1 && c->window_share > 0.99);
    int transit = 0, survey = 0, ret = 0;
    for (int i = 0; i < c->n_phases; i++) {
        if (!(c->phase[i].vehicle_s > 0))
            continue;
        transit += c->phase[i].area < 0 && !c->phase[i].is_return;
        survey += c->phase[i].area >= 0;
        ret += c->phase[i].is_return;
        /* within reach, the picture is at least the half cycle and the delay old */
        ck_assert(c->phase[i].picture_age_s >= 0.5 * c->cycle_s);
    }
    ck_assert(transit == 1 && survey == 1 && ret == 1);
    ck_assert(c->loss_expected > 0 && c->loss_expected < 0.2);
    fprintf(stderr, "comms coastal: slot %.2f s (min %.2f), cycle %.0f s, widest %.0f m of %.0f m, picture %.1f s, "
            "loss %.3f\n", c->slot_s, c->slot_min_s, c->cycle_s, c->worst_range_m, c->range_m, c->picture_age_s,
            c->loss_expected);
    done(&r);
    r = plan_example("holes-20km2");
    /* beyond the leader's reach even through the relays, and re-forming it would need
     * more energy and time than the plan as first laid: said, not done */
    ck_assert(r.p->comms.beyond_range && !r.p->comms.reformed && r.p->comms.reform_tile_m > 0);
    ck_assert(r.p->comms.offer_unreached_s < r.p->comms.unreached_total_s);
    int warned = 0, offered = 0;
    for (int i = 0; i < r.p->n_warnings; i++) {
        warned += strstr(r.p->warnings[i], "from the leader at") != NULL;
        offered += strstr(r.p->warnings[i], "not re-formed") != NULL;
    }
    ck_assert_int_eq(warned, 1);
    ck_assert_int_eq(offered, 1);
    /* the relay of each stretch reaches more of the members' time beyond the leader than
     * one relay each for the whole mission (counted here on the legs every 10 s) */
    const pln_plan *hp = r.p;
    const pln_comms *hc = &hp->comms;
    double beyond = 0, out_sched = 0, out_main = 0;
    int cur[PLN_MAX_VEHICLES] = {0};
    for (double t = 0; t < hp->vehicles[0].duration_s; t += CPL_STEP_S) {
        double x[PLN_MAX_VEHICLES][3];
        int area, kind;
        for (int k = 0; k < hp->n_vehicles; k++)
            npl_position_from(hp, k, t, &cur[k], &x[k][0], &x[k][1], &x[k][2], &area, &kind);
        for (int k = 1; k < hp->n_vehicles; k++) {
            if (t > hp->vehicles[k].duration_s ||
                sqrt(pow(x[k][0] - x[0][0], 2) + pow(x[k][1] - x[0][1], 2) + pow(x[k][2] - x[0][2], 2)) <= hc->range_m)
                continue;
            beyond += CPL_STEP_S;
            int via[2] = {cpl_relay_at(hc, k, t), hc->relay[k]};
            for (int q = 0; q < 2; q++) {
                int i = via[q];
                int ok = i > 0 && t <= hp->vehicles[i].duration_s &&
                         sqrt(pow(x[k][0] - x[i][0], 2) + pow(x[k][1] - x[i][1], 2) + pow(x[k][2] - x[i][2], 2)) <= hc->range_m &&
                         sqrt(pow(x[i][0] - x[0][0], 2) + pow(x[i][1] - x[0][1], 2) + pow(x[i][2] - x[0][2], 2)) <= hc->range_m;
                *(q ? &out_main : &out_sched) += ok ? 0 : CPL_STEP_S;
            }
        }
    }
    fprintf(stderr, "comms holes-20km2: members beyond the leader %.0f s; out of reach %.0f s with the relay of each "
            "stretch, %.0f s with one relay each (plan: %.0f s)\n", beyond, out_sched, out_main, hc->unreached_total_s);
    ck_assert(out_sched < 0.8 * out_main);
    ck_assert(fabs(out_sched - hc->unreached_total_s) <= 0.01 * beyond);
    done(&r);
    msn_hydrology h;
    memset(&h, 0, sizeof h);
    h.depth_m = 30;
    h.sound_speed_mps = 1500;
    h.temperature_c = h.salinity_psu = NAN;
    h.sea_state = 1;
    double calm = cpl_water_range_m(&h);
    h.sea_state = 6;
    double rough = cpl_water_range_m(&h);
    fprintf(stderr, "comms: the modem's reach over 30 m of water %.0f m at sea state 1, %.0f m at 6\n", calm, rough);
    ck_assert(rough < 0.8 * calm && rough > 100);
}
END_TEST

/* Issue 22: a group spread beyond the modem's range is re-formed or sub-grouped. The
 * partition of tests/data/comms-strip.json (three vehicles on 7 km lanes) takes its
 * members 6 km from the leader; worked in tiles with the leader's run in the middle it
 * keeps every member within range of the leader or of its relay, which is itself
 * within range of the leader, at every 10 s of the plan (checked here on the legs, not
 * on commsplan's own count), for a few percent more time. The other examples' plans
 * are within reach and unchanged. */
START_TEST(comms_spread_re_formed_or_relayed)
{
    planned r = plan_example("tests/data/comms-strip.json");
    const pln_plan *p = r.p;
    const pln_comms *c = &p->comms;
    ck_assert(c->reformed && c->reform_tile_m > 0);
    ck_assert_msg(c->before_spread_m > c->range_m && c->before_unreached_s > 0, "before: %.0f m, %.0f s out of reach",
                  c->before_spread_m, c->before_unreached_s);
    ck_assert(!c->beyond_range && c->unreached_total_s == 0);
    double horizon = 0, worst = 0;
    for (int k = 0; k < p->n_vehicles; k++)
        horizon = fmax(horizon, p->vehicles[k].duration_s);
    int out = 0, relayed = 0;
    for (double t = 0; t < horizon; t += 10) {
        double x[PLN_MAX_VEHICLES][3];
        int area, kind;
        for (int k = 0; k < p->n_vehicles; k++)
            npl_position_at(p, k, t, &x[k][0], &x[k][1], &x[k][2], &area, &kind);
        if (t > p->vehicles[0].duration_s)
            continue;
        for (int k = 1; k < p->n_vehicles; k++) {
            if (t > p->vehicles[k].duration_s)
                continue;
            double d0 = sqrt(pow(x[k][0] - x[0][0], 2) + pow(x[k][1] - x[0][1], 2) + pow(x[k][2] - x[0][2], 2));
            worst = fmax(worst, d0);
            if (d0 <= c->range_m)
                continue;
            int i = cpl_relay_at(c, k, t);
            ck_assert_msg(i > 0 && i < p->n_vehicles && i != k, "vehicle %d beyond the leader with no relay", k + 1);
            double di = sqrt(pow(x[k][0] - x[i][0], 2) + pow(x[k][1] - x[i][1], 2) + pow(x[k][2] - x[i][2], 2));
            double dl = sqrt(pow(x[i][0] - x[0][0], 2) + pow(x[i][1] - x[0][1], 2) + pow(x[i][2] - x[0][2], 2));
            out += di > c->range_m || dl > c->range_m;
            relayed++;
        }
    }
    fprintf(stderr, "comms strip: widest from the leader %.0f m (as first laid %.0f m, %.0f s out of reach), %d relayed "
                    "samples, %d out of reach; %.0f s against %.0f s\n",
            worst, c->before_spread_m, c->before_unreached_s, relayed, out, p->duration_s, c->before_duration_s);
    ck_assert_int_eq(out, 0);
    ck_assert(fabs(worst - c->lead_spread_m) < 50);
    /* the tiles cover the area as the plan as first laid did, within its limits */
    ck_assert(p->feasible && p->keepout_legs == 0 && !p->areas[0].unreached_short);
    ck_assert(p->areas[0].pod_expected > r.m->req.pod - 0.01);
    ck_assert(p->duration_s < 1.1 * c->before_duration_s);
    done(&r);
    /* within reach: no relays, no re-forming */
    static const char *const within[] = {"coastal", "three-areas"};
    for (int i = 0; i < 2; i++) {
        r = plan_example(within[i]);
        ck_assert(r.p->comms.lead_spread_m < r.p->comms.range_m && r.p->comms.n_relayed == 0);
        ck_assert(!r.p->comms.reformed && r.p->comms.reform_tile_m == 0);
        done(&r);
    }
}
END_TEST

/* Issue 22: where the fixes are scarce the lane overlap widens by the predicted error.
 * A magnetometer survey of convex (definite range 20 m: a 40 m swath laid 35 m apart,
 * so the overlap absorbs 2.4 m) asked to keep within 3 m: with surfacing allowed the
 * budget is kept by GNSS surfacings; with none allowed (under ice, a shipping lane) the
 * buoy's fixes leave 4.9 m at 2σ in the area, so the lanes close in until the overlap
 * absorbs it, and the plan says so. Within the default budget nothing changes. */
START_TEST(no_surfacing_widens_the_overlap)
{
    json_t *base = load_example("convex");
    json_t *rq = json_object_get(base, "requirements");
    json_object_set_new(rq, "sensor", json_string("magnetometer"));
    json_object_set_new(rq, "range_m", json_real(20));
    json_object_set_new(rq, "pod_law", json_string("definite-range"));
    json_object_set_new(rq, "document_contacts", json_false());
    json_object_set_new(rq, "max_position_error_m", json_real(3));
    json_object_del(rq, "nadir_gap_m");
    planned a = plan_json(json_deep_copy(base), "surfacing");
    json_object_set_new(rq, "surfacing", json_false());
    planned b = plan_json(json_deep_copy(base), "no surfacing");
    json_object_del(rq, "max_position_error_m");
    planned c = plan_json(base, "no surfacing, default budget");
    const pln_area_summary *sa = &a.p->areas[0], *sb = &b.p->areas[0], *sc = &c.p->areas[0];
    double W = pln_area_swath_m(b.m, b.p, 0), err = b.p->nav.area_max_m[sb->area];
    fprintf(stderr, "plan magnetometer convex: surfacing %d surfacings, lanes %.1f m; none allowed: lanes %.1f m "
            "(%d lanes, was %d) for %.2f m at 2σ, the overlap absorbs %.2f m, %+.0f s; default budget %.1f m: lanes %.1f m\n",
            a.p->nav.n_surfacings, sa->line_spacing_m, sb->line_spacing_m, sb->lanes, sa->lanes, err,
            0.5 * (W - sb->line_spacing_m), b.p->duration_s - a.p->duration_s, c.p->nav.budget_m, sc->line_spacing_m);
    ck_assert(a.p->nav.n_surfacings > 0 && sa->nav_margin_m == 0);
    ck_assert_int_eq(b.p->nav.n_surfacings, 0);
    ck_assert(sb->nav_margin_m > 0 && sb->line_spacing_m < sa->line_spacing_m - 1 && sb->lanes > sa->lanes);
    ck_assert(err > b.p->nav.budget_m && err <= 0.5 * (W - sb->line_spacing_m) + PLN_WIDEN_TOL_M);
    ck_assert(err > 0.5 * (W - sa->line_spacing_m)); /* as first laid it would open gaps */
    ck_assert(sb->line_spacing_m >= PLN_WIDEN_MIN_SHARE * sa->line_spacing_m);
    int said = 0;
    for (int i = 0; i < b.p->n_warnings; i++)
        said += strstr(b.p->warnings[i], "no surfacing and few fixes: lanes") != NULL;
    ck_assert_int_eq(said, 1);
    check_consistent(&b);
    ck_assert(c.p->nav.area_max_m[sc->area] <= c.p->nav.budget_m);
    ck_assert(sc->nav_margin_m == 0 && fabs(sc->line_spacing_m - sa->line_spacing_m) < 1e-9);
    done(&a);
    done(&b);
    done(&c);
}
END_TEST

/* Issue 22: the loss the plan expects counts where the documentations put the vehicles.
 * Coastal's partitions drift out of step with the plan's timing as each documents its
 * contacts (400–1,250 s by mid-mission in seed 1), farther apart than planned: the loss
 * over the draws of where they fall is above the loss on the plan's own timing, which is
 * what the plan gives with no contacts to document. (The runs: 5.13 ± 0.53 % over 50
 * seeds against 5.17 % planned; 3.47 % on the plan's timing.) */
START_TEST(comms_loss_counts_documentation)
{
    json_t *j = load_example("coastal");
    json_object_set_new(json_object_get(j, "requirements"), "document_contacts", json_false());
    planned quiet = plan_json(j, "coastal without documentation");
    planned r = plan_example("coastal");
    fprintf(stderr, "comms coastal: loss %.4f with the documentations drawn, %.4f without contacts; picture %.2f s, %.2f s\n",
            r.p->comms.loss_expected, quiet.p->comms.loss_expected, r.p->comms.picture_age_s,
            quiet.p->comms.picture_age_s);
    ck_assert(r.p->documentation_n > 0 && quiet.p->documentation_n == 0);
    ck_assert(r.p->comms.loss_expected > quiet.p->comms.loss_expected + 0.01);
    /* the same plan twice: the draws are the plan's own, not the clock's */
    planned again = plan_example("coastal");
    ck_assert(again.p->comms.loss_expected == r.p->comms.loss_expected);
    done(&quiet);
    done(&r);
    done(&again);
}
END_TEST

Suite *suite_plan(void)
{
    Suite *s = suite_create("plan");
    TCase *tc = tcase_create("global planner");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, convex_example);
    tcase_add_test(tc, comms_plan);
    tcase_add_test(tc, comms_spread_re_formed_or_relayed);
    tcase_add_test(tc, comms_loss_counts_documentation);
    tcase_add_test(tc, no_surfacing_widens_the_overlap);
    tcase_add_test(tc, three_areas_route_around_the_exclusion);
    tcase_add_test(tc, three_areas_transit_keeps_bottom_lock);
    tcase_add_test(tc, holes_example_reports_infeasible_with_fixes);
    tcase_add_test(tc, large_fleet_flies_as_sub_groups);
    tcase_add_test(tc, column_gives_repeated_looks);
    tcase_add_test(tc, replan_after_losing_a_vehicle);
    tcase_add_test(tc, documentation_leg_inserted);
    tcase_add_test(tc, cli_plan_and_exports);
    tcase_add_test(tc, cli_invalid_mission_lists_every_problem);
    suite_add_tcase(s, tc);
    return s;
}
