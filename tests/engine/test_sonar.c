/* SPDX-License-Identifier: MIT
 * test_sonar.c — the side-scan's range from the water (engine/sonar.h, issue 22):
 * Francois–Garrison absorption against Ainslie & McColm's independent formula and
 * against the pure-water and MgSO4 terms worked by hand; rays through a constant
 * gradient against the circle they must be, and straight ones in isovelocity water;
 * the performance responding to the water as the physics says (upward refraction,
 * mud, a rough sea in shallow water, warm water); and a plan whose spacing tightens
 * when the mission asks to plan with the water's range. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../test_util.h"
#include "../../engine/plan.h"
#include "../../engine/sonar.h"

START_TEST(francois_garrison_against_ainslie_mccolm_and_by_hand)
{
    /* A&M: within 10 % of F-G from 100 Hz to 1 MHz (their paper) at 10 °C, 35 psu, pH 8 */
    static const double f[] = {0.1, 1, 3, 10, 30, 100, 300, 900};
    for (size_t i = 0; i < sizeof f / sizeof f[0]; i++) {
        double fg = son_absorption_fg(f[i], 10, 35, 0, 8), am = son_absorption_am(f[i], 10, 35, 0, 8);
        ck_assert_msg(fabs(am / fg - 1) < 0.10, "%.1f kHz: F-G %.4g, A&M %.4g dB/km", f[i], fg, am);
    }
    /* 900 kHz, 10 °C, 35 psu, surface: the pure-water term A3 f² (A3 = 3.1081e-4) and
     * the MgSO4 relaxation (f2 = 75.9 kHz) worked by hand give 299.0 dB/km */
    double a = son_absorption_fg(900, 10, 35, 0, 8);
    ck_assert_msg(fabs(a - 299.0) < 0.5, "900 kHz: %.2f dB/km", a);
    /* colder water absorbs more at high frequency (MgSO4 relaxes lower); pressure less */
    ck_assert(son_absorption_fg(900, 2, 35, 0, 8) > son_absorption_fg(900, 25, 35, 0, 8));
    ck_assert(son_absorption_fg(100, 10, 35, 1000, 8) < son_absorption_fg(100, 10, 35, 0, 8));
}
END_TEST

START_TEST(rays_are_circles_in_a_gradient_and_lines_without_one)
{
    msn_hydrology h;
    memset(&h, 0, sizeof h);
    h.depth_m = 50;
    h.n_ssp = 2;
    h.ssp_depth_m[0] = 0, h.ssp_speed_mps[0] = 1480;
    h.ssp_depth_m[1] = 100, h.ssp_speed_mps[1] = 1530; /* g = 0.5 /s */
    /* from 40 m the ray whose vertex is the bottom (50 m, 1505 m/s): radius c_b/g =
     * 3010 m, so it meets the bottom √(2Rh − h²) away (h = 10 m) */
    double x, s, g;
    double theta = acos(1500.0 / 1505.0);
    ck_assert(son_trace(&h, 40, theta + 1e-12, &x, &s, &g));
    double want = sqrt(2 * 3010.0 * 10 - 100);
    ck_assert_msg(fabs(x - want) < 0.05 * want / 100, "x %.3f m, want %.3f", x, want);
    ck_assert_msg(g < 1e-4, "grazing %.6f rad at the vertex", g);
    /* flatter, it turns above the bottom */
    ck_assert(!son_trace(&h, 40, theta * 0.9, &x, &s, &g));
    /* isovelocity: straight, x = h / tan θ, path h / sin θ */
    msn_hydrology iso;
    memset(&iso, 0, sizeof iso);
    iso.depth_m = 30;
    iso.sound_speed_mps = 1500;
    ck_assert(son_trace(&iso, 25, 0.2, &x, &s, &g));
    ck_assert(fabs(x - 5 / tan(0.2)) < 1e-9 && fabs(s - 5 / sin(0.2)) < 1e-9 && fabs(g - 0.2) < 1e-12);
}
END_TEST

static son_perf perf(msn_hydrology *h, double alt, double set)
{
    son_def s = son_def_default();
    son_perf p;
    shl_err e;
    ck_assert_msg(son_performance(&s, h, alt, set, &p, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    return p;
}

START_TEST(the_range_follows_the_water)
{
    msn_hydrology h;
    memset(&h, 0, sizeof h);
    h.depth_m = 40;
    h.sound_speed_mps = 1460;
    h.temperature_c = h.salinity_psu = NAN;
    snprintf(h.bottom, sizeof h.bottom, "sand");
    son_perf iso = perf(&h, 10, 75);
    ck_assert(iso.limit == SON_LIMIT_NOISE && !isfinite(iso.geometric_range_m));
    /* brackish water over a saline bottom layer: the speed rises 40 m/s in the last 10 m,
     * rays bend up, graze the bottom lower and stop reaching it at all beyond the shadow */
    h.n_ssp = 3;
    h.ssp_depth_m[0] = 0, h.ssp_speed_mps[0] = 1440;
    h.ssp_depth_m[1] = 30, h.ssp_speed_mps[1] = 1441;
    h.ssp_depth_m[2] = 40, h.ssp_speed_mps[2] = 1481;
    son_perf strat = perf(&h, 10, 75);
    ck_assert_msg(strat.range_m < iso.range_m - 2, "stratified %.1f m, isovelocity %.1f m", strat.range_m, iso.range_m);
    ck_assert(isfinite(strat.geometric_range_m));
    fprintf(stderr, "sonar: 900 kHz over sand at 10 m altitude: isovelocity %.1f m, halocline below %.1f m (shadow "
                    "beyond %.0f m)\n", iso.range_m, strat.range_m, strat.geometric_range_m);
    /* a 100 kHz sonar, which absorption does not stop short, and a strong gradient: the
     * shadow zone is the limit */
    h.ssp_speed_mps[2] = 1600;
    son_def lf = son_def_default();
    lf.freq_hz = 100e3;
    son_perf shadow;
    shl_err le;
    ck_assert(son_performance(&lf, &h, 10, 150, &shadow, &le) == SHL_OK);
    ck_assert_msg(shadow.limit == SON_LIMIT_REFRACTION, "limit %s at %.1f m (shadow %.1f m)",
                  son_limit_name(shadow.limit), shadow.range_m, shadow.geometric_range_m);
    h.n_ssp = 0;
    /* mud returns less than sand */
    snprintf(h.bottom, sizeof h.bottom, "mud");
    son_perf mud = perf(&h, 10, 75);
    ck_assert_msg(mud.range_m < iso.range_m, "mud %.1f, sand %.1f", mud.range_m, iso.range_m);
    snprintf(h.bottom, sizeof h.bottom, "sand");
    /* shallow water, rough sea: the surface's reverberation cuts the image */
    h.depth_m = 20;
    h.sea_state = 5;
    son_perf rough = perf(&h, 5, 75);
    h.sea_state = 0;
    son_perf calm = perf(&h, 5, 75);
    ck_assert_msg(rough.limit == SON_LIMIT_REVERB && rough.range_m < calm.range_m - 5, "rough %.1f (%s), calm %.1f",
                  rough.range_m, son_limit_name(rough.limit), calm.range_m);
    ck_assert(rough.tilt_rad > 0 && calm.tilt_rad == 0);
    fprintf(stderr, "sonar: 20 m of water, 5 m altitude: sea state 0 %.1f m, sea state 5 %.1f m (%s)\n", calm.range_m,
            rough.range_m, son_limit_name(rough.limit));
    /* a short setting is the limit itself */
    son_perf set = perf(&h, 5, 20);
    ck_assert(set.limit == SON_LIMIT_SETTING && set.range_m == 20);
    /* refusals name the field */
    son_def s = son_def_default();
    son_perf p;
    shl_err e;
    ck_assert_int_eq(son_performance(&s, &h, 25, 50, &p, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "requirements.altitude_m");
}
END_TEST

/* convex.json planned with the water's range, isovelocity against the same area with a
 * halocline down to its bottom */
static void plan_with(const char *profile, pln_plan *p, msn_mission *m)
{
    char *text = tu_read_file("examples/missions/convex.json", NULL);
    json_t *j = json_loads(text, 0, NULL);
    free(text);
    json_object_set_new(json_object_get(j, "requirements"), "range_from_water", json_true());
    json_t *hy = json_object_get(json_object_get(json_array_get(json_object_get(json_object_get(j, "areas"), "features"), 0), "properties"), "hydrology");
    json_object_set_new(hy, "sea_state", json_integer(0));
    json_object_set_new(hy, "depth_m", json_real(40));
    json_object_set_new(json_object_get(j, "requirements"), "altitude_m", json_real(10));
    json_object_set_new(json_object_get(j, "requirements"), "range_m", json_real(75));
    if (profile)
        json_object_set_new(hy, "sound_speed_profile", json_loads(profile, 0, NULL));
    char *doc = json_dumps(j, 0);
    json_decref(j);
    msn_errors errs;
    ck_assert_msg(msn_parse(doc, strlen(doc), m, &errs) == SHL_OK, "%s: %s", errs.err[0].field, errs.err[0].msg);
    free(doc);
    veh_model *vm = tu_load_model(m->fleet.vehicle);
    shl_err e;
    ck_assert_msg(pln_plan_mission(m, vm, p, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    free(vm);
}

START_TEST(a_stratified_area_is_planned_tighter)
{
    pln_plan *a = malloc(sizeof *a), *b = malloc(sizeof *b);
    msn_mission *m = malloc(sizeof *m);
    plan_with(NULL, a, m);
    plan_with("[{\"depth_m\":0,\"speed_mps\":1440},{\"depth_m\":30,\"speed_mps\":1441},{\"depth_m\":40,\"speed_mps\":1481}]",
              b, m);
    const pln_area_summary *ia = &a->areas[0], *ib = &b->areas[0];
    ck_assert(ia->sonar_limit >= 0 && ib->sonar_limit >= 0);
    ck_assert_msg(ib->sonar_range_m < ia->sonar_range_m, "%.1f vs %.1f m", ib->sonar_range_m, ia->sonar_range_m);
    ck_assert_msg(ib->line_spacing_m < ia->line_spacing_m && ib->lanes > ia->lanes, "spacing %.2f vs %.2f m",
                  ib->line_spacing_m, ia->line_spacing_m);
    ck_assert(ib->range_planned_m == ib->sonar_range_m || ib->range_planned_m == m->req.range_m);
    fprintf(stderr, "sonar: convex at 40 m: isovelocity range %.1f m, spacing %.2f m, %d lanes; halocline %.1f m, "
                    "%.2f m, %d lanes\n", ia->sonar_range_m, ia->line_spacing_m, ia->lanes, ib->sonar_range_m,
            ib->line_spacing_m, ib->lanes);
    free(a);
    free(b);
    free(m);
}
END_TEST

Suite *suite_sonar(void)
{
    Suite *s = suite_create("sonar");
    TCase *t = tcase_create("water");
    tcase_set_timeout(t, 120);
    tcase_add_test(t, francois_garrison_against_ainslie_mccolm_and_by_hand);
    tcase_add_test(t, rays_are_circles_in_a_gradient_and_lines_without_one);
    tcase_add_test(t, the_range_follows_the_water);
    tcase_add_test(t, a_stratified_area_is_planned_tighter);
    suite_add_tcase(s, t);
    return s;
}
