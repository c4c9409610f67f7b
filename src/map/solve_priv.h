/*
 * solve_priv.h - what the bone solve's files (solve.c, solve_rest.c)
 * share and do not publish: a body's samples gathered from a take in the
 * solve frame, and the rest pose estimated from them (solve.h describes
 * both).
 */
#ifndef REFLECTA_SOLVE_PRIV_H
#define REFLECTA_SOLVE_PRIV_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/solve.h"

/* One body's samples: the frames of a take where it appears. */
typedef struct {
    size_t n, jc;
    int64_t *t;
    rf_joint *j;        /* n * jc, in the solve frame */
    uint8_t (*hand)[4]; /* n x (state L, conf L, state R, conf R) */
    int any_rot;        /* some joint carries an orientation */
} rf__body_samples;

/* Gathers body id's samples from take: Kinect joints mapped to the export
 * frame (rf_solve_map_position, mirrored when asked). RF_EINVAL,
 * RF_ENOTFOUND (the body never appears), RF_ENOMEM. */
int rf__samples_collect(rf__body_samples *s, const rf_take *take, uint64_t id, int mirror);
void rf__samples_free(rf__body_samples *s);

/* The performer's rest joints and scale from a Kinect body's samples. */
int rf__rest_from_samples(rf_vec3 rest[RF_KJ_COUNT], float *scale, const rf__body_samples *s);

/* Tracked (level 0), or at least inferred (level 1). */
static inline int rf__joint_ok(const rf_joint *j, int level)
{
    return level ? j->state >= RF_TRACK_INFERRED : j->state == RF_TRACK_TRACKED;
}

/* v without its component along the unit axis. */
static inline rf_vec3 rf__perp_part(rf_vec3 v, rf_vec3 axis)
{
    return rf_vec3_sub(v, rf_vec3_scale(axis, rf_vec3_dot(v, axis)));
}

#endif
