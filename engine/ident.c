/* SPDX-License-Identifier: MIT
 * ident.c — identification from trials (see ident.h): log checks shared by every fit,
 * the yaw process model (ARX start, Levenberg–Marquardt on the simulated output), the
 * relay limit cycle and its describing-function coefficient, the tow-test polynomial,
 * the equivalent-ellipsoid added masses and the open-loop replay of a logged trial.
 * The only allocations are scratch blocks taken once per call (the time check's copy of
 * the steps, the yaw fit's work arrays, the tow test's sorted speeds), never inside a
 * loop over samples. */
#include "ident.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "env.h"

#define YAW_NP 5 /* K, log T, τ, b, x0 */

/* ---- log checks --------------------------------------------------------------------- */

static shl_code check_size(size_t n, size_t nmin, const char *field, shl_err *e)
{
    if (n > IDN_MAX_SAMPLES)
        return shl_fail(e, SHL_ERANGE, field, "log has %zu samples; at most %d are accepted",
                        n, IDN_MAX_SAMPLES);
    if (n < nmin)
        return shl_fail(e, SHL_EINVAL, field,
                        "log too short: %zu samples, at least %zu are needed", n, nmin);
    return SHL_OK;
}

static shl_code check_finite(const double *x, size_t n, const char *field, shl_err *e)
{
    if (!x)
        return shl_fail(e, SHL_EINVAL, field, "column is missing (NULL)");
    for (size_t k = 0; k < n; k++)
        if (!isfinite(x[k]))
            return shl_fail(e, SHL_EINVAL, field, "column %s row %zu is %s", field, k,
                            isnan(x[k]) ? "NaN" : "infinite");
    return SHL_OK;
}

/* Sorted time, and no step longer than 5× the median: a longer gap means the logger
 * dropped data, and a fit across it would invent the missing response. */
static shl_code check_time(const double *t, size_t n, shl_err *e)
{
    shl_code c = check_finite(t, n, "t", e);
    if (c)
        return c;
    for (size_t k = 1; k < n; k++)
        if (!(t[k] > t[k - 1]))
            return shl_fail(e, SHL_EINVAL, "t",
                            "time must increase strictly: row %zu (%.6g s) %s row %zu (%.6g s)",
                            k, t[k], t[k] == t[k - 1] ? "repeats" : "is before", k - 1,
                            t[k - 1]);
    if (n < 3)
        return SHL_OK;
    double *dt = malloc((n - 1) * sizeof *dt);
    if (!dt)
        return shl_fail(e, SHL_ENOMEM, "t", "no memory for %zu time steps", n - 1);
    for (size_t k = 1; k < n; k++)
        dt[k - 1] = t[k] - t[k - 1];
    qsort(dt, n - 1, sizeof *dt, shl_cmp_double);
    double med = dt[(n - 1) / 2];
    free(dt);
    for (size_t k = 1; k < n; k++)
        if (t[k] - t[k - 1] > 5 * med)
            return shl_fail(e, SHL_EINVAL, "t",
                            "gap in the log: %.6g s between rows %zu and %zu (t = %.6g s), "
                            "more than 5x the median step %.6g s; split the log there",
                            t[k] - t[k - 1], k - 1, k, t[k - 1], med);
    return SHL_OK;
}

static shl_code check_excited(const double *x, size_t n, const char *field, double min_range,
                              double *lo, double *hi, shl_err *e)
{
    double a = x[0], b = x[0];
    for (size_t k = 1; k < n; k++) {
        if (x[k] < a)
            a = x[k];
        if (x[k] > b)
            b = x[k];
    }
    if (lo)
        *lo = a;
    if (hi)
        *hi = b;
    if (!(b - a > min_range))
        return shl_fail(e, SHL_EINVAL, field,
                        "no excitation: %s stays within %.3g of %.6g; the trial must move it",
                        field, min_range, a);
    return SHL_OK;
}

/* Solves A x = g (m ≤ 5, row-major, A and g destroyed) by Gaussian elimination with
 * partial pivoting; −1 when singular. */
static int solve_small(double *A, double *g, int m, double *x)
{
    for (int c = 0; c < m; c++) {
        int p = c;
        for (int r = c + 1; r < m; r++)
            if (fabs(A[r * m + c]) > fabs(A[p * m + c]))
                p = r;
        if (!(fabs(A[p * m + c]) > 1e-300))
            return -1;
        if (p != c) {
            for (int j = 0; j < m; j++) {
                double tmp = A[c * m + j];
                A[c * m + j] = A[p * m + j];
                A[p * m + j] = tmp;
            }
            double tmp = g[c];
            g[c] = g[p];
            g[p] = tmp;
        }
        for (int r = c + 1; r < m; r++) {
            double f = A[r * m + c] / A[c * m + c];
            for (int j = c; j < m; j++)
                A[r * m + j] -= f * A[c * m + j];
            g[r] -= f * g[c];
        }
    }
    for (int r = m - 1; r >= 0; r--) {
        double s = g[r];
        for (int j = r + 1; j < m; j++)
            s -= A[r * m + j] * x[j];
        x[r] = s / A[r * m + r];
    }
    return 0;
}

/* ---- yaw ---------------------------------------------------------------------------- */

idn_yaw_opts idn_yaw_opts_default(void)
{
    idn_yaw_opts o;
    memset(&o, 0, sizeof o);
    o.fit_bias = 1;
    o.max_iter = 50;
    return o;
}

/* δ(t_k − τ), the log's input taken linear between samples and held before t[0]; *j is
 * a cursor that only moves forward, since the query times increase. */
static double delayed(const double *t, const double *u, size_t n, double tq, size_t *j)
{
    if (tq <= t[0])
        return u[0];
    while (*j + 1 < n && t[*j + 1] <= tq)
        (*j)++;
    if (*j + 1 >= n)
        return u[n - 1];
    double w = (tq - t[*j]) / (t[*j + 1] - t[*j]);
    return u[*j] + w * (u[*j + 1] - u[*j]);
}

/* Output of T ẋ = −x + K δ(t − τ), r̂ = x + b: the process model r/δ = K e^{−τs}/(Ts + 1)
 * of seed 001 §5.2.1 (eqs. 42, 46, with the delay and bias process-model tools offer).
 * Each step is the exact solution for an
 * input linear over the step (first-order hold), so uneven steps cost no accuracy:
 * x₊ = a x + K[(1 − a) u₀ + (u₁ − u₀)(1 − T(1 − a)/h)], a = e^{−h/T}. */
static void yaw_sim(const double *t, const double *u, size_t n, const double p[YAW_NP],
                    double *yhat)
{
    double K = p[0], T = exp(p[1]), tau = p[2], b = p[3], x = p[4];
    size_t j = 0;
    double u0 = delayed(t, u, n, t[0] - tau, &j);
    yhat[0] = x + b;
    for (size_t k = 1; k < n; k++) {
        double h = t[k] - t[k - 1];
        double u1 = delayed(t, u, n, t[k] - tau, &j);
        double q = h / T;
        double a = exp(-q);
        double one_a = -expm1(-q);
        /* 1 − (1 − a)/q → q/2 as q → 0; the series avoids the cancellation */
        double foh = q < 1e-4 ? q / 2 - q * q / 6 : 1 - one_a / q;
        x = a * x + K * (one_a * u0 + (u1 - u0) * foh);
        yhat[k] = x + b;
        u0 = u1;
    }
}

static double sse(const double *y, const double *yhat, size_t n)
{
    double s = 0;
    for (size_t k = 0; k < n; k++) {
        double d = y[k] - yhat[k];
        s += d * d;
    }
    return s;
}

/* Rudder steps: moves of the input by more than 20 % of its range from the level it
 * last settled at; a ramp through a rate-limited drive counts once. */
static int count_steps(const double *u, size_t n, double range)
{
    double ref = u[0], thr = 0.2 * range, still = 0.01 * range;
    int steps = 0, moving = 0;
    for (size_t k = 1; k < n; k++) {
        if (!moving && fabs(u[k] - ref) > thr) {
            steps++;
            moving = 1;
        }
        if (moving && fabs(u[k] - u[k - 1]) <= still) {
            moving = 0;
            ref = u[k];
        }
    }
    return steps;
}

/* Start for the output-error search: the model written as the trapezoidal regression
 * ẏ_{k+½} = −y_{k+½}/T + (K/T) u_{k+½} + b/T on a lightly smoothed output — ARX on
 * the discretised model, biased by noise (errors in variables), which the
 * refinement then removes. */
static void yaw_arx(const double *t, const double *u, const double *ys, size_t n, double tau,
                    int fit_bias, double p[YAW_NP])
{
    double A[9] = {0}, g[3] = {0}, th[3] = {0};
    int m = fit_bias ? 3 : 2;
    size_t j0 = 0, j1 = 0;
    for (size_t k = 0; k + 1 < n; k++) {
        double h = t[k + 1] - t[k];
        double ua = delayed(t, u, n, t[k] - tau, &j0);
        size_t jj = j1;
        double ub = delayed(t, u, n, t[k + 1] - tau, &jj);
        j1 = jj;
        double phi[3] = {0.5 * (ys[k] + ys[k + 1]), 0.5 * (ua + ub), 1};
        double dy = (ys[k + 1] - ys[k]) / h;
        for (int r = 0; r < m; r++) {
            g[r] += phi[r] * dy;
            for (int c = 0; c < m; c++)
                A[r * m + c] += phi[r] * phi[c];
        }
    }
    double T = NAN, K = NAN, b = 0;
    if (solve_small(A, g, m, th) == 0 && th[0] < 0) {
        T = -1 / th[0];
        K = th[1] * T;
        b = fit_bias ? th[2] * T : 0;
    }
    double span = t[n - 1] - t[0];
    if (!isfinite(T) || T > span || T < 1e-3 * span / (double)n) {
        /* no stable pole in the regression: start from a tenth of the log */
        T = span / 10;
        K = 0;
        b = 0;
    }
    p[0] = isfinite(K) ? K : 0;
    p[1] = log(T);
    p[2] = tau;
    p[3] = b;
    p[4] = ys[0] - b;
}

shl_code idn_fit_yaw(const double *t, const double *delta_r, const double *r,
                     const double *psi, size_t n, const idn_yaw_opts *opts, idn_yaw_fit *out,
                     shl_err *e)
{
    idn_yaw_opts o = opts ? *opts : idn_yaw_opts_default();
    if (o.max_iter <= 0)
        o.max_iter = 50;
    if (!out)
        return shl_fail(e, SHL_EINVAL, "out", "no output struct given");
    if (!(o.max_delay_s >= 0) || !isfinite(o.max_delay_s))
        return shl_fail(e, SHL_EINVAL, "max_delay_s", "must be >= 0 s, got %g", o.max_delay_s);
    shl_code c = check_size(n, IDN_YAW_MIN_SAMPLES, "t", e);
    if (c || (c = check_time(t, n, e)) || (c = check_finite(delta_r, n, "delta_r", e)))
        return c;
    const char *ycol = r ? "r" : "psi";
    if ((c = check_finite(r ? r : psi, n, ycol, e)))
        return c;
    double ulo, uhi;
    if ((c = check_excited(delta_r, n, "delta_r", 1e-6, &ulo, &uhi, e)))
        return c;
    if (o.max_delay_s > 0.5 * (t[n - 1] - t[0]))
        return shl_fail(e, SHL_EINVAL, "max_delay_s",
                        "%g s is more than half the log (%g s)", o.max_delay_s,
                        t[n - 1] - t[0]);

    /* y, ŷ, a trial ŷ, and the Jacobian's columns (the first two also hold the smoothed
     * output during the start search) */
    double *buf = malloc((size_t)(3 + YAW_NP) * n * sizeof *buf);
    if (!buf)
        return shl_fail(e, SHL_ENOMEM, "t", "no memory for a %zu-sample fit", n);
    double *y = buf, *yhat = buf + n, *ytry = buf + 2 * n, *jac = buf + 3 * n;

    if (r) {
        memcpy(y, r, n * sizeof *y);
    } else {
        /* heading: unwrap, smooth lightly ([1 2 1]/4), then central differences over the
         * uneven steps, since differencing raw heading doubles its noise per sample */
        double *uw = jac, *sm = jac + n;
        uw[0] = psi[0];
        for (size_t k = 1; k < n; k++)
            uw[k] = uw[k - 1] + remainder(psi[k] - psi[k - 1], 2 * M_PI);
        sm[0] = uw[0];
        sm[n - 1] = uw[n - 1];
        for (size_t k = 1; k + 1 < n; k++)
            sm[k] = 0.25 * (uw[k - 1] + 2 * uw[k] + uw[k + 1]);
        y[0] = (sm[1] - sm[0]) / (t[1] - t[0]);
        y[n - 1] = (sm[n - 1] - sm[n - 2]) / (t[n - 1] - t[n - 2]);
        for (size_t k = 1; k + 1 < n; k++)
            y[k] = (sm[k + 1] - sm[k - 1]) / (t[k + 1] - t[k - 1]);
    }
    double *ys = jac;
    ys[0] = y[0];
    ys[n - 1] = y[n - 1];
    for (size_t k = 1; k + 1 < n; k++)
        ys[k] = 0.25 * (y[k - 1] + 2 * y[k] + y[k + 1]);

    /* the delay enters nonlinearly, so the start is the best of a grid of delays */
    int n_grid = o.max_delay_s > 0 ? 11 : 1;
    double p[YAW_NP], best = INFINITY;
    for (int gi = 0; gi < n_grid; gi++) {
        double tau = n_grid > 1 ? o.max_delay_s * gi / (n_grid - 1) : 0;
        double q[YAW_NP];
        yaw_arx(t, delta_r, ys, n, tau, o.fit_bias, q);
        yaw_sim(t, delta_r, n, q, ytry);
        double s = sse(y, ytry, n);
        if (s < best) {
            best = s;
            memcpy(p, q, sizeof p);
        }
    }
    if (!(best < INFINITY)) { /* no start has a finite error: p was never set */
        free(buf);
        return shl_fail(e, SHL_EINVAL, ycol, "%s is too large to fit: the model's squared error overflows", ycol);
    }

    /* Levenberg–Marquardt on the output error (prediction error of the output-error
     * model, which is what the process-model fit of §5.2.1 minimises) */
    int act[YAW_NP], m = 0;
    act[m++] = 0;
    act[m++] = 1;
    if (o.max_delay_s > 0)
        act[m++] = 2;
    if (o.fit_bias)
        act[m++] = 3;
    act[m++] = 4;
    double dt_mean = (t[n - 1] - t[0]) / (double)(n - 1);
    double urange = uhi - ulo;
    yaw_sim(t, delta_r, n, p, yhat);
    double cost = sse(y, yhat, n), lambda = 1e-3;
    int it = 0;
    for (; it < o.max_iter; it++) {
        for (int a = 0; a < m; a++) {
            int i = act[a];
            double h;
            switch (i) {
            case 0: h = 1e-6 * (fabs(p[0]) + 1e-3); break;
            case 1: h = 1e-6; break;
            case 2: h = 1e-3 * dt_mean; break;
            default: h = 1e-6 * (fabs(p[i]) + 1e-3 * fabs(p[0]) * urange + 1e-9); break;
            }
            double q[YAW_NP];
            memcpy(q, p, sizeof q);
            q[i] = p[i] + h;
            if (i == 2 && q[2] > o.max_delay_s)
                q[2] = p[2] - h, h = -h;
            yaw_sim(t, delta_r, n, q, jac + (size_t)a * n);
            for (size_t k = 0; k < n; k++)
                jac[(size_t)a * n + k] = (jac[(size_t)a * n + k] - yhat[k]) / h;
        }
        double H[YAW_NP * YAW_NP] = {0}, g[YAW_NP] = {0};
        for (int a = 0; a < m; a++) {
            const double *ja = jac + (size_t)a * n;
            double s = 0;
            for (size_t k = 0; k < n; k++)
                s += ja[k] * (y[k] - yhat[k]);
            g[a] = s;
            for (int b2 = a; b2 < m; b2++) {
                const double *jb = jac + (size_t)b2 * n;
                double sab = 0;
                for (size_t k = 0; k < n; k++)
                    sab += ja[k] * jb[k];
                H[a * m + b2] = H[b2 * m + a] = sab;
            }
        }
        int accepted = 0;
        double prev = cost;
        while (lambda < 1e12) {
            double A[YAW_NP * YAW_NP], gg[YAW_NP], dp[YAW_NP];
            memcpy(A, H, sizeof A);
            memcpy(gg, g, sizeof gg);
            for (int a = 0; a < m; a++)
                A[a * m + a] += lambda * (H[a * m + a] + 1e-12);
            if (solve_small(A, gg, m, dp) != 0) {
                lambda *= 10;
                continue;
            }
            double q[YAW_NP];
            memcpy(q, p, sizeof q);
            for (int a = 0; a < m; a++)
                q[act[a]] += dp[a];
            if (q[2] < 0)
                q[2] = 0;
            if (q[2] > o.max_delay_s)
                q[2] = o.max_delay_s;
            yaw_sim(t, delta_r, n, q, ytry);
            double s = sse(y, ytry, n);
            if (isfinite(s) && s < cost) {
                memcpy(p, q, sizeof p);
                memcpy(yhat, ytry, n * sizeof *yhat);
                cost = s;
                lambda = lambda / 3 > 1e-9 ? lambda / 3 : 1e-9;
                accepted = 1;
                break;
            }
            lambda *= 4;
        }
        if (!accepted || prev - cost <= 1e-10 * prev)
            break;
    }

    double mean = 0;
    for (size_t k = 0; k < n; k++)
        mean += y[k];
    mean /= (double)n;
    double var = 0;
    for (size_t k = 0; k < n; k++)
        var += (y[k] - mean) * (y[k] - mean);
    memset(out, 0, sizeof *out);
    out->K = p[0];
    out->T = exp(p[1]);
    out->tau = p[2];
    out->bias = p[3];
    out->y0 = p[4];
    out->fit_percent = var > 0 ? 100 * (1 - sqrt(cost / var)) : 0;
    out->rms = sqrt(cost / (double)n);
    out->n_used = n;
    out->n_steps = count_steps(delta_r, n, urange);
    out->iterations = it;
    out->from_heading = r == NULL;
    free(buf);
    if (!isfinite(out->K) || !isfinite(out->T))
        return shl_fail(e, SHL_EINVAL, ycol, "the fit diverged: the log does not look like "
                        "a first-order response to delta_r");
    return SHL_OK;
}

shl_code idn_yaw_simulate(const idn_yaw_fit *f, const double *t, const double *delta_r,
                          size_t n, double *yhat, shl_err *e)
{
    if (!f || !(f->T > 0) || !isfinite(f->K))
        return shl_fail(e, SHL_EINVAL, "fit", "needs a fit with T > 0 and a finite K");
    if (!yhat)
        return shl_fail(e, SHL_EINVAL, "yhat", "no output buffer given");
    shl_code c = check_size(n, 1, "t", e);
    if (c || (c = check_time(t, n, e)) || (c = check_finite(delta_r, n, "delta_r", e)))
        return c;
    double p[YAW_NP] = {f->K, log(f->T), f->tau, f->bias, f->y0};
    yaw_sim(t, delta_r, n, p, yhat);
    return SHL_OK;
}

/* ---- relay feedback ----------------------------------------------------------------- */

shl_code idn_fit_relay(const double *t, const double *delta_s, const double *y, size_t n,
                       idn_relay_output output, double settle_s,
                       const idn_pitch_model *model, idn_relay_fit *out, shl_err *e)
{
    if (!out)
        return shl_fail(e, SHL_EINVAL, "out", "no output struct given");
    if (!model)
        return shl_fail(e, SHL_EINVAL, "model", "the known pitch-model terms are needed");
    if (!(model->J > 0) || !isfinite(model->J))
        return shl_fail(e, SHL_EINVAL, "model.J", "I_yy - M_qdot must be > 0, got %g", model->J);
    if (!(model->b > 0) || !isfinite(model->b))
        return shl_fail(e, SHL_EINVAL, "model.b", "stern-plane moment per rad must be > 0, got %g",
                        model->b);
    if (!isfinite(model->k))
        return shl_fail(e, SHL_EINVAL, "model.k", "restoring stiffness must be finite");
    if (output == IDN_RELAY_DEPTH && !(model->u > 0))
        return shl_fail(e, SHL_EINVAL, "model.u",
                        "a depth relay needs the trial speed > 0 m/s, got %g", model->u);
    if (output != IDN_RELAY_PITCH && output != IDN_RELAY_DEPTH)
        return shl_fail(e, SHL_EINVAL, "output", "must be pitch or depth");
    if (!(settle_s >= 0) || !isfinite(settle_s))
        return shl_fail(e, SHL_EINVAL, "settle_s", "must be >= 0 s, got %g", settle_s);
    const char *ycol = output == IDN_RELAY_DEPTH ? "z" : "theta";
    shl_code c = check_size(n, IDN_RELAY_MIN_SAMPLES, "t", e);
    if (c || (c = check_time(t, n, e)) || (c = check_finite(delta_s, n, "delta_s", e)) ||
        (c = check_finite(y, n, ycol, e)))
        return c;
    double lo, hi;
    if ((c = check_excited(delta_s, n, "delta_s", 1e-6, &lo, &hi, e)))
        return c;

    /* the relay's two levels: the means of the samples in the outer quarters of the
     * range, so a drive's ramps between them barely move the estimate */
    double mid = 0.5 * (lo + hi), s_hi = 0, s_lo = 0, q_hi = mid + 0.25 * (hi - lo),
           q_lo = mid - 0.25 * (hi - lo);
    size_t n_hi = 0, n_lo = 0;
    for (size_t k = 0; k < n; k++) {
        if (delta_s[k] > q_hi)
            s_hi += delta_s[k], n_hi++;
        else if (delta_s[k] < q_lo)
            s_lo += delta_s[k], n_lo++;
    }
    double lev_hi = s_hi / (double)n_hi, lev_lo = s_lo / (double)n_lo;
    double level_mid = 0.5 * (lev_hi + lev_lo);

    /* one pass: switching times (mid-level crossings, interpolated), cycles between
     * upward switches, the output's extremes within each */
    int n_sw = 0, n_up = 0, n_cyc = 0;
    double t_up = 0, ymax = -INFINITY, ymin = INFINITY, t_first = NAN;
    double sp = 0, spp = 0, sa = 0, saa = 0;
    double t_min = t[0] + settle_s;
    for (size_t k = 1; k < n; k++) {
        int above0 = delta_s[k - 1] > level_mid, above1 = delta_s[k] > level_mid;
        if (above0 != above1) {
            n_sw++;
            double w = (level_mid - delta_s[k - 1]) / (delta_s[k] - delta_s[k - 1]);
            double ts = t[k - 1] + w * (t[k] - t[k - 1]);
            if (above1) {
                /* the first two cycles are the relay's transient whatever settle_s says */
                if (n_up >= 3 && t_up >= t_min) {
                    double per = ts - t_up, amp = 0.5 * (ymax - ymin);
                    if (n_cyc == 0)
                        t_first = t_up;
                    n_cyc++;
                    sp += per, spp += per * per;
                    sa += amp, saa += amp * amp;
                }
                n_up++;
                t_up = ts;
                ymax = -INFINITY;
                ymin = INFINITY;
            }
        }
        if (y[k] > ymax)
            ymax = y[k];
        if (y[k] < ymin)
            ymin = y[k];
    }
    if (n_cyc < 3)
        return shl_fail(e, SHL_EINVAL, "delta_s",
                        "only %d full limit cycles after the transient (%d switchings); at "
                        "least 3 are needed: fly the relay longer", n_cyc, n_sw);

    memset(out, 0, sizeof *out);
    out->d = 0.5 * (lev_hi - lev_lo);
    out->input_bias = level_mid;
    out->period_s = sp / n_cyc;
    out->a = sa / n_cyc;
    out->period_spread =
        sqrt(fmax(0, spp / n_cyc - out->period_s * out->period_s)) / out->period_s;
    out->amp_spread = sqrt(fmax(0, saa / n_cyc - out->a * out->a)) / out->a;
    out->omega_u = 2 * M_PI / out->period_s;
    out->n_cycles = n_cyc;
    out->n_switches = n_sw;
    out->t_first_s = t_first;
    if (!(out->a > 0))
        return shl_fail(e, SHL_EINVAL, ycol, "the output does not oscillate");
    /* second pass: the fundamental of input and output over whole cycles (trapezoidal
     * Fourier sums at ω_u), the harmonic balance eq. 47 approximates */
    {
        double w0 = out->omega_u, t_end = t_first + sp;
        double uc = 0, us = 0, yc = 0, ys = 0;
        for (size_t k = 1; k < n; k++) {
            if (t[k] <= t_first || t[k - 1] >= t_end)
                continue;
            double h = t[k] - t[k - 1];
            double c0 = cos(w0 * t[k - 1]), s0 = sin(w0 * t[k - 1]);
            double c1 = cos(w0 * t[k]), s1 = sin(w0 * t[k]);
            uc += 0.5 * h * (delta_s[k - 1] * c0 + delta_s[k] * c1);
            us += 0.5 * h * (delta_s[k - 1] * s0 + delta_s[k] * s1);
            yc += 0.5 * h * (y[k - 1] * c0 + y[k] * c1);
            ys += 0.5 * h * (y[k - 1] * s0 + y[k] * s1);
        }
        double yy = hypot(yc, ys);
        out->N_h = yy > 0 ? hypot(uc, us) / yy : NAN;
    }
    /* eq. 47: the first harmonic of the relay's square wave has amplitude 4d/π, so the
     * describing function is N(a) = 4d/(πa), and the limit cycle sits where
     * G(jω_u) N(a) = −1. */
    out->N_a = 4 * out->d / (M_PI * out->a);
    out->Ku = out->N_a;
    out->omega_model = model->k > 0 ? sqrt(model->k / model->J) : NAN;
    /* eq. 48 (its symbols are lost in the seed's OCR, so derived here from eqs. 34–35):
     * θ/δs = b/(J s² + D s + k) and z/θ = −u/s give
     *     |G(jω)| = b g / √((k − Jω²)² + D²ω²),  g = 1 (pitch) or u/ω (depth),
     * and the magnitude condition |G(jω_u)| = 1/N(a) solves for the damping:
     *     D = √((N(a) b g)² − (k − Jω_u²)²) / ω_u.
     * For depth the phase condition puts ω_u at √(k/J) and this reduces to the seed's
     * D = 4 d u b / (π a ω_u²); the magnitude form is kept since the drive's lag and
     * the coupling with heave move ω_u off that value in a real trial. */
    double w = out->omega_u;
    double gfac = output == IDN_RELAY_DEPTH ? model->u / w : 1;
    double G0 = out->N_a * model->b * gfac, detune = model->k - model->J * w * w;
    double rad = G0 * G0 - detune * detune;
    double G0h = out->N_h * model->b * gfac, radh = G0h * G0h - detune * detune;
    out->D_h = radh > 0 ? sqrt(radh) / w : NAN;
    out->M_q_h = -out->D_h;
    if (!(rad > 0))
        return shl_fail(e, SHL_EINVAL, "model",
                        "limit cycle (a = %g, omega_u = %g rad/s) inconsistent with J, k, b: "
                        "the stiffness alone exceeds the loop gain; check the model terms",
                        out->a, w);
    out->D = sqrt(rad) / w;
    out->M_q = -out->D;
    return SHL_OK;
}

/* ---- tow test ------------------------------------------------------------------------ */

shl_code idn_fit_surge(const double *u, const double *F, size_t n, idn_surge_fit *out,
                       shl_err *e)
{
    if (!out)
        return shl_fail(e, SHL_EINVAL, "out", "no output struct given");
    shl_code c = check_size(n, IDN_SURGE_MIN_SAMPLES, "u", e);
    if (c || (c = check_finite(u, n, "u", e)) || (c = check_finite(F, n, "F", e)))
        return c;
    double *us = malloc(n * sizeof *us);
    if (!us)
        return shl_fail(e, SHL_ENOMEM, "u", "no memory for %zu speeds", n);
    memcpy(us, u, n * sizeof *us);
    qsort(us, n, sizeof *us, shl_cmp_double);
    double umax = fmax(fabs(us[0]), fabs(us[n - 1]));
    double tol = fmax(0.01 * umax, 1e-6);
    int n_speeds = 1;
    double last = us[0];
    for (size_t k = 1; k < n; k++)
        if (us[k] - last > tol) {
            n_speeds++;
            last = us[k];
        }
    free(us);
    if (n_speeds < 3)
        return shl_fail(e, SHL_EINVAL, "u",
                        "only %d distinct tow speed%s; at least 3 are needed for the "
                        "quadratic of eq. 49", n_speeds, n_speeds == 1 ? "" : "s");
    /* eq. 49: the tow force balances the resistance −X_u u − X_|u|u |u| u, plus a
     * constant for the dynamometer's offset; u|u| keeps the drag odd for reversed
     * tows */
    double A[9] = {0}, g[3] = {0}, th[3];
    double mF = 0;
    for (size_t k = 0; k < n; k++) {
        double phi[3] = {1, u[k], u[k] * fabs(u[k])};
        for (int r = 0; r < 3; r++) {
            g[r] += phi[r] * F[k];
            for (int cc = 0; cc < 3; cc++)
                A[r * 3 + cc] += phi[r] * phi[cc];
        }
        mF += F[k];
    }
    mF /= (double)n;
    if (solve_small(A, g, 3, th) != 0)
        return shl_fail(e, SHL_EINVAL, "u", "the speeds do not determine the quadratic");
    double ss_res = 0, ss_tot = 0;
    for (size_t k = 0; k < n; k++) {
        double f = th[0] + th[1] * u[k] + th[2] * u[k] * fabs(u[k]);
        ss_res += (F[k] - f) * (F[k] - f);
        ss_tot += (F[k] - mF) * (F[k] - mF);
    }
    memset(out, 0, sizeof *out);
    out->c0 = th[0];
    out->c1 = th[1];
    out->c2 = th[2];
    out->X_u = -th[1];
    out->X_uu = -th[2];
    out->r2 = ss_tot > 0 ? 1 - ss_res / ss_tot : 0;
    out->rms = sqrt(ss_res / (double)n);
    out->n_speeds = n_speeds;
    out->n_used = n;
    return SHL_OK;
}

/* ---- geometry ------------------------------------------------------------------------ */

shl_code idn_geometry_from_hull(double length_m, double diameter_m, double mass_kg,
                                double rho_kgm3, idn_geometry *out, shl_err *e)
{
    if (!out)
        return shl_fail(e, SHL_EINVAL, "out", "no output struct given");
    if (!(length_m > 0) || !isfinite(length_m))
        return shl_fail(e, SHL_EINVAL, "length_m", "must be > 0 m, got %g", length_m);
    if (!(diameter_m > 0) || !isfinite(diameter_m) || diameter_m >= length_m)
        return shl_fail(e, SHL_EINVAL, "diameter_m",
                        "must be > 0 and below the length (a slender hull), got %g m",
                        diameter_m);
    if (!(mass_kg > 0) || !isfinite(mass_kg))
        return shl_fail(e, SHL_EINVAL, "mass_kg", "must be > 0 kg, got %g", mass_kg);
    if (!(rho_kgm3 > 0) || !isfinite(rho_kgm3))
        return shl_fail(e, SHL_EINVAL, "rho_kgm3", "must be > 0 kg/m3, got %g", rho_kgm3);
    memset(out, 0, sizeof *out);
    /* §3.1.2: the ellipsoid with the cylinder's volume and transverse inertia per unit
     * mass (the vehicle model's own matching, so both give the same M_A) */
    veh_equivalent_ellipsoid(length_m, diameter_m, &out->a, &out->b);
    veh_lamb_factors(out->a, out->b, &out->k1, &out->k2, &out->kprime);
    out->ecc = sqrt(1 - (out->b / out->a) * (out->b / out->a));
    out->m_e = rho_kgm3 * 4.0 / 3.0 * M_PI * out->a * out->b * out->b;
    out->I_e = out->m_e * (out->a * out->a + out->b * out->b) / 5;
    /* eqs. 12–15 (Fossen's prolate-spheroid added mass) */
    out->X_udot = -out->k1 * out->m_e;
    out->Y_vdot = out->Z_wdot = -out->k2 * out->m_e;
    out->K_pdot = 0; /* a body of revolution carries no fluid round its axis */
    out->M_qdot = out->N_rdot = -out->kprime * out->I_e;
    /* rigid body: the seed's uniformly filled cylinder */
    double r = diameter_m / 2;
    out->Ixx = mass_kg * r * r / 2;
    out->Iyy = out->Izz = mass_kg * (3 * r * r + length_m * length_m) / 12;
    out->displaced_kg = rho_kgm3 * M_PI * r * r * length_m;
    return SHL_OK;
}

/* ---- validation replay --------------------------------------------------------------- */

/* The open-loop replay itself (inputs checked by the caller): the model's track at the
 * log times into xhat, yhat and its yaw rate into rhat (each may be NULL), the track's
 * errors against the logged one into out. */
static shl_code fly(const veh_model *model, const idn_trial *tr, double current_n, double current_e, double dt_s,
                    double *xhat, double *yhat, double *rhat, idn_validation *out, shl_err *e)
{
    size_t n = tr->n;
    const double *t = tr->t;
    shl_code c;
    env_def ed = env_def_default();
    ed.rho_kgm3 = model->def.rho_kgm3 > 0 ? model->def.rho_kgm3 : 1025;
    double cs = hypot(current_n, current_e);
    if (cs > 0) {
        ed.n_layers = 1;
        ed.layers[0].depth_m = 0;
        ed.layers[0].speed_mps = cs;
        ed.layers[0].toward_rad = atan2(current_e, current_n);
    }
    env en;
    if ((c = env_init(&en, &ed, dt_s, e)))
        return c;

    /* the log's speed is through the water; the state's ν is over ground */
    veh_state s = veh_state_at_rest(tr->z0, tr->psi0);
    double cp = cos(tr->psi0), sp = sin(tr->psi0);
    s.eta[0] = tr->x0;
    s.eta[1] = tr->y0;
    veh_state_set_attitude(&s, tr->phi0, tr->theta0, tr->psi0);
    /* the current's body components from the heading alone: heel and trim are small */
    s.nu[0] = tr->u0 + current_n * cp + current_e * sp;
    s.nu[1] = tr->v0 - current_n * sp + current_e * cp;
    s.nu[2] = tr->w0;
    s.nu[3] = tr->p0;
    s.nu[4] = tr->q0;
    s.nu[5] = tr->r0;
    s.omega_radps = tr->rpm[0] * 2 * M_PI / 60;
    s.delta[VEH_RUDDER] = tr->delta_r[0];
    s.delta[VEH_STERN] = tr->delta_s[0];
    s.t_s = t[0];

    veh_cmd cmd;
    memset(&cmd, 0, sizeof cmd);
    cmd.mode = VEH_CMD_RPM;
    double se = 0, se2 = 0, emax = 0, elast = 0;
    if (xhat)
        xhat[0] = tr->x0;
    if (yhat)
        yhat[0] = tr->y0;
    if (rhat)
        rhat[0] = tr->r0;
    {
        double e0 = hypot(tr->x0 - tr->x[0], tr->y0 - tr->y[0]);
        se = e0, se2 = e0 * e0, emax = e0, elast = e0;
    }
    size_t j = 1, cur = 0;
    long steps = 0;
    double tc = t[0];
    while (j < n) {
        size_t c1 = cur, c2 = cur;
        /* at mid-step: the step holds them, and its middle is their mean over it */
        double tm = tc + 0.5 * dt_s;
        cmd.rpm = delayed(t, tr->rpm, n, tm, &cur);
        cmd.delta_rad[VEH_RUDDER] = delayed(t, tr->delta_r, n, tm, &c1);
        cmd.delta_rad[VEH_STERN] = delayed(t, tr->delta_s, n, tm, &c2);
        /* the log holds what the shaft and the fins did, not what they were told: they
         * are imposed at each step, or the drives' and motor's lag would act twice */
        s.omega_radps = cmd.rpm * 2 * M_PI / 60;
        s.delta[VEH_RUDDER] = cmd.delta_rad[VEH_RUDDER];
        s.delta[VEH_STERN] = cmd.delta_rad[VEH_STERN];
        veh_state prev = s;
        veh_step(model, &en, &cmd, dt_s, &s);
        env_step(&en);
        steps++;
        double tn = t[0] + (double)steps * dt_s; /* no drift from summing dt */
        while (j < n && t[j] <= tn) {
            double w = (t[j] - tc) / dt_s;
            double xs = prev.eta[0] + w * (s.eta[0] - prev.eta[0]);
            double ys = prev.eta[1] + w * (s.eta[1] - prev.eta[1]);
            if (xhat)
                xhat[j] = xs;
            if (yhat)
                yhat[j] = ys;
            if (rhat)
                rhat[j] = prev.nu[5] + w * (s.nu[5] - prev.nu[5]);
            double err = hypot(xs - tr->x[j], ys - tr->y[j]);
            se += err;
            se2 += err * err;
            if (err > emax)
                emax = err;
            elast = err;
            j++;
        }
        tc = tn;
        if (!isfinite(s.eta[0]) || !isfinite(s.eta[1]))
            return shl_fail(e, SHL_EINVAL, "model", "the model diverged at t = %g s", tc);
    }
    memset(out, 0, sizeof *out);
    out->n_used = n;
    out->n_steps = steps;
    out->mean_err_m = se / (double)n;
    out->std_err_m = sqrt(fmax(0, se2 / (double)n - out->mean_err_m * out->mean_err_m));
    out->max_err_m = emax;
    out->final_err_m = elast;
    return SHL_OK;
}

shl_code idn_validate(const veh_model *model, const idn_trial *tr, double current_n,
                      double current_e, double dt_s, double *xhat, double *yhat,
                      idn_validation *out, shl_err *e)
{
    if (!model)
        return shl_fail(e, SHL_EINVAL, "model", "no vehicle model given");
    if (!tr || !out)
        return shl_fail(e, SHL_EINVAL, tr ? "out" : "trial", "missing argument");
    if (dt_s == 0)
        dt_s = 0.02;
    if (!(dt_s > 0) || dt_s > 1)
        return shl_fail(e, SHL_EINVAL, "dt_s", "internal step must be in (0, 1] s, got %g", dt_s);
    if (!isfinite(current_n) || !isfinite(current_e))
        return shl_fail(e, SHL_EINVAL, isfinite(current_n) ? "current_e" : "current_n",
                        "current must be finite");
    size_t n = tr->n;
    const double *t = tr->t;
    shl_code c = check_size(n, IDN_VALID_MIN_SAMPLES, "t", e);
    if (c || (c = check_time(t, n, e)) || (c = check_finite(tr->rpm, n, "rpm", e)) ||
        (c = check_finite(tr->delta_r, n, "delta_r", e)) ||
        (c = check_finite(tr->delta_s, n, "delta_s", e)) ||
        (c = check_finite(tr->x, n, "x", e)) || (c = check_finite(tr->y, n, "y", e)))
        return c;
    const double init[5] = {tr->x0, tr->y0, tr->z0, tr->psi0, tr->u0};
    static const char *const init_name[5] = {"x0", "y0", "z0", "psi0", "u0"};
    for (int i = 0; i < 5; i++)
        if (!isfinite(init[i]))
            return shl_fail(e, SHL_EINVAL, init_name[i], "initial state must be finite");

    return fly(model, tr, current_n, current_e, dt_s, xhat, yhat, NULL, out, e);
}

/* ---- grey-box ------------------------------------------------------------------------ */

typedef struct gb_ctx {
    const veh_model *base;
    const idn_trial *tr;
    double cn, ce;
    int n, idx[IDN_GB_MAX];
    const double *r_log;
    veh_def *def;
    veh_model *m;
    double *rhat;
    int evals;
} gb_ctx;

/* The replay's yaw-rate rms with the coefficients scaled by e^p; a candidate the model
 * refuses or that diverges costs more than any that flies. */
static double gb_cost(gb_ctx *c, const double *p)
{
    c->evals++;
    for (int k = 0; k < c->n; k++) {
        double lim = log(10.0), q = p[k] < -lim ? -lim : p[k] > lim ? lim : p[k];
        c->def->coefs[c->idx[k]].value = c->base->def.coefs[c->idx[k]].value * exp(q);
    }
    shl_err e;
    idn_validation v;
    if (veh_model_init(c->m, c->def, &e) != SHL_OK ||
        fly(c->m, c->tr, c->cn, c->ce, 0.02, NULL, NULL, c->rhat, &v, &e) != SHL_OK)
        return 1e9;
    double se = 0;
    for (size_t i = 0; i < c->tr->n; i++) {
        double d = c->rhat[i] - c->r_log[i];
        se += d * d;
    }
    return isfinite(se) ? sqrt(se / (double)c->tr->n) : 1e9;
}

shl_code idn_fit_greybox(const veh_model *base, const idn_trial *tr, double current_n, double current_e,
                         const char *const *names, int n_names, const double *r_log, veh_model *scratch,
                         idn_greybox_fit *out, shl_err *e)
{
    if (!base || !tr || !r_log || !scratch || !out || !names)
        return shl_fail(e, SHL_EINVAL, "trial", "missing argument");
    if (n_names < 1 || n_names > IDN_GB_MAX)
        return shl_fail(e, SHL_EINVAL, "names", "fit 1 to %d coefficients, got %d", IDN_GB_MAX, n_names);
    shl_code c;
    idn_validation probe;
    /* the checks and one replay of the file as it is (also the starting cost) */
    if ((c = check_finite(r_log, tr->n, "r", e)) ||
        (c = idn_validate(base, tr, current_n, current_e, 0, NULL, NULL, &probe, e)))
        return c;
    gb_ctx g = {.base = base, .tr = tr, .cn = current_n, .ce = current_e, .n = n_names, .r_log = r_log, .m = scratch};
    memset(out, 0, sizeof *out);
    for (int k = 0; k < n_names; k++) {
        if ((g.idx[k] = veh_coef_index(&base->def, names[k])) < 0)
            return shl_fail(e, SHL_EINVAL, "names", "the vehicle file has no coefficient %.23s (a fin-based file "
                            "models it with its fins)", names[k]);
        if (base->def.coefs[g.idx[k]].value == 0)
            return shl_fail(e, SHL_EINVAL, "names", "%.23s is 0 in the file: there is no scale to fit", names[k]);
        size_t len = strlen(names[k]) < sizeof out->name[k] - 1 ? strlen(names[k]) : sizeof out->name[k] - 1;
        memcpy(out->name[k], names[k], len);
        out->name[k][len] = '\0';
        out->start[k] = base->def.coefs[g.idx[k]].value;
    }
    g.def = malloc(sizeof *g.def);
    g.rhat = malloc(tr->n * sizeof *g.rhat);
    if (!g.def || !g.rhat) {
        free(g.def);
        free(g.rhat);
        return shl_fail(e, SHL_ENOMEM, "trial", "out of memory");
    }
    *g.def = base->def;
    /* Nelder–Mead on log-scales: the simplex starts at the file's values, 0.3 apart */
    int d = n_names;
    double x[IDN_GB_MAX + 1][IDN_GB_MAX], f[IDN_GB_MAX + 1], at[IDN_GB_MAX] = {0};
    /* three passes, each a fresh simplex about the best so far, smaller each time: a
     * collapsed simplex is Nelder–Mead's usual way of stopping short */
    for (int pass = 0; pass < 3; pass++) {
    for (int i = 0; i <= d; i++) {
        for (int k = 0; k < d; k++)
            x[i][k] = at[k] + ((i == k + 1) ? 0.3 / (1 + 2 * pass) : 0);
        f[i] = gb_cost(&g, x[i]);
    }
    if (pass == 0)
        out->rms_start = f[0];
    for (int it = 0; it < 200 && g.evals < 600; it++) {
        int lo = 0, hi = 0;
        for (int i = 1; i <= d; i++) {
            if (f[i] < f[lo])
                lo = i;
            if (f[i] > f[hi])
                hi = i;
        }
        int nh = lo;
        for (int i = 0; i <= d; i++)
            if (i != hi && f[i] > f[nh])
                nh = i;
        if (f[hi] - f[lo] <= 1e-6 * (f[lo] + 1e-12))
            break;
        double cen[IDN_GB_MAX] = {0}, xr[IDN_GB_MAX], xe[IDN_GB_MAX];
        for (int i = 0; i <= d; i++)
            if (i != hi)
                for (int k = 0; k < d; k++)
                    cen[k] += x[i][k] / d;
        for (int k = 0; k < d; k++)
            xr[k] = cen[k] + (cen[k] - x[hi][k]);
        double fr = gb_cost(&g, xr);
        if (fr < f[lo]) {
            for (int k = 0; k < d; k++)
                xe[k] = cen[k] + 2 * (cen[k] - x[hi][k]);
            double fe = gb_cost(&g, xe);
            memcpy(x[hi], fe < fr ? xe : xr, sizeof x[hi]);
            f[hi] = fe < fr ? fe : fr;
        } else if (fr < f[nh]) {
            memcpy(x[hi], xr, sizeof x[hi]);
            f[hi] = fr;
        } else {
            for (int k = 0; k < d; k++)
                xe[k] = cen[k] + 0.5 * (x[hi][k] - cen[k]);
            double fc = gb_cost(&g, xe);
            if (fc < f[hi]) {
                memcpy(x[hi], xe, sizeof x[hi]);
                f[hi] = fc;
            } else {
                for (int i = 0; i <= d; i++)
                    if (i != lo) {
                        for (int k = 0; k < d; k++)
                            x[i][k] = x[lo][k] + 0.5 * (x[i][k] - x[lo][k]);
                        f[i] = gb_cost(&g, x[i]);
                    }
            }
        }
    }
    int top = 0;
    for (int i = 1; i <= d; i++)
        if (f[i] < f[top])
            top = i;
    memcpy(at, x[top], sizeof at);
    }
    int best = 0;
    for (int i = 1; i <= d; i++)
        if (f[i] < f[best])
            best = i;
    for (int k = 0; k < d; k++)
        out->value[k] = out->start[k] * exp(fmax(-log(10.0), fmin(log(10.0), x[best][k])));
    out->n = d;
    out->rms = f[best];
    double mean = 0, var = 0;
    for (size_t i = 0; i < tr->n; i++)
        mean += r_log[i] / (double)tr->n;
    for (size_t i = 0; i < tr->n; i++)
        var += (r_log[i] - mean) * (r_log[i] - mean);
    out->fit_percent = var > 0 ? 100 * (1 - out->rms * sqrt((double)tr->n) / sqrt(var)) : 0;
    out->evaluations = g.evals;
    free(g.def);
    free(g.rhat);
    return SHL_OK;
}
