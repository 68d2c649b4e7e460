/* SPDX-License-Identifier: MIT
 * scenario.h — the experiments of the seeds, reproducible: autopilot step responses
 * (seed 001 §7.2–7.3: a 30° heading step, a 2.25 m depth step as in its Fig. 11), run
 * with the classical executive controllers or with the fuzzy regulators, and the
 * figures control engineers read off them. Samples go to a caller callback; nothing
 * here does I/O or allocates.
 *
 * The vehicle first settles at cruise under the autopilot (heading 0, the start depth),
 * the step is commanded at step_at_s, and the response is measured from there. */
#ifndef SHOAL_ENGINE_SCENARIO_H
#define SHOAL_ENGINE_SCENARIO_H

#include "agent.h"
#include "control.h"
#include "formation.h"
#include "threat.h"
#include "env.h"
#include "fuzzy.h"
#include "vehicle.h"

typedef enum scn_kind { SCN_HEADING_STEP = 0, SCN_DEPTH_STEP } scn_kind;
typedef enum scn_controller { SCN_PD = 0, SCN_FUZZY } scn_controller;

/** The fuzzy rule bases a scenario may use (course.fz, depth.fz, distance.fz); borrowed. */
typedef struct scn_rules {
    const fz_system *course;
    const fz_system *depth;
    const fz_system *distance;
    const fz_system *threat;
} scn_rules;

typedef struct scn_def {
    scn_kind kind;
    scn_controller controller;
    double dt_s;        /* 0.02 */
    double step_at_s;   /* 60 */
    double duration_s;  /* 240 */
    double step;        /* rad (heading) or m (depth); 30° / 2.25 m by default */
    double rpm;         /* cruise */
    double depth_m;     /* start depth */
    double course_lead_s; /* T_d of the fuzzy course regulator's yaw-rate lead */
    int sample_every;
} scn_def;

typedef struct scn_sample {
    double t_s;
    double setpoint, value;  /* rad or m */
    double rudder_rad, stern_rad;
    double heading_rad, depth_m, pitch_rad, speed_mps;
} scn_sample;

typedef void (*scn_sample_fn)(void *user, const scn_sample *s);

typedef struct scn_step_summary {
    double rise_time_s;     /* 10 % → 90 % of the step */
    double overshoot_ratio; /* largest excursion beyond the target / step */
    double settling_time_s; /* from the step until it stays within ±5 % of the step */
    double steady_error;    /* mean error over the last 20 s, rad or m */
    double max_rudder_rad, max_stern_rad;
    double max_depth_excursion_m; /* heading step: largest depth change */
} scn_step_summary;

/** Defaults for a kind: dt 0.02 s, step at 60 s, 240 s, 30° or 2.25 m, depth 10 m,
 *  1500 rpm, fuzzy lead 2 s. */
scn_def scn_def_default(scn_kind kind);

/** Runs a step scenario. The fuzzy controller needs rules->course (heading) or
 *  rules->depth (depth). SHL_EINVAL names the bad field. */
shl_code scn_run_step(const veh_model *m, const ctl_autopilot_def *ap, const scn_rules *rules,
                      env *en, const scn_def *d, scn_sample_fn fn, void *user,
                      scn_step_summary *out, shl_err *e);

/* ---- seed 000 Figs. 2.12–2.14: the own vehicle and a neighbour ------------------------
 * The neighbour is a point moving north at the group speed beside the own vehicle, at
 * the set distance to starboard; from disturb_at_s it closes in by `shift_m` (adhesion,
 * shift < 0), moves away (cohesion, shift > 0) over ramp_s, or follows a sine of
 * amplitude_m and period_s (sine). The own vehicle is a full 6-DOF model under the
 * agent controller of agent.h, starting at cruise. */

typedef enum scn_pair_kind { SCN_ADHESION = 0, SCN_COHESION, SCN_SINE } scn_pair_kind;

typedef struct scn_pair_def {
    scn_pair_kind kind;
    agt_def agent;     /* controller, set distance, sensors… */
    double dt_s;       /* 0.02 */
    double duration_s; /* 300 (sine: 420) */
    double disturb_at_s; /* 30 */
    double speed_mps;  /* group speed, 1.5 */
    double depth_m;    /* 10 */
    double shift_m;    /* adhesion −5, cohesion +6 */
    double ramp_s;     /* 20 */
    double amplitude_m, period_s; /* sine: 10 m, 120 s */
    int sample_every;
} scn_pair_def;

typedef struct scn_pair_sample {
    double t_s;
    double distance_m;      /* true horizontal distance */
    double measured_m;      /* after eq. 2.35 */
    double set_distance_m;
    double control_deg;     /* rudder */
    double deviation_deg;   /* distance regulator output */
    agt_mode mode;
} scn_pair_sample;

typedef void (*scn_pair_fn)(void *user, const scn_pair_sample *s);

typedef struct scn_pair_summary {
    double rms_distance_error_m;   /* from the disturbance to the end */
    double max_overshoot_ratio;    /* past the set distance after first regaining it, / |shift|;
                                    * sine: largest error after the first period / amplitude */
    double min_separation_m;
    double settling_time_s;        /* until |error| stays within the band (the agent's
                                    * tolerance, 0.5 m: seed 000's control accuracy); NAN
                                    * when it never stays in */
    double max_error_after_settling_m;
    double band_m;
    /* sine: how the run compares with the seed's 0.5 m (from one period after the
     * disturbance on, when the start-up has passed) */
    double max_error_after_first_period_m;
    double within_band_frac;
    double miss_m;             /* max error after the first period − band, ≥ 0 */
    /* why: the course deviation needed to follow the neighbour's peak sideways speed
     * (atan(v_lat / v_g), the speed being compensated), and the smallest distance error
     * at which the distance regulator gives it with ḋ = 0 (NAN if it never does) */
    double needed_deviation_deg;
    double needed_error_m;
    /* rudder activity over the whole run, on the fin angle the servo reached: zero
     * crossings and reversals of its motion per minute, mean |δ̇|, time at the limit */
    double rudder_sign_changes_per_min;
    double rudder_reversals_per_min;
    double rudder_mean_rate_dps;
    double rudder_saturated_frac;
} scn_pair_summary;

scn_pair_def scn_pair_def_default(scn_pair_kind kind);

/** Runs a two-vehicle scenario; the fuzzy agent needs rules->distance and rules->course. */
shl_code scn_run_pair(const veh_model *m, const ctl_autopilot_def *ap, const scn_rules *rules,
                      env *en, const scn_pair_def *d, scn_pair_fn fn, void *user,
                      scn_pair_summary *out, shl_err *e);

/* ---- a leader and its followers through a turn ----------------------------------------
 * The leader flies the group course at the group speed and at turn_at_s turns by
 * turn_deg at turn_rate_dps; the followers start in their slots and keep them with
 * formation.h. Every follower runs the threat identifier against all other vehicles
 * and flies its emergency manoeuvre while the threat is critical. */

#define SCN_MAX_FOLLOWERS 8

typedef struct scn_formation_def {
    frm_kind kind;
    frm_def follower;
    thr_def threat;
    int n_followers;    /* 2 */
    double spacing_m;   /* 15 */
    double speed_mps;   /* 1.5 */
    double depth_m;     /* 10 */
    double turn_at_s;   /* 60 */
    double turn_deg;    /* 90 */
    double turn_rate_dps; /* 1.5: the outer follower of a 15 m line abreast then needs 1.9 m/s, within remus100's ~2 m/s at 2000 rpm */
    double duration_s;  /* 300 */
    double dt_s;
    int sample_every;
} scn_formation_def;

typedef struct scn_formation_sample {
    double t_s;
    int vehicle; /* 0 = leader */
    double x, y, z, psi, speed_mps;
    double offset_error_m; /* followers: distance to the slot */
    double threat;
    thr_level level;
    int emergency;
} scn_formation_sample;

typedef void (*scn_formation_fn)(void *user, const scn_formation_sample *s);

typedef struct scn_formation_summary {
    double rms_offset_error_m; /* all followers, from 10 s on */
    double max_offset_error_m;
    double min_separation_m;   /* any pair */
    double max_threat;
    int threat_events;         /* level changes */
    int emergency_steps;
} scn_formation_summary;

scn_formation_def scn_formation_def_default(void);

shl_code scn_run_formation(const veh_model *m, const ctl_autopilot_def *ap, const scn_rules *rules,
                           env *en, const scn_formation_def *d, scn_formation_fn fn, void *user,
                           scn_formation_summary *out, shl_err *e);

#endif
