/* SPDX-License-Identifier: MIT
 * test_detect.c — search theory against the hand values of PLANNING-NOTES §2–3: the
 * three POD laws, their inverses, cumulative POD, sweep widths, lane spacing, the
 * ping-rate speed limit and the camera footprint. */
#include <math.h>
#include <string.h>

#include "../../engine/detect.h"
#include "../test_util.h"

/* A side-scan requirement as the parser leaves it: g defaulted to 2h. */
static msn_requirements sidescan(double R, double h, double e)
{
    msn_requirements r;
    memset(&r, 0, sizeof r);
    r.sensor = MSN_SIDESCAN;
    r.range_m = R;
    r.altitude_m = h;
    r.nadir_gap_m = 2 * h;
    r.margin_m = e;
    r.pod = 0.9;
    r.law = MSN_LAW_EXPONENTIAL;
    r.camera_fov_deg[0] = 60;
    r.camera_fov_deg[1] = 45;
    return r;
}

START_TEST(pod_table_matches_notes)
{
    /* PLANNING-NOTES §2, "POD against C (computed)" — all 21 entries. */
    static const double C[7] = {0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0};
    static const double want[3][7] = {
        {0.2212, 0.3935, 0.5276, 0.6321, 0.7769, 0.8647, 0.9502},
        {0.2460, 0.4691, 0.6528, 0.7899, 0.9399, 0.9878, 0.9998},
        {0.25, 0.5, 0.75, 1, 1, 1, 1},
    };
    static const msn_pod_law law[3] = {MSN_LAW_EXPONENTIAL, MSN_LAW_INVERSE_CUBE,
                                       MSN_LAW_DEFINITE};
    for (int l = 0; l < 3; l++)
        for (int i = 0; i < 7; i++) {
            double p = det_pod(law[l], C[i]);
            ck_assert_msg(fabs(p - want[l][i]) < 1e-4, "law %d C %.2f: pod %.6f, want %.4f", l,
                          C[i], p, want[l][i]);
        }
}
END_TEST

START_TEST(pod_edges)
{
    for (int l = 0; l <= 2; l++) {
        ck_assert_double_eq(det_pod((msn_pod_law)l, 0), 0);
        ck_assert_double_eq(det_pod((msn_pod_law)l, -1), 0);
        ck_assert_double_eq(det_pod((msn_pod_law)l, NAN), 0);
        ck_assert_double_eq_tol(det_pod((msn_pod_law)l, INFINITY), 1, 1e-15);
    }
    /* inverse cube ≥ exponential, definite range ≥ exponential at every C */
    for (double c = 0.05; c < 5; c += 0.05) {
        ck_assert(det_pod(MSN_LAW_INVERSE_CUBE, c) >= det_pod(MSN_LAW_EXPONENTIAL, c));
        ck_assert(det_pod(MSN_LAW_DEFINITE, c) >= det_pod(MSN_LAW_EXPONENTIAL, c));
    }
}
END_TEST

START_TEST(coverage_for_pod_matches_notes)
{
    /* PLANNING-NOTES §2, "Coverage needed for a required POD" (exponential / erf). */
    static const double pod[4] = {0.8, 0.9, 0.95, 0.99};
    static const double c_exp[4] = {1.6094, 2.3026, 2.9957, 4.6052};
    static const double c_erf[4] = {1.0225, 1.3124, 1.5638, 2.0552};
    for (int i = 0; i < 4; i++) {
        double ce = det_coverage_for_pod(MSN_LAW_EXPONENTIAL, pod[i]);
        double ci = det_coverage_for_pod(MSN_LAW_INVERSE_CUBE, pod[i]);
        ck_assert_msg(fabs(ce - c_exp[i]) < 1e-4, "exp pod %.2f: C %.6f", pod[i], ce);
        ck_assert_msg(fabs(ci - c_erf[i]) < 1e-4, "erf pod %.2f: C %.6f", pod[i], ci);
        ck_assert_double_eq_tol(det_coverage_for_pod(MSN_LAW_DEFINITE, pod[i]), pod[i], 1e-15);
    }
    /* edges: pod ≥ 1 is unreachable for the smooth laws, C = 1 for definite range */
    ck_assert(isinf(det_coverage_for_pod(MSN_LAW_EXPONENTIAL, 1)));
    ck_assert(isinf(det_coverage_for_pod(MSN_LAW_INVERSE_CUBE, 1)));
    ck_assert(isinf(det_coverage_for_pod(MSN_LAW_INVERSE_CUBE, 1.5)));
    ck_assert_double_eq(det_coverage_for_pod(MSN_LAW_DEFINITE, 1), 1);
    ck_assert_double_eq(det_coverage_for_pod(MSN_LAW_DEFINITE, 2), 1);
    for (int l = 0; l <= 2; l++) {
        ck_assert_double_eq(det_coverage_for_pod((msn_pod_law)l, 0), 0);
        ck_assert_double_eq(det_coverage_for_pod((msn_pod_law)l, -0.5), 0);
        ck_assert_double_eq(det_coverage_for_pod((msn_pod_law)l, NAN), 0);
    }
}
END_TEST

START_TEST(coverage_round_trips)
{
    /* det_pod(det_coverage_for_pod(p)) = p across (0, 1), including the far tail where
     * erf saturates, and det_coverage_for_pod(det_pod(C)) = C. */
    static const msn_pod_law law[3] = {MSN_LAW_EXPONENTIAL, MSN_LAW_INVERSE_CUBE,
                                       MSN_LAW_DEFINITE};
    for (int l = 0; l < 3; l++) {
        for (double p = 1e-6; p < 1; p += 0.0137) {
            double c = det_coverage_for_pod(law[l], p);
            ck_assert_msg(fabs(det_pod(law[l], c) - p) < 1e-12, "law %d pod %.6f", l, p);
        }
        static const double tail[] = {0.999, 0.999999, 1 - 1e-12};
        for (int i = 0; i < 3; i++) {
            double c = det_coverage_for_pod(law[l], tail[i]);
            ck_assert(isfinite(c) && c > 0);
            /* compare the miss probabilities, where the precision is */
            double miss = 1 - det_pod(law[l], c), want = 1 - tail[i];
            ck_assert_msg(fabs(miss - want) < 1e-9 * want, "law %d tail %d: miss %.3e", l, i,
                          miss);
        }
    }
    for (double c = 0.01; c < 5; c += 0.07) {
        ck_assert_double_eq_tol(
            det_coverage_for_pod(MSN_LAW_EXPONENTIAL, det_pod(MSN_LAW_EXPONENTIAL, c)), c, 1e-12);
        ck_assert_double_eq_tol(
            det_coverage_for_pod(MSN_LAW_INVERSE_CUBE, det_pod(MSN_LAW_INVERSE_CUBE, c)), c,
            1e-9 * (c < 3 ? 1 : 1e3)); /* erf is flat out there: C is ill-conditioned */
        if (c < 1)
            ck_assert_double_eq_tol(
                det_coverage_for_pod(MSN_LAW_DEFINITE, det_pod(MSN_LAW_DEFINITE, c)), c, 1e-15);
    }
}
END_TEST

START_TEST(cumulative_looks)
{
    /* two C = 1 exponential looks give 0.8647 (§2) = 1 − e^{−2}: coverages add */
    double p1 = det_pod(MSN_LAW_EXPONENTIAL, 1);
    double two[2] = {p1, p1};
    ck_assert_double_eq_tol(det_cumulative(two, 2), 0.8647, 1e-4);
    ck_assert_double_eq_tol(det_cumulative(two, 2), det_pod(MSN_LAW_EXPONENTIAL, 2), 1e-15);
    double mix[3] = {0.5, 0.2, 0.1}; /* 1 − 0.5·0.8·0.9 */
    ck_assert_double_eq_tol(det_cumulative(mix, 3), 0.64, 1e-15);
    double c[4] = {0.3, 0.7, 1.1, 0.25}, p[4], sum = 0;
    for (int i = 0; i < 4; i++) {
        p[i] = det_pod(MSN_LAW_EXPONENTIAL, c[i]);
        sum += c[i];
    }
    ck_assert_double_eq_tol(det_cumulative(p, 4), det_pod(MSN_LAW_EXPONENTIAL, sum), 1e-14);
    double one[2] = {0.3, 1};
    ck_assert_double_eq(det_cumulative(one, 2), 1);
    ck_assert_double_eq(det_cumulative(mix, 0), 0);
    ck_assert_double_eq(det_cumulative(NULL, 3), 0);
    ck_assert_double_eq_tol(det_cumulative(mix, 1), 0.5, 1e-15);
}
END_TEST

START_TEST(all_objects_found)
{
    /* §2 "Many objects": P(all n found) = POD^n. P(all 5) ≥ 0.9 needs POD ≥ 0.9^(1/5)
     * = 0.9792 each (n = 10: 0.9895); at POD 0.9 each, P(all 5) = 0.590. */
    double p5 = pow(0.9, 1.0 / 5), p10 = pow(0.9, 1.0 / 10);
    ck_assert_double_eq_tol(p5, 0.9792, 1e-4);
    ck_assert_double_eq_tol(p10, 0.9895, 1e-4);
    ck_assert_double_eq_tol(pow(0.9, 5), 0.590, 1e-3);
    /* the coverage that delivers it, and that it does deliver P(all 5) = 0.9 */
    double ce = det_coverage_for_pod(MSN_LAW_EXPONENTIAL, p5);
    double ci = det_coverage_for_pod(MSN_LAW_INVERSE_CUBE, p5);
    ck_assert_double_eq_tol(ce, -log(1 - p5), 1e-12);
    ck_assert_double_eq_tol(pow(det_pod(MSN_LAW_EXPONENTIAL, ce), 5), 0.9, 1e-12);
    ck_assert_double_eq_tol(pow(det_pod(MSN_LAW_INVERSE_CUBE, ci), 5), 0.9, 1e-12);
    /* much more effort than for one object at 0.9 */
    ck_assert(ce > det_coverage_for_pod(MSN_LAW_EXPONENTIAL, 0.9) + 1.5);
}
END_TEST

START_TEST(ping_speed_limit)
{
    /* §3: 3 pings on a 1 m object, c = 1500 m/s */
    ck_assert_double_eq_tol(det_ping_speed_limit(100, 1, 3, 1500), 2.50, 1e-12);
    ck_assert_double_eq_tol(det_ping_speed_limit(100, 1, 3, 1500) / 0.514444, 4.86, 0.005);
    ck_assert_double_eq_tol(det_ping_speed_limit(150, 1, 3, 1500), 1.67, 0.005);
    ck_assert_double_eq_tol(det_ping_speed_limit(200, 1, 3, 1500), 1.25, 1e-12);
    /* no pings or no range: no limit; nothing to ensonify: no speed */
    ck_assert(isinf(det_ping_speed_limit(100, 1, 0, 1500)));
    ck_assert(isinf(det_ping_speed_limit(0, 1, 3, 1500)));
    ck_assert_double_eq(det_ping_speed_limit(100, 0, 3, 1500), 0);
    ck_assert_double_eq(det_ping_speed_limit(100, 1, 3, 0), 0);
}
END_TEST

START_TEST(camera_footprint)
{
    /* §3 worked case: h = 3 m, 60° × 45° → 3.46 × 2.49 m */
    const double fov[2] = {60, 45};
    double a = -1, b = -1;
    det_camera_footprint(3, fov, &a, &b);
    ck_assert_double_eq_tol(a, 3.46, 0.005);
    ck_assert_double_eq_tol(b, 2.49, 0.005);
    ck_assert_double_eq_tol(a, 2 * 3 * tan(M_PI / 6), 1e-12);
    /* trigger spacing at 50 % forward overlap and 1 m/s gives 0.8 Hz */
    ck_assert_double_eq_tol(1.0 / (b * 0.5), 0.8, 0.01);
    /* MBARI: 90° at 2 m → 4 m */
    const double wide[2] = {90, 90};
    det_camera_footprint(2, wide, &a, NULL);
    ck_assert_double_eq_tol(a, 4, 1e-12);
    det_camera_footprint(0, fov, &a, &b);
    ck_assert_double_eq(a, 0);
    ck_assert_double_eq(b, 0);
    const double bad[2] = {180, -1};
    det_camera_footprint(3, bad, &a, &b);
    ck_assert_double_eq(a, 0);
    ck_assert_double_eq(b, 0);
}
END_TEST

START_TEST(sweep_widths)
{
    /* side-scan: W = 2R − g with the parser's default g = 2h */
    msn_requirements r = sidescan(100, 10, 0);
    ck_assert_double_eq_tol(det_sweep_width(&r, NULL), 180, 1e-12);
    msn_object o;
    memset(&o, 0, sizeof o);
    o.detectability = 1;
    ck_assert_double_eq_tol(det_sweep_width(&r, &o), 180, 1e-12);
    o.detectability = 0.5;
    ck_assert_double_eq_tol(det_sweep_width(&r, &o), 90, 1e-12);
    r.nadir_gap_m = 0; /* an explicit zero gap is honoured */
    ck_assert_double_eq_tol(det_sweep_width(&r, NULL), 200, 1e-12);
    r.nadir_gap_m = 250; /* gap wider than the swath: nothing usable, never negative */
    ck_assert_double_eq(det_sweep_width(&r, NULL), 0);
    r = sidescan(50, 5, 0);
    ck_assert_double_eq_tol(det_sweep_width(&r, NULL), 90, 1e-12);

    /* camera: 2h tan(FOV_across / 2) at survey altitude */
    r.sensor = MSN_CAMERA;
    r.altitude_m = 3;
    ck_assert_double_eq_tol(det_sweep_width(&r, NULL), 3.4641, 1e-4);
    ck_assert_double_eq_tol(det_sweep_width(&r, &o), 0.5 * 3.4641, 1e-4);
    r.altitude_m = 0;
    ck_assert_double_eq(det_sweep_width(&r, NULL), 0);

    /* magnetometer: 2 × range */
    r.sensor = MSN_MAGNETOMETER;
    r.range_m = 15;
    ck_assert_double_eq_tol(det_sweep_width(&r, NULL), 30, 1e-12);
    o.detectability = 1.2;
    ck_assert_double_eq_tol(det_sweep_width(&r, &o), 36, 1e-12);
    ck_assert_double_eq(det_sweep_width(NULL, NULL), 0);
}
END_TEST

START_TEST(spacing_modes)
{
    /* §3 example: R = 100, h = 10, g = 20, e = 20. The notes' S_A = 2R − 2e = 160 m
     * ("100 % excluding nadir") lets the nadir gaps stay open. det_spacing instead takes
     * the definite-range sweep width W = 2R − g = 180 (the usable swath, §3 "Link to
     * search theory"), so pod → 1 with no overlap gives W − 2e = 2R − g − 2e = 140 m:
     * the nadir gap is closed by the neighbouring lane, which S_A does not do. */
    msn_requirements r = sidescan(100, 10, 20);
    double W = det_sweep_width(&r, NULL);
    ck_assert_double_eq_tol(W, 180, 1e-12);
    r.law = MSN_LAW_DEFINITE;
    r.overlap = 0;
    r.pod = 0.999999;
    ck_assert_double_eq_tol(det_spacing(&r, W), 140, 1e-9);
    r.pod = 1;
    ck_assert_double_eq_tol(det_spacing(&r, W), 140, 1e-9);
    /* with overlap the geometric swath rules: W (1 − overlap) − 2e */
    r.overlap = 0.2;
    ck_assert_double_eq_tol(det_spacing(&r, W), 180 * 0.8 - 40, 1e-9);
    /* a lower pod under definite range still cannot open lanes beyond the swath */
    r.overlap = 0;
    r.pod = 0.5;
    ck_assert_double_eq_tol(det_spacing(&r, W), 140, 1e-9);
    /* strict "200 %" S_C = R − g/2 − e: without the margin it is C = W / S = 2 exactly */
    ck_assert_double_eq_tol(W / (100 - 20 / 2.0), 2, 1e-12);

    /* the smooth laws: S = W / C(pod) − 2e */
    r.pod = 0.9;
    r.law = MSN_LAW_EXPONENTIAL;
    ck_assert_double_eq_tol(det_spacing(&r, W), 180 / 2.302585 - 40, 1e-4);
    r.law = MSN_LAW_INVERSE_CUBE;
    ck_assert_double_eq_tol(det_spacing(&r, W), 180 / 1.3124 - 40, 2e-3);
    r.margin_m = 0;
    ck_assert_double_eq_tol(det_spacing(&r, W), 180 / 1.3124, 2e-3);
    /* W / C beyond the swath (low pod) is capped by the swath */
    r.pod = 0.3;
    r.law = MSN_LAW_EXPONENTIAL;
    ck_assert_double_eq_tol(det_spacing(&r, W), 180, 1e-9);
    /* the geometric cap uses the sensor's swath, not the detectability-scaled W: an
     * object half as visible (W = 90) at pod 0.5 gets 90 / ln 2 = 129.8 m < 180 */
    r.pod = 0.5;
    ck_assert_double_eq_tol(det_spacing(&r, 90), 90 / log(2), 1e-9);

    /* unreachable requirements hit the positive floor, never 0 or negative */
    r.pod = 1;
    ck_assert_double_eq(det_spacing(&r, W), 1);
    r.pod = 0.9;
    r.margin_m = 200;
    ck_assert_double_eq(det_spacing(&r, W), 1);
    ck_assert_double_eq(det_spacing(&r, 0), 1);
    ck_assert_double_eq(det_spacing(NULL, W), 1);
}
END_TEST

START_TEST(spacing_delivers_pod)
{
    /* the spacing's coverage W / (S + 2e) delivers the requested pod (margin excluded,
     * because it only guards against tracking error); pod ≥ 0.8 keeps W / C inside the
     * swath for both laws, so the geometric cap does not apply */
    static const msn_pod_law law[2] = {MSN_LAW_EXPONENTIAL, MSN_LAW_INVERSE_CUBE};
    msn_requirements r = sidescan(75, 7.5, 3);
    double W = det_sweep_width(&r, NULL);
    for (int l = 0; l < 2; l++)
        for (double pod = 0.8; pod < 0.995; pod += 0.01) {
            r.law = law[l];
            r.pod = pod;
            double S = det_spacing(&r, W);
            ck_assert_double_eq_tol(det_pod(law[l], W / (S + 2 * r.margin_m)), pod, 1e-9);
        }
}
END_TEST

Suite *suite_detect(void);
Suite *suite_detect(void)
{
    Suite *s = suite_create("detect");
    TCase *tc = tcase_create("search theory");
    tcase_add_test(tc, pod_table_matches_notes);
    tcase_add_test(tc, pod_edges);
    tcase_add_test(tc, coverage_for_pod_matches_notes);
    tcase_add_test(tc, coverage_round_trips);
    tcase_add_test(tc, cumulative_looks);
    tcase_add_test(tc, all_objects_found);
    tcase_add_test(tc, ping_speed_limit);
    tcase_add_test(tc, camera_footprint);
    tcase_add_test(tc, sweep_widths);
    tcase_add_test(tc, spacing_modes);
    tcase_add_test(tc, spacing_delivers_pod);
    suite_add_tcase(s, tc);
    return s;
}
