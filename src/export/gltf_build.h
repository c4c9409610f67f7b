/*
 * gltf_build.h - internal: a glTF 2.0 document under construction (the
 * JSON as a cJSON tree, one binary buffer) and its output as .glb or as
 * .gltf with the buffer embedded. Used by the glTF writer (gltf.c) only.
 *
 * Every helper records an allocation failure in doc->failed and returns
 * -1 (or NULL); the writer checks once, at the end, with rf__gltf_doc_write.
 */
#ifndef REFLECTA_GLTF_BUILD_H
#define REFLECTA_GLTF_BUILD_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cJSON.h>

#include "reflecta/format.h"
#include "reflecta/skeleton.h"

enum {
    GLTF_ARRAY_BUFFER = 34962,
    GLTF_ELEMENT_ARRAY_BUFFER = 34963,
    GLTF_FLOAT = 5126,
    GLTF_UNSIGNED_BYTE = 5121,
    GLTF_SHORT = 5122,
    GLTF_UNSIGNED_SHORT = 5123,
    GLTF_UNSIGNED_INT = 5125
};

typedef struct {
    cJSON *root;
    cJSON *buffer_views, *accessors, *nodes, *meshes, *skins, *materials, *scene_nodes;
    cJSON *channels, *samplers; /* of the one animation */
    uint8_t *bin;
    size_t len, cap;
    /* Data without a target (animation samplers, inverse bind matrices):
     * one buffer view at the end of bin, identical accessors written once. */
    uint8_t *pack;
    size_t plen, pcap;
    int pack_view; /* its index, -1 until the first */
    struct gltf_packed *packed;
    size_t npacked, packed_cap;
    int failed;
} gltf_doc;

/* An empty document: asset (version 2.0, generator), one scene, the
 * arrays above. 0 or RF_ENOMEM. */
int rf__gltf_doc_init(gltf_doc *d, const char *generator);
void rf__gltf_doc_dispose(gltf_doc *d);

/* Accessors over data copied into the buffer (little-endian, 4-byte
 * aligned); target 0 for none. comps is the number of components of type
 * ("SCALAR" 1, "VEC3" 3, "VEC4" 4, "MAT4" 16); bounds 1 adds min and max.
 * Vertex data (a target) and inverse bind matrices (MAT4) get a buffer
 * view of their own; other data (animation samplers) shares one view, and
 * an accessor identical to one written before there (type, count, bytes,
 * bounds) is that one. Each returns the
 * accessor's index, or -1. */
int rf__gltf_accessor_f32(gltf_doc *d, const float *v, size_t count, const char *type, int comps,
                          int target, int bounds);
int rf__gltf_accessor_u16(gltf_doc *d, const uint16_t *v, size_t count, const char *type, int comps,
                          int target);
int rf__gltf_accessor_u32(gltf_doc *d, const uint32_t *v, size_t count, int target);
/* Values in -1..1 (unit quaternions) as normalized SHORTs, no target. */
int rf__gltf_accessor_snorm16(gltf_doc *d, const float *v, size_t count, const char *type,
                              int comps);
/* Values in 0..1 (morph weights) as normalized UNSIGNED_BYTEs (bytes 1)
 * or UNSIGNED_SHORTs (2), SCALAR, no target. */
int rf__gltf_accessor_unorm(gltf_doc *d, const float *v, size_t count, int bytes);
/* Bytes (JOINTS_0) or, normalized, weights 0..1 as UNSIGNED_BYTEs, VEC4,
 * each vertex's four weights rounded so that they sum to 255. */
int rf__gltf_accessor_u8(gltf_doc *d, const uint8_t *v, size_t count, int target);
int rf__gltf_accessor_unorm8(gltf_doc *d, const float *v, size_t count, int target);

/* A new node named name appended to nodes; its index in *index. */
cJSON *rf__gltf_node(gltf_doc *d, const char *name, int *index);
/* An object appended to array (meshes, skins, ...); its index in *index. */
cJSON *rf__gltf_append(gltf_doc *d, cJSON *array, int *index);
/* The double nearest the shortest decimal that reads back as v (6 to 9
 * digits): what JSON prints short, the same float to a reader. */
double rf__gltf_short(float v);
/* Small setters that record failures (floats printed short). */
void rf__gltf_set_num(gltf_doc *d, cJSON *obj, const char *key, double v);
void rf__gltf_set_str(gltf_doc *d, cJSON *obj, const char *key, const char *s);
void rf__gltf_set_floats(gltf_doc *d, cJSON *obj, const char *key, const float *v, int n);
cJSON *rf__gltf_set_obj(gltf_doc *d, cJSON *obj, const char *key);
cJSON *rf__gltf_set_arr(gltf_doc *d, cJSON *obj, const char *key);
void rf__gltf_push_num(gltf_doc *d, cJSON *arr, double v);
void rf__gltf_push_str(gltf_doc *d, cJSON *arr, const char *s);

/* One sampler (LINEAR, the default, left unsaid) and one channel of the
 * animation: node's path ("rotation", "translation", "weights") from
 * accessors input (times) and output. */
void rf__gltf_channel(gltf_doc *d, int node, const char *path, int input, int output);

/* The times of one animated thing: seconds, strictly increasing. */
typedef struct {
    float *sec;
    int64_t *t_us;
    size_t count;
    int input; /* the accessor, once written (rf__gltf_times_input), else -1 */
} gltf_times;

/* The times t_us[0..n) (microseconds) as seconds, keeping only those
 * strictly increasing as floats (the validator's rule). 0 or RF_ENOMEM
 * (where names the output). Free with rf__gltf_times_free. */
int rf__gltf_times_make(gltf_times *out, const int64_t *t_us, size_t n, const char *where);
void rf__gltf_times_free(gltf_times *t);
/* The input accessor of t, written once. */
int rf__gltf_times_input(gltf_doc *d, gltf_times *t);

/* Writes the document to fp: GLB when binary, else JSON with the buffer
 * as a base64 data URI. 0, RF_ENOMEM (a failure recorded while building)
 * or RF_EIO; where names the output. */
int rf__gltf_doc_write(gltf_doc *d, FILE *fp, int binary, const char *where);

/* Writes root (as it is) and the binary chunk bin[0..len) as a GLB. 0,
 * RF_ENOMEM, RF_ERANGE (over 4 GiB) or RF_EIO. */
int rf__gltf_glb_write(FILE *fp, cJSON *root, const uint8_t *bin, size_t len, const char *where);

/* ---- a take's scene (gltf.c): what the glTF, VRM and VRMA writers share ---- */

typedef struct {
    int mesh;             /* the mannequin (and the face mesh); 0: the joints only */
    int skin;             /* with mesh 0: the skin all the same (an importer's armature) */
    int anim;             /* the motion (and face weights); 0: the rest pose, standing on y = 0 */
    int face;             /* the take's face; 0 leaves it out */
    int single;           /* one body: opt->body, else the first */
    int no_body_ok;       /* a take without a body is not an error (info->bodies 0) */
    const char *face_map; /* the face's map when opt->face_map is NULL ("arkit") */
    const char *const *face_names; /* with mesh, a face of these names when the take has none */
    size_t face_name_count;
} gltf_scene_options;

/* Everything on: the glTF writer's scene. */
void rf__gltf_scene_options_init(gltf_scene_options *so);

typedef struct {
    size_t bodies;     /* bodies written */
    int first_joint;   /* the first body's root joint node (its rig's bone 0), -1 */
    rf_rig rig;        /* the first body's rig: node first_joint + i is bone i */
    rf_vec3 rest_hips; /* the root joint standing on y = 0 (where the take starts, x and z) */
    int face_node;     /* the face mesh's node, -1 */
    int face_mesh;     /* its mesh: morph target i is face_names[i] */
    size_t face_count;
    char face_names[RF_MAX_FACE_CHANNELS][40];
} gltf_scene_info;

/*
 * Builds take's bodies (and face) into d as the glTF writer does: each
 * body solved and grounded (rf_export_solve) under a node "Body<k>", with
 * what so asks for. take is the writer's own copy (its face is mapped in
 * place). 0 or an error naming where.
 */
int rf__gltf_scene(gltf_doc *d, rf_take *take, const rf_write_options *opt,
                   const gltf_scene_options *so, gltf_scene_info *info, const char *where);

#endif
