/* SPDX-License-Identifier: MIT
 * batch.c — worker threads over a rehearsal's seeds (see batch.h). Each seed is flown
 * as grp_run flies it (grp_create, then grp_advance an hour at a time), with a look at
 * the stop flag between hours; lowered priority is per thread (Linux setpriority on
 * the thread id), so a rehearsal inside shoald yields the CPU to the live runs. */
#define _GNU_SOURCE
#include "batch.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

typedef struct pool {
    const bat_job *j;
    pthread_mutex_t lock;
    int next, done, failed, stopped;
    shl_err why;
} pool;

static int stop_asked(const bat_job *j) { return j->stop && __atomic_load_n(j->stop, __ATOMIC_RELAXED); }

/* Seed i to its end (1), stopped (0) or failed (−1, e set). */
static int fly(const bat_job *j, int i, grp_summary *s, shl_err *e)
{
    grp_def d = j->base;
    d.seed = j->base.seed + (uint64_t)(j->first + i);
    d.nav.seed = d.seed;
    grp_sim *g = grp_create(j->m, j->p, j->vm, j->ap, &d, e);
    if (!g)
        return -1;
    int r;
    while ((r = grp_advance(g, grp_time(g) + 3600, e)) == 1)
        if (stop_asked(j)) {
            grp_destroy(g);
            return 0;
        }
    if (r == 0)
        grp_summarize(g, s);
    grp_destroy(g);
    return r == 0 ? 1 : -1;
}

static void *worker(void *arg)
{
    pool *o = arg;
    const bat_job *j = o->j;
    if (j->nice > 0)
        (void)setpriority(PRIO_PROCESS, (id_t)syscall(SYS_gettid), j->nice);
    for (;;) {
        pthread_mutex_lock(&o->lock);
        int i = o->failed || o->stopped ? j->runs : o->next++;
        pthread_mutex_unlock(&o->lock);
        if (i >= j->runs)
            return NULL;
        if (stop_asked(j)) {
            pthread_mutex_lock(&o->lock);
            o->stopped = 1;
            pthread_mutex_unlock(&o->lock);
            return NULL;
        }
        shl_err e;
        shl_err_clear(&e);
        int r = fly(j, i, &j->out[i], &e);
        pthread_mutex_lock(&o->lock);
        if (r > 0) {
            o->done++;
            if (j->on_seed)
                j->on_seed(j->ctx, i, &j->out[i]);
        } else if (r == 0) {
            o->stopped = 1;
        } else if (!o->failed) {
            o->failed = 1;
            o->why = e;
            snprintf(o->why.msg, sizeof o->why.msg, "seed %llu: %.40s%s%.180s",
                     (unsigned long long)(j->base.seed + (uint64_t)(j->first + i)), e.field, e.field[0] ? ": " : "",
                     e.msg);
        }
        pthread_mutex_unlock(&o->lock);
    }
}

shl_code bat_run(const bat_job *j, int *done, shl_err *e)
{
    if (done)
        *done = 0;
    if (j->runs < 0 || j->threads < 1 || j->threads > 256)
        return shl_fail(e, SHL_EINVAL, j->runs < 0 ? "runs" : "threads",
                        j->runs < 0 ? "must be ≥ 0" : "must be 1..256");
    pool o = {.j = j};
    shl_err_clear(&o.why);
    pthread_mutex_init(&o.lock, NULL);
    int want = j->threads < j->runs ? j->threads : (j->runs > 0 ? j->runs : 1);
    pthread_t th[256];
    int started = 0;
    for (int i = 0; i < want && j->runs > 0; i++)
        if (pthread_create(&th[started], NULL, worker, &o) == 0)
            started++;
    if (!started && j->runs > 0)
        worker(&o); /* no thread to be had: this one flies them all */
    for (int i = 0; i < started; i++)
        pthread_join(th[i], NULL);
    pthread_mutex_destroy(&o.lock);
    if (done)
        *done = o.done;
    if (o.failed) {
        *e = o.why;
        return e->code ? e->code : SHL_EINVAL;
    }
    if (o.stopped)
        return shl_fail(e, SHL_ESTATE, "stop", "stopped after %d of %d seeds", o.done, j->runs);
    return SHL_OK;
}
