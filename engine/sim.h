/* SPDX-License-Identifier: MIT
 * sim.h — single-vehicle manoeuvring runs in the manner of the ITTC standard tests:
 * start from rest, a steady straight approach, then at the execute time a rudder step
 * held (turning circle) or a zig-zag, with the figures naval architects read off them.
 * Used by `shoal sim` and by the tests; samples go to a caller callback, so nothing here
 * does I/O or allocates.
 *
 * Turning figures are measured on the track through the water (the ground track less
 * the drift of the current at the vehicle's depth), which is what the ITTC definitions
 * mean by "in still water"; with no current both tracks coincide. */
#ifndef SHOAL_ENGINE_SIM_H
#define SHOAL_ENGINE_SIM_H

#include "control.h"
#include "env.h"
#include "vehicle.h"

typedef struct sim_def {
    double dt_s;       /* 0.02 */
    double duration_s; /* total, from rest */
    double execute_s;  /* when the rudder / stern / zig-zag starts (100) */
    veh_thrust_mode mode;
    double rpm;      /* VEH_CMD_RPM */
    double throttle; /* VEH_CMD_MOTOR: motor signal in [−1, 1] */
    double rudder_rad, stern_rad; /* held from the execute time */
    int zigzag;
    double zz_rudder_rad, zz_switch_rad; /* A and B of an A/B zig-zag */
    double depth_m, psi0_rad;            /* initial state (at rest) */
    int sample_every;                    /* callback every k-th step; 1 = every step */
    /* The executive autopilot (borrowed, NULL = open loop) holding the start depth with
     * the stern plane for the whole run (hold_depth), and the start heading with the
     * rudder until the execute time (hold_heading; the whole run when no rudder or
     * zig-zag is asked): how an open-loop unstable vehicle is manoeuvred. */
    const ctl_autopilot_def *ap;
    int hold_depth, hold_heading;
} sim_def;

typedef struct sim_sample {
    double t_s;
    double eta[6], nu[6];
    double rpm;
    double delta_r, delta_s;
} sim_sample;

typedef void (*sim_sample_fn)(void *user, const sim_sample *s);

/** NAN marks a figure the run does not define (no rudder, no full turn, no zig-zag). */
typedef struct sim_summary {
    double approach_speed_mps;   /* speed through the water at the execute time */
    double steady_speed_mps;     /* mean over the steady window */
    double steady_yaw_rate_dps;  /* mean over the steady window */
    double steady_roll_deg;
    double steady_pitch_deg;
    double turning_diameter_m;   /* circle fitted over the steady window */
    double advance_m, transfer_m; /* at 90° change of heading */
    double tactical_diameter_m;  /* transfer at 180° */
    double speed_loss_ratio;     /* steady / approach */
    double first_overshoot_deg, second_overshoot_deg;
    double initial_turning_time_s; /* zig-zag: execute to first rudder reversal */
    double final_depth_m;
    double steady_window_s;      /* start of the steady window, s */
    double steady_rpm;           /* mean shaft speed over the steady window */
    int rpm_reached;             /* --rpm: 0 when the shaft could not follow the set point
                                  * over the steady window (veh_thrust_short: beyond
                                  * max_rpm, or the motor at full signal short of it);
                                  * −1 for a throttle run, where no rpm is asked */
    int bottom_contacts, surfacings;
} sim_summary;

/** Defaults: dt 0.02 s, execute at 100 s, duration 400 s, depth 20 m, 1 sample/step. */
sim_def sim_def_default(void);

/** Runs def on model in environment en (advanced in place). SHL_EINVAL names the field
 *  of def at fault. */
shl_code sim_run(const veh_model *model, env *en, const sim_def *def, sim_sample_fn fn,
                 void *user, sim_summary *out, shl_err *e);

#endif
