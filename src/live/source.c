/*
 * source.c - the source interface, spec dispatch, and the two clock-driven
 * sources: synthetic (a deterministic moving figure) and replay (a take
 * file at its own pace).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/kinect.h"
#include "reflecta/source.h"
#include "reflecta/sys/error.h"
#include "reflecta/sys/source.h"

struct rf_source {
    const rf_source_ops *ops;
    void *impl;
    rf_take_meta meta;
    char spec[512];
};

int rf_source_create(rf_source **out, const rf_source_ops *ops, void *impl,
                     const rf_take_meta *meta, const char *spec)
{
    rf_source *s = calloc(1, sizeof *s);
    if (!s) {
        ops->free(impl);
        return rf_error_set(RF_ENOMEM, spec, 0, 0, "out of memory");
    }
    s->ops = ops;
    s->impl = impl;
    s->meta = *meta;
    snprintf(s->spec, sizeof s->spec, "%s", spec ? spec : "");
    *out = s;
    return 0;
}

const rf_take_meta *rf_source_meta(const rf_source *src)
{
    return &src->meta;
}

int rf_source_add_face_channel(rf_source *src, const char *name)
{
    rf_take_meta *m = &src->meta;
    size_t len = name ? strlen(name) : 0;
    if (m->face_set != RF_FACE_CUSTOM && m->face_set != RF_FACE_MIXED)
        return rf_error_set(RF_EINVAL, src->spec, 0, 0, "face set %u does not grow",
                            (unsigned)m->face_set);
    if (len == 0 || len >= sizeof m->face_channel_names[0])
        return rf_error_set(RF_EINVAL, src->spec, 0, 0,
                            "face channel name empty or over %zu characters",
                            sizeof m->face_channel_names[0] - 1);
    for (size_t i = 0; i < m->face_channel_count; i++)
        if (strcmp(m->face_channel_names[i], name) == 0)
            return rf_error_set(RF_EINVAL, src->spec, 0, 0, "face channel %zu is already \"%s\"", i,
                                name);
    if (m->face_channel_count >= RF_MAX_FACE_CHANNELS)
        return rf_error_set(RF_ERANGE, src->spec, 0, 0, "already %d face channels",
                            RF_MAX_FACE_CHANNELS);
    memcpy(m->face_channel_names[m->face_channel_count], name, len + 1);
    return (int)m->face_channel_count++;
}

const char *rf_source_spec(const rf_source *src)
{
    return src->spec;
}

const char *rf_source_name(const rf_source *src)
{
    return src->ops->name;
}

int rf_source_fd(const rf_source *src)
{
    return src->ops->fd ? src->ops->fd(src->impl) : -1;
}

int64_t rf_source_due_ns(const rf_source *src)
{
    return src->ops->due_ns ? src->ops->due_ns(src->impl) : -1;
}

int rf_source_poll(rf_source *src, rf_frame *frame, int64_t now_ns)
{
    return src->ops->poll(src->impl, frame, now_ns);
}

int rf_source_play(rf_source *src, rf_play_op op, int64_t t_us, int64_t now_ns,
                   rf_play_state *state)
{
    if (!src->ops->play)
        return rf_error_set(RF_EUNSUP, src->spec, 0, 0,
                            "a %s source cannot pause or seek (a replay can)", src->ops->name);
    rf_play_state st;
    return src->ops->play(src->impl, op, t_us, now_ns, state ? state : &st);
}

void rf_source_note(const rf_source *src, char *buf, size_t size)
{
    if (size)
        buf[0] = 0;
    if (size && src->ops->note)
        src->ops->note(src->impl, buf, size);
}

void rf_source_counts(const rf_source *src, uint64_t *accepted, uint64_t *rejected)
{
    *accepted = *rejected = 0;
    if (src->ops->counts)
        src->ops->counts(src->impl, accepted, rejected);
}

void rf_source_free(rf_source *src)
{
    if (!src)
        return;
    src->ops->free(src->impl);
    free(src);
}

int rf_source_parse_host_port(const char *spec, char *host, size_t host_size, int *port)
{
    const char *colon = strrchr(spec, ':');
    const char *p = colon ? colon + 1 : spec;
    char *end;
    long v = strtol(p, &end, 10);
    if (!*p || *end || v < 1 || v > 65535)
        return rf_error_set(RF_EINVAL, spec, 0, 0, "expected [HOST:]PORT with a port 1..65535");
    if (colon) {
        size_t n = (size_t)(colon - spec);
        if (n == 0 || n >= host_size)
            return rf_error_set(RF_EINVAL, spec, 0, 0, "bad host");
        memcpy(host, spec, n);
        host[n] = 0;
    } else {
        snprintf(host, host_size, "127.0.0.1");
    }
    *port = (int)v;
    return 0;
}

/* Splits "key=value" options after a comma; calls fn for each. */
typedef int (*option_fn)(void *ctx, const char *key, const char *value);

static int parse_options(const char *opts, void *ctx, option_fn fn, const char *spec)
{
    char buf[512];
    if (!opts || !*opts)
        return 0;
    if (strlen(opts) >= sizeof buf)
        return rf_error_set(RF_EINVAL, spec, 0, 0, "options too long");
    snprintf(buf, sizeof buf, "%s", opts);
    for (char *tok = buf, *next; tok; tok = next) {
        next = strchr(tok, ',');
        if (next)
            *next++ = 0;
        if (!*tok)
            continue;
        char *eq = strchr(tok, '=');
        if (eq)
            *eq++ = 0;
        int err = fn(ctx, tok, eq ? eq : "");
        if (err < 0)
            return err;
    }
    return 0;
}

static int parse_double(const char *s, double lo, double hi, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (!*s || *end || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

/* ================================================================
 * synthetic
 * ================================================================ */

typedef struct {
    int bodies;
    double fps;
    uint64_t seed;
    double noise;
    int face;
    int64_t start_ns;
    uint64_t n;       /* next frame index */
    uint64_t skipped; /* frames skipped after a stall of the caller */
    uint64_t rng;
} synth;

/* Rest offsets from the parent, body frame (the performer faces -Z, the
 * sensor; their left is -X as in Kinect camera space). */
static const float synth_offsets[RF_KJ_COUNT][3] = {
    {0, 0, 0},               /* SpineBase */
    {0, 0.30f, 0},           /* SpineMid */
    {0, 0.08f, 0},           /* Neck */
    {0, 0.14f, 0},           /* Head */
    {-0.17f, -0.05f, 0},     /* ShoulderLeft */
    {-0.06f, -0.25f, 0},     /* ElbowLeft */
    {0, -0.24f, 0},          /* WristLeft */
    {0, -0.07f, 0},          /* HandLeft */
    {0.17f, -0.05f, 0},      /* ShoulderRight */
    {0.06f, -0.25f, 0},      /* ElbowRight */
    {0, -0.24f, 0},          /* WristRight */
    {0, -0.07f, 0},          /* HandRight */
    {-0.08f, -0.05f, 0},     /* HipLeft */
    {0, -0.40f, 0},          /* KneeLeft */
    {0, -0.38f, 0},          /* AnkleLeft */
    {0, -0.06f, -0.10f},     /* FootLeft */
    {0.08f, -0.05f, 0},      /* HipRight */
    {0, -0.40f, 0},          /* KneeRight */
    {0, -0.38f, 0},          /* AnkleRight */
    {0, -0.06f, -0.10f},     /* FootRight */
    {0, 0.22f, 0},           /* SpineShoulder */
    {0, -0.08f, 0},          /* HandTipLeft */
    {0.03f, -0.05f, -0.02f}, /* ThumbLeft */
    {0, -0.08f, 0},          /* HandTipRight */
    {-0.03f, -0.05f, -0.02f} /* ThumbRight */
};

/* Kinect order with every parent first (SpineShoulder, 20, before 2/4/8). */
static const int synth_order[RF_KJ_COUNT] = {0,  1,  20, 2,  3,  4,  5,  6,  7,  21, 22, 8, 9,
                                             10, 11, 23, 24, 12, 13, 14, 15, 16, 17, 18, 19};

static uint64_t synth_next(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double synth_uniform(uint64_t *state)
{
    return ((double)(synth_next(state) >> 11) + 0.5) / 9007199254740992.0;
}

static float synth_gauss(uint64_t *state, double sigma)
{
    double u1 = synth_uniform(state), u2 = synth_uniform(state);
    return (float)(sigma * sqrt(-2.0 * log(u1)) * cos(2.0 * RF_PI * u2));
}

static rf_quat axis_angle(float x, float y, float z, double angle)
{
    return rf_quat_from_axis_angle(rf_vec3_make(x, y, z), (float)angle);
}

/* The local rotation of the bone ending at joint j at time t (seconds). */
static rf_quat synth_local(int j, double t)
{
    const double w = 2.0 * RF_PI;
    switch (j) {
    case RF_KJ_SPINE_MID:
        return axis_angle(1, 0, 0, 0.05 * sin(w * 0.25 * t));
    case RF_KJ_NECK:
        return axis_angle(0, 1, 0, 0.25 * sin(w * 0.15 * t));
    case RF_KJ_HEAD:
        return axis_angle(1, 0, 0, 0.12 * sin(w * 0.4 * t));
    case RF_KJ_ELBOW_LEFT: /* the left upper arm: raised sideways */
        return axis_angle(0, 0, 1, -(1.3 + 0.3 * sin(w * 0.2 * t)));
    case RF_KJ_WRIST_LEFT: /* the left forearm: waving */
        return axis_angle(0, 0, 1, -(0.9 + 0.7 * sin(w * 1.0 * t)));
    case RF_KJ_HAND_LEFT:
        return axis_angle(1, 0, 0, 0.3 * sin(w * 1.0 * t + 1.0));
    case RF_KJ_ELBOW_RIGHT:
        return axis_angle(1, 0, 0, 0.25 * sin(w * 0.5 * t));
    case RF_KJ_WRIST_RIGHT:
        return axis_angle(1, 0, 0, -0.4 - 0.3 * sin(w * 0.5 * t));
    case RF_KJ_KNEE_LEFT:
        return axis_angle(1, 0, 0, 0.12 * sin(w * 0.5 * t));
    case RF_KJ_ANKLE_LEFT:
        return axis_angle(1, 0, 0, -0.1 - 0.1 * sin(w * 0.5 * t));
    case RF_KJ_KNEE_RIGHT:
        return axis_angle(1, 0, 0, -0.12 * sin(w * 0.5 * t));
    case RF_KJ_ANKLE_RIGHT:
        return axis_angle(1, 0, 0, -0.1 + 0.1 * sin(w * 0.5 * t));
    default:
        return rf_quat_identity();
    }
}

static void synth_body(synth *s, rf_body *b, int index, double t, uint64_t *rng)
{
    const double w = 2.0 * RF_PI;
    double bt = t + 0.7 * index; /* each body on its own phase */
    rf_quat world[RF_KJ_COUNT];
    rf_vec3 pos[RF_KJ_COUNT];
    float x0 = (float)(((double)index - (s->bodies - 1) / 2.0) * 0.8);
    world[0] = axis_angle(0, 1, 0, 0.15 * sin(w * 0.1 * bt));
    pos[0] =
        rf_vec3_make(x0 + (float)(0.05 * sin(w * 0.07 * bt)),
                     -0.35f + (float)(0.02 * sin(w * 1.0 * bt)), 2.5f + 0.3f * (float)(index % 2));
    for (int k = 1; k < RF_KJ_COUNT; k++) {
        int j = synth_order[k], p = rf_kinect_joint_parent(j);
        const float *o = synth_offsets[j];
        world[j] = rf_quat_mul(world[p], synth_local(j, bt));
        pos[j] = rf_vec3_add(pos[p], rf_quat_rotate(world[j], rf_vec3_make(o[0], o[1], o[2])));
    }
    b->state = RF_TRACK_TRACKED;
    b->hand_state[RF_LEFT] = sin(w * 0.25 * bt) > 0 ? RF_HAND_OPEN : RF_HAND_CLOSED;
    b->hand_state[RF_RIGHT] = sin(w * 0.1 * bt) > 0 ? RF_HAND_LASSO : RF_HAND_OPEN;
    b->hand_conf[RF_LEFT] = b->hand_conf[RF_RIGHT] = RF_CONF_HIGH;
    /* Every ~3 s the right hand tip is lost for a few frames (occlusion). */
    long cycle = (long)(bt * s->fps) % 97;
    for (int j = 0; j < RF_KJ_COUNT; j++) {
        rf_joint *jt = &b->joints[j];
        int hand = j == RF_KJ_HAND_LEFT || j == RF_KJ_HAND_RIGHT || j >= RF_KJ_HAND_TIP_LEFT;
        int lost = j == RF_KJ_HAND_TIP_RIGHT && cycle < 5;
        double sigma = s->noise * (hand ? 2.0 : 1.0) * (lost ? 4.0 : 1.0);
        jt->pos = rf_vec3_add(pos[j], rf_vec3_make(synth_gauss(rng, sigma), synth_gauss(rng, sigma),
                                                   synth_gauss(rng, sigma)));
        jt->state = lost ? RF_TRACK_INFERRED : RF_TRACK_TRACKED;
        jt->flags = 0;
        if (!rf_kinect_joint_is_leaf(j)) {
            /* Kinect puts a bone's orientation on its end joint, +Y along the bone. */
            const float *o = synth_offsets[j];
            rf_quat rest = j == RF_KJ_SPINE_BASE ? rf_quat_identity()
                                                 : rf_quat_from_to(rf_vec3_make(0, 1, 0),
                                                                   rf_vec3_make(o[0], o[1], o[2]));
            rf_quat jitter = rf_quat_from_axis_angle(
                rf_vec3_make(synth_gauss(rng, 1), synth_gauss(rng, 1), synth_gauss(rng, 1)),
                synth_gauss(rng, s->noise * 4.0));
            jt->rot = rf_quat_normalize(rf_quat_mul(jitter, rf_quat_mul(world[j], rest)));
            jt->flags = RF_JOINT_HAS_ROT;
        }
    }
}

static void synth_face(rf_frame *f, const rf_body *b, double t)
{
    const double w = 2.0 * RF_PI;
    float *wt = f->face.weights;
    f->flags |= RF_FRAME_FACE;
    f->face.t_us = f->t_us;
    f->face.has_head = 1;
    f->face.head_pos = b->joints[RF_KJ_HEAD].pos;
    f->face.head_rot = rf_quat_mul(axis_angle(0, 1, 0, 0.25 * sin(w * 0.15 * t)),
                                   axis_angle(1, 0, 0, 0.12 * sin(w * 0.4 * t)));
    f->face.quality = 0.9f;
    memset(wt, 0, sizeof f->face.weights);
    double blink = fmod(t, 3.0) < 0.15 ? 0.9 : 0.05;
    wt[RF_KF_JAW_OPEN] = (float)(0.2 + 0.18 * sin(w * 0.8 * t));
    wt[RF_KF_LIP_PUCKER] = (float)(0.2 + 0.2 * sin(w * 0.3 * t));
    wt[RF_KF_JAW_SLIDE_RIGHT] = (float)(0.15 * sin(w * 0.2 * t));
    wt[RF_KF_LIP_STRETCHER_RIGHT] = (float)(0.1 + 0.1 * sin(w * 0.35 * t));
    wt[RF_KF_LIP_STRETCHER_LEFT] = (float)(0.1 + 0.1 * sin(w * 0.35 * t + 0.5));
    wt[RF_KF_LIP_CORNER_PULLER_LEFT] = (float)(0.45 + 0.45 * sin(w * 0.1 * t));
    wt[RF_KF_LIP_CORNER_PULLER_RIGHT] = (float)(0.45 + 0.45 * sin(w * 0.1 * t + 0.3));
    wt[RF_KF_LIP_CORNER_DEPRESSOR_LEFT] = (float)(0.1 + 0.1 * cos(w * 0.1 * t));
    wt[RF_KF_LIP_CORNER_DEPRESSOR_RIGHT] = (float)(0.1 + 0.1 * cos(w * 0.1 * t + 0.3));
    wt[RF_KF_LEFT_CHEEK_PUFF] = (float)(0.05 + 0.05 * sin(w * 0.05 * t));
    wt[RF_KF_RIGHT_CHEEK_PUFF] = (float)(0.05 + 0.05 * sin(w * 0.05 * t));
    wt[RF_KF_LEFT_EYE_CLOSED] = (float)blink;
    wt[RF_KF_RIGHT_EYE_CLOSED] = (float)blink;
    wt[RF_KF_RIGHT_EYEBROW_LOWERER] = (float)(0.4 * sin(w * 0.12 * t));
    wt[RF_KF_LEFT_EYEBROW_LOWERER] = (float)(0.4 * sin(w * 0.12 * t + 0.2));
    wt[RF_KF_LOWERLIP_DEPRESSOR_LEFT] = (float)(0.2 + 0.2 * sin(w * 0.6 * t));
    wt[RF_KF_LOWERLIP_DEPRESSOR_RIGHT] = (float)(0.2 + 0.2 * sin(w * 0.6 * t + 0.2));
}

static int64_t synth_due(void *impl)
{
    synth *s = impl;
    return s->start_ns + (int64_t)llround((double)s->n * 1e9 / s->fps);
}

static int synth_poll(void *impl, rf_frame *frame, int64_t now_ns)
{
    synth *s = impl;
    if (s->start_ns == 0) {
        s->start_ns = now_ns; /* the clock starts with the first poll */
        s->n = 0;
    }
    int64_t due = synth_due(s);
    if (now_ns < due)
        return 0;
    if (now_ns - due > 1000000000) {
        /* The caller stalled for over a second: a sensor drops those frames. */
        uint64_t behind = (uint64_t)((double)(now_ns - s->start_ns) * s->fps / 1e9);
        s->skipped += behind - s->n;
        s->n = behind;
    }
    double t = (double)s->n / s->fps;
    rf_frame_clear(frame);
    frame->t_us = (int64_t)llround(t * 1e6);
    frame->flags = RF_FRAME_BODY;
    /* Noise is a function of the frame index: the stream is reproducible. */
    uint64_t rng = s->seed * 0x100000001B3ull + s->n;
    for (int i = 0; i < s->bodies; i++) {
        rf_body *b = rf_frame_add_body(frame, 72057594037927936ull + 1000u + (uint64_t)i);
        if (b)
            synth_body(s, b, i, t, &rng);
    }
    if (s->face && frame->body_count > 0)
        synth_face(frame, &frame->bodies[0], t);
    s->n++;
    return 1;
}

static void synth_counts(void *impl, uint64_t *accepted, uint64_t *rejected)
{
    synth *s = impl;
    *accepted = s->n;
    *rejected = s->skipped;
}

static void synth_free(void *impl)
{
    free(impl);
}

static const rf_source_ops synth_ops = {"synthetic",  NULL,       synth_due, synth_poll,
                                        synth_counts, synth_free, NULL,      NULL};

static int synth_option(void *ctx, const char *key, const char *value)
{
    synth *s = ctx;
    double v;
    if (strcmp(key, "bodies") == 0 && parse_double(value, 1, RF_MAX_BODIES, &v) == 0)
        s->bodies = (int)v;
    else if (strcmp(key, "fps") == 0 && parse_double(value, 1, 1000, &v) == 0)
        s->fps = v;
    else if (strcmp(key, "seed") == 0 && parse_double(value, 0, 4294967295.0, &v) == 0)
        s->seed = (uint64_t)v;
    else if (strcmp(key, "noise") == 0 && parse_double(value, 0, 1, &v) == 0)
        s->noise = v;
    else if (strcmp(key, "face") == 0 && parse_double(value, 0, 1, &v) == 0)
        s->face = (int)v;
    else
        return rf_error_set(RF_EINVAL, "synthetic", 0, 0,
                            "bad option '%s=%s' (bodies=1..6, fps=, seed=, noise=, face=0|1)", key,
                            value);
    return 0;
}

static int synth_open(rf_source **out, const char *opts, const char *spec)
{
    synth *s = calloc(1, sizeof *s);
    int err;
    if (!s)
        return rf_error_set(RF_ENOMEM, spec, 0, 0, "out of memory");
    s->bodies = 1;
    s->fps = 30;
    s->seed = 1;
    s->noise = 0.002;
    s->face = 1;
    if ((err = parse_options(opts, s, synth_option, spec)) < 0) {
        free(s);
        return err;
    }
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    if (s->face)
        rf_take_meta_set_face(&meta, RF_FACE_KINECT17);
    meta.nominal_fps = (float)s->fps;
    snprintf(meta.source, sizeof meta.source, "synthetic bodies=%d fps=%g seed=%llu", s->bodies,
             s->fps, (unsigned long long)s->seed);
    return rf_source_create(out, &synth_ops, s, &meta, spec);
}

/* ================================================================
 * replay
 * ================================================================ */

typedef struct {
    char path[4096];
    rf_reader *reader;
    rf_frame next; /* the frame read ahead */
    int have_next;
    double speed; /* 0: as fast as possible */
    int loop;
    int64_t start_ns;  /* monotonic time of the first frame (or of a resume, a seek) */
    int64_t pace_us;   /* t_us of the frame due at start_ns */
    int64_t first_us;  /* t_us of the file's first frame */
    int64_t offset_us; /* added to t_us after each loop */
    int64_t last_us;
    uint64_t frames;
    /* playback controls */
    int paused;
    int show_one;       /* paused after a seek: the frame sought goes out once */
    int64_t take_first; /* the file's first and last frame times */
    int64_t take_last;
} replay;

static int replay_read(replay *r)
{
    int rc = rf_reader_next(r->reader, &r->next);
    if (rc == 0 && r->loop && r->frames > 0) {
        /* Start over, continuing the timeline one nominal period later. */
        rf_reader *again = NULL;
        if (rf_reader_open(&again, r->path, rf_reader_format(r->reader)) < 0)
            return -1;
        rf_reader_free(r->reader);
        r->reader = again;
        float fps = rf_reader_meta(again)->nominal_fps;
        r->offset_us = r->last_us + (int64_t)(fps > 0 ? 1e6 / fps : 33333) - r->first_us;
        rc = rf_reader_next(r->reader, &r->next);
        if (rc > 0)
            r->next.t_us += r->offset_us;
    } else if (rc > 0) {
        r->next.t_us += r->offset_us;
    }
    r->have_next = rc > 0;
    return rc;
}

static int64_t replay_due(void *impl)
{
    replay *r = impl;
    if (!r->have_next || (r->paused && !r->show_one))
        return -1;
    if (r->start_ns == 0 || r->speed <= 0 || r->show_one)
        return 0;
    return r->start_ns + (int64_t)((double)(r->next.t_us - r->pace_us) * 1000.0 / r->speed);
}

static int replay_poll(void *impl, rf_frame *frame, int64_t now_ns)
{
    replay *r = impl;
    if (!r->have_next)
        return RF_ECLOSED;
    if (r->start_ns == 0) {
        r->start_ns = now_ns;
        r->first_us = r->pace_us = r->next.t_us;
    }
    if ((r->paused && !r->show_one) || now_ns < replay_due(r))
        return 0;
    r->show_one = 0;
    rf_frame_copy(frame, &r->next);
    r->last_us = frame->t_us;
    r->frames++;
    /* A read error ends the stream after this frame (have_next is 0). */
    (void)replay_read(r);
    return 1;
}

static void replay_counts(void *impl, uint64_t *accepted, uint64_t *rejected)
{
    replay *r = impl;
    *accepted = r->frames;
    *rejected = 0;
}

static void replay_free(void *impl)
{
    replay *r = impl;
    rf_frame_dispose(&r->next);
    rf_reader_free(r->reader);
    free(r);
}

/* The first frame at or after t (the file's time), from the start again
 * when t is behind the next frame. The stream's time goes on forward (one
 * period after the last frame sent, as across a loop): the filters and a
 * recording see time only go forward. 0 or <0 (the stream ends). */
static int replay_seek(replay *r, int64_t t)
{
    if (t < r->take_first)
        t = r->take_first;
    if (t > r->take_last)
        t = r->take_last;
    if (!r->have_next || t < r->next.t_us - r->offset_us) {
        rf_reader *again = NULL;
        if (rf_reader_open(&again, r->path, rf_reader_format(r->reader)) < 0)
            return -1;
        rf_reader_free(r->reader);
        r->reader = again;
        r->have_next = 0;
        int rc = rf_reader_next(r->reader, &r->next);
        if (rc <= 0)
            return rc < 0 ? rc : -1;
        r->next.t_us += r->offset_us;
        r->have_next = 1;
    }
    /* The file's last frame is at take_last >= t: the loop stops on it. */
    while (r->have_next && r->next.t_us - r->offset_us < t)
        if (replay_read(r) < 0)
            return -1;
    if (r->frames > 0) {
        float fps = rf_reader_meta(r->reader)->nominal_fps;
        int64_t file_t = r->next.t_us - r->offset_us;
        r->offset_us = r->last_us + (int64_t)(fps > 0 ? 1e6 / fps : 33333) - file_t;
        r->next.t_us = file_t + r->offset_us;
    }
    return 0;
}

static int replay_play(void *impl, rf_play_op op, int64_t t_us, int64_t now_ns,
                       rf_play_state *state)
{
    replay *r = impl;
    int err = 0;
    switch (op) {
    case RF_PLAY_PAUSE:
        r->paused = 1;
        break;
    case RF_PLAY_RESUME:
        r->paused = 0;
        r->show_one = 0;
        break;
    case RF_PLAY_SEEK:
        if ((err = replay_seek(r, t_us)) < 0)
            err = rf_error_set(RF_EIO, r->path, 0, 0, "seek to %.3f s failed", (double)t_us / 1e6);
        r->show_one = r->paused;
        break;
    default:
        break;
    }
    if (op == RF_PLAY_RESUME || op == RF_PLAY_SEEK) {
        /* The next frame is due now; the pace goes on from it. */
        if (r->start_ns == 0)
            r->first_us = r->take_first;
        r->start_ns = now_ns > 0 ? now_ns : 1;
        r->pace_us = r->next.t_us;
    }
    state->paused = r->paused;
    state->t_us = r->have_next ? r->next.t_us - r->offset_us : r->take_last;
    state->stream_us = r->have_next ? r->next.t_us : r->last_us;
    state->start_us = r->take_first;
    state->duration_us = r->take_last - r->take_first;
    return err;
}

static const rf_source_ops replay_ops = {"replay",      NULL,        replay_due, replay_poll,
                                         replay_counts, replay_free, NULL,       replay_play};

static int replay_option(void *ctx, const char *key, const char *value)
{
    replay *r = ctx;
    double v;
    if (strcmp(key, "speed") == 0 && parse_double(value, 0, 1000, &v) == 0)
        r->speed = v;
    else if (strcmp(key, "loop") == 0)
        r->loop = 1;
    else
        return rf_error_set(RF_EINVAL, "replay", 0, 0, "bad option '%s' (speed=X, loop)", key);
    return 0;
}

/* The take's first and last frame times (for seeks and the play state):
 * one pass over the file, with a reader of its own. */
static int replay_span(replay *r)
{
    r->take_first = r->take_last = r->have_next ? r->next.t_us : 0;
    rf_reader *scan = NULL;
    int err = rf_reader_open(&scan, r->path, rf_reader_format(r->reader));
    if (err < 0)
        return err;
    rf_frame f;
    if ((err = rf_frame_init(&f, rf_reader_meta(scan)->joint_count)) < 0) {
        rf_reader_free(scan);
        return err;
    }
    while ((err = rf_reader_next(scan, &f)) > 0)
        if (f.t_us > r->take_last)
            r->take_last = f.t_us;
    rf_frame_dispose(&f);
    rf_reader_free(scan);
    return err < 0 ? err : 0;
}

static int replay_open(rf_source **out, const char *rest, const char *spec)
{
    replay *r = calloc(1, sizeof *r);
    int err;
    if (!r)
        return rf_error_set(RF_ENOMEM, spec, 0, 0, "out of memory");
    r->speed = 1;
    /* "FILE,opt,opt": a file whose name has a comma still works when whole. */
    const char *comma = strchr(rest, ',');
    FILE *probe = fopen(rest, "rb");
    if (probe) {
        fclose(probe);
        comma = NULL;
    }
    size_t n = comma ? (size_t)(comma - rest) : strlen(rest);
    if (n == 0 || n >= sizeof r->path) {
        free(r);
        return rf_error_set(RF_EINVAL, spec, 0, 0, "replay needs a file name");
    }
    memcpy(r->path, rest, n);
    r->path[n] = 0;
    if (comma && (err = parse_options(comma + 1, r, replay_option, spec)) < 0) {
        free(r);
        return err;
    }
    if ((err = rf_reader_open(&r->reader, r->path, RF_FMT_UNKNOWN)) < 0) {
        free(r);
        return err;
    }
    const rf_take_meta *meta = rf_reader_meta(r->reader);
    if ((err = rf_frame_init(&r->next, meta->joint_count)) < 0 || (err = replay_read(r)) < 0 ||
        (err = replay_span(r)) < 0) {
        replay_free(r);
        return err;
    }
    rf_take_meta m = *meta;
    return rf_source_create(out, &replay_ops, r, &m, spec);
}

/* ================================================================
 * dispatch
 * ================================================================ */

int rf_source_open(rf_source **out, const char *spec)
{
    if (!spec || !*spec)
        spec = "synthetic";
    if (strcmp(spec, "synthetic") == 0)
        return synth_open(out, NULL, spec);
    if (strncmp(spec, "synthetic:", 10) == 0)
        return synth_open(out, spec + 10, spec);
    if (strncmp(spec, "replay:", 7) == 0)
        return replay_open(out, spec + 7, spec);
    if (strncmp(spec, "kinect-osc:", 11) == 0)
        return rf_source_open_kinect_osc(out, spec + 11);
    if (strncmp(spec, "vmc:", 4) == 0)
        return rf_source_open_vmc(out, spec + 4);
    return rf_error_set(RF_EINVAL, spec, 0, 0,
                        "unknown source (synthetic, replay:FILE, kinect-osc:PORT, vmc:PORT)");
}
