/*
 * frames_window.c - the window of `serve --window`: the latest rendered
 * image from a client, scaled to the window with its aspect ratio kept
 * (black bars), titled with the client, the image's size and the client's
 * rendered fps.
 *
 * One thread owns SDL: it starts SDL's video, creates the window and its
 * renderer, then alternates between SDL's events and the mailbox the live
 * loop fills. The loop never waits for it: an image arriving while the
 * previous one still waits replaces it (counted as not shown). Closing the
 * window, Escape or q asks the loop to stop: a flag the loop reads every
 * turn, and a byte on the loop's wake pipe so it reads it at once.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <SDL.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#include "frames_window.h"

#define FWIN_WAIT_NS   20000000l   /* the longest the thread sleeps between event checks */
#define FWIN_TITLE_NS  500000000ll /* the title changes at most twice a second */
#define FWIN_INITIAL_W 640
#define FWIN_INITIAL_H 360

/* ASCII on purpose: the process runs in the C locale, where SDL 2.26 on
 * x11 leaks a text property on every SDL_SetWindowTitle of a non-ASCII
 * title (LeakSanitizer sees one a title), and the title changes twice a
 * second for as long as the server runs. */
#define FWIN_TITLE_PREFIX "Reflecta - "

/* What the window thread owns: only it touches these. */
typedef struct {
    SDL_Window *win;
    SDL_Renderer *ren;
    SDL_Texture *tex;
    uint32_t tex_w, tex_h;
    uint16_t tex_fmt;
    uint8_t *rgb; /* a GRAY8 image expanded to RGB24 (SDL has no grey texture) */
    size_t rgb_cap;
    int sized;       /* the window was fitted to the first image */
    char title[256]; /* the title shown */
    char want[256];  /* the latest image's, shown when the rate allows */
    int64_t title_ns;
} fwin_sdl;

int rf__frames_window_have_display(void)
{
    const char *names[] = {"DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        const char *v = getenv(names[i]);
        if (v && *v)
            return 1;
    }
    return 0;
}

/* ---- the window thread ---- */

/* SDL's video, once up, stays up until the process ends, as in the viewer
 * (render.c): quitting it closes the display connection, which unloads the
 * Mesa driver behind the renderer, and Mesa leaks blocks as it goes. A
 * later window (one server after another in a process) reuses it. SDL's
 * video belongs to one thread at a time, so a process has one window at a
 * time (fwin_busy). */
static int fwin_video;
static int fwin_busy;
static pthread_mutex_t fwin_busy_lock = PTHREAD_MUTEX_INITIALIZER;

static void fwin_sdl_close(fwin_sdl *v)
{
    if (v->tex)
        SDL_DestroyTexture(v->tex);
    if (v->ren)
        SDL_DestroyRenderer(v->ren);
    if (v->win)
        SDL_DestroyWindow(v->win);
    free(v->rgb);
    memset(v, 0, sizeof *v);
}

/* Clears the window to black and draws the image in the largest rectangle
 * of its shape that fits, centred. */
static void fwin_present(fwin_sdl *v)
{
    int ow = 0, oh = 0;
    SDL_GetRendererOutputSize(v->ren, &ow, &oh);
    SDL_SetRenderDrawColor(v->ren, 0, 0, 0, 255);
    SDL_RenderClear(v->ren);
    if (v->tex && ow > 0 && oh > 0) {
        long w = ow, h = (long)ow * (long)v->tex_h / (long)v->tex_w;
        if (h > oh) {
            h = oh;
            w = (long)oh * (long)v->tex_w / (long)v->tex_h;
        }
        SDL_Rect dst = {(int)((ow - w) / 2), (int)((oh - h) / 2), (int)w, (int)h};
        SDL_RenderCopy(v->ren, v->tex, NULL, &dst);
    }
    SDL_RenderPresent(v->ren);
}

/* Starts SDL's video, the window and a renderer. 0, or -1 with w->error. */
static int fwin_start(frames_window *w, fwin_sdl *v)
{
    /* The program's signals stay its own, and a monitor window has no
     * business keeping the screen awake. */
    SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
    SDL_SetHint(SDL_HINT_VIDEO_ALLOW_SCREENSAVER, "1");
    SDL_SetHint(SDL_HINT_RENDER_SCALE_QUALITY, "linear");
    /* With only $DISPLAY, X11 alone: SDL would try Wayland too (and say so
     * on stderr). An explicit $SDL_VIDEODRIVER still wins over this hint. */
    const char *x = getenv("DISPLAY"), *wl = getenv("WAYLAND_DISPLAY");
    if (x && *x && !(wl && *wl))
        SDL_SetHint(SDL_HINT_VIDEODRIVER, "x11");
    if (!fwin_video) {
        if (SDL_InitSubSystem(SDL_INIT_VIDEO) != 0) {
            const char *name = wl && *wl ? wl : x && *x ? x : "";
            snprintf(w->error, sizeof w->error, "SDL cannot open the display %s: %s", name,
                     SDL_GetError());
            return -1;
        }
        /* SDL falls back on drivers that show nothing; only on request. */
        const char *drv = SDL_GetCurrentVideoDriver(), *want = getenv("SDL_VIDEODRIVER");
        if (drv && (strcmp(drv, "offscreen") == 0 || strcmp(drv, "dummy") == 0) &&
            !(want && *want)) {
            snprintf(w->error, sizeof w->error,
                     "SDL cannot open the display (it has only its %s driver)", drv);
            SDL_QuitSubSystem(SDL_INIT_VIDEO);
            return -1;
        }
        fwin_video = 1;
    }
    v->win = SDL_CreateWindow(FWIN_TITLE_PREFIX "waiting for images", SDL_WINDOWPOS_CENTERED,
                              SDL_WINDOWPOS_CENTERED, FWIN_INITIAL_W, FWIN_INITIAL_H,
                              SDL_WINDOW_RESIZABLE);
    if (!v->win) {
        snprintf(w->error, sizeof w->error, "SDL cannot open a window: %s", SDL_GetError());
        fwin_sdl_close(v);
        return -1;
    }
    /* The display's own renderer where there is one, else SDL's software one. */
    v->ren = SDL_CreateRenderer(v->win, -1, 0);
    if (!v->ren)
        v->ren = SDL_CreateRenderer(v->win, -1, SDL_RENDERER_SOFTWARE);
    if (!v->ren) {
        snprintf(w->error, sizeof w->error, "SDL has no renderer for the window: %s",
                 SDL_GetError());
        fwin_sdl_close(v);
        return -1;
    }
    SDL_RendererInfo info;
    memset(&info, 0, sizeof info);
    SDL_GetRendererInfo(v->ren, &info);
    const char *drv = SDL_GetCurrentVideoDriver();
    snprintf(w->driver, sizeof w->driver, "SDL2 %s, %s renderer", drv ? drv : "?",
             info.name ? info.name : "?");
    fwin_present(v);
    return 0;
}

/* Asks the loop to stop, once. */
static void fwin_ask_stop(frames_window *w, fwin_sdl *v)
{
    pthread_mutex_lock(&w->lock);
    int first = !w->closed;
    w->closed = 1;
    pthread_mutex_unlock(&w->lock);
    if (!first)
        return;
    SDL_HideWindow(v->win); /* gone at once, while the loop winds down */
    char b = 1;
    ssize_t n = write(w->wake_fd, &b, 1);
    (void)n; /* a full pipe has woken the loop already */
}

/* Handles SDL's events; 1 when the window needs drawing again. */
static int fwin_events(frames_window *w, fwin_sdl *v)
{
    int redraw = 0;
    SDL_Event ev;
    while (SDL_PollEvent(&ev)) {
        switch (ev.type) {
        case SDL_QUIT:
            fwin_ask_stop(w, v);
            break;
        case SDL_KEYDOWN:
            if (ev.key.keysym.sym == SDLK_ESCAPE || ev.key.keysym.sym == SDLK_q)
                fwin_ask_stop(w, v);
            break;
        case SDL_WINDOWEVENT:
            if (ev.window.event == SDL_WINDOWEVENT_CLOSE)
                fwin_ask_stop(w, v);
            else if (ev.window.event == SDL_WINDOWEVENT_EXPOSED ||
                     ev.window.event == SDL_WINDOWEVENT_SIZE_CHANGED)
                redraw = 1;
            break;
        default:
            break;
        }
    }
    return redraw;
}

/* The texture layout of each protocol format, so that it reads the bytes
 * as they come. 32-bit formats are taken as packed words with the alpha
 * byte ignored (the viewer clears its background to alpha 0). */
static uint32_t fwin_texture_format(uint16_t fmt)
{
    switch (fmt) {
    case RF_PIX_BGRA8:
        return SDL_BYTEORDER == SDL_LIL_ENDIAN ? SDL_PIXELFORMAT_RGB888 /* XRGB8888 */
                                               : SDL_PIXELFORMAT_BGRX8888;
    case RF_PIX_RGBA8:
        return SDL_BYTEORDER == SDL_LIL_ENDIAN ? SDL_PIXELFORMAT_BGR888 /* XBGR8888 */
                                               : SDL_PIXELFORMAT_RGBX8888;
    case RF_PIX_RGB8:
    case RF_PIX_GRAY8:
        return SDL_PIXELFORMAT_RGB24;
    default:
        return SDL_PIXELFORMAT_UNKNOWN;
    }
}

/* Fits the window to the first image: its own size, or smaller to fit the
 * display. Later size changes are letterboxed into the window as it is. */
static void fwin_fit(fwin_sdl *v, uint32_t iw, uint32_t ih)
{
    v->sized = 1;
    long w = iw, h = ih;
    SDL_Rect b;
    int d = SDL_GetWindowDisplayIndex(v->win);
    if (d >= 0 && SDL_GetDisplayUsableBounds(d, &b) == 0 && b.w > 0 && b.h > 0) {
        long mw = b.w * 9L / 10, mh = b.h * 9L / 10;
        if (w > mw) {
            h = h * mw / w;
            w = mw;
        }
        if (h > mh) {
            w = w * mh / h;
            h = mh;
        }
    }
    if (w < 1)
        w = 1;
    if (h < 1)
        h = 1;
    SDL_SetWindowSize(v->win, (int)w, (int)h);
    SDL_SetWindowPosition(v->win, SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED);
}

/* Puts an image into the texture. 0, or -1 when it cannot be shown. */
static int fwin_upload(fwin_sdl *v, const rf_image_header *h, const uint8_t *px)
{
    uint32_t fmt = fwin_texture_format(h->format);
    size_t bpp = rf_pixel_size(h->format);
    if (fmt == SDL_PIXELFORMAT_UNKNOWN || bpp == 0)
        return -1;
    size_t n = (size_t)h->width * h->height;
    const uint8_t *src = px;
    int pitch = (int)(h->width * (h->format == RF_PIX_GRAY8 ? 3 : bpp));
    if (h->format == RF_PIX_GRAY8) {
        if (v->rgb_cap < 3 * n) {
            uint8_t *nb = realloc(v->rgb, 3 * n);
            if (!nb)
                return -1;
            v->rgb = nb;
            v->rgb_cap = 3 * n;
        }
        for (size_t i = 0; i < n; i++)
            v->rgb[3 * i] = v->rgb[3 * i + 1] = v->rgb[3 * i + 2] = px[i];
        src = v->rgb;
    }
    if (!v->tex || v->tex_w != h->width || v->tex_h != h->height || v->tex_fmt != h->format) {
        if (v->tex)
            SDL_DestroyTexture(v->tex);
        v->tex = SDL_CreateTexture(v->ren, fmt, SDL_TEXTUREACCESS_STREAMING, (int)h->width,
                                   (int)h->height);
        if (!v->tex)
            return -1; /* over the renderer's largest texture, or out of memory */
        SDL_SetTextureBlendMode(v->tex, SDL_BLENDMODE_NONE);
        v->tex_w = h->width;
        v->tex_h = h->height;
        v->tex_fmt = h->format;
    }
    if (!v->sized)
        fwin_fit(v, h->width, h->height);
    return SDL_UpdateTexture(v->tex, NULL, src, pitch) == 0 ? 0 : -1;
}

/* The title for the latest image. A new client or size shows at once; a
 * new fps waits for the next slot (FWIN_TITLE_NS), and fwin_title_flush
 * shows it then even when no image follows. */
static void fwin_title_flush(fwin_sdl *v, int now_too)
{
    int64_t now = rf_protocol_mono_ns();
    if (strcmp(v->want, v->title) == 0 ||
        (!now_too && v->title_ns && now - v->title_ns < FWIN_TITLE_NS))
        return;
    memcpy(v->title, v->want, sizeof v->title);
    v->title_ns = now;
    SDL_SetWindowTitle(v->win, v->title);
}

static void fwin_title(fwin_sdl *v, const char *client, const rf_image_header *h, double fps)
{
    char head[200];
    snprintf(head, sizeof head, FWIN_TITLE_PREFIX "%s %ux%u ", client, h->width, h->height);
    int same_head = strncmp(v->title, head, strlen(head)) == 0;
    snprintf(v->want, sizeof v->want, "%s%.1f fps", head, fps);
    fwin_title_flush(v, !same_head);
}

static void *fwin_main(void *arg)
{
    frames_window *w = arg;
    fwin_sdl v;
    memset(&v, 0, sizeof v);
    int ok = fwin_start(w, &v) == 0;
    pthread_mutex_lock(&w->lock);
    w->ready = ok ? 1 : -1;
    pthread_cond_broadcast(&w->cond);
    pthread_mutex_unlock(&w->lock);
    if (!ok) {
        SDL_TLSCleanup(); /* SDL's error text and other per-thread blocks */
        return NULL;
    }
    uint8_t *work = NULL;
    size_t work_cap = 0;
    char client[sizeof w->box_client];
    for (;;) {
        int redraw = fwin_events(w, &v);
        pthread_mutex_lock(&w->lock);
        if (!w->box.full && !w->quit && !redraw) {
            struct timespec ts;
            clock_gettime(CLOCK_MONOTONIC, &ts);
            ts.tv_nsec += FWIN_WAIT_NS;
            if (ts.tv_nsec >= 1000000000l) {
                ts.tv_sec++;
                ts.tv_nsec -= 1000000000l;
            }
            pthread_cond_timedwait(&w->cond, &w->lock, &ts);
        }
        if (w->quit) {
            pthread_mutex_unlock(&w->lock);
            break;
        }
        rf_image_header h;
        double fps = w->box_fps;
        int got = rf__image_box_take(&w->box, &work, &work_cap, &h, NULL);
        if (got)
            memcpy(client, w->box_client, sizeof client);
        pthread_mutex_unlock(&w->lock);
        int fresh = 0;
        if (got && fwin_upload(&v, &h, work) == 0) {
            fwin_title(&v, client, &h, fps);
            fresh = redraw = 1;
        }
        if (redraw)
            fwin_present(&v);
        fwin_title_flush(&v, 0);
        if (got) {
            pthread_mutex_lock(&w->lock);
            if (fresh)
                w->shown++;
            else
                w->not_shown++;
            pthread_mutex_unlock(&w->lock);
        }
    }
    free(work);
    fwin_sdl_close(&v);
    SDL_TLSCleanup();
    return NULL;
}

/* ---- the loop's side ---- */

int rf__frames_window_open(frames_window *w, int wake_fd)
{
    memset(w, 0, sizeof *w);
    w->wake_fd = wake_fd;
    if (!rf__frames_window_have_display())
        return rf_error_set(RF_EIO, "window", 0, 0,
                            "no display to open it on ($DISPLAY and $WAYLAND_DISPLAY are unset)");
    pthread_mutex_lock(&fwin_busy_lock);
    int busy = fwin_busy;
    fwin_busy = 1;
    pthread_mutex_unlock(&fwin_busy_lock);
    if (busy)
        return rf_error_set(RF_EIO, "window", 0, 0,
                            "another server of this process has the window (one at a time)");
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_mutex_init(&w->lock, NULL);
    pthread_cond_init(&w->cond, &ca);
    pthread_condattr_destroy(&ca);
    int err = 0;
    if (pthread_create(&w->thread, NULL, fwin_main, w) != 0) {
        err = rf_error_set(RF_EIO, "window", 0, 0, "cannot start the window thread");
        goto fail;
    }
    pthread_mutex_lock(&w->lock);
    while (w->ready == 0)
        pthread_cond_wait(&w->cond, &w->lock);
    pthread_mutex_unlock(&w->lock);
    if (w->ready < 0) {
        pthread_join(w->thread, NULL);
        err = rf_error_set(RF_EIO, "window", 0, 0, "%s", w->error);
        goto fail;
    }
    w->running = 1;
    return 0;
fail:
    pthread_mutex_destroy(&w->lock);
    pthread_cond_destroy(&w->cond);
    pthread_mutex_lock(&fwin_busy_lock);
    fwin_busy = 0;
    pthread_mutex_unlock(&fwin_busy_lock);
    return err;
}

void rf__frames_window_offer(frames_window *w, const rf_image_header *h, const uint8_t *px,
                             size_t len, const char *client, double fps)
{
    if (!w->running)
        return;
    pthread_mutex_lock(&w->lock);
    w->not_shown += rf__image_box_put(&w->box, h, px, len);
    if (w->box.full) {
        snprintf(w->box_client, sizeof w->box_client, "%s", client ? client : "");
        w->box_fps = fps;
        pthread_cond_signal(&w->cond);
    }
    pthread_mutex_unlock(&w->lock);
}

int rf__frames_window_poll(frames_window *w, uint64_t *shown, uint64_t *not_shown)
{
    if (!w->running) {
        *shown = *not_shown = 0;
        return 0;
    }
    pthread_mutex_lock(&w->lock);
    *shown = w->shown;
    *not_shown = w->not_shown;
    int closed = w->closed;
    pthread_mutex_unlock(&w->lock);
    return closed;
}

void rf__frames_window_close(frames_window *w)
{
    if (!w->running)
        return;
    pthread_mutex_lock(&w->lock);
    w->quit = 1;
    pthread_cond_signal(&w->cond);
    pthread_mutex_unlock(&w->lock);
    pthread_join(w->thread, NULL);
    rf__image_box_free(&w->box);
    pthread_mutex_destroy(&w->lock);
    pthread_cond_destroy(&w->cond);
    w->running = 0;
    pthread_mutex_lock(&fwin_busy_lock);
    fwin_busy = 0;
    pthread_mutex_unlock(&fwin_busy_lock);
}
