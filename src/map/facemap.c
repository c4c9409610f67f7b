/*
 * facemap.c - the face mapping tables, in one place, and the function
 * that applies them: 17 Kinect units -> target blend shapes.
 *
 * Every row says which unit (and which side of a signed unit) drives
 * which target and why. Kinect's "Left"/"Right" are kept as the target
 * set's Left/Right, as the original did for Mixamo; mirroring the avatar
 * is the rig's business, not the table's. Target name lists are the ones
 * in /work/shared/data/names/ (tests compare them line by line).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "names.h"
#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/sys/error.h"

#include "face_impl.h"

#define U(k)  RF_KF_##k
#define POS   RF_FACE_PART_POS
#define NEG   RF_FACE_PART_NEG
#define WHOLE RF_FACE_PART_WHOLE
#define ROW(u, part, target, note)                                                                 \
    {                                                                                              \
        RF_FACE_ROW_UNIT, (int8_t)(u), -1, (uint8_t)(part), (int16_t)(target), 1.0f, note          \
    }
#define PAIR(kind, u, u2, part, target, note)                                                      \
    {                                                                                              \
        (uint8_t)(kind), (int8_t)(u), (int8_t)(u2), (uint8_t)(part), (int16_t)(target), 1.0f, note \
    }
#define NONE(u, note)                                                                              \
    {                                                                                              \
        RF_FACE_ROW_NONE, (int8_t)(u), -1, WHOLE, -1, 0.0f, note                                   \
    }

/* ==== Kinect -> Mixamo/Fuse 50: the original's table (REFERENCE 1.4) ==== */

/* Index order of mixamo_fuse_facial_blendshapes_50.txt ("JawForeward" sic). */
static const char *const mixamo_names[] = {"Blink_Left",
                                           "Blink_Right",
                                           "BrowsDown_Left",
                                           "BrowsDown_Right",
                                           "BrowsIn_Left",
                                           "BrowsIn_Right",
                                           "BrowsOuterLower_Left",
                                           "BrowsOuterLower_Right",
                                           "BrowsUp_Left",
                                           "BrowsUp_Right",
                                           "CheekPuff_Left",
                                           "CheekPuff_Right",
                                           "EyesWide_Left",
                                           "EyesWide_Right",
                                           "Frown_Left",
                                           "Frown_Right",
                                           "JawBackward",
                                           "JawForeward",
                                           "JawRotateY_Left",
                                           "JawRotateY_Right",
                                           "JawRotateZ_Left",
                                           "JawRotateZ_Right",
                                           "Jaw_Down",
                                           "Jaw_Left",
                                           "Jaw_Right",
                                           "Jaw_Up",
                                           "LowerLipDown_Left",
                                           "LowerLipDown_Right",
                                           "LowerLipIn",
                                           "LowerLipOut",
                                           "Midmouth_Left",
                                           "Midmouth_Right",
                                           "MouthDown",
                                           "MouthNarrow_Left",
                                           "MouthNarrow_Right",
                                           "MouthOpen",
                                           "MouthUp",
                                           "MouthWhistle_NarrowAdjust_Left",
                                           "MouthWhistle_NarrowAdjust_Right",
                                           "NoseScrunch_Left",
                                           "NoseScrunch_Right",
                                           "Smile_Left",
                                           "Smile_Right",
                                           "Squint_Left",
                                           "Squint_Right",
                                           "TongueUp",
                                           "UpperLipIn",
                                           "UpperLipOut",
                                           "UpperLipUp_Left",
                                           "UpperLipUp_Right"};

enum {
    MX_BLINK_L = 0,
    MX_BLINK_R = 1,
    MX_BROWS_DOWN_L = 2,
    MX_BROWS_DOWN_R = 3,
    MX_BROWS_UP_L = 8,
    MX_BROWS_UP_R = 9,
    MX_CHEEK_PUFF_L = 10,
    MX_CHEEK_PUFF_R = 11,
    MX_FROWN_L = 14,
    MX_FROWN_R = 15,
    MX_JAW_DOWN = 22,
    MX_JAW_LEFT = 23,
    MX_JAW_RIGHT = 24,
    MX_LOWER_LIP_DOWN_L = 26,
    MX_LOWER_LIP_DOWN_R = 27,
    MX_SMILE_L = 41,
    MX_SMILE_R = 42
};

static const rf_face_map_row mixamo_rows[] = {
    ROW(U(JAW_OPEN), WHOLE, MX_JAW_DOWN, "the jaw opening is Fuse's jaw-down shape"),
    NONE(U(LIP_PUCKER), "the original mapped no pucker (Fuse's MouthWhistle shapes went unused)"),
    ROW(U(JAW_SLIDE_RIGHT), POS, MX_JAW_RIGHT, "signed: a slide to the right (x >= 0)"),
    ROW(U(JAW_SLIDE_RIGHT), NEG, MX_JAW_LEFT, "signed: a slide to the left (x < 0, weight -w)"),
    NONE(U(LIP_STRETCHER_RIGHT), "the original mapped no lip stretch"),
    NONE(U(LIP_STRETCHER_LEFT), "the original mapped no lip stretch"),
    ROW(U(LIP_CORNER_PULLER_LEFT), WHOLE, MX_SMILE_L, "a pulled lip corner is a smile"),
    ROW(U(LIP_CORNER_PULLER_RIGHT), WHOLE, MX_SMILE_R, "a pulled lip corner is a smile"),
    ROW(U(LIP_CORNER_DEPRESSOR_LEFT), WHOLE, MX_FROWN_L, "a depressed lip corner is a frown"),
    ROW(U(LIP_CORNER_DEPRESSOR_RIGHT), WHOLE, MX_FROWN_R, "a depressed lip corner is a frown"),
    ROW(U(LEFT_CHEEK_PUFF), WHOLE, MX_CHEEK_PUFF_L, "same action, same side"),
    ROW(U(RIGHT_CHEEK_PUFF), WHOLE, MX_CHEEK_PUFF_R, "same action, same side"),
    ROW(U(LEFT_EYE_CLOSED), WHOLE, MX_BLINK_L, "a closed eye is a blink"),
    ROW(U(RIGHT_EYE_CLOSED), WHOLE, MX_BLINK_R, "a closed eye is a blink"),
    ROW(U(RIGHT_EYEBROW_LOWERER), POS, MX_BROWS_DOWN_R, "signed: a lowered brow (x >= 0)"),
    ROW(U(RIGHT_EYEBROW_LOWERER), NEG, MX_BROWS_UP_R,
        "signed: a negative lowerer raises the brow (x < 0, weight -w)"),
    ROW(U(LEFT_EYEBROW_LOWERER), POS, MX_BROWS_DOWN_L, "signed: a lowered brow (x >= 0)"),
    ROW(U(LEFT_EYEBROW_LOWERER), NEG, MX_BROWS_UP_L,
        "signed: a negative lowerer raises the brow (x < 0, weight -w)"),
    ROW(U(LOWERLIP_DEPRESSOR_LEFT), WHOLE, MX_LOWER_LIP_DOWN_L, "same action, same side"),
    ROW(U(LOWERLIP_DEPRESSOR_RIGHT), WHOLE, MX_LOWER_LIP_DOWN_R, "same action, same side"),
};

/* ==== Kinect -> ARKit 52 (new) ==== */

/* The targets are rf__names_arkit52 (names.h), in ARKit index order. */
enum {
    AK_EYE_BLINK_L = 0,
    AK_EYE_BLINK_R = 7,
    AK_JAW_LEFT = 15,
    AK_JAW_RIGHT = 16,
    AK_JAW_OPEN = 17,
    AK_MOUTH_PUCKER = 20,
    AK_MOUTH_SMILE_L = 23,
    AK_MOUTH_SMILE_R = 24,
    AK_MOUTH_FROWN_L = 25,
    AK_MOUTH_FROWN_R = 26,
    AK_MOUTH_STRETCH_L = 29,
    AK_MOUTH_STRETCH_R = 30,
    AK_MOUTH_LOWER_DOWN_L = 37,
    AK_MOUTH_LOWER_DOWN_R = 38,
    AK_BROW_DOWN_L = 41,
    AK_BROW_DOWN_R = 42,
    AK_BROW_INNER_UP = 43,
    AK_BROW_OUTER_UP_L = 44,
    AK_BROW_OUTER_UP_R = 45,
    AK_CHEEK_PUFF = 46
};

static const rf_face_map_row arkit_rows[] = {
    ROW(U(JAW_OPEN), WHOLE, AK_JAW_OPEN, "same action"),
    ROW(U(LIP_PUCKER), WHOLE, AK_MOUTH_PUCKER, "same action: lips pushed forward and rounded"),
    ROW(U(JAW_SLIDE_RIGHT), POS, AK_JAW_RIGHT, "signed: a slide to the right (x >= 0)"),
    ROW(U(JAW_SLIDE_RIGHT), NEG, AK_JAW_LEFT, "signed: a slide to the left (x < 0, weight -w)"),
    ROW(U(LIP_STRETCHER_RIGHT), WHOLE, AK_MOUTH_STRETCH_R,
        "lips pulled sideways is ARKit's mouth stretch"),
    ROW(U(LIP_STRETCHER_LEFT), WHOLE, AK_MOUTH_STRETCH_L,
        "lips pulled sideways is ARKit's mouth stretch"),
    ROW(U(LIP_CORNER_PULLER_LEFT), WHOLE, AK_MOUTH_SMILE_L, "a pulled lip corner is a smile"),
    ROW(U(LIP_CORNER_PULLER_RIGHT), WHOLE, AK_MOUTH_SMILE_R, "a pulled lip corner is a smile"),
    ROW(U(LIP_CORNER_DEPRESSOR_LEFT), WHOLE, AK_MOUTH_FROWN_L, "a depressed lip corner is a frown"),
    ROW(U(LIP_CORNER_DEPRESSOR_RIGHT), WHOLE, AK_MOUTH_FROWN_R,
        "a depressed lip corner is a frown"),
    ROW(U(LEFT_CHEEK_PUFF), WHOLE, AK_CHEEK_PUFF,
        "ARKit has one cheekPuff for both cheeks: the larger side wins"),
    ROW(U(RIGHT_CHEEK_PUFF), WHOLE, AK_CHEEK_PUFF,
        "ARKit has one cheekPuff for both cheeks: the larger side wins"),
    ROW(U(LEFT_EYE_CLOSED), WHOLE, AK_EYE_BLINK_L, "a closed eye is a blink"),
    ROW(U(RIGHT_EYE_CLOSED), WHOLE, AK_EYE_BLINK_R, "a closed eye is a blink"),
    ROW(U(RIGHT_EYEBROW_LOWERER), POS, AK_BROW_DOWN_R, "signed: a lowered brow (x >= 0)"),
    ROW(U(RIGHT_EYEBROW_LOWERER), NEG, AK_BROW_OUTER_UP_R,
        "signed: a raised brow (x < 0) lifts its outer part..."),
    ROW(U(RIGHT_EYEBROW_LOWERER), NEG, AK_BROW_INNER_UP,
        "...and the inner part, which ARKit shares between the brows (larger side wins)"),
    ROW(U(LEFT_EYEBROW_LOWERER), POS, AK_BROW_DOWN_L, "signed: a lowered brow (x >= 0)"),
    ROW(U(LEFT_EYEBROW_LOWERER), NEG, AK_BROW_OUTER_UP_L,
        "signed: a raised brow (x < 0) lifts its outer part..."),
    ROW(U(LEFT_EYEBROW_LOWERER), NEG, AK_BROW_INNER_UP,
        "...and the inner part, which ARKit shares between the brows (larger side wins)"),
    ROW(U(LOWERLIP_DEPRESSOR_LEFT), WHOLE, AK_MOUTH_LOWER_DOWN_L,
        "a depressed lower lip is ARKit's mouth lower-down"),
    ROW(U(LOWERLIP_DEPRESSOR_RIGHT), WHOLE, AK_MOUTH_LOWER_DOWN_R,
        "a depressed lower lip is ARKit's mouth lower-down"),
};

/* ==== Kinect -> VRM 1.0 expression presets (new) ==== */

/* The targets are rf__names_vrm (names.h), VRM 1.0 presets in the
 * specification's order. No Kinect unit gives relaxed, ee, oh, the four
 * look directions (the HD face has no gaze) or neutral (the absence of the
 * others): those stay 0. */

enum {
    VRM_HAPPY = 0,
    VRM_ANGRY = 1,
    VRM_SAD = 2,
    VRM_SURPRISED = 4,
    VRM_AA = 5,
    VRM_IH = 6,
    VRM_OU = 7,
    VRM_BLINK = 10,
    VRM_BLINK_L = 11,
    VRM_BLINK_R = 12
};

static const rf_face_map_row vrm_rows[] = {
    PAIR(RF_FACE_ROW_COMMON, U(LEFT_EYE_CLOSED), U(RIGHT_EYE_CLOSED), WHOLE, VRM_BLINK,
         "blink closes both eyes: what the two eyes share (the smaller closure)..."),
    PAIR(RF_FACE_ROW_EXCESS, U(LEFT_EYE_CLOSED), U(RIGHT_EYE_CLOSED), WHOLE, VRM_BLINK_L,
         "...and blinkLeft the left eye's closure beyond it, so the two add up to the eye"),
    PAIR(RF_FACE_ROW_EXCESS, U(RIGHT_EYE_CLOSED), U(LEFT_EYE_CLOSED), WHOLE, VRM_BLINK_R,
         "...and blinkRight the right eye's closure beyond it"),
    ROW(U(JAW_OPEN), WHOLE, VRM_AA, "the open-jaw vowel 'a'"),
    ROW(U(LIP_PUCKER), WHOLE, VRM_OU, "rounded, pushed-forward lips: the vowel 'u'"),
    PAIR(RF_FACE_ROW_COMMON, U(LIP_STRETCHER_LEFT), U(LIP_STRETCHER_RIGHT), WHOLE, VRM_IH,
         "lips spread on both sides: the vowel 'i'"),
    PAIR(RF_FACE_ROW_COMMON, U(LIP_CORNER_PULLER_LEFT), U(LIP_CORNER_PULLER_RIGHT), WHOLE,
         VRM_HAPPY, "a smile on both sides is happy (a one-sided smile is not)"),
    PAIR(RF_FACE_ROW_COMMON, U(LIP_CORNER_DEPRESSOR_LEFT), U(LIP_CORNER_DEPRESSOR_RIGHT), WHOLE,
         VRM_SAD, "both lip corners down is sad"),
    PAIR(RF_FACE_ROW_COMMON, U(RIGHT_EYEBROW_LOWERER), U(LEFT_EYEBROW_LOWERER), POS, VRM_ANGRY,
         "signed: both brows lowered (x >= 0 on both) is angry"),
    PAIR(RF_FACE_ROW_COMMON, U(RIGHT_EYEBROW_LOWERER), U(LEFT_EYEBROW_LOWERER), NEG, VRM_SURPRISED,
         "signed: both brows raised (x < 0 on both) is surprised"),
    NONE(U(JAW_SLIDE_RIGHT), "VRM has no jaw slide preset"),
    NONE(U(LEFT_CHEEK_PUFF), "VRM has no cheek preset"),
    NONE(U(RIGHT_CHEEK_PUFF), "VRM has no cheek preset"),
    NONE(U(LOWERLIP_DEPRESSOR_LEFT), "VRM has no lower-lip preset"),
    NONE(U(LOWERLIP_DEPRESSOR_RIGHT), "VRM has no lower-lip preset"),
};

/* ==== Kinect -> Kinect: the units as recorded ==== */

#define RAW(u)                                                                                     \
    {                                                                                              \
        RF_FACE_ROW_RAW, (int8_t)(u), -1, WHOLE, (int16_t)(u), 1.0f, "the unit as recorded"        \
    }
static const rf_face_map_row kinect_rows[] = {RAW(0),  RAW(1),  RAW(2),  RAW(3),  RAW(4),  RAW(5),
                                              RAW(6),  RAW(7),  RAW(8),  RAW(9),  RAW(10), RAW(11),
                                              RAW(12), RAW(13), RAW(14), RAW(15), RAW(16)};

#define COUNT(a) (sizeof(a) / sizeof((a)[0]))

static const rf_face_map maps[] = {
    {"mixamo", "Mixamo/Fuse 50 blend shapes, 0..100 (the original's table)", RF_FACE_CUSTOM,
     mixamo_names, COUNT(mixamo_names), mixamo_rows, COUNT(mixamo_rows), 1.0f},
    {"arkit", "ARKit 52 blend shapes, 0..1", RF_FACE_ARKIT52, rf__names_arkit52,
     NAMES_ARKIT52_COUNT, arkit_rows, COUNT(arkit_rows), 0.01f},
    {"vrm", "VRM 1.0 expression presets, 0..1", RF_FACE_VRM, rf__names_vrm, NAMES_VRM_COUNT,
     vrm_rows, COUNT(vrm_rows), 0.01f},
    {"kinect", "the 17 Kinect units as recorded (raw SDK values)", RF_FACE_KINECT17,
     rf_kinect_face_unit_names, RF_KF_COUNT, kinect_rows, COUNT(kinect_rows), 1.0f},
};

size_t rf_face_map_count(void)
{
    return COUNT(maps);
}

const rf_face_map *rf_face_map_at(size_t index)
{
    return index < COUNT(maps) ? &maps[index] : NULL;
}

const rf_face_map *rf_face_map_find(const char *name)
{
    for (size_t i = 0; name && i < COUNT(maps); i++)
        if (strcmp(name, maps[i].name) == 0)
            return &maps[i];
    return NULL;
}

int rf_face_map_lookup(const rf_face_map **out, const char *name)
{
    const rf_face_map *m = rf_face_map_find(name);
    if (!m)
        return rf_error_set(RF_ENOTFOUND, NULL, 0, 0,
                            "unknown face map '%.64s' (mixamo, arkit, vrm, kinect)",
                            name ? name : "");
    *out = m;
    return 0;
}

int rf_face_map_target_index(const rf_face_map *map, const char *name)
{
    for (size_t i = 0; name && i < map->target_count; i++)
        if (strcmp(map->targets[i], name) == 0)
            return (int)i;
    return -1;
}

/* ---- applying a table ---- */

/* The part of a unit's shaped weight s (raw value x) a row takes; 0 when
 * that part is unused this sample. */
static int map_part(float s, float x, int part, float *v)
{
    int pos = s > 0.0f || (s == 0.0f && x >= 0.0f);
    switch (part) {
    case RF_FACE_PART_POS:
        *v = s;
        return pos;
    case RF_FACE_PART_NEG:
        *v = -s;
        return !pos;
    default:
        *v = s;
        return 1;
    }
}

size_t rf_face_map_apply(float *out, const rf_face_map *map, const rf_face_calib *calib,
                         unsigned flags, const float units[RF_KF_COUNT])
{
    float x[RF_KF_COUNT], s[RF_KF_COUNT];
    uint64_t written = 0;
    size_t repairs = 0;
    for (int u = 0; u < RF_KF_COUNT; u++) {
        x[u] = units[u];
        if (!isfinite(x[u])) {
            x[u] = 0.0f;
            repairs++;
        }
        s[u] = rf_face_shape(calib, u, x[u], flags);
    }
    if (flags & RF_FACE_RESET_UNUSED)
        for (size_t t = 0; t < map->target_count; t++)
            out[t] = 0.0f;
    for (size_t r = 0; r < map->row_count; r++) {
        const rf_face_map_row *row = &map->rows[r];
        float v = 0.0f, a, b;
        int used;
        if (row->kind == RF_FACE_ROW_NONE || row->target < 0 ||
            (size_t)row->target >= map->target_count || row->unit < 0 || row->unit >= RF_KF_COUNT)
            continue;
        int u = row->unit, u2 = row->unit2;
        switch (row->kind) {
        case RF_FACE_ROW_RAW:
            v = x[u];
            used = 1;
            break;
        case RF_FACE_ROW_COMMON:
        case RF_FACE_ROW_EXCESS: {
            if (u2 < 0 || u2 >= RF_KF_COUNT)
                continue;
            used = map_part(s[u], x[u], row->part, &a);
            int used2 = map_part(s[u2], x[u2], row->part, &b);
            if (row->kind == RF_FACE_ROW_COMMON) {
                used = used && used2;
                v = fminf(a, b);
            } else {
                v = used2 ? a - fminf(a, b) : a;
            }
            break;
        }
        default:
            used = map_part(s[u], x[u], row->part, &v);
            break;
        }
        if (!used) {
            if (!(flags & RF_FACE_RESET_UNUSED))
                continue; /* the original: the other shape keeps its last value */
            v = 0.0f;
        }
        if (row->kind != RF_FACE_ROW_RAW) {
            v *= row->gain;
            if (flags & RF_FACE_CLAMP)
                v = v < 0.0f ? 0.0f : v > 100.0f ? 100.0f : v;
        }
        uint64_t bit = 1ull << (row->target & 63);
        if ((written & bit) && out[row->target] >= v)
            continue;
        out[row->target] = v;
        written |= bit;
    }
    return repairs;
}

/* ---- the frame-level mapper ---- */

enum { MAPPER_NOTHING = 0, MAPPER_TABLE = 1, MAPPER_SAME = 2, MAPPER_NAMES = 3 };

struct rf_face_mapper {
    const rf_face_map *map;
    rf_face_calib calib;
    unsigned flags;
    int mode;
    float state[RF_MAX_FACE_CHANNELS]; /* the previous output, 0..100 */
    rf__face_cross cross;              /* MAPPER_NAMES */
};

/* 1 when meta's face channels already are map's output set. */
static int mapper_same_set(const rf_take_meta *in, const rf_face_map *map)
{
    if (in->face_channel_count != map->target_count)
        return 0;
    if (in->face_set == RF_FACE_KINECT17 || in->face_set == RF_FACE_ARKIT52 ||
        in->face_set == RF_FACE_VRM)
        return in->face_set == map->face_set;
    for (size_t i = 0; i < map->target_count; i++)
        if (strcmp(in->face_channel_names[i], map->targets[i]) != 0)
            return 0;
    return 1;
}

static const char *face_set_name(rf_face_set set)
{
    switch (set) {
    case RF_FACE_KINECT17:
        return "Kinect 17 units";
    case RF_FACE_ARKIT52:
        return "ARKit 52 shapes";
    case RF_FACE_CUSTOM:
        return "custom channels";
    case RF_FACE_VRM:
        return "VRM presets";
    case RF_FACE_MIXED:
        return "mixed channels";
    default:
        return "no face";
    }
}

int rf_face_mapper_create(rf_face_mapper **out, const rf_take_meta *in, const char *map_name,
                          const rf_face_calib *calib, unsigned flags)
{
    const rf_face_map *map = NULL;
    int err;
    if ((err = rf_face_map_lookup(&map, map_name)) < 0)
        return err;
    if (calib && (err = rf_face_calib_validate(calib)) < 0)
        return err;
    int mode;
    rf_face_mapper *m = calloc(1, sizeof *m);
    if (!m)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    if (in->face_set == RF_FACE_NONE || in->face_channel_count == 0)
        mode = MAPPER_NOTHING;
    else if (mapper_same_set(in, map))
        mode = MAPPER_SAME;
    else if (in->face_set == RF_FACE_KINECT17 && in->face_channel_count == RF_KF_COUNT)
        mode = MAPPER_TABLE;
    else if (in->face_set != RF_FACE_KINECT17 && map->face_set != RF_FACE_KINECT17 &&
             rf__face_cross_init(&m->cross, in, map) > 0)
        mode = MAPPER_NAMES;
    else {
        free(m);
        return rf_error_set(RF_EUNSUP, NULL, 0, 0,
                            "cannot map %s to %s: none of its channels has a counterpart there",
                            face_set_name(in->face_set), map->name);
    }
    m->map = mode == MAPPER_NOTHING ? NULL : map;
    m->mode = mode;
    m->flags = flags;
    if (calib)
        m->calib = *calib;
    else
        rf_face_calib_init_original(&m->calib);
    *out = m;
    return 0;
}

void rf_face_mapper_meta(const rf_face_mapper *mapper, rf_take_meta *meta)
{
    const rf_face_map *map = mapper->map;
    if (mapper->mode != MAPPER_TABLE && mapper->mode != MAPPER_NAMES)
        return;
    if (map->face_set == RF_FACE_KINECT17 || map->face_set == RF_FACE_ARKIT52 ||
        map->face_set == RF_FACE_VRM) {
        rf_take_meta_set_face(meta, map->face_set);
        return;
    }
    meta->face_set = map->face_set;
    meta->face_channel_count = map->target_count;
    memset(meta->face_channel_names, 0, sizeof meta->face_channel_names);
    for (size_t i = 0; i < map->target_count; i++)
        snprintf(meta->face_channel_names[i], sizeof meta->face_channel_names[i], "%s",
                 map->targets[i]);
}

size_t rf_face_mapper_apply(rf_face_mapper *mapper, rf_frame *frame)
{
    if (!(frame->flags & RF_FRAME_FACE))
        return 0;
    const rf_face_map *map = mapper->map;
    if (mapper->mode == MAPPER_NAMES) {
        float out[RF_MAX_FACE_CHANNELS] = {0};
        rf__face_cross_apply(&mapper->cross, frame->face.weights, out, map->target_count,
                             map->native_scale * 100.0f);
        memcpy(frame->face.weights, out, sizeof out);
        return 0;
    }
    if (mapper->mode != MAPPER_TABLE)
        return 0;
    size_t repairs =
        rf_face_map_apply(mapper->state, map, &mapper->calib, mapper->flags, frame->face.weights);
    for (size_t i = 0; i < RF_MAX_FACE_CHANNELS; i++)
        frame->face.weights[i] =
            i < map->target_count ? mapper->state[i] * map->native_scale : 0.0f;
    return repairs;
}

const rf_face_map *rf_face_mapper_map(const rf_face_mapper *mapper)
{
    return mapper->map;
}

void rf_face_mapper_free(rf_face_mapper *mapper)
{
    free(mapper);
}
