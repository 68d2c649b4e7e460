/* SPDX-License-Identifier: MIT
 * env.c — currents, waves and density (see env.h for the model and its sources). */
#include "env.h"

#include <math.h>
#include <string.h>

#include "rng.h"

env_def env_def_default(void)
{
    env_def d;
    memset(&d, 0, sizeof d);
    d.rho_kgm3 = 1025.0;
    d.gravity = 9.81;
    return d;
}

/* DNV-RP-C205 (2010) eq. 3.5.5.1: S_J(ω) = A_γ S_PM(ω) γ^{exp(−(ω − ω_p)² / (2σ²ω_p²))},
 * S_PM = 5/16 Hs² ω_p⁴ ω⁻⁵ exp(−5/4 (ω/ω_p)⁻⁴), A_γ = 1 − 0.287 ln γ, σ = 0.07 below the
 * peak and 0.09 above, γ = 3.3 (the mean of the JONSWAP experiment, Hasselmann et al.
 * 1973). */
double env_jonswap(double hs, double tp, double w)
{
    if (w <= 0 || tp <= 0)
        return 0;
    const double gamma = 3.3;
    double wp = 2 * M_PI / tp;
    double sigma = w <= wp ? 0.07 : 0.09;
    double a_gamma = 1 - 0.287 * log(gamma); /* normalises m0 to Hs²/16 */
    double r = exp(-(w - wp) * (w - wp) / (2 * sigma * sigma * wp * wp));
    return a_gamma * 5.0 / 16.0 * hs * hs * pow(wp, 4) * pow(w, -5) *
           exp(-1.25 * pow(wp / w, 4)) * pow(gamma, r);
}

void env_jonswap_from_wind(double u10, double fetch, double *hs, double *tp)
{
    /* Dimensionless fetch-limited growth: g Hs / U² = 0.0016 √(gF/U²),
     * ω_p = 22 (g² / (U F))^{1/3}. */
    const double g = 9.81;
    if (u10 <= 0 || fetch <= 0) {
        *hs = 0;
        *tp = 0;
        return;
    }
    double xi = g * fetch / (u10 * u10);
    *hs = 0.0016 * sqrt(xi) * u10 * u10 / g;
    double wp = 22.0 * cbrt(g * g / (u10 * fetch));
    *tp = 2 * M_PI / wp;
}

static int bad(double v)
{
    return !isfinite(v);
}

/* The wavenumber of frequency w in water of depth h (h ≤ 0: deep): ω² = g k tanh(k h),
 * by Newton from the deep-water root (converges in a few steps; k tanh(kh) is concave). */
static double wavenumber(double w, double g, double h)
{
    double k = w * w / g;
    if (!(h > 0) || k * h > 20)
        return k;
    for (int it = 0; it < 50; it++) {
        double th = tanh(k * h);
        double f = g * k * th - w * w;
        double df = g * (th + k * h * (1 - th * th));
        double dk = f / df;
        k -= dk;
        if (fabs(dk) < 1e-12 * k)
            break;
    }
    return k;
}

/* The components of a JONSWAP sea: ENV_WAVE_N equal bins over 0.5…3 ω_p (below 0.5 ω_p
 * the spectrum holds under 1e-6 of m0; above 3 ω_p its ω⁻⁵ tail about 1.5 %, which the
 * rescaling gives back to the modelled band, and those short waves decay within a ninth
 * of the peak's depth), each at a seeded frequency inside its bin so the sum never
 * repeats, with a seeded phase. */
static void set_up_waves(env *e)
{
    const env_def *d = &e->def;
    rng r;
    rng_seed(&r, d->seed, 0x57a7e);
    double wp = 2 * M_PI / d->wave_tp_s, w_lo = 0.5 * wp, w_hi = 3.0 * wp;
    double dw = (w_hi - w_lo) / ENV_WAVE_N, m0 = 0;
    e->wave_depth_m = d->floor_m > 0 ? d->floor_m : 0;
    e->cos_b = cos(d->wave_toward_rad);
    e->sin_b = sin(d->wave_toward_rad);
    for (int i = 0; i < ENV_WAVE_N; i++) {
        double w = w_lo + (i + rng_uniform(&r)) * dw;
        e->ww[i] = w;
        e->wa[i] = sqrt(2 * env_jonswap(d->wave_hs_m, d->wave_tp_s, w) * dw);
        e->wph[i] = 2 * M_PI * rng_uniform(&r);
        e->wk[i] = wavenumber(w, d->gravity, e->wave_depth_m);
        m0 += 0.5 * e->wa[i] * e->wa[i];
    }
    double scale = m0 > 0 ? d->wave_hs_m / 4.0 / sqrt(m0) : 0;
    for (int i = 0; i < ENV_WAVE_N; i++)
        e->wa[i] *= scale;
    e->n_waves = ENV_WAVE_N;
    e->ramp_s = 5 * d->wave_tp_s;
}

/* Airy kinematics of every component at p, t_off after the present time. With
 * θ = ω t − k ξ + ε (ξ the distance along the travel direction) and depth profiles F, G
 * (deep water: both e^{−k z}; depth h: cosh k(h−z) / sinh kh and sinh k(h−z) / sinh kh),
 * the horizontal velocity is a ω F cos θ along β and the downward one a ω G sin θ (so
 * the surface rises at ∂ζ/∂t). Along the path dθ/dt = ω − k ξ̇, dF/dz = −k G and
 * dG/dz = −k F, which gives the exact acceleration below. */
static void add_waves(const env *e, double t_off, const double p[3], double xdot, double ydot,
                      double zdot, double v[3], double a[3])
{
    double depth = p[2] > 0 ? p[2] : 0, h = e->wave_depth_m;
    if (h > 0 && depth > h)
        depth = h;
    double t = e->t_s + t_off;
    double xi = p[0] * e->cos_b + p[1] * e->sin_b, xidot = xdot * e->cos_b + ydot * e->sin_b;
    double uh = 0, duh = 0, wd = 0, dwd = 0;
    for (int i = 0; i < e->n_waves; i++) {
        double k = e->wk[i], w = e->ww[i], F, G;
        if (h > 0 && k * h < 20) {
            double sh = sinh(k * h);
            F = cosh(k * (h - depth)) / sh;
            G = sinh(k * (h - depth)) / sh;
        } else {
            if (k * depth > 40)
                continue; /* below e^{-40}: nothing left of this component */
            F = G = exp(-k * depth);
        }
        double th = w * t - k * xi + e->wph[i];
        double c = cos(th), s = sin(th), aw = e->wa[i] * w, om = w - k * xidot;
        uh += aw * F * c;
        wd += aw * G * s;
        duh += aw * (-k * G * zdot * c - F * s * om);
        dwd += aw * (-k * F * zdot * s + G * c * om);
    }
    /* The sea is ramped in over its first 5 T_p, r = ½(1 − cos πt/T_r), as a wave tank's
     * paddle starts: a vehicle released at rest into a running sea would keep the
     * mismatch as a drift (at millimetres per second nothing damps it), which the calm
     * start of a real run does not have. The product rule keeps a the exact rate. */
    if (t < e->ramp_s) {
        double f = t > 0 ? M_PI * t / e->ramp_s : 0;
        double r = 0.5 * (1 - cos(f)), rdot = t > 0 ? 0.5 * M_PI / e->ramp_s * sin(f) : 0;
        duh = r * duh + rdot * uh;
        dwd = r * dwd + rdot * wd;
        uh *= r;
        wd *= r;
    }
    v[0] += uh * e->cos_b;
    v[1] += uh * e->sin_b;
    v[2] += wd;
    a[0] += duh * e->cos_b;
    a[1] += duh * e->sin_b;
    a[2] += dwd;
}

shl_code env_init(env *e, const env_def *def, double dt, shl_err *err)
{
    memset(e, 0, sizeof *e);
    if (!(dt > 0) || bad(dt))
        return shl_fail(err, SHL_EINVAL, "dt", "time step must be > 0");
    if (bad(def->rho_kgm3) || def->rho_kgm3 < 900 || def->rho_kgm3 > 1100)
        return shl_fail(err, SHL_EINVAL, "rho_kgm3", "water density must be 900..1100 kg/m³");
    if (bad(def->gravity) || def->gravity < 9.7 || def->gravity > 9.9)
        return shl_fail(err, SHL_EINVAL, "gravity", "gravity must be 9.7..9.9 m/s²");
    if (bad(def->floor_m) || def->floor_m > 11000)
        return shl_fail(err, SHL_EINVAL, "floor_m", "sea floor depth must be ≤ 11000 m");
    if (def->n_layers < 0 || def->n_layers > ENV_MAX_LAYERS)
        return shl_fail(err, SHL_EINVAL, "current", "at most %d current layers", ENV_MAX_LAYERS);
    for (int i = 0; i < def->n_layers; i++) {
        const env_layer *l = &def->layers[i];
        if (bad(l->depth_m) || bad(l->speed_mps) || bad(l->toward_rad) || l->speed_mps < 0 ||
            l->speed_mps > 10 || l->depth_m < 0)
            return shl_fail(err, SHL_EINVAL, "current",
                            "layer %d: depth ≥ 0 and speed 0..10 m/s required", i);
        if (i > 0 && !(l->depth_m > def->layers[i - 1].depth_m))
            return shl_fail(err, SHL_EINVAL, "current", "layer depths must increase");
        e->layer_n[i] = l->speed_mps * cos(l->toward_rad);
        e->layer_e[i] = l->speed_mps * sin(l->toward_rad);
    }
    if (bad(def->wave_hs_m) || def->wave_hs_m < 0 || def->wave_hs_m > 20)
        return shl_fail(err, SHL_EINVAL, "waves.hs_m", "Hs must be 0..20 m");
    if (def->wave_hs_m > 0 && (bad(def->wave_tp_s) || def->wave_tp_s < 1 || def->wave_tp_s > 30))
        return shl_fail(err, SHL_EINVAL, "waves.tp_s", "Tp must be 1..30 s");
    if (def->wave_hs_m > 0 && def->floor_m > 0 && def->floor_m < 1)
        return shl_fail(err, SHL_EINVAL, "floor_m", "waves need a water depth of at least 1 m");
    e->def = *def;
    e->dt_s = dt;
    if (def->wave_hs_m > 0)
        set_up_waves(e);
    return SHL_OK;
}

void env_step(env *e)
{
    e->t_s += e->dt_s;
}

double env_wave_m0(const env *e)
{
    double m0 = 0;
    for (int i = 0; i < e->n_waves; i++)
        m0 += 0.5 * e->wa[i] * e->wa[i];
    return m0;
}

double env_wave_correlation(const env *e, double dx, double dy)
{
    double along = dx * e->cos_b + dy * e->sin_b, num = 0, den = 0;
    for (int i = 0; i < e->n_waves; i++) {
        double a2 = e->wa[i] * e->wa[i];
        num += a2 * cos(e->wk[i] * along);
        den += a2;
    }
    return den > 0 ? num / den : 0;
}

double env_wave_elevation(const env *e, double x, double y)
{
    double along = x * e->cos_b + y * e->sin_b, z = 0;
    for (int i = 0; i < e->n_waves; i++)
        z += e->wa[i] * cos(e->ww[i] * e->t_s - e->wk[i] * along + e->wph[i]);
    if (e->t_s < e->ramp_s) /* ramped in as the velocities are (add_waves) */
        z *= 0.5 * (1 - cos(M_PI * e->t_s / e->ramp_s));
    return z;
}

void env_water_velocity(const env *e, double t_off, const double p[3], const double pdot[3],
                        double v[3], double a[3])
{
    double z = p[2];
    double xdot = pdot ? pdot[0] : 0, ydot = pdot ? pdot[1] : 0, zdot = pdot ? pdot[2] : 0;
    v[0] = v[1] = v[2] = 0;
    a[0] = a[1] = a[2] = 0;
    const env_def *d = &e->def;
    int n = d->n_layers;
    if (n == 1) {
        v[0] = e->layer_n[0];
        v[1] = e->layer_e[0];
    } else if (n > 1) {
        if (z <= d->layers[0].depth_m) {
            v[0] = e->layer_n[0];
            v[1] = e->layer_e[0];
        } else if (z >= d->layers[n - 1].depth_m) {
            v[0] = e->layer_n[n - 1];
            v[1] = e->layer_e[n - 1];
        } else {
            int i = 0;
            while (i < n - 2 && z > d->layers[i + 1].depth_m)
                i++;
            double dz = d->layers[i + 1].depth_m - d->layers[i].depth_m;
            double f = (z - d->layers[i].depth_m) / dz;
            double gn = (e->layer_n[i + 1] - e->layer_n[i]) / dz;
            double ge = (e->layer_e[i + 1] - e->layer_e[i]) / dz;
            v[0] = e->layer_n[i] + f * (e->layer_n[i + 1] - e->layer_n[i]);
            v[1] = e->layer_e[i] + f * (e->layer_e[i + 1] - e->layer_e[i]);
            a[0] = gn * zdot; /* shear seen by a vehicle changing depth */

            a[1] = ge * zdot;
        }
    }
    if (e->n_waves > 0)
        add_waves(e, t_off, p, xdot, ydot, zdot, v, a);
}
