/*
 * viseme.c - the mouth of a speaking avatar: the 22 SAPI visemes the
 * server sends while it speaks (speech.h) as mouth shapes, the face
 * channels each shape drives, and the timed blend from one viseme to the
 * next and back to rest. view.c lays the result over the tracked face.
 */
#include "view_impl.h"

#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/speech.h"
#include "reflecta/sys/error.h"

/* The ease from one target to the next, and how long a viseme holds the
 * mouth before it goes back to rest (nanoseconds). */
#define MOUTH_EASE_NS 50000000LL
#define MOUTH_HOLD_NS 250000000LL

/* ---- the table ---- */

/*
 * One row a viseme: the weight of each mouth shape, in rf_view_mouth order
 * (jaw open, pucker, funnel, stretch, close, lip bite, upper lip up,
 * tongue). The jaw opens most on the open vowel (AA), about half on the
 * mid vowels and little on the close ones and the consonants made at the
 * teeth; rounded sounds pucker (W, UW) or funnel (OW, AO, SH); p, b, m
 * press the closed lips; f, v tuck the lower lip under the upper teeth.
 */
static const float mouth_rows[RF_VISEME_COUNT][RF_VIEW_MOUTH_COUNT] = {
    [RF_VISEME_SILENCE] = {0, 0, 0, 0, 0, 0, 0, 0},
    [RF_VISEME_AE_AX_AH] = {0.55f, 0, 0, 0.2f, 0, 0, 0, 0},             /* cat, about, cut */
    [RF_VISEME_AA] = {0.9f, 0, 0, 0, 0, 0, 0, 0},                       /* father */
    [RF_VISEME_AO] = {0.6f, 0.1f, 0.45f, 0, 0, 0, 0, 0},                /* thought */
    [RF_VISEME_EY_EH_UH] = {0.4f, 0, 0, 0.3f, 0, 0, 0, 0},              /* bed, put */
    [RF_VISEME_ER] = {0.25f, 0.2f, 0.35f, 0, 0, 0, 0, 0},               /* bird */
    [RF_VISEME_Y_IY_IH_IX] = {0.15f, 0, 0, 0.55f, 0, 0, 0, 0},          /* yes, see, sit */
    [RF_VISEME_W_UW] = {0.1f, 0.85f, 0, 0, 0, 0, 0, 0},                 /* we, blue */
    [RF_VISEME_OW] = {0.35f, 0.3f, 0.6f, 0, 0, 0, 0, 0},                /* go */
    [RF_VISEME_AW] = {0.7f, 0, 0.3f, 0, 0, 0, 0, 0},                    /* cow */
    [RF_VISEME_OY] = {0.4f, 0.2f, 0.5f, 0, 0, 0, 0, 0},                 /* boy */
    [RF_VISEME_AY] = {0.65f, 0, 0, 0.2f, 0, 0, 0, 0},                   /* my */
    [RF_VISEME_H] = {0.35f, 0, 0, 0, 0, 0, 0, 0},                       /* hat */
    [RF_VISEME_R] = {0.2f, 0.35f, 0.25f, 0, 0, 0, 0, 0},                /* red */
    [RF_VISEME_L] = {0.3f, 0, 0, 0, 0, 0, 0, 0.6f},                     /* lid */
    [RF_VISEME_S_Z] = {0.08f, 0, 0, 0.4f, 0, 0, 0, 0},                  /* sit, zoo */
    [RF_VISEME_SH_CH_JH_ZH] = {0.15f, 0.25f, 0.55f, 0, 0, 0, 0.15f, 0}, /* she, chin, joy */
    [RF_VISEME_TH_DH] = {0.2f, 0, 0, 0, 0, 0, 0, 0.7f},                 /* thin, then */
    [RF_VISEME_F_V] = {0.05f, 0, 0, 0, 0, 0.75f, 0.3f, 0},              /* fork, vat */
    [RF_VISEME_D_T_N] = {0.2f, 0, 0, 0, 0, 0, 0, 0.4f},                 /* dig, talk, no */
    [RF_VISEME_K_G_NG] = {0.3f, 0, 0, 0, 0, 0, 0, 0},                   /* cut, go, sing */
    [RF_VISEME_P_B_M] = {0, 0, 0, 0, 0.9f, 0, 0, 0},                    /* put, bat, mat */
};

/*
 * The face channels (morph rule sources, view.h) of each shape: Mixamo /
 * Fuse names first, then ARKit's. Mixamo has no stretch and no pressed
 * lips (its closed mouth is the rest), ARKit no tongue other than out.
 */
enum { MOUTH_NAMES = 4 };
static const char *const mouth_channels[RF_VIEW_MOUTH_COUNT][MOUTH_NAMES] = {
    [RF_VIEW_MOUTH_JAW_OPEN] = {"Jaw_Down", "jawOpen"},
    [RF_VIEW_MOUTH_PUCKER] = {"MouthNarrow_Left", "MouthNarrow_Right", "mouthPucker"},
    [RF_VIEW_MOUTH_FUNNEL] = {"UpperLipOut", "LowerLipOut", "mouthFunnel"},
    [RF_VIEW_MOUTH_STRETCH] = {"mouthStretchLeft", "mouthStretchRight"},
    [RF_VIEW_MOUTH_CLOSE] = {"mouthPressLeft", "mouthPressRight"},
    [RF_VIEW_MOUTH_LIP_BITE] = {"LowerLipIn", "mouthRollLower"},
    [RF_VIEW_MOUTH_UPPER_UP] = {"UpperLipUp_Left", "UpperLipUp_Right", "mouthUpperUpLeft",
                                "mouthUpperUpRight"},
    [RF_VIEW_MOUTH_TONGUE] = {"TongueUp", "tongueOut"},
};

static int mouth_bad(int viseme)
{
    return rf_error_set(RF_EINVAL, "view", 0, 0, "viseme %d is not a SAPI viseme (0..21)", viseme);
}

int rf_view_viseme_shape(float out[RF_VIEW_MOUTH_COUNT], int viseme)
{
    if (viseme < 0 || viseme >= RF_VISEME_COUNT)
        return mouth_bad(viseme);
    memcpy(out, mouth_rows[viseme], sizeof mouth_rows[viseme]);
    return 0;
}

/* 1 when face channel name is one of the names of shape. */
static int mouth_names(int shape, const char *name)
{
    for (int i = 0; i < MOUTH_NAMES && mouth_channels[shape][i]; i++)
        if (strcmp(mouth_channels[shape][i], name) == 0)
            return 1;
    return 0;
}

/* Visits the (morph target, shape) pairs of av: with links NULL only
 * counts them. Grouped by morph target, so view.c blends each one once.
 * Mirrored names are not swapped: every shape is symmetric. */
static size_t mouth_link_pass(const avatar *av, view_link *links)
{
    size_t n = 0;
    for (size_t i = 0; i < av->mesh_count; i++)
        for (size_t k = 0; k < av->meshes[i].morph_count; k++)
            for (size_t r = 0; r < av->rule_count; r++) {
                const av_morph_rule *rule = &av->rules[r];
                if (strcmp(av->meshes[i].morphs[k].name, rule->target) != 0)
                    continue;
                for (int s = 0; s < RF_VIEW_MOUTH_COUNT; s++)
                    if (mouth_names(s, rule->source)) {
                        if (links)
                            links[n] = (view_link){i, k, s, rule->gain};
                        n++;
                    }
            }
    return n;
}

int rf__mouth_links(view_link **out, size_t *count, const avatar *av)
{
    size_t n = mouth_link_pass(av, NULL);
    view_link *links = calloc(n ? n : 1, sizeof *links);
    if (!links)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    mouth_link_pass(av, links);
    *out = links;
    *count = n;
    return 0;
}

/* ---- the blend ---- */

void rf__mouth_init(view_mouth *m)
{
    memset(m, 0, sizeof *m);
}

/* The weights at t: the ease from `from` to `to` begun at ramp_ns, a
 * smoothstep that lands on `to` exactly. */
static void mouth_eval(const view_mouth *m, int64_t t, float out[VIEW_MOUTH_SLOTS])
{
    int64_t dt = t - m->ramp_ns;
    if (dt >= MOUTH_EASE_NS) {
        memcpy(out, m->to, sizeof m->to);
        return;
    }
    float u = dt > 0 ? (float)dt / (float)MOUTH_EASE_NS : 0.0f;
    float s = u * u * (3.0f - 2.0f * u);
    for (int i = 0; i < VIEW_MOUTH_SLOTS; i++)
        out[i] = m->from[i] + (m->to[i] - m->from[i]) * s;
}

/* A new ease from the weights at t towards target (overlay on or off). */
static void mouth_ramp(view_mouth *m, int64_t t, const float *target, float overlay)
{
    mouth_eval(m, t, m->from);
    memcpy(m->to, target, RF_VIEW_MOUTH_COUNT * sizeof *target);
    m->to[RF_VIEW_MOUTH_COUNT] = overlay;
    m->ramp_ns = t;
}

int rf__mouth_advance(view_mouth *m, int64_t t_ns)
{
    if (m->clocked && t_ns < m->clock_ns)
        t_ns = m->clock_ns;
    m->clock_ns = t_ns;
    m->clocked = 1;
    if (m->speaking && t_ns - m->last_ns >= MOUTH_HOLD_NS) {
        /* Silence from when the hold ran out, however late we look. */
        m->speaking = 0;
        mouth_ramp(m, m->last_ns + MOUTH_HOLD_NS, mouth_rows[RF_VISEME_SILENCE], 0.0f);
    }
    float now[VIEW_MOUTH_SLOTS];
    mouth_eval(m, t_ns, now);
    int changed = memcmp(now, m->now, sizeof now) != 0;
    memcpy(m->now, now, sizeof now);
    return changed;
}

int rf__mouth_viseme(view_mouth *m, int viseme, int64_t t_ns)
{
    if (viseme < 0 || viseme >= RF_VISEME_COUNT)
        return mouth_bad(viseme);
    int changed = rf__mouth_advance(m, t_ns);
    mouth_ramp(m, m->clock_ns, mouth_rows[viseme], 1.0f);
    m->last_ns = m->clock_ns;
    m->speaking = 1;
    return changed;
}

int rf__mouth_active(const view_mouth *m)
{
    return m->now[RF_VIEW_MOUTH_COUNT] > 0.0f;
}
