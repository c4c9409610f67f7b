/*
 * score_plain.c - solve_score --plain: issue 13's plain fit, the reference
 * the rig solve is measured against. Free joints on the Kinect tree with
 * constant bone lengths: per body, each bone's median length over the
 * samples where both its joints are Tracked; per frame, alternating
 * projections between the configurations whose bones have those lengths
 * and those whose Tracked joints are where the sensor put them. No rig, no
 * rigid shapes (the pelvis and the shoulder girdle are three free bones
 * each), no limits, no time: what constant lengths alone cost.
 *
 * The length projection is position-based (each bone's two ends moved
 * apart or together by halves, Gauss-Seidel sweeps from the root out),
 * then one exact pass from the root out that puts every joint at its
 * length along its current direction, so the result has the lengths
 * exactly. Joints not Tracked start where the sensor put them (Inferred)
 * or where the previous frame's fit put them relative to their parent
 * (NotTracked), and are only moved by the lengths.
 */
#include "score_plain.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/kinect.h"
#include "reflecta/skeleton.h"
#include "reflecta/sys/error.h"

#define NJ           RF_KJ_COUNT
#define PLAIN_ROUNDS 20 /* alternations */
#define PLAIN_SWEEPS 4  /* length sweeps per alternation */

static int cmp_f(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

static const rf_body *find_body(const rf_frame *fr, uint64_t id)
{
    if (!(fr->flags & RF_FRAME_BODY))
        return NULL;
    for (uint32_t b = 0; b < fr->body_count; b++)
        if (fr->bodies[b].id == id && fr->bodies[b].joints &&
            fr->bodies[b].state != RF_TRACK_NOT_TRACKED)
            return &fr->bodies[b];
    return NULL;
}

/* Median length of the bone from parent(k) to k over the frames where both
 * are Tracked (else both at least Inferred; else the template's). */
static float median_length(const rf_take *take, uint64_t id, int k, float *buf)
{
    int p = rf_kinect_joint_parent(k);
    for (int level = 0; level < 2; level++) {
        size_t m = 0;
        for (size_t f = 0; f < take->count; f++) {
            const rf_body *b = find_body(&take->frames[f], id);
            if (!b)
                continue;
            const rf_joint *a = &b->joints[p], *c = &b->joints[k];
            int ok = level ? a->state != RF_TRACK_NOT_TRACKED && c->state != RF_TRACK_NOT_TRACKED
                           : a->state == RF_TRACK_TRACKED && c->state == RF_TRACK_TRACKED;
            float d = rf_vec3_distance(a->pos, c->pos);
            if (ok && d > 1e-4f && d < 2.0f)
                buf[m++] = d;
        }
        if (m) {
            qsort(buf, m, sizeof *buf, cmp_f);
            return m % 2 ? buf[m / 2] : 0.5f * (buf[m / 2 - 1] + buf[m / 2]);
        }
    }
    rf_vec3 tpl[NJ];
    rf_rig_template_joints(tpl);
    return rf_vec3_distance(tpl[p], tpl[k]);
}

/* The Kinect joints parents first (the tree's order from the root). */
static int tree_order(int order[NJ])
{
    int n = 0, done[NJ] = {0};
    while (n < NJ) {
        int added = 0;
        for (int k = 0; k < NJ; k++) {
            int p = rf_kinect_joint_parent(k);
            if (!done[k] && (p < 0 || done[p])) {
                order[n++] = k;
                done[k] = 1;
                added = 1;
            }
        }
        if (!added)
            break;
    }
    return n;
}

/* Moves joint c of p along their line so that |c - p| is len; the halves
 * to each end unless one is pinned (the root). */
static void constrain(rf_vec3 *pos, int p, int c, float len, int pin_parent)
{
    rf_vec3 d = rf_vec3_sub(pos[c], pos[p]);
    float l = rf_vec3_length(d);
    if (!(l > 1e-6f))
        return;
    rf_vec3 corr = rf_vec3_scale(d, (l - len) / l);
    if (pin_parent) {
        pos[c] = rf_vec3_sub(pos[c], corr);
    } else {
        pos[p] = rf_vec3_add(pos[p], rf_vec3_scale(corr, 0.5f));
        pos[c] = rf_vec3_sub(pos[c], rf_vec3_scale(corr, 0.5f));
    }
}

int score_plain(const rf_take *take, uint64_t id, rf_vec3 **ours, int64_t **times, size_t *count)
{
    if (take->meta.joint_set != RF_JOINTS_KINECT2 || take->meta.joint_count != NJ)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "the plain fit needs a Kinect take");
    float *buf = malloc((take->count + 1) * sizeof *buf);
    *ours = malloc((take->count + 1) * NJ * sizeof **ours);
    *times = malloc((take->count + 1) * sizeof **times);
    if (!buf || !*ours || !*times) {
        free(buf), free(*ours), free(*times);
        *ours = NULL, *times = NULL;
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the plain fit");
    }
    float len[NJ] = {0};
    int order[NJ], no = tree_order(order);
    for (int k = 0; k < NJ; k++)
        if (rf_kinect_joint_parent(k) >= 0)
            len[k] = median_length(take, id, k, buf);
    free(buf);
    rf_vec3 tpl[NJ], prev[NJ];
    rf_rig_template_joints(tpl);
    int have_prev = 0;
    size_t n = 0;
    for (size_t f = 0; f < take->count; f++) {
        const rf_body *b = find_body(&take->frames[f], id);
        if (!b)
            continue;
        rf_vec3 pos[NJ];
        int trk[NJ];
        for (int i = 0; i < no; i++) {
            int k = order[i], p = rf_kinect_joint_parent(k);
            trk[k] = b->joints[k].state == RF_TRACK_TRACKED;
            if (b->joints[k].state != RF_TRACK_NOT_TRACKED)
                pos[k] = b->joints[k].pos;
            else if (p < 0)
                pos[k] = have_prev ? prev[k] : b->joints[k].pos;
            else
                pos[k] = rf_vec3_add(pos[p], have_prev ? rf_vec3_sub(prev[k], prev[p])
                                                       : rf_vec3_sub(tpl[k], tpl[p]));
        }
        for (int round = 0; round < PLAIN_ROUNDS; round++) {
            for (int k = 0; k < NJ; k++)
                if (trk[k])
                    pos[k] = b->joints[k].pos;
            for (int sweep = 0; sweep < PLAIN_SWEEPS; sweep++)
                for (int i = 1; i < no; i++) {
                    int k = order[i];
                    constrain(pos, rf_kinect_joint_parent(k), k, len[k], 0);
                }
        }
        /* Exactly the lengths: each joint along its direction from its
         * parent (the parent already placed). */
        for (int i = 1; i < no; i++) {
            int k = order[i];
            constrain(pos, rf_kinect_joint_parent(k), k, len[k], 1);
        }
        memcpy(prev, pos, sizeof prev);
        have_prev = 1;
        memcpy(*ours + n * NJ, pos, sizeof pos);
        (*times)[n++] = take->frames[f].t_us;
    }
    *count = n;
    return 0;
}
