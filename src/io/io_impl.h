/*
 * io_impl.h - internal: the built-in format modules' openers (the rows of
 * the registry in io.c) and the whole-take buffer. Not installed; the
 * plug-in interface itself is reflecta/sys/format.h.
 */
#ifndef REFLECTA_IO_IMPL_H
#define REFLECTA_IO_IMPL_H

#include <stdio.h>

#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/sys/format.h"

/*
 * Writers that need the whole take before they write (BVH, .anim, glTF)
 * buffer it: rf_take_buffer_open makes w->impl an rf_take_buffer, and
 * rf_take_buffer_write / rf_take_buffer_free serve as their ops' write and
 * free; their finish writes the file from the buffered take.
 */
typedef struct {
    rf_writer *w;
    rf_take take;
} rf_take_buffer;
int rf_take_buffer_open(rf_writer *w);
/* A new temporary file beside path (".NAME.XXXXXX" in its directory,
 * within NAME_MAX), created O_CREAT|O_EXCL|O_NOFOLLOW, so neither an
 * existing file nor a planted link is ever written; its name in tmp.
 * NULL with errno set. rf_writer_open and rf_export_write_file use it. */
FILE *rf__io_open_temp(const char *path, char *tmp, size_t cap);
/* The error for a write to path's stream fp (NULL: no position) that just
 * failed: RF_EIO naming the file, the byte reached and the cause from
 * errno ("No space left on device", "File too large"). Call it right after
 * the failing call. what: "write failed", "flush failed". */
int rf__io_write_error(const char *path, FILE *fp, const char *what);
int rf_take_buffer_write(void *impl, const rf_frame *frame);
void rf_take_buffer_free(void *impl);

/*
 * Each format module provides an opener. Readers fill r->meta and set
 * r->ops/r->impl; `fp` is an open file positioned at byte 0 that the
 * reader takes over (closes in free). Writers set w->ops/w->impl and write
 * to w->fp.
 */
int rf_mocap_reader_open(rf_reader *r, FILE *fp, const char *path);
int rf_legacy_reader_open(rf_reader *r, FILE *fp, const char *path);
int rf_ntu_reader_open(rf_reader *r, FILE *fp, const char *path);
int rf_kcsv_reader_open(rf_reader *r, FILE *fp, const char *path);
int rf_bvh_reader_open(rf_reader *r, FILE *fp, const char *path);
int rf_llf_reader_open(rf_reader *r, FILE *fp, const char *path);
/* bvh_file.c for bvh_take.c: parses the whole of fp (mapped or read; closed
 * here); *bytes (may be NULL) gets the file's size. */
int rf_bvh_parse_stream(rf_bvh *out, FILE *fp, const char *path, size_t *bytes);

int rf_mocap_writer_open(rf_writer *w);
int rf_legacy_writer_open(rf_writer *w);
int rf_kcsv_writer_open(rf_writer *w);
int rf_json_writer_open(rf_writer *w);
int rf_bvh_writer_open(rf_writer *w);
int rf_anim_writer_open(rf_writer *w);
int rf_gltf_writer_open(rf_writer *w);
int rf_fbx_writer_open(rf_writer *w);
int rf_vrm_writer_open(rf_writer *w);
int rf_vrma_writer_open(rf_writer *w);

#endif
