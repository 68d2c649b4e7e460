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
    ck_assert_msg(abs(rows - (int)(duration / 5)) <= 1, "%d rows in %.0f s", rows, duration);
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
    tcase_add_test(tr, gaps_are_a_new_area_set);
    suite_add_tcase(s, tr);
    if (system("command -v mpirun >/dev/null 2>&1") == 0) {
        TCase *tm = tcase_create("montecarlo_mpi");
        tcase_set_timeout(tm, 120);
        tcase_add_test(tm, montecarlo_mpi_equals_one_process);
        tcase_add_test(tm, montecarlo_mpi_errors_end_every_rank);
        suite_add_tcase(s, tm);
    } else {
        fprintf(stderr, "cli: montecarlo_mpi skipped: no mpirun on PATH (deploy/install-deps.sh installs openmpi-bin)\n");
    }
    TCase *ti = tcase_create("shoal identify");
    tcase_set_timeout(ti, 120);
    tcase_add_test(ti, identify_yaw_and_validate_from_a_zigzag);
    tcase_add_test(ti, identify_surge_and_bad_logs);
    suite_add_tcase(s, ti);
    return s;
}
