/*
 * server_source.c - the live server's source: opened (and reopened after
 * a failure), polled for the frames due, each frame recorded as it came,
 * filtered, and sent to the clients and VMC out; held while fewer clients
 * than --wait-clients are there.
 */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "reflecta/error.h"
#include "reflecta/filter.h"
#include "reflecta/format.h"
#include "reflecta/protocol.h"
#include "reflecta/server.h"
#include "reflecta/source.h"
#include "reflecta/transport.h"
#include "reflecta/version.h"
#include "reflecta/vmc_out.h"
#include "reflecta/sys/error.h"

#include "server_impl.h"
#include "token.h"

/* ================================================================
 * the source
 * ================================================================ */

int rf__server_open_source(rf_server *s, int64_t now)
{
    rf_source *src = NULL;
    if (rf_source_open(&src, s->source_spec) < 0) {
        s->st.source_errors++;
        rf__server_log_error(s, "source");
        s->source_retry_ns = now + (int64_t)(s->opt.retry_s * 1e9);
        return -1;
    }
    const rf_take_meta *m = rf_source_meta(src);
    if (s->frame_ready && m->joint_count != s->meta.joint_count) {
        rf_frame_dispose(&s->frame);
        s->frame_ready = 0;
    }
    if (!s->frame_ready) {
        if (rf_frame_init(&s->frame, m->joint_count) < 0) {
            rf_source_free(src);
            return -1;
        }
        s->frame_ready = 1;
    }
    s->meta = *m;
    s->source = src;
    rf__server_make_hello(s);
    if (s->hello && s->nclients)
        rf__server_broadcast(s, s->hello); /* the stream's metadata may have changed */
    rf__server_log(s, "source %s (%s)", rf_source_spec(src), s->meta.source);
    return 0;
}

void rf__server_close_source(rf_server *s)
{
    rf_source_free(s->source);
    s->source = NULL;
}

/*
 * The source met face channels mid-stream (a VMC sender's own blend
 * shapes, rf_source_add_face_channel): the stream's metadata gains them,
 * the recording adds them to its take (.mocap; another format keeps the
 * channels it began with, and says so) and the clients get the new Hello.
 */
static void face_channels_grew(rf_server *s, const rf_take_meta *m)
{
    size_t first = s->meta.face_channel_count;
    for (size_t i = first; i < m->face_channel_count; i++)
        memcpy(s->meta.face_channel_names[i], m->face_channel_names[i],
               sizeof s->meta.face_channel_names[i]);
    s->meta.face_channel_count = m->face_channel_count;
    if (s->writer && rf_writer_add_face_channels(s->writer, &s->meta) < 0)
        rf__server_log_error(s, "recording: face channels not added");
    rf__server_make_hello(s);
    if (s->hello && s->nclients)
        rf__server_broadcast(s, s->hello);
}

static void process_frame(rf_server *s, int64_t left_ns)
{
    rf_frame *f = &s->frame;
    const rf_take_meta *sm = s->source ? rf_source_meta(s->source) : NULL;
    if (sm && sm->face_channel_count > s->meta.face_channel_count &&
        sm->face_channel_count <= RF_MAX_FACE_CHANNELS)
        face_channels_grew(s, sm);
    /* The recording keeps the frame as the source gave it, so a take can be
     * smoothed offline later; clients and VMC get the filtered stream. */
    rf__server_record_frame(s, f);
    if (s->chain && rf_chain_apply(s->chain, f) < 0)
        s->st.bad_input++;
    rf_message m;
    rf_message_init(&m, RF_MSG_FRAME);
    m.seq = s->st.frames;
    m.send_mono_ns = left_ns;
    rf__server_note_frame(s, f->t_us, left_ns);
    s->st.frames++;
    s->last_frame_ns = left_ns;
    if (!s->first_frame_ns) {
        s->first_frame_ns = left_ns;
        s->first_t_us = f->t_us;
    }
    msg_t *msg = s->nclients ? rf__server_encode(s, &m, f, &s->meta) : NULL;
    if (msg) {
        rf__server_broadcast(s, msg);
        rf__server_msg_release(msg);
        /* From the source to the last client's socket: our share of the latency. */
        int64_t d = rf_protocol_mono_ns() - left_ns;
        s->fanout_sum_ns += d;
        s->fanout_n++;
        if (d > s->fanout_max_ns)
            s->fanout_max_ns = d;
    }
    if (s->vmc) {
        unsigned long long before = rf_vmc_out_count(s->vmc);
        if (rf_vmc_out_send(s->vmc, f, &s->meta) < 0 && s->st.vmc_errors++ == 0)
            rf__server_log_error(s, "VMC out (further errors are counted)");
        s->st.vmc_bundles += rf_vmc_out_count(s->vmc) - before;
    }
}

static int authed_clients(const rf_server *s)
{
    int n = 0;
    for (size_t i = 0; i < s->nclients; i++)
        n += s->clients[i]->authed && s->clients[i]->hello;
    return n;
}

/* The source waits (its clock does not start) until enough clients are there. */
int rf__server_source_held(const rf_server *s)
{
    return s->opt.wait_clients > 0 && !s->started && authed_clients(s) < s->opt.wait_clients;
}

void rf__server_pump_source(rf_server *s)
{
    if (!s->source || rf__server_source_held(s))
        return;
    if (!s->started) {
        s->started = 1;
        if (s->opt.record_path && !s->writer && s->st.recordings == 0)
            rf_server_record_start(s, NULL);
    }
    for (int k = 0; k < 64 && !s->stop; k++) {
        int64_t now = rf_protocol_mono_ns();
        int rc = rf_source_poll(s->source, &s->frame, now);
        if (rc == 0)
            return;
        if (rc < 0) {
            if (rc == RF_ECLOSED) {
                rf__server_log(s, "source %s ended", rf_source_spec(s->source));
                s->source_ended = 1;
                if (s->opt.stop_at_end)
                    s->stop = 1;
            } else {
                s->st.source_errors++;
                rf__server_log_error(s, "source failed");
                s->source_retry_ns = now + (int64_t)(s->opt.retry_s * 1e9);
            }
            rf__server_close_source(s);
            return;
        }
        int64_t left = rf_protocol_mono_ns();
        if (s->opt.duration_s > 0 && s->first_frame_ns &&
            (double)(s->frame.t_us - s->first_t_us) >= s->opt.duration_s * 1e6 - 0.5) {
            s->stop = 1;
            return;
        }
        process_frame(s, left);
        if (s->opt.max_frames && s->st.frames >= s->opt.max_frames)
            s->stop = 1;
    }
}
