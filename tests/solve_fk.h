/*
 * solve_fk.h - the solve tests' FK error of a motion against the joints
 * it was solved from (test_solve.c, test_solve_rig.c).
 */
#ifndef REFLECTA_TEST_SOLVE_FK_H
#define REFLECTA_TEST_SOLVE_FK_H

#include <math.h>

#include "test.h"
#include "reflecta/kinect.h"
#include "reflecta/skeleton.h"
#include "reflecta/solve.h"

/* Mean and largest FK error of motion m against the export-frame joints
 * (every joint the rig has, or only the nonly joints of only, each of which
 * must be a bone of the rig). */
static void fk_error(const rf_motion *m, rf_vec3 (*joints)[RF_KJ_COUNT], const int *only, int nonly,
                     double *mean, float *worst)
{
    rf_pose pose;
    rf_vec3 pos[RF_MAX_JOINTS];
    double sum = 0.0;
    size_t n = 0;
    *worst = 0.0f;
    for (size_t i = 0; i < m->count; i++) {
        rf_motion_pose(m, i, &pose);
        rf_rig_fk(&m->rig, &pose, pos, NULL);
        for (int k = 0; k < RF_KJ_COUNT; k++) {
            int b = rf_rig_bone_for_joint(&m->rig, k), use = nonly == 0;
            for (int o = 0; o < nonly; o++)
                use |= only[o] == k;
            if (nonly > 0 && use)
                REQUIRE(b >= 0);
            if (b < 0 || !use)
                continue;
            float d = rf_vec3_distance(pos[b], joints[i][k]);
            sum += (double)d;
            *worst = fmaxf(*worst, d);
            n++;
        }
    }
    *mean = n ? sum / (double)n : 0.0;
}

#endif
