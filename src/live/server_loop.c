/*
 * server_loop.c - the live server's loop (rf_server_run), in phases as
 * libuv's uv_run: prepare, poll, wake, accept, client I/O, keys, voice,
 * window, source tick, housekeeping; then the drain and the summary.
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
 * voice (a build without the voice stage has none: RF_WITH_VOICE=OFF)
 * ================================================================ */
#if RF_HAVE_VOICE

/* A VoiceCommand or Viseme message to every client. */
static void voice_broadcast(rf_server *s, const server_voice_event *ev)
{
    if (!s->nclients)
        return;
    msg_t *m = rf__server_msg_get(&s->pool, 4096);
    if (!m)
        return;
    size_t n = rf__server_voice_encode(m->data + 4, m->cap - 4, ev);
    if (n) {
        rf_protocol_le32_put(m->data, (uint32_t)n);
        m->len = 4 + n;
        rf__server_broadcast(s, m);
    }
    rf__server_msg_release(m);
}

/* Acts on a command heard; returns the confirmation to speak. */
static const char *voice_act(rf_server *s, rf_voice_command c, char *buf, size_t cap)
{
    switch (c) {
    case RF_VOICE_START_RECORDING:
        if (s->writer)
            return "already recording";
        return rf_server_record_start(s, NULL) == 0 ? "recording" : "recording failed";
    case RF_VOICE_STOP_RECORDING: {
        if (!s->writer)
            return "not recording";
        uint64_t take = s->st.recordings;
        if (rf_server_record_stop(s) < 0)
            return "recording failed";
        snprintf(buf, cap, "saved take %llu", (unsigned long long)take);
        return buf;
    }
    case RF_VOICE_MARK:
        return rf_server_mark(s, "voice") == 0 ? "marked" : "not recording";
    case RF_VOICE_CANCEL_TAKE:
        return rf_server_record_cancel(s) == 0 ? rf_voice_command_confirmation(c) : "not recording";
    default:
        return rf_voice_command_confirmation(c); /* the clients' camera words */
    }
}

/* Handles what the voice threads sent and the visemes now due. */
static void voice_pump(rf_server *s, int readable)
{
    server_voice_event ev;
    char say[64];
    if (readable)
        rf__server_voice_read(s->voice);
    while (rf__server_voice_next(s->voice, &ev, rf_protocol_mono_ns()) > 0) {
        switch (ev.kind) {
        case SV_COMMAND:
            if (ev.command == RF_VOICE_NONE) {
                s->st.voice_rejected++;
                if (ev.text[0])
                    rf__server_log(s, "voice: rejected \"%s\" (confidence %.2f)", ev.text,
                                   (double)ev.confidence);
                else
                    rf__server_log(s, "voice: rejected an utterance (no command fits it)");
                break;
            }
            s->st.voice_commands++;
            rf__server_log(s, "voice: %s (confidence %.2f)", rf_voice_command_name(ev.command),
                           (double)ev.confidence);
            voice_broadcast(s, &ev);
            rf__server_voice_say(s->voice, voice_act(s, ev.command, say, sizeof say));
            break;
        case SV_VISEME:
            s->st.visemes++;
            voice_broadcast(s, &ev);
            break;
        case SV_ENDED:
            rf__server_log(s, "voice: the voice files have been played");
            break;
        default:
            rf__server_log(s, "voice: %s", ev.text);
            break;
        }
    }
}
#else
static void voice_pump(rf_server *s, int readable)
{
    (void)s;
    (void)readable;
}
#endif

/* ================================================================
 * keys on standard input
 * ================================================================ */

static void handle_keys(rf_server *s)
{
    char buf[256];
    ssize_t n = read(STDIN_FILENO, buf, sizeof buf);
    if (n <= 0) {
        s->stdin_open = 0;
        return;
    }
    for (ssize_t i = 0; i < n; i++) {
        switch (buf[i]) {
        case 'r':
            if (s->writer)
                rf_server_record_stop(s);
            else
                rf_server_record_start(s, NULL);
            break;
        case 's':
            rf_server_record_stop(s);
            break;
        case 'm':
            rf_server_mark(s, "key");
            break;
        case 'q':
            s->stop = 1;
            break;
        case 'h':
        case '?':
            rf__server_log(s, "keys: r start/stop recording, s stop, m mark, q quit");
            break;
        default:
            break;
        }
    }
}

/* Reports the first image shown; a window closed (or Escape, q) stops. */
static void window_pump(rf_server *s)
{
    uint64_t shown, not_shown;
    int closed = rf__frames_window_poll(&s->win, &shown, &not_shown);
    if (shown && !s->win_logged) {
        s->win_logged = 1;
        rf__server_log(s, "window: images shown (%s)", s->win_first);
    }
    if (closed && !s->stop) {
        rf__server_log(s, "window closed: stopping");
        s->stop = 1;
    }
}

static int timeout_ms_until(int64_t now, int64_t when)
{
    if (when <= now)
        return 0;
    int64_t ms = (when - now + 999999) / 1000000;
    return ms > 200 ? 200 : (int)ms;
}

static void status_line(rf_server *s)
{
    uint64_t acc = 0, rej = 0;
    if (s->source)
        rf_source_counts(s->source, &acc, &rej);
    char shown[48] = "";
    if (s->win.running) {
        rf_server_stats st;
        rf_server_stats_get(s, &st);
        snprintf(shown, sizeof shown, " (%llu shown)", (unsigned long long)st.images_shown);
    }
    rf__server_log(s,
                   "%llu frames, %zu clients, %llu dropped, %s%llu recorded, render %.1f fps%s, "
                   "source %llu in / %llu rejected",
                   (unsigned long long)s->st.frames, s->nclients, (unsigned long long)s->st.dropped,
                   s->writer ? "recording, " : "", (unsigned long long)s->st.recorded,
                   s->st.image_fps, shown, (unsigned long long)acc, (unsigned long long)rej);
}

void rf__server_summary(rf_server *s)
{
    rf_server_stats st;
    rf_server_stats_get(s, &st);
    rf__server_log(
        s,
        "%llu frames, %llu recorded, %llu clients, %llu messages dropped, %llu bad client "
        "records, %llu source errors, %llu VMC bundles",
        (unsigned long long)st.frames, (unsigned long long)st.recorded,
        (unsigned long long)st.clients_total, (unsigned long long)st.dropped,
        (unsigned long long)st.bad_input, (unsigned long long)st.source_errors,
        (unsigned long long)st.vmc_bundles);
    if (st.refused_records || st.refused_controls || st.refused_clients || st.over_budget ||
        st.preauth_timeouts)
        rf__server_log(
            s,
            "refused: %llu records over their limit, %llu controls without a credential, "
            "%llu connections (slots full), %llu clients over the input budget, %llu "
            "without a Hello in 2 s",
            (unsigned long long)st.refused_records, (unsigned long long)st.refused_controls,
            (unsigned long long)st.refused_clients, (unsigned long long)st.over_budget,
            (unsigned long long)st.preauth_timeouts);
    if (s->vmc && rf_vmc_out_frames(s->vmc))
        rf__server_log(s, "VMC out: %llu frames in %llu bundles, the largest %zu bytes",
                       rf_vmc_out_frames(s->vmc), rf_vmc_out_count(s->vmc),
                       rf_vmc_out_largest(s->vmc));
    if (st.vmc_errors)
        rf__server_log(s, "VMC out: %llu errors", (unsigned long long)st.vmc_errors);
    if (s->voice)
        rf__server_log(s, "voice: %llu commands, %llu utterances rejected, %llu visemes",
                       (unsigned long long)st.voice_commands, (unsigned long long)st.voice_rejected,
                       (unsigned long long)st.visemes);
    if (s->source) {
        uint64_t acc = 0, rej = 0;
        rf_source_counts(s->source, &acc, &rej);
        rf__server_log(s, "source %s: %llu taken, %llu rejected", rf_source_spec(s->source),
                       (unsigned long long)acc, (unsigned long long)rej);
        char note[512];
        rf_source_note(s->source, note, sizeof note);
        if (note[0])
            rf__server_log(s, "source %s: %s", rf_source_spec(s->source), note);
    }
    if (s->fanout_n)
        rf__server_log(s, "source to client sockets: mean %.1f us, max %.1f us",
                       (double)s->fanout_sum_ns / (double)s->fanout_n / 1e3,
                       (double)s->fanout_max_ns / 1e3);
    for (size_t i = 0; i < s->nclients; i++) {
        client *c = s->clients[i];
        rf__server_log(s, "client %u (%s%s%s): sent %llu, dropped %llu, images %llu (%.1f fps)",
                       c->id, c->conn.peer, c->role[0] ? " " : "", c->role,
                       (unsigned long long)c->sent, (unsigned long long)c->dropped,
                       (unsigned long long)c->images, c->fps);
        double p50, p99;
        size_t n = rf__server_client_latency(c, &p50, &p99);
        if (n)
            rf__server_log(s,
                           "client %u: source frame to image back: p50 %.1f ms, p99 %.1f ms "
                           "(%zu frames shown)",
                           c->id, p50, p99, n);
    }
    char shown[96] = "";
    if (s->win.running)
        snprintf(shown, sizeof shown, ", %llu shown, %llu not shown in the window",
                 (unsigned long long)st.images_shown, (unsigned long long)st.images_not_shown);
    if (st.images || s->y4m.running || s->win.running)
        rf__server_log(
            s, "rendered images: %llu received (%.1f fps), %llu written, %llu not written%s",
            (unsigned long long)st.images, st.image_fps, (unsigned long long)st.images_written,
            (unsigned long long)st.images_dropped, shown);
}

/* ================================================================
 * the loop, in phases (as libuv's uv_run): prepare, poll, wake,
 * accept, client I/O (read and dispatch, flush), keys, voice, window,
 * source tick (record, filter, broadcast), housekeeping
 * ================================================================ */

/* Fixed poll slots, then each client's read slot, then its write slot
 * (fifo pairs have two descriptors; sockets share one). */
enum { SLOT_WAKE, SLOT_LISTEN, SLOT_SOURCE, SLOT_STDIN, SLOT_VOICE, SLOT_WEB, SLOT_FIXED };

typedef struct {
    struct pollfd pfd[SLOT_FIXED + 2 * MAX_CLIENTS];
    size_t np, first_client, first_out;
    int n; /* poll's result */
} loop_poll;

/* Opens a source due for a retry; starts the voice files once the stream
 * starts (after --wait-clients). */
static void phase_prepare(rf_server *s)
{
    int64_t now = rf_protocol_mono_ns();
    if (!s->source && !s->source_ended && now >= s->source_retry_ns)
        rf__server_open_source(s, now);
    if (s->voice && !s->voice_started && !rf__server_source_held(s)) {
        s->voice_started = 1;
        if (rf__server_voice_start(s->voice) < 0)
            rf__server_log_error(s, "voice");
    }
}

/* How long poll may sleep: until the source, a retry or a viseme is due. */
static int loop_timeout(rf_server *s, int64_t now)
{
    int timeout = 200;
    if (!s->source) {
        if (!s->source_ended)
            timeout = timeout_ms_until(now, s->source_retry_ns);
    } else if (!rf__server_source_held(s)) {
        int64_t due = rf_source_due_ns(s->source);
        if (due >= 0)
            timeout = timeout_ms_until(now, due);
    }
    if (s->voice) {
        int64_t due = rf__server_voice_due_ns(s->voice);
        int t = due >= 0 ? timeout_ms_until(now, due) : timeout;
        if (t < timeout)
            timeout = t;
    }
    return timeout;
}

/* Builds the poll set and waits (max_wait_ms at most, -1: no cap). <0
 * when poll itself failed. */
static int phase_poll(rf_server *s, loop_poll *lp, int max_wait_ms)
{
    size_t np = 0;
    struct pollfd *pfd = lp->pfd;
    pfd[np++] = (struct pollfd){s->wake[0], POLLIN, 0};
    pfd[np++] = (struct pollfd){s->listener ? rf_listener_fd(s->listener) : -1, POLLIN, 0};
    pfd[np++] = (struct pollfd){s->source ? rf_source_fd(s->source) : -1, POLLIN, 0};
    pfd[np++] = (struct pollfd){s->stdin_open ? STDIN_FILENO : -1, POLLIN, 0};
    pfd[np++] = (struct pollfd){s->voice ? rf__server_voice_fd(s->voice) : -1, POLLIN, 0};
    pfd[np++] = (struct pollfd){s->web ? rf__web_fd(s->web) : -1, POLLIN, 0};
    lp->first_client = np;
    for (size_t i = 0; i < s->nclients; i++)
        pfd[np++] = (struct pollfd){s->clients[i]->conn.in_fd, POLLIN, 0};
    lp->first_out = np;
    for (size_t i = 0; i < s->nclients; i++) {
        client *c = s->clients[i];
        pfd[np++] = (struct pollfd){c->count ? c->conn.out_fd : -1, POLLOUT, 0};
    }
    lp->np = np;
    int timeout = loop_timeout(s, rf_protocol_mono_ns());
    if (max_wait_ms >= 0 && (timeout < 0 || timeout > max_wait_ms))
        timeout = max_wait_ms;
    lp->n = poll(pfd, (nfds_t)np, timeout);
    if (lp->n < 0 && errno != EINTR) {
        rf__server_log(s, "poll: %s", strerror(errno));
        return -1;
    }
    return 0;
}

static short revents(const loop_poll *lp, size_t slot)
{
    return lp->n > 0 ? lp->pfd[slot].revents : 0;
}

/* Empties the wake pipe (rf_server_stop, the window). */
static void phase_wake(rf_server *s, const loop_poll *lp)
{
    if (revents(lp, SLOT_WAKE) & POLLIN) {
        char junk[64];
        while (read(s->wake[0], junk, sizeof junk) > 0) {
        }
    }
}

static void phase_accept(rf_server *s, const loop_poll *lp)
{
    if (lp->pfd[SLOT_LISTEN].fd >= 0 && (revents(lp, SLOT_LISTEN) & POLLIN))
        rf__server_accept_clients(s);
    rf_conn conn;
    if (s->web && (revents(lp, SLOT_WEB) & POLLIN))
        while (rf__web_accept(s->web, &conn) > 0) {
            if (s->nclients == MAX_CLIENTS) {
                s->st.refused_clients++;
                rf__server_log(s, "refused a browser: %d clients connected already", MAX_CLIENTS);
                rf_conn_close(&conn);
            } else if (rf__server_client_add(s, &conn) < 0) {
                rf_conn_close(&conn);
            } else if (s->opt.token && *s->opt.token) {
                /* with --token a browser's stream waits for it, as tcp's */
                s->clients[s->nclients - 1]->authed = 0;
            }
        }
}

/* Each polled client: read and dispatch what it sent, then write what it
 * takes. The array only changes in rf__server_reap_clients and in accept,
 * which appends, so the polled clients are the first ones. */
static void phase_clients(rf_server *s, const loop_poll *lp)
{
    size_t polled = (lp->np - lp->first_client) / 2;
    for (size_t i = 0; lp->n > 0 && i < polled; i++) {
        client *c = s->clients[i];
        short in = lp->pfd[lp->first_client + i].revents, outr = lp->pfd[lp->first_out + i].revents;
        if (c->dead)
            continue;
        if (in & (POLLIN | POLLHUP | POLLERR)) {
            int rc = rf__server_client_read(s, c);
            if (rc < 0) {
                rf__server_client_kill(c, rc == RF_ECLOSED ? "disconnected" : "sent a bad record");
                continue;
            }
        }
        if (in & POLLNVAL || outr & (POLLERR | POLLNVAL)) {
            rf__server_client_kill(c, "connection error");
            continue;
        }
        if ((outr & (POLLOUT | POLLHUP)) && !c->dead && rf__server_client_flush(c) < 0)
            rf__server_client_kill(c, "connection closed");
    }
    rf__server_reap_clients(s);
}

static void phase_keys(rf_server *s, const loop_poll *lp)
{
    short ev = revents(lp, SLOT_STDIN);
    if (s->stdin_open && (ev & (POLLIN | POLLHUP)))
        handle_keys(s);
    if (ev & POLLNVAL)
        s->stdin_open = 0;
}

/* Stop conditions of the options, unauthenticated clients' time, the
 * status line. */
static void phase_housekeeping(rf_server *s)
{
    int64_t now = rf_protocol_mono_ns();
    rf__server_client_deadlines(s, now);
    rf__server_reap_clients(s);
    if (s->opt.timeout_s > 0 && (double)(now - s->start_ns) >= s->opt.timeout_s * 1e9) {
        rf__server_log(s, "timeout after %.1f s", s->opt.timeout_s);
        s->stop = 1;
    }
    if (s->opt.idle_stop_s > 0 && s->last_frame_ns &&
        (double)(now - s->last_frame_ns) >= s->opt.idle_stop_s * 1e9)
        s->stop = 1;
    if (s->opt.verbose && now >= s->status_ns) {
        status_line(s);
        s->status_ns = now + 5000000000ll;
    }
}

/* Stopped: the recording closes, and the healthy clients take what is
 * queued, for a second at most. */
static void phase_drain(rf_server *s)
{
    rf_server_record_stop(s);
    rf__server_reap_clients(s);
    int64_t until = rf_protocol_mono_ns() + DRAIN_NS;
    for (;;) {
        struct pollfd pfd[MAX_CLIENTS];
        size_t np = 0;
        for (size_t i = 0; i < s->nclients; i++)
            if (s->clients[i]->count)
                pfd[np++] = (struct pollfd){s->clients[i]->conn.out_fd, POLLOUT, 0};
        int64_t now = rf_protocol_mono_ns();
        if (np == 0 || now >= until)
            break;
        poll(pfd, (nfds_t)np, timeout_ms_until(now, until));
        for (size_t i = 0; i < s->nclients; i++)
            if (s->clients[i]->count && rf__server_client_flush(s->clients[i]) < 0)
                rf__server_client_kill(s->clients[i], "connection closed");
        rf__server_reap_clients(s);
    }
}

int rf__server_turn(rf_server *s, int max_wait_ms)
{
    loop_poll lp;
    phase_prepare(s);
    if (phase_poll(s, &lp, max_wait_ms) < 0)
        return -1;
    phase_wake(s, &lp);
    phase_accept(s, &lp);
    phase_clients(s, &lp);
    phase_keys(s, &lp);
    if (s->voice)
        voice_pump(s, (revents(&lp, SLOT_VOICE) & POLLIN) != 0);
    if (s->win.running)
        window_pump(s);
    rf__server_pump_source(s); /* source tick: record, filter, broadcast, VMC */
    phase_housekeeping(s);
    return 0;
}

int rf_server_run(rf_server *s)
{
    s->ran = 1;
    s->start_ns = rf_protocol_mono_ns();
    s->status_ns = s->start_ns + 5000000000ll;
    s->stdin_open = s->opt.keys;
    if (s->listener)
        rf__server_log(s, "listening on %s", s->addr_text);
    if (s->voice)
        rf__server_log(s, "voice: %s%s",
                       s->opt.voice_files ? "playing " : "listening to the microphone",
                       s->opt.voice_files ? s->opt.voice_files : "");
    while (!s->stop && rf__server_turn(s, -1) == 0) {
    }
    phase_drain(s);
    /* The summary, then every client sees the end of the stream. */
    if (s->opt.log)
        rf__server_summary(s);
    s->ran = 0;
    for (size_t i = 0; i < s->nclients; i++)
        rf__server_client_kill(s->clients[i], "server stopped");
    rf__server_reap_clients(s);
    return s->rec_error;
}
