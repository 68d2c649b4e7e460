/* SPDX-License-Identifier: MIT
 * threat.h — navigation situation and threat identifier (seed 000 blocks MM-4-15 and
 * MM-4-16). For one vehicle it gathers the distance and closing speed to every
 * neighbour, to the sea floor and to each exclusion zone, rates each with the fuzzy
 * rule base threat.fz (proximity relative to the safety radius, closing speed) and
 * keeps the worst as the vehicle's threat level in [0, 1], with named levels (none,
 * low, medium, high, critical). Proximity is measured in units of a dynamic safety
 * radius, r_s + max(0, closing) · t_react, so a fast approach is a threat earlier (a
 * reaction-time margin). Crossing a level raises an event; at the critical level the
 * caller flies the emergency manoeuvre thr_emergency returns: turn away (a threat dead
 * ahead is passed to starboard, as COLREG rule 14 has it, so two vehicles meeting head
 * on both turn the same way and pass port to port), slow down, and climb (for the sea
 * floor: climb only, at the speed set, which keeps the planes' authority).
 *
 * Ownership: plain structs in caller storage; the rule base is borrowed. */
#ifndef SHOAL_ENGINE_THREAT_H
#define SHOAL_ENGINE_THREAT_H

#include "control.h"
#include "fuzzy.h"

#define THR_MAX_OBJECTS 64
#define THR_MAX_ZONE_VERTICES 64

typedef enum thr_level { THR_NONE = 0, THR_LOW, THR_MEDIUM, THR_HIGH, THR_CRITICAL } thr_level;
typedef enum thr_source { THR_NEIGHBOUR = 0, THR_FLOOR, THR_ZONE } thr_source;

/** A no-go zone as a polygon in NED (x north, y east), vertices in order. */
typedef struct thr_zone {
    int n;
    double x[THR_MAX_ZONE_VERTICES], y[THR_MAX_ZONE_VERTICES];
} thr_zone;

typedef struct thr_def {
    double safety_radius_m;   /* between vehicles */
    double floor_clearance_m; /* the "safety radius" of the sea floor */
    double zone_clearance_m;  /* of an exclusion zone's edge */
    double hysteresis;        /* on the level thresholds, in threat units */
    double reaction_s;        /* t_react of the dynamic safety radius */
    double floor_lead_s;      /* the floor is rated at the altitude left after sinking
                               * this long: the time between a rating and the planes
                               * acting on it (rating period, fin reversal), which the
                               * pitch-up of t_react only starts after; 0 = none */
    double neighbour_lead_s;  /* the same for a neighbour: the distance it closes in
                               * this long before the rudder and planes can act is
                               * rated as already lost; 0 = none */
} thr_def;

/** One object of the navigation situation (MM-4-15). */
typedef struct thr_object {
    thr_source source;
    int index;           /* neighbour or zone index */
    double distance_m;   /* surface to surface for zones and floor, centre to centre for vehicles */
    double closing_mps;  /* > 0: getting closer */
    double bearing_rad;  /* direction to it (NED); the floor is straight down */
    double dz_m;         /* a neighbour's depth less the own (> 0: it is deeper); else 0 */
    double threat;       /* 0..1 */
} thr_object;

typedef struct thr_state {
    int n;
    thr_object obj[THR_MAX_OBJECTS];
    double level_value;  /* worst threat */
    thr_level level;
    int worst;           /* index into obj, −1 when none */
    int changed;         /* the level changed in the last update: an event */
    thr_level previous;
} thr_state;

thr_def thr_def_default(void);

void thr_init(thr_state *s);

/** Named level of a value, without hysteresis. */
thr_level thr_level_of(double v);
const char *thr_level_name(thr_level l);

/** Distance from (x, y) to the polygon's boundary, negative inside. */
double thr_zone_distance(const thr_zone *z, double x, double y);

/** Rebuilds the situation of the own vehicle at (x, y, z) moving with NED velocity v:
 *  neighbours at (nx[i], ny[i], nz[i]) with velocities (nvx[i], nvy[i], nvz[i]), the
 *  sea floor (floor_m ≤ 0: none) and the zones; rates each with the rule base. */
void thr_update(const thr_def *d, thr_state *s, const fz_system *rules, const double pos[3],
                const double vel[3], int n_nb, const double (*nb_pos)[3],
                const double (*nb_vel)[3], double floor_m, int n_zones, const thr_zone *zones);

/** The emergency manoeuvre for the worst threat: a set point that turns away from it,
 *  slows to `slow_mps` and moves `climb_m` vertically away from it: up from the floor
 *  or a deeper neighbour, down from a shallower one (never above 1 m depth; the caller
 *  bounds a descent by the floor). Climbing from every threat took a vehicle into the
 *  layer of a neighbour just above it (issue 23: 0.89 m between two vehicles 2 m
 *  apart in depth when the avoidance began). */
void thr_emergency(const thr_state *s, const ctl_measure *own, double slow_mps, double climb_m,
                   ctl_setpoint *sp);

#endif
