/*
 * live_tool.c - helpers for the live integration tests (tests/it_live_*.sh):
 *
 *   live_tool client ADDR [--stall] [--timeout S] [--images N] [--image-size WxH]
 *       receives frames until the server closes; prints
 *       "frames=N first=A last=B gaps=G disorder=D p50_us=.. p99_us=.. max_us=..";
 *       --stall connects and never reads; --images sends N rendered images
 *   live_tool vmc-send HOST PORT FRAMES OUT.txt   sends VMC bundles, writes what it sent
 *   live_tool kosc-send CSV HOST PORT [INTERVAL_MS]  replays a KinectReader CSV as
 *       KinectV2-OSC messages; prints the frame count
 *   live_tool fuzz-udp HOST PORT COUNT SEED       malformed OSC packets
 *   live_tool fuzz-stream ADDR COUNT SEED         malformed protocol records
 *   live_tool encode-sample OUT.bin               one frame message, no length prefix
 *   live_tool decode IN.bin                       decodes one message, prints a summary
 *   live_tool voice-client ADDR [--timeout S]     receives until the server closes; prints
 *       a line per VoiceCommand ("voice NAME recv_ns=R"), Viseme ("viseme ID seq=N
 *       t_us=T due_ns=D recv_ns=R") and RecordEvent ("record TYPE frames=F path=P
 *       text=X"), then "frames=N voice=K visemes=V records=R"
 *
 * Every wait is bounded.
 */
#include <errno.h>
#include <math.h>
#include <netdb.h>
#include <sys/socket.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <lo/lo.h>
#include <lo/lo_lowlevel.h>

#include "reflecta/client.h"
#include "reflecta/error.h"
#include "reflecta/protocol.h"
#include "reflecta/source.h"
#include "reflecta/transport.h"
#include "reflecta/vmc_out.h"

static int fail(const char *what)
{
    char buf[1024];
    fprintf(stderr, "live_tool %s: %s\n", what, rf_error_format(buf, sizeof buf));
    return 1;
}

static void sleep_ms(double ms)
{
    long long ns = (long long)(ms * 1e6);
    struct timespec ts = {(time_t)(ns / 1000000000), (long)(ns % 1000000000)};
    nanosleep(&ts, NULL);
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

/* ---- client ---- */

static int cmd_client(int argc, char **argv)
{
    const char *addr = argv[0];
    int stall = 0, images = 0;
    unsigned w = 320, h = 180;
    double timeout_s = 60;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--stall") == 0)
            stall = 1;
        else if (strcmp(argv[i], "--timeout") == 0 && i + 1 < argc)
            timeout_s = atof(argv[++i]);
        else if (strcmp(argv[i], "--images") == 0 && i + 1 < argc)
            images = atoi(argv[++i]);
        else if (strcmp(argv[i], "--image-size") == 0 && i + 1 < argc &&
                 sscanf(argv[++i], "%ux%u", &w, &h) == 2)
            ;
        else
            return fprintf(stderr, "live_tool client: bad argument %s\n", argv[i]), 2;
    }
    rf_client_options opt;
    rf_client_options_init(&opt);
    opt.role = stall ? "stalled" : "test";
    opt.token = getenv("RF_LIVE_TOKEN");
    rf_client *c = NULL;
    /* The server may still be starting: retry for a few seconds. */
    for (int tries = 0; tries < 100; tries++) {
        if (rf_client_connect(&c, addr, &opt) == 0)
            break;
        sleep_ms(50);
    }
    if (!c)
        return fail("connect");
    int64_t until = rf_protocol_mono_ns() + (int64_t)(timeout_s * 1e9);
    if (stall) {
        /* Never read: wait for the server to hang up (or the time limit). */
        printf("stalled\n");
        fflush(stdout);
        while (rf_protocol_mono_ns() < until) {
            struct pollfd p = {rf_client_fd(c), 0, 0};
            if (poll(&p, 1, 100) > 0 && (p.revents & (POLLHUP | POLLERR)))
                break;
        }
        rf_client_free(c);
        return 0;
    }
    size_t cap = 1 << 16, n = 0;
    int64_t *lat = malloc(cap * sizeof *lat);
    uint8_t *px = NULL;
    if (images > 0) {
        px = malloc((size_t)w * h * 4);
        for (size_t i = 0; px && i < (size_t)w * h * 4; i++)
            px[i] = (uint8_t)(i * 7);
    }
    long long first = -1, last = -1, gaps = 0, disorder = 0, frames = 0;
    int sent_images = 0, rc = 0;
    while (rf_protocol_mono_ns() < until) {
        rf_client_event ev;
        int r = rf_client_next(c, &ev, 100);
        if (r == 0)
            continue;
        if (r < 0) {
            if (r != RF_ECLOSED)
                rc = fail("receive");
            break;
        }
        if (ev.msg.kind != RF_MSG_FRAME)
            continue;
        long long seq = (long long)ev.msg.seq;
        if (first < 0)
            first = seq;
        else if (seq <= last)
            disorder++;
        else if (seq > last + 1)
            gaps += seq - last - 1;
        last = seq;
        frames++;
        if (lat && n < cap)
            lat[n++] = ev.recv_mono_ns - ev.msg.send_mono_ns;
        if (px && sent_images < images) {
            rf_image_header ih = {w, h, RF_PIX_BGRA8, (uint64_t)sent_images, ev.frame->t_us};
            if (rf_client_send_image(c, &ih, px, 2000) < 0) {
                rc = fail("send image");
                break;
            }
            sent_images++;
        }
    }
    double p50 = 0, p99 = 0, mx = 0;
    if (lat && n) {
        qsort(lat, n, sizeof *lat, cmp_i64);
        p50 = (double)lat[n / 2] / 1000.0;
        p99 = (double)lat[n * 99 / 100] / 1000.0;
        mx = (double)lat[n - 1] / 1000.0;
    }
    printf("frames=%lld first=%lld last=%lld gaps=%lld disorder=%lld p50_us=%.1f p99_us=%.1f "
           "max_us=%.1f images=%d\n",
           frames, first, last, gaps, disorder, p50, p99, mx, sent_images);
    free(lat);
    free(px);
    rf_client_free(c);
    return rc;
}

/* ---- VMC sender ---- */

/* The bones the test pose drives, with a parent-first order. */
static const char *const vmc_bones[] = {"Hips",         "Spine",         "Chest",
                                        "Neck",         "Head",          "LeftUpperArm",
                                        "LeftLowerArm", "RightUpperArm", "RightLowerArm",
                                        "LeftUpperLeg", "RightUpperLeg", "LeftLowerLeg"};

static int cmd_vmc_send(int argc, char **argv)
{
    if (argc < 4)
        return fprintf(stderr, "usage: vmc-send HOST PORT FRAMES OUT\n"), 2;
    lo_address a = lo_address_new(argv[0], argv[1]);
    int frames = atoi(argv[2]);
    FILE *out = fopen(argv[3], "w");
    if (!a || !out)
        return fprintf(stderr, "vmc-send: cannot start\n"), 1;
    size_t nb = sizeof vmc_bones / sizeof vmc_bones[0];
    for (int f = 0; f < frames; f++) {
        lo_bundle b = lo_bundle_new(LO_TT_IMMEDIATE);
        lo_message m = lo_message_new();
        lo_message_add_int32(m, 1);
        lo_bundle_add_message(b, "/VMC/Ext/OK", m);
        m = lo_message_new();
        lo_message_add_float(m, (float)f / 30.0f);
        lo_bundle_add_message(b, "/VMC/Ext/T", m);
        float rp[7] = {0.1f, 0, 0.2f + 0.01f * (float)f, 0, 0, 0, 1};
        m = lo_message_new();
        lo_message_add_string(m, "root");
        for (int k = 0; k < 7; k++)
            lo_message_add_float(m, rp[k]);
        lo_bundle_add_message(b, "/VMC/Ext/Root/Pos", m);
        fprintf(out, "frame %d\nroot %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", f, rp[0], rp[1], rp[2],
                rp[3], rp[4], rp[5], rp[6]);
        for (size_t i = 0; i < nb; i++) {
            double ang = 0.3 * sin(0.1 * f + (double)i);
            rf_vec3 axis =
                rf_vec3_normalize(rf_vec3_make((float)(i % 3 == 0), 1.0f, (float)(i % 2)));
            rf_quat q = rf_quat_from_axis_angle(axis, (float)ang);
            float p[3] = {0.01f * (float)i, i == 0 ? 0.9f : 0.1f, 0.02f};
            m = lo_message_new();
            lo_message_add_string(m, vmc_bones[i]);
            lo_message_add_float(m, p[0]);
            lo_message_add_float(m, p[1]);
            lo_message_add_float(m, p[2]);
            lo_message_add_float(m, q.x);
            lo_message_add_float(m, q.y);
            lo_message_add_float(m, q.z);
            lo_message_add_float(m, q.w);
            lo_bundle_add_message(b, "/VMC/Ext/Bone/Pos", m);
            fprintf(out, "bone %s %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n", vmc_bones[i], p[0], p[1],
                    p[2], q.x, q.y, q.z, q.w);
        }
        const char *shapes[] = {"jawOpen", "eyeBlinkLeft", "mouthSmileRight"};
        for (int k = 0; k < 3; k++) {
            float v = (float)(0.5 + 0.5 * sin(0.2 * f + k));
            m = lo_message_new();
            lo_message_add_string(m, shapes[k]);
            lo_message_add_float(m, v);
            lo_bundle_add_message(b, "/VMC/Ext/Blend/Val", m);
            fprintf(out, "blend %s %.9g\n", shapes[k], v);
        }
        m = lo_message_new();
        lo_bundle_add_message(b, "/VMC/Ext/Blend/Apply", m);
        if (lo_send_bundle(a, b) < 0)
            fprintf(stderr, "vmc-send: %s\n", lo_address_errstr(a));
        lo_bundle_free_recursive(b);
        sleep_ms(5);
    }
    fclose(out);
    lo_address_free(a);
    printf("sent %d\n", frames);
    return 0;
}

/* ---- KinectV2-OSC sender ---- */

static int cmd_kosc_send(int argc, char **argv)
{
    if (argc < 3)
        return fprintf(stderr, "usage: kosc-send CSV HOST PORT [INTERVAL_MS]\n"), 2;
    FILE *fp = fopen(argv[0], "r");
    lo_address a = lo_address_new(argv[1], argv[2]);
    double interval = argc > 3 ? atof(argv[3]) : 5;
    if (!fp || !a)
        return fprintf(stderr, "kosc-send: cannot open %s\n", argv[0]), 1;
    char line[8192];
    const char *states[] = {"NotTracked", "Inferred", "Tracked"};
    int frames = 0;
    while (fgets(line, sizeof line, fp)) {
        char *p = line, *end;
        strtod(p, &end); /* the timestamp */
        if (end == p)
            continue;
        p = end;
        float v[25][3];
        int st[25], ok = 1;
        for (int j = 0; j < 25 && ok; j++) {
            for (int k = 0; k < 3 && ok; k++) {
                if (*p == ',')
                    p++;
                v[j][k] = strtof(p, &end);
                ok = end != p;
                p = end;
            }
            if (*p == ',')
                p++;
            st[j] = (int)strtol(p, &end, 10);
            ok = ok && end != p && st[j] >= 0 && st[j] <= 2;
            p = end;
        }
        if (!ok)
            continue;
        char path[128];
        for (int j = 0; j < 25; j++) {
            snprintf(path, sizeof path, "/bodies/72057594037929001/joints/%s",
                     rf_kinect_joint_name(j));
            lo_send(a, path, "fffs", v[j][0], v[j][1], v[j][2], states[st[j]]);
        }
        lo_send(a, "/bodies/72057594037929001/hands/Left", "ss", "Open", "High");
        lo_send(a, "/bodies/72057594037929001/hands/Right", "ss", "Closed", "Low");
        frames++;
        sleep_ms(interval);
    }
    fclose(fp);
    lo_address_free(a);
    printf("%d\n", frames);
    return 0;
}

/* ---- fuzzing ---- */

static uint64_t fz_state;

static uint32_t fz(void)
{
    fz_state = fz_state * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(fz_state >> 33);
}

static size_t osc_string(uint8_t *p, const char *s)
{
    size_t n = strlen(s) + 1, padded = (n + 3) & ~(size_t)3;
    memset(p, 0, padded);
    memcpy(p, s, n - 1);
    return padded;
}

/* A malformed OSC packet of one of several kinds into buf; returns its size. */
static size_t fuzz_osc(uint8_t *buf, size_t cap)
{
    size_t n = 0;
    switch (fz() % 8) {
    case 0: /* random bytes */
        n = fz() % cap;
        for (size_t i = 0; i < n; i++)
            buf[i] = (uint8_t)fz();
        break;
    case 1: /* a bundle whose element length lies */
        memcpy(buf, "#bundle\0", 8);
        memset(buf + 8, 0, 8);
        buf[16] = 0x7f;
        buf[17] = buf[18] = buf[19] = 0xff;
        n = 20 + fz() % 64;
        break;
    case 2: /* nested bundles, deeper than allowed */
        for (int d = 0; d < 12 && n + 40 < cap; d++) {
            memcpy(buf + n, "#bundle\0", 8);
            memset(buf + n + 8, 0, 8);
            uint32_t rest = (uint32_t)(cap - n - 20) & ~3u;
            buf[n + 16] = (uint8_t)(rest >> 24);
            buf[n + 17] = (uint8_t)(rest >> 16);
            buf[n + 18] = (uint8_t)(rest >> 8);
            buf[n + 19] = (uint8_t)rest;
            n += 20;
        }
        n += osc_string(buf + n, "/bodies/1/joints/Head");
        break;
    case 3: /* a good address with wrong types */
        n = osc_string(buf, "/bodies/5/joints/SpineBase");
        n += osc_string(buf + n, ",sif");
        n += osc_string(buf + n, "x");
        memset(buf + n, 0xff, 8);
        n += 8;
        break;
    case 4: /* a type tag promising more arguments than there are */
        n = osc_string(buf, "/VMC/Ext/Bone/Pos");
        n += osc_string(buf + n, ",sfffffffbbbb");
        n += osc_string(buf + n, "Hips");
        break;
    case 5: /* no NUL in the address */
        n = 64;
        memset(buf, 'a', n);
        buf[0] = '/';
        break;
    case 6: /* bad joint name, bad state, huge id */
        n = osc_string(buf, "/bodies/99999999999999999999999/joints/Nope");
        n += osc_string(buf + n, ",fffs");
        memset(buf + n, 0, 12);
        n += 12;
        n += osc_string(buf + n, "Weird");
        break;
    default: /* NaN values in a VMC bone */
        n = osc_string(buf, "/VMC/Ext/Bone/Pos");
        n += osc_string(buf + n, ",sfffffff");
        n += osc_string(buf + n, "Hips");
        memset(buf + n, 0xff, 28);
        n += 28;
        break;
    }
    return n;
}

static int udp_socket(const char *host, const char *port, struct sockaddr_storage *ss,
                      socklen_t *sl)
{
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_DGRAM;
    if (getaddrinfo(host, port, &hints, &res) != 0)
        return -1;
    int fd = socket(res->ai_family, SOCK_DGRAM, 0);
    memcpy(ss, res->ai_addr, res->ai_addrlen);
    *sl = res->ai_addrlen;
    freeaddrinfo(res);
    return fd;
}

/* Malformed datagrams with a valid KinectV2-OSC frame every tenth packet. */
static int cmd_fuzz_udp(int argc, char **argv)
{
    if (argc < 4)
        return fprintf(stderr, "usage: fuzz-udp HOST PORT COUNT SEED\n"), 2;
    struct sockaddr_storage ss;
    socklen_t sl;
    int fd = udp_socket(argv[0], argv[1], &ss, &sl);
    lo_address a = lo_address_new(argv[0], argv[1]);
    int count = atoi(argv[2]);
    fz_state = (uint64_t)atoll(argv[3]);
    if (fd < 0 || !a)
        return fprintf(stderr, "fuzz-udp: cannot start\n"), 1;
    uint8_t buf[2048];
    int valid = 0;
    for (int i = 0; i < count; i++) {
        size_t n = fuzz_osc(buf, sizeof buf);
        if (sendto(fd, buf, n, 0, (struct sockaddr *)&ss, sl) < 0)
            perror("fuzz-udp: sendto");
        if (i % 10 == 9) {
            for (int j = 0; j < 25; j++) {
                char path[96];
                snprintf(path, sizeof path, "/bodies/77/joints/%s", rf_kinect_joint_name(j));
                lo_send(a, path, "fffs", 0.1f * (float)j, 0.5f, 2.0f + 0.001f * (float)i,
                        "Tracked");
            }
            lo_send(a, "/bodies/77/hands/Left", "ss", "Open", "High");
            lo_send(a, "/bodies/77/hands/Right", "ss", "Lasso", "Low");
            valid++;
            sleep_ms(2);
        }
    }
    close(fd);
    lo_address_free(a);
    printf("valid=%d\n", valid);
    return 0;
}

/* Malformed records on a protocol connection, and clients that come and go. */
static int cmd_fuzz_stream(int argc, char **argv)
{
    if (argc < 3)
        return fprintf(stderr, "usage: fuzz-stream ADDR COUNT SEED\n"), 2;
    rf_addr addr;
    if (rf_addr_parse(&addr, argv[0]) < 0)
        return fail("address");
    int count = atoi(argv[1]);
    fz_state = (uint64_t)atoll(argv[2]);
    int sessions = 0;
    for (int i = 0; i < count; i++) {
        rf_conn conn;
        if (rf_conn_connect(&conn, &addr, 2000) < 0)
            return fail("connect");
        sessions++;
        uint8_t buf[4096];
        size_t n = 0;
        switch (fz() % 7) {
        case 0: /* random bytes */
            n = fz() % sizeof buf;
            for (size_t k = 0; k < n; k++)
                buf[k] = (uint8_t)fz();
            break;
        case 1: /* a length over the limit */
            rf_protocol_le32_put(buf, 0x7fffffffu);
            n = 4;
            break;
        case 2: /* an image record over the limit */
            rf_protocol_le32_put(buf, 0xffffffffu);
            n = 4;
            break;
        case 3: { /* garbage protobuf with a right length */
            uint32_t len = 1 + fz() % 200;
            rf_protocol_le32_put(buf, len);
            for (uint32_t k = 0; k < len; k++)
                buf[4 + k] = (uint8_t)fz();
            n = 4 + len;
            break;
        }
        case 4: { /* an image whose header lies about its size */
            rf_image_header h = {64, 64, RF_PIX_BGRA8, 1, 0};
            rf_protocol_le32_put(buf, (RF_IMAGE_HEADER_SIZE + 100) | RF_PROTOCOL_IMAGE_BIT);
            rf_image_header_pack(buf + 4, &h);
            n = 4 + RF_IMAGE_HEADER_SIZE + 100;
            memset(buf + 4 + RF_IMAGE_HEADER_SIZE, 0x55, 100);
            break;
        }
        case 5: { /* a Hello, then controls with hostile paths and a mark */
            const char *paths[] = {"../../escape.mocap", "/etc/passwd", ".hidden", "a\\b", ""};
            for (int k = -1; k < 5; k++) {
                rf_message m;
                uint8_t *data;
                size_t len;
                rf_message_init(&m, k < 0 ? RF_MSG_HELLO : RF_MSG_CONTROL);
                m.control.type = k == 4 ? RF_CONTROL_MARK : RF_CONTROL_START;
                if (k < 0)
                    snprintf(m.hello.role, sizeof m.hello.role, "fuzz");
                else
                    snprintf(m.control.path, sizeof m.control.path, "%s", paths[k]);
                if (rf_protocol_encode(&data, &len, 0, &m, NULL, NULL) == 0) {
                    if (n + len <= sizeof buf) {
                        memcpy(buf + n, data, len);
                        n += len;
                    }
                    free(data);
                }
            }
            break;
        }
        default: /* a record cut short, then the connection closes */
            rf_protocol_le32_put(buf, 1000);
            n = 4 + fz() % 100;
            break;
        }
        size_t off = 0;
        int64_t until = rf_protocol_mono_ns() + 1000000000;
        while (off < n && rf_protocol_mono_ns() < until) {
            long w = rf_conn_write(&conn, buf + off, n - off);
            if (w < 0)
                break;
            off += (size_t)w;
        }
        if (fz() % 2) {
            /* Linger a little, reading nothing. */
            sleep_ms(fz() % 20);
        }
        rf_conn_close(&conn);
    }
    printf("sessions=%d\n", sessions);
    return 0;
}

/* One encoded frame of the synthetic source, without its length prefix. */
static int cmd_encode_sample(int argc, char **argv)
{
    if (argc < 1)
        return fprintf(stderr, "usage: encode-sample OUT\n"), 2;
    rf_source *src;
    rf_frame f;
    if (rf_source_open(&src, "synthetic:bodies=2") < 0)
        return fail("source");
    const rf_take_meta *meta = rf_source_meta(src);
    rf_frame_init(&f, meta->joint_count);
    int64_t now = rf_protocol_mono_ns();
    rf_source_poll(src, &f, now);
    rf_message m;
    rf_message_init(&m, RF_MSG_FRAME);
    m.seq = 7;
    m.send_mono_ns = now;
    uint8_t *data;
    size_t len;
    if (rf_protocol_encode(&data, &len, 0, &m, &f, meta) < 0)
        return fail("encode");
    FILE *out = fopen(argv[0], "wb");
    if (!out || fwrite(data + 4, 1, len - 4, out) != len - 4)
        return fprintf(stderr, "encode-sample: cannot write\n"), 1;
    fclose(out);
    free(data);
    rf_frame_dispose(&f);
    rf_source_free(src);
    return 0;
}

/* Decodes one message (no prefix) and prints what the library understood. */
static int cmd_decode(int argc, char **argv)
{
    if (argc < 1)
        return fprintf(stderr, "usage: decode IN\n"), 2;
    static uint8_t buf[1 << 20];
    FILE *in = fopen(argv[0], "rb");
    if (!in)
        return fprintf(stderr, "decode: cannot open %s\n", argv[0]), 1;
    size_t n = fread(buf, 1, sizeof buf, in);
    fclose(in);
    rf_frame f;
    rf_frame_init(&f, 25);
    rf_message m;
    if (rf_protocol_decode(&m, &f, buf, n) < 0)
        return fail("decode");
    printf("kind=%d legacy=%d bodies=%u face=%d t_us=%lld", m.kind, m.legacy, f.body_count,
           (f.flags & RF_FRAME_FACE) ? 1 : 0, (long long)f.t_us);
    if (f.body_count) {
        const rf_joint *j = &f.bodies[0].joints[RF_KJ_ELBOW_LEFT];
        printf(" elbow_left_state=%d has_rot=%d rot=%.4f,%.4f,%.4f,%.4f", j->state,
               (j->flags & RF_JOINT_HAS_ROT) ? 1 : 0, (double)j->rot.x, (double)j->rot.y,
               (double)j->rot.z, (double)j->rot.w);
    }
    if (f.flags & RF_FRAME_FACE)
        printf(" jaw=%.4f", (double)f.face.weights[0]);
    printf("\n");
    rf_frame_dispose(&f);
    return 0;
}

/* ---- voice-client ----
 *
 * protocol.h's rf_message has no room for a Viseme id or a VoiceCommand
 * string, so this reads the few CommandMessage fields it needs off the
 * wire itself (proto/protocol.proto numbers). */

typedef struct {
    int type; /* CommandType, 0 (Viseme) when absent */
    int has_viseme, has_voice, has_record;
    int64_t viseme;
    char voice[64];
    uint64_t seq;
    int64_t t_us, mono_ns;
    int rec_type;
    uint64_t rec_frames;
    char rec_path[256], rec_text[256];
} vc_msg;

static int vc_varint(const uint8_t **p, const uint8_t *end, uint64_t *out)
{
    uint64_t v = 0;
    for (int shift = 0; shift < 64 && *p < end; shift += 7) {
        uint8_t b = *(*p)++;
        v |= (uint64_t)(b & 0x7f) << shift;
        if (!(b & 0x80)) {
            *out = v;
            return 0;
        }
    }
    return -1;
}

static int64_t vc_zigzag(uint64_t v)
{
    return (int64_t)(v >> 1) ^ -(int64_t)(v & 1);
}

static void vc_str(char *dst, size_t cap, const uint8_t *p, uint64_t n)
{
    size_t k = n < cap - 1 ? (size_t)n : cap - 1;
    memcpy(dst, p, k);
    dst[k] = '\0';
}

/* Walks one message's fields; sub is 1 inside a RecordEventMessage. */
static int vc_parse(vc_msg *m, const uint8_t *p, size_t n, int sub)
{
    const uint8_t *end = p + n;
    while (p < end) {
        uint64_t key, v = 0;
        if (vc_varint(&p, end, &key) < 0)
            return -1;
        unsigned field = (unsigned)(key >> 3), wire = (unsigned)(key & 7);
        const uint8_t *data = NULL;
        if (wire == 0) {
            if (vc_varint(&p, end, &v) < 0)
                return -1;
        } else if (wire == 2) {
            if (vc_varint(&p, end, &v) < 0 || v > (uint64_t)(end - p))
                return -1;
            data = p;
            p += v;
        } else if (wire == 1 || wire == 5) {
            size_t k = wire == 1 ? 8 : 4;
            if ((size_t)(end - p) < k)
                return -1;
            p += k;
            continue;
        } else {
            return -1;
        }
        if (sub) {
            if (field == 1 && !data)
                m->rec_type = (int)v;
            else if (field == 2 && data)
                vc_str(m->rec_path, sizeof m->rec_path, data, v);
            else if (field == 3 && !data)
                m->rec_frames = v;
            else if (field == 6 && data)
                vc_str(m->rec_text, sizeof m->rec_text, data, v);
            continue;
        }
        if (field == 1 && !data) {
            m->type = (int)v;
        } else if (field == 2 && !data) {
            m->has_viseme = 1;
            m->viseme = (int32_t)(uint32_t)v;
        } else if (field == 3 && data) {
            m->has_voice = 1;
            vc_str(m->voice, sizeof m->voice, data, v);
        } else if (field == 10 && !data) {
            m->seq = v;
        } else if (field == 11 && !data) {
            m->t_us = vc_zigzag(v);
        } else if (field == 12 && !data) {
            m->mono_ns = vc_zigzag(v);
        } else if (field == 15 && data) {
            m->has_record = 1;
            if (vc_parse(m, data, (size_t)v, 1) < 0)
                return -1;
        }
    }
    return 0;
}

static int cmd_voice_client(int argc, char **argv)
{
    static const char *const rec_types[] = {"started", "stopped", "mark", "failed"};
    double timeout_s = 60;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--timeout") == 0 && i + 1 < argc)
            timeout_s = atof(argv[++i]);
        else
            return fprintf(stderr, "live_tool voice-client: bad argument %s\n", argv[i]), 2;
    }
    rf_addr addr;
    rf_conn conn;
    if (rf_addr_parse(&addr, argv[0]) < 0)
        return fail("address");
    int connected = 0;
    for (int tries = 0; tries < 100 && !connected; tries++) {
        if (rf_conn_connect(&conn, &addr, 1000) == 0)
            connected = 1;
        else
            sleep_ms(50);
    }
    if (!connected)
        return fail("connect");
    /* Our Hello, for the server's log. */
    rf_message hello;
    uint8_t *data;
    size_t len;
    rf_message_init(&hello, RF_MSG_HELLO);
    hello.hello.version = RF_PROTOCOL_VERSION;
    snprintf(hello.hello.role, sizeof hello.hello.role, "voice-client");
    if (rf_protocol_encode(&data, &len, 0, &hello, NULL, NULL) == 0) {
        rf_conn_write(&conn, data, len);
        free(data);
    }
    size_t cap = 1 << 20, have = 0;
    uint8_t *buf = malloc(cap);
    long long frames = 0, voice = 0, visemes = 0, records = 0;
    int rc = 0;
    int64_t until = rf_protocol_mono_ns() + (int64_t)(timeout_s * 1e9);
    while (buf && rf_protocol_mono_ns() < until) {
        struct pollfd p = {conn.in_fd, POLLIN, 0};
        if (poll(&p, 1, 100) <= 0)
            continue;
        long n = rf_conn_read(&conn, buf + have, cap - have);
        if (n < 0)
            break; /* the server closed */
        int64_t recv = rf_protocol_mono_ns();
        have += (size_t)n;
        size_t at = 0;
        while (have - at >= 4) {
            uint32_t word = rf_le32_get(buf + at);
            uint32_t mlen = word & ~RF_PROTOCOL_IMAGE_BIT;
            if (mlen > cap - 4) {
                fprintf(stderr, "voice-client: a record of %u bytes\n", mlen);
                rc = 1;
                goto done;
            }
            if (have - at < 4 + (size_t)mlen)
                break;
            vc_msg m;
            memset(&m, 0, sizeof m);
            if (vc_parse(&m, buf + at + 4, mlen, 0) < 0) {
                fprintf(stderr, "voice-client: a malformed message\n");
                rc = 1;
            } else if (m.type == 2 || m.type == 3) {
                frames++;
            } else if (m.type == 1 && m.has_voice) {
                voice++;
                printf("voice %s recv_ns=%lld\n", m.voice, (long long)recv);
            } else if (m.type == 0 && m.has_viseme) {
                visemes++;
                printf("viseme %lld seq=%llu t_us=%lld due_ns=%lld recv_ns=%lld\n",
                       (long long)m.viseme, (unsigned long long)m.seq, (long long)m.t_us,
                       (long long)m.mono_ns, (long long)recv);
            } else if (m.has_record) {
                records++;
                printf("record %s frames=%llu path=%s text=%s\n",
                       m.rec_type >= 0 && m.rec_type < 4 ? rec_types[m.rec_type] : "?",
                       (unsigned long long)m.rec_frames, m.rec_path, m.rec_text);
            }
            fflush(stdout);
            at += 4 + (size_t)mlen;
        }
        memmove(buf, buf + at, have - at);
        have -= at;
    }
done:
    printf("frames=%lld voice=%lld visemes=%lld records=%lld\n", frames, voice, visemes, records);
    free(buf);
    rf_conn_close(&conn);
    return rc;
}

int main(int argc, char **argv)
{
    if (argc < 2)
        return fprintf(stderr, "usage: live_tool VERB ...\n"), 2;
    const char *verb = argv[1];
    if (strcmp(verb, "client") == 0 && argc >= 3)
        return cmd_client(argc - 2, argv + 2);
    if (strcmp(verb, "vmc-send") == 0)
        return cmd_vmc_send(argc - 2, argv + 2);
    if (strcmp(verb, "kosc-send") == 0)
        return cmd_kosc_send(argc - 2, argv + 2);
    if (strcmp(verb, "fuzz-udp") == 0)
        return cmd_fuzz_udp(argc - 2, argv + 2);
    if (strcmp(verb, "fuzz-stream") == 0)
        return cmd_fuzz_stream(argc - 2, argv + 2);
    if (strcmp(verb, "encode-sample") == 0)
        return cmd_encode_sample(argc - 2, argv + 2);
    if (strcmp(verb, "decode") == 0)
        return cmd_decode(argc - 2, argv + 2);
    if (strcmp(verb, "voice-client") == 0 && argc >= 3)
        return cmd_voice_client(argc - 2, argv + 2);
    fprintf(stderr, "live_tool: unknown verb %s\n", verb);
    return 2;
}
