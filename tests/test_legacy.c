/*
 * test_legacy.c - the original (2015) .mocap: a fixture encoded with protoc
 * reads back exactly, the writer's output is a MoCapData message, absent
 * fields and empty messages are accepted, garbage is an error.
 */
#include <stdint.h>

#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/take.h"
#include "test.h"

static int have_protoc(void)
{
    return system("command -v protoc >/dev/null 2>&1") == 0 && getenv("RF_PROTO_DIR");
}

static int spit(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    int ok = fwrite(data, 1, len, f) == len;
    return fclose(f) == 0 && ok ? 0 : -1;
}

/* Reads a whole legacy file; 0 or the error. */
static int read_legacy(rf_take *take, const char *path)
{
    return rf_take_read_file(take, path, RF_FMT_MOCAP_LEGACY);
}

static void check_quat(rf_quat q, float x, float y, float z, float w)
{
    CHECK_NEAR(q.x, x, 1e-6);
    CHECK_NEAR(q.y, y, 1e-6);
    CHECK_NEAR(q.z, z, 1e-6);
    CHECK_NEAR(q.w, w, 1e-6);
}

/* Expected tracked joints of the fixture's body frames. */
typedef struct {
    int joint;
    int has_rot;
    float q[4];
    float pos[3];
} expect_joint;

static void check_body(const rf_frame *f, int64_t t, const expect_joint *ex, size_t n)
{
    CHECK(f->t_us == t);
    CHECK(f->flags == RF_FRAME_BODY);
    REQUIRE(f->body_count == 1);
    const rf_body *b = &f->bodies[0];
    CHECK(b->id == 0);
    for (int j = 0; j < RF_KINECT_JOINTS; j++) {
        const expect_joint *e = NULL;
        for (size_t i = 0; i < n; i++)
            if (ex[i].joint == j)
                e = &ex[i];
        const rf_joint *jt = &b->joints[j];
        if (!e) {
            CHECK(jt->state == RF_TRACK_NOT_TRACKED);
            CHECK(!(jt->flags & RF_JOINT_HAS_ROT));
            continue;
        }
        CHECK(jt->state == RF_TRACK_TRACKED);
        CHECK(!!(jt->flags & RF_JOINT_HAS_ROT) == e->has_rot);
        if (e->has_rot)
            check_quat(jt->rot, e->q[0], e->q[1], e->q[2], e->q[3]);
        CHECK_NEAR(jt->pos.x, e->pos[0], 1e-6);
        CHECK_NEAR(jt->pos.y, e->pos[1], 1e-6);
        CHECK_NEAR(jt->pos.z, e->pos[2], 1e-6);
    }
}

static void test_fixture(void)
{
    char txt[512], bin[512], cmd[2048];
    const char *proto = getenv("RF_PROTO_DIR");
    rf_take take;
    rf_format fmt = RF_FMT_UNKNOWN;
    if (!have_protoc()) {
        printf("    note: protoc or RF_PROTO_DIR missing, fixture not encoded\n");
        return;
    }
    test_data_path(txt, sizeof txt, "legacy_face.txtpb");
    test_tmp_path(bin, sizeof bin, "legacy_face.mocap");
    snprintf(cmd, sizeof cmd,
             "protoc --encode=reflecta.legacy.MoCapData -I '%s' '%s/legacy.proto' < '%s' > '%s'",
             proto, proto, txt, bin);
    REQUIRE(system(cmd) == 0);
    REQUIRE(rf_format_detect(&fmt, bin) == 0);
    CHECK(fmt == RF_FMT_MOCAP_LEGACY);
    int err = rf_take_read_file(&take, bin, RF_FMT_UNKNOWN);
    if (err < 0)
        fprintf(stderr, "%s\n", rf_error_last()->message);
    REQUIRE(err == 0);
    CHECK(take.meta.joint_set == RF_JOINTS_KINECT2);
    CHECK(take.meta.joint_count == RF_KINECT_JOINTS);
    CHECK(take.meta.face_set == RF_FACE_KINECT17);
    CHECK(take.meta.face_channel_count == RF_KINECT_FACE_UNITS);
    CHECK(take.meta.nominal_fps == 30.0f);
    CHECK(strcmp(take.meta.source, "Reflecta 2015 .mocap legacy_face.mocap") == 0);
    REQUIRE(take.count == 5);

    /* Body and face timelines, merged in time order. */
    static const expect_joint b0[] = {{0, 1, {0, 0, 0, 1}, {0, 0, 0}},
                                      {1, 1, {0, 0.6f, 0, 0.8f}, {0, 0, 0}},
                                      {2, 1, {0.5f, 0.5f, 0.5f, 0.5f}, {0, 0, 0}},
                                      {3, 0, {0, 0, 0, 0}, {0, 0, 0}},
                                      {20, 1, {0, 0, 0.6f, 0.8f}, {0, 0, 0}}};
    static const expect_joint b1[] = {{0, 1, {0, 0, 0, -1}, {0, 0, 0}},
                                      {1, 1, {0.6f, 0, 0, 0.8f}, {0, 0, 0}},
                                      {3, 0, {0, 0, 0, 0}, {0, 0, 0}},
                                      {4, 1, {0, 0, 0, 1}, {0, 0, 0}}};
    static const expect_joint b2[] = {{0, 1, {0, 0, 0.6f, 0.8f}, {0.25f, 1.5f, 2.0f}},
                                      {2, 1, {0.5f, -0.5f, 0.5f, -0.5f}, {0, 0, 0}},
                                      {3, 0, {0, 0, 0, 0}, {0, 0, 0}},
                                      {4, 1, {0, 1, 0, 0}, {0, 0, 0}}};
    check_body(&take.frames[0], 100000, b0, 5);
    check_body(&take.frames[2], 200000, b1, 4);
    check_body(&take.frames[4], 300000, b2, 4);

    const rf_frame *f1 = &take.frames[1], *f2 = &take.frames[3];
    CHECK(f1->flags == RF_FRAME_FACE);
    CHECK(f2->flags == RF_FRAME_FACE);
    CHECK(f1->body_count == 0);
    CHECK(f2->body_count == 0);
    CHECK(f1->t_us == 150000);
    CHECK(f1->face.t_us == 150000);
    CHECK(f2->t_us == 250000);
    CHECK(f2->face.t_us == 250000);
    CHECK(f1->face.has_head);
    CHECK(f2->face.has_head);
    CHECK_NEAR(f1->face.head_pos.x, 0.1, 1e-7);
    CHECK_NEAR(f1->face.head_pos.y, 0.2, 1e-7);
    CHECK_NEAR(f1->face.head_pos.z, 1.5, 1e-7);
    check_quat(f1->face.head_rot, 0, 0.6f, 0, 0.8f);
    CHECK_NEAR(f2->face.head_pos.x, -0.1, 1e-7);
    CHECK_NEAR(f2->face.head_pos.z, 1.25, 1e-7);
    check_quat(f2->face.head_rot, 0, 0, 0, 1);
    for (int i = 0; i < RF_KINECT_FACE_UNITS; i++) {
        CHECK_NEAR(f1->face.weights[i], 0.05 * i, 1e-6);
        CHECK_NEAR(f2->face.weights[i], -0.01 * i, 1e-6);
    }
    rf_take_dispose(&take);
}

/* Hand-made bytes: absent fields and empty messages. */
static void test_absent_fields(void)
{
    char path[512];
    rf_take take;

    /* An empty file is no take (issue 18: it was read as an empty one). */
    test_tmp_path(path, sizeof path, "legacy_empty.mocap");
    REQUIRE(spit(path, "", 0) == 0);
    CHECK(read_legacy(&take, path) == RF_ETRUNC);
    CHECK(strstr(rf_error_last()->message, "empty") != NULL);

    /* BodyFrames {}, then BodyFrames { SkeletonTransforms {} SkeletonTransforms
     * { Time: 0.5 } SkeletonTransforms { Rotation { W: 1 } } }, then
     * FaceFrames { 17 ExpressionWeights, no FaceTransform }: an empty body
     * frame (no body, time 0), joint 1 tracked without orientation and
     * joint 2 with one at 0.5 s, and a face without head pose at time 0. */
    static const unsigned char bodies[] = {
        0x0a, 0x00,                                      /* BodyFrames {} */
        0x0a, 18,                                        /* BodyFrames { */
        0x0a, 0x00,                                      /*   SkeletonTransforms {} */
        0x0a, 0x05,  0x25, 0x00, 0x00, 0x00, 0x3f,       /*   { Time: 0.5 } */
        0x0a, 0x07,  0x12, 0x05, 0x25, 0x00, 0x00, 0x80, /*   { Rotation { W: 1 } } */
        0x3f,                                            /* } */
        0x12, 17 * 5};                                   /* FaceFrames { (weights follow) */
    unsigned char file[256];
    size_t n = sizeof bodies;
    memcpy(file, bodies, n);
    for (int i = 0; i < 17; i++) {
        float w = (float)i / 16.0f;
        uint32_t u;
        memcpy(&u, &w, 4);
        file[n++] = 0x15; /* field 2, fixed32, not packed */
        for (int k = 0; k < 4; k++)
            file[n++] = (unsigned char)(u >> (8 * k));
    }
    test_tmp_path(path, sizeof path, "legacy_sparse.mocap");
    REQUIRE(spit(path, file, n) == 0);
    int err = read_legacy(&take, path);
    if (err < 0)
        fprintf(stderr, "%s\n", rf_error_last()->message);
    REQUIRE(err == 0);
    REQUIRE(take.count == 3);
    CHECK(take.meta.face_set == RF_FACE_KINECT17);
    /* The empty body frame and the face at 0 (body first), then the body. */
    CHECK(take.frames[0].flags == RF_FRAME_BODY);
    CHECK(take.frames[0].body_count == 0);
    CHECK(take.frames[0].t_us == 0);
    const rf_frame *face = &take.frames[1], *b = &take.frames[2];
    CHECK(b->flags == RF_FRAME_BODY);
    CHECK(b->t_us == 500000);
    REQUIRE(b->body_count == 1);
    CHECK(b->bodies[0].joints[0].state == RF_TRACK_NOT_TRACKED);
    CHECK(b->bodies[0].joints[1].state == RF_TRACK_TRACKED);
    CHECK(!(b->bodies[0].joints[1].flags & RF_JOINT_HAS_ROT));
    CHECK(b->bodies[0].joints[2].state == RF_TRACK_TRACKED);
    CHECK(b->bodies[0].joints[2].flags & RF_JOINT_HAS_ROT);
    check_quat(b->bodies[0].joints[2].rot, 0, 0, 0, 1);
    for (int j = 3; j < RF_KINECT_JOINTS; j++)
        CHECK(b->bodies[0].joints[j].state == RF_TRACK_NOT_TRACKED);
    CHECK(face->flags == RF_FRAME_FACE);
    CHECK(face->t_us == 0);
    CHECK(!face->face.has_head);
    for (int i = 0; i < 17; i++)
        CHECK(face->face.weights[i] == (float)i / 16.0f);
    rf_take_dispose(&take);
}

static void test_errors(void)
{
    char path[512];
    rf_take take;
    rf_reader *r = NULL;

    /* Not protobuf: wire type 7 does not exist. */
    test_tmp_path(path, sizeof path, "legacy_garbage.mocap");
    REQUIRE(spit(path, "\x07garbage\xff\xff", 10) == 0);
    CHECK(rf_reader_open(&r, path, RF_FMT_MOCAP_LEGACY) == RF_EPARSE);
    CHECK(strstr(rf_error_last()->message, "MoCapData") != NULL);

    /* A face frame with 16 weights: the error names the frame. */
    unsigned char buf[256];
    size_t n = 0;
    buf[n++] = 0x12;
    buf[n++] = 16 * 5;
    for (int i = 0; i < 16; i++) {
        buf[n++] = 0x15;
        memset(buf + n, 0, 4);
        n += 4;
    }
    REQUIRE(spit(path, buf, n) == 0);
    CHECK(rf_reader_open(&r, path, RF_FMT_MOCAP_LEGACY) == RF_EPARSE);
    CHECK(strstr(rf_error_last()->message, "face frame 0 has 16 expression weights") != NULL);

    /* 26 transforms in a body frame. */
    n = 0;
    buf[n++] = 0x0a;
    buf[n++] = 26 * 2;
    for (int i = 0; i < 26; i++) {
        buf[n++] = 0x0a;
        buf[n++] = 0x00;
    }
    REQUIRE(spit(path, buf, n) == 0);
    CHECK(rf_reader_open(&r, path, RF_FMT_MOCAP_LEGACY) == RF_EPARSE);
    CHECK(strstr(rf_error_last()->message, "body frame 0 has 26 transforms") != NULL);

    /* Random bytes: an error or a take, never a crash. */
    uint32_t s = 12345;
    int errors = 0;
    for (int round = 0; round < 2000; round++) {
        size_t len = 1 + round % 97;
        for (size_t i = 0; i < len; i++) {
            s = s * 1664525u + 1013904223u;
            buf[i] = (unsigned char)(s >> 24);
        }
        REQUIRE(spit(path, buf, len) == 0);
        if (read_legacy(&take, path) < 0)
            errors++;
        else
            rf_take_dispose(&take);
    }
    CHECK(errors > 0);

    /* The writer takes Kinect 25-joint takes only. */
    rf_take_meta meta;
    rf_writer *w = NULL;
    memset(&meta, 0, sizeof meta);
    meta.joint_set = RF_JOINTS_CUSTOM;
    meta.joint_count = 3;
    meta.joint_parents[0] = -1;
    test_tmp_path(path, sizeof path, "legacy_custom.mocap");
    CHECK(rf_writer_open(&w, path, RF_FMT_MOCAP_LEGACY, &meta, NULL) == RF_EUNSUP);
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_ARKIT52);
    CHECK(rf_writer_open(&w, path, RF_FMT_MOCAP_LEGACY, &meta, NULL) == RF_EUNSUP);
}

/* A Kinect take with two bodies (the first not tracked) and a face. */
static void make_take(rf_take *take, int frames)
{
    rf_take_meta meta;
    rf_frame f;
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_KINECT17);
    meta.nominal_fps = 30.0f;
    rf_take_init(take, &meta);
    rf_frame_init(&f, RF_KINECT_JOINTS);
    for (int i = 0; i < frames; i++) {
        rf_frame_clear(&f);
        f.t_us = 1000000 + (int64_t)i * 33333;
        f.flags = RF_FRAME_BODY | (i % 2 ? RF_FRAME_FACE : 0);
        rf_body *ghost = rf_frame_add_body(&f, 5);
        ghost->state = RF_TRACK_NOT_TRACKED;
        rf_body *b = rf_frame_add_body(&f, 9);
        b->hand_state[RF_LEFT] = RF_HAND_OPEN;
        for (int j = 0; j < RF_KINECT_JOINTS; j++) {
            rf_joint *jt = &b->joints[j];
            jt->state = j == 13   ? RF_TRACK_NOT_TRACKED
                        : j == 14 ? RF_TRACK_INFERRED
                                  : RF_TRACK_TRACKED;
            jt->pos = rf_vec3_make(0.01f * (float)j, 1.0f + 0.001f * (float)i, 2.0f);
            if (!rf_kinect_joint_is_leaf(j)) {
                jt->rot = rf_quat_from_axis_angle(rf_vec3_make(0, 0, 1), 0.1f * (float)(i + j));
                jt->flags = RF_JOINT_HAS_ROT;
            }
        }
        if (f.flags & RF_FRAME_FACE) {
            f.face.t_us = f.t_us + 2000;
            f.face.has_head = i % 4 == 1;
            f.face.head_pos = rf_vec3_make(0, 0.5f, 1.8f);
            f.face.head_rot = rf_quat_from_axis_angle(rf_vec3_make(0, 1, 0), 0.2f);
            for (int k = 0; k < RF_KINECT_FACE_UNITS; k++)
                f.face.weights[k] = 0.01f * (float)(k + i);
        }
        rf_take_append(take, &f);
    }
    rf_frame_dispose(&f);
}

static void test_writer_roundtrip(void)
{
    char path[512], out[512], cmd[2048];
    const char *proto = getenv("RF_PROTO_DIR");
    rf_take take, back;
    rf_write_options opt;
    rf_writer *w = NULL;
    make_take(&take, 12);
    test_tmp_path(path, sizeof path, "legacy_written.mocap");
    rf_write_options_init(&opt);
    opt.flags = RF_WRITE_LEGACY;
    REQUIRE(rf_writer_open(&w, path, RF_FMT_MOCAP, &take.meta, &opt) == 0);
    for (size_t i = 0; i < take.count; i++)
        REQUIRE(rf_writer_write(w, &take.frames[i]) == 0);
    REQUIRE(rf_writer_close(w) == 0);

    if (have_protoc()) {
        test_tmp_path(out, sizeof out, "legacy_written.txt");
        snprintf(
            cmd, sizeof cmd,
            "protoc --decode=reflecta.legacy.MoCapData -I '%s' '%s/legacy.proto' < '%s' > '%s'",
            proto, proto, path, out);
        CHECK(system(cmd) == 0);
        snprintf(cmd, sizeof cmd, "test $(grep -c '^BodyFrames {' '%s') -eq 12", out);
        CHECK(system(cmd) == 0);
        snprintf(cmd, sizeof cmd, "test $(grep -c '^FaceFrames {' '%s') -eq 6", out);
        CHECK(system(cmd) == 0);
    } else {
        printf("    note: protoc missing, writer output not decoded with protoc\n");
    }

    REQUIRE(rf_take_read_file(&back, path, RF_FMT_UNKNOWN) == 0);
    REQUIRE(back.count == 18);
    size_t bi = 0, fi = 0;
    for (size_t k = 0; k < back.count; k++) {
        const rf_frame *g = &back.frames[k];
        if (g->flags == RF_FRAME_BODY) {
            const rf_frame *src = &take.frames[bi++];
            const rf_body *sb = &src->bodies[1];
            CHECK(g->t_us == src->t_us);
            REQUIRE(g->body_count == 1);
            for (int j = 0; j < RF_KINECT_JOINTS; j++) {
                const rf_joint *a = &sb->joints[j], *c = &g->bodies[0].joints[j];
                CHECK(c->state ==
                      (a->state == RF_TRACK_NOT_TRACKED ? RF_TRACK_NOT_TRACKED : RF_TRACK_TRACKED));
                if (a->state == RF_TRACK_NOT_TRACKED)
                    continue;
                CHECK((c->flags & RF_JOINT_HAS_ROT) == (a->flags & RF_JOINT_HAS_ROT));
                CHECK_NEAR(c->pos.x, a->pos.x, 1e-7);
                CHECK_NEAR(c->pos.y, a->pos.y, 1e-7);
                if (a->flags & RF_JOINT_HAS_ROT)
                    check_quat(c->rot, a->rot.x, a->rot.y, a->rot.z, a->rot.w);
            }
        } else {
            REQUIRE(g->flags == RF_FRAME_FACE);
            const rf_frame *src = &take.frames[2 * fi + 1];
            fi++;
            CHECK(g->t_us == src->face.t_us);
            CHECK(g->face.t_us == src->face.t_us);
            CHECK(g->face.has_head == src->face.has_head);
            for (int u = 0; u < RF_KINECT_FACE_UNITS; u++)
                CHECK(g->face.weights[u] == src->face.weights[u]);
        }
    }
    CHECK(bi == 12);
    CHECK(fi == 6);
    rf_take_dispose(&back);
    rf_take_dispose(&take);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_fixture);
    RUN(test_absent_fields);
    RUN(test_errors);
    RUN(test_writer_roundtrip);
    return TEST_EXIT();
}
