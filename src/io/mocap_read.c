/*
 * mocap_read.c - the .mocap v2 reader (the format: mocap.c): records read
 * one at a time and decoded against the previous body and face samples; a
 * record the file ends inside is a torn tail, not an error; FaceChannels
 * records looked for ahead when the file can seek.
 */
#include <stdio.h>
#include <sys/types.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "io_impl.h"
#include "mocap_impl.h"
#include "reflecta/version.h"
#include "reflecta/sys/error.h"
#include "mocap.pb-c.h"

typedef struct {
    FILE *fp;
    char path[1024];
    rf_take_meta *meta; /* the reader's, which added channels grow */
    size_t jc, fc;      /* fc: the channels faces have weights for so far */
    double pos_scale, rot_scale, weight_scale;
    mocap_coder coder;
    uint64_t offset;     /* bytes consumed */
    uint64_t rec_offset; /* where the record being decoded starts */
    uint64_t torn_at;    /* a torn record: where the file ends */
    uint64_t torn_need;  /* and the bytes its length says it has (0: not read) */
    uint8_t *buf;
    size_t cap;
    int have_t;
    int64_t t;
    uint8_t tag; /* the tag of the record read last */
    int done;    /* 1 after the end, a torn tail or an error */
    int err;     /* the error that stopped reading, 0 if none */
} mocap_reader;

static void mocap_reader_free(void *impl)
{
    mocap_reader *mr = impl;
    if (!mr)
        return;
    if (mr->fp)
        fclose(mr->fp);
    rf__mocap_coder_dispose(&mr->coder);
    free(mr->buf);
    free(mr);
}

#define PARSE_ERROR(mr, ...)                                                                       \
    rf_error_set_offset(RF_EPARSE, (mr)->path, (long long)(mr)->rec_offset, __VA_ARGS__)

#define READ_ERROR(mr)                                                                             \
    rf_error_set_offset(RF_EIO, (mr)->path, (long long)(mr)->rec_offset, "read failed")

enum { RECORD_END = 0, RECORD_OK = 1, RECORD_TORN = 2 };

/* Room for a record of n bytes in mr->buf: grows to the largest record
 * seen, then stays. 0, or -1 out of memory. */
static int reader_reserve(mocap_reader *mr, uint64_t n)
{
    if (n <= mr->cap)
        return 0;
    size_t cap = mr->cap ? mr->cap : 4096;
    while (cap < n)
        cap *= 2;
    uint8_t *nb = realloc(mr->buf, cap);
    if (!nb)
        return -1;
    mr->buf = nb;
    mr->cap = cap;
    return 0;
}

/*
 * Reads the next record, which must have tag byte `tag`, into mr->buf.
 * Returns RECORD_OK (length in *len), RECORD_END at a clean end of file,
 * RECORD_TORN when the file ends inside the record, or an error.
 */
static int reader_get_record(mocap_reader *mr, uint8_t tag, size_t *len)
{
    uint64_t n = 0;
    int c, vlen = 0;

    mr->rec_offset = mr->offset;
    mr->torn_need = 0;
    if ((c = fgetc(mr->fp)) == EOF)
        return ferror(mr->fp) ? READ_ERROR(mr) : RECORD_END;
    if (c == MOCAP_TAG_ADDED && tag == MOCAP_TAG_FRAME)
        tag = MOCAP_TAG_ADDED; /* between frames: face channels added */
    mr->tag = (uint8_t)c;
    if (c != tag)
        return PARSE_ERROR(mr, "expected a %s record (tag 0x%02x 0x01), found byte 0x%02x",
                           tag == MOCAP_TAG_HEADER ? "header" : "frame", tag, c);
    mr->torn_at = mr->offset + 1;
    if ((c = fgetc(mr->fp)) == EOF)
        return ferror(mr->fp) ? READ_ERROR(mr) : RECORD_TORN;
    if (c != MOCAP_TAG_HIGH)
        return PARSE_ERROR(mr, "expected a %s record (tag 0x%02x 0x01), found 0x%02x 0x%02x",
                           tag == MOCAP_TAG_HEADER ? "header" : "frame", tag, tag, c);
    do {
        mr->torn_at = mr->offset + 2 + (uint64_t)vlen;
        if ((c = fgetc(mr->fp)) == EOF)
            return ferror(mr->fp) ? READ_ERROR(mr) : RECORD_TORN;
        if (vlen == 5)
            return PARSE_ERROR(mr, "record length varint longer than 5 bytes");
        n |= (uint64_t)(c & 0x7f) << (7 * vlen++);
    } while (c & 0x80);
    if (n > MOCAP_MAX_RECORD)
        return PARSE_ERROR(mr, "record length %llu over the %u byte limit", (unsigned long long)n,
                           MOCAP_MAX_RECORD);
    if (reader_reserve(mr, n) < 0)
        return rf_error_set(RF_ENOMEM, mr->path, 0, 0, "out of memory");
    size_t got = fread(mr->buf, 1, (size_t)n, mr->fp);
    if (got != n) {
        mr->torn_at = mr->offset + 2 + (uint64_t)vlen + got;
        mr->torn_need = 2 + (uint64_t)vlen + n;
        return ferror(mr->fp) ? READ_ERROR(mr) : RECORD_TORN;
    }
    mr->offset += 2 + (uint64_t)vlen + n;
    *len = (size_t)n;
    return RECORD_OK;
}

/* Copies a header string of at most size-1 characters. */
static int header_string(mocap_reader *mr, char *dst, size_t size, const char *src,
                         const char *what, size_t index)
{
    size_t n = src ? strlen(src) : 0;
    if (n >= size)
        return PARSE_ERROR(mr, "header: %s %zu longer than %zu characters", what, index, size - 1);
    memcpy(dst, src ? src : "", n + 1);
    return 0;
}

static int reader_take_header(mocap_reader *mr, const Reflecta__Mocap__Header *h, rf_take_meta *m)
{
    size_t jc = h->n_joint_parents, fc = h->n_face_channels;
    int err;

    memset(m, 0, sizeof *m);
    if (!h->magic || strcmp(h->magic, MOCAP_MAGIC) != 0)
        return PARSE_ERROR(mr, "header: magic is not \"%s\"", MOCAP_MAGIC);
    if (!h->has_version || h->version != MOCAP_VERSION)
        return PARSE_ERROR(mr, "header: version %u, this reader reads version %d",
                           h->has_version ? h->version : 0, MOCAP_VERSION);
    if (jc < 1 || jc > RF_MAX_JOINTS)
        return PARSE_ERROR(mr, "header: %zu joints, expected 1..%d", jc, RF_MAX_JOINTS);
    if (h->n_joint_names != jc)
        return PARSE_ERROR(mr, "header: %zu joint names for %zu joints", h->n_joint_names, jc);
    if (h->n_joint_offsets != 0 && h->n_joint_offsets != 3 * jc)
        return PARSE_ERROR(mr, "header: %zu joint offsets for %zu joints (want 3 each)",
                           h->n_joint_offsets, jc);
    if (h->joint_set > RF_JOINTS_CUSTOM)
        return PARSE_ERROR(mr, "header: unknown joint set %u", h->joint_set);
    if (h->joint_set == RF_JOINTS_KINECT2 && jc != RF_KINECT_JOINTS)
        return PARSE_ERROR(mr, "header: Kinect joint set with %zu joints", jc);
    if (h->face_set > RF_FACE_MIXED)
        return PARSE_ERROR(mr, "header: unknown face set %u", h->face_set);
    if (fc > RF_MAX_FACE_CHANNELS)
        return PARSE_ERROR(mr, "header: %zu face channels, at most %d", fc, RF_MAX_FACE_CHANNELS);
    if ((h->face_set == RF_FACE_NONE) != (fc == 0))
        return PARSE_ERROR(mr, "header: face set %u with %zu channels", h->face_set, fc);
    if (!h->position_scale || !h->rotation_scale || !h->weight_scale)
        return PARSE_ERROR(mr, "header: a quantization scale is missing or zero");
    if (h->has_nominal_fps && !(h->nominal_fps >= 0.0f && h->nominal_fps < 100000.0f))
        return PARSE_ERROR(mr, "header: nominal fps %g out of range", (double)h->nominal_fps);
    if (h->n_floor_clip_plane != 0) {
        const float *f = h->floor_clip_plane;
        double len = h->n_floor_clip_plane == 4
                         ? sqrt((double)f[0] * f[0] + (double)f[1] * f[1] + (double)f[2] * f[2])
                         : 0.0;
        if (h->n_floor_clip_plane != 4 || !isfinite(f[3]) || !(len > 0.9 && len < 1.1))
            return PARSE_ERROR(mr,
                               "header: floor clip plane needs 4 finite values and a unit "
                               "normal (%zu values)",
                               h->n_floor_clip_plane);
        m->has_floor = 1;
        for (int k = 0; k < 3; k++)
            m->floor[k] = (float)(f[k] / len);
        m->floor[3] = f[3];
    }

    if ((err = header_string(mr, m->source, sizeof m->source, h->source, "source", 0)) < 0)
        return err;
    m->start_unix_us = h->start_unix_us;
    m->nominal_fps = h->nominal_fps;
    m->clock_origin = h->clock_origin;
    m->clock_tick_ns = h->clock_tick_ns;
    m->joint_set = (rf_joint_set)h->joint_set;
    m->joint_count = jc;
    for (size_t j = 0; j < jc; j++) {
        int32_t p = h->joint_parents[j];
        if (p < -1 || p >= (int32_t)jc || p == (int32_t)j)
            return PARSE_ERROR(mr, "header: joint %zu has invalid parent %d", j, (int)p);
        m->joint_parents[j] = (int16_t)p;
        if ((err = header_string(mr, m->joint_names[j], sizeof m->joint_names[j], h->joint_names[j],
                                 "joint name", j)) < 0)
            return err;
        if (h->n_joint_offsets) {
            const float *o = h->joint_offsets + 3 * j;
            if (!isfinite(o[0]) || !isfinite(o[1]) || !isfinite(o[2]))
                return PARSE_ERROR(mr, "header: joint %zu offset not finite", j);
            m->joint_offsets[j] = rf_vec3_make(o[0], o[1], o[2]);
        }
    }
    m->face_set = (rf_face_set)h->face_set;
    m->face_channel_count = fc;
    for (size_t i = 0; i < fc; i++)
        if ((err = header_string(mr, m->face_channel_names[i], sizeof m->face_channel_names[i],
                                 h->face_channels[i], "face channel name", i)) < 0)
            return err;
    mr->jc = jc;
    mr->fc = fc;
    mr->pos_scale = h->position_scale;
    mr->rot_scale = h->rotation_scale;
    mr->weight_scale = h->weight_scale;
    return 0;
}

/* ref + delta as an int32, or -1 when the sum leaves the int32 range. */
static int accumulate(int32_t ref, int32_t delta, int32_t *out)
{
    int64_t v = (int64_t)ref + delta;
    if (v < INT32_MIN || v > INT32_MAX)
        return -1;
    *out = (int32_t)v;
    return 0;
}

static int reader_decode_body(mocap_reader *mr, const Reflecta__Mocap__Body *mb, uint32_t index,
                              rf_frame *frame)
{
    size_t jc = mr->jc, nrot = 0, ri = 0;
    mocap_qbody *q = &mr->coder.cur->bodies[index];
    const mocap_qbody *ref = NULL;

    if (mb->n_joint_state != jc)
        return PARSE_ERROR(mr, "body %u: %zu joint states for %zu joints", index, mb->n_joint_state,
                           jc);
    if (mb->n_position != 3 * jc)
        return PARSE_ERROR(mr, "body %u: %zu position values for %zu joints", index, mb->n_position,
                           jc);
    for (size_t j = 0; j < jc; j++) {
        uint32_t s = mb->joint_state[j];
        if ((s & ~(MOCAP_JS_STATE | MOCAP_JS_HAS_ROT | MOCAP_JS_FILLED)) ||
            (s & MOCAP_JS_STATE) > RF_TRACK_TRACKED)
            return PARSE_ERROR(mr, "body %u joint %zu: invalid joint state 0x%x", index, j, s);
        nrot += (s & MOCAP_JS_HAS_ROT) ? 1 : 0;
    }
    if (mb->n_rotation != 4 * nrot)
        return PARSE_ERROR(mr, "body %u: %zu rotation values for %zu oriented joints", index,
                           mb->n_rotation, nrot);
    if (mb->state > RF_TRACK_TRACKED || mb->hand_left > RF_HAND_LASSO ||
        mb->hand_right > RF_HAND_LASSO || mb->hand_left_confidence > RF_CONF_HIGH ||
        mb->hand_right_confidence > RF_CONF_HIGH)
        return PARSE_ERROR(mr, "body %u: body or hand state out of range", index);
    if (mb->contact & ~(uint32_t)(RF_CONTACT_LEFT | RF_CONTACT_RIGHT))
        return PARSE_ERROR(mr, "body %u: contact 0x%x has unknown bits", index, mb->contact);
    if (!mb->key && !(ref = rf__mocap_coder_find(&mr->coder, mb->id)))
        return PARSE_ERROR(mr, "body %u: delta-coded body id %llu has no previous body", index,
                           (unsigned long long)mb->id);

    rf_body *b = rf_frame_add_body(frame, mb->id);
    if (!b)
        return rf_error_set(RF_EINVAL, mr->path, 0, 0, "frame not cleared before reading");
    b->state = (uint8_t)mb->state;
    b->hand_state[RF_LEFT] = (uint8_t)mb->hand_left;
    b->hand_state[RF_RIGHT] = (uint8_t)mb->hand_right;
    b->hand_conf[RF_LEFT] = (uint8_t)mb->hand_left_confidence;
    b->hand_conf[RF_RIGHT] = (uint8_t)mb->hand_right_confidence;
    b->contact = (uint8_t)mb->contact;
    q->id = mb->id;
    for (size_t j = 0; j < jc; j++) {
        uint32_t s = mb->joint_state[j];
        rf_joint *jt = &b->joints[j];
        int32_t *qp = q->pos + 3 * j, *qr = q->rot + 4 * j;
        for (size_t k = 0; k < 3; k++)
            if (accumulate(ref ? ref->pos[3 * j + k] : 0, mb->position[3 * j + k], &qp[k]) < 0)
                return PARSE_ERROR(mr, "body %u joint %zu: position out of range", index, j);
        jt->pos = rf_vec3_make((float)(qp[0] / mr->pos_scale), (float)(qp[1] / mr->pos_scale),
                               (float)(qp[2] / mr->pos_scale));
        jt->state = (uint8_t)(s & MOCAP_JS_STATE);
        jt->flags = (uint8_t)((s & MOCAP_JS_FILLED) ? RF_JOINT_FILLED : 0);
        q->has_rot[j] = (s & MOCAP_JS_HAS_ROT) ? 1 : 0;
        if (!q->has_rot[j])
            continue;
        int delta = ref && ref->has_rot[j];
        for (size_t k = 0; k < 4; k++)
            if (accumulate(delta ? ref->rot[4 * j + k] : 0, mb->rotation[ri++], &qr[k]) < 0)
                return PARSE_ERROR(mr, "body %u joint %zu: rotation out of range", index, j);
        jt->rot = rf_quat_make((float)(qr[0] / mr->rot_scale), (float)(qr[1] / mr->rot_scale),
                               (float)(qr[2] / mr->rot_scale), (float)(qr[3] / mr->rot_scale));
        jt->flags |= RF_JOINT_HAS_ROT;
    }
    return 0;
}

static int reader_decode_face(mocap_reader *mr, const Reflecta__Mocap__Face *mf, rf_frame *frame)
{
    rf_face *f = &frame->face;
    mocap_coder *c = &mr->coder;
    int32_t w[RF_MAX_FACE_CHANNELS];

    if (mf->n_weights != mr->fc)
        return PARSE_ERROR(mr, "face: %zu weights for %zu channels", mf->n_weights, mr->fc);
    if (!mf->key && !c->have_face)
        return PARSE_ERROR(mr, "face: delta-coded weights without a previous face");
    if (mf->has_head ? (mf->n_head_position != 3 || mf->n_head_rotation != 4)
                     : (mf->n_head_position != 0 || mf->n_head_rotation != 0))
        return PARSE_ERROR(mr, "face: head pose needs 3 position and 4 rotation values");
    if (add_overflows(frame->t_us, mf->dt_us))
        return PARSE_ERROR(mr, "face: timestamp out of range");
    for (size_t i = 0; i < mr->fc; i++)
        if (accumulate(mf->key ? 0 : c->face_weights[i], mf->weights[i], &w[i]) < 0)
            return PARSE_ERROR(mr, "face: weight %zu out of range", i);
    memcpy(c->face_weights, w, mr->fc * sizeof w[0]);
    c->have_face = 1;
    f->t_us = frame->t_us + mf->dt_us;
    f->has_head = mf->has_head ? 1 : 0;
    if (f->has_head) {
        const int32_t *p = mf->head_position, *r = mf->head_rotation;
        f->head_pos = rf_vec3_make((float)(p[0] / mr->pos_scale), (float)(p[1] / mr->pos_scale),
                                   (float)(p[2] / mr->pos_scale));
        f->head_rot = rf_quat_make((float)(r[0] / mr->rot_scale), (float)(r[1] / mr->rot_scale),
                                   (float)(r[2] / mr->rot_scale), (float)(r[3] / mr->rot_scale));
    }
    f->quality = mf->has_quality ? mf->quality : -1.0f;
    for (size_t i = 0; i < mr->fc; i++)
        f->weights[i] = (float)(w[i] / mr->weight_scale);
    /* Channels added further on: 0 until then. */
    for (size_t i = mr->fc; i < mr->meta->face_channel_count && i < RF_MAX_FACE_CHANNELS; i++)
        f->weights[i] = 0.0f;
    return 0;
}

/*
 * A FaceChannels record: its names follow the mr->fc channels faces have
 * so far. They are checked (named, short enough, not a channel already,
 * within RF_MAX_FACE_CHANNELS) and, where the look-ahead at open has not
 * put them in the meta yet, appended to it. apply: faces have them from
 * here on (0 in the look-ahead, which only fills the meta).
 */
static int reader_added(mocap_reader *mr, const Reflecta__Mocap__FaceChannels *a, size_t *at,
                        int apply)
{
    rf_take_meta *m = mr->meta;
    size_t base = *at;
    if (m->face_set != RF_FACE_CUSTOM && m->face_set != RF_FACE_MIXED)
        return PARSE_ERROR(mr,
                           "face channels added to a fixed face set %u (only custom and "
                           "mixed grow)",
                           (unsigned)m->face_set);
    if (a->n_names == 0 || a->n_names > RF_MAX_FACE_CHANNELS - base)
        return PARSE_ERROR(mr, "%zu face channels added to %zu: 1..%d in all", a->n_names, base,
                           RF_MAX_FACE_CHANNELS);
    for (size_t k = 0; k < a->n_names; k++) {
        const char *name = a->names[k] ? a->names[k] : "";
        size_t i = base + k, len = strlen(name);
        if (len == 0 || len >= sizeof m->face_channel_names[0])
            return PARSE_ERROR(mr, "added face channel %zu: name empty or over %zu characters", i,
                               sizeof m->face_channel_names[0] - 1);
        if (i < m->face_channel_count) { /* the look-ahead's */
            if (strcmp(m->face_channel_names[i], name) != 0)
                return PARSE_ERROR(mr, "added face channel %zu: \"%s\", the file said \"%s\"", i,
                                   name, m->face_channel_names[i]);
            continue;
        }
        for (size_t j = 0; j < i; j++)
            if (strcmp(m->face_channel_names[j], name) == 0)
                return PARSE_ERROR(mr, "added face channel %zu repeats channel %zu", i, j);
        memcpy(m->face_channel_names[i], name, len + 1);
        m->face_channel_count = i + 1;
    }
    *at = base + a->n_names;
    if (apply)
        mr->fc = *at;
    return 0;
}

/* Reads a FaceChannels record of len bytes from mr->buf. */
static int reader_added_record(mocap_reader *mr, size_t len, size_t *at, int apply)
{
    Reflecta__Mocap__FaceChannels *a = reflecta__mocap__face_channels__unpack(NULL, len, mr->buf);
    if (!a)
        return PARSE_ERROR(mr, "malformed face channels record (%zu bytes)", len);
    int err = reader_added(mr, a, at, apply);
    reflecta__mocap__face_channels__free_unpacked(a, NULL);
    return err;
}

/*
 * The look-ahead at open: every FaceChannels record of a file it can seek
 * in, frames skipped by their length, so that the meta has every channel
 * before the first frame. It stops quietly at the end, a torn tail or
 * anything malformed, which the frame reader meets and reports in turn.
 */
static void reader_look_ahead(mocap_reader *mr)
{
    off_t start = ftello(mr->fp);
    uint64_t offset = mr->offset;
    size_t at = mr->fc;
    if (start < 0 || fseeko(mr->fp, start, SEEK_SET) != 0)
        return;
    for (;;) {
        int c = fgetc(mr->fp), hi = fgetc(mr->fp), vlen = 0;
        uint64_t n = 0;
        if ((c != MOCAP_TAG_FRAME && c != MOCAP_TAG_ADDED) || hi != MOCAP_TAG_HIGH)
            break;
        do {
            if ((hi = fgetc(mr->fp)) == EOF || vlen == 5)
                goto done;
            n |= (uint64_t)(hi & 0x7f) << (7 * vlen++);
        } while (hi & 0x80);
        if (n > MOCAP_MAX_RECORD)
            break;
        if (c == MOCAP_TAG_FRAME) {
            if (fseeko(mr->fp, (off_t)n, SEEK_CUR) != 0)
                break;
            mr->offset += 2 + (uint64_t)vlen + n;
            continue;
        }
        if (reader_reserve(mr, n) < 0)
            break;
        mr->rec_offset = mr->offset;
        if (fread(mr->buf, 1, (size_t)n, mr->fp) != n || reader_added_record(mr, n, &at, 0) < 0)
            break;
        mr->offset += 2 + (uint64_t)vlen + n;
    }
done:
    clearerr(mr->fp);
    rf_error_clear();
    if (fseeko(mr->fp, start, SEEK_SET) != 0)
        mr->meta->face_channel_count = mr->fc; /* cannot go back: as if not looked */
    mr->offset = offset;
}

static int reader_decode_frame(mocap_reader *mr, const Reflecta__Mocap__Frame *m, rf_frame *frame)
{
    int err;
    if (m->flags & ~(uint32_t)(RF_FRAME_BODY | RF_FRAME_FACE))
        return PARSE_ERROR(mr, "frame: unknown flags 0x%x", m->flags);
    if (m->n_bodies > RF_MAX_BODIES)
        return PARSE_ERROR(mr, "frame: %zu bodies, at most %d", m->n_bodies, RF_MAX_BODIES);
    if (m->n_bodies && !(m->flags & RF_FRAME_BODY))
        return PARSE_ERROR(mr, "frame: bodies in a frame without the body flag");
    if (!m->face != !(m->flags & RF_FRAME_FACE))
        return PARSE_ERROR(mr, "frame: face sample and face flag disagree");
    if (mr->have_t && add_overflows(mr->t, m->dt_us))
        return PARSE_ERROR(mr, "frame: timestamp out of range");
    frame->t_us = mr->have_t ? mr->t + m->dt_us : m->dt_us;
    frame->flags = m->flags;
    for (uint32_t i = 0; i < m->n_bodies; i++)
        if ((err = reader_decode_body(mr, m->bodies[i], i, frame)) < 0)
            return err;
    if (m->face && (err = reader_decode_face(mr, m->face, frame)) < 0)
        return err;
    if (m->flags & RF_FRAME_BODY) {
        mr->coder.cur->count = (uint32_t)m->n_bodies;
        rf__mocap_coder_commit_bodies(&mr->coder);
    }
    mr->have_t = 1;
    mr->t = frame->t_us;
    return 0;
}

static int mocap_reader_next(void *impl, rf_frame *frame, rf_reader_stats *stats)
{
    mocap_reader *mr = impl;
    size_t len = 0;
    int rc;

    if (mr->done)
        return mr->err;
    if (frame->joint_count_ < mr->jc)
        return rf_error_set(RF_EINVAL, mr->path, 0, 0, "frame made for %zu joints, take has %zu",
                            frame->joint_count_, mr->jc);
    for (int added = 0;; added++) {
        rc = reader_get_record(mr, MOCAP_TAG_FRAME, &len);
        if (rc != RECORD_OK || mr->tag != MOCAP_TAG_ADDED)
            break;
        size_t at = mr->fc;
        if (added == RF_MAX_FACE_CHANNELS) /* each adds one at least: cannot be */
            rc = PARSE_ERROR(mr, "face channels records without a frame between");
        else
            rc = reader_added_record(mr, len, &at, 1);
        if (rc < 0)
            break;
    }
    if (rc == RECORD_OK) {
        Reflecta__Mocap__Frame *m = reflecta__mocap__frame__unpack(NULL, len, mr->buf);
        if (!m)
            rc = PARSE_ERROR(mr, "malformed frame record (%zu bytes)", len);
        else
            rc = reader_decode_frame(mr, m, frame);
        reflecta__mocap__frame__free_unpacked(m, NULL);
        if (rc == 0) {
            stats->bytes = mr->offset;
            return 1;
        }
    }
    mr->done = 1;
    if (rc == RECORD_TORN)
        stats->torn_tail = 1;
    mr->err = rc < 0 ? rc : 0;
    return mr->err;
}

static const rf_reader_ops mocap_reader_ops = {mocap_reader_next, mocap_reader_free, NULL};

int rf_mocap_reader_open(rf_reader *r, FILE *fp, const char *path)
{
    mocap_reader *mr = calloc(1, sizeof *mr);
    Reflecta__Mocap__Header *h = NULL;
    size_t len = 0;
    int err;

    if (!mr) {
        fclose(fp);
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    }
    mr->fp = fp;
    snprintf(mr->path, sizeof mr->path, "%s", path ? path : "");
    err = reader_get_record(mr, MOCAP_TAG_HEADER, &len);
    if (err == RECORD_END) {
        err = rf_error_set_offset(RF_ETRUNC, mr->path, 0, "empty file, no .mocap header");
        goto fail;
    }
    if (err == RECORD_TORN) {
        /* Where the file ends, not where the header starts (byte 0). */
        if (mr->torn_need)
            err = rf_error_set_offset(RF_ETRUNC, mr->path, (long long)mr->torn_at,
                                      "the .mocap header is torn: the file ends here, %llu bytes "
                                      "into a header record of %llu bytes",
                                      (unsigned long long)mr->torn_at,
                                      (unsigned long long)mr->torn_need);
        else
            err = rf_error_set_offset(RF_ETRUNC, mr->path, (long long)mr->torn_at,
                                      "the .mocap header is torn: the file ends here, inside the "
                                      "header record's tag and length");
        goto fail;
    }
    if (err < 0)
        goto fail;
    if (!(h = reflecta__mocap__header__unpack(NULL, len, mr->buf))) {
        err = PARSE_ERROR(mr, "malformed header record (%zu bytes)", len);
        goto fail;
    }
    err = reader_take_header(mr, h, &r->meta);
    reflecta__mocap__header__free_unpacked(h, NULL);
    if (err < 0 || (err = rf__mocap_coder_init(&mr->coder, mr->jc)) < 0)
        goto fail;
    mr->meta = &r->meta;
    reader_look_ahead(mr);
    r->stats.bytes = mr->offset;
    r->ops = &mocap_reader_ops;
    r->impl = mr;
    return 0;
fail:
    mocap_reader_free(mr);
    return err;
}
