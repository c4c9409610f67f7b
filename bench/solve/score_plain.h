/*
 * score_plain.h - solve_score --plain (score_plain.c).
 */
#ifndef SCORE_PLAIN_H
#define SCORE_PLAIN_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/take.h"

/* Issue 13's plain fit of body id of a Kinect take: median bone lengths
 * along the Kinect tree, then per frame alternating projections between
 * those lengths and the Tracked joints. *ours gets count x 25 joint
 * positions (Kinect order, the take's camera space), *times their frame
 * times (us); both malloc'd. 0 or a negative RF_E* code. */
int score_plain(const rf_take *take, uint64_t id, rf_vec3 **ours, int64_t **times, size_t *count);

#endif
