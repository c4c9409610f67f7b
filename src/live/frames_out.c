/*
 * frames_out.c - the .y4m writer of `serve --frames-out`: rendered images
 * from clients, converted to YUV 4:4:4 (BT.601, limited range) and written
 * as a YUV4MPEG2 stream by a thread of its own. The live loop hands an
 * image over through a small queue (4 images: a burst from a browser that
 * came in late is written, not dropped) and never waits for the disk.
 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#include "frames_out.h"

static uint8_t clamp_u8(int v)
{
    return (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
}

/* BT.601 limited range, 4:4:4 planes. */
static int y4m_write_image(y4m_writer *w, const rf_image_header *h, const uint8_t *px,
                           uint8_t *planes)
{
    size_t n = (size_t)h->width * h->height, bpp = rf_pixel_size(h->format);
    uint8_t *Y = planes, *U = planes + n, *V = planes + 2 * n;
    for (size_t i = 0; i < n; i++) {
        const uint8_t *p = px + i * bpp;
        int r, g, b;
        if (h->format == RF_PIX_BGRA8) {
            b = p[0];
            g = p[1];
            r = p[2];
        } else if (h->format == RF_PIX_GRAY8) {
            r = g = b = p[0];
        } else {
            r = p[0];
            g = p[1];
            b = p[2];
        }
        Y[i] = clamp_u8(16 + ((66 * r + 129 * g + 25 * b + 128) >> 8));
        U[i] = clamp_u8(128 + ((-38 * r - 74 * g + 112 * b + 128) >> 8));
        V[i] = clamp_u8(128 + ((112 * r - 94 * g - 18 * b + 128) >> 8));
    }
    if (fputs("FRAME\n", w->fp) < 0 ||
        fwrite(planes, 1, w->mono ? n : 3 * n, w->fp) != (w->mono ? n : 3 * n))
        return -1;
    return fflush(w->fp) == 0 ? 0 : -1;
}

static void *y4m_main(void *arg)
{
    y4m_writer *w = arg;
    uint8_t *work = NULL, *planes = NULL;
    size_t work_cap = 0, planes_cap = 0;
    pthread_mutex_lock(&w->lock);
    for (;;) {
        while (!w->count && !w->quit)
            pthread_cond_wait(&w->cond, &w->lock);
        rf_image_header h;
        if (!w->count || !rf__image_box_take(&w->box[w->head], &work, &work_cap, &h, NULL))
            break; /* quit, nothing waiting */
        w->head = (w->head + 1) % Y4M_QUEUE;
        w->count--;
        pthread_mutex_unlock(&w->lock);
        int ok = 1;
        if (w->width == 0) {
            w->width = h.width;
            w->height = h.height;
            w->mono = h.format == RF_PIX_GRAY8;
            int fps = w->fps > 0 ? (int)(w->fps + 0.5f) : 30;
            fprintf(w->fp, "YUV4MPEG2 W%u H%u F%d:1 Ip A1:1 %s\n", h.width, h.height, fps,
                    w->mono ? "Cmono" : "C444");
        }
        size_t need = (size_t)h.width * h.height * 3;
        if (h.width != w->width || h.height != w->height || (h.format == RF_PIX_GRAY8) != w->mono) {
            ok = 0;
        } else if (planes_cap < need) {
            uint8_t *np = realloc(planes, need);
            if (np) {
                planes = np;
                planes_cap = need;
            } else {
                ok = 0;
            }
        }
        int err = ok && !w->failed ? y4m_write_image(w, &h, work, planes) : 0;
        pthread_mutex_lock(&w->lock);
        if (!ok || w->failed)
            w->dropped++;
        else if (err < 0)
            w->failed = 1;
        else
            w->written++;
    }
    pthread_mutex_unlock(&w->lock);
    free(work);
    free(planes);
    return NULL;
}

int rf__y4m_open(y4m_writer *w, const char *path, float fps)
{
    memset(w, 0, sizeof *w);
    w->fp = fopen(path, "wb");
    if (!w->fp)
        return rf_error_set(RF_EIO, path, 0, 0, "cannot create: %s", strerror(errno));
    snprintf(w->path, sizeof w->path, "%s", path);
    w->fps = fps;
    pthread_mutex_init(&w->lock, NULL);
    pthread_cond_init(&w->cond, NULL);
    if (pthread_create(&w->thread, NULL, y4m_main, w) != 0) {
        fclose(w->fp);
        w->fp = NULL;
        return rf_error_set(RF_EIO, path, 0, 0, "cannot start the frames writer");
    }
    w->running = 1;
    return 0;
}

/* Hands an image to the writer; when the queue is full the oldest image
 * waiting is dropped (counted). */
void rf__y4m_offer(y4m_writer *w, const rf_image_header *h, const uint8_t *px, size_t len)
{
    if (!w->running)
        return;
    pthread_mutex_lock(&w->lock);
    unsigned depth = len <= Y4M_QUEUE_BYTES ? Y4M_QUEUE : 1;
    while (w->count >= depth) {
        w->box[w->head].full = 0;
        w->head = (w->head + 1) % Y4M_QUEUE;
        w->count--;
        w->dropped++;
    }
    w->dropped += rf__image_box_put(&w->box[(w->head + w->count) % Y4M_QUEUE], h, px, len);
    if (w->box[(w->head + w->count) % Y4M_QUEUE].full)
        w->count++;
    pthread_cond_signal(&w->cond);
    pthread_mutex_unlock(&w->lock);
}

void rf__y4m_close(y4m_writer *w)
{
    if (!w->running)
        return;
    pthread_mutex_lock(&w->lock);
    w->quit = 1;
    pthread_cond_signal(&w->cond);
    pthread_mutex_unlock(&w->lock);
    pthread_join(w->thread, NULL);
    fclose(w->fp);
    for (int i = 0; i < Y4M_QUEUE; i++)
        rf__image_box_free(&w->box[i]);
    pthread_mutex_destroy(&w->lock);
    pthread_cond_destroy(&w->cond);
    w->running = 0;
}
