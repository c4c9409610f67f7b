/*
 * transport.c - addresses, listeners and connections for the live
 * protocol: Unix domain sockets, a FIFO pair, TCP.
 *
 * A unix socket path is only ever removed when it is a socket nobody
 * answers on (a dead server's), or the one this listener bound (same
 * inode); anything else there is an error that names it.
 */
#define _GNU_SOURCE /* struct ucred, SO_PEERCRED */
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <arpa/inet.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "reflecta/error.h"
#include "reflecta/protocol.h"
#include "reflecta/transport.h"
#include "reflecta/sys/error.h"

/* ---- addresses ---- */

char *rf_addr_default(char *buf, size_t size)
{
    const char *xdg = getenv("XDG_RUNTIME_DIR");
    if (xdg && xdg[0] == '/' && strlen(xdg) < 80)
        snprintf(buf, size, "unix:%s/reflecta.sock", xdg);
    else
        snprintf(buf, size, "unix:/tmp/reflecta-%ld.sock", (long)getuid());
    return buf;
}

static int addr_error(const char *spec, const char *why)
{
    return rf_error_set(RF_EINVAL, spec, 0, 0, "bad address: %s", why);
}

int rf_addr_parse(rf_addr *out, const char *spec)
{
    char def[300];
    rf_addr a;
    memset(&a, 0, sizeof a);
    if (!spec || !*spec)
        spec = rf_addr_default(def, sizeof def);
    if (strncmp(spec, "unix:", 5) == 0 || strncmp(spec, "fifo:", 5) == 0) {
        a.kind = spec[0] == 'u' ? RF_ADDR_UNIX : RF_ADDR_FIFO;
        const char *p = spec + 5;
        if (!*p)
            return addr_error(spec, "needs a path");
        /* sun_path holds 108 bytes; keep room for the fifo names too. */
        if (strlen(p) >= (a.kind == RF_ADDR_UNIX ? 104 : sizeof a.path - 16))
            return addr_error(spec, "path too long");
        snprintf(a.path, sizeof a.path, "%s", p);
    } else if (strncmp(spec, "tcp:", 4) == 0) {
        a.kind = RF_ADDR_TCP;
        const char *p = spec + 4, *colon;
        size_t hostlen;
        if (*p == '[') { /* tcp:[::1]:7000 */
            const char *end = strchr(p, ']');
            if (!end || end[1] != ':')
                return addr_error(spec, "expected tcp:[V6ADDR]:PORT");
            hostlen = (size_t)(end - p - 1);
            if (hostlen >= sizeof a.host)
                return addr_error(spec, "host too long");
            memcpy(a.host, p + 1, hostlen);
            colon = end + 1;
        } else if ((colon = strrchr(p, ':')) != NULL) {
            hostlen = (size_t)(colon - p);
            if (hostlen >= sizeof a.host)
                return addr_error(spec, "host too long");
            memcpy(a.host, p, hostlen);
        } else {
            colon = p - 1; /* tcp:PORT */
        }
        const char *port = colon + 1;
        char *end;
        long v = strtol(port, &end, 10);
        if (!*port || *end || v < 1 || v > 65535)
            return addr_error(spec, "needs a port 1..65535");
        snprintf(a.port, sizeof a.port, "%ld", v);
        if (!a.host[0])
            snprintf(a.host, sizeof a.host, "127.0.0.1");
    } else {
        return addr_error(spec, "expected unix:PATH, fifo:DIR or tcp:HOST:PORT");
    }
    *out = a;
    return 0;
}

char *rf_addr_format(const rf_addr *addr, char *buf, size_t size)
{
    if (addr->kind == RF_ADDR_TCP)
        snprintf(buf, size, strchr(addr->host, ':') ? "tcp:[%s]:%s" : "tcp:%s:%s", addr->host,
                 addr->port);
    else
        snprintf(buf, size, "%s:%s", addr->kind == RF_ADDR_UNIX ? "unix" : "fifo", addr->path);
    return buf;
}

static int host_is_loopback(const char *host)
{
    if (strcmp(host, "localhost") == 0 || strcmp(host, "::1") == 0)
        return 1;
    struct in_addr in;
    if (inet_pton(AF_INET, host, &in) == 1)
        return (ntohl(in.s_addr) >> 24) == 127;
    return 0;
}

int rf_addr_is_local(const rf_addr *addr)
{
    return addr->kind != RF_ADDR_TCP || host_is_loopback(addr->host);
}

static int set_nonblock(int fd)
{
    int fl = fcntl(fd, F_GETFL);
    if (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) < 0)
        return -1;
    return fcntl(fd, F_SETFD, FD_CLOEXEC);
}

static int sockaddr_unix(struct sockaddr_un *sa, const char *path)
{
    memset(sa, 0, sizeof *sa);
    sa->sun_family = AF_UNIX;
    if (strlen(path) >= sizeof sa->sun_path)
        return -1;
    memcpy(sa->sun_path, path, strlen(path) + 1);
    return 0;
}

/* ---- listeners ---- */

struct rf_listener {
    rf_addr addr;
    dev_t sock_dev; /* unix: the socket file bound, removed at the end */
    ino_t sock_ino;
    int fd;        /* listening socket, or the render FIFO (read side) */
    int fifo_busy; /* a fifo client holds the pipe pair */
    char cmd_path[300], render_path[300];
};

static int listen_unix(rf_listener *l)
{
    struct sockaddr_un sa;
    const char *path = l->addr.path;
    if (sockaddr_unix(&sa, path) < 0)
        return rf_error_set(RF_EINVAL, path, 0, 0, "socket path too long");
    int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    if (fd < 0)
        return rf_error_set(RF_EIO, path, 0, 0, "socket: %s", strerror(errno));
    struct stat st;
    if (lstat(path, &st) == 0) {
        if (!S_ISSOCK(st.st_mode)) {
            close(fd);
            return rf_error_set(RF_EIO, path, 0, 0,
                                "exists and is not a socket (left as it is; choose another path)");
        }
        /* A live server answers; a dead one left its socket behind. */
        int probe = socket(AF_UNIX, SOCK_STREAM, 0);
        int rc = probe >= 0 ? connect(probe, (struct sockaddr *)&sa, sizeof sa) : -1;
        int why = errno;
        if (probe >= 0)
            close(probe);
        if (rc == 0) {
            close(fd);
            return rf_error_set(RF_EIO, path, 0, 0, "another server is listening there");
        }
        if (why != ECONNREFUSED) {
            close(fd);
            return rf_error_set(RF_EIO, path, 0, 0, "cannot tell whether a server is there: %s",
                                strerror(why));
        }
        unlink(path);
    }
    if (bind(fd, (struct sockaddr *)&sa, sizeof sa) < 0)
        goto fail;
    if (lstat(path, &st) == 0) {
        l->sock_dev = st.st_dev;
        l->sock_ino = st.st_ino;
    }
    chmod(path, 0600);
    if (listen(fd, 16) < 0 || set_nonblock(fd) < 0)
        goto fail;
    l->fd = fd;
    return 0;
fail : {
    int err = rf_error_set(RF_EIO, path, 0, 0, "cannot listen: %s", strerror(errno));
    close(fd);
    return err;
}
}

static int listen_tcp(rf_listener *l)
{
    struct addrinfo hints, *res = NULL;
    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
    int gai = getaddrinfo(l->addr.host, l->addr.port, &hints, &res);
    if (gai != 0)
        return rf_error_set(RF_EINVAL, l->addr.host, 0, 0, "cannot resolve: %s", gai_strerror(gai));
    int fd = socket(res->ai_family, res->ai_socktype, res->ai_protocol);
    int one = 1;
    if (fd < 0 || setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) < 0 ||
        bind(fd, res->ai_addr, res->ai_addrlen) < 0 || listen(fd, 16) < 0 || set_nonblock(fd) < 0) {
        int err = rf_error_set(RF_EIO, l->addr.host, 0, 0, "cannot listen on port %s: %s",
                               l->addr.port, strerror(errno));
        if (fd >= 0)
            close(fd);
        freeaddrinfo(res);
        return err;
    }
    freeaddrinfo(res);
    l->fd = fd;
    return 0;
}

static int make_fifo(const char *path)
{
    struct stat st;
    if (lstat(path, &st) == 0) {
        if (S_ISFIFO(st.st_mode))
            return 0;
        return rf_error_set(RF_EIO, path, 0, 0, "exists and is not a FIFO");
    }
    if (mkfifo(path, 0600) < 0)
        return rf_error_set(RF_EIO, path, 0, 0, "mkfifo: %s", strerror(errno));
    return 0;
}

static int listen_fifo(rf_listener *l)
{
    int err;
    signal(SIGPIPE, SIG_IGN); /* pipes have no MSG_NOSIGNAL */
    if (mkdir(l->addr.path, 0700) < 0 && errno != EEXIST)
        return rf_error_set(RF_EIO, l->addr.path, 0, 0, "mkdir: %s", strerror(errno));
    if ((err = make_fifo(l->cmd_path)) < 0 || (err = make_fifo(l->render_path)) < 0)
        return err;
    /* Read-write, so the pipe never reports end-of-stream between clients. */
    int fd = open(l->render_path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return rf_error_set(RF_EIO, l->render_path, 0, 0, "open: %s", strerror(errno));
    l->fd = fd;
    return 0;
}

int rf_listener_open(rf_listener **out, const rf_addr *addr, int allow_remote)
{
    char text[300];
    if (!rf_addr_is_local(addr) && !allow_remote)
        return rf_error_set(RF_EINVAL, rf_addr_format(addr, text, sizeof text), 0, 0,
                            "not a loopback address: needs --allow-remote and a token");
    rf_listener *l = calloc(1, sizeof *l);
    if (!l)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    l->addr = *addr;
    l->fd = -1;
    snprintf(l->cmd_path, sizeof l->cmd_path, "%s/command", addr->path);
    snprintf(l->render_path, sizeof l->render_path, "%s/render", addr->path);
    int err = addr->kind == RF_ADDR_UNIX  ? listen_unix(l)
              : addr->kind == RF_ADDR_TCP ? listen_tcp(l)
                                          : listen_fifo(l);
    if (err < 0) {
        free(l);
        return err;
    }
    *out = l;
    return 0;
}

int rf_listener_fd(const rf_listener *l)
{
    return l->fifo_busy ? -1 : l->fd;
}

static void peer_name(const struct sockaddr_storage *ss, char *buf, size_t size, int *remote)
{
    char host[64] = "?";
    int port = 0;
    *remote = 0;
    if (ss->ss_family == AF_INET) {
        const struct sockaddr_in *in = (const struct sockaddr_in *)ss;
        inet_ntop(AF_INET, &in->sin_addr, host, sizeof host);
        port = ntohs(in->sin_port);
        *remote = !host_is_loopback(host);
    } else if (ss->ss_family == AF_INET6) {
        const struct sockaddr_in6 *in6 = (const struct sockaddr_in6 *)ss;
        inet_ntop(AF_INET6, &in6->sin6_addr, host, sizeof host);
        port = ntohs(in6->sin6_port);
        *remote = !(host_is_loopback(host) || strncmp(host, "::ffff:127.", 11) == 0);
    }
    snprintf(buf, size, "%s:%d", host, port);
}

int rf_listener_accept(rf_listener *l, rf_conn *out)
{
    memset(out, 0, sizeof *out);
    if (l->addr.kind == RF_ADDR_FIFO) {
        if (l->fifo_busy)
            return 0;
        /* A client opens command for reading before it writes to render. */
        struct pollfd p = {l->fd, POLLIN, 0};
        if (poll(&p, 1, 0) <= 0 || !(p.revents & POLLIN))
            return 0;
        int wfd = open(l->cmd_path, O_WRONLY | O_NONBLOCK | O_CLOEXEC);
        if (wfd < 0) {
            /* Bytes without a reader: a client that left; drop them. */
            char junk[4096];
            while (read(l->fd, junk, sizeof junk) > 0) {
            }
            return 0;
        }
        out->in_fd = l->fd;
        out->out_fd = wfd;
        out->shared_in = 1;
        out->peer_uid = -1;
        snprintf(out->peer, sizeof out->peer, "fifo");
        l->fifo_busy = 1;
        return 1;
    }
    struct sockaddr_storage ss;
    socklen_t sl = sizeof ss;
    out->peer_uid = -1;
    int fd = accept(l->fd, (struct sockaddr *)&ss, &sl);
    if (fd < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == ECONNABORTED)
            return 0;
        return rf_error_set(RF_EIO, NULL, 0, 0, "accept: %s", strerror(errno));
    }
    if (set_nonblock(fd) < 0) {
        close(fd);
        return rf_error_set(RF_EIO, NULL, 0, 0, "fcntl: %s", strerror(errno));
    }
    out->in_fd = out->out_fd = fd;
    out->is_socket = 1;
    if (l->addr.kind == RF_ADDR_TCP) {
        int one = 1;
        setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        peer_name(&ss, out->peer, sizeof out->peer, &out->remote);
    } else {
        struct ucred cred;
        socklen_t cl = sizeof cred;
        if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &cl) == 0)
            out->peer_uid = (long)cred.uid;
        snprintf(out->peer, sizeof out->peer, "unix");
    }
    return 1;
}

void rf_listener_release(rf_listener *l)
{
    if (l->addr.kind != RF_ADDR_FIFO)
        return;
    /* Whatever the departed client left in the pipe is not for the next. */
    char junk[4096];
    while (read(l->fd, junk, sizeof junk) > 0) {
    }
    l->fifo_busy = 0;
}

void rf_listener_free(rf_listener *l)
{
    if (!l)
        return;
    if (l->fd >= 0)
        close(l->fd);
    struct stat st;
    if (l->addr.kind == RF_ADDR_UNIX && lstat(l->addr.path, &st) == 0 && S_ISSOCK(st.st_mode) &&
        st.st_dev == l->sock_dev && st.st_ino == l->sock_ino)
        unlink(l->addr.path); /* ours, not a file put there since */
    else if (l->addr.kind == RF_ADDR_FIFO) {
        unlink(l->cmd_path);
        unlink(l->render_path);
        rmdir(l->addr.path); /* only when empty */
    }
    free(l);
}

/* ---- connections ---- */

static int wait_fd(int fd, short events, int timeout_ms)
{
    struct pollfd p = {fd, events, 0};
    int n;
    do
        n = poll(&p, 1, timeout_ms);
    while (n < 0 && errno == EINTR);
    return n > 0 ? p.revents : 0;
}

static int connect_socket(rf_conn *out, int fd, const struct sockaddr *sa, socklen_t len,
                          int timeout_ms, const char *what)
{
    if (set_nonblock(fd) < 0)
        goto fail;
    if (connect(fd, sa, len) < 0) {
        if (errno != EINPROGRESS && errno != EAGAIN)
            goto fail;
        int ev = wait_fd(fd, POLLOUT, timeout_ms);
        int soerr = 0;
        socklen_t sl = sizeof soerr;
        if (!ev) {
            errno = ETIMEDOUT;
            goto fail;
        }
        if (getsockopt(fd, SOL_SOCKET, SO_ERROR, &soerr, &sl) < 0 || soerr) {
            errno = soerr ? soerr : errno;
            goto fail;
        }
    }
    out->in_fd = out->out_fd = fd;
    out->is_socket = 1;
    return 0;
fail : {
    int err = rf_error_set(RF_EIO, what, 0, 0, "cannot connect: %s", strerror(errno));
    close(fd);
    return err;
}
}

int rf_conn_connect(rf_conn *out, const rf_addr *addr, int timeout_ms)
{
    char text[300];
    rf_addr_format(addr, text, sizeof text);
    memset(out, 0, sizeof *out);
    out->in_fd = out->out_fd = -1;
    out->peer_uid = -1;
    if (addr->kind == RF_ADDR_UNIX) {
        struct sockaddr_un sa;
        if (sockaddr_unix(&sa, addr->path) < 0)
            return rf_error_set(RF_EINVAL, text, 0, 0, "socket path too long");
        int fd = socket(AF_UNIX, SOCK_STREAM, 0);
        if (fd < 0)
            return rf_error_set(RF_EIO, text, 0, 0, "socket: %s", strerror(errno));
        snprintf(out->peer, sizeof out->peer, "unix");
        return connect_socket(out, fd, (struct sockaddr *)&sa, sizeof sa, timeout_ms, text);
    }
    if (addr->kind == RF_ADDR_TCP) {
        struct addrinfo hints, *res = NULL;
        memset(&hints, 0, sizeof hints);
        hints.ai_family = AF_UNSPEC;
        hints.ai_socktype = SOCK_STREAM;
        hints.ai_flags = AI_NUMERICSERV;
        int gai = getaddrinfo(addr->host, addr->port, &hints, &res);
        if (gai != 0)
            return rf_error_set(RF_EIO, text, 0, 0, "cannot resolve: %s", gai_strerror(gai));
        int fd = socket(res->ai_family, res->ai_socktype, res->ai_protocol);
        if (fd < 0) {
            freeaddrinfo(res);
            return rf_error_set(RF_EIO, text, 0, 0, "socket: %s", strerror(errno));
        }
        int err = connect_socket(out, fd, res->ai_addr, res->ai_addrlen, timeout_ms, text);
        freeaddrinfo(res);
        if (err == 0) {
            int one = 1;
            setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
            snprintf(out->peer, sizeof out->peer, "%.40s:%.8s", addr->host, addr->port);
        }
        return err;
    }
    /* fifo: command for reading first (the server opens it for writing once
     * it sees us on render), then render for writing. */
    char cmd[300], render[300];
    signal(SIGPIPE, SIG_IGN); /* pipes have no MSG_NOSIGNAL */
    snprintf(cmd, sizeof cmd, "%s/command", addr->path);
    snprintf(render, sizeof render, "%s/render", addr->path);
    int rfd = open(cmd, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (rfd < 0)
        return rf_error_set(RF_EIO, text, 0, 0, "no server (%s: %s)", cmd, strerror(errno));
    int wfd = open(render, O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (wfd < 0) {
        int err = rf_error_set(RF_EIO, text, 0, 0, "no server (%s: %s)", render, strerror(errno));
        close(rfd);
        return err;
    }
    out->in_fd = rfd;
    out->out_fd = wfd;
    snprintf(out->peer, sizeof out->peer, "fifo");
    return 0;
}

void rf_conn_close(rf_conn *c)
{
    if (c->in_fd >= 0 && !c->shared_in)
        close(c->in_fd);
    if (c->out_fd >= 0 && c->out_fd != c->in_fd)
        close(c->out_fd);
    c->in_fd = c->out_fd = -1;
}

long rf_conn_write(const rf_conn *c, const void *buf, size_t len)
{
    ssize_t n;
    do
        n = c->is_socket ? send(c->out_fd, buf, len, MSG_NOSIGNAL) : write(c->out_fd, buf, len);
    while (n < 0 && errno == EINTR);
    if (n >= 0)
        return (long)n;
    if (errno == EAGAIN || errno == EWOULDBLOCK)
        return 0;
    return RF_ECLOSED;
}

long rf_conn_writev(const rf_conn *c, const struct iovec *iov, int count)
{
    ssize_t n;
    if (c->is_socket) {
        struct msghdr mh;
        memset(&mh, 0, sizeof mh);
        mh.msg_iov = (struct iovec *)iov;
        mh.msg_iovlen = (size_t)count;
        do
            n = sendmsg(c->out_fd, &mh, MSG_NOSIGNAL);
        while (n < 0 && errno == EINTR);
    } else {
        do
            n = writev(c->out_fd, iov, count);
        while (n < 0 && errno == EINTR);
    }
    if (n >= 0)
        return (long)n;
    if (errno == EAGAIN || errno == EWOULDBLOCK)
        return 0;
    return RF_ECLOSED;
}

long rf_conn_read(const rf_conn *c, void *buf, size_t len)
{
    ssize_t n;
    do
        n = read(c->in_fd, buf, len);
    while (n < 0 && errno == EINTR);
    if (n > 0)
        return (long)n;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
        return 0;
    return RF_ECLOSED;
}
