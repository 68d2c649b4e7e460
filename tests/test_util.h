/* SPDX-License-Identifier: MIT
 * test_util.h — what the suites share: loading the shipped vehicle files, running the
 * real `shoal` binary, and the suite constructors test_main.c collects. */
#ifndef SHOAL_TESTS_UTIL_H
#define SHOAL_TESTS_UTIL_H

#include <check.h>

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
Suite *suite_comms(void);
Suite *suite_nav(void);
Suite *suite_sensors(void);
Suite *suite_group(void);
Suite *suite_gaps(void);
Suite *suite_runner(void);
Suite *suite_relay(void);
Suite *suite_db(void);
Suite *suite_server(void);
Suite *suite_ident(void);
Suite *suite_tlog(void);
Suite *suite_fuzz(void);

#endif
