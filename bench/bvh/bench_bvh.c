/*
 * bench_bvh.c - BVH read and write throughput.
 *
 *   bench_bvh FILE [--reps N] [--out PATH]   timed runs, one key=value a line
 *   bench_bvh FILE --once                    read the file once and exit (for
 *                                            whole-process timing by run.sh)
 *   bench_bvh --noop                         exit at once (process start cost)
 *
 * parse: rf_bvh_parse over text already in memory. read_file: rf_bvh_read_file
 * (open, read, parse, from the page cache). take: the rf_reader behind
 * `reflecta info/convert` (open and parse, then FK and metres for every
 * frame), and take_nofk the same reader told no joint values are read
 * (rf_reader_want 0: no FK, what `reflecta info` does). write: rf_bvh_write to PATH (default
 * /tmp/bench_bvh_out.bvh). Each figure is the median of N runs (default 30), in MB/s of the input
 * file (write: of the output file, and its size); 1 MB = 1e6 bytes.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/format.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *t, int n)
{
    qsort(t, (size_t)n, sizeof *t, cmp_double);
    return n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
}

static int fail(const char *what)
{
    char msg[600];
    fprintf(stderr, "bench_bvh: %s: %s\n", what, rf_error_format(msg, sizeof msg));
    return 1;
}

int main(int argc, char **argv)
{
    const char *path = NULL, *out_path = "/tmp/bench_bvh_out.bvh";
    int reps = 30, once = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--noop") == 0)
            return 0;
        if (strcmp(argv[i], "--once") == 0)
            once = 1;
        else if (strcmp(argv[i], "--reps") == 0 && i + 1 < argc)
            reps = atoi(argv[++i]);
        else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc)
            out_path = argv[++i];
        else if (!path)
            path = argv[i];
    }
    if (!path || reps < 1 || reps > 100000) {
        fprintf(stderr, "usage: bench_bvh FILE [--reps N] [--out PATH] | FILE --once | --noop\n");
        return 2;
    }
    rf_bvh bvh;
    if (once) {
        if (rf_bvh_read_file(&bvh, path) < 0)
            return fail(path);
        printf("frames=%zu joints=%zu\n", bvh.frame_count, bvh.joint_count);
        rf_bvh_dispose(&bvh);
        return 0;
    }

    FILE *f = fopen(path, "rb");
    if (!f) {
        perror(path);
        return 1;
    }
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    rewind(f);
    char *text = malloc(size > 0 ? (size_t)size : 1);
    if (!text || size <= 0 || fread(text, 1, (size_t)size, f) != (size_t)size) {
        fprintf(stderr, "bench_bvh: cannot read %s\n", path);
        return 1;
    }
    fclose(f);
    double mb = (double)size / 1e6;
    double *t = malloc((size_t)reps * sizeof *t);
    if (!t)
        return 1;

    /* parse */
    for (int r = 0; r < reps; r++) {
        double t0 = now_s();
        if (rf_bvh_parse(&bvh, text, (size_t)size, path) < 0)
            return fail("parse");
        t[r] = now_s() - t0;
        rf_bvh_dispose(&bvh);
    }
    double parse_s = median(t, reps), parse_best = t[0];

    /* read_file */
    for (int r = 0; r < reps; r++) {
        double t0 = now_s();
        if (rf_bvh_read_file(&bvh, path) < 0)
            return fail("read_file");
        t[r] = now_s() - t0;
        rf_bvh_dispose(&bvh);
    }
    double read_s = median(t, reps);

    /* take reader (open + parse, then FK and metres for every frame; with
     * want 0, as `reflecta info`, no FK) */
    size_t frames_read = 0;
    double take_s = 0, take_nofk_s = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (int r = 0; r < reps; r++) {
            rf_reader *rd = NULL;
            rf_frame frame;
            int rc;
            double t0 = now_s();
            if (rf_reader_open(&rd, path, RF_FMT_BVH) < 0)
                return fail("reader open");
            if (rf_frame_init(&frame, rf_reader_meta(rd)->joint_count) < 0)
                return fail("frame");
            if (pass == 1)
                rf_reader_want(rd, 0);
            frames_read = 0;
            while ((rc = rf_reader_next(rd, &frame)) > 0)
                frames_read++;
            t[r] = now_s() - t0;
            rf_frame_dispose(&frame);
            rf_reader_free(rd);
            if (rc < 0)
                return fail("reader next");
        }
        *(pass ? &take_nofk_s : &take_s) = median(t, reps);
    }

    /* write */
    if (rf_bvh_parse(&bvh, text, (size_t)size, path) < 0)
        return fail("parse");
    long out_size = 0;
    for (int r = 0; r < reps; r++) {
        double t0 = now_s();
        FILE *o = fopen(out_path, "wb");
        if (!o) {
            perror(out_path);
            return 1;
        }
        if (rf_bvh_write(o, &bvh) < 0)
            return fail("write");
        out_size = ftell(o);
        if (fclose(o) != 0) {
            perror(out_path);
            return 1;
        }
        t[r] = now_s() - t0;
    }
    double write_s = median(t, reps);
    remove(out_path);

    printf("file=%s\nbytes=%ld\nframes=%zu\njoints=%zu\nchannels=%zu\nreps=%d\n", path, size,
           bvh.frame_count, bvh.joint_count, bvh.channel_count, reps);
    printf("parse_ms=%.3f\nparse_mb_s=%.1f\nparse_best_mb_s=%.1f\n", parse_s * 1e3, mb / parse_s,
           mb / parse_best);
    printf("read_file_ms=%.3f\nread_file_mb_s=%.1f\n", read_s * 1e3, mb / read_s);
    printf("take_ms=%.3f\ntake_mb_s=%.1f\ntake_frames=%zu\n", take_s * 1e3, mb / take_s,
           frames_read);
    printf("take_nofk_ms=%.3f\ntake_nofk_mb_s=%.1f\n", take_nofk_s * 1e3, mb / take_nofk_s);
    printf("write_ms=%.3f\nwrite_bytes=%ld\nwrite_mb_s=%.1f\n", write_s * 1e3, out_size,
           (double)out_size / 1e6 / write_s);
    rf_bvh_dispose(&bvh);
    free(t);
    free(text);
    return 0;
}
