/**
 * @file
 * sys/source.h - the extender's side of source.h: a new kind of live
 * source implements rf_source_ops and wraps its state with
 * rf_source_create; the built-in network modules are opened here too.
 */
#ifndef REFLECTA_SYS_SOURCE_H
#define REFLECTA_SYS_SOURCE_H

#include <stddef.h>
#include <stdint.h>

#include "reflecta/common.h"
#include "reflecta/source.h"
#include "reflecta/take.h"

RF_BEGIN_DECL

/** What a source module implements (see source.c and source_osc.c). */
typedef struct {
    const char *name; /**< the source's kind ("synthetic", "vmc", ...) */
    /** Descriptor to poll for POLLIN, or -1. */
    int (*fd)(void *impl);
    /** CLOCK_MONOTONIC (ns) at which poll should be called next, or -1. */
    int64_t (*due_ns)(void *impl);
    /** 1: a frame in *frame; 0: nothing now; RF_ECLOSED: the source ended
     * (a replay reached its end); other <0: an error (detail set). */
    int (*poll)(void *impl, rf_frame *frame, int64_t now_ns);
    /** Counters for the status line: messages taken, messages rejected. */
    void (*counts)(void *impl, uint64_t *accepted, uint64_t *rejected);
    void (*free)(void *impl); /**< frees impl */
    /** Optional: one line for the summary about what the source took or
     * left (vmc: the blend-shape names it did not know), "" for nothing. */
    void (*note)(void *impl, char *buf, size_t size);
    /** Optional: playback controls (rf_source_play), for a source that has
     * them (replay); NULL for the others. 0 or <0. */
    int (*play)(void *impl, rf_play_op op, int64_t t_us, int64_t now_ns, rf_play_state *state);
} rf_source_ops;

/** Wraps a module's impl (taken over, freed with ops->free) with meta. */
RF_EXTERN int rf_source_create(rf_source **out, const rf_source_ops *ops, void *impl,
                               const rf_take_meta *meta, const char *spec);

/**
 * Appends a face channel named name to src's metadata (a custom or mixed
 * face set only), for a name a source meets mid-stream: frames from then
 * on carry its weight at the returned index, and the server tells its
 * recording (rf_writer_add_face_channels) and its clients. RF_ERANGE when
 * RF_MAX_FACE_CHANNELS are there, RF_EINVAL for an empty or over-long
 * (39+ bytes) name, one the set has, or a fixed set.
 */
RF_EXTERN int rf_source_add_face_channel(rf_source *src, const char *name);

/** The network modules (source_osc.c); spec is what follows the prefix. */
RF_EXTERN int rf_source_open_kinect_osc(rf_source **out, const char *spec);
/** Opens a VMC protocol input on spec ([HOST:]PORT) into *out (rf_source_free). 0, or RF_EINVAL /
 * RF_EIO naming the address. */
RF_EXTERN int rf_source_open_vmc(rf_source **out, const char *spec);

RF_END_DECL

#endif
