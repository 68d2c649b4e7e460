/* SPDX-License-Identifier: MIT
 * guidance.c — waypoint missions flown by integral line-of-sight guidance (see
 * guidance.h). It owns the mission's progress in gdn_state: which leg, which phase,
 * the ILOS integral, the on-station timers and the lane statistics. Each step first
 * advances the on-station timers, then consumes every waypoint the vehicle has already
 * reached, and only then computes the set point, so a step never commands toward a
 * waypoint that is behind the vehicle. */
#include "guidance.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define GDN_MAX_SPEED_MPS 10.0
#define GDN_MAX_DEPTH_M 11000.0 /* as env.h's floor: the deepest sea */

/* Field path of one waypoint's member, "waypoints[3].speed_mps"; the name a mission
 * file would use, so a user can find it. */
static const char *wp_field(char *buf, size_t n, int i, const char *member)
{
    snprintf(buf, n, "waypoints[%d]%s%s", i, member[0] ? "." : "", member);
    return buf;
}

static shl_code check_waypoint(const gdn_waypoint *w, int i, shl_err *e)
{
    char f[96];
    if (!isfinite(w->x_m))
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "x_m"), "must be a finite number");
    if (!isfinite(w->y_m))
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "y_m"), "must be a finite number");
    if (w->vert != GDN_DEPTH && w->vert != GDN_ALTITUDE)
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "vert"), "must be depth or altitude, got %d",
                        (int)w->vert);
    /* depth is checked in altitude mode too: the autopilot falls back to it when the
     * sea floor is unknown */
    if (!(w->depth_m >= 0 && w->depth_m <= GDN_MAX_DEPTH_M))
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "depth_m"), "must be in [0, %g] m, got %g",
                        GDN_MAX_DEPTH_M, w->depth_m);
    if (!(w->altitude_m >= 0 && w->altitude_m <= GDN_MAX_DEPTH_M) ||
        (w->vert == GDN_ALTITUDE && !(w->altitude_m > 0)))
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "altitude_m"),
                        "must be in %s, %g] m, got %g", w->vert == GDN_ALTITUDE ? "(0" : "[0",
                        GDN_MAX_DEPTH_M, w->altitude_m);
    if (!(w->speed_mps > 0 && w->speed_mps <= GDN_MAX_SPEED_MPS))
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "speed_mps"), "must be in (0, %g] m/s, got %g",
                        GDN_MAX_SPEED_MPS, w->speed_mps);
    if (w->action != GDN_PASS && w->action != GDN_LANE && w->action != GDN_LOITER && w->action != GDN_SURFACE)
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "action"),
                        "must be pass, lane, loiter or surface, got %d", (int)w->action);
    if (!isfinite(w->loiter_radius_m) || w->loiter_radius_m < 0 ||
        (w->action == GDN_LOITER && !(w->loiter_radius_m > 0)))
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "loiter_radius_m"), "must be %s, got %g",
                        w->action == GDN_LOITER ? "> 0 for a loiter" : "≥ 0", w->loiter_radius_m);
    if (!(w->hold_s >= 0) || !isfinite(w->hold_s))
        return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, "hold_s"), "must be a finite time ≥ 0 s, got %g",
                        w->hold_s);
    return SHL_OK;
}

shl_code gdn_def_check(const gdn_def *d, shl_err *e)
{
    if (!d)
        return shl_fail(e, SHL_EINVAL, "", "no mission given");
    if (d->n < 1 || d->n > GDN_MAX_WP)
        return shl_fail(e, SHL_EINVAL, "waypoints", "need 1..%d waypoints, got %d", GDN_MAX_WP, d->n);
    if (!(d->accept_radius_m > 0) || !isfinite(d->accept_radius_m))
        return shl_fail(e, SHL_EINVAL, "accept_radius_m", "must be a finite distance > 0 m, got %g",
                        d->accept_radius_m);
    if (!(d->lookahead_m > 0) || !isfinite(d->lookahead_m))
        return shl_fail(e, SHL_EINVAL, "lookahead_m", "must be a finite distance > 0 m, got %g", d->lookahead_m);
    if (!(d->ilos_gain >= 0) || !isfinite(d->ilos_gain))
        return shl_fail(e, SHL_EINVAL, "ilos_gain", "must be finite and ≥ 0 (0 = plain LOS), got %g", d->ilos_gain);
    if (!(d->max_yint >= 0) || !isfinite(d->max_yint) || (d->ilos_gain > 0 && !(d->max_yint > 0)))
        return shl_fail(e, SHL_EINVAL, "max_yint", "must be finite and %s, got %g",
                        d->ilos_gain > 0 ? "> 0 with an integral gain" : "≥ 0", d->max_yint);
    if (!(d->surface_depth_m >= 0 && d->surface_depth_m < GDN_SURFACE_DEPTH_M))
        return shl_fail(e, SHL_EINVAL, "surface_depth_m", "must be in [0, %g) m, got %g", GDN_SURFACE_DEPTH_M,
                        d->surface_depth_m);
    for (int i = 0; i < d->n; i++) {
        shl_code rc = check_waypoint(&d->wp[i], i, e);
        if (rc != SHL_OK)
            return rc;
        /* a leg shorter than this has no direction to follow */
        if (i > 0 && hypot(d->wp[i].x_m - d->wp[i - 1].x_m, d->wp[i].y_m - d->wp[i - 1].y_m) < GDN_MIN_LEG_M) {
            char f[96];
            return shl_fail(e, SHL_EINVAL, wp_field(f, sizeof f, i, ""),
                            "is within %g m of waypoint %d: consecutive waypoints must differ", GDN_MIN_LEG_M,
                            i - 1);
        }
    }
    return SHL_OK;
}

void gdn_init(gdn_state *s)
{
    memset(s, 0, sizeof *s);
    s->phase = GDN_TRANSIT;
}

double gdn_lane_rms(const gdn_state *s)
{
    return s->lane_samples > 0 ? sqrt(s->lane_xte_sum_sq / (double)s->lane_samples) : NAN;
}

const char *gdn_phase_name(int phase)
{
    switch (phase) {
    case GDN_TRANSIT: return "transit";
    case GDN_LOITERING: return "loitering";
    case GDN_SURFACING: return "surfacing";
    case GDN_DONE: return "done";
    }
    return "unknown";
}

/* Geometry of the current leg: path angle, cross-track error, along-track distance
 * left and the offset to the waypoint (rx, ry). */
typedef struct leg_geom {
    double pi_p, y_e, remaining, rx, ry, length;
} leg_geom;

/* Is the waypoint farther than r, hypot(rx, ry) > r? hypot is never below the larger
 * of |rx| and |ry| (both are doubles at or under the true length, and hypot rounds
 * faithfully), so when either passes r the answer is yes without the hypot, as it
 * would have been with it. */
static int farther_than(double rx, double ry, double r)
{
    return fabs(rx) > r || fabs(ry) > r || hypot(rx, ry) > r;
}

static leg_geom leg_geometry(const gdn_def *d, gdn_state *s, double x, double y)
{
    const gdn_waypoint *w = &d->wp[s->leg];
    /* the leg's own figures depend on its two ends alone: computed again only when
     * either differs from the ones they were computed for (compared bit for bit, −0
     * against 0 too, so the figures are always the ones these ends give) */
    double ends[4] = {s->origin_x_m, s->origin_y_m, w->x_m, w->y_m};
    if (!s->leg_known || memcmp(ends, s->leg_from, sizeof(double) * 2) ||
        memcmp(ends + 2, s->leg_to, sizeof(double) * 2)) {
        double dx = w->x_m - s->origin_x_m, dy = w->y_m - s->origin_y_m;
        s->leg_length_m = hypot(dx, dy);
        s->leg_angle = atan2(dy, dx);
        s->leg_cos = cos(s->leg_angle);
        s->leg_sin = sin(s->leg_angle);
        s->leg_from[0] = s->origin_x_m;
        s->leg_from[1] = s->origin_y_m;
        s->leg_to[0] = w->x_m;
        s->leg_to[1] = w->y_m;
        s->leg_known = 1;
    }
    leg_geom g;
    g.length = s->leg_length_m;
    g.pi_p = s->leg_angle;
    double c = s->leg_cos, sn = s->leg_sin;
    double ex = x - s->origin_x_m, ey = y - s->origin_y_m;
    g.y_e = -ex * sn + ey * c;
    g.remaining = g.length - (ex * c + ey * sn);
    g.rx = w->x_m - x;
    g.ry = w->y_m - y;
    return g;
}

/* Leaves wp[leg] for the next leg, which starts at the waypoint so that the path is
 * the planned one whatever the vehicle's position; the integral restarts because it
 * held the cross component of the current on the old leg's direction. */
static void next_leg(const gdn_def *d, gdn_state *s)
{
    s->origin_x_m = d->wp[s->leg].x_m;
    s->origin_y_m = d->wp[s->leg].y_m;
    s->y_int = 0;
    s->timer_s = 0;
    s->holding = 0;
    if (s->leg + 1 >= d->n) {
        s->phase = GDN_DONE;
    } else {
        s->leg++;
        s->phase = GDN_TRANSIT;
    }
}

/* wp[leg] has been reached: count it and start its action. */
static void arrive(const gdn_def *d, gdn_state *s, double z)
{
    s->legs_done++;
    s->timer_s = 0;
    s->holding = 0;
    switch (d->wp[s->leg].action) {
    case GDN_LOITER: s->phase = GDN_LOITERING; break;
    case GDN_SURFACE:
        s->phase = GDN_SURFACING;
        s->depth_ref_m = fmax(d->surface_depth_m, z);
        break;
    default: next_leg(d, s); break;
    }
}

/* Radius of the circle flown in an on-station phase. */
static double station_radius(const gdn_def *d, const gdn_state *s)
{
    const gdn_waypoint *w = &d->wp[s->leg];
    if (s->phase == GDN_LOITERING || (s->phase == GDN_SURFACING && w->loiter_radius_m > 0))
        return w->loiter_radius_m;
    return 4 * d->accept_radius_m;
}

/* Clockwise circle of radius R about (cx, cy); *radial = r − R. At the centre the
 * bearing is undefined, so the present heading is taken as the tangent: the vehicle
 * flies straight out and the correction turns it onto the circle. */
static double circle_heading(double cx, double cy, double R, double lookahead, double x, double y,
                             double psi, double *radial)
{
    double dx = x - cx, dy = y - cy, r = hypot(dx, dy);
    double beta = r > 1e-9 ? atan2(dy, dx) : psi - M_PI / 2;
    *radial = r - R;
    return beta + M_PI / 2 + atan((r - R) / lookahead);
}

/* ctl_wrap gives [−π, π); the set point is documented on (−π, π], so −π becomes π. */
static double wrap_heading(double a)
{
    a = ctl_wrap(a);
    return a <= -M_PI ? a + 2 * M_PI : a;
}

static void set_vertical(const gdn_waypoint *w, ctl_setpoint *out)
{
    out->vertical = w->vert == GDN_ALTITUDE ? CTL_ALTITUDE : CTL_DEPTH;
    out->depth_m = w->depth_m;
    out->altitude_m = w->altitude_m;
}

void gdn_step(const gdn_def *d, gdn_state *s, double x, double y, double psi, double z, double dt,
              ctl_setpoint *out)
{
    if (!s->started) {
        s->origin_x_m = x;
        s->origin_y_m = y;
        s->started = 1;
    }

    /* on-station timers: a hold counts only once on the circle or at the surface */
    if (s->phase == GDN_LOITERING || s->phase == GDN_SURFACING) {
        const gdn_waypoint *w = &d->wp[s->leg];
        if (s->holding) {
            s->timer_s += dt;
        } else if (s->phase == GDN_LOITERING) {
            double radial = hypot(x - w->x_m, y - w->y_m) - w->loiter_radius_m;
            s->holding = fabs(radial) <= d->accept_radius_m;
        } else {
            s->holding = z <= GDN_SURFACE_DEPTH_M;
        }
        if (s->phase == GDN_SURFACING) {
            /* the last metres slower (GDN_FLARE_M): arriving at the ramp's full rate the
             * hull overshot the hold depth and broke the surface (surface_depth_m) */
            double left = s->depth_ref_m - d->surface_depth_m;
            double rate = fmin(GDN_ASCENT_RATE_MPS, GDN_ASCENT_RATE_MPS * fmax(left, 0.05) / GDN_FLARE_M);
            s->depth_ref_m = fmax(d->surface_depth_m, s->depth_ref_m - rate * dt);
        }
        if (s->holding && s->timer_s >= w->hold_s)
            next_leg(d, s);
    } else if (s->phase == GDN_DONE) {
        s->timer_s += dt;
    }

    /* consume every waypoint already reached; each pass advances leg or leaves
     * TRANSIT, so n passes always suffice */
    leg_geom g = {0};
    for (int i = 0; i <= d->n && s->phase == GDN_TRANSIT; i++) {
        g = leg_geometry(d, s, x, y);
        if (g.length >= GDN_MIN_LEG_M && g.remaining > d->accept_radius_m &&
            farther_than(g.rx, g.ry, d->accept_radius_m))
            break;
        arrive(d, s, z);
    }

    const gdn_waypoint *w = &d->wp[s->leg];
    double psi_d;
    out->speed = CTL_SPEED;
    out->speed_mps = w->speed_mps;
    out->rpm = 0;
    if (s->phase == GDN_TRANSIT) {
        double aim = g.y_e + d->ilos_gain * s->y_int;
        psi_d = g.pi_p - atan(aim / d->lookahead_m);
        if (d->ilos_gain > 0) {
            double L = d->lookahead_m;
            s->y_int += dt * L * g.y_e / (L * L + aim * aim);
            s->y_int = fmax(-d->max_yint, fmin(d->max_yint, s->y_int));
        }
        s->cross_track_m = g.y_e;
        s->along_remaining_m = g.remaining;
        if (w->action == GDN_LANE) {
            double a = fabs(g.y_e);
            s->lane_xte_sum_sq += a * a;
            if (a > s->lane_xte_max)
                s->lane_xte_max = a;
            s->lane_samples++;
        }
        set_vertical(w, out);
    } else {
        double radial;
        psi_d = circle_heading(w->x_m, w->y_m, station_radius(d, s), d->lookahead_m, x, y, psi, &radial);
        s->cross_track_m = radial;
        s->along_remaining_m = 0;
        set_vertical(w, out);
        /* the surface for the fix; a mission ending on a surface point stays there,
         * which is where it will be recovered */
        if (s->phase == GDN_SURFACING || (s->phase == GDN_DONE && w->action == GDN_SURFACE)) {
            out->vertical = CTL_DEPTH;
            out->depth_m = s->phase == GDN_SURFACING ? s->depth_ref_m : d->surface_depth_m;
        }
    }
    out->heading_rad = wrap_heading(psi_d);
}
