/*
 * speech.c - espeak-ng synthesis to a buffer, its phoneme events turned
 * into SAPI visemes, WAV output and optional ALSA playback.
 *
 * espeak-ng runs in synchronous mode with a synth callback: the audio and
 * the events of a message arrive in chunks on the calling thread, the
 * events carrying each phoneme's mnemonic and its start in milliseconds of
 * that audio. The engine is global, so one lock guards it. It is started
 * once and never terminated: espeak-ng 1.51 restarted after
 * espeak_Terminate comes back in asynchronous mode and espeak_Synchronize
 * then waits forever.
 */
#include "reflecta/speech.h"

#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include <espeak-ng/speak_lib.h>

#ifdef RF_HAVE_ALSA
#include <alsa/asoundlib.h>
#endif

#include "reflecta/error.h"
#include "reflecta/sys/error.h"
#include "wav.h"

/* ---- the phoneme -> viseme table ----
 *
 * espeak-ng's English phoneme mnemonics (as its en-us voice emits them
 * over the whole CMU dictionary) mapped to the SAPI visemes:
 *   0 silence        1 ae ax ah   2 aa       3 ao      4 ey eh uh
 *   5 er             6 y iy ih ix 7 w uw     8 ow      9 aw
 *   10 oy            11 ay        12 h       13 r      14 l
 *   15 s z           16 sh ch jh zh          17 th dh  18 f v
 *   19 d t n         20 k g ng    21 p b m
 * Choices the list leaves open: en-us "0" (lot) and "A:" are unrounded
 * [ɑ], so 2; "aa" (bath) is [æ] in en-us, so 1; "U" [ʊ] is SAPI's uh, so
 * 4; the flap "t#" and the glottal stop "?" (both stand in for /t/) are 19;
 * "x" [x] is 20. R-coloured vowels are the vowel then 13 (or 5 after a
 * diphthong: "aI@" fire), syllabic "@L" is 1 then 14. Pauses ("_", "_:")
 * are 0. ";" (palatalised) is a modifier, not a sound: no viseme.
 */
typedef struct {
    const char *ph;
    signed char v1, v2; /* v2 < 0: one viseme */
} speech_map;

static const speech_map speech_table[] = {
    /* vowels */
    {"a", 1, -1},
    {"a#", 1, -1},
    {"aa", 1, -1},
    {"@", 1, -1},
    {"@2", 1, -1},
    {"@5", 1, -1},
    {"@-", 1, -1},
    {"V", 1, -1},
    {"@L", 1, 14},
    {"A:", 2, -1},
    {"A#", 2, -1},
    {"A~", 2, -1},
    {"0", 2, -1},
    {"0#", 2, -1},
    {"A@", 2, 13},
    {"O", 3, -1},
    {"O:", 3, -1},
    {"O2", 3, -1},
    {"O~", 3, -1},
    {"O@", 3, 13},
    {"o@", 3, 13},
    {"E", 4, -1},
    {"E2", 4, -1},
    {"E3", 4, -1},
    {"e", 4, -1},
    {"eI", 4, -1},
    {"U", 4, -1},
    {"e@", 4, 13},
    {"U@", 4, 13},
    {"3", 5, -1},
    {"3:", 5, -1},
    {"i", 6, -1},
    {"i:", 6, -1},
    {"I", 6, -1},
    {"I2", 6, -1},
    {"I#", 6, -1},
    {"i@", 6, 13},
    {"i@3", 6, 13},
    {"I@", 6, 13},
    {"u", 7, -1},
    {"u:", 7, -1},
    {"o", 8, -1},
    {"oU", 8, -1},
    {"aU", 9, -1},
    {"aU@", 9, 5},
    {"OI", 10, -1},
    {"aI", 11, -1},
    {"aI@", 11, 5},
    {"aI3", 11, 5},
    /* consonants */
    {"h", 12, -1},
    {"r", 13, -1},
    {"r-", 13, -1},
    {"l", 14, -1},
    {"l#", 14, -1},
    {"s", 15, -1},
    {"z", 15, -1},
    {"S", 16, -1},
    {"Z", 16, -1},
    {"tS", 16, -1},
    {"dZ", 16, -1},
    {"T", 17, -1},
    {"D", 17, -1},
    {"f", 18, -1},
    {"v", 18, -1},
    {"d", 19, -1},
    {"d#", 19, -1},
    {"t", 19, -1},
    {"t#", 19, -1},
    {"t2", 19, -1},
    {"n", 19, -1},
    {"n-", 19, -1},
    {"?", 19, -1},
    {"k", 20, -1},
    {"g", 20, -1},
    {"N", 20, -1},
    {"x", 20, -1},
    {"p", 21, -1},
    {"b", 21, -1},
    {"m", 21, -1},
    {"m-", 21, -1},
    {"w", 7, -1},
    {"j", 6, -1},
};

/* rf_viseme_name is in src/core/names.c: the command's tap names visemes in
 * a build without the voice stage too. */

int rf_speech_phoneme_visemes(const char *mnemonic, int out[2])
{
    if (!mnemonic || !*mnemonic)
        return 0;
    if (mnemonic[0] == '_') { /* pauses of every length */
        out[0] = RF_VISEME_SILENCE;
        return 1;
    }
    for (size_t i = 0; i < sizeof speech_table / sizeof speech_table[0]; i++) {
        if (strcmp(speech_table[i].ph, mnemonic) == 0) {
            out[0] = speech_table[i].v1;
            if (speech_table[i].v2 < 0)
                return 1;
            out[1] = speech_table[i].v2;
            return 2;
        }
    }
    return 0;
}

/* ---- the shared engine ---- */

struct rf_speech {
    rf_speech_options opt;
    char voice[128];
    char device[128];
};

static pthread_mutex_t speech_lock = PTHREAD_MUTEX_INITIALIZER;
static int speech_rate; /* espeak-ng's output rate, 0 until started */

void rf_speech_options_init(rf_speech_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->voice = "en-us+m3";
    opt->rate_wpm = 130;
    opt->pitch = 50;
}

/* Sets voice, rate and pitch; under the lock. */
static int speech_configure(const rf_speech *s)
{
    if (espeak_SetVoiceByName(s->voice) != EE_OK)
        return rf_error_set(RF_ENOTFOUND, s->voice, 0, 0,
                            "espeak-ng has no such voice (see: espeak-ng --voices)");
    if (espeak_SetParameter(espeakRATE, s->opt.rate_wpm, 0) != EE_OK ||
        espeak_SetParameter(espeakPITCH, s->opt.pitch, 0) != EE_OK)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "espeak-ng refused rate %d / pitch %d",
                            s->opt.rate_wpm, s->opt.pitch);
    return 0;
}

int rf_speech_create(rf_speech **out, const rf_speech_options *opt)
{
    int err = 0;
    rf_speech_options o;
    if (opt)
        o = *opt;
    else
        rf_speech_options_init(&o);
    if (!o.voice || !*o.voice)
        o.voice = "en-us+m3";
    if (o.rate_wpm < 80 || o.rate_wpm > 450)
        return rf_error_set(RF_ERANGE, NULL, 0, 0, "speech rate %d out of 80..450 words/min",
                            o.rate_wpm);
    if (o.pitch < 0 || o.pitch > 100)
        return rf_error_set(RF_ERANGE, NULL, 0, 0, "speech pitch %d out of 0..100", o.pitch);
    rf_speech *s = calloc(1, sizeof *s);
    if (!s)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for speech");
    s->opt = o;
    snprintf(s->voice, sizeof s->voice, "%s", o.voice);
    s->opt.voice = s->voice;
    snprintf(s->device, sizeof s->device, "%s", o.device ? o.device : "");
    s->opt.device = s->device;

    pthread_mutex_lock(&speech_lock);
    if (speech_rate == 0) {
        int rate = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, NULL,
                                     espeakINITIALIZE_PHONEME_EVENTS | espeakINITIALIZE_DONT_EXIT);
        if (rate <= 0) {
            err = rf_error_set(RF_EIO, NULL, 0, 0,
                               "espeak-ng did not start (is espeak-ng-data installed?)");
            goto done;
        }
        speech_rate = rate;
    }
    err = speech_configure(s);
done:
    pthread_mutex_unlock(&speech_lock);
    if (err < 0) {
        free(s);
        return err;
    }
    *out = s;
    return 0;
}

void rf_speech_free(rf_speech *s)
{
    free(s);
}

/* ---- synthesis ---- */

typedef struct {
    rf_speech_result r;
    size_t cap, vcap;
    int failed;
} speech_acc;

static int speech_push_viseme(speech_acc *a, int viseme, double t, const char *ph)
{
    if (a->r.viseme_count == a->vcap) {
        size_t cap = a->vcap ? 2 * a->vcap : 64;
        rf_viseme_event *v = realloc(a->r.visemes, cap * sizeof *v);
        if (!v)
            return -1;
        a->r.visemes = v;
        a->vcap = cap;
    }
    rf_viseme_event *e = &a->r.visemes[a->r.viseme_count++];
    memset(e, 0, sizeof *e);
    e->viseme = viseme;
    e->time_s = t;
    snprintf(e->phoneme, sizeof e->phoneme, "%.8s", ph);
    return 0;
}

/* The message being synthesised; set and cleared under speech_lock. (Not
 * taken from the events' user_data: a chunk of audio may carry none.) */
static speech_acc *speech_current;

static int speech_callback(short *wav, int n, espeak_EVENT *events)
{
    speech_acc *a = speech_current;
    if (!a || a->failed)
        return 1;
    for (espeak_EVENT *ev = events; ev && ev->type != espeakEVENT_LIST_TERMINATED; ev++) {
        if (a->failed || ev->type != espeakEVENT_PHONEME)
            continue;
        char ph[9];
        int vis[2];
        memcpy(ph, ev->id.string, 8);
        ph[8] = '\0';
        int k = rf_speech_phoneme_visemes(ph, vis);
        double t = ev->audio_position / 1000.0;
        for (int i = 0; i < k; i++)
            if (speech_push_viseme(a, vis[i], t, ph) < 0)
                a->failed = 1;
        /* The second viseme's time is set once the phoneme's end is known. */
        if (k == 2 && !a->failed)
            a->r.visemes[a->r.viseme_count - 1].duration_s = -1.0;
    }
    if (a->failed)
        return 1;
    if (wav && n > 0) {
        if (a->r.count + (size_t)n > a->cap) {
            size_t cap = a->cap ? 2 * a->cap : 32768;
            while (cap < a->r.count + (size_t)n)
                cap *= 2;
            int16_t *s = realloc(a->r.samples, cap * sizeof *s);
            if (!s) {
                a->failed = 1;
                return 1;
            }
            a->r.samples = s;
            a->cap = cap;
        }
        memcpy(a->r.samples + a->r.count, wav, (size_t)n * sizeof *wav);
        a->r.count += (size_t)n;
    }
    return 0;
}

/* Durations from the next start; a phoneme's second viseme takes its
 * second half. Keeps times monotonic even if events come out of order. */
static void speech_finish_timing(rf_speech_result *r)
{
    double end = r->rate ? (double)r->count / r->rate : 0.0;
    for (size_t i = 1; i < r->viseme_count; i++)
        if (r->visemes[i].time_s < r->visemes[i - 1].time_s)
            r->visemes[i].time_s = r->visemes[i - 1].time_s;
    for (size_t i = 0; i < r->viseme_count; i++) {
        rf_viseme_event *e = &r->visemes[i];
        if (e->duration_s < 0.0 && i > 0) { /* second half of the previous phoneme */
            double next = i + 1 < r->viseme_count ? r->visemes[i + 1].time_s : end;
            if (next < e->time_s)
                next = e->time_s;
            e->time_s = e->time_s + (next - e->time_s) / 2.0;
        }
    }
    for (size_t i = 0; i < r->viseme_count; i++) {
        double next = i + 1 < r->viseme_count ? r->visemes[i + 1].time_s : end;
        r->visemes[i].duration_s = next > r->visemes[i].time_s ? next - r->visemes[i].time_s : 0.0;
    }
}

int rf_speech_synth(rf_speech *s, const char *text, rf_speech_result *out)
{
    int err = 0;
    speech_acc a;
    memset(&a, 0, sizeof a);
    if (!s || !text)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "rf_speech_synth: no engine or text");
    size_t len = strlen(text);
    if (len > 65536)
        return rf_error_set(RF_ERANGE, NULL, 0, 0, "text of %zu bytes is too long to speak", len);

    pthread_mutex_lock(&speech_lock);
    a.r.rate = (unsigned)speech_rate;
    if ((err = speech_configure(s)) < 0)
        goto done;
    espeak_SetSynthCallback(speech_callback);
    speech_current = &a;
    espeak_ERROR e = espeak_Synth(text, len + 1, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, NULL, NULL);
    if (e == EE_OK)
        e = espeak_Synchronize();
    speech_current = NULL;
    if (e != EE_OK)
        err = rf_error_set(RF_EIO, NULL, 0, 0, "espeak-ng failed to synthesise (error %d)", (int)e);
    else if (a.failed)
        err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for synthesised speech");
done:
    pthread_mutex_unlock(&speech_lock);
    if (err < 0) {
        rf_speech_result_dispose(&a.r);
        return err;
    }
    speech_finish_timing(&a.r);
    *out = a.r;
    return 0;
}

void rf_speech_result_dispose(rf_speech_result *r)
{
    if (!r)
        return;
    free(r->samples);
    free(r->visemes);
    memset(r, 0, sizeof *r);
}

int rf_speech_write_wav(const rf_speech_result *r, const char *path)
{
    return rf_wav_write_file(path, r->samples, r->count, r->rate);
}

/* ---- playback ---- */

int rf_speech_audio_available(void)
{
#ifdef RF_HAVE_ALSA
    return 1;
#else
    return 0;
#endif
}

int rf_speech_play(const rf_speech_result *r, const char *device)
{
#ifdef RF_HAVE_ALSA
    snd_pcm_t *pcm = NULL;
    const char *dev = device ? device : "default";
    int rc = snd_pcm_open(&pcm, dev, SND_PCM_STREAM_PLAYBACK, 0);
    if (rc < 0)
        return rf_error_set(RF_EIO, dev, 0, 0, "cannot open the audio output: %s%s",
                            snd_strerror(rc), rc == -ENOENT ? " (no sound card?)" : "");
    rc = snd_pcm_set_params(pcm, SND_PCM_FORMAT_S16, SND_PCM_ACCESS_RW_INTERLEAVED, 1, r->rate, 1,
                            200000);
    for (size_t at = 0; rc >= 0 && at < r->count;) {
        snd_pcm_sframes_t n = snd_pcm_writei(pcm, r->samples + at, r->count - at);
        if (n < 0) {
            rc = snd_pcm_recover(pcm, (int)n, 1);
            continue;
        }
        at += (size_t)n;
    }
    if (rc >= 0)
        rc = snd_pcm_drain(pcm);
    snd_pcm_close(pcm);
    if (rc < 0)
        return rf_error_set(RF_EIO, dev, 0, 0, "audio output failed: %s", snd_strerror(rc));
    return 0;
#else
    (void)r;
    return rf_error_set(RF_EUNSUP, device ? device : "default", 0, 0,
                        "audio output unavailable: this build has no ALSA (install "
                        "libasound2-dev and rebuild); write a WAV file instead");
#endif
}

int rf_speech_say(rf_speech *s, const char *text, rf_speech_result *out)
{
    rf_speech_result r;
    int err = rf_speech_synth(s, text, &r);
    if (err < 0)
        return err;
    if (s->opt.play && (err = rf_speech_play(&r, s->device[0] ? s->device : NULL)) < 0) {
        rf_speech_result_dispose(&r);
        return err;
    }
    *out = r;
    return 0;
}
