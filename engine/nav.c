/* SPDX-License-Identifier: MIT
 * nav.c — dead reckoning and fixes (see nav.h). The filter is deliberately simple: an
 * isotropic position variance grown by the DVL and heading uncertainty over time and
 * shrunk by each fix — the right shape for telling an operator how good the position
 * is, without the full INS error state. */
#include "nav.h"

#include <math.h>
#include <string.h>

/* The stream's next normal (every draw of the filter comes through here, in order). */
static double normal(nav_state *s)
{
    if (s->normals_used == NAV_NORMALS) {
        rng_normals(&s->rng, s->normals, NAV_NORMALS);
        s->normals_used = 0;
    }
    return s->normals[s->normals_used++];
}

nav_def nav_def_default(void)
{
    nav_def d;
    memset(&d, 0, sizeof d);
    d.dvl_bias_sigma_mps = 0.0045;
    d.dvl_noise_mps = 0.01;
    d.dvl_range_m = 30;
    d.heading_bias_sigma_rad = 0.2 * M_PI / 180;
    d.heading_rw_rad_sqrt_s = 0.002 * M_PI / 180;
    d.heading_noise_rad = 0.1 * M_PI / 180;
    d.depth_noise_m = 0.05;
    d.gnss_sigma_m = 3;
    d.acoustic_sigma_m = 2;
    d.seed = 1;
    return d;
}

shl_code nav_init(nav_state *s, const nav_def *d, double x, double y, double z, shl_err *e)
{
    memset(s, 0, sizeof *s);
    if (!(d->dvl_bias_sigma_mps >= 0) || !(d->dvl_noise_mps >= 0) || !(d->dvl_range_m >= 0) ||
        !(d->heading_bias_sigma_rad >= 0) || !(d->heading_rw_rad_sqrt_s >= 0) ||
        !(d->gnss_sigma_m > 0) || !(d->acoustic_sigma_m > 0) || !(d->depth_noise_m >= 0))
        return shl_fail(e, SHL_EINVAL, "navigation", "sensor errors must be ≥ 0 and fix errors > 0");
    rng_seed(&s->rng, d->seed, 0x9a7);
    s->normals_used = NAV_NORMALS;
    s->x = x;
    s->y = y;
    s->z = z;
    s->P = d->gnss_sigma_m * d->gnss_sigma_m;
    s->bias_u = d->dvl_bias_sigma_mps * normal(s);
    s->bias_v = d->dvl_bias_sigma_mps * normal(s);
    s->bias_psi = d->heading_bias_sigma_rad * normal(s);
    s->psi_err = s->bias_psi;
    return SHL_OK;
}

void nav_predict(const nav_def *d, nav_state *s, double vn, double ve, double wn, double we,
                 double psi, double alt, double z_true, double dt)
{
    nav_predict_cs(d, s, vn, ve, wn, we, psi, cos(psi), sin(psi), alt, z_true, dt);
}

void nav_predict_cs(const nav_def *d, nav_state *s, double vn, double ve, double wn, double we,
                    double psi, double c, double sn, double alt, double z_true, double dt)
{
    /* heading error: the bias plus a random walk */
    s->psi_err += d->heading_rw_rad_sqrt_s * sqrt(dt) * normal(s);
    double psi_m = psi + s->psi_err + d->heading_noise_rad * normal(s);
    s->bottom_lock = isfinite(alt) && alt <= d->dvl_range_m;
    /* the DVL measures in body axes: rotate truth in, add bias and noise, rotate out
     * with the measured heading */
    double gn = s->bottom_lock ? vn : wn, ge = s->bottom_lock ? ve : we;
    double ub = c * gn + sn * ge, vb = -sn * gn + c * ge;
    ub += s->bias_u + d->dvl_noise_mps * normal(s);
    vb += s->bias_v + d->dvl_noise_mps * normal(s);
    double cm = cos(psi_m), sm = sin(psi_m);
    double en = cm * ub - sm * vb, ee = sm * ub + cm * vb;
    if (!s->bottom_lock && d->model_aided) {
        /* water-track plus the current learned from the last fixes */
        en += s->cur_n;
        ee += s->cur_e;
    }
    s->x += en * dt;
    s->y += ee * dt;
    s->z = z_true + d->depth_noise_m * normal(s);
    /* variance growth: velocity error (bias and heading) integrated, and the unknown
     * current when water-tracking without the aid. √(a² + b²) rather than hypot: these
     * are speeds, far from overflow, and the library's call was 5 % of a group run */
    double speed = sqrt(en * en + ee * ee), sh = speed * d->heading_bias_sigma_rad;
    double sv = sqrt(d->dvl_bias_sigma_mps * d->dvl_bias_sigma_mps + sh * sh);
    if (!s->bottom_lock) {
        double sc = d->model_aided ? 0.05 : 0.3;
        sv = sqrt(sv * sv + sc * sc);
    }
    s->P += sv * sv * dt * dt + 2 * sqrt(s->P) * sv * dt;
    s->t += dt;
}

void nav_fix(const nav_def *d, nav_state *s, double x_true, double y_true, double sigma)
{
    double mx = x_true + sigma * normal(s), my = y_true + sigma * normal(s);
    double K = s->P / (s->P + sigma * sigma);
    double dx = mx - s->x, dy = my - s->y;
    if (d->model_aided && s->fixes > 0 && s->t > s->last_fix_t + 30) {
        /* the innovation over the time since the last fix is the drift the dead
         * reckoning missed: mostly current when water-tracking */
        double T = s->t - s->last_fix_t;
        s->cur_n += 0.5 * K * dx / T;
        s->cur_e += 0.5 * K * dy / T;
    }
    s->x += K * dx;
    s->y += K * dy;
    s->P *= 1 - K;
    s->fixes++;
    s->last_fix_t = s->t;
}

double nav_error(const nav_state *s, double x_true, double y_true)
{
    double dx = s->x - x_true, dy = s->y - y_true; /* metres: √ is safe, and cheaper than hypot */
    return sqrt(dx * dx + dy * dy);
}
