/*
 * ntu.c - NTU RGB+D .skeleton reader (REFERENCE 2.1).
 *
 * The file is one stream of whitespace-separated tokens (CRLF or LF):
 *
 *   framecount
 *   per frame:  bodycount (0..6)
 *   per body:   bodyID clipedEdges handLeftConfidence handLeftState
 *               handRightConfidence handRightState isRestricted leanX leanY
 *               trackingState jointCount (25)
 *   per joint:  x y z depthX depthY colorX colorY
 *               orientationW orientationX orientationY orientationZ trackingState
 *
 * Tokens are read straight from the FILE through a small buffer, so memory
 * stays constant whatever the file's length and whatever framecount claims;
 * framecount sizes nothing, it only says where the stream must end. Every
 * token is checked (integers, ranges, finite decimals) and an error names
 * the line and column of the offending token, or of the end of the last
 * token when the file stops early.
 */
#include <stdlib.h>
#include <string.h>

#include "io_impl.h"
#include "textin.h"
#include "reflecta/sys/error.h"

#define NTU_FPS          30
#define NTU_TOKEN_MAX    96
#define NTU_JOINT_FIELDS 12
/* Frame indices past this would overflow the microsecond timestamps. */
#define NTU_MAX_FRAMES 100000000000000ull

typedef struct {
    textin in;
    char tok[NTU_TOKEN_MAX + 1];
    size_t tok_len;
    long tok_line, tok_col; /* where the current token starts */
    long end_line, end_col; /* just past the last token: where end-of-file errors point */
    int in_frames;          /* framecount read: messages name the frame */
    uint64_t frame_count;   /* announced */
    uint64_t frame;         /* frames completely read */
} ntu_reader;

/* ---- tokenizer ---- */

static int ntu_is_space(int c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

/* Reads the next token into r->tok. 1 token, 0 end of file, <0 error. */
static int ntu_token(ntu_reader *r)
{
    textin *in = &r->in;
    int c;
    while ((c = textin_peek(in)) != EOF && ntu_is_space(c))
        textin_advance(in, c);
    if (c == EOF) {
        if (ferror(in->fp))
            return rf_error_set(RF_EIO, in->path, in->line, in->col, "read error");
        return 0;
    }
    r->tok_line = in->line;
    r->tok_col = in->col;
    r->tok_len = 0;
    while (c != EOF && !ntu_is_space(c)) {
        if (r->tok_len == NTU_TOKEN_MAX)
            return rf_error_set(RF_EPARSE, in->path, r->tok_line, r->tok_col,
                                "token longer than %d bytes", NTU_TOKEN_MAX);
        r->tok[r->tok_len++] = (char)c;
        textin_advance(in, c);
        c = textin_peek(in);
    }
    r->tok[r->tok_len] = '\0';
    r->end_line = in->line;
    r->end_col = in->col;
    return 1;
}

/* The current token, printable (garbage bytes as \xNN), shortened. */
static const char *ntu_token_shown(const ntu_reader *r, char *out, size_t size)
{
    return rf__textin_shown(r->tok, r->tok_len, out, size);
}

/* ---- fields ---- */

/* What is being read, for messages: a field of the file header, of a
 * frame, of a body or of a joint. */
typedef struct {
    const char *field;
    int body;  /* 0-based, -1 when not inside a body */
    int joint; /* JointType, -1 when not inside a joint */
} ntu_what;

static void ntu_describe(const ntu_reader *r, ntu_what w, char *out, size_t size)
{
    unsigned long long frame = (unsigned long long)r->frame + 1;
    if (w.joint >= 0)
        snprintf(out, size, "%s of joint %s (%d), body %d, frame %llu", w.field,
                 rf_kinect_joint_name(w.joint), w.joint, w.body + 1, frame);
    else if (w.body >= 0)
        snprintf(out, size, "%s of body %d, frame %llu", w.field, w.body + 1, frame);
    else if (r->in_frames)
        snprintf(out, size, "%s of frame %llu", w.field, frame);
    else
        snprintf(out, size, "%s", w.field);
}

/* The file ended where w was expected. */
static int ntu_eof_error(const ntu_reader *r, ntu_what w)
{
    char what[160];
    if (!r->in_frames)
        return rf_error_set(RF_ETRUNC, r->in.path, r->end_line, r->end_col,
                            "empty file: expected framecount");
    if (w.body < 0)
        return rf_error_set(RF_ETRUNC, r->in.path, r->end_line, r->end_col,
                            "file ends at frame %llu of %llu announced",
                            (unsigned long long)r->frame, (unsigned long long)r->frame_count);
    ntu_describe(r, w, what, sizeof what);
    return rf_error_set(RF_ETRUNC, r->in.path, r->end_line, r->end_col,
                        "file ends inside frame %llu of %llu announced: expected %s",
                        (unsigned long long)r->frame + 1, (unsigned long long)r->frame_count, what);
}

/* Reads a token that must be there. */
static int ntu_need(ntu_reader *r, ntu_what w)
{
    int rc = ntu_token(r);
    if (rc == 0)
        return ntu_eof_error(r, w);
    return rc < 0 ? rc : 0;
}

/* Reads an unsigned decimal integer in 0..max. */
static int ntu_uint(ntu_reader *r, ntu_what w, uint64_t max, uint64_t *out)
{
    char what[160], shown[160];
    uint64_t v = 0;
    int err, overflow = 0;
    if ((err = ntu_need(r, w)) < 0)
        return err;
    for (size_t i = 0; i < r->tok_len; i++) {
        char c = r->tok[i];
        if (c < '0' || c > '9') {
            ntu_describe(r, w, what, sizeof what);
            return rf_error_set(RF_EPARSE, r->in.path, r->tok_line, r->tok_col,
                                "expected an integer for %s, found '%s'", what,
                                ntu_token_shown(r, shown, sizeof shown));
        }
        unsigned d = (unsigned)(c - '0');
        if (v > (UINT64_MAX - d) / 10)
            overflow = 1;
        else
            v = v * 10 + d;
    }
    if (overflow || v > max) {
        ntu_describe(r, w, what, sizeof what);
        return rf_error_set(RF_EPARSE, r->in.path, r->tok_line, r->tok_col,
                            "%s is %s, expected 0..%llu", what,
                            ntu_token_shown(r, shown, sizeof shown), (unsigned long long)max);
    }
    *out = v;
    return 0;
}

/* Reads a finite decimal number that fits a float. */
static int ntu_float(ntu_reader *r, ntu_what w, float *out)
{
    char what[160], shown[160];
    int err;
    if ((err = ntu_need(r, w)) < 0)
        return err;
    int kind = rf__textin_float(r->tok, r->tok_len, out);
    if (kind == TEXTIN_NUMBER)
        return 0;
    ntu_describe(r, w, what, sizeof what);
    ntu_token_shown(r, shown, sizeof shown);
    if (kind == TEXTIN_NOT_FINITE)
        return rf_error_set(RF_EPARSE, r->in.path, r->tok_line, r->tok_col,
                            "%s is '%s': NaN and infinity are not allowed", what, shown);
    if (kind == TEXTIN_OUT_OF_RANGE)
        return rf_error_set(RF_EPARSE, r->in.path, r->tok_line, r->tok_col,
                            "%s is '%s', outside the float range", what, shown);
    return rf_error_set(RF_EPARSE, r->in.path, r->tok_line, r->tok_col,
                        "expected a number for %s, found '%s'", what, shown);
}

/* ---- frames ---- */

/* The joint fields in file order; the last one is an integer. */
static const char *const ntu_joint_fields[NTU_JOINT_FIELDS] = {"x",
                                                               "y",
                                                               "z",
                                                               "depthX",
                                                               "depthY",
                                                               "colorX",
                                                               "colorY",
                                                               "orientationW",
                                                               "orientationX",
                                                               "orientationY",
                                                               "orientationZ",
                                                               "trackingState"};

static int ntu_read_joint(ntu_reader *r, int b, int j, rf_joint *jt)
{
    float v[NTU_JOINT_FIELDS - 1];
    uint64_t state;
    int err;
    for (int k = 0; k < NTU_JOINT_FIELDS - 1; k++) {
        ntu_what w = {ntu_joint_fields[k], b, j};
        if ((err = ntu_float(r, w, &v[k])) < 0)
            return err;
    }
    ntu_what ws = {ntu_joint_fields[NTU_JOINT_FIELDS - 1], b, j};
    if ((err = ntu_uint(r, ws, RF_TRACK_TRACKED, &state)) < 0)
        return err;
    jt->pos = rf_vec3_make(v[0], v[1], v[2]);
    jt->state = (uint8_t)state;
    /* W first in the file. All four zero (the leaves) means no orientation. */
    if (v[7] != 0.0f || v[8] != 0.0f || v[9] != 0.0f || v[10] != 0.0f) {
        jt->rot = rf_quat_make(v[8], v[9], v[10], v[7]);
        jt->flags |= RF_JOINT_HAS_ROT;
    }
    return 0;
}

static int ntu_read_body(ntu_reader *r, rf_frame *frame, int b)
{
    static const struct {
        const char *field;
        uint64_t max;
    } ints[6] = {{"clipedEdges", 15},
                 {"handLeftConfidence", RF_CONF_HIGH},
                 {"handLeftState", RF_HAND_LASSO},
                 {"handRightConfidence", RF_CONF_HIGH},
                 {"handRightState", RF_HAND_LASSO},
                 {"isRestricted", 1}};
    uint64_t id, v[6], state, joints;
    float lean;
    int err;
    ntu_what wid = {"bodyID", b, -1};
    if ((err = ntu_uint(r, wid, UINT64_MAX, &id)) < 0)
        return err;
    for (int k = 0; k < 6; k++) {
        ntu_what w = {ints[k].field, b, -1};
        if ((err = ntu_uint(r, w, ints[k].max, &v[k])) < 0)
            return err;
    }
    ntu_what wlx = {"leanX", b, -1}, wly = {"leanY", b, -1};
    if ((err = ntu_float(r, wlx, &lean)) < 0 || (err = ntu_float(r, wly, &lean)) < 0)
        return err;
    ntu_what wst = {"trackingState", b, -1};
    if ((err = ntu_uint(r, wst, RF_TRACK_TRACKED, &state)) < 0)
        return err;
    ntu_what wjc = {"jointCount", b, -1};
    if ((err = ntu_uint(r, wjc, UINT64_MAX, &joints)) < 0)
        return err;
    if (joints != RF_KJ_COUNT) {
        char shown[160];
        return rf_error_set(RF_EPARSE, r->in.path, r->tok_line, r->tok_col,
                            "jointCount of body %d, frame %llu is %s, expected %d", b + 1,
                            (unsigned long long)r->frame + 1,
                            ntu_token_shown(r, shown, sizeof shown), RF_KJ_COUNT);
    }
    rf_body *body = rf_frame_add_body(frame, id);
    if (!body)
        return rf_error_set(RF_EINVAL, r->in.path, 0, 0, "frame has no room for body %d", b + 1);
    body->hand_conf[RF_LEFT] = (uint8_t)v[1];
    body->hand_state[RF_LEFT] = (uint8_t)v[2];
    body->hand_conf[RF_RIGHT] = (uint8_t)v[3];
    body->hand_state[RF_RIGHT] = (uint8_t)v[4];
    body->state = (uint8_t)state;
    for (int j = 0; j < RF_KJ_COUNT; j++)
        if ((err = ntu_read_joint(r, b, j, &body->joints[j])) < 0)
            return err;
    return 0;
}

static int ntu_read_frame(void *impl, rf_frame *frame, rf_reader_stats *stats)
{
    ntu_reader *r = impl;
    uint64_t bodies;
    int err;
    (void)stats;
    if (r->frame == r->frame_count) {
        char shown[160];
        if ((err = ntu_token(r)) <= 0)
            return err;
        return rf_error_set(RF_EPARSE, r->in.path, r->tok_line, r->tok_col,
                            "unexpected '%s' after the last of %llu announced frames",
                            ntu_token_shown(r, shown, sizeof shown),
                            (unsigned long long)r->frame_count);
    }
    if (frame->joint_count_ < RF_KJ_COUNT)
        return rf_error_set(RF_EINVAL, r->in.path, 0, 0,
                            "frame prepared for %zu joints, the file has %d", frame->joint_count_,
                            RF_KJ_COUNT);
    ntu_what w = {"bodycount", -1, -1};
    if ((err = ntu_uint(r, w, RF_MAX_BODIES, &bodies)) < 0)
        return err;
    for (int b = 0; b < (int)bodies; b++)
        if ((err = ntu_read_body(r, frame, b)) < 0)
            return err;
    /* round(i * 1e6 / 30) microseconds, in integers. */
    frame->t_us = (int64_t)((r->frame * 100000u + 1u) / 3u);
    frame->flags |= RF_FRAME_BODY;
    r->frame++;
    return 1;
}

static int ntu_next(void *impl, rf_frame *frame, rf_reader_stats *stats)
{
    ntu_reader *r = impl;
    return rf__textin_next(&r->in, ntu_read_frame, r, frame, stats);
}

static void ntu_free(void *impl)
{
    ntu_reader *r = impl;
    if (!r)
        return;
    rf__textin_dispose(&r->in);
    free(r);
}

static const rf_reader_ops ntu_ops = {ntu_next, ntu_free, NULL};

int rf_ntu_reader_open(rf_reader *r, FILE *fp, const char *path)
{
    int err;
    if (!path)
        path = "";
    ntu_reader *n = calloc(1, sizeof *n);
    if (!n) {
        fclose(fp);
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    }
    n->end_line = n->end_col = 1;
    if ((err = rf__textin_init(&n->in, fp, path)) < 0)
        goto done;
    ntu_what w = {"framecount", -1, -1};
    if ((err = ntu_uint(n, w, UINT64_MAX, &n->frame_count)) < 0)
        goto done;
    if (n->frame_count > NTU_MAX_FRAMES) {
        err = rf_error_set(RF_EPARSE, path, n->tok_line, n->tok_col,
                           "framecount %llu is beyond any recording (at most %llu)",
                           (unsigned long long)n->frame_count, NTU_MAX_FRAMES);
        goto done;
    }
    n->in_frames = 1;

    const char *base = strrchr(path, '/');
    rf_take_meta_init_kinect(&r->meta);
    snprintf(r->meta.source, sizeof r->meta.source, "NTU RGB+D skeleton %s",
             base ? base + 1 : path);
    r->meta.nominal_fps = (float)NTU_FPS;
    r->stats.bytes = n->in.offset;
    r->ops = &ntu_ops;
    r->impl = n;
    return 0;
done:
    ntu_free(n);
    return err;
}
