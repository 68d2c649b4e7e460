/* SPDX-License-Identifier: MIT
 * navplan.h — the plan's navigation-error budget (issue 22): the error each vehicle's
 * estimate is predicted to reach along its planned legs, from the navigation model's
 * own growth law (nav.h: σ grows by hypot(DVL bias, speed × heading bias) a second with
 * bottom lock, plus the current's uncertainty without), reset by the RHAB buoy's USBL
 * fixes while the vehicle is within the modem's range of it (the buoy keeps station
 * over the leader; a fix at most every fix interval, as often as the status ping and
 * the fix both get through: comms.h's loss by range), and by GNSS surfacings the
 * budget needs where the buoy cannot reach, with their time and energy.
 *
 * The budget is requirements.max_position_error_m, by default the error at which the
 * swaths of neighbouring lanes stop overlapping ((W − S)/2 for sweep width W and lane
 * spacing S, in the tightest area; at least NPL_BUDGET_SHARE of S); the prediction is
 * compared with it at 2σ of the cross-track error (95 %: what opens gaps between
 * lanes), which the heading bias drives as well as the DVL's; the rms compared with the
 * runs' is the horizontal error's, √(σ_across² + σ_along²), the along-track σ growing
 * by the DVL's bias alone (issue 22: the cross-track σ alone read 30 % under the runs'
 * rms on coastal). The group run flies the schedule (group_route.c):
 * at the surfacing's plan time the route has a GDN_SURFACE point where the vehicle
 * climbs circling, holds NPL_SURFACE_S at the surface taking a GNSS fix a second, and
 * on a lane backs up npl_backup_m along it while diving, so that it passes the point
 * again at survey depth and the lane has no unseen stretch. npl_surfacing_s is that
 * manoeuvre's time, which the schedule's cost is (not in the plan's duration_s).
 *
 * No I/O; the result lives in the caller's storage. */
#ifndef SHOAL_ENGINE_NAVPLAN_H
#define SHOAL_ENGINE_NAVPLAN_H

#include "comms.h"
#include "nav.h"
#include "plan.h"
#include "rng.h"

#define NPL_BUDGET_SHARE 0.25   /* the default budget is never below this share of the spacing */
#define NPL_SURFACE_S 60.0      /* at the surface for a GNSS fix */
#define NPL_GNSS_RATE_HZ 1.0    /* fixes a second while at the surface (group_step.c) */
#define NPL_BACK_PER_M 8.0      /* backing up a lane: 8 m along per m of dive (7°, as a run-in) */
#define NPL_BACK_MIN_M 60.0     /* … at least (two turning circles of the route's 12 m) */
#define NPL_BACK_MAX_M 300.0
#define NPL_STEP_S 10.0         /* prediction step along the legs */

/* The vehicles' clocks behind the plan's when they document contacts (issue 22): the
 * plan's own timing has none (its documentation budget is an allowance at the end), so
 * the partitions fall out of step with it as each documents what it finds — coastal's
 * lanes ran 400–1,250 s off the plan by mid-mission in seed 1, the vehicles farther
 * apart than planned. A draw puts Poisson(documentation_n / vehicles) contacts on each
 * vehicle (plan.c's budget), uniformly over the time of its legs in the areas, each
 * holding it documentation_s / documentation_n off its legs. The navigation and the
 * comms predictions average over NPL_DOC_RUNS draws of the plan's own stream. */
#define NPL_MAX_DOCS 128        /* holds per vehicle and draw */
#define NPL_DOC_RUNS 8
#define NPL_DOC_SEED 0x22d0c5u

typedef struct npl_docs {
    int n[PLN_MAX_VEHICLES];
    double at[PLN_MAX_VEHICLES][NPL_MAX_DOCS];   /* plan times of the holds, ascending */
    double hold[PLN_MAX_VEHICLES][NPL_MAX_DOCS]; /* how long each holds the vehicle, s */
    double dur;                                  /* one documentation, s */
    double end[PLN_MAX_VEHICLES];                /* in the water until */
} npl_docs;

/** The plan's own timing: no documentation, each vehicle out at its duration_s. */
void npl_docs_none(const pln_plan *p, npl_docs *s);

/** One draw from r (npl_docs_horizon: when the last vehicle is out of the water). */
void npl_docs_draw(const pln_plan *p, rng *r, npl_docs *s);

/** Adds p->nav's listed surfacings to s as holds of their cost (the run flies each at
 *  its plan time: the climb, the time at the surface, the dive and the back-up). */
void npl_docs_add_surfacings(const pln_plan *p, npl_docs *s);

/** When the last vehicle is out of the water under s. */
double npl_docs_horizon(const pln_plan *p, const npl_docs *s);

/** Vehicle k's plan time at time t under s (held at a contact while documenting it, at
 *  a surfacing while surfacing). */
double npl_docs_plan_time(const npl_docs *s, int k, double t);

/** Vehicle k's planned position at plan time t (its first point before, its last
 *  after), the area (−1 off the areas) and the kind (pln_leg_kind) of the leg it is on. */
void npl_position_at(const pln_plan *p, int k, double t, double *x, double *y, double *z, int *area, int *kind);

/** The same, searching from leg *cursor on (start it at 0) and leaving there the leg
 *  found: for a walk along the plan with t never decreasing, without rescanning. */
void npl_position_from(const pln_plan *p, int k, double t, int *cursor, double *x, double *y, double *z, int *area,
                       int *kind);

/** How far back along a lane a vehicle surfaced at depth_m goes to dive again, m. */
double npl_backup_m(double depth_m);

/** The time a GNSS surfacing from depth_m costs at speed U (m/s): the climb at the
 *  guidance's GDN_ASCENT_RATE_MPS, the hold, and on a lane (on_lane) the way back
 *  npl_backup_m and on again to the point with the two turns. */
double npl_surfacing_s(double depth_m, double U, int on_lane);

/** Predicts the navigation error of plan p (of mission m) and schedules the GNSS
 *  surfacings its budget needs into p->nav (see plan.h), and without the buoy
 *  (fleet.buoy false) the leader's report surfacings within radio ra's reach of the
 *  post. fix_interval_s: the buoy's USBL fix interval (grp_def.acoustic_fix_s; 0: no
 *  buoy fixes). */
void npl_predict(const msn_mission *m, pln_plan *p, const nav_def *nd, const com_def *ac, const com_def *ra,
                 double fix_interval_s);

#endif
