/*
 * cmd_voice.c - `reflecta voice-test`: what the recogniser hears, and
 * `reflecta say TEXT`: the visemes (and audio) of a spoken sentence.
 */
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli.h"
#include "reflecta/error.h"
#include "reflecta/speech.h"
#include "reflecta/voice.h"

/* ---- voice-test ---- */

void cmd_voice_test_help(void)
{
    printf("usage: reflecta voice-test [--voice-file FILE] [options]\n\n"
           "Listens to a WAV file (any rate and channel count; resampled to 16 kHz mono) or,\n"
           "without --voice-file, to the default microphone (ALSA), and prints one line per\n"
           "command heard: start and end time, command, the words, the confidence.\n"
           "Commands: start recording, stop recording, mark, cancel take, body, face,\n"
           "forward, backward, up, down, left, right. Other speech is rejected.\n\n"
           "options:\n"
           "  --voice-file FILE  decode FILE instead of the microphone\n"
           "  --device NAME      ALSA capture device (default: default)\n"
           "  --seconds N        stop listening to the microphone after N seconds\n"
           "  --threshold X      minimum confidence 0..1 (default 0.5: the command may\n"
           "                     explain the audio at most 4 nats a frame worse than\n"
           "                     free phones do; raise it for fewer false commands)\n"
           "  --all              also print rejected utterances\n"
           "  --json             one JSON object a line\n"
           "  --grammar          print the JSGF grammar and exit\n"
           "  --hmm DIR          acoustic model (default %s)\n"
           "  --dict FILE        dictionary (default %s)\n"
           "  --verbose          PocketSphinx's log on stderr\n"
           "  -h, --help         this help\n"
           "exit status: 0 when the audio was decoded (whether or not a command was heard)\n",
           rf_voice_default_hmm(), rf_voice_default_dict());
}

typedef struct {
    int json;
    int commands;
    int utterances;
} voice_print_state;

static void voice_print(void *user, const rf_voice_event *ev)
{
    voice_print_state *st = user;
    st->utterances++;
    if (ev->accepted)
        st->commands++;
    if (st->json) {
        printf("{\"time_s\":%.3f,\"end_s\":%.3f,\"command\":\"%s\",\"text\":\"%s\","
               "\"confidence\":%.4f,\"accepted\":%s,\"score\":%ld,\"phone_score\":%ld}\n",
               ev->time_s, ev->end_s, rf_voice_command_name(ev->command), ev->text,
               (double)ev->confidence, ev->accepted ? "true" : "false", (long)ev->score,
               (long)ev->phone_score);
    } else {
        char words[80];
        snprintf(words, sizeof words, "\"%s\"", ev->text);
        printf("%7.2f-%7.2f s  %-16s %-18s confidence %.2f  (score %ld, phone loop %ld)\n",
               ev->time_s, ev->end_s,
               ev->accepted ? rf_voice_command_name(ev->command) : "(rejected)", words,
               (double)ev->confidence, (long)ev->score, (long)ev->phone_score);
    }
    fflush(stdout);
}

static volatile sig_atomic_t voice_interrupted;

static void voice_on_signal(int sig)
{
    (void)sig;
    voice_interrupted = 1;
}

static int voice_listen_mic(rf_voice *v, const char *device, double seconds)
{
    char src[256];
    snprintf(src, sizeof src, "alsa:%s", device ? device : "default");
    if (rf_voice_listen_start(v, src) < 0)
        return cli_fail_last();
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = voice_on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    fprintf(stderr, "voice-test: listening on %s; Ctrl-C to stop\n", src + 5);
    struct timespec t0, now, nap = {0, 50000000L};
    clock_gettime(CLOCK_MONOTONIC, &t0);
    while (!voice_interrupted && rf_voice_listening(v)) {
        nanosleep(&nap, NULL);
        clock_gettime(CLOCK_MONOTONIC, &now);
        double el = (double)(now.tv_sec - t0.tv_sec) + (double)(now.tv_nsec - t0.tv_nsec) / 1e9;
        if (seconds > 0 && el >= seconds)
            break;
    }
    if (rf_voice_listen_stop(v) < 0)
        return cli_fail_last();
    return CLI_OK;
}

static int parse_double(const char *s, double lo, double hi, double *out)
{
    char *end;
    double d = strtod(s, &end);
    if (end == s || *end || !(d >= lo && d <= hi))
        return -1;
    *out = d;
    return 0;
}

int cmd_voice_test(int argc, char **argv)
{
    const char *file = NULL, *device = NULL;
    double seconds = 0, threshold = 0.5;
    int json = 0, all = 0;
    rf_voice_options opt;
    rf_voice_options_init(&opt);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--voice-file") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("voice-test", "--voice-file needs a WAV file");
            file = argv[++i];
        } else if (strcmp(a, "--device") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("voice-test", "--device needs an ALSA device name");
            device = argv[++i];
        } else if (strcmp(a, "--seconds") == 0) {
            if (i + 1 >= argc || parse_double(argv[++i], 0.1, 86400.0, &seconds) < 0)
                return cli_usage_error("voice-test", "--seconds needs a duration 0.1..86400");
        } else if (strcmp(a, "--threshold") == 0) {
            if (i + 1 >= argc || parse_double(argv[++i], 0.0, 1.0, &threshold) < 0)
                return cli_usage_error("voice-test", "--threshold needs a value 0..1");
        } else if (strcmp(a, "--hmm") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("voice-test", "--hmm needs a model directory");
            opt.hmm = argv[++i];
        } else if (strcmp(a, "--dict") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("voice-test", "--dict needs a dictionary file");
            opt.dict = argv[++i];
        } else if (strcmp(a, "--all") == 0) {
            all = 1;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (strcmp(a, "--verbose") == 0) {
            opt.verbose = 1;
        } else if (strcmp(a, "--grammar") == 0) {
            fputs(rf_voice_grammar(), stdout);
            return CLI_OK;
        } else {
            return cli_usage_error("voice-test", "unknown option '%s'", a);
        }
    }
    if (!file && !rf_voice_mic_available()) {
        fprintf(stderr, "reflecta voice-test: microphone capture unavailable: this build has "
                        "no ALSA (install libasound2-dev and rebuild); use --voice-file FILE\n");
        return CLI_FAIL;
    }

    voice_print_state st = {json, 0, 0};
    opt.threshold = (float)threshold;
    opt.report_rejected = all;
    opt.callback = voice_print;
    opt.user = &st;
    rf_voice *v = NULL;
    if (rf_voice_create(&v, &opt) < 0)
        return cli_fail_last();
    int rc = CLI_OK;
    if (file) {
        rf_voice_event_list events = {0};
        if (rf_voice_recognize_file(v, file, &events) < 0)
            rc = cli_fail_last();
        rf_voice_event_list_dispose(&events);
    } else {
        rc = voice_listen_mic(v, device, seconds);
    }
    rf_voice_free(v);
    if (rc == CLI_OK)
        fprintf(stderr, "voice-test: %d command%s heard%s\n", st.commands,
                st.commands == 1 ? "" : "s", all ? "" : " (--all also shows what was rejected)");
    return rc;
}

/* ---- say ---- */

void cmd_say_help(void)
{
    printf("usage: reflecta say [options] TEXT...\n\n"
           "Synthesises TEXT with espeak-ng and prints its viseme sequence: start time,\n"
           "duration, SAPI viseme id (0 silence ... 21 p/b/m), name, and the espeak-ng\n"
           "phoneme it came from. The avatar's mouth follows these ids.\n\n"
           "options:\n"
           "  --wav FILE     write the audio (16-bit mono, 22050 Hz) to FILE\n"
           "  --play         play it on the default audio output (ALSA)\n"
           "  --voice NAME   espeak-ng voice (default en-us+m3)\n"
           "  --rate WPM     words a minute, 80..450 (default 130)\n"
           "  --pitch P      0..100 (default 50)\n"
           "  --json         the visemes as one JSON array\n"
           "  -h, --help     this help\n");
}

int cmd_say(int argc, char **argv)
{
    const char *wav = NULL;
    int json = 0;
    double d;
    char text[4096];
    size_t len = 0;
    rf_speech_options opt;
    rf_speech_options_init(&opt);
    text[0] = '\0';
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--") == 0) {
            for (i++; i < argc; i++)
                len += (size_t)snprintf(text + len, sizeof text - len, "%s%s", len ? " " : "",
                                        argv[i]);
            break;
        } else if (strcmp(a, "--wav") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("say", "--wav needs a file name");
            wav = argv[++i];
        } else if (strcmp(a, "--voice") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("say", "--voice needs an espeak-ng voice name");
            opt.voice = argv[++i];
        } else if (strcmp(a, "--rate") == 0) {
            if (i + 1 >= argc || parse_double(argv[++i], 80, 450, &d) < 0)
                return cli_usage_error("say", "--rate needs 80..450 words a minute");
            opt.rate_wpm = (int)lround(d);
        } else if (strcmp(a, "--pitch") == 0) {
            if (i + 1 >= argc || parse_double(argv[++i], 0, 100, &d) < 0)
                return cli_usage_error("say", "--pitch needs 0..100");
            opt.pitch = (int)lround(d);
        } else if (strcmp(a, "--play") == 0) {
            opt.play = 1;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (a[0] == '-' && a[1]) {
            return cli_usage_error("say", "unknown option '%s'", a);
        } else {
            len += (size_t)snprintf(text + len, sizeof text - len, "%s%s", len ? " " : "", a);
        }
        if (len >= sizeof text)
            return cli_usage_error("say", "text longer than %zu bytes", sizeof text - 1);
    }
    if (!text[0])
        return cli_usage_error("say", "nothing to say");

    rf_speech *s = NULL;
    rf_speech_result r;
    if (rf_speech_create(&s, &opt) < 0)
        return cli_fail_last();
    int rc = CLI_OK;
    if (rf_speech_say(s, text, &r) < 0) {
        rc = cli_fail_last();
        goto done;
    }
    if (json) {
        printf("[");
        for (size_t i = 0; i < r.viseme_count; i++)
            printf("%s{\"time_s\":%.3f,\"duration_s\":%.3f,\"viseme\":%d,\"phoneme\":\"%s\"}",
                   i ? "," : "", r.visemes[i].time_s, r.visemes[i].duration_s, r.visemes[i].viseme,
                   r.visemes[i].phoneme);
        printf("]\n");
    } else {
        printf("# time_s  dur_s  viseme  name          phoneme\n");
        for (size_t i = 0; i < r.viseme_count; i++)
            printf("%8.3f %6.3f  %6d  %-12s  %s\n", r.visemes[i].time_s, r.visemes[i].duration_s,
                   r.visemes[i].viseme, rf_viseme_name(r.visemes[i].viseme), r.visemes[i].phoneme);
        printf("visemes:");
        for (size_t i = 0; i < r.viseme_count; i++)
            printf(" %d", r.visemes[i].viseme);
        printf("\n");
    }
    if (wav && rf_speech_write_wav(&r, wav) < 0)
        rc = cli_fail_last();
    else
        fprintf(stderr, "say: %.2f s of audio at %u Hz, %zu visemes%s%s\n",
                r.rate ? (double)r.count / r.rate : 0.0, r.rate, r.viseme_count,
                wav ? ", wrote " : "", wav ? wav : "");
    rf_speech_result_dispose(&r);
done:
    rf_speech_free(s);
    return rc;
}
