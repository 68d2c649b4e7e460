/* SPDX-License-Identifier: MIT
 * test_tlog.c — trial-log CSV: the columns `shoal sim --csv` writes are read by name;
 * semicolon and tab separators, CRLF, comments, quoted headers and empty/NA cells (as
 * NAN) are taken; a column map renames by header name or number and hides the column it
 * shadows; a missing header, a duplicate or unnamed column, a short or long row, a cell
 * that is not a number and a bad map are refused naming where; a required column that
 * is absent is named with what the log has. */
#include <math.h>
#include <string.h>

#include "../../engine/tlog.h"
#include "../test_util.h"

static tlog parse_ok(const char *text, const char *map)
{
    tlog l;
    shl_err e;
    shl_err_clear(&e);
    ck_assert_msg(tlog_parse(text, strlen(text), map, &l, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    return l;
}

START_TEST(reads_sim_columns)
{
    tlog l = parse_ok("# a rudder step\nt,delta_r,r,psi\n0,0,0,0\n0.5,0.1,0.002,0.0005\n1.0,0.1,0.01,0.004\n", NULL);
    ck_assert_int_eq(l.n_cols, 4);
    ck_assert_int_eq(l.n_rows, 3);
    const double *r = tlog_column(&l, "r");
    ck_assert_ptr_nonnull(r);
    ck_assert(fabs(r[2] - 0.01) < 1e-12);
    ck_assert_ptr_null(tlog_column(&l, "delta_s"));
    tlog_free(&l);
}
END_TEST

START_TEST(separators_crlf_quotes_and_gaps)
{
    tlog l = parse_ok("\"t\";\"rudder\";\"yaw rate\"\r\n0;0;0\r\n1;0.1;\r\n2;0.1;NA\r\n", NULL);
    ck_assert_int_eq(l.n_rows, 3);
    ck_assert(isnan(tlog_column(&l, "yaw rate")[1]) && isnan(tlog_column(&l, "yaw rate")[2]));
    tlog_free(&l);
    l = parse_ok("t\tdelta_r\n0\t0\n1\t0.2\n", NULL);
    ck_assert(fabs(tlog_column(&l, "delta_r")[1] - 0.2) < 1e-12);
    tlog_free(&l);
}
END_TEST

START_TEST(column_map)
{
    /* by header name and by number; the log's own "r" (in deg/s, say) is shadowed */
    tlog l = parse_ok("time,rudder,r,yaw_rate_rad\n0,0,0,0\n1,0.1,5,0.087\n", "t=time,delta_r=2,r=yaw_rate_rad");
    ck_assert(fabs(tlog_column(&l, "r")[1] - 0.087) < 1e-12);
    ck_assert(fabs(tlog_column(&l, "delta_r")[1] - 0.1) < 1e-12);
    ck_assert_ptr_nonnull(tlog_column(&l, "t"));
    tlog_free(&l);
}
END_TEST

static void refused(const char *text, const char *map, const char *field, const char *says)
{
    tlog l;
    shl_err e;
    shl_err_clear(&e);
    ck_assert_int_eq(tlog_parse(text, strlen(text), map, &l, &e), SHL_EINVAL);
    ck_assert_msg(!strcmp(e.field, field), "field %s, wanted %s (%s)", e.field, field, e.msg);
    ck_assert_msg(strstr(e.msg, says), "\"%s\" does not say \"%s\"", e.msg, says);
    ck_assert_int_eq(l.n_cols, 0);
}

START_TEST(bad_logs_refused)
{
    refused("", NULL, "log", "empty");
    refused("# only a comment\n", NULL, "header", "no header");
    refused("t,r,t\n0,0,0\n", NULL, "header", "twice");
    refused("t,,r\n0,0,0\n", NULL, "header", "no name");
    refused("t,r\n", NULL, "log", "no rows");
    refused("t,r\n0,0\n1\n", NULL, "row", "row 2 has 1 cells");
    refused("t,r\n0,0,9\n", NULL, "row", "row 1 has 3 cells");
    refused("t,r\n0,0\n1,fast\n", NULL, "row", "row 2, column r");
    refused("t,r\n0,0\n", "r", "columns", "NAME=COL");
    refused("t,r\n0,0\n", "r=yaw", "columns", "no column yaw");
    refused("t,r\n0,0\n", "r r=2", "columns", "not a column name");
}
END_TEST

START_TEST(required_column_named)
{
    tlog l = parse_ok("t,delta_r\n0,0\n1,0.1\n", NULL);
    const double *r;
    shl_err e;
    ck_assert_int_eq(tlog_require(&l, "r", "a yaw fit needs r or psi", &r, &e), SHL_EINVAL);
    ck_assert_str_eq(e.field, "r");
    ck_assert(strstr(e.msg, "it has t, delta_r") && strstr(e.msg, "--columns r=COL"));
    tlog_free(&l);
}
END_TEST

Suite *suite_tlog(void)
{
    Suite *s = suite_create("tlog");
    TCase *c = tcase_create("csv");
    tcase_add_test(c, reads_sim_columns);
    tcase_add_test(c, separators_crlf_quotes_and_gaps);
    tcase_add_test(c, column_map);
    tcase_add_test(c, bad_logs_refused);
    tcase_add_test(c, required_column_named);
    suite_add_tcase(s, c);
    return s;
}
