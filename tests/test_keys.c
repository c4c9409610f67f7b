/*
 * test_keys.c - keyframe reduction (keys.h) on a synthetic arm: a root
 * that moves and turns, a chain of three bones turning at different
 * rates, an End Site, a constant bone, and a gap. The result is evaluated
 * here, independently of keys.c (Unity's Hermite rule, and slerp / nlerp
 * for LINEAR), posed, and compared with the samples' pose at every frame.
 * The same for the component curves (Unity's editor curves, one a
 * component with keys of its own) on that take and on a harder one: fast
 * turns and measured-size noise (0.3 degrees, 1 mm).
 */
#include "test.h"

#include "reflecta/keys.h"

#define NF 241 /* 4 s at 60 fps */
#define NB 6

static const int parent[NB] = {-1, 0, 1, 2, 3, 0};
static float rot[NB * NF * 4], root[NF * 3];
static double t[NF];
static rf_vec3 offset[NB];

/* hard: the chain turns three times as fast, with noise on every angle
 * (up to 0.3 degrees) and on the root (up to 1 mm), a fixed LCG. */
static void make_take(int hard)
{
    uint32_t seed = 12345;
    offset[0] = rf_vec3_make(0, 1, 0);
    offset[1] = rf_vec3_make(0.3f, 0, 0);
    offset[2] = rf_vec3_make(0.3f, 0, 0);
    offset[3] = rf_vec3_make(0.25f, 0, 0);
    offset[4] = rf_vec3_make(0.1f, 0, 0); /* End Site */
    offset[5] = rf_vec3_make(0, 0.5f, 0); /* constant bone */
    for (int k = 0; k < NF; k++) {
        t[k] = k / 60.0;
        double s = t[k];
        root[k * 3 + 0] = (float)(0.2 * sin(1.3 * s));
        root[k * 3 + 1] = (float)(1.0 + 0.02 * sin(5.0 * s));
        root[k * 3 + 2] = (float)(0.1 * s);
        double f = hard ? 3.0 : 1.0;
        double ang[NB] = {0.3 * sin(0.7 * s),
                          0.8 * sin(2.1 * f * s),
                          1.2 * sin(3.3 * f * s + 1),
                          0.5 * sin(6.0 * f * s),
                          0,
                          0.4};
        for (int b = 0; hard && b < 4; b++) {
            seed = seed * 1664525u + 1013904223u;
            ang[b] += (seed / 4294967296.0 - 0.5) * 2 * 0.3 * RF_PI / 180.0;
        }
        for (int i = 0; hard && i < 3; i++) {
            seed = seed * 1664525u + 1013904223u;
            root[k * 3 + i] += (float)((seed / 4294967296.0 - 0.5) * 2e-3);
        }
        rf_vec3 axis[NB] = {rf_vec3_make(0, 1, 0), rf_vec3_make(0, 0, 1), rf_vec3_make(0, 1, 0),
                            rf_vec3_make(1, 0, 1), rf_vec3_make(1, 0, 0), rf_vec3_make(1, 0, 0)};
        for (int b = 0; b < NB; b++) {
            rf_quat q = rf_quat_from_axis_angle(rf_vec3_normalize(axis[b]), (float)ang[b]);
            float *v = rot + (b * NF + k) * 4;
            v[0] = q.x, v[1] = q.y, v[2] = q.z, v[3] = q.w;
        }
    }
}

/* Curve kc at frame k: Hermite (Unity) or lerp; rotations normalized
 * (slerp instead of nlerp when slerp is set). */
static void eval(const rf_keys_curve *kc, int k, int linear, int slerp, double *out)
{
    size_t i = 0;
    while (i + 1 < kc->count && kc->frame[i + 1] <= (uint32_t)k)
        i++;
    int c = kc->comps;
    const float *va = kc->value + i * (size_t)c;
    if (i + 1 >= kc->count || kc->frame[i] == (uint32_t)k) {
        for (int j = 0; j < c; j++)
            out[j] = va[j];
        return;
    }
    const float *vb = va + c, *ma = kc->slope + i * (size_t)c, *mb = ma + c;
    double dt = t[kc->frame[i + 1]] - t[kc->frame[i]], u = (t[k] - t[kc->frame[i]]) / dt;
    if (linear && slerp && c == 4) {
        double d = 0;
        for (int j = 0; j < 4; j++)
            d += (double)va[j] * vb[j];
        double th = acos(d > 1 ? 1 : d), s = sin(th);
        for (int j = 0; j < 4; j++)
            out[j] = s > 1e-9 ? (sin((1 - u) * th) * va[j] + sin(u * th) * vb[j]) / s
                              : va[j] + u * (vb[j] - va[j]);
        return;
    }
    for (int j = 0; j < c; j++)
        out[j] = linear
                     ? va[j] + u * (vb[j] - va[j])
                     : (2 * u * u * u - 3 * u * u + 1) * va[j] +
                           (u * u * u - 2 * u * u + u) * dt * ma[j] +
                           (-2 * u * u * u + 3 * u * u) * vb[j] + (u * u * u - u * u) * dt * mb[j];
    if (c == 4) {
        double n = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
        for (int j = 0; j < 4; j++)
            out[j] /= n;
    }
}

/* The component curves of kc at frame k: each component by the Hermite
 * rule between its own keys (cmask) with its own slopes (cslope),
 * quaternions normalized. */
static void eval_comps(const rf_keys_curve *kc, int k, double *out)
{
    int c = kc->comps;
    for (int j = 0; j < c; j++) {
        size_t a = 0, b = 0;
        for (size_t i = 0; i < kc->count; i++) {
            if (!kc->cmask[i * (size_t)c + (size_t)j])
                continue;
            if (kc->frame[i] <= (uint32_t)k)
                a = i;
            if (kc->frame[i] >= (uint32_t)k) {
                b = i;
                break;
            }
        }
        double va = kc->value[a * (size_t)c + (size_t)j], vb = kc->value[b * (size_t)c + (size_t)j];
        if (a == b) {
            out[j] = va;
            continue;
        }
        double ma = kc->cslope[a * (size_t)c + (size_t)j],
               mb = kc->cslope[b * (size_t)c + (size_t)j];
        double dt = t[kc->frame[b]] - t[kc->frame[a]], u = (t[k] - t[kc->frame[a]]) / dt;
        out[j] = (2 * u * u * u - 3 * u * u + 1) * va + (u * u * u - 2 * u * u + u) * dt * ma +
                 (-2 * u * u * u + 3 * u * u) * vb + (u * u * u - u * u) * dt * mb;
    }
    if (c == 4) {
        double n = sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]);
        for (int j = 0; j < 4; j++)
            out[j] /= n;
    }
}

static int comps_mode; /* 1: fk_error poses from the component curves */

/* Worst FK error of res against the samples, mm and degrees. */
static void fk_error(const rf_keys_result *res, int linear, int slerp, double *mm, double *deg)
{
    *mm = *deg = 0;
    for (int k = 0; k < NF; k++) {
        rf_quat wq[NB], oq[NB];
        rf_vec3 wp[NB], op[NB];
        for (int b = 0; b < NB; b++) {
            double q[4] = {0, 0, 0, 1};
            const float *s = rot + (b * NF + k) * 4;
            rf_quat o = rf_quat_make(s[0], s[1], s[2], s[3]), r = o;
            if (res->rot[b].count) {
                if (comps_mode)
                    eval_comps(&res->rot[b], k, q);
                else
                    eval(&res->rot[b], k, linear, slerp, q);
                r = rf_quat_make((float)q[0], (float)q[1], (float)q[2], (float)q[3]);
            }
            rf_vec3 tr = offset[b], to = offset[b];
            if (b == 0) {
                double p[3];
                if (comps_mode)
                    eval_comps(&res->pos, k, p);
                else
                    eval(&res->pos, k, linear, 0, p);
                tr = rf_vec3_make((float)p[0], (float)p[1], (float)p[2]);
                to = rf_vec3_make(root[k * 3], root[k * 3 + 1], root[k * 3 + 2]);
            }
            if (parent[b] < 0) {
                wq[b] = r, oq[b] = o, wp[b] = tr, op[b] = to;
            } else {
                int p = parent[b];
                wq[b] = rf_quat_mul(wq[p], r);
                oq[b] = rf_quat_mul(oq[p], o);
                wp[b] = rf_vec3_add(wp[p], rf_quat_rotate(wq[p], tr));
                op[b] = rf_vec3_add(op[p], rf_quat_rotate(oq[p], to));
            }
            double d = rf_vec3_distance(wp[b], op[b]) * 1e3;
            double a = rf_quat_angle_between(wq[b], oq[b]) * 180.0 / RF_PI;
            *mm = d > *mm ? d : *mm;
            *deg = a > *deg ? a : *deg;
        }
    }
}

static int keyed(const rf_keys_curve *kc, uint32_t f)
{
    for (size_t i = 0; i < kc->count; i++)
        if (kc->frame[i] == f)
            return 1;
    return 0;
}

/* The arm's curves (bone 4 is an End Site) with fixed frames. */
static void arm_input(rf_keys_input *in, const uint8_t *fixed)
{
    static const uint8_t animated[NB] = {1, 1, 1, 1, 0, 1};
    memset(in, 0, sizeof *in);
    in->frames = NF;
    in->t = t;
    in->bones = NB;
    in->parent = parent;
    in->offset = offset;
    in->rot = rot;
    in->animated = animated;
    in->root_pos = root;
    in->fixed = fixed;
}

static void test_reduce(void)
{
    uint8_t fixed[NF];
    int64_t grid[NF], samples[NF];
    size_t ns = 0;
    make_take(0);
    /* Samples every frame but 100..109 (a gap), the grid every frame. */
    for (int k = 0; k < NF; k++) {
        grid[k] = (int64_t)llround(t[k] * 1e6);
        if (k < 100 || k >= 110)
            samples[ns++] = grid[k];
    }
    memset(fixed, 0, sizeof fixed);
    rf_keys_gap_frames(fixed, grid, NF, samples, ns, 25000);
    CHECK(fixed[99] && fixed[110]);
    int nfixed = 0;
    for (int k = 0; k < NF; k++)
        nfixed += fixed[k];
    CHECK(nfixed == 2);

    rf_keys_input in;
    arm_input(&in, fixed);
    for (int linear = 0; linear < 2; linear++) {
        rf_keys_options opt;
        rf_keys_result res;
        double mm, deg, mm2, deg2;
        rf_keys_options_init(&opt);
        in.interp = linear ? RF_KEYS_LINEAR : RF_KEYS_HERMITE;
        REQUIRE(rf_keys_reduce(&res, &in, &opt) == 0);
        CHECK(res.keys_all == 6 * NF); /* 5 rotation curves and the root position */
        CHECK(res.keys < res.keys_all / (linear ? 2 : 5));
        fk_error(&res, linear, 0, &mm, &deg);
        fk_error(&res, linear, 1, &mm2, &deg2);
        printf("%s: %zu of %zu keys, FK %.3f mm %.3f deg (slerp %.3f mm %.3f deg), own %.3f mm\n",
               linear ? "linear" : "hermite", res.keys, res.keys_all, mm, deg, mm2, deg2,
               res.worst_mm);
        CHECK(mm <= 1.0);
        CHECK(deg <= 0.5);
        CHECK(mm2 <= 1.0);
        CHECK(deg2 <= 0.5);
        CHECK_NEAR(mm, res.worst_mm, 0.01);
        /* the constant bone: its two end keys; the gap edges on the others */
        CHECK(res.rot[5].count == 2);
        CHECK(res.rot[4].count == 0);
        for (int b = 0; b < 4; b++)
            CHECK(keyed(&res.rot[b], 99) && keyed(&res.rot[b], 110) && keyed(&res.rot[b], 0) &&
                  keyed(&res.rot[b], NF - 1));
        CHECK(keyed(&res.pos, 99) && keyed(&res.pos, 110));
        /* quaternion keys stay unit */
        for (size_t i = 0; i < res.rot[2].count; i++) {
            const float *q = res.rot[2].value + 4 * i;
            CHECK_NEAR(sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), 1.0, 1e-6);
        }
        rf_keys_result_dispose(&res);

        /* a contact [start, end] on the chain 0..2 and the root position:
         * keys on either side of its edges there, the bound still held */
        uint8_t bits[NF], curve_bits[NB + 1] = {1, 1, 1, 0, 0, 0, 1};
        memset(bits, 0, sizeof bits);
        rf_keys_edge_frames(bits, 1, grid, NF, grid[40] + 10, grid[170]);
        CHECK(bits[40] && bits[41] && bits[170] && bits[171] && !bits[39] && !bits[42] &&
              !bits[169] && !bits[172]);
        in.fixed_bits = bits;
        in.curve_bits = curve_bits;
        REQUIRE(rf_keys_reduce(&res, &in, &opt) == 0);
        fk_error(&res, linear, 0, &mm, &deg);
        CHECK(mm <= 1.0 && deg <= 0.5);
        int edge_keys = 0, other = 0;
        for (int b = 0; b < 3; b++)
            edge_keys += keyed(&res.rot[b], 40) + keyed(&res.rot[b], 41) + keyed(&res.rot[b], 170) +
                         keyed(&res.rot[b], 171);
        edge_keys +=
            keyed(&res.pos, 40) + keyed(&res.pos, 41) + keyed(&res.pos, 170) + keyed(&res.pos, 171);
        other = keyed(&res.rot[3], 40) + keyed(&res.rot[3], 41) + keyed(&res.rot[3], 170) +
                keyed(&res.rot[3], 171);
        CHECK(edge_keys == 16);
        CHECK(other < 4); /* a curve outside the group is reduced as before */
        CHECK(res.rot[5].count == 2);
        rf_keys_result_dispose(&res);
        in.fixed_bits = in.curve_bits = NULL;

        /* a tighter bound keeps more keys and holds */
        rf_keys_result tight;
        REQUIRE(rf_keys_options_parse(&opt, "reduce:0.1,0.2") == 0);
        REQUIRE(rf_keys_reduce(&tight, &in, &opt) == 0);
        fk_error(&tight, linear, 0, &mm, &deg);
        CHECK(mm <= 0.2);
        CHECK(deg <= 0.1);
        rf_keys_result_dispose(&tight);

        /* all: every frame, the samples' values */
        rf_keys_result all;
        REQUIRE(rf_keys_options_parse(&opt, "all") == 0);
        REQUIRE(rf_keys_reduce(&all, &in, &opt) == 0);
        CHECK(all.keys == all.keys_all);
        CHECK(all.rot[2].count == NF);
        CHECK(all.rot[2].value[4 * 7 + 1] == rot[(2 * NF + 7) * 4 + 1]);
        fk_error(&all, linear, 0, &mm, &deg);
        CHECK(mm < 1e-3);
        CHECK(deg < 1e-3);
        rf_keys_result_dispose(&all);
    }
}

/* Component curves (rf_keys_input.components) on the arm and on the
 * hard take: both the curves and their components within the bound,
 * every key of a curve on some component, fixed keys on every one. */
static void test_components(void)
{
    uint8_t fixed[NF];
    for (int hard = 0; hard < 2; hard++) {
        make_take(hard);
        memset(fixed, 0, sizeof fixed);
        fixed[99] = fixed[110] = 1;
        rf_keys_input in;
        rf_keys_result res;
        rf_keys_options opt;
        arm_input(&in, fixed);
        in.interp = RF_KEYS_HERMITE;
        in.components = 1;
        rf_keys_options_init(&opt);
        REQUIRE(rf_keys_reduce(&res, &in, &opt) == 0);
        double mm, deg, cmm, cdeg;
        comps_mode = 0;
        fk_error(&res, 0, 0, &mm, &deg);
        comps_mode = 1;
        fk_error(&res, 0, 0, &cmm, &cdeg);
        comps_mode = 0;
        size_t ckeys = 0, vkeys = 0, bare = 0, unfixed = 0;
        for (int b = 0; b <= NB; b++) {
            const rf_keys_curve *kc = b < NB ? &res.rot[b] : &res.pos;
            if (!kc->count)
                continue;
            REQUIRE(kc->cmask && kc->cslope);
            for (size_t i = 0; i < kc->count; i++) {
                int on = 0;
                for (int j = 0; j < kc->comps; j++)
                    on += kc->cmask[i * (size_t)kc->comps + (size_t)j];
                ckeys += (size_t)on;
                vkeys += (size_t)kc->comps;
                bare += on == 0;
                uint32_t f = kc->frame[i];
                unfixed +=
                    (f == 0 || f == NF - 1 || (fixed[f] && kc->count > 2)) && on != kc->comps;
            }
        }
        printf("%s take: %zu keys, components %zu of %zu; FK %.3f mm %.3f deg, components %.3f mm "
               "%.3f deg (own %.3f mm %.3f deg)\n",
               hard ? "hard" : "arm", res.keys, ckeys, vkeys, mm, deg, cmm, cdeg, res.worst_comp_mm,
               res.worst_comp_deg);
        CHECK(mm <= 1.0 && deg <= 0.5);
        CHECK(cmm <= 1.0 && cdeg <= 0.5);
        CHECK_NEAR(cmm, res.worst_comp_mm, 0.01);
        CHECK(bare == 0);     /* the curve's keys are the union of its components' */
        CHECK(unfixed == 0);  /* ends and gap edges on every component */
        CHECK(ckeys < vkeys); /* components drop keys of their own */
        if (hard)
            CHECK(res.keys > 300); /* fast, noisy motion needs more keys */
        rf_keys_result_dispose(&res);
    }
}

static void test_options(void)
{
    rf_keys_options o;
    rf_keys_options_init(&o);
    CHECK(!o.all && o.deg == 0.5);
    CHECK(o.mm == 1.0);
    CHECK(rf_keys_options_parse(&o, "reduce:2") == 0);
    CHECK(o.deg == 2.0);
    CHECK(o.mm == 1.0);
    CHECK(rf_keys_options_parse(&o, "reduce:0.25,3") == 0);
    CHECK(o.deg == 0.25);
    CHECK(o.mm == 3.0);
    CHECK(rf_keys_options_parse(&o, "all") == 0);
    CHECK(o.all);
    CHECK(rf_keys_options_parse(&o, "reduce:0") == RF_EINVAL);
    CHECK(strstr(rf_error_last()->message, "DEG") != NULL);
    CHECK(rf_keys_options_parse(&o, "reduce:1,x") == RF_EINVAL);
    CHECK(rf_keys_options_parse(&o, "reduce:1,") == RF_EINVAL);
    CHECK(rf_keys_options_parse(&o, "reducex") == RF_EINVAL);
    CHECK(rf_keys_options_parse(&o, "") == RF_EINVAL);
    CHECK(rf_keys_options_parse(&o, NULL) == RF_EINVAL);
    CHECK(o.all); /* untouched on error */

    /* bad input: a parent after its child, times not increasing */
    rf_keys_input in;
    rf_keys_result res;
    double tt[3] = {0, 1, 1};
    memset(&in, 0, sizeof in);
    in.frames = 3;
    in.t = tt;
    CHECK(rf_keys_reduce(&res, &in, NULL) == RF_EINVAL);
    in.frames = 0;
    CHECK(rf_keys_reduce(&res, &in, NULL) == RF_EINVAL);
}

/* One key set for several linear curves (glTF morph weights): every
 * curve within the bound at every frame, the ends and fixed frames kept. */
static void test_reduce_set(void)
{
    enum { N = 200, C = 3 };
    static float v[N * C];
    static uint8_t key[N], fixed[N];
    static double tt[N];
    for (int k = 0; k < N; k++) {
        tt[k] = k / 30.0;
        v[k * C + 0] = (float)(0.5 + 0.5 * sin(2.0 * tt[k]));
        v[k * C + 1] = k < 100 ? 0.0f : 0.8f; /* a step */
        v[k * C + 2] = (float)(0.3 * tt[k] / 6.6);
    }
    fixed[150] = 1;
    long m = rf_keys_reduce_set(key, v, N, C, tt, 0.005, fixed);
    CHECK(m > 4 && m < N / 3);
    CHECK(key[0]);
    CHECK(key[N - 1]);
    CHECK(key[150]);
    CHECK(key[99]);
    CHECK(key[100]);
    double worst = 0;
    for (int a = 0, b = 1; b < N; b++) {
        if (!key[b])
            continue;
        for (int k = a + 1; k < b; k++)
            for (int i = 0; i < C; i++) {
                double u = (tt[k] - tt[a]) / (tt[b] - tt[a]);
                double e = fabs(v[a * C + i] + u * (v[b * C + i] - v[a * C + i]) - v[k * C + i]);
                worst = e > worst ? e : worst;
            }
        a = b;
    }
    CHECK(worst <= 0.005);
    CHECK(rf_keys_reduce_set(key, v, N, C, tt, 0.0005, NULL) > m); /* tighter: more keys */
    tt[5] = tt[4];
    CHECK(rf_keys_reduce_set(key, v, N, C, tt, 0.005, NULL) == RF_EINVAL);
}

/* glTF's bytes of res: 4-byte times (curves keyed at every frame share
 * one accessor), 2-byte rotation components, 4-byte position ones. */
static size_t gltf_bytes(const rf_keys_result *res, int *full)
{
    size_t bytes = 0;
    *full = 0;
    for (int b = 0; b <= NB; b++) {
        const rf_keys_curve *kc = b < NB ? &res->rot[b] : &res->pos;
        size_t value = b < NB ? 8 : 12;
        bytes += kc->count * (value + (kc->count == NF ? 0 : 4));
        *full += kc->count == NF;
    }
    return bytes + (*full ? NF * 4 : 0);
}

/* rf_keys_input.dense on the hard take (LINEAR, rounded to SHORTs): the
 * curves with many keys keyed at every frame, fewer bytes than without,
 * and the FK within 0.9 of the bound (the LINEAR margin) for slerp and
 * nlerp alike. */
static void test_dense(void)
{
    rf_keys_input in;
    rf_keys_result res, plain;
    double mm, deg, mm2, deg2;
    int full, full_plain;
    make_take(1);
    arm_input(&in, NULL);
    in.interp = RF_KEYS_LINEAR;
    in.rot_quantum = 1.0 / 32767.0;
    REQUIRE(rf_keys_reduce(&plain, &in, NULL) == 0);
    in.dense = 1;
    REQUIRE(rf_keys_reduce(&res, &in, NULL) == 0);
    size_t bp = gltf_bytes(&plain, &full_plain), bd = gltf_bytes(&res, &full);
    fk_error(&res, 1, 0, &mm, &deg);
    fk_error(&res, 1, 1, &mm2, &deg2);
    printf("dense: %d curves at every frame, %zu bytes (without: %zu, %d), FK %.3f mm %.3f deg "
           "(slerp %.3f mm %.3f deg)\n",
           full, bd, bp, full_plain, mm, deg, mm2, deg2);
    CHECK(full > 0);
    CHECK(bd < bp);
    CHECK(mm <= 0.9 && mm2 <= 0.9);
    CHECK(deg <= 0.45 && deg2 <= 0.45);
    CHECK_NEAR(mm, res.worst_mm, 0.01);
    rf_keys_result_dispose(&res);
    rf_keys_result_dispose(&plain);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_options);
    RUN(test_reduce_set);
    RUN(test_reduce);
    RUN(test_components);
    RUN(test_dense);
    return TEST_EXIT();
}
