/*
 * server_client.c - the server's clients (server_impl.h): the shared
 * message pool, each client's ring and its writes, accepting, reading
 * and framing what a client sends, the handshake and authentication,
 * and the controls and rendered images clients send.
 *
 * A frame is encoded once into a reference-counted message and pushed
 * onto each client's ring; the ring is written with writev as far as the
 * socket takes it, and when it is full the oldest message that has not
 * started going out is dropped and counted. Clients are only freed by
 * rf__server_reap_clients, so no handler ever sees one vanish under it.
 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "reflecta/error.h"
#include "reflecta/protocol.h"
#include "reflecta/server.h"
#include "reflecta/transport.h"
#include "reflecta/version.h"

#include "server_impl.h"

#define MSG_POOL_MAX 512

msg_t *rf__server_msg_get(msg_pool *p, size_t cap)
{
    msg_t *m = p->free;
    if (m) {
        p->free = m->next;
        p->count--;
    } else if ((m = calloc(1, sizeof *m)) == NULL) {
        return NULL;
    }
    m->pool = p;
    if (m->cap < cap) {
        uint8_t *nd = realloc(m->data, cap);
        if (!nd) {
            free(m->data);
            free(m);
            return NULL;
        }
        m->data = nd;
        m->cap = cap;
    }
    m->refs = 1;
    m->len = 0;
    return m;
}

void rf__server_msg_release(msg_t *m)
{
    if (!m || --m->refs > 0)
        return;
    msg_pool *p = m->pool;
    if (p && p->count < MSG_POOL_MAX) {
        m->next = p->free;
        p->free = m;
        p->count++;
    } else {
        free(m->data);
        free(m);
    }
}

void rf__server_msg_pool_drain(msg_pool *p)
{
    while (p->free) {
        msg_t *m = p->free;
        p->free = m->next;
        free(m->data);
        free(m);
    }
    p->count = 0;
}
/* ================================================================
 * clients
 * ================================================================ */

void rf__server_client_free(client *c)
{
    for (size_t i = 0; i < c->count; i++)
        rf__server_msg_release(c->ring[(c->head + i) % c->cap]);
    free(c->ring);
    free(c->in);
    rf_conn_close(&c->conn);
    free(c);
}

static void client_push(rf_server *s, client *c, msg_t *m)
{
    if (c->count == c->cap) {
        /* Drop the oldest message that has not started going out. */
        if (c->head_off == 0) {
            rf__server_msg_release(c->ring[c->head]);
            c->head = (c->head + 1) % c->cap;
        } else {
            size_t second = (c->head + 1) % c->cap;
            rf__server_msg_release(c->ring[second]);
            c->ring[second] = c->ring[c->head];
            c->head = second;
        }
        c->count--;
        c->dropped++;
        s->st.dropped++;
    }
    m->refs++;
    c->ring[(c->head + c->count) % c->cap] = m;
    c->count++;
}

/* Writes what the client takes now. 0, or RF_ECLOSED when it is gone. */
int rf__server_client_flush(client *c)
{
    while (c->count > 0) {
        struct iovec iov[32];
        int n = 0;
        for (size_t i = 0; i < c->count && n < 32; i++) {
            msg_t *m = c->ring[(c->head + i) % c->cap];
            size_t off = i == 0 ? c->head_off : 0;
            iov[n].iov_base = m->data + off;
            iov[n].iov_len = m->len - off;
            n++;
        }
        long w = rf_conn_writev(&c->conn, iov, n);
        if (w < 0)
            return RF_ECLOSED;
        if (w == 0)
            return 0;
        size_t left = (size_t)w;
        while (left > 0 && c->count > 0) {
            msg_t *m = c->ring[c->head];
            size_t rest = m->len - c->head_off;
            if (left < rest) {
                c->head_off += left;
                break;
            }
            left -= rest;
            rf__server_msg_release(m);
            c->head = (c->head + 1) % c->cap;
            c->count--;
            c->head_off = 0;
            c->sent++;
        }
    }
    return 0;
}

static void client_drop(rf_server *s, size_t index, const char *why)
{
    client *c = s->clients[index];
    rf__server_log(s, "client %u (%s%s%s) left: %s; sent %llu, dropped %llu", c->id, c->conn.peer,
                   c->role[0] ? " " : "", c->role, why, (unsigned long long)c->sent,
                   (unsigned long long)c->dropped);
    if (c->conn.shared_in && s->listener)
        rf_listener_release(s->listener);
    rf__server_client_free(c);
    s->clients[index] = s->clients[--s->nclients];
    s->st.clients_now = s->nclients;
}

/* Marks a client to be dropped. Clients are only freed by rf__server_reap_clients,
 * at the top of the loop, so no handler ever sees one vanish under it. */
void rf__server_client_kill(client *c, const char *why)
{
    if (!c->dead)
        c->dead = why;
}

void rf__server_reap_clients(rf_server *s)
{
    for (size_t i = s->nclients; i-- > 0;)
        if (s->clients[i]->dead)
            client_drop(s, i, s->clients[i]->dead);
}

void rf__server_broadcast(rf_server *s, msg_t *m)
{
    for (size_t i = 0; i < s->nclients; i++) {
        client *c = s->clients[i];
        if (c->authed && !c->dead)
            client_push(s, c, m);
    }
    for (size_t i = 0; i < s->nclients; i++) {
        client *c = s->clients[i];
        if (c->authed && !c->dead && rf__server_client_flush(c) < 0)
            rf__server_client_kill(c, "connection closed");
    }
}

msg_t *rf__server_encode(rf_server *s, const rf_message *msg, const rf_frame *frame,
                         const rf_take_meta *meta)
{
    size_t len = 0;
    msg_t *m = rf__server_msg_get(&s->pool, 4096);
    if (!m)
        return NULL;
    int err = rf_protocol_encode_into(m->data, m->cap, &len, msg, frame, meta);
    if (err == RF_ERANGE && len > m->cap) {
        uint8_t *nd = realloc(m->data, len);
        if (!nd) {
            rf__server_msg_release(m);
            return NULL;
        }
        m->data = nd;
        m->cap = len;
        err = rf_protocol_encode_into(m->data, m->cap, &len, msg, frame, meta);
    }
    if (err < 0) {
        rf__server_msg_release(m);
        return NULL;
    }
    m->len = len;
    return m;
}

void rf__server_make_hello(rf_server *s)
{
    rf_message m;
    rf_message_init(&m, RF_MSG_HELLO);
    snprintf(m.hello.software, sizeof m.hello.software, "reflecta " RF_VERSION_STRING);
    snprintf(m.hello.source, sizeof m.hello.source, "%s", s->meta.source);
    m.hello.has_meta = 1;
    m.hello.meta = s->meta;
    rf__server_msg_release(s->hello);
    s->hello = rf__server_encode(s, &m, NULL, NULL);
}

/* ================================================================
 * input from clients
 * ================================================================ */

/* A client-chosen recording name: a plain file name, no directories. */
static int plain_name(const char *p)
{
    return p[0] && p[0] != '.' && !strchr(p, '/') && strlen(p) < 200;
}

static void handle_control(rf_server *s, client *c, const rf_control *ctl)
{
    char path[4096];
    const char *want = NULL;
    if ((ctl->type == RF_CONTROL_START || ctl->type == RF_CONTROL_TOGGLE) && ctl->path[0]) {
        if (!plain_name(ctl->path)) {
            rf__server_log(s, "client %u: refused recording path '%s' (a plain file name only)",
                           c->id, ctl->path);
            return;
        }
        snprintf(path, sizeof path, "%s/%s", s->opt.record_dir ? s->opt.record_dir : ".",
                 ctl->path);
        if (access(path, F_OK) == 0 && !s->writer) {
            rf__server_log(s, "client %u: refused recording to '%s': the file exists", c->id, path);
            return;
        }
        want = path;
    }
    switch (ctl->type) {
    case RF_CONTROL_START:
        rf_server_record_start(s, want);
        break;
    case RF_CONTROL_STOP:
        rf_server_record_stop(s);
        break;
    case RF_CONTROL_TOGGLE:
        if (s->writer)
            rf_server_record_stop(s);
        else
            rf_server_record_start(s, want);
        break;
    case RF_CONTROL_MARK:
        rf_server_mark(s, ctl->label);
        break;
    default:
        s->st.bad_input++;
    }
}

static int token_equal(const char *a, const char *b)
{
    size_t la = strlen(a), lb = strlen(b);
    unsigned diff = la != lb;
    for (size_t i = 0; i < la && i < lb; i++)
        diff |= (unsigned)(a[i] ^ b[i]);
    return diff == 0;
}

static void handle_message(rf_server *s, client *c, const uint8_t *data, size_t len)
{
    rf_message m;
    if (rf_protocol_decode(&m, NULL, data, len) < 0) {
        s->st.bad_input++;
        return;
    }
    if (m.kind == RF_MSG_HELLO) {
        snprintf(c->role, sizeof c->role, "%s", m.hello.role);
        if (!c->authed) {
            if (s->opt.token && token_equal(m.hello.token, s->opt.token)) {
                c->authed = 1;
                rf__server_log(s, "client %u (%s) authenticated", c->id, c->conn.peer);
            } else {
                s->st.bad_input++;
            }
        }
        return;
    }
    if (!c->authed) {
        s->st.bad_input++;
        return;
    }
    if (m.kind == RF_MSG_CONTROL)
        handle_control(s, c, &m.control);
}

static void handle_image(rf_server *s, client *c, const uint8_t *data, size_t len)
{
    rf_image_header h;
    if (!c->authed || rf_image_header_unpack(&h, data, len) < 0) {
        s->st.bad_input++;
        return;
    }
    int64_t now = rf_mono_ns();
    c->images++;
    s->st.images++;
    s->st.image_bytes += len;
    /* Rendered fps over the last 2 s window (over everything until then). */
    if (c->win_start_ns == 0 || now - c->win_start_ns >= 2000000000ll) {
        c->win_start_ns = now;
        c->win_images = 0;
    }
    if (c->win_images++ > 0 && now > c->win_start_ns) {
        c->fps = (double)(c->win_images - 1) * 1e9 / (double)(now - c->win_start_ns);
        s->st.image_fps = c->fps;
    }
    if (s->y4m.running)
        rf__y4m_offer(&s->y4m, &h, data + RF_IMAGE_HEADER_SIZE, len - RF_IMAGE_HEADER_SIZE);
    if (s->win.running) {
        char who[96];
        snprintf(who, sizeof who, "%s", c->role[0] ? c->role : c->conn.peer);
        rf__frames_window_offer(&s->win, &h, data + RF_IMAGE_HEADER_SIZE,
                                len - RF_IMAGE_HEADER_SIZE, who, c->fps);
        if (!s->win_logged)
            snprintf(s->win_first, sizeof s->win_first, "%ux%u from client %u (%s)", h.width,
                     h.height, c->id, who);
    }
}

/* Reads and handles what the client sent. 0, or <0 to drop the client. */
int rf__server_client_read(rf_server *s, client *c)
{
    size_t budget = READ_BUDGET;
    for (;;) {
        /* What the next record needs: its length word, then the record. */
        size_t need = 4;
        if (c->in_len >= 4) {
            uint32_t word = rf_le32_get(c->in);
            uint32_t len = word & ~RF_PROTOCOL_IMAGE_BIT;
            int image = (word & RF_PROTOCOL_IMAGE_BIT) != 0;
            if (image ? len > RF_PROTOCOL_MAX_IMAGE : len > RF_PROTOCOL_MAX_MESSAGE) {
                s->st.bad_input++;
                return rf_error_set(RF_EPARSE, c->conn.peer, 0, 0, "record of %u bytes", len);
            }
            need = 4 + (size_t)len;
            if (c->in_len >= need) {
                if (image)
                    handle_image(s, c, c->in + 4, len);
                else
                    handle_message(s, c, c->in + 4, len);
                memmove(c->in, c->in + need, c->in_len - need);
                c->in_len -= need;
                continue;
            }
        }
        if (budget == 0)
            return 0;
        size_t want = need - c->in_len;
        if (want < 65536)
            want = 65536; /* read ahead: small records come in bunches */
        if (c->in_cap < c->in_len + want) {
            size_t cap = c->in_len + want;
            uint8_t *nb = realloc(c->in, cap);
            if (!nb)
                return rf_error_set(RF_ENOMEM, c->conn.peer, 0, 0, "out of memory");
            c->in = nb;
            c->in_cap = cap;
        }
        long n = rf_conn_read(&c->conn, c->in + c->in_len, c->in_cap - c->in_len);
        if (n < 0)
            return (int)n;
        if (n == 0)
            return 0;
        c->in_len += (size_t)n;
        budget = (size_t)n >= budget ? 0 : budget - (size_t)n;
    }
}

void rf__server_accept_clients(rf_server *s)
{
    for (int k = 0; k < 16; k++) {
        rf_conn conn;
        int rc = rf_listener_accept(s->listener, &conn);
        if (rc < 0) {
            rf__server_log_error(s, "accept");
            return;
        }
        if (rc == 0)
            return;
        if (s->nclients == MAX_CLIENTS) {
            rf__server_log(s, "refused a client: %d connected already", MAX_CLIENTS);
            if (conn.shared_in)
                rf_listener_release(s->listener);
            rf_conn_close(&conn);
            continue;
        }
        client *c = calloc(1, sizeof *c);
        if (c)
            c->ring = calloc(s->opt.queue, sizeof *c->ring);
        if (!c || !c->ring) {
            free(c);
            rf_conn_close(&conn);
            continue;
        }
        c->conn = conn;
        c->cap = s->opt.queue;
        c->id = ++s->next_id;
        c->connected_ns = rf_mono_ns();
        /* tcp with a token: nothing flows until the client's Hello has it. */
        c->authed = !(s->addr.kind == RF_ADDR_TCP && s->opt.token);
        s->clients[s->nclients++] = c;
        s->st.clients_total++;
        s->st.clients_now = s->nclients;
        rf__server_log(s, "client %u connected (%s)%s", c->id, conn.peer,
                       c->authed ? "" : ", waiting for its token");
        if (s->hello) {
            /* The handshake goes first, even before authentication. */
            s->hello->refs++;
            c->ring[c->count++] = s->hello;
            if (rf__server_client_flush(c) < 0)
                rf__server_client_kill(c, "connection closed");
        }
    }
}
