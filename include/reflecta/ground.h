/**
 * @file
 * ground.h - the floor, foot contacts and the standard space of a take.
 *
 * Floor. A plane in capture space in the form of the Kinect's
 * FloorClipPlane: the points p with n . p + w = 0, n the unit normal
 * pointing up, w the sensor's height above the floor (take.h,
 * rf_take_meta.floor). A source that carries one (a .mocap with
 * floor_clip_plane) gives it; otherwise it is estimated from the take's
 * lowest foot samples (rf_floor_fit): the normal from the body's up
 * direction (standing performers, camera tilt), refined where the feet
 * cover an area (walking about) by a robust plane through the low point of
 * each 25 cm cell of floor they stood on (a body that leans tilts its up,
 * and a few degrees lift far feet by many centimetres), the height a
 * robust low of the feet's heights (the mean of the lowest 5-20%, so single
 * low outliers do not pull it down). Contacts need the foot or the ankle
 * tracked, and the foot within off_height of the floor either way (never
 * far below it: a guessed leg out of view).
 *
 * Contacts. A foot is on the floor while its joints (Foot and Ankle, the
 * performer's own) are low above the floor and slow across it, with
 * hysteresis: contact starts below on_height and under on_speed, and ends
 * above off_height or over off_speed. Speed is the horizontal speed of the
 * foot's joints over the last 0.1 s. A Foot joint the sensor guessed beside
 * a tracked Ankle (the far foot of a side view): the Ankle's height, less
 * its height above the Foot joint while both were tracked, and its speed.
 * The detector is causal (live: one sample at a time); on a whole take
 * rf_ground_contacts also drops contacts shorter than min_us, bridges
 * breaks shorter than min_us, and grows a contact into the samples next to
 * it where the foot is hidden (its Ankle and Foot not Tracked) while the
 * guessed ankle stays within 8 cm of the contact's end, up to 0.5 s.
 * Contacts are written into the take
 * (rf_body.contact), where .mocap, the take JSON and the exporters find them.
 *
 * Standard space (rf_ground_space). The exports' convention: origin under
 * the performer's first position (SpineBase, the mean of the first samples)
 * on the floor, +Y up (the floor's normal), the performer facing a given
 * forward axis (the hips' and shoulders' left-right line of the first
 * second). It is a rigid transform of the export frame (skeleton.h) that
 * rf_ground_space_apply puts on a solved motion's root.
 */
#ifndef REFLECTA_GROUND_H
#define REFLECTA_GROUND_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/solve.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

/* ---- the floor ---- */

/** A running fit of the floor to the lowest tracked feet (opaque). */
typedef struct rf_floor_fit rf_floor_fit;

/** An empty floor estimate. RF_ENOMEM. */
RF_EXTERN int rf_floor_fit_create(rf_floor_fit **out);
/** Adds the foot and body samples of frame (a Kinect v2 take's; other
 * joint sets are ignored). RF_ENOMEM. */
RF_EXTERN int rf_floor_fit_add(rf_floor_fit *fit, const rf_frame *frame, const rf_take_meta *meta);
/** Samples added so far that can place the floor (tracked or inferred feet). */
RF_EXTERN size_t rf_floor_fit_count(const rf_floor_fit *fit);
/** The floor from the samples added: 0, or RF_ENOTFOUND with fewer than 5
 * foot samples (the plane untouched). */
RF_EXTERN int rf_floor_fit_solve(const rf_floor_fit *fit, float plane[4]);
/** Frees @p fit and everything it owns; NULL does nothing. */
RF_EXTERN void rf_floor_fit_free(rf_floor_fit *fit);

/** The take's floor: the source's (meta.has_floor; returns 1), else the
 * estimate from its samples (returns 0). RF_ENOTFOUND when it has no foot
 * samples or is not a Kinect take; RF_ENOMEM. */
RF_EXTERN int rf_ground_floor(float plane[4], const rf_take *take);
/** Height of p above the floor plane (negative below). */
RF_EXTERN float rf_ground_height(const float plane[4], rf_vec3 p);

/* ---- contacts ---- */

/** Options of contact detection (height and speed thresholds, hysteresis). */
typedef struct {
    float on_height;  /**< metres above the floor (the Foot joint) to start a contact: 0.06 */
    float off_height; /**< to end it: 0.10 */
    float on_speed;   /**< m/s across the floor to start: 0.25 */
    float off_speed;  /**< to end: 0.50 */
    int64_t min_us;   /**< whole takes: shorter contacts and breaks are dropped: 100000 */
} rf_contact_options;

/** Sets @p opt to the defaults. */
RF_EXTERN void rf_contact_options_init(rf_contact_options *opt);

/** The causal detector: state per body (by tracking id). */
typedef struct rf_contact_detector rf_contact_detector;

/** Creates a live contact detector for the floor plane (a, b, c, d: ax + by + cz + d = 0, metres)
 * with opt (NULL: the defaults) into *out (free with rf_contact_detector_free). 0 or <0. */
RF_EXTERN int rf_contact_detector_create(rf_contact_detector **out, const float plane[4],
                                         const rf_contact_options *opt);
/** Sets the contact of every body of a body frame (Kinect takes) from its
 * samples so far. */
RF_EXTERN void rf_contact_detector_update(rf_contact_detector *cd, rf_frame *frame);
/** Frees @p cd and everything it owns; NULL does nothing. */
RF_EXTERN void rf_contact_detector_free(rf_contact_detector *cd);

/** Detects the contacts of every body of take against the floor (opt NULL:
 * defaults) and writes them into the take's bodies, replacing what was
 * there. Returns the number of foot samples in contact, or RF_ENOMEM. */
RF_EXTERN long rf_ground_contacts(rf_take *take, const float plane[4],
                                  const rf_contact_options *opt);
/** 1 when any body of the take carries a contact. */
RF_EXTERN int rf_ground_has_contacts(const rf_take *take);

/* ---- the standard space ---- */

/** p -> rot * p + shift, in the export frame (skeleton.h). */
typedef struct {
    rf_quat rot;   /**< the rotation of the mapping (see above) */
    rf_vec3 shift; /**< the translation of the mapping, metres */
} rf_ground_space;

/** The floor plane of capture space in the export frame (mirror as in
 * rf_solve_map_position). */
RF_EXTERN void rf_ground_plane_to_export(float out[4], const float plane[4], int mirror);
/** A plane moved by a space: the same points, their coordinates after it. */
RF_EXTERN void rf_ground_plane_apply(float out[4], const float plane[4],
                                     const rf_ground_space *space);
/**
 * The standard space of body body_id of a Kinect take for a solve with the
 * given mirroring: the floor plane (capture space) becomes y = 0, the
 * body's first position the origin, its facing `forward` (a horizontal unit
 * vector of the export frame: (0,0,1) for glTF and BVH). RF_EINVAL for a
 * custom take, RF_ENOTFOUND when the body never appears.
 */
RF_EXTERN int rf_ground_space_make(rf_ground_space *out, const rf_take *take, uint64_t body_id,
                                   const float plane[4], int mirror, rf_vec3 forward);
/** Moves a solved motion (its root translation and root rotation) by space. */
RF_EXTERN void rf_ground_space_apply(rf_motion *m, const rf_ground_space *space);

RF_END_DECL

#endif
