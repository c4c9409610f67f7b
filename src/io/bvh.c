/*
 * bvh.c - reading Biovision hierarchy files: a tokenizer over the whole
 * buffer that tracks line and column, the MOTION section, and the raw
 * document (rf_bvh). The HIERARCHY section's joints are built in
 * bvh_hierarchy.c, a file's text is mapped or read in bvh_file.c; the
 * writer is bvh_write.c; forward kinematics and the take reader behind
 * rf_reader are bvh_take.c.
 *
 * The parser makes one pass over the text and allocates twice: the joint
 * array (grown while the hierarchy is read) and the motion block (sized
 * once from `Frames:` after checking it against the bytes that remain).
 * Numbers are scanned by hand: up to 19 significant digits go into an
 * integer, and when that integer and the power of ten are both exact
 * doubles (the case for every number real BVH files hold) one IEEE
 * multiplication or division gives the correctly rounded value, the same
 * double strtod returns. Longer or more extreme numbers are scaled in a few
 * steps, within a few double ulps, far below float precision.
 */
/* MADV_POPULATE_WRITE (Linux, used when defined). */
#define _DEFAULT_SOURCE

#include "reflecta/bvh.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "bvh_impl.h"
#include "reflecta/error.h"
#include "reflecta/take.h"
#include "reflecta/sys/error.h"

/* ================================================================== */
/* Tokenizer                                                           */
/* ================================================================== */

static int bvh_is_space(char c)
{
    return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}

static int bvh_is_blank(char c)
{
    return c == ' ' || c == '\t' || c == '\r';
}

static char bvh_lower(char c)
{
    return (c >= 'A' && c <= 'Z') ? (char)(c - 'A' + 'a') : c;
}

bvh_pos rf__bvh_lex_pos_of(const bvh_lex *lx, const char *q)
{
    bvh_pos at = {lx->line, (long)(q - lx->line_start) + 1};
    return at;
}

bvh_pos rf__bvh_lex_pos(const bvh_lex *lx)
{
    return rf__bvh_lex_pos_of(lx, lx->p);
}

int rf__bvh_lex_fail(const bvh_lex *lx, int code, bvh_pos at, const char *fmt, ...)
{
    char msg[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return rf_error_set(code, lx->name, at.line, at.col, "%s", msg);
}

/* A printable excerpt of the text at q for messages ("end of file" at the
 * end): up to the next white space, at most 24 bytes. */
const char *rf__bvh_lex_show(const bvh_lex *lx, const char *q, char *buf, size_t size)
{
    size_t n = 0;
    if (q >= lx->end)
        return "end of file";
    buf[n++] = '\'';
    while (q < lx->end && !bvh_is_space(*q) && n + 5 < size && n < 25) {
        unsigned char c = (unsigned char)*q++;
        buf[n++] = (c >= 0x20 && c < 0x7f) ? (char)c : '?';
    }
    buf[n++] = '\'';
    buf[n] = '\0';
    return buf;
}

/* Skips white space, newlines included. */
static void lex_skip_space(bvh_lex *lx)
{
    const char *p = lx->p;
    while (p < lx->end && bvh_is_space(*p)) {
        if (*p == '\n') {
            lx->line++;
            lx->line_start = p + 1;
        }
        p++;
    }
    lx->p = p;
}

/* Skips spaces, tabs and carriage returns: stays on the line. */
static void lex_skip_blank(bvh_lex *lx)
{
    while (lx->p < lx->end && bvh_is_blank(*lx->p))
        lx->p++;
}

/* The next word; '{' and '}' are words of their own. n == 0 at the end. */
bvh_tok rf__bvh_lex_next(bvh_lex *lx)
{
    lex_skip_space(lx);
    bvh_tok t = {lx->p, 0, rf__bvh_lex_pos(lx)};
    const char *p = lx->p;
    if (p < lx->end && (*p == '{' || *p == '}'))
        p++;
    else
        while (p < lx->end && !bvh_is_space(*p) && *p != '{' && *p != '}')
            p++;
    t.n = (size_t)(p - lx->p);
    lx->p = p;
    return t;
}

/* Case-insensitive match of a token against a lower-case keyword. */
int rf__bvh_tok_is(bvh_tok t, const char *kw)
{
    size_t n = strlen(kw);
    if (t.n != n)
        return 0;
    for (size_t i = 0; i < n; i++)
        if (bvh_lower(t.s[i]) != kw[i])
            return 0;
    return 1;
}

/* Matches a lower-case word at the cursor case-insensitively; 1 on a match
 * (cursor moved past it). Used for the `Frames:` and `Frame Time:` labels,
 * whose colon may or may not touch the word. */
static int lex_match(bvh_lex *lx, const char *kw)
{
    size_t n = strlen(kw);
    if ((size_t)(lx->end - lx->p) < n)
        return 0;
    for (size_t i = 0; i < n; i++)
        if (bvh_lower(lx->p[i]) != kw[i])
            return 0;
    lx->p += n;
    return 1;
}

/* A joint name: the rest of the line up to '{' or the end of the line,
 * trimmed. Names may hold ':' (mixamorig:Hips) and inner spaces. */
bvh_tok rf__bvh_lex_name(bvh_lex *lx)
{
    lex_skip_blank(lx);
    bvh_tok t = {lx->p, 0, rf__bvh_lex_pos(lx)};
    const char *p = lx->p;
    while (p < lx->end && *p != '\n' && *p != '{')
        p++;
    const char *e = p;
    while (e > t.s && bvh_is_blank(e[-1]))
        e--;
    t.n = (size_t)(e - t.s);
    lx->p = p;
    return t;
}

/* ---- numbers ---- */

static const double bvh_pow10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                     1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                     1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

#define BVH_EXP_CAP 100000L

/* v * 10^e10 when v or 10^e10 is not an exact double: a few roundings. */
static double bvh_scale_slow(double v, long e10)
{
    if (e10 > 400)
        return HUGE_VAL;
    if (e10 < -400)
        return 0.0;
    while (e10 > 22) {
        v *= 1e22;
        e10 -= 22;
    }
    while (e10 < -22) {
        v /= 1e22;
        e10 += 22;
    }
    return e10 < 0 ? v / bvh_pow10[-e10] : v * bvh_pow10[e10];
}

/*
 * Scans [+-]digits[.digits][(e|E)[+-]digits] at *pp (".5" and "5." too).
 * Returns 1 with *out and *pp past the number, or 0 when no number starts
 * here. The caller checks what follows.
 */
static inline int bvh_scan_number(const char **pp, const char *end, double *out)
{
    const char *p = *pp;
    int neg = 0, any = 0, nd = 0;
    long e10 = 0;
    uint64_t m = 0;
    if (p < end && (*p == '-' || *p == '+')) {
        neg = *p == '-';
        p++;
    }
    for (; p < end; p++) {
        unsigned d = (unsigned)(unsigned char)*p - '0';
        if (d > 9)
            break;
        any = 1;
        if (nd < 19) {
            m = m * 10 + d;
            nd += m != 0;
        } else if (e10 < BVH_EXP_CAP) {
            e10++;
        }
    }
    if (p < end && *p == '.') {
        for (p++; p < end; p++) {
            unsigned d = (unsigned)(unsigned char)*p - '0';
            if (d > 9)
                break;
            any = 1;
            if (nd < 19) {
                m = m * 10 + d;
                nd += m != 0;
                if (e10 > -BVH_EXP_CAP)
                    e10--;
            }
        }
    }
    if (!any)
        return 0;
    if (p < end && (*p == 'e' || *p == 'E')) {
        const char *q = p + 1;
        int eneg = 0;
        long ev = 0;
        if (q < end && (*q == '-' || *q == '+')) {
            eneg = *q == '-';
            q++;
        }
        if (q >= end || (unsigned)(unsigned char)*q - '0' > 9)
            return 0;
        for (; q < end; q++) {
            unsigned d = (unsigned)(unsigned char)*q - '0';
            if (d > 9)
                break;
            if (ev < BVH_EXP_CAP)
                ev = ev * 10 + (long)d;
        }
        e10 += eneg ? -ev : ev;
        p = q;
    }
    double v;
    if (m == 0)
        v = 0.0;
    else if (m <= (UINT64_C(1) << 53) && e10 >= -22 && e10 <= 22)
        v = e10 < 0 ? (double)m / bvh_pow10[-e10] : (double)m * bvh_pow10[e10];
    else
        v = bvh_scale_slow((double)m, e10);
    *out = neg ? -v : v;
    *pp = p;
    return 1;
}

/* A number in the hierarchy or the motion header; what names it in errors. */
int rf__bvh_lex_number(bvh_lex *lx, double *out, const char *what)
{
    char show[32];
    bvh_lex before = *lx;
    lex_skip_space(lx);
    bvh_pos at = rf__bvh_lex_pos(lx);
    const char *p = lx->p;
    double v;
    if (!bvh_scan_number(&p, lx->end, &v) ||
        (p < lx->end && !bvh_is_space(*p) && *p != '{' && *p != '}'))
        /* A missing number is reported at the end of the line it is missing
         * from, not at the next line's keyword. */
        return rf__bvh_lex_fail(lx, lx->p == lx->end ? RF_ETRUNC : RF_EPARSE,
                                lx->line == before.line ? at : rf__bvh_lex_pos(&before),
                                "expected a number for %s, found %s", what,
                                rf__bvh_lex_show(lx, lx->p, show, sizeof show));
    if (!(fabs(v) <= RF_BVH_MAX_MAGNITUDE))
        return rf__bvh_lex_fail(lx, RF_ERANGE, at, "%s %s is out of range (magnitude over %g)",
                                what, rf__bvh_lex_show(lx, lx->p, show, sizeof show),
                                RF_BVH_MAX_MAGNITUDE);
    lx->p = p;
    *out = v;
    return 0;
}

/* A non-negative decimal integer at most max (on the current line). */
int rf__bvh_lex_count(bvh_lex *lx, uint64_t max, uint64_t *out, const char *what)
{
    char show[32];
    lex_skip_blank(lx);
    bvh_pos at = rf__bvh_lex_pos(lx);
    const char *p = lx->p;
    uint64_t v = 0;
    int over = 0;
    while (p < lx->end && (unsigned)(unsigned char)*p - '0' <= 9) {
        v = v * 10 + (uint64_t)(*p - '0');
        if (v > max)
            over = 1, v = max + 1;
        p++;
    }
    if (p == lx->p || (p < lx->end && !bvh_is_space(*p)))
        return rf__bvh_lex_fail(lx, RF_EPARSE, at, "expected a whole number for %s, found %s", what,
                                rf__bvh_lex_show(lx, lx->p, show, sizeof show));
    if (over)
        return rf__bvh_lex_fail(lx, RF_ERANGE, at, "%s %s is over the limit of %llu", what,
                                rf__bvh_lex_show(lx, lx->p, show, sizeof show),
                                (unsigned long long)max);
    lx->p = p;
    *out = v;
    return 0;
}

/* ================================================================== */
/* Motion                                                              */
/* ================================================================== */

/* `Frames: N` and `Frame Time: T`; the colon may touch the word. */
static int parse_motion_header(bvh_lex *lx, uint64_t *frames, double *frame_time,
                               bvh_pos *frames_at)
{
    char show[32];
    int err;
    lex_skip_space(lx);
    *frames_at = rf__bvh_lex_pos(lx);
    if (!lex_match(lx, "frames"))
        return rf__bvh_lex_fail(lx, RF_EPARSE, *frames_at, "expected 'Frames:', found %s",
                                rf__bvh_lex_show(lx, lx->p, show, sizeof show));
    lex_skip_blank(lx);
    if (!lex_match(lx, ":"))
        return rf__bvh_lex_fail(lx, RF_EPARSE, rf__bvh_lex_pos(lx), "expected ':' after Frames");
    if ((err = rf__bvh_lex_count(lx, UINT32_MAX, frames, "Frames")) < 0)
        return err;
    lex_skip_space(lx);
    bvh_pos at = rf__bvh_lex_pos(lx);
    if (!lex_match(lx, "frame"))
        return rf__bvh_lex_fail(lx, RF_EPARSE, at, "expected 'Frame Time:', found %s",
                                rf__bvh_lex_show(lx, lx->p, show, sizeof show));
    lex_skip_blank(lx);
    if (!lex_match(lx, "time"))
        return rf__bvh_lex_fail(lx, RF_EPARSE, at, "expected 'Frame Time:'");
    lex_skip_blank(lx);
    if (!lex_match(lx, ":"))
        return rf__bvh_lex_fail(lx, RF_EPARSE, rf__bvh_lex_pos(lx),
                                "expected ':' after Frame Time");
    lex_skip_blank(lx);
    at = rf__bvh_lex_pos(lx);
    if ((err = rf__bvh_lex_number(lx, frame_time, "Frame Time")) < 0)
        return err;
    if (*frame_time < 0)
        return rf__bvh_lex_fail(lx, RF_ERANGE, at, "negative Frame Time %g", *frame_time);
    return 0;
}

/* Exactly `frames` lines of `channels` numbers, then only white space. */
static int parse_rows(bvh_lex *lx, float *motion, size_t room, size_t frames, size_t channels,
                      bvh_pos frames_at)
{
    char show[32];
    const char *p = lx->p, *end = lx->end;
    float *o = motion;
    for (size_t f = 0; f < frames && channels > 0; f++) {
        while (p < end && bvh_is_space(*p)) {
            if (*p == '\n') {
                lx->line++;
                lx->line_start = p + 1;
            }
            p++;
        }
        if (p == end) {
            lx->p = p;
            return rf__bvh_lex_fail(
                lx, RF_ETRUNC, rf__bvh_lex_pos(lx),
                "the file ends after %zu of the %zu frames of 'Frames:' (line %ld)", f, frames,
                frames_at.line);
        }
        for (size_t c = 0; c < channels; c++) {
            while (p < end && bvh_is_blank(*p))
                p++;
            if (p == end) {
                lx->p = p;
                return rf__bvh_lex_fail(lx, RF_ETRUNC, rf__bvh_lex_pos(lx),
                                        "the file ends inside frame %zu (%zu of %zu values)", f + 1,
                                        c, channels);
            }
            if (*p == '\n') {
                lx->p = p;
                return rf__bvh_lex_fail(lx, RF_EPARSE, rf__bvh_lex_pos(lx),
                                        "frame %zu has %zu values, the hierarchy has %zu channels",
                                        f + 1, c, channels);
            }
            const char *s = p;
            double v;
            if (!bvh_scan_number(&p, end, &v) || (p < end && !bvh_is_space(*p))) {
                lx->p = s;
                return rf__bvh_lex_fail(lx, RF_EPARSE, rf__bvh_lex_pos(lx),
                                        "frame %zu, channel %zu: expected a number, found %s",
                                        f + 1, c + 1, rf__bvh_lex_show(lx, s, show, sizeof show));
            }
            if (!(fabs(v) <= RF_BVH_MAX_MAGNITUDE)) {
                lx->p = s;
                return rf__bvh_lex_fail(
                    lx, RF_ERANGE, rf__bvh_lex_pos(lx),
                    "frame %zu, channel %zu: %s is out of range (magnitude over %g)", f + 1, c + 1,
                    rf__bvh_lex_show(lx, s, show, sizeof show), RF_BVH_MAX_MAGNITUDE);
            }
            /* n values take at least 2n - 1 bytes, so the block sized by the
             * bytes left never fills up; checked all the same. */
            if ((size_t)(o - motion) == room) {
                lx->p = s;
                return rf__bvh_lex_fail(lx, RF_ETRUNC, rf__bvh_lex_pos(lx),
                                        "more values than the file can hold");
            }
            *o++ = (float)v;
        }
        while (p < end && bvh_is_blank(*p))
            p++;
        if (p < end && *p != '\n') {
            lx->p = p;
            return rf__bvh_lex_fail(
                lx, RF_EPARSE, rf__bvh_lex_pos(lx),
                "frame %zu has more than the %zu values of the hierarchy's channels", f + 1,
                channels);
        }
    }
    lx->p = p;
    lex_skip_space(lx);
    if (lx->p < end)
        return rf__bvh_lex_fail(lx, RF_EPARSE, rf__bvh_lex_pos(lx),
                                "more rows than the %zu frames of 'Frames:' (line %ld), found %s",
                                frames, frames_at.line,
                                rf__bvh_lex_show(lx, lx->p, show, sizeof show));
    return 0;
}

/*
 * Maps the pages of a large new block in one system call instead of one
 * page fault per page as the parser first writes it: the faults are most of
 * a cold process's read time on a virtual machine. Linux 5.14 and later; a
 * no-op elsewhere or on failure.
 */
static void bvh_prefault(void *p, size_t n)
{
#if defined(MADV_POPULATE_WRITE)
    long page = sysconf(_SC_PAGESIZE);
    if (page <= 0 || n < (size_t)1 << 18)
        return;
    uintptr_t mask = (uintptr_t)page - 1;
    uintptr_t a = ((uintptr_t)p + mask) & ~mask, e = ((uintptr_t)p + n) & ~mask;
    if (e > a)
        (void)madvise((void *)a, e - a, MADV_POPULATE_WRITE);
#else
    (void)p;
    (void)n;
#endif
}

int rf_bvh_parse(rf_bvh *out, const char *text, size_t len, const char *name)
{
    bvh_build *b;
    float *motion = NULL;
    uint64_t frames = 0;
    double frame_time = 0;
    bvh_pos frames_at;
    int err;
    bvh_lex lx;
    if (!text && len > 0)
        return rf_error_set(RF_EINVAL, name, 0, 0, "no text");
    if (!text)
        text = "";
    if (!(b = calloc(1, sizeof *b)))
        return rf_error_set(RF_ENOMEM, name, 0, 0, "out of memory");
    lx.p = lx.line_start = text;
    lx.end = text + len;
    lx.line = 1;
    lx.name = name;
    if (len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0)
        lx.p = lx.line_start = text + 3;
    if ((err = rf__bvh_parse_hierarchy(b, &lx)) < 0)
        goto done;
    if ((err = parse_motion_header(&lx, &frames, &frame_time, &frames_at)) < 0)
        goto done;
    /* Frames x channels is checked against the cap before anything is
     * allocated, and the block is sized by what the rest of the file can
     * hold (a value takes a digit and a separator): a `Frames:` count that
     * lies by a billion costs nothing, and the row parse reports where the
     * rows really end. */
    size_t room = 0;
    if (b->channels > 0) {
        if (frames > RF_BVH_MAX_VALUES / b->channels) {
            err = rf__bvh_lex_fail(&lx, RF_ERANGE, frames_at,
                                   "Frames: %llu x %zu channels is over the limit of %u values",
                                   (unsigned long long)frames, b->channels, RF_BVH_MAX_VALUES);
            goto done;
        }
        size_t values = (size_t)frames * b->channels;
        room = (size_t)(lx.end - lx.p) / 2 + 1;
        if (room > values)
            room = values;
        if (room > 0 && !(motion = malloc(room * sizeof *motion))) {
            err = rf_error_set(RF_ENOMEM, name, 0, 0, "out of memory for %zu values", room);
            goto done;
        }
        bvh_prefault(motion, room * sizeof *motion);
    }
    if ((err = parse_rows(&lx, motion, room, (size_t)frames, b->channels, frames_at)) < 0)
        goto done;
    out->joints = b->joints;
    out->joint_count = b->count;
    out->channel_count = b->channels;
    out->frame_count = (size_t)frames;
    out->frame_time = frame_time;
    out->motion = motion;
    b->joints = NULL;
    motion = NULL;
done:
    free(motion);
    free(b->joints);
    free(b);
    return err;
}

void rf_bvh_dispose(rf_bvh *bvh)
{
    if (!bvh)
        return;
    free(bvh->joints);
    free(bvh->motion);
    memset(bvh, 0, sizeof *bvh);
}
