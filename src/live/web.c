/*
 * web.c - `serve --web` (web.h): the browser client's files over HTTP and
 * a WebSocket endpoint, /ws, on a libwebsockets thread of its own.
 *
 * Each WebSocket becomes an ordinary client of the loop: a socketpair
 * whose one end the loop takes as a client connection (server_client.c:
 * its ring, limits and authentication) and whose other end this thread
 * bridges to the WebSocket, one record of the stream's framing (length
 * word, then payload) per WebSocket message each way. Toward the browser
 * the bridge holds one record at most and reads the socketpair again only
 * when the browser has taken it, so a slow browser fills its ring in the
 * loop, where the oldest frames are dropped as for any client; toward the
 * server a WebSocket is not read while the socketpair is full.
 *
 * HTTP: / is the client's directory (web/), /vendor/ its node_modules
 * (three, three-vrm, protobufjs: nothing comes from elsewhere),
 * /proto/ the protocol's .proto, /config.json what the server asks of the
 * page (the size and rate of the images it sends back).
 */
#include "web.h"

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#if defined(RF_HAVE_WEB) && RF_HAVE_WEB
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <linux/sockios.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <libwebsockets.h>

#include "reflecta/protocol.h"

#ifndef RF_WEB_DIR
#define RF_WEB_DIR "web"
#endif
#ifndef RF_PROTO_SRC_DIR
#define RF_PROTO_SRC_DIR "proto"
#endif

#define WEB_PENDING 16
/* The largest record either way: an image of the server's limit (4K UHD). */
#define WEB_RECORD_MAX (4u + RF_IMAGE_HEADER_SIZE + 3840u * 2160u * 4u)
/* The loop's end of a socketpair buffers this much toward the browser. */
#define WEB_LOOP_SNDBUF 65536

typedef struct {
    int fd;
    char peer[64];
    int remote;
} web_pending;

struct rf_web {
    struct lws_context *ctx;
    pthread_t thread;
    int thread_running;
    atomic_int stop;
    atomic_int ending;   /* rf__web_close has begun: no new WebSockets */
    atomic_int sessions; /* WebSockets open (established, not yet closed) */
    atomic_ullong moved; /* records written to browsers and messages read from them */
    atomic_ullong refused;
    pthread_mutex_t lock;
    web_pending pending[WEB_PENDING];
    int npending;
    int notify[2];
    int allow_remote, port;
    char host[256];
    char root[1024], vendor[1100], proto[1024];
    char config[512];
    char *proto_text; /* protocol.proto, served from memory */
    size_t proto_len;
    char url[600];
    FILE *log;
    struct lws_http_mount mounts[4];
    struct lws_protocol_vhost_options mimes[6];
};

/* One WebSocket and its bridge (the WebSocket's per-session data). */
typedef struct {
    struct lws *ws, *raw;
    /* toward the browser: one record, after LWS_PRE bytes of room */
    uint8_t *out;
    size_t out_len, out_cap;
    int out_ready;
    /* what the loop had written when its end closed, still to go out */
    uint8_t *tail;
    size_t tail_len, tail_off, tail_cap;
    /* toward the loop: bytes the socketpair has not taken yet */
    uint8_t *in;
    size_t in_len, in_cap;
    /* the WebSocket message being received: one record */
    uint8_t word[4];
    size_t msg_len, msg_expect;
    int closing;
    int counted; /* in rf_web.sessions */
} web_session;

static void web_log(rf_web *w, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
static void web_log(rf_web *w, const char *fmt, ...)
{
    if (!w->log)
        return;
    char line[600];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    fprintf(w->log, "serve: web: %s\n", line);
    fflush(w->log);
}

static rf_web *web_of(struct lws *wsi)
{
    return (rf_web *)lws_context_user(lws_get_context(wsi));
}

/* ================================================================
 * who may connect
 * ================================================================ */

static int host_is_loopback(const char *h)
{
    return strncmp(h, "127.", 4) == 0 || strcmp(h, "::1") == 0 || strcmp(h, "localhost") == 0 ||
           strncmp(h, "::ffff:127.", 11) == 0;
}

/* The Host header's name without its port ("[::1]:8080" -> "::1"). */
static void host_name(char *out, size_t cap, const char *host)
{
    const char *end;
    if (host[0] == '[') {
        host++;
        end = strchr(host, ']');
    } else {
        end = strrchr(host, ':');
    }
    size_t n = end ? (size_t)(end - host) : strlen(host);
    if (n >= cap)
        n = cap - 1;
    memcpy(out, host, n);
    out[n] = '\0';
}

/* A WebSocket a page of another site opens (its Origin is not this
 * server), or a loopback server reached under a foreign name (DNS
 * rebinding), is refused: NULL, or why. */
static const char *refuse_upgrade(rf_web *w, struct lws *wsi)
{
    char uri[256] = "", host[256] = "", origin[300] = "";
    if (lws_hdr_copy(wsi, uri, sizeof uri, WSI_TOKEN_GET_URI) < 0 || strcmp(uri, "/ws") != 0)
        return "not the /ws endpoint";
    if (lws_hdr_copy(wsi, host, sizeof host, WSI_TOKEN_HOST) <= 0)
        return "no Host header";
    if (!w->allow_remote) {
        char name[256];
        host_name(name, sizeof name, host);
        if (!host_is_loopback(name))
            return "a Host that is not this machine (loopback only without --allow-remote)";
    }
    if (lws_hdr_copy(wsi, origin, sizeof origin, WSI_TOKEN_ORIGIN) > 0) {
        const char *o = strstr(origin, "://");
        if (!o || strcmp(o + 3, host) != 0)
            return "a page of another origin";
    }
    return NULL;
}

/* ================================================================
 * the bridge
 * ================================================================ */

static int grow(uint8_t **buf, size_t *cap, size_t need)
{
    if (*cap >= need)
        return 0;
    size_t c = *cap ? *cap : 4096;
    while (c < need)
        c *= 2;
    uint8_t *nb = realloc(*buf, c);
    if (!nb)
        return -1;
    *buf = nb;
    *cap = c;
    return 0;
}

static int socket_is_full(void)
{
    return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
}

/* A new WebSocket: its socketpair, the bridge end adopted by this thread,
 * the loop's end queued for rf__web_accept. 0 or -1. */
static int session_open(rf_web *w, struct lws *wsi, web_session *ss)
{
    memset(ss, 0, sizeof *ss);
    ss->ws = wsi;
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, sv) < 0) {
        web_log(w, "socketpair: %s", strerror(errno));
        return -1;
    }
    int snd = WEB_LOOP_SNDBUF;
    setsockopt(sv[0], SOL_SOCKET, SO_SNDBUF, &snd, sizeof snd);
    web_pending p = {sv[0], "", 0};
    char ip[48] = "?";
    lws_get_peer_simple(wsi, ip, sizeof ip);
    snprintf(p.peer, sizeof p.peer, "web %s", ip);
    p.remote = !host_is_loopback(ip);
    pthread_mutex_lock(&w->lock);
    int full = w->npending == WEB_PENDING;
    if (!full)
        w->pending[w->npending++] = p;
    pthread_mutex_unlock(&w->lock);
    if (full) {
        close(sv[0]);
        close(sv[1]);
        atomic_fetch_add(&w->refused, 1);
        return -1;
    }
    lws_sock_file_fd_type fd;
    fd.filefd = sv[1];
    ss->raw = lws_adopt_descriptor_vhost(lws_get_vhost(wsi), LWS_ADOPT_RAW_FILE_DESC, fd,
                                         "reflecta-bridge", wsi);
    if (!ss->raw) {
        /* The loop's end sees the connection closed at once. */
        close(sv[1]);
        web_log(w, "could not adopt a bridge descriptor");
    } else {
        lws_set_opaque_user_data(ss->raw, ss);
    }
    ss->counted = 1;
    atomic_fetch_add(&w->sessions, 1);
    char b = 1;
    ssize_t n = write(w->notify[1], &b, 1);
    (void)n;
    return ss->raw ? 0 : -1;
}

/* Writes what waits for the loop; flow resumes when all of it went. */
static int bridge_flush_in(web_session *ss)
{
    int fd = lws_get_socket_fd(ss->raw);
    while (ss->in_len > 0) {
        ssize_t n = send(fd, ss->in, ss->in_len, MSG_NOSIGNAL);
        if (n < 0) {
            if (socket_is_full())
                break;
            return -1;
        }
        memmove(ss->in, ss->in + n, ss->in_len - (size_t)n);
        ss->in_len -= (size_t)n;
    }
    if (ss->in_len > 0)
        lws_callback_on_writable(ss->raw);
    else
        lws_rx_flow_control(ss->ws, 1);
    return 0;
}

/* A piece of the browser's WebSocket message toward the loop. Each
 * message must be exactly one record. 0, or -1 to close. */
static int bridge_receive(rf_web *w, web_session *ss, const uint8_t *data, size_t len, int first,
                          int final)
{
    if (first)
        ss->msg_len = ss->msg_expect = 0;
    for (size_t i = 0; i < len && ss->msg_len + i < 4; i++)
        ss->word[ss->msg_len + i] = data[i];
    ss->msg_len += len;
    if (ss->msg_len >= 4 && ss->msg_expect == 0) {
        uint32_t word = (uint32_t)ss->word[0] | (uint32_t)ss->word[1] << 8 |
                        (uint32_t)ss->word[2] << 16 | (uint32_t)ss->word[3] << 24;
        ss->msg_expect = 4 + (word & ~RF_PROTOCOL_IMAGE_BIT);
    }
    if ((ss->msg_expect && ss->msg_len > ss->msg_expect) ||
        (final && ss->msg_len != ss->msg_expect)) {
        web_log(w,
                "a WebSocket message that is not one record (%zu bytes, its length word says "
                "%zu): closed",
                ss->msg_len, ss->msg_expect);
        return -1;
    }
    if (!ss->raw)
        return ss->closing ? 0 : -1; /* the loop has gone: what comes now is dropped */
    if (ss->in_len == 0) {
        ssize_t n = send(lws_get_socket_fd(ss->raw), data, len, MSG_NOSIGNAL);
        if (n < 0 && !socket_is_full()) {
            /* The loop has closed its end and the bridge has not seen it
             * yet: what the browser sends now is dropped, and the
             * WebSocket stays open for the loop's last records (the
             * bridge's close sends them). */
            ss->in_len = 0;
            return 0;
        }
        if (n > 0) {
            data += n;
            len -= (size_t)n;
        }
    }
    if (len == 0)
        return 0;
    if (ss->in_len + len > WEB_RECORD_MAX + 65536u || grow(&ss->in, &ss->in_cap, ss->in_len + len))
        return -1;
    memcpy(ss->in + ss->in_len, data, len);
    ss->in_len += len;
    lws_rx_flow_control(ss->ws, 0);
    lws_callback_on_writable(ss->raw);
    return 0;
}

/* The loop's records toward the browser, one at a time. 0, or -1 when the
 * loop closed its end. */
static int bridge_read_out(web_session *ss)
{
    if (ss->out_ready) {
        lws_rx_flow_control(ss->raw, 0);
        return 0;
    }
    int fd = lws_get_socket_fd(ss->raw);
    for (;;) {
        size_t need = 4;
        if (ss->out_len >= 4) {
            const uint8_t *p = ss->out + LWS_PRE;
            uint32_t word =
                (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
            if (word > RF_PROTOCOL_MAX_MESSAGE)
                return -1;
            need = 4 + word;
        }
        if (ss->out_len == need && need > 4) {
            ss->out_ready = 1;
            lws_rx_flow_control(ss->raw, 0);
            lws_callback_on_writable(ss->ws);
            return 0;
        }
        if (grow(&ss->out, &ss->out_cap, LWS_PRE + need) < 0)
            return -1;
        ssize_t n = recv(fd, ss->out + LWS_PRE + ss->out_len, need - ss->out_len, 0);
        if (n == 0)
            return -1;
        if (n < 0)
            return socket_is_full() ? 0 : -1;
        ss->out_len += (size_t)n;
    }
}

/* The loop's end closed: what it wrote before is read now and goes out
 * after the record held, so a server's last frames reach the browser. */
static void bridge_drain(web_session *ss, int fd)
{
    if (!ss->out_ready && ss->out_len > 0) {
        /* A record partly read: its bytes go first. */
        if (grow(&ss->tail, &ss->tail_cap, ss->out_len) < 0)
            return;
        memcpy(ss->tail, ss->out + LWS_PRE, ss->out_len);
        ss->tail_len = ss->out_len;
        ss->out_len = 0;
    }
    for (;;) {
        if (grow(&ss->tail, &ss->tail_cap, ss->tail_len + 65536) < 0)
            return;
        ssize_t n = recv(fd, ss->tail + ss->tail_len, 65536, MSG_DONTWAIT);
        if (n <= 0)
            return;
        ss->tail_len += (size_t)n;
    }
}

/* The next whole record of the drained bytes into out. 1, or 0 when none. */
static int bridge_next_tail(web_session *ss)
{
    size_t left = ss->tail_len - ss->tail_off;
    if (left < 4)
        return 0;
    const uint8_t *p = ss->tail + ss->tail_off;
    uint32_t word =
        (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
    if (word > RF_PROTOCOL_MAX_MESSAGE || left < 4 + (size_t)word ||
        grow(&ss->out, &ss->out_cap, LWS_PRE + 4 + (size_t)word) < 0)
        return 0;
    memcpy(ss->out + LWS_PRE, p, 4 + (size_t)word);
    ss->out_len = 4 + (size_t)word;
    ss->tail_off += 4 + (size_t)word;
    ss->out_ready = 1;
    return 1;
}

static int callback_ws(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                       size_t len)
{
    rf_web *w = web_of(wsi);
    web_session *ss = user;
    switch (reason) {
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: {
        const char *why =
            atomic_load(&w->ending) ? "the server is stopping" : refuse_upgrade(w, wsi);
        if (why) {
            unsigned long long n = atomic_fetch_add(&w->refused, 1);
            if (n < 20)
                web_log(w, "refused a WebSocket: %s", why);
            return 1;
        }
        return 0;
    }
    case LWS_CALLBACK_ESTABLISHED:
        return session_open(w, wsi, ss) < 0 ? -1 : 0;
    case LWS_CALLBACK_RECEIVE:
        atomic_fetch_add(&w->moved, 1);
        return bridge_receive(w, ss, in, len, lws_is_first_fragment(wsi),
                              lws_is_final_fragment(wsi));
    case LWS_CALLBACK_SERVER_WRITEABLE:
        if (ss->closing && !ss->out_ready && !bridge_next_tail(ss)) {
            /* Everything went to the kernel; the close waits until the
             * browser has taken it too: closing a socket with the
             * browser's images unread resets it, and the kernel then
             * drops what the browser has not received (a slow browser
             * lost its last frames). The browser's bytes meanwhile are
             * read and dropped; rf__web_close bounds the wait. */
            int queued = 0;
            if (ioctl(lws_get_socket_fd(wsi), SIOCOUTQ, &queued) == 0 && queued > 0) {
                lws_set_timer_usecs(wsi, 20000);
                return 0;
            }
            /* A close frame, not a reset: what went before reaches the page. */
            lws_close_reason(wsi, LWS_CLOSE_STATUS_NORMAL, (unsigned char *)"stream ended", 12);
            return -1;
        }
        if (ss->out_ready) {
            if (lws_write(wsi, ss->out + LWS_PRE, ss->out_len, LWS_WRITE_BINARY) < (int)ss->out_len)
                return -1;
            atomic_fetch_add(&w->moved, 1);
            ss->out_ready = 0;
            ss->out_len = 0;
            if (ss->raw)
                lws_rx_flow_control(ss->raw, 1);
            else
                lws_callback_on_writable(wsi); /* closing */
        }
        return 0;
    case LWS_CALLBACK_TIMER:
        lws_callback_on_writable(wsi); /* closing: is the kernel's queue empty now? */
        return 0;
    case LWS_CALLBACK_CLOSED:
        if (ss->counted) {
            ss->counted = 0;
            atomic_fetch_sub(&w->sessions, 1);
        }
        if (ss->raw) {
            lws_set_opaque_user_data(ss->raw, NULL);
            lws_set_timeout(ss->raw, PENDING_TIMEOUT_KILLED_BY_PARENT, LWS_TO_KILL_ASYNC);
            ss->raw = NULL;
        }
        free(ss->out);
        free(ss->in);
        free(ss->tail);
        ss->out = ss->in = ss->tail = NULL;
        return 0;
    default:
        return 0;
    }
}

static int callback_bridge(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                           size_t len)
{
    (void)user;
    (void)in;
    (void)len;
    web_session *ss = lws_get_opaque_user_data(wsi);
    switch (reason) {
    case LWS_CALLBACK_RAW_RX_FILE:
        if (!ss)
            return -1;
        if (bridge_read_out(ss) < 0) {
            ss->closing = 1;
            lws_callback_on_writable(ss->ws);
            return -1;
        }
        return 0;
    case LWS_CALLBACK_RAW_WRITEABLE_FILE:
        if (!ss)
            return -1;
        return bridge_flush_in(ss);
    case LWS_CALLBACK_RAW_CLOSE_FILE:
        if (ss) {
            bridge_drain(ss, lws_get_socket_fd(wsi));
            ss->raw = NULL;
            ss->closing = 1;
            ss->in_len = 0;
            lws_rx_flow_control(ss->ws, 1); /* the browser's bytes are read (and dropped) */
            lws_set_opaque_user_data(wsi, NULL);
            lws_callback_on_writable(ss->ws);
        }
        return 0;
    default:
        return 0;
    }
}

/* One small response from memory. 0, or -1 to close. */
static int http_reply(struct lws *wsi, const char *type, const char *body, size_t n)
{
    uint8_t buf[LWS_PRE + 1024], *start = buf + LWS_PRE, *p = start, *end = buf + sizeof buf - 1;
    if (lws_add_http_common_headers(wsi, HTTP_STATUS_OK, type, n, &p, end) ||
        lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_CACHE_CONTROL, (const uint8_t *)"no-store",
                                     8, &p, end) ||
        lws_finalize_write_http_header(wsi, start, &p, end))
        return -1;
    uint8_t *copy = malloc(LWS_PRE + n + 1);
    if (!copy)
        return -1;
    memcpy(copy + LWS_PRE, body, n);
    int w = lws_write(wsi, copy + LWS_PRE, n, LWS_WRITE_HTTP_FINAL);
    free(copy);
    if (w != (int)n)
        return -1;
    return lws_http_transaction_completed(wsi) ? -1 : 0;
}

/* /config.json (what the server asks of the page) and the protocol's
 * .proto, from memory. */
static int callback_http(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in,
                         size_t len)
{
    rf_web *w = web_of(wsi);
    if (reason == LWS_CALLBACK_ESTABLISHED)
        return -1; /* a WebSocket must ask for the "reflecta" protocol */
    if (reason != LWS_CALLBACK_HTTP)
        return lws_callback_http_dummy(wsi, reason, user, in, len);
    char uri[64] = "";
    lws_hdr_copy(wsi, uri, sizeof uri, WSI_TOKEN_GET_URI);
    if (strcmp(uri, "/config.json") == 0)
        return http_reply(wsi, "application/json", w->config, strlen(w->config));
    if (strcmp(uri, "/proto/protocol.proto") == 0 && w->proto_text)
        return http_reply(wsi, "text/plain", w->proto_text, w->proto_len);
    return lws_return_http_status(wsi, HTTP_STATUS_NOT_FOUND, NULL) ? -1 : 0;
}

static const struct lws_protocols web_protocols[] = {
    {"http", callback_http, 0, 0, 0, NULL, 0},
    {"reflecta", callback_ws, sizeof(web_session), 65536, 0, NULL, 0},
    {"reflecta-bridge", callback_bridge, 0, 0, 0, NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0}};

/* ================================================================
 * open, the thread, close
 * ================================================================ */

static void *web_thread(void *arg)
{
    rf_web *w = arg;
    while (!atomic_load(&w->stop))
        if (lws_service(w->ctx, 0) < 0)
            break;
    return NULL;
}

static void lws_log_line(int level, const char *line)
{
    (void)level;
    fprintf(stderr, "serve: web: libwebsockets: %s", line);
}

/* HOST:PORT, :PORT, PORT, [V6]:PORT. 0 or <0. */
static int parse_addr(rf_web *w, const char *spec, int token_given)
{
    const char *text = spec && *spec ? spec : "127.0.0.1:8080";
    const char *colon = NULL, *host = text;
    size_t hlen;
    if (text[0] == '[') {
        const char *close = strchr(text, ']');
        if (!close || close[1] != ':')
            return rf_error_set(RF_EINVAL, "--web", 0, 0, "'%s': [IPv6]:PORT", text);
        host = text + 1;
        hlen = (size_t)(close - host);
        colon = close + 1;
    } else if ((colon = strrchr(text, ':')) != NULL) {
        hlen = (size_t)(colon - text);
    } else {
        hlen = 0;
        colon = text - 1;
    }
    const char *port = colon + 1;
    char *endp;
    long pn = strtol(port, &endp, 10);
    if (!*port || *endp || pn < 0 || pn > 65535 || hlen >= sizeof w->host)
        return rf_error_set(RF_EINVAL, "--web", 0, 0,
                            "'%s': HOST:PORT, :PORT or PORT (default 127.0.0.1:8080)", text);
    memcpy(w->host, host, hlen);
    w->host[hlen] = '\0';
    if (!w->host[0] || strcmp(w->host, "localhost") == 0)
        snprintf(w->host, sizeof w->host, "127.0.0.1");
    w->port = (int)pn;
    if (!host_is_loopback(w->host) && !w->allow_remote)
        return rf_error_set(RF_EINVAL, "--web", 0, 0,
                            "%s is not a loopback address: --allow-remote (with --token) "
                            "serves other machines",
                            w->host);
    if (!host_is_loopback(w->host) && !token_given)
        return rf_error_set(RF_EINVAL, "--web", 0, 0,
                            "%s: a non-loopback address needs a shared token (--token)", w->host);
    return 0;
}

int rf__web_open(rf_web **out, const rf__web_options *opt)
{
    rf_web *w = calloc(1, sizeof *w);
    if (!w)
        return rf_error_set(RF_ENOMEM, "--web", 0, 0, "out of memory");
    w->notify[0] = w->notify[1] = -1;
    pthread_mutex_init(&w->lock, NULL);
    w->allow_remote = opt->allow_remote;
    w->log = opt->log;
    int err = parse_addr(w, opt->addr, opt->token && *opt->token && !opt->token_made);
    if (err < 0)
        goto fail;
    snprintf(w->root, sizeof w->root, "%s", opt->root && *opt->root ? opt->root : RF_WEB_DIR);
    snprintf(w->vendor, sizeof w->vendor, "%s/node_modules", w->root);
    snprintf(w->proto, sizeof w->proto, "%s",
             opt->proto && *opt->proto ? opt->proto : RF_PROTO_SRC_DIR);
    char probe[1200];
    snprintf(probe, sizeof probe, "%s/index.html", w->root);
    if (access(probe, R_OK) != 0) {
        err = rf_error_set(RF_EIO, probe, 0, 0, "the web client is not there (--web-root DIR)");
        goto fail;
    }
    snprintf(probe, sizeof probe, "%s/three/package.json", w->vendor);
    if (access(probe, R_OK) != 0) {
        err = rf_error_set(RF_EIO, w->vendor, 0, 0,
                           "the web client's packages are not installed (scripts/deps.sh "
                           "--web, or npm ci in %s)",
                           w->root);
        goto fail;
    }
    snprintf(probe, sizeof probe, "%s/protocol.proto", w->proto);
    FILE *pf = fopen(probe, "rb");
    if (pf) {
        w->proto_text = malloc(65536);
        if (w->proto_text)
            w->proto_len = fread(w->proto_text, 1, 65536, pf);
        fclose(pf);
    }
    if (!w->proto_len) {
        err = rf_error_set(RF_EIO, probe, 0, 0, "cannot read the protocol for the web client");
        goto fail;
    }
    snprintf(w->config, sizeof w->config,
             "{\"version\":2,\"ws\":\"/ws\",\"images\":{\"width\":%d,\"height\":%d,\"fps\":%.3f}}",
             opt->width > 0 ? opt->width : 640, opt->height > 0 ? opt->height : 360,
             opt->fps > 0 ? opt->fps : 30.0);
    if (pipe(w->notify) < 0) {
        err = rf_error_set(RF_EIO, "--web", 0, 0, "pipe: %s", strerror(errno));
        goto fail;
    }
    fcntl(w->notify[0], F_SETFL, O_NONBLOCK);
    fcntl(w->notify[1], F_SETFL, O_NONBLOCK);
    fcntl(w->notify[0], F_SETFD, FD_CLOEXEC);
    fcntl(w->notify[1], F_SETFD, FD_CLOEXEC);

    static const char *const types[][2] = {
        {".js", "text/javascript"},    {".json", "application/json"}, {".proto", "text/plain"},
        {".vrm", "model/gltf-binary"}, {".glb", "model/gltf-binary"}, {".map", "application/json"}};
    for (int i = 0; i < 6; i++) {
        w->mimes[i].next = i < 5 ? &w->mimes[i + 1] : NULL;
        w->mimes[i].name = types[i][0];
        w->mimes[i].value = types[i][1];
    }
    const char *points[4] = {"/", "/vendor", "/proto", "/config.json"};
    const char *origins[4] = {w->root, w->vendor, "http", "http"};
    for (int i = 0; i < 4; i++) {
        struct lws_http_mount *m = &w->mounts[i];
        m->mount_next = i < 3 ? &w->mounts[i + 1] : NULL;
        m->mountpoint = points[i];
        m->mountpoint_len = (unsigned char)strlen(points[i]);
        m->origin = origins[i];
        m->origin_protocol = i < 2 ? LWSMPRO_FILE : LWSMPRO_CALLBACK;
        m->def = i == 0 ? "index.html" : NULL;
        m->extra_mimetypes = &w->mimes[0];
    }
    lws_set_log_level(w->log ? LLL_ERR : 0, lws_log_line);
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    info.port = w->port;
    info.iface = w->host;
    info.protocols = web_protocols;
    info.mounts = &w->mounts[0];
    info.user = w;
    info.vhost_name = "reflecta";
    info.options = LWS_SERVER_OPTION_VALIDATE_UTF8;
    if (!strchr(w->host, ':'))
        info.options |= LWS_SERVER_OPTION_DISABLE_IPV6;
    w->ctx = lws_create_context(&info);
    if (!w->ctx) {
        err = rf_error_set(RF_EIO, "--web", 0, 0, "cannot listen on %s:%d (in use?)", w->host,
                           w->port);
        goto fail;
    }
    struct lws_vhost *vh = lws_get_vhost_by_name(w->ctx, "reflecta");
    int port = vh ? lws_get_vhost_listen_port(vh) : w->port;
    if (port <= 0) {
        err = rf_error_set(RF_EIO, "--web", 0, 0, "cannot listen on %s:%d", w->host, w->port);
        goto fail;
    }
    w->port = port;
    int v6 = strchr(w->host, ':') != NULL;
    const char *shown = strcmp(w->host, "0.0.0.0") == 0 ? "127.0.0.1" : w->host;
    snprintf(w->url, sizeof w->url, "http://%s%s%s:%d/", v6 ? "[" : "", shown, v6 ? "]" : "", port);
    if (pthread_create(&w->thread, NULL, web_thread, w) != 0) {
        err = rf_error_set(RF_EIO, "--web", 0, 0, "cannot start its thread");
        goto fail;
    }
    w->thread_running = 1;
    if (opt->token && *opt->token && opt->token_made)
        web_log(w, "the client is at %s#token=%s (controls need the token)", w->url, opt->token);
    else
        web_log(w, "the client is at %s%s", w->url,
                opt->token && *opt->token ? " (add #token=TOKEN for controls)" : "");
    *out = w;
    return 0;
fail:
    rf__web_close(w);
    return err;
}

int rf__web_fd(const rf_web *w)
{
    return w ? w->notify[0] : -1;
}

int rf__web_accept(rf_web *w, rf_conn *out)
{
    char junk[64];
    while (read(w->notify[0], junk, sizeof junk) > 0) {
    }
    pthread_mutex_lock(&w->lock);
    int got = w->npending > 0;
    if (got) {
        web_pending p = w->pending[0];
        memmove(w->pending, w->pending + 1, (size_t)(w->npending - 1) * sizeof *w->pending);
        w->npending--;
        memset(out, 0, sizeof *out);
        out->in_fd = out->out_fd = p.fd;
        out->is_socket = 1;
        out->remote = p.remote;
        out->peer_uid = -1; /* a browser: controls need the token */
        snprintf(out->peer, sizeof out->peer, "%s", p.peer);
    }
    pthread_mutex_unlock(&w->lock);
    return got;
}

const char *rf__web_url(const rf_web *w)
{
    return w->url;
}

unsigned long long rf__web_refused(const rf_web *w)
{
    return w ? atomic_load((atomic_ullong *)&w->refused) : 0;
}

/* The wait of rf__web_close for the browsers' last frames: 2 s after the
 * last record that went out to a browser or came in from one, 20 s at most. */
#define WEB_DRAIN_NS     2000000000LL
#define WEB_DRAIN_MAX_NS 20000000000LL

static long long web_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

void rf__web_close(rf_web *w)
{
    if (!w)
        return;
    if (w->thread_running) {
        /* The loop has closed its ends: each bridge sends what the loop
         * wrote before, then a close frame, and the WebSocket closes. The
         * thread runs on until they all have (2 s after the last record either
         * way, 20 s at most), so a stream
         * that ends with the server reaches the browsers whole. The loop's
         * ends it never took are closed first, for their bridges to end. */
        atomic_store(&w->ending, 1);
        pthread_mutex_lock(&w->lock);
        for (int i = 0; i < w->npending; i++)
            close(w->pending[i].fd);
        w->npending = 0;
        pthread_mutex_unlock(&w->lock);
        long long start = web_now_ns(), until = start + WEB_DRAIN_NS;
        unsigned long long moved = atomic_load(&w->moved);
        while (atomic_load(&w->sessions) > 0 && web_now_ns() < until) {
            struct timespec nap = {0, 5000000};
            nanosleep(&nap, NULL);
            unsigned long long now_moved = atomic_load(&w->moved);
            if (now_moved != moved) { /* a slow browser, still taking its frames */
                moved = now_moved;
                until = web_now_ns() + WEB_DRAIN_NS;
                if (until > start + WEB_DRAIN_MAX_NS)
                    until = start + WEB_DRAIN_MAX_NS;
            }
        }
        atomic_store(&w->stop, 1);
        lws_cancel_service(w->ctx);
        pthread_join(w->thread, NULL);
    }
    if (w->ctx)
        lws_context_destroy(w->ctx);
    for (int i = 0; i < w->npending; i++)
        close(w->pending[i].fd);
    if (w->notify[0] >= 0)
        close(w->notify[0]);
    if (w->notify[1] >= 0)
        close(w->notify[1]);
    pthread_mutex_destroy(&w->lock);
    free(w->proto_text);
    free(w);
}

#else /* built without libwebsockets */

int rf__web_open(rf_web **out, const rf__web_options *opt)
{
    (void)out;
    (void)opt;
    return rf_error_set(RF_EUNSUP, "--web", 0, 0,
                        "this build has no web client (libwebsockets; RF_WITH_WEB=ON)");
}

int rf__web_fd(const rf_web *w)
{
    (void)w;
    return -1;
}

int rf__web_accept(rf_web *w, rf_conn *out)
{
    (void)w;
    (void)out;
    return 0;
}

const char *rf__web_url(const rf_web *w)
{
    (void)w;
    return "";
}

unsigned long long rf__web_refused(const rf_web *w)
{
    (void)w;
    return 0;
}

void rf__web_close(rf_web *w)
{
    (void)w;
}

#endif
