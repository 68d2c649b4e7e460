/* SPDX-License-Identifier: MIT
 * mcmpi.h — `shoal montecarlo` across processes and hosts with MPI (OpenMPI's mpirun):
 * whether this process was launched by mpirun, the world's rank and size, the batch's
 * contiguous share per rank, rank 0's bytes broadcast, a status agreed by every rank and
 * the fixed-size per-run results gathered to rank 0 in batch order. A process that
 * mpirun did not start never initialises MPI, so a plain `shoal` stays as it was; a
 * build without OpenMPI (SHOAL_MPI undefined) runs as one process and refuses to run
 * under mpirun rather than have every rank fly the whole batch.
 *
 * Every call but mcm_launched, mcm_cores and mcm_share is collective once mcm_init has
 * initialised MPI: all ranks make it, in the same order. Ownership: caller storage,
 * except mcm_bcast, which gives the other ranks a malloc'd copy they free. */
#ifndef SHOAL_CLI_MCMPI_H
#define SHOAL_CLI_MCMPI_H

#include <stddef.h>

#include "../engine/shl.h"

typedef struct mcm_world {
    int rank, size; /* 0 and 1 for a process mpirun did not start */
    int local;      /* ranks on this host, this one included */
    int active;     /* 1 from mcm_init (under mpirun) to mcm_finalize */
} mcm_world;

/** 1 when mpirun (OpenMPI or a PMIx launcher) started this process: its environment
 *  has OMPI_COMM_WORLD_SIZE or PMIX_RANK. Reads the environment only. */
int mcm_launched(void);

/** The threads a rank runs by default: the cores of its affinity mask (mpirun binds a
 *  rank to a core up to two ranks), and no more than its share of the host's cores when
 *  w->local ranks share them; at least 1. */
int mcm_cores(const mcm_world *w);

/** Fills w: initialises MPI when launched by mpirun, else rank 0 of 1 without MPI.
 *  SHL_ESTATE "mpi" when launched but built without MPI or MPI_Init failed. */
shl_code mcm_init(mcm_world *w, shl_err *e);

/** Ends MPI (after the last collective call); harmless when not active. */
void mcm_finalize(mcm_world *w);

/** Ends every rank of the job with code, now (after the caller printed why). */
void mcm_abort(const mcm_world *w, int code) __attribute__((noreturn));

/** The largest rc over all ranks, on every rank: 0 only when every rank had 0. */
int mcm_agree(const mcm_world *w, int rc);

/** Rank 0's v, on every rank. */
double mcm_root_value(const mcm_world *w, double v);

/** This rank's share of a batch of total items: *first and *count, contiguous blocks in
 *  rank order whose sizes differ by at most one, the larger ones first (so rank 0 has
 *  one whenever total > 0; a later rank may get none). */
void mcm_share(const mcm_world *w, int total, int *first, int *count);

/** Rank 0's *buf of *len bytes (at most limit) to every rank: the others get a malloc'd
 *  copy in *buf (NUL-terminated, caller frees). When rank 0 passes *buf NULL, every rank
 *  gets SHL_ENOTFOUND and *buf NULL. SHL_ENOMEM on a rank that could not allocate: it
 *  has left the broadcast, and the caller must mcm_abort. */
shl_code mcm_bcast(const mcm_world *w, char **buf, size_t *len, size_t limit, shl_err *e);

/** Gathers total items of item bytes to rank 0's all[0..total-1] (unused elsewhere, may
 *  be NULL): each rank gives its mcm_share of them in mine, in order; rank 0's mine may
 *  be all itself (its share comes first), which saves a copy. The items travel as bytes,
 *  so every host runs the same build. SHL_ERANGE for an item too large; SHL_ENOMEM on
 *  rank 0, which has then left the gather, and the caller must mcm_abort. */
shl_code mcm_gather(const mcm_world *w, const void *mine, size_t item, void *all, int total, shl_err *e);

#endif
