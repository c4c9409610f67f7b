/*
 * voice_listen.c - the recognizer's audio (voice.h): WAV files read and
 * resampled to 16 kHz, whole files recognized, and the listen thread that
 * plays files at real-time pace or captures the ALSA microphone.
 */
#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "reflecta/error.h"
#include "reflecta/voice.h"
#include "reflecta/sys/error.h"
#include "voice_impl.h"
#include "wav.h"

/* ---- files ---- */

static int voice_load_16k(rf_pcm *out, const char *path)
{
    rf_pcm raw = {0};
    int err = rf_wav_read_file(&raw, NULL, path);
    if (err < 0)
        return err;
    if (raw.rate == RF_VOICE_RATE) {
        *out = raw;
        return 0;
    }
    err = rf_pcm_resample(out, &raw, RF_VOICE_RATE);
    rf_pcm_dispose(&raw);
    return err;
}

int rf_voice_audio_read_file(rf_voice_audio *out, const char *path)
{
    rf_pcm pcm = {0};
    int err = voice_load_16k(&pcm, path);
    if (err < 0)
        return err;
    out->samples = pcm.samples;
    out->count = pcm.count;
    return 0;
}

void rf_voice_audio_dispose(rf_voice_audio *a)
{
    if (!a)
        return;
    free(a->samples);
    a->samples = NULL;
    a->count = 0;
}

int rf_voice_recognize_file(rf_voice *v, const char *path, rf_voice_event_list *out)
{
    rf_pcm pcm = {0};
    int err, events = 0;
    if (v->thread_on)
        return rf_error_set(RF_EINVAL, path, 0, 0, "the decoder is listening elsewhere");
    if ((err = voice_load_16k(&pcm, path)) < 0)
        return err;
    /* The file's own clock, and no state from before. */
    v->in_speech = 0;
    v->utt_len = v->part_len = v->ring_len = 0;
    v->run = v->quiet = v->loud_frames = 0;
    v->pos = 0;
    v->floor_db = EP_ABS_DB - EP_REL_DB;
    v->collect = out;
    v->collect_err = 0;
    err = rf__voice_feed_impl(v, pcm.samples, pcm.count);
    if (err >= 0) {
        events = err;
        err = rf__voice_flush_impl(v);
        if (err >= 0)
            events += err;
    }
    if (err >= 0 && v->collect_err < 0)
        err = v->collect_err;
    v->collect = NULL;
    rf_pcm_dispose(&pcm);
    return err < 0 ? err : events;
}

void rf_voice_event_list_dispose(rf_voice_event_list *list)
{
    if (!list)
        return;
    free(list->items);
    list->items = NULL;
    list->count = 0;
}

/* ---- the listen thread ---- */

int rf_voice_mic_available(void)
{
#ifdef RF_HAVE_ALSA
    return 1;
#else
    return 0;
#endif
}

static void voice_thread_fail(rf_voice *v, int code)
{
    char buf[600];
    v->thread_code = code;
    snprintf(v->thread_msg, sizeof v->thread_msg, "%s", rf_error_format(buf, sizeof buf));
}

static void *voice_file_thread(void *arg)
{
    rf_voice *v = arg;
    const size_t chunk = RF_VOICE_RATE / 50; /* 20 ms */
    struct timespec due;
    clock_gettime(CLOCK_MONOTONIC, &due);
    for (size_t at = 0; at < v->file.count && !atomic_load(&v->stop); at += chunk) {
        size_t n = v->file.count - at < chunk ? v->file.count - at : chunk;
        int rc = rf__voice_feed_impl(v, v->file.samples + at, n);
        if (rc < 0) {
            voice_thread_fail(v, rc);
            break;
        }
        due.tv_nsec += 20000000L;
        if (due.tv_nsec >= 1000000000L) {
            due.tv_nsec -= 1000000000L;
            due.tv_sec++;
        }
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, NULL) == EINTR)
            ;
    }
    if (!v->thread_code) {
        int rc = rf__voice_flush_impl(v);
        if (rc < 0)
            voice_thread_fail(v, rc);
    }
    atomic_store(&v->running, 0);
    return NULL;
}

#ifdef RF_HAVE_ALSA
static void *voice_mic_thread(void *arg)
{
    rf_voice *v = arg;
    int16_t buf[RF_VOICE_RATE / 50];
    while (!atomic_load(&v->stop)) {
        snd_pcm_sframes_t got = snd_pcm_readi(v->pcm, buf, sizeof buf / sizeof buf[0]);
        if (got < 0) {
            if (snd_pcm_recover(v->pcm, (int)got, 1) < 0) {
                voice_thread_fail(v, rf_error_set(RF_EIO, "mic", 0, 0, "capture failed: %s",
                                                  snd_strerror((int)got)));
                break;
            }
            continue;
        }
        int rc = rf__voice_feed_impl(v, buf, (size_t)got);
        if (rc < 0) {
            voice_thread_fail(v, rc);
            break;
        }
    }
    if (!v->thread_code) {
        int rc = rf__voice_flush_impl(v);
        if (rc < 0)
            voice_thread_fail(v, rc);
    }
    atomic_store(&v->running, 0);
    return NULL;
}

static int voice_mic_open(rf_voice *v, const char *device)
{
    int rc = snd_pcm_open(&v->pcm, device, SND_PCM_STREAM_CAPTURE, 0);
    if (rc < 0) {
        v->pcm = NULL;
        return rf_error_set(RF_EIO, device, 0, 0, "cannot open the capture device: %s%s",
                            snd_strerror(rc), rc == -ENOENT ? " (no sound card?)" : "");
    }
    /* 16 kHz mono 16-bit, ALSA resampling if the device cannot; 100 ms latency. */
    rc = snd_pcm_set_params(v->pcm, SND_PCM_FORMAT_S16, SND_PCM_ACCESS_RW_INTERLEAVED, 1,
                            RF_VOICE_RATE, 1, 100000);
    if (rc < 0) {
        snd_pcm_close(v->pcm);
        v->pcm = NULL;
        return rf_error_set(RF_EIO, device, 0, 0,
                            "the capture device refuses 16 kHz mono 16-bit: %s", snd_strerror(rc));
    }
    return 0;
}
#endif

int rf_voice_listen_start(rf_voice *v, const char *source)
{
    int err;
    void *(*fn)(void *) = voice_file_thread;
    if (v->thread_on)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "the decoder is already listening");
    int mic = !source || strcmp(source, "mic") == 0 || strncmp(source, "alsa:", 5) == 0;
    if (mic) {
#ifdef RF_HAVE_ALSA
        const char *device = source && strncmp(source, "alsa:", 5) == 0 ? source + 5 : "default";
        if ((err = voice_mic_open(v, device)) < 0)
            return err;
        fn = voice_mic_thread;
#else
        return rf_error_set(RF_EUNSUP, "mic", 0, 0,
                            "microphone capture unavailable: this build has no ALSA "
                            "(install libasound2-dev and rebuild), use a WAV file instead");
#endif
    } else if ((err = voice_load_16k(&v->file, source)) < 0) {
        return err;
    }
    v->thread_code = 0;
    v->thread_msg[0] = '\0';
    atomic_store(&v->stop, 0);
    atomic_store(&v->running, 1);
    if ((err = pthread_create(&v->thread, NULL, fn, v)) != 0) {
        atomic_store(&v->running, 0);
        rf_pcm_dispose(&v->file);
#ifdef RF_HAVE_ALSA
        if (v->pcm) {
            snd_pcm_close(v->pcm);
            v->pcm = NULL;
        }
#endif
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "cannot start the listen thread: %s",
                            strerror(err));
    }
    v->thread_on = 1;
    return 0;
}

int rf_voice_listening(const rf_voice *v)
{
    return v->thread_on && atomic_load(&((rf_voice *)v)->running);
}

int rf_voice_listen_stop(rf_voice *v)
{
    if (!v->thread_on)
        return 0;
    atomic_store(&v->stop, 1);
    pthread_join(v->thread, NULL);
    v->thread_on = 0;
    rf_pcm_dispose(&v->file);
#ifdef RF_HAVE_ALSA
    if (v->pcm) {
        snd_pcm_close(v->pcm);
        v->pcm = NULL;
    }
#endif
    if (v->thread_code < 0)
        return rf_error_set(v->thread_code, NULL, 0, 0, "%s", v->thread_msg);
    return 0;
}
