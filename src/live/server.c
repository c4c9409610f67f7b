/*
 * server.c - the live server (reflecta/server.h): its options, setup
 * (listener and control token, web, VMC out, source, filter chain, frames
 * out, voice, window), and teardown.
 *
 * Everything but the .y4m writer and the window runs on the caller's
 * thread around one poll(2), in named phases: server_loop.c. The window (frames_window.c) gets the
 * latest image through a mailbox and asks the loop to stop through the wake pipe and a flag.
 * The source and what each of its frames goes to are server_source.c's.
 *
 * Voice (server_voice.c) adds one descriptor to the poll set: what its
 * threads heard or will say arrives there, and visemes wait in its queue
 * until their time, which bounds the poll timeout. The clients (their
 * rings, reads, authentication and what they send) are server_client.c's;
 * recording control and the recording's writes are server_record.c's; the
 * state they share is in server_impl.h.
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

/* ---- logging ---- */

void rf__server_log(rf_server *s, const char *fmt, ...)
{
    if (!s->opt.log)
        return;
    va_list ap;
    fprintf(s->opt.log, "serve: ");
    va_start(ap, fmt);
    vfprintf(s->opt.log, fmt, ap);
    va_end(ap);
    fputc('\n', s->opt.log);
    fflush(s->opt.log);
}

void rf__server_log_error(rf_server *s, const char *what)
{
    char buf[1024];
    rf__server_log(s, "%s: %s", what, rf_error_format(buf, sizeof buf));
}

void rf_server_options_init(rf_server_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->queue = 64;
    opt->retry_s = 2.0;
    opt->log = stderr;
    opt->window = "auto";
    opt->voice_threshold = 0.5;
}

/* ================================================================
 * the window
 * ================================================================ */

/* Opens the window the options ask for. "auto" without a display, or when
 * the display refuses, says so in one line and goes on without; "on" fails. */
static int open_window(rf_server *s)
{
    const char *mode = s->opt.window && *s->opt.window ? s->opt.window : "auto";
    int on = strcmp(mode, "on") == 0;
    if (strcmp(mode, "off") == 0)
        return 0;
    if (!on && strcmp(mode, "auto") != 0)
        return rf_error_set(RF_EINVAL, "window", 0, 0, "auto, on or off, not '%s'", mode);
    if (!on && !rf__frames_window_have_display()) {
        rf__server_log(s, "window: none (no display: $DISPLAY and $WAYLAND_DISPLAY are unset)");
        return 0;
    }
    int err = rf__frames_window_open(&s->win, s->wake[1]);
    if (err == 0) {
        rf__server_log(s, "window: %s", s->win.driver);
        return 0;
    }
    if (on)
        return err;
    rf__server_log(s, "window: none (%s)", rf_error_last()->message);
    rf_error_clear();
    return 0;
}

/* ================================================================
 * create, run, free
 * ================================================================ */

/* The control token: --token's, or a random one written to a 0600 file of
 * the runtime dir, where clients of the same user find it (token.h). */
static void setup_token(rf_server *s)
{
    if (s->opt.token && *s->opt.token) {
        snprintf(s->token, sizeof s->token, "%s", s->opt.token);
        return;
    }
    char path[600];
    if (rf__token_generate(s->token, sizeof s->token) < 0 ||
        rf__token_path(path, sizeof path, s->addr_text) < 0 ||
        rf__token_write(path, s->token) < 0) {
        s->token[0] = '\0';
        rf__server_log_error(s, "no control token (controls only from unix sockets of this user)");
        return;
    }
    snprintf(s->token_file, sizeof s->token_file, "%s", path);
    rf__server_log(
        s, "control token written to %s (clients of this user read it; --token sets one)", path);
}

/* serve --web: browsers reach the loop as connections (web.c). Same rules
 * as tcp: loopback unless --allow-remote, and then with --token; with
 * --token every browser must send it before the stream flows. */
static int open_web(rf_server *s)
{
    rf__web_options wo;
    memset(&wo, 0, sizeof wo);
    wo.addr = s->opt.web;
    wo.allow_remote = s->opt.allow_remote;
    wo.root = s->opt.web_root;
    wo.width = s->opt.web_width;
    wo.height = s->opt.web_height;
    wo.fps = s->opt.web_fps;
    wo.token = s->token;
    wo.token_made = !(s->opt.token && *s->opt.token);
    wo.log = s->opt.log;
    if (!s->token[0] && !(s->opt.token && *s->opt.token)) {
        /* No listener made a token: one for the page's controls. */
        if (rf__token_generate(s->token, sizeof s->token) < 0)
            s->token[0] = '\0';
    }
    return rf__web_open(&s->web, &wo);
}

int rf_server_create(rf_server **out, const char *source_spec, const rf_server_options *opt)
{
    int err = 0;
    rf_server *s = calloc(1, sizeof *s);
    if (!s)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    if (opt)
        s->opt = *opt;
    else
        rf_server_options_init(&s->opt);
    if (s->opt.queue < 2)
        s->opt.queue = 2;
    if (s->opt.retry_s <= 0)
        s->opt.retry_s = 2.0;
    s->wake[0] = s->wake[1] = -1;
    s->rec_dirfd = -1;
    s->image_max_pixels = IMAGE_MAX_PIXELS;
    /* Options this build cannot serve are refused before anything is
     * bound or written (the listener's socket, the token file, --frames-out). */
    if (s->opt.voice && (err = rf__server_voice_check(&s->opt)) < 0)
        goto fail;
    /* A take is never overwritten unless asked (and O_EXCL makes sure). */
    struct stat rst;
    if (s->opt.record_path && !s->opt.overwrite && lstat(s->opt.record_path, &rst) == 0) {
        err = rf_error_set(RF_EIO, s->opt.record_path, 0, 0,
                           "%s (a take is never overwritten; --overwrite replaces it)",
                           S_ISDIR(rst.st_mode) ? "is a directory" : "exists");
        goto fail;
    }
    snprintf(s->source_spec, sizeof s->source_spec, "%s",
             source_spec && *source_spec ? source_spec : "synthetic");
    rf_take_meta_init_kinect(&s->meta);
    signal(SIGPIPE, SIG_IGN); /* a FIFO reader that left must not kill us */
    if (pipe(s->wake) < 0) {
        err = rf_error_set(RF_EIO, NULL, 0, 0, "pipe: %s", strerror(errno));
        goto fail;
    }
    fcntl(s->wake[0], F_SETFL, O_NONBLOCK);
    fcntl(s->wake[1], F_SETFL, O_NONBLOCK);
    if (!s->opt.listen || strcmp(s->opt.listen, "none") != 0) {
        if ((err = rf_addr_parse(&s->addr, s->opt.listen)) < 0)
            goto fail;
        if (!rf_addr_is_local(&s->addr) && s->opt.allow_remote &&
            (!s->opt.token || !*s->opt.token)) {
            err = rf_error_set(RF_EINVAL, s->opt.listen, 0, 0,
                               "a non-loopback address needs a shared token (--token)");
            goto fail;
        }
        if ((err = rf_listener_open(&s->listener, &s->addr, s->opt.allow_remote)) < 0)
            goto fail;
        rf_addr_format(&s->addr, s->addr_text, sizeof s->addr_text);
        setup_token(s);
    } else {
        snprintf(s->addr_text, sizeof s->addr_text, "none");
    }
    if (s->opt.web && (err = open_web(s)) < 0)
        goto fail;
    if (s->opt.vmc_out && (err = rf_vmc_out_open(&s->vmc, s->opt.vmc_out)) < 0)
        goto fail;
    if (s->vmc) {
        rf_vmc_out_set_mirror(s->vmc, s->opt.vmc_mirror);
        rf_vmc_out_set_face(s->vmc, (rf_vmc_face)s->opt.vmc_face);
        rf_vmc_out_set_foot_lock(s->vmc, !s->opt.vmc_no_foot_lock);
    }
    int64_t now = rf_protocol_mono_ns();
    if (rf__server_open_source(s, now) < 0 && s->opt.require_source) {
        err = rf_error_last()->code < 0 ? rf_error_last()->code : RF_EIO;
        goto fail;
    } /* otherwise a failure is reported and retried */
    if (!s->frame_ready) {
        if ((err = rf_frame_init(&s->frame, s->meta.joint_count)) < 0)
            goto fail;
        s->frame_ready = 1;
        rf__server_make_hello(s);
    }
    if (s->opt.filter && *s->opt.filter &&
        (err = rf_chain_parse(&s->chain, s->opt.filter, &s->meta)) < 0)
        goto fail;
    if (s->chain && rf_chain_needs_take(s->chain)) {
        err = rf_error_set(RF_EINVAL, s->opt.filter, 0, 0,
                           "this filter chain needs the whole take; live use needs causal stages");
        goto fail;
    }
    if (s->opt.frames_out &&
        (err = rf__y4m_open(&s->y4m, s->opt.frames_out, s->meta.nominal_fps)) < 0)
        goto fail;
    if (s->opt.voice && (err = rf__server_voice_create(&s->voice, &s->opt)) < 0)
        goto fail;
    if ((err = open_window(s)) < 0)
        goto fail;
    *out = s;
    return 0;
fail:
    rf_server_free(s);
    return err;
}

const char *rf_server_address(const rf_server *s)
{
    return s->addr_text;
}

void rf_server_stop(rf_server *s)
{
    s->stop = 1;
    if (s->wake[1] >= 0) {
        char b = 1;
        ssize_t n = write(s->wake[1], &b, 1);
        (void)n;
    }
}
void rf_server_stats_get(const rf_server *s, rf_server_stats *out)
{
    *out = s->st;
    out->clients_now = s->nclients;
    if (s->y4m.running) {
        pthread_mutex_lock((pthread_mutex_t *)&s->y4m.lock);
        out->images_written = s->y4m.written;
        out->images_dropped = s->y4m.dropped;
        pthread_mutex_unlock((pthread_mutex_t *)&s->y4m.lock);
    }
    if (s->win.running)
        rf__frames_window_poll((frames_window *)&s->win, &out->images_shown,
                               &out->images_not_shown);
}

void rf_server_free(rf_server *s)
{
    if (!s)
        return;
    if (s->ran && s->opt.log)
        rf__server_summary(s);
    rf__server_voice_free(s->voice); /* its threads first: they write to the loop */
    rf__web_close(s->web);
    if (s->writer)
        rf_server_record_stop(s);
    for (size_t i = 0; i < s->nclients; i++)
        rf__server_client_free(s->clients[i]);
    rf_listener_free(s->listener);
    if (s->token_file[0])
        unlink(s->token_file);
    rf__server_close_source(s);
    rf_chain_free(s->chain);
    rf_vmc_out_free(s->vmc);
    rf__y4m_close(&s->y4m);
    rf__frames_window_close(&s->win);
    rf__server_msg_release(s->hello);
    rf__server_msg_pool_drain(&s->pool);
    if (s->frame_ready)
        rf_frame_dispose(&s->frame);
    if (s->wake[0] >= 0)
        close(s->wake[0]);
    if (s->wake[1] >= 0)
        close(s->wake[1]);
    free(s);
}
