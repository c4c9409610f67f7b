/*
 * score_live.c - solve_score --live: the joints the live path gives for a
 * take (the causal filter chain, rf_solve_live_update and the live foot
 * lock, one frame at a time, as VMC out and the Python LiveSolver run
 * them), for score.c to compare with the reference as it does an export.
 */
#include "score_live.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/filter.h"
#include "reflecta/footlock.h"
#include "reflecta/kinect.h"
#include "reflecta/skeleton.h"
#include "reflecta/solve_live.h"

/* The rig bone at Kinect joint k (End Sites included), or -1. */
static int bone_at(const rf_rig *rig, int k)
{
    for (size_t i = 0; i < rig->count; i++)
        if (rig->bones[i].joint == k)
            return (int)i;
    return -1;
}

int score_live(rf_take *take, uint64_t id, const char *filter, int lock, rf_vec3 **ours,
               int64_t **times, size_t *count)
{
    rf_chain *chain = NULL;
    int err = rf_chain_parse(&chain, filter, &take->meta);
    if (err == 0)
        err = rf_chain_apply_take(chain, take);
    rf_chain_free(chain);
    if (err < 0)
        return err;
    rf_solve_live *ls = NULL;
    rf_footlock_live *fl = NULL;
    if ((err = rf_solve_live_create(&ls, &take->meta, "kinect", NULL)) < 0)
        return err;
    if (lock && (err = rf_footlock_live_create(&fl, 0)) < 0) {
        rf_solve_live_free(ls);
        return err;
    }
    *ours = malloc((take->count + 1) * RF_KJ_COUNT * sizeof **ours);
    *times = malloc((take->count + 1) * sizeof **times);
    rf_vec3 *wp = malloc(RF_MAX_JOINTS * sizeof *wp);
    rf_pose *pose = malloc(sizeof *pose);
    size_t n = 0;
    if (!*ours || !*times || !wp || !pose)
        err = RF_ENOMEM;
    for (size_t f = 0; err >= 0 && f < take->count; f++) {
        int rc = rf_solve_live_update(ls, &take->frames[f], id, pose);
        if (rc < 0)
            err = rc;
        if (rc <= 0)
            continue;
        const rf_rig *rig = rf_solve_live_rig(ls);
        if (fl &&
            (rc = rf_footlock_live_apply(fl, rig, &take->frames[f], &take->meta, id, pose)) < 0) {
            err = rc;
            break;
        }
        rf_rig_fk(rig, pose, wp, NULL);
        for (int k = 0; k < RF_KJ_COUNT; k++) {
            int b = bone_at(rig, k);
            (*ours)[n * RF_KJ_COUNT + k] = b >= 0 ? wp[b] : rf_vec3_make(0, 0, 0);
        }
        (*times)[n++] = take->frames[f].t_us;
    }
    free(wp);
    free(pose);
    rf_footlock_live_free(fl);
    rf_solve_live_free(ls);
    if (err < 0) {
        free(*ours);
        free(*times);
        *ours = NULL;
        *times = NULL;
        return err;
    }
    *count = n;
    return 0;
}
