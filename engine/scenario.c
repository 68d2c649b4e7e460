/* SPDX-License-Identifier: MIT
 * scenario.c — step-response scenarios and their figures (see scenario.h). The fuzzy
 * variants replace one loop of the executive level by a rule base: the heading PID by
 * seed 000's course regulator (Table 2.2), or the outer depth loop by depth.fz; the
 * rest of the autopilot stays as it is. */
#include "scenario.h"

#include <math.h>
#include <string.h>

#define R2D (180.0 / M_PI)
#define D2R (M_PI / 180.0)

scn_def scn_def_default(scn_kind kind)
{
    scn_def d;
    memset(&d, 0, sizeof d);
    d.kind = kind;
    d.dt_s = 0.02;
    d.step_at_s = 60;
    d.duration_s = 240;
    d.step = kind == SCN_HEADING_STEP ? 30 * D2R : 2.25;
    d.rpm = 1500;
    d.depth_m = 10;
    d.course_lead_s = 2.0;
    d.sample_every = 1;
    return d;
}

static double clampd(double x, double lim)
{
    return x > lim ? lim : (x < -lim ? -lim : x);
}

shl_code scn_run_step(const veh_model *m, const ctl_autopilot_def *ap, const scn_rules *rules,
                      env *en, const scn_def *d, scn_sample_fn fn, void *user,
                      scn_step_summary *out, shl_err *e)
{
    if (!(d->dt_s > 0) || d->dt_s > 1)
        return shl_fail(e, SHL_EINVAL, "dt", "time step must be in (0, 1] s");
    if (!(d->duration_s > d->step_at_s + 30) || d->duration_s > 1e5 || d->step_at_s < 0)
        return shl_fail(e, SHL_EINVAL, "duration", "need step_at ≥ 0 and duration ≥ step_at + 30 s");
    if (!isfinite(d->step) || d->step == 0 || fabs(d->step) > (d->kind == SCN_HEADING_STEP ? M_PI : 100))
        return shl_fail(e, SHL_EINVAL, "step", "step must be non-zero (≤ 180° or ≤ 100 m)");
    if (!(d->depth_m > 0) || d->depth_m > 11000)
        return shl_fail(e, SHL_EINVAL, "depth", "start depth must be > 0");
    if (d->controller == SCN_FUZZY &&
        ((d->kind == SCN_HEADING_STEP && !(rules && rules->course)) ||
         (d->kind == SCN_DEPTH_STEP && !(rules && rules->depth))))
        return shl_fail(e, SHL_EINVAL, "controller", "fuzzy controller needs its rule base");
    if (d->sample_every < 1)
        return shl_fail(e, SHL_EINVAL, "sample_every", "must be ≥ 1");

    veh_state s = veh_state_at_rest(d->depth_m, 0);
    ctl_autopilot a;
    ctl_autopilot_init(&a);
    ctl_setpoint sp;
    memset(&sp, 0, sizeof sp);
    sp.depth_m = d->depth_m;
    sp.rpm = d->rpm;
    veh_cmd cmd;
    memset(&cmd, 0, sizeof cmd);

    long steps = lround(d->duration_s / d->dt_s), k_step = lround(d->step_at_s / d->dt_s);
    long k_last20 = steps - lround(20.0 / d->dt_s);
    double start = 0, target = 0;
    int got10 = 0, got90 = 0;
    double t10 = NAN, t90 = NAN, last_out = d->step_at_s, over = 0, err_sum = 0, z_ref = 0;
    long n_err = 0;
    scn_step_summary S;
    memset(&S, 0, sizeof S);
    double band = 0.05 * fabs(d->step);

    for (long k = 0; k <= steps; k++) {
        double t = k * d->dt_s;
        veh_loads L;
        veh_eval(m, en, &s, &L, NULL);
        ctl_measure me = ctl_measure_from_state(&s, L.nu_r, en->def.floor_m);
        double value = d->kind == SCN_HEADING_STEP ? s.eta[5] : s.eta[2];
        if (k == k_step) {
            start = d->kind == SCN_HEADING_STEP ? 0 : d->depth_m;
            target = start + d->step;
            z_ref = s.eta[2];
            if (d->kind == SCN_HEADING_STEP)
                sp.heading_rad = ctl_wrap(target);
            else
                sp.depth_m = target;
        }
        /* control */
        ctl_autopilot_step(ap, &a, &me, &sp, d->dt_s, &cmd);
        if (d->controller == SCN_FUZZY && d->kind == SCN_HEADING_STEP) {
            cmd.delta_rad[VEH_RUDDER] =
                agt_course_rudder(rules->course, me.psi, sp.heading_rad, me.r, d->course_lead_s,
                                  ap->heading.out_limit);
        } else if (d->controller == SCN_FUZZY && d->kind == SCN_DEPTH_STEP) {
            double in[2], th;
            int iez = fz_find_var(rules->depth, "ez"), idz = fz_find_var(rules->depth, "dz");
            in[iez] = sp.depth_m - me.z;
            in[idz] = me.w_down;
            fz_eval(rules->depth, in, &th);
            double theta_d = clampd(th * D2R, ap->pitch_max_rad);
            cmd.delta_rad[VEH_STERN] =
                ctl_pid_update(&ap->pitch, &a.pitch, me.theta - theta_d, -me.q, d->dt_s);
        }
        if (k >= k_step) {
            double err = d->kind == SCN_HEADING_STEP ? ctl_wrap(target - value) : target - value;
            double progress = (d->step - err) / d->step; /* 0 at start, 1 at target */
            if (!got10 && progress >= 0.1) {
                t10 = t;
                got10 = 1;
            }
            if (!got90 && progress >= 0.9) {
                t90 = t;
                got90 = 1;
            }
            if (progress - 1 > over)
                over = progress - 1;
            if (fabs(err) > band)
                last_out = t;
            if (k >= k_last20) {
                err_sum += err;
                n_err++;
            }
            if (fabs(cmd.delta_rad[VEH_RUDDER]) > S.max_rudder_rad)
                S.max_rudder_rad = fabs(cmd.delta_rad[VEH_RUDDER]);
            if (fabs(cmd.delta_rad[VEH_STERN]) > S.max_stern_rad)
                S.max_stern_rad = fabs(cmd.delta_rad[VEH_STERN]);
            if (d->kind == SCN_HEADING_STEP && fabs(s.eta[2] - z_ref) > S.max_depth_excursion_m)
                S.max_depth_excursion_m = fabs(s.eta[2] - z_ref);
        }
        if (fn && k % d->sample_every == 0) {
            scn_sample smp;
            smp.t_s = t;
            smp.setpoint = d->kind == SCN_HEADING_STEP ? sp.heading_rad : sp.depth_m;
            smp.value = value;
            smp.rudder_rad = s.delta[VEH_RUDDER];
            smp.stern_rad = s.delta[VEH_STERN];
            smp.heading_rad = s.eta[5];
            smp.depth_m = s.eta[2];
            smp.pitch_rad = s.eta[4];
            smp.speed_mps = me.speed_mps;
            fn(user, &smp);
        }
        if (k == steps)
            break;
        veh_step(m, en, &cmd, d->dt_s, &s);
        env_step(en);
    }
    S.rise_time_s = (got10 && got90) ? t90 - t10 : NAN;
    S.overshoot_ratio = over;
    S.settling_time_s = last_out >= d->duration_s - 20 ? NAN : last_out - d->step_at_s;
    S.steady_error = n_err ? err_sum / n_err : NAN;
    *out = S;
    return SHL_OK;
}

scn_pair_def scn_pair_def_default(scn_pair_kind kind)
{
    scn_pair_def d;
    memset(&d, 0, sizeof d);
    d.kind = kind;
    d.agent = agt_def_default();
    d.dt_s = 0.02;
    d.duration_s = kind == SCN_SINE ? 420 : 300;
    d.disturb_at_s = 30;
    d.speed_mps = 1.5;
    d.depth_m = 10;
    d.shift_m = kind == SCN_ADHESION ? -5 : 6;
    d.ramp_s = 20;
    d.amplitude_m = 10;
    d.period_s = 120;
    d.sample_every = 1;
    return d;
}

/* The neighbour's offset to starboard of the own start line at time t. */
static double neighbour_offset(const scn_pair_def *d, double t)
{
    double y0 = d->agent.set_distance_m;
    if (t <= d->disturb_at_s)
        return y0;
    double u = t - d->disturb_at_s;
    if (d->kind == SCN_SINE)
        return y0 + d->amplitude_m * sin(2 * M_PI * u / d->period_s);
    double f = u >= d->ramp_s ? 1 : 0.5 - 0.5 * cos(M_PI * u / d->ramp_s);
    return y0 + f * d->shift_m;
}

shl_code scn_run_pair(const veh_model *m, const ctl_autopilot_def *ap, const scn_rules *rules,
                      env *en, const scn_pair_def *d, scn_pair_fn fn, void *user,
                      scn_pair_summary *out, shl_err *e)
{
    if (!(d->dt_s > 0) || d->dt_s > 1)
        return shl_fail(e, SHL_EINVAL, "dt", "time step must be in (0, 1] s");
    if (!(d->duration_s > d->disturb_at_s + 60) || d->duration_s > 1e5 || d->disturb_at_s < 0)
        return shl_fail(e, SHL_EINVAL, "duration", "need duration ≥ disturbance time + 60 s");
    if (!(d->agent.set_distance_m > 1) || d->agent.set_distance_m > 500)
        return shl_fail(e, SHL_EINVAL, "set_distance", "set distance must be 1..500 m");
    if (!(d->speed_mps > 0.1) || d->speed_mps > 5)
        return shl_fail(e, SHL_EINVAL, "speed", "group speed must be 0.1..5 m/s");
    if (!(d->ramp_s > 0) || !(d->period_s > 0) || !isfinite(d->shift_m) || !isfinite(d->amplitude_m))
        return shl_fail(e, SHL_EINVAL, "ramp", "ramp and period must be > 0");
    if (d->agent.controller == AGT_FUZZY && !(rules && rules->distance && rules->course))
        return shl_fail(e, SHL_EINVAL, "controller", "fuzzy agent needs distance.fz and course.fz");
    if (d->sample_every < 1)
        return shl_fail(e, SHL_EINVAL, "sample_every", "must be ≥ 1");

    /* the own vehicle starts at cruise on the group course */
    veh_state s = veh_state_at_rest(d->depth_m, 0);
    s.nu[0] = d->speed_mps;
    s.omega_radps = ap->rpm_per_mps * d->speed_mps * 2 * M_PI / 60;
    agt_state as;
    agt_init(&as, &d->agent);
    ctl_autopilot a;
    ctl_autopilot_init(&a);
    veh_cmd cmd;
    memset(&cmd, 0, sizeof cmd);
    /* the band is the agent's tolerance, seed 000's 0.5 m, in every scenario (the sine's
     * used to be widened to 1 m without saying so) */
    double band = d->agent.tolerance_m;
    double t_period = d->disturb_at_s + d->period_s, worst_late = 0;
    long n_late = 0, in_late = 0;
    double set = d->agent.set_distance_m;
    long steps = lround(d->duration_s / d->dt_s);
    double sum2 = 0, min_sep = INFINITY, last_out = d->disturb_at_s, over = 0;
    long n2 = 0;
    int regained = 0;
    /* errors after settling are only known at the end: keep the running worst per
     * "last time outside the band" */
    double worst_since_out = 0;
    /* rudder activity */
    long crossings = 0, reversals = 0, saturated = 0, n_act = 0;
    double rate_sum = 0, prev_delta = s.delta[VEH_RUDDER], prev_move = 0;
    double rmax = m->def.drive[VEH_RUDDER].max_rad;
    for (long k = 0; k <= steps; k++) {
        double t = k * d->dt_s;
        if (k > 0) {
            double dl = s.delta[VEH_RUDDER], mv = dl - prev_delta;
            if ((dl > 0 && prev_delta < 0) || (dl < 0 && prev_delta > 0))
                crossings++;
            if (fabs(mv) > 1e-9) {
                if (mv * prev_move < 0)
                    reversals++;
                prev_move = mv;
            }
            rate_sum += fabs(mv) / d->dt_s;
            if (fabs(dl) >= rmax * (1 - 1e-9))
                saturated++;
            n_act++;
            prev_delta = dl;
        }
        double nb_x = d->speed_mps * t, nb_y = neighbour_offset(d, t);
        double dist = hypot(nb_x - s.eta[0], nb_y - s.eta[1]);
        double err = dist - set;
        if (dist < min_sep)
            min_sep = dist;
        if (d->kind == SCN_SINE && t >= t_period) {
            n_late++;
            in_late += fabs(err) <= band;
            if (fabs(err) > worst_late)
                worst_late = fabs(err);
        }
        if (t >= d->disturb_at_s) {
            sum2 += err * err;
            n2++;
            if (fabs(err) > band) {
                last_out = t;
                worst_since_out = 0;
            } else if (fabs(err) > worst_since_out) {
                worst_since_out = fabs(err);
            }
            if (d->kind != SCN_SINE) {
                /* overshoot: past the set distance on the far side, once regained */
                double beyond = d->kind == SCN_ADHESION ? err : -err;
                double toward = d->kind == SCN_ADHESION ? -err : err;
                if (!regained && t > d->disturb_at_s + d->ramp_s && toward <= 0)
                    regained = 1;
                if (regained && beyond > over)
                    over = beyond;
            }
        }
        veh_loads L;
        veh_eval(m, en, &s, &L, NULL);
        ctl_measure me = ctl_measure_from_state(&s, L.nu_r, en->def.floor_m);
        agt_step(&d->agent, &as, rules ? rules->distance : NULL, rules ? rules->course : NULL, ap,
                 &a, &me, s.eta[0], s.eta[1], nb_x, nb_y, 0, d->speed_mps, d->depth_m, d->dt_s, &cmd);
        if (fn && k % d->sample_every == 0) {
            scn_pair_sample smp = {t, dist, as.d_m, set, s.delta[VEH_RUDDER] * R2D,
                                   as.deviation_rad * R2D, as.mode};
            fn(user, &smp);
        }
        if (k == steps)
            break;
        veh_step(m, en, &cmd, d->dt_s, &s);
        env_step(en);
    }
    scn_pair_summary S;
    S.rms_distance_error_m = n2 ? sqrt(sum2 / n2) : NAN;
    S.min_separation_m = min_sep;
    S.band_m = band;
    double minutes = n_act * d->dt_s / 60;
    S.rudder_sign_changes_per_min = minutes > 0 ? crossings / minutes : NAN;
    S.rudder_reversals_per_min = minutes > 0 ? reversals / minutes : NAN;
    S.rudder_mean_rate_dps = n_act ? rate_sum / n_act * R2D : NAN;
    S.rudder_saturated_frac = n_act ? (double)saturated / n_act : NAN;
    S.settling_time_s = last_out >= d->duration_s - 30 ? NAN : last_out - d->disturb_at_s;
    S.max_error_after_settling_m = isfinite(S.settling_time_s) ? worst_since_out : NAN;
    S.max_error_after_first_period_m = S.within_band_frac = S.miss_m = NAN;
    S.needed_deviation_deg = S.needed_error_m = NAN;
    if (d->kind == SCN_SINE && n_late > 0) {
        S.max_error_after_first_period_m = worst_late;
        S.within_band_frac = (double)in_late / n_late;
        S.miss_m = worst_late > band ? worst_late - band : 0;
        double v_lat = 2 * M_PI * fabs(d->amplitude_m) / d->period_s;
        double need = atan(v_lat / d->speed_mps);
        S.needed_deviation_deg = need * R2D;
        for (int i = 0; i <= 1000; i++) { /* e from 0 to 10 m, either side */
            double ee = 0.01 * i, dev = 0;
            if (d->agent.controller == AGT_FUZZY) {
                double in[2], o1, o2;
                in[fz_find_var(rules->distance, "dd")] = 0;
                in[fz_find_var(rules->distance, "e")] = ee;
                fz_eval(rules->distance, in, &o1);
                in[fz_find_var(rules->distance, "e")] = -ee;
                fz_eval(rules->distance, in, &o2);
                dev = fmin(fabs(o1), fabs(o2)) * D2R;
            } else {
                dev = fmin(d->agent.pd_kp * ee, d->agent.max_deviation_rad);
            }
            if (dev >= need) {
                S.needed_error_m = ee;
                break;
            }
        }
    }
    if (d->kind == SCN_SINE)
        S.max_overshoot_ratio = S.max_error_after_first_period_m / d->amplitude_m;
    else
        S.max_overshoot_ratio = over / fabs(d->shift_m);
    *out = S;
    return SHL_OK;
}

scn_formation_def scn_formation_def_default(void)
{
    scn_formation_def d;
    memset(&d, 0, sizeof d);
    d.kind = FRM_LINE_ABREAST;
    d.follower = frm_def_default();
    d.threat = thr_def_default();
    d.n_followers = 2;
    d.spacing_m = 15;
    d.speed_mps = 1.5;
    d.depth_m = 10;
    d.turn_at_s = 60;
    d.turn_deg = 90;
    d.turn_rate_dps = 1.5;
    d.duration_s = 300;
    d.dt_s = 0.02;
    d.sample_every = 25;
    return d;
}

shl_code scn_run_formation(const veh_model *m, const ctl_autopilot_def *ap, const scn_rules *rules,
                           env *en, const scn_formation_def *d, scn_formation_fn fn, void *user,
                           scn_formation_summary *out, shl_err *e)
{
    if (d->n_followers < 1 || d->n_followers > SCN_MAX_FOLLOWERS)
        return shl_fail(e, SHL_EINVAL, "followers", "1..%d followers", SCN_MAX_FOLLOWERS);
    if (!(d->spacing_m >= 2 * d->threat.safety_radius_m) || d->spacing_m > 500)
        return shl_fail(e, SHL_EINVAL, "spacing", "spacing must be at least twice the safety radius and ≤ 500 m");
    if (!(d->speed_mps > 0.2) || d->speed_mps > 5 || !(d->turn_rate_dps > 0) ||
        fabs(d->turn_deg) > 360 || !(d->duration_s > d->turn_at_s) || d->duration_s > 1e5 ||
        !(d->dt_s > 0) || d->dt_s > 1 || d->sample_every < 1)
        return shl_fail(e, SHL_EINVAL, "formation", "speed 0.2..5 m/s, turn rate > 0, |turn| ≤ 360°, duration after the turn");
    if (!rules || !rules->threat || (d->follower.controller == AGT_FUZZY && (!rules->distance || !rules->course)))
        return shl_fail(e, SHL_EINVAL, "controller", "needs threat.fz (and distance.fz, course.fz for fuzzy)");
    int nv = d->n_followers + 1;
    veh_state s[SCN_MAX_FOLLOWERS + 1];
    ctl_autopilot a[SCN_MAX_FOLLOWERS + 1];
    frm_state fs[SCN_MAX_FOLLOWERS + 1];
    thr_state ts[SCN_MAX_FOLLOWERS + 1];
    double ox[SCN_MAX_FOLLOWERS + 1], oy[SCN_MAX_FOLLOWERS + 1];
    veh_cmd cmd[SCN_MAX_FOLLOWERS + 1];
    memset(cmd, 0, sizeof cmd);
    double omega0 = ap->rpm_per_mps * d->speed_mps * 2 * M_PI / 60;
    for (int i = 0; i < nv; i++) {
        ox[i] = oy[i] = 0;
        if (i > 0)
            frm_offset(d->kind, i, d->spacing_m, &ox[i], &oy[i]);
        s[i] = veh_state_at_rest(d->depth_m, 0);
        s[i].eta[0] = ox[i];
        s[i].eta[1] = oy[i];
        s[i].nu[0] = d->speed_mps;
        s[i].omega_radps = omega0;
        ctl_autopilot_init(&a[i]);
        frm_init(&fs[i]);
        thr_init(&ts[i]);
    }
    scn_formation_summary S;
    memset(&S, 0, sizeof S);
    S.min_separation_m = INFINITY;
    double sum2 = 0;
    long n2 = 0;
    long steps = lround(d->duration_s / d->dt_s);
    double turn_end = d->turn_at_s + fabs(d->turn_deg) / d->turn_rate_dps;
    for (long k = 0; k <= steps; k++) {
        double t = k * d->dt_s;
        /* the leader's course: a ramp through the turn */
        double frac = t <= d->turn_at_s ? 0 : (t >= turn_end ? 1 : (t - d->turn_at_s) / (turn_end - d->turn_at_s));
        double lpsi = ctl_wrap(frac * d->turn_deg * D2R);
        double pos[SCN_MAX_FOLLOWERS + 1][3], vel[SCN_MAX_FOLLOWERS + 1][3];
        for (int i = 0; i < nv; i++) {
            double R[9];
            veh_rotation_q(s[i].q, R);
            for (int j = 0; j < 3; j++) {
                pos[i][j] = s[i].eta[j];
                vel[i][j] = R[3 * j] * s[i].nu[0] + R[3 * j + 1] * s[i].nu[1] + R[3 * j + 2] * s[i].nu[2];
            }
        }
        for (int i = 0; i < nv; i++)
            for (int j = i + 1; j < nv; j++) {
                double dd = sqrt((pos[i][0] - pos[j][0]) * (pos[i][0] - pos[j][0]) +
                                 (pos[i][1] - pos[j][1]) * (pos[i][1] - pos[j][1]) +
                                 (pos[i][2] - pos[j][2]) * (pos[i][2] - pos[j][2]));
                if (dd < S.min_separation_m)
                    S.min_separation_m = dd;
            }
        for (int i = 0; i < nv; i++) {
            veh_loads L;
            veh_eval(m, en, &s[i], &L, NULL);
            ctl_measure me = ctl_measure_from_state(&s[i], L.nu_r, en->def.floor_m);
            /* navigation situation: every other vehicle */
            double nbp[SCN_MAX_FOLLOWERS][3], nbv[SCN_MAX_FOLLOWERS][3];
            int nn = 0;
            for (int j = 0; j < nv; j++)
                if (j != i) {
                    memcpy(nbp[nn], pos[j], sizeof nbp[nn]);
                    memcpy(nbv[nn], vel[j], sizeof nbv[nn]);
                    nn++;
                }
            thr_update(&d->threat, &ts[i], rules->threat, pos[i], vel[i], nn,
                       (const double(*)[3])nbp, (const double(*)[3])nbv, en->def.floor_m, 0, NULL);
            if (ts[i].changed)
                S.threat_events++;
            if (ts[i].level_value > S.max_threat)
                S.max_threat = ts[i].level_value;
            int emergency = ts[i].level == THR_CRITICAL;
            double err = 0;
            if (i == 0 || emergency) {
                ctl_setpoint sp;
                memset(&sp, 0, sizeof sp);
                sp.heading_rad = lpsi;
                sp.vertical = CTL_DEPTH;
                sp.depth_m = d->depth_m;
                sp.speed = CTL_SPEED;
                sp.speed_mps = d->speed_mps;
                if (emergency) {
                    thr_emergency(&ts[i], &me, 0.5 * d->speed_mps, 3.0, &sp);
                    S.emergency_steps++;
                }
                ctl_autopilot_step(ap, &a[i], &me, &sp, d->dt_s, &cmd[i]);
            }
            if (i > 0) {
                if (!emergency)
                    frm_follower_step(&d->follower, &fs[i], rules->distance, rules->course, ap, &a[i],
                                      &me, s[i].eta[0], s[i].eta[1], s[0].eta[0], s[0].eta[1],
                                      s[0].eta[5], d->speed_mps, s[0].nu[5], ox[i], oy[i], d->depth_m,
                                      d->dt_s, &cmd[i]);
                else {
                    /* keep the slot errors current while the emergency flies */
                    double c = cos(s[0].eta[5]), sn = sin(s[0].eta[5]);
                    double sx = s[0].eta[0] + c * ox[i] - sn * oy[i], sy = s[0].eta[1] + sn * ox[i] + c * oy[i];
                    fs[i].e_along = c * (sx - s[i].eta[0]) + sn * (sy - s[i].eta[1]);
                    fs[i].e_cross = -sn * (sx - s[i].eta[0]) + c * (sy - s[i].eta[1]);
                }
                err = hypot(fs[i].e_along, fs[i].e_cross);
                if (t >= 10) {
                    sum2 += err * err;
                    n2++;
                    if (err > S.max_offset_error_m)
                        S.max_offset_error_m = err;
                }
            }
            if (fn && k % d->sample_every == 0) {
                scn_formation_sample smp = {t, i, s[i].eta[0], s[i].eta[1], s[i].eta[2], s[i].eta[5],
                                            sqrt(L.nu_r[0] * L.nu_r[0] + L.nu_r[1] * L.nu_r[1]), err,
                                            ts[i].level_value, ts[i].level, emergency};
                fn(user, &smp);
            }
        }
        if (k == steps)
            break;
        for (int i = 0; i < nv; i++)
            veh_step(m, en, &cmd[i], d->dt_s, &s[i]);
        env_step(en);
    }
    S.rms_offset_error_m = n2 ? sqrt(sum2 / n2) : NAN;
    *out = S;
    return SHL_OK;
}
