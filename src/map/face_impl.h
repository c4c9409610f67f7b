/*
 * face_impl.h - internal to the face map: the mapping of named face
 * channels (face_channels.c) that the frame-level mapper (facemap.c) uses
 * for inputs other than Kinect's 17 units.
 */
#ifndef REFLECTA_FACE_IMPL_H
#define REFLECTA_FACE_IMPL_H

#include "reflecta/face.h"

#define RF__FACE_CROSS_MAX 256

typedef struct {
    int16_t target; /* index into the map's targets */
    uint8_t kind;   /* one input, what two share (min), or the first's excess */
    int16_t a, b;   /* input channel indices; b -1 for one input */
    float gain;
} rf__face_cross_term;

typedef struct {
    rf__face_cross_term terms[RF__FACE_CROSS_MAX];
    size_t count;
    float scale[RF_MAX_FACE_CHANNELS]; /* input value times this is 0..1 */
} rf__face_cross;

/* Terms from in's channels to map's targets: same-named channels pass, and
 * the tables between named sets (VRM <-> ARKit, to Mixamo) add the rest.
 * Returns the number of terms (0: nothing of in reaches the map). */
size_t rf__face_cross_init(rf__face_cross *x, const rf_take_meta *in, const rf_face_map *map);
/* out[0..targets) from in (in's channel order): each target the largest of
 * its terms, clamped to 0..1, times out_scale. */
void rf__face_cross_apply(const rf__face_cross *x, const float *in, float *out, size_t targets,
                          float out_scale);

#endif
