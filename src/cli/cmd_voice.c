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
#include "opt.h"
#include "reflecta/error.h"
#include "reflecta/speech.h"
#include "reflecta/voice.h"

/* ---- voice-test ---- */

enum {
    OPT_VOICE_FILE = 1,
    OPT_DEVICE,
    OPT_SECONDS,
    OPT_THRESHOLD,
    OPT_ALL,
    OPT_JSON,
    OPT_GRAMMAR,
    OPT_HMM,
    OPT_DICT,
    OPT_VERBOSE
};

static const cli_opt voice_test_opts[] = {
    CLI_OPT_TEXT("options:\n"),
    {"--voice-file", 0, OPT_VOICE_FILE, "FILE", "decode FILE instead of the microphone",
     "a WAV file", 0},
    {"--device", 0, OPT_DEVICE, "NAME", "ALSA capture device (default: default)",
     "an ALSA device name", 0},
    {"--seconds", 0, OPT_SECONDS, "N", "stop listening to the microphone after N seconds",
     "a duration 0.1..86400", 0},
    {"--threshold", 0, OPT_THRESHOLD, "X",
     "minimum confidence 0..1 (default 0.5: the command may\n"
     "explain the audio at most 4 nats a frame worse than\n"
     "free phones do; raise it for fewer false commands)",
     "a value 0..1", 0},
    {"--all", 0, OPT_ALL, NULL, "also print rejected utterances", NULL, 0},
    {"--json", 0, OPT_JSON, NULL, "one JSON object a line", NULL, 0},
    {"--grammar", 0, OPT_GRAMMAR, NULL, "print the JSGF grammar and exit", NULL, 0},
    {"--hmm", 0, OPT_HMM, "DIR", "acoustic model (default below)", "a model directory", 0},
    {"--dict", 0, OPT_DICT, "FILE", "dictionary (default below)", "a dictionary file", 0},
    {"--verbose", 0, OPT_VERBOSE, NULL, "PocketSphinx's log on stderr", NULL, 0},
    CLI_OPT_HELP,
    CLI_OPT_END};

void cmd_voice_test_help(void)
{
    printf("usage: reflecta voice-test [--voice-file FILE] [options]\n\n"
           "Listens to a WAV file (any rate and channel count; resampled to 16 kHz mono) or,\n"
           "without --voice-file, to the default microphone (ALSA), and prints one line per\n"
           "command heard: start and end time, command, the words, the confidence.\n"
           "Commands: start recording, stop recording, mark, cancel take, body, face,\n"
           "forward, backward, up, down, left, right. Other speech is rejected.\n\n");
    cli_opts_help(voice_test_opts);
    printf("\nThe default model: %s\n"
           "the default dictionary: %s\n"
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
    int json = 0, all = 0, grammar = 0;
    rf_voice_options opt;
    rf_voice_options_init(&opt);
    cli_args p;
    cli_args_init(&p, "voice-test", voice_test_opts, argc, argv);
    for (int id; (id = cli_args_next(&p)) != CLI_END;) {
        const char *v = p.value;
        switch (id) {
        case CLI_BAD:
            return CLI_USAGE;
        case CLI_OPERAND:
            return cli_usage_error("voice-test", "unexpected argument '%s' (--voice-file FILE?)",
                                   v);
        case OPT_VOICE_FILE:
            file = v;
            break;
        case OPT_DEVICE:
            device = v;
            break;
        case OPT_SECONDS:
            if (parse_double(v, 0.1, 86400.0, &seconds) < 0)
                return cli_usage_error("voice-test", "--seconds needs %s", p.opt->need);
            break;
        case OPT_THRESHOLD:
            if (parse_double(v, 0.0, 1.0, &threshold) < 0)
                return cli_usage_error("voice-test", "--threshold needs %s", p.opt->need);
            break;
        case OPT_HMM:
            opt.hmm = v;
            break;
        case OPT_DICT:
            opt.dict = v;
            break;
        case OPT_ALL:
            all = 1;
            break;
        case OPT_JSON:
            json = 1;
            break;
        case OPT_VERBOSE:
            opt.verbose = 1;
            break;
        case OPT_GRAMMAR:
            grammar = 1; /* after every argument is checked */
            break;
        }
    }
    if (grammar) {
        fputs(rf_voice_grammar(), stdout);
        return CLI_OK;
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

enum { OPT_WAV = 1, OPT_PLAY, OPT_VOICE, OPT_RATE, OPT_PITCH, OPT_SAY_JSON };

static const cli_opt say_opts[] = {
    CLI_OPT_TEXT("options:\n"),
    {"--wav", 0, OPT_WAV, "FILE", "write the audio (16-bit mono, 22050 Hz) to FILE", "a file name",
     0},
    {"--play", 0, OPT_PLAY, NULL, "play it on the default audio output (ALSA)", NULL, 0},
    {"--voice", 0, OPT_VOICE, "NAME", "espeak-ng voice (default en-us+m3)",
     "an espeak-ng voice name", 0},
    {"--rate", 0, OPT_RATE, "WPM", "words a minute, 80..450 (default 130)",
     "80..450 words a minute", 0},
    {"--pitch", 0, OPT_PITCH, "P", "0..100 (default 50)", "0..100", 0},
    {"--json", 0, OPT_SAY_JSON, NULL, "the visemes as one JSON array", NULL, 0},
    CLI_OPT_HELP,
    CLI_OPT_TEXT("  --                  the rest is TEXT, even when it starts with '-'\n"),
    CLI_OPT_END};

void cmd_say_help(void)
{
    printf("usage: reflecta say [options] TEXT...\n\n"
           "Synthesises TEXT with espeak-ng and prints its viseme sequence: start time,\n"
           "duration, SAPI viseme id (0 silence ... 21 p/b/m), name, and the espeak-ng\n"
           "phoneme it came from. The avatar's mouth follows these ids.\n\n");
    cli_opts_help(say_opts);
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
    cli_args p;
    cli_args_init(&p, "say", say_opts, argc, argv);
    for (int id; (id = cli_args_next(&p)) != CLI_END;) {
        const char *v = p.value;
        switch (id) {
        case CLI_BAD:
            return CLI_USAGE;
        case CLI_OPERAND:
            len += (size_t)snprintf(text + len, sizeof text - len, "%s%s", len ? " " : "", v);
            break;
        case OPT_WAV:
            wav = v;
            break;
        case OPT_VOICE:
            opt.voice = v;
            break;
        case OPT_RATE:
            if (parse_double(v, 80, 450, &d) < 0)
                return cli_usage_error("say", "--rate needs %s", p.opt->need);
            opt.rate_wpm = (int)lround(d);
            break;
        case OPT_PITCH:
            if (parse_double(v, 0, 100, &d) < 0)
                return cli_usage_error("say", "--pitch needs %s", p.opt->need);
            opt.pitch = (int)lround(d);
            break;
        case OPT_PLAY:
            opt.play = 1;
            break;
        case OPT_SAY_JSON:
            json = 1;
            break;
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
