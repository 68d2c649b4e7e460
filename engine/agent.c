/* SPDX-License-Identifier: MIT
 * agent.c — the group agent of seed 000 Fig. 2.2 (see agent.h). */
#include "agent.h"

#include <math.h>
#include <string.h>

#define D2R (M_PI / 180.0)
#define R2D (180.0 / M_PI)

agt_def agt_def_default(void)
{
    agt_def d;
    memset(&d, 0, sizeof d);
    d.controller = AGT_FUZZY;
    d.set_distance_m = 10;
    d.tolerance_m = 0.5;
    d.deriv_tau_s = 1.0;
    /* The derivative s / (τ s + 1) alone passes sensor noise above 1/τ at gain 1/τ: the
     * 0.035 m of the eq. 2.35 pair became 0.035 m/s of ḋ every step, 2.8° of course
     * demand through K_d and a rudder reversing every other step. A first-order low-pass
     * τ_f = 0.5 s ahead of it makes the derivative s / ((τ s + 1)(τ_f s + 1)), whose
     * white-noise gain is √(Δt / (2 τ τ_f (τ + τ_f))): 0.004 m/s (0.3° through K_d) at
     * Δt = 0.02 s; the proportional path sees 0.005 m. 1 s cost the fuzzy agent 7.6 %
     * overshoot in cohesion (lag in the loop), 0.3 s doubled the PD's rudder reversals.
     * Seed 000 computes ḋ "by the method [83], which involves filtering the received
     * signals" and gives no constant. */
    d.deriv_lp_tau_s = 0.5;
    d.course_lead_s = 2.0;
    d.max_deviation_rad = 30 * D2R;
    d.pd_kp = 20 * D2R; /* 20° per metre of distance error (tuned: 30° per m oscillates) */
    d.pd_kd = 80 * D2R; /* 80° per m/s of the distance rate */
    d.sensor_noise_m = 0.05;
    d.outlier_prob = 0.02;
    d.max_speed_mps = 2.5;
    d.seed = 1;
    return d;
}

void agt_init(agt_state *s, const agt_def *d)
{
    memset(s, 0, sizeof *s);
    rng_seed(&s->rng, d->seed, 0xa9e47);
}

double agt_select_distance(const double d[4])
{
    int best = 0;
    double diff = fabs(d[0] - d[1]);
    for (int i = 1; i < 3; i++) {
        double di = fabs(d[i] - d[i + 1]);
        if (di < diff) {
            diff = di;
            best = i;
        }
    }
    return 0.5 * (d[best] + d[best + 1]);
}

const char *agt_mode_name(agt_mode m)
{
    switch (m) {
    case AGT_ALIGNMENT: return "alignment";
    case AGT_ADHESION: return "adhesion";
    case AGT_COHESION: return "cohesion";
    }
    return "?";
}

double agt_course_rudder(const fz_system *course, double psi, double psi_cmd, double r,
                         double lead_s, double rudder_max_rad)
{
    /* the deviation signal: how far right of the commanded course the vehicle points,
     * led by the yaw rate; Table 2.2 answers PL with a left rudder */
    double err = ctl_wrap(psi - psi_cmd);
    double in[2], rud;
    in[fz_find_var(course, "dev")] = (err + lead_s * r) * R2D;
    in[fz_find_var(course, "err")] = fabs(err) * R2D;
    fz_eval(course, in, &rud);
    if (!(rudder_max_rad > 0))
        return rud * D2R;
    /* Fig. 2.9 draws the output over ±6°, but a centre of gravity never reaches the
     * edge of its universe: the largest output is the centroid of RL alone (4.95°), a
     * third of remus100's 13.6°. The seed's terms are kept and their scale is the
     * vehicle's: the largest output the table can give is the drive's full angle. */
    int rl = fz_find_term(course, course->n_inputs, "RL");
    double top = rl >= 0 ? fz_term_centroid(course, 0, rl) : course->out[0].hi;
    return top > 0 ? rud / top * rudder_max_rad : rud * D2R;
}

void agt_fly(agt_controller c, const fz_system *course, double lead_s, const ctl_autopilot_def *ap,
             ctl_autopilot *a, const ctl_measure *own, double psi_cmd, double v_mps,
             double depth_m, double dt, veh_cmd *cmd)
{
    ctl_setpoint sp;
    memset(&sp, 0, sizeof sp);
    sp.heading_rad = psi_cmd;
    sp.vertical = CTL_DEPTH;
    sp.depth_m = depth_m;
    sp.speed = CTL_SPEED;
    sp.speed_mps = v_mps;
    ctl_autopilot_step(ap, a, own, &sp, dt, cmd);
    if (c == AGT_FUZZY)
        cmd->delta_rad[VEH_RUDDER] =
            agt_course_rudder(course, own->psi, psi_cmd, own->r, lead_s, ap->heading.out_limit);
}

void agt_step(const agt_def *d, agt_state *s, const fz_system *distance, const fz_system *course,
              const ctl_autopilot_def *ap, ctl_autopilot *a, const ctl_measure *own, double x,
              double y, double nb_x, double nb_y, double psi_g, double v_g, double depth_m,
              double dt, veh_cmd *cmd)
{
    /* distance sensors: four readings, one of them now and then spurious */
    double dx = nb_x - x, dy = nb_y - y;
    double truth = hypot(dx, dy);
    for (int i = 0; i < 4; i++) {
        double r = truth + d->sensor_noise_m * rng_normal(&s->rng);
        if (rng_uniform(&s->rng) < d->outlier_prob)
            r = truth * (0.3 + 1.4 * rng_uniform(&s->rng));
        s->readings[i] = r > 0 ? r : 0;
    }
    double dm = agt_select_distance(s->readings);
    s->d_m = dm;
    /* filtered derivative s / (τ s + 1) of the low-passed distance (agt_def_default) */
    if (!s->started) {
        s->filt = s->lp = dm;
        s->started = 1;
    }
    if (d->deriv_lp_tau_s > 0)
        s->lp += (dt < d->deriv_lp_tau_s ? dt / d->deriv_lp_tau_s : 1.0) * (dm - s->lp);
    else
        s->lp = dm;
    s->filt += dt / d->deriv_tau_s * (s->lp - s->filt);
    s->d_rate = (s->lp - s->filt) / d->deriv_tau_s;

    /* the regulators see the low-passed distance: the proportional path passed the raw
     * reading's noise on too (20°/m of K_p on 0.035 m, 1.75° of rudder through the
     * heading loop, every step) */
    double e = d->set_distance_m - s->lp; /* > 0: too close */
    s->mode = e > d->tolerance_m ? AGT_ADHESION : (e < -d->tolerance_m ? AGT_COHESION : AGT_ALIGNMENT);

    /* distance regulator: a deviation from the group course, + toward the neighbour */
    double dev;
    if (d->controller == AGT_FUZZY) {
        double in[2], out;
        in[fz_find_var(distance, "e")] = e;
        in[fz_find_var(distance, "dd")] = s->d_rate;
        fz_eval(distance, in, &out);
        dev = out * D2R;
    } else {
        dev = -d->pd_kp * e + d->pd_kd * s->d_rate;
        dev = dev > d->max_deviation_rad ? d->max_deviation_rad
                                         : (dev < -d->max_deviation_rad ? -d->max_deviation_rad : dev);
    }
    s->deviation_rad = dev;
    /* toward the neighbour is to starboard when it bears to the right of the course */
    double bearing = atan2(dy, dx);
    double side = sin(bearing - psi_g) >= 0 ? 1.0 : -1.0;
    double psi_cmd = ctl_wrap(psi_g + side * dev);
    s->course_cmd_rad = psi_cmd;

    /* the speed is raised to keep pace with the group along its course while the
     * vehicle steers off it */
    double c = cos(psi_cmd - psi_g);
    double v = v_g / (c > 0.7 ? c : 0.7);
    agt_fly(d->controller, course, d->course_lead_s, ap, a, own, psi_cmd,
            v > d->max_speed_mps ? d->max_speed_mps : v, depth_m, dt, cmd);
    s->rudder_rad = cmd->delta_rad[VEH_RUDDER];
}
