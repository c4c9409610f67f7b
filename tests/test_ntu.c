/*
 * test_ntu.c - the NTU RGB+D .skeleton reader: every value of the fixtures,
 * CRLF and LF alike, and one clear error (with its line) for each kind of
 * bad input.
 */
#include <stdint.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/take.h"
#include "test.h"

static const int leaves[] = {3, 15, 19, 21, 22, 23, 24};

static int is_leaf(int j)
{
    for (size_t i = 0; i < sizeof leaves / sizeof leaves[0]; i++)
        if (leaves[i] == j)
            return 1;
    return 0;
}

/* ---- an independent reading of the file, to compare every value ---- */

typedef struct {
    char *text, *save;
    int ok;
} oracle;

static const char *oracle_next(oracle *o)
{
    const char *t = strtok_r(NULL, " \t\r\n", &o->save);
    if (!t)
        o->ok = 0;
    return t ? t : "0";
}

static unsigned long long oracle_ull(oracle *o)
{
    return strtoull(oracle_next(o), NULL, 10);
}

static float oracle_float(oracle *o)
{
    return strtof(oracle_next(o), NULL);
}

/* Walks the file's tokens and checks every value against take. */
static void check_take_against_file(const rf_take *take, const char *path)
{
    oracle o = {0};
    o.ok = 1;
    o.text = test_slurp(path, NULL);
    REQUIRE(o.text != NULL);
    unsigned long long frames = strtoull(strtok_r(o.text, " \t\r\n", &o.save), NULL, 10);
    CHECK(take->count == frames);
    for (size_t f = 0; f < take->count && f < frames; f++) {
        const rf_frame *fr = &take->frames[f];
        unsigned long long bodies = oracle_ull(&o);
        CHECK(fr->flags & RF_FRAME_BODY);
        CHECK(fr->body_count == bodies);
        CHECK(fr->t_us == (int64_t)((f * 100000 + 1) / 3));
        for (uint32_t b = 0; b < bodies && b < fr->body_count; b++) {
            const rf_body *body = &fr->bodies[b];
            CHECK(body->id == oracle_ull(&o));
            oracle_ull(&o); /* clipedEdges */
            CHECK(body->hand_conf[RF_LEFT] == oracle_ull(&o));
            CHECK(body->hand_state[RF_LEFT] == oracle_ull(&o));
            CHECK(body->hand_conf[RF_RIGHT] == oracle_ull(&o));
            CHECK(body->hand_state[RF_RIGHT] == oracle_ull(&o));
            oracle_ull(&o);   /* isRestricted */
            oracle_float(&o); /* leanX */
            oracle_float(&o); /* leanY */
            CHECK(body->state == oracle_ull(&o));
            CHECK(oracle_ull(&o) == 25);
            for (int j = 0; j < 25; j++) {
                const rf_joint *jt = &body->joints[j];
                float x = oracle_float(&o), y = oracle_float(&o), z = oracle_float(&o);
                CHECK(jt->pos.x == x);
                CHECK(jt->pos.y == y);
                CHECK(jt->pos.z == z);
                for (int k = 0; k < 4; k++)
                    oracle_float(&o); /* depth and color */
                float qw = oracle_float(&o), qx = oracle_float(&o), qy = oracle_float(&o),
                      qz = oracle_float(&o);
                CHECK(jt->state == oracle_ull(&o));
                if (qw == 0 && qx == 0 && qy == 0 && qz == 0) {
                    CHECK(!(jt->flags & RF_JOINT_HAS_ROT));
                } else {
                    /* The reader normalizes: 7-digit quaternions move by ~1e-7. */
                    CHECK(jt->flags & RF_JOINT_HAS_ROT);
                    CHECK_NEAR(jt->rot.x, qx, 1e-6);
                    CHECK_NEAR(jt->rot.y, qy, 1e-6);
                    CHECK_NEAR(jt->rot.z, qz, 1e-6);
                    CHECK_NEAR(jt->rot.w, qw, 1e-6);
                }
                CHECK(!(jt->flags & RF_JOINT_FILLED));
            }
        }
    }
    CHECK(o.ok);
    CHECK(strtok_r(NULL, " \t\r\n", &o.save) == NULL);
    free(o.text);
}

static int takes_equal(const rf_take *a, const rf_take *b)
{
    if (a->count != b->count)
        return 0;
    for (size_t f = 0; f < a->count; f++) {
        const rf_frame *x = &a->frames[f], *y = &b->frames[f];
        if (x->t_us != y->t_us || x->flags != y->flags || x->body_count != y->body_count)
            return 0;
        for (uint32_t i = 0; i < x->body_count; i++) {
            const rf_body *p = &x->bodies[i], *q = &y->bodies[i];
            if (p->id != q->id || p->state != q->state || p->hand_state[0] != q->hand_state[0] ||
                p->hand_state[1] != q->hand_state[1] || p->hand_conf[0] != q->hand_conf[0] ||
                p->hand_conf[1] != q->hand_conf[1])
                return 0;
            for (int j = 0; j < 25; j++) {
                const rf_joint *s = &p->joints[j], *t = &q->joints[j];
                if (s->pos.x != t->pos.x || s->pos.y != t->pos.y || s->pos.z != t->pos.z ||
                    s->state != t->state || s->flags != t->flags)
                    return 0;
                if ((s->flags & RF_JOINT_HAS_ROT) &&
                    (s->rot.x != t->rot.x || s->rot.y != t->rot.y || s->rot.z != t->rot.z ||
                     s->rot.w != t->rot.w))
                    return 0;
            }
        }
    }
    return 1;
}

/* ---- the fixtures ---- */

static void test_two_bodies(void)
{
    char path[1024];
    rf_take take;
    test_data_path(path, sizeof path, "two_bodies.skeleton");
    REQUIRE(rf_take_read_file(&take, path, RF_FMT_UNKNOWN) == 0);
    CHECK(take.meta.joint_set == RF_JOINTS_KINECT2);
    CHECK(take.meta.joint_count == 25);
    CHECK(take.meta.nominal_fps == 30.0f);
    CHECK(take.meta.clock_tick_ns == 0);
    CHECK(strcmp(take.meta.source, "NTU RGB+D skeleton two_bodies.skeleton") == 0);
    CHECK(strcmp(take.meta.joint_names[3], "Head") == 0);
    REQUIRE(take.count == 3);

    /* Bodies per frame, ids beyond 2^53 exactly, timestamps at 30 fps. */
    CHECK(take.frames[0].body_count == 1);
    CHECK(take.frames[1].body_count == 2);
    CHECK(take.frames[2].body_count == 1);
    CHECK(take.frames[0].bodies[0].id == 72057594037931101ull);
    CHECK(take.frames[1].bodies[0].id == 72057594037931101ull);
    CHECK(take.frames[1].bodies[1].id == 72057594037931143ull);
    CHECK(take.frames[2].bodies[0].id == 72057594037931143ull);
    CHECK(take.frames[0].t_us == 0);
    CHECK(take.frames[1].t_us == 33333);
    CHECK(take.frames[2].t_us == 66667);

    /* Hands: "72057594037931101 0 1 2 1 3 0 ..." and "... 8 0 1 1 2 0 ...". */
    const rf_body *a = &take.frames[0].bodies[0];
    CHECK(a->hand_conf[RF_LEFT] == RF_CONF_HIGH);
    CHECK(a->hand_state[RF_LEFT] == RF_HAND_OPEN);
    CHECK(a->hand_conf[RF_RIGHT] == RF_CONF_HIGH);
    CHECK(a->hand_state[RF_RIGHT] == RF_HAND_CLOSED);
    CHECK(a->state == RF_TRACK_TRACKED);
    const rf_body *a2 = &take.frames[1].bodies[0];
    CHECK(a2->hand_conf[RF_RIGHT] == RF_CONF_LOW);
    CHECK(a2->hand_state[RF_RIGHT] == RF_HAND_LASSO);
    const rf_body *b = &take.frames[1].bodies[1];
    CHECK(b->hand_conf[RF_LEFT] == RF_CONF_LOW);
    CHECK(b->hand_state[RF_LEFT] == RF_HAND_NOT_TRACKED);
    CHECK(b->hand_conf[RF_RIGHT] == RF_CONF_HIGH);
    CHECK(b->hand_state[RF_RIGHT] == RF_HAND_OPEN);

    /* Positions as written; the quaternion W first in the file. */
    const rf_joint *j0 = &a->joints[0];
    CHECK(j0->pos.x == -0.3978433f);
    CHECK(j0->pos.y == -0.2945818f);
    CHECK(j0->pos.z == 3.195177f);
    CHECK(j0->state == RF_TRACK_TRACKED);
    CHECK(j0->flags == RF_JOINT_HAS_ROT);
    CHECK_NEAR(j0->rot.w, 0.9680657, 1e-6);
    CHECK_NEAR(j0->rot.x, -0.04887088, 1e-6);
    CHECK_NEAR(j0->rot.y, -0.2416674, 1e-6);
    CHECK_NEAR(j0->rot.z, -0.04535716, 1e-6);
    const rf_joint *b0 = &b->joints[0];
    CHECK(b0->pos.x == 0.5457146f);
    CHECK(b0->pos.y == -0.296499f);
    CHECK(b0->pos.z == 3.202485f);
    CHECK_NEAR(b0->rot.w, 0.9497814, 1e-6);
    CHECK_NEAR(b0->rot.x, 0.2411239, 1e-6);
    CHECK_NEAR(b0->rot.y, 0.1981219, 1e-6);
    CHECK_NEAR(b0->rot.z, -0.02285341, 1e-6);
    /* A negative W stays as written (no hemisphere flip). */
    CHECK_NEAR(b->joints[2].rot.w, -0.9880247, 1e-6);
    CHECK(b->joints[7].state == RF_TRACK_INFERRED);
    CHECK(b->joints[21].state == RF_TRACK_NOT_TRACKED);
    CHECK(take.frames[2].bodies[0].joints[3].state == RF_TRACK_INFERRED);

    /* Leaves carry no orientation; every other joint does. */
    for (size_t f = 0; f < take.count; f++)
        for (uint32_t i = 0; i < take.frames[f].body_count; i++)
            for (int j = 0; j < 25; j++) {
                const rf_joint *jt = &take.frames[f].bodies[i].joints[j];
                CHECK(!!(jt->flags & RF_JOINT_HAS_ROT) == !is_leaf(j));
                if (is_leaf(j)) {
                    CHECK(jt->rot.x == 0);
                    CHECK(jt->rot.y == 0);
                    CHECK(jt->rot.z == 0);
                    CHECK(jt->rot.w == 1);
                }
            }

    check_take_against_file(&take, path);
    rf_take_dispose(&take);
}

static void test_crlf_equals_lf(void)
{
    char path[1024], lf[1024];
    size_t len;
    rf_take crlf_take, lf_take;
    test_data_path(path, sizeof path, "two_bodies.skeleton");
    char *text = test_slurp(path, &len);
    REQUIRE(text != NULL);
    REQUIRE(strstr(text, "\r\n") != NULL);
    size_t o = 0;
    for (size_t i = 0; i < len; i++)
        if (text[i] != '\r')
            text[o++] = text[i];
    test_tmp_path(lf, sizeof lf, "two_bodies_lf.skeleton");
    test_write_bytes(lf, text, o);
    free(text);
    REQUIRE(rf_take_read_file(&crlf_take, path, RF_FMT_NTU) == 0);
    REQUIRE(rf_take_read_file(&lf_take, lf, RF_FMT_NTU) == 0);
    CHECK(takes_equal(&crlf_take, &lf_take));
    check_take_against_file(&lf_take, lf);
    rf_take_dispose(&crlf_take);
    rf_take_dispose(&lf_take);
}

static void test_one_body(void)
{
    char path[1024];
    rf_take take;
    test_data_path(path, sizeof path, "one_body.skeleton");
    REQUIRE(rf_take_read_file(&take, path, RF_FMT_NTU) == 0);
    REQUIRE(take.count == 3);
    CHECK(take.frames[0].body_count == 1);
    CHECK(take.frames[1].body_count == 0);
    CHECK(take.frames[1].flags & RF_FRAME_BODY); /* an empty body sample, not a gap */
    CHECK(take.frames[2].body_count == 1);
    CHECK(take.frames[0].bodies[0].id == 72057594037928000ull);
    const rf_body *b = &take.frames[2].bodies[0];
    CHECK(b->id == 72057594037928000ull);
    CHECK(b->state == RF_TRACK_INFERRED);
    CHECK(b->hand_conf[RF_LEFT] == RF_CONF_LOW);
    CHECK(b->hand_state[RF_LEFT] == RF_HAND_OPEN);
    CHECK(b->hand_conf[RF_RIGHT] == RF_CONF_HIGH);
    CHECK(b->hand_state[RF_RIGHT] == RF_HAND_LASSO);
    CHECK(b->joints[0].state == RF_TRACK_INFERRED);
    CHECK(b->joints[0].pos.x == 0.01485463f);
    CHECK(b->joints[0].pos.y == -0.2991301f);
    CHECK(b->joints[0].pos.z == 3.191775f);
    CHECK_NEAR(b->joints[0].rot.w, -0.9977907, 1e-6);
    CHECK_NEAR(b->joints[0].rot.x, -0.05927343, 1e-6);
    check_take_against_file(&take, path);
    rf_take_dispose(&take);
}

/* The reader streams: stats follow the bytes, frames one at a time. */
static void test_streaming_stats(void)
{
    char path[1024];
    rf_reader *r = NULL;
    rf_frame frame;
    rf_reader_stats st;
    size_t len;
    test_data_path(path, sizeof path, "two_bodies.skeleton");
    free(test_slurp(path, &len));
    REQUIRE(rf_reader_open(&r, path, RF_FMT_NTU) == 0);
    CHECK(rf_reader_format(r) == RF_FMT_NTU);
    REQUIRE(rf_frame_init(&frame, rf_reader_meta(r)->joint_count) == 0);
    int n = 0, rc;
    uint64_t last_bytes = 0;
    while ((rc = rf_reader_next(r, &frame)) > 0) {
        rf_reader_stats_get(r, &st);
        CHECK(st.bytes > last_bytes);
        last_bytes = st.bytes;
        n++;
    }
    CHECK(rc == 0);
    CHECK(n == 3);
    CHECK(rf_reader_next(r, &frame) == 0); /* the end stays the end */
    rf_reader_stats_get(r, &st);
    CHECK(st.frames == 3);
    CHECK(st.bytes == len);
    CHECK(st.file_bytes == len);
    CHECK(st.repairs == 0);
    CHECK(st.torn_tail == 0);
    rf_frame_dispose(&frame);
    rf_reader_free(r);
}

/* ---- bad input ---- */

#define JOINT_LINE "0.1 -0.2 3.5 250.5 200.25 900.5 500.75 0.9 0.1 0.2 0.3 2\n"
#define BODY_LINE  "72057594037931101 0 1 2 1 3 0 -0.04 0.12 2\n"

/* A valid-looking text: a framecount line, then `frames` frames of one body
 * each. Line numbers: framecount 1; frame f (0-based) starts at line 2 + 28f
 * with its bodycount, then the body line, the jointCount line and the joint
 * line of joint j at 5 + 28f + j. */
static char *ntu_text(const char *framecount, int frames)
{
    size_t cap = 64 + (size_t)frames * (4 + sizeof BODY_LINE + 4 + 25 * sizeof JOINT_LINE);
    char *s = malloc(cap), *p = s;
    p += sprintf(p, "%s\n", framecount);
    for (int f = 0; f < frames; f++) {
        p += sprintf(p, "1\n%s25\n", BODY_LINE);
        for (int j = 0; j < 25; j++)
            p += sprintf(p, "%s", JOINT_LINE);
    }
    return s;
}

/* Replaces the first occurrence of what at or after line `line` (1-based) by with. */
static char *replace_at_line(char *s, int line, const char *what, const char *with)
{
    char *p = s;
    for (int l = 1; l < line && p; l++) {
        p = strchr(p, '\n');
        if (p)
            p++;
    }
    char *hit = p ? strstr(p, what) : NULL;
    if (!hit) {
        fprintf(stderr, "replace_at_line: '%s' not found after line %d\n", what, line);
        return s;
    }
    size_t head = (size_t)(hit - s), wl = strlen(what), nl = strlen(with);
    char *out = malloc(strlen(s) - wl + nl + 1);
    memcpy(out, s, head);
    memcpy(out + head, with, nl);
    strcpy(out + head + nl, hit + wl);
    free(s);
    return out;
}

static void test_bad_input(void)
{
    char *s;

    /* The builder itself makes valid files. */
    char path[1024];
    int frames;
    s = ntu_text("2", 2);
    test_tmp_path(path, sizeof path, "good.skeleton");
    test_write_bytes(path, s, strlen(s));
    CHECK(test_read_all(path, RF_FMT_NTU, &frames) == 0);
    CHECK(frames == 2);
    free(s);

    /* Fewer frames than announced: the end of the last token (line 57). */
    s = ntu_text("3", 2);
    CHECK(test_expect_error(RF_FMT_NTU, "trunc.skeleton", s, RF_ETRUNC, 57,
                            (long)strlen(JOINT_LINE), "file ends at frame 2 of 3 announced", 2));
    free(s);

    /* Cut inside a joint: after "0.1 -0.2" of joint 5 of frame 2 (line 38). */
    s = ntu_text("2", 2);
    {
        char *p = s;
        for (int l = 1; l < 38; l++)
            p = strchr(p, '\n') + 1;
        p[8] = '\0';
    }
    CHECK(test_expect_error(RF_FMT_NTU, "cut.skeleton", s, RF_ETRUNC, 38, 9,
                            "file ends inside frame 2 of 2 announced: expected z of joint "
                            "ElbowLeft (5), body 1, frame 2",
                            1));
    free(s);

    /* jointCount 24 in frame 2 (line 32). */
    s = replace_at_line(ntu_text("2", 2), 32, "25", "24");
    CHECK(test_expect_error(RF_FMT_NTU, "joints24.skeleton", s, RF_EPARSE, 32, 1,
                            "jointCount of body 1, frame 2 is 24, expected 25", 1));
    free(s);

    /* bodycount 7 (line 2). */
    s = replace_at_line(ntu_text("1", 1), 2, "1", "7");
    CHECK(test_expect_error(RF_FMT_NTU, "bodies7.skeleton", s, RF_EPARSE, 2, 1,
                            "bodycount of frame 1 is 7, expected 0..6", 0));
    free(s);

    /* An absurd framecount sizes nothing; the file just ends early. */
    s = ntu_text("1099511627776", 1);
    CHECK(test_expect_error(RF_FMT_NTU, "huge.skeleton", s, RF_ETRUNC, 29, 0,
                            "file ends at frame 1 of 1099511627776 announced", 1));
    free(s);
    s = ntu_text("18446744073709551616", 1);
    CHECK(test_expect_error(RF_FMT_NTU, "overflow.skeleton", s, RF_EPARSE, 1, 1, "framecount", 0));
    free(s);
    s = ntu_text("100000000000001", 1);
    CHECK(test_expect_error(RF_FMT_NTU, "beyond.skeleton", s, RF_EPARSE, 1, 1,
                            "beyond any recording", 0));
    free(s);

    /* More frames than announced: the first extra token (line 30). */
    s = ntu_text("1", 2);
    CHECK(test_expect_error(RF_FMT_NTU, "extra.skeleton", s, RF_EPARSE, 30, 1,
                            "unexpected '1' after the last of 1 announced frames", 1));
    free(s);
    s = ntu_text("1", 1);
    s = replace_at_line(s, 29, "2\n", "2\n\n  junk\n");
    CHECK(test_expect_error(RF_FMT_NTU, "junk.skeleton", s, RF_EPARSE, 31, 3, "unexpected 'junk'",
                            1));
    free(s);

    /* NaN and infinity (joint 2 is line 7; orientationY starts at column 48). */
    s = replace_at_line(ntu_text("1", 1), 7, "0.1", "nan");
    CHECK(test_expect_error(RF_FMT_NTU, "nan.skeleton", s, RF_EPARSE, 7, 1,
                            "x of joint Neck (2), body 1, frame 1 is 'nan': NaN and infinity", 0));
    free(s);
    s = replace_at_line(ntu_text("1", 1), 7, "0.2 0.3 2", "-inf 0.3 2");
    CHECK(test_expect_error(RF_FMT_NTU, "inf.skeleton", s, RF_EPARSE, 7, 48,
                            "orientationY of joint Neck", 0));
    free(s);
    s = replace_at_line(ntu_text("1", 1), 7, "3.5", "1e39");
    CHECK(test_expect_error(RF_FMT_NTU, "range.skeleton", s, RF_EPARSE, 7, 10,
                            "outside the float range", 0));
    free(s);

    /* Garbage bytes, NUL included, in a joint line (line 9, column 5). */
    {
        char *t = replace_at_line(ntu_text("1", 1), 9, "-0.2", "@@@@");
        char *at = strstr(t, "@@@@");
        size_t len = strlen(t);
        at[0] = '\xff';
        at[1] = '\0';
        at[2] = '\x01';
        at[3] = 'G';
        CHECK(test_expect_error_bytes(RF_FMT_NTU, "garbage.skeleton", t, len, RF_EPARSE, 9, 5,
                                      "expected a number for y of joint ShoulderLeft (4), body 1, "
                                      "frame 1, found '\\xff\\x00\\x01G'",
                                      0));
        free(t);
    }
    CHECK(test_expect_error_bytes(RF_FMT_NTU, "binary.skeleton", "\x89PNG\r\n\x1a\n", 8, RF_EPARSE,
                                  1, 1, "expected an integer for framecount", 0));

    /* Empty and blank files. */
    CHECK(test_expect_error(RF_FMT_NTU, "empty.skeleton", "", RF_ETRUNC, 1, 1, "empty file", 0));
    CHECK(test_expect_error(RF_FMT_NTU, "blank.skeleton", "\r\n \r\n", RF_ETRUNC, 1, 1,
                            "empty file", 0));

    /* Integers where integers belong, in range. */
    s = replace_at_line(ntu_text("1", 1), 5, " 2\n", " 2.0\n");
    CHECK(test_expect_error(RF_FMT_NTU, "state.skeleton", s, RF_EPARSE, 5, 56,
                            "expected an integer for trackingState of joint SpineBase (0)", 0));
    free(s);
    s = replace_at_line(ntu_text("1", 1), 3, " 1 3 0 ", " 1 5 0 ");
    CHECK(test_expect_error(RF_FMT_NTU, "hand.skeleton", s, RF_EPARSE, 3, 27,
                            "handRightState of body 1, frame 1 is 5, expected 0..4", 0));
    free(s);
    s = replace_at_line(ntu_text("1", 1), 3, "72057594037931101", "18446744073709551616");
    CHECK(test_expect_error(RF_FMT_NTU, "id.skeleton", s, RF_EPARSE, 3, 1,
                            "bodyID of body 1, frame 1", 0));
    free(s);
    s = replace_at_line(ntu_text("1", 1), 1, "1", "-1");
    CHECK(test_expect_error(RF_FMT_NTU, "negative.skeleton", s, RF_EPARSE, 1, 1, "found '-1'", 0));
    free(s);

    /* An over-long token is an error, not an overflow. */
    {
        char big[400];
        memset(big, '7', sizeof big - 1);
        big[sizeof big - 1] = '\0';
        CHECK(test_expect_error(RF_FMT_NTU, "long.skeleton", big, RF_EPARSE, 1, 1,
                                "token longer than", 0));
    }
}

static void test_edge_cases(void)
{
    char path[1024];
    int frames;
    rf_take take;

    /* Frames with no bodies; tabs, blank lines and a missing final newline. */
    test_tmp_path(path, sizeof path, "nobodies.skeleton");
    test_write_bytes(path, "  3\r\n0\n\n\t0 0", 12);
    CHECK(test_read_all(path, RF_FMT_NTU, &frames) == 0);
    CHECK(frames == 3);

    /* framecount 0 is an empty take. */
    test_tmp_path(path, sizeof path, "zero.skeleton");
    test_write_bytes(path, "0\r\n", 3);
    CHECK(test_read_all(path, RF_FMT_NTU, &frames) == 0);
    CHECK(frames == 0);

    /* Six bodies fit. */
    {
        size_t cap = 16 + 6 * (sizeof BODY_LINE + 4 + 25 * sizeof JOINT_LINE);
        char *s = malloc(cap), *p = s;
        p += sprintf(p, "1\n6\n");
        for (int b = 0; b < 6; b++) {
            p += sprintf(p, "%d 0 0 0 0 0 0 0 0 2\n25\n", 100 + b);
            for (int j = 0; j < 25; j++)
                p += sprintf(p, "%s", JOINT_LINE);
        }
        test_tmp_path(path, sizeof path, "six.skeleton");
        test_write_bytes(path, s, strlen(s));
        free(s);
        REQUIRE(rf_take_read_file(&take, path, RF_FMT_NTU) == 0);
        REQUIRE(take.count == 1);
        CHECK(take.frames[0].body_count == 6);
        CHECK(take.frames[0].bodies[5].id == 105);
        CHECK(take.frames[0].bodies[5].joints[24].pos.z == 3.5f);
        /* A non-zero quaternion on a leaf is kept: only zero means none. */
        CHECK(take.frames[0].bodies[5].joints[24].flags & RF_JOINT_HAS_ROT);
        rf_take_dispose(&take);
    }
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_two_bodies);
    RUN(test_crlf_equals_lf);
    RUN(test_one_body);
    RUN(test_streaming_stats);
    RUN(test_bad_input);
    RUN(test_edge_cases);
    return TEST_EXIT();
}
