/*
 * anim.c - the Unity AnimationClip writer behind rf_writer: buffers the
 * take, solves every body onto a rig (solve.h), resamples it on a fixed
 * grid (export.h) and writes the clip as Unity's text YAML: the
 * `%YAML 1.1` / `%TAG !u! tag:unity3d.com,2011:` header, one
 * `--- !u!74 &7400000` AnimationClip document with the keys, their order
 * and their shapes as Unity 2019+ writes them (serializedVersion 6).
 *
 * Curves (keys on grid frames: every one with opt->keys "all", else, the
 * default, only those that keep every joint's FK within the bound under
 * Unity's Hermite rule, with slopes fitted to the reduced curve, never
 * across a dropped-frame gap nor, on the curves that pose a foot, across
 * the start or end of its floor contact: keys.h; each editor curve has
 * keys of its own, a subset of the curve it splits whose union is that
 * curve's keys, as Unity combines them, its FK within the bound too;
 * reduced clips write values to 6 decimals and one-component keys as
 * YAML flow mappings, one a line):
 *   m_RotationCurves  one quaternion curve a bone, on the bone's transform
 *                     path; the signs of successive keys agree (no flips)
 *   m_PositionCurves  the root bone's localPosition (metres)
 *   m_FloatCurves     blendShape.<name> on the face mesh path (classID 137,
 *                     SkinnedMeshRenderer), 0..100
 *   m_EditorCurves    the same curves one component each
 *                     (m_LocalRotation.x, ..., m_LocalPosition.x, ...)
 *   m_ClipBindingConstant  one generic binding a curve: path and attribute
 *                     hashes (CRC-32, as Unity computes them)
 * Frames: the rig's export frame (skeleton.h, right-handed, +Y up) goes to
 * Unity's left-handed one by position (x, y, -z) and quaternion
 * (-x, -y, z, w) (REFERENCE 2.4).
 *
 * Options (rf_write_options):
 *   rig          "mecanim" (default: Hips/Spine/Chest/...), "mixamo"
 *                (mixamorig:Hips/mixamorig:Spine/...) or "kinect"; a custom
 *                take (from BVH) keeps its own hierarchy.
 *   paths_file   the user's own transform paths, one a line: "PATH" (the
 *                bone named by PATH's last part, any "prefix:" dropped,
 *                case-insensitive) or "BONE = PATH"; '#' starts a comment
 *                line. Bones not listed get no curves. The paths are used
 *                as they are (no avatar root is put before them).
 *   fps          the clip's rate; 0 = the take's (25 for reflecta-2015).
 *   face_map     blend-shape names: "arkit" (default), "mixamo" (default
 *                for reflecta-2015), "vrm", "kinect".
 *   face_path    the face mesh's transform path (default "Body").
 *   anim_style   "unity" or NULL (the above), or "reflecta-2015": the
 *                original wizard's clip: float
 *                curves localRotation.x/y/z/w under avatar_root (default
 *                "AvatarFemale") at 25 fps, no position curve, face shapes
 *                blendShape.Facial_Blends.<name>.
 *   legacy_clip  1: m_Legacy 1 (the Animation component); no generic
 *                bindings then.
 *   keys         NULL / "reduce[:DEG[,MM]]" (0.5 degrees, 1 mm; blend
 *                shapes within 0.5 of 0..100) or "all".
 *   mirror, calibration  as for BVH (solve.h).
 *   body         -1 (default): every body, as the BVH writer does (OUT is
 *                body 1, <stem>.body<k>.anim beside it when there are
 *                several); N: only the N-th body. The face goes with the
 *                first body.
 */
#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "io_impl.h"
#include "keys_impl.h"
#include "reflecta/export.h"
#include "reflecta/keys.h"
#include "reflecta/solve.h"
#include "reflecta/sys/error.h"

#define ANIM_PATH_MAX 1024
#define ANIM_BODIES   64

typedef rf_take_buffer anim_writer; /* io_impl.h */

/* What a clip is made of, resolved from the options. */
typedef struct {
    const char *rig;
    int style2015;
    int legacy;
    const char *face_path;
    const char *avatar_root;
    int has_paths;
    char (*paths)[ANIM_PATH_MAX]; /* RF_MAX_JOINTS user paths, "" for none */
} anim_setup;

/* One clip's curves, sampled on the grid, and their keys. */
typedef struct {
    size_t frames;
    double fps;
    size_t bones;                /* animated bones */
    int bone[RF_MAX_JOINTS];     /* rig index of each */
    char (*path)[ANIM_PATH_MAX]; /* RF_MAX_JOINTS transform paths, by rig index */
    size_t rig_bones;            /* every bone of the rig (End Sites included) */
    int parent[RF_MAX_JOINTS];
    rf_vec3 offset[RF_MAX_JOINTS]; /* Unity frame */
    float *rot;                    /* rig_bones * frames * 4, bone-major, Unity frame */
    int root_pos;                  /* 1: a position curve on the root bone */
    float *pos;                    /* frames * 3 */
    size_t faces;                  /* face curves */
    float *face;                   /* faces * frames, 0..100 */
    char face_attr[RF_MAX_FACE_CHANNELS][64];
    uint8_t *fixed;      /* frames: keys kept on every curve (dropped-frame gaps) */
    uint8_t *contact;    /* frames: RF_CONTACT_* bits of the feet's contact edges */
    rf_keys_result keys; /* the keys of each curve (rf_keys_reduce) */
    int reduced;         /* 1: reduced keys, values written to 6 decimals */
    int compact;         /* 1: one-component keys as flow mappings (reduced, not 2015) */
} anim_clip;

/* ---- CRC-32 (IEEE), Unity's hash of binding paths and attributes ---- */

static uint32_t anim_crc32(const char *s)
{
    uint32_t crc = 0xffffffffu;
    for (; *s; s++) {
        crc ^= (uint8_t)*s;
        for (int k = 0; k < 8; k++)
            crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

/* ---- YAML output ---- */

/* A number as Unity writes it: integers plain, others the shortest
 * decimal that reads back to the same float; YAML 1.1 wants a '.' in a
 * float with an exponent. */
static const char *anim_num(char buf[40], float v)
{
    if (!isfinite(v) || v == 0.0f) {
        snprintf(buf, 40, "0");
        return buf;
    }
    if (fabsf(v) < 1e7f && v == (float)(long)v) {
        snprintf(buf, 40, "%ld", (long)v);
        return buf;
    }
    for (int prec = 6; prec <= 9; prec++) {
        snprintf(buf, 40, "%.*g", prec, (double)v);
        if (strtof(buf, NULL) == v)
            break;
    }
    char *e = strchr(buf, 'e');
    if (e && !memchr(buf, '.', (size_t)(e - buf))) {
        char tail[24];
        snprintf(tail, sizeof tail, "%s", e);
        snprintf(e, 40 - (size_t)(e - buf), ".0%s", tail);
    }
    return buf;
}

/* A string as a YAML scalar: plain when that reads back as the same
 * string, else single-quoted. An empty string is written as nothing, as
 * Unity does for the root path. */
static void anim_str(FILE *fp, const char *s)
{
    int plain = 1;
    size_t n = strlen(s);
    if (n == 0)
        return;
    if (strchr("-?:,[]{}#&*!|>'\"%@` ", s[0]) || s[n - 1] == ' ')
        plain = 0;
    for (size_t i = 0; plain && i < n; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c < 0x20 || c == 0x7f || (c == ':' && (s[i + 1] == ' ' || s[i + 1] == 0)) ||
            (c == '#' && i > 0 && s[i - 1] == ' '))
            plain = 0;
    }
    /* Words and numbers YAML would read as something else than a string. */
    static const char *const special[] = {"true", "false", "yes", "no", "on",
                                          "off",  "null",  "~",   "y",  "n"};
    for (size_t i = 0; plain && i < sizeof special / sizeof special[0]; i++)
        if (strcasecmp(s, special[i]) == 0)
            plain = 0;
    char *end;
    if (plain && (strtod(s, &end), *end == 0))
        plain = 0;
    if (plain) {
        fputs(s, fp);
        return;
    }
    fputc('\'', fp);
    for (size_t i = 0; i < n; i++) {
        if (s[i] == '\'')
            fputc('\'', fp);
        fputc(s[i], fp);
    }
    fputc('\'', fp);
}

static const char anim_axis[4] = {'x', 'y', 'z', 'w'};

/* A value of comps components: a scalar, or {x: , y: , z: [, w: ]}. */
static void anim_value(FILE *fp, const float *v, int comps)
{
    char b[40];
    if (comps == 1) {
        fputs(anim_num(b, v[0]), fp);
        return;
    }
    fputc('{', fp);
    for (int c = 0; c < comps; c++)
        fprintf(fp, "%s%c: %s", c ? ", " : "", anim_axis[c], anim_num(b, v[c]));
    fputc('}', fp);
}

/* The `curve:` block of one curve of comps components: kc's keys, their
 * values and slopes from component comp0 on (the Hermite slopes Unity
 * evaluates: in and out the same); own: a one-component curve's own keys
 * (rf_keys_curve.cmask), as the editor curves have. */
static void anim_curve(FILE *fp, int comps, const rf_keys_curve *kc, int comp0, int own,
                       const anim_clip *cl)
{
    static const float third[4] = {0.33333334f, 0.33333334f, 0.33333334f, 0.33333334f};
    double dt = 1.0 / cl->fps;
    char b[40];
    /* Reduced clips write one-component keys as flow mappings, a line a
     * key: a flat mapping of scalars as a block sequence's item, the shape
     * Unity writes itself (a Transform's `m_Children:` `- {fileID: 4}`
     * items, a Renderer's `- {fileID: N, guid: G, type: 2}` materials;
     * UnityYAML's manual: "supports both flow and block styles" of
     * mappings; tests/anim_flow_check.py). The same keys, a third of the
     * bytes: in block style Ges01's clip would be 9.4x smaller than every
     * key, not 10.8x. */
    int flow = cl->compact && comps == 1;
    /* Reduced: a curve that holds one value (every key of every
     * component the same, slopes 0) is one key, as Unity's own clips have
     * constant curves; its editor curves too (so that their keys' union
     * stays the curve's). */
    int single = cl->reduced && kc->count > 0;
    for (size_t i = 0; single && i < kc->count * (size_t)kc->comps; i++)
        single = kc->value[i] == kc->value[i % (size_t)kc->comps] && kc->slope[i] == 0.0f &&
                 (!kc->cslope || kc->cslope[i] == 0.0f);
    fputs("  - curve:\n      serializedVersion: 2\n      m_Curve:\n", fp);
    for (size_t i = 0; i < (single ? 1 : kc->count); i++) {
        size_t k = kc->frame[i], at = i * (size_t)kc->comps + (size_t)comp0;
        if (own && kc->cmask && !kc->cmask[at])
            continue; /* not a key of this component's own curve */
        const float *slope = (own && kc->cslope ? kc->cslope : kc->slope) + at;
        const float *value = kc->value + at;
        float v6[4];
        /* Reduced keys: values to 6 decimals (a millionth of a unit
         * quaternion or of a metre, well inside the bound's margin). */
        for (int c = 0; cl->reduced && c < comps; c++)
            v6[c] = (float)(round((double)value[c] * 1e6) / 1e6);
        fprintf(fp,
                flow ? "      - {serializedVersion: 3, time: %s, value: "
                     : "      - serializedVersion: 3\n        time: %s\n        value: ",
                anim_num(b, (float)((double)k * dt)));
        anim_value(fp, cl->reduced ? v6 : value, comps);
        fputs(flow ? ", inSlope: " : "\n        inSlope: ", fp);
        anim_value(fp, slope, comps);
        fputs(flow ? ", outSlope: " : "\n        outSlope: ", fp);
        anim_value(fp, slope, comps);
        fputs(flow ? ", tangentMode: 0, weightedMode: 0, inWeight: "
                   : "\n        tangentMode: 0\n        weightedMode: 0\n        inWeight: ",
              fp);
        anim_value(fp, third, comps);
        fputs(flow ? ", outWeight: " : "\n        outWeight: ", fp);
        anim_value(fp, third, comps);
        fputs(flow ? "}\n" : "\n", fp);
    }
    fputs("      m_PreInfinity: 2\n      m_PostInfinity: 2\n      m_RotationOrder: 4\n", fp);
}

/* The tail of a float curve entry. */
static void anim_float_tail(FILE *fp, const char *attr, const char *path, int class_id)
{
    fputs("    attribute: ", fp);
    anim_str(fp, attr);
    fputs("\n    path: ", fp);
    anim_str(fp, path);
    fprintf(fp, "\n    classID: %d\n    script: {fileID: 0}\n", class_id);
}

static void anim_path_tail(FILE *fp, const char *path)
{
    fputs("    path: ", fp);
    anim_str(fp, path);
    fputc('\n', fp);
}

static void anim_binding(FILE *fp, const char *path, uint32_t attr, int type_id, int custom)
{
    fprintf(fp,
            "    - serializedVersion: 2\n      path: %lu\n      attribute: %lu\n"
            "      script: {fileID: 0}\n      typeID: %d\n      customType: %d\n"
            "      isPPtrCurve: 0\n",
            (unsigned long)anim_crc32(path), (unsigned long)attr, type_id, custom);
}

static const char *const rot_attr_2015[4] = {"localRotation.x", "localRotation.y",
                                             "localRotation.z", "localRotation.w"};
static const char *const rot_attr[4] = {"m_LocalRotation.x", "m_LocalRotation.y",
                                        "m_LocalRotation.z", "m_LocalRotation.w"};
static const char *const pos_attr[3] = {"m_LocalPosition.x", "m_LocalPosition.y",
                                        "m_LocalPosition.z"};

/* The float curves (m_FloatCurves, and again in m_EditorCurves). */
static void anim_floats(FILE *fp, const anim_clip *cl, const anim_setup *su, int editor)
{
    for (size_t i = 0; su->style2015 && i < cl->bones; i++)
        for (int c = 0; c < 4; c++) {
            size_t b = (size_t)cl->bone[i];
            anim_curve(fp, 1, &cl->keys.rot[b], c, 0, cl);
            anim_float_tail(fp, rot_attr_2015[c], cl->path[b], 4);
        }
    for (size_t i = 0; !su->style2015 && editor && i < cl->bones; i++) {
        size_t b = (size_t)cl->bone[i];
        if (i == 0 && cl->root_pos)
            for (int c = 0; c < 3; c++) {
                anim_curve(fp, 1, &cl->keys.pos, c, 1, cl);
                anim_float_tail(fp, pos_attr[c], cl->path[b], 4);
            }
        for (int c = 0; c < 4; c++) {
            anim_curve(fp, 1, &cl->keys.rot[b], c, 1, cl);
            anim_float_tail(fp, rot_attr[c], cl->path[b], 4);
        }
    }
    for (size_t i = 0; i < cl->faces; i++) {
        anim_curve(fp, 1, &cl->keys.scalar[i], 0, 0, cl);
        anim_float_tail(fp, cl->face_attr[i], su->face_path, 137);
    }
}

static void anim_write_clip(FILE *fp, const char *name, const anim_clip *cl, const anim_setup *su)
{
    size_t f = cl->frames;
    int vectors = !su->style2015 && cl->bones > 0;
    int floats = su->style2015 ? cl->bones + cl->faces > 0 : cl->faces > 0;
    char b[40];
    fputs("%YAML 1.1\n%TAG !u! tag:unity3d.com,2011:\n--- !u!74 &7400000\nAnimationClip:\n"
          "  m_ObjectHideFlags: 0\n  m_CorrespondingSourceObject: {fileID: 0}\n"
          "  m_PrefabInstance: {fileID: 0}\n  m_PrefabAsset: {fileID: 0}\n  m_Name: ",
          fp);
    anim_str(fp, name);
    fprintf(fp,
            "\n  serializedVersion: 6\n  m_Legacy: %d\n  m_Compressed: 0\n"
            "  m_UseHighQualityCurve: 1\n",
            su->legacy);
    fputs(vectors ? "  m_RotationCurves:\n" : "  m_RotationCurves: []\n", fp);
    for (size_t i = 0; vectors && i < cl->bones; i++) {
        size_t bi = (size_t)cl->bone[i];
        anim_curve(fp, 4, &cl->keys.rot[bi], 0, 0, cl);
        anim_path_tail(fp, cl->path[bi]);
    }
    fputs("  m_CompressedRotationCurves: []\n  m_EulerCurves: []\n", fp);
    if (vectors && cl->root_pos) {
        fputs("  m_PositionCurves:\n", fp);
        anim_curve(fp, 3, &cl->keys.pos, 0, 0, cl);
        anim_path_tail(fp, cl->path[cl->bone[0]]);
    } else {
        fputs("  m_PositionCurves: []\n", fp);
    }
    fputs("  m_ScaleCurves: []\n", fp);
    fputs(floats ? "  m_FloatCurves:\n" : "  m_FloatCurves: []\n", fp);
    anim_floats(fp, cl, su, 0);
    fprintf(fp,
            "  m_PPtrCurves: []\n  m_SampleRate: %s\n  m_WrapMode: 0\n  m_Bounds:\n"
            "    m_Center: {x: 0, y: 0, z: 0}\n    m_Extent: {x: 0, y: 0, z: 0}\n"
            "  m_ClipBindingConstant:\n",
            anim_num(b, (float)cl->fps));
    int bindings = !su->legacy && (cl->bones > 0 || cl->faces > 0);
    fputs(bindings ? "    genericBindings:\n" : "    genericBindings: []\n", fp);
    if (bindings) {
        if (vectors && cl->root_pos)
            anim_binding(fp, cl->path[cl->bone[0]], 1, 4, 0);
        for (size_t i = 0; vectors && i < cl->bones; i++)
            anim_binding(fp, cl->path[cl->bone[i]], 2, 4, 0);
        for (size_t i = 0; su->style2015 && i < cl->bones; i++)
            for (int c = 0; c < 4; c++)
                anim_binding(fp, cl->path[cl->bone[i]], anim_crc32(rot_attr_2015[c]), 4, 0);
        for (size_t i = 0; i < cl->faces; i++)
            anim_binding(fp, su->face_path, anim_crc32(cl->face_attr[i] + strlen("blendShape.")),
                         137, 20);
    }
    fprintf(fp,
            "    pptrCurveMapping: []\n  m_AnimationClipSettings:\n    serializedVersion: 2\n"
            "    m_AdditiveReferencePoseClip: {fileID: 0}\n    m_AdditiveReferencePoseTime: 0\n"
            "    m_StartTime: 0\n    m_StopTime: %s\n    m_OrientationOffsetY: 0\n"
            "    m_Level: 0\n    m_CycleOffset: 0\n    m_HasAdditiveReferencePose: 0\n"
            "    m_LoopTime: 0\n    m_LoopBlend: 0\n    m_LoopBlendOrientation: 0\n"
            "    m_LoopBlendPositionY: 0\n    m_LoopBlendPositionXZ: 0\n"
            "    m_KeepOriginalOrientation: 0\n    m_KeepOriginalPositionY: 1\n"
            "    m_KeepOriginalPositionXZ: 0\n    m_HeightFromFeet: 0\n    m_Mirror: 0\n",
            anim_num(b, (float)((double)(f - 1) / cl->fps)));
    fputs(cl->bones + cl->faces > 0 ? "  m_EditorCurves:\n" : "  m_EditorCurves: []\n", fp);
    anim_floats(fp, cl, su, 1);
    fputs("  m_EulerEditorCurves: []\n  m_HasGenericRootTransform: 0\n"
          "  m_HasMotionFloatCurves: 0\n  m_Events: []\n",
          fp);
}

/* ---- transform paths ---- */

/* A bone name without a "prefix:" (mixamorig:Hips -> Hips). */
static const char *anim_bare(const char *name)
{
    const char *c = strrchr(name, ':');
    return c ? c + 1 : name;
}

static int anim_find_bone(const rf_rig *rig, const char *name)
{
    for (size_t i = 0; i < rig->count; i++)
        if (!rig->bones[i].end_site &&
            strcasecmp(anim_bare(rig->bones[i].name), anim_bare(name)) == 0)
            return (int)i;
    return -1;
}

static char *anim_trim(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' || s[n - 1] == '\n'))
        s[--n] = 0;
    return s;
}

/* Reads the user's paths for rig into paths[bone] ("" for none). */
static int anim_read_paths(char (*paths)[ANIM_PATH_MAX], const rf_rig *rig, const char *file)
{
    char line[ANIM_PATH_MAX + 64];
    long lineno = 0;
    size_t matched = 0;
    int err = 0;
    FILE *fp = fopen(file, "r");
    if (!fp)
        return rf_error_set(RF_EIO, file, 0, 0, "cannot open: %s", strerror(errno));
    for (size_t i = 0; i < RF_MAX_JOINTS; i++)
        paths[i][0] = 0;
    while (err == 0 && fgets(line, sizeof line, fp)) {
        lineno++;
        size_t len = strlen(line);
        if (len == sizeof line - 1 && line[len - 1] != '\n') {
            err = rf_error_set(RF_EPARSE, file, lineno, 1, "line longer than %d characters",
                               ANIM_PATH_MAX - 1);
            break;
        }
        char *s = anim_trim(line);
        if (!*s || *s == '#')
            continue;
        char *eq = strchr(s, '=');
        const char *path = s;
        int bone;
        if (eq) {
            *eq = 0;
            char *name = anim_trim(s);
            path = anim_trim(eq + 1);
            bone = anim_find_bone(rig, name);
            if (bone < 0) {
                err = rf_error_set(RF_EPARSE, file, lineno, 1, "'%s' is no bone of the %s rig",
                                   name, rig->name);
                break;
            }
        } else {
            const char *last = strrchr(path, '/');
            bone = anim_find_bone(rig, last ? last + 1 : path);
            if (bone < 0)
                continue; /* a transform of the avatar that is no bone of ours */
        }
        if (strlen(path) >= ANIM_PATH_MAX) {
            err = rf_error_set(RF_EPARSE, file, lineno, 1, "path too long");
            break;
        }
        if (paths[bone][0] == 0)
            matched++;
        snprintf(paths[bone], ANIM_PATH_MAX, "%s", path);
    }
    if (err == 0 && ferror(fp))
        err = rf_error_set(RF_EIO, file, 0, 0, "read failed: %s", strerror(errno));
    fclose(fp);
    if (err == 0 && matched == 0)
        err = rf_error_set(RF_EINVAL, file, 0, 0, "no path names a bone of the %s rig", rig->name);
    return err;
}

/* Transform paths of every bone: the user's, or the rig's hierarchy
 * (under the avatar root for the 2015 style). */
static int anim_paths(anim_clip *cl, const rf_rig *rig, const anim_setup *su,
                      const rf_write_options *opt)
{
    int err;
    if (su->has_paths)
        return (err = anim_read_paths(cl->path, rig, opt->paths_file)) < 0 ? err : 0;
    for (size_t i = 0; i < rig->count; i++) {
        const rf_rig_bone *b = &rig->bones[i];
        char *p = cl->path[i];
        int n;
        if (b->parent >= 0) {
            /* parent < i, so the parent's path is a different buffer. */
            const char *pp = cl->path[b->parent];
            size_t lp = strlen(pp), lb = strlen(b->name);
            if (lp + 1 + lb >= ANIM_PATH_MAX)
                return rf_error_set(RF_ERANGE, NULL, 0, 0, "transform path of %s too long",
                                    b->name);
            memcpy(p, pp, lp);
            p[lp] = '/';
            memcpy(p + lp + 1, b->name, lb + 1);
            n = (int)(lp + 1 + lb);
        } else if (su->style2015)
            n = snprintf(p, ANIM_PATH_MAX, "%s/%s", su->avatar_root, b->name);
        else
            n = snprintf(p, ANIM_PATH_MAX, "%s", b->name);
        if (n < 0 || n >= ANIM_PATH_MAX)
            return rf_error_set(RF_ERANGE, NULL, 0, 0, "transform path of %s too long", b->name);
    }
    return 0;
}

/* ---- sampling ---- */

static void anim_clip_free(anim_clip *cl)
{
    free(cl->rot);
    free(cl->pos);
    free(cl->face);
    free(cl->path);
    free(cl->fixed);
    free(cl->contact);
    rf_keys_result_dispose(&cl->keys);
    memset(cl, 0, sizeof *cl);
}

/* Samples body m (NULL for none) and the face (NULL for none) on grid. */
static int anim_sample(anim_clip *cl, const rf_motion *m, const rf_export_face *face,
                       const rf_export_grid *g, const anim_setup *su, const rf_write_options *opt,
                       const char *where)
{
    size_t f = g->frames;
    int err;
    cl->frames = f;
    cl->fps = g->fps;
    cl->path = calloc(RF_MAX_JOINTS, sizeof *cl->path);
    if (!cl->path)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    if (m) {
        const rf_rig *rig = &m->rig;
        if ((err = anim_paths(cl, rig, su, opt)) < 0)
            return err;
        for (size_t i = 0; i < rig->count; i++)
            if (!rig->bones[i].end_site && cl->path[i][0])
                cl->bone[cl->bones++] = (int)i;
        cl->root_pos = !su->style2015 && cl->bones > 0 && cl->bone[0] == 0;
    }
    if (face && face->count) {
        cl->faces = face->count;
        for (size_t i = 0; i < face->count; i++)
            snprintf(cl->face_attr[i], sizeof cl->face_attr[i], "blendShape.%s%s",
                     su->style2015 ? "Facial_Blends." : "", face->names[i]);
    }
    if (m && cl->bones) {
        cl->rig_bones = m->rig.count;
        for (size_t b = 0; b < cl->rig_bones; b++) {
            rf_vec3 o = m->rig.bones[b].offset;
            cl->parent[b] = m->rig.bones[b].parent;
            cl->offset[b] = rf_vec3_make(o.x, o.y, -o.z);
        }
    }
    cl->rot = malloc((cl->rig_bones ? cl->rig_bones : 1) * f * 4 * sizeof *cl->rot);
    cl->pos = malloc(f * 3 * sizeof *cl->pos);
    cl->face = malloc((cl->faces ? cl->faces : 1) * f * sizeof *cl->face);
    cl->fixed = calloc(f, 1);
    cl->contact = calloc(f, 1);
    if (!cl->rot || !cl->pos || !cl->face || !cl->fixed || !cl->contact)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory for %zu frames", f);
    float w[RF_MAX_FACE_CHANNELS];
    memset(w, 0, sizeof w);
    for (size_t k = 0; k < f; k++) {
        int64_t t = rf_export_grid_time(g, k);
        if (m && cl->bones) {
            rf_pose pose;
            rf_motion_sample(m, t, g->gap_us, &pose);
            rf_vec3 root = rf_vec3_add(pose.root, m->rig.bones[0].offset);
            cl->pos[k * 3 + 0] = root.x;
            cl->pos[k * 3 + 1] = root.y;
            cl->pos[k * 3 + 2] = -root.z;
            for (size_t i = 0; i < cl->rig_bones; i++) {
                rf_quat q = rf_quat_normalize(pose.local[i]);
                q = rf_quat_make(-q.x, -q.y, q.z, q.w);
                float *v = cl->rot + (i * f + k) * 4;
                if (k > 0) {
                    const float *p = v - 4;
                    q = rf_quat_align(q, rf_quat_make(p[0], p[1], p[2], p[3]));
                } else if (q.w < 0) {
                    q = rf_quat_negate(q);
                }
                v[0] = q.x;
                v[1] = q.y;
                v[2] = q.z;
                v[3] = q.w;
            }
        }
        if (cl->faces) {
            rf_export_face_sample(face, t, w);
            for (size_t i = 0; i < cl->faces; i++)
                cl->face[i * f + k] = 100.0f * w[i];
        }
    }
    return 0;
}

/* The keys of every curve: all of them, or reduced under the FK bound
 * (keys.h), never across a dropped-frame gap of body m. */
static int anim_keys(anim_clip *cl, const rf_export_body *eb, const rf_export_grid *g,
                     const rf_write_options *opt, const char *where)
{
    rf_keys_options ko;
    rf_keys_input in;
    size_t f = cl->frames;
    uint8_t animated[RF_MAX_JOINTS], curve_bits[RF_MAX_JOINTS + 1];
    const rf_motion *m = eb ? &eb->motion : NULL;
    int err;
    rf_keys_options_init(&ko);
    if (opt->keys && (err = rf_keys_options_parse(&ko, opt->keys)) < 0)
        return err;
    double *t = malloc(f * sizeof *t);
    int64_t *t_us = malloc(f * sizeof *t_us);
    if (!t || !t_us) {
        free(t);
        free(t_us);
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    }
    for (size_t k = 0; k < f; k++) {
        t[k] = (double)k / cl->fps;
        t_us[k] = rf_export_grid_time(g, k);
    }
    if (m && cl->rig_bones) {
        rf_keys_gap_frames(cl->fixed, t_us, f, m->t_us, m->count, g->gap_us);
        if (rf__keys_contacts(cl->contact, curve_bits, eb, t_us, f, opt->mirror) < 0) {
            free(t);
            free(t_us);
            return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
        }
    }
    memset(animated, 0, sizeof animated);
    for (size_t i = 0; i < cl->bones; i++)
        animated[cl->bone[i]] = 1;
    memset(&in, 0, sizeof in);
    in.interp = RF_KEYS_HERMITE;
    in.frames = f;
    in.t = t;
    in.bones = cl->rig_bones;
    in.parent = cl->parent;
    in.offset = cl->offset;
    in.rot = cl->rot;
    in.animated = animated;
    in.root_pos = cl->root_pos ? cl->pos : NULL;
    in.scalars = cl->faces;
    in.scalar = cl->face;
    in.fixed = cl->fixed;
    /* The editor curves, one a component, get keys of their own. */
    in.components = !(opt->anim_style && strcmp(opt->anim_style, "reflecta-2015") == 0);
    if (m && cl->rig_bones) {
        in.fixed_bits = cl->contact;
        in.curve_bits = curve_bits;
    }
    err = rf_keys_reduce(&cl->keys, &in, &ko);
    cl->reduced = !ko.all;
    cl->compact = cl->reduced && in.components;
    free(t);
    free(t_us);
    if (err < 0) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s", rf_error_last()->message);
        return rf_error_set(err, where, 0, 0, "%s", msg);
    }
    return 0;
}

/* ---- the writer ---- */

/* The clip's name: the file name without directory and extension. */
static void anim_clip_name(char *out, size_t size, const char *path)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    const char *dot = strrchr(base, '.');
    int n = dot && dot > base ? (int)(dot - base) : (int)strlen(base);
    snprintf(out, size, "%.*s", n, base);
}

/* <stem>.body<k>.anim beside path. */
/* Solves body id (or none, for a face-only clip) and writes its clip. */
static int anim_write_body(FILE *fp, const char *path, anim_writer *aw, const uint64_t *id,
                           const rf_export_face *face, const rf_export_grid *g,
                           const anim_setup *su, const rf_solve_options *so)
{
    anim_clip cl;
    rf_export_body eb;
    char name[256];
    int err, solved = 0;
    memset(&cl, 0, sizeof cl);
    if (id) {
        const char *rig = aw->take.meta.joint_set == RF_JOINTS_KINECT2 ? su->rig : NULL;
        /* Unity: the writer turns z to -z, so the rig faces -Z to face Unity's +Z. */
        if ((err = rf_export_solve(&eb, &aw->take, *id, rig, so, &aw->w->opt,
                                   rf_vec3_make(0, 0, -1))) < 0) {
            char msg[512];
            snprintf(msg, sizeof msg, "%s", rf_error_last()->message);
            return rf_error_set(err, path, 0, 0, "%s", msg);
        }
        solved = 1;
    }
    err = anim_sample(&cl, solved ? &eb.motion : NULL, face, g, su, &aw->w->opt, path);
    if (err == 0)
        err = anim_keys(&cl, solved ? &eb : NULL, g, &aw->w->opt, path);
    if (err == 0) {
        anim_clip_name(name, sizeof name, path);
        locale_t c = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0);
        locale_t old = c ? uselocale(c) : (locale_t)0;
        anim_write_clip(fp, name, &cl, su);
        if (c) {
            uselocale(old);
            freelocale(c);
        }
        if (ferror(fp))
            err = rf_error_set(RF_EIO, path, 0, 0, "write failed: %s", strerror(errno));
    }
    if (solved)
        rf_export_body_dispose(&eb);
    anim_clip_free(&cl);
    return err;
}

typedef struct {
    const char *path;
    anim_writer *aw;
    uint64_t id;
    const rf_export_face *face;
    const rf_export_grid *g;
    const anim_setup *su;
    const rf_solve_options *so;
} anim_body_job;

static int anim_body_job_write(FILE *fp, void *ctx)
{
    const anim_body_job *j = ctx;
    return anim_write_body(fp, j->path, j->aw, &j->id, j->face, j->g, j->su, j->so);
}

static int anim_w_finish(void *impl)
{
    anim_writer *aw = impl;
    rf_writer *w = aw->w;
    const rf_write_options *opt = &w->opt;
    anim_setup su;
    rf_solve_options so;
    rf_calibration cal;
    rf_export_grid g;
    rf_export_face face;
    uint64_t ids[ANIM_BODIES];
    char path[4200];
    int err;
    memset(&su, 0, sizeof su);
    su.style2015 = opt->anim_style && strcmp(opt->anim_style, "reflecta-2015") == 0;
    su.rig = opt->rig ? opt->rig : "mecanim";
    su.legacy = opt->legacy_clip ? 1 : 0;
    su.face_path = opt->face_path ? opt->face_path : "Body";
    su.avatar_root = opt->avatar_root ? opt->avatar_root : "AvatarFemale";
    su.has_paths = opt->paths_file != NULL;
    if ((err = rf_export_solve_options(&so, &cal, opt)) < 0)
        return err;
    double fps = opt->fps > 0 ? (double)opt->fps : su.style2015 ? 25.0 : 0.0;
    if ((err = rf_export_grid_make(&g, &aw->take, fps, w->path)) < 0)
        return err;
    err = rf_export_face_init(&face, &aw->take, opt->face_map, su.style2015 ? "mixamo" : "arkit");
    if (err < 0)
        return err;
    size_t n = rf_take_body_ids(&aw->take, ids, ANIM_BODIES);
    n = n > ANIM_BODIES ? ANIM_BODIES : n;
    if (n == 0 && face.count == 0) {
        err = rf_error_set(RF_EINVAL, w->path, 0, 0, "no tracked body and no face in the take");
    } else if (opt->body >= 0) {
        if ((size_t)opt->body >= n)
            err = rf_error_set(RF_EINVAL, w->path, 0, 0, "body %d asked, the take has %zu",
                               opt->body, n);
        else
            err = anim_write_body(w->fp, w->path, aw, &ids[opt->body],
                                  opt->body == 0 ? &face : NULL, &g, &su, &so);
    } else {
        err = anim_write_body(w->fp, w->path, aw, n ? &ids[0] : NULL, &face, &g, &su, &so);
        for (size_t k = 0; err == 0 && n > 1 && k < n; k++) {
            rf_export_body_path(path, sizeof path, w->path, ".anim", k + 1);
            anim_body_job job = {path, aw, ids[k], k == 0 ? &face : NULL, &g, &su, &so};
            err = rf_export_write_file(path, anim_body_job_write, &job);
        }
    }
    rf_export_face_dispose(&face);
    return err;
}

static const rf_writer_ops anim_writer_ops = {rf_take_buffer_write, anim_w_finish,
                                              rf_take_buffer_free};

int rf_anim_writer_open(rf_writer *w)
{
    const rf_write_options *opt = &w->opt;
    int err = rf_export_check_options(opt, &w->meta, w->path);
    if (err < 0)
        return err;
    if (opt->anim_style && strcmp(opt->anim_style, "reflecta-2015") != 0 &&
        strcmp(opt->anim_style, "unity") != 0)
        return rf_error_set(RF_EINVAL, w->path, 0, 0,
                            "unknown clip style '%s' (unity, reflecta-2015)", opt->anim_style);
    const char *names[] = {opt->face_path, opt->avatar_root};
    for (size_t i = 0; i < 2; i++)
        if (names[i] && (strlen(names[i]) >= ANIM_PATH_MAX || strchr(names[i], '\n')))
            return rf_error_set(RF_EINVAL, w->path, 0, 0, "bad transform path '%.40s'", names[i]);
    if (opt->keys && (err = rf_keys_options_parse(NULL, opt->keys)) < 0)
        return err;
    if ((err = rf_take_buffer_open(w)) < 0)
        return err;
    w->ops = &anim_writer_ops;
    return 0;
}
