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
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "reflecta/error.h"
#include "reflecta/protocol.h"
#include "reflecta/server.h"
#include "reflecta/transport.h"
#include "reflecta/version.h"
#include "reflecta/sys/error.h"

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
    free(c->lat_ms);
    rf_conn_close(&c->conn);
    free(c);
}

void rf__server_note_frame(rf_server *s, int64_t t_us, int64_t left_ns)
{
    size_t k = (size_t)(s->st.frames % SENT_KEEP);
    s->sent_t_us[k] = t_us;
    s->sent_ns[k] = left_ns;
}

/* An image showing frame time t_us: the latency from its frame leaving the
 * source, once a frame (a client repeating an image is not measured). */
static void note_latency(rf_server *s, client *c, int64_t t_us, int64_t now)
{
    if (c->lat_n && t_us == c->lat_last_t)
        return;
    size_t n = s->st.frames < SENT_KEEP ? (size_t)s->st.frames : SENT_KEEP;
    for (size_t i = 0; i < n; i++) {
        if (s->sent_t_us[i] != t_us || s->sent_ns[i] == 0)
            continue;
        if (!c->lat_ms && (c->lat_ms = calloc(LAT_KEEP, sizeof *c->lat_ms)) == NULL)
            return;
        c->lat_ms[c->lat_n++ % LAT_KEEP] = (float)((double)(now - s->sent_ns[i]) / 1e6);
        c->lat_last_t = t_us;
        return;
    }
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

size_t rf__server_client_latency(const client *c, double *p50, double *p99)
{
    size_t n = c->lat_n < LAT_KEEP ? (size_t)c->lat_n : LAT_KEEP;
    *p50 = *p99 = 0;
    float *v = n ? malloc(n * sizeof *v) : NULL;
    if (!v)
        return 0;
    memcpy(v, c->lat_ms, n * sizeof *v);
    qsort(v, n, sizeof *v, cmp_float);
    *p50 = v[n / 2];
    *p99 = v[(n * 99) / 100 < n ? (n * 99) / 100 : n - 1];
    free(v);
    return n;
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

void rf__server_client_send(rf_server *s, client *c, msg_t *m)
{
    if (c->dead)
        return;
    client_push(s, c, m);
    if (rf__server_client_flush(c) < 0)
        rf__server_client_kill(c, "connection closed");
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
    s->input_bytes -= c->in_cap;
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
    /* A client that sent a control and closed at once may be found gone
     * by a write before its bytes were read: they are read now. */
    for (size_t i = 0; i < s->nclients; i++) {
        client *c = s->clients[i];
        if (c->dead && !c->read_last && strcmp(c->dead, "connection closed") == 0) {
            c->read_last = 1;
            (void)rf__server_client_read(s, c);
        }
    }
    for (size_t i = s->nclients; i-- > 0;)
        if (s->clients[i]->dead)
            client_drop(s, i, s->clients[i]->dead);
}

void rf__server_broadcast(rf_server *s, msg_t *m)
{
    for (size_t i = 0; i < s->nclients; i++) {
        client *c = s->clients[i];
        if (c->authed && c->hello && !c->dead)
            client_push(s, c, m);
    }
    for (size_t i = 0; i < s->nclients; i++) {
        client *c = s->clients[i];
        if (c->authed && c->hello && !c->dead && rf__server_client_flush(c) < 0)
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
 *
 * Until a client is ready (its Hello came, with the token when the stream
 * needs one) it may send PREAUTH_BYTES in all, in PREAUTH_NS; after that
 * a message may be CLIENT_MAX_MESSAGE long and an image exactly what its
 * header says, within the server's image limit. The input buffer grows
 * with the bytes that came, never with what a length word declares, and
 * all clients' buffers together stay within INPUT_BUDGET.
 * ================================================================ */

/* Logs a refusal: the first ones, then one in a thousand (the rest are
 * counted in the summary). */
static void log_refusal(rf_server *s, uint64_t n, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void log_refusal(rf_server *s, uint64_t n, const char *fmt, ...)
{
    if (n > 20 && n % 1000 != 0)
        return;
    char line[600];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    rf__server_log(s, "%s%s", line, n == 20 ? " (further refusals are counted)" : "");
}

/* A client-chosen take name: one plain file name. NULL, or why not. */
static const char *bad_take_name(const char *p)
{
    if (!p[0])
        return "empty";
    if (p[0] == '.')
        return "starts with a dot";
    if (strlen(p) >= 200)
        return "longer than 199 bytes";
    for (const unsigned char *q = (const unsigned char *)p; *q; q++) {
        if (*q == '/' || *q == '\\')
            return "a separator ('/' or '\\'): a plain file name only";
        if (*q < 0x20 || *q == 0x7f)
            return "a control character";
    }
    return NULL;
}

static const char *const control_names[] = {"start", "stop",   "mark", "toggle",
                                            "pause", "resume", "seek"};

static void handle_control(rf_server *s, client *c, const rf_control *ctl)
{
    const char *what = (unsigned)ctl->type < 7 ? control_names[ctl->type] : "an unknown control";
    if (!c->control) {
        s->st.refused_controls++;
        log_refusal(s, s->st.refused_controls,
                    "client %u (%s): refused %s: no credential (the token, or a unix socket of "
                    "the same user)",
                    c->id, c->conn.peer, what);
        return;
    }
    if (ctl->type >= RF_CONTROL_PAUSE && ctl->type <= RF_CONTROL_SEEK) {
        rf__server_play_control(s, c, ctl);
        return;
    }
    const char *name = NULL;
    if ((ctl->type == RF_CONTROL_START || ctl->type == RF_CONTROL_TOGGLE) && ctl->path[0]) {
        const char *why = bad_take_name(ctl->path);
        if (why) {
            char shown[300];
            rf_text_escape(shown, sizeof shown, ctl->path);
            rf__server_log(s, "client %u: refused recording name '%s': %s", c->id, shown, why);
            if (!s->writer)
                rf__server_record_failed(s, shown, why);
            return;
        }
        name = ctl->path;
    }
    switch (ctl->type) {
    case RF_CONTROL_START:
        rf__server_record_start_named(s, name);
        break;
    case RF_CONTROL_STOP:
        rf_server_record_stop(s);
        break;
    case RF_CONTROL_TOGGLE:
        if (s->writer)
            rf_server_record_stop(s);
        else
            rf__server_record_start_named(s, name);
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
        rf_text_escape(c->role, sizeof c->role, m.hello.role);
        c->hello = 1;
        if (s->token[0] && m.hello.token[0] && token_equal(m.hello.token, s->token)) {
            if (!c->authed || !c->control)
                rf__server_log(s, "client %u (%s) authenticated", c->id, c->conn.peer);
            c->authed = c->control = 1;
        } else if (m.hello.token[0]) {
            s->st.bad_input++;
        }
        if (c->authed)
            rf__server_play_hello(s, c);
        return;
    }
    if (!c->authed || !c->hello) {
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
    int64_t now = rf_protocol_mono_ns();
    note_latency(s, c, h.t_us, now);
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

static int client_ready(const client *c)
{
    return c->hello && c->authed;
}

/* Refuses the record the client announced. Always <0. */
static int refuse_record(rf_server *s, client *c, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static int refuse_record(rf_server *s, client *c, const char *fmt, ...)
{
    char why[200];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof why, fmt, ap);
    va_end(ap);
    s->st.bad_input++;
    s->st.refused_records++;
    log_refusal(s, s->st.refused_records, "client %u (%s): refused a record: %s", c->id,
                c->conn.peer, why);
    return rf_error_set(RF_EPARSE, c->conn.peer, 0, 0, "%s", why);
}

/* The longest the record starting at c->in may be, checked as soon as its
 * length word (and an image's header) are in. 0 and *need, or <0. */
static int check_record(rf_server *s, client *c, size_t *need)
{
    uint32_t word = rf_le32_get(c->in);
    uint32_t len = word & ~RF_PROTOCOL_IMAGE_BIT;
    int image = (word & RF_PROTOCOL_IMAGE_BIT) != 0;
    if (!client_ready(c)) {
        if (image)
            return refuse_record(s, c, "an image before its Hello");
        if (4 + (size_t)len > PREAUTH_BYTES)
            return refuse_record(s, c, "%u bytes before its Hello (limit %u)", len,
                                 (unsigned)PREAUTH_BYTES);
    } else if (!image && len > CLIENT_MAX_MESSAGE) {
        return refuse_record(s, c, "a message of %u bytes, larger than %u", len,
                             (unsigned)CLIENT_MAX_MESSAGE);
    } else if (image) {
        uint64_t limit = (uint64_t)s->image_max_pixels * 4 + RF_IMAGE_HEADER_SIZE;
        if (len > limit || len < RF_IMAGE_HEADER_SIZE)
            return refuse_record(s, c, "an image record of %u bytes (limit %llu)", len,
                                 (unsigned long long)limit);
        if (c->in_len >= 4 + RF_IMAGE_HEADER_SIZE) {
            /* The header must describe exactly the record announced. */
            rf_image_header h;
            if (rf_image_header_unpack(&h, c->in + 4, len) < 0) {
                rf_error_clear();
                return refuse_record(s, c,
                                     "an image record of %u bytes whose header does not "
                                     "describe it",
                                     len);
            }
            if ((uint64_t)h.width * h.height > s->image_max_pixels)
                return refuse_record(s, c, "a %ux%u image (limit %llu pixels)", h.width, h.height,
                                     (unsigned long long)s->image_max_pixels);
        }
    }
    *need = 4 + (size_t)len;
    return 0;
}

/* Makes room for at least one more byte toward need, growing with what
 * came, within the connection's and the server's budgets. 0 or <0. */
static int grow_input(rf_server *s, client *c, size_t need)
{
    size_t want = need > c->in_len + 65536 ? need : c->in_len + 65536; /* read ahead */
    if (!client_ready(c))
        want = PREAUTH_BYTES;
    if (c->in_cap >= want || c->in_cap > c->in_len)
        return 0;
    size_t cap = c->in_cap ? c->in_cap * 2 : 65536;
    if (cap > want)
        cap = want;
    if (s->input_bytes - c->in_cap + cap > INPUT_BUDGET) {
        s->st.over_budget++;
        log_refusal(s, s->st.over_budget,
                    "client %u (%s): dropped: the clients' input buffers would pass %u MiB", c->id,
                    c->conn.peer, (unsigned)(INPUT_BUDGET >> 20));
        return rf_error_set(RF_ENOMEM, c->conn.peer, 0, 0, "over the input budget");
    }
    uint8_t *nb = realloc(c->in, cap);
    if (!nb)
        return rf_error_set(RF_ENOMEM, c->conn.peer, 0, 0, "out of memory");
    s->input_bytes = s->input_bytes - c->in_cap + cap;
    c->in = nb;
    c->in_cap = cap;
    return 0;
}

/* After a large record, the buffer shrinks back unless records that size
 * keep coming. */
static void shrink_input(rf_server *s, client *c, size_t last)
{
    size_t keep = last > 65536 ? last : 65536;
    if (c->in_cap <= 2 * keep || c->in_len > 65536)
        return;
    uint8_t *nb = realloc(c->in, 65536);
    if (!nb)
        return;
    s->input_bytes = s->input_bytes - c->in_cap + 65536;
    c->in = nb;
    c->in_cap = 65536;
}

/* Reads and handles what the client sent. 0, or <0 to drop the client. */
int rf__server_client_read(rf_server *s, client *c)
{
    size_t budget = READ_BUDGET, last = 0;
    for (;;) {
        /* What the next record needs: its length word, then the record. */
        size_t need = 4;
        if (c->in_len >= 4) {
            int err = check_record(s, c, &need);
            if (err < 0)
                return err;
            if (c->in_len >= need) {
                uint32_t word = rf_le32_get(c->in);
                if (word & RF_PROTOCOL_IMAGE_BIT)
                    handle_image(s, c, c->in + 4, need - 4);
                else
                    handle_message(s, c, c->in + 4, need - 4);
                memmove(c->in, c->in + need, c->in_len - need);
                c->in_len -= need;
                last = need > last ? need : last;
                continue;
            }
        }
        if (budget == 0)
            break;
        if (!client_ready(c) && c->in_len >= PREAUTH_BYTES)
            return refuse_record(s, c, "%zu bytes before its Hello (limit %u)", c->in_len,
                                 (unsigned)PREAUTH_BYTES);
        int err = grow_input(s, c, need);
        if (err < 0)
            return err;
        size_t room = c->in_cap - c->in_len;
        if (!client_ready(c) && room > PREAUTH_BYTES - c->in_len)
            room = PREAUTH_BYTES - c->in_len;
        long n = rf_conn_read(&c->conn, c->in + c->in_len, room);
        if (n < 0)
            return (int)n;
        if (n == 0)
            break;
        c->in_len += (size_t)n;
        budget = (size_t)n >= budget ? 0 : budget - (size_t)n;
    }
    shrink_input(s, c, last);
    return 0;
}

int rf__server_client_add(rf_server *s, const rf_conn *conn)
{
    client *c = calloc(1, sizeof *c);
    if (c)
        c->ring = calloc(s->opt.queue, sizeof *c->ring);
    if (!c || !c->ring) {
        free(c);
        return RF_ENOMEM;
    }
    c->conn = *conn;
    c->cap = s->opt.queue;
    c->id = ++s->next_id;
    c->connected_ns = rf_protocol_mono_ns();
    /* tcp with --token: nothing flows until the client's Hello has it. */
    c->authed = !(s->addr.kind == RF_ADDR_TCP && s->opt.token);
    /* Controls need the token, but from a unix socket of our own user. */
    c->control = conn->peer_uid >= 0 && (uid_t)conn->peer_uid == geteuid();
    s->clients[s->nclients++] = c;
    s->st.clients_total++;
    s->st.clients_now = s->nclients;
    rf__server_log(s, "client %u connected (%s)%s", c->id, conn->peer,
                   c->authed ? "" : ", waiting for its token");
    if (s->hello) {
        /* The handshake goes first, even before authentication. */
        s->hello->refs++;
        c->ring[c->count++] = s->hello;
        if (rf__server_client_flush(c) < 0)
            rf__server_client_kill(c, "connection closed");
    }
    return 0;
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
            s->st.refused_clients++;
            log_refusal(s, s->st.refused_clients, "refused a client: %d connected already",
                        MAX_CLIENTS);
            if (conn.shared_in)
                rf_listener_release(s->listener);
            rf_conn_close(&conn);
            continue;
        }
        if (rf__server_client_add(s, &conn) < 0)
            rf_conn_close(&conn);
    }
}

/* Clients that did not say Hello (with the token the stream needs) in
 * time are closed: a silent connection holds no slot for long. */
void rf__server_client_deadlines(rf_server *s, int64_t now)
{
    for (size_t i = 0; i < s->nclients; i++) {
        client *c = s->clients[i];
        if (!client_ready(c) && now - c->connected_ns > PREAUTH_NS) {
            s->st.preauth_timeouts++;
            rf__server_client_kill(c,
                                   c->hello ? "no valid token within 2 s" : "no Hello within 2 s");
        }
    }
}
