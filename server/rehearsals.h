/* SPDX-License-Identifier: MIT
 * rehearsals.h — shoald's rehearsal jobs (issue 25): a Monte Carlo batch of a stored
 * plan, queued by the API and flown one job at a time — on the server's own worker
 * threads at lowered priority, or, with an MPI hostfile, by `shoal montecarlo` under
 * mpirun on the team's machines — each seed's result stored as it ends, progress and
 * the end published on the websocket topic "rehearsal:ID".
 *
 * The policy that keeps live runs first: one job flies at a time, on `threads` worker
 * threads (default: every core but one, at least one) lowered by `nice` (default 10,
 * so a live run's thread gets about ten times their CPU share when they compete); at
 * most `max_queued` jobs wait; a job has at most DB_MAX_REHEARSAL_RUNS seeds.
 *
 * Threads: every call may come from any thread. Ownership: rj_create's strings are
 * copied; rj_destroy stops the flying job (it ends as interrupted, its seeds kept). */
#ifndef SHOAL_SERVER_REHEARSALS_H
#define SHOAL_SERVER_REHEARSALS_H

#include <jansson.h>
#include <stdint.h>

#include "../db/db.h"
#include "hub.h"

typedef struct rj_opts {
    int threads;             /* 1..64; 0: every core but one */
    int nice;                /* 0..19 */
    int max_queued;          /* 1..64 */
    const char *mpi_hostfile; /* NULL or "": fly on the server's threads */
    int mpi_ranks;           /* mpirun -n (with a hostfile; 1..1024) */
    const char *shoal_bin;   /* the shoal tool mpirun starts; NULL: beside shoald */
    const char *vehicle_dir, *rules_dir;
} rj_opts;

typedef struct rj rj;

/** NULL with e set: SHL_EINVAL naming the bad option ("rehearsal_threads", "mpi_ranks"
 *  …), the hostfile or the shoal tool not readable/executable; SHL_ENOMEM. */
rj *rj_create(db *d, hub *h, const rj_opts *o, shl_err *e);

/** Queues stored rehearsal id (state queued). SHL_ERANGE "rehearsals" when max_queued
 *  wait already. */
shl_code rj_start(rj *o, int64_t id, shl_err *e);

/** Asks rehearsal id to stop: a queued one ends at once, a flying one after the seeds
 *  in flight (within a simulated hour of each); both end as stopped with the seeds
 *  already stored. SHL_ESTATE when it is neither queued nor flying here. */
shl_code rj_stop(rj *o, int64_t id, shl_err *e);

/** The live progress of a queued or flying job ({state, done, runs, eta_s, where});
 *  NULL when it is neither. */
json_t *rj_live(rj *o, int64_t id);

/** Where jobs fly ("threads" or "mpi"), for new rehearsals' rows. */
const char *rj_where(const rj *o);

void rj_counts(rj *o, int *flying, int *queued);

void rj_destroy(rj *o);

#endif
