/* SPDX-License-Identifier: MIT
 * sonar.h — what the water lets a side-scan see (issue 22): the effective range per
 * side over one area, from the sonar equation along the ray that reaches each point
 * of the bottom. The water's part: the sound-speed profile (rays traced through it:
 * refraction, and the shadow beyond the ray that grazes the bottom), absorption at the
 * sonar's frequency (Francois & Garrison 1982), the bottom type (Lambert backscatter),
 * the sea state (wind noise, surface reverberation in shallow water, and the vehicle's
 * wave-driven tilt). The sonar's part is a son_def, its defaults a 900 kHz side-scan of
 * the REMUS 100 class (son_def_default; every default is stated there).
 *
 * The effective range is min(the sonar's range setting, the acoustic range where the
 * seabed echo falls to detection_threshold_db above noise and reverberation, the
 * geometric range the rays reach); son_perf says which limits it. Units SI, angles in
 * radians, levels in dB (re 1 µPa, 1 m). No I/O, no allocation. */
#ifndef SHOAL_ENGINE_SONAR_H
#define SHOAL_ENGINE_SONAR_H

#include "mission.h"

typedef struct son_def {
    double freq_hz;            /* centre frequency */
    double source_level_db;    /* dB re 1 µPa at 1 m on the beam's axis */
    double pulse_s;            /* pulse length τ: range resolution cτ/2, bandwidth 1/τ */
    double beam_h_rad;         /* along-track (horizontal) beamwidth, −3 dB */
    double beam_v_rad;         /* across-track (vertical) beamwidth, −3 dB */
    double depression_rad;     /* the beam's axis below the horizontal */
    double threshold_db;       /* echo over noise and reverberation an operator reads as image */
} son_def;

typedef enum son_limit {
    SON_LIMIT_SETTING = 0,     /* the sonar's range setting (the water allows more) */
    SON_LIMIT_NOISE,           /* spreading and absorption bring the echo down to the noise */
    SON_LIMIT_REVERB,          /* surface reverberation (shallow water, rough sea) */
    SON_LIMIT_REFRACTION       /* no ray reaches the bottom beyond: a shadow zone */
} son_limit;

typedef struct son_perf {
    double range_m;            /* effective range per side */
    double acoustic_range_m;   /* where the echo falls to the threshold (INFINITY: not within 2 km) */
    double geometric_range_m;  /* the farthest bottom point a ray reaches (INFINITY: every one) */
    son_limit limit;
    double absorption_db_km;   /* at the sonar's frequency, over the water between sonar and bottom */
    double temperature_c, salinity_psu; /* as used (the area's, or the defaults) */
    double noise_db;           /* in band, after the receiver's directivity */
    double tilt_rad;           /* rms wave-driven tilt at survey depth, taken off the beam's axis */
    double echo_snr_db_at_setting; /* echo over noise and reverberation at the range setting */
} son_perf;

/** The defaults (a 900 kHz side-scan of the REMUS 100 class; the values are Shoal's
 *  choice where no data sheet is quoted, and named as such in sonar.c). */
son_def son_def_default(void);

/** Francois & Garrison (1982, JASA 72(6) eq. 3 with Part I's pure-water term) volume
 *  absorption in dB/km at f kHz, temperature T °C, salinity S psu, depth D m, pH. */
double son_absorption_fg(double f_khz, double t_c, double s_psu, double d_m, double ph);

/** Ainslie & McColm (1998, JASA 103(3)): the simplified absorption formula, an
 *  independent check on son_absorption_fg (within 10 % of it from 100 Hz to 1 MHz). */
double son_absorption_am(double f_khz, double t_c, double s_psu, double d_m, double ph);

/** The ambient noise spectrum level, dB re 1 µPa²/Hz, at f kHz and Douglas sea state:
 *  Knudsen's wind noise (Urick, 3rd ed., Fig. 7.5, −17 dB a decade above 1 kHz) and
 *  Mellen's thermal noise. */
double son_noise_spectrum_db(int sea_state, double f_khz);

/** The ray launched from depth z_s at angle theta0 below the horizontal, traced through
 *  hydrology h's sound-speed profile (piecewise linear; constant speed without one;
 *  held constant beyond its ends) down to the bottom at h->depth_m: its horizontal
 *  distance, path length and grazing angle there. 0 when it turns before reaching the
 *  bottom (a refracted ray that never touches it). */
int son_trace(const msn_hydrology *h, double z_s, double theta0, double *x_m, double *path_m, double *graze_rad);

/** The side-scan's performance over an area of hydrology h, flown at altitude_m above
 *  the bottom with range setting set_range_m. SHL_EINVAL naming the field for an
 *  altitude not above the bottom or a bad son_def. */
shl_code son_performance(const son_def *s, const msn_hydrology *h, double altitude_m, double set_range_m,
                         son_perf *out, shl_err *e);

/** "the range setting", "noise", "surface reverberation", "refraction (shadow zone)". */
const char *son_limit_name(son_limit l);

#endif
