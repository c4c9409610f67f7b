/**
 * @file
 * source.h - live frame sources behind one interface.
 *
 * A source yields frames when they are due (a clock-driven source:
 * synthetic, replay) or when its descriptor is readable (a network source:
 * kinect-osc, vmc). The caller owns the loop: it polls rf_source_fd for
 * POLLIN, waits at most until rf_source_due_ns, then calls rf_source_poll
 * until it returns 0. Nothing here blocks. A new kind of source plugs in
 * through reflecta/sys/source.h.
 *
 * Specs (rf_source_open):
 *   synthetic[:OPT,...]    a deterministic moving figure with a face and
 *                          Kinect-like noise (the default). Options:
 *                          bodies=N (1..6), fps=F (30), seed=S, noise=M
 *                          (metres, 0.002), face=0|1
 *   replay:FILE[,OPT...]   any readable take (rf_reader_open) at its real
 *                          pace; speed=X (1; 0 = as fast as possible), loop;
 *                          it pauses, resumes and seeks (rf_source_play)
 *   kinect-osc:[HOST:]PORT KinectV2-OSC messages over UDP (HOST 127.0.0.1)
 *   vmc:[HOST:]PORT        VMC protocol input over UDP (HOST 127.0.0.1)
 */
#ifndef REFLECTA_SOURCE_H
#define REFLECTA_SOURCE_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

/** A live source of frames (opaque; rf_source_open, rf_source_free). */
typedef struct rf_source rf_source;

/**
 * Opens a source from its spec. On success *out owns it (rf_source_free);
 * on failure (a bad spec, an unreadable file, a port in use) *out is
 * untouched and the error detail names the problem.
 */
RF_EXTERN int rf_source_open(rf_source **out, const char *spec);

/** The stream's metadata (joint set, face channels, nominal fps). */
RF_EXTERN const rf_take_meta *rf_source_meta(const rf_source *src);
/** The spec the source was opened with. */
RF_EXTERN const char *rf_source_spec(const rf_source *src);
/** The source's name ("synthetic", "kinect-osc", ...); valid while src lives. */
RF_EXTERN const char *rf_source_name(const rf_source *src);
/** The descriptor to poll for POLLIN, or -1 when the source has none (a clock source). */
RF_EXTERN int rf_source_fd(const rf_source *src);
/** CLOCK_MONOTONIC (ns) when rf_source_poll should be called next, or -1: when its descriptor is
 * readable. */
RF_EXTERN int64_t rf_source_due_ns(const rf_source *src);
/** Fills frame (initialized for rf_source_meta(src)->joint_count joints);
 * see rf_source_ops.poll for the return values. */
RF_EXTERN int rf_source_poll(rf_source *src, rf_frame *frame, int64_t now_ns);
/** Messages taken and rejected so far (for the status line). */
RF_EXTERN void rf_source_counts(const rf_source *src, uint64_t *accepted, uint64_t *rejected);
/** The source's note for the summary (rf_source_ops.note), "" when none. */
RF_EXTERN void rf_source_note(const rf_source *src, char *buf, size_t size);
/** What rf_source_play does. */
typedef enum {
    RF_PLAY_QUERY = 0,  /**< nothing: the state only */
    RF_PLAY_PAUSE = 1,  /**< hold: no frame until resumed or seeked */
    RF_PLAY_RESUME = 2, /**< play on at the source's pace from the next frame */
    RF_PLAY_SEEK = 3    /**< to the first frame at or after t_us (the take's time, clamped to it) */
} rf_play_op;

/** A source's play state (rf_source_play). */
typedef struct {
    int paused;          /**< 1 while paused */
    int64_t t_us;        /**< the take's time of the next frame, microseconds */
    int64_t stream_us;   /**< the next frame's time in the stream (its t_us) */
    int64_t start_us;    /**< the take's time of its first frame */
    int64_t duration_us; /**< the take's first to last frame, microseconds */
} rf_play_state;

/**
 * Pauses, resumes or seeks a source that can (replay), at CLOCK_MONOTONIC
 * now_ns, and gives its play state in *state (may be NULL). A seek while
 * paused yields the frame sought once (rf_source_poll), then holds it. The
 * frames' times (t_us) only go forward: after a seek the stream goes on one
 * period after the last frame, as across a loop; state gives both times.
 * RF_EUNSUP for a source that cannot (synthetic, network sources).
 */
RF_EXTERN int rf_source_play(rf_source *src, rf_play_op op, int64_t t_us, int64_t now_ns,
                             rf_play_state *state);

/** Frees @p src and everything it owns; NULL does nothing. */
RF_EXTERN void rf_source_free(rf_source *src);

/** Joint set of a vmc: source: "Root" then Unity's 55 HumanBodyBones. */
RF_EXTERN void rf_source_vmc_meta(rf_take_meta *meta);

/** Parses "[HOST:]PORT" (HOST defaults to 127.0.0.1). 0 or RF_EINVAL. */
RF_EXTERN int rf_source_parse_host_port(const char *spec, char *host, size_t host_size, int *port);

RF_END_DECL

#endif
