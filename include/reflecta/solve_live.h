/**
 * @file
 * solve_live.h - the bone solve (solve.h) one frame at a time, for live
 * output (VMC, a viewer).
 *
 * rf_solve_body needs a whole take: it estimates the performer's rest
 * pose over every sample and holds or interpolates untracked bones
 * between good samples on both sides. Live, only the past is known, so a
 * live solver keeps
 *   - a history of the body's samples (up to 60 s), from which the rest
 *     pose is estimated as solve.h describes: every 8 samples in the first
 *     5 s, then every n/32 samples (n the samples so far), then held, so
 *     bone lengths settle within the first seconds and keep refining with
 *     the take (the legs ease into each estimate, so that a foot held on
 *     the floor does not slide as they change); the sensor's twist offsets
 *     are estimated at 1, 2, 4, ... samples up to 5 s and then held, and
 *   - a window of the last samples (1/3 s), solved with that rest pose on
 *     every new frame; the newest sample's pose is the output. The solve's
 *     holds then only look back (an untracked bone keeps its last good
 *     rotation, flagged RF_JOINT_FILLED), and its twist and spin guards
 *     see a third of a second of context. The fit of solve.h refines only the
 *     newest sample (four iterations), warm-started from the last output, so a live pose
 *     is the whole-take fit's one frame at a time (on the shared captures
 *     its FK error is within 0.1 cm of the whole take's, bench/solve).
 * A face tracker's head pose (a frame's face with has_head) gives the Head
 * joint its orientation (rf_face_head_apply), so the head turns with it.
 * A new body (another tracking id) starts over; a time step back or a gap
 * of more than 1 s starts the window over. Kinect takes only.
 */
#ifndef REFLECTA_SOLVE_LIVE_H
#define REFLECTA_SOLVE_LIVE_H

#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/skeleton.h"
#include "reflecta/solve.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

/** The rig solve one frame at a time (opaque; rf_solve_live_create, rf_solve_live_free). */
typedef struct rf_solve_live rf_solve_live;

/**
 * A live solver onto rig rig_name ("kinect", "mecanim", "mixamo") for
 * frames of a take with meta (a Kinect take). opt may be NULL (defaults;
 * opt->rest is ignored, the solver estimates its own). RF_EINVAL for a
 * custom take or an unknown rig, RF_ENOMEM.
 */
RF_EXTERN int rf_solve_live_create(rf_solve_live **out, const rf_take_meta *meta,
                                   const char *rig_name, const rf_solve_options *opt);

/**
 * Feeds one frame and solves body body_id in it (or, with body_id 0, the
 * first tracked body). On success *pose is the newest sample's pose on
 * rf_solve_live_rig's rig and the return is 1; 0 when the frame carries no
 * such body (pose untouched); a negative RF_E* code on failure.
 */
RF_EXTERN int rf_solve_live_update(rf_solve_live *ls, const rf_frame *frame, uint64_t body_id,
                                   rf_pose *pose);

/** The rig refitted to the current rest pose (valid after an update
 * returned 1), and the performer's scale against the default performer. */
RF_EXTERN const rf_rig *rf_solve_live_rig(const rf_solve_live *ls);
/** The performer's scale against the default performer (see rf_solve_live_rig). */
RF_EXTERN float rf_solve_live_scale(const rf_solve_live *ls);
/** The rest joints in use (export frame, SpineBase at the origin). */
RF_EXTERN const rf_vec3 *rf_solve_live_rest(const rf_solve_live *ls);
/** The tracking id being solved, 0 before the first body. */
RF_EXTERN uint64_t rf_solve_live_body(const rf_solve_live *ls);

/** Forgets everything (the next frame starts a new performer). */
RF_EXTERN void rf_solve_live_reset(rf_solve_live *ls);
/** Frees @p ls and everything it owns; NULL does nothing. */
RF_EXTERN void rf_solve_live_free(rf_solve_live *ls);

RF_END_DECL

#endif
