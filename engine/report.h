/* SPDX-License-Identifier: MIT
 * report.h — a group run at the edges, shared by `shoal run` and shoald: the summary
 * JSON (per-vehicle figures as arrays, vehicle 1 first; NaN figures as null) and the
 * fault specification "KIND:VEHICLE@T_S,…" (KIND thruster|comms|nav|battery, VEHICLE
 * 1-based, 1 the leader).
 *
 * Ownership: json_t results are new references the caller json_decref's. */
#ifndef SHOAL_ENGINE_REPORT_H
#define SHOAL_ENGINE_REPORT_H

#include <jansson.h>
#include <stdint.h>

#include "group.h"

#define REP_MAX_FAULT_SPEC 1024

/** The run's figures (wall_s ≤ 0: no real-time factor). */
json_t *rep_summary_json(const msn_mission *m, const pln_plan *p, const grp_summary *s, double wall_s, uint64_t seed);

/** The events by kind, only the kinds that happened ({"lane_done": 150, …}): the run
 *  summary's and a rehearsal seed's record's "events". */
json_t *rep_events_json(const long events[GRP_EV_COUNT]);

/** Parses spec into d->faults (time order) for a plan of nv vehicles. SHL_EINVAL /
 *  SHL_ERANGE with field "faults" and a message naming the fault. */
shl_code rep_parse_faults(const char *spec, int nv, grp_def *d, shl_err *e);

#endif
