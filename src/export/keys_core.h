/*
 * keys_core.h - what the keyframe reducer's files share (not public):
 * keys.c (the driver, rf_keys_reduce), keys_curve.c (curves evaluated as
 * the targets do; step 1), keys_fit.c (Hermite values and slopes fitted
 * to the samples), keys_fk.c (the rig's FK: check, add back, prune).
 */
#ifndef REFLECTA_KEYS_CORE_H
#define REFLECTA_KEYS_CORE_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/keys.h"

#define KEYS_MARGIN        0.97 /* the share of the bound checks aim at */
#define KEYS_MARGIN_LINEAR 0.88 /* the same for LINEAR (glTF): 0.9 in Blender */
#define KEYS_MAX_PASSES    400
#define KEYS_SLOPE_DIGITS  4
#ifndef KEYS_SLOPE_DECIMALS
#define KEYS_SLOPE_DECIMALS 3
#endif
#ifndef KEYS_LINEAR_FIT
#define KEYS_LINEAR_FIT 1 /* LINEAR pruning also tries fitted values */
#endif
#define KEYS_VALUE_PASSES 40 /* passes with fitted values before the samples' */
#ifndef KEYS_FIT_VALUES
#define KEYS_FIT_VALUES 1
#endif
#define KEYS_SHARE 1.0 /* a curve's share of the bound in step 1 */

enum { KC_ROT, KC_POS, KC_SCALAR };

typedef struct {
    int kind, comps;
    const float *v;  /* frames * comps */
    const float *e;  /* RF_KEYS_EULER rotations: frames * 3 angles, degrees */
    float *slope;    /* frames * comps slopes, used at the keys (fitted) */
    float *dense;    /* frames * comps slopes of the samples (rf_keys_slope) */
    float *kv;       /* frames * comps values, used at the keys (fitted, else the samples) */
    int fitv;        /* 1: the keys' values are fitted too (Hermite rotations, positions) */
    uint8_t *key;    /* frames flags */
    uint32_t *prev;  /* frames: the last key <= k (step 2) */
    uint32_t *next;  /* frames: the first key >= k (step 2) */
    float *cand;     /* frames: the score of adding a key here (step 2) */
    double tol;      /* step 1 bound: radians, metres or units */
    uint8_t *ckey;   /* step 4: frames * comps, the component curves' keys */
    uint32_t *cprev; /* frames * comps: the component's last key <= k */
    uint32_t *cnext; /* frames * comps: its first key >= k */
    float *cslope;   /* frames * comps: the component curves' slopes */
    int full;        /* 1: keyed at every frame (keys_dense.c), not pruned */
} keys_curve;

typedef struct {
    const rf_keys_input *in;
    size_t n;
    keys_curve *c; /* bones rotation curves, then the position, then the scalars */
    size_t count;
    int comps; /* 1: rf__keys_pose poses from the component curves (step 4) */
} keys_ctx;

typedef struct {
    double p[3];
    double q[4];
} keys_xform;

/* The share of the bound every FK check aims at. */
double rf__keys_margin(const rf_keys_input *in);

/* keys_curve.c */

/* The curve at frame k between its keys a <= k <= b, into out[comps];
 * alt (LINEAR rotations) gets the slerp where out gets the nlerp. */
void rf__keys_eval(const keys_ctx *x, const keys_curve *c, size_t a, size_t b, size_t k,
                   double out[4], double alt[4]);
/* Angle between unit quaternions (double and sample), radians. */
double rf__keys_qangle(const double q[4], const float *r);
/* The curve's error at frame k between keys a and b. */
double rf__keys_error(const keys_ctx *x, const keys_curve *c, size_t a, size_t b, size_t k);
/* 1 when frame k must stay a key of curve c. */
int rf__keys_fixed(const keys_ctx *x, const keys_curve *c, size_t k);
/* Step 1: top down, every span split at its worst frame beyond c->tol. */
int rf__keys_reduce_curve(const keys_ctx *x, keys_curve *c);

/* The component curves of c at frame k (step 4), quaternions normalized. */
void rf__keys_eval_comps(const keys_ctx *x, const keys_curve *c, size_t k, double out[4]);

/* keys_fit.c */

/* A slope rounded to KEYS_SLOPE_DIGITS significant digits. */
float rf__keys_round(double v);
/* Fits c's keys: values and slopes (c->fitv), or slopes alone. */
int rf__keys_refit(const keys_ctx *x, keys_curve *c);
/* After the key between a and b is dropped: refits a's and b's slopes
 * over pa..nb, the others held. */
void rf__keys_refit2(const keys_ctx *x, keys_curve *c, size_t pa, size_t a, size_t b, size_t nb);
/* The same on component i of the component curves (cslope). */
void rf__keys_refit2c(const keys_ctx *x, keys_curve *c, int i, size_t pa, size_t a, size_t b,
                      size_t nb);
/* LINEAR: the values of a and b fitted over pa..nb (keys.c's pruning). */
void rf__keys_refit_linear(const keys_ctx *x, keys_curve *c, size_t pa, size_t a, size_t b,
                           size_t nb);
/* The same for values and slopes. */
void rf__keys_refit4(const keys_ctx *x, keys_curve *c, size_t pa, size_t a, size_t b, size_t nb);

/* keys_fk.c */

/* Poses frame k from the samples (reduced 0) or the reduced curves. */
void rf__keys_pose(const keys_ctx *x, size_t k, int reduced, int variant, keys_xform *w,
                   double *local, double *pos_err);
/* One FK pass over every frame; scores where keys should come back.
 * Returns the frames out of bound; worst errors in *mm, *deg. */
size_t rf__keys_check(keys_ctx *x, const keys_xform *orig, const rf_keys_options *opt,
                      keys_xform *w, double *local, double *mm, double *deg);
/* Adds the best-scored frame of every span back as a key; the count added. */
size_t rf__keys_add_back(keys_ctx *x);
/* 1 when frame k posed from the reduced curves is within lim_m, lim_r. */
int rf__keys_frame_ok(const keys_ctx *x, const keys_xform *orig, size_t k, double lim_m,
                      double lim_r, keys_xform *w, double *local);
/* Step 3: drops the keys that are not needed; the count dropped. */
size_t rf__keys_prune(keys_ctx *x, const keys_xform *orig, const rf_keys_options *opt, double share,
                      keys_xform *w, double *local);

/* keys_dense.c */

/* Step 5 (rf_keys_input.dense): the curves keyed at most frames keyed at
 * every frame, where that takes fewer bytes; *mm, *deg get the worst
 * errors when anything changed. 0 or RF_ENOMEM. */
int rf__keys_dense(keys_ctx *x, const keys_xform *orig, const rf_keys_options *opt, keys_xform *w,
                   double *local, double *mm, double *deg);

/* keys_comp.c */

/* Step 4: the component curves, from the curves' keys with the keys that
 * are not needed dropped one component at a time. Returns 0 or
 * RF_ENOMEM. */
int rf__keys_components(keys_ctx *x, const keys_xform *orig, const rf_keys_options *opt,
                        keys_xform *w, double *local);

#endif
