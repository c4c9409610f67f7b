/*
 * gltf.c - the glTF 2.0 writer behind rf_writer (.glb, and .gltf with the
 * buffer embedded): buffers the take, solves every body onto a rig
 * (solve.h) and writes a file that shows the moving figure with no other
 * asset.
 *
 * Per body k (1-based, in order of first appearance):
 *   - a node "Body<k>" at the scene root holding the rig's joint nodes
 *     (names as the rig's bones, rest offsets as translations, every rest
 *     rotation the identity: the T-pose);
 *   - a skin "Body<k>" over every joint, inverse bind matrices of the rest
 *     pose;
 *   - a node "Body<k>_Mannequin" at the scene root (skinned mesh nodes
 *     must not have a parent) with the mannequin (mannequin.h) bound to
 *     the skin;
 *   - in the one animation "Take": a rotation channel for every joint that
 *     is not an End Site and a translation channel for the root, LINEAR,
 *     at the body's real sample times (seconds on the take's clock), or on
 *     a grid when opt->fps is set; with opt->keys "all" a key at every
 *     sample, else (the default) only the keys that keep every joint's FK
 *     within the bound (keys.h: slerped or lerped-and-normalized, as
 *     viewers and Blender evaluate them; never across a gap), each
 *     channel with its own key times (shared where they agree), the
 *     rotations as normalized SHORTs (the bound holds for the rounded
 *     keys), a channel that holds one value as one key, or none where
 *     that value is the node's own (the identity); --keys all writes
 *     every key in floats.
 * Animation data shares one buffer view and identical accessors are
 * written once (gltf_build.c); the mesh's JOINTS_0 / WEIGHTS_0 are
 * UNSIGNED_BYTEs (one joint a vertex). opt->no_mesh (--mesh none) leaves
 * out the mannequin, the face mesh and the materials, and keeps the skin
 * (importers make the armature from it).
 * The face (a take with face channels) goes with the first body: a node
 * "Face" at the scene root with a head mesh skinned to the head bone, one
 * morph target a blend shape (mesh.extras.targetNames, as most importers
 * read them), and a weights channel at the face samples' own times,
 * weights 0..1: every key with opt->keys "all", else one key set for every
 * target that keeps each weight within the scalar bound (keys.h; 0.5 of
 * 0..100 by default), never across a gap in the face samples, the weights
 * as normalized UNSIGNED_SHORTs or BYTEs, whichever is smaller (their
 * rounding within the bound). A take
 * with a face and no body gets the head alone, turned by the face
 * tracker's head pose where it has one.
 *
 * Frames: glTF is right-handed, +Y up, metres, the front facing +Z: the
 * rig's export frame (skeleton.h) as it is.
 *
 * Options (rf_write_options): rig ("mecanim" default, "mixamo", "kinect";
 * a custom take keeps its own hierarchy), face_map ("arkit" default,
 * "mixamo", "vrm", "kinect"), fps (0: real timestamps), mirror,
 * calibration (solve.h), body (-1: every body; N: only the N-th).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "gltf_build.h"
#include "keys_impl.h"
#include "io_impl.h"
#include "reflecta/export.h"
#include "reflecta/keys.h"
#include "reflecta/mannequin.h"
#include "reflecta/solve.h"
#include "reflecta/sys/error.h"

#define GLTF_BODIES 64

typedef rf_take_buffer gltf_writer; /* io_impl.h */

/* Times on the grid. */
static int gltf_times_grid(gltf_times *out, const rf_export_grid *g, const char *where)
{
    int64_t *t = malloc(g->frames * sizeof *t);
    if (!t)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    for (size_t k = 0; k < g->frames; k++)
        t[k] = rf_export_grid_time(g, k);
    int err = rf__gltf_times_make(out, t, g->frames, where);
    free(t);
    return err;
}

/* ---- reduced keys ---- */

/* The input accessors written for reduced curves, by key set, so that
 * curves with the same keys share one. */
typedef struct {
    const rf_keys_curve *keys[RF_MAX_JOINTS + 1];
    int input[RF_MAX_JOINTS + 1];
    size_t count;
} gltf_inputs;

/* The input accessor of curve kc (its keys' times). */
static int gltf_keys_input(gltf_doc *d, gltf_inputs *in, gltf_times *t, const rf_keys_curve *kc)
{
    if (kc->count == t->count)
        return rf__gltf_times_input(d, t);
    for (size_t i = 0; i < in->count; i++)
        if (in->keys[i]->count == kc->count &&
            memcmp(in->keys[i]->frame, kc->frame, kc->count * sizeof *kc->frame) == 0)
            return in->input[i];
    float *sec = malloc(kc->count * sizeof *sec);
    if (!sec) {
        d->failed = 1;
        return -1;
    }
    for (size_t i = 0; i < kc->count; i++)
        sec[i] = t->sec[kc->frame[i]];
    int acc = rf__gltf_accessor_f32(d, sec, kc->count, "SCALAR", 1, 0, 1);
    free(sec);
    if (in->count < sizeof in->keys / sizeof in->keys[0]) {
        in->keys[in->count] = kc;
        in->input[in->count++] = acc;
    }
    return acc;
}

/* The output accessor of curve kc: its keys' values (first..first+count);
 * reduced rotations as normalized SHORTs (the reducer rounded them). */
static int gltf_keys_output(gltf_doc *d, const rf_keys_curve *kc, size_t first, size_t count,
                            int quantized)
{
    const float *v = kc->value + first * (size_t)kc->comps;
    if (kc->comps == 4 && quantized)
        return rf__gltf_accessor_snorm16(d, v, count, "VEC4", 4);
    return rf__gltf_accessor_f32(d, v, count, kc->comps == 3 ? "VEC3" : "VEC4", kc->comps, 0, 0);
}

/* 1 when every key of kc holds the same value. */
static int gltf_keys_constant(const rf_keys_curve *kc)
{
    size_t comps = (size_t)kc->comps;
    for (size_t i = 1; i < kc->count; i++)
        if (memcmp(kc->value + i * comps, kc->value, comps * sizeof *kc->value) != 0)
            return 0;
    return kc->count > 0;
}

/* The channel of node's path from curve kc. Reduced (not --keys all), a
 * curve that holds one value is one key, or no channel at all where that
 * value is the node's own (rest[comps]). */
static void gltf_keys_channel(gltf_doc *d, gltf_inputs *in, gltf_times *t, int node,
                              const char *path, const rf_keys_curve *kc, const float *rest,
                              const rf_keys_options *ko)
{
    if (ko->all || !gltf_keys_constant(kc)) {
        rf__gltf_channel(d, node, path, gltf_keys_input(d, in, t, kc),
                         gltf_keys_output(d, kc, 0, kc->count, !ko->all));
        return;
    }
    int same = 1;
    for (int i = 0; i < kc->comps; i++)
        same &= fabsf(kc->value[i] - rest[i]) <= (kc->comps == 4 ? 2.0f / 32767.0f : 0.0f);
    if (same)
        return;
    float t0 = t->sec[kc->frame[0]];
    rf__gltf_channel(d, node, path, rf__gltf_accessor_f32(d, &t0, 1, "SCALAR", 1, 0, 1),
                     gltf_keys_output(d, kc, 0, 1, 1));
}

/* Reduces the body's curves (LINEAR, as glTF and Blender interpolate
 * them), never across a gap of more than gap_us between m's samples nor,
 * on the curves that pose a foot, across the edges of its contacts. */
static int gltf_keys(rf_keys_result *res, const rf_export_body *eb, const gltf_times *t,
                     const float *root, const float *rot, int64_t gap_us, const rf_keys_options *ko,
                     int mirror, const char *where)
{
    const rf_motion *m = &eb->motion;
    const rf_rig *rig = &m->rig;
    uint8_t curve_bits[RF_MAX_JOINTS + 1];
    int parent[RF_MAX_JOINTS];
    rf_vec3 offset[RF_MAX_JOINTS];
    uint8_t animated[RF_MAX_JOINTS];
    rf_keys_input in;
    double *sec = malloc(t->count * sizeof *sec);
    uint8_t *fixed = calloc(t->count, 1), *contact = calloc(t->count, 1);
    int err;
    if (!sec || !fixed || !contact ||
        rf__keys_contacts(contact, curve_bits, eb, t->t_us, t->count, mirror) < 0) {
        free(sec);
        free(fixed);
        free(contact);
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    }
    for (size_t k = 0; k < t->count; k++)
        sec[k] = (double)t->sec[k];
    for (size_t b = 0; b < rig->count; b++) {
        parent[b] = rig->bones[b].parent;
        offset[b] = rig->bones[b].offset;
        animated[b] = !rig->bones[b].end_site;
    }
    rf_keys_gap_frames(fixed, t->t_us, t->count, m->t_us, m->count, gap_us);
    memset(&in, 0, sizeof in);
    in.interp = RF_KEYS_LINEAR;
    in.frames = t->count;
    in.t = sec;
    in.bones = rig->count;
    in.parent = parent;
    in.offset = offset;
    in.rot = rot;
    in.animated = animated;
    in.root_pos = root;
    in.fixed = fixed;
    in.fixed_bits = contact;
    in.curve_bits = curve_bits;
    in.rot_quantum = 1.0 / 32767.0; /* written as normalized SHORTs */
    in.dense = 1;                   /* curves of many keys share the times of every frame */
    err = rf_keys_reduce(res, &in, ko);
    free(sec);
    free(fixed);
    free(contact);
    if (err < 0) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s", rf_error_last()->message);
        return rf_error_set(err, where, 0, 0, "%s", msg);
    }
    return 0;
}

/* ---- meshes ---- */

/* A primitive's vertex attributes from a mannequin mesh: POSITION, NORMAL
 * and, when skinned, JOINTS_0 / WEIGHTS_0 (one joint at weight 1). */
static int gltf_primitive(gltf_doc *d, cJSON *prim, const rf_mannequin *m, int skinned,
                          int material)
{
    size_t nv = m->vertex_count;
    cJSON *attr = rf__gltf_set_obj(d, prim, "attributes");
    rf__gltf_set_num(
        d, attr, "POSITION",
        rf__gltf_accessor_f32(d, &m->positions[0].x, nv, "VEC3", 3, GLTF_ARRAY_BUFFER, 1));
    rf__gltf_set_num(
        d, attr, "NORMAL",
        rf__gltf_accessor_f32(d, &m->normals[0].x, nv, "VEC3", 3, GLTF_ARRAY_BUFFER, 0));
    if (skinned) {
        /* One joint at weight 1 a vertex: bytes where the joints fit. */
        uint16_t *j = calloc(nv * 4, sizeof *j);
        uint8_t *j8 = calloc(nv * 4, 1);
        float *w = calloc(nv * 4, sizeof *w);
        int small = 1;
        if (!j || !j8 || !w) {
            free(j);
            free(j8);
            free(w);
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        }
        for (size_t i = 0; i < nv; i++) {
            j[4 * i] = m->bones[i];
            j8[4 * i] = (uint8_t)m->bones[i];
            small &= m->bones[i] < 256;
            w[4 * i] = 1.0f;
        }
        rf__gltf_set_num(d, attr, "JOINTS_0",
                         small ? rf__gltf_accessor_u8(d, j8, nv, GLTF_ARRAY_BUFFER)
                               : rf__gltf_accessor_u16(d, j, nv, "VEC4", 4, GLTF_ARRAY_BUFFER));
        rf__gltf_set_num(d, attr, "WEIGHTS_0",
                         rf__gltf_accessor_unorm8(d, w, nv, GLTF_ARRAY_BUFFER));
        free(j);
        free(j8);
        free(w);
    }
    if (nv <= 65535) {
        uint16_t *ix = malloc(m->index_count * sizeof *ix);
        if (!ix)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        for (size_t i = 0; i < m->index_count; i++)
            ix[i] = (uint16_t)m->indices[i];
        rf__gltf_set_num(
            d, prim, "indices",
            rf__gltf_accessor_u16(d, ix, m->index_count, "SCALAR", 1, GLTF_ELEMENT_ARRAY_BUFFER));
        free(ix);
    } else {
        rf__gltf_set_num(
            d, prim, "indices",
            rf__gltf_accessor_u32(d, m->indices, m->index_count, GLTF_ELEMENT_ARRAY_BUFFER));
    }
    rf__gltf_set_num(d, prim, "material", material);
    return 0;
}

/* The materials in use: the body's (index 0) when there are bodies, then
 * the face's. */
static void gltf_materials(gltf_doc *d, int with_body, int with_face)
{
    static const float body[4] = {0.62f, 0.66f, 0.72f, 1.0f}, face[4] = {0.9f, 0.72f, 0.6f, 1.0f};
    const char *names[2] = {"Mannequin", "Face"};
    const float *colour[2] = {body, face};
    for (int i = with_body ? 0 : 1; i < (with_face ? 2 : 1); i++) {
        cJSON *m = rf__gltf_append(d, d->materials, NULL);
        rf__gltf_set_str(d, m, "name", names[i]);
        cJSON *pbr = rf__gltf_set_obj(d, m, "pbrMetallicRoughness");
        rf__gltf_set_floats(d, pbr, "baseColorFactor", colour[i], 4);
        rf__gltf_set_num(d, pbr, "metallicFactor", 0.0);
        rf__gltf_set_num(d, pbr, "roughnessFactor", 0.8);
    }
}

static int gltf_cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

/* The weights channel of node: every key (--keys all), or one key set for
 * every target within the scalar bound (0..100 weights: opt->scalar / 100
 * here), never across a gap (times farther apart than 1.5 times their
 * median step: the face tracker lost the face). */
static int gltf_weights(gltf_doc *d, int node, gltf_times *times, const float *w, size_t count,
                        const rf_keys_options *ko, const char *where)
{
    size_t n = times->count;
    if (ko->all || n < 3) {
        rf__gltf_channel(d, node, "weights", rf__gltf_times_input(d, times),
                         rf__gltf_accessor_f32(d, w, n * count, "SCALAR", 1, 0, 0));
        return 0;
    }
    uint8_t *key = malloc(n), *key8 = malloc(n), *fixed = calloc(n, 1);
    double *sec = malloc(n * sizeof *sec);
    float *kw = malloc(n * count * sizeof *kw), *ks = malloc(n * sizeof *ks);
    int64_t *step = malloc(n * sizeof *step);
    long m = RF_ENOMEM;
    int bytes = 4;
    if (key && key8 && fixed && sec && kw && ks && step) {
        for (size_t k = 0; k < n; k++) {
            sec[k] = (double)times->t_us[k] * 1e-6;
            step[k] = k + 1 < n ? times->t_us[k + 1] - times->t_us[k] : 0;
        }
        qsort(step, n - 1, sizeof *step, gltf_cmp_i64);
        rf_keys_gap_frames(fixed, times->t_us, n, times->t_us, n, step[(n - 1) / 2] * 3 / 2);
        /* Weights in 0..1 as normalized UNSIGNED_SHORTs or BYTEs, whichever
         * takes fewer bytes, each reduced with the bound less its rounding
         * (half a step), so that the written weights hold the bound. */
        int unorm = 1;
        for (size_t i = 0; i < n * count; i++)
            unorm &= w[i] >= 0.0f && w[i] <= 1.0f;
        double tol = ko->scalar / 100.0, tol8 = tol - 0.5 / 255.0;
        m = rf_keys_reduce_set(key, w, n, count, sec, tol - (unorm ? 0.5 / 65535.0 : 0.0), fixed);
        bytes = unorm ? 2 : 4;
        long m8 = unorm && m >= 0 && tol8 > 0.25 * tol
                      ? rf_keys_reduce_set(key8, w, n, count, sec, tol8, fixed)
                      : -1;
        if (m8 >= 0 && (size_t)m8 * (count + 4) < (size_t)m * (2 * count + 4)) {
            memcpy(key, key8, n);
            m = m8;
            bytes = 1;
        }
    }
    if (m >= 0) {
        size_t j = 0;
        for (size_t k = 0; k < n; k++)
            if (key[k]) {
                memcpy(kw + j * count, w + k * count, count * sizeof *kw);
                ks[j++] = times->sec[k];
            }
        rf__gltf_channel(d, node, "weights", rf__gltf_accessor_f32(d, ks, j, "SCALAR", 1, 0, 1),
                         bytes < 4 ? rf__gltf_accessor_unorm(d, kw, j * count, bytes)
                                   : rf__gltf_accessor_f32(d, kw, j * count, "SCALAR", 1, 0, 0));
    }
    free(key8);
    free(key);
    free(fixed);
    free(sec);
    free(kw);
    free(ks);
    free(step);
    if (m == RF_ENOMEM)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    return m < 0 ? (int)m : 0;
}

/* The face node: a head with morph targets, skinned when skin >= 0. Its
 * weights channel at the face samples' times (or the grid's), unless
 * times is NULL (the rest pose only). */
static int gltf_face(gltf_doc *d, const rf_export_face *face, rf_vec3 centre, float radius,
                     int head_bone, int skin, int material, const rf_export_grid *grid,
                     const rf_keys_options *ko, int *node_out, int *mesh_out, gltf_times *times,
                     const char *where)
{
    const char *names[RF_MAX_FACE_CHANNELS];
    rf_mannequin_face fm;
    int err, mesh, node;
    for (size_t i = 0; i < face->count; i++)
        names[i] = face->names[i];
    err = rf_mannequin_face_build(&fm, centre, radius, (uint16_t)(head_bone < 0 ? 0 : head_bone),
                                  names, face->count);
    if (err < 0)
        return err;
    cJSON *m = rf__gltf_append(d, d->meshes, &mesh);
    *mesh_out = mesh;
    rf__gltf_set_str(d, m, "name", "Face");
    cJSON *prims = rf__gltf_set_arr(d, m, "primitives");
    cJSON *prim = rf__gltf_append(d, prims, NULL);
    if ((err = gltf_primitive(d, prim, &fm.mesh, skin >= 0, material)) < 0)
        goto done;
    cJSON *targets = rf__gltf_set_arr(d, prim, "targets");
    size_t nv = fm.mesh.vertex_count;
    for (size_t t = 0; t < fm.target_count; t++) {
        cJSON *tg = rf__gltf_append(d, targets, NULL);
        rf__gltf_set_num(
            d, tg, "POSITION",
            rf__gltf_accessor_f32(d, &fm.targets[t * nv].x, nv, "VEC3", 3, GLTF_ARRAY_BUFFER, 1));
    }
    float zero[RF_MAX_FACE_CHANNELS] = {0};
    rf__gltf_set_floats(d, m, "weights", zero, (int)face->count);
    cJSON *extras = rf__gltf_set_obj(d, m, "extras");
    cJSON *tn = rf__gltf_set_arr(d, extras, "targetNames");
    for (size_t i = 0; i < face->count; i++)
        rf__gltf_push_str(d, tn, face->names[i]);
    cJSON *n = rf__gltf_node(d, "Face", &node);
    rf__gltf_set_num(d, n, "mesh", mesh);
    if (skin >= 0)
        rf__gltf_set_num(d, n, "skin", skin);
    rf__gltf_push_num(d, d->scene_nodes, node);
    *node_out = node;
    if (!times)
        goto done; /* the rest pose only */

    /* The weights at the face's own times, or on the grid. */
    int64_t *t = malloc((face->track.count ? face->track.count : 1) * sizeof *t);
    float *w = NULL;
    if (!t) {
        err = rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
        goto done;
    }
    if (grid) {
        err = gltf_times_grid(times, grid, where);
    } else {
        float tmp[RF_MAX_FACE_CHANNELS];
        for (size_t k = 0; k < face->track.count; k++)
            rf_export_face_at(face, k, tmp, &t[k]);
        err = rf__gltf_times_make(times, t, face->track.count, where);
    }
    free(t);
    if (err < 0)
        goto done;
    w = malloc(times->count * face->count * sizeof *w);
    if (!w) {
        err = rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
        goto done;
    }
    for (size_t k = 0; k < times->count; k++)
        rf_export_face_sample(face, times->t_us[k], w + k * face->count);
    err = gltf_weights(d, node, times, w, face->count, ko, where);
    free(w);
done:
    rf_mannequin_face_dispose(&fm);
    return err;
}

/* ---- a body ---- */

/* The body node's extras.reflecta: its space, its floor (this node's
 * frame) and its feet's contacts as [start, end] seconds. */
static void gltf_body_extras(gltf_doc *d, cJSON *node, const rf_export_body *eb)
{
    cJSON *r = rf__gltf_set_obj(d, rf__gltf_set_obj(d, node, "extras"), "reflecta");
    rf__gltf_set_str(d, r, "space", eb->standard ? "standard" : "camera");
    if (eb->has_floor)
        rf__gltf_set_floats(d, r, "floor", eb->floor, 4);
    cJSON *c = rf__gltf_set_obj(d, r, "contacts");
    static const char *const names[2] = {"left", "right"};
    for (int k = 0; k < 2; k++) {
        uint8_t bit = k == 0 ? RF_CONTACT_LEFT : RF_CONTACT_RIGHT;
        size_t n = rf_export_contact_spans(eb, bit, NULL, 0);
        int64_t *sp = malloc((n ? n : 1) * 2 * sizeof *sp);
        cJSON *arr = rf__gltf_set_arr(d, c, names[k]);
        if (!sp) {
            d->failed = 1;
            return;
        }
        rf_export_contact_spans(eb, bit, sp, n);
        for (size_t i = 0; i < n; i++) {
            float v[2] = {(float)((double)sp[2 * i] * 1e-6), (float)((double)sp[2 * i + 1] * 1e-6)};
            cJSON *span = cJSON_CreateArray();
            if (!span || !arr || !cJSON_AddItemToArray(arr, span)) {
                cJSON_Delete(span);
                d->failed = 1;
                break;
            }
            rf__gltf_push_num(d, span, rf__gltf_short(v[0]));
            rf__gltf_push_num(d, span, rf__gltf_short(v[1]));
        }
        free(sp);
    }
}

static int gltf_body(gltf_doc *d, const rf_export_body *eb, size_t k, const rf_export_face *face,
                     const rf_export_grid *grid, int64_t gap_us, const rf_keys_options *ko,
                     int mirror, const gltf_scene_options *so, gltf_scene_info *info,
                     const char *where)
{
    const rf_motion *m = &eb->motion;
    const rf_rig *rig = &m->rig;
    size_t nb = rig->count;
    rf_vec3 rest[RF_MAX_JOINTS];
    rf_mannequin_options mo;
    rf_mannequin man;
    gltf_times times, ftimes;
    char name[64];
    float *root = NULL, *rot = NULL;
    int err, group, first = -1, skin = -1, mesh, node;
    memset(&times, 0, sizeof times);
    memset(&ftimes, 0, sizeof ftimes);
    rf_rig_rest_positions(rig, rest);

    /* The joints, under the body's group node; the rest pose stands on
     * y = 0 (its lowest joint), the animation starts where the take does. */
    float lowest = 0.0f;
    for (size_t i = 0; i < nb; i++)
        lowest = rest[i].y < lowest ? rest[i].y : lowest;
    snprintf(name, sizeof name, "Body%zu", k + 1);
    cJSON *g = rf__gltf_node(d, name, &group);
    rf__gltf_push_num(d, d->scene_nodes, group);
    gltf_body_extras(d, g, eb);
    for (size_t i = 0; i < nb; i++) {
        int idx;
        cJSON *n = rf__gltf_node(d, rig->bones[i].name, &idx);
        if (i == 0)
            first = idx;
        rf_vec3 t = rig->bones[i].offset;
        if (i == 0 && !so->anim)
            t = rf_vec3_make(0.0f, -lowest, 0.0f);
        else if (i == 0 && m->count > 0)
            t = rf_vec3_add(t, m->root[0]);
        rf__gltf_set_floats(d, n, "translation", &t.x, 3);
    }
    if (d->failed)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    rf__gltf_push_num(d, rf__gltf_set_arr(d, g, "children"), first);
    for (size_t i = 0; i < nb; i++) {
        cJSON *children = NULL;
        for (size_t c = i + 1; c < nb; c++) {
            if (rig->bones[c].parent != (int)i)
                continue;
            if (!children)
                children =
                    rf__gltf_set_arr(d, cJSON_GetArrayItem(d->nodes, first + (int)i), "children");
            rf__gltf_push_num(d, children, first + (int)c);
        }
    }
    if (info) {
        info->first_joint = first;
        info->rig = *rig;
        info->rest_hips = rf_vec3_make(0.0f, -lowest, 0.0f);
        if (m->count > 0)
            info->rest_hips.x = m->root[0].x, info->rest_hips.z = m->root[0].z;
    }
    rf_mannequin_options_init(&mo, rig, rig->kinect ? m->rest : NULL);
    mo.no_head = face && face->count > 0 && mo.head_bone >= 0;
    if (!so->mesh && !so->skin)
        goto motion;

    /* The skin: inverse bind matrices of the rest pose (translations). */
    float *ibm = calloc(nb * 16, sizeof *ibm);
    if (!ibm)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    for (size_t i = 0; i < nb; i++) {
        float *mt = ibm + 16 * i;
        mt[0] = mt[5] = mt[10] = mt[15] = 1.0f;
        mt[12] = -rest[i].x;
        mt[13] = -rest[i].y;
        mt[14] = -rest[i].z;
    }
    cJSON *s = rf__gltf_append(d, d->skins, &skin);
    rf__gltf_set_str(d, s, "name", name);
    rf__gltf_set_num(d, s, "inverseBindMatrices",
                     rf__gltf_accessor_f32(d, ibm, nb, "MAT4", 16, 0, 0));
    rf__gltf_set_num(d, s, "skeleton", first);
    cJSON *joints = rf__gltf_set_arr(d, s, "joints");
    for (size_t i = 0; i < nb; i++)
        rf__gltf_push_num(d, joints, first + (int)i);
    free(ibm);
    if (!so->mesh)
        goto motion;

    /* The mannequin, at the scene root. */
    if ((err = rf_mannequin_build(&man, rig, &mo)) < 0)
        return err;
    cJSON *me = rf__gltf_append(d, d->meshes, &mesh);
    snprintf(name, sizeof name, "Body%zu_Mannequin", k + 1);
    rf__gltf_set_str(d, me, "name", name);
    cJSON *prim = rf__gltf_append(d, rf__gltf_set_arr(d, me, "primitives"), NULL);
    err = gltf_primitive(d, prim, &man, 1, 0);
    rf_mannequin_dispose(&man);
    if (err < 0)
        return err;
    cJSON *mn = rf__gltf_node(d, name, &node);
    rf__gltf_set_num(d, mn, "mesh", mesh);
    rf__gltf_set_num(d, mn, "skin", skin);
    rf__gltf_push_num(d, d->scene_nodes, node);

motion:
    if (!so->anim)
        goto face;
    /* The motion: real sample times, or the grid. */
    err = grid ? gltf_times_grid(&times, grid, where)
               : rf__gltf_times_make(&times, m->t_us, m->count, where);
    if (err < 0)
        return err;
    root = malloc(times.count * 3 * sizeof *root);
    rot = malloc(times.count * nb * 4 * sizeof *rot);
    if (!root || !rot) {
        err = rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory for %zu samples", times.count);
        goto done;
    }
    for (size_t i = 0; i < times.count; i++) {
        rf_pose pose;
        rf_motion_sample(m, times.t_us[i], grid ? grid->gap_us : INT64_MAX, &pose);
        rf_vec3 r = rf_vec3_add(pose.root, rig->bones[0].offset);
        memcpy(root + 3 * i, &r.x, 3 * sizeof(float));
        for (size_t b = 0; b < nb; b++) {
            rf_quat q = rf_quat_normalize(pose.local[b]);
            float *v = rot + (b * times.count + i) * 4;
            if (i > 0)
                q = rf_quat_align(q, rf_quat_make(v[-4], v[-3], v[-2], v[-1]));
            else if (q.w < 0)
                q = rf_quat_negate(q);
            v[0] = q.x;
            v[1] = q.y;
            v[2] = q.z;
            v[3] = q.w;
        }
    }
    rf_keys_result keys;
    gltf_inputs inputs;
    if ((err = gltf_keys(&keys, eb, &times, root, rot, gap_us, ko, mirror, where)) < 0)
        goto done;
    inputs.count = 0;
    static const float identity[4] = {0.0f, 0.0f, 0.0f, 1.0f};
    rf_vec3 rest0 =
        rf_vec3_add(rig->bones[0].offset, m->count > 0 ? m->root[0] : rf_vec3_make(0, 0, 0));
    gltf_keys_channel(d, &inputs, &times, first, "translation", &keys.pos, &rest0.x, ko);
    for (size_t b = 0; b < nb; b++)
        if (!rig->bones[b].end_site)
            gltf_keys_channel(d, &inputs, &times, first + (int)b, "rotation", &keys.rot[b],
                              identity, ko);
    rf_keys_result_dispose(&keys);
    if (d->failed) {
        err = rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
        goto done;
    }
face:
    err = 0;
    if (so->mesh && face && face->count > 0) {
        rf_vec3 centre = mo.head_bone >= 0 ? mo.head_centre : rf_vec3_make(0, 0, 0);
        float radius = mo.head_bone >= 0 ? mo.head_radius : 0.115f;
        err =
            gltf_face(d, face, centre, radius, mo.head_bone, mo.head_bone >= 0 ? skin : -1, 1, grid,
                      ko, &info->face_node, &info->face_mesh, so->anim ? &ftimes : NULL, where);
    }
done:
    free(root);
    free(rot);
    rf__gltf_times_free(&times);
    rf__gltf_times_free(&ftimes);
    return err;
}

/* A face without a body: the head alone, turned by the head pose. */
static int gltf_face_only(gltf_doc *d, const rf_export_face *face, const rf_export_grid *grid,
                          const rf_keys_options *ko, const char *where)
{
    gltf_times times;
    int node, err;
    memset(&times, 0, sizeof times);
    int mesh;
    err = gltf_face(d, face, rf_vec3_make(0, 0, 0), 0.115f, -1, -1, 0, grid, ko, &node, &mesh,
                    &times, where);
    size_t heads = 0;
    float *rot = err < 0 ? NULL : malloc(times.count * 4 * sizeof *rot);
    if (err == 0 && !rot)
        err = rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    for (size_t k = 0; err == 0 && k < times.count; k++) {
        rf_face f;
        rf_quat q = rf_quat_identity();
        if (rf_face_track_sample(&f, &face->track, times.t_us[k], RF_FACE_LINEAR, 0) > 0 &&
            f.has_head) {
            q = rf_quat_normalize(rf_solve_map_rotation(f.head_rot, 0));
            heads++;
        }
        if (k > 0)
            q = rf_quat_align(
                q, rf_quat_make(rot[4 * k - 4], rot[4 * k - 3], rot[4 * k - 2], rot[4 * k - 1]));
        memcpy(rot + 4 * k, &q.x, 4 * sizeof(float));
    }
    if (err == 0 && heads > 0)
        rf__gltf_channel(d, node, "rotation", rf__gltf_times_input(d, &times),
                         rf__gltf_accessor_f32(d, rot, times.count, "VEC4", 4, 0, 0));
    free(rot);
    rf__gltf_times_free(&times);
    return err;
}

/* ---- the scene ---- */

void rf__gltf_scene_options_init(gltf_scene_options *so)
{
    memset(so, 0, sizeof *so);
    so->mesh = so->anim = so->face = 1;
    so->face_map = "arkit";
}

int rf__gltf_scene(gltf_doc *d, rf_take *take, const rf_write_options *opt,
                   const gltf_scene_options *so, gltf_scene_info *info, const char *where)
{
    rf_solve_options sopt;
    rf_calibration cal;
    rf_export_grid grid;
    rf_export_face face;
    rf_keys_options ko;
    uint64_t ids[GLTF_BODIES];
    int err;
    memset(info, 0, sizeof *info);
    info->first_joint = info->face_node = info->face_mesh = -1;
    memset(&face, 0, sizeof face);
    rf_keys_options_init(&ko);
    if (opt->keys && (err = rf_keys_options_parse(&ko, opt->keys)) < 0)
        return err;
    if ((err = rf_export_solve_options(&sopt, &cal, opt)) < 0)
        return err;
    if ((err = rf_export_grid_make(&grid, take, opt->fps, where)) < 0)
        return err;
    if (so->face && (err = rf_export_face_init(&face, take, opt->face_map, so->face_map)) < 0)
        return err;
    if (face.count == 0 && so->face_names) {
        /* A face of these names, at rest (no samples). */
        face.count = so->face_name_count;
        for (size_t i = 0; i < face.count; i++)
            snprintf(face.names[i], sizeof face.names[i], "%s", so->face_names[i]);
    }
    size_t n = rf_take_body_ids(take, ids, GLTF_BODIES);
    n = n > GLTF_BODIES ? GLTF_BODIES : n;
    size_t from = 0, to = so->single && n > 0 ? 1 : n;
    if (opt->body >= 0) {
        if ((size_t)opt->body >= n) {
            err = rf_error_set(RF_EINVAL, where, 0, 0, "body %d asked, the take has %zu", opt->body,
                               n);
            goto out;
        }
        from = (size_t)opt->body;
        to = from + 1;
    }
    if (n == 0 && !so->no_body_ok && (face.count == 0 || so->single || !so->mesh)) {
        err = rf_error_set(RF_EINVAL, where, 0, 0, "no tracked body%s in the take",
                           so->single || !so->mesh ? "" : " and no face");
        goto out;
    }
    if (so->mesh)
        gltf_materials(d, n > 0, face.count > 0);
    const rf_export_grid *g = opt->fps > 0 ? &grid : NULL;
    const char *rig =
        take->meta.joint_set == RF_JOINTS_KINECT2 ? (opt->rig ? opt->rig : "mecanim") : NULL;
    for (size_t k = from; err == 0 && k < to; k++) {
        rf_export_body eb;
        if ((err = rf_export_solve(&eb, take, ids[k], rig, &sopt, opt, rf_vec3_make(0, 0, 1))) <
            0) {
            char msg[512];
            snprintf(msg, sizeof msg, "%s", rf_error_last()->message);
            err = rf_error_set(err, where, 0, 0, "%s", msg);
            break;
        }
        err = gltf_body(d, &eb, k, k == from ? &face : NULL, g, grid.gap_us, &ko, opt->mirror, so,
                        k == from ? info : NULL, where);
        rf_export_body_dispose(&eb);
        info->bodies++;
    }
    if (err == 0 && n == 0 && face.count > 0 && so->mesh)
        err = gltf_face_only(d, &face, g, &ko, where);
    info->face_count = face.count;
    for (size_t i = 0; i < face.count; i++)
        memcpy(info->face_names[i], face.names[i], sizeof info->face_names[i]);
out:
    rf_export_face_dispose(&face);
    return err;
}

/* ---- the writer ---- */

static int gltf_w_finish(void *impl)
{
    gltf_writer *gw = impl;
    rf_writer *w = gw->w;
    gltf_scene_options so;
    gltf_scene_info *info = malloc(sizeof *info);
    gltf_doc doc;
    int err;
    if (!info)
        return rf_error_set(RF_ENOMEM, w->path, 0, 0, "out of memory");
    rf__gltf_scene_options_init(&so);
    /* --mesh none: the skin stays, so that importers make an armature. */
    so.mesh = !w->opt.no_mesh;
    so.skin = 1;
    if ((err = rf__gltf_doc_init(&doc, "Reflecta")) < 0)
        goto out;
    err = rf__gltf_scene(&doc, &gw->take, &w->opt, &so, info, w->path);
    if (err == 0)
        err = rf__gltf_doc_write(&doc, w->fp, w->format == RF_FMT_GLB, w->path);
    rf__gltf_doc_dispose(&doc);
out:
    free(info);
    return err;
}

static const rf_writer_ops gltf_writer_ops = {rf_take_buffer_write, gltf_w_finish,
                                              rf_take_buffer_free};

int rf_gltf_writer_open(rf_writer *w)
{
    const rf_write_options *opt = &w->opt;
    int err = rf_export_check_options(opt, &w->meta, w->path);
    if (err < 0)
        return err;
    if (opt->keys && (err = rf_keys_options_parse(NULL, opt->keys)) < 0)
        return err;
    if ((err = rf_take_buffer_open(w)) < 0)
        return err;
    w->ops = &gltf_writer_ops;
    return 0;
}
