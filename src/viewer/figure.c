/*
 * figure.c - the built-in mannequin: ellipsoids rigid on the bones of the
 * Mecanim rig in its T-pose, the performer's left tinted blue and the right
 * orange, and a face with morph targets under Mixamo names (ARKit aliases):
 * Jaw_Down, Blink, Smile, Frown, BrowsDown and BrowsUp on each side.
 *
 * This is the one mesh source the viewer swaps when another is wanted
 * (rf__avatar_mannequin in viewer.h).
 */
#include "viewer.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

typedef struct {
    avatar *av;
    av_mesh *m;
    size_t vcap, icap;
} mq_builder;

static int mq_reserve(mq_builder *b, size_t vextra, size_t iextra)
{
    av_mesh *m = b->m;
    if (m->vcount + vextra > b->vcap) {
        size_t cap = b->vcap ? b->vcap : 1024;
        while (cap < m->vcount + vextra)
            cap *= 2;
        float *p = realloc(m->base_pos, cap * 3 * sizeof(float));
        if (p)
            m->base_pos = p;
        float *n = p ? realloc(m->base_nrm, cap * 3 * sizeof(float)) : NULL;
        if (n)
            m->base_nrm = n;
        uint8_t *c = n ? realloc(m->color, cap * 4) : NULL;
        if (c)
            m->color = c;
        uint16_t *j = c ? realloc(m->joints, cap * 4 * sizeof(uint16_t)) : NULL;
        if (j)
            m->joints = j;
        float *w = j ? realloc(m->weights, cap * 4 * sizeof(float)) : NULL;
        if (!w)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        m->weights = w;
        b->vcap = cap;
    }
    if (m->icount + iextra > b->icap) {
        size_t cap = b->icap ? b->icap : 4096;
        while (cap < m->icount + iextra)
            cap *= 2;
        uint32_t *ix = realloc(m->index, cap * sizeof(uint32_t));
        if (!ix)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        m->index = ix;
        b->icap = cap;
    }
    return 0;
}

enum { MQ_SLICES = 20, MQ_STACKS = 12 };

/* An ellipsoid centre + a*x + b*y + c*z over the unit sphere (a: the long
 * axis, its poles at +-a), rigid on palette entry joint. Writes positions
 * only into pos when pos is not NULL (a morph's shape), else appends. */
static int mq_ellipsoid(mq_builder *b, rf_vec3 centre, rf_vec3 a, rf_vec3 bb, rf_vec3 c,
                        const uint8_t rgb[3], int joint, float *pos)
{
    size_t nv = (MQ_STACKS + 1) * (MQ_SLICES + 1);
    int err;
    if (!pos && (err = mq_reserve(b, nv, (size_t)MQ_STACKS * MQ_SLICES * 6)) < 0)
        return err;
    av_mesh *m = b->m;
    size_t v0 = m->vcount;
    float la = rf_vec3_dot(a, a), lb = rf_vec3_dot(bb, bb), lc = rf_vec3_dot(c, c);
    for (int i = 0; i <= MQ_STACKS; i++) {
        float th = RF_PI_F * (float)i / MQ_STACKS;
        for (int k = 0; k <= MQ_SLICES; k++) {
            float ph = 2.0f * RF_PI_F * (float)k / MQ_SLICES;
            float ux = cosf(th), uy = sinf(th) * cosf(ph), uz = sinf(th) * sinf(ph);
            rf_vec3 p = rf_vec3_add(
                centre, rf_vec3_add(rf_vec3_scale(a, ux),
                                    rf_vec3_add(rf_vec3_scale(bb, uy), rf_vec3_scale(c, uz))));
            size_t v = (size_t)i * (MQ_SLICES + 1) + (size_t)k;
            if (pos) {
                pos[3 * v] = p.x;
                pos[3 * v + 1] = p.y;
                pos[3 * v + 2] = p.z;
                continue;
            }
            rf_vec3 n = rf_vec3_normalize(
                rf_vec3_add(rf_vec3_scale(a, ux / la),
                            rf_vec3_add(rf_vec3_scale(bb, uy / lb), rf_vec3_scale(c, uz / lc))));
            size_t w = v0 + v;
            m->base_pos[3 * w] = p.x;
            m->base_pos[3 * w + 1] = p.y;
            m->base_pos[3 * w + 2] = p.z;
            m->base_nrm[3 * w] = n.x;
            m->base_nrm[3 * w + 1] = n.y;
            m->base_nrm[3 * w + 2] = n.z;
            if (rgb)
                memcpy(&m->color[4 * w], rgb, 3);
            m->color[4 * w + 3] = 255;
            m->joints[4 * w] = (uint16_t)joint;
            m->joints[4 * w + 1] = m->joints[4 * w + 2] = m->joints[4 * w + 3] = 0;
            m->weights[4 * w] = 1.0f;
            m->weights[4 * w + 1] = m->weights[4 * w + 2] = m->weights[4 * w + 3] = 0.0f;
        }
    }
    if (pos)
        return 0;
    for (int i = 0; i < MQ_STACKS; i++)
        for (int k = 0; k < MQ_SLICES; k++) {
            uint32_t q0 = (uint32_t)(v0 + (size_t)i * (MQ_SLICES + 1) + (size_t)k);
            uint32_t q1 = q0 + 1, q2 = q0 + MQ_SLICES + 1, q3 = q2 + 1;
            uint32_t tri[6] = {q0, q2, q1, q1, q2, q3};
            memcpy(&m->index[m->icount], tri, sizeof tri);
            m->icount += 6;
        }
    m->vcount += nv;
    return 0;
}

/* An ellipsoid along the segment p0 -> p1 (overhanging by ext at each
 * end) with radii r_fwd (towards +Z, or +Y for a segment along Z) and
 * r_side. */
static int mq_segment(mq_builder *b, rf_vec3 p0, rf_vec3 p1, float ext, float r_fwd, float r_side,
                      const uint8_t rgb[3], int joint)
{
    rf_vec3 d = rf_vec3_sub(p1, p0);
    float len = rf_vec3_length(d);
    if (len < 1e-5f)
        return 0;
    rf_vec3 u = rf_vec3_scale(d, 1.0f / len);
    rf_vec3 ref = fabsf(u.z) > 0.9f ? rf_vec3_make(0, 1, 0) : rf_vec3_make(0, 0, 1);
    rf_vec3 f = rf_vec3_normalize(rf_vec3_sub(ref, rf_vec3_scale(u, rf_vec3_dot(ref, u))));
    rf_vec3 s = rf_vec3_cross(u, f);
    return mq_ellipsoid(b, rf_vec3_lerp(p0, p1, 0.5f), rf_vec3_scale(u, len * 0.5f + ext),
                        rf_vec3_scale(f, r_fwd), rf_vec3_scale(s, r_side), rgb, joint, NULL);
}

/* A morph target over vertices [v0, v0 + nv): the same ellipsoid reshaped
 * (shape != NULL, the new centre and axes) or moved by a function of the
 * base position. */
typedef struct {
    rf_vec3 centre, a, b, c;
} mq_shape;

static int mq_morph(mq_builder *b, const char *name, size_t v0, size_t nv, const mq_shape *shape,
                    rf_vec3 (*move)(rf_vec3 p, const float *k), const float *k)
{
    av_mesh *m = b->m;
    av_morph *mo = realloc(m->morphs, (m->morph_count + 1) * sizeof *mo);
    if (!mo)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    m->morphs = mo;
    mo = &m->morphs[m->morph_count];
    memset(mo, 0, sizeof *mo);
    rf__avatar_copy_name(mo->name, sizeof mo->name, name);
    mo->deltas = rf__avatar_calloc(nv, sizeof *mo->deltas);
    float *pos = rf__avatar_calloc(nv, 3 * sizeof(float));
    if (!mo->deltas || !pos) {
        free(mo->deltas);
        free(pos);
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    }
    m->morph_count++;
    if (shape)
        mq_ellipsoid(b, shape->centre, shape->a, shape->b, shape->c, NULL, 0, pos);
    for (size_t i = 0; i < nv; i++) {
        const float *bp = &m->base_pos[3 * (v0 + i)];
        rf_vec3 p = rf_vec3_make(bp[0], bp[1], bp[2]);
        rf_vec3 q = shape ? rf_vec3_make(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]) : move(p, k);
        av_delta d = {(uint32_t)(v0 + i), {q.x - p.x, q.y - p.y, q.z - p.z}, {0, 0, 0}};
        if (fabsf(d.dpos[0]) + fabsf(d.dpos[1]) + fabsf(d.dpos[2]) > 1e-7f)
            mo->deltas[mo->count++] = d;
    }
    free(pos);
    return 0;
}

/* Mouth corners: k = {centre x, centre y, half width, side (+1 left, -1
 * right), lift}: the corner on that side moves by lift * (x/width)^2. */
static rf_vec3 mq_corner(rf_vec3 p, const float *k)
{
    float lx = (p.x - k[0]) / k[2] * k[3];
    if (lx > 0)
        p.y += k[4] * lx * lx;
    return p;
}

/* A plain move by k = {dx, dy, dz}. */
static rf_vec3 mq_shift(rf_vec3 p, const float *k)
{
    return rf_vec3_add(p, rf_vec3_make(k[0], k[1], k[2]));
}

static const uint8_t mq_body[3] = {188, 194, 204}, mq_left[3] = {160, 190, 226},
                     mq_right[3] = {228, 184, 150}, mq_skin[3] = {222, 200, 182},
                     mq_dark[3] = {40, 32, 34};

/* The face's morph targets by Mixamo name, and their ARKit aliases. */
static const char *const mq_aliases[][2] = {{"Jaw_Down", "jawOpen"},
                                            {"Blink_Left", "eyeBlinkLeft"},
                                            {"Blink_Right", "eyeBlinkRight"},
                                            {"Smile_Left", "mouthSmileLeft"},
                                            {"Smile_Right", "mouthSmileRight"},
                                            {"Frown_Left", "mouthFrownLeft"},
                                            {"Frown_Right", "mouthFrownRight"},
                                            {"BrowsDown_Left", "browDownLeft"},
                                            {"BrowsDown_Right", "browDownRight"},
                                            {"BrowsUp_Left", "browOuterUpLeft"},
                                            {"BrowsUp_Right", "browOuterUpRight"}};

static int mq_face(mq_builder *b, rf_vec3 hc, int joint)
{
    int err;
    /* head, nose */
    if ((err = mq_ellipsoid(b, hc, rf_vec3_make(0, 0.115f, 0), rf_vec3_make(0.094f, 0, 0),
                            rf_vec3_make(0, 0, 0.104f), mq_skin, joint, NULL)) < 0 ||
        (err = mq_ellipsoid(b, rf_vec3_add(hc, rf_vec3_make(0, -0.008f, 0.1f)),
                            rf_vec3_make(0, 0.022f, 0), rf_vec3_make(0.012f, 0, 0),
                            rf_vec3_make(0, 0, 0.016f), mq_skin, joint, NULL)) < 0)
        return err;
    size_t nv = (MQ_STACKS + 1) * (MQ_SLICES + 1);
    /* eyes and brows, left (+X) first */
    for (int side = 0; side < 2; side++) {
        float sx = side == 0 ? 1.0f : -1.0f;
        const char *suffix = side == 0 ? "Left" : "Right";
        char name[AV_NAME];
        rf_vec3 ec = rf_vec3_add(hc, rf_vec3_make(sx * 0.036f, 0.018f, 0.087f));
        size_t v0 = b->m->vcount;
        if ((err = mq_ellipsoid(b, ec, rf_vec3_make(0, 0.013f, 0), rf_vec3_make(0.016f, 0, 0),
                                rf_vec3_make(0, 0, 0.012f), mq_dark, joint, NULL)) < 0)
            return err;
        mq_shape closed = {rf_vec3_add(ec, rf_vec3_make(0, -0.004f, 0)),
                           rf_vec3_make(0, 0.0015f, 0), rf_vec3_make(0.017f, 0, 0),
                           rf_vec3_make(0, 0, 0.012f)};
        snprintf(name, sizeof name, "Blink_%s", suffix);
        if ((err = mq_morph(b, name, v0, nv, &closed, NULL, NULL)) < 0)
            return err;
        rf_vec3 bc = rf_vec3_add(hc, rf_vec3_make(sx * 0.038f, 0.047f, 0.088f));
        v0 = b->m->vcount;
        if ((err = mq_ellipsoid(b, bc, rf_vec3_make(0.021f, 0, 0), rf_vec3_make(0, 0.0045f, 0),
                                rf_vec3_make(0, 0, 0.01f), mq_dark, joint, NULL)) < 0)
            return err;
        const float down[3] = {0, -0.012f, 0}, up[3] = {0, 0.016f, 0};
        snprintf(name, sizeof name, "BrowsDown_%s", suffix);
        if ((err = mq_morph(b, name, v0, nv, NULL, mq_shift, down)) < 0)
            return err;
        snprintf(name, sizeof name, "BrowsUp_%s", suffix);
        if ((err = mq_morph(b, name, v0, nv, NULL, mq_shift, up)) < 0)
            return err;
    }
    /* the mouth: a dark slot that opens downwards */
    rf_vec3 mc = rf_vec3_add(hc, rf_vec3_make(0, -0.05f, 0.082f));
    size_t v0 = b->m->vcount;
    if ((err = mq_ellipsoid(b, mc, rf_vec3_make(0.033f, 0, 0), rf_vec3_make(0, 0.006f, 0),
                            rf_vec3_make(0, 0, 0.016f), mq_dark, joint, NULL)) < 0)
        return err;
    mq_shape open = {rf_vec3_add(mc, rf_vec3_make(0, -0.016f, 0.002f)), rf_vec3_make(0.029f, 0, 0),
                     rf_vec3_make(0, 0.026f, 0), rf_vec3_make(0, 0, 0.016f)};
    if ((err = mq_morph(b, "Jaw_Down", v0, nv, &open, NULL, NULL)) < 0)
        return err;
    for (int side = 0; side < 2; side++) {
        float sx = side == 0 ? 1.0f : -1.0f;
        const float smile[5] = {mc.x, mc.y, 0.033f, sx, 0.014f};
        const float frown[5] = {mc.x, mc.y, 0.033f, sx, -0.012f};
        if ((err = mq_morph(b, side == 0 ? "Smile_Left" : "Smile_Right", v0, nv, NULL, mq_corner,
                            smile)) < 0 ||
            (err = mq_morph(b, side == 0 ? "Frown_Left" : "Frown_Right", v0, nv, NULL, mq_corner,
                            frown)) < 0)
            return err;
    }
    for (size_t i = 0; i < sizeof mq_aliases / sizeof mq_aliases[0]; i++)
        if ((err = rf__avatar_add_rule(b->av, mq_aliases[i][0], mq_aliases[i][0], 1.0f)) < 0 ||
            (err = rf__avatar_add_rule(b->av, mq_aliases[i][0], mq_aliases[i][1], 1.0f)) < 0)
            return err;
    return 0;
}

/* Segment radii of the mannequin's limbs and trunk: bone, the bone its
 * segment ends at, overhang, forward and side radii. */
static const struct {
    const char *bone, *end;
    float ext, r_fwd, r_side;
} mq_segments[] = {
    {"Spine", "Chest", 0.03f, 0.095f, 0.135f},
    {"Chest", "Neck", 0.04f, 0.105f, 0.165f},
    {"Neck", "Head", 0.05f, 0.048f, 0.048f},
    {"LeftShoulder", "LeftUpperArm", 0.03f, 0.05f, 0.05f},
    {"LeftUpperArm", "LeftLowerArm", 0.02f, 0.055f, 0.05f},
    {"LeftLowerArm", "LeftHand", 0.02f, 0.043f, 0.038f},
    {"LeftUpperLeg", "LeftLowerLeg", 0.03f, 0.08f, 0.075f},
    {"LeftLowerLeg", "LeftFoot", 0.02f, 0.06f, 0.055f},
    {"RightShoulder", "RightUpperArm", 0.03f, 0.05f, 0.05f},
    {"RightUpperArm", "RightLowerArm", 0.02f, 0.055f, 0.05f},
    {"RightLowerArm", "RightHand", 0.02f, 0.043f, 0.038f},
    {"RightUpperLeg", "RightLowerLeg", 0.03f, 0.08f, 0.075f},
    {"RightLowerLeg", "RightFoot", 0.02f, 0.06f, 0.055f},
};

int rf__avatar_figure(avatar *out, const rf_rig *rig)
{
    int err = 0;
    avatar av;
    memset(&av, 0, sizeof av);
    for (size_t i = 0; i < RF_MAX_JOINTS; i++)
        av.bone_node[i] = -1;
    rf__avatar_copy_name(av.name, sizeof av.name, "mannequin");
    rf_vec3 rest[RF_MAX_JOINTS];
    rf_rig_rest_positions(rig, rest);
    av.nodes = rf__avatar_calloc(rig->count, sizeof *av.nodes);
    av.joints = rf__avatar_calloc(AV_MAX_PALETTE, sizeof *av.joints);
    av.meshes = rf__avatar_calloc(1, sizeof *av.meshes);
    if (!av.nodes || !av.joints || !av.meshes) {
        err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        goto done;
    }
    /* The rig's bones are the nodes; the feet stand on y = 0. */
    float floor_y = 0;
    for (size_t i = 0; i < rig->count; i++)
        floor_y = fminf(floor_y, rest[i].y);
    floor_y -= 0.035f;
    for (size_t i = 0; i < rig->count; i++) {
        av_node *n = &av.nodes[i];
        rf__avatar_copy_name(n->name, sizeof n->name, rig->bones[i].name);
        n->parent = rig->bones[i].parent;
        n->t = rig->bones[i].offset;
        if (n->parent < 0)
            n->t.y -= floor_y;
        n->r = rf_quat_identity();
        n->s = rf_vec3_make(1, 1, 1);
        rest[i].y -= floor_y;
        n->rest = rf__avatar_mat4_translate(rest[i]);
        n->rig_bone = -1;
        if (!rig->bones[i].end_site)
            av.bone_node[i] = (int)i;
    }
    av.node_count = rig->count;
    av.mesh_count = 1;
    mq_builder b = {&av, &av.meshes[0], 0, 0};
    int joint_of[RF_MAX_JOINTS];
    for (size_t i = 0; i < rig->count; i++) {
        rf_mat4 off = rf__avatar_mat4_translate(rf_vec3_scale(rest[i], -1.0f));
        joint_of[i] = -1;
        if (rig->bones[i].end_site || rig->bones[i].finger)
            continue;
        if ((joint_of[i] = rf__avatar_joint(&av, (int)i, &off)) < 0) {
            err = joint_of[i];
            goto done;
        }
    }
#define BONE(name) rf_rig_find(rig, name)
    int hips = BONE("Hips"), head = BONE("Head"), head_end = BONE("Head_End");
    if (hips < 0 || head < 0 || head_end < 0) {
        err = rf_error_set(RF_EINVAL, NULL, 0, 0, "the mannequin needs a Mecanim rig");
        goto done;
    }
    if ((err = mq_ellipsoid(&b, rf_vec3_add(rest[hips], rf_vec3_make(0, -0.035f, 0)),
                            rf_vec3_make(0, 0.1f, 0), rf_vec3_make(0.15f, 0, 0),
                            rf_vec3_make(0, 0, 0.1f), mq_body, joint_of[hips], NULL)) < 0)
        goto done;
    for (size_t i = 0; i < sizeof mq_segments / sizeof mq_segments[0]; i++) {
        int s = BONE(mq_segments[i].bone), e = BONE(mq_segments[i].end);
        if (s < 0 || e < 0 || joint_of[s] < 0)
            continue;
        int side = rig->bones[s].side;
        const uint8_t *rgb = side == RF_LEFT ? mq_left : side == RF_RIGHT ? mq_right : mq_body;
        if ((err = mq_segment(&b, rest[s], rest[e], mq_segments[i].ext, mq_segments[i].r_fwd,
                              mq_segments[i].r_side, rgb, joint_of[s])) < 0)
            goto done;
        /* a ball at the far joint keeps a bent limb closed */
        if (rig->bones[e].side != RF_SIDE_CENTRE && joint_of[e] >= 0 &&
            (err = mq_ellipsoid(&b, rest[e], rf_vec3_make(0, mq_segments[i].r_side * 0.95f, 0),
                                rf_vec3_make(mq_segments[i].r_side * 0.95f, 0, 0),
                                rf_vec3_make(0, 0, mq_segments[i].r_fwd * 0.95f), rgb, joint_of[e],
                                NULL)) < 0)
            goto done;
    }
    for (int side = 0; side < 2; side++) {
        const char *hand = side == 0 ? "LeftHand" : "RightHand";
        const char *foot = side == 0 ? "LeftFoot" : "RightFoot";
        const char *toe = side == 0 ? "LeftToes_End" : "RightToes_End";
        const uint8_t *rgb = side == 0 ? mq_left : mq_right;
        int h = BONE(hand), f = BONE(foot), t = BONE(toe);
        float sx = side == 0 ? 1.0f : -1.0f;
        if (h >= 0 && joint_of[h] >= 0 &&
            (err = mq_ellipsoid(&b, rf_vec3_add(rest[h], rf_vec3_make(sx * 0.07f, -0.004f, 0.004f)),
                                rf_vec3_make(0.078f, 0, 0), rf_vec3_make(0, 0.03f, 0),
                                rf_vec3_make(0, 0, 0.048f), rgb, joint_of[h], NULL)) < 0)
            goto done;
        if (f >= 0 && t >= 0 && joint_of[f] >= 0) {
            rf_vec3 c = rf_vec3_lerp(rest[f], rest[t], 0.45f);
            c.y = 0.038f;
            float half = (rest[t].z - rest[f].z) * 0.5f + 0.07f;
            if ((err = mq_ellipsoid(&b, c, rf_vec3_make(0, 0, half), rf_vec3_make(0, 0.038f, 0),
                                    rf_vec3_make(0.05f, 0, 0), rgb, joint_of[f], NULL)) < 0)
                goto done;
        }
    }
    rf_vec3 hc = rf_vec3_add(rest[head_end], rf_vec3_make(0, 0.01f, 0.0f));
    if ((err = mq_face(&b, hc, joint_of[head])) < 0)
        goto done;
#undef BONE
    av_mesh *m = &av.meshes[0];
    m->pos = rf__avatar_calloc(m->vcount, 3 * sizeof(float));
    m->nrm = rf__avatar_calloc(m->vcount, 3 * sizeof(float));
    m->morph_weight = rf__avatar_calloc(m->morph_count, sizeof(float));
    if (!m->pos || !m->nrm || !m->morph_weight) {
        err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        goto done;
    }
    rf__avatar_mesh_morph(m);
done:
    if (err < 0)
        rf__avatar_dispose(&av);
    else
        *out = av;
    return err;
}
