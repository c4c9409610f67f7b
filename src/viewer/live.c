/*
 * live.c - the viewer's two loops: live (a client of `reflecta serve`:
 * frames in, rendered images back) and offline (a take to a .y4m and a
 * contact sheet, no server).
 */
#include "view_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/client.h"
#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/protocol.h"
#include "reflecta/sys/error.h"

/* ---- live ---- */

void rf_view_run_options_init(rf_view_run_options *run)
{
    memset(run, 0, sizeof *run);
    run->send_timeout_ms = 2000;
}

/* Reports a posing failure once: the stream goes on. */
static void live_warn(int *warned, const char *what)
{
    if (*warned)
        return;
    char buf[1024];
    fprintf(stderr, "reflecta view: %s: %s (reported once)\n", what,
            rf_error_format(buf, sizeof buf));
    *warned = 1;
}

/* The verbose status line. */
static void live_status(const rf_view_run_stats *st, int64_t render_ns, const char *when)
{
    fprintf(stderr,
            "reflecta view: %s%llu frames in, %llu images out, %.1f ms render, %llu visemes, "
            "%llu images speaking\n",
            when, (unsigned long long)st->received, (unsigned long long)st->rendered,
            st->rendered ? (double)render_ns / 1e6 / (double)st->rendered : 0.0,
            (unsigned long long)st->visemes, (unsigned long long)st->speaking);
}

int rf_view_run(const rf_view_options *opt, const rf_view_run_options *run,
                rf_view_run_stats *stats)
{
    rf_view_run_options def_run;
    rf_view_options def_opt;
    if (!run) {
        rf_view_run_options_init(&def_run);
        run = &def_run;
    }
    if (!opt) {
        rf_view_options_init(&def_opt);
        opt = &def_opt;
    }
    rf_view_run_stats st;
    memset(&st, 0, sizeof st);
    rf_view *v = NULL;
    rf_client *c = NULL;
    uint8_t *px = NULL;
    int err;
    if ((err = rf_view_create(&v, opt)) < 0)
        goto done;
    rf_client_options co;
    rf_client_options_init(&co);
    co.role = "viewer";
    co.token = run->token;
    if ((err = rf_client_connect(&c, run->addr, &co)) < 0)
        goto done;
    size_t bytes = (size_t)opt->width * (size_t)opt->height * 4;
    px = malloc(bytes);
    if (!px) {
        err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        goto done;
    }
    int64_t period = opt->fps > 0 ? (int64_t)(1e9 / opt->fps) : 0;
    int64_t start = rf_protocol_mono_ns(), next = start, first = 0, last = 0;
    int64_t until = run->timeout_s > 0 ? start + (int64_t)(run->timeout_s * 1e9) : 0;
    int64_t status_at = start + 5000000000LL;
    int64_t shown_t_us = 0, render_ns = 0, send_ns = 0;
    int fresh = 0, warned = 0;
    for (;;) {
        if (run->stop && *run->stop)
            break;
        int64_t now = rf_protocol_mono_ns();
        if (until && now >= until)
            break;
        int wait = 200;
        if (period)
            wait = next > now ? (int)((next - now) / 1000000) : 0;
        if (rf_view_has_window(v) && wait > 20)
            wait = 20;
        rf_client_event ev;
        int n = rf_client_next(c, &ev, wait);
        while (n == 1) {
            if (ev.msg.kind == RF_MSG_FRAME && ev.frame) {
                st.received++;
                if (rf_view_set_frame(v, rf_client_meta(c), ev.frame) < 0) {
                    st.pose_errors++;
                    live_warn(&warned, "cannot pose a frame");
                }
                shown_t_us = ev.frame->t_us;
                fresh = 1;
            } else if (ev.msg.kind == RF_MSG_OTHER && ev.msg.legacy_type == 0) {
                /* A viseme of the server's speech, sent when it is due: the
                 * mouth takes it from when it came. */
                if (rf_view_set_viseme(v, ev.msg.viseme, ev.recv_mono_ns) == 0)
                    st.visemes++;
                else
                    rf_error_clear();
            } else if (ev.msg.kind == RF_MSG_OTHER && ev.msg.legacy_type == 1 &&
                       ev.msg.voice_command[0]) {
                /* A spoken camera word ("body", "face", "forward", ...); other
                 * commands (recording control) are the server's business. */
                if (rf_view_camera(v, ev.msg.voice_command) < 0)
                    rf_error_clear();
            } else if (ev.msg.kind == RF_MSG_HELLO) {
                rf_view_reset(v); /* the source was reopened: a new performer, maybe */
            }
            n = rf_client_next(c, &ev, 0);
        }
        if (n == RF_ECLOSED) {
            rf_error_clear();
            break;
        }
        if (n < 0) {
            err = n;
            break;
        }
        if (rf_view_poll_events(v))
            break;
        now = rf_protocol_mono_ns();
        if (period ? now < next : !fresh)
            continue;
        int64_t t0 = rf_protocol_mono_ns();
        rf_view_set_time(v, t0);
        if (rf__mouth_active(&v->mouth))
            st.speaking++;
        if ((err = rf_view_render(v, px)) < 0)
            break;
        int64_t t1 = rf_protocol_mono_ns();
        rf_image_header h = {(uint32_t)opt->width, (uint32_t)opt->height, RF_PIX_BGRA8, st.rendered,
                             shown_t_us};
        if ((err = rf_client_send_image(c, &h, px, run->send_timeout_ms)) < 0) {
            if (err == RF_ECLOSED) { /* the server closed as we sent: the end */
                rf_error_clear();
                err = 0;
            }
            break;
        }
        int64_t t2 = rf_protocol_mono_ns();
        render_ns += t1 - t0;
        send_ns += t2 - t1;
        if (!st.rendered)
            first = t0;
        last = t2;
        st.rendered++;
        fresh = 0;
        if (period) {
            next += period;
            if (next < t2 - period)
                next = t2 + period; /* fell behind: do not try to catch up */
        }
        if (run->verbose && t2 >= status_at) {
            live_status(&st, render_ns, "");
            status_at = t2 + 5000000000LL;
        }
        if (run->frames && st.rendered >= run->frames)
            break;
    }
    if (st.rendered && run->last_png) {
        int e = rf_view_write_png(run->last_png, px, opt->width, opt->height);
        if (e < 0 && err == 0)
            err = e;
    }
    if (run->verbose)
        live_status(&st, render_ns, "done, ");
    if (st.rendered) {
        st.seconds = (double)(last - first) / 1e9;
        st.render_ms = (double)render_ns / 1e6 / (double)st.rendered;
        st.send_ms = (double)send_ns / 1e6 / (double)st.rendered;
    }
done:
    if (stats)
        *stats = st;
    free(px);
    rf_client_free(c);
    rf_view_free(v);
    return err < 0 ? err : 0;
}

/* ---- offline ---- */

enum { SHEET_MAX = 12, SHEET_COLS = 4, SHEET_GAP = 4 };

typedef struct {
    int tile_w, tile_h, cols, rows, count;
    int width, height;
    uint8_t *px; /* BGRA */
} live_sheet;

static int sheet_init(live_sheet *s, int width, int height, uint64_t frames)
{
    memset(s, 0, sizeof *s);
    s->count = frames < SHEET_MAX ? (int)frames : SHEET_MAX;
    s->cols = s->count < SHEET_COLS ? s->count : SHEET_COLS;
    s->rows = (s->count + s->cols - 1) / s->cols;
    s->tile_w = width / 4 > 0 ? width / 4 : 1;
    s->tile_h = height / 4 > 0 ? height / 4 : 1;
    s->width = s->cols * s->tile_w + (s->cols + 1) * SHEET_GAP;
    s->height = s->rows * s->tile_h + (s->rows + 1) * SHEET_GAP;
    s->px = malloc((size_t)s->width * (size_t)s->height * 4);
    if (!s->px)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    for (size_t i = 0; i < (size_t)s->width * (size_t)s->height; i++) {
        s->px[4 * i] = 24;
        s->px[4 * i + 1] = 22;
        s->px[4 * i + 2] = 22;
        s->px[4 * i + 3] = 255;
    }
    return 0;
}

/* The image index shown in tile k. */
static uint64_t sheet_pick(const live_sheet *s, int k, uint64_t frames)
{
    if (s->count <= 1)
        return 0;
    return (uint64_t)llround((double)k * (double)(frames - 1) / (double)(s->count - 1));
}

/* Box-filters an image into tile k. */
static void sheet_put(live_sheet *s, int k, const uint8_t *img, int width, int height)
{
    int ox = SHEET_GAP + (k % s->cols) * (s->tile_w + SHEET_GAP);
    int oy = SHEET_GAP + (k / s->cols) * (s->tile_h + SHEET_GAP);
    for (int ty = 0; ty < s->tile_h; ty++) {
        int y0 = ty * height / s->tile_h, y1 = (ty + 1) * height / s->tile_h;
        if (y1 <= y0)
            y1 = y0 + 1;
        for (int tx = 0; tx < s->tile_w; tx++) {
            int x0 = tx * width / s->tile_w, x1 = (tx + 1) * width / s->tile_w;
            if (x1 <= x0)
                x1 = x0 + 1;
            unsigned sum[3] = {0, 0, 0}, n = 0;
            for (int y = y0; y < y1; y++)
                for (int x = x0; x < x1; x++) {
                    const uint8_t *p = img + 4 * ((size_t)y * (size_t)width + (size_t)x);
                    sum[0] += p[0];
                    sum[1] += p[1];
                    sum[2] += p[2];
                    n++;
                }
            uint8_t *d = s->px + 4 * ((size_t)(oy + ty) * (size_t)s->width + (size_t)(ox + tx));
            for (int c = 0; c < 3; c++)
                d[c] = (uint8_t)((sum[c] + n / 2) / n);
            d[3] = 255;
        }
    }
}

int rf_view_render_take(const char *path, const rf_view_options *opt, uint64_t frames,
                        const char *y4m_path, const char *sheet_path, rf_view_take_stats *stats)
{
    rf_view_options o;
    if (opt)
        o = *opt;
    else
        rf_view_options_init(&o);
    o.mode = RF_VIEW_HEADLESS;
    float fps = o.fps > 0 ? o.fps : 25.0f;
    rf_take take;
    rf_motion m;
    rf_face_track ft;
    rf_view *v = NULL;
    rf_view_y4m *y4m = NULL;
    live_sheet sheet;
    uint8_t *px = NULL;
    int have_motion = 0, have_track = 0, err;
    memset(&sheet, 0, sizeof sheet);
    if ((err = rf_take_read_file(&take, path, RF_FMT_UNKNOWN)) < 0)
        return err;
    uint64_t id = 0;
    if (take.meta.joint_set != RF_JOINTS_KINECT2 || rf_take_body_ids(&take, &id, 1) == 0) {
        err = rf_error_set(RF_EINVAL, path, 0, 0, "no Kinect v2 body to show");
        goto done;
    }
    if ((err = rf_view_create(&v, &o)) < 0)
        goto done;
    if ((err = rf_solve_body(&m, &take, id, "mecanim", &v->solve)) < 0)
        goto done;
    have_motion = 1;
    if (!m.count || m.rig.count != v->rig.count) {
        err = rf_error_set(RF_EINVAL, path, 0, 0, "the body has no samples");
        goto done;
    }
    if (take.meta.face_channel_count) {
        if ((err = rf_face_track_init(&ft, &take)) < 0)
            goto done;
        have_track = 1;
    }
    int64_t t0 = m.t_us[0], t1 = m.t_us[m.count - 1];
    double take_s = (double)(t1 - t0) / 1e6;
    if (!frames)
        frames = (uint64_t)floor(take_s * (double)fps + 1e-6) + 1;
    px = malloc((size_t)o.width * (size_t)o.height * 4);
    if (!px) {
        err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
        goto done;
    }
    if (y4m_path && (err = rf_view_y4m_open(&y4m, y4m_path, o.width, o.height, fps)) < 0)
        goto done;
    if (sheet_path && (err = sheet_init(&sheet, o.width, o.height, frames)) < 0)
        goto done;
    int tile = 0;
    int64_t render_ns = 0;
    for (uint64_t i = 0; i < frames; i++) {
        int64_t t = t0 + (int64_t)llround((double)i * 1e6 / (double)fps);
        rf_pose pose;
        rf_motion_sample(&m, t, 250000, &pose);
        rf__view_pose_rig(v, &m.rig, &pose, m.scale);
        rf_face face;
        if (have_track && rf_face_track_sample(&face, &ft, t, RF_FACE_LINEAR, 250000) == 1 &&
            (err = rf__view_set_face(v, &take.meta, &face)) < 0)
            goto done;
        int64_t a = rf_protocol_mono_ns();
        if ((err = rf_view_render(v, px)) < 0)
            goto done;
        render_ns += rf_protocol_mono_ns() - a;
        if (y4m && (err = rf_view_y4m_write(y4m, px)) < 0)
            goto done;
        while (sheet.px && tile < sheet.count && sheet_pick(&sheet, tile, frames) == i)
            sheet_put(&sheet, tile++, px, o.width, o.height);
    }
    if (y4m) {
        err = rf_view_y4m_close(y4m);
        y4m = NULL;
        if (err < 0)
            goto done;
    }
    if (sheet.px && (err = rf_view_write_png(sheet_path, sheet.px, sheet.width, sheet.height)) < 0)
        goto done;
    if (stats) {
        stats->frames = frames;
        stats->seconds = (double)render_ns / 1e9;
        stats->fps = render_ns > 0 ? (double)frames * 1e9 / (double)render_ns : 0;
        stats->take_s = take_s;
    }
done:
    if (y4m)
        rf_view_y4m_close(y4m);
    free(sheet.px);
    free(px);
    if (have_track)
        rf_face_track_dispose(&ft);
    if (have_motion)
        rf_motion_dispose(&m);
    rf_view_free(v);
    rf_take_dispose(&take);
    return err;
}
