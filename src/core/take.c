/*
 * take.c - frames, takes and their metadata.
 */
#include "reflecta/take.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "names.h"
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

void rf_take_meta_init_kinect(rf_take_meta *meta)
{
    memset(meta, 0, sizeof *meta);
    meta->joint_set = RF_JOINTS_KINECT2;
    meta->joint_count = RF_KJ_COUNT;
    for (int i = 0; i < RF_KJ_COUNT; i++) {
        strcpy(meta->joint_names[i], rf_kinect_joint_name(i));
        meta->joint_parents[i] = (int16_t)rf_kinect_joint_parent(i);
    }
    meta->face_set = RF_FACE_NONE;
}

void rf_take_meta_set_face(rf_take_meta *meta, rf_face_set set)
{
    meta->face_set = set;
    meta->face_channel_count = 0;
    if (set == RF_FACE_KINECT17) {
        meta->face_channel_count = RF_KF_COUNT;
        for (int i = 0; i < RF_KF_COUNT; i++)
            strcpy(meta->face_channel_names[i], rf_kinect_face_unit_name(i));
    } else if (set == RF_FACE_ARKIT52) {
        meta->face_channel_count = NAMES_ARKIT52_COUNT;
        for (int i = 0; i < NAMES_ARKIT52_COUNT; i++)
            strcpy(meta->face_channel_names[i], rf__names_arkit52[i]);
    } else if (set == RF_FACE_VRM) {
        meta->face_channel_count = NAMES_VRM_COUNT;
        for (int i = 0; i < NAMES_VRM_COUNT; i++)
            strcpy(meta->face_channel_names[i], rf__names_vrm[i]);
    }
}

size_t rf_take_meta_order(const rf_take_meta *meta, int *order)
{
    size_t n = meta->joint_count, placed = 0;
    unsigned char done[RF_MAX_JOINTS] = {0};
    if (n > RF_MAX_JOINTS)
        return 0;
    /* Repeated passes; n passes at most for any acyclic parent array. */
    for (size_t pass = 0; pass < n && placed < n; pass++) {
        for (size_t i = 0; i < n; i++) {
            int p = meta->joint_parents[i];
            if (done[i] || (p >= 0 && !done[p]))
                continue;
            done[i] = 1;
            order[placed++] = (int)i;
        }
    }
    return placed == n ? n : 0;
}

int rf_take_meta_validate(const rf_take_meta *meta)
{
    int order[RF_MAX_JOINTS];
    if (meta->joint_count < 1 || meta->joint_count > RF_MAX_JOINTS)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "joint count %zu outside 1..%d",
                            meta->joint_count, RF_MAX_JOINTS);
    for (size_t i = 0; i < meta->joint_count; i++) {
        int p = meta->joint_parents[i];
        if (p < -1 || p >= (int)meta->joint_count || p == (int)i)
            return rf_error_set(RF_EINVAL, NULL, 0, 0, "joint %zu has invalid parent %d", i, p);
    }
    if (rf_take_meta_order(meta, order) == 0)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "joint hierarchy has a cycle");
    if (meta->face_channel_count > RF_MAX_FACE_CHANNELS)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "face channel count %zu over %d",
                            meta->face_channel_count, RF_MAX_FACE_CHANNELS);
    if (!(meta->nominal_fps >= 0.0f && meta->nominal_fps < 100000.0f))
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "nominal fps %g out of range",
                            (double)meta->nominal_fps);
    return 0;
}

int rf_take_meta_joint_index(const rf_take_meta *meta, const char *name)
{
    for (size_t i = 0; i < meta->joint_count; i++)
        if (strcmp(meta->joint_names[i], name) == 0)
            return (int)i;
    return -1;
}

/* ---- frames ---- */

static void body_reset(rf_body *b, uint64_t id, size_t joint_count)
{
    b->id = id;
    b->state = RF_TRACK_TRACKED;
    b->hand_state[0] = b->hand_state[1] = RF_HAND_UNKNOWN;
    b->hand_conf[0] = b->hand_conf[1] = RF_CONF_LOW;
    b->contact = 0;
    for (size_t j = 0; j < joint_count; j++) {
        b->joints[j].pos = rf_vec3_make(0, 0, 0);
        b->joints[j].rot = rf_quat_identity();
        b->joints[j].state = RF_TRACK_NOT_TRACKED;
        b->joints[j].flags = 0;
        b->joints[j].pad_ = 0;
    }
}

int rf_frame_init(rf_frame *frame, size_t joint_count)
{
    memset(frame, 0, sizeof *frame);
    if (joint_count == 0 || joint_count > RF_MAX_JOINTS)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "joint count %zu outside 1..%d", joint_count,
                            RF_MAX_JOINTS);
    frame->joint_pool_ = calloc(RF_MAX_BODIES * joint_count, sizeof(rf_joint));
    if (!frame->joint_pool_)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for a frame");
    frame->joint_count_ = joint_count;
    for (int i = 0; i < RF_MAX_BODIES; i++)
        frame->bodies[i].joints = frame->joint_pool_ + (size_t)i * joint_count;
    rf_frame_clear(frame);
    return 0;
}

void rf_frame_dispose(rf_frame *frame)
{
    free(frame->joint_pool_);
    memset(frame, 0, sizeof *frame);
}

void rf_frame_clear(rf_frame *frame)
{
    frame->t_us = 0;
    frame->flags = 0;
    frame->body_count = 0;
    memset(&frame->face, 0, sizeof frame->face);
    frame->face.head_rot = rf_quat_identity();
    frame->face.quality = -1.0f;
}

rf_body *rf_frame_add_body(rf_frame *frame, uint64_t id)
{
    if (frame->body_count >= RF_MAX_BODIES || !frame->bodies[frame->body_count].joints)
        return NULL;
    rf_body *b = &frame->bodies[frame->body_count++];
    body_reset(b, id, frame->joint_count_);
    return b;
}

void rf_frame_copy(rf_frame *dst, const rf_frame *src)
{
    size_t jc = dst->joint_count_ < src->joint_count_ ? dst->joint_count_ : src->joint_count_;
    dst->t_us = src->t_us;
    dst->flags = src->flags;
    dst->body_count = src->body_count;
    dst->face = src->face;
    for (uint32_t i = 0; i < src->body_count; i++) {
        rf_joint *joints = dst->bodies[i].joints;
        dst->bodies[i] = src->bodies[i];
        dst->bodies[i].joints = joints;
        memcpy(joints, src->bodies[i].joints, jc * sizeof(rf_joint));
    }
}

int rf_frame_first_tracked_body(const rf_frame *frame)
{
    for (uint32_t i = 0; i < frame->body_count; i++)
        if (frame->bodies[i].state != RF_TRACK_NOT_TRACKED)
            return (int)i;
    return -1;
}

size_t rf_frame_sanitize(rf_frame *frame, const rf_take_meta *meta)
{
    size_t repairs = 0;
    size_t jc = meta->joint_count < frame->joint_count_ ? meta->joint_count : frame->joint_count_;
    for (uint32_t b = 0; b < frame->body_count; b++) {
        for (size_t j = 0; j < jc; j++) {
            rf_joint *jt = &frame->bodies[b].joints[j];
            if (jt->state > RF_TRACK_TRACKED) {
                jt->state = RF_TRACK_NOT_TRACKED;
                repairs++;
            }
            if (!rf_vec3_is_finite(jt->pos)) {
                jt->pos = rf_vec3_make(0, 0, 0);
                jt->state = RF_TRACK_NOT_TRACKED;
                repairs++;
            }
            if (jt->flags & RF_JOINT_HAS_ROT) {
                float len = rf_quat_length(jt->rot);
                if (!rf_quat_is_finite(jt->rot) || !(len > 1e-6f)) {
                    jt->flags &= (uint8_t)~RF_JOINT_HAS_ROT;
                    jt->rot = rf_quat_identity();
                    repairs++;
                } else if (fabsf(len - 1.0f) > 1e-3f) {
                    jt->rot = rf_quat_normalize(jt->rot);
                    repairs++;
                } else if (fabsf(len - 1.0f) > 1e-5f) {
                    /* Print-precision drift: normalize quietly; closer ones
                     * stay bit-exact so round trips are lossless. */
                    jt->rot = rf_quat_normalize(jt->rot);
                }
            }
        }
    }
    if (frame->flags & RF_FRAME_FACE) {
        size_t fc = meta->face_channel_count;
        for (size_t i = 0; i < fc && i < RF_MAX_FACE_CHANNELS; i++) {
            if (!isfinite(frame->face.weights[i])) {
                frame->face.weights[i] = 0.0f;
                repairs++;
            }
        }
        if (frame->face.has_head &&
            (!rf_vec3_is_finite(frame->face.head_pos) || !rf_quat_is_finite(frame->face.head_rot) ||
             !(rf_quat_length(frame->face.head_rot) > 1e-6f))) {
            frame->face.has_head = 0;
            frame->face.head_pos = rf_vec3_make(0, 0, 0);
            frame->face.head_rot = rf_quat_identity();
            repairs++;
        }
        if (!isfinite(frame->face.quality)) {
            frame->face.quality = -1.0f;
            repairs++;
        }
    }
    return repairs;
}

/* ---- takes in memory ---- */

int rf_take_init(rf_take *take, const rf_take_meta *meta)
{
    memset(take, 0, sizeof *take);
    take->meta = *meta;
    return 0;
}

int rf_take_append(rf_take *take, const rf_frame *frame)
{
    if (take->count == take->capacity_) {
        size_t cap = take->capacity_ ? take->capacity_ * 2 : 256;
        rf_frame *nf = realloc(take->frames, cap * sizeof *nf);
        if (!nf)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for %zu frames", cap);
        take->frames = nf;
        take->capacity_ = cap;
    }
    size_t jc = take->meta.joint_count;
    rf_frame *dst = &take->frames[take->count];
    memset(dst, 0, sizeof *dst);
    /* Exactly the joints the bodies need: takes can be long. */
    size_t nb = frame->body_count ? frame->body_count : 1;
    dst->joint_pool_ = malloc(nb * jc * sizeof(rf_joint));
    if (!dst->joint_pool_)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for a frame");
    dst->joint_count_ = jc;
    for (uint32_t i = 0; i < RF_MAX_BODIES; i++)
        dst->bodies[i].joints = i < nb ? dst->joint_pool_ + (size_t)i * jc : NULL;
    rf_frame_copy(dst, frame);
    take->count++;
    return 0;
}

void rf_take_dispose(rf_take *take)
{
    for (size_t i = 0; i < take->count; i++)
        free(take->frames[i].joint_pool_);
    free(take->frames);
    memset(take, 0, sizeof *take);
}
