/* SPDX-License-Identifier: MIT
 * detect.c — search theory for the planners (see detect.h; formulas from
 * PLANNING-NOTES §2 and §3). This file owns the numbers that turn a sensor and an
 * object into a lane spacing: the sweep width W, the three detection laws POD(C) with
 * C = W / S (Koopman 1946; Frost, *Theory of Search*, USCG 1996) and their exact
 * inverses, cumulative POD over independent looks, the side-scan ping-rate speed limit
 * and the camera footprint. Everything is a pure function of its arguments.
 *
 * Bad input never produces NaN or a negative width: a non-positive coverage, pod,
 * range or altitude gives the "nothing" answer (0), and an unknown law is treated as
 * the exponential one, the conservative planning default. */
#include "detect.h"

#include <math.h>

#define D2R (M_PI / 180.0)

/* √π / 2: the inverse-cube law is POD = erf(a C) (Koopman; PLANNING-NOTES §2). */
#define ERF_A 0.88622692545275801365

double det_pod(msn_pod_law law, double C)
{
    if (!(C > 0)) /* also NaN: no effort, no detection */
        return 0;
    switch (law) {
    case MSN_LAW_INVERSE_CUBE:
        return erf(ERF_A * C);
    case MSN_LAW_DEFINITE:
        return C < 1 ? C : 1;
    case MSN_LAW_EXPONENTIAL:
    default:
        return -expm1(-C); /* 1 − e^{−C}, exact for small C */
    }
}

/* Inverse of erf(a C) = pod by bisection on [0, 8]: 8 suffices for every pod < 1 in
 * double (erfc(8 a) ≈ 1e-23 < 2^-53). Near 1 it compares erfc against 1 − pod (exact
 * there by Sterbenz), which keeps the answer accurate where erf saturates. Runs until
 * the bracket cannot shrink any more, i.e. to full double precision (well under the
 * 1e-12 the planners need), in at most ~60 steps. */
static double erf_coverage(double pod)
{
    double lo = 0, hi = 8;
    int upper = pod > 0.5;
    double q = 1 - pod;
    for (int k = 0; k < 200; k++) {
        double mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi)
            break;
        int below = upper ? erfc(ERF_A * mid) > q : erf(ERF_A * mid) < pod;
        if (below)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

double det_coverage_for_pod(msn_pod_law law, double pod)
{
    if (!(pod > 0))
        return 0;
    if (law == MSN_LAW_DEFINITE)
        return pod < 1 ? pod : 1; /* POD = 1 needs S ≤ W, i.e. C = 1 */
    if (pod >= 1)
        return INFINITY; /* the smooth laws only approach 1 */
    if (law == MSN_LAW_INVERSE_CUBE)
        return erf_coverage(pod);
    return -log1p(-pod); /* −ln(1 − pod) */
}

double det_cumulative(const double *pods, int n)
{
    if (!pods || n <= 0)
        return 0;
    double miss = 1;
    for (int i = 0; i < n; i++) {
        double p = pods[i];
        if (!(p > 0))
            continue;
        if (p >= 1)
            return 1;
        miss *= 1 - p;
    }
    return 1 - miss;
}

/* A FOV outside (0°, 180°) has no finite footprint; treated as no image. */
static double footprint(double h, double fov_deg)
{
    if (!(h > 0) || !(fov_deg > 0) || !(fov_deg < 180))
        return 0;
    return 2 * h * tan(0.5 * fov_deg * D2R); /* w_c = 2h tan(FOV/2), §3 */
}

double det_sweep_width(const msn_requirements *r, const msn_object *o)
{
    if (!r)
        return 0;
    double W = 0;
    switch (r->sensor) {
    case MSN_SIDESCAN: {
        /* Usable swath [g/2, R] each side (PLANNING-NOTES §3); under the definite-range
         * law with p_d = 1 inside it, W = 2R − g. A negative gap cannot widen it. */
        double g = r->nadir_gap_m > 0 ? r->nadir_gap_m : 0;
        W = 2 * r->range_m - g;
        break;
    }
    case MSN_CAMERA: /* the across-track footprint at survey altitude */
        W = footprint(r->altitude_m, r->camera_fov_deg[0]);
        break;
    case MSN_MAGNETOMETER:
        W = 2 * r->range_m;
        break;
    }
    double k = o ? o->detectability : 1;
    W *= k;
    return W > 0 ? W : 0; /* also catches NaN */
}

double det_spacing(const msn_requirements *r, double W)
{
    if (!r || !(W > 0))
        return DET_MIN_SPACING_M;
    /* Spacing from the law: C = W / S ⇒ S = W / C(pod). pod ≤ 0 needs no coverage
     * (C = 0), so only the geometric limit below applies. */
    double C = det_coverage_for_pod(r->law, r->pod);
    double S = C > 0 ? W / C : INFINITY;
    /* Geometric limit: lanes no farther apart than the sensor's swath less the
     * requested overlap. The swath is the sensor geometry alone (no object
     * detectability), W_geom of detect.h: a hard-to-see object narrows W, not the
     * image. With detectability 1 it is the W passed in. */
    double Wg = det_sweep_width(r, NULL);
    if (!(Wg > 0))
        Wg = W; /* geometry unknown to r: fall back to the caller's width */
    double ov = r->overlap;
    if (!(ov > 0))
        ov = 0;
    if (ov > 1)
        ov = 1;
    double Sg = Wg * (1 - ov);
    if (Sg < S)
        S = Sg;
    /* Cross-track navigation error e on each of two adjacent lanes can open the gap
     * between their swaths by 2e, so plan 2e closer (the S_A/S_B/S_C modes of
     * PLANNING-NOTES §3 all subtract it). */
    double e = r->margin_m > 0 ? r->margin_m : 0;
    S -= 2 * e;
    return S > DET_MIN_SPACING_M ? S : DET_MIN_SPACING_M;
}

double det_ping_speed_limit(double range_m, double length_m, int n_pings, double c_mps)
{
    /* The ping period is at least the two-way travel time 2R / c, so n pings on ℓ
     * metres of track take n·2R/c seconds: v ≤ ℓ c / (2 R n) (PLANNING-NOTES §3). */
    if (n_pings <= 0 || !(range_m > 0))
        return INFINITY; /* no pings required, or no range: no limit */
    if (!(length_m > 0) || !(c_mps > 0))
        return 0; /* nothing to ensonify: no speed qualifies */
    return length_m * c_mps / (2 * range_m * n_pings);
}

void det_camera_footprint(double altitude_m, const double fov_deg[2], double *across_m,
                          double *along_m)
{
    double a = fov_deg ? footprint(altitude_m, fov_deg[0]) : 0;
    double b = fov_deg ? footprint(altitude_m, fov_deg[1]) : 0;
    if (across_m)
        *across_m = a;
    if (along_m)
        *along_m = b;
}

double det_lateral_range(msn_pod_law law, double R, double g, double x)
{
    x = fabs(x);
    if (x < 0.5 * g || x > R)
        return 0;
    double W = 2 * R - g;
    switch (law) {
    case MSN_LAW_DEFINITE: return 1;
    case MSN_LAW_EXPONENTIAL: return 1 - exp(-1.0);
    case MSN_LAW_INVERSE_CUBE: return 1 - exp(-W * W / (4 * M_PI * x * x));
    }
    return 0;
}

double det_sidescan_range(double R, double g, double d)
{
    double r = 0.5 * g + (d > 0 ? d : 0) * (R - 0.5 * g);
    return r < R ? r : R;
}

double det_pod_sidescan(msn_pod_law law, double R, double g, double S, double d)
{
    if (!(S > 0) || !(R > 0))
        return 0;
    R = det_sidescan_range(R, g, d);
    /* midpoint rule over the object's offset u in [0, S); lanes beyond R cannot see it */
    const int N = 512;
    int K = (int)ceil(R / S) + 1;
    double acc = 0;
    for (int i = 0; i < N; i++) {
        double u = (i + 0.5) * S / N, miss = 1;
        for (int k = -K; k <= K; k++)
            miss *= 1 - det_lateral_range(law, R, g, u + k * S);
        acc += 1 - miss;
    }
    return acc / N;
}

double det_spacing_sidescan(const msn_requirements *r, double d)
{
    double R = r->range_m, g = r->nadir_gap_m > 0 ? r->nadir_gap_m : 0;
    double e = r->margin_m > 0 ? r->margin_m : 0, ov = r->overlap > 0 ? fmin(r->overlap, 1) : 0;
    double cap = fmin(R - 0.5 * g, (2 * R - g) * (1 - ov));
    if (!(cap > DET_MIN_SPACING_M))
        return DET_MIN_SPACING_M;
    double S;
    if (det_pod_sidescan(r->law, R, g, cap, d) >= r->pod) {
        S = cap;
    } else {
        /* pod falls as the lanes spread: bisect for the widest spacing that meets it */
        double lo = DET_MIN_SPACING_M, hi = cap;
        if (det_pod_sidescan(r->law, R, g, lo, d) < r->pod)
            return DET_MIN_SPACING_M; /* unreachable: a very weak object or pod → 1 */
        for (int it = 0; it < 50; it++) {
            double mid = 0.5 * (lo + hi);
            if (det_pod_sidescan(r->law, R, g, mid, d) >= r->pod)
                lo = mid;
            else
                hi = mid;
        }
        S = lo;
    }
    S -= 2 * e;
    return S > DET_MIN_SPACING_M ? S : DET_MIN_SPACING_M;
}
