/*
 * test_llf.c - the Live Link Face CSV reader: timecodes and the implied
 * rate, columns by name, head pose, repairs and errors.
 */
#include "test.h"

#include <stdint.h>
#include <strings.h>

#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/format.h"

/* ---- timecodes ---- */

static void test_timecode(void)
{
    rf_timecode tc;
    REQUIRE(rf_face_timecode_parse(&tc, "19:34:53:30.640") == 0);
    CHECK(tc.hours == 19);
    CHECK(tc.minutes == 34);
    CHECK(tc.seconds == 53);
    CHECK_NEAR(tc.frames, 30.64, 1e-9);
    CHECK_NEAR(rf_face_timecode_seconds(&tc, 60.0), 19 * 3600 + 34 * 60 + 53 + 30.64 / 60.0, 1e-9);
    CHECK_NEAR(rf_face_timecode_seconds(&tc, 0.0), 19 * 3600 + 34 * 60 + 53, 1e-9);
    CHECK(rf_face_timecode_parse(&tc, "00:00:00:00") == 0);
    CHECK(tc.frames == 0.0);
    CHECK(rf_face_timecode_parse(&tc, "1:2:3:4") == 0);
    CHECK(tc.seconds == 3);
    CHECK(tc.frames == 4.0);
    CHECK(rf_face_timecode_parse(&tc, "07:44:57;02.944") == 0);
    CHECK_NEAR(tc.frames, 2.944, 1e-9);
    static const char *const bad[] = {"",
                                      "19:34:53",
                                      "24:00:00:00",
                                      "19:60:00:00",
                                      "19:00:60:00",
                                      "19:00:00:120",
                                      "19:00:00:10.",
                                      "19:00:00:10.5x",
                                      "a:b:c:d",
                                      "19:34:53:30.640 ",
                                      "-1:00:00:00",
                                      "19:34:53:1234",
                                      "123:00:00:00",
                                      "19.34.53.30"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        if (rf_face_timecode_parse(&tc, bad[i]) != RF_EPARSE)
            fprintf(stderr, "accepted '%s'\n", bad[i]);
        CHECK(rf_face_timecode_parse(&tc, bad[i]) == RF_EPARSE);
    }
    CHECK(rf_face_timecode_rate(0.0) == 24.0);
    CHECK(rf_face_timecode_rate(23.9) == 24.0);
    CHECK(rf_face_timecode_rate(24.0) == 25.0);
    CHECK(rf_face_timecode_rate(29.99) == 30.0);
    CHECK(rf_face_timecode_rate(30.0) == 50.0);
    CHECK(rf_face_timecode_rate(59.9) == 60.0);
    CHECK(rf_face_timecode_rate(60.0) == 0.0);
    CHECK(rf_face_timecode_rate(-1.0) == 0.0);
    CHECK(rf_face_timecode_rate(NAN) == 0.0);
}

/* ---- composing files ---- */

static char header[4096];
static char cols[96][48];
static int ncols;

/* The header of the fixture (the shared livelinkface_csv_header.txt). */
static int load_header(void)
{
    char path[1024];
    test_data_path(path, sizeof path, "livelinkface_small.csv");
    FILE *fp = fopen(path, "r");
    if (!fp || !fgets(header, sizeof header, fp)) {
        if (fp)
            fclose(fp);
        return -1;
    }
    fclose(fp);
    header[strcspn(header, "\r\n")] = '\0';
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s", header);
    ncols = 0;
    for (char *t = strtok(tmp, ","); t && ncols < 96; t = strtok(NULL, ","))
        snprintf(cols[ncols++], sizeof cols[0], "%s", t);
    return 0;
}

/* ARKit index of a column name (case-insensitive), -1 for others. */
static int arkit_index(const char *name)
{
    rf_take_meta m;
    rf_take_meta_init_kinect(&m);
    rf_take_meta_set_face(&m, RF_FACE_ARKIT52);
    for (int k = 0; k < 52; k++)
        if (strcasecmp(m.face_channel_names[k], name) == 0)
            return k;
    return -1;
}

/* The fixture's values: shape k of row i is 0.01 (k + 1) + 0.001 i. */
static double shape_value(int k, int i)
{
    return 0.01 * (k + 1) + 0.001 * i;
}

/* Appends one row in the header's column order; the column named `col`
 * (may be NULL) gets `val` instead. */
static void add_row(char *buf, size_t size, const char *tc, int i, const char *col, const char *val)
{
    size_t o = strlen(buf);
    for (int c = 0; c < ncols; c++) {
        char v[64];
        int k = arkit_index(cols[c]);
        if (col && strcmp(cols[c], col) == 0)
            snprintf(v, sizeof v, "%s", val);
        else if (strcmp(cols[c], "Timecode") == 0)
            snprintf(v, sizeof v, "%s", tc);
        else if (strcmp(cols[c], "BlendShapeCount") == 0)
            snprintf(v, sizeof v, "61");
        else if (k >= 0)
            snprintf(v, sizeof v, "%.4f", shape_value(k, i));
        else if (strcmp(cols[c], "HeadYaw") == 0)
            snprintf(v, sizeof v, "%.4f", 0.1 * i);
        else
            snprintf(v, sizeof v, "0");
        o += (size_t)snprintf(buf + o, size - o, "%s%s", c ? "," : "", v);
    }
    snprintf(buf + o, size - o, "\n");
}

static const char *write_tmp(const char *name, const char *text)
{
    static char path[1024];
    test_tmp_path(path, sizeof path, name);
    FILE *fp = fopen(path, "wb");
    if (!fp)
        return NULL;
    fputs(text, fp);
    fclose(fp);
    return path;
}

/* Reads a whole file as Live Link Face CSV; 0 or the error. */
static int read_llf(const char *path, rf_take *take)
{
    return rf_take_read_file(take, path, RF_FMT_LLF_CSV);
}

/* ---- the fixture ---- */

static void test_fixture(void)
{
    char path[1024];
    rf_reader *r = NULL;
    rf_frame f;
    test_data_path(path, sizeof path, "livelinkface_small.csv");
    rf_format fmt = RF_FMT_UNKNOWN;
    REQUIRE(rf_format_detect(&fmt, path) == 0);
    CHECK(fmt == RF_FMT_LLF_CSV);
    int rc = rf_reader_open(&r, path, RF_FMT_UNKNOWN);
    if (rc < 0)
        fprintf(stderr, "%s\n", rf_error_last()->message);
    REQUIRE(rc == 0);
    const rf_take_meta *meta = rf_reader_meta(r);
    CHECK(rf_reader_format(r) == RF_FMT_LLF_CSV);
    CHECK(meta->face_set == RF_FACE_ARKIT52);
    CHECK(meta->face_channel_count == 52);
    CHECK(strcmp(meta->face_channel_names[0], "eyeBlinkLeft") == 0);
    CHECK(strcmp(meta->face_channel_names[15], "jawLeft") == 0);
    CHECK(meta->joint_count >= 1);
    CHECK(meta->nominal_fps == 60.0f); /* frame numbers reach 59.35 */
    CHECK(meta->clock_tick_ns == 1000);
    CHECK(meta->clock_origin == llround((19 * 3600 + 34 * 60 + 53 + 57.35 / 60.0) * 1e6));
    CHECK(strstr(meta->source, "livelinkface_small.csv") != NULL);
    CHECK(strstr(meta->source, "60 fps") != NULL);
    CHECK(strstr(meta->source, "unknown") == NULL);
    CHECK(strstr(meta->source, "absent") == NULL);
    REQUIRE(rf_frame_init(&f, meta->joint_count) == 0);
    int i = 0;
    while ((rc = rf_reader_next(r, &f)) > 0) {
        CHECK(f.flags == RF_FRAME_FACE);
        CHECK(f.body_count == 0);
        CHECK(f.t_us == llround(i * 1e6 / 60.0));
        CHECK(f.face.t_us == f.t_us);
        /* Every shape by name: JawRight/JawLeft and MouthRight/MouthLeft
         * are swapped in the CSV order. */
        for (int k = 0; k < 52; k++)
            CHECK_NEAR(f.face.weights[k], shape_value(k, i), 1e-6);
        CHECK(f.face.has_head);
        rf_quat want = rf_face_head_from_ypr(0.1f * (float)i, -0.05f * (float)i, 0.02f);
        CHECK(rf_quat_angle_between(f.face.head_rot, want) < 1e-4f);
        i++;
    }
    CHECK(rc == 0);
    CHECK(i == 5);
    rf_reader_stats st;
    rf_reader_stats_get(r, &st);
    CHECK(st.frames == 5);
    CHECK(st.repairs == 0);
    CHECK(st.bytes == st.file_bytes);
    rf_frame_dispose(&f);
    rf_reader_free(r);
}

/* ---- rates, midnight, steps back ---- */

static void test_rates_and_time(void)
{
    char buf[32768];
    rf_take take;
    REQUIRE(load_header() == 0);

    /* 30 fps: frame numbers stay below 30. */
    snprintf(buf, sizeof buf, "%s\n", header);
    add_row(buf, sizeof buf, "10:00:00:28", 0, NULL, NULL);
    add_row(buf, sizeof buf, "10:00:00:29", 1, NULL, NULL);
    add_row(buf, sizeof buf, "10:00:01:00", 2, NULL, NULL);
    add_row(buf, sizeof buf, "10:00:01:01.5", 3, NULL, NULL);
    REQUIRE(read_llf(write_tmp("llf30.csv", buf), &take) == 0);
    CHECK(take.meta.nominal_fps == 30.0f);
    REQUIRE(take.count == 4);
    CHECK(take.frames[1].t_us == 33333);
    CHECK(take.frames[2].t_us == 66667);
    CHECK(take.frames[3].t_us == 116667);
    rf_take_dispose(&take);

    /* Midnight: the timecode wraps, the timestamps go on. */
    snprintf(buf, sizeof buf, "%s\n", header);
    add_row(buf, sizeof buf, "23:59:59:58", 0, NULL, NULL);
    add_row(buf, sizeof buf, "23:59:59:59", 1, NULL, NULL);
    add_row(buf, sizeof buf, "00:00:00:00", 2, NULL, NULL);
    add_row(buf, sizeof buf, "00:00:00:01", 3, NULL, NULL);
    REQUIRE(read_llf(write_tmp("llf_midnight.csv", buf), &take) == 0);
    CHECK(take.meta.nominal_fps == 60.0f);
    REQUIRE(take.count == 4);
    for (size_t i = 0; i < 4; i++)
        CHECK(take.frames[i].t_us == llround((double)i * 1e6 / 60.0));
    rf_take_dispose(&take);

    /* A step back is held at the previous time and counted. */
    snprintf(buf, sizeof buf, "%s\n", header);
    add_row(buf, sizeof buf, "10:00:00:10", 0, NULL, NULL);
    add_row(buf, sizeof buf, "10:00:00:12", 1, NULL, NULL);
    add_row(buf, sizeof buf, "10:00:00:11", 2, NULL, NULL);
    add_row(buf, sizeof buf, "10:00:00:59", 3, NULL, NULL);
    rf_reader *r = NULL;
    rf_frame f;
    REQUIRE(rf_reader_open(&r, write_tmp("llf_back.csv", buf), RF_FMT_UNKNOWN) == 0);
    REQUIRE(rf_frame_init(&f, rf_reader_meta(r)->joint_count) == 0);
    int64_t t[4] = {0};
    for (int i = 0; i < 4; i++) {
        REQUIRE(rf_reader_next(r, &f) == 1);
        t[i] = f.t_us;
    }
    CHECK(rf_reader_next(r, &f) == 0);
    CHECK(t[1] == 33333);
    CHECK(t[2] == 33333);
    CHECK(t[3] == llround(49 * 1e6 / 60.0));
    rf_reader_stats st;
    rf_reader_stats_get(r, &st);
    CHECK(st.repairs == 1);
    rf_frame_dispose(&f);
    rf_reader_free(r);

    /* A header only: a take without frames. */
    snprintf(buf, sizeof buf, "%s\n", header);
    REQUIRE(read_llf(write_tmp("llf_empty.csv", buf), &take) == 0);
    CHECK(take.count == 0);
    CHECK(take.meta.nominal_fps == 0.0f);
    rf_take_dispose(&take);
}

/* ---- columns by name ---- */

static void test_columns(void)
{
    rf_take take;
    /* Shuffled order, an unknown column, three shapes absent, no head. */
    const char *text = "Note,MouthLeft,timecode,JAWOPEN,EyeBlinkRight\r\n"
                       "x,0.5,01:02:03:04.5,0.25,0.75\r\n"
                       "\r\n"
                       "y,0.6,01:02:03:05.5,0.35,0.85\r\n";
    REQUIRE(read_llf(write_tmp("llf_cols.csv", text), &take) == 0);
    REQUIRE(take.count == 2);
    CHECK(take.meta.nominal_fps == 24.0f); /* frames up to 5.5: the smallest rate */
    CHECK(strstr(take.meta.source, "1 unknown column ignored") != NULL);
    CHECK(strstr(take.meta.source, "49 of 52 shapes absent") != NULL);
    CHECK_NEAR(take.frames[0].face.weights[arkit_index("mouthLeft")], 0.5, 1e-6);
    CHECK_NEAR(take.frames[0].face.weights[arkit_index("jawOpen")], 0.25, 1e-6);
    CHECK_NEAR(take.frames[1].face.weights[arkit_index("eyeBlinkRight")], 0.85, 1e-6);
    CHECK(take.frames[1].face.weights[arkit_index("mouthRight")] == 0.0f);
    CHECK(!take.frames[0].face.has_head);
    CHECK(take.frames[1].t_us == llround(1e6 / 24.0));
    rf_take_dispose(&take);

    /* A byte order mark and spaces around fields. */
    const char *bom = "\xEF\xBB\xBFTimecode , JawOpen ,HeadYaw,HeadPitch,HeadRoll\n"
                      " 00:00:00:00 , 0.5 ,0.1,0.2,0.3\n";
    REQUIRE(read_llf(write_tmp("llf_bom.csv", bom), &take) == 0);
    REQUIRE(take.count == 1);
    CHECK_NEAR(take.frames[0].face.weights[17], 0.5, 1e-6);
    CHECK(take.frames[0].face.has_head);
    CHECK(rf_quat_angle_between(take.frames[0].face.head_rot,
                                rf_face_head_from_ypr(0.1f, 0.2f, 0.3f)) < 1e-5f);
    rf_take_dispose(&take);
}

/* ---- repairs ---- */

static void test_repairs(void)
{
    char buf[32768];
    rf_reader *r = NULL;
    rf_frame f;
    REQUIRE(load_header() == 0);
    snprintf(buf, sizeof buf, "%s\n", header);
    add_row(buf, sizeof buf, "10:00:00:00", 0, "JawOpen", "nan");
    add_row(buf, sizeof buf, "10:00:00:01", 1, "EyeBlinkLeft", "1.5");
    add_row(buf, sizeof buf, "10:00:00:02", 2, "TongueOut", "-0.25");
    add_row(buf, sizeof buf, "10:00:00:03", 3, "HeadPitch", "inf");
    add_row(buf, sizeof buf, "10:00:00:04", 4, "MouthClose", "1e999");
    REQUIRE(rf_reader_open(&r, write_tmp("llf_repair.csv", buf), RF_FMT_UNKNOWN) == 0);
    REQUIRE(rf_frame_init(&f, rf_reader_meta(r)->joint_count) == 0);
    REQUIRE(rf_reader_next(r, &f) == 1);
    CHECK(f.face.weights[17] == 0.0f);
    REQUIRE(rf_reader_next(r, &f) == 1);
    CHECK(f.face.weights[0] == 1.0f);
    REQUIRE(rf_reader_next(r, &f) == 1);
    CHECK(f.face.weights[51] == 0.0f);
    REQUIRE(rf_reader_next(r, &f) == 1);
    CHECK(f.face.has_head);
    CHECK(rf_quat_is_finite(f.face.head_rot));
    REQUIRE(rf_reader_next(r, &f) == 1);
    CHECK(f.face.weights[18] == 0.0f);
    CHECK(rf_reader_next(r, &f) == 0);
    rf_reader_stats st;
    rf_reader_stats_get(r, &st);
    CHECK(st.repairs == 5);
    rf_frame_dispose(&f);
    rf_reader_free(r);
}

/* ---- errors ---- */

static void test_errors(void)
{
    char ok_row[8192] = "", buf[32768];
    REQUIRE(load_header() == 0);
    add_row(ok_row, sizeof ok_row, "10:00:00:00", 0, NULL, NULL);
    static const struct {
        const char *what;
        const char *text; /* "H" stands for the header, "R" for a good row */
        int code;
        long line, col;
    } cases[] = {
        {"empty", "", RF_ETRUNC, 0, 0},
        {"blank", "\n\n  \n", RF_ETRUNC, 0, 0},
        {"no Timecode", "JawOpen,EyeBlinkLeft\n0.1,0.2\n", RF_EPARSE, 1, 1},
        {"no shapes", "Timecode,HeadYaw\n00:00:00:00,0.1\n", RF_EPARSE, 1, 1},
        {"duplicate column", "Timecode,JawOpen,jawopen\n", RF_EPARSE, 1, 18},
        {"too few fields", "Timecode,JawOpen,EyeBlinkLeft\n00:00:00:00,0.1\n", RF_EPARSE, 2, 16},
        {"too many fields", "Timecode,JawOpen\n00:00:00:00,0.1,0.2\n", RF_EPARSE, 2, 17},
        {"not a number", "Timecode,JawOpen\n00:00:00:00,0.1\n00:00:00:01,zero\n", RF_EPARSE, 3, 13},
        {"comma decimal", "Timecode,JawOpen,EyeBlinkLeft\n00:00:00:00,0,5,0.1\n", RF_EPARSE, 2, 0},
        {"empty value", "Timecode,JawOpen\n00:00:00:00,\n", RF_EPARSE, 2, 13},
        {"bad timecode", "Timecode,JawOpen\n00:00:00:00,0.1\n12:61:00:00,0.2\n", RF_EPARSE, 3, 1},
        {"frame rate", "Timecode,JawOpen\n00:00:00:00,0.1\n00:00:00:75,0.2\n", RF_ERANGE, 3, 0},
        {"NUL byte", "Timecode,JawOpen\n00:00:00:00,0.\0001\n", RF_EPARSE, 2, 0},
        {"header only H then bad", "H\nR\n10:00:00:01,x\n", RF_EPARSE, 3, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const char *t = cases[i].text;
        size_t len = strlen(t);
        if (strcmp(cases[i].what, "NUL byte") == 0)
            len = 34;
        if (t[0] == 'H' && t[1] == '\n') {
            snprintf(buf, sizeof buf, "%s\n%s10:00:00:01,x\n", header, ok_row);
            len = strlen(buf);
        } else {
            memcpy(buf, t, len);
        }
        char path[1024];
        test_tmp_path(path, sizeof path, "llf_bad.csv");
        FILE *fp = fopen(path, "wb");
        REQUIRE(fp != NULL);
        fwrite(buf, 1, len, fp);
        fclose(fp);
        rf_take take;
        int rc = read_llf(path, &take);
        const rf_error *e = rf_error_last();
        if (rc != cases[i].code || (cases[i].line && e->line != cases[i].line) ||
            (cases[i].col && e->column != cases[i].col))
            fprintf(stderr, "case '%s': rc %d at %ld:%ld: %s\n", cases[i].what, rc, e->line,
                    e->column, e->message);
        CHECK(rc == cases[i].code);
        if (cases[i].line)
            CHECK(e->line == cases[i].line);
        if (cases[i].col)
            CHECK(e->column == cases[i].col);
        CHECK(strstr(e->where, "llf_bad.csv") != NULL);
    }

    /* A line too long. */
    size_t n = (size_t)snprintf(buf, sizeof buf, "Timecode,JawOpen\n00:00:00:00,");
    memset(buf + n, '1', 20000);
    buf[n + 20000] = '\n';
    buf[n + 20001] = '\0';
    rf_take take;
    CHECK(read_llf(write_tmp("llf_long.csv", buf), &take) == RF_EPARSE);
    CHECK(rf_error_last()->line == 2);
    CHECK(strstr(rf_error_last()->message, "longer") != NULL);
    /* Too many columns. */
    n = (size_t)snprintf(buf, sizeof buf, "Timecode,JawOpen");
    for (int c = 0; c < 300; c++)
        n += (size_t)snprintf(buf + n, sizeof buf - n, ",X%d", c);
    snprintf(buf + n, sizeof buf - n, "\n");
    CHECK(read_llf(write_tmp("llf_wide.csv", buf), &take) == RF_EPARSE);
    CHECK(strstr(rf_error_last()->message, "columns") != NULL);
}

/* ---- mapping an ARKit take ---- */

static void test_mapping(void)
{
    char path[1024];
    rf_take take;
    rf_face_mapper *m = NULL;
    test_data_path(path, sizeof path, "livelinkface_small.csv");
    REQUIRE(rf_take_read_file(&take, path, RF_FMT_UNKNOWN) == 0);
    REQUIRE(rf_face_mapper_create(&m, &take.meta, "arkit", NULL, RF_FACE_FIXED) == 0);
    rf_take_meta meta = take.meta;
    rf_face_mapper_meta(m, &meta);
    CHECK(memcmp(&meta, &take.meta, sizeof meta) == 0);
    float before = take.frames[2].face.weights[17];
    rf_face_mapper_apply(m, &take.frames[2]);
    CHECK(take.frames[2].face.weights[17] == before);
    rf_face_mapper_free(m);
    /* To Mixamo by name (face_channels.c): jawOpen is Jaw_Down, 0..100. */
    REQUIRE(rf_face_mapper_create(&m, &take.meta, "mixamo", NULL, RF_FACE_FIXED) == 0);
    rf_frame fm;
    REQUIRE(rf_frame_init(&fm, take.meta.joint_count) == 0);
    rf_frame_copy(&fm, &take.frames[2]);
    rf_face_mapper_apply(m, &fm);
    CHECK_NEAR(fm.face.weights[22], 100.0 * before, 1e-3);
    rf_frame_dispose(&fm);
    rf_face_mapper_free(m);
    m = NULL;
    /* Named channels never go back to Kinect units. */
    CHECK(rf_face_mapper_create(&m, &take.meta, "kinect", NULL, RF_FACE_FIXED) == RF_EUNSUP);
    /* Aligned at a body frame time between two face samples. */
    rf_face face;
    CHECK(rf_face_sample(&face, &take, 25000, RF_FACE_LINEAR, 0) == 1);
    CHECK_NEAR(face.weights[17], 0.5 * (shape_value(17, 1) + shape_value(17, 2)), 1e-4);
    rf_take_dispose(&take);
}

/* ---- recorded: through .mocap ---- */

static void test_record_mocap(void)
{
    char src[1024], path[1024];
    rf_take take, back;
    rf_writer *w = NULL;
    test_data_path(src, sizeof src, "livelinkface_small.csv");
    REQUIRE(rf_take_read_file(&take, src, RF_FMT_UNKNOWN) == 0);
    test_tmp_path(path, sizeof path, "llf_recorded.mocap");
    int rc = rf_writer_open(&w, path, RF_FMT_MOCAP, &take.meta, NULL);
    if (rc == RF_EUNSUP) {
        printf("note: .mocap writer not built yet: recording skipped\n");
        rf_take_dispose(&take);
        return;
    }
    REQUIRE(rc == 0);
    for (size_t i = 0; i < take.count; i++)
        CHECK(rf_writer_write(w, &take.frames[i]) == 0);
    REQUIRE(rf_writer_close(w) == 0);
    REQUIRE(rf_take_read_file(&back, path, RF_FMT_UNKNOWN) == 0);
    CHECK(back.meta.face_set == RF_FACE_ARKIT52);
    CHECK(back.meta.face_channel_count == 52);
    CHECK(strcmp(back.meta.face_channel_names[16], "jawRight") == 0);
    CHECK(back.meta.nominal_fps == 60.0f);
    REQUIRE(back.count == take.count);
    for (size_t i = 0; i < take.count; i++) {
        CHECK(back.frames[i].t_us == take.frames[i].t_us);
        CHECK(back.frames[i].face.t_us == take.frames[i].face.t_us);
        for (int k = 0; k < 52; k++)
            CHECK_NEAR(back.frames[i].face.weights[k], take.frames[i].face.weights[k], 1e-4);
        CHECK(back.frames[i].face.has_head);
        CHECK(rf_quat_angle_between(back.frames[i].face.head_rot, take.frames[i].face.head_rot) <
              1e-3f);
    }
    rf_take_dispose(&back);
    rf_take_dispose(&take);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_timecode);
    RUN(test_fixture);
    RUN(test_rates_and_time);
    RUN(test_columns);
    RUN(test_repairs);
    RUN(test_errors);
    RUN(test_mapping);
    RUN(test_record_mocap);
    return TEST_EXIT();
}
