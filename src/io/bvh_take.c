/*
 * bvh_take.c - a raw BVH document as motion: forward kinematics, the unit
 * guess, and the take reader behind rf_reader (every joint's world
 * position and rotation per frame, in metres; none of them, only times and
 * joint states, when the caller wants no joint values: rf_reader_want).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io_impl.h"
#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/take.h"
#include "reflecta/sys/error.h"

/* The channel row of joint j in frame f, or NULL (rest pose, bad index). */
static const float *bvh_row(const rf_bvh *bvh, size_t f, const rf_bvh_joint *jt)
{
    if (f >= bvh->frame_count || !bvh->motion || jt->channel_count <= 0 || jt->channel_count > 6 ||
        jt->first_channel > bvh->channel_count ||
        (size_t)jt->channel_count > bvh->channel_count - jt->first_channel)
        return NULL;
    return bvh->motion + f * bvh->channel_count + jt->first_channel;
}

rf_quat rf_bvh_local_rotation(const rf_bvh *bvh, size_t f, size_t j)
{
    if (j >= bvh->joint_count)
        return rf_quat_identity();
    const rf_bvh_joint *jt = &bvh->joints[j];
    const float *row = bvh_row(bvh, f, jt);
    if (!row)
        return rf_quat_identity();
    /* q = q1 * q2 * q3 in channel order (intrinsic), in double. */
    double x = 0, y = 0, z = 0, w = 1;
    for (int c = 0; c < jt->channel_count; c++) {
        int axis = (int)jt->channels[c] - RF_BVH_XROT;
        if (axis < 0 || axis > 2)
            continue;
        double h = (double)row[c] * (RF_PI / 360.0);
        double s = sin(h), cw = cos(h);
        double bx = axis == 0 ? s : 0, by = axis == 1 ? s : 0, bz = axis == 2 ? s : 0;
        double nx = w * bx + x * cw + y * bz - z * by;
        double ny = w * by - x * bz + y * cw + z * bx;
        double nz = w * bz + x * by - y * bx + z * cw;
        double nw = w * cw - x * bx - y * by - z * bz;
        x = nx, y = ny, z = nz, w = nw;
    }
    return rf_quat_make((float)x, (float)y, (float)z, (float)w);
}

rf_vec3 rf_bvh_local_translation(const rf_bvh *bvh, size_t f, size_t j)
{
    if (j >= bvh->joint_count)
        return rf_vec3_make(0, 0, 0);
    const rf_bvh_joint *jt = &bvh->joints[j];
    rf_vec3 t = jt->offset;
    const float *row = bvh_row(bvh, f, jt);
    for (int c = 0; row && c < jt->channel_count; c++) {
        if (jt->channels[c] == RF_BVH_XPOS)
            t.x += row[c];
        else if (jt->channels[c] == RF_BVH_YPOS)
            t.y += row[c];
        else if (jt->channels[c] == RF_BVH_ZPOS)
            t.z += row[c];
    }
    return t;
}

void rf_bvh_fk(const rf_bvh *bvh, size_t f, rf_vec3 *world_pos, rf_quat *world_rot)
{
    rf_quat scratch[RF_BVH_MAX_JOINTS];
    rf_quat *rot = world_rot ? world_rot : scratch;
    size_t n = bvh->joint_count;
    if (!world_rot && n > RF_BVH_MAX_JOINTS)
        n = RF_BVH_MAX_JOINTS;
    for (size_t j = 0; j < n; j++) {
        int p = bvh->joints[j].parent;
        rf_quat r = rf_bvh_local_rotation(bvh, f, j);
        rf_vec3 t = rf_bvh_local_translation(bvh, f, j);
        if (p < 0 || (size_t)p >= j) {
            rot[j] = r;
            world_pos[j] = t;
        } else {
            rot[j] = rf_quat_mul(rot[p], r);
            world_pos[j] = rf_vec3_add(world_pos[p], rf_quat_rotate(rot[p], t));
        }
    }
}

/* ================================================================== */
/* Units                                                               */
/* ================================================================== */

float rf_bvh_rest_height(const rf_bvh *bvh)
{
    rf_vec3 pos[RF_BVH_MAX_JOINTS];
    size_t n = bvh->joint_count < RF_BVH_MAX_JOINTS ? bvh->joint_count : RF_BVH_MAX_JOINTS;
    rf_vec3 lo = rf_vec3_make(0, 0, 0), hi = lo;
    for (size_t j = 0; j < n; j++) {
        int p = bvh->joints[j].parent;
        pos[j] = bvh->joints[j].offset;
        if (p >= 0 && (size_t)p < j)
            pos[j] = rf_vec3_add(pos[p], pos[j]);
        if (j == 0)
            lo = hi = pos[j];
        lo = rf_vec3_make(fminf(lo.x, pos[j].x), fminf(lo.y, pos[j].y), fminf(lo.z, pos[j].z));
        hi = rf_vec3_make(fmaxf(hi.x, pos[j].x), fmaxf(hi.y, pos[j].y), fmaxf(hi.z, pos[j].z));
    }
    return fmaxf(hi.x - lo.x, fmaxf(hi.y - lo.y, hi.z - lo.z));
}

/*
 * The unit rule. BVH has no unit field, so the unit is guessed from the
 * rest pose's largest extent h (standing height, or the arm span of a
 * T-pose, which is about the same), in file units, taking a body to be
 * 0.5 to 3 m tall (children to tall adults, the extent of a T-pose):
 *   0.5 <= h < 3       metres
 *   15 <= h < 50       the CMU database's unit, 1/0.45 inch = 0.056444 m
 *                      (no other unit puts a body there; cmu_01_01
 *                      measures 26.1 units, its T-pose arm span: 1.47 m
 *                      between joint centres, less than the subject's
 *                      height, which adds soles and scalp)
 *   50 <= h < 300      centimetres
 *   500 <= h < 3000    millimetres
 *   anything else      centimetres, the most common unit of BVH exporters.
 */
static double bvh_unit_rule(float h, const char **name)
{
    static const char *const names[4] = {"metres", "CMU (1/0.45 inch)", "centimetres",
                                         "millimetres"};
    int u = 2;
    if (h >= 0.5f && h < 3.0f)
        u = 0;
    else if (h >= 15.0f && h < 50.0f)
        u = 1;
    else if (h >= 500.0f && h < 3000.0f)
        u = 3;
    if (name)
        *name = names[u];
    return u == 0 ? 1.0 : u == 1 ? 0.0254 / 0.45 : u == 2 ? 0.01 : 0.001;
}

double rf_bvh_unit_scale(const rf_bvh *bvh)
{
    return bvh_unit_rule(rf_bvh_rest_height(bvh), NULL);
}

/* ================================================================== */
/* Take reader                                                         */
/* ================================================================== */

/* A joint's channels, resolved once: rotation axes and position axes with
 * their columns in a motion row. */
typedef struct {
    int nrot, npos;
    uint8_t rot_axis[6], pos_axis[6];
    uint32_t rot_col[6], pos_col[6];
} bvh_plan;

typedef struct {
    rf_bvh doc;
    float scale;   /* metres per file unit */
    size_t next;   /* next frame */
    unsigned want; /* RF_READ_* */
    rf_vec3 *pos;
    rf_quat *rot;
    bvh_plan *plan;  /* joint_count */
    float *last;     /* channel_count: the angle whose sine and cosine are cached */
    double (*sc)[2]; /* channel_count: sin and cos of half of it */
} bvh_reader;

/* Resolves every joint's channels (bvh_row's checks, once). */
static void bvh_plan_make(bvh_reader *br)
{
    const rf_bvh *d = &br->doc;
    for (size_t j = 0; j < d->joint_count; j++) {
        const rf_bvh_joint *jt = &d->joints[j];
        bvh_plan *p = &br->plan[j];
        p->nrot = p->npos = 0;
        if (!bvh_row(d, 0, jt))
            continue;
        for (int c = 0; c < jt->channel_count; c++) {
            int ch = (int)jt->channels[c];
            uint32_t col = (uint32_t)(jt->first_channel + (size_t)c);
            if (ch >= RF_BVH_XROT && ch <= RF_BVH_ZROT) {
                p->rot_axis[p->nrot] = (uint8_t)(ch - RF_BVH_XROT);
                p->rot_col[p->nrot++] = col;
            } else if (ch >= RF_BVH_XPOS && ch <= RF_BVH_ZPOS) {
                p->pos_axis[p->npos] = (uint8_t)(ch - RF_BVH_XPOS);
                p->pos_col[p->npos++] = col;
            }
        }
    }
    for (size_t c = 0; c < d->channel_count; c++) {
        br->last[c] = 0.0f;
        br->sc[c][0] = 0.0;
        br->sc[c][1] = 1.0;
    }
}

/* rf_bvh_fk of frame f with the plan: the same products in the same
 * order (so the same values), the axis quaternions' zero terms left out,
 * and the sine and cosine of a channel computed only when its angle
 * differs from the one before. */
static void bvh_reader_fk(bvh_reader *br, size_t f)
{
    const rf_bvh *d = &br->doc;
    const float *row = d->motion + f * d->channel_count;
    for (size_t j = 0; j < d->joint_count; j++) {
        const bvh_plan *p = &br->plan[j];
        double x = 0, y = 0, z = 0, w = 1;
        for (int c = 0; c < p->nrot; c++) {
            uint32_t col = p->rot_col[c];
            float v = row[col];
            if (v != br->last[col]) {
                double h = (double)v * (RF_PI / 360.0);
                br->sc[col][0] = sin(h);
                br->sc[col][1] = cos(h);
                br->last[col] = v;
            }
            double sn = br->sc[col][0], cw = br->sc[col][1], nx, ny, nz, nw;
            switch (p->rot_axis[c]) {
            case 0:
                nx = w * sn + x * cw;
                ny = y * cw + z * sn;
                nz = -y * sn + z * cw;
                nw = w * cw - x * sn;
                break;
            case 1:
                nx = x * cw - z * sn;
                ny = w * sn + y * cw;
                nz = x * sn + z * cw;
                nw = w * cw - y * sn;
                break;
            default:
                nx = x * cw + y * sn;
                ny = -x * sn + y * cw;
                nz = w * sn + z * cw;
                nw = w * cw - z * sn;
                break;
            }
            x = nx, y = ny, z = nz, w = nw;
        }
        rf_quat r = rf_quat_make((float)x, (float)y, (float)z, (float)w);
        rf_vec3 t = d->joints[j].offset;
        for (int c = 0; c < p->npos; c++) {
            float v = row[p->pos_col[c]];
            if (p->pos_axis[c] == 0)
                t.x += v;
            else if (p->pos_axis[c] == 1)
                t.y += v;
            else
                t.z += v;
        }
        int par = d->joints[j].parent;
        if (par < 0 || (size_t)par >= j) {
            br->rot[j] = r;
            br->pos[j] = t;
        } else {
            br->rot[j] = rf_quat_mul(br->rot[par], r);
            br->pos[j] = rf_vec3_add(br->pos[par], rf_quat_rotate(br->rot[par], t));
        }
    }
}

static void bvh_reader_want(void *impl, unsigned fields)
{
    ((bvh_reader *)impl)->want = fields;
}

static int bvh_reader_next(void *impl, rf_frame *frame, rf_reader_stats *stats)
{
    bvh_reader *br = impl;
    (void)stats;
    if (br->next >= br->doc.frame_count)
        return 0;
    size_t f = br->next++;
    int posed = (br->want & RF_READ_ALL) != 0;
    if (posed)
        bvh_reader_fk(br, f);
    frame->t_us = (int64_t)llround((double)f * br->doc.frame_time * 1e6);
    frame->flags |= RF_FRAME_BODY;
    rf_body *b = rf_frame_add_body(frame, 1);
    if (!b)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "frame not initialized for BVH joints");
    size_t n =
        br->doc.joint_count < frame->joint_count_ ? br->doc.joint_count : frame->joint_count_;
    for (size_t j = 0; j < n; j++) {
        if (posed) {
            b->joints[j].pos = rf_vec3_scale(br->pos[j], br->scale);
            b->joints[j].rot = br->rot[j];
        }
        b->joints[j].state = RF_TRACK_TRACKED;
        b->joints[j].flags = RF_JOINT_HAS_ROT;
    }
    return 1;
}

static void bvh_reader_free(void *impl)
{
    bvh_reader *br = impl;
    if (!br)
        return;
    rf_bvh_dispose(&br->doc);
    free(br->pos);
    free(br->rot);
    free(br->plan);
    free(br->last);
    free(br->sc);
    free(br);
}

static const rf_reader_ops bvh_reader_ops = {bvh_reader_next, bvh_reader_free, bvh_reader_want};

/*
 * The whole file is parsed at open, so a lying `Frames:` count or a bad row
 * fails rf_reader_open with its line rather than a partial take; frames are
 * posed (FK) one at a time on rf_reader_next.
 */
int rf_bvh_reader_open(rf_reader *r, FILE *fp, const char *path)
{
    size_t len = 0, end_sites = 0;
    const char *unit_name = NULL;
    int err;
    bvh_reader *br = calloc(1, sizeof *br);
    if (!br) {
        fclose(fp);
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    }
    if ((err = rf_bvh_parse_stream(&br->doc, fp, path, &len)) < 0)
        goto done;
    const rf_bvh *d = &br->doc;
    if (d->joint_count > RF_MAX_JOINTS) {
        err = rf_error_set(RF_EUNSUP, path, 0, 0,
                           "%zu joints (End Sites included): a take holds at most %d",
                           d->joint_count, RF_MAX_JOINTS);
        goto done;
    }
    if (d->frame_count > 1 && !(d->frame_time > 0)) {
        err = rf_error_set(RF_EINVAL, path, 0, 0, "Frame Time 0 with %zu frames", d->frame_count);
        goto done;
    }
    if (d->frame_time > 0 && !(1.0 / d->frame_time < 100000.0)) {
        err = rf_error_set(RF_ERANGE, path, 0, 0, "Frame Time %g: over 100000 frames a second",
                           d->frame_time);
        goto done;
    }
    br->want = RF_READ_ALL;
    br->pos = malloc(d->joint_count * sizeof *br->pos);
    br->rot = malloc(d->joint_count * sizeof *br->rot);
    br->plan = malloc((d->joint_count ? d->joint_count : 1) * sizeof *br->plan);
    br->last = malloc((d->channel_count ? d->channel_count : 1) * sizeof *br->last);
    br->sc = malloc((d->channel_count ? d->channel_count : 1) * sizeof *br->sc);
    if (!br->pos || !br->rot || !br->plan || !br->last || !br->sc) {
        err = rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
        goto done;
    }
    bvh_plan_make(br);
    float height = rf_bvh_rest_height(d);
    br->scale = (float)bvh_unit_rule(height, &unit_name);

    rf_take_meta *m = &r->meta;
    memset(m, 0, sizeof *m);
    m->joint_set = RF_JOINTS_CUSTOM;
    m->joint_count = d->joint_count;
    m->face_set = RF_FACE_NONE;
    m->nominal_fps = d->frame_time > 0 ? (float)(1.0 / d->frame_time) : 0.0f;
    for (size_t j = 0; j < d->joint_count; j++) {
        const rf_bvh_joint *jt = &d->joints[j];
        /* Longer names are cut to the take's 47 bytes. */
        size_t nl = strnlen(jt->name, sizeof m->joint_names[j] - 1);
        memcpy(m->joint_names[j], jt->name, nl);
        m->joint_names[j][nl] = '\0';
        m->joint_parents[j] = (int16_t)jt->parent;
        m->joint_offsets[j] = rf_vec3_scale(jt->offset, br->scale);
        end_sites += jt->is_end_site != 0;
    }
    const char *base = strrchr(path, '/');
    snprintf(m->source, sizeof m->source,
             "BVH %.160s: %zu joints + %zu End Sites, %s (%.6g m a unit, rest height %.2f m)",
             base ? base + 1 : path, d->joint_count - end_sites, end_sites, unit_name,
             (double)br->scale, (double)(height * br->scale));
    r->stats.bytes = len;
    r->ops = &bvh_reader_ops;
    r->impl = br;
    br = NULL;
done:
    bvh_reader_free(br);
    return err;
}
