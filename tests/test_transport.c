/*
 * test_transport.c - addresses, listeners and connections over unix, fifo
 * and tcp loopback, then a server and the client library in one process.
 */
#include <pthread.h>
#include <stdint.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "reflecta/client.h"
#include "reflecta/format.h"
#include "reflecta/error.h"
#include "reflecta/protocol.h"
#include "reflecta/server.h"
#include "reflecta/transport.h"
#include "test.h"

static void test_addresses(void)
{
    rf_addr a;
    char buf[300];
    CHECK(rf_addr_parse(&a, "unix:/tmp/x.sock") == 0);
    CHECK(a.kind == RF_ADDR_UNIX);
    CHECK(strcmp(a.path, "/tmp/x.sock") == 0);
    CHECK(rf_addr_is_local(&a));
    CHECK(rf_addr_parse(&a, "fifo:/tmp/pipes") == 0);
    CHECK(a.kind == RF_ADDR_FIFO);
    CHECK(rf_addr_parse(&a, "tcp:7000") == 0);
    CHECK(a.kind == RF_ADDR_TCP);
    CHECK(strcmp(a.host, "127.0.0.1") == 0);
    CHECK(strcmp(a.port, "7000") == 0);
    CHECK(rf_addr_is_local(&a));
    CHECK(rf_addr_parse(&a, "tcp::7001") == 0);
    CHECK(strcmp(a.host, "127.0.0.1") == 0);
    CHECK(rf_addr_parse(&a, "tcp:[::1]:7002") == 0);
    CHECK(strcmp(a.host, "::1") == 0);
    CHECK(rf_addr_is_local(&a));
    CHECK(strcmp(rf_addr_format(&a, buf, sizeof buf), "tcp:[::1]:7002") == 0);
    CHECK(rf_addr_parse(&a, "tcp:127.4.5.6:80") == 0);
    CHECK(rf_addr_is_local(&a));
    CHECK(rf_addr_parse(&a, "tcp:localhost:80") == 0);
    CHECK(rf_addr_is_local(&a));
    CHECK(rf_addr_parse(&a, "tcp:0.0.0.0:80") == 0);
    CHECK(!rf_addr_is_local(&a));
    CHECK(rf_addr_parse(&a, "tcp:192.0.2.1:80") == 0);
    CHECK(!rf_addr_is_local(&a));
    CHECK(rf_addr_parse(&a, NULL) == 0);
    CHECK(a.kind == RF_ADDR_UNIX);
    CHECK(rf_addr_parse(&a, "") == 0);
    CHECK(a.kind == RF_ADDR_UNIX);
    CHECK(rf_addr_parse(&a, "udp:1") == RF_EINVAL);
    CHECK(rf_addr_parse(&a, "tcp:host:") == RF_EINVAL);
    CHECK(rf_addr_parse(&a, "tcp:host:70000") == RF_EINVAL);
    CHECK(rf_addr_parse(&a, "tcp:[::1]7000") == RF_EINVAL);
    CHECK(rf_addr_parse(&a, "unix:") == RF_EINVAL);
    char longp[200];
    memset(longp, 'a', sizeof longp);
    memcpy(longp, "unix:/", 6);
    longp[sizeof longp - 1] = 0;
    CHECK(rf_addr_parse(&a, longp) == RF_EINVAL);
    /* A non-loopback listener needs allow_remote (nothing is bound). */
    rf_listener *l = NULL;
    CHECK(rf_addr_parse(&a, "tcp:0.0.0.0:1") == 0);
    CHECK(rf_listener_open(&l, &a, 0) == RF_EINVAL);
    CHECK(l == NULL);
}

static int64_t now_ms(void)
{
    return rf_protocol_mono_ns() / 1000000;
}

static void pause_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000};
    nanosleep(&ts, NULL);
}

/* Accepts within 2 s (a fifo client shows up once it has written). */
static int accept_wait(rf_listener *l, rf_conn *c)
{
    int64_t until = now_ms() + 2000;
    while (now_ms() < until) {
        int rc = rf_listener_accept(l, c);
        if (rc != 0)
            return rc;
        pause_ms(1);
    }
    return 0;
}

static long read_wait(const rf_conn *c, void *buf, size_t len)
{
    int64_t until = now_ms() + 2000;
    size_t got = 0;
    while (got < len && now_ms() < until) {
        long n = rf_conn_read(c, (uint8_t *)buf + got, len - got);
        if (n < 0)
            return got ? (long)got : n;
        got += (size_t)n;
        if (n == 0)
            pause_ms(1);
    }
    return (long)got;
}

static void pair_roundtrip(const char *spec)
{
    rf_addr a;
    rf_listener *l = NULL;
    rf_conn srv, cli;
    char msg[] = "hello, reflecta", back[sizeof msg];
    REQUIRE(rf_addr_parse(&a, spec) == 0);
    REQUIRE(rf_listener_open(&l, &a, 0) == 0);
    REQUIRE(rf_conn_connect(&cli, &a, 2000) == 0);
    /* The client speaks first (a fifo server learns of it that way). */
    CHECK(rf_conn_write(&cli, msg, sizeof msg) == (long)sizeof msg);
    REQUIRE(accept_wait(l, &srv) == 1);
    CHECK(read_wait(&srv, back, sizeof back) == (long)sizeof back);
    CHECK(memcmp(msg, back, sizeof msg) == 0);
    CHECK(rf_conn_write(&srv, "pong", 4) == 4);
    CHECK(read_wait(&cli, back, 4) == 4);
    CHECK(memcmp(back, "pong", 4) == 0);
    /* Nothing pending reads as 0, not as the end. */
    CHECK(rf_conn_read(&srv, back, sizeof back) == 0);
    rf_conn_close(&cli);
    if (a.kind != RF_ADDR_FIFO) {
        CHECK(read_wait(&srv, back, sizeof back) == RF_ECLOSED);
    } else {
        /* The pipe to a departed reader reports the end on write. */
        int64_t until = now_ms() + 2000;
        long w = 0;
        while (w >= 0 && now_ms() < until)
            w = rf_conn_write(&srv, "x", 1);
        CHECK(w == RF_ECLOSED);
        rf_listener_release(l);
    }
    rf_conn_close(&srv);
    rf_listener_free(l);
}

static void test_transports(void)
{
    char dir[512], spec[700];
    test_tmp_path(dir, sizeof dir, "");
    snprintf(spec, sizeof spec, "unix:%s/tt-%ld.sock", dir, (long)getpid());
    pair_roundtrip(spec);
    snprintf(spec, sizeof spec, "fifo:%s/tt-%ld.pipes", dir, (long)getpid());
    pair_roundtrip(spec);
    /* tcp on a free loopback port: try a few. */
    for (int k = 0; k < 20; k++) {
        rf_addr a;
        rf_listener *l = NULL;
        snprintf(spec, sizeof spec, "tcp:127.0.0.1:%d",
                 30000 + (int)((getpid() * 7 + k * 131) % 20000));
        if (rf_addr_parse(&a, spec) == 0 && rf_listener_open(&l, &a, 0) == 0) {
            rf_listener_free(l);
            pair_roundtrip(spec);
            break;
        }
    }
}

static void test_unix_stale_and_live(void)
{
    char dir[512], path[700], spec[720];
    test_tmp_path(dir, sizeof dir, "");
    snprintf(path, sizeof path, "%s/stale-%ld.sock", dir, (long)getpid());
    snprintf(spec, sizeof spec, "unix:%s", path);
    rf_addr a;
    rf_listener *l1 = NULL, *l2 = NULL;
    REQUIRE(rf_addr_parse(&a, spec) == 0);
    FILE *fp = fopen(path, "w"); /* a leftover that is no socket at all */
    if (fp)
        fclose(fp);
    unlink(path);
    REQUIRE(rf_listener_open(&l1, &a, 0) == 0);
    CHECK(rf_listener_open(&l2, &a, 0) == RF_EIO); /* a live server is there */
    rf_listener_free(l1);
    struct stat st;
    CHECK(stat(path, &st) != 0); /* removed at close */
}

/* ---- a server and the client library in one process ---- */

static void *server_main(void *arg)
{
    rf_server_run(arg);
    return NULL;
}

static void test_server_client(void)
{
    char dir[512], spec[700], rec[700];
    test_tmp_path(dir, sizeof dir, "");
    snprintf(spec, sizeof spec, "unix:%s/sc-%ld.sock", dir, (long)getpid());
    snprintf(rec, sizeof rec, "%s/sc-%ld.mocap", dir, (long)getpid());
    rf_server_options opt;
    rf_server_options_init(&opt);
    opt.listen = spec;
    opt.wait_clients = 1;
    opt.max_frames = 45;
    opt.timeout_s = 20;
    opt.record_path = rec;
    opt.log = NULL;
    rf_server *s = NULL;
    REQUIRE(rf_server_create(&s, "synthetic:bodies=2", &opt) == 0);
    CHECK(strcmp(rf_server_address(s), spec) == 0);
    pthread_t th;
    REQUIRE(pthread_create(&th, NULL, server_main, s) == 0);
    rf_client *c = NULL;
    rf_client_options co;
    rf_client_options_init(&co);
    co.role = "unit";
    int rc = rf_client_connect(&c, spec, &co);
    CHECK(rc == 0);
    if (rc == 0) {
        const rf_take_meta *m = rf_client_meta(c);
        CHECK(m->joint_count == RF_KINECT_JOINTS);
        CHECK(m->joint_set == RF_JOINTS_KINECT2);
        CHECK(m->face_channel_count == RF_KINECT_FACE_UNITS);
        CHECK(rf_client_server_hello(c)->version == RF_PROTOCOL_VERSION);
        uint64_t frames = 0, last = 0;
        int order = 1, started = 0;
        rf_client_event ev;
        while ((rc = rf_client_next(c, &ev, 3000)) > 0) {
            if (ev.msg.kind == RF_MSG_RECORD && ev.msg.record.type == RF_RECORD_STARTED)
                started = 1;
            if (ev.msg.kind != RF_MSG_FRAME)
                continue;
            order &= frames == 0 || ev.msg.seq == last + 1;
            last = ev.msg.seq;
            frames++;
            CHECK(ev.frame->body_count == 2);
            CHECK(ev.recv_mono_ns >= ev.msg.send_mono_ns);
        }
        CHECK(rc == RF_ECLOSED);
        CHECK(frames == 45);
        CHECK(order);
        CHECK(started);
        rf_client_stats st;
        rf_client_stats_get(c, &st);
        CHECK(st.gaps == 0);
        CHECK(st.bad == 0);
        rf_client_free(c);
    }
    pthread_join(th, NULL);
    rf_server_stats st;
    rf_server_stats_get(s, &st);
    CHECK(st.frames == 45);
    CHECK(st.recorded == 45);
    CHECK(st.dropped == 0);
    rf_server_free(s);
    rf_take take;
    CHECK(rf_take_read_file(&take, rec, RF_FMT_UNKNOWN) == 0);
    CHECK(take.count == 45);
    rf_take_dispose(&take);
    unlink(rec);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_addresses);
    RUN(test_transports);
    RUN(test_unix_stale_and_live);
    RUN(test_server_client);
    return TEST_EXIT();
}
