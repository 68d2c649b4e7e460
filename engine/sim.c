/* SPDX-License-Identifier: MIT
 * sim.c — the manoeuvre runner and its figures (see sim.h). Everything is accumulated
 * online (circle-fit sums, crossing interpolation), so a run of any length needs no
 * storage. */
#include "sim.h"

#include <math.h>
#include <string.h>

#define R2D (180.0 / M_PI)

sim_def sim_def_default(void)
{
    sim_def d;
    memset(&d, 0, sizeof d);
    d.dt_s = 0.02;
    d.execute_s = 100;
    d.duration_s = 400;
    d.depth_m = 20;
    d.sample_every = 1;
    return d;
}

/* Kåsa's algebraic circle fit, x² + y² + D x + E y + F = 0 in least squares, with the
 * points taken relative to the first one to keep the sums well conditioned. */
typedef struct circle_fit {
    int n;
    double x0, y0;
    double sx, sy, sxx, syy, sxy, sxz, syz, sz;
} circle_fit;

static void circle_add(circle_fit *c, double x, double y)
{
    if (c->n == 0) {
        c->x0 = x;
        c->y0 = y;
    }
    x -= c->x0;
    y -= c->y0;
    double z = x * x + y * y;
    c->n++;
    c->sx += x;
    c->sy += y;
    c->sxx += x * x;
    c->syy += y * y;
    c->sxy += x * y;
    c->sxz += x * z;
    c->syz += y * z;
    c->sz += z;
}

static double circle_diameter(const circle_fit *c)
{
    if (c->n < 10)
        return NAN;
    /* normal equations A [D E F]ᵀ = b */
    double A[9] = {c->sxx, c->sxy, c->sx, c->sxy, c->syy, c->sy, c->sx, c->sy, (double)c->n};
    double b[3] = {-c->sxz, -c->syz, -c->sz};
    double det = A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) +
                 A[2] * (A[3] * A[7] - A[4] * A[6]);
    if (fabs(det) < 1e-30)
        return NAN;
    double x[3];
    for (int k = 0; k < 3; k++) {
        double M[9];
        memcpy(M, A, sizeof M);
        for (int i = 0; i < 3; i++)
            M[3 * i + k] = b[i];
        x[k] = (M[0] * (M[4] * M[8] - M[5] * M[7]) - M[1] * (M[3] * M[8] - M[5] * M[6]) +
                M[2] * (M[3] * M[7] - M[4] * M[6])) /
               det;
    }
    double r2 = x[0] * x[0] / 4 + x[1] * x[1] / 4 - x[2];
    return r2 > 0 ? 2 * sqrt(r2) : NAN;
}

static double wrap_pi(double a)
{
    while (a > M_PI)
        a -= 2 * M_PI;
    while (a <= -M_PI)
        a += 2 * M_PI;
    return a;
}

/* Where the heading change crossed `level` between two samples (change c0 at (x0, y0),
 * c1 at (x1, y1)): the advance along the heading at the execute and the transfer toward
 * the turn, from the execute point (px, py). */
static void crossing(double level, double c0, double c1, double x0, double y0, double x1,
                     double y1, double px, double py, double psi, double sign, double *advance,
                     double *transfer)
{
    double f = (level - c0) / (c1 - c0);
    double dx = x0 + f * (x1 - x0) - px, dy = y0 + f * (y1 - y0) - py;
    double c = cos(psi), sn = sin(psi);
    *advance = dx * c + dy * sn;
    *transfer = sign * (-dx * sn + dy * c);
}

/* Velocity through the water in NED, of a vehicle in state s. */
static void water_relative_velocity(const env *en, const veh_state *s, double out[3])
{
    double R[9], vg[3], vn[3], an[3];
    veh_rotation_q(s->q, R);
    for (int i = 0; i < 3; i++)
        vg[i] = R[3 * i] * s->nu[0] + R[3 * i + 1] * s->nu[1] + R[3 * i + 2] * s->nu[2];
    env_water_velocity(en, 0, s->eta, vg, vn, an);
    for (int i = 0; i < 3; i++)
        out[i] = vg[i] - vn[i];
}

static shl_code check(const sim_def *d, shl_err *e)
{
    if (!(d->dt_s > 0) || d->dt_s > 1)
        return shl_fail(e, SHL_EINVAL, "dt", "time step must be in (0, 1] s");
    if (!(d->duration_s > 0) || d->duration_s > 1e6)
        return shl_fail(e, SHL_EINVAL, "duration", "duration must be in (0, 1e6] s");
    if (d->duration_s / d->dt_s > 1e9)
        return shl_fail(e, SHL_EINVAL, "duration", "more than 1e9 steps");
    if (!(d->execute_s >= 0) || d->execute_s >= d->duration_s)
        return shl_fail(e, SHL_EINVAL, "execute-at", "execute time must be ≥ 0 and before the end of the run");
    if (!isfinite(d->rpm) || fabs(d->rpm) > 20000)
        return shl_fail(e, SHL_EINVAL, "rpm", "rpm must be within ±20000");
    if (!isfinite(d->throttle) || fabs(d->throttle) > 1)
        return shl_fail(e, SHL_EINVAL, "throttle", "throttle must be in [−1, 1]");
    if (!isfinite(d->rudder_rad) || fabs(d->rudder_rad) > M_PI / 2 || !isfinite(d->stern_rad) ||
        fabs(d->stern_rad) > M_PI / 2)
        return shl_fail(e, SHL_EINVAL, "rudder-deg", "angles must be within ±90°");
    if (d->zigzag && (!(d->zz_rudder_rad > 0) || !(d->zz_switch_rad > 0) ||
                      d->zz_rudder_rad > M_PI / 2 || d->zz_switch_rad > M_PI))
        return shl_fail(e, SHL_EINVAL, "zigzag", "zig-zag A/B needs 0 < A ≤ 90° and 0 < B ≤ 180°");
    if (!isfinite(d->depth_m) || d->depth_m < 0 || d->depth_m > 11000)
        return shl_fail(e, SHL_EINVAL, "depth", "initial depth must be 0..11000 m");
    if (d->sample_every < 1)
        return shl_fail(e, SHL_EINVAL, "sample_every", "must be ≥ 1");
    if ((d->hold_depth || d->hold_heading) && !d->ap)
        return shl_fail(e, SHL_EINVAL, "autopilot", "holding depth or heading needs the vehicle's autopilot");
    return SHL_OK;
}

shl_code sim_run(const veh_model *m, env *en, const sim_def *d, sim_sample_fn fn, void *user,
                 sim_summary *out, shl_err *e)
{
    shl_code rc = check(d, e);
    if (rc)
        return rc;
    sim_summary S;
    memset(&S, 0, sizeof S);
    S.approach_speed_mps = S.steady_speed_mps = S.steady_yaw_rate_dps = S.steady_roll_deg = NAN;
    S.steady_pitch_deg = S.turning_diameter_m = S.advance_m = S.transfer_m = NAN;
    S.tactical_diameter_m = S.speed_loss_ratio = S.first_overshoot_deg = NAN;
    S.second_overshoot_deg = S.initial_turning_time_s = S.steady_rpm = NAN;

    veh_state s = veh_state_at_rest(d->depth_m, d->psi0_rad);
    veh_cmd cmd;
    memset(&cmd, 0, sizeof cmd);
    cmd.mode = d->mode;
    cmd.rpm = d->rpm;
    cmd.motor_u = d->throttle;

    long steps = lround(d->duration_s / d->dt_s);
    long k_exec = lround(d->execute_s / d->dt_s);
    /* steady window: the last third of the time after the execute */
    long k_steady = k_exec + (2 * (steps - k_exec)) / 3;
    S.steady_window_s = k_steady * d->dt_s;

    double xw = 0, yw = 0; /* position through the water */
    double px0 = 0, py0 = 0, psi_exec = 0, psi_unw = d->psi0_rad, psi_prev = d->psi0_rad;
    double turn_sign = 1, prev_change = 0, prev_xw = 0, prev_yw = 0;
    int got90 = 0, got180 = 0;
    circle_fit cf;
    memset(&cf, 0, sizeof cf);
    double sum_u = 0, sum_r = 0, sum_phi = 0, sum_theta = 0, sum_rpm = 0;
    long n_short = 0;
    long n_steady = 0;
    int zz_phase = 0; /* reversals done */
    ctl_autopilot ap_state;
    ctl_autopilot_init(&ap_state);
    int manoeuvre = d->zigzag || d->rudder_rad != 0;
    double zz_rudder = d->zz_rudder_rad, zz_extreme = 0;

    for (long k = 0; k <= steps; k++) {
        if (k == k_exec) {
            veh_loads L;
            veh_eval(m, en, &s, &L, NULL);
            S.approach_speed_mps = sqrt(L.nu_r[0] * L.nu_r[0] + L.nu_r[1] * L.nu_r[1] +
                                        L.nu_r[2] * L.nu_r[2]);
            px0 = xw;
            py0 = yw;
            psi_exec = psi_unw;
            if (d->zigzag) {
                cmd.delta_rad[VEH_RUDDER] = zz_rudder;
                turn_sign = 1;
            } else {
                cmd.delta_rad[VEH_RUDDER] = d->rudder_rad;
                turn_sign = d->rudder_rad >= 0 ? 1 : -1;
            }
            cmd.delta_rad[VEH_STERN] = d->stern_rad;
        }
        if (k > k_exec) {
            double change = psi_unw - psi_exec;
            double lat = turn_sign * change;
            /* advance and transfer at 90°, tactical diameter at 180° (interpolated) */
            if (!d->zigzag && d->rudder_rad != 0) {
                if (!got90 && lat >= M_PI / 2) {
                    crossing(M_PI / 2, prev_change, lat, prev_xw, prev_yw, xw, yw, px0, py0,
                             psi_exec, turn_sign, &S.advance_m, &S.transfer_m);
                    got90 = 1;
                }
                if (!got180 && lat >= M_PI) {
                    double adv180;
                    crossing(M_PI, prev_change, lat, prev_xw, prev_yw, xw, yw, px0, py0,
                             psi_exec, turn_sign, &adv180, &S.tactical_diameter_m);
                    got180 = 1;
                }
            }
            prev_change = lat;
            if (d->zigzag) {
                /* A/B zig-zag: reverse the rudder each time the heading change reaches
                 * ±B; an overshoot is how far the heading goes past B after a reversal. */
                if (zz_rudder > 0 && change >= d->zz_switch_rad) {
                    zz_rudder = -d->zz_rudder_rad;
                    zz_phase++;
                    if (zz_phase == 1)
                        S.initial_turning_time_s = k * d->dt_s - d->execute_s;
                    if (zz_phase == 3)
                        S.second_overshoot_deg = (zz_extreme - d->zz_switch_rad) * R2D;
                    zz_extreme = change;
                } else if (zz_rudder < 0 && change <= -d->zz_switch_rad) {
                    zz_rudder = d->zz_rudder_rad;
                    zz_phase++;
                    if (zz_phase == 2)
                        S.first_overshoot_deg = (zz_extreme - d->zz_switch_rad) * R2D;
                    zz_extreme = -change;
                }
                if (zz_phase == 1 && change > zz_extreme)
                    zz_extreme = change;
                if (zz_phase == 2 && -change > zz_extreme)
                    zz_extreme = -change;
                cmd.delta_rad[VEH_RUDDER] = zz_rudder;
            }
        }
        if (k >= k_steady) {
            veh_loads L;
            veh_eval(m, en, &s, &L, NULL);
            sum_u += sqrt(L.nu_r[0] * L.nu_r[0] + L.nu_r[1] * L.nu_r[1] + L.nu_r[2] * L.nu_r[2]);
            sum_r += s.nu[5];
            sum_phi += s.eta[3];
            sum_theta += s.eta[4];
            sum_rpm += s.omega_radps * 60 / (2 * M_PI);
            n_short += veh_thrust_short(m, &cmd, &s);
            n_steady++;
            circle_add(&cf, xw, yw);
        }
        if (fn && k % d->sample_every == 0) {
            sim_sample smp;
            smp.t_s = k * d->dt_s;
            memcpy(smp.eta, s.eta, sizeof smp.eta);
            memcpy(smp.nu, s.nu, sizeof smp.nu);
            smp.rpm = s.omega_radps * 60 / (2 * M_PI);
            smp.delta_r = s.delta[VEH_RUDDER];
            smp.delta_s = s.delta[VEH_STERN];
            fn(user, &smp);
        }
        if (k == steps)
            break;
        if (d->ap && (d->hold_depth || d->hold_heading)) {
            /* the autopilot's stern plane (and rudder, while it holds the heading); the
             * thrust stays the run's */
            veh_loads La;
            veh_eval(m, en, &s, &La, NULL);
            ctl_measure me = ctl_measure_from_state(&s, La.nu_r, en->def.floor_m);
            ctl_setpoint sp;
            memset(&sp, 0, sizeof sp);
            sp.heading_rad = d->psi0_rad;
            sp.vertical = CTL_DEPTH;
            sp.depth_m = d->depth_m;
            sp.speed = CTL_RPM;
            sp.rpm = d->rpm;
            veh_cmd ac = cmd;
            ctl_autopilot_step(d->ap, &ap_state, &me, &sp, d->dt_s, &ac);
            if (d->hold_depth)
                cmd.delta_rad[VEH_STERN] = ac.delta_rad[VEH_STERN];
            if (d->hold_heading && (!manoeuvre || k < k_exec))
                cmd.delta_rad[VEH_RUDDER] = ac.delta_rad[VEH_RUDDER];
        }
        /* water-relative position: ground velocity less the water's, averaged over the
         * step ends */
        double vr0[3], vr1[3];
        water_relative_velocity(en, &s, vr0);
        prev_xw = xw;
        prev_yw = yw;
        veh_step(m, en, &cmd, d->dt_s, &s);
        env_step(en);
        if (s.events & VEH_EV_BOTTOM)
            S.bottom_contacts++;
        if (s.events & VEH_EV_SURFACE)
            S.surfacings++;
        water_relative_velocity(en, &s, vr1);
        xw += 0.5 * d->dt_s * (vr0[0] + vr1[0]);
        yw += 0.5 * d->dt_s * (vr0[1] + vr1[1]);
        psi_unw += wrap_pi(s.eta[5] - psi_prev);
        psi_prev = s.eta[5];
    }
    if (n_steady > 0) {
        S.steady_speed_mps = sum_u / n_steady;
        S.steady_yaw_rate_dps = sum_r / n_steady * R2D;
        S.steady_roll_deg = sum_phi / n_steady * R2D;
        S.steady_pitch_deg = sum_theta / n_steady * R2D;
        S.steady_rpm = sum_rpm / n_steady;
        if (S.approach_speed_mps > 1e-6)
            S.speed_loss_ratio = S.steady_speed_mps / S.approach_speed_mps;
    }
    /* A circle needs a held rudder and the steady window to cover a good part of a turn. */
    double window_turn = fabs(sum_r / (n_steady ? n_steady : 1)) * (steps - k_steady) * d->dt_s;
    if (!d->zigzag && d->rudder_rad != 0 && window_turn > M_PI / 2)
        S.turning_diameter_m = circle_diameter(&cf);
    S.final_depth_m = s.eta[2];
    /* short for most of the steady window: the set point is out of the shaft's reach */
    S.rpm_reached = d->mode == VEH_CMD_RPM ? !(n_short > n_steady / 2) : -1;
    *out = S;
    return SHL_OK;
}
