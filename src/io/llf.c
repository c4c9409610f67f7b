/*
 * llf.c - Live Link Face CSV reader: ARKit face captures from Epic's iPhone
 * app, so they can be recorded and exported like Kinect faces.
 *
 * The file is a header line, then one line per captured frame:
 *
 *   Timecode,BlendShapeCount,EyeBlinkLeft,...,TongueOut,HeadYaw,HeadPitch,
 *   HeadRoll,LeftEyeYaw,...,RightEyeRoll
 *   19:34:53:30.640,61,0.0123,...
 *
 * Columns are found by name, never by position (the CSV order differs from
 * the stream order: JawRight before JawLeft, MouthRight before MouthLeft).
 * Shape names match ARKit's camelCase ones case-insensitively; the eye
 * rotations and BlendShapeCount are known and not used; other columns are
 * ignored and counted in the take's source text.
 *
 * Timecodes: "HH:MM:SS:FF.fff" is the time of day with FF.fff a frame
 * number and its fraction (as Epic's own importer reads it), at a rate
 * the file does not state. The rate is implied by the largest frame number
 * in the file: the smallest of 24, 25, 30, 50, 60 above it (Live Link Face
 * records at 30 or 60: frame numbers reach 29.x or 59.x within any second
 * of capture). The reader therefore makes one pass over the timecodes when
 * it opens, then rewinds and streams. Timestamps are the timecode minus
 * the first row's, in microseconds; a step back of over 12 hours is a
 * midnight wrap (a day is added); a smaller step back is repaired to the
 * previous timestamp and counted. clock_origin is the first timecode in
 * microseconds since midnight (clock_tick_ns 1000).
 *
 * Weights are ARKit's 0..1 (values outside are clamped and counted; a
 * non-number is an error, a non-finite one a counted repair to 0). The
 * head pose is HeadYaw/HeadPitch/HeadRoll, radians (public converters
 * treat them so), through rf_face_head_from_ypr. The take's joint set is
 * Kinect's (a take needs one), and every frame is RF_FRAME_FACE only.
 */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "io_impl.h"
#include "reflecta/face.h"
#include "reflecta/sys/error.h"
#include "textin.h"

#define LLF_LINE_MAX    16384
#define LLF_MAX_COLUMNS 256
#define LLF_SHAPES      52

enum {
    LLF_COL_IGNORED = 0, /* unknown, or empty name */
    LLF_COL_KNOWN,       /* BlendShapeCount, eye rotations: read past */
    LLF_COL_TIMECODE,
    LLF_COL_SHAPE,
    LLF_COL_HEAD /* shape holds 0 yaw, 1 pitch, 2 roll */
};

typedef struct {
    uint8_t role;
    int8_t shape;
} llf_col;

typedef struct {
    textin in;
    char line[LLF_LINE_MAX + 2];
    size_t len;
    long line_no; /* of the line in `line` */
    size_t ncols;
    llf_col cols[LLF_MAX_COLUMNS];
    char *fields[LLF_MAX_COLUMNS + 1];
    long field_col[LLF_MAX_COLUMNS + 1];
    size_t nfields;
    char names[LLF_SHAPES][40]; /* ARKit camelCase, from rf_take_meta_set_face */
    int head_cols;              /* bit per yaw, pitch, roll column present */
    double fps;
    int started;
    double tc0, prev_tc, day;
    int64_t prev_t;
} llf_reader;

/* ---- timecodes ---- */

/* Reads 1..max_digits decimal digits; -1 when there are none. */
static long tc_digits(const char **p, int max_digits)
{
    long v = 0;
    int n = 0;
    while (**p >= '0' && **p <= '9' && n < max_digits) {
        v = v * 10 + (**p - '0');
        (*p)++;
        n++;
    }
    return n ? v : -1;
}

int rf_face_timecode_parse(rf_timecode *out, const char *text)
{
    const char *p = text;
    long h, m, s, f;
    if ((h = tc_digits(&p, 2)) < 0 || *p++ != ':' || (m = tc_digits(&p, 2)) < 0 || *p++ != ':' ||
        (s = tc_digits(&p, 2)) < 0 || (*p != ':' && *p != ';'))
        return RF_EPARSE;
    p++;
    if ((f = tc_digits(&p, 3)) < 0)
        return RF_EPARSE;
    double frames = (double)f;
    if (*p == '.') {
        double scale = 0.1;
        int n = 0;
        p++;
        while (*p >= '0' && *p <= '9' && n < 9) {
            frames += (*p - '0') * scale;
            scale *= 0.1;
            p++;
            n++;
        }
        if (n == 0)
            return RF_EPARSE;
    }
    if (*p != '\0' || h > 23 || m > 59 || s > 59 || !(frames < 120.0))
        return RF_EPARSE;
    out->hours = (int)h;
    out->minutes = (int)m;
    out->seconds = (int)s;
    out->frames = frames;
    return 0;
}

double rf_face_timecode_seconds(const rf_timecode *tc, double fps)
{
    double t = tc->hours * 3600.0 + tc->minutes * 60.0 + tc->seconds;
    return fps > 0.0 ? t + tc->frames / fps : t;
}

double rf_face_timecode_rate(double max_frames)
{
    static const double rates[] = {24.0, 25.0, 30.0, 50.0, 60.0};
    if (!(max_frames >= 0.0))
        return 0.0;
    for (size_t i = 0; i < sizeof rates / sizeof rates[0]; i++)
        if (max_frames < rates[i])
            return rates[i];
    return 0.0;
}

/* ---- lines and fields ---- */

/* Reads the next line into r->line (no '\n', no trailing '\r'). 1 line,
 * 0 end of file, <0 error. */
static int llf_read_line(llf_reader *r)
{
    int c;
    r->len = 0;
    r->line_no++;
    while ((c = textin_getc(&r->in)) != EOF) {
        if (c == '\n')
            break;
        if (c == '\0')
            return rf_error_set(RF_EPARSE, r->in.path, r->line_no, (long)r->len + 1, "NUL byte");
        if (r->len == LLF_LINE_MAX)
            return rf_error_set(RF_EPARSE, r->in.path, r->line_no, 1, "line longer than %d bytes",
                                LLF_LINE_MAX);
        r->line[r->len++] = (char)c;
    }
    if (ferror(r->in.fp))
        return rf_error_set(RF_EIO, r->in.path, r->line_no, 0, "read error");
    if (c == EOF && r->len == 0)
        return 0;
    if (r->len > 0 && r->line[r->len - 1] == '\r')
        r->len--;
    r->line[r->len] = '\0';
    return 1;
}

static int llf_blank(const char *s)
{
    for (; *s; s++)
        if (*s != ' ' && *s != '\t')
            return 0;
    return 1;
}

/* Reads the next non-blank line; 1, 0 at the end, <0. */
static int llf_next_line(llf_reader *r)
{
    int rc;
    while ((rc = llf_read_line(r)) > 0)
        if (!llf_blank(r->line))
            return 1;
    return rc;
}

/* Splits r->line at commas into trimmed fields. More than
 * LLF_MAX_COLUMNS fields is an error. */
static int llf_split(llf_reader *r)
{
    char *p = r->line;
    r->nfields = 0;
    for (;;) {
        char *start = p;
        while (*p && *p != ',')
            p++;
        int last = *p == '\0';
        *p = '\0';
        if (r->nfields == LLF_MAX_COLUMNS)
            return rf_error_set(RF_EPARSE, r->in.path, r->line_no, (long)(start - r->line) + 1,
                                "more than %d columns", LLF_MAX_COLUMNS);
        char *end = p;
        while (*start == ' ' || *start == '\t')
            start++;
        while (end > start && (end[-1] == ' ' || end[-1] == '\t'))
            *--end = '\0';
        r->fields[r->nfields] = start;
        r->field_col[r->nfields] = (long)(start - r->line) + 1;
        r->nfields++;
        if (last)
            break;
        p++;
    }
    return 0;
}

/* Splits a data row and checks its field count against the header. */
static int llf_row(llf_reader *r)
{
    int err = llf_split(r);
    if (err < 0)
        return err;
    if (r->nfields != r->ncols)
        return rf_error_set(RF_EPARSE, r->in.path, r->line_no,
                            r->nfields > r->ncols ? r->field_col[r->ncols] : (long)r->len + 1,
                            "%zu fields, the header has %zu", r->nfields, r->ncols);
    return 0;
}

static int llf_timecode_col(const llf_reader *r)
{
    for (size_t i = 0; i < r->ncols; i++)
        if (r->cols[i].role == LLF_COL_TIMECODE)
            return (int)i;
    return -1;
}

static int llf_timecode(llf_reader *r, size_t col, rf_timecode *tc)
{
    if (rf_face_timecode_parse(tc, r->fields[col]) < 0)
        return rf_error_set(RF_EPARSE, r->in.path, r->line_no, r->field_col[col],
                            "malformed timecode '%.32s' (expected HH:MM:SS:FF.fff)",
                            r->fields[col]);
    return 0;
}

/* ---- the header ---- */

static const char *const llf_known[] = {"BlendShapeCount", "LeftEyeYaw",  "LeftEyePitch",
                                        "LeftEyeRoll",     "RightEyeYaw", "RightEyePitch",
                                        "RightEyeRoll"};
static const char *const llf_head[3] = {"HeadYaw", "HeadPitch", "HeadRoll"};

/* Fills r->cols from the header line; counts unknown columns and missing
 * shapes for the source text. */
static int llf_header(llf_reader *r, size_t *unknown, size_t *missing)
{
    unsigned char seen_shape[LLF_SHAPES] = {0};
    int err, seen_tc = 0, seen_known = 0;
    char *s = r->line;
    if ((unsigned char)s[0] == 0xEF && (unsigned char)s[1] == 0xBB && (unsigned char)s[2] == 0xBF)
        memmove(s, s + 3, strlen(s + 3) + 1); /* UTF-8 byte order mark */
    if ((err = llf_split(r)) < 0)
        return err;
    r->ncols = r->nfields;
    *unknown = 0;
    for (size_t i = 0; i < r->ncols; i++) {
        const char *name = r->fields[i];
        llf_col col = {LLF_COL_IGNORED, -1};
        int dup = 0;
        if (strcasecmp(name, "Timecode") == 0) {
            col.role = LLF_COL_TIMECODE;
            dup = seen_tc++;
        }
        for (int k = 0; col.role == LLF_COL_IGNORED && k < LLF_SHAPES; k++) {
            if (strcasecmp(name, r->names[k]) == 0) {
                col.role = LLF_COL_SHAPE;
                col.shape = (int8_t)k;
                dup = seen_shape[k]++;
            }
        }
        for (int k = 0; col.role == LLF_COL_IGNORED && k < 3; k++) {
            if (strcasecmp(name, llf_head[k]) == 0) {
                col.role = LLF_COL_HEAD;
                col.shape = (int8_t)k;
                dup = (r->head_cols >> k) & 1;
                r->head_cols |= 1 << k;
            }
        }
        for (size_t k = 0; col.role == LLF_COL_IGNORED && k < sizeof llf_known / sizeof *llf_known;
             k++) {
            if (strcasecmp(name, llf_known[k]) == 0) {
                col.role = LLF_COL_KNOWN;
                dup = (seen_known >> k) & 1;
                seen_known |= 1 << k;
            }
        }
        if (dup)
            return rf_error_set(RF_EPARSE, r->in.path, r->line_no, r->field_col[i],
                                "column '%.40s' appears twice", name);
        if (col.role == LLF_COL_IGNORED && name[0])
            (*unknown)++;
        r->cols[i] = col;
    }
    if (!seen_tc)
        return rf_error_set(RF_EPARSE, r->in.path, r->line_no, 1,
                            "no Timecode column: not a Live Link Face CSV");
    *missing = 0;
    for (int k = 0; k < LLF_SHAPES; k++)
        *missing += !seen_shape[k];
    if (*missing == LLF_SHAPES)
        return rf_error_set(RF_EPARSE, r->in.path, r->line_no, 1,
                            "no blend shape columns (EyeBlinkLeft, JawOpen, ...)");
    return 0;
}

/* ---- rows ---- */

/* A number field; 0 or an error naming the column. */
static int llf_number(llf_reader *r, size_t col, double *out)
{
    const char *s = r->fields[col];
    char *end = NULL;
    if (!*s)
        return rf_error_set(RF_EPARSE, r->in.path, r->line_no, r->field_col[col], "empty value");
    double v = strtod(s, &end);
    if (end == s || *end != '\0')
        return rf_error_set(RF_EPARSE, r->in.path, r->line_no, r->field_col[col],
                            "'%.32s' is not a number", s);
    *out = v;
    return 0;
}

static int llf_read_frame(void *impl, rf_frame *frame, rf_reader_stats *stats)
{
    llf_reader *r = impl;
    rf_timecode tc;
    double head[3] = {0, 0, 0};
    int err = llf_next_line(r);
    if (err <= 0)
        return err;
    if ((err = llf_row(r)) < 0)
        return err;
    for (size_t i = 0; i < r->ncols; i++) {
        const llf_col *col = &r->cols[i];
        double v = 0.0;
        if (col->role == LLF_COL_TIMECODE) {
            if ((err = llf_timecode(r, i, &tc)) < 0)
                return err;
        } else if (col->role == LLF_COL_SHAPE || col->role == LLF_COL_HEAD) {
            if ((err = llf_number(r, i, &v)) < 0)
                return err;
            if (!isfinite(v) || fabs(v) > FLT_MAX) {
                v = 0.0;
                stats->repairs++;
            }
            if (col->role == LLF_COL_HEAD) {
                head[col->shape] = v;
            } else {
                if (v < 0.0 || v > 1.0) {
                    v = v < 0.0 ? 0.0 : 1.0;
                    stats->repairs++;
                }
                frame->face.weights[col->shape] = (float)v;
            }
        }
    }
    double t = rf_face_timecode_seconds(&tc, r->fps);
    int64_t t_us = 0;
    if (!r->started) {
        r->started = 1;
        r->tc0 = r->prev_tc = t;
    } else {
        t += r->day;
        if (t < r->prev_tc - 43200.0) {
            r->day += 86400.0;
            t += 86400.0;
        }
        t_us = llround((t - r->tc0) * 1e6);
        if (t_us < r->prev_t) {
            t_us = r->prev_t; /* a step back in time: held */
            stats->repairs++;
        }
        if (t > r->prev_tc)
            r->prev_tc = t;
    }
    r->prev_t = t_us;
    frame->t_us = t_us;
    frame->flags = RF_FRAME_FACE;
    frame->face.t_us = t_us;
    frame->face.quality = -1.0f;
    if (r->head_cols == 7) {
        frame->face.has_head = 1;
        frame->face.head_pos = rf_vec3_make(0, 0, 0);
        frame->face.head_rot =
            rf_face_head_from_ypr((float)head[0], (float)head[1], (float)head[2]);
    }
    return 1;
}

static int llf_next(void *impl, rf_frame *frame, rf_reader_stats *stats)
{
    llf_reader *r = impl;
    return rf__textin_next(&r->in, llf_read_frame, r, frame, stats);
}

static void llf_free(void *impl)
{
    llf_reader *r = impl;
    if (!r)
        return;
    rf__textin_dispose(&r->in);
    free(r);
}

static const rf_reader_ops llf_ops = {llf_next, llf_free, NULL};

/* The first pass: every row's timecode, for the rate and the origin. */
static int llf_scan(llf_reader *r, rf_timecode *first, uint64_t *rows)
{
    double max_frames = -1.0;
    long max_line = 0;
    int rc, tcol = llf_timecode_col(r);
    *rows = 0;
    while ((rc = llf_next_line(r)) > 0) {
        rf_timecode tc;
        if ((rc = llf_row(r)) < 0 || (rc = llf_timecode(r, (size_t)tcol, &tc)) < 0)
            return rc;
        if (*rows == 0)
            *first = tc;
        if (tc.frames > max_frames) {
            max_frames = tc.frames;
            max_line = r->line_no;
        }
        (*rows)++;
    }
    if (rc < 0)
        return rc;
    r->fps = 0.0;
    if (*rows > 0 && (r->fps = rf_face_timecode_rate(max_frames)) == 0.0)
        return rf_error_set(RF_ERANGE, r->in.path, max_line, 0,
                            "frame number %.3f is not below any supported rate "
                            "(24, 25, 30, 50, 60)",
                            max_frames);
    return 0;
}

static const char *llf_basename(const char *path)
{
    const char *slash = strrchr(path, '/');
    return slash ? slash + 1 : path;
}

int rf_llf_reader_open(rf_reader *r, FILE *fp, const char *path)
{
    rf_timecode first = {0, 0, 0, 0.0};
    uint64_t rows = 0;
    size_t unknown = 0, missing = 0;
    int err;
    if (!path)
        path = "";
    llf_reader *k = calloc(1, sizeof *k);
    if (!k) {
        fclose(fp);
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    }
    if ((err = rf__textin_init(&k->in, fp, path)) < 0)
        goto done;
    rf_take_meta_init_kinect(&r->meta);
    rf_take_meta_set_face(&r->meta, RF_FACE_ARKIT52);
    for (int i = 0; i < LLF_SHAPES; i++)
        memcpy(k->names[i], r->meta.face_channel_names[i], sizeof k->names[i]);
    if ((err = llf_next_line(k)) < 0)
        goto done;
    if (err == 0) {
        err = rf_error_set(RF_ETRUNC, path, 0, 0, "empty file: no Live Link Face header");
        goto done;
    }
    if ((err = llf_header(k, &unknown, &missing)) < 0 || (err = llf_scan(k, &first, &rows)) < 0)
        goto done;
    /* Back to the first row for streaming. */
    if (rf__textin_rewind(&k->in) < 0) {
        err = rf_error_set(RF_EIO, path, 0, 0, "cannot rewind (the reader makes two passes)");
        goto done;
    }
    k->line_no = 0;
    if ((err = llf_next_line(k)) <= 0) {
        err = rf_error_set(RF_EIO, path, 0, 0, "the file changed while being read");
        goto done;
    }
    err = 0;
    r->meta.nominal_fps = (float)k->fps;
    r->meta.clock_tick_ns = 1000;
    r->meta.clock_origin = rows ? llround(rf_face_timecode_seconds(&first, k->fps) * 1e6) : 0;
    int n = snprintf(r->meta.source, sizeof r->meta.source,
                     "Live Link Face CSV %.120s, %g fps implied by the timecodes",
                     llf_basename(path), k->fps);
    if (unknown && n > 0 && (size_t)n < sizeof r->meta.source)
        n += snprintf(r->meta.source + n, sizeof r->meta.source - (size_t)n,
                      "; %zu unknown column%s ignored", unknown, unknown == 1 ? "" : "s");
    if (missing && n > 0 && (size_t)n < sizeof r->meta.source)
        snprintf(r->meta.source + n, sizeof r->meta.source - (size_t)n,
                 "; %zu of 52 shapes absent (0)", missing);
    r->ops = &llf_ops;
    r->impl = k;
    return 0;
done:
    llf_free(k);
    return err;
}
