/*
 * test_protocol.c - the live protocol's messages: frames, handshake,
 * controls and recording events round-trip; 2015 messages decode;
 * the image header; damaged messages never crash the decoder.
 */
#include <stdint.h>

#include "reflecta/error.h"
#include "reflecta/protocol.h"
#include "reflecta/source.h"
#include "reflecta/vmc_out.h"
#include "test.h"

static int frames_equal(const rf_frame *a, const rf_frame *b, size_t joints)
{
    if (a->t_us != b->t_us || a->flags != b->flags || a->body_count != b->body_count)
        return 0;
    for (uint32_t i = 0; i < a->body_count; i++) {
        const rf_body *x = &a->bodies[i], *y = &b->bodies[i];
        if (x->id != y->id || x->state != y->state || x->hand_state[0] != y->hand_state[0] ||
            x->hand_state[1] != y->hand_state[1] || x->hand_conf[0] != y->hand_conf[0] ||
            x->hand_conf[1] != y->hand_conf[1])
            return 0;
        for (size_t j = 0; j < joints; j++) {
            const rf_joint *p = &x->joints[j], *q = &y->joints[j];
            if (p->state != q->state || p->flags != q->flags || p->pos.x != q->pos.x ||
                p->pos.y != q->pos.y || p->pos.z != q->pos.z)
                return 0;
            if ((p->flags & RF_JOINT_HAS_ROT) && (p->rot.x != q->rot.x || p->rot.y != q->rot.y ||
                                                  p->rot.z != q->rot.z || p->rot.w != q->rot.w))
                return 0;
        }
    }
    if (a->flags & RF_FRAME_FACE) {
        if (a->face.t_us != b->face.t_us || a->face.has_head != b->face.has_head ||
            a->face.quality != b->face.quality || a->face.head_pos.x != b->face.head_pos.x ||
            a->face.head_rot.w != b->face.head_rot.w)
            return 0;
        for (int k = 0; k < RF_KINECT_FACE_UNITS; k++)
            if (a->face.weights[k] != b->face.weights[k])
                return 0;
    }
    return 1;
}

static void test_frame_roundtrip(void)
{
    rf_source *src = NULL;
    rf_frame f, g;
    REQUIRE(rf_source_open(&src, "synthetic:bodies=3,seed=9") == 0);
    const rf_take_meta *meta = rf_source_meta(src);
    REQUIRE(rf_frame_init(&f, meta->joint_count) == 0);
    REQUIRE(rf_frame_init(&g, meta->joint_count) == 0);
    int64_t t0 = rf_protocol_mono_ns();
    for (int n = 0; n < 5; n++)
        REQUIRE(rf_source_poll(src, &f, t0 + (int64_t)n * 40000000) == 1);
    f.bodies[1].joints[3].flags |= RF_JOINT_FILLED;
    f.bodies[2].state = RF_TRACK_INFERRED;
    rf_message m, out;
    rf_message_init(&m, RF_MSG_FRAME);
    m.seq = 123456789012ull;
    m.send_mono_ns = 987654321098ll;
    uint8_t *data = NULL;
    size_t len = 0;
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, &f, meta) == 0);
    CHECK(rf_le32_get(data) == len - 4);
    CHECK(rf_protocol_decode(&out, &g, data + 4, len - 4) == 0);
    CHECK(out.kind == RF_MSG_FRAME);
    CHECK(!out.legacy);
    CHECK(out.seq == m.seq);
    CHECK(out.send_mono_ns == m.send_mono_ns);
    CHECK(g.body_count == 3);
    CHECK(frames_equal(&f, &g, meta->joint_count));
    free(data);
    /* A reserve in front is the caller's, untouched by the encoder. */
    REQUIRE(rf_protocol_encode(&data, &len, 16, &m, &f, meta) == 0);
    CHECK(rf_le32_get(data + 16) == len - 4);
    free(data);
    rf_frame_dispose(&f);
    rf_frame_dispose(&g);
    rf_source_free(src);
}

static void test_custom_joints(void)
{
    rf_take_meta meta;
    rf_source_vmc_meta(&meta);
    rf_frame f, g;
    REQUIRE(rf_frame_init(&f, meta.joint_count) == 0);
    REQUIRE(rf_frame_init(&g, meta.joint_count) == 0);
    f.flags = RF_FRAME_BODY | RF_FRAME_FACE;
    f.t_us = 5000;
    rf_body *b = rf_frame_add_body(&f, 1);
    REQUIRE(b != NULL);
    for (size_t j = 0; j < meta.joint_count; j++) {
        b->joints[j].pos = rf_vec3_make((float)j, 0.5f, -1.0f);
        b->joints[j].rot = rf_quat_normalize(rf_quat_make(0.1f * (float)j, 0, 0, 1));
        b->joints[j].flags = RF_JOINT_HAS_ROT;
        b->joints[j].state = RF_TRACK_TRACKED;
    }
    for (int k = 0; k < 52; k++)
        f.face.weights[k] = (float)k / 52.0f;
    f.face.t_us = 5000;
    f.face.quality = -1;
    rf_message m, out;
    rf_message_init(&m, RF_MSG_FRAME);
    uint8_t *data;
    size_t len;
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, &f, &meta) == 0);
    CHECK(rf_protocol_decode(&out, &g, data + 4, len - 4) == 0);
    CHECK(frames_equal(&f, &g, meta.joint_count));
    CHECK(g.face.weights[51] == f.face.weights[51]);
    free(data);
    rf_frame_dispose(&f);
    rf_frame_dispose(&g);
}

static void test_hello_control_record(void)
{
    rf_message m, out;
    uint8_t *data;
    size_t len;
    rf_message_init(&m, RF_MSG_HELLO);
    snprintf(m.hello.software, sizeof m.hello.software, "reflecta test");
    snprintf(m.hello.token, sizeof m.hello.token, "tok");
    snprintf(m.hello.role, sizeof m.hello.role, "viewer");
    m.hello.has_meta = 1;
    rf_source_vmc_meta(&m.hello.meta);
    m.hello.meta.nominal_fps = 60;
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0);
    CHECK(rf_protocol_decode(&out, NULL, data + 4, len - 4) == 0);
    free(data);
    CHECK(out.kind == RF_MSG_HELLO);
    CHECK(out.hello.version == RF_PROTOCOL_VERSION);
    CHECK(strcmp(out.hello.token, "tok") == 0);
    CHECK(strcmp(out.hello.role, "viewer") == 0);
    CHECK(out.hello.has_meta);
    CHECK(out.hello.meta.joint_count == RF_HUMAN_BONES + 1);
    CHECK(out.hello.meta.joint_set == RF_JOINTS_CUSTOM);
    CHECK(out.hello.meta.joint_parents[1] == 0); /* Hips under Root */
    CHECK(strcmp(out.hello.meta.joint_names[55], "UpperChest") == 0);
    CHECK(out.hello.meta.face_set == RF_FACE_MIXED); /* ARKit 52 and the VRM presets */
    CHECK(out.hello.meta.face_channel_count == 70);
    CHECK(out.hello.meta.nominal_fps == 60.0f);
    CHECK(rf_take_meta_validate(&out.hello.meta) == 0);

    /* The Kinect set is recognized by its names. */
    rf_message_init(&m, RF_MSG_HELLO);
    m.hello.has_meta = 1;
    rf_take_meta_init_kinect(&m.hello.meta);
    rf_take_meta_set_face(&m.hello.meta, RF_FACE_KINECT17);
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0);
    CHECK(rf_protocol_decode(&out, NULL, data + 4, len - 4) == 0);
    free(data);
    CHECK(out.hello.meta.joint_set == RF_JOINTS_KINECT2);
    CHECK(out.hello.meta.face_set == RF_FACE_KINECT17);
    CHECK(out.hello.meta.joint_parents[RF_KJ_NECK] == RF_KJ_SPINE_SHOULDER);

    rf_message_init(&m, RF_MSG_CONTROL);
    m.control.type = RF_CONTROL_MARK;
    snprintf(m.control.label, sizeof m.control.label, "take 2 starts");
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0);
    CHECK(rf_protocol_decode(&out, NULL, data + 4, len - 4) == 0);
    free(data);
    CHECK(out.kind == RF_MSG_CONTROL);
    CHECK(out.control.type == RF_CONTROL_MARK);
    CHECK(strcmp(out.control.label, "take 2 starts") == 0);

    /* A replay's seek and its play state (new in issue 16). */
    rf_message_init(&m, RF_MSG_CONTROL);
    m.control.type = RF_CONTROL_SEEK;
    m.control.t_us = 2500000;
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0);
    CHECK(rf_protocol_decode(&out, NULL, data + 4, len - 4) == 0);
    free(data);
    CHECK(out.kind == RF_MSG_CONTROL);
    CHECK(out.control.type == RF_CONTROL_SEEK);
    CHECK(out.control.t_us == 2500000);
    rf_message_init(&m, RF_MSG_PLAYBACK);
    m.playback.paused = 1;
    m.playback.t_us = 2534046;
    m.playback.stream_us = 38535000;
    m.playback.start_us = 0;
    m.playback.duration_us = 5166934;
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0);
    CHECK(rf_protocol_decode(&out, NULL, data + 4, len - 4) == 0);
    free(data);
    CHECK(out.kind == RF_MSG_PLAYBACK);
    CHECK(out.playback.paused == 1);
    CHECK(out.playback.t_us == 2534046);
    CHECK(out.playback.stream_us == 38535000);
    CHECK(out.playback.duration_us == 5166934);
    CHECK(out.playback.start_us == 0);

    rf_message_init(&m, RF_MSG_RECORD);
    m.record.type = RF_RECORD_STOPPED;
    m.record.frames = 300;
    m.record.t_us = 9966667;
    snprintf(m.record.path, sizeof m.record.path, "take.mocap");
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0);
    CHECK(rf_protocol_decode(&out, NULL, data + 4, len - 4) == 0);
    free(data);
    CHECK(out.kind == RF_MSG_RECORD);
    CHECK(out.record.type == RF_RECORD_STOPPED);
    CHECK(out.record.frames == 300);
    CHECK(out.record.t_us == 9966667);
    CHECK(strcmp(out.record.path, "take.mocap") == 0);
}

/* ---- a minimal protobuf writer for 2015-style messages ---- */

typedef struct {
    uint8_t b[8192];
    size_t n;
} pbw;

static void pb_varint(pbw *w, uint64_t v)
{
    while (v >= 0x80) {
        w->b[w->n++] = (uint8_t)(v | 0x80);
        v >>= 7;
    }
    w->b[w->n++] = (uint8_t)v;
}

static void pb_float(pbw *w, unsigned field, float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    pb_varint(w, field << 3 | 5);
    for (int i = 0; i < 4; i++)
        w->b[w->n++] = (uint8_t)(u >> (8 * i));
}

static void pb_bytes(pbw *w, unsigned field, const pbw *sub)
{
    pb_varint(w, field << 3 | 2);
    pb_varint(w, sub->n);
    memcpy(w->b + w->n, sub->b, sub->n);
    w->n += sub->n;
}

static void test_legacy_messages(void)
{
    /* CommandMessage{CommandType: KinectBody, KinectBody: 25 x TransformTime
     * {Rotation, Time}} as the 2015 server sent it; joint 5 all zero. */
    pbw body = {{0}, 0}, msg = {{0}, 0};
    for (int j = 0; j < RF_KINECT_JOINTS; j++) {
        pbw tt = {{0}, 0}, q = {{0}, 0};
        if (j != 5) {
            pb_float(&q, 1, 0.1f);
            pb_float(&q, 4, 0.99f);
            pb_bytes(&tt, 2, &q);
            pb_float(&tt, 4, 1.5f);
        }
        pb_bytes(&body, 1, &tt);
    }
    pb_varint(&msg, 1 << 3 | 0);
    pb_varint(&msg, 2); /* KinectBody */
    pb_bytes(&msg, 4, &body);
    rf_frame f;
    rf_message out;
    REQUIRE(rf_frame_init(&f, RF_KINECT_JOINTS) == 0);
    CHECK(rf_protocol_decode(&out, &f, msg.b, msg.n) == 0);
    CHECK(out.kind == RF_MSG_FRAME);
    CHECK(out.legacy);
    CHECK(f.body_count == 1);
    CHECK(f.flags == RF_FRAME_BODY);
    CHECK(f.t_us == 1500000);
    CHECK(f.bodies[0].joints[0].flags & RF_JOINT_HAS_ROT);
    CHECK(f.bodies[0].joints[0].state == RF_TRACK_TRACKED);
    CHECK_NEAR(f.bodies[0].joints[0].rot.x, 0.1, 1e-7);
    CHECK(!(f.bodies[0].joints[5].flags & RF_JOINT_HAS_ROT));
    CHECK(f.bodies[0].joints[5].state == RF_TRACK_NOT_TRACKED);

    /* A 2015 KinectFace message: 17 weights, not packed. */
    pbw face = {{0}, 0};
    msg.n = 0;
    for (int k = 0; k < RF_KINECT_FACE_UNITS; k++)
        pb_float(&face, 2, 0.01f * (float)k);
    pb_varint(&msg, 1 << 3 | 0);
    pb_varint(&msg, 3);
    pb_bytes(&msg, 5, &face);
    CHECK(rf_protocol_decode(&out, &f, msg.b, msg.n) == 0);
    CHECK(out.kind == RF_MSG_FRAME);
    CHECK(out.legacy);
    CHECK(f.flags == RF_FRAME_FACE);
    CHECK_NEAR(f.face.weights[16], 0.16, 1e-6);

    /* A key press is known but carries no frame. */
    msg.n = 0;
    pb_varint(&msg, 1 << 3 | 0);
    pb_varint(&msg, 4);
    pb_varint(&msg, 6 << 3 | 0);
    pb_varint(&msg, 65);
    CHECK(rf_protocol_decode(&out, &f, msg.b, msg.n) == 0);
    CHECK(out.kind == RF_MSG_OTHER);
    CHECK(out.legacy_type == 4);
    rf_frame_dispose(&f);
}

static void test_image_header(void)
{
    rf_image_header h = {1280, 720, RF_PIX_BGRA8, 42, -7}, o;
    uint8_t b[RF_IMAGE_HEADER_SIZE];
    rf_image_header_pack(b, &h);
    size_t len = RF_IMAGE_HEADER_SIZE + 1280u * 720u * 4u;
    CHECK(len == RF_IMAGE_HEADER_SIZE + 3686400u);
    CHECK(rf_image_header_unpack(&o, b, len) == 0);
    CHECK(o.width == 1280);
    CHECK(o.height == 720);
    CHECK(o.format == RF_PIX_BGRA8);
    CHECK(o.seq == 42);
    CHECK(o.t_us == -7);
    CHECK(rf_image_header_unpack(&o, b, len - 1) == RF_EPARSE);
    CHECK(rf_image_header_unpack(&o, b, 10) == RF_EPARSE);
    b[6] = 99; /* unknown pixel format */
    CHECK(rf_image_header_unpack(&o, b, len) == RF_EPARSE);
    rf_image_header_pack(b, &h);
    b[0] ^= 1;
    CHECK(rf_image_header_unpack(&o, b, len) == RF_EPARSE);
    CHECK(rf_pixel_size(RF_PIX_GRAY8) == 1);
    CHECK(rf_pixel_size(RF_PIX_RGB8) == 3);
}

static void test_damaged_messages(void)
{
    rf_source *src = NULL;
    rf_frame f, g;
    REQUIRE(rf_source_open(&src, "synthetic:bodies=6") == 0);
    const rf_take_meta *meta = rf_source_meta(src);
    REQUIRE(rf_frame_init(&f, meta->joint_count) == 0);
    REQUIRE(rf_frame_init(&g, 8) == 0); /* fewer joints than sent: the rest is dropped */
    REQUIRE(rf_source_poll(src, &f, rf_protocol_mono_ns()) == 1);
    rf_message m, out;
    rf_message_init(&m, RF_MSG_FRAME);
    uint8_t *data;
    size_t len;
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, &f, meta) == 0);
    uint8_t *copy = malloc(len);
    REQUIRE(copy != NULL);
    uint64_t state = 88172645463325252ull;
    int decoded = 0, bounded = 1;
    for (int i = 0; i < 20000; i++) {
        memcpy(copy, data + 4, len - 4);
        size_t n = len - 4;
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        int flips = 1 + (int)(state % 8);
        for (int k = 0; k < flips; k++) {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            copy[state % n] ^= (uint8_t)(1u << (state >> 40) % 8);
        }
        if (i % 3 == 0)
            n = (size_t)(state >> 20) % n; /* truncated */
        if (rf_protocol_decode(&out, &g, copy, n) == 0) {
            decoded++;
            bounded &= g.body_count <= RF_MAX_BODIES;
        }
    }
    CHECK(bounded);
    CHECK(decoded > 0);
    CHECK(rf_protocol_decode(&out, &g, (const uint8_t *)"\xff\xff\xff", 3) == RF_EPARSE);
    CHECK(rf_protocol_decode(&out, &g, NULL, 0) == 0); /* empty: a valid, empty message */
    free(copy);
    free(data);
    rf_frame_dispose(&f);
    rf_frame_dispose(&g);
    rf_source_free(src);
}

/* VoiceCommand and Viseme messages carry their word and id both ways. */
static void test_voice_and_viseme(void)
{
    uint8_t *data = NULL;
    size_t len = 0;
    rf_message m, back;
    rf_message_init(&m, RF_MSG_OTHER);
    m.legacy_type = 1; /* VoiceCommand */
    snprintf(m.voice_command, sizeof m.voice_command, "%s", "forward");
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0);
    REQUIRE(rf_protocol_decode(&back, NULL, data + 4, len - 4) == 0);
    CHECK(back.kind == RF_MSG_OTHER);
    CHECK(back.legacy_type == 1);
    CHECK(strcmp(back.voice_command, "forward") == 0);
    free(data);
    rf_message_init(&m, RF_MSG_OTHER);
    m.legacy_type = 0; /* Viseme */
    m.viseme = 21;
    REQUIRE(rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0);
    REQUIRE(rf_protocol_decode(&back, NULL, data + 4, len - 4) == 0);
    CHECK(back.legacy_type == 0);
    CHECK(back.viseme == 21);
    CHECK(back.voice_command[0] == 0);
    free(data);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_frame_roundtrip);
    RUN(test_custom_joints);
    RUN(test_hello_control_record);
    RUN(test_legacy_messages);
    RUN(test_image_header);
    RUN(test_damaged_messages);
    RUN(test_voice_and_viseme);
    return TEST_EXIT();
}
