/* SPDX-License-Identifier: MIT
 * test_ident.c — identification from trials (engine/ident.h): logs flown with the
 * engine's own vehicles, sensor noise and a current, then the yaw process model, the
 * relay limit cycle, the tow test, the ellipsoid added masses and the replay
 * validation, each against the values the flying model holds; and the refusal of bad
 * logs with the column named. The recovered-vs-true figures are printed. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/ident.h"
#include "../../engine/rng.h"
#include "../test_util.h"

#define D2R (M_PI / 180)
#ifndef YAW_VEHICLE
#define YAW_VEHICLE "scanner"
#define YAW_RPM 1000
#endif

/* ---- flying a log -------------------------------------------------------------------- */

typedef struct trial_log {
    size_t n, cap;
    double *t, *rpm, *dr, *ds, *x, *y, *z, *theta, *psi, *r, *uw;
} trial_log;

typedef struct fly_def {
    double rpm, settle_s, duration_s, depth_m, cur_n, cur_e;
    const double *step_t, *step_deg; /* rudder schedule from the log's start */
    int n_steps;
    int relay;                       /* stern-plane relay: 1 on depth, 2 on pitch */
    double relay_d, relay_hyst;      /* rad, m */
    int log_every;                   /* model steps (0.02 s) per sample */
} fly_def;

static void log_alloc(trial_log *L, size_t cap)
{
    memset(L, 0, sizeof *L);
    L->cap = cap;
    double **cols[] = {&L->t, &L->rpm, &L->dr, &L->ds, &L->x, &L->y,
                       &L->z, &L->theta, &L->psi, &L->r, &L->uw};
    for (size_t i = 0; i < sizeof cols / sizeof cols[0]; i++) {
        *cols[i] = calloc(cap, sizeof(double));
        ck_assert_ptr_nonnull(*cols[i]);
    }
}

static void log_free(trial_log *L)
{
    double *cols[] = {L->t, L->rpm, L->dr, L->ds, L->x, L->y, L->z, L->theta, L->psi, L->r, L->uw};
    for (size_t i = 0; i < sizeof cols / sizeof cols[0]; i++)
        free(cols[i]);
}

/* Flies m at d->rpm from rest through settle_s straight (planes at zero, or the relay),
 * then logs duration_s of the rudder schedule: what a trial's logger would record, the
 * drives' actual angles included, without noise. */
static void fly(const veh_model *m, const fly_def *d, trial_log *L)
{
    const double dt = 0.02;
    env_def ed = env_def_default();
    ed.rho_kgm3 = m->def.rho_kgm3;
    double cs = hypot(d->cur_n, d->cur_e);
    if (cs > 0) {
        ed.n_layers = 1;
        ed.layers[0].speed_mps = cs;
        ed.layers[0].toward_rad = atan2(d->cur_e, d->cur_n);
    }
    env en;
    ck_assert_int_eq(env_init(&en, &ed, dt, NULL), SHL_OK);
    veh_state s = veh_state_at_rest(d->depth_m, 0);
    veh_cmd cmd;
    memset(&cmd, 0, sizeof cmd);
    cmd.mode = VEH_CMD_RPM;
    cmd.rpm = d->rpm;
    long k_settle = lround(d->settle_s / dt), k_end = k_settle + lround(d->duration_s / dt);
    double relay_u = d->relay_d;
    log_alloc(L, (size_t)((k_end - k_settle) / d->log_every + 2));
    for (long k = 0; k <= k_end; k++) {
        double tl = (k - k_settle) * dt;
        double rud = 0;
        for (int i = 0; i < d->n_steps; i++)
            if (tl >= d->step_t[i])
                rud = d->step_deg[i] * D2R;
        cmd.delta_rad[VEH_RUDDER] = k >= k_settle ? rud : 0;
        if (d->relay) {
            /* too deep: nose up (negative plane); nose up: plane down; the hysteresis
             * keeps it from chattering */
            double ez = d->relay == 1 ? d->depth_m - s.eta[2] : s.eta[4];
            if (ez > d->relay_hyst)
                relay_u = d->relay_d;
            else if (ez < -d->relay_hyst)
                relay_u = -d->relay_d;
            cmd.delta_rad[VEH_STERN] = relay_u;
        }
        if (k >= k_settle && (k - k_settle) % d->log_every == 0 && L->n < L->cap) {
            size_t i = L->n++;
            double nur[6];
            veh_water_relative(&en, &s, nur);
            L->t[i] = tl;
            L->rpm[i] = s.omega_radps * 60 / (2 * M_PI);
            L->dr[i] = s.delta[VEH_RUDDER];
            L->ds[i] = s.delta[VEH_STERN];
            L->x[i] = s.eta[0];
            L->y[i] = s.eta[1];
            L->z[i] = s.eta[2];
            L->theta[i] = s.eta[4];
            L->psi[i] = s.eta[5];
            L->r[i] = s.nu[5];
            L->uw[i] = nur[0];
        }
        veh_step(m, &en, &cmd, dt, &s);
        env_step(&en);
    }
}

static void add_noise(double *x, size_t n, double sd, rng *g)
{
    for (size_t k = 0; k < n; k++)
        x[k] += sd * rng_normal(g);
}

/* Sway–yaw linearisation of the 6-DOF model about a straight run at state s0 in still
 * water, by central differences of ν̇: the steady gain r/δ = −(A⁻¹B)_r, Nomoto's
 * first-order time constant and the slow pole. */
static void linear_nomoto(const veh_model *m, veh_state s0, double *K, double *T,
                          double *Tslow)
{
    env en;
    env_def ed = env_def_default();
    ed.rho_kgm3 = m->def.rho_kgm3;
    ck_assert_int_eq(env_init(&en, &ed, 0.02, NULL), SHL_OK);
    s0.nu[1] = s0.nu[2] = s0.nu[3] = s0.nu[4] = s0.nu[5] = 0;
    s0.delta[VEH_RUDDER] = s0.delta[VEH_STERN] = 0;
    veh_state_set_attitude(&s0, 0, 0, s0.eta[5]);
    double A[4] = {0}, B[2] = {0};
    const double h = 1e-4;
    for (int j = 0; j < 3; j++) {
        veh_state sp = s0, sm = s0;
        double *pp = j == 0 ? &sp.nu[1] : j == 1 ? &sp.nu[5] : &sp.delta[VEH_RUDDER];
        double *pm = j == 0 ? &sm.nu[1] : j == 1 ? &sm.nu[5] : &sm.delta[VEH_RUDDER];
        *pp += h;
        *pm -= h;
        double fp[6], fm[6];
        veh_eval(m, &en, &sp, NULL, fp);
        veh_eval(m, &en, &sm, NULL, fm);
        double dv = (fp[1] - fm[1]) / (2 * h), dr = (fp[5] - fm[5]) / (2 * h);
        if (j < 2) {
            A[j] = dv;     /* column j: row 0 = v̇, row 1 = ṙ */
            A[2 + j] = dr;
        } else {
            B[0] = dv;
            B[1] = dr;
        }
    }
    double det = A[0] * A[3] - A[1] * A[2];
    /* x_ss = −A⁻¹ B; r component */
    *K = -(-A[2] * B[0] + A[0] * B[1]) / det;
    /* r/δ = K (1 + T3 s) / ((1 + T1 s)(1 + T2 s)); Nomoto's first-order reduction keeps
     * K and T = T1 + T2 − T3 (the zero of the sway–yaw coupling cancels much of the
     * slow pole, so the slow pole alone is not what a step response shows) */
    double tr = A[0] + A[3];
    double c0 = A[2] * B[0] - A[0] * B[1];
    *T = -tr / det - B[1] / c0;
    double disc = tr * tr / 4 - det;
    double lam = disc >= 0 ? tr / 2 + sqrt(disc) : tr / 2;
    *Tslow = -1 / lam;
}

/* ---- yaw ----------------------------------------------------------------------------- */

static const double yaw_step_t[] = {5, 15, 25, 35, 45, 55, 65};
static const double yaw_step_deg[] = {3, 0, -3, 0, 5, -5, 0};

static fly_def yaw_trial(void)
{
    fly_def d = {.rpm = YAW_RPM, .settle_s = 60, .duration_s = 80, .depth_m = 20,
                 .cur_n = 0.2, .cur_e = 0.25, .step_t = yaw_step_t, .step_deg = yaw_step_deg,
                 .n_steps = 7,
                 .log_every = 1 /* 50 Hz: the scanner's yaw settles in a fraction of a second */};
    return d;
}

START_TEST(yaw_steps_recover_nomoto)
{
    veh_model *m = tu_load_model(YAW_VEHICLE);
    fly_def d = yaw_trial();
    trial_log L;
    fly(m, &d, &L);
    idn_yaw_opts o = idn_yaw_opts_default();
    o.max_delay_s = 1.0;
    idn_yaw_fit ref, noisy, head;
    shl_err e;
    ck_assert_msg(idn_fit_yaw(L.t, L.dr, L.r, NULL, L.n, &o, &ref, &e) == SHL_OK, "%s", e.msg);

    /* gyro noise 0.15 °/s, heading noise 0.05° (a fibre-optic INS), both seeded */
    rng g;
    rng_seed(&g, 7, 1);
    double *rn = malloc(L.n * sizeof *rn), *pn = malloc(L.n * sizeof *pn);
    memcpy(rn, L.r, L.n * sizeof *rn);
    memcpy(pn, L.psi, L.n * sizeof *pn);
    add_noise(rn, L.n, 0.15 * D2R, &g);
    add_noise(pn, L.n, 0.05 * D2R, &g);
    ck_assert_msg(idn_fit_yaw(L.t, L.dr, rn, NULL, L.n, &o, &noisy, &e) == SHL_OK, "%s", e.msg);
    ck_assert_msg(idn_fit_yaw(L.t, L.dr, NULL, pn, L.n, &o, &head, &e) == SHL_OK, "%s", e.msg);

    double Kl, Tl, Tslow;
    veh_state s0 = veh_state_at_rest(20, 0);
    s0.nu[0] = L.uw[0];
    s0.omega_radps = L.rpm[0] * 2 * M_PI / 60;
    linear_nomoto(m, s0, &Kl, &Tl, &Tslow);
    printf("ident yaw (%s, %.0f rpm, %zu samples, %d steps, current 0.32 m/s):\n"
           "  noise-free fit  K %.4f 1/s  T %.3f s  tau %.3f s  bias %.2e rad/s  fit %.1f %%\n"
           "  noisy r fit     K %.4f 1/s  T %.3f s  tau %.3f s  bias %.2e rad/s  fit %.1f %%  "
           "rms %.2e\n"
           "  from heading    K %.4f 1/s  T %.3f s  tau %.3f s  fit %.1f %%\n"
           "  linearised sway-yaw: K %.4f 1/s  Nomoto T1+T2-T3 %.3f s (slow pole %.3f s)\n",
           YAW_VEHICLE, d.rpm, L.n, noisy.n_steps, ref.K, ref.T, ref.tau, ref.bias, ref.fit_percent, noisy.K,
           noisy.T, noisy.tau, noisy.bias, noisy.fit_percent, noisy.rms, head.K, head.T,
           head.tau, head.fit_percent, Kl, Tl, Tslow);
    fflush(stdout);
    ck_assert_int_eq(noisy.n_steps, 7);
    ck_assert(ref.fit_percent > 90);
    ck_assert(noisy.fit_percent > 85);
    ck_assert_msg(fabs(noisy.K / ref.K - 1) < 0.05, "K %g vs %g", noisy.K, ref.K);
    ck_assert_msg(fabs(noisy.T / ref.T - 1) < 0.05, "T %g vs %g", noisy.T, ref.T);
    ck_assert_msg(fabs(head.K / ref.K - 1) < 0.05, "K from psi %g vs %g", head.K, ref.K);
    /* the scanner's T (about 0.03 s) is under two samples of the 50 Hz log, and with its
     * fin servo (30 deg/s, 0.1 s) a 3 deg step takes 0.1 s and more to complete: the
     * heading, one integration further from the rudder, resolves T to within 10 % or a
     * sample interval, whichever is larger (it read 0.041 s against 0.0325 s) */
    ck_assert_msg(fabs(head.T - ref.T) < fmax(0.10 * ref.T, 0.02 * d.log_every), "T from psi %g vs %g", head.T, ref.T);
    ck_assert_msg(fabs(ref.K / Kl - 1) < 0.20, "K %g vs linearised %g", ref.K, Kl);
    /* the sway–yaw zero nearly cancels the slow pole (the step response rises at once
     * and sags a little as the drift angle builds), so Nomoto's T1 + T2 − T3 is not a
     * time constant to hold T to; T must lie between nought and the slow pole */
    ck_assert(ref.T > 0 && ref.T < Tslow);

    /* ŷ for plots reproduces the fit's residual */
    double *yh = malloc(L.n * sizeof *yh), s2 = 0;
    ck_assert_int_eq(idn_yaw_simulate(&noisy, L.t, L.dr, L.n, yh, &e), SHL_OK);
    for (size_t k = 0; k < L.n; k++)
        s2 += (rn[k] - yh[k]) * (rn[k] - yh[k]);
    ck_assert_double_eq_tol(sqrt(s2 / L.n), noisy.rms, 1e-9);
    free(yh);
    free(rn);
    free(pn);
    log_free(&L);
    free(m);
}
END_TEST

/* REMUS-sized: remus100-pvs at 2.55 m/s, 30 s steps logged at 10 Hz. Its step response
 * overshoots by 40 % as the drift angle builds (0.062 → 0.043 rad/s for 3°), which a
 * first-order model can only average: the fit stays near 87 %, and the figures are for
 * the record; the noisy fit is held to the noise-free one. */
static const double pvs_step_t[] = {10, 40, 70, 100, 130, 160, 190};

START_TEST(yaw_remus_pvs_figures)
{
    veh_model *m = tu_load_model("remus100-pvs");
    fly_def d = {.rpm = 1525, .settle_s = 60, .duration_s = 220, .depth_m = 20, .cur_n = 0.2,
                 .cur_e = 0.25, .step_t = pvs_step_t, .step_deg = yaw_step_deg, .n_steps = 7,
                 .log_every = 5};
    trial_log L;
    fly(m, &d, &L);
    idn_yaw_opts o = idn_yaw_opts_default();
    o.max_delay_s = 1.0;
    idn_yaw_fit ref, noisy;
    shl_err e;
    ck_assert_msg(idn_fit_yaw(L.t, L.dr, L.r, NULL, L.n, &o, &ref, &e) == SHL_OK, "%s", e.msg);
    rng g;
    rng_seed(&g, 7, 6);
    add_noise(L.r, L.n, 0.15 * D2R, &g);
    ck_assert_msg(idn_fit_yaw(L.t, L.dr, L.r, NULL, L.n, &o, &noisy, &e) == SHL_OK, "%s", e.msg);
    printf("ident yaw (remus100-pvs, 1525 rpm, 10 Hz): noise-free K %.4f T %.3f tau %.3f fit %.1f %%; "
           "noisy K %.4f T %.3f tau %.3f fit %.1f %%\n", ref.K, ref.T, ref.tau, ref.fit_percent,
           noisy.K, noisy.T, noisy.tau, noisy.fit_percent);
    fflush(stdout);
    ck_assert(ref.fit_percent > 80 && noisy.fit_percent > 80);
    ck_assert(fabs(noisy.K / ref.K - 1) < 0.05);
    ck_assert(fabs(noisy.T / ref.T - 1) < 0.10);
    log_free(&L);
    free(m);
}
END_TEST

START_TEST(yaw_delay_and_uneven_steps)
{
    /* a known first-order model with 0.4 s delay and bias, on jittered time */
    const size_t n = 3000;
    double *t = malloc(n * sizeof *t), *u = malloc(n * sizeof *u), *y = malloc(n * sizeof *y);
    rng g;
    rng_seed(&g, 3, 2);
    t[0] = 0;
    for (size_t k = 1; k < n; k++)
        t[k] = t[k - 1] + 0.1 * (0.6 + 0.8 * rng_uniform(&g));
    for (size_t k = 0; k < n; k++)
        u[k] = 0.08 * ((long)(t[k] / 25) % 3 == 1 ? 1 : (long)(t[k] / 25) % 3 == 2 ? -1 : 0);
    idn_yaw_fit truth = {.K = 0.4, .T = 3.0, .tau = 0.4, .bias = 0.004, .y0 = 0};
    shl_err e;
    ck_assert_int_eq(idn_yaw_simulate(&truth, t, u, n, y, &e), SHL_OK);
    add_noise(y, n, 0.002, &g);
    idn_yaw_opts o = idn_yaw_opts_default();
    o.max_delay_s = 2;
    idn_yaw_fit f;
    ck_assert_msg(idn_fit_yaw(t, u, y, NULL, n, &o, &f, &e) == SHL_OK, "%s", e.msg);
    printf("ident yaw synthetic: K %.4f (0.4)  T %.3f (3.0)  tau %.3f (0.4)  bias %.5f (0.004) "
           " fit %.1f %%\n", f.K, f.T, f.tau, f.bias, f.fit_percent);
    ck_assert(fabs(f.K / 0.4 - 1) < 0.03);
    ck_assert(fabs(f.T / 3.0 - 1) < 0.05);
    ck_assert(fabs(f.tau - 0.4) < 0.1);
    ck_assert(fabs(f.bias - 0.004) < 0.0005);
    free(t);
    free(u);
    free(y);
}
END_TEST

/* ---- tow test ------------------------------------------------------------------------ */

static double coef_value(const veh_def *d, const char *name)
{
    for (int i = 0; i < d->n_coefs; i++)
        if (strcmp(d->coefs[i].name, name) == 0)
            return d->coefs[i].value;
    return NAN;
}

START_TEST(tow_test_recovers_damping)
{
    veh_def def;
    tu_load_def("remus100", &def, NULL);
    double Xuu = coef_value(&def, "X_u|u|");
    /* remus100 has no linear surge term; the test adds a skin-friction-like one so
     * both coefficients of eq. 49 are exercised */
    double Xu = -2.0;
    ck_assert(isfinite(Xuu));
    double u[40], F[40];
    rng g;
    rng_seed(&g, 11, 3);
    for (int i = 0; i < 40; i++) {
        u[i] = 0.25 + 0.25 * (i / 5); /* 8 speeds, 5 readings each */
        F[i] = -Xu * u[i] - Xuu * u[i] * fabs(u[i]) + 0.05 * rng_normal(&g);
    }
    idn_surge_fit f;
    shl_err e;
    ck_assert_msg(idn_fit_surge(u, F, 40, &f, &e) == SHL_OK, "%s", e.msg);
    printf("ident tow: X_u %.3f (true %.3f)  X_|u|u %.3f (remus100 %.3f)  c0 %.3f N  R2 %.5f  "
           "rms %.3f N  %d speeds\n", f.X_u, Xu, f.X_uu, Xuu, f.c0, f.r2, f.rms, f.n_speeds);
    ck_assert(fabs(f.X_u / Xu - 1) < 0.05);
    ck_assert(fabs(f.X_uu / Xuu - 1) < 0.05);
    ck_assert(f.r2 > 0.99);
    ck_assert_int_eq(f.n_speeds, 8);
}
END_TEST

/* ---- relay --------------------------------------------------------------------------- */

/* Eq. 34's known terms from a vehicle file: J = I_yy about CO − M_q̇ (the added mass
 * sits in the def's matrix as −M_q̇), k = z_g W, b = |M_uuδs| u². */
static idn_pitch_model pitch_model_of(const veh_def *def, double u)
{
    double Iyy = def->inertia_cg[4] + def->mass_kg * def->r_g_m[2] * def->r_g_m[2];
    idn_pitch_model pm = {.J = Iyy + def->added_mass[4 * 6 + 4],
                          .k = def->r_g_m[2] * def->weight_N,
                          .b = fabs(coef_value(def, "M_uuds")) * u * u,
                          .u = u};
    return pm;
}

/* Eqs. 34–35 with a first-order drive (τ 0.1 s): J θ̈ + D θ̇ + k θ = −b δs (positive
 * plane nose down), ż = −u θ, under a relay with hysteresis on depth or on pitch,
 * logged at 20 Hz with sensor noise. */
static void relay_plant(const idn_pitch_model *pm, double D, idn_relay_output out, double d,
                        double hyst, double noise, double *t, double *ds, double *y, size_t n)
{
    const double dt = 0.005, tau_drive = 0.1;
    double th = 0, q = 0, zz = 0, dl = 0, cmd = d;
    rng g;
    rng_seed(&g, 5, 4 + (uint64_t)out);
    size_t k_log = 0;
    for (size_t k = 0; k_log < n; k++) {
        /* negative feedback either way: too deep → nose up; nose up → plane down */
        double e = out == IDN_RELAY_DEPTH ? -zz : th;
        if (e > hyst)
            cmd = d;
        else if (e < -hyst)
            cmd = -d;
        if (k % 10 == 0) {
            t[k_log] = k * dt;
            ds[k_log] = dl;
            y[k_log] = (out == IDN_RELAY_DEPTH ? zz : th) + noise * rng_normal(&g);
            k_log++;
        }
        double qd = (-pm->b * dl - D * q - pm->k * th) / pm->J;
        dl += dt * (cmd - dl) / tau_drive;
        q += dt * qd;
        th += dt * q;
        zz += dt * (-pm->u * th);
    }
}

START_TEST(relay_recovers_pitch_damping)
{
    veh_def def;
    tu_load_def("remus100", &def, NULL);
    const double u = 1.51;
    idn_pitch_model pm = pitch_model_of(&def, u);
    double D_true = -coef_value(&def, "M_uq") * u;
    const size_t n = 24000;
    double *t = malloc(n * sizeof *t), *ds = malloc(n * sizeof *ds), *y = malloc(n * sizeof *y);
    const double d = 2 * D2R;
    idn_relay_fit f, fp;
    shl_err e;
    relay_plant(&pm, D_true, IDN_RELAY_DEPTH, d, 0.02, 0.003, t, ds, y, n);
    ck_assert_msg(idn_fit_relay(t, ds, y, n, IDN_RELAY_DEPTH, 20, &pm, &f, &e) == SHL_OK, "%s",
                  e.msg);
    relay_plant(&pm, D_true, IDN_RELAY_PITCH, d, 0.2 * D2R, 0.02 * D2R, t, ds, y, n);
    ck_assert_msg(idn_fit_relay(t, ds, y, n, IDN_RELAY_PITCH, 20, &pm, &fp, &e) == SHL_OK, "%s",
                  e.msg);
    printf("ident relay (eq. 34-35 plant, remus100 terms J %.3f k %.3f b %.3f, D %.3f):\n"
           "  depth: d %.4f rad  a %.4f m  period %.3f s  omega_u %.3f (sqrt(k/J) %.3f)  N(a) "
           "%.4f  cycles %d  spreads %.1e/%.1e  M_q %.3f, harmonic %.3f (true %.3f)\n"
           "  pitch: d %.4f rad  a %.5f rad  period %.3f s  omega_u %.3f  N(a) %.3f  cycles %d  "
           "M_q %.3f, harmonic %.3f (true %.3f)\n",
           pm.J, pm.k, pm.b, D_true, f.d, f.a, f.period_s, f.omega_u, f.omega_model, f.N_a,
           f.n_cycles, f.period_spread, f.amp_spread, f.M_q, f.M_q_h, -D_true, fp.d, fp.a,
           fp.period_s, fp.omega_u, fp.N_a, fp.n_cycles, fp.M_q, fp.M_q_h, -D_true);
    fflush(stdout);
    ck_assert(f.n_cycles >= 3 && fp.n_cycles >= 3);
    ck_assert(fabs(f.d - d) < 0.02 * d);
    ck_assert_msg(fabs(f.D / D_true - 1) < 0.10, "depth: D %g vs %g", f.D, D_true);
    ck_assert_msg(fabs(fp.D / D_true - 1) < 0.25, "pitch: D %g vs %g", fp.D, D_true);
    /* the harmonic balance is exact for the fundamental; what is left is the sampling */
    ck_assert_msg(fabs(f.D_h / D_true - 1) < 0.03, "depth: D_h %g vs %g", f.D_h, D_true);
    ck_assert_msg(fabs(fp.D_h / D_true - 1) < 0.05, "pitch: D_h %g vs %g", fp.D_h, D_true);
    free(t);
    free(ds);
    free(y);
}
END_TEST

/* The same trial flown with the 6-DOF remus100. Its heave–pitch coupling (the Munk
 * moment M_uw u w, Z_uq) is outside eq. 34's decoupled pitch model: the limit cycle
 * comes at ω_u ≈ 0.33 rad/s, far below eq. 48's √(k/J) ≈ 0.84, and with Prestero's
 * J, k, b no damping D satisfies eq. 47. So the detection is held to account here and
 * the coefficient only printed (or the inconsistency reported on "model"). */
START_TEST(relay_six_dof_limit_cycle)
{
    veh_def def;
    tu_load_def("remus100", &def, NULL);
    veh_model *m = tu_load_model("remus100");
    fly_def fd = {.rpm = 1500, .settle_s = 60, .duration_s = 240, .depth_m = 20, .relay = 1,
                  .relay_d = 3 * D2R, .relay_hyst = 0.02, .log_every = 2};
    trial_log L;
    fly(m, &fd, &L);
    double u = L.uw[0];
    idn_pitch_model pm = pitch_model_of(&def, u);
    double D_lin = -coef_value(&def, "M_uq") * u;
    idn_relay_fit f;
    memset(&f, 0, sizeof f);
    shl_err e;
    shl_code c = idn_fit_relay(L.t, L.ds, L.z, L.n, IDN_RELAY_DEPTH, 30, &pm, &f, &e);
    if (c == SHL_OK)
        printf("ident relay 6-DOF remus100 (u %.3f m/s): a %.4f m  period %.2f s  omega_u %.3f "
               "(sqrt(k/J) %.3f)  cycles %d  M_q %.3f (linear M_uq u = %.3f)\n",
               u, f.a, f.period_s, f.omega_u, f.omega_model, f.n_cycles, f.M_q, -D_lin);
    else
        printf("ident relay 6-DOF remus100: %s (%s); a %.4f m period %.2f s sqrt(k/J) %.3f d %.4f\n",
               e.msg, e.field, f.a, f.period_s, f.omega_model, f.d);
    fflush(stdout);
    /* the limit cycle itself is found and steady whatever the model makes of it */
    ck_assert(f.n_cycles >= 3);
    ck_assert(f.period_spread < 0.05 && f.amp_spread < 0.05);
    ck_assert(fabs(f.d - fd.relay_d) < 0.02 * fd.relay_d);
    if (c == SHL_OK)
        ck_assert(f.D > 0);
    else
        ck_assert_str_eq(e.field, "model");
    log_free(&L);
    free(m);
}
END_TEST

/* A pitch relay flown with the 6-DOF remus100-pvs, whose pitch damping is Fossen's
 * linear term from a damping ratio, M_q = −2 ζ_θ ω_θ (I_yy − M_q̇) (the model's
 * tc_lin[4]), plus cross-flow drag and hull lift that eq. 34 leaves out; the drive's
 * 0.1 s lag is what makes the relay loop oscillate. b is the stern plane's
 * ½ ρ U² A C_Lδ |x|. */
START_TEST(relay_pitch_six_dof_pvs)
{
    veh_model *m = tu_load_model("remus100-pvs");
    fly_def fd = {.rpm = 1525, .settle_s = 60, .duration_s = 120, .depth_m = 30, .relay = 2,
                  .relay_d = 3 * D2R, .relay_hyst = 0.2 * D2R, .log_every = 1};
    trial_log L;
    fly(m, &fd, &L);
    const veh_def *df = &m->def;
    double U = L.uw[0], b = 0;
    for (int i = 0; i < df->n_fins; i++)
        if (df->fins[i].channel == VEH_STERN)
            b += 0.5 * df->rho_kgm3 * U * U * df->fins[i].area_m2 * df->fins[i].cl_delta *
                 fabs(df->fins[i].pos_m[0]);
    idn_pitch_model pm = {.J = m->M[28],
                          .k = df->r_g_m[2] * m->W - df->r_b_m[2] * m->B,
                          .b = b,
                          .u = U};
    double D_model = m->tc_lin[4];
    rng g;
    rng_seed(&g, 13, 7);
    add_noise(L.theta, L.n, 0.01 * D2R, &g); /* an INS's pitch noise */
    idn_relay_fit f;
    shl_err e;
    memset(&f, 0, sizeof f);
    shl_code c = idn_fit_relay(L.t, L.ds, L.theta, L.n, IDN_RELAY_PITCH, 20, &pm, &f, &e);
    printf("ident relay 6-DOF remus100-pvs pitch (U %.3f, J %.3f k %.3f b %.3f): d %.4f a %.5f rad "
           "period %.3f s omega_u %.3f cycles %d spreads %.1e/%.1e\n  M_q %.3f by N(a), %.3f by "
           "first harmonics (model linear %.3f)%s%s\n",
           U, pm.J, pm.k, pm.b, f.d, f.a, f.period_s, f.omega_u, f.n_cycles, f.period_spread,
           f.amp_spread, f.M_q, f.M_q_h, -D_model, c ? "  error: " : "", c ? e.msg : "");
    fflush(stdout);
    ck_assert_msg(c == SHL_OK, "%s", e.msg);
    ck_assert(f.n_cycles >= 3);
    /* the describing function's square-wave and peak approximations cost some 7 % here
     * (the drive's lag rounds the square, the noise lifts the peaks); the harmonic
     * balance on the measured fundamentals is held to 10 % */
    ck_assert_msg(fabs(f.D / D_model - 1) < 0.15, "D %g vs model %g", f.D, D_model);
    ck_assert_msg(fabs(f.D_h / D_model - 1) < 0.10, "D_h %g vs model %g", f.D_h, D_model);
    log_free(&L);
    free(m);
}
END_TEST

/* ---- geometry ------------------------------------------------------------------------ */

START_TEST(ellipsoid_added_mass_remus_sized)
{
    veh_def def;
    tu_load_def("remus100", &def, NULL);
    idn_geometry gm;
    shl_err e;
    ck_assert_int_eq(idn_geometry_from_hull(def.length_m, def.diameter_m, def.mass_kg,
                                            def.rho_kgm3, &gm, &e), SHL_OK);
    double Xud = coef_value(&def, "X_udot"), Yvd = coef_value(&def, "Y_vdot"),
           Nrd = coef_value(&def, "N_rdot");
    if (!isfinite(Yvd)) {
        Xud = -def.added_mass[0];
        Yvd = -def.added_mass[7];
        Nrd = -def.added_mass[35];
    }
    printf("ident geometry (L %.3f d %.3f): a %.4f b %.4f e %.4f k1 %.4f k2 %.4f k' %.4f\n"
           "  X_udot %.3f (remus100 %.3f)  Y_vdot = Z_wdot %.2f (%.2f)  M_qdot = N_rdot %.3f "
           "(%.3f)\n  rigid cylinder Ixx %.4f Iyy %.3f (remus100 %.4f, %.3f)\n",
           def.length_m, def.diameter_m, gm.a, gm.b, gm.ecc, gm.k1, gm.k2, gm.kprime, gm.X_udot,
           Xud, gm.Y_vdot, Yvd, gm.N_rdot, Nrd, gm.Ixx, gm.Iyy, def.inertia_cg[0],
           def.inertia_cg[4]);
    ck_assert(fabs(4.0 / 3 * M_PI * gm.a * gm.b * gm.b * def.rho_kgm3 - gm.displaced_kg) <
              1e-9 * gm.displaced_kg);
    ck_assert(gm.K_pdot == 0);
    /* a slender spheroid's transverse added mass is about the displaced mass: the
     * published Y_vdot within 30 %; axial and rotational terms depend on the nose and
     * tail shapes the ellipsoid smooths away (Prestero's are by strip theory), so a
     * factor 2 there */
    ck_assert_msg(fabs(gm.Y_vdot / Yvd - 1) < 0.30, "Y_vdot %g vs %g", gm.Y_vdot, Yvd);
    ck_assert(gm.X_udot / Xud > 0.5 && gm.X_udot / Xud < 2);
    ck_assert(gm.N_rdot / Nrd > 0.4 && gm.N_rdot / Nrd < 2.5);
    ck_assert_int_eq(idn_geometry_from_hull(1.3, 2.0, 30, 1025, &gm, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "diameter_m");
}
END_TEST

/* ---- validation replay ---------------------------------------------------------------- */

static idn_trial trial_of(const trial_log *L)
{
    idn_trial tr = {.t = L->t, .rpm = L->rpm, .delta_r = L->dr, .delta_s = L->ds,
                    .x = L->x, .y = L->y, .n = L->n, .x0 = L->x[0], .y0 = L->y[0],
                    .z0 = L->z[0], .psi0 = L->psi[0], .u0 = L->uw[0]};
    return tr;
}

START_TEST(validation_replay_separates_models)
{
    veh_model *m = tu_load_model("remus100-pvs");
    fly_def d = yaw_trial();
    d.rpm = 1525;
    d.duration_s = 160;
    d.log_every = 5; /* 10 Hz fixes */
    trial_log L;
    fly(m, &d, &L);
    rng g;
    rng_seed(&g, 9, 5);
    add_noise(L.x, L.n, 0.3, &g); /* GPS-like position noise */
    add_noise(L.y, L.n, 0.3, &g);
    idn_trial tr = trial_of(&L);
    double *xh = malloc(L.n * sizeof *xh), *yh = malloc(L.n * sizeof *yh);
    idn_validation good, bad;
    shl_err e;
    ck_assert_msg(idn_validate(m, &tr, d.cur_n, d.cur_e, 0.02, xh, yh, &good, &e) == SHL_OK,
                  "%s", e.msg);
    veh_def def;
    tu_load_def("remus100-pvs", &def, NULL);
    for (int i = 0; i < def.n_fins; i++)
        if (def.fins[i].channel == VEH_RUDDER) {
            def.fins[i].cl_delta *= 0.5;
            def.fins[i].cl_alpha *= 0.5;
        }
    veh_model *mw = malloc(sizeof *mw);
    ck_assert_int_eq(veh_model_init(mw, &def, &e), SHL_OK);
    ck_assert_int_eq(idn_validate(mw, &tr, d.cur_n, d.cur_e, 0.02, NULL, NULL, &bad, &e), SHL_OK);
    idn_validation nocur;
    ck_assert_int_eq(idn_validate(m, &tr, 0, 0, 0.02, NULL, NULL, &nocur, &e), SHL_OK);
    printf("ident validation (remus100-pvs log, %zu samples, %.0f s): own model mean %.3f m "
           "std %.3f max %.3f final %.3f;\n  rudder halved mean %.2f m max %.2f;  current "
           "ignored mean %.2f m\n", L.n, L.t[L.n - 1], good.mean_err_m, good.std_err_m,
           good.max_err_m, good.final_err_m, bad.mean_err_m, bad.max_err_m, nocur.mean_err_m);
    ck_assert(good.mean_err_m < 1.0);
    ck_assert(bad.mean_err_m > 5 * good.mean_err_m && bad.mean_err_m > 3);
    ck_assert(nocur.mean_err_m > 5 * good.mean_err_m);
    ck_assert(fabs(xh[L.n - 1] - L.x[L.n - 1]) < 3 && fabs(yh[L.n - 1] - L.y[L.n - 1]) < 3);
    free(xh);
    free(yh);
    free(mw);
    log_free(&L);
    free(m);
}
END_TEST

/* ---- bad logs ------------------------------------------------------------------------ */

static void expect(shl_code c, const shl_err *e, const char *field, const char *words)
{
    ck_assert_int_eq(c, SHL_EINVAL);
    ck_assert_str_eq(e->field, field);
    ck_assert_msg(strstr(e->msg, words) != NULL, "message \"%s\" lacks \"%s\"", e->msg, words);
}

START_TEST(bad_logs_refused_with_field)
{
    const size_t n = 200;
    double t[200], u[200], r[200];
    for (size_t k = 0; k < n; k++) {
        t[k] = 0.1 * k;
        u[k] = k > 50 ? 0.05 : 0;
        r[k] = k > 50 ? 0.02 : 0;
    }
    shl_err e;
    idn_yaw_fit f;
    double tt[200];
    memcpy(tt, t, sizeof tt);
    tt[30] = tt[31];
    expect(idn_fit_yaw(tt, u, r, NULL, n, NULL, &f, &e), &e, "t", "repeats");
    memcpy(tt, t, sizeof tt);
    tt[30] = 3.15;
    expect(idn_fit_yaw(tt, u, r, NULL, n, NULL, &f, &e), &e, "t", "increase");
    memcpy(tt, t, sizeof tt);
    for (size_t k = 100; k < n; k++)
        tt[k] += 5;
    expect(idn_fit_yaw(tt, u, r, NULL, n, NULL, &f, &e), &e, "t", "gap");
    double rr[200];
    memcpy(rr, r, sizeof rr);
    rr[77] = NAN;
    expect(idn_fit_yaw(t, u, rr, NULL, n, NULL, &f, &e), &e, "r", "row 77 is NaN");
    double uu[200];
    memcpy(uu, u, sizeof uu);
    uu[5] = INFINITY;
    expect(idn_fit_yaw(t, uu, r, NULL, n, NULL, &f, &e), &e, "delta_r", "row 5 is infinite");
    expect(idn_fit_yaw(t, u, r, NULL, 10, NULL, &f, &e), &e, "t", "at least 50");
    double cst[200];
    for (size_t k = 0; k < n; k++)
        cst[k] = 0.03;
    expect(idn_fit_yaw(t, cst, r, NULL, n, NULL, &f, &e), &e, "delta_r", "no excitation");
    ck_assert_int_eq(idn_fit_yaw(t, u, r, NULL, IDN_MAX_SAMPLES + 1, NULL, &f, &e), SHL_ERANGE);

    idn_relay_fit rf;
    idn_pitch_model pm = {.J = 8, .k = 6, .b = 14, .u = 1.5};
    expect(idn_fit_relay(t, cst, r, n, IDN_RELAY_DEPTH, 0, &pm, &rf, &e), &e, "delta_s",
           "no excitation");
    expect(idn_fit_relay(t, u, r, n, IDN_RELAY_DEPTH, 0, &pm, &rf, &e), &e, "delta_s",
           "at least 3");
    memcpy(rr, r, sizeof rr);
    rr[3] = NAN;
    expect(idn_fit_relay(t, u, rr, n, IDN_RELAY_DEPTH, 0, &pm, &rf, &e), &e, "z", "row 3");
    pm.u = 0;
    expect(idn_fit_relay(t, u, r, n, IDN_RELAY_DEPTH, 0, &pm, &rf, &e), &e, "model.u", "speed");

    idn_surge_fit sf;
    double su[6] = {1, 1, 1, 2, 2, 2}, sF[6] = {1, 1, 1, 4, 4, 4};
    expect(idn_fit_surge(su, sF, 6, &sf, &e), &e, "u", "at least 3");
    expect(idn_fit_surge(su, sF, 2, &sf, &e), &e, "u", "at least 3");
    sF[4] = NAN;
    expect(idn_fit_surge(su, sF, 6, &sf, &e), &e, "F", "row 4 is NaN");

    idn_validation v;
    idn_trial tr = {.t = t, .rpm = r, .delta_r = u, .delta_s = u, .x = r, .y = NULL, .n = n};
    veh_model *m = tu_load_model("remus100");
    expect(idn_validate(m, &tr, 0, 0, 0.02, NULL, NULL, &v, &e), &e, "y", "missing");
    free(m);
}
END_TEST

Suite *suite_ident(void)
{
    Suite *s = suite_create("ident");
    TCase *tc = tcase_create("ident");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, yaw_steps_recover_nomoto);
    tcase_add_test(tc, yaw_remus_pvs_figures);
    tcase_add_test(tc, yaw_delay_and_uneven_steps);
    tcase_add_test(tc, tow_test_recovers_damping);
    tcase_add_test(tc, relay_recovers_pitch_damping);
    tcase_add_test(tc, relay_six_dof_limit_cycle);
    tcase_add_test(tc, relay_pitch_six_dof_pvs);
    tcase_add_test(tc, ellipsoid_added_mass_remus_sized);
    tcase_add_test(tc, validation_replay_separates_models);
    tcase_add_test(tc, bad_logs_refused_with_field);
    suite_add_tcase(s, tc);
    return s;
}
