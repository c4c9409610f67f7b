/*
 * keys.c - keyframe reduction under a bound on the rig's FK (keys.h).
 *
 * 1. Each curve alone, top down: start from the keys that must stay (the
 *    first and last frame, in->fixed), and split every span between two
 *    keys at its worst frame while that frame's error (evaluated as the
 *    target evaluates: Hermite with the samples' slopes, or linear)
 *    exceeds the curve's own bound. A rotation's bound is the smaller of
 *    the angle bound and the position bound over the bone's reach (the
 *    farthest joint below it in the rest pose). Hermite values and slopes
 *    are then fitted to the samples between the keys (least squares, one
 *    banded system a component; quaternion keys normalized), slopes
 *    rounded to 4 significant digits.
 * 2. The whole rig: pose every frame from the reduced curves and from the
 *    samples, compare every joint's world position and rotation, and
 *    where the bound is exceeded add a key back to the curve above that
 *    joint that contributes most there (one a span a pass), refit, and
 *    repeat until every frame is within the bound. This ends: each pass
 *    adds a key, and a curve keyed at every frame is exact.
 * 3. Pruning: every key that is not fixed is dropped in turn, with its
 *    neighbours' values and slopes refitted, when every frame of the spans
 *    it touches still poses within the bound; LINEAR curves first keep
 *    the neighbours' values, then try them fitted to the frames.
 * Fitted values may keep step 2 from settling: after KEYS_VALUE_PASSES
 * passes the keys take the samples' values (slopes still fitted), and
 * from then on a frame keyed on every curve above a joint is exact.
 * 4. Unity's component curves (in->components, keys_comp.c).
 * 5. With in->dense (LINEAR, glTF; keys_dense.c): the curves whose keys
 *    cost more bytes than a key at every frame with the times shared are
 *    keyed at every frame, keys added back to the others where their
 *    errors no longer cancel, and the others pruned again; kept when
 *    fewer bytes.
 * Every check aims at 97% of the bound (Hermite, Euler), a margin for
 * single-precision evaluators, and LINEAR ones at 88%: glTF's importers
 * (Blender's) then pose within 0.9 of it, the quantized keys included.
 * A curve that holds one value throughout keeps its two end keys only:
 * it is the same curve at every time, gap or not.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/keys.h"
#include "reflecta/sys/error.h"

#include "keys_core.h"

void rf_keys_options_init(rf_keys_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->deg = 0.5;
    opt->mm = 1.0;
    opt->scalar = 0.5;
}

static int keys_number(const char *s, size_t len, double lo, double hi, double *out)
{
    char buf[40];
    char *end;
    if (len == 0 || len >= sizeof buf)
        return -1;
    memcpy(buf, s, len);
    buf[len] = 0;
    double v = strtod(buf, &end);
    if (*end || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

int rf_keys_options_parse(rf_keys_options *opt, const char *spec)
{
    rf_keys_options o;
    rf_keys_options_init(&o);
    if (opt)
        o.scalar = opt->scalar;
    if (!spec)
        return rf_error_set(RF_EINVAL, "--keys", 0, 0, "missing value (all, reduce[:DEG[,MM]])");
    if (strcmp(spec, "all") == 0) {
        o.all = 1;
    } else if (strncmp(spec, "reduce", 6) == 0 && (spec[6] == 0 || spec[6] == ':')) {
        if (spec[6] == ':') {
            const char *a = spec + 7, *comma = strchr(a, ',');
            size_t la = comma ? (size_t)(comma - a) : strlen(a);
            if (keys_number(a, la, 0.001, 45.0, &o.deg) < 0)
                return rf_error_set(RF_EINVAL, "--keys", 0, 0,
                                    "'%.*s': DEG must be a number of degrees 0.001..45", (int)la,
                                    a);
            if (comma && keys_number(comma + 1, strlen(comma + 1), 0.001, 1000.0, &o.mm) < 0)
                return rf_error_set(RF_EINVAL, "--keys", 0, 0,
                                    "'%s': MM must be a number of millimetres 0.001..1000",
                                    comma + 1);
        }
    } else {
        return rf_error_set(RF_EINVAL, "--keys", 0, 0,
                            "'%s': expected all, reduce, reduce:DEG or reduce:DEG,MM", spec);
    }
    if (opt)
        *opt = o;
    return 0;
}

float rf_keys_slope(const float *v, size_t stride, const double *t, size_t n, size_t k)
{
    if (n < 2 || k >= n)
        return 0.0f;
    size_t a = k > 0 ? k - 1 : 0, b = k + 1 < n ? k + 1 : n - 1;
    double dt = t[b] - t[a];
    return dt > 0 ? (float)(((double)v[b * stride] - (double)v[a * stride]) / dt) : 0.0f;
}

void rf_keys_gap_frames(uint8_t *fixed, const int64_t *t, size_t frames, const int64_t *sample_t,
                        size_t count, int64_t gap_us)
{
    for (size_t s = 0; frames > 0 && s + 1 < count; s++) {
        if (sample_t[s + 1] - sample_t[s] <= gap_us)
            continue;
        /* The last frame at or before the gap's start, the first at or after its end. */
        size_t lo = 0, hi = frames;
        while (lo < hi) {
            size_t mid = lo + (hi - lo) / 2;
            if (t[mid] <= sample_t[s])
                lo = mid + 1;
            else
                hi = mid;
        }
        if (lo > 0)
            fixed[lo - 1] = 1;
        while (lo < frames && t[lo] < sample_t[s + 1])
            lo++;
        if (lo < frames)
            fixed[lo] = 1;
    }
}

void rf_keys_edge_frames(uint8_t *bits, uint8_t bit, const int64_t *t, size_t frames, int64_t start,
                         int64_t end)
{
    for (size_t k = 0; k < frames; k++)
        if ((t[k] < start && (k + 1 == frames || t[k + 1] >= start)) ||
            (t[k] >= start && (k == 0 || t[k - 1] < start)) ||
            (t[k] <= end && (k + 1 == frames || t[k + 1] > end)) ||
            (t[k] > end && (k == 0 || t[k - 1] <= end)))
            bits[k] |= bit;
}

double rf__keys_margin(const rf_keys_input *in)
{
    return in->interp == RF_KEYS_LINEAR ? KEYS_MARGIN_LINEAR : KEYS_MARGIN;
}

/* ---- the result ---- */

static int keys_emit(rf_keys_curve *out, const keys_ctx *x, const keys_curve *c)
{
    size_t n = x->n, m = 0;
    for (size_t k = 0; k < n; k++)
        m += c->key[k] != 0;
    out->comps = c->comps;
    out->frame = malloc(m * sizeof *out->frame);
    out->slope = malloc(m * (size_t)c->comps * sizeof *out->slope);
    out->value = malloc(m * (size_t)c->comps * sizeof *out->value);
    if (!out->frame || !out->slope || !out->value)
        return RF_ENOMEM;
    size_t comps = (size_t)c->comps;
    if (c->ckey) {
        out->cmask = malloc(m * comps);
        out->cslope = malloc(m * comps * sizeof *out->cslope);
        if (!out->cmask || !out->cslope)
            return RF_ENOMEM;
    }
    for (size_t k = 0; k < n; k++) {
        if (!c->key[k])
            continue;
        if (c->ckey) {
            memcpy(out->cmask + out->count * comps, c->ckey + k * comps, comps);
            memcpy(out->cslope + out->count * comps, c->cslope + k * comps,
                   comps * sizeof *out->cslope);
        }
        out->frame[out->count] = (uint32_t)k;
        memcpy(out->slope + out->count * (size_t)c->comps, c->slope + k * (size_t)c->comps,
               (size_t)c->comps * sizeof *out->slope);
        memcpy(out->value + out->count * (size_t)c->comps, c->kv + k * (size_t)c->comps,
               (size_t)c->comps * sizeof *out->value);
        out->count++;
    }
    return 0;
}

void rf_keys_result_dispose(rf_keys_result *res)
{
    if (!res)
        return;
    free(res->pos.frame);
    free(res->pos.slope);
    free(res->pos.value);
    free(res->pos.cmask);
    free(res->pos.cslope);
    memset(&res->pos, 0, sizeof res->pos);
    if (res->rot) {
        for (rf_keys_curve *c = res->rot; c->comps != -1; c++) {
            free(c->frame);
            free(c->slope);
            free(c->value);
            free(c->cmask);
            free(c->cslope);
        }
    }
    if (res->scalar) {
        for (rf_keys_curve *c = res->scalar; c->comps != -1; c++) {
            free(c->frame);
            free(c->slope);
            free(c->value);
        }
    }
    free(res->rot);
    free(res->scalar);
    memset(res, 0, sizeof *res);
}

/* Rest positions of the joints from the offsets; each bone's reach. */
static void keys_reach(const rf_keys_input *in, double *reach)
{
    double(*p)[3] = malloc(in->bones * sizeof *p);
    if (!p) {
        for (size_t b = 0; b < in->bones; b++)
            reach[b] = 2.0;
        return;
    }
    for (size_t b = 0; b < in->bones; b++) {
        int q = in->parent[b];
        p[b][0] = in->offset[b].x + (q >= 0 ? p[q][0] : 0);
        p[b][1] = in->offset[b].y + (q >= 0 ? p[q][1] : 0);
        p[b][2] = in->offset[b].z + (q >= 0 ? p[q][2] : 0);
        reach[b] = 0;
    }
    for (size_t j = 0; j < in->bones; j++)
        for (int a = in->parent[j]; a >= 0; a = in->parent[a]) {
            double dx = p[j][0] - p[a][0], dy = p[j][1] - p[a][1], dz = p[j][2] - p[a][2];
            double d = sqrt(dx * dx + dy * dy + dz * dz);
            if (d > reach[a])
                reach[a] = d;
        }
    free(p);
}

static int keys_check_input(const rf_keys_input *in)
{
    if (!in || in->frames == 0 || !in->t ||
        (in->bones && (!in->parent || !in->offset || !in->rot)) || (in->scalars && !in->scalar) ||
        (in->interp == RF_KEYS_EULER && in->bones && !in->euler) || in->frames > UINT32_MAX)
        return rf_error_set(RF_EINVAL, "keys", 0, 0, "incomplete curves to reduce");
    for (size_t b = 0; b < in->bones; b++)
        if (in->parent[b] >= (int)b || in->parent[b] < -1)
            return rf_error_set(RF_EINVAL, "keys", 0, 0, "bone %zu: parent %d not before it", b,
                                in->parent[b]);
    for (size_t k = 1; k < in->frames; k++)
        if (!(in->t[k] > in->t[k - 1]))
            return rf_error_set(RF_EINVAL, "keys", 0, 0, "frame %zu: times not increasing", k);
    return 0;
}

int rf_keys_reduce(rf_keys_result *out, const rf_keys_input *in, const rf_keys_options *opt)
{
    rf_keys_options def;
    keys_ctx x;
    keys_xform *orig = NULL, *w = NULL;
    double *local = NULL, *reach = NULL;
    int err;
    if (!opt) {
        rf_keys_options_init(&def);
        opt = &def;
    }
    memset(out, 0, sizeof *out);
    if ((err = keys_check_input(in)) < 0)
        return err;
    size_t n = in->frames, nb = in->bones;
    memset(&x, 0, sizeof x);
    x.in = in;
    x.n = n;
    x.count = nb + 1 + in->scalars;
    x.c = calloc(x.count, sizeof *x.c);
    /* The result's curve arrays end with a comps -1 sentinel (dispose). */
    out->rot = calloc(nb + 1, sizeof *out->rot);
    out->scalar = calloc(in->scalars + 1, sizeof *out->scalar);
    orig = malloc((nb ? nb : 1) * n * sizeof *orig);
    w = malloc((nb ? nb : 1) * sizeof *w);
    local = malloc((nb ? nb : 1) * sizeof *local);
    reach = malloc((nb ? nb : 1) * sizeof *reach);
    if (!x.c || !out->rot || !out->scalar || !orig || !w || !local || !reach) {
        err = RF_ENOMEM;
        goto done;
    }
    out->rot[nb].comps = -1;
    out->scalar[in->scalars].comps = -1;
    keys_reach(in, reach);
    double rad = opt->deg * RF_PI / 180.0, m = opt->mm * 1e-3;
    for (size_t ci = 0; ci < x.count; ci++) {
        keys_curve *c = &x.c[ci];
        if (ci < nb) {
            if (in->animated && !in->animated[ci])
                continue;
            c->kind = KC_ROT;
            c->comps = 4;
            c->v = in->rot + ci * n * 4;
            c->e = in->euler ? in->euler + ci * n * 3 : NULL;
            double tr = KEYS_SHARE * rad, tp = reach[ci] > 0 ? KEYS_SHARE * m / reach[ci] : tr;
            c->tol = tp < tr ? tp : tr;
        } else if (ci == nb) {
            if (!in->root_pos)
                continue;
            c->kind = KC_POS;
            c->comps = 3;
            c->v = in->root_pos;
            c->tol = KEYS_SHARE * m;
        } else {
            c->kind = KC_SCALAR;
            c->comps = 1;
            c->v = in->scalar + (ci - nb - 1) * n;
            c->tol = opt->scalar * KEYS_MARGIN;
        }
        c->key = calloc(n, 1);
        c->slope = malloc(n * (size_t)c->comps * sizeof *c->slope);
        c->dense = malloc(n * (size_t)c->comps * sizeof *c->dense);
        c->kv = malloc(n * (size_t)c->comps * sizeof *c->kv);
        c->prev = malloc(n * sizeof *c->prev);
        c->next = malloc(n * sizeof *c->next);
        c->cand = malloc(n * sizeof *c->cand);
        if (!c->key || !c->slope || !c->dense || !c->kv || !c->prev || !c->next || !c->cand) {
            err = RF_ENOMEM;
            goto done;
        }
        for (size_t k = 0; k < n; k++)
            for (int i = 0; i < c->comps; i++)
                c->dense[k * (size_t)c->comps + (size_t)i] =
                    rf_keys_slope(c->v + i, (size_t)c->comps, in->t, n, k);
        for (size_t k = 0; k < n * (size_t)c->comps; k++)
            c->slope[k] = opt->all ? c->dense[k] : rf__keys_round(c->dense[k]);
        memcpy(c->kv, c->v, n * (size_t)c->comps * sizeof *c->kv);
        if (c->kind == KC_ROT && in->rot_quantum > 0 && in->interp == RF_KEYS_LINEAR && !opt->all)
            for (size_t k = 0; k < n * 4; k++)
                c->kv[k] = (float)(round(c->kv[k] / in->rot_quantum) * in->rot_quantum);
        out->keys_all += n;
        if (opt->all)
            memset(c->key, 1, n);
        else if ((err = rf__keys_reduce_curve(&x, c)) < 0)
            goto done;
        c->fitv = !opt->all && ci <= nb && in->interp == RF_KEYS_HERMITE && KEYS_FIT_VALUES;
        if (!opt->all && ci <= nb && (err = rf__keys_refit(&x, c)) < 0)
            goto done;
    }
    /* The samples' FK, then check and add back until within the bound. */
    double pos_err;
    for (size_t k = 0; k < n; k++)
        rf__keys_pose(&x, k, 0, 0, orig + k * nb, local, &pos_err);
    for (;;) {
        out->passes++;
        size_t bad = rf__keys_check(&x, orig, opt, w, local, &out->worst_mm, &out->worst_deg);
        if (bad == 0 || out->passes >= KEYS_MAX_PASSES || rf__keys_add_back(&x) == 0)
            break;
        /* Fitted values may not settle: after a while the keys take the
         * samples' values, and then each pass brings a frame back exactly. */
        int samples = out->passes == KEYS_VALUE_PASSES;
        for (size_t ci = 0; ci <= nb && ci < x.count; ci++) {
            keys_curve *c = &x.c[ci];
            if (!c->key)
                continue;
            if (samples && c->fitv) {
                c->fitv = 0;
                memcpy(c->kv, c->v, n * (size_t)c->comps * sizeof *c->kv);
            }
            if ((err = rf__keys_refit(&x, c)) < 0)
                goto done;
        }
    }
    if (!opt->all && out->passes < KEYS_MAX_PASSES) {
        rf__keys_prune(&x, orig, opt, 1.0, w, local);
        rf__keys_check(&x, orig, opt, w, local, &out->worst_mm, &out->worst_deg);
        if (in->dense && in->interp == RF_KEYS_LINEAR &&
            (err = rf__keys_dense(&x, orig, opt, w, local, &out->worst_mm, &out->worst_deg)) < 0)
            goto done;
        if (in->components && in->interp == RF_KEYS_HERMITE) {
            if ((err = rf__keys_components(&x, orig, opt, w, local)) < 0)
                goto done;
            rf__keys_check(&x, orig, opt, w, local, &out->worst_comp_mm, &out->worst_comp_deg);
            x.comps = 0;
        }
    }
    for (size_t ci = 0; ci < x.count; ci++) {
        keys_curve *c = &x.c[ci];
        rf_keys_curve *dst = ci < nb    ? &out->rot[ci]
                             : ci == nb ? &out->pos
                                        : &out->scalar[ci - nb - 1];
        if (!c->key) {
            dst->comps = ci < nb ? 4 : ci == nb ? 3 : 1;
            continue;
        }
        if ((err = keys_emit(dst, &x, c)) < 0)
            goto done;
        out->keys += dst->count;
        if (c->kind == KC_SCALAR)
            for (size_t a = 0, i = 1; i < dst->count; a = dst->frame[i++])
                for (size_t k = a + 1; k < dst->frame[i]; k++) {
                    double e = rf__keys_error(&x, c, a, dst->frame[i], k);
                    if (e > out->worst_scalar)
                        out->worst_scalar = e;
                }
    }
done:
    for (size_t ci = 0; x.c && ci < x.count; ci++) {
        free(x.c[ci].key);
        free(x.c[ci].slope);
        free(x.c[ci].dense);
        free(x.c[ci].kv);
        free(x.c[ci].prev);
        free(x.c[ci].next);
        free(x.c[ci].cand);
        free(x.c[ci].ckey);
        free(x.c[ci].cprev);
        free(x.c[ci].cnext);
        free(x.c[ci].cslope);
    }
    free(x.c);
    free(orig);
    free(w);
    free(local);
    free(reach);
    if (err == RF_ENOMEM)
        err = rf_error_set(RF_ENOMEM, "keys", 0, 0, "out of memory for %zu frames", n);
    if (err < 0 && (out->rot || out->scalar)) {
        if (!out->rot || !out->scalar) {
            free(out->rot);
            free(out->scalar);
            memset(out, 0, sizeof *out);
        } else {
            rf_keys_result_dispose(out);
        }
    }
    return err;
}
