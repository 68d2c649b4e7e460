/* SPDX-License-Identifier: MIT
 * keepout.c — the keep-out set and its exact rounded inflation (see keepout.h): the
 * intervals of a line within a distance of a ring region, from which lane cutting,
 * segment tests and the plan's self-check are all built. */
#include "keepout.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define RING_IV 128 /* crossings of one ring with one line that one call keeps */

double ko_default_clearance(const msn_mission *m, double length_m)
{
    double nav = m->req.margin_m > KO_GUIDANCE_M ? m->req.margin_m : KO_GUIDANCE_M;
    return (isfinite(length_m) && length_m > 0 ? length_m : 0) + nav;
}

static void add_zone(ko_set *s, const ply_polygon *p, int ring, int area, int index, double clearance)
{
    ko_zone *z = &s->z[s->n++];
    z->poly = p;
    z->ring = ring;
    z->area = area;
    z->index = index;
    z->clearance_m = clearance;
    const ply_pt *q = p->pts + p->ring_start[ring];
    int n = ply_ring_size(p, ring);
    z->x0 = z->x1 = q[0].x;
    z->y0 = z->y1 = q[0].y;
    for (int i = 1; i < n; i++) {
        z->x0 = fmin(z->x0, q[i].x);
        z->x1 = fmax(z->x1, q[i].x);
        z->y0 = fmin(z->y0, q[i].y);
        z->y1 = fmax(z->y1, q[i].y);
    }
}

shl_code ko_build(const msn_mission *m, double clearance_m, double length_m, ko_set *s, shl_err *e)
{
    if (isnan(clearance_m))
        clearance_m = isfinite(m->req.clearance_m) ? m->req.clearance_m : ko_default_clearance(m, length_m);
    if (!(clearance_m >= 0) || !isfinite(clearance_m))
        return shl_fail(e, SHL_EINVAL, "clearance_m", "the clearance must be a distance >= 0 m, got %g", clearance_m);
    s->n = 0;
    s->clearance_m = clearance_m;
    for (int i = 0; i < m->n_exclusions; i++) {
        double c = m->exclusion_info[i].clearance_m;
        add_zone(s, &m->exclusions[i], 0, -1, i, isfinite(c) && c >= 0 ? c : clearance_m);
        ko_zone *z = &s->z[s->n - 1];
        if (m->exclusion_info[i].name[0])
            snprintf(z->name, sizeof z->name, "exclusion %d \"%.60s\"", i + 1, m->exclusion_info[i].name);
        else
            snprintf(z->name, sizeof z->name, "exclusion %d", i + 1);
    }
    for (int a = 0; a < m->n_areas; a++)
        for (int r = 1; r < m->areas[a].poly.n_rings; r++) {
            add_zone(s, &m->areas[a].poly, r, a, r, clearance_m);
            snprintf(s->z[s->n - 1].name, sizeof s->z[s->n - 1].name, "hole %d of area \"%.60s\"", r,
                     m->areas[a].name);
        }
    return SHL_OK;
}

/* ---- one ring against one line ------------------------------------------------------ */

typedef struct ivs {
    int n, max;
    ko_iv *v;
} ivs;

static void iv_put(ivs *s, double lo, double hi)
{
    if (!(hi > lo))
        return;
    if (s->n < s->max) {
        s->v[s->n++] = (ko_iv){lo, hi};
    } else if (s->n > 0) { /* full: fold into the last, which only widens what is kept out */
        s->v[s->n - 1].lo = fmin(s->v[s->n - 1].lo, lo);
        s->v[s->n - 1].hi = fmax(s->v[s->n - 1].hi, hi);
    }
}

static int cmp_lo(const void *a, const void *b)
{
    double x = ((const ko_iv *)a)->lo, y = ((const ko_iv *)b)->lo;
    return (x > y) - (x < y);
}

/* Sorts and merges in place; returns the new count. */
static int iv_merge(ko_iv *v, int n)
{
    if (n < 2)
        return n;
    /* insertion sort: the lists are short and usually nearly sorted */
    for (int i = 1; i < n; i++) {
        ko_iv x = v[i];
        int j = i - 1;
        while (j >= 0 && cmp_lo(&v[j], &x) > 0) {
            v[j + 1] = v[j];
            j--;
        }
        v[j + 1] = x;
    }
    int k = 0;
    for (int i = 1; i < n; i++) {
        if (v[i].lo <= v[k].hi)
            v[k].hi = fmax(v[k].hi, v[i].hi);
        else
            v[++k] = v[i];
    }
    return k + 1;
}

/* The line's part inside the ring: even-odd crossings, t sorted, paired. The half-open
 * rule on the side coordinate counts a vertex on the line once. */
static int ring_inside(const ply_pt *q, int n, ply_pt o, ply_pt u, ko_iv *out, int max)
{
    double t[2 * RING_IV], lo = INFINITY, hi = -INFINITY;
    int k = 0, over = 0;
    for (int i = 0, j = n - 1; i < n; j = i++) {
        /* side coordinate (left of u) and along coordinate of both ends */
        double si = -(q[i].x - o.x) * u.y + (q[i].y - o.y) * u.x;
        double sj = -(q[j].x - o.x) * u.y + (q[j].y - o.y) * u.x;
        if ((si > 0) == (sj > 0))
            continue;
        double ai = (q[i].x - o.x) * u.x + (q[i].y - o.y) * u.y;
        double aj = (q[j].x - o.x) * u.x + (q[j].y - o.y) * u.y;
        double x = aj + (ai - aj) * sj / (sj - si);
        if (k < 2 * RING_IV) {
            t[k++] = x;
        } else { /* more crossings than kept: the whole span is taken as inside, which
                  * only keeps more out */
            over = 1;
            lo = fmin(lo, x);
            hi = fmax(hi, x);
        }
    }
    if (over) {
        for (int i = 0; i < k; i++) {
            lo = fmin(lo, t[i]);
            hi = fmax(hi, t[i]);
        }
        out[0] = (ko_iv){lo, hi};
        return max > 0;
    }
    for (int i = 1; i < k; i++) {
        double x = t[i];
        int j = i - 1;
        while (j >= 0 && t[j] > x) {
            t[j + 1] = t[j];
            j--;
        }
        t[j + 1] = x;
    }
    int m = 0;
    for (int i = 0; i + 1 < k && m < max; i += 2)
        out[m++] = (ko_iv){t[i], t[i + 1]};
    return m;
}

/* The line's part within D > 0 of segment p–q: the capsule is convex, so one interval
 * (the hull of the parts in the two end discs and in the rectangle between them). */
static int capsule(ply_pt p, ply_pt q, double D, ply_pt o, ply_pt u, double *lo, double *hi)
{
    double l = INFINITY, h = -INFINITY;
    for (int end = 0; end < 2; end++) {
        ply_pt c = end ? q : p;
        double a = (c.x - o.x) * u.x + (c.y - o.y) * u.y;
        double s = -(c.x - o.x) * u.y + (c.y - o.y) * u.x;
        if (fabs(s) < D) {
            double w = sqrt(D * D - s * s);
            l = fmin(l, a - w);
            h = fmax(h, a + w);
        }
    }
    double ex = q.x - p.x, ey = q.y - p.y, L = hypot(ex, ey);
    if (L > 1e-12) {
        ex /= L;
        ey /= L;
        /* along-edge and across-edge coordinates of o + t·u, each linear in t */
        double a0 = (o.x - p.x) * ex + (o.y - p.y) * ey, a1 = u.x * ex + u.y * ey;
        double b0 = -(o.x - p.x) * ey + (o.y - p.y) * ex, b1 = -u.x * ey + u.y * ex;
        double tl = -INFINITY, th = INFINITY;
        for (int k = 0; k < 2; k++) {
            double c0 = k ? b0 : a0, c1 = k ? b1 : a1, lo_b = k ? -D : 0, hi_b = k ? D : L;
            if (fabs(c1) < 1e-15) {
                if (c0 < lo_b || c0 > hi_b)
                    tl = INFINITY;
            } else {
                double t1 = (lo_b - c0) / c1, t2 = (hi_b - c0) / c1;
                tl = fmax(tl, fmin(t1, t2));
                th = fmin(th, fmax(t1, t2));
            }
        }
        if (tl < th) {
            l = fmin(l, tl);
            h = fmax(h, th);
        }
    }
    *lo = l;
    *hi = h;
    return h > l;
}

/* Subtracts the merged list b from the merged list a (into out). */
static int iv_subtract(const ko_iv *a, int na, const ko_iv *b, int nb, ko_iv *out, int max)
{
    int n = 0;
    for (int i = 0; i < na; i++) {
        double lo = a[i].lo;
        for (int j = 0; j < nb && lo < a[i].hi; j++) {
            if (b[j].hi <= lo || b[j].lo >= a[i].hi)
                continue;
            if (b[j].lo > lo && n < max)
                out[n++] = (ko_iv){lo, b[j].lo};
            lo = fmax(lo, b[j].hi);
        }
        if (lo < a[i].hi && n < max)
            out[n++] = (ko_iv){lo, a[i].hi};
    }
    return n;
}

static int zone_line(const ko_zone *z, ply_pt o, ply_pt u, double t0, double t1, double D, ko_iv *out, int max)
{
    /* a quick rejection by the box grown by D: the segment's box must meet it */
    double g = fmax(D, 0);
    ply_pt a = {o.x + t0 * u.x, o.y + t0 * u.y}, b = {o.x + t1 * u.x, o.y + t1 * u.y};
    if (fmax(a.x, b.x) < z->x0 - g || fmin(a.x, b.x) > z->x1 + g || fmax(a.y, b.y) < z->y0 - g ||
        fmin(a.y, b.y) > z->y1 + g)
        return 0;
    const ply_pt *q = z->poly->pts + z->poly->ring_start[z->ring];
    int n = ply_ring_size(z->poly, z->ring);
    ko_iv in[RING_IV], caps[RING_IV];
    ivs ci = {0, RING_IV, caps};
    int ni = ring_inside(q, n, o, u, in, RING_IV);
    if (D != 0)
        for (int i = 0, j = n - 1; i < n; j = i++) {
            double lo, hi;
            if (capsule(q[j], q[i], fabs(D), o, u, &lo, &hi))
                iv_put(&ci, lo, hi);
        }
    int nc = iv_merge(caps, ci.n);
    ko_iv tmp[2 * RING_IV];
    int nt;
    if (D > 0) {
        memcpy(tmp, in, sizeof *in * (size_t)ni);
        memcpy(tmp + ni, caps, sizeof *caps * (size_t)nc);
        nt = iv_merge(tmp, ni + nc);
    } else {
        nt = iv_subtract(in, ni, caps, nc, tmp, 2 * RING_IV);
    }
    int m = 0;
    for (int i = 0; i < nt && m < max; i++) {
        double lo = fmax(tmp[i].lo, t0), hi = fmin(tmp[i].hi, t1);
        if (hi > lo)
            out[m++] = (ko_iv){lo, hi};
    }
    return m;
}

int ko_line_zone(const ko_set *s, int k, ply_pt o, ply_pt u, double t0, double t1, double extra, ko_iv *iv, int max)
{
    return zone_line(&s->z[k], o, u, t0, t1, s->z[k].clearance_m + extra, iv, max);
}

int ko_line(const ko_set *s, ply_pt o, ply_pt u, double t0, double t1, double extra, ko_iv *iv, int max)
{
    ivs all = {0, max, iv};
    for (int k = 0; k < s->n; k++) {
        ko_iv one[RING_IV];
        int n = ko_line_zone(s, k, o, u, t0, t1, extra, one, RING_IV);
        for (int i = 0; i < n; i++)
            iv_put(&all, one[i].lo, one[i].hi);
    }
    return iv_merge(iv, all.n);
}

double ko_segment_inside_zone(const ko_set *s, int k, ply_pt a, ply_pt b, double extra)
{
    double L = hypot(b.x - a.x, b.y - a.y);
    if (L < 1e-9)
        return 0;
    ply_pt u = {(b.x - a.x) / L, (b.y - a.y) / L};
    ko_iv iv[RING_IV];
    int n = ko_line_zone(s, k, a, u, 0, L, extra, iv, RING_IV);
    double in = 0;
    for (int i = 0; i < n; i++)
        in += iv[i].hi - iv[i].lo;
    return in;
}

int ko_segment_clear(const ko_set *s, ply_pt a, ply_pt b, double extra)
{
    double L = hypot(b.x - a.x, b.y - a.y);
    if (L < 1e-9)
        return ko_point_zone(s, a.x, a.y, extra) < 0;
    ply_pt u = {(b.x - a.x) / L, (b.y - a.y) / L};
    for (int k = 0; k < s->n; k++) {
        ko_iv iv[RING_IV];
        if (ko_line_zone(s, k, a, u, 0, L, extra, iv, RING_IV) > 0)
            return 0;
    }
    return 1;
}

/* Whether (x, y) is inside zone k's ring, and the ring's point nearest to it. */
static int nearest(const ko_zone *z, double x, double y, ply_pt *best)
{
    const ply_pt *q = z->poly->pts + z->poly->ring_start[z->ring];
    int n = ply_ring_size(z->poly, z->ring), in = 0;
    double d2 = INFINITY;
    for (int i = 0, j = n - 1; i < n; j = i++) {
        if ((q[i].y > y) != (q[j].y > y) && x < q[j].x + (y - q[j].y) * (q[i].x - q[j].x) / (q[i].y - q[j].y))
            in = !in;
        double ex = q[i].x - q[j].x, ey = q[i].y - q[j].y, l2 = ex * ex + ey * ey;
        double t = l2 > 0 ? ((x - q[j].x) * ex + (y - q[j].y) * ey) / l2 : 0;
        t = t < 0 ? 0 : t > 1 ? 1 : t;
        ply_pt c = {q[j].x + t * ex, q[j].y + t * ey};
        double dd = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
        if (dd < d2) {
            d2 = dd;
            *best = c;
        }
    }
    return in;
}

void ko_zone_away(const ko_set *s, int k, double x, double y, double *ux, double *uy)
{
    ply_pt c;
    int in = nearest(&s->z[k], x, y, &c);
    double dx = in ? c.x - x : x - c.x, dy = in ? c.y - y : y - c.y, l = hypot(dx, dy);
    if (l < 1e-9) { /* on the boundary: out along the box centre's opposite */
        const ko_zone *z = &s->z[k];
        dx = x - 0.5 * (z->x0 + z->x1);
        dy = y - 0.5 * (z->y0 + z->y1);
        l = hypot(dx, dy);
        if (l < 1e-9) {
            dx = 1;
            l = 1;
        }
    }
    *ux = dx / l;
    *uy = dy / l;
}

double ko_zone_distance(const ko_set *s, int k, double x, double y)
{
    ply_pt c;
    int in = nearest(&s->z[k], x, y, &c);
    double d = hypot(x - c.x, y - c.y);
    return in ? -d : d;
}
int ko_point_zone(const ko_set *s, double x, double y, double extra)
{
    for (int k = 0; k < s->n; k++) {
        const ko_zone *z = &s->z[k];
        double D = z->clearance_m + extra, g = fmax(D, 0);
        if (x < z->x0 - g || x > z->x1 + g || y < z->y0 - g || y > z->y1 + g)
            continue;
        if (ko_zone_distance(s, k, x, y) < D)
            return k;
    }
    return -1;
}
