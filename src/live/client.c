/*
 * client.c - connect to a live server, read length-framed messages,
 * send controls and rendered images.
 *
 * Reading never assumes one message per read (the 2015 client's defect):
 * bytes accumulate in a buffer and every complete record in it is taken
 * in turn. A record longer than RF_PROTOCOL_MAX_MESSAGE ends the
 * connection, since the stream can no longer be trusted.
 */
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/client.h"
#include "reflecta/error.h"
#include "reflecta/transport.h"
#include "reflecta/version.h"
#include "reflecta/sys/error.h"

#include "token.h"

struct rf_client {
    rf_conn conn;
    rf_addr addr;
    rf_hello server;
    rf_take_meta meta;
    rf_frame frame;
    int frame_ready;
    uint8_t *buf;
    size_t len, cap, off; /* bytes [off, len) are unread */
    int64_t read_ns;      /* when the last bytes came */
    int got_bytes;        /* fifo: a read of 0 before any byte means "not yet" */
    int64_t last_seq;
    rf_client_stats st;
};

void rf_client_options_init(rf_client_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->timeout_ms = 3000;
}

static int send_all(rf_client *c, const struct iovec *iov_in, int count, int timeout_ms)
{
    struct iovec iov[8];
    int n = count < 8 ? count : 8;
    memcpy(iov, iov_in, (size_t)n * sizeof *iov);
    int first = 0;
    int64_t until = timeout_ms >= 0 ? rf_protocol_mono_ns() + (int64_t)timeout_ms * 1000000 : 0;
    while (first < n) {
        long w = rf_conn_writev(&c->conn, iov + first, n - first);
        if (w < 0)
            return rf_error_set(RF_ECLOSED, c->conn.peer, 0, 0, "the server closed");
        size_t left = (size_t)w;
        while (first < n && left >= iov[first].iov_len) {
            left -= iov[first].iov_len;
            first++;
        }
        if (first < n && left > 0) {
            iov[first].iov_base = (uint8_t *)iov[first].iov_base + left;
            iov[first].iov_len -= left;
        }
        if (first == n)
            break;
        if (w == 0) {
            int64_t now = rf_protocol_mono_ns();
            if (timeout_ms >= 0 && now >= until)
                return rf_error_set(RF_EAGAIN, c->conn.peer, 0, 0, "the server does not read");
            struct pollfd p = {c->conn.out_fd, POLLOUT, 0};
            int wait = timeout_ms < 0 ? -1 : (int)((until - now) / 1000000 + 1);
            if (poll(&p, 1, wait) < 0 && errno != EINTR)
                return rf_error_set(RF_EIO, c->conn.peer, 0, 0, "poll: %s", strerror(errno));
            if (p.revents & (POLLERR | POLLNVAL))
                return rf_error_set(RF_ECLOSED, c->conn.peer, 0, 0, "the server closed");
        }
    }
    return 0;
}

static int send_message(rf_client *c, const rf_message *m)
{
    uint8_t *data;
    size_t len;
    int err = rf_protocol_encode(&data, &len, 0, m, NULL, NULL);
    if (err < 0)
        return err;
    struct iovec iov = {data, len};
    err = send_all(c, &iov, 1, 2000);
    free(data);
    return err;
}

/* Takes the next complete record from the buffer: 1 and the payload, 0 if
 * none is complete, <0 for a record that cannot be right. */
static int take_record(rf_client *c, const uint8_t **data, size_t *len)
{
    size_t have = c->len - c->off;
    if (have < 4)
        return 0;
    uint32_t word = rf_le32_get(c->buf + c->off);
    if (word > RF_PROTOCOL_MAX_MESSAGE)
        return rf_error_set(RF_EPARSE, c->conn.peer, 0, 0,
                            "record of %u bytes from the server (limit %u)", word,
                            RF_PROTOCOL_MAX_MESSAGE);
    if (have < 4 + (size_t)word)
        return 0;
    *data = c->buf + c->off + 4;
    *len = word;
    c->off += 4 + (size_t)word;
    return 1;
}

/* Reads what is there without waiting. 1 bytes came, 0 none, <0 closed. */
static int fill(rf_client *c)
{
    if (c->off > 0 && (c->off == c->len || c->off > c->cap / 2)) {
        memmove(c->buf, c->buf + c->off, c->len - c->off);
        c->len -= c->off;
        c->off = 0;
    }
    /* Room for a whole pending record (its length is checked in take_record). */
    size_t want = 65536, have = c->len - c->off;
    if (have >= 4) {
        uint32_t word = rf_le32_get(c->buf + c->off);
        if (word <= RF_PROTOCOL_MAX_MESSAGE && 4 + (size_t)word > have + want)
            want = 4 + (size_t)word - have;
    }
    if (c->cap - c->len < want) {
        size_t cap = c->len + want;
        uint8_t *nb = realloc(c->buf, cap);
        if (!nb)
            return rf_error_set(RF_ENOMEM, c->conn.peer, 0, 0, "out of memory");
        c->buf = nb;
        c->cap = cap;
    }
    long n = rf_conn_read(&c->conn, c->buf + c->len, c->cap - c->len);
    if (n == RF_ECLOSED && !c->conn.is_socket && !c->got_bytes)
        return 0; /* fifo: the server has not opened its end yet */
    if (n < 0)
        return rf_error_set(RF_ECLOSED, c->conn.peer, 0, 0, "the server closed the connection");
    if (n == 0)
        return 0;
    c->got_bytes = 1;
    c->len += (size_t)n;
    c->st.bytes += (uint64_t)n;
    c->read_ns = rf_protocol_mono_ns();
    return 1;
}

static int apply_hello(rf_client *c, const rf_hello *h)
{
    c->server = *h;
    if (!h->has_meta)
        return 0;
    if (c->frame_ready && h->meta.joint_count != c->meta.joint_count) {
        rf_frame_dispose(&c->frame);
        c->frame_ready = 0;
    }
    c->meta = h->meta;
    if (!c->frame_ready) {
        int err = rf_frame_init(&c->frame, c->meta.joint_count);
        if (err < 0)
            return err;
        c->frame_ready = 1;
    }
    return 0;
}

int rf_client_next(rf_client *c, rf_client_event *ev, int timeout_ms)
{
    int64_t until = timeout_ms > 0 ? rf_protocol_mono_ns() + (int64_t)timeout_ms * 1000000 : 0;
    for (;;) {
        const uint8_t *data = NULL;
        size_t len = 0;
        int rc = take_record(c, &data, &len);
        if (rc < 0)
            return rc;
        if (rc > 0) {
            rf_message m;
            c->st.messages++;
            if (rf_protocol_decode(&m, c->frame_ready ? &c->frame : NULL, data, len) < 0) {
                c->st.bad++;
                continue;
            }
            if (m.kind == RF_MSG_HELLO) {
                int err = apply_hello(c, &m.hello);
                if (err < 0)
                    return err;
            } else if (m.kind == RF_MSG_FRAME) {
                c->st.frames++;
                if (!m.legacy && c->last_seq >= 0 && (int64_t)m.seq > c->last_seq + 1)
                    c->st.gaps += m.seq - (uint64_t)c->last_seq - 1;
                if (!m.legacy)
                    c->last_seq = (int64_t)m.seq;
            }
            ev->msg = m;
            ev->frame = m.kind == RF_MSG_FRAME && c->frame_ready ? &c->frame : NULL;
            ev->recv_mono_ns = c->read_ns;
            return 1;
        }
        /* Sockets: try a read first (cheap); FIFOs only once poll says so. */
        if (c->conn.is_socket) {
            rc = fill(c);
            if (rc < 0)
                return rc;
            if (rc > 0)
                continue;
        }
        int wait;
        if (timeout_ms < 0) {
            wait = -1;
        } else if (timeout_ms == 0) {
            wait = 0;
        } else {
            int64_t now = rf_protocol_mono_ns();
            if (now >= until)
                return 0;
            wait = (int)((until - now + 999999) / 1000000);
        }
        struct pollfd p = {c->conn.in_fd, POLLIN, 0};
        int n = poll(&p, 1, wait);
        if (n < 0 && errno != EINTR)
            return rf_error_set(RF_EIO, c->conn.peer, 0, 0, "poll: %s", strerror(errno));
        if (n <= 0) {
            if (timeout_ms == 0)
                return 0;
            continue;
        }
        rc = fill(c);
        if (rc < 0)
            return rc;
        if (rc == 0 && timeout_ms == 0)
            return 0;
    }
}

int rf_client_connect(rf_client **out, const char *addr, const rf_client_options *opt)
{
    rf_client_options defaults;
    int err;
    if (!opt) {
        rf_client_options_init(&defaults);
        opt = &defaults;
    }
    rf_client *c = calloc(1, sizeof *c);
    if (!c)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    c->conn.in_fd = c->conn.out_fd = -1;
    c->last_seq = -1;
    rf_take_meta_init_kinect(&c->meta);
    if ((err = rf_addr_parse(&c->addr, addr)) < 0)
        goto fail;
    if (c->addr.kind == RF_ADDR_FIFO)
        signal(SIGPIPE, SIG_IGN); /* pipes have no MSG_NOSIGNAL */
    int timeout = opt->timeout_ms > 0 ? opt->timeout_ms : 3000;
    if ((err = rf_conn_connect(&c->conn, &c->addr, timeout)) < 0)
        goto fail;
    if ((err = rf_frame_init(&c->frame, c->meta.joint_count)) < 0)
        goto fail;
    c->frame_ready = 1;
    rf_message hello;
    rf_message_init(&hello, RF_MSG_HELLO);
    snprintf(hello.hello.software, sizeof hello.hello.software, "reflecta " RF_VERSION_STRING);
    /* No token given: the one a server of this user wrote for this address. */
    char found[128] = "", atext[300];
    if ((!opt->token || !*opt->token) &&
        rf__token_find(rf_addr_format(&c->addr, atext, sizeof atext), found, sizeof found) < 1)
        found[0] = '\0';
    snprintf(hello.hello.token, sizeof hello.hello.token, "%s",
             opt->token && *opt->token ? opt->token : found);
    snprintf(hello.hello.role, sizeof hello.hello.role, "%s", opt->role ? opt->role : "");
    if ((err = send_message(c, &hello)) < 0)
        goto fail;
    /* The server's Hello comes first on every connection. */
    rf_client_event ev;
    int rc = rf_client_next(c, &ev, timeout);
    if (rc <= 0 || ev.msg.kind != RF_MSG_HELLO) {
        char text[300];
        err = rc < 0 ? rc
                     : rf_error_set(RF_EIO, rf_addr_format(&c->addr, text, sizeof text), 0, 0,
                                    "no handshake from the server within %d ms", timeout);
        goto fail;
    }
    *out = c;
    return 0;
fail:
    rf_client_free(c);
    return err;
}

const rf_take_meta *rf_client_meta(const rf_client *c)
{
    return &c->meta;
}

const rf_hello *rf_client_server_hello(const rf_client *c)
{
    return &c->server;
}

int rf_client_fd(const rf_client *c)
{
    return c->conn.in_fd;
}

int rf_client_control(rf_client *c, rf_control_type type, const char *arg)
{
    rf_message m;
    rf_message_init(&m, RF_MSG_CONTROL);
    m.control.type = type;
    if (arg && type == RF_CONTROL_MARK)
        snprintf(m.control.label, sizeof m.control.label, "%s", arg);
    else if (arg)
        snprintf(m.control.path, sizeof m.control.path, "%s", arg);
    return send_message(c, &m);
}

int rf_client_send_image(rf_client *c, const rf_image_header *h, const void *pixels, int timeout_ms)
{
    size_t bpp = rf_pixel_size(h->format);
    uint64_t bytes = (uint64_t)h->width * h->height * bpp;
    if (!bpp || !h->width || !h->height || bytes + RF_IMAGE_HEADER_SIZE > RF_PROTOCOL_MAX_IMAGE)
        return rf_error_set(RF_EINVAL, "image", 0, 0, "bad image %ux%u format %u", h->width,
                            h->height, h->format);
    uint8_t head[4 + RF_IMAGE_HEADER_SIZE];
    rf_protocol_le32_put(head, (uint32_t)(bytes + RF_IMAGE_HEADER_SIZE) | RF_PROTOCOL_IMAGE_BIT);
    rf_image_header_pack(head + 4, h);
    struct iovec iov[2] = {{head, sizeof head}, {(void *)pixels, (size_t)bytes}};
    return send_all(c, iov, 2, timeout_ms);
}

void rf_client_stats_get(const rf_client *c, rf_client_stats *out)
{
    *out = c->st;
}

void rf_client_free(rf_client *c)
{
    if (!c)
        return;
    rf_conn_close(&c->conn);
    if (c->frame_ready)
        rf_frame_dispose(&c->frame);
    free(c->buf);
    free(c);
}
