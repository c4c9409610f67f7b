/*
 * image_box.h - internal: a one-image mailbox between the live loop and a
 * thread that consumes rendered images (the .y4m writer, the window). The
 * loop puts the newest image in (copied; one still waiting is replaced),
 * the thread takes it out by swapping buffers, so neither copies twice nor
 * waits for the other. The caller holds its own lock around both.
 */
#ifndef REFLECTA_IMAGE_BOX_H
#define REFLECTA_IMAGE_BOX_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/protocol.h"

typedef struct {
    uint8_t *px;
    size_t cap, len;
    rf_image_header h;
    int full;
} image_box;

/* Copies the image in; returns the images lost: the one it replaced (1),
 * plus this one when there was no memory for it (then the box is empty). */
unsigned rf__image_box_put(image_box *b, const rf_image_header *h, const uint8_t *px, size_t len);
/* Takes the waiting image: *buf (capacity *cap) and the box's buffer are
 * swapped, *h and *len describe it. 0 when the box is empty. */
int rf__image_box_take(image_box *b, uint8_t **buf, size_t *cap, rf_image_header *h, size_t *len);
/* Frees the box's buffer (the box is empty afterwards). */
void rf__image_box_free(image_box *b);

#endif
