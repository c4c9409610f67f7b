/**
 * @file
 * footlock.h - feet that stay put: a solved motion's feet held where they
 * stand while in contact with the floor (ground.h), and never below it.
 *
 * Per leg of a built-in rig (the bones at the hip, knee and ankle joints
 * and the one at the foot joint):
 *   - each contact (a run of samples with the foot's RF_CONTACT_* bit) gets
 *     one lock: the ankle's median position across the floor (or, where
 *     the medians of the run's first and last thirds are more than 3 cm
 *     apart, a glide from the one to the other at an even pace: the slide
 *     kept, the solve's noise gone), the foot's turn, and a height that
 *     puts the foot's lowest point (ankle or toe) at the 20th percentile of
 *     its heights in the run, and never below the floor; a contact is not
 *     held where its foot strays 15 cm from that, would glide faster than
 *     10 cm/s (a step), or lies beyond the leg's reach from the solved hip;
 *   - the ankle is driven to the lock by two-bone IK on the upper and lower
 *     leg (the knee kept in its bending plane), the foot turned to the
 *     lock's rotation; the lock is blended in and out over `release`
 *     samples before and after the contact, so it lets go smoothly;
 *   - a locked ankle out of the leg's reach (the sensor's SpineBase rises
 *     while the feet stand: Kinect stretches the legs of a performer who
 *     raises an arm) straightens the leg towards it; the foot rises flat
 *     up to 1 cm, then the heel lifts about the toe, which stays at the
 *     lock (in the foot's upright plane); where the heel would lift more
 *     than heel_lift, the root is lowered along the floor's normal by as
 *     little as keeps it within that (at most max_drop, smoothed over
 *     +-3 samples, never below the need): most of the capture's rise
 *     stays in the export (its fidelity to the capture), the feet stand;
 *   - with max_shift > 0 (--plant-feet) the root moves instead by up to
 *     max_shift so that each locked leg keeps the extension it was solved
 *     with;
 *   - outside contacts, a foot whose lowest point is below the floor is
 *     lifted onto it the same way.
 * Custom rigs and rigs without those bones are left as they are.
 */
#ifndef REFLECTA_FOOTLOCK_H
#define REFLECTA_FOOTLOCK_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/skeleton.h"
#include "reflecta/solve.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

/** Options of the foot lock (rf_footlock_options_init sets the defaults). */
typedef struct {
    int release;         /**< samples over which a lock is blended in and out: 4 */
    float clearance;     /**< lowest height of a foot above the floor, metres: 0 */
    float max_shift;     /**< > 0: the root moves at most this far along the normal so that
                              locked legs keep their extension (--plant-feet), metres: 0 */
    float max_off_floor; /**< no lock where the solved foot stays this high, metres: 0.10 */
    float max_drop;      /**< with max_shift 0: the root is lowered at most this far, only where a
                              locked leg cannot reach its lock with the heel within heel_lift:
                              metres, 0.10 */
    float heel_lift; /**< how far a heel may lift (about its toe) before the root drops: 0.045 */
} rf_footlock_options;

/** What the foot lock did. */
typedef struct {
    size_t locked;   /**< leg samples under a lock (weight > 0) */
    size_t lifted;   /**< leg samples lifted out of the floor */
    size_t lowered;  /**< samples whose root was lowered */
    float max_lower; /**< the largest lowering of the root, metres */
} rf_footlock_stats;

/** Sets @p opt to the defaults. */
RF_EXTERN void rf_footlock_options_init(rf_footlock_options *opt);

/**
 * The contacts of the samples of motion m (body m->body_id of take, by
 * time): out gets m->count RF_CONTACT_* values of the performer's feet.
 */
RF_EXTERN void rf_footlock_contacts(uint8_t *out, const rf_motion *m, const rf_take *take);

/**
 * Applies the lock to m in place. contact: m->count RF_CONTACT_* values of
 * the performer's feet; a contact that is not held (see above) has its bits
 * cleared here, so contact afterwards says where the feet are held (a glide
 * counts as held); mirror: the solve's (the rig's left leg is then the
 * performer's right); plane: the floor in m's frame (n . p + d = 0, n the
 * unit up). opt and stats may be NULL. Returns 0, RF_ENOMEM.
 */
RF_EXTERN int rf_footlock_apply(rf_motion *m, uint8_t *contact, int mirror, const float plane[4],
                                const rf_footlock_options *opt, rf_footlock_stats *stats);

/**
 * Live (VMC out, the viewer): the same lock one solved pose at a time. The
 * floor is the source's (meta->has_floor), else fitted to the feet seen so
 * far (from the first third of a second), refined over the first 3 s and
 * then held; contacts from the causal detector (ground.h); a foot locks at
 * the mean of its first 8 samples in contact, is held through breaks of
 * the contact while it stays at its place (lets go, over 4 frames, once
 * it rises 3 cm or moves 8 cm), and never goes below the floor. A held
 * foot the sensor cannot see (its Ankle and Foot both not Tracked: the far
 * leg of a side view, which the solve can only guess) stays held for up to
 * 30 frames while the solved hip is within the leg's length + 30 cm of it.
 * The root is not moved.
 */
typedef struct rf_footlock_live rf_footlock_live;

/** Creates a live foot lock into *out (mirror: for mirrored poses), owned by the caller
 * (rf_footlock_live_free). 0 or RF_ENOMEM. */
RF_EXTERN int rf_footlock_live_create(rf_footlock_live **out, int mirror);
/** Locks the feet of pose (of rig, solved from body body_id of frame) in
 * place. 1 when a leg was moved, 0 when not, RF_ENOMEM. */
RF_EXTERN int rf_footlock_live_apply(rf_footlock_live *fl, const rf_rig *rig, const rf_frame *frame,
                                     const rf_take_meta *meta, uint64_t body_id, rf_pose *pose);
/** 1 and the floor (capture space) once it is known, else 0. */
RF_EXTERN int rf_footlock_live_floor(const rf_footlock_live *fl, float plane[4]);
/** Frees @p fl and everything it owns; NULL does nothing. */
RF_EXTERN void rf_footlock_live_free(rf_footlock_live *fl);

RF_END_DECL

#endif
