/*
 * gltf_build.c - the glTF 2.0 document builder of the glTF writer: the
 * JSON as a cJSON tree, the binary buffer, and the .glb / .gltf output
 * (gltf_build.h).
 */
#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "gltf_build.h"
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

/* ---- the document ---- */

int rf__gltf_doc_init(gltf_doc *d, const char *generator)
{
    memset(d, 0, sizeof *d);
    d->pack_view = -1;
    d->root = cJSON_CreateObject();
    if (!d->root)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    cJSON *asset = rf__gltf_set_obj(d, d->root, "asset");
    rf__gltf_set_str(d, asset, "version", "2.0");
    rf__gltf_set_str(d, asset, "generator", generator);
    rf__gltf_set_num(d, d->root, "scene", 0);
    cJSON *scenes = rf__gltf_set_arr(d, d->root, "scenes");
    cJSON *scene = rf__gltf_append(d, scenes, NULL);
    d->scene_nodes = rf__gltf_set_arr(d, scene, "nodes");
    d->nodes = rf__gltf_set_arr(d, d->root, "nodes");
    d->meshes = rf__gltf_set_arr(d, d->root, "meshes");
    d->skins = rf__gltf_set_arr(d, d->root, "skins");
    d->materials = rf__gltf_set_arr(d, d->root, "materials");
    cJSON *anims = rf__gltf_set_arr(d, d->root, "animations");
    cJSON *anim = rf__gltf_append(d, anims, NULL);
    rf__gltf_set_str(d, anim, "name", "Take");
    d->channels = rf__gltf_set_arr(d, anim, "channels");
    d->samplers = rf__gltf_set_arr(d, anim, "samplers");
    d->accessors = rf__gltf_set_arr(d, d->root, "accessors");
    d->buffer_views = rf__gltf_set_arr(d, d->root, "bufferViews");
    if (d->failed) {
        rf__gltf_doc_dispose(d);
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    }
    return 0;
}

void rf__gltf_doc_dispose(gltf_doc *d)
{
    cJSON_Delete(d->root);
    free(d->bin);
    free(d->pack);
    free(d->packed);
    memset(d, 0, sizeof *d);
}

/* ---- JSON helpers ---- */

static cJSON *gltf_check(gltf_doc *d, cJSON *item)
{
    if (!item)
        d->failed = 1;
    return item;
}

static void gltf_put(gltf_doc *d, cJSON *obj, const char *key, cJSON *item)
{
    if (!item || !obj || !cJSON_AddItemToObject(obj, key, item)) {
        cJSON_Delete(item);
        d->failed = 1;
    }
}

static void gltf_add(gltf_doc *d, cJSON *arr, cJSON *item)
{
    if (!item || !arr || !cJSON_AddItemToArray(arr, item)) {
        cJSON_Delete(item);
        d->failed = 1;
    }
}

void rf__gltf_set_num(gltf_doc *d, cJSON *obj, const char *key, double v)
{
    gltf_put(d, obj, key, cJSON_CreateNumber(v));
}

void rf__gltf_set_str(gltf_doc *d, cJSON *obj, const char *key, const char *s)
{
    gltf_put(d, obj, key, cJSON_CreateString(s));
}

double rf__gltf_short(float v)
{
    char buf[32];
    if (!isfinite(v))
        return (double)v;
    for (int p = 6; p < 9; p++) {
        snprintf(buf, sizeof buf, "%.*g", p, (double)v);
        if (strtof(buf, NULL) == v)
            return strtod(buf, NULL);
    }
    return (double)v;
}

void rf__gltf_set_floats(gltf_doc *d, cJSON *obj, const char *key, const float *v, int n)
{
    cJSON *arr = gltf_check(d, cJSON_CreateArray());
    for (int i = 0; arr && i < n; i++)
        gltf_add(d, arr, cJSON_CreateNumber(rf__gltf_short(v[i])));
    gltf_put(d, obj, key, arr);
}

cJSON *rf__gltf_set_obj(gltf_doc *d, cJSON *obj, const char *key)
{
    cJSON *o = cJSON_CreateObject();
    gltf_put(d, obj, key, o);
    return d->failed ? NULL : o;
}

cJSON *rf__gltf_set_arr(gltf_doc *d, cJSON *obj, const char *key)
{
    cJSON *a = cJSON_CreateArray();
    gltf_put(d, obj, key, a);
    return d->failed ? NULL : a;
}

void rf__gltf_push_num(gltf_doc *d, cJSON *arr, double v)
{
    gltf_add(d, arr, cJSON_CreateNumber(v));
}

void rf__gltf_push_str(gltf_doc *d, cJSON *arr, const char *s)
{
    gltf_add(d, arr, cJSON_CreateString(s));
}

cJSON *rf__gltf_append(gltf_doc *d, cJSON *array, int *index)
{
    cJSON *o = cJSON_CreateObject();
    int n = array ? cJSON_GetArraySize(array) : 0;
    gltf_add(d, array, o);
    if (index)
        *index = d->failed ? -1 : n;
    return d->failed ? NULL : o;
}

cJSON *rf__gltf_node(gltf_doc *d, const char *name, int *index)
{
    cJSON *n = rf__gltf_append(d, d->nodes, index);
    rf__gltf_set_str(d, n, "name", name);
    return n;
}

/* ---- the binary buffer ---- */

/* Room for size more bytes at the end of *buf (*len used of *cap) after
 * aligning the end to 4, zeros between; the offset, or -1 (failed). */
static long gltf_grow(gltf_doc *d, uint8_t **buf, size_t *len, size_t *cap, size_t size)
{
    size_t start = (*len + 3u) & ~(size_t)3u;
    if (size > SIZE_MAX / 2 - start || start + size > 0x7fffffffu) {
        d->failed = 1;
        return -1;
    }
    if (start + size > *cap) {
        size_t c = *cap ? *cap : 65536;
        while (c < start + size)
            c *= 2;
        uint8_t *nb = realloc(*buf, c);
        if (!nb) {
            d->failed = 1;
            return -1;
        }
        *buf = nb;
        *cap = c;
    }
    memset(*buf + *len, 0, start - *len);
    *len = start + size;
    return (long)start;
}

/* Room in the buffer; the offset. */
static long gltf_reserve(gltf_doc *d, size_t size)
{
    return gltf_grow(d, &d->bin, &d->len, &d->cap, size);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

/* A buffer view of size bytes at offset; its index or -1. */
static int gltf_view(gltf_doc *d, long offset, size_t size, int target)
{
    int index;
    cJSON *v = rf__gltf_append(d, d->buffer_views, &index);
    rf__gltf_set_num(d, v, "buffer", 0);
    rf__gltf_set_num(d, v, "byteOffset", (double)offset);
    rf__gltf_set_num(d, v, "byteLength", (double)size);
    if (target)
        rf__gltf_set_num(d, v, "target", target);
    return d->failed ? -1 : index;
}

static int gltf_accessor(gltf_doc *d, int view, int ctype, size_t count, const char *type)
{
    int index;
    cJSON *a = rf__gltf_append(d, d->accessors, &index);
    rf__gltf_set_num(d, a, "bufferView", view);
    rf__gltf_set_num(d, a, "componentType", ctype);
    rf__gltf_set_num(d, a, "count", (double)count);
    rf__gltf_set_str(d, a, "type", type);
    return d->failed ? -1 : index;
}

/* An accessor written before, of data without a target. */
struct gltf_packed {
    size_t off, size, count;
    const char *type;
    int ctype, normalized, bounds, acc;
};

/* Room at the end of the packed data; the offset in it. */
static long gltf_pack_reserve(gltf_doc *d, size_t size)
{
    return gltf_grow(d, &d->pack, &d->plen, &d->pcap, size);
}

/* The accessor of count elements of type over bytes[size] (little-endian
 * already): in a view of its own with a target, else in the shared view,
 * reusing an identical accessor. lo and hi: min and max, or NULL. */
static int gltf_data(gltf_doc *d, const uint8_t *bytes, size_t size, int ctype, size_t count,
                     const char *type, int comps, int target, int normalized, const float *lo,
                     const float *hi)
{
    int acc, bounds = lo != NULL;
    long off;
    if (d->failed)
        return -1;
    /* Inverse bind matrices keep a view of their own: one use a view. */
    if (target || strcmp(type, "MAT4") == 0) {
        if ((off = gltf_reserve(d, size)) < 0)
            return -1;
        memcpy(d->bin + off, bytes, size);
        int view = gltf_view(d, off, size, target);
        if (view < 0 || (acc = gltf_accessor(d, view, ctype, count, type)) < 0)
            return -1;
    } else {
        for (size_t i = 0; i < d->npacked; i++) {
            const struct gltf_packed *p = &d->packed[i];
            if (p->size == size && p->count == count && p->ctype == ctype &&
                p->normalized == normalized && p->bounds == bounds && strcmp(p->type, type) == 0 &&
                memcmp(d->pack + p->off, bytes, size) == 0)
                return p->acc;
        }
        if (d->npacked == d->packed_cap) {
            size_t cap = d->packed_cap ? d->packed_cap * 2 : 64;
            struct gltf_packed *np = realloc(d->packed, cap * sizeof *np);
            if (!np) {
                d->failed = 1;
                return -1;
            }
            d->packed = np;
            d->packed_cap = cap;
        }
        if ((off = gltf_pack_reserve(d, size)) < 0)
            return -1;
        memcpy(d->pack + off, bytes, size);
        if (d->pack_view < 0 && (d->pack_view = gltf_view(d, 0, 0, 0)) < 0)
            return -1;
        if ((acc = gltf_accessor(d, d->pack_view, ctype, count, type)) < 0)
            return -1;
        if (off > 0)
            rf__gltf_set_num(d, cJSON_GetArrayItem(d->accessors, acc), "byteOffset", (double)off);
        d->packed[d->npacked++] =
            (struct gltf_packed){(size_t)off, size, count, type, ctype, normalized, bounds, acc};
    }
    cJSON *a = cJSON_GetArrayItem(d->accessors, acc);
    if (normalized)
        gltf_put(d, a, "normalized", cJSON_CreateTrue());
    if (bounds) {
        rf__gltf_set_floats(d, a, "min", lo, comps);
        rf__gltf_set_floats(d, a, "max", hi, comps);
    }
    return d->failed ? -1 : acc;
}

/* The buffer with room for n elements of size bytes, or NULL (failed). */
static uint8_t *gltf_scratch(gltf_doc *d, size_t n, size_t size)
{
    uint8_t *b = n && n <= SIZE_MAX / 16 / size ? malloc(n * size) : NULL;
    if (!b)
        d->failed = 1;
    return b;
}

int rf__gltf_accessor_f32(gltf_doc *d, const float *v, size_t count, const char *type, int comps,
                          int target, int bounds)
{
    size_t n = count * (size_t)comps;
    if (count == 0 || n / (size_t)comps != count || n > SIZE_MAX / 8) {
        d->failed = 1;
        return -1;
    }
    uint8_t *b = gltf_scratch(d, n, 4);
    if (!b)
        return -1;
    for (size_t i = 0; i < n; i++) {
        uint32_t u;
        memcpy(&u, &v[i], 4);
        put_u32(b + 4 * i, u);
    }
    float lo[16], hi[16];
    for (int c = 0; bounds && c < comps && c < 16; c++) {
        lo[c] = hi[c] = v[c];
        for (size_t i = 1; i < count; i++) {
            float x = v[i * (size_t)comps + (size_t)c];
            lo[c] = x < lo[c] ? x : lo[c];
            hi[c] = x > hi[c] ? x : hi[c];
        }
    }
    int acc = gltf_data(d, b, n * 4, GLTF_FLOAT, count, type, comps, target, 0, bounds ? lo : NULL,
                        bounds ? hi : NULL);
    free(b);
    return acc;
}

int rf__gltf_accessor_snorm16(gltf_doc *d, const float *v, size_t count, const char *type,
                              int comps)
{
    size_t n = count * (size_t)comps;
    uint8_t *b = count && comps > 0 ? gltf_scratch(d, n, 2) : NULL;
    if (!b) {
        d->failed = 1;
        return -1;
    }
    for (size_t i = 0; i < n; i++) {
        double x = (double)v[i] * 32767.0;
        long q = lround(x < -32767.0 ? -32767.0 : x > 32767.0 ? 32767.0 : x);
        uint16_t u = (uint16_t)(int16_t)q;
        b[2 * i] = (uint8_t)u;
        b[2 * i + 1] = (uint8_t)(u >> 8);
    }
    int acc = gltf_data(d, b, n * 2, GLTF_SHORT, count, type, comps, 0, 1, NULL, NULL);
    free(b);
    return acc;
}

int rf__gltf_accessor_unorm(gltf_doc *d, const float *v, size_t count, int bytes)
{
    uint8_t *b = count && (bytes == 1 || bytes == 2) ? gltf_scratch(d, count, (size_t)bytes) : NULL;
    double top = bytes == 1 ? 255.0 : 65535.0;
    if (!b) {
        d->failed = 1;
        return -1;
    }
    for (size_t i = 0; i < count; i++) {
        double x = (double)v[i] * top;
        long u = lround(x < 0.0 ? 0.0 : x > top ? top : x);
        if (bytes == 1) {
            b[i] = (uint8_t)u;
        } else {
            b[2 * i] = (uint8_t)u;
            b[2 * i + 1] = (uint8_t)(u >> 8);
        }
    }
    int acc = gltf_data(d, b, count * (size_t)bytes,
                        bytes == 1 ? GLTF_UNSIGNED_BYTE : GLTF_UNSIGNED_SHORT, count, "SCALAR", 1,
                        0, 1, NULL, NULL);
    free(b);
    return acc;
}

int rf__gltf_accessor_u8(gltf_doc *d, const uint8_t *v, size_t count, int target)
{
    if (count == 0 || count > SIZE_MAX / 8) {
        d->failed = 1;
        return -1;
    }
    return gltf_data(d, v, count * 4, GLTF_UNSIGNED_BYTE, count, "VEC4", 4, target, 0, NULL, NULL);
}

int rf__gltf_accessor_unorm8(gltf_doc *d, const float *v, size_t count, int target)
{
    uint8_t *b = count ? gltf_scratch(d, count, 4) : NULL;
    if (!b) {
        d->failed = 1;
        return -1;
    }
    for (size_t i = 0; i < count; i++) {
        /* Rounded, then the largest takes what the sum misses of 255. */
        int sum = 0, big = 0;
        for (int c = 0; c < 4; c++) {
            double x = v[4 * i + (size_t)c];
            int q = (int)lround((x < 0 ? 0 : x > 1 ? 1 : x) * 255.0);
            b[4 * i + (size_t)c] = (uint8_t)q;
            sum += q;
            if (v[4 * i + (size_t)c] > v[4 * i + (size_t)big])
                big = c;
        }
        int fixed = b[4 * i + (size_t)big] + 255 - sum;
        b[4 * i + (size_t)big] = (uint8_t)(fixed < 0 ? 0 : fixed > 255 ? 255 : fixed);
    }
    int acc =
        gltf_data(d, b, count * 4, GLTF_UNSIGNED_BYTE, count, "VEC4", 4, target, 1, NULL, NULL);
    free(b);
    return acc;
}

int rf__gltf_accessor_u16(gltf_doc *d, const uint16_t *v, size_t count, const char *type, int comps,
                          int target)
{
    size_t n = count * (size_t)comps;
    if (count == 0 || n > SIZE_MAX / 4) {
        d->failed = 1;
        return -1;
    }
    uint8_t *b = gltf_scratch(d, n, 2);
    if (!b)
        return -1;
    for (size_t i = 0; i < n; i++) {
        b[2 * i] = (uint8_t)v[i];
        b[2 * i + 1] = (uint8_t)(v[i] >> 8);
    }
    int acc =
        gltf_data(d, b, n * 2, GLTF_UNSIGNED_SHORT, count, type, comps, target, 0, NULL, NULL);
    free(b);
    return acc;
}

int rf__gltf_accessor_u32(gltf_doc *d, const uint32_t *v, size_t count, int target)
{
    if (count == 0 || count > SIZE_MAX / 8) {
        d->failed = 1;
        return -1;
    }
    uint8_t *b = gltf_scratch(d, count, 4);
    if (!b)
        return -1;
    for (size_t i = 0; i < count; i++)
        put_u32(b + 4 * i, v[i]);
    int acc =
        gltf_data(d, b, count * 4, GLTF_UNSIGNED_INT, count, "SCALAR", 1, target, 0, NULL, NULL);
    free(b);
    return acc;
}

void rf__gltf_channel(gltf_doc *d, int node, const char *path, int input, int output)
{
    int index;
    cJSON *s = rf__gltf_append(d, d->samplers, &index);
    rf__gltf_set_num(d, s, "input", input);
    rf__gltf_set_num(d, s, "output", output);
    cJSON *c = rf__gltf_append(d, d->channels, NULL);
    rf__gltf_set_num(d, c, "sampler", index);
    cJSON *t = rf__gltf_set_obj(d, c, "target");
    rf__gltf_set_num(d, t, "node", node);
    rf__gltf_set_str(d, t, "path", path);
}

/* ---- times ---- */

void rf__gltf_times_free(gltf_times *t)
{
    free(t->sec);
    free(t->t_us);
    memset(t, 0, sizeof *t);
}

/* Keeps only times strictly increasing as floats (the validator's rule,
 * after the conversion to seconds). */
int rf__gltf_times_make(gltf_times *out, const int64_t *t_us, size_t n, const char *where)
{
    memset(out, 0, sizeof *out);
    out->input = -1;
    out->sec = malloc((n ? n : 1) * sizeof *out->sec);
    out->t_us = malloc((n ? n : 1) * sizeof *out->t_us);
    if (!out->sec || !out->t_us) {
        rf__gltf_times_free(out);
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    }
    for (size_t i = 0; i < n; i++) {
        float s = (float)((double)(t_us[i] < 0 ? 0 : t_us[i]) * 1e-6);
        if (out->count > 0 && !(s > out->sec[out->count - 1]))
            continue;
        out->sec[out->count] = s;
        out->t_us[out->count++] = t_us[i];
    }
    return 0;
}

int rf__gltf_times_input(gltf_doc *d, gltf_times *t)
{
    if (t->input < 0)
        t->input = rf__gltf_accessor_f32(d, t->sec, t->count, "SCALAR", 1, 0, 1);
    return t->input;
}

/* ---- output ---- */

/* Drops empty top-level arrays (glTF wants arrays with at least one
 * element) and the animation when it has no channels. */
static void gltf_prune(gltf_doc *d)
{
    if (cJSON_GetArraySize(d->channels) == 0)
        cJSON_DeleteItemFromObject(d->root, "animations");
    static const char *const keys[] = {"nodes",     "meshes",      "skins",     "materials",
                                       "accessors", "bufferViews", "animations"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        cJSON *a = cJSON_GetObjectItemCaseSensitive(d->root, keys[i]);
        if (a && cJSON_GetArraySize(a) == 0)
            cJSON_DeleteItemFromObject(d->root, keys[i]);
    }
}

static char *gltf_base64(const uint8_t *p, size_t n)
{
    static const char tab[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t out = 4 * ((n + 2) / 3);
    char *s = malloc(out + 1), *o = s;
    if (!s)
        return NULL;
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)p[i] << 16;
        if (i + 1 < n)
            v |= (uint32_t)p[i + 1] << 8;
        if (i + 2 < n)
            v |= p[i + 2];
        *o++ = tab[(v >> 18) & 63];
        *o++ = tab[(v >> 12) & 63];
        *o++ = i + 1 < n ? tab[(v >> 6) & 63] : '=';
        *o++ = i + 2 < n ? tab[v & 63] : '=';
    }
    *o = 0;
    return s;
}

/* The JSON text, in the C locale. */
static char *gltf_print(gltf_doc *d, int formatted)
{
    locale_t c = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0);
    locale_t old = c ? uselocale(c) : (locale_t)0;
    char *text = formatted ? cJSON_Print(d->root) : cJSON_PrintUnformatted(d->root);
    if (c) {
        uselocale(old);
        freelocale(c);
    }
    return text;
}

/* A GLB: the header, the JSON chunk (padded with spaces) and, when len
 * > 0, the BIN chunk (len a multiple of 4). */
static int glb_write(FILE *fp, const char *json, size_t jlen, const uint8_t *bin, size_t len,
                     const char *where)
{
    size_t jpad = (jlen + 3u) & ~(size_t)3u;
    size_t bpad = (len + 3u) & ~(size_t)3u;
    uint64_t total = 12 + 8 + (uint64_t)jpad + (len ? 8 + (uint64_t)bpad : 0);
    uint8_t head[20];
    if (total > 0xffffffffu)
        return rf_error_set(RF_ERANGE, where, 0, 0, "glb larger than 4 GiB");
    put_u32(head, 0x46546C67u); /* "glTF" */
    put_u32(head + 4, 2);
    put_u32(head + 8, (uint32_t)total);
    put_u32(head + 12, (uint32_t)jpad);
    put_u32(head + 16, 0x4E4F534Au); /* "JSON" */
    fwrite(head, 1, 20, fp);
    fwrite(json, 1, jlen, fp);
    for (size_t i = jlen; i < jpad; i++)
        fputc(' ', fp);
    if (len) {
        put_u32(head, (uint32_t)bpad);
        put_u32(head + 4, 0x004E4942u); /* "BIN\0" */
        fwrite(head, 1, 8, fp);
        fwrite(bin, 1, len, fp);
        for (size_t i = len; i < bpad; i++)
            fputc(0, fp);
    }
    return 0;
}

int rf__gltf_doc_write(gltf_doc *d, FILE *fp, int binary, const char *where)
{
    char *uri = NULL, *json = NULL;
    int err = 0;
    /* The shared view's data after the vertex data. */
    if (d->pack_view >= 0 && !d->failed) {
        long off = gltf_reserve(d, d->plen);
        cJSON *v = cJSON_GetArrayItem(d->buffer_views, d->pack_view);
        if (off < 0 || !v) {
            d->failed = 1;
        } else {
            memcpy(d->bin + off, d->pack, d->plen);
            cJSON_SetNumberHelper(cJSON_GetObjectItemCaseSensitive(v, "byteOffset"), (double)off);
            cJSON_SetNumberHelper(cJSON_GetObjectItemCaseSensitive(v, "byteLength"),
                                  (double)d->plen);
        }
        d->pack_view = -1;
    }
    /* The buffer's length is a multiple of 4 (the GLB chunk's padding). */
    if (gltf_reserve(d, 0) < 0 || d->len == 0)
        d->failed = 1;
    cJSON *buffers = rf__gltf_set_arr(d, d->root, "buffers");
    cJSON *buf = rf__gltf_append(d, buffers, NULL);
    rf__gltf_set_num(d, buf, "byteLength", (double)d->len);
    if (!binary && !d->failed) {
        char *b64 = gltf_base64(d->bin, d->len);
        size_t n = b64 ? strlen(b64) + 64 : 0;
        uri = b64 ? malloc(n) : NULL;
        if (uri)
            snprintf(uri, n, "data:application/octet-stream;base64,%s", b64);
        free(b64);
        if (uri)
            rf__gltf_set_str(d, buf, "uri", uri);
        else
            d->failed = 1;
        free(uri);
    }
    gltf_prune(d);
    if (d->failed || !(json = gltf_print(d, !binary)))
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory building the glTF document");
    size_t jlen = strlen(json);
    if (binary) {
        err = glb_write(fp, json, jlen, d->bin, d->len, where);
    } else {
        fwrite(json, 1, jlen, fp);
        fputc('\n', fp);
    }
    free(json);
    if (err == 0 && ferror(fp))
        err = rf_error_set(RF_EIO, where, 0, 0, "write failed: %s", strerror(errno));
    return err;
}

int rf__gltf_glb_write(FILE *fp, cJSON *root, const uint8_t *bin, size_t len, const char *where)
{
    gltf_doc d;
    memset(&d, 0, sizeof d);
    d.root = root;
    char *json = gltf_print(&d, 0);
    if (!json)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory printing the glTF JSON");
    int err = glb_write(fp, json, strlen(json), bin, len, where);
    free(json);
    if (err == 0 && ferror(fp))
        err = rf_error_set(RF_EIO, where, 0, 0, "write failed: %s", strerror(errno));
    return err;
}
