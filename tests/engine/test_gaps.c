/* SPDX-License-Identifier: MIT
 * test_gaps.c — gap repair export: a survey that misses one lane and a small patch
 * gives one gap polygon of the stripe's area, the patch falls under min_area_m2, and
 * the gaps spliced into the mission parse and plan; holes, corner contacts, too many
 * holes, vertices, square metres or gaps stay valid and conservative; names fit; bad
 * input names its field. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/plan.h"
#include "../../engine/sensors.h"
#include "../../engine/gaps.h"
#include "../test_util.h"

/* An example mission: the document (caller decrefs) and its parse (caller frees). */
static msn_mission *load_example(const char *name, json_t **doc)
{
    char path[256];
    snprintf(path, sizeof path, "examples/missions/%s.json", name);
    size_t len;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    msn_mission *m = malloc(sizeof *m);
    msn_errors errs;
    ck_assert_msg(msn_parse(text, len, m, &errs) == SHL_OK, "%s: %s: %s", path, errs.err[0].field, errs.err[0].msg);
    json_error_t je;
    *doc = json_loads(text, 0, &je);
    ck_assert_ptr_nonnull(*doc);
    free(text);
    return m;
}

/* The mission document with its areas replaced by the gaps, parsed (caller frees). */
static msn_mission *splice_and_parse(const json_t *doc, const json_t *gaps)
{
    shl_err e;
    json_t *spliced = gap_splice(doc, gaps, &e);
    ck_assert_msg(spliced != NULL, "splice: %s: %s", e.field, e.msg);
    char *text = json_dumps(spliced, 0);
    json_decref(spliced);
    msn_mission *m = malloc(sizeof *m);
    msn_errors errs;
    shl_code rc = msn_parse(text, strlen(text), m, &errs);
    ck_assert_msg(rc == SHL_OK, "gap mission: %d problems, first %s: %s", errs.n, errs.err[0].field, errs.err[0].msg);
    free(text);
    return m;
}

static double num_at(const json_t *o, const char *k)
{
    return json_number_value(json_object_get(o, k));
}

static const json_t *gap_entry(const json_t *fc, int i)
{
    return json_array_get(json_object_get(fc, "gaps"), (size_t)i);
}

/* Area of p between y = ya and y = yb (a band along x), by its chords. */
static double band_area(const ply_polygon *p, double ya, double yb)
{
    const double dy = 0.01;
    double a = 0, s[64];
    for (double y = ya + dy / 2; y < yb; y += dy) {
        int n = ply_scanline(p, 0, y, s, 64);
        for (int k = 0; k + 1 < n; k += 2)
            a += (s[k + 1] - s[k]) * dy;
    }
    return a;
}

/* No vertex of any ring lies on a straight run. */
static void assert_no_collinear(const ply_polygon *p)
{
    for (int r = 0; r < p->n_rings; r++) {
        int n = ply_ring_size(p, r);
        const ply_pt *q = p->pts + p->ring_start[r];
        for (int i = 0; i < n; i++) {
            ply_pt a = q[(i + n - 1) % n], b = q[i], c = q[(i + 1) % n];
            double ux = b.x - a.x, uy = b.y - a.y, vx = c.x - b.x, vy = c.y - b.y;
            double sine = fabs(ux * vy - uy * vx) / (hypot(ux, uy) * hypot(vx, vy));
            ck_assert_msg(sine > 0.5, "ring %d vertex %d is on a straight run (sin %.3g)", r, i, sine);
        }
    }
}

/* convex.json's one area surveyed by north-running lanes 80 m apart (4 m cells), every
 * lane but one flown, and one lane interrupted for 12 m. */
typedef struct survey {
    json_t *doc;
    msn_mission *m;
    sns_map map;
    uint8_t *buf;
    double S, stripe_y0, stripe_m2, patch_m2;
} survey;

static survey fly_survey(void)
{
    survey v;
    v.m = load_example("convex", &v.doc);
    const ply_polygon *p = &v.m->areas[0].poly;
    const double cell = 4, R = 80.0 / 2 - cell / 4; /* neighbours' swaths meet, not overlap */
    v.S = 80;
    long bytes = sns_map_bytes(p, cell);
    ck_assert(bytes > 0);
    v.buf = malloc((size_t)bytes);
    sns_map_init(&v.map, p, cell, v.buf);
    sns_map *mp = &v.map;
    int lanes = (int)ceil(mp->ny * cell / v.S), stripe = lanes / 2, patch_lane = stripe - 3;
    int pi0 = mp->nx / 2; /* the patch: cells pi0 .. pi0 + 2 along lane patch_lane */
    for (int k = 0; k < lanes; k++) {
        if (k == stripe)
            continue;
        for (double x = mp->x0 + 1; x < mp->x0 + mp->nx * cell; x += 2) {
            int i = (int)floor((x - mp->x0) / cell);
            if (k == patch_lane && i >= pi0 && i < pi0 + 3)
                continue;
            sns_map_mark(mp, x, mp->y0 + (k + 0.5) * v.S, 0, 0, R);
        }
    }
    v.stripe_y0 = mp->y0 + stripe * v.S;
    v.stripe_m2 = band_area(p, v.stripe_y0, v.stripe_y0 + v.S);
    long patch = 0;
    for (int i = pi0; i < pi0 + 3; i++)
        for (int j = patch_lane * 20; j < (patch_lane + 1) * 20; j++)
            patch += mp->cells[(long)i * mp->ny + j] == 1;
    v.patch_m2 = (double)patch * cell * cell;
    return v;
}

static void land(survey *v)
{
    json_decref(v->doc);
    free(v->m);
    free(v->buf);
}

START_TEST(missed_lane_becomes_one_gap_area)
{
    survey v = fly_survey();
    ck_assert_msg(v.patch_m2 == 60 * 16, "the patch lies inside the area: %g m²", v.patch_m2);
    shl_err e;
    json_t *fc = gap_geojson(v.m, &v.map, 1, 2000, &e);
    ck_assert_msg(fc != NULL, "%s: %s", e.field, e.msg);
    ck_assert_str_eq(json_string_value(json_object_get(fc, "type")), "FeatureCollection");
    json_t *fs = json_object_get(fc, "features");
    ck_assert_int_eq(json_array_size(fs), 1);
    const json_t *g = gap_entry(fc, 0);
    double poly_m2 = num_at(g, "polygon_m2"), unseen_m2 = num_at(g, "unseen_m2");
    printf("gaps: stripe %.0f m² expected, polygon %.0f m² (%+.2f %%), unseen cells %.0f m²; patch %.0f m² dropped\n",
           v.stripe_m2, poly_m2, 100 * (poly_m2 / v.stripe_m2 - 1), unseen_m2, v.patch_m2);
    ck_assert_msg(fabs(poly_m2 / v.stripe_m2 - 1) < 0.03, "stripe polygon %g m², expected %g", poly_m2, v.stripe_m2);
    ck_assert(poly_m2 >= unseen_m2);
    ck_assert_double_eq(num_at(g, "grid_m"), 4);
    /* the patch went under min_area_m2, nothing under the cap */
    json_t *dr = json_object_get(fc, "dropped");
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(dr, "below_min_area"), "count")), 1);
    ck_assert_double_eq_tol(num_at(json_object_get(dr, "below_min_area"), "unseen_m2"), v.patch_m2, 1e-6);
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(dr, "over_limit"), "count")), 0);
    ck_assert(json_is_false(json_object_get(fc, "truncated")));
    /* the feature is an area: name, the source's priority and hydrology, nothing more */
    json_t *pr = json_object_get(json_array_get(fs, 0), "properties");
    ck_assert_int_eq(json_object_size(pr), 3);
    ck_assert_str_eq(json_string_value(json_object_get(pr, "name")), "shelf-box-gap-1");
    ck_assert_str_eq(json_string_value(json_array_get(json_object_get(json_object_get(fc, "sources"), "shelf-box"), 0)),
                     "shelf-box-gap-1");
    /* RFC 7946: the shell runs counter-clockwise in lon/lat */
    json_t *ring = json_array_get(json_object_get(json_object_get(json_array_get(fs, 0), "geometry"), "coordinates"), 0);
    double twice = 0;
    for (size_t i = 0; i + 1 < json_array_size(ring); i++) {
        json_t *a = json_array_get(ring, i), *b = json_array_get(ring, i + 1);
        twice += json_number_value(json_array_get(a, 0)) * json_number_value(json_array_get(b, 1)) -
                 json_number_value(json_array_get(b, 0)) * json_number_value(json_array_get(a, 1));
    }
    ck_assert(twice > 0);

    /* spliced into the mission it parses as the new area set and plans */
    msn_mission *gm = splice_and_parse(v.doc, fc);
    ck_assert_int_eq(gm->n_areas, 1);
    const msn_area *a = &gm->areas[0], *src = &v.m->areas[0];
    ck_assert_str_eq(a->name, "shelf-box-gap-1");
    ck_assert_int_eq(a->priority, src->priority);
    ck_assert_double_eq_tol(a->hydrology.depth_m, src->hydrology.depth_m, 1e-9);
    ck_assert_int_eq(a->hydrology.n_layers, src->hydrology.n_layers);
    ck_assert_double_eq_tol(a->hydrology.current[0].speed_mps, src->hydrology.current[0].speed_mps, 1e-9);
    ck_assert_double_eq_tol(a->hydrology.current[0].toward_rad, src->hydrology.current[0].toward_rad, 1e-9);
    ck_assert_double_eq_tol(a->hydrology.sound_speed_mps, src->hydrology.sound_speed_mps, 1e-9);
    ck_assert_int_eq(a->hydrology.sea_state, src->hydrology.sea_state);
    ck_assert_str_eq(a->hydrology.bottom, src->hydrology.bottom);
    ck_assert_double_eq_tol(a->area_m2, poly_m2, 1.0); /* through lon/lat and back: cm */
    ck_assert_int_eq(a->poly.n_rings, 1);
    assert_no_collinear(&a->poly);
    /* it is the stripe: inside the band, from end to end */
    for (int i = 0; i < ply_ring_size(&a->poly, 0); i++)
        ck_assert(a->poly.pts[i].y > v.stripe_y0 - 0.05 && a->poly.pts[i].y < v.stripe_y0 + v.S + 0.05);
    veh_model *vm = tu_load_model(gm->fleet.vehicle);
    pln_plan *plan = malloc(sizeof *plan);
    ck_assert_msg(pln_plan_mission(gm, vm, plan, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    ck_assert_int_eq(plan->n_areas, 1);
    ck_assert(plan->areas[0].lanes >= 1 && plan->coverage_length_m > 0);
    printf("gaps: the gap plan: %d lanes at %.1f m, %.0f m of coverage, %.0f s, feasible %d\n", plan->areas[0].lanes,
           plan->areas[0].line_spacing_m, plan->coverage_length_m, plan->duration_s, plan->feasible);
    free(plan);
    free(vm);
    free(gm);
    json_decref(fc);

    /* with no minimum the patch is a second gap of exactly its cells */
    fc = gap_geojson(v.m, &v.map, 1, 0, &e);
    ck_assert_ptr_nonnull(fc);
    ck_assert_int_eq(json_array_size(json_object_get(fc, "features")), 2);
    ck_assert_str_eq(json_string_value(json_object_get(gap_entry(fc, 1), "name")), "shelf-box-gap-2");
    ck_assert_double_eq_tol(num_at(gap_entry(fc, 1), "polygon_m2"), v.patch_m2, 0.01);
    gm = splice_and_parse(v.doc, fc);
    ck_assert_int_eq(gm->n_areas, 2);
    free(gm);
    json_decref(fc);
    land(&v);
}
END_TEST

/* A hand-made map over (0, 0) of n × n cells of 5 m, all seen. */
static sns_map blank_map(int n, uint8_t *buf)
{
    sns_map mp = {0, 0, 5, n, n, buf, (long)n * n, (long)n * n};
    memset(buf, 2, (size_t)n * n);
    return mp;
}

static void unsee(sns_map *mp, int i0, int j0, int i1, int j1)
{
    for (int i = i0; i <= i1; i++)
        for (int j = j0; j <= j1; j++)
            mp->cells[(long)i * mp->ny + j] = 1;
}

static void see(sns_map *mp, int i0, int j0, int i1, int j1)
{
    for (int i = i0; i <= i1; i++)
        for (int j = j0; j <= j1; j++)
            mp->cells[(long)i * mp->ny + j] = 2;
}

/* gm's areas are valid gap areas: within the vertex limit, corners only, and (when mp
 * is given) together covering every unseen cell of mp. Frees gm. */
static void assert_valid_gaps(msn_mission *gm, const sns_map *mp)
{
    for (int a = 0; a < gm->n_areas; a++) {
        ck_assert(gm->areas[a].poly.ring_start[gm->areas[a].poly.n_rings] <= PLY_MAX_POINTS);
        assert_no_collinear(&gm->areas[a].poly);
    }
    for (int i = 0; mp && i < mp->nx; i++)
        for (int j = 0; j < mp->ny; j++) {
            if (mp->cells[(long)i * mp->ny + j] != 1)
                continue;
            double x = mp->x0 + (i + 0.5) * mp->cell_m, y = mp->y0 + (j + 0.5) * mp->cell_m;
            int in = 0;
            for (int a = 0; a < gm->n_areas && !in; a++)
                in = ply_contains(&gm->areas[a].poly, x, y);
            ck_assert_msg(in, "unseen cell (%d, %d) is in no gap", i, j);
        }
    free(gm);
}

START_TEST(holes_and_corner_contacts_stay_valid)
{
    json_t *doc;
    msn_mission *m = load_example("convex", &doc);
    uint8_t *buf = malloc(200 * 200);
    sns_map mp = blank_map(60, buf);
    /* a 20 × 20 block with a seen 4 × 4 hole, a seen cell touching the hole at its
     * corner, a notch at the block's corner and a seen cell touching the notch at its
     * corner (a hole touching the shell): three pinches */
    unsee(&mp, 2, 2, 21, 21);
    see(&mp, 8, 8, 11, 11);
    see(&mp, 12, 12, 12, 12);
    see(&mp, 21, 21, 21, 21);
    see(&mp, 20, 20, 20, 20);
    /* two blocks touching only at a corner, and one 1-cell line of cells diagonal */
    unsee(&mp, 30, 2, 34, 6);
    unsee(&mp, 35, 7, 39, 11);
    for (int k = 0; k < 6; k++)
        unsee(&mp, 45 + k, 30 + k, 45 + k, 30 + k);
    shl_err e;
    json_t *fc = gap_geojson(m, &mp, 1, 0, &e);
    ck_assert_msg(fc != NULL, "%s: %s", e.field, e.msg);
    msn_mission *gm = splice_and_parse(doc, fc);
    ck_assert_int_eq(gm->n_areas, 3); /* the block, the touching pair, the diagonal */
    /* the block: 400 − 16 − 3 cells unseen; each pinch takes one seen cell in, so the
     * polygon is 400 − 16 − 1 (the notch) cells with its hole(s) */
    ck_assert(gm->areas[0].poly.n_rings >= 2);
    ck_assert_double_eq_tol(num_at(gap_entry(fc, 0), "unseen_m2"), (400 - 19) * 25.0, 1e-6);
    ck_assert_double_eq_tol(num_at(gap_entry(fc, 0), "polygon_m2"), (400 - 17) * 25.0, 1e-6);
    /* the pair: 50 cells and one of the corner cells between them */
    ck_assert_double_eq_tol(num_at(gap_entry(fc, 1), "polygon_m2"), 51 * 25.0, 1e-6);
    /* the diagonal line: 6 cells and the 5 that join them into a staircase */
    ck_assert_double_eq_tol(num_at(gap_entry(fc, 2), "polygon_m2"), 11 * 25.0, 1e-6);
    assert_valid_gaps(gm, &mp);
    json_decref(fc);
    free(buf);
    free(m);
    json_decref(doc);
}
END_TEST

START_TEST(too_many_holes_vertices_or_gaps_are_capped_conservatively)
{
    json_t *doc;
    msn_mission *m = load_example("convex", &doc);
    const int n = 300;
    uint8_t *buf = malloc((size_t)n * n);
    shl_err e;

    /* 100 single seen cells in an unseen block: 31 holes kept, 69 filled */
    sns_map mp = blank_map(n, buf);
    unsee(&mp, 1, 1, 40, 40);
    for (int i = 0; i < 10; i++)
        for (int j = 0; j < 10; j++)
            see(&mp, 4 + 3 * i, 4 + 3 * j, 4 + 3 * i, 4 + 3 * j);
    json_t *fc = gap_geojson(m, &mp, 1, 0, &e);
    ck_assert_msg(fc != NULL, "%s: %s", e.field, e.msg);
    ck_assert_int_eq(json_integer_value(json_object_get(gap_entry(fc, 0), "holes_filled")), 100 - (PLY_MAX_RINGS - 1));
    msn_mission *gm = splice_and_parse(doc, fc);
    ck_assert_int_eq(gm->areas[0].poly.n_rings, PLY_MAX_RINGS);
    assert_valid_gaps(gm, &mp);
    json_decref(fc);

    /* combs: 149 teeth one cell wide with one-cell gaps, 4 corners each; on both sides
     * of a spine that is more than PLY_MAX_POINTS, so that one is redrawn coarser, still
     * covering; the one-sided comb fits */
    mp = blank_map(n, buf);
    unsee(&mp, 100, 1, 101, 298);
    for (int j = 1; j < 298; j += 2) {
        unsee(&mp, 90, j, 99, j);
        unsee(&mp, 102, j, 111, j);
    }
    for (int j = 1; j < 298; j += 2)
        unsee(&mp, 60, j, 70, j);
    unsee(&mp, 71, 1, 71, 298);
    fc = gap_geojson(m, &mp, 1, 0, &e);
    ck_assert_msg(fc != NULL, "%s: %s", e.field, e.msg);
    ck_assert_int_eq(json_array_size(json_object_get(fc, "features")), 2);
    ck_assert(num_at(gap_entry(fc, 0), "grid_m") > 5);     /* the double comb was coarsened */
    ck_assert_double_eq(num_at(gap_entry(fc, 1), "grid_m"), 5); /* the single one fits */
    assert_valid_gaps(splice_and_parse(doc, fc), &mp);
    json_decref(fc);

    /* a 40 km square unseen (1 km cells) is over MSN_MAX_AREA_M2: cut into tiles of a
     * quarter of it (15 cells), 3 × 3 pieces sharing edges */
    mp = blank_map(40, buf);
    mp.cell_m = 1000;
    unsee(&mp, 0, 0, 39, 39);
    fc = gap_geojson(m, &mp, 1, 0, &e);
    ck_assert_msg(fc != NULL, "%s: %s", e.field, e.msg);
    ck_assert_int_eq(json_array_size(json_object_get(fc, "features")), 9);
    double sum = 0;
    for (int i = 0; i < 9; i++) {
        sum += num_at(gap_entry(fc, i), "polygon_m2");
        ck_assert(num_at(gap_entry(fc, i), "polygon_m2") <= MSN_MAX_AREA_M2 / 4);
    }
    ck_assert_double_eq_tol(sum, 1600e6, 1);
    assert_valid_gaps(splice_and_parse(doc, fc), &mp);
    json_decref(fc);

    /* 40 separate gaps of 1 .. 40 cells: the 32 largest are kept, the rest reported */
    mp = blank_map(n, buf);
    double small_m2 = 0;
    for (int k = 0; k < 40; k++) {
        int i = 2 + (k % 6) * 45, j = 2 + (k / 6) * 4;
        unsee(&mp, i, j, i + k, j);
        if (k < 40 - MSN_MAX_AREAS)
            small_m2 += (k + 1) * 25.0;
    }
    fc = gap_geojson(m, &mp, 1, 0, &e);
    ck_assert_msg(fc != NULL, "%s: %s", e.field, e.msg);
    ck_assert_int_eq(json_array_size(json_object_get(fc, "features")), MSN_MAX_AREAS);
    ck_assert(json_is_true(json_object_get(fc, "truncated")));
    json_t *over = json_object_get(json_object_get(fc, "dropped"), "over_limit");
    ck_assert_int_eq(json_integer_value(json_object_get(over, "count")), 40 - MSN_MAX_AREAS);
    ck_assert_double_eq_tol(num_at(over, "unseen_m2"), small_m2, 1e-6);
    /* largest first */
    ck_assert_double_eq_tol(num_at(gap_entry(fc, 0), "unseen_m2"), 40 * 25.0, 1e-6);
    gm = splice_and_parse(doc, fc);
    ck_assert_int_eq(gm->n_areas, MSN_MAX_AREAS);
    assert_valid_gaps(gm, NULL); /* 8 are left out */
    json_decref(fc);
    free(buf);
    free(m);
    json_decref(doc);
}
END_TEST

/* Long names are cut at a character boundary and stay unique; a mission's objects
 * follow their areas into the gaps or go when theirs has none. */
START_TEST(names_and_objects_follow_their_areas)
{
    json_t *doc;
    msn_mission *m = load_example("three-areas", &doc);
    ck_assert_int_eq(m->n_areas, 3);
    uint8_t *bufs[3];
    sns_map maps[3];
    for (int a = 0; a < 3; a++) {
        bufs[a] = malloc(40 * 40);
        maps[a] = blank_map(40, bufs[a]);
    }
    int sound = msn_find_area(m, "sound-approach"), other = sound == 0 ? 1 : 0;
    unsee(&maps[other], 5, 5, 14, 14);
    unsee(&maps[other], 20, 20, 24, 24);
    /* 62 bytes: 56 ASCII, an "é" where "-gap-1" makes the cut (at 57), a tail */
    static const char long_name[] = "a-long-area-name-that-fills-nearly-all-of-the-63-bytes-x\xc3\xa9tail";
    ck_assert_int_eq((int)strlen(long_name), 62);
    snprintf(m->areas[other].name, MSN_NAME, "%s", long_name);
    shl_err e;
    json_t *fc = gap_geojson(m, maps, 3, 0, &e);
    ck_assert_msg(fc != NULL, "%s: %s", e.field, e.msg);
    json_t *fs = json_object_get(fc, "features");
    ck_assert_int_eq(json_array_size(fs), 2);
    for (int i = 0; i < 2; i++) {
        const char *nm = json_string_value(json_object_get(json_object_get(json_array_get(fs, (size_t)i), "properties"), "name"));
        ck_assert_ptr_nonnull(nm);
        char expect[96];
        snprintf(expect, sizeof expect, "%.56s-gap-%d", long_name, i + 1); /* the "é" went whole */
        ck_assert_str_eq(nm, expect);
    }
    ck_assert_int_eq(json_array_size(json_object_get(json_object_get(fc, "sources"), "sound-approach")), 0);
    msn_mission *gm = splice_and_parse(doc, fc);
    ck_assert_int_eq(gm->n_areas, 2);
    ck_assert_int_eq(gm->n_objects, 1); /* the anchor was only expected in sound-approach */
    ck_assert_int_eq(gm->objects[0].n_areas, 0);
    free(gm);
    json_decref(fc);

    /* gaps in sound-approach: the anchor follows them */
    unsee(&maps[sound], 2, 2, 9, 9);
    fc = gap_geojson(m, maps, 3, 0, &e);
    ck_assert_ptr_nonnull(fc);
    gm = splice_and_parse(doc, fc);
    ck_assert_int_eq(gm->n_areas, 3);
    ck_assert_int_eq(gm->n_objects, 2);
    ck_assert_int_eq(gm->objects[1].n_areas, 1);
    ck_assert_str_eq(gm->areas[gm->objects[1].area[0]].name, "sound-approach-gap-1");
    free(gm);
    json_decref(fc);

    /* nothing unseen: an empty set, which the splice refuses */
    for (int a = 0; a < 3; a++)
        blank_map(40, bufs[a]);
    fc = gap_geojson(m, maps, 3, 0, &e);
    ck_assert_ptr_nonnull(fc);
    ck_assert_int_eq(json_array_size(json_object_get(fc, "features")), 0);
    ck_assert_ptr_null(gap_splice(doc, fc, &e));
    ck_assert_str_eq(e.field, "gaps.features");
    json_decref(fc);
    for (int a = 0; a < 3; a++)
        free(bufs[a]);
    free(m);
    json_decref(doc);
}
END_TEST

START_TEST(bad_input_names_the_field)
{
    json_t *doc;
    msn_mission *m = load_example("convex", &doc);
    uint8_t buf[100];
    sns_map mp = blank_map(10, buf);
    shl_err e;
    ck_assert_ptr_null(gap_geojson(m, &mp, 2, 0, &e));
    ck_assert_str_eq(e.field, "n_maps");
    ck_assert_ptr_null(gap_geojson(m, &mp, 1, -1, &e));
    ck_assert_str_eq(e.field, "min_area_m2");
    ck_assert_ptr_null(gap_geojson(m, &mp, 1, NAN, &e));
    ck_assert_str_eq(e.field, "min_area_m2");
    mp.cell_m = 0.01;
    ck_assert_ptr_null(gap_geojson(m, &mp, 1, 0, &e));
    ck_assert_str_eq(e.field, "maps[0].cell_m");
    mp.cell_m = 5;
    buf[37] = 7;
    ck_assert_ptr_null(gap_geojson(m, &mp, 1, 0, &e));
    ck_assert_str_eq(e.field, "maps[0].cells[37]");
    ck_assert_int_eq(e.code, SHL_EINVAL);
    buf[37] = 2;
    mp.nx = 1 << 13;
    mp.ny = 1 << 13;
    ck_assert_ptr_null(gap_geojson(m, &mp, 1, 0, &e));
    ck_assert_int_eq(e.code, SHL_ERANGE);
    ck_assert_str_eq(e.field, "maps[0]");
    ck_assert_ptr_null(gap_splice(doc, json_object_get(doc, "fleet"), &e));
    ck_assert_str_eq(e.field, "gaps.features");
    free(m);
    json_decref(doc);
}
END_TEST

Suite *suite_gaps(void)
{
    Suite *s = suite_create("gaps");
    TCase *tc = tcase_create("gap repair export");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, missed_lane_becomes_one_gap_area);
    tcase_add_test(tc, holes_and_corner_contacts_stay_valid);
    tcase_add_test(tc, too_many_holes_vertices_or_gaps_are_capped_conservatively);
    tcase_add_test(tc, names_and_objects_follow_their_areas);
    tcase_add_test(tc, bad_input_names_the_field);
    suite_add_tcase(s, tc);
    return s;
}
