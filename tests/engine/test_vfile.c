/* SPDX-License-Identifier: MIT
 * test_vfile.c — vehicle files: the shipped ones parse, are fully marked, and bad files
 * get errors that name the field. */
#include <stdlib.h>
#include <string.h>

#include "../test_util.h"

static const char *const shipped[] = {"remus100", "remus100-pvs", "scanner"};

START_TEST(shipped_files_parse_and_mark_every_parameter)
{
    veh_def d;
    vfile_info info;
    tu_load_def(shipped[_i], &d, &info);
    ck_assert_str_eq(d.name, shipped[_i]);
    ck_assert(info.n_params > 10);
    ck_assert_msg(info.n_marked == info.n_params, "%s: %d of %d parameters marked; first unmarked: %s",
                  shipped[_i], info.n_marked, info.n_params, info.first_unmarked);
    ck_assert(strlen(info.description) > 10);
}
END_TEST

static void expect_error(const char *json, const char *field, const char *msg_part)
{
    veh_def d;
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = vfile_parse(json, strlen(json), &d, NULL, &e);
    if (rc == SHL_OK) {
        veh_model *m = malloc(sizeof *m);
        rc = veh_model_init(m, &d, &e);
        free(m);
    }
    ck_assert_msg(rc == SHL_EINVAL, "accepted: %s", json);
    ck_assert_msg(strcmp(e.field, field) == 0, "field \"%s\" (msg %s), want \"%s\"", e.field, e.msg, field);
    if (msg_part)
        ck_assert_msg(strstr(e.msg, msg_part) != NULL, "message \"%s\" lacks \"%s\"", e.msg, msg_part);
}

#define HULL "\"hull\": {\"length_m\": 1.6, \"diameter_m\": 0.2, \"mass_kg\": 30, \"inertia_kgm2\": [0.1, 4, 4]}"

START_TEST(bad_files_name_the_field)
{
    expect_error("{", "", "not valid JSON");
    expect_error("[1,2]", "", "JSON object");
    expect_error("{\"hull\": {}}", "name", NULL);
    expect_error("{\"name\": \"x\"}", "hull", "missing");
    expect_error("{\"name\": \"x\", \"hull\": {\"length_m\": 1.6}}", "hull.diameter_m", "missing");
    expect_error("{\"name\": \"x\", \"hull\": {\"length_m\": -1, \"diameter_m\": 0.2}}", "hull.length_m", "within");
    expect_error("{\"name\": \"x\", " HULL ", \"hulll\": 1}", "hulll", "unknown field");
    expect_error("{\"name\": \"x\", \"hull\": {\"length_m\": 1.6, \"diameter_m\": 0.2, \"mass_kg\": \"heavy\"}}", "hull.mass_kg", "number");
    expect_error("{\"name\": \"x\", " HULL ", \"coefficients\": {\"Y_uvx\": 1}}", "coefficients.Y_uvx", "SNAME");
    expect_error("{\"name\": \"x\", " HULL ", \"damping\": {\"linear\": [1,2,3]}}", "damping.linear", "6 numbers");
    expect_error("{\"name\": \"x\", " HULL ", \"added_mass\": {\"model\": \"sname\", \"terms\": {\"Y_rdot\": 1, \"N_vdot\": 2}}}",
                 "added_mass.terms", "symmetric");
    expect_error("{\"name\": \"x\", " HULL ", \"added_mass\": {\"model\": \"magic\"}}", "added_mass.model", "one of");
    expect_error("{\"name\": \"x\", " HULL ", \"propulsion\": {\"model\": \"simple\", \"diameter_m\": 0.1, \"kt0\": 0.1}}",
                 "propulsion.shaft", "missing");
    expect_error("{\"name\": \"x\", " HULL ", \"fins\": [{\"channel\": \"rudder\", \"area_m2\": 0.01, \"cl_alpha\": 3}]}",
                 "fins[0].aspect_ratio", "missing");
    expect_error("{\"name\": \"x\", " HULL ", \"rho_kgm3\": {\"value\": 1025, \"origin\": \"guessed\"}}", "rho_kgm3", "origin");
    expect_error("{\"name\": \"x\", \"hull\": {\"length_m\": 1.6, \"diameter_m\": 0.2, \"mass_kg\": 30, \"inertia_kgm2\": [0.1, -4, 4]}}",
                 "hull.inertia_kgm2", "> 0");
    expect_error("{\"name\": \"x\", \"name\": \"y\", " HULL "}", "", "duplicate");
}
END_TEST

START_TEST(minimal_file_and_unmarked_count)
{
    const char *j = "{\"name\": \"tiny\", " HULL ", \"damping\": {\"linear\": [1,1,1,1,1,1]}}";
    veh_def d;
    vfile_info info;
    shl_err e;
    ck_assert_int_eq(vfile_parse(j, strlen(j), &d, &info, &e), SHL_OK);
    ck_assert_int_eq(info.n_marked, 0);
    ck_assert_str_eq(info.first_unmarked, "hull.length_m");
    veh_model *m = malloc(sizeof *m);
    ck_assert_int_eq(veh_model_init(m, &d, &e), SHL_OK);
    /* no added mass given: Lamb's spheroid */
    ck_assert(m->MA[7] > m->MA[0]);
    free(m);
}
END_TEST

START_TEST(oversized_file_refused)
{
    size_t n = VFILE_MAX_BYTES + 10;
    char *big = malloc(n);
    memset(big, ' ', n);
    big[0] = '{';
    big[n - 1] = '}';
    veh_def d;
    shl_err e;
    ck_assert_int_eq(vfile_parse(big, n, &d, NULL, &e), SHL_EINVAL);
    ck_assert(strstr(e.msg, "larger") != NULL);
    free(big);
}
END_TEST

Suite *suite_vfile(void)
{
    Suite *s = suite_create("vfile");
    TCase *tc = tcase_create("vehicle files");
    tcase_add_loop_test(tc, shipped_files_parse_and_mark_every_parameter, 0, 3);
    tcase_add_test(tc, bad_files_name_the_field);
    tcase_add_test(tc, minimal_file_and_unmarked_count);
    tcase_add_test(tc, oversized_file_refused);
    suite_add_tcase(s, tc);
    return s;
}
