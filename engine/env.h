/* SPDX-License-Identifier: MIT
 * env.h — the external environment of seed 000 block MM-4-14: water density, a current
 * that is uniform or layered in depth, wind waves, and the sea floor. All in the NED
 * frame of the mission origin, SI units, radians.
 *
 * Waves are a long-crested sea of linear (Airy) components: a JONSWAP spectrum (from Hs
 * and Tp, or from wind speed and fetch; Hasselmann et al. 1973, in the form of
 * DNV-RP-C205 (2010) §3.5.5) is cut into ENV_WAVE_N frequency bins over 0.5…3 ω_p; each
 * bin gives one component at a seeded frequency inside the bin, with amplitude
 * a_i = √(2 S(ω_i) Δω) (scaled so Σ a_i²/2 = Hs²/16 exactly) and a seeded phase ε_i. A
 * component's wavenumber follows the dispersion relation ω² = g k tanh(k h) with h the
 * sea-floor depth at set-up (deep water, ω² = g k, without a floor), so its phase
 * θ_i = ω_i t − k_i (x cos β + y sin β) + ε_i differs from place to place and two
 * vehicles apart see different waves. Orbital velocities decay with depth as e^{−k z}
 * (cosh/sinh profiles in finite depth), and the acceleration a vehicle meets is the exact
 * time derivative of that velocity along its path, so it does not depend on the step.
 * The sea is ramped in over its first 5 T_p so vehicles start in calm water. Everything
 * is precomputed by env_init into fixed arrays; a step only advances the time.
 * (Seed 001 §6.1's second-order filter driven by white noise was the model before: its
 * rate passed the noise straight into the current acceleration, and it had no space.)
 *
 * Ownership: env is a plain struct in caller storage; nothing allocates. */
#ifndef SHOAL_ENGINE_ENV_H
#define SHOAL_ENGINE_ENV_H

#include <stdint.h>

#include "shl.h"

#define ENV_MAX_LAYERS 16
#define ENV_WAVE_N 64 /* wave components; 64 bins of 0.039 ω_p over 0.5…3 ω_p (with 32 the
                       * 100 m correlation scatters ±0.1 about the spectrum's, with 64 ±0.03) */

/** Current at one depth: speed over ground and the direction it flows TOWARD
 *  (radians from north, clockwise). Between layers the NED velocity is interpolated
 *  linearly in depth; above the first and below the last it is held constant. */
typedef struct env_layer {
    double depth_m;
    double speed_mps;
    double toward_rad;
} env_layer;

typedef struct env_def {
    double rho_kgm3;  /* water density; 1025 when not set */
    double gravity;   /* m/s²; 9.81 */
    double floor_m;   /* depth of the sea floor; 0 or less means none (deep water) */
    int n_layers;     /* 0 = still water */
    env_layer layers[ENV_MAX_LAYERS];
    double wave_hs_m; /* significant wave height; 0 = no waves */
    double wave_tp_s; /* peak period */
    double wave_toward_rad; /* direction the waves travel toward */
    uint64_t seed;
} env_def;

typedef struct env {
    env_def def;
    /* precomputed current as NED components per layer */
    double layer_n[ENV_MAX_LAYERS], layer_e[ENV_MAX_LAYERS];
    /* wave components, fixed at set-up: amplitude m, frequency rad/s, wavenumber 1/m,
     * phase rad; the water depth the profiles use (0: deep water) */
    int n_waves;
    double wa[ENV_WAVE_N], ww[ENV_WAVE_N], wk[ENV_WAVE_N], wph[ENV_WAVE_N];
    double wave_depth_m;
    double cos_b, sin_b; /* wave direction */
    double t_s;          /* time of the wave field, advanced by env_step */
    double ramp_s;       /* the sea is ramped in over its first 5 T_p (env.c) */
    double dt_s;
} env;

/** A still, deep, wave-free sea of density 1025 kg/m³. */
env_def env_def_default(void);

/** Validates def and prepares e for steps of dt_s. SHL_EINVAL names the field. */
shl_code env_init(env *e, const env_def *def, double dt_s, shl_err *err);

/** Advances the wave field's time by one dt (call once per simulation step). */
void env_step(env *e);

/** Water velocity (current + wave orbital) in NED at the point p_ned (x north, y east,
 *  z depth), t_off_s after the env's present time (an RK stage inside the step), and its
 *  rate of change as seen by a point moving with NED velocity pdot_ned:
 *  ∂v/∂t + (∇v) ṗ, exact for the wave components and the layer shear. pdot_ned may be
 *  NULL for a fixed point. */
void env_water_velocity(const env *e, double t_off_s, const double p_ned[3],
                        const double pdot_ned[3], double v_ned[3], double a_ned[3]);

/** Wave elevation at the surface above (x, y) at the present time, m (positive up). */
double env_wave_elevation(const env *e, double x_m, double y_m);

/** The wave components' part of the elevation variance, Σ a_i²/2 = m0, m² (Hs²/16). */
double env_wave_m0(const env *e);

/** Correlation of the surface elevation between two points dx, dy apart that the
 *  component set implies, Σ a_i² cos(k_i (dx cos β + dy sin β)) / Σ a_i² — what a long
 *  record measures. */
double env_wave_correlation(const env *e, double dx_m, double dy_m);

/** JONSWAP spectral density S(ω) for Hs, Tp with peak enhancement γ = 3.3, m²·s. */
double env_jonswap(double hs_m, double tp_s, double omega);

/** Hs and Tp of a fetch-limited JONSWAP sea from wind speed at 10 m and fetch
 *  (Hasselmann et al. 1973 growth laws, as seed 001 eq. 51 parametrises it). */
void env_jonswap_from_wind(double u10_mps, double fetch_m, double *hs_m, double *tp_s);

#endif
