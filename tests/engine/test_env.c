/* SPDX-License-Identifier: MIT
 * test_env.c — currents, the JONSWAP spectrum and the wave filter. */
#include <math.h>
#include <stdio.h>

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

/* Hs from a long record of the surface elevation at one point: 4 std(ζ) within 3 % of
 * the Hs asked for (the components carry Hs²/16 exactly; the record's finite length is
 * what remains). Orbital velocities decay with depth as e^{−k z} per component. */
START_TEST(wave_elevation_recovers_hs)
{
    env_def d = env_def_default();
    d.wave_hs_m = 1.5;
    d.wave_tp_s = 7;
    d.seed = 42;
    env e;
    ck_assert_int_eq(env_init(&e, &d, 0.1, NULL), SHL_OK);
    ck_assert_double_eq_tol(env_wave_m0(&e), 1.5 * 1.5 / 16, 1e-12);
    double s1 = 0, s2 = 0;
    long n = 0;
    for (long k = 0; k < 360000; k++) { /* 10 h */
        env_step(&e);
        double z = env_wave_elevation(&e, 0, 0);
        s1 += z;
        s2 += z * z;
        n++;
    }
    double sd = sqrt(s2 / n - (s1 / n) * (s1 / n));
    printf("env waves: Hs 1.5 m, Tp 7 s, seed 42: a 10 h record gives Hs %.4f m\n", 4 * sd);
    ck_assert_msg(fabs(4 * sd - 1.5) < 0.03 * 1.5, "Hs %.4f from the record, want 1.5", 4 * sd);
    /* the surface elevation and the orbital velocity agree: ζ's rate is the upward
     * velocity at z = 0 */
    double p0[3] = {0, 0, 0}, v[3], a[3], h = 1e-4;
    env_water_velocity(&e, 0, p0, NULL, v, a);
    double z0 = env_wave_elevation(&e, 0, 0);
    e.t_s += h;
    double z1 = env_wave_elevation(&e, 0, 0);
    e.t_s -= h;
    ck_assert_double_eq_tol(-v[2], (z1 - z0) / h, 1e-3);
}
END_TEST

/* The current acceleration is the exact derivative of the orbital velocity: the same
 * sea sampled with steps from 0.005 to 0.05 s gives the same acceleration statistics
 * (within 5 %), unlike a filter driven by white noise whose rate grows as 1/√dt. */
static void accel_stats(double dt, double depth, double *sd_a, double *sd_v)
{
    env_def d = env_def_default();
    d.wave_hs_m = 1.5;
    d.wave_tp_s = 7;
    d.seed = 3;
    env e;
    ck_assert_int_eq(env_init(&e, &d, dt, NULL), SHL_OK);
    long steps = lround(1800 / dt);
    double sa = 0, sv = 0, p[3] = {0, 0, depth}, v[3], a[3];
    for (long k = 0; k < steps; k++) {
        env_water_velocity(&e, 0, p, NULL, v, a);
        sa += a[0] * a[0] + a[2] * a[2];
        sv += v[0] * v[0] + v[2] * v[2];
        env_step(&e);
    }
    *sd_a = sqrt(sa / steps);
    *sd_v = sqrt(sv / steps);
}

START_TEST(wave_acceleration_does_not_depend_on_the_step)
{
    const double dts[3] = {0.005, 0.02, 0.05};
    for (int z = 0; z < 2; z++) {
        double depth = z ? 20 : 0, a0 = 0, v0 = 0;
        for (int i = 0; i < 3; i++) {
            double sa, sv;
            accel_stats(dts[i], depth, &sa, &sv);
            if (i == 0) {
                a0 = sa;
                v0 = sv;
                ck_assert(sa > 0.01);
            }
            printf("env waves: depth %2.0f m, dt %.3f s: acceleration std %.4f m/s², velocity std %.4f m/s\n",
                   depth, dts[i], sa, sv);
            ck_assert_msg(fabs(sa - a0) < 0.05 * a0, "depth %g dt %g: accel std %.4f vs %.4f at 0.005 s",
                          depth, dts[i], sa, a0);
            ck_assert_msg(fabs(sv - v0) < 0.05 * v0, "depth %g dt %g: velocity std %.4f vs %.4f",
                          depth, dts[i], sv, v0);
        }
        /* and the acceleration seen moving is the time derivative along the path */
        env_def d = env_def_default();
        d.wave_hs_m = 1.5;
        d.wave_tp_s = 7;
        env e;
        env_init(&e, &d, 0.02, NULL);
        double p[3] = {3, -2, depth + 1}, pd[3] = {1.5, 0.4, 0.3}, v0v[3], v1v[3], a[3], tmp[3];
        double h = 1e-5;
        env_water_velocity(&e, 0.3, p, pd, v0v, a);
        double p1[3] = {p[0] + h * pd[0], p[1] + h * pd[1], p[2] + h * pd[2]};
        env_water_velocity(&e, 0.3 + h, p1, pd, v1v, tmp);
        for (int c = 0; c < 3; c++)
            ck_assert_double_eq_tol(a[c], (v1v[c] - v0v[c]) / h, 1e-4);
    }
}
END_TEST

/* Two points 100 m apart along the waves' travel see elevations as correlated as the
 * spectrum says: ρ(r) = ∫ S(ω) cos(k(ω) r) dω / m0 with k = ω²/g, here computed from the
 * continuous JONSWAP spectrum and compared with a long record; 100 m across a
 * long-crested sea they see the same wave. */
START_TEST(vehicles_apart_see_decorrelated_waves)
{
    env_def d = env_def_default();
    d.wave_hs_m = 1.5;
    d.wave_tp_s = 7;
    d.wave_toward_rad = 0; /* toward north: x is along the travel */
    d.seed = 11;
    env e;
    ck_assert_int_eq(env_init(&e, &d, 0.1, NULL), SHL_OK);
    const double r = 100;
    double m0 = 0, c = 0, dw = 1e-4;
    for (double w = dw; w < 6; w += dw) {
        double sv = env_jonswap(1.5, 7, w);
        m0 += sv * dw;
        c += sv * cos(w * w / 9.81 * r) * dw;
    }
    double rho_theory = c / m0;
    double saa = 0, sbb = 0, sab = 0, scc = 0, sac = 0;
    for (long k = 0; k < 360000; k++) { /* 10 h */
        env_step(&e);
        double za = env_wave_elevation(&e, 0, 0), zb = env_wave_elevation(&e, r, 0);
        double zc = env_wave_elevation(&e, 0, r);
        saa += za * za;
        sbb += zb * zb;
        sab += za * zb;
        scc += zc * zc;
        sac += za * zc;
    }
    double rho = sab / sqrt(saa * sbb), rho_across = sac / sqrt(saa * scc);
    printf("env waves: 100 m apart along the travel: correlation %.3f (spectrum %.3f), across %.4f\n", rho,
           rho_theory, rho_across);
    ck_assert_msg(fabs(rho_theory) < 0.1, "theory %.3f", rho_theory);
    ck_assert_msg(fabs(rho - rho_theory) < 0.1, "100 m along: correlation %.3f, theory %.3f", rho,
                  rho_theory);
    ck_assert_msg(fabs(rho - env_wave_correlation(&e, r, 0)) < 0.02, "record %.3f vs components %.3f",
                  rho, env_wave_correlation(&e, r, 0));
    ck_assert_msg(rho_across > 0.999, "across: %.4f", rho_across);
    /* finite depth: with a floor at 10 m the same periods are shorter waves */
    env_def f = d;
    f.floor_m = 10;
    env ef;
    ck_assert_int_eq(env_init(&ef, &f, 0.1, NULL), SHL_OK);
    for (int i = 0; i < ef.n_waves; i++) {
        ck_assert(ef.wk[i] > e.wk[i]);
        double k = ef.wk[i];
        ck_assert_double_eq_tol(ef.ww[i] * ef.ww[i], 9.81 * k * tanh(k * 10), 1e-9);
    }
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
        ck_assert(env_wave_elevation(&a, 5, 5) == env_wave_elevation(&b, 5, 5));
        differs |= env_wave_elevation(&a, 5, 5) != env_wave_elevation(&c, 5, 5);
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
    double p50[3] = {0, 0, 50}, pd[3] = {0, 0, 1.0}, p500[3] = {0, 0, 500};
    env_water_velocity(&e, 0, p50, pd, v, a);
    ck_assert_double_eq_tol(v[0], 0.5, 1e-12);
    ck_assert_double_eq_tol(v[1], 0.1, 1e-12);
    ck_assert_double_eq_tol(a[0], -0.01, 1e-12); /* shear × ż */
    env_water_velocity(&e, 0, p500, NULL, v, a);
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
    tcase_add_test(tc, wave_elevation_recovers_hs);
    tcase_add_test(tc, wave_acceleration_does_not_depend_on_the_step);
    tcase_add_test(tc, vehicles_apart_see_decorrelated_waves);
    tcase_add_test(tc, waves_deterministic_per_seed);
    tcase_add_test(tc, layered_current_interpolates_in_depth);
    tcase_add_test(tc, env_rejects_bad_input);
    tcase_add_test(tc, jonswap_from_wind_is_plausible);
    suite_add_tcase(s, tc);
    return s;
}
