/*
 * names.h - internal: name lists that more than one module needs, kept
 * once. Not installed.
 */
#ifndef REFLECTA_NAMES_H
#define REFLECTA_NAMES_H

#define NAMES_ARKIT52_COUNT 52

/* The 52 ARKit blend shapes in index order (arkit_52_blendshapes.txt),
 * camelCase as Apple's ARFaceAnchor.BlendShapeLocation: the channel names
 * of RF_FACE_ARKIT52 (take.c) and the targets of the "arkit" face map
 * (facemap.c). */
extern const char *const rf__names_arkit52[NAMES_ARKIT52_COUNT];

#define NAMES_VRM_COUNT 18

/* The VRM 1.0 expression presets in the specification's order: the
 * channel names of RF_FACE_VRM (take.c) and the targets of the "vrm" face
 * map (facemap.c). */
extern const char *const rf__names_vrm[NAMES_VRM_COUNT];

#endif
