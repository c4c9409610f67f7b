/*
 * wav.h - internal: RIFF/WAVE reading and writing and a resampler, shared
 * by voice.c (recognition wants 16 kHz mono 16-bit) and speech.c (writes
 * what espeak-ng synthesized). Not installed.
 */
#ifndef REFLECTA_WAV_H
#define REFLECTA_WAV_H

#include <stddef.h>
#include <stdint.h>

/* Mono 16-bit PCM owned by the caller (rf_pcm_dispose). */
typedef struct {
    int16_t *samples;
    size_t count;
    unsigned rate; /* samples per second */
} rf_pcm;

/* What the file held before it was mixed down (for messages). */
typedef struct {
    unsigned channels;
    unsigned bits;
    unsigned format; /* 1 PCM, 3 IEEE float (after WAVE_FORMAT_EXTENSIBLE is resolved) */
    unsigned rate;
} rf_wav_info;

/*
 * Parses a WAV image in memory: PCM 8/16/24/32-bit or 32/64-bit float,
 * any channel count up to 16 (averaged to mono), WAVE_FORMAT_EXTENSIBLE
 * included. A data chunk that claims more than the image holds (a writer
 * that never patched its header) is read to the end of the image. where
 * names the source in errors. On success *out owns the samples; info may
 * be NULL.
 */
int rf_wav_parse(rf_pcm *out, rf_wav_info *info, const void *data, size_t size, const char *where);

/* Reads and parses a file (at most 1 GiB). */
int rf_wav_read_file(rf_pcm *out, rf_wav_info *info, const char *path);

/* Writes mono 16-bit PCM as a canonical 44-byte-header WAV file. */
int rf_wav_write_file(const char *path, const int16_t *samples, size_t count, unsigned rate);

/*
 * Converts in to the sample rate `rate` with a Blackman-windowed sinc
 * (low-passed below the lower Nyquist frequency, so downsampling does not
 * alias). A no-op copy when the rates match. On success *out owns a new
 * buffer; in is untouched.
 */
int rf_pcm_resample(rf_pcm *out, const rf_pcm *in, unsigned rate);

void rf_pcm_dispose(rf_pcm *p);

#endif
