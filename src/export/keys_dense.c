/*
 * keys_dense.c - the reducer's step 5 (keys.c, rf_keys_input.dense): a
 * LINEAR curve keyed at most frames costs fewer bytes keyed at every
 * frame, sharing the times of every frame with the other such curves
 * (glTF: one input accessor for many channels), than with times of its
 * own. Those curves take every frame at the samples' values (rounded as
 * written); keys go back to the other curves where the rig is out of the
 * bound (their errors no longer cancel), the others are pruned with the
 * bound the dense curves leave, and all of it is kept when it takes fewer
 * bytes, else put back as it was. (Grids of every 2nd..8th frame were
 * tried too: on real captures, Kinect or CMU's optical mocap, a curve on
 * them alone leaves its share of the bound, so they never paid.)
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/keys.h"

#include "keys_core.h"

/* The bytes a key of c costs with a time of its own, and with the time
 * shared: glTF's layout (4-byte float times; rotations rounded to
 * rot_quantum as 2-byte components, else 4-byte floats). */
static void keys_cost(const keys_ctx *x, const keys_curve *c, double *own, double *shared)
{
    double value = c->kind == KC_ROT && x->in->rot_quantum > 0 ? 2.0 * c->comps : 4.0 * c->comps;
    *own = value + 4.0;
    *shared = value;
}

/* The bytes of the curves' keys, the shared times once. */
static double keys_bytes(const keys_ctx *x)
{
    double sum = 0;
    int any = 0;
    for (size_t ci = 0; ci <= x->in->bones && ci < x->count; ci++) {
        const keys_curve *c = &x->c[ci];
        size_t m = 0;
        double own, shared;
        if (!c->key)
            continue;
        for (size_t k = 0; k < x->n; k++)
            m += c->key[k] != 0;
        keys_cost(x, c, &own, &shared);
        sum += c->full ? shared * (double)m : own * (double)m;
        any |= c->full;
    }
    return sum + (any ? 4.0 * (double)x->n : 0.0);
}

/* c's values at the samples', rounded as written. */
static void keys_samples(const keys_ctx *x, keys_curve *c)
{
    size_t n = x->n * (size_t)c->comps;
    double q = c->kind == KC_ROT ? x->in->rot_quantum : 0;
    for (size_t k = 0; k < n; k++)
        c->kv[k] = q > 0 ? (float)(round(c->v[k] / q) * q) : c->v[k];
}

int rf__keys_dense(keys_ctx *x, const keys_xform *orig, const rf_keys_options *opt, keys_xform *w,
                   double *local, double *mm, double *deg)
{
    const rf_keys_input *in = x->in;
    size_t n = x->n, nc = in->bones + 1 < x->count ? in->bones + 1 : x->count, made = 0;
    double before = keys_bytes(x), m1 = 0, d1 = 0;
    uint8_t *key = malloc(nc * n);
    float *kv = malloc(nc * n * 4 * sizeof *kv);
    if (!key || !kv) {
        free(key);
        free(kv);
        return RF_ENOMEM;
    }
    for (size_t ci = 0; ci < nc; ci++) {
        keys_curve *c = &x->c[ci];
        size_t m = 0, comps = (size_t)c->comps;
        double own, shared;
        if (!c->key)
            continue;
        memcpy(key + ci * n, c->key, n);
        memcpy(kv + ci * n * 4, c->kv, n * comps * sizeof *kv);
        for (size_t k = 0; k < n; k++)
            m += c->key[k] != 0;
        keys_cost(x, c, &own, &shared);
        if (c->fitv || m == n || (double)m * own <= (double)n * shared)
            continue;
        memset(c->key, 1, n);
        keys_samples(x, c);
        c->full = 1;
        made++;
    }
    if (made > 0) {
        size_t bad = 1;
        int reset = 0;
        for (int pass = 0; pass < KEYS_MAX_PASSES && bad > 0; pass++) {
            bad = rf__keys_check(x, orig, opt, w, local, &m1, &d1);
            if (bad == 0 || rf__keys_add_back(x) > 0)
                continue;
            /* Out of the bound at frames keyed on every curve above: keys
             * whose values pruning fitted. They take the samples' (once). */
            if (reset++)
                break;
            for (size_t ci = 0; ci < nc; ci++)
                if (x->c[ci].key && !x->c[ci].full)
                    keys_samples(x, &x->c[ci]);
        }
        if (bad == 0) {
            rf__keys_prune(x, orig, opt, 1.0, w, local);
            bad = rf__keys_check(x, orig, opt, w, local, &m1, &d1);
        }
        if (bad == 0 && keys_bytes(x) < before) {
            *mm = m1;
            *deg = d1;
        } else {
            for (size_t ci = 0; ci < nc; ci++) {
                keys_curve *c = &x->c[ci];
                if (!c->key)
                    continue;
                memcpy(c->key, key + ci * n, n);
                memcpy(c->kv, kv + ci * n * 4, n * (size_t)c->comps * sizeof *kv);
                c->full = 0;
            }
            rf__keys_check(x, orig, opt, w, local, &m1, &d1);
        }
    }
    free(key);
    free(kv);
    return 0;
}
