/* SPDX-License-Identifier: MIT
 * sensors.h — search sensors (seed 000 MM-4-4; PLANNING-NOTES §2–3) and the coverage
 * they achieve. A side-scan sonar looks to both sides between the nadir gap g/2 and its
 * range R while the vehicle flies within its altitude band; each time an object passes
 * abeam at lateral range x it is detected with the probability p(x) of the lateral
 * range curve matching the planner's law, so what the runs measure can be set beside
 * what the planner promised:
 *
 *   definite range  p = 1 inside the swath
 *   exponential     p = 1 − e^{−1} inside the swath: a pass is one unit of coverage,
 *                   so n overlapping passes miss with e^{−n} and parallel lanes at
 *                   spacing S give 1 − e^{−W/S} on average (the random-search law)
 *   inverse cube    p = 1 − exp(−W² / (4π x²)) inside the swath (the curve whose
 *                   parallel-sweep average is erf(√π W / 2S))
 *
 * at the object's own detection range (det_sidescan_range: the swath per side scaled by
 * its detectability). False alarms arrive as a Poisson process per km²
 * swept. A camera documents a contact when the vehicle passes within its footprint at
 * documentation altitude. Contacts are reported at the position the vehicle believes,
 * so they carry its navigation error.
 *
 * The achieved-coverage map is a grid over an area, fine enough to show one missed
 * lane (cell ≤ spacing / 4), marking every cell the swath has covered along the true
 * track.
 *
 * Ownership: plain structs in caller storage; sns_map's cells are a caller buffer. */
#ifndef SHOAL_ENGINE_SENSORS_H
#define SHOAL_ENGINE_SENSORS_H

#include <stdint.h>

#include "mission.h"
#include "rng.h"

#define SNS_MAX_OBJECTS 512
#define SNS_MAX_VEHICLES 16

typedef struct sns_object {
    double x, y, z;       /* on the sea floor, NED m */
    int cls;              /* index into the mission's objects */
    double detectability;
} sns_object;

typedef struct sns_contact {
    int object;           /* −1 for a false alarm */
    int vehicle;
    double t_s;
    double x_est, y_est;  /* where the vehicle thinks it is */
} sns_contact;

typedef struct sns_sonar {
    msn_pod_law law;
    double range_m, nadir_gap_m;
    double alt_min_m, alt_max_m;  /* usable altitude band */
    double false_per_km2;
    int n_objects;
    sns_object obj[SNS_MAX_OBJECTS];
    signed char side[SNS_MAX_VEHICLES][SNS_MAX_OBJECTS]; /* sign of the along-track offset */
    rng rng;
    long passes, detections, false_alarms;
} sns_sonar;

/** Sets up a side-scan for the mission's requirements (range, nadir gap, law; the
 *  altitude band is 0.5 to 2 times the survey altitude) and the objects placed. */
shl_code sns_sonar_init(sns_sonar *s, const msn_requirements *rq, const sns_object *objs, int n,
                        double false_per_km2, uint64_t seed, shl_err *e);

/** One step of vehicle v at true (x, y) with heading psi and altitude alt, moving
 *  ds metres along its track; (ex, ey) is its navigation error (estimate − truth).
 *  Writes up to max contacts into out; returns how many. */
int sns_sonar_step(sns_sonar *s, int v, double x, double y, double psi, double alt, double ds,
                   double ex, double ey, double t, sns_contact *out, int max);

/** sns_sonar_step with cos ψ and sin ψ given (the caller's for the step); the same result. */
int sns_sonar_step_cs(sns_sonar *s, int v, double x, double y, double cos_psi, double sin_psi, double alt,
                      double ds, double ex, double ey, double t, sns_contact *out, int max);

/** Probability of detection on one pass at lateral range x (both signs). */
double sns_lateral_range(const sns_sonar *s, double x);

/** A coverage grid over a polygon's bounding box. */
typedef struct sns_map {
    double x0, y0, cell_m;
    int nx, ny;
    uint8_t *cells;          /* caller's buffer of nx·ny bytes: 0 outside the area,
                              * 1 inside and unseen, 2 seen */
    long inside, seen;
} sns_map;

/** Bytes a map over p at cell size cell_m needs; 0 when cell_m is not positive. */
long sns_map_bytes(const ply_polygon *p, double cell_m);

/** Lays the grid over p into buf (sns_map_bytes(p, cell_m) bytes). */
void sns_map_init(sns_map *m, const ply_polygon *p, double cell_m, uint8_t *buf);

/** Marks the swath of a vehicle at (x, y) with heading psi: both sides from g/2 to R. */
void sns_map_mark(sns_map *m, double x, double y, double psi, double gap_half_m, double range_m);

/** sns_map_mark with cos ψ and sin ψ given (the caller's for the step); the same cells. */
void sns_map_mark_cs(sns_map *m, double x, double y, double cos_psi, double sin_psi, double gap_half_m,
                     double range_m);

#define SNS_MEMO_POINTS 64 /* swath samples a memo keeps (both sides): 32 radii */

/** A vehicle's last full marking of a map: its map, pose and swath, and how near to a
 *  cell's edge each sample point came (margin, in cells; n points, 0 when the swath had
 *  more than SNS_MEMO_POINTS). Plain data; zero it to start (a memo of no map marks in
 *  full). */
typedef struct sns_mark_memo {
    const sns_map *map;
    double x, y, c, s, gap_half_m, range_m;
    int n;
    double margin[SNS_MEMO_POINTS];
    double r[SNS_MEMO_POINTS / 2]; /* the radius of points 2i and 2i + 1, as the marking summed it */
    double least; /* the smallest of them */
} sns_mark_memo;

/** sns_map_mark_cs without the sample points that cannot mark anything: a cell, once
 *  seen, stays seen, so a point that cannot have left the cell it was in at the memo's
 *  marking (the pose has moved by less than its margin allows) would mark an already
 *  seen cell again. The others are marked as sns_map_mark_cs marks them; when more than
 *  a quarter of them have to be, the whole swath is marked and the memo renewed. The
 *  cells marked and the count seen are those of marking every call in full. One memo
 *  per vehicle and per map it marks in turn. */
void sns_map_mark_memo(sns_map *m, sns_mark_memo *memo, double x, double y, double cos_psi, double sin_psi,
                       double gap_half_m, double range_m);

/** Seen share of the area's cells. */
double sns_map_fraction(const sns_map *m);

#endif
