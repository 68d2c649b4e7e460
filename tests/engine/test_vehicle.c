/* SPDX-License-Identifier: MIT
 * test_vehicle.c — the 6-DOF model: mass matrix, added mass, energy, rest, thrust =
 * drag, mirror symmetry, propeller branches, drives and the sea floor. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/linalg.h"
#include "../../engine/rng.h"
#include "../test_util.h"

static const char *const vehicles[] = {"remus100", "remus100-pvs", "scanner"};

static env still_water(double rho, double dt)
{
    env e;
    env_def d = env_def_default();
    d.rho_kgm3 = rho;
    ck_assert_int_eq(env_init(&e, &d, dt, NULL), SHL_OK);
    return e;
}

START_TEST(mass_matrix_symmetric_positive_definite)
{
    veh_model *m = tu_load_model(vehicles[_i]);
    ck_assert(lin_mat6_asymmetry(m->M) < 1e-12);
    double inv[36];
    ck_assert_int_eq(lin_mat6_spd_inverse(m->M, inv), 0);
    /* M M⁻¹ = I */
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            double s = 0;
            for (int k = 0; k < 6; k++)
                s += m->M[6 * i + k] * inv[6 * k + j];
            ck_assert_double_eq_tol(s, i == j ? 1.0 : 0.0, 1e-10);
        }
    /* positive definite: xᵀ M x > 0 for random x */
    rng r;
    rng_seed(&r, 3, 0);
    for (int n = 0; n < 200; n++) {
        double x[6];
        for (int i = 0; i < 6; i++)
            x[i] = rng_normal(&r);
        ck_assert(veh_kinetic_energy(m, x) > 0);
    }
    free(m);
}
END_TEST

START_TEST(lamb_added_mass_matches_mss)
{
    /* Fossen's remus100 (VEHICLE-DATA.md §2.3): MA = diag(0.83891, 29.4376, 29.4376,
     * 0.033605, 3.42621, 3.42621), M diagonal (31.868, 60.467, 60.467, 0.15803, 7.46639,
     * 7.45398) and M_RB[0][4] = m z_g = 0.6206. */
    veh_model *m = tu_load_model("remus100-pvs");
    const double ma[6] = {0.83891, 29.4376, 29.4376, 0.033605, 3.42621, 3.42621};
    const double md[6] = {31.868, 60.467, 60.467, 0.15803, 7.46639, 7.45398};
    for (int i = 0; i < 6; i++) {
        ck_assert_double_eq_tol(m->MA[7 * i], ma[i], 2e-4 * ma[i]);
        ck_assert_double_eq_tol(m->M[7 * i], md[i], 2e-4 * md[i]);
    }
    ck_assert_double_eq_tol(m->def.mass_kg, 31.029, 1e-3);
    ck_assert_double_eq_tol(m->MRB[4], 0.6206, 1e-3);
    ck_assert_double_eq_tol(m->MRB[6 + 3], -0.6206, 1e-3);
    free(m);
}
END_TEST

START_TEST(equivalent_ellipsoid_keeps_volume_and_inertia)
{
    /* seed 001 §3.1.2: same volume and transverse inertia per unit mass as the cylinder */
    double L = 1.6, d = 0.2, a, b;
    veh_equivalent_ellipsoid(L, d, &a, &b);
    double r = d / 2;
    ck_assert_double_eq_tol(4.0 / 3.0 * a * b * b, r * r * L, 1e-12);
    ck_assert_double_eq_tol((a * a + b * b) / 5, (3 * r * r + L * L) / 12, 1e-12);
    ck_assert(a > b);
    double k1, k2, kp;
    veh_lamb_factors(a, b, &k1, &k2, &kp);
    ck_assert(k1 > 0 && k1 < 0.5 && k2 > 0.5 && k2 < 1 && kp > 0 && kp < 1);
}
END_TEST

/* A free body in an ideal fluid: full symmetric added mass with couplings, no damping,
 * no restoring, no thrust. ½ νᵀ M ν must be conserved (C is skew-symmetric). */
START_TEST(energy_conserved_without_damping)
{
    veh_def d = veh_def_default();
    snprintf(d.name, sizeof d.name, "ideal");
    d.length_m = 2;
    d.diameter_m = 0.3;
    d.mass_kg = 100;
    d.r_g_m[0] = 0.05;
    d.r_g_m[2] = 0.03;
    d.inertia_cg[0] = 2;
    d.inertia_cg[4] = 30;
    d.inertia_cg[8] = 32;
    d.inertia_cg[2] = d.inertia_cg[6] = 0.5;
    d.added_mass_given = 1;
    const double diag[6] = {5, 80, 90, 0.3, 20, 22};
    for (int i = 0; i < 6; i++)
        d.added_mass[7 * i] = diag[i];
    d.added_mass[6 * 1 + 5] = d.added_mass[6 * 5 + 1] = 3.0;
    d.added_mass[6 * 2 + 4] = d.added_mass[6 * 4 + 2] = -2.5;
    d.weight_N = d.buoyancy_N = 0; /* g(η) = 0 */
    veh_model *m = malloc(sizeof *m);
    shl_err e;
    ck_assert_msg(veh_model_init(m, &d, &e) == SHL_OK, "%s", e.msg);
    m->W = m->B = 0;
    env en = still_water(1025, 0.02);
    veh_state s = veh_state_at_rest(500, 0);
    const double nu0[6] = {1.5, 0.3, -0.2, 0.4, 0.1, -0.25};
    memcpy(s.nu, nu0, sizeof nu0);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    double E0 = veh_kinetic_energy(m, s.nu), worst = 0;
    for (int k = 0; k < 5000; k++) {
        veh_step(m, &en, &c, 0.02, &s);
        double rel = fabs(veh_kinetic_energy(m, s.nu) - E0) / E0;
        if (rel > worst)
            worst = rel;
    }
    ck_assert_msg(worst < 1e-6, "energy drift %.3g over 100 s", worst);
    free(m);
}
END_TEST

/* Every shipped file gives its fins a servo, and the step enforces it whatever commands
 * them: a hard-over reversal moves no faster than the rate limit, the first step no
 * further than the lag allows, and the fin is at the other stop within the reversal
 * time (veh_drive_reversal_s) plus three lag constants. */
START_TEST(fin_drives_lag_and_rate_limit_in_every_file)
{
    veh_model *m = tu_load_model(vehicles[_i]);
    env en = still_water(m->def.rho_kgm3, 0.02);
    veh_state s = veh_state_at_rest(20, 0);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    c.mode = VEH_CMD_RPM;
    const double dt = 0.02;
    double reached[VEH_N_CHANNELS] = {NAN, NAN};
    for (int ch = 0; ch < VEH_N_CHANNELS; ch++) {
        const veh_drive_def *dr = &m->def.drive[ch];
        ck_assert_msg(dr->tau_s > 0, "%s: channel %d has no servo lag", vehicles[_i], ch);
        s.delta[ch] = -dr->max_rad;
        c.delta_rad[ch] = dr->max_rad;
    }
    for (int k = 1; k <= 200; k++) {
        double before[VEH_N_CHANNELS] = {s.delta[0], s.delta[1]};
        veh_step(m, &en, &c, dt, &s);
        for (int ch = 0; ch < VEH_N_CHANNELS; ch++) {
            const veh_drive_def *dr = &m->def.drive[ch];
            double moved = s.delta[ch] - before[ch];
            if (dr->rate_radps > 0)
                ck_assert_msg(moved <= dr->rate_radps * dt + 1e-12, "%s: %.4f rad in a step", vehicles[_i], moved);
            if (k == 1)
                ck_assert(moved <= 2 * dr->max_rad * (1 - exp(-dt / dr->tau_s)) + 1e-12);
            if (isnan(reached[ch]) && s.delta[ch] >= dr->max_rad * 0.95)
                reached[ch] = k * dt;
        }
    }
    for (int ch = 0; ch < VEH_N_CHANNELS; ch++) {
        const veh_drive_def *dr = &m->def.drive[ch];
        ck_assert_msg(reached[ch] <= veh_drive_reversal_s(m, ch) + 3 * dr->tau_s, "%s: at the stop after %.2f s",
                      vehicles[_i], reached[ch]);
        ck_assert_double_eq_tol(s.delta[ch], dr->max_rad, 1e-6);
    }
    free(m);
}
END_TEST

START_TEST(neutral_vehicle_at_rest_stays_at_rest)
{
    veh_model *m = tu_load_model(_i == 0 ? "remus100-pvs" : "scanner");
    env en = still_water(m->def.rho_kgm3, 0.02);
    veh_state s = veh_state_at_rest(30, 0.7);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    for (int k = 0; k < 5000; k++)
        veh_step(m, &en, &c, 0.02, &s);
    for (int i = 0; i < 6; i++)
        ck_assert_double_eq_tol(s.nu[i], 0, 1e-12);
    ck_assert_double_eq_tol(s.eta[0], 0, 1e-9);
    ck_assert_double_eq_tol(s.eta[1], 0, 1e-9);
    ck_assert_double_eq_tol(s.eta[2], 30, 1e-9);
    ck_assert_double_eq_tol(s.eta[5], 0.7, 1e-12);
    free(m);
}
END_TEST

static void run_straight(const veh_model *m, env *en, double rpm, double secs, veh_state *s)
{
    veh_cmd c;
    memset(&c, 0, sizeof c);
    c.mode = VEH_CMD_RPM;
    c.rpm = rpm;
    *s = veh_state_at_rest(50, 0);
    for (long k = 0; k < lround(secs / 0.02); k++)
        veh_step(m, en, &c, 0.02, s);
}

START_TEST(straight_run_thrust_equals_drag)
{
    /* Vehicles without propeller torque run dead straight; at steady speed the surge
     * force of the propeller balances the hull and fin drag and u̇ → 0. */
    veh_model *m = tu_load_model(_i == 0 ? "remus100-pvs" : "scanner");
    m->def.prop.roll_factor = 0;
    env en = still_water(m->def.rho_kgm3, 0.02);
    veh_state s;
    run_straight(m, &en, 1200, 300, &s);
    veh_loads L;
    double acc[6];
    veh_eval(m, &en, &s, &L, acc);
    double thrust = L.prop[0];
    double drag = -(L.hull[0] + L.fins[0]);
    ck_assert(thrust > 1);
    ck_assert_msg(fabs(thrust - drag) < 1e-6 * thrust, "thrust %.9g drag %.9g", thrust, drag);
    ck_assert_double_eq_tol(acc[0], 0, 1e-9);
    ck_assert_double_eq_tol(s.nu[1], 0, 1e-12);
    ck_assert_double_eq_tol(s.eta[1], 0, 1e-9);
    free(m);
}
END_TEST

START_TEST(remus100_straight_speed_is_sea_trial)
{
    /* Propulsion tuned so that straight, level flight at 1500 rpm balances at the sea-trial
     * 1.51 m/s: evaluate the surge balance at that equilibrium. (Open loop the vehicle
     * does not stay there: Prestero's coefficients are unstable in yaw and pitch without
     * an autopilot, see the vehicle file.) */
    veh_model *m = tu_load_model("remus100");
    env en = still_water(1030, 0.02);
    veh_state s = veh_state_at_rest(50, 0);
    s.nu[0] = 1.51;
    s.omega_radps = 1500 * 2 * M_PI / 60;
    veh_loads L;
    double acc[6];
    veh_eval(m, &en, &s, &L, acc);
    ck_assert_double_eq_tol(L.prop[0], 3.694, 0.002);
    ck_assert_double_eq_tol(acc[0], 0, 1e-4);
    ck_assert_double_eq_tol(L.prop[3], -0.543, 1e-3); /* Prestero's K_prop */
    free(m);
}
END_TEST

/* Turning left and right must be exact mirror images for a vehicle whose propeller puts
 * no torque on the hull: y, v, p, r, φ, ψ change sign, everything else is equal. */
START_TEST(turns_mirror_exactly)
{
    veh_model *m = tu_load_model(_i == 0 ? "scanner" : "remus100-pvs");
    m->def.prop.roll_factor = 0;
    env en = still_water(m->def.rho_kgm3, 0.02);
    veh_state a = veh_state_at_rest(40, 0), b = a;
    veh_cmd ca, cb;
    memset(&ca, 0, sizeof ca);
    ca.mode = VEH_CMD_RPM;
    ca.rpm = 1200;
    cb = ca;
    for (int k = 0; k < 15000; k++) {
        if (k == 2500) {
            ca.delta_rad[VEH_RUDDER] = 0.15;
            cb.delta_rad[VEH_RUDDER] = -0.15;
        }
        veh_step(m, &en, &ca, 0.02, &a);
        veh_step(m, &en, &cb, 0.02, &b);
    }
    ck_assert(fabs(a.eta[1]) > 1);
    ck_assert(a.eta[0] == b.eta[0] && a.eta[2] == b.eta[2] && a.eta[4] == b.eta[4]);
    ck_assert(a.eta[1] == -b.eta[1] && a.eta[3] == -b.eta[3] && a.eta[5] == -b.eta[5]);
    ck_assert(a.nu[0] == b.nu[0] && a.nu[2] == b.nu[2] && a.nu[4] == b.nu[4]);
    ck_assert(a.nu[1] == -b.nu[1] && a.nu[3] == -b.nu[3] && a.nu[5] == -b.nu[5]);
    free(m);
}
END_TEST

START_TEST(positive_rudder_turns_starboard_positive_stern_dives)
{
    /* seed 000 §2.3.7.3 sign convention, for every vehicle file: the response to a +5°
     * step, measured against the same run without it (remus100 is open-loop unstable, so
     * its baseline is not a straight line). */
    veh_model *m = tu_load_model(vehicles[_i]);
    env en = still_water(m->def.rho_kgm3, 0.02);
    veh_state base;
    run_straight(m, &en, 1500, 60, &base);
    veh_state rud = base, stern = base;
    veh_cmd c, cr, cs;
    memset(&c, 0, sizeof c);
    c.rpm = 1500;
    cr = cs = c;
    cr.delta_rad[VEH_RUDDER] = 5 * M_PI / 180;
    cs.delta_rad[VEH_STERN] = 5 * M_PI / 180;
    for (int k = 0; k < 50; k++) {
        veh_step(m, &en, &c, 0.02, &base);
        veh_step(m, &en, &cr, 0.02, &rud);
        veh_step(m, &en, &cs, 0.02, &stern);
    }
    ck_assert_msg(rud.nu[5] > base.nu[5], "%s: r %g vs %g after +5° rudder", vehicles[_i],
                  rud.nu[5], base.nu[5]);
    ck_assert_msg(stern.nu[4] < base.nu[4], "%s: q %g vs %g after +5° stern", vehicles[_i],
                  stern.nu[4], base.nu[4]);
    free(m);
}
END_TEST

START_TEST(zero_thrust_drifts_with_current)
{
    veh_model *m = tu_load_model(_i == 0 ? "scanner" : "remus100");
    env_def d = env_def_default();
    d.rho_kgm3 = m->def.rho_kgm3;
    d.n_layers = 1;
    d.layers[0].speed_mps = 0.5;
    d.layers[0].toward_rad = M_PI / 4;
    env en;
    ck_assert_int_eq(env_init(&en, &d, 0.02, NULL), SHL_OK);
    veh_state s = veh_state_at_rest(30, 0.3);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    for (int k = 0; k < 30000; k++)
        veh_step(m, &en, &c, 0.02, &s);
    double R[9];
    veh_rotation_q(s.q, R);
    double vn = R[0] * s.nu[0] + R[1] * s.nu[1] + R[2] * s.nu[2];
    double ve = R[3] * s.nu[0] + R[4] * s.nu[1] + R[5] * s.nu[2];
    double c45 = 0.5 * cos(M_PI / 4);
    /* the scanner has linear damping and settles on the current; remus100 has only
     * quadratic damping, so its slip decays like 1/t (about 6 % of 0.5 m/s after 600 s) */
    double tol = _i == 0 ? 0.002 : 0.05;
    ck_assert_double_eq_tol(vn, c45, tol);
    ck_assert_double_eq_tol(ve, c45, tol);
    double dist = hypot(s.eta[0], s.eta[1]);
    ck_assert_msg(dist > (_i == 0 ? 270 : 150) && dist < 303, "drifted %.1f m", dist);
    ck_assert_double_eq_tol(atan2(s.eta[1], s.eta[0]), M_PI / 4, _i == 0 ? 0.05 : 0.3);
    free(m);
}
END_TEST

START_TEST(kt_kq_branches_continuous_and_reverse)
{
    /* seed 000 eqs. 2.22–2.24: thrust is continuous where |J| crosses 1, in all four
     * quadrants, and reverses with the shaft. */
    veh_model *m = tu_load_model("scanner");
    env en = still_water(1025, 0.02);
    veh_state s = veh_state_at_rest(30, 0);
    const double w = 60.0; /* rad/s */
    double D = m->def.prop.diameter_m, wake = m->def.prop.wake_fraction;
    for (int sw = -1; sw <= 1; sw += 2)
        for (int sv = -1; sv <= 1; sv += 2) {
            double T[2];
            for (int side = 0; side < 2; side++) {
                double J = side == 0 ? 0.999999 : 1.000001;
                s.omega_radps = sw * w;
                s.nu[0] = sv * J * (w / (2 * M_PI)) * D / (1 - wake);
                veh_loads L;
                veh_eval(m, &en, &s, &L, NULL);
                T[side] = L.thrust_N;
            }
            ck_assert_msg(fabs(T[0] - T[1]) < 1e-3 * (fabs(T[0]) + 1e-9),
                          "quadrant (%d,%d): %g vs %g", sw, sv, T[0], T[1]);
        }
    s.nu[0] = 0;
    s.omega_radps = -w;
    veh_loads L;
    veh_eval(m, &en, &s, &L, NULL);
    ck_assert(L.thrust_N < 0);
    s.omega_radps = w;
    veh_eval(m, &en, &s, &L, NULL);
    ck_assert(L.thrust_N > 0);
    /* locked propeller dragged forward: a braking force */
    s.omega_radps = 0;
    s.nu[0] = 1.5;
    veh_eval(m, &en, &s, &L, NULL);
    ck_assert(L.thrust_N < 0);
    free(m);
}
END_TEST

START_TEST(motor_speed_loop_and_throttle)
{
    veh_model *m = tu_load_model("scanner");
    env en = still_water(1025, 0.02);
    veh_state s = veh_state_at_rest(30, 0);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    c.mode = VEH_CMD_RPM;
    c.rpm = 900;
    for (int k = 0; k < 3000; k++)
        veh_step(m, &en, &c, 0.02, &s);
    ck_assert_double_eq_tol(s.omega_radps * 60 / (2 * M_PI), 900, 1.0);
    ck_assert(s.motor_u > 0 && s.motor_u < 1);
    /* throttle: the motor signal is applied as given */
    c.mode = VEH_CMD_MOTOR;
    c.motor_u = 0.3;
    for (int k = 0; k < 3000; k++)
        veh_step(m, &en, &c, 0.02, &s);
    ck_assert_double_eq_tol(s.motor_u, 0.3, 1e-12);
    veh_loads L;
    veh_eval(m, &en, &s, &L, NULL);
    ck_assert_double_eq_tol(L.shaft_torque_Nm, 0.3 * m->def.prop.motor_gain_Nm, 1e-3);
    free(m);
}
END_TEST

START_TEST(drive_saturation_and_rate_limit)
{
    veh_model *m = tu_load_model("scanner");
    env en = still_water(1025, 0.02);
    veh_state s = veh_state_at_rest(30, 0);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    c.delta_rad[VEH_RUDDER] = 1.0; /* beyond the 25° limit */
    veh_step(m, &en, &c, 0.02, &s);
    ck_assert_double_eq_tol(s.delta[VEH_RUDDER], 30 * M_PI / 180 * 0.02, 1e-12); /* 30°/s */
    for (int k = 0; k < 200; k++)
        veh_step(m, &en, &c, 0.02, &s);
    ck_assert_double_eq_tol(s.delta[VEH_RUDDER], 25 * M_PI / 180, 1e-12);
    free(m);
}
END_TEST

START_TEST(wing_fin_force_matches_thin_foil)
{
    /* seed 000 eqs. 2.25–2.30 for the scanner's rudder alone: in a straight flow of
     * 2 m/s a +5° rudder gives F_y = −½ρU²S C_Lα α at the tail and N = x F_y > 0. */
    veh_model *m = tu_load_model("scanner");
    env en = still_water(1025, 0.02);
    veh_state s = veh_state_at_rest(30, 0);
    s.nu[0] = 2.0;
    s.delta[VEH_RUDDER] = 5 * M_PI / 180;
    veh_loads L;
    veh_eval(m, &en, &s, &L, NULL);
    const veh_fin_def *f = &m->def.fins[0];
    double a = 5 * M_PI / 180;
    double q = 0.5 * 1025 * 4.0 * f->area_m2;
    double cl = f->cl_alpha * a;
    double cd = f->cd0 + cl * cl / (M_PI * f->oswald * f->aspect_ratio);
    ck_assert_double_eq_tol(L.fins[1], -q * cl, 1e-3 * q * cl);
    ck_assert_double_eq_tol(L.fins[5], f->pos_m[0] * -q * cl, 1e-3 * q * cl);
    /* drag of both fins (the stern plane at zero incidence has only C_D0) */
    ck_assert_double_eq_tol(L.fins[0], -q * cd - q * f->cd0, 1e-3 * q * cd);
    /* the fin's own incidence from yaw rate: r > 0 moves the tail to port (v + ω × r),
     * which the fin resists with a force to starboard */
    s.delta[VEH_RUDDER] = 0;
    s.nu[5] = 0.2;
    veh_eval(m, &en, &s, &L, NULL);
    ck_assert(L.fins[1] > 0 && L.fins[5] < 0);
    free(m);
}
END_TEST

START_TEST(fin_table_interpolates_odd_lift_even_drag)
{
    /* A C_L/C_D table for α ≥ 0 (as model-basin data are given, seed 000 §2.3.6): linear
     * interpolation, C_L odd and C_D even in α. */
    const char *j =
        "{\"name\": \"tab\", \"hull\": {\"length_m\": 2, \"diameter_m\": 0.3, "
        "\"mass_from\": \"spheroid-displacement\", \"inertia_from\": \"spheroid\"},"
        "\"fins\": [{\"channel\": \"rudder\", \"area_m2\": 0.1, \"position_m\": [-1, 0, 0],"
        "\"table\": [[0, 0, 0.01], [10, 0.5, 0.03], [20, 0.8, 0.10], [90, 0, 1.2]]}]}";
    veh_def d;
    shl_err e;
    ck_assert_msg(vfile_parse(j, strlen(j), &d, NULL, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    veh_model *m = malloc(sizeof *m);
    ck_assert_int_eq(veh_model_init(m, &d, &e), SHL_OK);
    env en = still_water(1025, 0.02);
    veh_state s = veh_state_at_rest(30, 0);
    s.nu[0] = 1.0;
    double q = 0.5 * 1025 * 1.0 * 0.1;
    veh_loads L;
    s.delta[VEH_RUDDER] = 15 * M_PI / 180; /* between the 10° and 20° rows */
    veh_eval(m, &en, &s, &L, NULL);
    ck_assert_double_eq_tol(L.fins[1], -q * 0.65, 2e-3 * q);
    ck_assert_double_eq_tol(L.fins[0], -q * 0.065, 2e-3 * q);
    s.delta[VEH_RUDDER] = -15 * M_PI / 180;
    veh_eval(m, &en, &s, &L, NULL);
    ck_assert_double_eq_tol(L.fins[1], q * 0.65, 2e-3 * q);
    ck_assert_double_eq_tol(L.fins[0], -q * 0.065, 2e-3 * q);
    free(m);
}
END_TEST

START_TEST(waves_act_near_the_surface_only)
{
    /* A vehicle at rest near the surface is moved by the orbital velocities; at 60 m,
     * well below half a wavelength (≈ 38 m for Tp = 7 s), it barely notices them. */
    veh_model *m = tu_load_model("scanner");
    env_def d = env_def_default();
    d.wave_hs_m = 2;
    d.wave_tp_s = 7;
    d.seed = 9;
    double sd[2];
    const double depth[2] = {2.0, 60.0};
    for (int i = 0; i < 2; i++) {
        env en;
        ck_assert_int_eq(env_init(&en, &d, 0.02, NULL), SHL_OK);
        veh_state s = veh_state_at_rest(depth[i], 0);
        veh_cmd c;
        memset(&c, 0, sizeof c);
        double s2 = 0;
        long n = 0;
        for (int k = 0; k < 30000; k++) {
            veh_step(m, &en, &c, 0.02, &s);
            env_step(&en);
            if (k > 5000) {
                s2 += (s.eta[2] - depth[i]) * (s.eta[2] - depth[i]);
                n++;
            }
        }
        sd[i] = sqrt(s2 / n);
    }
    ck_assert_msg(sd[0] > 0.1, "heave std at 2 m: %g m", sd[0]);
    ck_assert_msg(sd[1] < 0.02 * sd[0], "heave std at 60 m %g vs %g at 2 m", sd[1], sd[0]);
    free(m);
}
END_TEST

START_TEST(drive_gain_follows_seed_000)
{
    /* seed 000 §2.3.7.3: δ = K u with K < 0, so u = −1 gives full positive rudder */
    veh_model *m = tu_load_model("scanner");
    ck_assert_double_eq_tol(veh_drive_angle(m, VEH_RUDDER, -1), 25 * M_PI / 180, 1e-12);
    ck_assert_double_eq_tol(veh_drive_angle(m, VEH_STERN, 0.5), -12.5 * M_PI / 180, 1e-12);
    ck_assert_double_eq_tol(veh_drive_angle(m, VEH_STERN, 7), -25 * M_PI / 180, 1e-12);
    free(m);
}
END_TEST

START_TEST(sea_floor_contact_is_an_event)
{
    veh_model *m = tu_load_model("scanner");
    env_def d = env_def_default();
    d.floor_m = 40;
    env en;
    ck_assert_int_eq(env_init(&en, &d, 0.02, NULL), SHL_OK);
    veh_state s = veh_state_at_rest(30, 0);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    c.rpm = 1200;
    c.delta_rad[VEH_STERN] = 0.2; /* dive */
    int contacts = 0;
    for (int k = 0; k < 10000; k++) {
        veh_step(m, &en, &c, 0.02, &s);
        if (s.events & VEH_EV_BOTTOM)
            contacts++;
        ck_assert(s.eta[2] <= 40 - m->radius_m + 1e-9);
        for (int i = 0; i < 6; i++)
            ck_assert(isfinite(s.nu[i]));
    }
    ck_assert(contacts > 0);
    free(m);
}
END_TEST

START_TEST(positively_buoyant_vehicle_floats_at_surface)
{
    veh_model *m = tu_load_model("remus100");
    m->B = m->W + 7; /* Prestero's vehicle is ~7 N light */
    env en = still_water(1030, 0.02);
    veh_state s = veh_state_at_rest(5, 0);
    veh_cmd c;
    memset(&c, 0, sizeof c);
    int surfaced = 0;
    for (int k = 0; k < 20000; k++) {
        veh_step(m, &en, &c, 0.02, &s);
        surfaced |= (s.events & VEH_EV_SURFACE) != 0;
    }
    ck_assert(surfaced);
    /* floats with part of the hull above water: −r < z < r */
    ck_assert(s.eta[2] < m->radius_m && s.eta[2] > -m->radius_m);
    ck_assert_double_eq_tol(s.nu[2], 0, 0.01); /* bobbing decays slowly: quadratic heave damping only */
    free(m);
}
END_TEST

/* The step's shortcuts for still water (no current, no waves) and for a uniform
 * current (one layer) against the general path, env_water_velocity on two layers of
 * the same current at 10 and 50 m: the same state to 1e-12 relative after a minute
 * of turning dive, for each vehicle file. */
static env layered(double rho, int n_layers, double speed)
{
    env_def d = env_def_default();
    d.rho_kgm3 = rho;
    d.n_layers = n_layers;
    for (int i = 0; i < n_layers; i++) {
        d.layers[i].depth_m = 10 + 40 * i;
        d.layers[i].speed_mps = speed;
        d.layers[i].toward_rad = 1.0;
    }
    env e;
    ck_assert_int_eq(env_init(&e, &d, 0.02, NULL), SHL_OK);
    return e;
}

START_TEST(water_shortcuts_equal_general_path)
{
    veh_model *m = tu_load_model(vehicles[_i]);
    for (int uniform = 0; uniform < 2; uniform++) {
        double speed = uniform ? 0.5 : 0;
        env fast = uniform ? layered(m->def.rho_kgm3, 1, speed) : still_water(m->def.rho_kgm3, 0.02);
        env general = layered(m->def.rho_kgm3, 2, speed);
        veh_state a = veh_state_at_rest(30, 0.4), b = a;
        veh_cmd c;
        memset(&c, 0, sizeof c);
        c.mode = VEH_CMD_RPM;
        c.rpm = 1200;
        c.delta_rad[VEH_RUDDER] = 0.15;
        c.delta_rad[VEH_STERN] = 0.05;
        for (int k = 0; k < 3000; k++) {
            veh_step(m, &fast, &c, 0.02, &a);
            veh_step(m, &general, &c, 0.02, &b);
        }
        for (int i = 0; i < 6; i++) {
            ck_assert(fabs(a.eta[i] - b.eta[i]) <= 1e-12 * fmax(1, fabs(b.eta[i])));
            ck_assert(fabs(a.nu[i] - b.nu[i]) <= 1e-12 * fmax(1, fabs(b.nu[i])));
        }
        ck_assert(fabs(a.omega_radps - b.omega_radps) <= 1e-12 * fabs(b.omega_radps));
        ck_assert(fabs(a.nu[5]) > 0.01); /* it turned */
    }
    free(m);
}
END_TEST

/* A hand-built def (not through vfile) with a coefficient on no axis is refused
 * naming the field, not summed out of bounds. */
START_TEST(coefficient_off_its_axis_is_refused)
{
    veh_model *m = tu_load_model("remus100");
    veh_def d = m->def;
    ck_assert_int_gt(d.n_coefs, 0);
    d.coefs[0].axis = 6;
    shl_err e;
    ck_assert_int_eq(veh_model_init(m, &d, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "coefficients");
    d.coefs[0].axis = 0;
    d.coefs[0].factor[0] = 14;
    ck_assert_int_eq(veh_model_init(m, &d, &e), SHL_EINVAL);
    free(m);
}
END_TEST

Suite *suite_vehicle(void)
{
    Suite *s = suite_create("vehicle");
    TCase *tc = tcase_create("model");
    tcase_set_timeout(tc, 120);
    tcase_add_loop_test(tc, mass_matrix_symmetric_positive_definite, 0, 3);
    tcase_add_test(tc, lamb_added_mass_matches_mss);
    tcase_add_test(tc, equivalent_ellipsoid_keeps_volume_and_inertia);
    tcase_add_test(tc, energy_conserved_without_damping);
    tcase_add_loop_test(tc, neutral_vehicle_at_rest_stays_at_rest, 0, 2);
    tcase_add_loop_test(tc, fin_drives_lag_and_rate_limit_in_every_file, 0, 3);
    tcase_add_loop_test(tc, straight_run_thrust_equals_drag, 0, 2);
    tcase_add_test(tc, remus100_straight_speed_is_sea_trial);
    tcase_add_loop_test(tc, turns_mirror_exactly, 0, 2);
    tcase_add_loop_test(tc, positive_rudder_turns_starboard_positive_stern_dives, 0, 3);
    tcase_add_loop_test(tc, zero_thrust_drifts_with_current, 0, 2);
    tcase_add_test(tc, kt_kq_branches_continuous_and_reverse);
    tcase_add_test(tc, motor_speed_loop_and_throttle);
    tcase_add_test(tc, drive_saturation_and_rate_limit);
    tcase_add_test(tc, wing_fin_force_matches_thin_foil);
    tcase_add_test(tc, fin_table_interpolates_odd_lift_even_drag);
    tcase_add_test(tc, waves_act_near_the_surface_only);
    tcase_add_test(tc, drive_gain_follows_seed_000);
    tcase_add_test(tc, sea_floor_contact_is_an_event);
    tcase_add_test(tc, positively_buoyant_vehicle_floats_at_surface);
    tcase_add_loop_test(tc, water_shortcuts_equal_general_path, 0, 3);
    tcase_add_test(tc, coefficient_off_its_axis_is_refused);
    suite_add_tcase(s, tc);
    return s;
}
