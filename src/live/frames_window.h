/*
 * frames_window.h - internal: the server's window of rendered images
 * (`serve --window`), an SDL2 window on a thread of its own, so a slow or
 * busy display never stalls the live loop. Every SDL call is made on that
 * thread; the loop only copies the latest image into a one-slot mailbox.
 */
#ifndef REFLECTA_FRAMES_WINDOW_H
#define REFLECTA_FRAMES_WINDOW_H

#include <pthread.h>
#include <stddef.h>
#include <stdint.h>

#include "reflecta/protocol.h"

#include "image_box.h"

typedef struct {
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t cond;
    int running, quit;
    int wake_fd; /* written to when the window asks the loop to stop */
    /* start-up: 1 when the window is up, -1 when it failed (error says why) */
    int ready;
    char error[256];
    char driver[96]; /* "x11, opengl" */
    image_box box;   /* the latest image, newer replaces older */
    char box_client[96];
    double box_fps;
    int closed; /* the window was closed, or Escape / q pressed in it */
    uint64_t shown, not_shown;
} frames_window;

/* 1 when a display may be reached: $DISPLAY, $WAYLAND_DISPLAY or an
 * explicit $SDL_VIDEODRIVER is set. */
int rf__frames_window_have_display(void);

/*
 * Starts the window thread and waits until its window is up. wake_fd is
 * written to (one byte, from the window thread) when the user closes the
 * window or presses Escape or q in it; rf__frames_window_poll then says so.
 * 0, or RF_EIO with the reason (no display, SDL cannot start its video,
 * no window or renderer, another window of the process still open) in
 * rf_error_last; then nothing is left running. One window a process at a
 * time: SDL's video is not for two threads.
 */
int rf__frames_window_open(frames_window *w, int wake_fd);

/* Hands an image (pixels only, as the header describes them) to the
 * window: copied into its mailbox; an image still waiting there is
 * replaced and counted as not shown. client names the sender in the
 * window's title, with its rendered fps. */
void rf__frames_window_offer(frames_window *w, const rf_image_header *h, const uint8_t *px,
                             size_t len, const char *client, double fps);

/* The counts so far; returns 1 once the window has asked to stop. */
int rf__frames_window_poll(frames_window *w, uint64_t *shown, uint64_t *not_shown);

/* Stops the thread, closes the window and SDL's video. Safe on a window
 * that never opened. */
void rf__frames_window_close(frames_window *w);

#endif
