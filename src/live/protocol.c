/*
 * protocol.c - rf_frame and the control messages to and from the extended
 * CommandMessage (proto/protocol.proto), and the rendered-image header.
 *
 * Encoding builds the protobuf-c structures in one scratch allocation per
 * message (no allocation per joint), packs them behind a length prefix and
 * frees the scratch. Decoding accepts anything protobuf-c accepts: absent
 * fields, empty sub-messages, more joints or bodies than fit (the excess is
 * dropped), and the 2015 original's messages.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/protocol.h"
#include "reflecta/sys/error.h"

#include "protocol.pb-c.h"

typedef Reflecta__Protocol__CommandMessage pb_command;
typedef Reflecta__Protocol__MoCapBodyFrame pb_body;
typedef Reflecta__Protocol__MoCapFaceFrame pb_face;
typedef Reflecta__Protocol__TransformTime pb_transform;
typedef Reflecta__Protocol__Vector3 pb_vec3;
typedef Reflecta__Protocol__Quaternion pb_quat;

/* ---- small helpers ---- */

void rf_protocol_le32_put(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

uint32_t rf_le32_get(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static void le16_put(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static uint16_t le16_get(const uint8_t *p)
{
    return (uint16_t)(p[0] | p[1] << 8);
}

static void le64_put(uint8_t *p, uint64_t v)
{
    rf_protocol_le32_put(p, (uint32_t)v);
    rf_protocol_le32_put(p + 4, (uint32_t)(v >> 32));
}

static uint64_t le64_get(const uint8_t *p)
{
    return (uint64_t)rf_le32_get(p) | (uint64_t)rf_le32_get(p + 4) << 32;
}

int64_t rf_protocol_mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void copy_str(char *dst, size_t size, const char *src)
{
    snprintf(dst, size, "%s", src ? src : "");
}

/* ---- images ---- */

size_t rf_pixel_size(int fmt)
{
    switch (fmt) {
    case RF_PIX_BGRA8:
    case RF_PIX_RGBA8:
        return 4;
    case RF_PIX_RGB8:
        return 3;
    case RF_PIX_GRAY8:
        return 1;
    default:
        return 0;
    }
}

void rf_image_header_pack(uint8_t out[RF_IMAGE_HEADER_SIZE], const rf_image_header *h)
{
    rf_protocol_le32_put(out, RF_IMAGE_MAGIC);
    le16_put(out + 4, RF_IMAGE_HEADER_SIZE);
    le16_put(out + 6, h->format);
    rf_protocol_le32_put(out + 8, h->width);
    rf_protocol_le32_put(out + 12, h->height);
    le64_put(out + 16, h->seq);
    le64_put(out + 24, (uint64_t)h->t_us);
}

int rf_image_header_unpack(rf_image_header *out, const uint8_t *data, size_t record_len)
{
    if (record_len < RF_IMAGE_HEADER_SIZE)
        return rf_error_set(RF_EPARSE, "image", 0, 0, "record of %zu bytes has no header",
                            record_len);
    if (rf_le32_get(data) != RF_IMAGE_MAGIC || le16_get(data + 4) != RF_IMAGE_HEADER_SIZE)
        return rf_error_set(RF_EPARSE, "image", 0, 0, "bad image header magic or size");
    rf_image_header h;
    h.format = le16_get(data + 6);
    h.width = rf_le32_get(data + 8);
    h.height = rf_le32_get(data + 12);
    h.seq = le64_get(data + 16);
    h.t_us = (int64_t)le64_get(data + 24);
    size_t px = rf_pixel_size(h.format);
    if (!px)
        return rf_error_set(RF_EPARSE, "image", 0, 0, "unknown pixel format %u", h.format);
    if (h.width == 0 || h.height == 0 || h.width > 16384 || h.height > 16384)
        return rf_error_set(RF_EPARSE, "image", 0, 0, "image size %ux%u out of range", h.width,
                            h.height);
    uint64_t need = (uint64_t)h.width * h.height * px + RF_IMAGE_HEADER_SIZE;
    if (need != record_len)
        return rf_error_set(RF_EPARSE, "image", 0, 0,
                            "%ux%u image needs %llu bytes, the record has %zu", h.width, h.height,
                            (unsigned long long)need, record_len);
    *out = h;
    return 0;
}

void rf_message_init(rf_message *msg, rf_msg_kind kind)
{
    memset(msg, 0, sizeof *msg);
    msg->kind = kind;
    msg->hello.version = RF_PROTOCOL_VERSION;
}

/* ---- encoding ---- */

/* Scratch for one message: every sub-message lives here. */
typedef struct {
    pb_body bodies[RF_MAX_BODIES + 1];
    pb_body *body_ptrs[RF_MAX_BODIES];
    pb_face face;
    pb_transform head;
    pb_vec3 head_pos;
    pb_quat head_rot;
    /* Per joint of every body (and the legacy copy), sized at allocation. */
    pb_transform **tf_ptrs;
    pb_transform *tf;
    pb_vec3 *pos;
    pb_quat *rot;
    uint32_t *states;
    Reflecta__Protocol__HelloMessage hello;
    char *joint_names[RF_MAX_JOINTS];
    int32_t joint_parents[RF_MAX_JOINTS];
    char *face_names[RF_MAX_FACE_CHANNELS];
    Reflecta__Protocol__RecordEventMessage record;
    Reflecta__Protocol__ControlMessage control;
    Reflecta__Protocol__PlaybackMessage playback;
    size_t next_tf;
} encode_scratch;

static void set_vec3(pb_vec3 *v, rf_vec3 a)
{
    reflecta__protocol__vector3__init(v);
    /* The original's serializer omits zero scalars; so do we. */
    v->has_x = a.x != 0.0f;
    v->x = a.x;
    v->has_y = a.y != 0.0f;
    v->y = a.y;
    v->has_z = a.z != 0.0f;
    v->z = a.z;
}

static void set_quat(pb_quat *q, rf_quat a)
{
    reflecta__protocol__quaternion__init(q);
    q->has_x = a.x != 0.0f;
    q->x = a.x;
    q->has_y = a.y != 0.0f;
    q->y = a.y;
    q->has_z = a.z != 0.0f;
    q->z = a.z;
    q->has_w = a.w != 0.0f;
    q->w = a.w;
}

/* legacy: the 2015 layout (every joint has a Rotation, zero when absent). */
static void encode_body(encode_scratch *s, pb_body *pb, const rf_body *b, size_t joints,
                        float time_s, uint32_t *states, int legacy)
{
    reflecta__protocol__mo_cap_body_frame__init(pb);
    pb->skeletontransforms = &s->tf_ptrs[s->next_tf];
    pb->n_skeletontransforms = joints;
    for (size_t j = 0; j < joints; j++) {
        size_t k = s->next_tf++;
        const rf_joint *jt = &b->joints[j];
        pb_transform *t = &s->tf[k];
        reflecta__protocol__transform_time__init(t);
        set_vec3(&s->pos[k], jt->pos);
        t->position = &s->pos[k];
        if (jt->flags & RF_JOINT_HAS_ROT) {
            set_quat(&s->rot[k], jt->rot);
            t->rotation = &s->rot[k];
        } else if (legacy) {
            set_quat(&s->rot[k], rf_quat_make(0, 0, 0, 0));
            t->rotation = &s->rot[k];
        }
        t->has_time = time_s != 0.0f;
        t->time = time_s;
        s->tf_ptrs[k] = t;
        if (states)
            states[j] = (uint32_t)(jt->state & 3u) | ((jt->flags & RF_JOINT_HAS_ROT) ? 4u : 0u) |
                        ((jt->flags & RF_JOINT_FILLED) ? 8u : 0u);
    }
    if (legacy)
        return;
    pb->has_trackingid = 1;
    pb->trackingid = b->id;
    pb->has_bodystate = 1;
    pb->bodystate = b->state;
    pb->has_handleftstate = 1;
    pb->handleftstate = b->hand_state[RF_LEFT];
    pb->has_handrightstate = 1;
    pb->handrightstate = b->hand_state[RF_RIGHT];
    pb->has_handleftconfidence = 1;
    pb->handleftconfidence = b->hand_conf[RF_LEFT];
    pb->has_handrightconfidence = 1;
    pb->handrightconfidence = b->hand_conf[RF_RIGHT];
    pb->jointstates = states;
    pb->n_jointstates = joints;
}

static void encode_frame(encode_scratch *s, pb_command *cm, const rf_frame *f,
                         const rf_take_meta *meta, const rf_message *msg)
{
    size_t joints = meta->joint_count < f->joint_count_ ? meta->joint_count : f->joint_count_;
    float time_s = (float)((double)f->t_us / 1e6);
    cm->has_commandtype = 1;
    cm->commandtype = (f->flags & RF_FRAME_BODY) || !(f->flags & RF_FRAME_FACE)
                          ? REFLECTA__PROTOCOL__COMMAND_TYPE__KinectBody
                          : REFLECTA__PROTOCOL__COMMAND_TYPE__KinectFace;
    cm->has_sequence = 1;
    cm->sequence = msg->seq;
    cm->has_timeus = 1;
    cm->timeus = f->t_us;
    cm->has_sendmonons = 1;
    cm->sendmonons = msg->send_mono_ns;
    cm->has_frameflags = 1;
    cm->frameflags = f->flags;
    uint32_t n = f->body_count > RF_MAX_BODIES ? RF_MAX_BODIES : f->body_count;
    for (uint32_t i = 0; i < n; i++) {
        encode_body(s, &s->bodies[i], &f->bodies[i], joints, time_s, &s->states[i * joints], 0);
        s->body_ptrs[i] = &s->bodies[i];
    }
    cm->bodies = s->body_ptrs;
    cm->n_bodies = n;
    /* The 2015 clients read the first tracked body of a Kinect stream. */
    int first = rf_frame_first_tracked_body(f);
    if (first >= 0 && meta->joint_set == RF_JOINTS_KINECT2 && joints == RF_KINECT_JOINTS) {
        encode_body(s, &s->bodies[RF_MAX_BODIES], &f->bodies[first], joints, time_s, NULL, 1);
        cm->kinectbody = &s->bodies[RF_MAX_BODIES];
    }
    if (f->flags & RF_FRAME_FACE) {
        pb_face *pf = &s->face;
        reflecta__protocol__mo_cap_face_frame__init(pf);
        reflecta__protocol__transform_time__init(&s->head);
        set_vec3(&s->head_pos, f->face.head_pos);
        set_quat(&s->head_rot, f->face.has_head ? f->face.head_rot : rf_quat_make(0, 0, 0, 0));
        s->head.position = &s->head_pos;
        s->head.rotation = &s->head_rot;
        s->head.has_time = 1;
        s->head.time = (float)((double)f->face.t_us / 1e6);
        pf->facetransform = &s->head;
        size_t nw = meta->face_channel_count;
        pf->expressionweights = (float *)f->face.weights;
        pf->n_expressionweights = nw > RF_MAX_FACE_CHANNELS ? RF_MAX_FACE_CHANNELS : nw;
        pf->has_timeus = 1;
        pf->timeus = f->face.t_us;
        pf->has_hashead = 1;
        pf->hashead = f->face.has_head != 0;
        pf->has_quality = 1;
        pf->quality = f->face.quality;
        cm->kinectface = pf;
    }
}

static void encode_hello(encode_scratch *s, pb_command *cm, const rf_hello *h)
{
    Reflecta__Protocol__HelloMessage *pm = &s->hello;
    reflecta__protocol__hello_message__init(pm);
    cm->has_commandtype = 1;
    cm->commandtype = REFLECTA__PROTOCOL__COMMAND_TYPE__Hello;
    pm->has_version = 1;
    pm->version = h->version;
    pm->software = (char *)h->software;
    if (h->token[0])
        pm->token = (char *)h->token;
    if (h->role[0])
        pm->role = (char *)h->role;
    if (h->source[0])
        pm->source = (char *)h->source;
    if (h->has_meta) {
        const rf_take_meta *m = &h->meta;
        size_t nj = m->joint_count > RF_MAX_JOINTS ? RF_MAX_JOINTS : m->joint_count;
        size_t nf = m->face_channel_count > RF_MAX_FACE_CHANNELS ? RF_MAX_FACE_CHANNELS
                                                                 : m->face_channel_count;
        for (size_t i = 0; i < nj; i++) {
            s->joint_names[i] = (char *)m->joint_names[i];
            s->joint_parents[i] = m->joint_parents[i];
        }
        for (size_t i = 0; i < nf; i++)
            s->face_names[i] = (char *)m->face_channel_names[i];
        pm->jointnames = s->joint_names;
        pm->n_jointnames = nj;
        pm->jointparents = s->joint_parents;
        pm->n_jointparents = nj;
        pm->facechannels = s->face_names;
        pm->n_facechannels = nf;
        pm->has_nominalfps = 1;
        pm->nominalfps = m->nominal_fps;
    }
    cm->hello = pm;
}

#define SCRATCH_STACK 49152

static void scratch_free(encode_scratch *s, const uint8_t *space)
{
    if ((const uint8_t *)s != space)
        free(s);
}

/* Builds the message; with alloc, packs it into a new buffer (reserve bytes
 * in front); without, into *out when cap is enough, else RF_ERANGE with the
 * size needed in *len. */
static int encode_core(uint8_t **out, size_t cap, size_t *len, size_t reserve, int alloc,
                       const rf_message *msg, const rf_frame *frame, const rf_take_meta *meta)
{
    /* One allocation sized for this frame's joints: small enough to stay
     * off mmap for Kinect frames. */
    size_t slots = 0;
    if (msg->kind == RF_MSG_FRAME && frame && meta) {
        size_t joints =
            meta->joint_count < frame->joint_count_ ? meta->joint_count : frame->joint_count_;
        slots = (RF_MAX_BODIES + 1) * joints;
    }
    size_t per_slot =
        sizeof(pb_transform *) + sizeof(pb_transform) + sizeof(pb_vec3) + sizeof(pb_quat) + 4;
    /* On the stack when it fits (every Kinect frame does): fresh heap pages
     * per message cost more than the encoding. */
    _Alignas(16) uint8_t space[SCRATCH_STACK];
    size_t need = sizeof(encode_scratch) + slots * per_slot;
    encode_scratch *s = need <= sizeof space ? (encode_scratch *)space : malloc(need);
    if (!s)
        return rf_error_set(RF_ENOMEM, "protocol", 0, 0, "out of memory");
    s->next_tf = 0;
    s->tf = (pb_transform *)(s + 1);
    s->pos = (pb_vec3 *)(s->tf + slots);
    s->rot = (pb_quat *)(s->pos + slots);
    s->tf_ptrs = (pb_transform **)(s->rot + slots);
    s->states = (uint32_t *)(s->tf_ptrs + slots);
    pb_command cm;
    reflecta__protocol__command_message__init(&cm);
    switch (msg->kind) {
    case RF_MSG_FRAME:
        if (!frame || !meta) {
            scratch_free(s, space);
            return rf_error_set(RF_EINVAL, "protocol", 0, 0, "a frame message needs a frame");
        }
        encode_frame(s, &cm, frame, meta, msg);
        break;
    case RF_MSG_HELLO:
        encode_hello(s, &cm, &msg->hello);
        break;
    case RF_MSG_RECORD: {
        Reflecta__Protocol__RecordEventMessage *r = &s->record;
        reflecta__protocol__record_event_message__init(r);
        cm.has_commandtype = 1;
        cm.commandtype = REFLECTA__PROTOCOL__COMMAND_TYPE__RecordEvent;
        r->has_type = 1;
        r->type = (Reflecta__Protocol__RecordEventType)msg->record.type;
        r->path = msg->record.path[0] ? (char *)msg->record.path : NULL;
        r->has_frames = 1;
        r->frames = msg->record.frames;
        r->has_timeus = 1;
        r->timeus = msg->record.t_us;
        r->label = msg->record.label[0] ? (char *)msg->record.label : NULL;
        r->text = msg->record.text[0] ? (char *)msg->record.text : NULL;
        cm.record = r;
        break;
    }
    case RF_MSG_CONTROL: {
        Reflecta__Protocol__ControlMessage *c = &s->control;
        reflecta__protocol__control_message__init(c);
        cm.has_commandtype = 1;
        cm.commandtype = REFLECTA__PROTOCOL__COMMAND_TYPE__Control;
        c->has_type = 1;
        c->type = (Reflecta__Protocol__ControlType)msg->control.type;
        c->path = msg->control.path[0] ? (char *)msg->control.path : NULL;
        c->label = msg->control.label[0] ? (char *)msg->control.label : NULL;
        c->has_timeus = msg->control.type == RF_CONTROL_SEEK;
        c->timeus = msg->control.t_us;
        cm.control = c;
        break;
    }
    case RF_MSG_PLAYBACK: {
        Reflecta__Protocol__PlaybackMessage *p = &s->playback;
        reflecta__protocol__playback_message__init(p);
        cm.has_commandtype = 1;
        cm.commandtype = REFLECTA__PROTOCOL__COMMAND_TYPE__Playback;
        p->has_paused = 1;
        p->paused = msg->playback.paused != 0;
        p->has_timeus = 1;
        p->timeus = msg->playback.t_us;
        p->has_durationus = 1;
        p->durationus = msg->playback.duration_us;
        p->has_startus = msg->playback.start_us != 0;
        p->startus = msg->playback.start_us;
        p->has_streamus = 1;
        p->streamus = msg->playback.stream_us;
        cm.playback = p;
        break;
    }
    default:
        cm.has_commandtype = 1;
        cm.commandtype = (Reflecta__Protocol__CommandType)msg->legacy_type;
        if (msg->legacy_type == REFLECTA__PROTOCOL__COMMAND_TYPE__Viseme) {
            cm.has_viseme = 1;
            cm.viseme = msg->viseme;
        } else if (msg->legacy_type == REFLECTA__PROTOCOL__COMMAND_TYPE__VoiceCommand &&
                   msg->voice_command[0]) {
            cm.voicecommand = (char *)msg->voice_command;
        }
        break;
    }
    size_t n = reflecta__protocol__command_message__get_packed_size(&cm);
    if (n > RF_PROTOCOL_MAX_MESSAGE) {
        scratch_free(s, space);
        *len = 0;
        return rf_error_set(RF_ERANGE, "protocol", 0, 0, "message of %zu bytes over the limit", n);
    }
    if (!alloc && cap < reserve + 4 + n) {
        scratch_free(s, space);
        *len = 4 + n;
        return RF_ERANGE; /* not an error to report: the caller grows the buffer */
    }
    uint8_t *buf = alloc ? malloc(reserve + 4 + n) : *out;
    if (!buf) {
        scratch_free(s, space);
        return rf_error_set(RF_ENOMEM, "protocol", 0, 0, "out of memory");
    }
    rf_protocol_le32_put(buf + reserve, (uint32_t)n);
    reflecta__protocol__command_message__pack(&cm, buf + reserve + 4);
    scratch_free(s, space);
    *out = buf;
    *len = 4 + n;
    return 0;
}

int rf_protocol_encode(uint8_t **out, size_t *len, size_t reserve, const rf_message *msg,
                       const rf_frame *frame, const rf_take_meta *meta)
{
    uint8_t *buf = NULL;
    int err = encode_core(&buf, 0, len, reserve, 1, msg, frame, meta);
    if (err == 0)
        *out = buf;
    return err;
}

int rf_protocol_encode_into(uint8_t *buf, size_t cap, size_t *len, const rf_message *msg,
                            const rf_frame *frame, const rf_take_meta *meta)
{
    return encode_core(&buf, cap, len, 0, 0, msg, frame, meta);
}

/* ---- decoding ---- */

static rf_vec3 get_vec3(const pb_vec3 *v)
{
    return v ? rf_vec3_make(v->x, v->y, v->z) : rf_vec3_make(0, 0, 0);
}

static void decode_body(rf_body *b, const pb_body *pb, size_t joints, int legacy)
{
    size_t n = pb->n_skeletontransforms < joints ? pb->n_skeletontransforms : joints;
    if (!legacy) {
        b->state = (uint8_t)(pb->bodystate > 2 ? 2 : pb->bodystate);
        b->hand_state[RF_LEFT] = (uint8_t)(pb->handleftstate > 4 ? 0 : pb->handleftstate);
        b->hand_state[RF_RIGHT] = (uint8_t)(pb->handrightstate > 4 ? 0 : pb->handrightstate);
        b->hand_conf[RF_LEFT] = (uint8_t)(pb->handleftconfidence ? 1 : 0);
        b->hand_conf[RF_RIGHT] = (uint8_t)(pb->handrightconfidence ? 1 : 0);
    }
    for (size_t j = 0; j < n; j++) {
        const pb_transform *t = pb->skeletontransforms[j];
        rf_joint *jt = &b->joints[j];
        jt->pos = get_vec3(t->position);
        jt->flags = 0;
        if (t->rotation) {
            rf_quat q =
                rf_quat_make(t->rotation->x, t->rotation->y, t->rotation->z, t->rotation->w);
            if (q.x != 0.0f || q.y != 0.0f || q.z != 0.0f || q.w != 0.0f) {
                jt->rot = q;
                jt->flags = RF_JOINT_HAS_ROT;
            }
        }
        if (j < pb->n_jointstates) {
            uint32_t st = pb->jointstates[j];
            jt->state = (uint8_t)((st & 3u) > 2 ? 2 : (st & 3u));
            if (!(st & 4u))
                jt->flags &= (uint8_t)~RF_JOINT_HAS_ROT;
            if (st & 8u)
                jt->flags |= RF_JOINT_FILLED;
        } else {
            /* 2015 data has no states: a joint with an orientation was tracked. */
            jt->state = (jt->flags & RF_JOINT_HAS_ROT) ? RF_TRACK_TRACKED : RF_TRACK_NOT_TRACKED;
        }
    }
}

static void decode_face(rf_frame *f, const pb_face *pf)
{
    size_t n = pf->n_expressionweights < RF_MAX_FACE_CHANNELS ? pf->n_expressionweights
                                                              : RF_MAX_FACE_CHANNELS;
    f->flags |= RF_FRAME_FACE;
    memset(f->face.weights, 0, sizeof f->face.weights);
    for (size_t i = 0; i < n; i++)
        f->face.weights[i] = pf->expressionweights[i];
    f->face.quality = pf->has_quality ? pf->quality : -1.0f;
    const pb_transform *t = pf->facetransform;
    f->face.head_pos = t ? get_vec3(t->position) : rf_vec3_make(0, 0, 0);
    f->face.head_rot = rf_quat_identity();
    f->face.has_head = 0;
    if (t && t->rotation) {
        rf_quat q = rf_quat_make(t->rotation->x, t->rotation->y, t->rotation->z, t->rotation->w);
        if (q.x != 0.0f || q.y != 0.0f || q.z != 0.0f || q.w != 0.0f) {
            f->face.head_rot = q;
            f->face.has_head = 1;
        }
    }
    if (pf->has_hashead && !pf->hashead)
        f->face.has_head = 0;
    if (pf->has_timeus)
        f->face.t_us = pf->timeus;
    else if (t)
        f->face.t_us = (int64_t)llround((double)t->time * 1e6);
}

static void decode_meta(rf_hello *h, const Reflecta__Protocol__HelloMessage *pm)
{
    rf_take_meta *m = &h->meta;
    rf_take_meta_init_kinect(m);
    h->has_meta = pm->n_jointnames > 0;
    if (pm->has_nominalfps && pm->nominalfps >= 0.0f && pm->nominalfps < 100000.0f)
        m->nominal_fps = pm->nominalfps;
    copy_str(m->source, sizeof m->source, pm->source);
    if (pm->n_jointnames > 0 && pm->n_jointnames <= RF_MAX_JOINTS) {
        int kinect = pm->n_jointnames == RF_KINECT_JOINTS;
        m->joint_count = pm->n_jointnames;
        for (size_t i = 0; i < pm->n_jointnames; i++) {
            copy_str(m->joint_names[i], sizeof m->joint_names[i], pm->jointnames[i]);
            int p = i < pm->n_jointparents ? pm->jointparents[i] : -1;
            m->joint_parents[i] = (int16_t)(p >= -1 && p < (int)pm->n_jointnames ? p : -1);
            if (kinect && strcmp(m->joint_names[i], rf_kinect_joint_name((int)i)) != 0)
                kinect = 0;
        }
        m->joint_set = kinect ? RF_JOINTS_KINECT2 : RF_JOINTS_CUSTOM;
        if (rf_take_meta_validate(m) < 0) {
            /* An unusable hierarchy: keep the names, flatten the parents. */
            for (size_t i = 0; i < m->joint_count; i++)
                m->joint_parents[i] = -1;
        }
    }
    size_t nf = pm->n_facechannels;
    if (nf > 0 && nf <= RF_MAX_FACE_CHANNELS) {
        rf_take_meta probe = *m;
        rf_face_set sets[3] = {RF_FACE_KINECT17, RF_FACE_ARKIT52, RF_FACE_VRM};
        m->face_set = RF_FACE_CUSTOM;
        /* ARKit or VRM names among others: a mixed set (a vmc: source's). */
        for (size_t i = 0; i < nf; i++) {
            rf_face_set one = rf_face_name_set(pm->facechannels[i]);
            if (one == RF_FACE_ARKIT52 || one == RF_FACE_VRM)
                m->face_set = RF_FACE_MIXED;
        }
        for (int s = 0; s < 3; s++) {
            rf_take_meta_set_face(&probe, sets[s]);
            if (probe.face_channel_count != nf)
                continue;
            size_t i = 0;
            while (i < nf && strcmp(probe.face_channel_names[i], pm->facechannels[i]) == 0)
                i++;
            if (i == nf)
                m->face_set = sets[s];
        }
        m->face_channel_count = nf;
        for (size_t i = 0; i < nf; i++)
            copy_str(m->face_channel_names[i], sizeof m->face_channel_names[i],
                     pm->facechannels[i]);
    }
}

/* A bump allocator for one unpack; what does not fit goes to the heap,
 * chained, and everything is released at once. */
#define ARENA_STACK 65536

typedef struct {
    uint8_t *base;
    size_t used, cap;
    void **extra;
} arena;

static void *arena_alloc(void *data, size_t size)
{
    arena *a = data;
    size_t n = (size + 15) & ~(size_t)15;
    if (n >= size && a->cap - a->used >= n) {
        void *p = a->base + a->used;
        a->used += n;
        return p;
    }
    if (size > SIZE_MAX - 16)
        return NULL;
    void **blk = malloc(16 + size);
    if (!blk)
        return NULL;
    blk[0] = a->extra;
    a->extra = blk;
    return (uint8_t *)blk + 16;
}

static void arena_free(void *data, void *p)
{
    (void)data;
    (void)p;
}

static void arena_release(arena *a)
{
    while (a->extra) {
        void **next = a->extra[0];
        free(a->extra);
        a->extra = next;
    }
}

int rf_protocol_decode(rf_message *out, rf_frame *frame, const uint8_t *data, size_t len)
{
    /* protobuf-c allocates every sub-message: give it an arena. */
    _Alignas(16) uint8_t space[ARENA_STACK];
    arena ar = {space, 0, sizeof space, NULL};
    ProtobufCAllocator alloc = {arena_alloc, arena_free, &ar};
    pb_command *cm = reflecta__protocol__command_message__unpack(&alloc, len, data);
    if (!cm) {
        arena_release(&ar);
        return rf_error_set(RF_EPARSE, "protocol", 0, 0, "malformed CommandMessage (%zu bytes)",
                            len);
    }
    rf_message m;
    rf_message_init(&m, RF_MSG_OTHER);
    int type = cm->has_commandtype ? (int)cm->commandtype : 0;
    m.legacy_type = type;
    if (cm->has_viseme)
        m.viseme = cm->viseme;
    copy_str(m.voice_command, sizeof m.voice_command, cm->voicecommand);
    if (cm->hello || type == REFLECTA__PROTOCOL__COMMAND_TYPE__Hello) {
        m.kind = RF_MSG_HELLO;
        if (cm->hello) {
            const Reflecta__Protocol__HelloMessage *pm = cm->hello;
            m.hello.version = pm->has_version ? pm->version : 1;
            copy_str(m.hello.software, sizeof m.hello.software, pm->software);
            copy_str(m.hello.token, sizeof m.hello.token, pm->token);
            copy_str(m.hello.role, sizeof m.hello.role, pm->role);
            copy_str(m.hello.source, sizeof m.hello.source, pm->source);
            decode_meta(&m.hello, pm);
        } else {
            m.hello.version = 1;
        }
    } else if (cm->control) {
        m.kind = RF_MSG_CONTROL;
        m.control.type = (rf_control_type)(cm->control->has_type ? cm->control->type : 0);
        copy_str(m.control.path, sizeof m.control.path, cm->control->path);
        copy_str(m.control.label, sizeof m.control.label, cm->control->label);
        m.control.t_us = cm->control->timeus;
    } else if (cm->playback) {
        m.kind = RF_MSG_PLAYBACK;
        m.playback.paused = cm->playback->paused;
        m.playback.t_us = cm->playback->timeus;
        m.playback.duration_us = cm->playback->durationus;
        m.playback.start_us = cm->playback->startus;
        m.playback.stream_us = cm->playback->streamus;
    } else if (cm->record) {
        m.kind = RF_MSG_RECORD;
        m.record.type = (rf_record_event_type)(cm->record->has_type ? cm->record->type : 0);
        copy_str(m.record.path, sizeof m.record.path, cm->record->path);
        copy_str(m.record.label, sizeof m.record.label, cm->record->label);
        copy_str(m.record.text, sizeof m.record.text, cm->record->text);
        m.record.frames = cm->record->frames;
        m.record.t_us = cm->record->timeus;
    } else if (cm->has_frameflags || cm->n_bodies > 0 || cm->kinectbody || cm->kinectface) {
        m.kind = RF_MSG_FRAME;
        m.seq = cm->sequence;
        m.send_mono_ns = cm->sendmonons;
        m.legacy = !cm->has_frameflags;
        if (frame) {
            rf_frame_clear(frame);
            frame->t_us = cm->timeus;
            if (m.legacy) {
                if (cm->kinectbody) {
                    frame->flags |= RF_FRAME_BODY;
                    rf_body *b = rf_frame_add_body(frame, 0);
                    if (b)
                        decode_body(b, cm->kinectbody, frame->joint_count_, 1);
                    /* The time of the first joint that has one (untracked
                     * joints of 2015 data carry Time 0, omitted). */
                    for (size_t j = 0; j < cm->kinectbody->n_skeletontransforms; j++) {
                        const pb_transform *t = cm->kinectbody->skeletontransforms[j];
                        if (t->has_time) {
                            frame->t_us = (int64_t)llround((double)t->time * 1e6);
                            break;
                        }
                    }
                }
            } else {
                frame->flags = cm->frameflags & (RF_FRAME_BODY | RF_FRAME_FACE);
                for (size_t i = 0; i < cm->n_bodies && i < RF_MAX_BODIES; i++) {
                    rf_body *b = rf_frame_add_body(frame, cm->bodies[i]->trackingid);
                    if (b)
                        decode_body(b, cm->bodies[i], frame->joint_count_, 0);
                }
            }
            if (cm->kinectface) {
                decode_face(frame, cm->kinectface);
                if (m.legacy && !cm->kinectbody)
                    frame->t_us = frame->face.t_us;
            }
            if (!m.legacy && !(cm->frameflags & RF_FRAME_FACE))
                frame->flags &= ~(uint32_t)RF_FRAME_FACE;
        }
    }
    arena_release(&ar); /* frees cm and everything in it */
    *out = m;
    return 0;
}
