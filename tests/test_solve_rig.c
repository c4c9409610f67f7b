/*
 * test_solve_rig.c - the kinect rig's clavicles and thumb bases: a shrug
 * and an opening thumb (poses no Kinect-shaped rig can take, with the
 * shoulders and the thumb fixed to their parent bone) are followed by the
 * solve, and a `--rig kinect` BVH read back as a take (what convert and
 * info see) gives every captured joint back under its Kinect name.
 */
#include "test.h"
#include "solve_fk.h"

#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/solve.h"

#define N_SAMPLES 60
#define DT_US     33333

static rf_quat aa(float x, float y, float z, float angle)
{
    return rf_quat_from_axis_angle(rf_vec3_normalize(rf_vec3_make(x, y, z)), angle);
}

/* Shoulders that shrug and roll forward, thumbs that open and close, on a
 * figure that turns and bends its arms a little. */
static void shrug_pose(const rf_rig *rig, int i, rf_pose *pose)
{
    float t = (float)i * 0.0333f, s = sinf(2.0f * t), c = cosf(1.5f * t);
    rf_pose_rest(pose);
    pose->root = rf_vec3_make(0.1f * sinf(0.5f * t), 0.0f, 0.1f * t);
    pose->local[0] = aa(0, 1, 0, 0.4f * sinf(0.7f * t));
    pose->local[rf_rig_find(rig, "SpineMid")] = aa(1, 0, 0.3f, 0.15f * c);
    pose->local[rf_rig_find(rig, "ClavicleLeft")] = aa(0.2f, 0, 1, 0.30f * s);
    pose->local[rf_rig_find(rig, "ClavicleRight")] = aa(0, 0.4f, -1, 0.25f * c);
    pose->local[rf_rig_find(rig, "ShoulderLeft")] = aa(0, 0.2f, 1, -0.9f + 0.3f * c);
    pose->local[rf_rig_find(rig, "ShoulderRight")] = aa(0, -0.2f, 1, 0.9f + 0.3f * s);
    pose->local[rf_rig_find(rig, "ElbowLeft")] = aa(0, 1, 0, 0.6f + 0.3f * s);
    pose->local[rf_rig_find(rig, "ElbowRight")] = aa(0, -1, 0, 0.5f + 0.3f * c);
    pose->local[rf_rig_find(rig, "ThumbBaseLeft")] = aa(0, 1, 0.3f, 0.5f * s);
    pose->local[rf_rig_find(rig, "ThumbBaseRight")] = aa(0, -1, 0.3f, 0.5f * c);
}

/* A Kinect take (camera space) of shrug_pose on the kinect template rig:
 * body 7, every joint tracked; the export-frame joints in joints_out. */
static void make_take(rf_take *take, rf_vec3 (*joints_out)[RF_KJ_COUNT])
{
    rf_rig rig;
    rf_take_meta meta;
    rf_frame frame;
    rf_pose pose;
    rf_vec3 pos[RF_MAX_JOINTS];
    REQUIRE(rf_rig_init(&rig, "kinect") == 0);
    rf_take_meta_init_kinect(&meta);
    meta.nominal_fps = 30.0f;
    rf_take_init(take, &meta);
    rf_frame_init(&frame, RF_KJ_COUNT);
    for (int i = 0; i < N_SAMPLES; i++) {
        shrug_pose(&rig, i, &pose);
        rf_rig_fk(&rig, &pose, pos, NULL);
        rf_frame_clear(&frame);
        frame.t_us = (int64_t)i * DT_US;
        frame.flags = RF_FRAME_BODY;
        rf_body *b = rf_frame_add_body(&frame, 7);
        for (int k = 0; k < RF_KJ_COUNT; k++) {
            rf_vec3 p = pos[rf_rig_bone_for_joint(&rig, k)];
            joints_out[i][k] = p;
            b->joints[k].pos = rf_solve_map_position(p, 0); /* a half turn: its own inverse */
            b->joints[k].state = RF_TRACK_TRACKED;
        }
        rf_take_append(take, &frame);
    }
    rf_frame_dispose(&frame);
}

/* The shoulders move off the spine frame (the angle between a shoulder and
 * the neck at SpineShoulder changes by over 0.2 rad: no rigid girdle takes
 * that) and the thumbs off the hands; the kinect rig follows them, and the
 * shrug is in its clavicles. */
static void test_shrug(void)
{
    static rf_vec3 joints[N_SAMPLES][RF_KJ_COUNT];
    static const int girdle[] = {RF_KJ_SHOULDER_LEFT, RF_KJ_SHOULDER_RIGHT, RF_KJ_NECK, RF_KJ_HEAD};
    static const int arms[] = {RF_KJ_ELBOW_LEFT,  RF_KJ_WRIST_LEFT,  RF_KJ_HAND_LEFT,
                               RF_KJ_ELBOW_RIGHT, RF_KJ_WRIST_RIGHT, RF_KJ_HAND_RIGHT};
    static const int thumbs[] = {RF_KJ_THUMB_LEFT, RF_KJ_THUMB_RIGHT, RF_KJ_HAND_TIP_LEFT,
                                 RF_KJ_HAND_TIP_RIGHT};
    rf_take take;
    rf_motion m;
    double mean;
    float worst;
    make_take(&take, joints);
    /* The motion is what the test says: the shoulders leave the spine frame. */
    float moved = 0.0f;
    for (int i = 0; i < N_SAMPLES; i++) {
        rf_vec3 a = rf_vec3_sub(joints[i][RF_KJ_SHOULDER_LEFT], joints[i][RF_KJ_SPINE_SHOULDER]);
        rf_vec3 b = rf_vec3_sub(joints[0][RF_KJ_SHOULDER_LEFT], joints[0][RF_KJ_SPINE_SHOULDER]);
        rf_vec3 n = rf_vec3_sub(joints[i][RF_KJ_NECK], joints[i][RF_KJ_SPINE_SHOULDER]);
        rf_vec3 n0 = rf_vec3_sub(joints[0][RF_KJ_NECK], joints[0][RF_KJ_SPINE_SHOULDER]);
        /* the angle between shoulder and neck changes: no rigid girdle */
        float ang = acosf(rf_vec3_dot(rf_vec3_normalize(a), rf_vec3_normalize(n)));
        float ang0 = acosf(rf_vec3_dot(rf_vec3_normalize(b), rf_vec3_normalize(n0)));
        moved = fmaxf(moved, fabsf(ang - ang0));
    }
    CHECK(moved > 0.2f);
    REQUIRE(rf_solve_body(&m, &take, 7, "kinect", NULL) == 0);
    CHECK(m.rig.count == 36);
    fk_error(&m, joints, girdle, 4, &mean, &worst);
    printf("  shrug: shoulders, neck, head mean %.2f mm, largest %.2f mm;", mean * 1e3,
           (double)worst * 1e3);
    CHECK(mean < 0.001);
    CHECK(worst < 0.004f);
    fk_error(&m, joints, arms, 6, &mean, &worst);
    printf(" arms %.2f mm, largest %.2f mm;", mean * 1e3, (double)worst * 1e3);
    CHECK(mean < 0.001);
    CHECK(worst < 0.005f);
    fk_error(&m, joints, thumbs, 4, &mean, &worst);
    printf(" thumbs, tips %.2f mm, largest %.2f mm\n", mean * 1e3, (double)worst * 1e3);
    CHECK(mean < 0.001);
    CHECK(worst < 0.005f);
    /* The clavicles turned: the shrug is in them, not spread over the spine. */
    int cl = rf_rig_find(&m.rig, "ClavicleLeft");
    REQUIRE(cl > 0);
    float turned = 0.0f;
    for (size_t i = 0; i < m.count; i++)
        turned = fmaxf(turned, rf_quat_angle(m.local[i * m.rig.count + (size_t)cl]));
    CHECK(turned > 0.2f);
    rf_motion_dispose(&m);
    rf_take_dispose(&take);
}

/* A `--rig kinect` BVH read back as a take: its hierarchy (the 25 Kinect
 * joints, the four extra bones, the End Sites) as custom joints, and per
 * frame each Kinect joint where the capture had it, the clavicles at
 * SpineShoulder, the thumb bases at the hands. */
static void test_bvh_round_trip(void)
{
    static rf_vec3 joints[N_SAMPLES][RF_KJ_COUNT];
    rf_take take;
    rf_writer *w;
    rf_write_options opt;
    rf_reader *r = NULL;
    rf_frame frame;
    char path[512];
    make_take(&take, joints);
    test_tmp_path(path, sizeof path, "solve_rig_round.bvh");
    rf_write_options_init(&opt);
    opt.rig = "kinect";
    opt.space_camera = 1; /* the solve as it is, in the export frame */
    opt.no_foot_lock = 1;
    opt.units_m = 1;
    REQUIRE(rf_writer_open(&w, path, RF_FMT_UNKNOWN, &take.meta, &opt) == 0);
    for (size_t i = 0; i < take.count; i++)
        REQUIRE(rf_writer_write(w, &take.frames[i]) == 0);
    REQUIRE(rf_writer_close(w) == 0);

    REQUIRE(rf_reader_open(&r, path, RF_FMT_UNKNOWN) == 0);
    const rf_take_meta *m = rf_reader_meta(r);
    CHECK(m->joint_set == RF_JOINTS_CUSTOM);
    CHECK(m->joint_count == 36); /* 25 + 4 extra bones + 7 End Sites */
    int at[RF_KJ_COUNT], extra[4];
    static const char *const extra_name[4] = {"ClavicleLeft", "ClavicleRight", "ThumbBaseLeft",
                                              "ThumbBaseRight"};
    static const int extra_at[4] = {RF_KJ_SPINE_SHOULDER, RF_KJ_SPINE_SHOULDER, RF_KJ_HAND_LEFT,
                                    RF_KJ_HAND_RIGHT};
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        at[k] = -1;
        for (size_t j = 0; j < m->joint_count; j++)
            if (strcmp(m->joint_names[j], rf_kinect_joint_name(k)) == 0)
                at[k] = (int)j;
        REQUIRE(at[k] >= 0);
    }
    for (int e = 0; e < 4; e++) {
        extra[e] = -1;
        for (size_t j = 0; j < m->joint_count; j++)
            if (strcmp(m->joint_names[j], extra_name[e]) == 0)
                extra[e] = (int)j;
        REQUIRE(extra[e] >= 0);
        CHECK(m->joint_parents[extra[e]] == at[extra_at[e]]);
        CHECK(rf_vec3_length(m->joint_offsets[extra[e]]) < 1e-6f);
    }
    CHECK(m->joint_parents[at[RF_KJ_SHOULDER_LEFT]] == extra[0]);
    CHECK(m->joint_parents[at[RF_KJ_THUMB_RIGHT]] == extra[3]);
    CHECK(m->joint_parents[at[RF_KJ_NECK]] == at[RF_KJ_SPINE_SHOULDER]);
    REQUIRE(rf_frame_init(&frame, m->joint_count) == 0);
    float worst = 0.0f, extra_off = 0.0f;
    int n = 0, rc;
    while ((rc = rf_reader_next(r, &frame)) > 0) {
        REQUIRE(frame.body_count == 1);
        const rf_joint *jt = frame.bodies[0].joints;
        for (int k = 0; k < RF_KJ_COUNT && n < N_SAMPLES; k++)
            worst = fmaxf(worst, rf_vec3_distance(jt[at[k]].pos, joints[n][k]));
        for (int e = 0; e < 4; e++)
            extra_off =
                fmaxf(extra_off, rf_vec3_distance(jt[extra[e]].pos, jt[at[extra_at[e]]].pos));
        n++;
    }
    CHECK(rc == 0);
    CHECK(n == N_SAMPLES);
    printf("  BVH read back: %d frames, largest joint error %.2g m\n", n, (double)worst);
    CHECK(worst < 0.005f);
    CHECK(extra_off < 1e-5f);
    rf_frame_dispose(&frame);
    rf_reader_free(r);
    remove(path);
    rf_take_dispose(&take);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_shrug);
    RUN(test_bvh_round_trip);
    return TEST_EXIT();
}
