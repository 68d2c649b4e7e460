/* SPDX-License-Identifier: MIT
 * test_main.c — the Check runner: every suite, one summary line. Check itself selects
 * suites and cases by CK_RUN_SUITE / CK_RUN_CASE and runs each test in a child process
 * unless CK_FORK=no (used under valgrind). Exit status: failures, capped at 100. */
#include <stddef.h>

#include "test_util.h"

int main(void)
{
    Suite *(*all[])(void) = {suite_geo, suite_vehicle, suite_env, suite_vfile, suite_sim, suite_cli, suite_fuzzy, suite_control, suite_agent, suite_formation, suite_guidance, suite_detect, suite_sonar, suite_coverage, suite_mission, suite_plan, suite_keepout, suite_comms, suite_nav, suite_sensors, suite_group, suite_gaps, suite_export, suite_runner, suite_relay, suite_db, suite_server, suite_tlog, suite_ident, suite_auth, suite_mavlink, suite_crash, suite_rehearsal, suite_fuzz};
    SRunner *sr = srunner_create(all[0]());
    for (size_t i = 1; i < sizeof all / sizeof all[0]; i++)
        srunner_add_suite(sr, all[i]());
    srunner_run_all(sr, CK_NORMAL);
    int failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed > 100 ? 100 : failed;
}
