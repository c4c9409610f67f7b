/*
 * bench_view.c - the viewer: end-to-end latency from a source frame to the
 * image rendered from it arriving back at the server, and how fast the
 * viewer renders offscreen (EGL surfaceless; on this machine Mesa's
 * llvmpipe on the CPU).
 *
 *   bench_view [--quick] [--dir DIR] [--take FILE]
 *
 * End to end: this process plays the server through the public transport
 * and protocol API (rf_listener_*, rf_protocol_encode; what `reflecta
 * serve` does, with a timestamp on each image as its last byte is read),
 * frames from the synthetic source at 30 fps; the viewer is rf_view_run in
 * a child process, as `reflecta view ADDR --headless` would be. Each image
 * carries the time of the frame it shows, which finds the frame's send
 * time. The child is forked before this process touches GL (a forked copy
 * of a GL driver with threads would hang).
 *
 * Prints Markdown.
 */
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "reflecta/error.h"
#include "reflecta/protocol.h"
#include "reflecta/source.h"
#include "reflecta/transport.h"
#include "reflecta/view.h"

static const char *bench_dir = "/tmp";
static char bench_renderer[256];

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void die(const char *what)
{
    char buf[1024];
    fprintf(stderr, "bench_view: %s: %s\n", what, rf_error_format(buf, sizeof buf));
    exit(1);
}

/* Writes all of buf, waiting for the socket (bounded). */
static int write_all(const rf_conn *c, const uint8_t *buf, size_t len)
{
    int64_t until = rf_protocol_mono_ns() + 2000000000LL;
    while (len) {
        long n = rf_conn_write(c, buf, len);
        if (n < 0)
            return -1;
        buf += n;
        len -= (size_t)n;
        if (len) {
            if (rf_protocol_mono_ns() > until)
                return -1;
            struct pollfd p = {c->out_fd, POLLOUT, 0};
            poll(&p, 1, 10);
        }
    }
    return 0;
}

/* ---- end to end ---- */

typedef struct {
    int64_t *lat;
    size_t count;
    uint64_t images;
    double image_fps;
} e2e_result;

static void e2e(int width, int height, float fps, double seconds, e2e_result *res)
{
    char addr[600];
    static int serial;
    snprintf(addr, sizeof addr, "unix:%s/bench-view-%ld-%d.sock", bench_dir, (long)getpid(),
             ++serial);
    rf_addr a;
    rf_listener *l = NULL;
    if (rf_addr_parse(&a, addr) < 0 || rf_listener_open(&l, &a, 0) < 0)
        die("listen");
    fflush(stdout);
    pid_t child = fork();
    if (child < 0)
        die("fork");
    if (child == 0) {
        rf_view_options o;
        rf_view_options_init(&o);
        o.mode = RF_VIEW_HEADLESS;
        o.width = width;
        o.height = height;
        o.fps = fps;
        rf_view_run_options run;
        rf_view_run_options_init(&run);
        run.addr = addr;
        run.timeout_s = seconds + 30;
        _exit(rf_view_run(&o, &run, NULL) < 0 ? 1 : 0);
    }
    rf_conn c;
    int got = 0;
    for (int i = 0; i < 2000 && got == 0; i++) {
        struct pollfd p = {rf_listener_fd(l), POLLIN, 0};
        poll(&p, 1, 10);
        if ((got = rf_listener_accept(l, &c)) < 0)
            die("accept");
    }
    if (!got)
        die("the viewer did not connect");
    rf_source *src = NULL;
    if (rf_source_open(&src, "synthetic:fps=30") < 0)
        die("source");
    const rf_take_meta *meta = rf_source_meta(src);
    rf_message m;
    rf_message_init(&m, RF_MSG_HELLO);
    m.hello.version = RF_PROTOCOL_VERSION;
    snprintf(m.hello.software, sizeof m.hello.software, "bench_view");
    snprintf(m.hello.source, sizeof m.hello.source, "synthetic");
    m.hello.has_meta = 1;
    m.hello.meta = *meta;
    uint8_t *rec = NULL;
    size_t rec_len = 0;
    if (rf_protocol_encode(&rec, &rec_len, 0, &m, NULL, NULL) < 0 ||
        write_all(&c, rec, rec_len) < 0)
        die("hello");
    free(rec);
    rf_frame f;
    rf_frame_init(&f, meta->joint_count);
    size_t cap = (size_t)(seconds * 40) + 64;
    int64_t *sent_t = calloc(cap, sizeof *sent_t), *sent_ns = calloc(cap, sizeof *sent_ns);
    res->lat = calloc(cap, sizeof *res->lat);
    res->count = 0;
    res->images = 0;
    size_t nsent = 0, in_len = 0, in_cap = 8u << 20;
    uint8_t *in = malloc(in_cap);
    if (!sent_t || !sent_ns || !res->lat || !in)
        die("memory");
    uint64_t seq = 0;
    int64_t start = rf_protocol_mono_ns(), end = start + (int64_t)(seconds * 1e9), first = 0,
            last = 0;
    while (rf_protocol_mono_ns() < end) {
        int64_t now = rf_protocol_mono_ns(), due = rf_source_due_ns(src);
        int wait = due > now ? (int)((due - now) / 1000000) : 0;
        struct pollfd p = {c.in_fd, POLLIN, 0};
        poll(&p, 1, wait > 50 ? 50 : wait);
        now = rf_protocol_mono_ns();
        if (now >= rf_source_due_ns(src) && rf_source_poll(src, &f, now) == 1 && nsent < cap) {
            rf_message fm;
            rf_message_init(&fm, RF_MSG_FRAME);
            fm.seq = seq++;
            fm.send_mono_ns = rf_protocol_mono_ns();
            if (rf_protocol_encode(&rec, &rec_len, 0, &fm, &f, meta) < 0)
                die("encode");
            sent_t[nsent] = f.t_us;
            sent_ns[nsent++] = fm.send_mono_ns;
            if (write_all(&c, rec, rec_len) < 0)
                die("send");
            free(rec);
        }
        for (;;) {
            if (in_len == in_cap)
                die("an image larger than 8 MiB");
            long n = rf_conn_read(&c, in + in_len, in_cap - in_len);
            if (n == RF_ECLOSED)
                die("the viewer left");
            if (n <= 0)
                break;
            in_len += (size_t)n;
        }
        int64_t at = rf_protocol_mono_ns();
        size_t off = 0;
        while (in_len - off >= 4) {
            uint32_t word = rf_le32_get(in + off);
            size_t len = word & ~RF_PROTOCOL_IMAGE_BIT;
            if (in_len - off - 4 < len)
                break;
            rf_image_header h;
            if ((word & RF_PROTOCOL_IMAGE_BIT) &&
                rf_image_header_unpack(&h, in + off + 4, len) == 0) {
                res->images++;
                if (!first)
                    first = at;
                last = at;
                /* The first images pay for compiling shaders: not counted. */
                for (size_t i = nsent; res->images > 5 && i-- > 0;)
                    if (sent_t[i] == h.t_us) {
                        if (at > sent_ns[i])
                            res->lat[res->count++] = at - sent_ns[i];
                        break;
                    }
            }
            off += 4 + len;
        }
        memmove(in, in + off, in_len - off);
        in_len -= off;
    }
    rf_conn_close(&c);
    rf_listener_free(l);
    int status = 0;
    waitpid(child, &status, 0);
    res->image_fps = last > first ? (double)(res->images - 1) * 1e9 / (double)(last - first) : 0;
    qsort(res->lat, res->count, sizeof *res->lat, cmp_i64);
    rf_frame_dispose(&f);
    rf_source_free(src);
    free(in);
    free(sent_t);
    free(sent_ns);
}

static void e2e_row(const char *mode, int w, int h, float fps, double seconds)
{
    e2e_result r;
    e2e(w, h, fps, seconds, &r);
    size_t n = r.count;
#define PCT(p) (n ? (double)r.lat[(n - 1) * (p) / 100] / 1e6 : 0.0)
    printf("| %s | %dx%d | %llu | %.1f | %.1f | %.1f | %.1f | %.1f |\n", mode, w, h,
           (unsigned long long)r.images, r.image_fps, PCT(50), PCT(90), PCT(99), PCT(100));
#undef PCT
    free(r.lat);
}

/* ---- offscreen rendering ---- */

static void render_row(int w, int h, int frames)
{
    rf_view_options o;
    rf_view_options_init(&o);
    o.mode = RF_VIEW_HEADLESS;
    o.width = w;
    o.height = h;
    rf_view *v = NULL;
    if (rf_view_create(&v, &o) < 0)
        die("view");
    rf_source *src = NULL;
    if (rf_source_open(&src, "synthetic:fps=30") < 0)
        die("source");
    rf_frame f;
    rf_frame_init(&f, rf_source_meta(src)->joint_count);
    uint8_t *px = malloc((size_t)w * (size_t)h * 4);
    int64_t pose_ns = 0, render_ns = 0, t = 1000000000;
    for (int i = -5; i < frames; i++) { /* five to warm up */
        t += 33333334;
        if (rf_source_poll(src, &f, t) != 1)
            die("source poll");
        int64_t a = rf_protocol_mono_ns();
        if (rf_view_set_frame(v, rf_source_meta(src), &f) < 0)
            die("pose");
        int64_t b = rf_protocol_mono_ns();
        if (rf_view_render(v, px) < 0)
            die("render");
        int64_t c = rf_protocol_mono_ns();
        if (i >= 0) {
            pose_ns += b - a;
            render_ns += c - b;
        }
    }
    double pose_ms = (double)pose_ns / 1e6 / frames, render_ms = (double)render_ns / 1e6 / frames;
    printf("| %dx%d | %d | %.2f | %.2f | %.1f |\n", w, h, frames, pose_ms, render_ms,
           1000.0 / (pose_ms + render_ms));
    snprintf(bench_renderer, sizeof bench_renderer, "%s", rf_view_renderer(v));
    free(px);
    rf_frame_dispose(&f);
    rf_source_free(src);
    rf_view_free(v);
}

int main(int argc, char **argv)
{
    int quick = 0;
    const char *take = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0)
            quick = 1;
        else if (strcmp(argv[i], "--dir") == 0 && i + 1 < argc)
            bench_dir = argv[++i];
        else if (strcmp(argv[i], "--take") == 0 && i + 1 < argc)
            take = argv[++i];
        else {
            fprintf(stderr, "usage: bench_view [--quick] [--dir DIR] [--take FILE]\n");
            return 2;
        }
    }
    signal(SIGPIPE, SIG_IGN);
    double secs = quick ? 3 : 10;
    printf("## End to end: source frame to rendered image back at the server\n\n"
           "Synthetic source at 30 fps, one body and a face; the viewer headless in its own "
           "process over `unix:`; %.0f s a row. Latency in ms from the frame leaving the "
           "source to the last byte of the image showing it read by the server.\n\n"
           "| viewer | size | images | image fps | p50 | p90 | p99 | max |\n"
           "|---|---|---|---|---|---|---|---|\n",
           secs);
    e2e_row("on arrival (--fps 0)", 1280, 720, 0, secs);
    e2e_row("paced (--fps 25)", 1280, 720, 25, secs);
    e2e_row("on arrival (--fps 0)", 640, 360, 0, secs);
    printf("\n## Offscreen rendering\n\n"
           "In this process: each image poses the mannequin from a new synthetic frame (the "
           "live path: a one-sample solve, face mapping, morphs) and renders and reads it back "
           "as BGRA. Milliseconds an image.\n\n"
           "| size | images | pose | render + read back | fps |\n"
           "|---|---|---|---|---|\n");
    int n = quick ? 30 : 150;
    render_row(1280, 720, n);
    render_row(640, 360, n);
    render_row(320, 180, n);
    printf("\nRenderer: %s.\n", bench_renderer);
    if (take) {
        rf_view_options o;
        rf_view_options_init(&o);
        rf_view_take_stats st;
        if (rf_view_render_take(take, &o, quick ? 50 : 0, NULL, NULL, &st) < 0)
            die("take");
        printf("\n## A take to video\n\n`rf_view_render_take` on %s: %llu images of 1280x720 "
               "(a %.2f s take at 25 fps) rendered and read back at %.1f fps (encoding "
               "excluded).\n",
               take, (unsigned long long)st.frames, st.take_s, st.fps);
    }
    return 0;
}
