/* SPDX-License-Identifier: MIT
 * detect.h — search theory for the planners (PLANNING-NOTES §2–3): sweep width of a
 * sensor for an object, coverage factor, the three standard detection laws that turn a
 * coverage factor into a probability of detection, the spacing that meets a required
 * pod, cumulative pod over looks, the side-scan ping-rate speed limit and the camera
 * footprint. Units SI. No I/O, no allocation. */
#ifndef SHOAL_ENGINE_DETECT_H
#define SHOAL_ENGINE_DETECT_H

#include "mission.h"

/** POD of parallel lanes at coverage factor C = W / S under a law:
 *    exponential (random search, Koopman): 1 − e^{−C}
 *    inverse cube (parallel sweep):        erf(√π C / 2)
 *    definite range (cookie cutter):       min(1, C) */
double det_pod(msn_pod_law law, double C);

/** The coverage factor a law needs for a POD in (0, 1); definite range gives C = pod. */
double det_coverage_for_pod(msn_pod_law law, double pod);

/** 1 − Π (1 − pod_i): independent looks. */
double det_cumulative(const double *pods, int n);

/** Sweep width W of the mission's sensor for an object: side-scan W = 2R − g (the usable
 *  swath, g the nadir gap), camera W = 2 h tan(FOV_across / 2) at altitude h,
 *  magnetometer W = 2 × range; times the object's detectability. */
double det_sweep_width(const msn_requirements *r, const msn_object *o);

/* Narrowest lane spacing det_spacing returns. A requirement that cannot be met (pod → 1
 * under the exponential or erf law needs C → ∞, or the margin eats the whole swath)
 * would otherwise give S ≤ 0 and an unbounded number of lanes; 1 m keeps the lane
 * generator finite and is far below any real AUV swath, so a caller can recognise it
 * as "requirement not achievable" (S ≤ DET_MIN_SPACING_M). */
#define DET_MIN_SPACING_M 1.0

/** Lane spacing for the requirement: S = W / C(pod), no wider than the geometric swath
 *  less overlap (W_geom (1 − overlap)) and less twice the navigation margin. */
double det_spacing(const msn_requirements *r, double W);

/** Side-scan lateral range curve: the probability of detecting an object on one pass
 *  at lateral range x, for a sonar of range R and nadir gap g under a law (definite:
 *  1 inside the swath; exponential: 1 − e^{−1}, one unit of coverage per pass; inverse
 *  cube: 1 − exp(−W²/(4π x²)), W = 2R − g), 0 outside g/2 ≤ |x| ≤ R. The sensors of
 *  the group simulation detect by this same curve. */
double det_lateral_range(msn_pod_law law, double R, double g, double x);

/** The range at which a sonar set to R detects an object of detectability d: the usable
 *  swath per side scales with d (a weaker echo is lost sooner), g/2 + d (R − g/2),
 *  never beyond R. With det_lateral_range this is how detectability "multiplies the
 *  sweep width" (mission.h) for a side-scan. */
double det_sidescan_range(double R, double g, double detectability);

/** POD of parallel side-scan lanes S apart from that curve, averaged over where the
 *  object lies between lanes: the mean over u of 1 − Π_k (1 − p(u + kS)) with the
 *  curve at the object's range (det_sidescan_range). Unlike det_pod it knows the swath
 *  ends and has a nadir gap, so what it predicts is what the sonar delivers. */
double det_pod_sidescan(msn_pod_law law, double R, double g, double S, double detectability);

/** The widest side-scan spacing whose det_pod_sidescan meets r->pod for an object of
 *  the given detectability, no wider than complete single coverage allows (R − g/2:
 *  every nadir gap inside a neighbour's swath) nor than W (1 − overlap), less twice the
 *  navigation margin. */
double det_spacing_sidescan(const msn_requirements *r, double detectability);

/** Highest speed that still puts n pings on an object of along-track length ℓ at range
 *  R with sound speed c: v ≤ ℓ c / (2 R n). */
double det_ping_speed_limit(double range_m, double length_m, int n_pings, double c_mps);

/** Camera footprint (across, along) at altitude h for a FOV in degrees. */
void det_camera_footprint(double altitude_m, const double fov_deg[2], double *across_m,
                          double *along_m);

#endif
