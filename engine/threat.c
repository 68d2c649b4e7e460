/* SPDX-License-Identifier: MIT
 * threat.c — navigation situation and fuzzy threat levels (see threat.h). */
#include "threat.h"

#include <math.h>
#include <string.h>

thr_def thr_def_default(void)
{
    thr_def d = {.safety_radius_m = 3.0, .floor_clearance_m = 2.0, .zone_clearance_m = 10.0,
                 .hysteresis = 0.05, .reaction_s = 5.0};
    return d;
}

void thr_init(thr_state *s)
{
    memset(s, 0, sizeof *s);
    s->worst = -1;
}

static const double thresholds[4] = {0.2, 0.4, 0.6, 0.8};

thr_level thr_level_of(double v)
{
    int l = 0;
    while (l < 4 && v >= thresholds[l])
        l++;
    return (thr_level)l;
}

const char *thr_level_name(thr_level l)
{
    static const char *const names[] = {"none", "low", "medium", "high", "critical"};
    return (l >= THR_NONE && l <= THR_CRITICAL) ? names[l] : "?";
}

double thr_zone_distance(const thr_zone *z, double x, double y)
{
    double best = INFINITY;
    int inside = 0;
    for (int i = 0, j = z->n - 1; i < z->n; j = i++) {
        double ax = z->x[j], ay = z->y[j], bx = z->x[i], by = z->y[i];
        /* ray casting for inside, segment distance for the boundary */
        if ((ay > y) != (by > y) && x < ax + (y - ay) * (bx - ax) / (by - ay))
            inside = !inside;
        double ex = bx - ax, ey = by - ay, L2 = ex * ex + ey * ey;
        double t = L2 > 0 ? ((x - ax) * ex + (y - ay) * ey) / L2 : 0;
        t = t < 0 ? 0 : (t > 1 ? 1 : t);
        double dx = x - (ax + t * ex), dy = y - (ay + t * ey);
        double dd = sqrt(dx * dx + dy * dy);
        if (dd < best)
            best = dd;
    }
    return inside ? -best : best;
}

static double rate(const fz_system *rules, double dist, double radius, double closing,
                   double reaction_s)
{
    double eff = radius + (closing > 0 ? closing * reaction_s : 0);
    double proximity = dist <= 0 ? 0 : dist / eff;
    double in[2], out;
    in[fz_find_var(rules, "proximity")] = proximity;
    in[fz_find_var(rules, "closing")] = closing;
    fz_eval(rules, in, &out);
    return out;
}

static void add(thr_state *s, thr_source src, int idx, double dist, double closing, double bearing,
                double threat)
{
    if (s->n == THR_MAX_OBJECTS)
        return;
    thr_object *o = &s->obj[s->n++];
    o->dz_m = 0;
    o->source = src;
    o->index = idx;
    o->distance_m = dist;
    o->closing_mps = closing;
    o->bearing_rad = bearing;
    o->threat = threat;
}

void thr_update(const thr_def *d, thr_state *s, const fz_system *rules, const double pos[3],
                const double vel[3], int n_nb, const double (*nb_pos)[3],
                const double (*nb_vel)[3], double floor_m, int n_zones, const thr_zone *zones)
{
    s->n = 0;
    for (int i = 0; i < n_nb; i++) {
        double r[3] = {nb_pos[i][0] - pos[0], nb_pos[i][1] - pos[1], nb_pos[i][2] - pos[2]};
        double dist = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
        double closing = 0;
        if (dist > 1e-9) {
            double rv[3] = {nb_vel[i][0] - vel[0], nb_vel[i][1] - vel[1], nb_vel[i][2] - vel[2]};
            closing = -(r[0] * rv[0] + r[1] * rv[1] + r[2] * rv[2]) / dist;
        }
        /* as for the floor below: what closes before the fins can act is lost (issue 23:
         * with the fin servo two avoiding vehicles met 1.57 m apart) */
        double left = dist - (closing > 0 ? closing * d->neighbour_lead_s : 0);
        add(s, THR_NEIGHBOUR, i, dist, closing, atan2(r[1], r[0]),
            rate(rules, left, d->safety_radius_m, closing, d->reaction_s));
        if (s->obj[s->n - 1].source == THR_NEIGHBOUR && s->obj[s->n - 1].index == i)
            s->obj[s->n - 1].dz_m = r[2];
    }
    if (floor_m > 0) {
        double alt = floor_m - pos[2];
        /* what the vehicle sinks before its planes can act is already lost: rated from
         * what is left (the reported distance stays the altitude) */
        double left = alt - (vel[2] > 0 ? vel[2] * d->floor_lead_s : 0);
        add(s, THR_FLOOR, 0, alt, vel[2], 0, rate(rules, left, d->floor_clearance_m, vel[2], d->reaction_s));
    }
    for (int i = 0; i < n_zones; i++) {
        const thr_zone *z = &zones[i];
        double dist = thr_zone_distance(z, pos[0], pos[1]);
        /* closing speed: the rate the boundary distance falls, by a small look-ahead */
        double h = 0.5;
        double ahead = thr_zone_distance(z, pos[0] + h * vel[0], pos[1] + h * vel[1]);
        double closing = (dist - ahead) / h;
        /* the nearest boundary point's bearing, found by probing the gradient */
        double gx = thr_zone_distance(z, pos[0] + 0.1, pos[1]) - dist;
        double gy = thr_zone_distance(z, pos[0], pos[1] + 0.1) - dist;
        double bearing = atan2(-gy, -gx);
        add(s, THR_ZONE, i, dist, closing, bearing,
            rate(rules, dist, d->zone_clearance_m, closing, d->reaction_s));
    }
    double worst = 0;
    int wi = -1;
    for (int i = 0; i < s->n; i++)
        if (s->obj[i].threat > worst) {
            worst = s->obj[i].threat;
            wi = i;
        }
    s->level_value = worst;
    s->worst = wi;
    /* a level changes only once the value is past the threshold by the hysteresis */
    thr_level l = s->level;
    while (l < THR_CRITICAL && worst >= thresholds[l] + d->hysteresis)
        l++;
    while (l > THR_NONE && worst < thresholds[l - 1] - d->hysteresis)
        l--;
    s->previous = s->level;
    s->changed = l != s->level;
    s->level = l;
}

void thr_emergency(const thr_state *s, const ctl_measure *own, double slow_mps, double climb_m,
                   ctl_setpoint *sp)
{
    if (s->worst < 0)
        return;
    const thr_object *o = &s->obj[s->worst];
    if (o->source != THR_FLOOR) {
        /* relative bearing β of the threat: ahead (|β| < 30°) → turn 90° to starboard of
         * it; on one side → head 120° away from it, to the other side */
        double beta = ctl_wrap(o->bearing_rad - own->psi);
        double away;
        if (fabs(beta) < M_PI / 6)
            away = o->bearing_rad + M_PI / 2;
        else if (beta > 0)
            away = o->bearing_rad - 2 * M_PI / 3;
        else
            away = o->bearing_rad + 2 * M_PI / 3;
        sp->heading_rad = ctl_wrap(away);
        sp->speed = CTL_SPEED;
        sp->speed_mps = slow_mps;
    }
    /* from the floor, climb at the speed already set: slowing down would take the
     * authority from the planes the climb needs; from a neighbour, away from its
     * depth (a shallower one: down) */
    sp->vertical = CTL_DEPTH;
    double z = o->source == THR_NEIGHBOUR && o->dz_m < 0 ? own->z + climb_m : own->z - climb_m;
    sp->depth_m = z < 1 ? 1 : z;
}
