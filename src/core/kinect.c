/*
 * kinect.c - Kinect v2 names and hierarchy (REFERENCE.md 1.3, 1.4).
 */
#include "reflecta/kinect.h"

#include <string.h>

static const char *const joint_names[RF_KJ_COUNT] = {
    "SpineBase",     "SpineMid",    "Neck",      "Head",          "ShoulderLeft",
    "ElbowLeft",     "WristLeft",   "HandLeft",  "ShoulderRight", "ElbowRight",
    "WristRight",    "HandRight",   "HipLeft",   "KneeLeft",      "AnkleLeft",
    "FootLeft",      "HipRight",    "KneeRight", "AnkleRight",    "FootRight",
    "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight",  "ThumbRight"};

/* Parent of each JointType; note SpineShoulder (20) is the parent of 2, 4, 8. */
static const int joint_parents[RF_KJ_COUNT] = {-1, 0,  20, 2, 20, 4,  5,  6, 20, 8, 9,  10, 0,
                                               12, 13, 14, 0, 16, 17, 18, 1, 7,  7, 11, 11};

const char *const rf_kinect_face_unit_names[RF_KF_COUNT] = {"JawOpen",
                                                            "LipPucker",
                                                            "JawSlideRight",
                                                            "LipStretcherRight",
                                                            "LipStretcherLeft",
                                                            "LipCornerPullerLeft",
                                                            "LipCornerPullerRight",
                                                            "LipCornerDepressorLeft",
                                                            "LipCornerDepressorRight",
                                                            "LeftcheekPuff",
                                                            "RightcheekPuff",
                                                            "LefteyeClosed",
                                                            "RighteyeClosed",
                                                            "RighteyebrowLowerer",
                                                            "LefteyebrowLowerer",
                                                            "LowerlipDepressorLeft",
                                                            "LowerlipDepressorRight"};

const char *rf_kinect_joint_name(int joint)
{
    return joint >= 0 && joint < RF_KJ_COUNT ? joint_names[joint] : NULL;
}

int rf_kinect_joint_from_name(const char *name)
{
    for (int i = 0; name && i < RF_KJ_COUNT; i++)
        if (strcmp(name, joint_names[i]) == 0)
            return i;
    return -1;
}

int rf_kinect_joint_parent(int joint)
{
    return joint >= 0 && joint < RF_KJ_COUNT ? joint_parents[joint] : -1;
}

int rf_kinect_joint_is_leaf(int joint)
{
    switch (joint) {
    case RF_KJ_HEAD:
    case RF_KJ_FOOT_LEFT:
    case RF_KJ_FOOT_RIGHT:
    case RF_KJ_HAND_TIP_LEFT:
    case RF_KJ_THUMB_LEFT:
    case RF_KJ_HAND_TIP_RIGHT:
    case RF_KJ_THUMB_RIGHT:
        return 1;
    default:
        return 0;
    }
}

const char *rf_kinect_face_unit_name(int unit)
{
    return unit >= 0 && unit < RF_KF_COUNT ? rf_kinect_face_unit_names[unit] : NULL;
}

const char *rf_tracking_name(int state)
{
    static const char *const names[] = {"NotTracked", "Inferred", "Tracked"};
    return state >= 0 && state < 3 ? names[state] : NULL;
}

const char *rf_hand_state_name(int state)
{
    static const char *const names[] = {"Unknown", "NotTracked", "Open", "Closed", "Lasso"};
    return state >= 0 && state < 5 ? names[state] : NULL;
}

int rf_kinect_joint_mirror(int joint)
{
    static const int mirror[RF_KJ_COUNT] = {0,  1,  2,  3,  8,  9,  10, 11, 4,  5,  6,  7, 16,
                                            17, 18, 19, 12, 13, 14, 15, 20, 23, 24, 21, 22};
    return joint >= 0 && joint < RF_KJ_COUNT ? mirror[joint] : -1;
}
