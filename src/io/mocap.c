/*
 * mocap.c - the Reflecta .mocap v2 format (proto/mocap.proto).
 *
 * A file is one reflecta.mocap.Take message written record by record: the
 * Header as field 16, then one Frame as field 17 per frame. Every record
 * boundary is a valid end of the message, so a recording killed at any
 * point leaves its complete frames readable; the reader reports the
 * incomplete last record as a torn tail instead of an error.
 *
 * Values are quantized to integers with the header's scales and delta coded
 * on those integers, so the decoder rebuilds exactly the encoder's integers
 * and nothing drifts over a long take. The reference of a body is the body
 * with the same tracking id in the previous body sample (the last frame
 * with RF_FRAME_BODY); face weights refer to the previous face sample.
 *
 * Face channels a live source meets mid-take come as a FaceChannels record
 * (field 18) before the first frame that has them. The reader looks for
 * them when it opens a file it can seek in, so that rf_reader_meta has the
 * whole set from the start (earlier faces hold 0 for them); in a pipe, or
 * a file still growing, the meta grows as the records come.
 *
 * The writer is mocap_write.c, the reader mocap_read.c; this file is the
 * delta coder they share (mocap_impl.h: the tags, limits and scales).
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "mocap_impl.h"
#include "reflecta/sys/error.h"

/* ---- delta-coding state shared by writer and reader ---- */

int rf__mocap_coder_init(mocap_coder *c, size_t jc)
{
    /* Rounded up so that every body's int32 arrays stay aligned. */
    size_t per_body = (jc * (7 * sizeof(int32_t) + 1) + 7) & ~(size_t)7;
    uint8_t *p = calloc(2 * RF_MAX_BODIES, per_body);
    memset(c, 0, sizeof *c);
    if (!p)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the .mocap coder");
    c->jc = jc;
    c->storage_ = p;
    for (int f = 0; f < 2; f++) {
        for (int b = 0; b < RF_MAX_BODIES; b++) {
            mocap_qbody *qb = &c->frames[f].bodies[b];
            qb->pos = (int32_t *)(void *)p;
            qb->rot = qb->pos + 3 * jc;
            qb->has_rot = (uint8_t *)(qb->rot + 4 * jc);
            p += per_body;
        }
    }
    c->prev = &c->frames[0];
    c->cur = &c->frames[1];
    return 0;
}

void rf__mocap_coder_dispose(mocap_coder *c)
{
    free(c->storage_);
    c->storage_ = NULL;
}

const mocap_qbody *rf__mocap_coder_find(const mocap_coder *c, uint64_t id)
{
    for (uint32_t i = 0; i < c->prev->count; i++)
        if (c->prev->bodies[i].id == id)
            return &c->prev->bodies[i];
    return NULL;
}

void rf__mocap_coder_commit_bodies(mocap_coder *c)
{
    mocap_qframe *t = c->prev;
    c->prev = c->cur;
    c->cur = t;
    c->cur->count = 0;
}
