/*
 * textin.h - internal: the input side the text readers (kcsv.c, ntu.c,
 * llf.c) share. Not installed; those format modules only.
 *
 * A FILE read one byte at a time through a small buffer (no line buffer,
 * so a file without newlines cannot make it allocate), with the line and
 * column of the next byte for error messages; the stream state behind
 * rf_reader_ops.next (a failure sticks, the end stays the end); numbers
 * parsed in the C locale whatever locale the caller set; and the pieces
 * the readers' error messages are made of.
 */
#ifndef REFLECTA_TEXTIN_H
#define REFLECTA_TEXTIN_H

#include <locale.h>
#include <stdint.h>
#include <stdio.h>

#include "io_impl.h"

#define TEXTIN_BUFFER 4096

typedef struct {
    FILE *fp;
    char *path;
    locale_t c_locale; /* numbers are parsed in the C locale, whatever the caller set */
    unsigned char buf[TEXTIN_BUFFER];
    size_t pos, len;
    long line, col;  /* position of the next byte, 1-based */
    uint64_t offset; /* bytes consumed */
    int failed;      /* the error code once the stream failed */
    int done;        /* the reader returned its end */
} textin;

/*
 * Starts reading fp from its first byte at line 1, column 1. The textin
 * takes fp over: rf__textin_dispose closes it, also after this fails. path
 * (not NULL) is copied for messages. 0, or RF_ENOMEM with the error set.
 */
int rf__textin_init(textin *in, FILE *fp, const char *path);
/* Closes the file and frees what rf__textin_init allocated. */
void rf__textin_dispose(textin *in);

/* Refills the buffer; the next byte, or EOF at the end or on a read error
 * (ferror(in->fp) tells them apart). Use textin_peek. */
int rf__textin_refill(textin *in);

/* The next byte without consuming it, or EOF. */
static inline int textin_peek(textin *in)
{
    return in->pos == in->len ? rf__textin_refill(in) : in->buf[in->pos];
}

/* Consumes the byte c that textin_peek returned, moving the position. */
static inline void textin_advance(textin *in, int c)
{
    in->pos++;
    in->offset++;
    if (c == '\n') {
        in->line++;
        in->col = 1;
    } else {
        in->col++;
    }
}

/* Consumes and returns the next byte, or EOF. */
static inline int textin_getc(textin *in)
{
    int c = textin_peek(in);
    if (c != EOF)
        textin_advance(in, c);
    return c;
}

/* Back to the first byte (line 1, column 1, offset 0), for readers that
 * make two passes. 0, or -1 when the file cannot seek (nothing set). */
int rf__textin_rewind(textin *in);

/* A frame reader run by rf__textin_next: 1 frame, 0 end, <0 error. */
typedef int (*textin_read_fn)(void *impl, rf_frame *frame, rf_reader_stats *stats);

/*
 * The body of a text reader's rf_reader_ops.next: once failed, the same
 * error again; once at the end, 0; otherwise read_frame(impl, frame,
 * stats) in the C locale, then stats->bytes is the bytes consumed.
 */
int rf__textin_next(textin *in, textin_read_fn read_frame, void *impl, rf_frame *frame,
                    rf_reader_stats *stats);

/* s[0..n) printable for a message (other bytes as \xNN), cut after 32
 * bytes with "...", in out (size at least 16). Returns out. */
const char *rf__textin_shown(const char *s, size_t n, char *out, size_t size);

/* 1 when s[0..n) is a plain decimal number: [+-]digits[.digits][e[+-]digits]. */
int rf__textin_is_decimal(const char *s, size_t n);

/* What rf__textin_float found. */
enum {
    TEXTIN_NUMBER = 0,   /* a finite decimal that fits a float: *out is set */
    TEXTIN_NOT_NUMBER,   /* not a plain decimal number */
    TEXTIN_NOT_FINITE,   /* NaN or infinity spelled out ("nan", "inf", ...) */
    TEXTIN_OUT_OF_RANGE, /* a decimal beyond the float range */
};

/*
 * Parses s[0..n) (NUL-terminated at n) as a finite float written as a
 * plain decimal; run it in the C locale (inside rf__textin_next). Returns one
 * of TEXTIN_*, the reader names the field in its message; *out is set
 * only for TEXTIN_NUMBER.
 */
int rf__textin_float(const char *s, size_t n, float *out);

#endif
