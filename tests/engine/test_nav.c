/* SPDX-License-Identifier: MIT
 * test_nav.c — the navigation estimate: dead-reckoning drift, consistency of its
 * variance, GNSS and acoustic fixes, water-track drift in a current and the model aid. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "../../engine/nav.h"
#include "../test_util.h"

/* Flies north at 1.5 m/s over the ground for T seconds; returns the final error. */
static double fly(nav_def d, double T, double cur_e, double alt, double fix_every, nav_state *out)
{
    nav_state s;
    ck_assert_int_eq(nav_init(&s, &d, 0, 0, 10, NULL), SHL_OK);
    double x = 0, y = 0, dt = 0.1, next_fix = fix_every;
    for (double t = 0; t < T; t += dt) {
        /* the vehicle crabs to hold north against an eastward current: through the water
         * it heads a little west of north */
        double wn = 1.5, we = -cur_e;
        nav_predict(&d, &s, 1.5, 0, wn, we, atan2(we, wn), alt, 10, dt);
        x += 1.5 * dt;
        (void)y;
        if (fix_every > 0 && t >= next_fix) {
            nav_fix(&d, &s, x, y, d.acoustic_sigma_m);
            next_fix += fix_every;
        }
    }
    if (out)
        *out = s;
    return nav_error(&s, x, y);
}

START_TEST(dead_reckoning_drift_is_a_fraction_of_distance)
{
    nav_def d = nav_def_default();
    int within = 0;
    double worst = 0;
    for (int seed = 1; seed <= 20; seed++) {
        d.seed = (uint64_t)seed;
        nav_state s;
        double err = fly(d, 3600, 0, 10, 0, &s);
        worst = fmax(worst, err / 5400);
        within += err <= 3 * sqrt(s.P);
    }
    /* DVL-aided dead reckoning of this grade drifts well under 2 % of distance run */
    ck_assert_msg(worst < 0.02, "worst drift %.3f %% of distance", 100 * worst);
    /* and the filter's variance covers the error it makes */
    ck_assert_msg(within >= 18, "only %d of 20 runs inside 3σ", within);
}
END_TEST

START_TEST(fixes_bound_the_error)
{
    nav_def d = nav_def_default();
    nav_state s;
    double err = fly(d, 3600, 0, 10, 120, &s);
    ck_assert_msg(err < 4 * d.acoustic_sigma_m + 2, "error %.2f m with a fix every 2 min", err);
    ck_assert(s.fixes >= 29);
}
END_TEST

START_TEST(water_track_drifts_with_current_unless_model_aided)
{
    nav_def d = nav_def_default();
    /* 60 m above the floor, no bottom lock, 0.3 m/s cross current: water-track alone
     * drifts at the current's speed */
    double plain = fly(d, 600, 0.3, 60, 0, NULL);
    ck_assert_msg(plain > 0.25 * 600 * 0.8, "water-track drift %.1f m", plain);
    /* with fixes every 2 min and the model aid the current is learned */
    d.model_aided = 1;
    nav_state s;
    double aided = fly(d, 1800, 0.3, 60, 120, &s);
    ck_assert_msg(aided < 10, "model-aided error %.1f m", aided);
    ck_assert_double_eq_tol(s.cur_e, 0.3, 0.1);
    /* without the aid, the same fixes leave a saw-tooth of up to 0.3 m/s × 120 s */
    d.model_aided = 0;
    double unaided = fly(d, 1800 - 60, 0.3, 60, 120, NULL);
    ck_assert_msg(unaided > 2 * aided, "unaided %.1f vs aided %.1f", unaided, aided);
}
END_TEST

START_TEST(deterministic_and_checked)
{
    nav_def d = nav_def_default();
    d.seed = 5;
    double a = fly(d, 300, 0.1, 10, 0, NULL), b = fly(d, 300, 0.1, 10, 0, NULL);
    ck_assert(a == b);
    d.gnss_sigma_m = 0;
    nav_state s;
    shl_err e;
    ck_assert_int_eq(nav_init(&s, &d, 0, 0, 0, &e), SHL_EINVAL);
}
END_TEST

/* |a − b| in units of the last place of b */
static double ulps(double a, double b)
{
    if (a == b)
        return 0;
    return fabs(a - b) / (nextafter(fabs(b), INFINITY) - fabs(b));
}

/* The filter's normals come four lanes at a time with the engine's own log and cos:
 * the same Box–Muller on the same uniforms, so equal to rng_normal's to rounding, and
 * the stream is left where rng_normal would leave it. */
START_TEST(vector_normals_are_box_muller_to_rounding)
{
    rng a, b;
    rng_seed(&a, 11, 0x9a7);
    rng_seed(&b, 11, 0x9a7);
    int n = 0, same = 0;
    double worst = 0, sum = 0, sq = 0;
    for (int blk = 0; blk < 25000; blk++) {
        double v[8];
        rng_normals(&a, v, 8);
        for (int i = 0; i < 8; i++, n++) {
            double w = rng_normal(&b), u = ulps(v[i], w);
            worst = fmax(worst, u);
            same += u == 0;
            sum += v[i];
            sq += v[i] * v[i];
        }
    }
    /* 3 ulp at most against glibc 2.36's FMA build; a libm built otherwise may round
     * its own last bit the other way */
    ck_assert_msg(worst <= 4, "a vector normal is %.1f ulp from rng_normal's", worst);
    ck_assert_msg(same > 0.85 * n, "only %d of %d normals bit for bit", same, n);
    ck_assert(rng_next(&a) == rng_next(&b));
    ck_assert(fabs(sum / n) < 0.01 && fabs(sq / n - 1) < 0.01);
    printf("rng_normals: %d of %d bit for bit with rng_normal, the rest within %.0f ulp\n", same, n, worst);
}
END_TEST

Suite *suite_nav(void)
{
    Suite *s = suite_create("nav");
    TCase *tc = tcase_create("navigation");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, dead_reckoning_drift_is_a_fraction_of_distance);
    tcase_add_test(tc, fixes_bound_the_error);
    tcase_add_test(tc, water_track_drifts_with_current_unless_model_aided);
    tcase_add_test(tc, deterministic_and_checked);
    tcase_add_test(tc, vector_normals_are_box_muller_to_rounding);
    suite_add_tcase(s, tc);
    return s;
}
