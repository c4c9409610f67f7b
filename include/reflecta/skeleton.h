/**
 * @file
 * skeleton.h - rigs (bone hierarchies with a T-pose rest pose), their
 * correspondence to the Kinect v2 joints, and forward kinematics.
 *
 * Rig frame. Rigs, poses and the BVH files made from them use the export
 * frame: right-handed, +Y up, metres, the performer facing +Z with their
 * left side towards +X (the BVH and Mixamo convention). Kinect camera space
 * (math.h) maps to it by a half turn about +Y, (x, y, z) -> (-x, y, -z): a
 * performer facing the sensor faces +Z afterwards. See solve.h for the
 * mapping with mirroring.
 *
 * A rig is a flat array of bones, each parent before its children, with a
 * rest offset from the parent. Every rest rotation is the identity, so the
 * rest pose is the pose with all local rotations identity, and it is a
 * T-pose: spine and neck straight up (+Y), arms straight out along +-X with
 * the palms down and the thumbs forward (+Z), legs straight down, feet
 * forward. A pose is a root translation plus one local rotation per bone;
 * FK gives world positions:
 *   world_rot[i] = world_rot[parent] * local[i]
 *   world[i]     = world[parent] + world_rot[parent] * offset[i]
 * and for the root world[0] = pose.root + offset[0].
 *
 * Correspondence. A bone whose origin is a Kinect joint names it in
 * `joint`; the bone points at the joint `tail`. Kinect names the joint at a
 * bone's end, Mecanim and Mixamo name the bone: the Mecanim bone
 * LeftUpperArm starts at the Kinect joint ShoulderLeft and points at
 * ElbowLeft, and the Kinect orientation that drives it in the reflecta-2015
 * path sits on ElbowLeft (`orient`). rf_rig_bone_for_joint maps a joint to
 * the bone at it, so two rigs correspond through the joints they share.
 */
#ifndef REFLECTA_SKELETON_H
#define REFLECTA_SKELETON_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/math.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

/** Fingers, for rf_rig_bone.finger (0 is "not a finger"). */
enum {
    RF_FINGER_NONE = 0,
    RF_FINGER_THUMB = 1,
    RF_FINGER_INDEX = 2,
    RF_FINGER_MIDDLE = 3,
    RF_FINGER_RING = 4,
    RF_FINGER_LITTLE = 5
};

/** Sides, for rf_rig_bone.side: RF_LEFT (0) and RF_RIGHT (1) from take.h. */
#define RF_SIDE_CENTRE 2

/** One bone of a rig: name, parent, rest offset. */
typedef struct {
    char name[48];  /**< the bone's name in its rig (HumanBodyBones, mixamorig:..., Kinect) */
    int16_t parent; /**< -1 for the root; always < this bone's index */
    rf_vec3 offset; /**< rest offset from the parent's origin, metres */
    int16_t joint;  /**< input joint at this bone's origin, -1 none (a virtual origin) */
    int16_t tail;   /**< input joint the bone points at, -1 none */
    int16_t orient; /**< reflecta-2015 path: joint whose absolute orientation drives it, -1 none */
    uint8_t end_site; /**< 1: a BVH End Site (no channels, no rotation of its own) */
    uint8_t finger;   /**< RF_FINGER_*: posed from the hand states */
    uint8_t phalanx;  /**< fingers: 0 proximal, 1 intermediate, 2 distal */
    uint8_t side;     /**< RF_LEFT, RF_RIGHT or RF_SIDE_CENTRE */
    /** Where the origin sits in the rest pose, from the performer's rest
     * joints (rf_rig_fit): lerp(rest[origin_a], rest[origin_b], origin_t)
     * + scale * origin_ofs; origin_a -1 means the parent's origin. */
    int16_t origin_a;   /**< first rest joint of the origin (-1: the parent's origin) */
    int16_t origin_b;   /**< second rest joint of the origin */
    float origin_t;     /**< where between origin_a and origin_b (0: a, 1: b) */
    rf_vec3 origin_ofs; /**< offset added to that point, metres */
    /** Twist from neighbouring joints: the bone turns about its own axis
     * until the vector joint[twist_b] - joint[twist_a] (projected off the
     * axis) points where it points in the rest pose, or along twist_dir
     * where it lies on the axis at rest (the elbow and knee hinges, straight
     * in the T-pose, name the way they bend); twist_share of that turn is
     * applied here (the rest is left to the bones below). twist_a -1: none. */
    int16_t twist_a;   /**< the joint the twist vector starts at (-1: no twist) */
    int16_t twist_b;   /**< the joint it ends at */
    rf_vec3 twist_dir; /**< where the twist vector points when it lies on the axis at rest */
    float twist_share; /**< the share of the turn applied at this bone */
} rf_rig_bone;

/** A rig: a hierarchy of bones in rest pose. */
typedef struct {
    char name[32]; /**< "kinect", "mecanim", "mixamo", or "custom" */
    int kinect;    /**< 1: joint/tail/orient are Kinect JointTypes; 0: joints of a custom take */
    size_t count;  /**< bones used */
    rf_rig_bone bones[RF_MAX_JOINTS]; /**< the bones, parents first */
} rf_rig;

/** A pose of a rig: root translation and one local rotation per bone. */
typedef struct {
    rf_vec3 root;                 /**< root translation, metres */
    rf_quat local[RF_MAX_JOINTS]; /**< per bone, relative to the parent */
    uint8_t flags[RF_MAX_JOINTS]; /**< RF_JOINT_FILLED where held or interpolated */
} rf_pose;

/**
 * Fills rig with a built-in definition in its T-pose, sized for a default
 * adult (about 1.75 m): "kinect" (the 25 JointType names at their joints,
 * SpineBase the root, in Kinect's hierarchy but for four zero-length bones
 * that free the shoulders and the thumbs: ClavicleLeft/Right between
 * SpineShoulder and each shoulder, ThumbBaseLeft/Right between each hand
 * and its thumb, on no joint; End Sites after Head, the hand tips, thumbs
 * and feet), "mecanim"
 * (Unity HumanBodyBones names: Hips ... LeftLittleDistal; no eyes, jaw or
 * UpperChest) or "mixamo" ("mixamorig:Hips", ..., Spine/Spine1/Spine2;
 * Mixamo's leaf bones HeadTop_End, *4 and *Toe_End are the End Sites).
 * Returns 0, or RF_EINVAL for another name.
 */
RF_EXTERN int rf_rig_init(rf_rig *rig, const char *name);
/** 1 when name is one of the built-in rig names. */
RF_EXTERN int rf_rig_is_builtin(const char *name);
/** Index of a bone by name, or -1. */
RF_EXTERN int rf_rig_find(const rf_rig *rig, const char *name);
/** Index of the (non End Site) bone whose origin is input joint `joint`, or -1. */
RF_EXTERN int rf_rig_bone_for_joint(const rf_rig *rig, int joint);
/** Sets pose to the rest pose: root at the origin, all rotations identity. */
RF_EXTERN void rf_pose_rest(rf_pose *pose);
/** World positions (and rotations, if world_rot is not NULL) of pose;
 * arrays of rig->count entries. */
RF_EXTERN void rf_rig_fk(const rf_rig *rig, const rf_pose *pose, rf_vec3 *world_pos,
                         rf_quat *world_rot);
/** Rest-pose (T-pose) world positions of rig's bones, root at the origin. */
RF_EXTERN void rf_rig_rest_positions(const rf_rig *rig, rf_vec3 *world_pos);

/**
 * Rest positions of the 25 Kinect joints of the default performer, export
 * frame, SpineBase at the origin: the T-pose that rf_rig_init's rigs are
 * built on.
 */
RF_EXTERN void rf_rig_template_joints(rf_vec3 rest[RF_KJ_COUNT]);
/**
 * Refits a built-in rig's rest offsets to a performer: rest holds the 25
 * Kinect joints in the export frame (SpineBase at the origin, T-pose), and
 * scale sizes the bones that have no Kinect joint (fingers, clavicle
 * origins, End Sites) relative to the default performer. Bones at a joint
 * land exactly on it. RF_EINVAL for a custom rig.
 */
RF_EXTERN int rf_rig_fit(rf_rig *rig, const rf_vec3 rest[RF_KJ_COUNT], float scale);
/**
 * A custom rig from a take's own hierarchy (joint_set RF_JOINTS_CUSTOM, as
 * read from BVH): one bone per joint in parent-first order, rest offsets
 * from meta->joint_offsets, joint = the take's joint index, tail = the
 * single child (none for a leaf or a branch). Leaves get an End Site.
 * RF_EINVAL when the hierarchy does not fit RF_MAX_JOINTS with End Sites.
 */
RF_EXTERN int rf_rig_from_meta(rf_rig *rig, const rf_take_meta *meta);

/** Unity HumanBodyBones name of index 0..54 (54 UpperChest), or NULL. */
RF_EXTERN const char *rf_mecanim_bone_name(int index);
/** HumanBodyBones index of a name, or -1. */
RF_EXTERN int rf_mecanim_bone_index(const char *name);

RF_END_DECL

#endif
