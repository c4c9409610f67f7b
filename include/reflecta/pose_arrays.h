/**
 * @file
 * pose_arrays.h - the live solve (solve_live.h) over flat arrays: a
 * frame's Kinect bodies in, one rig pose out, for bindings that hold
 * frames as arrays (the Python package's Client, the Blender add-on's Live
 * panel) and mirror none of the data model's structs.
 *
 * Poses are in the export frame of skeleton.h (+Y up, metres, the
 * performer facing +Z), the root where the live solve puts it (the
 * sensor's SpineBase turned into that frame; no standard space). With
 * foot_lock the feet are held during floor contacts as VMC out holds them
 * (footlock.h, rf_footlock_live_*: the floor from the source, else fitted
 * to the first 3 s).
 */
#ifndef REFLECTA_POSE_ARRAYS_H
#define REFLECTA_POSE_ARRAYS_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"

RF_BEGIN_DECL

/** The live solve over flat arrays (opaque; rf_pose_arrays_create, rf_pose_arrays_free). */
typedef struct rf_pose_arrays rf_pose_arrays;

/**
 * A live solver onto rig ("kinect", "mecanim", "mixamo") for Kinect v2
 * frames (25 joints). mirror: the performer's left drives the rig's right.
 * RF_EINVAL for another rig name, RF_ENOMEM.
 */
RF_EXTERN int rf_pose_arrays_create(rf_pose_arrays **out, const char *rig, int mirror,
                                    int foot_lock);
/** Bones of the rig, End Sites included (K). */
RF_EXTERN size_t rf_pose_arrays_bones(const rf_pose_arrays *pa);
/** Name of bone i, NULL out of range. Borrowed. */
RF_EXTERN const char *rf_pose_arrays_name(const rf_pose_arrays *pa, size_t i);
/**
 * The rig refitted to the performer so far (the default performer before
 * the first pose): parents [K] (-1 the root), offsets [K][3] rest offsets
 * from the parent in metres, end_site [K]; any may be NULL. Bone lengths
 * settle in the first seconds (solve_live.h) and are refined less and
 * less often afterwards (held after 60 s).
 */
RF_EXTERN void rf_pose_arrays_rig(const rf_pose_arrays *pa, int16_t *parents, float *offsets,
                                  uint8_t *end_site);
/**
 * Feeds one frame: t_us its time, bodies (0..6) bodies with ids [B],
 * body_state [B] (rf_tracking; NULL: tracked), hand_state [B][2] (left,
 * right; NULL: unknown), pos [B][25][3] (metres, camera space), rot
 * [B][25][4] (x y z w; NULL, or NaN where a joint has none) and
 * joint_state [B][25] (rf_tracking; NULL: tracked where pos is finite).
 * Solves body body_id (0: the first tracked body). Returns 1 with root [3]
 * (the root translation: the root bone's head is root + offsets[0]) and
 * local [K][4] (x y z w, relative to the parent) filled; 0 when the frame
 * has no such body (outputs untouched); RF_EINVAL for bodies > 6 or NULL
 * arrays; another negative code from the solve.
 */
RF_EXTERN int rf_pose_arrays_update(rf_pose_arrays *pa, int64_t t_us, size_t bodies,
                                    const uint64_t *ids, const uint8_t *body_state,
                                    const uint8_t *hand_state, const float *pos, const float *rot,
                                    const uint8_t *joint_state, uint64_t body_id, float *root,
                                    float *local);
/** The tracking id being solved, 0 before the first body. */
RF_EXTERN uint64_t rf_pose_arrays_body(const rf_pose_arrays *pa);
/** Forgets the performer (the next frame starts over). */
RF_EXTERN void rf_pose_arrays_reset(rf_pose_arrays *pa);
/** Frees @p pa and everything it owns; NULL does nothing. */
RF_EXTERN void rf_pose_arrays_free(rf_pose_arrays *pa);

RF_END_DECL

#endif
