/*
 * fuzz_reader.h - the harness the reader fuzz targets share: the input
 * handed to a format's opener as a FILE (the way rf_reader_open hands over
 * a file), then every frame read, then the reader freed.
 */
#ifndef REFLECTA_FUZZ_READER_H
#define REFLECTA_FUZZ_READER_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "../src/io/io_impl.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* A format's opener, as in io_impl.h: takes fp over, closes it on failure. */
typedef int (*fuzz_reader_opener)(rf_reader *r, FILE *fp, const char *path);

/* Called for each frame read; ctx is the caller's. */
typedef void (*fuzz_frame_fn)(const rf_reader *r, const rf_frame *frame, void *ctx);

/*
 * Opens data[0..size) with opener as format, path naming it in messages: a
 * memory FILE on data (which must outlive the reader), or a temporary file
 * where fmemopen refuses (an empty input). Returns the reader for
 * rf_reader_free, or NULL when the input or the opener failed.
 */
static inline rf_reader *fuzz_reader_open(const uint8_t *data, size_t size, rf_format format,
                                          fuzz_reader_opener opener, const char *path)
{
    FILE *fp = size > 0 ? fmemopen((void *)data, size, "rb") : NULL;
    if (!fp) {
        if (!(fp = tmpfile()))
            return NULL;
        if (size > 0 && fwrite(data, 1, size, fp) != size) {
            fclose(fp);
            return NULL;
        }
        rewind(fp);
    }
    rf_reader *r = calloc(1, sizeof *r);
    if (!r) {
        fclose(fp);
        return NULL;
    }
    r->format = format;
    r->stats.file_bytes = size;
    if (opener(r, fp, path) < 0) {
        free(r); /* the opener closed fp */
        return NULL;
    }
    return r;
}

/* Reads every frame of r, handing each to each (NULL: none), until the
 * end or the first error. */
static inline void fuzz_reader_drain(rf_reader *r, fuzz_frame_fn each, void *ctx)
{
    rf_frame frame;
    if (rf_frame_init(&frame, r->meta.joint_count) != 0)
        return;
    while (rf_reader_next(r, &frame) > 0)
        if (each)
            each(r, &frame, ctx);
    rf_frame_dispose(&frame);
}

/* The whole target for a reader with no checks of its own: open, validate
 * the metadata (a failure is fine: the frames are read all the same),
 * read every frame, free. Returns 0 for libFuzzer. */
static inline int fuzz_reader_run(const uint8_t *data, size_t size, rf_format format,
                                  fuzz_reader_opener opener, const char *path)
{
    rf_reader *r = fuzz_reader_open(data, size, format, opener, path);
    if (!r)
        return 0;
    (void)rf_take_meta_validate(&r->meta);
    fuzz_reader_drain(r, NULL, NULL);
    rf_reader_free(r);
    return 0;
}

#endif
