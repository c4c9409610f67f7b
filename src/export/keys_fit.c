/*
 * keys_fit.c - Hermite keys fitted to the samples between them (keys.c):
 * least-squares slopes (one tridiagonal system a component), or values
 * and slopes (a banded system), and the local refits of pruning.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/keys.h"

#include "reflecta/error.h"

#include "keys_core.h"

/* A slope rounded to KEYS_SLOPE_DIGITS significant digits and to
 * KEYS_SLOPE_DECIMALS decimals (a slope of 0.0005 a second moves a curve
 * by less than 0.0001 over a span of a second): shorter in a text file,
 * and every check below is made with the rounded value. */
float rf__keys_round(double v)
{
    if (!(fabs(v) > 1e-30) || !isfinite(v))
        return 0.0f;
    double digits = KEYS_SLOPE_DIGITS - 1 - floor(log10(fabs(v)));
    double scale = pow(10.0, digits < KEYS_SLOPE_DECIMALS ? digits : KEYS_SLOPE_DECIMALS);
    return (float)(round(v * scale) / scale);
}

/* Hermite weights of the slopes at frame k of span a..b: out[0] for a's,
 * out[1] for b's; *base gets the value from the keys' values alone. */
static void keys_basis(const keys_ctx *x, const keys_curve *c, size_t a, size_t b, size_t k, int i,
                       double *base, double w[2])
{
    const double *t = x->in->t;
    double dt = t[b] - t[a], u = (t[k] - t[a]) / dt, u2 = u * u, u3 = u2 * u;
    *base = (2 * u3 - 3 * u2 + 1) * c->kv[a * (size_t)c->comps + (size_t)i] +
            (-2 * u3 + 3 * u2) * c->kv[b * (size_t)c->comps + (size_t)i];
    w[0] = (u3 - 2 * u2 + u) * dt;
    w[1] = (u3 - u2) * dt;
}

/* The regularization: a slope stays near the samples' where the frames
 * say little (spans without frames inside). */
static double keys_lambda(const keys_ctx *x)
{
    double span = x->in->t[x->n - 1] - x->in->t[0];
    double dt = x->n > 1 ? span / (double)(x->n - 1) : 1.0;
    return 1e-4 * dt * dt;
}

/* Least-squares slopes at every key of c (one tridiagonal system a
 * component, the Thomas algorithm), each component at once. */
static int keys_fit(const keys_ctx *x, keys_curve *c)
{
    size_t n = x->n, m = 0;
    if (x->in->interp != RF_KEYS_HERMITE)
        return 0;
    for (size_t k = 0; k < n; k++)
        m += c->key[k] != 0;
    double *d = malloc(m * 4 * sizeof *d);
    uint32_t *kf = malloc(m * sizeof *kf);
    if (!d || !kf) {
        free(d);
        free(kf);
        return RF_ENOMEM;
    }
    double *lo = d, *di = d + m, *up = d + 2 * m, *r = d + 3 * m, lam = keys_lambda(x);
    for (size_t k = 0, j = 0; k < n; k++)
        if (c->key[k])
            kf[j++] = (uint32_t)k;
    for (int i = 0; i < c->comps; i++) {
        for (size_t j = 0; j < m; j++) {
            lo[j] = up[j] = 0;
            di[j] = lam;
            r[j] = lam * c->dense[kf[j] * (size_t)c->comps + (size_t)i];
        }
        for (size_t j = 0; j + 1 < m; j++)
            for (size_t k = kf[j] + 1; k < kf[j + 1]; k++) {
                double base, w[2];
                keys_basis(x, c, kf[j], kf[j + 1], k, i, &base, w);
                double res = c->v[k * (size_t)c->comps + (size_t)i] - base;
                di[j] += w[0] * w[0];
                di[j + 1] += w[1] * w[1];
                up[j] += w[0] * w[1];
                lo[j + 1] += w[0] * w[1];
                r[j] += w[0] * res;
                r[j + 1] += w[1] * res;
            }
        for (size_t j = 1; j < m; j++) {
            double f = lo[j] / di[j - 1];
            di[j] -= f * up[j - 1];
            r[j] -= f * r[j - 1];
        }
        for (size_t j = m; j-- > 0;) {
            double v = (r[j] - (j + 1 < m ? up[j] * r[j + 1] : 0)) / di[j];
            r[j] = v;
            c->slope[kf[j] * (size_t)c->comps + (size_t)i] = rf__keys_round(v);
        }
    }
    free(d);
    free(kf);
    return 0;
}

/* Component i of keys_refit2, on the slopes sl (frames * comps). */
static void keys_refit2_comp(const keys_ctx *x, keys_curve *c, float *sl, int i, size_t pa,
                             size_t a, size_t b, size_t nb)
{
    double lam = keys_lambda(x);
    size_t comps = (size_t)c->comps;
    double A = lam, B = 0, C = lam, ra = lam * c->dense[a * comps + (size_t)i],
           rb = lam * c->dense[b * comps + (size_t)i];
    for (size_t k = pa + 1; k < nb; k++) {
        if (k == a || k == b)
            continue;
        size_t s0 = k < a ? pa : k < b ? a : b, s1 = k < a ? a : k < b ? b : nb;
        double base, w[2];
        keys_basis(x, c, s0, s1, k, i, &base, w);
        double res = c->v[k * comps + (size_t)i] - base;
        if (k < a) {
            res -= w[0] * sl[pa * comps + (size_t)i];
            A += w[1] * w[1];
            ra += w[1] * res;
        } else if (k < b) {
            A += w[0] * w[0];
            B += w[0] * w[1];
            C += w[1] * w[1];
            ra += w[0] * res;
            rb += w[1] * res;
        } else {
            res -= w[1] * sl[nb * comps + (size_t)i];
            C += w[0] * w[0];
            rb += w[0] * res;
        }
    }
    double det = A * C - B * B;
    if (!(fabs(det) > 0))
        return;
    sl[a * comps + (size_t)i] = rf__keys_round((C * ra - B * rb) / det);
    sl[b * comps + (size_t)i] = rf__keys_round((A * rb - B * ra) / det);
}

/* After key k of c is dropped: refits the slopes of its neighbours a and
 * b over the spans around them (pa..a..b..nb), the others held. */
void rf__keys_refit2(const keys_ctx *x, keys_curve *c, size_t pa, size_t a, size_t b, size_t nb)
{
    if (x->in->interp != RF_KEYS_HERMITE)
        return;
    for (int i = 0; i < c->comps; i++)
        keys_refit2_comp(x, c, c->slope, i, pa, a, b, nb);
}

void rf__keys_refit2c(const keys_ctx *x, keys_curve *c, int i, size_t pa, size_t a, size_t b,
                      size_t nb)
{
    keys_refit2_comp(x, c, c->cslope, i, pa, a, b, nb);
}

/* Unit quaternions at key k of a rotation curve's fitted values. */
static void keys_unit(keys_curve *c, size_t k)
{
    if (c->kind != KC_ROT)
        return;
    float *q = c->kv + k * 4;
    double len =
        sqrt((double)q[0] * q[0] + (double)q[1] * q[1] + (double)q[2] * q[2] + (double)q[3] * q[3]);
    for (int i = 0; len > 0 && i < 4; i++)
        q[i] = (float)(q[i] / len);
}

/* The Hermite coefficients of frame k on the unknowns (v_a, m_a, v_b,
 * m_b) of the keys around it: frame k in span a..b (a == b: a key). */
static void keys_coef(const keys_ctx *x, size_t a, size_t b, size_t k, double w[4])
{
    if (a == b || k == a) {
        w[0] = 1, w[1] = w[2] = w[3] = 0;
        return;
    }
    const double *t = x->in->t;
    double dt = t[b] - t[a], u = (t[k] - t[a]) / dt, u2 = u * u, u3 = u2 * u;
    w[0] = 2 * u3 - 3 * u2 + 1;
    w[1] = (u3 - 2 * u2 + u) * dt;
    w[2] = -2 * u3 + 3 * u2;
    w[3] = (u3 - u2) * dt;
}

/* Least-squares values and slopes at every key of c: per component one
 * banded system (half bandwidth 3) over v0 m0 v1 m1 ..., solved by a band
 * Cholesky; slopes stay near the samples' and values near the samples
 * where the frames say little. */
static int keys_fit_values(const keys_ctx *x, keys_curve *c)
{
    size_t n = x->n, m = 0;
    for (size_t k = 0; k < n; k++)
        m += c->key[k] != 0;
    size_t N = 2 * m;
    double *A = malloc(N * 4 * sizeof *A), *r = malloc(N * sizeof *r);
    uint32_t *kf = malloc(m * sizeof *kf);
    if (!A || !r || !kf) {
        free(A);
        free(r);
        free(kf);
        return RF_ENOMEM;
    }
    double lam = keys_lambda(x), lamv = 1e-6;
    size_t comps = (size_t)c->comps;
    for (size_t k = 0, j = 0; k < n; k++)
        if (c->key[k])
            kf[j++] = (uint32_t)k;
    for (size_t i = 0; i < comps; i++) {
        memset(A, 0, N * 4 * sizeof *A);
        for (size_t j = 0; j < m; j++) {
            A[(2 * j) * 4] = lamv;
            r[2 * j] = lamv * c->v[kf[j] * comps + i];
            A[(2 * j + 1) * 4] = lam;
            r[2 * j + 1] = lam * c->dense[kf[j] * comps + i];
        }
        for (size_t j = 0; j < m; j++) {
            size_t a = kf[j], b = j + 1 < m ? kf[j + 1] : a + 1;
            for (size_t k = a; k < b; k++) {
                double w[4];
                keys_coef(x, a, k == a ? a : b, k, w);
                size_t base = 2 * j;
                double y = c->v[k * comps + i];
                for (int p = 0; p < 4; p++) {
                    if (w[p] == 0 || base + (size_t)p >= N)
                        continue;
                    r[base + (size_t)p] += w[p] * y;
                    for (int q = p; q < 4; q++)
                        if (base + (size_t)q < N)
                            A[(base + (size_t)p) * 4 + (size_t)(q - p)] += w[p] * w[q];
                }
            }
        }
        /* Band Cholesky A = R^T R, R upper with 3 superdiagonals, in place. */
        int ok = 1;
        for (size_t a = 0; a < N && ok; a++) {
            for (size_t d = 0; d < 4 && a + d < N; d++) {
                size_t b = a + d;
                double sum = A[a * 4 + d];
                for (size_t k = b >= 3 ? b - 3 : 0; k < a; k++)
                    sum -= A[k * 4 + (a - k)] * A[k * 4 + (b - k)];
                if (d == 0) {
                    if (!(sum > 0)) {
                        ok = 0;
                        break;
                    }
                    A[a * 4] = sqrt(sum);
                } else {
                    A[a * 4 + d] = sum / A[a * 4];
                }
            }
        }
        if (!ok)
            continue;
        for (size_t a = 0; a < N; a++) {
            double sum = r[a];
            for (size_t k = a >= 3 ? a - 3 : 0; k < a; k++)
                sum -= A[k * 4 + (a - k)] * r[k];
            r[a] = sum / A[a * 4];
        }
        for (size_t a = N; a-- > 0;) {
            double sum = r[a];
            for (size_t d = 1; d < 4 && a + d < N; d++)
                sum -= A[a * 4 + d] * r[a + d];
            r[a] = sum / A[a * 4];
        }
        for (size_t j = 0; j < m; j++) {
            c->kv[kf[j] * comps + i] = (float)r[2 * j];
            c->slope[kf[j] * comps + i] = rf__keys_round(r[2 * j + 1]);
        }
    }
    for (size_t j = 0; j < m; j++)
        keys_unit(c, kf[j]);
    free(A);
    free(r);
    free(kf);
    return 0;
}

/* After a key between a and b is dropped: refits the values and slopes
 * of a and b over the spans pa..a..b..nb (frames a and b included), the
 * keys pa and nb held. */
void rf__keys_refit4(const keys_ctx *x, keys_curve *c, size_t pa, size_t a, size_t b, size_t nb)
{
    size_t comps = (size_t)c->comps;
    double lam = keys_lambda(x), lamv = 1e-6;
    for (size_t i = 0; i < comps; i++) {
        double M[4][5];
        memset(M, 0, sizeof M);
        M[0][0] = lamv, M[0][4] = lamv * c->v[a * comps + i];
        M[1][1] = lam, M[1][4] = lam * c->dense[a * comps + i];
        M[2][2] = lamv, M[2][4] = lamv * c->v[b * comps + i];
        M[3][3] = lam, M[3][4] = lam * c->dense[b * comps + i];
        size_t from = pa < a ? pa + 1 : a, to = nb > b ? nb : b + 1;
        for (size_t k = from; k < to; k++) {
            double w[4], g[4] = {0, 0, 0, 0}, y = c->v[k * comps + i];
            if (k < a) { /* span pa..a: (v_pa, m_pa) held */
                keys_coef(x, pa, a, k, w);
                y -= w[0] * c->kv[pa * comps + i] + w[1] * c->slope[pa * comps + i];
                g[0] = w[2], g[1] = w[3];
            } else if (k < b) {
                keys_coef(x, a, k == a ? a : b, k, w);
                memcpy(g, w, sizeof g);
            } else if (k == b) {
                g[2] = 1;
            } else { /* span b..nb: (v_nb, m_nb) held */
                keys_coef(x, b, nb, k, w);
                y -= w[2] * c->kv[nb * comps + i] + w[3] * c->slope[nb * comps + i];
                g[2] = w[0], g[3] = w[1];
            }
            for (int p = 0; p < 4; p++) {
                M[p][4] += g[p] * y;
                for (int q = 0; q < 4; q++)
                    M[p][q] += g[p] * g[q];
            }
        }
        int ok = 1;
        for (int p = 0; p < 4 && ok; p++) {
            int best = p;
            for (int q = p + 1; q < 4; q++)
                if (fabs(M[q][p]) > fabs(M[best][p]))
                    best = q;
            if (!(fabs(M[best][p]) > 0)) {
                ok = 0;
                break;
            }
            for (int q = 0; q < 5 && best != p; q++) {
                double tmp = M[p][q];
                M[p][q] = M[best][q];
                M[best][q] = tmp;
            }
            for (int q = 0; q < 4; q++) {
                if (q == p)
                    continue;
                double f = M[q][p] / M[p][p];
                for (int e = p; e < 5; e++)
                    M[q][e] -= f * M[p][e];
            }
        }
        if (!ok)
            continue;
        c->kv[a * comps + i] = (float)(M[0][4] / M[0][0]);
        c->slope[a * comps + i] = rf__keys_round(M[1][4] / M[1][1]);
        c->kv[b * comps + i] = (float)(M[2][4] / M[2][2]);
        c->slope[b * comps + i] = rf__keys_round(M[3][4] / M[3][3]);
    }
    keys_unit(c, a);
    keys_unit(c, b);
}

/* LINEAR: after the key between a and b is dropped, the values of a and
 * b fitted (least squares, a little pull to their samples) to the frames
 * of pa..a..b..nb with pa's and nb's held; rotations normalized and
 * rounded as the writer rounds them (rot_quantum). */
void rf__keys_refit_linear(const keys_ctx *x, keys_curve *c, size_t pa, size_t a, size_t b,
                           size_t nb)
{
    const double *t = x->in->t;
    size_t comps = (size_t)c->comps;
    const double lam = 1e-3;
    for (size_t i = 0; i < comps; i++) {
        double AA = lam, AB = 0, BB = lam, ra = lam * c->v[a * comps + i],
               rb = lam * c->v[b * comps + i];
        for (size_t k = pa < a ? pa + 1 : a; k < (nb > b ? nb : b + 1); k++) {
            double y = c->v[k * comps + i], ga = 0, gb = 0;
            if (k < a) {
                double u = (t[k] - t[pa]) / (t[a] - t[pa]);
                y -= (1 - u) * c->kv[pa * comps + i];
                ga = u;
            } else if (k < b) {
                double u = (t[k] - t[a]) / (t[b] - t[a]);
                ga = 1 - u, gb = u;
            } else if (k == b) {
                gb = 1;
            } else {
                double u = (t[k] - t[b]) / (t[nb] - t[b]);
                y -= u * c->kv[nb * comps + i];
                gb = 1 - u;
            }
            AA += ga * ga, AB += ga * gb, BB += gb * gb;
            ra += ga * y, rb += gb * y;
        }
        double det = AA * BB - AB * AB;
        if (!(fabs(det) > 0))
            continue;
        c->kv[a * comps + i] = (float)((ra * BB - rb * AB) / det);
        c->kv[b * comps + i] = (float)((rb * AA - ra * AB) / det);
    }
    keys_unit(c, a);
    keys_unit(c, b);
    double q = x->in->rot_quantum;
    for (size_t i = 0; c->kind == KC_ROT && q > 0 && i < comps; i++) {
        c->kv[a * comps + i] = (float)(round(c->kv[a * comps + i] / q) * q);
        c->kv[b * comps + i] = (float)(round(c->kv[b * comps + i] / q) * q);
    }
}

/* Fits c's keys: values and slopes, or slopes alone. */
int rf__keys_refit(const keys_ctx *x, keys_curve *c)
{
    if (x->in->interp != RF_KEYS_HERMITE)
        return 0;
    return c->fitv ? keys_fit_values(x, c) : keys_fit(x, c);
}
