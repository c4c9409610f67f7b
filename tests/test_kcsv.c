/*
 * test_kcsv.c - KinectReader CSV: reading every value and the real clock,
 * writing it back losslessly, the wide style, body choice, the real
 * captures in $RF_SHARED_DATA, and one clear error for each bad input.
 */
#include <locale.h>
#include <stdint.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/take.h"
#include "test.h"

/* round((ticks - origin) / 10), the reader's rule. */
static int64_t ticks_to_us(long long ticks, long long origin)
{
    long long d = ticks - origin;
    return (int64_t)(d / 10 + (d % 10 >= 5));
}

/* An independent reading of a KinectReader file: checks every value of
 * take against it. Returns the number of records. */
static size_t check_take_against_file(const rf_take *take, const char *path)
{
    char *text = test_slurp(path, NULL), *save = NULL;
    size_t rec = 0;
    long long origin = 0;
    if (!text) {
        CHECK(text != NULL);
        return 0;
    }
    for (char *line = strtok_r(text, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        if (line[0] == '\r' || line[0] == '\0')
            continue;
        char *fsave = NULL, *fld = strtok_r(line, ",\r", &fsave);
        long long ticks = strtoll(fld, NULL, 10);
        if (rec == 0)
            origin = ticks;
        if (rec >= take->count) {
            rec++;
            continue;
        }
        const rf_frame *fr = &take->frames[rec];
        CHECK(fr->t_us == ticks_to_us(ticks, origin));
        CHECK(fr->flags == RF_FRAME_BODY);
        CHECK(fr->body_count == 1);
        const rf_body *b = &fr->bodies[0];
        CHECK(b->id == 0);
        CHECK(b->state == RF_TRACK_TRACKED);
        CHECK(b->hand_state[RF_LEFT] == RF_HAND_UNKNOWN);
        CHECK(b->hand_state[RF_RIGHT] == RF_HAND_UNKNOWN);
        for (int j = 0; j < 25; j++) {
            float v[3];
            for (int a = 0; a < 3; a++)
                v[a] = strtof(strtok_r(NULL, ",\r", &fsave), NULL);
            long st = strtol(strtok_r(NULL, ",\r", &fsave), NULL, 10);
            const rf_joint *jt = &b->joints[j];
            CHECK(jt->pos.x == v[0]);
            CHECK(jt->pos.y == v[1]);
            CHECK(jt->pos.z == v[2]);
            CHECK(jt->state == st);
            CHECK(jt->flags == 0);
        }
        CHECK(strtok_r(NULL, ",\r", &fsave) == NULL);
        rec++;
    }
    CHECK(take->count == rec);
    CHECK(take->meta.clock_origin == origin);
    free(text);
    return rec;
}

static int takes_equal(const rf_take *a, const rf_take *b, double tol)
{
    if (a->count != b->count)
        return 0;
    for (size_t f = 0; f < a->count; f++) {
        const rf_frame *x = &a->frames[f], *y = &b->frames[f];
        if (x->t_us != y->t_us || x->body_count != y->body_count)
            return 0;
        for (uint32_t i = 0; i < x->body_count; i++)
            for (int j = 0; j < 25; j++) {
                const rf_joint *s = &x->bodies[i].joints[j], *t = &y->bodies[i].joints[j];
                if (fabs((double)s->pos.x - t->pos.x) > tol ||
                    fabs((double)s->pos.y - t->pos.y) > tol ||
                    fabs((double)s->pos.z - t->pos.z) > tol || s->state != t->state ||
                    s->flags != t->flags)
                    return 0;
            }
    }
    return 1;
}

static int starts_with(const char *s, const char *prefix)
{
    return strncmp(s, prefix, strlen(prefix)) == 0;
}

/* Writes take to path (Kinect style unless opt says otherwise). */
static int write_take(const rf_take *take, const char *path, const rf_write_options *opt)
{
    rf_writer *w = NULL;
    int err = rf_writer_open(&w, path, RF_FMT_KCSV, &take->meta, opt);
    if (err < 0)
        return err;
    for (size_t i = 0; i < take->count; i++)
        if ((err = rf_writer_write(w, &take->frames[i])) < 0) {
            rf_writer_abort(w);
            return err;
        }
    return rf_writer_close(w);
}

/* ---- the fixture ---- */

static void test_read_fixture(void)
{
    char path[1024];
    rf_take take;
    test_data_path(path, sizeof path, "kinect_small.csv");
    REQUIRE(rf_take_read_file(&take, path, RF_FMT_UNKNOWN) == 0);
    CHECK(take.meta.joint_set == RF_JOINTS_KINECT2);
    CHECK(take.meta.joint_count == 25);
    CHECK(take.meta.nominal_fps == 30.0f);
    CHECK(take.meta.clock_tick_ns == 100);
    CHECK(take.meta.clock_origin == 89810293609ll);
    CHECK(strcmp(take.meta.source, "KinectReader CSV kinect_small.csv") == 0);
    REQUIRE(take.count == 20);
    CHECK(take.frames[0].t_us == 0);
    /* 89810634305 - 89810293609 = 340696 ticks = 34069.6 us: rounded, not cut. */
    CHECK(take.frames[1].t_us == 34070);
    const rf_joint *j0 = &take.frames[0].bodies[0].joints[0];
    CHECK(j0->pos.x == 0.0111604f);
    CHECK(j0->pos.y == -0.367822f);
    CHECK(j0->pos.z == 2.69467f);
    CHECK(j0->state == RF_TRACK_TRACKED);
    CHECK(j0->flags == 0);
    const rf_joint *thumb = &take.frames[0].bodies[0].joints[24];
    CHECK(thumb->pos.x == 0.196068f);
    CHECK(thumb->pos.y == -0.367801f);
    CHECK(thumb->pos.z == 2.55712f);
    CHECK(check_take_against_file(&take, path) == 20);
    rf_take_dispose(&take);
}

static void test_crlf_and_blank_lines(void)
{
    char path[1024], crlf[1024];
    size_t len;
    rf_take a, b;
    test_data_path(path, sizeof path, "kinect_small.csv");
    char *text = test_slurp(path, &len);
    REQUIRE(text != NULL);
    /* CRLF, blank lines in between (one with blanks), no final newline. */
    char *out = malloc(len * 2 + 64), *p = out;
    int lines = 0;
    for (size_t i = 0; i < len; i++) {
        if (text[i] == '\n') {
            if (i + 1 == len)
                break;
            *p++ = '\r';
            *p++ = '\n';
            if (++lines % 5 == 0) {
                memcpy(p, lines % 10 ? "\r\n" : " \t\r\n", lines % 10 ? 2 : 4);
                p += lines % 10 ? 2 : 4;
            }
        } else {
            *p++ = text[i];
        }
    }
    test_tmp_path(crlf, sizeof crlf, "kinect_small_crlf.csv");
    test_write_bytes(crlf, out, (size_t)(p - out));
    free(out);
    free(text);
    REQUIRE(rf_take_read_file(&a, path, RF_FMT_KCSV) == 0);
    REQUIRE(rf_take_read_file(&b, crlf, RF_FMT_KCSV) == 0);
    CHECK(a.count == 20);
    CHECK(takes_equal(&a, &b, 0.0));
    CHECK(a.meta.clock_origin == b.meta.clock_origin);
    rf_take_dispose(&a);
    rf_take_dispose(&b);
}

/* ---- writing ---- */

static void test_roundtrip(void)
{
    char path[1024], out1[1024], out2[1024];
    rf_take a, b, c;
    test_data_path(path, sizeof path, "kinect_small.csv");
    test_tmp_path(out1, sizeof out1, "roundtrip1.csv");
    test_tmp_path(out2, sizeof out2, "roundtrip2.csv");
    REQUIRE(rf_take_read_file(&a, path, RF_FMT_KCSV) == 0);
    REQUIRE(write_take(&a, out1, NULL) == 0);
    REQUIRE(rf_take_read_file(&b, out1, RF_FMT_KCSV) == 0);
    CHECK(takes_equal(&a, &b, 1e-6));
    CHECK(takes_equal(&a, &b, 0.0)); /* %.9g: floats come back bit for bit */
    CHECK(b.meta.clock_origin == a.meta.clock_origin);
    CHECK(b.meta.clock_tick_ns == 100);

    /* The written clock: the original ticks to the microsecond (within 5
     * ticks, the take's resolution), the origin exactly. */
    char *orig = test_slurp(path, NULL), *mine = test_slurp(out1, NULL);
    REQUIRE(orig);
    REQUIRE(mine);
    char *ps = NULL, *qs = NULL;
    char *p = strtok_r(orig, "\n", &ps), *q = strtok_r(mine, "\n", &qs);
    int n = 0;
    for (; p && q; p = strtok_r(NULL, "\n", &ps), q = strtok_r(NULL, "\n", &qs), n++) {
        long long tp = strtoll(p, NULL, 10), tq = strtoll(q, NULL, 10);
        CHECK(llabs(tp - tq) <= 5);
        if (n == 0)
            CHECK(tp == tq);
        /* The joints come out as they went in, character for character. */
        CHECK(strcmp(strchr(p, ','), strchr(q, ',')) == 0);
        CHECK(q[strlen(q) - 1] == ','); /* trailing comma */
    }
    CHECK(n == 20);
    CHECK(!p);
    CHECK(!q);
    free(orig);
    free(mine);

    /* Writing what was read from our own output changes nothing. */
    REQUIRE(write_take(&b, out2, NULL) == 0);
    char *one = test_slurp(out1, NULL), *two = test_slurp(out2, NULL);
    CHECK(one != NULL);
    CHECK(two != NULL);
    if (one && two)
        CHECK(strcmp(one, two) == 0);
    free(one);
    free(two);
    REQUIRE(rf_take_read_file(&c, out2, RF_FMT_KCSV) == 0);
    CHECK(takes_equal(&b, &c, 0.0));
    rf_take_dispose(&a);
    rf_take_dispose(&b);
    rf_take_dispose(&c);
}

/* A small take built by hand: frame i has body_count[i] bodies. */
static void make_take(rf_take *take, const rf_take_meta *meta, const int *body_counts, int n)
{
    rf_frame frame;
    rf_take_init(take, meta);
    if (rf_frame_init(&frame, meta->joint_count) < 0)
        return;
    for (int i = 0; i < n; i++) {
        rf_frame_clear(&frame);
        frame.t_us = (int64_t)i * 33333;
        frame.flags = RF_FRAME_BODY;
        for (int b = 0; b < body_counts[i]; b++) {
            rf_body *body = rf_frame_add_body(&frame, (uint64_t)(10 + b));
            /* Body 0 is not tracked in odd frames. */
            body->state = (b == 0 && i % 2) ? RF_TRACK_NOT_TRACKED : RF_TRACK_TRACKED;
            for (size_t j = 0; j < meta->joint_count; j++) {
                body->joints[j].pos = rf_vec3_make((float)b + 0.001f * (float)j, -0.5f * (float)i,
                                                   2.0f + 1e-7f * (float)j);
                body->joints[j].state = (uint8_t)((j + (size_t)b) % 3);
            }
        }
        rf_take_append(take, &frame);
    }
    rf_frame_dispose(&frame);
}

static void test_body_choice(void)
{
    static const int counts[5] = {1, 2, 0, 1, 2};
    char path[1024];
    rf_take_meta meta;
    rf_take take, back;
    rf_write_options opt;
    rf_take_meta_init_kinect(&meta);
    meta.nominal_fps = 30;
    make_take(&take, &meta, counts, 5);
    REQUIRE(take.count == 5);
    test_tmp_path(path, sizeof path, "bodies.csv");

    /* First tracked: body 0 in even frames, body 1 in odd; frame 2 (no
     * body) and frame 3 (its only body untracked) are skipped. */
    rf_write_options_init(&opt);
    REQUIRE(write_take(&take, path, &opt) == 0);
    REQUIRE(rf_take_read_file(&back, path, RF_FMT_KCSV) == 0);
    REQUIRE(back.count == 3);
    CHECK(back.meta.clock_origin == 0); /* no 100 ns clock in the take: t_us * 10 */
    CHECK(back.frames[0].t_us == 0);
    CHECK(back.frames[1].t_us == 33333);
    CHECK(back.frames[2].t_us == 4 * 33333);
    CHECK(back.frames[0].bodies[0].joints[3].pos.x == 0.001f * 3.0f);
    CHECK(back.frames[1].bodies[0].joints[3].pos.x == 1.0f + 0.001f * 3.0f);
    CHECK(back.frames[1].bodies[0].joints[3].pos.y == -0.5f);
    CHECK(back.frames[1].bodies[0].joints[24].pos.z == 2.0f + 1e-7f * 24.0f);
    CHECK(back.frames[1].bodies[0].joints[3].state == (3 + 1) % 3);
    CHECK(back.frames[2].bodies[0].joints[3].pos.x == 0.001f * 3.0f);
    rf_take_dispose(&back);
    char *text = test_slurp(path, NULL);
    REQUIRE(text != NULL);
    CHECK(strncmp(text, "0,", 2) == 0);
    CHECK(strstr(text, "\n333330,"));
    free(text);

    /* A chosen index: frames without it are skipped. */
    opt.body = 1;
    REQUIRE(write_take(&take, path, &opt) == 0);
    REQUIRE(rf_take_read_file(&back, path, RF_FMT_KCSV) == 0);
    REQUIRE(back.count == 2);
    /* The reader's clock starts at the first line it sees. */
    CHECK(back.meta.clock_origin == 333330);
    CHECK(back.frames[0].t_us == 0);
    CHECK(back.frames[1].t_us == 3 * 33333);
    CHECK(back.frames[0].bodies[0].joints[0].pos.x == 1.0f);
    rf_take_dispose(&back);

    /* With the KinectReader clock, ticks continue from its origin. */
    take.meta.clock_origin = 5000000000ll;
    take.meta.clock_tick_ns = 100;
    opt.body = 0;
    REQUIRE(write_take(&take, path, &opt) == 0);
    text = test_slurp(path, NULL);
    REQUIRE(text != NULL);
    CHECK(strncmp(text, "5000000000,", 11) == 0);
    CHECK(strstr(text, "\n5000333330,"));
    free(text);
    REQUIRE(rf_take_read_file(&back, path, RF_FMT_KCSV) == 0);
    CHECK(back.meta.clock_origin == 5000000000ll);
    CHECK(back.count == 4);
    CHECK(back.frames[3].t_us == 4 * 33333);
    rf_take_dispose(&back);

    /* Bad body indices are refused at open. */
    rf_writer *w = NULL;
    opt.body = -2;
    CHECK(rf_writer_open(&w, path, RF_FMT_KCSV, &take.meta, &opt) == RF_EINVAL);
    opt.body = RF_MAX_BODIES;
    CHECK(rf_writer_open(&w, path, RF_FMT_KCSV, &take.meta, &opt) == RF_EINVAL);

    /* Time must not run backwards in the output either. */
    opt.body = -1;
    REQUIRE(rf_writer_open(&w, path, RF_FMT_KCSV, &take.meta, &opt) == 0);
    CHECK(rf_writer_write(w, &take.frames[1]) == 0);
    CHECK(rf_writer_write(w, &take.frames[0]) == RF_EINVAL);
    CHECK(rf_writer_close(w) < 0);
    rf_take_dispose(&take);
}

/* Bad numbers from a live source are written as the reader's repairs
 * would leave them: NotTracked at the origin, so the file stays readable. */
static void test_nonfinite_written_safely(void)
{
    static const int counts[1] = {1};
    char path[1024];
    rf_take_meta meta;
    rf_take take, back;
    rf_take_meta_init_kinect(&meta);
    make_take(&take, &meta, counts, 1);
    REQUIRE(take.count == 1);
    take.frames[0].bodies[0].joints[4].pos.y = NAN;
    take.frames[0].bodies[0].joints[4].state = RF_TRACK_TRACKED;
    take.frames[0].bodies[0].joints[5].pos.z = INFINITY;
    test_tmp_path(path, sizeof path, "nonfinite.csv");
    REQUIRE(write_take(&take, path, NULL) == 0);
    REQUIRE(rf_take_read_file(&back, path, RF_FMT_KCSV) == 0);
    REQUIRE(back.count == 1);
    const rf_joint *j4 = &back.frames[0].bodies[0].joints[4];
    CHECK(j4->pos.x == 0);
    CHECK(j4->pos.y == 0);
    CHECK(j4->pos.z == 0);
    CHECK(j4->state == 0);
    CHECK(back.frames[0].bodies[0].joints[5].state == 0);
    CHECK(back.frames[0].bodies[0].joints[6].pos.x == 0.001f * 6.0f);
    rf_take_dispose(&back);
    rf_take_dispose(&take);
}

static void test_wide_and_joint_sets(void)
{
    char path[1024], src[1024];
    rf_take take;
    rf_write_options opt;
    rf_writer *w = NULL;

    /* Wide style from the Kinect fixture. */
    test_data_path(src, sizeof src, "kinect_small.csv");
    test_tmp_path(path, sizeof path, "wide.csv");
    REQUIRE(rf_take_read_file(&take, src, RF_FMT_KCSV) == 0);
    rf_write_options_init(&opt);
    opt.csv_style = RF_CSV_WIDE;
    REQUIRE(write_take(&take, path, &opt) == 0);
    char *text = test_slurp(path, NULL);
    REQUIRE(text != NULL);
    CHECK(starts_with(text, "time_s,SpineBase_x,SpineBase_y,SpineBase_z,SpineMid_x,"));
    CHECK(strstr(text, ",ThumbRight_x,ThumbRight_y,ThumbRight_z\n0.000000,0.0111604,-0.367822,"
                       "2.69467,") != NULL);
    CHECK(strstr(text, "\n0.034070,0.0115979,") != NULL);
    int lines = 0, commas = 0;
    for (char *p = text; *p; p++) {
        lines += *p == '\n';
        commas += *p == ',';
    }
    CHECK(lines == 21);
    CHECK(commas == 21 * 75);
    free(text);
    rf_take_dispose(&take);

    /* A custom skeleton: the Kinect style refuses it, the wide one works. */
    rf_take_meta meta;
    memset(&meta, 0, sizeof meta);
    meta.joint_set = RF_JOINTS_CUSTOM;
    meta.joint_count = 2;
    strcpy(meta.joint_names[0], "Hips");
    strcpy(meta.joint_names[1], "Left \"Hand\", end");
    meta.joint_parents[0] = -1;
    meta.joint_parents[1] = 0;
    rf_write_options_init(&opt);
    CHECK(rf_writer_open(&w, path, RF_FMT_KCSV, &meta, &opt) == RF_EUNSUP);
    CHECK(strstr(rf_error_last()->message, "csv output needs the 25 Kinect joints") != NULL);
    rf_take_meta kin;
    rf_take_meta_init_kinect(&kin);
    kin.joint_count = 20;
    CHECK(rf_writer_open(&w, path, RF_FMT_KCSV, &kin, &opt) == RF_EUNSUP);

    static const int counts[3] = {1, 1, 1};
    make_take(&take, &meta, counts, 3);
    take.frames[2].t_us = 1234567891;
    opt.csv_style = RF_CSV_WIDE;
    opt.body = 0; /* frame 1's body is not tracked: written all the same */
    REQUIRE(write_take(&take, path, &opt) == 0);
    text = test_slurp(path, NULL);
    static const char expected[] = "time_s,Hips_x,Hips_y,Hips_z,\"Left \"\"Hand\"\", end_x\","
                                   "\"Left \"\"Hand\"\", end_y\",\"Left \"\"Hand\"\", end_z\"\n"
                                   "0.000000,0,-0,2,0.001,-0,2\n"
                                   "0.033333,0,-0.5,2,0.001,-0.5,2\n"
                                   "1234.567891,0,-1,2,0.001,-1,2\n";
    CHECK_EQ_STR(text, expected);
    free(text);
    rf_take_dispose(&take);
}

/* A caller's decimal-comma locale changes neither reading nor writing. */
static void test_locale_independent(void)
{
    static const char *const names[] = {"de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "de_DE"};
    char path[1024], out[1024];
    rf_take a, b;
    const char *set = NULL;
    for (size_t i = 0; i < sizeof names / sizeof names[0] && !set; i++)
        set = setlocale(LC_NUMERIC, names[i]);
    if (!set) {
        printf("(no decimal-comma locale installed: skipped)\n");
        return;
    }
    test_data_path(path, sizeof path, "kinect_small.csv");
    test_tmp_path(out, sizeof out, "locale.csv");
    int read_ok = rf_take_read_file(&a, path, RF_FMT_KCSV) == 0;
    int write_ok = read_ok && write_take(&a, out, NULL) == 0;
    setlocale(LC_NUMERIC, "C");
    CHECK(read_ok);
    CHECK(write_ok);
    if (!write_ok) {
        if (read_ok)
            rf_take_dispose(&a);
        return;
    }
    REQUIRE(rf_take_read_file(&b, out, RF_FMT_KCSV) == 0);
    CHECK(takes_equal(&a, &b, 0.0));
    CHECK(a.frames[0].bodies[0].joints[0].pos.x == 0.0111604f);
    rf_take_dispose(&a);
    rf_take_dispose(&b);
}

/* ---- the real captures ---- */

static void test_shared_captures(void)
{
    static const char *const names[] = {"Ges01_wavehand.csv",     "Ges02_balancinghands.csv",
                                        "Ges03_drawlines.csv",    "Ges04_comehere.csv",
                                        "Ges05_demopoint.csv",    "Ges06_chickenwing.csv",
                                        "KinectReader_joints.csv"};
    char rel[256], path[1024];
    int found = 0, long_gaps = 0;
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        snprintf(rel, sizeof rel, "kinect2_csv/%s", names[i]);
        if (!test_shared_path(path, sizeof path, rel))
            continue;
        found++;
        /* Frames = lines (the last one may lack its newline). */
        size_t len, lines = 0;
        char *text = test_slurp(path, &len);
        REQUIRE(text != NULL);
        for (size_t k = 0; k < len; k++)
            lines += text[k] == '\n';
        if (len && text[len - 1] != '\n')
            lines++;
        free(text);
        rf_take take;
        int err = rf_take_read_file(&take, path, RF_FMT_UNKNOWN);
        CHECK(err == 0);
        if (err < 0) {
            char msg[1024];
            fprintf(stderr, "%s\n", rf_error_format(msg, sizeof msg));
            continue;
        }
        CHECK(take.count == lines);
        CHECK(check_take_against_file(&take, path) == lines);
        /* ~33 ms apart, with dropped frames showing as ~67 ms gaps. */
        int gaps = 0;
        for (size_t f = 1; f < take.count; f++) {
            int64_t d = take.frames[f].t_us - take.frames[f - 1].t_us;
            CHECK(d >= 20000);
            CHECK(d <= 75000);
            if (d >= 60000 && d <= 75000)
                gaps++;
        }
        CHECK(gaps >= 1);
        long_gaps += gaps;

        /* Written back: the same joints text, the same microseconds. */
        char out[1024];
        rf_take back;
        test_tmp_path(out, sizeof out, "shared_roundtrip.csv");
        CHECK(write_take(&take, out, NULL) == 0);
        CHECK(rf_take_read_file(&back, out, RF_FMT_KCSV) == 0);
        CHECK(takes_equal(&take, &back, 0.0));
        CHECK(back.meta.clock_origin == take.meta.clock_origin);
        rf_take_dispose(&back);
        char *a = test_slurp(path, NULL), *b = test_slurp(out, NULL);
        char *as = NULL, *bs = NULL, *p = a ? strtok_r(a, "\n", &as) : NULL;
        char *q = b ? strtok_r(b, "\n", &bs) : NULL;
        size_t same = 0;
        for (; p && q; p = strtok_r(NULL, "\n", &as), q = strtok_r(NULL, "\n", &bs))
            same += strcmp(strchr(p, ','), strchr(q, ',')) == 0;
        CHECK(same == lines);
        free(a);
        free(b);
        rf_take_dispose(&take);
    }
    if (!found) {
        printf("(shared kinect2_csv captures not found: skipped)\n");
        return;
    }
    printf("%d real captures read, %d dropped-frame gaps of ~67 ms\n", found, long_gaps);
}

/* ---- bad input ---- */

/* A valid line: ticks, then 25 x "0.5,-0.25,2.75,2", trailing comma. */
static void csv_line(char *out, long long ticks)
{
    char *p = out + sprintf(out, "%lld,", ticks);
    for (int j = 0; j < 25; j++)
        p += sprintf(p, "0.5,-0.25,2.75,2,");
    strcpy(p, "\n");
}

/* Column (1-based) of field f (0 = timestamp) in a csv_line of ticks. */
static long field_col(long long ticks, int f)
{
    char buf[32];
    long col = (long)snprintf(buf, sizeof buf, "%lld", ticks) + 2;
    static const int widths[4] = {4, 6, 5, 2}; /* "0.5," "-0.25," "2.75," "2," */
    for (int k = 1; k < f; k++)
        col += widths[(k - 1) % 4];
    return f == 0 ? 1 : col;
}

/* Replaces field f of line (a csv_line) with text. */
static void set_field(char *line, int f, const char *text)
{
    char *start = line;
    for (int k = 0; k < f; k++)
        start = strchr(start, ',') + 1;
    char *end = strpbrk(start, ",\n");
    char rest[4096];
    strcpy(rest, end);
    strcpy(start, text);
    strcat(start, rest);
}

/* Three valid lines with line 3's field f replaced by with. */
static char *three_lines_with(int f, const char *with)
{
    char *s = malloc(3 * 1024), *p = s;
    for (int i = 0; i < 3; i++) {
        csv_line(p, 1000000 + 333333 * i);
        if (i == 2 && f >= 0)
            set_field(p, f, with);
        p += strlen(p);
    }
    return s;
}

static void test_bad_input(void)
{
    char *s;
    char path[1024];
    int frames;
    const long long t3 = 1000000 + 2 * 333333;

    s = three_lines_with(-1, NULL);
    test_tmp_path(path, sizeof path, "good.csv");
    test_write_bytes(path, s, strlen(s));
    CHECK(test_read_all(path, RF_FMT_KCSV, &frames) == 0);
    CHECK(frames == 3);
    free(s);

    /* Bad numbers: field 1 + 4j + axis. */
    s = three_lines_with(1 + 4 * 2, "nan");
    CHECK(test_expect_error(RF_FMT_KCSV, "nan.csv", s, RF_EPARSE, 3, field_col(t3, 9),
                            "X of joint Neck (2) is 'nan': NaN and infinity are not allowed", 2));
    free(s);
    s = three_lines_with(3 + 4 * 24, "-INF");
    CHECK(test_expect_error(RF_FMT_KCSV, "inf.csv", s, RF_EPARSE, 3, field_col(t3, 99),
                            "Z of joint ThumbRight", 2));
    free(s);
    s = three_lines_with(2, "1.5e40");
    CHECK(test_expect_error(RF_FMT_KCSV, "range.csv", s, RF_EPARSE, 3, field_col(t3, 2),
                            "outside the float range", 2));
    free(s);
    s = three_lines_with(6, "0x10");
    CHECK(test_expect_error(RF_FMT_KCSV, "hex.csv", s, RF_EPARSE, 3, field_col(t3, 6),
                            "expected a number for Y of joint SpineMid (1), found '0x10'", 2));
    free(s);
    s = three_lines_with(7, "");
    CHECK(test_expect_error(RF_FMT_KCSV, "emptyfield.csv", s, RF_EPARSE, 3, field_col(t3, 7),
                            "found ''", 2));
    free(s);

    /* States 0..2 only. */
    s = three_lines_with(4 + 4 * 5, "3");
    CHECK(test_expect_error(RF_FMT_KCSV, "state.csv", s, RF_EPARSE, 3, field_col(t3, 24),
                            "TrackingState of joint ElbowLeft (5) is '3', expected 0, 1 or 2", 2));
    free(s);

    /* Garbage bytes, NUL included. */
    {
        char *t = three_lines_with(5, "@@@@");
        size_t len = strlen(t);
        char *at = strstr(t, "@@@@");
        at[0] = '\xfe';
        at[1] = '\0';
        at[2] = '\x7f';
        CHECK(test_expect_error_bytes(RF_FMT_KCSV, "garbage.csv", t, len, RF_EPARSE, 3,
                                      field_col(t3, 5), "found '\\xfe\\x00\\x7f@'", 2));
        free(t);
    }
    CHECK(test_expect_error_bytes(RF_FMT_KCSV, "binary.csv", "\x89PNG\r\n\x1a\n", 8, RF_EPARSE, 1,
                                  1, "expected a timestamp", 0));
    CHECK(test_expect_error(RF_FMT_KCSV, "header.csv", "time_s,SpineBase_x\n0,1\n", RF_EPARSE, 1, 1,
                            "expected a timestamp (integer, 100 ns ticks), found 'time_s'", 0));
    s = three_lines_with(0, "12.5");
    CHECK(test_expect_error(RF_FMT_KCSV, "ticks.csv", s, RF_EPARSE, 3, 1, "found '12.5'", 2));
    free(s);
    s = three_lines_with(0, "99999999999999999999");
    CHECK(test_expect_error(RF_FMT_KCSV, "ticks_range.csv", s, RF_EPARSE, 3, 1, "out of range", 2));
    free(s);

    /* Wrong field counts: short lines end where the fields stop. */
    {
        char line[4096];
        csv_line(line, t3);
        char *cut = line;
        for (int k = 0; k < 57; k++)
            cut = strchr(cut, ',') + 1;
        strcpy(cut - 1, "\n"); /* 57 fields, no trailing comma */
        char *t = three_lines_with(-1, NULL);
        char *third = strchr(strchr(t, '\n') + 1, '\n') + 1;
        strcpy(third, line);
        CHECK(test_expect_error(RF_FMT_KCSV, "short.csv", t, RF_EPARSE, 3, (long)(cut - line),
                                "line has 57 fields, expected 101", 2));
        /* The same cut without a newline (a torn last line). */
        t[strlen(t) - 1] = '\0';
        CHECK(test_expect_error(RF_FMT_KCSV, "torn.csv", t, RF_EPARSE, 3, (long)(cut - line),
                                "line has 57 fields, expected 101", 2));
        free(t);
    }
    CHECK(test_expect_error(RF_FMT_KCSV, "onefield.csv", "123\n", RF_EPARSE, 1, 4,
                            "line has 1 field", 0));
    s = three_lines_with(100, "2,7");
    CHECK(test_expect_error(RF_FMT_KCSV, "long.csv", s, RF_EPARSE, 3, field_col(t3, 101),
                            "too many fields", 2));
    free(s);
    s = three_lines_with(100, "2,,");
    CHECK(test_expect_error(RF_FMT_KCSV, "commas.csv", s, RF_EPARSE, 3, field_col(t3, 101),
                            "too many fields", 2));
    free(s);

    /* Time running backwards names its line. */
    s = three_lines_with(0, "1000001");
    CHECK(test_expect_error(RF_FMT_KCSV, "backwards.csv", s, RF_EPARSE, 3, 1,
                            "time runs backwards on line 3: 1000001 ticks after 1333333", 2));
    free(s);

    /* Empty and blank files. */
    CHECK(test_expect_error(RF_FMT_KCSV, "empty.csv", "", RF_ETRUNC, 1, 1, "no frames", 0));
    CHECK(
        test_expect_error(RF_FMT_KCSV, "blank.csv", "\r\n  \n\n", RF_ETRUNC, 4, 1, "no frames", 0));

    /* An over-long field is an error, not an overflow. */
    {
        char big[300];
        memset(big, '1', sizeof big - 1);
        big[sizeof big - 1] = '\0';
        CHECK(test_expect_error(RF_FMT_KCSV, "bigfield.csv", big, RF_EPARSE, 1, 1,
                                "field longer than", 0));
    }
}

static void test_edge_cases(void)
{
    char path[1024], line[4096];
    int frames;
    rf_take take;

    /* Equal timestamps are fine; no trailing comma is fine; spaces around
     * fields are fine; the rounding goes to the nearest microsecond. */
    csv_line(line, 100);
    char text[3 * 4096];
    strcpy(text, line);
    strcat(text, line);
    csv_line(line, 114);
    line[strlen(line) - 2] = '\n';
    line[strlen(line) - 1] = '\0';
    strcat(text, line);
    csv_line(line, 125);
    char *p = strchr(line, ',');
    memmove(p + 2, p, strlen(p) + 1);
    p[0] = ' ';
    p[1] = ' ';
    strcat(text, line);
    test_tmp_path(path, sizeof path, "edges.csv");
    test_write_bytes(path, text, strlen(text));
    CHECK(test_read_all(path, RF_FMT_KCSV, &frames) == 0);
    CHECK(frames == 4);
    REQUIRE(rf_take_read_file(&take, path, RF_FMT_KCSV) == 0);
    REQUIRE(take.count == 4);
    CHECK(take.frames[0].t_us == 0);
    CHECK(take.frames[1].t_us == 0);
    CHECK(take.frames[2].t_us == 1); /* 1.4 us */
    CHECK(take.frames[3].t_us == 3); /* 2.5 us rounds up */
    CHECK(take.frames[3].bodies[0].joints[24].state == 2);
    rf_take_dispose(&take);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_read_fixture);
    RUN(test_crlf_and_blank_lines);
    RUN(test_roundtrip);
    RUN(test_body_choice);
    RUN(test_nonfinite_written_safely);
    RUN(test_wide_and_joint_sets);
    RUN(test_locale_independent);
    RUN(test_shared_captures);
    RUN(test_bad_input);
    RUN(test_edge_cases);
    return TEST_EXIT();
}
