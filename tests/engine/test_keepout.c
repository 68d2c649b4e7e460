/* SPDX-License-Identifier: MIT
 * test_keepout.c — keep-outs as hard constraints (issue 16): the exact rounded
 * inflation of keepout.c against hand-worked figures, then plans measured leg by leg
 * against the raw zones with poly.c's own containment and boundary distance (not the
 * code under test): 500 random missions, the examples, and the refusals. The
 * independent reader with GEOS (tests/engine/keepout_check.py, shapely) runs in the
 * suite "plan" through the CLI. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../../engine/keepout.h"
#include "../../engine/plan.h"
#include "../../engine/rng.h"
#include "../test_util.h"

/* ---- the primitive ------------------------------------------------------------------ */

static void square_mission(msn_mission *m, double half, double clearance)
{
    memset(m, 0, sizeof *m);
    ply_pt sq[4] = {{-half, -half}, {half, -half}, {half, half}, {-half, half}};
    ply_clear(&m->exclusions[0]);
    ck_assert(ply_add_ring(&m->exclusions[0], sq, 4, NULL) == SHL_OK);
    ply_normalise(&m->exclusions[0]);
    m->n_exclusions = 1;
    m->exclusion_info[0].clearance_m = NAN;
    m->req.clearance_m = clearance;
}

START_TEST(rounded_inflation_is_exact)
{
    msn_mission *m = malloc(sizeof *m);
    ko_set *s = malloc(sizeof *s);
    square_mission(m, 10, 5);
    ck_assert(ko_build(m, NAN, 1, s, NULL) == SHL_OK);
    ck_assert_int_eq(s->n, 1);
    ck_assert_double_eq_tol(s->clearance_m, 5, 1e-12);
    ko_iv iv[8];
    /* along y = 0: the square ±10 grown by 5 is [−15, 15] */
    int n = ko_line(s, (ply_pt){-100, 0}, (ply_pt){1, 0}, 0, 200, 0, iv, 8);
    ck_assert_int_eq(n, 1);
    ck_assert_double_eq_tol(iv[0].lo, 85, 1e-9);
    ck_assert_double_eq_tol(iv[0].hi, 115, 1e-9);
    /* along y = 13: past the corner's rounding, x with (|x| − 10)² + 3² ≤ 25 → |x| ≤ 14 */
    n = ko_line(s, (ply_pt){-100, 13}, (ply_pt){1, 0}, 0, 200, 0, iv, 8);
    ck_assert_int_eq(n, 1);
    ck_assert_double_eq_tol(iv[0].hi - iv[0].lo, 28, 1e-9);
    /* the diagonal through the corner (10, 10): the disc reaches 5 beyond it */
    double r2 = sqrt(0.5);
    n = ko_line(s, (ply_pt){0, 0}, (ply_pt){r2, r2}, 0, 100, 0, iv, 8);
    ck_assert_int_eq(n, 1);
    ck_assert_double_eq_tol(iv[0].hi, 10 * sqrt(2) + 5, 1e-9);
    /* shrunk by the tolerance: the square less 0.5 m all round (clearance − 5.5) */
    n = ko_line(s, (ply_pt){-100, 0}, (ply_pt){1, 0}, 0, 200, -5.5, iv, 8);
    ck_assert_int_eq(n, 1);
    ck_assert_double_eq_tol(iv[0].lo, 90.5, 1e-9);
    ck_assert_double_eq_tol(iv[0].hi, 109.5, 1e-9);
    /* a line that misses, and the segment helpers */
    ck_assert_int_eq(ko_line(s, (ply_pt){-100, 15.01}, (ply_pt){1, 0}, 0, 200, 0, iv, 8), 0);
    ck_assert(ko_segment_clear(s, (ply_pt){-100, 16}, (ply_pt){100, 16}, 0));
    ck_assert(!ko_segment_clear(s, (ply_pt){-100, 14}, (ply_pt){100, 14}, 0));
    ck_assert_double_eq_tol(ko_segment_inside_zone(s, 0, (ply_pt){-100, 0}, (ply_pt){100, 0}, 0), 30, 1e-9);
    ck_assert_int_eq(ko_point_zone(s, 14.9, 0, 0), 0);
    ck_assert_int_eq(ko_point_zone(s, 15.1, 0, 0), -1);
    ck_assert_double_eq_tol(ko_zone_distance(s, 0, 0, 0), -10, 1e-12);
    /* a zone's own clearance wins over the default; bad clearances are refused */
    m->exclusion_info[0].clearance_m = 1;
    ck_assert(ko_build(m, NAN, 1, s, NULL) == SHL_OK);
    ck_assert_double_eq_tol(s->z[0].clearance_m, 1, 1e-12);
    shl_err e;
    ck_assert_int_eq(ko_build(m, -1, 1, s, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "clearance_m");
    /* the default: the vehicle's length plus the navigation margin (at least 5 m) */
    m->req.clearance_m = NAN;
    m->req.margin_m = 0;
    ck_assert_double_eq_tol(ko_default_clearance(m, 1.6), 1.6 + KO_GUIDANCE_M, 1e-12);
    m->req.margin_m = 12;
    ck_assert_double_eq_tol(ko_default_clearance(m, 1.6), 13.6, 1e-12);
    free(s);
    free(m);
}
END_TEST

/* ---- an independent measure of a plan -------------------------------------------------- */

typedef struct zone_ref {
    ply_polygon poly; /* the ring alone */
    double clearance;
    double x0, y0, x1, y1; /* its box, to pass over what is far */
} zone_ref;

typedef struct measure {
    double inside_m;  /* deeper than the tolerance inside a zone */
    double within_m;  /* nearer than clearance − tolerance (launch and recovery legs excused) */
    double strip;     /* fraction of the allowed region within half a line spacing of a lane */
    char worst[200];
} measure;

static int zone_refs(const msn_mission *m, const pln_plan *p, zone_ref *z)
{
    int n = 0;
    for (int i = 0; i < m->n_exclusions; i++, n++) {
        ply_clear(&z[n].poly);
        const ply_polygon *q = &m->exclusions[i];
        ck_assert(ply_add_ring(&z[n].poly, q->pts, ply_ring_size(q, 0), NULL) == SHL_OK);
        double c = m->exclusion_info[i].clearance_m;
        z[n].clearance = isfinite(c) ? c : p->clearance_m;
    }
    for (int a = 0; a < m->n_areas; a++)
        for (int r = 1; r < m->areas[a].poly.n_rings; r++, n++) {
            const ply_polygon *q = &m->areas[a].poly;
            ply_clear(&z[n].poly);
            ck_assert(ply_add_ring(&z[n].poly, q->pts + q->ring_start[r], ply_ring_size(q, r), NULL) == SHL_OK);
            z[n].clearance = p->clearance_m;
        }
    for (int k = 0; k < n; k++) {
        z[k].x0 = z[k].y0 = INFINITY;
        z[k].x1 = z[k].y1 = -INFINITY;
        for (int i = 0; i < ply_ring_size(&z[k].poly, 0); i++) {
            z[k].x0 = fmin(z[k].x0, z[k].poly.pts[i].x);
            z[k].x1 = fmax(z[k].x1, z[k].poly.pts[i].x);
            z[k].y0 = fmin(z[k].y0, z[k].poly.pts[i].y);
            z[k].y1 = fmax(z[k].y1, z[k].poly.pts[i].y);
        }
    }
    return n;
}

/* 1 when (x, y) is farther than d outside zone z's box: nothing to measure. */
static int far_from(const zone_ref *z, double x, double y, double d)
{
    return x < z->x0 - d || x > z->x1 + d || y < z->y0 - d || y > z->y1 + d;
}

/* Signed distance to a zone's ring by poly.c: negative inside. */
static double zone_dist(const zone_ref *z, double x, double y)
{
    double d = ply_boundary_distance(&z->poly, x, y);
    return ply_contains(&z->poly, x, y) ? -d : d;
}

static double halton_b(unsigned i, unsigned b)
{
    double f = 1, r = 0;
    for (; i > 0; i /= b) {
        f /= b;
        r += f * (double)(i % b);
    }
    return r;
}

/* Every leg sampled every 0.25 m against every zone; the strip cover of each area's
 * allowed part at 4000 Halton points. */
static measure measure_plan(const msn_mission *m, const pln_plan *p)
{
    measure out = {0, 0, 1, ""};
    zone_ref *z = malloc(sizeof *z * (MSN_MAX_EXCLUSIONS + MSN_MAX_AREAS * PLY_MAX_RINGS));
    int nz = zone_refs(m, p, z);
    const double tol = KO_TOLERANCE_M, step = 0.25;
    double worst = 0;
    for (int v = 0; v < p->n_vehicles; v++) {
        const pln_vehicle *pv = &p->vehicles[v];
        for (int li = pv->first_leg; li < pv->first_leg + pv->n_legs; li++) {
            const pln_leg *l = &p->legs[li];
            int end_leg = li == pv->first_leg || li == pv->first_leg + pv->n_legs - 1;
            double leg_in = 0, leg_within = 0;
            for (int j = 0; j + 1 < l->n; j++) {
                double ax = p->px[l->first + j], ay = p->py[l->first + j];
                double bx = p->px[l->first + j + 1], by = p->py[l->first + j + 1];
                double L = hypot(bx - ax, by - ay);
                int ns = (int)ceil(L / step);
                for (int s = 0; s < ns; s++) {
                    double t = (s + 0.5) / ns, x = ax + t * (bx - ax), y = ay + t * (by - ay), ds = L / ns;
                    for (int k = 0; k < nz; k++) {
                        if (far_from(&z[k], x, y, z[k].clearance + 1))
                            continue;
                        double d = zone_dist(&z[k], x, y);
                        if (d < -tol)
                            leg_in += ds;
                        else if (!end_leg && d < z[k].clearance - tol)
                            leg_within += ds;
                    }
                }
            }
            out.inside_m += leg_in;
            out.within_m += leg_within;
            if (leg_in + leg_within > worst) {
                worst = leg_in + leg_within;
                snprintf(out.worst, sizeof out.worst, "vehicle %d leg %d (%s): %.1f m inside, %.1f m within", v + 1,
                         li - pv->first_leg + 1, pln_leg_kind_name(l->kind), leg_in, leg_within);
            }
        }
    }
    /* strip cover of the allowed region: area less every zone grown by its clearance */
    long allowed = 0, covered = 0;
    for (int ai = 0; ai < p->n_areas; ai++) {
        const pln_area_summary *as = &p->areas[ai];
        const ply_polygon *ap = &m->areas[as->area].poly;
        double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
        for (int i = 0; i < ply_ring_size(ap, 0); i++) {
            x0 = fmin(x0, ap->pts[i].x);
            x1 = fmax(x1, ap->pts[i].x);
            y0 = fmin(y0, ap->pts[i].y);
            y1 = fmax(y1, ap->pts[i].y);
        }
        double half = 0.5 * as->line_spacing_m + 0.5;
        for (unsigned i = 1; i <= 4000; i++) {
            double x = x0 + (x1 - x0) * halton_b(i, 2), y = y0 + (y1 - y0) * halton_b(i, 3);
            if (!ply_contains(ap, x, y))
                continue;
            int kept = 0;
            for (int k = 0; k < nz && !kept; k++)
                kept = !far_from(&z[k], x, y, z[k].clearance + 1) && zone_dist(&z[k], x, y) < z[k].clearance;
            if (kept)
                continue;
            allowed++;
            int hit = 0;
            for (int li = 0; li < p->n_legs && !hit; li++) {
                const pln_leg *l = &p->legs[li];
                if (l->kind != PLN_LANE || l->area != as->area)
                    continue;
                double ax = p->px[l->first], ay = p->py[l->first], bx = p->px[l->first + 1], by = p->py[l->first + 1];
                double ex = bx - ax, ey = by - ay, l2 = ex * ex + ey * ey;
                double t = l2 > 0 ? ((x - ax) * ex + (y - ay) * ey) / l2 : 0;
                t = t < 0 ? 0 : t > 1 ? 1 : t;
                hit = hypot(x - ax - t * ex, y - ay - t * ey) <= half;
            }
            covered += hit;
            if (!hit && getenv("KO_DEBUG")) {
                double dz = INFINITY;
                for (int k = 0; k < nz; k++)
                    dz = fmin(dz, zone_dist(&z[k], x, y) - z[k].clearance);
                fprintf(stderr, "uncovered %.1f %.1f: %.1f m beyond a clearance, %.1f m from the area's edge\n", x, y, dz,
                        ply_boundary_distance(ap, x, y));
            }
        }
    }
    out.strip = allowed ? (double)covered / (double)allowed : 1;
    free(z);
    return out;
}

/* ---- random missions ------------------------------------------------------------------ */

/* A star-shaped ring about (cx, cy): n vertices at sorted angles, radii in [0.5, 1]·R,
 * so it never crosses itself and is usually non-convex. */
static int star(rng *g, double cx, double cy, double R, ply_pt *pts)
{
    int n = 5 + (int)(rng_uniform(g) * 10);
    for (int i = 0; i < n; i++) {
        double a = 2 * M_PI * (i + 0.2 + 0.6 * rng_uniform(g)) / n, r = R * (0.5 + 0.5 * rng_uniform(g));
        pts[i] = (ply_pt){cx + r * cos(a), cy + r * sin(a)};
    }
    return n;
}

/* Replaces the one area of base's mission by a random one with holes, random
 * exclusions inside, across and outside it, a random launch and 1–8 vehicles. */
static void random_mission(rng *g, msn_mission *m)
{
    double R = 600 + 900 * rng_uniform(g);
    msn_area *a = &m->areas[0];
    ply_pt pts[32];
    ply_clear(&a->poly);
    int n = star(g, 0, 0, R, pts);
    ck_assert(ply_add_ring(&a->poly, pts, n, NULL) == SHL_OK);
    int holes = (int)(rng_uniform(g) * 4);
    for (int h = 0, tries = 0; h < holes && tries < 40; tries++) {
        ply_polygon trial = a->poly;
        double hr = 60 + 160 * rng_uniform(g), ang = 2 * M_PI * rng_uniform(g), rad = 0.45 * R * rng_uniform(g);
        int k = star(g, rad * cos(ang), rad * sin(ang), hr, pts);
        if (ply_add_ring(&trial, pts, k, NULL) != SHL_OK || ply_check(&trial, "a", NULL) != SHL_OK)
            continue;
        a->poly = trial;
        h++;
    }
    ply_normalise(&a->poly);
    a->area_m2 = ply_area(&a->poly);
    m->n_areas = 1;
    m->n_exclusions = (int)(rng_uniform(g) * 4);
    for (int i = 0; i < m->n_exclusions; i++) {
        double er = 50 + 250 * rng_uniform(g), ang = 2 * M_PI * rng_uniform(g), rad = 1.4 * R * rng_uniform(g);
        int k = star(g, rad * cos(ang), rad * sin(ang), er, pts);
        ply_clear(&m->exclusions[i]);
        ck_assert(ply_add_ring(&m->exclusions[i], pts, k, NULL) == SHL_OK);
        ply_normalise(&m->exclusions[i]);
        m->exclusion_info[i] = (msn_exclusion){.clearance_m = rng_uniform(g) < 0.3 ? 2 + 20 * rng_uniform(g) : NAN};
    }
    /* the launch somewhere around, not inside a zone (a hole: inside the shell, not
     * in the area) */
    ply_polygon shell;
    ply_clear(&shell);
    ck_assert(ply_add_ring(&shell, a->poly.pts, ply_ring_size(&a->poly, 0), NULL) == SHL_OK);
    for (int tries = 0; tries < 100; tries++) {
        double ang = 2 * M_PI * rng_uniform(g), rad = R * (0.3 + 2.2 * rng_uniform(g));
        double x = rad * cos(ang), y = rad * sin(ang);
        int bad = ply_contains(&shell, x, y) && !ply_contains(&a->poly, x, y);
        for (int i = 0; i < m->n_exclusions && !bad; i++)
            bad = ply_contains(&m->exclusions[i], x, y);
        if (!bad) {
            m->launch_x = x;
            m->launch_y = y;
            break;
        }
    }
    m->fleet.count = 1 + (int)(rng_uniform(g) * 8);
    static const msn_formation forms[] = {MSN_LINE_ABREAST, MSN_PARTITION, MSN_COLUMN, MSN_ECHELON};
    m->fleet.formation = forms[(int)(rng_uniform(g) * 4)];
    m->fleet.endurance_wh = 1e6; /* feasibility here is about keep-outs, not batteries */
    m->req.max_duration_h = 0;
    m->req.clearance_m = rng_uniform(g) < 0.5 ? NAN : 1 + 30 * rng_uniform(g);
}

static msn_mission *load_mission(const char *path)
{
    size_t len;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    msn_mission *m = malloc(sizeof *m);
    msn_errors errs;
    ck_assert_msg(msn_parse(text, len, m, &errs) == SHL_OK, "%s: %s: %s", path, errs.err[0].field, errs.err[0].msg);
    free(text);
    return m;
}

static int has_keepout_warning(const pln_plan *p)
{
    for (int i = 0; i < p->n_warnings; i++)
        if (!strncmp(p->warnings[i], "keep-out:", 9) || strstr(p->warnings[i], "nothing to search"))
            return 1;
    return 0;
}

START_TEST(random_missions_never_enter_a_keepout)
{
    msn_mission *base = load_mission("tests/data/mc-box.json");
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    veh_model *vm = tu_load_model(base->fleet.vehicle);
    rng g;
    rng_seed(&g, 16, 0);
    int planned = 0, clean = 0, flagged = 0, refused = 0, strip_short = 0, unreached_said = 0;
    double worst_in = 0, worst_strip = 1, worst_ms = 0;
    char worst_case[260] = "none";
    for (int i = 0; i < 500; i++) {
        *m = *base;
        random_mission(&g, m);
        shl_err e;
        double t0 = tu_now_s();
        shl_code rc = pln_plan_mission(m, vm, p, &e);
        double ms = 1e3 * (tu_now_s() - t0);
        worst_ms = fmax(worst_ms, ms);
        if (rc != SHL_OK) {
            /* only a mission the keep-outs leave nothing of may be refused, and it says so */
            ck_assert_msg(rc == SHL_EINVAL && strstr(e.msg, "keep-outs"), "mission %d: %s: %s", i, e.field, e.msg);
            refused++;
            continue;
        }
        planned++;
        measure me = measure_plan(m, p);
        if (getenv("KO_DEBUG") && me.inside_m > 0) {
            fprintf(stderr, "mission %d: launch %.1f %.1f clearance %.2f\n", i, m->launch_x, m->launch_y, p->clearance_m);
            for (int q = 0; q < p->n_warnings; q++)
                fprintf(stderr, "  %s\n", p->warnings[q]);
            for (int z = 0; z < m->n_exclusions; z++) {
                fprintf(stderr, "  exclusion %d (clearance %.1f):", z, m->exclusion_info[z].clearance_m);
                for (int q = 0; q < ply_ring_size(&m->exclusions[z], 0); q++)
                    fprintf(stderr, " %.0f,%.0f", m->exclusions[z].pts[q].x, m->exclusions[z].pts[q].y);
                fprintf(stderr, "\n");
            }
        }
        if (me.inside_m + me.within_m > 0) {
            /* never silently: the plan says infeasible and names it */
            ck_assert_msg(!p->feasible && has_keepout_warning(p),
                          "mission %d: %.1f m inside, %.1f m within, yet feasible=%d: %s", i, me.inside_m, me.within_m,
                          p->feasible, me.worst);
            flagged++;
        } else {
            clean++;
        }
        if (me.inside_m + me.within_m > worst_in) {
            worst_in = me.inside_m + me.within_m;
            snprintf(worst_case, sizeof worst_case, "mission %d (%d vehicles, %d holes, %d exclusions): %s", i,
                     m->fleet.count, m->areas[0].poly.n_rings - 1, m->n_exclusions, me.worst);
        }
        if (getenv("KO_DEBUG") && me.strip < 0.999)
            fprintf(stderr, "mission %d: strip %.4f, %d vehicles formation %d, %d holes, %d exclusions, clearance %.1f, "
                    "loops dropped?\n", i, me.strip, m->fleet.count, m->fleet.formation, m->areas[0].poly.n_rings - 1,
                    m->n_exclusions, p->clearance_m);
        worst_strip = fmin(worst_strip, me.strip);
        strip_short += me.strip < 0.999;
        /* what the strips leave is said: a plan that leaves more than 0.2 % unreached
         * (the two estimates sample differently) does not claim to meet the requirements */
        if (me.strip < 0.998) {
            ck_assert_msg(!p->meets_requirements, "mission %d: strip %.4f yet meets the requirements", i, me.strip);
            unreached_said++;
        }
    }
    fprintf(stderr,
            "keepout: 500 random missions: %d planned (%d with 0 m in any keep-out, %d flagged infeasible), "
            "%d refused; worst %.1f m: %s; strip cover of the allowed region: worst %.4f, %d below 0.999 (%d below "
            "0.998, each saying it misses the requirements); worst planning time %.0f ms\n",
            planned, clean, flagged, refused, worst_in, worst_case, worst_strip, strip_short, unreached_said, worst_ms);
    ck_assert_int_ge(planned, 400);
    free(vm);
    free(p);
    free(m);
    free(base);
}
END_TEST

/* ---- examples and refusals -------------------------------------------------------------- */

static void plan_file(const char *path, double *inside, double *within, int *feasible)
{
    msn_mission *m = load_mission(path);
    pln_plan *p = malloc(sizeof *p);
    veh_model *vm = tu_load_model(m->fleet.vehicle);
    shl_err e;
    ck_assert_msg(pln_plan_mission(m, vm, p, &e) == SHL_OK, "%s: %s: %s", path, e.field, e.msg);
    measure me = measure_plan(m, p);
    fprintf(stderr, "keepout: %s: %.1f m inside, %.1f m within the %.1f m clearance; strip %.4f; feasible %d, meets %d\n",
            path, me.inside_m, me.within_m, p->clearance_m, me.strip, p->feasible, p->meets_requirements);
    ck_assert_double_eq_tol(me.inside_m, p->keepout_inside_m, 2.0);
    *inside = me.inside_m;
    *within = me.within_m;
    *feasible = p->feasible;
    free(vm);
    free(p);
    free(m);
}

START_TEST(examples_stay_out)
{
    static const char *const files[] = {"examples/missions/holes-20km2.json", "examples/missions/convex.json",
                                        "examples/missions/three-areas.json", "examples/missions/wreck.json",
                                        "examples/missions/coastal.json"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        double in, within;
        int feasible;
        plan_file(files[i], &in, &within, &feasible);
        ck_assert_msg(in == 0 && within == 0, "%s: %.1f m inside, %.1f m within", files[i], in, within);
    }
}
END_TEST

START_TEST(refusals_name_the_cause)
{
    msn_mission *base = load_mission("examples/missions/three-areas.json");
    msn_mission *m = malloc(sizeof *m);
    pln_plan *p = malloc(sizeof *p);
    veh_model *vm = tu_load_model(base->fleet.vehicle);
    shl_err e;
    /* an exclusion over the whole of one area: that area is named and the plan is not
     * feasible; the others are still planned */
    *m = *base;
    const ply_polygon *a1 = &m->areas[1].poly;
    ply_pt box[4];
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (int i = 0; i < ply_ring_size(a1, 0); i++) {
        x0 = fmin(x0, a1->pts[i].x);
        x1 = fmax(x1, a1->pts[i].x);
        y0 = fmin(y0, a1->pts[i].y);
        y1 = fmax(y1, a1->pts[i].y);
    }
    box[0] = (ply_pt){x0 - 50, y0 - 50};
    box[1] = (ply_pt){x1 + 50, y0 - 50};
    box[2] = (ply_pt){x1 + 50, y1 + 50};
    box[3] = (ply_pt){x0 - 50, y1 + 50};
    int z = m->n_exclusions++;
    ply_clear(&m->exclusions[z]);
    ck_assert(ply_add_ring(&m->exclusions[z], box, 4, NULL) == SHL_OK);
    ply_normalise(&m->exclusions[z]);
    m->exclusion_info[z] = (msn_exclusion){.name = "whole", .clearance_m = NAN};
    ck_assert(pln_plan_mission(m, vm, p, &e) == SHL_OK);
    ck_assert(!p->feasible);
    ck_assert_int_eq(p->unsearchable, 1);
    int named = 0;
    for (int i = 0; i < p->n_warnings; i++)
        named |= strstr(p->warnings[i], m->areas[1].name) && strstr(p->warnings[i], "nothing to search");
    ck_assert_msg(named, "no warning names %s", m->areas[1].name);
    /* a clearance larger than the area: a clear error naming the clearance */
    free(base);
    base = load_mission("tests/data/mc-box.json");
    *m = *base;
    ply_pt mid = m->areas[0].poly.pts[0];
    ply_pt c4[4] = {{mid.x - 10, mid.y - 10}, {mid.x + 10, mid.y - 10}, {mid.x + 10, mid.y + 10}, {mid.x - 10, mid.y + 10}};
    z = m->n_exclusions++;
    ply_clear(&m->exclusions[z]);
    ck_assert(ply_add_ring(&m->exclusions[z], c4, 4, NULL) == SHL_OK);
    ply_normalise(&m->exclusions[z]);
    m->exclusion_info[z] = (msn_exclusion){.clearance_m = NAN};
    m->req.clearance_m = 1999;
    ck_assert_int_eq(pln_plan_mission(m, vm, p, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "requirements.clearance_m");
    ck_assert_ptr_nonnull(strstr(e.msg, "1999 m clearance"));
    free(vm);
    free(p);
    free(m);
    free(base);
}
END_TEST

/* Replans keep out too: a lost vehicle's lanes handed round, and a documentation
 * pattern over a contact right at a hole's edge, measured again. */
START_TEST(replans_stay_out)
{
    msn_mission *m = load_mission("examples/missions/holes-20km2.json");
    pln_plan *p = malloc(sizeof *p);
    veh_model *vm = tu_load_model(m->fleet.vehicle);
    shl_err e;
    ck_assert(pln_plan_mission(m, vm, p, &e) == SHL_OK);
    ck_assert(pln_replan_lost(m, p, 2, 0.3 * p->duration_s, &e) == SHL_OK);
    measure me = measure_plan(m, p);
    fprintf(stderr, "keepout: holes-20km2 after losing vehicle 3: %.1f m inside, %.1f m within (%s)\n", me.inside_m,
            me.within_m, me.worst);
    ck_assert(me.inside_m == 0 && me.within_m == 0);
    ck_assert_double_eq(p->keepout_m, 0);
    /* a contact on the edge of the area's first hole */
    const ply_polygon *a = &m->areas[0].poly;
    ply_pt c = a->pts[a->ring_start[1]];
    ck_assert(pln_insert_document(m, p, 0, c.x, c.y, 0.2 * p->duration_s, &e) == SHL_OK);
    me = measure_plan(m, p);
    fprintf(stderr, "keepout: and documenting a contact on a hole's edge: %.1f m inside, %.1f m within (%s)\n",
            me.inside_m, me.within_m, me.worst);
    ck_assert(me.inside_m == 0 && me.within_m == 0);
    free(vm);
    free(p);
    free(m);
}
END_TEST

/* A vehicle whose navigation loses bottom lock in a 1.1 m/s current across its lanes
 * drifts off its estimated track into the wreck's keep-out: each entry is an event, the
 * guidance turns it straight out, and an exit follows. Through the real `shoal`. */
START_TEST(a_drift_into_a_keepout_is_an_event_and_the_vehicle_leaves)
{
    char dir[] = "/tmp/shoal-ko-XXXXXX", args[512], path[256];
    ck_assert_ptr_nonnull(mkdtemp(dir));
    snprintf(args, sizeof args, "plan tests/data/wreck-current.json --out %s/p.json", dir);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    snprintf(args, sizeof args, "run %s/p.json --seed 1 --summary --faults nav:1@20500 --events %s/ev.jsonl", dir, dir);
    char *out = NULL;
    ck_assert_int_eq(tu_run_shoal(args, &out, NULL), 0);
    json_error_t je;
    json_t *sum = json_loads(out, 0, &je);
    ck_assert_msg(sum != NULL, "%s", je.text);
    free(out);
    int entries = (int)json_integer_value(json_object_get(sum, "keepout_entries"));
    double inside_s = json_real_value(json_object_get(sum, "keepout_s"));
    ck_assert_msg(entries >= 1 && inside_s > 0, "%d entries, %.1f s inside", entries, inside_s);
    ck_assert(json_is_true(json_object_get(sum, "finished")));
    json_decref(sum);
    /* every keepout is followed by a keepout_exit of the same vehicle, none in between */
    snprintf(path, sizeof path, "%s/ev.jsonl", dir);
    FILE *f = fopen(path, "r");
    ck_assert_ptr_nonnull(f);
    char line[1024];
    int in = -1, seen = 0, exits = 0;
    while (fgets(line, sizeof line, f)) {
        json_t *ev = json_loads(line, 0, &je);
        ck_assert_ptr_nonnull(ev);
        const char *kind = json_string_value(json_object_get(ev, "kind"));
        int v = (int)json_integer_value(json_object_get(ev, "vehicle"));
        if (!strcmp(kind, "keepout")) {
            ck_assert_msg(in < 0, "vehicle %d entered again before leaving", v);
            ck_assert_ptr_nonnull(strstr(json_string_value(json_object_get(ev, "text")), "wreck"));
            in = v;
            seen++;
        } else if (!strcmp(kind, "keepout_exit")) {
            ck_assert_int_eq(v, in);
            in = -1;
            exits++;
        }
        json_decref(ev);
    }
    fclose(f);
    ck_assert_int_eq(seen, entries);
    ck_assert_int_eq(exits, entries);
    fprintf(stderr, "keepout: drift test: %d entries, %.1f vehicle-seconds inside, each left again\n", entries,
            inside_s);
    snprintf(args, sizeof args, "rm -rf %s", dir);
    ck_assert_int_eq(system(args), 0);
}
END_TEST

/* The examples' plans from the real `shoal`, read by GEOS (shapely) on a transverse
 * Mercator projection: an independent reader of the exported plan JSON. */
START_TEST(shapely_finds_no_leg_in_a_keepout)
{
    static const char *const names[] = {"holes-20km2", "wreck", "coastal", "three-areas"};
    char dir[] = "/tmp/shoal-kos-XXXXXX", cmd[768];
    ck_assert_ptr_nonnull(mkdtemp(dir));
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        snprintf(cmd, sizeof cmd, "plan examples/missions/%s.json --out %s/p.json", names[i], dir);
        ck_assert_int_eq(tu_run_shoal(cmd, NULL, NULL), 0);
        snprintf(cmd, sizeof cmd, "/usr/bin/python3 tests/engine/keepout_check.py examples/missions/%s.json %s/p.json",
                 names[i], dir);
        FILE *p = popen(cmd, "r");
        ck_assert_ptr_nonnull(p);
        char line[2048] = "";
        char *got = fgets(line, sizeof line, p);
        ck_assert_int_eq(pclose(p), 0);
        ck_assert_msg(got != NULL, "%s: no answer from %s", names[i], cmd);
        json_error_t je;
        json_t *j = json_loads(line, 0, &je);
        ck_assert_msg(j != NULL, "%s: %s", names[i], line);
        double in = json_number_value(json_object_get(j, "inside_m"));
        double within = json_number_value(json_object_get(j, "within_clearance_m"));
        fprintf(stderr, "keepout: shapely on %s: %d zones, %.2f m inside, %.2f m within a clearance\n", names[i],
                (int)json_integer_value(json_object_get(j, "zones")), in, within);
        ck_assert_msg(in == 0 && within == 0, "%s: %s", names[i], line);
        json_decref(j);
    }
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

Suite *suite_keepout(void)
{
    Suite *s = suite_create("keepout");
    TCase *tc = tcase_create("keepout");
    tcase_set_timeout(tc, 900);
    tcase_add_test(tc, rounded_inflation_is_exact);
    tcase_add_test(tc, examples_stay_out);
    tcase_add_test(tc, shapely_finds_no_leg_in_a_keepout);
    tcase_add_test(tc, refusals_name_the_cause);
    tcase_add_test(tc, replans_stay_out);
    tcase_add_test(tc, a_drift_into_a_keepout_is_an_event_and_the_vehicle_leaves);
    tcase_add_test(tc, random_missions_never_enter_a_keepout);
    suite_add_tcase(s, tc);
    return s;
}
