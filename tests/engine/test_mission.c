/* SPDX-License-Identifier: MIT
 * test_mission.c — mission documents: the shipped examples parse into the areas they
 * were designed with, defaults are filled, and bad documents get every problem
 * reported, each naming its field. Bad documents are made by editing one valid base
 * document with jansson (a dotted path selects the value to change), so each case
 * differs from a good document in exactly the way it claims to. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/mission.h"
#include "../test_util.h"

/* A small valid mission off Santa Cruz: one ~445 m × 444 m square north-east of the
 * origin, side-scan, one vehicle. Optional fields are left out to test defaults. */
static const char BASE[] =
    "{\"name\": \"base\","
    " \"origin\": {\"lat\": 36.94, \"lon\": -122.01},"
    " \"launch\": {\"lat\": 36.945, \"lon\": -122.01},"
    " \"areas\": {\"type\": \"FeatureCollection\", \"features\": [{\"type\": \"Feature\","
    "   \"properties\": {\"name\": \"box\", \"hydrology\": {\"depth_m\": 30,"
    "     \"current\": {\"speed_mps\": 0.3, \"toward_deg\": 90}}},"
    "   \"geometry\": {\"type\": \"Polygon\", \"coordinates\": [[[-122.009, 36.941], [-122.004, 36.941],"
    "     [-122.004, 36.945], [-122.009, 36.945], [-122.009, 36.941]]]}}]},"
    " \"transit_hydrology\": {\"depth_m\": 20},"
    " \"objects\": [{\"class\": \"cylinder\", \"size_m\": [1.5, 0.5, 0.5], \"expected_count\": 2}],"
    " \"requirements\": {\"sensor\": \"sidescan\", \"range_m\": 50, \"altitude_m\": 5, \"pod\": 0.9,"
    "   \"overlap\": 0.1, \"document_contacts\": true, \"energy_reserve\": 0.2},"
    " \"fleet\": {\"vehicle\": \"remus100\", \"count\": 1, \"formation\": \"line-abreast\","
    "   \"cruise_speed_mps\": 1.5, \"endurance_wh\": 1000}}";

#define GEOM "areas.features[0].geometry"
#define COORDS GEOM ".coordinates"
#define HYDRO "areas.features[0].properties.hydrology"

/* ---- document editing -------------------------------------------------------------- */

static json_t *jv(const char *text)
{
    json_error_t je;
    json_t *v = json_loads(text, JSON_DECODE_ANY, &je);
    ck_assert_msg(v != NULL, "bad test JSON %s: %s", text, je.text);
    return v;
}

static json_t *base_doc(void)
{
    return jv(BASE);
}

/* The value at a dotted path like "areas.features[0].properties" (borrowed), or NULL. */
static json_t *at(json_t *root, const char *path)
{
    json_t *v = root;
    const char *s = path;
    while (v && *s) {
        if (*s == '.')
            s++;
        if (*s == '[') {
            char *end;
            long i = strtol(s + 1, &end, 10);
            v = json_array_get(v, (size_t)i);
            s = end + 1;
            continue;
        }
        size_t n = strcspn(s, ".[");
        char key[64];
        ck_assert(n < sizeof key);
        memcpy(key, s, n);
        key[n] = '\0';
        v = json_object_get(v, key);
        s += n;
    }
    return v;
}

/* Splits a path at its last member: the parent, and a key or an index (≥ 0). */
static json_t *parent_of(json_t *root, const char *path, char *key, size_t cap, long *idx)
{
    char buf[256];
    snprintf(buf, sizeof buf, "%s", path);
    char *dot = strrchr(buf, '.'), *br = strrchr(buf, '[');
    *idx = -1;
    key[0] = '\0';
    json_t *parent;
    if (br && (!dot || br > dot)) {
        *idx = strtol(br + 1, NULL, 10);
        *br = '\0';
        parent = at(root, buf);
    } else if (dot) {
        ck_assert(strlen(dot + 1) < cap);
        memcpy(key, dot + 1, strlen(dot + 1) + 1);
        *dot = '\0';
        parent = at(root, buf);
    } else {
        ck_assert(strlen(buf) < cap);
        memcpy(key, buf, strlen(buf) + 1);
        parent = root;
    }
    ck_assert_msg(parent != NULL, "no parent for %s", path);
    return parent;
}

/* Sets (or appends, at index == size) the value at path; takes the reference. */
static void set(json_t *root, const char *path, json_t *value)
{
    char key[64];
    long i;
    json_t *p = parent_of(root, path, key, sizeof key, &i);
    if (i >= 0 && (size_t)i == json_array_size(p))
        ck_assert_int_eq(json_array_append_new(p, value), 0);
    else if (i >= 0)
        ck_assert_int_eq(json_array_set_new(p, (size_t)i, value), 0);
    else
        ck_assert_int_eq(json_object_set_new(p, key, value), 0);
}

static void del(json_t *root, const char *path)
{
    char key[64];
    long i;
    json_t *p = parent_of(root, path, key, sizeof key, &i);
    if (i >= 0)
        ck_assert_int_eq(json_array_remove(p, (size_t)i), 0);
    else
        ck_assert_int_eq(json_object_del(p, key), 0);
}

/* A closed ring of n lon/lat points as a JSON array (the first repeated when close). */
static json_t *ring_of(const double (*ll)[2], int n, int close)
{
    json_t *r = json_array();
    for (int i = 0; i < n + (close ? 1 : 0); i++) {
        json_t *p = json_array();
        json_array_append_new(p, json_real(ll[i % n][0]));
        json_array_append_new(p, json_real(ll[i % n][1]));
        json_array_append_new(r, p);
    }
    return r;
}

/* Parses a text; the mission is malloc'd (it is about 1 MB) and returned. */
static msn_mission *parse_text(const char *text, size_t len, msn_errors *e, shl_code *rc)
{
    msn_mission *m = malloc(sizeof *m);
    ck_assert_ptr_nonnull(m);
    *rc = msn_parse(text, len, m, e);
    return m;
}

static msn_mission *parse_doc(json_t *d, msn_errors *e, shl_code *rc)
{
    char *text = json_dumps(d, JSON_COMPACT);
    ck_assert_ptr_nonnull(text);
    msn_mission *m = parse_text(text, strlen(text), e, rc);
    free(text);
    return m;
}

static void print_errors(const msn_errors *e)
{
    for (int i = 0; i < e->n; i++)
        fprintf(stderr, "    %s: %s\n", e->err[i].field, e->err[i].msg);
}

/* Index of the error on `field` whose message holds msg_part (any when NULL), or −1. */
static int find_error(const msn_errors *e, const char *field, const char *msg_part)
{
    for (int i = 0; i < e->n; i++)
        if (strcmp(e->err[i].field, field) == 0 && (!msg_part || strstr(e->err[i].msg, msg_part)))
            return i;
    return -1;
}

/* The document (consumed) must be rejected with exactly one problem, on `field`, whose
 * message holds msg_part: one fault, one complaint, no cascade. */
static void expect_one(json_t *d, const char *field, const char *msg_part)
{
    msn_errors e;
    shl_code rc;
    msn_mission *m = parse_doc(d, &e, &rc);
    json_decref(d);
    free(m);
    if (e.n != 1 || find_error(&e, field, msg_part) < 0)
        print_errors(&e);
    ck_assert_msg(rc == SHL_EINVAL, "accepted a document with a bad %s", field);
    ck_assert_msg(find_error(&e, field, msg_part) >= 0, "no error on \"%s\" with \"%s\" (first: %s: %s)", field,
                  msg_part ? msg_part : "", e.err[0].field, e.err[0].msg);
    ck_assert_msg(e.n == 1, "%d errors for one fault in %s", e.n, field);
    ck_assert_int_eq(e.err[0].code, SHL_EINVAL);
}

static msn_mission *load_example(const char *name)
{
    char path[256];
    snprintf(path, sizeof path, "examples/missions/%s.json", name);
    size_t len = 0;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    msn_errors e;
    shl_code rc;
    msn_mission *m = parse_text(text, len, &e, &rc);
    free(text);
    if (rc != SHL_OK)
        print_errors(&e);
    ck_assert_msg(rc == SHL_OK && e.n == 0, "%s: %d errors, first %s: %s", path, e.n, e.err[0].field, e.err[0].msg);
    return m;
}

static int n_vertices(const ply_polygon *p)
{
    return p->ring_start[p->n_rings];
}

/* ---- the shipped examples ------------------------------------------------------------ */

START_TEST(example_convex)
{
    msn_mission *m = load_example("convex");
    ck_assert_int_eq(m->n_areas, 1);
    ck_assert_int_eq(m->n_exclusions, 0);
    /* a 1000 m × 600 m rectangle with one 100 m × 100 m corner cut off */
    ck_assert_double_eq_tol(m->areas[0].area_m2, 595000.0, 5950.0);
    ck_assert_int_eq(m->areas[0].poly.n_rings, 1);
    ck_assert_int_eq(n_vertices(&m->areas[0].poly), 5);
    ck_assert_double_gt(ply_ring_area(&m->areas[0].poly, 0), 0); /* normalised: shell CCW */
    ck_assert_int_eq(m->req.sensor, MSN_SIDESCAN);
    ck_assert_double_eq(m->req.range_m, 50);
    ck_assert_double_eq(m->req.nadir_gap_m, 10); /* 2 × altitude */
    ck_assert_int_eq(m->fleet.count, 1);
    ck_assert_str_eq(m->fleet.vehicle, "remus100");
    free(m);
}
END_TEST

START_TEST(example_three_areas)
{
    msn_mission *m = load_example("three-areas");
    ck_assert_int_eq(m->n_areas, 3);
    ck_assert_int_eq(m->n_exclusions, 1);
    static const char *const names[] = {"penlee-south", "sound-approach", "south-ground"};
    static const double designed[] = {460000, 560000, 540000};
    for (int i = 0; i < 3; i++) {
        ck_assert_int_eq(msn_find_area(m, names[i]), i);
        ck_assert_double_eq_tol(m->areas[i].area_m2, designed[i], 0.01 * designed[i]);
    }
    ck_assert_double_eq_tol(ply_area(&m->exclusions[0]), 750000.0, 7500.0);
    ck_assert_int_eq(m->fleet.count, 2);
    ck_assert_int_eq(m->fleet.formation, MSN_LINE_ABREAST);
    ck_assert_int_eq(m->req.law, MSN_LAW_INVERSE_CUBE);
    ck_assert_int_eq(m->areas[0].hydrology.n_layers, 3);
    ck_assert_int_eq(m->areas[0].hydrology.n_ssp, 3);
    ck_assert_int_eq(m->objects[1].n_areas, 1);
    ck_assert_int_eq(m->objects[1].area[0], 1);
    ck_assert_int_eq(m->objects[0].n_areas, 0); /* every area */

    /* The exclusion lies between the launch point and "south-ground": no straight
     * transit reaches any of its vertices, while the other two areas are in plain view. */
    ply_pt L = {m->launch_x, m->launch_y};
    for (int a = 0; a < 3; a++) {
        const ply_polygon *p = &m->areas[a].poly;
        for (int i = 0; i < n_vertices(p); i++) {
            int clear = ply_segment_clear(&m->exclusions[0], L, p->pts[i]);
            ck_assert_msg(clear == (a != 2), "area %s vertex %d: transit %s", names[a], i,
                          clear ? "clear" : "blocked");
        }
    }
    free(m);
}
END_TEST

START_TEST(example_holes_20km2)
{
    msn_mission *m = load_example("holes-20km2");
    ck_assert_int_eq(m->n_areas, 1);
    const msn_area *a = &m->areas[0];
    ck_assert_double_eq_tol(a->area_m2, 20.0e6, 0.2e6);
    ck_assert_int_ge(a->poly.n_rings, 3); /* shell and at least 2 holes */
    ck_assert_int_ge(n_vertices(&a->poly), 200);
    ck_assert_double_gt(ply_ring_area(&a->poly, 0), 0);
    for (int r = 1; r < a->poly.n_rings; r++)
        ck_assert_double_lt(ply_ring_area(&a->poly, r), 0); /* holes clockwise */
    /* non-convex: many shell vertices are reflex (turn clockwise in a CCW ring) */
    int reflex = 0;
    const ply_pt *q = a->poly.pts;
    int n = ply_ring_size(&a->poly, 0);
    for (int i = 0; i < n; i++) {
        ply_pt p0 = q[(i + n - 1) % n], p1 = q[i], p2 = q[(i + 1) % n];
        reflex += (p1.x - p0.x) * (p2.y - p1.y) - (p1.y - p0.y) * (p2.x - p1.x) < 0;
    }
    ck_assert_int_gt(reflex, 10);
    ck_assert_int_eq(m->fleet.count, 6);
    ck_assert_int_eq(m->fleet.formation, MSN_PARTITION);
    free(m);
}
END_TEST

/* ---- a good document: conversion and defaults ------------------------------------------ */

START_TEST(base_document_and_defaults)
{
    json_t *d = base_doc();
    msn_errors e;
    shl_code rc;
    msn_mission *m = parse_doc(d, &e, &rc);
    json_decref(d);
    if (rc)
        print_errors(&e);
    ck_assert_int_eq(rc, SHL_OK);
    ck_assert_int_eq(e.n, 0);
    ck_assert_str_eq(m->name, "base");
    const msn_area *a = &m->areas[0];
    ck_assert_str_eq(a->name, "box");
    ck_assert_int_eq(a->priority, 1);
    /* 0.005° of longitude × 0.004° of latitude at 36.94° N */
    ck_assert_double_eq_tol(a->area_m2, 445.7 * 444.0, 0.01 * 445.7 * 444.0);
    /* NED: the square lies north-east of the origin, the launch due north */
    for (int i = 0; i < n_vertices(&a->poly); i++) {
        ck_assert_double_gt(a->poly.pts[i].x, 100);
        ck_assert_double_gt(a->poly.pts[i].y, 80);
    }
    ck_assert_double_eq_tol(m->launch_x, 555.0, 2.0);
    ck_assert_double_eq_tol(m->launch_y, 0.0, 0.5);
    /* hydrology: one layer at the surface, toward 90° = east in radians */
    ck_assert_int_eq(a->hydrology.n_layers, 1);
    ck_assert_double_eq(a->hydrology.current[0].depth_m, 0);
    ck_assert_double_eq(a->hydrology.current[0].speed_mps, 0.3);
    ck_assert_double_eq_tol(a->hydrology.current[0].toward_rad, M_PI / 2, 1e-12);
    ck_assert_double_eq(a->hydrology.sound_speed_mps, 1500);
    ck_assert_int_eq(a->hydrology.n_ssp, 0);
    ck_assert_int_eq(a->hydrology.sea_state, 0);
    ck_assert_int_eq(m->transit.n_layers, 0); /* no current given: still water */
    ck_assert_double_eq(m->transit.depth_m, 20);
    /* objects and requirements */
    ck_assert_double_eq(m->objects[0].detectability, 1);
    ck_assert_int_eq(m->objects[0].n_areas, 0);
    ck_assert_int_eq(m->req.law, MSN_LAW_EXPONENTIAL);
    ck_assert_double_eq(m->req.nadir_gap_m, 10);
    ck_assert_double_eq(m->req.margin_m, 0);
    ck_assert_double_eq(m->req.max_duration_h, 0);
    ck_assert_double_eq(m->req.camera_fov_deg[0], 60);
    ck_assert_double_eq(m->req.camera_fov_deg[1], 45);
    ck_assert_int_eq(m->req.document_contacts, 1);
    ck_assert_double_eq(m->fleet.hotel_w, 15);
    ck_assert_double_eq(m->fleet.payload_w, 20);
    ck_assert_int_eq(m->fleet.buoy, 1);
    ck_assert_double_eq(m->fleet.report_interval_s, 1800);
    ck_assert_int_eq(m->req.surfacing, 1);
    ck_assert_int_eq(msn_find_area(m, "box"), 0);
    ck_assert_int_eq(msn_find_area(m, "boxx"), -1);
    ck_assert_int_eq(msn_find_area(m, NULL), -1);
    free(m);
}
END_TEST

START_TEST(optional_fields_are_read)
{
    json_t *d = base_doc();
    set(d, "requirements.sensor", json_string("camera"));
    set(d, "requirements.camera_fov_deg", jv("[90, 60]"));
    set(d, "requirements.pod_law", json_string("definite-range"));
    set(d, "requirements.margin_m", json_real(4));
    set(d, HYDRO ".sound_speed_profile", jv("[{\"depth_m\": 0, \"speed_mps\": 1500}, {\"depth_m\": 10, \"speed_mps\": 1490}]"));
    del(d, HYDRO ".current");
    set(d, HYDRO ".current_profile", jv("[{\"depth_m\": 0, \"speed_mps\": 0.5, \"toward_deg\": -90},"
                                        " {\"depth_m\": 25, \"speed_mps\": 0.1, \"toward_deg\": 180}]"));
    set(d, "areas.features[0].properties.priority", json_integer(7));
    set(d, "objects[0].detectability", json_real(0.5));
    set(d, "objects[0].areas", jv("[\"box\"]"));
    set(d, "objects[0].truth", jv("[[-122.006, 36.943], [-122.005, 36.942, 0]]"));
    set(d, "fleet.hotel_w", json_real(8));
    set(d, "fleet.buoy", json_false());
    set(d, "fleet.report_interval_s", json_real(900));
    set(d, "requirements.surfacing", json_false());
    msn_errors e;
    shl_code rc;
    msn_mission *m = parse_doc(d, &e, &rc);
    json_decref(d);
    if (rc)
        print_errors(&e);
    ck_assert_int_eq(rc, SHL_OK);
    ck_assert_int_eq(m->req.sensor, MSN_CAMERA);
    ck_assert_double_eq(m->req.nadir_gap_m, 0); /* only side-scan has one */
    ck_assert_double_eq(m->req.camera_fov_deg[0], 90);
    ck_assert_int_eq(m->req.law, MSN_LAW_DEFINITE);
    ck_assert_double_eq(m->req.margin_m, 4);
    const msn_hydrology *h = &m->areas[0].hydrology;
    ck_assert_int_eq(h->n_ssp, 2);
    /* mean over the 30 m column: 10 m sloping 1500 → 1490, then 20 m at 1490 */
    ck_assert_double_eq_tol(h->sound_speed_mps, (10 * 1495.0 + 20 * 1490.0) / 30, 1e-9);
    ck_assert_int_eq(h->n_layers, 2);
    ck_assert_double_eq_tol(h->current[0].toward_rad, 1.5 * M_PI, 1e-12); /* −90° wrapped */
    ck_assert_double_eq(h->current[1].depth_m, 25);
    ck_assert_int_eq(m->areas[0].priority, 7);
    ck_assert_double_eq(m->objects[0].detectability, 0.5);
    ck_assert_int_eq(m->objects[0].n_areas, 1);
    /* ground truth for the simulation, in the mission's NED frame */
    ck_assert_int_eq(m->objects[0].n_truth, 2);
    ck_assert(ply_contains(&m->areas[0].poly, m->objects[0].truth_x[1], m->objects[0].truth_y[1]));
    ck_assert_double_eq_tol(m->objects[0].truth_x[0], (36.943 - 36.94) * 110950, 50);
    ck_assert_double_eq(m->fleet.hotel_w, 8);
    ck_assert_int_eq(m->fleet.buoy, 0);
    ck_assert_double_eq(m->fleet.report_interval_s, 900);
    ck_assert_int_eq(m->req.surfacing, 0);
    free(m);
}
END_TEST

/* ---- bad documents, one fault each ---------------------------------------------------- */

START_TEST(bad_geometry_names_the_ring_and_vertex)
{
    json_t *d;
    /* a hexagon with vertices 3 and 4 swapped: edges 2 (v2→v3) and 4 (v4→v5) cross */
    double hex[6][2];
    for (int k = 0; k < 6; k++) {
        hex[k][0] = -122.006 + 0.0025 * cos(k * M_PI / 3);
        hex[k][1] = 36.943 + 0.002 * sin(k * M_PI / 3);
    }
    double t = hex[3][0], u = hex[3][1];
    hex[3][0] = hex[4][0], hex[3][1] = hex[4][1];
    hex[4][0] = t, hex[4][1] = u;
    d = base_doc();
    json_t *rings = json_array();
    json_array_append_new(rings, ring_of((const double (*)[2])hex, 6, 1));
    set(d, COORDS, rings);
    {
        msn_errors e;
        shl_code rc;
        free(parse_doc(d, &e, &rc));
        json_decref(d);
        ck_assert_int_eq(rc, SHL_EINVAL);
        ck_assert_int_eq(e.n, 1);
        ck_assert_str_eq(e.err[0].field, GEOM);
        const char *s = strstr(e.err[0].msg, "ring 0 self-intersects at vertex ");
        ck_assert_msg(s != NULL, "message: %s", e.err[0].msg);
        int v = atoi(s + strlen("ring 0 self-intersects at vertex "));
        ck_assert_msg(v >= 2 && v <= 5, "vertex %d is not on a crossing edge", v);
    }

    /* not closed: the last position dropped */
    d = base_doc();
    del(d, COORDS "[0][4]");
    expect_one(d, GEOM, "ring 0 is not closed");

    /* closed but with 2 distinct vertices */
    d = base_doc();
    set(d, COORDS, jv("[[[-122.009, 36.941], [-122.004, 36.941], [-122.004, 36.941], [-122.009, 36.941]]]"));
    expect_one(d, GEOM, "distinct");

    /* fewer than 4 positions */
    d = base_doc();
    set(d, COORDS, jv("[[[-122.009, 36.941], [-122.004, 36.941], [-122.009, 36.941]]]"));
    expect_one(d, GEOM, "at least 4");

    /* a hole outside its shell */
    d = base_doc();
    set(d, COORDS "[1]", jv("[[-122.002, 36.941], [-122.001, 36.941], [-122.001, 36.942], [-122.002, 36.942],"
                            " [-122.002, 36.941]]"));
    expect_one(d, GEOM, "outside its shell");

    /* a hole inside is fine, and is subtracted */
    d = base_doc();
    set(d, COORDS "[1]", jv("[[-122.007, 36.942], [-122.006, 36.942], [-122.006, 36.943], [-122.007, 36.943],"
                            " [-122.007, 36.942]]"));
    {
        msn_errors e;
        shl_code rc;
        msn_mission *m = parse_doc(d, &e, &rc);
        json_decref(d);
        ck_assert_int_eq(rc, SHL_OK);
        ck_assert_int_eq(m->areas[0].poly.n_rings, 2);
        ck_assert_double_eq_tol(m->areas[0].area_m2, 445.7 * 444.0 - 89.1 * 111.0, 0.01 * 445.7 * 444.0);
        free(m);
    }

    d = base_doc();
    set(d, COORDS "[0][1]", jv("[200, 36.941]"));
    expect_one(d, GEOM, "longitude 200");

    d = base_doc();
    set(d, COORDS "[0][2][1]", json_real(91));
    expect_one(d, GEOM, "ring 0 position 2: latitude 91");

    d = base_doc();
    set(d, COORDS "[0][2]", jv("[-122.004]"));
    expect_one(d, GEOM, "ring 0 position 2");

    d = base_doc();
    set(d, GEOM ".type", json_string("MultiPolygon"));
    expect_one(d, GEOM, "MultiPolygon");

    d = base_doc();
    set(d, GEOM, jv("{\"type\": \"Point\", \"coordinates\": [-122.0, 36.9]}"));
    expect_one(d, GEOM, "\"Polygon\"");

    d = base_doc();
    del(d, GEOM);
    expect_one(d, GEOM, "missing");
}
END_TEST

START_TEST(limits_on_size_and_distance)
{
    json_t *d;
    /* ~40 km × 36 km: 1600 km² > MSN_MAX_AREA_M2 */
    d = base_doc();
    set(d, COORDS, jv("[[[-122.2, 36.8], [-121.75, 36.8], [-121.75, 37.12], [-122.2, 37.12], [-122.2, 36.8]]]"));
    expect_one(d, GEOM, "km²");

    /* 1030 vertices on a circle > PLY_MAX_POINTS */
    enum { N = PLY_MAX_POINTS + 6 };
    static double circle[N][2];
    for (int k = 0; k < N; k++) {
        circle[k][0] = -122.006 + 0.003 * cos(2 * M_PI * k / N);
        circle[k][1] = 36.943 + 0.002 * sin(2 * M_PI * k / N);
    }
    d = base_doc();
    json_t *rings = json_array();
    json_array_append_new(rings, ring_of((const double (*)[2])circle, N, 1));
    set(d, COORDS, rings);
    expect_one(d, GEOM, "vertices");

    /* more rings than PLY_MAX_RINGS */
    d = base_doc();
    for (int r = 1; r <= PLY_MAX_RINGS; r++)
        json_array_append_new(at(d, COORDS), jv("[[-122.007, 36.942], [-122.006, 36.942], [-122.006, 36.943], [-122.007, 36.942]]"));
    expect_one(d, GEOM, "rings");

    /* far from the origin: ~270 km east */
    d = base_doc();
    set(d, COORDS, jv("[[[-119.0, 36.9], [-118.99, 36.9], [-118.99, 36.91], [-119.0, 36.91], [-119.0, 36.9]]]"));
    expect_one(d, GEOM, "km from the mission origin");

    d = base_doc();
    set(d, "launch.lon", json_real(-119.0));
    expect_one(d, "launch", "km from the mission origin");

    /* more areas than MSN_MAX_AREAS (with distinct names: one fault only) */
    d = base_doc();
    json_t *fs = at(d, "areas.features");
    for (int i = 1; i <= MSN_MAX_AREAS; i++)
        json_array_append_new(fs, json_deep_copy(json_array_get(fs, 0)));
    for (int i = 0; i < (int)json_array_size(fs); i++) {
        char name[32];
        snprintf(name, sizeof name, "a%d", i);
        json_object_set_new(json_object_get(json_array_get(fs, (size_t)i), "properties"), "name", json_string(name));
    }
    expect_one(d, "areas.features", "at most 32");

    /* more objects than MSN_MAX_OBJECTS */
    d = base_doc();
    for (int i = 1; i <= MSN_MAX_OBJECTS; i++)
        json_array_append_new(at(d, "objects"), json_deep_copy(at(d, "objects[0]")));
    expect_one(d, "objects", "elements");

    /* a document larger than MSN_MAX_BYTES is refused before parsing */
    size_t big = (size_t)MSN_MAX_BYTES + 1;
    char *text = malloc(big);
    ck_assert_ptr_nonnull(text);
    memset(text, ' ', big);
    text[0] = '{';
    text[big - 1] = '}';
    msn_errors e;
    shl_code rc;
    free(parse_text(text, big, &e, &rc));
    free(text);
    ck_assert_int_eq(rc, SHL_EINVAL);
    ck_assert_int_eq(e.n, 1);
    ck_assert_ptr_nonnull(strstr(e.err[0].msg, "bytes"));
}
END_TEST

START_TEST(bad_values_name_the_field)
{
    json_t *d;
    d = base_doc();
    set(d, "requirements.pod", json_real(1.2));
    expect_one(d, "requirements.pod", "must be in (0, 1), got 1.2");
    d = base_doc();
    set(d, "requirements.pod", json_integer(0));
    expect_one(d, "requirements.pod", "got 0");
    d = base_doc();
    set(d, "requirements.overlap", json_integer(1));
    expect_one(d, "requirements.overlap", "[0, 1)");
    d = base_doc();
    set(d, "requirements.energy_reserve", json_real(-0.1));
    expect_one(d, "requirements.energy_reserve", NULL);
    d = base_doc();
    set(d, "requirements.sensor", json_string("lidar"));
    expect_one(d, "requirements.sensor", "\"sidescan\"");
    d = base_doc();
    set(d, "requirements.pod_law", json_string("linear"));
    expect_one(d, "requirements.pod_law", NULL);
    d = base_doc();
    set(d, "requirements.document_contacts", json_integer(1));
    expect_one(d, "requirements.document_contacts", "true or false");
    d = base_doc();
    set(d, "requirements.surfacing", json_string("no"));
    expect_one(d, "requirements.surfacing", "true or false");
    d = base_doc();
    set(d, "fleet.buoy", json_integer(0));
    expect_one(d, "fleet.buoy", "true or false");
    d = base_doc();
    set(d, "fleet.report_interval_s", json_real(30));
    expect_one(d, "fleet.report_interval_s", NULL);
    d = base_doc();
    set(d, "requirements.nadir_gap_m", json_integer(100));
    expect_one(d, "requirements.nadir_gap_m", NULL);
    d = base_doc();
    set(d, "requirements.camera_fov_deg", jv("[60]"));
    expect_one(d, "requirements.camera_fov_deg", "2 elements");
    d = base_doc();
    set(d, "objects[0].truth", jv("[[-122.006, 36.943], [-122.02, 36.943]]"));
    expect_one(d, "objects[0].truth[1]", "not inside any area");
    d = base_doc();
    set(d, "objects[0].truth", jv("[[-122.006]]"));
    expect_one(d, "objects[0].truth[0]", "[lon, lat]");

    d = base_doc();
    set(d, HYDRO ".depth_m", json_real(-3));
    expect_one(d, HYDRO ".depth_m", "got -3");
    d = base_doc();
    set(d, "transit_hydrology.depth_m", json_string("deep"));
    expect_one(d, "transit_hydrology.depth_m", "must be a number");
    d = base_doc();
    set(d, HYDRO ".depth_m", json_real(5)); /* altitude_m is 5: on the floor */
    expect_one(d, HYDRO ".depth_m", "altitude");
    d = base_doc();
    set(d, HYDRO ".current.speed_mps", json_real(-0.2));
    expect_one(d, HYDRO ".current.speed_mps", NULL);
    d = base_doc();
    set(d, HYDRO ".current_profile", jv("[{\"depth_m\": 0, \"speed_mps\": 0.2, \"toward_deg\": 0}]"));
    expect_one(d, HYDRO ".current_profile", "not both");
    d = base_doc();
    del(d, HYDRO ".current");
    set(d, HYDRO ".current_profile", jv("[{\"depth_m\": 10, \"speed_mps\": 0.2, \"toward_deg\": 0},"
                                        " {\"depth_m\": 5, \"speed_mps\": 0.2, \"toward_deg\": 0}]"));
    expect_one(d, HYDRO ".current_profile[1].depth_m", "increase");
    d = base_doc();
    set(d, HYDRO ".sound_speed_profile", jv("[{\"depth_m\": 40, \"speed_mps\": 1490}]"));
    expect_one(d, HYDRO ".sound_speed_profile[0].depth_m", "sea floor");
    d = base_doc();
    set(d, HYDRO ".sea_state", json_real(2.5));
    expect_one(d, HYDRO ".sea_state", "integer");
    d = base_doc();
    set(d, "areas.features[0].properties.priority", json_integer(0));
    expect_one(d, "areas.features[0].properties.priority", "1..100");

    d = base_doc();
    set(d, "fleet.formation", json_string("vee"));
    expect_one(d, "fleet.formation", "\"partition\", got \"vee\"");
    d = base_doc();
    set(d, "fleet.count", json_integer(17));
    expect_one(d, "fleet.count", "1..16");
    d = base_doc();
    set(d, "fleet.count", json_integer(0));
    expect_one(d, "fleet.count", "1..16");
    d = base_doc();
    set(d, "fleet.cruise_speed_mps", json_integer(0));
    expect_one(d, "fleet.cruise_speed_mps", NULL);
    d = base_doc();
    set(d, "fleet.cruise_speed_mps", json_integer(11));
    expect_one(d, "fleet.cruise_speed_mps", NULL);
    d = base_doc();
    set(d, "fleet.endurance_wh", json_integer(0));
    expect_one(d, "fleet.endurance_wh", NULL);
    d = base_doc();
    set(d, "fleet.vehicle", json_string("../etc/passwd"));
    expect_one(d, "fleet.vehicle", "file name");

    d = base_doc();
    set(d, "origin.lat", json_real(95));
    expect_one(d, "origin.lat", NULL);
    d = base_doc();
    set(d, "objects[0].size_m", jv("[1, 0, 1]"));
    expect_one(d, "objects[0].size_m[1]", NULL);
    d = base_doc();
    set(d, "objects[0].detectability", json_real(2.5));
    expect_one(d, "objects[0].detectability", "(0, 2]");
}
END_TEST

START_TEST(bad_structure_names_the_field)
{
    json_t *d;
    d = base_doc();
    set(d, "colour", json_string("blue"));
    expect_one(d, "colour", "unknown field \"colour\"");
    d = base_doc();
    set(d, "requirements.speed", json_integer(2));
    expect_one(d, "requirements.speed", "unknown field");
    d = base_doc();
    set(d, "areas.features[0].properties.hydrologie", jv("{}"));
    expect_one(d, "areas.features[0].properties.hydrologie", "unknown field");

    d = base_doc();
    set(d, "objects[0].areas", jv("[\"box\", \"nowhere\"]"));
    expect_one(d, "objects[0].areas[1]", "unknown area \"nowhere\"");

    d = base_doc();
    json_array_append_new(at(d, "areas.features"), json_deep_copy(at(d, "areas.features[0]")));
    expect_one(d, "areas.features[1].properties.name", "duplicate area name \"box\"");

    d = base_doc();
    del(d, "fleet.vehicle");
    expect_one(d, "fleet.vehicle", "missing");
    d = base_doc();
    del(d, "requirements");
    expect_one(d, "requirements", "missing");
    d = base_doc();
    del(d, "areas.features[0].properties.name");
    expect_one(d, "areas.features[0].properties.name", "missing");
    d = base_doc();
    set(d, "areas", jv("[]"));
    expect_one(d, "areas", "must be an object");
    d = base_doc();
    set(d, "areas.features", jv("[]"));
    expect_one(d, "areas.features", "at least one");
    d = base_doc();
    set(d, "areas.type", json_string("Feature"));
    expect_one(d, "areas.type", "FeatureCollection");

    /* an exclusion zone is checked like an area */
    d = base_doc();
    set(d, "exclusions", jv("{\"type\": \"FeatureCollection\", \"features\": [{\"type\": \"Feature\","
                            " \"properties\": null, \"geometry\": {\"type\": \"Polygon\", \"coordinates\":"
                            " [[[-122.0, 36.95], [-121.99, 36.95], [-122.0, 36.96], [-121.99, 36.96],"
                            " [-122.0, 36.95]]]}}]}"));
    expect_one(d, "exclusions.features[0].geometry", "self-intersects");
}
END_TEST

START_TEST(bad_json_and_numbers)
{
    msn_errors e;
    shl_code rc;
    const char *syntax = "{\n  \"name\": \"x\",\n  \"origin\": ,\n}";
    free(parse_text(syntax, strlen(syntax), &e, &rc));
    ck_assert_int_eq(rc, SHL_EINVAL);
    ck_assert_int_eq(e.n, 1);
    ck_assert_str_eq(e.err[0].field, "");
    ck_assert_msg(strstr(e.err[0].msg, "line 3") != NULL, "message: %s", e.err[0].msg);

    free(parse_text("[1, 2]", 6, &e, &rc));
    ck_assert_int_eq(rc, SHL_EINVAL);
    ck_assert_ptr_nonnull(strstr(e.err[0].msg, "JSON object"));

    free(parse_text("{\"name\": NaN}", 13, &e, &rc));
    ck_assert_int_eq(rc, SHL_EINVAL);

    /* 1e400 overflows a double: jansson refuses it or it becomes inf — never accepted */
    static const char *const huge[] = {"\"pod\": 1e400", "\"range_m\": -1e400", "\"altitude_m\": 1e400"};
    static const char *const orig[] = {"\"pod\": 0.9", "\"range_m\": 50", "\"altitude_m\": 5"};
    for (int k = 0; k < 3; k++) {
        const char *at_ = strstr(BASE, orig[k]);
        ck_assert_ptr_nonnull(at_);
        char text[sizeof BASE + 32];
        snprintf(text, sizeof text, "%.*s%s%s", (int)(at_ - BASE), BASE, huge[k], at_ + strlen(orig[k]));
        free(parse_text(text, strlen(text), &e, &rc));
        ck_assert_msg(rc == SHL_EINVAL && e.n >= 1, "accepted %s", huge[k]);
    }

    /* duplicate keys are refused by the parser */
    const char *dup = "{\"name\": \"a\", \"name\": \"b\"}";
    free(parse_text(dup, strlen(dup), &e, &rc));
    ck_assert_int_eq(rc, SHL_EINVAL);
    ck_assert_ptr_nonnull(strstr(e.err[0].msg, "duplicate"));

    /* the base text itself is good */
    msn_mission *m = parse_text(BASE, strlen(BASE), &e, &rc);
    ck_assert_int_eq(rc, SHL_OK);
    free(m);
}
END_TEST

/* ---- every problem, not just the first ------------------------------------------------- */

START_TEST(all_problems_are_reported)
{
    json_t *d = base_doc();
    set(d, "requirements.pod", json_real(1.2));
    set(d, "fleet.formation", json_string("vee"));
    set(d, HYDRO ".depth_m", json_real(-3));
    set(d, "colour", json_string("blue"));
    set(d, COORDS "[0][1]", jv("[200, 36.941]"));
    del(d, "fleet.endurance_wh");
    msn_errors e;
    shl_code rc;
    msn_mission *m = parse_doc(d, &e, &rc);
    json_decref(d);
    ck_assert_int_eq(rc, SHL_EINVAL);
    if (e.n != 6)
        print_errors(&e);
    ck_assert_int_ge(e.n, 3);
    ck_assert_int_eq(e.n, 6);
    ck_assert_int_eq(e.truncated, 0);
    ck_assert_int_ge(find_error(&e, "requirements.pod", "1.2"), 0);
    ck_assert_int_ge(find_error(&e, "fleet.formation", "vee"), 0);
    ck_assert_int_ge(find_error(&e, HYDRO ".depth_m", NULL), 0);
    ck_assert_int_ge(find_error(&e, "colour", NULL), 0);
    ck_assert_int_ge(find_error(&e, GEOM, "longitude 200"), 0);
    ck_assert_int_ge(find_error(&e, "fleet.endurance_wh", "missing"), 0);
    /* nothing half-filled is left behind */
    ck_assert_int_eq(m->n_areas, 0);
    free(m);

    /* more problems than fit: the list is full and says so */
    d = base_doc();
    for (int i = 0; i < MSN_MAX_ERRORS + 8; i++) {
        char k[32];
        snprintf(k, sizeof k, "extra%d", i);
        set(d, k, json_integer(i));
    }
    m = parse_doc(d, &e, &rc);
    json_decref(d);
    free(m);
    ck_assert_int_eq(rc, SHL_EINVAL);
    ck_assert_int_eq(e.n, MSN_MAX_ERRORS);
    ck_assert_int_gt(e.truncated, 0);

    /* errs may be NULL */
    m = malloc(sizeof *m);
    ck_assert_int_eq(msn_parse("{", 1, m, NULL), SHL_EINVAL);
    free(m);
}
END_TEST

Suite *suite_mission(void);
Suite *suite_mission(void)
{
    Suite *s = suite_create("mission");
    TCase *tc = tcase_create("examples");
    tcase_add_test(tc, example_convex);
    tcase_add_test(tc, example_three_areas);
    tcase_add_test(tc, example_holes_20km2);
    suite_add_tcase(s, tc);
    tc = tcase_create("parse");
    tcase_set_timeout(tc, 20);
    tcase_add_test(tc, base_document_and_defaults);
    tcase_add_test(tc, optional_fields_are_read);
    tcase_add_test(tc, bad_geometry_names_the_ring_and_vertex);
    tcase_add_test(tc, limits_on_size_and_distance);
    tcase_add_test(tc, bad_values_name_the_field);
    tcase_add_test(tc, bad_structure_names_the_field);
    tcase_add_test(tc, bad_json_and_numbers);
    tcase_add_test(tc, all_problems_are_reported);
    suite_add_tcase(s, tc);
    return s;
}
