/*
 * test_gltf.c - the mannequin, the face head and the glTF writer: the
 * document read back (GLB container, JSON, accessors), FK of the written
 * nodes against the solve, several bodies, the face as morph targets, a
 * face-only take, the embedded .gltf buffer, and errors.
 *
 * Also helpers for tests/it_export_*.sh:
 *   test_gltf --face-take IN OUT     IN's body frames with the synthetic
 *                                    face (rf_face_synth_fill) at each
 *                                    frame's time, Kinect 17 units, to OUT
 *   test_gltf --face-synth OUT SECONDS
 *                                    a face-only take (rf_face_synth_take,
 *                                    30 fps) to OUT
 *   test_gltf --convert IN OUT [rig=R] [face=MAP] [fps=N] [body=N]
 *                                    rf_writer with those options
 */
#include "test.h"

#include <cJSON.h>
#include <stdint.h>

#include "reflecta/error.h"
#include "reflecta/export.h"
#include "reflecta/face.h"
#include "reflecta/format.h"
#include "reflecta/mannequin.h"
#include "reflecta/solve.h"

/* ---- helpers ---- */

static int make_face_take(const char *in, const char *out)
{
    rf_take take;
    rf_writer *w = NULL;
    int err = rf_take_read_file(&take, in, RF_FMT_UNKNOWN);
    if (err < 0) {
        fprintf(stderr, "%s\n", rf_error_last()->message);
        return 1;
    }
    rf_take_meta meta = take.meta;
    rf_take_meta_set_face(&meta, RF_FACE_KINECT17);
    if ((err = rf_writer_open(&w, out, RF_FMT_UNKNOWN, &meta, NULL)) == 0) {
        for (size_t f = 0; f < take.count && err == 0; f++) {
            rf_frame *fr = &take.frames[f];
            fr->flags |= RF_FRAME_FACE;
            rf_face_synth_fill(&fr->face, fr->t_us);
            fr->face.t_us = fr->t_us;
            err = rf_writer_write(w, fr);
        }
        err = err < 0 ? (rf_writer_abort(w), err) : rf_writer_close(w);
    }
    rf_take_dispose(&take);
    if (err < 0)
        fprintf(stderr, "%s\n", rf_error_last()->message);
    return err < 0 ? 1 : 0;
}

static int make_face_synth(const char *out, double seconds)
{
    rf_take take;
    rf_writer *w = NULL;
    int err = rf_face_synth_take(&take, (int64_t)(seconds * 1e6), 30);
    if (err < 0) {
        fprintf(stderr, "%s\n", rf_error_last()->message);
        return 1;
    }
    if ((err = rf_writer_open(&w, out, RF_FMT_UNKNOWN, &take.meta, NULL)) == 0) {
        for (size_t f = 0; f < take.count && err == 0; f++)
            err = rf_writer_write(w, &take.frames[f]);
        err = err < 0 ? (rf_writer_abort(w), err) : rf_writer_close(w);
    }
    rf_take_dispose(&take);
    if (err < 0)
        fprintf(stderr, "%s\n", rf_error_last()->message);
    return err < 0 ? 1 : 0;
}

static int convert_with(const char *in, const char *out, rf_write_options *opt)
{
    rf_take take;
    rf_writer *w = NULL;
    int err = rf_take_read_file(&take, in, RF_FMT_UNKNOWN);
    if (err < 0)
        return err;
    if ((err = rf_writer_open(&w, out, RF_FMT_UNKNOWN, &take.meta, opt)) == 0) {
        for (size_t f = 0; f < take.count && err == 0; f++)
            err = rf_writer_write(w, &take.frames[f]);
        err = err < 0 ? (rf_writer_abort(w), err) : rf_writer_close(w);
    }
    rf_take_dispose(&take);
    return err;
}

static int convert_cli(int argc, char **argv)
{
    rf_write_options opt;
    rf_write_options_init(&opt);
    opt.keys = "all"; /* these check one key a sample */
    for (int i = 4; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "rig=", 4) == 0)
            opt.rig = a + 4;
        else if (strncmp(a, "face=", 5) == 0)
            opt.face_map = a + 5;
        else if (strncmp(a, "fps=", 4) == 0)
            opt.fps = (float)atof(a + 4);
        else if (strncmp(a, "body=", 5) == 0)
            opt.body = atoi(a + 5);
        else {
            fprintf(stderr, "unknown option %s\n", a);
            return 2;
        }
    }
    if (convert_with(argv[2], argv[3], &opt) < 0) {
        fprintf(stderr, "%s\n", rf_error_last()->message);
        return 1;
    }
    return 0;
}

/* ---- reading a written file back ---- */

typedef struct {
    cJSON *json;
    uint8_t *bin;
    size_t bin_len;
    uint8_t *file;
} doc;

static uint32_t rd_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static int b64_value(int c)
{
    const char *tab = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char *p = c ? strchr(tab, c) : NULL;
    return p ? (int)(p - tab) : -1;
}

/* Reads a .glb or a .gltf with an embedded buffer; 0 on success. */
static int doc_read(doc *d, const char *path)
{
    size_t len;
    memset(d, 0, sizeof *d);
    d->file = (uint8_t *)test_slurp(path, &len);
    if (!d->file)
        return -1;
    if (len >= 20 && rd_u32(d->file) == 0x46546C67u) {
        if (rd_u32(d->file + 4) != 2 || rd_u32(d->file + 8) != len)
            return -1;
        uint32_t jl = rd_u32(d->file + 12);
        if (rd_u32(d->file + 16) != 0x4E4F534Au || jl % 4 || 20 + (size_t)jl + 8 > len)
            return -1;
        d->json = cJSON_ParseWithLength((const char *)d->file + 20, jl);
        const uint8_t *bc = d->file + 20 + jl;
        if (rd_u32(bc + 4) != 0x004E4942u || 28 + (size_t)jl + rd_u32(bc) != len)
            return -1;
        d->bin = malloc(rd_u32(bc) + 1);
        if (!d->bin)
            return -1;
        memcpy(d->bin, bc + 8, rd_u32(bc));
        d->bin_len = rd_u32(bc);
    } else {
        d->json = cJSON_Parse((const char *)d->file);
        cJSON *buf = cJSON_GetArrayItem(cJSON_GetObjectItem(d->json, "buffers"), 0);
        const char *uri = cJSON_GetStringValue(cJSON_GetObjectItem(buf, "uri"));
        const char *pre = "data:application/octet-stream;base64,";
        if (!uri || strncmp(uri, pre, strlen(pre)) != 0)
            return -1;
        uri += strlen(pre);
        size_t n = strlen(uri);
        d->bin = malloc(n / 4 * 3 + 3);
        if (!d->bin)
            return -1;
        for (size_t i = 0; i + 3 < n; i += 4) {
            int v[4];
            for (int k = 0; k < 4; k++)
                v[k] = uri[i + k] == '=' ? 0 : b64_value(uri[i + k]);
            if (v[0] < 0 || v[1] < 0 || v[2] < 0 || v[3] < 0)
                return -1;
            uint32_t x = (uint32_t)(v[0] << 18 | v[1] << 12 | v[2] << 6 | v[3]);
            d->bin[d->bin_len++] = (uint8_t)(x >> 16);
            if (uri[i + 2] != '=')
                d->bin[d->bin_len++] = (uint8_t)(x >> 8);
            if (uri[i + 3] != '=')
                d->bin[d->bin_len++] = (uint8_t)x;
        }
    }
    if (!d->json)
        return -1;
    cJSON *buf = cJSON_GetArrayItem(cJSON_GetObjectItem(d->json, "buffers"), 0);
    return (size_t)cJSON_GetNumberValue(cJSON_GetObjectItem(buf, "byteLength")) == d->bin_len ? 0
                                                                                              : -1;
}

static void doc_free(doc *d)
{
    cJSON_Delete(d->json);
    free(d->bin);
    free(d->file);
    memset(d, 0, sizeof *d);
}

static cJSON *get(const cJSON *o, const char *key)
{
    return cJSON_GetObjectItemCaseSensitive(o, key);
}

static int num(const cJSON *o, const char *key)
{
    cJSON *v = get(o, key);
    return cJSON_IsNumber(v) ? (int)v->valuedouble : -1;
}

static cJSON *item(const doc *d, const char *array, int index)
{
    return cJSON_GetArrayItem(get(d->json, array), index);
}

/* Float data of accessor a (count elements of comps); NULL when it is not
 * float data within the buffer. */
static const uint8_t *acc_data(const doc *d, int a, size_t *count, int *comps)
{
    cJSON *acc = item(d, "accessors", a);
    cJSON *view = item(d, "bufferViews", num(acc, "bufferView"));
    const char *type = cJSON_GetStringValue(get(acc, "type"));
    if (!acc || !view || !type)
        return NULL;
    *comps = strcmp(type, "SCALAR") == 0 ? 1
             : strcmp(type, "VEC3") == 0 ? 3
             : strcmp(type, "VEC4") == 0 ? 4
             : strcmp(type, "MAT4") == 0 ? 16
                                         : 0;
    *count = (size_t)num(acc, "count");
    size_t off = (size_t)num(view, "byteOffset"), len = (size_t)num(view, "byteLength");
    int ao = num(acc, "byteOffset"); /* accessors share views */
    size_t aoff = ao > 0 ? (size_t)ao : 0;
    size_t size = num(acc, "componentType") == 5126 ? 4 : 2;
    if (*comps == 0 || off + len > d->bin_len || aoff > len ||
        *count * (size_t)*comps * size > len - aoff)
        return NULL;
    return d->bin + off + aoff;
}

static float acc_f(const uint8_t *p, size_t i)
{
    uint32_t u = rd_u32(p + 4 * i);
    float f;
    memcpy(&f, &u, 4);
    return f;
}

/* The channel of node with path, its sampler's input/output accessors. */
static int find_channel(const doc *d, int node, const char *path, int *input, int *output)
{
    cJSON *anim = item(d, "animations", 0);
    cJSON *ch;
    cJSON_ArrayForEach(ch, get(anim, "channels"))
    {
        cJSON *t = get(ch, "target");
        if (num(t, "node") == node && strcmp(cJSON_GetStringValue(get(t, "path")), path) == 0) {
            cJSON *s = cJSON_GetArrayItem(get(anim, "samplers"), num(ch, "sampler"));
            *input = num(s, "input");
            *output = num(s, "output");
            return 1;
        }
    }
    return 0;
}

static int find_node(const doc *d, const char *name)
{
    int i = 0;
    cJSON *n;
    cJSON_ArrayForEach(n, get(d->json, "nodes"))
    {
        const char *s = cJSON_GetStringValue(get(n, "name"));
        if (s && strcmp(s, name) == 0)
            return i;
        i++;
    }
    return -1;
}

static const char *tmp_file(char *buf, size_t size, const char *name)
{
    return test_tmp_path(buf, size, name);
}

/* ---- the mannequin ---- */

static void test_mannequin(void)
{
    static const char *const rigs[3] = {"kinect", "mecanim", "mixamo"};
    for (int r = 0; r < 3; r++) {
        rf_rig rig;
        rf_mannequin m;
        rf_mannequin_options opt;
        REQUIRE(rf_rig_init(&rig, rigs[r]) == 0);
        rf_mannequin_options_init(&opt, &rig, NULL);
        CHECK(opt.head_bone >= 0);
        CHECK(opt.head_radius > 0.08f);
        CHECK(opt.head_radius < 0.15f);
        REQUIRE(rf_mannequin_build(&m, &rig, &opt) == 0);
        CHECK(m.vertex_count > 24 * 20);
        CHECK(m.index_count % 3 == 0);
        size_t bad_bone = 0, bad_normal = 0, bad_index = 0, degenerate = 0, inward = 0;
        for (size_t i = 0; i < m.vertex_count; i++) {
            bad_bone += m.bones[i] >= rig.count || rig.bones[m.bones[i]].end_site;
            bad_normal += fabsf(rf_vec3_length(m.normals[i]) - 1.0f) > 1e-4f;
        }
        for (size_t t = 0; t + 2 < m.index_count; t += 3) {
            uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
            if (a >= m.vertex_count || b >= m.vertex_count || c >= m.vertex_count) {
                bad_index++;
                continue;
            }
            rf_vec3 n = rf_vec3_cross(rf_vec3_sub(m.positions[b], m.positions[a]),
                                      rf_vec3_sub(m.positions[c], m.positions[a]));
            if (rf_vec3_length(n) < 1e-9f)
                degenerate++;
            /* Counter-clockwise from outside: the face normal agrees with
             * the vertex normals. */
            rf_vec3 vn = rf_vec3_add(rf_vec3_add(m.normals[a], m.normals[b]), m.normals[c]);
            inward += rf_vec3_dot(n, vn) <= 0.0f;
            CHECK(m.bones[a] == m.bones[b]);
            CHECK(m.bones[b] == m.bones[c]);
        }
        CHECK(bad_bone == 0);
        CHECK(bad_normal == 0);
        CHECK(bad_index == 0);
        CHECK(degenerate == 0);
        CHECK(inward == 0);
        /* A standing figure about the default performer's size. */
        CHECK(m.max.y - m.min.y > 1.5f);
        CHECK(m.max.y - m.min.y < 2.0f);
        CHECK(m.max.x - m.min.x > 1.4f); /* arms out: the T-pose */
        /* The head is there, and gone with no_head. */
        size_t head = 0, total = m.vertex_count;
        for (size_t i = 0; i < m.vertex_count; i++)
            head += m.bones[i] == opt.head_bone;
        CHECK(head > 100);
        rf_mannequin_dispose(&m);
        opt.no_head = 1;
        REQUIRE(rf_mannequin_build(&m, &rig, &opt) == 0);
        CHECK(m.vertex_count < total);
        rf_mannequin_dispose(&m);
    }
    rf_rig rig;
    rf_mannequin m;
    memset(&rig, 0, sizeof rig);
    CHECK(rf_mannequin_build(&m, &rig, NULL) == RF_EINVAL);
}

static void test_face_targets(void)
{
    const rf_face_map *arkit = rf_face_map_find("arkit");
    const rf_face_map *mixamo = rf_face_map_find("mixamo");
    REQUIRE(arkit);
    REQUIRE(mixamo);
    const rf_face_map *maps[2] = {arkit, mixamo};
    for (int k = 0; k < 2; k++) {
        rf_mannequin_face f;
        rf_vec3 c = rf_vec3_make(0, 1.6f, 0);
        REQUIRE(rf_mannequin_face_build(&f, c, 0.11f, 4, maps[k]->targets, maps[k]->target_count) ==
                0);
        CHECK(f.target_count == maps[k]->target_count);
        size_t nv = f.mesh.vertex_count, moving = 0;
        for (size_t t = 0; t < f.target_count; t++) {
            float most = 0;
            for (size_t v = 0; v < nv; v++) {
                rf_vec3 d = f.targets[t * nv + v];
                most = fmaxf(most, rf_vec3_length(d));
                CHECK(d.x >= f.target_min[t].x && d.x <= f.target_max[t].x);
            }
            moving += most > 0.005f && most < 0.11f;
        }
        CHECK(moving == f.target_count);
        for (size_t v = 0; v < nv; v++)
            CHECK(f.mesh.bones[v] == 4);
        /* The jaw opens downwards, a left blink closes the left (+X) eye. */
        int jaw = -1, blink = -1;
        for (size_t t = 0; t < f.target_count; t++) {
            if (strcmp(maps[k]->targets[t], k == 0 ? "jawOpen" : "Jaw_Down") == 0)
                jaw = (int)t;
            if (strcmp(maps[k]->targets[t], k == 0 ? "eyeBlinkLeft" : "Blink_Left") == 0)
                blink = (int)t;
        }
        REQUIRE(jaw >= 0);
        REQUIRE(blink >= 0);
        float down = 0, left = 0, right = 0;
        for (size_t v = 0; v < nv; v++) {
            down = fminf(down, f.targets[(size_t)jaw * nv + v].y);
            rf_vec3 d = f.targets[(size_t)blink * nv + v];
            if (f.mesh.positions[v].x > 0.02f)
                left += rf_vec3_length(d);
            else if (f.mesh.positions[v].x < -0.02f)
                right += rf_vec3_length(d);
        }
        CHECK(down < -0.02f);
        CHECK(left > 0);
        CHECK(right < 1e-6f);
        rf_mannequin_face_dispose(&f);
    }
}

/* ---- the shared export helpers (export.h) ---- */

static void test_export_helpers(void)
{
    rf_take_meta meta;
    rf_take take;
    rf_frame fr;
    rf_export_grid g;
    rf_take_meta_init_kinect(&meta);
    meta.nominal_fps = 30;
    REQUIRE(rf_take_init(&take, &meta) == 0);
    REQUIRE(rf_frame_init(&fr, meta.joint_count) == 0);
    static const int64_t t[4] = {1000, 34333, 67666, 134333}; /* one frame dropped */
    for (int i = 0; i < 4; i++) {
        rf_frame_clear(&fr);
        fr.t_us = t[i];
        fr.flags = RF_FRAME_BODY;
        rf_frame_add_body(&fr, 7);
        REQUIRE(rf_take_append(&take, &fr) == 0);
    }
    REQUIRE(rf_export_grid_make(&g, &take, 0, "x") == 0);
    CHECK(g.frames == 5);
    CHECK(g.t0 == 1000);
    CHECK(g.t1 == 134333);
    CHECK(g.gap_us == 50000);
    CHECK(rf_export_grid_time(&g, 4) == 134333);
    REQUIRE(rf_export_grid_make(&g, &take, 10, "x") == 0);
    CHECK(g.frames == 2);
    CHECK(g.fps == 10);
    CHECK(rf_export_grid_make(&g, &take, 20000, "x") == RF_ERANGE);
    /* No face: nothing to sample. */
    rf_export_face ef;
    float w[RF_MAX_FACE_CHANNELS];
    REQUIRE(rf_export_face_init(&ef, &take, NULL, "arkit") == 0);
    CHECK(ef.count == 0);
    CHECK(rf_export_face_sample(&ef, 0, w) == 0);
    rf_export_face_dispose(&ef);
    rf_take_dispose(&take);
    rf_frame_dispose(&fr);

    /* Kinect units to ARKit, 0..1; an ARKit take passes as it is. */
    const rf_face_map *arkit = rf_face_map_find("arkit");
    REQUIRE(rf_face_synth_take(&take, 3000000, 30) == 0);
    REQUIRE(rf_export_grid_make(&g, &take, 0, "x") == 0); /* face frames only */
    CHECK(g.frames == take.count);
    REQUIRE(rf_export_face_init(&ef, &take, NULL, "arkit") == 0);
    CHECK(ef.count == arkit->target_count);
    CHECK(ef.map == arkit);
    CHECK(strcmp(ef.names[0], arkit->targets[0]) == 0);
    CHECK(take.meta.face_set == RF_FACE_ARKIT52);
    float hi = 0;
    for (int64_t us = 0; us <= 3000000; us += 50000) {
        REQUIRE(rf_export_face_sample(&ef, us, w) == 1);
        for (size_t i = 0; i < ef.count; i++) {
            CHECK(w[i] >= 0.0f && w[i] <= 1.0f);
            hi = fmaxf(hi, w[i]);
        }
    }
    CHECK(hi > 0.5f);
    rf_export_face_dispose(&ef);
    /* Now an ARKit take: without a map named it stays ARKit (not the
     * default mixamo), and mixamo named maps it by name. */
    REQUIRE(rf_export_face_init(&ef, &take, NULL, "mixamo") == 0);
    CHECK(ef.map == arkit);
    CHECK(ef.count == arkit->target_count);
    rf_export_face_dispose(&ef);
    REQUIRE(rf_export_face_init(&ef, &take, "mixamo", "arkit") == 0);
    CHECK(ef.map == rf_face_map_find("mixamo"));
    CHECK(ef.count == 50);
    rf_export_face_dispose(&ef);
    CHECK(rf_export_face_init(&ef, &take, "kinect", "arkit") == RF_EUNSUP);
    CHECK(rf_export_face_init(&ef, &take, "klingon", "arkit") == RF_ENOTFOUND);
    rf_take_dispose(&take);
}

/* ---- the writer ---- */

/* World positions of the joints of skin s at sample k of their channels,
 * from the file itself (TRS of every node, parents first). */
static int doc_fk(const doc *d, int skin, size_t k, rf_vec3 *out, size_t max)
{
    cJSON *joints = get(item(d, "skins", skin), "joints");
    int nj = cJSON_GetArraySize(joints);
    int first = (int)cJSON_GetNumberValue(cJSON_GetArrayItem(joints, 0));
    rf_quat wr[RF_MAX_JOINTS];
    if (nj <= 0 || (size_t)nj > max)
        return -1;
    for (int j = 0; j < nj; j++) {
        int node = first + j;
        cJSON *n = item(d, "nodes", node);
        cJSON *tr = get(n, "translation");
        rf_vec3 t = rf_vec3_make((float)cJSON_GetArrayItem(tr, 0)->valuedouble,
                                 (float)cJSON_GetArrayItem(tr, 1)->valuedouble,
                                 (float)cJSON_GetArrayItem(tr, 2)->valuedouble);
        rf_quat q = rf_quat_identity();
        int in, o, comps;
        size_t count;
        if (find_channel(d, node, "translation", &in, &o)) {
            const uint8_t *p = acc_data(d, o, &count, &comps);
            if (!p || k >= count)
                return -1;
            t = rf_vec3_make(acc_f(p, 3 * k), acc_f(p, 3 * k + 1), acc_f(p, 3 * k + 2));
        }
        if (find_channel(d, node, "rotation", &in, &o)) {
            const uint8_t *p = acc_data(d, o, &count, &comps);
            if (!p || k >= count)
                return -1;
            q = rf_quat_make(acc_f(p, 4 * k), acc_f(p, 4 * k + 1), acc_f(p, 4 * k + 2),
                             acc_f(p, 4 * k + 3));
        }
        /* The parent: the joint whose children list this node. */
        int parent = -1;
        for (int p = 0; p < j && parent < 0; p++) {
            cJSON *c;
            cJSON_ArrayForEach(c, get(item(d, "nodes", first + p), "children"))
            {
                if ((int)c->valuedouble == node)
                    parent = p;
            }
        }
        if (parent < 0) {
            out[j] = t;
            wr[j] = q;
        } else {
            out[j] = rf_vec3_add(out[parent], rf_quat_rotate(wr[parent], t));
            wr[j] = rf_quat_mul(wr[parent], q);
        }
    }
    return nj;
}

static void test_write_body(void)
{
    char in[512], out[512];
    doc d;
    rf_take take;
    rf_export_body eb;
    rf_write_options wo;
    rf_solve_options so;
    test_data_path(in, sizeof in, "Ges01_wavehand.csv");
    tmp_file(out, sizeof out, "test_gltf_body.glb");
    rf_write_options all;
    rf_write_options_init(&all);
    all.keys = "all"; /* one key a sample, checked below */
    REQUIRE(convert_with(in, out, &all) == 0);
    REQUIRE(doc_read(&d, out) == 0);
    CHECK(strcmp(cJSON_GetStringValue(get(get(d.json, "asset"), "version")), "2.0") == 0);
    CHECK(cJSON_GetArraySize(get(d.json, "skins")) == 1);
    CHECK(get(d.json, "materials") && cJSON_GetArraySize(get(d.json, "materials")) == 1);
    /* Skinned mesh nodes sit at the scene root. */
    int mesh_node = find_node(&d, "Body1_Mannequin");
    REQUIRE(mesh_node >= 0);
    cJSON *roots = get(item(&d, "scenes", 0), "nodes");
    int at_root = 0;
    cJSON *r;
    cJSON_ArrayForEach(r, roots) at_root += (int)r->valuedouble == mesh_node;
    CHECK(at_root == 1);
    CHECK(num(item(&d, "nodes", mesh_node), "skin") == 0);

    /* The solve of the same take, to compare with. */
    REQUIRE(rf_take_read_file(&take, in, RF_FMT_UNKNOWN) == 0);
    uint64_t id;
    REQUIRE(rf_take_body_ids(&take, &id, 1) == 1);
    /* What the writer does: the solve, grounded (standard space, feet). */
    rf_write_options_init(&wo);
    rf_solve_options_init(&so);
    REQUIRE(rf_export_solve(&eb, &take, id, "mecanim", &so, &wo, rf_vec3_make(0, 0, 1)) == 0);
    const rf_motion m = eb.motion;
    int hips = find_node(&d, "Hips");
    REQUIRE(hips >= 0);
    int in_acc, out_acc, comps;
    size_t count;
    REQUIRE(find_channel(&d, hips, "rotation", &in_acc, &out_acc));
    const uint8_t *times = acc_data(&d, in_acc, &count, &comps);
    REQUIRE(times);
    REQUIRE(comps == 1);
    CHECK(count == m.count); /* real timestamps: one key a sample */
    cJSON *acc = item(&d, "accessors", in_acc);
    CHECK(get(acc, "min") && get(acc, "max"));
    size_t increasing = 1;
    for (size_t k = 1; k < count; k++)
        increasing &= acc_f(times, k) > acc_f(times, k - 1);
    CHECK(increasing);
    CHECK_NEAR(acc_f(times, 0), (double)m.t_us[0] * 1e-6, 1e-6);
    CHECK_NEAR(acc_f(times, count - 1), (double)m.t_us[m.count - 1] * 1e-6, 1e-5);
    /* Every rotation unit and sign-continuous. */
    size_t bad = 0;
    cJSON *ch;
    cJSON_ArrayForEach(ch, get(item(&d, "animations", 0), "channels"))
    {
        if (strcmp(cJSON_GetStringValue(get(get(ch, "target"), "path")), "rotation") != 0)
            continue;
        int o =
            num(cJSON_GetArrayItem(get(item(&d, "animations", 0), "samplers"), num(ch, "sampler")),
                "output");
        const uint8_t *p = acc_data(&d, o, &count, &comps);
        REQUIRE(p);
        REQUIRE(comps == 4);
        for (size_t k = 0; k < count; k++) {
            rf_quat q = rf_quat_make(acc_f(p, 4 * k), acc_f(p, 4 * k + 1), acc_f(p, 4 * k + 2),
                                     acc_f(p, 4 * k + 3));
            bad += fabsf(rf_quat_length(q) - 1.0f) > 1e-5f;
            if (k > 0) {
                rf_quat o2 = rf_quat_make(acc_f(p, 4 * k - 4), acc_f(p, 4 * k - 3),
                                          acc_f(p, 4 * k - 2), acc_f(p, 4 * k - 1));
                bad += rf_quat_dot(q, o2) < 0;
            }
        }
    }
    CHECK(bad == 0);
    /* FK of the file equals FK of the solve at every sample. */
    rf_vec3 ours[RF_MAX_JOINTS], file[RF_MAX_JOINTS];
    double worst = 0;
    for (size_t k = 0; k < m.count; k++) {
        rf_pose pose;
        rf_motion_pose(&m, k, &pose);
        rf_rig_fk(&m.rig, &pose, ours, NULL);
        REQUIRE(doc_fk(&d, 0, k, file, RF_MAX_JOINTS) == (int)m.rig.count);
        for (size_t b = 0; b < m.rig.count; b++)
            worst = fmax(worst, rf_vec3_distance(ours[b], file[b]));
    }
    CHECK(worst < 1e-5);
    rf_export_body_dispose(&eb);
    rf_take_dispose(&take);
    doc_free(&d);
}

static void test_write_grid_and_gltf(void)
{
    char in[512], out[512];
    doc d;
    rf_write_options opt;
    test_data_path(in, sizeof in, "Ges01_wavehand.csv");
    tmp_file(out, sizeof out, "test_gltf_grid.gltf");
    rf_write_options_init(&opt);
    opt.keys = "all"; /* these check one key a sample */
    opt.fps = 10;
    opt.rig = "mixamo";
    REQUIRE(convert_with(in, out, &opt) == 0);
    REQUIRE(doc_read(&d, out) == 0); /* the embedded buffer decodes to byteLength */
    int hips = find_node(&d, "mixamorig:Hips");
    REQUIRE(hips >= 0);
    int in_acc, out_acc, comps;
    size_t count;
    REQUIRE(find_channel(&d, hips, "translation", &in_acc, &out_acc));
    const uint8_t *t = acc_data(&d, in_acc, &count, &comps);
    REQUIRE(t);
    /* Ges01 lasts about 5.5 s: about 56 grid points at 10 fps, 0.1 s apart. */
    CHECK(count > 40);
    CHECK(count < 70);
    CHECK_NEAR(acc_f(t, 1) - acc_f(t, 0), 0.1, 1e-5);
    doc_free(&d);
}

static void test_two_bodies(void)
{
    char in[512], out[512];
    doc d;
    test_data_path(in, sizeof in, "two_bodies.skeleton");
    tmp_file(out, sizeof out, "test_gltf_two.glb");
    REQUIRE(convert_with(in, out, NULL) == 0);
    REQUIRE(doc_read(&d, out) == 0);
    CHECK(cJSON_GetArraySize(get(d.json, "skins")) == 2);
    CHECK(find_node(&d, "Body1") >= 0);
    CHECK(find_node(&d, "Body2") >= 0);
    int m1 = find_node(&d, "Body1_Mannequin"), m2 = find_node(&d, "Body2_Mannequin");
    REQUIRE(m1 >= 0);
    REQUIRE(m2 >= 0);
    CHECK(num(item(&d, "nodes", m1), "skin") == 0);
    CHECK(num(item(&d, "nodes", m2), "skin") == 1);
    /* Each skin's joints are its own. */
    cJSON *j1 = get(item(&d, "skins", 0), "joints"), *j2 = get(item(&d, "skins", 1), "joints");
    CHECK(cJSON_GetArrayItem(j1, 0)->valuedouble != cJSON_GetArrayItem(j2, 0)->valuedouble);
    doc_free(&d);
    /* One body asked for. */
    rf_write_options opt;
    rf_write_options_init(&opt);
    opt.keys = "all"; /* these check one key a sample */
    opt.body = 1;
    REQUIRE(convert_with(in, out, &opt) == 0);
    REQUIRE(doc_read(&d, out) == 0);
    CHECK(cJSON_GetArraySize(get(d.json, "skins")) == 1);
    doc_free(&d);
    opt.body = 5;
    CHECK(convert_with(in, out, &opt) == RF_EINVAL);
}

static void test_face(void)
{
    char in[512], take_path[512], out[512];
    doc d;
    test_data_path(in, sizeof in, "Ges01_wavehand.csv");
    tmp_file(take_path, sizeof take_path, "test_gltf_face.mocap");
    REQUIRE(make_face_take(in, take_path) == 0);
    static const char *const maps[2] = {"arkit", "mixamo"};
    for (int k = 0; k < 2; k++) {
        rf_write_options opt;
        rf_write_options_init(&opt);
        opt.keys = "all"; /* these check one key a sample */
        opt.face_map = k == 0 ? NULL : maps[k];
        tmp_file(out, sizeof out, k == 0 ? "test_gltf_face.glb" : "test_gltf_face_mixamo.glb");
        REQUIRE(convert_with(take_path, out, &opt) == 0);
        REQUIRE(doc_read(&d, out) == 0);
        const rf_face_map *map = rf_face_map_find(maps[k]);
        int face = find_node(&d, "Face");
        REQUIRE(face >= 0);
        cJSON *fnode = item(&d, "nodes", face);
        CHECK(num(fnode, "skin") == 0); /* skinned to the head */
        cJSON *mesh = item(&d, "meshes", num(fnode, "mesh"));
        cJSON *names = get(get(mesh, "extras"), "targetNames");
        REQUIRE(cJSON_GetArraySize(names) == (int)map->target_count);
        for (size_t i = 0; i < map->target_count; i++)
            CHECK(strcmp(cJSON_GetArrayItem(names, (int)i)->valuestring, map->targets[i]) == 0);
        cJSON *prim = cJSON_GetArrayItem(get(mesh, "primitives"), 0);
        CHECK(cJSON_GetArraySize(get(prim, "targets")) == (int)map->target_count);
        CHECK(cJSON_GetArraySize(get(mesh, "weights")) == (int)map->target_count);
        int in_acc, out_acc, comps;
        size_t nt, nw;
        REQUIRE(find_channel(&d, face, "weights", &in_acc, &out_acc));
        REQUIRE(acc_data(&d, in_acc, &nt, &comps));
        const uint8_t *w = acc_data(&d, out_acc, &nw, &comps);
        REQUIRE(w);
        CHECK(nt > 100);
        CHECK(nw == nt * map->target_count);
        float lo = 1, hi = 0;
        for (size_t i = 0; i < nw; i++) {
            lo = fminf(lo, acc_f(w, i));
            hi = fmaxf(hi, acc_f(w, i));
        }
        CHECK(lo >= 0.0f);
        CHECK(hi <= 1.0f + 1e-6f);
        CHECK(hi > 0.5f); /* the synthetic face does move */
        /* The body's own head is left out for the face. */
        CHECK(cJSON_GetArraySize(get(d.json, "materials")) == 2);
        doc_free(&d);
    }
}

static void test_face_only(void)
{
    rf_take take;
    rf_writer *w = NULL;
    char out[512];
    doc d;
    REQUIRE(rf_face_synth_take(&take, 2000000, 30) == 0);
    tmp_file(out, sizeof out, "test_gltf_face_only.glb");
    REQUIRE(rf_writer_open(&w, out, RF_FMT_UNKNOWN, &take.meta, NULL) == 0);
    for (size_t f = 0; f < take.count; f++)
        REQUIRE(rf_writer_write(w, &take.frames[f]) == 0);
    REQUIRE(rf_writer_close(w) == 0);
    rf_take_dispose(&take);
    REQUIRE(doc_read(&d, out) == 0);
    CHECK(get(d.json, "skins") == NULL);
    int face = find_node(&d, "Face");
    REQUIRE(face >= 0);
    int in_acc, out_acc;
    CHECK(find_channel(&d, face, "weights", &in_acc, &out_acc));
    CHECK(find_channel(&d, face, "rotation", &in_acc, &out_acc)); /* the head pose */
    doc_free(&d);
}

static void test_errors(void)
{
    char in[512], out[512];
    rf_write_options opt;
    test_data_path(in, sizeof in, "Ges01_wavehand.csv");
    tmp_file(out, sizeof out, "test_gltf_error.glb");
    remove(out);
    rf_write_options_init(&opt);
    opt.keys = "all"; /* these check one key a sample */
    opt.rig = "robot";
    CHECK(convert_with(in, out, &opt) == RF_EINVAL);
    rf_write_options_init(&opt);
    opt.keys = "all"; /* these check one key a sample */
    opt.face_map = "klingon";
    CHECK(convert_with(in, out, &opt) == RF_ENOTFOUND);
    FILE *fp = fopen(out, "rb");
    CHECK(fp == NULL); /* nothing left behind */
    if (fp)
        fclose(fp);
    /* A BVH take keeps its own hierarchy and refuses a rig. */
    test_data_path(in, sizeof in, "small.bvh");
    rf_write_options_init(&opt);
    opt.keys = "all"; /* these check one key a sample */
    opt.rig = "mecanim";
    CHECK(convert_with(in, out, &opt) == RF_EINVAL);
    doc d;
    CHECK(convert_with(in, out, NULL) == 0);
    if (doc_read(&d, out) == 0)
        CHECK(cJSON_GetArraySize(get(d.json, "skins")) == 1);
    doc_free(&d);
}

int main(int argc, char **argv)
{
    if (argc == 4 && strcmp(argv[1], "--face-take") == 0)
        return make_face_take(argv[2], argv[3]);
    if (argc == 4 && strcmp(argv[1], "--face-synth") == 0)
        return make_face_synth(argv[2], atof(argv[3]));
    if (argc >= 4 && strcmp(argv[1], "--convert") == 0)
        return convert_cli(argc, argv);
    TEST_ARGS(argc, argv);
    RUN(test_mannequin);
    RUN(test_face_targets);
    RUN(test_export_helpers);
    RUN(test_write_body);
    RUN(test_write_grid_and_gltf);
    RUN(test_two_bodies);
    RUN(test_face);
    RUN(test_face_only);
    RUN(test_errors);
    return TEST_EXIT();
}
