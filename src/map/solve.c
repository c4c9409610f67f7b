/*
 * solve.c - the bone solve (solve.h): swing and twist per bone, hold and
 * interpolation over untracked joints, finger curls from hand states, and
 * the reflecta-2015 calibrated path (its calibration presets and files are
 * calibration.c's; the rest pose is solve_rest.c's).
 *
 * The solve runs bone by bone (parents first) over all samples of a body,
 * not frame by frame: a bone's twist offset against the sensor is
 * calibrated over the whole take, and its gaps are interpolated before its
 * children are posed on it.
 */
#include "reflecta/solve.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"
#include "solve_priv.h"

#define SOLVE_PI ((float)RF_PI)
/* Twist from neighbours: the reference vector's share off the bone axis
 * (sine of its angle to the axis) below which it says nothing, and above
 * which it is fully trusted. */
#define TWIST_SIN_LO 0.17f
#define TWIST_SIN_HI 0.50f
/* A sensor orientation whose axes lie this far off the bone is not used. */
#define SENSOR_MIN_PERP 0.3f
/* Finger curls: time constants of the approach to a hand state's curl. */
#define CURL_TAU_HIGH_S 0.04f
#define CURL_TAU_LOW_S  0.20f
#define CURL_RELAXED    0.25f
/* An inferred target may move its bone's tail at most SPIN_MAX_SPEED (m/s)
 * and turn it at most SPIN_MAX_RATE (rad/s), always allowing SPIN_MIN_STEP
 * between two samples, or it is not used. */
#define SPIN_MAX_SPEED 4.0f
#define SPIN_MAX_RATE  30.0f
#define SPIN_MIN_STEP  0.2f

/* ================================================================== */
/* Small helpers                                                       */
/* ================================================================== */

static float wrap_angle(float a)
{
    float w = fmodf(a + SOLVE_PI, 2.0f * SOLVE_PI);
    if (w < 0.0f)
        w += 2.0f * SOLVE_PI;
    return w - SOLVE_PI;
}

/* Angle turning from onto to about the unit axis (both taken off it). */
static float angle_about(rf_vec3 from, rf_vec3 to, rf_vec3 axis)
{
    return atan2f(rf_vec3_dot(axis, rf_vec3_cross(from, to)), rf_vec3_dot(from, to));
}

/* A unit vector perpendicular to the unit axis. */
static rf_vec3 any_perp(rf_vec3 axis)
{
    rf_vec3 e = fabsf(axis.x) < 0.6f   ? rf_vec3_make(1, 0, 0)
                : fabsf(axis.y) < 0.6f ? rf_vec3_make(0, 1, 0)
                                       : rf_vec3_make(0, 0, 1);
    return rf_vec3_normalize(rf__perp_part(e, axis));
}

static float smoothstep(float lo, float hi, float x)
{
    float t = (x - lo) / (hi - lo);
    t = t < 0.0f ? 0.0f : t > 1.0f ? 1.0f : t;
    return t * t * (3.0f - 2.0f * t);
}

/*
 * Symmetric 4x4 eigen decomposition by cyclic Jacobi rotations: on return
 * d holds the eigenvalues and the columns of v the eigenvectors.
 */
static void jacobi4(double a[4][4], double v[4][4], double d[4])
{
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++)
            v[i][j] = i == j;
    for (int sweep = 0; sweep < 64; sweep++) {
        double off = 0.0;
        for (int p = 0; p < 4; p++)
            for (int q = p + 1; q < 4; q++)
                off += a[p][q] * a[p][q];
        if (off < 1e-30)
            break;
        for (int p = 0; p < 4; p++) {
            for (int q = p + 1; q < 4; q++) {
                if (fabs(a[p][q]) < 1e-300)
                    continue;
                double th = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                double t = (th >= 0.0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < 4; k++) {
                    double kp = a[k][p], kq = a[k][q];
                    a[k][p] = c * kp - s * kq;
                    a[k][q] = s * kp + c * kq;
                }
                for (int k = 0; k < 4; k++) {
                    double pk = a[p][k], qk = a[q][k];
                    a[p][k] = c * pk - s * qk;
                    a[q][k] = s * pk + c * qk;
                }
                for (int k = 0; k < 4; k++) {
                    double kp = v[k][p], kq = v[k][q];
                    v[k][p] = c * kp - s * kq;
                    v[k][q] = s * kp + c * kq;
                }
            }
        }
    }
    for (int i = 0; i < 4; i++)
        d[i] = a[i][i];
}

/*
 * The rotation that best takes the vectors from[i] onto to[i] in the least
 * squares sense (Horn 1987, closed form with unit quaternions): the
 * eigenvector of the largest eigenvalue of Horn's matrix N.
 */
static rf_quat fit_rotation(const rf_vec3 *from, const rf_vec3 *to, size_t n)
{
    double s[3][3] = {{0}}, N[4][4], v[4][4], d[4];
    for (size_t i = 0; i < n; i++) {
        double a[3] = {from[i].x, from[i].y, from[i].z}, b[3] = {to[i].x, to[i].y, to[i].z};
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++)
                s[r][c] += a[r] * b[c];
    }
    double xx = s[0][0], xy = s[0][1], xz = s[0][2], yx = s[1][0], yy = s[1][1], yz = s[1][2];
    double zx = s[2][0], zy = s[2][1], zz = s[2][2];
    double m[4][4] = {{xx + yy + zz, yz - zy, zx - xz, xy - yx},
                      {yz - zy, xx - yy - zz, xy + yx, zx + xz},
                      {zx - xz, xy + yx, -xx + yy - zz, yz + zy},
                      {xy - yx, zx + xz, yz + zy, -xx - yy + zz}};
    memcpy(N, m, sizeof N);
    jacobi4(N, v, d);
    int best = 0;
    for (int i = 1; i < 4; i++)
        if (d[i] > d[best])
            best = i;
    return rf_quat_normalize(
        rf_quat_make((float)v[1][best], (float)v[2][best], (float)v[3][best], (float)v[0][best]));
}

/* ================================================================== */
/* Frames                                                              */
/* ================================================================== */

rf_vec3 rf_solve_map_position(rf_vec3 p, int mirror)
{
    /* Half turn about +Y: (-x, y, -z); a mirror first negates x. */
    return rf_vec3_make(mirror ? p.x : -p.x, p.y, -p.z);
}

rf_quat rf_solve_map_rotation(rf_quat q, int mirror)
{
    /* The reflection x -> -x conjugates a rotation to (x, -y, -z, w); then
     * the half turn about +Y, R = (0, 1, 0, 0), acts on the world: R * q. */
    if (mirror)
        q = rf_quat_make(q.x, -q.y, -q.z, q.w);
    return rf_quat_mul(rf_quat_make(0, 1, 0, 0), q);
}

/* ================================================================== */
/* Finger curls                                                        */
/* ================================================================== */

/* Flexion in degrees per finger (thumb .. little) and phalanx. */
static const float curl_open[5][3] = {{0, 0, 0}, {5, 5, 3}, {5, 5, 3}, {5, 5, 3}, {5, 5, 3}};
static const float curl_closed[5][3] = {
    {25, 35, 40}, {85, 100, 60}, {85, 100, 60}, {85, 100, 60}, {85, 100, 60}};

/* curl[i*10 + side*5 + finger] in 0 (open) .. 1 (closed), per sample. */
static void hand_curls(const rf__body_samples *s, float *curl)
{
    float c[2][5];
    for (int h = 0; h < 2; h++)
        for (int f = 0; f < 5; f++)
            c[h][f] = CURL_RELAXED;
    for (size_t i = 0; i < s->n; i++) {
        float dt = i ? (float)(s->t[i] - s->t[i - 1]) * 1e-6f : 1.0f;
        for (int h = 0; h < 2; h++) {
            int state = s->hand[i][2 * h], high = s->hand[i][2 * h + 1] == RF_CONF_HIGH;
            float a = 1.0f - expf(-dt / (high ? CURL_TAU_HIGH_S : CURL_TAU_LOW_S));
            for (int f = 0; f < 5; f++) {
                float target;
                if (state == RF_HAND_OPEN)
                    target = 0.0f;
                else if (state == RF_HAND_CLOSED)
                    target = 1.0f;
                else if (state == RF_HAND_LASSO)
                    target = (f == 1 || f == 2) ? 0.0f : 1.0f;
                else
                    continue; /* unknown, not tracked: hold */
                c[h][f] += a * (target - c[h][f]);
            }
            for (int f = 0; f < 5; f++)
                curl[i * 10 + (size_t)h * 5 + (size_t)f] = c[h][f];
        }
    }
}

/* ================================================================== */
/* The solve                                                           */
/* ================================================================== */

typedef struct {
    const rf_rig *rig;
    const rf__body_samples *s;
    const rf_solve_options *opt;
    size_t n, bc;
    rf_vec3 restj[RF_MAX_JOINTS];   /* rest position of each input joint */
    rf_vec3 resto[RF_MAX_JOINTS];   /* rest origin of each bone */
    int children[RF_MAX_JOINTS][8]; /* child bones (first 8) */
    int nchildren[RF_MAX_JOINTS];
    rf_vec3 *org;                /* n * bc world origins */
    rf_quat *wrot;               /* n * bc world rotations */
    rf_quat *local;              /* n * bc (the motion's) */
    uint8_t *flags;              /* n * bc (the motion's) */
    uint8_t *valid;              /* n */
    float *phi, *tnb, *conf;     /* n each: sensor angle, neighbour angle, its confidence */
    uint8_t *has_phi;            /* n */
    uint32_t *tracked;           /* n: Kinect joints tracked, one bit each (Kinect takes) */
    uint32_t below[RF_KJ_COUNT]; /* Kinect joints below each joint */
    float *curl;                 /* n * 10 */
    rf_vec3 *root;               /* n root joint positions (filled) */
    float *twist_offset;         /* bc (the motion's) */
} solver;

#define AT(sv, f, b) ((f) * (sv)->bc + (size_t)(b))

/* Interpolates the invalid samples of one bone's local rotations between
 * the valid ones (slerp over time), holds them at the ends, flags them. */
static size_t fill_rotations(solver *sv, int b)
{
    size_t n = sv->n, filled = 0, prev = SIZE_MAX;
    for (size_t f = 0; f <= n; f++) {
        if (f < n && !sv->valid[f])
            continue;
        /* Samples prev+1 .. f-1 are invalid. */
        for (size_t g = prev == SIZE_MAX ? 0 : prev + 1; g < f; g++) {
            rf_quat q;
            if (prev == SIZE_MAX && f == n)
                q = rf_quat_identity();
            else if (prev == SIZE_MAX)
                q = sv->local[AT(sv, f, b)];
            else if (f == n)
                q = sv->local[AT(sv, prev, b)];
            else {
                double span = (double)(sv->s->t[f] - sv->s->t[prev]);
                float u = span > 0 ? (float)((double)(sv->s->t[g] - sv->s->t[prev]) / span) : 0.5f;
                q = rf_quat_slerp(sv->local[AT(sv, prev, b)], sv->local[AT(sv, f, b)], u);
            }
            sv->local[AT(sv, g, b)] = q;
            sv->flags[AT(sv, g, b)] |= RF_JOINT_FILLED | RF__POSE_HELD;
            filled++;
        }
        prev = f;
    }
    return filled;
}

/* Root joint positions, interpolated in time over untracked samples. */
static void fill_root(solver *sv, int joint)
{
    const rf__body_samples *s = sv->s;
    for (int level = 0; level < 3; level++) {
        size_t good = 0;
        for (size_t f = 0; f < sv->n; f++) {
            const rf_joint *j = &s->j[f * s->jc + (size_t)joint];
            sv->valid[f] = level == 2 || rf__joint_ok(j, level);
            sv->root[f] = j->pos;
            good += sv->valid[f];
        }
        if (good)
            break;
    }
    size_t prev = SIZE_MAX;
    for (size_t f = 0; f <= sv->n; f++) {
        if (f < sv->n && !sv->valid[f])
            continue;
        for (size_t g = prev == SIZE_MAX ? 0 : prev + 1; g < f; g++) {
            if (prev == SIZE_MAX)
                sv->root[g] = sv->root[f];
            else if (f == sv->n)
                sv->root[g] = sv->root[prev];
            else {
                double span = (double)(s->t[f] - s->t[prev]);
                float u = span > 0 ? (float)((double)(s->t[g] - s->t[prev]) / span) : 0.5f;
                sv->root[g] = rf_vec3_lerp(sv->root[prev], sv->root[f], u);
            }
            sv->flags[AT(sv, g, 0)] |= RF_JOINT_FILLED;
        }
        prev = f;
    }
}

/*
 * Whether input joint k may drive a bone in sample f: tracked (level 0) or
 * inferred (level 1); at level 0 also an inferred joint with a tracked
 * joint below it, so that tracked ends of a chain stay reachable (*inferred
 * is then set: the caller flags the result and guards it against spins).
 */
static int target_ok(const solver *sv, size_t f, int k, int level, int *inferred)
{
    const rf_joint *j = &sv->s->j[f * sv->s->jc + (size_t)k];
    if (rf__joint_ok(j, level))
        return 1;
    if (level == 0 && sv->rig->kinect && k < RF_KJ_COUNT && j->state == RF_TRACK_INFERRED &&
        (sv->tracked[f] & sv->below[k])) {
        *inferred = 1;
        return 1;
    }
    return 0;
}

/* Whether bone b (length len) turns no faster than a limb can between
 * samples a and f. */
static int turn_plausible(const solver *sv, int b, float len, size_t a, size_t f)
{
    if (a == SIZE_MAX || a >= sv->n)
        return 1;
    float dt = fabsf((float)(sv->s->t[f] - sv->s->t[a])) * 1e-6f;
    float step =
        fmaxf(SPIN_MIN_STEP, fminf(SPIN_MAX_SPEED * dt / fmaxf(len, 0.01f), SPIN_MAX_RATE * dt));
    return rf_quat_angle_between(sv->local[AT(sv, a, b)], sv->local[AT(sv, f, b)]) <= step;
}

/*
 * Samples of bone b driven by inferred joints (valid 2) stay, flagged,
 * only where the bone turns plausibly from the last sample kept and from
 * one of the samples driven by tracked joints (valid 1) around them; the
 * others become gaps (valid 0), so inferred jitter never turns into spins
 * while a fast movement that the tracked joints agree with survives.
 */
static void inferred_filter(solver *sv, int b, float len)
{
    size_t last = SIZE_MAX, prev = SIZE_MAX, next = 0;
    for (size_t f = 0; f < sv->n; f++) {
        if (sv->valid[f] == 1) {
            last = prev = f;
            continue;
        }
        if (sv->valid[f] != 2)
            continue;
        if (next <= f)
            for (next = f + 1; next < sv->n && sv->valid[next] != 1; next++)
                ;
        int around = (prev != SIZE_MAX && turn_plausible(sv, b, len, prev, f)) ||
                     (next < sv->n && turn_plausible(sv, b, len, next, f)) ||
                     (prev == SIZE_MAX && next >= sv->n);
        int ok = turn_plausible(sv, b, len, last, f) && around;
        sv->valid[f] = (uint8_t)ok;
        if (ok) {
            sv->flags[AT(sv, f, b)] |= RF_JOINT_FILLED;
            last = f;
        }
    }
}

static rf_quat parent_rot(const solver *sv, size_t f, int b)
{
    int p = sv->rig->bones[b].parent;
    return p < 0 ? rf_quat_identity() : sv->wrot[AT(sv, f, p)];
}

static const rf_joint *sample_joint(const solver *sv, size_t f, int k)
{
    return &sv->s->j[f * sv->s->jc + (size_t)k];
}

/* Finger bone: a curl about the axis that takes its direction downwards
 * (palms are down in the T-pose). */
static void solve_finger(solver *sv, int b)
{
    const rf_rig_bone *bone = &sv->rig->bones[b];
    rf_vec3 dir = rf_vec3_make(bone->side == RF_RIGHT ? -1.0f : 1.0f, 0, 0);
    if (sv->nchildren[b] > 0)
        dir = rf_vec3_normalize(sv->rig->bones[sv->children[b][0]].offset);
    rf_vec3 axis = rf_vec3_normalize(rf_vec3_cross(dir, rf_vec3_make(0, -1, 0)));
    int f = bone->finger - 1, ph = bone->phalanx < 3 ? bone->phalanx : 2;
    int side = bone->side == RF_RIGHT ? 1 : 0;
    float last = NAN;
    rf_quat q = rf_quat_identity();
    for (size_t i = 0; i < sv->n; i++) {
        float c = sv->curl[i * 10 + (size_t)side * 5 + (size_t)f];
        float deg = curl_open[f][ph] + c * (curl_closed[f][ph] - curl_open[f][ph]);
        if (deg != last) /* curls hold between hand-state changes */
            q = rf_quat_from_axis_angle(axis, deg * SOLVE_PI / 180.0f);
        last = deg;
        sv->local[AT(sv, i, b)] = q;
        sv->valid[i] = 1;
    }
}

/* The reflecta-2015 path: local = inverse(parent world) * (Q_k * C_k). */
static void solve_calibrated(solver *sv, int b, int mirror)
{
    const rf_rig_bone *bone = &sv->rig->bones[b];
    int k = bone->parent < 0 ? bone->joint : bone->orient;
    for (size_t f = 0; f < sv->n; f++) {
        if (k < 0) {
            sv->local[AT(sv, f, b)] = rf_quat_identity();
            sv->valid[f] = 1;
            continue;
        }
        const rf_joint *j = sample_joint(sv, f, k);
        sv->valid[f] = (j->flags & RF_JOINT_HAS_ROT) && j->state >= RF_TRACK_INFERRED;
        if (!sv->valid[f])
            continue;
        /* The calibration follows the data: with mirroring, joint k holds
         * the data of its mirror joint. */
        int src = mirror ? rf_kinect_joint_mirror(k) : k;
        rf_quat a = rf_quat_mul(j->rot, sv->opt->calibration->q[src]);
        sv->local[AT(sv, f, b)] =
            rf_quat_normalize(rf_quat_mul(rf_quat_inverse(parent_rot(sv, f, b)), a));
    }
}

/* Custom takes with orientations: the take's world rotations. */
static int solve_from_rotations(solver *sv, int b)
{
    const rf_rig_bone *bone = &sv->rig->bones[b];
    size_t good = 0;
    for (size_t f = 0; f < sv->n; f++) {
        const rf_joint *j = sample_joint(sv, f, bone->joint);
        sv->valid[f] = (j->flags & RF_JOINT_HAS_ROT) != 0;
        if (!sv->valid[f])
            continue;
        sv->local[AT(sv, f, b)] =
            rf_quat_normalize(rf_quat_mul(rf_quat_inverse(parent_rot(sv, f, b)), j->rot));
        good++;
    }
    return good > 0;
}

/*
 * Several targets: the least-squares rotation of those tracked. With one
 * left, the smallest turn from the last fit that points it right. A root
 * whose own joint is not tracked takes the rotation of the rigid fit of its
 * targets (root_place puts it where they say afterwards).
 */
static size_t solve_fit(solver *sv, int b, const int *tgt, const rf_vec3 *rest, int nt, int level)
{
    const rf_rig_bone *bone = &sv->rig->bones[b];
    rf_vec3 cur[8], rsub[8], abs_pos[8];
    rf_quat last = rf_quat_identity();
    int have_last = 0;
    size_t good = 0;
    for (size_t f = 0; f < sv->n; f++) {
        int root = bone->parent < 0, inferred = 0;
        int origin_ok = !root || rf__joint_ok(sample_joint(sv, f, bone->joint), level);
        rf_vec3 o = sv->org[AT(sv, f, b)];
        int m = 0;
        for (int i = 0; i < nt; i++) {
            const rf_joint *j = sample_joint(sv, f, tgt[i]);
            if (!target_ok(sv, f, tgt[i], level, &inferred))
                continue;
            rsub[m] = rest[i];
            abs_pos[m] = j->pos;
            cur[m] = rf_vec3_sub(j->pos, o);
            m++;
        }
        rf_quat w;
        if (m >= 2 && origin_ok) {
            w = fit_rotation(rsub, cur, (size_t)m);
        } else if (m >= 2 && root) {
            rf_vec3 rc = rf_vec3_mean(rsub, (size_t)m), cc = rf_vec3_mean(abs_pos, (size_t)m);
            for (int i = 0; i < m; i++) {
                rsub[i] = rf_vec3_sub(rsub[i], rc);
                cur[i] = rf_vec3_sub(abs_pos[i], cc);
            }
            w = fit_rotation(rsub, cur, (size_t)m);
        } else if (m == 1 && origin_ok && have_last) {
            w = rf_quat_normalize(
                rf_quat_mul(rf_quat_from_to(rf_quat_rotate(last, rsub[0]), cur[0]), last));
        } else {
            sv->valid[f] = 0;
            continue;
        }
        sv->local[AT(sv, f, b)] =
            rf_quat_normalize(rf_quat_mul(rf_quat_inverse(parent_rot(sv, f, b)), w));
        sv->valid[f] = (uint8_t)(inferred ? 2 : 1);
        last = w;
        have_last = 1;
        good++;
    }
    return good;
}

/* One target: swing onto it, twist from the sensor or the neighbours. */
static size_t solve_swing(solver *sv, int b, int tail, rf_vec3 rest, int level)
{
    const rf_rig_bone *bone = &sv->rig->bones[b];
    const rf_vec3 ez = rf_vec3_make(0, 0, 1);
    rf_vec3 d = rf_vec3_normalize(rest), ref = any_perp(d);
    int has_nb = 0;
    if (bone->twist_a >= 0) {
        /* Zero twist is where the reference lies in the rest pose; a hinge,
         * straight at rest, names the direction it bends to instead. */
        rf_vec3 r0 = rf_vec3_sub(sv->restj[bone->twist_b], sv->restj[bone->twist_a]);
        rf_vec3 rp = rf__perp_part(r0, d), tw = rf__perp_part(bone->twist_dir, d);
        if (rf_vec3_length(rp) > 0.2f * rf_vec3_length(r0)) {
            ref = rf_vec3_normalize(rp);
            has_nb = 1;
        } else if (rf_vec3_length(tw) > 1e-3f) {
            ref = rf_vec3_normalize(tw);
            has_nb = 1;
        }
    }
    int use_sensor = sv->opt->use_orientations && sv->s->any_rot && sv->rig->kinect;
    size_t good = 0;
    for (size_t f = 0; f < sv->n; f++) {
        const rf_joint *jt = sample_joint(sv, f, tail);
        rf_vec3 v = rf_vec3_sub(jt->pos, sv->org[AT(sv, f, b)]);
        int inferred = 0;
        int ok = target_ok(sv, f, tail, level, &inferred) && rf_vec3_length(v) > 1e-4f;
        if (bone->parent < 0)
            ok = ok && rf__joint_ok(sample_joint(sv, f, bone->joint), level);
        sv->valid[f] = (uint8_t)(ok ? (inferred ? 2 : 1) : 0);
        sv->has_phi[f] = 0;
        sv->conf[f] = 0.0f;
        if (!ok)
            continue;
        rf_quat wp = parent_rot(sv, f, b), wpi = rf_quat_inverse(wp);
        rf_quat sw = rf_quat_from_to(d, rf_quat_rotate(wpi, v));
        rf_quat wbi = rf_quat_inverse(rf_quat_mul(wp, sw));
        sv->local[AT(sv, f, b)] = sw;
        good++;
        if (use_sensor && (jt->flags & RF_JOINT_HAS_ROT)) {
            rf_vec3 u = rf__perp_part(rf_quat_rotate(rf_quat_mul(wbi, jt->rot), ez), d);
            if (rf_vec3_length(u) > SENSOR_MIN_PERP) {
                sv->phi[f] = angle_about(ref, u, d);
                sv->has_phi[f] = 1;
            }
        }
        if (has_nb) {
            const rf_joint *ja = sample_joint(sv, f, bone->twist_a);
            const rf_joint *jb = sample_joint(sv, f, bone->twist_b);
            rf_vec3 r = rf_quat_rotate(wbi, rf_vec3_sub(jb->pos, ja->pos));
            rf_vec3 rp = rf__perp_part(r, d);
            float len = rf_vec3_length(r);
            if (rf__joint_ok(ja, 0) && rf__joint_ok(jb, 0) && len > 1e-4f) {
                sv->conf[f] = smoothstep(TWIST_SIN_LO, TWIST_SIN_HI, rf_vec3_length(rp) / len);
                sv->tnb[f] = bone->twist_share * angle_about(ref, rp, d);
            }
        }
    }
    /* The sensor's offset around the bone: against the neighbours where
     * they are confident, else such that the mean twist is zero. */
    float phi0 = 0.0f;
    if (use_sensor) {
        double bx = 0, by = 0, ax = 0, ay = 0;
        size_t both = 0, any = 0;
        for (size_t f = 0; f < sv->n; f++) {
            if (!sv->valid[f] || !sv->has_phi[f])
                continue;
            ax += cos((double)sv->phi[f]);
            ay += sin((double)sv->phi[f]);
            any++;
            if (sv->conf[f] >= 0.5f) {
                double dd = (double)wrap_angle(sv->phi[f] - sv->tnb[f]);
                bx += cos(dd);
                by += sin(dd);
                both++;
            }
        }
        phi0 = both >= 3 ? (float)atan2(by, bx) : any ? (float)atan2(ay, ax) : 0.0f;
        if (sv->opt->twist_offset)
            phi0 = sv->opt->twist_offset[b];
        sv->twist_offset[b] = phi0;
    }
    /*
     * The twist per sample: the sensor's, else the neighbours' blended by
     * their confidence into the held twist. Held means unchanged against
     * the swing from rest, except where the bone points nearly against its
     * rest direction: there that swing is singular (its axis whirls), so
     * the previous rotation is carried over by the smallest turn instead.
     */
    float held = 0.0f;
    for (size_t f = 0; f < sv->n; f++) {
        if (!sv->valid[f])
            continue;
        if (sv->has_phi[f]) {
            held = wrap_angle(sv->phi[f] - phi0);
            break;
        }
        if (sv->conf[f] >= 0.5f) {
            held = sv->tnb[f];
            break;
        }
    }
    rf_quat prev = rf_quat_identity();
    int have_prev = 0;
    for (size_t f = 0; f < sv->n; f++) {
        if (!sv->valid[f])
            continue;
        rf_quat sw = sv->local[AT(sv, f, b)];
        rf_vec3 dl = rf_quat_rotate(sw, d);
        float w = smoothstep(-0.5f, -0.87f, rf_vec3_dot(dl, d));
        if (have_prev && w > 0.0f) {
            rf_quat carried = rf_quat_mul(rf_quat_from_to(rf_quat_rotate(prev, d), dl), prev);
            rf_quat tq = rf_quat_mul(rf_quat_inverse(sw), carried);
            float tr = 2.0f * atan2f(tq.x * d.x + tq.y * d.y + tq.z * d.z, tq.w);
            held = wrap_angle(held + w * wrap_angle(tr - held));
        }
        if (sv->has_phi[f])
            held = wrap_angle(sv->phi[f] - phi0);
        else if (sv->conf[f] > 0.0f)
            held = wrap_angle(held + sv->conf[f] * wrap_angle(sv->tnb[f] - held));
        if (held != 0.0f)
            sv->local[AT(sv, f, b)] =
                rf_quat_normalize(rf_quat_mul(sw, rf_quat_from_axis_angle(d, held)));
        prev = sv->local[AT(sv, f, b)];
        have_prev = 1;
    }
    return good;
}

/* The input joints that position bone b (its tail, then children at
 * joints) and their rest vectors from its origin; returns the count. */
static int bone_targets(const solver *sv, int b, int *tgt, rf_vec3 *rest)
{
    const rf_rig_bone *bone = &sv->rig->bones[b];
    int nt = 0;
    if (bone->tail >= 0)
        tgt[nt++] = bone->tail;
    for (int c = 0; c < sv->nchildren[b] && nt < 8; c++) {
        const rf_rig_bone *cb = &sv->rig->bones[sv->children[b][c]];
        int dup = 0;
        for (int i = 0; i < nt; i++)
            dup |= tgt[i] == cb->joint;
        if (cb->joint >= 0 && !cb->end_site && !dup)
            tgt[nt++] = cb->joint;
    }
    for (int i = 0; i < nt; i++)
        rest[i] = rf_vec3_sub(sv->restj[tgt[i]], sv->resto[b]);
    return nt;
}

/*
 * Samples of bone b that the solve at level 0 left as gaps over inferred
 * joints (nothing tracked below them: a far arm hidden by the body for a
 * second at a side view) are interpolated; the fit may still follow the
 * inferred joints there, within the turn a limb can make. Where the bone
 * aimed at them (level 1) turns plausibly (inferred_filter), the sample is
 * marked RF__POSE_FREE: not held by the fit. The level-0 rotations stay.
 */
#define FREE_SHARE 0.5
static void free_inferred(solver *sv, int b, const int *tgt, const rf_vec3 *rest, int nt, float len)
{
    size_t n = sv->n;
    rf_quat *l0 = malloc(n * sizeof *l0);
    uint8_t *v0 = malloc(n);
    if (!l0 || !v0) {
        free(l0);
        free(v0);
        return;
    }
    size_t gaps = 0;
    for (size_t f = 0; f < n; f++) {
        l0[f] = sv->local[AT(sv, f, b)];
        v0[f] = sv->valid[f];
        gaps += v0[f] == 0;
    }
    float offset = sv->twist_offset[b];
    if (gaps > 0 && (nt == 1 ? solve_swing(sv, b, tgt[0], rest[0], 1)
                             : solve_fit(sv, b, tgt, rest, nt, 1)) > 0) {
        for (size_t f = 0; f < n; f++) {
            uint8_t cand = v0[f] == 0 && sv->valid[f] != 0;
            if (v0[f])
                sv->local[AT(sv, f, b)] = l0[f];
            sv->valid[f] = v0[f] ? 1 : cand ? 2 : 0;
        }
        inferred_filter(sv, b, len);
        /* A gap is freed whole or not at all: held and free samples in
         * turn would make the bone jump between the two. Whole where most
         * of its samples (FREE_SHARE) turn plausibly (the robust loss of the fit takes
         * care of the rest: a spike, a short glitch). */
        for (size_t a = 0; a < n;) {
            if (v0[a]) {
                a++;
                continue;
            }
            size_t e = a, ok = 0;
            for (; e < n && !v0[e]; e++)
                ok += sv->valid[e] != 0;
            for (size_t f = a; (double)ok >= FREE_SHARE * (double)(e - a) && f < e; f++)
                sv->flags[AT(sv, f, b)] |= RF__POSE_FREE;
            a = e;
        }
    }
    sv->twist_offset[b] = offset;
    for (size_t f = 0; f < n; f++) {
        sv->local[AT(sv, f, b)] = l0[f];
        sv->valid[f] = v0[f];
    }
    free(l0);
    free(v0);
}

/* Positions drive the bone: its tail, and children at joints. */
static void solve_positions(solver *sv, int b)
{
    int tgt[8];
    rf_vec3 rest[8];
    int nt = bone_targets(sv, b, tgt, rest);
    if (nt == 0) {
        for (size_t f = 0; f < sv->n; f++) {
            sv->local[AT(sv, f, b)] = rf_quat_identity();
            sv->valid[f] = 1;
        }
        return;
    }
    for (int level = 0; level < 2; level++) {
        size_t good = nt == 1 ? solve_swing(sv, b, tgt[0], rest[0], level)
                              : solve_fit(sv, b, tgt, rest, nt, level);
        if (good) {
            float len = 0.0f;
            for (int i = 0; i < nt; i++)
                len = fmaxf(len, rf_vec3_length(rest[i]));
            inferred_filter(sv, b, len);
            if (level == 0 && sv->rig->kinect)
                free_inferred(sv, b, tgt, rest, nt, len);
            return;
        }
    }
}

/*
 * Where the root joint is not tracked but some of its targets are, the
 * root goes where they put it under its final (fitted or held) rotation,
 * rather than where its own untracked joint was interpolated.
 */
static void root_place(solver *sv)
{
    const rf_rig_bone *bone = &sv->rig->bones[0];
    int tgt[8];
    rf_vec3 rest[8];
    int nt = bone_targets(sv, 0, tgt, rest);
    for (size_t f = 0; f < sv->n && nt > 0; f++) {
        if (rf__joint_ok(sample_joint(sv, f, bone->joint), 0))
            continue;
        rf_vec3 sp = rf_vec3_make(0, 0, 0), sr = sp;
        int m = 0;
        for (int i = 0; i < nt; i++) {
            const rf_joint *j = sample_joint(sv, f, tgt[i]);
            if (!rf__joint_ok(j, 0))
                continue;
            sp = rf_vec3_add(sp, j->pos);
            sr = rf_vec3_add(sr, rest[i]);
            m++;
        }
        if (m == 0)
            continue;
        rf_quat w = sv->local[AT(sv, f, 0)];
        rf_vec3 o = rf_vec3_sub(rf_vec3_scale(sp, 1.0f / (float)m),
                                rf_quat_rotate(w, rf_vec3_scale(sr, 1.0f / (float)m)));
        sv->root[f] = o;
        sv->org[AT(sv, f, 0)] = o;
    }
}

static int solver_alloc(solver *sv, size_t n, size_t bc)
{
    sv->n = n;
    sv->bc = bc;
    sv->org = malloc(n * bc * sizeof *sv->org);
    sv->wrot = malloc(n * bc * sizeof *sv->wrot);
    sv->valid = malloc(n);
    sv->has_phi = malloc(n);
    sv->phi = malloc(n * sizeof *sv->phi);
    sv->tnb = malloc(n * sizeof *sv->tnb);
    sv->conf = malloc(n * sizeof *sv->conf);
    sv->curl = malloc(n * 10 * sizeof *sv->curl);
    sv->tracked = malloc(n * sizeof *sv->tracked);
    sv->root = malloc(n * sizeof *sv->root);
    if (!sv->org || !sv->wrot || !sv->valid || !sv->has_phi || !sv->phi || !sv->tnb || !sv->conf ||
        !sv->curl || !sv->root || !sv->tracked)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the solve (%zu samples)", n);
    return 0;
}

static void solver_free(solver *sv)
{
    free(sv->org);
    free(sv->wrot);
    free(sv->valid);
    free(sv->has_phi);
    free(sv->phi);
    free(sv->tnb);
    free(sv->conf);
    free(sv->curl);
    free(sv->tracked);
    free(sv->root);
}

void rf_solve_options_init(rf_solve_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->use_orientations = 1;
}

void rf_motion_dispose(rf_motion *m)
{
    if (!m)
        return;
    free(m->t_us);
    free(m->root);
    free(m->local);
    free(m->flags);
    memset(m, 0, sizeof *m);
}

/* rf_rig_init, from a copy made once per thread (the live solve asks for
 * the same rig every frame, and building one names every bone). */
static int rig_builtin(rf_rig *rig, const char *name)
{
    static _Thread_local rf_rig cache[4];
    static _Thread_local int cached;
    for (int i = 0; i < cached; i++)
        if (strcmp(cache[i].name, name) == 0) {
            *rig = cache[i];
            return 0;
        }
    int err = rf_rig_init(rig, name);
    if (err == 0 && cached < 4)
        cache[cached++] = *rig;
    return err;
}

/*
 * Weights of a captured joint in the fit: by tracking state, and less
 * where a filter bridged it. An inferred joint counts across the sensor's ray (FIT_W_INFERRED) and
 * only as a bound along it (FIT_RAY_INFERRED of that weight behind it):
 * Kinect reports a joint the body hides where it projects, near the depth
 * of what hides it, so in front of where it is. Measured on the synthetic
 * side views (bench/solve, RESULTS.md); a larger weight starts to cost
 * on the shared captures, whose inferred feet are off across the ray too.
 */
#define FIT_W_TRACKED    1.0f
#define FIT_W_INFERRED   0.3f
#define FIT_RAY_INFERRED 0.0f
#define FIT_W_FILLED     0.25f
#define FIT_ITERATIONS   2
/* The live solve refines only its newest sample, in one pass and warm from
 * the last output: four iterations there. On the synthetic side views and
 * two-performer takes (bench/solve, solve_score --live --filter none)
 * that lowers the live true error by 0.1 to 0.3 cm (cmu_02_01 at 90
 * degrees 2.42 to 2.14 cm, two performers at 45 degrees 1.60 to 1.44);
 * the shared captures move by 0.01; about 12 us a frame more. */
#define FIT_ITERATIONS_LIVE 4
#define FIT_HIDDEN_GAP_M    0.03f
#define FIT_HIDDEN_RAD_M    0.15f
#define FIT_HIDDEN_BACK_M   0.05f
/* The previous sample's fit is a candidate start up to this gap. */
#define FIT_WARM_GAP_US 200000

/* The second and later passes of the whole-take fit (FIT_PASSES in all):
 * each sample is refit with its neighbours' mean from the pass before as
 * the temporal reference (and the warm start where it fits), instead of
 * the previous sample alone. The first pass runs forward in time, so a
 * bone the joints leave open (a hidden leg's depth) followed the past
 * only; this lets the next samples count as much. On the synthetic-truth
 * takes (bench/solve) two passes lower the true error of every side view
 * and two-performer take by 0.02 to 0.1 cm; the live solve has no future
 * and keeps one. */
#define FIT_PASSES 3

/*
 * Bone-length excursions. Kinect's bone lengths wander about the
 * performer's: on the shared captures a bone's RMS about its median is 1.3
 * to 3 times its robust spread (bench/solve/README.md: a forearm 3 to 6 cm
 * longer while it points at the sensor), and adjacent bones' deviations
 * are mostly uncorrelated (`solve_truth model`), so the joint and what
 * hangs below it are displaced together along the bone. A rig of constant
 * lengths that follows such joints turns its bones to reach them: the pose
 * goes wrong to follow a length it cannot have. So before the fit, every
 * target below a bone whose two joints are Tracked is moved back along
 * that bone by FIT_LEN_GAIN of its deviation from the rest length beyond
 * FIT_LEN_DEAD_M, its subtree with it: the fit compares the joints' shape
 * more than their lengths. Only part of the deviation: the shared
 * captures are scored against those very joints (issue 13's measure), and
 * each tenth of the gain costs them up to 0.01 cm mean. On the synthetic
 * truth (bench/solve, 7-capture noise, CMU and procedural at 0, 45, 90
 * degrees) the default export's true error falls by 0.06 to 0.22 cm (the
 * whole deviation gains two to three times that at 0 and 45 degrees, but
 * costs up to +0.6 cm against the captures; 0.4 of it put the live path
 * 1.8 mm behind the whole take's on Ges01, test_solve_live's bound);
 * Ges05, the capture nearest its target, goes from 1.14 to 1.16 cm (solve
 * alone; the target is 1.2).
 * Joints that move alone (two adjacent bones anti-correlated: ShoulderLeft
 * and HipRight on the captures), handled apart, did worse on the truth.
 */
#define FIT_LEN_GAIN   0.3f
#define FIT_LEN_DEAD_M 0.01f
/* A longer deviation is a wrong joint, not a length (the captures'
 * excursions peak at 3 to 8 cm, `solve_truth model`; test_solve's elbow
 * 30 cm off): the robust loss takes it, its subtree is not moved. */
#define FIT_LEN_MAX_M 0.15f

typedef struct {
    float len[RF_KJ_COUNT]; /* rest length of the bone ending at joint k; 0: none */
    int order[RF_KJ_COUNT]; /* parents first */
} fit_lengths;

/* Rest lengths and the order. */
static void fit_lengths_init(fit_lengths *fl, const rf_vec3 *rest)
{
    memset(fl, 0, sizeof *fl);
    int m = 0, done[RF_KJ_COUNT] = {0};
    while (m < RF_KJ_COUNT)
        for (int k = 0; k < RF_KJ_COUNT; k++) {
            int p = rf_kinect_joint_parent(k);
            if (!done[k] && (p < 0 || done[p])) {
                done[k] = 1;
                fl->order[m++] = k;
            }
        }
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        int p = rf_kinect_joint_parent(k);
        if (p >= 0)
            fl->len[k] = rf_vec3_distance(rest[k], rest[p]);
    }
}

/* Sample j's targets moved back toward the rest lengths (FIT_LEN_GAIN). */
static void fit_lengths_apply(const fit_lengths *fl, const rf_joint *j, rf_vec3 *target)
{
    rf_vec3 shift[RF_KJ_COUNT];
    for (int m = 0; m < RF_KJ_COUNT; m++) {
        int k = fl->order[m], p = rf_kinect_joint_parent(k);
        shift[k] = p < 0 ? rf_vec3_make(0, 0, 0) : shift[p];
        if (p < 0 || !(fl->len[k] > 0.0f) || j[k].state != RF_TRACK_TRACKED ||
            j[p].state != RF_TRACK_TRACKED || ((j[k].flags | j[p].flags) & RF_JOINT_FILLED))
            continue;
        rf_vec3 v = rf_vec3_sub(j[k].pos, j[p].pos);
        float l = rf_vec3_length(v), e = l - fl->len[k], a = fabsf(e) - FIT_LEN_DEAD_M;
        if (!(l > 1e-4f) || !(a > 0.0f) || fabsf(e) > FIT_LEN_MAX_M)
            continue;
        shift[k] = rf_vec3_sub(shift[k], rf_vec3_scale(v, copysignf(a, e) * FIT_LEN_GAIN / l));
    }
    for (int k = 0; k < RF_KJ_COUNT; k++)
        target[k] = rf_vec3_add(target[k], shift[k]);
}

/* The fit's targets and weights for sample j (FIT_W_*). */
static void fit_targets(const rf_joint *j, rf_vec3 *target, float *weight, float *share)
{
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        target[k] = j[k].pos;
        share[k] = j[k].state == RF_TRACK_INFERRED ? FIT_RAY_INFERRED : 1.0f;
        weight[k] = j[k].state == RF_TRACK_TRACKED    ? FIT_W_TRACKED
                    : j[k].state == RF_TRACK_INFERRED ? FIT_W_INFERRED
                                                      : 0.0f;
        if (j[k].flags & RF_JOINT_FILLED)
            weight[k] *= FIT_W_FILLED;
    }
    /* An inferred joint behind the torso (a Tracked torso joint nearer the
     * sensor by FIT_HIDDEN_GAP_M, within FIT_HIDDEN_RAD_M of its ray) is
     * hidden by it: it lies behind the torso, and the sensor reports it
     * nearer, at the depth of what hides it. Its bound along the ray moves
     * FIT_HIDDEN_BACK_M back. On the synthetic side views (bench/solve)
     * 0.05 to 0.25 cm lower true error at 90 degrees, up to 0.19 at 45,
     * frontal within 0.01 (3 cm back: about half of that; 8 cm: worse on
     * cmu_02_01). */
    static const int torso[] = {RF_KJ_SPINE_BASE,    RF_KJ_SPINE_MID,      RF_KJ_SPINE_SHOULDER,
                                RF_KJ_SHOULDER_LEFT, RF_KJ_SHOULDER_RIGHT, RF_KJ_HIP_LEFT,
                                RF_KJ_HIP_RIGHT};
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        float l = rf_vec3_length(j[k].pos);
        if (j[k].state != RF_TRACK_INFERRED || !(l > 1e-3f))
            continue;
        rf_vec3 u = rf_vec3_scale(j[k].pos, 1.0f / l);
        int hid = 0;
        for (size_t c = 0; c < sizeof torso / sizeof *torso && !hid; c++) {
            const rf_joint *o = &j[torso[c]];
            if (torso[c] == k || o->state != RF_TRACK_TRACKED)
                continue;
            float along = rf_vec3_dot(o->pos, u);
            rf_vec3 off = rf_vec3_sub(o->pos, rf_vec3_scale(u, along));
            hid = along < l - FIT_HIDDEN_GAP_M && rf_vec3_length(off) < FIT_HIDDEN_RAD_M;
        }
        if (hid)
            target[k] = rf_vec3_add(target[k], rf_vec3_scale(u, FIT_HIDDEN_BACK_M));
    }
}

/* The later passes over the whole take (FIT_PASSES). */
static void fit_smooth(rf_motion *m, const rf__body_samples *s, const rf__fit_model *fm,
                       const fit_lengths *fl)
{
    size_t n = m->count, bc = m->rig.count;
    if (n < 3)
        return;
    rf_quat *l1 = malloc(n * bc * sizeof *l1);
    rf_vec3 *r1 = malloc(n * sizeof *r1);
    for (int pass = 1; l1 && r1 && pass < FIT_PASSES; pass++) {
        memcpy(l1, m->local, n * bc * sizeof *l1);
        memcpy(r1, m->root, n * sizeof *r1);
        for (size_t f = 1; f + 1 < n; f++) {
            if (s->t[f] - s->t[f - 1] > FIT_WARM_GAP_US || s->t[f + 1] - s->t[f] > FIT_WARM_GAP_US)
                continue;
            rf_vec3 target[RF_KJ_COUNT];
            float weight[RF_KJ_COUNT], share[RF_KJ_COUNT];
            fit_targets(&s->j[f * s->jc], target, weight, share);
            fit_lengths_apply(fl, &s->j[f * s->jc], target);
            rf_pose pose, mid;
            rf_motion_pose(m, f, &pose);
            mid = pose;
            mid.root = rf_vec3_lerp(r1[f - 1], r1[f + 1], 0.5f);
            for (size_t b = 0; b < bc; b++)
                mid.local[b] = rf_quat_slerp(l1[(f - 1) * bc + b], l1[(f + 1) * bc + b], 0.5f);
            rf__fit_pose(fm, &pose, target, weight, share, FIT_ITERATIONS, &mid);
            m->root[f] = pose.root;
            memcpy(m->local + f * bc, pose.local, bc * sizeof *pose.local);
        }
    }
    free(l1);
    free(r1);
}

/* The direction-based poses of samples fit_from.. refined by the fit;
 * the whole take (fit_from 0) in FIT_PASSES passes. */
static void fit_samples(rf_motion *m, const rf__body_samples *s, size_t fit_from,
                        const rf_pose *prev)
{
    rf_pose last;
    int have_last = prev != NULL;
    if (prev)
        last = *prev;
    rf__fit_model fm;
    if (!rf__fit_init(&fm, &m->rig))
        return;
    size_t bc = m->rig.count;
    fit_lengths fl;
    fit_lengths_init(&fl, m->rest);
    for (size_t f = fit_from; f < m->count; f++) {
        rf_vec3 target[RF_KJ_COUNT];
        float weight[RF_KJ_COUNT], share[RF_KJ_COUNT];
        fit_targets(&s->j[f * s->jc], target, weight, share);
        fit_lengths_apply(&fl, &s->j[f * s->jc], target);
        rf_pose pose;
        rf_motion_pose(m, f, &pose);
        int warm = have_last && f > 0 && s->t[f] - s->t[f - 1] <= FIT_WARM_GAP_US;
        rf__fit_pose(&fm, &pose, target, weight, share,
                     fit_from > 0 ? FIT_ITERATIONS_LIVE : FIT_ITERATIONS, warm ? &last : NULL);
        last = pose;
        have_last = 1;
        m->root[f] = pose.root;
        memcpy(m->local + f * bc, pose.local, bc * sizeof *pose.local);
    }
    if (fit_from == 0)
        fit_smooth(m, s, &fm, &fl);
}

int rf_solve_body(rf_motion *out, const rf_take *take, uint64_t body_id, const char *rig_name,
                  const rf_solve_options *opt)
{
    return rf__solve_body(out, take, body_id, rig_name, opt, 0, NULL);
}

int rf__solve_body(rf_motion *out, const rf_take *take, uint64_t body_id, const char *rig_name,
                   const rf_solve_options *opt, size_t fit_from, const rf_pose *prev)
{
    rf_solve_options defaults;
    rf__body_samples s;
    solver sv;
    rf_motion m;
    int err;
    int kinect = take->meta.joint_set == RF_JOINTS_KINECT2;
    if (!opt) {
        rf_solve_options_init(&defaults);
        opt = &defaults;
    }
    memset(&m, 0, sizeof m);
    memset(&sv, 0, sizeof sv);
    if (!kinect && rig_name && strcmp(rig_name, "custom") != 0)
        return rf_error_set(RF_EINVAL, NULL, 0, 0,
                            "rig '%s' needs a Kinect take; this take has its own hierarchy "
                            "(leave the rig unset to keep it)",
                            rig_name);
    if (!kinect && opt->mirror)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "mirroring needs a Kinect take");
    if (!kinect && opt->calibration)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "a calibration needs a Kinect take");
    if ((err = rf__samples_collect(&s, take, body_id, opt->mirror)) < 0)
        return err;
    if (opt->calibration && !s.any_rot) {
        err = rf_error_set(RF_EINVAL, NULL, 0, 0,
                           "the calibrated (reflecta-2015) path needs joint orientations; "
                           "this take has positions only");
        goto done;
    }
    if (kinect) {
        if ((err = rig_builtin(&m.rig, rig_name ? rig_name : "kinect")) < 0)
            goto done;
        if (opt->rest) {
            memcpy(m.rest, opt->rest, sizeof m.rest);
            m.scale = opt->rest_scale > 0.0f ? opt->rest_scale : 1.0f;
        } else if ((err = rf__rest_from_samples(m.rest, &m.scale, &s)) < 0) {
            goto done;
        }
        rf_rig_fit(&m.rig, m.rest, m.scale);
        for (int k = 0; k < RF_KJ_COUNT; k++)
            sv.restj[k] = m.rest[k];
    } else {
        if ((err = rf_rig_from_meta(&m.rig, &take->meta)) < 0)
            goto done;
        m.scale = 1.0f;
    }
    m.body_id = body_id;
    size_t n = s.n, bc = m.rig.count;
    m.count = n;
    m.t_us = malloc(n * sizeof *m.t_us);
    m.root = malloc(n * sizeof *m.root);
    m.local = malloc(n * bc * sizeof *m.local);
    m.flags = calloc(n * bc, 1);
    if (!m.t_us || !m.root || !m.local || !m.flags) {
        err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for %zu poses", n);
        goto done;
    }
    if ((err = solver_alloc(&sv, n, bc)) < 0)
        goto done;
    memcpy(m.t_us, s.t, n * sizeof *m.t_us);
    sv.rig = &m.rig;
    sv.s = &s;
    sv.opt = opt;
    sv.local = m.local;
    sv.flags = m.flags;
    sv.twist_offset = m.twist_offset;
    rf_rig_rest_positions(&m.rig, sv.resto);
    for (size_t b = 0; b < bc; b++) {
        int p = m.rig.bones[b].parent;
        if (!kinect && m.rig.bones[b].joint >= 0)
            sv.restj[m.rig.bones[b].joint] = sv.resto[b];
        if (p >= 0 && sv.nchildren[p] < 8)
            sv.children[p][sv.nchildren[p]++] = (int)b;
    }
    hand_curls(&s, sv.curl);
    for (size_t f = 0; f < n; f++) {
        sv.tracked[f] = 0;
        for (int k = 0; kinect && k < RF_KJ_COUNT; k++)
            if (s.j[f * s.jc + (size_t)k].state == RF_TRACK_TRACKED)
                sv.tracked[f] |= 1u << k;
    }
    for (int j = 0; kinect && j < RF_KJ_COUNT; j++)
        for (int a = rf_kinect_joint_parent(j); a >= 0; a = rf_kinect_joint_parent(a))
            sv.below[a] |= 1u << j;
    fill_root(&sv, m.rig.bones[0].joint);

    for (size_t b = 0; b < bc; b++) {
        const rf_rig_bone *bone = &m.rig.bones[b];
        int p = bone->parent;
        for (size_t f = 0; f < n; f++)
            sv.org[AT(&sv, f, b)] =
                p < 0 ? sv.root[f]
                      : rf_vec3_add(sv.org[AT(&sv, f, p)],
                                    rf_quat_rotate(sv.wrot[AT(&sv, f, p)], bone->offset));
        if (bone->end_site) {
            for (size_t f = 0; f < n; f++) {
                sv.local[AT(&sv, f, b)] = rf_quat_identity();
                sv.wrot[AT(&sv, f, b)] = sv.wrot[AT(&sv, f, p)];
            }
            continue;
        }
        if (bone->finger)
            solve_finger(&sv, (int)b);
        else if (opt->calibration)
            solve_calibrated(&sv, (int)b, opt->mirror);
        else if (kinect || !solve_from_rotations(&sv, (int)b))
            solve_positions(&sv, (int)b);
        m.filled += fill_rotations(&sv, (int)b);
        if (b == 0 && !opt->calibration && kinect)
            root_place(&sv);
        for (size_t f = 0; f < n; f++)
            sv.wrot[AT(&sv, f, b)] = p < 0 ? sv.local[AT(&sv, f, b)]
                                           : rf_quat_normalize(rf_quat_mul(
                                                 sv.wrot[AT(&sv, f, p)], sv.local[AT(&sv, f, b)]));
    }
    for (size_t f = 0; f < n; f++)
        m.root[f] = rf_vec3_sub(sv.root[f], m.rig.bones[0].offset);
    if (kinect && !opt->calibration)
        fit_samples(&m, &s, fit_from, prev);
    for (size_t i = 0; i < n * bc; i++)
        m.flags[i] &= (uint8_t) ~(RF__POSE_HELD | RF__POSE_FREE);
    *out = m;
done:
    solver_free(&sv);
    rf__samples_free(&s);
    if (err < 0) /* on success *out owns m's arrays */
        rf_motion_dispose(&m);
    return err;
}

void rf_motion_pose(const rf_motion *m, size_t i, rf_pose *out)
{
    rf_pose_rest(out);
    if (i >= m->count)
        return;
    out->root = m->root[i];
    memcpy(out->local, m->local + i * m->rig.count, m->rig.count * sizeof *out->local);
    memcpy(out->flags, m->flags + i * m->rig.count, m->rig.count);
}

void rf_motion_sample(const rf_motion *m, int64_t t_us, int64_t gap_us, rf_pose *out)
{
    size_t bc = m->rig.count;
    if (m->count == 0) {
        rf_pose_rest(out);
        return;
    }
    if (t_us <= m->t_us[0] || t_us >= m->t_us[m->count - 1]) {
        size_t i = t_us <= m->t_us[0] ? 0 : m->count - 1;
        rf_motion_pose(m, i, out);
        if (t_us != m->t_us[i])
            memset(out->flags, RF_JOINT_FILLED, bc);
        return;
    }
    /* The last sample at or before t_us. */
    size_t lo = 0, hi = m->count - 1;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (m->t_us[mid] <= t_us)
            lo = mid;
        else
            hi = mid;
    }
    int64_t span = m->t_us[hi] - m->t_us[lo];
    float u = span > 0 ? (float)((double)(t_us - m->t_us[lo]) / (double)span) : 0.0f;
    rf_pose_rest(out);
    out->root = rf_vec3_lerp(m->root[lo], m->root[hi], u);
    for (size_t b = 0; b < bc; b++) {
        out->local[b] = rf_quat_slerp(m->local[lo * bc + b], m->local[hi * bc + b], u);
        out->flags[b] = (uint8_t)(m->flags[lo * bc + b] | m->flags[hi * bc + b]);
        if (span > gap_us && u > 0.0f)
            out->flags[b] |= RF_JOINT_FILLED;
    }
}
