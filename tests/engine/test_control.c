/* SPDX-License-Identifier: MIT
 * test_control.c — the executive level: PID anti-windup, Nomoto pole placement, the
 * autopilots' step responses on every shipped vehicle, altitude and speed keeping. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/control.h"
#include "../../engine/scenario.h"
#include "../test_util.h"

#define D2R (M_PI / 180.0)

static const char *const vehicles[] = {"remus100", "remus100-pvs", "scanner"};

START_TEST(pid_anti_windup)
{
    /* A long saturated stretch must not wind the integral up: when the error reverses
     * the output leaves saturation at once. */
    ctl_pid_def g = {.kp = 1, .ki = 0.5, .kd = 0, .i_limit = 0.2, .out_limit = 0.3};
    ctl_pid s = {0};
    for (int k = 0; k < 10000; k++)
        ck_assert_double_eq_tol(ctl_pid_update(&g, &s, 5.0, 0, 0.02), 0.3, 1e-12);
    ck_assert(g.ki * s.integ <= 0.2 + 1e-12);
    double u = ctl_pid_update(&g, &s, -0.2, 0, 0.02);
    ck_assert_msg(u < 0.3, "still saturated after the error reversed: %g", u);
    /* rate feedback: no kick on a set-point step */
    ctl_pid_def gd = {.kp = 0, .ki = 0, .kd = 2, .out_limit = 10};
    ctl_pid sd = {0};
    ck_assert_double_eq_tol(ctl_pid_update(&gd, &sd, 1.0, 0.0, 0.02), 0, 1e-15);
    ck_assert_double_eq_tol(ctl_pid_update(&gd, &sd, 1.0, 0.5, 0.02), -1.0, 1e-15);
}
END_TEST

START_TEST(nomoto_pole_placement)
{
    /* The gains of control.h on a Nomoto plant T ṙ + r = K δ: the closed loop has the
     * characteristic polynomial T s³ + (1 + K K_d) s² + K K_p s + K K_i, so its s² and s
     * coefficients are 2ζω_n T and T ω_n²; simulated, a 30° step settles on the target.
     * The overshoot (14.5 % here) is not the pair's (ζ = 0.9 alone gives 0.2 %) but the
     * slow pole-zero dipole the integral adds, hence the 20 % bound. */
    const double K = 0.25, T = 1.0, wn = 1.0, zeta = 0.9;
    ctl_pid_def g;
    ctl_gains_from_nomoto(K, T, wn, zeta, &g);
    ck_assert_double_eq_tol(1 + K * g.kd, 2 * zeta * wn * T, 1e-12);
    ck_assert_double_eq_tol(K * g.kp, T * wn * wn, 1e-12);
    g.out_limit = 10;
    g.i_limit = 10;
    ctl_pid s = {0};
    double psi = 0, r = 0, ref = 30 * D2R, peak = 0, dt = 0.01;
    for (int k = 0; k < 6000; k++) {
        double d = ctl_pid_update(&g, &s, ref - psi, r, dt);
        r += dt * (K * d - r) / T;
        psi += dt * r;
        if (psi > peak)
            peak = psi;
    }
    ck_assert_double_eq_tol(psi, ref, 1e-3);
    ck_assert_msg(peak < 1.20 * ref, "overshoot %.1f %%", 100 * (peak / ref - 1));
}
END_TEST

/* Bounds for the classical autopilots, for every vehicle file: a 30° heading step at
 * cruise settles within 15 s with < 5 % overshoot and < 0.1° steady error, and holds
 * depth within 0.5 m while turning; a 2.25 m depth step (seed 001 Fig. 11) settles
 * within 20 s with < 5 % overshoot and < 2 cm steady error. These are what a survey AUV
 * needs to fly lanes (REMUS-class vehicles turn at 5–15°/s). */
START_TEST(pd_autopilot_steps_within_bounds)
{
    veh_model *m = tu_load_model(vehicles[_i]);
    ctl_autopilot_def ap;
    tu_load_autopilot(vehicles[_i], m, &ap);
    env_def ed = env_def_default();
    ed.rho_kgm3 = m->def.rho_kgm3;
    for (int kind = 0; kind < 2; kind++) {
        env en;
        env_init(&en, &ed, 0.02, NULL);
        scn_def d = scn_def_default(kind);
        scn_step_summary S;
        shl_err e;
        ck_assert_int_eq(scn_run_step(m, &ap, NULL, &en, &d, NULL, NULL, &S, &e), SHL_OK);
        ck_assert_msg(S.overshoot_ratio < 0.05, "%s kind %d overshoot %g", vehicles[_i], kind, S.overshoot_ratio);
        ck_assert_msg(isfinite(S.settling_time_s) && S.settling_time_s < (kind ? 20 : 15),
                      "%s kind %d settling %g", vehicles[_i], kind, S.settling_time_s);
        if (kind == SCN_HEADING_STEP) {
            ck_assert(fabs(S.steady_error) < 0.1 * D2R);
            ck_assert(S.max_depth_excursion_m < 0.5);
        } else {
            ck_assert(fabs(S.steady_error) < 0.02);
        }
    }
    free(m);
}
END_TEST

/* The fuzzy variants: seed 000's course regulator (Table 2.2) with its output scaled to
 * the vehicle's rudder range (it used to stop at the 4.95° its ±6° universe allows):
 * settle within 30 s, overshoot < 10 %, and the rudder never past the drive's limit. */
START_TEST(fuzzy_steps_within_bounds)
{
    veh_model *m = tu_load_model(vehicles[_i]);
    ctl_autopilot_def ap;
    tu_load_autopilot(vehicles[_i], m, &ap);
    fz_system *course = tu_load_rules("course"), *depth = tu_load_rules("depth");
    scn_rules rules = {course, depth, NULL, NULL};
    env_def ed = env_def_default();
    ed.rho_kgm3 = m->def.rho_kgm3;
    for (int kind = 0; kind < 2; kind++) {
        env en;
        env_init(&en, &ed, 0.02, NULL);
        scn_def d = scn_def_default(kind);
        d.controller = SCN_FUZZY;
        scn_step_summary S;
        shl_err e;
        ck_assert_int_eq(scn_run_step(m, &ap, &rules, &en, &d, NULL, NULL, &S, &e), SHL_OK);
        ck_assert_msg(S.overshoot_ratio < 0.10, "%s kind %d overshoot %g", vehicles[_i], kind, S.overshoot_ratio);
        ck_assert_msg(isfinite(S.settling_time_s) && S.settling_time_s < 30, "%s kind %d settling %g",
                      vehicles[_i], kind, S.settling_time_s);
        if (kind == SCN_HEADING_STEP)
            ck_assert(S.max_rudder_rad <= m->def.drive[VEH_RUDDER].max_rad + 1e-9);
    }
    free(course);
    free(depth);
    free(m);
}
END_TEST

START_TEST(altitude_and_speed_keeping)
{
    /* Altitude mode over a 40 m deep floor at 6 m: the vehicle settles at 34 m. Speed
     * mode at 1.2 m/s through the water. */
    veh_model *m = tu_load_model("remus100");
    ctl_autopilot_def ap;
    tu_load_autopilot("remus100", m, &ap);
    env_def ed = env_def_default();
    ed.rho_kgm3 = 1030;
    ed.floor_m = 40;
    env en;
    env_init(&en, &ed, 0.02, NULL);
    veh_state s = veh_state_at_rest(10, 0);
    ctl_autopilot a;
    ctl_autopilot_init(&a);
    ctl_setpoint sp = {.heading_rad = 0.5, .vertical = CTL_ALTITUDE, .altitude_m = 6,
                       .speed = CTL_SPEED, .speed_mps = 1.2};
    veh_cmd c;
    memset(&c, 0, sizeof c);
    veh_loads L;
    for (int k = 0; k < 15000; k++) {
        veh_eval(m, &en, &s, &L, NULL);
        ctl_measure me = ctl_measure_from_state(&s, L.nu_r, ed.floor_m);
        ctl_autopilot_step(&ap, &a, &me, &sp, 0.02, &c);
        veh_step(m, &en, &c, 0.02, &s);
        ck_assert(!(s.events & VEH_EV_BOTTOM));
    }
    veh_eval(m, &en, &s, &L, NULL);
    ck_assert_double_eq_tol(s.eta[2], 34, 0.05);
    ck_assert_double_eq_tol(sqrt(L.nu_r[0] * L.nu_r[0] + L.nu_r[1] * L.nu_r[1]), 1.2, 0.01);
    ck_assert_double_eq_tol(s.eta[5], 0.5, 0.002);
    free(m);
}
END_TEST

START_TEST(motor_signal_passes_through)
{
    veh_model *m = tu_load_model("scanner");
    ctl_autopilot_def ap;
    tu_load_autopilot("scanner", m, &ap);
    ctl_autopilot a;
    ctl_autopilot_init(&a);
    ctl_measure me = {.z = 10};
    ctl_setpoint sp = {.depth_m = 10, .speed = CTL_MOTOR, .motor_u = 0.4};
    veh_cmd c;
    memset(&c, 0, sizeof c);
    ctl_autopilot_step(&ap, &a, &me, &sp, 0.02, &c);
    ck_assert_int_eq(c.mode, VEH_CMD_MOTOR);
    ck_assert_double_eq_tol(c.motor_u, 0.4, 1e-15);
    free(m);
}
END_TEST

START_TEST(autopilot_section_errors)
{
    veh_def d;
    tu_load_def("scanner", &d, NULL);
    ctl_autopilot_def ap;
    shl_err e;
    const char *none = "{\"name\": \"x\"}";
    ck_assert_int_eq(vfile_parse_autopilot(none, strlen(none), &d, &ap, &e), SHL_ENOTFOUND);
    const char *bad = "{\"autopilot\": {\"heading\": {\"kp\": 1, \"kx\": 2}, \"pitch\": {}, \"depth\": {}, \"speed\": {}}}";
    ck_assert_int_eq(vfile_parse_autopilot(bad, strlen(bad), &d, &ap, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "autopilot.heading.kx");
    const char *neg = "{\"autopilot\": {\"heading\": {\"kp\": -1}, \"pitch\": {}, \"depth\": {}, \"speed\": {}}}";
    ck_assert_int_eq(vfile_parse_autopilot(neg, strlen(neg), &d, &ap, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "autopilot.heading.kp");
}
END_TEST

Suite *suite_control(void)
{
    Suite *s = suite_create("control");
    TCase *tc = tcase_create("executive");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, pid_anti_windup);
    tcase_add_test(tc, nomoto_pole_placement);
    tcase_add_loop_test(tc, pd_autopilot_steps_within_bounds, 0, 3);
    tcase_add_loop_test(tc, fuzzy_steps_within_bounds, 0, 3);
    tcase_add_test(tc, altitude_and_speed_keeping);
    tcase_add_test(tc, motor_signal_passes_through);
    tcase_add_test(tc, autopilot_section_errors);
    suite_add_tcase(s, tc);
    return s;
}
