/* SPDX-License-Identifier: MIT
 * coverage.c — lawnmower coverage of one area (see coverage.h for the method). */
#include "coverage.h"

#include <math.h>
#include <string.h>

#define MAX_X 512 /* intersections per scan line */

double cov_turn_length(double d, double r)
{
    if (r <= 0)
        return d;
    if (d >= 2 * r)
        return M_PI * r + (d - 2 * r);
    double beta = acos((d + 2 * r) / (4 * r));
    return r * (M_PI + 4 * beta);
}

static double mod2pi(double x)
{
    x = fmod(x, 2 * M_PI);
    return x < 0 ? x + 2 * M_PI : x;
}

/* The six Dubins words in the frame where the start is the origin and the goal lies on
 * +x at distance dn (lengths normalised by r); a, b the headings in that frame. The
 * closed forms are Shkel & Lumelsky's (2001). Returns 0 when the word does not exist. */
static int dubins_word(int w, double dn, double a, double b, double t[3])
{
    double sa = sin(a), sb = sin(b), ca = cos(a), cb = cos(b), cab = cos(a - b), p2, x;
    switch (w) {
    case 0: /* LSL */
        p2 = 2 + dn * dn - 2 * cab + 2 * dn * (sa - sb);
        if (p2 < 0)
            return 0;
        x = atan2(cb - ca, dn + sa - sb);
        t[0] = mod2pi(-a + x), t[1] = sqrt(p2), t[2] = mod2pi(b - x);
        return 1;
    case 1: /* RSR */
        p2 = 2 + dn * dn - 2 * cab + 2 * dn * (sb - sa);
        if (p2 < 0)
            return 0;
        x = atan2(ca - cb, dn - sa + sb);
        t[0] = mod2pi(a - x), t[1] = sqrt(p2), t[2] = mod2pi(-b + x);
        return 1;
    case 2: /* LSR */
        p2 = -2 + dn * dn + 2 * cab + 2 * dn * (sa + sb);
        if (p2 < 0)
            return 0;
        t[1] = sqrt(p2);
        x = atan2(-ca - cb, dn + sa + sb) - atan2(-2, t[1]);
        t[0] = mod2pi(-a + x), t[2] = mod2pi(-mod2pi(b) + x);
        return 1;
    case 3: /* RSL */
        p2 = -2 + dn * dn + 2 * cab - 2 * dn * (sa + sb);
        if (p2 < 0)
            return 0;
        t[1] = sqrt(p2);
        x = atan2(ca + cb, dn - sa - sb) - atan2(2, t[1]);
        t[0] = mod2pi(a - x), t[2] = mod2pi(b - x);
        return 1;
    case 4: /* RLR */
        x = (6 - dn * dn + 2 * cab + 2 * dn * (sa - sb)) / 8;
        if (fabs(x) > 1)
            return 0;
        t[1] = mod2pi(2 * M_PI - acos(x));
        t[0] = mod2pi(a - atan2(ca - cb, dn - sa + sb) + t[1] / 2);
        t[2] = mod2pi(a - b - t[0] + t[1]);
        return 1;
    default: /* LRL */
        x = (6 - dn * dn + 2 * cab + 2 * dn * (sb - sa)) / 8;
        if (fabs(x) > 1)
            return 0;
        t[1] = mod2pi(2 * M_PI - acos(x));
        t[0] = mod2pi(-a - atan2(ca - cb, dn + sa - sb) + t[1] / 2);
        t[2] = mod2pi(mod2pi(b) - a - t[0] + t[1]);
        return 1;
    }
}

double cov_dubins_path(ply_pt a, double ha, ply_pt b, double hb, double r, cov_dubins *out)
{
    static const int turns[6][3] = {{1, 0, 1}, {-1, 0, -1}, {1, 0, -1}, {-1, 0, 1}, {-1, 1, -1}, {1, -1, 1}};
    double dx = b.x - a.x, dy = b.y - a.y, D = hypot(dx, dy);
    out->a = a;
    out->ha = ha;
    out->r = r;
    if (r <= 0) {
        out->turn[0] = out->turn[1] = out->turn[2] = 0;
        out->seg[0] = out->seg[2] = 0;
        out->seg[1] = D;
        return out->length_m = D;
    }
    double th = atan2(dy, dx), best = INFINITY;
    for (int w = 0; w < 6; w++) {
        double t[3];
        if (!dubins_word(w, D / r, mod2pi(ha - th), mod2pi(hb - th), t))
            continue;
        double len = (t[0] + t[1] + t[2]) * r;
        if (len < best - 1e-9) {
            best = len;
            for (int i = 0; i < 3; i++) {
                out->turn[i] = turns[w][i];
                out->seg[i] = t[i] * r;
            }
        }
    }
    return out->length_m = best;
}

int cov_dubins_sample(const cov_dubins *d, double max_turn_rad, ply_pt *pts, int max)
{
    if (max < 2)
        return 0;
    double x = d->a.x, y = d->a.y, h = d->ha;
    int n = 0;
    pts[n++] = d->a;
    for (int s = 0; s < 3; s++) {
        if (d->seg[s] <= 1e-9)
            continue;
        int steps = 1;
        if (d->turn[s] != 0 && max_turn_rad > 0)
            steps = (int)ceil(d->seg[s] / d->r / max_turn_rad);
        double ds = d->seg[s] / steps;
        for (int k = 0; k < steps; k++) {
            if (d->turn[s] == 0) {
                x += ds * cos(h);
                y += ds * sin(h);
            } else {
                /* exact arc step: the chord of angle ds/r */
                double dh = d->turn[s] * ds / d->r;
                x += d->turn[s] * d->r * (sin(h + dh) - sin(h));
                y -= d->turn[s] * d->r * (cos(h + dh) - cos(h));
                h += dh;
            }
            /* out of room: the last slot keeps being overwritten, so the end is exact */
            pts[n < max ? n++ : max - 1] = (ply_pt){x, y};
        }
    }
    if (n < 2)
        pts[n++] = d->a;
    return n;
}

static ply_pt at(double th, double s, double c);

/* Intervals of scan line `off` (pairs in s, ascending) less the keep-outs of d (none
 * when d is NULL or has none): each stretch of the line within a keep-out's clearance,
 * grown by keepout_end_m along the line so that the turn beyond a lane's end stays
 * out too. cut (may be NULL) gets, per interval, bit 1 when its low end was cut by a
 * keep-out and bit 2 for its high end: those ends are not extended. */
static int intervals(const ply_polygon *p, const cov_def *d, double th, double off, double *s, unsigned char *cut)
{
    int n = ply_scanline(p, th, off, s, MAX_X) / 2;
    if (cut)
        memset(cut, 0, (size_t)n);
    if (!d || !d->keepout || d->keepout->n == 0 || n == 0)
        return n;
    double g = d->keepout_end_m > 0 ? d->keepout_end_m : 0;
    ply_pt o = at(th, 0, off), u = {cos(th), sin(th)};
    ko_iv f[KO_MAX_IV];
    int nf = ko_line(d->keepout, o, u, s[0] - g - 1, s[2 * n - 1] + g + 1, 0, f, KO_MAX_IV);
    if (nf == 0)
        return n;
    int k = 0; /* grow, and merge what growing joins */
    for (int i = 0; i < nf; i++) {
        double lo = f[i].lo - g, hi = f[i].hi + g;
        if (k > 0 && lo <= f[k - 1].hi)
            f[k - 1].hi = fmax(f[k - 1].hi, hi);
        else
            f[k++] = (ko_iv){lo, hi};
    }
    nf = k;
    double out[MAX_X];
    unsigned char oc[MAX_X / 2];
    int m = 0;
    for (int i = 0; i < n; i++) {
        double lo = s[2 * i], hi = s[2 * i + 1];
        unsigned char lo_cut = 0;
        for (int j = 0; j < nf && lo < hi; j++) {
            if (f[j].hi <= lo || f[j].lo >= hi)
                continue;
            if (f[j].lo > lo && m < MAX_X / 2) {
                out[2 * m] = lo;
                out[2 * m + 1] = f[j].lo;
                oc[m++] = lo_cut | 2;
            }
            lo = f[j].hi;
            lo_cut = 1;
        }
        if (lo < hi && m < MAX_X / 2) {
            out[2 * m] = lo;
            out[2 * m + 1] = hi;
            oc[m++] = lo_cut;
        }
    }
    memcpy(s, out, sizeof *out * (size_t)(2 * m));
    if (cut)
        memcpy(cut, oc, (size_t)m);
    return m;
}

/* 1 when the stretch [s0, s1] of line c stays out of every keep-out (grown as above). */
static int clear_of_keepouts(const cov_def *d, double th, double c, double s0, double s1)
{
    if (!d->keepout || d->keepout->n == 0 || !(s1 > s0))
        return 1;
    ko_iv f[4];
    double g = d->keepout_end_m > 0 ? d->keepout_end_m : 0;
    ply_pt o = at(th, 0, c), u = {cos(th), sin(th)};
    return ko_line(d->keepout, o, u, s0 - g, s1 + g, 0, f, 4) == 0;
}

/* Cost of a heading: a turn for every lane plus the area swept at spacing d. */
static double heading_cost(const ply_polygon *p, const cov_def *cd, double th, double d, double T, double A)
{
    double cmin, cmax, s[MAX_X];
    double w = ply_width(p, th, &cmin, &cmax);
    int N = (int)ceil(w / d - 1e-9);
    if (N < 1)
        N = 1;
    double first = cmin + 0.5 * (w - (N - 1) * d);
    int lanes = 0;
    for (int k = 0; k < N; k++)
        lanes += intervals(p, cd, th, first + k * d, s, NULL);
    return A / d + (lanes > 1 ? lanes - 1 : 0) * T;
}

/* The interval of line `off` that overlaps [a, b] the most, widened to the union with
 * it: used to extend a lane so its strip covers slanted boundaries. */
static void widen(const ply_polygon *p, const cov_def *d, double th, double off, double *a, double *b)
{
    double s[MAX_X];
    int n = intervals(p, d, th, off, s, NULL);
    for (int i = 0; i < n; i++) {
        double lo = s[2 * i], hi = s[2 * i + 1];
        if (hi >= *a && lo <= *b) {
            if (lo < *a)
                *a = lo;
            if (hi > *b)
                *b = hi;
        }
    }
}

/* The piece of line c between s0 and s1 does not enter any hole. */
static int clear_of_holes(const ply_polygon *p, double th, double c, double s0, double s1)
{
    for (int r = 1; r < p->n_rings; r++)
        if (!ply_segment_clear_of_ring(p, r, at(th, s0, c), at(th, s1, c)))
            return 0;
    return 1;
}

typedef struct raw_lane {
    double s0, s1;  /* along coordinate, covering strip */
    double c0, c1;  /* the centre interval, for the cell overlap test */
    int line, cell;
} raw_lane;

static ply_pt at(double th, double s, double c)
{
    /* inverse of s = x cos θ + y sin θ, c = −x sin θ + y cos θ */
    ply_pt q = {s * cos(th) - c * sin(th), s * sin(th) + c * cos(th)};
    return q;
}

#define LOOP_MAX (4 * PLY_MAX_POINTS) /* points of one contour pass */

/* Ring r of p offset outward (away from the region it bounds) by D. Without keep-outs
 * (round = 0) each vertex moves along its bisector, mitred up to 4 D at sharp corners,
 * as the hole contours always were; with them (round = 1) the offset is the true one
 * at distance D: round arcs (every 15° at most) at the ring's convex corners, the
 * offset edges' intersection at its reflex ones. Returns the vertex count. */
static int contour(const ply_polygon *p, int r, double D, int round, ply_pt *off)
{
    const ply_pt *q = p->pts + p->ring_start[r];
    int n = ply_ring_size(p, r), m = 0;
    /* a counter-clockwise ring bounds the region on its left: outward is to the right */
    double side = ply_ring_area(p, r) > 0 ? -1 : 1;
    for (int i = 0; i < n && m < LOOP_MAX - 8; i++) {
        ply_pt a = q[(i + n - 1) % n], b = q[i], c = q[(i + 1) % n];
        double e1x = b.x - a.x, e1y = b.y - a.y, l1 = hypot(e1x, e1y);
        double e2x = c.x - b.x, e2y = c.y - b.y, l2 = hypot(e2x, e2y);
        double n1x = side * -e1y / l1, n1y = side * e1x / l1, n2x = side * -e2y / l2, n2y = side * e2x / l2;
        double mx = n1x + n2x, my = n1y + n2y, ml = hypot(mx, my);
        double turn = side * (e1x * e2y - e1y * e2x);
        if (round && turn < 0) {
            /* a convex corner of the region: the arc from one edge's normal to the next */
            double a1 = atan2(n1y, n1x), a2 = atan2(n2y, n2x), da = remainder(a2 - a1, 2 * M_PI);
            int k = 1 + (int)(fabs(da) / (M_PI / 12));
            if (k > 6)
                k = 6;
            for (int j = 0; j <= k; j++) {
                double t = a1 + da * j / k;
                off[m++] = (ply_pt){b.x + D * cos(t), b.y + D * sin(t)};
            }
            continue;
        }
        double k = ml > 1e-9 ? 2.0 / (ml * ml) : 1.0; /* miter: 1 / cos(half angle)… */
        if (!round && k > 4)
            k = 4; /* …limited at sharp corners */
        off[m++] = (ply_pt){b.x + D * k * mx, b.y + D * k * my};
    }
    return m;
}

/* Plans at the fixed heading d->angle (d already checked). */
static shl_code plan_once(const ply_polygon *p, const cov_def *d, cov_plan *out, shl_err *e)
{
    double dd = d->spacing_m, r = d->turn_radius_m;
    memset(out, 0, sizeof *out - sizeof out->lanes);
    out->area_m2 = ply_area(p);
    out->min_width_m = ply_min_width(p, &out->min_width_theta);
    if (out->min_width_m / dd > COV_MAX_LANES)
        return shl_fail(e, SHL_ERANGE, "spacing_m", "the area needs more than %d lanes at %.1f m spacing", COV_MAX_LANES, dd);

    double th = d->angle;
    out->theta = fmod(th + 2 * M_PI, M_PI);
    th = out->theta;
    double cmin, cmax;
    double w = ply_width(p, th, &cmin, &cmax);
    out->width_m = w;
    int N = (int)ceil(w / dd - 1e-9);
    if (N < 1)
        N = 1;
    out->n_lines = N;
    /* N lanes are forced either way: spread them evenly across the width (a little
     * closer than asked) rather than leave one narrow strip for the last lane. (Laying
     * them d apart from one side, the narrow gap where lanes are short, saved 0.04 % on
     * a tapering pentagon and 0.4 % on the convex example: not worth the pod given up.) */
    double line_at[COV_MAX_LANES]; /* 64 kB of stack */
    dd = w / N;
    out->spacing_m = dd;
    for (int k = 0; k < N; k++)
        line_at[k] = cmin + (k + 0.5) * dd;

    /* lanes per scan line and cells (scratch on the stack: ~400 kB at COV_MAX_LANES) */
    raw_lane raw[COV_MAX_LANES];
    int nr = 0, n_cells = 0;
    int prev_from = 0, prev_to = 0; /* raw indices of the previous line's lanes */
    for (int k = 0; k < N; k++) {
        double c = line_at[k], s[MAX_X];
        unsigned char cut[MAX_X / 2];
        int ni = intervals(p, d, th, c, s, cut);
        int from = nr;
        for (int i = 0; i < ni; i++) {
            if (nr == COV_MAX_LANES)
                return shl_fail(e, SHL_ERANGE, "spacing_m", "the area needs more than %d lanes", COV_MAX_LANES);
            raw_lane *L = &raw[nr++];
            L->c0 = s[2 * i];
            L->c1 = s[2 * i + 1];
            L->s0 = L->c0;
            L->s1 = L->c1;
            /* the strip's edges, clamped inside the area's extent */
            double lo = k > 0 ? 0.5 * (line_at[k - 1] + c) : cmin + 1e-9;
            double hi = k < N - 1 ? 0.5 * (c + line_at[k + 1]) : cmax - 1e-9;
            widen(p, d, th, lo, &L->s0, &L->s1);
            widen(p, d, th, hi, &L->s0, &L->s1);
            /* an end that meets a hole (another interval follows on the same line) keeps
             * its extension only while the lane stays out of the hole; an end a keep-out
             * cut is not extended, and no extension may reach one */
            if (i > 0 && L->s0 < L->c0 && !clear_of_holes(p, th, c, L->s0, L->c0))
                L->s0 = L->c0;
            if (i < ni - 1 && L->s1 > L->c1 && !clear_of_holes(p, th, c, L->c1, L->s1))
                L->s1 = L->c1;
            if (i == 0 && !(cut[i] & 1))
                L->s0 -= d->run_m;
            if (i == ni - 1 && !(cut[i] & 2))
                L->s1 += d->run_m;
            if ((cut[i] & 1) || (L->s0 < L->c0 && !clear_of_keepouts(d, th, c, L->s0, L->c0)))
                L->s0 = L->c0;
            if ((cut[i] & 2) || (L->s1 > L->c1 && !clear_of_keepouts(d, th, c, L->c1, L->s1)))
                L->s1 = L->c1;
            L->line = k;
            L->cell = -1;
        }
        /* a lane continues the cell of the previous line's lane when they overlap one to
         * one; otherwise (a split, a merge, a new piece) it opens a cell */
        for (int i = from; i < nr; i++) {
            int match = -1, count = 0;
            for (int j = prev_from; j < prev_to; j++)
                if (raw[j].c1 >= raw[i].c0 && raw[j].c0 <= raw[i].c1) {
                    match = j;
                    count++;
                }
            if (count == 1) {
                int back = 0;
                for (int m = from; m < nr; m++)
                    if (raw[match].c1 >= raw[m].c0 && raw[match].c0 <= raw[m].c1)
                        back++;
                if (back == 1) {
                    raw[i].cell = raw[match].cell;
                    continue;
                }
            }
            raw[i].cell = n_cells++;
        }
        prev_from = from;
        prev_to = nr;
    }
    out->n_cells = n_cells;

    /* fly the cells: nearest entry corner first, boustrophedon inside */
    char cell_done[COV_MAX_LANES];
    memset(cell_done, 0, sizeof cell_done);
    ply_pt pos = {d->start_x, d->start_y};
    int have_pos = isfinite(d->start_x) && isfinite(d->start_y) && (d->start_x != 0 || d->start_y != 0);
    int nl = 0;
    for (int visited = 0; visited < n_cells; visited++) {
        int best_c = -1, best_first = 0, best_dir = 0;
        double best = INFINITY;
        for (int cidx = 0; cidx < n_cells; cidx++) {
            if (cell_done[cidx])
                continue;
            int lo = -1, hi = -1;
            for (int i = 0; i < nr; i++)
                if (raw[i].cell == cidx) {
                    if (lo < 0)
                        lo = i;
                    hi = i;
                }
            for (int f = 0; f < 2; f++)
                for (int dir = 0; dir < 2; dir++) {
                    const raw_lane *L = &raw[f ? hi : lo];
                    ply_pt entry = at(th, dir ? L->s1 : L->s0, line_at[L->line]);
                    double dist = have_pos ? hypot(entry.x - pos.x, entry.y - pos.y) : (double)(cidx * 4 + f * 2 + dir);
                    if (dist < best) {
                        best = dist;
                        best_c = cidx;
                        best_first = f;
                        best_dir = dir;
                    }
                }
        }
        if (have_pos && visited > 0)
            out->link_length_m += best;
        else if (have_pos)
            out->entry_length_m = best;
        cell_done[best_c] = 1;
        /* the cell's lanes in order of their line, from the chosen end */
        int idx[COV_MAX_LANES], m = 0;
        for (int i = 0; i < nr; i++)
            if (raw[i].cell == best_c)
                idx[m++] = i;
        int dir = best_dir; /* 0: from s0 to s1 */
        for (int j = 0; j < m; j++) {
            const raw_lane *L = &raw[idx[best_first ? m - 1 - j : j]];
            double c = line_at[L->line];
            cov_lane *o = &out->lanes[nl++];
            o->a = at(th, dir ? L->s1 : L->s0, c);
            o->b = at(th, dir ? L->s0 : L->s1, c);
            o->cell = best_c;
            o->line = L->line;
            out->lane_length_m += L->s1 - L->s0;
            if (j > 0) {
                /* a turn between adjacent lanes; where their ends do not line up
                 * the Dubins path cuts the corner */
                const cov_lane *prev = &out->lanes[nl - 2];
                cov_dubins db;
                out->turn_length_m += cov_dubins_path(prev->b, atan2(prev->b.y - prev->a.y, prev->b.x - prev->a.x), o->a,
                                                      atan2(o->b.y - o->a.y, o->b.x - o->a.x), r, &db);
                out->n_turns++;
                if (dd < 2 * r)
                    out->n_omega++;
            }
            dir = !dir;
        }
        pos = out->lanes[nl - 1].b;
        have_pos = 1;
    }
    /* A contour pass around each hole, d/2 out from its edge: straight lanes cut by a
     * hole leave slivers under its slanted edges that no lane reaches within d/2; a
     * loop around the hole covers them (and images the hole's surroundings, as a
     * survey around an obstruction would). With keep-outs the loop runs d/2 beyond the
     * clearance, around every zone that reaches into the area, and a loop that would
     * come within a clearance anywhere (a concave zone, a neighbour) is left out. */
    const ko_set *ks = d->keepout && d->keepout->n ? d->keepout : NULL;
    int n_loops = ks ? ks->n : p->n_rings - 1, cell_id = -1;
    for (int z = 0; z < n_loops; z++) {
        const ply_polygon *zp = ks ? ks->z[z].poly : p;
        int ring = ks ? ks->z[z].ring : z + 1;
        double offset = 0.5 * dd + (ks ? ks->z[z].clearance_m : 0);
        ply_pt off[LOOP_MAX];
        int n = contour(zp, ring, offset, ks != NULL, off);
        if (n < 3)
            continue;
        /* with keep-outs, the loop is flown in runs: a piece outside the area is not
         * flown, nor one that would come within a clearance (a concave zone's narrow
         * inlet, a neighbouring zone); each run is a cell of its own */
        int run = 0;
        for (int i = 0; i < n; i++) {
            /* with keep-outs, tested in pieces of at most half a spacing, so that only
             * what must go goes */
            ply_pt a0 = off[i], b0 = off[(i + 1) % n];
            int pieces = ks ? 1 + (int)(hypot(b0.x - a0.x, b0.y - a0.y) / (0.5 * dd)) : 1;
            for (int j = 0; j < pieces; j++) {
                ply_pt a = {a0.x + (b0.x - a0.x) * j / pieces, a0.y + (b0.y - a0.y) * j / pieces};
                ply_pt b = {a0.x + (b0.x - a0.x) * (j + 1) / pieces, a0.y + (b0.y - a0.y) * (j + 1) / pieces};
                int keep = 1;
                if (ks) {
                    ply_pt mid = {0.5 * (a.x + b.x), 0.5 * (a.y + b.y)};
                    /* a piece just outside still images the area's edge within half a spacing */
                    int in = ply_contains(p, mid.x, mid.y) || ply_contains(p, a.x, a.y) || ply_contains(p, b.x, b.y) ||
                             ply_boundary_distance(p, mid.x, mid.y) < 0.5 * dd;
                    keep = in && ko_segment_clear(ks, a, b, -KO_TOLERANCE_M);
                    out->loops_dropped += in && !keep;
                }
                if (!keep) {
                    run = 0;
                    continue;
                }
                if (nl + 1 > COV_MAX_LANES)
                    return shl_fail(e, SHL_ERANGE, "spacing_m", "the area needs more than %d lanes", COV_MAX_LANES);
                if (!run) {
                    out->link_length_m += hypot(a.x - pos.x, a.y - pos.y);
                    run = cell_id--;
                }
                cov_lane *o = &out->lanes[nl++];
                o->a = a;
                o->b = b;
                o->cell = run;
                o->line = -1;
                out->lane_length_m += hypot(b.x - a.x, b.y - a.y);
                pos = b;
            }
        }
    }
    out->n_lanes = nl;
    /* the yardstick at the spacing flown: its lane count at the minimum width, each
     * turn over that spacing */
    int n_min = (int)ceil(out->min_width_m / dd - 1e-9);
    out->lower_bound_m = out->area_m2 / dd + (n_min > 1 ? n_min - 1 : 0) * cov_turn_length(dd, r);
    out->path_length_m = out->lane_length_m + out->turn_length_m + out->link_length_m;
    return SHL_OK;
}

/* The sweep heading: the least A/d + lanes × T over the shell's edge directions and a
 * grid. (Planning the best six headings in full, extensions and staggers included,
 * chose the same heading for a tapering pentagon and worse-balanced partitions for the
 * 20 km² example: not kept.) */
shl_code cov_plan_area(const ply_polygon *p, const cov_def *d, cov_plan *out, shl_err *e)
{
    if (!(d->spacing_m > 0) || !isfinite(d->spacing_m))
        return shl_fail(e, SHL_EINVAL, "spacing_m", "lane spacing must be > 0");
    if (!(d->turn_radius_m >= 0) || !isfinite(d->turn_radius_m) || !(d->run_m >= 0))
        return shl_fail(e, SHL_EINVAL, "turn_radius_m", "turn radius and run-in must be ≥ 0");
    if (d->fixed_angle)
        return plan_once(p, d, out, e);
    double dd = d->spacing_m, T = cov_turn_length(dd, d->turn_radius_m), A = ply_area(p);
    double best = INFINITY;
    cov_def dk = *d;
    dk.fixed_angle = 1;
    int ns = ply_ring_size(p, 0);
    const ply_pt *q = p->pts + p->ring_start[0];
    double step = d->angle_step_rad > 0 ? d->angle_step_rad : M_PI / 180;
    int n_grid = (int)ceil(M_PI / step);
    for (int i = 0; i < ns + n_grid; i++) {
        double t;
        if (i < ns) {
            ply_pt a = q[i], b = q[(i + 1) % ns];
            t = fmod(atan2(b.y - a.y, b.x - a.x) + 2 * M_PI, M_PI);
        } else {
            t = (i - ns) * step;
        }
        double c = heading_cost(p, d, t, dd, T, A);
        if (c < best - 1e-9) {
            best = c;
            dk.angle = t;
        }
    }
    return plan_once(p, &dk, out, e);
}

static double lane_len(const cov_lane *l)
{
    return hypot(l->b.x - l->a.x, l->b.y - l->a.y);
}

/* What the plan flies from the end of lane i to the start of lane i + 1: nothing when
 * they touch (a hole contour), a Dubins turn between neighbours, a straight link
 * (routed round holes by the planner, about as long) further away. */
static double connector(const cov_plan *p, int i, double d, double r)
{
    const cov_lane *a = &p->lanes[i], *b = &p->lanes[i + 1];
    double g = hypot(b->a.x - a->b.x, b->a.y - a->b.y);
    if (g < 1e-6)
        return 0;
    if (g > 3 * d + 4 * r)
        return g;
    cov_dubins db;
    return cov_dubins_path(a->b, atan2(a->b.y - a->a.y, a->b.x - a->a.x), b->a, atan2(b->b.y - b->a.y, b->b.x - b->a.x),
                           r, &db);
}

/* From the depot to lane i's start (to = 1) or from its end back (to = 0); 0 without one. */
static double depot_leg(const cov_plan *p, int i, const ply_pt *depot, int to)
{
    if (!depot)
        return 0;
    ply_pt q = to ? p->lanes[i].a : p->lanes[i].b;
    return hypot(q.x - depot->x, q.y - depot->y);
}

/* Cuts the lanes into at most n contiguous runs, each growing while its length stays
 * within M (the last takes what is left); 1 when every run fits. Fills *out if given.
 * conn[i]: the connector after lane i. */
static int split_greedy(const cov_plan *p, int n, const double *conn, const ply_pt *depot, double M, cov_split *out)
{
    int lane = 0, k = 0, fits = 1;
    for (; k < n && lane < p->n_lanes; k++) {
        int first = lane;
        double acc = depot_leg(p, lane, depot, 1) + lane_len(&p->lanes[lane]);
        for (lane++; lane < p->n_lanes; lane++) {
            double grown = acc + conn[lane - 1] + lane_len(&p->lanes[lane]);
            if (k < n - 1 && grown + depot_leg(p, lane, depot, 0) > M)
                break;
            acc = grown;
        }
        acc += depot_leg(p, lane - 1, depot, 0);
        fits &= acc <= M;
        if (out) {
            out->first_lane[k] = first;
            out->n_lanes[k] = lane - first;
            out->length_m[k] = acc;
            out->makespan_m = fmax(out->makespan_m, acc);
        }
    }
    for (; out && k < n; k++)
        out->first_lane[k] = p->n_lanes; /* nothing left for these */
    return fits;
}

void cov_split_costs(const cov_plan *plan, int n, double d, double r, const ply_pt *depot, cov_split *fo,
                     cov_split *pa)
{
    if (n < 1)
        n = 1;
    if (n > COV_MAX_VEHICLES)
        n = COV_MAX_VEHICLES;
    memset(fo, 0, sizeof *fo);
    memset(pa, 0, sizeof *pa);
    fo->n = pa->n = n;
    fo->formation = 1;
    /* formation sweep: every vehicle flies the length of the group's lanes, abreast; the
     * group turns together with each vehicle turning over n·d */
    int groups = (plan->n_lanes + n - 1) / n;
    for (int k = 0; k < n; k++) {
        double len = 0;
        int mine = 0;
        for (int g = 0; g < groups; g++) {
            /* the group's lane length is its longest lane: vehicles stay abreast */
            double longest = 0;
            for (int j = g * n; j < (g + 1) * n && j < plan->n_lanes; j++)
                longest = fmax(longest, lane_len(&plan->lanes[j]));
            len += longest;
            if (g * n + k < plan->n_lanes)
                mine++;
        }
        len += (groups > 1 ? groups - 1 : 0) * cov_turn_length(n * d, r);
        if (plan->n_lanes > 0)
            len += depot_leg(plan, 0, depot, 1) + depot_leg(plan, plan->n_lanes - 1, depot, 0);
        fo->n_lanes[k] = mine;
        fo->length_m[k] = len;
        fo->makespan_m = fmax(fo->makespan_m, len);
    }
    /* partition: contiguous runs of lanes, each flown with the connectors the plan
     * will fly (turns as Dubins paths, links between cells straight) plus the run from
     * the depot to its first lane and back from its last. The smallest makespan over
     * contiguous runs is found by bisection on the makespan, each candidate checked
     * greedily (a run grows while it fits). */
    int nl = plan->n_lanes;
    if (nl == 0)
        return;
    double lim_lo = 0, lim_hi = 0, conn[COV_MAX_LANES]; /* 64 kB of stack */
    for (int i = 0; i < nl; i++) {
        conn[i] = i + 1 < nl ? connector(plan, i, d, r) : 0;
        lim_hi += lane_len(&plan->lanes[i]) + conn[i];
    }
    lim_hi += depot_leg(plan, 0, depot, 1) + depot_leg(plan, nl - 1, depot, 0);
    for (int it = 0; it < 60 && lim_hi - lim_lo > 1e-3 * lim_hi; it++) {
        double M = 0.5 * (lim_lo + lim_hi);
        if (split_greedy(plan, n, conn, depot, M, NULL))
            lim_hi = M;
        else
            lim_lo = M;
    }
    split_greedy(plan, n, conn, depot, lim_hi, pa);
}
