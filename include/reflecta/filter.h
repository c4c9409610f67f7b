/**
 * @file
 * filter.h - noise filters for tracked joints and face weights.
 *
 * Two layers:
 *
 *   1. Primitives: small state structs the caller allocates (init/reset,
 *      nothing to dispose), one sample in, one filtered sample out, constant
 *      time, no allocation. The original Reflecta's filters (averaging
 *      queue, DESP, quaternion DESP with its presets), the Kinect SDK's Holt
 *      joint filter, the 1 Euro filter and a constant-acceleration Kalman
 *      filter. A non-finite input (or a zero quaternion) is ignored: the state
 *      is left as it was and the last output is returned again, so one bad
 *      sample never poisons a filter.
 *
 *   2. The chain (rf_chain, opaque): a sequence of stages parsed from one
 *      text syntax shared by every command, applied in place to whole frames
 *      with per-body (by tracking id), per-joint state, allocated once when
 *      the chain is parsed. Stages are causal (live use, rf_chain_apply) or
 *      offline (the zero-lag smoother, which needs the whole take:
 *      rf_chain_apply_take).
 *
 * Chain syntax: stages separated by ';', each NAME or NAME:PARAMS with
 * PARAMS a ','-separated list of key=value; a first bare value sets the
 * stage's first parameter ("average:8"). "none" is the empty chain and
 * "live" expands to RF_FILTER_DEFAULT_LIVE. Examples:
 *   desp:alpha=0.33,predict=1      qdesp:preset=high       average:8
 *   oneeuro:mincutoff=1,beta=0.5   outlier;fill;holt:preset=sdk18
 *   offline                        none
 * `reflecta filters` (rf_filter_list) lists every stage and parameter.
 *
 * Units: positions in metres, time in microseconds (frames) or seconds
 * (primitives' dt), angles in degrees where a parameter name says so.
 */
#ifndef REFLECTA_FILTER_H
#define REFLECTA_FILTER_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/format.h"
#include "reflecta/math.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

/** The default chains. Live (causal, no added lag): reject glitches, bridge
 * gaps, a Kalman filter with the noise measured per joint, then the Kinect
 * SDK 1.8 joint filter with its smoothing fading in fast motion, a
 * tighter max deviation (1.3 cm) and more prediction; orientations by a
 * 1 Euro filter. Offline
 * conversion: the zero-lag smoother (needs the whole take). See
 * bench/filters/RESULTS.md for how they score and README.md there for why. */
#define RF_FILTER_DEFAULT_LIVE                                                                     \
    "outlier;fill;kalman:q=200,on=pos;"                                                            \
    "holt:preset=sdk18,maxdev=0.013,prediction=0.6,fast=0.2,inferred=0.75;"                        \
    "oneeuro:on=rot,rmincutoff=1,rbeta=3"
/** The chain convert applies to animation exports by default. */
#define RF_FILTER_DEFAULT_OFFLINE "offline"

/* ==== primitives ==== */

/* ---- averaging queue (the original's "Average") ---- */
/** Largest window of rf_average. */
#define RF_AVERAGE_MAX 32

/** A moving average over the last n samples (caller-owned). */
typedef struct {
    float slot[RF_AVERAGE_MAX][4]; /**< the window's samples (x, y, z, w), oldest overwritten */
    unsigned size;                 /**< N, the queue length */
    unsigned count;                /**< samples queued, <= size */
    unsigned head;                 /**< slot the next sample overwrites */
    float last[4];                 /**< the last output */
} rf_average;

/** Prepares an empty queue of size samples (1..RF_AVERAGE_MAX; the paper
 * used 8). Returns 0 or RF_EINVAL. One rf_average serves one kind of value:
 * use only the _float, only the _vec3 or only the _quat call on it. */
RF_EXTERN int rf_average_init(rf_average *f, unsigned size);
/** Forgets @p f's history: the next sample starts it afresh. */
RF_EXTERN void rf_average_reset(rf_average *f);
/** Pushes x (dropping the oldest sample once N are queued) and returns the
 * mean of the queued samples. */
RF_EXTERN float rf_average_float(rf_average *f, float x);
/** Adds sample x and returns the mean of the window. */
RF_EXTERN rf_vec3 rf_average_vec3(rf_average *f, rf_vec3 x);
/** Quaternion mean: oldest first, each sample is negated when it points away
 * from the running sum, then the sum is normalized (the original forgot the
 * normalization). */
RF_EXTERN rf_quat rf_average_quat(rf_average *f, rf_quat q);

/* ---- DESP, double exponential smoothing-based prediction (LaViola 2003) ---- */
/** DESP: double exponential smoothing-based prediction of positions (LaViola 2003; caller-owned).
 */
typedef struct {
    float alpha;   /**< 0 < alpha < 1; the original used 0.33 */
    float predict; /**< horizon tau in samples, >= 0, fractional allowed */
    int primed;    /**< 1 after the first sample */
    float s1[3];   /**< first smoothing stage (x, y, z) */
    float s2[3];   /**< second smoothing stage (x, y, z) */
    float last[3]; /**< the last output */
} rf_desp;

/** Returns 0 or RF_EINVAL (alpha outside (0, 1), predict outside [0, 100]). */
RF_EXTERN int rf_desp_init(rf_desp *f, float alpha, float predict);
/** Forgets @p f's history: the next sample starts it afresh. */
RF_EXTERN void rf_desp_reset(rf_desp *f);
/**
 * S1 = a*x + (1-a)*S1', S2 = a*S1 + (1-a)*S2' (both start at the first x),
 * output (2 + a*tau/(1-a))*S1 - (1 + a*tau/(1-a))*S2. The prediction is
 * linear in tau, so a fractional tau equals the interpolation between the
 * floor and ceil horizons exactly.
 */
RF_EXTERN float rf_desp_float(rf_desp *f, float x);
/** Filters sample x: the double-exponential estimate (with prediction when set). */
RF_EXTERN rf_vec3 rf_desp_vec3(rf_desp *f, rf_vec3 x);

/* ---- quaternion DESP (the original's orientation filter, Holt-style) ---- */
/** The presets of the quaternion double-exponential filter. */
typedef enum { RF_QDESP_LOW = 0, RF_QDESP_MEDIUM = 1, RF_QDESP_HIGH = 2 } rf_qdesp_preset;

/** Parameters of rf_qdesp. */
typedef struct {
    float smoothing;   /**< 0..1 */
    float correction;  /**< 0..1 */
    float prediction;  /**< >= 0, in samples */
    float jitter_deg;  /**< jitter radius, degrees (> 0) */
    float maxdev_deg;  /**< maximum deviation of the prediction, degrees (> 0) */
    int forward_trend; /**< 0: the original's trend between(F, prevF), which
                        * points backwards in time; 1: between(prevF, F) */
} rf_qdesp_params;

/** Double exponential smoothing of orientations (caller-owned). */
typedef struct {
    rf_qdesp_params p; /**< the parameters */
    int primed;        /**< 1 after the first sample */
    rf_quat f;         /**< filtered orientation */
    rf_quat t;         /**< its trend */
    rf_quat last;      /**< the last output */
} rf_qdesp;

/** Fills p with a preset (Smoothing, Correction, Prediction, Jitter, MaxDev):
 * Low 0.5/0.5/0.5/0.05/0.04, Medium 0.5/0.1/0.5/0.1/0.1, High (the original's
 * default) 0.7/0.3/1.0/1.0/1.0; original trend direction. */
RF_EXTERN void rf_qdesp_params_preset(rf_qdesp_params *p, rf_qdesp_preset preset);
/** Returns 0 or RF_EINVAL for parameters out of range. */
RF_EXTERN int rf_qdesp_init(rf_qdesp *f, const rf_qdesp_params *p);
/** Forgets @p f's history: the next sample starts it afresh. */
RF_EXTERN void rf_qdesp_reset(rf_qdesp *f);
/**
 * With a = angle(v, prevF) in degrees and between(a, b) = a^-1 * b:
 * F = a <= Jitter ? slerp(prevF, v, a/Jitter) : v;
 * F = slerp(F, prevF*prevT, Smoothing); T = slerp(prevT, between(F, prevF),
 * Correction); P = F * slerp(I, T, Prediction); if angle(P, F) > MaxDev,
 * P = slerp(F, P, MaxDev/angle). Shortest arcs throughout; returns P
 * normalized. The first sample initialises F = v, T = identity.
 */
RF_EXTERN rf_quat rf_qdesp_update(rf_qdesp *f, rf_quat q);

/* ---- Holt double exponential joint filter (Kinect SDK) ---- */
/** Parameters of rf_holt: the Kinect SDK's Holt double exponential filter. */
typedef struct {
    float smoothing;  /**< 0..1: how much the trend is smoothed */
    float correction; /**< 0..1: how fast it corrects towards the sample */
    float prediction; /**< samples ahead, >= 0 */
    float jitter;     /**< jitter radius, metres (> 0) */
    float maxdev;     /**< max deviation from raw, metres (> 0) */
    float fast;       /**< speed (metres per sample) at which the smoothing halves;
                       * 0: constant smoothing, as the SDK (an extension) */
} rf_holt_params;

/** The Kinect SDK's Holt double exponential filter with jitter radius (caller-owned; rf_holt_init).
 */
typedef struct {
    rf_holt_params p; /**< the parameters */
    unsigned count;   /**< samples seen, saturating at 2 */
    rf_vec3 raw;      /**< the last raw sample */
    rf_vec3 f;        /**< the filtered position */
    rf_vec3 t;        /**< the trend */
    rf_vec3 last;     /**< the last output */
} rf_holt;

/** Presets by name: "sdk18" (Kinect SDK 1.8 defaults 0.5/0.5/0.5/0.05/0.04),
 * "v2" (Microsoft's Kinect v2 KinectJointFilter 0.25/0.25/0.25/0.03/0.05),
 * and the original's quaternion presets read as metres: "low", "medium",
 * "high". Returns 0 or RF_EINVAL. */
RF_EXTERN int rf_holt_params_preset(rf_holt_params *p, const char *name);
/** Sets up f with the parameters p (copied). 0, or RF_EINVAL for a parameter out of range. */
RF_EXTERN int rf_holt_init(rf_holt *f, const rf_holt_params *p);
/** Forgets @p f's history: the next sample starts it afresh. */
RF_EXTERN void rf_holt_reset(rf_holt *f);
/**
 * Sample 1: F = x, T = 0. Sample 2: F = (x + raw')/2, T = lerp(T', F - F',
 * C). Then: d = |x - F'|, F = d <= J ? lerp(F', x, d/J) : x; F = lerp(F,
 * F' + T', S); T = lerp(T', F - F', C). Output P = F + T*Prediction, pulled
 * back to within MaxDev of x. The joint filter of the Kinect SDK samples.
 * With fast > 0, S is replaced by S / (1 + (|T'|/fast)^2): full smoothing
 * at rest, little in fast motion, where it would only lag.
 */
RF_EXTERN rf_vec3 rf_holt_update(rf_holt *f, rf_vec3 x);

/* ---- 1 Euro filter (Casiez, Roussel, Vogel, CHI 2012) ---- */
/** Parameters of rf_oneeuro: the One Euro filter. */
typedef struct {
    float mincutoff; /**< Hz, > 0 (default 1) */
    float beta;      /**< cutoff slope per unit of speed (default 0) */
    float dcutoff;   /**< Hz, cutoff of the speed estimate (default 1) */
    float comp;      /**< lag compensation, 0..1 (default 0: the filter of the paper) */
} rf_oneeuro_params;

/** The One Euro filter (caller-owned; rf_oneeuro_init). */
typedef struct {
    rf_oneeuro_params p; /**< the parameters */
    int primed;          /**< 1 after the first sample */
    float x[4];          /**< filtered value (a quaternion for _quat) */
    float dx[3];         /**< filtered derivative (angular velocity for _quat) */
    float out[4];        /**< the last output (differs from x with comp > 0) */
} rf_oneeuro;

/** Sets up f with the parameters p (copied). 0, or RF_EINVAL for a parameter out of range. */
RF_EXTERN int rf_oneeuro_init(rf_oneeuro *f, const rf_oneeuro_params *p);
/** Forgets @p f's history: the next sample starts it afresh. */
RF_EXTERN void rf_oneeuro_reset(rf_oneeuro *f);
/**
 * dt is the time since the previous sample in seconds (> 0; a non-positive
 * or non-finite dt is replaced by 1/30). The derivative is (x - x^')/dt,
 * low-passed at dcutoff; the value is low-passed at mincutoff + beta*|dx|
 * with alpha = 1/(1 + 1/(2*pi*cutoff*dt)). For vectors |dx| is the speed
 * (m/s); for quaternions the angular speed (rad/s), and the low-pass is a
 * slerp. With comp > 0 the output is moved ahead along the filtered
 * derivative by comp times the low-pass's own lag, (1 - alpha)/alpha
 * samples: strong smoothing at rest without its delay in motion (an
 * extension; comp 0 is the paper's filter).
 */
RF_EXTERN float rf_oneeuro_float(rf_oneeuro *f, float x, float dt);
/** Filters position sample x taken dt seconds after the previous one. */
RF_EXTERN rf_vec3 rf_oneeuro_vec3(rf_oneeuro *f, rf_vec3 x, float dt);
/** Filters orientation sample q taken dt seconds after the previous one. */
RF_EXTERN rf_quat rf_oneeuro_quat(rf_oneeuro *f, rf_quat q, float dt);

/* ---- constant-acceleration Kalman filter, one coordinate ---- */
/** A constant-acceleration Kalman filter of one coordinate (caller-owned). */
typedef struct {
    double q;    /**< jerk spectral density, units^2/s^5 (> 0) */
    double r;    /**< measurement variance, units^2 (> 0) */
    int primed;  /**< 1 after the first sample */
    double x[3]; /**< position, velocity, acceleration */
    double p[6]; /**< covariance, upper triangle: 00 01 02 11 12 22 */
} rf_kalman;

/** Returns 0 or RF_EINVAL (q or r not positive and finite). */
RF_EXTERN int rf_kalman_init(rf_kalman *k, double q, double r);
/** Forgets @p k's history: the next sample starts it afresh. */
RF_EXTERN void rf_kalman_reset(rf_kalman *k);
/** Advances the state by dt seconds (dt > 0). */
RF_EXTERN void rf_kalman_predict(rf_kalman *k, double dt);
/** Measurement update with z at variance r*scale; returns the innovation's
 * squared Mahalanobis distance (0 for the first sample). */
RF_EXTERN double rf_kalman_update(rf_kalman *k, double z, double scale);

/* ==== the chain ==== */

/** A filter chain parsed from a spec (opaque; rf_chain_parse, rf_chain_free). */
typedef struct rf_chain rf_chain;

/** Warnings and actions counted while a chain runs. */
typedef struct {
    uint64_t frames;       /**< frames applied */
    uint64_t samples;      /**< joint samples seen */
    uint64_t bad_values;   /**< NaN/Inf positions or rotations, zero quaternions, bad
                            * states: the sample was ignored by the filters */
    uint64_t time_repairs; /**< timestamps not after the previous frame's, moved to
                            * one nominal period after it */
    uint64_t outliers;     /**< samples an outlier test rejected */
    uint64_t filled;       /**< samples bridged over a gap (RF_JOINT_FILLED) */
    uint64_t resets;       /**< joint or body states restarted after a long gap */
} rf_chain_stats;

/**
 * Parses spec (see the syntax above; NULL or "" is "none") into a chain for
 * takes with meta's joint set. On success *out owns the chain (free with
 * rf_chain_free). On failure *out is untouched and the error (rf_error_last)
 * names the offending stage or parameter and lists the valid ones.
 */
RF_EXTERN int rf_chain_parse(rf_chain **out, const char *spec, const rf_take_meta *meta);
/** Frees @p chain and everything it owns; NULL does nothing. */
RF_EXTERN void rf_chain_free(rf_chain *chain);
/** The chain in canonical form, every parameter spelled out. */
RF_EXTERN const char *rf_chain_spec(const rf_chain *chain);
/** 1 when the chain holds an offline stage (needs rf_chain_apply_take). */
RF_EXTERN int rf_chain_needs_take(const rf_chain *chain);
/** Number of stages (0 for "none"). */
RF_EXTERN size_t rf_chain_stage_count(const rf_chain *chain);
/** Forgets every body's state (a new take); keeps the statistics. */
RF_EXTERN void rf_chain_reset(rf_chain *chain);
/**
 * Filters frame in place: bodies are matched to their state by tracking id,
 * joints are filtered per stage, face weights by the stages that ask for
 * them. No allocation. Bad values are repaired (counted), never passed into
 * filter state. Returns 0, or RF_EUNSUP for a chain that needs the whole
 * take.
 */
RF_EXTERN int rf_chain_apply(rf_chain *chain, rf_frame *frame);
/**
 * Filters a whole take in place: causal stages frame by frame in order, the
 * offline stage over the take at once. Resets the chain first. Returns 0 or
 * RF_ENOMEM.
 */
RF_EXTERN int rf_chain_apply_take(rf_chain *chain, rf_take *take);
/** Copies the counters of @p chain into @p out. */
RF_EXTERN void rf_chain_stats_get(const rf_chain *chain, rf_chain_stats *out);

/* ---- running a chain from a reader into a writer (convert) ---- */
/** Called for each frame after filtering, before it is written; nonzero
 * (negative RF_E*) stops the run with that code. */
typedef int (*rf_chain_frame_fn)(void *user, rf_frame *frame);
/** Called after each frame read, with the count so far. */
typedef void (*rf_chain_progress_fn)(void *user, uint64_t frames);

/**
 * Reads every frame of reader, filters it with chain (NULL: no filtering),
 * passes it to each (may be NULL) and writes it to writer. A causal chain
 * streams frame by frame; a chain that needs the whole take reads it into
 * memory first, filters it, then hands out and writes the frames.
 * *frames_out (may be NULL) receives the frame count. Returns 0 or the first
 * negative RF_E* code; the writer is left open either way (close or abort).
 */
RF_EXTERN int rf_chain_run(rf_chain *chain, rf_reader *reader, rf_writer *writer,
                           rf_chain_frame_fn each, rf_chain_progress_fn progress, void *user,
                           uint64_t *frames_out);

/* ---- the list of stages, for `reflecta filters` and error messages ---- */
/** One parameter of a filter stage, for listings. */
typedef struct {
    const char *name;   /**< the parameter's key in a chain spec */
    const char *defval; /**< default, as text */
    const char *help;   /**< one line about it */
} rf_filter_param_info;

/** One filter stage, for listings (rf_filter_list). */
typedef struct {
    const char *name;                   /**< the stage's name in a chain spec */
    const char *summary;                /**< one line about it */
    int offline;                        /**< 1: needs the whole take */
    const rf_filter_param_info *params; /**< its parameters, the first the one a bare value sets */
    size_t param_count;                 /**< entries of params */
} rf_filter_info;

/** Sets *out to the static table of stages and returns its length. */
RF_EXTERN size_t rf_filter_list(const rf_filter_info **out);

/* ---- jitter measurement (reflecta info, the bench) ---- */
/** A jitter meter over a stream of frames (opaque; rf_jitter_create, rf_jitter_free). */
typedef struct rf_jitter rf_jitter;

/** What a jitter meter measured (rf_jitter_result_get). */
typedef struct {
    double all_mm;          /**< mean |x[i-1] - 2x[i] + x[i+1]| over every evenly spaced
                             * triple of tracked samples, mm/frame^2 */
    double still_mm;        /**< the same over still stretches only: windows of 9
                             * samples that all lie within still_radius of their mean */
    uint64_t all_triples;   /**< evenly spaced triples measured */
    uint64_t still_triples; /**< triples on still stretches */
} rf_jitter_result;

/** Starts a measurement for takes with meta's joints; still_radius in metres
 * (0 gives 0.02). *out owns it (rf_jitter_free). Returns 0 or RF_ENOMEM. */
RF_EXTERN int rf_jitter_create(rf_jitter **out, const rf_take_meta *meta, float still_radius);
/** Frees @p j and everything it owns; NULL does nothing. */
RF_EXTERN void rf_jitter_free(rf_jitter *j);
/** Adds a body frame (other frames are ignored). Constant time and memory. */
RF_EXTERN void rf_jitter_add(rf_jitter *j, const rf_frame *frame);
/** Copies the counters of @p j into @p out. */
RF_EXTERN void rf_jitter_result_get(const rf_jitter *j, rf_jitter_result *out);

RF_END_DECL

#endif
