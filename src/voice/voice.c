/*
 * voice.c - spoken commands with PocketSphinx (Debian's 5prealpha build,
 * the 0.8-style API): an energy endpointer, two searches, a confidence.
 *
 * Why two searches. A grammar decoder always returns the grammar path
 * nearest to what it heard, so "stop the car" comes out as some command.
 * Each utterance is therefore decoded a second time by a free loop of the
 * model's 39 phones. Every command path is also a path of the phone loop
 * (the same triphones, one phone a word), so the loop always scores at
 * least as well; what tells a command from other speech is by how much.
 * That difference, per frame of the command's words, is a log-likelihood
 * ratio r, about 0 or below (the loop's beam and word insertion penalty
 * leave it a little room above): near 0 when the command's phones are
 * about the best explanation of the audio, far below on other speech,
 * which the grammar can only cover with the wrong phones. It is taken for the utterance and
 * for each word of the command on its own frames, and the worst counts, so
 * "start the engine" does not pass as "start recording" on the strength of
 * "start". ps_get_prob() gives nothing here:
 * with a grammar of disjoint phrases the lattice has no competitors and
 * the posterior of the best path is always 1.
 *
 * The two scores are comparable only because of four settings:
 *   - -compallsen yes: PocketSphinx scores each frame relative to the best
 *     senone it evaluated, and otherwise evaluates only the senones its
 *     search has active, a different set in each search; the difference
 *     of two such path scores is not a likelihood ratio at all (a short
 *     command could score above a phone loop that fits the audio better).
 *     With every senone evaluated both passes share one reference a frame.
 *   - -silprob 1: the silence word is free. Its default price (0.005, times
 *     the language weight 6.5: 34 nats a silence) was paid by the grammar
 *     at both ends of every utterance but avoided by the phone loop, which
 *     covers silence with stop closures; that alone took 1.7 nats a frame
 *     off a padded one-syllable command, and made the confidence depend on
 *     how much silence the endpointer kept.
 *   - a noise floor (voice_floor): espeak-ng and sox write digital zeros
 *     (leading and trailing silence, stop closures, padding), and with
 *     dithering off the front end turns a zero frame into its log floor,
 *     features no training recording has. Batch CMN then shifts every
 *     frame, and the silence model swallows the quiet end of a word: the
 *     "n" of "down", leaving "up" as the best command. PocketSphinx's own
 *     -dither draws from one generator for the whole process (the two
 *     passes would see different audio); instead each utterance gets the
 *     same pseudo-random white noise, only as much as lifts its quietest
 *     10 ms to about -64 dBFS, so a microphone's own noise is left alone.
 *   - ps_start_stream before each pass: ps_start_utt keeps the front end's
 *     noise estimate (-remove_noise), so each pass started from what the
 *     one before left, and the same audio decoded twice scored differently.
 *
 * Why an own endpointer. The model's feature parameters ask for batch
 * cepstral mean normalisation, so an utterance is decoded whole; cutting
 * it ourselves, with 100 ms of context around the speech, keeps long
 * silences (and the digital zeros of padded files) out of the mean, makes
 * every decode independent of what came before (deterministic), and gives
 * both passes exactly the same frames.
 */
#include "reflecta/voice.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <pocketsphinx.h>
#include <sphinxbase/err.h>
#include <sphinxbase/fsg_model.h>
#include <sphinxbase/jsgf.h>
#include <sphinxbase/logmath.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"
#include "voice_impl.h"
#include "wav.h"

#ifndef RF_POCKETSPHINX_MODELDIR
#define RF_POCKETSPHINX_MODELDIR "/usr/share/pocketsphinx/model"
#endif

/* ---- the command table and the grammar ---- */

static const struct {
    const char *text, *name, *confirm;
} voice_commands[RF_VOICE_COMMAND_COUNT] = {
    {"", "none", ""},
    {"start recording", "start_recording", "recording"},
    {"stop recording", "stop_recording", "stopped"},
    {"mark", "mark", "marked"},
    {"cancel take", "cancel_take", "take cancelled"},
    {"body", "body", "body"},
    {"face", "face", "face"},
    {"forward", "forward", "forward"},
    {"backward", "backward", "backward"},
    {"up", "up", "up"},
    {"down", "down", "down"},
    {"left", "left", "left"},
    {"right", "right", "right"},
};

/* The phrases of voice_commands, in the same order (test_voice checks). */
static const char voice_jsgf[] =
    "#JSGF V1.0;\n"
    "grammar reflecta;\n"
    "public <command> = start recording | stop recording | mark | cancel take\n"
    "                 | body | face | forward | backward | up | down | left | right;\n";

/* The CMU phone set of the US English model and its dictionary. */
static const char *const voice_phones[] = {
    "AA", "AE", "AH", "AO", "AW", "AY", "B",  "CH", "D", "DH", "EH", "ER", "EY",
    "F",  "G",  "HH", "IH", "IY", "JH", "K",  "L",  "M", "N",  "NG", "OW", "OY",
    "P",  "R",  "S",  "SH", "T",  "TH", "UH", "UW", "V", "W",  "Y",  "Z",  "ZH",
};
#define VOICE_PHONE_COUNT (sizeof voice_phones / sizeof voice_phones[0])

/*
 * The confidence is sigmoid(VOICE_CONF_SLOPE * (r - VOICE_CONF_CENTER)), r
 * the log-likelihood ratio of the command over the phone loop in nats a
 * frame (see the top of this file). The centre is where 0.5, the default
 * threshold, falls: the command's words may explain the audio this much
 * worse than the best phone sequence does. On 13 espeak-ng voices and
 * speeds (it_voice_words.sh has three) the 12 commands came to -3.7 ...
 * +2.2, the worst always "up" (two phones, both of which espeak-ng says
 * unlike the model); "stop the car", "hello world" and "banana" to -4.1
 * and below, except in three fast or variant voices that hear "banana" or
 * "hello world" as a command at -3.8 ... -3.5. Natural speech fits the
 * word models better than synthetic speech does, so a stricter threshold
 * may suit a real microphone.
 */
#define VOICE_CONF_SLOPE  2.0
#define VOICE_CONF_CENTER (-4.0)
/* Frames below which the ratio is not divided further (short words). */
#define VOICE_MIN_FRAMES 10
/* The noise floor an utterance is lifted to: mean square of a 10 ms frame
 * (RMS 20.6 of 32768, -64 dBFS). */
#define VOICE_FLOOR_MS (20.6 * 20.6)

void rf_voice_options_init(rf_voice_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->threshold = 0.5f;
}

const char *rf_voice_default_hmm(void)
{
    return RF_POCKETSPHINX_MODELDIR "/en-us/en-us";
}

const char *rf_voice_default_dict(void)
{
    return RF_POCKETSPHINX_MODELDIR "/en-us/cmudict-en-us.dict";
}

const char *rf_voice_grammar(void)
{
    return voice_jsgf;
}

const char *rf_voice_command_text(rf_voice_command c)
{
    return (unsigned)c < RF_VOICE_COMMAND_COUNT ? voice_commands[c].text : "";
}

const char *rf_voice_command_name(rf_voice_command c)
{
    return (unsigned)c < RF_VOICE_COMMAND_COUNT ? voice_commands[c].name : "none";
}

const char *rf_voice_command_confirmation(rf_voice_command c)
{
    return (unsigned)c < RF_VOICE_COMMAND_COUNT ? voice_commands[c].confirm : "";
}

/* ---- create / free ---- */

static int voice_file_exists(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    fclose(f);
    return 1;
}

/*
 * Installs a JSGF grammar as search `name`. (Not ps_set_jsgf_string: the
 * Debian build leaks the parsed grammar there.)
 */
static int voice_set_grammar(rf_voice *v, const char *name, const char *jsgf)
{
    fsg_model_t *fsg =
        jsgf_read_string(jsgf, ps_get_logmath(v->ps), cmd_ln_float32_r(v->config, "-lw"));
    if (!fsg)
        return -1;
    int rc = ps_set_fsg(v->ps, name, fsg);
    fsg_model_free(fsg); /* the search keeps its own reference */
    return rc < 0 ? -1 : 0;
}

/* Adds the phone words "ph_aa" ... and the phone-loop grammar. */
static int voice_add_phone_loop(rf_voice *v)
{
    char jsgf[2048];
    size_t at = (size_t)snprintf(jsgf, sizeof jsgf,
                                 "#JSGF V1.0;\ngrammar phones;\npublic <phones> = <phone>+;\n"
                                 "<phone> = ");
    for (size_t i = 0; i < VOICE_PHONE_COUNT; i++) {
        char word[16];
        snprintf(word, sizeof word, "ph_%s", voice_phones[i]);
        if (ps_add_word(v->ps, word, voice_phones[i], i + 1 == VOICE_PHONE_COUNT) < 0)
            return rf_error_set(RF_EINVAL, v->opt.hmm, 0, 0,
                                "the acoustic model has no phone %s (an English CMU-phone "
                                "model is needed)",
                                voice_phones[i]);
        at += (size_t)snprintf(jsgf + at, sizeof jsgf - at, "%s%s", i ? " | " : "", word);
    }
    snprintf(jsgf + at, sizeof jsgf - at, ";\n");
    if (voice_set_grammar(v, "phones", jsgf) < 0)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "PocketSphinx refused the phone loop");
    return 0;
}

int rf_voice_create(rf_voice **out, const rf_voice_options *opt)
{
    int err = 0;
    rf_voice_options o;
    if (opt)
        o = *opt;
    else
        rf_voice_options_init(&o);
    if (!o.hmm)
        o.hmm = rf_voice_default_hmm();
    if (!o.dict)
        o.dict = rf_voice_default_dict();
    if (!(o.threshold >= 0.0f && o.threshold <= 1.0f))
        return rf_error_set(RF_ERANGE, NULL, 0, 0, "voice threshold %g is not in 0..1",
                            (double)o.threshold);
    char mdef[4096];
    snprintf(mdef, sizeof mdef, "%s/mdef", o.hmm);
    if (!voice_file_exists(mdef))
        return rf_error_set(RF_ENOTFOUND, o.hmm, 0, 0,
                            "no PocketSphinx acoustic model here (install pocketsphinx-en-us)");
    if (!voice_file_exists(o.dict))
        return rf_error_set(RF_ENOTFOUND, o.dict, 0, 0,
                            "no pronunciation dictionary (install pocketsphinx-en-us)");

    rf_voice *v = calloc(1, sizeof *v);
    if (!v)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for the voice decoder");
    v->opt = o;
    v->floor_db = EP_ABS_DB - EP_REL_DB;
    atomic_init(&v->stop, 0);
    atomic_init(&v->running, 0);

    /* PocketSphinx logs through one process-wide handle. */
    err_set_logfp(o.verbose ? stderr : NULL);
    /* -compallsen and -silprob make the two passes' scores comparable, and
     * -dither is voice_floor's job: see the top of this file. */
    v->config = cmd_ln_init(NULL, ps_args(), TRUE, "-hmm", o.hmm, "-dict", o.dict, "-samprate",
                            "16000", "-remove_silence", "no", "-dither", "no", "-compallsen", "yes",
                            "-silprob", "1.0", NULL);
    if (!v->config) {
        err = rf_error_set(RF_EINVAL, NULL, 0, 0, "PocketSphinx refused its configuration");
        goto done;
    }
    v->ps = ps_init(v->config);
    if (!v->ps) {
        err = rf_error_set(RF_EIO, o.hmm, 0, 0,
                           "PocketSphinx could not load the model (run with --verbose to see why)");
        goto done;
    }
    if ((err = voice_add_phone_loop(v)) < 0)
        goto done;
    if (voice_set_grammar(v, "commands", voice_jsgf) < 0) {
        err = rf_error_set(RF_EINVAL, o.dict, 0, 0,
                           "PocketSphinx refused the command grammar (a word missing from the "
                           "dictionary?)");
        goto done;
    }
    v->nats_per_unit = log(logmath_get_base(ps_get_logmath(v->ps))) * 1024.0;
done:
    if (err < 0) {
        rf_voice_free(v);
        return err;
    }
    *out = v;
    return 0;
}

void rf_voice_free(rf_voice *v)
{
    if (!v)
        return;
    if (v->thread_on)
        rf_voice_listen_stop(v);
    if (v->ps)
        ps_free(v->ps);
    if (v->config)
        cmd_ln_free_r(v->config);
    free(v->utt);
    free(v->dec);
    free(v->cmd_segs.items);
    free(v->phone_segs.items);
    free(v);
}

/* ---- decoding one utterance ---- */

/*
 * One pass over the utterance with a search: 1 with a path, 0 without.
 * The path's segments go to *segs.
 */
static int voice_pass(rf_voice *v, const char *search, const int16_t *s, size_t n, int32_t *score,
                      voice_seg_list *segs, char *text, size_t cap)
{
    int32 sc = 0;
    segs->count = 0;
    /* ps_start_stream resets the front end's noise estimate, which
     * ps_start_utt keeps: without it each pass would start from what the
     * previous one left, and no two decodes of the same audio would agree. */
    if (ps_set_search(v->ps, search) < 0 || ps_start_stream(v->ps) < 0 || ps_start_utt(v->ps) < 0)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "PocketSphinx cannot start search %s", search);
    int rc = ps_process_raw(v->ps, s, n, FALSE, TRUE);
    if (ps_end_utt(v->ps) < 0 || rc < 0)
        return rf_error_set(RF_EIO, NULL, 0, 0, "PocketSphinx failed to decode an utterance");
    const char *hyp = ps_get_hyp(v->ps, &sc);
    if (!hyp || !*hyp)
        return 0;
    if (text)
        snprintf(text, cap, "%s", hyp);
    *score = (int32_t)sc;
    for (ps_seg_t *seg = ps_seg_iter(v->ps); seg; seg = ps_seg_next(seg)) {
        const char *w = ps_seg_word(seg);
        int sf = 0, ef = -1;
        int32 ascr = 0, lscr = 0, lback = 0;
        ps_seg_frames(seg, &sf, &ef);
        ps_seg_prob(seg, &ascr, &lscr, &lback);
        if (ef < sf)
            continue;
        if (segs->count == segs->cap) {
            size_t c = segs->cap ? 2 * segs->cap : 32;
            voice_seg *items = realloc(segs->items, c * sizeof *items);
            if (!items) {
                ps_seg_free(seg);
                return rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for a decoded path");
            }
            segs->items = items;
            segs->cap = c;
        }
        voice_seg *g = &segs->items[segs->count++];
        g->sf = sf;
        g->ef = ef;
        g->ascr = (int32_t)ascr;
        g->word = w && w[0] != '<' && w[0] != '[' && w[0] != '+' && w[0] != '(';
    }
    return 1;
}

/* Frames of the words (not silences or fillers) of a path. */
static int voice_word_frames(const voice_seg_list *segs)
{
    int frames = 0;
    for (size_t i = 0; i < segs->count; i++)
        if (segs->items[i].word)
            frames += segs->items[i].ef - segs->items[i].sf + 1;
    return frames;
}

/*
 * The acoustic score the phone loop gives frames sf..ef: its segments'
 * scores, a segment cut by the range counted pro rata.
 */
static double voice_phone_score(const voice_seg_list *phones, int sf, int ef)
{
    double sum = 0.0;
    for (size_t i = 0; i < phones->count; i++) {
        const voice_seg *p = &phones->items[i];
        int lo = p->sf > sf ? p->sf : sf, hi = p->ef < ef ? p->ef : ef;
        if (hi >= lo)
            sum += (double)p->ascr * (double)(hi - lo + 1) / (double)(p->ef - p->sf + 1);
    }
    return sum;
}

static int voice_report(rf_voice *v, const rf_voice_event *ev)
{
    if (!ev->accepted && !v->opt.report_rejected)
        return 0;
    if (v->opt.callback)
        v->opt.callback(v->opt.user, ev);
    if (v->collect && !v->collect_err) {
        rf_voice_event_list *l = v->collect;
        rf_voice_event *items = realloc(l->items, (l->count + 1) * sizeof *items);
        if (!items) {
            v->collect_err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for voice events");
            return 1;
        }
        items[l->count++] = *ev;
        l->items = items;
    }
    return 1;
}

/*
 * Copies the utterance to v->dec with white noise added, just enough to
 * bring its quietest 10 ms frame up to VOICE_FLOOR_MS (none when it is
 * already there, as with a microphone's own noise). The noise is the same
 * pseudo-random sequence for every utterance (a 32-bit LCG, triangular
 * distribution), so a decode depends on nothing but its audio.
 */
static int voice_floor(rf_voice *v, const int16_t *s, size_t n)
{
    if (n > v->dec_cap) {
        int16_t *d = realloc(v->dec, n * sizeof *d);
        if (!d)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for an utterance");
        v->dec = d;
        v->dec_cap = n;
    }
    double quietest = -1.0;
    for (size_t at = 0; at < n; at += EP_FRAME) {
        size_t len = n - at < EP_FRAME ? n - at : EP_FRAME;
        double e = 0.0;
        for (size_t i = 0; i < len; i++)
            e += (double)s[at + i] * (double)s[at + i];
        if (quietest < 0.0 || e / (double)len < quietest)
            quietest = e / (double)len;
    }
    double add = VOICE_FLOOR_MS - quietest;
    /* The difference of two uniform variates on [0, 1) has variance 1/6. */
    double amp = add > 0.0 ? sqrt(6.0 * add) : 0.0;
    uint32_t state = 0x2545f491u;
    for (size_t i = 0; i < n; i++) {
        double x = s[i];
        if (amp > 0.0) {
            state = state * 1664525u + 1013904223u;
            double a = (double)(state >> 8) / 16777216.0;
            state = state * 1664525u + 1013904223u;
            double b = (double)(state >> 8) / 16777216.0;
            x = round(x + amp * (a - b));
        }
        v->dec[i] = (int16_t)(x > 32767.0 ? 32767.0 : x < -32768.0 ? -32768.0 : x);
    }
    return 0;
}

static int voice_decode(rf_voice *v, const int16_t *samples, size_t n, uint64_t at)
{
    rf_voice_event ev;
    memset(&ev, 0, sizeof ev);
    ev.time_s = (double)at / RF_VOICE_RATE;
    ev.end_s = (double)(at + n) / RF_VOICE_RATE;

    int rc = voice_floor(v, samples, n);
    if (rc < 0)
        return rc;
    const int16_t *s = v->dec;

    rc = voice_pass(v, "commands", s, n, &ev.score, &v->cmd_segs, ev.text, sizeof ev.text);
    if (rc < 0)
        return rc;
    if (rc == 0)
        return voice_report(v, &ev); /* no grammar path: confidence 0 */
    rc = voice_pass(v, "phones", s, n, &ev.phone_score, &v->phone_segs, NULL, 0);
    if (rc < 0)
        return rc;
    for (int c = 1; c < RF_VOICE_COMMAND_COUNT; c++)
        if (strcmp(ev.text, voice_commands[c].text) == 0)
            ev.command = (rf_voice_command)c;
    if (rc == 1) {
        /* The utterance as a whole, per frame of the command's words ... */
        int frames = voice_word_frames(&v->cmd_segs);
        double r = (double)(ev.score - ev.phone_score) * v->nats_per_unit /
                   (double)(frames > VOICE_MIN_FRAMES ? frames : VOICE_MIN_FRAMES);
        /* ... and each word against the phone loop on its own frames. */
        for (size_t i = 0; i < v->cmd_segs.count; i++) {
            const voice_seg *w = &v->cmd_segs.items[i];
            if (!w->word)
                continue;
            int len = w->ef - w->sf + 1;
            double rw = ((double)w->ascr - voice_phone_score(&v->phone_segs, w->sf, w->ef)) *
                        v->nats_per_unit /
                        (double)(len > VOICE_MIN_FRAMES ? len : VOICE_MIN_FRAMES);
            if (rw < r)
                r = rw;
        }
        ev.confidence = (float)(1.0 / (1.0 + exp(-VOICE_CONF_SLOPE * (r - VOICE_CONF_CENTER))));
    }
    /* No phone-loop path (never seen): stay conservative, confidence 0. */
    ev.accepted = ev.command != RF_VOICE_NONE && ev.confidence >= v->opt.threshold;
    if (!ev.accepted)
        ev.command = RF_VOICE_NONE;
    return voice_report(v, &ev);
}

/* ---- the endpointer ---- */

static int voice_utt_append(rf_voice *v, const int16_t *s, size_t n)
{
    if (v->utt_len + n > v->utt_cap) {
        /* The longest utterance fits at once; grow further only if asked. */
        size_t cap = (size_t)(EP_MAX_FRAMES + EP_RING + 1) * EP_FRAME;
        if (cap < v->utt_len + n)
            cap = 2 * (v->utt_len + n);
        int16_t *u = realloc(v->utt, cap * sizeof *u);
        if (!u)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "no memory for an utterance");
        v->utt = u;
        v->utt_cap = cap;
    }
    memcpy(v->utt + v->utt_len, s, n * sizeof *s);
    v->utt_len += n;
    return 0;
}

/* Decodes the utterance in progress (if it had enough speech) and goes idle. */
static int voice_end_utterance(rf_voice *v)
{
    int rc = 0;
    if (v->loud_frames >= EP_MIN_SPEECH) {
        size_t end = v->speech_end + (size_t)EP_MARGIN * EP_FRAME;
        rc = voice_decode(v, v->utt, end < v->utt_len ? end : v->utt_len, v->utt_pos);
    }
    v->in_speech = 0;
    v->utt_len = 0;
    v->run = v->quiet = v->loud_frames = 0;
    v->ring_len = 0;
    return rc;
}

static int voice_frame(rf_voice *v, const int16_t *f)
{
    double e = 0.0;
    for (int i = 0; i < EP_FRAME; i++)
        e += (double)f[i] * (double)f[i];
    double db = 10.0 * log10(e / EP_FRAME + 1.0);
    double thr = v->floor_db + EP_REL_DB > EP_ABS_DB ? v->floor_db + EP_REL_DB : EP_ABS_DB;
    int loud = db > thr;
    int rc = 0, err;

    if (!v->in_speech) {
        /* Follow the noise floor down fast and up slowly, so a short
         * onset barely moves it but a lasting hum is learned in seconds. */
        v->floor_db += (db < v->floor_db ? 0.2 : 0.01) * (db - v->floor_db);
        memcpy(v->ring[v->ring_head], f, sizeof v->ring[0]);
        v->ring_head = (v->ring_head + 1) % EP_RING;
        if (v->ring_len < EP_RING)
            v->ring_len++;
        v->run = loud ? v->run + 1 : 0;
        if (v->run < EP_START)
            return 0;
        /* Speech: the utterance starts with the ring (context + onset). */
        v->in_speech = 1;
        v->utt_len = 0;
        v->utt_pos = v->pos + EP_FRAME - (uint64_t)v->ring_len * EP_FRAME;
        for (size_t i = 0; i < v->ring_len; i++) {
            size_t k = (v->ring_head + EP_RING - v->ring_len + i) % EP_RING;
            if ((err = voice_utt_append(v, v->ring[k], EP_FRAME)) < 0)
                return err;
        }
        v->loud_frames = EP_START;
        v->speech_end = v->utt_len;
        v->quiet = 0;
        return 0;
    }
    if ((err = voice_utt_append(v, f, EP_FRAME)) < 0)
        return err;
    if (loud) {
        v->loud_frames++;
        v->speech_end = v->utt_len;
        v->quiet = 0;
    } else {
        v->quiet++;
    }
    if (v->quiet >= EP_HANGOVER || v->utt_len >= (size_t)EP_MAX_FRAMES * EP_FRAME)
        rc = voice_end_utterance(v);
    return rc;
}

int rf__voice_feed_impl(rf_voice *v, const int16_t *samples, size_t n)
{
    int events = 0, rc;
    while (n > 0) {
        size_t take = EP_FRAME - v->part_len;
        if (take > n)
            take = n;
        memcpy(v->part + v->part_len, samples, take * sizeof *samples);
        v->part_len += take;
        samples += take;
        n -= take;
        if (v->part_len < EP_FRAME)
            break;
        rc = voice_frame(v, v->part);
        v->pos += EP_FRAME;
        v->part_len = 0;
        if (rc < 0)
            return rc;
        events += rc;
    }
    return events;
}

int rf_voice_feed(rf_voice *v, const int16_t *samples, size_t n)
{
    if (!v || (!samples && n))
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "rf_voice_feed: no decoder or samples");
    if (v->thread_on)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "rf_voice_feed: the listen thread feeds it");
    return rf__voice_feed_impl(v, samples, n);
}

int rf__voice_flush_impl(rf_voice *v)
{
    int err;
    if (v->in_speech && v->part_len) {
        if ((err = voice_utt_append(v, v->part, v->part_len)) < 0)
            return err;
    }
    v->pos += v->part_len;
    v->part_len = 0;
    return v->in_speech ? voice_end_utterance(v) : 0;
}

int rf_voice_flush(rf_voice *v)
{
    if (v->thread_on)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "rf_voice_flush: the listen thread feeds it");
    return rf__voice_flush_impl(v);
}
