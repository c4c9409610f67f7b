/*
 * keys_curve.c - the reducer's curves evaluated as the targets evaluate
 * them (Hermite, linear / slerp, Euler angles), their errors against the
 * samples, and step 1: each curve reduced alone (keys.c).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/keys.h"

#include "keys_core.h"
#include "keys_impl.h"

/* The curve at frame k between its keys a <= k <= b, into out[comps];
 * alt (LINEAR rotations) gets the slerp where out gets the nlerp. */
void rf__keys_eval(const keys_ctx *x, const keys_curve *c, size_t a, size_t b, size_t k,
                   double out[4], double alt[4])
{
    const double *t = x->in->t;
    const float *va = c->kv + a * (size_t)c->comps, *vb = c->kv + b * (size_t)c->comps;
    if (a == b || k == a || k == b) {
        const float *v = k == b && a != b ? vb : va;
        double len = 0;
        for (int i = 0; i < c->comps; i++)
            len += (double)v[i] * v[i];
        /* A rotation key normalized (rounded keys are not quite unit). */
        len = c->kind == KC_ROT && len > 0 ? sqrt(len) : 1.0;
        for (int i = 0; i < c->comps; i++)
            out[i] = alt[i] = v[i] / len;
        return;
    }
    double dt = t[b] - t[a], u = (t[k] - t[a]) / dt;
    if (c->kind == KC_ROT && x->in->interp == RF_KEYS_EULER) {
        /* The angles lerped, then R = Rz Ry Rx (radians). */
        const float *ea = c->e + a * 3, *eb = c->e + b * 3;
        double e[3];
        for (int i = 0; i < 3; i++)
            e[i] = (ea[i] + u * ((double)eb[i] - ea[i])) * (RF_PI / 180.0);
        rf_quat q =
            rf_quat_from_euler(RF_EULER_ZYX, rf_vec3_make((float)e[2], (float)e[1], (float)e[0]));
        const float *ref = c->v + k * 4;
        double s = q.x * ref[0] + q.y * ref[1] + q.z * ref[2] + q.w * ref[3] < 0 ? -1.0 : 1.0;
        out[0] = s * q.x, out[1] = s * q.y, out[2] = s * q.z, out[3] = s * q.w;
        /* alt: the keys' quaternions lerped and normalized, as Blender's
         * importer bakes FBX keys into linear quaternion keys. */
        double len = 0;
        for (int i = 0; i < 4; i++) {
            alt[i] = va[i] + u * ((double)vb[i] - va[i]);
            len += alt[i] * alt[i];
        }
        len = sqrt(len);
        for (int i = 0; i < 4; i++)
            alt[i] = len > 0 ? alt[i] / len : (i == 3);
        return;
    }
    if (x->in->interp == RF_KEYS_HERMITE) {
        double u2 = u * u, u3 = u2 * u;
        double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2,
               h11 = u3 - u2;
        const float *ma = c->slope + a * (size_t)c->comps, *mb = c->slope + b * (size_t)c->comps;
        for (int i = 0; i < c->comps; i++)
            out[i] = h00 * va[i] + h10 * dt * ma[i] + h01 * vb[i] + h11 * dt * mb[i];
    } else {
        for (int i = 0; i < c->comps; i++)
            out[i] = va[i] + u * ((double)vb[i] - va[i]);
    }
    if (c->kind == KC_ROT) {
        double len = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
        for (int i = 0; i < 4; i++)
            out[i] = len > 0 ? out[i] / len : (i == 3);
    }
    if (c->kind == KC_ROT && x->in->interp == RF_KEYS_LINEAR) {
        double d = 0;
        for (int i = 0; i < 4; i++)
            d += (double)va[i] * vb[i];
        double th = acos(d > 1 ? 1 : d < -1 ? -1 : d), s = sin(th);
        double wa = s > 1e-9 ? sin((1 - u) * th) / s : 1 - u, wb = s > 1e-9 ? sin(u * th) / s : u;
        for (int i = 0; i < 4; i++)
            alt[i] = wa * va[i] + wb * vb[i];
        double len = sqrt(alt[0] * alt[0] + alt[1] * alt[1] + alt[2] * alt[2] + alt[3] * alt[3]);
        for (int i = 0; i < 4; i++)
            alt[i] = len > 0 ? alt[i] / len : (i == 3);
    } else {
        for (int i = 0; i < c->comps; i++)
            alt[i] = out[i];
    }
}

/* Angle between unit quaternions (double and sample), radians. */
double rf__keys_qangle(const double q[4], const float *r)
{
    double d = fabs(q[0] * r[0] + q[1] * r[1] + q[2] * r[2] + q[3] * r[3]);
    double n =
        sqrt((double)r[0] * r[0] + (double)r[1] * r[1] + (double)r[2] * r[2] + (double)r[3] * r[3]);
    d = n > 0 ? d / n : 1.0;
    return 2.0 * acos(d > 1 ? 1 : d);
}

/* The curve's error at frame k between keys a and b. */
double rf__keys_error(const keys_ctx *x, const keys_curve *c, size_t a, size_t b, size_t k)
{
    double out[4], alt[4], e = 0;
    const float *v = c->v + k * (size_t)c->comps;
    rf__keys_eval(x, c, a, b, k, out, alt);
    if (c->kind == KC_ROT) {
        if (x->in->interp != RF_KEYS_HERMITE) {
            const float *va = c->kv + a * 4, *vb = c->kv + b * 4;
            if (va[0] * vb[0] + va[1] * vb[1] + va[2] * vb[2] + va[3] * vb[3] < 0)
                return INFINITY; /* slerp would take the other way round */
        }
        e = rf__keys_qangle(out, v);
        double e2 = rf__keys_qangle(alt, v);
        return e2 > e ? e2 : e;
    }
    for (int i = 0; i < c->comps; i++)
        e += (out[i] - v[i]) * (out[i] - v[i]);
    return sqrt(e);
}

/* 1 when frame k must stay a key of curve c (in->fixed, or a group of
 * in->fixed_bits that c is in). */
int rf__keys_fixed(const keys_ctx *x, const keys_curve *c, size_t k)
{
    const rf_keys_input *in = x->in;
    if (in->fixed && in->fixed[k])
        return 1;
    size_t ci = (size_t)(c - x->c);
    return in->fixed_bits && in->curve_bits && ci <= in->bones &&
           (in->fixed_bits[k] & in->curve_bits[ci]) != 0;
}

typedef struct {
    const keys_ctx *x;
    const keys_curve *c;
} keys_span;

static double keys_span_worst(void *ctx, size_t a, size_t b, size_t *at)
{
    const keys_span *sp = ctx;
    double we = -1;
    for (size_t k = a + 1; k < b; k++) {
        double e = rf__keys_error(sp->x, sp->c, a, b, k);
        if (e > we) {
            we = e;
            *at = k;
        }
    }
    return we;
}

/* Step 1: top down, every span split at its worst frame beyond tol. */
int rf__keys_reduce_curve(const keys_ctx *x, keys_curve *c)
{
    size_t n = x->n;
    c->key[0] = c->key[n - 1] = 1;
    /* A curve that holds one value throughout is the same curve with its
     * two end keys, at every time: no gap or contact to keep there. */
    size_t same = 1, comps = (size_t)c->comps;
    while (same < n && memcmp(c->v + same * comps, c->v, comps * sizeof *c->v) == 0)
        same++;
    for (size_t k = 0; same < n && k < n; k++)
        c->key[k] = (uint8_t)(c->key[k] | rf__keys_fixed(x, c, k));
    keys_span sp = {x, c};
    return rf__keys_split(c->key, n, keys_span_worst, &sp, c->tol);
}
