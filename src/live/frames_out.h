/*
 * frames_out.h - internal: the server's .y4m writer for rendered images,
 * on a thread of its own so a slow disk never stalls the live loop.
 */
#ifndef REFLECTA_FRAMES_OUT_H
#define REFLECTA_FRAMES_OUT_H

#include <pthread.h>
#include <stdint.h>
#include <stdio.h>

#include "reflecta/protocol.h"

#include "image_box.h"

#define Y4M_QUEUE       4
#define Y4M_QUEUE_BYTES (1920u * 1080u * 4u)

typedef struct {
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t cond;
    int running, quit;
    FILE *fp;
    char path[4096];
    float fps;
    /* images waiting, oldest first: a ring of Y4M_QUEUE (images of at
     * most Y4M_QUEUE_BYTES; a larger one waits alone) */
    image_box box[4];
    unsigned head, count;
    /* the file's size, fixed by the first image */
    uint32_t width, height;
    int mono;
    uint64_t written, dropped;
    int failed;
} y4m_writer;

/* Creates path and starts the writer thread; the stream's fps goes in the
 * YUV4MPEG2 header. 0 or RF_EIO. */
int rf__y4m_open(y4m_writer *w, const char *path, float fps);
/* Hands an image (pixels only) to the writer: copied into its mailbox; an
 * image still waiting there is replaced and counted as dropped. */
void rf__y4m_offer(y4m_writer *w, const rf_image_header *h, const uint8_t *px, size_t len);
/* Writes what is waiting, stops the thread, closes the file. */
void rf__y4m_close(y4m_writer *w);

#endif
