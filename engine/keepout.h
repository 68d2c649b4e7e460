/* SPDX-License-Identifier: MIT
 * keepout.h — the places no leg may enter (issue 16): every hole of every search area
 * (an island, a shoal, a wreck inside the area) and every mission exclusion (a wreck,
 * a cable, a no-go box, land), each inflated by a clearance. The planners cut lanes,
 * turns and transits by it, the plan's self-check measures every leg against it, and
 * a run raises an event when a vehicle's true position enters it.
 *
 * Geometry. A zone is one ring taken as a region (a hole ring of an area, or the shell
 * of an exclusion; an exclusion's own holes are ignored, which only adds to what is
 * kept out). "Within D of a zone" is exact, not polygonal: the region itself plus the
 * capsule of radius D around every edge (the Minkowski sum with a disc), so corners
 * are rounded as a vehicle's clearance is. The primitive is the set of parameters t
 * for which o + t·u (u a unit vector) lies within D of a zone: for each edge the
 * capsule is convex, so its part of the line is one interval; the region's part comes
 * from the even-odd crossings of the ring. A negative D shrinks the zone instead (the
 * region less the capsules), which is how the self-check applies its tolerance.
 *
 * Clearance. requirements.clearance_m when given, else the vehicle's length plus the
 * larger of the navigation margin (requirements.margin_m) and KO_GUIDANCE_M, the
 * cross-track error waypoint guidance leaves on a straight leg; per exclusion,
 * properties.clearance_m overrides it.
 *
 * Ownership: ko_set is a plain struct (about 160 kB) in caller storage; it points into
 * the mission it was built from, which must outlive it. Nothing here allocates. */
#ifndef SHOAL_ENGINE_KEEPOUT_H
#define SHOAL_ENGINE_KEEPOUT_H

#include "mission.h"
#include "poly.h"
#include "shl.h"

#define KO_MAX_ZONES (MSN_MAX_EXCLUSIONS + MSN_MAX_AREAS * (PLY_MAX_RINGS - 1))
#define KO_MAX_IV 256       /* intervals of one line against the whole set */
#define KO_GUIDANCE_M 5.0   /* cross-track error on a straight leg, part of the default */
#define KO_TOLERANCE_M 0.5  /* what the self-check forgives */

typedef struct ko_zone {
    const ply_polygon *poly;
    int ring;             /* the ring of poly taken as the region */
    int area;             /* the area whose hole it is, −1 for an exclusion */
    int index;            /* the hole's ring number, or the exclusion's index */
    double clearance_m;
    double x0, y0, x1, y1; /* bounding box of the ring */
    char name[96];        /* for messages: "exclusion 2 \"wreck\"", "hole 1 of area \"a\"" */
} ko_zone;

typedef struct ko_set {
    int n;
    double clearance_m;   /* the default the zones without their own use */
    ko_zone z[KO_MAX_ZONES];
} ko_set;

typedef struct ko_iv {
    double lo, hi;
} ko_iv;

/** The default clearance for a vehicle of length_m under the mission's requirements. */
double ko_default_clearance(const msn_mission *m, double length_m);

/** Builds the set of m's holes and exclusions with clearance (≥ 0; NAN: the default
 *  for length_m). SHL_EINVAL "clearance_m" for a negative or non-finite value. */
shl_code ko_build(const msn_mission *m, double clearance_m, double length_m, ko_set *s, shl_err *e);

/** Parameters t (sorted, disjoint, merged) for which o + t·u is within clearance + extra
 *  of some zone (extra < 0 shrinks each zone by −extra beyond its clearance), clipped to
 *  [t0, t1]. Returns the count (at most max; the rest is merged into the last). */
int ko_line(const ko_set *s, ply_pt o, ply_pt u, double t0, double t1, double extra, ko_iv *iv, int max);

/** As ko_line for zone k alone. */
int ko_line_zone(const ko_set *s, int k, ply_pt o, ply_pt u, double t0, double t1, double extra, ko_iv *iv, int max);

/** Metres of the segment a–b within clearance + extra of zone k. */
double ko_segment_inside_zone(const ko_set *s, int k, ply_pt a, ply_pt b, double extra);

/** 1 when the segment a–b stays farther than clearance + extra from every zone. */
int ko_segment_clear(const ko_set *s, ply_pt a, ply_pt b, double extra);

/** The zone whose clearance + extra (x, y) is within, or −1. */
int ko_point_zone(const ko_set *s, double x, double y, double extra);

/** The unit vector (ux, uy) at (x, y) that leads out of zone k fastest: away from the
 *  nearest point of its boundary (towards it from inside). */
void ko_zone_away(const ko_set *s, int k, double x, double y, double *ux, double *uy);

/** Signed distance from (x, y) to zone k's region (negative inside). */
double ko_zone_distance(const ko_set *s, int k, double x, double y);

#endif
