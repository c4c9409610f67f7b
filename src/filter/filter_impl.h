/*
 * filter_impl.h - the chain's insides, shared by filter_chain.c (syntax,
 * object, frame driver), filter_stage.c (one stage over one body) and
 * filter_offline.c (the zero-lag smoother and whole-take runs).
 */
#ifndef REFLECTA_FILTER_IMPL_H
#define REFLECTA_FILTER_IMPL_H

#include "reflecta/filter.h"

#define CHAIN_MAX_STAGES 16
/* A joint unseen this long restarts its filters on return. */
#define CHAIN_RESET_US 500000
/* A stream pause this long restarts every body. */
#define CHAIN_PAUSE_US 1000000

/* What a stage filters. */
enum { ON_POS = 1u << 0, ON_ROT = 1u << 1, ON_FACE = 1u << 2 };

typedef enum {
    FK_AVERAGE = 0,
    FK_DESP,
    FK_QDESP,
    FK_HOLT,
    FK_ONEEURO,
    FK_KALMAN,
    FK_DEADBAND,
    FK_OUTLIER,
    FK_FILL,
    FK_OFFLINE,
    FK_COUNT
} filter_kind;

typedef struct {
    float accel;   /* m/s^2: most a joint can accelerate */
    float margin;  /* m: noise allowance on top of that */
    float bone;    /* relative bone-length tolerance, 0 = off */
    float rjump;   /* degrees: largest change from the constant-rate prediction */
    unsigned hold; /* consecutive rejections before a jump is accepted */
} outlier_params;

typedef struct {
    float noise_mm;   /* measurement noise, 0 = estimate from the take */
    float rnoise_deg; /* orientation noise, 0 = estimate */
    float smooth;     /* multiplier on the likelihood-chosen process noise */
    float outliers;   /* rejection threshold in robust sigmas, 0 = off */
    float jump;       /* and the least distance rejected, metres */
    unsigned gap;     /* longest gap bridged, frames */
} offline_params;

/* Per stage, per joint: what the driver keeps for every filtering stage. */
typedef struct {
    rf_vec3 pos; /* last output */
    rf_quat rot;
    int64_t t_pos; /* time of the last sample fed */
    int64_t t_rot;
    uint8_t has_pos; /* the position filter holds state */
    uint8_t has_rot;
} stage_joint;

/* Outlier test state of one joint. */
typedef struct {
    rf_vec3 p, v;   /* last accepted position, velocity estimate */
    int64_t t;      /* time of p */
    int64_t t_seen; /* time of the previous sample, accepted or not */
    rf_vec3 anchor; /* where the joint was before a forced accept */
    int64_t anchor_t;
    rf_quat r, w; /* last accepted orientation, its per-frame step */
    uint8_t have_r, have_w, rrejects, have_anchor;
    float bone_len; /* running length of the bone to the parent */
    float last_len; /* the length in the previous frame */
    uint32_t bone_n;
    uint8_t have, have_v;
    uint8_t rejects; /* consecutive rejections */
} outlier_joint;

/* Causal Kalman state of one joint: up to 4 components (a quaternion), the
 * last samples for the online noise estimate, its running median |2nd
 * difference| per component (d4: named for the array, holds d2). */
typedef struct {
    rf_kalman k[4];
    float hist[5][4];
    int64_t hist_t[5];
    double d4[4];
    uint32_t n, d4_n;
    float scale; /* variance factor of the sample being fed (Inferred) */
} kalman_joint;

typedef struct {
    float q;        /* jerk density at rest, m^2/s^5 */
    float beta;     /* its growth with speed: q (1 + beta v^2), s^2/m^2 */
    float rbeta;    /* the same for orientations, per (rad/s)^2 */
    float noise_mm; /* measurement noise, 0 = measured online */
    float rq;       /* orientations: in quaternion units^2/s^5 */
    float rnoise_deg;
    float predict; /* frames ahead */
} kalman_params;

/* Dead band state of one joint or face value: the last output. */
typedef struct {
    rf_vec3 p;
    rf_quat q;
    float w;
    uint8_t have_p, have_q, have_w;
    rf_vec3 hist[3]; /* raw positions, newest first, for the noise estimate */
    uint32_t n;
    float med_d2; /* running median of |2nd difference| (3D), metres */
} deadband_joint;

/* Gap bridging state of one joint. */
typedef struct {
    rf_vec3 p, v;
    rf_quat r;
    int64_t t_p;
    uint32_t miss_p, miss_r; /* consecutive frames bridged */
    uint8_t have_p, have_r;
} fill_joint;

typedef struct {
    filter_kind kind;
    unsigned on;    /* ON_* */
    float inferred; /* weight of an Inferred sample's innovation, 0..1 */
    unsigned avg_size;
    float desp_alpha, desp_predict;
    rf_qdesp_params qdesp;
    rf_holt_params holt;
    float holt_fast; /* m/s; converted to metres per frame for the primitive */
    rf_oneeuro_params oe_pos, oe_rot;
    kalman_params kalman;
    float db_radius, db_rradius_deg, db_k;
    outlier_params outlier;
    unsigned fill_max;
    offline_params offline;
    float period_s; /* the chain's nominal frame period */
    /* state, allocated when the chain is built */
    size_t prim_size;    /* bytes of one primitive (rf_desp, outlier_joint, ...) */
    unsigned char *prim; /* [body][joint][2] primitives (pos, rot) */
    stage_joint *joint;  /* [body][joint] */
    unsigned char *face; /* [RF_MAX_FACE_CHANNELS + 2] primitives: weights, head pos, rot */
    stage_joint face_common[RF_MAX_FACE_CHANNELS + 2];
} filter_stage;

/* Per body slot, per joint: the last good values (to repair bad ones). */
typedef struct {
    rf_vec3 pos;
    rf_quat rot;
    uint8_t has_pos, has_rot;
} guard_joint;

typedef struct {
    uint64_t id;
    int used;
    uint64_t seen; /* frame number of the last frame with this body */
    int64_t t;     /* its timestamp */
    int claimed;   /* taken by a body of the current frame */
} body_slot;

struct rf_chain {
    char spec[4096]; /* the canonical form: 16 stages of at most about 150 characters */
    size_t joint_count;
    int16_t parents[RF_MAX_JOINTS];
    int order[RF_MAX_JOINTS]; /* parents before children */
    int64_t period_us;        /* nominal frame period */
    size_t face_channels;
    filter_stage stages[CHAIN_MAX_STAGES];
    size_t stage_count;
    int needs_take;
    body_slot slots[RF_MAX_BODIES];
    guard_joint *guard; /* [slot][joint] */
    uint64_t frame_no;
    int have_t;
    int64_t last_t;
    rf_chain_stats stats;
};

/* The primitive of stage s for body slot b, joint j, which 0 (pos) or 1 (rot). */
static inline void *stage_prim(filter_stage *s, size_t joint_count, int b, size_t j, int which)
{
    return s->prim + (((size_t)b * joint_count + j) * 2 + (size_t)which) * s->prim_size;
}

static inline void *stage_face_prim(filter_stage *s, size_t i)
{
    return s->face + i * s->prim_size;
}

/* filter_stage.c */
size_t rf__stage_prim_size(filter_kind kind);
/* Resets the primitive state of a stage for body slot b (all joints). */
void rf__stage_reset_body(rf_chain *c, filter_stage *s, int b);
void rf__stage_reset_face(filter_stage *s);
/* Runs stage s over body (slot b) at time t. */
void rf__stage_apply_body(rf_chain *c, filter_stage *s, int b, rf_body *body, int64_t t);
void rf__stage_apply_face(rf_chain *c, filter_stage *s, rf_face *face, size_t channels);

/* filter_run.c */
/* Allocates the state of every stage and the guard (after parsing). */
int rf__chain_alloc_states(rf_chain *c);
/* Runs stages [first, end) over one frame, with the guard. */
void rf__chain_frame(rf_chain *c, rf_frame *frame, size_t first, size_t end);
/* Forgets every body slot and the stream time (not the statistics). */
void rf__chain_forget(rf_chain *c);

/* filter_offline.c */
int rf__offline_apply(rf_chain *c, const filter_stage *s, rf_take *take);

/* One body's samples in a take: frame index and body slot, per step. */
typedef struct {
    uint32_t frame;
    uint32_t body;
} track_ref;

/* filter_bones.c: plaus[i * joint_count + j] = 1 when joint j's sample at
 * step i keeps its bones' lengths (never an outlier then). */
int rf__offline_bone_plausibility(const rf_chain *c, const rf_take *take, const track_ref *refs,
                                  size_t n, uint8_t *plaus);

#endif
