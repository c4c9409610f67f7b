/*
 * truth.c - solve_truth: synthetic-truth Kinect takes for measuring the
 * solve (issue 13). From mocap truth (a CMU BVH, or the procedural motion of
 * truth_motion.c), reduced to the 25 Kinect joints by bench/filters'
 * synth.c, it makes what a Kinect v2 would report from a chosen camera
 * angle:
 *   - the bone lengths vary per frame as measured on real captures (AR(1)
 *     per bone: the measured spread beyond the white noise, the measured
 *     lag-one correlation);
 *   - joints the body hides from the camera (a ray test against capsules
 *     around the torso, head and limbs of every performer) become Inferred
 *     and are displaced toward the occluder, with a slowly wandering bias;
 *   - then synth.c's noise: the measured white noise per joint and axis,
 *     Inferred episodes and dropped frames at the measured rates, and the
 *     stated spikes and NotTracked gaps.
 * It writes the take (any take format; .mocap for two performers) and the
 * truth: the clean joints, every frame at 30 fps, every joint Tracked.
 */
#include "truth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/kinect.h"

#define TOOL "solve_truth"
/* Stated (the shared captures are frontal and cannot show them). */
#define HIDE_PULL   0.35 /* share of the depth gap to the occluder a hidden joint moves */
#define HIDE_BIAS   0.03 /* metres RMS, AR(1) wander of a hidden joint */
#define HIDE_RHO    0.97
#define HIDE_MARGIN 0.04 /* an occluder must be this far in front of the joint */
/* Bone-length excursions (stated shape, measured size): Kinect's bone
 * lengths have tails the robust spread leaves out (a forearm that measures
 * 3 to 6 cm longer while it points at the sensor, shoulders that drop with
 * a raised arm): the RMS of the length about its median, spikes left out
 * (TAIL_MAX), is 1.3 to 3 times the robust spread on the shared captures
 * (`solve_truth model`). Each bone gets episodes: raised-cosine bumps of
 * EXC_FRAMES frames, in EXC_SHARE of the frames, random sign, whose size
 * makes up the variance between the two. Without them the plain fit of
 * issue 13 (solve_score --plain) stayed within 0.49 to 0.57 cm mean of the
 * synthetic takes' Tracked joints against 0.51 to 0.82 on the captures. */
#define TAIL_MAX   0.10 /* metres: a longer deviation is a spike (synth.c makes those) */
#define EXC_SHARE  0.10
#define EXC_FRAMES 30
/* With --alone, a joint whose two bones' lengths anti-correlate at least
 * this much on the captures is displaced itself (bone_model.alone), not
 * its subtree. On the 7 shared captures: ShoulderLeft (SpineShoulder-ShoulderLeft against
 * ShoulderLeft-ElbowLeft, -0.53) and HipRight (SpineBase-HipRight against
 * HipRight-KneeRight, -0.37); the elbows' pairs are -0.11 and -0.05, the
 * knees' +0.40 and +0.11, the rest -0.24 to +0.42 (`solve_truth model`). */
#define ALONE_MIN_R  -0.25
#define MAX_PERFORM  2
#define BODY_ID_BASE 72057594037928000ull

/* ==== bone-length variation, measured ==== */

static uint64_t rng = 0x2545f4914f6cdd1dull;

static double urand(void)
{
    uint64_t z = (rng += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return ((double)(z >> 11) + 0.5) / 9007199254740992.0;
}

static double grand(void)
{
    return sqrt(-2.0 * log(urand())) * cos(2.0 * RF_PI * urand());
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median_of(double *v, size_t n)
{
    if (!n)
        return 0.0;
    qsort(v, n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void bone_measure(bone_model *bm, const noise_model *nm, char **csv, int ncsv)
{
    double dev_sum2[NJ] = {0}, lag_sum[NJ] = {0}, lag_sq[NJ] = {0}, tail_sum2[NJ] = {0};
    double adj_xy[NJ] = {0}, adj_xx[NJ] = {0}, adj_yy[NJ] = {0};
    size_t lag_n[NJ] = {0}, tail_n[NJ] = {0}, adj_n[NJ] = {0};
    double *devs[NJ];
    size_t ndev[NJ] = {0}, cap = 0;
    memset(bm, 0, sizeof *bm);
    rf_take *takes = calloc((size_t)(ncsv > 0 ? ncsv : 1), sizeof *takes);
    int *ok = calloc((size_t)(ncsv > 0 ? ncsv : 1), sizeof *ok);
    for (int f = 0; f < ncsv; f++) {
        ok[f] = rf_take_read_file(&takes[f], csv[f], RF_FMT_UNKNOWN) == 0;
        if (ok[f])
            cap += takes[f].count;
    }
    for (int k = 0; k < NJ; k++)
        devs[k] = malloc((cap ? cap : 1) * sizeof(double));
    for (int f = 0; f < ncsv; f++) {
        if (!ok[f])
            continue;
        const rf_take *t = &takes[f];
        double *len = malloc((t->count ? t->count : 1) * sizeof *len);
        double *tmp = malloc((t->count ? t->count : 1) * sizeof *tmp);
        double *dev = malloc((t->count ? t->count : 1) * NJ * sizeof *dev);
        for (size_t i = 0; i < t->count * NJ; i++)
            dev[i] = NAN;
        for (int k = 1; k < NJ; k++) {
            int p = rf_kinect_joint_parent(k);
            size_t m = 0;
            for (size_t i = 0; i < t->count; i++) {
                len[i] = NAN;
                if (!t->frames[i].body_count)
                    continue;
                const rf_joint *j = t->frames[i].bodies[0].joints;
                if (j[k].state != RF_TRACK_TRACKED || j[p].state != RF_TRACK_TRACKED)
                    continue;
                len[i] = rf_vec3_distance(j[k].pos, j[p].pos);
                tmp[m++] = len[i];
            }
            if (m < 20)
                continue;
            double med = median_of(tmp, m);
            for (size_t i = 0; i < t->count; i++) {
                if (isnan(len[i]))
                    continue;
                double e = len[i] - med;
                dev[i * NJ + (size_t)k] = e;
                devs[k][ndev[k]++] = e;
                dev_sum2[k] += e * e;
                if (fabs(e) < TAIL_MAX) {
                    tail_sum2[k] += e * e;
                    tail_n[k]++;
                }
                if (i + 1 < t->count && !isnan(len[i + 1])) {
                    double dt = (double)(t->frames[i + 1].t_us - t->frames[i].t_us) / 1e6;
                    if (fabs(dt - 1.0 / FPS) < 0.25 / FPS) {
                        lag_sum[k] += e * (len[i + 1] - med);
                        lag_sq[k] += e * e;
                        lag_n[k]++;
                    }
                }
            }
        }
        /* Adjacent bones: a spike (TAIL_MAX) on either is left out. */
        for (int k = 1; k < NJ; k++) {
            int p = rf_kinect_joint_parent(k);
            if (rf_kinect_joint_parent(p) < 0)
                continue;
            for (size_t i = 0; i < t->count; i++) {
                double x = dev[i * NJ + (size_t)p], y = dev[i * NJ + (size_t)k];
                if (isnan(x) || isnan(y) || fabs(x) >= TAIL_MAX || fabs(y) >= TAIL_MAX)
                    continue;
                adj_xy[k] += x * y;
                adj_xx[k] += x * x;
                adj_yy[k] += y * y;
                adj_n[k]++;
            }
        }
        free(dev);
        free(len);
        free(tmp);
        rf_take_dispose(&takes[f]);
    }
    for (int k = 1; k < NJ; k++) {
        int p = rf_kinect_joint_parent(k);
        bm->samples[k] = ndev[k];
        if (ndev[k] < 20) {
            bm->raw_sd[k] = bm->sd[k] = 0.01;
            bm->rho[k] = 0.9;
            continue;
        }
        double *a = malloc(ndev[k] * sizeof *a);
        for (size_t i = 0; i < ndev[k]; i++)
            a[i] = fabs(devs[k][i]);
        double robust = 1.4826 * median_of(a, ndev[k]);
        free(a);
        /* The white noise of the two ends, seen along the bone. */
        double white = 0.0;
        for (int ax = 0; ax < 3; ax++)
            white +=
                (nm->white[k][ax] * nm->white[k][ax] + nm->white[p][ax] * nm->white[p][ax]) / 3.0;
        bm->raw_sd[k] = robust;
        bm->rms[k] = tail_n[k] ? sqrt(tail_sum2[k] / (double)tail_n[k]) : robust;
        /* The excursions' peak: EXC_SHARE of the frames in a raised-cosine
         * bump (mean square 3/8 of the peak's) carry the variance between
         * the RMS and the robust spread. */
        double excess = bm->rms[k] * bm->rms[k] - robust * robust;
        bm->exc[k] = excess > 0 ? sqrt(excess / (EXC_SHARE * 0.375)) : 0.0;
        double v = robust * robust - white;
        bm->sd[k] = v > 0 ? sqrt(v) : 0.0;
        double var = dev_sum2[k] / (double)ndev[k];
        double rho =
            lag_n[k] && var > white ? (lag_sum[k] / (double)lag_n[k]) / (var - white) : 0.9;
        bm->rho[k] = rho < 0.0 ? 0.0 : rho > 0.995 ? 0.995 : rho;
    }
    for (int k = 1; k < NJ; k++)
        bm->adj[k] = adj_n[k] >= 20 && adj_xx[k] > 0 && adj_yy[k] > 0
                         ? adj_xy[k] / sqrt(adj_xx[k] * adj_yy[k])
                         : 0.0;
    /* The joint alone: where joint k's two bones (its own and its one
     * child's) anti-correlate (ALONE_MIN_R), the joint itself is what
     * moves. All of its own bone's variation then moves it alone (a
     * smaller share gave the synthetic takes no anti-correlation to
     * speak of: -0.27 at ShoulderLeft with half of it, -0.28 with all,
     * against -0.53 measured; the child's own variation dilutes it). */
    for (int k = 1; k < NJ; k++) {
        int child = -1, nc = 0;
        for (int c = 1; c < NJ; c++)
            if (rf_kinect_joint_parent(c) == k)
                child = c, nc++;
        bm->alone[k] = nc == 1 && bm->adj[child] < ALONE_MIN_R ? 1.0 : 0.0;
    }
    for (int k = 0; k < NJ; k++)
        free(devs[k]);
    free(takes);
    free(ok);
}

/* ==== scene ==== */

typedef struct {
    int view;       /* degrees */
    int variant;    /* 0 stand, 1 seated, 2 two */
    double seconds; /* 0: all */
    const char *second;
    uint64_t seed;
    int keep_rot;
    int clean; /* the truth itself: no noise, lengths kept, nothing hidden */
    int alone; /* joints whose two bones anti-correlate move alone (ALONE_MIN_R) */
} make_opts;

/* The take of tr as it is: every frame, every joint Tracked. */
static void clean_make(noisy *nz, const truth *tr)
{
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    meta.nominal_fps = (float)FPS;
    rf_take_init(&nz->take, &meta);
    nz->src = malloc(tr->n * sizeof *nz->src);
    nz->state = NULL;
    nz->spike = NULL;
    nz->spikes = nz->gaps = nz->inferred = 0;
    rf_frame fr;
    rf_frame_init(&fr, NJ);
    for (size_t i = 0; i < tr->n; i++) {
        rf_frame_clear(&fr);
        fr.t_us = (int64_t)llround((double)i / FPS * 1e6);
        fr.flags = RF_FRAME_BODY;
        rf_body *b = rf_frame_add_body(&fr, BODY_ID_BASE);
        for (int k = 0; k < NJ; k++) {
            b->joints[k].pos = tr->pos[i * NJ + k];
            b->joints[k].state = RF_TRACK_TRACKED;
        }
        nz->src[i] = i;
        rf_take_append(&nz->take, &fr);
    }
    rf_frame_dispose(&fr);
}

static rf_vec3 rot_y(rf_vec3 p, rf_vec3 c, double deg)
{
    rf_quat q = rf_quat_from_axis_angle(rf_vec3_make(0, 1, 0), (float)(deg * RF_PI / 180.0));
    return rf_vec3_add(c, rf_quat_rotate(q, rf_vec3_sub(p, c)));
}

/* Parents before children in Kinect joint order. */
static void kinect_order(int *order)
{
    int m = 0, done[NJ] = {0};
    while (m < NJ)
        for (int k = 0; k < NJ; k++) {
            int p = rf_kinect_joint_parent(k);
            if (!done[k] && (p < 0 || done[p])) {
                done[k] = 1;
                order[m++] = k;
            }
        }
}

/* Seated-like: the root pinned at a seat (its turns kept), the upper body
 * moving as captured, the thighs level and forward, the shins down. */
static void make_seated(truth *tr)
{
    double floor_y = INFINITY, x0 = 0, z0 = 0;
    for (size_t i = 0; i < tr->n; i++) {
        const rf_vec3 *p = tr->pos + i * NJ;
        for (int k = RF_KJ_ANKLE_LEFT; k <= RF_KJ_FOOT_RIGHT; k++)
            if (k != RF_KJ_HIP_RIGHT && k != RF_KJ_KNEE_RIGHT && p[k].y < floor_y)
                floor_y = p[k].y;
        x0 += p[0].x;
        z0 += p[0].z;
    }
    x0 /= (double)tr->n;
    z0 /= (double)tr->n;
    for (size_t i = 0; i < tr->n; i++) {
        rf_vec3 *p = tr->pos + i * NJ;
        float thigh[2], shin[2], foot[2];
        for (int s = 0; s < 2; s++) {
            int h = s ? RF_KJ_HIP_RIGHT : RF_KJ_HIP_LEFT;
            thigh[s] = rf_vec3_distance(p[h], p[h + 1]);
            shin[s] = rf_vec3_distance(p[h + 1], p[h + 2]);
            foot[s] = rf_vec3_distance(p[h + 2], p[h + 3]);
        }
        double hip_y = 0.5 * (p[RF_KJ_HIP_LEFT].y + p[RF_KJ_HIP_RIGHT].y);
        double seat = floor_y + 0.5 * (shin[0] + shin[1]) + 0.08;
        rf_vec3 d = rf_vec3_make((float)(x0 - p[0].x), (float)(seat - hip_y), (float)(z0 - p[0].z));
        for (int k = 0; k < NJ; k++)
            p[k] = rf_vec3_add(p[k], d);
        rf_vec3 right = rf_vec3_sub(p[RF_KJ_HIP_RIGHT], p[RF_KJ_HIP_LEFT]);
        right.y = 0;
        right = rf_vec3_normalize(right);
        rf_vec3 fwd = rf_vec3_cross(rf_vec3_make(0, 1, 0), right);
        for (int s = 0; s < 2; s++) {
            int h = s ? RF_KJ_HIP_RIGHT : RF_KJ_HIP_LEFT;
            float spread = s ? 0.17f : -0.17f; /* knees a little apart */
            rf_vec3 dir = rf_vec3_normalize(rf_vec3_add(
                rf_vec3_add(fwd, rf_vec3_scale(right, spread)), rf_vec3_make(0, -0.05f, 0)));
            p[h + 1] = rf_vec3_add(p[h], rf_vec3_scale(dir, thigh[s]));
            p[h + 2] = rf_vec3_add(p[h + 1], rf_vec3_make(0, -shin[s], 0));
            p[h + 3] = rf_vec3_add(p[h + 2], rf_vec3_add(rf_vec3_scale(fwd, 0.94f * foot[s]),
                                                         rf_vec3_make(0, -0.34f * foot[s], 0)));
        }
    }
}

/* Two performers: each kept in place (its travel, low-passed over 2 s,
 * taken out), 1 m apart, facing each other (A faces +x, B faces -x). */
static void place_pair(truth *tr, double yaw, double x)
{
    size_t n = tr->n, half = 30;
    rf_vec3 *root = malloc(n * sizeof *root);
    for (size_t i = 0; i < n; i++) {
        rf_vec3 m = {0, 0, 0};
        size_t lo = i > half ? i - half : 0, hi = i + half < n ? i + half : n - 1;
        for (size_t k = lo; k <= hi; k++)
            m = rf_vec3_add(m, tr->pos[k * NJ]);
        root[i] = rf_vec3_scale(m, 1.0f / (float)(hi - lo + 1));
    }
    rf_vec3 c = rf_vec3_make(0, 0, 2.5f);
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < NJ; k++) {
            rf_vec3 p = tr->pos[i * NJ + k];
            p.x -= root[i].x;
            p.z -= root[i].z - 2.5f;
            p = rot_y(p, c, yaw);
            p.x += (float)x;
            tr->pos[i * NJ + k] = p;
        }
    free(root);
}

/* ==== occlusion ==== */

typedef struct {
    int a, b;
    float r;
} capsule;

static const capsule caps[] = {
    {RF_KJ_SPINE_BASE, RF_KJ_SPINE_SHOULDER, 0.12f},
    {RF_KJ_HIP_LEFT, RF_KJ_HIP_RIGHT, 0.08f},
    {RF_KJ_SHOULDER_LEFT, RF_KJ_SHOULDER_RIGHT, 0.06f},
    {RF_KJ_SPINE_SHOULDER, RF_KJ_NECK, 0.055f},
    {RF_KJ_NECK, RF_KJ_HEAD, 0.09f},
    {RF_KJ_SHOULDER_LEFT, RF_KJ_ELBOW_LEFT, 0.05f},
    {RF_KJ_ELBOW_LEFT, RF_KJ_WRIST_LEFT, 0.04f},
    {RF_KJ_WRIST_LEFT, RF_KJ_HAND_TIP_LEFT, 0.035f},
    {RF_KJ_SHOULDER_RIGHT, RF_KJ_ELBOW_RIGHT, 0.05f},
    {RF_KJ_ELBOW_RIGHT, RF_KJ_WRIST_RIGHT, 0.04f},
    {RF_KJ_WRIST_RIGHT, RF_KJ_HAND_TIP_RIGHT, 0.035f},
    {RF_KJ_HIP_LEFT, RF_KJ_KNEE_LEFT, 0.075f},
    {RF_KJ_KNEE_LEFT, RF_KJ_ANKLE_LEFT, 0.055f},
    {RF_KJ_ANKLE_LEFT, RF_KJ_FOOT_LEFT, 0.04f},
    {RF_KJ_HIP_RIGHT, RF_KJ_KNEE_RIGHT, 0.075f},
    {RF_KJ_KNEE_RIGHT, RF_KJ_ANKLE_RIGHT, 0.055f},
    {RF_KJ_ANKLE_RIGHT, RF_KJ_FOOT_RIGHT, 0.04f},
};
#define NCAPS (sizeof caps / sizeof caps[0])

/* Closest points of segments p0 + s (p1 - p0) and q0 + u (q1 - q0): s, u in
 * [0, 1]; returns the distance. */
static double seg_seg(rf_vec3 p0, rf_vec3 p1, rf_vec3 q0, rf_vec3 q1, double *s_out)
{
    rf_vec3 d1 = rf_vec3_sub(p1, p0), d2 = rf_vec3_sub(q1, q0), r = rf_vec3_sub(p0, q0);
    double a = rf_vec3_dot(d1, d1), e = rf_vec3_dot(d2, d2), f = rf_vec3_dot(d2, r);
    double s, u;
    if (e < 1e-12) {
        s = a > 1e-12 ? -rf_vec3_dot(d1, r) / a : 0.0;
        s = s < 0 ? 0 : s > 1 ? 1 : s;
        u = 0;
    } else {
        double c = rf_vec3_dot(d1, r), b = rf_vec3_dot(d1, d2), den = a * e - b * b;
        s = den > 1e-12 ? (b * f - c * e) / den : 0.0;
        s = s < 0 ? 0 : s > 1 ? 1 : s;
        u = (b * s + f) / e;
        if (u < 0) {
            u = 0;
            s = -c / a;
        } else if (u > 1) {
            u = 1;
            s = (b - c) / a;
        }
        s = s < 0 ? 0 : s > 1 ? 1 : s;
    }
    rf_vec3 cp = rf_vec3_add(p0, rf_vec3_scale(d1, (float)s));
    rf_vec3 cq = rf_vec3_add(q0, rf_vec3_scale(d2, (float)u));
    *s_out = s;
    return rf_vec3_distance(cp, cq);
}

static double point_seg(rf_vec3 p, rf_vec3 a, rf_vec3 b)
{
    double s;
    return seg_seg(p, p, a, b, &s);
}

/*
 * Whether joint k of performer me is hidden from the camera at the origin
 * by any capsule of any performer (pos: np performers x NJ joints). A
 * capsule the joint is inside of does not hide it. On a hit, *depth_gap is
 * how far (m) the occluder's axis lies in front of the joint along the ray.
 */
static int hidden(const rf_vec3 *pos, int np, int me, int k, double *depth_gap)
{
    rf_vec3 j = pos[me * NJ + k], cam = {0, 0, 0};
    double len = rf_vec3_length(j), best = 0.0;
    int hit = 0;
    for (int b = 0; b < np; b++)
        for (size_t c = 0; c < NCAPS; c++) {
            rf_vec3 a = pos[b * NJ + caps[c].a], e = pos[b * NJ + caps[c].b];
            if (b == me && (caps[c].a == k || caps[c].b == k || point_seg(j, a, e) < caps[c].r))
                continue;
            double s;
            if (seg_seg(cam, j, a, e, &s) >= caps[c].r)
                continue;
            double gap = len * (1.0 - s);
            if (gap > HIDE_MARGIN + caps[c].r && gap > best) {
                best = gap;
                hit = 1;
            }
        }
    *depth_gap = best;
    return hit;
}

/* ==== the take ==== */

static int write_take(const char *path, const rf_take *take, const char *what)
{
    rf_writer *w;
    int err = rf_writer_open(&w, path, RF_FMT_UNKNOWN, &take->meta, NULL);
    if (err < 0)
        return err;
    for (size_t i = 0; err >= 0 && i < take->count; i++)
        err = rf_writer_write(w, &take->frames[i]);
    if (err < 0) {
        rf_writer_abort(w);
        return err;
    }
    if ((err = rf_writer_close(w)) < 0)
        return err;
    (void)what;
    return 0;
}

static int make(const char *bvh, const char *take_path, const char *truth_path, char **csv,
                int ncsv, const make_opts *o)
{
    noise_model nm;
    bone_model bm;
    noise_measure(&nm, csv, ncsv);
    if (!nm.files) {
        fprintf(stderr, TOOL ": none of the --noise captures could be read\n");
        return 1;
    }
    bone_measure(&bm, &nm, csv, ncsv);
    if (o->clean) {
        memset(bm.sd, 0, sizeof bm.sd);
        memset(bm.exc, 0, sizeof bm.exc);
    }
    if (o->clean || !o->alone)
        memset(bm.alone, 0, sizeof bm.alone);
    rng ^= o->seed * 0x9e3779b97f4a7c15ull;
    int np = o->variant == 2 ? 2 : 1;
    truth tr[MAX_PERFORM];
    memset(tr, 0, sizeof tr);
    for (int p = 0; p < np; p++) {
        const char *path = p && o->second ? o->second : bvh;
        rf_error_clear();
        if (truth_load(&tr[p], path) < 0) {
            char msg[512];
            if (rf_error_last()->code)
                fprintf(stderr, TOOL ": %s\n", rf_error_format(msg, sizeof msg));
            else
                fprintf(stderr, TOOL ": %s: not a CMU-named skeleton (see above)\n", path);
            return 1;
        }
        if (o->seconds > 0 && (size_t)(o->seconds * FPS) + 1 < tr[p].n)
            tr[p].n = (size_t)(o->seconds * FPS) + 1;
    }
    if (np == 2) {
        /* The same motion for both: the second half a take later. */
        if (!o->second && tr[1].n > 60) {
            size_t sh = tr[1].n / 2;
            rf_vec3 *rot = malloc(tr[1].n * NJ * sizeof *rot);
            for (size_t i = 0; i < tr[1].n; i++)
                memcpy(rot + i * NJ, tr[1].pos + ((i + sh) % tr[1].n) * NJ, NJ * sizeof *rot);
            memcpy(tr[1].pos, rot, tr[1].n * NJ * sizeof *rot);
            free(rot);
        }
        size_t n = tr[0].n < tr[1].n ? tr[0].n : tr[1].n;
        tr[0].n = tr[1].n = n;
        place_pair(&tr[0], -90.0, -0.5);
        place_pair(&tr[1], 90.0, 0.5);
    } else if (o->variant == 1) {
        make_seated(&tr[0]);
    }
    size_t n = tr[0].n;
    /* The camera's angle: the scene turned about the vertical through its
     * centre (positive: the performer's left turns toward the sensor). */
    rf_vec3 centre = {0, 0, 2.5f};
    for (int p = 0; p < np; p++)
        for (size_t i = 0; i < n * NJ; i++)
            tr[p].pos[i] = rot_y(tr[p].pos[i], centre, (double)o->view);
    /* What the sensor reports before the noise: bone lengths varied,
     * hidden joints displaced. */
    int order[NJ];
    kinect_order(order);
    rf_vec3 *clean = malloc(n * np * NJ * sizeof *clean);
    uint8_t *hid = calloc(n * np * NJ, 1);
    truth meas[MAX_PERFORM];
    size_t hidden_count = 0;
    for (int p = 0; p < np; p++)
        for (size_t i = 0; i < n; i++)
            memcpy(clean + (i * np + (size_t)p) * NJ, tr[p].pos + i * NJ, NJ * sizeof *clean);
    for (int p = 0; p < np; p++) {
        meas[p] = tr[p];
        meas[p].pos = malloc(n * NJ * sizeof *meas[p].pos);
        double e[NJ] = {0}, exc_sign[NJ] = {0};
        int exc_left[NJ] = {0};
        rf_vec3 bias[NJ];
        memset(bias, 0, sizeof bias);
        int alone_child[NJ];
        for (int k = 0; k < NJ; k++) {
            e[k] = grand() * bm.sd[k];
            alone_child[k] = -1;
            for (int c = 0; c < NJ; c++)
                if (rf_kinect_joint_parent(c) == k)
                    alone_child[k] = alone_child[k] < 0 ? c : NJ;
            if (alone_child[k] == NJ)
                alone_child[k] = -1;
        }
        for (size_t i = 0; i < n; i++) {
            const rf_vec3 *src = tr[p].pos + i * NJ;
            rf_vec3 *dst = meas[p].pos + i * NJ;
            rf_vec3 anchor[NJ]; /* where the subtree below each joint hangs */
            for (int m = 0; m < NJ; m++) {
                int k = order[m], par = rf_kinect_joint_parent(k);
                if (par < 0) {
                    dst[k] = anchor[k] = src[k];
                    continue;
                }
                double r = bm.rho[k];
                e[k] = r * e[k] + sqrt(1.0 - r * r) * grand() * bm.sd[k];
                /* An excursion starts at the rate that keeps EXC_SHARE. */
                if (!exc_left[k] && bm.exc[k] > 0 &&
                    urand() < EXC_SHARE / ((1.0 - EXC_SHARE) * EXC_FRAMES)) {
                    exc_left[k] = EXC_FRAMES;
                    exc_sign[k] = urand() < 0.5 ? -1.0 : 1.0;
                }
                double x = 0.0;
                if (exc_left[k]) {
                    double u = (double)(EXC_FRAMES - exc_left[k]--) / EXC_FRAMES;
                    x = exc_sign[k] * bm.exc[k] * 0.5 * (1.0 - cos(2.0 * RF_PI * u));
                }
                rf_vec3 bone = rf_vec3_sub(src[k], src[par]);
                double len = rf_vec3_length(bone), want = len + e[k] + x;
                if (want < 0.5 * len)
                    want = 0.5 * len;
                /* The subtree follows all but the joint's own share, which
                 * moves the joint alone along the bisector of its two
                 * bones: this bone longer by it, the child's shorter. */
                double a = bm.alone[k];
                float s = !(len > 1e-6) ? 1.0f
                          : a > 0.0     ? (float)((len + (1.0 - a) * (want - len)) / len)
                                        : (float)(want / len);
                anchor[k] = rf_vec3_add(anchor[par], rf_vec3_scale(bone, s));
                dst[k] = anchor[k];
                if (a > 0.0 && alone_child[k] >= 0 && len > 1e-6) {
                    rf_vec3 uk = rf_vec3_scale(bone, (float)(1.0 / len));
                    rf_vec3 uc = rf_vec3_normalize(rf_vec3_sub(src[alone_child[k]], src[k]));
                    double den = 1.0 + (double)rf_vec3_dot(uk, uc);
                    den = den < 0.5 ? 0.5 : den;
                    dst[k] = rf_vec3_add(dst[k], rf_vec3_scale(rf_vec3_add(uk, uc),
                                                               (float)(a * (want - len) / den)));
                }
            }
            const rf_vec3 *all = clean + i * np * NJ;
            for (int k = 0; k < NJ; k++) {
                for (int a = 0; a < 3; a++) {
                    float *c = a == 0 ? &bias[k].x : a == 1 ? &bias[k].y : &bias[k].z;
                    *c = (float)(HIDE_RHO * *c +
                                 sqrt(1.0 - HIDE_RHO * HIDE_RHO) * grand() * HIDE_BIAS / sqrt(3.0));
                }
                double gap;
                if (o->clean || !hidden(all, np, p, k, &gap))
                    continue;
                hid[(i * np + (size_t)p) * NJ + (size_t)k] = 1;
                hidden_count++;
                rf_vec3 toward =
                    rf_vec3_scale(rf_vec3_normalize(src[k]), (float)(-HIDE_PULL * gap));
                dst[k] = rf_vec3_add(rf_vec3_add(dst[k], toward), bias[k]);
            }
        }
    }
    /* The noise (synth.c). The second performer drops no frames of its own:
     * a frame the sensor dropped is dropped for both. */
    noisy nz[MAX_PERFORM];
    for (int p = 0; p < np; p++) {
        noise_model m = nm;
        if (p)
            m.drop = 0.0;
        if (o->clean)
            clean_make(&nz[p], &meas[p]);
        else
            noisy_make(&nz[p], &meas[p], &m);
    }
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    meta.nominal_fps = (float)FPS;
    snprintf(meta.source, sizeof meta.source, "solve_truth: %.100s, %s, camera %d deg", tr[0].name,
             o->variant == 2   ? "two performers"
             : o->variant == 1 ? "seated-like"
                               : "standing",
             o->view);
    rf_take take, truth_take;
    rf_take_init(&take, &meta);
    rf_take_meta tmeta = meta;
    snprintf(tmeta.source, sizeof tmeta.source, "solve_truth truth: %.100s, %s, camera %d deg",
             tr[0].name,
             o->variant == 2   ? "two performers"
             : o->variant == 1 ? "seated-like"
                               : "standing",
             o->view);
    rf_take_init(&truth_take, &tmeta);
    rf_frame fr;
    rf_frame_init(&fr, NJ);
    size_t inferred = 0, samples = 0;
    for (size_t f = 0; f < nz[0].take.count; f++) {
        size_t i = nz[0].src[f];
        rf_frame_clear(&fr);
        fr.t_us = nz[0].take.frames[f].t_us;
        fr.flags = RF_FRAME_BODY;
        for (int p = 0; p < np; p++) {
            const rf_body *sb =
                p ? &nz[1].take.frames[i].bodies[0] : &nz[0].take.frames[f].bodies[0];
            rf_body *b = rf_frame_add_body(&fr, BODY_ID_BASE + (uint64_t)p);
            b->state = RF_TRACK_TRACKED;
            for (int k = 0; k < NJ; k++) {
                rf_joint *jt = &b->joints[k];
                *jt = sb->joints[k];
                if (!o->keep_rot) {
                    jt->flags &= (uint8_t)~RF_JOINT_HAS_ROT;
                    jt->rot = rf_quat_identity();
                }
                if (hid[(i * np + (size_t)p) * NJ + (size_t)k] && jt->state == RF_TRACK_TRACKED)
                    jt->state = RF_TRACK_INFERRED;
                inferred += jt->state == RF_TRACK_INFERRED;
                samples++;
            }
        }
        rf_take_append(&take, &fr);
    }
    for (size_t i = 0; i < n; i++) {
        rf_frame_clear(&fr);
        fr.t_us = (int64_t)llround((double)i / FPS * 1e6);
        fr.flags = RF_FRAME_BODY;
        for (int p = 0; p < np; p++) {
            rf_body *b = rf_frame_add_body(&fr, BODY_ID_BASE + (uint64_t)p);
            b->state = RF_TRACK_TRACKED;
            for (int k = 0; k < NJ; k++) {
                b->joints[k].pos = tr[p].pos[i * NJ + k];
                b->joints[k].state = RF_TRACK_TRACKED;
            }
        }
        rf_take_append(&truth_take, &fr);
    }
    int err = write_take(take_path, &take, "take");
    if (err >= 0)
        err = write_take(truth_path, &truth_take, "truth");
    if (err < 0) {
        char msg[512];
        fprintf(stderr, TOOL ": %s\n", rf_error_format(msg, sizeof msg));
    } else {
        fprintf(stderr,
                TOOL ": %s: %zu frames of %zu, %d performer%s, camera %d deg; %.1f%% of joint "
                     "samples Inferred (%.1f%% hidden by the body), %zu spike and %zu NotTracked "
                     "samples\n",
                take_path, take.count, n, np, np > 1 ? "s" : "", o->view,
                100.0 * (double)inferred / (double)(samples ? samples : 1),
                100.0 * (double)hidden_count / (double)(n * (size_t)np * NJ), nz[0].spikes,
                nz[0].gaps);
    }
    rf_frame_dispose(&fr);
    rf_take_dispose(&take);
    rf_take_dispose(&truth_take);
    for (int p = 0; p < np; p++) {
        rf_take_dispose(&nz[p].take);
        free(nz[p].src);
        free(nz[p].state);
        free(nz[p].spike);
        free(meas[p].pos);
        free(tr[p].pos);
        free(tr[p].rot);
        free(tr[p].fpos);
        free(tr[p].still);
    }
    free(clean);
    free(hid);
    return err < 0 ? 1 : 0;
}

/* ==== model: print what was measured ==== */

static int model(char **csv, int ncsv)
{
    noise_model nm;
    bone_model bm;
    noise_measure(&nm, csv, ncsv);
    if (!nm.files) {
        fprintf(stderr, TOOL ": none of the captures could be read\n");
        return 1;
    }
    bone_measure(&bm, &nm, csv, ncsv);
    printf("| bone (ending at) | samples | length spread, robust sd (mm) | beyond white noise (mm) "
           "| lag-one correlation | RMS, spikes left out (mm) | excursion peak (mm) |\n"
           "|---|---:|---:|---:|---:|---:|---:|\n");
    for (int k = 1; k < NJ; k++)
        printf("| %s | %zu | %.1f | %.1f | %.2f | %.1f | %.1f |\n", rf_kinect_joint_name(k),
               bm.samples[k], bm.raw_sd[k] * 1000, bm.sd[k] * 1000, bm.rho[k], bm.rms[k] * 1000,
               bm.exc[k] * 1000);
    printf("\nAdjacent bones: correlation of a bone's length deviation with its parent "
           "bone's (spikes over %.0f cm left out), and the share of the parent bone's "
           "variation that moves its end joint alone in the synthetic takes:\n\n"
           "| bone (ending at) | parent bone (ending at) | correlation | joint alone |\n"
           "|---|---|---:|---:|\n",
           TAIL_MAX * 100);
    for (int k = 1; k < NJ; k++) {
        int p = rf_kinect_joint_parent(k);
        if (rf_kinect_joint_parent(p) >= 0)
            printf("| %s | %s | %.2f | %.2f |\n", rf_kinect_joint_name(k), rf_kinect_joint_name(p),
                   bm.adj[k], bm.alone[p]);
    }
    printf("\nMeasured on %zu captures, %zu frames: dropped frames %.2f%%, Inferred runs %.1f "
           "frames.\n",
           nm.files, nm.frames, 100 * nm.drop, nm.inferred_run);
    return 0;
}

static void usage(FILE *fp)
{
    fprintf(fp,
            "usage: solve_truth make BVH TAKE TRUTH --noise CSV [--noise CSV ...] [options]\n"
            "       solve_truth motion OUT.bvh [--seconds S]\n"
            "       solve_truth model CSV...\n\n"
            "make: a Kinect-like take (TAKE: .mocap, .csv or .json; .mocap for two performers)\n"
            "and its truth (TRUTH: the clean joints, every joint Tracked, every frame) from the\n"
            "mocap truth BVH (CMU joint names). The noise and the bone-length variation are\n"
            "measured on the --noise captures (KinectReader CSV).\n"
            "  --view DEG      camera angle around the performer: 0 (frontal), 45, 90, ...\n"
            "  --variant V     stand (default), seated (root on a seat, thighs level), two\n"
            "                  (two performers 1 m apart facing each other)\n"
            "  --second BVH    two: the second performer's motion (default: the same, half a\n"
            "                  take later)\n"
            "  --seconds S     only the first S seconds\n"
            "  --seed N        random numbers (default 0)\n"
            "  --orientations  keep synth.c's orientations (CMU bone frames, not Kinect's)\n"
            "  --clean         the truth itself as the take: no noise, no length variation,\n"
            "                  nothing hidden (the solve's structural error alone)\n"
            "  --alone         a joint whose two bones' lengths anti-correlate on the\n"
            "                  captures moves alone, not with its subtree (README.md)\n"
            "motion: a procedural truth with the CMU hierarchy (wave, reach across, fast arm\n"
            "swing, squat), for runs without the CMU files.\n"
            "model: prints the bone-length variation measured on the captures.\n"
            "See bench/solve/README.md.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    const char *cmd = argv[1];
    char **csv = calloc((size_t)argc, sizeof *csv);
    const char *pos[3] = {NULL, NULL, NULL};
    int ncsv = 0, npos = 0;
    make_opts o = {0, 0, 0.0, NULL, 0, 0, 0, 0};
    for (int i = 2; i < argc; i++) {
        const char *a = argv[i];
        int more = i + 1 < argc;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            free(csv);
            return 0;
        } else if (!strcmp(a, "--noise") && more) {
            csv[ncsv++] = argv[++i];
        } else if (!strcmp(a, "--view") && more) {
            char *end;
            long v = strtol(argv[++i], &end, 10);
            if (*end || v < -180 || v > 360) {
                fprintf(stderr, TOOL ": --view %s: give degrees, -180 to 360\n", argv[i]);
                free(csv);
                return 2;
            }
            o.view = (int)v;
        } else if (!strcmp(a, "--variant") && more) {
            const char *v = argv[++i];
            o.variant = !strcmp(v, "stand")    ? 0
                        : !strcmp(v, "seated") ? 1
                        : !strcmp(v, "two")    ? 2
                                               : -1;
            if (o.variant < 0) {
                fprintf(stderr, TOOL ": --variant %s: give stand, seated or two\n", v);
                free(csv);
                return 2;
            }
        } else if (!strcmp(a, "--second") && more) {
            o.second = argv[++i];
        } else if (!strcmp(a, "--seconds") && more) {
            o.seconds = atof(argv[++i]);
        } else if (!strcmp(a, "--seed") && more) {
            o.seed = strtoull(argv[++i], NULL, 10);
        } else if (!strcmp(a, "--orientations")) {
            o.keep_rot = 1;
        } else if (!strcmp(a, "--clean")) {
            o.clean = 1;
        } else if (!strcmp(a, "--alone")) {
            o.alone = 1;
        } else if (a[0] == '-' && a[1]) {
            fprintf(stderr, TOOL ": unknown option %s (see --help)\n", a);
            free(csv);
            return 2;
        } else if (!strcmp(cmd, "model")) {
            csv[ncsv++] = argv[i];
        } else if (npos < 3) {
            pos[npos++] = a;
        } else {
            fprintf(stderr, TOOL ": too many arguments (see --help)\n");
            free(csv);
            return 2;
        }
    }
    int rc;
    if (!strcmp(cmd, "motion") && npos == 1) {
        int err = truth_motion_write(pos[0], o.seconds > 0 ? o.seconds : 12.0);
        if (err < 0) {
            char msg[512];
            fprintf(stderr, TOOL ": %s\n", rf_error_format(msg, sizeof msg));
        }
        rc = err < 0;
    } else if (!strcmp(cmd, "model") && ncsv > 0) {
        rc = model(csv, ncsv);
    } else if (!strcmp(cmd, "make") && npos == 3) {
        if (!ncsv) {
            fprintf(stderr, TOOL ": make needs --noise CAPTURE.csv (real captures to measure "
                                 "the noise on)\n");
            rc = 2;
        } else {
            rc = make(pos[0], pos[1], pos[2], csv, ncsv, &o);
        }
    } else {
        usage(stderr);
        rc = 2;
    }
    free(csv);
    return rc;
}
