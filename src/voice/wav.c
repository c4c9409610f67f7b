/*
 * wav.c - RIFF/WAVE in and out, mixing down to mono, and resampling.
 *
 * Only what voice and speech need: uncompressed PCM and float in, mono
 * 16-bit PCM out. Every size the file states is checked against the bytes
 * it really has before anything is allocated from it.
 */
#include "wav.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/math.h"
#include "reflecta/sys/error.h"

#define WAV_MAX_FILE  (1u << 30)
#define WAV_MAX_CH    16u
#define WAV_MIN_RATE  1000u
#define WAV_MAX_RATE  384000u
#define WAV_FMT_PCM   1u
#define WAV_FMT_FLOAT 3u
#define WAV_FMT_EXT   0xFFFEu
/* Half-width of the resampling kernel, in zero crossings of the sinc. */
#define RESAMPLE_ZEROS 16

static uint32_t wav_u32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static unsigned wav_u16(const unsigned char *p)
{
    return (unsigned)p[0] | (unsigned)p[1] << 8;
}

static void wav_put32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v & 0xff);
    p[1] = (unsigned char)(v >> 8 & 0xff);
    p[2] = (unsigned char)(v >> 16 & 0xff);
    p[3] = (unsigned char)(v >> 24 & 0xff);
}

static void wav_put16(unsigned char *p, unsigned v)
{
    p[0] = (unsigned char)(v & 0xff);
    p[1] = (unsigned char)(v >> 8 & 0xff);
}

/* One sample of the given layout as a float in [-1, 1]. */
static double wav_sample(const unsigned char *p, unsigned format, unsigned bits)
{
    if (format == WAV_FMT_FLOAT) {
        if (bits == 32) {
            float f;
            uint32_t u = wav_u32(p);
            memcpy(&f, &u, sizeof f);
            return isfinite(f) ? (double)f : 0.0;
        }
        uint64_t u = (uint64_t)wav_u32(p) | (uint64_t)wav_u32(p + 4) << 32;
        double d;
        memcpy(&d, &u, sizeof d);
        return isfinite(d) ? d : 0.0;
    }
    switch (bits) {
    case 8:
        return ((double)p[0] - 128.0) / 128.0;
    case 16:
        return (double)(int16_t)wav_u16(p) / 32768.0;
    case 24: {
        int32_t v = (int32_t)((uint32_t)p[0] << 8 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 24);
        return (double)(v / 256) / 8388608.0;
    }
    default:
        return (double)(int32_t)wav_u32(p) / 2147483648.0;
    }
}

static int16_t wav_clip16(double x)
{
    double v = floor(x * 32768.0 + 0.5);
    if (v > 32767.0)
        return 32767;
    if (v < -32768.0)
        return -32768;
    return (int16_t)v;
}

int rf_wav_parse(rf_pcm *out, rf_wav_info *info, const void *data, size_t size, const char *where)
{
    const unsigned char *b = data;
    const unsigned char *fmt = NULL, *pcm = NULL;
    size_t fmt_len = 0, pcm_len = 0;

    if (size < 12 || memcmp(b, "RIFF", 4) != 0 || memcmp(b + 8, "WAVE", 4) != 0)
        return rf_error_set_offset(RF_EFORMAT, where, 0, "not a RIFF/WAVE file");
    for (size_t at = 12; at + 8 <= size;) {
        size_t len = wav_u32(b + at + 4), body = at + 8;
        if (len > size - body) {
            if (memcmp(b + at, "data", 4) != 0)
                return rf_error_set_offset(RF_ETRUNC, where, (long long)at,
                                           "chunk '%.4s' claims %zu bytes, %zu remain",
                                           (const char *)(b + at), len, size - body);
            len = size - body; /* an unpatched streaming header: take what is there */
        }
        if (memcmp(b + at, "fmt ", 4) == 0 && !fmt) {
            fmt = b + body;
            fmt_len = len;
        } else if (memcmp(b + at, "data", 4) == 0 && !pcm) {
            pcm = b + body;
            pcm_len = len;
        }
        at = body + len + (len & 1);
    }
    if (!fmt || fmt_len < 16)
        return rf_error_set(RF_EPARSE, where, 0, 0, "no valid 'fmt ' chunk");
    if (!pcm)
        return rf_error_set(RF_EPARSE, where, 0, 0, "no 'data' chunk");

    unsigned format = wav_u16(fmt), channels = wav_u16(fmt + 2);
    uint32_t rate = wav_u32(fmt + 4);
    unsigned align = wav_u16(fmt + 12), bits = wav_u16(fmt + 14);
    if (format == WAV_FMT_EXT) {
        if (fmt_len < 40)
            return rf_error_set(RF_EPARSE, where, 0, 0, "WAVE_FORMAT_EXTENSIBLE 'fmt ' too short");
        format = wav_u16(fmt + 24);
    }
    if (format != WAV_FMT_PCM && format != WAV_FMT_FLOAT)
        return rf_error_set(RF_EUNSUP, where, 0, 0,
                            "WAV format 0x%04x is compressed; only PCM and float are read "
                            "(convert with: sox in.wav -b 16 -e signed-integer out.wav)",
                            format);
    if ((format == WAV_FMT_PCM && bits != 8 && bits != 16 && bits != 24 && bits != 32) ||
        (format == WAV_FMT_FLOAT && bits != 32 && bits != 64))
        return rf_error_set(RF_EUNSUP, where, 0, 0, "%u-bit %s samples are not supported", bits,
                            format == WAV_FMT_PCM ? "PCM" : "float");
    if (channels < 1 || channels > WAV_MAX_CH)
        return rf_error_set(RF_ERANGE, where, 0, 0, "%u channels (1..%u supported)", channels,
                            WAV_MAX_CH);
    if (rate < WAV_MIN_RATE || rate > WAV_MAX_RATE)
        return rf_error_set(RF_ERANGE, where, 0, 0, "sample rate %lu Hz out of range (%u..%u)",
                            (unsigned long)rate, WAV_MIN_RATE, WAV_MAX_RATE);
    unsigned bytes = bits / 8;
    if (align != bytes * channels)
        return rf_error_set(RF_EPARSE, where, 0, 0,
                            "block align %u does not match %u channels of %u bits", align, channels,
                            bits);

    size_t frames = pcm_len / align;
    int16_t *s = malloc(frames ? frames * sizeof *s : 1);
    if (!s)
        return rf_error_set(RF_ENOMEM, where, 0, 0, "no memory for %zu samples", frames);
    for (size_t i = 0; i < frames; i++) {
        double acc = 0.0;
        for (unsigned c = 0; c < channels; c++)
            acc += wav_sample(pcm + i * align + c * bytes, format, bits);
        s[i] = wav_clip16(acc / channels);
    }
    out->samples = s;
    out->count = frames;
    out->rate = (unsigned)rate;
    if (info) {
        info->channels = channels;
        info->bits = bits;
        info->format = format;
        info->rate = (unsigned)rate;
    }
    return 0;
}

int rf_wav_read_file(rf_pcm *out, rf_wav_info *info, const char *path)
{
    int err;
    unsigned char *buf = NULL;
    FILE *f = fopen(path, "rb");
    if (!f)
        return rf_error_set(errno == ENOENT ? RF_ENOTFOUND : RF_EIO, path, 0, 0, "cannot open: %s",
                            strerror(errno));
    if (fseek(f, 0, SEEK_END) != 0) {
        err = rf_error_set(RF_EIO, path, 0, 0, "cannot seek: %s", strerror(errno));
        goto done;
    }
    long len = ftell(f);
    if (len < 0 || (unsigned long)len > WAV_MAX_FILE) {
        err =
            rf_error_set(RF_ERANGE, path, 0, 0, "file size %ld out of range (at most 1 GiB)", len);
        goto done;
    }
    rewind(f);
    buf = malloc((size_t)len + 1);
    if (!buf) {
        err = rf_error_set(RF_ENOMEM, path, 0, 0, "no memory for %ld bytes", len);
        goto done;
    }
    if (fread(buf, 1, (size_t)len, f) != (size_t)len) {
        err = rf_error_set(RF_EIO, path, 0, 0, "read error");
        goto done;
    }
    err = rf_wav_parse(out, info, buf, (size_t)len, path);
done:
    free(buf);
    fclose(f);
    return err;
}

int rf_wav_write_file(const char *path, const int16_t *samples, size_t count, unsigned rate)
{
    unsigned char h[44];
    if (count > (UINT32_MAX - 36) / 2)
        return rf_error_set(RF_ERANGE, path, 0, 0, "%zu samples do not fit a WAV file", count);
    uint32_t data_len = (uint32_t)(count * 2);
    memcpy(h, "RIFF", 4);
    wav_put32(h + 4, 36 + data_len);
    memcpy(h + 8, "WAVEfmt ", 8);
    wav_put32(h + 16, 16);
    wav_put16(h + 20, WAV_FMT_PCM);
    wav_put16(h + 22, 1);
    wav_put32(h + 24, rate);
    wav_put32(h + 28, rate * 2);
    wav_put16(h + 32, 2);
    wav_put16(h + 34, 16);
    memcpy(h + 36, "data", 4);
    wav_put32(h + 40, data_len);

    FILE *f = fopen(path, "wb");
    if (!f)
        return rf_error_set(RF_EIO, path, 0, 0, "cannot create: %s", strerror(errno));
    int ok = fwrite(h, 1, sizeof h, f) == sizeof h;
    unsigned char chunk[4096];
    for (size_t i = 0; ok && i < count;) {
        size_t n = 0;
        for (; n < sizeof chunk / 2 && i < count; n++, i++)
            wav_put16(chunk + 2 * n, (unsigned)(uint16_t)samples[i]);
        ok = fwrite(chunk, 2, n, f) == n;
    }
    if (fclose(f) != 0)
        ok = 0;
    if (!ok) {
        remove(path);
        return rf_error_set(RF_EIO, path, 0, 0, "write error");
    }
    return 0;
}

/* The windowed-sinc kernel at x input samples from the centre. */
static double resample_kernel(double x, double cutoff, double half)
{
    if (fabs(x) >= half)
        return 0.0;
    double a = RF_PI * x * cutoff;
    double sinc = fabs(x) < 1e-9 ? 1.0 : sin(a) / a;
    double w = 0.42 + 0.5 * cos(RF_PI * x / half) + 0.08 * cos(2.0 * RF_PI * x / half);
    return cutoff * sinc * w;
}

int rf_pcm_resample(rf_pcm *out, const rf_pcm *in, unsigned rate)
{
    if (rate < WAV_MIN_RATE || rate > WAV_MAX_RATE || in->rate < WAV_MIN_RATE ||
        in->rate > WAV_MAX_RATE)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "cannot resample %u Hz to %u Hz", in->rate,
                            rate);
    double ratio = (double)rate / (double)in->rate;
    size_t n = (size_t)floor((double)in->count * ratio);
    int16_t *s = malloc(n ? n * sizeof *s : 1);
    if (!s)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for %zu samples", n);
    if (rate == in->rate) {
        memcpy(s, in->samples, n * sizeof *s);
    } else {
        /* Cut a little below the lower Nyquist frequency: the window's
         * transition band then sits where nothing is left to alias. */
        double cutoff = (ratio < 1.0 ? ratio : 1.0) * 0.94;
        double half = RESAMPLE_ZEROS / cutoff;
        for (size_t j = 0; j < n; j++) {
            double t = (double)j / ratio;
            long lo = (long)ceil(t - half), hi = (long)floor(t + half);
            double acc = 0.0;
            if (lo < 0)
                lo = 0;
            if (hi > (long)in->count - 1)
                hi = (long)in->count - 1;
            for (long k = lo; k <= hi; k++)
                acc += in->samples[k] * resample_kernel(t - (double)k, cutoff, half);
            s[j] = wav_clip16(acc / 32768.0);
        }
    }
    out->samples = s;
    out->count = n;
    out->rate = rate;
    return 0;
}

void rf_pcm_dispose(rf_pcm *p)
{
    if (!p)
        return;
    free(p->samples);
    p->samples = NULL;
    p->count = 0;
}
