/*
 * stats.h - running statistics of a take: counts, timing, dropped frames,
 * tracking shares and face weight ranges. Fed one frame at a time, so it
 * works on a stream of any length in constant memory.
 */
#ifndef REFLECTA_STATS_H
#define REFLECTA_STATS_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

#define RF_STATS_MAX_GAPS 256
#define RF_STATS_MAX_IDS  64

typedef struct {
    int64_t after_us; /* timestamp of the frame before the gap */
    uint64_t frame;   /* index of the body frame before the gap */
    int64_t gap_us;   /* time to the next body frame */
    uint32_t missing; /* frames missing at the nominal rate */
} rf_gap;

typedef struct {
    float nominal_fps;
    uint64_t frames;                     /* all frames */
    uint64_t body_frames;                /* frames with RF_FRAME_BODY */
    uint64_t face_frames;                /* frames with RF_FRAME_FACE */
    int64_t first_us, last_us;           /* over all frames */
    int64_t first_body_us, last_body_us; /* over body frames */
    uint32_t max_bodies;                 /* most bodies in one frame */
    uint64_t ids[RF_STATS_MAX_IDS];      /* distinct tracking ids seen */
    size_t id_count;
    uint64_t joint_states[3]; /* NotTracked, Inferred, Tracked */
    uint64_t joints_with_rot;
    uint64_t dropped_frames;        /* sum of gap missing counts */
    rf_gap gaps[RF_STATS_MAX_GAPS]; /* the first RF_STATS_MAX_GAPS gaps */
    size_t gap_count;               /* all gaps (may exceed the array) */
    size_t face_channels;
    double face_min[RF_MAX_FACE_CHANNELS], face_max[RF_MAX_FACE_CHANNELS];
    double face_sum[RF_MAX_FACE_CHANNELS];
} rf_stats;

/* Starts statistics for a take with this metadata. */
RF_EXTERN void rf_stats_init(rf_stats *st, const rf_take_meta *meta);
/* Adds one frame (time-ordered). */
RF_EXTERN void rf_stats_add(rf_stats *st, const rf_frame *frame);
/* Duration in seconds between the first and last frame. */
RF_EXTERN double rf_stats_duration_s(const rf_stats *st);
/* Effective body frame rate (body frames over the body time span), 0 if < 2. */
RF_EXTERN double rf_stats_fps(const rf_stats *st);

RF_END_DECL

#endif
