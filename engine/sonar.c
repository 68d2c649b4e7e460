/* SPDX-License-Identifier: MIT
 * sonar.c — the side-scan's range from the water (see sonar.h).
 *
 * For each horizontal range r on the bottom the eigenray from the sonar is found by
 * shooting (son_trace, bisection on the launch angle), and the sonar equation for the
 * seabed echo (Urick, Principles of Underwater Sound, 3rd ed., ch. 2 and 8; Lurton,
 * An Introduction to Underwater Acoustics, 2nd ed., §3.4 and ch. 8) is
 *   EL = SL − 2 TL + S_b(θ_g) + 10 log A_b + B(θ_launch),
 *   TL = 20 log L + α L / 1000          (spherical spreading on the ray's path L),
 *   A_b = L θ_h · c τ / (2 cos θ_g)      (the patch one pulse ensonifies),
 *   S_b = μ + 10 log sin² θ_g           (Lambert's law, μ by bottom type),
 * against the noise in band N = NL(f) + 10 log(1/τ) − DI and, once the slant range
 * passes the sonar's depth, the surface's reverberation at the same slant range
 * (Chapman & Harris 1962, JASA 34, surface backscattering strength with the wind of
 * the sea state). B is the two-way beam pattern (a Gaussian main lobe, −3 dB one-way at
 * the beam's edges, a −60 dB two-way floor for the side lobes) about the axis, which the
 * vehicle's wave-driven tilt moves. Focusing by refraction is not modelled: spreading
 * is spherical on the ray's length. */
#include "sonar.h"

#include <math.h>
#include <string.h>

#define MAX_SCAN_M 2000.0  /* acoustic range searched out to here */
#define SCAN_STEP_M 0.5
#define G 9.81
#define KNOT 0.514444

son_def son_def_default(void)
{
    /* Shoal's defaults for a REMUS 100-class 900 kHz side-scan. Frequency: the REMUS 100
     * carries a 900 kHz side-scan (VEHICLE-DATA.md); the rest are typical of that class
     * and are Shoal's choice, not a data sheet's: source level 220 dB, pulse 100 µs (about
     * 7.5 cm range resolution), beams 0.3° along and 40° across with the axis 10° down. A
     * 10 dB echo over noise and reverberation is taken as a readable image. */
    return (son_def){.freq_hz = 900e3,
                     .source_level_db = 220,
                     .pulse_s = 100e-6,
                     .beam_h_rad = 0.3 * M_PI / 180,
                     .beam_v_rad = 40 * M_PI / 180,
                     .depression_rad = 10 * M_PI / 180,
                     .threshold_db = 10};
}

double son_absorption_fg(double f, double t, double s, double d, double ph)
{
    double c = 1412 + 3.21 * t + 1.19 * s + 0.0167 * d, tk = t + 273;
    /* boric acid */
    double a1 = 8.86 / c * pow(10, 0.78 * ph - 5);
    double f1 = 2.8 * sqrt(s / 35) * pow(10, 4 - 1245 / tk);
    /* magnesium sulphate */
    double a2 = 21.44 * s / c * (1 + 0.025 * t);
    double p2 = 1 - 1.37e-4 * d + 6.2e-9 * d * d;
    double f2 = 8.17 * pow(10, 8 - 1990 / tk) / (1 + 0.0018 * (s - 35));
    /* pure water */
    double p3 = 1 - 3.83e-5 * d + 4.9e-10 * d * d;
    double a3 = t <= 20 ? 4.937e-4 - 2.59e-5 * t + 9.11e-7 * t * t - 1.5e-8 * t * t * t
                        : 3.964e-4 - 1.146e-5 * t + 1.45e-7 * t * t - 6.5e-10 * t * t * t;
    return a1 * f1 * f * f / (f1 * f1 + f * f) + a2 * p2 * f2 * f * f / (f2 * f2 + f * f) + a3 * p3 * f * f;
}

double son_absorption_am(double f, double t, double s, double d, double ph)
{
    double z = d / 1000;
    double f1 = 0.78 * sqrt(s / 35) * exp(t / 26), f2 = 42 * exp(t / 17);
    return 0.106 * f1 * f * f / (f1 * f1 + f * f) * exp((ph - 8) / 0.56) +
           0.52 * (1 + t / 43) * (s / 35) * f2 * f * f / (f2 * f2 + f * f) * exp(-z / 6) +
           0.00049 * f * f * exp(-(t / 27 + z / 17));
}

/* The profile as knots (depth, speed), at least one; held constant beyond its ends. */
static int knots(const msn_hydrology *h, const double **z, const double **c, double *one_z, double *one_c)
{
    if (h->n_ssp > 0) {
        *z = h->ssp_depth_m;
        *c = h->ssp_speed_mps;
        return h->n_ssp;
    }
    *one_z = 0;
    *one_c = h->sound_speed_mps > 0 ? h->sound_speed_mps : 1500;
    *z = one_z;
    *c = one_c;
    return 1;
}

static double speed_at(const double *zk, const double *ck, int n, double z)
{
    if (z <= zk[0] || n == 1)
        return ck[0];
    for (int i = 1; i < n; i++)
        if (z <= zk[i])
            return ck[i - 1] + (ck[i] - ck[i - 1]) * (z - zk[i - 1]) / (zk[i] - zk[i - 1]);
    return ck[n - 1];
}

int son_trace(const msn_hydrology *h, double z_s, double theta0, double *x_m, double *path_m, double *graze_rad)
{
    const double *zk, *ck;
    double oz, oc;
    int n = knots(h, &zk, &ck, &oz, &oc);
    double zb = h->depth_m;
    double c0 = speed_at(zk, ck, n, z_s);
    double xi = cos(theta0) / c0; /* Snell's invariant cos θ / c */
    /* the layer boundaries between the sonar and the bottom */
    double bounds[MSN_MAX_SSP + 2];
    int nb = 0;
    bounds[nb++] = z_s;
    for (int i = 0; i < n; i++)
        if (zk[i] > z_s && zk[i] < zb)
            bounds[nb++] = zk[i];
    bounds[nb++] = zb;
    double x = 0, s = 0, th = theta0;
    for (int i = 0; i + 1 < nb; i++) {
        double za = bounds[i], zbb = bounds[i + 1];
        double ca = speed_at(zk, ck, n, za), cb = speed_at(zk, ck, n, zbb);
        double cosb = xi * cb;
        if (cosb >= 1)
            return 0; /* the ray turns in this layer: it never reaches the bottom */
        double tha = acos(fmin(1, xi * ca)), thb = acos(cosb);
        double g = (cb - ca) / (zbb - za);
        if (fabs(g) < 1e-9) {
            /* straight in an isovelocity layer */
            x += (zbb - za) / tan(thb);
            s += (zbb - za) / sin(thb);
        } else {
            /* a circular arc of radius 1/(ξ|g|) (Jensen et al., Computational Ocean
             * Acoustics, §3.2): Δx = (sin θa − sin θb)/(ξ g), Δs = (θa − θb)/(ξ g) */
            x += (sin(tha) - sin(thb)) / (xi * g);
            s += (tha - thb) / (xi * g);
        }
        th = thb;
    }
    *x_m = x;
    *path_m = s;
    *graze_rad = th;
    return 1;
}

/* The eigenray to horizontal range r: launch angle in [lo, π/2) by bisection (x falls
 * as the angle steepens). 0 when r is beyond what the rays reach. */
static int eigenray(const msn_hydrology *h, double z_s, double lo, double r, double *theta0, double *path,
                    double *graze)
{
    double a = lo, b = M_PI / 2 - 1e-9, x, p, g;
    if (!son_trace(h, z_s, a, &x, &p, &g) || x < r)
        return 0;
    for (int it = 0; it < 80; it++) {
        double m = 0.5 * (a + b);
        if (son_trace(h, z_s, m, &x, &p, &g) && x > r)
            a = m;
        else
            b = m;
    }
    *theta0 = 0.5 * (a + b);
    return son_trace(h, z_s, *theta0, &x, path, graze);
}

/* Lambert's parameter μ by bottom type: indicative values for high frequencies and
 * moderate grazing (Lurton 2010 §3.4; APL-UW High-Frequency Ocean Environmental
 * Acoustic Models Handbook, 1994, ch. IV), "unknown" taken as muddy sand. */
static double lambert_mu(const char *bottom)
{
    static const struct { const char *name; double mu; } T[] = {
        {"rock", -17}, {"gravel", -22}, {"sand", -27}, {"mixed", -27}, {"shell", -24},
        {"silt", -33}, {"mud", -37}, {"clay", -37}, {"unknown", -30},
    };
    for (size_t i = 0; i < sizeof T / sizeof T[0]; i++)
        if (!strcmp(bottom, T[i].name))
            return T[i].mu;
    return -30;
}

/* Douglas sea state → wind speed (knots) and significant wave height (m): the middle of
 * each state's band in the WMO code 3700 table with its Beaufort equivalent (Bowditch,
 * The American Practical Navigator, 2019, Table 3.7); Shoal's mapping. */
static const double SS_WIND_KN[10] = {0, 3, 8, 13, 18, 24, 30, 40, 50, 60};
static const double SS_HS_M[10] = {0, 0.05, 0.3, 0.9, 1.9, 3.2, 5.0, 7.5, 11.5, 14};

/* Knudsen's wind-noise spectrum level at 1 kHz by sea state (Urick, 3rd ed., Fig.
 * 7.5), falling 17 dB a decade above; Mellen's thermal noise −15 + 20 log f_kHz. */
static double noise_spectrum_db(int ss, double f_khz)
{
    static const double NL1K[10] = {44.5, 50, 55, 61.5, 64.5, 66.5, 68.5, 70, 71.5, 73};
    double wind = NL1K[ss < 0 ? 0 : ss > 9 ? 9 : ss] - 17 * log10(f_khz);
    double thermal = -15 + 20 * log10(f_khz);
    return 10 * log10(pow(10, wind / 10) + pow(10, thermal / 10));
}

double son_noise_spectrum_db(int sea_state, double f_khz) { return noise_spectrum_db(sea_state, f_khz); }

/* Chapman–Harris surface backscattering strength at grazing θ, wind w knots, f Hz,
 * held within [−70, −20] dB: the fit is for 0.4–6.4 kHz and is extrapolated here. */
static double surface_backscatter_db(double graze, double wind_kn, double f_hz)
{
    if (wind_kn < 0.5)
        return -70;
    double beta = 107 * pow(wind_kn * cbrt(f_hz), -0.58);
    double deg = fmax(0.1, graze * 180 / M_PI);
    double sdb = 3.3 * beta * log10(deg / 30) - 42.4 * log10(beta) + 2.6;
    return fmin(-20, fmax(-70, sdb));
}

/* Two-way beam pattern at elevation el (up positive) about an axis at −dep. */
static double beam_db(const son_def *s, double el, double dep)
{
    double u = (el + dep) / (0.5 * s->beam_v_rad);
    return fmax(-60, -2 * 3 * u * u);
}

static double power_sum_db(double a, double b) { return 10 * log10(pow(10, a / 10) + pow(10, b / 10)); }

shl_code son_performance(const son_def *s, const msn_hydrology *h, double altitude_m, double set_range_m,
                         son_perf *out, shl_err *e)
{
    memset(out, 0, sizeof *out);
    if (!(s->freq_hz > 0) || !(s->pulse_s > 0) || !(s->beam_h_rad > 0) || !(s->beam_v_rad > 0))
        return shl_fail(e, SHL_EINVAL, "sonar", "frequency, pulse and beamwidths must be > 0");
    if (!(altitude_m > 0) || !(altitude_m < h->depth_m))
        return shl_fail(e, SHL_EINVAL, "requirements.altitude_m", "%.1f m is not above the %.1f m deep bottom",
                        altitude_m, h->depth_m);
    if (!(set_range_m > 0))
        return shl_fail(e, SHL_EINVAL, "requirements.range_m", "must be > 0");
    double z_s = h->depth_m - altitude_m;
    double t = isfinite(h->temperature_c) ? h->temperature_c : 10;   /* Shoal's defaults: */
    double sal = isfinite(h->salinity_psu) ? h->salinity_psu : 35;   /* a temperate shelf sea */
    out->temperature_c = t;
    out->salinity_psu = sal;
    double f_khz = s->freq_hz / 1000;
    /* absorption over the water the pulse crosses: its mean depth */
    double alpha = son_absorption_fg(f_khz, t, sal, 0.5 * (z_s + h->depth_m), 8);
    out->absorption_db_km = alpha;
    const double *zk, *ck;
    double oz, oc;
    int n = knots(h, &zk, &ck, &oz, &oc);
    double c_s = speed_at(zk, ck, n, z_s);
    /* the flattest ray that still reaches the bottom: horizontal, unless the speed
     * rises below the sonar (then the ray whose turning depth is the bottom) */
    double c_max = c_s;
    for (int i = 0; i < n; i++)
        if (zk[i] > z_s && zk[i] < h->depth_m)
            c_max = fmax(c_max, ck[i]);
    c_max = fmax(c_max, speed_at(zk, ck, n, h->depth_m));
    double lo = c_max > c_s ? acos(c_s / c_max) + 1e-7 : 1e-6;
    double xg, pg, gg;
    out->geometric_range_m = c_max > c_s && son_trace(h, z_s, lo, &xg, &pg, &gg) ? xg : INFINITY;
    /* the vehicle's tilt: rms wave slope k Hs/4 at the wave's peak, decayed e^{−kz} to
     * survey depth (deep-water dispersion; Tp from Hs by the Pierson–Moskowitz relation
     * Tp ≈ 4.5 √Hs, Shoal's mapping) */
    int ss = h->sea_state < 0 ? 0 : h->sea_state > 9 ? 9 : h->sea_state;
    double hs = SS_HS_M[ss];
    double tp = hs > 0 ? 4.5 * sqrt(hs) : 0;
    double k = tp > 0 ? pow(2 * M_PI / tp, 2) / G : 0;
    out->tilt_rad = k > 0 ? k * hs / 4 * exp(-k * z_s) : 0;
    /* the far edge loses first when the axis tilts up by the rms tilt */
    double dep = s->depression_rad + out->tilt_rad;
    double di = 10 * log10(4 * M_PI / (s->beam_h_rad * s->beam_v_rad));
    double nl = noise_spectrum_db(ss, f_khz) + 10 * log10(1 / s->pulse_s) - di;
    out->noise_db = nl;
    double mu = lambert_mu(h->bottom);
    double wind = SS_WIND_KN[ss];
    double acoustic = INFINITY, snr_set = NAN, reverb_at_cut = -INFINITY;
    int below = 0;
    for (double r = SCAN_STEP_M; r <= MAX_SCAN_M; r += SCAN_STEP_M) {
        double th0, path, graze;
        if (!(r < out->geometric_range_m) || !eigenray(h, z_s, lo, r, &th0, &path, &graze))
            break;
        double c_b = speed_at(zk, ck, n, h->depth_m);
        double tl = 20 * log10(path) + alpha * path / 1000;
        double area = path * s->beam_h_rad * c_b * s->pulse_s / (2 * cos(graze));
        double el = s->source_level_db - 2 * tl + mu + 10 * log10(fmax(1e-12, pow(sin(graze), 2))) +
                    10 * log10(area) + beam_db(s, -th0, dep);
        double rl = -INFINITY;
        if (path > z_s) {
            double gs = asin(z_s / path);
            double as = path * s->beam_h_rad * c_s * s->pulse_s / (2 * cos(gs));
            rl = s->source_level_db - 2 * (20 * log10(path) + alpha * path / 1000) +
                 surface_backscatter_db(gs, wind, s->freq_hz) + 10 * log10(as) + beam_db(s, gs, dep);
        }
        double snr = el - (isfinite(rl) ? power_sum_db(nl, rl) : nl);
        if (r <= set_range_m)
            snr_set = snr;
        if (snr < s->threshold_db) {
            if (!below) {
                acoustic = r - SCAN_STEP_M;
                reverb_at_cut = rl;
            }
            below = 1;
            if (r > set_range_m && r > acoustic + 50)
                break; /* it stays below: the echo only weakens farther out */
        } else {
            below = 0;
            acoustic = INFINITY;
        }
    }
    out->acoustic_range_m = acoustic;
    out->echo_snr_db_at_setting = snr_set;
    out->range_m = fmin(set_range_m, fmin(acoustic, out->geometric_range_m));
    if (out->range_m >= set_range_m)
        out->limit = SON_LIMIT_SETTING;
    else if (out->geometric_range_m <= acoustic)
        out->limit = SON_LIMIT_REFRACTION;
    else
        out->limit = reverb_at_cut > nl ? SON_LIMIT_REVERB : SON_LIMIT_NOISE;
    return SHL_OK;
}

const char *son_limit_name(son_limit l)
{
    static const char *const N[] = {"the range setting", "noise", "surface reverberation", "refraction (shadow zone)"};
    return (int)l >= 0 && l <= SON_LIMIT_REFRACTION ? N[l] : "?";
}
