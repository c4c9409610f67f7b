/*
 * bvh_file.c - a BVH file's text for the parser (bvh.c): mapped when it is
 * a regular file, else read into memory; rf_bvh_parse_stream and
 * rf_bvh_read_file.
 */
/* MAP_POPULATE (Linux, used when defined). */
#define _DEFAULT_SOURCE

#include "reflecta/bvh.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io_impl.h"
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

/* Reads an open file to its end into a new buffer, sized from the file's
 * length when it has one (one allocation, no copies). */
static int bvh_slurp(FILE *fp, const char *path, char **out, size_t *out_len)
{
    size_t cap = 1 << 16, len = 0, n;
    long here = ftell(fp);
    if (here >= 0 && fseek(fp, 0, SEEK_END) == 0) {
        long size = ftell(fp);
        if (size > here && (unsigned long)(size - here) < SIZE_MAX / 2)
            cap = (size_t)(size - here) + 1;
        if (fseek(fp, here, SEEK_SET) != 0)
            return rf_error_set(RF_EIO, path, 0, 0, "cannot seek");
    }
    char *buf = malloc(cap);
    if (!buf)
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    while ((n = fread(buf + len, 1, cap - len, fp)) > 0) {
        len += n;
        if (len == cap) {
            char *nb = cap < SIZE_MAX / 2 ? realloc(buf, cap * 2) : NULL;
            if (!nb) {
                free(buf);
                return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory reading %zu bytes", len);
            }
            buf = nb;
            cap *= 2;
        }
    }
    if (ferror(fp)) {
        free(buf);
        return rf_error_set(RF_EIO, path, 0, 0, "read error");
    }
    *out = buf;
    *out_len = len;
    return 0;
}

/* The text of a file: mapped, or read into memory. */
typedef struct {
    const char *text;
    size_t len;
    void *map;  /* the mapping, NULL when read */
    char *heap; /* the read buffer, NULL when mapped */
} bvh_source;

/*
 * A regular file at its start is mapped read-only: no copy, and the kernel
 * maps page-cache pages in batches on first touch instead of faulting in a
 * read buffer page by page (half the whole-process read time of a 2 MB file
 * on a VM). Anything else (pipes, empty files, a failed mmap) is read.
 * Another process truncating the file while it is parsed would raise
 * SIGBUS; BVH files are not written in place.
 */
static int bvh_load(bvh_source *src, FILE *fp, const char *path)
{
    struct stat st;
    int fd = fileno(fp);
    memset(src, 0, sizeof *src);
    if (fd >= 0 && fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0 &&
        (uintmax_t)st.st_size < SIZE_MAX / 2 && ftell(fp) == 0) {
        int flags = MAP_PRIVATE;
#if defined(MAP_POPULATE)
        flags |= MAP_POPULATE;
#endif
        void *m = mmap(NULL, (size_t)st.st_size, PROT_READ, flags, fd, 0);
        if (m != MAP_FAILED) {
            src->map = m;
            src->text = m;
            src->len = (size_t)st.st_size;
            return 0;
        }
    }
    int err = bvh_slurp(fp, path, &src->heap, &src->len);
    src->text = src->heap;
    return err;
}

static void bvh_unload(bvh_source *src)
{
    if (src->map)
        munmap(src->map, src->len);
    free(src->heap);
    memset(src, 0, sizeof *src);
}

int rf_bvh_parse_stream(rf_bvh *out, FILE *fp, const char *path, size_t *bytes)
{
    bvh_source src;
    int err = bvh_load(&src, fp, path);
    fclose(fp);
    if (err < 0)
        return err;
    if (bytes)
        *bytes = src.len;
    err = rf_bvh_parse(out, src.text, src.len, path);
    bvh_unload(&src);
    return err;
}

int rf_bvh_read_file(rf_bvh *out, const char *path)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return rf_error_set(RF_EIO, path, 0, 0, "cannot open");
    return rf_bvh_parse_stream(out, fp, path, NULL);
}
