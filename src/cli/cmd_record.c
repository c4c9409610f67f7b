/*
 * cmd_record.c - `reflecta record --source SPEC -o FILE`: the headless
 * form of serve --record: no clients unless asked, no keys, no window,
 * stop at a duration, a frame count, silence, or the end of a replay.
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "reflecta/error.h"
#include "reflecta/server.h"
#include "reflecta/vmc_out.h"

static rf_server *record_running;

static void record_on_signal(int sig)
{
    (void)sig;
    if (record_running)
        rf_server_stop(record_running);
}

void cmd_record_help(void)
{
    printf("usage: reflecta record --source SPEC -o FILE [options]\n\n"
           "Records a live source to a take until a stop condition or Ctrl-C. A .mocap\n"
           "take is written in place and crash-safe: every complete frame stays readable\n"
           "if the process dies. Sources as for 'reflecta serve' (synthetic, replay:FILE,\n"
           "kinect-osc:PORT, vmc:PORT).\n\n"
           "options:\n"
           "  --source SPEC       the source (default synthetic)\n"
           "  -o, --output FILE   the take (.mocap; .csv and .json work too); an existing\n"
           "                      file is refused\n"
           "  --overwrite         replace an existing FILE\n"
           "  --duration S        stop after S seconds of source time\n"
           "  --frames N          stop after N frames\n"
           "  --idle-stop S       stop when the source has been silent S seconds\n"
           "  --timeout S         stop after S seconds of wall-clock time\n"
           "  --filter SPEC       filter chain for clients and VMC while recording (the take\n"
           "                      keeps the source's frames; smooth it at export)\n"
           "  --listen ADDR       also serve clients on ADDR (default: none)\n"
           "  --vmc-out HOST:PORT also send VMC bundles\n"
           "  --vmc-face SET      their blend names: vrm, arkit or both (default)\n"
           "  -q, --quiet         no log\n"
           "  -h, --help          this help\n");
}

static int record_number(const char *s, double *out)
{
    char *end;
    double v = strtod(s, &end);
    if (!*s || *end || !(v >= 0 && v <= 1e12))
        return -1;
    *out = v;
    return 0;
}

int cmd_record(int argc, char **argv)
{
    rf_server_options opt;
    rf_server_options_init(&opt);
    const char *source = NULL;
    double v;
    opt.listen = "none";
    opt.window = "off"; /* headless: no window even with a display */
    opt.stop_at_end = 1;
    opt.require_source = 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *next = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-q") == 0 || strcmp(a, "--quiet") == 0) {
            opt.log = NULL;
            continue;
        }
        if (strcmp(a, "--overwrite") == 0) {
            opt.overwrite = 1;
            continue;
        }
        if (a[0] != '-') {
            if (source)
                return cli_usage_error("record", "too many arguments ('%s')", a);
            source = a;
            continue;
        }
        if (!next)
            return cli_usage_error("record", "unknown option or missing value: '%s'", a);
        i++;
        if (strcmp(a, "--source") == 0)
            source = next;
        else if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0)
            opt.record_path = next;
        else if (strcmp(a, "--filter") == 0)
            opt.filter = next;
        else if (strcmp(a, "--listen") == 0)
            opt.listen = next;
        else if (strcmp(a, "--vmc-out") == 0)
            opt.vmc_out = next;
        else if (strcmp(a, "--vmc-face") == 0) {
            rf_vmc_face face;
            if (rf_vmc_face_parse(next, &face) < 0)
                return cli_usage_error("record", "%s", rf_error_last()->message);
            opt.vmc_face = (int)face;
        } else if (strcmp(a, "--duration") == 0 || strcmp(a, "--frames") == 0 ||
                   strcmp(a, "--idle-stop") == 0 || strcmp(a, "--timeout") == 0) {
            if (record_number(next, &v) < 0)
                return cli_usage_error("record", "%s needs a number, not '%s'", a, next);
            if (strcmp(a, "--duration") == 0)
                opt.duration_s = v;
            else if (strcmp(a, "--frames") == 0)
                opt.max_frames = (uint64_t)v;
            else if (strcmp(a, "--idle-stop") == 0)
                opt.idle_stop_s = v;
            else
                opt.timeout_s = v;
        } else {
            return cli_usage_error("record", "unknown option '%s'", a);
        }
    }
    if (!opt.record_path)
        return cli_usage_error("record", "needs -o FILE");
    if (opt.duration_s <= 0 && !opt.max_frames && opt.idle_stop_s <= 0 && opt.timeout_s <= 0 &&
        (!source || strncmp(source, "replay:", 7) != 0) && opt.log)
        fprintf(stderr, "record: no stop condition; Ctrl-C ends the take\n");
    rf_server *s = NULL;
    if (rf_server_create(&s, source, &opt) < 0)
        return cli_fail_last();
    record_running = s;
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = record_on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    int err = rf_server_run(s);
    rf_server_stats st;
    rf_server_stats_get(s, &st);
    record_running = NULL;
    rf_server_free(s);
    if (err < 0)
        return CLI_FAIL;
    if (st.recordings == 0) {
        fprintf(stderr, "reflecta record: nothing recorded (the source gave no frame)\n");
        return CLI_FAIL;
    }
    return CLI_OK;
}
