/*
 * bench_live.c - the live loop's transports: latency (a frame leaving the
 * source to a client receiving it) and throughput per transport, and the
 * rendered-frames channel's bandwidth at 1280x720x4 against memcpy.
 *
 *   bench_live [--quick] [--dir DIR]
 *
 * The server runs on a thread of this process (rf_server_run), the client
 * on the main thread; both use the public API only. Prints Markdown.
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "reflecta/client.h"
#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/protocol.h"
#include "reflecta/server.h"
#include "reflecta/source.h"

static const char *bench_dir = "/tmp";

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void *server_thread(void *arg)
{
    rf_server_run(arg);
    return NULL;
}

static int die(const char *what)
{
    char buf[1024];
    fprintf(stderr, "bench_live: %s: %s\n", what, rf_error_format(buf, sizeof buf));
    exit(1);
}

/* A free loopback tcp port (best effort: the next bind may still race). */
static void address_for(const char *kind, char *out, size_t size)
{
    static int serial;
    serial++;
    if (strcmp(kind, "unix") == 0)
        snprintf(out, size, "unix:%s/bench-live-%ld-%d.sock", bench_dir, (long)getpid(), serial);
    else if (strcmp(kind, "fifo") == 0)
        snprintf(out, size, "fifo:%s/bench-live-%ld-%d.pipes", bench_dir, (long)getpid(), serial);
    else
        snprintf(out, size, "tcp:127.0.0.1:%d", 40000 + (int)(getpid() % 5000) * 3 + serial);
}

typedef struct {
    rf_server *server;
    pthread_t thread;
} bench_server;

static void start_server(bench_server *b, const char *source, const char *addr, size_t queue,
                         uint64_t max_frames, int stop_at_end)
{
    rf_server_options opt;
    rf_server_options_init(&opt);
    opt.listen = addr;
    opt.wait_clients = 1;
    opt.queue = queue;
    opt.max_frames = max_frames;
    opt.stop_at_end = stop_at_end;
    opt.timeout_s = 120;
    opt.log = NULL;
    if (rf_server_create(&b->server, source, &opt) < 0)
        die("server");
    if (pthread_create(&b->thread, NULL, server_thread, b->server) != 0)
        die("thread");
}

static void stop_server(bench_server *b, rf_server_stats *st)
{
    rf_server_stop(b->server);
    pthread_join(b->thread, NULL);
    if (st)
        rf_server_stats_get(b->server, st);
    rf_server_free(b->server);
}

static rf_client *connect_client(const char *addr)
{
    rf_client *c = NULL;
    rf_client_options opt;
    rf_client_options_init(&opt);
    opt.role = "bench";
    if (rf_client_connect(&c, addr, &opt) < 0)
        die("connect");
    return c;
}

/* ---- latency: a paced source, one client ---- */

static void bench_latency(const char *kind, int frames, double fps)
{
    char addr[512], src[128];
    address_for(kind, addr, sizeof addr);
    snprintf(src, sizeof src, "synthetic:fps=%g", fps);
    bench_server b;
    start_server(&b, src, addr, 64, (uint64_t)frames, 0);
    rf_client *c = connect_client(addr);
    int64_t *lat = malloc((size_t)frames * sizeof *lat);
    int n = 0;
    rf_client_event ev;
    while (n < frames && rf_client_next(c, &ev, 2000) > 0)
        if (ev.msg.kind == RF_MSG_FRAME)
            lat[n++] = ev.recv_mono_ns - ev.msg.send_mono_ns;
    rf_client_stats cs;
    rf_client_stats_get(c, &cs);
    rf_client_free(c);
    stop_server(&b, NULL);
    qsort(lat, (size_t)n, sizeof *lat, cmp_i64);
    printf("| %s | %d | %.1f | %.1f | %.1f | %llu |\n", kind, n, n ? (double)lat[n / 2] / 1e3 : 0.0,
           n ? (double)lat[n * 99 / 100] / 1e3 : 0.0, n ? (double)lat[n - 1] / 1e3 : 0.0,
           (unsigned long long)cs.gaps);
    free(lat);
}

/* ---- throughput: a replay as fast as it goes ---- */

static void make_take(const char *path, int frames, int bodies)
{
    char spec[64];
    snprintf(spec, sizeof spec, "synthetic:bodies=%d", bodies);
    rf_source *src;
    rf_frame f;
    rf_writer *w;
    if (rf_source_open(&src, spec) < 0)
        die("source");
    const rf_take_meta *meta = rf_source_meta(src);
    rf_frame_init(&f, meta->joint_count);
    if (rf_writer_open(&w, path, RF_FMT_UNKNOWN, meta, NULL) < 0)
        die("writer");
    int64_t t0 = 1000000000;
    for (int i = 0; i < frames; i++) {
        /* The synthetic clock follows the time it is given: no waiting. */
        if (rf_source_poll(src, &f, t0 + (int64_t)i * 33333334) == 1 && rf_writer_write(w, &f) < 0)
            die("write");
    }
    if (rf_writer_close(w) < 0)
        die("close");
    rf_frame_dispose(&f);
    rf_source_free(src);
}

static void bench_throughput(const char *kind, const char *take, int bodies)
{
    char addr[512], src[4200];
    address_for(kind, addr, sizeof addr);
    snprintf(src, sizeof src, "replay:%s,speed=0", take);
    bench_server b;
    start_server(&b, src, addr, 4096, 0, 1);
    rf_client *c = connect_client(addr);
    rf_client_event ev;
    uint64_t frames = 0;
    int64_t first = 0, last = 0;
    rf_client_stats cs0;
    rf_client_stats_get(c, &cs0);
    while (rf_client_next(c, &ev, 3000) > 0) {
        if (ev.msg.kind != RF_MSG_FRAME)
            continue;
        if (!frames)
            first = ev.recv_mono_ns;
        last = ev.recv_mono_ns;
        frames++;
    }
    rf_client_stats cs;
    rf_client_stats_get(c, &cs);
    rf_client_free(c);
    rf_server_stats st;
    stop_server(&b, &st);
    double s = (double)(last - first) / 1e9;
    double bytes = (double)(cs.bytes - cs0.bytes);
    printf("| %s | %d | %llu | %.0f | %.1f | %llu |\n", kind, bodies, (unsigned long long)frames,
           s > 0 ? (double)frames / s : 0.0, s > 0 ? bytes / s / 1e6 : 0.0,
           (unsigned long long)st.dropped);
}

/* ---- the rendered-frames channel ---- */

static double bench_images(const char *kind, int count, uint32_t w, uint32_t h)
{
    char addr[512];
    address_for(kind, addr, sizeof addr);
    bench_server b;
    start_server(&b, "synthetic", addr, 64, 0, 0);
    rf_client *c = connect_client(addr);
    size_t bytes = (size_t)w * h * 4;
    uint8_t *px = malloc(bytes);
    for (size_t i = 0; i < bytes; i++)
        px[i] = (uint8_t)(i * 31);
    rf_image_header ih = {w, h, RF_PIX_BGRA8, 0, 0};
    int64_t t0 = rf_protocol_mono_ns();
    for (int i = 0; i < count; i++) {
        ih.seq = (uint64_t)i;
        if (rf_client_send_image(c, &ih, px, 10000) < 0)
            die("send image");
    }
    /* Wait until the server has taken every byte. */
    rf_server_stats st;
    int64_t t1 = t0;
    for (int k = 0; k < 5000; k++) {
        rf_server_stats_get(b.server, &st);
        t1 = rf_protocol_mono_ns();
        if (st.images >= (uint64_t)count)
            break;
        struct timespec ts = {0, 100000};
        nanosleep(&ts, NULL);
    }
    rf_client_free(c);
    stop_server(&b, &st);
    free(px);
    double gbs = (double)bytes * count / ((double)(t1 - t0) / 1e9) / 1e9;
    printf("| %s | %ux%ux4 | %d | %llu | %.2f | %.0f |\n", kind, w, h, count,
           (unsigned long long)st.images, gbs, gbs * 1e9 / (double)(bytes + RF_IMAGE_HEADER_SIZE));
    return gbs;
}

static double bench_memcpy(size_t bytes, int count)
{
    uint8_t *a = malloc(bytes), *b = malloc(bytes);
    memset(a, 1, bytes);
    memset(b, 2, bytes);
    int64_t t0 = rf_protocol_mono_ns();
    for (int i = 0; i < count; i++) {
        memcpy(i % 2 ? a : b, i % 2 ? b : a, bytes);
        a[i % bytes] = (uint8_t)i; /* keep the copies observable */
    }
    int64_t t1 = rf_protocol_mono_ns();
    volatile uint8_t sink = a[bytes / 2] ^ b[bytes / 3];
    (void)sink;
    free(a);
    free(b);
    return (double)bytes * count / ((double)(t1 - t0) / 1e9) / 1e9;
}

int main(int argc, char **argv)
{
    int quick = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0)
            quick = 1;
        else if (strcmp(argv[i], "--dir") == 0 && i + 1 < argc)
            bench_dir = argv[++i];
    }
    const char *kinds[] = {"unix", "fifo", "tcp"};
    int lat_frames = quick ? 150 : 600;
    double lat_fps = 100;

    printf("## Latency: a frame leaving the source to the client receiving it\n\n");
    printf("Synthetic source at %g fps, one body with a face, one client; %d frames.\n\n", lat_fps,
           lat_frames);
    printf("| transport | frames | p50 us | p99 us | max us | missing |\n");
    printf("|---|---:|---:|---:|---:|---:|\n");
    for (int k = 0; k < 3; k++)
        bench_latency(kinds[k], lat_frames, lat_fps);

    char take1[600], take6[600];
    int tframes = quick ? 3000 : 20000;
    snprintf(take1, sizeof take1, "%s/bench-live-%ld-1.mocap", bench_dir, (long)getpid());
    snprintf(take6, sizeof take6, "%s/bench-live-%ld-6.mocap", bench_dir, (long)getpid());
    make_take(take1, tframes, 1);
    make_take(take6, tframes, 6);
    printf("\n## Throughput: a replay at full speed (speed=0) to one client\n\n");
    printf("%d frames; queue 4096 messages. Frames a second and bytes a second as the client "
           "receives them; `dropped` counts frames the client was too slow for.\n\n",
           tframes);
    printf("| transport | bodies | frames | frames/s | MB/s | dropped |\n");
    printf("|---|---:|---:|---:|---:|---:|\n");
    for (int k = 0; k < 3; k++) {
        bench_throughput(kinds[k], take1, 1);
        bench_throughput(kinds[k], take6, 6);
    }
    remove(take1);
    remove(take6);

    int images = quick ? 60 : 300;
    printf("\n## Rendered frames: client to server, 1280x720x4 (the original's 3,686,400 "
           "bytes a frame)\n\n");
    printf("The client sends %d images as fast as the server takes them (no .y4m output).\n\n",
           images);
    printf("| transport | image | sent | received | GB/s | images/s |\n");
    printf("|---|---|---:|---:|---:|---:|\n");
    double best = 0;
    for (int k = 0; k < 3; k++) {
        double g = bench_images(kinds[k], images, 1280, 720);
        if (g > best)
            best = g;
    }
    double mc = bench_memcpy(1280u * 720u * 4u, quick ? 200 : 1000);
    printf("\nmemcpy of one 3,686,400-byte image on this machine: %.2f GB/s. Best channel: "
           "%.2f GB/s (%.0f%% of memcpy); goal >= 1 GB/s: %s. The 2015 original needed "
           "88 MB/s (25 fps).\n",
           mc, best, 100.0 * best / mc, best >= 1.0 ? "met" : "NOT met");
    return 0;
}
