/*
 * pose.c - from rig poses to the avatar's node matrices and skinning
 * palette.
 *
 * The rig (skeleton.h) rests in a T-pose with identity rest rotations, so
 * a rig bone's posed world rotation W is also its turn away from the
 * T-pose. An avatar bone mapped to it takes the same turn in the world:
 *
 *   world(avatar bone) = W * C * B
 *
 * with B its rest world rotation and C the swing that turns its rest
 * direction (towards its one mapped child) onto the rig's rest direction,
 * so an avatar that rests in an A-pose is straightened into the rig's
 * T-pose first. Unmapped nodes keep their rest local transform. Local
 * rotations follow as inverse(world(parent)) * world, translations and
 * scales stay the avatar's own, so the avatar keeps its proportions.
 *
 * Some rigs do not chain the bones as the rig does (RobotExpressive's feet
 * hang from the armature's root for IK): such a bone is carried by the
 * node its rig parent is mapped to ("attach"), so the foot stays at the end
 * of the leg.
 */
#include "viewer.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

/* ---- matrix helpers ---- */

rf_mat4 rf__view_mat4_look_at(rf_vec3 eye, rf_vec3 target, rf_vec3 up)
{
    rf_vec3 f = rf_vec3_normalize(rf_vec3_sub(target, eye));
    rf_vec3 s = rf_vec3_normalize(rf_vec3_cross(f, up));
    rf_vec3 u = rf_vec3_cross(s, f);
    rf_mat4 m = rf_mat4_identity();
    m.m[0][0] = s.x;
    m.m[1][0] = s.y;
    m.m[2][0] = s.z;
    m.m[0][1] = u.x;
    m.m[1][1] = u.y;
    m.m[2][1] = u.z;
    m.m[0][2] = -f.x;
    m.m[1][2] = -f.y;
    m.m[2][2] = -f.z;
    m.m[3][0] = -rf_vec3_dot(s, eye);
    m.m[3][1] = -rf_vec3_dot(u, eye);
    m.m[3][2] = rf_vec3_dot(f, eye);
    return m;
}

rf_mat4 rf__view_mat4_perspective(float fovy, float aspect, float znear, float zfar)
{
    float t = 1.0f / tanf(fovy * 0.5f);
    rf_mat4 m;
    memset(&m, 0, sizeof m);
    m.m[0][0] = t / aspect;
    m.m[1][1] = t;
    m.m[2][2] = (zfar + znear) / (znear - zfar);
    m.m[2][3] = -1.0f;
    m.m[3][2] = 2.0f * zfar * znear / (znear - zfar);
    return m;
}

rf_quat rf__view_mat4_rotation(rf_mat4 m)
{
    rf_mat3 r;
    for (int c = 0; c < 3; c++) {
        rf_vec3 col = rf_vec3_normalize(rf_vec3_make(m.m[c][0], m.m[c][1], m.m[c][2]));
        r.m[c][0] = col.x;
        r.m[c][1] = col.y;
        r.m[c][2] = col.z;
    }
    return rf_quat_from_mat3(r);
}

rf_vec3 rf__view_mat4_translation(rf_mat4 m)
{
    return rf_vec3_make(m.m[3][0], m.m[3][1], m.m[3][2]);
}

/* ---- the poser ---- */

static int poser_is_ancestor(const avatar *av, int anc, int node)
{
    for (int n = av->nodes[node].parent; n >= 0; n = av->nodes[n].parent)
        if (n == anc)
            return 1;
    return 0;
}

/* 1 when name ends in "end" (any case): Blender's and Mixamo's leaf bones. */
static int poser_is_end(const char *name)
{
    size_t n = strlen(name);
    return n >= 3 && (name[n - 3] | 32) == 'e' && (name[n - 2] | 32) == 'n' &&
           (name[n - 1] | 32) == 'd';
}

/*
 * The rest direction of rig bone b on the avatar (da) and on the rig (dr):
 * towards the bone at b's tail joint, else towards its one mapped child;
 * a bone ending in an End Site (the head) points at the avatar's own leaf
 * ("...end") under it. 0 when there is none.
 */
static int poser_direction(const avatar *av, const rf_rig *rig, const rf_vec3 *rig_rest, int b,
                           rf_vec3 *da, rf_vec3 *dr)
{
    int a = av->bone_node[b], to = -1, children = 0, end = -1;
    if (rig->bones[b].tail >= 0)
        for (size_t c = 0; c < rig->count; c++)
            if (rig->bones[c].joint == rig->bones[b].tail && !rig->bones[c].end_site &&
                av->bone_node[c] >= 0 && (int)c != b)
                to = (int)c;
    for (size_t c = (size_t)b + 1; to < 0 && c < rig->count; c++) {
        if (rig->bones[c].parent != (int16_t)b)
            continue;
        if (rig->bones[c].end_site)
            end = (int)c;
        else if (!rig->bones[c].finger && av->bone_node[c] >= 0)
            children++;
    }
    for (size_t c = (size_t)b + 1; to < 0 && children == 1 && c < rig->count; c++)
        if (rig->bones[c].parent == (int16_t)b && !rig->bones[c].end_site &&
            !rig->bones[c].finger && av->bone_node[c] >= 0)
            to = (int)c;
    rf_vec3 from = rf__view_mat4_translation(av->nodes[a].rest);
    if (to >= 0) {
        *da = rf_vec3_sub(rf__view_mat4_translation(av->nodes[av->bone_node[to]].rest), from);
        *dr = rf_vec3_sub(rig_rest[to], rig_rest[b]);
        return 1;
    }
    if (end < 0 || children)
        return 0;
    for (size_t i = (size_t)a + 1; i < av->node_count; i++)
        if (av->nodes[i].parent == a && poser_is_end(av->nodes[i].name)) {
            *da = rf_vec3_sub(rf__view_mat4_translation(av->nodes[i].rest), from);
            *dr = rf_vec3_sub(rig_rest[end], rig_rest[b]);
            return 1;
        }
    return 0;
}

int rf__poser_init(av_poser *p, const avatar *av, const rf_rig *rig)
{
    memset(p, 0, sizeof *p);
    size_t n = av->node_count;
    p->n = n;
    p->bind_rot = calloc(n ? n : 1, sizeof *p->bind_rot);
    p->corr = calloc(n ? n : 1, sizeof *p->corr);
    p->attach = calloc(n ? n : 1, sizeof *p->attach);
    p->world = calloc(n ? n : 1, sizeof *p->world);
    p->global = calloc(n ? n : 1, sizeof *p->global);
    if (!p->bind_rot || !p->corr || !p->attach || !p->world || !p->global) {
        rf__poser_dispose(p);
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    }
    rf_vec3 rig_rest[RF_MAX_JOINTS];
    rf_rig_rest_positions(rig, rig_rest);
    for (size_t i = 0; i < n; i++) {
        p->bind_rot[i] = rf__view_mat4_rotation(av->nodes[i].rest);
        p->corr[i] = rf_quat_identity();
        p->attach[i] = -1;
    }
    p->root_node = -1;
    for (size_t b = 0; b < rig->count; b++) {
        int a = av->bone_node[b];
        if (a < 0)
            continue;
        if (rig->bones[b].parent < 0)
            p->root_node = a;
        rf_vec3 da, dr;
        if (poser_direction(av, rig, rig_rest, (int)b, &da, &dr) && rf_vec3_length(da) > 1e-6f &&
            rf_vec3_length(dr) > 1e-6f)
            p->corr[a] = rf_quat_from_to(da, dr);
        /* The nearest mapped rig ancestor must carry this bone. */
        for (int pb = rig->bones[b].parent; pb >= 0; pb = rig->bones[pb].parent) {
            int pa = av->bone_node[pb];
            if (pa < 0)
                continue;
            if (!poser_is_ancestor(av, pa, a))
                p->attach[a] = pa;
            break;
        }
    }
    rf__poser_apply(p, av, NULL, rf_vec3_make(0, 0, 0));
    return 0;
}

void rf__poser_dispose(av_poser *p)
{
    free(p->bind_rot);
    free(p->corr);
    free(p->attach);
    free(p->world);
    free(p->global);
    memset(p, 0, sizeof *p);
}

void rf__poser_apply(av_poser *p, const avatar *av, const rf_quat *world_rot, rf_vec3 root_delta)
{
    for (size_t i = 0; i < p->n; i++) {
        const av_node *nd = &av->nodes[i];
        int par = nd->parent;
        rf_quat pw = par >= 0 ? p->world[par] : rf_quat_identity();
        rf_quat local = nd->r;
        if (world_rot && nd->rig_bone >= 0) {
            rf_quat w =
                rf_quat_mul(world_rot[nd->rig_bone], rf_quat_mul(p->corr[i], p->bind_rot[i]));
            local = rf_quat_normalize(rf_quat_mul(rf_quat_inverse(pw), w));
        }
        p->world[i] = rf_quat_normalize(rf_quat_mul(pw, local));
        rf_mat4 lm = rf_mat4_from_trs(nd->t, local, nd->s);
        rf_mat4 g = par >= 0 ? rf_mat4_mul(p->global[par], lm) : lm;
        if (world_rot && p->attach[i] >= 0) {
            /* Carried by the attach node: its move since the rest pose. */
            int a = p->attach[i];
            rf_mat4 move = rf_mat4_mul(p->global[a], rf_mat4_inverse(av->nodes[a].rest));
            rf_vec3 at = rf_mat4_mul_point(move, rf__view_mat4_translation(nd->rest));
            g.m[3][0] = at.x;
            g.m[3][1] = at.y;
            g.m[3][2] = at.z;
        }
        if ((int)i == p->root_node) {
            g.m[3][0] += root_delta.x;
            g.m[3][1] += root_delta.y;
            g.m[3][2] += root_delta.z;
        }
        p->global[i] = g;
    }
    for (size_t j = 0; j < av->joint_count && j < AV_MAX_PALETTE; j++)
        p->palette[j] = rf_mat4_mul(p->global[av->joints[j].node], av->joints[j].offset);
}

rf_vec3 rf__poser_node_pos(const av_poser *p, int node)
{
    if (node < 0 || (size_t)node >= p->n)
        return rf_vec3_make(0, 0, 0);
    return rf__view_mat4_translation(p->global[node]);
}
