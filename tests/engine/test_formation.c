/* SPDX-License-Identifier: MIT
 * test_formation.c — formations, the navigation situation and the threat identifier
 * (MM-4-15, MM-4-16): slots, fuzzy threat levels, the emergency manoeuvre, a head-on
 * encounter and a formation through a 90° turn without a safety-radius violation. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/scenario.h"
#include "../test_util.h"

#define D2R (M_PI / 180.0)

START_TEST(slots)
{
    double x, y;
    frm_offset(FRM_COLUMN, 2, 10, &x, &y);
    ck_assert(x == -20 && y == 0);
    frm_offset(FRM_LINE_ABREAST, 1, 10, &x, &y);
    ck_assert(x == 0 && y == 10);
    frm_offset(FRM_LINE_ABREAST, 2, 10, &x, &y);
    ck_assert(x == 0 && y == -10);
    frm_offset(FRM_LINE_ABREAST, 3, 10, &x, &y);
    ck_assert(x == 0 && y == 20);
    frm_offset(FRM_ECHELON, 1, 10, &x, &y);
    ck_assert_double_eq_tol(x, -10 * M_SQRT1_2, 1e-12);
    ck_assert_double_eq_tol(y, 10 * M_SQRT1_2, 1e-12);
    ck_assert_int_eq(frm_kind_from_name("echelon"), FRM_ECHELON);
    ck_assert_int_eq(frm_kind_from_name("wedge"), -1);
}
END_TEST

START_TEST(threat_levels)
{
    fz_system *rules = tu_load_rules("threat");
    thr_def d = thr_def_default();
    thr_state s;
    thr_init(&s);
    double pos[3] = {0, 0, 10}, vel[3] = {1.5, 0, 0};
    /* far and opening: none */
    double nb[1][3] = {{100, 0, 10}}, nbv[1][3] = {{2.0, 0, 0}};
    thr_update(&d, &s, rules, pos, vel, 1, (const double(*)[3])nb, (const double(*)[3])nbv, 0, 0, NULL);
    ck_assert_int_eq(s.level, THR_NONE);
    ck_assert_double_eq_tol(s.obj[0].closing_mps, -0.5, 1e-12);
    /* inside the safety radius and closing: critical, one event */
    nb[0][0] = 2.5;
    nbv[0][0] = 0;
    thr_update(&d, &s, rules, pos, vel, 1, (const double(*)[3])nb, (const double(*)[3])nbv, 0, 0, NULL);
    ck_assert_int_eq(s.level, THR_CRITICAL);
    ck_assert(s.changed);
    ck_assert_str_eq(thr_level_name(s.level), "critical");
    /* hysteresis: a value just under the threshold does not drop the level */
    ck_assert_int_eq(thr_level_of(0.79), THR_HIGH);
    /* the sea floor 1 m below while sinking: a floor threat, and the emergency climbs
     * without turning */
    thr_state f;
    thr_init(&f);
    double sink[3] = {1.5, 0, 0.3};
    thr_update(&d, &f, rules, pos, sink, 0, NULL, NULL, 11.0, 0, NULL);
    ck_assert(f.level >= THR_HIGH && f.obj[f.worst].source == THR_FLOOR);
    ctl_measure me = {.psi = 0.3, .z = 10};
    ctl_setpoint sp = {.heading_rad = 0.3, .speed = CTL_SPEED, .speed_mps = 1.5};
    thr_emergency(&f, &me, 0.5, 3, &sp);
    ck_assert_double_eq_tol(sp.heading_rad, 0.3, 1e-12);
    ck_assert_double_eq_tol(sp.depth_m, 7, 1e-12);
    ck_assert_double_eq_tol(sp.speed_mps, 1.5, 1e-12); /* speed kept for the planes */
    free(rules);
}
END_TEST

START_TEST(zone_distance_and_threat)
{
    thr_zone z = {.n = 4, .x = {0, 100, 100, 0}, .y = {0, 0, 100, 100}};
    ck_assert_double_eq_tol(thr_zone_distance(&z, 50, -20), 20, 1e-12);
    ck_assert_double_eq_tol(thr_zone_distance(&z, 50, 50), -50, 1e-12);
    ck_assert_double_eq_tol(thr_zone_distance(&z, -30, -40), 50, 1e-12);
    fz_system *rules = tu_load_rules("threat");
    thr_def d = thr_def_default();
    thr_state s;
    thr_init(&s);
    double pos[3] = {50, -8, 10}, vel[3] = {0, 1.5, 0}; /* heading into the zone */
    thr_update(&d, &s, rules, pos, vel, 0, NULL, NULL, 0, 1, &z);
    ck_assert(s.obj[0].source == THR_ZONE && s.obj[0].closing_mps > 1.4);
    ck_assert(s.level >= THR_HIGH);
    ck_assert_double_eq_tol(s.obj[0].bearing_rad, M_PI / 2, 0.05); /* the edge is east */
    free(rules);
}
END_TEST

/* Two vehicles meeting head on at 1.5 m/s each from 150 m: both detect the threat,
 * both turn to starboard (COLREG rule 14) and pass with more than the safety radius. */
START_TEST(head_on_encounter_keeps_the_safety_radius)
{
    veh_model *m = tu_load_model("remus100");
    ctl_autopilot_def ap;
    tu_load_autopilot("remus100", m, &ap);
    fz_system *rules = tu_load_rules("threat");
    thr_def td = thr_def_default();
    env_def ed = env_def_default();
    ed.rho_kgm3 = 1030;
    env en;
    env_init(&en, &ed, 0.02, NULL);
    veh_state s[2] = {veh_state_at_rest(10, 0), veh_state_at_rest(10, M_PI)};
    s[1].eta[0] = 150;
    ctl_autopilot a[2];
    thr_state ts[2];
    veh_cmd c[2];
    memset(c, 0, sizeof c);
    double course[2] = {0, M_PI};
    for (int i = 0; i < 2; i++) {
        s[i].nu[0] = 1.5;
        s[i].omega_radps = ap.rpm_per_mps * 1.5 * 2 * M_PI / 60;
        ctl_autopilot_init(&a[i]);
        thr_init(&ts[i]);
    }
    double min_sep = INFINITY;
    int critical_seen = 0;
    for (int k = 0; k < 6000; k++) {
        double pos[2][3], vel[2][3];
        for (int i = 0; i < 2; i++) {
            double R[9];
            veh_rotation_q(s[i].q, R);
            for (int j = 0; j < 3; j++) {
                pos[i][j] = s[i].eta[j];
                vel[i][j] = R[3 * j] * s[i].nu[0] + R[3 * j + 1] * s[i].nu[1] + R[3 * j + 2] * s[i].nu[2];
            }
        }
        double sep = sqrt(pow(pos[0][0] - pos[1][0], 2) + pow(pos[0][1] - pos[1][1], 2) + pow(pos[0][2] - pos[1][2], 2));
        if (sep < min_sep)
            min_sep = sep;
        for (int i = 0; i < 2; i++) {
            int o = 1 - i;
            veh_loads L;
            veh_eval(m, &en, &s[i], &L, NULL);
            ctl_measure me = ctl_measure_from_state(&s[i], L.nu_r, 0);
            thr_update(&td, &ts[i], rules, pos[i], vel[i], 1, (const double(*)[3]) & pos[o],
                       (const double(*)[3]) & vel[o], 0, 0, NULL);
            ctl_setpoint sp = {.heading_rad = course[i], .vertical = CTL_DEPTH, .depth_m = 10,
                               .speed = CTL_SPEED, .speed_mps = 1.5};
            if (ts[i].level == THR_CRITICAL) {
                critical_seen = 1;
                thr_emergency(&ts[i], &me, 0.75, 3, &sp);
                course[i] = sp.heading_rad; /* the new course is kept after the danger */
            }
            ctl_autopilot_step(&ap, &a[i], &me, &sp, 0.02, &c[i]);
        }
        for (int i = 0; i < 2; i++)
            veh_step(m, &en, &c[i], 0.02, &s[i]);
    }
    ck_assert(critical_seen);
    ck_assert_msg(min_sep > td.safety_radius_m, "closest approach %.2f m", min_sep);
    free(rules);
    free(m);
}
END_TEST

/* A leader and two followers through a 90° turn, for each formation and controller:
 * slots kept to within a few metres and never closer than the safety radius. */
START_TEST(formation_turn_without_violation)
{
    static const frm_kind kinds[3] = {FRM_LINE_ABREAST, FRM_COLUMN, FRM_ECHELON};
    veh_model *m = tu_load_model("remus100");
    ctl_autopilot_def ap;
    tu_load_autopilot("remus100", m, &ap);
    fz_system *course = tu_load_rules("course"), *dist = tu_load_rules("distance"), *thr = tu_load_rules("threat");
    scn_rules rules = {course, NULL, dist, thr};
    for (int c = 0; c < 2; c++) {
        env_def ed = env_def_default();
        ed.rho_kgm3 = 1030;
        env en;
        env_init(&en, &ed, 0.02, NULL);
        scn_formation_def d = scn_formation_def_default();
        d.kind = kinds[_i];
        d.follower.controller = c ? AGT_PD : AGT_FUZZY;
        scn_formation_summary S;
        shl_err e;
        ck_assert_int_eq(scn_run_formation(m, &ap, &rules, &en, &d, NULL, NULL, &S, &e), SHL_OK);
        ck_assert_msg(S.min_separation_m > d.threat.safety_radius_m, "min separation %g", S.min_separation_m);
        ck_assert_msg(S.rms_offset_error_m < 1.0, "kind %d ctl %d rms %g", _i, c, S.rms_offset_error_m);
        ck_assert_msg(S.max_offset_error_m < 3.0, "kind %d ctl %d max %g", _i, c, S.max_offset_error_m);
    }
    free(course);
    free(dist);
    free(thr);
    free(m);
}
END_TEST

Suite *suite_formation(void)
{
    Suite *s = suite_create("formation");
    TCase *tc = tcase_create("group");
    tcase_set_timeout(tc, 180);
    tcase_add_test(tc, slots);
    tcase_add_test(tc, threat_levels);
    tcase_add_test(tc, zone_distance_and_threat);
    tcase_add_test(tc, head_on_encounter_keeps_the_safety_radius);
    tcase_add_loop_test(tc, formation_turn_without_violation, 0, 3);
    suite_add_tcase(s, tc);
    return s;
}
