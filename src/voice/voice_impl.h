/*
 * voice_impl.h - internal: the recognizer's state, shared by voice.c (the
 * grammar, the endpointer, the two-pass decode) and voice_listen.c (files
 * and the listen thread, from a file or the microphone).
 */
#ifndef REFLECTA_VOICE_IMPL_H
#define REFLECTA_VOICE_IMPL_H

#include <pthread.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include <pocketsphinx.h>

#ifdef RF_HAVE_ALSA
#include <alsa/asoundlib.h>
#endif

#include "reflecta/voice.h"
#include "wav.h"

/* ---- endpointer constants (10 ms frames) ---- */

#define EP_FRAME      160  /* samples a frame */
#define EP_START      3    /* consecutive loud frames that start an utterance */
#define EP_HANGOVER   40   /* quiet frames that end one */
#define EP_MARGIN     10   /* context kept before and after the speech */
#define EP_MIN_SPEECH 8    /* fewer loud frames: a click, dropped */
#define EP_MAX_FRAMES 1000 /* 10 s: cut and decode */
#define EP_ABS_DB     40.0 /* loud means above this (RMS 100 of 32768) ... */
#define EP_REL_DB     12.0 /* ... and this far above the noise floor */
#define EP_RING       (EP_MARGIN + EP_START)

/* A segment of a decoded path: frames sf..ef, acoustic score, and whether
 * it is a word (not silence or a filler). */
typedef struct {
    int sf, ef;
    int32_t ascr;
    int word;
} voice_seg;

typedef struct {
    voice_seg *items;
    size_t count, cap;
} voice_seg_list;

struct rf_voice {
    ps_decoder_t *ps;
    cmd_ln_t *config;
    rf_voice_options opt;
    double nats_per_unit; /* one PocketSphinx score unit, in nats */

    /* endpointer */
    int16_t part[EP_FRAME]; /* a frame being filled */
    size_t part_len;
    int16_t ring[EP_RING][EP_FRAME]; /* the last frames while idle */
    size_t ring_head, ring_len;
    int in_speech;
    int run;          /* consecutive loud frames while idle */
    int quiet;        /* consecutive quiet frames in speech */
    int loud_frames;  /* loud frames in the utterance */
    double floor_db;  /* noise floor */
    uint64_t pos;     /* samples consumed since create or file start */
    uint64_t utt_pos; /* stream position of utt[0] */
    int16_t *utt;     /* the utterance so far */
    size_t utt_len, utt_cap;
    size_t speech_end; /* utt_len after the last loud frame */

    /* decoding */
    int16_t *dec; /* the utterance as decoded (voice_floor) */
    size_t dec_cap;
    voice_seg_list cmd_segs, phone_segs; /* the two passes' paths */

    rf_voice_event_list *collect; /* rf_voice_recognize_file's output */
    int collect_err;

    /* listen thread */
    pthread_t thread;
    int thread_on;
    atomic_int stop;
    atomic_int running;
    int thread_code;
    char thread_msg[600];
    rf_pcm file;
#ifdef RF_HAVE_ALSA
    snd_pcm_t *pcm;
#endif
};

/* voice.c: feeds samples to the endpointer (decoding each utterance it
 * ends) and ends the one in progress; the caller holds no lock. */
int rf__voice_feed_impl(rf_voice *v, const int16_t *samples, size_t n);
int rf__voice_flush_impl(rf_voice *v);

#endif
