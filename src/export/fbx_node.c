/*
 * fbx_node.c - the binary FBX 7.4 node writer (fbx_node.h).
 */
#include <stdlib.h>
#include <string.h>

#include <zlib.h>

#include "fbx_node.h"
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#define FBX_NULL_RECORD 13 /* end offset, property count, list length, name length */

static const uint8_t fbx_magic[23] = {'K', 'a', 'y', 'd', 'a', 'r', 'a', ' ', 'F', 'B',  'X', ' ',
                                      'B', 'i', 'n', 'a', 'r', 'y', ' ', ' ', 0,   0x1a, 0};
/* The footer's leading id and its closing magic, as files written by the
 * FBX SDK carry them (with the header's fixed FileId and CreationTime). */
static const uint8_t fbx_foot_id[16] = {0xfa, 0xbc, 0xab, 0x09, 0xd0, 0xc8, 0xd4, 0x66,
                                        0xb1, 0x76, 0xfb, 0x83, 0x1c, 0xf7, 0x26, 0x7e};
static const uint8_t fbx_foot_magic[16] = {0xf8, 0x5a, 0x8c, 0x6a, 0xde, 0xf5, 0xd9, 0x7e,
                                           0xec, 0xe9, 0x0c, 0xe3, 0x75, 0x8f, 0x29, 0x0b};

static void fbx_fail(rf__fbx_doc *doc, int err)
{
    if (!doc->err)
        doc->err = err;
}

static int fbx_reserve(rf__fbx_doc *doc, size_t more)
{
    if (doc->err)
        return -1;
    if (more > UINT32_MAX || doc->len + more > UINT32_MAX) {
        fbx_fail(doc, RF_ERANGE);
        return -1;
    }
    if (doc->len + more <= doc->cap)
        return 0;
    size_t cap = doc->cap ? doc->cap : 4096;
    while (cap < doc->len + more)
        cap *= 2;
    uint8_t *b = realloc(doc->buf, cap);
    if (!b) {
        fbx_fail(doc, RF_ENOMEM);
        return -1;
    }
    doc->buf = b;
    doc->cap = cap;
    return 0;
}

static void put(rf__fbx_doc *doc, const void *data, size_t n)
{
    if (fbx_reserve(doc, n) < 0)
        return;
    if (n)
        memcpy(doc->buf + doc->len, data, n);
    doc->len += n;
}

static void put_u8(rf__fbx_doc *doc, uint8_t v)
{
    put(doc, &v, 1);
}

static void le_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void put_u32(rf__fbx_doc *doc, uint32_t v)
{
    uint8_t b[4];
    le_u32(b, v);
    put(doc, b, 4);
}

static void put_u64(rf__fbx_doc *doc, uint64_t v)
{
    uint8_t b[8];
    for (int i = 0; i < 8; i++)
        b[i] = (uint8_t)(v >> (8 * i));
    put(doc, b, 8);
}

static void put_zeros(rf__fbx_doc *doc, size_t n)
{
    if (fbx_reserve(doc, n) < 0)
        return;
    memset(doc->buf + doc->len, 0, n);
    doc->len += n;
}

void rf__fbx_doc_init(rf__fbx_doc *doc, size_t compress_min)
{
    memset(doc, 0, sizeof *doc);
    doc->compress_min = compress_min;
    put(doc, fbx_magic, sizeof fbx_magic);
    put_u32(doc, RF_FBX_VERSION);
}

void rf__fbx_doc_dispose(rf__fbx_doc *doc)
{
    free(doc->buf);
    memset(doc, 0, sizeof *doc);
}

/* ---- records ---- */

void rf__fbx_begin(rf__fbx_doc *doc, const char *name)
{
    size_t n = strlen(name);
    if (doc->err)
        return;
    if (n > 255 || doc->depth >= RF_FBX_MAX_DEPTH) {
        fbx_fail(doc, RF_EINVAL);
        return;
    }
    if (doc->depth > 0) {
        rf__fbx_open_node *parent = &doc->stack[doc->depth - 1];
        if (!parent->children++)
            parent->props_end = doc->len;
    }
    rf__fbx_open_node *node = &doc->stack[doc->depth++];
    memset(node, 0, sizeof *node);
    node->start = doc->len;
    put_zeros(doc, 12);
    put_u8(doc, (uint8_t)n);
    put(doc, name, n);
}

static void fbx_end(rf__fbx_doc *doc, int scope)
{
    if (doc->err)
        return;
    if (doc->depth <= 0) {
        fbx_fail(doc, RF_EINVAL);
        return;
    }
    rf__fbx_open_node *node = &doc->stack[doc->depth - 1];
    if (!node->children)
        node->props_end = doc->len;
    /* The nested list ends with a null record; a record with neither
     * properties nor children gets one too, as the FBX SDK writes them. */
    if (node->children || node->props == 0 || scope)
        put_zeros(doc, FBX_NULL_RECORD);
    if (doc->err)
        return;
    size_t name_end = node->start + 13 + doc->buf[node->start + 12];
    le_u32(doc->buf + node->start, (uint32_t)doc->len);
    le_u32(doc->buf + node->start + 4, node->props);
    le_u32(doc->buf + node->start + 8, (uint32_t)(node->props_end - name_end));
    doc->depth--;
}

void rf__fbx_end(rf__fbx_doc *doc)
{
    fbx_end(doc, 0);
}

void rf__fbx_end_scope(rf__fbx_doc *doc)
{
    fbx_end(doc, 1);
}

/* ---- properties ---- */

/* The type code of a new property of the open record; -1 when there is
 * none or it already has nested records. */
static int prop_begin(rf__fbx_doc *doc, char code)
{
    if (doc->err)
        return -1;
    if (doc->depth <= 0 || doc->stack[doc->depth - 1].children) {
        fbx_fail(doc, RF_EINVAL);
        return -1;
    }
    doc->stack[doc->depth - 1].props++;
    put_u8(doc, (uint8_t)code);
    return doc->err ? -1 : 0;
}

void rf__fbx_i16(rf__fbx_doc *doc, int16_t v)
{
    if (prop_begin(doc, 'Y') == 0) {
        uint16_t u = (uint16_t)v;
        uint8_t b[2] = {(uint8_t)u, (uint8_t)(u >> 8)};
        put(doc, b, 2);
    }
}

void rf__fbx_bool(rf__fbx_doc *doc, int v)
{
    if (prop_begin(doc, 'C') == 0)
        put_u8(doc, v ? 1 : 0);
}

void rf__fbx_i32(rf__fbx_doc *doc, int32_t v)
{
    if (prop_begin(doc, 'I') == 0)
        put_u32(doc, (uint32_t)v);
}

void rf__fbx_f32(rf__fbx_doc *doc, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    if (prop_begin(doc, 'F') == 0)
        put_u32(doc, u);
}

void rf__fbx_f64(rf__fbx_doc *doc, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    if (prop_begin(doc, 'D') == 0)
        put_u64(doc, u);
}

void rf__fbx_i64(rf__fbx_doc *doc, int64_t v)
{
    if (prop_begin(doc, 'L') == 0)
        put_u64(doc, (uint64_t)v);
}

static void put_bytes_prop(rf__fbx_doc *doc, char code, const void *data, size_t len)
{
    if (len > UINT32_MAX) {
        fbx_fail(doc, RF_ERANGE);
        return;
    }
    if (prop_begin(doc, code) == 0) {
        put_u32(doc, (uint32_t)len);
        put(doc, data, len);
    }
}

void rf__fbx_str(rf__fbx_doc *doc, const char *s)
{
    put_bytes_prop(doc, 'S', s, strlen(s));
}

void rf__fbx_name(rf__fbx_doc *doc, const char *name, const char *cls)
{
    size_t a = strlen(name), b = strlen(cls);
    if (a + b + 2 > UINT32_MAX) {
        fbx_fail(doc, RF_ERANGE);
        return;
    }
    if (prop_begin(doc, 'S') == 0) {
        put_u32(doc, (uint32_t)(a + b + 2));
        put(doc, name, a);
        put_u8(doc, 0);
        put_u8(doc, 1);
        put(doc, cls, b);
    }
}

void rf__fbx_raw(rf__fbx_doc *doc, const void *data, size_t len)
{
    put_bytes_prop(doc, 'R', data, len);
}

/* An array of n elements of size bytes each, already little-endian in
 * data (every platform we build for is little-endian; fbx_array_le
 * converts otherwise). */
static void put_array(rf__fbx_doc *doc, char code, const void *data, size_t n, size_t size)
{
    if (n > UINT32_MAX / size) {
        fbx_fail(doc, RF_ERANGE);
        return;
    }
    size_t bytes = n * size;
    if (prop_begin(doc, code) < 0)
        return;
    put_u32(doc, (uint32_t)n);
    if (doc->compress_min && bytes >= doc->compress_min) {
        uLongf zlen = compressBound((uLong)bytes);
        size_t at = doc->len + 8;
        if (fbx_reserve(doc, 8 + (size_t)zlen) < 0)
            return;
        if (compress2(doc->buf + at, &zlen, data, (uLong)bytes, Z_DEFAULT_COMPRESSION) == Z_OK) {
            put_u32(doc, 1);
            put_u32(doc, (uint32_t)zlen);
            doc->len += (size_t)zlen;
            return;
        }
    }
    put_u32(doc, 0);
    put_u32(doc, (uint32_t)bytes);
    put(doc, data, bytes);
}

static int host_is_le(void)
{
    const uint16_t one = 1;
    return *(const uint8_t *)&one == 1;
}

/* Copies n elements of size bytes into little-endian order when the host
 * is big-endian; NULL on failure (recorded). */
static const void *fbx_array_le(rf__fbx_doc *doc, const void *v, size_t n, size_t size, void **tmp)
{
    *tmp = NULL;
    if (host_is_le() || n == 0)
        return v;
    uint8_t *b = malloc(n * size);
    if (!b) {
        fbx_fail(doc, RF_ENOMEM);
        return NULL;
    }
    const uint8_t *s = v;
    for (size_t i = 0; i < n; i++)
        for (size_t k = 0; k < size; k++)
            b[i * size + k] = s[i * size + size - 1 - k];
    *tmp = b;
    return b;
}

static void array_prop(rf__fbx_doc *doc, char code, const void *v, size_t n, size_t size)
{
    void *tmp;
    if (n > 0 && !v) {
        fbx_fail(doc, RF_EINVAL);
        return;
    }
    const void *le = fbx_array_le(doc, v, n, size, &tmp);
    if (le || n == 0)
        put_array(doc, code, le, n, size);
    free(tmp);
}

void rf__fbx_arr_f32(rf__fbx_doc *doc, const float *v, size_t n)
{
    array_prop(doc, 'f', v, n, 4);
}

void rf__fbx_arr_f64(rf__fbx_doc *doc, const double *v, size_t n)
{
    array_prop(doc, 'd', v, n, 8);
}

void rf__fbx_arr_i32(rf__fbx_doc *doc, const int32_t *v, size_t n)
{
    array_prop(doc, 'i', v, n, 4);
}

void rf__fbx_arr_i64(rf__fbx_doc *doc, const int64_t *v, size_t n)
{
    array_prop(doc, 'l', v, n, 8);
}

/* ---- small records ---- */

void rf__fbx_leaf_i32(rf__fbx_doc *doc, const char *name, int32_t v)
{
    rf__fbx_begin(doc, name);
    rf__fbx_i32(doc, v);
    rf__fbx_end(doc);
}

void rf__fbx_leaf_i64(rf__fbx_doc *doc, const char *name, int64_t v)
{
    rf__fbx_begin(doc, name);
    rf__fbx_i64(doc, v);
    rf__fbx_end(doc);
}

void rf__fbx_leaf_f64(rf__fbx_doc *doc, const char *name, double v)
{
    rf__fbx_begin(doc, name);
    rf__fbx_f64(doc, v);
    rf__fbx_end(doc);
}

void rf__fbx_leaf_str(rf__fbx_doc *doc, const char *name, const char *s)
{
    rf__fbx_begin(doc, name);
    rf__fbx_str(doc, s);
    rf__fbx_end(doc);
}

static void p_head(rf__fbx_doc *doc, const char *name, const char *type, const char *label,
                   const char *flags)
{
    rf__fbx_begin(doc, "P");
    rf__fbx_str(doc, name);
    rf__fbx_str(doc, type);
    rf__fbx_str(doc, label);
    rf__fbx_str(doc, flags);
}

void rf__fbx_p_int(rf__fbx_doc *doc, const char *name, int32_t v)
{
    p_head(doc, name, "int", "Integer", "");
    rf__fbx_i32(doc, v);
    rf__fbx_end(doc);
}

void rf__fbx_p_enum(rf__fbx_doc *doc, const char *name, int32_t v)
{
    p_head(doc, name, "enum", "", "");
    rf__fbx_i32(doc, v);
    rf__fbx_end(doc);
}

void rf__fbx_p_bool(rf__fbx_doc *doc, const char *name, int v)
{
    p_head(doc, name, "bool", "", "");
    rf__fbx_i32(doc, v ? 1 : 0);
    rf__fbx_end(doc);
}

void rf__fbx_p_double(rf__fbx_doc *doc, const char *name, double v)
{
    p_head(doc, name, "double", "Number", "");
    rf__fbx_f64(doc, v);
    rf__fbx_end(doc);
}

void rf__fbx_p_number(rf__fbx_doc *doc, const char *name, double v, int animatable)
{
    p_head(doc, name, "Number", "", animatable ? "A" : "");
    rf__fbx_f64(doc, v);
    rf__fbx_end(doc);
}

void rf__fbx_p_time(rf__fbx_doc *doc, const char *name, int64_t ktime)
{
    p_head(doc, name, "KTime", "Time", "");
    rf__fbx_i64(doc, ktime);
    rf__fbx_end(doc);
}

void rf__fbx_p_string(rf__fbx_doc *doc, const char *name, const char *v)
{
    p_head(doc, name, "KString", "", "");
    rf__fbx_str(doc, v);
    rf__fbx_end(doc);
}

void rf__fbx_p_vec3(rf__fbx_doc *doc, const char *name, const char *type, const char *label,
                    const char *flags, double x, double y, double z)
{
    p_head(doc, name, type, label, flags);
    rf__fbx_f64(doc, x);
    rf__fbx_f64(doc, y);
    rf__fbx_f64(doc, z);
    rf__fbx_end(doc);
}

/* ---- the end ---- */

int rf__fbx_finish(rf__fbx_doc *doc, const char *where)
{
    if (!doc->err && doc->depth != 0)
        fbx_fail(doc, RF_EINVAL);
    put_zeros(doc, FBX_NULL_RECORD);
    put(doc, fbx_foot_id, sizeof fbx_foot_id);
    put_zeros(doc, 16 - doc->len % 16);
    put_zeros(doc, 4);
    put_u32(doc, RF_FBX_VERSION);
    put_zeros(doc, 120);
    put(doc, fbx_foot_magic, sizeof fbx_foot_magic);
    if (doc->err == RF_ENOMEM)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "out of memory");
    if (doc->err == RF_ERANGE)
        return rf_error_set(RF_ERANGE, where, 0, 0,
                            "the scene passes 4 GiB, the limit of FBX 7.4's 32-bit offsets");
    if (doc->err)
        return rf_error_set(doc->err, where, 0, 0, "FBX document built out of order");
    return 0;
}

int rf__fbx_footer_ok(const uint8_t *tail, size_t len)
{
    if (len < 160)
        return 0;
    const uint8_t *v = tail + len - 16 - 120 - 4;
    uint32_t version =
        (uint32_t)v[0] | (uint32_t)v[1] << 8 | (uint32_t)v[2] << 16 | (uint32_t)v[3] << 24;
    return version == RF_FBX_VERSION &&
           memcmp(tail + len - 16, fbx_foot_magic, sizeof fbx_foot_magic) == 0;
}
