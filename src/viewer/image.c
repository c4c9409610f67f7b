/*
 * image.c - the viewer's image files: PNG (8-bit RGB, zlib deflate, one
 * filter byte a row: "Sub", which suits flat backgrounds) and YUV4MPEG2
 * (4:2:0, BT.601 limited range, each chroma sample the mean of a 2x2
 * block), plus the contact sheet's box-filter downscale.
 */
#include "reflecta/view.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <zlib.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

/* ---- PNG ---- */

static void image_be32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

static int image_chunk(FILE *fp, const char type[4], const uint8_t *data, size_t len)
{
    uint8_t head[8];
    image_be32(head, (uint32_t)len);
    memcpy(head + 4, type, 4);
    uLong crc = crc32(0L, (const Bytef *)type, 4);
    if (len)
        crc = crc32(crc, data, (uInt)len);
    uint8_t tail[4];
    image_be32(tail, (uint32_t)crc);
    return fwrite(head, 1, 8, fp) == 8 && (!len || fwrite(data, 1, len, fp) == len) &&
                   fwrite(tail, 1, 4, fp) == 4
               ? 0
               : -1;
}

int rf_view_write_png(const char *path, const uint8_t *bgra, int width, int height)
{
    if (width <= 0 || height <= 0 || width > 65535 || height > 65535)
        return rf_error_set(RF_EINVAL, path, 0, 0, "bad image size %dx%d", width, height);
    size_t w = (size_t)width, h = (size_t)height, row = 1 + 3 * w;
    size_t raw_len = row * h;
    uint8_t *raw = malloc(raw_len);
    uLong cap = compressBound((uLong)raw_len);
    uint8_t *z = malloc(cap);
    int err = 0;
    FILE *fp = NULL;
    if (!raw || !z) {
        err = rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
        goto done;
    }
    for (size_t y = 0; y < h; y++) {
        uint8_t *r = raw + y * row;
        const uint8_t *s = bgra + y * w * 4;
        r[0] = 1; /* Sub: each byte minus the one a pixel to the left */
        uint8_t prev[3] = {0, 0, 0};
        for (size_t x = 0; x < w; x++) {
            uint8_t px[3] = {s[4 * x + 2], s[4 * x + 1], s[4 * x]};
            for (int c = 0; c < 3; c++) {
                r[1 + 3 * x + (size_t)c] = (uint8_t)(px[c] - prev[c]);
                prev[c] = px[c];
            }
        }
    }
    uLongf zlen = cap;
    if (compress2(z, &zlen, raw, (uLong)raw_len, 6) != Z_OK) {
        err = rf_error_set(RF_EIO, path, 0, 0, "deflate failed");
        goto done;
    }
    fp = fopen(path, "wb");
    if (!fp) {
        err = rf_error_set(RF_EIO, path, 0, 0, "cannot create it");
        goto done;
    }
    static const uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    uint8_t ihdr[13];
    image_be32(ihdr, (uint32_t)width);
    image_be32(ihdr + 4, (uint32_t)height);
    ihdr[8] = 8;  /* bit depth */
    ihdr[9] = 2;  /* colour type: RGB */
    ihdr[10] = 0; /* deflate */
    ihdr[11] = 0; /* adaptive filtering */
    ihdr[12] = 0; /* no interlace */
    if (fwrite(sig, 1, 8, fp) != 8 || image_chunk(fp, "IHDR", ihdr, sizeof ihdr) < 0 ||
        image_chunk(fp, "IDAT", z, zlen) < 0 || image_chunk(fp, "IEND", NULL, 0) < 0)
        err = rf_error_set(RF_EIO, path, 0, 0, "write error");
done:
    if (fp && fclose(fp) != 0 && err == 0)
        err = rf_error_set(RF_EIO, path, 0, 0, "write error");
    free(raw);
    free(z);
    return err;
}

/* ---- YUV4MPEG2 ---- */

struct rf_view_y4m {
    FILE *fp;
    char path[4096];
    int width, height;
    uint8_t *plane; /* Y, then U, then V */
    size_t ysize, csize;
    int failed;
};

int rf_view_y4m_open(rf_view_y4m **out, const char *path, int width, int height, float fps)
{
    if (width <= 0 || height <= 0 || width > 16384 || height > 16384 || !(fps > 0))
        return rf_error_set(RF_EINVAL, path, 0, 0, "bad video %dx%d at %g fps", width, height,
                            (double)fps);
    rf_view_y4m *y = calloc(1, sizeof *y);
    if (!y)
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    y->width = width;
    y->height = height;
    y->ysize = (size_t)width * (size_t)height;
    y->csize = (size_t)((width + 1) / 2) * (size_t)((height + 1) / 2);
    y->plane = malloc(y->ysize + 2 * y->csize);
    snprintf(y->path, sizeof y->path, "%s", path);
    y->fp = y->plane ? fopen(path, "wb") : NULL;
    if (!y->fp) {
        int err = y->plane ? rf_error_set(RF_EIO, path, 0, 0, "cannot create it")
                           : rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
        free(y->plane);
        free(y);
        return err;
    }
    /* Frame rate as a ratio of integers: thousandths for fractional rates. */
    long num = (long)(fps * 1000.0f + 0.5f), den = 1000;
    if (num % 1000 == 0) {
        num /= 1000;
        den = 1;
    }
    if (fprintf(y->fp, "YUV4MPEG2 W%d H%d F%ld:%ld Ip A1:1 C420jpeg XYSCSS=420JPEG\n", width,
                height, num, den) < 0)
        y->failed = 1;
    *out = y;
    return 0;
}

static uint8_t image_clamp(int v)
{
    return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
}

int rf_view_y4m_write(rf_view_y4m *y, const uint8_t *bgra)
{
    size_t w = (size_t)y->width, h = (size_t)y->height, cw = (w + 1) / 2;
    uint8_t *yp = y->plane, *up = y->plane + y->ysize, *vp = up + y->csize;
    for (size_t r = 0; r < h; r++)
        for (size_t x = 0; x < w; x++) {
            const uint8_t *p = bgra + 4 * (r * w + x);
            int b = p[0], g = p[1], rr = p[2];
            yp[r * w + x] = image_clamp(((66 * rr + 129 * g + 25 * b + 128) >> 8) + 16);
        }
    for (size_t r = 0; r < h; r += 2)
        for (size_t x = 0; x < w; x += 2) {
            int sb = 0, sg = 0, sr = 0, n = 0;
            for (size_t dy = 0; dy < 2 && r + dy < h; dy++)
                for (size_t dx = 0; dx < 2 && x + dx < w; dx++) {
                    const uint8_t *p = bgra + 4 * ((r + dy) * w + x + dx);
                    sb += p[0];
                    sg += p[1];
                    sr += p[2];
                    n++;
                }
            int b = sb / n, g = sg / n, rr = sr / n;
            size_t c = (r / 2) * cw + x / 2;
            up[c] = image_clamp(((-38 * rr - 74 * g + 112 * b + 128) >> 8) + 128);
            vp[c] = image_clamp(((112 * rr - 94 * g - 18 * b + 128) >> 8) + 128);
        }
    size_t total = y->ysize + 2 * y->csize;
    if (fputs("FRAME\n", y->fp) == EOF || fwrite(y->plane, 1, total, y->fp) != total) {
        y->failed = 1;
        return rf_error_set(RF_EIO, y->path, 0, 0, "write error");
    }
    return 0;
}

int rf_view_y4m_close(rf_view_y4m *y)
{
    if (!y)
        return 0;
    int failed = y->failed || fclose(y->fp) != 0;
    int err = failed ? rf_error_set(RF_EIO, y->path, 0, 0, "write error") : 0;
    if (y->failed)
        fclose(y->fp);
    free(y->plane);
    free(y);
    return err;
}
