/*
 * error.c - error codes and the thread-local last-error detail.
 */
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static _Thread_local rf_error last_error = {0, "", 0, 0, -1, ""};

const char *rf_strerror(int code)
{
    switch (code) {
#define RF_ERROR_CASE(name, value, text)                                                           \
    case value:                                                                                    \
        return text;
        RF_ERROR_LIST(RF_ERROR_CASE)
#undef RF_ERROR_CASE
    default:
        return "unknown error";
    }
}

const rf_error *rf_error_last(void)
{
    return &last_error;
}

void rf_error_clear(void)
{
    memset(&last_error, 0, sizeof last_error);
    last_error.offset = -1;
}

static void error_fill(int code, const char *where, long line, long column, long long offset,
                       const char *fmt, va_list ap)
{
    last_error.code = code;
    snprintf(last_error.where, sizeof last_error.where, "%s", where ? where : "");
    last_error.line = line;
    last_error.column = column;
    last_error.offset = offset;
    vsnprintf(last_error.message, sizeof last_error.message, fmt, ap);
}

int rf_error_set(int code, const char *where, long line, long column, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    error_fill(code, where, line, column, -1, fmt, ap);
    va_end(ap);
    return code;
}

int rf_error_set_offset(int code, const char *where, long long offset, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    error_fill(code, where, 0, 0, offset, fmt, ap);
    va_end(ap);
    return code;
}

char *rf_error_format(char *buf, size_t size)
{
    const rf_error *e = &last_error;
    const char *msg = e->message[0] ? e->message : rf_strerror(e->code);
    if (e->where[0] && e->line > 0 && e->column > 0)
        snprintf(buf, size, "%s:%ld:%ld: %s", e->where, e->line, e->column, msg);
    else if (e->where[0] && e->line > 0)
        snprintf(buf, size, "%s:%ld: %s", e->where, e->line, msg);
    else if (e->where[0] && e->offset >= 0)
        snprintf(buf, size, "%s: byte %lld: %s", e->where, e->offset, msg);
    else if (e->where[0])
        snprintf(buf, size, "%s: %s", e->where, msg);
    else
        snprintf(buf, size, "%s", msg);
    return buf;
}

char *rf_text_escape(char *dst, size_t cap, const char *src)
{
    size_t o = 0;
    if (!cap)
        return dst;
    for (const unsigned char *p = (const unsigned char *)(src ? src : ""); *p; p++) {
        char esc[8];
        size_t n;
        int c1 = p[0] == 0xc2 && p[1] >= 0x80 && p[1] <= 0x9f;
        if (*p < 0x20 || *p == 0x7f || c1) {
            unsigned v = c1 ? p[1] : *p;
            snprintf(esc, sizeof esc, "\\x%02x", v);
            n = 4;
            p += c1;
        } else if (*p == '\\') {
            memcpy(esc, "\\\\", 2);
            n = 2;
        } else {
            esc[0] = (char)*p;
            n = 1;
        }
        if (o + n >= cap)
            break;
        memcpy(dst + o, esc, n);
        o += n;
    }
    dst[o] = '\0';
    return dst;
}
