/*
 * test_bvh.c - the BVH module: parsing what exists in the wild (the
 * vendored fixture tests/data/small.bvh, the CMU files in $RF_SHARED_DATA
 * when present), numbers against strtod, the writer against printf, read ->
 * write -> read, forward kinematics against hand-computed poses, bad input
 * with its line numbers, and the take reader.
 */
#include <stdint.h>
#include <sys/stat.h>

#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/take.h"
#include "test.h"

#define DEG (RF_PI / 180.0)

/* ---- helpers ---- */

static char *read_text(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    rewind(f);
    char *buf = malloc((size_t)n + 1);
    if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(f);
    if (buf) {
        buf[n] = '\0';
        *len = (size_t)n;
    }
    return buf;
}

static int parse_str(rf_bvh *out, const char *text)
{
    return rf_bvh_parse(out, text, strlen(text), "mem.bvh");
}

static int find_joint(const rf_bvh *b, const char *name)
{
    for (size_t j = 0; j < b->joint_count; j++)
        if (strcmp(b->joints[j].name, name) == 0)
            return (int)j;
    return -1;
}

#define CHECK_VEC(v, ex, ey, ez, tol)                                                              \
    do {                                                                                           \
        CHECK_NEAR((v).x, ex, tol);                                                                \
        CHECK_NEAR((v).y, ey, tol);                                                                \
        CHECK_NEAR((v).z, ez, tol);                                                                \
    } while (0)

/* ---- the fixture ---- */

static void test_fixture_parse(void)
{
    char path[1024];
    rf_bvh b;
    test_data_path(path, sizeof path, "small.bvh");
    REQUIRE(rf_bvh_read_file(&b, path) == 0);
    REQUIRE(b.joint_count == 5);
    CHECK(strcmp(b.joints[0].name, "rig:Hips") == 0);
    CHECK(strcmp(b.joints[1].name, "rig:Spine") == 0); /* trailing spaces trimmed */
    CHECK(strcmp(b.joints[2].name, "Head") == 0);
    CHECK(strcmp(b.joints[3].name, "Head_End") == 0);
    CHECK(strcmp(b.joints[4].name, "Leg") == 0);
    CHECK(b.joints[0].parent == -1);
    CHECK(b.joints[1].parent == 0);
    CHECK(b.joints[2].parent == 1);
    CHECK(b.joints[3].parent == 2);
    CHECK(b.joints[4].parent == 0);
    CHECK(b.joints[3].is_end_site);
    CHECK(!b.joints[2].is_end_site);
    CHECK(b.joints[3].channel_count == 0);
    CHECK(b.joints[0].channel_count == 6);
    CHECK(b.joints[2].channel_count == 6);
    CHECK(b.joints[1].channel_count == 3);
    CHECK(b.joints[4].channel_count == 1);
    CHECK(b.joints[0].channels[3] == RF_BVH_ZROT);
    CHECK(b.joints[0].channels[4] == RF_BVH_XROT);
    CHECK(b.joints[0].channels[5] == RF_BVH_YROT);
    CHECK(b.joints[1].channels[0] == RF_BVH_XROT);
    CHECK(b.joints[1].channels[2] == RF_BVH_ZROT);
    CHECK(b.joints[2].channels[0] == RF_BVH_XPOS);
    CHECK(b.joints[2].channels[3] == RF_BVH_YROT);
    CHECK(b.joints[2].channels[5] == RF_BVH_XROT);
    CHECK(b.joints[0].first_channel == 0);
    CHECK(b.joints[1].first_channel == 6);
    CHECK(b.joints[2].first_channel == 9);
    CHECK(b.joints[4].first_channel == 15);
    CHECK(b.channel_count == 16);
    CHECK(b.frame_count == 3);
    CHECK_NEAR(b.frame_time, 0.0333333, 1e-12);
    CHECK_VEC(b.joints[1].offset, 1, 0, 0, 0);
    CHECK_VEC(b.joints[3].offset, 0, 0.2f, 0, 0);
    CHECK_VEC(b.joints[4].offset, 0, -0.9f, 0, 0);
    const float *r2 = b.motion + 2 * b.channel_count;
    CHECK(r2[0] == 10.0f);
    CHECK(r2[1] == 20.0f);
    CHECK(r2[2] == 30.0f);
    CHECK(r2[5] == 90.0f);
    CHECK(r2[9] == 0.5f);
    CHECK(r2[14] == 90.0f);
    CHECK(r2[15] == -90.0f);
    rf_bvh_dispose(&b);
    CHECK(b.joints == NULL);
    CHECK(b.motion == NULL);
    CHECK(b.joint_count == 0);
}

static void test_fixture_fk(void)
{
    char path[1024];
    rf_bvh b;
    rf_vec3 p[5];
    rf_quat q[5];
    const float tol = 1e-5f;
    test_data_path(path, sizeof path, "small.bvh");
    REQUIRE(rf_bvh_read_file(&b, path) == 0);

    /* Frame 0: all channels zero, the rest pose. */
    rf_bvh_fk(&b, 0, p, q);
    CHECK_VEC(p[0], 0, 0, 0, tol);
    CHECK_VEC(p[1], 1, 0, 0, tol);
    CHECK_VEC(p[2], 1, 0.5, 0, tol);
    CHECK_VEC(p[3], 1, 0.7, 0, tol);
    CHECK_VEC(p[4], 0, -0.9, 0, tol);

    /* Frame 1: 90 degrees about Z on the root moves the child offset
     * (1,0,0) to (0,1,0), and (0,v,0) to (-v,0,0). */
    rf_bvh_fk(&b, 1, p, q);
    CHECK_VEC(p[1], 0, 1, 0, tol);
    CHECK_VEC(p[2], -0.5, 1, 0, tol);
    CHECK_VEC(p[3], -0.7, 1, 0, tol);
    CHECK_VEC(p[4], 0.9, 0, 0, tol);
    CHECK_NEAR(q[0].z, sin(45 * DEG), tol);
    CHECK_NEAR(q[0].w, cos(45 * DEG), tol);

    /* Frame 2: root at (10,20,30) turned 90 about Y; the spine 90 about
     * its Z; the head moved by (0.5,0,0) on its own position channels and
     * turned 90 about X (last in its Y Z X order); the leg -90 about Z. */
    rf_bvh_fk(&b, 2, p, q);
    CHECK_VEC(p[0], 10, 20, 30, tol);
    CHECK_VEC(p[1], 10, 20, 29, tol);
    CHECK_VEC(p[2], 10, 20.5, 29.5, tol);
    CHECK_VEC(p[3], 10.2, 20.5, 29.5, tol);
    CHECK_VEC(p[4], 10, 19.1, 30, tol);
    /* Head world = Ry(90) Rz(90) Rx(90): check it on the axes. */
    rf_vec3 ax = rf_quat_rotate(q[2], rf_vec3_make(1, 0, 0));
    rf_vec3 ay = rf_quat_rotate(q[2], rf_vec3_make(0, 1, 0));
    CHECK_VEC(ax, 0, 1, 0, tol); /* Rx: x; Rz: y; Ry: y */
    CHECK_VEC(ay, 1, 0, 0, tol); /* Rx: z; Rz: z; Ry: x */

    /* The local pieces. */
    rf_vec3 t = rf_bvh_local_translation(&b, 2, 2);
    CHECK_VEC(t, 0.5, 0.5, 0, tol);
    t = rf_bvh_local_translation(&b, 2, 0);
    CHECK_VEC(t, 10, 20, 30, tol);
    /* Past the last frame: the rest pose. */
    rf_quat r = rf_bvh_local_rotation(&b, b.frame_count, 0);
    CHECK(r.x == 0);
    CHECK(r.y == 0);
    CHECK(r.z == 0);
    CHECK(r.w == 1);
    rf_bvh_fk(&b, b.frame_count, p, NULL);
    CHECK_VEC(p[3], 1, 0.7, 0, tol);
    CHECK_NEAR(rf_bvh_rest_height(&b), 1.6, 1e-6);
    CHECK_NEAR(rf_bvh_unit_scale(&b), 1.0, 0);
    rf_bvh_dispose(&b);
}

/* Channel order is intrinsic, first listed outermost, as math.h's Euler
 * functions: "Xrotation Yrotation" is Rx * Ry. */
static void test_rotation_order(void)
{
    static const char *text = "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n"
                              " CHANNELS 3 Zrotation Xrotation Yrotation\n"
                              " JOINT b\n {\n  OFFSET 0 0 0\n  CHANNELS 2 Xrotation Yrotation\n"
                              "  End Site\n  {\n   OFFSET 0 0 1\n  }\n }\n}\n"
                              "MOTION\nFrames: 1\nFrame Time: 0.1\n30 40 50 90 90\n";
    rf_bvh b;
    REQUIRE(parse_str(&b, text) == 0);
    rf_quat r = rf_bvh_local_rotation(&b, 0, 1);
    rf_vec3 v = rf_quat_rotate(r, rf_vec3_make(0, 0, 1));
    CHECK_VEC(v, 1, 0, 0, 1e-6); /* Ry first: z -> x; then Rx keeps x */
    rf_quat a = rf_bvh_local_rotation(&b, 0, 0);
    rf_quat e = rf_quat_from_euler(
        RF_EULER_ZXY, rf_vec3_make((float)(30 * DEG), (float)(40 * DEG), (float)(50 * DEG)));
    CHECK_NEAR(fabs(rf_quat_dot(a, e)), 1.0, 1e-6);
    rf_vec3 pos[3];
    rf_bvh_fk(&b, 0, pos, NULL);
    rf_vec3 want = rf_quat_rotate(rf_quat_mul(a, r), rf_vec3_make(0, 0, 1));
    CHECK_VEC(pos[2], want.x, want.y, want.z, 1e-6);
    rf_bvh_dispose(&b);
}

/* ---- numbers against strtod, writer against printf ---- */

/* Every motion value equals (float)strtod of its text. */
static void check_numbers_vs_strtod(const char *path)
{
    size_t len = 0, i = 0;
    rf_bvh b;
    char *text = read_text(path, &len);
    REQUIRE(text);
    REQUIRE(rf_bvh_parse(&b, text, len, path) == 0);
    char *s = strstr(text, "Frame Time:");
    REQUIRE(s);
    CHECK(b.frame_time == strtod(s + 11, NULL));
    s = strchr(s, '\n');
    REQUIRE(s);
    size_t total = b.frame_count * b.channel_count, bad = 0;
    for (char *tok = strtok(s, " \t\r\n"); tok; tok = strtok(NULL, " \t\r\n"), i++)
        if (i >= total || b.motion[i] != (float)strtod(tok, NULL))
            bad++;
    CHECK(i == total);
    CHECK(bad == 0);
    rf_bvh_dispose(&b);
    free(text);
}

static void test_numbers(void)
{
    char path[1024];
    check_numbers_vs_strtod(test_data_path(path, sizeof path, "small.bvh"));
    if (test_shared_path(path, sizeof path, "bvh/cmu_01_01.bvh"))
        check_numbers_vs_strtod(path);
    if (test_shared_path(path, sizeof path, "bvh/cmu_02_01_crlf.bvh"))
        check_numbers_vs_strtod(path);
    /* Forms the real files do not hold. */
    static const char *text = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n"
                              "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation "
                              "Zrotation\n}\nMOTION\nFrames:1\nFrame Time:1e-2\n"
                              "+1.5 -.25 5. 1.25E+2 123456789012345678901234e-20 "
                              "0.000000000000000000000000000001\n";
    rf_bvh b;
    REQUIRE(parse_str(&b, text) == 0);
    CHECK(b.frame_time == 0.01);
    CHECK(b.motion[0] == 1.5f);
    CHECK(b.motion[1] == -0.25f);
    CHECK(b.motion[2] == 5.0f);
    CHECK(b.motion[3] == 125.0f);
    CHECK(b.motion[4] == (float)strtod("123456789012345678901234e-20", NULL));
    CHECK(b.motion[5] == (float)1e-30);
    rf_bvh_dispose(&b);
}

static void test_writer_format(void)
{
    static const float vals[12] = {0.0078125f, -0.0f,     1e-7f,      -1e-7f,
                                   9999999.0f, 123.4567f, 0.0234375f, 0.0390625f,
                                   -17.0f,     1e11f,     0.1f,       -3.0517578125e-05f};
    rf_bvh_joint joints[2];
    float motion[12];
    memset(joints, 0, sizeof joints);
    strcpy(joints[0].name, "R");
    joints[0].parent = -1;
    strcpy(joints[1].name, "C");
    joints[1].parent = 0;
    joints[1].offset = rf_vec3_make(0.5f, -1.25f, 0.0078125f);
    for (int j = 0; j < 2; j++) {
        joints[j].channel_count = 6;
        joints[j].first_channel = (size_t)(6 * j);
        for (int c = 0; c < 6; c++)
            joints[j].channels[c] = (rf_bvh_channel)((c + 3 * j) % 6);
    }
    memcpy(motion, vals, sizeof motion);
    rf_bvh b = {joints, 2, 12, 1, 1.0 / 30.0, motion};
    char *mem = NULL;
    size_t size = 0;
    FILE *f = open_memstream(&mem, &size);
    REQUIRE(f);
    CHECK(rf_bvh_write(f, &b) == 0);
    fclose(f);
    char want[1024] = "", one[64];
    for (int i = 0; i < 12; i++) {
        snprintf(one, sizeof one, "%s%.6f", i ? " " : "", (double)vals[i]);
        strcat(want, one);
    }
    strcat(want, "\n");
    const char *row = strstr(mem, "Frame Time:");
    REQUIRE(row);
    row = strchr(row, '\n') + 1;
    CHECK(strcmp(row, want) == 0);
    if (strcmp(row, want) != 0)
        fprintf(stderr, "got  %swant %s", row, want);
    CHECK(strstr(mem, "OFFSET 0.500000 -1.250000 0.007812\n") != NULL);
    CHECK(strstr(mem, "CHANNELS 6 Xrotation Yrotation Zrotation Xposition Yposition "
                      "Zposition\n") != NULL);
    free(mem);

    /* Inconsistent documents are refused. */
    f = fopen("/dev/null", "w");
    REQUIRE(f);
    motion[3] = NAN;
    CHECK(rf_bvh_write(f, &b) == RF_EINVAL);
    motion[3] = 0;
    joints[1].parent = 1;
    CHECK(rf_bvh_write(f, &b) == RF_EINVAL);
    joints[1].parent = 0;
    joints[1].first_channel = 7;
    CHECK(rf_bvh_write(f, &b) == RF_EINVAL);
    joints[1].first_channel = 6;
    joints[0].name[0] = '\0';
    CHECK(rf_bvh_write(f, &b) == RF_EINVAL);
    strcpy(joints[0].name, "R");
    joints[0].is_end_site = 1;
    joints[0].channel_count = 0;
    CHECK(rf_bvh_write(f, &b) == RF_EINVAL);
    /* An End Site's name is not written, so it may be empty. */
    rf_bvh_joint tip[2];
    memset(tip, 0, sizeof tip);
    strcpy(tip[0].name, "R");
    tip[0].parent = -1;
    tip[1].parent = 0;
    tip[1].is_end_site = 1;
    rf_bvh t = {tip, 2, 0, 0, 0.1, NULL};
    CHECK(rf_bvh_write(f, &t) == 0);
    fclose(f);
}

/* ---- round trip ---- */

static void check_round_trip(const char *path, const char *tmp_name)
{
    char tmp[1024];
    rf_bvh a, b;
    REQUIRE(rf_bvh_read_file(&a, path) == 0);
    test_tmp_path(tmp, sizeof tmp, tmp_name);
    FILE *f = fopen(tmp, "wb");
    REQUIRE(f);
    CHECK(rf_bvh_write(f, &a) == 0);
    fclose(f);
    REQUIRE(rf_bvh_read_file(&b, tmp) == 0);
    CHECK(a.joint_count == b.joint_count);
    CHECK(a.channel_count == b.channel_count);
    CHECK(a.frame_count == b.frame_count);
    CHECK_NEAR(a.frame_time, b.frame_time, 1e-12);
    size_t jc = a.joint_count < b.joint_count ? a.joint_count : b.joint_count;
    int same = 1;
    double worst = 0;
    for (size_t j = 0; j < jc; j++) {
        const rf_bvh_joint *x = &a.joints[j], *y = &b.joints[j];
        same &= strcmp(x->name, y->name) == 0 && x->parent == y->parent &&
                x->is_end_site == y->is_end_site && x->channel_count == y->channel_count &&
                x->first_channel == y->first_channel;
        for (int c = 0; c < x->channel_count && c < 6; c++)
            same &= x->channels[c] == y->channels[c];
        worst = fmax(worst, fabs((double)x->offset.x - y->offset.x));
        worst = fmax(worst, fabs((double)x->offset.y - y->offset.y));
        worst = fmax(worst, fabs((double)x->offset.z - y->offset.z));
    }
    CHECK(same);
    if (a.channel_count == b.channel_count && a.frame_count == b.frame_count)
        for (size_t i = 0; i < a.frame_count * a.channel_count; i++)
            worst = fmax(worst, fabs((double)a.motion[i] - b.motion[i]));
    CHECK(worst <= 1e-4);
    printf("  round trip %s: worst difference %.3g\n", tmp_name, worst);
    rf_bvh_dispose(&a);
    rf_bvh_dispose(&b);
}

static void test_round_trip(void)
{
    char path[1024];
    check_round_trip(test_data_path(path, sizeof path, "small.bvh"), "bvh_rt_small.bvh");
    if (test_shared_path(path, sizeof path, "bvh/cmu_01_01.bvh"))
        check_round_trip(path, "bvh_rt_cmu_01_01.bvh");
    else
        printf("  (no $RF_SHARED_DATA/bvh/cmu_01_01.bvh: CMU round trip skipped)\n");
    if (test_shared_path(path, sizeof path, "bvh/cmu_02_01_crlf.bvh"))
        check_round_trip(path, "bvh_rt_cmu_02_01.bvh");
}

/* ---- the real files ---- */

static void test_cmu_files(void)
{
    char path[1024];
    rf_bvh b;
    if (!test_shared_path(path, sizeof path, "bvh/cmu_01_01.bvh")) {
        printf("  (no $RF_SHARED_DATA/bvh: real-file checks skipped)\n");
        return;
    }
    REQUIRE(rf_bvh_read_file(&b, path) == 0);
    size_t ends = 0;
    for (size_t j = 0; j < b.joint_count; j++)
        ends += b.joints[j].is_end_site != 0;
    CHECK(b.joint_count - ends == 31);
    CHECK(b.frame_count == 2752);
    CHECK(b.channel_count == 6 + 30 * 3);
    CHECK(b.frame_time == 0.0083333);
    CHECK(strcmp(b.joints[0].name, "Hips") == 0);
    CHECK(b.joints[0].channel_count == 6);
    CHECK(b.joints[0].channels[3] == RF_BVH_ZROT);
    CHECK(b.joints[0].channels[4] == RF_BVH_YROT);
    CHECK(b.joints[0].channels[5] == RF_BVH_XROT);
    CHECK(find_joint(&b, "LeftToeBase_End") == 6);
    CHECK(b.motion[0] == 9.3722f);
    CHECK(b.motion[1] == 17.8693f);
    CHECK(b.motion[2] == -17.3198f);
    double h = (double)rf_bvh_rest_height(&b), scale = rf_bvh_unit_scale(&b);
    CHECK_NEAR(scale, 0.0254 / 0.45, 1e-12);
    /* Joint-centre extents: 26.1 units of T-pose arm span, 1.47 m. */
    CHECK(h > 25);
    CHECK(h < 28);
    CHECK(h * scale > 1.4);
    CHECK(h * scale < 1.9);
    printf("  cmu_01_01 rest height %.2f units = %.3f m\n", h, h * scale);
    rf_bvh_dispose(&b);

    if (test_shared_path(path, sizeof path, "bvh/cmu_02_01_crlf.bvh")) {
        REQUIRE(rf_bvh_read_file(&b, path) == 0);
        CHECK(b.frame_count == 343);
        CHECK(b.channel_count == 96);
        CHECK(b.frame_time == 0.008333);
        CHECK(b.motion[0] == 11.077051f);
        rf_bvh_dispose(&b);
    }
}

/* ---- bad input ---- */

static const char *base_text = "HIERARCHY\n"                                    /* 1 */
                               "ROOT Hips\n"                                    /* 2 */
                               "{\n"                                            /* 3 */
                               "\tOFFSET 0 0 0\n"                               /* 4 */
                               "\tCHANNELS 6 Xposition Yposition Zposition "    /* 5 */
                               "Zrotation Xrotation Yrotation\n"                /*   */
                               "\tJOINT Chest\n"                                /* 6 */
                               "\t{\n"                                          /* 7 */
                               "\t\tOFFSET 0 1 0\n"                             /* 8 */
                               "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n" /* 9 */
                               "\t\tEnd Site\n"                                 /* 10 */
                               "\t\t{\n"                                        /* 11 */
                               "\t\t\tOFFSET 0 1 0\n"                           /* 12 */
                               "\t\t}\n"                                        /* 13 */
                               "\t}\n"                                          /* 14 */
                               "}\n"                                            /* 15 */
                               "MOTION\n"                                       /* 16 */
                               "Frames: 2\n"                                    /* 17 */
                               "Frame Time: 0.04\n"                             /* 18 */
                               "0 0 0 0 0 0 0 0 0\n"                            /* 19 */
                               "1 2 3 4 5 6 7 8 9\n";                           /* 20 */

/* base_text with the first `from` replaced by `to`. */
static char *edited(const char *from, const char *to)
{
    const char *at = strstr(base_text, from);
    if (!at)
        return NULL;
    size_t pre = (size_t)(at - base_text), fl = strlen(from), tl = strlen(to);
    size_t rest = strlen(at + fl);
    char *s = malloc(pre + tl + rest + 1);
    memcpy(s, base_text, pre);
    memcpy(s + pre, to, tl);
    memcpy(s + pre + tl, at + fl, rest + 1);
    return s;
}

typedef struct {
    const char *what, *from, *to;
    int code;
    long line;
} bad_case;

static void test_bad_input(void)
{
    static const bad_case cases[] = {
        {"missing '{' after JOINT", "\tJOINT Chest\n\t{\n", "\tJOINT Chest\n", RF_EPARSE, 7},
        {"missing '}'", "\t}\n}\n", "}\n", RF_EPARSE, 15},
        {"extra '}'", "}\nMOTION", "}\n}\nMOTION", RF_EPARSE, 16},
        {"fewer channel names", "3 Zrotation Xrotation Yrotation", "3 Zrotation Xrotation",
         RF_EPARSE, 9},
        {"more channel names", "3 Zrotation Xrotation Yrotation", "2 Zrotation Xrotation Yrotation",
         RF_EPARSE, 9},
        {"CHANNELS 7", "CHANNELS 3", "CHANNELS 7", RF_ERANGE, 9},
        {"unknown channel", "3 Zrotation Xrotation Yrotation", "3 Zrotation Wrotation Yrotation",
         RF_EPARSE, 9},
        {"repeated channel", "3 Zrotation Xrotation Yrotation", "3 Zrotation Xrotation Zrotation",
         RF_EPARSE, 9},
        {"End Site with channels", "\t\t\tOFFSET 0 1 0\n",
         "\t\t\tOFFSET 0 1 0\n\t\t\tCHANNELS 1 Xrotation\n", RF_EPARSE, 13},
        {"joint inside End Site", "\t\t\tOFFSET 0 1 0\n", "\t\t\tOFFSET 0 1 0\n\t\t\tJOINT X\n",
         RF_EPARSE, 13},
        {"missing OFFSET", "\t\tOFFSET 0 1 0\n", "", RF_EPARSE, 13},
        {"OFFSET with 2 numbers", "\t\tOFFSET 0 1 0\n", "\t\tOFFSET 0 1\n", RF_EPARSE, 8},
        {"huge OFFSET", "\t\tOFFSET 0 1 0\n", "\t\tOFFSET 0 1e30 0\n", RF_ERANGE, 8},
        {"JOINT without a name", "JOINT Chest", "JOINT  ", RF_EPARSE, 6},
        {"ROOT inside a joint", "\t\tEnd Site", "\t\tROOT X", RF_EPARSE, 10},
        {"unknown keyword", "\tJOINT Chest", "\tJIONT Chest", RF_EPARSE, 6},
        {"long name", "Chest",
         "Chest_with_a_name_much_longer_than_the_sixty_three_bytes_a_joint_holds", RF_EPARSE, 6},
        {"no HIERARCHY", "HIERARCHY", "HIERARCH", RF_EPARSE, 1},
        {"no Frames", "Frames: 2", "Frame: 2", RF_EPARSE, 17},
        {"negative Frames", "Frames: 2", "Frames: -2", RF_EPARSE, 17},
        {"Frames over 32 bits", "Frames: 2", "Frames: 99999999999999999999", RF_ERANGE, 17},
        {"Frames x channels over the cap", "Frames: 2", "Frames: 200000000", RF_ERANGE, 17},
        {"Frames more than the file holds", "Frames: 2", "Frames: 100000000", RF_ETRUNC, 21},
        {"Frames lies: one row short", "Frames: 2", "Frames: 3", RF_ETRUNC, 21},
        {"Frames lies: one row more", "Frames: 2", "Frames: 1", RF_EPARSE, 20},
        {"no Frame Time", "Frame Time: 0.04\n", "", RF_EPARSE, 18},
        {"negative Frame Time", "Time: 0.04", "Time: -0.04", RF_ERANGE, 18},
        {"fewer values than channels", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 8", RF_EPARSE, 20},
        {"more values than channels", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 8 9 10", RF_EPARSE, 20},
        {"a row split in two", "1 2 3 4 5 6 7 8 9", "1 2 3 4\n5 6 7 8 9", RF_EPARSE, 20},
        {"huge value", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 8 1e400", RF_ERANGE, 20},
        {"value over 1e7", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 12345678 8 9", RF_ERANGE, 20},
        {"long value", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 8 123456789012345678901234567890",
         RF_ERANGE, 20},
        {"nan", "1 2 3 4 5 6 7 8 9", "1 2 3 4 nan 6 7 8 9", RF_EPARSE, 20},
        {"inf", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 -inf 7 8 9", RF_EPARSE, 20},
        {"1.#IND", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 1.#IND 9", RF_EPARSE, 20},
        {"1e", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 8 1e", RF_EPARSE, 20},
        {"comma decimal", "1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 8 9,5", RF_EPARSE, 20},
        {"truncated hierarchy",
         "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n\t}\n}\nMOTION\n"
         "Frames: 2\nFrame Time: 0.04\n0 0 0 0 0 0 0 0 0\n"
         "1 2 3 4 5 6 7 8 9\n",
         "\t\tEnd Site\n\t\t{\n", RF_ETRUNC, 12},
        {"truncated in OFFSET",
         "\t\t\tOFFSET 0 1 0\n\t\t}\n\t}\n}\nMOTION\n"
         "Frames: 2\nFrame Time: 0.04\n0 0 0 0 0 0 0 0 0\n"
         "1 2 3 4 5 6 7 8 9\n",
         "\t\t\tOFFSET 0 1", RF_ETRUNC, 12},
        {"truncated row", "4 5 6 7 8 9\n", "4 5", RF_ETRUNC, 20},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const bad_case *c = &cases[i];
        char *text = edited(c->from, c->to);
        rf_bvh out;
        memset(&out, 0xAB, sizeof out);
        rf_bvh before = out;
        if (!text) {
            fprintf(stderr, "case '%s': edit does not apply\n", c->what);
            CHECK(text != NULL);
            continue;
        }
        rf_error_clear();
        int err = parse_str(&out, text);
        const rf_error *e = rf_error_last();
        char msg[600];
        int ok = err == c->code && e->line == c->line && e->column > 0 &&
                 memcmp(&out, &before, sizeof out) == 0 && strcmp(e->where, "mem.bvh") == 0;
        CHECK(ok);
        if (!ok)
            fprintf(stderr, "case '%s': err %d (want %d), line %ld (want %ld): %s\n", c->what, err,
                    c->code, e->line, c->line, rf_error_format(msg, sizeof msg));
        else if (i < 3 || c->code == RF_ETRUNC)
            printf("  %-32s %s\n", c->what, rf_error_format(msg, sizeof msg));
        free(text);
    }
    /* Empty and blank input. */
    rf_bvh out;
    CHECK(rf_bvh_parse(&out, NULL, 0, "x") == RF_EPARSE);
    CHECK(rf_error_last()->line == 1);
    CHECK(parse_str(&out, "\n\n  \n") == RF_EPARSE);
    CHECK(rf_error_last()->line == 4);
    /* The base itself is good. */
    REQUIRE(parse_str(&out, base_text) == 0);
    CHECK(out.frame_count == 2);
    CHECK(out.channel_count == 9);
    CHECK(out.joint_count == 3);
    rf_bvh_dispose(&out);
}

/* A million joints, side by side and nested: refused at the first joint
 * over RF_BVH_MAX_JOINTS, with its line. */
static void check_many_joints(int nested)
{
    const size_t n = 1000000;
    const char *head = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n";
    const char *one = nested ? "JOINT j\n{ OFFSET 0 0 0\n" : "JOINT j { OFFSET 0 0 0 }\n";
    size_t hl = strlen(head), ol = strlen(one), lines_per = nested ? 2 : 1;
    char *text = malloc(hl + n * ol + 64);
    REQUIRE(text);
    memcpy(text, head, hl);
    char *w = text + hl;
    for (size_t i = 0; i < n; i++, w += ol)
        memcpy(w, one, ol);
    strcpy(w, "}\nMOTION\nFrames: 0\nFrame Time: 0.1\n");
    rf_bvh out;
    int err = parse_str(&out, text);
    CHECK(err == RF_ERANGE);
    /* Joint RF_BVH_MAX_JOINTS + 1 is JOINT number RF_BVH_MAX_JOINTS. */
    CHECK(rf_error_last()->line == (long)(4 + (RF_BVH_MAX_JOINTS - 1) * lines_per + 1));
    CHECK(rf_error_last()->column == 1);
    free(text);
}

static void test_many_joints(void)
{
    check_many_joints(0);
    check_many_joints(1);
}

/* Tolerated forms seen in the wild. */
static void test_lenient(void)
{
    static const char *text = "\xEF\xBB\xBFhierarchy\r\n"
                              "ROOT mixamorig:Hips{\r\n"
                              "  OFFSET\t0 0 0\r\n"
                              "  CHANNELS 3 xposition yposition zposition  \r\n"
                              "  JOINT Left Arm \t\r\n"
                              "  {\r\n"
                              "    OFFSET 1 0 0\r\n"
                              "    CHANNELS 0\r\n"
                              "    End Site {  OFFSET 1 0 0 }\r\n"
                              "  }\r\n"
                              "}\r\n"
                              "ROOT Prop\n{\nOFFSET 0 0 0\nCHANNELS 1 Yrotation\n}\n"
                              "Motion\r\n"
                              "FRAMES:2\r\n"
                              "Frame   Time :0.5\r\n"
                              "\r\n"
                              "1 2 3 4\r\n"
                              "\t5\t6\t7\t8\t\r\n"
                              "\r\n\r\n";
    rf_bvh b;
    int err = parse_str(&b, text);
    char msg[600];
    if (err)
        fprintf(stderr, "lenient: %s\n", rf_error_format(msg, sizeof msg));
    REQUIRE(err == 0);
    CHECK(b.joint_count == 4);
    CHECK(strcmp(b.joints[0].name, "mixamorig:Hips") == 0);
    CHECK(strcmp(b.joints[1].name, "Left Arm") == 0);
    CHECK(strcmp(b.joints[2].name, "Left Arm_End") == 0);
    CHECK(b.joints[3].parent == -1);
    CHECK(b.joints[3].first_channel == 3);
    CHECK(b.frame_count == 2);
    CHECK(b.frame_time == 0.5);
    CHECK(b.motion[4] == 5);
    CHECK(b.motion[7] == 8);
    rf_bvh_dispose(&b);
}

/* Files that cannot be mapped are read: a FIFO, an empty file. */
static void test_read_unmappable(void)
{
    char fifo[1024], small[1024], empty[1024], cmd[3200];
    rf_bvh b;
    test_tmp_path(fifo, sizeof fifo, "bvh_fifo");
    test_data_path(small, sizeof small, "small.bvh");
    remove(fifo);
    REQUIRE(mkfifo(fifo, 0600) == 0);
    snprintf(cmd, sizeof cmd, "cat '%s' > '%s' &", small, fifo);
    REQUIRE(system(cmd) == 0);
    CHECK(rf_bvh_read_file(&b, fifo) == 0);
    CHECK(b.joint_count == 5);
    CHECK(b.frame_count == 3);
    rf_bvh_dispose(&b);
    remove(fifo);

    test_tmp_path(empty, sizeof empty, "bvh_empty.bvh");
    FILE *f = fopen(empty, "wb");
    REQUIRE(f);
    fclose(f);
    CHECK(rf_bvh_read_file(&b, empty) == RF_EPARSE);
    CHECK(rf_error_last()->line == 1);
    CHECK(rf_bvh_read_file(&b, "/nonexistent/x.bvh") == RF_EIO);
}

/* ---- the take reader ---- */

static void test_take_reader(void)
{
    char path[1024];
    rf_reader *r = NULL;
    rf_frame frame;
    test_data_path(path, sizeof path, "small.bvh");
    REQUIRE(rf_reader_open(&r, path, RF_FMT_UNKNOWN) == 0);
    const rf_take_meta *m = rf_reader_meta(r);
    CHECK(rf_reader_format(r) == RF_FMT_BVH);
    CHECK(m->joint_set == RF_JOINTS_CUSTOM);
    CHECK(m->joint_count == 5);
    CHECK(strcmp(m->joint_names[3], "Head_End") == 0);
    CHECK(m->joint_parents[3] == 2);
    CHECK_NEAR(m->nominal_fps, 30.0, 1e-3);
    CHECK_VEC(m->joint_offsets[4], 0, -0.9, 0, 1e-6); /* metres: scale 1 */
    REQUIRE(rf_frame_init(&frame, m->joint_count) == 0);
    int n = 0, rc;
    while ((rc = rf_reader_next(r, &frame)) > 0) {
        CHECK(frame.body_count == 1);
        CHECK(frame.bodies[0].id == 1);
        CHECK(frame.flags & RF_FRAME_BODY);
        CHECK(frame.t_us == (int64_t)llround(n * 0.0333333 * 1e6));
        if (n == 1)
            CHECK_VEC(frame.bodies[0].joints[4].pos, 0.9, 0, 0, 1e-5);
        if (n == 2)
            CHECK_VEC(frame.bodies[0].joints[3].pos, 10.2, 20.5, 29.5, 1e-5);
        n++;
    }
    CHECK(rc == 0);
    CHECK(n == 3);
    rf_frame_dispose(&frame);
    rf_reader_free(r);

    if (!test_shared_path(path, sizeof path, "bvh/cmu_01_01.bvh"))
        return;
    REQUIRE(rf_reader_open(&r, path, RF_FMT_UNKNOWN) == 0);
    m = rf_reader_meta(r);
    const double s = 0.0254 / 0.45;
    CHECK(m->joint_count == 38);
    CHECK_NEAR(m->nominal_fps, 120.0, 0.01);
    CHECK(strcmp(m->joint_names[0], "Hips") == 0);
    CHECK(m->joint_parents[0] == -1);
    CHECK(rf_take_meta_joint_index(m, "Head") > 0);
    CHECK(rf_take_meta_joint_index(m, "LeftToeBase_End") == 6);
    CHECK_VEC(m->joint_offsets[2], 1.36306 * s, -1.79463 * s, 0.83929 * s, 1e-6);
    CHECK(strstr(m->source, "CMU") != NULL);
    printf("  source: %s\n", m->source);
    REQUIRE(rf_frame_init(&frame, m->joint_count) == 0);
    n = 0;
    int all_tracked = 1;
    float ymin = 1e9f, ymax = -1e9f;
    while ((rc = rf_reader_next(r, &frame)) > 0) {
        const rf_joint *jt = frame.bodies[0].joints;
        for (size_t j = 0; j < m->joint_count; j++)
            all_tracked &= jt[j].state == RF_TRACK_TRACKED && (jt[j].flags & RF_JOINT_HAS_ROT);
        if (n == 0) {
            CHECK(frame.t_us == 0);
            CHECK_VEC(jt[0].pos, 9.3722 * s, 17.8693 * s, -17.3198 * s, 1e-5);
            for (size_t j = 0; j < m->joint_count; j++) {
                ymin = fminf(ymin, jt[j].pos.y);
                ymax = fmaxf(ymax, jt[j].pos.y);
            }
        }
        if (n == 1)
            CHECK(frame.t_us == 8333);
        if (n == 2751)
            CHECK(frame.t_us == 22924908);
        n++;
    }
    CHECK(rc == 0);
    CHECK(n == 2752);
    CHECK(all_tracked);
    /* Standing in frame 0: toe to head top about 1.6-1.8 m. */
    CHECK(ymax - ymin > 1.4f);
    CHECK(ymax - ymin < 2.0f);
    printf("  cmu_01_01 frame 0: %.3f m from lowest to highest joint\n", (double)(ymax - ymin));
    rf_reader_stats st;
    rf_reader_stats_get(r, &st);
    CHECK(st.frames == 2752);
    CHECK(st.bytes == st.file_bytes);
    rf_frame_dispose(&frame);
    rf_reader_free(r);
}

static void test_take_reader_errors(void)
{
    char path[1024];
    rf_reader *r = NULL;
    /* A bad row fails the open with its line. */
    test_tmp_path(path, sizeof path, "bvh_bad_row.bvh");
    char *text = edited("1 2 3 4 5 6 7 8 9", "1 2 3 4 5 6 7 8");
    FILE *f = fopen(path, "wb");
    REQUIRE(f);
    REQUIRE(text);
    fputs(text, f);
    fclose(f);
    free(text);
    CHECK(rf_reader_open(&r, path, RF_FMT_BVH) == RF_EPARSE);
    CHECK(rf_error_last()->line == 20);
    CHECK(r == NULL);

    /* More joints than a take holds. */
    test_tmp_path(path, sizeof path, "bvh_many.bvh");
    f = fopen(path, "wb");
    REQUIRE(f);
    fputs("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n", f);
    for (int i = 0; i < RF_MAX_JOINTS; i++)
        fprintf(f, "JOINT j%d { OFFSET 0 1 0 }\n", i);
    fputs("}\nMOTION\nFrames: 1\nFrame Time: 0.1\n\n", f);
    fclose(f);
    CHECK(rf_reader_open(&r, path, RF_FMT_BVH) == RF_EUNSUP);
    CHECK(strstr(rf_error_last()->message, "at most 128") != NULL);
    CHECK(r == NULL);
}

static void test_unit_rule(void)
{
    static const struct {
        float height;
        double scale;
    } rule[] = {{1.75f, 1.0},     {0.9f, 1.0},   {30.0f, 0.0254 / 0.45}, {175.0f, 0.01},
                {1750.0f, 0.001}, {12.0f, 0.01}, {0.0f, 0.01},           {18.0f, 0.0254 / 0.45}};
    rf_bvh_joint joints[2];
    memset(joints, 0, sizeof joints);
    strcpy(joints[0].name, "a");
    joints[0].parent = -1;
    strcpy(joints[1].name, "b");
    joints[1].parent = 0;
    rf_bvh b = {joints, 2, 0, 0, 0.1, NULL};
    for (size_t i = 0; i < sizeof rule / sizeof rule[0]; i++) {
        joints[1].offset = rf_vec3_make(0.1f * rule[i].height, -rule[i].height, 0);
        CHECK_NEAR(rf_bvh_rest_height(&b), rule[i].height, 1e-3);
        CHECK_NEAR(rf_bvh_unit_scale(&b), rule[i].scale, 1e-12);
    }
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_fixture_parse);
    RUN(test_fixture_fk);
    RUN(test_rotation_order);
    RUN(test_numbers);
    RUN(test_writer_format);
    RUN(test_round_trip);
    RUN(test_cmu_files);
    RUN(test_bad_input);
    RUN(test_many_joints);
    RUN(test_lenient);
    RUN(test_read_unmappable);
    RUN(test_take_reader);
    RUN(test_take_reader_errors);
    RUN(test_unit_rule);
    return TEST_EXIT();
}
