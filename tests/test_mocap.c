/*
 * test_mocap.c - the .mocap v2 format: exact round trips, torn tails at
 * every byte, corruption, a SIGKILLed recording, the size of a minute of
 * capture, and the file as a protobuf Take message (protoc).
 */
#include <signal.h>
#include <stdint.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/take.h"
#include "test.h"

/* Tolerances: the quantum (1e-6) for positions and weights; rotations get
 * the reader's renormalization of the rounded components on top. */
#define TOL_POS 1e-6
#define TOL_ROT 2e-6
#define TOL_W   1e-6

/* ---- deterministic pseudo-random numbers ---- */

static uint64_t rng_state = 88172645463325252ull;

static void rng_seed(uint64_t s)
{
    rng_state = s ? s : 1;
}

static uint32_t rng_u32(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 16);
}

/* Uniform in [lo, hi). */
static float rng_range(float lo, float hi)
{
    return lo + (hi - lo) * (float)(rng_u32() % 1000000u) / 1000000.0f;
}

static rf_quat rng_quat(void)
{
    rf_vec3 axis = rf_vec3_make(rng_range(-1, 1), rng_range(-1, 1), rng_range(-1, 1));
    if (rf_vec3_length(axis) < 1e-3f)
        axis = rf_vec3_make(0, 1, 0);
    return rf_quat_from_axis_angle(rf_vec3_normalize(axis), rng_range(-3.1f, 3.1f));
}

/* ---- comparing frames ---- */

static int near(double a, double b, double tol)
{
    return fabs(a - b) <= tol;
}

/* 1 when b reproduces a (flags, states and ids exactly, values within the
 * quantum); prints the first difference otherwise. */
static int frame_same(const rf_frame *a, const rf_frame *b, size_t jc, size_t fc)
{
#define DIFF(...)                                                                                  \
    do {                                                                                           \
        fprintf(stderr, "frame t=%lld: ", (long long)a->t_us);                                     \
        fprintf(stderr, __VA_ARGS__);                                                              \
        fprintf(stderr, "\n");                                                                     \
        return 0;                                                                                  \
    } while (0)
    if (a->t_us != b->t_us)
        DIFF("t %lld vs %lld", (long long)a->t_us, (long long)b->t_us);
    if (a->flags != b->flags)
        DIFF("flags %u vs %u", a->flags, b->flags);
    if (a->flags & RF_FRAME_BODY) {
        if (a->body_count != b->body_count)
            DIFF("body count %u vs %u", a->body_count, b->body_count);
        for (uint32_t i = 0; i < a->body_count; i++) {
            const rf_body *x = &a->bodies[i], *y = &b->bodies[i];
            if (x->id != y->id || x->state != y->state)
                DIFF("body %u id/state", i);
            for (int h = 0; h < 2; h++)
                if (x->hand_state[h] != y->hand_state[h] || x->hand_conf[h] != y->hand_conf[h])
                    DIFF("body %u hand %d", i, h);
            for (size_t j = 0; j < jc; j++) {
                const rf_joint *p = &x->joints[j], *q = &y->joints[j];
                if (p->state != q->state || p->flags != q->flags)
                    DIFF("body %u joint %zu state %u/%u flags %u/%u", i, j, p->state, q->state,
                         p->flags, q->flags);
                if (!near(p->pos.x, q->pos.x, TOL_POS) || !near(p->pos.y, q->pos.y, TOL_POS) ||
                    !near(p->pos.z, q->pos.z, TOL_POS))
                    DIFF("body %u joint %zu position (%.7f %.7f %.7f) vs (%.7f %.7f %.7f)", i, j,
                         (double)p->pos.x, (double)p->pos.y, (double)p->pos.z, (double)q->pos.x,
                         (double)q->pos.y, (double)q->pos.z);
                if ((p->flags & RF_JOINT_HAS_ROT) &&
                    (!near(p->rot.x, q->rot.x, TOL_ROT) || !near(p->rot.y, q->rot.y, TOL_ROT) ||
                     !near(p->rot.z, q->rot.z, TOL_ROT) || !near(p->rot.w, q->rot.w, TOL_ROT)))
                    DIFF("body %u joint %zu rotation", i, j);
            }
        }
    }
    if (a->flags & RF_FRAME_FACE) {
        const rf_face *f = &a->face, *g = &b->face;
        if (f->t_us != g->t_us || f->has_head != g->has_head || f->quality != g->quality)
            DIFF("face t/head/quality");
        if (f->has_head && (!near(f->head_pos.x, g->head_pos.x, TOL_POS) ||
                            !near(f->head_pos.y, g->head_pos.y, TOL_POS) ||
                            !near(f->head_pos.z, g->head_pos.z, TOL_POS) ||
                            !near(f->head_rot.x, g->head_rot.x, TOL_ROT) ||
                            !near(f->head_rot.y, g->head_rot.y, TOL_ROT) ||
                            !near(f->head_rot.z, g->head_rot.z, TOL_ROT) ||
                            !near(f->head_rot.w, g->head_rot.w, TOL_ROT)))
            DIFF("head pose");
        for (size_t i = 0; i < fc; i++)
            if (!near(f->weights[i], g->weights[i], TOL_W))
                DIFF("weight %zu %.7f vs %.7f", i, (double)f->weights[i], (double)g->weights[i]);
    }
    return 1;
#undef DIFF
}

static int file_size(const char *path, long *out)
{
    struct stat st;
    if (stat(path, &st) != 0)
        return -1;
    *out = (long)st.st_size;
    return 0;
}

static int spit(const char *path, const void *data, size_t len)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        return -1;
    int ok = fwrite(data, 1, len, f) == len;
    return fclose(f) == 0 && ok ? 0 : -1;
}

/* Writes take to path; 0 or the error. */
static int write_take(const char *path, const rf_take *take, uint32_t flags)
{
    rf_write_options opt;
    rf_writer *w = NULL;
    int err;
    rf_write_options_init(&opt);
    opt.flags = flags;
    if ((err = rf_writer_open(&w, path, RF_FMT_MOCAP, &take->meta, &opt)) < 0)
        return err;
    for (size_t i = 0; i < take->count; i++)
        if ((err = rf_writer_write(w, &take->frames[i])) < 0) {
            rf_writer_abort(w);
            return err;
        }
    return rf_writer_close(w);
}

/* Reads path to the end: frames read or a negative error; stats out. */
static long read_count(const char *path, rf_reader_stats *stats)
{
    rf_reader *r = NULL;
    rf_frame f;
    long n = 0;
    int rc = rf_reader_open(&r, path, RF_FMT_MOCAP);
    memset(stats, 0, sizeof *stats);
    if (rc < 0)
        return rc;
    if (rf_frame_init(&f, rf_reader_meta(r)->joint_count) < 0) {
        rf_reader_free(r);
        return RF_ENOMEM;
    }
    while ((rc = rf_reader_next(r, &f)) > 0)
        n++;
    rf_reader_stats_get(r, stats);
    rf_frame_dispose(&f);
    rf_reader_free(r);
    return rc < 0 ? rc : n;
}

/* Write, read back, compare every frame and the metadata. */
static void check_roundtrip(const rf_take *take, const char *name)
{
    char path[512];
    rf_take back;
    test_tmp_path(path, sizeof path, name);
    int err = write_take(path, take, 0);
    if (err < 0)
        fprintf(stderr, "%s\n", rf_error_last()->message);
    REQUIRE(err == 0);
    err = rf_take_read_file(&back, path, RF_FMT_UNKNOWN);
    if (err < 0)
        fprintf(stderr, "%s\n", rf_error_last()->message);
    REQUIRE(err == 0);
    const rf_take_meta *a = &take->meta, *b = &back.meta;
    CHECK(strcmp(a->source, b->source) == 0);
    CHECK(a->start_unix_us == b->start_unix_us);
    CHECK(a->nominal_fps == b->nominal_fps);
    CHECK(a->clock_origin == b->clock_origin);
    CHECK(a->clock_tick_ns == b->clock_tick_ns);
    CHECK(a->joint_set == b->joint_set);
    CHECK(a->joint_count == b->joint_count);
    for (size_t j = 0; j < a->joint_count && j < b->joint_count; j++) {
        CHECK(strcmp(a->joint_names[j], b->joint_names[j]) == 0);
        CHECK(a->joint_parents[j] == b->joint_parents[j]);
        CHECK(a->joint_offsets[j].x == b->joint_offsets[j].x);
        CHECK(a->joint_offsets[j].y == b->joint_offsets[j].y);
        CHECK(a->joint_offsets[j].z == b->joint_offsets[j].z);
    }
    CHECK(a->face_set == b->face_set);
    CHECK(a->face_channel_count == b->face_channel_count);
    for (size_t i = 0; i < a->face_channel_count && i < b->face_channel_count; i++)
        CHECK(strcmp(a->face_channel_names[i], b->face_channel_names[i]) == 0);
    CHECK(back.count == take->count);
    for (size_t i = 0; i < take->count && i < back.count; i++)
        CHECK(frame_same(&take->frames[i], &back.frames[i], a->joint_count, a->face_channel_count));
    rf_take_dispose(&back);
}

/* ---- generators ---- */

static void fill_body(rf_body *b, size_t jc, int frame_no, int kinect)
{
    for (size_t j = 0; j < jc; j++) {
        rf_joint *jt = &b->joints[j];
        jt->pos = rf_vec3_make(rng_range(-3, 3), rng_range(-1, 2), rng_range(0.5f, 4.5f));
        jt->state = (uint8_t)(rng_u32() % 3);
        jt->flags = 0;
        int leaf = kinect && rf_kinect_joint_is_leaf((int)j);
        /* Leaves never have one; joint 5 only in every other frame. */
        if (!leaf && !(j == 5 && frame_no % 2)) {
            jt->rot = rng_quat();
            jt->flags |= RF_JOINT_HAS_ROT;
        }
        if (rng_u32() % 9 == 0)
            jt->flags |= RF_JOINT_FILLED;
    }
    b->state = (uint8_t)(1 + rng_u32() % 2);
    b->hand_state[RF_LEFT] = (uint8_t)(rng_u32() % 5);
    b->hand_state[RF_RIGHT] = (uint8_t)(rng_u32() % 5);
    b->hand_conf[RF_LEFT] = (uint8_t)(rng_u32() % 2);
    b->hand_conf[RF_RIGHT] = (uint8_t)(rng_u32() % 2);
}

static void fill_face(rf_face *f, int64_t t, size_t fc, int frame_no)
{
    f->t_us = t - 5000;
    f->has_head = frame_no % 3 != 0;
    if (f->has_head) {
        f->head_pos = rf_vec3_make(rng_range(-0.5f, 0.5f), rng_range(0.2f, 0.8f), 1.8f);
        f->head_rot = rng_quat();
    }
    f->quality = frame_no % 4 == 0 ? -1.0f : rng_range(0, 1);
    for (size_t i = 0; i < fc; i++)
        f->weights[i] = rng_range(-1, 1);
}

/* A Kinect take: 2 bodies that come and go and swap places, a face on
 * most frames, a face-only frame and an empty body sample. */
static void make_kinect_take(rf_take *take, int frames)
{
    rf_take_meta meta;
    rf_frame f;
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_KINECT17);
    meta.nominal_fps = 30.0f;
    meta.start_unix_us = 1700000000123456;
    meta.clock_origin = 1234567890123;
    meta.clock_tick_ns = 100;
    snprintf(meta.source, sizeof meta.source, "synthetic two-body take");
    rf_take_init(take, &meta);
    rf_frame_init(&f, RF_KINECT_JOINTS);
    rng_seed(42);
    for (int i = 0; i < frames; i++) {
        rf_frame_clear(&f);
        f.t_us = 1000 + (int64_t)i * 33333;
        f.flags = RF_FRAME_BODY | (i % 5 != 2 ? RF_FRAME_FACE : 0);
        if (i == 7)
            f.flags = RF_FRAME_FACE; /* face only: bodies refer past it */
        if (f.flags & RF_FRAME_BODY && i != 11) {
            int b_in = (i >= 3 && i < 9) || i >= 14;
            int swap = i >= 5 && i < 8;
            if (swap && b_in)
                fill_body(rf_frame_add_body(&f, 7), RF_KINECT_JOINTS, i, 1);
            fill_body(rf_frame_add_body(&f, 0xfedcba9876543210ull), RF_KINECT_JOINTS, i, 1);
            if (!swap && b_in)
                fill_body(rf_frame_add_body(&f, 7), RF_KINECT_JOINTS, i, 1);
        }
        if (f.flags & RF_FRAME_FACE)
            fill_face(&f.face, f.t_us, meta.face_channel_count, i);
        rf_take_append(take, &f);
    }
    rf_frame_dispose(&f);
}

static void test_roundtrip_kinect(void)
{
    rf_take take;
    make_kinect_take(&take, 24);
    check_roundtrip(&take, "kinect.mocap");
    rf_take_dispose(&take);
}

static void test_roundtrip_custom(void)
{
    rf_take_meta meta;
    rf_take take;
    rf_frame f;
    memset(&meta, 0, sizeof meta);
    meta.joint_set = RF_JOINTS_CUSTOM;
    meta.joint_count = 31;
    rng_seed(7);
    for (size_t j = 0; j < 31; j++) {
        snprintf(meta.joint_names[j], sizeof meta.joint_names[j], "bone_%zu_with_a_long_name", j);
        /* Joint 30 is the root and the parent of joint 0. */
        meta.joint_parents[j] = (int16_t)(j == 30 ? -1 : j == 0 ? 30 : (int)(j - 1) / 2);
        meta.joint_offsets[j] = rf_vec3_make(rng_range(-0.3f, 0.3f), rng_range(0, 0.5f), 0.01f);
    }
    meta.nominal_fps = 120.0f;
    snprintf(meta.source, sizeof meta.source, "custom rig");
    rf_take_init(&take, &meta);
    rf_frame_init(&f, 31);
    for (int i = 0; i < 30; i++) {
        rf_frame_clear(&f);
        f.t_us = (int64_t)i * 8333;
        f.flags = RF_FRAME_BODY;
        fill_body(rf_frame_add_body(&f, 1), 31, i, 0);
        rf_take_append(&take, &f);
    }
    check_roundtrip(&take, "custom.mocap");
    rf_frame_dispose(&f);
    rf_take_dispose(&take);
}

static void test_roundtrip_arkit(void)
{
    rf_take_meta meta;
    rf_take take;
    rf_frame f;
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_ARKIT52);
    meta.nominal_fps = 60.0f;
    rf_take_init(&take, &meta);
    rf_frame_init(&f, RF_KINECT_JOINTS);
    rng_seed(99);
    for (int i = 0; i < 40; i++) {
        rf_frame_clear(&f);
        f.t_us = 5000000 + (int64_t)i * 16667;
        f.flags = RF_FRAME_FACE;
        fill_face(&f.face, f.t_us, 52, i);
        for (size_t c = 0; c < 52; c++)
            f.face.weights[c] = rng_range(0, 1);
        f.face.weights[i % 52] = 1.0f;
        f.face.weights[(i + 1) % 52] = 0.0f;
        rf_take_append(&take, &f);
    }
    check_roundtrip(&take, "arkit.mocap");
    rf_frame_dispose(&f);
    rf_take_dispose(&take);
}

/* A writer that rejects what it cannot store, instead of storing garbage. */
static void test_writer_range(void)
{
    rf_take take;
    rf_writer *w = NULL;
    char path[512];
    make_kinect_take(&take, 2);
    test_tmp_path(path, sizeof path, "range.mocap");
    REQUIRE(rf_writer_open(&w, path, RF_FMT_MOCAP, &take.meta, NULL) == 0);
    take.frames[0].bodies[0].joints[3].pos.x = 1001.0f;
    CHECK(rf_writer_write(w, &take.frames[0]) == RF_ERANGE);
    CHECK(strstr(rf_error_last()->message, "joint 3") != NULL);
    rf_writer_abort(w);
    REQUIRE(rf_writer_open(&w, path, RF_FMT_MOCAP, &take.meta, NULL) == 0);
    take.frames[1].face.weights[2] = NAN;
    CHECK(rf_writer_write(w, &take.frames[1]) == RF_ERANGE);
    rf_writer_abort(w);
    rf_take_dispose(&take);
}

/* ---- hand-made protobuf bytes ---- */

typedef struct {
    unsigned char b[512];
    size_t n;
} bytes;

static void put_varint(bytes *o, uint64_t v)
{
    while (v >= 0x80) {
        o->b[o->n++] = (unsigned char)(v | 0x80);
        v >>= 7;
    }
    o->b[o->n++] = (unsigned char)v;
}

static void put_key_varint(bytes *o, unsigned field, uint64_t v)
{
    put_varint(o, (uint64_t)field << 3);
    put_varint(o, v);
}

static void put_string(bytes *o, unsigned field, const char *s)
{
    put_varint(o, ((uint64_t)field << 3) | 2);
    put_varint(o, strlen(s));
    memcpy(o->b + o->n, s, strlen(s));
    o->n += strlen(s);
}

/* ---- torn tails and corruption ---- */

/* Writes take recording where each record ends; returns the frame count. */
static size_t write_with_ends(const char *path, const rf_take *take, long *header_end, long *ends)
{
    rf_writer *w = NULL;
    if (rf_writer_open(&w, path, RF_FMT_MOCAP, &take->meta, NULL) < 0)
        return 0;
    *header_end = (long)rf_writer_bytes(w);
    for (size_t i = 0; i < take->count; i++) {
        if (rf_writer_write(w, &take->frames[i]) < 0) {
            rf_writer_abort(w);
            return 0;
        }
        ends[i] = (long)rf_writer_bytes(w);
    }
    return rf_writer_close(w) == 0 ? take->count : 0;
}

static void test_torn_tail_every_byte(void)
{
    rf_take take;
    char path[512], cut[512];
    long header_end = 0, ends[16];
    size_t len = 0;
    rf_reader_stats st;
    int bad = 0;
    make_kinect_take(&take, 16);
    test_tmp_path(path, sizeof path, "torn_src.mocap");
    test_tmp_path(cut, sizeof cut, "torn_cut.mocap");
    REQUIRE(write_with_ends(path, &take, &header_end, ends) == 16);
    unsigned char *data = (unsigned char *)test_slurp(path, &len);
    REQUIRE(data != NULL);
    REQUIRE((long)len == ends[15]);
    for (long n = 0; n <= (long)len; n++) {
        long want = 0;
        int boundary = n == header_end;
        for (int i = 0; i < 16; i++) {
            want += ends[i] <= n;
            boundary |= ends[i] == n;
        }
        REQUIRE(spit(cut, data, (size_t)n) == 0);
        long got = read_count(cut, &st);
        if (n < header_end) {
            /* Inside the header: an error, never a crash. */
            if (got >= 0 && bad++ < 5)
                fprintf(stderr, "cut at %ld inside the header read fine\n", n);
            continue;
        }
        if (got != want || st.torn_tail != !boundary ||
            (uint64_t)(want ? ends[want - 1] : header_end) != st.bytes) {
            if (bad++ < 5)
                fprintf(stderr, "cut at %ld: %ld frames (want %ld), torn %d, bytes %llu: %s\n", n,
                        got, want, st.torn_tail, (unsigned long long)st.bytes,
                        got < 0 ? rf_error_last()->message : "");
        }
    }
    CHECK(bad == 0);
    printf("    torn tail: %zu cuts, header %ld bytes, %ld bytes a frame\n", len + 1, header_end,
           (long)(len - (size_t)header_end) / 16);
    free(data);
    rf_take_dispose(&take);
}

static void test_corruption(void)
{
    rf_take take;
    char path[512], bad_path[512];
    long header_end = 0, ends[8];
    size_t len = 0;
    rf_reader_stats st;
    int errors = 0, clean = 0, no_offset = 0;
    make_kinect_take(&take, 8);
    test_tmp_path(path, sizeof path, "corrupt_src.mocap");
    test_tmp_path(bad_path, sizeof bad_path, "corrupt.mocap");
    REQUIRE(write_with_ends(path, &take, &header_end, ends) == 8);
    unsigned char *data = (unsigned char *)test_slurp(path, &len);
    REQUIRE(data != NULL);
    static const unsigned char flips[] = {0xff, 0x01, 0x80, 0x7f};
    size_t variants = 0;
    for (size_t pos = 0; pos < len; pos++) {
        /* Every byte inverted; the other flips on every fifth byte. */
        for (size_t k = 0; k < (pos % 5 ? 1 : sizeof flips); k++, variants++) {
            data[pos] ^= flips[k];
            REQUIRE(spit(bad_path, data, len) == 0);
            data[pos] ^= flips[k];
            long got = read_count(bad_path, &st);
            if (got >= 0) {
                clean++;
            } else {
                errors++;
                /* Errors past the header name the byte offset of the record. */
                if ((long)pos >= header_end && rf_error_last()->offset < 0 &&
                    rf_error_last()->code == RF_EPARSE && no_offset++ < 3)
                    fprintf(stderr, "byte %zu: error without offset: %s\n", pos,
                            rf_error_last()->message);
            }
        }
    }
    CHECK(no_offset == 0);
    CHECK(errors > 0);
    printf("    corruption: %zu variants, %d errors, %d clean reads\n", variants, errors, clean);
    free(data);
    rf_take_dispose(&take);
}

/* Appends bytes to a copy of a valid take and expects an error at its end. */
static void check_appended_error(const unsigned char *extra, size_t n, const char *needle)
{
    rf_take take;
    char path[512];
    size_t len = 0;
    rf_reader_stats st;
    make_kinect_take(&take, 3);
    test_tmp_path(path, sizeof path, "append.mocap");
    REQUIRE(write_take(path, &take, 0) == 0);
    unsigned char *data = (unsigned char *)test_slurp(path, &len);
    REQUIRE(data != NULL);
    unsigned char *more = realloc(data, len + n);
    REQUIRE(more != NULL);
    memcpy(more + len, extra, n);
    REQUIRE(spit(path, more, len + n) == 0);
    long got = read_count(path, &st);
    CHECK(got == RF_EPARSE);
    CHECK(rf_error_last()->offset == (long long)len);
    CHECK(strstr(rf_error_last()->message, needle) != NULL);
    if (!strstr(rf_error_last()->message, needle))
        fprintf(stderr, "message: %s\n", rf_error_last()->message);
    CHECK(st.frames == 3);
    free(more);
    rf_take_dispose(&take);
}

static void test_bad_records(void)
{
    /* A field-1 record where a frame must be. */
    static const unsigned char wrong_tag[] = {0x0a, 0x00};
    /* A second header. */
    static const unsigned char header_again[] = {0x82, 0x01, 0x00};
    /* A frame of 16 MiB + 1. */
    static const unsigned char huge[] = {0x8a, 0x01, 0x81, 0x80, 0x80, 0x08};
    /* A frame whose body has 1 joint state for 25 joints: Frame{flags:1
     * bodies{key:1 joint_state:[2]}}. */
    static const unsigned char short_body[] = {0x8a, 0x01, 0x09, 0x10, 0x01, 0x1a,
                                               0x05, 0x38, 0x01, 0x42, 0x01, 0x02};
    /* Seven bodies. */
    static const unsigned char seven[] = {0x8a, 0x01, 0x10, 0x10, 0x01, 0x1a, 0x00,
                                          0x1a, 0x00, 0x1a, 0x00, 0x1a, 0x00, 0x1a,
                                          0x00, 0x1a, 0x00, 0x1a, 0x00};
    /* Bytes that are not a protobuf message. */
    static const unsigned char junk[] = {0x8a, 0x01, 0x03, 0xff, 0xff, 0xff};
    check_appended_error(wrong_tag, sizeof wrong_tag, "expected a frame record");
    check_appended_error(header_again, sizeof header_again, "expected a frame record");
    check_appended_error(huge, sizeof huge, "limit");
    check_appended_error(short_body, sizeof short_body, "1 joint states for 25 joints");
    /* A delta-coded body (no key) with an id never seen: Frame{flags:1
     * bodies{id:99 joint_state:[2 x25] position:[0 x75]}}. */
    bytes body = {{0}, 0}, frame = {{0}, 0}, rec = {{0}, 0};
    put_key_varint(&body, 1, 99);
    put_varint(&body, (8 << 3) | 2);
    put_varint(&body, 25);
    for (int j = 0; j < 25; j++)
        put_varint(&body, 2);
    put_varint(&body, (9 << 3) | 2);
    put_varint(&body, 75);
    for (int j = 0; j < 75; j++)
        put_varint(&body, 0);
    put_key_varint(&frame, 2, 1);
    put_varint(&frame, (3 << 3) | 2);
    put_varint(&frame, body.n);
    memcpy(frame.b + frame.n, body.b, body.n);
    frame.n += body.n;
    rec.b[rec.n++] = 0x8a;
    rec.b[rec.n++] = 0x01;
    put_varint(&rec, frame.n);
    memcpy(rec.b + rec.n, frame.b, frame.n);
    rec.n += frame.n;
    check_appended_error(rec.b, rec.n, "no previous body");
    check_appended_error(seven, sizeof seven, "7 bodies");
    check_appended_error(junk, sizeof junk, "malformed frame");
}

/* A one-joint header with a field changed by `variant`; returns the error
 * of opening it (0 when it opens) and leaves the message in rf_error_last. */
static int open_header_variant(int variant)
{
    bytes h = {{0}, 0}, file = {{0}, 0};
    char path[512];
    rf_reader *r = NULL;
    put_string(&h, 1, variant == 1 ? "reflecta.moxap" : "reflecta.mocap");
    put_key_varint(&h, 2, variant == 2 ? 3 : 2);
    put_key_varint(&h, 8, 1);
    put_string(&h, 9, "root");
    if (variant == 3)
        put_string(&h, 9, "extra");
    put_varint(&h, (10 << 3) | 2); /* packed parents: [-1] or [4] */
    put_varint(&h, 1);
    put_varint(&h, variant == 4 ? 8 : 1);
    put_key_varint(&h, 14, 1000000);
    put_key_varint(&h, 15, variant == 5 ? 0 : 1000000);
    put_key_varint(&h, 16, 1000000);
    if (variant == 6)
        put_key_varint(&h, 12, 2); /* ARKit face set without channels */
    file.b[file.n++] = 0x82;
    file.b[file.n++] = 0x01;
    put_varint(&file, h.n);
    memcpy(file.b + file.n, h.b, h.n);
    file.n += h.n;
    test_tmp_path(path, sizeof path, "header.mocap");
    if (spit(path, file.b, file.n) != 0)
        return RF_EIO;
    int err = rf_reader_open(&r, path, RF_FMT_UNKNOWN);
    rf_reader_free(r);
    return err;
}

static void test_bad_headers(void)
{
    static const char *const needles[] = {NULL,       "magic", "version", "joint names",
                                          "parent 4", "scale", "face set"};
    for (int v = 0; v < 7; v++) {
        int err = open_header_variant(v);
        if (v == 0) {
            CHECK(err == 0);
            continue;
        }
        CHECK(err == RF_EPARSE);
        CHECK(strstr(rf_error_last()->message, needles[v]) != NULL);
        CHECK(rf_error_last()->offset == 0);
        if (!strstr(rf_error_last()->message, needles[v]))
            fprintf(stderr, "variant %d: %s\n", v, rf_error_last()->message);
    }
}

/* ---- a recording killed with SIGKILL ---- */

#define KILL_STEP_US 33333

/* The frame a recorder makes at step i, a function of i alone. */
static void gen_kill_frame(rf_frame *f, int64_t i)
{
    rf_frame_clear(f);
    f->t_us = i * KILL_STEP_US;
    f->flags = RF_FRAME_BODY | RF_FRAME_FACE;
    rf_body *b = rf_frame_add_body(f, 1);
    b->hand_state[RF_LEFT] = (uint8_t)(i % 5);
    for (int j = 0; j < RF_KINECT_JOINTS; j++) {
        double ph = 0.01 * (double)i + 0.3 * j;
        rf_joint *jt = &b->joints[j];
        jt->state = RF_TRACK_TRACKED;
        jt->pos =
            rf_vec3_make((float)sin(ph), (float)(1.0 + 0.5 * cos(ph)), 2.0f + 0.01f * (float)j);
        if (!rf_kinect_joint_is_leaf(j)) {
            jt->rot = rf_quat_from_axis_angle(rf_vec3_make(0, 1, 0), (float)ph);
            jt->flags = RF_JOINT_HAS_ROT;
        }
    }
    f->face.t_us = f->t_us;
    for (int k = 0; k < RF_KINECT_FACE_UNITS; k++)
        f->face.weights[k] = (float)(0.5 * sin(0.05 * (double)i + k));
}

static void test_sigkill(void)
{
    rf_take_meta meta;
    char path[512];
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_KINECT17);
    meta.nominal_fps = 30.0f;
    test_tmp_path(path, sizeof path, "killed.mocap");
    remove(path);
    fflush(stdout);
    fflush(stderr);
    pid_t pid = fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        rf_write_options opt;
        rf_writer *w = NULL;
        rf_frame f;
        rf_write_options_init(&opt);
        opt.flags = RF_WRITE_IN_PLACE;
        if (rf_frame_init(&f, RF_KINECT_JOINTS) < 0 ||
            rf_writer_open(&w, path, RF_FMT_MOCAP, &meta, &opt) < 0)
            _exit(2);
        for (int64_t i = 0;; i++) {
            gen_kill_frame(&f, i);
            if (rf_writer_write(w, &f) < 0)
                _exit(3);
            if (i % 8 == 0) {
                struct timespec nap = {0, 1000 * 1000};
                nanosleep(&nap, NULL);
            }
        }
    }
    struct timespec ts = {0, 300 * 1000 * 1000};
    nanosleep(&ts, NULL);
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    CHECK(WIFSIGNALED(status));
    CHECK(WTERMSIG(status) == SIGKILL);

    rf_reader *r = NULL;
    rf_frame got, want;
    rf_reader_stats st;
    long n = 0, bad = 0;
    int rc;
    REQUIRE(rf_reader_open(&r, path, RF_FMT_UNKNOWN) == 0);
    REQUIRE(rf_frame_init(&got, RF_KINECT_JOINTS) == 0);
    REQUIRE(rf_frame_init(&want, RF_KINECT_JOINTS) == 0);
    while ((rc = rf_reader_next(r, &got)) > 0) {
        gen_kill_frame(&want, n);
        if (!frame_same(&want, &got, RF_KINECT_JOINTS, RF_KINECT_FACE_UNITS))
            bad++;
        n++;
    }
    rf_reader_stats_get(r, &st);
    CHECK(rc == 0);
    CHECK(n >= 1);
    CHECK(bad == 0);
    printf("    SIGKILL: %ld frames recovered (%.1f s of capture), torn tail %d\n", n,
           (double)n * KILL_STEP_US / 1e6, st.torn_tail);
    rf_frame_dispose(&got);
    rf_frame_dispose(&want);
    rf_reader_free(r);
}

/* ---- size of a minute of capture ---- */

static void test_size_one_minute(void)
{
    rf_take_meta meta;
    rf_writer *w = NULL;
    rf_frame f;
    char path[512];
    rf_vec3 base[RF_KINECT_JOINTS], axis[RF_KINECT_JOINTS];
    const int frames = 60 * 30;
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_KINECT17);
    meta.nominal_fps = 30.0f;
    test_tmp_path(path, sizeof path, "minute.mocap");
    REQUIRE(rf_frame_init(&f, RF_KINECT_JOINTS) == 0);
    REQUIRE(rf_writer_open(&w, path, RF_FMT_MOCAP, &meta, NULL) == 0);
    rng_seed(2015);
    for (int j = 0; j < RF_KINECT_JOINTS; j++) {
        base[j] = rf_vec3_make(rng_range(-0.5f, 0.5f), rng_range(-0.8f, 0.8f), 2.5f);
        axis[j] = rf_vec3_normalize(rf_vec3_make(rng_range(-1, 1), 1, rng_range(-1, 1)));
    }
    int oriented = 0;
    for (int i = 0; i < frames; i++) {
        double t = i / 30.0;
        rf_frame_clear(&f);
        f.t_us = (int64_t)i * 33333;
        f.flags = RF_FRAME_BODY | RF_FRAME_FACE;
        rf_body *b = rf_frame_add_body(&f, 72057594037929000ull);
        oriented = 0;
        for (int j = 0; j < RF_KINECT_JOINTS; j++) {
            rf_joint *jt = &b->joints[j];
            /* 0.1 m at 0.9 rad/s: up to 3 mm a frame, plus +-1 mm noise. */
            double ph = 0.9 * t + 0.4 * j;
            jt->pos =
                rf_vec3_make(base[j].x + (float)(0.1 * sin(ph)) + rng_range(-1e-3f, 1e-3f),
                             base[j].y + (float)(0.05 * cos(ph)) + rng_range(-1e-3f, 1e-3f),
                             base[j].z + (float)(0.1 * sin(0.7 * ph)) + rng_range(-1e-3f, 1e-3f));
            jt->state = RF_TRACK_TRACKED;
            /* Orientations on 19 joints (the 6 leaves but Head have none). */
            if (!rf_kinect_joint_is_leaf(j) || j == RF_KJ_HEAD) {
                /* Up to ~0.5 degree a frame. */
                float angle = (float)(0.5 * sin(0.5 * t + j));
                jt->rot = rf_quat_from_axis_angle(axis[j], angle);
                jt->flags = RF_JOINT_HAS_ROT;
                oriented++;
            }
        }
        b->hand_state[RF_LEFT] = RF_HAND_OPEN;
        b->hand_state[RF_RIGHT] = i % 90 < 45 ? RF_HAND_CLOSED : RF_HAND_OPEN;
        b->hand_conf[RF_LEFT] = b->hand_conf[RF_RIGHT] = RF_CONF_HIGH;
        f.face.t_us = f.t_us;
        f.face.has_head = 1;
        f.face.head_pos = rf_vec3_make(0.02f * (float)sin(t), 0.6f, 2.4f);
        f.face.head_rot = rf_quat_from_axis_angle(rf_vec3_make(0, 1, 0), 0.3f * (float)sin(t));
        for (int k = 0; k < RF_KINECT_FACE_UNITS; k++)
            f.face.weights[k] = (float)(0.3 + 0.3 * sin(2.0 * t + k)) + rng_range(-0.005f, 0.005f);
        REQUIRE(rf_writer_write(w, &f) == 0);
    }
    REQUIRE(rf_writer_close(w) == 0);
    CHECK(oriented == 19);
    long size = 0;
    REQUIRE(file_size(path, &size) == 0);
    printf("    one minute at 30 fps (1 body, 19 orientations, 17 face units): %ld bytes, "
           "%.1f bytes/frame\n",
           size, (double)size / frames);
    CHECK(size <= 1000000);
    rf_reader_stats st;
    CHECK(read_count(path, &st) == frames);
    rf_frame_dispose(&f);
}

/* ---- the file is a protobuf Take ---- */

static int have_protoc(void)
{
    return system("command -v protoc >/dev/null 2>&1") == 0;
}

static void test_protoc_decode(void)
{
    char path[512], out[512], cmd[2048];
    const char *proto = getenv("RF_PROTO_DIR");
    rf_take take;
    if (!have_protoc() || !proto) {
        printf("    note: protoc or RF_PROTO_DIR missing, protoc decode not checked\n");
        return;
    }
    make_kinect_take(&take, 5);
    test_tmp_path(path, sizeof path, "protoc.mocap");
    test_tmp_path(out, sizeof out, "protoc.txt");
    REQUIRE(write_take(path, &take, 0) == 0);
    snprintf(cmd, sizeof cmd,
             "protoc --decode=reflecta.mocap.Take -I '%s' '%s/mocap.proto' < '%s' > '%s'", proto,
             proto, path, out);
    CHECK(system(cmd) == 0);
    size_t len = 0;
    char *text = test_slurp(out, &len);
    REQUIRE(text != NULL);
    text[len] = '\0';
    CHECK(strstr(text, "magic: \"reflecta.mocap\"") != NULL);
    CHECK(strstr(text, "frames {") != NULL);
    free(text);
    rf_take_dispose(&take);
}

/* ---- face channels added mid-take (FaceChannels records) ---- */

/* Writes a mixed take of 12 face frames: 2 channels at the start, "Tail"
 * and "Ears" added before frame 4, "Wings" before frame 8. Channel c of
 * frame i holds 0.01 * i + 0.1 * c once it exists. */
static void write_growing(const char *path)
{
    rf_take_meta meta;
    rf_writer *w = NULL;
    rf_frame f;
    rf_take_meta_init_kinect(&meta);
    meta.face_set = RF_FACE_MIXED;
    meta.face_channel_count = 2;
    strcpy(meta.face_channel_names[0], "jawOpen");
    strcpy(meta.face_channel_names[1], "aa");
    REQUIRE(rf_writer_open(&w, path, RF_FMT_UNKNOWN, &meta, NULL) == 0);
    rf_frame_init(&f, RF_KINECT_JOINTS);
    for (int i = 0; i < 12; i++) {
        if (i == 4 || i == 8) {
            strcpy(meta.face_channel_names[meta.face_channel_count++], i == 4 ? "Tail" : "Wings");
            if (i == 4)
                strcpy(meta.face_channel_names[meta.face_channel_count++], "Ears");
            CHECK_OK(rf_writer_add_face_channels(w, &meta));
        }
        rf_frame_clear(&f);
        f.t_us = (int64_t)i * 33333;
        f.flags = RF_FRAME_FACE | (i % 3 == 0 ? RF_FRAME_BODY : 0);
        if (f.flags & RF_FRAME_BODY)
            fill_body(rf_frame_add_body(&f, 7), RF_KINECT_JOINTS, i, 1);
        fill_face(&f.face, f.t_us, meta.face_channel_count, i);
        for (size_t c = 0; c < meta.face_channel_count; c++)
            f.face.weights[c] = 0.01f * (float)i + 0.1f * (float)c;
        CHECK_OK(rf_writer_write(w, &f));
    }
    /* Not an extension: a renamed channel; nothing to add: fine. */
    rf_take_meta bad = meta;
    strcpy(bad.face_channel_names[0], "mouthClose");
    CHECK(rf_writer_add_face_channels(w, &bad) == RF_EINVAL);
    CHECK(rf_writer_add_face_channels(w, &meta) == 0);
    CHECK_OK(rf_writer_close(w));
    rf_frame_dispose(&f);
}

/* Reads path: every channel in the meta from the start, earlier faces 0
 * for channels not there yet, the values as written. */
static void check_growing(const char *path, int frames_expected)
{
    static const char *names[] = {"jawOpen", "aa", "Tail", "Ears", "Wings"};
    rf_reader *r = NULL;
    rf_frame f;
    REQUIRE(rf_reader_open(&r, path, RF_FMT_UNKNOWN) == 0);
    const rf_take_meta *m = rf_reader_meta(r);
    CHECK_EQ_INT(m->face_set, RF_FACE_MIXED);
    CHECK_EQ_INT(m->face_channel_count, 5);
    for (size_t c = 0; c < 5 && c < m->face_channel_count; c++)
        CHECK_EQ_STR(m->face_channel_names[c], names[c]);
    rf_frame_init(&f, RF_KINECT_JOINTS);
    int n = 0, rc;
    while ((rc = rf_reader_next(r, &f)) == 1) {
        size_t have = n < 4 ? 2 : n < 8 ? 4 : 5;
        CHECK(f.flags & RF_FRAME_FACE);
        for (size_t c = 0; c < 5; c++)
            CHECK_NEAR(f.face.weights[c], c < have ? 0.01 * n + 0.1 * (double)c : 0.0, TOL_W);
        CHECK_EQ_INT(f.t_us, (int64_t)n * 33333);
        n++;
    }
    CHECK_EQ_INT(rc, 0);
    CHECK_EQ_INT(n, frames_expected);
    rf_frame_dispose(&f);
    rf_reader_free(r);
}

static void test_added_channels(void)
{
    char path[512], cut[512], fifo[512], cmd[2048];
    test_tmp_path(path, sizeof path, "added.mocap");
    write_growing(path);
    check_growing(path, 12);

    /* A pipe cannot be looked ahead in: the meta grows as records come.
     * The frames hold the same values. */
    test_tmp_path(fifo, sizeof fifo, "added.fifo");
    unlink(fifo);
    if (mkfifo(fifo, 0600) == 0) {
        pid_t pid = fork();
        if (pid == 0) {
            execlp("sh", "sh", "-c", "cat \"$0\" > \"$1\"", path, fifo, (char *)NULL);
            _exit(127);
        }
        rf_reader *r = NULL;
        rf_frame f;
        rf_frame_init(&f, RF_KINECT_JOINTS);
        if (rf_reader_open(&r, fifo, RF_FMT_MOCAP) == 0) {
            size_t at_open = rf_reader_meta(r)->face_channel_count;
            int n = 0;
            while (rf_reader_next(r, &f) == 1) {
                if (n == 11)
                    CHECK_NEAR(f.face.weights[4], 0.11 + 0.4, TOL_W);
                n++;
            }
            CHECK_EQ_INT(n, 12);
            CHECK(at_open == 2 || at_open == 5);
            CHECK_EQ_INT(rf_reader_meta(r)->face_channel_count, 5);
            rf_reader_free(r);
        } else {
            printf("    note: a FIFO is not read (%s)\n", rf_error_last()->message);
        }
        rf_frame_dispose(&f);
        waitpid(pid, NULL, 0);
        unlink(fifo);
    }

    /* Cut inside the second FaceChannels record: the 8 frames before it
     * read, the tail is torn, the meta has what the file has. */
    size_t len = 0;
    unsigned char *data = (unsigned char *)test_slurp(path, &len);
    REQUIRE(data != NULL);
    size_t at = 0;
    for (size_t i = len - 1; i > 0; i--)
        if (data[i] == 0x92 && data[i + 1] == 0x01 && i + 3 < len && data[i + 3] == 0x08) {
            at = i; /* tag, length, then field 1 (frame) */
            break;
        }
    REQUIRE(at > 0);
    test_tmp_path(cut, sizeof cut, "added_cut.mocap");
    FILE *fp = fopen(cut, "wb");
    REQUIRE(fp != NULL);
    fwrite(data, 1, at + 5, fp);
    fclose(fp);
    {
        rf_reader *r = NULL;
        rf_frame f;
        REQUIRE(rf_reader_open(&r, cut, RF_FMT_UNKNOWN) == 0);
        CHECK_EQ_INT(rf_reader_meta(r)->face_channel_count, 4);
        rf_frame_init(&f, RF_KINECT_JOINTS);
        int n = 0, rc;
        while ((rc = rf_reader_next(r, &f)) == 1)
            n++;
        CHECK_EQ_INT(rc, 0);
        CHECK_EQ_INT(n, 8);
        rf_reader_stats st;
        rf_reader_stats_get(r, &st);
        CHECK(st.torn_tail);
        rf_frame_dispose(&f);
        rf_reader_free(r);
    }

    /* "Ears" made a second "Tail": an error at that record, after the
     * 4 frames before it. */
    for (size_t i = 0; i + 4 <= len; i++)
        if (memcmp(data + i, "Ears", 4) == 0) {
            memcpy(data + i, "Tail", 4);
            break;
        }
    fp = fopen(cut, "wb");
    REQUIRE(fp != NULL);
    fwrite(data, 1, len, fp);
    fclose(fp);
    {
        rf_reader *r = NULL;
        rf_frame f;
        REQUIRE(rf_reader_open(&r, cut, RF_FMT_UNKNOWN) == 0);
        rf_frame_init(&f, RF_KINECT_JOINTS);
        int n = 0, rc;
        while ((rc = rf_reader_next(r, &f)) == 1)
            n++;
        CHECK_EQ_INT(n, 4);
        CHECK_EQ_INT(rc, RF_EPARSE);
        CHECK(strstr(rf_error_last()->message, "repeats channel 2") != NULL);
        rf_frame_dispose(&f);
        rf_reader_free(r);
    }
    free(data);

    /* A fixed set does not grow; a format that cannot add says so. */
    rf_take_meta meta;
    rf_writer *w = NULL;
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_ARKIT52);
    test_tmp_path(cut, sizeof cut, "fixed.mocap");
    REQUIRE(rf_writer_open(&w, cut, RF_FMT_UNKNOWN, &meta, NULL) == 0);
    strcpy(meta.face_channel_names[meta.face_channel_count++], "Tail");
    CHECK(rf_writer_add_face_channels(w, &meta) == RF_EINVAL);
    rf_writer_abort(w);
    meta.face_set = RF_FACE_MIXED;
    meta.face_channel_count--;
    test_tmp_path(cut, sizeof cut, "added.json");
    REQUIRE(rf_writer_open(&w, cut, RF_FMT_UNKNOWN, &meta, NULL) == 0);
    meta.face_channel_count++;
    CHECK(rf_writer_add_face_channels(w, &meta) == RF_EUNSUP);
    rf_writer_abort(w);

    /* protoc reads the new record with the proto. */
    const char *proto = getenv("RF_PROTO_DIR");
    if (have_protoc() && proto) {
        test_tmp_path(cut, sizeof cut, "added.txt");
        snprintf(cmd, sizeof cmd,
                 "protoc --decode=reflecta.mocap.Take -I '%s' '%s/mocap.proto' < '%s' > '%s'",
                 proto, proto, path, cut);
        CHECK(system(cmd) == 0);
        char *text = test_slurp(cut, &len);
        REQUIRE(text != NULL);
        text[len] = '\0';
        CHECK(strstr(text, "face_channels_added {\n  frame: 4\n  names: \"Tail\"\n  names: "
                           "\"Ears\"\n}") != NULL);
        CHECK(strstr(text, "face_channels_added {\n  frame: 8\n  names: \"Wings\"\n}") != NULL);
        free(text);
    }
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_roundtrip_kinect);
    RUN(test_roundtrip_custom);
    RUN(test_roundtrip_arkit);
    RUN(test_writer_range);
    RUN(test_torn_tail_every_byte);
    RUN(test_corruption);
    RUN(test_bad_records);
    RUN(test_bad_headers);
    RUN(test_sigkill);
    RUN(test_size_one_minute);
    RUN(test_protoc_decode);
    RUN(test_added_channels);
    return TEST_EXIT();
}
