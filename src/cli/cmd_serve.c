/*
 * cmd_serve.c - `reflecta serve`: the live loop (source -> filters ->
 * clients), recording on demand, VMC output, rendered frames back (to a
 * .y4m and a window), and spoken commands with spoken answers.
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "reflecta/error.h"
#include "reflecta/server.h"
#include "reflecta/vmc_out.h"
#include "reflecta/transport.h"

static rf_server *serve_running;

static void serve_on_signal(int sig)
{
    (void)sig;
    if (serve_running)
        rf_server_stop(serve_running);
}

void cmd_serve_help(void)
{
    char def[300];
    printf("usage: reflecta serve [--source SPEC] [options]\n\n"
           "Runs the acquisition loop: a source, the filter chain, every connected client,\n"
           "and a recording when asked. A slow client loses its oldest frames (counted);\n"
           "it never delays the others or the recording.\n\n"
           "sources (--source, or the first argument):\n"
           "  synthetic[:bodies=N,fps=F,seed=S,noise=M,face=0|1]   a moving figure (default)\n"
           "  replay:FILE[,speed=X][,loop]    a take at its own pace (speed=0: at once)\n"
           "  kinect-osc:[HOST:]PORT          KinectV2-OSC over UDP (HOST 127.0.0.1)\n"
           "  vmc:[HOST:]PORT                 VMC protocol input over UDP\n\n"
           "options:\n"
           "  --listen ADDR       unix:PATH (default %s), fifo:DIR,\n"
           "                      tcp:HOST:PORT (loopback), none\n"
           "  --allow-remote      allow a non-loopback tcp address (needs --token)\n"
           "  --token TOKEN       every tcp client must present it ($REFLECTA_TOKEN); else\n"
           "                      controls need a random token serve writes to a 0600 file\n"
           "                      (docs/security.md), found by tap and view of this user\n"
           "  --record FILE       record from the first frame (.mocap is crash-safe); an\n"
           "                      existing FILE is refused\n"
           "  --overwrite         let --record replace an existing FILE\n",
           rf_addr_default(def, sizeof def));
    fputs("  --record-dir DIR    where recordings started by key or client go (default .)\n"
          "  --frames-out FILE   write the rendered frames clients send (.y4m)\n"
          "  --window MODE       show the latest rendered frame in a window, titled with\n"
          "                      the client, its size and rendered fps: auto (default: when\n"
          "                      $DISPLAY or $WAYLAND_DISPLAY is set; without a window when\n"
          "                      the display refuses), on (fail without one), off. Closing\n"
          "                      it, or Escape or q in it, stops the server\n"
          "  --vmc-out HOST:PORT send VMC protocol bundles (receivers use port 39539): the\n"
          "                      first Kinect body on the Mecanim rig, blend shapes\n"
          "  --vmc-face SET      the VMC blend names: vrm (the VRM presets A I U E O, Blink,\n"
          "                      Joy...), arkit (Perfect Sync names) or both (default)\n"
          "  --no-foot-lock      VMC: do not hold the avatar's feet during floor contacts\n"
          "                      (default: held, the floor from the first 3 s)\n"
          "  --vmc-mirror        the VMC avatar mirrors the performer (default: it moves as\n"
          "                      they do; left is left)\n"
          "  --filter SPEC       filter chain for clients and VMC (default: live; none: raw;\n"
          "                      'reflecta filters' lists the stages); recordings keep the\n"
          "                      source's frames, to be smoothed offline at export\n"
          "  --queue N           per-client queue in messages (default 64)\n"
          "  --duration S        stop after S seconds of source time\n"
          "  --frames N          stop after N frames\n"
          "  --idle-stop S       stop when the source has been silent S seconds\n"
          "  --timeout S         stop after S seconds of wall-clock time\n"
          "  --wait-clients N    hold the source until N clients are connected\n"
          "  --exit-at-end       stop when the source ends (a replay)\n"
          "  --no-keys           ignore standard input\n"
          "  --voice             act on spoken commands (default microphone, ALSA):\n"
          "                      start recording, stop recording, mark, cancel take (stop\n"
          "                      and delete the take); every command heard, the camera\n"
          "                      words body, face, forward, backward, up, down, left,\n"
          "                      right too, goes to the clients as a VoiceCommand message\n"
          "  --voice-file LIST   WAV files instead of the microphone, played in order at\n"
          "                      real pace from the stream's start; a comma list and/or\n"
          "                      repeated; an entry silence:S is S seconds of silence\n"
          "                      (implies --voice)\n"
          "  --voice-device NAME ALSA capture device (default: default)\n"
          "  --voice-threshold X minimum confidence 0..1 (default 0.5; see voice-test)\n"
          "  --speak             answer spoken commands with espeak-ng (\"recording\",\n"
          "                      \"saved take 2\") and send the answer's visemes to the\n"
          "                      clients as Viseme messages, each at its time\n"
          "  --speak-device NAME ALSA output device (default: default); none: send the\n"
          "                      visemes without playing the audio\n"
          "  -v, --verbose       a status line every 5 s\n"
          "  -q, --quiet         no log (events, summary)\n"
          "  -h, --help          this help\n\n"
          "keys on standard input: r start/stop recording, s stop, m mark, q quit.\n"
          "Clients: 'reflecta tap ADDR'; controls: 'reflecta tap ADDR --start NAME'.\n",
          stdout);
}

static int serve_number(const char *s, double lo, double hi, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (!*s || *end || !(v >= lo && v <= hi))
        return -1;
    *out = v;
    return 0;
}

int cmd_serve(int argc, char **argv)
{
    rf_server_options opt;
    rf_server_options_init(&opt);
    opt.filter = "live"; /* the documented live default; --filter none turns it off */
    const char *source = NULL;
    int quiet = 0;
    double v;
    /* --voice-file entries, joined with commas for the options. */
    char voice_files[8192];
    size_t vf_len = 0;
    voice_files[0] = '\0';
    opt.keys = 1;
    opt.token = getenv("REFLECTA_TOKEN");
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *next = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--source") == 0 || strcmp(a, "--listen") == 0 || strcmp(a, "--token") == 0 ||
            strcmp(a, "--record") == 0 || strcmp(a, "--record-dir") == 0 ||
            strcmp(a, "--frames-out") == 0 || strcmp(a, "--window") == 0 ||
            strcmp(a, "--vmc-out") == 0 || strcmp(a, "--vmc-face") == 0 ||
            strcmp(a, "--filter") == 0 || strcmp(a, "--queue") == 0 ||
            strcmp(a, "--duration") == 0 || strcmp(a, "--frames") == 0 ||
            strcmp(a, "--idle-stop") == 0 || strcmp(a, "--timeout") == 0 ||
            strcmp(a, "--wait-clients") == 0 || strcmp(a, "--voice-file") == 0 ||
            strcmp(a, "--voice-device") == 0 || strcmp(a, "--voice-threshold") == 0 ||
            strcmp(a, "--speak-device") == 0) {
            if (!next)
                return cli_usage_error("serve", "%s needs a value", a);
            i++;
            if (strcmp(a, "--source") == 0)
                source = next;
            else if (strcmp(a, "--listen") == 0)
                opt.listen = next;
            else if (strcmp(a, "--token") == 0)
                opt.token = next;
            else if (strcmp(a, "--record") == 0)
                opt.record_path = next;
            else if (strcmp(a, "--record-dir") == 0)
                opt.record_dir = next;
            else if (strcmp(a, "--frames-out") == 0)
                opt.frames_out = next;
            else if (strcmp(a, "--window") == 0) {
                if (strcmp(next, "auto") != 0 && strcmp(next, "on") != 0 &&
                    strcmp(next, "off") != 0)
                    return cli_usage_error("serve", "--window is auto, on or off, not '%s'", next);
                opt.window = next;
            } else if (strcmp(a, "--vmc-out") == 0)
                opt.vmc_out = next;
            else if (strcmp(a, "--vmc-face") == 0) {
                rf_vmc_face face;
                if (rf_vmc_face_parse(next, &face) < 0)
                    return cli_usage_error("serve", "%s", rf_error_last()->message);
                opt.vmc_face = (int)face;
            } else if (strcmp(a, "--filter") == 0)
                opt.filter = next;
            else if (strcmp(a, "--voice-device") == 0)
                opt.voice_device = next;
            else if (strcmp(a, "--speak-device") == 0)
                opt.speak_device = next;
            else if (strcmp(a, "--voice-file") == 0) {
                int w = snprintf(voice_files + vf_len, sizeof voice_files - vf_len, "%s%s",
                                 vf_len ? "," : "", next);
                if (!*next || w < 0 || (size_t)w >= sizeof voice_files - vf_len)
                    return cli_usage_error("serve",
                                           "--voice-file needs a WAV file (%zu bytes "
                                           "of file names at most)",
                                           sizeof voice_files - 1);
                vf_len += (size_t)w;
                opt.voice = 1;
            } else if (strcmp(a, "--voice-threshold") == 0) {
                if (serve_number(next, 0, 1, &v) < 0)
                    return cli_usage_error("serve",
                                           "--voice-threshold needs a value 0..1, not "
                                           "'%s'",
                                           next);
                opt.voice_threshold = v;
            } else if (serve_number(next, 0, 1e12, &v) < 0)
                return cli_usage_error("serve", "%s needs a number, not '%s'", a, next);
            else if (strcmp(a, "--queue") == 0)
                opt.queue = (size_t)v;
            else if (strcmp(a, "--duration") == 0)
                opt.duration_s = v;
            else if (strcmp(a, "--frames") == 0)
                opt.max_frames = (uint64_t)v;
            else if (strcmp(a, "--idle-stop") == 0)
                opt.idle_stop_s = v;
            else if (strcmp(a, "--timeout") == 0)
                opt.timeout_s = v;
            else
                opt.wait_clients = (int)v;
        } else if (strcmp(a, "--overwrite") == 0) {
            opt.overwrite = 1;
        } else if (strcmp(a, "--allow-remote") == 0) {
            opt.allow_remote = 1;
        } else if (strcmp(a, "--vmc-mirror") == 0) {
            opt.vmc_mirror = 1;
        } else if (strcmp(a, "--no-foot-lock") == 0) {
            opt.vmc_no_foot_lock = 1;
        } else if (strcmp(a, "--exit-at-end") == 0) {
            opt.stop_at_end = 1;
        } else if (strcmp(a, "--no-keys") == 0) {
            opt.keys = 0;
        } else if (strcmp(a, "--voice") == 0) {
            opt.voice = 1;
        } else if (strcmp(a, "--speak") == 0) {
            opt.speak = 1;
        } else if (strcmp(a, "-v") == 0 || strcmp(a, "--verbose") == 0) {
            opt.verbose = 1;
        } else if (strcmp(a, "-q") == 0 || strcmp(a, "--quiet") == 0) {
            quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            return cli_usage_error("serve", "unknown option '%s'", a);
        } else if (!source) {
            source = a;
        } else {
            return cli_usage_error("serve", "too many arguments ('%s')", a);
        }
    }
    if (opt.speak && !opt.voice)
        return cli_usage_error("serve", "--speak answers spoken commands: it needs --voice");
    if (vf_len)
        opt.voice_files = voice_files;
    if (quiet)
        opt.log = NULL;
    if (opt.token && !*opt.token)
        opt.token = NULL;
    rf_server *s = NULL;
    if (rf_server_create(&s, source, &opt) < 0)
        return cli_fail_last();
    serve_running = s;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = serve_on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    int err = rf_server_run(s);
    serve_running = NULL;
    rf_server_free(s);
    return err < 0 ? CLI_FAIL : CLI_OK;
}
