/*
 * mocap_impl.h - internal: what the .mocap v2 reader (mocap_read.c) and
 * writer (mocap_write.c) share: the record tags and limits, the
 * quantization, and the delta coder (mocap.c). The format itself is
 * described in mocap.c.
 */
#ifndef REFLECTA_MOCAP_IMPL_H
#define REFLECTA_MOCAP_IMPL_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/take.h"

#define MOCAP_MAGIC   "reflecta.mocap"
#define MOCAP_VERSION 2
#define MOCAP_WRITER  "reflecta " RF_VERSION_STRING
/* Second tag byte of both records; first bytes: field 16 and field 17,
 * wire type 2 (length-delimited). */
#define MOCAP_TAG_HEADER 0x82
#define MOCAP_TAG_FRAME  0x8a
#define MOCAP_TAG_ADDED  0x92 /* field 18: FaceChannels, names added mid-take */
#define MOCAP_TAG_HIGH   0x01
/* A record longer than this is corruption, not data. */
#define MOCAP_MAX_RECORD (16u << 20)
/* Quantization of what this writer produces (readers use the header's). */
#define MOCAP_POSITION_SCALE 1000000u
#define MOCAP_ROTATION_SCALE 1000000u
#define MOCAP_WEIGHT_SCALE   1000000u
/* Quantized values stay within +-1e9 so that any delta fits an int32. */
#define MOCAP_MAX_QUANTIZED 1000000000.0
/* Capture time between flushes of a recording. */
#define MOCAP_FLUSH_US 100000
/* joint_state bits. */
#define MOCAP_JS_STATE   0x3u
#define MOCAP_JS_HAS_ROT 0x4u
#define MOCAP_JS_FILLED  0x8u

/* ---- delta-coding state shared by writer and reader ---- */

/* Quantized values of one body of a body sample. */
typedef struct {
    uint64_t id;
    int32_t *pos;     /* 3 per joint */
    int32_t *rot;     /* 4 per joint, valid where has_rot */
    uint8_t *has_rot; /* 1 per joint */
} mocap_qbody;

typedef struct {
    uint32_t count;
    mocap_qbody bodies[RF_MAX_BODIES];
} mocap_qframe;

/* The previous body sample and the one being coded, the previous face. */
typedef struct {
    size_t jc;
    mocap_qframe frames[2];
    mocap_qframe *prev, *cur;
    void *storage_;
    int have_face;
    int32_t face_weights[RF_MAX_FACE_CHANNELS];
} mocap_coder;

/* Sets up c for bodies of jc joints; 0, or RF_ENOMEM. */
int rf__mocap_coder_init(mocap_coder *c, size_t jc);
void rf__mocap_coder_dispose(mocap_coder *c);
/* The body of the previous sample with tracking id `id`, or NULL. */
const mocap_qbody *rf__mocap_coder_find(const mocap_coder *c, uint64_t id);
/* Makes the body sample just coded the reference of the next one. */
void rf__mocap_coder_commit_bodies(mocap_coder *c);

/* ---- int64 arithmetic on timestamps a file or a caller supplies ---- */

static inline int add_overflows(int64_t a, int64_t b)
{
    return (b > 0 && a > INT64_MAX - b) || (b < 0 && a < INT64_MIN - b);
}

static inline int sub_overflows(int64_t a, int64_t b)
{
    return (b < 0 && a > INT64_MAX + b) || (b > 0 && a < INT64_MIN + b);
}

#endif
