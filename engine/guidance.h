/* SPDX-License-Identifier: MIT
 * guidance.h — the guidance level above the executive autopilot of control.h: it owns
 * a waypoint mission (a route of legs with an action at each waypoint) and, once per
 * control step, turns the vehicle's position into the ctl_setpoint the autopilot
 * tracks (heading, depth or altitude, speed).
 *
 * Legs are followed by integral line-of-sight guidance (ILOS; Børhaug, Pavlov and
 * Pettersen 2008; Fossen 2021 §12.4), which removes the steady cross-track offset a
 * constant current leaves under plain LOS. For the leg from P_k = (x_k, y_k) to the
 * waypoint being approached, with path angle π_p = atan2(Δy, Δx):
 *
 *     y_e  = −(x − x_k) sin π_p + (y − y_k) cos π_p          (cross-track, starboard +)
 *     ψ_d  = π_p − atan((y_e + σ y_int) / Δ)
 *     ẏ_int = Δ y_e / (Δ² + (y_e + σ y_int)²),   |y_int| ≤ max_yint
 *
 * Δ is the lookahead distance, σ the integral gain. The rate ẏ_int is dimensionless,
 * so y_int is in seconds and σ in m/s: σ y_int is the lateral offset (m) the integral
 * adds to the LOS aim, and at equilibrium on the path the crab angle held against the
 * current is atan(σ y_int / Δ). The largest crab the integral can hold is therefore
 * atan(σ max_yint / Δ); choose max_yint to allow the strongest current expected
 * (crab ≈ asin(V_cross / U)). Linearised about the path the cross-track error obeys
 * ÿ_e + (U/Δ) ẏ_e + (U σ/Δ²) y_e = 0, so ζ = ½ √(U/σ): σ ≈ U/4 is critically damped.
 * The denominator of ẏ_int slows integration while the vehicle is far from the path,
 * which keeps the integral from winding up during turns.
 *
 * Circles (loiter, the surface hold, the end of the mission) are flown clockwise seen
 * from above with a LOS-like law: ψ_d = β + π/2 + atan((r − R) / Δ), β the bearing of
 * the vehicle from the centre and r its distance. β + π/2 is the clockwise tangent in
 * NED (x north, y east, ψ clockwise from north); the correction turns inward outside
 * the circle and outward inside it, and far away it points at the centre. The circle
 * law has no integral: in a current V_c the radius error grows to about Δ V_c / U.
 *
 * Frames and units as vehicle.h: NED at the mission origin, x north, y east, z down,
 * SI units, radians. Ownership: gdn_def and gdn_state are plain structs in caller
 * storage; nothing here allocates, does I/O or keeps globals. */
#ifndef SHOAL_ENGINE_GUIDANCE_H
#define SHOAL_ENGINE_GUIDANCE_H

#include "control.h"
#include "shl.h"

#define GDN_MAX_WP 256

/** Depth at or above which the vehicle counts as surfaced and the hold of a
 *  GDN_SURFACE waypoint starts counting, m. */
#define GDN_SURFACE_DEPTH_M 0.5

/** Rate at which the depth set point is ramped up toward the surface at a GDN_SURFACE
 *  waypoint, m/s (≈ 8° of climb at 1.5 m/s). A step to the surface would have the
 *  autopilot climb at its pitch limit and overshoot through the surface. */
#define GDN_ASCENT_RATE_MPS 0.2

/** Within this of the hold depth (gdn_def.surface_depth_m) the ascent slows in
 *  proportion to what is left, m: at the full rate the hull overshot the hold and broke
 *  the surface, and a remus100 that breaks it cannot dive again (three-areas' runs). */
#define GDN_FLARE_M 3.0

/** Consecutive waypoints closer than this have no defined path angle, m. */
#define GDN_MIN_LEG_M 1e-3

typedef enum gdn_vertical { GDN_DEPTH = 0, GDN_ALTITUDE } gdn_vertical;

typedef enum gdn_action {
    GDN_PASS = 0, /* fly through: switch to the next leg at acceptance */
    GDN_LANE,     /* as PASS, but the leg INTO this waypoint is a survey lane whose
                   * cross-track error is accumulated in the lane statistics */
    GDN_LOITER,   /* circle the point clockwise at loiter_radius_m for hold_s, then
                   * continue; the hold counts from when the vehicle first comes
                   * within accept_radius_m of the circle */
    GDN_SURFACE   /* at the point rise to the surface (gdn_def.surface_depth_m; a GNSS
                   * fix) while circling it, hold hold_s once at or above
                   * GDN_SURFACE_DEPTH_M, then dive to the next waypoint's depth on the
                   * way to it */
} gdn_action;

typedef enum gdn_phase {
    GDN_TRANSIT = 0, /* following the leg into wp[leg] */
    GDN_LOITERING,   /* circling wp[leg] (GDN_LOITER) */
    GDN_SURFACING,   /* rising to, then holding at, the surface over wp[leg] */
    GDN_DONE         /* every waypoint reached: circling the last one (see gdn_step) */
} gdn_phase;

typedef struct gdn_waypoint {
    double x_m, y_m;     /* NED position, north and east of the mission origin */
    gdn_vertical vert;   /* which vertical set point the leg into this point flies */
    double depth_m;      /* GDN_DEPTH (and the fallback when the floor is unknown) */
    double altitude_m;   /* GDN_ALTITUDE: height above the sea floor, > 0 */
    double speed_mps;    /* through the water on the leg into this point, (0, 10] */
    gdn_action action;
    double loiter_radius_m; /* GDN_LOITER: > 0; GDN_SURFACE: circle while surfacing,
                             * 0 = 4 · accept_radius_m */
    double hold_s;       /* GDN_LOITER / GDN_SURFACE: time on station, ≥ 0 */
} gdn_waypoint;

typedef struct gdn_def {
    int n;               /* waypoints in use, 1..GDN_MAX_WP */
    gdn_waypoint wp[GDN_MAX_WP];
    double accept_radius_m; /* leg switch: along-track distance left or range ≤ this */
    double lookahead_m;  /* Δ, > 0 */
    double ilos_gain;    /* σ, m/s, ≥ 0; 0 disables the integral (plain LOS) */
    double max_yint;     /* bound on |y_int|, s; > 0 when σ > 0 */
    double surface_depth_m; /* depth commanded "at the surface", [0, GDN_SURFACE_DEPTH_M).
                             * 0 is the surface itself. A neutrally buoyant hull loses
                             * buoyancy as it breaks the surface (vehicle.h) and, on the
                             * shipped remus100, then pitches up past what its stern
                             * plane recovers and cannot dive again: hold such vehicles
                             * just under, e.g. 0.35 m for remus100 (radius 0.095 m). */
} gdn_def;

typedef struct gdn_state {
    int leg;   /* index of the waypoint being approached or worked (n − 1 when done) */
    int phase; /* gdn_phase */
    double y_int;             /* ILOS integral, s */
    double cross_track_m;     /* TRANSIT: y_e (starboard of the path +); on a circle:
                               * r − R (outside +) */
    double along_remaining_m; /* TRANSIT: leg length less the along-track distance
                               * flown; 0 on a circle */
    double timer_s;           /* LOITERING / SURFACING: time held so far; DONE: time
                               * since done */
    /* lane statistics: every TRANSIT step on a leg into a GDN_LANE waypoint, the turn
     * onto the lane included (plan a run-in waypoint in line with the lane) */
    double lane_xte_sum_sq;   /* Σ y_e², m² */
    double lane_xte_max;      /* max |y_e|, m */
    long lane_samples;
    int legs_done;            /* waypoints reached */
    /* internal */
    int started;              /* the first gdn_step has recorded the start */
    int holding;              /* LOITERING: on the circle; SURFACING: at the surface */
    double origin_x_m, origin_y_m; /* start P_k of the current leg */
    double depth_ref_m;       /* SURFACING: the ramped depth set point, m */
    /* the current leg's length, direction and its cos and sin, kept for the ends they
     * were computed from (they change only with the leg: no hypot, atan2 or sincos per
     * step); leg_known 0 until the first */
    int leg_known;
    double leg_from[2], leg_to[2];
    double leg_length_m, leg_angle, leg_cos, leg_sin;
} gdn_state;

/** Validates d: n in 1..GDN_MAX_WP, every number finite, speeds in (0, 10] m/s, depths
 *  in [0, 11000] m, altitude > 0 for GDN_ALTITUDE, known enums, loiter radius > 0
 *  for GDN_LOITER and ≥ 0 otherwise, hold_s ≥ 0, consecutive waypoints at least
 *  GDN_MIN_LEG_M apart, accept radius and lookahead > 0, σ ≥ 0 and max_yint ≥ 0 (> 0
 *  with σ > 0), surface_depth_m in [0, GDN_SURFACE_DEPTH_M). SHL_EINVAL names the
 *  field, e.g. "waypoints[3].speed_mps" (the count is "waypoints"). */
shl_code gdn_def_check(const gdn_def *d, shl_err *e);

/** A mission not yet started: leg 0, GDN_TRANSIT, zero integral and statistics. */
void gdn_init(gdn_state *s);

/** One guidance step for a vehicle at (x, y, z) with heading psi (rad), dt seconds
 *  after the previous call (the control step); d must have passed gdn_def_check. The
 *  first call records (x, y) as the start of leg 0. Fills every field of *out: the
 *  heading (wrapped to (−π, π]), the vertical set point of the waypoint being
 *  approached or worked (while surfacing a depth ramped from the arrival depth to
 *  surface_depth_m at GDN_ASCENT_RATE_MPS), speed = CTL_SPEED at its speed_mps.
 *
 *  A leg ends when the along-track distance left or the range to the waypoint is
 *  ≤ accept_radius_m; then the waypoint's action runs, and the next leg starts at the
 *  waypoint (not at the vehicle), with y_int reset since the current's cross component
 *  differs per leg. After the last waypoint the phase is GDN_DONE: stopping or holding
 *  a heading would let the vehicle drift or fly away, so it keeps the last speed and
 *  vertical set point (the surface, if the last action was GDN_SURFACE) and circles
 *  the last point at 4 · accept_radius_m. */
void gdn_step(const gdn_def *d, gdn_state *s, double x, double y, double psi, double z,
              double dt, ctl_setpoint *out);

/** RMS of the lane cross-track error so far, m; NAN with no lane samples. */
double gdn_lane_rms(const gdn_state *s);

/** Stable lower-case name of a phase ("transit", "loitering", "surfacing", "done");
 *  "unknown" otherwise. */
const char *gdn_phase_name(int phase);

#endif
