/*
 * footlock_live.c - the live foot lock: feet held one solved pose at a
 * time (footlock.h, rf_footlock_live_*).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"
#include "reflecta/ground.h"
#include "reflecta/kinect.h"
#include "footlock_priv.h"
#include "ground_priv.h"

/* The live lock cannot look ahead, so its rules are causal:
 *   - the floor: the source's, else fitted to the feet seen so far from
 *     the first LIVE_FLOOR_MIN foot samples on (the feet lock from then),
 *     refitted every LIVE_FLOOR_EVERY frames until LIVE_FLOOR_US, then held;
 *   - a lock's place: the mean of the solved ankle over the contact's first
 *     LIVE_SETTLE samples (then held), not the noisy sample it lands on; its
 *     turn likewise, the toe pitched up onto the floor;
 *   - the detector's end of a contact lets go only of a foot that moved:
 *     the solved ankle (its mean over the last LIVE_SMOOTH samples) risen
 *     SOFT_FROM above the lock or SOFT_TO away across the floor (noise and
 *     the sensor's foot glitches break a stance's contact for a few frames
 *     without moving the ankle; a step lifts it); a contact that resumes
 *     while a lock lets go of a foot still at its place keeps the place;
 *   - the soft hold (SOFT_FROM..SOFT_TO) on that mean, as on whole takes;
 *   - the held ankle never above the solved one (a straight leg shortened
 *     by a centimetre bends its knee far forward) nor below the floor. */
#define LIVE_FLOOR_US     3000000 /* the floor refined over the first 3 s, then held */
#define LIVE_FLOOR_MIN    10      /* foot samples before a first floor */
#define LIVE_FLOOR_EVERY  5       /* frames between refits until then */
#define LIVE_RELEASE      4       /* frames a lock takes to let go */
#define LIVE_SETTLE       8       /* samples a new lock's place is the mean of */
#define LIVE_SMOOTH       3       /* samples the solved ankle is averaged over */
#define LIVE_HIDDEN       30      /* frames a lock holds a foot the sensor cannot see */
#define LIVE_HIDDEN_REACH 0.30f   /* m beyond the leg's length: the body walked away */
#define KEEP_BEND_MAX     0.05f   /* m the heel may turn down about the toe (keep_bend) */

typedef struct {
    int locked, release, settle, hidden;
    rf_vec3 target, sum;
    rf_quat rot;
    rf_vec3 recent[LIVE_SMOOTH]; /* the last solved ankles */
    int nrecent, head;
} live_leg;

struct rf_footlock_live {
    int mirror;
    rf_floor_fit *fit;
    int have_floor;  /* some floor to lock on */
    int floor_final; /* held from now on */
    int64_t t0;
    int started;
    unsigned frames;
    float plane[4]; /* capture space */
    float floor[4]; /* the rig's frame */
    rf_contact_detector *cd;
    rf_frame copy;
    uint64_t body;
    live_leg leg[2];
};

int rf_footlock_live_create(rf_footlock_live **out, int mirror)
{
    rf_footlock_live *fl = calloc(1, sizeof *fl);
    if (!fl || rf_floor_fit_create(&fl->fit) < 0 || rf_frame_init(&fl->copy, RF_KJ_COUNT) < 0) {
        if (fl)
            rf_floor_fit_free(fl->fit);
        free(fl);
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the foot lock");
    }
    fl->mirror = mirror;
    *out = fl;
    return 0;
}

void rf_footlock_live_free(rf_footlock_live *fl)
{
    if (!fl)
        return;
    rf_floor_fit_free(fl->fit);
    rf_contact_detector_free(fl->cd);
    rf_frame_dispose(&fl->copy);
    free(fl);
}

int rf_footlock_live_floor(const rf_footlock_live *fl, float plane[4])
{
    if (fl->have_floor)
        memcpy(plane, fl->plane, sizeof fl->plane);
    return fl->have_floor;
}

/* The floor: the source's, else fitted to the feet so far and held after
 * LIVE_FLOOR_US. 1 when there is one, 0 not yet, RF_ENOMEM. */
static int live_floor(rf_footlock_live *fl, const rf_frame *frame, const rf_take_meta *meta)
{
    if (fl->floor_final)
        return 1;
    if (!fl->started) {
        fl->started = 1;
        fl->t0 = frame->t_us;
    }
    int refit = 0;
    if (meta->has_floor) {
        memcpy(fl->plane, meta->floor, sizeof fl->plane);
        fl->floor_final = refit = 1;
    } else {
        if (rf_floor_fit_add(fl->fit, frame, meta) < 0)
            return RF_ENOMEM;
        int last = frame->t_us - fl->t0 >= LIVE_FLOOR_US;
        if (rf_floor_fit_count(fl->fit) >= LIVE_FLOOR_MIN &&
            (last || !fl->have_floor || ++fl->frames % LIVE_FLOOR_EVERY == 0) &&
            rf_floor_fit_solve(fl->fit, fl->plane) == 0) {
            refit = 1;
            fl->floor_final = last;
        }
    }
    if (!refit)
        return fl->have_floor;
    rf_ground_plane_to_export(fl->floor, fl->plane, fl->mirror);
    if (!fl->cd && rf_contact_detector_create(&fl->cd, fl->plane, NULL) < 0)
        return RF_ENOMEM;
    rf__contact_detector_set_plane(fl->cd, fl->plane);
    fl->have_floor = 1;
    return 1;
}

/* rot, pitched about the ankle at p so that the toe is not below the
 * floor (its direction across the floor kept). */
static rf_quat toe_onto_floor(const floor_ctx *fc, const rf_rig *rig, const leg *l, rf_vec3 p,
                              rf_quat rot)
{
    rf_vec3 v = rf_quat_rotate(rot, rig->bones[l->toe].offset);
    float len = rf_vec3_length(v), vn = rf_vec3_dot(v, fc->n), ah = height(fc, p);
    rf_vec3 vh = rf_vec3_sub(v, rf_vec3_scale(fc->n, vn));
    if (ah + vn >= 0 || len < 1e-4f || rf_vec3_length(vh) < 1e-4f || ah < 0)
        return rot;
    float want = -ah < -len ? -len : -ah;
    float hl = sqrtf(len * len - want * want);
    rf_vec3 v2 = rf_vec3_add(rf_vec3_scale(rf_vec3_normalize(vh), hl), rf_vec3_scale(fc->n, want));
    return rf_quat_normalize(rf_quat_mul(rf_quat_from_to(v, v2), rot));
}

/* One leg of a live pose: the lock's weight, after its state is moved on
 * by the contact on (or not) at time t and the solved ankle. */
static float live_leg_step(live_leg *lg, const floor_ctx *fc, const rf_rig *rig, const leg *l,
                           int on, int hidden, rf_vec3 hip, rf_vec3 ankle, rf_quat foot_rot)
{
    /* A lock whose foot the sensor cannot see (both its joints guessed:
     * the far leg of a side view) holds on for LIVE_HIDDEN frames while the
     * leg can reach it: the solved foot is the guess, thrown about by
     * centimetres a frame, and the detector says nothing. */
    if (hidden && lg->locked) {
        lg->hidden++;
        if (lg->hidden <= LIVE_HIDDEN &&
            rf_vec3_distance(hip, lg->target) <= l->a + l->b + LIVE_HIDDEN_REACH)
            return 1.0f;
        lg->locked = 0;
        lg->release = LIVE_RELEASE;
    } else if (!hidden) {
        lg->hidden = 0;
    }
    lg->recent[lg->head] = ankle;
    lg->head = (lg->head + 1) % LIVE_SMOOTH;
    lg->nrecent += lg->nrecent < LIVE_SMOOTH;
    rf_vec3 mean = rf_vec3_make(0, 0, 0);
    for (int i = 0; i < lg->nrecent; i++)
        mean = rf_vec3_add(mean, lg->recent[i]);
    mean = rf_vec3_scale(mean, 1.0f / (float)lg->nrecent);
    float d = rf_vec3_distance(on_floor(fc, mean), on_floor(fc, lg->target));
    if (on) {
        /* A new lock, unless the last one is letting go of a foot still at
         * its place (a break of noise); and a new place for a foot that
         * slid away from its lock and stands again. */
        if ((!lg->locked && !(lg->release > 0 && d <= SOFT_FROM)) || (lg->locked && d > SOFT_TO)) {
            lg->settle = 0;
            lg->sum = rf_vec3_make(0, 0, 0);
            lg->rot = foot_rot;
        }
        lg->locked = 1;
        lg->release = 0;
        if (lg->settle < LIVE_SETTLE) {
            lg->settle++;
            lg->sum = rf_vec3_add(lg->sum, ankle);
            lg->target = rf_vec3_scale(lg->sum, 1.0f / (float)lg->settle);
            lg->rot = toe_onto_floor(fc, rig, l, lg->target,
                                     rf_quat_slerp(lg->rot, foot_rot, 1.0f / (float)lg->settle));
        }
    } else if (lg->locked &&
               (height(fc, mean) - height(fc, lg->target) > SOFT_FROM || d > SOFT_TO)) {
        /* The detector's break lets go of a foot that rose from its lock or
         * left it (the soft hold lets go across the floor); one that stays
         * is held (noise, a glitch of the sensor's foot). */
        lg->locked = 0;
        lg->release = LIVE_RELEASE;
    }
    float w = lg->locked        ? 1.0f
              : lg->release > 0 ? smoothstep((float)lg->release-- / (float)(LIVE_RELEASE + 1))
                                : 0.0f;
    return w * soft_hold(fc, mean, lg->target);
}

/* A lock's target nearer the hip than the solved ankle: the heel lowered
 * about the toe (which stays) until the ankle is as far from the hip as
 * the solved one, so the knee bends no more than the solve bends it. Live,
 * the rig's legs are still being measured and the solved ankle can drift
 * centimetres from a lock placed seconds ago; a straight leg shortened by
 * a centimetre bends its knee far forward. */
static void keep_bend(const floor_ctx *fc, const rf_rig *rig, const leg *l, rf_vec3 hip,
                      rf_vec3 ankle, leg_sample *ls)
{
    float want = rf_vec3_distance(hip, ankle), full = REACH * (l->a + l->b);
    want = want < full ? want : full;
    if (rf_vec3_distance(hip, ls->target) >= want)
        return;
    rf_vec3 off = rf_quat_rotate(ls->target_rot, rig->bones[l->toe].offset);
    rf_vec3 toe = rf_vec3_add(ls->target, off), g = ls->target;
    float len = rf_vec3_length(off);
    if (!rf__footlock_pivot_ankle(&g, hip, want, toe, len, fc->n) || height(fc, g) < 0 ||
        rf_vec3_distance(g, ls->target) > KEEP_BEND_MAX)
        return;
    rf_vec3 to = rf_vec3_sub(toe, g);
    ls->target_rot = rf_quat_normalize(rf_quat_mul(rf_quat_from_to(off, to), ls->target_rot));
    ls->target = g;
}

/* 1 when neither the Ankle nor the Foot of the performer's leg side
 * (RF_LEFT, RF_RIGHT) of body body_id is Tracked in frame. */
static int leg_hidden(const rf_frame *frame, uint64_t body_id, int side)
{
    int ankle = side == RF_LEFT ? RF_KJ_ANKLE_LEFT : RF_KJ_ANKLE_RIGHT;
    for (uint32_t b = 0; b < frame->body_count; b++)
        if (frame->bodies[b].id == body_id)
            return frame->bodies[b].joints[ankle].state != RF_TRACK_TRACKED &&
                   frame->bodies[b].joints[ankle + 1].state != RF_TRACK_TRACKED;
    return 0;
}

int rf_footlock_live_apply(rf_footlock_live *fl, const rf_rig *rig, const rf_frame *frame,
                           const rf_take_meta *meta, uint64_t body_id, rf_pose *pose)
{
    if (meta->joint_set != RF_JOINTS_KINECT2 || !(frame->flags & RF_FRAME_BODY) ||
        frame->joint_count_ != RF_KJ_COUNT)
        return 0;
    int rc = live_floor(fl, frame, meta);
    if (rc <= 0)
        return rc;
    if (body_id != fl->body) { /* another performer: nothing held */
        memset(fl->leg, 0, sizeof fl->leg);
        fl->body = body_id;
    }
    rf_frame_copy(&fl->copy, frame);
    rf_contact_detector_update(fl->cd, &fl->copy);
    uint8_t contact = 0;
    for (uint32_t b = 0; b < fl->copy.body_count; b++)
        if (fl->copy.bodies[b].id == body_id)
            contact = fl->copy.bodies[b].contact;
    floor_ctx fc = {fl->floor, rf_vec3_make(fl->floor[0], fl->floor[1], fl->floor[2])};
    rf_vec3 wp[RF_MAX_JOINTS];
    rf_quat wr[RF_MAX_JOINTS];
    /* Once: a leg's IK moves only its own bones, never the other leg's. */
    rf_rig_fk(rig, pose, wp, wr);
    int applied = 0;
    for (int k = 0; k < 2; k++) {
        leg l = rf__footlock_leg_of(rig, k);
        if (l.up < 0)
            continue;
        int perf = fl->mirror ? 1 - k : k;
        int on = (contact & (perf == RF_LEFT ? RF_CONTACT_LEFT : RF_CONTACT_RIGHT)) != 0;
        int hidden = leg_hidden(frame, body_id, perf);
        leg_sample ls;
        ls.ankle = wp[l.foot];
        ls.foot_rot = wr[l.foot];
        live_leg *lg = &fl->leg[k];
        float w = live_leg_step(lg, &fc, rig, &l, on, hidden, wp[l.up], ls.ankle, ls.foot_rot);
        /* Held across the floor; never above the solved ankle (a straight
         * leg shortened by a centimetre bends its knee far forward), never
         * below the floor. */
        rf_vec3 hold = lg->target;
        float over = height(&fc, hold) - height(&fc, ls.ankle);
        if (over > 0)
            hold = rf_vec3_sub(hold, rf_vec3_scale(fc.n, over));
        ls.target = rf_vec3_lerp(ls.ankle, hold, w);
        ls.target_rot = rf_quat_slerp(ls.foot_rot, lg->rot, w);
        float low = rf__footlock_foot_low(&fc, rig, &l, ls.target, ls.target_rot);
        if (low < 0)
            ls.target = rf_vec3_add(ls.target, rf_vec3_scale(fc.n, -low));
        if (w > 0)
            keep_bend(&fc, rig, &l, wp[l.up], ls.ankle, &ls);
        if (w <= 0 && low >= 0)
            continue;
        rf__footlock_ik(rig, pose->local, &l, &ls, wp, wr, fc.n);
        applied = 1;
    }
    return applied;
}
