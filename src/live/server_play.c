/*
 * server_play.c - a replay's playback from the clients (docs/protocol.md):
 * pause, resume and seek controls relayed to the source (rf_source_play),
 * under the rule of every control (the token, or a unix socket of the
 * server's user: server_client.c checks it before), and the play state
 * (a Playback message) to every client when it changes, and to each
 * client after its Hello.
 */
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/source.h"

#include "server_impl.h"

/* The play state as a message, or NULL when the source has none. */
static msg_t *playback_msg(rf_server *s)
{
    rf_play_state st;
    if (!s->source || rf_source_play(s->source, RF_PLAY_QUERY, 0, rf_protocol_mono_ns(), &st) < 0)
        return NULL;
    rf_message m;
    rf_message_init(&m, RF_MSG_PLAYBACK);
    m.playback = st;
    return rf__server_encode(s, &m, NULL, NULL);
}

void rf__server_play_hello(rf_server *s, client *c)
{
    msg_t *m = playback_msg(s);
    if (m) {
        rf__server_client_send(s, c, m);
        rf__server_msg_release(m);
    }
}

void rf__server_play_control(rf_server *s, client *c, const rf_control *ctl)
{
    static const char *const names[] = {"pause", "resume", "seek"};
    const char *what = names[ctl->type - RF_CONTROL_PAUSE];
    rf_play_op op = ctl->type == RF_CONTROL_PAUSE    ? RF_PLAY_PAUSE
                    : ctl->type == RF_CONTROL_RESUME ? RF_PLAY_RESUME
                                                     : RF_PLAY_SEEK;
    if (!s->source) {
        rf__server_log(s, "client %u: %s: no source", c->id, what);
        return;
    }
    rf_play_state st;
    if (rf_source_play(s->source, op, ctl->t_us, rf_protocol_mono_ns(), &st) < 0) {
        rf__server_log(s, "client %u: %s: %s", c->id, what, rf_error_last()->message);
        if (rf_error_last()->code == RF_EUNSUP)
            return;
    } else {
        rf__server_log(s, "client %u: %s%s at %.3f s", c->id, what, st.paused ? " (paused)" : "",
                       (double)(st.t_us - st.start_us) / 1e6);
    }
    msg_t *m = playback_msg(s);
    if (m) {
        rf__server_broadcast(s, m);
        rf__server_msg_release(m);
    }
}
