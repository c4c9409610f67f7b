/*
 * score_live.h - solve_score --live (score_live.c).
 */
#ifndef SCORE_LIVE_H
#define SCORE_LIVE_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/take.h"

/* Runs the live path over take (filtered in place by the causal chain
 * filter, e.g. "live" or "none"): the live solve of body id onto the kinect
 * rig and, with lock, the live foot lock. *ours gets count x 25 joint
 * positions (Kinect order, the rig's frame), *times their frame times (us);
 * both malloc'd. 0 or a negative RF_E* code (rf_error_last says why). */
int score_live(rf_take *take, uint64_t id, const char *filter, int lock, rf_vec3 **ours,
               int64_t **times, size_t *count);

#endif
