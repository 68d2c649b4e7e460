/* SPDX-License-Identifier: MIT
 * sensors.c — side-scan detections, false alarms and the achieved-coverage map (see
 * sensors.h for the models). */
#include "sensors.h"

#include "detect.h"

#include <math.h>
#include <string.h>

shl_code sns_sonar_init(sns_sonar *s, const msn_requirements *rq, const sns_object *objs, int n,
                        double false_per_km2, uint64_t seed, shl_err *e)
{
    memset(s, 0, sizeof *s);
    if (n < 0 || n > SNS_MAX_OBJECTS)
        return shl_fail(e, SHL_ERANGE, "objects", "at most %d objects placed", SNS_MAX_OBJECTS);
    if (!(rq->range_m > 0) || rq->nadir_gap_m < 0 || rq->nadir_gap_m >= 2 * rq->range_m)
        return shl_fail(e, SHL_EINVAL, "requirements.range_m", "need range > 0 and 0 ≤ nadir gap < 2·range");
    if (!(false_per_km2 >= 0))
        return shl_fail(e, SHL_EINVAL, "false_alarms", "false-alarm rate must be ≥ 0");
    s->law = rq->law;
    s->range_m = rq->range_m;
    s->nadir_gap_m = rq->nadir_gap_m;
    s->alt_min_m = 0.5 * rq->altitude_m;
    s->alt_max_m = 2.0 * rq->altitude_m;
    s->false_per_km2 = false_per_km2;
    s->n_objects = n;
    if (n)
        memcpy(s->obj, objs, sizeof(sns_object) * (size_t)n);
    rng_seed(&s->rng, seed, 0x5ca7);
    return SHL_OK;
}

double sns_lateral_range(const sns_sonar *s, double x)
{
    return det_lateral_range(s->law, s->range_m, s->nadir_gap_m, x);
}

int sns_sonar_step(sns_sonar *s, int v, double x, double y, double psi, double alt, double ds,
                   double ex, double ey, double t, sns_contact *out, int max)
{
    return sns_sonar_step_cs(s, v, x, y, cos(psi), sin(psi), alt, ds, ex, ey, t, out, max);
}

int sns_sonar_step_cs(sns_sonar *s, int v, double x, double y, double c, double sn, double alt, double ds,
                      double ex, double ey, double t, sns_contact *out, int max)
{
    if (v < 0 || v >= SNS_MAX_VEHICLES)
        return 0;
    int k = 0, usable = isfinite(alt) && alt >= s->alt_min_m && alt <= s->alt_max_m;
    for (int i = 0; i < s->n_objects; i++) {
        const sns_object *o = &s->obj[i];
        double dx = o->x - x, dy = o->y - y;
        double along = c * dx + sn * dy, lat = -sn * dx + c * dy;
        signed char now = along >= 0 ? 1 : -1;
        /* an abeam crossing: the object passes from ahead to astern */
        if (s->side[v][i] > 0 && now < 0 && usable && fabs(lat) <= s->range_m) {
            s->passes++;
            double p = det_lateral_range(s->law, det_sidescan_range(s->range_m, s->nadir_gap_m, o->detectability),
                                         s->nadir_gap_m, lat);
            if (rng_uniform(&s->rng) < p && k < max) {
                out[k].object = i;
                out[k].vehicle = v;
                out[k].t_s = t;
                out[k].x_est = o->x + ex;
                out[k].y_est = o->y + ey;
                k++;
                s->detections++;
            }
        }
        s->side[v][i] = now;
    }
    /* false alarms: Poisson over the swath swept this step */
    if (usable && s->false_per_km2 > 0 && ds > 0) {
        double swept_km2 = ds * (2 * s->range_m - s->nadir_gap_m) * 1e-6;
        double lambda = s->false_per_km2 * swept_km2;
        if (rng_uniform(&s->rng) < lambda && k < max) {
            double side = rng_uniform(&s->rng) < 0.5 ? -1 : 1;
            double r = 0.5 * s->nadir_gap_m + rng_uniform(&s->rng) * (s->range_m - 0.5 * s->nadir_gap_m);
            out[k].object = -1;
            out[k].vehicle = v;
            out[k].t_s = t;
            out[k].x_est = x - sn * side * r + ex;
            out[k].y_est = y + c * side * r + ey;
            k++;
            s->false_alarms++;
        }
    }
    return k;
}

static void bbox(const ply_polygon *p, double *x0, double *y0, double *x1, double *y1)
{
    *x0 = *y0 = INFINITY;
    *x1 = *y1 = -INFINITY;
    int n = ply_ring_size(p, 0);
    for (int i = 0; i < n; i++) {
        *x0 = fmin(*x0, p->pts[i].x);
        *y0 = fmin(*y0, p->pts[i].y);
        *x1 = fmax(*x1, p->pts[i].x);
        *y1 = fmax(*y1, p->pts[i].y);
    }
}

long sns_map_bytes(const ply_polygon *p, double cell)
{
    if (!(cell > 0))
        return 0;
    double x0, y0, x1, y1;
    bbox(p, &x0, &y0, &x1, &y1);
    return (long)(ceil((x1 - x0) / cell) + 1) * (long)(ceil((y1 - y0) / cell) + 1);
}

void sns_map_init(sns_map *m, const ply_polygon *p, double cell, uint8_t *buf)
{
    double x1, y1;
    bbox(p, &m->x0, &m->y0, &x1, &y1);
    m->cell_m = cell;
    m->nx = (int)ceil((x1 - m->x0) / cell) + 1;
    m->ny = (int)ceil((y1 - m->y0) / cell) + 1;
    m->cells = buf;
    m->inside = m->seen = 0;
    for (int i = 0; i < m->nx; i++)
        for (int j = 0; j < m->ny; j++) {
            double x = m->x0 + (i + 0.5) * cell, y = m->y0 + (j + 0.5) * cell;
            int in = ply_contains(p, x, y);
            buf[(long)i * m->ny + j] = (uint8_t)in;
            m->inside += in;
        }
}

void sns_map_mark(sns_map *m, double x, double y, double psi, double gap_half, double range)
{
    sns_map_mark_cs(m, x, y, cos(psi), sin(psi), gap_half, range);
}

/* The cell floor(a / cell) along an axis of n cells (−1 off it), the quotient rounded
 * as the division rounds it, but without the division where that cannot matter:
 * a · (1/cell) is within 3.4e-16 q of the rounded quotient q (two roundings of 2⁻⁵³
 * against one), so unless an integer lies within 1e-15 q of it both floor to the same
 * cell; near a cell's edge (and off the grid) the division decides. *near takes the
 * smaller of itself and this sample's distance to the nearest edge in cells (0 when
 * the division decided). */
static inline int cell_index(double a, double cell, double inv, int n, double *near)
{
    double q = a * inv;
    if (q >= 0 && q < n) {
        int i = (int)q; /* q ≥ 0: truncation is the floor */
        double fr = q - i, tol = 1e-15 * q;
        if (fr > tol && 1 - fr > tol) {
            double d = fr < 1 - fr ? fr : 1 - fr;
            *near = d < *near ? d : *near;
            return i;
        }
    }
    *near = 0;
    double f = floor(a / cell);
    return f >= 0 && f < n ? (int)f : -1;
}

static void mark_cell(sns_map *m, int i, int j)
{
    if (i < 0 || j < 0)
        return;
    uint8_t *cl = &m->cells[(long)i * m->ny + j];
    if (*cl == 1) {
        *cl = 2;
        m->seen++;
    }
}

/* Marks the swath; with a memo, records each sample point's distance to the nearest
 * cell edge (memo->n points, 0 when there are more than it keeps). */
static void mark_swath(sns_map *m, double x, double y, double c, double sn, double gap_half, double range,
                       sns_mark_memo *memo)
{
    /* sample the cross-track line at half a cell: each cell the swath crosses is hit.
     * Both sides take the same radii r; with side = ±1, (sn·side)·r is ±(sn·r) exactly,
     * so one product serves both sides (the cells marked do not depend on the order). */
    double cell = m->cell_m, step = 0.5 * cell, inv = 1 / cell;
    int k = 0;
    for (double r = gap_half; r <= range; r += step, k += 2) {
        double sr = sn * r, cr = c * r, n0 = 0.5, n1 = 0.5;
        /* side −1: x − (−sn)·r, y + (−c)·r */
        int i0 = cell_index((x + sr) - m->x0, cell, inv, m->nx, &n0);
        int j0 = cell_index((y - cr) - m->y0, cell, inv, m->ny, &n0);
        mark_cell(m, i0, j0);
        int i1 = cell_index((x - sr) - m->x0, cell, inv, m->nx, &n1);
        int j1 = cell_index((y + cr) - m->y0, cell, inv, m->ny, &n1);
        mark_cell(m, i1, j1);
        if (memo && k + 2 <= SNS_MEMO_POINTS) {
            memo->margin[k] = n0;
            memo->margin[k + 1] = n1;
            memo->r[k / 2] = r;
        }
    }
    if (memo) {
        memo->n = k <= SNS_MEMO_POINTS ? k : 0;
        memo->least = 0.5;
        for (int i = 0; i < memo->n; i++)
            memo->least = fmin(memo->least, memo->margin[i]);
    }
}

void sns_map_mark_cs(sns_map *m, double x, double y, double c, double sn, double gap_half, double range)
{
    mark_swath(m, x, y, c, sn, gap_half, range, NULL);
}

void sns_map_mark_memo(sns_map *m, sns_mark_memo *memo, double x, double y, double c, double sn, double gap_half,
                       double range)
{
    if (memo->map == m && memo->gap_half_m == gap_half && memo->range_m == range && memo->n > 0) {
        /* every sample p = (x, y) ± r (sn, −c) with r ≤ R has moved, from the memo's
         * pose, by at most |Δx| + |Δsn| R along x and |Δy| + |Δc| R along y; E bounds
         * the rounding of both samples' quotients (1e-12 of the magnitudes involved:
         * thousands of times the few ulps they carry) */
        double cell = m->cell_m, inv = 1 / cell;
        double R = fmax(fabs(gap_half), fabs(range));
        double shift = fmax(fabs(x - memo->x), fabs(y - memo->y)), turn = fmax(fabs(c - memo->c), fabs(sn - memo->s));
        double moved = (shift + turn * R) * inv * (1 + 1e-9);
        double E = 1e-12 * ((1 + fabs(x) + fabs(y) + fabs(m->x0) + fabs(m->y0) + R) * inv + m->nx + m->ny);
        double lim = moved + 3 * E;
        if (lim < memo->least)
            return; /* no point can have left its cell */
        /* point by point the bound with its own radius |r| ≤ R: a turn moves the near
         * points less than the far ones */
        int hot = 0, at[SNS_MEMO_POINTS];
        for (int k = 0; k < memo->n; k++) {
            double lk = (shift + turn * fabs(memo->r[k / 2])) * inv * (1 + 1e-9) + 3 * E;
            at[hot] = k;
            hot += !(lk < memo->margin[k]);
        }
        if (hot == 0)
            return;
        if (4 * hot <= memo->n) {
            /* the same radii as the memo's marking (kept as it summed them), point by
             * point in the same order */
            for (int h = 0; h < hot; h++) {
                int k = at[h];
                double r = memo->r[k / 2], unused = 0.5;
                if (k % 2 == 0)
                    mark_cell(m, cell_index((x + sn * r) - m->x0, cell, inv, m->nx, &unused),
                              cell_index((y - c * r) - m->y0, cell, inv, m->ny, &unused));
                else
                    mark_cell(m, cell_index((x - sn * r) - m->x0, cell, inv, m->nx, &unused),
                              cell_index((y + c * r) - m->y0, cell, inv, m->ny, &unused));
            }
            return;
        }
    }
    mark_swath(m, x, y, c, sn, gap_half, range, memo);
    memo->map = m;
    memo->x = x;
    memo->y = y;
    memo->c = c;
    memo->s = sn;
    memo->gap_half_m = gap_half;
    memo->range_m = range;
}

double sns_map_fraction(const sns_map *m)
{
    return m->inside ? (double)m->seen / (double)m->inside : 0;
}
