/* SPDX-License-Identifier: MIT
 * test_sim.c — the manoeuvre runner and its figures. */
#include <math.h>
#include <stdlib.h>

#include "../../engine/sim.h"
#include "../test_util.h"

static sim_summary run(veh_model *m, sim_def d, env_def ed)
{
    env en;
    ck_assert_int_eq(env_init(&en, &ed, d.dt_s, NULL), SHL_OK);
    sim_summary S;
    shl_err e;
    ck_assert_msg(sim_run(m, &en, &d, NULL, NULL, &S, &e) == SHL_OK, "%s", e.msg);
    return S;
}

START_TEST(turning_circle_figures_consistent)
{
    veh_model *m = tu_load_model("remus100-pvs");
    sim_def d = sim_def_default();
    d.rpm = 1525;
    d.rudder_rad = 15 * M_PI / 180;
    d.duration_s = 500;
    env_def ed = env_def_default();
    ed.rho_kgm3 = 1026;
    sim_summary S = run(m, d, ed);
    ck_assert(isfinite(S.turning_diameter_m));
    /* kinematics of a steady circle: D = 2 U / r */
    double D_kin = 2 * S.steady_speed_mps / (fabs(S.steady_yaw_rate_dps) * M_PI / 180);
    ck_assert_msg(fabs(S.turning_diameter_m - D_kin) < 0.01 * D_kin, "fit %.3f vs 2U/r %.3f",
                  S.turning_diameter_m, D_kin);
    /* ITTC geometry: tactical diameter about the steady diameter, advance and transfer
     * within it */
    ck_assert(S.tactical_diameter_m > 0.8 * S.turning_diameter_m &&
              S.tactical_diameter_m < 1.3 * S.turning_diameter_m);
    ck_assert(S.advance_m > 0 && S.transfer_m > 0 && S.transfer_m < S.tactical_diameter_m);
    ck_assert(S.speed_loss_ratio > 0.5 && S.speed_loss_ratio <= 1.0);
    ck_assert(S.steady_yaw_rate_dps > 0);
    free(m);
}
END_TEST

START_TEST(turning_diameters_mirror)
{
    veh_model *m = tu_load_model("scanner");
    sim_def d = sim_def_default();
    d.rpm = 1000;
    d.duration_s = 300;
    env_def ed = env_def_default();
    d.rudder_rad = 0.1;
    sim_summary a = run(m, d, ed);
    d.rudder_rad = -0.1;
    sim_summary b = run(m, d, ed);
    ck_assert(isfinite(a.turning_diameter_m));
    ck_assert_double_eq_tol(a.turning_diameter_m, b.turning_diameter_m, 1e-9 * a.turning_diameter_m);
    ck_assert_double_eq_tol(a.steady_yaw_rate_dps, -b.steady_yaw_rate_dps, 1e-12);
    ck_assert_double_eq_tol(a.steady_roll_deg, -b.steady_roll_deg, 1e-12);
    ck_assert_double_eq_tol(a.advance_m, b.advance_m, 1e-9);
    ck_assert_double_eq_tol(a.transfer_m, b.transfer_m, 1e-9);
    free(m);
}
END_TEST

START_TEST(zigzag_overshoots)
{
    veh_model *m = tu_load_model("remus100-pvs");
    sim_def d = sim_def_default();
    d.rpm = 1525;
    d.zigzag = 1;
    d.zz_rudder_rad = d.zz_switch_rad = 15 * M_PI / 180;
    d.duration_s = 300;
    env_def ed = env_def_default();
    ed.rho_kgm3 = 1026;
    sim_summary S = run(m, d, ed);
    ck_assert(isfinite(S.first_overshoot_deg) && isfinite(S.second_overshoot_deg));
    ck_assert(S.first_overshoot_deg > 0 && S.first_overshoot_deg < 30);
    ck_assert(S.second_overshoot_deg > 0 && S.second_overshoot_deg < 30);
    ck_assert(S.initial_turning_time_s > 0);
    ck_assert(isnan(S.turning_diameter_m));
    free(m);
}
END_TEST

START_TEST(turn_in_current_measured_through_water)
{
    /* In a uniform current the ground track drifts but the circle through the water is
     * the still-water one. */
    veh_model *m = tu_load_model("remus100-pvs");
    sim_def d = sim_def_default();
    d.rpm = 1525;
    d.rudder_rad = 15 * M_PI / 180;
    d.duration_s = 500;
    env_def ed = env_def_default();
    ed.rho_kgm3 = 1026;
    sim_summary still = run(m, d, ed);
    ed.n_layers = 1;
    ed.layers[0].speed_mps = 0.4;
    ed.layers[0].toward_rad = 1.0;
    sim_summary cur = run(m, d, ed);
    ck_assert_double_eq_tol(cur.turning_diameter_m, still.turning_diameter_m,
                            0.02 * still.turning_diameter_m);
    free(m);
}
END_TEST

/* Reference figures from running Fossen's Python Vehicle Simulator itself (remus100.py at
 * commit 7e1db8e with its gnc.py helpers, semi-implicit Euler at h = 0.02 s, from rest,
 * 1525 rpm, rudder held from t = 100 s, steady window 300–400 s), 2026-12-13. Steady
 * states do not depend on the integrator, so Shoal's RK4 must land on them. */
START_TEST(turning_circles_match_the_python_vehicle_simulator)
{
    static const struct {
        double rudder_deg, r_dps, D_m, U_mps, roll_deg, tactical_m;
    } ref[] = {
        {5, 3.609, 80.73, 2.5443, 1.96, 80.64},
        {10, 5.894, 49.11, 2.5283, 2.54, 49.01},
        {15, 7.767, 36.92, 2.5067, 3.01, 36.82},
    };
    veh_model *m = tu_load_model("remus100-pvs");
    env_def ed = env_def_default();
    ed.rho_kgm3 = 1026;
    for (int i = 0; i < 3; i++) {
        sim_def d = sim_def_default();
        d.rpm = 1525;
        d.rudder_rad = ref[i].rudder_deg * M_PI / 180;
        sim_summary S = run(m, d, ed);
        ck_assert_double_eq_tol(S.steady_yaw_rate_dps, ref[i].r_dps, 0.002 * ref[i].r_dps);
        ck_assert_double_eq_tol(S.turning_diameter_m, ref[i].D_m, 0.002 * ref[i].D_m);
        ck_assert_double_eq_tol(S.tactical_diameter_m, ref[i].tactical_m, 0.003 * ref[i].tactical_m);
        ck_assert_double_eq_tol(S.steady_speed_mps, ref[i].U_mps, 0.001 * ref[i].U_mps);
        ck_assert_double_eq_tol(S.steady_roll_deg, ref[i].roll_deg, 0.02);
        ck_assert_double_eq_tol(S.approach_speed_mps, 2.5536, 0.0005);
    }
    free(m);
}
END_TEST

START_TEST(sim_rejects_bad_def)
{
    veh_model *m = tu_load_model("scanner");
    env en;
    env_def ed = env_def_default();
    env_init(&en, &ed, 0.02, NULL);
    sim_def d = sim_def_default();
    d.execute_s = 500;
    d.duration_s = 400;
    sim_summary S;
    shl_err e;
    ck_assert_int_eq(sim_run(m, &en, &d, NULL, NULL, &S, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "execute-at");
    d = sim_def_default();
    d.dt_s = 0;
    ck_assert_int_eq(sim_run(m, &en, &d, NULL, NULL, &S, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "dt");
    free(m);
}
END_TEST

/* A set point the shaft cannot follow is reported: the scanner's 3 N·m motor tops out
 * near 1,168 rpm (its file says so), and remus100's shaft stops at 2,000 rpm. */
START_TEST(unreachable_rpm_is_reported)
{
    veh_model *sc = tu_load_model("scanner"), *rm = tu_load_model("remus100");
    env_def ed = env_def_default();
    sim_def d = sim_def_default();
    d.duration_s = 250;
    d.rpm = 1500;
    sim_summary S = run(sc, d, ed);
    ck_assert_int_eq(S.rpm_reached, 0);
    ck_assert_msg(fabs(S.steady_rpm - 1168) < 10, "scanner shaft %.1f rpm", S.steady_rpm);
    d.rpm = 1000;
    S = run(sc, d, ed);
    ck_assert_int_eq(S.rpm_reached, 1);
    ck_assert_double_eq_tol(S.steady_rpm, 1000, 5);
    d.rpm = 2500;
    ed.rho_kgm3 = 1030;
    S = run(rm, d, ed);
    ck_assert_int_eq(S.rpm_reached, 0);
    ck_assert_double_eq_tol(S.steady_rpm, 2000, 1);
    d.mode = VEH_CMD_MOTOR;
    d.throttle = 1;
    S = run(sc, d, env_def_default());
    ck_assert_int_eq(S.rpm_reached, -1);
    free(sc);
    free(rm);
}
END_TEST

/* remus100 is open-loop unstable in yaw and pitch: with the fins at zero it turns about
 * −6.1 °/s and runs at 1.40 m/s; with the autopilot holding depth and heading it runs
 * straight at the sea trial's 1.51 m/s, and turns on a steady circle with the rudder
 * held and the depth kept. */
START_TEST(autopilot_holds_depth_for_an_unstable_vehicle)
{
    veh_model *m = tu_load_model("remus100");
    ctl_autopilot_def ap;
    tu_load_autopilot("remus100", m, &ap);
    env_def ed = env_def_default();
    ed.rho_kgm3 = 1030;
    sim_def d = sim_def_default();
    d.rpm = 1500;
    sim_summary open = run(m, d, ed);
    ck_assert_msg(fabs(open.steady_yaw_rate_dps + 6.12) < 0.2, "open loop %.3f deg/s", open.steady_yaw_rate_dps);
    ck_assert_msg(fabs(open.steady_speed_mps - 1.40) < 0.01, "open loop %.4f m/s", open.steady_speed_mps);
    d.ap = &ap;
    d.hold_depth = d.hold_heading = 1;
    sim_summary held = run(m, d, ed);
    ck_assert_msg(fabs(held.steady_speed_mps - 1.51) < 0.005, "held %.4f m/s", held.steady_speed_mps);
    ck_assert(fabs(held.steady_yaw_rate_dps) < 0.01);
    ck_assert(fabs(held.final_depth_m - d.depth_m) < 0.01);
    d.rudder_rad = 4 * M_PI / 180;
    sim_summary turn = run(m, d, ed);
    ck_assert_msg(fabs(turn.steady_yaw_rate_dps - 8.95) < 0.05, "turn %.3f deg/s", turn.steady_yaw_rate_dps);
    ck_assert_msg(fabs(turn.turning_diameter_m - 17.52) < 0.1, "turn %.3f m", turn.turning_diameter_m);
    ck_assert(fabs(turn.final_depth_m - d.depth_m) < 0.01);
    /* without the autopilot to hold it, asking for a hold is refused */
    d.ap = NULL;
    env en;
    env_init(&en, &ed, d.dt_s, NULL);
    sim_summary S;
    shl_err e;
    ck_assert_int_eq(sim_run(m, &en, &d, NULL, NULL, &S, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "autopilot");
    free(m);
}
END_TEST

Suite *suite_sim(void)
{
    Suite *s = suite_create("sim");
    TCase *tc = tcase_create("manoeuvres");
    tcase_set_timeout(tc, 180);
    tcase_add_test(tc, turning_circle_figures_consistent);
    tcase_add_test(tc, turning_diameters_mirror);
    tcase_add_test(tc, zigzag_overshoots);
    tcase_add_test(tc, turn_in_current_measured_through_water);
    tcase_add_test(tc, turning_circles_match_the_python_vehicle_simulator);
    tcase_add_test(tc, sim_rejects_bad_def);
    tcase_add_test(tc, unreachable_rpm_is_reported);
    tcase_add_test(tc, autopilot_holds_depth_for_an_unstable_vehicle);
    suite_add_tcase(s, tc);
    return s;
}
