/*
 * source_osc.c - the network sources: KinectV2-OSC (kinect-osc:PORT) and
 * VMC protocol input (vmc:PORT), both OSC over UDP.
 *
 * Datagrams are read from our own non-blocking socket (bound to loopback
 * unless a host is given), bundles are walked here with every length
 * checked, and each OSC message is parsed by liblo
 * (lo_message_deserialise) from an aligned copy. Neither protocol marks the
 * end of a frame, so a frame is complete when a value it already holds
 * comes again, when every body is whole (kinect-osc) or on
 * /VMC/Ext/Blend/Apply (vmc), or after 20 ms without a message (vmc:
 * 100 ms, as one frame may come in several bundles).
 * Anything malformed is counted and dropped.
 */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netdb.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include <lo/lo.h>
#include <lo/lo_lowlevel.h>

#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/kinect.h"
#include "reflecta/protocol.h"
#include "reflecta/source.h"
#include "reflecta/vmc_out.h"
#include "reflecta/sys/error.h"
#include "reflecta/sys/source.h"

#define OSC_IDLE_NS 20000000 /* a frame is flushed after 20 ms of silence */
#define VMC_IDLE_NS                                                                                \
    100000000              /* vmc: 100 ms, as a frame may come in several                          \
                            * bundles and ends at Apply or the next frame */
#define OSC_READY     8    /* completed frames waiting for poll */
#define OSC_MAX_DEPTH 4    /* nested bundles */
#define VMC_UNKNOWN   8    /* names not recorded, the first listed in the note */
#define VMC_CUSTOM    32   /* names no set has, kept as custom channels at most */
#define VMC_DISTINCT  3072 /* names not recorded, counted distinct up to this, */
#define VMC_HASHES    4096 /* in a table of hashes this big */

typedef struct osc_src osc_src;
typedef void (*osc_handler)(osc_src *s, const char *path, const char *types, lo_arg **argv,
                            int argc);

struct osc_src {
    int fd;
    int vmc; /* 0 kinect-osc, 1 vmc */
    osc_handler handle;
    size_t joints;
    rf_frame pending;
    int has_pending;
    uint64_t seen[RF_MAX_BODIES][2]; /* per body: bits of joints (and hands) already set */
    int64_t last_msg_ns;
    int64_t origin_ns;
    rf_frame ready[OSC_READY];
    int ready_head, ready_count;
    uint64_t accepted, rejected, dropped;
    /* vmc: the local pose being assembled (Unity frame) */
    rf_vec3 root_pos;
    rf_quat root_rot;
    int has_root;
    rf_vec3 local_pos[RF_HUMAN_BONES];
    rf_quat local_rot[RF_HUMAN_BONES];
    uint64_t bones_seen;
    float weights[RF_MAX_FACE_CHANNELS];
    int face_seen;
    double sender_t; /* /VMC/Ext/T of the frame being assembled, seconds */
    int has_sender_t;
    int anchored;      /* the sender's clock is tied to ours: */
    double anchor_s;   /* this sender time */
    int64_t anchor_us; /* was this frame time */
    int64_t last_t_us; /* the previous frame's time */
    /* Blend/Val names no set has: kept as custom channels (up to
     * VMC_CUSTOM, each a plain name), the rest counted, never stored
     * beyond fixed tables whatever the sender sends. */
    rf_source *src;                      /* ours, whose meta the kept names grow */
    size_t known_channels;               /* the channels the source opened with */
    uint64_t custom_count[VMC_CUSTOM];   /* values for each kept name */
    size_t custom;                       /* kept names */
    uint64_t dropped_values;             /* values of names not recorded */
    uint64_t dropped_names;              /* distinct such names (VMC_DISTINCT at most) */
    uint64_t dropped_why[3];             /* names: over the limit, too long, not plain */
    uint64_t dropped_hash[VMC_HASHES];   /* 64-bit hashes of those counted (0: free) */
    char unknown[VMC_UNKNOWN][40];       /* the first of them, made printable */
    uint64_t unknown_count[VMC_UNKNOWN]; /* values for each */
    uint64_t unknown_hash[VMC_UNKNOWN];  /* and their hashes */
    rf_take_meta meta;
    uint8_t buf[65536];
    uint8_t scratch[65536];
};

/* ---- the socket ---- */

static int osc_bind(const char *spec, const char *what)
{
    char host[256], port[16];
    int portnum, err;
    if ((err = rf_source_parse_host_port(spec, host, sizeof host, &portnum)) < 0)
        return err;
    snprintf(port, sizeof port, "%d", portnum);
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
    int gai = getaddrinfo(host, port, &hints, &res);
    if (gai != 0)
        return rf_error_set(RF_EINVAL, what, 0, 0, "cannot resolve %s: %s", host,
                            gai_strerror(gai));
    int fd = socket(res->ai_family, SOCK_DGRAM, 0);
    if (fd < 0 || fcntl(fd, F_SETFL, O_NONBLOCK) < 0 || fcntl(fd, F_SETFD, FD_CLOEXEC) < 0 ||
        bind(fd, res->ai_addr, res->ai_addrlen) < 0) {
        err = rf_error_set(RF_EIO, what, 0, 0, "cannot listen on udp %s:%s: %s", host, port,
                           strerror(errno));
        if (fd >= 0)
            close(fd);
        freeaddrinfo(res);
        return err;
    }
    freeaddrinfo(res);
    int size = 1 << 20; /* room for a burst of bundles while the loop is busy */
    setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
    return fd;
}

/* ---- frames ---- */

static void osc_clear_pending(osc_src *s)
{
    rf_frame_clear(&s->pending);
    memset(s->seen, 0, sizeof s->seen);
    s->bones_seen = 0;
    s->has_root = 0;
    s->face_seen = 0;
    s->has_sender_t = 0;
    s->has_pending = 0;
    /* A bone not sent in a frame is an identity link, not a stale pose. */
    for (int b = 0; b < RF_HUMAN_BONES; b++) {
        s->local_pos[b] = rf_vec3_make(0, 0, 0);
        s->local_rot[b] = rf_quat_identity();
    }
    s->root_pos = rf_vec3_make(0, 0, 0);
    s->root_rot = rf_quat_identity();
}

static void vmc_build(osc_src *s, rf_frame *f);

/*
 * A VMC frame's time: the sender's /VMC/Ext/T when it sends one, so that
 * network and scheduling delays do not move frames, tied to our clock at
 * the first frame (arrival_us: since the first frame's arrival). A sender
 * clock that goes back or strays over 0.5 s from arrival times is tied
 * again at this frame; times never decrease.
 */
static int64_t vmc_time(osc_src *s, int64_t arrival_us)
{
    int64_t t = arrival_us;
    if (s->has_sender_t) {
        /* A sender time beyond any clock (a float near 1e38) ties again
         * rather than overflow the conversion. */
        double d = (s->sender_t - s->anchor_s) * 1e6;
        int far = !(d > -1e15 && d < 1e15);
        int64_t cand = far ? arrival_us : s->anchor_us + (int64_t)d;
        if (!s->anchored || far || cand < s->last_t_us || llabs(cand - arrival_us) > 500000) {
            s->anchored = 1;
            s->anchor_s = s->sender_t;
            s->anchor_us = arrival_us;
            cand = arrival_us;
        }
        t = cand;
    }
    if (t < s->last_t_us)
        t = s->last_t_us;
    s->last_t_us = t;
    return t;
}

/* Moves the pending frame to the ready ring (the oldest is dropped when
 * poll has not kept up, which the single-threaded loop never lets happen). */
static void osc_flush(osc_src *s, int64_t now_ns)
{
    if (!s->has_pending)
        return;
    if (s->ready_count == OSC_READY) {
        s->ready_head = (s->ready_head + 1) % OSC_READY;
        s->ready_count--;
        s->dropped++;
    }
    rf_frame *f = &s->ready[(s->ready_head + s->ready_count) % OSC_READY];
    if (s->vmc) {
        vmc_build(s, f);
    } else {
        rf_frame_copy(f, &s->pending);
        f->flags = RF_FRAME_BODY;
    }
    if (s->origin_ns == 0)
        s->origin_ns = now_ns;
    f->t_us = (now_ns - s->origin_ns) / 1000;
    if (s->vmc)
        f->t_us = vmc_time(s, f->t_us);
    if (f->flags & RF_FRAME_FACE)
        f->face.t_us = f->t_us;
    s->ready_count++;
    osc_clear_pending(s);
}

/* ---- datagrams ---- */

static void osc_message(osc_src *s, const uint8_t *data, size_t len)
{
    /* The address is the first OSC string; liblo checks the rest. */
    if (len < 4 || len > sizeof s->scratch || data[0] != '/' || !memchr(data, 0, len)) {
        s->rejected++;
        return;
    }
    memcpy(s->scratch, data, len); /* aligned for liblo */
    int result = 0;
    lo_message m = lo_message_deserialise(s->scratch, len, &result);
    if (!m) {
        s->rejected++;
        return;
    }
    const char *types = lo_message_get_types(m);
    int argc = lo_message_get_argc(m);
    lo_arg **argv = lo_message_get_argv(m);
    s->handle(s, (const char *)s->scratch, types ? types : "", argv, argc);
    lo_message_free(m);
}

static uint32_t be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static void osc_packet(osc_src *s, const uint8_t *data, size_t len, int depth)
{
    if (len >= 16 && memcmp(data, "#bundle", 8) == 0) {
        if (depth >= OSC_MAX_DEPTH) {
            s->rejected++;
            return;
        }
        size_t off = 16; /* "#bundle\0" and the time tag */
        while (off + 4 <= len) {
            uint32_t n = be32(data + off);
            off += 4;
            if (n > len - off) {
                s->rejected++;
                return;
            }
            osc_packet(s, data + off, n, depth + 1);
            off += n;
        }
        return;
    }
    osc_message(s, data, len);
}

/* Reads every datagram there is (bounded), flushing frames as they end. */
static int osc_read(osc_src *s, int64_t now_ns)
{
    for (int i = 0; i < 256 && s->ready_count < OSC_READY; i++) {
        ssize_t n = recv(s->fd, s->buf, sizeof s->buf, 0);
        if (n < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
                return 0;
            if (errno == ECONNREFUSED) /* an ICMP error from an earlier send */
                continue;
            return rf_error_set(RF_EIO, "udp", 0, 0, "recv: %s", strerror(errno));
        }
        s->last_msg_ns = now_ns;
        osc_packet(s, s->buf, (size_t)n, 0);
    }
    return 0;
}

static int osc_fd(void *impl)
{
    return ((osc_src *)impl)->fd;
}

static int64_t osc_due(void *impl)
{
    osc_src *s = impl;
    if (s->ready_count)
        return 0;
    return s->has_pending ? s->last_msg_ns + (s->vmc ? VMC_IDLE_NS : OSC_IDLE_NS) : -1;
}

static int osc_poll(void *impl, rf_frame *frame, int64_t now_ns)
{
    osc_src *s = impl;
    if (!s->ready_count) {
        int err = osc_read(s, now_ns);
        if (err < 0)
            return err;
        if (!s->ready_count && s->has_pending &&
            now_ns - s->last_msg_ns >= (s->vmc ? VMC_IDLE_NS : OSC_IDLE_NS))
            osc_flush(s, now_ns);
    }
    if (!s->ready_count)
        return 0;
    rf_frame_copy(frame, &s->ready[s->ready_head]);
    s->ready_head = (s->ready_head + 1) % OSC_READY;
    s->ready_count--;
    return 1;
}

static void osc_counts(void *impl, uint64_t *accepted, uint64_t *rejected)
{
    osc_src *s = impl;
    *accepted = s->accepted;
    *rejected = s->rejected;
}

static void osc_free(void *impl)
{
    osc_src *s = impl;
    if (s->fd >= 0)
        close(s->fd);
    rf_frame_dispose(&s->pending);
    for (int i = 0; i < OSC_READY; i++)
        rf_frame_dispose(&s->ready[i]);
    free(s);
}

static int osc_open(rf_source **out, const char *spec, const rf_take_meta *meta, int vmc,
                    osc_handler handle, const rf_source_ops *ops, const char *full)
{
    osc_src *s = calloc(1, sizeof *s);
    int err = 0;
    if (!s)
        return rf_error_set(RF_ENOMEM, full, 0, 0, "out of memory");
    s->fd = -1;
    s->vmc = vmc;
    s->handle = handle;
    s->meta = *meta;
    s->joints = meta->joint_count;
    if ((err = rf_frame_init(&s->pending, s->joints)) < 0)
        goto fail;
    for (int i = 0; i < OSC_READY; i++)
        if ((err = rf_frame_init(&s->ready[i], s->joints)) < 0)
            goto fail;
    osc_clear_pending(s);
    if ((s->fd = osc_bind(spec, full)) < 0) {
        err = s->fd;
        goto fail;
    }
    s->known_channels = meta->face_channel_count;
    if ((err = rf_source_create(out, ops, s, meta, full)) < 0)
        return err;
    s->src = *out;
    return 0;
fail:
    osc_free(s);
    return err;
}

/* Reads argument i as a float (f, d, i accepted). liblo's argument
 * pointers are only 4-byte aligned, so values are copied out, never read
 * through the lo_arg union. */
static int arg_float(const char *types, lo_arg **argv, int i, float *out)
{
    const void *p = argv[i];
    switch (types[i]) {
    case 'f':
        memcpy(out, p, sizeof *out);
        return 1;
    case 'd': {
        double d;
        memcpy(&d, p, sizeof d);
        *out = (float)d;
        return 1;
    }
    case 'i': {
        int32_t v;
        memcpy(&v, p, sizeof v);
        *out = (float)v;
        return 1;
    }
    default:
        return 0;
    }
}

static const char *arg_string(const char *types, lo_arg **argv, int i)
{
    return types[i] == 's' || types[i] == 'S' ? (const char *)(const void *)argv[i] : NULL;
}

/* ================================================================
 * kinect-osc: /bodies/{id}/joints/{Name} f f f s, /bodies/{id}/hands/{Left|Right} s s
 * ================================================================ */

static int kosc_body(osc_src *s, uint64_t id, int bit, int64_t now_ns)
{
    rf_frame *f = &s->pending;
    uint64_t mask = 1ull << (bit % 64);
    int w = bit / 64;
    for (uint32_t i = 0; i < f->body_count; i++) {
        if (f->bodies[i].id != id)
            continue;
        if (!(s->seen[i][w] & mask)) {
            s->seen[i][w] |= mask;
            return (int)i;
        }
        osc_flush(s, now_ns); /* a value comes again: a new frame */
        break;
    }
    rf_body *b = rf_frame_add_body(f, id);
    if (!b)
        return -1;
    b->state = RF_TRACK_TRACKED;
    s->has_pending = 1;
    int i = (int)f->body_count - 1;
    s->seen[i][0] = s->seen[i][1] = 0;
    s->seen[i][w] |= mask;
    return i;
}

/* A frame whose every body has 25 joints and both hands is whole. */
static void kosc_check_whole(osc_src *s, int64_t now_ns)
{
    const uint64_t all = (1ull << RF_KJ_COUNT) - 1;
    rf_frame *f = &s->pending;
    if (f->body_count == 0)
        return;
    for (uint32_t i = 0; i < f->body_count; i++)
        if ((s->seen[i][0] & all) != all || (s->seen[i][1] & 3u) != 3u)
            return;
    osc_flush(s, now_ns);
}

static int tracking_from_name(const char *name)
{
    for (int i = 0; i < 3; i++)
        if (strcmp(name, rf_tracking_name(i)) == 0)
            return i;
    return -1;
}

static int hand_from_name(const char *name)
{
    for (int i = 0; i < 5; i++)
        if (strcmp(name, rf_hand_state_name(i)) == 0)
            return i;
    return -1;
}

static void kosc_handle(osc_src *s, const char *path, const char *types, lo_arg **argv, int argc)
{
    int64_t now_ns = s->last_msg_ns;
    if (strncmp(path, "/bodies/", 8) != 0) {
        s->rejected++;
        return;
    }
    char *end;
    const char *idp = path + 8;
    unsigned long long id = strtoull(idp, &end, 10);
    if (end == idp || *end != '/') {
        s->rejected++;
        return;
    }
    const char *what = end + 1;
    if (strncmp(what, "joints/", 7) == 0) {
        int j = rf_kinect_joint_from_name(what + 7);
        float x, y, z;
        const char *st = argc >= 4 ? arg_string(types, argv, 3) : NULL;
        int state = st ? tracking_from_name(st) : -1;
        if (j < 0 || argc < 4 || !arg_float(types, argv, 0, &x) || !arg_float(types, argv, 1, &y) ||
            !arg_float(types, argv, 2, &z) || state < 0) {
            s->rejected++;
            return;
        }
        int b = kosc_body(s, id, j, now_ns);
        if (b < 0) {
            s->rejected++;
            return;
        }
        rf_joint *jt = &s->pending.bodies[b].joints[j];
        jt->pos = rf_vec3_make(x, y, z);
        jt->state = (uint8_t)state;
        jt->flags = 0;
    } else if (strncmp(what, "hands/", 6) == 0) {
        int side = strcmp(what + 6, "Left") == 0    ? RF_LEFT
                   : strcmp(what + 6, "Right") == 0 ? RF_RIGHT
                                                    : -1;
        const char *hs = argc >= 1 ? arg_string(types, argv, 0) : NULL;
        const char *cs = argc >= 2 ? arg_string(types, argv, 1) : NULL;
        int state = hs ? hand_from_name(hs) : -1;
        if (side < 0 || state < 0) {
            s->rejected++;
            return;
        }
        int b = kosc_body(s, id, 64 + side, now_ns);
        if (b < 0) {
            s->rejected++;
            return;
        }
        s->pending.bodies[b].hand_state[side] = (uint8_t)state;
        s->pending.bodies[b].hand_conf[side] =
            cs && strcmp(cs, "High") == 0 ? RF_CONF_HIGH : RF_CONF_LOW;
    } else {
        s->rejected++;
        return;
    }
    s->accepted++;
    kosc_check_whole(s, now_ns);
}

static const rf_source_ops kosc_ops = {"kinect-osc", osc_fd,   osc_due, osc_poll,
                                       osc_counts,   osc_free, NULL,    NULL};

int rf_source_open_kinect_osc(rf_source **out, const char *spec)
{
    char full[300];
    snprintf(full, sizeof full, "kinect-osc:%s", spec);
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    meta.nominal_fps = 30;
    snprintf(meta.source, sizeof meta.source, "KinectV2-OSC on udp %s", spec);
    return osc_open(out, spec, &meta, 0, kosc_handle, &kosc_ops, full);
}

/* ================================================================
 * vmc: /VMC/Ext/Root/Pos, /VMC/Ext/Bone/Pos, /VMC/Ext/Blend/Val, /Apply
 * ================================================================ */

void rf_source_vmc_meta(rf_take_meta *meta)
{
    rf_take_meta_init_kinect(meta);
    meta->joint_set = RF_JOINTS_CUSTOM;
    meta->joint_count = RF_HUMAN_BONES + 1;
    snprintf(meta->joint_names[0], sizeof meta->joint_names[0], "Root");
    meta->joint_parents[0] = -1;
    meta->joint_offsets[0] = rf_vec3_make(0, 0, 0);
    for (int b = 0; b < RF_HUMAN_BONES; b++) {
        snprintf(meta->joint_names[b + 1], sizeof meta->joint_names[b + 1], "%s",
                 rf_vmc_bone_name(b));
        meta->joint_parents[b + 1] = (int16_t)(rf_vmc_bone_parent(b) + 1);
        meta->joint_offsets[b + 1] = rf_vec3_make(0, 0, 0);
    }
    /* Every name a sender may use has a channel: ARKit 52, then the VRM
     * presets (VRM 0.x names arrive as their 1.0 names). */
    rf_take_meta_set_face(meta, RF_FACE_ARKIT52);
    rf_take_meta vrm = *meta;
    rf_take_meta_set_face(&vrm, RF_FACE_VRM);
    for (size_t i = 0; i < vrm.face_channel_count; i++)
        memcpy(meta->face_channel_names[meta->face_channel_count + i], vrm.face_channel_names[i],
               sizeof meta->face_channel_names[i]);
    meta->face_channel_count += vrm.face_channel_count;
    meta->face_set = RF_FACE_MIXED;
    meta->nominal_fps = 0;
}

static void vmc_world(osc_src *s, int bone, rf_vec3 *pos, rf_quat *rot, int *done, rf_vec3 *wpos,
                      rf_quat *wrot)
{
    if (done[bone]) {
        *pos = wpos[bone];
        *rot = wrot[bone];
        return;
    }
    int p = rf_vmc_bone_parent(bone);
    rf_vec3 ppos;
    rf_quat prot;
    if (p < 0) {
        ppos = rf_vmc_unity_vec3(s->root_pos);
        prot = rf_vmc_unity_quat(s->root_rot);
    } else {
        vmc_world(s, p, &ppos, &prot, done, wpos, wrot);
    }
    rf_vec3 lp = rf_vmc_unity_vec3(s->local_pos[bone]);
    rf_quat lr = rf_vmc_unity_quat(s->local_rot[bone]);
    wpos[bone] = rf_vec3_add(ppos, rf_quat_rotate(prot, lp));
    wrot[bone] = rf_quat_normalize(rf_quat_mul(prot, lr));
    done[bone] = 1;
    *pos = wpos[bone];
    *rot = wrot[bone];
}

/* The assembled local pose to absolute joints (capture frame). Bones not
 * sent are NotTracked and act as identity links. */
static void vmc_build(osc_src *s, rf_frame *f)
{
    int done[RF_HUMAN_BONES] = {0};
    rf_vec3 wpos[RF_HUMAN_BONES];
    rf_quat wrot[RF_HUMAN_BONES];
    rf_frame_clear(f);
    f->flags = RF_FRAME_BODY;
    rf_body *b = rf_frame_add_body(f, 1);
    if (!b)
        return;
    b->state = RF_TRACK_TRACKED;
    rf_joint *root = &b->joints[0];
    root->pos = rf_vmc_unity_vec3(s->root_pos);
    root->rot = rf_vmc_unity_quat(s->root_rot);
    root->state = s->has_root ? RF_TRACK_TRACKED : RF_TRACK_NOT_TRACKED;
    root->flags = s->has_root ? RF_JOINT_HAS_ROT : 0;
    for (int bone = 0; bone < RF_HUMAN_BONES; bone++) {
        rf_vec3 p;
        rf_quat q;
        vmc_world(s, bone, &p, &q, done, wpos, wrot);
        rf_joint *jt = &b->joints[bone + 1];
        int sent = (s->bones_seen >> bone) & 1u;
        jt->pos = p;
        jt->rot = q;
        jt->state = sent ? RF_TRACK_TRACKED : RF_TRACK_NOT_TRACKED;
        jt->flags = sent ? RF_JOINT_HAS_ROT : 0;
    }
    if (s->face_seen) {
        f->flags |= RF_FRAME_FACE;
        f->face.has_head = 0;
        f->face.quality = -1;
        memcpy(f->face.weights, s->weights, sizeof f->face.weights);
    }
}

static int read_pose(const char *types, lo_arg **argv, int argc, rf_vec3 *pos, rf_quat *rot)
{
    float v[7];
    if (argc < 8)
        return 0;
    for (int i = 0; i < 7; i++)
        if (!arg_float(types, argv, i + 1, &v[i]))
            return 0;
    *pos = rf_vec3_make(v[0], v[1], v[2]);
    *rot = rf_quat_make(v[3], v[4], v[5], v[6]);
    return rf_vec3_is_finite(*pos) && rf_quat_is_finite(*rot);
}

enum { DROP_LIMIT, DROP_LONG, DROP_PLAIN };

/* A name kept as a channel is plain: 1..39 printable ASCII characters,
 * no quote, backslash or comma (it goes into files and CSV headers as it
 * is), no space at either end. DROP_* when it is not, -1 when it is. */
static int name_not_plain(const char *name, size_t *len)
{
    size_t n = 0;
    for (; name[n]; n++) {
        unsigned char c = (unsigned char)name[n];
        if (n >= 39) {
            while (name[n])
                n++;
            *len = n;
            return DROP_LONG;
        }
        if (c < 32 || c > 126 || c == '"' || c == '\\' || c == ',')
            return DROP_PLAIN;
    }
    *len = n;
    if (n == 0 || name[0] == ' ' || name[n - 1] == ' ')
        return DROP_PLAIN;
    return -1;
}

static uint64_t name_hash(const char *name)
{
    uint64_t h = 1469598103934665603ull; /* FNV-1a */
    for (const unsigned char *p = (const unsigned char *)name; *p; p++)
        h = (h ^ *p) * 1099511628211ull;
    return h ? h : 1;
}

/* A value for a name not recorded: counted, its name once (a set of
 * hashes, VMC_DISTINCT at most) and, the first VMC_UNKNOWN, listed. */
static void vmc_drop(osc_src *s, const char *name, int why)
{
    s->dropped_values++;
    uint64_t h = name_hash(name);
    size_t at = (size_t)(h % VMC_HASHES);
    for (size_t k = 0; k < VMC_HASHES; k++, at = (at + 1) % VMC_HASHES) {
        if (s->dropped_hash[at] == h) { /* seen: its count, if listed */
            for (size_t i = 0; i < VMC_UNKNOWN && i < s->dropped_names; i++)
                if (s->unknown_hash[i] == h)
                    s->unknown_count[i]++;
            return;
        }
        if (s->dropped_hash[at] == 0)
            break;
    }
    if (s->dropped_names >= VMC_DISTINCT)
        return; /* the table is full: counted as values only */
    s->dropped_hash[at] = h;
    s->dropped_why[why]++;
    if (s->dropped_names < VMC_UNKNOWN) {
        /* Names are the sender's: printable ASCII only, cut, in the log. */
        char *d = s->unknown[s->dropped_names];
        size_t k = 0;
        for (; name[k] && k < sizeof s->unknown[0] - 1; k++) {
            unsigned char c = (unsigned char)name[k];
            d[k] = c >= 32 && c < 127 ? (char)c : '?';
        }
        d[k] = 0;
        s->unknown_count[s->dropped_names] = 1;
        s->unknown_hash[s->dropped_names] = h;
    }
    s->dropped_names++;
}

/*
 * The channel of a Blend/Val name: ARKit names, VRM 0.x and 1.0 presets,
 * in any case (rf_face_name_canonical); a name no set has is a custom
 * channel of its own, added to the source's channels when first met (the
 * first VMC_CUSTOM plain names); -1 for the rest, counted for the note.
 */
static int face_index(osc_src *s, const char *name)
{
    const char *canon = NULL;
    const rf_take_meta *meta = rf_source_meta(s->src);
    if (rf_face_name_canonical(name, &canon) != RF_FACE_CUSTOM) {
        for (size_t i = 0; i < s->known_channels; i++)
            if (strcmp(meta->face_channel_names[i], canon) == 0)
                return (int)i;
    }
    for (size_t i = s->known_channels; i < meta->face_channel_count; i++)
        if (strcmp(meta->face_channel_names[i], name) == 0) {
            s->custom_count[i - s->known_channels]++;
            return (int)i;
        }
    size_t len = 0;
    int why = name_not_plain(name, &len);
    if (why < 0 && s->custom >= VMC_CUSTOM)
        why = DROP_LIMIT;
    int k = why < 0 ? rf_source_add_face_channel(s->src, name) : -1;
    if (k < 0) {
        vmc_drop(s, name, why < 0 ? DROP_LIMIT : why);
        return -1;
    }
    s->custom_count[s->custom++] = 1;
    return k;
}

/* The summary's line: the names kept as custom channels, and those not
 * recorded, with counts. */
static void vmc_note(void *impl, char *buf, size_t size)
{
    osc_src *s = impl;
    const rf_take_meta *meta = rf_source_meta(s->src);
    size_t n = 0;
#define NOTE(...)                                                                                  \
    do {                                                                                           \
        if (n < size)                                                                              \
            n += (size_t)snprintf(buf + n, size - n, __VA_ARGS__);                                 \
    } while (0)
    if (s->custom) {
        NOTE("%zu blend shape name%s no set has, kept as custom channel%s:", s->custom,
             s->custom == 1 ? "" : "s", s->custom == 1 ? "" : "s");
        for (size_t i = 0; i < s->custom && i < VMC_UNKNOWN; i++)
            NOTE(" \"%s\" (%llu)", meta->face_channel_names[s->known_channels + i],
                 (unsigned long long)s->custom_count[i]);
        if (s->custom > VMC_UNKNOWN)
            NOTE(" ...");
    }
    if (s->dropped_values) {
        NOTE("%s%llu blend values with %llu%s unknown name%s, not recorded (", n ? "; " : "",
             (unsigned long long)s->dropped_values, (unsigned long long)s->dropped_names,
             s->dropped_names >= VMC_DISTINCT ? " or more" : "", s->dropped_names == 1 ? "" : "s");
        const char *sep = "";
        if (s->dropped_why[DROP_LIMIT]) {
            NOTE("%llu over the %d kept", (unsigned long long)s->dropped_why[DROP_LIMIT],
                 VMC_CUSTOM);
            sep = ", ";
        }
        if (s->dropped_why[DROP_LONG]) {
            NOTE("%s%llu over 39 bytes", sep, (unsigned long long)s->dropped_why[DROP_LONG]);
            sep = ", ";
        }
        if (s->dropped_why[DROP_PLAIN])
            NOTE("%s%llu not plain text", sep, (unsigned long long)s->dropped_why[DROP_PLAIN]);
        NOTE("):");
        for (uint64_t i = 0; i < s->dropped_names && i < VMC_UNKNOWN; i++)
            NOTE(" \"%s\" (%llu)", s->unknown[i], (unsigned long long)s->unknown_count[i]);
        if (s->dropped_names > VMC_UNKNOWN)
            NOTE(" ...");
    }
#undef NOTE
}

static void vmc_handle(osc_src *s, const char *path, const char *types, lo_arg **argv, int argc)
{
    int64_t now_ns = s->last_msg_ns;
    const char *name = argc >= 1 ? arg_string(types, argv, 0) : NULL;
    if (strcmp(path, "/VMC/Ext/Bone/Pos") == 0) {
        rf_vec3 p;
        rf_quat q;
        int bone = name ? rf_vmc_bone_from_name(name) : -1;
        if (bone < 0 || !read_pose(types, argv, argc, &p, &q)) {
            s->rejected++;
            return;
        }
        if ((s->bones_seen >> bone) & 1u)
            osc_flush(s, now_ns);
        s->bones_seen |= 1ull << bone;
        s->local_pos[bone] = p;
        s->local_rot[bone] = q;
        s->has_pending = 1;
    } else if (strcmp(path, "/VMC/Ext/Root/Pos") == 0) {
        rf_vec3 p;
        rf_quat q;
        if (!name || !read_pose(types, argv, argc, &p, &q)) {
            s->rejected++;
            return;
        }
        if (s->has_root)
            osc_flush(s, now_ns);
        s->root_pos = p;
        s->root_rot = q;
        s->has_root = 1;
        s->has_pending = 1;
    } else if (strcmp(path, "/VMC/Ext/Blend/Val") == 0) {
        float v;
        if (!name || argc < 2 || !arg_float(types, argv, 1, &v) || !(v == v)) {
            s->rejected++;
            return;
        }
        int k = face_index(s, name);
        if (k >= 0) { /* other names are counted for the note */
            s->weights[k] = v;
            s->face_seen = 1;
            s->has_pending = 1;
        }
    } else if (strcmp(path, "/VMC/Ext/T") == 0) {
        float t;
        if (argc < 1 || !arg_float(types, argv, 0, &t) || !isfinite(t)) {
            s->rejected++;
            return;
        }
        if (s->has_sender_t && s->has_pending)
            osc_flush(s, now_ns); /* a frame without Apply: the next one's T */
        s->sender_t = t;
        s->has_sender_t = 1;
    } else if (strcmp(path, "/VMC/Ext/Blend/Apply") == 0) {
        osc_flush(s, now_ns);
    } else if (strncmp(path, "/VMC/", 5) != 0) {
        s->rejected++;
        return;
    }
    /* /VMC/Ext/OK, /VMC/Ext/T and the rest: known protocol, nothing to keep. */
    s->accepted++;
}

static const rf_source_ops vmc_ops = {"vmc",      osc_fd,   osc_due,  osc_poll,
                                      osc_counts, osc_free, vmc_note, NULL};

int rf_source_open_vmc(rf_source **out, const char *spec)
{
    char full[300];
    snprintf(full, sizeof full, "vmc:%s", spec);
    rf_take_meta meta;
    rf_source_vmc_meta(&meta);
    snprintf(meta.source, sizeof meta.source, "VMC protocol on udp %s", spec);
    return osc_open(out, spec, &meta, 1, vmc_handle, &vmc_ops, full);
}
