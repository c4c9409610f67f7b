/*
 * skeleton.c - the built-in rigs (Kinect v2, Unity Mecanim, Mixamo) as
 * data, fitting them to a performer, and forward kinematics.
 *
 * Each rig is written once for the centre and the left side; the right
 * side is its mirror image (x negated, "Left" renamed "Right", Kinect
 * joints swapped). Bone origins are not stored as numbers but as rules on
 * the performer's rest joints (a joint, a point between two joints, or an
 * offset from the parent), so one table serves every performer: rf_rig_fit
 * evaluates the rules, rf_rig_init evaluates them on the default performer.
 */
#include "reflecta/skeleton.h"

#include <stdio.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

/* ---- the default performer ---- */

/* Kinect joints of a ~1.75 m adult in the T-pose, export frame (left +X,
 * facing +Z), SpineBase at the origin. Left side only; the right mirrors. */
static const struct {
    int joint;
    float x, y, z;
} template_left[] = {
    {RF_KJ_SPINE_BASE, 0.0f, 0.0f, 0.0f},      {RF_KJ_SPINE_MID, 0.0f, 0.30f, 0.0f},
    {RF_KJ_SPINE_SHOULDER, 0.0f, 0.52f, 0.0f}, {RF_KJ_NECK, 0.0f, 0.595f, 0.0f},
    {RF_KJ_HEAD, 0.0f, 0.73f, 0.0f},           {RF_KJ_SHOULDER_LEFT, 0.175f, 0.48f, 0.0f},
    {RF_KJ_ELBOW_LEFT, 0.415f, 0.48f, 0.0f},   {RF_KJ_WRIST_LEFT, 0.64f, 0.48f, 0.0f},
    {RF_KJ_HAND_LEFT, 0.70f, 0.48f, 0.0f},     {RF_KJ_HAND_TIP_LEFT, 0.78f, 0.48f, 0.0f},
    {RF_KJ_THUMB_LEFT, 0.73f, 0.48f, 0.04f},   {RF_KJ_HIP_LEFT, 0.085f, -0.05f, 0.0f},
    {RF_KJ_KNEE_LEFT, 0.085f, -0.38f, 0.0f},   {RF_KJ_ANKLE_LEFT, 0.085f, -0.73f, 0.0f},
    {RF_KJ_FOOT_LEFT, 0.085f, -0.76f, 0.10f},
};

void rf_rig_template_joints(rf_vec3 rest[RF_KJ_COUNT])
{
    for (size_t i = 0; i < sizeof template_left / sizeof template_left[0]; i++) {
        int j = template_left[i].joint, m = rf_kinect_joint_mirror(j);
        rest[j] = rf_vec3_make(template_left[i].x, template_left[i].y, template_left[i].z);
        rest[m] = rf_vec3_make(-template_left[i].x, template_left[i].y, template_left[i].z);
    }
}

/* ---- rig tables ---- */

#define NO -1

enum { GROUP_CENTRE = 0, GROUP_ARM = 1, GROUP_LEG = 2 };

/* One bone of a table, written for the centre or the left side. */
typedef struct {
    const char *name;
    const char *parent; /* NULL for the root */
    int joint, tail, orient;
    int origin_a, origin_b;
    float origin_t;
    float ox, oy, oz; /* origin offset, default performer, metres */
    int twist_a, twist_b;
    float tx, ty, tz, twist_share;
    int end_site, finger, phalanx;
} bone_def;

#define SB  RF_KJ_SPINE_BASE
#define SM  RF_KJ_SPINE_MID
#define SS  RF_KJ_SPINE_SHOULDER
#define NK  RF_KJ_NECK
#define HD  RF_KJ_HEAD
#define SL  RF_KJ_SHOULDER_LEFT
#define SR  RF_KJ_SHOULDER_RIGHT
#define EL  RF_KJ_ELBOW_LEFT
#define WL  RF_KJ_WRIST_LEFT
#define HL  RF_KJ_HAND_LEFT
#define TL  RF_KJ_HAND_TIP_LEFT
#define THL RF_KJ_THUMB_LEFT
#define HPL RF_KJ_HIP_LEFT
#define KL  RF_KJ_KNEE_LEFT
#define AL  RF_KJ_ANKLE_LEFT
#define FL  RF_KJ_FOOT_LEFT

/* A bone at a joint, pointing at tail, driven by orient (2015 path). */
#define AT(j)   j, j, 0.0f, 0.0f, 0.0f, 0.0f
#define NOTWIST NO, NO, 0.0f, 0.0f, 0.0f, 0.0f
#define END_AT(name, parent, a, b, t, x, y, z)                                                     \
    {                                                                                              \
        name, parent, NO, NO, NO, a, b, t, x, y, z, NOTWIST, 1, 0, 0                               \
    }
#define END_OFS(name, parent, x, y, z)                                                             \
    {                                                                                              \
        name, parent, NO, NO, NO, NO, NO, 0.0f, x, y, z, NOTWIST, 1, 0, 0                          \
    }

/* The elbow and knee hinges, the forearm roll from the thumb, the torso
 * turn from the shoulder line. */
#define TW_ELBOW        EL, WL, 0.0f, 0.0f, 1.0f, 1.0f
#define TW_FOREARM      WL, THL, 0.0f, 0.0f, 1.0f, 1.0f
#define TW_HAND         HL, THL, 0.0f, 0.0f, 1.0f, 1.0f
#define TW_KNEE         KL, AL, 0.0f, 0.0f, -1.0f, 1.0f
#define TW_SHIN         AL, FL, 0.0f, 0.0f, 1.0f, 1.0f
#define TW_TORSO(share) SR, SL, 1.0f, 0.0f, 0.0f, share

static const bone_def kinect_centre[] = {
    {"SpineBase", NULL, SB, SM, SB, AT(SB), NOTWIST, 0, 0, 0},
    {"SpineMid", "SpineBase", SM, SS, SS, AT(SM), TW_TORSO(0.5f), 0, 0, 0},
    {"SpineShoulder", "SpineMid", SS, NK, NK, AT(SS), NOTWIST, 0, 0, 0},
    {"Neck", "SpineShoulder", NK, HD, HD, AT(NK), NOTWIST, 0, 0, 0},
    {"Head", "Neck", HD, NO, NO, AT(HD), NOTWIST, 0, 0, 0},
    END_OFS("Head_End", "Head", 0.0f, 0.10f, 0.0f),
};

/* ClavicleLeft and ThumbBaseLeft: zero-length bones at SpineShoulder and at
 * HandLeft, pointing at the shoulder and at the thumb, so that a shrug or
 * an opening thumb can be followed (Kinect's hierarchy hangs the neck and
 * both shoulders off one bone, and the tip and the thumb off the hand).
 * They carry no Kinect orientation: the reflecta-2015 path keeps them at
 * their parent's rotation. */
static const bone_def kinect_arm[] = {
    {"ClavicleLeft", "SpineShoulder", NO, SL, NO, SS, SS, 0.0f, 0.0f, 0.0f, 0.0f, NOTWIST, 0, 0, 0},
    {"ShoulderLeft", "ClavicleLeft", SL, EL, EL, AT(SL), TW_ELBOW, 0, 0, 0},
    {"ElbowLeft", "ShoulderLeft", EL, WL, WL, AT(EL), TW_FOREARM, 0, 0, 0},
    {"WristLeft", "ElbowLeft", WL, HL, HL, AT(WL), TW_HAND, 0, 0, 0},
    {"HandLeft", "WristLeft", HL, TL, TL, AT(HL), NOTWIST, 0, 0, 0},
    {"HandTipLeft", "HandLeft", TL, NO, NO, AT(TL), NOTWIST, 0, 0, 0},
    END_OFS("HandTipLeft_End", "HandTipLeft", 0.02f, 0.0f, 0.0f),
    {"ThumbBaseLeft", "HandLeft", NO, THL, NO, HL, HL, 0.0f, 0.0f, 0.0f, 0.0f, NOTWIST, 0, 0, 0},
    {"ThumbLeft", "ThumbBaseLeft", THL, NO, NO, AT(THL), NOTWIST, 0, 0, 0},
    END_OFS("ThumbLeft_End", "ThumbLeft", 0.015f, 0.0f, 0.015f),
};

static const bone_def kinect_leg[] = {
    {"HipLeft", "SpineBase", HPL, KL, KL, AT(HPL), TW_KNEE, 0, 0, 0},
    {"KneeLeft", "HipLeft", KL, AL, AL, AT(KL), TW_SHIN, 0, 0, 0},
    {"AnkleLeft", "KneeLeft", AL, FL, FL, AT(AL), NOTWIST, 0, 0, 0},
    {"FootLeft", "AnkleLeft", FL, NO, NO, AT(FL), NOTWIST, 0, 0, 0},
    END_OFS("FootLeft_End", "FootLeft", 0.0f, 0.0f, 0.05f),
};

/* A virtual bone between two joints, pointing at tail. */
#define BETWEEN(a, b, t) a, b, t, 0.0f, 0.0f, 0.0f
/* A finger bone: origin at an offset from the parent (or from a joint). */
#define FINGER(name, parent, x, y, z, f, p)                                                        \
    {                                                                                              \
        name, parent, NO, NO, NO, NO, NO, 0.0f, x, y, z, NOTWIST, 0, f, p                          \
    }
#define FINGER_AT(name, parent, j, x, y, z, f)                                                     \
    {                                                                                              \
        name, parent, NO, NO, NO, j, j, 0.0f, x, y, z, NOTWIST, 0, f, 0                            \
    }

static const bone_def mecanim_centre[] = {
    {"Hips", NULL, SB, SM, SB, AT(SB), NOTWIST, 0, 0, 0},
    {"Spine", "Hips", NO, SM, SM, BETWEEN(SB, SM, 0.25f), TW_TORSO(0.4f), 0, 0, 0},
    {"Chest", "Spine", SM, SS, SS, AT(SM), TW_TORSO(1.0f), 0, 0, 0},
    {"Neck", "Chest", SS, NK, NK, AT(SS), NOTWIST, 0, 0, 0},
    {"Head", "Neck", NK, HD, HD, AT(NK), NOTWIST, 0, 0, 0},
    END_AT("Head_End", "Head", HD, HD, 0.0f, 0.0f, 0.0f, 0.0f),
};

/* Mecanim finger names are Left<Finger><Phalanx>; built from a prefix. */
static const bone_def mecanim_arm[] = {
    {"LeftShoulder", "Chest", NO, SL, SL, BETWEEN(SS, SL, 0.2f), NOTWIST, 0, 0, 0},
    {"LeftUpperArm", "LeftShoulder", SL, EL, EL, AT(SL), TW_ELBOW, 0, 0, 0},
    {"LeftLowerArm", "LeftUpperArm", EL, WL, WL, AT(EL), TW_FOREARM, 0, 0, 0},
    {"LeftHand", "LeftLowerArm", WL, HL, HL, AT(WL), TW_HAND, 0, 0, 0},
    FINGER_AT("LeftThumbProximal", "LeftHand", WL, 0.022f, -0.012f, 0.022f, RF_FINGER_THUMB),
    FINGER("LeftThumbIntermediate", "LeftThumbProximal", 0.024f, 0.0f, 0.024f, RF_FINGER_THUMB, 1),
    FINGER("LeftThumbDistal", "LeftThumbIntermediate", 0.021f, 0.0f, 0.021f, RF_FINGER_THUMB, 2),
    END_OFS("LeftThumbDistal_End", "LeftThumbDistal", 0.017f, 0.0f, 0.017f),
    FINGER_AT("LeftIndexProximal", "LeftHand", HL, 0.004f, 0.0f, 0.022f, RF_FINGER_INDEX),
    FINGER("LeftIndexIntermediate", "LeftIndexProximal", 0.040f, 0.0f, 0.0f, RF_FINGER_INDEX, 1),
    FINGER("LeftIndexDistal", "LeftIndexIntermediate", 0.024f, 0.0f, 0.0f, RF_FINGER_INDEX, 2),
    END_OFS("LeftIndexDistal_End", "LeftIndexDistal", 0.020f, 0.0f, 0.0f),
    {"LeftMiddleProximal", "LeftHand", HL, NO, NO, AT(HL), NOTWIST, 0, RF_FINGER_MIDDLE, 0},
    FINGER("LeftMiddleIntermediate", "LeftMiddleProximal", 0.044f, 0.0f, 0.0f, RF_FINGER_MIDDLE, 1),
    FINGER("LeftMiddleDistal", "LeftMiddleIntermediate", 0.027f, 0.0f, 0.0f, RF_FINGER_MIDDLE, 2),
    END_OFS("LeftMiddleDistal_End", "LeftMiddleDistal", 0.021f, 0.0f, 0.0f),
    FINGER_AT("LeftRingProximal", "LeftHand", HL, -0.003f, 0.0f, -0.018f, RF_FINGER_RING),
    FINGER("LeftRingIntermediate", "LeftRingProximal", 0.041f, 0.0f, 0.0f, RF_FINGER_RING, 1),
    FINGER("LeftRingDistal", "LeftRingIntermediate", 0.026f, 0.0f, 0.0f, RF_FINGER_RING, 2),
    END_OFS("LeftRingDistal_End", "LeftRingDistal", 0.020f, 0.0f, 0.0f),
    FINGER_AT("LeftLittleProximal", "LeftHand", HL, -0.012f, -0.003f, -0.035f, RF_FINGER_LITTLE),
    FINGER("LeftLittleIntermediate", "LeftLittleProximal", 0.032f, 0.0f, 0.0f, RF_FINGER_LITTLE, 1),
    FINGER("LeftLittleDistal", "LeftLittleIntermediate", 0.020f, 0.0f, 0.0f, RF_FINGER_LITTLE, 2),
    END_OFS("LeftLittleDistal_End", "LeftLittleDistal", 0.018f, 0.0f, 0.0f),
};

static const bone_def mecanim_leg[] = {
    {"LeftUpperLeg", "Hips", HPL, KL, KL, AT(HPL), TW_KNEE, 0, 0, 0},
    {"LeftLowerLeg", "LeftUpperLeg", KL, AL, AL, AT(KL), TW_SHIN, 0, 0, 0},
    {"LeftFoot", "LeftLowerLeg", AL, FL, FL, AT(AL), NOTWIST, 0, 0, 0},
    {"LeftToes", "LeftFoot", FL, NO, NO, AT(FL), NOTWIST, 0, 0, 0},
    END_OFS("LeftToes_End", "LeftToes", 0.0f, 0.0f, 0.05f),
};

#define MX "mixamorig:"

static const bone_def mixamo_centre[] = {
    {MX "Hips", NULL, SB, SM, SB, AT(SB), NOTWIST, 0, 0, 0},
    {MX "Spine", MX "Hips", NO, SM, SM, BETWEEN(SB, SM, 0.3f), TW_TORSO(0.33f), 0, 0, 0},
    {MX "Spine1", MX "Spine", SM, SS, SS, AT(SM), TW_TORSO(0.5f), 0, 0, 0},
    {MX "Spine2", MX "Spine1", NO, SS, SS, BETWEEN(SM, SS, 0.5f), TW_TORSO(1.0f), 0, 0, 0},
    {MX "Neck", MX "Spine2", SS, NK, NK, AT(SS), NOTWIST, 0, 0, 0},
    {MX "Head", MX "Neck", NK, HD, HD, AT(NK), NOTWIST, 0, 0, 0},
    END_AT(MX "HeadTop_End", MX "Head", NK, HD, 1.8f, 0.0f, 0.0f, 0.0f),
};

static const bone_def mixamo_arm[] = {
    {MX "LeftShoulder", MX "Spine2", NO, SL, SL, BETWEEN(SS, SL, 0.25f), NOTWIST, 0, 0, 0},
    {MX "LeftArm", MX "LeftShoulder", SL, EL, EL, AT(SL), TW_ELBOW, 0, 0, 0},
    {MX "LeftForeArm", MX "LeftArm", EL, WL, WL, AT(EL), TW_FOREARM, 0, 0, 0},
    {MX "LeftHand", MX "LeftForeArm", WL, HL, HL, AT(WL), TW_HAND, 0, 0, 0},
    FINGER_AT(MX "LeftHandThumb1", MX "LeftHand", WL, 0.022f, -0.012f, 0.022f, RF_FINGER_THUMB),
    FINGER(MX "LeftHandThumb2", MX "LeftHandThumb1", 0.024f, 0.0f, 0.024f, RF_FINGER_THUMB, 1),
    FINGER(MX "LeftHandThumb3", MX "LeftHandThumb2", 0.021f, 0.0f, 0.021f, RF_FINGER_THUMB, 2),
    END_OFS(MX "LeftHandThumb4", MX "LeftHandThumb3", 0.017f, 0.0f, 0.017f),
    FINGER_AT(MX "LeftHandIndex1", MX "LeftHand", HL, 0.004f, 0.0f, 0.022f, RF_FINGER_INDEX),
    FINGER(MX "LeftHandIndex2", MX "LeftHandIndex1", 0.040f, 0.0f, 0.0f, RF_FINGER_INDEX, 1),
    FINGER(MX "LeftHandIndex3", MX "LeftHandIndex2", 0.024f, 0.0f, 0.0f, RF_FINGER_INDEX, 2),
    END_OFS(MX "LeftHandIndex4", MX "LeftHandIndex3", 0.020f, 0.0f, 0.0f),
    {MX "LeftHandMiddle1", MX "LeftHand", HL, NO, NO, AT(HL), NOTWIST, 0, RF_FINGER_MIDDLE, 0},
    FINGER(MX "LeftHandMiddle2", MX "LeftHandMiddle1", 0.044f, 0.0f, 0.0f, RF_FINGER_MIDDLE, 1),
    FINGER(MX "LeftHandMiddle3", MX "LeftHandMiddle2", 0.027f, 0.0f, 0.0f, RF_FINGER_MIDDLE, 2),
    END_OFS(MX "LeftHandMiddle4", MX "LeftHandMiddle3", 0.021f, 0.0f, 0.0f),
    FINGER_AT(MX "LeftHandRing1", MX "LeftHand", HL, -0.003f, 0.0f, -0.018f, RF_FINGER_RING),
    FINGER(MX "LeftHandRing2", MX "LeftHandRing1", 0.041f, 0.0f, 0.0f, RF_FINGER_RING, 1),
    FINGER(MX "LeftHandRing3", MX "LeftHandRing2", 0.026f, 0.0f, 0.0f, RF_FINGER_RING, 2),
    END_OFS(MX "LeftHandRing4", MX "LeftHandRing3", 0.020f, 0.0f, 0.0f),
    FINGER_AT(MX "LeftHandPinky1", MX "LeftHand", HL, -0.012f, -0.003f, -0.035f, RF_FINGER_LITTLE),
    FINGER(MX "LeftHandPinky2", MX "LeftHandPinky1", 0.032f, 0.0f, 0.0f, RF_FINGER_LITTLE, 1),
    FINGER(MX "LeftHandPinky3", MX "LeftHandPinky2", 0.020f, 0.0f, 0.0f, RF_FINGER_LITTLE, 2),
    END_OFS(MX "LeftHandPinky4", MX "LeftHandPinky3", 0.018f, 0.0f, 0.0f),
};

static const bone_def mixamo_leg[] = {
    {MX "LeftUpLeg", MX "Hips", HPL, KL, KL, AT(HPL), TW_KNEE, 0, 0, 0},
    {MX "LeftLeg", MX "LeftUpLeg", KL, AL, AL, AT(KL), TW_SHIN, 0, 0, 0},
    {MX "LeftFoot", MX "LeftLeg", AL, FL, FL, AT(AL), NOTWIST, 0, 0, 0},
    {MX "LeftToeBase", MX "LeftFoot", FL, NO, NO, AT(FL), NOTWIST, 0, 0, 0},
    END_OFS(MX "LeftToe_End", MX "LeftToeBase", 0.0f, 0.0f, 0.05f),
};

typedef struct {
    const char *name;
    const bone_def *group[3];
    size_t group_count[3];
} rig_def;

#define COUNT(a) (sizeof(a) / sizeof((a)[0]))

static const rig_def rig_defs[] = {
    {"kinect",
     {kinect_centre, kinect_arm, kinect_leg},
     {COUNT(kinect_centre), COUNT(kinect_arm), COUNT(kinect_leg)}},
    {"mecanim",
     {mecanim_centre, mecanim_arm, mecanim_leg},
     {COUNT(mecanim_centre), COUNT(mecanim_arm), COUNT(mecanim_leg)}},
    {"mixamo",
     {mixamo_centre, mixamo_arm, mixamo_leg},
     {COUNT(mixamo_centre), COUNT(mixamo_arm), COUNT(mixamo_leg)}},
};

/* ---- building ---- */

/* "ShoulderLeft" -> "ShoulderRight", "mixamorig:LeftArm" -> "mixamorig:RightArm". */
static void rig_mirror_name(char *out, size_t size, const char *name)
{
    const char *at = strstr(name, "Left");
    if (!at) {
        snprintf(out, size, "%s", name);
        return;
    }
    snprintf(out, size, "%.*sRight%s", (int)(at - name), name, at + 4);
}

static int16_t rig_side_joint(int joint, int right)
{
    return (int16_t)(joint < 0 ? -1 : right ? rf_kinect_joint_mirror(joint) : joint);
}

static int rig_add(rf_rig *rig, const bone_def *d, int side)
{
    int right = side == RF_RIGHT;
    float sx = right ? -1.0f : 1.0f;
    rf_rig_bone *b;
    char parent[48];
    if (rig->count >= RF_MAX_JOINTS)
        return RF_EINVAL;
    b = &rig->bones[rig->count];
    memset(b, 0, sizeof *b);
    if (right)
        rig_mirror_name(b->name, sizeof b->name, d->name);
    else
        snprintf(b->name, sizeof b->name, "%s", d->name);
    b->parent = -1;
    if (d->parent) {
        if (right)
            rig_mirror_name(parent, sizeof parent, d->parent);
        else
            snprintf(parent, sizeof parent, "%s", d->parent);
        int p = rf_rig_find(rig, parent);
        if (p < 0)
            return RF_EINVAL;
        b->parent = (int16_t)p;
    }
    b->joint = rig_side_joint(d->joint, right);
    b->tail = rig_side_joint(d->tail, right);
    b->orient = rig_side_joint(d->orient, right);
    b->origin_a = rig_side_joint(d->origin_a, right);
    b->origin_b = rig_side_joint(d->origin_b, right);
    b->origin_t = d->origin_t;
    b->origin_ofs = rf_vec3_make(sx * d->ox, d->oy, d->oz);
    b->twist_a = rig_side_joint(d->twist_a, right);
    b->twist_b = rig_side_joint(d->twist_b, right);
    /* The torso reference runs right to left on both sides; it is centred. */
    b->twist_dir = rf_vec3_make(d->tx, d->ty, d->tz);
    b->twist_share = d->twist_share;
    b->end_site = (uint8_t)d->end_site;
    b->finger = (uint8_t)d->finger;
    b->phalanx = (uint8_t)d->phalanx;
    b->side = (uint8_t)side;
    rig->count++;
    return 0;
}

int rf_rig_is_builtin(const char *name)
{
    for (size_t r = 0; name && r < COUNT(rig_defs); r++)
        if (strcmp(name, rig_defs[r].name) == 0)
            return 1;
    return 0;
}

int rf_rig_init(rf_rig *rig, const char *name)
{
    const rig_def *def = NULL;
    rf_vec3 rest[RF_KJ_COUNT];
    for (size_t r = 0; name && r < COUNT(rig_defs); r++)
        if (strcmp(name, rig_defs[r].name) == 0)
            def = &rig_defs[r];
    if (!def)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "unknown rig '%s' (kinect, mecanim, mixamo)",
                            name ? name : "(null)");
    memset(rig, 0, sizeof *rig);
    snprintf(rig->name, sizeof rig->name, "%s", def->name);
    rig->kinect = 1;
    /* centre, left arm, right arm, left leg, right leg: parents come first. */
    static const struct {
        int group, side;
    } order[] = {{GROUP_CENTRE, RF_SIDE_CENTRE},
                 {GROUP_ARM, RF_LEFT},
                 {GROUP_ARM, RF_RIGHT},
                 {GROUP_LEG, RF_LEFT},
                 {GROUP_LEG, RF_RIGHT}};
    for (size_t o = 0; o < COUNT(order); o++) {
        const bone_def *g = def->group[order[o].group];
        for (size_t i = 0; i < def->group_count[order[o].group]; i++)
            if (rig_add(rig, &g[i], order[o].side) < 0)
                return rf_error_set(RF_EINVAL, NULL, 0, 0, "rig table %s broken at %s", def->name,
                                    g[i].name);
    }
    rf_rig_template_joints(rest);
    return rf_rig_fit(rig, rest, 1.0f);
}

int rf_rig_fit(rf_rig *rig, const rf_vec3 rest[RF_KJ_COUNT], float scale)
{
    rf_vec3 pos[RF_MAX_JOINTS];
    if (!rig->kinect)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "rig %s is not built on Kinect joints",
                            rig->name);
    for (size_t i = 0; i < rig->count; i++) {
        rf_rig_bone *b = &rig->bones[i];
        rf_vec3 o;
        if (b->origin_a >= 0)
            o = rf_vec3_lerp(rest[b->origin_a], rest[b->origin_b], b->origin_t);
        else
            o = b->parent >= 0 ? pos[b->parent] : rf_vec3_make(0, 0, 0);
        pos[i] = rf_vec3_add(o, rf_vec3_scale(b->origin_ofs, scale));
        b->offset = b->parent >= 0 ? rf_vec3_sub(pos[i], pos[b->parent]) : pos[i];
    }
    return 0;
}

/* 1 when joint j of meta is a BVH End Site as rf_bvh names it: a leaf
 * called "<parent>_End". */
static int meta_is_end_site(const rf_take_meta *meta, int j, const int *children)
{
    int p = meta->joint_parents[j];
    if (p < 0 || children[j] != 0)
        return 0;
    size_t n = strlen(meta->joint_names[p]);
    return strncmp(meta->joint_names[j], meta->joint_names[p], n) == 0 &&
           strcmp(meta->joint_names[j] + n, "_End") == 0;
}

static void rig_bone_blank(rf_rig_bone *b)
{
    memset(b, 0, sizeof *b);
    b->joint = b->tail = b->orient = -1;
    b->origin_a = b->origin_b = b->twist_a = b->twist_b = -1;
    b->side = RF_SIDE_CENTRE;
}

int rf_rig_from_meta(rf_rig *rig, const rf_take_meta *meta)
{
    int order[RF_MAX_JOINTS], bone_of[RF_MAX_JOINTS];
    int children[RF_MAX_JOINTS] = {0}, only_child[RF_MAX_JOINTS];
    size_t n = rf_take_meta_order(meta, order);
    if (n == 0)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "take hierarchy has a cycle");
    for (size_t i = 0; i < meta->joint_count; i++) {
        int p = meta->joint_parents[i];
        if (p >= 0) {
            children[p]++;
            only_child[p] = (int)i;
        }
    }
    memset(rig, 0, sizeof *rig);
    snprintf(rig->name, sizeof rig->name, "custom");
    for (size_t k = 0; k < n; k++) {
        int j = order[k], p = meta->joint_parents[j];
        int end = meta_is_end_site(meta, j, children);
        int add_end = children[j] == 0 && !end;
        if (rig->count + 1 + (size_t)add_end > RF_MAX_JOINTS)
            return rf_error_set(RF_EINVAL, NULL, 0, 0,
                                "%zu joints and their End Sites exceed %d bones", meta->joint_count,
                                RF_MAX_JOINTS);
        if (p >= 0 && rig->bones[bone_of[p]].end_site)
            return rf_error_set(RF_EINVAL, NULL, 0, 0, "joint %s sits under an End Site",
                                meta->joint_names[j]);
        rf_rig_bone *b = &rig->bones[rig->count];
        rig_bone_blank(b);
        snprintf(b->name, sizeof b->name, "%s", meta->joint_names[j]);
        b->parent = (int16_t)(p >= 0 ? bone_of[p] : -1);
        b->offset = meta->joint_offsets[j];
        b->joint = (int16_t)j;
        b->end_site = (uint8_t)end;
        if (!end) {
            b->tail = (int16_t)(children[j] == 1 ? only_child[j] : -1);
            b->orient = (int16_t)j;
        }
        bone_of[j] = (int)rig->count++;
        if (add_end) {
            /* A leaf without an End Site gets a short one along its bone. */
            rf_rig_bone *e = &rig->bones[rig->count];
            rig_bone_blank(e);
            snprintf(e->name, sizeof e->name, "%.43s_End", meta->joint_names[j]);
            e->parent = (int16_t)bone_of[j];
            e->offset = rf_vec3_scale(meta->joint_offsets[j], 0.1f);
            if (rf_vec3_length(e->offset) < 1e-6f)
                e->offset = rf_vec3_make(0.0f, 0.01f, 0.0f);
            e->end_site = 1;
            rig->count++;
        }
    }
    return 0;
}

/* ---- queries and FK ---- */

int rf_rig_find(const rf_rig *rig, const char *name)
{
    for (size_t i = 0; i < rig->count; i++)
        if (strcmp(rig->bones[i].name, name) == 0)
            return (int)i;
    return -1;
}

int rf_rig_bone_for_joint(const rf_rig *rig, int joint)
{
    for (size_t i = 0; joint >= 0 && i < rig->count; i++)
        if (rig->bones[i].joint == joint && !rig->bones[i].end_site)
            return (int)i;
    return -1;
}

void rf_pose_rest(rf_pose *pose)
{
    pose->root = rf_vec3_make(0, 0, 0);
    for (size_t i = 0; i < RF_MAX_JOINTS; i++) {
        pose->local[i] = rf_quat_identity();
        pose->flags[i] = 0;
    }
}

void rf_rig_fk(const rf_rig *rig, const rf_pose *pose, rf_vec3 *world_pos, rf_quat *world_rot)
{
    rf_quat rot[RF_MAX_JOINTS];
    for (size_t i = 0; i < rig->count && i < RF_MAX_JOINTS; i++) {
        const rf_rig_bone *b = &rig->bones[i];
        if (b->parent < 0) {
            world_pos[i] = rf_vec3_add(pose->root, b->offset);
            rot[i] = pose->local[i];
        } else {
            world_pos[i] =
                rf_vec3_add(world_pos[b->parent], rf_quat_rotate(rot[b->parent], b->offset));
            rot[i] = rf_quat_normalize(rf_quat_mul(rot[b->parent], pose->local[i]));
        }
        if (world_rot)
            world_rot[i] = rot[i];
    }
}

void rf_rig_rest_positions(const rf_rig *rig, rf_vec3 *world_pos)
{
    for (size_t i = 0; i < rig->count; i++) {
        const rf_rig_bone *b = &rig->bones[i];
        world_pos[i] = b->parent < 0 ? b->offset : rf_vec3_add(world_pos[b->parent], b->offset);
    }
}

/* ---- Unity HumanBodyBones ---- */

static const char *const mecanim_names[55] = {
    "Hips",
    "LeftUpperLeg",
    "RightUpperLeg",
    "LeftLowerLeg",
    "RightLowerLeg",
    "LeftFoot",
    "RightFoot",
    "Spine",
    "Chest",
    "Neck",
    "Head",
    "LeftShoulder",
    "RightShoulder",
    "LeftUpperArm",
    "RightUpperArm",
    "LeftLowerArm",
    "RightLowerArm",
    "LeftHand",
    "RightHand",
    "LeftToes",
    "RightToes",
    "LeftEye",
    "RightEye",
    "Jaw",
    "LeftThumbProximal",
    "LeftThumbIntermediate",
    "LeftThumbDistal",
    "LeftIndexProximal",
    "LeftIndexIntermediate",
    "LeftIndexDistal",
    "LeftMiddleProximal",
    "LeftMiddleIntermediate",
    "LeftMiddleDistal",
    "LeftRingProximal",
    "LeftRingIntermediate",
    "LeftRingDistal",
    "LeftLittleProximal",
    "LeftLittleIntermediate",
    "LeftLittleDistal",
    "RightThumbProximal",
    "RightThumbIntermediate",
    "RightThumbDistal",
    "RightIndexProximal",
    "RightIndexIntermediate",
    "RightIndexDistal",
    "RightMiddleProximal",
    "RightMiddleIntermediate",
    "RightMiddleDistal",
    "RightRingProximal",
    "RightRingIntermediate",
    "RightRingDistal",
    "RightLittleProximal",
    "RightLittleIntermediate",
    "RightLittleDistal",
    "UpperChest",
};

const char *rf_mecanim_bone_name(int index)
{
    return index >= 0 && index < (int)COUNT(mecanim_names) ? mecanim_names[index] : NULL;
}

int rf_mecanim_bone_index(const char *name)
{
    for (int i = 0; name && i < (int)COUNT(mecanim_names); i++)
        if (strcmp(name, mecanim_names[i]) == 0)
            return i;
    return -1;
}
