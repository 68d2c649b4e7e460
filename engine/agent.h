/* SPDX-License-Identifier: MIT
 * agent.h — a vehicle as an "agent" of the group in navigational proximity of another
 * (seed 000 §2.4.2, Fig. 2.2, blocks MM-4-7 and MM-4-15): the four-sensor distance
 * block with the pair selection of eq. 2.35, a filtered derivative, the fuzzy distance
 * regulator (Table 2.1) giving a deviation from the group course, and the fuzzy course
 * regulator (Table 2.2) giving the rudder; the motor keeps the group speed. A classical
 * alternative replaces both by a PD on the distance error and the heading PID of the
 * executive level, for comparison.
 *
 * Modes (visible in the state for telemetry): adhesion — the neighbour is closer than
 * the set distance by more than the tolerance, open the distance; cohesion — it is
 * farther, close it; alignment — within the tolerance, fly the group course ψ_g and
 * speed v_g.
 *
 * The distance sensors are four redundant range readings of the neighbour with noise
 * and occasional outliers (seeded); eq. 2.35 takes the adjacent pair whose readings
 * differ least and averages it, which rejects a single bad reading.
 *
 * Ownership: plain structs in caller storage; rule bases are borrowed. */
#ifndef SHOAL_ENGINE_AGENT_H
#define SHOAL_ENGINE_AGENT_H

#include "control.h"
#include "fuzzy.h"
#include "rng.h"

typedef enum agt_controller { AGT_FUZZY = 0, AGT_PD } agt_controller;
typedef enum agt_mode { AGT_ALIGNMENT = 0, AGT_ADHESION, AGT_COHESION } agt_mode;

typedef struct agt_def {
    agt_controller controller;
    double set_distance_m;
    double tolerance_m;      /* alignment band, ±; the seed's accuracy is 0.5 m */
    double deriv_tau_s;      /* time constant of the filtered derivative */
    double deriv_lp_tau_s;   /* first-order low-pass on the distance ahead of it (0 = none) */
    double course_lead_s;    /* yaw-rate lead of the course regulator's input */
    double max_deviation_rad; /* PD: limit of the course deviation */
    double pd_kp, pd_kd;     /* PD: rad per m and rad per (m/s) */
    double sensor_noise_m;   /* 1σ of each range reading */
    double outlier_prob;     /* chance that a reading is spurious */
    double max_speed_mps;    /* speed compensation limit */
    uint64_t seed;
} agt_def;

typedef struct agt_state {
    rng rng;
    double readings[4];
    double d_m;        /* distance after eq. 2.35 */
    double d_rate;     /* filtered ḋ */
    double filt;       /* derivative filter state */
    double lp;         /* low-passed distance fed to the derivative */
    int started;
    agt_mode mode;
    double deviation_rad; /* ψ_d from the distance regulator, + toward the neighbour */
    double course_cmd_rad;
    double rudder_rad;
} agt_state;

/** Defaults: fuzzy, 10 m set distance, ±0.5 m tolerance, τ 1 s behind a 0.5 s low-pass,
 *  lead 2 s, PD limit 30°,
 *  PD 20°/m and 80°/(m/s), 0.05 m sensor noise, 2 % outliers, 2.5 m/s speed limit. */
agt_def agt_def_default(void);

void agt_init(agt_state *s, const agt_def *d);

/** Eq. 2.35: the mean of the adjacent pair (i, i+1), i = 1..3, whose readings differ
 *  least. */
double agt_select_distance(const double d[4]);

/** Name of a mode for telemetry ("alignment", "adhesion", "cohesion"). */
const char *agt_mode_name(agt_mode m);

/** How the fuzzy course regulator reads seed 000 Fig. 2.7/2.8, and why, with the figures
 *  (remus100 with its fin servo; `shoal scenario sine|adhesion --controller fuzzy`).
 *  The scenario summaries print it beside the fuzzy agent's figures. */
#define AGT_COURSE_READING                                                                 \
    "course set point = group course + the distance regulator's deviation angle (Fig. 2.2);" \
    " input 1 (Fig. 2.7, +-5 deg) = the course sensor against that set point, led by the"   \
    " yaw rate 2 s; input 2 (Fig. 2.8) = its size. Input 1 read literally as the deviation"  \
    " angle itself gives Table 2.2's Track column Z at every error: nothing holds the"       \
    " heading of the open-loop unstable remus100 while the distance is in band, and it"     \
    " flies off (rms distance error 331 m in sine, 209 m in adhesion, against 0.75 m and"   \
    " 0.18 m so read)"

/** Seed 000's course regulator (Table 2.2) as a rudder law: heading psi, commanded
 *  course psi_cmd, yaw rate r; the deviation input carries a yaw-rate lead of lead_s.
 *  The output is scaled so the table's largest answer is rudder_max_rad (the vehicle's
 *  range); rudder_max_rad ≤ 0 keeps the seed's degrees of Fig. 2.9. */
double agt_course_rudder(const fz_system *course, double psi, double psi_cmd, double r,
                         double lead_s, double rudder_max_rad);

/** Flies course psi_cmd at speed v_mps and depth depth_m through the executive autopilot,
 *  with its heading PID (AGT_PD) or seed 000's course regulator (AGT_FUZZY) on the
 *  rudder. Shared by the agent and the formation followers. */
void agt_fly(agt_controller c, const fz_system *course, double lead_s, const ctl_autopilot_def *ap,
             ctl_autopilot *a, const ctl_measure *own, double psi_cmd, double v_mps,
             double depth_m, double dt, veh_cmd *cmd);

/** One agent step. own: the vehicle's measurements (heading, rates, depth…) and its
 *  horizontal position (x, y); nb: the neighbour's horizontal position; psi_g, v_g:
 *  group course and speed; depth_m: the depth to hold. Rudder and rpm/speed go into cmd
 *  through the executive autopilot (ap, a), whose heading loop is replaced by the
 *  course regulator when the controller is fuzzy. distance and course: the rule bases
 *  (distance.fz, course.fz). */
void agt_step(const agt_def *d, agt_state *s, const fz_system *distance, const fz_system *course,
              const ctl_autopilot_def *ap, ctl_autopilot *a, const ctl_measure *own, double x,
              double y, double nb_x, double nb_y, double psi_g, double v_g, double depth_m,
              double dt, veh_cmd *cmd);

#endif
