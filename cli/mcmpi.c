/* SPDX-License-Identifier: MIT
 * mcmpi.c — the MPI side of `shoal montecarlo` (see mcmpi.h): launch detection from the
 * environment, MPI_Init only under mpirun, and the few collectives a batch needs (a
 * status agreed with MPI_Iallreduce, the plan's bytes with MPI_Ibcast, the per-run
 * results with MPI_Igatherv; all nonblocking, so that a waiting rank sleeps). Without
 * SHOAL_MPI (no OpenMPI at build time) every call takes its one-process path, which is
 * also the path of a process mpirun did not start (w->active 0). */
#define _GNU_SOURCE /* sched_getaffinity, CPU_COUNT */
#include "mcmpi.h"

#include <limits.h>
#include <sched.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#ifdef SHOAL_MPI
#include <mpi.h>

/* Waits for a nonblocking collective, polling every millisecond. OpenMPI's blocking
 * calls spin on their core while they wait, and a rank done with its share early waits
 * for the slowest one: measured on this 2-core machine, a rank without runs burned 6 s
 * of CPU while the other flew its 7 s run. */
static void wait_quietly(MPI_Request *req)
{
    int done = 0;
    while (MPI_Test(req, &done, MPI_STATUS_IGNORE) == MPI_SUCCESS && !done)
        nanosleep(&(struct timespec){0, 1000000L}, NULL);
}

/* rank 0's n elements of buf to every rank (the others wait while rank 0 plans) */
static void bcast_quietly(void *buf, int n, MPI_Datatype t)
{
    MPI_Request req;
    MPI_Ibcast(buf, n, t, 0, MPI_COMM_WORLD, &req);
    wait_quietly(&req);
}
#endif

int mcm_launched(void)
{
    const char *size = getenv("OMPI_COMM_WORLD_SIZE"), *rank = getenv("PMIX_RANK");
    return (size && *size) || (rank && *rank);
}

int mcm_cores(const mcm_world *w)
{
    long online = sysconf(_SC_NPROCESSORS_ONLN);
    int n = online > 0 ? (int)online : 1;
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) > 0 && CPU_COUNT(&set) < n)
        n = CPU_COUNT(&set);
    /* mpirun binds to a socket beyond two ranks, or not at all: the ranks of a host share
     * its cores */
    int share = w->local > 1 ? (int)(online / w->local) : n;
    return n < share ? n : share > 1 ? share : 1;
}

shl_code mcm_init(mcm_world *w, shl_err *e)
{
    *w = (mcm_world){0, 1, 1, 0};
    if (!mcm_launched())
        return SHL_OK;
#ifdef SHOAL_MPI
    /* the batch's threads never call MPI: only the main thread does */
    int provided;
    if (MPI_Init_thread(NULL, NULL, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
        return shl_fail(e, SHL_ESTATE, "mpi", "MPI_Init failed");
    MPI_Comm_rank(MPI_COMM_WORLD, &w->rank);
    MPI_Comm_size(MPI_COMM_WORLD, &w->size);
    MPI_Comm host;
    if (MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &host) == MPI_SUCCESS) {
        MPI_Comm_size(host, &w->local);
        MPI_Comm_free(&host);
    }
    w->active = 1;
    return SHL_OK;
#else
    /* each rank would fly the whole batch and print it */
    return shl_fail(e, SHL_ESTATE, "mpi",
                    "run under mpirun, but this build has no MPI (install libopenmpi-dev and rebuild)");
#endif
}

void mcm_finalize(mcm_world *w)
{
#ifdef SHOAL_MPI
    if (w->active)
        MPI_Finalize();
#endif
    w->active = 0;
}

void mcm_abort(const mcm_world *w, int code)
{
#ifdef SHOAL_MPI
    if (w->active)
        MPI_Abort(MPI_COMM_WORLD, code);
#else
    (void)w;
#endif
    exit(code);
}

int mcm_agree(const mcm_world *w, int rc)
{
    int all = rc;
#ifdef SHOAL_MPI
    if (w->active) {
        MPI_Request req;
        MPI_Iallreduce(&rc, &all, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD, &req);
        wait_quietly(&req);
    }
#else
    (void)w;
#endif
    return all;
}

double mcm_root_value(const mcm_world *w, double v)
{
#ifdef SHOAL_MPI
    if (w->active)
        bcast_quietly(&v, 1, MPI_DOUBLE);
#else
    (void)w;
#endif
    return v;
}

void mcm_share(const mcm_world *w, int total, int *first, int *count)
{
    /* the remainder to the first ranks, so rank 0 has runs whenever there are any */
    int q = total / w->size, rem = total % w->size;
    *first = w->rank * q + (w->rank < rem ? w->rank : rem);
    *count = q + (w->rank < rem);
}

shl_code mcm_bcast(const mcm_world *w, char **buf, size_t *len, size_t limit, shl_err *e)
{
    long long n = w->rank == 0 ? (*buf && *len <= limit && *len < INT_MAX ? (long long)*len : -1) : 0;
#ifdef SHOAL_MPI
    if (w->active)
        bcast_quietly(&n, 1, MPI_LONG_LONG);
#endif
    if (n < 0) {
        if (w->rank != 0)
            *buf = NULL;
        return shl_fail(e, SHL_ENOTFOUND, "plan", "rank 0 has nothing to send");
    }
    if (!w->active)
        return SHL_OK;
    if (w->rank != 0) {
        *len = (size_t)n;
        if (!(*buf = malloc(*len + 1)))
            return shl_fail(e, SHL_ENOMEM, "plan", "no memory for %lld bytes", n);
        (*buf)[*len] = '\0';
    }
#ifdef SHOAL_MPI
    bcast_quietly(*buf, (int)n, MPI_BYTE);
#endif
    return SHL_OK;
}

shl_code mcm_gather(const mcm_world *w, const void *mine, size_t item, void *all, int total, shl_err *e)
{
    if (item == 0 || item > INT_MAX)
        return shl_fail(e, SHL_ERANGE, "item", "%zu bytes cannot travel as one item", item);
    int first, count;
    mcm_share(w, total, &first, &count);
    char *at = w->rank == 0 ? (char *)all + (size_t)first * item : NULL;
    if (!w->active) {
        if (count && at != mine)
            memmove(at, mine, (size_t)count * item);
        return SHL_OK;
    }
    shl_code rc = SHL_OK;
#ifdef SHOAL_MPI
    /* one element per item, so the counts are run counts and stay far below INT_MAX */
    MPI_Datatype t;
    MPI_Type_contiguous((int)item, MPI_BYTE, &t);
    MPI_Type_commit(&t);
    int *counts = NULL, *displs = NULL;
    if (w->rank == 0) {
        counts = malloc((size_t)w->size * sizeof *counts);
        displs = malloc((size_t)w->size * sizeof *displs);
        if (!counts || !displs)
            rc = shl_fail(e, SHL_ENOMEM, "gather", "no memory for %d ranks", w->size);
        else
            for (int r = 0; r < w->size; r++) {
                mcm_world o = {r, w->size, 1, 1};
                mcm_share(&o, total, &displs[r], &counts[r]);
            }
    }
    if (rc == SHL_OK) {
        MPI_Request req;
        MPI_Igatherv(at && at == mine ? MPI_IN_PLACE : mine, count, t, all, counts, displs, t, 0, MPI_COMM_WORLD,
                     &req);
        wait_quietly(&req);
    }
    MPI_Type_free(&t);
    free(counts);
    free(displs);
#endif
    return rc;
}
