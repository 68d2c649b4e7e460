/* SPDX-License-Identifier: MIT
 * vehicle.h — the 6-DOF AUV as a control object (seed 000 §2.3, blocks MM-4-9…12;
 * seed 001 §3): hull, added mass, damping, restoring forces, propeller and motor,
 * tail fins, and the fixed-step RK4 integration of
 *
 *     M ν̇_r + C(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ,   ν_r = ν − ν_c,   η̇ = J(η) ν
 *
 * (seed 001 eq. 7; seed 000 eq. 2.1 is the same law). Frames: η = [x y z φ θ ψ] in NED
 * at the mission origin, ν = [u v w p q r] in body axes (x forward, y starboard, z
 * down) about the body origin CO, which every vehicle file puts at the centre of
 * buoyancy. Units SI, angles radians.
 *
 * Sign convention (seed 000 §2.3.7.3): a positive rudder angle δr turns the vehicle to
 * starboard (r > 0) and a positive stern-plane angle δs pitches the nose down. Seed
 * 000 reaches this with a negative drive gain (δ = K u, K < 0: u < 0 gives δ > 0);
 * Shoal keeps the angles in this convention and lets a vehicle file give K.
 *
 * Life cycle: fill a veh_def (veh_def_parse in vfile.h, or by hand from
 * veh_def_default), build a veh_model with veh_model_init — it validates the def and
 * precomputes M⁻¹, foil tables and coefficient terms — then step veh_state values with
 * veh_step. Everything lives in caller storage; nothing here allocates, so the step
 * loop never does. A veh_model is read-only after init and may be shared. */
#ifndef SHOAL_ENGINE_VEHICLE_H
#define SHOAL_ENGINE_VEHICLE_H

#include <stdint.h>

#include "env.h"
#include "shl.h"

#define VEH_MAX_FINS 8
#define VEH_MAX_COEFS 64
#define VEH_MAX_TABLE 64 /* points of a user C_L/C_D table */
#define VEH_FOIL_N 1441  /* precomputed foil table: |α| from 0 to π in 0.125° steps */
#define VEH_POLY_N 6
#define VEH_MAX_STRIPS 64

enum { VEH_RUDDER = 0, VEH_STERN = 1, VEH_N_CHANNELS = 2 };

typedef enum veh_fin_model {
    VEH_FIN_WING = 0,  /* hydrodynamic wing with incidence from v + ω × r (seed 000) */
    VEH_FIN_DEFLECTION /* force from deflection only, ∝ C_Lδ δ (Fossen's remus100) */
} veh_fin_model;

/** One control surface. Its force acts at pos_m; normal_b is the unit body axis the
 *  lift acts along (rudder +y, stern plane +z); a positive deflection pushes the fin
 *  toward −normal_b, which with the fin aft of CO gives the convention above. */
typedef struct veh_fin_def {
    char name[32];
    int channel; /* VEH_RUDDER or VEH_STERN */
    veh_fin_model model;
    double pos_m[3];
    double normal_b[3];
    double area_m2;
    /* wing: thin-foil lift slope, stall and drag polar, blended to a flat plate past
     * stall; or an explicit table when n_table > 0 (α ≥ 0 only: C_L odd, C_D even) */
    double cl_alpha;     /* per rad */
    double stall_rad;    /* angle where the flat-plate model takes over */
    double cd0;          /* profile drag */
    double aspect_ratio; /* effective, for induced drag */
    double oswald;       /* span efficiency */
    int n_table;
    double table_alpha_rad[VEH_MAX_TABLE], table_cl[VEH_MAX_TABLE], table_cd[VEH_MAX_TABLE];
    /* deflection model */
    double cl_delta; /* per rad */
} veh_fin_def;

/** The drive of one channel (rudder or stern plane). */
typedef struct veh_drive_def {
    double max_rad;    /* saturation */
    double rate_radps; /* rate limit, 0 = none */
    double tau_s;      /* first-order servo lag, 0 = none (seed 000: transient neglected) */
    double gain_rad;   /* K in δ = K u for a command u ∈ [−1, 1] (seed 000: K < 0) */
} veh_drive_def;

typedef enum veh_prop_model {
    VEH_PROP_NONE = 0,
    VEH_PROP_KTKQ,      /* seed 000 eqs. 2.21–2.24: K_T(J), K_Q(J), and K_T'(1/J) for |J| > 1 */
    VEH_PROP_SIMPLE,    /* seed 001 eq. 24: T = ρ D⁴ K_T |n| n */
    VEH_PROP_WAGENINGEN /* Fossen remus100: K_T, K_Q linear in J between 0 and J_max */
} veh_prop_model;

typedef enum veh_shaft_model {
    VEH_SHAFT_LAG = 0, /* dn/dt = (n_c − n)/τ (first-order shaft lag, MSS) */
    VEH_SHAFT_MOTOR    /* J_p ω̇ = K_m u − Q_p (seed 000 eq. 2.21) */
} veh_shaft_model;

typedef struct veh_prop_def {
    veh_prop_model model;
    double diameter_m;
    double pos_m[3];
    double thrust_deduction; /* t: hull sees (1 − t) T */
    double wake_fraction;    /* w: v_p = (1 − w) u_r */
    int advance_from_ground; /* v_p from speed over ground (as MSS remus100 does) */
    /* KTKQ: polynomials c0 + c1 x + …, x = J for |J| ≤ 1 and x = 1/J otherwise */
    double kt[VEH_POLY_N], kq[VEH_POLY_N], kt_inv[VEH_POLY_N], kq_inv[VEH_POLY_N];
    /* SIMPLE (kt0, kq0) and WAGENINGEN (kt0, kq0, kt_max, kq_max at J = j_max) */
    double kt0, kq0, kt_max, kq_max, j_max;
    double roll_factor; /* roll moment on the hull = roll_factor · Q (0: counter-rotating) */
    veh_shaft_model shaft;
    double lag_tau_s;
    double max_rpm;
    double motor_inertia_kgm2; /* J_p of motor + gearbox + propeller */
    double motor_gain_Nm;      /* K_m: torque at u = 1 */
    double speed_kp, speed_ki; /* rpm loop on the motor signal, per rad/s; 0 = derived */
} veh_prop_def;

/** A published hydrodynamic derivative in SNAME notation (e.g. "N_uudr"), added to the
 *  forces as value · Π factors, factors among u v w p q r (relative to water), |u|…|r|
 *  and the deflections dr, ds. */
typedef struct veh_coef_def {
    char name[24];
    int axis; /* 0..5 = X Y Z K M N */
    int n_factors;
    int factor[4]; /* 0..5 velocity, 6..11 |velocity|, 12 δr, 13 δs */
    double value;
} veh_coef_def;

typedef struct veh_def {
    char name[64];
    double rho_kgm3; /* design water density of the coefficients */
    /* rigid body about CO (the centre of buoyancy) */
    double length_m, diameter_m;
    double mass_kg;
    double weight_N, buoyancy_N;
    double r_g_m[3], r_b_m[3];
    double inertia_cg[9]; /* about the CG, body axes, row-major */
    /* added mass: either given, or from the equivalent prolate ellipsoid */
    int added_mass_given;
    double added_mass[36]; /* M_A as a positive matrix (−X_u̇ …) */
    int ellipsoid_equivalent; /* 1: seed 001 §3.1.2 cylinder-equivalent, 0: a = L/2, b = d/2 */
    double roll_added_ratio;  /* M_A44 = ratio · I_xx (Lamb gives 0 for a body of revolution) */
    int coriolis_added;       /* include C_A(ν_r) ν_r */
    int munk;                 /* keep the Munk moment terms of C_A */
    /* damping, seed 000 eq. 2.13: D(ν) = diag(lin) + diag(quad ⊙ |ν|) */
    double damping_lin[6], damping_quad[6];
    /* linear damping from time constants (MSS): T_surge, T_sway, T_heave, ζ_roll,
     * ζ_pitch, T_yaw; surge and sway faded by exp(−fade · U_r) */
    int time_constants;
    double tc[6];
    double tc_fade;
    /* cross-flow drag by strip theory (Hoerner's 2-D coefficient) */
    int crossflow_planes; /* 0 none, 1 horizontal (sway/yaw), 2 both planes */
    double crossflow_cd;
    int crossflow_strips;
    int crossflow_mss;     /* MSS rule: strips+1 stations of full width L/strips each */
    int crossflow_profile; /* 0: constant diameter, 1: spheroid profile d√(1 − (2x/L)²) */
    /* hull as a low-aspect-ratio wing in the vertical plane */
    int hull_lift;
    double hull_lift_span_m, hull_lift_area_m2, hull_lift_cd0, hull_lift_oswald;
    double hull_lift_cl_alpha; /* 0 = derived from aspect ratio */
    int n_coefs;
    veh_coef_def coefs[VEH_MAX_COEFS];
    veh_prop_def prop;
    int n_fins;
    veh_fin_def fins[VEH_MAX_FINS];
    veh_drive_def drive[VEH_N_CHANNELS];
} veh_def;

/** A coefficient as the step uses it: value · Π v[f[k]] (v as in veh_coef_def's factors). */
typedef struct veh_coef_term {
    double value;
    int n_factors;
    int f[4];
} veh_coef_term;

/** A run of consecutive terms of one axis with the same number of factors: the step
 *  multiplies each run's terms in a loop of its own, without a branch per term. */
typedef struct veh_coef_run {
    int end;       /* one past the run's last term in coef_terms */
    int n_factors; /* of every term in the run */
} veh_coef_run;

typedef struct veh_model {
    veh_def def;
    double MRB[36], MA[36], M[36], Minv[36];
    double MC[36]; /* the mass whose m2c gives C(ν_r)ν_r in one pass: M_RB (+ M_A with Munk) */
    double MC_cols[36], Minv_cols[36]; /* MC and Minv column by column, for the step */
    double W, B;
    double radius_m; /* for partial emergence at the surface */
    double cl_tab[VEH_MAX_FINS][VEH_FOIL_N], cd_tab[VEH_MAX_FINS][VEH_FOIL_N];
    double tc_lin[6]; /* linear damping from time constants */
    double strip_x[VEH_MAX_STRIPS], strip_w[VEH_MAX_STRIPS];
    int n_strips;
    double cl_alpha_hull;
    /* the coefficients grouped by axis, in file order within an axis (so each axis
     * sums in the order the file gives): axis a's are coef_terms[coef_start[a] ..
     * coef_start[a + 1] − 1] */
    veh_coef_term coef_terms[VEH_MAX_COEFS];
    int coef_start[7];
    /* the terms cut into runs of one factor count (veh_coef_run), in order: axis a's
     * runs are coef_runs[coef_run_start[a] .. coef_run_start[a + 1] − 1] */
    veh_coef_run coef_runs[VEH_MAX_COEFS];
    int coef_run_start[7];
    int MA_diagonal;      /* M_A has no off-diagonal terms (the Lamb spheroid) */
    double hull_lift_ind; /* 1/(π e AR) of the hull wing: C_D = C_D0 + C_L² · hull_lift_ind */
    double kp, ki; /* speed loop gains in use */
    /* the fin servos' decay exp(−dt/τ) over one step of VEH_SERVO_DT_S, the step the
     * runs use, computed at init for the τ in servo_tau (another dt, or a τ changed
     * since, computes its own each step) */
    double servo_tau[VEH_N_CHANNELS], servo_decay[VEH_N_CHANNELS];
} veh_model;

#define VEH_SERVO_DT_S 0.02

/** Vehicle state: η, ν, shaft speed, the drives' actual angles and the speed-loop
 *  integrator. Plain data: copy it to snapshot. */
typedef struct veh_state {
    double t_s;
    double eta[6]; /* position and zyx Euler angles, derived from q after each step */
    double q[4];   /* attitude quaternion (w, x, y, z), body → NED: integrated, so a
                    * vehicle that loops passes θ = ±90° without the Euler singularity */
    double nu[6];
    double omega_radps; /* propeller shaft speed */
    double delta[VEH_N_CHANNELS];
    double speed_int;
    double motor_u; /* last motor signal applied */
    uint32_t events; /* VEH_EV_* raised during the last step */
} veh_state;

/* Events of the last step: the top of the hull reached the surface (z < radius, having
 * been deeper), or the hull touched the sea floor. */
enum { VEH_EV_SURFACE = 1u << 0, VEH_EV_BOTTOM = 1u << 1 };

typedef enum veh_thrust_mode { VEH_CMD_RPM = 0, VEH_CMD_MOTOR } veh_thrust_mode;

/** What the executive level asks of the vehicle for the next step. */
typedef struct veh_cmd {
    veh_thrust_mode mode;
    double rpm;     /* VEH_CMD_RPM: shaft speed set point */
    double motor_u; /* VEH_CMD_MOTOR: motor signal in [−1, 1] */
    double delta_rad[VEH_N_CHANNELS]; /* commanded angles, the convention above */
} veh_cmd;

/** Loads at one instant, for tests, diagnostics and telemetry (body axes, about CO). */
typedef struct veh_loads {
    double thrust_N, shaft_torque_Nm, advance_ratio;
    double prop[6], fins[6], hull[6], coriolis[6], restoring[6];
    double nu_r[6];
} veh_loads;

/** The angle a drive sets for a normalised command u ∈ [−1, 1]: δ = K u (seed 000, after
 *  eq. 2.34), saturated. With seed 000's K < 0 a negative u gives a positive angle. */
double veh_drive_angle(const veh_model *m, int channel, double u);

/** The time a drive takes to swing from one stop to the other: its rate-limited travel
 *  2 δ_max / rate plus its servo lag τ (0 for an instant drive). What a controller that
 *  reverses a hard-over fin must allow for before the fin acts the other way. */
double veh_drive_reversal_s(const veh_model *m, int channel);

/** A def with every optional model off, ρ = 1025, drives ±30°: a base to fill. */
veh_def veh_def_default(void);

/** Validates def and precomputes the model. On error returns the code, fills e with the
 *  field at fault and leaves m unusable. */
shl_code veh_model_init(veh_model *m, const veh_def *def, shl_err *e);

/** The index of the SNAME coefficient called name ("N_ur", "X_u|u|") in d, or −1. */
int veh_coef_index(const veh_def *d, const char *name);

/** A vehicle at rest at depth z_m with heading psi_rad. */
veh_state veh_state_at_rest(double z_m, double psi_rad);

/** Sets the attitude of s from zyx Euler angles (updates eta[3..5] and q). */
void veh_state_set_attitude(veh_state *s, double phi, double theta, double psi);

/** Advances s by dt with fixed-step RK4. The drives and the speed loop are sampled
 *  controllers updated once at the start of the step; env is read, not changed
 *  (advance it with env_step once per step after all vehicles). Raises events in
 *  s->events; touching the sea floor stops the descent instead of failing. */
void veh_step(const veh_model *m, const env *en, const veh_cmd *cmd, double dt_s,
              veh_state *s);

/** veh_step that also fills L (when not NULL) with the loads of its first stage: the
 *  state at the start of the step under the inputs just updated — what a caller that
 *  needs thrust every step gets without a fifth evaluation. */
void veh_step_loads(const veh_model *m, const env *en, const veh_cmd *cmd, double dt_s, veh_state *s,
                    veh_loads *L);

/** 1 when the shaft cannot follow the thrust command of cmd in state s: an rpm set point
 *  beyond the shaft's max_rpm, or a motor-driven shaft whose speed loop sits at full
 *  signal (|u| = 1) more than 1 % (and 5 rpm) short of the set point. A momentary 1
 *  while the shaft spins up is normal; callers judge persistence (sim: the steady
 *  window; group runs: a hold time). */
int veh_thrust_short(const veh_model *m, const veh_cmd *cmd, const veh_state *s);

/** Velocity through the water in body axes (the current, waves included, taken out of
 *  the linear part; the vertical rate of the point is not counted). */
void veh_water_relative(const env *en, const veh_state *s, double nu_r[6]);

/** Evaluates the loads and the accelerations for state s without stepping. */
void veh_eval(const veh_model *m, const env *en, const veh_state *s, veh_loads *loads,
              double nu_dot[6]);

/** Kinetic energy ½ νᵀ M ν, J. */
double veh_kinetic_energy(const veh_model *m, const double nu[6]);

/** Body → NED rotation R(Θ) (zyx Euler), row-major; J(η) = diag(R, T). */
void veh_rotation(double phi, double theta, double psi, double R[9]);

/** The same rotation from a unit quaternion (w, x, y, z). */
void veh_rotation_q(const double q[4], double R[9]);

/** Euler-angle rates T(Θ) ω (zyx; singular at θ = ±90°, which is why states
 *  integrate the quaternion instead). */
void veh_euler_rates(double phi, double theta, const double pqr[3], double out[3]);

/** Lamb's k-factors of a prolate spheroid with semi-axes a ≥ b: k1 (axial), k2
 *  (transverse) and k' (rotation about a transverse axis). */
void veh_lamb_factors(double a, double b, double *k1, double *k2, double *kprime);

/** Semi-axes of the prolate ellipsoid with the volume and transverse moment of inertia
 *  of a solid cylinder of length L and diameter d (seed 001 §3.1.2). */
void veh_equivalent_ellipsoid(double L, double d, double *a, double *b);

#endif
