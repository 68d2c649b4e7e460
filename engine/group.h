/* SPDX-License-Identifier: MIT
 * group.h — group execution (seed 000 Fig. 2.17; issue 5): the vehicles of a plan fly
 * their legs with the full 6-DOF model (vehicle.h), the executive autopilot (control.h)
 * and ILOS guidance (guidance.h) on their navigation estimates (nav.h), talk over the
 * message-level links of comms.h, search with the side-scan of sensors.h over objects
 * placed per the mission and hidden from the planner, and keep a coverage map per area
 * of what the swaths actually saw along the true tracks.
 *
 * What each vehicle knows comes over the links, never from the truth:
 *  - Acoustic net (MM-4-13): the vehicles and the RHAB buoy (MM-3) share one half-duplex
 *    modem channel with a slot schedule (node i talks in slot i of n + 1). Every vehicle
 *    broadcasts a status (estimated position, velocity, plan progress, faults) once a
 *    cycle; the leader adds plan changes and relayed operator commands; followers
 *    report contacts to the leader.
 *  - The RHAB buoy sits at the surface over the leader with GNSS; it tracks each vehicle
 *    by USBL when that vehicle's status reaches it, and sends it a position fix at most
 *    every acoustic_fix_s (σ = nav.acoustic_sigma_m + 0.5 % of the slant range).
 *  - Radio (MM-2): the operator post at the launch point and the buoy. The buoy relays
 *    every status it hears, so the post shows each vehicle as last reported with its
 *    age (seed 000 eq. 2.37); operator commands go post → buoy → leader → vehicles.
 *
 * Formation keeping: on the lanes of a formation sweep each follower holds its lane by
 * ILOS and its place along it by matching its plan progress τ (plan time at its
 * position) to the leader's, as last received and aged by the message's delay: a
 * follower 10 s behind the leader's schedule speeds up by 20 %. Without news of the
 * leader for comm_timeout_s the follower falls back to its last orders (the plan on
 * its own clock); the run reports the time so spent. Partition plans fly each vehicle
 * on its own clock.
 *
 * Threat identifier (threat.h, MM-4-15/16): with rules given, each vehicle rates its
 * neighbours and the sea floor once a second and flies thr_emergency while the level is
 * critical. A neighbour within its obstacle-avoidance sonar's view (40 m, ±60° of the
 * bow, all round within 8 m) is rated where the sonar sees it, the others as last
 * reported, extrapolated. Collisions are judged on the truth. The depth autopilot keeps
 * GRP_MIN_ALTITUDE_M above the shallowest floor under the vehicle and ahead of it.
 *
 * Events are state changes, each with its hysteresis where a value hovers (threat
 * levels, the surface, the floor, keep-outs, the link), never per step: a battery
 * bingo is said once, a floor contact once until the hull has cleared the floor.
 *
 * Plan changes: a contact with requirements.document_contacts set is reported to the
 * leader, which inserts a camera pattern into the finder's plan (pln_insert_document)
 * and sends it the change; the camera documents the object if it passes within its
 * footprint at documentation altitude. A thruster or battery fault takes a vehicle out
 * of the work; the leader, told by the vehicle's status, replans its remaining lanes
 * onto the others (pln_replan_lost) and sends each the change. A vehicle adopts a change
 * when the message arrives (the leader repeats it every cycle until the vehicle's
 * status shows it), keeping its place on the legs it was flying.
 *
 * Faults: thruster (the shaft stops; the vehicle drifts), battery (the charge falls to
 * what the return to the launch needs plus the reserve: the vehicle goes home),
 * comms (the vehicle's modem is silent for comms_fault_s), nav (the DVL loses bottom
 * lock for good: water-track dead reckoning between fixes).
 *
 * Energy: the propulsive power T·u_r of the model's thrust through the water over
 * PLN_PROP_EFFICIENCY (as the planner counts it), plus the fleet's hotel and payload.
 *
 * Ownership and rules: grp_create allocates everything (the plan copy, routes, coverage
 * maps) and grp_destroy frees it. Stepping allocates nothing except on a plan change
 * (pln_replan_lost / pln_insert_document take one plan-sized scratch copy). Not thread
 * safe: the caller serialises grp_advance, grp_command and the readers. Deterministic
 * for a seed. Callbacks are called from inside grp_advance and must not call back into
 * the run. */
#ifndef SHOAL_ENGINE_GROUP_H
#define SHOAL_ENGINE_GROUP_H

#include <stdint.h>

#include "comms.h"
#include "control.h"
#include "fuzzy.h"
#include "mission.h"
#include "nav.h"
#include "plan.h"
#include "sensors.h"
#include "shl.h"
#include "threat.h"
#include "vehicle.h"

#define GRP_MAX_FAULTS 32
#define GRP_COLLISION_M 2.0      /* closer than this (centre to centre) is a collision */
/* The leader documents a side-scan contact inside a search area (a contact on a transit
 * is outside what the plan searches and budgets for) with the vehicle that saw it while
 * that vehicle's legs, the documentation's with them, end within the plan's duration
 * (which holds the unluckiest vehicle's expected share of contacts) and this share
 * over it, and its energy within the budget; else with the vehicle that then finishes
 * soonest within both, else not at all (a `replan` event says which contact and why,
 * counted in contacts_declined). Issue 23: coastal seed 81's vehicle 3, given five
 * documentations (one seen off the launch, 8.6 km there and back), ran out of time. */
#define GRP_DOC_SLACK 0.10
/* A vehicle is in a keep-out when its true position comes within the zone's clearance
 * less KO_GUIDANCE_M (the share of the clearance that is the guidance's allowance: for
 * the default clearance, the vehicle's length and any navigation margin beyond 5 m
 * are left); it is out again GRP_KEEPOUT_EXIT_M beyond that. While in, a vehicle on its
 * autopilot is set a heading straight out of the zone (from the true position: the
 * alarm is the simulation's truth). */
#define GRP_KEEPOUT_EXIT_M 2.0
/* The depth autopilot never takes a vehicle on its autopilot closer than this to the
 * sea floor, whatever its route asks: the shallowest floor under it (its altimeter) and
 * on the chart within GRP_FLOOR_LOOKAHEAD_S of cruise ahead bounds its depth set point.
 * Below the camera's 3 m documentation altitude, which is flown on purpose, and above
 * the threat identifier's 1 m floor clearance, so the emergency is the last resort.
 * The floor emergency hands a tele-operated vehicle back no lower than this either
 * (group_step.c); it rates the floor with thr_def.floor_lead_s, which grp_create sets,
 * when left 0, to two threat periods plus the stern plane's veh_drive_reversal_s. */
#define GRP_MIN_ALTITUDE_M 2.5
#define GRP_FLOOR_LOOKAHEAD_S 30.0
/* A floor contact is one event until the hull has cleared the floor by this again. */
#define GRP_FLOOR_CLEAR_M 0.5
/* At the surface below this depth, dived again beyond GRP_DIVE_M (hysteresis: waves
 * and the depth loop's ripple hover around one threshold). */
#define GRP_SURFACE_M 1.0
#define GRP_DIVE_M 1.5
/* A scheduled GNSS surfacing (navplan.h) holds the hull's centre this deep: within
 * GDN_SURFACE_DEPTH_M, where a vehicle counts as surfaced and takes its fixes, but
 * with room for the depth loop's overshoot at the end of the climb — a remus100 whose
 * hull breaks the surface pitches up and cannot dive again (guidance.h) */
#define GRP_FIX_DEPTH_M 0.45

typedef enum grp_fault_kind { GRP_FAULT_THRUSTER = 0, GRP_FAULT_COMMS, GRP_FAULT_NAV, GRP_FAULT_BATTERY } grp_fault_kind;

typedef struct grp_fault {
    grp_fault_kind kind;
    int vehicle;   /* 0-based (vehicle 0 is the leader) */
    double t_s;
} grp_fault;

typedef enum grp_event_kind {
    GRP_EV_DETECTION = 0, GRP_EV_DOCUMENTED, GRP_EV_COMM_LOSS, GRP_EV_COMM_RESTORE, GRP_EV_THREAT,
    GRP_EV_SURFACE, GRP_EV_DIVE, GRP_EV_LANE_DONE, GRP_EV_AREA_DONE, GRP_EV_FAULT, GRP_EV_REPLAN,
    GRP_EV_COLLISION, GRP_EV_FLOOR_CONTACT, GRP_EV_COMMAND, GRP_EV_RECOVERED, GRP_EV_FINISHED,
    GRP_EV_KEEPOUT, GRP_EV_KEEPOUT_EXIT, /* other: the zone (keepout.h order); value: depth */
    GRP_EV_THRUST_SHORT, /* the shaft cannot give the rpm asked (veh_thrust_short) for 10 s;
                          * other: 1 on entry, 0 once it has followed again for 10 s;
                          * value: the shaft's rpm */
    GRP_EV_GNSS_FIX,     /* a scheduled GNSS surfacing (navplan.h) done: once per surfacing,
                          * as the vehicle leaves the surface; value: its filter's 1σ, m */
    GRP_EV_COUNT
} grp_event_kind;

typedef struct grp_event {
    double t_s;
    grp_event_kind kind;
    int vehicle;      /* 0-based; −1 for the group */
    int other;        /* DETECTION: the object's index (−1: a false alarm, known only to
                       * the simulation); COLLISION: the other vehicle; THREAT: the level;
                       * LANE_DONE / AREA_DONE: the area; COMMAND: the command */
    double x_m, y_m;  /* where it happened, as the vehicle believes (NED) */
    double value;     /* DETECTION: reported position error, m; THREAT: the value */
    int object_class; /* DETECTION / DOCUMENTED of a real object: its class in the
                       * mission's objects; −1 otherwise */
    char text[112];
} grp_event;

typedef enum grp_mode {
    GRP_MODE_SURVEY = 0, GRP_MODE_HOLD, GRP_MODE_RETURN, GRP_MODE_ADRIFT, GRP_MODE_AVOID, GRP_MODE_DONE,
    GRP_MODE_DECK,  /* not launched yet */
    GRP_MODE_TELEOP /* flying the operator's rudder, stern plane and rpm open loop */
} grp_mode;

/** Operator commands (seed 000 MM-1 → MM-2/3): post → radio → RHAB buoy → acoustic →
 *  leader → vehicles. The buoy and the leader relay; a vehicle acts when the whole
 *  command has reached it. Commands to one vehicle (RETURN and the kinds after it) go
 *  to it alone and the leader repeats them each cycle until the vehicle's status
 *  acknowledges them (at most GRP_CMD_ROUNDS cycles); group commands go out
 *  PLAN_REPEATS_CMD times. Commands to the same addressee (one vehicle, or the group)
 *  act in the order sent: one overtaken by a newer one on the way is dropped. */
typedef enum grp_command_kind {
    GRP_CMD_ABORT = 0, /* every vehicle straight back to the launch */
    GRP_CMD_HOLD,      /* circle where it is */
    GRP_CMD_RESUME,    /* back to the plan after HOLD */
    GRP_CMD_RETURN,    /* one vehicle goes home; the leader replans its lanes */
    GRP_CMD_GAINS,     /* new autopilot gains for one vehicle */
    GRP_CMD_TELEOP,    /* one vehicle flies the given rudder, stern plane and rpm */
    GRP_CMD_AUTO,      /* one vehicle back to its autopilot and plan after TELEOP */
    GRP_CMD_WAYPOINTS  /* one vehicle flies the given waypoints, then goes home */
} grp_command_kind;

#define GRP_CMD_MAX_WAYPOINTS 64
#define GRP_CMD_ROUNDS 8            /* cycles the leader repeats an unacknowledged command */
#define GRP_WAYPOINT_CLEARANCE_M 2.0 /* a waypoint at least this far above the sea floor */

/** New gains for the loops of ctl_autopilot_def, in its units; NAN leaves a gain as it
 *  is. heading and pitch are ctl_pid_def's kp, ki, kd (rad of fin per rad, per rad·s,
 *  per rad/s); depth is depth_kp, depth_ki, depth_rate_kd (rad of pitch per m, per
 *  m·s, per m/s of heave); speed is speed_kp, speed_ki (rpm per m/s, per m; its kd
 *  must be NAN: the speed loop has none). Each in [0, 1e4] (depth [0, 100], speed
 *  [0, 1e5]), the bounds the vehicle files have. */
typedef struct grp_gains {
    double heading[3], pitch[3], depth[3], speed[3]; /* kp, ki, kd */
} grp_gains;

/** A NED waypoint of the mission frame: north, east and depth, m. */
typedef struct grp_waypoint {
    double x_m, y_m, depth_m;
} grp_waypoint;

/** An operator command with its payload (the fields of its kind; the rest ignored). */
typedef struct grp_command_arg {
    grp_command_kind kind;
    int vehicle;                /* 0-based; RETURN and the kinds after it */
    grp_gains gains;            /* GAINS: at least one not NAN */
    double rudder_rad, stern_rad, rpm; /* TELEOP: within the model's drive and shaft
                                        * limits (rpm in ±max_rpm) */
    int n_waypoints;            /* WAYPOINTS: 1..GRP_CMD_MAX_WAYPOINTS */
    grp_waypoint waypoints[GRP_CMD_MAX_WAYPOINTS];
} grp_command_arg;

/** A grp_gains with every gain NAN (unchanged). */
grp_gains grp_gains_unchanged(void);

/** One vehicle in a telemetry frame: truth and estimate (NED m, depth positive down),
 *  attitude (rad), body velocities (m/s), and what the operator post last heard. */
typedef struct grp_vehicle_frame {
    double x, y, z, est_x, est_y, est_z;
    double altitude_m;         /* above the sea floor (NAN: unknown) */
    double roll, pitch, yaw;
    double u, v, w, speed_over_ground;
    double rpm, rudder_rad, stern_rad;
    double battery_wh, energy_wh;
    grp_mode mode;
    int comm_ok;               /* heard from the leader within comm_timeout_s */
    double leader_age_s;       /* age of the leader's last status (INFINITY: never) */
    thr_level threat;
    double threat_value;
    double tau_s;              /* plan progress */
    double post_x, post_y, post_z, post_age_s; /* as the operator post knows it */
    float neighbour_m[PLN_MAX_VEHICLES]; /* true distance to each vehicle in the water
                                          * (INFINITY when either is not) */
    /* the autopilot's set points this step: heading (rad), depth (m; an altitude set
     * point as the depth it asks for) and speed through the water (m/s); NAN when the
     * autopilot is not flying the vehicle (teleop, adrift, on deck, recovered) */
    double heading_sp, depth_sp, speed_sp;
    double swath_m;            /* side-scan range per side while it paints the coverage
                                * map (in its altitude band over an area's leg), else 0 */
} grp_vehicle_frame;

typedef struct grp_frame {
    double t_s;
    int n;
    grp_vehicle_frame v[PLN_MAX_VEHICLES];
    double rhab_x, rhab_y;
    double coverage_fraction;
} grp_frame;

typedef void (*grp_event_fn)(void *ctx, const grp_event *ev);
typedef void (*grp_frame_fn)(void *ctx, const grp_frame *fr);

typedef struct grp_def {
    uint64_t seed;            /* object placement, detection, comms and navigation draws */
    double dt_s;              /* physics and control step, (0, 0.1]; 0.02 is usual */
    double max_time_factor;   /* stop at this × the plan's duration (+ 600 s); ≥ 1 */
    double false_per_km2;     /* side-scan false alarms per km² swept, ≥ 0 */
    double map_cell_m;        /* coverage grid; 0: a quarter of the line spacing */
    nav_def nav;              /* per vehicle; its seed is mixed with the vehicle number */
    double acoustic_fix_s;    /* at most one USBL fix per vehicle this often; 0: none */
    com_def acoustic, radio;  /* seeds are mixed with the run's */
    double comm_timeout_s;    /* no news of the leader this long: fall back */
    int comms_off;            /* no acoustic or radio traffic at all */
    const fz_system *threat_rules; /* NULL: no threat identifier */
    thr_def threat;
    double comms_fault_s;     /* a comms fault silences the modem this long */
    double launch_interval_s; /* vehicle k goes into the water at k × this, from the
                               * launch point, as from one boat */
    int n_faults;
    grp_fault faults[GRP_MAX_FAULTS];
    double frame_hz;          /* telemetry frames per simulated second; 0: none */
    grp_frame_fn on_frame;
    grp_event_fn on_event;
    void *ctx;
} grp_def;

/** dt 0.02 s, time factor 1.5, 0.5 false alarms per km², grid from the spacing, the
 *  nav_def_default suite, USBL fixes at most every 120 s, the default acoustic modem
 *  with 4 s slots and the default radio, a 120 s leader timeout, threat defaults with a
 *  1 m floor clearance (the camera flies at 3 m; rules NULL), comms faults of 900 s, launches 60 s apart, no faults, no callbacks. */
grp_def grp_def_default(uint64_t seed);

/* What two vehicles were doing where they came closest (the run's closest approach). */
typedef enum grp_situation {
    GRP_SIT_NONE = 0, GRP_SIT_LANE, GRP_SIT_TURN, GRP_SIT_TRANSIT, GRP_SIT_DOCUMENT, GRP_SIT_RETURN,
    GRP_SIT_LAUNCH, GRP_SIT_AVOID, GRP_SIT_OTHER
} grp_situation;
/** "none", "lane", "formation turn" …: the situation's words for a summary line. */
const char *grp_situation_name(grp_situation s);

#define GRP_OUTCOME_LEN 160

typedef struct grp_summary {
    double duration_s;        /* until every vehicle was recovered or adrift */
    int finished;             /* 1 when all were, before the time limit */
    int vehicles_recovered, vehicles_adrift;
    double coverage_fraction; /* seen share of the areas' surface, area-weighted */
    double area_coverage[MSN_MAX_AREAS];
    int objects_placed, contacts_detected, contacts_documented, false_alarms;
    int contacts_declined;    /* within an area but past every vehicle's budget (GRP_DOC_SLACK) */
    /* vehicle-seconds on documentation legs (out to a contact, the pattern, back), flown
     * and as the plan timed the ones it inserted */
    double documentation_s, documentation_planned_s;
    double pod_achieved;      /* detected / placed; NAN with nothing placed */
    double pod_expected;      /* the planner's Σ pod·count / Σ count */
    double nav_error_planned_m; /* the plan's predicted rms navigation error (navplan.h) */
    double min_separation_m;  /* closest approach of any two vehicles; INFINITY alone */
    int collisions;           /* pairs of vehicles that came within GRP_COLLISION_M */
    int floor_contacts;
    /* true positions inside a keep-out (GRP_KEEPOUT_*): entries and the vehicle-seconds
     * spent there */
    int keepout_entries;
    double keepout_s;
    double lane_xte_rms_m, lane_xte_max_m; /* on the lanes, measured on the estimate */
    int n_vehicles;
    double distance_m[PLN_MAX_VEHICLES]; /* flown over the ground (true track) */
    double energy_wh[PLN_MAX_VEHICLES];  /* electrical, per vehicle */
    double fallback_s[PLN_MAX_VEHICLES]; /* flown on its own clock for lack of the leader */
    double nav_error_rms_m, nav_error_max_m; /* estimate against truth, all vehicles */
    double contact_error_rms_m; /* reported contact position against the object's */
    /* both links, counted per addressed receiver (a broadcast to five is five): sent =
     * delivered + lost; transmitted counts each time a modem talked */
    long messages_sent, messages_delivered, messages_lost, messages_transmitted;
    /* messages_lost by cause: past the modem's range, to noise (com_loss_probability),
     * heard while the receiver talked (half duplex), to a receiver blacked out or out
     * of the water; and broadcasts not counted because a vehicle was out of the water
     * (on deck or recovered: not a receiver, so not sent to it) */
    long messages_lost_range, messages_lost_noise, messages_lost_collision, messages_lost_not_listening;
    long messages_unaddressed;
    long fixes;               /* USBL fixes applied */
    long relayed;             /* statuses a member sent on for the member it relays for (the plan's comms.relay) */
    /* the plan's GNSS surfacings flown (GRP_EV_GNSS_FIX), and the time they took from
     * arriving under the point to leaving the surface (the climb and the hold) */
    int gnss_surfacings, gnss_surfacings_planned;
    double gnss_surfacing_s;
    /* the operator's picture: the mean age of the post's last status of each vehicle in
     * the water (once heard), and the plan's prediction of it and of the message loss
     * (commsplan.h) */
    double picture_age_s, picture_age_planned_s, loss_planned;
    /* the same by phase of the mission, as the plan's comms.phase (transit out, each
     * area's survey, return; NAN where no vehicle was in it), and the leader's picture
     * of the members (the age of its last status of each, directly or relayed) */
    int n_phases;
    double phase_picture_age_s[PLN_MAX_PHASES], phase_picture_age_planned_s[PLN_MAX_PHASES];
    double lead_picture_age_s;
    int faults, replans, lanes_orphaned, lanes_recovered;
    int lanes_total, lanes_done;
    long steps;
    /* issue 23: what holds up over seeds */
    long events[GRP_EV_COUNT]; /* emitted, per kind (counted with or without on_event) */
    double vehicle_hours;      /* in the water, all vehicles */
    /* the closest approach: when, which pair (0-based), what each was doing */
    double min_separation_t_s;
    int min_separation_pair[2];
    grp_situation min_separation_situation[2];
    /* coverage as the operator would believe it: the swaths painted at the navigation
     * estimate (coverage_fraction is painted at the true position) */
    double coverage_believed;
    /* the lane spacing's margin, (sweep width − line spacing) / 2 (the tightest area):
     * a navigation error beyond it can open gaps between neighbouring lanes' sweeps */
    double coverage_margin_m;
    int nav_beyond_margin;     /* nav_error_max_m > coverage_margin_m */
    /* unseen patches of at least GRP_GAP_MIN_M2 on the true map, and their area */
    int gaps;
    double gap_m2;
    /* one line: why the run did not finish what the plan promised ("" when it did):
     * which vehicle, what happened, when */
    char outcome[GRP_OUTCOME_LEN];
} grp_summary;

#define GRP_GAP_MIN_M2 200.0

typedef struct grp_sim grp_sim;

/** Prepares a run of plan p (of mission m, for vehicle model vm with autopilot ap) per
 *  d; m, vm, ap and d->threat_rules are borrowed and must outlive the run. NULL with e
 *  set: SHL_EINVAL names the bad field of d; SHL_ERANGE when the plan has more vehicles
 *  than the sensors track or more objects are expected than can be placed; SHL_ENOMEM. */
grp_sim *grp_create(const msn_mission *m, const pln_plan *p, const veh_model *vm, const ctl_autopilot_def *ap,
                    const grp_def *d, shl_err *e);
void grp_destroy(grp_sim *g);

/** Runs until simulated time t_s, the end of the run or a failure; returns 1 while the
 *  run goes on, 0 when it has ended, −1 with e set when a plan change failed. */
int grp_advance(grp_sim *g, double t_s, shl_err *e);
double grp_time(const grp_sim *g);
/** The time limit of the run, s. */
double grp_time_limit(const grp_sim *g);

/** An operator command from the post, sent now (vehicle: 0-based for RETURN, else
 *  ignored); the kinds without a payload only (ABORT, HOLD, RESUME, RETURN, AUTO).
 *  SHL_EINVAL for a bad kind or vehicle, SHL_ERANGE when the post's outbox is full. */
shl_code grp_command(grp_sim *g, grp_command_kind kind, int vehicle, shl_err *e);

/** Any operator command with its payload, validated and sent now. SHL_EINVAL names the
 *  bad field: "command", "vehicle", "gains" (none given), "gains.heading.kp" …,
 *  "teleop.rudder_rad", "teleop.stern_rad", "teleop.rpm", "waypoints" (the count),
 *  "waypoints[i].x_m" / "y_m" (finite, within 100 km of the origin) or
 *  "waypoints[i].depth_m" (0 to the sea floor there less GRP_WAYPOINT_CLEARANCE_M,
 *  below 1000 m). SHL_ESTATE without links, SHL_ERANGE when the post's outbox is full.
 *
 *  WAYPOINTS takes the vehicle off the plan for good: it flies the points (its side-scan
 *  painting the areas it crosses), then goes straight home; the leader replans its
 *  remaining lanes onto the others as for RETURN (lanes_orphaned / lanes_recovered),
 *  and the vehicle takes no further plan changes. TELEOP keeps its lanes: AUTO puts it
 *  back where it left its plan (or holding, or going home, as it was). While under
 *  tele-operation the threat identifier still watches: at the critical level (the sea
 *  floor or a neighbour) the autopilot takes over with the emergency manoeuvre, on the
 *  heading the vehicle has, and gives the operator the vehicle back below the high
 *  level. */
shl_code grp_command_args(grp_sim *g, const grp_command_arg *a, shl_err *e);

/** A fault on vehicle (0-based) now, with the effects of one of d->faults reached at
 *  this time. SHL_EINVAL naming "kind" or "vehicle"; SHL_ESTATE once the run has ended;
 *  a failed replan after it as grp_advance reports one. */
shl_code grp_inject_fault(grp_sim *g, grp_fault_kind kind, int vehicle, shl_err *e);

/** The autopilot gains vehicle k (0-based) flies now, changed by the GAINS that have
 *  reached it. SHL_EINVAL for a bad k. */
shl_code grp_vehicle_gains(const grp_sim *g, int k, ctl_autopilot_def *out, shl_err *e);

/** The figures so far (final once grp_advance has returned 0). */
void grp_summarize(const grp_sim *g, grp_summary *out);
/** The latest telemetry frame (the same as on_frame would get now). */
void grp_frame_now(const grp_sim *g, grp_frame *out);
/** The plan as it stands after the run's changes (the leader's copy). */
const pln_plan *grp_plan(const grp_sim *g);
/** Achieved coverage of area a (NULL when out of range). */
const sns_map *grp_map(const grp_sim *g, int a);

const char *grp_event_name(grp_event_kind k);
const char *grp_mode_name(grp_mode m);
const char *grp_fault_name(grp_fault_kind k);
/** "abort", "hold", "resume", "return", "gains", "teleop", "auto", "waypoints"; and
 *  back (−1 if unknown). */
const char *grp_command_name(grp_command_kind k);
int grp_command_from_name(const char *name);
/** "thruster", "comms", "nav", "battery" → kind; −1 if unknown. */
int grp_fault_from_name(const char *name);

/** grp_create, grp_advance to the end, grp_summarize, grp_destroy. */
shl_code grp_run(const msn_mission *m, const pln_plan *p, const veh_model *vm, const ctl_autopilot_def *ap,
                 const grp_def *d, grp_summary *out, shl_err *e);

#endif
