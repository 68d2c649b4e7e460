/* SPDX-License-Identifier: MIT
 * test_cli.c — the real `shoal` binary ($SHOAL_BIN): exit codes, CSV, summary JSON and
 * bit-identical output for a seed; group runs with events, telemetry and faults, the
 * Monte Carlo pod against the plan's, the Monte Carlo summary under mpirun against the
 * one-process one, and the gap set planned as a repair; `shoal identify` on logs `shoal
 * sim` wrote and on hand-made ones, good and bad. */
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../qgc_check.h"
#include "../test_util.h"

static void expect_usage_error(const char *args, const char *part)
{
    char *out = NULL, *err = NULL;
    int rc = tu_run_shoal(args, &out, &err);
    ck_assert_msg(rc == 2, "`shoal %s` exited %d, want 2", args, rc);
    ck_assert_msg(err && strstr(err, part), "`shoal %s` stderr \"%s\" lacks \"%s\"", args, err, part);
    /* one line */
    char *nl = strchr(err, '\n');
    ck_assert(nl && nl[1] == '\0');
    free(out);
    free(err);
}

START_TEST(bad_invocations_exit_2)
{
    expect_usage_error("sim --vehicle nosuch --rpm 1000", "unknown vehicle");
    expect_usage_error("sim --vehicle ../etc/passwd --rpm 1000", "unknown vehicle");
    expect_usage_error("sim --vehicle 'a b' --rpm 1000", "not a vehicle name");
    expect_usage_error("sim --vehicle scanner --rpm 1000 --throttle 0.5", "conflict");
    expect_usage_error("sim --vehicle scanner", "--rpm");
    expect_usage_error("sim --rpm 100", "--vehicle");
    expect_usage_error("sim --vehicle scanner --rpm fast", "--rpm");
    expect_usage_error("sim --vehicle scanner --rpm 1000 --dt 0", "--dt");
    expect_usage_error("sim --vehicle scanner --rpm 1000 --current 0.5", "--current");
    expect_usage_error("sim --vehicle scanner --rpm 1000 --zigzag 10/10 --rudder-deg 5", "conflict");
    expect_usage_error("sim --vehicle scanner --rpm 1000 --execute-at 50 --duration 40", "execute");
    expect_usage_error("sim --vehicle scanner --rpm 1000 --bogus", "unknown option");
    expect_usage_error("sim --vehicle scanner --throttle 2", "--throttle");
    expect_usage_error("frobnicate", "unknown command");
    expect_usage_error("sim --vehicle scanner --rpm 1000 --current-profile 10:0.5:90,5:0.2:0", "increase");
    expect_usage_error("sim --vehicle scanner --rpm 1000 --current-profile 10:0.5", "DEPTH:SPEED:TOWARD_DEG");
}
END_TEST

START_TEST(summary_json_has_the_figures)
{
    char *out = NULL;
    int rc = tu_run_shoal("sim --vehicle remus100-pvs --rpm 1525 --rudder-deg 10 --summary", &out, NULL);
    ck_assert_int_eq(rc, 0);
    json_error_t je;
    json_t *j = json_loads(out, 0, &je);
    ck_assert_msg(j != NULL, "not JSON: %s", out);
    const char *keys[] = {"approach_speed_mps", "steady_speed_mps", "steady_yaw_rate_dps",
                          "steady_roll_deg", "turning_diameter_m", "advance_m", "transfer_m",
                          "tactical_diameter_m", "speed_loss_ratio", "first_overshoot_deg",
                          "second_overshoot_deg"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        ck_assert_msg(json_object_get(j, keys[i]) != NULL, "missing %s", keys[i]);
    ck_assert(json_real_value(json_object_get(j, "turning_diameter_m")) > 10);
    ck_assert(json_is_null(json_object_get(j, "first_overshoot_deg")));
    json_decref(j);
    free(out);
}
END_TEST

static char *csv_of(const char *extra)
{
    char path[] = "/tmp/shoal_csvXXXXXX";
    int fd = mkstemp(path);
    ck_assert(fd >= 0);
    close(fd);
    char args[512];
    snprintf(args, sizeof args,
             "sim --vehicle scanner --rpm 1200 --zigzag 10/10 --execute-at 20 --duration 80 "
             "--waves 1.5,7 --current 0.3,60 --depth 3 %s --csv %s",
             extra, path);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    char *text = tu_read_file(path, NULL);
    unlink(path);
    ck_assert_ptr_nonnull(text);
    return text;
}

START_TEST(same_seed_bit_identical_csv)
{
    char *a = csv_of("--seed 11"), *b = csv_of("--seed 11"), *c = csv_of("--seed 12");
    ck_assert(strcmp(a, b) == 0);
    ck_assert(strcmp(a, c) != 0);
    const char *hdr = "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,rpm,delta_r,delta_s\n";
    ck_assert(strncmp(a, hdr, strlen(hdr)) == 0);
    /* 80 s at 0.02 s: 4001 rows and the header */
    int lines = 0;
    for (const char *p = a; *p; p++)
        lines += *p == '\n';
    ck_assert_int_eq(lines, 4002);
    free(a);
    free(b);
    free(c);
}
END_TEST

START_TEST(layered_current_and_wind_sea_run)
{
    char *out = NULL;
    int rc = tu_run_shoal("sim --vehicle scanner --rpm 1000 --duration 60 --execute-at 30 --depth 5 "
                          "--current-profile 0:0.6:90,40:0.1:0 --wind 12,50 --summary", &out, NULL);
    ck_assert_int_eq(rc, 0);
    ck_assert(strstr(out, "\"steady_speed_mps\"") != NULL);
    free(out);
}
END_TEST

static json_t *summary_of(const char *args)
{
    char *out = NULL;
    int rc = tu_run_shoal(args, &out, NULL);
    ck_assert_msg(rc == 0, "`shoal %s` exited %d", args, rc);
    json_error_t je;
    json_t *j = json_loads(out, 0, &je);
    ck_assert_msg(j != NULL, "not JSON: %s", out);
    free(out);
    return j;
}

START_TEST(scenario_summaries)
{
    static const char *const step_keys[] = {"rise_time_s", "overshoot_ratio", "settling_time_s", "steady_error"};
    static const char *const pair_keys[] = {"rms_distance_error_m", "max_overshoot_ratio", "min_separation_m", "settling_time_s"};
    static const char *const form_keys[] = {"rms_offset_error_m", "min_separation_m"};
    json_t *j = summary_of("scenario heading-step --controller pd --summary");
    for (int i = 0; i < 4; i++)
        ck_assert(json_is_number(json_object_get(j, step_keys[i])));
    json_decref(j);
    j = summary_of("scenario adhesion --controller fuzzy --summary");
    for (int i = 0; i < 4; i++)
        ck_assert(json_is_number(json_object_get(j, pair_keys[i])));
    ck_assert_str_eq(json_string_value(json_object_get(j, "vehicle")), "remus100");
    json_decref(j);
    j = summary_of("scenario formation --controller pd --duration 150 --summary");
    for (int i = 0; i < 2; i++)
        ck_assert(json_is_number(json_object_get(j, form_keys[i])));
    json_decref(j);
    expect_usage_error("scenario dance", "unknown scenario");
    expect_usage_error("scenario sine --controller magic", "--controller");
    expect_usage_error("scenario formation --formation wedge", "--formation");
}
END_TEST

START_TEST(scenario_csv_has_the_mode)
{
    char path[] = "/tmp/shoal_scnXXXXXX";
    int fd = mkstemp(path);
    ck_assert(fd >= 0);
    close(fd);
    char args[256];
    snprintf(args, sizeof args, "scenario cohesion --csv %s", path);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    char *text = tu_read_file(path, NULL);
    unlink(path);
    ck_assert(strncmp(text, "t,distance_m,set_distance_m,control_deg,mode\n", 45) == 0);
    ck_assert(strstr(text, ",cohesion\n") && strstr(text, ",alignment\n"));
    free(text);
}
END_TEST

START_TEST(vehicles_listed)
{
    char *out = NULL;
    ck_assert_int_eq(tu_run_shoal("vehicles", &out, NULL), 0);
    ck_assert(strstr(out, "remus100 ") && strstr(out, "remus100-pvs") && strstr(out, "scanner"));
    free(out);
}
END_TEST

/* ---- shoal run, shoal montecarlo, gap repair -------------------------------------- */

static char tmpdir[64];

static void make_tmpdir(void)
{
    snprintf(tmpdir, sizeof tmpdir, "/tmp/shoal-run-XXXXXX");
    ck_assert_ptr_nonnull(mkdtemp(tmpdir));
}

static void remove_tmpdir(void)
{
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", tmpdir);
    ck_assert_int_eq(system(cmd), 0);
}

START_TEST(run_summary_events_csv)
{
    make_tmpdir();
    char args[512];
    snprintf(args, sizeof args,
             "run tests/data/mc-box.json --seed 7 --summary --events %s/ev.jsonl --csv %s/t.csv --rate 0.2", tmpdir,
             tmpdir);
    json_t *j = summary_of(args);
    static const char *const keys[] = {"duration_s", "coverage_fraction", "objects_placed", "contacts_detected",
                                       "contacts_documented", "false_alarms", "pod_achieved", "min_separation_m",
                                       "collisions", "energy_wh", "nav_error_rms_m", "messages_sent", "messages_lost",
                                       "real_time_factor", "pod_expected", "lanes_done", "lanes_total"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        ck_assert_msg(json_object_get(j, keys[i]) != NULL, "summary lacks %s", keys[i]);
    ck_assert(json_is_true(json_object_get(j, "finished")));
    ck_assert_int_eq(json_integer_value(json_object_get(j, "objects_placed")), 30);
    ck_assert(json_real_value(json_object_get(j, "coverage_fraction")) > 0.97);
    ck_assert_int_eq(json_array_size(json_object_get(j, "energy_wh")), 1);
    double duration = json_real_value(json_object_get(j, "duration_s"));
    /* events: one JSON object a line, the run's end last */
    size_t len;
    char path[128];
    snprintf(path, sizeof path, "%s/ev.jsonl", tmpdir);
    char *ev = tu_read_file(path, &len);
    ck_assert_ptr_nonnull(ev);
    int lines = 0, lanes = 0;
    json_t *last = NULL;
    for (char *line = strtok(ev, "\n"); line; line = strtok(NULL, "\n")) {
        json_decref(last);
        last = json_loads(line, 0, NULL);
        ck_assert_msg(last != NULL, "not JSON: %s", line);
        lanes += !strcmp(json_string_value(json_object_get(last, "kind")), "lane_done");
        lines++;
    }
    ck_assert_str_eq(json_string_value(json_object_get(last, "kind")), "finished");
    ck_assert_int_eq(lanes, json_integer_value(json_object_get(j, "lanes_done")));
    json_decref(last);
    free(ev);
    /* telemetry: a row per vehicle every 5 simulated seconds */
    snprintf(path, sizeof path, "%s/t.csv", tmpdir);
    char *csv = tu_read_file(path, &len);
    ck_assert_ptr_nonnull(csv);
    ck_assert(strncmp(csv, "t_s,vehicle,lon,lat,depth_m,est_lon", 35) == 0);
    int rows = -1;
    for (char *c = csv; *c; c++)
        rows += *c == '\n';
    /* and the last one at the end, showing how the run ended */
    ck_assert_msg(abs(rows - (int)(duration / 5) - 1) <= 1, "%d rows in %.0f s", rows, duration);
    free(csv);
    /* the same seed from the plan file gives the same run */
    char plan[160];
    snprintf(plan, sizeof plan, "plan tests/data/mc-box.json --out %s/p.json", tmpdir);
    ck_assert_int_eq(tu_run_shoal(plan, NULL, NULL), 0);
    snprintf(args, sizeof args, "run %s/p.json --seed 7 --summary", tmpdir);
    json_t *j2 = summary_of(args);
    ck_assert(json_real_value(json_object_get(j2, "duration_s")) == duration);
    ck_assert(json_integer_value(json_object_get(j2, "contacts_detected")) ==
              json_integer_value(json_object_get(j, "contacts_detected")));
    json_decref(j2);
    json_decref(j);
    remove_tmpdir();
}
END_TEST

START_TEST(run_faults_and_bad_input)
{
    /* the only vehicle loses its thruster: nobody takes its lanes over, and the run
     * says so */
    json_t *j = summary_of("run tests/data/mc-box.json --seed 3 --faults thruster:1@300 --summary");
    ck_assert_int_eq(json_integer_value(json_object_get(j, "faults")), 1);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "vehicles_adrift")), 1);
    ck_assert(json_integer_value(json_object_get(j, "lanes_orphaned")) > 0);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "lanes_recovered")), 0);
    ck_assert(json_real_value(json_object_get(j, "coverage_fraction")) < 0.9);
    json_decref(j);
    expect_usage_error("run tests/data/mc-box.json", "--seed S is required");
    expect_usage_error("run tests/data/mc-box.json --seed 1 --faults warp:1@3", "unknown fault \"warp\"");
    expect_usage_error("run tests/data/mc-box.json --seed 1 --faults thruster:2@3", "vehicle must be 1..1");
    expect_usage_error("run tests/data/mc-box.json --seed 1 --faults thruster:1", "KIND:VEHICLE@T_S");
    expect_usage_error("run tests/data/mc-box.json --seed 1 --rate 0", "--rate");
    expect_usage_error("run tests/data/nosuch.json --seed 1", "cannot read");
    expect_usage_error("montecarlo tests/data/mc-box.json", "--runs N is required");
}
END_TEST

START_TEST(montecarlo_pod_agrees_with_plan)
{
    /* 200 seeds of the small box (30 objects each): the pod the sonar delivers against
     * the planner's pod for the lanes as laid, within three standard errors */
    json_t *j = summary_of("montecarlo tests/data/mc-box.json --runs 200 --threads 2");
    double pod = json_real_value(json_object_get(j, "pod_measured"));
    double se = json_real_value(json_object_get(j, "pod_standard_error"));
    double expect = json_real_value(json_object_get(j, "pod_expected"));
    fprintf(stderr, "montecarlo box: pod %.4f ± %.4f measured over %lld objects, %.4f expected (z %.2f)\n", pod, se,
            json_integer_value(json_object_get(j, "objects_placed")), expect,
            json_real_value(json_object_get(j, "pod_z")));
    ck_assert_int_eq(json_integer_value(json_object_get(j, "runs")), 200);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "finished")), 200);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "collisions")), 0);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "objects_placed")), 6000);
    ck_assert(se > 0 && se < 0.01);
    ck_assert_msg(fabs(pod - expect) < 3 * se, "pod %.4f against %.4f (se %.4f)", pod, expect, se);
    json_t *cov = json_object_get(j, "coverage_fraction");
    ck_assert(json_real_value(json_object_get(cov, "p5")) > 0.97);
    json_decref(j);
}
END_TEST

/* Issue 22: the picture age planned against achieved by phase — the transit out, the
 * box's survey (area 1), the return — each with the runs' mean and the plan's figure,
 * within a quarter of each other (the plan's model: the delay, half a cycle and the
 * losses; the runs' age is sampled each second), and the survey's close to the whole. */
START_TEST(montecarlo_picture_age_by_phase)
{
    json_t *j = summary_of("montecarlo tests/data/mc-box.json --runs 4 --seed 1 --threads 2");
    json_t *ph = json_object_get(j, "picture_age_by_phase_planned_vs_achieved");
    ck_assert_int_eq(json_array_size(ph), 3);
    static const char *const want[] = {"transit", "survey", "return"};
    for (size_t i = 0; i < 3; i++) {
        json_t *e = json_array_get(ph, i);
        double planned = json_real_value(json_object_get(e, "planned"));
        double achieved = json_real_value(json_object_get(e, "achieved_mean"));
        fprintf(stderr, "montecarlo box: picture age, %s: %.2f s planned, %.2f s achieved\n", want[i], planned, achieved);
        ck_assert_str_eq(json_string_value(json_object_get(e, "phase")), want[i]);
        ck_assert(planned > 0 && achieved > 0);
        ck_assert_msg(fabs(achieved / planned - 1) < 0.25, "%s: %.2f s against %.2f s", want[i], achieved, planned);
        ck_assert(json_is_boolean(json_object_get(e, "within_statistical_error")));
    }
    ck_assert_int_eq(json_integer_value(json_object_get(json_array_get(ph, 1), "area")), 1);
    ck_assert(json_is_null(json_object_get(json_array_get(ph, 0), "area")));
    double whole = json_real_value(json_object_get(json_object_get(j, "picture_age_planned_vs_achieved"), "achieved_mean"));
    double survey = json_real_value(json_object_get(json_array_get(ph, 1), "achieved_mean"));
    ck_assert(fabs(survey - whole) < 0.1 * whole);
    json_decref(j);
}
END_TEST

/* ---- rehearsals that hold up over seeds (issue 23) ---------------------------------- */

/* Events per vehicle-hour no run may exceed, per kind: every kind is a state change
 * (with hysteresis where a value hovers), so each is bounded by what happens in a
 * vehicle-hour — a lane takes minutes, a formation turn's threat levels a handful
 * of changes; the storms of issue 23 were 459 battery faults and 16 floor contacts
 * per vehicle-hour. */
static const struct {
    const char *kind;
    double per_vh;
} EVENT_BOUNDS[] = {
    {"detection", 20}, {"documented", 10}, {"comm_loss", 4}, {"comm_restore", 4}, {"threat", 60},
    {"surface", 6},    {"dive", 6},        {"lane_done", 40}, {"area_done", 4},  {"fault", 2},
    {"replan", 10},    {"collision", 0},   {"floor_contact", 0}, {"command", 10}, {"recovered", 2},
    {"finished", 1},   {"keepout", 10},    {"keepout_exit", 10},
    {"gnss_fix", 6}, /* issue 22's surfacings: holes-20km2's busiest vehicle needs one every 44 min */
};

/* `shoal montecarlo` of an example mission: every run finished, no collision, no floor
 * contact, no problem run listed, every kind of event within its bound. */
static json_t *rehearse(const char *mission, int first_seed, int runs)
{
    char args[256];
    snprintf(args, sizeof args, "montecarlo examples/missions/%s.json --seed %d --runs %d --threads 2", mission,
             first_seed, runs);
    json_t *j = summary_of(args);
    json_t *problems = json_object_get(j, "problem_runs");
    size_t i;
    json_t *pr;
    json_array_foreach(problems, i, pr)
        fprintf(stderr, "rehearsal %s: seed %lld: %s\n", mission, json_integer_value(json_object_get(pr, "seed")),
                json_string_value(json_object_get(pr, "why")));
    fprintf(stderr, "rehearsal %s seeds %d..%d: %lld finished, %lld collisions, %lld floor contacts, closest %.1f m, "
            "duration %+.1f %% and energy %+.1f %% against the plan\n", mission, first_seed, first_seed + runs - 1,
            json_integer_value(json_object_get(j, "finished")), json_integer_value(json_object_get(j, "collisions")),
            json_integer_value(json_object_get(j, "floor_contacts")),
            json_real_value(json_object_get(json_object_get(j, "min_separation_m"), "min")),
            100 * json_real_value(json_object_get(j, "duration_vs_plan")),
            100 * json_real_value(json_object_get(j, "energy_vs_plan")));
    ck_assert_int_eq(json_integer_value(json_object_get(j, "finished")), runs);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "collisions")), 0);
    ck_assert_int_eq(json_integer_value(json_object_get(j, "floor_contacts")), 0);
    if (json_is_true(json_object_get(j, "plan_feasible"))) {
        ck_assert_int_eq(json_array_size(problems), 0);
        /* the plan's time and energy are what the runs achieve */
        ck_assert_msg(fabs(json_real_value(json_object_get(j, "duration_vs_plan"))) < 0.15, "%s: duration", mission);
        ck_assert_msg(fabs(json_real_value(json_object_get(j, "energy_vs_plan"))) < 0.15, "%s: energy", mission);
    } else {
        /* a plan its planner calls infeasible (holes-20km2: 922 Wh against an 850 Wh
         * budget) is flown until the batteries call the vehicles home, and each run
         * says so in its line */
        json_array_foreach(problems, i, pr)
            ck_assert_msg(strstr(json_string_value(json_object_get(pr, "why")), "short of battery"), "%s: %s", mission,
                          json_string_value(json_object_get(pr, "why")));
    }
    json_t *epv = json_object_get(j, "events_per_vehicle_hour");
    const char *kind;
    json_t *v;
    json_object_foreach(epv, kind, v) {
        int known = 0;
        for (size_t b = 0; b < sizeof EVENT_BOUNDS / sizeof EVENT_BOUNDS[0]; b++)
            if (!strcmp(kind, EVENT_BOUNDS[b].kind)) {
                known = 1;
                double worst = json_real_value(json_object_get(v, "max_run"));
                ck_assert_msg(worst <= EVENT_BOUNDS[b].per_vh, "%s: %s events at %.1f per vehicle-hour in a run (bound %g)",
                              mission, kind, worst, EVENT_BOUNDS[b].per_vh);
            }
        ck_assert_msg(known, "%s: event kind %s has no bound in the test", mission, kind);
    }
    return j;
}

START_TEST(rehearsal_seeds_5_to_7_of_three_areas)
{
    /* issue 23's seeds: the leader scraped along the floor from t ≈ 43,470 s (a
     * documentation pattern off the area planned at the transit's depth, over the
     * shelf that slopes up to the area), burnt 922 Wh against 643 and sent 18,451
     * battery events; now every run finishes on its plan */
    json_t *j = rehearse("three-areas", 5, 3);
    json_t *cov = json_object_get(j, "coverage_fraction");
    ck_assert(json_real_value(json_object_get(cov, "min")) > 0.99);
    json_t *bel = json_object_get(j, "coverage_believed");
    ck_assert(json_real_value(json_object_get(bel, "min")) > 0.99);
    json_t *ca = json_object_get(j, "closest_approach");
    ck_assert(json_is_object(ca));
    ck_assert(json_is_string(json_array_get(json_object_get(ca, "situation"), 0)));
    json_decref(j);
}
END_TEST

START_TEST(rehearsal_seeds_that_fell_short)
{
    /* the two targets the full rehearsals missed: three-areas seeds 38 and 41, where
     * vehicles 1 and 2 met 1.57 and 1.86 m apart while both avoided (the neighbour
     * rated without the fin servo's lag: thr_def.neighbour_lead_s), and coastal seed 81,
     * out of time after vehicle 3 was given five documentations, one of a contact seen
     * off the launch (GRP_DOC_SLACK) */
    json_t *j = rehearse("three-areas", 38, 4);
    /* clear of the threat identifier's 3 m safety radius (thr_def_default) */
    ck_assert(json_real_value(json_object_get(json_object_get(j, "min_separation_m"), "min")) > 3.0);
    json_decref(j);
    json_decref(rehearse("coastal", 81, 1));
}
END_TEST

START_TEST(rehearsals_of_every_example)
{
    /* a short one here, within make test's budget (the full one, 100 seeds of each,
     * holes-20km2's 18 h of six vehicles too, is make rehearsals, the end of make bench) */
    static const struct {
        const char *mission;
        int runs;
    } ex[] = {{"convex", 4}, {"wreck", 4}, {"coastal", 2}};
    for (size_t i = 0; i < sizeof ex / sizeof ex[0]; i++)
        json_decref(rehearse(ex[i].mission, 1, ex[i].runs));
}
END_TEST

START_TEST(an_unfinished_run_says_why)
{
    /* the leader's thruster fails: the run cannot finish what the plan promised, and
     * the summary's line says which vehicle, what and when; montecarlo lists the seed */
    json_t *j = summary_of("montecarlo tests/data/mc-box.json --runs 2 --seed 3 --faults thruster:1@300");
    json_t *problems = json_object_get(j, "problem_runs");
    ck_assert_int_eq(json_array_size(problems), 2);
    const char *why = json_string_value(json_object_get(json_array_get(problems, 0), "why"));
    ck_assert_int_eq(json_integer_value(json_object_get(json_array_get(problems, 0), "seed")), 3);
    ck_assert_msg(why && strstr(why, "vehicle 1 lost its thruster at 300 s"), "why: %s", why);
    json_decref(j);
}
END_TEST

/* ---- shoal montecarlo under mpirun (OpenMPI, loopback only) ------------------------ */

/* `mpirun -n N $SHOAL_BIN ARGS`: OpenMPI kept on loopback (TCP between the ranks, no
 * other interface tried) and allowed to run as root, as CI does */
static int run_under_mpirun(int n, const char *args, char **out, char **err)
{
    const char *bin = getenv("SHOAL_BIN");
    char saved[512], launcher[1024], cmd[1024];
    snprintf(saved, sizeof saved, "%s", bin ? bin : "build/shoal");
    snprintf(launcher, sizeof launcher,
             "mpirun -n %d --oversubscribe --allow-run-as-root --mca btl self,tcp --mca btl_tcp_if_include lo "
             "--mca oob_tcp_if_include lo %s",
             n, saved);
    snprintf(cmd, sizeof cmd, "%s </dev/null", args);
    setenv("SHOAL_BIN", launcher, 1);
    int rc = tu_run_shoal(cmd, out, err);
    setenv("SHOAL_BIN", saved, 1);
    return rc;
}

/* the summary as text, without what depends on the split and the clock */
static char *summary_sans_setup(json_t *j)
{
    static const char *const setup[] = {"ranks", "threads", "wall_s", "real_time_factor"};
    for (size_t i = 0; i < sizeof setup / sizeof setup[0]; i++)
        ck_assert_msg(json_object_del(j, setup[i]) == 0, "summary lacks %s", setup[i]);
    char *t = json_dumps(j, JSON_INDENT(1) | JSON_PRESERVE_ORDER);
    ck_assert_ptr_nonnull(t);
    return t;
}

START_TEST(montecarlo_mpi_equals_one_process)
{
    static const char args[] = "montecarlo tests/data/mc-box.json --runs 5 --seed 11 --threads 2";
    json_t *one = summary_of(args);
    ck_assert_int_eq(json_integer_value(json_object_get(one, "ranks")), 1);
    char *want = summary_sans_setup(one);
    /* 5 runs over 2 ranks (3 + 2) and over 3 (2 + 2 + 1): the same seeds, the same summary */
    for (int n = 2; n <= 3; n++) {
        char *out = NULL, *err = NULL;
        int rc = run_under_mpirun(n, args, &out, &err);
        ck_assert_msg(rc == 0, "mpirun -n %d exited %d: %s", n, rc, err);
        json_t *j = json_loads(out, 0, NULL);
        ck_assert_msg(j != NULL, "mpirun -n %d: not one JSON document: %s", n, out);
        ck_assert_int_eq(json_integer_value(json_object_get(j, "ranks")), n);
        char *got = summary_sans_setup(j);
        ck_assert_str_eq(got, want);
        fprintf(stderr, "montecarlo under mpirun -n %d: the 1-process summary of 5 seeds\n", n);
        free(got);
        json_decref(j);
        free(out);
        free(err);
    }
    free(want);
    json_decref(one);
}
END_TEST

START_TEST(montecarlo_mpi_errors_end_every_rank)
{
    /* rank 0 alone reads the plan: one message, and every rank ends */
    char *out = NULL, *err = NULL;
    int rc = run_under_mpirun(2, "montecarlo tests/data/nosuch.json --runs 3", &out, &err);
    ck_assert_int_eq(rc, 2);
    ck_assert_str_eq(out, "");
    const char *hit = strstr(err, "cannot read tests/data/nosuch.json");
    ck_assert_msg(hit && !strstr(hit + 1, "cannot read"), "%s", err);
    free(out);
    free(err);
    /* rank 1 on a "host" without the vehicle files: it says so, and rank 0 does not wait */
    const char *bin = getenv("SHOAL_BIN");
    char args[1024];
    snprintf(args, sizeof args,
             "montecarlo tests/data/mc-box.json --runs 3 : -n 1 -x SHOAL_VEHICLE_DIR=/nonexistent %s montecarlo "
             "tests/data/mc-box.json --runs 3",
             bin ? bin : "build/shoal");
    out = err = NULL;
    rc = run_under_mpirun(1, args, &out, &err);
    ck_assert_int_eq(rc, 2);
    ck_assert_str_eq(out, "");
    ck_assert_msg(strstr(err, "unknown vehicle \"remus100\""), "%s", err);
    free(out);
    free(err);
}
END_TEST

START_TEST(gaps_are_a_new_area_set)
{
    make_tmpdir();
    char args[512];
    /* no buoy, no DVL bottom lock on the follower: its lanes drift and leave gaps */
    snprintf(args, sizeof args,
             "run tests/data/mc-box.json --seed 3 --comms-off --faults nav:1@100 --gaps %s/gaps.json --summary", tmpdir);
    json_t *j = summary_of(args);
    double cov = json_real_value(json_object_get(j, "coverage_fraction"));
    json_decref(j);
    char path[128];
    snprintf(path, sizeof path, "%s/gaps.json", tmpdir);
    json_t *g = json_load_file(path, 0, NULL);
    ck_assert_ptr_nonnull(g);
    size_t n = json_array_size(json_object_get(g, "features"));
    fprintf(stderr, "gaps: coverage %.4f, %zu gap areas\n", cov, n);
    if (cov < 0.99)
        ck_assert(n >= 1);
    json_decref(g);
    if (n >= 1) {
        snprintf(args, sizeof args, "plan tests/data/mc-box.json --areas %s/gaps.json", tmpdir);
        json_t *p = summary_of(args);
        json_t *areas = json_object_get(json_object_get(p, "summary"), "areas");
        ck_assert(json_array_size(areas) >= 1);
        ck_assert(strstr(json_string_value(json_object_get(json_array_get(areas, 0), "name")), "-gap-"));
        json_decref(p);
    }
    remove_tmpdir();
}
END_TEST

/* ---- exports through third-party readers: GDAL's ogrinfo/ogr2ogr, QGC's rules --------- */

/* Runs a shell command, its stdout as a malloc'd string; fails the test when it exits
 * non-zero. */
static char *sh(const char *cmd)
{
    FILE *f = popen(cmd, "r");
    ck_assert_msg(f != NULL, "cannot run %s", cmd);
    size_t cap = 1 << 16, n = 0;
    char *out = malloc(cap);
    for (size_t k; (k = fread(out + n, 1, cap - n - 1, f)) > 0;) {
        n += k;
        if (cap - n < 2)
            out = realloc(out, cap *= 2);
    }
    out[n] = '\0';
    int rc = pclose(f);
    ck_assert_msg(rc == 0, "`%s` exited %d: %.400s", cmd, rc, out);
    return out;
}

/* Σ "Feature Count: N" of an ogrinfo -so listing. */
static long feature_count(const char *listing)
{
    long sum = 0;
    for (const char *s = listing; (s = strstr(s, "Feature Count: ")); s++)
        sum += strtol(s + 15, NULL, 10);
    return sum;
}

/* The number after "KEY (Real) = " in an ogrinfo -sql answer. */
static double sql_real(const char *listing, const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, "%s (Real) = ", key);
    const char *s = strstr(listing, pat);
    ck_assert_msg(s != NULL, "no %s in %s", key, listing);
    return strtod(s + strlen(pat), NULL);
}

static int gdal_present(void)
{
    return system("command -v ogrinfo >/dev/null 2>&1 && command -v ogr2ogr >/dev/null 2>&1") == 0;
}

static json_t *load_json(const char *path)
{
    json_error_t je;
    json_t *j = json_load_file(path, 0, &je);
    ck_assert_msg(j != NULL, "%s: %s", path, je.text);
    return j;
}

/* three-areas planned with every export beside it, into tmpdir */
static json_t *plan_with_exports(void)
{
    char args[1024];
    snprintf(args, sizeof args,
             "plan examples/missions/three-areas.json --out %1$s/p.json --geojson %1$s/all.json --kml %1$s/k.kml "
             "--csv %1$s/c.csv --qgc %1$s/q",
             tmpdir);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    snprintf(args, sizeof args,
             "plan examples/missions/three-areas.json --out /dev/null --geojson-layer polygons --geojson %s/polygons.json",
             tmpdir);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    snprintf(args, sizeof args,
             "plan examples/missions/three-areas.json --out /dev/null --geojson-layer lines --geojson %s/lines.json", tmpdir);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    char path[128];
    snprintf(path, sizeof path, "%s/p.json", tmpdir);
    return load_json(path);
}

static int legs_of(json_t *plan, const char *kind)
{
    int n = 0;
    json_t *vs = json_object_get(plan, "vehicles");
    for (size_t k = 0; k < json_array_size(vs); k++) {
        json_t *legs = json_object_get(json_array_get(vs, k), "legs");
        for (size_t i = 0; i < json_array_size(legs); i++)
            n += !kind || !strcmp(json_string_value(json_object_get(json_array_get(legs, i), "kind")), kind);
    }
    return n;
}

START_TEST(qgc_plan_per_vehicle_numbered_from_1)
{
    make_tmpdir();
    json_t *plan = plan_with_exports();
    int nv = (int)json_array_size(json_object_get(plan, "vehicles"));
    char path[128], why[200];
    snprintf(path, sizeof path, "%s/q-0.plan", tmpdir);
    ck_assert_msg(access(path, F_OK) != 0, "q-0.plan written: vehicles are 1..N");
    for (int k = 1; k <= nv; k++) {
        snprintf(path, sizeof path, "%s/q-%d.plan", tmpdir, k);
        json_t *j = load_json(path);
        qgc_counts c;
        ck_assert_msg(qgc_check(j, &c, why, sizeof why) == 0, "%s: %s", path, why);
        fprintf(stderr, "cli: %s: %d items, %d depth changes, %d keep-out fences\n", path, c.items, c.depth_changes,
                c.fences_excl);
        ck_assert(c.depth_changes >= 2 && c.fences_excl == 1);
        json_decref(j);
    }
    /* generic MAVLink, the areas as inclusion fences */
    char args[512];
    snprintf(args, sizeof args, "plan examples/missions/three-areas.json --out /dev/null --qgc %s/g --qgc-generic --qgc-area-fence",
             tmpdir);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    snprintf(path, sizeof path, "%s/g-2.plan", tmpdir);
    json_t *j = load_json(path);
    qgc_counts c;
    ck_assert_msg(qgc_check(j, &c, why, sizeof why) == 0, "%s: %s", path, why);
    ck_assert_int_eq((int)json_integer_value(json_object_get(json_object_get(j, "mission"), "firmwareType")), 0);
    ck_assert_int_eq(c.fences_incl, 3);
    json_decref(j);
    /* the CSV numbers vehicles 1..N too */
    snprintf(args, sizeof args, "cut -d, -f1 %s/c.csv | sort -u | tr '\\n' ' '", tmpdir);
    char *ids = sh(args);
    ck_assert_str_eq(ids, "1 2 vehicle ");
    free(ids);
    json_decref(plan);
    remove_tmpdir();
}
END_TEST

/* ogrinfo reads the GeoJSON and KML exports with every feature; ogr2ogr writes a
 * GeoPackage (on a transverse Mercator at the mission origin, scale 1) whose areas'
 * m² and lanes' lengths match the plan summary, and Shapefiles directly from the
 * one-geometry layers or with the documented -where recipe. */
START_TEST(gdal_reads_the_exports)
{
    if (!gdal_present()) {
        fprintf(stderr, "cli: gdal_reads_the_exports skipped: no ogrinfo (deploy/install-deps.sh installs gdal-bin)\n");
        return;
    }
    make_tmpdir();
    json_t *plan = plan_with_exports();
    json_t *mission = json_object_get(plan, "mission");
    int n_areas = (int)json_array_size(json_object_get(json_object_get(mission, "areas"), "features"));
    int n_excl = (int)json_array_size(json_object_get(json_object_get(mission, "exclusions"), "features"));
    int n_legs = legs_of(plan, NULL), n_lanes = legs_of(plan, "lane");
    long want = n_areas + n_excl + n_legs;
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "ogrinfo -ro -so -al %s/all.json", tmpdir);
    char *o = sh(cmd);
    fprintf(stderr, "cli: ogrinfo GeoJSON: %ld features (want %ld), layer \"plan\": %s\n", feature_count(o), want,
            strstr(o, "Layer name: plan") ? "yes" : "no");
    ck_assert_int_eq(feature_count(o), want);
    ck_assert_ptr_nonnull(strstr(o, "Layer name: plan"));
    free(o);
    snprintf(cmd, sizeof cmd, "ogrinfo -ro -so -al %s/k.kml", tmpdir);
    o = sh(cmd);
    int layers = 0;
    for (const char *s = o; (s = strstr(s, "Layer name: ")); s++)
        layers++;
    fprintf(stderr, "cli: ogrinfo KML: %d layers, %ld features (want %ld)\n", layers, feature_count(o), want);
    ck_assert_int_eq(feature_count(o), want);
    ck_assert(strstr(o, "Layer name: areas") && strstr(o, "Layer name: exclusions") &&
              strstr(o, "Layer name: vehicle 1 lanes") && strstr(o, "Layer name: vehicle 2 turns"));
    free(o);
    /* GeoPackage: areas and legs layers, metric, against the summary */
    double lat0 = json_number_value(json_object_get(json_object_get(mission, "origin"), "lat"));
    double lon0 = json_number_value(json_object_get(json_object_get(mission, "origin"), "lon"));
    char srs[160];
    snprintf(srs, sizeof srs, "+proj=tmerc +lat_0=%.7f +lon_0=%.7f +k=1 +datum=WGS84 +units=m", lat0, lon0);
    snprintf(cmd, sizeof cmd,
             "ogr2ogr -f GPKG %1$s/o.gpkg %1$s/polygons.json -t_srs '%2$s' && "
             "ogr2ogr -f GPKG -update -append %1$s/o.gpkg %1$s/lines.json -t_srs '%2$s'",
             tmpdir, srs);
    free(sh(cmd));
    json_t *sa = json_object_get(json_object_get(plan, "summary"), "areas");
    for (size_t i = 0; i < json_array_size(sa); i++) {
        json_t *a = json_array_get(sa, i);
        snprintf(cmd, sizeof cmd,
                 "ogrinfo -ro %s/o.gpkg -dialect SQLite -sql \"SELECT ST_Area(geom) AS m2 FROM areas WHERE name = '%s'\"",
                 tmpdir, json_string_value(json_object_get(a, "name")));
        o = sh(cmd);
        double m2 = sql_real(o, "m2"), want_m2 = json_number_value(json_object_get(a, "area_m2"));
        fprintf(stderr, "cli: GeoPackage area %s: %.1f m² (summary %.1f)\n", json_string_value(json_object_get(a, "name")),
                m2, want_m2);
        ck_assert_msg(fabs(m2 - want_m2) < 1e-4 * want_m2, "%g vs %g", m2, want_m2);
        free(o);
    }
    snprintf(cmd, sizeof cmd,
             "ogrinfo -ro %s/o.gpkg -dialect SQLite -sql \"SELECT SUM(ST_Length(geom)) AS m, COUNT(*) AS n FROM legs "
             "WHERE kind = 'lane'\"",
             tmpdir);
    o = sh(cmd);
    double lanes = sql_real(o, "m");
    double want_lanes = json_number_value(json_object_get(json_object_get(plan, "summary"), "coverage_length_m"));
    fprintf(stderr, "cli: GeoPackage lanes: %.1f m (summary coverage_length_m %.1f)\n", lanes, want_lanes);
    ck_assert_msg(fabs(lanes - want_lanes) < 1e-4 * want_lanes, "%g vs %g", lanes, want_lanes);
    free(o);
    /* Shapefiles: from the one-geometry layers, and from everything with -where */
    snprintf(cmd, sizeof cmd,
             "ogr2ogr -f 'ESRI Shapefile' %1$s/areas.shp %1$s/polygons.json && "
             "ogr2ogr -f 'ESRI Shapefile' %1$s/legs.shp %1$s/lines.json && "
             "ogr2ogr -f 'ESRI Shapefile' %1$s/lanes.shp %1$s/all.json -where \"kind = 'lane'\" && "
             "ogrinfo -ro -so -al %1$s/lanes.shp",
             tmpdir);
    o = sh(cmd);
    fprintf(stderr, "cli: Shapefile of lanes (-where): %ld features (want %d)\n", feature_count(o), n_lanes);
    ck_assert_int_eq(feature_count(o), n_lanes);
    free(o);
    snprintf(cmd, sizeof cmd, "ogrinfo -ro -so -al %s/legs.shp", tmpdir);
    o = sh(cmd);
    ck_assert_int_eq(feature_count(o), n_legs);
    free(o);
    json_decref(plan);
    remove_tmpdir();
}
END_TEST

/* The largest distance, degrees, from a vertex of the mission document's area rings to
 * the nearest vertex of the same ring of the imported area (rings may start anywhere
 * and wind either way); −1 when the ring counts or sizes differ. */
static double ring_error(json_t *want, json_t *got)
{
    if (json_array_size(want) != json_array_size(got))
        return -1;
    double worst = 0;
    for (size_t r = 0; r < json_array_size(want); r++) {
        json_t *a = json_array_get(want, r), *b = json_array_get(got, r);
        if (json_array_size(a) != json_array_size(b))
            return -1;
        for (size_t i = 0; i < json_array_size(a); i++) {
            double best = INFINITY;
            for (size_t k = 0; k < json_array_size(b); k++) {
                double dx = json_number_value(json_array_get(json_array_get(a, i), 0)) -
                            json_number_value(json_array_get(json_array_get(b, k), 0));
                double dy = json_number_value(json_array_get(json_array_get(a, i), 1)) -
                            json_number_value(json_array_get(json_array_get(b, k), 1));
                best = fmin(best, fmax(fabs(dx), fabs(dy)));
            }
            worst = fmax(worst, best);
        }
    }
    return worst;
}

/* Imports FILE and checks its areas against the mission document's: the same names and
 * the same polygons to 1e-7°. Returns the largest error. */
static double import_matches_mission(const char *file, json_t *mission)
{
    char args[256], *out = NULL, *err = NULL;
    snprintf(args, sizeof args, "import-areas %s", file);
    int rc = tu_run_shoal(args, &out, &err);
    ck_assert_msg(rc == 0, "`shoal %s` exited %d: %s", args, rc, err);
    json_t *r = json_loads(out, 0, NULL);
    ck_assert_msg(r != NULL, "not JSON: %.200s", out);
    json_t *got = json_object_get(json_object_get(r, "areas"), "features");
    json_t *want = json_object_get(json_object_get(mission, "areas"), "features");
    ck_assert_int_eq(json_array_size(got), json_array_size(want));
    double worst = 0;
    for (size_t i = 0; i < json_array_size(want); i++) {
        json_t *w = json_array_get(want, i);
        const char *name = json_string_value(json_object_get(json_object_get(w, "properties"), "name"));
        json_t *g = NULL;
        for (size_t k = 0; k < json_array_size(got) && !g; k++)
            if (!strcmp(json_string_value(json_object_get(json_object_get(json_array_get(got, k), "properties"), "name")),
                        name))
                g = json_array_get(got, k);
        ck_assert_msg(g != NULL, "%s: no area %s", file, name);
        double e = ring_error(json_object_get(json_object_get(w, "geometry"), "coordinates"),
                              json_object_get(json_object_get(g, "geometry"), "coordinates"));
        ck_assert_msg(e >= 0 && e <= 1e-7 + 1e-12, "%s: area %s off by %g°", file, name, e);
        worst = fmax(worst, e);
    }
    json_decref(r);
    free(out);
    free(err);
    return worst;
}

/* Areas exported, written again by ogr2ogr (GeoJSON with its name and crs members and
 * bbox, MultiPolygons, KML, through a GeoPackage) and imported give the mission's
 * polygons to 1e-7°; the import makes a mission that plans. */
START_TEST(import_reads_what_gdal_writes)
{
    make_tmpdir();
    json_t *plan = plan_with_exports();
    json_t *mission = json_object_get(plan, "mission");
    char path[128], cmd[1024];
    snprintf(path, sizeof path, "%s/all.json", tmpdir);
    double worst = import_matches_mission(path, mission);
    fprintf(stderr, "cli: round trip, Shoal's GeoJSON export: %.3g°\n", worst);
    snprintf(path, sizeof path, "%s/k.kml", tmpdir);
    worst = import_matches_mission(path, mission);
    fprintf(stderr, "cli: round trip, Shoal's KML export: %.3g°\n", worst);
    if (gdal_present()) {
        snprintf(cmd, sizeof cmd,
                 "ogr2ogr -f GeoJSON %1$s/ogr.json %1$s/polygons.json -where \"kind = 'area'\" -a_srs EPSG:4326 "
                 "-lco WRITE_BBOX=YES -nlt MULTIPOLYGON && "
                 "ogr2ogr -f KML %1$s/ogr.kml %1$s/polygons.json -where \"kind = 'area'\" && "
                 "ogr2ogr -f GPKG %1$s/a.gpkg %1$s/polygons.json && ogr2ogr -f GeoJSON %1$s/gpkg.json %1$s/a.gpkg",
                 tmpdir);
        free(sh(cmd));
        static const char *const files[] = {"ogr.json", "ogr.kml", "gpkg.json"};
        for (int i = 0; i < 3; i++) {
            snprintf(path, sizeof path, "%s/%s", tmpdir, files[i]);
            worst = import_matches_mission(path, mission);
            fprintf(stderr, "cli: round trip, ogr2ogr's %s: %.3g°\n", files[i], worst);
        }
    }
    /* the imported areas with a hydrology make a mission that plans */
    char args[512], *out = NULL;
    snprintf(args, sizeof args, "import-areas %s/polygons.json", tmpdir);
    ck_assert_int_eq(tu_run_shoal(args, &out, NULL), 0);
    json_t *r = json_loads(out, 0, NULL);
    free(out);
    json_t *doc = json_deep_copy(mission), *fs = json_object_get(json_object_get(r, "areas"), "features");
    json_t *hyd = json_object_get(json_object_get(json_array_get(json_object_get(json_object_get(doc, "areas"), "features"), 0),
                                                  "properties"),
                                  "hydrology");
    for (size_t i = 0; i < json_array_size(fs); i++)
        json_object_set(json_object_get(json_array_get(fs, i), "properties"), "hydrology", hyd);
    json_object_set(json_object_get(doc, "areas"), "features", fs);
    snprintf(path, sizeof path, "%s/imported-mission.json", tmpdir);
    ck_assert_int_eq(json_dump_file(doc, path, 0), 0);
    snprintf(args, sizeof args, "plan %s --out /dev/null", path);
    ck_assert_int_eq(tu_run_shoal(args, NULL, NULL), 0);
    json_decref(doc);
    json_decref(r);
    json_decref(plan);
    remove_tmpdir();
}
END_TEST

/* Whatever cannot become an area is named with the reason; a file with nothing usable
 * or in another CRS exits 2. */
START_TEST(import_names_what_it_skips)
{
    make_tmpdir();
    char path[128];
    snprintf(path, sizeof path, "%s/mixed.json", tmpdir);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs("{\"type\":\"FeatureCollection\",\"name\":\"x\",\"bbox\":[0,0,1,1],"
          "\"crs\":{\"type\":\"name\",\"properties\":{\"name\":\"urn:ogc:def:crs:OGC:1.3:CRS84\"}},\"features\":["
          "{\"type\":\"Feature\",\"id\":7,\"properties\":{\"name\":\"two\",\"fid\":3,\"colour\":\"red\"},\"geometry\":"
          "{\"type\":\"MultiPolygon\",\"coordinates\":[[[[-4.2,50.3],[-4.19,50.3],[-4.19,50.31],[-4.2,50.3]]],"
          "[[[-4.1,50.3],[-4.09,50.3],[-4.09,50.31],[-4.1,50.31]]]]}},"
          "{\"type\":\"Feature\",\"properties\":{\"name\":\"buoy\"},\"geometry\":{\"type\":\"Point\",\"coordinates\":[-4,50]}},"
          "{\"type\":\"Feature\",\"properties\":{\"name\":\"bow-tie\"},\"geometry\":{\"type\":\"Polygon\",\"coordinates\":"
          "[[[-4.2,50.2],[-4.19,50.21],[-4.19,50.2],[-4.2,50.21],[-4.2,50.2]]]}},"
          "{\"type\":\"Feature\",\"properties\":null,\"geometry\":null}]}",
          f);
    fclose(f);
    char args[256], *out = NULL, *err = NULL;
    snprintf(args, sizeof args, "import-areas %s", path);
    ck_assert_int_eq(tu_run_shoal(args, &out, &err), 0);
    json_t *r = json_loads(out, 0, NULL);
    json_t *fs = json_object_get(json_object_get(r, "areas"), "features");
    ck_assert_int_eq(json_array_size(fs), 2);
    ck_assert_str_eq(json_string_value(json_object_get(json_object_get(json_array_get(fs, 0), "properties"), "name")), "two-1");
    ck_assert_str_eq(json_string_value(json_object_get(json_object_get(json_array_get(fs, 1), "properties"), "name")), "two-2");
    ck_assert_int_eq(json_array_size(json_object_get(r, "skipped")), 3);
    ck_assert_msg(strstr(err, "features[1].geometry (\"buoy\"): a Point is not an area") &&
                      strstr(err, "features[2].geometry (\"bow-tie\"): ring 0 self-intersects") &&
                      strstr(err, "features[3].geometry (\"area-4\"): no geometry"),
                  "stderr: %s", err);
    json_decref(r);
    free(out);
    free(err);
    out = err = NULL;
    /* another CRS */
    f = fopen(path, "w");
    fputs("{\"type\":\"FeatureCollection\",\"crs\":{\"type\":\"name\",\"properties\":{\"name\":\"urn:ogc:def:crs:EPSG::3857\"}},"
          "\"features\":[]}",
          f);
    fclose(f);
    ck_assert_int_eq(tu_run_shoal(args, &out, &err), 2);
    ck_assert_msg(strstr(err, "crs: crs urn:ogc:def:crs:EPSG::3857 is not WGS84"), "stderr: %s", err);
    free(out);
    free(err);
    remove_tmpdir();
}
END_TEST

/* ---- shoal identify: logs the engine wrote, through the identification ------------ */

static json_t *identify_json(const char *args)
{
    char *out = NULL, *err = NULL;
    int rc = tu_run_shoal(args, &out, &err);
    ck_assert_msg(rc == 0, "`shoal %s` exited %d: %s", args, rc, err ? err : "");
    json_error_t je;
    json_t *j = json_loads(out, 0, &je);
    ck_assert_msg(j, "`shoal %s` printed no JSON: %s", args, out);
    free(out);
    free(err);
    return j;
}

static double num_at(json_t *j, const char *key)
{
    json_t *v = json_object_get(j, key);
    ck_assert_msg(json_is_number(v), "no number %s", key);
    return json_number_value(v);
}

START_TEST(identify_yaw_and_validate_from_a_zigzag)
{
    char dir[] = "/tmp/shoal-ident-XXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    char args[512], log[128];
    snprintf(log, sizeof log, "%s/zigzag.csv", dir);
    snprintf(args, sizeof args,
             "sim --vehicle remus100 --rpm 1500 --zigzag 10/10 --execute-at 40 --duration 240 --csv %s",
             log);
    char *out = NULL, *err = NULL;
    ck_assert_int_eq(tu_run_shoal(args, &out, &err), 0);
    free(out);
    free(err);
    /* from the execute time: before it the vehicle is still gathering way */
    snprintf(args, sizeof args, "identify yaw %s --vehicle remus100 --speed 1.5 --from 40", log);
    json_t *y = identify_json(args);
    double K = num_at(y, "K"), T = num_at(y, "T"), fit = num_at(y, "fit_percent");
    json_t *d = json_object_get(y, "derived");
    printf("identify yaw (remus100 10/10 zig-zag): K %.4f 1/s, T %.2f s, fit %.1f %%, N_ur %.2f (file %.2f), "
           "N_uudr %.2f (file %.2f)\n",
           K, T, fit, num_at(d, "N_ur"), num_at(d, "vehicle_N_ur"), num_at(d, "N_uudr"), num_at(d, "vehicle_N_uudr"));
    ck_assert(K > 0 && T > 0 && fit > 80);
    json_decref(y);
    /* the vehicle that wrote the log replays it closely; another one does not */
    snprintf(args, sizeof args, "identify validate %s --vehicle remus100", log);
    json_t *v = identify_json(args);
    double own = num_at(v, "mean_error_m");
    json_decref(v);
    snprintf(args, sizeof args, "identify validate %s --vehicle remus100-pvs", log);
    v = identify_json(args);
    double other = num_at(v, "mean_error_m");
    json_decref(v);
    printf("identify validate: remus100 on its own log %.3f m mean error, remus100-pvs %.1f m\n", own, other);
    ck_assert(own < 1.0);
    ck_assert(other > 10 * own && other > 5.0);
    /* grey-box: from a remus100 with its yaw damping and rudder moment wrong by −50 %
     * and −27 %, the file's own N_ur and N_uudr are fitted back from the log */
    char off[160], fitted[160];
    snprintf(off, sizeof off, "%s/remus100-off.json", dir);
    snprintf(fitted, sizeof fitted, "%s/remus100-fitted.json", dir);
    char base_file[256];
    const char *vdir = getenv("SHOAL_VEHICLE_DIR");
    snprintf(base_file, sizeof base_file, "%s/remus100.json", vdir && *vdir ? vdir : "engine/vehicles");
    FILE *in = fopen(base_file, "r");
    ck_assert_ptr_nonnull(in);
    static char text[1 << 16];
    size_t len = fread(text, 1, sizeof text - 1, in);
    fclose(in);
    text[len] = '\0';
    FILE *fo = fopen(off, "w");
    ck_assert_ptr_nonnull(fo);
    for (const char *p = text; *p;) {
        const char *a = strstr(p, "\"N_ur\": {\"value\": -2.00"), *b = strstr(p, "\"N_uudr\": {\"value\": 6.15");
        const char *hit = a && (!b || a < b) ? a : b;
        if (!hit) {
            fputs(p, fo);
            break;
        }
        fwrite(p, 1, (size_t)(hit - p), fo);
        fputs(hit == a ? "\"N_ur\": {\"value\": -3.0" : "\"N_uudr\": {\"value\": 4.5", fo);
        p = hit + strlen(hit == a ? "\"N_ur\": {\"value\": -2.00" : "\"N_uudr\": {\"value\": 6.15");
    }
    fclose(fo);
    snprintf(args, sizeof args, "identify yaw %s --vehicle %s --greybox N_ur,N_uudr --out %s", log, off, fitted);
    json_t *gb = identify_json(args);
    json_t *vals = json_object_get(json_object_get(gb, "greybox"), "values");
    double nur = num_at(vals, "N_ur"), nud = num_at(vals, "N_uudr");
    printf("identify yaw --greybox from N_ur -3.0, N_uudr 4.5: N_ur %.3f (true -2.00), N_uudr %.3f (true 6.15), "
           "yaw-rate rms %.5f -> %.5f rad/s\n",
           nur, nud, num_at(json_object_get(gb, "greybox"), "rms_start_radps"),
           num_at(json_object_get(gb, "greybox"), "rms_radps"));
    ck_assert(fabs(nur / -2.00 - 1) < 0.06 && fabs(nud / 6.15 - 1) < 0.06);
    json_decref(gb);
    snprintf(args, sizeof args, "identify validate %s --vehicle %s", log, off);
    v = identify_json(args);
    double before = num_at(v, "mean_error_m");
    json_decref(v);
    snprintf(args, sizeof args, "identify validate %s --vehicle %s", log, fitted);
    v = identify_json(args);
    double after = num_at(v, "mean_error_m");
    json_decref(v);
    printf("identify validate: the wrong remus100 %.1f m, the fitted one %.2f m\n", before, after);
    ck_assert(after < before / 3);
    unlink(off);
    unlink(fitted);
    unlink(log);
    rmdir(dir);
}
END_TEST

START_TEST(identify_surge_and_bad_logs)
{
    char dir[] = "/tmp/shoal-ident-XXXXXX";
    ck_assert_ptr_nonnull(mkdtemp(dir));
    char path[128], args[512];
    snprintf(path, sizeof path, "%s/tow.csv", dir);
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    /* a tow test of a hull with X_u = -2.5, X_|u|u = -1.62 */
    fprintf(f, "speed_mps,pull_N\n");
    for (int i = 0; i < 12; i++) {
        double u = 0.4 + 0.12 * i;
        fprintf(f, "%.3f,%.4f\n", u, 2.5 * u + 1.62 * u * u);
    }
    fclose(f);
    snprintf(args, sizeof args, "identify surge %s --columns u=speed_mps,force=pull_N", path);
    json_t *j = identify_json(args);
    ck_assert(fabs(num_at(j, "X_u") + 2.5) < 0.01 && fabs(num_at(j, "X_u|u|") + 1.62) < 0.01);
    json_decref(j);
    /* into a copy of remus100's file: the drag it has is replaced, the linear term it
     * lacks is named, and the new file flies */
    char veh[160];
    snprintf(veh, sizeof veh, "%s/remus-towed.json", dir);
    snprintf(args, sizeof args, "identify surge %s --columns u=speed_mps,force=pull_N --vehicle remus100 --out %s", path,
             veh);
    j = identify_json(args);
    json_t *vf = json_object_get(j, "vehicle_file");
    ck_assert_str_eq(json_string_value(json_array_get(json_object_get(vf, "written"), 0)), "X_u|u|");
    ck_assert_str_eq(json_string_value(json_array_get(json_object_get(vf, "not_in_base"), 0)), "X_u");
    json_decref(j);
    snprintf(args, sizeof args, "sim --vehicle %s --rpm 1500 --execute-at 20 --duration 60 --summary", veh);
    j = identify_json(args);
    ck_assert_str_eq(json_string_value(json_object_get(j, "vehicle")), "remus100-identified");
    json_decref(j);
    snprintf(args, sizeof args, "identify geometry --vehicle remus100 --out %s", veh);
    j = identify_json(args);
    ck_assert_int_eq(json_array_size(json_object_get(json_object_get(j, "vehicle_file"), "written")), 5);
    json_decref(j);
    unlink(veh);
    snprintf(args, sizeof args, "identify yaw %s --vehicle remus100 --speed 1.5 --out %s", path, veh);
    expect_usage_error(args, "not offered");
    /* without the map the columns are missing, and the message says how to map them */
    char *out = NULL, *err = NULL;
    snprintf(args, sizeof args, "identify surge %s", path);
    ck_assert_int_eq(tu_run_shoal(args, &out, &err), 1);
    ck_assert_msg(strstr(err, "no column u") && strstr(err, "--columns u=COL"), "%s", err);
    free(out);
    free(err);
    /* time that runs backwards is refused naming the column */
    f = fopen(path, "w");
    fprintf(f, "t,delta_r,r\n");
    for (int i = 0; i < 200; i++)
        fprintf(f, "%.2f,%.3f,%.4f\n", i == 100 ? 5.0 : 0.1 * i, i > 50 ? 0.1 : 0.0, i > 50 ? 0.01 : 0.0);
    fclose(f);
    snprintf(args, sizeof args, "identify yaw %s", path);
    out = err = NULL;
    ck_assert_int_eq(tu_run_shoal(args, &out, &err), 1);
    ck_assert_msg(strstr(err, "identify yaw: t"), "%s", err);
    free(out);
    free(err);
    expect_usage_error("identify sway x.csv", "not yaw, pitch, surge, geometry or validate");
    expect_usage_error("identify yaw", "needs the log");
    unlink(path);
    rmdir(dir);
}
END_TEST

Suite *suite_cli(void)
{
    Suite *s = suite_create("cli");
    TCase *tc = tcase_create("shoal");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, bad_invocations_exit_2);
    tcase_add_test(tc, summary_json_has_the_figures);
    tcase_add_test(tc, same_seed_bit_identical_csv);
    tcase_add_test(tc, layered_current_and_wind_sea_run);
    tcase_add_test(tc, scenario_summaries);
    tcase_add_test(tc, scenario_csv_has_the_mode);
    tcase_add_test(tc, vehicles_listed);
    suite_add_tcase(s, tc);
    TCase *tr = tcase_create("shoal run");
    tcase_set_timeout(tr, 600);
    tcase_add_test(tr, run_summary_events_csv);
    tcase_add_test(tr, run_faults_and_bad_input);
    tcase_add_test(tr, montecarlo_pod_agrees_with_plan);
    tcase_add_test(tr, montecarlo_picture_age_by_phase);
    tcase_add_test(tr, gaps_are_a_new_area_set);
    suite_add_tcase(s, tr);
    TCase *th = tcase_create("rehearsals");
    tcase_set_timeout(th, 600);
    tcase_add_test(th, rehearsal_seeds_5_to_7_of_three_areas);
    tcase_add_test(th, rehearsal_seeds_that_fell_short);
    tcase_add_test(th, rehearsals_of_every_example);
    tcase_add_test(th, an_unfinished_run_says_why);
    suite_add_tcase(s, th);
    if (system("command -v mpirun >/dev/null 2>&1") == 0) {
        TCase *tm = tcase_create("montecarlo_mpi");
        tcase_set_timeout(tm, 120);
        tcase_add_test(tm, montecarlo_mpi_equals_one_process);
        tcase_add_test(tm, montecarlo_mpi_errors_end_every_rank);
        suite_add_tcase(s, tm);
    } else {
        fprintf(stderr, "cli: montecarlo_mpi skipped: no mpirun on PATH (deploy/install-deps.sh installs openmpi-bin)\n");
    }
    TCase *te = tcase_create("exports");
    tcase_set_timeout(te, 300);
    tcase_add_test(te, qgc_plan_per_vehicle_numbered_from_1);
    tcase_add_test(te, gdal_reads_the_exports);
    tcase_add_test(te, import_reads_what_gdal_writes);
    tcase_add_test(te, import_names_what_it_skips);
    suite_add_tcase(s, te);
    TCase *ti = tcase_create("shoal identify");
    tcase_set_timeout(ti, 120);
    tcase_add_test(ti, identify_yaw_and_validate_from_a_zigzag);
    tcase_add_test(ti, identify_surge_and_bad_logs);
    suite_add_tcase(s, ti);
    return s;
}
