/* SPDX-License-Identifier: MIT
 * poly.c — polygon geometry (see poly.h). Validity checks are O(n²) in the vertices of
 * a polygon, which at PLY_MAX_POINTS is well under a millisecond: simple and exact is
 * worth more here than a sweep-line intersection test. Tolerances are relative to the
 * polygon's size, so the same code serves a 10 m and a 10 km area. */
#include "poly.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void ply_clear(ply_polygon *p)
{
    p->n_rings = 0;
    p->ring_start[0] = 0;
}

shl_code ply_add_ring(ply_polygon *p, const ply_pt *pts, int n, shl_err *e)
{
    if (n > 1 && pts[0].x == pts[n - 1].x && pts[0].y == pts[n - 1].y)
        n--; /* closed ring as GeoJSON writes it */
    if (p->n_rings == PLY_MAX_RINGS)
        return shl_fail(e, SHL_ERANGE, "", "more than %d rings in one polygon", PLY_MAX_RINGS);
    int at = p->ring_start[p->n_rings];
    if (n < 0 || at + n > PLY_MAX_POINTS)
        return shl_fail(e, SHL_ERANGE, "", "more than %d vertices in one polygon", PLY_MAX_POINTS);
    memcpy(p->pts + at, pts, (size_t)n * sizeof *pts);
    p->n_rings++;
    p->ring_start[p->n_rings] = at + n;
    return SHL_OK;
}

int ply_ring_size(const ply_polygon *p, int r)
{
    return p->ring_start[r + 1] - p->ring_start[r];
}

static const ply_pt *ring(const ply_polygon *p, int r)
{
    return p->pts + p->ring_start[r];
}

double ply_ring_area(const ply_polygon *p, int r)
{
    const ply_pt *q = ring(p, r);
    int n = ply_ring_size(p, r);
    double a = 0;
    for (int i = 0, j = n - 1; i < n; j = i++)
        a += q[j].x * q[i].y - q[i].x * q[j].y;
    return 0.5 * a;
}

double ply_area(const ply_polygon *p)
{
    if (p->n_rings == 0)
        return 0;
    double a = fabs(ply_ring_area(p, 0));
    for (int r = 1; r < p->n_rings; r++)
        a -= fabs(ply_ring_area(p, r));
    return a;
}

static double orient(ply_pt a, ply_pt b, ply_pt c)
{
    return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

static int on_segment(ply_pt a, ply_pt b, ply_pt c, double eps)
{
    /* c collinear with a-b (within eps) and within its bounding box */
    return fabs(orient(a, b, c)) <= eps * hypot(b.x - a.x, b.y - a.y) &&
           c.x >= fmin(a.x, b.x) - eps && c.x <= fmax(a.x, b.x) + eps &&
           c.y >= fmin(a.y, b.y) - eps && c.y <= fmax(a.y, b.y) + eps;
}

/* Segments a-b and c-d meet (cross or touch). */
static int segments_meet(ply_pt a, ply_pt b, ply_pt c, ply_pt d, double eps)
{
    double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
    double l1 = hypot(b.x - a.x, b.y - a.y), l2 = hypot(d.x - c.x, d.y - c.y);
    if (((o1 > eps * l1 && o2 < -eps * l1) || (o1 < -eps * l1 && o2 > eps * l1)) &&
        ((o3 > eps * l2 && o4 < -eps * l2) || (o3 < -eps * l2 && o4 > eps * l2)))
        return 1;
    return on_segment(a, b, c, eps) || on_segment(a, b, d, eps) || on_segment(c, d, a, eps) ||
           on_segment(c, d, b, eps);
}

/* Point in ring (even-odd), points on the boundary count as either. */
static int in_ring(const ply_pt *q, int n, double x, double y)
{
    int in = 0;
    for (int i = 0, j = n - 1; i < n; j = i++)
        if ((q[i].y > y) != (q[j].y > y) &&
            x < q[j].x + (y - q[j].y) * (q[i].x - q[j].x) / (q[i].y - q[j].y))
            in = !in;
    return in;
}

static double size_of(const ply_polygon *p)
{
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    for (int i = 0; i < p->ring_start[p->n_rings]; i++) {
        xmin = fmin(xmin, p->pts[i].x);
        xmax = fmax(xmax, p->pts[i].x);
        ymin = fmin(ymin, p->pts[i].y);
        ymax = fmax(ymax, p->pts[i].y);
    }
    return fmax(xmax - xmin, ymax - ymin);
}

shl_code ply_check(const ply_polygon *p, const char *field, shl_err *e)
{
    if (p->n_rings < 1)
        return shl_fail(e, SHL_EINVAL, field, "polygon has no rings");
    for (int i = 0; i < p->ring_start[p->n_rings]; i++)
        if (!isfinite(p->pts[i].x) || !isfinite(p->pts[i].y))
            return shl_fail(e, SHL_EINVAL, field, "vertex %d is not a finite coordinate", i);
    double eps = 1e-9 * fmax(size_of(p), 1.0);
    for (int r = 0; r < p->n_rings; r++) {
        const ply_pt *q = ring(p, r);
        int n = ply_ring_size(p, r);
        int distinct = 0;
        for (int i = 0; i < n; i++) {
            int dup = 0;
            for (int j = 0; j < i && !dup; j++)
                dup = fabs(q[i].x - q[j].x) <= eps && fabs(q[i].y - q[j].y) <= eps;
            distinct += !dup;
        }
        if (distinct < 3)
            return shl_fail(e, SHL_EINVAL, field, "ring %d has %d distinct vertices; at least 3 are needed", r, distinct);
        for (int i = 0; i < n; i++) {
            int i1 = (i + 1) % n;
            if (fabs(q[i].x - q[i1].x) <= eps && fabs(q[i].y - q[i1].y) <= eps)
                return shl_fail(e, SHL_EINVAL, field, "ring %d repeats vertex %d", r, i);
        }
        for (int i = 0; i < n; i++) {
            int i1 = (i + 1) % n;
            for (int j = i + 1; j < n; j++) {
                int j1 = (j + 1) % n;
                if (j == i1 || j1 == i) /* adjacent edges share a vertex */
                    continue;
                if (segments_meet(q[i], q[i1], q[j], q[j1], eps))
                    return shl_fail(e, SHL_EINVAL, field, "ring %d self-intersects at vertex %d", r, j);
            }
            /* a spike: the next edge folding back onto this one */
            int i2 = (i + 2) % n;
            if (n > 3 && fabs(orient(q[i], q[i1], q[i2])) <= eps * hypot(q[i1].x - q[i].x, q[i1].y - q[i].y) &&
                ((q[i2].x - q[i1].x) * (q[i1].x - q[i].x) + (q[i2].y - q[i1].y) * (q[i1].y - q[i].y)) < 0)
                return shl_fail(e, SHL_EINVAL, field, "ring %d folds back on itself at vertex %d", r, i1);
        }
        if (fabs(ply_ring_area(p, r)) <= eps * eps)
            return shl_fail(e, SHL_EINVAL, field, "ring %d has no area", r);
    }
    /* holes: inside the shell, clear of it and of each other */
    const ply_pt *sh = ring(p, 0);
    int ns = ply_ring_size(p, 0);
    for (int r = 1; r < p->n_rings; r++) {
        const ply_pt *h = ring(p, r);
        int nh = ply_ring_size(p, r);
        for (int i = 0; i < nh; i++)
            if (!in_ring(sh, ns, h[i].x, h[i].y))
                return shl_fail(e, SHL_EINVAL, field, "hole %d (ring %d) is outside its shell at vertex %d", r - 1, r, i);
        for (int k = 0; k < r; k++) {
            const ply_pt *o = ring(p, k);
            int no = ply_ring_size(p, k);
            for (int i = 0; i < nh; i++)
                for (int j = 0; j < no; j++)
                    if (segments_meet(h[i], h[(i + 1) % nh], o[j], o[(j + 1) % no], eps))
                        return shl_fail(e, SHL_EINVAL, field, "hole %d (ring %d) touches ring %d at vertex %d", r - 1, r, k, i);
            if (k > 0 && (in_ring(o, no, h[0].x, h[0].y) || in_ring(h, nh, o[0].x, o[0].y)))
                return shl_fail(e, SHL_EINVAL, field, "hole %d lies inside hole %d", r - 1, k - 1);
        }
    }
    return SHL_OK;
}

static void reverse_ring(ply_polygon *p, int r)
{
    ply_pt *q = p->pts + p->ring_start[r];
    int n = ply_ring_size(p, r);
    for (int i = 0, j = n - 1; i < j; i++, j--) {
        ply_pt t = q[i];
        q[i] = q[j];
        q[j] = t;
    }
}

void ply_normalise(ply_polygon *p)
{
    for (int r = 0; r < p->n_rings; r++) {
        double a = ply_ring_area(p, r);
        if ((r == 0 && a < 0) || (r > 0 && a > 0))
            reverse_ring(p, r);
    }
}

int ply_contains(const ply_polygon *p, double x, double y)
{
    int in = 0;
    for (int r = 0; r < p->n_rings; r++)
        in ^= in_ring(ring(p, r), ply_ring_size(p, r), x, y);
    return in;
}

double ply_width(const ply_polygon *p, double theta, double *cmin, double *cmax)
{
    double s = sin(theta), c = cos(theta), lo = INFINITY, hi = -INFINITY;
    const ply_pt *q = ring(p, 0);
    for (int i = 0; i < ply_ring_size(p, 0); i++) {
        double v = -q[i].x * s + q[i].y * c;
        lo = fmin(lo, v);
        hi = fmax(hi, v);
    }
    if (cmin)
        *cmin = lo;
    if (cmax)
        *cmax = hi;
    return hi - lo;
}

int ply_scanline(const ply_polygon *p, double theta, double offset, double *out, int max)
{
    double sn = sin(theta), cs = cos(theta);
    int k = 0;
    for (int r = 0; r < p->n_rings; r++) {
        const ply_pt *q = ring(p, r);
        int n = ply_ring_size(p, r);
        for (int i = 0, j = n - 1; i < n; j = i++) {
            double ca = -q[j].x * sn + q[j].y * cs - offset;
            double cb = -q[i].x * sn + q[i].y * cs - offset;
            /* half-open rule: a vertex on the line is counted for one edge only */
            if ((ca > 0) == (cb > 0))
                continue;
            double t = ca / (ca - cb);
            double sa = q[j].x * cs + q[j].y * sn, sb = q[i].x * cs + q[i].y * sn;
            if (k < max)
                out[k] = sa + t * (sb - sa);
            k++;
        }
    }
    if (k > max)
        k = max - (max % 2);
    qsort(out, (size_t)k, sizeof *out, shl_cmp_double);
    return k;
}

static double point_segment(ply_pt a, ply_pt b, double x, double y)
{
    double ex = b.x - a.x, ey = b.y - a.y, L2 = ex * ex + ey * ey;
    double t = L2 > 0 ? ((x - a.x) * ex + (y - a.y) * ey) / L2 : 0;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    return hypot(x - (a.x + t * ex), y - (a.y + t * ey));
}

static double boundary_distance_rings(const ply_polygon *p, int r0, int r1, double x, double y);

double ply_boundary_distance(const ply_polygon *p, double x, double y)
{
    return boundary_distance_rings(p, 0, p->n_rings, x, y);
}

/* Rings r0 .. r1 − 1 of p as a region (even-odd). */
static int contains_rings(const ply_polygon *p, int r0, int r1, double x, double y)
{
    int in = 0;
    for (int r = r0; r < r1; r++)
        in ^= in_ring(ring(p, r), ply_ring_size(p, r), x, y);
    return in;
}

/* The nearest edge's distance. An edge whose box lies farther than the best so far in
 * x or in y cannot be nearer (its distance, a hypot, is never below either offset), so
 * its hypot is skipped: fmin would have kept the best anyway. The margin tol covers
 * the rounding of the nearest point a + t (b − a), which can land an ulp or so outside
 * the box: 1e-12 of the coordinates is thousands of ulps. */
static double boundary_distance_rings(const ply_polygon *p, int r0, int r1, double x, double y)
{
    double best = INFINITY;
    for (int r = r0; r < r1; r++) {
        const ply_pt *q = ring(p, r);
        int n = ply_ring_size(p, r);
        for (int i = 0, j = n - 1; i < n; j = i++) {
            double lo_x = fmin(q[i].x, q[j].x), hi_x = fmax(q[i].x, q[j].x);
            double lo_y = fmin(q[i].y, q[j].y), hi_y = fmax(q[i].y, q[j].y);
            double tol = 1e-12 * (fabs(lo_x) + fabs(hi_x) + fabs(lo_y) + fabs(hi_y) + fabs(x) + fabs(y));
            double far = best + tol;
            if (lo_x - x > far || x - hi_x > far || lo_y - y > far || y - hi_y > far)
                continue;
            best = fmin(best, point_segment(q[j], q[i], x, y));
        }
    }
    return best;
}

static int segment_clear_rings(const ply_polygon *p, int r0, int r1, ply_pt a, ply_pt b);

int ply_segment_clear(const ply_polygon *p, ply_pt a, ply_pt b)
{
    return segment_clear_rings(p, 0, p->n_rings, a, b);
}

int ply_segment_clear_of_ring(const ply_polygon *p, int r, ply_pt a, ply_pt b)
{
    return segment_clear_rings(p, r, r + 1, a, b);
}

static int segment_clear_rings(const ply_polygon *p, int r0, int r1, ply_pt a, ply_pt b)
{
    /* Split a-b where it meets the boundary; every piece between meeting points lies
     * wholly inside or outside, so testing its midpoint decides. */
    double ts[2 * PLY_MAX_POINTS + 2];
    int k = 0;
    ts[k++] = 0;
    ts[k++] = 1;
    double dx = b.x - a.x, dy = b.y - a.y, L = hypot(dx, dy);
    if (L == 0)
        return !contains_rings(p, r0, r1, a.x, a.y) || boundary_distance_rings(p, r0, r1, a.x, a.y) < 1e-9;
    double eps = 1e-9 * fmax(size_of(p), 1.0);
    for (int r = r0; r < r1; r++) {
        const ply_pt *q = ring(p, r);
        int n = ply_ring_size(p, r);
        for (int i = 0, j = n - 1; i < n && k < (int)(sizeof ts / sizeof ts[0]) - 2; j = i++) {
            ply_pt c = q[j], d = q[i];
            double ex = d.x - c.x, ey = d.y - c.y;
            double den = dx * ey - dy * ex;
            if (fabs(den) > eps * L) {
                double t = ((c.x - a.x) * ey - (c.y - a.y) * ex) / den;
                double u = ((c.x - a.x) * dy - (c.y - a.y) * dx) / den;
                if (t > 0 && t < 1 && u >= -1e-12 && u <= 1 + 1e-12)
                    ts[k++] = t;
            } else {
                /* parallel: vertices of c-d lying on a-b are meeting points */
                for (int m = 0; m < 2; m++) {
                    ply_pt v = m ? d : c;
                    if (on_segment(a, b, v, eps)) {
                        double t = ((v.x - a.x) * dx + (v.y - a.y) * dy) / (L * L);
                        if (t > 0 && t < 1)
                            ts[k++] = t;
                    }
                }
            }
        }
    }
    qsort(ts, (size_t)k, sizeof ts[0], shl_cmp_double);
    for (int i = 0; i + 1 < k; i++) {
        if (ts[i + 1] - ts[i] < 1e-12)
            continue;
        double t = 0.5 * (ts[i] + ts[i + 1]);
        double x = a.x + t * dx, y = a.y + t * dy;
        if (contains_rings(p, r0, r1, x, y) && boundary_distance_rings(p, r0, r1, x, y) > eps * 10)
            return 0;
    }
    return 1;
}

/* Andrew's monotone chain over the shell (insertion sort: n ≤ PLY_MAX_POINTS and this
 * runs once per area); returns the hull size. h needs n + 1 slots. */
static int hull(const ply_pt *in, int n, ply_pt *h)
{
    ply_pt s[PLY_MAX_POINTS];
    memcpy(s, in, (size_t)n * sizeof *s);
    /* sort by x then y */
    for (int i = 1; i < n; i++) {
        ply_pt v = s[i];
        int j = i - 1;
        while (j >= 0 && (s[j].x > v.x || (s[j].x == v.x && s[j].y > v.y))) {
            s[j + 1] = s[j];
            j--;
        }
        s[j + 1] = v;
    }
    int k = 0;
    for (int i = 0; i < n; i++) {
        while (k >= 2 && orient(h[k - 2], h[k - 1], s[i]) <= 0)
            k--;
        h[k++] = s[i];
    }
    for (int i = n - 2, t = k + 1; i >= 0; i--) {
        while (k >= t && orient(h[k - 2], h[k - 1], s[i]) <= 0)
            k--;
        h[k++] = s[i];
    }
    return k - 1;
}

double ply_min_width(const ply_polygon *p, double *theta)
{
    int n = ply_ring_size(p, 0);
    ply_pt h[PLY_MAX_POINTS + 1];
    int m = hull(ring(p, 0), n, h);
    double best = INFINITY, bt = 0;
    for (int i = 0; i < m; i++) {
        ply_pt a = h[i], b = h[(i + 1) % m];
        double th = atan2(b.y - a.y, b.x - a.x);
        double w = ply_width(p, th, NULL, NULL);
        if (w < best) {
            best = w;
            bt = th;
        }
    }
    /* lanes along θ and θ + π are the same set: report θ in [0, π) */
    bt = fmod(bt + 2 * M_PI, M_PI);
    if (theta)
        *theta = bt;
    return best;
}
