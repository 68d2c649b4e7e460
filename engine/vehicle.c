/* SPDX-License-Identifier: MIT
 * vehicle.c — the 6-DOF vehicle model (see vehicle.h for frames, signs and life cycle).
 *
 * The right-hand side is written in the relative-velocity form of Fossen (2021, §10.3):
 * for an irrotational current the rigid-body terms can be expressed in ν_r, so
 *     ν̇ = ν̇_c + M⁻¹ (τ − C(ν_r) ν_r − D(ν_r) ν_r − g(η)),
 *     ν̇_c = −ω × v_c + Rᵀ a_c,
 * where a_c is the rate of change of the water velocity seen by the vehicle (shear of a
 * layered current as it changes depth, wave orbital acceleration). For a neutral body
 * this also carries the Froude–Krylov force of the waves. M⁻¹ is computed once. */
#include "vehicle.h"

#include <math.h>
#include <string.h>

#include "linalg.h"

#define NSTATE 14 /* position 3, quaternion 4, ν 6, shaft speed */

veh_def veh_def_default(void)
{
    veh_def d;
    memset(&d, 0, sizeof d);
    d.rho_kgm3 = 1025.0;
    d.coriolis_added = 1;
    d.munk = 1;
    d.crossflow_strips = 20;
    d.hull_lift_oswald = 0.7;
    d.tc_fade = 0;
    d.prop.lag_tau_s = 1.0;
    for (int c = 0; c < VEH_N_CHANNELS; c++) {
        d.drive[c].max_rad = 30.0 * M_PI / 180.0;
        d.drive[c].gain_rad = d.drive[c].max_rad;
    }
    return d;
}

void veh_state_set_attitude(veh_state *s, double phi, double theta, double psi)
{
    double cf = cos(phi / 2), sf = sin(phi / 2), ct = cos(theta / 2), st = sin(theta / 2);
    double cp = cos(psi / 2), sp = sin(psi / 2);
    s->q[0] = cf * ct * cp + sf * st * sp;
    s->q[1] = sf * ct * cp - cf * st * sp;
    s->q[2] = cf * st * cp + sf * ct * sp;
    s->q[3] = cf * ct * sp - sf * st * cp;
    s->eta[3] = phi;
    s->eta[4] = theta;
    s->eta[5] = psi;
}

double veh_drive_angle(const veh_model *m, int channel, double u)
{
    const veh_drive_def *d = &m->def.drive[channel];
    u = u < -1 ? -1 : (u > 1 ? 1 : u);
    double a = d->gain_rad * u;
    return a > d->max_rad ? d->max_rad : (a < -d->max_rad ? -d->max_rad : a);
}

double veh_drive_reversal_s(const veh_model *m, int channel)
{
    const veh_drive_def *d = &m->def.drive[channel];
    return (d->rate_radps > 0 ? 2 * d->max_rad / d->rate_radps : 0) + d->tau_s;
}

int veh_coef_index(const veh_def *d, const char *name)
{
    for (int i = 0; i < d->n_coefs; i++)
        if (!strcmp(d->coefs[i].name, name))
            return i;
    return -1;
}

veh_state veh_state_at_rest(double z_m, double psi_rad)
{
    veh_state s;
    memset(&s, 0, sizeof s);
    s.eta[2] = z_m;
    veh_state_set_attitude(&s, 0, 0, psi_rad);
    return s;
}

/* veh_rotation_q's body, for the step to inline (four calls a step, and R then stays
 * in registers); the same operations */
static inline void rotation_q(const double q[4], double R[9])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    R[0] = 1 - 2 * (y * y + z * z);
    R[1] = 2 * (x * y - w * z);
    R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);
    R[4] = 1 - 2 * (x * x + z * z);
    R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);
    R[7] = 2 * (y * z + w * x);
    R[8] = 1 - 2 * (x * x + y * y);
}

void veh_rotation_q(const double q[4], double R[9])
{
    rotation_q(q, R);
}

void veh_euler_rates(double phi, double theta, const double w[3], double out[3])
{
    double cf = cos(phi), sf = sin(phi), ct = cos(theta), tt = tan(theta);
    out[0] = w[0] + sf * tt * w[1] + cf * tt * w[2];
    out[1] = cf * w[1] - sf * w[2];
    out[2] = (sf * w[1] + cf * w[2]) / ct;
}

/* zyx Euler angles of R (θ clamped to ±90° against rounding). */
static void euler_from_R(const double R[9], double *phi, double *theta, double *psi)
{
    double s = -R[6];
    s = s > 1 ? 1 : (s < -1 ? -1 : s);
    *theta = asin(s);
    *phi = atan2(R[7], R[8]);
    *psi = atan2(R[3], R[0]);
}

void veh_rotation(double phi, double theta, double psi, double R[9])
{
    double cf = cos(phi), sf = sin(phi), ct = cos(theta), st = sin(theta);
    double cp = cos(psi), sp = sin(psi);
    R[0] = cp * ct;
    R[1] = -sp * cf + cp * st * sf;
    R[2] = sp * sf + cp * cf * st;
    R[3] = sp * ct;
    R[4] = cp * cf + sf * st * sp;
    R[5] = -cp * sf + st * sp * cf;
    R[6] = -st;
    R[7] = ct * sf;
    R[8] = ct * cf;
}

void veh_lamb_factors(double a, double b, double *k1, double *k2, double *kp)
{
    /* Lamb (1932) for a prolate spheroid of eccentricity e (Fossen 2021 §8.4.2). */
    double e = sqrt(1.0 - (b / a) * (b / a));
    if (e < 1e-6) { /* a sphere: k1 = k2 = 1/2, no rotational added inertia */
        *k1 = *k2 = 0.5;
        *kp = 0;
        return;
    }
    double lg = log((1 + e) / (1 - e));
    double e2 = e * e, e3 = e2 * e;
    double a0 = 2 * (1 - e2) / e3 * (0.5 * lg - e);
    double b0 = 1 / e2 - (1 - e2) / (2 * e3) * lg;
    *k1 = a0 / (2 - a0);
    *k2 = b0 / (2 - b0);
    *kp = e2 * e2 * (b0 - a0) / ((2 - e2) * (2 * e2 - (2 - e2) * (b0 - a0)));
}

void veh_equivalent_ellipsoid(double L, double d, double *a_out, double *b_out)
{
    /* Seed 001 §3.1.2: the ellipsoid keeps the cylinder's volume, π r² L = 4/3 π a b²,
     * and its transverse inertia per unit mass, (3r² + L²)/12 = (a² + b²)/5. With
     * b² = 3 r² L / (4a) the second becomes a cubic in a, solved by Newton from the
     * slender-body guess a² ≈ 5 L²/12. */
    double r = d / 2;
    double rhs = 5.0 * (3 * r * r + L * L) / 12.0;
    double c = 3 * r * r * L / 4.0;
    double a = sqrt(rhs);
    for (int i = 0; i < 50; i++) {
        double f = a * a + c / a - rhs;
        double fp = 2 * a - c / (a * a);
        double da = f / fp;
        a -= da;
        if (fabs(da) < 1e-14 * a)
            break;
    }
    *a_out = a;
    *b_out = sqrt(c / a);
}

/* M_RB about CO for a CG at r_g (Fossen eq. 3.44): [m I, −m S(r_g); m S(r_g), I_o],
 * with I_o = I_g − m S(r_g)² the inertia about CO. */
static void rigid_body_mass(const veh_def *d, double MRB[36])
{
    double m = d->mass_kg, x = d->r_g_m[0], y = d->r_g_m[1], z = d->r_g_m[2];
    double S[9] = {0, -z, y, z, 0, -x, -y, x, 0};
    memset(MRB, 0, 36 * sizeof(double));
    for (int i = 0; i < 3; i++) {
        MRB[6 * i + i] = m;
        for (int j = 0; j < 3; j++) {
            MRB[6 * i + 3 + j] = -m * S[3 * i + j];
            MRB[6 * (3 + i) + j] = m * S[3 * i + j];
            double S2 = 0;
            for (int k = 0; k < 3; k++)
                S2 += S[3 * i + k] * S[3 * k + j];
            MRB[6 * (3 + i) + 3 + j] = d->inertia_cg[3 * i + j] - m * S2;
        }
    }
}

/* Thin-foil lift with stall: below stall C_L = C_Lα α and the induced-drag polar; past
 * it a flat plate whose force is normal to the plate, C_N = 2 sin α, so that
 * C_L = C_N cos α = 2 sin α cos α and C_D = C_N sin α = 2 sin² α (+ C_D0) — lift and drag
 * from the same normal force (the normal-force flat-plate model; Hoerner, Fluid-Dynamic
 * Lift, 1985, ch. 4, gives C_N ≈ 2 sin α for a high-aspect plate). A logistic blend
 * σ = 1 / (1 + e^{−M(α − α_stall)}), M = 50 /rad (about 1° wide), joins the two without a
 * jump; the blend is Beard & McLain's (Small Unmanned Aircraft, 2012, eq. 4.10), but
 * their post-stall lift term is 2 sign(α) sin²α cos α (eq. 4.9), which is NOT used here:
 * paired with C_D = 2 sin² α it would not come from one normal force. At 5° below stall
 * the flat plate weighs less than 0.02 %. */
static void foil_coeffs(const veh_fin_def *f, double a, double *cl, double *cd)
{
    if (f->n_table > 0) {
        const double *ta = f->table_alpha_rad;
        int n = f->n_table;
        if (a <= ta[0]) {
            *cl = f->table_cl[0];
            *cd = f->table_cd[0];
            return;
        }
        if (a >= ta[n - 1]) {
            *cl = f->table_cl[n - 1];
            *cd = f->table_cd[n - 1];
            return;
        }
        int i = 0;
        while (i < n - 2 && a > ta[i + 1])
            i++;
        double t = (a - ta[i]) / (ta[i + 1] - ta[i]);
        *cl = f->table_cl[i] + t * (f->table_cl[i + 1] - f->table_cl[i]);
        *cd = f->table_cd[i] + t * (f->table_cd[i + 1] - f->table_cd[i]);
        return;
    }
    double lin = f->cl_alpha * a;
    double ind = lin * lin / (M_PI * f->oswald * f->aspect_ratio);
    const double Mb = 50.0;
    double sig = 1.0 / (1.0 + exp(-Mb * (a - f->stall_rad)));
    double s = sin(a), c = cos(a);
    *cl = (1 - sig) * lin + sig * 2 * s * c;
    *cd = f->cd0 + (1 - sig) * ind + sig * 2 * s * s;
}

static int finite_all(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

static shl_code check_def(const veh_def *d, shl_err *e)
{
    if (!isfinite(d->rho_kgm3) || d->rho_kgm3 < 900 || d->rho_kgm3 > 1100)
        return shl_fail(e, SHL_EINVAL, "rho_kgm3", "water density must be 900..1100 kg/m³");
    if (!(d->length_m > 0.05) || d->length_m > 100)
        return shl_fail(e, SHL_EINVAL, "hull.length_m", "length must be 0.05..100 m");
    if (!(d->diameter_m > 0.01) || d->diameter_m > d->length_m)
        return shl_fail(e, SHL_EINVAL, "hull.diameter_m", "diameter must be 0.01 m..length");
    if (!(d->mass_kg > 0) || d->mass_kg > 1e6)
        return shl_fail(e, SHL_EINVAL, "hull.mass_kg", "mass must be > 0 and ≤ 1e6 kg");
    if (!isfinite(d->weight_N) || d->weight_N < 0 || !isfinite(d->buoyancy_N) || d->buoyancy_N < 0)
        return shl_fail(e, SHL_EINVAL, "hull.buoyancy_N", "weight and buoyancy must be ≥ 0");
    if (!finite_all(d->r_g_m, 3) || !finite_all(d->r_b_m, 3))
        return shl_fail(e, SHL_EINVAL, "hull.r_g_m", "centres must be finite");
    for (int i = 0; i < 3; i++)
        if (fabs(d->r_g_m[i]) > d->length_m || fabs(d->r_b_m[i]) > d->length_m)
            return shl_fail(e, SHL_EINVAL, "hull.r_g_m", "centres of gravity/buoyancy must lie within the hull length of CO");
    if (!finite_all(d->inertia_cg, 9))
        return shl_fail(e, SHL_EINVAL, "hull.inertia_kgm2", "inertia must be finite");
    for (int i = 0; i < 3; i++)
        if (!(d->inertia_cg[4 * i] > 0))
            return shl_fail(e, SHL_EINVAL, "hull.inertia_kgm2", "principal moments must be > 0");
    if (d->added_mass_given && !finite_all(d->added_mass, 36))
        return shl_fail(e, SHL_EINVAL, "added_mass", "added mass must be finite");
    if (d->added_mass_given && lin_mat6_asymmetry(d->added_mass) > 1e-9)
        return shl_fail(e, SHL_EINVAL, "added_mass", "added-mass matrix must be symmetric (λij = λji, seed 000)");
    if (!finite_all(d->damping_lin, 6) || !finite_all(d->damping_quad, 6))
        return shl_fail(e, SHL_EINVAL, "damping", "damping must be finite");
    for (int i = 0; i < 6; i++)
        if (d->damping_lin[i] < 0 || d->damping_quad[i] < 0)
            return shl_fail(e, SHL_EINVAL, "damping", "damping coefficients are magnitudes and must be ≥ 0");
    if (d->time_constants) {
        for (int i = 0; i < 6; i++)
            if (!(d->tc[i] > 0) || !isfinite(d->tc[i]))
                return shl_fail(e, SHL_EINVAL, "linear_damping", "time constants and damping ratios must be > 0");
    }
    if (d->crossflow_planes &&
        (!(d->crossflow_cd > 0) || d->crossflow_strips < 2 || d->crossflow_strips >= VEH_MAX_STRIPS))
        return shl_fail(e, SHL_EINVAL, "crossflow", "need cd_2d > 0 and 2..%d strips", VEH_MAX_STRIPS - 1);
    if (d->hull_lift && (!(d->hull_lift_span_m > 0) || !(d->hull_lift_area_m2 > 0) ||
                         !(d->hull_lift_oswald > 0) || d->hull_lift_cd0 < 0))
        return shl_fail(e, SHL_EINVAL, "hull_lift", "need span, area, Oswald factor > 0 and cd0 ≥ 0");
    const veh_prop_def *p = &d->prop;
    if (p->model != VEH_PROP_NONE) {
        if (!(p->diameter_m > 0) || p->diameter_m > d->length_m)
            return shl_fail(e, SHL_EINVAL, "propulsion.diameter_m", "propeller diameter must be > 0");
        if (!(p->max_rpm > 0) || p->max_rpm > 20000)
            return shl_fail(e, SHL_EINVAL, "propulsion.max_rpm", "max rpm must be 0..20000");
        if (p->thrust_deduction < 0 || p->thrust_deduction >= 1 || p->wake_fraction < 0 ||
            p->wake_fraction >= 1)
            return shl_fail(e, SHL_EINVAL, "propulsion.thrust_deduction", "t and w must be in [0, 1)");
        if (p->shaft == VEH_SHAFT_LAG && !(p->lag_tau_s > 0))
            return shl_fail(e, SHL_EINVAL, "propulsion.shaft.tau_s", "shaft lag must be > 0 s");
        if (p->shaft == VEH_SHAFT_MOTOR && (!(p->motor_inertia_kgm2 > 0) || !(p->motor_gain_Nm > 0)))
            return shl_fail(e, SHL_EINVAL, "propulsion.shaft", "motor needs inertia_kgm2 > 0 and gain_Nm > 0");
        if (p->model == VEH_PROP_WAGENINGEN && !(p->j_max > 0))
            return shl_fail(e, SHL_EINVAL, "propulsion.j_max", "J_max must be > 0");
    }
    for (int i = 0; i < d->n_fins; i++) {
        const veh_fin_def *f = &d->fins[i];
        double nn = lin_dot3(f->normal_b, f->normal_b);
        if (!(f->area_m2 > 0) || fabs(nn - 1) > 1e-6 || fabs(f->normal_b[0]) > 1e-9)
            return shl_fail(e, SHL_EINVAL, "fins", "fin %d (%s): area > 0 and a unit normal across the body axis (y or z) required", i, f->name);
        if (f->model == VEH_FIN_WING && f->n_table == 0 &&
            (!(f->cl_alpha > 0) || !(f->aspect_ratio > 0) || !(f->oswald > 0) ||
             !(f->stall_rad > 0) || f->cd0 < 0))
            return shl_fail(e, SHL_EINVAL, "fins", "fin %d (%s): wing needs cl_alpha, aspect_ratio, oswald, stall_deg > 0", i, f->name);
        for (int k = 1; k < f->n_table; k++)
            if (!(f->table_alpha_rad[k] > f->table_alpha_rad[k - 1]))
                return shl_fail(e, SHL_EINVAL, "fins", "fin %d (%s): table angles must increase", i, f->name);
    }
    if (d->n_coefs < 0 || d->n_coefs > VEH_MAX_COEFS)
        return shl_fail(e, SHL_EINVAL, "coefficients", "0..%d coefficients", VEH_MAX_COEFS);
    for (int i = 0; i < d->n_coefs; i++) {
        const veh_coef_def *c = &d->coefs[i];
        int ok = c->axis >= 0 && c->axis < 6 && c->n_factors >= 0 && c->n_factors <= 4 && isfinite(c->value);
        for (int k = 0; ok && k < c->n_factors; k++)
            ok = c->factor[k] >= 0 && c->factor[k] < 14;
        if (!ok)
            return shl_fail(e, SHL_EINVAL, "coefficients", "coefficient %d (%s): axis 0..5, up to 4 factors 0..13, a finite value", i, c->name);
    }
    for (int c = 0; c < VEH_N_CHANNELS; c++) {
        const veh_drive_def *dr = &d->drive[c];
        if (!(dr->max_rad > 0) || dr->max_rad > M_PI / 2 || dr->rate_radps < 0 || dr->tau_s < 0)
            return shl_fail(e, SHL_EINVAL, c ? "drives.stern" : "drives.rudder", "need 0 < max_deg ≤ 90, rate ≥ 0, tau ≥ 0");
    }
    return SHL_OK;
}

shl_code veh_model_init(veh_model *m, const veh_def *d, shl_err *e)
{
    memset(m, 0, sizeof *m);
    shl_code rc = check_def(d, e);
    if (rc)
        return rc;
    m->def = *d;
    const double g = 9.81;
    m->W = d->weight_N > 0 ? d->weight_N : d->mass_kg * g;
    m->B = d->buoyancy_N > 0 ? d->buoyancy_N : m->W;
    m->radius_m = d->diameter_m / 2;
    rigid_body_mass(d, m->MRB);
    if (d->added_mass_given) {
        memcpy(m->MA, d->added_mass, sizeof m->MA);
    } else {
        double a, b, k1, k2, kp;
        if (d->ellipsoid_equivalent)
            veh_equivalent_ellipsoid(d->length_m, d->diameter_m, &a, &b);
        else {
            a = d->length_m / 2;
            b = d->diameter_m / 2;
        }
        veh_lamb_factors(a, b, &k1, &k2, &kp);
        double me = d->rho_kgm3 * 4.0 / 3.0 * M_PI * a * b * b;
        double Iy = me * (a * a + b * b) / 5.0;
        memset(m->MA, 0, sizeof m->MA);
        m->MA[0] = me * k1;
        m->MA[7] = m->MA[14] = me * k2;
        m->MA[21] = d->roll_added_ratio * d->inertia_cg[0];
        m->MA[28] = m->MA[35] = kp * Iy;
    }
    for (int i = 0; i < 36; i++) {
        m->M[i] = m->MRB[i] + m->MA[i];
        /* m2c is linear in M, so C_RB + C_A is one evaluation with M_RB + M_A */
        m->MC[i] = m->MRB[i] + (d->coriolis_added && d->munk ? m->MA[i] : 0);
    }
    for (int a = 0, n = 0; a < 6; a++) {
        m->coef_start[a] = n;
        for (int i = 0; i < d->n_coefs; i++) {
            const veh_coef_def *c = &d->coefs[i];
            if (c->axis != a)
                continue;
            veh_coef_term *t = &m->coef_terms[n++];
            t->value = c->value;
            t->n_factors = c->n_factors;
            memcpy(t->f, c->factor, sizeof t->f);
        }
        m->coef_start[a + 1] = n;
    }
    for (int a = 0, r = 0; a < 6; a++) {
        m->coef_run_start[a] = r;
        for (int i = m->coef_start[a]; i < m->coef_start[a + 1]; i++) {
            if (i == m->coef_start[a] || m->coef_terms[i].n_factors != m->coef_runs[r - 1].n_factors)
                m->coef_runs[r++].n_factors = m->coef_terms[i].n_factors;
            m->coef_runs[r - 1].end = i + 1;
        }
        m->coef_run_start[a + 1] = r;
    }
    m->MA_diagonal = 1;
    for (int i = 0; i < 36; i++)
        if (i % 7 && m->MA[i] != 0)
            m->MA_diagonal = 0;
    if (lin_mat6_asymmetry(m->M) > 1e-9 || lin_mat6_spd_inverse(m->M, m->Minv) != 0)
        return shl_fail(e, SHL_EINVAL, "added_mass",
                        "M = M_RB + M_A is not symmetric positive definite; check inertia and added mass");
    for (int i = 0; i < 6; i++)
        for (int j = 0; j < 6; j++) {
            m->MC_cols[6 * j + i] = m->MC[6 * i + j];
            m->Minv_cols[6 * j + i] = m->Minv[6 * i + j];
        }
    for (int i = 0; i < d->n_fins; i++) {
        const veh_fin_def *f = &d->fins[i];
        for (int k = 0; k < VEH_FOIL_N; k++) {
            double a = M_PI * k / (VEH_FOIL_N - 1);
            if (f->model == VEH_FIN_WING)
                foil_coeffs(f, a, &m->cl_tab[i][k], &m->cd_tab[i][k]);
        }
    }
    if (d->time_constants) {
        double bg = d->r_g_m[2] - d->r_b_m[2];
        double wr = bg > 0 ? sqrt(m->W * bg / m->M[21]) : 0;
        double wp = bg > 0 ? sqrt(m->W * bg / m->M[28]) : 0;
        m->tc_lin[0] = m->M[0] / d->tc[0];
        m->tc_lin[1] = m->M[7] / d->tc[1];
        m->tc_lin[2] = m->M[14] / d->tc[2];
        m->tc_lin[3] = m->M[21] * 2 * d->tc[3] * wr;
        m->tc_lin[4] = m->M[28] * 2 * d->tc[4] * wp;
        m->tc_lin[5] = m->M[35] / d->tc[5];
    }
    if (d->crossflow_planes) {
        int n = d->crossflow_strips;
        double L = d->length_m, dx = L / n;
        m->n_strips = n + 1;
        for (int i = 0; i <= n; i++) {
            double x = -L / 2 + i * dx;
            double w = dx;
            if (!d->crossflow_mss && (i == 0 || i == n))
                w = dx / 2; /* trapezoid rule */
            double width = d->diameter_m;
            if (d->crossflow_profile == 1) {
                double q = 1 - (2 * x / L) * (2 * x / L);
                width = d->diameter_m * sqrt(q > 0 ? q : 0);
            }
            m->strip_x[i] = x;
            m->strip_w[i] = w * width;
        }
    }
    if (d->hull_lift) {
        double ar = d->hull_lift_span_m * d->hull_lift_span_m / d->hull_lift_area_m2;
        m->hull_lift_ind = 1 / (M_PI * d->hull_lift_oswald * ar);
        m->cl_alpha_hull = d->hull_lift_cl_alpha > 0
                               ? d->hull_lift_cl_alpha
                               : M_PI * ar / (1 + sqrt(1 + (ar / 2) * (ar / 2)));
    }
    for (int c = 0; c < VEH_N_CHANNELS; c++)
        if (d->drive[c].tau_s > 0) {
            m->servo_tau[c] = d->drive[c].tau_s;
            m->servo_decay[c] = exp(-VEH_SERVO_DT_S / d->drive[c].tau_s);
        }
    const veh_prop_def *p = &d->prop;
    m->kp = p->speed_kp;
    m->ki = p->speed_ki;
    if (p->shaft == VEH_SHAFT_MOTOR && (m->kp <= 0 || m->ki <= 0)) {
        /* Speed loop J ω̇ = K_m (k_p e + k_i ∫e) − Q: critically damped at 10 rad/s. */
        m->kp = 20.0 * p->motor_inertia_kgm2 / p->motor_gain_Nm;
        m->ki = 100.0 * p->motor_inertia_kgm2 / p->motor_gain_Nm;
    }
    return SHL_OK;
}

/* Inputs held over one RK4 step. */
typedef struct held {
    double delta[VEH_N_CHANNELS];
    double omega_cmd; /* lag shaft */
    double motor_u;   /* motor shaft */
} held;

static double poly(const double c[VEH_POLY_N], double x)
{
    double y = 0;
    for (int i = VEH_POLY_N - 1; i >= 0; i--)
        y = y * x + c[i];
    return y;
}

/* Thrust T and shaft torque Q of the propeller at shaft speed ω (rad/s) and advance
 * speed v_p (m/s); the advance ratio in *Jout when Jout is not NULL (only the loads
 * report it, so the step does not pay its divide). */
static void propeller(const veh_prop_def *p, double rho, double omega, double vp, double *T,
                      double *Q, double *Jout)
{
    double D = p->diameter_m, n = omega / (2 * M_PI);
    double D2 = D * D, D4 = D2 * D2;
    double Jsink;
    if (!Jout)
        Jout = &Jsink;
    *Jout = 0;
    switch (p->model) {
    case VEH_PROP_NONE:
        *T = *Q = 0;
        return;
    case VEH_PROP_SIMPLE:
        *T = rho * D4 * p->kt0 * fabs(n) * n;
        *Q = rho * D4 * D * p->kq0 * fabs(n) * n;
        return;
    case VEH_PROP_WAGENINGEN: {
        /* MSS remus100: linear K_T(J), K_Q(J) with J = V_a/(nD), forward rpm only; the
         * J-terms are written as V_a/D · |n| so n → 0 stays finite. */
        if (n > 0) {
            *T = rho * D4 * (p->kt0 * n * n + (p->kt_max - p->kt0) / p->j_max * (vp / D) * n);
            *Q = rho * D4 * D * (p->kq0 * n * n + (p->kq_max - p->kq0) / p->j_max * (vp / D) * n);
            if (Jout != &Jsink)
                *Jout = vp / (n * D);
        } else {
            *T = rho * D4 * p->kt0 * fabs(n) * n;
            *Q = rho * D4 * D * p->kq0 * fabs(n) * n;
        }
        return;
    }
    case VEH_PROP_KTKQ: {
        /* Seed 000 eqs. 2.22–2.24: for |J| ≤ 1 (including n of either sign, which covers
         * reversing) F = K_T(J) ρ D⁴ n|n|; when the flow dominates (|1/J| ≤ 1) the
         * alternative form F = K_T'(1/J) ρ D² v_p|v_p| stays finite as n → 0. */
        double an = fabs(n) * D;
        if (fabs(vp) <= an && an > 0) {
            double J = vp / (n * D);
            *Jout = J;
            *T = poly(p->kt, J) * rho * D4 * fabs(n) * n;
            *Q = poly(p->kq, J) * rho * D4 * D * fabs(n) * n;
        } else if (vp != 0) {
            double Ji = (n * D) / vp;
            *Jout = Ji != 0 ? 1 / Ji : (vp > 0 ? INFINITY : -INFINITY);
            *T = poly(p->kt_inv, Ji) * rho * D2 * fabs(vp) * vp;
            *Q = poly(p->kq_inv, Ji) * rho * D2 * D * fabs(vp) * vp;
        } else {
            *T = *Q = 0;
        }
        return;
    }
    }
    *T = *Q = 0;
}

/* y = A x from A's columns (Ac[6j + i] = A[i][j]), two rows to a register: each row
 * adds its products left to right, as lin_mat6_vec's A_i0 x0 + … + A_i5 x5 does, so
 * the result is lin_mat6_vec's bit for bit, in 6 × 3 two-lane multiplies and adds
 * instead of 36 and 30 scalar ones. */
typedef double v2d __attribute__((vector_size(16)));

static inline void mat6_vec_cols(const double Ac[36], const double x[6], double y[6])
{
    v2d acc[3];
    for (int j = 0; j < 6; j++) {
        v2d xj = {x[j], x[j]};
        for (int p = 0; p < 3; p++) {
            v2d c;
            memcpy(&c, Ac + 6 * j + 2 * p, sizeof c);
            acc[p] = j ? acc[p] + c * xj : c * xj;
        }
    }
    memcpy(y, acc, sizeof acc);
}

/* m2c (Fossen eq. 3.63): C(ν)ν for a symmetric M, written without forming C:
 * a1 = M11 ν1 + M12 ν2, a2 = M21 ν1 + M22 ν2,  C ν = [ν2 × a1 ; ν1 × a1 + ν2 × a2].
 * M comes as its columns Mc (mat6_vec_cols). */
static void coriolis(const double Mc[36], const double nu[6], double out[6])
{
    double a[6];
    mat6_vec_cols(Mc, nu, a);
    double c1[3], c2[3], c3[3];
    lin_cross(nu + 3, a, c1);
    lin_cross(nu, a, c2);
    lin_cross(nu + 3, a + 3, c3);
    out[0] = c1[0];
    out[1] = c1[1];
    out[2] = c1[2];
    out[3] = c2[0] + c3[0];
    out[4] = c2[1] + c3[1];
    out[5] = c2[2] + c3[2];
}

/* C_A ν_r without the Munk terms (MSS remus100 zeroes entries (5,1),(1,5),(5,3),(3,5),
 * (6,1),(1,6),(6,2),(2,6), 1-based, of the matrix). With a = M ν the matrix is
 * C = [0, −S(a1); −S(a1), −S(a2)] (S the cross-product matrix); what is left of C ν after
 * the zeroed entries is written out term by term, in the order a row-by-row product
 * would add them, so the sums round as the dense product did (without building C). */
static void coriolis_no_munk(const double M[36], int diagonal, const double nu[6], double out[6])
{
    double a[6];
    if (diagonal) /* the spheroid's M_A: the off-diagonal terms are zeros, exactly */
        for (int i = 0; i < 6; i++)
            a[i] = M[7 * i] * nu[i];
    else
        lin_mat6_vec(M, nu, a);
    out[0] = 0;                     /* row 1: −S(a1) row 1 is (0, a1z, −a1y), both zeroed */
    out[1] = -a[2] * nu[3];         /* row 2: (−a1z, 0, a1x); (2,6) zeroed */
    out[2] = a[1] * nu[3];          /* row 3: (a1y, −a1x, 0); (3,5) zeroed */
    out[3] = a[2] * nu[1] - a[1] * nu[2] + a[5] * nu[4] - a[4] * nu[5];
    out[4] = -a[5] * nu[3] + a[3] * nu[5]; /* (5,1), (5,3) zeroed */
    out[5] = a[4] * nu[3] - a[3] * nu[4];  /* (6,1), (6,2) zeroed */
}

static void add6(double *acc, const double *v)
{
    for (int i = 0; i < 6; i++)
        acc[i] += v[i];
}

/* The right-hand side: y = [η ν ω], dy its time derivative. */
static void deriv(const veh_model *m, const env *en, double t_off, const held *h, const double *y,
                  double *dy, veh_loads *L)
{
    const veh_def *d = &m->def;
    const double *pos = y, *qa = y + 3, *nu = y + 7;
    double omega = y[13];
    double R[9];
    rotation_q(qa, R);
    /* kinematics: ṗ = R ν1, q̇ = ½ q ⊗ (0, ω) (the quaternion form of η̇ = J(η) ν) */
    for (int i = 0; i < 3; i++)
        dy[i] = R[3 * i] * nu[0] + R[3 * i + 1] * nu[1] + R[3 * i + 2] * nu[2];
    double wp = nu[3], wq = nu[4], wr = nu[5];
    dy[3] = 0.5 * (-qa[1] * wp - qa[2] * wq - qa[3] * wr);
    dy[4] = 0.5 * (qa[0] * wp + qa[2] * wr - qa[3] * wq);
    dy[5] = 0.5 * (qa[0] * wq - qa[1] * wr + qa[3] * wp);
    dy[6] = 0.5 * (qa[0] * wr + qa[1] * wq - qa[2] * wp);
    /* the restoring terms need only the direction of gravity in body axes,
     * Rᵀ e_z = [−sθ, cθ sφ, cθ cφ]: no trigonometry in the step loop */
    double st = -R[6], ctsf = R[7], ctcf = R[8];

    /* water velocity in body axes and its rate; in still water (no current layer, no
     * waves) both are zero and the rotations are skipped */
    double vc[3] = {0, 0, 0}, ac[3] = {0, 0, 0};
    if (en->n_waves == 0 && en->def.n_layers == 1) {
        /* a uniform current (env_water_velocity's one-layer case): constant in NED,
         * no rate, horizontal; the terms dropped are products with zero */
        double vn0 = en->layer_n[0], vn1 = en->layer_e[0];
        for (int i = 0; i < 3; i++)
            vc[i] = R[i] * vn0 + R[3 + i] * vn1;
    } else if (en->def.n_layers > 0 || en->n_waves > 0) {
        double vn[3], an[3];
        env_water_velocity(en, t_off, pos, dy, vn, an);
        for (int i = 0; i < 3; i++) {
            vc[i] = R[i] * vn[0] + R[3 + i] * vn[1] + R[6 + i] * vn[2];
            ac[i] = R[i] * an[0] + R[3 + i] * an[1] + R[6 + i] * an[2];
        }
    }
    double nr[6] = {nu[0] - vc[0], nu[1] - vc[1], nu[2] - vc[2], nu[3], nu[4], nu[5]};
    double rho = en->def.rho_kgm3;
    double Ur2 = nr[0] * nr[0] + nr[1] * nr[1] + nr[2] * nr[2];
    double Ur = sqrt(Ur2);

    double tau[6] = {0}, t_prop[6] = {0}, t_fin[6] = {0}, t_hull[6] = {0};

    /* propeller */
    const veh_prop_def *pr = &d->prop;
    double T = 0, Q = 0, J = 0;
    if (pr->model != VEH_PROP_NONE) {
        double vp = pr->advance_from_ground
                        ? sqrt(nu[0] * nu[0] + nu[1] * nu[1] + nu[2] * nu[2])
                        : nr[0];
        vp *= (1 - pr->wake_fraction);
        propeller(pr, rho, omega, vp, &T, &Q, L ? &J : NULL);
        double Fx = (1 - pr->thrust_deduction) * T;
        t_prop[0] = Fx;
        t_prop[3] = pr->roll_factor * Q;
        t_prop[4] = pr->pos_m[2] * Fx;
        t_prop[5] = -pr->pos_m[1] * Fx;
    }

    /* tail fins as hydrodynamic wings (seed 000 eqs. 2.25–2.30) */
    for (int i = 0; i < d->n_fins; i++) {
        const veh_fin_def *f = &d->fins[i];
        const double *r = f->pos_m, *n = f->normal_b;
        double delta = h->delta[f->channel];
        double F[3];
        if (f->model == VEH_FIN_DEFLECTION) {
            double vnrm = nr[1] * n[1] + nr[2] * n[2];
            double q = 0.5 * rho * (nr[0] * nr[0] + vnrm * vnrm) * f->area_m2 * f->cl_delta;
            double Fn = -q * delta;
            F[0] = -q * delta * delta;
            F[1] = Fn * n[1];
            F[2] = Fn * n[2];
        } else {
            double w[3] = {nr[3], nr[4], nr[5]}, wxr[3];
            lin_cross(w, r, wxr);
            double vw[3] = {nr[0] + wxr[0], nr[1] + wxr[1], nr[2] + wxr[2]};
            double ua = vw[0], vnn = vw[1] * n[1] + vw[2] * n[2];
            double U2 = ua * ua + vnn * vnn;
            if (U2 > 1e-12) {
                double U = sqrt(U2);
                double a = delta + atan2(vnn, ua);
                if (a > M_PI)
                    a -= 2 * M_PI;
                else if (a < -M_PI)
                    a += 2 * M_PI;
                double aa = fabs(a) * ((VEH_FOIL_N - 1) / M_PI);
                int k = (int)aa;
                if (k >= VEH_FOIL_N - 1)
                    k = VEH_FOIL_N - 2;
                double fr = aa - k;
                double cl = m->cl_tab[i][k] + fr * (m->cl_tab[i][k + 1] - m->cl_tab[i][k]);
                double cd = m->cd_tab[i][k] + fr * (m->cd_tab[i][k + 1] - m->cd_tab[i][k]);
                if (a < 0)
                    cl = -cl;
                double q = 0.5 * rho * U2 * f->area_m2;
                double wx = -ua / U, wn = -vnn / U; /* flow direction past the fin */
                double Fx = q * (cd * wx - cl * wn);
                double Fn = q * (cd * wn + cl * wx);
                F[0] = Fx;
                F[1] = Fn * n[1];
                F[2] = Fn * n[2];
            } else {
                F[0] = F[1] = F[2] = 0;
            }
        }
        double Mf[3];
        lin_cross(r, F, Mf);
        t_fin[0] += F[0];
        t_fin[1] += F[1];
        t_fin[2] += F[2];
        t_fin[3] += Mf[0];
        t_fin[4] += Mf[1];
        t_fin[5] += Mf[2];
    }

    /* hull: damping of seed 000 eq. 2.13 */
    for (int i = 0; i < 6; i++)
        t_hull[i] = -(d->damping_lin[i] + d->damping_quad[i] * fabs(nr[i])) * nr[i];
    if (d->time_constants) {
        double fade = d->tc_fade > 0 ? exp(-d->tc_fade * Ur) : 1.0;
        t_hull[0] -= m->tc_lin[0] * fade * nr[0];
        t_hull[1] -= m->tc_lin[1] * fade * nr[1];
        for (int i = 2; i < 6; i++)
            t_hull[i] -= m->tc_lin[i] * nr[i];
    }
    if (d->crossflow_planes) {
        double k = -0.5 * rho * d->crossflow_cd;
        double Y = 0, N = 0, Z = 0, Mp = 0;
        /* the two planes in separate loops: each is a straight run the compiler keeps
         * in registers (the sums add in the same order as one loop would) */
        const double *sx = m->strip_x, *sw = m->strip_w;
        for (int i = 0; i < m->n_strips; i++) {
            double vl = nr[1] + sx[i] * nr[5];
            double fy = k * sw[i] * fabs(vl) * vl;
            Y += fy;
            N += sx[i] * fy;
        }
        if (d->crossflow_planes == 2)
            for (int i = 0; i < m->n_strips; i++) {
                double wl = nr[2] - sx[i] * nr[4];
                double fz = k * sw[i] * fabs(wl) * wl;
                Z += fz;
                Mp -= sx[i] * fz;
            }
        t_hull[1] += Y;
        t_hull[5] += N;
        t_hull[2] += Z;
        t_hull[4] += Mp;
    }
    if (d->hull_lift && Ur > 1e-9) {
        double al = atan2(nr[2], nr[0]);
        double cl = m->cl_alpha_hull * al;
        double cd = d->hull_lift_cd0 + cl * cl * m->hull_lift_ind;
        double q = 0.5 * rho * Ur2 * d->hull_lift_area_m2;
        /* cos α and sin α of α = atan2(w, u) are u/|(u, w)| and w/|(u, w)|: no sincos
         * in the step loop (they agree with cos(atan2) to rounding) */
        double hx = sqrt(nr[0] * nr[0] + nr[2] * nr[2]);
        double ca = 1, sa = 0;
        if (hx > 0) {
            double ih = 1 / hx;
            ca = nr[0] * ih;
            sa = nr[2] * ih;
        }
        t_hull[0] += -ca * q * cd + sa * q * cl;
        t_hull[2] += -sa * q * cd - ca * q * cl;
    }
    if (d->n_coefs) {
        double v[14];
        for (int i = 0; i < 6; i++) {
            v[i] = nr[i];
            v[6 + i] = fabs(nr[i]);
        }
        v[12] = h->delta[VEH_RUDDER];
        v[13] = h->delta[VEH_STERN];
        /* axis by axis into a register (the same additions in the same order as
         * adding each term to its axis in file order), run by run of one factor count
         * (each term's product left to right as before, with no branch per term) */
        const veh_coef_term *ct = m->coef_terms;
        for (int a = 0; a < 6; a++) {
            double acc = t_hull[a];
            int i = m->coef_start[a];
            for (int r = m->coef_run_start[a]; r < m->coef_run_start[a + 1]; r++) {
                int end = m->coef_runs[r].end;
                switch (m->coef_runs[r].n_factors) {
                case 4:
                    for (; i < end; i++)
                        acc += ct[i].value * v[ct[i].f[0]] * v[ct[i].f[1]] * v[ct[i].f[2]] * v[ct[i].f[3]];
                    break;
                case 3:
                    for (; i < end; i++)
                        acc += ct[i].value * v[ct[i].f[0]] * v[ct[i].f[1]] * v[ct[i].f[2]];
                    break;
                case 2:
                    for (; i < end; i++)
                        acc += ct[i].value * v[ct[i].f[0]] * v[ct[i].f[1]];
                    break;
                case 1:
                    for (; i < end; i++)
                        acc += ct[i].value * v[ct[i].f[0]];
                    break;
                default:
                    for (; i < end; i++)
                        acc += ct[i].value;
                    break;
                }
            }
            t_hull[a] = acc;
        }
    }

    /* Coriolis and centripetal terms, C(ν_r) ν_r */
    double cor[6], tmp[6];
    coriolis(m->MC_cols, nr, cor);
    if (d->coriolis_added && !d->munk) {
        coriolis_no_munk(m->MA, m->MA_diagonal, nr, tmp);
        add6(cor, tmp);
    }

    /* restoring forces (seed 000 §2.3.4, Fossen eq. 4.6); buoyancy shrinks as the hull
     * leaves the water so a positively buoyant vehicle floats instead of flying. */
    /* under water ((z + r)/2r ≥ 1 exactly when z ≥ r) the share is 1 without the divide */
    double sub = 1;
    if (!(pos[2] >= m->radius_m)) {
        sub = (pos[2] + m->radius_m) / (2 * m->radius_m);
        sub = sub < 0 ? 0 : (sub > 1 ? 1 : sub);
    }
    double W = m->W, B = m->B * sub;
    const double *rg = d->r_g_m, *rb = d->r_b_m;
    double wb = W - B, mw[3]; /* W − B and r_g W − r_b B */
    for (int i = 0; i < 3; i++)
        mw[i] = rg[i] * W - rb[i] * B;
    double gv[6];
    gv[0] = wb * st;
    gv[1] = -wb * ctsf;
    gv[2] = -wb * ctcf;
    gv[3] = -mw[1] * ctcf + mw[2] * ctsf;
    gv[4] = mw[2] * st + mw[0] * ctcf;
    gv[5] = -mw[0] * ctsf - mw[1] * st;

    for (int i = 0; i < 6; i++)
        tau[i] = t_prop[i] + t_fin[i] + t_hull[i] - cor[i] - gv[i];
    double acc[6];
    mat6_vec_cols(m->Minv_cols, tau, acc);
    /* ν̇ = ν̇_r + ν̇_c with ν̇_c = −ω × v_c + Rᵀ a_c */
    double wxv[3];
    lin_cross(nu + 3, vc, wxv);
    dy[7] = acc[0] - wxv[0] + ac[0];
    dy[8] = acc[1] - wxv[1] + ac[1];
    dy[9] = acc[2] - wxv[2] + ac[2];
    dy[10] = acc[3];
    dy[11] = acc[4];
    dy[12] = acc[5];

    /* shaft */
    if (pr->model == VEH_PROP_NONE)
        dy[13] = 0;
    else if (pr->shaft == VEH_SHAFT_LAG)
        dy[13] = (h->omega_cmd - omega) / pr->lag_tau_s;
    else
        dy[13] = (pr->motor_gain_Nm * h->motor_u - Q) / pr->motor_inertia_kgm2;

    if (L) {
        L->thrust_N = T;
        L->shaft_torque_Nm = Q;
        L->advance_ratio = J;
        memcpy(L->prop, t_prop, sizeof t_prop);
        memcpy(L->fins, t_fin, sizeof t_fin);
        memcpy(L->hull, t_hull, sizeof t_hull);
        memcpy(L->coriolis, cor, sizeof cor);
        memcpy(L->restoring, gv, sizeof gv);
        memcpy(L->nu_r, nr, sizeof nr);
    }
}

static double clampd(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* The drives and the shaft command, sampled once per step. */
static void update_inputs(const veh_model *m, const veh_cmd *cmd, double dt, veh_state *s,
                          held *h)
{
    const veh_def *d = &m->def;
    for (int c = 0; c < VEH_N_CHANNELS; c++) {
        const veh_drive_def *dr = &d->drive[c];
        double target = clampd(cmd->delta_rad[c], -dr->max_rad, dr->max_rad);
        double next = target;
        if (dr->tau_s > 0)
            next = target + (s->delta[c] - target) *
                                (dt == VEH_SERVO_DT_S && dr->tau_s == m->servo_tau[c] ? m->servo_decay[c]
                                                                                       : exp(-dt / dr->tau_s));
        if (dr->rate_radps > 0) {
            double step = dr->rate_radps * dt;
            next = clampd(next, s->delta[c] - step, s->delta[c] + step);
        }
        s->delta[c] = clampd(next, -dr->max_rad, dr->max_rad);
        h->delta[c] = s->delta[c];
    }
    const veh_prop_def *p = &d->prop;
    double wmax = p->max_rpm * 2 * M_PI / 60;
    double wcmd = cmd->mode == VEH_CMD_RPM ? cmd->rpm * 2 * M_PI / 60
                                           : clampd(cmd->motor_u, -1, 1) * wmax;
    wcmd = clampd(wcmd, -wmax, wmax);
    h->omega_cmd = wcmd;
    if (p->shaft == VEH_SHAFT_MOTOR) {
        if (cmd->mode == VEH_CMD_MOTOR) {
            s->motor_u = clampd(cmd->motor_u, -1, 1);
        } else {
            double err = wcmd - s->omega_radps;
            double u = m->kp * err + m->ki * (s->speed_int + err * dt);
            /* anti-windup: integrate only while unsaturated or unwinding */
            if ((u < 1 && u > -1) || (u >= 1 && err < 0) || (u <= -1 && err > 0))
                s->speed_int += err * dt;
            s->motor_u = clampd(m->kp * err + m->ki * s->speed_int, -1, 1);
        }
    } else {
        s->motor_u = wmax > 0 ? wcmd / wmax : 0;
    }
    h->motor_u = s->motor_u;
}

/* pack and unpack copy one double at a time: the state and y are written that way,
 * and a 16-byte copy of two doubles just stored one by one stalls the store buffer */
static void pack(const veh_state *s, double *y)
{
    y[0] = s->eta[0];
    y[1] = s->eta[1];
    y[2] = s->eta[2];
    y[3] = s->q[0];
    y[4] = s->q[1];
    y[5] = s->q[2];
    y[6] = s->q[3];
    y[7] = s->nu[0];
    y[8] = s->nu[1];
    y[9] = s->nu[2];
    y[10] = s->nu[3];
    y[11] = s->nu[4];
    y[12] = s->nu[5];
    y[13] = s->omega_radps;
}

static void unpack(const double *y, veh_state *s)
{
    s->eta[0] = y[0];
    s->eta[1] = y[1];
    s->eta[2] = y[2];
    s->q[0] = y[3];
    s->q[1] = y[4];
    s->q[2] = y[5];
    s->q[3] = y[6];
    s->nu[0] = y[7];
    s->nu[1] = y[8];
    s->nu[2] = y[9];
    s->nu[3] = y[10];
    s->nu[4] = y[11];
    s->nu[5] = y[12];
    s->omega_radps = y[13];
    double R[9];
    rotation_q(s->q, R);
    euler_from_R(R, &s->eta[3], &s->eta[4], &s->eta[5]);
}

void veh_step(const veh_model *m, const env *en, const veh_cmd *cmd, double dt, veh_state *s)
{
    veh_step_loads(m, en, cmd, dt, s, NULL);
}

void veh_step_loads(const veh_model *m, const env *en, const veh_cmd *cmd, double dt, veh_state *s, veh_loads *L)
{
    held h;
    update_inputs(m, cmd, dt, s, &h);
    double y0[NSTATE], y[NSTATE], k1[NSTATE], k2[NSTATE], k3[NSTATE], k4[NSTATE];
    pack(s, y0);
    double z_before = y0[2];
    deriv(m, en, 0, &h, y0, k1, L);
    for (int i = 0; i < NSTATE; i++)
        y[i] = y0[i] + 0.5 * dt * k1[i];
    deriv(m, en, 0.5 * dt, &h, y, k2, NULL);
    for (int i = 0; i < NSTATE; i++)
        y[i] = y0[i] + 0.5 * dt * k2[i];
    deriv(m, en, 0.5 * dt, &h, y, k3, NULL);
    for (int i = 0; i < NSTATE; i++)
        y[i] = y0[i] + dt * k3[i];
    deriv(m, en, dt, &h, y, k4, NULL);
    for (int i = 0; i < NSTATE; i++)
        y[i] = y0[i] + dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    /* renormalise the quaternion (RK4 drifts off the unit sphere by O(dt⁵)). Near the
     * sphere, |q|² = 1 + ε, one Newton step of 1/√ gives 1/|q| = (3 − |q|²)/2 + O(ε²):
     * with |ε| < 1e-7 the O(ε²) term is below rounding, and there is no sqrt or divide.
     * Further off (a state set by hand) the exact division. */
    double qn2 = y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6];
    if (fabs(qn2 - 1) < 1e-7) {
        double f = 0.5 * (3 - qn2);
        for (int i = 3; i < 7; i++)
            y[i] *= f;
    } else {
        double qn = sqrt(qn2);
        for (int i = 3; i < 7; i++)
            y[i] /= qn;
    }
    s->events = 0;
    double floor = en->def.floor_m;
    if (floor > 0 && y[2] + m->radius_m > floor) {
        /* Bottom contact: the hull rests on the floor; the downward velocity is lost
         * (an inelastic touch) and the run goes on. */
        s->events |= VEH_EV_BOTTOM;
        y[2] = floor - m->radius_m;
        double R[9];
        rotation_q(y + 3, R);
        double vnd[3];
        for (int i = 0; i < 3; i++)
            vnd[i] = R[3 * i] * y[7] + R[3 * i + 1] * y[8] + R[3 * i + 2] * y[9];
        if (vnd[2] > 0)
            vnd[2] = 0;
        for (int i = 0; i < 3; i++)
            y[7 + i] = R[i] * vnd[0] + R[3 + i] * vnd[1] + R[6 + i] * vnd[2];
    }
    /* surfacing: the top of the hull breaks the surface */
    if (z_before >= m->radius_m && y[2] < m->radius_m)
        s->events |= VEH_EV_SURFACE;
    unpack(y, s);
    s->t_s += dt;
}

int veh_thrust_short(const veh_model *m, const veh_cmd *cmd, const veh_state *s)
{
    const veh_prop_def *p = &m->def.prop;
    if (p->model == VEH_PROP_NONE || cmd->mode != VEH_CMD_RPM)
        return 0;
    double want = fabs(cmd->rpm);
    if (want > p->max_rpm * (1 + 1e-9))
        return 1;
    double have = fabs(s->omega_radps) * 60 / (2 * M_PI);
    return p->shaft == VEH_SHAFT_MOTOR && fabs(s->motor_u) >= 1 - 1e-9 && want - have > fmax(0.01 * want, 5);
}

void veh_water_relative(const env *en, const veh_state *s, double nu_r[6])
{
    double R[9], vn[3], an[3];
    veh_rotation_q(s->q, R);
    env_water_velocity(en, 0, s->eta, NULL, vn, an);
    for (int i = 0; i < 3; i++)
        nu_r[i] = s->nu[i] - (R[i] * vn[0] + R[3 + i] * vn[1] + R[6 + i] * vn[2]);
    for (int i = 3; i < 6; i++)
        nu_r[i] = s->nu[i];
}

void veh_eval(const veh_model *m, const env *en, const veh_state *s, veh_loads *L,
              double nu_dot[6])
{
    held h;
    for (int c = 0; c < VEH_N_CHANNELS; c++)
        h.delta[c] = s->delta[c];
    h.omega_cmd = s->omega_radps;
    h.motor_u = s->motor_u;
    double y[NSTATE], dy[NSTATE];
    pack(s, y);
    veh_loads tmp;
    deriv(m, en, 0, &h, y, dy, L ? L : &tmp);
    if (nu_dot)
        memcpy(nu_dot, dy + 7, 6 * sizeof(double));
}

double veh_kinetic_energy(const veh_model *m, const double nu[6])
{
    double Mn[6];
    lin_mat6_vec(m->M, nu, Mn);
    double e = 0;
    for (int i = 0; i < 6; i++)
        e += nu[i] * Mn[i];
    return 0.5 * e;
}
