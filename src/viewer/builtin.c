/*
 * builtin.c - the default avatar: the library's mannequin (mannequin.h),
 * the same figure the glTF exporter writes, as an avatar. Its body follows
 * the rig's bones rigidly; its head is the mannequin's face mesh with one
 * morph target for each of the Mixamo shapes the Kinect face maps to, and
 * their ARKit aliases, so either stream moves the face.
 *
 * The library's mesh has no colours; the viewer tints the performer's left
 * blue and the right orange (a mirror's left is then plain to see) and the
 * head a skin tone.
 */
#include "viewer.h"

#include <string.h>

#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/mannequin.h"
#include "reflecta/sys/error.h"

static const uint8_t builtin_centre[3] = {188, 194, 204}, builtin_left[3] = {160, 190, 226},
                     builtin_right[3] = {228, 184, 150}, builtin_skin[3] = {222, 200, 182};

/* Mixamo shape names the mannequin's face answers to by their ARKit names
 * as well (the ARKit stream passes unmapped). */
static const char *const builtin_aliases[][2] = {{"Jaw_Down", "jawOpen"},
                                                 {"Blink_Left", "eyeBlinkLeft"},
                                                 {"Blink_Right", "eyeBlinkRight"},
                                                 {"Smile_Left", "mouthSmileLeft"},
                                                 {"Smile_Right", "mouthSmileRight"},
                                                 {"Frown_Left", "mouthFrownLeft"},
                                                 {"Frown_Right", "mouthFrownRight"},
                                                 {"BrowsDown_Left", "browDownLeft"},
                                                 {"BrowsDown_Right", "browDownRight"},
                                                 {"BrowsUp_Left", "browOuterUpLeft"},
                                                 {"BrowsUp_Right", "browOuterUpRight"},
                                                 {"CheekPuff_Left", "cheekPuff"},
                                                 {"CheekPuff_Right", "cheekPuff"},
                                                 {"Jaw_Left", "jawLeft"},
                                                 {"Jaw_Right", "jawRight"}};

/* One mannequin mesh as an av_mesh: a palette entry per bone, a colour per
 * vertex from its bone's side (or rgb for all when not NULL). */
static int builtin_mesh(avatar *av, av_mesh *m, const rf_mannequin *src, const rf_rig *rig,
                        const rf_vec3 *rest, const uint8_t *rgb)
{
    int err;
    size_t n = src->vertex_count;
    memset(m, 0, sizeof *m);
    m->vcount = n;
    m->icount = src->index_count;
    m->pos = rf__avatar_calloc(n, 3 * sizeof(float));
    m->nrm = rf__avatar_calloc(n, 3 * sizeof(float));
    m->base_pos = rf__avatar_calloc(n, 3 * sizeof(float));
    m->base_nrm = rf__avatar_calloc(n, 3 * sizeof(float));
    m->color = rf__avatar_calloc(n, 4);
    m->joints = rf__avatar_calloc(n, 4 * sizeof(uint16_t));
    m->weights = rf__avatar_calloc(n, 4 * sizeof(float));
    m->index = rf__avatar_calloc(m->icount, sizeof(uint32_t));
    if (!m->pos || !m->nrm || !m->base_pos || !m->base_nrm || !m->color || !m->joints ||
        !m->weights || !m->index)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    memcpy(m->index, src->indices, m->icount * sizeof(uint32_t));
    for (size_t v = 0; v < n; v++) {
        unsigned b = src->bones[v];
        if (b >= rig->count)
            return rf_error_set(RF_EINVAL, "mannequin", 0, 0, "vertex on bone %u of %zu", b,
                                rig->count);
        rf_mat4 off = rf__avatar_mat4_translate(rf_vec3_scale(rest[b], -1.0f));
        int j = rf__avatar_joint(av, (int)b, &off);
        if ((err = j) < 0)
            return err;
        memcpy(&m->base_pos[3 * v], &src->positions[v], 3 * sizeof(float));
        memcpy(&m->base_nrm[3 * v], &src->normals[v], 3 * sizeof(float));
        int side = rig->bones[b].side;
        const uint8_t *c = rgb                ? rgb
                           : side == RF_LEFT  ? builtin_left
                           : side == RF_RIGHT ? builtin_right
                                              : builtin_centre;
        memcpy(&m->color[4 * v], c, 3);
        m->color[4 * v + 3] = 255;
        m->joints[4 * v] = (uint16_t)j;
        m->weights[4 * v] = 1.0f;
    }
    return 0;
}

/* The face's morph targets (dense displacements) as sparse deltas. */
static int builtin_morphs(av_mesh *m, const rf_mannequin_face *face, const char *const *names)
{
    size_t n = face->mesh.vertex_count;
    m->morphs = rf__avatar_calloc(face->target_count, sizeof *m->morphs);
    m->morph_weight = rf__avatar_calloc(face->target_count, sizeof(float));
    if (!m->morphs || !m->morph_weight)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    for (size_t k = 0; k < face->target_count; k++) {
        av_morph *mo = &m->morphs[k];
        m->morph_count = k + 1;
        rf__avatar_copy_name(mo->name, sizeof mo->name, names[k]);
        mo->deltas = rf__avatar_calloc(n, sizeof *mo->deltas);
        if (!mo->deltas)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        const rf_vec3 *d = &face->targets[k * n];
        for (size_t v = 0; v < n; v++)
            if (rf_vec3_dot(d[v], d[v]) > 1e-14f)
                mo->deltas[mo->count++] =
                    (av_delta){(uint32_t)v, {d[v].x, d[v].y, d[v].z}, {0, 0, 0}};
    }
    return 0;
}

int rf__avatar_mannequin(avatar *out, const rf_rig *rig)
{
    int err;
    avatar av;
    rf_mannequin body;
    rf_mannequin_face face;
    int have_body = 0, have_face = 0;
    memset(&av, 0, sizeof av);
    memset(&face, 0, sizeof face);
    for (size_t i = 0; i < RF_MAX_JOINTS; i++)
        av.bone_node[i] = -1;
    rf__avatar_copy_name(av.name, sizeof av.name, "mannequin");
    rf_vec3 rest[RF_MAX_JOINTS];
    rf_rig_rest_positions(rig, rest);
    rf_mannequin_options mo;
    rf_mannequin_options_init(&mo, rig, NULL);
    mo.no_head = mo.head_bone >= 0; /* the face mesh is the head */
    const rf_face_map *mixamo = rf_face_map_find("mixamo");
    av.nodes = rf__avatar_calloc(rig->count, sizeof *av.nodes);
    av.joints = rf__avatar_calloc(AV_MAX_PALETTE, sizeof *av.joints);
    av.meshes = rf__avatar_calloc(2, sizeof *av.meshes);
    if (!av.nodes || !av.joints || !av.meshes) {
        err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        goto done;
    }
    for (size_t i = 0; i < rig->count; i++) {
        av_node *n = &av.nodes[i];
        rf__avatar_copy_name(n->name, sizeof n->name, rig->bones[i].name);
        n->parent = rig->bones[i].parent;
        n->t = rig->bones[i].offset;
        n->r = rf_quat_identity();
        n->s = rf_vec3_make(1, 1, 1);
        n->rest = rf__avatar_mat4_translate(rest[i]);
        n->rig_bone = -1;
        if (!rig->bones[i].end_site)
            av.bone_node[i] = (int)i;
    }
    av.node_count = rig->count;
    if ((err = rf_mannequin_build(&body, rig, &mo)) < 0)
        goto done;
    have_body = 1;
    av.mesh_count = 1;
    if ((err = builtin_mesh(&av, &av.meshes[0], &body, rig, rest, NULL)) < 0)
        goto done;
    if (mo.head_bone >= 0 && mixamo) {
        if ((err = rf_mannequin_face_build(&face, mo.head_centre, mo.head_radius,
                                           (uint16_t)mo.head_bone, mixamo->targets,
                                           mixamo->target_count)) < 0)
            goto done;
        have_face = 1;
        av.mesh_count = 2;
        if ((err = builtin_mesh(&av, &av.meshes[1], &face.mesh, rig, rest, builtin_skin)) < 0 ||
            (err = builtin_morphs(&av.meshes[1], &face, mixamo->targets)) < 0)
            goto done;
        for (size_t k = 0; k < mixamo->target_count; k++)
            if ((err = rf__avatar_add_rule(&av, mixamo->targets[k], mixamo->targets[k], 1.0f)) < 0)
                goto done;
        for (size_t i = 0; i < sizeof builtin_aliases / sizeof builtin_aliases[0]; i++)
            if ((err = rf__avatar_add_rule(&av, builtin_aliases[i][0], builtin_aliases[i][1],
                                           1.0f)) < 0)
                goto done;
    }
    for (size_t i = 0; i < av.mesh_count; i++)
        rf__avatar_mesh_morph(&av.meshes[i]);
done:
    if (have_body)
        rf_mannequin_dispose(&body);
    if (have_face)
        rf_mannequin_face_dispose(&face);
    if (err < 0)
        rf__avatar_dispose(&av);
    else
        *out = av;
    return err;
}
