/* SPDX-License-Identifier: MIT
 * runs.h — the server's simulated runs: a pool of at most max_active runs flying at
 * once, each on its own runner thread (runner.h), the rest queued in order. A run is
 * built from its stored plan — the plan document carries its mission, which is parsed
 * and planned again (the planner is deterministic) — and flown with the run's seed,
 * pace and faults. While it flies, its frames go to the websocket hub at rate_hz per
 * wall second and to the store down-sampled to one per vehicle every
 * RM_STORE_EVERY_S simulated seconds; its events go to both, every one. When it ends
 * its state and summary are stored and published.
 *
 * Threads: every function may be called from any thread. A monitor thread notices
 * runs that ended and starts queued ones.
 *
 * Ownership: rm_create borrows db and hub (they must outlive it); rm_destroy stops
 * the runs still flying (stored as 'interrupted': the server is going away) and frees
 * everything. */
#ifndef SHOAL_SERVER_RUNS_H
#define SHOAL_SERVER_RUNS_H

#include <jansson.h>
#include <stdint.h>

#include "../engine/group.h"
#include "../engine/shl.h"
#include "../db/db.h"
#include "hub.h"

#define RM_STORE_EVERY_S 10.0
#define RM_MAX_RUNS 256 /* flying or queued at once */

typedef struct rm rm;

rm *rm_create(db *d, hub *h, const char *vehicle_dir, const char *rules_dir, int max_active, shl_err *e);

/** Starts (or queues) stored run `id`, which must be 'queued'. SHL_ERANGE when too
 *  many runs are waiting; SHL_EINVAL when its plan cannot be flown (the run is stored
 *  as 'failed' with the reason). */
shl_code rm_start(rm *r, int64_t id, shl_err *e);

/** "pause", "resume" or "stop" a run that is flying (or, for stop, queued).
 *  SHL_ENOTFOUND when the run is not active, SHL_EINVAL for another action. */
shl_code rm_control(rm *r, int64_t id, const char *action, shl_err *e);

/** An operator command into a flying run (grp_command_args: it goes over the modelled
 *  links). With lonlat, a's waypoints are given there as lon/lat degrees (lonlat[i])
 *  and their x_m, y_m are filled in the run's mission frame. SHL_ESTATE when the run is
 *  not flying. */
shl_code rm_command(rm *r, int64_t id, grp_command_arg *a, const double (*lonlat)[2], shl_err *e);

/** A fault into a flying run now (vehicle 0-based; run_fault). SHL_ESTATE when the run
 *  is not flying. */
shl_code rm_fault(rm *r, int64_t id, grp_fault_kind kind, int vehicle, shl_err *e);

/** The autopilot gains vehicle k (0-based) of a flying run flies now. SHL_ESTATE when
 *  the run is not flying, SHL_EINVAL (field "vehicle") for a bad k. */
shl_code rm_gains(rm *r, int64_t id, int k, ctl_autopilot_def *out, shl_err *e);

/** A stored plan made ready to fly: its mission parsed, its vehicle file loaded from
 *  vehicle_dir and the plan made again from them (the planner is deterministic, so it
 *  is the plan that was stored). plan_json (may be NULL) gets the stored plan's text,
 *  the caller's to free. SHL_ENOTFOUND "id" for no such plan; the parse or planning
 *  failure otherwise. */
shl_code rm_load_plan(db *d, const char *vehicle_dir, int64_t plan_id, msn_mission *m, pln_plan *p, veh_model *vm,
                      ctl_autopilot_def *ap, char **plan_json, shl_err *e);

/** The run's live state as JSON (state, t_s, planned_s, and with with_summary the
 *  figures so far — built only when asked: polling a run should be cheap); NULL when
 *  the run is neither flying nor queued. A run that has ended but is not yet stored
 *  reads "running": a terminal state is only ever reported with its stored figures. */
json_t *rm_live(rm *r, int64_t id, int with_summary);

/** Flying and queued runs. */
void rm_counts(rm *r, int *active, int *queued);

void rm_destroy(rm *r);

#endif
