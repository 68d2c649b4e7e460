/* SPDX-License-Identifier: MIT
 * test_env.c — currents, the JONSWAP spectrum and the wave filter. */
#include <math.h>

#include "../../engine/env.h"
#include "../test_util.h"

START_TEST(jonswap_m0_is_hs_squared_over_16)
{
    const double hs = 2.0, tp = 8.0;
    double m0 = 0, dw = 0.0005;
    for (double w = dw; w < 20; w += dw)
        m0 += env_jonswap(hs, tp, w) * dw;
    ck_assert_double_eq_tol(m0, hs * hs / 16, 0.03 * hs * hs / 16);
    /* the peak sits at ω_p = 2π / Tp */
    double best = 0, wbest = 0;
    for (double w = 0.3; w < 2; w += 0.0005) {
        double sv = env_jonswap(hs, tp, w);
        if (sv > best) {
            best = sv;
            wbest = w;
        }
    }
    ck_assert_double_eq_tol(wbest, 2 * M_PI / tp, 0.002);
}
END_TEST

START_TEST(wave_filter_elevation_statistics)
{
    env_def d = env_def_default();
    d.wave_hs_m = 1.5;
    d.wave_tp_s = 7;
    d.seed = 42;
    env e;
    ck_assert_int_eq(env_init(&e, &d, 0.02, NULL), SHL_OK);
    double s2 = 0;
    long n = 0;
    for (long k = 0; k < 2000000; k++) { /* 40000 s */
        env_step(&e);
        if (k > 10000) {
            double z = env_wave_elevation(&e);
            s2 += z * z;
            n++;
        }
    }
    double sd = sqrt(s2 / n);
    ck_assert_msg(fabs(sd - 1.5 / 4) < 0.1 * 1.5 / 4, "std %.4f, want Hs/4 = %.4f", sd, 1.5 / 4);
    /* orbital velocities decay with depth as e^{-kz} */
    double v0[3], v30[3], a[3];
    env_water_velocity(&e, 0, 0, v0, a);
    env_water_velocity(&e, 30, 0, v30, a);
    double k = pow(2 * M_PI / 7, 2) / 9.81;
    if (fabs(v0[0]) > 1e-6)
        ck_assert_double_eq_tol(v30[0] / v0[0], exp(-k * 30), 1e-9);
}
END_TEST

START_TEST(waves_deterministic_per_seed)
{
    env_def d = env_def_default();
    d.wave_hs_m = 1;
    d.wave_tp_s = 6;
    d.seed = 5;
    env a, b, c;
    env_init(&a, &d, 0.02, NULL);
    env_init(&b, &d, 0.02, NULL);
    d.seed = 6;
    env_init(&c, &d, 0.02, NULL);
    int differs = 0;
    for (int k = 0; k < 1000; k++) {
        env_step(&a);
        env_step(&b);
        env_step(&c);
        ck_assert(env_wave_elevation(&a) == env_wave_elevation(&b));
        differs |= env_wave_elevation(&a) != env_wave_elevation(&c);
    }
    ck_assert(differs);
}
END_TEST

START_TEST(layered_current_interpolates_in_depth)
{
    env_def d = env_def_default();
    d.n_layers = 2;
    d.layers[0] = (env_layer){.depth_m = 0, .speed_mps = 1.0, .toward_rad = 0};
    d.layers[1] = (env_layer){.depth_m = 100, .speed_mps = 0.2, .toward_rad = M_PI / 2};
    env e;
    ck_assert_int_eq(env_init(&e, &d, 0.02, NULL), SHL_OK);
    double v[3], a[3];
    env_water_velocity(&e, 50, 1.0, v, a);
    ck_assert_double_eq_tol(v[0], 0.5, 1e-12);
    ck_assert_double_eq_tol(v[1], 0.1, 1e-12);
    ck_assert_double_eq_tol(a[0], -0.01, 1e-12); /* shear × ż */
    env_water_velocity(&e, 500, 0, v, a);
    ck_assert_double_eq_tol(v[1], 0.2, 1e-12);
    ck_assert_double_eq_tol(v[0], 0.2 * cos(M_PI / 2), 1e-12);
}
END_TEST

START_TEST(env_rejects_bad_input)
{
    env_def d = env_def_default();
    env e;
    shl_err err;
    d.n_layers = 2;
    d.layers[0].depth_m = 10;
    d.layers[1].depth_m = 5;
    ck_assert_int_eq(env_init(&e, &d, 0.02, &err), SHL_EINVAL);
    ck_assert_str_eq(err.field, "current");
    d = env_def_default();
    d.wave_hs_m = 2;
    d.wave_tp_s = 0;
    ck_assert_int_eq(env_init(&e, &d, 0.02, &err), SHL_EINVAL);
    ck_assert_str_eq(err.field, "waves.tp_s");
    d = env_def_default();
    d.rho_kgm3 = NAN;
    ck_assert_int_eq(env_init(&e, &d, 0.02, &err), SHL_EINVAL);
    ck_assert_str_eq(err.field, "rho_kgm3");
}
END_TEST

START_TEST(jonswap_from_wind_is_plausible)
{
    double hs, tp;
    env_jonswap_from_wind(10, 100e3, &hs, &tp);
    /* fetch-limited 10 m/s over 100 km: Hs ≈ 1.6 m, Tp ≈ 5.5 s */
    ck_assert(hs > 1.2 && hs < 2.2);
    ck_assert(tp > 4.5 && tp < 6.5);
}
END_TEST

Suite *suite_env(void)
{
    Suite *s = suite_create("env");
    TCase *tc = tcase_create("environment");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, jonswap_m0_is_hs_squared_over_16);
    tcase_add_test(tc, wave_filter_elevation_statistics);
    tcase_add_test(tc, waves_deterministic_per_seed);
    tcase_add_test(tc, layered_current_interpolates_in_depth);
    tcase_add_test(tc, env_rejects_bad_input);
    tcase_add_test(tc, jonswap_from_wind_is_plausible);
    suite_add_tcase(s, tc);
    return s;
}
