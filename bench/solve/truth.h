/*
 * truth.h - synthetic-truth Kinect takes for the solve (bench/solve):
 * mocap truth (CMU BVH through bench/filters' synth.c, or the procedural
 * motion of truth_motion.c) seen by a Kinect-like sensor from a chosen
 * angle, with the noise and the bone-length variation measured on real
 * captures and body self-occlusion. See bench/solve/README.md.
 */
#ifndef BENCH_SOLVE_TRUTH_H
#define BENCH_SOLVE_TRUTH_H

#include "../filters/synth.h"

/* Writes the procedural motion (CMU hierarchy and names, 30 fps) as BVH. */
int truth_motion_write(const char *path, double seconds);

/* Bone-length variation per Kinect bone (the bone ending at joint k),
 * measured on real captures: the robust standard deviation of the length
 * about its take median beyond what the white noise explains, and the
 * lag-one correlation of that deviation at 30 fps. */
typedef struct {
    double sd[NJ];  /* metres; 0 for SpineBase (no bone) */
    double rho[NJ]; /* lag-one correlation */
    double raw_sd[NJ];
    double rms[NJ]; /* RMS of the length about its median, spikes left out */
    double exc[NJ]; /* peak of the length excursions (truth.c: EXC_*) */
    /* Correlation of the bone's length deviation with its parent bone's
     * (the bone ending at the joint's parent), frames where both are
     * Tracked at all three joints; 0 where too few. */
    double adj[NJ];
    /* 1 where the variation of the bone ending at joint k moves joint k
     * alone (its children stay), along the bisector of its two bones:
     * where adj[] of its one child is clearly negative (truth.c). */
    double alone[NJ];
    size_t samples[NJ];
} bone_model;

void bone_measure(bone_model *bm, const noise_model *nm, char **csv, int ncsv);

#endif
