/* SPDX-License-Identifier: MIT
 * test_fuzzy.c — the Mamdani engine and the seed's rule bases: every rule of Tables 2.1
 * and 2.2 at the centres of its input terms, centroids by hand, parse errors by line. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/fuzzy.h"
#include "../test_util.h"

/* With every input at the centre of one of its terms exactly one rule fires, at
 * strength 1, so the output is the centroid of that rule's consequent. */
static void check_table(const char *file, const char *rowvar, const char *colvar,
                        const char *const *rows, int nr, const char *const *cols, int nc,
                        const char *const *expect)
{
    fz_system *s = tu_load_rules(file);
    int rv = fz_find_var(s, rowvar), cv = fz_find_var(s, colvar);
    ck_assert(rv >= 0 && cv >= 0 && rv < s->n_inputs && cv < s->n_inputs);
    ck_assert_int_eq(s->n_rules, nr * nc);
    for (int r = 0; r < nr; r++)
        for (int c = 0; c < nc; c++) {
            int rt = fz_find_term(s, rv, rows[r]), ct = fz_find_term(s, cv, cols[c]);
            ck_assert_msg(rt >= 0 && ct >= 0, "%s: no term %s or %s", file, rows[r], cols[c]);
            double in[FZ_MAX_INPUTS] = {0};
            in[rv] = fz_term_centre(&s->in[rv].terms[rt]);
            in[cv] = fz_term_centre(&s->in[cv].terms[ct]);
            /* the centre belongs to its own term only */
            for (int t = 0; t < s->in[rv].n_terms; t++)
                ck_assert(t == rt || fz_membership(&s->in[rv].terms[t], in[rv]) == 0);
            for (int t = 0; t < s->in[cv].n_terms; t++)
                ck_assert(t == ct || fz_membership(&s->in[cv].terms[t], in[cv]) == 0);
            double out;
            fz_eval(s, in, &out);
            int ot = fz_find_term(s, s->n_inputs, expect[r * nc + c]);
            ck_assert(ot >= 0);
            double want = fz_term_centroid(s, 0, ot);
            ck_assert_msg(fabs(out - want) < 1e-9, "%s: %s=%s, %s=%s gives %g, want %s (%g)", file,
                          rowvar, rows[r], colvar, cols[c], out, expect[r * nc + c], want);
        }
    free(s);
}

START_TEST(table_2_1_distance_regulator)
{
    static const char *const rows[] = {"NL", "NS", "Z", "PS", "PL"};
    static const char *const cols[] = {"Danger", "Track", "Miss", "OutOfRange"};
    static const char *const expect[] = {
        "N", "N", "Z", "Z", /* NL */
        "N", "Z", "P", "Z", /* NS */
        "N", "Z", "P", "Z", /* Z */
        "N", "Z", "P", "Z", /* PS */
        "Z", "Z", "P", "Z", /* PL */
    };
    check_table("distance", "dd", "e", rows, 5, cols, 4, expect);
}
END_TEST

START_TEST(table_2_2_course_regulator)
{
    static const char *const rows[] = {"S", "A", "B"};
    static const char *const cols[] = {"NL", "NS", "Track", "PS", "PL"};
    static const char *const expect[] = {
        "RS", "RS", "Z", "LS", "LS", /* S */
        "RL", "RS", "Z", "LS", "LL", /* A */
        "RL", "RL", "Z", "LL", "LL", /* B */
    };
    check_table("course", "err", "dev", rows, 3, cols, 5, expect);
}
END_TEST

static fz_system *parse_ok(const char *text)
{
    fz_system *s = malloc(sizeof *s);
    shl_err e;
    ck_assert_msg(fz_parse(text, strlen(text), s, &e) == SHL_OK, "%s: %s", e.field, e.msg);
    return s;
}

START_TEST(centroid_by_hand)
{
    /* L clipped at 0.5: trapezoid 0,1,3,4 of height 0.5, area 1.5, centroid 2; H full:
     * area 2, centroid 8. COG = (1.5·2 + 2·8) / 3.5 = 5.428571… */
    fz_system *s = parse_ok("input x 0 1\n"
                            "term half triangle 0 1 2\n"
                            "term one triangle 0.5 1 1.5\n"
                            "output y 0 10\n"
                            "term L triangle 0 2 4\n"
                            "term H triangle 6 8 10\n"
                            "rule x is half then y is L\n"
                            "rule x is one then y is H\n");
    double in = 1.0, out;
    /* at x = 1: half = 1, one = 1 → both full: centroid (4·2 + 4·8)/8 = 5 */
    fz_eval(s, &in, &out);
    ck_assert_double_eq_tol(out, 5.0, 1e-12);
    s->rules[0].weight = 0.5;
    fz_eval(s, &in, &out);
    ck_assert_double_eq_tol(out, (1.5 * 2 + 2 * 8) / 3.5, 1e-12);
    free(s);
}
END_TEST

START_TEST(shapes_clamping_and_no_rule)
{
    fz_term g = {.name = "g", .shape = FZ_GAUSSIAN, .p = {1.0, 0.5}};
    ck_assert_double_eq_tol(fz_membership(&g, 1.0), 1.0, 1e-15);
    ck_assert_double_eq_tol(fz_membership(&g, 1.5), exp(-0.5), 1e-15);
    fz_term t = {.name = "t", .shape = FZ_TRAPEZOID, .p = {0, 0, 1, 2}};
    ck_assert_double_eq_tol(fz_membership(&t, -0.0), 1.0, 1e-15);
    ck_assert_double_eq_tol(fz_membership(&t, 1.5), 0.5, 1e-15);
    ck_assert_double_eq_tol(fz_membership(&t, 2.5), 0.0, 1e-15);
    fz_system *s = parse_ok("input x -1 1\nterm lo triangle -1 -1 0\nterm hi triangle 0 1 1\n"
                            "output y 0 4\nterm a triangle 0 1 2\nterm b triangle 2 3 4\n"
                            "rule x is hi then y is b\n");
    double in = 50, out; /* clamped to 1: hi fires fully */
    fz_eval(s, &in, &out);
    ck_assert_double_eq_tol(out, 3.0, 1e-12);
    in = -0.5; /* only "lo", which has no rule: the middle of the universe */
    fz_eval(s, &in, &out);
    ck_assert_double_eq_tol(out, 2.0, 1e-15);
    free(s);
}
END_TEST

static void expect_line_error(const char *text, const char *line, const char *part)
{
    fz_system *s = malloc(sizeof *s);
    shl_err e;
    shl_err_clear(&e);
    shl_code rc = fz_parse(text, strlen(text), s, &e);
    free(s);
    ck_assert_msg(rc == SHL_EINVAL, "accepted: %s", text);
    ck_assert_msg(!strcmp(e.field, line), "field \"%s\" (%s), want \"%s\"", e.field, e.msg, line);
    ck_assert_msg(strstr(e.msg, part) != NULL, "message \"%s\" lacks \"%s\"", e.msg, part);
}

START_TEST(parse_errors_name_the_line)
{
    expect_line_error("input x 0 1\nterm a blob 0 1\n", "line 2", "unknown shape");
    expect_line_error("term a triangle 0 1 2\n", "line 1", "before any input");
    expect_line_error("input x 0 1\nterm a triangle 0 1\n", "line 2", "3 parameters");
    expect_line_error("input x 0 1\nterm a triangle 0 2 1\n", "line 2", "must not decrease");
    expect_line_error("input x 1 0\n", "line 1", "HI > LO");
    expect_line_error("input x 0 1\nterm a triangle 0 0.5 1\noutput y 0 1\nterm b triangle 0 0.5 1\n"
                      "\n# comment\nrule x is c then y is b\n", "line 7", "no term");
    expect_line_error("input x 0 1\nterm a triangle 0 0.5 1\noutput y 0 1\nterm b triangle 0 0.5 1\n"
                      "rule x is a then z is b\n", "line 5", "not an output");
    expect_line_error("input x 0 1\nterm a triangle 0 0.5 1\ninput w 0 1\nterm c triangle 0 0.5 1\n"
                      "output y 0 1\nterm b triangle 0 0.5 1\n"
                      "table x w -> y\ncolumns c\nrow a b b\nend\n", "line 9", "one output term per column");
    expect_line_error("input x 0 1\nterm a triangle 0 0.5 1\ninput w 0 1\nterm c triangle 0 0.5 1\n"
                      "output y 0 1\nterm b triangle 0 0.5 1\ntable x w -> y\ncolumns c\nrow a b\n",
                      "line 10", "not closed");
    expect_line_error("input x 0 1\nterm a triangle 0 0.5 1\nfrobnicate\n", "line 3", "unknown statement");
    expect_line_error("input x 0 1\nterm a triangle 0 x 1\n", "line 2", "not a number");
}
END_TEST

Suite *suite_fuzzy(void)
{
    Suite *s = suite_create("fuzzy");
    TCase *tc = tcase_create("mamdani");
    tcase_add_test(tc, table_2_1_distance_regulator);
    tcase_add_test(tc, table_2_2_course_regulator);
    tcase_add_test(tc, centroid_by_hand);
    tcase_add_test(tc, shapes_clamping_and_no_rule);
    tcase_add_test(tc, parse_errors_name_the_line);
    suite_add_tcase(s, tc);
    return s;
}
