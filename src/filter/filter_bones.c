/*
 * filter_bones.c - which samples of a track keep their bones' lengths,
 * for the offline smoother's outlier test (filter_offline.c).
 *
 * Real motion, however fast, keeps the bones' lengths; a Kinect glitch
 * moves one joint off its bones. plaus[i * joints + j] is 1 when every
 * bone at joint j that both ends report at step i is within tolerance of
 * its median length over the track (BONE_TOL, or BONE_SIGMAS robust
 * spreads of that bone's length when larger), and at least one is: such a
 * sample is never taken for an outlier. Kinect's bone lengths vary by 1 to
 * 1.6 cm (sd) on the arms in the shared captures (bench/solve).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "filter_impl.h"
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#define ERR_WHERE   "offline filter"
#define BONE_TOL    0.03
#define BONE_SIGMAS 3.0

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return x < y ? -1 : x > y;
}

static double median_f(float *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_float);
    return n % 2 ? v[n / 2] : 0.5 * ((double)v[n / 2 - 1] + (double)v[n / 2]);
}

static int joint_ok(const rf_joint *jt)
{
    return jt->state != RF_TRACK_NOT_TRACKED && !(jt->flags & RF_JOINT_FILLED) &&
           rf_vec3_is_finite(jt->pos);
}

int rf__offline_bone_plausibility(const rf_chain *c, const rf_take *take, const track_ref *refs,
                                  size_t n, uint8_t *plaus)
{
    size_t jc = c->joint_count;
    uint8_t *seen = calloc(n * jc, 1);
    float *len = malloc(2 * n * sizeof *len);
    if (!seen || !len) {
        free(seen);
        free(len);
        return rf_error_set(RF_ENOMEM, ERR_WHERE, 0, 0, "out of memory for %zu frames", n);
    }
    float *tmp = len + n;
    memset(plaus, 1, n * jc);
    for (size_t j = 0; j < jc; j++) {
        int p = c->parents[j];
        if (p < 0 || (size_t)p >= jc)
            continue;
        size_t m = 0;
        for (size_t i = 0; i < n; i++) {
            const rf_joint *jt = take->frames[refs[i].frame].bodies[refs[i].body].joints;
            len[i] = -1.0f;
            if (!joint_ok(&jt[j]) || !joint_ok(&jt[p]))
                continue;
            len[i] = rf_vec3_distance(jt[j].pos, jt[p].pos);
            tmp[m++] = len[i];
        }
        if (m < 8)
            continue;
        double med = median_f(tmp, m);
        m = 0;
        for (size_t i = 0; i < n; i++)
            if (len[i] >= 0.0f)
                tmp[m++] = (float)fabs(len[i] - med);
        double tol = BONE_SIGMAS * 1.4826 * median_f(tmp, m);
        if (tol < BONE_TOL)
            tol = BONE_TOL;
        for (size_t i = 0; i < n; i++) {
            if (len[i] < 0.0f)
                continue;
            seen[i * jc + j] = seen[i * jc + (size_t)p] = 1;
            if (fabs(len[i] - med) > tol)
                plaus[i * jc + j] = plaus[i * jc + (size_t)p] = 0;
        }
    }
    for (size_t k = 0; k < n * jc; k++)
        plaus[k] = plaus[k] && seen[k];
    free(seen);
    free(len);
    return 0;
}
