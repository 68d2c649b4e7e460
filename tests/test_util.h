/* SPDX-License-Identifier: MIT
 * test_util.h — what the suites share: loading the shipped vehicle files, running the
 * real `shoal` binary, starting the real shoald and talking HTTP to it, and the suite
 * constructors test_main.c collects. */
#ifndef SHOAL_TESTS_UTIL_H
#define SHOAL_TESTS_UTIL_H

#include <check.h>
#include <jansson.h>
#include <stdint.h>
#include <sys/types.h>

#include "../engine/fuzzy.h"
#include "../engine/vehicle.h"
#include "../engine/vfile.h"

/** Reads a whole file into a malloc'd NUL-terminated buffer (caller frees); NULL on error. */
char *tu_read_file(const char *path, size_t *len);

/** Parses engine/vehicles/NAME.json (or $SHOAL_VEHICLE_DIR) into *def; fails the test on
 *  error. */
void tu_load_def(const char *name, veh_def *def, vfile_info *info);

/** As tu_load_def, then veh_model_init into a malloc'd model (caller frees). */
veh_model *tu_load_model(const char *name);

/** Parses engine/fuzzy/NAME.fz into a malloc'd system (caller frees); fails the test on
 *  error. */
fz_system *tu_load_rules(const char *name);

/** The autopilot section of engine/vehicles/NAME.json for model m; fails on error. */
void tu_load_autopilot(const char *name, const veh_model *m, ctl_autopilot_def *ap);

/** Runs `$SHOAL_BIN ARGS`, capturing stdout (and stderr when err is given) into malloc'd
 *  strings; returns the exit status (−1 when it could not run). */
int tu_run_shoal(const char *args, char **out, char **err);

/** Monotonic seconds. */
double tu_now_s(void);

/** A free loopback TCP port (free when asked: another process may take it after). */
int tu_free_port(void);

/** A shoald ($SHOALD_BIN, default build/shoald) started by tu_start: its process, its
 *  HTTP and websocket ports on 127.0.0.1 and the temp directory of its dir/shoal.db. */
typedef struct tu_server {
    pid_t pid;
    int port, ws_port;
    char dir[64];
} tu_server;

/** A new temp directory and two new ports for s (shoald not started). */
void tu_server_init(tu_server *s);

/** Starts shoald and waits (up to 20 s) for /api/health. fresh: tu_server_init first; else s's own again (a restart). extra: more flags (a later --db
 *  wins over dir/shoal.db). Fails the test when shoald exits or does not answer. */
void tu_start(tu_server *s, int fresh, const char *extra);

/** Sends sig and reaps shoald; after SIGTERM, fails the test unless it exited 0. */
void tu_stop(tu_server *s, int sig);

/** Removes s's temp directory. */
void tu_cleanup(tu_server *s);

/** One HTTP/1.1 request (Connection: close) to s; returns the status, 0 when the answer
 *  had no status line, −1 when it could not be sent. *out (when given) is the body,
 *  malloc'd. Never fails the test itself, so a thread may call it. */
int tu_http(const tu_server *s, const char *method, const char *path, const char *type, const char *body, size_t len,
            const char *extra_headers, char **out);

/** tu_http, and *head_out (when given) the status line and headers, malloc'd. */
int tu_http_ex(const tu_server *s, const char *method, const char *path, const char *type, const char *body,
               size_t len, const char *extra_headers, char **head_out, char **out);

/** How much longer than usual waits may take: $SHOAL_TEST_SLACK (≥ 1, default 1); under
 *  valgrind shoald is ~30× slower, and `make valgrind-server` sets it. */
double tu_slack(void);

/** A JSON request (body may be NULL) that must answer `want` with JSON: the parsed body
 *  (caller decrefs). */
json_t *tu_http_json(const tu_server *s, const char *method, const char *path, const char *body, int want);

/** Runs a shell command, its output (stdout; add 2>&1 for stderr) into out (n bytes,
 *  NUL-terminated, the rest dropped): its exit status, −1 when it could not run. */
int tu_capture(const char *cmd, char *out, size_t n);

/** Writes text to path (created or truncated); fails the test when it cannot. */
void tu_write_file(const char *path, const char *text);

/** tu_read_file that fails the test when the file cannot be read. */
char *tu_file_text(const char *path);

/** Stores the mission file at path and plans it (must be feasible): the plan id, and
 *  the mission's id in *mission when given. */
int64_t tu_mission_and_plan(const tu_server *s, const char *path, int64_t *mission);

/** POST /api/plans/{plan}/runs with params (JSON or NULL): the run id. */
int64_t tu_start_run(const tu_server *s, int64_t plan, const char *params);

/** GET /api/runs/{id} (caller decrefs). */
json_t *tu_run_state(const tu_server *s, int64_t id);

/** Polls the run until its state is `state`; fails the test after timeout_s. */
void tu_wait_state(const tu_server *s, int64_t id, const char *state, double timeout_s);

/** A token of role ("operator" or "viewer") named name in s's store, made with
 *  `shoald token create` as an administrator would, into out. */
void tu_make_token(const tu_server *s, const char *role, const char *name, char out[64]);

Suite *suite_geo(void);
Suite *suite_vehicle(void);
Suite *suite_env(void);
Suite *suite_vfile(void);
Suite *suite_sim(void);
Suite *suite_cli(void);
Suite *suite_fuzzy(void);
Suite *suite_control(void);
Suite *suite_agent(void);
Suite *suite_formation(void);
Suite *suite_guidance(void);
Suite *suite_detect(void);
Suite *suite_coverage(void);
Suite *suite_mission(void);
Suite *suite_plan(void);
Suite *suite_keepout(void);
Suite *suite_comms(void);
Suite *suite_nav(void);
Suite *suite_sensors(void);
Suite *suite_group(void);
Suite *suite_gaps(void);
Suite *suite_export(void);
Suite *suite_runner(void);
Suite *suite_relay(void);
Suite *suite_db(void);
Suite *suite_server(void);
/** The server suite's "abuse" case (tests/server/test_abuse.c). */
TCase *tcase_abuse(void);
Suite *suite_ident(void);
Suite *suite_auth(void);
Suite *suite_mavlink(void);
Suite *suite_tlog(void);
Suite *suite_crash(void);
Suite *suite_rehearsal(void);
Suite *suite_sonar(void);
Suite *suite_fuzz(void);

#endif
