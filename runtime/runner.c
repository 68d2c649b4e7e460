/* SPDX-License-Identifier: MIT
 * runner.c — a group run on its own thread, paced against the wall clock (see
 * runner.h). The thread advances the run in slices — a simulated minute when unpaced,
 * a tenth of a wall second's worth when paced — and sleeps on a condition variable
 * between paced slices, so pause, stop and a change of pace take effect within one
 * slice. */
#include "runner.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define SLICE_WALL_S 0.01  /* paced: the work between two looks at the clock (frames go out this smoothly) */
#define SLICE_FAST_SIM_S 60 /* unpaced: simulated seconds between two looks at the flags */

struct run_ctl {
    grp_sim *g;
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;   /* flags changed */
    pthread_cond_t ended;
    pthread_cond_t turn;   /* the runner waits here while callers want the lock */
    int waiting;           /* callers queued for the lock (atomic) */
    double pace;
    run_state state;
    int stop_asked;
    shl_err err;
    double wall_s;         /* stepping time, pauses excluded */
    double pace_wall0, pace_sim0; /* where the present pacing started */
};

/* Callers take the lock through enter/leave: the runner, which otherwise keeps the
 * lock for as long as it is behind its pace (or unpaced, for the whole run), steps
 * aside between slices while anyone waits — mutexes are not fair. */
static void enter(run_ctl *r)
{
    __atomic_add_fetch(&r->waiting, 1, __ATOMIC_SEQ_CST);
    pthread_mutex_lock(&r->lock);
    __atomic_sub_fetch(&r->waiting, 1, __ATOMIC_SEQ_CST);
}

static void leave(run_ctl *r)
{
    pthread_cond_broadcast(&r->turn);
    pthread_mutex_unlock(&r->lock);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void rebase(run_ctl *r)
{
    r->pace_wall0 = now_s();
    r->pace_sim0 = grp_time(r->g);
}

static void *loop(void *arg)
{
    run_ctl *r = arg;
    pthread_mutex_lock(&r->lock);
    rebase(r);
    for (;;) {
        while (r->state == RUN_PAUSED && !r->stop_asked)
            pthread_cond_wait(&r->wake, &r->lock);
        if (r->stop_asked) {
            r->state = RUN_STOPPED;
            break;
        }
        double t0 = now_s();
        double target = r->pace > 0 ? grp_time(r->g) + SLICE_WALL_S * r->pace : grp_time(r->g) + SLICE_FAST_SIM_S;
        int rc = grp_advance(r->g, target, &r->err);
        r->wall_s += now_s() - t0;
        if (rc <= 0) {
            r->state = rc < 0 ? RUN_FAILED : RUN_FINISHED;
            break;
        }
        while (__atomic_load_n(&r->waiting, __ATOMIC_SEQ_CST) > 0)
            pthread_cond_wait(&r->turn, &r->lock);
        if (r->pace > 0) {
            /* sleep until the wall clock catches up with the simulated time */
            double due = r->pace_wall0 + (grp_time(r->g) - r->pace_sim0) / r->pace;
            if (due > now_s()) {
                struct timespec ts;
                clock_gettime(CLOCK_REALTIME, &ts);
                double wait = due - now_s();
                double sec = floor(wait);
                ts.tv_sec += (time_t)sec;
                ts.tv_nsec += (long)((wait - sec) * 1e9);
                if (ts.tv_nsec >= 1000000000L) {
                    ts.tv_sec++;
                    ts.tv_nsec -= 1000000000L;
                }
                pthread_cond_timedwait(&r->wake, &r->lock, &ts);
            }
        }
    }
    pthread_cond_broadcast(&r->ended);
    pthread_mutex_unlock(&r->lock);
    return NULL;
}

static shl_code check_pace(double pace, shl_err *e)
{
    if (!(pace >= 0 && pace <= 1e6))
        return shl_fail(e, SHL_EINVAL, "pace", "must be in [0, 1e6] × real time (0: as fast as it goes)");
    return SHL_OK;
}

run_ctl *run_start(grp_sim *g, double pace, shl_err *e)
{
    if (check_pace(pace, e))
        return NULL;
    run_ctl *r = calloc(1, sizeof *r);
    if (!r) {
        shl_fail(e, SHL_ENOMEM, "run", "out of memory");
        return NULL;
    }
    r->g = g;
    r->pace = pace;
    r->state = RUN_RUNNING;
    shl_err_clear(&r->err);
    pthread_mutex_init(&r->lock, NULL);
    pthread_cond_init(&r->wake, NULL);
    pthread_cond_init(&r->ended, NULL);
    pthread_cond_init(&r->turn, NULL);
    if (pthread_create(&r->thread, NULL, loop, r) != 0) {
        pthread_cond_destroy(&r->ended);
        pthread_cond_destroy(&r->wake);
        pthread_cond_destroy(&r->turn);
        pthread_mutex_destroy(&r->lock);
        free(r);
        shl_fail(e, SHL_ENOMEM, "run", "cannot start the run's thread");
        return NULL;
    }
    return r;
}

static int ended(run_state s) { return s == RUN_STOPPED || s == RUN_FINISHED || s == RUN_FAILED; }

void run_pause(run_ctl *r)
{
    enter(r);
    if (r->state == RUN_RUNNING)
        r->state = RUN_PAUSED;
    leave(r);
}

void run_resume(run_ctl *r)
{
    enter(r);
    if (r->state == RUN_PAUSED) {
        r->state = RUN_RUNNING;
        rebase(r); /* the pause is not made up for by running fast */
        pthread_cond_broadcast(&r->wake);
    }
    leave(r);
}

void run_stop(run_ctl *r)
{
    enter(r);
    r->stop_asked = 1;
    pthread_cond_broadcast(&r->wake);
    leave(r);
}

shl_code run_set_pace(run_ctl *r, double pace, shl_err *e)
{
    if (check_pace(pace, e))
        return SHL_EINVAL;
    enter(r);
    r->pace = pace;
    rebase(r);
    pthread_cond_broadcast(&r->wake);
    leave(r);
    return SHL_OK;
}

shl_code run_command(run_ctl *r, grp_command_kind kind, int vehicle, shl_err *e)
{
    enter(r);
    shl_code rc = ended(r->state) ? shl_fail(e, SHL_ESTATE, "run", "the run has ended")
                                  : grp_command(r->g, kind, vehicle, e);
    leave(r);
    return rc;
}

shl_code run_command_args(run_ctl *r, const grp_command_arg *a, shl_err *e)
{
    enter(r);
    shl_code rc = ended(r->state) ? shl_fail(e, SHL_ESTATE, "run", "the run has ended") : grp_command_args(r->g, a, e);
    leave(r);
    return rc;
}

shl_code run_fault(run_ctl *r, grp_fault_kind kind, int vehicle, shl_err *e)
{
    enter(r);
    shl_code rc = ended(r->state) ? shl_fail(e, SHL_ESTATE, "run", "the run has ended")
                                  : grp_inject_fault(r->g, kind, vehicle, e);
    leave(r);
    return rc;
}

shl_code run_gains(run_ctl *r, int k, ctl_autopilot_def *out, shl_err *e)
{
    enter(r);
    shl_code rc = grp_vehicle_gains(r->g, k, out, e);
    leave(r);
    return rc;
}

run_state run_get_state(run_ctl *r)
{
    enter(r);
    run_state s = r->state;
    leave(r);
    return s;
}

const char *run_state_name(run_state s)
{
    static const char *const names[] = {"running", "paused", "stopped", "finished", "failed"};
    return s >= RUN_RUNNING && s <= RUN_FAILED ? names[s] : "?";
}

double run_sim_time(run_ctl *r)
{
    enter(r);
    double t = grp_time(r->g);
    leave(r);
    return t;
}

void run_snapshot(run_ctl *r, grp_frame *frame, grp_summary *summary)
{
    enter(r);
    if (frame)
        grp_frame_now(r->g, frame);
    if (summary)
        grp_summarize(r->g, summary);
    leave(r);
}

void run_wait(run_ctl *r)
{
    enter(r);
    while (!ended(r->state))
        pthread_cond_wait(&r->ended, &r->lock);
    leave(r);
}

void run_error(run_ctl *r, shl_err *e)
{
    enter(r);
    *e = r->err;
    leave(r);
}

double run_wall_s(run_ctl *r)
{
    enter(r);
    double w = r->wall_s;
    leave(r);
    return w;
}

void run_free(run_ctl *r)
{
    if (!r)
        return;
    run_stop(r);
    pthread_join(r->thread, NULL);
    pthread_cond_destroy(&r->ended);
    pthread_cond_destroy(&r->wake);
    pthread_cond_destroy(&r->turn);
    pthread_mutex_destroy(&r->lock);
    grp_destroy(r->g);
    free(r);
}
