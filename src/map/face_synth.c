/*
 * face_synth.c - a synthetic face: a scripted, deterministic sequence of
 * expressions in raw Kinect units, for demos and tests without a sensor.
 *
 * The script is a cycle of key expressions, one every 1.5 s; the face
 * eases (smoothstep, 0.3 s) from one key to the next and holds it. A blink
 * of both eyes (0.2 s, up and down) comes every 3.7 s on top, so blinks
 * drift across the expressions. The head sways slowly on three unrelated
 * periods. Everything is a pure function of time.
 */
#include <math.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/sys/error.h"

#define SYNTH_STEP_US      1500000
#define SYNTH_EASE_US      300000
#define SYNTH_BLINK_US     3700000
#define SYNTH_BLINK_LEN_US 200000

typedef struct {
    const char *name;
    float u[RF_KF_COUNT]; /* in rf_kinect_face_unit order */
} synth_key;

/* Units: JawOpen, LipPucker, JawSlideRight, LipStretcherR, LipStretcherL,
 * LipCornerPullerL, R, LipCornerDepressorL, R, cheekPuffL, R, eyeClosedL, R,
 * eyebrowLowererR, L, LowerlipDepressorL, R. Within the original's ranges. */
static const synth_key synth_keys[] = {
    {"neutral", {0}},
    {"smile", {0.05f, 0, 0, 0.1f, 0.1f, 0.8f, 0.8f, 0, 0, 0, 0, 0.15f, 0.15f, 0, 0, 0, 0}},
    {"jaw open", {0.35f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -0.1f, -0.1f, 0.4f, 0.4f}},
    {"pucker", {0.02f, 0.7f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}},
    {"surprise", {0.2f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -0.5f, -0.5f, 0.2f, 0.2f}},
    {"anger", {0, 0, 0, 0.5f, 0.5f, 0, 0, 0.3f, 0.3f, 0, 0, 0.2f, 0.2f, 0.45f, 0.45f, 0, 0}},
    {"wink left", {0, 0, 0, 0, 0, 0.4f, 0.1f, 0, 0, 0, 0, 0.9f, 0, 0, 0.2f, 0, 0}},
    {"wink right", {0, 0, 0, 0, 0, 0.1f, 0.4f, 0, 0, 0, 0, 0, 0.9f, 0.2f, 0, 0, 0}},
    {"jaw slide right", {0.1f, 0, 0.2f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}},
    {"jaw slide left", {0.1f, 0, -0.2f, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}},
    {"cheek puff", {0, 0.2f, 0, 0, 0, 0, 0, 0, 0, 0.6f, 0.6f, 0, 0, 0, 0, 0, 0}},
    {"sad", {0, 0, 0, 0, 0, 0, 0, 0.6f, 0.6f, 0, 0, 0.2f, 0.2f, -0.3f, -0.3f, 0.5f, 0.5f}},
};

#define SYNTH_KEYS (sizeof synth_keys / sizeof synth_keys[0])

/* Key index held (or moved to) at t, and the blend from the previous key. */
static size_t synth_step(int64_t t_us, float *blend)
{
    if (t_us < 0)
        t_us = 0;
    int64_t step = t_us / SYNTH_STEP_US, in = t_us % SYNTH_STEP_US;
    float f = in >= SYNTH_EASE_US ? 1.0f : (float)in / (float)SYNTH_EASE_US;
    *blend = f * f * (3.0f - 2.0f * f);
    return (size_t)(step % (int64_t)SYNTH_KEYS);
}

void rf_face_synth_units(float units[RF_KF_COUNT], int64_t t_us)
{
    float f;
    size_t k = synth_step(t_us, &f);
    const synth_key *to = &synth_keys[k];
    /* The first key eases from neutral; later ones from their predecessor. */
    const synth_key *from =
        t_us < SYNTH_STEP_US ? &synth_keys[0] : &synth_keys[(k + SYNTH_KEYS - 1) % SYNTH_KEYS];
    for (int u = 0; u < RF_KF_COUNT; u++)
        units[u] = from->u[u] + (to->u[u] - from->u[u]) * f;
    int64_t b = (t_us < 0 ? 0 : t_us) % SYNTH_BLINK_US;
    if (b < SYNTH_BLINK_LEN_US) {
        /* Up and down: a triangle reaching 0.95 (fully closed) at its middle. */
        float half = (float)SYNTH_BLINK_LEN_US / 2.0f;
        float closed = 0.95f * (1.0f - fabsf((float)b - half) / half);
        for (int u = RF_KF_LEFT_EYE_CLOSED; u <= RF_KF_RIGHT_EYE_CLOSED; u++)
            units[u] = fmaxf(units[u], closed);
    }
}

const char *rf_face_synth_expression(int64_t t_us)
{
    float f;
    return synth_keys[synth_step(t_us, &f)].name;
}

void rf_face_synth_fill(rf_face *face, int64_t t_us)
{
    double t = (double)(t_us < 0 ? 0 : t_us) / 1e6;
    memset(face->weights, 0, sizeof face->weights);
    rf_face_synth_units(face->weights, t_us);
    face->t_us = t_us;
    face->has_head = 1;
    face->head_pos = rf_vec3_make(0.0f, 0.0f, 0.0f);
    face->head_rot = rf_face_head_from_ypr((float)(0.15 * sin(2.0 * RF_PI * t / 6.0)),
                                           (float)(0.08 * sin(2.0 * RF_PI * t / 4.5)),
                                           (float)(0.05 * sin(2.0 * RF_PI * t / 7.3)));
    face->quality = 1.0f;
}

int rf_face_synth_take(rf_take *take, int64_t duration_us, float fps)
{
    rf_take_meta meta;
    rf_frame frame;
    int err;
    if (!(fps > 0.0f && fps <= 1000.0f) || duration_us < 0 ||
        duration_us > (int64_t)24 * 3600 * 1000000)
        return rf_error_set(RF_EINVAL, NULL, 0, 0,
                            "synthetic face: fps %g (0 < fps <= 1000), duration %lld us (0..24 h)",
                            (double)fps, (long long)duration_us);
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_KINECT17);
    snprintf(meta.source, sizeof meta.source, "synthetic face (scripted expressions)");
    meta.nominal_fps = fps;
    if ((err = rf_frame_init(&frame, meta.joint_count)) < 0)
        return err;
    rf_take_init(take, &meta);
    uint64_t count = (uint64_t)floor((double)duration_us * (double)fps / 1e6) + 1;
    for (uint64_t i = 0; i < count; i++) {
        rf_frame_clear(&frame);
        frame.t_us = (int64_t)llround((double)i * 1e6 / (double)fps);
        frame.flags = RF_FRAME_FACE;
        rf_face_synth_fill(&frame.face, frame.t_us);
        if ((err = rf_take_append(take, &frame)) < 0) {
            rf_take_dispose(take);
            break;
        }
    }
    rf_frame_dispose(&frame);
    return err < 0 ? err : 0;
}
