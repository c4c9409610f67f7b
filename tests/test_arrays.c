/*
 * test_arrays.c - the binding API (arrays.h) from C, where LeakSanitizer
 * sees it: a take read into buffers and built back from them unchanged,
 * body slots for repeated ids, the solve and the writer with their
 * options, and every refusal naming what and where (the Python tests in
 * tests/python cover the same calls from Python).
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "reflecta/arrays.h"
#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/take.h"
#include "test.h"

/* Buffers for every field of a view, sized by info. */
typedef struct {
    rf_arrays_view v;
    void *blocks[19];
    size_t sizes[19];
} buffers;

static void buffers_alloc(buffers *b, const rf_arrays_info *in)
{
    const size_t F = in->frames, B = in->bodies, J = in->joints, C = in->face_channels;
    const size_t sizes[19] = {F * 8,     F * 4,     B * 8, F * B,          F * B,
                              F * B * 2, F * B * 2, F * B, F * B * J * 12, F * B * J * 16,
                              F * B * J, F * B * J, F * 8, F * C * 4,      F * 4,
                              F * 12,    F * 16,    J * 2, J * 12};
    void **slots[19] = {
        (void **)&b->v.t_us,         (void **)&b->v.flags,       (void **)&b->v.ids,
        (void **)&b->v.present,      (void **)&b->v.body_state,  (void **)&b->v.hand_state,
        (void **)&b->v.hand_conf,    (void **)&b->v.contact,     (void **)&b->v.pos,
        (void **)&b->v.rot,          (void **)&b->v.joint_state, (void **)&b->v.joint_flags,
        (void **)&b->v.face_t_us,    (void **)&b->v.face,        (void **)&b->v.face_quality,
        (void **)&b->v.head_pos,     (void **)&b->v.head_rot,    (void **)&b->v.joint_parents,
        (void **)&b->v.joint_offsets};
    memset(b, 0, sizeof *b);
    for (int i = 0; i < 19; i++) {
        b->sizes[i] = sizes[i];
        b->blocks[i] = calloc(1, sizes[i] ? sizes[i] : 1);
        *slots[i] = b->blocks[i];
    }
}

static void buffers_free(buffers *b)
{
    for (int i = 0; i < 19; i++)
        free(b->blocks[i]);
}

static int buffers_equal(const buffers *a, const buffers *b)
{
    for (int i = 0; i < 19; i++)
        if (memcmp(a->blocks[i], b->blocks[i], a->sizes[i]) != 0) {
            fprintf(stderr, "block %d differs\n", i);
            return 0;
        }
    return 1;
}

static void test_round_trip(void)
{
    const char *names[] = {"two_bodies.skeleton", "livelinkface_small.csv", "small.bvh",
                           "Ges01_wavehand.csv"};
    for (size_t n = 0; n < sizeof names / sizeof names[0]; n++) {
        char path[1024];
        rf_arrays *a = NULL, *c = NULL;
        rf_arrays_info info, info2;
        buffers b1, b2;
        CHECK_OK(rf_arrays_read(&a, test_data_path(path, sizeof path, names[n]), 0));
        REQUIRE(a);
        rf_arrays_info_get(a, &info);
        buffers_alloc(&b1, &info);
        rf_arrays_fill(a, &b1.v);
        const char *jn[RF_MAX_JOINTS], *fn[RF_MAX_FACE_CHANNELS];
        for (size_t j = 0; j < info.joints; j++)
            jn[j] = rf_arrays_name(a, RF_ARRAYS_JOINT, j);
        for (size_t i = 0; i < info.face_channels; i++)
            fn[i] = rf_arrays_name(a, RF_ARRAYS_FACE, i);
        CHECK(rf_arrays_name(a, RF_ARRAYS_JOINT, info.joints) == NULL);
        CHECK_OK(rf_arrays_create(&c, &info, rf_arrays_name(a, RF_ARRAYS_SOURCE, 0),
                                  info.joint_set ? jn : NULL, info.face_channels ? fn : NULL,
                                  &b1.v));
        REQUIRE(c);
        rf_arrays_info_get(c, &info2);
        CHECK_EQ_INT(info2.frames, info.frames);
        CHECK_EQ_INT(info2.bodies, info.bodies);
        CHECK_EQ_INT(info2.face_channels, info.face_channels);
        buffers_alloc(&b2, &info2);
        rf_arrays_fill(c, &b2.v);
        CHECK(buffers_equal(&b1, &b2));
        if (n == 0) {
            CHECK_EQ_INT(info.bodies, 2);
            CHECK(b1.v.ids[0] == 72057594037931101ull);
            CHECK(b1.v.ids[1] == 72057594037931143ull);
        }
        buffers_free(&b1);
        buffers_free(&b2);
        rf_arrays_free(a);
        rf_arrays_free(c);
    }
}

/* Two bodies with id 0 in every frame stay two slots; a third joins later. */
static void test_repeated_ids(void)
{
    enum { F = 3, B = 3, J = 25 };
    static float pos[F][B][J][3];
    uint8_t present[F][B] = {{1, 1, 0}, {1, 1, 0}, {1, 1, 1}};
    uint64_t ids[B] = {0, 0, 7};
    int64_t t[F] = {0, 33333, 100000};
    rf_arrays_info info;
    rf_arrays_view v;
    rf_arrays *a = NULL;
    memset(&info, 0, sizeof info);
    memset(&v, 0, sizeof v);
    for (int f = 0; f < F; f++)
        for (int b = 0; b < B; b++)
            for (int j = 0; j < J; j++)
                pos[f][b][j][0] = (float)(b + 1), pos[f][b][j][1] = (float)j;
    info.frames = F, info.bodies = B, info.joints = J;
    v.t_us = t, v.pos = &pos[0][0][0][0], v.present = &present[0][0], v.ids = ids;
    CHECK_OK(rf_arrays_create(&a, &info, "test", NULL, NULL, &v));
    REQUIRE(a);
    rf_arrays_info_get(a, &info);
    CHECK_EQ_INT(info.bodies, 3);
    static float back[F][B][J][3];
    uint64_t ids2[B];
    rf_arrays_view w;
    memset(&w, 0, sizeof w);
    w.pos = &back[0][0][0][0], w.ids = ids2;
    rf_arrays_fill(a, &w);
    CHECK(ids2[0] == 0);
    CHECK(ids2[1] == 0);
    CHECK(ids2[2] == 7);
    CHECK_EQ_DBL(back[0][1][3][0], 2.0);
    CHECK(isnan(back[0][2][0][0]));
    CHECK(back[2][2][0][0] == 3.0f);
    rf_arrays_free(a);

    /* A NaN position in a present body, times going back, a zero rotation. */
    pos[1][0][3][2] = NAN;
    CHECK(rf_arrays_create(&a, &info, NULL, NULL, NULL, &v) == RF_EINVAL);
    CHECK(strstr(rf_error_last()->message, "frame 1, body 0, joint 3") != NULL);
    pos[1][0][3][2] = 0;
    t[2] = 0;
    CHECK(rf_arrays_create(&a, &info, NULL, NULL, NULL, &v) == RF_EINVAL);
    CHECK(strstr(rf_error_last()->message, "frame 2") != NULL);
    t[2] = 100000;
    info.joints = 24;
    CHECK(rf_arrays_create(&a, &info, NULL, NULL, NULL, &v) == RF_EINVAL);
}

static void test_solve_and_write(void)
{
    char path[1024], out[1100];
    rf_arrays *a = NULL;
    rf_arrays_motion *m = NULL;
    CHECK_OK(rf_arrays_read(&a, test_data_path(path, sizeof path, "Ges01_wavehand.csv"), 0));
    REQUIRE(a);
    const char *grid[] = {"rig=mecanim", "fps=0", "filter=offline"};
    CHECK_OK(rf_arrays_solve(&m, a, 0, grid, 3));
    REQUIRE(m);
    rf_arrays_motion_info mi;
    rf_arrays_motion_info_get(m, &mi);
    CHECK(mi.samples > 150);
    CHECK(mi.bones > 50);
    CHECK(mi.fps == 30.0);
    CHECK(mi.standard == 1);
    CHECK_EQ_STR(rf_arrays_motion_name(m, (size_t)-1), "mecanim");
    CHECK_EQ_STR(rf_arrays_motion_name(m, 0), "Hips");
    float *local = malloc(mi.samples * mi.bones * 16);
    int16_t parents[RF_MAX_JOINTS];
    rf_arrays_motion_view mv;
    memset(&mv, 0, sizeof mv);
    mv.local = local, mv.parents = parents;
    rf_arrays_motion_fill(m, &mv);
    CHECK(parents[0] == -1);
    CHECK(fabsf(local[3]) > 0.5f);
    free(local);
    rf_arrays_motion_free(m);
    m = NULL;

    const char *bad[] = {"rig=robot"};
    CHECK(rf_arrays_solve(&m, a, 0, bad, 1) == RF_EINVAL);
    CHECK(!m);
    CHECK(strstr(rf_error_last()->message, "robot") != NULL);
    CHECK(rf_arrays_solve(&m, a, 5, NULL, 0) == RF_ENOTFOUND);
    CHECK(!m);
    const char *nokey[] = {"colour=red"};
    CHECK(rf_arrays_solve(&m, a, 0, nokey, 1) == RF_EINVAL);
    const char *badfilter[] = {"filter=nosuchstage"};
    CHECK(rf_arrays_solve(&m, a, 0, badfilter, 1) < 0);
    CHECK(!m);

    snprintf(out, sizeof out, "%s", test_tmp_path(path, sizeof path, "arrays.bvh"));
    const char *wopt[] = {"rig=mixamo", "units=m", "foot_lock=0"};
    CHECK_OK(rf_arrays_write(a, out, wopt, 3));
    CHECK(access(out, R_OK) == 0);
    const char *wbad[] = {"units=inch"};
    snprintf(out, sizeof out, "%s", test_tmp_path(path, sizeof path, "arrays_bad.bvh"));
    CHECK(rf_arrays_write(a, out, wbad, 1) == RF_EINVAL);
    CHECK(access(out, F_OK) != 0);
    CHECK(rf_arrays_write(a, "x.unknown", NULL, 0) == RF_EFORMAT);
    CHECK_OK(rf_arrays_filter(a, "offline"));
    CHECK(rf_arrays_filter(a, "nosuchstage") < 0);
    rf_arrays_free(a);
}

static void test_read_errors(void)
{
    char path[1024];
    rf_arrays *a = NULL;
    FILE *fp = fopen(test_tmp_path(path, sizeof path, "bad.skeleton"), "w");
    REQUIRE(fp);
    fputs("1\n1\n72057594037931101 0 1 2 1 3 0 -0.04 0.1 2\n25\n0.1 0.2 oops\n", fp);
    fclose(fp);
    CHECK(rf_arrays_read(&a, path, 0) < 0);
    CHECK(!a);
    CHECK(rf_error_last()->line == 5);
    CHECK(rf_arrays_read(&a, "/nonexistent/x.skeleton", 0) < 0);
    CHECK(!a);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_round_trip);
    RUN(test_repeated_ids);
    RUN(test_solve_and_write);
    RUN(test_read_errors);
    return TEST_EXIT();
}
