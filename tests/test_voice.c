/*
 * test_voice.c - voice commands and visemes, end to end on synthetic speech.
 *
 * espeak-ng speaks the commands (en-us+m3, 130 words a minute: REFERENCE
 * 4), PocketSphinx must hear exactly them above the threshold, and speech
 * outside the grammar ("stop the car") must trigger nothing. The audio
 * goes in three ways: as the library synthesises it (22050 Hz, resampled
 * by the reader), through the espeak-ng and sox command lines as REFERENCE
 * 4 prescribes (when both are installed), and as one stream with noise fed
 * in 20 ms chunks. Every step is deterministic: the same audio gives the
 * same scores, whatever the decoder heard before. All 12 commands in
 * several voices are it_voice_words.sh's.
 */
#include <stdint.h>
#include <time.h>

#include "reflecta/error.h"
#include "reflecta/speech.h"
#include "reflecta/voice.h"
#include "test.h"

static rf_voice *voice;   /* one decoder for all tests (loading takes a while) */
static rf_speech *speech; /* en-us+m3 at 130 wpm */

typedef struct {
    rf_voice_event ev[16];
    int n;
} collected;

static collected stream_events;

static void collect(void *user, const rf_voice_event *ev)
{
    collected *c = user;
    if (c && c->n < 16)
        c->ev[c->n++] = *ev;
}

static int have_tool(const char *name)
{
    char cmd[256];
    snprintf(cmd, sizeof cmd, "command -v %s >/dev/null 2>&1", name);
    return system(cmd) == 0;
}

/* Recognises a file and prints what it heard; returns the accepted events. */
static size_t recognize(const char *path, rf_voice_event *first, float *best_conf)
{
    rf_voice_event_list l = {0};
    size_t accepted = 0;
    int rc = rf_voice_recognize_file(voice, path, &l);
    CHECK(rc >= 0);
    *best_conf = 0.0f;
    for (size_t i = 0; i < l.count; i++) {
        printf("    %s: %s \"%s\" confidence %.3f (score %ld, phone loop %ld)\n", path,
               l.items[i].accepted ? rf_voice_command_name(l.items[i].command) : "rejected",
               l.items[i].text, (double)l.items[i].confidence, (long)l.items[i].score,
               (long)l.items[i].phone_score);
        if (l.items[i].accepted) {
            if (accepted == 0 && first)
                *first = l.items[i];
            accepted++;
        }
        if (l.items[i].confidence > *best_conf)
            *best_conf = l.items[i].confidence;
    }
    rf_voice_event_list_dispose(&l);
    return accepted;
}

static void test_grammar_table(void)
{
    const char *g = rf_voice_grammar();
    for (int c = 1; c < RF_VOICE_COMMAND_COUNT; c++) {
        const char *t = rf_voice_command_text((rf_voice_command)c);
        char needle[64];
        CHECK(t[0] != '\0');
        snprintf(needle, sizeof needle, " %s", t);
        CHECK(strstr(g, needle) != NULL);
        CHECK(rf_voice_command_confirmation((rf_voice_command)c)[0] != '\0');
        for (int d = 1; d < c; d++)
            CHECK(strcmp(rf_voice_command_name((rf_voice_command)c),
                         rf_voice_command_name((rf_voice_command)d)) != 0);
    }
    CHECK(strcmp(rf_voice_command_name(RF_VOICE_START_RECORDING), "start_recording") == 0);
    CHECK(strcmp(rf_voice_command_text(RF_VOICE_NONE), "") == 0);
    CHECK(strcmp(rf_voice_command_text((rf_voice_command)99), "") == 0);
}

static void test_viseme_table(void)
{
    static const struct {
        const char *ph;
        int v;
    } one[] = {
        {"m", 21}, {"p", 21}, {"b", 21}, {"a", 1},  {"@", 1},   {"V", 1},   {"A:", 2},  {"0", 2},
        {"O:", 3}, {"eI", 4}, {"E", 4},  {"U", 4},  {"3:", 5},  {"i:", 6},  {"I", 6},   {"j", 6},
        {"u:", 7}, {"w", 7},  {"oU", 8}, {"aU", 9}, {"OI", 10}, {"aI", 11}, {"h", 12},  {"r", 13},
        {"l", 14}, {"s", 15}, {"z", 15}, {"S", 16}, {"tS", 16}, {"dZ", 16}, {"Z", 16},  {"T", 17},
        {"D", 17}, {"f", 18}, {"v", 18}, {"t", 19}, {"d", 19},  {"n", 19},  {"t#", 19}, {"k", 20},
        {"g", 20}, {"N", 20}, {"_", 0},  {"_:", 0}, {"_!", 0},
    };
    int out[2];
    for (size_t i = 0; i < sizeof one / sizeof one[0]; i++) {
        int k = rf_speech_phoneme_visemes(one[i].ph, out);
        CHECK(k == 1);
        if (k != 1 || out[0] != one[i].v)
            fprintf(stderr, "phoneme %s -> %d (%d visemes), expected %d\n", one[i].ph, out[0], k,
                    one[i].v);
        CHECK(k >= 1);
        CHECK(out[0] == one[i].v);
    }
    CHECK(rf_speech_phoneme_visemes("A@", out) == 2);
    CHECK(out[0] == 2);
    CHECK(out[1] == 13);
    CHECK(rf_speech_phoneme_visemes("aI@", out) == 2);
    CHECK(out[0] == 11);
    CHECK(out[1] == 5);
    CHECK(rf_speech_phoneme_visemes("@L", out) == 2);
    CHECK(out[0] == 1);
    CHECK(out[1] == 14);
    CHECK(rf_speech_phoneme_visemes(";", out) == 0);
    CHECK(rf_speech_phoneme_visemes("Q#", out) == 0);
    CHECK(rf_speech_phoneme_visemes("", out) == 0);
    CHECK(strcmp(rf_viseme_name(0), "SILENCE") == 0);
    CHECK(strcmp(rf_viseme_name(21), "P_B_M") == 0);
    CHECK(strcmp(rf_viseme_name(22), "?") == 0);
}

/* The visemes without silences, as a string of ids for messages. */
static size_t speech_ids(const rf_speech_result *r, int *ids, size_t cap, char *text,
                         size_t text_cap)
{
    size_t n = 0, at = 0;
    text[0] = '\0';
    for (size_t i = 0; i < r->viseme_count && n < cap; i++) {
        if (r->visemes[i].viseme == RF_VISEME_SILENCE)
            continue;
        ids[n++] = r->visemes[i].viseme;
        at += (size_t)snprintf(text + at, text_cap - at, "%s%d(%s)", n > 1 ? " " : "",
                               r->visemes[i].viseme, r->visemes[i].phoneme);
        if (at >= text_cap)
            at = text_cap - 1;
    }
    return n;
}

static void check_timing(const rf_speech_result *r)
{
    double end = (double)r->count / r->rate;
    CHECK(r->viseme_count > 0);
    for (size_t i = 0; i < r->viseme_count; i++) {
        CHECK(r->visemes[i].viseme >= 0);
        CHECK(r->visemes[i].viseme < RF_VISEME_COUNT);
        CHECK(r->visemes[i].duration_s >= 0.0);
        CHECK(r->visemes[i].time_s <= end + 1e-9);
        if (i > 0)
            CHECK(r->visemes[i].time_s >= r->visemes[i - 1].time_s);
    }
    const rf_viseme_event *last = &r->visemes[r->viseme_count - 1];
    CHECK_NEAR(last->time_s + last->duration_s, end, 0.002);
}

static void test_say_map(void)
{
    rf_speech_result r;
    int ids[32];
    char text[512];
    REQUIRE(rf_speech_synth(speech, "map", &r) == 0);
    CHECK(r.rate == 22050);
    CHECK(r.count > 22050 / 4);
    size_t n = speech_ids(&r, ids, 32, text, sizeof text);
    printf("    \"map\": %s\n", text);
    /* m -> 21, a -> 1 (or 2), p -> 21, in that order and nothing else. */
    CHECK(n == 3);
    CHECK(n >= 3);
    CHECK(ids[0] == 21);
    CHECK((ids[1] == 1 || ids[1] == 2));
    CHECK(ids[2] == 21);
    CHECK(r.visemes[r.viseme_count - 1].viseme == RF_VISEME_SILENCE);
    check_timing(&r);
    rf_speech_result_dispose(&r);
}

/* An ordered subsequence check: each of want[] appears after the last. */
static int in_order(const int *ids, size_t n, const int *want, size_t m)
{
    size_t j = 0;
    for (size_t i = 0; i < n && j < m; i++)
        if (ids[i] == want[j])
            j++;
    return j == m;
}

static void test_say_sentence(void)
{
    rf_speech_result r;
    int ids[128];
    char text[2048];
    REQUIRE(rf_speech_synth(speech, "the quick brown fox jumps over the lazy dog", &r) == 0);
    size_t n = speech_ids(&r, ids, 128, text, sizeof text);
    printf("    sentence: %s\n", text);
    /* th(17) .. k(20) w(7) .. k(20) b(21) r(13) aw(9) n(19) f(18) .. k s(20 15)
     * jh(16) .. m p(21 21) s(15) .. v(18) .. th(17) .. l(14) ey(4) z(15) .. d(19) .. g(20) */
    static const int want[] = {17, 20, 7,  20, 21, 13, 9,  19, 18, 20, 15,
                               16, 21, 21, 15, 18, 17, 14, 4,  15, 19, 20};
    CHECK(in_order(ids, n, want, sizeof want / sizeof want[0]));
    CHECK(n >= sizeof want / sizeof want[0]);
    check_timing(&r);
    rf_speech_result_dispose(&r);

    /* An empty text is silence, not an error. */
    CHECK(rf_speech_synth(speech, "", &r) == 0);
    rf_speech_result_dispose(&r);
}

static void test_speech_errors(void)
{
    rf_speech *s = NULL;
    rf_speech_options o;
    rf_speech_options_init(&o);
    o.voice = "no-such-voice-xyz";
    CHECK(rf_speech_create(&s, &o) == RF_ENOTFOUND);
    CHECK(s == NULL);
    rf_speech_options_init(&o);
    o.rate_wpm = 5;
    CHECK(rf_speech_create(&s, &o) == RF_ERANGE);
    /* The shared engine survives a failed create. */
    rf_speech_result r;
    CHECK(rf_speech_synth(speech, "up", &r) == 0);
    rf_speech_result_dispose(&r);
}

/* Synthesises text with the library and writes it as a 22050 Hz WAV. */
static int synth_wav(const char *text, const char *path)
{
    rf_speech_result r;
    if (rf_speech_synth(speech, text, &r) < 0)
        return -1;
    int rc = rf_speech_write_wav(&r, path);
    rf_speech_result_dispose(&r);
    return rc;
}

static void expect_command(const char *path, rf_voice_command want)
{
    rf_voice_event ev;
    float best;
    size_t n = recognize(path, &ev, &best);
    CHECK(n == 1);
    if (n >= 1) {
        CHECK(ev.command == want);
        CHECK(strcmp(ev.text, rf_voice_command_text(want)) == 0);
        CHECK(ev.confidence >= 0.5f);
        CHECK(ev.confidence <= 1.0f);
        CHECK(ev.end_s > ev.time_s);
    }
}

static void expect_nothing(const char *path)
{
    float best;
    CHECK(recognize(path, NULL, &best) == 0);
}

static void test_recognize_library_speech(void)
{
    char p[1024];
    REQUIRE(synth_wav("start recording", test_tmp_path(p, sizeof p, "lib_start.wav")) == 0);
    expect_command(p, RF_VOICE_START_RECORDING);
    REQUIRE(synth_wav("stop recording", test_tmp_path(p, sizeof p, "lib_stop.wav")) == 0);
    expect_command(p, RF_VOICE_STOP_RECORDING);
    REQUIRE(synth_wav("stop the car", test_tmp_path(p, sizeof p, "lib_car.wav")) == 0);
    expect_nothing(p);
    REQUIRE(synth_wav("start the engine", test_tmp_path(p, sizeof p, "lib_engine.wav")) == 0);
    expect_nothing(p);
}

/* Writes text as the library synthesises it, with pad seconds of digital
 * silence before and after it (what sox's pad effect adds). */
static int synth_wav_padded(const char *text, double pad, const char *path)
{
    rf_speech_result r;
    if (rf_speech_synth(speech, text, &r) < 0)
        return -1;
    size_t zeros = (size_t)(pad * r.rate);
    int16_t *buf = calloc(r.count + 2 * zeros, sizeof *buf);
    int rc = -1;
    if (buf) {
        rf_speech_result padded = r;
        memcpy(buf + zeros, r.samples, r.count * sizeof *buf);
        padded.samples = buf;
        padded.count = r.count + 2 * zeros;
        rc = rf_speech_write_wav(&padded, path);
        free(buf);
    }
    rf_speech_result_dispose(&r);
    return rc;
}

/*
 * Issue #9: "down" was heard as "up" (and rejected) once the audio had
 * digital silence around it, as REFERENCE 4's padding gives: the front end
 * turned the zeros into its log floor and the silence model took the "n".
 */
static void test_recognize_down(void)
{
    char p[1024];
    REQUIRE(synth_wav("down", test_tmp_path(p, sizeof p, "lib_down.wav")) == 0);
    expect_command(p, RF_VOICE_DOWN);
    REQUIRE(synth_wav_padded("down", 0.3, test_tmp_path(p, sizeof p, "lib_down_pad.wav")) == 0);
    expect_command(p, RF_VOICE_DOWN);
    REQUIRE(synth_wav_padded("up", 0.3, test_tmp_path(p, sizeof p, "lib_up_pad.wav")) == 0);
    expect_command(p, RF_VOICE_UP);
}

/*
 * The same audio gives the same event however often it is decoded and
 * whatever came before: PocketSphinx keeps a noise estimate from one
 * utterance to the next unless told a new stream starts.
 */
static void test_deterministic(void)
{
    char down[1024], other[1024];
    rf_voice_event_list a = {0}, b = {0}, c = {0};
    REQUIRE(synth_wav_padded("down", 0.3, test_tmp_path(down, sizeof down, "det_down.wav")) == 0);
    REQUIRE(synth_wav("hello world", test_tmp_path(other, sizeof other, "det_other.wav")) == 0);
    CHECK(rf_voice_recognize_file(voice, down, &a) >= 0);
    CHECK(rf_voice_recognize_file(voice, down, &b) >= 0);
    CHECK(rf_voice_recognize_file(voice, other, &c) >= 0);
    rf_voice_event_list_dispose(&c);
    CHECK(rf_voice_recognize_file(voice, down, &c) >= 0);
    CHECK(a.count == 1);
    CHECK(b.count == 1);
    CHECK(c.count == 1);
    if (a.count == 1 && b.count == 1 && c.count == 1) {
        printf("    \"down\" three times: score %ld/%ld/%ld, phone loop %ld/%ld/%ld\n",
               (long)a.items[0].score, (long)b.items[0].score, (long)c.items[0].score,
               (long)a.items[0].phone_score, (long)b.items[0].phone_score,
               (long)c.items[0].phone_score);
        CHECK(a.items[0].score == b.items[0].score);
        CHECK(a.items[0].score == c.items[0].score);
        CHECK(a.items[0].phone_score == b.items[0].phone_score);
        CHECK(a.items[0].phone_score == c.items[0].phone_score);
        CHECK(a.items[0].confidence == c.items[0].confidence);
    }
    rf_voice_event_list_dispose(&a);
    rf_voice_event_list_dispose(&b);
    rf_voice_event_list_dispose(&c);
}

/* REFERENCE 4: espeak-ng -v en-us+m3 -s 130, then sox to 16 kHz mono 16-bit
 * with 0.3 s of silence around it. sox dithers with a fresh random seed on
 * every run unless -R (repeatable) is given: -R keeps the test's audio, and
 * so its scores, the same from run to run. */
static int reference_wav(const char *text, const char *name, char *out, size_t cap)
{
    char raw[1024], cmd[4096];
    test_tmp_path(raw, sizeof raw, "ref_raw.wav");
    test_tmp_path(out, cap, name);
    snprintf(cmd, sizeof cmd,
             "espeak-ng -v en-us+m3 -s 130 -w '%s' '%s' && "
             "sox -R '%s' -r 16000 -c 1 -b 16 '%s' pad 0.3 0.3",
             raw, text, raw, out);
    return system(cmd) == 0 ? 0 : -1;
}

static void test_recognize_reference_pipeline(void)
{
    char p[1024];
    if (!have_tool("espeak-ng") || !have_tool("sox")) {
        printf("    note: espeak-ng or sox missing; the command-line pipeline is not tested\n");
        return;
    }
    REQUIRE(reference_wav("start recording", "ref_start.wav", p, sizeof p) == 0);
    expect_command(p, RF_VOICE_START_RECORDING);
    REQUIRE(reference_wav("stop recording", "ref_stop.wav", p, sizeof p) == 0);
    expect_command(p, RF_VOICE_STOP_RECORDING);
    REQUIRE(reference_wav("stop the car", "ref_car.wav", p, sizeof p) == 0);
    expect_nothing(p);
}

/* Deterministic low noise (about -60 dBFS), so the endpointer has a floor. */
static uint32_t noise_state = 12345u;

static int16_t noise(void)
{
    noise_state = noise_state * 1664525u + 1013904223u;
    return (int16_t)((int)(noise_state >> 24) % 61 - 30);
}

static int append(int16_t **buf, size_t *n, size_t *cap, const int16_t *src, size_t count)
{
    if (*n + count > *cap) {
        size_t c = (*n + count) * 2;
        int16_t *b = realloc(*buf, c * sizeof *b);
        if (!b)
            return -1;
        *buf = b;
        *cap = c;
    }
    for (size_t i = 0; i < count; i++)
        (*buf)[*n + i] = (int16_t)((src ? src[i] : 0) + noise());
    *n += count;
    return 0;
}

/* One stream: silence, "start recording", "stop the car", "stop recording",
 * with noise throughout, fed in 20 ms chunks as a capture thread would. */
static void test_stream(void)
{
    const char *texts[] = {"start recording", "stop the car", "stop recording"};
    int16_t *buf = NULL;
    size_t n = 0, cap = 0;
    double starts[3];
    char p[1024];
    REQUIRE(append(&buf, &n, &cap, NULL, RF_VOICE_RATE / 2) == 0);
    for (int i = 0; i < 3; i++) {
        rf_voice_audio a = {0};
        REQUIRE(synth_wav(texts[i], test_tmp_path(p, sizeof p, "stream_part.wav")) == 0);
        REQUIRE(rf_voice_audio_read_file(&a, p) == 0);
        starts[i] = (double)n / RF_VOICE_RATE;
        int ok = append(&buf, &n, &cap, a.samples, a.count) == 0 &&
                 append(&buf, &n, &cap, NULL, RF_VOICE_RATE) == 0;
        rf_voice_audio_dispose(&a);
        REQUIRE(ok);
    }

    rf_voice_options o;
    rf_voice *v = NULL;
    rf_voice_options_init(&o);
    o.callback = collect;
    o.user = &stream_events;
    REQUIRE(rf_voice_create(&v, &o) == 0);
    int events = 0;
    for (size_t at = 0; at < n; at += 320) {
        int rc = rf_voice_feed(v, buf + at, n - at < 320 ? n - at : 320);
        CHECK(rc >= 0);
        events += rc > 0 ? rc : 0;
    }
    int rc = rf_voice_flush(v);
    CHECK(rc >= 0);
    events += rc > 0 ? rc : 0;
    rf_voice_free(v);
    free(buf);

    for (int i = 0; i < stream_events.n; i++)
        printf("    stream %.2f-%.2f s: %s \"%s\" %.3f\n", stream_events.ev[i].time_s,
               stream_events.ev[i].end_s, rf_voice_command_name(stream_events.ev[i].command),
               stream_events.ev[i].text, (double)stream_events.ev[i].confidence);
    CHECK(events == 2);
    REQUIRE(stream_events.n == 2);
    CHECK(stream_events.ev[0].command == RF_VOICE_START_RECORDING);
    CHECK(stream_events.ev[1].command == RF_VOICE_STOP_RECORDING);
    /* Times on the stream's clock: each utterance starts within 0.3 s of
     * where its audio was put (the audio has its own leading silence). */
    CHECK(fabs(stream_events.ev[0].time_s - starts[0]) < 0.3);
    CHECK(fabs(stream_events.ev[1].time_s - starts[2]) < 0.3);
    CHECK(stream_events.ev[0].end_s < stream_events.ev[1].time_s);
}

/* A stereo 32-bit float WAV at 22050 Hz: mixed down and resampled. */
static void test_wav_layouts(void)
{
    rf_speech_result r;
    char p[1024];
    REQUIRE(rf_speech_synth(speech, "stop recording", &r) == 0);
    FILE *f = fopen(test_tmp_path(p, sizeof p, "stereo_float.wav"), "wb");
    REQUIRE(f);
    uint32_t data = (uint32_t)(r.count * 8), u32;
    uint16_t u16;
    fwrite("RIFF", 1, 4, f);
    u32 = 36 + data;
    fwrite(&u32, 4, 1, f);
    fwrite("WAVEfmt ", 1, 8, f);
    u32 = 16;
    fwrite(&u32, 4, 1, f);
    u16 = 3; /* IEEE float */
    fwrite(&u16, 2, 1, f);
    u16 = 2;
    fwrite(&u16, 2, 1, f);
    u32 = r.rate;
    fwrite(&u32, 4, 1, f);
    u32 = r.rate * 8;
    fwrite(&u32, 4, 1, f);
    u16 = 8;
    fwrite(&u16, 2, 1, f);
    u16 = 32;
    fwrite(&u16, 2, 1, f);
    fwrite("data", 1, 4, f);
    fwrite(&data, 4, 1, f);
    for (size_t i = 0; i < r.count; i++) {
        float s = (float)r.samples[i] / 32768.0f;
        fwrite(&s, 4, 1, f);
        fwrite(&s, 4, 1, f);
    }
    fclose(f);
    rf_speech_result_dispose(&r);
    expect_command(p, RF_VOICE_STOP_RECORDING);
}

static void test_wav_errors(void)
{
    char p[1024];
    rf_voice_event_list l = {0};
    rf_voice_audio a = {0};
    FILE *f = fopen(test_tmp_path(p, sizeof p, "not.wav"), "wb");
    REQUIRE(f);
    fputs("this is not audio", f);
    fclose(f);
    CHECK(rf_voice_recognize_file(voice, p, &l) == RF_EFORMAT);
    CHECK(strstr(rf_error_last()->message, "RIFF") != NULL);
    CHECK(strstr(rf_error_last()->where, "not.wav") != NULL);

    /* A compressed format (mu-law, 7) is refused with a hint. */
    static const unsigned char mulaw[] = {
        'R', 'I', 'F', 'F', 40,  0,   0,   0,   'W',  'A',  'V', 'E', 'f',  'm',  't', ' ',
        16,  0,   0,   0,   7,   0,   1,   0,   0x40, 0x1f, 0,   0,   0x40, 0x1f, 0,   0,
        1,   0,   8,   0,   'd', 'a', 't', 'a', 4,    0,    0,   0,   1,    2,    3,   4,
    };
    f = fopen(test_tmp_path(p, sizeof p, "mulaw.wav"), "wb");
    REQUIRE(f);
    fwrite(mulaw, 1, sizeof mulaw, f);
    fclose(f);
    CHECK(rf_voice_audio_read_file(&a, p) == RF_EUNSUP);
    CHECK(strstr(rf_error_last()->message, "0x0007") != NULL);

    /* A header cut short, and a chunk claiming more than the file has. */
    f = fopen(test_tmp_path(p, sizeof p, "short.wav"), "wb");
    REQUIRE(f);
    fwrite(mulaw, 1, 30, f);
    fclose(f);
    CHECK(rf_voice_audio_read_file(&a, p) < 0);

    CHECK(rf_voice_recognize_file(voice, "/nonexistent/cmd.wav", &l) == RF_ENOTFOUND);
    CHECK(l.count == 0);
}

static void test_listen_file(void)
{
    char p[1024];
    collected c = {.n = 0};
    rf_voice_options o;
    rf_voice *v = NULL;
    REQUIRE(synth_wav("start recording", test_tmp_path(p, sizeof p, "listen.wav")) == 0);
    rf_voice_options_init(&o);
    o.callback = collect;
    o.user = &c;
    REQUIRE(rf_voice_create(&v, &o) == 0);
    CHECK(rf_voice_listen_start(v, p) == 0);
    CHECK(rf_voice_listen_start(v, p) == RF_EINVAL); /* one thread at a time */
    for (int i = 0; i < 400 && rf_voice_listening(v); i++) {
        struct timespec nap = {0, 10000000L};
        nanosleep(&nap, NULL);
    }
    CHECK(!rf_voice_listening(v));
    CHECK(rf_voice_listen_stop(v) == 0);
    CHECK(c.n == 1);
    CHECK(c.ev[0].command == RF_VOICE_START_RECORDING);
    if (!rf_voice_mic_available())
        CHECK(rf_voice_listen_start(v, "mic") == RF_EUNSUP);
    else
        CHECK(rf_voice_listen_start(v, "alsa:no-such-device-reflecta") == RF_EIO);
    CHECK(rf_voice_listen_start(v, "/nonexistent/cmd.wav") == RF_ENOTFOUND);
    CHECK(!rf_voice_listening(v));
    rf_voice_free(v);
}

static void test_options(void)
{
    rf_voice *v = NULL;
    rf_voice_options o;
    rf_voice_options_init(&o);
    o.threshold = 1.5f;
    CHECK(rf_voice_create(&v, &o) == RF_ERANGE);
    rf_voice_options_init(&o);
    o.hmm = "/nonexistent/model";
    CHECK(rf_voice_create(&v, &o) == RF_ENOTFOUND);
    CHECK(strstr(rf_error_last()->message, "pocketsphinx-en-us") != NULL);
    CHECK(v == NULL);
}

/* After the last rf_speech is freed, a new one still speaks. */
static void test_speech_restart(void)
{
    for (int i = 0; i < 2; i++) {
        rf_speech *s = NULL;
        rf_speech_result r;
        REQUIRE(rf_speech_create(&s, NULL) == 0);
        CHECK(rf_speech_synth(s, "body", &r) == 0);
        CHECK(r.viseme_count > 2);
        CHECK(r.visemes[0].viseme == RF_VISEME_P_B_M);
        rf_speech_result_dispose(&r);
        rf_speech_free(s);
    }
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    rf_voice_options vo;
    rf_speech_options so;
    rf_voice_options_init(&vo);
    vo.report_rejected = 1; /* so the log shows what was rejected, and why */
    rf_speech_options_init(&so);
    if (rf_voice_create(&voice, &vo) < 0) {
        char buf[1024];
        fprintf(stderr, "%s\n", rf_error_format(buf, sizeof buf));
        TEST_SKIP("no PocketSphinx model (install pocketsphinx-en-us)");
    }
    if (rf_speech_create(&speech, &so) < 0) {
        rf_voice_free(voice);
        TEST_SKIP("espeak-ng cannot start (install espeak-ng-data)");
    }
    RUN(test_grammar_table);
    RUN(test_viseme_table);
    RUN(test_say_map);
    RUN(test_say_sentence);
    RUN(test_speech_errors);
    RUN(test_recognize_library_speech);
    RUN(test_recognize_down);
    RUN(test_deterministic);
    RUN(test_recognize_reference_pipeline);
    RUN(test_stream);
    RUN(test_wav_layouts);
    RUN(test_wav_errors);
    RUN(test_listen_file);
    RUN(test_options);
    rf_speech_free(speech);
    rf_voice_free(voice);
    RUN(test_speech_restart);
    return TEST_EXIT();
}
