/*
 * test_view.c - the viewer, headless (EGL surfaceless, Mesa llvmpipe):
 * known poses rendered and the pixels checked (a figure, hands above the
 * head with the arms up, a single raised arm on the mirrored side), the
 * jaw opening the mouth, visemes moving it (the table, the blend over
 * time, the tracked face under it), the images a server gets back, a take
 * rendered to video and a contact sheet, the PNG and Y4M writers, and map
 * errors.
 *
 * Images are 320x180 to keep llvmpipe quick. Skips (77) when no GL 3.3
 * context can be had (no Mesa drivers installed).
 */
#include <limits.h>
#include <pthread.h>
#include <stdint.h>
#include <time.h>
#include <zlib.h>

#include "reflecta/error.h"
#include "reflecta/server.h"
#include "reflecta/skeleton.h"
#include "reflecta/source.h"
#include "reflecta/speech.h"
#include "reflecta/take.h"
#include "reflecta/view.h"
#include "test.h"

enum { W = 320, H = 180 };

/* ---- poses and pictures ---- */

enum { POSE_T = 0, POSE_ARMS_UP = 1, POSE_LEFT_UP = 2 };

/* p turned a quarter about +Z around c, upwards for the left arm (s = 1,
 * +X to +Y) or the right one (s = -1, -X to +Y). */
static rf_vec3 turn_up(rf_vec3 p, rf_vec3 c, float s)
{
    rf_vec3 d = rf_vec3_sub(p, c);
    return rf_vec3_add(c, rf_vec3_make(-s * d.y, s * d.x, d.z));
}

/* A frame of one tracked body in a pose, Kinect camera space 2.5 m from
 * the sensor (positions only, as a position-only tracker gives), and a
 * face with JawOpen at jaw (raw Kinect units). */
static void make_frame(rf_frame *f, int pose, float jaw)
{
    static const int left[] = {RF_KJ_ELBOW_LEFT, RF_KJ_WRIST_LEFT, RF_KJ_HAND_LEFT,
                               RF_KJ_HAND_TIP_LEFT, RF_KJ_THUMB_LEFT};
    static const int right[] = {RF_KJ_ELBOW_RIGHT, RF_KJ_WRIST_RIGHT, RF_KJ_HAND_RIGHT,
                                RF_KJ_HAND_TIP_RIGHT, RF_KJ_THUMB_RIGHT};
    rf_vec3 r[RF_KJ_COUNT];
    rf_rig_template_joints(r); /* export frame: the performer's left at +X */
    for (int i = 0; i < 5 && pose != POSE_T; i++)
        r[left[i]] = turn_up(r[left[i]], r[RF_KJ_SHOULDER_LEFT], 1.0f);
    for (int i = 0; i < 5 && pose == POSE_ARMS_UP; i++)
        r[right[i]] = turn_up(r[right[i]], r[RF_KJ_SHOULDER_RIGHT], -1.0f);
    rf_frame_clear(f);
    f->flags = RF_FRAME_BODY | RF_FRAME_FACE;
    rf_body *b = rf_frame_add_body(f, 7);
    b->state = RF_TRACK_TRACKED;
    for (int j = 0; j < RF_KJ_COUNT; j++) {
        /* Export frame to camera space is its own inverse: (-x, y, -z). */
        b->joints[j].pos = rf_vec3_make(-r[j].x, r[j].y + 0.1f, 2.5f - r[j].z);
        b->joints[j].state = RF_TRACK_TRACKED;
        b->joints[j].flags = 0;
    }
    memset(f->face.weights, 0, sizeof f->face.weights);
    f->face.weights[RF_KF_JAW_OPEN] = jaw;
    f->face.has_head = 0;
    f->face.quality = 1.0f;
}

typedef struct {
    int top, bottom, left, right;
    long count;
} box;

/* Bounds of the avatar's pixels (alpha 255). */
static box opaque_box(const uint8_t *px)
{
    box b = {H, -1, W, -1, 0};
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            if (px[4 * (y * W + x) + 3] == 255) {
                b.count++;
                b.top = y < b.top ? y : b.top;
                b.bottom = y > b.bottom ? y : b.bottom;
                b.left = x < b.left ? x : b.left;
                b.right = x > b.right ? x : b.right;
            }
    return b;
}

/* Avatar pixels above row `row` in columns [x0, x1). */
static long opaque_above(const uint8_t *px, int row, int x0, int x1)
{
    long n = 0;
    for (int y = 0; y < row; y++)
        for (int x = x0; x < x1; x++)
            n += px[4 * (y * W + x) + 3] == 255;
    return n;
}

typedef struct {
    long changed, sx, sy, upper;
} pixel_diff;

/* Pixels of a and b more than over apart (summed over B, G, R): how many,
 * the sums of their coordinates and how many are in the upper half. */
static pixel_diff image_diff_over(const uint8_t *a, const uint8_t *b, int over)
{
    pixel_diff d = {0, 0, 0, 0};
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            const uint8_t *p = &a[4 * (y * W + x)], *q = &b[4 * (y * W + x)];
            if (abs(p[0] - q[0]) + abs(p[1] - q[1]) + abs(p[2] - q[2]) > over) {
                d.changed++;
                d.sx += x;
                d.sy += y;
                d.upper += y < H / 2;
            }
        }
    return d;
}

static pixel_diff image_diff(const uint8_t *a, const uint8_t *b)
{
    return image_diff_over(a, b, 60);
}

/* The head fills the frame, centred; the change is a patch in the middle
 * of its lower half (the mouth) and nothing above the middle. */
static void check_mouth_change(pixel_diff d)
{
    CHECK(d.changed > 100);
    if (d.changed) {
        CHECK(labs(d.sx / d.changed - W / 2) < W / 12);
        CHECK(d.sy / d.changed > H / 2);
        CHECK(d.sy / d.changed < H * 4 / 5);
    }
    CHECK(d.upper == 0);
}

static int view_open(rf_view **v, int mirror, const char *avatar, const char *camera)
{
    rf_view_options o;
    rf_view_options_init(&o);
    o.mode = RF_VIEW_HEADLESS;
    o.width = W;
    o.height = H;
    o.mirror = mirror;
    o.avatar = avatar;
    o.camera = camera;
    return rf_view_create(v, &o);
}

static void render_pose(rf_view *v, const rf_take_meta *meta, rf_frame *f, int pose, float jaw,
                        uint8_t *px)
{
    make_frame(f, pose, jaw);
    CHECK(rf_view_set_frame(v, meta, f) == 0);
    CHECK(rf_view_render(v, px) == 0);
}

static rf_take_meta test_meta;
static rf_frame test_frame;
static uint8_t test_px[4][W * H * 4];

/* ---- tests ---- */

static void test_rest(void)
{
    rf_view *v = NULL;
    REQUIRE(view_open(&v, 1, NULL, NULL) == 0);
    CHECK(strstr(rf_view_renderer(v), "EGL surfaceless") != NULL);
    CHECK(!rf_view_has_window(v));
    CHECK(rf_view_render(v, test_px[0]) == 0);
    box b = opaque_box(test_px[0]);
    /* A standing figure, centred, the background transparent. */
    CHECK(b.count > W * H / 40);
    CHECK(b.bottom - b.top > H / 2);
    CHECK(abs((b.left + b.right) / 2 - W / 2) < W / 20);
    CHECK(test_px[0][3] == 0);
    CHECK(test_px[0][4 * (W * H - 1) + 3] == 0);
    for (size_t i = 0; i < (size_t)W * H; i++)
        if (test_px[0][4 * i + 3] != 0 && test_px[0][4 * i + 3] != 255) {
            CHECK(0 && "alpha is binary");
            break;
        }
    CHECK(rf_view_camera(v, "sideways") == RF_EINVAL);
    rf_view_free(v);
}

static void test_poses_mirrored(void)
{
    rf_view *v = NULL;
    REQUIRE(view_open(&v, 1, NULL, NULL) == 0);
    render_pose(v, &test_meta, &test_frame, POSE_T, 0, test_px[0]);
    render_pose(v, &test_meta, &test_frame, POSE_ARMS_UP, 0, test_px[1]);
    render_pose(v, &test_meta, &test_frame, POSE_LEFT_UP, 0, test_px[2]);
    box t = opaque_box(test_px[0]), up = opaque_box(test_px[1]);
    int mid = (t.left + t.right) / 2, head = t.top;
    /* T-pose: the arms span about the height. */
    CHECK(t.right - t.left > (t.bottom - t.top) * 3 / 4);
    /* Both arms up: hands above the head on both sides, narrower. */
    CHECK(up.top < head - 4);
    CHECK(opaque_above(test_px[1], head - 2, 0, mid) > 20);
    CHECK(opaque_above(test_px[1], head - 2, mid, W) > 20);
    CHECK(up.right - up.left < (t.right - t.left) / 2);
    /* The performer's left arm up: mirrored, the avatar's right arm, on
     * the image's left, and nothing above the head on the right. */
    CHECK(opaque_above(test_px[2], head - 2, 0, mid) > 20);
    CHECK(opaque_above(test_px[2], head - 2, mid, W) == 0);
    /* ... and its other arm still out to the right. */
    CHECK(opaque_box(test_px[2]).right > t.right - 4);
    rf_view_free(v);
}

static void test_poses_not_mirrored(void)
{
    rf_view *v = NULL;
    REQUIRE(view_open(&v, 0, NULL, NULL) == 0);
    render_pose(v, &test_meta, &test_frame, POSE_T, 0, test_px[0]);
    render_pose(v, &test_meta, &test_frame, POSE_LEFT_UP, 0, test_px[2]);
    box t = opaque_box(test_px[0]);
    int mid = (t.left + t.right) / 2, head = t.top;
    /* The avatar faces the camera: its own left arm is on the image's right. */
    CHECK(opaque_above(test_px[2], head - 2, mid, W) > 20);
    CHECK(opaque_above(test_px[2], head - 2, 0, mid) == 0);
    rf_view_free(v);
}

/* Face framing: JawOpen at 0, at its calibrated max (0.4: Jaw_Down 100)
 * and at 0 again, on a built-in avatar. */
static void face_jaw(const char *avatar)
{
    rf_view *v = NULL;
    REQUIRE(view_open(&v, 1, avatar, "face") == 0);
    render_pose(v, &test_meta, &test_frame, POSE_T, 0.0f, test_px[0]);
    render_pose(v, &test_meta, &test_frame, POSE_T, 0.4f, test_px[1]); /* the calibrated max */
    render_pose(v, &test_meta, &test_frame, POSE_T, 0.0f, test_px[2]);
    box head = opaque_box(test_px[0]);
    CHECK(head.bottom - head.top > H * 3 / 4);
    /* The open mouth darkens a patch in the middle of the lower half. */
    check_mouth_change(image_diff(test_px[0], test_px[1]));
    /* Closing it again gives the first image back. */
    CHECK(memcmp(test_px[0], test_px[2], sizeof test_px[0]) == 0);
    rf_view_free(v);
}

/* The library's mannequin (the default) and the viewer's drawn figure. */
static void test_face_jaw(void)
{
    face_jaw(NULL);
    face_jaw("figure");
}

/* A face of VRM presets (a VMC sender's "A" as aa), alone or in a VMC
 * sender's mixed set (ARKit 52 + VRM), moves the mouth as the Kinect
 * JawOpen does, and closes again; blink shuts the figure's eyes (the
 * upper half). */
static void face_set(const char *avatar, int mixed)
{
    rf_view *v = NULL;
    rf_take_meta m;
    if (mixed)
        rf_source_vmc_meta(&m);
    else {
        m = test_meta;
        rf_take_meta_set_face(&m, RF_FACE_VRM);
    }
    int aa = -1, blink = -1;
    for (size_t i = 0; i < m.face_channel_count; i++) {
        aa = strcmp(m.face_channel_names[i], "aa") == 0 ? (int)i : aa;
        blink = strcmp(m.face_channel_names[i], "blink") == 0 ? (int)i : blink;
    }
    REQUIRE(aa >= 0);
    REQUIRE(blink >= 0);
    REQUIRE(view_open(&v, 1, avatar, "face") == 0);
    make_frame(&test_frame, POSE_T, 0.0f);
    CHECK(rf_view_set_frame(v, &m, &test_frame) == 0);
    CHECK(rf_view_render(v, test_px[0]) == 0);
    test_frame.face.weights[aa] = 1.0f;
    CHECK(rf_view_set_frame(v, &m, &test_frame) == 0);
    CHECK(rf_view_render(v, test_px[1]) == 0);
    check_mouth_change(image_diff(test_px[0], test_px[1]));
    test_frame.face.weights[aa] = 0.0f;
    test_frame.face.weights[blink] = 1.0f;
    CHECK(rf_view_set_frame(v, &m, &test_frame) == 0);
    CHECK(rf_view_render(v, test_px[2]) == 0);
    pixel_diff d = image_diff(test_px[0], test_px[2]);
    printf("  %s%s: blink changes %ld pixels, %ld in the upper half\n",
           avatar ? avatar : "mannequin", mixed ? " (mixed)" : "", d.changed, d.upper);
    /* The drawn figure's lids show from the front; the mannequin's closed
     * eyes (both at once) change no pixel at this size, so only the mouth
     * is checked there. */
    if (avatar) {
        CHECK(d.changed > 20);
        CHECK(d.upper > 0);
    }
    test_frame.face.weights[blink] = 0.0f;
    CHECK(rf_view_set_frame(v, &m, &test_frame) == 0);
    CHECK(rf_view_render(v, test_px[3]) == 0);
    CHECK(memcmp(test_px[0], test_px[3], sizeof test_px[0]) == 0);
    rf_view_free(v);
}

static void test_face_sets(void)
{
    face_set(NULL, 0);
    face_set(NULL, 1);
    face_set("figure", 0);
    face_set("figure", 1);
}

/* ---- visemes ---- */

#define MS 1000000LL /* nanoseconds */

static void test_viseme_table(void)
{
    float row[RF_VISEME_COUNT][RF_VIEW_MOUTH_COUNT];
    enum { JAW = RF_VIEW_MOUTH_JAW_OPEN };
    for (int id = 0; id < RF_VISEME_COUNT; id++) {
        for (int m = 0; m < RF_VIEW_MOUTH_COUNT; m++)
            row[id][m] = -1.0f;
        CHECK(rf_view_viseme_shape(row[id], id) == 0);
        float sum = 0.0f;
        int in_range = 1;
        for (int m = 0; m < RF_VIEW_MOUTH_COUNT; m++) {
            in_range &= row[id][m] >= 0.0f && row[id][m] <= 1.0f;
            sum += row[id][m];
        }
        CHECK(in_range);
        /* Silence is the rest; every sound has a shape of its own. */
        if (id == RF_VISEME_SILENCE)
            CHECK(sum == 0.0f);
        else
            CHECK(sum > 0.0f);
    }
    /* The open vowel opens the jaw most, and wide. */
    CHECK(row[RF_VISEME_AA][JAW] >= 0.6f);
    for (int id = 0; id < RF_VISEME_COUNT; id++)
        if (id != RF_VISEME_AA)
            CHECK(row[id][JAW] < row[RF_VISEME_AA][JAW]);
    CHECK(row[RF_VISEME_AE_AX_AH][JAW] > row[RF_VISEME_Y_IY_IH_IX][JAW]);
    /* p, b, m: the jaw shut, the lips pressed. */
    CHECK(row[RF_VISEME_P_B_M][JAW] == 0.0f);
    CHECK(row[RF_VISEME_P_B_M][RF_VIEW_MOUTH_CLOSE] >= 0.5f);
    /* f, v: nearly shut, the lower lip under the teeth. */
    CHECK(row[RF_VISEME_F_V][JAW] < 0.1f);
    CHECK(row[RF_VISEME_F_V][RF_VIEW_MOUTH_LIP_BITE] >= 0.5f);
    /* w, uw: rounded lips, little jaw; s: lips wide. */
    CHECK(row[RF_VISEME_W_UW][RF_VIEW_MOUTH_PUCKER] >= 0.5f);
    CHECK(row[RF_VISEME_W_UW][JAW] < 0.2f);
    CHECK(row[RF_VISEME_S_Z][RF_VIEW_MOUTH_STRETCH] > 0.0f);
    /* Ids outside 0..21: an error, out untouched. */
    const int bad[] = {-1, RF_VISEME_COUNT, 1000, INT_MIN, INT_MAX};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        float out[RF_VIEW_MOUTH_COUNT];
        for (int m = 0; m < RF_VIEW_MOUTH_COUNT; m++)
            out[m] = 7.0f;
        CHECK(rf_view_viseme_shape(out, bad[i]) == RF_EINVAL);
        int kept = 1;
        for (int m = 0; m < RF_VIEW_MOUTH_COUNT; m++)
            kept &= out[m] == 7.0f;
        CHECK(kept);
    }
    rf_error_clear();
}

static uint8_t vis_px[6][W * H * 4];

/* Renders the avatar as the mouth is at time t (ns). */
static void render_at(rf_view *v, int64_t t, uint8_t *px)
{
    rf_view_set_time(v, t);
    CHECK(rf_view_render(v, px) == 0);
}

static int same_image(const uint8_t *a, const uint8_t *b)
{
    return memcmp(a, b, (size_t)W * H * 4) == 0;
}

/* Visemes on a built-in avatar, face framed, no tracked mouth: AA opens
 * the mouth like the jaw does, p/b/m and f/v do not open it, and the blend
 * eases in over 50 ms and back to rest 250 ms after the last viseme. */
static void viseme_mouth(const char *avatar)
{
    rf_view *v = NULL;
    REQUIRE(view_open(&v, 1, avatar, "face") == 0);
    const int64_t t0 = 10000 * MS;
    render_pose(v, &test_meta, &test_frame, POSE_T, 0.0f, vis_px[0]); /* at rest */
    CHECK(rf_view_set_viseme(v, RF_VISEME_AA, t0) == 0);
    render_at(v, t0 + 25 * MS, vis_px[1]);  /* half way */
    render_at(v, t0 + 100 * MS, vis_px[2]); /* there */
    pixel_diff aa = image_diff(vis_px[0], vis_px[2]);
    printf("  %s: AA changes %ld mouth pixels\n", avatar ? avatar : "mannequin", aa.changed);
    check_mouth_change(aa);
    CHECK(!same_image(vis_px[1], vis_px[0]));
    CHECK(!same_image(vis_px[1], vis_px[2]));
    render_at(v, t0 + 60 * MS, vis_px[1]); /* eased in by 50 ms */
    CHECK(same_image(vis_px[1], vis_px[2]));
    /* Another AA at 200 ms holds it open past the first one's 300 ms. */
    CHECK(rf_view_set_viseme(v, RF_VISEME_AA, t0 + 200 * MS) == 0);
    render_at(v, t0 + 400 * MS, vis_px[1]);
    CHECK(same_image(vis_px[1], vis_px[2]));
    /* 260 ms after it, closing; 300 ms after it, at rest. */
    render_at(v, t0 + 460 * MS, vis_px[1]);
    CHECK(!same_image(vis_px[1], vis_px[0]));
    CHECK(!same_image(vis_px[1], vis_px[2]));
    render_at(v, t0 + 500 * MS, vis_px[1]);
    CHECK(same_image(vis_px[1], vis_px[0]));
    /* p/b/m and f/v keep the mouth about shut: a small part of AA's change. */
    const int closed[] = {RF_VISEME_P_B_M, RF_VISEME_F_V};
    for (int i = 0; i < 2; i++) {
        int64_t t = t0 + (1000 + 1000 * i) * MS;
        CHECK(rf_view_set_viseme(v, closed[i], t) == 0);
        render_at(v, t + 100 * MS, vis_px[3]);
        pixel_diff d = image_diff(vis_px[0], vis_px[3]);
        printf("  %s: viseme %d changes %ld pixels\n", avatar ? avatar : "mannequin", closed[i],
               d.changed);
        CHECK(d.changed * 5 < aa.changed);
        if (closed[i] == RF_VISEME_P_B_M)
            CHECK(same_image(vis_px[0], vis_px[3])); /* the built-ins' closed mouth is the rest */
    }
    /* A viseme nobody looked at in time: seen late, the mouth is at rest. */
    CHECK(rf_view_set_viseme(v, RF_VISEME_AA, t0 + 5000 * MS) == 0);
    render_at(v, t0 + 9000 * MS, vis_px[1]);
    CHECK(same_image(vis_px[1], vis_px[0]));
    /* Ids outside 0..21 are refused and move nothing. */
    CHECK(rf_view_set_viseme(v, RF_VISEME_COUNT, t0 + 9000 * MS) == RF_EINVAL);
    CHECK(rf_view_set_viseme(v, -1, t0 + 9000 * MS) == RF_EINVAL);
    CHECK(rf_view_set_viseme(v, INT_MAX, t0 + 9000 * MS) == RF_EINVAL);
    rf_error_clear();
    render_at(v, t0 + 9100 * MS, vis_px[1]);
    CHECK(same_image(vis_px[1], vis_px[0]));
    /* A time before the latest counts as the latest: no going back. */
    render_at(v, t0, vis_px[1]);
    CHECK(same_image(vis_px[1], vis_px[0]));
    rf_view_free(v);
}

static void test_viseme_mouth(void)
{
    viseme_mouth(NULL);
    viseme_mouth("figure");
}

/* A tracked face with the jaw open and the left eye closed: while the
 * avatar speaks p/b/m the visemes have the mouth (shut) and the eye stays
 * tracked; after the silence the tracked mouth is back. */
static void viseme_over_face(const char *avatar)
{
    rf_view *v = NULL;
    REQUIRE(view_open(&v, 1, avatar, "face") == 0);
    const int64_t t0 = 1000 * MS;
    make_frame(&test_frame, POSE_T, 0.0f);
    test_frame.face.weights[RF_KF_LEFT_EYE_CLOSED] = 1.0f;
    CHECK(rf_view_set_frame(v, &test_meta, &test_frame) == 0);
    render_at(v, t0, vis_px[0]); /* eye closed, mouth shut */
    make_frame(&test_frame, POSE_T, 0.0f);
    CHECK(rf_view_set_frame(v, &test_meta, &test_frame) == 0);
    render_at(v, t0, vis_px[1]); /* eye open, mouth shut */
    pixel_diff eye = image_diff_over(vis_px[0], vis_px[1], 0);
    printf("  %s: the closed eye changes %ld pixels, %ld in the upper half\n",
           avatar ? avatar : "mannequin", eye.changed, eye.upper);
    CHECK(eye.upper > 0); /* the eye shows */
    make_frame(&test_frame, POSE_T, 0.4f);
    test_frame.face.weights[RF_KF_LEFT_EYE_CLOSED] = 1.0f;
    CHECK(rf_view_set_frame(v, &test_meta, &test_frame) == 0);
    render_at(v, t0, vis_px[2]); /* eye closed, mouth open */
    check_mouth_change(image_diff(vis_px[0], vis_px[2]));
    /* Speaking: the tracked open mouth is shut by p/b/m, the eye stays
     * closed, and new tracked frames do not take the mouth back. */
    CHECK(rf_view_set_viseme(v, RF_VISEME_P_B_M, t0) == 0);
    render_at(v, t0 + 100 * MS, vis_px[3]);
    CHECK(same_image(vis_px[3], vis_px[0]));
    CHECK(rf_view_set_frame(v, &test_meta, &test_frame) == 0);
    render_at(v, t0 + 150 * MS, vis_px[3]);
    CHECK(same_image(vis_px[3], vis_px[0]));
    /* 300 ms after the viseme: the tracked face has the mouth again. */
    render_at(v, t0 + 300 * MS, vis_px[3]);
    CHECK(same_image(vis_px[3], vis_px[2]));
    /* A reset drops a viseme under way with the tracked face. */
    CHECK(rf_view_set_viseme(v, RF_VISEME_AA, t0 + 400 * MS) == 0);
    render_at(v, t0 + 500 * MS, vis_px[3]);
    rf_view_reset(v);
    make_frame(&test_frame, POSE_T, 0.0f);
    CHECK(rf_view_set_frame(v, &test_meta, &test_frame) == 0);
    render_at(v, t0 + 510 * MS, vis_px[4]);
    CHECK(same_image(vis_px[4], vis_px[1]));
    rf_view_free(v);
}

static void test_viseme_over_face(void)
{
    viseme_over_face(NULL);
    viseme_over_face("figure");
}

static void test_robot(void)
{
    char path[1024];
    if (!test_shared_path(path, sizeof path, "gltf/RobotExpressive.glb")) {
        printf("skipped test_robot: no RobotExpressive.glb\n");
        return;
    }
    rf_view *v = NULL;
    REQUIRE(view_open(&v, 1, path, NULL) == 0);
    render_pose(v, &test_meta, &test_frame, POSE_T, 0, test_px[0]);
    render_pose(v, &test_meta, &test_frame, POSE_ARMS_UP, 0.4f, test_px[1]);
    render_pose(v, &test_meta, &test_frame, POSE_LEFT_UP, 0, test_px[2]);
    box t = opaque_box(test_px[0]), up = opaque_box(test_px[1]);
    int mid = (t.left + t.right) / 2;
    CHECK(t.count > W * H / 20);
    /* T-pose from the skin's bind pose: the arms out wider than the head. */
    CHECK(t.right - t.left > (t.bottom - t.top));
    CHECK(up.top < t.top - 2);
    CHECK(up.right - up.left < (t.right - t.left) * 2 / 3);
    CHECK(opaque_above(test_px[2], t.top - 1, 0, mid) > 10);
    CHECK(opaque_above(test_px[2], t.top - 1, mid, W) == 0);
    rf_view_free(v);
}

static void test_map_errors(void)
{
    char map[1024], robot[1024];
    if (!test_shared_path(robot, sizeof robot, "gltf/RobotExpressive.glb"))
        return;
    test_tmp_path(map, sizeof map, "view_bad.map");
    const char *text = "reflecta-avatar-map 1\nbone Hips Body\nbone LeftElbow UpperArmL\n";
    test_write_bytes(map, text, strlen(text));
    rf_view_options o;
    rf_view_options_init(&o);
    o.mode = RF_VIEW_HEADLESS;
    o.width = W;
    o.height = H;
    o.avatar = robot;
    o.avatar_map = map;
    rf_view *v = NULL;
    CHECK(rf_view_create(&v, &o) == RF_EPARSE);
    CHECK(v == NULL);
    CHECK(rf_error_last()->line == 3);
    CHECK(rf_error_last()->column == 6);
    text = "reflecta-avatar-map 1\nbone Head NoSuchNode\n";
    test_write_bytes(map, text, strlen(text));
    CHECK(rf_view_create(&v, &o) == RF_ENOTFOUND);
    CHECK(v == NULL);
    CHECK(rf_error_last()->line == 2);
    text = "bone Head Head\n";
    test_write_bytes(map, text, strlen(text));
    CHECK(rf_view_create(&v, &o) == RF_EPARSE);
    CHECK(rf_error_last()->line == 1);
    text = "reflecta-avatar-map 1\nturn left\n";
    test_write_bytes(map, text, strlen(text));
    CHECK(rf_view_create(&v, &o) == RF_EPARSE);
    CHECK(rf_error_last()->line == 2);
    /* A map that maps nothing, and an avatar without Mecanim names. */
    text = "reflecta-avatar-map 1\n# nothing\n";
    test_write_bytes(map, text, strlen(text));
    CHECK(rf_view_create(&v, &o) == RF_ENOTFOUND);
    CHECK(v == NULL);
    char cesium[1024];
    if (test_shared_path(cesium, sizeof cesium, "gltf/CesiumMan_embedded.gltf")) {
        o.avatar = cesium;
        o.avatar_map = NULL;
        CHECK(rf_view_create(&v, &o) == RF_ENOTFOUND);
        CHECK(v == NULL);
    }
    o.avatar = "/nonexistent/avatar.glb";
    o.avatar_map = NULL;
    CHECK(rf_view_create(&v, &o) == RF_EFORMAT);
    CHECK(v == NULL);
}

/* The map's turn: the robot turned a quarter shows its side, narrower. */
static void test_map_turn(void)
{
    char robot[1024], map[1024], src[1024];
    if (!test_shared_path(robot, sizeof robot, "gltf/RobotExpressive.glb"))
        return;
    /* The shipped map, from the source tree (tests/data is in it). */
    char data[1024];
    test_data_path(data, sizeof data, "../../data/avatars/robotexpressive.map");
    snprintf(src, sizeof src, "%s", data);
    size_t len = 0;
    char *text = test_slurp(src, &len);
    if (!text) {
        printf("skipped test_map_turn: no %s\n", src);
        return;
    }
    test_tmp_path(map, sizeof map, "view_turn.map");
    FILE *f = fopen(map, "wb");
    REQUIRE(f);
    fwrite(text, 1, len, f);
    fputs("turn 90\n", f);
    fclose(f);
    free(text);
    rf_view *front = NULL, *side = NULL;
    REQUIRE(view_open(&front, 1, robot, NULL) == 0);
    rf_view_options o;
    rf_view_options_init(&o);
    o.mode = RF_VIEW_HEADLESS;
    o.width = W;
    o.height = H;
    o.avatar = robot;
    o.avatar_map = map;
    CHECK(rf_view_create(&side, &o) == 0);
    if (side) {
        CHECK(rf_view_render(front, test_px[0]) == 0);
        CHECK(rf_view_render(side, test_px[1]) == 0);
        box a = opaque_box(test_px[0]), b = opaque_box(test_px[1]);
        CHECK(b.right - b.left < (a.right - a.left) / 2);
        rf_view_free(side);
    }
    rf_view_free(front);
}

/* ---- image files ---- */

static uint32_t be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static void test_png(void)
{
    enum { PW = 7, PH = 5 };
    uint8_t img[PW * PH * 4];
    for (int i = 0; i < PW * PH; i++) {
        img[4 * i] = (uint8_t)(i * 7);       /* B */
        img[4 * i + 1] = (uint8_t)(i * 3);   /* G */
        img[4 * i + 2] = (uint8_t)(255 - i); /* R */
        img[4 * i + 3] = 255;
    }
    char path[1024];
    test_tmp_path(path, sizeof path, "view_test.png");
    REQUIRE(rf_view_write_png(path, img, PW, PH) == 0);
    size_t len = 0;
    uint8_t *f = (uint8_t *)test_slurp(path, &len);
    REQUIRE(f);
    REQUIRE(len > 8 + 25 + 12 + 12);
    CHECK(memcmp(f, "\x89PNG\r\n\x1a\n", 8) == 0);
    CHECK(be32(f + 8) == 13);
    CHECK(memcmp(f + 12, "IHDR", 4) == 0);
    CHECK(be32(f + 16) == PW);
    CHECK(be32(f + 20) == PH);
    CHECK(f[24] == 8);
    CHECK(f[25] == 2);
    CHECK(be32(f + 29) == (uint32_t)crc32(crc32(0, NULL, 0), f + 12, 17));
    uint32_t zlen = be32(f + 33);
    REQUIRE(memcmp(f + 37, "IDAT", 4) == 0);
    REQUIRE(41 + (size_t)zlen + 4 + 12 <= len);
    uint8_t raw[PH * (1 + 3 * PW)];
    uLongf rlen = sizeof raw;
    REQUIRE(uncompress(raw, &rlen, f + 41, zlen) == Z_OK);
    REQUIRE(rlen == sizeof raw);
    int same = 1;
    for (int y = 0; y < PH; y++) {
        const uint8_t *r = raw + y * (1 + 3 * PW);
        CHECK(r[0] == 1); /* Sub filter */
        uint8_t prev[3] = {0, 0, 0};
        for (int x = 0; x < PW; x++)
            for (int c = 0; c < 3; c++) {
                uint8_t v = (uint8_t)(r[1 + 3 * x + c] + prev[c]);
                prev[c] = v;
                same &= v == img[4 * (y * PW + x) + 2 - c];
            }
    }
    CHECK(same);
    CHECK(memcmp(f + len - 8, "IEND", 4) == 0);
    free(f);
}

static void test_y4m(void)
{
    enum { YW = 4, YH = 2 };
    uint8_t img[YW * YH * 4];
    memset(img, 255, sizeof img); /* white */
    for (int i = 0; i < 2; i++) { /* two black pixels on the left of row 0 */
        img[4 * i] = img[4 * i + 1] = img[4 * i + 2] = 0;
    }
    char path[1024];
    test_tmp_path(path, sizeof path, "view_test.y4m");
    rf_view_y4m *y = NULL;
    REQUIRE(rf_view_y4m_open(&y, path, YW, YH, 25) == 0);
    CHECK(rf_view_y4m_write(y, img) == 0);
    CHECK(rf_view_y4m_write(y, img) == 0);
    CHECK(rf_view_y4m_close(y) == 0);
    size_t len = 0;
    char *f = test_slurp(path, &len);
    REQUIRE(f);
    const char *head = "YUV4MPEG2 W4 H2 F25:1 Ip A1:1 C420jpeg XYSCSS=420JPEG\n";
    size_t hl = strlen(head), fl = 6 + YW * YH + 2 * (YW / 2) * (YH / 2);
    CHECK(len == hl + 2 * fl);
    CHECK(strncmp(f, head, hl) == 0);
    const uint8_t *p = (const uint8_t *)f + hl + 6;
    CHECK(p[0] == 16);
    CHECK(p[1] == 16);
    CHECK(p[2] == 235);
    CHECK(p[4] == 235); /* Y */
    CHECK(p[8] == 128);
    CHECK(p[9] == 128);
    CHECK(p[10] == 128); /* grey: U */
    free(f);
    CHECK(rf_view_y4m_open(&y, path, 0, 2, 25) == RF_EINVAL);
}

/* ---- a take, and a server ---- */

static void test_take(void)
{
    char take[1024], y4m[1024], sheet[1024];
    test_data_path(take, sizeof take, "Ges01_wavehand.csv");
    test_tmp_path(y4m, sizeof y4m, "view_take.y4m");
    test_tmp_path(sheet, sizeof sheet, "view_take.png");
    rf_view_options o;
    rf_view_options_init(&o);
    o.width = W;
    o.height = H;
    rf_view_take_stats st;
    REQUIRE(rf_view_render_take(take, &o, 6, y4m, sheet, &st) == 0);
    CHECK(st.frames == 6);
    CHECK(st.fps > 0);
    CHECK(st.take_s > 1.0);
    size_t len = 0;
    char *f = test_slurp(y4m, &len);
    REQUIRE(f);
    const char *nl = strchr(f, '\n');
    REQUIRE(nl);
    size_t hl = (size_t)(nl - f) + 1;
    CHECK(len == hl + 6 * (6 + W * H + 2 * (W / 2) * (H / 2)));
    free(f);
    f = test_slurp(sheet, &len);
    REQUIRE(f);
    REQUIRE(len > 33);
    /* 6 tiles: 4 columns, 2 rows of quarter-size images with 4-pixel gaps. */
    CHECK(be32((const uint8_t *)f + 16) == 4 * (W / 4) + 5 * 4);
    CHECK(be32((const uint8_t *)f + 20) == 2 * (H / 4) + 3 * 4);
    free(f);
    CHECK(rf_view_render_take("/nonexistent.csv", &o, 1, NULL, NULL, NULL) < 0);
}

static void *server_main(void *arg)
{
    rf_server_run(arg);
    return NULL;
}

static void test_live(void)
{
    char sock[1024], addr[1100], y4m[1024], last[1024];
    test_tmp_path(sock, sizeof sock, "view_live.sock");
    test_tmp_path(y4m, sizeof y4m, "view_live.y4m");
    test_tmp_path(last, sizeof last, "view_live.png");
    snprintf(addr, sizeof addr, "unix:%s", sock);
    rf_server_options so;
    rf_server_options_init(&so);
    so.listen = addr;
    so.frames_out = y4m;
    so.timeout_s = 60;
    so.log = fopen("/dev/null", "w");
    rf_server *s = NULL;
    REQUIRE(rf_server_create(&s, "synthetic:fps=30", &so) == 0);
    pthread_t th;
    REQUIRE(pthread_create(&th, NULL, server_main, s) == 0);
    rf_view_options o;
    rf_view_options_init(&o);
    o.mode = RF_VIEW_HEADLESS;
    o.width = W;
    o.height = H;
    rf_view_run_options run;
    rf_view_run_options_init(&run);
    run.addr = addr;
    run.frames = 12;
    run.timeout_s = 30;
    run.last_png = last;
    rf_view_run_stats st;
    int rc = rf_view_run(&o, &run, &st);
    CHECK(rc == 0);
    CHECK(st.rendered == 12);
    CHECK(st.received > 0);
    /* Give the server a moment to read the last image, then stop it. */
    for (int i = 0; i < 100; i++) {
        rf_server_stats ss;
        rf_server_stats_get(s, &ss);
        if (ss.images >= st.rendered)
            break;
        nanosleep(&(struct timespec){0, 20000000}, NULL);
    }
    rf_server_stop(s);
    pthread_join(th, NULL);
    rf_server_stats ss;
    rf_server_stats_get(s, &ss);
    rf_server_free(s);
    if (so.log)
        fclose(so.log);
    CHECK(ss.images == 12);
    CHECK(ss.images_written >= 1);
    /* The last image the server wrote (4:4:4, BT.601) shows a figure:
     * luma well above the background's in part of the frame. */
    size_t len = 0;
    char *f = test_slurp(y4m, &len);
    REQUIRE(f);
    REQUIRE(len > (size_t)W * H * 3);
    const uint8_t *yp = (const uint8_t *)f + len - (size_t)W * H * 3;
    CHECK(memcmp(yp - 6, "FRAME\n", 6) == 0);
    long bright = 0;
    for (size_t i = 0; i < (size_t)W * H; i++)
        bright += yp[i] > 100;
    CHECK(bright > W * H / 50);
    CHECK(strncmp(f, "YUV4MPEG2 W320 H180", 19) == 0);
    free(f);
    f = test_slurp(last, &len);
    CHECK(f);
    CHECK(len > 8);
    CHECK(memcmp(f, "\x89PNG", 4) == 0);
    free(f);
    /* No server: a clear error, not a hang. */
    snprintf(addr, sizeof addr, "unix:%s.none", sock);
    CHECK(rf_view_run(&o, &run, NULL) == RF_EIO);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    rf_take_meta_init_kinect(&test_meta);
    rf_take_meta_set_face(&test_meta, RF_FACE_KINECT17);
    if (rf_frame_init(&test_frame, RF_KJ_COUNT) < 0)
        return 1;
    rf_view *probe = NULL;
    if (view_open(&probe, 1, NULL, NULL) < 0) {
        char buf[512];
        printf("no OpenGL: %s\n", rf_error_format(buf, sizeof buf));
        TEST_SKIP("no GL 3.3 context (EGL surfaceless)");
    }
    rf_view_free(probe);
    RUN(test_rest);
    RUN(test_poses_mirrored);
    RUN(test_poses_not_mirrored);
    RUN(test_face_jaw);
    RUN(test_face_sets);
    RUN(test_viseme_table);
    RUN(test_viseme_mouth);
    RUN(test_viseme_over_face);
    RUN(test_robot);
    RUN(test_map_errors);
    RUN(test_map_turn);
    RUN(test_png);
    RUN(test_y4m);
    RUN(test_take);
    RUN(test_live);
    rf_frame_dispose(&test_frame);
    return TEST_EXIT();
}
