/*
 * solve_live.c - the bone solve one frame at a time (solve_live.h): a
 * rest pose from the body's first seconds, then the solve over a sliding
 * window of the last samples, of which the newest is the output.
 */
#include "reflecta/solve_live.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/sys/error.h"
#include "solve_priv.h"

#define LIVE_WINDOW  10      /* samples solved per frame: 1/3 s at 30 fps */
#define LIVE_HISTORY 150     /* samples the rest pose is estimated from: 5 s */
#define LIVE_GAP_US  1000000 /* a longer gap starts the window over */

struct rf_solve_live {
    char rig_name[32];
    rf_solve_options opt;
    rf_take window; /* frames point at win[]; never rf_take_dispose'd */
    rf_frame win[LIVE_WINDOW];
    rf_take history; /* the first LIVE_HISTORY samples, for the rest pose */
    rf_vec3 rest[RF_KJ_COUNT];
    float scale;
    float twist_offset[RF_MAX_JOINTS]; /* calibrated on the history */
    int have_offset;
    rf_rig rig;
    uint64_t body;
    int64_t last_t;
    rf_pose prev; /* the last output (have_prev) */
    int have_prev;
};

static void live_clear(rf_solve_live *ls)
{
    rf_take_dispose(&ls->history);
    rf_take_init(&ls->history, &ls->window.meta);
    ls->window.count = 0;
    ls->body = 0;
    ls->scale = 1.0f;
    ls->have_offset = 0;
    ls->have_prev = 0;
    rf_rig_template_joints(ls->rest);
}

int rf_solve_live_create(rf_solve_live **out, const rf_take_meta *meta, const char *rig_name,
                         const rf_solve_options *opt)
{
    if (meta->joint_set != RF_JOINTS_KINECT2 || meta->joint_count != RF_KJ_COUNT)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "the live solve needs a Kinect v2 take");
    const char *name = rig_name ? rig_name : "kinect";
    if (!rf_rig_is_builtin(name) || strcmp(name, "custom") == 0)
        return rf_error_set(RF_EINVAL, name, 0, 0, "the live solve needs a built-in rig");
    rf_solve_live *ls = calloc(1, sizeof *ls);
    if (!ls)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the live solve");
    snprintf(ls->rig_name, sizeof ls->rig_name, "%s", name);
    if (opt)
        ls->opt = *opt;
    else
        rf_solve_options_init(&ls->opt);
    ls->window.meta = *meta;
    ls->window.meta.face_set = RF_FACE_NONE;
    ls->window.meta.face_channel_count = 0;
    ls->window.frames = ls->win;
    int err = rf_rig_init(&ls->rig, name);
    for (size_t i = 0; err == 0 && i < LIVE_WINDOW; i++)
        err = rf_frame_init(&ls->win[i], RF_KJ_COUNT);
    if (err == 0)
        err = rf_take_init(&ls->history, &ls->window.meta);
    if (err < 0) {
        rf_solve_live_free(ls);
        return err;
    }
    live_clear(ls);
    *out = ls;
    return 0;
}

static const rf_body *live_pick(const rf_frame *frame, uint64_t id)
{
    if (!(frame->flags & RF_FRAME_BODY))
        return NULL;
    for (uint32_t b = 0; b < frame->body_count; b++) {
        const rf_body *body = &frame->bodies[b];
        if (body->state != RF_TRACK_NOT_TRACKED && body->joints && (id == 0 || body->id == id))
            return body;
    }
    return NULL;
}

/* The next window slot, the oldest sample dropped when the window is full. */
static rf_frame *live_slot(rf_solve_live *ls)
{
    if (ls->window.count < LIVE_WINDOW)
        return &ls->win[ls->window.count++];
    rf_frame oldest = ls->win[0];
    memmove(&ls->win[0], &ls->win[1], (LIVE_WINDOW - 1) * sizeof ls->win[0]);
    ls->win[LIVE_WINDOW - 1] = oldest;
    return &ls->win[LIVE_WINDOW - 1];
}

/* Grows the history while it is short and, at 1, 2, 4, ... samples and at
 * the last one, re-estimates the rest pose and the sensor's twist offsets
 * (a solve of the whole history), which the windows then keep. */
static int live_rest(rf_solve_live *ls, const rf_frame *sample)
{
    size_t n = ls->history.count;
    if (n >= LIVE_HISTORY)
        return 0;
    int err = rf_take_append(&ls->history, sample);
    if (err < 0)
        return err;
    n++;
    if ((n & (n - 1)) != 0 && n != LIVE_HISTORY)
        return 0;
    if ((err = rf_solve_rest(ls->rest, &ls->scale, &ls->history, ls->body, ls->opt.mirror)) < 0)
        return err;
    rf_solve_options opt = ls->opt;
    opt.rest = ls->rest;
    opt.rest_scale = ls->scale;
    opt.twist_offset = NULL;
    rf_motion m;
    if ((err = rf__solve_body(&m, &ls->history, ls->body, ls->rig_name, &opt, SIZE_MAX, NULL)) < 0)
        return err;
    memcpy(ls->twist_offset, m.twist_offset, sizeof ls->twist_offset);
    ls->have_offset = 1;
    rf_motion_dispose(&m);
    return 0;
}

int rf_solve_live_update(rf_solve_live *ls, const rf_frame *frame, uint64_t body_id, rf_pose *pose)
{
    const rf_body *body = live_pick(frame, body_id);
    if (!body)
        return 0;
    if (ls->body != 0 && body->id != ls->body)
        live_clear(ls);
    if (ls->window.count > 0 &&
        (frame->t_us < ls->last_t || frame->t_us - ls->last_t > LIVE_GAP_US))
        ls->window.count = 0;
    ls->body = body->id;
    ls->last_t = frame->t_us;

    rf_frame *slot = live_slot(ls);
    rf_frame_clear(slot);
    slot->t_us = frame->t_us;
    slot->flags = RF_FRAME_BODY;
    rf_body *dst = rf_frame_add_body(slot, body->id);
    dst->state = body->state;
    memcpy(dst->hand_state, body->hand_state, sizeof dst->hand_state);
    memcpy(dst->hand_conf, body->hand_conf, sizeof dst->hand_conf);
    memcpy(dst->joints, body->joints, RF_KJ_COUNT * sizeof *dst->joints);
    if (frame->flags & RF_FRAME_FACE)
        rf_face_head_apply(dst, &ls->window.meta, &frame->face, rf_quat_identity());

    int err = live_rest(ls, slot);
    if (err < 0)
        return err;
    rf_solve_options opt = ls->opt;
    opt.rest = ls->rest;
    opt.rest_scale = ls->scale;
    opt.twist_offset = ls->have_offset ? ls->twist_offset : NULL;
    rf_motion m;
    /* The warm start: the last output, while the window goes on. */
    const rf_pose *prev = ls->have_prev && ls->window.count > 1 ? &ls->prev : NULL;
    if ((err = rf__solve_body(&m, &ls->window, ls->body, ls->rig_name, &opt, ls->window.count - 1,
                              prev)) < 0)
        return err;
    rf_motion_pose(&m, m.count - 1, pose);
    ls->prev = *pose;
    ls->have_prev = 1;
    ls->rig = m.rig;
    rf_motion_dispose(&m);
    return 1;
}

const rf_rig *rf_solve_live_rig(const rf_solve_live *ls)
{
    return &ls->rig;
}

float rf_solve_live_scale(const rf_solve_live *ls)
{
    return ls->scale;
}

const rf_vec3 *rf_solve_live_rest(const rf_solve_live *ls)
{
    return ls->rest;
}

uint64_t rf_solve_live_body(const rf_solve_live *ls)
{
    return ls->body;
}

void rf_solve_live_reset(rf_solve_live *ls)
{
    live_clear(ls);
}

void rf_solve_live_free(rf_solve_live *ls)
{
    if (!ls)
        return;
    for (size_t i = 0; i < LIVE_WINDOW; i++)
        rf_frame_dispose(&ls->win[i]);
    rf_take_dispose(&ls->history);
    free(ls);
}
