/**
 * @file
 * keys.h - keyframe reduction for the animation exporters (Unity .anim,
 * glTF, FBX), with an error bound on the forward kinematics of the whole
 * rig rather than on each curve.
 *
 * The input is a rig motion sampled at frames (times in seconds): one
 * local rotation curve a bone (unit quaternions, sign-continuous), the
 * root bone's local translation, and optional scalar curves (blend
 * shapes). The result keeps, per curve, a subset of the frames as keys,
 * with the slopes a Hermite evaluator needs, such that evaluating every
 * curve between its keys the way the target does and posing the rig (FK)
 * puts every joint, End Sites included, within opt->mm millimetres and
 * its world rotation within opt->deg degrees of the pose at every input
 * frame. Scalar curves stay within opt->scalar of their samples.
 *
 * How the targets evaluate between keys a and b (dt = t_b - t_a):
 *   RF_KEYS_HERMITE  each component by the cubic Hermite rule with the
 *                    keys' slopes (Unity's AnimationCurve with
 *                    tangentMode 0 and weightedMode 0; glTF CUBICSPLINE
 *                    with tangents slope * dt), quaternions normalized;
 *   RF_KEYS_LINEAR   positions and scalars lerped, rotations slerped (the
 *                    glTF rule) or lerped component-wise and normalized
 *                    (Blender's quaternion curves): both are checked, so
 *                    the bound holds for either;
 *   RF_KEYS_EULER    positions and scalars lerped, rotations as three
 *                    Euler angle curves lerped each (FBX's linear keys
 *                    on Lcl Rotation, RotationOrder XYZ: R = Rz Ry Rx),
 *                    in->euler holding the angles of in->rot's samples;
 *                    also checked: the keys' quaternions lerped and
 *                    normalized (Blender's import of FBX keys).
 * Keys are never removed at frames flagged in in->fixed (the edges of a
 * dropped-frame gap: rf_keys_gap_frames), at the frames in->fixed_bits
 * flags for the curves in->curve_bits puts in that group (the edges of a
 * foot contact, rf_keys_edge_frames, on the curves that pose that foot),
 * nor at the first and last frame; only a curve that holds one value at every frame
 * is written with its two end keys alone (it is the same curve at every
 * time). Under RF_KEYS_HERMITE the keys' values and slopes are fitted to
 * the samples between them (least squares; quaternion keys kept unit), so
 * a writer writes rf_keys_curve.value, not the samples; under
 * RF_KEYS_LINEAR the values are the samples (rounded to rot_quantum),
 * but where pruning dropped a key with its neighbours' values fitted to
 * the frames around them (least squares), so a writer writes
 * rf_keys_curve.value there too.
 */
#ifndef REFLECTA_KEYS_H
#define REFLECTA_KEYS_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/math.h"

RF_BEGIN_DECL

/** The interpolation a reduced curve's keys assume. */
typedef enum { RF_KEYS_HERMITE = 0, RF_KEYS_LINEAR = 1, RF_KEYS_EULER = 2 } rf_keys_interp;

/** Options of keyframe reduction (rf_keys_options_parse). */
typedef struct {
    int all;    /**< 1: keep every key (--keys all) */
    double deg; /**< FK rotation bound, degrees (default 0.5) */
    double mm;  /**< FK position bound, millimetres (default 1) */
    double
        scalar; /**< scalar-curve bound, in the curves' own units (default 0.5: 0..100 weights) */
} rf_keys_options;

/** Defaults: reduce at 0.5 degrees and 1 mm, scalar curves at 0.5. */
RF_EXTERN void rf_keys_options_init(rf_keys_options *opt);
/**
 * Parses the --keys option: "all", "reduce", "reduce:DEG" or
 * "reduce:DEG,MM" (DEG 0.001..45, MM 0.001..1000). Returns 0, or RF_EINVAL
 * with rf_error_last() naming the bad part; *opt is untouched on error.
 */
RF_EXTERN int rf_keys_options_parse(rf_keys_options *opt, const char *spec);

/** The curves a reduction works on. */
typedef struct {
    rf_keys_interp interp; /**< the interpolation between keys */
    size_t frames;         /**< >= 1 */
    const double *t;       /**< frames times, seconds, strictly increasing */
    size_t bones;          /**< rig bones, parents first (End Sites included) */
    const int *parent;     /**< bones entries: -1 for the root, else < own index */
    const rf_vec3 *offset; /**< bones rest translations from the parent, metres */
    /** bones * frames * 4 local rotations (x, y, z, w), bone-major: bone b
     * frame k at rot[(b * frames + k) * 4]. */
    const float *rot;
    /** bones flags, 1: the bone's rotation is a curve to reduce; others are
     * posed from rot as they are (End Sites, bones the output leaves out).
     * NULL: every bone. */
    const uint8_t *animated;
    /** RF_KEYS_EULER: bones * frames * 3 angles (x, y, z), degrees,
     * bone-major like rot and unwrapped (no jumps of whole turns). */
    const float *euler;
    const float *root_pos; /**< frames * 3: bone 0's translation (offset included); NULL: none */
    size_t scalars;        /**< scalar curves */
    const float *scalar;   /**< scalars * frames, curve-major */
    const uint8_t *fixed;  /**< frames flags, 1: a key on every curve here; NULL: none */
    /** Keys on some curves only (foot contacts: the curves that pose that
     * foot): frames entries of group bits, and bones + 1 entries (the root
     * position last) of the groups each curve is in; a curve keeps a key
     * at frame k when fixed_bits[k] & curve_bits[curve]. NULL: none. */
    const uint8_t *fixed_bits;
    const uint8_t *curve_bits; /**< see fixed_bits */
    /** 1 (RF_KEYS_HERMITE): each component of the rotation and position
     * curves also gets keys of its own (Unity's editor curves, one curve a
     * component): a subset of the curve's keys, with their values, such
     * that every key of the curve is a key of at least one component (the
     * curve's keys are the union of its components', as Unity combines
     * them) and the rig posed from the component curves, each evaluated
     * alone by the Hermite rule with the component slopes
     * (rf_keys_curve.cslope) and the quaternions normalized, is within the
     * bound at every frame too. Fixed keys stay on every component. */
    int components;
    /** > 0 (RF_KEYS_LINEAR): the rotation keys' components are written
     * rounded to multiples of this (glTF's normalized SHORTs: 1 / 32767),
     * and the bound holds for the rounded keys (not with opt->all). 0: as
     * they are. */
    double rot_quantum;
    /** 1 (RF_KEYS_LINEAR): a curve whose keys cost more bytes than a key at
     * every frame with the times shared (glTF: 4-byte times, 2-byte
     * rounded rotation components, else 4-byte floats; a rotation keyed
     * at over 2/3 of the frames) is keyed at every frame, at the samples'
     * values, when the rig stays within the bound so; the other curves
     * are then pruned again with the bound the dense ones leave. */
    int dense;
} rf_keys_input;

/** One reduced curve: count keys at frames frame[] (increasing), and for
 * RF_KEYS_HERMITE the slope of each component at each key (per second,
 * comps values a key; in and out slopes are the same). */
typedef struct {
    size_t count;    /**< keys kept */
    int comps;       /**< components a key (4: a rotation, 3: a translation, 1: a scalar) */
    uint32_t *frame; /**< count: the frame of each key */
    float *value;    /**< count * comps: the keys' values (fitted, see above) */
    float *slope;    /**< RF_KEYS_HERMITE: count * comps slopes, per second (see above) */
    /** rf_keys_input.components: count * comps flags, 1 where key i is a
     * key of component c's own curve (at cmask[i * comps + c]); NULL
     * otherwise (every component has every key). */
    uint8_t *cmask;
    float *cslope; /**< with cmask: the component curves' slopes (count * comps) */
} rf_keys_curve;

/** The keys a reduction kept. */
typedef struct {
    rf_keys_curve *rot;    /**< in->bones curves (count 0 for bones not animated) */
    rf_keys_curve pos;     /**< the root translation (count 0 without root_pos) */
    rf_keys_curve *scalar; /**< in->scalars curves */
    size_t keys;           /**< keys kept over every curve */
    size_t keys_all;       /**< keys with every frame kept */
    double worst_mm;       /**< largest FK position error at any frame, mm */
    double worst_deg;      /**< largest FK rotation error, degrees */
    double worst_scalar;   /**< largest scalar error */
    double worst_comp_mm;  /**< rf_keys_input.components: the FK from the component curves, mm */
    double worst_comp_deg; /**< the same, degrees */
    int passes;            /**< FK checks run (keys added back after each but the last) */
} rf_keys_result;

/**
 * Reduces in's curves under opt (NULL: defaults; opt->all keeps every
 * frame). Returns 0, or RF_EINVAL (bad input) / RF_ENOMEM. Free with
 * rf_keys_result_dispose.
 */
RF_EXTERN int rf_keys_reduce(rf_keys_result *out, const rf_keys_input *in,
                             const rf_keys_options *opt);
/** Releases what @p res holds (the struct itself is the caller's). */
RF_EXTERN void rf_keys_result_dispose(rf_keys_result *res);

/**
 * The slope at frame k of a sampled curve (component v[i * stride], times
 * t): the central difference (v[k+1] - v[k-1]) / (t[k+1] - t[k-1]), one
 * sided at the ends, 0 for a single frame. What rf_keys_reduce gives its
 * keys, and what a writer of every frame (--keys all) should write.
 */
RF_EXTERN float rf_keys_slope(const float *v, size_t stride, const double *t, size_t n, size_t k);

/**
 * ORs bit into bits[frames] at the frames on either side of start and of
 * end (times t, increasing; microseconds): the last frame before start
 * and the first at or after it, the last at or before end and the first
 * after it, so that no key span reaches across an edge of [start, end]
 * (a foot contact).
 */
RF_EXTERN void rf_keys_edge_frames(uint8_t *bits, uint8_t bit, const int64_t *t, size_t frames,
                                   int64_t start, int64_t end);

/**
 * Flags in fixed[frames] the frames at times t (microseconds, increasing)
 * at the edges of a dropped-frame gap: where the samples sample_t (count
 * times, increasing) around a run of frames are more than gap_us apart,
 * the frame just before the run and the frame just after it, so that no
 * key span reaches across the gap. Flags are OR-ed in (1).
 */
RF_EXTERN void rf_keys_gap_frames(uint8_t *fixed, const int64_t *t, size_t frames,
                                  const int64_t *sample_t, size_t count, int64_t gap_us);

/**
 * One key set for comps scalar curves interpolated linearly at the
 * samples' values (a glTF morph weights channel: one sampler keys every
 * target): flags in key[frames] the frames kept, such that every curve
 * stays within tol of its samples v (frame-major: frame k's values at
 * v[k * comps]) at every frame; the first and last frame and those
 * flagged in fixed (NULL: none) are kept. Returns the keys kept, or
 * RF_EINVAL / RF_ENOMEM.
 */
RF_EXTERN long rf_keys_reduce_set(uint8_t *key, const float *v, size_t frames, size_t comps,
                                  const double *t, double tol, const uint8_t *fixed);

RF_END_DECL

#endif
