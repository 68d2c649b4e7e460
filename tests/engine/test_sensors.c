/* SPDX-License-Identifier: MIT
 * test_sensors.c — side-scan detection against the planner's laws, false alarms, and
 * the achieved-coverage map showing a missed lane. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../../engine/detect.h"
#include "../../engine/sensors.h"
#include "../test_util.h"

static msn_requirements sonar_req(msn_pod_law law)
{
    msn_requirements r;
    memset(&r, 0, sizeof r);
    r.sensor = MSN_SIDESCAN;
    r.range_m = 50;
    r.altitude_m = 5;
    r.nadir_gap_m = 10;
    r.law = law;
    return r;
}

START_TEST(lateral_range_curves)
{
    sns_sonar *s = malloc(sizeof *s);
    msn_requirements r = sonar_req(MSN_LAW_DEFINITE);
    ck_assert_int_eq(sns_sonar_init(s, &r, NULL, 0, 0, 1, NULL), SHL_OK);
    ck_assert(sns_lateral_range(s, 3) == 0 && sns_lateral_range(s, 30) == 1 && sns_lateral_range(s, -30) == 1 &&
              sns_lateral_range(s, 51) == 0);
    r.law = MSN_LAW_EXPONENTIAL;
    sns_sonar_init(s, &r, NULL, 0, 0, 1, NULL);
    ck_assert_double_eq_tol(sns_lateral_range(s, 20), 1 - exp(-1), 1e-15);
    r.law = MSN_LAW_INVERSE_CUBE;
    sns_sonar_init(s, &r, NULL, 0, 0, 1, NULL);
    ck_assert_double_eq_tol(sns_lateral_range(s, 45), 1 - exp(-90.0 * 90 / (4 * M_PI * 45 * 45)), 1e-15);
    free(s);
}
END_TEST

/* Parallel lanes at the planner's side-scan spacing over objects spread uniformly: the
 * measured pod matches det_pod_sidescan, the prediction from the same lateral range
 * curve (swath ends and nadir gap included), within its statistical error. */
START_TEST(measured_pod_matches_planned)
{
    static const msn_pod_law laws[3] = {MSN_LAW_EXPONENTIAL, MSN_LAW_INVERSE_CUBE, MSN_LAW_DEFINITE};
    msn_requirements r = sonar_req(laws[_i]);
    r.pod = 0.9;
    r.overlap = 0;
    double S = det_spacing_sidescan(&r, 1), planned = det_pod_sidescan(r.law, 50, 10, S, 1);
    ck_assert(planned >= 0.9 - 1e-9);
    sns_sonar *s = malloc(sizeof *s);
    sns_object *objs = malloc(sizeof(sns_object) * SNS_MAX_OBJECTS);
    rng g;
    rng_seed(&g, 11, 0);
    long found = 0, placed = 0;
    const double len = 600;
    for (int trial = 0; trial < 8; trial++) {
        /* objects in the middle strip, well inside the lanes' reach on both sides */
        for (int i = 0; i < SNS_MAX_OBJECTS; i++) {
            objs[i].x = 100 + rng_uniform(&g) * (len - 200);
            objs[i].y = 3 * S + rng_uniform(&g) * 4 * S;
            objs[i].z = 30;
            objs[i].detectability = 1;
        }
        ck_assert_int_eq(sns_sonar_init(s, &r, objs, SNS_MAX_OBJECTS, 0, (uint64_t)trial + 1, NULL), SHL_OK);
        int seen[SNS_MAX_OBJECTS] = {0};
        sns_contact c[8];
        for (int lane = 0; lane < 11; lane++) {
            double y = lane * S, dir = lane % 2 ? -1 : 1;
            memset(s->side[0], 0, sizeof s->side[0]); /* a new lane: no history */
            for (double x = 0; x <= len; x += 0.5) {
                double px = dir > 0 ? x : len - x;
                int n = sns_sonar_step(s, 0, px, y, dir > 0 ? 0 : M_PI, 5, 0.5, 0, 0, 0, c, 8);
                for (int k = 0; k < n; k++)
                    seen[c[k].object] = 1;
            }
        }
        for (int i = 0; i < SNS_MAX_OBJECTS; i++)
            found += seen[i];
        placed += SNS_MAX_OBJECTS;
    }
    double pod = (double)found / placed, se = sqrt(planned * (1 - planned) / placed);
    ck_assert_msg(fabs(pod - planned) < 4 * se + 0.002, "law %d: measured %.4f, planned %.4f (S %.2f m)", _i, pod,
                  planned, S);
    free(objs);
    free(s);
}
END_TEST

START_TEST(false_alarm_rate)
{
    msn_requirements r = sonar_req(MSN_LAW_DEFINITE);
    sns_sonar *s = malloc(sizeof *s);
    ck_assert_int_eq(sns_sonar_init(s, &r, NULL, 0, 2.0, 3, NULL), SHL_OK);
    sns_contact c[4];
    long n = 0;
    const double ds = 0.5, run = 200000; /* 200 km of track, 18 km² swept */
    for (double x = 0; x < run; x += ds)
        n += sns_sonar_step(s, 0, x, 0, 0, 5, ds, 0, 0, 0, c, 4);
    double expect = 2.0 * run * 90e-6;
    ck_assert_msg(fabs(n - expect) < 4 * sqrt(expect), "%ld false alarms, expected %.1f", n, expect);
    /* out of the altitude band the sonar sees nothing */
    long before = s->false_alarms;
    for (double x = 0; x < 10000; x += ds)
        sns_sonar_step(s, 0, x, 0, 0, 40, ds, 0, 0, 0, c, 4);
    ck_assert_int_eq(s->false_alarms, before);
    free(s);
}
END_TEST

START_TEST(coverage_map_shows_a_missed_lane)
{
    ply_polygon *p = malloc(sizeof *p);
    ply_clear(p);
    const ply_pt rect[4] = {{0, 0}, {600, 0}, {600, 400}, {0, 400}};
    ply_add_ring(p, rect, 4, NULL);
    ply_normalise(p);
    const double S = 80, cell = 2; /* lanes wider than the range: nadir gaps open */
    long bytes = sns_map_bytes(p, cell);
    ck_assert(bytes > 0);
    uint8_t *buf = malloc((size_t)bytes);
    sns_map m;
    double all = 0;
    for (int skip = -1; skip <= 2; skip += 3) {
        sns_map_init(&m, p, cell, buf);
        ck_assert(m.inside > 0);
        for (int lane = 0; lane <= 5; lane++) {
            if (lane == skip)
                continue;
            for (double x = 0; x <= 600; x += 1)
                sns_map_mark(&m, x, lane * S, 0, 5, 50);
        }
        double f = sns_map_fraction(&m);
        if (skip < 0) {
            /* every lane flown: only the nadir strips (10 of every 80 m) stay dark */
            all = f;
            ck_assert_msg(f > 0.85 && f < 0.92, "all lanes: %.4f seen", f);
        } else {
            /* one lane missed: its whole swath band is gone beyond what neighbours reach */
            ck_assert_msg(f < all - 0.05, "one lane missed: %.4f seen (all lanes %.4f)", f, all);
        }
    }
    free(buf);
    free(p);
}
END_TEST

/* The memo's shortcut marks what marking every step in full marks, cell for cell: a
 * vehicle weaving along lanes over an odd-sized grid (cells of 9.31 m, a swath of 20
 * sample points), turning, crossing the grid's edges, the other map marked every step
 * in full. */
START_TEST(memo_marks_the_cells_full_marking_does)
{
    ply_polygon *p = malloc(sizeof *p);
    ply_clear(p);
    const ply_pt shape[5] = {{0, 0}, {900, 40}, {870, 700}, {300, 620}, {-20, 380}};
    ply_add_ring(p, shape, 5, NULL);
    ply_normalise(p);
    const double cell = 9.31;
    long bytes = sns_map_bytes(p, cell);
    uint8_t *a = malloc((size_t)bytes), *b = malloc((size_t)bytes);
    sns_map ma, mb;
    sns_map_init(&ma, p, cell, a);
    sns_map_init(&mb, p, cell, b);
    sns_mark_memo memo;
    memset(&memo, 0, sizeof memo);
    long skipped_steps = 0;
    /* lanes 90 m apart, each from beyond one edge to beyond the other, the heading
     * wobbling ±3° about the lane's */
    for (int lane = 0; lane < 8; lane++) {
        double dir = lane % 2 ? -1 : 1, x = lane % 2 ? 960 : -60, y = 20 + 90 * lane;
        for (int k = 0; k < 34000; k++) {
            double psi = (lane % 2 ? M_PI : 0) + 0.05 * sin(k * 0.003);
            x += 0.03 * dir * fabs(cos(psi));
            y += 0.03 * sin(psi);
            long before = ma.seen;
            sns_map_mark_memo(&ma, &memo, x, y, cos(psi), sin(psi), 2.5, 50);
            sns_map_mark(&mb, x, y, psi, 2.5, 50);
            skipped_steps += ma.seen == before;
            ck_assert_int_eq(ma.seen, mb.seen);
        }
    }
    ck_assert(memcmp(a, b, (size_t)bytes) == 0);
    ck_assert_msg(mb.seen > mb.inside / 2 && skipped_steps > 0, "seen %ld of %ld, %ld steps marked nothing", mb.seen,
                  mb.inside, skipped_steps);
    free(a);
    free(b);
    free(p);
}
END_TEST

Suite *suite_sensors(void)
{
    Suite *s = suite_create("sensors");
    TCase *tc = tcase_create("search sensors");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, lateral_range_curves);
    tcase_add_loop_test(tc, measured_pod_matches_planned, 0, 3);
    tcase_add_test(tc, false_alarm_rate);
    tcase_add_test(tc, coverage_map_shows_a_missed_lane);
    tcase_add_test(tc, memo_marks_the_cells_full_marking_does);
    suite_add_tcase(s, tc);
    return s;
}
