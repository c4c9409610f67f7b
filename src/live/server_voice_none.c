/*
 * server_voice_none.c - the server's voice glue (server_voice.h) in a build
 * without the voice stage (RF_WITH_LIVE=ON, RF_WITH_VOICE=OFF): serve runs
 * as before, and --voice or --speak is refused with the reason.
 */
#include "reflecta/sys/error.h"
#include "server_voice.h"

int rf__server_voice_check(const rf_server_options *opt)
{
    (void)opt;
    return rf_error_set(RF_EINVAL, "serve", 0, 0,
                        "this build has no voice stage (configured with RF_WITH_VOICE=OFF): "
                        "--voice, --voice-file and --speak are not available");
}

int rf__server_voice_create(server_voice **out, const rf_server_options *opt)
{
    (void)out;
    return rf__server_voice_check(opt);
}

int rf__server_voice_start(server_voice *v)
{
    (void)v;
    return 0;
}

int rf__server_voice_fd(const server_voice *v)
{
    (void)v;
    return -1;
}

void rf__server_voice_read(server_voice *v)
{
    (void)v;
}

int rf__server_voice_next(server_voice *v, server_voice_event *ev, int64_t now)
{
    (void)v;
    (void)ev;
    (void)now;
    return 0;
}

int64_t rf__server_voice_due_ns(const server_voice *v)
{
    (void)v;
    return -1;
}

void rf__server_voice_say(server_voice *v, const char *text)
{
    (void)v;
    (void)text;
}

size_t rf__server_voice_encode(uint8_t *buf, size_t cap, const server_voice_event *ev)
{
    (void)buf;
    (void)cap;
    (void)ev;
    return 0;
}

void rf__server_voice_free(server_voice *v)
{
    (void)v;
}
