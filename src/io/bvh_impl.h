/*
 * bvh_impl.h - internal: the BVH parser's tokenizer (bvh.c) as the
 * hierarchy's builder (bvh_hierarchy.c) uses it. Positions are 1-based
 * line and column; every rf__bvh_lex_* error sets rf_error_last() and
 * returns its code.
 */
#ifndef REFLECTA_BVH_IMPL_H
#define REFLECTA_BVH_IMPL_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/bvh.h"

typedef struct {
    const char *p;          /* next byte */
    const char *end;        /* one past the last byte */
    const char *line_start; /* first byte of the current line */
    long line;              /* 1-based */
    const char *name;       /* file name for errors */
} bvh_lex;

typedef struct {
    long line, col;
} bvh_pos;

typedef struct {
    const char *s;
    size_t n;
    bvh_pos at;
} bvh_tok;

/* The joints of the hierarchy being read, and the joints still open. */
typedef struct {
    size_t joint;
    long line; /* where the joint was opened */
    int has_offset;
    int has_channels;
} bvh_open;

typedef struct {
    rf_bvh_joint *joints;
    size_t count, cap;
    size_t channels;
    bvh_open stack[RF_BVH_MAX_JOINTS];
    size_t depth;
} bvh_build;

bvh_pos rf__bvh_lex_pos_of(const bvh_lex *lx, const char *q);
bvh_pos rf__bvh_lex_pos(const bvh_lex *lx);
/* Records a parse error at a position; returns code. */
int rf__bvh_lex_fail(const bvh_lex *lx, int code, bvh_pos at, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* A printable excerpt of the text at q for messages ("end of file" at the
 * end): up to the next white space, at most 24 bytes. */
const char *rf__bvh_lex_show(const bvh_lex *lx, const char *q, char *buf, size_t size);
/* The next word; '{' and '}' are words of their own. n == 0 at the end. */
bvh_tok rf__bvh_lex_next(bvh_lex *lx);
/* Case-insensitive match of a token against a lower-case keyword. */
int rf__bvh_tok_is(bvh_tok t, const char *kw);
/* A joint name: the rest of the line up to '{' or the end of the line,
 * trimmed. Names may hold ':' (mixamorig:Hips) and inner spaces. */
bvh_tok rf__bvh_lex_name(bvh_lex *lx);
/* A number in the hierarchy or the motion header; what names it in errors. */
int rf__bvh_lex_number(bvh_lex *lx, double *out, const char *what);
/* A non-negative decimal integer at most max (on the current line). */
int rf__bvh_lex_count(bvh_lex *lx, uint64_t max, uint64_t *out, const char *what);

/* bvh_hierarchy.c: HIERARCHY ... up to and including the MOTION keyword. */
int rf__bvh_parse_hierarchy(bvh_build *b, bvh_lex *lx);

#endif
