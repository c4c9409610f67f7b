/*
 * cmd_view.c - `reflecta view [ADDR]`: the native viewer. Live, a client
 * of `reflecta serve` that poses an avatar from the frames and sends every
 * rendered image back; offline (--take), a take rendered to a .y4m and a
 * PNG contact sheet without a server.
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "reflecta/error.h"
#include "reflecta/transport.h"
#include "reflecta/view.h"

static volatile sig_atomic_t view_stop;

static void view_on_signal(int sig)
{
    (void)sig;
    view_stop = 1;
}

void cmd_view_help(void)
{
    char def[300];
    printf("usage: reflecta view [ADDR] [options]\n"
           "       reflecta view --take FILE [--out FILE.y4m] [--contact-sheet FILE.png]\n\n"
           "Connects to 'reflecta serve' at ADDR (default %s; also fifo:DIR,\n"
           "tcp:HOST:PORT), poses a skinned avatar from the body frames (mirrored, as the\n"
           "2015 original: your left moves the avatar's right), drives its face from the\n"
           "face frames and its mouth from the server's visemes (serve --speak), frames the\n"
           "camera on spoken words (body, face, forward, backward, up, down, left, right)\n"
           "and sends every rendered image (BGRA) back on the frames channel.\n"
           "Without a display (or with --headless) it renders offscreen with Mesa through\n"
           "EGL; with --take it renders a take to video instead, no server needed.\n\n"
           "options:\n"
           "  --headless            render offscreen (EGL surfaceless), never a window\n"
           "  --window              a window, or fail (default: a window when there is a display)\n"
           "  --size WxH            image size (default 1280x720)\n"
           "  --fps F               images a second (default 25; 0: one per frame received)\n"
           "  --frames N            stop after N images\n"
           "  --timeout S           stop after S seconds\n"
           "  --no-mirror           the avatar's left is the performer's left\n"
           "  --avatar FILE         a skinned humanoid assimp reads (glTF 2.0 first), or\n"
           "                        'mannequin' (the default) or 'figure' (a drawn face)\n"
           "  --avatar-map FILE     its bone and morph map (default: FILE.map beside it or\n"
           "                        data/avatars/<name>.map)\n"
           "  --calibration C       pose by the 2015 path: calibrated Kinect orientations\n"
           "                        ('reflecta-2015' or a calibration file); default: the solve\n"
           "  --camera body|face    the initial framing (default body)\n"
           "  --token TOKEN         the server's token ($REFLECTA_TOKEN)\n"
           "  --snapshot FILE.png   write the last image rendered as PNG\n"
           "  --take FILE           render a take offscreen: its first body, at --fps\n"
           "  --out FILE.y4m        with --take: the video (YUV4MPEG2 4:2:0)\n"
           "  --contact-sheet FILE  with --take: up to 12 evenly spaced images as one PNG\n"
           "  -v, --verbose         a status line every 5 s\n"
           "  -q, --quiet           no summary\n"
           "  -h, --help            this help\n\n"
           "Window keys: arrows move the camera, PgUp/W forward, PgDn/S backward, B body,\n"
           "F face, Esc or Q quit. The words are the original's camera commands: body,\n"
           "face, forward, backward, up, down, left, right.\n",
           rf_addr_default(def, sizeof def));
}

static int view_parse_size(const char *s, int *w, int *h)
{
    char *end;
    long a = strtol(s, &end, 10);
    if (end == s || (*end != 'x' && *end != 'X'))
        return -1;
    const char *p = end + 1;
    long b = strtol(p, &end, 10);
    if (end == p || *end || a < 16 || b < 16 || a > 8192 || b > 8192)
        return -1;
    *w = (int)a;
    *h = (int)b;
    return 0;
}

int cmd_view(int argc, char **argv)
{
    rf_view_options opt;
    rf_view_options_init(&opt);
    rf_view_run_options run;
    rf_view_run_options_init(&run);
    run.token = getenv("REFLECTA_TOKEN");
    const char *take = NULL, *out = NULL, *sheet = NULL;
    int quiet = 0;
    unsigned long long frames = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *next = i + 1 < argc ? argv[i + 1] : NULL;
        char *end;
        static const char *const with_value[] = {
            "--size",       "--fps",         "--frames",       "--timeout", "--avatar",
            "--avatar-map", "--calibration", "--camera",       "--token",   "--snapshot",
            "--take",       "--out",         "--contact-sheet"};
        int valued = 0;
        for (size_t k = 0; k < sizeof with_value / sizeof with_value[0]; k++)
            valued |= strcmp(a, with_value[k]) == 0;
        if (valued) {
            if (!next)
                return cli_usage_error("view", "%s needs a value", a);
            i++;
        }
        if (strcmp(a, "--headless") == 0) {
            opt.mode = RF_VIEW_HEADLESS;
        } else if (strcmp(a, "--window") == 0) {
            opt.mode = RF_VIEW_WINDOW;
        } else if (strcmp(a, "--no-mirror") == 0) {
            opt.mirror = 0;
        } else if (strcmp(a, "--size") == 0) {
            if (view_parse_size(next, &opt.width, &opt.height) < 0)
                return cli_usage_error("view", "--size needs WxH, 16..8192 each");
        } else if (strcmp(a, "--fps") == 0) {
            double f = strtod(next, &end);
            if (!*next || *end || !(f >= 0 && f <= 1000))
                return cli_usage_error("view", "--fps needs 0..1000");
            opt.fps = (float)f;
        } else if (strcmp(a, "--frames") == 0) {
            frames = strtoull(next, &end, 10);
            if (!*next || *end || next[0] == '-')
                return cli_usage_error("view", "--frames needs a number");
        } else if (strcmp(a, "--timeout") == 0) {
            run.timeout_s = strtod(next, &end);
            if (!*next || *end || !(run.timeout_s >= 0))
                return cli_usage_error("view", "--timeout needs seconds");
        } else if (strcmp(a, "--avatar") == 0) {
            opt.avatar = next;
        } else if (strcmp(a, "--avatar-map") == 0) {
            opt.avatar_map = next;
        } else if (strcmp(a, "--calibration") == 0) {
            opt.calibration = next;
        } else if (strcmp(a, "--camera") == 0) {
            if (strcmp(next, "body") != 0 && strcmp(next, "face") != 0)
                return cli_usage_error("view", "--camera is body or face");
            opt.camera = next;
        } else if (strcmp(a, "--token") == 0) {
            run.token = next;
        } else if (strcmp(a, "--snapshot") == 0) {
            run.last_png = next;
        } else if (strcmp(a, "--take") == 0) {
            take = next;
        } else if (strcmp(a, "--out") == 0) {
            out = next;
        } else if (strcmp(a, "--contact-sheet") == 0) {
            sheet = next;
        } else if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            run.verbose = 1;
        } else if (strcmp(a, "-q") == 0 || strcmp(a, "--quiet") == 0) {
            quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            return cli_usage_error("view", "unknown option '%s'", a);
        } else if (!run.addr && !valued) {
            run.addr = a;
        } else {
            return cli_usage_error("view", "too many arguments ('%s')", a);
        }
    }
    if ((out || sheet) && !take)
        return cli_usage_error("view", "--out and --contact-sheet go with --take");
    if (take) {
        if (run.addr)
            return cli_usage_error("view", "--take renders without a server: no ADDR");
        if (opt.mode == RF_VIEW_WINDOW)
            return cli_usage_error("view", "--take renders offscreen: no --window");
        rf_view_take_stats ts;
        if (rf_view_render_take(take, &opt, frames, out, sheet, &ts) < 0)
            return cli_fail_last();
        if (!quiet)
            printf("view: %llu images (%dx%d) of a %.2f s take at %g fps; rendered headless at "
                   "%.1f fps%s%s%s%s\n",
                   (unsigned long long)ts.frames, opt.width, opt.height, ts.take_s,
                   (double)(opt.fps > 0 ? opt.fps : 25.0f), ts.fps, out ? ", video " : "",
                   out ? out : "", sheet ? ", contact sheet " : "", sheet ? sheet : "");
        return CLI_OK;
    }
    run.frames = frames;
    run.stop = &view_stop;
    signal(SIGINT, view_on_signal);
    signal(SIGTERM, view_on_signal);
    rf_view_run_stats st;
    int err = rf_view_run(&opt, &run, &st);
    if (err < 0)
        return cli_fail_last();
    if (!quiet && st.pose_errors)
        printf("view: %llu frames could not be posed\n", (unsigned long long)st.pose_errors);
    if (!quiet)
        printf("view: %llu frames in, %llu images out (%dx%d, %.1f fps), render %.2f ms, send "
               "%.2f ms an image\n",
               (unsigned long long)st.received, (unsigned long long)st.rendered, opt.width,
               opt.height, st.seconds > 0 ? (double)(st.rendered - 1) / st.seconds : 0.0,
               st.render_ms, st.send_ms);
    if (!quiet && st.visemes)
        printf("view: %llu visemes, %llu images with the mouth speaking\n",
               (unsigned long long)st.visemes, (unsigned long long)st.speaking);
    return CLI_OK;
}
