/*
 * server_impl.h - the server's state and the helpers its files share:
 * server.c (the loop in named phases, sources, voice, keys, the window),
 * server_client.c (the message pool, client rings, accept, read, auth and
 * what clients send) and server_record.c (recording control and the
 * frames it writes).
 */
#ifndef REFLECTA_SERVER_IMPL_H
#define REFLECTA_SERVER_IMPL_H

#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "reflecta/filter.h"
#include "reflecta/format.h"
#include "reflecta/protocol.h"
#include "reflecta/server.h"
#include "reflecta/source.h"
#include "reflecta/transport.h"
#include "reflecta/vmc_out.h"

#include "frames_out.h"
#include "frames_window.h"
#include "server_voice.h"
#include "web.h"

#define MAX_CLIENTS 64
#define DRAIN_NS    1000000000ll
#define READ_BUDGET (8u << 20) /* bytes read from one client per loop turn */
/* Before its Hello (and the token the stream needs) a client may send this
 * much, in this long (docs/security.md). */
#define PREAUTH_BYTES 4096u
#define PREAUTH_NS    2000000000ll
/* A client's messages are Hello and Control: small. */
#define CLIENT_MAX_MESSAGE 65536u
/* All clients' input buffers together. */
#define INPUT_BUDGET (256u << 20)
/* Rendered images: at most this many pixels (4K UHD), 4 bytes each. */
#define IMAGE_MAX_PIXELS (3840ull * 2160ull)
/* Where each of the last frames of a take ends in its file: after a failed
 * write only the frames whose records reached the file are counted. */
#define REC_ENDS 8192

/* ---- shared messages ---- */

/* Encoded messages are shared by every client's ring (reference counted)
 * and recycled through a pool: a fresh heap buffer per frame costs page
 * faults, which a live loop should not pay. */
typedef struct msg_pool msg_pool;

typedef struct msg_t {
    int refs;
    size_t len, cap;
    uint8_t *data; /* length prefix + payload */
    msg_pool *pool;
    struct msg_t *next; /* in the pool */
} msg_t;

struct msg_pool {
    msg_t *free;
    size_t count;
};

/* ---- clients ---- */

typedef struct {
    rf_conn conn;
    unsigned id;
    msg_t **ring;
    size_t cap, head, count, head_off;
    uint64_t sent, dropped;
    int hello;     /* its Hello came */
    int authed;    /* the stream may flow (tcp with --token: the token came) */
    int control;   /* may change state: the token came, or a unix peer of our user */
    int read_last; /* its input was read once more after its writes failed */
    int64_t connected_ns;
    char role[32];
    uint8_t *in;
    size_t in_len, in_cap;
    const char *dead; /* why it is to be dropped (at the next reap), or NULL */
    uint64_t images;
    uint64_t win_images;
    int64_t win_start_ns;
    double fps;
    /* source frame to the first image showing it, ms (the last LAT_KEEP) */
    float *lat_ms;
    uint64_t lat_n;
    int64_t lat_last_t; /* the frame time of the last image measured */
} client;

#define LAT_KEEP  4096
#define SENT_KEEP 256

/* ---- the server ---- */

struct rf_server {
    rf_server_options opt;
    char source_spec[512];
    rf_source *source;
    int64_t source_retry_ns;
    int source_ended;
    rf_take_meta meta;
    rf_frame frame;
    int frame_ready;
    rf_chain *chain;
    rf_listener *listener;
    rf_addr addr;
    char addr_text[300];
    int wake[2];
    volatile sig_atomic_t stop;
    client *clients[MAX_CLIENTS];
    size_t nclients;
    unsigned next_id;
    size_t input_bytes;        /* all clients' input buffers */
    uint64_t image_max_pixels; /* the largest rendered image taken */
    char token[160];           /* the control token (--token, or one made here) */
    char token_file[600];      /* where a token made here is, "" if none */
    msg_t *hello;
    msg_pool pool;
    /* recording */
    rf_writer *writer;
    char rec_path[4096];
    uint64_t rec_frames;        /* frames of the take (after a failure: readable ones) */
    uint64_t rec_end[REC_ENDS]; /* frame k ends at byte rec_end[k % REC_ENDS] */
    int64_t rec_t0;
    int rec_started;
    FILE *marks;
    int rec_error;
    int rec_dirfd;       /* the recording's directory (AT_FDCWD for a path) */
    char rec_name[4096]; /* the take relative to rec_dirfd */
    int rec_overwrite;   /* the take replaced a file (its .marks may too) */
    /* stop conditions */
    int64_t start_ns, first_frame_ns, last_frame_ns;
    int64_t first_t_us;
    int started;
    int64_t status_ns;
    rf_vmc_out *vmc;
    y4m_writer y4m;
    frames_window win;
    int win_logged;      /* the first image shown was reported */
    char win_first[160]; /* what the latest image offered is, until then */
    rf_server_stats st;
    int stdin_open;
    int ran;
    int64_t fanout_sum_ns, fanout_max_ns;
    uint64_t fanout_n;
    server_voice *voice;
    int voice_started;
    rf_web *web; /* serve --web (web.c): browsers arrive as connections */
    /* when the last frames left the source, by frame time (image latency) */
    int64_t sent_t_us[SENT_KEEP], sent_ns[SENT_KEEP];
};

/* Events and the summary, one line each, to opt.log. */
void rf__server_log(rf_server *s, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* "what: " and the last error's text. */
void rf__server_log_error(rf_server *s, const char *what);
/* A message encoded once (NULL when out of memory), queued to every
 * authenticated client, and released by its owner with rf__server_msg_release. */
msg_t *rf__server_encode(rf_server *s, const rf_message *msg, const rf_frame *frame,
                         const rf_take_meta *meta);
void rf__server_broadcast(rf_server *s, msg_t *m);
void rf__server_msg_release(msg_t *m);

/* One turn of the loop (server_loop.c): poll for at most max_wait_ms (-1: as
 * long as the source allows), then every phase. <0 when poll failed. */
int rf__server_turn(rf_server *s, int max_wait_ms);
/* server_loop.c: the end-of-run summary lines to opt.log. */
void rf__server_summary(rf_server *s);

/* server_source.c: opens the source (a failure is logged and a retry
 * scheduled; <0), closes it; 1 while the source waits for --wait-clients;
 * the source tick: the frames due recorded, filtered and sent. */
int rf__server_open_source(rf_server *s, int64_t now);
void rf__server_close_source(rf_server *s);
int rf__server_source_held(const rf_server *s);
void rf__server_pump_source(rf_server *s);

/* server_client.c: a message of at least cap bytes from the pool (refs 1),
 * or NULL; the pool freed. */
msg_t *rf__server_msg_get(msg_pool *p, size_t cap);
void rf__server_msg_pool_drain(msg_pool *p);
/* The Hello every new client gets first, from the current metadata. */
void rf__server_make_hello(rf_server *s);
/* Accepts what waits on the listener (16 at most a turn). */
void rf__server_accept_clients(rf_server *s);
/* Makes conn (owned from here on) a client with a free slot; RF_ENOMEM
 * leaves conn to the caller. fuzz/fuzz_server.c hands socketpairs in. */
int rf__server_client_add(rf_server *s, const rf_conn *conn);
/* Reads and handles what the client sent. 0, or <0 to drop the client. */
int rf__server_client_read(rf_server *s, client *c);
/* Writes what the client takes now. 0, or RF_ECLOSED when it is gone. */
int rf__server_client_flush(client *c);
/* Marks a client to be dropped at the next reap; frees the dropped ones. */
void rf__server_client_kill(client *c, const char *why);
void rf__server_reap_clients(rf_server *s);
/* Closes the clients that did not get ready (Hello, token) in time. */
void rf__server_client_deadlines(rf_server *s, int64_t now);
void rf__server_client_free(client *c);
/* A frame left the source (for the latency of the images showing it). */
void rf__server_note_frame(rf_server *s, int64_t t_us, int64_t left_ns);
/* The client's image latency percentiles (ms); 0 when it has none. */
size_t rf__server_client_latency(const client *c, double *p50, double *p99);

/* server_record.c: a recording event to every client; a frame into the
 * running recording (its time from the recording's first frame). */
void rf__server_record_event(rf_server *s, rf_record_event_type type, const char *label,
                             const char *text);
void rf__server_record_frame(rf_server *s, rf_frame *f);
/* A take a client named: name in the record dir (NULL: a timestamped
 * one), opened there with O_EXCL|O_NOFOLLOW. */
int rf__server_record_start_named(rf_server *s, const char *name);
/* A Failed event (and the log line) for a take that did not start. */
void rf__server_record_failed(rf_server *s, const char *path, const char *why);

/* server_client.c: one message queued to one client and flushed. */
void rf__server_client_send(rf_server *s, client *c, msg_t *m);
/* server_play.c: a pause / resume / seek control from a client with the
 * credential, to the source; the play state to every client. And the play
 * state to one client (after its Hello), when the source has one. */
void rf__server_play_control(rf_server *s, client *c, const rf_control *ctl);
void rf__server_play_hello(rf_server *s, client *c);

#endif
