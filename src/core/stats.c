/*
 * stats.c - running statistics of a take.
 */
#include "reflecta/stats.h"

#include <math.h>
#include <string.h>

void rf_stats_init(rf_stats *st, const rf_take_meta *meta)
{
    memset(st, 0, sizeof *st);
    st->nominal_fps = meta->nominal_fps;
    st->face_channels = meta->face_channel_count;
    for (size_t i = 0; i < RF_MAX_FACE_CHANNELS; i++) {
        st->face_min[i] = INFINITY;
        st->face_max[i] = -INFINITY;
    }
}

static void stats_note_id(rf_stats *st, uint64_t id)
{
    for (size_t i = 0; i < st->id_count; i++)
        if (st->ids[i] == id)
            return;
    if (st->id_count < RF_STATS_MAX_IDS)
        st->ids[st->id_count++] = id;
}

/* A gap is a body-frame interval over 1.5 nominal periods. */
static void stats_note_gap(rf_stats *st, int64_t prev, int64_t now)
{
    if (st->nominal_fps <= 0.0f)
        return;
    double period = 1e6 / (double)st->nominal_fps;
    double dt = (double)(now - prev);
    if (dt <= 1.5 * period)
        return;
    uint32_t missing = (uint32_t)fmax(1.0, floor(dt / period + 0.5) - 1.0);
    if (st->gap_count < RF_STATS_MAX_GAPS) {
        rf_gap *g = &st->gaps[st->gap_count];
        g->after_us = prev;
        g->frame = st->body_frames - 1;
        g->gap_us = now - prev;
        g->missing = missing;
    }
    st->gap_count++;
    st->dropped_frames += missing;
}

void rf_stats_add(rf_stats *st, const rf_frame *frame)
{
    if (st->frames == 0)
        st->first_us = frame->t_us;
    st->last_us = frame->t_us;
    st->frames++;
    if (frame->flags & RF_FRAME_BODY) {
        if (st->body_frames == 0)
            st->first_body_us = frame->t_us;
        else
            stats_note_gap(st, st->last_body_us, frame->t_us);
        st->last_body_us = frame->t_us;
        st->body_frames++;
        if (frame->body_count > st->max_bodies)
            st->max_bodies = frame->body_count;
        for (uint32_t b = 0; b < frame->body_count; b++) {
            const rf_body *body = &frame->bodies[b];
            stats_note_id(st, body->id);
            for (size_t j = 0; j < frame->joint_count_; j++) {
                const rf_joint *jt = &body->joints[j];
                if (jt->state <= RF_TRACK_TRACKED)
                    st->joint_states[jt->state]++;
                if (jt->flags & RF_JOINT_HAS_ROT)
                    st->joints_with_rot++;
            }
        }
    }
    if (frame->flags & RF_FRAME_FACE) {
        st->face_frames++;
        for (size_t i = 0; i < st->face_channels; i++) {
            double w = frame->face.weights[i];
            st->face_min[i] = fmin(st->face_min[i], w);
            st->face_max[i] = fmax(st->face_max[i], w);
            st->face_sum[i] += w;
        }
    }
}

double rf_stats_duration_s(const rf_stats *st)
{
    return st->frames ? (double)(st->last_us - st->first_us) / 1e6 : 0.0;
}

double rf_stats_fps(const rf_stats *st)
{
    if (st->body_frames < 2 || st->last_body_us <= st->first_body_us)
        return 0.0;
    return (double)(st->body_frames - 1) * 1e6 / (double)(st->last_body_us - st->first_body_us);
}
