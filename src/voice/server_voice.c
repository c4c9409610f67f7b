/*
 * server_voice.c - the server's voice glue: commands heard on a listener
 * thread, confirmations spoken on a speaker thread, both reaching the live
 * loop through one non-blocking pipe (see server_voice.h for the threads).
 *
 * Why pipes and not a locked queue. The loop polls descriptors already;
 * one more in its poll set wakes it exactly when a command is heard, and
 * neither direction needs a lock the loop could wait on: it reads the
 * event pipe and writes the request pipe with O_NONBLOCK, and a record of
 * at most PIPE_BUF bytes goes through a pipe whole or not at all.
 *
 * Why our own file thread. rf_voice_listen_start plays one file; the
 * server plays a list (and silences between), so the files are joined
 * into one buffer here and fed to the decoder at real-time pace, 20 ms at
 * a time on absolute deadlines, as the decoder's own file thread does.
 */
#include "server_voice.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "protocol.pb-c.h"
#include "reflecta/error.h"
#include "reflecta/protocol.h"
#include "reflecta/speech.h"
#include "reflecta/sys/error.h"

#define SV_MAX_SILENCE_S 600.0
#define SV_MAX_SAMPLES   ((size_t)RF_VOICE_RATE * 3600u) /* an hour of voice files */
#define SV_IMM_CAP       64                              /* commands and logs waiting */
#define SV_VIS_CAP       1024                            /* visemes waiting for their time */
#define SV_REQ_TEXT      128                             /* a confirmation's text */

_Static_assert(sizeof(server_voice_event) <= PIPE_BUF, "pipe records must be atomic");

struct server_voice {
    rf_voice *voice;
    rf_speech *speech;
    int ev[2];  /* threads -> loop */
    int req[2]; /* loop -> speaker */
    atomic_int stop;
    atomic_uint_least64_t lost; /* records a full pipe refused */

    /* the listener */
    rf_voice_audio audio; /* the voice files, joined */
    int have_files;
    pthread_t file_thread;
    int file_thread_on;
    int mic_on;

    /* the speaker */
    pthread_t speak_thread;
    int speak_thread_on;
    char play_device[128]; /* "" default, no playing when play is 0 */
    int play;
    pthread_mutex_t nap_lock;
    pthread_cond_t nap;
    int nap_ready;

    /* the loop's side: a record being read, and the two queues */
    uint8_t part[sizeof(server_voice_event)];
    size_t part_len;
    server_voice_event imm[SV_IMM_CAP];
    size_t imm_head, imm_count;
    server_voice_event vis[SV_VIS_CAP];
    size_t vis_head, vis_count;
    uint64_t vis_dropped;
};

/* ---- records between threads ---- */

/* Writes one record to the loop; a full pipe loses it (counted), never waits. */
static void sv_post(server_voice *v, const server_voice_event *ev)
{
    ssize_t n;
    do
        n = write(v->ev[1], ev, sizeof *ev);
    while (n < 0 && errno == EINTR);
    if (n != (ssize_t)sizeof *ev)
        atomic_fetch_add(&v->lost, 1);
}

/* A log record: what failed, and this thread's last error. */
static void sv_log_event(server_voice_event *ev, const char *what)
{
    char buf[512];
    memset(ev, 0, sizeof *ev);
    ev->kind = SV_LOG;
    snprintf(ev->text, sizeof ev->text, "%s: %s", what, rf_error_format(buf, sizeof buf));
}

static void sv_post_log(server_voice *v, const char *what)
{
    server_voice_event ev;
    sv_log_event(&ev, what);
    sv_post(v, &ev);
}

/* The decoder's callback, on the listener thread. */
static void sv_on_utterance(void *user, const rf_voice_event *e)
{
    server_voice *v = user;
    server_voice_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = SV_COMMAND;
    ev.command = e->accepted ? e->command : RF_VOICE_NONE;
    ev.confidence = e->confidence;
    snprintf(ev.text, sizeof ev.text, "%s", e->text);
    sv_post(v, &ev);
}

/* ---- the voice files ---- */

static int sv_append(rf_voice_audio *all, const int16_t *s, size_t n, const char *name)
{
    if (n > SV_MAX_SAMPLES - all->count)
        return rf_error_set(RF_ERANGE, name, 0, 0, "the voice files last over an hour");
    int16_t *grown = realloc(all->samples, (all->count + n) * sizeof *grown);
    if (!grown)
        return rf_error_set(RF_ENOMEM, name, 0, 0, "no memory for the voice files");
    if (s)
        memcpy(grown + all->count, s, n * sizeof *s);
    else
        memset(grown + all->count, 0, n * sizeof *grown);
    all->samples = grown;
    all->count += n;
    return 0;
}

/* One entry of the list: a WAV file or "silence:S". */
static int sv_load_entry(rf_voice_audio *all, const char *entry)
{
    if (strncmp(entry, "silence:", 8) == 0) {
        char *end;
        double sec = strtod(entry + 8, &end);
        if (end == entry + 8 || *end || !(sec > 0 && sec <= SV_MAX_SILENCE_S))
            return rf_error_set(RF_EINVAL, entry, 0, 0,
                                "a silence needs a duration in seconds, 0..%g", SV_MAX_SILENCE_S);
        return sv_append(all, NULL, (size_t)(sec * RF_VOICE_RATE + 0.5), entry);
    }
    rf_voice_audio one = {0};
    int err = rf_voice_audio_read_file(&one, entry);
    if (err < 0)
        return err;
    err = sv_append(all, one.samples, one.count, entry);
    rf_voice_audio_dispose(&one);
    return err;
}

static int sv_load_files(rf_voice_audio *all, const char *list)
{
    char entry[4096];
    const char *p = list;
    for (;;) {
        const char *comma = strchr(p, ',');
        size_t n = comma ? (size_t)(comma - p) : strlen(p);
        if (n == 0 || n >= sizeof entry)
            return rf_error_set(RF_EINVAL, list, 0, 0,
                                n ? "a voice file name is too long"
                                  : "an empty entry in the voice file list");
        memcpy(entry, p, n);
        entry[n] = '\0';
        int err = sv_load_entry(all, entry);
        if (err < 0)
            return err;
        if (!comma)
            return 0;
        p = comma + 1;
    }
}

static void *sv_file_main(void *arg)
{
    server_voice *v = arg;
    const size_t chunk = RF_VOICE_RATE / 50; /* 20 ms */
    struct timespec due;
    int rc = 0;
    clock_gettime(CLOCK_MONOTONIC, &due);
    for (size_t at = 0; at < v->audio.count && !atomic_load(&v->stop); at += chunk) {
        size_t n = v->audio.count - at < chunk ? v->audio.count - at : chunk;
        if ((rc = rf_voice_feed(v->voice, v->audio.samples + at, n)) < 0)
            break;
        due.tv_nsec += 20000000L;
        if (due.tv_nsec >= 1000000000L) {
            due.tv_nsec -= 1000000000L;
            due.tv_sec++;
        }
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, NULL) == EINTR)
            ;
    }
    if (rc >= 0 && !atomic_load(&v->stop))
        rc = rf_voice_flush(v->voice);
    if (rc < 0) {
        sv_post_log(v, "voice decoding failed");
    } else if (!atomic_load(&v->stop)) {
        server_voice_event ev;
        memset(&ev, 0, sizeof ev);
        ev.kind = SV_ENDED;
        sv_post(v, &ev);
    }
    return NULL;
}

/* ---- the speaker ---- */

/* Reads one request whole; 0 at the end (the loop closed its side). */
static int sv_read_request(int fd, char *buf, size_t len)
{
    size_t got = 0;
    while (got < len) {
        ssize_t n = read(fd, buf + got, len - got);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return 0;
        got += (size_t)n;
    }
    return 1;
}

/* Sleeps until `until` (CLOCK_MONOTONIC ns) unless asked to stop. */
static void sv_nap(server_voice *v, int64_t until)
{
    struct timespec ts = {(time_t)(until / 1000000000), (long)(until % 1000000000)};
    pthread_mutex_lock(&v->nap_lock);
    while (!atomic_load(&v->stop) && rf_protocol_mono_ns() < until)
        if (pthread_cond_timedwait(&v->nap, &v->nap_lock, &ts) == ETIMEDOUT)
            break;
    pthread_mutex_unlock(&v->nap_lock);
}

static void sv_speak_one(server_voice *v, const char *text)
{
    rf_speech_result r;
    if (rf_speech_synth(v->speech, text, &r) < 0) {
        sv_post_log(v, "cannot synthesise a confirmation");
        return;
    }
    /* The visemes are due from now, when the audio starts. */
    int64_t t0 = rf_protocol_mono_ns();
    for (size_t i = 0; i < r.viseme_count; i++) {
        server_voice_event ev;
        memset(&ev, 0, sizeof ev);
        ev.kind = SV_VISEME;
        ev.viseme = r.visemes[i].viseme;
        ev.index = (uint32_t)i;
        ev.t_us = (int64_t)(r.visemes[i].time_s * 1e6 + 0.5);
        ev.due_ns = t0 + ev.t_us * 1000;
        snprintf(ev.text, sizeof ev.text, "%s", r.visemes[i].phoneme);
        sv_post(v, &ev);
    }
    if (v->play && rf_speech_play(&r, v->play_device[0] ? v->play_device : NULL) < 0) {
        /* Once: a missing sound card would say so at every confirmation. */
        sv_post_log(v, "cannot play confirmations (visemes are still sent)");
        v->play = 0;
    }
    /* One confirmation at a time: the next one's mouth follows this one's. */
    int64_t end = t0 + (r.rate ? (int64_t)((double)r.count * 1e9 / r.rate) : 0);
    rf_speech_result_dispose(&r);
    sv_nap(v, end);
}

static void *sv_speak_main(void *arg)
{
    server_voice *v = arg;
    char text[SV_REQ_TEXT];
    while (!atomic_load(&v->stop) && sv_read_request(v->req[0], text, sizeof text)) {
        text[sizeof text - 1] = '\0';
        if (!atomic_load(&v->stop))
            sv_speak_one(v, text);
    }
    return NULL;
}

/* ---- create, start, free ---- */

static int sv_pipe(int fds[2], int nonblock_read, int nonblock_write)
{
    if (pipe(fds) < 0) {
        fds[0] = fds[1] = -1;
        return rf_error_set(RF_EIO, NULL, 0, 0, "pipe: %s", strerror(errno));
    }
    fcntl(fds[0], F_SETFD, FD_CLOEXEC);
    fcntl(fds[1], F_SETFD, FD_CLOEXEC);
    if (nonblock_read)
        fcntl(fds[0], F_SETFL, O_NONBLOCK);
    if (nonblock_write)
        fcntl(fds[1], F_SETFL, O_NONBLOCK);
    return 0;
}

int rf__server_voice_check(const rf_server_options *opt)
{
    (void)opt;
    return 0;
}

int rf__server_voice_create(server_voice **out, const rf_server_options *opt)
{
    int err = 0;
    server_voice *v = calloc(1, sizeof *v);
    if (!v)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for voice");
    v->ev[0] = v->ev[1] = v->req[0] = v->req[1] = -1;
    atomic_init(&v->stop, 0);
    atomic_init(&v->lost, 0);
    if ((err = sv_pipe(v->ev, 1, 1)) < 0 || (err = sv_pipe(v->req, 0, 1)) < 0)
        goto done;
    if (opt->voice_files && *opt->voice_files) {
        if ((err = sv_load_files(&v->audio, opt->voice_files)) < 0)
            goto done;
        v->have_files = 1;
    }
    rf_voice_options vo;
    rf_voice_options_init(&vo);
    vo.threshold = (float)opt->voice_threshold;
    vo.report_rejected = 1;
    vo.callback = sv_on_utterance;
    vo.user = v;
    if ((err = rf_voice_create(&v->voice, &vo)) < 0)
        goto done;
    if (opt->speak) {
        rf_speech_options so;
        rf_speech_options_init(&so);
        if ((err = rf_speech_create(&v->speech, &so)) < 0)
            goto done;
        const char *dev = opt->speak_device;
        v->play = !(dev && strcmp(dev, "none") == 0) && rf_speech_audio_available();
        snprintf(v->play_device, sizeof v->play_device, "%s", dev && v->play ? dev : "");
        pthread_condattr_t ca;
        pthread_condattr_init(&ca);
        pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
        pthread_mutex_init(&v->nap_lock, NULL);
        pthread_cond_init(&v->nap, &ca);
        pthread_condattr_destroy(&ca);
        v->nap_ready = 1;
        if ((err = pthread_create(&v->speak_thread, NULL, sv_speak_main, v)) != 0) {
            err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "cannot start the speech thread: %s",
                               strerror(err));
            goto done;
        }
        v->speak_thread_on = 1;
    }
    if (!v->have_files) {
        /* The microphone listens from now: a device that does not open fails here. */
        char src[300];
        if (opt->voice_device && *opt->voice_device)
            snprintf(src, sizeof src, "alsa:%s", opt->voice_device);
        else
            snprintf(src, sizeof src, "mic");
        if ((err = rf_voice_listen_start(v->voice, src)) < 0)
            goto done;
        v->mic_on = 1;
    }
done:
    if (err < 0) {
        rf__server_voice_free(v);
        return err;
    }
    *out = v;
    return 0;
}

int rf__server_voice_start(server_voice *v)
{
    if (!v->have_files || v->file_thread_on)
        return 0;
    int rc = pthread_create(&v->file_thread, NULL, sv_file_main, v);
    if (rc != 0)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "cannot start the voice thread: %s",
                            strerror(rc));
    v->file_thread_on = 1;
    return 0;
}

void rf__server_voice_free(server_voice *v)
{
    if (!v)
        return;
    atomic_store(&v->stop, 1);
    if (v->file_thread_on)
        pthread_join(v->file_thread, NULL);
    if (v->mic_on)
        rf_voice_listen_stop(v->voice);
    if (v->speak_thread_on) {
        pthread_mutex_lock(&v->nap_lock);
        pthread_cond_broadcast(&v->nap);
        pthread_mutex_unlock(&v->nap_lock);
        close(v->req[1]); /* the speaker's read ends */
        v->req[1] = -1;
        pthread_join(v->speak_thread, NULL);
    }
    if (v->nap_ready) {
        pthread_cond_destroy(&v->nap);
        pthread_mutex_destroy(&v->nap_lock);
    }
    rf_voice_free(v->voice);
    rf_speech_free(v->speech);
    rf_voice_audio_dispose(&v->audio);
    for (int i = 0; i < 2; i++) {
        if (v->ev[i] >= 0)
            close(v->ev[i]);
        if (v->req[i] >= 0)
            close(v->req[i]);
    }
    free(v);
}

/* ---- the loop's side ---- */

int rf__server_voice_fd(const server_voice *v)
{
    return v->ev[0];
}

static void sv_queue(server_voice *v, const server_voice_event *ev)
{
    if (ev->kind == SV_VISEME) {
        if (v->vis_count == SV_VIS_CAP) {
            v->vis_dropped++;
            return;
        }
        v->vis[(v->vis_head + v->vis_count++) % SV_VIS_CAP] = *ev;
    } else {
        v->imm[(v->imm_head + v->imm_count++) % SV_IMM_CAP] = *ev;
    }
}

static void sv_queue_log(server_voice *v, const char *what)
{
    server_voice_event ev;
    sv_log_event(&ev, what);
    sv_queue(v, &ev);
}

void rf__server_voice_read(server_voice *v)
{
    /* At most what the immediate queue takes; the rest waits in the pipe. */
    while (v->imm_count < SV_IMM_CAP) {
        ssize_t n = read(v->ev[0], v->part + v->part_len, sizeof v->part - v->part_len);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            break;
        v->part_len += (size_t)n;
        if (v->part_len == sizeof v->part) {
            server_voice_event ev;
            memcpy(&ev, v->part, sizeof ev);
            v->part_len = 0;
            sv_queue(v, &ev);
        }
    }
    uint64_t lost = atomic_exchange(&v->lost, 0);
    if ((lost || v->vis_dropped) && v->imm_count < SV_IMM_CAP) {
        server_voice_event ev;
        memset(&ev, 0, sizeof ev);
        ev.kind = SV_LOG;
        snprintf(ev.text, sizeof ev.text, "%llu voice events lost (the loop fell behind)",
                 (unsigned long long)(lost + v->vis_dropped));
        v->vis_dropped = 0;
        sv_queue(v, &ev);
    }
}

int rf__server_voice_next(server_voice *v, server_voice_event *ev, int64_t now)
{
    if (v->mic_on && !rf_voice_listening(v->voice) && v->imm_count < SV_IMM_CAP) {
        /* The capture thread gave up (a device unplugged): say why, once.
         * Joining a thread that has ended does not wait. */
        v->mic_on = 0;
        if (rf_voice_listen_stop(v->voice) < 0)
            sv_queue_log(v, "the microphone stopped");
    }
    if (v->imm_count) {
        *ev = v->imm[v->imm_head];
        v->imm_head = (v->imm_head + 1) % SV_IMM_CAP;
        v->imm_count--;
        return 1;
    }
    if (v->vis_count && v->vis[v->vis_head].due_ns <= now) {
        *ev = v->vis[v->vis_head];
        v->vis_head = (v->vis_head + 1) % SV_VIS_CAP;
        v->vis_count--;
        return 1;
    }
    return 0;
}

int64_t rf__server_voice_due_ns(const server_voice *v)
{
    if (v->imm_count)
        return 0;
    return v->vis_count ? v->vis[v->vis_head].due_ns : -1;
}

void rf__server_voice_say(server_voice *v, const char *text)
{
    char req[SV_REQ_TEXT];
    if (!v->speak_thread_on || !text || !*text)
        return;
    memset(req, 0, sizeof req);
    snprintf(req, sizeof req, "%s", text);
    ssize_t n;
    do
        n = write(v->req[1], req, sizeof req);
    while (n < 0 && errno == EINTR);
    if (n != (ssize_t)sizeof req)
        atomic_fetch_add(&v->lost, 1);
}

size_t rf__server_voice_encode(uint8_t *buf, size_t cap, const server_voice_event *ev)
{
    Reflecta__Protocol__CommandMessage cm;
    reflecta__protocol__command_message__init(&cm);
    cm.has_commandtype = 1;
    if (ev->kind == SV_COMMAND) {
        cm.commandtype = REFLECTA__PROTOCOL__COMMAND_TYPE__VoiceCommand;
        cm.voicecommand = (char *)rf_voice_command_name(ev->command);
    } else {
        cm.commandtype = REFLECTA__PROTOCOL__COMMAND_TYPE__Viseme;
        cm.has_viseme = 1;
        cm.viseme = ev->viseme;
        cm.has_sequence = 1;
        cm.sequence = ev->index;
        cm.has_timeus = 1;
        cm.timeus = ev->t_us;
        cm.has_sendmonons = 1;
        cm.sendmonons = ev->due_ns;
    }
    size_t n = reflecta__protocol__command_message__get_packed_size(&cm);
    if (n > cap)
        return 0;
    reflecta__protocol__command_message__pack(&cm, buf);
    return n;
}
