/*
 * mannequin.c - a generated figure for a rig: boxes along the bone links,
 * an ellipsoid head, and a face head with morph targets (mannequin.h).
 */
#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/kinect.h"
#include "reflecta/mannequin.h"
#include "reflecta/sys/error.h"

#define HEAD_RINGS    10
#define HEAD_SEGMENTS 16
#define MIN_LINK      0.005f

/* ---- mesh building ---- */

typedef struct {
    rf_mannequin *m;
    size_t vcap, icap;
} mesh_builder;

static int mesh_reserve(mesh_builder *b, size_t verts, size_t idx)
{
    rf_mannequin *m = b->m;
    if (m->vertex_count + verts > b->vcap) {
        size_t cap = b->vcap ? b->vcap : 256;
        while (cap < m->vertex_count + verts)
            cap *= 2;
        if (cap > (1u << 20))
            return rf_error_set(RF_ERANGE, NULL, 0, 0, "mannequin: too many vertices");
        rf_vec3 *p = realloc(m->positions, cap * sizeof *p);
        if (!p)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        m->positions = p;
        rf_vec3 *n = realloc(m->normals, cap * sizeof *n);
        if (!n)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        m->normals = n;
        uint16_t *bo = realloc(m->bones, cap * sizeof *bo);
        if (!bo)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        m->bones = bo;
        b->vcap = cap;
    }
    if (m->index_count + idx > b->icap) {
        size_t cap = b->icap ? b->icap : 512;
        while (cap < m->index_count + idx)
            cap *= 2;
        uint32_t *ix = realloc(m->indices, cap * sizeof *ix);
        if (!ix)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        m->indices = ix;
        b->icap = cap;
    }
    return 0;
}

static uint32_t mesh_vertex(mesh_builder *b, rf_vec3 p, rf_vec3 n, int bone)
{
    rf_mannequin *m = b->m;
    size_t i = m->vertex_count++;
    m->positions[i] = p;
    m->normals[i] = n;
    m->bones[i] = (uint16_t)bone;
    return (uint32_t)i;
}

static void mesh_triangle(mesh_builder *b, uint32_t a, uint32_t c, uint32_t d)
{
    rf_mannequin *m = b->m;
    m->indices[m->index_count++] = a;
    m->indices[m->index_count++] = c;
    m->indices[m->index_count++] = d;
}

/* One face of a box: centre c, normal n, half axes s and t with s x t
 * along n (so the quad winds counter-clockwise seen from outside). */
static void box_face(mesh_builder *b, rf_vec3 c, rf_vec3 n, rf_vec3 s, rf_vec3 t, int bone)
{
    uint32_t i0 = mesh_vertex(b, rf_vec3_sub(rf_vec3_sub(c, s), t), n, bone);
    uint32_t i1 = mesh_vertex(b, rf_vec3_sub(rf_vec3_add(c, s), t), n, bone);
    uint32_t i2 = mesh_vertex(b, rf_vec3_add(rf_vec3_add(c, s), t), n, bone);
    uint32_t i3 = mesh_vertex(b, rf_vec3_add(rf_vec3_sub(c, s), t), n, bone);
    mesh_triangle(b, i0, i1, i2);
    mesh_triangle(b, i0, i2, i3);
}

/* A box from a to c (its long axis), half widths wu and wv across it; u
 * leans towards +X where the link allows (a torso is wide side to side). */
static int mesh_box(mesh_builder *b, rf_vec3 a, rf_vec3 c, float wu, float wv, int bone)
{
    int err;
    if ((err = mesh_reserve(b, 24, 36)) < 0)
        return err;
    rf_vec3 axis = rf_vec3_sub(c, a);
    float len = rf_vec3_length(axis);
    rf_vec3 d = rf_vec3_scale(axis, 1.0f / len);
    rf_vec3 ref = fabsf(d.x) < 0.9f ? rf_vec3_make(1, 0, 0) : rf_vec3_make(0, 0, 1);
    rf_vec3 u = rf_vec3_normalize(rf_vec3_sub(ref, rf_vec3_scale(d, rf_vec3_dot(d, ref))));
    rf_vec3 v = rf_vec3_cross(d, u);
    rf_vec3 mid = rf_vec3_scale(rf_vec3_add(a, c), 0.5f);
    rf_vec3 hd = rf_vec3_scale(d, len * 0.5f), hu = rf_vec3_scale(u, wu), hv = rf_vec3_scale(v, wv);
    box_face(b, rf_vec3_add(mid, hd), d, hu, hv, bone);
    box_face(b, rf_vec3_sub(mid, hd), rf_vec3_scale(d, -1), hv, hu, bone);
    box_face(b, rf_vec3_add(mid, hu), u, hv, hd, bone);
    box_face(b, rf_vec3_sub(mid, hu), rf_vec3_scale(u, -1), hd, hv, bone);
    box_face(b, rf_vec3_add(mid, hv), v, hd, hu, bone);
    box_face(b, rf_vec3_sub(mid, hv), rf_vec3_scale(v, -1), hu, hd, bone);
    return 0;
}

/* Unit direction of ellipsoid vertex (ring i, segment j): ring 0 at +Y,
 * segment 0 facing +Z, segments turning towards +X. */
static rf_vec3 head_dir(int i, int j)
{
    double th = RF_PI * i / HEAD_RINGS, ph = 2.0 * RF_PI * j / HEAD_SEGMENTS;
    return rf_vec3_make((float)(sin(th) * sin(ph)), (float)cos(th), (float)(sin(th) * cos(ph)));
}

/* The head's half axes for half height r. */
static rf_vec3 head_axes(float r)
{
    return rf_vec3_make(0.78f * r, r, 0.88f * r);
}

/* An ellipsoid of half height r at c; smooth normals. */
static int mesh_head(mesh_builder *b, rf_vec3 c, float r, int bone)
{
    const size_t nv = (HEAD_RINGS + 1) * (HEAD_SEGMENTS + 1);
    const size_t ni = 6u * HEAD_RINGS * HEAD_SEGMENTS;
    rf_vec3 ax = head_axes(r);
    int err;
    if ((err = mesh_reserve(b, nv, ni)) < 0)
        return err;
    uint32_t base = (uint32_t)b->m->vertex_count;
    for (int i = 0; i <= HEAD_RINGS; i++)
        for (int j = 0; j <= HEAD_SEGMENTS; j++) {
            rf_vec3 n = head_dir(i, j);
            rf_vec3 p = rf_vec3_add(c, rf_vec3_make(ax.x * n.x, ax.y * n.y, ax.z * n.z));
            rf_vec3 nn = rf_vec3_normalize(rf_vec3_make(n.x / ax.x, n.y / ax.y, n.z / ax.z));
            mesh_vertex(b, p, nn, bone);
        }
    for (int i = 0; i < HEAD_RINGS; i++)
        for (int j = 0; j < HEAD_SEGMENTS; j++) {
            uint32_t a = base + (uint32_t)(i * (HEAD_SEGMENTS + 1) + j);
            uint32_t lo = a + HEAD_SEGMENTS + 1;
            /* At the poles one triangle of the quad has no area. */
            if (i != HEAD_RINGS - 1)
                mesh_triangle(b, a, lo, lo + 1);
            if (i != 0)
                mesh_triangle(b, a, lo + 1, a + 1);
        }
    return 0;
}

static void mesh_bounds(rf_mannequin *m)
{
    rf_vec3 lo = rf_vec3_make(0, 0, 0), hi = lo;
    for (size_t i = 0; i < m->vertex_count; i++) {
        rf_vec3 p = m->positions[i];
        if (i == 0 || p.x < lo.x)
            lo.x = p.x;
        if (i == 0 || p.y < lo.y)
            lo.y = p.y;
        if (i == 0 || p.z < lo.z)
            lo.z = p.z;
        if (i == 0 || p.x > hi.x)
            hi.x = p.x;
        if (i == 0 || p.y > hi.y)
            hi.y = p.y;
        if (i == 0 || p.z > hi.z)
            hi.z = p.z;
    }
    m->min = lo;
    m->max = hi;
}

/* ---- the body ---- */

void rf_mannequin_options_init(rf_mannequin_options *opt, const rf_rig *rig,
                               const rf_vec3 *kinect_rest)
{
    rf_vec3 tmpl[RF_KJ_COUNT];
    memset(opt, 0, sizeof *opt);
    opt->scale = 1.0f;
    opt->head_bone = -1;
    if (!rig->kinect)
        return;
    int at = -1, to = -1;
    for (size_t i = 0; i < rig->count; i++) {
        const rf_rig_bone *bone = &rig->bones[i];
        if (bone->end_site)
            continue;
        if (bone->joint == RF_KJ_HEAD && at < 0)
            at = (int)i;
        if (bone->tail == RF_KJ_HEAD && to < 0)
            to = (int)i;
    }
    opt->head_bone = at >= 0 ? at : to;
    if (opt->head_bone < 0)
        return;
    if (!kinect_rest) {
        rf_rig_template_joints(tmpl);
        kinect_rest = tmpl;
    }
    opt->head_centre = kinect_rest[RF_KJ_HEAD];
    float neck = rf_vec3_distance(kinect_rest[RF_KJ_HEAD], kinect_rest[RF_KJ_NECK]);
    opt->head_radius = neck > 0.05f && neck < 0.4f ? 0.85f * neck : 0.115f;
    float ref = 0.135f; /* the default performer's neck-to-head distance */
    if (neck > 0.05f && neck < 0.4f)
        opt->scale = neck / ref;
}

/* Half widths of the box on the link from bone a to its child c. */
static void link_widths(const rf_rig *rig, int a, int c, float len, const rf_mannequin_options *opt,
                        float *wu, float *wv)
{
    const rf_rig_bone *pa = &rig->bones[a], *ch = &rig->bones[c];
    float scale = opt->scale > 0 ? opt->scale : 1.0f;
    float r = 0.13f * len;
    r = r < 0.022f * scale ? 0.022f * scale : r > 0.055f * scale ? 0.055f * scale : r;
    if (pa->finger || ch->finger) {
        r = 0.009f * scale;
    } else if (rig->kinect && c == opt->head_bone) {
        r = 0.045f * scale; /* the neck */
    } else if (rig->kinect && pa->side == RF_SIDE_CENTRE && ch->side == RF_SIDE_CENTRE) {
        *wu = 0.12f * scale; /* the torso: wide from side to side */
        *wv = 0.075f * scale;
        return;
    } else if (rig->kinect && pa->side == RF_SIDE_CENTRE) {
        r = 0.05f * scale; /* pelvis and shoulder girdle pieces */
    }
    *wu = r;
    *wv = r;
}

int rf_mannequin_build(rf_mannequin *out, const rf_rig *rig, const rf_mannequin_options *opt)
{
    rf_mannequin m;
    rf_mannequin_options defaults;
    mesh_builder b;
    rf_vec3 rest[RF_MAX_JOINTS];
    int err = 0;
    if (rig->count == 0 || rig->count > RF_MAX_JOINTS)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "mannequin: a rig of %zu bones", rig->count);
    if (!opt) {
        rf_mannequin_options_init(&defaults, rig, NULL);
        opt = &defaults;
    }
    memset(&m, 0, sizeof m);
    memset(&b, 0, sizeof b);
    b.m = &m;
    rf_rig_rest_positions(rig, rest);
    for (size_t c = 0; c < rig->count && err == 0; c++) {
        int a = rig->bones[c].parent;
        if (a < 0)
            continue;
        if (a == opt->head_bone)
            continue; /* the head's own links: the ellipsoid (or a face) instead */
        float len = rf_vec3_distance(rest[a], rest[c]);
        if (len < MIN_LINK)
            continue;
        float wu, wv;
        link_widths(rig, a, (int)c, len, opt, &wu, &wv);
        err = mesh_box(&b, rest[a], rest[c], wu, wv, a);
    }
    if (err == 0 && opt->head_bone >= 0 && !opt->no_head)
        err = mesh_head(&b, opt->head_centre, opt->head_radius, opt->head_bone);
    if (err == 0 && m.vertex_count == 0)
        err = rf_error_set(RF_EINVAL, NULL, 0, 0, "mannequin: the rig has no links to draw");
    if (err < 0) {
        rf_mannequin_dispose(&m);
        return err;
    }
    mesh_bounds(&m);
    *out = m;
    return 0;
}

void rf_mannequin_dispose(rf_mannequin *m)
{
    free(m->positions);
    free(m->normals);
    free(m->bones);
    free(m->indices);
    memset(m, 0, sizeof *m);
}

/* ---- the face ---- */

/* Regions of the face, as directions from the head's centre (front +Z,
 * the performer's left +X); s is the side (+1 left, -1 right). */
static rf_vec3 region(float x, float y, float z)
{
    return rf_vec3_normalize(rf_vec3_make(x, y, z));
}

/* Weight of direction n in the region around c of angular radius width. */
static float region_weight(rf_vec3 n, rf_vec3 c, float width)
{
    float d = rf_vec3_dot(n, c);
    d = d > 1.0f ? 1.0f : d < -1.0f ? -1.0f : d;
    float t = 1.0f - acosf(d) / width;
    return t > 0.0f ? t * t : 0.0f;
}

/* What one name does to the face: up to two regions (for both sides),
 * each with a displacement (in units of the full amount) and an optional
 * push along the surface normal. */
typedef struct {
    int count;
    rf_vec3 centre[2];
    float width;
    rf_vec3 move[2];
    float push; /* along n */
} face_action;

static int has(const char *s, const char *word)
{
    return strstr(s, word) != NULL;
}

/* +1 for a left shape, -1 for a right one, 0 for neither. */
static float name_side(const char *s, size_t len)
{
    if (has(s, "left") || (len > 2 && strcmp(s + len - 2, "_l") == 0))
        return 1.0f;
    if (has(s, "right") || (len > 2 && strcmp(s + len - 2, "_r") == 0))
        return -1.0f;
    return 0.0f;
}

/* Region at (x * side, y, z), for one side or (side 0) both. */
static void act_sided(face_action *a, float side, float x, float y, float z, rf_vec3 move)
{
    if (side != 0.0f) {
        a->count = 1;
        a->centre[0] = region(x * side, y, z);
        a->move[0] = rf_vec3_make(move.x * side, move.y, move.z);
        return;
    }
    a->count = 2;
    a->centre[0] = region(x, y, z);
    a->move[0] = move;
    a->centre[1] = region(-x, y, z);
    a->move[1] = rf_vec3_make(-move.x, move.y, move.z);
}

static void act_one(face_action *a, float x, float y, float z, rf_vec3 move)
{
    a->count = 1;
    a->centre[0] = region(x, y, z);
    a->move[0] = move;
}

static void face_action_for(face_action *a, const char *name)
{
    char s[64];
    size_t len = 0;
    uint32_t hash = 2166136261u;
    for (; name[len] && len + 1 < sizeof s; len++) {
        s[len] = (char)tolower((unsigned char)name[len]);
        hash = (hash ^ (uint8_t)s[len]) * 16777619u;
    }
    s[len] = 0;
    float side = name_side(s, len);
    memset(a, 0, sizeof *a);
    a->width = 0.45f;
    if (has(s, "jaw")) {
        a->width = 0.95f;
        rf_vec3 mv = side != 0.0f                              ? rf_vec3_make(0.5f, 0, 0)
                     : has(s, "forward") || has(s, "foreward") ? rf_vec3_make(0, 0, 0.5f)
                     : has(s, "backward")                      ? rf_vec3_make(0, 0, -0.5f)
                     : has(s, "up")                            ? rf_vec3_make(0, 0.3f, 0)
                                                               : rf_vec3_make(0, -1.0f, 0.2f);
        if (side != 0.0f)
            mv.x *= side;
        act_one(a, 0, -0.7f, 0.7f, mv);
    } else if (has(s, "cheek")) {
        a->width = 0.5f;
        if (has(s, "squint"))
            act_sided(a, side, 0.6f, -0.1f, 0.79f, rf_vec3_make(0, 0.4f, 0));
        else {
            act_sided(a, side, 0.6f, -0.1f, 0.79f, rf_vec3_make(0, 0, 0));
            a->push = 0.6f;
        }
    } else if (has(s, "brow")) {
        a->width = 0.4f;
        float dy = has(s, "down") || has(s, "lower") ? -0.5f : 0.5f;
        act_sided(a, side, 0.33f, 0.45f, 0.83f, rf_vec3_make(0, dy, 0));
    } else if (has(s, "blink") || has(s, "closed") || has(s, "squint")) {
        a->width = 0.35f;
        act_sided(a, side, 0.33f, 0.22f, 0.92f, rf_vec3_make(0, -0.3f, 0));
        a->push = -0.5f;
    } else if (has(s, "wide")) {
        a->width = 0.35f;
        act_sided(a, side, 0.33f, 0.22f, 0.92f, rf_vec3_make(0, 0.2f, 0));
        a->push = 0.4f;
    } else if (has(s, "look")) {
        a->width = 0.3f;
        rf_vec3 mv = has(s, "up")     ? rf_vec3_make(0, 0.45f, 0)
                     : has(s, "down") ? rf_vec3_make(0, -0.45f, 0)
                     : has(s, "out")  ? rf_vec3_make(0.45f, 0, 0)
                                      : rf_vec3_make(-0.45f, 0, 0);
        act_sided(a, side, 0.33f, 0.22f, 0.92f, mv);
    } else if (has(s, "smile") || has(s, "happy") || has(s, "puller")) {
        a->width = 0.35f;
        act_sided(a, side, 0.28f, -0.42f, 0.86f, rf_vec3_make(0.3f, 0.5f, 0));
    } else if (has(s, "frown") || has(s, "sad") || (has(s, "corner") && has(s, "depressor"))) {
        a->width = 0.35f;
        act_sided(a, side, 0.28f, -0.42f, 0.86f, rf_vec3_make(0, -0.5f, 0));
    } else if (has(s, "nose") || has(s, "sneer")) {
        a->width = 0.3f;
        act_sided(a, side, 0.1f, 0.0f, 1.0f, rf_vec3_make(0, 0.3f, 0.1f));
    } else if (has(s, "pucker") || has(s, "funnel") || has(s, "whistle") || has(s, "narrow") ||
               strcmp(s, "ou") == 0 || strcmp(s, "oh") == 0) {
        act_one(a, 0, -0.45f, 0.89f, rf_vec3_make(0, 0, 0.6f));
    } else if (has(s, "stretch") || has(s, "press") || has(s, "dimple")) {
        a->width = 0.35f;
        act_sided(a, side, 0.28f, -0.42f, 0.86f, rf_vec3_make(0.4f, 0, 0));
    } else if (has(s, "mouth") || has(s, "lip") || has(s, "tongue") || strcmp(s, "aa") == 0 ||
               strcmp(s, "ih") == 0 || strcmp(s, "ee") == 0) {
        rf_vec3 mv = side != 0.0f                      ? rf_vec3_make(0.4f * side, 0, 0)
                     : has(s, "upper")                 ? rf_vec3_make(0, 0.45f, 0.25f)
                     : has(s, "close") || has(s, "up") ? rf_vec3_make(0, 0.5f, 0)
                     : has(s, "tongue")                ? rf_vec3_make(0, 0, 0.5f)
                                                       : rf_vec3_make(0, -0.4f, 0.1f);
        act_one(a, 0, -0.45f, 0.89f, mv);
    } else if (has(s, "angry")) {
        a->width = 0.4f;
        act_sided(a, 0, 0.33f, 0.45f, 0.83f, rf_vec3_make(0, -0.5f, 0));
    } else if (has(s, "surprise")) {
        a->width = 0.4f;
        act_sided(a, 0, 0.33f, 0.45f, 0.83f, rf_vec3_make(0, 0.6f, 0));
    } else {
        /* A bump of its own on the front half, placed by the name. */
        float az = (float)((hash & 0xffff) / 65535.0 - 0.5) * 2.4f;
        float el = (float)(((hash >> 16) & 0xffff) / 65535.0 - 0.5) * 1.6f;
        a->width = 0.3f;
        act_one(a, sinf(az) * cosf(el), sinf(el), cosf(az) * cosf(el), rf_vec3_make(0, 0, 0));
        a->push = 0.5f;
    }
}

int rf_mannequin_face_build(rf_mannequin_face *out, rf_vec3 centre, float radius, uint16_t bone,
                            const char *const *names, size_t count)
{
    rf_mannequin_face f;
    mesh_builder b;
    int err;
    if (count > 256 || !(radius > 0) || (count && !names))
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "mannequin face: %zu targets, radius %g", count,
                            (double)radius);
    memset(&f, 0, sizeof f);
    memset(&b, 0, sizeof b);
    b.m = &f.mesh;
    if ((err = mesh_head(&b, centre, radius, bone)) < 0)
        goto fail;
    mesh_bounds(&f.mesh);
    size_t nv = f.mesh.vertex_count;
    f.target_count = count;
    if (count) {
        f.targets = calloc(count * nv, sizeof *f.targets);
        f.target_min = calloc(count, sizeof *f.target_min);
        f.target_max = calloc(count, sizeof *f.target_max);
        if (!f.targets || !f.target_min || !f.target_max) {
            err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
            goto fail;
        }
    }
    const float amount = radius / 3.0f;
    for (size_t t = 0; t < count; t++) {
        face_action a;
        face_action_for(&a, names[t] ? names[t] : "");
        rf_vec3 *d = f.targets + t * nv;
        size_t v = 0;
        for (int i = 0; i <= HEAD_RINGS; i++)
            for (int j = 0; j <= HEAD_SEGMENTS; j++, v++) {
                rf_vec3 n = head_dir(i, j), sum = rf_vec3_make(0, 0, 0);
                for (int k = 0; k < a.count; k++) {
                    float w = region_weight(n, a.centre[k], a.width) * amount;
                    rf_vec3 mv = rf_vec3_add(a.move[k], rf_vec3_scale(n, a.push));
                    sum = rf_vec3_add(sum, rf_vec3_scale(mv, w));
                }
                d[v] = sum;
                rf_vec3 *lo = &f.target_min[t], *hi = &f.target_max[t];
                if (v == 0) {
                    *lo = sum;
                    *hi = sum;
                }
                lo->x = fminf(lo->x, sum.x);
                lo->y = fminf(lo->y, sum.y);
                lo->z = fminf(lo->z, sum.z);
                hi->x = fmaxf(hi->x, sum.x);
                hi->y = fmaxf(hi->y, sum.y);
                hi->z = fmaxf(hi->z, sum.z);
            }
    }
    *out = f;
    return 0;
fail:
    rf_mannequin_face_dispose(&f);
    return err;
}

void rf_mannequin_face_dispose(rf_mannequin_face *face)
{
    rf_mannequin_dispose(&face->mesh);
    free(face->targets);
    free(face->target_min);
    free(face->target_max);
    memset(face, 0, sizeof *face);
}
