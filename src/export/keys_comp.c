/*
 * keys_comp.c - the reducer's step 4 (keys.c, rf_keys_input.components):
 * a curve of each component of the rotation and position curves, as
 * Unity's editor curves are, one float curve a component. Unity combines
 * a transform's component curves into one curve keyed at the union of
 * their keys; here the other way round: each component curve starts with
 * every key of the reduced curve (values and slopes), and a component's
 * key is dropped, its neighbours' slopes refitted, when the rig posed from
 * the component curves stays within the bound at every frame of the spans
 * it touches, and another component still holds a key there (the union
 * stays the curve's keys). Fixed keys and the end keys stay.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/keys.h"

#include "keys_core.h"

void rf__keys_eval_comps(const keys_ctx *x, const keys_curve *c, size_t k, double out[4])
{
    const double *t = x->in->t;
    size_t comps = (size_t)c->comps;
    for (size_t i = 0; i < comps; i++) {
        size_t a = c->cprev[k * comps + i], b = c->cnext[k * comps + i];
        double va = c->kv[a * comps + i], vb = c->kv[b * comps + i];
        if (a == b || k == a) {
            out[i] = va;
            continue;
        }
        if (k == b) {
            out[i] = vb;
            continue;
        }
        double dt = t[b] - t[a], u = (t[k] - t[a]) / dt, u2 = u * u, u3 = u2 * u;
        double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2,
               h11 = u3 - u2;
        out[i] = h00 * va + h10 * dt * c->cslope[a * comps + i] + h01 * vb +
                 h11 * dt * c->cslope[b * comps + i];
    }
    if (c->kind == KC_ROT) {
        double len = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
        for (int i = 0; i < 4; i++)
            out[i] = len > 0 ? out[i] / len : (i == 3);
    }
}

/* Sets component i's cprev and cnext over frames a..b from its keys. */
static void keys_links(keys_curve *c, size_t n, size_t i)
{
    size_t comps = (size_t)c->comps;
    uint32_t last = 0;
    for (size_t k = 0; k < n; k++) {
        if (c->ckey[k * comps + i])
            last = (uint32_t)k;
        c->cprev[k * comps + i] = last;
    }
    last = (uint32_t)(n - 1);
    for (size_t k = n; k-- > 0;) {
        if (c->ckey[k * comps + i])
            last = (uint32_t)k;
        c->cnext[k * comps + i] = last;
    }
}

/* Tries to drop component i's key at k; 1 when dropped. */
static int keys_drop(keys_ctx *x, keys_curve *c, const keys_xform *orig, size_t k, size_t i,
                     double lim_m, double lim_r, keys_xform *w, double *local)
{
    size_t n = x->n, comps = (size_t)c->comps, f;
    size_t a = c->cprev[(k - 1) * comps + i], b = c->cnext[(k + 1) * comps + i];
    size_t pa = a > 0 ? c->cprev[(a - 1) * comps + i] : a;
    size_t nb = b + 1 < n ? c->cnext[(b + 1) * comps + i] : b;
    float sa = c->cslope[a * comps + i], sb = c->cslope[b * comps + i];
    c->ckey[k * comps + i] = 0;
    for (f = a + 1; f < b; f++) {
        c->cprev[f * comps + i] = (uint32_t)a;
        c->cnext[f * comps + i] = (uint32_t)b;
    }
    rf__keys_refit2c(x, c, (int)i, pa, a, b, nb);
    /* The values at a and b are the keys': only the frames between move. */
    for (f = pa + 1; f < nb; f++)
        if (f != a && f != b && !rf__keys_frame_ok(x, orig, f, lim_m, lim_r, w, local))
            break;
    if (f >= nb)
        return 1;
    c->cslope[a * comps + i] = sa;
    c->cslope[b * comps + i] = sb;
    c->ckey[k * comps + i] = 1;
    for (f = a + 1; f < b; f++) {
        c->cprev[f * comps + i] = (uint32_t)(f < k ? a : k);
        c->cnext[f * comps + i] = (uint32_t)(f <= k ? k : b);
    }
    return 0;
}

int rf__keys_components(keys_ctx *x, const keys_xform *orig, const rf_keys_options *opt,
                        keys_xform *w, double *local)
{
    const rf_keys_input *in = x->in;
    size_t n = x->n;
    double lim_m = opt->mm * 1e-3 * rf__keys_margin(x->in),
           lim_r = opt->deg * RF_PI / 180.0 * rf__keys_margin(x->in);
    for (size_t ci = 0; ci <= in->bones && ci < x->count; ci++) {
        keys_curve *c = &x->c[ci];
        if (!c->key)
            continue;
        size_t comps = (size_t)c->comps;
        c->ckey = malloc(n * comps);
        c->cprev = malloc(n * comps * sizeof *c->cprev);
        c->cnext = malloc(n * comps * sizeof *c->cnext);
        c->cslope = malloc(n * comps * sizeof *c->cslope);
        if (!c->ckey || !c->cprev || !c->cnext || !c->cslope)
            return RF_ENOMEM;
        for (size_t k = 0; k < n; k++)
            memset(c->ckey + k * comps, c->key[k], comps);
        memcpy(c->cslope, c->slope, n * comps * sizeof *c->cslope);
        for (size_t i = 0; i < comps; i++)
            keys_links(c, n, i);
    }
    x->comps = 1;
    for (int sweep = 0; sweep < 2; sweep++)
        for (size_t ci = 0; ci <= in->bones && ci < x->count; ci++) {
            keys_curve *c = &x->c[ci];
            if (!c->key)
                continue;
            size_t comps = (size_t)c->comps;
            for (size_t k = 1; k + 1 < n; k++) {
                if (!c->key[k] || rf__keys_fixed(x, c, k))
                    continue;
                size_t have = 0;
                for (size_t i = 0; i < comps; i++)
                    have += c->ckey[k * comps + i];
                /* The largest component first: its errors are mostly along
                 * the quaternion, which normalizing takes away. */
                size_t order[4] = {0, 1, 2, 3}, held = have;
                const float *v = c->kv + k * comps;
                for (size_t i = 1; i < comps; i++)
                    for (size_t j = i; j > 0 && fabsf(v[order[j]]) > fabsf(v[order[j - 1]]); j--) {
                        size_t tmp = order[j];
                        order[j] = order[j - 1];
                        order[j - 1] = tmp;
                    }
                for (size_t i = 0; i < comps && held > 1; i++)
                    if (c->ckey[k * comps + order[i]])
                        held -= (size_t)keys_drop(x, c, orig, k, order[i], lim_m, lim_r, w, local);
            }
        }
    return 0;
}
