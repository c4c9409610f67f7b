/*
 * test_pose_arrays.c - the live solve over arrays (pose_arrays.h) against
 * rf_solve_live fed the same frames: every pose identical, the rig's names
 * and offsets the solver's; bad arguments are refused with a message.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/pose_arrays.h"
#include "reflecta/skeleton.h"
#include "reflecta/solve.h"
#include "reflecta/solve_live.h"
#include "reflecta/take.h"
#include "test.h"

static void test_same_as_solve_live(void)
{
    char path[1024];
    test_data_path(path, sizeof path, "Ges01_wavehand.csv");
    rf_reader *rd = NULL;
    CHECK_OK(rf_reader_open(&rd, path, RF_FMT_UNKNOWN));
    REQUIRE(rd != NULL);
    const rf_take_meta *meta = rf_reader_meta(rd);
    rf_frame fr;
    CHECK_OK(rf_frame_init(&fr, meta->joint_count));
    rf_solve_live *ls = NULL;
    CHECK_OK(rf_solve_live_create(&ls, meta, "mecanim", NULL));
    rf_pose_arrays *pa = NULL;
    CHECK_OK(rf_pose_arrays_create(&pa, "mecanim", 0, 0));
    REQUIRE(ls != NULL);
    REQUIRE(pa != NULL);
    size_t k = rf_pose_arrays_bones(pa);
    CHECK(k > 50);
    CHECK(k <= RF_MAX_JOINTS);
    CHECK_EQ_STR(rf_pose_arrays_name(pa, 0), "Hips");
    CHECK(rf_pose_arrays_name(pa, k) == NULL);
    static float pos[RF_MAX_BODIES][RF_KINECT_JOINTS][3];
    static uint8_t state[RF_MAX_BODIES][RF_KINECT_JOINTS];
    uint64_t ids[RF_MAX_BODIES];
    float root[3], local[RF_MAX_JOINTS][4];
    double worst = 0.0;
    int frames = 0, posed = 0;
    while (rf_reader_next(rd, &fr) > 0) {
        for (size_t b = 0; b < fr.body_count; b++) {
            ids[b] = fr.bodies[b].id;
            for (int j = 0; j < RF_KINECT_JOINTS; j++) {
                const rf_joint *jt = &fr.bodies[b].joints[j];
                pos[b][j][0] = jt->pos.x;
                pos[b][j][1] = jt->pos.y;
                pos[b][j][2] = jt->pos.z;
                state[b][j] = jt->state;
            }
        }
        rf_pose want;
        int a = rf_solve_live_update(ls, &fr, 0, &want);
        int b = rf_pose_arrays_update(pa, fr.t_us, fr.body_count, ids, NULL, NULL, &pos[0][0][0],
                                      NULL, &state[0][0], 0, root, &local[0][0]);
        CHECK_EQ_INT(a, b);
        frames++;
        if (a != 1 || b != 1)
            continue;
        posed++;
        worst = fmax(worst, fabs(root[0] - want.root.x) + fabs(root[1] - want.root.y) +
                                fabs(root[2] - want.root.z));
        for (size_t i = 0; i < k; i++)
            worst =
                fmax(worst,
                     fabs(local[i][0] - want.local[i].x) + fabs(local[i][1] - want.local[i].y) +
                         fabs(local[i][2] - want.local[i].z) + fabs(local[i][3] - want.local[i].w));
    }
    CHECK(frames > 100);
    CHECK(posed == frames);
    CHECK(worst < 1e-6);
    printf("     %d frames, %d poses, largest difference %.3g\n", frames, posed, worst);
    /* The settled rig is the solver's. */
    const rf_rig *rig = rf_solve_live_rig(ls);
    int16_t parents[RF_MAX_JOINTS];
    float offsets[RF_MAX_JOINTS][3];
    uint8_t end[RF_MAX_JOINTS];
    rf_pose_arrays_rig(pa, parents, &offsets[0][0], end);
    CHECK_EQ_INT((long long)rig->count, (long long)k);
    for (size_t i = 0; i < k && i < rig->count; i++) {
        CHECK_EQ_INT(parents[i], rig->bones[i].parent);
        CHECK_NEAR(offsets[i][1], rig->bones[i].offset.y, 1e-7);
        CHECK_EQ_INT(end[i], rig->bones[i].end_site);
    }
    CHECK(rf_pose_arrays_body(pa) == rf_solve_live_body(ls));
    rf_pose_arrays_free(pa);
    rf_solve_live_free(ls);
    rf_frame_dispose(&fr);
    rf_reader_free(rd);
}

static void test_bad_arguments(void)
{
    rf_pose_arrays *pa = NULL;
    CHECK(rf_pose_arrays_create(&pa, "nosuch", 0, 1) == RF_EINVAL);
    CHECK(pa == NULL);
    CHECK_OK(rf_pose_arrays_create(&pa, "kinect", 1, 1));
    REQUIRE(pa != NULL);
    float root[3] = {0}, local[RF_MAX_JOINTS][4];
    uint64_t ids[7] = {1, 2, 3, 4, 5, 6, 7};
    static float pos[7][RF_KINECT_JOINTS][3];
    CHECK(rf_pose_arrays_update(pa, 0, 7, ids, NULL, NULL, &pos[0][0][0], NULL, NULL, 0, root,
                                &local[0][0]) == RF_EINVAL);
    CHECK(strstr(rf_error_last()->message, "at most 6") != NULL);
    CHECK(rf_pose_arrays_update(pa, 0, 1, NULL, NULL, NULL, NULL, NULL, NULL, 0, root,
                                &local[0][0]) == RF_EINVAL);
    /* No body: 0 and nothing written; NaN positions are not tracked joints. */
    root[0] = 42.0f;
    CHECK_EQ_INT(rf_pose_arrays_update(pa, 0, 0, ids, NULL, NULL, &pos[0][0][0], NULL, NULL, 0,
                                       root, &local[0][0]),
                 0);
    CHECK_EQ_INT(root[0], 42.0f);
    for (int j = 0; j < RF_KINECT_JOINTS; j++)
        pos[0][j][0] = pos[0][j][1] = pos[0][j][2] = NAN;
    CHECK(rf_pose_arrays_update(pa, 0, 1, ids, NULL, NULL, &pos[0][0][0], NULL, NULL, 0, root,
                                &local[0][0]) >= 0);
    rf_pose_arrays_reset(pa);
    CHECK(rf_pose_arrays_body(pa) == 0);
    rf_pose_arrays_free(pa);
    rf_pose_arrays_free(NULL);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_same_as_solve_live);
    RUN(test_bad_arguments);
    return TEST_EXIT();
}
