/*
 * filter_run.c - the chain at run time: its state, allocated once when the
 * chain is built, the body slots (tracking id -> state), the bad-value and
 * time guard, and the frame driver that runs the stages.
 */
#include <stdlib.h>
#include <string.h>

#include "filter_impl.h"
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#define ERR_WHERE "filter chain"

/* ==== state ==== */

int rf__chain_alloc_states(rf_chain *c)
{
    size_t jc = c->joint_count;
    c->guard = calloc((size_t)RF_MAX_BODIES * jc, sizeof *c->guard);
    if (!c->guard)
        return rf_error_set(RF_ENOMEM, ERR_WHERE, 0, 0, "out of memory for the filter state");
    for (size_t i = 0; i < c->stage_count; i++) {
        filter_stage *s = &c->stages[i];
        s->period_s = (float)((double)c->period_us / 1e6);
        s->prim_size = rf__stage_prim_size(s->kind);
        if (!s->prim_size)
            continue;
        s->prim = calloc((size_t)RF_MAX_BODIES * jc * 2, s->prim_size);
        s->joint = calloc((size_t)RF_MAX_BODIES * jc, sizeof *s->joint);
        s->face = calloc(RF_MAX_FACE_CHANNELS + 2, s->prim_size);
        if (!s->prim || !s->joint || !s->face)
            return rf_error_set(RF_ENOMEM, ERR_WHERE, 0, 0, "out of memory for the filter state");
    }
    return 0;
}

void rf_chain_free(rf_chain *c)
{
    if (!c)
        return;
    for (size_t i = 0; i < c->stage_count; i++) {
        free(c->stages[i].prim);
        free(c->stages[i].joint);
        free(c->stages[i].face);
    }
    free(c->guard);
    free(c);
}

const char *rf_chain_spec(const rf_chain *c)
{
    return c->spec;
}

int rf_chain_needs_take(const rf_chain *c)
{
    return c->needs_take;
}

size_t rf_chain_stage_count(const rf_chain *c)
{
    return c->stage_count;
}

void rf__chain_forget(rf_chain *c)
{
    memset(c->slots, 0, sizeof c->slots);
    c->have_t = 0;
    c->last_t = 0;
    c->frame_no = 0;
    for (size_t i = 0; i < c->stage_count; i++)
        if (c->stages[i].prim_size)
            rf__stage_reset_face(&c->stages[i]);
}

void rf_chain_reset(rf_chain *c)
{
    rf__chain_forget(c);
}

void rf_chain_stats_get(const rf_chain *c, rf_chain_stats *out)
{
    *out = c->stats;
}

/* ==== the frame driver ==== */

/* The slot of a body: its tracking id's slot, else a free one, else the
 * one unseen longest. A new slot starts from a clean state. */
static int chain_slot(rf_chain *c, uint64_t id, size_t first, size_t end)
{
    int pick = -1;
    for (int i = 0; i < RF_MAX_BODIES; i++)
        if (c->slots[i].used && !c->slots[i].claimed && c->slots[i].id == id)
            return i;
    for (int i = 0; i < RF_MAX_BODIES && pick < 0; i++)
        if (!c->slots[i].used)
            pick = i;
    if (pick < 0) {
        for (int i = 0; i < RF_MAX_BODIES; i++)
            if (!c->slots[i].claimed && (pick < 0 || c->slots[i].seen < c->slots[pick].seen))
                pick = i;
    }
    if (pick < 0)
        pick = 0;
    body_slot *s = &c->slots[pick];
    memset(s, 0, sizeof *s);
    s->used = 1;
    s->id = id;
    memset(c->guard + (size_t)pick * c->joint_count, 0, c->joint_count * sizeof *c->guard);
    for (size_t i = first; i < end; i++)
        if (c->stages[i].prim_size)
            rf__stage_reset_body(c, &c->stages[i], pick);
    return pick;
}

/*
 * Bad values never reach a filter: a non-finite position makes the joint
 * NotTracked at its last good position; a non-finite or zero quaternion
 * drops the orientation (RF_JOINT_HAS_ROT); an unknown tracking state is
 * NotTracked. Each is counted.
 */
static void chain_guard(rf_chain *c, int b, rf_body *body, int count)
{
    guard_joint *g = c->guard + (size_t)b * c->joint_count;
    for (size_t j = 0; j < c->joint_count; j++) {
        rf_joint *jt = &body->joints[j];
        if (count)
            c->stats.samples++;
        if (jt->state > RF_TRACK_TRACKED) {
            jt->state = RF_TRACK_NOT_TRACKED;
            c->stats.bad_values++;
        }
        if (!rf_vec3_is_finite(jt->pos)) {
            jt->pos = g[j].has_pos ? g[j].pos : rf_vec3_make(0.0f, 0.0f, 0.0f);
            jt->state = RF_TRACK_NOT_TRACKED;
            c->stats.bad_values++;
        }
        if (jt->flags & RF_JOINT_HAS_ROT) {
            if (!rf_quat_is_finite(jt->rot) || !(rf_quat_length(jt->rot) > 1e-6f)) {
                jt->flags &= (uint8_t)~RF_JOINT_HAS_ROT;
                jt->rot = g[j].has_rot ? g[j].rot : rf_quat_identity();
                c->stats.bad_values++;
            } else {
                jt->rot = rf_quat_normalize(jt->rot);
            }
        }
    }
}

static void chain_remember(rf_chain *c, int b, const rf_body *body)
{
    guard_joint *g = c->guard + (size_t)b * c->joint_count;
    for (size_t j = 0; j < c->joint_count; j++) {
        const rf_joint *jt = &body->joints[j];
        if (jt->state != RF_TRACK_NOT_TRACKED && rf_vec3_is_finite(jt->pos)) {
            g[j].pos = jt->pos;
            g[j].has_pos = 1;
        }
        if ((jt->flags & RF_JOINT_HAS_ROT) && rf_quat_is_finite(jt->rot)) {
            g[j].rot = jt->rot;
            g[j].has_rot = 1;
        }
    }
}

void rf__chain_frame(rf_chain *c, rf_frame *frame, size_t first, size_t end)
{
    /* Later runs over a take (after an offline stage) are not counted again. */
    int count = first == 0;
    if (count)
        c->stats.frames++;
    c->frame_no++;
    /* Time never runs backwards through the filters. */
    if (c->have_t && frame->t_us <= c->last_t) {
        frame->t_us = c->last_t + c->period_us;
        c->stats.time_repairs++;
    }
    if (c->have_t && frame->t_us - c->last_t > CHAIN_PAUSE_US) {
        memset(c->slots, 0, sizeof c->slots); /* a pause: everyone starts afresh */
        c->stats.resets++;
    }
    c->have_t = 1;
    c->last_t = frame->t_us;
    for (int i = 0; i < RF_MAX_BODIES; i++)
        c->slots[i].claimed = 0;
    if (frame->flags & RF_FRAME_BODY) {
        for (uint32_t bi = 0; bi < frame->body_count && bi < RF_MAX_BODIES; bi++) {
            rf_body *body = &frame->bodies[bi];
            if (!body->joints)
                continue;
            int b = chain_slot(c, body->id, first, end);
            c->slots[b].claimed = 1;
            c->slots[b].seen = c->frame_no;
            c->slots[b].t = frame->t_us;
            chain_guard(c, b, body, count);
            for (size_t i = first; i < end; i++)
                if (c->stages[i].kind != FK_OFFLINE)
                    rf__stage_apply_body(c, &c->stages[i], b, body, frame->t_us);
            chain_remember(c, b, body);
        }
    }
    if (frame->flags & RF_FRAME_FACE) {
        for (size_t i = first; i < end; i++)
            if (c->stages[i].kind != FK_OFFLINE && (c->stages[i].on & ON_FACE))
                rf__stage_apply_face(c, &c->stages[i], &frame->face, c->face_channels);
    }
}

int rf_chain_apply(rf_chain *c, rf_frame *frame)
{
    if (c->needs_take)
        return rf_error_set(RF_EUNSUP, ERR_WHERE, 0, 0,
                            "'%s' holds an offline stage: it needs the whole take", c->spec);
    rf__chain_frame(c, frame, 0, c->stage_count);
    return 0;
}
