/*
 * solve_live.c - the bone solve one frame at a time (solve_live.h): a
 * rest pose from the body's samples so far (re-estimated often while they
 * are few, then less often), then the solve over a sliding window of the
 * last samples, of which the newest is the output.
 */
#include "reflecta/solve_live.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/kinect.h"
#include "reflecta/sys/error.h"
#include "solve_priv.h"

#define LIVE_WINDOW  10      /* samples solved per frame: 1/3 s at 30 fps */
#define LIVE_HISTORY 150     /* samples the twist offsets are calibrated on: 5 s */
#define LIVE_GAP_US  1000000 /* a longer gap starts the window over */
/* The rest pose (bone lengths, the pelvis's and the shoulders' shapes) is
 * re-estimated from every sample so far: every LIVE_REST_EARLY samples in
 * the first LIVE_HISTORY, then every n / LIVE_REST_SHARE (at least
 * LIVE_REST_EARLY) up to LIVE_REST_MAX samples (60 s; held after). A rest
 * pose from the first samples, held from the 1st, 2nd, 4th, ... sample on
 * as before, was 0.1 cm worse than the whole take's on the shared captures
 * (KinectReader_joints 1.24 against 1.07 cm, Ges06 0.91 against 0.78,
 * bench/solve --live --filter none), most of it in the first 2 s; this
 * schedule brings the live solve within 0.07 cm of the whole take there.
 * Its cost stays bounded: an estimate costs about 2.5 us a sample, so
 * about 2.5 * LIVE_REST_SHARE us a frame once the history is long; every
 * 8 samples early rather than 4 halves the cost of the first 5 s for
 * 0.01 cm, paying for the fit's extra iterations on the live sample
 * (FIT_ITERATIONS_LIVE in solve.c). */
#define LIVE_REST_EARLY 8
#define LIVE_REST_SHARE 32
#define LIVE_REST_MAX   1800
#define LIVE_EASE_LEGS  0.05f

struct rf_solve_live {
    char rig_name[32];
    rf_solve_options opt;
    rf_take window; /* frames point at win[]; never rf_take_dispose'd */
    rf_frame win[LIVE_WINDOW];
    rf_take history;           /* the first LIVE_REST_MAX samples, for the rest pose */
    size_t next_rest;          /* the history's length at the next estimate */
    rf_vec3 rest[RF_KJ_COUNT]; /* in use: eased toward the estimate */
    float scale;
    rf_vec3 est[RF_KJ_COUNT]; /* the latest estimate */
    float est_scale;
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
    ls->next_rest = 0;
    ls->body = 0;
    ls->scale = ls->est_scale = 1.0f;
    ls->have_offset = 0;
    ls->have_prev = 0;
    rf_rig_template_joints(ls->rest);
    memcpy(ls->est, ls->rest, sizeof ls->est);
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

/* Grows the history up to LIVE_REST_MAX samples and re-estimates the rest
 * pose on the schedule above; at 1, 2, 4, ... samples and at the
 * LIVE_HISTORY-th, also the sensor's twist offsets (a solve of the whole
 * history), which the windows then keep. */
static int live_rest(rf_solve_live *ls, const rf_frame *sample)
{
    size_t n = ls->history.count;
    if (n >= LIVE_REST_MAX)
        return 0;
    int err = rf_take_append(&ls->history, sample);
    if (err < 0)
        return err;
    n++;
    int twist = n <= LIVE_HISTORY && ((n & (n - 1)) == 0 || n == LIVE_HISTORY);
    if (!twist && n < ls->next_rest)
        return 0;
    size_t step = n <= LIVE_HISTORY ? LIVE_REST_EARLY : n / LIVE_REST_SHARE;
    ls->next_rest = n + (step > LIVE_REST_EARLY ? step : LIVE_REST_EARLY);
    if ((err = rf_solve_rest(ls->est, &ls->est_scale, &ls->history, ls->body, ls->opt.mirror)) < 0)
        return err;
    if (!twist)
        return 0;
    memcpy(ls->rest, ls->est, sizeof ls->rest); /* the twist offsets are for this rest */
    ls->scale = ls->est_scale;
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

/* The rest pose in use follows the latest estimate: at once, but for the
 * legs' joints below the hips, which ease toward it (LIVE_EASE_LEGS of the
 * way a frame). A foot the lock holds moves with its leg's lengths: taken
 * at once, the estimates of the first seconds raised the live foot skate
 * on Ges02 from 0.90 to 1.20 cm/s; eased, it stays at 0.9 to 1.0. */
static void live_ease(rf_solve_live *ls)
{
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        int leg = k >= RF_KJ_KNEE_LEFT && k <= RF_KJ_FOOT_RIGHT && k != RF_KJ_HIP_RIGHT;
        ls->rest[k] = leg ? rf_vec3_lerp(ls->rest[k], ls->est[k], LIVE_EASE_LEGS) : ls->est[k];
    }
    ls->scale = ls->est_scale;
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
    live_ease(ls);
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
