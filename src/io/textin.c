/*
 * textin.c - the text readers' input: the buffered byte stream with its
 * line and column, the C locale, and the number syntax they accept.
 */
#include "textin.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "reflecta/sys/error.h"

int rf__textin_init(textin *in, FILE *fp, const char *path)
{
    memset(in, 0, sizeof *in);
    in->fp = fp;
    in->line = in->col = 1;
    in->path = strdup(path);
    in->c_locale = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0);
    if (!in->path || !in->c_locale)
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    return 0;
}

void rf__textin_dispose(textin *in)
{
    if (in->fp)
        fclose(in->fp);
    if (in->c_locale)
        freelocale(in->c_locale);
    free(in->path);
    in->fp = NULL;
    in->c_locale = (locale_t)0;
    in->path = NULL;
}

int rf__textin_refill(textin *in)
{
    in->pos = 0;
    in->len = fread(in->buf, 1, sizeof in->buf, in->fp);
    return in->len == 0 ? EOF : in->buf[0];
}

int rf__textin_rewind(textin *in)
{
    if (fseek(in->fp, 0, SEEK_SET) != 0)
        return -1;
    clearerr(in->fp);
    in->pos = in->len = 0;
    in->line = in->col = 1;
    in->offset = 0;
    return 0;
}

int rf__textin_next(textin *in, textin_read_fn read_frame, void *impl, rf_frame *frame,
                    rf_reader_stats *stats)
{
    if (in->failed)
        return in->failed;
    if (in->done)
        return 0;
    locale_t old = uselocale(in->c_locale);
    int rc = read_frame(impl, frame, stats);
    uselocale(old);
    stats->bytes = in->offset;
    if (rc < 0)
        in->failed = rc;
    else if (rc == 0)
        in->done = 1;
    return rc;
}

const char *rf__textin_shown(const char *s, size_t n, char *out, size_t size)
{
    size_t o = 0;
    for (size_t i = 0; i < n && o + 8 < size; i++) {
        unsigned char c = (unsigned char)s[i];
        if (i == 32) {
            memcpy(out + o, "...", 3);
            o += 3;
            break;
        }
        if (c >= 0x20 && c < 0x7f && c != '\'' && c != '\\')
            out[o++] = (char)c;
        else
            o += (size_t)snprintf(out + o, size - o, "\\x%02x", c);
    }
    out[o] = '\0';
    return out;
}

int rf__textin_is_decimal(const char *s, size_t n)
{
    size_t i = 0, digits = 0, exp_digits = 0;
    if (i < n && (s[i] == '+' || s[i] == '-'))
        i++;
    for (; i < n && s[i] >= '0' && s[i] <= '9'; i++)
        digits++;
    if (i < n && s[i] == '.')
        for (i++; i < n && s[i] >= '0' && s[i] <= '9'; i++)
            digits++;
    if (digits == 0)
        return 0;
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        i++;
        if (i < n && (s[i] == '+' || s[i] == '-'))
            i++;
        for (; i < n && s[i] >= '0' && s[i] <= '9'; i++)
            exp_digits++;
        if (exp_digits == 0)
            return 0;
    }
    return i == n;
}

int rf__textin_float(const char *s, size_t n, float *out)
{
    char *end = NULL;
    float v = strtof(s, &end);
    /* strtof alone would take hex floats, "nan" and "inf" too. */
    if (!rf__textin_is_decimal(s, n))
        return n > 0 && end == s + n && !isfinite(v) ? TEXTIN_NOT_FINITE : TEXTIN_NOT_NUMBER;
    if (end != s + n || !isfinite(v))
        return TEXTIN_OUT_OF_RANGE;
    *out = v;
    return TEXTIN_NUMBER;
}
