/*
 * keys_fk.c - the reducer's steps 2 and 3 (keys.c): the rig posed by
 * forward kinematics from the reduced curves against the samples' pose,
 * keys added back where a joint is out of the bound, and keys pruned
 * while every joint stays within it.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/keys.h"

#include "keys_core.h"

static void keys_qmul(const double a[4], const double b[4], double o[4])
{
    double x = a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1];
    double y = a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0];
    double z = a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3];
    double w = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
    o[0] = x, o[1] = y, o[2] = z, o[3] = w;
}

static void keys_qrot(const double q[4], const double v[3], double o[3])
{
    /* v + 2 w (u x v) + 2 u x (u x v), u = q.xyz */
    double tx = 2 * (q[1] * v[2] - q[2] * v[1]), ty = 2 * (q[2] * v[0] - q[0] * v[2]),
           tz = 2 * (q[0] * v[1] - q[1] * v[0]);
    o[0] = v[0] + q[3] * tx + (q[1] * tz - q[2] * ty);
    o[1] = v[1] + q[3] * ty + (q[2] * tx - q[0] * tz);
    o[2] = v[2] + q[3] * tz + (q[0] * ty - q[1] * tx);
}

/* Poses frame k: from the samples (reduced 0) or the reduced curves
 * (variant 0: out, 1: alt of rf__keys_eval); local[b] gets each animated
 * curve's own error there (radians; the position curve's in pos_err). */
void rf__keys_pose(const keys_ctx *x, size_t k, int reduced, int variant, keys_xform *w,
                   double *local, double *pos_err)
{
    const rf_keys_input *in = x->in;
    size_t n = x->n;
    for (size_t b = 0; b < in->bones; b++) {
        double q[4], t[3], out[4], alt[4];
        const keys_curve *c = &x->c[b];
        const float *s = in->rot + (b * n + k) * 4;
        if (reduced && c->key && x->comps) {
            rf__keys_eval_comps(x, c, k, q);
            local[b] = rf__keys_qangle(q, s);
        } else if (reduced && c->key) {
            rf__keys_eval(x, c, c->prev[k], c->next[k], k, out, alt);
            memcpy(q, variant ? alt : out, sizeof q);
            local[b] = c->key[k] && !c->fitv ? 0 : rf__keys_qangle(q, s);
        } else {
            for (int i = 0; i < 4; i++)
                q[i] = s[i];
            double len = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
            for (int i = 0; i < 4; i++)
                q[i] = len > 0 ? q[i] / len : (i == 3);
            local[b] = 0;
        }
        if (b == 0 && in->root_pos) {
            const keys_curve *pc = &x->c[in->bones];
            const float *ps = in->root_pos + k * 3;
            if (reduced && x->comps) {
                rf__keys_eval_comps(x, pc, k, out);
                memcpy(t, out, sizeof t);
            } else if (reduced) {
                rf__keys_eval(x, pc, pc->prev[k], pc->next[k], k, out, alt);
                memcpy(t, out, sizeof t);
            } else {
                t[0] = ps[0], t[1] = ps[1], t[2] = ps[2];
            }
            *pos_err = sqrt((t[0] - ps[0]) * (t[0] - ps[0]) + (t[1] - ps[1]) * (t[1] - ps[1]) +
                            (t[2] - ps[2]) * (t[2] - ps[2]));
        } else {
            t[0] = in->offset[b].x, t[1] = in->offset[b].y, t[2] = in->offset[b].z;
        }
        int p = in->parent[b];
        if (p < 0) {
            memcpy(w[b].q, q, sizeof q);
            memcpy(w[b].p, t, sizeof t);
        } else {
            double r[3];
            keys_qmul(w[p].q, q, w[b].q);
            keys_qrot(w[p].q, t, r);
            for (int i = 0; i < 3; i++)
                w[b].p[i] = w[p].p[i] + r[i];
        }
    }
}

static double keys_wangle(const double a[4], const double b[4])
{
    double na = a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3];
    double nb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3];
    double d = fabs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]);
    d = na > 0 && nb > 0 ? d / sqrt(na * nb) : 1.0;
    return 2.0 * acos(d > 1 ? 1 : d);
}

/* One FK pass over every frame; scores where keys should come back.
 * Returns the frames out of bound; worst errors in *mm, *deg. */
size_t rf__keys_check(keys_ctx *x, const keys_xform *orig, const rf_keys_options *opt,
                      keys_xform *w, double *local, double *mm, double *deg)
{
    const rf_keys_input *in = x->in;
    size_t n = x->n, nb = in->bones, bad = 0;
    double lim_m = opt->mm * 1e-3 * rf__keys_margin(x->in),
           lim_r = opt->deg * RF_PI / 180.0 * rf__keys_margin(x->in);
    for (size_t ci = 0; ci <= nb && ci < x->count; ci++) {
        keys_curve *c = &x->c[ci];
        if (!c->key)
            continue;
        uint32_t last = 0;
        for (size_t k = 0; k < n; k++) {
            if (c->key[k])
                last = (uint32_t)k;
            c->prev[k] = last;
            c->cand[k] = 0;
        }
        last = (uint32_t)(n - 1);
        for (size_t k = n; k-- > 0;) {
            if (c->key[k])
                last = (uint32_t)k;
            c->next[k] = last;
        }
    }
    *mm = *deg = 0;
    int variants = in->interp != RF_KEYS_HERMITE ? 2 : 1;
    for (size_t k = 0; k < n; k++) {
        const keys_xform *o = orig + k * nb;
        for (int v = 0; v < variants; v++) {
            double pos_err = 0;
            int frame_bad = 0;
            rf__keys_pose(x, k, 1, v, w, local, &pos_err);
            for (size_t j = 0; j < nb; j++) {
                double dp = sqrt((w[j].p[0] - o[j].p[0]) * (w[j].p[0] - o[j].p[0]) +
                                 (w[j].p[1] - o[j].p[1]) * (w[j].p[1] - o[j].p[1]) +
                                 (w[j].p[2] - o[j].p[2]) * (w[j].p[2] - o[j].p[2]));
                double dr = keys_wangle(w[j].q, o[j].q);
                if (dp > *mm)
                    *mm = dp;
                if (dr > *deg)
                    *deg = dr;
                if (dp <= lim_m && dr <= lim_r)
                    continue;
                frame_bad = 1;
                /* The curve above j that contributes most, in shares of the bound. */
                int best = -1;
                double bs = 0;
                for (int a = (int)j; a >= 0; a = in->parent[a]) {
                    const keys_curve *c = &x->c[a];
                    if (!c->key || (c->key[k] && !c->fitv) || local[a] <= 0)
                        continue;
                    double dx = o[j].p[0] - o[a].p[0], dy = o[j].p[1] - o[a].p[1],
                           dz = o[j].p[2] - o[a].p[2];
                    double s = local[a] * sqrt(dx * dx + dy * dy + dz * dz) / lim_m;
                    if (local[a] / lim_r > s)
                        s = local[a] / lim_r;
                    if (s > bs) {
                        bs = s;
                        best = a;
                    }
                }
                if (in->root_pos && (!x->c[nb].key[k] || x->c[nb].fitv) && pos_err / lim_m > bs) {
                    bs = pos_err / lim_m;
                    best = (int)nb;
                }
                if (best >= 0 && bs > x->c[best].cand[k])
                    x->c[best].cand[k] = (float)bs;
            }
            bad += frame_bad;
        }
    }
    *mm *= 1e3;
    *deg *= 180.0 / RF_PI;
    return bad;
}

/* Adds the best-scored frame of every span back as a key; the count added. */
size_t rf__keys_add_back(keys_ctx *x)
{
    size_t added = 0, n = x->n;
    for (size_t ci = 0; ci <= x->in->bones && ci < x->count; ci++) {
        keys_curve *c = &x->c[ci];
        if (!c->key)
            continue;
        size_t best = 0;
        float bs = 0;
        for (size_t k = 0; k < n; k++) {
            if (c->key[k]) {
                if (bs > 0) {
                    c->key[best] = 1;
                    added++;
                }
                bs = 0;
                continue;
            }
            if (c->cand[k] > bs) {
                bs = c->cand[k];
                best = k;
            }
        }
    }
    return added;
}

/* 1 when frame k posed from the reduced curves is within the bound. */
int rf__keys_frame_ok(const keys_ctx *x, const keys_xform *orig, size_t k, double lim_m,
                      double lim_r, keys_xform *w, double *local)
{
    size_t nb = x->in->bones;
    const keys_xform *o = orig + k * nb;
    int variants = x->in->interp != RF_KEYS_HERMITE ? 2 : 1;
    for (int v = 0; v < variants; v++) {
        double pos_err;
        rf__keys_pose(x, k, 1, v, w, local, &pos_err);
        for (size_t j = 0; j < nb; j++) {
            double dx = w[j].p[0] - o[j].p[0], dy = w[j].p[1] - o[j].p[1],
                   dz = w[j].p[2] - o[j].p[2];
            if (dx * dx + dy * dy + dz * dz > lim_m * lim_m || keys_wangle(w[j].q, o[j].q) > lim_r)
                return 0;
        }
    }
    return 1;
}

/* Step 3: tries to drop each key that is not fixed, keeping the drop when
 * every frame of the spans it touches is still within share of the bound.
 * Returns the keys dropped. */
size_t rf__keys_prune(keys_ctx *x, const keys_xform *orig, const rf_keys_options *opt, double share,
                      keys_xform *w, double *local)
{
    const rf_keys_input *in = x->in;
    size_t n = x->n, dropped = 0;
    double lim_m = opt->mm * 1e-3 * rf__keys_margin(x->in) * share,
           lim_r = opt->deg * RF_PI / 180.0 * rf__keys_margin(x->in) * share;
    for (size_t ci = 0; ci <= in->bones && ci < x->count; ci++) {
        keys_curve *c = &x->c[ci];
        if (!c->key || c->full)
            continue;
        for (size_t k = 1; k + 1 < n; k++) {
            if (!c->key[k] || rf__keys_fixed(x, c, k))
                continue; /* (a constant curve has no fixed keys but its ends) */
            size_t a = c->prev[k - 1], b = c->next[k + 1], f, comps = (size_t)c->comps;
            size_t pa = a > 0 ? c->prev[a - 1] : a, nb = b + 1 < n ? c->next[b + 1] : b;
            float save[8], savev[8];
            memcpy(save, c->slope + a * comps, comps * sizeof *save);
            memcpy(save + 4, c->slope + b * comps, comps * sizeof *save);
            memcpy(savev, c->kv + a * comps, comps * sizeof *savev);
            memcpy(savev + 4, c->kv + b * comps, comps * sizeof *savev);
            c->key[k] = 0;
            for (f = a + 1; f < b; f++) {
                c->prev[f] = (uint32_t)a;
                c->next[f] = (uint32_t)b;
            }
            if (c->fitv)
                rf__keys_refit4(x, c, pa, a, b, nb);
            else
                rf__keys_refit2(x, c, pa, a, b, nb);
            size_t from = c->fitv ? pa : pa + 1, to = c->fitv ? nb + 1 : nb;
            for (f = from; f < to; f++)
                if ((c->fitv || (f != a && f != b)) &&
                    !rf__keys_frame_ok(x, orig, f, lim_m, lim_r, w, local))
                    break;
            if (f >= to) {
                dropped++;
                continue;
            }
            /* LINEAR: again with a's and b's values fitted to the frames
             * (no longer the samples, so their own frames checked too). */
            if (in->interp == RF_KEYS_LINEAR && c->kind != KC_SCALAR && KEYS_LINEAR_FIT) {
                rf__keys_refit_linear(x, c, pa, a, b, nb);
                for (f = pa; f <= nb; f++)
                    if (!rf__keys_frame_ok(x, orig, f, lim_m, lim_r, w, local))
                        break;
                if (f > nb) {
                    dropped++;
                    continue;
                }
            }
            memcpy(c->slope + a * comps, save, comps * sizeof *save);
            memcpy(c->slope + b * comps, save + 4, comps * sizeof *save);
            memcpy(c->kv + a * comps, savev, comps * sizeof *savev);
            memcpy(c->kv + b * comps, savev + 4, comps * sizeof *savev);
            c->key[k] = 1;
            for (f = a + 1; f < b; f++) {
                c->prev[f] = (uint32_t)(f < k ? a : k);
                c->next[f] = (uint32_t)(f <= k ? k : b);
            }
        }
    }
    return dropped;
}
