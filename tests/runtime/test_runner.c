/* SPDX-License-Identifier: MIT
 * test_runner.c — a group run on its own thread: paced never faster than asked, paused
 * (the simulated clock stands still), resumed, commanded and stopped from this thread;
 * unpaced it runs to the end. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../../runtime/runner.h"
#include "../test_util.h"

typedef struct box {
    msn_mission *m;
    pln_plan *p;
    veh_model *vm;
    ctl_autopilot_def ap;
} box;

static box box_planned(void)
{
    size_t len;
    char *text = tu_read_file("tests/data/mc-box.json", &len);
    ck_assert_ptr_nonnull(text);
    box b;
    b.m = malloc(sizeof *b.m);
    b.p = malloc(sizeof *b.p);
    msn_errors errs;
    ck_assert_int_eq(msn_parse(text, len, b.m, &errs), SHL_OK);
    free(text);
    b.vm = tu_load_model(b.m->fleet.vehicle);
    tu_load_autopilot(b.m->fleet.vehicle, b.vm, &b.ap);
    shl_err e;
    ck_assert_int_eq(pln_plan_mission(b.m, b.vm, b.p, &e), SHL_OK);
    return b;
}

static void box_free(box *b)
{
    free(b->m);
    free(b->p);
    free(b->vm);
}

static double wall(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

START_TEST(paced_paused_resumed_stopped)
{
    box b = box_planned();
    grp_def d = grp_def_default(1);
    shl_err e;
    grp_sim *g = grp_create(b.m, b.p, b.vm, &b.ap, &d, &e);
    ck_assert_ptr_nonnull(g);
    ck_assert_ptr_null(run_start(g, -1, &e));
    ck_assert_str_eq(e.field, "pace");
    const double pace = 500;
    double w0 = wall();
    run_ctl *r = run_start(g, pace, &e);
    ck_assert_ptr_nonnull(r);
    sleep_s(0.3);
    double t = run_sim_time(r), w = wall() - w0;
    /* never ahead of the pace (one slice of slack) */
    ck_assert_msg(t <= pace * (w + 0.1) + 1, "%.1f s simulated in %.2f s at %g×", t, w, pace);
    ck_assert(t > 0);
    run_pause(r);
    double t1 = run_sim_time(r);
    sleep_s(0.2);
    ck_assert_int_eq(run_get_state(r), RUN_PAUSED);
    ck_assert(run_sim_time(r) == t1);
    run_resume(r);
    ck_assert_int_eq(run_command(r, GRP_CMD_HOLD, 0, &e), SHL_OK);
    sleep_s(0.2);
    ck_assert(run_sim_time(r) > t1);
    ck_assert_int_eq(run_get_state(r), RUN_RUNNING);
    run_stop(r);
    run_wait(r);
    ck_assert_int_eq(run_get_state(r), RUN_STOPPED);
    ck_assert_str_eq(run_state_name(RUN_STOPPED), "stopped");
    ck_assert_int_eq(run_command(r, GRP_CMD_RESUME, 0, &e), SHL_ESTATE);
    grp_summary s;
    grp_frame fr;
    run_snapshot(r, &fr, &s);
    ck_assert(!s.finished);
    ck_assert(s.duration_s < b.p->duration_s);
    ck_assert(fr.t_s == s.duration_s);
    run_free(r);
    box_free(&b);
}
END_TEST

START_TEST(unpaced_runs_to_the_end)
{
    box b = box_planned();
    grp_def d = grp_def_default(2);
    shl_err e;
    grp_sim *g = grp_create(b.m, b.p, b.vm, &b.ap, &d, &e);
    run_ctl *r = run_start(g, 0, &e);
    ck_assert_ptr_nonnull(r);
    run_wait(r);
    ck_assert_int_eq(run_get_state(r), RUN_FINISHED);
    grp_summary s;
    run_snapshot(r, NULL, &s);
    ck_assert(s.finished);
    ck_assert(run_wall_s(r) > 0);
    /* the same as the run on this thread */
    grp_summary s2;
    ck_assert_int_eq(grp_run(b.m, b.p, b.vm, &b.ap, &d, &s2, &e), SHL_OK);
    ck_assert(memcmp(&s, &s2, sizeof s) == 0);
    run_free(r);
    box_free(&b);
}
END_TEST

Suite *suite_runner(void)
{
    Suite *s = suite_create("runner");
    TCase *tc = tcase_create("runner");
    tcase_set_timeout(tc, 300);
    tcase_add_test(tc, paced_paused_resumed_stopped);
    tcase_add_test(tc, unpaced_runs_to_the_end);
    suite_add_tcase(s, tc);
    return s;
}
