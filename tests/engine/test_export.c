/* SPDX-License-Identifier: MIT
 * test_export.c — the exports in-process: every vehicle's .plan of the examples through
 * the QGroundControl rules (tests/qgc_check.c), depth changes kept, turns cut to within
 * EXP_QGC_TOL_M of the planned path, the fences; the turn simplification and the stored
 * zip (read back by unzip); GeoJSON properties on every feature and the antimeridian
 * cut; the KML's folders and names. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../../engine/export.h"
#include "../../engine/import.h"
#include "../../engine/runexp.h"
#include "../qgc_check.h"
#include "../test_util.h"

typedef struct planned {
    msn_mission *m;
    pln_plan *p;
} planned;

static planned plan_of(const char *path)
{
    size_t len;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    planned r = {malloc(sizeof(msn_mission)), malloc(sizeof(pln_plan))};
    msn_errors errs;
    ck_assert_msg(msn_parse(text, len, r.m, &errs) == SHL_OK, "%s: %s: %s", path, errs.err[0].field, errs.err[0].msg);
    free(text);
    veh_model *vm = tu_load_model(r.m->fleet.vehicle);
    shl_err e;
    ck_assert_msg(pln_plan_mission(r.m, vm, r.p, &e) == SHL_OK, "%s: %s: %s", path, e.field, e.msg);
    free(vm);
    return r;
}

static void done(planned *r)
{
    free(r->m);
    free(r->p);
}

/* Distance of (x, y, z) from segment a–b, 3-D. */
static double dist_seg(double x, double y, double z, const double a[3], const double b[3])
{
    double d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {x - a[0], y - a[1], z - a[2]};
    double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    double t = dd > 0 ? (w[0] * d[0] + w[1] * d[1] + w[2] * d[2]) / dd : 0;
    t = fmax(0, fmin(1, t));
    return hypot(hypot(w[0] - t * d[0], w[1] - t * d[1]), w[2] - t * d[2]);
}

/* Every vehicle's .plan of the example: QGC's rules, the depth changes the plan has,
 * the exclusions as fences, and every planned turn point within the tolerance of the
 * waypoints' path (read back from the file's lat/lon). */
static void check_example_plans(const char *path)
{
    planned r = plan_of(path);
    for (int k = 0; k < r.p->n_vehicles; k++) {
        const pln_vehicle *v = &r.p->vehicles[k];
        json_t *j = exp_plan_qgc(r.m, r.p, k, NULL);
        char why[200];
        qgc_counts c;
        ck_assert_msg(qgc_check(j, &c, why, sizeof why) == 0, "%s vehicle %d: %s", path, k + 1, why);
        /* the plan's own: points, and points at the last one's x, y at another depth */
        int raw = 0, dz = 0;
        double lx = NAN, ly = NAN, lz = NAN;
        for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++)
            for (int q = 0; q < r.p->legs[i].n; q++) {
                int at = r.p->legs[i].first + q;
                raw++;
                if (fabs(r.p->px[at] - lx) < 0.01 && fabs(r.p->py[at] - ly) < 0.01 && fabs(r.p->pz[at] - lz) > 0.01)
                    dz++;
                lx = r.p->px[at];
                ly = r.p->py[at];
                lz = r.p->pz[at];
            }
        fprintf(stderr, "%s vehicle %d: %d path points, %d .plan items, %d depth changes, %d keep-out fences\n", path,
                k + 1, raw, c.items, c.depth_changes, c.fences_excl);
        ck_assert_int_eq(c.depth_changes, dz);
        int n_holes = 0; /* every keep-out is an exclusion fence: the exclusions and the holes */
        for (int a = 0; a < r.m->n_areas; a++)
            n_holes += r.m->areas[a].poly.n_rings - 1;
        ck_assert_int_eq(c.fences_excl, r.m->n_exclusions + n_holes);
        ck_assert_int_eq(c.fences_incl, 0);
        ck_assert(c.max_alt <= 0 && c.min_alt < 0); /* below the surface, negative */
        /* the waypoints' path, back in the mission frame */
        json_t *items = json_object_get(json_object_get(j, "mission"), "items");
        int n = (int)json_array_size(items);
        double(*w)[3] = malloc(sizeof *w * (size_t)n);
        for (int i = 0; i < n; i++) {
            json_t *prm = json_object_get(json_array_get(items, i), "params");
            exp_ned(r.m, json_number_value(json_array_get(prm, 5)), json_number_value(json_array_get(prm, 4)), &w[i][0],
                    &w[i][1]);
            w[i][2] = -json_number_value(json_array_get(prm, 6));
        }
        double worst = 0;
        int from = 0; /* the path is monotone: search near where the last point was found */
        for (int i = v->first_leg; i < v->first_leg + v->n_legs; i++) {
            const pln_leg *l = &r.p->legs[i];
            for (int q = 0; l->kind == PLN_TURN && q < l->n; q++) {
                int at = l->first + q;
                double best = INFINITY;
                int bi = from;
                for (int s = from; s + 1 < n && s < from + 64; s++) {
                    double d = dist_seg(r.p->px[at], r.p->py[at], r.p->pz[at], w[s], w[s + 1]);
                    if (d < best) {
                        best = d;
                        bi = s;
                    }
                }
                /* a path that passes near itself can lead the search astray: then
                 * the whole path is searched and the search goes on from there */
                for (int s2 = 0; best > EXP_QGC_TOL_M && s2 + 1 < n; s2++) {
                    double d = dist_seg(r.p->px[at], r.p->py[at], r.p->pz[at], w[s2], w[s2 + 1]);
                    if (d < best) {
                        best = d;
                        bi = s2;
                    }
                }
                from = bi;
                worst = fmax(worst, best);
            }
        }
        fprintf(stderr, "%s vehicle %d: turn points at most %.3f m from the waypoints' path\n", path, k + 1, worst);
        ck_assert_msg(worst <= EXP_QGC_TOL_M, "%.3f m", worst);
        ck_assert(c.items < raw / 2);
        free(w);
        ck_assert_int_eq((int)json_integer_value(json_object_get(json_object_get(j, "mission"), "firmwareType")), 3);
        ck_assert_int_eq((int)json_integer_value(json_object_get(json_object_get(j, "mission"), "vehicleType")), 12);
        ck_assert(fabs(json_number_value(json_object_get(json_object_get(j, "mission"), "cruiseSpeed")) -
                       r.m->fleet.cruise_speed_mps) < 1e-9);
        json_decref(j);
        exp_qgc_opts o = {.generic = 1, .area_fence = 1};
        j = exp_plan_qgc(r.m, r.p, k, &o);
        ck_assert_msg(qgc_check(j, &c, why, sizeof why) == 0, "%s", why);
        ck_assert_int_eq((int)json_integer_value(json_object_get(json_object_get(j, "mission"), "firmwareType")), 0);
        ck_assert_int_eq(c.fences_incl, r.m->n_areas);
        int holes = 0;
        for (int a = 0; a < r.m->n_areas; a++)
            holes += r.m->areas[a].poly.n_rings - 1;
        ck_assert_int_eq(c.fences_excl, r.m->n_exclusions + holes);
        json_decref(j);
    }
    ck_assert_ptr_null(exp_plan_qgc(r.m, r.p, r.p->n_vehicles, NULL));
    done(&r);
}

START_TEST(qgc_plans_follow_the_rules)
{
    check_example_plans("examples/missions/three-areas.json");
    check_example_plans("examples/missions/convex.json");
    check_example_plans("examples/missions/holes-20km2.json");
}
END_TEST

START_TEST(simplify_keeps_the_fewest_within_tolerance)
{
    enum { N = 181 };
    double x[N], y[N], z[N];
    int idx[N];
    /* a straight line: its ends */
    for (int i = 0; i < N; i++) {
        x[i] = i;
        y[i] = 2.0 * i;
        z[i] = 10;
    }
    ck_assert_int_eq(exp_simplify(x, y, z, 0, N - 1, 1.0, idx), 2);
    ck_assert_int_eq(idx[0], 0);
    ck_assert_int_eq(idx[1], N - 1);
    /* a half circle of radius 20 m sampled every degree: chords of sagitta ≤ 1 m span at
     * most 2 acos(1 − 1/20) = 36.4°, so 5 chords (6 points) are the least for 180° */
    for (int i = 0; i < N; i++) {
        x[i] = 20 * cos(i * M_PI / 180);
        y[i] = 20 * sin(i * M_PI / 180);
    }
    int n = exp_simplify(x, y, z, 0, N - 1, 1.0, idx);
    ck_assert_int_eq(n, 6);
    ck_assert_int_eq(idx[0], 0);
    ck_assert_int_eq(idx[n - 1], N - 1);
    for (int s = 0; s + 1 < n; s++)
        for (int i = idx[s]; i <= idx[s + 1]; i++) {
            double a[3] = {x[idx[s]], y[idx[s]], z[0]}, b[3] = {x[idx[s + 1]], y[idx[s + 1]], z[0]};
            ck_assert(dist_seg(x[i], y[i], z[i], a, b) <= 1.0);
        }
    /* a change of depth is a deviation too: the point where it happens stays */
    for (int i = 0; i < 10; i++) {
        x[i] = i;
        y[i] = 0;
        z[i] = i < 5 ? 10 : 30;
    }
    ck_assert_int_eq(exp_simplify(x, y, z, 0, 9, 1.0, idx), 4);
}
END_TEST

START_TEST(zip_is_read_by_unzip)
{
    ck_assert_uint_eq(exp_crc32("123456789", 9), 0xCBF43926u); /* the check value of CRC-32/ISO-HDLC */
    ck_assert_uint_eq(exp_crc32("", 0), 0);
    const char *names[] = {"a.plan", "vehicle-2.plan", "empty.txt"};
    const char *data[] = {"{\"fileType\":\"Plan\"}\n", "second file\n", ""};
    size_t len[] = {strlen(data[0]), strlen(data[1]), 0}, zlen = 0;
    unsigned char *z = exp_zip(3, names, data, len, &zlen);
    ck_assert_ptr_nonnull(z);
    char dir[] = "/tmp/shoal-zip-XXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    char path[128], cmd[512];
    snprintf(path, sizeof path, "%s/t.zip", dir);
    FILE *f = fopen(path, "wb");
    ck_assert(f && fwrite(z, 1, zlen, f) == zlen);
    fclose(f);
    free(z);
    snprintf(cmd, sizeof cmd, "unzip -tq %s >/dev/null 2>&1", path);
    ck_assert_msg(system(cmd) == 0, "unzip -t failed on %s", path);
    snprintf(cmd, sizeof cmd, "cd %s && unzip -q t.zip && cmp -s vehicle-2.plan - <<'E'\nsecond file\nE", dir);
    ck_assert_msg(system(cmd) == 0, "unzip did not give the file back");
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

/* Every feature has kind, vehicle, area and name; exclusions their name and reason;
 * vehicles 1..N; z is elevation (negative below the surface). */
START_TEST(geojson_properties_on_every_feature)
{
    planned r = plan_of("examples/missions/three-areas.json");
    json_t *fc = exp_plan_geojson(r.m, r.p, EXP_LAYER_ALL);
    json_t *fs = json_object_get(fc, "features");
    ck_assert_int_eq((int)json_array_size(fs), r.m->n_areas + r.m->n_exclusions + r.p->n_legs);
    int vmin = 99, vmax = 0, excl = 0;
    for (size_t i = 0; i < json_array_size(fs); i++) {
        json_t *pr = json_object_get(json_array_get(fs, i), "properties");
        const char *keys[] = {"kind", "vehicle", "area", "name"};
        for (int k = 0; k < 4; k++)
            ck_assert_msg(json_object_get(pr, keys[k]), "feature %zu lacks %s", i, keys[k]);
        ck_assert(json_is_string(json_object_get(pr, "name")));
        const char *kind = json_string_value(json_object_get(pr, "kind"));
        if (!strcmp(kind, "exclusion")) {
            excl++;
            ck_assert_ptr_nonnull(json_object_get(pr, "reason"));
        } else if (strcmp(kind, "area")) {
            int v = (int)json_integer_value(json_object_get(pr, "vehicle"));
            vmin = v < vmin ? v : vmin;
            vmax = v > vmax ? v : vmax;
            json_t *c0 = json_array_get(json_object_get(json_object_get(json_array_get(fs, i), "geometry"), "coordinates"), 0);
            ck_assert(json_number_value(json_array_get(c0, 2)) < 0);
        }
    }
    ck_assert_int_eq(excl, r.m->n_exclusions);
    ck_assert_int_eq(vmin, 1);
    ck_assert_int_eq(vmax, r.p->n_vehicles);
    json_decref(fc);
    /* one geometry type per layer */
    const char *want[] = {NULL, "Polygon", "MultiLineString"};
    for (int layer = EXP_LAYER_POLYGONS; layer <= EXP_LAYER_LINES; layer++) {
        fc = exp_plan_geojson(r.m, r.p, (exp_layer)layer);
        fs = json_object_get(fc, "features");
        ck_assert(json_array_size(fs) > 0);
        for (size_t i = 0; i < json_array_size(fs); i++)
            ck_assert_str_eq(json_string_value(json_object_get(json_object_get(json_array_get(fs, i), "geometry"), "type")),
                             want[layer]);
        json_decref(fc);
    }
    ck_assert_int_eq(exp_layer_parse("lines"), EXP_LAYER_LINES);
    ck_assert_int_eq(exp_layer_parse("points"), -1);
    done(&r);
}
END_TEST

/* A lane across 180°: two parts, each ending exactly on the antimeridian, at the same
 * latitude (RFC 7946 §3.1.9). */
START_TEST(geojson_cuts_at_the_antimeridian)
{
    planned r = plan_of("examples/missions/convex.json");
    shl_err e;
    ck_assert(geo_frame_init(&r.m->frame, -17.0 * M_PI / 180, 179.99 * M_PI / 180, 0, &e) == SHL_OK);
    pln_plan *p = r.p;
    int n_vehicles = p->n_vehicles;
    p->n_legs = 1;
    p->legs[0] = (pln_leg){.kind = PLN_LANE, .vehicle = 0, .area = 0, .first = 0, .n = 3, .length_m = 3000};
    p->vehicles[0].first_leg = 0;
    p->vehicles[0].n_legs = 1;
    for (int k = 1; k < n_vehicles; k++)
        p->vehicles[k].n_legs = 0;
    double ys[3] = {0, 1500, 3000}; /* east from 179.99°: 1.07 km per 0.01° here */
    for (int i = 0; i < 3; i++) {
        p->px[i] = 100.0 * i;
        p->py[i] = ys[i];
        p->pz[i] = 20;
    }
    p->n_points = 3;
    json_t *fc = exp_plan_geojson(r.m, p, EXP_LAYER_LINES);
    json_t *g = json_object_get(json_array_get(json_object_get(fc, "features"), 0), "geometry");
    ck_assert_str_eq(json_string_value(json_object_get(g, "type")), "MultiLineString");
    json_t *parts = json_object_get(g, "coordinates");
    ck_assert_int_eq((int)json_array_size(parts), 2);
    json_t *a = json_array_get(parts, 0), *b = json_array_get(parts, 1);
    json_t *ea = json_array_get(a, json_array_size(a) - 1), *sb = json_array_get(b, 0);
    ck_assert(json_number_value(json_array_get(ea, 0)) == 180.0);
    ck_assert(json_number_value(json_array_get(sb, 0)) == -180.0);
    ck_assert(fabs(json_number_value(json_array_get(ea, 1)) - json_number_value(json_array_get(sb, 1))) < 1e-12);
    for (size_t i = 0; i < json_array_size(a); i++)
        ck_assert(json_number_value(json_array_get(json_array_get(a, i), 0)) > 179.0);
    for (size_t i = 0; i < json_array_size(b); i++)
        ck_assert(json_number_value(json_array_get(json_array_get(b, i), 0)) < -179.0);
    json_decref(fc);
    done(&r);
}
END_TEST

START_TEST(kml_has_folders_and_names)
{
    planned r = plan_of("examples/missions/three-areas.json");
    char *k = exp_plan_kml(r.m, r.p);
    ck_assert_ptr_nonnull(k);
    int placemarks = 0, names = 0;
    for (const char *s = k; (s = strstr(s, "<Placemark>")); s++) {
        placemarks++;
        names += !strncmp(s + 11, "<name>", 6) && s[17] != '<';
    }
    ck_assert_int_eq(placemarks, r.m->n_areas + r.m->n_exclusions + r.p->n_legs);
    ck_assert_int_eq(names, placemarks);
    ck_assert(strstr(k, "<Folder><name>areas</name>") && strstr(k, "<Folder><name>exclusions</name>"));
    ck_assert(strstr(k, "<Folder><name>vehicle 1 (leader)</name>") && strstr(k, "<Folder><name>vehicle 2 lanes</name>"));
    ck_assert_ptr_null(strstr(k, "vehicle 0"));
    ck_assert(strstr(k, "<innerBoundaryIs>") || r.m->areas[0].poly.n_rings == 1);
    ck_assert_ptr_nonnull(strstr(k, "<Style id=\"v2-turn\">"));
    free(k);
    done(&r);
}
END_TEST

/* ---- area import ---------------------------------------------------------------------- */

static json_t *import_ok(const char *text)
{
    shl_err e;
    json_t *r = imp_areas(text, strlen(text), &e);
    ck_assert_msg(r != NULL, "%s: %s", e.field, e.msg);
    return r;
}

static const char *area_name(json_t *r, size_t i)
{
    return json_string_value(
        json_object_get(json_object_get(json_array_get(json_object_get(json_object_get(r, "areas"), "features"), i), "properties"),
                        "name"));
}

static size_t n_areas(json_t *r)
{
    return json_array_size(json_object_get(json_object_get(r, "areas"), "features"));
}

/* The mission's areas exported (GeoJSON and KML) and imported are the same rings as
 * the mission's own, to 1e-7° (holes-20km2 has holes); coordinates of 9 decimals
 * come back within the exports' 1e-7° rounding. */
START_TEST(import_round_trip_of_the_exports)
{
    planned r = plan_of("examples/missions/holes-20km2.json");
    json_t *fc = exp_plan_geojson(r.m, r.p, EXP_LAYER_POLYGONS);
    char *gj = json_dumps(fc, JSON_REAL_PRECISION(12));
    char *kml = exp_plan_kml(r.m, r.p);
    const char *texts[] = {gj, kml};
    double worst = 0;
    for (int t = 0; t < 2; t++) {
        json_t *im = import_ok(texts[t]);
        ck_assert_int_eq((int)n_areas(im), r.m->n_areas);
        for (int a = 0; a < r.m->n_areas; a++) {
            json_t *wg = exp_polygon_geometry(r.m, &r.m->areas[a].poly), *want = json_object_get(wg, "coordinates");
            json_t *f = json_array_get(json_object_get(json_object_get(im, "areas"), "features"), (size_t)a);
            ck_assert_str_eq(area_name(im, (size_t)a), r.m->areas[a].name);
            json_t *got = json_object_get(json_object_get(f, "geometry"), "coordinates");
            ck_assert_int_eq(json_array_size(got), r.m->areas[a].poly.n_rings);
            for (size_t ring = 0; ring < json_array_size(want); ring++) {
                json_t *wr = json_array_get(want, ring), *gr = json_array_get(got, ring);
                ck_assert_int_eq(json_array_size(wr), json_array_size(gr));
                for (size_t i = 0; i < json_array_size(wr); i++)
                    for (int q = 0; q < 2; q++) {
                        double d = fabs(json_number_value(json_array_get(json_array_get(wr, i), (size_t)q)) -
                                        json_number_value(json_array_get(json_array_get(gr, i), (size_t)q)));
                        worst = fmax(worst, d);
                    }
            }
            json_decref(wg);
        }
        json_decref(im);
    }
    fprintf(stderr, "import: holes-20km2 areas exported and imported (GeoJSON, KML): largest difference %.3g°\n", worst);
    ck_assert(worst <= 1e-7);
    json_decref(fc);
    free(gj);
    free(kml);
    /* 9-decimal input: what the exports' rounding leaves */
    json_t *im = import_ok("{\"type\":\"Polygon\",\"coordinates\":[[[-4.123456789,50.123456789],[-4.113456781,50.123456789],"
                           "[-4.113456781,50.133456787],[-4.123456789,50.123456789]]]}");
    ck_assert_int_eq((int)n_areas(im), 1);
    ck_assert_str_eq(area_name(im, 0), "area");
    json_t *ring = json_array_get(json_object_get(json_object_get(json_array_get(json_object_get(json_object_get(im, "areas"), "features"), 0), "geometry"), "coordinates"), 0);
    ck_assert(fabs(json_number_value(json_array_get(json_array_get(ring, 0), 0)) + 4.123456789) < 1e-12);
    json_decref(im);
    done(&r);
}
END_TEST

START_TEST(import_kml_multigeometry_and_limits)
{
    const char *kml =
        "<?xml version=\"1.0\"?><kml xmlns=\"http://www.opengis.net/kml/2.2\"><Document><Folder>"
        "<Placemark><name>north &amp; south</name><MultiGeometry>"
        "<Polygon><outerBoundaryIs><LinearRing><coordinates>-4.2,50.3,0 -4.19,50.3,0 -4.19,50.31,0 -4.2,50.3,0"
        "</coordinates></LinearRing></outerBoundaryIs></Polygon>"
        "<Polygon><outerBoundaryIs><LinearRing><coordinates>\n -4.1,50.3 -4.09,50.3 -4.09,50.31 -4.1,50.31 -4.1,50.3\n"
        "</coordinates></LinearRing></outerBoundaryIs><innerBoundaryIs><LinearRing><coordinates>"
        "-4.098,50.302 -4.092,50.302 -4.092,50.308 -4.098,50.308 -4.098,50.302</coordinates></LinearRing></innerBoundaryIs>"
        "</Polygon></MultiGeometry></Placemark>"
        "<Placemark><name><![CDATA[wreck]]></name><Point><coordinates>-4,50</coordinates></Point></Placemark>"
        "<Placemark><name>open</name><Polygon><outerBoundaryIs><LinearRing><coordinates>-4.3,50.3 -4.29,50.3"
        "</coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark>"
        "</Folder></Document></kml>";
    json_t *r = import_ok(kml);
    ck_assert_int_eq((int)n_areas(r), 2);
    ck_assert_str_eq(area_name(r, 0), "north & south-1");
    ck_assert_str_eq(area_name(r, 1), "north & south-2");
    json_t *g = json_object_get(json_array_get(json_object_get(json_object_get(r, "areas"), "features"), 1), "geometry");
    ck_assert_int_eq(json_array_size(json_object_get(g, "coordinates")), 2); /* the hole */
    json_t *sk = json_object_get(r, "skipped");
    ck_assert_int_eq(json_array_size(sk), 2);
    ck_assert_str_eq(json_string_value(json_object_get(json_array_get(sk, 0), "name")), "wreck");
    ck_assert(strstr(json_string_value(json_object_get(json_array_get(sk, 0), "reason")), "Point"));
    ck_assert(strstr(json_string_value(json_object_get(json_array_get(sk, 1), "reason")), "fewer than 3"));
    json_decref(r);
    /* 40 polygons: 32 areas, the rest named; names made unique */
    size_t cap = 1 << 16, n = 0;
    char *t = malloc(cap);
    n += (size_t)snprintf(t + n, cap - n, "{\"type\":\"FeatureCollection\",\"features\":[");
    for (int i = 0; i < 40; i++)
        n += (size_t)snprintf(t + n, cap - n,
                              "%s{\"type\":\"Feature\",\"properties\":{\"name\":\"same\"},\"geometry\":{\"type\":\"Polygon\","
                              "\"coordinates\":[[[%.3f,50],[%.3f,50],[%.3f,50.001],[%.3f,50]]]}}",
                              i ? "," : "", -4 + 0.01 * i, -3.999 + 0.01 * i, -3.999 + 0.01 * i, -4 + 0.01 * i);
    snprintf(t + n, cap - n, "]}");
    r = import_ok(t);
    ck_assert_int_eq((int)n_areas(r), MSN_MAX_AREAS);
    ck_assert_str_eq(area_name(r, 0), "same");
    ck_assert_str_eq(area_name(r, 1), "same-2");
    ck_assert_int_eq((int)json_array_size(json_object_get(r, "skipped")), 40 - MSN_MAX_AREAS);
    ck_assert(strstr(json_string_value(json_object_get(json_array_get(json_object_get(r, "skipped"), 0), "reason")),
                     "more than 32 areas"));
    json_decref(r);
    free(t);
    /* a ring beyond the mission's vertex limit */
    cap = 64 * (PLY_MAX_POINTS + 8);
    t = malloc(cap);
    n = (size_t)snprintf(t, cap, "{\"type\":\"Polygon\",\"coordinates\":[[");
    for (int i = 0; i <= PLY_MAX_POINTS + 1; i++)
        n += (size_t)snprintf(t + n, cap - n, "%s[%.6f,%.6f]", i ? "," : "", -4 + 0.01 * cos(i * 2 * M_PI / 1100),
                              50 + 0.01 * sin(i * 2 * M_PI / 1100));
    snprintf(t + n, cap - n, "]]}");
    r = import_ok(t);
    ck_assert_int_eq((int)n_areas(r), 0);
    ck_assert(strstr(json_string_value(json_object_get(json_array_get(json_object_get(r, "skipped"), 0), "reason")),
                     "more than 1024 vertices"));
    json_decref(r);
    free(t);
    /* what is not an import at all */
    shl_err e;
    ck_assert_ptr_null(imp_areas("hello", 5, &e));
    ck_assert_int_eq(e.code, SHL_EINVAL);
    ck_assert_ptr_null(imp_areas("{\"a\":1}", 7, &e));
    ck_assert_ptr_null(imp_areas("<html></html>", 13, &e));
    ck_assert_ptr_null(imp_areas("{\0}", 3, &e));
    ck_assert_ptr_null(imp_areas("{}", IMP_MAX_BYTES + 1, &e)); /* the length is checked first */
    ck_assert_int_eq(e.code, SHL_ERANGE);
}
END_TEST

/* ---- a run's exports (runexp.h) --------------------------------------------------------- */

/* Three stored rows of two vehicles as the store hands them out, the first vehicle's
 * last at 12.5 m, the second one still on deck at first. */
static json_t *rows_of_a_run(void)
{
    return json_loads("[{\"t_s\":0,\"vehicle\":1,\"body\":{\"mode\":\"transit\",\"lon\":-4.1,\"lat\":50.3,\"depth_m\":0,\"comm_ok\":true}},"
                      "{\"t_s\":0,\"vehicle\":2,\"body\":{\"mode\":\"deck\",\"lon\":-4.1,\"lat\":50.3,\"depth_m\":0}},"
                      "{\"t_s\":10,\"vehicle\":1,\"body\":{\"mode\":\"survey\",\"lon\":-4.0999,\"lat\":50.3001,\"depth_m\":12.5,"
                      "\"threat\":\"low\",\"u_mps\":1.5}},"
                      "{\"t_s\":10,\"vehicle\":2,\"body\":{\"mode\":\"transit\",\"lon\":-4.1001,\"lat\":50.3,\"depth_m\":3}},"
                      "{\"t_s\":20,\"vehicle\":2,\"body\":{\"mode\":\"transit\",\"lon\":-4.1002,\"lat\":50.3,\"depth_m\":4}}]",
                      0, NULL);
}

START_TEST(run_tracks_keep_the_conventions)
{
    json_t *rows = rows_of_a_run();
    rxp_run r = {.id = 7, .title = "A & B <test>", .start_unix_s = 1800000000.0};
    shl_err e;
    json_t *g = rxp_tracks_geojson(rows, &r, &e);
    ck_assert_ptr_nonnull(g);
    json_t *fs = json_object_get(g, "features");
    ck_assert_int_eq((int)json_array_size(fs), 2);
    json_t *f1 = json_array_get(fs, 0), *c = json_object_get(json_object_get(f1, "geometry"), "coordinates");
    ck_assert_int_eq((int)json_integer_value(json_object_get(json_object_get(f1, "properties"), "vehicle")), 1);
    ck_assert_int_eq((int)json_array_size(c), 2);
    /* z is elevation: 12.5 m deep is −12.5 */
    ck_assert_double_eq_tol(json_number_value(json_array_get(json_array_get(c, 1), 2)), -12.5, 1e-9);
    /* the second vehicle's deck row is not its track */
    json_t *p2 = json_object_get(json_array_get(fs, 1), "properties");
    ck_assert_int_eq((int)json_integer_value(json_object_get(p2, "points")), 2);
    ck_assert_double_eq(json_number_value(json_object_get(p2, "t_start_s")), 10);
    json_decref(g);

    char *kml = rxp_tracks_kml(rows, &r, &e);
    ck_assert_ptr_nonnull(kml);
    ck_assert_ptr_nonnull(strstr(kml, "A &amp; B &lt;test&gt;"));
    ck_assert_ptr_nonnull(strstr(kml, "-4.0999000,50.3001000,-12.50"));
    ck_assert_ptr_nonnull(strstr(kml, "<altitudeMode>absolute</altitudeMode>"));
    ck_assert_ptr_nonnull(strstr(kml, "<begin>2027-01-15T08:00:00.000Z</begin>"));
    free(kml);

    char *gpx = rxp_tracks_gpx(rows, &r, &e);
    ck_assert_ptr_nonnull(gpx);
    ck_assert_ptr_nonnull(strstr(gpx, "<trk><name>Vehicle 2</name><number>2</number>"));
    ck_assert_ptr_nonnull(strstr(gpx, "<ele>-12.50</ele><time>2027-01-15T08:00:10.000Z</time>"));
    free(gpx);
    /* without a start: no times at all */
    r.start_unix_s = -1;
    gpx = rxp_tracks_gpx(rows, &r, &e);
    ck_assert_ptr_null(strstr(gpx, "<time>"));
    free(gpx);

    char *csv = rxp_telemetry_csv(rows, &e);
    ck_assert_ptr_nonnull(csv);
    ck_assert_ptr_nonnull(strstr(csv, "t_s,vehicle,mode,lon,lat,depth_m,"));
    ck_assert_ptr_nonnull(strstr(csv, "\n10.00,1,survey,-4.0999000,50.3001000,12.50,"));
    ck_assert_ptr_nonnull(strstr(csv, "\n0.00,1,transit,-4.1000000,50.3000000,0.00,"));
    free(csv);
    json_decref(rows);
}
END_TEST

START_TEST(run_contacts_and_bad_rows)
{
    json_t *rows = json_loads("[{\"t_s\":5,\"vehicle\":2,\"lon\":-4.1,\"lat\":50.3,\"object\":\"mine, \\\"MK3\\\"\",\"documented\":true},"
                              "{\"t_s\":6,\"vehicle\":1,\"lon\":-4.2,\"lat\":50.4,\"object\":\"false alarm\",\"documented\":false}]",
                              0, NULL);
    shl_err e;
    rxp_run r = {.id = 3, .title = NULL, .start_unix_s = -1};
    json_t *g = rxp_contacts_geojson(rows, &r, &e);
    ck_assert_ptr_nonnull(g);
    json_t *p0 = json_object_get(json_array_get(json_object_get(g, "features"), 0), "properties");
    json_t *p1 = json_object_get(json_array_get(json_object_get(g, "features"), 1), "properties");
    ck_assert(json_is_true(json_object_get(p0, "documented")) && json_is_false(json_object_get(p0, "false_alarm")));
    ck_assert(json_is_true(json_object_get(p1, "false_alarm")));
    json_decref(g);
    char *csv = rxp_contacts_csv(rows, &e);
    ck_assert_str_eq(csv, "t_s,vehicle,lon,lat,object,documented\n5.00,2,-4.1000000,50.3000000,\"mine, \"\"MK3\"\"\",1\n"
                          "6.00,1,-4.2000000,50.4000000,false alarm,0\n");
    free(csv);
    json_decref(rows);
    /* a row that is not one is named */
    rows = json_loads("[{\"t_s\":0,\"vehicle\":1,\"body\":{\"lon\":-4.1,\"lat\":50.3}},{\"t_s\":1,\"vehicle\":17,\"body\":{}}]", 0, NULL);
    ck_assert_ptr_null(rxp_tracks_geojson(rows, &r, &e));
    ck_assert_int_eq(e.code, SHL_EINVAL);
    ck_assert_ptr_nonnull(strstr(e.msg, "rows[1].vehicle"));
    json_decref(rows);
    rows = json_loads("[{\"t_s\":0,\"vehicle\":1,\"body\":{\"lon\":-400,\"lat\":50.3}}]", 0, NULL);
    ck_assert_ptr_null(rxp_tracks_kml(rows, &r, &e));
    ck_assert_ptr_nonnull(strstr(e.msg, "rows[0].body"));
    json_decref(rows);
}
END_TEST

Suite *suite_export(void)
{
    Suite *s = suite_create("export");
    TCase *tc = tcase_create("formats");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, qgc_plans_follow_the_rules);
    tcase_add_test(tc, simplify_keeps_the_fewest_within_tolerance);
    tcase_add_test(tc, zip_is_read_by_unzip);
    tcase_add_test(tc, geojson_properties_on_every_feature);
    tcase_add_test(tc, geojson_cuts_at_the_antimeridian);
    tcase_add_test(tc, kml_has_folders_and_names);
    tcase_add_test(tc, import_round_trip_of_the_exports);
    tcase_add_test(tc, run_tracks_keep_the_conventions);
    tcase_add_test(tc, run_contacts_and_bad_rows);
    tcase_add_test(tc, import_kml_multigeometry_and_limits);
    suite_add_tcase(s, tc);
    return s;
}
