/*
 * bvh_export.c - the BVH take writer behind rf_writer: buffers the take,
 * solves every body onto a rig (solve.h), resamples to a fixed rate and
 * writes one BVH per body with rf_bvh_write.
 *
 * Options (rf_write_options):
 *   rig            "kinect" (default; the 25 JointType names, SpineBase the
 *                  root, and the zero-length ClavicleLeft/Right and
 *                  ThumbBaseLeft/Right above the shoulders and the thumbs:
 *                  skeleton.h), "mecanim" or "mixamo"; a custom take (read from
 *                  BVH) keeps its own hierarchy and takes no rig.
 *   fps            the output rate; 0 = the take's nominal fps (else the
 *                  median sample interval, else 30). Frame k is the pose at
 *                  the take's first body time + k / fps, interpolated
 *                  between the real timestamps around it (slerp for
 *                  rotations, lerp for the root), so dropped frames are
 *                  filled and the file's Frame Time is exactly 1 / fps.
 *   units_m        1 = metres, 0 = centimetres (default).
 *   channel_order  rotation order, e.g. "ZXY" (default); root channels are
 *                  Xposition Yposition Zposition then the rotations.
 *   mirror         1 = mirror left/right (default 0 for exports).
 *   calibration    "reflecta-2015" or a calibration file: the original's
 *                  calibrated path (solve.h).
 *   body           -1 (default): every body; N: only the N-th body to
 *                  appear (0-based).
 *
 * Several bodies: the output path gets body 1, and <stem>.body1.bvh,
 * <stem>.body2.bvh, ... are written beside it (temporary file and rename,
 * like the main output), one per body in order of first appearance. Every
 * file spans the whole take; a body is held at its first or last pose
 * outside the time it was seen.
 *
 * A BVH to BVH conversion without changes does not come through here: the
 * convert command copies the rf_bvh document itself (cmd_convert.c).
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "io_impl.h"
#include "reflecta/bvh.h"
#include "reflecta/export.h"
#include "reflecta/solve.h"
#include "reflecta/sys/error.h"

#define BVH_MAX_FRAMES 50000000.0 /* ~19 days at 30 fps: a sanity bound */

typedef rf_take_buffer bvh_writer; /* io_impl.h */

/* Angles of q in order, each within a half turn of prev where possible:
 * of the two Euler solutions (a, b, c) and (a + pi, pi - b, c + pi), the
 * one nearer to the previous frame, unwrapped by whole turns. */
static float unwrap_to(float v, float ref)
{
    const double turn = 2.0 * RF_PI;
    return (float)((double)v + turn * floor(((double)ref - (double)v) / turn + 0.5));
}

static rf_vec3 euler_near(rf_euler_order order, rf_quat q, rf_vec3 prev, int first)
{
    const float pi = (float)RF_PI;
    rf_vec3 a = rf_quat_to_euler(order, q);
    if (first)
        return a;
    rf_vec3 b = rf_vec3_make(a.x + pi, pi - a.y, a.z + pi);
    a = rf_vec3_make(unwrap_to(a.x, prev.x), unwrap_to(a.y, prev.y), unwrap_to(a.z, prev.z));
    b = rf_vec3_make(unwrap_to(b.x, prev.x), unwrap_to(b.y, prev.y), unwrap_to(b.z, prev.z));
    float da = fabsf(a.x - prev.x) + fabsf(a.y - prev.y) + fabsf(a.z - prev.z);
    float db = fabsf(b.x - prev.x) + fabsf(b.y - prev.y) + fabsf(b.z - prev.z);
    return da <= db ? a : b;
}

typedef struct {
    int64_t t0;
    double fps;
    size_t frames;
    int64_t gap_us;
    rf_euler_order order;
    float unit; /* file units per metre */
} bvh_grid;

/* The axis letters of an order, as channels (X = 0, Y = 1, Z = 2). */
static void order_axes(rf_euler_order order, int axes[3])
{
    const char *name = rf_euler_order_name(order);
    for (int i = 0; i < 3; i++)
        axes[i] = name[i] - 'X';
}

/* Builds the BVH document of one solved body on the grid. */
static int bvh_from_motion(rf_bvh *out, const rf_motion *m, const bvh_grid *g)
{
    const rf_rig *rig = &m->rig;
    rf_bvh bvh;
    rf_pose pose;
    rf_vec3 prev[RF_MAX_JOINTS];
    int axes[3];
    memset(&bvh, 0, sizeof bvh);
    memset(prev, 0, sizeof prev);
    order_axes(g->order, axes);
    bvh.joints = calloc(rig->count, sizeof *bvh.joints);
    if (!bvh.joints)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    bvh.joint_count = rig->count;
    for (size_t i = 0; i < rig->count; i++) {
        const rf_rig_bone *b = &rig->bones[i];
        rf_bvh_joint *j = &bvh.joints[i];
        snprintf(j->name, sizeof j->name, "%s", b->name);
        j->parent = b->parent;
        j->offset = rf_vec3_scale(b->offset, g->unit);
        j->is_end_site = b->end_site;
        j->first_channel = bvh.channel_count;
        if (b->end_site)
            continue;
        int c = 0;
        if (b->parent < 0) {
            j->channels[c++] = RF_BVH_XPOS;
            j->channels[c++] = RF_BVH_YPOS;
            j->channels[c++] = RF_BVH_ZPOS;
        }
        for (int a = 0; a < 3; a++)
            j->channels[c++] = (rf_bvh_channel)(RF_BVH_XROT + axes[a]);
        j->channel_count = c;
        bvh.channel_count += (size_t)c;
    }
    bvh.frame_count = g->frames;
    bvh.frame_time = 1.0 / g->fps;
    bvh.motion = malloc(g->frames * bvh.channel_count * sizeof *bvh.motion);
    if (!bvh.motion) {
        free(bvh.joints);
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for %zu frames", g->frames);
    }
    for (size_t f = 0; f < g->frames; f++) {
        int64_t t = g->t0 + (int64_t)llround((double)f * 1e6 / g->fps);
        float *row = bvh.motion + f * bvh.channel_count;
        rf_motion_sample(m, t, g->gap_us, &pose);
        for (size_t i = 0; i < rig->count; i++) {
            const rf_bvh_joint *j = &bvh.joints[i];
            if (j->is_end_site)
                continue;
            float *v = row + j->first_channel;
            if (j->parent < 0) {
                *v++ = pose.root.x * g->unit;
                *v++ = pose.root.y * g->unit;
                *v++ = pose.root.z * g->unit;
            }
            prev[i] = euler_near(g->order, pose.local[i], prev[i], f == 0);
            const float deg = (float)(180.0 / RF_PI);
            v[0] = prev[i].x * deg;
            v[1] = prev[i].y * deg;
            v[2] = prev[i].z * deg;
        }
    }
    *out = bvh;
    return 0;
}

static void bvh_doc_free(rf_bvh *bvh)
{
    free(bvh->joints);
    free(bvh->motion);
    memset(bvh, 0, sizeof *bvh);
}

/* Re-records the last error with path as its subject. */
static int bvh_fail_at(int err, const char *path)
{
    char msg[512];
    snprintf(msg, sizeof msg, "%s", rf_error_last()->message);
    return rf_error_set(err, path, 0, 0, "%s", msg);
}

/* Solves one body and writes it to fp. */
static int bvh_write_body(FILE *fp, rf_take *take, uint64_t id, const char *rig,
                          const rf_solve_options *so, const rf_write_options *opt,
                          const bvh_grid *g, const char *path)
{
    rf_export_body eb;
    rf_bvh bvh;
    int err = rf_export_solve(&eb, take, id, rig, so, opt, rf_vec3_make(0, 0, 1));
    if (err < 0)
        return bvh_fail_at(err, path);
    err = bvh_from_motion(&bvh, &eb.motion, g);
    rf_export_body_dispose(&eb);
    if (err < 0)
        return err;
    err = rf_bvh_write(fp, &bvh);
    bvh_doc_free(&bvh);
    if (err < 0)
        return bvh_fail_at(err, path);
    return 0;
}

typedef struct {
    rf_take *take;
    uint64_t id;
    const char *rig;
    const rf_solve_options *so;
    const rf_write_options *opt;
    const bvh_grid *g;
    const char *path;
} bvh_body_job;

static int bvh_body_job_write(FILE *fp, void *ctx)
{
    const bvh_body_job *j = ctx;
    return bvh_write_body(fp, j->take, j->id, j->rig, j->so, j->opt, j->g, j->path);
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

/* The time grid: the body frames' span at opt fps (or the take's). */
static int bvh_make_grid(bvh_grid *g, const rf_take *take, const rf_write_options *opt,
                         const char *path)
{
    size_t nb = 0;
    int64_t t1 = 0;
    memset(g, 0, sizeof *g);
    for (size_t f = 0; f < take->count; f++) {
        if (!(take->frames[f].flags & RF_FRAME_BODY))
            continue;
        if (nb++ == 0)
            g->t0 = take->frames[f].t_us;
        t1 = take->frames[f].t_us;
    }
    if (nb == 0)
        return rf_error_set(RF_EINVAL, path, 0, 0, "the take has no body frames");
    double nominal = take->meta.nominal_fps;
    if (!(nominal > 0) && nb > 1) {
        int64_t *d = malloc((nb - 1) * sizeof *d);
        size_t k = 0;
        int64_t last = 0;
        if (!d)
            return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
        for (size_t f = 0; f < take->count; f++) {
            if (!(take->frames[f].flags & RF_FRAME_BODY))
                continue;
            if (k++ > 0)
                d[k - 2] = take->frames[f].t_us - last;
            last = take->frames[f].t_us;
        }
        qsort(d, nb - 1, sizeof *d, cmp_i64);
        int64_t med = d[(nb - 1) / 2];
        free(d);
        if (med > 0)
            nominal = 1e6 / (double)med;
    }
    if (!(nominal > 0))
        nominal = 30.0;
    g->fps = opt->fps > 0 ? (double)opt->fps : nominal;
    if (!(g->fps >= 0.1 && g->fps <= 10000.0))
        return rf_error_set(RF_ERANGE, path, 0, 0, "fps %g outside 0.1..10000", g->fps);
    double span = (double)(t1 - g->t0) * 1e-6 * g->fps;
    if (!(span >= 0.0 && span < BVH_MAX_FRAMES))
        return rf_error_set(RF_ERANGE, path, 0, 0, "%.0f frames at %g fps: too many", span, g->fps);
    /* A last grid point a hair past the last sample (33333 us steps at
     * 30 fps) still counts. */
    g->frames = (size_t)floor(span + 0.02) + 1;
    g->gap_us = (int64_t)(1.5e6 / nominal);
    g->unit = opt->units_m ? 1.0f : 100.0f;
    g->order = RF_EULER_ZXY;
    if (opt->channel_order && rf_euler_order_parse(&g->order, opt->channel_order) < 0)
        return rf_error_set(RF_EINVAL, path, 0, 0,
                            "channel order '%s' (one of XYZ, XZY, YXZ, YZX, ZXY, ZYX)",
                            opt->channel_order);
    return 0;
}

static int bvh_w_finish(void *impl)
{
    bvh_writer *bw = impl;
    rf_writer *w = bw->w;
    const rf_write_options *opt = &w->opt;
    rf_solve_options so;
    rf_calibration cal;
    bvh_grid g;
    uint64_t ids[64];
    char path[4200];
    int err;
    if ((err = rf_export_solve_options(&so, &cal, opt)) < 0)
        return err;
    if ((err = bvh_make_grid(&g, &bw->take, opt, w->path)) < 0)
        return err;
    size_t n = rf_take_body_ids(&bw->take, ids, 64);
    if (n > 64)
        n = 64;
    if (n == 0)
        return rf_error_set(RF_EINVAL, w->path, 0, 0, "no tracked body in the take");
    if (opt->body >= 0) {
        if ((size_t)opt->body >= n)
            return rf_error_set(RF_EINVAL, w->path, 0, 0, "body %d asked, the take has %zu",
                                opt->body, n);
        return bvh_write_body(w->fp, &bw->take, ids[opt->body], opt->rig, &so, opt, &g, w->path);
    }
    if ((err = bvh_write_body(w->fp, &bw->take, ids[0], opt->rig, &so, opt, &g, w->path)) < 0)
        return err;
    for (size_t k = 0; n > 1 && k < n; k++) {
        rf_export_body_path(path, sizeof path, w->path, ".bvh", k + 1);
        bvh_body_job job = {&bw->take, ids[k], opt->rig, &so, opt, &g, path};
        if ((err = rf_export_write_file(path, bvh_body_job_write, &job)) < 0)
            return err;
    }
    return 0;
}

static const rf_writer_ops bvh_writer_ops = {rf_take_buffer_write, bvh_w_finish,
                                             rf_take_buffer_free};

int rf_bvh_writer_open(rf_writer *w)
{
    const rf_write_options *opt = &w->opt;
    if (opt->rig && !rf_rig_is_builtin(opt->rig) && strcmp(opt->rig, "custom") != 0)
        return rf_error_set(RF_EINVAL, w->path, 0, 0, "unknown rig '%s' (kinect, mecanim, mixamo)",
                            opt->rig);
    if (w->meta.joint_set != RF_JOINTS_KINECT2 && opt->rig && strcmp(opt->rig, "custom") != 0)
        return rf_error_set(RF_EINVAL, w->path, 0, 0,
                            "--rig %s needs a Kinect take; this take has its own hierarchy",
                            opt->rig);
    int err = rf_take_buffer_open(w);
    if (err < 0)
        return err;
    w->ops = &bvh_writer_ops;
    return 0;
}
