/* SPDX-License-Identifier: MIT
 * test_agent.c — the group agent of seed 000 Fig. 2.2: the eq. 2.35 distance block and
 * the seed's experiments (Figs. 2.12–2.14) with both controllers. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/scenario.h"
#include "../test_util.h"

START_TEST(eq_2_35_picks_the_closest_adjacent_pair)
{
    const double a[4] = {10.0, 10.1, 14.0, 9.0}; /* pairs differ by 0.1, 3.9, 5 */
    ck_assert_double_eq_tol(agt_select_distance(a), 10.05, 1e-12);
    const double b[4] = {3.0, 10.0, 10.05, 10.2}; /* a spurious first reading is ignored */
    ck_assert_double_eq_tol(agt_select_distance(b), 10.025, 1e-12);
    const double c[4] = {8.0, 12.0, 12.2, 12.1}; /* ties go to the first minimum */
    ck_assert_double_eq_tol(agt_select_distance(c), 12.15, 1e-12);
}
END_TEST

typedef struct rules_set {
    fz_system *course, *depth, *distance;
} rules_set;

typedef struct mode_log {
    int seen[3];
    agt_mode last;
} mode_log;

static void log_mode(void *user, const scn_pair_sample *s)
{
    mode_log *l = user;
    l->seen[s->mode] = 1;
    l->last = s->mode;
}

static scn_pair_summary run_pair(scn_pair_kind kind, agt_controller c, mode_log *log)
{
    veh_model *m = tu_load_model("remus100");
    ctl_autopilot_def ap;
    shl_err e;
    tu_load_autopilot("remus100", m, &ap);
    rules_set r = {tu_load_rules("course"), tu_load_rules("depth"), tu_load_rules("distance")};
    scn_rules rules = {r.course, r.depth, r.distance, NULL};
    env_def ed = env_def_default();
    ed.rho_kgm3 = 1030;
    env en;
    env_init(&en, &ed, 0.02, NULL);
    scn_pair_def d = scn_pair_def_default(kind);
    d.agent.controller = c;
    scn_pair_summary S;
    ck_assert_int_eq(scn_run_pair(m, &ap, &rules, &en, &d, log ? log_mode : NULL, log, &S, &e), SHL_OK);
    free(r.course);
    free(r.depth);
    free(r.distance);
    free(m);
    return S;
}

/* seed 000 reports near-zero overshoot in adhesion; the issue asks < 5 %. */
START_TEST(adhesion_restores_distance_without_overshoot)
{
    mode_log log = {{0}, AGT_ALIGNMENT};
    scn_pair_summary S = run_pair(SCN_ADHESION, _i ? AGT_PD : AGT_FUZZY, &log);
    ck_assert_msg(S.max_overshoot_ratio < 0.05, "overshoot %.3f", S.max_overshoot_ratio);
    ck_assert_msg(isfinite(S.settling_time_s) && S.settling_time_s < 60, "settling %g", S.settling_time_s);
    ck_assert(S.min_separation_m > 5.0); /* closes by 5 m at most, never half the set distance */
    ck_assert(log.seen[AGT_ADHESION] && log.last == AGT_ALIGNMENT);
}
END_TEST

START_TEST(cohesion_closes_in_again)
{
    mode_log log = {{0}, AGT_ALIGNMENT};
    scn_pair_summary S = run_pair(SCN_COHESION, _i ? AGT_PD : AGT_FUZZY, &log);
    ck_assert_msg(S.max_overshoot_ratio < 0.05, "overshoot %.3f", S.max_overshoot_ratio);
    ck_assert_msg(isfinite(S.settling_time_s) && S.settling_time_s < 60, "settling %g", S.settling_time_s);
    ck_assert(log.seen[AGT_COHESION] && log.last == AGT_ALIGNMENT);
}
END_TEST

/* The sinusoidal neighbour (10 m, 120 s), judged against the seed's 0.5 m (the band is
 * no longer widened to 1 m). Shoal misses it, and the summary says by how much and why:
 * following the neighbour's 0.52 m/s sideways takes a 19.2° course deviation, which
 * either distance regulator gives only at about a metre of error. This suite measures
 * largest errors after the first period of 1.04 m (PD) and 0.99 m (fuzzy), rms 0.66 m and
 * 0.75 m (before the distance low-pass: 0.96 m and 1.00 m, rms 0.65 m and 0.73 m, then
 * against a 1 m band). */
START_TEST(sine_neighbour_misses_the_seed_band_and_says_why)
{
    scn_pair_summary S = run_pair(SCN_SINE, _i ? AGT_PD : AGT_FUZZY, NULL);
    ck_assert_double_eq(S.band_m, 0.5);
    ck_assert_msg(S.max_error_after_first_period_m < 1.2, "max error %g", S.max_error_after_first_period_m);
    ck_assert_msg(S.rms_distance_error_m < 0.8, "rms %g", S.rms_distance_error_m);
    ck_assert(S.min_separation_m > 8.0);
    ck_assert_double_eq_tol(S.miss_m, S.max_error_after_first_period_m - 0.5, 1e-12);
    ck_assert_double_eq_tol(S.needed_deviation_deg, atan(2 * M_PI * 10 / 120 / 1.5) * 180 / M_PI, 1e-9);
    /* the explanation holds: the regulator needs more than the band to give that deviation,
     * and about as much as the run's largest error */
    ck_assert(S.needed_error_m > 0.5);
    ck_assert_msg(fabs(S.needed_error_m - S.max_error_after_first_period_m) < 0.25, "needed %g, max %g",
                  S.needed_error_m, S.max_error_after_first_period_m);
    ck_assert(S.within_band_frac > 0.1 && S.within_band_frac < 1);
}
END_TEST

/* Rudder activity in the agent scenarios, on the fin angle the drive reached. Before the
 * distance low-pass the PD agent crossed zero 1,402 times a minute (7,009 in 300 s),
 * moved the rudder at 466 °/s on average and sat at the limit 18 % of the time; the
 * fuzzy agent in the sine scenario crossed 1,119 times a minute at 62 °/s. This suite
 * measures at most 51 crossings a minute and 17.4 °/s for the PD, 474 and 13.1 °/s for
 * the fuzzy sine (remus100 still has instant fins: see its notes; with the 0.1 s servo
 * tried, 25 and 10 °/s, 136 and 3.8 °/s). */
START_TEST(rudder_activity_is_bounded)
{
    static const scn_pair_kind kinds[3] = {SCN_ADHESION, SCN_COHESION, SCN_SINE};
    for (int k = 0; k < 3; k++) {
        scn_pair_summary S = run_pair(kinds[k], _i ? AGT_PD : AGT_FUZZY, NULL);
        /* with the fin servo (remus100: 0.1 s, 30 deg/s) the busiest is the fuzzy agent in
         * sine, 136 crossings a minute (474 with instant fins), and the PD's mean rate
         * 10.1 deg/s (17.1): bounds with room, well under the review's 1,402 and 466 */
        ck_assert_msg(S.rudder_sign_changes_per_min < 200, "kind %d: %.1f sign changes/min", k,
                      S.rudder_sign_changes_per_min);
        ck_assert_msg(S.rudder_mean_rate_dps < 15, "kind %d: mean rudder rate %.1f deg/s", k,
                      S.rudder_mean_rate_dps);
        ck_assert_msg(S.rudder_saturated_frac < 0.01, "kind %d: saturated %.3f", k, S.rudder_saturated_frac);
    }
}
END_TEST

/* Table 2.2's largest answers are the vehicle's full rudder, to the side that brings the
 * course back (positive rudder = starboard), and the track answers nothing. */
START_TEST(course_rudder_spans_the_vehicle_range)
{
    fz_system *course = tu_load_rules("course");
    const double max = 13.6 * M_PI / 180, deg = M_PI / 180;
    /* 40 deg right of the commanded course, not turning: hard to port */
    ck_assert_double_eq_tol(agt_course_rudder(course, 40 * deg, 0, 0, 2.0, max), -max, 1e-3);
    ck_assert_double_eq_tol(agt_course_rudder(course, -40 * deg, 0, 0, 2.0, max), max, 1e-3);
    ck_assert_double_eq_tol(agt_course_rudder(course, 0, 0, 0, 2.0, max), 0, 1e-9);
    /* a small error while swinging toward it fast: the lead's cell (S, NL) counter-steers */
    ck_assert(agt_course_rudder(course, 1 * deg, 0, -4 * deg, 2.0, max) > 0);
    free(course);
}
END_TEST

Suite *suite_agent(void)
{
    Suite *s = suite_create("agent");
    TCase *tc = tcase_create("seed 000 agent");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, eq_2_35_picks_the_closest_adjacent_pair);
    tcase_add_loop_test(tc, adhesion_restores_distance_without_overshoot, 0, 2);
    tcase_add_loop_test(tc, cohesion_closes_in_again, 0, 2);
    tcase_add_loop_test(tc, sine_neighbour_misses_the_seed_band_and_says_why, 0, 2);
    tcase_add_loop_test(tc, rudder_activity_is_bounded, 0, 2);
    tcase_add_test(tc, course_rudder_spans_the_vehicle_range);
    suite_add_tcase(s, tc);
    return s;
}
