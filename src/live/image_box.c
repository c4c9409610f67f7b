/*
 * image_box.c - the one-image mailbox of image_box.h.
 */
#include "image_box.h"

#include <stdlib.h>
#include <string.h>

unsigned rf__image_box_put(image_box *b, const rf_image_header *h, const uint8_t *px, size_t len)
{
    unsigned lost = b->full ? 1u : 0u;
    b->full = 0;
    if (b->cap < len) {
        uint8_t *nb = realloc(b->px, len);
        if (!nb)
            return lost + 1;
        b->px = nb;
        b->cap = len;
    }
    memcpy(b->px, px, len);
    b->len = len;
    b->h = *h;
    b->full = 1;
    return lost;
}

int rf__image_box_take(image_box *b, uint8_t **buf, size_t *cap, rf_image_header *h, size_t *len)
{
    if (!b->full)
        return 0;
    uint8_t *t = *buf;
    size_t tc = *cap;
    *buf = b->px;
    *cap = b->cap;
    *h = b->h;
    if (len)
        *len = b->len;
    b->px = t;
    b->cap = tc;
    b->full = 0;
    return 1;
}

void rf__image_box_free(image_box *b)
{
    free(b->px);
    memset(b, 0, sizeof *b);
}
