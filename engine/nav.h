/* SPDX-License-Identifier: MIT
 * nav.h — a vehicle's navigation estimate (seed 000 §2.4.2, Figs. 2.15–2.16; MM-4-3):
 * dead reckoning from a DVL and a heading reference with bias, random walk and noise,
 * a depth sensor, GNSS fixes at the surface and acoustic position fixes (bottom
 * beacons, or the leader / RHAB buoy relayed over the acoustic link), fused by a
 * Kalman filter on the horizontal position. Controllers act on this estimate, not on
 * the truth; the difference is the navigation error the run reports.
 *
 * The DVL measures velocity over the ground while it has bottom lock (altitude within
 * its range); above that it tracks the water, so an unknown current becomes drift. The
 * optional model aid (the "model-aided navigation" seed 001 aims at) replaces a lost
 * bottom lock by the vehicle model's speed through the water plus the current the
 * filter has learned, instead of trusting water-track alone.
 *
 * Ownership: plain structs in caller storage; deterministic for a seed. */
#ifndef SHOAL_ENGINE_NAV_H
#define SHOAL_ENGINE_NAV_H

#include "rng.h"
#include "shl.h"

/* the RHAB buoy's USBL fixes: at most one per vehicle this often (group runs, and the
 * plan's prediction of them: navplan.h) */
#define NAV_USBL_FIX_S 120.0
#define NAV_NORMALS 8 /* a multiple of RNG_NORMALS_LANES */

typedef struct nav_def {
    double dvl_bias_sigma_mps;  /* per-axis constant bias, drawn per run */
    double dvl_noise_mps;       /* white noise per sample */
    double dvl_range_m;         /* bottom-lock altitude */
    double heading_bias_sigma_rad;
    double heading_rw_rad_sqrt_s; /* random walk of the heading error */
    double heading_noise_rad;
    double depth_noise_m;
    double gnss_sigma_m;        /* surface fix */
    double acoustic_sigma_m;    /* acoustic fix, before the source's own error */
    int model_aided;
    uint64_t seed;
} nav_def;

typedef struct nav_state {
    double x, y, z;             /* estimate, NED m */
    double P;                   /* horizontal position variance, m² (isotropic) */
    double cur_n, cur_e;        /* current learned from fixes (model aid) */
    double bias_u, bias_v, bias_psi;
    double psi_err;             /* present heading error (bias + walk) */
    int bottom_lock;
    double last_fix_t;
    double t;
    long fixes;
    rng rng;
    /* the stream's next normals, drawn NAV_NORMALS at a time (rng_normals); the
     * filter takes them in the stream's order, so the values do not depend on when
     * the block was drawn */
    double normals[NAV_NORMALS];
    int normals_used;
} nav_state;

/** A REMUS-class suite with a DVL-aided heading reference: DVL bias 0.3 % of 1.5 m/s,
 *  0.01 m/s noise, 30 m lock; heading bias 0.2°, walk 0.002°/√s (0.12°/√h); depth 0.05 m; GNSS 3 m;
 *  acoustic 2 m. */
nav_def nav_def_default(void);

/** Starts an estimate at the true position (a GNSS fix at launch). */
shl_code nav_init(nav_state *s, const nav_def *d, double x, double y, double z, shl_err *e);

/** Dead reckoning over dt: the vehicle's true velocity over the ground (vn, ve) and
 *  through the water (wn, we), its true heading psi and altitude (NAN = unknown). */
void nav_predict(const nav_def *d, nav_state *s, double vn, double ve, double wn, double we,
                 double psi, double altitude_m, double z_true, double dt);

/** nav_predict with cos ψ and sin ψ given: a caller that has them for the step already
 *  (the group loop shares one sincos of the heading between navigation and sensing)
 *  passes them instead of having them computed again; the result is the same. */
void nav_predict_cs(const nav_def *d, nav_state *s, double vn, double ve, double wn, double we,
                    double psi, double cos_psi, double sin_psi, double altitude_m, double z_true, double dt);

/** A position fix from truth (x, y) with noise sigma (m); updates the filter and, with
 *  the model aid, the learned current. */
void nav_fix(const nav_def *d, nav_state *s, double x_true, double y_true, double sigma_m);

/** Horizontal error of the estimate against truth, m. */
double nav_error(const nav_state *s, double x_true, double y_true);

#endif
