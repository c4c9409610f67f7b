/*
 * fbx_node.h - internal: a binary FBX 7.4 document built in memory, one
 * node record at a time, for the FBX writer (fbx.c) only.
 *
 * The encoding (little-endian throughout):
 *   - the header: "Kaydara FBX Binary  \0", 0x1A 0x00, uint32 version (7400);
 *   - node records: uint32 end offset (absolute, just past the record),
 *     uint32 property count, uint32 byte length of the property list,
 *     uint8 name length, the name, the properties, the nested records and,
 *     when there are nested records (or no properties at all), a null
 *     record of 13 zero bytes closing the nested list;
 *   - properties: a type code and its value: Y int16, C bool (one byte),
 *     I int32, F float, D double, L int64; S string and R raw bytes
 *     (uint32 length, the bytes); arrays f, d, l, i, b (uint32 count,
 *     uint32 encoding 0 raw / 1 zlib, uint32 byte length, the data);
 *   - after the top-level records a null record and the footer (an id,
 *     zero padding to a 16-byte boundary, the version again, 120 zero
 *     bytes, a 16-byte closing magic).
 * Offsets are 32-bit in 7.4: a document past 4 GiB is an error.
 *
 * Calls record the first failure (RF_ENOMEM, RF_ERANGE, RF_EINVAL for a
 * property after a nested node) in doc->err and do nothing afterwards;
 * rf__fbx_finish reports it.
 */
#ifndef REFLECTA_FBX_NODE_H
#define REFLECTA_FBX_NODE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define RF_FBX_VERSION   7400
#define RF_FBX_MAX_DEPTH 16
/* FBX time units (KTime) in one second. */
#define RF_FBX_KTIME_SECOND 46186158000LL

typedef struct {
    size_t start;     /* offset of the record's header */
    size_t props_end; /* offset where its properties ended; 0 while open */
    uint32_t props;   /* properties so far */
    int children;     /* nested records so far */
} rf__fbx_open_node;

typedef struct {
    uint8_t *buf;
    size_t len, cap;
    rf__fbx_open_node stack[RF_FBX_MAX_DEPTH];
    int depth;
    size_t compress_min; /* arrays of at least this many bytes are zlib-compressed; 0 never */
    int err;
} rf__fbx_doc;

/* Starts a document with the header; compress_min as above. */
void rf__fbx_doc_init(rf__fbx_doc *doc, size_t compress_min);
void rf__fbx_doc_dispose(rf__fbx_doc *doc);

/* Opens a record named name (<= 255 bytes) nested in the open one (or
 * at the top level); properties follow, then nested records, then
 * rf__fbx_end. */
void rf__fbx_begin(rf__fbx_doc *doc, const char *name);
void rf__fbx_end(rf__fbx_doc *doc);
/* Ends the open record with a nested list even when it has no nested
 * records: an empty scope, "{ }" in the text format, which readers such as
 * assimp require on some objects (AnimationLayer). */
void rf__fbx_end_scope(rf__fbx_doc *doc);

/* Properties of the open record. */
void rf__fbx_i16(rf__fbx_doc *doc, int16_t v);
void rf__fbx_bool(rf__fbx_doc *doc, int v);
void rf__fbx_i32(rf__fbx_doc *doc, int32_t v);
void rf__fbx_f32(rf__fbx_doc *doc, float v);
void rf__fbx_f64(rf__fbx_doc *doc, double v);
void rf__fbx_i64(rf__fbx_doc *doc, int64_t v);
void rf__fbx_str(rf__fbx_doc *doc, const char *s);
/* An object's name: "name\0\1class", as binary files spell "class::name". */
void rf__fbx_name(rf__fbx_doc *doc, const char *name, const char *cls);
void rf__fbx_raw(rf__fbx_doc *doc, const void *data, size_t len);
void rf__fbx_arr_f32(rf__fbx_doc *doc, const float *v, size_t n);
void rf__fbx_arr_f64(rf__fbx_doc *doc, const double *v, size_t n);
void rf__fbx_arr_i32(rf__fbx_doc *doc, const int32_t *v, size_t n);
void rf__fbx_arr_i64(rf__fbx_doc *doc, const int64_t *v, size_t n);

/* A record holding one value: NAME: v. */
void rf__fbx_leaf_i32(rf__fbx_doc *doc, const char *name, int32_t v);
void rf__fbx_leaf_i64(rf__fbx_doc *doc, const char *name, int64_t v);
void rf__fbx_leaf_f64(rf__fbx_doc *doc, const char *name, double v);
void rf__fbx_leaf_str(rf__fbx_doc *doc, const char *name, const char *s);

/* Entries of a Properties70 record: P: name, type, label, flags, value(s). */
void rf__fbx_p_int(rf__fbx_doc *doc, const char *name, int32_t v);
void rf__fbx_p_enum(rf__fbx_doc *doc, const char *name, int32_t v);
void rf__fbx_p_bool(rf__fbx_doc *doc, const char *name, int v);
void rf__fbx_p_double(rf__fbx_doc *doc, const char *name, double v);
void rf__fbx_p_number(rf__fbx_doc *doc, const char *name, double v, int animatable);
void rf__fbx_p_time(rf__fbx_doc *doc, const char *name, int64_t ktime);
void rf__fbx_p_string(rf__fbx_doc *doc, const char *name, const char *v);
/* A 3-vector: type "Lcl Translation", "Vector3D", "ColorRGB", ...; label
 * "" or "Color"; flags "" or "A" (animatable). */
void rf__fbx_p_vec3(rf__fbx_doc *doc, const char *name, const char *type, const char *label,
                    const char *flags, double x, double y, double z);

/* Closes the top level (every record must be ended) with the null record
 * and the footer. Returns 0 or doc->err. */
int rf__fbx_finish(rf__fbx_doc *doc, const char *where);

/* 1 when the len bytes of a file's end are a 7.4 footer (fbx_node.c's
 * closing magic and version). */
int rf__fbx_footer_ok(const uint8_t *tail, size_t len);

#endif
