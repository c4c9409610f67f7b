/*
 * server_voice.h - internal: the server's voice glue. Spoken commands
 * (voice.h) heard on a thread of their own, spoken confirmations (speech.h)
 * synthesised and played on another, and what both produce handed to the
 * live loop through a pipe it polls, so the loop never waits for either.
 *
 * Threads and who owns what:
 *   - the listener: the microphone thread of rf_voice_listen_start, or a
 *     thread of ours that feeds the --voice-file audio at real-time pace.
 *     The decoder's callback runs there and writes one record per
 *     utterance into the event pipe.
 *   - the speaker (with speak): reads texts from the request pipe, which
 *     the loop writes without blocking, synthesises them, writes their
 *     visemes with the monotonic time each is due into the event pipe,
 *     plays the audio, and waits for it to end before the next text.
 *   - the loop: rf__server_voice_read drains the event pipe (non-blocking) into
 *     a private queue; rf__server_voice_next hands out commands at once and
 *     visemes when they are due.
 * Every pipe record is shorter than PIPE_BUF, so writers never interleave.
 */
#ifndef REFLECTA_SERVER_VOICE_H
#define REFLECTA_SERVER_VOICE_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/server.h"
#include "reflecta/voice.h"

typedef struct server_voice server_voice;

typedef enum {
    SV_COMMAND = 1, /* an utterance: accepted (command set) or rejected */
    SV_VISEME = 2,  /* a viseme of a confirmation, now due */
    SV_LOG = 3,     /* something a thread has to say (text) */
    SV_ENDED = 4    /* the voice files have been played */
} server_voice_kind;

typedef struct {
    server_voice_kind kind;
    /* SV_COMMAND */
    rf_voice_command command; /* RF_VOICE_NONE: rejected */
    float confidence;
    /* SV_VISEME */
    int viseme;     /* SAPI id 0..21 */
    uint32_t index; /* its place in the confirmation, from 0 */
    int64_t t_us;   /* its start, microseconds from the confirmation's start */
    int64_t due_ns; /* CLOCK_MONOTONIC when it is to be shown */
    /* SV_COMMAND: the words heard; SV_LOG: the message */
    char text[160];
} server_voice_event;

/*
 * Loads the recogniser (and, with opt->speak, the speech engine), reads
 * the voice files and, without files, starts listening to the microphone.
 * Fails with a message naming the file, device or model at fault. On
 * success *out owns the threads and pipes (rf__server_voice_free).
 */
int rf__server_voice_create(server_voice **out, const rf_server_options *opt);
/* Whether this build can serve opt's voice options at all, checked before
 * the server creates, binds or writes anything: RF_EINVAL with the reason
 * in a build without the voice stage, else 0 (what the files and devices
 * hold is rf__server_voice_create's to check). */
int rf__server_voice_check(const rf_server_options *opt);

/* Starts playing the voice files (once; nothing for the microphone).
 * Called by the loop when the stream starts. 0 or RF_ENOMEM. */
int rf__server_voice_start(server_voice *v);

/* The descriptor the loop polls for POLLIN. */
int rf__server_voice_fd(const server_voice *v);

/* Drains the event pipe without blocking. */
void rf__server_voice_read(server_voice *v);

/* The next event due at now: 1 with *ev, 0 when none. */
int rf__server_voice_next(server_voice *v, server_voice_event *ev, int64_t now);

/* CLOCK_MONOTONIC of the next viseme waiting, or -1. */
int64_t rf__server_voice_due_ns(const server_voice *v);

/* Asks the speaker to say text (nothing without speak). Never blocks: a
 * text that does not fit the request pipe is dropped (and counted). */
void rf__server_voice_say(server_voice *v, const char *text);

/*
 * Encodes the CommandMessage for a command (CommandType VoiceCommand,
 * VoiceCommand = the command's name) or a viseme (CommandType Viseme,
 * Viseme, Sequence = index, TimeUs = t_us, SendMonoNs = due_ns), without
 * length prefix, into buf. Returns its size, or 0 when cap is too small.
 */
size_t rf__server_voice_encode(uint8_t *buf, size_t cap, const server_voice_event *ev);

/* Stops the threads (waiting for a confirmation being played) and frees. */
void rf__server_voice_free(server_voice *v);

#endif
