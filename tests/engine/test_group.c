/* SPDX-License-Identifier: MIT
 * test_group.c — group execution: the example plans flown with the full model,
 * autopilot, guidance on navigation estimates, the acoustic net with the buoy and the
 * radio to the post; the side-scan sees the placed objects, the camera documents them,
 * the coverage maps what the swaths covered; faults are recovered by the leader's
 * replanning, operator commands arrive after the links' delays, and runs repeat
 * exactly for a seed. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/group.h"
#include "../../engine/navplan.h"
#include "../test_util.h"

typedef struct flown {
    msn_mission *m;
    pln_plan *p;
    veh_model *vm;
    ctl_autopilot_def ap;
    fz_system *threat;
} flown;

/* A mission file planned, with `count` vehicles (0: as the file says). */
static flown plan_file(const char *path, int count)
{
    size_t len;
    char *text = tu_read_file(path, &len);
    ck_assert_msg(text != NULL, "cannot read %s", path);
    flown f;
    memset(&f, 0, sizeof f);
    f.m = malloc(sizeof(msn_mission));
    f.p = malloc(sizeof(pln_plan));
    msn_errors errs;
    ck_assert_int_eq(msn_parse(text, len, f.m, &errs), SHL_OK);
    free(text);
    if (count)
        f.m->fleet.count = count;
    f.vm = tu_load_model(f.m->fleet.vehicle);
    tu_load_autopilot(f.m->fleet.vehicle, f.vm, &f.ap);
    shl_err e;
    ck_assert_msg(pln_plan_mission(f.m, f.vm, f.p, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    f.threat = tu_load_rules("threat");
    return f;
}

static flown plan_of(const char *name)
{
    char path[256];
    snprintf(path, sizeof path, "examples/missions/%s.json", name);
    return plan_file(path, 0);
}

static void drop(flown *f)
{
    free(f->m);
    free(f->p);
    free(f->vm);
    free(f->threat);
}

static void report(const char *name, const flown *f, const grp_summary *s)
{
    fprintf(stderr, "group %s: %s in %.0f s (plan %.0f s), coverage %.4f, objects %d found %d, false %d, "
            "min sep %.1f m, lane xte rms %.2f max %.2f m, nav error rms %.2f max %.2f m, contacts off by %.2f m rms\n", name, s->finished ? "finished" : "cut off",
            s->duration_s, f->p->duration_s, s->coverage_fraction, s->objects_placed, s->contacts_detected,
            s->false_alarms, s->min_separation_m, s->lane_xte_rms_m, s->lane_xte_max_m, s->nav_error_rms_m,
            s->nav_error_max_m, s->contact_error_rms_m);
}

/* Events of a run, kept for the checks. */
typedef struct run_log {
    int n[GRP_EV_COUNT];
    double first[GRP_EV_COUNT];
    int first_vehicle[GRP_EV_COUNT];
    uint64_t hash;
    int frames;
    int held; /* frames with a vehicle holding */
    double min_age_ok; /* smallest leader age seen by a follower */
    double cmd_t[PLN_MAX_VEHICLES]; /* the latest command event of each vehicle */
    int handed; /* documentations given to another vehicle than the finder */
} run_log;

static void on_event(void *ctx, const grp_event *ev)
{
    run_log *l = ctx;
    if (l->n[ev->kind]++ == 0) {
        l->first[ev->kind] = ev->t_s;
        l->first_vehicle[ev->kind] = ev->vehicle;
    }
    /* FNV-1a over what the event says */
    if (ev->kind == GRP_EV_COMMAND && ev->vehicle >= 0)
        l->cmd_t[ev->vehicle] = ev->t_s;
    l->handed += ev->kind == GRP_EV_REPLAN && strstr(ev->text, "seen by vehicle") != NULL;
    const unsigned char *b = (const unsigned char *)ev;
    for (size_t i = 0; i < offsetof(grp_event, text); i++)
        l->hash = (l->hash ^ b[i]) * 0x100000001b3ULL;
}

static void on_frame(void *ctx, const grp_frame *fr)
{
    run_log *l = ctx;
    l->frames++;
    for (int k = 0; k < fr->n; k++)
        l->held += fr->v[k].mode == GRP_MODE_HOLD;
}

static grp_def def_with_log(uint64_t seed, const flown *f, run_log *l)
{
    grp_def d = grp_def_default(seed);
    d.threat_rules = f->threat;
    memset(l, 0, sizeof *l);
    l->hash = 0xcbf29ce484222325ULL;
    d.on_event = on_event;
    d.on_frame = on_frame;
    d.ctx = l;
    return d;
}

START_TEST(convex_flown_and_covered)
{
    flown f = plan_of("convex");
    run_log l, l2;
    grp_def d = def_with_log(1, &f, &l);
    d.frame_hz = 0.1;
    grp_summary *s = malloc(sizeof *s), *s2 = malloc(sizeof *s2);
    shl_err e;
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("convex", &f, s);
    ck_assert(s->finished);
    ck_assert_int_eq(s->vehicles_recovered, 1);
    /* flown on the plan's clock give or take the turns the vehicle really makes and the
     * documentation patterns the contacts it really made added */
    ck_assert_msg(fabs(s->duration_s - f.p->duration_s) < 0.15 * f.p->duration_s, "%.0f s against %.0f s",
                  s->duration_s, f.p->duration_s);
    ck_assert_msg(s->coverage_fraction > 0.97, "coverage %.4f", s->coverage_fraction);
    ck_assert(s->lane_xte_rms_m < 1.0);
    ck_assert_int_eq(s->objects_placed, f.m->objects[0].expected_count);
    ck_assert_int_eq(s->lanes_done, s->lanes_total);
    /* documentation asked for: every contact gets a camera pattern through the planner */
    ck_assert(s->contacts_detected > 0);
    /* an object passed on several lanes is detected on each */
    ck_assert(l.n[GRP_EV_DETECTION] >= s->contacts_detected + s->false_alarms);
    ck_assert(l.n[GRP_EV_REPLAN] >= 1);
    ck_assert_int_eq(l.n[GRP_EV_DOCUMENTED], s->contacts_documented);
    ck_assert(s->contacts_documented >= 1);
    ck_assert_int_eq(l.n[GRP_EV_RECOVERED], 1);
    ck_assert_int_eq(l.n[GRP_EV_FINISHED], 1);
    /* the buoy's USBL fixes kept the estimate near the truth */
    ck_assert(s->fixes > 10);
    ck_assert_msg(s->nav_error_rms_m < 10, "nav error %.1f m", s->nav_error_rms_m);
    /* energy counted as the planner counts it, for the route really flown */
    ck_assert_msg(fabs(s->energy_wh[0] - f.p->vehicles[0].energy_wh) < 0.25 * f.p->vehicles[0].energy_wh,
                  "%.0f Wh against %.0f planned", s->energy_wh[0], f.p->vehicles[0].energy_wh);
    /* a telemetry frame every ten simulated seconds, and one at the end */
    ck_assert_msg(abs(l.frames - (int)(s->duration_s / 10) - 1) <= 1, "%d frames in %.0f s", l.frames, s->duration_s);
    /* the same seed, the same run: figures and every event */
    grp_def d2 = def_with_log(1, &f, &l2);
    d2.frame_hz = 0.1;
    ck_assert_int_eq(grp_run(f.m, f.p, f.vm, &f.ap, &d2, s2, &e), SHL_OK);
    ck_assert(memcmp(s, s2, sizeof *s) == 0);
    ck_assert(l.hash == l2.hash);
    /* another seed, another run */
    d2 = def_with_log(2, &f, &l2);
    ck_assert_int_eq(grp_run(f.m, f.p, f.vm, &f.ap, &d2, s2, &e), SHL_OK);
    ck_assert(l.hash != l2.hash);
    d.dt_s = 0.5;
    ck_assert_int_eq(grp_run(f.m, f.p, f.vm, &f.ap, &d, s2, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "dt_s");
    d.dt_s = 0.02;
    d.n_faults = 1;
    d.faults[0] = (grp_fault){GRP_FAULT_THRUSTER, 3, 100};
    ck_assert_int_eq(grp_run(f.m, f.p, f.vm, &f.ap, &d, s2, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "faults");
    free(s);
    free(s2);
    drop(&f);
}
END_TEST

START_TEST(two_vehicles_keep_apart)
{
    flown f = plan_of("three-areas");
    run_log l;
    grp_def d = def_with_log(2, &f, &l);
    grp_summary *s = malloc(sizeof *s);
    shl_err e;
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("three-areas", &f, s);
    ck_assert(s->finished);
    ck_assert_int_eq(s->collisions, 0);
    ck_assert_int_eq(l.n[GRP_EV_COLLISION], 0);
    ck_assert(s->coverage_fraction > 0.97);
    ck_assert_int_eq(l.n[GRP_EV_AREA_DONE], f.m->n_areas);
    /* the modem carried statuses both ways, and lost some */
    ck_assert(s->messages_sent > 1000 && s->messages_lost > 0 && s->messages_lost < s->messages_sent / 4);
    ck_assert_int_eq(s->messages_sent, s->messages_delivered + s->messages_lost);
    /* by cause; the second vehicle launches one interval after the first, and a status
     * broadcast while it is on deck is not addressed to it, so not lost (issue 22: the
     * plan never counts them) */
    ck_assert_int_eq(s->messages_lost, s->messages_lost_range + s->messages_lost_noise + s->messages_lost_collision +
                                           s->messages_lost_not_listening);
    ck_assert(s->messages_lost_noise > 0 && s->messages_unaddressed > 0);
    ck_assert_int_eq(s->messages_lost_not_listening, 0);
    free(s);
    drop(&f);
}
END_TEST

START_TEST(six_vehicles_no_collision)
{
    /* the largest example: six vehicles in two formations over 20 km² with shoals */
    flown f = plan_of("holes-20km2");
    run_log l;
    grp_def d = def_with_log(1, &f, &l);
    grp_summary *s = malloc(sizeof *s);
    shl_err e;
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("holes-20km2", &f, s);
    ck_assert(s->finished);
    ck_assert_int_eq(s->vehicles_recovered, 6);
    ck_assert_int_eq(s->collisions, 0);
    ck_assert_msg(s->min_separation_m > 3 * GRP_COLLISION_M, "min separation %.1f m", s->min_separation_m);
    ck_assert(s->coverage_fraction > 0.97);
    ck_assert_int_eq(s->floor_contacts, 0);
    free(s);
    drop(&f);
}
END_TEST

/* Issue 22: the plan's relays flown. On tests/data/comms-strip.json the re-formed
 * partition still takes vehicle 2 beyond the leader's modem range at times, with
 * vehicle 3 as its relay (test_plan.c); the run sends its statuses on through vehicle
 * 3 and the leader's picture of it stays fresh, against the same plan flown with the
 * relays struck out. */
START_TEST(relay_keeps_the_leaders_picture)
{
    flown f = plan_file("tests/data/comms-strip.json", 0);
    ck_assert(f.p->comms.n_relayed > 0);
    grp_summary *s = malloc(sizeof *s), *s0 = malloc(sizeof *s0);
    shl_err e;
    grp_def d = grp_def_default(1);
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("comms-strip", &f, s);
    for (int k = 0; k < f.p->n_vehicles; k++)
        f.p->comms.relay[k] = -1;
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s0, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    fprintf(stderr, "comms-strip: %ld statuses relayed; the leader's picture %.1f s (%.1f s without the relays), the "
                    "post's %.1f s (%.1f s; planned %.1f s)\n",
            s->relayed, s->lead_picture_age_s, s0->lead_picture_age_s, s->picture_age_s, s0->picture_age_s,
            s->picture_age_planned_s);
    ck_assert(s->finished && s->coverage_fraction > 0.99 && s->collisions == 0);
    ck_assert(s->relayed > 0 && s0->relayed == 0);
    ck_assert(s->lead_picture_age_s < 0.75 * s0->lead_picture_age_s);
    ck_assert(s->picture_age_s < 0.75 * s0->picture_age_s);
    /* and the plan's figure, which counts the relays, is what the run gets */
    ck_assert(fabs(s->picture_age_s - s->picture_age_planned_s) < 0.25 * s->picture_age_planned_s);
    free(s);
    free(s0);
    drop(&f);
}
END_TEST

/* The small Monte Carlo box with three vehicles: quick runs for the fault cases. */
static flown box(int count) { return plan_file("tests/data/mc-box.json", count); }

START_TEST(thruster_fault_recovers_lanes)
{
    flown f = box(3);
    run_log l;
    grp_def d = def_with_log(3, &f, &l);
    d.n_faults = 1;
    d.faults[0] = (grp_fault){GRP_FAULT_THRUSTER, 2, 300};
    grp_summary *s = malloc(sizeof *s);
    shl_err e;
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("box thruster:3@300", &f, s);
    fprintf(stderr, "  lanes orphaned %d recovered %d, replans %d, replan at %.0f s\n", s->lanes_orphaned,
            s->lanes_recovered, s->replans, l.first[GRP_EV_REPLAN]);
    ck_assert(s->finished);
    ck_assert_int_eq(s->vehicles_adrift, 1);
    ck_assert_int_eq(s->vehicles_recovered, 2);
    ck_assert_int_eq(l.n[GRP_EV_FAULT], 1);
    ck_assert(s->lanes_orphaned > 0);
    ck_assert_int_eq(s->lanes_recovered, s->lanes_orphaned);
    /* the leader heard of it through the vehicle's next status: within a few cycles */
    ck_assert(l.first[GRP_EV_REPLAN] > 300 && l.first[GRP_EV_REPLAN] < 300 + 4 * 4 * 4);
    ck_assert_msg(s->coverage_fraction > 0.97, "coverage %.4f", s->coverage_fraction);
    ck_assert_int_eq(s->collisions, 0);
    free(s);
    drop(&f);
}
END_TEST

START_TEST(documentation_kept_within_the_plan)
{
    /* a storm of contacts (300 false alarms per km² swept, 600 times the plan's figure):
     * the leader documents while each vehicle's planned finish stays within
     * GRP_DOC_SLACK of the plan, hands the rest to a vehicle with time, and declines
     * what none has, so the run still finishes (issue 23: coastal seed 81 ran out of
     * time with five documentations on one vehicle) */
    flown f = box(3);
    f.m->req.document_contacts = 1;
    f.m->fleet.formation = MSN_PARTITION;
    shl_err e;
    ck_assert_msg(pln_plan_mission(f.m, f.vm, f.p, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    run_log l;
    grp_def d = def_with_log(5, &f, &l);
    d.false_per_km2 = 300;
    grp_summary *s = malloc(sizeof *s);
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("box, a storm of contacts", &f, s);
    fprintf(stderr, "  %d false alarms, %d documentations (%d by another vehicle), %d declined, %.0f s against %.0f "
            "planned; documentation %.0f s flown, %.0f s planned\n", s->false_alarms, l.n[GRP_EV_REPLAN] - s->contacts_declined,
            l.handed, s->contacts_declined, s->duration_s, f.p->duration_s, s->documentation_s, s->documentation_planned_s);
    ck_assert(s->finished);
    ck_assert_int_eq(s->vehicles_recovered, 3);
    ck_assert(s->contacts_declined > 0);
    ck_assert(l.handed > 0);
    ck_assert(l.n[GRP_EV_REPLAN] > s->contacts_declined + l.handed);
    /* within the run's limit (grp_def.max_time_factor 1.5 and 600 s): the patterns fly
     * a quarter longer than the plan times them (their reversals, 2.5 m apart, are loops
     * of a 6.6 m turn radius), so the run ends past the allowance, not past that */
    ck_assert_msg(s->duration_s < d.max_time_factor * f.p->duration_s + 600, "%.0f s", s->duration_s);
    ck_assert(s->documentation_s > s->documentation_planned_s && s->documentation_s < 1.5 * s->documentation_planned_s);
    ck_assert_msg(s->coverage_fraction > 0.97, "coverage %.4f", s->coverage_fraction);
    free(s);
    drop(&f);
}
END_TEST

START_TEST(comms_lost_followers_fall_back)
{
    flown f = box(2);
    run_log l;
    grp_def d = def_with_log(4, &f, &l);
    /* the leader's modem goes silent: the follower hears nothing and flies on its own */
    d.n_faults = 1;
    d.faults[0] = (grp_fault){GRP_FAULT_COMMS, 0, 200};
    d.comms_fault_s = 400;
    grp_summary *s = malloc(sizeof *s);
    shl_err e;
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("box comms:1@200", &f, s);
    ck_assert(s->finished);
    ck_assert(l.n[GRP_EV_COMM_LOSS] >= 1);
    ck_assert(l.first[GRP_EV_COMM_LOSS] >= 200 + d.comm_timeout_s - 30);
    ck_assert(l.n[GRP_EV_COMM_RESTORE] >= 1);
    ck_assert(l.first[GRP_EV_COMM_RESTORE] > 600);
    ck_assert_msg(s->fallback_s[1] > 100 && s->fallback_s[1] < 500, "fell back %.0f s", s->fallback_s[1]);
    ck_assert(s->coverage_fraction > 0.97);
    /* no links at all: nothing sent, no fixes, the follower on its own clock throughout */
    d = def_with_log(4, &f, &l);
    d.comms_off = 1;
    ck_assert_int_eq(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e), SHL_OK);
    ck_assert(s->finished);
    ck_assert_int_eq(s->messages_sent, 0);
    ck_assert_int_eq(s->fixes, 0);
    ck_assert(s->fallback_s[1] > 0.5 * s->duration_s - d.comm_timeout_s);
    ck_assert(s->coverage_fraction > 0.95);
    free(s);
    drop(&f);
}
END_TEST

START_TEST(ground_truth_objects_placed)
{
    flown f = box(1);
    /* three objects where the mission says they are, under the first lane's swath */
    msn_object *o = &f.m->objects[0];
    const ply_polygon *a = &f.m->areas[0].poly;
    double cx = 0, cy = 0;
    for (int i = 0; i < a->ring_start[1]; i++) {
        cx += a->pts[i].x / a->ring_start[1];
        cy += a->pts[i].y / a->ring_start[1];
    }
    o->n_truth = 3;
    for (int i = 0; i < 3; i++) {
        o->truth_x[i] = cx + 20 * i;
        o->truth_y[i] = cy - 15 * i;
    }
    /* each object is found by a draw at the planned pod, so one seed's count moves with
     * anything that shifts the track by a step (the fin servo took seed 6 from 2 of 3 to
     * 1 of 3; over seeds 1–12 it found 32 of 36, 33 before): judged over eight seeds,
     * at least three quarters (expected about 0.9) */
    grp_summary *s = malloc(sizeof *s);
    shl_err e;
    int detected = 0;
    for (uint64_t seed = 1; seed <= 8; seed++) {
        run_log l;
        grp_def d = def_with_log(seed, &f, &l);
        ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
        ck_assert_int_eq(s->objects_placed, 3);
        detected += s->contacts_detected;
    }
    fprintf(stderr, "group ground truth: %d of 24 placed objects detected over 8 seeds\n", detected);
    ck_assert_msg(detected >= 18, "%d of 24 detected", detected);
    free(s);
    drop(&f);
}
END_TEST

START_TEST(way_home_goes_round_keepouts)
{
    /* the operator aborts while the leader's straight line home crosses three-areas'
     * exclusion zone: the group goes home round it, as the planner's transits do */
    flown f = plan_of("three-areas");
    run_log l;
    grp_def d = def_with_log(3, &f, &l);
    shl_err e;
    grp_sim *g = grp_create(f.m, f.p, f.vm, &f.ap, &d, &e);
    ck_assert_msg(g != NULL, "%s: %s", e.field, e.msg);
    ko_set *ko = malloc(sizeof *ko);
    ck_assert_int_eq(ko_build(f.m, f.p->clearance_m, f.vm->def.length_m, ko, &e), SHL_OK);
    ply_pt home = {f.m->launch_x, f.m->launch_y};
    grp_frame fr;
    int blocked = 0;
    while (!blocked && grp_time(g) < f.p->duration_s) {
        ck_assert_int_eq(grp_advance(g, grp_time(g) + 120, &e), 1);
        grp_frame_now(g, &fr);
        blocked = fr.v[0].mode == GRP_MODE_SURVEY && !ko_segment_clear(ko, (ply_pt){fr.v[0].x, fr.v[0].y}, home, 0);
    }
    ck_assert_msg(blocked, "the straight way home never crossed the zone");
    double t_abort = grp_time(g);
    grp_summary s;
    grp_summarize(g, &s);
    int before = s.keepout_entries;
    ck_assert_int_eq(grp_command(g, GRP_CMD_ABORT, 0, &e), SHL_OK);
    int r;
    while ((r = grp_advance(g, grp_time(g) + 600, &e)) == 1)
        ;
    ck_assert_int_eq(r, 0);
    grp_summarize(g, &s);
    fprintf(stderr, "group three-areas aborted at %.0f s across the zone: home at %.0f s, %d keep-out entries (%d before)\n",
            t_abort, s.duration_s, s.keepout_entries, before);
    ck_assert(s.finished);
    ck_assert_int_eq(s.vehicles_recovered, f.m->fleet.count);
    ck_assert_int_eq(s.keepout_entries, before);
    free(ko);
    grp_destroy(g);
    drop(&f);
}
END_TEST

START_TEST(operator_commands_arrive_late)
{
    flown f = box(2);
    run_log l;
    grp_def d = def_with_log(5, &f, &l);
    d.frame_hz = 1;
    shl_err e;
    grp_sim *g = grp_create(f.m, f.p, f.vm, &f.ap, &d, &e);
    ck_assert_msg(g != NULL, "%s: %s", e.field, e.msg);
    ck_assert_int_eq(grp_advance(g, 300, &e), 1);
    ck_assert_int_eq(grp_command(g, GRP_CMD_HOLD, 0, &e), SHL_OK);
    ck_assert_int_eq(grp_command(g, GRP_CMD_RETURN, 7, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "vehicle");
    ck_assert_int_eq(grp_advance(g, 500, &e), 1);
    /* radio to the buoy, then the buoy's slot on the acoustic net: never at once */
    ck_assert_int_eq(l.n[GRP_EV_COMMAND], 1);
    ck_assert(l.first[GRP_EV_COMMAND] > 300.3);
    ck_assert(l.held > 0);
    grp_frame fr;
    grp_frame_now(g, &fr);
    ck_assert_int_eq(fr.v[0].mode, GRP_MODE_HOLD);
    ck_assert_int_eq(fr.v[1].mode, GRP_MODE_HOLD);
    /* the post sees the vehicles as the buoy relayed them, with their age */
    ck_assert(fr.v[1].post_age_s > 0 && fr.v[1].post_age_s < 60);
    ck_assert(hypot(fr.v[1].post_x - fr.v[1].x, fr.v[1].post_y - fr.v[1].y) < 100);
    ck_assert_int_eq(grp_command(g, GRP_CMD_ABORT, 0, &e), SHL_OK);
    int r;
    while ((r = grp_advance(g, grp_time(g) + 600, &e)) == 1)
        ;
    ck_assert_int_eq(r, 0);
    grp_summary s;
    grp_summarize(g, &s);
    ck_assert(s.finished);
    ck_assert_int_eq(s.vehicles_recovered, 2);
    /* called home early: the sweep is unfinished */
    ck_assert(s.lanes_done < s.lanes_total);
    ck_assert(s.duration_s < f.p->duration_s);
    grp_destroy(g);
    drop(&f);
}
END_TEST

/* A vehicle whose shaft cannot give the rpm its speed loop asks (here the model's shaft
 * limit cut to 1,000 rpm under an autopilot that asks about 1,500 for 1.5 m/s) is
 * reported once, as a state change after the 10 s hold, not every step; with the
 * shaft able to follow, none. */
START_TEST(unreachable_rpm_is_one_event)
{
    for (int cut = 0; cut < 2; cut++) {
        flown f = box(2);
        if (cut)
            f.vm->def.prop.max_rpm = 1000;
        run_log l;
        grp_def d = def_with_log(5, &f, &l);
        shl_err e;
        grp_sim *g = grp_create(f.m, f.p, f.vm, &f.ap, &d, &e);
        ck_assert_msg(g != NULL, "%s: %s", e.field, e.msg);
        ck_assert_int_eq(grp_advance(g, 600, &e), 1);
        ck_assert_int_eq(l.n[GRP_EV_THRUST_SHORT], cut ? 2 : 0); /* one per vehicle */
        grp_destroy(g);
        drop(&f);
    }
}
END_TEST

/* ---- the vehicle panel: gains, tele-operation, waypoints ------------------------------ */

/* Two runs of the same seed side by side, to tell a command's effect from chance. */
typedef struct pair {
    flown f;
    run_log l[2];
    grp_sim *g[2];
} pair;

static void pair_start(pair *p, int count, uint64_t seed, double t)
{
    p->f = box(count);
    shl_err e;
    for (int i = 0; i < 2; i++) {
        grp_def d = def_with_log(seed, &p->f, &p->l[i]);
        p->g[i] = grp_create(p->f.m, p->f.p, p->f.vm, &p->f.ap, &d, &e);
        ck_assert_msg(p->g[i] != NULL, "%s: %s", e.field, e.msg);
        ck_assert_int_eq(grp_advance(p->g[i], t, &e), 1);
    }
}

static void pair_end(pair *p)
{
    grp_destroy(p->g[0]);
    grp_destroy(p->g[1]);
    drop(&p->f);
}

/* A command of that kind for one vehicle, its payload empty. */
static grp_command_arg command_for(grp_command_kind kind, int vehicle)
{
    grp_command_arg c;
    memset(&c, 0, sizeof c);
    c.kind = kind;
    c.vehicle = vehicle;
    return c;
}

/* Advances g until vehicle k has acted on a command sent now (its command event);
 * returns the delay. */
static double until_acted(grp_sim *g, run_log *l, int k, double limit_s)
{
    double t0 = grp_time(g);
    shl_err e;
    l->cmd_t[k] = 0;
    while (l->cmd_t[k] < t0 && grp_time(g) < t0 + limit_s)
        ck_assert_int_eq(grp_advance(g, grp_time(g) + 0.5, &e), 1);
    ck_assert_msg(l->cmd_t[k] >= t0, "vehicle %d did not act within %.0f s", k + 1, limit_s);
    return l->cmd_t[k] - t0;
}

START_TEST(gains_change_behaviour_after_the_link)
{
    pair p;
    pair_start(&p, 2, 5, 400);
    /* the same message to both runs, so both links draw alike: one with the file's
     * gains, one with no heading control at all */
    grp_command_arg c = command_for(GRP_CMD_GAINS, 1);
    c.gains = grp_gains_unchanged();
    c.gains.heading[0] = p.f.ap.heading.kp;
    c.gains.heading[1] = p.f.ap.heading.ki;
    c.gains.heading[2] = p.f.ap.heading.kd;
    shl_err e;
    ck_assert_int_eq(grp_command_args(p.g[0], &c, &e), SHL_OK);
    c.gains.heading[0] = c.gains.heading[1] = c.gains.heading[2] = 0;
    ck_assert_int_eq(grp_command_args(p.g[1], &c, &e), SHL_OK);
    ctl_autopilot_def ap;
    ck_assert_int_eq(grp_vehicle_gains(p.g[1], 1, &ap, &e), SHL_OK);
    ck_assert(ap.heading.kp == p.f.ap.heading.kp); /* not there yet */
    /* in step, and alike to the metre until it acted */
    grp_frame fa, fb;
    double t0 = grp_time(p.g[1]);
    while (p.l[1].cmd_t[1] < t0) {
        grp_frame_now(p.g[0], &fa);
        grp_frame_now(p.g[1], &fb);
        ck_assert(fa.v[1].x == fb.v[1].x && fa.v[1].y == fb.v[1].y);
        ck_assert(grp_time(p.g[1]) < t0 + 120);
        for (int i = 0; i < 2; i++)
            ck_assert_int_eq(grp_advance(p.g[i], grp_time(p.g[i]) + 0.1, &e), 1);
    }
    double delay = p.l[1].cmd_t[1] - t0;
    fprintf(stderr, "panel: gains reached vehicle 2 after %.1f s\n", delay);
    ck_assert(delay > 0.5);
    ck_assert_int_eq(grp_vehicle_gains(p.g[1], 1, &ap, &e), SHL_OK);
    ck_assert(ap.heading.kp == 0 && ap.heading.kd == 0 && ap.pitch.kp == p.f.ap.pitch.kp);
    ck_assert_int_eq(grp_vehicle_gains(p.g[1], 0, &ap, &e), SHL_OK);
    ck_assert(ap.heading.kp == p.f.ap.heading.kp); /* the other vehicle keeps its own */
    double apart = 0;
    int swath = 0, sp = 0;
    for (int i = 0; i < 300; i++) {
        ck_assert_int_eq(grp_advance(p.g[0], grp_time(p.g[0]) + 1, &e), 1);
        ck_assert_int_eq(grp_advance(p.g[1], grp_time(p.g[1]) + 1, &e), 1);
        grp_frame_now(p.g[0], &fa);
        grp_frame_now(p.g[1], &fb);
        apart = fmax(apart, hypot(fa.v[1].x - fb.v[1].x, fa.v[1].y - fb.v[1].y));
        swath += fa.v[1].swath_m == p.f.m->req.range_m;
        sp += isfinite(fa.v[1].heading_sp) && fabs(fa.v[1].depth_sp - fa.v[1].z) < 5 && fa.v[1].speed_sp > 1;
    }
    fprintf(stderr, "panel: without heading gains vehicle 2 strayed %.0f m from its track\n", apart);
    ck_assert_msg(apart > 30, "%.1f m", apart);
    ck_assert(swath > 100 && sp > 250); /* on its lanes, painting, under the autopilot */
    pair_end(&p);
}
END_TEST

START_TEST(teleop_turns_circles_then_auto)
{
    pair p;
    pair_start(&p, 2, 7, 400);
    grp_command_arg c = command_for(GRP_CMD_TELEOP, 1);
    grp_sim *g = p.g[0];
    run_log *l = &p.l[0];
    c.rudder_rad = p.f.vm->def.drive[VEH_RUDDER].max_rad;
    c.rpm = 1500;
    shl_err e;
    ck_assert_int_eq(grp_command_args(g, &c, &e), SHL_OK);
    double delay = until_acted(g, l, 1, 120);
    fprintf(stderr, "panel: teleop reached vehicle 2 after %.1f s\n", delay);
    grp_frame fr;
    grp_frame_now(g, &fr);
    ck_assert_int_eq(fr.v[1].mode, GRP_MODE_TELEOP);
    ck_assert_str_eq(grp_mode_name(fr.v[1].mode), "teleop");
    ck_assert(isnan(fr.v[1].heading_sp) && isnan(fr.v[1].depth_sp) && isnan(fr.v[1].speed_sp));
    /* rudder hard over: round and round, in a circle of a few lengths */
    double turned = 0, last = fr.v[1].yaw, x0 = INFINITY, x1 = -INFINITY;
    int teleop = 0, avoid = 0, avoid_far = 0;
    double nearest = INFINITY;
    for (int i = 0; i < 240; i++) {
        ck_assert_int_eq(grp_advance(g, grp_time(g) + 0.5, &e), 1);
        grp_frame_now(g, &fr);
        double d = fr.v[1].yaw - last;
        turned += atan2(sin(d), cos(d));
        last = fr.v[1].yaw;
        teleop += fr.v[1].mode == GRP_MODE_TELEOP;
        avoid += fr.v[1].mode == GRP_MODE_AVOID;
        avoid_far += fr.v[1].mode == GRP_MODE_AVOID && fr.v[1].neighbour_m[0] > 40 && fr.v[1].altitude_m > 3;
        nearest = fmin(nearest, fr.v[1].neighbour_m[0]);
        x0 = fmin(x0, fr.v[1].x);
        x1 = fmax(x1, fr.v[1].x);
    }
    fprintf(stderr, "panel: teleop turned %.0f° in 120 s, circle %.0f m across; %d of 240 frames teleop, %d avoiding "
            "the leader, %.1f m at nearest\n", turned * 180 / M_PI, x1 - x0, teleop, avoid, nearest);
    ck_assert_msg(turned > 2 * 2 * M_PI, "turned %.0f°", turned * 180 / M_PI);
    ck_assert(x1 - x0 < 80);
    /* the circle lies across the leader's lane, so the threat identifier takes the vehicle
     * while the leader passes (the emergency, then back to the operator): nothing else
     * does, never with the leader beyond the obstacle sonar's 40 m or the floor far, and
     * the operator has it most of the time */
    ck_assert_int_eq(teleop + avoid, 240);
    ck_assert_int_eq(avoid_far, 0);
    ck_assert_msg(teleop > 120, "%d frames teleop", teleop);
    ck_assert_msg(nearest > 2 * GRP_COLLISION_M, "%.2f m", nearest);
    c.kind = GRP_CMD_AUTO;
    ck_assert_int_eq(grp_command_args(g, &c, &e), SHL_OK);
    until_acted(g, l, 1, 120);
    grp_frame_now(g, &fr);
    ck_assert_int_eq(fr.v[1].mode, GRP_MODE_SURVEY);
    ck_assert(isfinite(fr.v[1].heading_sp));
    /* nose hard down: the floor emergency takes the vehicle from the operator and
     * gives it back, and it never touches the floor */
    c.kind = GRP_CMD_TELEOP;
    c.rudder_rad = 0;
    c.stern_rad = p.f.vm->def.drive[VEH_STERN].max_rad;
    ck_assert_int_eq(grp_command_args(g, &c, &e), SHL_OK);
    until_acted(g, l, 1, 120);
    int avoided = 0, back = 0;
    double lowest = INFINITY;
    for (int i = 0; i < 300; i++) {
        ck_assert_int_eq(grp_advance(g, grp_time(g) + 0.5, &e), 1);
        grp_frame_now(g, &fr);
        avoided += fr.v[1].mode == GRP_MODE_AVOID;
        back += avoided && fr.v[1].mode == GRP_MODE_TELEOP;
        lowest = fmin(lowest, fr.v[1].altitude_m);
    }
    grp_summary s;
    grp_summarize(g, &s);
    fprintf(stderr, "panel: nose-down teleop: %d frames avoiding, %d back to the operator, %d floor contacts, lowest %.2f m\n",
            avoided, back, s.floor_contacts, lowest);
    ck_assert(avoided > 0 && back > 0);
    ck_assert_int_eq(s.floor_contacts, 0);
    /* with the fins' servo lag and rate (the reversal the emergency's lead allows for)
     * the hull keeps clear by a margin, not a whisker (0.67 m at the 0.5 s frames; it
     * was 0.16 m with instant fins before the lead, and a contact with the servo) */
    ck_assert_msg(lowest - p.f.vm->radius_m > 0.3, "lowest altitude %.2f m", lowest);
    pair_end(&p);
}
END_TEST

START_TEST(waypoints_flown_then_home)
{
    pair p;
    pair_start(&p, 2, 9, 400);
    grp_sim *g = p.g[0];
    run_log *l = &p.l[0];
    grp_frame fr;
    grp_frame_now(g, &fr);
    grp_command_arg c = command_for(GRP_CMD_WAYPOINTS, 1);
    c.n_waypoints = 12; /* three packets */
    for (int i = 0; i < c.n_waypoints; i++)
        c.waypoints[i] = (grp_waypoint){fr.v[1].x + 150 + 20 * i, fr.v[1].y - 100 + 15 * i, 6};
    shl_err e;
    ck_assert_int_eq(grp_command_args(g, &c, &e), SHL_OK);
    double delay = until_acted(g, l, 1, 200);
    fprintf(stderr, "panel: %d waypoints reached vehicle 2 after %.1f s\n", c.n_waypoints, delay);
    ck_assert(l->n[GRP_EV_REPLAN] >= 1); /* its lanes went to the leader */
    double near[GRP_CMD_MAX_WAYPOINTS];
    for (int i = 0; i < c.n_waypoints; i++)
        near[i] = INFINITY;
    int r, returned = 0;
    while ((r = grp_advance(g, grp_time(g) + 1, &e)) == 1) {
        grp_frame_now(g, &fr);
        for (int i = 0; i < c.n_waypoints; i++)
            near[i] = fmin(near[i], hypot(fr.v[1].x - c.waypoints[i].x_m, fr.v[1].y - c.waypoints[i].y_m));
        returned |= fr.v[1].mode == GRP_MODE_RETURN;
    }
    ck_assert_int_eq(r, 0);
    for (int i = 0; i < c.n_waypoints; i++)
        ck_assert_msg(near[i] < 10, "waypoint %d passed %.1f m off", i, near[i]);
    ck_assert(returned);
    grp_summary s;
    grp_summarize(g, &s);
    fprintf(stderr, "panel: waypoints then home: %s, lanes orphaned %d recovered %d, coverage %.3f\n",
            s.finished ? "finished" : "cut off", s.lanes_orphaned, s.lanes_recovered, s.coverage_fraction);
    ck_assert(s.finished);
    ck_assert_int_eq(s.vehicles_recovered, 2);
    ck_assert(s.lanes_orphaned > 0 && s.lanes_recovered == s.lanes_orphaned);
    ck_assert(s.coverage_fraction > 0.97);
    pair_end(&p);
}
END_TEST

/* A bad command is refused naming its field, and nothing goes out. */
static void refused(grp_sim *g, const grp_command_arg *c, const char *field)
{
    shl_err e;
    ck_assert_int_eq(grp_command_args(g, c, &e), SHL_EINVAL);
    ck_assert_msg(!strcmp(e.field, field), "field %s, want %s (%s)", e.field, field, e.msg);
}

START_TEST(bad_panel_commands_refused)
{
    flown f = box(2);
    run_log l;
    grp_def d = def_with_log(3, &f, &l);
    shl_err e;
    grp_sim *g = grp_create(f.m, f.p, f.vm, &f.ap, &d, &e);
    ck_assert_ptr_nonnull(g);
    grp_command_arg *c = calloc(1, sizeof *c);
    c->kind = (grp_command_kind)99;
    refused(g, c, "command");
    c->kind = GRP_CMD_GAINS;
    c->vehicle = 2;
    c->gains = grp_gains_unchanged();
    c->gains.pitch[0] = 1;
    refused(g, c, "vehicle");
    c->vehicle = 1;
    c->gains = grp_gains_unchanged();
    refused(g, c, "gains");
    c->gains.heading[0] = -1;
    refused(g, c, "gains.heading.kp");
    c->gains.heading[0] = INFINITY;
    refused(g, c, "gains.heading.kp");
    c->gains.heading[0] = 1;
    c->gains.depth[2] = 1e3;
    refused(g, c, "gains.depth.kd");
    c->gains.depth[2] = NAN;
    c->gains.speed[2] = 1;
    refused(g, c, "gains.speed.kd");
    c->kind = GRP_CMD_TELEOP;
    c->rudder_rad = 1.01 * f.vm->def.drive[VEH_RUDDER].max_rad;
    refused(g, c, "teleop.rudder_rad");
    c->rudder_rad = 0;
    c->stern_rad = NAN;
    refused(g, c, "teleop.stern_rad");
    c->stern_rad = 0;
    c->rpm = f.vm->def.prop.max_rpm + 1;
    refused(g, c, "teleop.rpm");
    c->kind = GRP_CMD_WAYPOINTS;
    c->n_waypoints = 0;
    refused(g, c, "waypoints");
    c->n_waypoints = GRP_CMD_MAX_WAYPOINTS + 1;
    refused(g, c, "waypoints");
    c->n_waypoints = 3;
    c->waypoints[0] = (grp_waypoint){100, 100, 5};
    c->waypoints[1] = (grp_waypoint){200, NAN, 5};
    refused(g, c, "waypoints[1].y_m");
    c->waypoints[1] = (grp_waypoint){200, 100, -1};
    refused(g, c, "waypoints[1].depth_m");
    c->waypoints[1] = (grp_waypoint){200, 100, 5};
    c->waypoints[2] = (grp_waypoint){2e6, 100, 5};
    refused(g, c, "waypoints[2].x_m");
    c->waypoints[2] = (grp_waypoint){300, 100, 29}; /* the box is 30 m deep */
    refused(g, c, "waypoints[2].depth_m");
    c->waypoints[2].depth_m = 20;
    ck_assert_int_eq(grp_command_args(g, c, &e), SHL_OK);
    /* the plain entry point takes the kinds without a payload only */
    ck_assert_int_eq(grp_command(g, GRP_CMD_TELEOP, 1, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "command");
    ck_assert_int_eq(grp_command(g, GRP_CMD_AUTO, 5, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "vehicle");
    ck_assert_int_eq(grp_command(g, GRP_CMD_AUTO, 1, &e), SHL_OK);
    ck_assert_int_eq(grp_vehicle_gains(g, 2, &f.ap, &e), SHL_EINVAL);
    ck_assert_str_eq(grp_command_name(GRP_CMD_WAYPOINTS), "waypoints");
    ck_assert_int_eq(grp_command_from_name("teleop"), GRP_CMD_TELEOP);
    /* the post's outbox holds so many commands until they have gone out */
    int sent = 2;
    while (grp_command(g, GRP_CMD_HOLD, 0, &e) == SHL_OK)
        sent++;
    ck_assert_int_eq(e.code, SHL_ERANGE);
    ck_assert(sent >= 4);
    free(c);
    grp_destroy(g);
    drop(&f);
}
END_TEST

/* Issue 22: the leader's windows to the post by surfacing for radio. Without the buoy
 * (fleet.buoy false) there are no USBL fixes and no relay: the plan has the leader
 * surface every report interval within the radio's reach of the post, and the run flies
 * it. The post hears the group only then — each vehicle as the leader last heard it —
 * and its commands wait for the leader at the surface: an abort sent while the leader
 * is down arrives at its next surfacing, not before. */
START_TEST(no_buoy_reports_at_the_surface)
{
    flown f = plan_of("convex");
    f.m->fleet.buoy = 0;
    shl_err e;
    ck_assert_msg(pln_plan_mission(f.m, f.vm, f.p, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    const pln_plan *p = f.p;
    int radio = 0;
    double last = -INFINITY;
    for (int i = 0; i < p->nav.n_surfacings; i++) {
        const pln_surfacing *u = &p->nav.surfacing[i];
        if (u->vehicle != 0)
            continue;
        ck_assert(u->t_s - last >= f.m->fleet.report_interval_s - NPL_STEP_S || u->reason == PLN_SURFACE_FIX);
        radio += u->reason == PLN_SURFACE_RADIO;
        last = u->t_s;
    }
    ck_assert(radio >= 5 && p->nav.usbl_share == 0);
    ck_assert(p->comms.n_windows >= radio && p->comms.window_share < 0.1);
    /* the picture is about half an interval old on average, more than a minute at best */
    ck_assert(p->comms.picture_age_s > 0.4 * f.m->fleet.report_interval_s &&
              p->comms.picture_age_s < 1.5 * f.m->fleet.report_interval_s);
    run_log l;
    grp_def d = def_with_log(1, &f, &l);
    grp_summary *s = malloc(sizeof *s);
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("convex without the buoy", &f, s);
    fprintf(stderr, "group convex without the buoy: %d radio surfacings planned of %d, %d flown; the post's picture "
            "%.0f s old (planned %.0f s), %ld messages; nav error rms %.2f m (predicted %.2f m)\n",
            radio, p->nav.n_surfacings, s->gnss_surfacings, s->picture_age_s, s->picture_age_planned_s,
            s->messages_sent, s->nav_error_rms_m, p->nav.predicted_rms_m);
    ck_assert(s->finished);
    ck_assert_int_eq(s->fixes, 0);
    ck_assert(s->gnss_surfacings >= radio);
    ck_assert_msg(fabs(s->picture_age_s - s->picture_age_planned_s) < 0.25 * s->picture_age_planned_s,
                  "picture %.0f s against %.0f s planned", s->picture_age_s, s->picture_age_planned_s);
    /* an abort while the leader is down: held by the post until it is up */
    d = def_with_log(1, &f, &l);
    grp_sim *g = grp_create(f.m, f.p, f.vm, &f.ap, &d, &e);
    ck_assert_msg(g != NULL, "%s: %s", e.field, e.msg);
    double up = -1;
    for (double t = 60; t < p->duration_s && up < 0; t += 30) {
        ck_assert_int_eq(grp_advance(g, t, &e), 1);
        grp_frame fr;
        grp_frame_now(g, &fr);
        if (l.n[GRP_EV_GNSS_FIX] > 0 && fr.v[0].z > 5)
            up = t; /* down again after its first surfacing */
    }
    ck_assert(up > 0);
    ck_assert_int_eq(grp_command(g, GRP_CMD_ABORT, 0, &e), SHL_OK);
    double leader_z = INFINITY;
    while (l.n[GRP_EV_COMMAND] == 0 && grp_time(g) < 2 * p->duration_s) {
        ck_assert_int_eq(grp_advance(g, grp_time(g) + 5, &e), 1);
        grp_frame fr;
        grp_frame_now(g, &fr);
        leader_z = fr.v[0].z;
    }
    int r;
    while ((r = grp_advance(g, grp_time(g) + 600, &e)) == 1)
        ;
    ck_assert_int_eq(r, 0);
    fprintf(stderr, "group convex without the buoy: abort sent at %.0f s, taken at %.0f s at the leader's next surfacing\n",
            up, l.first[GRP_EV_COMMAND]);
    ck_assert_int_eq(l.n[GRP_EV_COMMAND], 1);
    ck_assert(l.first[GRP_EV_COMMAND] > up + 600);
    ck_assert_msg(leader_z < 2, "the leader at %.1f m when it took the abort", leader_z);
    grp_summarize(g, s);
    ck_assert(s->finished && s->vehicles_recovered == 1);
    grp_destroy(g);
    free(s);
    drop(&f);
}
END_TEST

/* Issue 22: the plan's GNSS surfacings flown. The box without the buoy's USBL fixes (in
 * the plan's prediction and in the run) and a 10 m budget: the estimate drifts by dead
 * reckoning alone, so the plan schedules surfacings, and the run flies each — one
 * gnss_fix event per surfacing — and keeps its navigation error under the budget
 * while the lanes stay covered (the route backs up and passes the point again at
 * depth). */
START_TEST(gnss_surfacings_flown_as_scheduled)
{
    flown f = box(1);
    f.m->req.max_position_error_m = 7;
    shl_err e;
    ck_assert_msg(pln_plan_mission(f.m, f.vm, f.p, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    nav_def nd = nav_def_default();
    com_def ac = com_def_acoustic(), ra = com_def_radio();
    npl_predict(f.m, f.p, &nd, &ac, &ra, 0);
    const pln_nav *n = &f.p->nav;
    ck_assert(n->within_budget);
    ck_assert_msg(n->n_surfacings >= 2, "%d surfacings", n->n_surfacings);
    run_log l;
    grp_def d = def_with_log(3, &f, &l);
    d.acoustic_fix_s = 0;
    grp_summary *s = malloc(sizeof *s);
    ck_assert_msg(grp_run(f.m, f.p, f.vm, &f.ap, &d, s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    report("box without USBL", &f, s);
    fprintf(stderr, "group box without USBL: %d surfacings planned (%.0f s), %d in the route, %d flown (%.0f s at "
            "them), nav error rms %.2f max %.2f m against the budget %.1f m (predicted rms %.2f, max 2σ %.2f)\n",
            n->n_surfacings, n->surfacing_s, s->gnss_surfacings_planned, s->gnss_surfacings, s->gnss_surfacing_s,
            s->nav_error_rms_m, s->nav_error_max_m, n->budget_m, n->predicted_rms_m, n->predicted_max_m);
    ck_assert(s->finished);
    ck_assert_int_eq(s->fixes, 0);
    /* every scheduled surfacing in the route (two falling on one waypoint are one) and
     * each flown once, one event each */
    ck_assert(s->gnss_surfacings_planned >= n->n_surfacings - 1 && s->gnss_surfacings_planned <= n->n_surfacings);
    ck_assert_int_eq(s->gnss_surfacings, s->gnss_surfacings_planned);
    ck_assert_int_eq(l.n[GRP_EV_GNSS_FIX], s->gnss_surfacings);
    ck_assert(l.n[GRP_EV_SURFACE] >= s->gnss_surfacings);
    /* the budget holds on the truth */
    ck_assert_msg(s->nav_error_max_m <= n->budget_m, "nav error max %.1f m against %.1f m", s->nav_error_max_m,
                  n->budget_m);
    /* surfacing mid-lane, the route backs up and comes through again at depth: no
     * stretch of lane unseen */
    ck_assert_msg(s->coverage_fraction > 0.99, "coverage %.4f", s->coverage_fraction);
    ck_assert_int_eq(s->lanes_done, s->lanes_total);
    /* the schedule's cost is what the run took beyond the plan (the cost is not in the
     * plan's duration) */
    ck_assert_msg(fabs(s->duration_s - f.p->duration_s - n->surfacing_s) < 0.15 * (f.p->duration_s + n->surfacing_s),
                  "%.0f s against %.0f + %.0f s", s->duration_s, f.p->duration_s, n->surfacing_s);
    free(s);
    drop(&f);
}
END_TEST

Suite *suite_group(void)
{
    Suite *s = suite_create("group");
    TCase *tc = tcase_create("group execution");
    tcase_set_timeout(tc, 900);
    tcase_add_test(tc, convex_flown_and_covered);
    tcase_add_test(tc, unreachable_rpm_is_one_event);
    tcase_add_test(tc, two_vehicles_keep_apart);
    tcase_add_test(tc, six_vehicles_no_collision);
    tcase_add_test(tc, relay_keeps_the_leaders_picture);
    tcase_add_test(tc, no_buoy_reports_at_the_surface);
    tcase_add_test(tc, thruster_fault_recovers_lanes);
    tcase_add_test(tc, comms_lost_followers_fall_back);
    tcase_add_test(tc, operator_commands_arrive_late);
    tcase_add_test(tc, ground_truth_objects_placed);
    suite_add_tcase(s, tc);
    TCase *docs = tcase_create("plan changes");
    tcase_set_timeout(docs, 600);
    tcase_add_test(docs, documentation_kept_within_the_plan);
    tcase_add_test(docs, way_home_goes_round_keepouts);
    suite_add_tcase(s, docs);
    TCase *fixes = tcase_create("navigation fixes");
    tcase_set_timeout(fixes, 300);
    tcase_add_test(fixes, gnss_surfacings_flown_as_scheduled);
    suite_add_tcase(s, fixes);
    TCase *panel = tcase_create("vehicle panel");
    tcase_set_timeout(panel, 300);
    tcase_add_test(panel, gains_change_behaviour_after_the_link);
    tcase_add_test(panel, teleop_turns_circles_then_auto);
    tcase_add_test(panel, waypoints_flown_then_home);
    tcase_add_test(panel, bad_panel_commands_refused);
    suite_add_tcase(s, panel);
    return s;
}
