/*
 * test_solve.c - the bone solve on synthetic takes: known poses of the
 * Kinect rig are posed with FK, their joints fed back as a Kinect take and
 * solved; FK of the solution must give the joints back. Also holding and
 * flagging of untracked joints, twist-free arms, mirroring, hand states,
 * the reflecta-2015 calibrated path and calibration files, and the BVH
 * writer end to end (resampling, units, channel order, several bodies).
 */
#include "test.h"
#include "solve_fk.h"

#include <unistd.h>

#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/solve.h"

#define N_SAMPLES 60
#define DT_US     33333

static rf_vec3 axis3(float x, float y, float z)
{
    return rf_vec3_make(x, y, z);
}

static rf_quat aa(float x, float y, float z, float angle)
{
    return rf_quat_from_axis_angle(axis3(x, y, z), angle);
}

/* 1 for the kinect rig's bones that sit on no Kinect joint: the zero-length
 * clavicles and thumb bases (End Sites excluded). */
static int extra_bone(const rf_rig *rig, size_t b)
{
    return rig->bones[b].joint < 0 && !rig->bones[b].end_site;
}

/* A smooth, lively motion of the Kinect template rig: every bone turns a
 * little about a bone-specific axis, the root walks and turns. The
 * shoulder girdle stays rigid with the spine (see test_rigs): the
 * clavicles and the thumb bases stay at rest, and each bone's motion is
 * keyed to its place in the rig without them (Kinect's own hierarchy). */
static void make_pose(const rf_rig *rig, int i, rf_pose *pose)
{
    float t = (float)i * 0.0333f;
    rf_pose_rest(pose);
    pose->root = axis3(0.3f * sinf(0.5f * t), 0.02f * sinf(3.0f * t), 0.2f * t);
    size_t extras = 0;
    for (size_t b = 0; b < rig->count; b++) {
        if (extra_bone(rig, b)) {
            extras++;
            continue;
        }
        if (rig->bones[b].end_site || strcmp(rig->bones[b].name, "SpineShoulder") == 0)
            continue;
        float k = (float)(b - extras);
        rf_vec3 ax =
            rf_vec3_normalize(axis3(sinf(k * 1.3f), cosf(k * 0.7f), sinf(k * 2.1f) + 0.3f));
        float amp = b == 0 ? 1.2f : 0.6f;
        pose->local[b] = rf_quat_from_axis_angle(ax, amp * sinf(0.9f * t + 0.4f * k));
    }
    /* Arms down-ish, so that the poses look human. */
    int sl = rf_rig_find(rig, "ShoulderLeft"), sr = rf_rig_find(rig, "ShoulderRight");
    pose->local[sl] = rf_quat_mul(aa(0, 0, 1, -1.0f), pose->local[sl]);
    pose->local[sr] = rf_quat_mul(aa(0, 0, 1, 1.0f), pose->local[sr]);
}

/* Kinect orientation of joint k (export frame): its parent segment's frame. */
static rf_quat kinect_orientation(const rf_rig *rig, const rf_quat *wrot, int k)
{
    int p = rf_kinect_joint_parent(k);
    return wrot[rf_rig_bone_for_joint(rig, p < 0 ? k : p)];
}

/*
 * A Kinect take (camera space) of the poses from gen on the Kinect template
 * rig: one body, id 7, every joint tracked; orientations on the non-leaf
 * joints when with_rot. The export-frame joints are kept in joints_out.
 */
static void make_take(rf_take *take, int n, void (*gen)(const rf_rig *, int, rf_pose *),
                      int with_rot, rf_vec3 (*joints_out)[RF_KJ_COUNT])
{
    rf_rig rig;
    rf_take_meta meta;
    rf_frame frame;
    rf_pose pose;
    rf_vec3 pos[RF_MAX_JOINTS];
    rf_quat wrot[RF_MAX_JOINTS];
    rf_rig_init(&rig, "kinect");
    rf_take_meta_init_kinect(&meta);
    meta.nominal_fps = 30.0f;
    rf_take_init(take, &meta);
    rf_frame_init(&frame, RF_KJ_COUNT);
    for (int i = 0; i < n; i++) {
        gen(&rig, i, &pose);
        rf_rig_fk(&rig, &pose, pos, wrot);
        rf_frame_clear(&frame);
        frame.t_us = (int64_t)i * DT_US;
        frame.flags = RF_FRAME_BODY;
        rf_body *b = rf_frame_add_body(&frame, 7);
        for (int k = 0; k < RF_KJ_COUNT; k++) {
            rf_vec3 p = pos[rf_rig_bone_for_joint(&rig, k)];
            if (joints_out)
                joints_out[i][k] = p;
            b->joints[k].pos = rf_solve_map_position(p, 0); /* a half turn: its own inverse */
            b->joints[k].state = RF_TRACK_TRACKED;
            if (with_rot && !rf_kinect_joint_is_leaf(k)) {
                rf_quat q = kinect_orientation(&rig, wrot, k);
                b->joints[k].rot = rf_quat_mul(rf_quat_make(0, -1, 0, 0), q);
                b->joints[k].flags |= RF_JOINT_HAS_ROT;
            }
        }
        rf_take_append(take, &frame);
    }
    rf_frame_dispose(&frame);
}

static void test_rigs(void)
{
    static const char *const rigs[3] = {"kinect", "mecanim", "mixamo"};
    static rf_vec3 joints[N_SAMPLES][RF_KJ_COUNT];
    rf_take take;
    make_take(&take, N_SAMPLES, make_pose, 0, joints);
    for (int r = 0; r < 3; r++) {
        rf_motion m;
        rf_pose pose;
        rf_vec3 pos[RF_MAX_JOINTS];
        REQUIRE(rf_solve_body(&m, &take, 7, rigs[r], NULL) == 0);
        CHECK(m.count == N_SAMPLES);
        CHECK(m.filled == 0);
        CHECK_NEAR(m.scale, 1.0, 1e-3);
        float worst = 0.0f;
        int compared = 0;
        for (size_t i = 0; i < m.count; i++) {
            rf_motion_pose(&m, i, &pose);
            rf_rig_fk(&m.rig, &pose, pos, NULL);
            for (int k = 0; k < RF_KJ_COUNT; k++) {
                int b = rf_rig_bone_for_joint(&m.rig, k);
                if (b < 0)
                    continue;
                worst = fmaxf(worst, rf_vec3_distance(pos[b], joints[i][k]));
                compared++;
            }
        }
        printf("  %s: %d joints compared, largest FK error %.2g m\n", rigs[r], compared,
               (double)worst);
        CHECK(worst < 1e-4f);
        rf_motion_dispose(&m);
    }
    rf_take_dispose(&take);
}

static void test_rest_robust(void)
{
    rf_take take;
    rf_vec3 rest[RF_KJ_COUNT], tpl[RF_KJ_COUNT];
    float scale;
    make_take(&take, N_SAMPLES, make_pose, 0, NULL);
    /* Every tenth sample the elbow glitches 20 cm outwards. */
    for (size_t i = 0; i < take.count; i += 10) {
        rf_joint *j = &take.frames[i].bodies[0].joints[RF_KJ_ELBOW_LEFT];
        j->pos = rf_vec3_add(j->pos, axis3(-0.2f, 0, 0));
    }
    REQUIRE(rf_solve_rest(rest, &scale, &take, 7, 0) == 0);
    rf_rig_template_joints(tpl);
    CHECK_NEAR(rf_vec3_distance(rest[RF_KJ_ELBOW_LEFT], rest[RF_KJ_SHOULDER_LEFT]),
               rf_vec3_distance(tpl[RF_KJ_ELBOW_LEFT], tpl[RF_KJ_SHOULDER_LEFT]), 2e-3);
    CHECK_NEAR(rf_vec3_distance(rest[RF_KJ_KNEE_RIGHT], rest[RF_KJ_ANKLE_RIGHT]),
               rf_vec3_distance(tpl[RF_KJ_KNEE_RIGHT], tpl[RF_KJ_ANKLE_RIGHT]), 1e-5);
    /* The rest pose is a T-pose in the export frame. */
    CHECK(rest[RF_KJ_HAND_LEFT].x > 0.5f);
    CHECK(fabsf(rest[RF_KJ_HAND_LEFT].z) < 1e-4f);
    CHECK(rest[RF_KJ_HEAD].y > 0.6f);
    CHECK(fabsf(rest[RF_KJ_KNEE_LEFT].z) < 1e-4f);
    CHECK(rf_solve_rest(rest, &scale, &take, 8, 0) == RF_ENOTFOUND);
    rf_take_dispose(&take);
}

/* Moves joint k of sample i of a make_take take to export-frame p. */
static void set_joint(rf_take *take, int i, int k, rf_vec3 p)
{
    take->frames[i].bodies[0].joints[k].pos = rf_solve_map_position(p, 0);
}

/*
 * The fit. The pelvis as the sensor sees it is not a rigid shape: here the
 * left leg, whole, moves 3 cm up and down and 2 cm sideways against the
 * spine (the leg keeps its lengths). A solve that keeps the pelvis rigid
 * and points each bone at its joint carries the hip's error down the leg;
 * the fit spreads it over the root, the spine and the leg and lands the
 * knee, ankle and foot. And one tracked joint far off (the elbow, 30 cm,
 * every tenth sample) does not drag its chain: the robust loss lets the
 * wrist, hand and fingertips keep the arm.
 */
static void test_fit(void)
{
    static rf_vec3 joints[N_SAMPLES][RF_KJ_COUNT], truth[N_SAMPLES][RF_KJ_COUNT];
    static const int leg[] = {RF_KJ_HIP_LEFT, RF_KJ_KNEE_LEFT, RF_KJ_ANKLE_LEFT, RF_KJ_FOOT_LEFT};
    static const int below[] = {RF_KJ_KNEE_LEFT, RF_KJ_ANKLE_LEFT, RF_KJ_FOOT_LEFT};
    static const int hand[] = {RF_KJ_WRIST_LEFT, RF_KJ_HAND_LEFT, RF_KJ_HAND_TIP_LEFT,
                               RF_KJ_THUMB_LEFT};
    rf_take take;
    rf_motion m;
    double mean;
    float worst;
    make_take(&take, N_SAMPLES, make_pose, 0, joints);
    for (int i = 0; i < N_SAMPLES; i++) {
        float t = (float)i * 0.0333f;
        rf_vec3 d = axis3(0.02f * cosf(2.0f * t), 0.03f * sinf(3.0f * t), 0.0f);
        for (size_t l = 0; l < 4; l++) {
            joints[i][leg[l]] = rf_vec3_add(joints[i][leg[l]], d);
            set_joint(&take, i, leg[l], joints[i][leg[l]]);
        }
    }
    REQUIRE(rf_solve_body(&m, &take, 7, "kinect", NULL) == 0);
    fk_error(&m, joints, NULL, 0, &mean, &worst);
    printf("  shifting hip: all joints mean %.1f mm, largest %.1f mm;", mean * 1e3,
           (double)worst * 1e3);
    /* Bone by bone: 3.5 mm, largest 27.5 mm, the leg below the hip 12.6 mm. */
    CHECK(mean < 0.0036);
    CHECK(worst < 0.021f);
    fk_error(&m, joints, below, 3, &mean, &worst);
    printf(" knee, ankle, foot mean %.1f mm\n", mean * 1e3);
    CHECK(mean < 0.009);
    rf_motion_dispose(&m);
    rf_take_dispose(&take);

    make_take(&take, N_SAMPLES, make_pose, 0, truth);
    for (int i = 3; i < N_SAMPLES; i += 10)
        set_joint(&take, i, RF_KJ_ELBOW_LEFT,
                  rf_vec3_add(truth[i][RF_KJ_ELBOW_LEFT], axis3(0.0f, 0.3f, 0.1f)));
    REQUIRE(rf_solve_body(&m, &take, 7, "kinect", NULL) == 0);
    fk_error(&m, truth, hand, 4, &mean, &worst);
    printf("  elbow 30 cm off in 1 of 10 samples: hand joints mean %.1f mm, largest %.1f mm\n",
           mean * 1e3, (double)worst * 1e3);
    /* Bone by bone: 1.5 mm, largest 25 mm (the elbow is followed). */
    CHECK(mean < 0.001);
    CHECK(worst < 0.018f);
    rf_motion_dispose(&m);
    rf_take_dispose(&take);
}

static float twist_angle(rf_quat q, rf_vec3 axis)
{
    return 2.0f * atan2f(q.x * axis.x + q.y * axis.y + q.z * axis.z, q.w);
}

static void test_hold_and_flag(void)
{
    rf_take take;
    rf_motion m;
    make_take(&take, N_SAMPLES, make_pose, 0, NULL);
    /* ElbowLeft lost in samples 0-4 and 20-24 (NotTracked, garbage at the
     * origin); WristLeft and below inferred in 40-49 with the elbow
     * inferred and jumping wildly: nothing tracked below it. */
    for (int i = 0; i < N_SAMPLES; i++) {
        rf_joint *j = take.frames[i].bodies[0].joints;
        if (i < 5 || (i >= 20 && i < 25)) {
            j[RF_KJ_ELBOW_LEFT].state = RF_TRACK_NOT_TRACKED;
            j[RF_KJ_ELBOW_LEFT].pos = axis3(0, 0, 0);
        }
        if (i >= 40 && i < 50) {
            static const int arm[] = {RF_KJ_ELBOW_LEFT, RF_KJ_WRIST_LEFT, RF_KJ_HAND_LEFT,
                                      RF_KJ_HAND_TIP_LEFT, RF_KJ_THUMB_LEFT};
            for (size_t a = 0; a < sizeof arm / sizeof arm[0]; a++)
                j[arm[a]].state = RF_TRACK_INFERRED;
            j[RF_KJ_ELBOW_LEFT].pos.y += (i % 2) ? 0.4f : -0.4f;
        }
    }
    REQUIRE(rf_solve_body(&m, &take, 7, "kinect", NULL) == 0);
    size_t bc = m.rig.count;
    int sh = rf_rig_find(&m.rig, "ShoulderLeft"), el = rf_rig_find(&m.rig, "ElbowLeft");
    const rf_quat *L = m.local;
    /* Held at the start, then interpolated over the gap, all flagged. */
    for (int i = 0; i < 5; i++) {
        CHECK(m.flags[(size_t)i * bc + (size_t)sh] & RF_JOINT_FILLED);
        CHECK(rf_quat_angle_between(L[(size_t)i * bc + (size_t)sh], L[5 * bc + (size_t)sh]) <
              1e-5f);
    }
    CHECK(!(m.flags[5 * bc + (size_t)sh] & RF_JOINT_FILLED));
    for (int i = 20; i < 25; i++) {
        float u = (float)(i - 19) / 6.0f;
        rf_quat want = rf_quat_slerp(L[19 * bc + (size_t)sh], L[25 * bc + (size_t)sh], u);
        CHECK(m.flags[(size_t)i * bc + (size_t)sh] & RF_JOINT_FILLED);
        CHECK(rf_quat_angle_between(L[(size_t)i * bc + (size_t)sh], want) < 1e-4f);
        /* The forearm, aiming at the tracked wrist, is not filled. */
        CHECK(!(m.flags[(size_t)i * bc + (size_t)el] & RF_JOINT_FILLED));
    }
    /* No spins: the upper arm never turns faster than the motion does. */
    float step = 0.0f;
    for (size_t i = 1; i < m.count; i++)
        step = fmaxf(step,
                     rf_quat_angle_between(L[(i - 1) * bc + (size_t)sh], L[i * bc + (size_t)sh]));
    CHECK(step < 0.1f);
    for (int i = 40; i < 50; i++)
        CHECK(m.flags[(size_t)i * bc + (size_t)sh] & RF_JOINT_FILLED);
    CHECK(m.filled >= 30);
    rf_motion_dispose(&m);

    /* An inferred elbow with a tracked wrist below it drives the arm
     * (flagged) while it is plausible. From sample 45 it flips a metre up
     * and down every sample: those flips are dropped, so the upper arm
     * never turns faster than the solver's bound (tail 4 m/s: 0.55 rad a
     * sample for this 24 cm bone); no spins. */
    rf_motion clean;
    rf_take ref;
    make_take(&ref, N_SAMPLES, make_pose, 0, NULL);
    REQUIRE(rf_solve_body(&clean, &ref, 7, "kinect", NULL) == 0);
    for (int i = 40; i < 50; i++) {
        rf_joint *j = take.frames[i].bodies[0].joints;
        const rf_joint *r = ref.frames[i].bodies[0].joints;
        j[RF_KJ_WRIST_LEFT].state = RF_TRACK_TRACKED;
        j[RF_KJ_ELBOW_LEFT].pos = r[RF_KJ_ELBOW_LEFT].pos;
        if (i >= 45)
            j[RF_KJ_ELBOW_LEFT].pos.y += (i % 2) ? 1.0f : -1.0f;
    }
    REQUIRE(rf_solve_body(&m, &take, 7, "kinect", NULL) == 0);
    step = 0.0f;
    for (size_t i = 1; i < m.count; i++)
        step = fmaxf(step, rf_quat_angle_between(m.local[(i - 1) * bc + (size_t)sh],
                                                 m.local[i * bc + (size_t)sh]));
    printf("  inferred elbow: largest upper-arm step %.3f rad\n", (double)step);
    CHECK(step < 0.56f);
    for (int i = 40; i < 50; i++) {
        rf_pose pa, pb;
        rf_vec3 fa[RF_MAX_JOINTS], fb[RF_MAX_JOINTS];
        rf_motion_pose(&m, (size_t)i, &pa);
        rf_motion_pose(&clean, (size_t)i, &pb);
        rf_rig_fk(&m.rig, &pa, fa, NULL);
        rf_rig_fk(&clean.rig, &pb, fb, NULL);
        CHECK(m.flags[(size_t)i * bc + (size_t)sh] & RF_JOINT_FILLED);
        /* Where it was plausible the inferred elbow was followed (within
         * 1 mm: the fit weighs it and the inferred hand less than the
         * clean take's tracked ones; 1 cm next to the flips, where the
         * whole take's later fit passes pull it toward its neighbours'
         * mean, one of them held over the flips); the upward flips (odd
         * samples) were not. */
        rf_vec3 target =
            rf_solve_map_position(take.frames[i].bodies[0].joints[RF_KJ_ELBOW_LEFT].pos, 0);
        if (i < 45)
            CHECK(rf_vec3_distance(fa[el], fb[el]) < (i < 43 ? 1e-3f : 1e-2f));
        else if (i % 2)
            CHECK(rf_vec3_distance(fa[el], target) > 0.5f);
    }
    rf_motion_dispose(&clean);
    rf_take_dispose(&ref);
    rf_motion_dispose(&m);
    rf_take_dispose(&take);
}

/* The left arm only: the upper arm swings without twist, the elbow bends
 * about its hinge (-Y in the T-pose), straight for a while in the middle. */
static void arm_pose(const rf_rig *rig, int i, rf_pose *pose)
{
    float t = (float)i * 0.0333f;
    rf_pose_rest(pose);
    int sh = rf_rig_find(rig, "ShoulderLeft"), el = rf_rig_find(rig, "ElbowLeft");
    rf_vec3 dir = rf_vec3_normalize(axis3(cosf(t), -0.8f + 0.5f * sinf(1.7f * t), 0.6f * sinf(t)));
    pose->local[sh] = rf_quat_from_to(axis3(1, 0, 0), dir);
    float bend = (i >= 20 && i < 35) ? 0.0f : 1.2f * fabsf(sinf(1.3f * t)) + 0.3f;
    pose->local[el] = aa(0, -1, 0, bend);
}

static void test_twist_free(void)
{
    rf_take take;
    rf_motion m;
    rf_rig rig;
    rf_pose want;
    make_take(&take, N_SAMPLES, arm_pose, 0, NULL);
    rf_rig_init(&rig, "kinect");
    REQUIRE(rf_solve_body(&m, &take, 7, "kinect", NULL) == 0);
    int sh = rf_rig_find(&m.rig, "ShoulderLeft"), el = rf_rig_find(&m.rig, "ElbowLeft");
    float worst_twist = 0.0f, worst_hinge = 0.0f;
    for (size_t i = 0; i < m.count; i++) {
        rf_quat s = m.local[i * m.rig.count + (size_t)sh];
        rf_quat e = m.local[i * m.rig.count + (size_t)el];
        worst_twist = fmaxf(worst_twist, fabsf(twist_angle(s, axis3(1, 0, 0))));
        /* The elbow turns about -Y only. */
        worst_hinge = fmaxf(worst_hinge, fabsf(e.x) + fabsf(e.z));
        arm_pose(&rig, (int)i, &want);
        CHECK(rf_quat_angle_between(s, want.local[sh]) < 2e-3f);
    }
    printf("  largest upper-arm twist %.2g rad, elbow off-hinge %.2g\n", (double)worst_twist,
           (double)worst_hinge);
    CHECK(worst_twist < 2e-3f);
    CHECK(worst_hinge < 2e-3f);
    rf_motion_dispose(&m);
    rf_take_dispose(&take);
}

/* The left hand rolls about the forearm, 0.8 sin(3t), while the arm moves. */
static void roll_pose(const rf_rig *rig, int i, rf_pose *pose)
{
    arm_pose(rig, i, pose);
    pose->local[rf_rig_find(rig, "WristLeft")] =
        aa(1, 0, 0, 0.8f * sinf(3.0f * (float)i * 0.0333f));
}

static void test_sensor_twist(void)
{
    rf_take take;
    rf_motion m;
    rf_solve_options opt;
    make_take(&take, N_SAMPLES, roll_pose, 1, NULL);
    /* Without thumb and hand tip, only the sensor sees the roll. */
    for (size_t i = 0; i < take.count; i++) {
        take.frames[i].bodies[0].joints[RF_KJ_THUMB_LEFT].state = RF_TRACK_NOT_TRACKED;
        take.frames[i].bodies[0].joints[RF_KJ_HAND_TIP_LEFT].state = RF_TRACK_NOT_TRACKED;
    }
    for (int use = 1; use >= 0; use--) {
        rf_solve_options_init(&opt);
        opt.use_orientations = use;
        REQUIRE(rf_solve_body(&m, &take, 7, "kinect", &opt) == 0);
        int wr = rf_rig_find(&m.rig, "WristLeft");
        double mean = 0.0, se = 0.0;
        float tw[N_SAMPLES], want[N_SAMPLES];
        for (size_t i = 0; i < m.count; i++) {
            tw[i] = twist_angle(m.local[i * m.rig.count + (size_t)wr], axis3(1, 0, 0));
            want[i] = 0.8f * sinf(3.0f * (float)i * 0.0333f);
            mean += (double)(tw[i] - want[i]) / (double)m.count;
        }
        /* The sensor's offset about the bone is calibrated per take (here
         * so that the mean twist is zero): compare up to a constant. */
        for (size_t i = 0; i < m.count; i++)
            se += pow((double)(tw[i] - want[i]) - mean, 2.0) / (double)m.count;
        printf("  hand roll from %s: rms error %.3g rad\n", use ? "the sensor" : "positions only",
               sqrt(se));
        CHECK(use ? sqrt(se) < 0.01 : sqrt(se) > 0.3);
        rf_motion_dispose(&m);
    }
    rf_take_dispose(&take);
}

/* The left arm raised sideways, the right one down. */
static void raise_pose(const rf_rig *rig, int i, rf_pose *pose)
{
    (void)i;
    rf_pose_rest(pose);
    pose->local[rf_rig_find(rig, "ShoulderLeft")] = aa(0, 0, 1, 1.2f);
    pose->local[rf_rig_find(rig, "ShoulderRight")] = aa(0, 0, 1, 1.3f);
}

static void test_mirror(void)
{
    rf_take take;
    rf_motion m;
    rf_solve_options opt;
    rf_pose pose;
    rf_vec3 pos[RF_MAX_JOINTS];
    make_take(&take, 10, raise_pose, 0, NULL);
    for (size_t i = 0; i < take.count; i++) {
        take.frames[i].bodies[0].hand_state[RF_LEFT] = RF_HAND_CLOSED;
        take.frames[i].bodies[0].hand_conf[RF_LEFT] = RF_CONF_HIGH;
        take.frames[i].bodies[0].hand_state[RF_RIGHT] = RF_HAND_OPEN;
        take.frames[i].bodies[0].hand_conf[RF_RIGHT] = RF_CONF_HIGH;
    }
    const rf_joint *cam = take.frames[9].bodies[0].joints;
    for (int mirror = 0; mirror < 2; mirror++) {
        rf_solve_options_init(&opt);
        opt.mirror = mirror;
        REQUIRE(rf_solve_body(&m, &take, 7, "mecanim", &opt) == 0);
        rf_motion_pose(&m, 9, &pose);
        rf_rig_fk(&m.rig, &pose, pos, NULL);
        int el = rf_rig_find(&m.rig, "LeftLowerArm"), er = rf_rig_find(&m.rig, "RightLowerArm");
        rf_vec3 left = rf_solve_map_position(cam[RF_KJ_ELBOW_LEFT].pos, mirror);
        rf_vec3 right = rf_solve_map_position(cam[RF_KJ_ELBOW_RIGHT].pos, mirror);
        /* Mirrored, the performer's left elbow is the rig's right one. */
        CHECK(rf_vec3_distance(pos[mirror ? er : el], left) < 1e-4f);
        CHECK(rf_vec3_distance(pos[mirror ? el : er], right) < 1e-4f);
        CHECK(pos[el].x > 0.0f);
        CHECK(pos[er].x < 0.0f);
        /* The closed left hand curls the rig's left fingers, or the right. */
        float lc = rf_quat_angle(pose.local[rf_rig_find(&m.rig, "LeftIndexProximal")]);
        float rc = rf_quat_angle(pose.local[rf_rig_find(&m.rig, "RightIndexProximal")]);
        CHECK((mirror ? rc : lc) > 1.3f);
        CHECK((mirror ? lc : rc) < 0.2f);
        rf_motion_dispose(&m);
    }
    rf_take_dispose(&take);
}

static void still_pose(const rf_rig *rig, int i, rf_pose *pose)
{
    (void)rig;
    (void)i;
    rf_pose_rest(pose);
}

static void test_hand_curls(void)
{
    rf_take take;
    rf_motion m;
    make_take(&take, 40, still_pose, 0, NULL);
    /* Left: closed 0-9, unknown 10-19 (held), open 20-29, lasso 30-39.
     * Right: closed with low confidence all along. */
    for (size_t i = 0; i < take.count; i++) {
        rf_body *b = &take.frames[i].bodies[0];
        b->hand_state[RF_LEFT] = i < 10   ? RF_HAND_CLOSED
                                 : i < 20 ? RF_HAND_UNKNOWN
                                 : i < 30 ? RF_HAND_OPEN
                                          : RF_HAND_LASSO;
        b->hand_conf[RF_LEFT] = RF_CONF_HIGH;
        b->hand_state[RF_RIGHT] = RF_HAND_CLOSED;
        b->hand_conf[RF_RIGHT] = RF_CONF_LOW;
    }
    REQUIRE(rf_solve_body(&m, &take, 7, "mixamo", NULL) == 0);
    size_t bc = m.rig.count;
    int li = rf_rig_find(&m.rig, "mixamorig:LeftHandIndex1");
    int lr = rf_rig_find(&m.rig, "mixamorig:LeftHandRing2");
    int ri = rf_rig_find(&m.rig, "mixamorig:RightHandIndex1");
    REQUIRE(li > 0);
    REQUIRE(lr > 0);
    REQUIRE(ri > 0);
#define ANGLE(i, b) (rf_quat_angle(m.local[(size_t)(i)*bc + (size_t)(b)]) * 180.0f / 3.14159265f)
    CHECK(ANGLE(9, li) > 80.0f);
    CHECK(fabsf(ANGLE(19, li) - ANGLE(9, li)) < 0.01f); /* unknown holds */
    CHECK(ANGLE(29, li) < 7.0f);                        /* open */
    CHECK(ANGLE(39, li) < 7.0f);                        /* lasso: two fingers out */
    CHECK(ANGLE(39, lr) > 90.0f);
    /* Low confidence gets there, more slowly. */
    CHECK(ANGLE(2, ri) < ANGLE(2, li));
    CHECK(ANGLE(39, ri) > 80.0f);
    /* Curls bend the fingers down (palms are down in the T-pose). */
    rf_pose pose;
    rf_vec3 p[RF_MAX_JOINTS];
    rf_motion_pose(&m, 9, &pose);
    rf_rig_fk(&m.rig, &pose, p, NULL);
    int tip = rf_rig_find(&m.rig, "mixamorig:LeftHandIndex4");
    CHECK(p[tip].y < p[li].y - 0.01f);
#undef ANGLE
    rf_motion_dispose(&m);
    rf_take_dispose(&take);
}

static void test_preset(void)
{
    rf_calibration cal;
    const float h = 0.70710678f;
    REQUIRE(rf_calibration_preset(&cal, "reflecta-2015") == 0);
    static const struct {
        int joint;
        float x, y, z, w;
    } want[] = {
        {RF_KJ_SHOULDER_LEFT, 0, -1, 0, 0}, {RF_KJ_SHOULDER_RIGHT, 0, 1, 0, 0},
        {RF_KJ_ELBOW_LEFT, 0, -h, 0, h},    {RF_KJ_ELBOW_RIGHT, 0, h, 0, h},
        {RF_KJ_WRIST_LEFT, 0, 1, 0, 0},     {RF_KJ_WRIST_RIGHT, 0, -1, 0, 0},
        {RF_KJ_HAND_LEFT, 0, h, 0, h},      {RF_KJ_HAND_RIGHT, 0, -h, 0, h},
        {RF_KJ_KNEE_LEFT, 0, h, 0, h},      {RF_KJ_ANKLE_LEFT, 0, h, 0, h},
        {RF_KJ_KNEE_RIGHT, 0, -h, 0, h},    {RF_KJ_ANKLE_RIGHT, 0, -h, 0, h},
        {RF_KJ_FOOT_LEFT, -h, 0, 0, h},     {RF_KJ_FOOT_RIGHT, -h, 0, 0, h},
        {RF_KJ_SPINE_BASE, 0, 0, 0, 1},     {RF_KJ_HEAD, 0, 0, 0, 1},
        {RF_KJ_HIP_LEFT, 0, 0, 0, 1},
    };
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        rf_quat q = cal.q[want[i].joint];
        CHECK_NEAR(q.x, want[i].x, 1e-6);
        CHECK_NEAR(q.y, want[i].y, 1e-6);
        CHECK_NEAR(q.z, want[i].z, 1e-6);
        CHECK_NEAR(q.w, want[i].w, 1e-6);
    }
    CHECK(rf_calibration_preset(&cal, "reflecta-2016") == RF_EINVAL);
}

static void test_calibration_file(void)
{
    rf_calibration a, b;
    char path[512];
    rf_calibration_preset(&a, "reflecta-2015");
    a.q[RF_KJ_NECK] = rf_quat_normalize(rf_quat_make(0.1f, 0.2f, 0.3f, 0.9f));
    test_tmp_path(path, sizeof path, "solve_calibration.txt");
    FILE *fp = fopen(path, "w");
    REQUIRE(fp);
    CHECK(rf_calibration_write(fp, &a) == 0);
    fclose(fp);
    REQUIRE(rf_calibration_read_file(&b, path) == 0);
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        CHECK(rf_quat_angle_between(a.q[k], b.q[k]) < 1e-6f);
        CHECK(rf_quat_dot(a.q[k], b.q[k]) > 0);
    }
    CHECK(rf_calibration_load(&b, path) == 0);
    CHECK(rf_calibration_load(&b, "reflecta-2015") == 0);
    CHECK(rf_calibration_load(&b, "/nonexistent/calibration") == RF_EIO);

    const char *axis = "# made by hand\n"
                       "reflecta-calibration 1\r\n"
                       "ElbowLeft axis 0 1 0 -90  # as in the 2015 original\n"
                       "\n"
                       "FootRight 0 0 0 2\n";
    REQUIRE(rf_calibration_parse(&b, axis, strlen(axis), "hand.txt") == 0);
    CHECK(rf_quat_angle_between(b.q[RF_KJ_ELBOW_LEFT], a.q[RF_KJ_ELBOW_LEFT]) < 1e-6f);
    CHECK_NEAR(b.q[RF_KJ_FOOT_RIGHT].w, 1.0, 1e-7);
    CHECK_NEAR(b.q[RF_KJ_SHOULDER_LEFT].w, 1.0, 1e-7);

    static const struct {
        const char *text;
        long line, col;
    } bad[] = {
        {"ShoulderLeft 0 0 0 1\n", 1, 1},
        {"reflecta-calibration 1\nShoulderLift 0 0 0 1\n", 2, 1},
        {"reflecta-calibration 1\nNeck 0 0 x 1\n", 2, 10},
        {"reflecta-calibration 1\nNeck 0 0 0\n", 2, 11},
        {"reflecta-calibration 1\nNeck 0 0 0 0\n", 2, 1},
        {"reflecta-calibration 1\nNeck 0 0 0 1 5\n", 2, 14},
        {"", 1, 1},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        b = a;
        CHECK(rf_calibration_parse(&b, bad[i].text, strlen(bad[i].text), "bad.txt") == RF_EPARSE);
        CHECK(rf_error_last()->line == bad[i].line);
        CHECK(rf_error_last()->column == bad[i].col);
        CHECK(memcmp(&b, &a, sizeof a) == 0);
    }
    CHECK(rf_calibration_parse(&b, "reflecta-calibration 2\n", 23, "v2") == RF_EUNSUP);
    remove(path);
}

static void test_calibrated_path(void)
{
    rf_take take;
    rf_motion m;
    rf_calibration cal;
    rf_solve_options opt;
    rf_pose pose;
    rf_vec3 pos[RF_MAX_JOINTS];
    rf_quat w[RF_MAX_JOINTS];
    make_take(&take, 20, make_pose, 1, NULL);
    rf_calibration_preset(&cal, "reflecta-2015");
    rf_solve_options_init(&opt);
    opt.calibration = &cal;
    REQUIRE(rf_solve_body(&m, &take, 7, "mecanim", &opt) == 0);
    /* Every bone with a driving joint has world rotation Q * C. */
    float worst = 0.0f;
    for (size_t i = 0; i < m.count; i++) {
        const rf_joint *j = take.frames[i].bodies[0].joints;
        rf_motion_pose(&m, i, &pose);
        rf_rig_fk(&m.rig, &pose, pos, w);
        for (size_t b = 0; b < m.rig.count; b++) {
            const rf_rig_bone *bone = &m.rig.bones[b];
            int k = bone->parent < 0 ? bone->joint : bone->orient;
            if (bone->end_site || bone->finger || k < 0 || rf_kinect_joint_is_leaf(k))
                continue;
            rf_quat qc = rf_quat_mul(rf_solve_map_rotation(j[k].rot, 0), cal.q[k]);
            worst = fmaxf(worst, rf_quat_angle_between(w[b], qc));
        }
        /* The root translation comes from SpineBase. */
        CHECK(rf_vec3_distance(pos[0], rf_solve_map_position(j[RF_KJ_SPINE_BASE].pos, 0)) < 1e-5f);
    }
    CHECK(worst < 1e-4f);
    /* So a child's local rotation is inverse(Q_P C_P) * (Q_B C_B). */
    const rf_joint *j = take.frames[5].bodies[0].joints;
    rf_quat qp = rf_quat_mul(rf_solve_map_rotation(j[RF_KJ_SHOULDER_LEFT].rot, 0),
                             cal.q[RF_KJ_SHOULDER_LEFT]);
    rf_quat qb =
        rf_quat_mul(rf_solve_map_rotation(j[RF_KJ_ELBOW_LEFT].rot, 0), cal.q[RF_KJ_ELBOW_LEFT]);
    rf_motion_pose(&m, 5, &pose);
    CHECK(rf_quat_angle_between(pose.local[rf_rig_find(&m.rig, "LeftUpperArm")],
                                rf_quat_mul(rf_quat_inverse(qp), qb)) < 1e-4f);
    rf_motion_dispose(&m);
    rf_take_dispose(&take);
    /* Positions only: the calibrated path has nothing to work with. */
    make_take(&take, 5, make_pose, 0, NULL);
    CHECK(rf_solve_body(&m, &take, 7, "mecanim", &opt) == RF_EINVAL);
    rf_take_dispose(&take);
}

static void test_sample(void)
{
    rf_take take;
    rf_motion m;
    rf_pose a, b, mid;
    make_take(&take, 10, make_pose, 0, NULL);
    /* Drop samples 4-6: a 133 ms gap. */
    for (size_t i = 4; i < 7; i++)
        take.frames[i].body_count = 0;
    REQUIRE(rf_solve_body(&m, &take, 7, "kinect", NULL) == 0);
    CHECK(m.count == 7);
    rf_motion_pose(&m, 3, &a);
    rf_motion_pose(&m, 4, &b);
    CHECK(m.t_us[4] == 7 * DT_US);
    rf_motion_sample(&m, 5 * DT_US, 50000, &mid);
    for (size_t k = 0; k < m.rig.count; k++) {
        CHECK(rf_quat_angle_between(mid.local[k], rf_quat_slerp(a.local[k], b.local[k], 0.5f)) <
              1e-4f);
        CHECK(mid.flags[k] & RF_JOINT_FILLED);
    }
    CHECK(rf_vec3_distance(mid.root, rf_vec3_lerp(a.root, b.root, 0.5f)) < 1e-5f);
    /* On a sample: that sample, not flagged. */
    rf_motion_sample(&m, 2 * DT_US, 50000, &mid);
    rf_motion_pose(&m, 2, &a);
    CHECK(rf_quat_angle_between(mid.local[3], a.local[3]) < 1e-5f);
    CHECK(!mid.flags[3]);
    /* Outside: held and flagged. */
    rf_motion_sample(&m, -DT_US, 50000, &mid);
    rf_motion_pose(&m, 0, &a);
    CHECK(rf_quat_angle_between(mid.local[3], a.local[3]) < 1e-6f);
    CHECK(mid.flags[3]);
    rf_motion_dispose(&m);
    rf_take_dispose(&take);
}

/* The root keeps turning about Y, past the half turn, for the Euler
 * continuity of the writer. */
static void spin_pose(const rf_rig *rig, int i, rf_pose *pose)
{
    make_pose(rig, i, pose);
    pose->local[0] = aa(0, 1, 0, 0.15f * (float)i);
}

static void test_bvh_writer(void)
{
    static rf_vec3 joints[N_SAMPLES][RF_KJ_COUNT];
    rf_take take;
    rf_writer *w;
    rf_write_options opt;
    rf_bvh bvh;
    char path[512], p1[512], p2[512];
    rf_vec3 pos[RF_MAX_JOINTS];
    make_take(&take, N_SAMPLES, spin_pose, 0, joints);
    test_tmp_path(path, sizeof path, "solve_writer.bvh");
    rf_write_options_init(&opt);
    opt.space_camera = 1; /* the solve as it is, in the export frame */
    opt.no_foot_lock = 1;
    opt.fps = 60.0f;
    opt.units_m = 1;
    opt.channel_order = "ZYX";
    REQUIRE(rf_writer_open(&w, path, RF_FMT_UNKNOWN, &take.meta, &opt) == 0);
    for (size_t i = 0; i < take.count; i++)
        REQUIRE(rf_writer_write(w, &take.frames[i]) == 0);
    REQUIRE(rf_writer_close(w) == 0);
    REQUIRE(rf_bvh_read_file(&bvh, path) == 0);
    CHECK(bvh.frame_count == 2 * (N_SAMPLES - 1) + 1);
    CHECK_NEAR(bvh.frame_time, 1.0 / 60.0, 1e-9);
    CHECK(strcmp(bvh.joints[0].name, "SpineBase") == 0);
    CHECK(bvh.joints[0].channel_count == 6);
    CHECK(bvh.joints[1].channel_count == 3);
    CHECK(bvh.joints[1].channels[0] == RF_BVH_ZROT);
    CHECK(bvh.joints[1].channels[1] == RF_BVH_YROT);
    CHECK(bvh.joints[1].channels[2] == RF_BVH_XROT);
    /* Every other frame is a sample: FK of the file gives its joints. */
    float worst = 0.0f, jump = 0.0f;
    for (size_t f = 0; f < bvh.frame_count; f += 2) {
        rf_bvh_fk(&bvh, f, pos, NULL);
        for (int k = 0; k < RF_KJ_COUNT; k++) {
            int j = -1;
            for (size_t i = 0; i < bvh.joint_count; i++)
                if (strcmp(bvh.joints[i].name, rf_kinect_joint_name(k)) == 0)
                    j = (int)i;
            REQUIRE(j >= 0);
            worst = fmaxf(worst, rf_vec3_distance(pos[j], joints[f / 2][k]));
        }
    }
    /* The root's Euler channels stay continuous while it spins. */
    for (size_t f = 1; f < bvh.frame_count; f++)
        for (int c = 3; c < 6; c++)
            jump = fmaxf(jump, fabsf(bvh.motion[f * bvh.channel_count + (size_t)c] -
                                     bvh.motion[(f - 1) * bvh.channel_count + (size_t)c]));
    printf("  writer: largest FK error %.2g m, largest root channel step %.2g deg\n", (double)worst,
           (double)jump);
    CHECK(worst < 1e-4f);
    CHECK(jump < 10.0f);
    rf_bvh_dispose(&bvh);
    remove(path);

    /* Two bodies: the output gets body 1, and one file per body. */
    rf_frame two;
    rf_frame_init(&two, RF_KJ_COUNT);
    test_tmp_path(path, sizeof path, "solve_two.bvh");
    test_tmp_path(p1, sizeof p1, "solve_two.body1.bvh");
    test_tmp_path(p2, sizeof p2, "solve_two.body2.bvh");
    rf_write_options_init(&opt);
    opt.rig = "mixamo";
    opt.space_camera = 1; /* the sensor's frame: body 2 a metre to its left */
    REQUIRE(rf_writer_open(&w, path, RF_FMT_BVH, &take.meta, &opt) == 0);
    for (size_t i = 0; i < take.count; i++) {
        rf_frame_copy(&two, &take.frames[i]);
        rf_body *b = rf_frame_add_body(&two, 9);
        memcpy(b->joints, take.frames[i].bodies[0].joints, RF_KJ_COUNT * sizeof(rf_joint));
        for (int k = 0; k < RF_KJ_COUNT; k++)
            b->joints[k].pos.x += 1.0f; /* a metre to the sensor's left */
        REQUIRE(rf_writer_write(w, &two) == 0);
    }
    REQUIRE(rf_writer_close(w) == 0);
    rf_bvh main_doc, b1, b2;
    REQUIRE(rf_bvh_read_file(&main_doc, path) == 0);
    REQUIRE(rf_bvh_read_file(&b1, p1) == 0);
    REQUIRE(rf_bvh_read_file(&b2, p2) == 0);
    CHECK(strcmp(b2.joints[0].name, "mixamorig:Hips") == 0);
    CHECK(main_doc.frame_count == N_SAMPLES);
    CHECK(b2.frame_count == N_SAMPLES);
    CHECK(memcmp(main_doc.motion, b1.motion, b1.frame_count * b1.channel_count * 4) == 0);
    /* Centimetres by default; body 2 is a metre further to -X in the
     * export frame (the half turn maps the sensor's left to -X). */
    CHECK_NEAR(b2.motion[0] - b1.motion[0], -100.0, 1e-3);
    rf_bvh_dispose(&main_doc);
    rf_bvh_dispose(&b1);
    rf_bvh_dispose(&b2);
    remove(path);
    remove(p1);
    remove(p2);
    rf_frame_dispose(&two);

    /* Options that cannot work fail at open or close, leaving nothing. */
    opt.rig = "robot";
    CHECK(rf_writer_open(&w, path, RF_FMT_BVH, &take.meta, &opt) == RF_EINVAL);
    opt.rig = NULL;
    opt.channel_order = "XXY";
    REQUIRE(rf_writer_open(&w, path, RF_FMT_BVH, &take.meta, &opt) == 0);
    REQUIRE(rf_writer_write(w, &take.frames[0]) == 0);
    CHECK(rf_writer_close(w) == RF_EINVAL);
    CHECK(access(path, F_OK) != 0);
    rf_take_dispose(&take);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_rigs);
    RUN(test_rest_robust);
    RUN(test_fit);
    RUN(test_hold_and_flag);
    RUN(test_twist_free);
    RUN(test_sensor_twist);
    RUN(test_mirror);
    RUN(test_hand_curls);
    RUN(test_preset);
    RUN(test_calibration_file);
    RUN(test_calibrated_path);
    RUN(test_sample);
    RUN(test_bvh_writer);
    return TEST_EXIT();
}
