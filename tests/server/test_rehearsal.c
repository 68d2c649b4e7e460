/* SPDX-License-Identifier: MIT
 * test_rehearsal.c — rehearsals as server jobs (issue 25) against a real shoald and the
 * real `shoal montecarlo` ($SHOAL_BIN): a batch through the API has the same per-seed
 * results, bit for bit, and the same summary as the CLI for the same seeds; the same
 * under mpirun with a one-host hostfile; an import of the CLI's --json-runs file; a
 * stop and a server restart mid-job keep the seeds flown; an unreachable host fails
 * the job with mpirun's reason; bad requests, a missing hostfile and a viewer's token
 * are refused with the field named. The mission is
 * tests/data/mc-box.json (one small box: a seed is a fraction of a second). */
#include <jansson.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../test_util.h"

#define MISSION "tests/data/mc-box.json"

/* OpenMPI on loopback only, allowed to run as root (as CI does); shoald passes its
 * environment on to mpirun. */
static void mpi_env(void)
{
    setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
    setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
    setenv("OMPI_MCA_btl", "self,tcp", 1);
    setenv("OMPI_MCA_btl_tcp_if_include", "lo", 1);
    setenv("OMPI_MCA_oob_tcp_if_include", "lo", 1);
    setenv("OMPI_MCA_rmaps_base_oversubscribe", "1", 1);
}

static json_t *rehearse(const tu_server *s, int64_t plan, const char *body, int want)
{
    char path[96];
    snprintf(path, sizeof path, "/api/plans/%lld/rehearsals", (long long)plan);
    return tu_http_json(s, "POST", path, body, want);
}

static json_t *rehearsal(const tu_server *s, int64_t id)
{
    char path[64];
    snprintf(path, sizeof path, "/api/rehearsals/%lld", (long long)id);
    return tu_http_json(s, "GET", path, NULL, 200);
}

/* Polls until the rehearsal has one of the final states; its row. */
static json_t *wait_end(const tu_server *s, int64_t id, double timeout_s)
{
    double end = tu_now_s() + timeout_s * tu_slack();
    for (;;) {
        json_t *j = rehearsal(s, id);
        const char *st = json_string_value(json_object_get(j, "state"));
        if (strcmp(st, "queued") && strcmp(st, "running"))
            return j;
        ck_assert_msg(tu_now_s() < end, "rehearsal %lld still %s after %.0f s", (long long)id, st, timeout_s);
        json_decref(j);
        usleep(100 * 1000);
    }
}

/* Polls until at least n seeds are stored. */
static void wait_done(const tu_server *s, int64_t id, int n, double timeout_s)
{
    double end = tu_now_s() + timeout_s * tu_slack();
    for (;;) {
        json_t *j = rehearsal(s, id);
        int done = (int)json_integer_value(json_object_get(j, "done"));
        json_decref(j);
        if (done >= n)
            return;
        ck_assert_msg(tu_now_s() < end, "rehearsal %lld: %d of %d seeds after %.0f s", (long long)id, done, n, timeout_s);
        usleep(100 * 1000);
    }
}

static json_t *results(const tu_server *s, int64_t id)
{
    char path[80];
    snprintf(path, sizeof path, "/api/rehearsals/%lld/runs", (long long)id);
    json_t *j = tu_http_json(s, "GET", path, NULL, 200);
    json_t *r = json_incref(json_object_get(j, "results"));
    json_decref(j);
    ck_assert(json_is_array(r));
    return r;
}

/* `shoal montecarlo MISSION --runs n --seed first --json-runs FILE`: the summary
 * printed, and the per-seed file parsed in *runs_file. */
static json_t *cli_batch(const tu_server *s, int n, int first, const char *faults, json_t **runs_file)
{
    char path[128], args[512];
    snprintf(path, sizeof path, "%s/cli-runs.json", s->dir);
    snprintf(args, sizeof args, "montecarlo %s --runs %d --seed %d --threads 2 --json-runs %s%s%s", MISSION, n, first,
             path, faults ? " --faults " : "", faults ? faults : "");
    char *out = NULL, *err = NULL;
    int rc = tu_run_shoal(args, &out, &err);
    ck_assert_msg(rc == 0, "shoal %s exited %d: %s", args, rc, err);
    json_t *sum = json_loads(out, 0, NULL);
    ck_assert_msg(sum != NULL, "not JSON: %s", out);
    free(out);
    free(err);
    *runs_file = json_load_file(path, 0, NULL);
    ck_assert_msg(*runs_file != NULL, "%s is not JSON", path);
    return sum;
}

/* The summary as text without what depends on how the batch was flown. */
static char *figures(json_t *sum)
{
    json_t *c = json_deep_copy(sum);
    static const char *const setup[] = {"ranks", "threads", "wall_s", "real_time_factor"};
    for (size_t i = 0; i < sizeof setup / sizeof setup[0]; i++)
        ck_assert_msg(json_object_del(c, setup[i]) == 0, "summary lacks %s", setup[i]);
    char *t = json_dumps(c, JSON_SORT_KEYS | JSON_INDENT(1));
    json_decref(c);
    return t;
}

static void expect_same(json_t *server_sum, json_t *server_runs, json_t *cli_sum, json_t *cli_file, const char *what)
{
    json_t *cli_runs = json_object_get(cli_file, "runs");
    ck_assert_int_eq(json_array_size(server_runs), json_array_size(cli_runs));
    for (size_t i = 0; i < json_array_size(cli_runs); i++) {
        /* every figure of every seed, to the bit: jansson writes 17 digits both ways */
        char *a = json_dumps(json_array_get(server_runs, i), JSON_SORT_KEYS);
        char *b = json_dumps(json_array_get(cli_runs, i), JSON_SORT_KEYS);
        ck_assert_msg(!strcmp(a, b), "%s: seed %zu differs:\n server %s\n cli    %s", what, i, a, b);
        free(a);
        free(b);
    }
    char *x = figures(server_sum), *y = figures(cli_sum);
    ck_assert_msg(!strcmp(x, y), "%s: the summaries differ:\n--- server\n%s\n--- cli\n%s", what, x, y);
    free(x);
    free(y);
}

START_TEST(a_rehearsal_is_shoal_montecarlo_for_the_same_seeds)
{
    tu_server s;
    tu_start(&s, 1, "--demo '' --rehearsal-threads 2");
    int64_t plan = tu_mission_and_plan(&s, MISSION, NULL);
    json_t *c = rehearse(&s, plan, "{\"runs\":16,\"first_seed\":3}", 201);
    int64_t id = json_integer_value(json_object_get(c, "id"));
    ck_assert_str_eq(json_string_value(json_object_get(c, "state")), "queued");
    ck_assert_str_eq(json_string_value(json_object_get(c, "where")), "threads");
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(json_object_get(c, "ws"), "subscribe"), "rehearsal")), id);
    json_decref(c);
    json_t *end = wait_end(&s, id, 300);
    ck_assert_str_eq(json_string_value(json_object_get(end, "state")), "finished");
    ck_assert_int_eq(json_integer_value(json_object_get(end, "done")), 16);
    json_t *runs = results(&s, id);
    json_t *file;
    json_t *cli = cli_batch(&s, 16, 3, NULL, &file);
    expect_same(json_object_get(end, "summary"), runs, cli, file, "threads");
    fprintf(stderr, "rehearsal: 16 seeds on shoald's threads = shoal montecarlo (pod %.4f of %.4f planned)\n",
            json_real_value(json_object_get(cli, "pod_measured")), json_real_value(json_object_get(cli, "pod_expected")));

    /* the CLI's file imported: the same rows, the same summary */
    char path[96], *text = json_dumps(file, JSON_COMPACT);
    snprintf(path, sizeof path, "/api/plans/%lld/rehearsals/import", (long long)plan);
    json_t *imp = tu_http_json(&s, "POST", path, text, 201);
    free(text);
    int64_t iid = json_integer_value(json_object_get(imp, "id"));
    ck_assert_str_eq(json_string_value(json_object_get(imp, "where")), "import");
    ck_assert_str_eq(json_string_value(json_object_get(imp, "state")), "finished");
    json_t *iruns = results(&s, iid);
    expect_same(json_object_get(imp, "summary"), iruns, cli, file, "import");
    /* an import whose seeds skip one is refused whole, naming the seed */
    json_t *bad = json_deep_copy(file);
    json_object_set_new(json_array_get(json_object_get(bad, "runs"), 5), "seed", json_integer(99));
    text = json_dumps(bad, JSON_COMPACT);
    json_t *err = tu_http_json(&s, "POST", path, text, 422);
    ck_assert_str_eq(json_string_value(json_object_get(json_object_get(err, "error"), "field")), "runs[5].seed");
    free(text);
    json_decref(err);
    json_decref(bad);
    /* the plan lists both */
    snprintf(path, sizeof path, "/api/plans/%lld/rehearsals", (long long)plan);
    json_t *list = tu_http_json(&s, "GET", path, NULL, 200);
    ck_assert_int_eq(json_integer_value(json_object_get(list, "total")), 2);
    json_decref(list);
    json_decref(iruns);
    json_decref(imp);
    json_decref(cli);
    json_decref(file);
    json_decref(runs);
    json_decref(end);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

START_TEST(a_rehearsal_under_mpirun_with_a_one_host_hostfile)
{
    mpi_env();
    tu_server s;
    tu_server_init(&s);
    char hostfile[128], extra[256];
    snprintf(hostfile, sizeof hostfile, "%s/hosts", s.dir);
    tu_write_file(hostfile, "localhost slots=2\n");
    snprintf(extra, sizeof extra, "--demo '' --mpi-hostfile %s --mpi-ranks 2", hostfile);
    tu_start(&s, 0, extra);
    int64_t plan = tu_mission_and_plan(&s, MISSION, NULL);
    json_t *c = rehearse(&s, plan, "{\"runs\":6,\"first_seed\":1,\"faults\":\"comms:1@600\"}", 201);
    int64_t id = json_integer_value(json_object_get(c, "id"));
    ck_assert_str_eq(json_string_value(json_object_get(c, "where")), "mpi");
    json_decref(c);
    json_t *end = wait_end(&s, id, 300);
    ck_assert_msg(!strcmp(json_string_value(json_object_get(end, "state")), "finished"), "%s: %s",
                  json_string_value(json_object_get(end, "state")), json_string_value(json_object_get(end, "error")));
    ck_assert_int_eq(json_integer_value(json_object_get(json_object_get(end, "summary"), "ranks")), 2);
    json_t *runs = results(&s, id);
    json_t *file;
    json_t *cli = cli_batch(&s, 6, 1, "comms:1@600", &file);
    expect_same(json_object_get(end, "summary"), runs, cli, file, "mpi");
    fprintf(stderr, "rehearsal: 6 seeds under mpirun -n 2 = shoal montecarlo on one process\n");
    json_decref(cli);
    json_decref(file);
    json_decref(runs);
    json_decref(end);
    tu_stop(&s, SIGTERM);

    /* a host that cannot be reached: the job fails with mpirun's reason, the server lives on */
    tu_write_file(hostfile, "nohost.invalid slots=2\n");
    tu_start(&s, 0, extra);
    c = rehearse(&s, plan, "{\"runs\":2}", 201);
    id = json_integer_value(json_object_get(c, "id"));
    json_decref(c);
    end = wait_end(&s, id, 120);
    ck_assert_str_eq(json_string_value(json_object_get(end, "state")), "failed");
    const char *why = json_string_value(json_object_get(end, "error"));
    ck_assert_msg(why && strstr(why, "mpirun"), "error: %s", why);
    fprintf(stderr, "rehearsal: an unreachable host fails the job: %s\n", why);
    json_decref(end);
    json_decref(tu_http_json(&s, "GET", "/api/health", NULL, 200));
    tu_stop(&s, SIGTERM);

    /* a hostfile that is not there: shoald refuses to start, naming the option */
    char cmd[512], out[2048];
    const char *bin = getenv("SHOALD_BIN");
    snprintf(cmd, sizeof cmd, "%s --port %d --ws-port %d --db %s/other.db --demo '' --mpi-hostfile %s/none 2>&1",
             bin ? bin : "build/shoald", tu_free_port(), tu_free_port(), s.dir, s.dir);
    int rc = tu_capture(cmd, out, sizeof out);
    ck_assert_int_ne(rc, 0);
    ck_assert_msg(strstr(out, "mpi_hostfile") && strstr(out, "none"), "%s", out);
    tu_cleanup(&s);
}
END_TEST

START_TEST(a_stop_and_a_restart_keep_the_seeds_flown)
{
    tu_server s;
    tu_start(&s, 1, "--demo '' --rehearsal-threads 1");
    int64_t plan = tu_mission_and_plan(&s, MISSION, NULL);
    json_t *c = rehearse(&s, plan, "{\"runs\":2000}", 201);
    int64_t id = json_integer_value(json_object_get(c, "id"));
    json_decref(c);
    /* a second one waits behind it; stopped while it waits, it never flies */
    c = rehearse(&s, plan, "{\"runs\":3}", 201);
    int64_t queued = json_integer_value(json_object_get(c, "id"));
    json_decref(c);
    char path[96];
    snprintf(path, sizeof path, "/api/rehearsals/%lld/stop", (long long)queued);
    json_decref(tu_http_json(&s, "POST", path, NULL, 200));
    json_t *q = rehearsal(&s, queued);
    ck_assert_str_eq(json_string_value(json_object_get(q, "state")), "stopped");
    ck_assert_int_eq(json_integer_value(json_object_get(q, "done")), 0);
    json_decref(q);

    wait_done(&s, id, 2, 120);
    /* deleting a flying one is refused */
    snprintf(path, sizeof path, "/api/rehearsals/%lld", (long long)id);
    json_decref(tu_http_json(&s, "DELETE", path, NULL, 409));
    snprintf(path, sizeof path, "/api/rehearsals/%lld/stop", (long long)id);
    json_decref(tu_http_json(&s, "POST", path, NULL, 200));
    json_t *end = wait_end(&s, id, 120);
    ck_assert_str_eq(json_string_value(json_object_get(end, "state")), "stopped");
    int done = (int)json_integer_value(json_object_get(end, "done"));
    ck_assert_int_ge(done, 2);
    ck_assert_int_lt(done, 2000);
    ck_assert(json_is_null(json_object_get(end, "summary")));
    json_t *runs = results(&s, id);
    ck_assert_int_eq((int)json_array_size(runs), done);
    ck_assert_int_eq(json_integer_value(json_object_get(json_array_get(runs, 0), "seed")), 1);
    json_decref(runs);
    json_decref(end);
    /* a stopped one can be deleted */
    snprintf(path, sizeof path, "/api/rehearsals/%lld", (long long)id);
    json_decref(tu_http_json(&s, "DELETE", path, NULL, 200));
    json_decref(tu_http_json(&s, "GET", path, NULL, 404));

    /* the server killed mid-job: after the restart the job reads interrupted, its seeds kept */
    c = rehearse(&s, plan, "{\"runs\":2000}", 201);
    id = json_integer_value(json_object_get(c, "id"));
    json_decref(c);
    wait_done(&s, id, 2, 120);
    tu_stop(&s, SIGKILL);
    tu_start(&s, 0, "--demo '' --rehearsal-threads 1");
    end = rehearsal(&s, id);
    ck_assert_str_eq(json_string_value(json_object_get(end, "state")), "interrupted");
    done = (int)json_integer_value(json_object_get(end, "done"));
    ck_assert_int_ge(done, 2);
    runs = results(&s, id);
    ck_assert_int_eq((int)json_array_size(runs), done);
    fprintf(stderr, "rehearsal: stopped with its seeds kept; killed mid-job: interrupted with %d seeds kept\n", done);
    json_decref(runs);
    json_decref(end);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

static void expect_field(const tu_server *s, int64_t plan, const char *body, int status, const char *field)
{
    json_t *j = rehearse(s, plan, body, status);
    const char *got = json_string_value(json_object_get(json_object_get(j, "error"), "field"));
    ck_assert_msg(got && !strcmp(got, field), "%s: field %s, want %s", body, got ? got : "(none)", field);
    json_decref(j);
}

START_TEST(bad_requests_and_a_viewer_are_refused)
{
    tu_server s;
    tu_start(&s, 1, "--demo '' --rehearsal-queue 1 --rehearsal-threads 1");
    int64_t plan = tu_mission_and_plan(&s, MISSION, NULL);
    expect_field(&s, plan, "{\"runs\":0}", 422, "runs");
    expect_field(&s, plan, "{\"runs\":10001}", 422, "runs");
    expect_field(&s, plan, "{}", 422, "runs");
    expect_field(&s, plan, "{\"runs\":2,\"first_seed\":-1}", 422, "first_seed");
    expect_field(&s, plan, "{\"runs\":2,\"seeds\":3}", 422, "seeds");
    expect_field(&s, plan, "{\"runs\":2,\"faults\":\"thruster:9@10\"}", 422, "faults");
    expect_field(&s, 9999, "{\"runs\":2}", 404, "id");
    json_decref(tu_http_json(&s, "GET", "/api/rehearsals/77", NULL, 404));
    /* the queue holds one behind the flying one: a third is 429 */
    json_t *a = rehearse(&s, plan, "{\"runs\":2000}", 201), *b = rehearse(&s, plan, "{\"runs\":2000}", 201);
    wait_done(&s, json_integer_value(json_object_get(a, "id")), 1, 120);
    expect_field(&s, plan, "{\"runs\":2}", 429, "rehearsals");
    char path[96];
    snprintf(path, sizeof path, "/api/rehearsals/%lld/stop", (long long)json_integer_value(json_object_get(b, "id")));
    json_decref(tu_http_json(&s, "POST", path, NULL, 200));
    snprintf(path, sizeof path, "/api/rehearsals/%lld/stop", (long long)json_integer_value(json_object_get(a, "id")));
    json_decref(tu_http_json(&s, "POST", path, NULL, 200));
    json_decref(wait_end(&s, json_integer_value(json_object_get(a, "id")), 120));
    json_decref(tu_http_json(&s, "POST", path, NULL, 409)); /* stopped already */
    json_decref(a);
    json_decref(b);

    /* a viewer reads rehearsals and may not start one */
    char viewer[64], op[64];
    tu_make_token(&s, "operator", "ops", op);
    tu_make_token(&s, "viewer", "screen", viewer);
    char hdr[128], body[] = "{\"runs\":2}";
    snprintf(hdr, sizeof hdr, "Authorization: Bearer %s\r\n", viewer);
    snprintf(path, sizeof path, "/api/plans/%lld/rehearsals", (long long)plan);
    char *out = NULL;
    ck_assert_int_eq(tu_http(&s, "POST", path, "application/json", body, strlen(body), hdr, &out), 403);
    free(out);
    ck_assert_int_eq(tu_http(&s, "GET", path, NULL, NULL, 0, hdr, &out), 200);
    free(out);
    tu_stop(&s, SIGTERM);
    tu_cleanup(&s);
}
END_TEST

Suite *suite_rehearsal(void)
{
    Suite *s = suite_create("rehearsal");
    TCase *t = tcase_create("jobs");
    tcase_set_timeout(t, 900);
    tcase_add_test(t, a_rehearsal_is_shoal_montecarlo_for_the_same_seeds);
    tcase_add_test(t, a_rehearsal_under_mpirun_with_a_one_host_hostfile);
    tcase_add_test(t, a_stop_and_a_restart_keep_the_seeds_flown);
    tcase_add_test(t, bad_requests_and_a_viewer_are_refused);
    suite_add_tcase(s, t);
    return s;
}
