/* SPDX-License-Identifier: MIT
 * batch.h — a rehearsal's seeds flown on worker threads, for `shoal montecarlo` (one
 * rank's block) and shoald's rehearsal jobs alike, so both fly seed s the same way and
 * get the same figures. Seed i of the batch is base.seed + first + i (its navigation
 * noise seeded alike), flown to its end as grp_run does.
 *
 * Threads take the next seed from a shared counter, so the order seeds end in varies
 * but out[i] does not. A stop request is seen between simulated hours of a seed: the
 * seeds in flight end early and are not reported; every seed reported is whole.
 *
 * Ownership: every pointer in bat_job is borrowed for the call. */
#ifndef SHOAL_RUNTIME_BATCH_H
#define SHOAL_RUNTIME_BATCH_H

#include "../engine/group.h"

typedef struct bat_job {
    const msn_mission *m;
    const pln_plan *p;
    const veh_model *vm;
    const ctl_autopilot_def *ap;
    grp_def base;      /* base.seed: the batch's first seed */
    int first, runs;   /* this share: seeds base.seed + first … + first + runs − 1 */
    grp_summary *out;  /* runs results, out[i] for seed base.seed + first + i */
    int threads;       /* 1..256 (more than runs: runs) */
    int nice;          /* > 0: the workers' scheduling priority lowered by that much */
    /* called on a worker thread as each seed ends, one call at a time; NULL: none */
    void (*on_seed)(void *ctx, int i, const grp_summary *s);
    void *ctx;
    const int *stop;   /* non-zero (read atomically): end early; NULL: never */
} bat_job;

/** Flies the share, blocking until every seed has ended, a run failed or stop was
 *  raised. *done (may be NULL) gets the number of seeds whole in out. SHL_OK when all
 *  ran; SHL_ESTATE "stop" when stopped; the failing seed's code with e naming it
 *  ("seed 17: …") when a run could not be built. */
shl_code bat_run(const bat_job *j, int *done, shl_err *e);

#endif
