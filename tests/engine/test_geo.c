/* SPDX-License-Identifier: MIT
 * test_geo.c — WGS84 ↔ NED frames and the body rotation J(η). */
#include <math.h>

#include "../../engine/geo.h"
#include "../../engine/rng.h"
#include "../../engine/vehicle.h"
#include "../test_util.h"

#define D2R (M_PI / 180.0)

START_TEST(ned_round_trip_20km)
{
    /* origins from the equator to high latitude and across the date line */
    const double origins[][2] = {{0, 0}, {44.6, -63.6}, {59.9, 10.7}, {-33.9, 151.2},
                                 {78.2, 15.6}, {-0.1, 179.95}};
    double worst = 0;
    for (size_t o = 0; o < sizeof origins / sizeof origins[0]; o++) {
        geo_frame f;
        ck_assert_int_eq(geo_frame_init(&f, origins[o][0] * D2R, origins[o][1] * D2R, 0, NULL), SHL_OK);
        for (int i = -10; i <= 10; i++)
            for (int j = -10; j <= 10; j++)
                for (int k = 0; k < 3; k++) {
                    double ned[3] = {i * 2000.0, j * 2000.0, k * 250.0}, back[3];
                    double lat, lon, h;
                    geo_from_ned(&f, ned, &lat, &lon, &h);
                    geo_to_ned(&f, lat, lon, h, back);
                    for (int a = 0; a < 3; a++) {
                        double d = fabs(back[a] - ned[a]);
                        if (d > worst)
                            worst = d;
                    }
                }
    }
    ck_assert_msg(worst < 1e-3, "round trip error %.3g m over 20 km", worst);
}
END_TEST

START_TEST(ned_known_distances)
{
    geo_frame f;
    ck_assert_int_eq(geo_frame_init(&f, 45 * D2R, 10 * D2R, 0, NULL), SHL_OK);
    double ned[3];
    /* one arc-minute of latitude at 45°N is 1852.2 m on WGS84 */
    geo_to_ned(&f, (45 + 1.0 / 60) * D2R, 10 * D2R, 0, ned);
    ck_assert_double_eq_tol(ned[0], 1852.25, 0.5);
    ck_assert_double_eq_tol(ned[1], 0, 1e-6);
    /* east at the same latitude: ~1313.7 m per arc-minute, and the curvature drop */
    geo_to_ned(&f, 45 * D2R, (10 + 1.0 / 60) * D2R, 0, ned);
    ck_assert_double_eq_tol(ned[1], 1314.0, 2.0);
    ck_assert(ned[2] > 0.1); /* the surface falls away below the tangent plane */
}
END_TEST

START_TEST(frame_rejects_bad_origin)
{
    geo_frame f;
    shl_err e;
    ck_assert_int_eq(geo_frame_init(&f, 2.0, 0, 0, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "origin.lat");
    ck_assert_int_eq(geo_frame_init(&f, 0, NAN, 0, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "origin.lon");
}
END_TEST

START_TEST(rotation_orthonormal_and_matches_quaternion)
{
    rng r;
    rng_seed(&r, 7, 1);
    for (int n = 0; n < 1000; n++) {
        double phi = (rng_uniform(&r) * 2 - 1) * M_PI;
        double th = (rng_uniform(&r) * 2 - 1) * (M_PI / 2 - 1e-3);
        double psi = (rng_uniform(&r) * 2 - 1) * M_PI;
        double R[9], Rq[9];
        veh_rotation(phi, th, psi, R);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double d = 0;
                for (int k = 0; k < 3; k++)
                    d += R[3 * k + i] * R[3 * k + j];
                ck_assert_double_eq_tol(d, i == j ? 1.0 : 0.0, 1e-12);
            }
        double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
        ck_assert_double_eq_tol(det, 1.0, 1e-12);
        veh_state s = veh_state_at_rest(0, 0);
        veh_state_set_attitude(&s, phi, th, psi);
        veh_rotation_q(s.q, Rq);
        for (int i = 0; i < 9; i++)
            ck_assert_double_eq_tol(R[i], Rq[i], 1e-12);
    }
}
END_TEST

START_TEST(euler_rates_match_quaternion_kinematics)
{
    /* T(Θ) ω from the Euler form must equal the rate of the angles obtained by stepping
     * the quaternion: both are J(η)'s angular block. */
    double phi = 0.3, th = -0.4, psi = 1.2, w[3] = {0.05, -0.02, 0.08}, rates[3];
    veh_euler_rates(phi, th, w, rates);
    veh_state s = veh_state_at_rest(0, 0);
    veh_state_set_attitude(&s, phi, th, psi);
    double h = 1e-6, *q = s.q, q2[4];
    q2[0] = q[0] + h * 0.5 * (-q[1] * w[0] - q[2] * w[1] - q[3] * w[2]);
    q2[1] = q[1] + h * 0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]);
    q2[2] = q[2] + h * 0.5 * (q[0] * w[1] - q[1] * w[2] + q[3] * w[0]);
    q2[3] = q[3] + h * 0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]);
    double R[9];
    veh_rotation_q(q2, R);
    double phi2 = atan2(R[7], R[8]), th2 = asin(-R[6]), psi2 = atan2(R[3], R[0]);
    ck_assert_double_eq_tol((phi2 - phi) / h, rates[0], 1e-5);
    ck_assert_double_eq_tol((th2 - th) / h, rates[1], 1e-5);
    ck_assert_double_eq_tol((psi2 - psi) / h, rates[2], 1e-5);
}
END_TEST

Suite *suite_geo(void)
{
    Suite *s = suite_create("geo");
    TCase *tc = tcase_create("frames");
    tcase_add_test(tc, ned_round_trip_20km);
    tcase_add_test(tc, ned_known_distances);
    tcase_add_test(tc, frame_rejects_bad_origin);
    tcase_add_test(tc, rotation_orthonormal_and_matches_quaternion);
    tcase_add_test(tc, euler_rates_match_quaternion_kinematics);
    suite_add_tcase(s, tc);
    return s;
}
