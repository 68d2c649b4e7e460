/* SPDX-License-Identifier: MIT
 * rehearse.h — the figures of a rehearsal (a Monte Carlo batch of one plan over many
 * seeds), shared by `shoal montecarlo` and shoald's rehearsal jobs so both print the
 * same summary from the same per-seed results: one seed's result as JSON and back
 * (what the server stores, what `--json-runs` writes and the import reads), and the
 * batch summary (mean, p5, p95, min, max of each figure; the pod measured against the
 * planner's with its binomial standard error).
 *
 * Doubles are written by jansson at 17 significant digits, so a result read back is
 * the same bits and a summary of imported results is the summary of the batch.
 *
 * Ownership: json_t results are new references the caller json_decref's. */
#ifndef SHOAL_ENGINE_REHEARSE_H
#define SHOAL_ENGINE_REHEARSE_H

#include <jansson.h>
#include <stdint.h>

#include "group.h"

/* the most problem runs a summary lists by seed */
#define REH_MAX_LISTED 100

/** One seed's result: the run's figures a batch summary reads, plus seed (1-based
 *  energy per vehicle in "energy_wh"; NaN and infinite figures as null). NULL when out
 *  of memory. */
json_t *reh_seed_json(uint64_t seed, const grp_summary *s);

/** Reads one seed's result (as reh_seed_json writes it) into out (the other figures
 *  zero) and its seed. SHL_EINVAL naming the field ("seed", "finished", "energy_wh[2]"
 *  …); a null number reads as NaN. */
shl_code reh_seed_parse(const json_t *j, uint64_t *seed, grp_summary *out, shl_err *e);

/** The summary of runs results out[0..runs-1], out[i] from seed first_seed + i (the
 *  same however the runs were shared out), against plan p (its duration, energy and
 *  feasibility; NULL: those figures null); ranks, threads and wall_s only describe how
 *  it was flown. problem_runs lists at most REH_MAX_LISTED seeds. NULL when out of
 *  memory. */
json_t *reh_summary_json(const char *mission, const pln_plan *p, int runs, uint64_t first_seed, const grp_summary *out,
                         int ranks, int threads, double wall_s);

#endif
