/*
 * mocap_write.c - the .mocap v2 writer (the format: mocap.c): the header
 * record, then one quantized, delta-coded frame record a frame, flushed
 * every 100 ms of capture time, so that a recording killed at any point
 * keeps its complete frames; FaceChannels records for channels added
 * mid-take.
 */
#include <stdio.h>
#include <sys/types.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "io_impl.h"
#include "mocap_impl.h"
#include "reflecta/version.h"
#include "reflecta/sys/error.h"
#include "mocap.pb-c.h"

/* ---- varints ---- */

static size_t varint_put(uint8_t *out, uint64_t v)
{
    size_t n = 0;
    while (v >= 0x80) {
        out[n++] = (uint8_t)(v | 0x80);
        v >>= 7;
    }
    out[n++] = (uint8_t)v;
    return n;
}

/* ======================================================================
 * Writer
 * ====================================================================== */

typedef struct {
    rf_writer *w;
    size_t jc, fc;
    mocap_coder coder;
    int have_t;
    int64_t last_t;
    int64_t flush_t;
    uint64_t frames; /* frame records written */
    /* Message scratch, allocated once at open. */
    Reflecta__Mocap__Frame msg;
    Reflecta__Mocap__Body bodies[RF_MAX_BODIES];
    Reflecta__Mocap__Body *body_ptrs[RF_MAX_BODIES];
    uint32_t *joint_state; /* RF_MAX_BODIES * jc */
    int32_t *position;     /* RF_MAX_BODIES * 3 * jc */
    int32_t *rotation;     /* RF_MAX_BODIES * 4 * jc */
    Reflecta__Mocap__Face face;
    int32_t head_position[3];
    int32_t head_rotation[4];
    int32_t weights[RF_MAX_FACE_CHANNELS];
    uint8_t *buf;
    size_t cap;
} mocap_writer;

static void mocap_writer_free(void *impl)
{
    mocap_writer *mw = impl;
    if (!mw)
        return;
    rf__mocap_coder_dispose(&mw->coder);
    free(mw->joint_state);
    free(mw->position);
    free(mw->rotation);
    free(mw->buf);
    free(mw);
}

/* Quantizes v with scale; -1 when it is not finite or out of range. */
static int quantize(double v, double scale, int32_t *out)
{
    double q = round(v * scale);
    if (!(fabs(q) <= MOCAP_MAX_QUANTIZED))
        return -1;
    *out = (int32_t)q;
    return 0;
}

/* Writes one record: tag, varint length, then the message packed. */
static int writer_put_record(mocap_writer *mw, uint8_t tag, const ProtobufCMessage *msg)
{
    size_t len = protobuf_c_message_get_packed_size(msg);
    if (len > MOCAP_MAX_RECORD)
        return rf_error_set(RF_ERANGE, mw->w->path, 0, 0, "record of %zu bytes over the %u limit",
                            len, MOCAP_MAX_RECORD);
    if (len + 16 > mw->cap) {
        /* Only while the largest record so far grows: not per frame. */
        size_t cap = (len + 16) * 2;
        uint8_t *nb = realloc(mw->buf, cap);
        if (!nb)
            return rf_error_set(RF_ENOMEM, mw->w->path, 0, 0, "out of memory");
        mw->buf = nb;
        mw->cap = cap;
    }
    size_t head = 0;
    mw->buf[head++] = tag;
    mw->buf[head++] = MOCAP_TAG_HIGH;
    head += varint_put(mw->buf + head, len);
    protobuf_c_message_pack(msg, mw->buf + head);
    if (fwrite(mw->buf, 1, head + len, mw->w->fp) != head + len)
        return rf__io_write_error(mw->w->path, mw->w->fp, "write failed");
    return 0;
}

static int writer_flush(mocap_writer *mw)
{
    if (fflush(mw->w->fp) != 0)
        return rf__io_write_error(mw->w->path, mw->w->fp, "write failed");
    return 0;
}

static int writer_put_header(mocap_writer *mw)
{
    const rf_take_meta *m = &mw->w->meta;
    Reflecta__Mocap__Header h = REFLECTA__MOCAP__HEADER__INIT;
    char *joint_names[RF_MAX_JOINTS];
    int32_t parents[RF_MAX_JOINTS];
    float offsets[3 * RF_MAX_JOINTS];
    char *face_names[RF_MAX_FACE_CHANNELS];
    int any_offset = 0;

    h.magic = (char *)MOCAP_MAGIC;
    h.has_version = 1;
    h.version = MOCAP_VERSION;
    h.source = (char *)m->source;
    h.has_start_unix_us = m->start_unix_us != 0;
    h.start_unix_us = m->start_unix_us;
    h.has_nominal_fps = m->nominal_fps != 0.0f;
    h.nominal_fps = m->nominal_fps;
    h.has_clock_origin = m->clock_origin != 0;
    h.clock_origin = m->clock_origin;
    h.has_clock_tick_ns = m->clock_tick_ns != 0;
    h.clock_tick_ns = m->clock_tick_ns;
    h.has_joint_set = 1;
    h.joint_set = (uint32_t)m->joint_set;
    for (size_t j = 0; j < mw->jc; j++) {
        joint_names[j] = (char *)m->joint_names[j];
        parents[j] = m->joint_parents[j];
        offsets[3 * j] = m->joint_offsets[j].x;
        offsets[3 * j + 1] = m->joint_offsets[j].y;
        offsets[3 * j + 2] = m->joint_offsets[j].z;
        any_offset |=
            offsets[3 * j] != 0.0f || offsets[3 * j + 1] != 0.0f || offsets[3 * j + 2] != 0.0f;
    }
    h.n_joint_names = mw->jc;
    h.joint_names = joint_names;
    h.n_joint_parents = mw->jc;
    h.joint_parents = parents;
    h.n_joint_offsets = any_offset ? 3 * mw->jc : 0;
    h.joint_offsets = offsets;
    h.has_face_set = 1;
    h.face_set = (uint32_t)m->face_set;
    for (size_t i = 0; i < mw->fc; i++)
        face_names[i] = (char *)m->face_channel_names[i];
    h.n_face_channels = mw->fc;
    h.face_channels = face_names;
    h.has_position_scale = h.has_rotation_scale = h.has_weight_scale = 1;
    h.position_scale = MOCAP_POSITION_SCALE;
    h.rotation_scale = MOCAP_ROTATION_SCALE;
    h.weight_scale = MOCAP_WEIGHT_SCALE;
    h.writer = (char *)MOCAP_WRITER;
    float floor[4] = {m->floor[0], m->floor[1], m->floor[2], m->floor[3]};
    h.n_floor_clip_plane = m->has_floor ? 4 : 0;
    h.floor_clip_plane = floor;

    int err = writer_put_record(mw, MOCAP_TAG_HEADER, &h.base);
    return err < 0 ? err : writer_flush(mw);
}

/* Codes body b of frame into message body slot `slot`. */
static int writer_code_body(mocap_writer *mw, const rf_body *b, uint32_t slot)
{
    const char *path = mw->w->path;
    size_t jc = mw->jc;
    Reflecta__Mocap__Body *mb = &mw->bodies[slot];
    uint32_t *js = mw->joint_state + slot * jc;
    int32_t *pos = mw->position + slot * 3 * jc;
    int32_t *rot = mw->rotation + slot * 4 * jc;
    const mocap_qbody *ref = rf__mocap_coder_find(&mw->coder, b->id);
    mocap_qbody *q = &mw->coder.cur->bodies[slot];
    size_t nrot = 0;

    if (b->state > RF_TRACK_TRACKED || b->hand_state[0] > RF_HAND_LASSO ||
        b->hand_state[1] > RF_HAND_LASSO || b->hand_conf[0] > RF_CONF_HIGH ||
        b->hand_conf[1] > RF_CONF_HIGH || (b->contact & ~(RF_CONTACT_LEFT | RF_CONTACT_RIGHT)))
        return rf_error_set(RF_EINVAL, path, 0, 0,
                            "body %u: state, hand state or contact out of range", slot);
    q->id = b->id;
    for (size_t j = 0; j < jc; j++) {
        const rf_joint *jt = &b->joints[j];
        const float pv[3] = {jt->pos.x, jt->pos.y, jt->pos.z};
        if (jt->state > RF_TRACK_TRACKED)
            return rf_error_set(RF_EINVAL, path, 0, 0, "body %u joint %zu: state %u invalid", slot,
                                j, jt->state);
        js[j] = jt->state | ((jt->flags & RF_JOINT_HAS_ROT) ? MOCAP_JS_HAS_ROT : 0) |
                ((jt->flags & RF_JOINT_FILLED) ? MOCAP_JS_FILLED : 0);
        for (int k = 0; k < 3; k++) {
            int32_t *qv = &q->pos[3 * j + (size_t)k];
            if (quantize(pv[k], MOCAP_POSITION_SCALE, qv) < 0)
                return rf_error_set(RF_ERANGE, path, 0, 0,
                                    "body %u joint %zu: position %g not finite or over 1000 m",
                                    slot, j, (double)pv[k]);
            pos[3 * j + (size_t)k] = ref ? *qv - ref->pos[3 * j + (size_t)k] : *qv;
        }
        q->has_rot[j] = (jt->flags & RF_JOINT_HAS_ROT) ? 1 : 0;
        if (!q->has_rot[j])
            continue;
        const float rv[4] = {jt->rot.x, jt->rot.y, jt->rot.z, jt->rot.w};
        for (int k = 0; k < 4; k++) {
            int32_t *qv = &q->rot[4 * j + (size_t)k];
            if (quantize(rv[k], MOCAP_ROTATION_SCALE, qv) < 0)
                return rf_error_set(RF_ERANGE, path, 0, 0,
                                    "body %u joint %zu: rotation not finite or out of range", slot,
                                    j);
            rot[nrot++] = ref && ref->has_rot[j] ? *qv - ref->rot[4 * j + (size_t)k] : *qv;
        }
    }
    reflecta__mocap__body__init(mb);
    mb->has_id = b->id != 0;
    mb->id = b->id;
    mb->has_state = b->state != 0;
    mb->state = b->state;
    mb->has_hand_left = b->hand_state[RF_LEFT] != 0;
    mb->hand_left = b->hand_state[RF_LEFT];
    mb->has_hand_right = b->hand_state[RF_RIGHT] != 0;
    mb->hand_right = b->hand_state[RF_RIGHT];
    mb->has_hand_left_confidence = b->hand_conf[RF_LEFT] != 0;
    mb->hand_left_confidence = b->hand_conf[RF_LEFT];
    mb->has_hand_right_confidence = b->hand_conf[RF_RIGHT] != 0;
    mb->hand_right_confidence = b->hand_conf[RF_RIGHT];
    mb->has_contact = b->contact != 0;
    mb->contact = b->contact;
    mb->has_key = !ref;
    mb->key = !ref;
    mb->n_joint_state = jc;
    mb->joint_state = js;
    mb->n_position = 3 * jc;
    mb->position = pos;
    mb->n_rotation = nrot;
    mb->rotation = rot;
    return 0;
}

static int writer_code_face(mocap_writer *mw, const rf_frame *frame)
{
    const char *path = mw->w->path;
    const rf_face *f = &frame->face;
    Reflecta__Mocap__Face *mf = &mw->face;
    mocap_coder *c = &mw->coder;

    reflecta__mocap__face__init(mf);
    if (sub_overflows(f->t_us, frame->t_us))
        return rf_error_set(RF_ERANGE, path, 0, 0, "face timestamp out of range");
    mf->dt_us = f->t_us - frame->t_us;
    mf->has_dt_us = mf->dt_us != 0;
    if (f->has_head) {
        const float pv[3] = {f->head_pos.x, f->head_pos.y, f->head_pos.z};
        const float rv[4] = {f->head_rot.x, f->head_rot.y, f->head_rot.z, f->head_rot.w};
        for (int k = 0; k < 3; k++)
            if (quantize(pv[k], MOCAP_POSITION_SCALE, &mw->head_position[k]) < 0)
                return rf_error_set(RF_ERANGE, path, 0, 0, "head position out of range");
        for (int k = 0; k < 4; k++)
            if (quantize(rv[k], MOCAP_ROTATION_SCALE, &mw->head_rotation[k]) < 0)
                return rf_error_set(RF_ERANGE, path, 0, 0, "head rotation out of range");
        mf->has_has_head = mf->has_head = 1;
        mf->n_head_position = 3;
        mf->head_position = mw->head_position;
        mf->n_head_rotation = 4;
        mf->head_rotation = mw->head_rotation;
    }
    if (f->quality >= 0.0f) {
        if (!isfinite(f->quality))
            return rf_error_set(RF_ERANGE, path, 0, 0, "face quality not finite");
        mf->has_quality = 1;
        mf->quality = f->quality;
    }
    for (size_t i = 0; i < mw->fc; i++) {
        int32_t q;
        if (quantize(f->weights[i], MOCAP_WEIGHT_SCALE, &q) < 0)
            return rf_error_set(RF_ERANGE, path, 0, 0,
                                "face weight %zu (%g) not finite or over 1000", i,
                                (double)f->weights[i]);
        mw->weights[i] = c->have_face ? q - c->face_weights[i] : q;
        c->face_weights[i] = q;
    }
    mf->n_weights = mw->fc;
    mf->weights = mw->weights;
    mf->has_key = mf->key = !c->have_face;
    c->have_face = 1;
    mw->msg.face = mf;
    return 0;
}

static int mocap_writer_write(void *impl, const rf_frame *frame)
{
    mocap_writer *mw = impl;
    const char *path = mw->w->path;
    int64_t t = frame->t_us;
    int err;

    if (frame->joint_count_ < mw->jc && (frame->flags & RF_FRAME_BODY) && frame->body_count)
        return rf_error_set(RF_EINVAL, path, 0, 0, "frame has %zu joints, the take %zu",
                            frame->joint_count_, mw->jc);
    if (frame->body_count > RF_MAX_BODIES)
        return rf_error_set(RF_EINVAL, path, 0, 0, "frame has %u bodies", frame->body_count);
    if (mw->have_t && sub_overflows(t, mw->last_t))
        return rf_error_set(RF_ERANGE, path, 0, 0, "timestamp step out of range");
    reflecta__mocap__frame__init(&mw->msg);
    mw->msg.dt_us = mw->have_t ? t - mw->last_t : t;
    mw->msg.has_dt_us = mw->msg.dt_us != 0;
    mw->msg.flags = frame->flags & (RF_FRAME_BODY | RF_FRAME_FACE);
    mw->msg.has_flags = mw->msg.flags != 0;
    if (frame->flags & RF_FRAME_BODY) {
        for (uint32_t i = 0; i < frame->body_count; i++)
            if ((err = writer_code_body(mw, &frame->bodies[i], i)) < 0)
                return err;
        mw->coder.cur->count = frame->body_count;
        mw->msg.n_bodies = frame->body_count;
        mw->msg.bodies = mw->body_ptrs;
    }
    if ((frame->flags & RF_FRAME_FACE) && (err = writer_code_face(mw, frame)) < 0)
        return err;
    if ((err = writer_put_record(mw, MOCAP_TAG_FRAME, &mw->msg.base)) < 0)
        return err;
    mw->frames++;
    /* The coded state becomes the reference only once the record is out. */
    if (frame->flags & RF_FRAME_BODY)
        rf__mocap_coder_commit_bodies(&mw->coder);
    if (!mw->have_t || t < mw->flush_t || sub_overflows(t, mw->flush_t) ||
        t - mw->flush_t >= MOCAP_FLUSH_US) {
        if ((err = writer_flush(mw)) < 0)
            return err;
        mw->flush_t = t;
    }
    mw->have_t = 1;
    mw->last_t = t;
    return 0;
}

static int mocap_writer_finish(void *impl)
{
    /* Every record is complete as written; io.c flushes and closes. */
    (void)impl;
    return 0;
}

/* The meta's channels from first on are new: a FaceChannels record, then
 * faces with weights for all (the new ones' previous value is 0). */
static int mocap_writer_add_face_channels(void *impl, size_t first)
{
    mocap_writer *mw = impl;
    const rf_take_meta *m = &mw->w->meta;
    Reflecta__Mocap__FaceChannels fc = REFLECTA__MOCAP__FACE_CHANNELS__INIT;
    char *names[RF_MAX_FACE_CHANNELS];
    size_t n = m->face_channel_count;
    if (first != mw->fc || n <= first || n > RF_MAX_FACE_CHANNELS)
        return rf_error_set(RF_EINVAL, mw->w->path, 0, 0, "face channels %zu -> %zu", mw->fc, n);
    for (size_t i = first; i < n; i++) {
        if (!m->face_channel_names[i][0])
            return rf_error_set(RF_EINVAL, mw->w->path, 0, 0, "face channel %zu has no name", i);
        names[i - first] = (char *)m->face_channel_names[i];
    }
    fc.has_frame = 1;
    fc.frame = mw->frames;
    fc.n_names = n - first;
    fc.names = names;
    int err = writer_put_record(mw, MOCAP_TAG_ADDED, &fc.base);
    if (err < 0)
        return err;
    mw->fc = n;
    return 0;
}

static const rf_writer_ops mocap_writer_ops = {mocap_writer_write, mocap_writer_finish,
                                               mocap_writer_free};

int rf_mocap_writer_open(rf_writer *w)
{
    const rf_take_meta *m = &w->meta;
    mocap_writer *mw;
    int err;

    if ((err = rf_take_meta_validate(m)) < 0) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s", rf_error_last()->message);
        return rf_error_set(err, w->path, 0, 0, "bad take metadata: %s", msg);
    }
    if (!(mw = calloc(1, sizeof *mw)))
        return rf_error_set(RF_ENOMEM, w->path, 0, 0, "out of memory");
    /* The header points into the metadata's strings: keep them terminated. */
    w->meta.source[sizeof w->meta.source - 1] = '\0';
    for (size_t j = 0; j < RF_MAX_JOINTS; j++)
        w->meta.joint_names[j][sizeof w->meta.joint_names[j] - 1] = '\0';
    for (size_t i = 0; i < RF_MAX_FACE_CHANNELS; i++)
        w->meta.face_channel_names[i][sizeof w->meta.face_channel_names[i] - 1] = '\0';
    mw->w = w;
    mw->jc = m->joint_count;
    mw->fc = m->face_channel_count;
    if ((err = rf__mocap_coder_init(&mw->coder, mw->jc)) < 0)
        goto fail;
    mw->joint_state = calloc(RF_MAX_BODIES * mw->jc, sizeof *mw->joint_state);
    mw->position = calloc(RF_MAX_BODIES * 3 * mw->jc, sizeof *mw->position);
    mw->rotation = calloc(RF_MAX_BODIES * 4 * mw->jc, sizeof *mw->rotation);
    mw->cap = 1024 + RF_MAX_BODIES * 40 * mw->jc;
    mw->buf = malloc(mw->cap);
    if (!mw->joint_state || !mw->position || !mw->rotation || !mw->buf) {
        err = rf_error_set(RF_ENOMEM, w->path, 0, 0, "out of memory");
        goto fail;
    }
    for (int i = 0; i < RF_MAX_BODIES; i++)
        mw->body_ptrs[i] = &mw->bodies[i];
    if ((err = writer_put_header(mw)) < 0)
        goto fail;
    w->ops = &mocap_writer_ops;
    w->impl = mw;
    w->add_face_channels = mocap_writer_add_face_channels;
    return 0;
fail:
    mocap_writer_free(mw);
    return err;
}
