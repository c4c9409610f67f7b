/*
 * filter_stage.c - one causal stage of a chain over one body or one face:
 * the filters (average, desp, qdesp, holt, oneeuro), outlier rejection and
 * gap bridging. Constant time per joint, no allocation.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "filter_impl.h"

/* ==== primitives by kind ==== */

size_t rf__stage_prim_size(filter_kind kind)
{
    switch (kind) {
    case FK_AVERAGE:
        return sizeof(rf_average);
    case FK_DESP:
        return sizeof(rf_desp);
    case FK_QDESP:
        return sizeof(rf_qdesp);
    case FK_HOLT:
        return sizeof(rf_holt);
    case FK_ONEEURO:
        return sizeof(rf_oneeuro);
    case FK_KALMAN:
        return sizeof(kalman_joint);
    case FK_DEADBAND:
        return sizeof(deadband_joint);
    case FK_OUTLIER:
        return sizeof(outlier_joint);
    case FK_FILL:
        return sizeof(fill_joint);
    default:
        return 0;
    }
}

/* ==== the causal Kalman stage ==== */

/* Noise assumed until the online estimate has data: 2 mm, 2 degrees. */
#define KALMAN_SIGMA0_POS 0.002
#define KALMAN_SIGMA0_ROT 0.0175

static void kalman_joint_init(const filter_stage *s, kalman_joint *kj, int rot)
{
    const kalman_params *kp = &s->kalman;
    double sigma = rot ? (kp->rnoise_deg > 0.0f ? sin(0.5 * (double)kp->rnoise_deg * RF_PI / 180.0)
                                                : KALMAN_SIGMA0_ROT)
                       : (kp->noise_mm > 0.0f ? (double)kp->noise_mm / 1000.0 : KALMAN_SIGMA0_POS);
    memset(kj, 0, sizeof *kj);
    for (int c = 0; c < 4; c++)
        (void)rf_kalman_init(&kj->k[c], rot ? (double)kp->rq : (double)kp->q, sigma * sigma);
    kj->scale = 1.0f;
}

/*
 * The online noise estimate: a running median of |2nd difference| per
 * component (a stochastic-approximation median: a step of 5% up or down),
 * so spikes and bursts of motion move it little. Second differences are
 * what jitter is: Kinect's noise is partly smooth, and higher differences
 * would not see that part. White noise of standard deviation s has second
 * differences of standard deviation sqrt(6) s, whose median absolute value
 * is 0.6745 of that.
 */
static void kalman_noise(kalman_joint *kj, const float *x, int dim, int64_t t, int fixed)
{
    memmove(kj->hist[1], kj->hist[0], 4 * sizeof kj->hist[0]);
    memmove(kj->hist_t + 1, kj->hist_t, 4 * sizeof kj->hist_t[0]);
    memcpy(kj->hist[0], x, (size_t)dim * sizeof(float));
    kj->hist_t[0] = t;
    if (kj->n < 5)
        kj->n++;
    if (fixed || kj->n < 3)
        return;
    int64_t d0 = kj->hist_t[0] - kj->hist_t[1];
    if (d0 <= 0 || llabs((kj->hist_t[1] - kj->hist_t[2]) - d0) * 4 > d0)
        return;
    for (int c = 0; c < dim; c++) {
        double d2 = fabs((double)kj->hist[0][c] - 2.0 * kj->hist[1][c] + kj->hist[2][c]);
        double m = kj->d4[c];
        if (kj->d4_n == 0)
            m = d2;
        else
            m *= d2 > m ? 1.05 : 0.95;
        if (!(m > 1e-9))
            m = 1e-9;
        kj->d4[c] = m;
        double sd = m / 0.6745 / sqrt(6.0);
        kj->k[c].r = sd * sd;
    }
    kj->d4_n++;
}

static void kalman_step(const filter_stage *s, kalman_joint *kj, float *x, int dim, float dt,
                        int64_t t, int rot)
{
    const kalman_params *kp = &s->kalman;
    kalman_noise(kj, x, dim, t, rot ? kp->rnoise_deg > 0.0f : kp->noise_mm > 0.0f);
    double tau = (double)kp->predict * (double)dt;
    /* Speed from the filter's own velocity (orientations: quaternion
     * component rates are half the angular rate). */
    double v2 = 0.0, beta = rot ? (double)kp->rbeta : (double)kp->beta;
    for (int c = 0; c < dim; c++)
        v2 += kj->k[c].x[1] * kj->k[c].x[1];
    if (rot)
        v2 *= 4.0;
    double q = (rot ? (double)kp->rq : (double)kp->q) * (1.0 + beta * v2);
    for (int c = 0; c < dim; c++) {
        rf_kalman *k = &kj->k[c];
        k->q = q;
        rf_kalman_predict(k, (double)dt);
        rf_kalman_update(k, (double)x[c], (double)kj->scale);
        x[c] = (float)(k->x[0] + tau * k->x[1] + 0.5 * tau * tau * k->x[2]);
    }
    kj->scale = 1.0f;
}

static rf_vec3 kalman_vec3(const filter_stage *s, kalman_joint *kj, rf_vec3 p, float dt, int64_t t)
{
    if (!rf_vec3_is_finite(p))
        return rf_vec3_make((float)kj->k[0].x[0], (float)kj->k[1].x[0], (float)kj->k[2].x[0]);
    float x[4] = {p.x, p.y, p.z, 0.0f};
    kalman_step(s, kj, x, 3, dt, t, 0);
    return rf_vec3_make(x[0], x[1], x[2]);
}

/* Quaternions: components kept in the hemisphere of the previous sample, so
 * the series is continuous; the output is normalized. */
static rf_quat kalman_quat(const filter_stage *s, kalman_joint *kj, rf_quat q, float dt, int64_t t)
{
    if (!rf_quat_is_finite(q) || !(rf_quat_length(q) > 1e-6f))
        return rf_quat_normalize(rf_quat_make((float)kj->k[0].x[0], (float)kj->k[1].x[0],
                                              (float)kj->k[2].x[0], (float)kj->k[3].x[0]));
    q = rf_quat_normalize(q);
    if (kj->n > 0) {
        rf_quat prev = rf_quat_make(kj->hist[0][0], kj->hist[0][1], kj->hist[0][2], kj->hist[0][3]);
        q = rf_quat_align(q, prev);
    }
    float x[4] = {q.x, q.y, q.z, q.w};
    kalman_step(s, kj, x, 4, dt, t, 1);
    return rf_quat_normalize(rf_quat_make(x[0], x[1], x[2], x[3]));
}

/* ==== the dead band ==== */

/* A change d below the radius r moves the output by d * d / r: still
 * samples stay put, motion (d >= r) passes at once. */
/* The adaptive radius: k times the joint's jitter, the running median of
 * the length of its second differences (for white noise of standard
 * deviation s per axis about 3.77 s: sqrt(6) s times the median of a chi
 * distribution with 3 degrees of freedom, 1.54; the radius is k times the
 * s that implies). The median moves by steps of 5% up or down, so bursts
 * of motion and glitches move it little. */
static float deadband_radius(const filter_stage *s, deadband_joint *db, rf_vec3 x)
{
    memmove(db->hist + 1, db->hist, 2 * sizeof db->hist[0]);
    db->hist[0] = x;
    if (db->n < 3)
        db->n++;
    if (s->db_k <= 0.0f || db->n < 3)
        return s->db_radius;
    rf_vec3 d2 =
        rf_vec3_add(rf_vec3_sub(db->hist[0], rf_vec3_scale(db->hist[1], 2.0f)), db->hist[2]);
    float m = rf_vec3_length(d2);
    if (db->med_d2 > 0.0f)
        m = db->med_d2 * (m > db->med_d2 ? 1.05f : 0.95f);
    db->med_d2 = m > 1e-7f ? m : 1e-7f;
    float r = s->db_k * db->med_d2 / 3.77f;
    return r > s->db_radius ? r : s->db_radius;
}

static rf_vec3 deadband_vec3(const filter_stage *s, deadband_joint *db, rf_vec3 x)
{
    if (!rf_vec3_is_finite(x))
        return db->p;
    float radius = deadband_radius(s, db, x);
    if (db->have_p) {
        float d = rf_vec3_distance(x, db->p);
        if (d < radius)
            x = rf_vec3_lerp(db->p, x, d / radius);
    }
    db->p = x;
    db->have_p = 1;
    return x;
}

static rf_quat deadband_quat(const filter_stage *s, deadband_joint *db, rf_quat q)
{
    if (!rf_quat_is_finite(q) || !(rf_quat_length(q) > 1e-6f))
        return db->have_q ? db->q : rf_quat_identity();
    q = rf_quat_normalize(q);
    if (db->have_q) {
        float a = (float)(rf_quat_angle_between(db->q, q) * 180.0 / RF_PI);
        if (a < s->db_rradius_deg)
            q = rf_quat_slerp(db->q, q, a / s->db_rradius_deg);
    }
    db->q = q;
    db->have_q = 1;
    return q;
}

static float deadband_float(const filter_stage *s, deadband_joint *db, float x)
{
    if (!isfinite(x))
        return db->w;
    if (db->have_w) {
        float d = fabsf(x - db->w);
        if (d < s->db_radius)
            x = db->w + (x - db->w) * (d / s->db_radius);
    }
    db->w = x;
    db->have_w = 1;
    return x;
}

/* Parameters were checked when the chain was parsed: the inits cannot fail. */
static void prim_init(const filter_stage *s, void *prim, int rot)
{
    switch (s->kind) {
    case FK_KALMAN:
        kalman_joint_init(s, prim, rot);
        break;
    case FK_AVERAGE:
        (void)rf_average_init(prim, s->avg_size);
        break;
    case FK_DESP:
        (void)rf_desp_init(prim, s->desp_alpha, s->desp_predict);
        break;
    case FK_QDESP:
        (void)rf_qdesp_init(prim, &s->qdesp);
        break;
    case FK_HOLT: {
        rf_holt_params p = s->holt;
        p.fast = s->holt_fast * s->period_s;
        (void)rf_holt_init(prim, &p);
        break;
    }
    case FK_ONEEURO: {
        rf_oneeuro_params p = rot ? s->oe_rot : s->oe_pos;
        p.dcutoff = s->oe_pos.dcutoff;
        p.comp = s->oe_pos.comp;
        (void)rf_oneeuro_init(prim, &p);
        break;
    }
    default:
        memset(prim, 0, s->prim_size);
        break;
    }
}

static int kind_has_float(filter_kind k)
{
    return k == FK_AVERAGE || k == FK_DESP || k == FK_ONEEURO || k == FK_DEADBAND;
}

static int kind_has_vec3(filter_kind k)
{
    return k == FK_AVERAGE || k == FK_DESP || k == FK_HOLT || k == FK_ONEEURO || k == FK_DEADBAND;
}

static int kind_has_quat(filter_kind k)
{
    return k == FK_AVERAGE || k == FK_QDESP || k == FK_ONEEURO || k == FK_DEADBAND;
}

static float prim_float(const filter_stage *s, void *prim, float x, float dt)
{
    switch (s->kind) {
    case FK_AVERAGE:
        return rf_average_float(prim, x);
    case FK_DESP:
        return rf_desp_float(prim, x);
    case FK_ONEEURO:
        return rf_oneeuro_float(prim, x, dt);
    case FK_DEADBAND:
        return deadband_float(s, prim, x);
    default:
        return x;
    }
}

static rf_vec3 prim_vec3(const filter_stage *s, void *prim, rf_vec3 x, float dt, int64_t t)
{
    switch (s->kind) {
    case FK_KALMAN:
        return kalman_vec3(s, prim, x, dt, t);
    case FK_DEADBAND:
        return deadband_vec3(s, prim, x);
    case FK_AVERAGE:
        return rf_average_vec3(prim, x);
    case FK_DESP:
        return rf_desp_vec3(prim, x);
    case FK_HOLT:
        return rf_holt_update(prim, x);
    case FK_ONEEURO:
        return rf_oneeuro_vec3(prim, x, dt);
    default:
        return x;
    }
}

static rf_quat prim_quat(const filter_stage *s, void *prim, rf_quat q, float dt, int64_t t)
{
    switch (s->kind) {
    case FK_KALMAN:
        return kalman_quat(s, prim, q, dt, t);
    case FK_DEADBAND:
        return deadband_quat(s, prim, q);
    case FK_AVERAGE:
        return rf_average_quat(prim, q);
    case FK_QDESP:
        return rf_qdesp_update(prim, q);
    case FK_ONEEURO:
        return rf_oneeuro_quat(prim, q, dt);
    default:
        return q;
    }
}

void rf__stage_reset_body(rf_chain *c, filter_stage *s, int b)
{
    size_t jc = c->joint_count;
    for (size_t j = 0; j < jc; j++) {
        prim_init(s, stage_prim(s, jc, b, j, 0), 0);
        prim_init(s, stage_prim(s, jc, b, j, 1), 1);
        memset(&s->joint[(size_t)b * jc + j], 0, sizeof(stage_joint));
    }
}

void rf__stage_reset_face(filter_stage *s)
{
    for (size_t i = 0; i < RF_MAX_FACE_CHANNELS + 2; i++)
        prim_init(s, stage_face_prim(s, i), i == RF_MAX_FACE_CHANNELS + 1);
    memset(s->face_common, 0, sizeof s->face_common);
}

/* Seconds since the last sample fed, or one nominal period for the first. */
static float stage_dt(const rf_chain *c, int has, int64_t last, int64_t t)
{
    int64_t d = has && t > last ? t - last : c->period_us;
    return (float)((double)d / 1e6);
}

/* Restarts a joint's primitive when it has been unseen too long. */
static void stage_maybe_reset(rf_chain *c, const filter_stage *s, void *prim, int rot, uint8_t *has,
                              int64_t last, int64_t t)
{
    if (*has && t - last > CHAIN_RESET_US) {
        prim_init(s, prim, rot);
        *has = 0;
        c->stats.resets++;
    }
}

/* ==== the filters ==== */

static void stage_filter_body(rf_chain *c, filter_stage *s, int b, rf_body *body, int64_t t)
{
    size_t jc = c->joint_count;
    float w = s->inferred;
    for (size_t j = 0; j < jc; j++) {
        rf_joint *jt = &body->joints[j];
        stage_joint *sj = &s->joint[(size_t)b * jc + j];
        int inferred = jt->state == RF_TRACK_INFERRED;
        if ((s->on & ON_POS) && jt->state != RF_TRACK_NOT_TRACKED) {
            void *pr = stage_prim(s, jc, b, j, 0);
            stage_maybe_reset(c, s, pr, 0, &sj->has_pos, sj->t_pos, t);
            rf_vec3 x = jt->pos;
            /* An Inferred sample moves the filter only part of the way (the
             * Kalman filter: it counts as noisier by 1/w^2). */
            if (inferred && s->kind == FK_KALMAN && w > 0.0f)
                ((kalman_joint *)pr)->scale = 1.0f / (w * w);
            else if (inferred && sj->has_pos && w < 1.0f)
                x = rf_vec3_lerp(sj->pos, x, w);
            jt->pos = sj->pos = prim_vec3(s, pr, x, stage_dt(c, sj->has_pos, sj->t_pos, t), t);
            sj->t_pos = t;
            sj->has_pos = 1;
        }
        if ((s->on & ON_ROT) && (jt->flags & RF_JOINT_HAS_ROT)) {
            void *pr = stage_prim(s, jc, b, j, 1);
            stage_maybe_reset(c, s, pr, 1, &sj->has_rot, sj->t_rot, t);
            rf_quat q = jt->rot;
            if (inferred && s->kind == FK_KALMAN && w > 0.0f)
                ((kalman_joint *)pr)->scale = 1.0f / (w * w);
            else if (inferred && sj->has_rot && w < 1.0f)
                q = rf_quat_slerp(sj->rot, q, w);
            jt->rot = sj->rot = prim_quat(s, pr, q, stage_dt(c, sj->has_rot, sj->t_rot, t), t);
            sj->t_rot = t;
            sj->has_rot = 1;
        }
    }
}

/* ==== outlier rejection ==== */

/* Bone lengths: tolerance at least this; bones shorter than
 * OUTLIER_MIN_BONE are not tested (Kinect's hand, thumb, tip and foot
 * lengths jump by centimetres in real captures). */
#define OUTLIER_BONE_TOL 0.03f
#define OUTLIER_MIN_BONE 0.12f
/* Speed allowed before a velocity estimate exists, m/s. */
#define OUTLIER_FREE_SPEED 5.0f

/*
 * Parents first, so a child is tested against its parent's repaired
 * position. A sample is rejected when it lies farther from the
 * constant-velocity prediction than accel*dt^2/2 + margin, or when its bone
 * length breaks abruptly (off the running length by more than bone*L, at
 * least 3 cm, and changed by half that since the previous frame: Kinect's
 * slow foreshortening passes, a glitch does not). A rejected sample is replaced by the prediction
 * and marked Inferred + FILLED; after hold rejections in a row the new
 * position is taken as real.
 */
/* Orientations: a change farther than rjump from the constant-rate
 * prediction is held at the last accepted orientation, hold frames at
 * most. */
static void outlier_rot(rf_chain *c, const outlier_params *op, outlier_joint *o, rf_joint *jt,
                        int pos_rejected)
{
    if (!(jt->flags & RF_JOINT_HAS_ROT))
        return;
    rf_quat q = jt->rot;
    if (!o->have_r) {
        o->r = q;
        o->have_r = 1;
        return;
    }
    rf_quat pred = o->have_w ? rf_quat_mul(o->w, o->r) : o->r;
    float dev = (float)(rf_quat_angle_between(pred, q) * 180.0 / RF_PI);
    int bad = pos_rejected || (op->rjump > 0.0f && dev > op->rjump);
    if (bad && o->rrejects < op->hold) {
        o->rrejects++;
        if (!pos_rejected)
            c->stats.outliers++;
        jt->rot = o->r;
        jt->flags |= RF_JOINT_FILLED;
        return;
    }
    if (bad || o->rrejects) {
        o->have_w = 0;
    } else {
        o->w = rf_quat_between(o->r, q);
        o->have_w = 1;
    }
    o->r = q;
    o->rrejects = 0;
}

/*
 * Parents first, so a child is tested against its parent's repaired
 * position. A sample is rejected when it lies farther from the
 * constant-velocity prediction than accel*dt^2/2 + margin, or when its bone
 * length breaks abruptly (off the running length by more than bone*L, at
 * least 3 cm, and changed by half that since the previous frame: Kinect's
 * slow foreshortening passes, a glitch does not). A rejected sample is
 * replaced by the last good position (plus half a frame of its velocity)
 * and marked Inferred + FILLED; after hold rejections in a row the new
 * position is taken as real, and a return to where the joint was before is
 * then taken at once (the end of a long glitch).
 */
static void stage_outlier_body(rf_chain *c, filter_stage *s, int b, rf_body *body, int64_t t)
{
    size_t jc = c->joint_count;
    const outlier_params *op = &s->outlier;
    for (size_t k = 0; k < jc; k++) {
        size_t j = (size_t)c->order[k];
        rf_joint *jt = &body->joints[j];
        outlier_joint *o = stage_prim(s, jc, b, j, 0);
        if (jt->state == RF_TRACK_NOT_TRACKED)
            continue;
        rf_vec3 x = jt->pos;
        int pj = c->parents[j];
        int has_bone = pj >= 0 && body->joints[pj].state != RF_TRACK_NOT_TRACKED;
        float len = has_bone ? rf_vec3_distance(x, body->joints[pj].pos) : 0.0f;
        if (!o->have || t - o->t > CHAIN_RESET_US) {
            memset(o, 0, sizeof *o);
            o->p = x;
            o->t = o->t_seen = t;
            o->have = 1;
            outlier_rot(c, op, o, jt, 0);
        } else {
            float dt = (float)((double)(t - o->t) / 1e6);
            /* The allowance grows with the time since the previous sample
             * (dropped frames), not since the last accepted one: a glitch
             * lasting three frames stays a glitch. */
            float ds = (float)((double)(t - o->t_seen) / 1e6);
            rf_vec3 pred = rf_vec3_add(o->p, rf_vec3_scale(o->v, dt));
            float allow = op->margin + 0.5f * op->accel * ds * ds;
            if (!o->have_v)
                allow += OUTLIER_FREE_SPEED * dt;
            int bad = rf_vec3_distance(x, pred) > allow;
            if (!bad && op->bone > 0.0f && has_bone && o->bone_n >= 10 &&
                o->bone_len > OUTLIER_MIN_BONE) {
                float tol = op->bone * o->bone_len;
                if (tol < OUTLIER_BONE_TOL)
                    tol = OUTLIER_BONE_TOL;
                bad = fabsf(len - o->bone_len) > tol && fabsf(len - o->last_len) > 0.5f * tol;
            }
            /* Back where it was before a long glitch was accepted: the
             * glitch has ended, take it at once. */
            int back = 0;
            if (bad && o->have_anchor && t - o->anchor_t <= CHAIN_RESET_US &&
                rf_vec3_distance(x, o->anchor) <= allow)
                bad = 0, back = 1;
            o->t_seen = t;
            if (bad && o->rejects < op->hold) {
                o->rejects++;
                c->stats.outliers++;
                /* The stand-in: the last good position, half a frame of its
                 * velocity on (a full extrapolation of a noisy step drifts). */
                float step = dt < ds ? dt : ds;
                jt->pos = rf_vec3_add(o->p, rf_vec3_scale(o->v, 0.5f * step));
                jt->state = RF_TRACK_INFERRED;
                jt->flags |= RF_JOINT_FILLED;
                outlier_rot(c, op, o, jt, 1);
                continue;
            }
            if (bad) {
                /* A jump taken as real after hold rejections. */
                o->anchor = o->p;
                o->anchor_t = t;
                o->have_anchor = 1;
            } else if (back) {
                o->have_anchor = 0; /* used; otherwise it expires after CHAIN_RESET_US */
            }
            if (bad || o->rejects || back) {
                /* Re-acquired after a jump or a run of rejections. */
                o->v = rf_vec3_make(0.0f, 0.0f, 0.0f);
                o->have_v = 0;
            } else {
                /* The last step's velocity: an average would lag behind a
                 * stop or a turn and reject it. */
                o->v = rf_vec3_scale(rf_vec3_sub(x, o->p), 1.0f / dt);
                o->have_v = 1;
            }
            o->p = x;
            o->t = t;
            o->rejects = 0;
            outlier_rot(c, op, o, jt, 0);
        }
        if (has_bone) {
            if (o->bone_n < 30)
                o->bone_len += (len - o->bone_len) / (float)(o->bone_n + 1);
            else
                o->bone_len += 0.02f * (len - o->bone_len);
            o->bone_n++;
            o->last_len = len;
        }
    }
}

/* ==== gap bridging ==== */

/*
 * A NotTracked joint is carried on from its last good position with its
 * velocity, damped by half each frame (so it travels at most one frame's
 * worth), for up to fill_max frames; a missing orientation is held. Bridged
 * joints become Inferred and FILLED.
 */
static void stage_fill_body(rf_chain *c, filter_stage *s, int b, rf_body *body, int64_t t)
{
    size_t jc = c->joint_count;
    double period = (double)c->period_us / 1e6;
    for (size_t j = 0; j < jc; j++) {
        rf_joint *jt = &body->joints[j];
        fill_joint *f = stage_prim(s, jc, b, j, 0);
        int filled = 0;
        if (s->on & ON_POS) {
            if (jt->state != RF_TRACK_NOT_TRACKED) {
                if (f->have_p && f->miss_p == 0 && t > f->t_p && t - f->t_p <= CHAIN_RESET_US) {
                    float dt = (float)((double)(t - f->t_p) / 1e6);
                    rf_vec3 vn = rf_vec3_scale(rf_vec3_sub(jt->pos, f->p), 1.0f / dt);
                    f->v = rf_vec3_lerp(f->v, vn, 0.5f);
                } else {
                    f->v = rf_vec3_make(0.0f, 0.0f, 0.0f);
                }
                f->p = jt->pos;
                f->t_p = t;
                f->have_p = 1;
                f->miss_p = 0;
            } else if (f->have_p && f->miss_p < s->fill_max) {
                f->miss_p++;
                double travel = period * (1.0 - pow(0.5, (double)f->miss_p));
                jt->pos = rf_vec3_add(f->p, rf_vec3_scale(f->v, (float)travel));
                jt->state = RF_TRACK_INFERRED;
                jt->flags |= RF_JOINT_FILLED;
                filled = 1;
            } else if (f->miss_p < UINT32_MAX) {
                f->miss_p++;
            }
        }
        if (s->on & ON_ROT) {
            if (jt->flags & RF_JOINT_HAS_ROT) {
                f->r = jt->rot;
                f->have_r = 1;
                f->miss_r = 0;
            } else if (f->have_r && f->miss_r < s->fill_max) {
                f->miss_r++;
                jt->rot = f->r;
                jt->flags |= RF_JOINT_HAS_ROT | RF_JOINT_FILLED;
                filled = 1;
            } else if (f->miss_r < UINT32_MAX) {
                f->miss_r++;
            }
        }
        if (filled)
            c->stats.filled++;
    }
}

void rf__stage_apply_body(rf_chain *c, filter_stage *s, int b, rf_body *body, int64_t t)
{
    switch (s->kind) {
    case FK_OUTLIER:
        stage_outlier_body(c, s, b, body, t);
        break;
    case FK_FILL:
        stage_fill_body(c, s, b, body, t);
        break;
    case FK_OFFLINE:
    case FK_COUNT:
        break;
    default:
        stage_filter_body(c, s, b, body, t);
        break;
    }
}

/* ==== faces ==== */

void rf__stage_apply_face(rf_chain *c, filter_stage *s, rf_face *face, size_t channels)
{
    int64_t t = face->t_us;
    if (!s->prim_size || s->kind == FK_OUTLIER || s->kind == FK_FILL)
        return;
    if (channels > RF_MAX_FACE_CHANNELS)
        channels = RF_MAX_FACE_CHANNELS;
    if (kind_has_float(s->kind)) {
        for (size_t i = 0; i < channels; i++) {
            stage_joint *sj = &s->face_common[i];
            void *pr = stage_face_prim(s, i);
            if (!isfinite(face->weights[i]))
                c->stats.bad_values++;
            stage_maybe_reset(c, s, pr, 0, &sj->has_pos, sj->t_pos, t);
            face->weights[i] =
                prim_float(s, pr, face->weights[i], stage_dt(c, sj->has_pos, sj->t_pos, t));
            if (isfinite(face->weights[i])) {
                sj->t_pos = t;
                sj->has_pos = 1;
            }
        }
    }
    if (!face->has_head)
        return;
    stage_joint *hp = &s->face_common[RF_MAX_FACE_CHANNELS];
    stage_joint *hr = &s->face_common[RF_MAX_FACE_CHANNELS + 1];
    if (kind_has_vec3(s->kind) && rf_vec3_is_finite(face->head_pos)) {
        void *pr = stage_face_prim(s, RF_MAX_FACE_CHANNELS);
        stage_maybe_reset(c, s, pr, 0, &hp->has_pos, hp->t_pos, t);
        face->head_pos =
            prim_vec3(s, pr, face->head_pos, stage_dt(c, hp->has_pos, hp->t_pos, t), t);
        hp->t_pos = t;
        hp->has_pos = 1;
    }
    if (kind_has_quat(s->kind) && rf_quat_is_finite(face->head_rot) &&
        rf_quat_length(face->head_rot) > 1e-6f) {
        void *pr = stage_face_prim(s, RF_MAX_FACE_CHANNELS + 1);
        stage_maybe_reset(c, s, pr, 1, &hr->has_rot, hr->t_rot, t);
        face->head_rot =
            prim_quat(s, pr, face->head_rot, stage_dt(c, hr->has_rot, hr->t_rot, t), t);
        hr->t_rot = t;
        hr->has_rot = 1;
    }
}
