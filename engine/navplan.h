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
 * compared with it at 2σ (95 %). The simulated runs do
 * not fly the scheduled surfacings yet: the schedule is advice, and says so.
 *
 * No I/O; the result lives in the caller's storage. */
#ifndef SHOAL_ENGINE_NAVPLAN_H
#define SHOAL_ENGINE_NAVPLAN_H

#include "comms.h"
#include "nav.h"
#include "plan.h"

#define NPL_BUDGET_SHARE 0.25   /* the default budget is never below this share of the spacing */
#define NPL_SURFACE_S 60.0      /* at the surface for a GNSS fix */
#define NPL_CLIMB_PITCH 0.26    /* rad (15°): the climb and dive to and from it */
#define NPL_STEP_S 10.0         /* prediction step along the legs */

/** Predicts the navigation error of plan p (of mission m) and schedules the GNSS
 *  surfacings its budget needs into p->nav (see plan.h). fix_interval_s: the buoy's
 *  USBL fix interval (grp_def.acoustic_fix_s; 0: no buoy fixes). */
void npl_predict(const msn_mission *m, pln_plan *p, const nav_def *nd, const com_def *ac, double fix_interval_s);

#endif
