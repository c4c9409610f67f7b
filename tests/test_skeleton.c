/*
 * test_skeleton.c - the rig tables, their correspondence, the T-pose, FK,
 * refitting and custom rigs.
 *
 * Also a helper for tests/it_bvh_blender.sh: `test_skeleton --bvh-fk BVH
 * OUT SCALE` writes our own FK (rf_bvh_fk) of every frame of a BVH file in
 * the dump format of tests/blender_fk.py (positions times SCALE).
 */
#include "test.h"

#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/skeleton.h"

static const char *const rig_names[3] = {"kinect", "mecanim", "mixamo"};

static void test_tables(void)
{
    for (int r = 0; r < 3; r++) {
        rf_rig rig;
        REQUIRE(rf_rig_init(&rig, rig_names[r]) == 0);
        CHECK(strcmp(rig.name, rig_names[r]) == 0);
        CHECK(rig.kinect == 1);
        CHECK(rig.count > 25);
        CHECK(rig.count <= RF_MAX_JOINTS);
        CHECK(rig.bones[0].parent == -1);
        CHECK(rig.bones[0].joint == RF_KJ_SPINE_BASE);
        for (size_t i = 1; i < rig.count; i++) {
            const rf_rig_bone *b = &rig.bones[i];
            CHECK(b->parent >= 0);
            CHECK(b->parent < (int)i);
            CHECK(!rig.bones[b->parent].end_site);
            CHECK(rf_rig_find(&rig, b->name) == (int)i);
            /* A bone with a tail is driven by its tail's orientation, but
             * the kinect rig's extra bones carry none (test_kinect_rig). */
            if (!b->end_site && b->parent >= 0 && b->tail >= 0 && (r != 0 || b->joint >= 0))
                CHECK(b->orient == b->tail);
        }
        /* Every non-leaf bone ends in something: a child or an End Site. */
        for (size_t i = 0; i < rig.count; i++) {
            int kids = 0;
            for (size_t k = 0; k < rig.count; k++)
                kids += rig.bones[k].parent == (int)i;
            CHECK(rig.bones[i].end_site ? kids == 0 : kids > 0);
        }
    }
    CHECK(rf_rig_init(&(rf_rig){0}, "robot") == RF_EINVAL);
    CHECK(rf_rig_is_builtin("mixamo"));
    CHECK(!rf_rig_is_builtin("custom"));
}

/*
 * The kinect rig: each of the 25 Kinect joints is a bone of that name at
 * that place, under its Kinect parent, directly or through one of the four
 * extra bones: ClavicleLeft/Right (SpineShoulder to the shoulder) and
 * ThumbBaseLeft/Right (the hand to the thumb), zero-length from their
 * parent, on no Kinect joint, pointing at the joint below them.
 */
static void test_kinect_rig(void)
{
    static const struct {
        const char *name;
        int parent, child;
    } extra[] = {
        {"ClavicleLeft", RF_KJ_SPINE_SHOULDER, RF_KJ_SHOULDER_LEFT},
        {"ClavicleRight", RF_KJ_SPINE_SHOULDER, RF_KJ_SHOULDER_RIGHT},
        {"ThumbBaseLeft", RF_KJ_HAND_LEFT, RF_KJ_THUMB_LEFT},
        {"ThumbBaseRight", RF_KJ_HAND_RIGHT, RF_KJ_THUMB_RIGHT},
    };
    rf_rig rig;
    rf_vec3 p[RF_MAX_JOINTS], tpl[RF_KJ_COUNT];
    REQUIRE(rf_rig_init(&rig, "kinect") == 0);
    rf_rig_rest_positions(&rig, p);
    rf_rig_template_joints(tpl);
    CHECK(strcmp(rig.bones[0].name, "SpineBase") == 0);
    size_t joints = 0, extras = 0;
    for (size_t i = 0; i < rig.count; i++) {
        joints += !rig.bones[i].end_site && rig.bones[i].joint >= 0;
        extras += !rig.bones[i].end_site && rig.bones[i].joint < 0;
    }
    CHECK(joints == RF_KJ_COUNT);
    CHECK(extras == 4);
    for (size_t e = 0; e < 4; e++) {
        int b = rf_rig_find(&rig, extra[e].name);
        REQUIRE(b > 0);
        const rf_rig_bone *x = &rig.bones[b];
        CHECK(x->joint == -1);
        CHECK(x->orient == -1); /* the reflecta-2015 path holds it at its parent */
        CHECK(x->tail == extra[e].child);
        CHECK(!x->end_site);
        CHECK(!x->finger);
        CHECK(x->parent == rf_rig_bone_for_joint(&rig, extra[e].parent));
        CHECK(rf_vec3_length(x->offset) == 0.0f);
        CHECK(rf_vec3_distance(p[b], tpl[extra[e].parent]) < 1e-6f);
        CHECK(rig.bones[rf_rig_bone_for_joint(&rig, extra[e].child)].parent == b);
    }
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        int b = rf_rig_bone_for_joint(&rig, k);
        REQUIRE(b >= 0);
        CHECK(strcmp(rig.bones[b].name, rf_kinect_joint_name(k)) == 0);
        CHECK(rf_rig_find(&rig, rf_kinect_joint_name(k)) == b);
        CHECK(rf_vec3_distance(p[b], tpl[k]) < 1e-6f);
        /* Kinect's hierarchy, through an extra bone where there is one. */
        int kp = rf_kinect_joint_parent(k), bp = rig.bones[b].parent;
        if (kp < 0) {
            CHECK(bp == -1);
        } else {
            REQUIRE(bp >= 0);
            if (rig.bones[bp].joint < 0)
                bp = rig.bones[bp].parent;
            CHECK(bp == rf_rig_bone_for_joint(&rig, kp));
        }
        /* Leaves and only leaves carry an End Site. */
        int has_end = 0;
        for (size_t i = 0; i < rig.count; i++)
            has_end |= rig.bones[i].end_site && rig.bones[i].parent == b;
        CHECK(has_end == rf_kinect_joint_is_leaf(k));
    }
    /* Only the shoulders and the thumbs hang off an extra bone. */
    for (size_t i = 0; i < rig.count; i++) {
        int pj = rig.bones[i].parent >= 0 ? rig.bones[rig.bones[i].parent].joint : 0;
        int k = rig.bones[i].joint;
        if (pj < 0)
            CHECK(k == RF_KJ_SHOULDER_LEFT || k == RF_KJ_SHOULDER_RIGHT || k == RF_KJ_THUMB_LEFT ||
                  k == RF_KJ_THUMB_RIGHT);
    }
}

static void test_mecanim_mixamo_names(void)
{
    rf_rig me, mx;
    REQUIRE(rf_rig_init(&me, "mecanim") == 0);
    REQUIRE(rf_rig_init(&mx, "mixamo") == 0);
    for (size_t i = 0; i < me.count; i++)
        if (!me.bones[i].end_site)
            CHECK(rf_mecanim_bone_index(me.bones[i].name) >= 0);
    /* The bones Unity's Humanoid requires, and all 30 finger bones. */
    static const char *const required[] = {
        "Hips",          "Spine",         "Head",          "LeftUpperLeg", "RightUpperLeg",
        "LeftLowerLeg",  "RightLowerLeg", "LeftFoot",      "RightFoot",    "LeftUpperArm",
        "RightUpperArm", "LeftLowerArm",  "RightLowerArm", "LeftHand",     "RightHand"};
    for (size_t i = 0; i < sizeof required / sizeof required[0]; i++)
        CHECK(rf_rig_find(&me, required[i]) >= 0);
    for (int i = 24; i <= 53; i++)
        CHECK(rf_rig_find(&me, rf_mecanim_bone_name(i)) >= 0);
    CHECK(rf_mecanim_bone_index("Hips") == 0);
    CHECK(rf_mecanim_bone_index("LeftLittleDistal") == 38);
    CHECK(rf_mecanim_bone_index("RightLittleDistal") == 53);
    CHECK(rf_mecanim_bone_index("UpperChest") == 54);
    CHECK(rf_mecanim_bone_name(55) == NULL);
    CHECK(rf_mecanim_bone_index("Tail") == -1);
    for (size_t i = 0; i < mx.count; i++)
        CHECK(strncmp(mx.bones[i].name, "mixamorig:", 10) == 0);
    static const char *const mixamo[] = {
        "mixamorig:Hips",           "mixamorig:Spine",          "mixamorig:Spine1",
        "mixamorig:Spine2",         "mixamorig:Neck",           "mixamorig:Head",
        "mixamorig:HeadTop_End",    "mixamorig:LeftShoulder",   "mixamorig:LeftArm",
        "mixamorig:LeftForeArm",    "mixamorig:LeftHand",       "mixamorig:LeftHandThumb1",
        "mixamorig:LeftHandIndex3", "mixamorig:LeftHandPinky4", "mixamorig:RightHandMiddle2",
        "mixamorig:LeftUpLeg",      "mixamorig:LeftLeg",        "mixamorig:RightFoot",
        "mixamorig:RightToeBase",   "mixamorig:RightToe_End"};
    for (size_t i = 0; i < sizeof mixamo / sizeof mixamo[0]; i++)
        CHECK(rf_rig_find(&mx, mixamo[i]) >= 0);
    CHECK(mx.bones[rf_rig_find(&mx, "mixamorig:HeadTop_End")].end_site);
    CHECK(mx.bones[rf_rig_find(&mx, "mixamorig:LeftHandPinky4")].end_site);
}

/* The same Kinect joint names the same place in every rig. */
static void test_correspondence(void)
{
    static const struct {
        int joint;
        const char *mecanim, *mixamo;
    } map[] = {
        {RF_KJ_SPINE_BASE, "Hips", "mixamorig:Hips"},
        {RF_KJ_SPINE_MID, "Chest", "mixamorig:Spine1"},
        {RF_KJ_SPINE_SHOULDER, "Neck", "mixamorig:Neck"},
        {RF_KJ_NECK, "Head", "mixamorig:Head"},
        {RF_KJ_SHOULDER_LEFT, "LeftUpperArm", "mixamorig:LeftArm"},
        {RF_KJ_ELBOW_LEFT, "LeftLowerArm", "mixamorig:LeftForeArm"},
        {RF_KJ_WRIST_RIGHT, "RightHand", "mixamorig:RightHand"},
        {RF_KJ_HAND_RIGHT, "RightMiddleProximal", "mixamorig:RightHandMiddle1"},
        {RF_KJ_HIP_LEFT, "LeftUpperLeg", "mixamorig:LeftUpLeg"},
        {RF_KJ_KNEE_RIGHT, "RightLowerLeg", "mixamorig:RightLeg"},
        {RF_KJ_ANKLE_LEFT, "LeftFoot", "mixamorig:LeftFoot"},
        {RF_KJ_FOOT_RIGHT, "RightToes", "mixamorig:RightToeBase"},
    };
    rf_rig ki, me, mx;
    REQUIRE(rf_rig_init(&ki, "kinect") == 0);
    REQUIRE(rf_rig_init(&me, "mecanim") == 0);
    REQUIRE(rf_rig_init(&mx, "mixamo") == 0);
    rf_vec3 pk[RF_MAX_JOINTS], pe[RF_MAX_JOINTS], px[RF_MAX_JOINTS];
    rf_rig_rest_positions(&ki, pk);
    rf_rig_rest_positions(&me, pe);
    rf_rig_rest_positions(&mx, px);
    for (size_t i = 0; i < sizeof map / sizeof map[0]; i++) {
        int a = rf_rig_bone_for_joint(&ki, map[i].joint);
        int b = rf_rig_bone_for_joint(&me, map[i].joint);
        int c = rf_rig_bone_for_joint(&mx, map[i].joint);
        REQUIRE(a >= 0);
        REQUIRE(b >= 0);
        REQUIRE(c >= 0);
        CHECK(strcmp(me.bones[b].name, map[i].mecanim) == 0);
        CHECK(strcmp(mx.bones[c].name, map[i].mixamo) == 0);
        CHECK(rf_vec3_distance(pk[a], pe[b]) < 1e-6f);
        CHECK(rf_vec3_distance(pk[a], px[c]) < 1e-6f);
    }
    /* Mecanim names the bone a Kinect orientation drives, as in REFERENCE
     * 1.3 (unmirrored): ElbowLeft's orientation drives LeftUpperArm. */
    CHECK(me.bones[rf_rig_find(&me, "LeftUpperArm")].orient == RF_KJ_ELBOW_LEFT);
    CHECK(me.bones[rf_rig_find(&me, "LeftLowerLeg")].orient == RF_KJ_ANKLE_LEFT);
    CHECK(me.bones[rf_rig_find(&me, "Chest")].orient == RF_KJ_SPINE_SHOULDER);
    CHECK(me.bones[rf_rig_find(&me, "RightShoulder")].orient == RF_KJ_SHOULDER_RIGHT);
    for (int k = 0; k < RF_KJ_COUNT; k++)
        CHECK(rf_kinect_joint_mirror(rf_kinect_joint_mirror(k)) == k);
    CHECK(rf_kinect_joint_mirror(RF_KJ_THUMB_LEFT) == RF_KJ_THUMB_RIGHT);
    CHECK(rf_kinect_joint_mirror(RF_KJ_HEAD) == RF_KJ_HEAD);
    CHECK(rf_kinect_joint_mirror(25) == -1);
}

static void test_tpose(void)
{
    for (int r = 0; r < 3; r++) {
        rf_rig rig;
        rf_vec3 p[RF_MAX_JOINTS], tpl[RF_KJ_COUNT];
        REQUIRE(rf_rig_init(&rig, rig_names[r]) == 0);
        rf_rig_rest_positions(&rig, p);
        rf_rig_template_joints(tpl);
        for (int k = 0; k < RF_KJ_COUNT; k++) {
            int b = rf_rig_bone_for_joint(&rig, k);
            if (b >= 0)
                CHECK(rf_vec3_distance(p[b], tpl[k]) < 1e-6f);
        }
        /* Left at +X, arms level, legs straight down, feet forward. */
        CHECK(tpl[RF_KJ_HAND_LEFT].x > 0.5f);
        CHECK(tpl[RF_KJ_HAND_RIGHT].x < -0.5f);
        CHECK_NEAR(tpl[RF_KJ_WRIST_LEFT].y, tpl[RF_KJ_SHOULDER_LEFT].y, 1e-6);
        CHECK_NEAR(tpl[RF_KJ_ANKLE_LEFT].x, tpl[RF_KJ_HIP_LEFT].x, 1e-6);
        CHECK(tpl[RF_KJ_FOOT_LEFT].z > 0.05f);
        CHECK(tpl[RF_KJ_THUMB_RIGHT].z > 0.01f);
        CHECK(tpl[RF_KJ_HEAD].y > tpl[RF_KJ_NECK].y);
        CHECK(tpl[RF_KJ_NECK].y > 0.5f);
        /* Left and right are mirror images. */
        for (size_t i = 0; i < rig.count; i++) {
            const char *at = strstr(rig.bones[i].name, "Left");
            if (!at)
                continue;
            char other[64];
            snprintf(other, sizeof other, "%.*sRight%s", (int)(at - rig.bones[i].name),
                     rig.bones[i].name, at + 4);
            int j = rf_rig_find(&rig, other);
            REQUIRE(j >= 0);
            CHECK_NEAR(p[i].x, -p[j].x, 1e-6);
            CHECK_NEAR(p[i].y, p[j].y, 1e-6);
            CHECK_NEAR(p[i].z, p[j].z, 1e-6);
            CHECK(rig.bones[i].side == RF_LEFT);
            CHECK(rig.bones[j].side == RF_RIGHT);
            CHECK(rig.bones[i].finger == rig.bones[j].finger);
        }
    }
}

static void test_fk(void)
{
    rf_rig rig;
    rf_pose pose;
    rf_vec3 rest[RF_MAX_JOINTS], p[RF_MAX_JOINTS];
    rf_quat w[RF_MAX_JOINTS];
    REQUIRE(rf_rig_init(&rig, "kinect") == 0);
    rf_rig_rest_positions(&rig, rest);
    rf_pose_rest(&pose);
    rf_rig_fk(&rig, &pose, p, w);
    for (size_t i = 0; i < rig.count; i++) {
        CHECK(rf_vec3_distance(p[i], rest[i]) < 1e-6f);
        CHECK(rf_quat_angle(w[i]) < 1e-6f);
    }
    /* Raise the left upper arm 90 degrees about +Z: the elbow goes up. */
    int sh = rf_rig_find(&rig, "ShoulderLeft"), el = rf_rig_find(&rig, "ElbowLeft");
    int wr = rf_rig_find(&rig, "WristLeft");
    pose.local[sh] = rf_quat_from_axis_angle(rf_vec3_make(0, 0, 1), (float)(RF_PI / 2));
    pose.root = rf_vec3_make(1, 2, 3);
    rf_rig_fk(&rig, &pose, p, w);
    float upper = rf_vec3_length(rig.bones[el].offset);
    CHECK_NEAR(p[el].x, p[sh].x, 1e-5);
    CHECK_NEAR(p[el].y, p[sh].y + upper, 1e-5);
    CHECK_NEAR(p[0].x, 1.0, 1e-6);
    CHECK_NEAR(p[wr].y - p[el].y, rf_vec3_length(rig.bones[wr].offset), 1e-5);
    /* Turning the root turns everything about it. */
    rf_pose_rest(&pose);
    pose.local[0] = rf_quat_from_axis_angle(rf_vec3_make(0, 1, 0), (float)RF_PI);
    rf_rig_fk(&rig, &pose, p, NULL);
    for (size_t i = 0; i < rig.count; i++) {
        CHECK_NEAR(p[i].x, -rest[i].x, 1e-5);
        CHECK_NEAR(p[i].z, -rest[i].z, 1e-5);
    }
}

static void test_fit(void)
{
    rf_vec3 tpl[RF_KJ_COUNT], big[RF_KJ_COUNT], p[RF_MAX_JOINTS];
    rf_rig_template_joints(tpl);
    for (int k = 0; k < RF_KJ_COUNT; k++)
        big[k] = rf_vec3_scale(tpl[k], 1.2f);
    for (int r = 0; r < 3; r++) {
        rf_rig rig, small;
        REQUIRE(rf_rig_init(&rig, rig_names[r]) == 0);
        small = rig;
        REQUIRE(rf_rig_fit(&rig, big, 1.2f) == 0);
        rf_rig_rest_positions(&rig, p);
        for (int k = 0; k < RF_KJ_COUNT; k++) {
            int b = rf_rig_bone_for_joint(&rig, k);
            if (b >= 0)
                CHECK(rf_vec3_distance(p[b], big[k]) < 1e-5f);
        }
        /* Scaling the performer scales every offset, fingers included. */
        for (size_t i = 1; i < rig.count; i++)
            CHECK_NEAR(rf_vec3_length(rig.bones[i].offset),
                       1.2 * rf_vec3_length(small.bones[i].offset), 1e-5);
    }
}

static void test_from_meta(void)
{
    rf_take_meta m;
    rf_rig rig;
    memset(&m, 0, sizeof m);
    m.joint_set = RF_JOINTS_CUSTOM;
    m.joint_count = 5;
    /* hips > {spine > spine_End, leg}; the leg has no End Site. Listed with
     * a child before its parent to exercise the ordering. */
    const char *names[5] = {"leg", "hips", "spine", "spine_End", "x"};
    int parents[5] = {1, -1, 1, 2, 2};
    for (int i = 0; i < 5; i++) {
        strcpy(m.joint_names[i], names[i]);
        m.joint_parents[i] = (int16_t)parents[i];
        m.joint_offsets[i] = rf_vec3_make(0, (float)i * 0.1f, 0);
    }
    strcpy(m.joint_names[4], "arm");
    REQUIRE(rf_rig_from_meta(&rig, &m) == 0);
    CHECK(rig.kinect == 0);
    CHECK(strcmp(rig.bones[0].name, "hips") == 0);
    int spine = rf_rig_find(&rig, "spine"), end = rf_rig_find(&rig, "spine_End");
    int leg = rf_rig_find(&rig, "leg"), leg_end = rf_rig_find(&rig, "leg_End");
    REQUIRE(spine > 0);
    REQUIRE(end > 0);
    REQUIRE(leg > 0);
    REQUIRE(leg_end > 0);
    CHECK(rig.bones[end].end_site);
    CHECK(rig.bones[end].parent == spine);
    CHECK(rig.bones[leg_end].end_site);
    CHECK(rig.bones[leg_end].parent == leg);
    CHECK(rig.bones[spine].tail == -1); /* two children: spine_End and arm */
    CHECK(rig.bones[leg].joint == 0);
    CHECK(rig.bones[leg].tail == -1);
    CHECK(rig.bones[0].tail == -1); /* hips has two children */
    CHECK(rig.count == 7);
    CHECK(rf_rig_fit(&rig, NULL, 1.0f) == RF_EINVAL);
}

/* ---- the FK helper for the Blender test ---- */

static int bvh_fk_dump(const char *in, const char *out, double scale)
{
    rf_bvh bvh;
    if (rf_bvh_read_file(&bvh, in) < 0) {
        char buf[1024];
        fprintf(stderr, "%s\n", rf_error_format(buf, sizeof buf));
        return 1;
    }
    FILE *fp = fopen(out, "w");
    rf_vec3 *pos = malloc(bvh.joint_count * sizeof *pos);
    rf_quat *rot = malloc(bvh.joint_count * sizeof *rot);
    if (!fp || !pos || !rot)
        return 1;
    size_t bones = 0;
    for (size_t j = 0; j < bvh.joint_count; j++)
        bones += !bvh.joints[j].is_end_site;
    fprintf(fp, "frames %zu bones %zu\n", bvh.frame_count, bones);
    for (size_t j = 0, k = 0; j < bvh.joint_count; j++)
        if (!bvh.joints[j].is_end_site)
            fprintf(fp, "%s%s", k++ ? " " : "", bvh.joints[j].name);
    fprintf(fp, "\n");
    for (size_t f = 0; f < bvh.frame_count; f++) {
        rf_bvh_fk(&bvh, f, pos, rot);
        fprintf(fp, "%zu", f);
        for (size_t j = 0; j < bvh.joint_count; j++)
            if (!bvh.joints[j].is_end_site)
                fprintf(fp, " %.7f %.7f %.7f", (double)pos[j].x * scale, (double)pos[j].y * scale,
                        (double)pos[j].z * scale);
        fprintf(fp, "\n");
    }
    free(pos);
    free(rot);
    rf_bvh_dispose(&bvh);
    return fclose(fp) == 0 ? 0 : 1;
}

int main(int argc, char **argv)
{
    if (argc == 5 && strcmp(argv[1], "--bvh-fk") == 0)
        return bvh_fk_dump(argv[2], argv[3], atof(argv[4]));
    TEST_ARGS(argc, argv);
    RUN(test_tables);
    RUN(test_kinect_rig);
    RUN(test_mecanim_mixamo_names);
    RUN(test_correspondence);
    RUN(test_tpose);
    RUN(test_fk);
    RUN(test_fit);
    RUN(test_from_meta);
    return TEST_EXIT();
}
