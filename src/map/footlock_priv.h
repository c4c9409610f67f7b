/*
 * footlock_priv.h - what the whole-take foot lock (footlock.c) shares with
 * the live one (footlock_live.c): a leg of a built-in rig, the floor, the
 * soft hold and the two-bone IK (not public).
 */
#ifndef REFLECTA_FOOTLOCK_PRIV_H
#define REFLECTA_FOOTLOCK_PRIV_H

#include "reflecta/footlock.h"
#include "reflecta/math.h"
#include "reflecta/skeleton.h"

#define REACH 0.9995f /* of the leg's length: the knee never quite straight */
/* A lock lets go, smoothly, of a solved ankle (its mean over +-SOFT_SPAN
 * samples) that leaves it across the floor by SOFT_FROM to SOFT_TO (m): a
 * foot that starts its step before the contact ends (heel off, a late
 * detection) or a contact that was no stance is followed, so a lock
 * removes only what is smaller: noise and skate. */
#define SOFT_FROM 0.03f
#define SOFT_TO   0.08f
#define SOFT_SPAN 2

/* The bones of one leg. */
typedef struct {
    int up, low, foot, toe; /* bone indices; up < 0: no leg */
    float a, b;             /* upper and lower leg lengths */
} leg;

/* The floor: n . p + plane[3] = 0, n the unit up. */
typedef struct {
    const float *plane;
    rf_vec3 n;
} floor_ctx;

static inline float height(const floor_ctx *fc, rf_vec3 p)
{
    return rf_vec3_dot(fc->n, p) + fc->plane[3];
}

static inline rf_vec3 on_floor(const floor_ctx *fc, rf_vec3 p)
{
    return rf_vec3_sub(p, rf_vec3_scale(fc->n, height(fc, p)));
}

/* Per leg and sample: FK of the ankle, the foot's world rotation, the toe
 * offset from the ankle, the hip. */
typedef struct {
    rf_vec3 ankle, hip;
    rf_quat foot_rot;
    /* the target */
    rf_vec3 target;
    rf_quat target_rot;
    float w;    /* lock weight 0..1 */
    int active; /* IK to run */
} leg_sample;

static inline float smoothstep(float x)
{
    x = x < 0 ? 0 : x > 1 ? 1 : x;
    return x * x * (3 - 2 * x);
}

/* How much of a lock holds an ankle at p whose lock is at q across the
 * floor: 1 within SOFT_FROM, 0 beyond SOFT_TO. */
static inline float soft_hold(const floor_ctx *fc, rf_vec3 p, rf_vec3 q)
{
    float d = rf_vec3_distance(on_floor(fc, p), on_floor(fc, q));
    return 1.0f - smoothstep((d - SOFT_FROM) / (SOFT_TO - SOFT_FROM));
}

/* The bones of leg side (RF_LEFT, RF_RIGHT) of a built-in rig; up < 0: none. */
leg rf__footlock_leg_of(const rf_rig *rig, int side);
/* Two-bone IK of leg l towards s->target, s->target_rot: local gets the
 * upper and lower leg's and the foot's rotations; wp, wr the pose's FK;
 * up the floor's normal. */
void rf__footlock_ik(const rf_rig *rig, rf_quat *local, const leg *l, const leg_sample *s,
                     const rf_vec3 *wp, const rf_quat *wr, rf_vec3 up);
/* The heel turned about the toe: the ankle at distance len from the toe P
 * and reach from the hip H, in the foot's upright plane (through P, the
 * ankle *ankle and up: the ankle does not swing sideways), the one of the
 * two nearest *ankle: into *ankle, 1; 0 (untouched) where there is none. */
int rf__footlock_pivot_ankle(rf_vec3 *ankle, rf_vec3 H, float reach, rf_vec3 P, float len,
                             rf_vec3 up);
/* The lowest height of a foot with its ankle at p turned by r. */
float rf__footlock_foot_low(const floor_ctx *fc, const rf_rig *rig, const leg *l, rf_vec3 p,
                            rf_quat r);

#endif
