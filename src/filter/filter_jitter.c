/*
 * filter_jitter.c - jitter of a take, measured in one pass: the mean
 * |x[i-1] - 2x[i] + x[i+1]| of evenly spaced tracked samples, over all of
 * them and over still stretches only (where the second difference is the
 * noise, not the motion).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/filter.h"
#include "reflecta/sys/error.h"

#define JW 9 /* window: a stretch is still when 9 samples sit close together */

typedef struct {
    uint64_t id;
    int used;
    uint64_t seen;
    uint32_t n; /* samples in the ring, <= JW */
    uint32_t head;
    int64_t t[JW];
    rf_vec3 *ring; /* [JW][joint_count] */
    uint8_t *ok;   /* [JW][joint_count] */
} jitter_body;

struct rf_jitter {
    size_t joint_count;
    float still_radius;
    uint64_t frame_no;
    jitter_body bodies[RF_MAX_BODIES];
    double sum_all, sum_still;
    uint64_t n_all, n_still;
};

int rf_jitter_create(rf_jitter **out, const rf_take_meta *meta, float still_radius)
{
    rf_jitter *j = calloc(1, sizeof *j);
    if (!j)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for a jitter meter");
    j->joint_count = meta->joint_count;
    j->still_radius = still_radius > 0.0f ? still_radius : 0.02f;
    for (int b = 0; b < RF_MAX_BODIES; b++) {
        j->bodies[b].ring = calloc((size_t)JW * j->joint_count, sizeof(rf_vec3));
        j->bodies[b].ok = calloc((size_t)JW * j->joint_count, 1);
        if (!j->bodies[b].ring || !j->bodies[b].ok) {
            rf_jitter_free(j);
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for a jitter meter");
        }
    }
    *out = j;
    return 0;
}

void rf_jitter_free(rf_jitter *j)
{
    if (!j)
        return;
    for (int b = 0; b < RF_MAX_BODIES; b++) {
        free(j->bodies[b].ring);
        free(j->bodies[b].ok);
    }
    free(j);
}

static jitter_body *jitter_slot(rf_jitter *j, uint64_t id)
{
    int pick = -1;
    for (int b = 0; b < RF_MAX_BODIES; b++)
        if (j->bodies[b].used && j->bodies[b].id == id)
            return &j->bodies[b];
    for (int b = 0; b < RF_MAX_BODIES && pick < 0; b++)
        if (!j->bodies[b].used)
            pick = b;
    if (pick < 0) {
        pick = 0;
        for (int b = 1; b < RF_MAX_BODIES; b++)
            if (j->bodies[b].seen < j->bodies[pick].seen)
                pick = b;
    }
    jitter_body *s = &j->bodies[pick];
    s->used = 1;
    s->id = id;
    s->n = 0;
    s->head = 0;
    return s;
}

/* Ring index of the k-th sample counted back from the newest (0). */
static uint32_t jitter_back(const jitter_body *s, uint32_t k)
{
    return (s->head + JW - 1 - k) % JW;
}

static int jitter_even(const jitter_body *s, uint32_t count)
{
    int64_t d0 = s->t[jitter_back(s, 0)] - s->t[jitter_back(s, 1)];
    if (d0 <= 0)
        return 0;
    for (uint32_t k = 1; k + 1 < count; k++) {
        int64_t d = s->t[jitter_back(s, k)] - s->t[jitter_back(s, k + 1)];
        if (llabs(d - d0) * 4 > d0)
            return 0;
    }
    return 1;
}

void rf_jitter_add(rf_jitter *j, const rf_frame *frame)
{
    if (!(frame->flags & RF_FRAME_BODY))
        return;
    j->frame_no++;
    size_t jc = j->joint_count;
    for (uint32_t bi = 0; bi < frame->body_count && bi < RF_MAX_BODIES; bi++) {
        const rf_body *body = &frame->bodies[bi];
        if (!body->joints)
            continue;
        jitter_body *s = jitter_slot(j, body->id);
        s->seen = j->frame_no;
        if (s->n && frame->t_us <= s->t[jitter_back(s, 0)])
            continue; /* not after the previous sample */
        s->t[s->head] = frame->t_us;
        for (size_t k = 0; k < jc; k++) {
            const rf_joint *jt = &body->joints[k];
            s->ring[(size_t)s->head * jc + k] = jt->pos;
            s->ok[(size_t)s->head * jc + k] =
                jt->state != RF_TRACK_NOT_TRACKED && rf_vec3_is_finite(jt->pos);
        }
        s->head = (s->head + 1) % JW;
        if (s->n < JW)
            s->n++;
        if (s->n < 3 || !jitter_even(s, 3))
            continue;
        int full = s->n == JW && jitter_even(s, JW);
        for (size_t k = 0; k < jc; k++) {
            /* All samples: the newest triple. */
            const rf_vec3 *a = &s->ring[(size_t)jitter_back(s, 2) * jc + k];
            const rf_vec3 *b = &s->ring[(size_t)jitter_back(s, 1) * jc + k];
            const rf_vec3 *c = &s->ring[(size_t)jitter_back(s, 0) * jc + k];
            if (s->ok[(size_t)jitter_back(s, 0) * jc + k] &&
                s->ok[(size_t)jitter_back(s, 1) * jc + k] &&
                s->ok[(size_t)jitter_back(s, 2) * jc + k]) {
                rf_vec3 d2 = rf_vec3_add(rf_vec3_sub(*a, rf_vec3_scale(*b, 2.0f)), *c);
                j->sum_all += rf_vec3_length(d2);
                j->n_all++;
            }
            if (!full)
                continue;
            /* Still stretches: the window's centre triple, if the window is
             * tight around its mean. */
            double m[3] = {0, 0, 0};
            int ok = 1;
            for (uint32_t w = 0; w < JW && ok; w++) {
                size_t at = (size_t)jitter_back(s, w) * jc + k;
                ok = s->ok[at];
                m[0] += s->ring[at].x, m[1] += s->ring[at].y, m[2] += s->ring[at].z;
            }
            if (!ok)
                continue;
            rf_vec3 mean = rf_vec3_make((float)(m[0] / JW), (float)(m[1] / JW), (float)(m[2] / JW));
            for (uint32_t w = 0; w < JW && ok; w++)
                ok = rf_vec3_distance(s->ring[(size_t)jitter_back(s, w) * jc + k], mean) <=
                     j->still_radius;
            if (!ok)
                continue;
            const rf_vec3 *p = &s->ring[(size_t)jitter_back(s, JW / 2 + 1) * jc + k];
            const rf_vec3 *q = &s->ring[(size_t)jitter_back(s, JW / 2) * jc + k];
            const rf_vec3 *r = &s->ring[(size_t)jitter_back(s, JW / 2 - 1) * jc + k];
            rf_vec3 d2 = rf_vec3_add(rf_vec3_sub(*p, rf_vec3_scale(*q, 2.0f)), *r);
            j->sum_still += rf_vec3_length(d2);
            j->n_still++;
        }
    }
}

void rf_jitter_result_get(const rf_jitter *j, rf_jitter_result *out)
{
    out->all_triples = j->n_all;
    out->still_triples = j->n_still;
    out->all_mm = j->n_all ? 1000.0 * j->sum_all / (double)j->n_all : 0.0;
    out->still_mm = j->n_still ? 1000.0 * j->sum_still / (double)j->n_still : 0.0;
}
