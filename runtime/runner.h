/* SPDX-License-Identifier: MIT
 * runner.h — a group run on its own thread (issue 5's pacing): as fast as it goes, or
 * at k × real time; paused, resumed, stopped and sent operator commands from any other
 * thread. The engine (group.h) is single-threaded and has no clock; this module owns
 * the thread, the wall clock and the lock that serialises every call into the run.
 *
 * The run's callbacks (grp_def.on_frame / on_event) are called on the runner's thread
 * with the lock held: they must not call back into this module, and should hand their
 * data on quickly (the server copies frames into its websocket queues).
 *
 * Ownership: run_start takes the grp_sim; run_free stops the thread if it still runs,
 * joins it and destroys the run. */
#ifndef SHOAL_RUNTIME_RUNNER_H
#define SHOAL_RUNTIME_RUNNER_H

#include "../engine/group.h"

typedef enum run_state { RUN_RUNNING = 0, RUN_PAUSED, RUN_STOPPED, RUN_FINISHED, RUN_FAILED } run_state;

typedef struct run_ctl run_ctl;

/** Starts flying g on a new thread at pace × real time (0: as fast as it goes; at
 *  most 1e6). NULL with e set (SHL_EINVAL for the pace, SHL_ENOMEM, or the thread
 *  could not start); g is then still the caller's. */
run_ctl *run_start(grp_sim *g, double pace, shl_err *e);

void run_pause(run_ctl *r);
void run_resume(run_ctl *r);
/** Ends the run where it is (the figures so far stay readable). */
void run_stop(run_ctl *r);
/** Changes the pace of a running run (as run_start). */
shl_code run_set_pace(run_ctl *r, double pace, shl_err *e);
/** An operator command into the run (grp_command); SHL_ESTATE once it has ended. */
shl_code run_command(run_ctl *r, grp_command_kind kind, int vehicle, shl_err *e);
/** The same with its payload (grp_command_args). */
shl_code run_command_args(run_ctl *r, const grp_command_arg *a, shl_err *e);
/** A fault into the run now (grp_inject_fault); SHL_ESTATE once it has ended. */
shl_code run_fault(run_ctl *r, grp_fault_kind kind, int vehicle, shl_err *e);
/** The gains vehicle k (0-based) flies now (grp_vehicle_gains). */
shl_code run_gains(run_ctl *r, int k, ctl_autopilot_def *out, shl_err *e);

run_state run_get_state(run_ctl *r);
const char *run_state_name(run_state s);
/** Simulated time now, s. */
double run_sim_time(run_ctl *r);
/** A consistent snapshot: the latest frame and the figures so far (either may be NULL). */
void run_snapshot(run_ctl *r, grp_frame *frame, grp_summary *summary);
/** Blocks until the run has ended (finished, stopped or failed). */
void run_wait(run_ctl *r);
/** Why the run failed (empty otherwise). */
void run_error(run_ctl *r, shl_err *e);
/** Wall seconds the run has been stepping (pauses excluded). */
double run_wall_s(run_ctl *r);

void run_free(run_ctl *r);

#endif
