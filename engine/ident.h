/* SPDX-License-Identifier: MIT
 * ident.h — identification of the model's missing coefficients from trials, after seed
 * 001 §5.2: the yaw step response as a first-order process model r/δ = K/(Ts+1) with an
 * optional input delay and rate bias (§5.2.1), the relay-feedback limit cycle in pitch
 * or depth that gives the pitch damping through the describing function (§5.2.2, eqs.
 * 47–48), the tow test that gives X_u and X_|u|u (§5.2.3, eq. 49), the added masses of
 * the equivalent prolate ellipsoid (§3.1.2), and a replay of a logged trial through a
 * vehicle model to validate it against the logged track.
 *
 * Logs are plain arrays of n samples with strictly increasing time; every function
 * checks them (finite values, sorted time, no gap longer than 5× the median step,
 * enough samples, an input that moves) and names the offending column in shl_err.
 * SI units and radians throughout.
 *
 * Ownership: the caller allocates every input array, every output struct and the
 * buffers for fitted or simulated series (yhat, xhat, …). The time check takes one
 * scratch copy of the steps (for their median), idn_fit_yaw one block of 8 n doubles
 * and idn_fit_surge one copy of the speeds, each freed before the call returns
 * (SHL_ENOMEM when it cannot be had); no loop over samples allocates. No I/O, no
 * globals. */
#ifndef SHOAL_ENGINE_IDENT_H
#define SHOAL_ENGINE_IDENT_H

#include <stddef.h>

#include "shl.h"
#include "vehicle.h"

#define IDN_MAX_SAMPLES 2000000 /* longer logs are refused (SHL_ERANGE) */
#define IDN_YAW_MIN_SAMPLES 50
#define IDN_RELAY_MIN_SAMPLES 50
#define IDN_SURGE_MIN_SAMPLES 3
#define IDN_VALID_MIN_SAMPLES 2

/* ---- yaw: first-order Nomoto with delay (seed 001 §5.2.1, eq. 46) ---------------- */

typedef struct idn_yaw_opts {
    double max_delay_s; /* τ searched in [0, max_delay_s]; 0 = no delay */
    int fit_bias;       /* 1: fit a constant yaw-rate bias b (current, trim, prop torque) */
    int max_iter;       /* Levenberg–Marquardt iterations; 0 = 50 */
} idn_yaw_opts;

typedef struct idn_yaw_fit {
    double K;           /* steady-state gain, (rad/s)/rad = 1/s */
    double T;           /* time constant, s */
    double tau;         /* input delay, s */
    double bias;        /* yaw-rate bias b, rad/s (0 when not fitted) */
    double y0;          /* initial filter state used for ŷ (r̂(t0) − b), rad/s */
    double fit_percent; /* 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖), the NRMSE fit of process-model tools */
    double rms;         /* residual rms, rad/s */
    size_t n_used;      /* samples in the fit */
    int n_steps;        /* rudder steps seen in delta_r */
    int iterations;     /* LM iterations taken */
    int from_heading;   /* 1: r was differentiated from psi */
} idn_yaw_fit;

/** Default options: no delay, bias fitted, 50 iterations. */
idn_yaw_opts idn_yaw_opts_default(void);

/** Fits r(t) ≈ b + x(t), T ẋ = −x + K δ_r(t − τ), to the log t[n], delta_r[n] and
 *  either r[n] (rad/s) or, when r is NULL, heading psi[n] (rad; unwrapped and
 *  differentiated here). An ARX regression on the discretised model gives the start,
 *  Levenberg–Marquardt on the simulated output (exact discretisation for each step,
 *  input linear between samples) refines it. opts may be NULL (defaults). */
shl_code idn_fit_yaw(const double *t, const double *delta_r, const double *r,
                     const double *psi, size_t n, const idn_yaw_opts *opts, idn_yaw_fit *out,
                     shl_err *e);

/** The fitted model's yaw rate r̂ at t[n] for input delta_r[n] into yhat[n] (caller's
 *  buffer), from the fit's initial state f->y0. */
shl_code idn_yaw_simulate(const idn_yaw_fit *f, const double *t, const double *delta_r,
                          size_t n, double *yhat, shl_err *e);

/* ---- pitch/depth relay feedback (seed 001 §5.2.2, eqs. 34, 35, 47, 48) ----------- */

typedef enum idn_relay_output {
    IDN_RELAY_PITCH = 0, /* y is pitch θ, rad */
    IDN_RELAY_DEPTH      /* y is depth z, m (positive down) */
} idn_relay_output;

/** The known parts of the simplified pitch model of seed 001 eq. 34,
 *  θ/δs = b / (J s² + D s + k), and eq. 35, z/θ = −u/s; D = −M_q is what the test finds. */
typedef struct idn_pitch_model {
    double J; /* I_yy − M_q̇, kg·m² */
    double k; /* restoring stiffness z_g W − z_b B (BG_z W when W = B), N·m/rad */
    double b; /* stern-plane moment per rad at the trial speed (M_uuδs u²), N·m/rad; the
               * magnitude — the sign of the plane convention does not matter here */
    double u; /* trial speed, m/s (needed for IDN_RELAY_DEPTH) */
} idn_pitch_model;

typedef struct idn_relay_fit {
    double d;             /* relay amplitude, half the distance between the input levels, rad */
    double input_bias;    /* mid level of the relay, rad */
    double period_s;      /* mean limit-cycle period over the cycles used */
    double omega_u;       /* 2π / period, rad/s */
    double a;             /* output amplitude, half the mean peak-to-peak (rad or m) */
    double N_a;           /* describing function 4d / (πa) (eq. 47) */
    double Ku;            /* ultimate gain: the loop gain at the limit cycle, = N(a) */
    double D;             /* pitch damping −M_q, N·m·s/rad (from eqs. 47–48) */
    double M_q;           /* −D, Fossen's sign (negative when damped) */
    double N_h;           /* |δ₁| / |y₁|: the loop gain from the measured first harmonics
                           * of input and output over the cycles used (no square-wave or
                           * peak assumption; averages the sensor noise out) */
    double D_h, M_q_h;    /* the damping from N_h in place of N(a); NAN when inconsistent */
    double omega_model;   /* √(k/J): where eq. 48's phase condition puts ω_u for depth */
    double period_spread; /* cycle-to-cycle std of the period over its mean */
    double amp_spread;    /* cycle-to-cycle std of the amplitude over its mean */
    double t_first_s;     /* start of the first cycle used */
    int n_switches;       /* relay switchings seen in the whole log */
    int n_cycles;         /* full cycles used */
} idn_relay_fit;

/** Detects the limit cycle of a relay trial t[n], delta_s[n], y[n]: the switching
 *  times of delta_s (crossings of its mid level), cycles from one upward switch to the
 *  next, skipping those starting before t[0] + settle_s and always the first two, and
 *  the output's amplitude per cycle; then D = −M_q from the magnitude condition
 *  |G(jω_u)| N(a) = 1 with model's J, k, b (and u for depth). Needs at least 3 full
 *  cycles after the transient. */
shl_code idn_fit_relay(const double *t, const double *delta_s, const double *y, size_t n,
                       idn_relay_output output, double settle_s,
                       const idn_pitch_model *model, idn_relay_fit *out, shl_err *e);

/* ---- surge tow test (seed 001 §5.2.3, eq. 49) -------------------------------------- */

typedef struct idn_surge_fit {
    double c0, c1, c2;    /* F = c0 + c1 u + c2 u|u|, N */
    double X_u;           /* −c1, N·s/m (negative for a damped hull) */
    double X_uu;          /* X_|u|u = −c2, N·s²/m² */
    double r2;            /* coefficient of determination */
    double rms;           /* residual rms, N */
    int n_speeds;         /* distinct speeds (more than 1 % of the largest apart) */
    size_t n_used;
} idn_surge_fit;

/** Least-squares fit of the tow force F[n] (N, = the resistance) against speed u[n]
 *  (m/s). Needs 3 distinct speeds. */
shl_code idn_fit_surge(const double *u, const double *F, size_t n, idn_surge_fit *out,
                       shl_err *e);

/* ---- geometry: equivalent prolate ellipsoid (seed 001 §3.1.2, eqs. 10–15) --------- */

typedef struct idn_geometry {
    double a, b, ecc;          /* ellipsoid semi-axes (m) and eccentricity */
    double k1, k2, kprime;     /* Lamb's k-factors */
    double m_e, I_e;           /* ellipsoid mass ρ 4/3 π a b² and inertia m_e (a² + b²)/5 */
    double X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot; /* Fossen's signs, kg / kg·m² */
    double Ixx, Iyy, Izz;      /* rigid body, solid cylinder of mass_kg, kg·m² */
    double displaced_kg;       /* ρ π r² L of the cylinder */
} idn_geometry;

/** Added masses of the ellipsoid with the volume and transverse inertia of a solid
 *  cylinder of length_m × diameter_m (veh_equivalent_ellipsoid), rigid-body inertias
 *  of that cylinder with mass_kg. */
shl_code idn_geometry_from_hull(double length_m, double diameter_m, double mass_kg,
                                double rho_kgm3, idn_geometry *out, shl_err *e);

/* ---- validation replay ------------------------------------------------------------- */

/** A logged trial: n samples of time, shaft rpm, rudder and stern angles (rad, the
 *  vehicle convention) and the measured track x, y (NED m, e.g. GPS converted by the
 *  caller); the initial state from the log. */
typedef struct idn_trial {
    const double *t, *rpm, *delta_r, *delta_s, *x, *y;
    size_t n;
    double x0, y0, z0;   /* m, NED */
    double psi0;         /* heading, rad */
    double u0;           /* surge speed through the water, m/s */
    /* the rest of the initial state, where the log has it (0 otherwise): a replay that
     * starts mid-trial needs the turn and heel the vehicle already had */
    double phi0, theta0;               /* rad */
    double v0, w0, p0, q0, r0;         /* through the water (m/s) and body rates (rad/s) */
} idn_trial;

typedef struct idn_validation {
    double mean_err_m, std_err_m, max_err_m, final_err_m; /* horizontal position error */
    size_t n_used;
    long n_steps; /* internal model steps taken */
} idn_validation;

/** Flies model open loop through the trial's inputs (linearly interpolated, fixed
 *  internal step dt_s, 0 = 0.02 s) in a uniform current (north, east m/s) and compares
 *  the track with the logged one. xhat, yhat (caller's, n each) receive the simulated
 *  track at the log times; either may be NULL. */
shl_code idn_validate(const veh_model *model, const idn_trial *trial, double current_n,
                      double current_e, double dt_s, double *xhat, double *yhat,
                      idn_validation *out, shl_err *e);

/* ---- grey-box: the 6-DOF coefficients themselves -------------------------------------- */

#define IDN_GB_MAX 4

typedef struct idn_greybox_fit {
    int n;                          /* coefficients fitted */
    char name[IDN_GB_MAX][24];
    double start[IDN_GB_MAX];       /* the file's values */
    double value[IDN_GB_MAX];       /* fitted */
    double rms_start, rms;          /* yaw-rate residual of the replay, rad/s */
    double fit_percent;             /* NRMSE fit of the replayed yaw rate, % */
    int evaluations;                /* replays flown */
} idn_greybox_fit;

/** Grey-box fit (seed 001 §5 carried to the full model): adjusts the named coefficients
 *  of base's vehicle (1..IDN_GB_MAX of its SNAME coefficients, e.g. N_ur and N_uudr) so
 *  that the open-loop replay of trial, flown as idn_validate flies it, follows the
 *  logged yaw rate r_log[n] — output error, Nelder–Mead over the logarithm of each
 *  coefficient's scale, within ×0.1..×10 of the file's value. Unlike the Nomoto fit,
 *  the sway coupling stays where the file models it, so the values belong in the file.
 *  scratch is the caller's veh_model the candidates are built in; one veh_def and one
 *  series buffer are allocated per call. SHL_EINVAL "names" for a coefficient the file
 *  does not have. */
shl_code idn_fit_greybox(const veh_model *base, const idn_trial *trial, double current_n, double current_e,
                         const char *const *names, int n_names, const double *r_log, veh_model *scratch,
                         idn_greybox_fit *out, shl_err *e);

#endif
