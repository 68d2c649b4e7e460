/* SPDX-License-Identifier: MIT
 * coverage.h — the local planner's geometry (seed 000 MM-4-6, PLANNING-NOTES §1): a
 * parallel-track ("lawnmower") coverage of one area with lanes `spacing_m` apart.
 *
 *  - Sweep direction: the lanes run along the heading that minimises the cost
 *    lanes × turn + area / spacing, searched over every shell edge direction (where the
 *    minimum width of a convex area is attained, rotating calipers) and a grid of
 *    angles (for non-convex areas), whichever is cheaper.
 *  - Lanes are cut from scan lines across the polygon (holes included), each extended
 *    so that its whole strip of width d — not just its centreline — covers the area
 *    where the boundary is slanted, plus an optional straight run-in/out.
 *  - Non-convex areas and holes: a boustrophedon cell decomposition — consecutive scan
 *    intervals that overlap one to one form a cell; a split or merge starts new cells —
 *    and each cell is flown as a boustrophedon; cells are chained nearest-first with
 *    the best of their four entry corners.
 *  - Around every hole a contour pass d/2 out from its edge covers the slivers that
 *    lanes cut by the hole leave under its slanted edges.
 *  - Turns between adjacent lanes are forward-only Dubins turns for the vehicle's
 *    turning radius r: d ≥ 2r gives π r + (d − 2r), d < 2r the Ω turn r (π + 4β),
 *    β = arccos((d + 2r) / 4r) between lane ends that line up; where they do not (a
 *    slanted boundary) the general Dubins path (cov_dubins_path) joins them.
 *  - Several vehicles: a formation sweep (n abreast on n adjacent lanes, so a vehicle's
 *    turns span n·d on average) or a partition into contiguous groups of lanes of the
 *    least makespan; cov_split costs both.
 *
 * Ownership: cov_plan is large (COV_MAX_LANES lanes): the caller allocates it. */
#ifndef SHOAL_ENGINE_COVERAGE_H
#define SHOAL_ENGINE_COVERAGE_H

#include "keepout.h"
#include "poly.h"
#include "shl.h"

#define COV_MAX_LANES 8192
#define COV_MAX_VEHICLES 16

typedef struct cov_def {
    double spacing_m;
    double turn_radius_m;
    double run_m;          /* straight run-in/out added at each end of a lane */
    double angle_step_rad; /* grid of the sweep-angle search; 1° when 0 */
    int fixed_angle;       /* use `angle` instead of searching */
    double angle;
    double start_x, start_y; /* where the vehicle comes from: picks the first cell and corner */
    /* keep-outs (NULL: none): lanes are cut where their centre line comes within a
     * zone's clearance, and end keepout_end_m short of that along the line (the turn
     * beyond a lane's end); ends so cut are neither widened nor run out, and the
     * contour passes are laid around the zones at clearance + spacing/2 */
    const ko_set *keepout;
    double keepout_end_m;
} cov_def;

typedef struct cov_lane {
    ply_pt a, b;  /* flown from a to b */
    int cell;     /* −r for the contour pass around hole ring r */
    int line;     /* scan-line index across the area; −1 on a contour */
} cov_lane;

typedef struct cov_plan {
    double theta;          /* lane heading, rad in [0, π) */
    double width_m;        /* w(θ) */
    double min_width_m, min_width_theta;
    double area_m2;
    int n_lines;           /* scan lines N = ceil(w / d) */
    double spacing_m;      /* spacing flown: w / N ≤ d, the N lanes spread evenly */
    int n_lanes;           /* lanes (intervals), in flight order: lanes[] below */
    int n_cells;
    double lane_length_m;  /* Σ lane lengths */
    double turn_length_m;  /* Σ turns between adjacent lanes of a cell */
    double link_length_m;  /* Σ straight links between cells (and to the hole contours) */
    double entry_length_m; /* from the start point to the first lane: not part of the path */
    int n_turns, n_omega;
    double lower_bound_m;  /* A/s + (⌈w_min/s⌉ − 1) T(s, r), s the spacing flown */
    double path_length_m;  /* lanes + turns + links, from the first lane to the last */
    int loops_dropped;     /* contour pieces inside the area left out: they would enter a keep-out */
    cov_lane lanes[COV_MAX_LANES]; /* last: cov_plan_area clears everything before it */
} cov_plan;

/** Forward-only Dubins turn between antiparallel lanes d apart for turning radius r. */
double cov_turn_length(double d, double r);

/** The shortest forward-only path of curvature ≤ 1/r from pose (a, ha) to (b, hb)
 *  (Dubins 1957: one of the words LSL RSR LSR RSL RLR LRL; headings in the x–y frame,
 *  rad, counter-clockwise from +x). Lane ends that do not line up are joined by it
 *  rather than by a U turn plus a straight. */
typedef struct cov_dubins {
    ply_pt a;
    double ha, r;
    int turn[3];       /* +1 left (counter-clockwise), −1 right, 0 straight */
    double seg[3];     /* segment lengths, m */
    double length_m;
} cov_dubins;

/** Fills *out; r ≤ 0 gives the straight segment. Returns the length. */
double cov_dubins_path(ply_pt a, double ha, ply_pt b, double hb, double r, cov_dubins *out);

/** Samples the path into pts (at most max): the start, then a point every max_turn_rad
 *  of arc and at each segment's end. Returns the count, ≥ 2 when max ≥ 2. */
int cov_dubins_sample(const cov_dubins *d, double max_turn_rad, ply_pt *pts, int max);

/** Plans the coverage of p (valid, normalised) per d. SHL_EINVAL for a bad def,
 *  SHL_ERANGE when more than COV_MAX_LANES lanes would be needed. */
shl_code cov_plan_area(const ply_polygon *p, const cov_def *d, cov_plan *out, shl_err *e);

/** How a plan's lanes are shared among n vehicles. */
typedef struct cov_split {
    int n;
    int formation;             /* 1: formation sweep, 0: partition */
    int first_lane[COV_MAX_VEHICLES], n_lanes[COV_MAX_VEHICLES]; /* partition: contiguous runs */
    double length_m[COV_MAX_VEHICLES]; /* path length per vehicle */
    double makespan_m;         /* longest */
} cov_split;

/** Costs both ways of sharing plan among n vehicles at spacing d and radius r: *formation
 *  (lanes k, k + n, …) and *partition (contiguous lane groups of the least makespan).
 *  With a depot (NULL: none) every vehicle's length includes the straight runs from it
 *  to its first lane and back from its last, so runs far from the depot get less work. */
void cov_split_costs(const cov_plan *plan, int n, double d, double r, const ply_pt *depot,
                     cov_split *formation, cov_split *partition);

#endif
