/*
 * render.c - the GL side of the viewer: an OpenGL 3.3 core context, either
 * offscreen (EGL on Mesa's surfaceless platform: no display, no GPU
 * needed, llvmpipe renders) or in an SDL2 window, shaders with linear
 * blend skinning on the GPU (a palette of up to 256 joint matrices in one
 * uniform block), and the read-back of each image.
 *
 * Every image is drawn into one framebuffer object in both cases, upside
 * down (the projection flips y), so glReadPixels hands back top-down rows
 * as the protocol wants with no copy; a window gets the same image blitted
 * the right way up.
 */
#include "viewer.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define GL_GLEXT_PROTOTYPES 1
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/gl.h>
#include <GL/glext.h>
#include <SDL.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

typedef struct {
    GLuint vao, dyn, stat, ibo;
    GLsizei count;
} gl_mesh;

struct view_gl {
    int width, height;
    /* window */
    SDL_Window *win;
    SDL_GLContext sdl_ctx;
    /* offscreen */
    EGLDisplay dpy;
    EGLContext ctx;
    GLuint fbo, rb_color, rb_depth, prog, ubo;
    GLint u_viewproj, u_eye;
    gl_mesh *meshes;
    size_t mesh_count;
    char renderer[256];
};

/* The EGL display is one per process: count the views that use it, so the
 * last one releases the thread's EGL state. */
static int gl_egl_users;

static const char gl_vs[] =
    "#version 330 core\n"
    "layout(location = 0) in vec3 a_pos;\n"
    "layout(location = 1) in vec3 a_nrm;\n"
    "layout(location = 2) in vec4 a_color;\n"
    "layout(location = 3) in uvec4 a_joints;\n"
    "layout(location = 4) in vec4 a_weights;\n"
    "layout(std140) uniform Palette { mat4 u_bones[256]; };\n"
    "uniform mat4 u_viewproj;\n"
    "out vec3 v_pos;\n"
    "out vec3 v_nrm;\n"
    "out vec3 v_color;\n"
    "void main() {\n"
    "    mat4 skin = a_weights.x * u_bones[a_joints.x] + a_weights.y * u_bones[a_joints.y]\n"
    "              + a_weights.z * u_bones[a_joints.z] + a_weights.w * u_bones[a_joints.w];\n"
    "    vec4 wp = skin * vec4(a_pos, 1.0);\n"
    "    v_pos = wp.xyz;\n"
    "    v_nrm = mat3(skin) * a_nrm;\n"
    "    v_color = a_color.rgb;\n"
    "    gl_Position = u_viewproj * wp;\n"
    "}\n";

/* A key light from the upper left, a cool fill, a sky/ground ambient and a
 * rim; lit in linear light, written as sRGB. Two-sided: a normal facing
 * away from the eye is turned round. */
static const char gl_fs[] =
    "#version 330 core\n"
    "in vec3 v_pos;\n"
    "in vec3 v_nrm;\n"
    "in vec3 v_color;\n"
    "uniform vec3 u_eye;\n"
    "out vec4 o_color;\n"
    "void main() {\n"
    "    vec3 n = normalize(v_nrm);\n"
    "    vec3 v = normalize(u_eye - v_pos);\n"
    "    if (dot(n, v) < 0.0) n = -n;\n"
    "    vec3 albedo = pow(v_color, vec3(2.2));\n"
    "    vec3 key = normalize(vec3(-0.45, 0.8, 0.55));\n"
    "    vec3 fill = normalize(vec3(0.7, 0.15, 0.45));\n"
    "    float d = max(dot(n, key), 0.0);\n"
    "    float f = 0.3 * max(dot(n, fill), 0.0);\n"
    "    vec3 amb = mix(vec3(0.08, 0.07, 0.07), vec3(0.2, 0.22, 0.26), 0.5 + 0.5 * n.y);\n"
    "    float s = 0.12 * pow(max(dot(n, normalize(key + v)), 0.0), 40.0);\n"
    "    float rim = 0.2 * pow(1.0 - max(dot(n, v), 0.0), 3.0);\n"
    "    vec3 c = albedo * (amb + d * vec3(1.0, 0.96, 0.9) + f * vec3(0.7, 0.8, 1.0))\n"
    "           + vec3(s) + rim * vec3(0.55, 0.65, 0.85);\n"
    "    o_color = vec4(pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);\n"
    "}\n";

static int gl_check(const char *what)
{
    GLenum e = glGetError();
    if (e != GL_NO_ERROR)
        return rf_error_set(RF_EIO, "view", 0, 0, "OpenGL error 0x%x in %s", (unsigned)e, what);
    return 0;
}

/* ---- contexts ---- */

static int gl_open_egl(view_gl *g)
{
    EGLDisplay dpy =
        eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
    if (dpy == EGL_NO_DISPLAY)
        dpy = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    EGLint major = 0, minor = 0;
    if (dpy == EGL_NO_DISPLAY || !eglInitialize(dpy, &major, &minor))
        return rf_error_set(RF_EIO, "view", 0, 0,
                            "no EGL display (surfaceless Mesa: install libegl-mesa0 and "
                            "libgl1-mesa-dri), EGL error 0x%x",
                            (unsigned)eglGetError());
    gl_egl_users++;
    g->dpy = dpy;
    if (!eglBindAPI(EGL_OPENGL_API))
        return rf_error_set(RF_EIO, "view", 0, 0, "EGL has no desktop OpenGL");
    static const EGLint cfg_attr[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE, 0,
                                      EGL_NONE};
    EGLConfig cfg = NULL;
    EGLint n = 0;
    if (!eglChooseConfig(dpy, cfg_attr, &cfg, 1, &n) || n < 1)
        cfg = NULL; /* EGL_KHR_no_config_context */
    static const EGLint ctx_attr[] = {EGL_CONTEXT_MAJOR_VERSION,
                                      3,
                                      EGL_CONTEXT_MINOR_VERSION,
                                      3,
                                      EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                      EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                      EGL_NONE};
    g->ctx = eglCreateContext(dpy, cfg, EGL_NO_CONTEXT, ctx_attr);
    if (g->ctx == EGL_NO_CONTEXT)
        return rf_error_set(RF_EIO, "view", 0, 0, "no OpenGL 3.3 core context (EGL error 0x%x)",
                            (unsigned)eglGetError());
    if (!eglMakeCurrent(dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, g->ctx))
        return rf_error_set(RF_EIO, "view", 0, 0, "EGL cannot make the context current (0x%x)",
                            (unsigned)eglGetError());
    return 0;
}

/* 1 when a display server is reachable by name (SDL would try it). */
static int gl_have_display(void)
{
    const char *x = getenv("DISPLAY"), *w = getenv("WAYLAND_DISPLAY");
    return (x && *x) || (w && *w);
}

/* SDL's video subsystem, once up, stays up until the process ends: quitting
 * it unloads libGL and the Mesa driver, which leak blocks as they go (see
 * rf__gl_close), and SDL's D-Bus connection with them. */
static int gl_sdl_video;

static int gl_open_window(view_gl *g, const char *title)
{
    if (!gl_sdl_video && SDL_InitSubSystem(SDL_INIT_VIDEO) != 0)
        return rf_error_set(RF_EIO, "view", 0, 0, "SDL cannot open the display: %s",
                            SDL_GetError());
    gl_sdl_video = 1;
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_MAJOR_VERSION, 3);
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_MINOR_VERSION, 3);
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_PROFILE_MASK, SDL_GL_CONTEXT_PROFILE_CORE);
    SDL_GL_SetAttribute(SDL_GL_DOUBLEBUFFER, 1);
    g->win = SDL_CreateWindow(title, SDL_WINDOWPOS_UNDEFINED, SDL_WINDOWPOS_UNDEFINED, g->width,
                              g->height, SDL_WINDOW_OPENGL | SDL_WINDOW_RESIZABLE);
    if (!g->win) {
        return rf_error_set(RF_EIO, "view", 0, 0, "SDL cannot open a window: %s", SDL_GetError());
    }
    g->sdl_ctx = SDL_GL_CreateContext(g->win);
    if (!g->sdl_ctx) {
        int err =
            rf_error_set(RF_EIO, "view", 0, 0, "no OpenGL 3.3 core context: %s", SDL_GetError());
        SDL_DestroyWindow(g->win);
        g->win = NULL;
        return err;
    }
    /* The viewer paces itself; never wait for a vertical blank. */
    SDL_GL_SetSwapInterval(0);
    return 0;
}

/* ---- shaders and the framebuffer ---- */

static int gl_shader(GLenum type, const char *src, GLuint *out)
{
    GLuint s = glCreateShader(type);
    glShaderSource(s, 1, &src, NULL);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[1024] = "";
        glGetShaderInfoLog(s, sizeof log, NULL, log);
        glDeleteShader(s);
        return rf_error_set(RF_EIO, "view", 0, 0, "shader does not compile: %s", log);
    }
    *out = s;
    return 0;
}

static int gl_setup(view_gl *g)
{
    int err;
    GLuint vs = 0, fs = 0;
    if ((err = gl_shader(GL_VERTEX_SHADER, gl_vs, &vs)) < 0)
        return err;
    if ((err = gl_shader(GL_FRAGMENT_SHADER, gl_fs, &fs)) < 0) {
        glDeleteShader(vs);
        return err;
    }
    g->prog = glCreateProgram();
    glAttachShader(g->prog, vs);
    glAttachShader(g->prog, fs);
    glLinkProgram(g->prog);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = 0;
    glGetProgramiv(g->prog, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[1024] = "";
        glGetProgramInfoLog(g->prog, sizeof log, NULL, log);
        return rf_error_set(RF_EIO, "view", 0, 0, "shaders do not link: %s", log);
    }
    g->u_viewproj = glGetUniformLocation(g->prog, "u_viewproj");
    g->u_eye = glGetUniformLocation(g->prog, "u_eye");
    GLuint block = glGetUniformBlockIndex(g->prog, "Palette");
    glUniformBlockBinding(g->prog, block, 0);
    glGenBuffers(1, &g->ubo);
    glBindBuffer(GL_UNIFORM_BUFFER, g->ubo);
    glBufferData(GL_UNIFORM_BUFFER, AV_MAX_PALETTE * sizeof(rf_mat4), NULL, GL_DYNAMIC_DRAW);
    glBindBufferBase(GL_UNIFORM_BUFFER, 0, g->ubo);

    glGenFramebuffers(1, &g->fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, g->fbo);
    glGenRenderbuffers(1, &g->rb_color);
    glBindRenderbuffer(GL_RENDERBUFFER, g->rb_color);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, g->width, g->height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, g->rb_color);
    glGenRenderbuffers(1, &g->rb_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, g->rb_depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, g->width, g->height);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, g->rb_depth);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
        return rf_error_set(RF_EIO, "view", 0, 0, "the %dx%d framebuffer is not complete", g->width,
                            g->height);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    const char *r = (const char *)glGetString(GL_RENDERER);
    snprintf(g->renderer, sizeof g->renderer, "%s, %s", r ? r : "unknown renderer",
             g->win ? "SDL2 window" : "EGL surfaceless");
    return gl_check("setup");
}

int rf__gl_open(view_gl **out, int width, int height, int want, const char *title)
{
    int err;
    GLint max = 0;
    view_gl *g = calloc(1, sizeof *g);
    if (!g)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    g->width = width;
    g->height = height;
    if (want == 1 || (want < 0 && gl_have_display())) {
        err = gl_open_window(g, title);
        if (err < 0 && want == 1)
            goto fail;
        if (err < 0)
            rf_error_clear(); /* no window after all: render offscreen */
    }
    if (!g->win && (err = gl_open_egl(g)) < 0)
        goto fail;
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max);
    if (width > max || height > max) {
        err = rf_error_set(RF_ERANGE, "view", 0, 0, "%dx%d is over the renderer's %d", width,
                           height, max);
        goto fail;
    }
    if ((err = gl_setup(g)) < 0)
        goto fail;
    *out = g;
    return 0;
fail:
    rf__gl_close(g);
    return err;
}

static void gl_make_current(view_gl *g)
{
    if (g->win)
        SDL_GL_MakeCurrent(g->win, g->sdl_ctx);
    else
        eglMakeCurrent(g->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, g->ctx);
}

void rf__gl_close(view_gl *g)
{
    if (!g)
        return;
    /* GL objects go with a context that is current (EGL_NO_CONTEXT is 0). */
    if (g->win ? g->sdl_ctx != NULL : g->ctx != EGL_NO_CONTEXT) {
        gl_make_current(g);
        for (size_t i = 0; i < g->mesh_count; i++) {
            gl_mesh *m = &g->meshes[i];
            glDeleteVertexArrays(1, &m->vao);
            GLuint b[3] = {m->dyn, m->stat, m->ibo};
            glDeleteBuffers(3, b);
        }
        glDeleteBuffers(1, &g->ubo);
        glDeleteRenderbuffers(1, &g->rb_color);
        glDeleteRenderbuffers(1, &g->rb_depth);
        glDeleteFramebuffers(1, &g->fbo);
        if (g->prog)
            glDeleteProgram(g->prog);
    }
    free(g->meshes);
    if (g->win) {
        if (g->sdl_ctx)
            SDL_GL_DeleteContext(g->sdl_ctx);
        SDL_DestroyWindow(g->win);
    }
    if (g->dpy) {
        eglMakeCurrent(g->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        if (g->ctx != EGL_NO_CONTEXT)
            eglDestroyContext(g->dpy, g->ctx);
        /* Not eglTerminate: Mesa unloads its driver there and leaks two
         * blocks doing so (LeakSanitizer sees them in a module that is gone,
         * beyond a suppression's reach). The display is one per process and
         * initializing it again is free, so it stays up until exit. */
        if (--gl_egl_users == 0)
            eglReleaseThread();
    }
    free(g);
}

int rf__gl_has_window(const view_gl *g)
{
    return g->win != NULL;
}

const char *rf__gl_renderer(const view_gl *g)
{
    return g->renderer;
}

/* ---- meshes ---- */

int rf__gl_upload(view_gl *g, const avatar *av)
{
    gl_make_current(g);
    g->meshes = calloc(av->mesh_count ? av->mesh_count : 1, sizeof *g->meshes);
    if (!g->meshes)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory");
    for (size_t i = 0; i < av->mesh_count; i++) {
        const av_mesh *m = &av->meshes[i];
        gl_mesh *gm = &g->meshes[i];
        g->mesh_count = i + 1;
        if (m->icount > 0x7fffffff)
            return rf_error_set(RF_ERANGE, av->name, 0, 0, "mesh %zu is too large", i);
        size_t n = m->vcount;
        size_t f3 = n * 3 * sizeof(float), c4 = n * 4, j4 = n * 4 * sizeof(uint16_t),
               w4 = n * 4 * sizeof(float);
        glGenVertexArrays(1, &gm->vao);
        glBindVertexArray(gm->vao);
        glGenBuffers(1, &gm->dyn);
        glBindBuffer(GL_ARRAY_BUFFER, gm->dyn);
        glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(2 * f3), NULL,
                     m->morph_count ? GL_DYNAMIC_DRAW : GL_STATIC_DRAW);
        glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)f3, m->pos);
        glBufferSubData(GL_ARRAY_BUFFER, (GLintptr)f3, (GLsizeiptr)f3, m->nrm);
        glEnableVertexAttribArray(0);
        glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, (const void *)0);
        glEnableVertexAttribArray(1);
        glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 0, (const void *)(uintptr_t)f3);
        glGenBuffers(1, &gm->stat);
        glBindBuffer(GL_ARRAY_BUFFER, gm->stat);
        glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(c4 + j4 + w4), NULL, GL_STATIC_DRAW);
        glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)c4, m->color);
        glBufferSubData(GL_ARRAY_BUFFER, (GLintptr)c4, (GLsizeiptr)j4, m->joints);
        glBufferSubData(GL_ARRAY_BUFFER, (GLintptr)(c4 + j4), (GLsizeiptr)w4, m->weights);
        glEnableVertexAttribArray(2);
        glVertexAttribPointer(2, 4, GL_UNSIGNED_BYTE, GL_TRUE, 0, (const void *)0);
        glEnableVertexAttribArray(3);
        glVertexAttribIPointer(3, 4, GL_UNSIGNED_SHORT, 0, (const void *)(uintptr_t)c4);
        glEnableVertexAttribArray(4);
        glVertexAttribPointer(4, 4, GL_FLOAT, GL_FALSE, 0, (const void *)(uintptr_t)(c4 + j4));
        glGenBuffers(1, &gm->ibo);
        glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, gm->ibo);
        glBufferData(GL_ELEMENT_ARRAY_BUFFER, (GLsizeiptr)(m->icount * sizeof(uint32_t)), m->index,
                     GL_STATIC_DRAW);
        gm->count = (GLsizei)m->icount;
        glBindVertexArray(0);
    }
    return gl_check("upload");
}

void rf__gl_update(view_gl *g, avatar *av)
{
    for (size_t i = 0; i < av->mesh_count && i < g->mesh_count; i++) {
        av_mesh *m = &av->meshes[i];
        if (!m->dirty)
            continue;
        size_t f3 = m->vcount * 3 * sizeof(float);
        glBindBuffer(GL_ARRAY_BUFFER, g->meshes[i].dyn);
        glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)f3, m->pos);
        glBufferSubData(GL_ARRAY_BUFFER, (GLintptr)f3, (GLsizeiptr)f3, m->nrm);
        m->dirty = 0;
    }
}

/* ---- drawing ---- */

static void gl_present(view_gl *g)
{
    int dw = 0, dh = 0;
    SDL_GL_GetDrawableSize(g->win, &dw, &dh);
    /* Letterbox the image into the window, the right way up. */
    int w = dw, h = (int)((long)dw * g->height / g->width);
    if (h > dh) {
        h = dh;
        w = (int)((long)dh * g->width / g->height);
    }
    int x = (dw - w) / 2, y = (dh - h) / 2;
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    glViewport(0, 0, dw, dh);
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, g->fbo);
    glBlitFramebuffer(0, 0, g->width, g->height, x, y + h, x + w, y, GL_COLOR_BUFFER_BIT,
                      GL_LINEAR);
    SDL_GL_SwapWindow(g->win);
}

int rf__gl_draw(view_gl *g, const avatar *av, const rf_mat4 *palette, rf_mat4 viewproj, rf_vec3 eye,
                const float bg[3], uint8_t *out)
{
    gl_make_current(g);
    rf__gl_update(g, (avatar *)av);
    glBindFramebuffer(GL_FRAMEBUFFER, g->fbo);
    glViewport(0, 0, g->width, g->height);
    glClearColor(bg[0], bg[1], bg[2], 0.0f);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glDisable(GL_BLEND);
    glUseProgram(g->prog);
    /* Flip y: row 0 of the framebuffer becomes the top of the image. */
    rf_mat4 flip = rf_mat4_identity();
    flip.m[1][1] = -1.0f;
    rf_mat4 vp = rf_mat4_mul(flip, viewproj);
    glUniformMatrix4fv(g->u_viewproj, 1, GL_FALSE, &vp.m[0][0]);
    glUniform3f(g->u_eye, eye.x, eye.y, eye.z);
    size_t nj = av->joint_count < AV_MAX_PALETTE ? av->joint_count : AV_MAX_PALETTE;
    glBindBuffer(GL_UNIFORM_BUFFER, g->ubo);
    glBufferSubData(GL_UNIFORM_BUFFER, 0, (GLsizeiptr)(nj * sizeof(rf_mat4)), palette);
    for (size_t i = 0; i < g->mesh_count; i++) {
        glBindVertexArray(g->meshes[i].vao);
        glDrawElements(GL_TRIANGLES, g->meshes[i].count, GL_UNSIGNED_INT, (const void *)0);
    }
    glBindVertexArray(0);
    if (out)
        glReadPixels(0, 0, g->width, g->height, GL_BGRA, GL_UNSIGNED_BYTE, out);
    if (g->win)
        gl_present(g);
    return gl_check("draw");
}

int rf__gl_poll(view_gl *g, const char **word)
{
    *word = NULL;
    if (!g->win)
        return 0;
    SDL_Event ev;
    while (SDL_PollEvent(&ev)) {
        if (ev.type == SDL_QUIT)
            return 1;
        if (ev.type != SDL_KEYDOWN)
            continue;
        switch (ev.key.keysym.sym) {
        case SDLK_ESCAPE:
        case SDLK_q:
            return 1;
        case SDLK_UP:
            *word = "up";
            return 0;
        case SDLK_DOWN:
            *word = "down";
            return 0;
        case SDLK_LEFT:
            *word = "left";
            return 0;
        case SDLK_RIGHT:
            *word = "right";
            return 0;
        case SDLK_PAGEUP:
        case SDLK_w:
            *word = "forward";
            return 0;
        case SDLK_PAGEDOWN:
        case SDLK_s:
            *word = "backward";
            return 0;
        case SDLK_b:
            *word = "body";
            return 0;
        case SDLK_f:
            *word = "face";
            return 0;
        default:
            break;
        }
    }
    return 0;
}
