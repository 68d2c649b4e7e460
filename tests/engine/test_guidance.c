/* SPDX-License-Identifier: MIT
 * test_guidance.c — waypoint guidance flown closed loop on the real remus100 model and
 * its autopilot: a square route, a survey lane in a cross current with and without the
 * ILOS integral, a loiter, a surfacing for a GNSS fix, and the mission validation.
 * Set SHOAL_TEST_VERBOSE to print the measured figures. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/control.h"
#include "../../engine/guidance.h"
#include "../test_util.h"

#define DT 0.02

static void note(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

static void note(const char *fmt, ...)
{
    if (!getenv("SHOAL_TEST_VERBOSE"))
        return;
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
}

/* One vehicle under guidance and the autopilot, stepped as sim.c and test_control.c
 * step it: loads (for the speed through the water), measurements, guidance, autopilot,
 * vehicle, then the environment. */
typedef struct rig {
    veh_model *m;
    ctl_autopilot_def ap;
    env_def ed;
    env en;
    veh_state s;
    ctl_autopilot a;
    gdn_state g;
    ctl_setpoint sp;
    double t_s;
    double gx, gy; /* the position guidance was last given */
} rig;

static void rig_init(rig *r, double current_mps, double toward_rad, double z0)
{
    memset(r, 0, sizeof *r);
    r->m = tu_load_model("remus100");
    tu_load_autopilot("remus100", r->m, &r->ap);
    r->ed = env_def_default();
    r->ed.rho_kgm3 = r->m->def.rho_kgm3;
    if (current_mps > 0) {
        r->ed.n_layers = 1;
        r->ed.layers[0].depth_m = 0;
        r->ed.layers[0].speed_mps = current_mps;
        r->ed.layers[0].toward_rad = toward_rad;
    }
    shl_err e;
    ck_assert_int_eq(env_init(&r->en, &r->ed, DT, &e), SHL_OK);
    r->s = veh_state_at_rest(z0, 0);
    ctl_autopilot_init(&r->a);
    gdn_init(&r->g);
}

static void rig_step(rig *r, const gdn_def *d)
{
    veh_loads L;
    veh_eval(r->m, &r->en, &r->s, &L, NULL);
    ctl_measure me = ctl_measure_from_state(&r->s, L.nu_r, r->ed.floor_m);
    r->gx = r->s.eta[0];
    r->gy = r->s.eta[1];
    gdn_step(d, &r->g, r->gx, r->gy, r->s.eta[5], r->s.eta[2], DT, &r->sp);
    ck_assert(r->sp.heading_rad > -M_PI && r->sp.heading_rad <= M_PI);
    ck_assert(r->sp.speed == CTL_SPEED);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    ctl_autopilot_step(&r->ap, &r->a, &me, &r->sp, DT, &c);
    veh_step(r->m, &r->en, &c, DT, &r->s);
    env_step(&r->en);
    r->t_s += DT;
    ck_assert(!(r->s.events & VEH_EV_BOTTOM));
}

/* A mission with the figures used throughout: 5 m acceptance, Δ = 15 m, and σ = 0.4
 * m/s ≈ U/4 at 1.5 m/s (critically damped, see guidance.h); max_yint allows a crab of
 * atan(0.4 · 50 / 15) = 53°. */
static void mission_base(gdn_def *d)
{
    memset(d, 0, sizeof *d);
    d->accept_radius_m = 5;
    d->lookahead_m = 15;
    d->ilos_gain = 0.4;
    d->max_yint = 50;
}

static gdn_waypoint wp_at(double x, double y, double depth, gdn_action action)
{
    gdn_waypoint w;
    memset(&w, 0, sizeof w);
    w.x_m = x;
    w.y_m = y;
    w.vert = GDN_DEPTH;
    w.depth_m = depth;
    w.speed_mps = 1.5;
    w.action = action;
    return w;
}

START_TEST(square_route_still_water)
{
    /* Four 200 m legs with 90° turns to starboard, back to the start. Each leg gets 60 s
     * to turn onto it and settle; after that the vehicle must stay within 2 m. */
    gdn_def d;
    mission_base(&d);
    d.n = 4;
    d.wp[0] = wp_at(200, 0, 10, GDN_PASS);
    d.wp[1] = wp_at(200, 200, 10, GDN_PASS);
    d.wp[2] = wp_at(0, 200, 10, GDN_PASS);
    d.wp[3] = wp_at(0, 0, 10, GDN_PASS);
    shl_err e;
    ck_assert_int_eq(gdn_def_check(&d, &e), SHL_OK);
    rig r;
    rig_init(&r, 0, 0, 10);
    double leg_start = 0, worst[4] = {0};
    int leg = 0;
    while (r.g.phase != GDN_DONE && r.t_s < 900) {
        rig_step(&r, &d);
        if (r.g.phase != GDN_TRANSIT)
            continue;
        if (r.g.leg != leg) {
            leg = r.g.leg;
            leg_start = r.t_s;
        }
        if (r.t_s - leg_start > 60 && fabs(r.g.cross_track_m) > worst[leg])
            worst[leg] = fabs(r.g.cross_track_m);
    }
    note("square: %.0f s, worst |xte| after 60 s per leg %.3f %.3f %.3f %.3f m\n", r.t_s, worst[0], worst[1],
         worst[2], worst[3]);
    ck_assert_int_eq(r.g.phase, GDN_DONE);
    ck_assert_int_eq(r.g.legs_done, 4);
    ck_assert_int_eq(r.g.leg, 3);
    for (int k = 0; k < 4; k++)
        ck_assert_msg(worst[k] < 2, "leg %d: |xte| %.2f m after the first 60 s", k, worst[k]);
    /* done: the last speed is kept and the vehicle circles the last point */
    for (int k = 0; k < 5000; k++)
        rig_step(&r, &d);
    double rr = hypot(r.s.eta[0], r.s.eta[1]);
    note("square: done, circling at %.2f m (asked %.0f m)\n", rr, 4 * d.accept_radius_m);
    ck_assert_int_eq(r.g.phase, GDN_DONE);
    ck_assert_double_eq_tol(r.sp.speed_mps, 1.5, 1e-12);
    ck_assert_double_eq_tol(rr, 4 * d.accept_radius_m, 5);
    free(r.m);
}
END_TEST

/* A 600 m lane north with a 0.3 m/s current toward the east; returns the mean |y_e|
 * over the second half of the lane and the lane statistics' RMS. */
static double lane_in_current(double sigma, double *rms, double *max_xte)
{
    gdn_def d;
    mission_base(&d);
    d.ilos_gain = sigma;
    d.n = 1;
    d.wp[0] = wp_at(600, 0, 10, GDN_LANE);
    shl_err e;
    ck_assert_int_eq(gdn_def_check(&d, &e), SHL_OK);
    rig r;
    rig_init(&r, 0.3, M_PI / 2, 10);
    double sum = 0;
    long n = 0;
    while (r.g.phase == GDN_TRANSIT && r.t_s < 700) {
        rig_step(&r, &d);
        if (r.g.phase == GDN_TRANSIT && r.g.along_remaining_m <= 300) {
            /* the path is the x axis: y_e must be the vehicle's east position */
            ck_assert_double_eq_tol(r.g.cross_track_m, r.gy, 1e-9);
            sum += fabs(r.g.cross_track_m);
            n++;
        }
    }
    ck_assert_int_eq(r.g.phase, GDN_DONE);
    ck_assert_int_eq(r.g.legs_done, 1);
    ck_assert(n > 0);
    ck_assert(r.g.lane_samples > n);
    *rms = gdn_lane_rms(&r.g);
    *max_xte = r.g.lane_xte_max;
    ck_assert(*max_xte >= *rms);
    free(r.m);
    return sum / (double)n;
}

START_TEST(lane_cross_current_ilos)
{
    double rms_i, max_i, rms_p, max_p;
    double ilos = lane_in_current(0.4, &rms_i, &max_i);
    double plain = lane_in_current(0, &rms_p, &max_p);
    note("lane in 0.3 m/s cross current: second-half mean |xte| ILOS %.3f m, plain LOS %.3f m; lane RMS %.3f / %.3f "
         "m, max %.3f / %.3f m\n",
         ilos, plain, rms_i, rms_p, max_i, max_p);
    ck_assert_msg(ilos < 0.5, "ILOS mean |xte| %.3f m", ilos);
    ck_assert_msg(plain >= 2 * ilos, "plain LOS %.3f m vs ILOS %.3f m", plain, ilos);
    /* plain LOS settles where the LOS angle is the crab angle: y_e = Δ tan(asin(V/U)) */
    ck_assert_double_eq_tol(plain, 15 * tan(asin(0.3 / 1.5)), 0.5);
}
END_TEST

START_TEST(loiter_then_continue)
{
    gdn_def d;
    mission_base(&d);
    d.n = 2;
    d.wp[0] = wp_at(100, 0, 10, GDN_LOITER);
    d.wp[0].loiter_radius_m = 30;
    d.wp[0].hold_s = 120;
    d.wp[1] = wp_at(250, 0, 10, GDN_PASS);
    shl_err e;
    ck_assert_int_eq(gdn_def_check(&d, &e), SHL_OK);
    rig r;
    rig_init(&r, 0, 0, 10);
    double held = 0, worst = 0, settled = 0, turned = 0, prev_bearing = NAN;
    int loitered = 0, continued = 0;
    while (r.g.phase != GDN_DONE && r.t_s < 600) {
        rig_step(&r, &d);
        if (r.g.phase == GDN_LOITERING) {
            loitered = 1;
            ck_assert_int_eq(r.g.leg, 0);
            ck_assert_double_eq_tol(r.sp.depth_m, 10, 1e-12);
        }
        if (r.g.phase == GDN_LOITERING && r.g.holding) {
            double dx = r.s.eta[0] - 100, dy = r.s.eta[1];
            double err = fabs(hypot(dx, dy) - 30);
            if (err > worst)
                worst = err;
            if (held > 30 && err > settled)
                settled = err;
            double b = atan2(dy, dx);
            if (isfinite(prev_bearing))
                turned += ctl_wrap(b - prev_bearing);
            prev_bearing = b;
            held += DT;
        }
        if (loitered && r.g.phase == GDN_TRANSIT) {
            continued = 1;
            ck_assert_int_eq(r.g.leg, 1);
        }
    }
    note("loiter: held %.1f s, worst |r - R| %.3f m (%.3f m after 30 s), turned %.2f rad (U t / R = %.2f)\n", held,
         worst, settled, turned, 1.5 * held / 30);
    ck_assert(loitered && continued);
    ck_assert_int_eq(r.g.phase, GDN_DONE);
    ck_assert_int_eq(r.g.legs_done, 2);
    ck_assert_double_eq_tol(held, 120, 2 * DT);
    /* the hold starts once within accept_radius_m (5 m) of the circle, so the bound of
     * 5 m says that it never swings out again; once settled it stays within 1 m */
    ck_assert_msg(worst < 5, "radius error %.2f m", worst);
    ck_assert_msg(settled < 1, "radius error %.2f m after 30 s of the hold", settled);
    /* clockwise seen from above: the bearing from the centre increases, at about U/R */
    ck_assert_msg(turned > 0.8 * 1.5 * 120 / 30, "turned %.2f rad", turned);
    free(r.m);
}
END_TEST

START_TEST(surface_for_fix_then_dive)
{
    /* remus100 is neutrally buoyant: holding depth 0 it breaks the surface, loses
     * buoyancy, pitches up past what its stern plane recovers and never dives again,
     * so the mission holds it 0.35 m down (the hull's top 0.25 m under; see
     * gdn_def.surface_depth_m). */
    gdn_def d;
    mission_base(&d);
    d.surface_depth_m = 0.35;
    d.n = 2;
    d.wp[0] = wp_at(150, 0, 10, GDN_SURFACE);
    d.wp[0].hold_s = 30;
    d.wp[1] = wp_at(450, 0, 15, GDN_PASS);
    shl_err e;
    ck_assert_int_eq(gdn_def_check(&d, &e), SHL_OK);
    rig r;
    rig_init(&r, 0, 0, 10);
    double zmin = 1e9, zmax_hold = -1e9, held = 0, far = 0, z_end = NAN;
    int surfaced = 0, continued = 0;
    while (r.g.phase != GDN_DONE && r.t_s < 900) {
        rig_step(&r, &d);
        double z = r.s.eta[2];
        if (r.g.phase == GDN_SURFACING) {
            surfaced = 1;
            ck_assert(r.sp.vertical == CTL_DEPTH && r.sp.depth_m >= 0.35 && r.sp.depth_m <= 10.5);
            if (z < zmin)
                zmin = z;
            if (r.g.holding) {
                held += DT;
                if (z > zmax_hold)
                    zmax_hold = z;
                /* circling the point at 4 · accept_radius_m */
                double rr = hypot(r.s.eta[0] - 150, r.s.eta[1]);
                if (rr > far)
                    far = rr;
            }
        }
        if (surfaced && r.g.phase == GDN_TRANSIT) {
            continued = 1;
            ck_assert_int_eq(r.g.leg, 1);
            ck_assert_double_eq_tol(r.sp.depth_m, 15, 1e-12);
            z_end = z;
        }
    }
    note("surface: min depth %.3f m, max depth while holding %.3f m for %.1f s within %.1f m of the point; depth "
         "at the next waypoint %.3f m\n",
         zmin, zmax_hold, held, far, z_end);
    ck_assert(surfaced && continued);
    ck_assert_int_eq(r.g.legs_done, 2);
    ck_assert_msg(zmin < 0.5, "min depth %.2f m", zmin);
    ck_assert_msg(zmin > r.m->radius_m, "broke the surface: depth %.3f m, hull radius %.3f m", zmin, r.m->radius_m);
    ck_assert_msg(zmax_hold < 0.5, "left the surface during the hold: %.2f m", zmax_hold);
    ck_assert_double_eq_tol(held, 30, 2 * DT);
    ck_assert_msg(far < 4 * d.accept_radius_m + 10, "drifted %.1f m from the point", far);
    ck_assert_msg(fabs(z_end - 15) < 0.5, "depth %.2f m at the next waypoint", z_end);
    free(r.m);
}
END_TEST

START_TEST(def_check_names_field)
{
    gdn_def good;
    mission_base(&good);
    good.n = 3;
    good.wp[0] = wp_at(100, 0, 10, GDN_PASS);
    good.wp[1] = wp_at(100, 100, 10, GDN_LOITER);
    good.wp[1].loiter_radius_m = 20;
    good.wp[2] = wp_at(0, 100, 10, GDN_LANE);
    shl_err e;
    shl_err_clear(&e);
    ck_assert_int_eq(gdn_def_check(&good, &e), SHL_OK);
    ck_assert_int_eq(gdn_def_check(NULL, &e), SHL_EINVAL);

    static const struct {
        int what;
        const char *field;
    } cases[] = {
        {0, "waypoints[1].x_m"},   {1, "waypoints[2].speed_mps"}, {2, "lookahead_m"},
        {3, "waypoints"},          {4, "waypoints[1].loiter_radius_m"}, {5, "waypoints[2]"},
        {6, "accept_radius_m"},    {7, "waypoints[0].depth_m"},   {8, "waypoints[0].hold_s"},
        {9, "waypoints[2].speed_mps"}, {10, "max_yint"},          {11, "ilos_gain"},
        {12, "waypoints[0].altitude_m"}, {13, "waypoints[0].action"}, {14, "waypoints"},
        {15, "waypoints[0].y_m"},  {16, "surface_depth_m"},     {17, "waypoints[1].vert"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        gdn_def d = good;
        switch (cases[k].what) {
        case 0: d.wp[1].x_m = NAN; break;
        case 1: d.wp[2].speed_mps = 0; break;
        case 2: d.lookahead_m = 0; break;
        case 3: d.n = 0; break;
        case 4: d.wp[1].loiter_radius_m = 0; break;
        case 5: d.wp[2].x_m = d.wp[1].x_m; d.wp[2].y_m = d.wp[1].y_m + 1e-4; break;
        case 6: d.accept_radius_m = -1; break;
        case 7: d.wp[0].depth_m = -0.1; break;
        case 8: d.wp[0].hold_s = INFINITY; break;
        case 9: d.wp[2].speed_mps = 10.5; break;
        case 10: d.max_yint = 0; break;
        case 11: d.ilos_gain = NAN; break;
        case 12: d.wp[0].vert = GDN_ALTITUDE; d.wp[0].altitude_m = 0; break;
        case 13: d.wp[0].action = (gdn_action)7; break;
        case 14: d.n = GDN_MAX_WP + 1; break;
        case 15: d.wp[0].y_m = INFINITY; break;
        case 16: d.surface_depth_m = GDN_SURFACE_DEPTH_M; break;
        case 17: d.wp[1].vert = (gdn_vertical)3; break;
        }
        shl_err_clear(&e);
        ck_assert_int_eq(gdn_def_check(&d, &e), SHL_EINVAL);
        ck_assert_int_eq(e.code, SHL_EINVAL);
        ck_assert_msg(strcmp(e.field, cases[k].field) == 0, "case %d: field \"%s\", want \"%s\" (%s)",
                      cases[k].what, e.field, cases[k].field, e.msg);
        ck_assert(e.msg[0] != '\0');
    }
    /* plain LOS needs no integral bound; altitude mode with an altitude is fine */
    gdn_def d = good;
    d.ilos_gain = 0;
    d.max_yint = 0;
    d.wp[0].vert = GDN_ALTITUDE;
    d.wp[0].altitude_m = 5;
    ck_assert_int_eq(gdn_def_check(&d, &e), SHL_OK);

    ck_assert_str_eq(gdn_phase_name(GDN_TRANSIT), "transit");
    ck_assert_str_eq(gdn_phase_name(GDN_LOITERING), "loitering");
    ck_assert_str_eq(gdn_phase_name(GDN_SURFACING), "surfacing");
    ck_assert_str_eq(gdn_phase_name(GDN_DONE), "done");
    ck_assert_str_eq(gdn_phase_name(-1), "unknown");
}
END_TEST

START_TEST(step_geometry_and_switching)
{
    /* Open loop, no vehicle: the ILOS law's numbers and the leg switch. */
    gdn_def d;
    mission_base(&d);
    d.ilos_gain = 0;
    d.n = 2;
    d.wp[0] = wp_at(100, 0, 10, GDN_LANE);
    d.wp[1] = wp_at(100, 100, 20, GDN_PASS);
    d.wp[1].vert = GDN_ALTITUDE;
    d.wp[1].altitude_m = 6;
    gdn_state s;
    gdn_init(&s);
    ctl_setpoint sp;
    /* the first call sets the start: on the path, heading straight at the waypoint */
    gdn_step(&d, &s, 0, 0, 0, 10, DT, &sp);
    ck_assert_double_eq_tol(sp.heading_rad, 0, 1e-12);
    ck_assert_double_eq_tol(s.along_remaining_m, 100, 1e-12);
    ck_assert(sp.vertical == CTL_DEPTH && sp.depth_m == 10 && sp.speed_mps == 1.5);
    /* 15 m to starboard (east) of a north-going leg: LOS aims 45° to port */
    gdn_step(&d, &s, 50, 15, 0, 10, DT, &sp);
    ck_assert_double_eq_tol(s.cross_track_m, 15, 1e-12);
    ck_assert_double_eq_tol(sp.heading_rad, -M_PI / 4, 1e-12);
    ck_assert_double_eq_tol(s.lane_xte_max, 15, 1e-12);
    ck_assert_int_eq(s.lane_samples, 2);
    /* within the acceptance of wp[0]: the next leg runs east from wp[0] itself */
    gdn_step(&d, &s, 96, 0, 0, 10, DT, &sp);
    ck_assert_int_eq(s.leg, 1);
    ck_assert_int_eq(s.legs_done, 1);
    ck_assert_double_eq_tol(s.cross_track_m, 4, 1e-12); /* 4 m south: starboard of an east leg */
    ck_assert(sp.vertical == CTL_ALTITUDE && sp.altitude_m == 6 && sp.depth_m == 20);
    /* a heading due south is π, not −π */
    gdn_def b;
    mission_base(&b);
    b.n = 1;
    b.wp[0] = wp_at(-100, 0, 10, GDN_PASS);
    gdn_init(&s);
    gdn_step(&b, &s, 0, 0, 0, 10, DT, &sp);
    ck_assert_double_eq_tol(sp.heading_rad, M_PI, 1e-12);
    /* starting within acceptance of every waypoint: all consumed in one step */
    gdn_init(&s);
    gdn_step(&b, &s, -98, 0, 0, 10, DT, &sp);
    ck_assert_int_eq(s.phase, GDN_DONE);
    ck_assert_int_eq(s.legs_done, 1);
}
END_TEST

Suite *suite_guidance(void)
{
    Suite *s = suite_create("guidance");
    TCase *tc = tcase_create("waypoints");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, def_check_names_field);
    tcase_add_test(tc, step_geometry_and_switching);
    tcase_add_test(tc, square_route_still_water);
    tcase_add_test(tc, lane_cross_current_ilos);
    tcase_add_test(tc, loiter_then_continue);
    tcase_add_test(tc, surface_for_fix_then_dive);
    suite_add_tcase(s, tc);
    return s;
}
