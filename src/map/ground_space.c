/*
 * ground_space.c - the standard space of the exports (ground.h): the floor
 * at y = 0, the performer's first position the origin, their facing the
 * target's forward axis; a rigid transform put on a solved motion's root.
 */
#include <math.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"
#include "reflecta/ground.h"
#include "reflecta/kinect.h"

#define SPACE_FIRST_US 1000000 /* the first position and facing: the first second */
#define SPACE_FIRST_N  30      /* at most this many samples of it */

void rf_ground_plane_to_export(float out[4], const float plane[4], int mirror)
{
    rf_vec3 n = rf_solve_map_position(rf_vec3_make(plane[0], plane[1], plane[2]), mirror);
    out[0] = n.x;
    out[1] = n.y;
    out[2] = n.z;
    out[3] = plane[3];
}

void rf_ground_plane_apply(float out[4], const float plane[4], const rf_ground_space *space)
{
    rf_vec3 n = rf_quat_rotate(space->rot, rf_vec3_make(plane[0], plane[1], plane[2]));
    float d = plane[3] - rf_vec3_dot(n, space->shift);
    out[0] = n.x;
    out[1] = n.y;
    out[2] = n.z;
    out[3] = d;
}

static int usable(const rf_joint *j)
{
    return j->state != RF_TRACK_NOT_TRACKED && rf_vec3_is_finite(j->pos);
}

int rf_ground_space_make(rf_ground_space *out, const rf_take *take, uint64_t body_id,
                         const float plane[4], int mirror, rf_vec3 forward)
{
    if (take->meta.joint_set != RF_JOINTS_KINECT2)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "the standard space needs a Kinect take");
    rf_vec3 pos = rf_vec3_make(0, 0, 0), lr = rf_vec3_make(0, 0, 0);
    size_t npos = 0, seen = 0;
    int64_t t0 = 0;
    for (size_t f = 0; f < take->count && seen < SPACE_FIRST_N; f++) {
        const rf_frame *fr = &take->frames[f];
        if (!(fr->flags & RF_FRAME_BODY))
            continue;
        const rf_body *b = NULL;
        for (uint32_t k = 0; k < fr->body_count && !b; k++)
            if (fr->bodies[k].id == body_id && fr->bodies[k].state != RF_TRACK_NOT_TRACKED)
                b = &fr->bodies[k];
        if (!b)
            continue;
        if (seen == 0)
            t0 = fr->t_us;
        else if (fr->t_us - t0 > SPACE_FIRST_US)
            break;
        seen++;
        const rf_joint *j = b->joints;
        if (usable(&j[RF_KJ_SPINE_BASE])) {
            pos = rf_vec3_add(pos, j[RF_KJ_SPINE_BASE].pos);
            npos++;
        }
        static const int pairs[2][2] = {{RF_KJ_HIP_LEFT, RF_KJ_HIP_RIGHT},
                                        {RF_KJ_SHOULDER_LEFT, RF_KJ_SHOULDER_RIGHT}};
        for (int p = 0; p < 2; p++)
            if (usable(&j[pairs[p][0]]) && usable(&j[pairs[p][1]]))
                lr = rf_vec3_add(lr, rf_vec3_sub(j[pairs[p][0]].pos, j[pairs[p][1]].pos));
    }
    if (seen == 0)
        return rf_error_set(RF_ENOTFOUND, NULL, 0, 0, "body %llu never appears",
                            (unsigned long long)body_id);
    float pe[4];
    rf_ground_plane_to_export(pe, plane, mirror);
    rf_vec3 up = rf_vec3_make(0, 1, 0);
    rf_quat level = rf_quat_from_to(rf_vec3_make(pe[0], pe[1], pe[2]), up);
    /* The rig's left minus its right: with mirroring the performer's right. */
    rf_vec3 lr_rig = rf_solve_map_position(lr, mirror);
    if (mirror)
        lr_rig = rf_vec3_scale(lr_rig, -1.0f);
    rf_vec3 face = rf_vec3_cross(rf_quat_rotate(level, lr_rig), up);
    face.y = 0;
    rf_vec3 want = rf_vec3_make(forward.x, 0, forward.z);
    rf_quat yaw = rf_quat_identity();
    if (rf_vec3_length(face) > 1e-3f && rf_vec3_length(want) > 1e-3f) {
        face = rf_vec3_normalize(face);
        want = rf_vec3_normalize(want);
        float ang = atan2f(rf_vec3_cross(face, want).y, rf_vec3_dot(face, want));
        yaw = rf_quat_from_axis_angle(up, ang);
    }
    out->rot = rf_quat_normalize(rf_quat_mul(yaw, level));
    rf_vec3 first = npos ? rf_vec3_scale(pos, 1.0f / (float)npos) : rf_vec3_make(0, 0, 0);
    rf_vec3 p0 = rf_quat_rotate(out->rot, rf_solve_map_position(first, mirror));
    out->shift = rf_vec3_make(-p0.x, pe[3], -p0.z);
    return 0;
}

void rf_ground_space_apply(rf_motion *m, const rf_ground_space *space)
{
    if (m->rig.count == 0)
        return;
    rf_vec3 off = m->rig.bones[0].offset;
    for (size_t i = 0; i < m->count; i++) {
        rf_vec3 w = rf_vec3_add(m->root[i], off);
        w = rf_vec3_add(rf_quat_rotate(space->rot, w), space->shift);
        m->root[i] = rf_vec3_sub(w, off);
        rf_quat *q = &m->local[i * m->rig.count];
        *q = rf_quat_normalize(rf_quat_mul(space->rot, *q));
    }
}
