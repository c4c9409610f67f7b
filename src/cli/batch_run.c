/*
 * batch_run.c - runs a batch plan (batch.h) on a pool of worker
 * processes, draws the progress bar and reports.
 *
 * Each job is a fork of this process running the single-file convert
 * (cmd_convert with IN OUT, the passed options and -q): a crash or a leak
 * in one conversion cannot take the batch or another job with it, and the
 * library's thread-local error state needs nothing shared. The worker's
 * stderr goes through a pipe; its last lines are the job's error. Every
 * output is written to a temporary file and renamed into place by the
 * writer, so an output is either complete or absent; on SIGINT/SIGTERM the
 * workers are stopped and their temporaries removed, and a run killed
 * harder leaves temporaries that the next run of the same outputs removes
 * (batch_remove_temps). Jobs start largest input first (a short job
 * last keeps both workers busy to the end).
 */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "batch.h"
#include "cli.h"

#define BATCH_ERR_KEEP 2048

typedef struct {
    pid_t pid;
    size_t job;
    int fd;
    char err[BATCH_ERR_KEEP];
    size_t len;
    int eof;
    double start;
} batch_slot;

static volatile sig_atomic_t batch_stop;

static void batch_on_signal(int sig)
{
    (void)sig;
    batch_stop = 1;
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The worker: the single conversion, stderr into the pipe. */
static void batch_child(const batch_plan *p, const batch_job *j, int wfd)
{
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    dup2(wfd, STDERR_FILENO);
    close(wfd);
    int argc = 0;
    char **argv = calloc((size_t)p->pass_count + 5, sizeof *argv);
    if (!argv)
        _exit(CLI_FAIL);
    argv[argc++] = "convert";
    argv[argc++] = j->in;
    argv[argc++] = j->out;
    for (int i = 0; i < p->pass_count; i++)
        argv[argc++] = p->pass[i];
    argv[argc++] = "-q";
    int rc = cmd_convert(argc, argv);
    free(argv);
    fflush(NULL);
    _exit(rc);
}

static int batch_spawn(batch_plan *p, size_t k, batch_slot *s)
{
    int fds[2];
    if (pipe(fds) != 0)
        return -1;
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) {
        close(fds[0]);
        close(fds[1]);
        return -1;
    }
    if (pid == 0) {
        close(fds[0]);
        batch_child(p, &p->jobs[k], fds[1]);
    }
    close(fds[1]);
    fcntl(fds[0], F_SETFL, fcntl(fds[0], F_GETFL) | O_NONBLOCK);
    s->pid = pid;
    s->job = k;
    s->fd = fds[0];
    s->len = 0;
    s->eof = 0;
    s->start = mono_s();
    return 0;
}

/* Reads what the worker wrote (the pipe is non-blocking), keeping the
 * last BATCH_ERR_KEEP - 1 bytes. */
static void batch_drain(batch_slot *s)
{
    const size_t cap = BATCH_ERR_KEEP - 1;
    char buf[1024];
    ssize_t r = -1;
    while (s->fd >= 0 && (r = read(s->fd, buf, sizeof buf)) > 0) {
        size_t n = (size_t)r;
        if (s->len + n > cap) {
            size_t drop = s->len + n - cap;
            memmove(s->err, s->err + drop, s->len - drop);
            s->len -= drop;
        }
        memcpy(s->err + s->len, buf, n);
        s->len += n;
    }
    if (s->fd >= 0 && r == 0)
        s->eof = 1; /* the worker closed stderr: it is exiting */
    s->err[s->len] = 0;
}

/* The job's error: the worker's messages without the --help hint, on one
 * line. */
static char *batch_message(const batch_slot *s, int status)
{
    char buf[BATCH_ERR_KEEP + 64];
    size_t n = 0;
    const char *line = s->err;
    while (*line) {
        size_t len = strcspn(line, "\n");
        if (len > 0 && strncmp(line, "(see ", 5) != 0 && strncmp(line, "\r", 1) != 0) {
            if (n > 0 && n < sizeof buf - 2)
                buf[n++] = ' ';
            int w = snprintf(buf + n, sizeof buf - n, "%.*s", (int)len, line);
            n = w > 0 && (size_t)w < sizeof buf - n ? n + (size_t)w : sizeof buf - 1;
        }
        line += len + (line[len] == '\n');
    }
    buf[n] = 0;
    if (WIFSIGNALED(status))
        snprintf(buf + n, sizeof buf - n, "%skilled by signal %d", n ? "; " : "", WTERMSIG(status));
    else if (n == 0)
        snprintf(buf, sizeof buf, "exit status %d", WEXITSTATUS(status));
    return strdup(buf);
}

/* A worker stopped by a signal leaves its temporaries. */
static void batch_remove_tmp(const batch_job *j, pid_t pid)
{
    (void)pid;
    batch_remove_temps(j->out, 0);
}

static void batch_bar(const batch_plan *p, size_t done, size_t failed, size_t todo, double t0,
                      int final)
{
    const int width = 30;
    double el = mono_s() - t0, rate = el > 0 ? (double)done / el : 0;
    int fill = todo ? (int)((double)width * (double)done / (double)todo) : width;
    char bar[64];
    for (int i = 0; i < width; i++)
        bar[i] = i < fill ? '#' : '.';
    bar[width] = 0;
    fprintf(stderr, "\r\033[K[%s] %zu/%zu", bar, done, todo);
    if (failed)
        fprintf(stderr, "  %zu failed", failed);
    if (rate > 0 && done < todo)
        fprintf(stderr, "  %.1f/s  ETA %.0f s", rate, (double)(todo - done) / rate);
    if (final)
        fprintf(stderr, "\r\033[K");
    (void)p;
}

/* A job to start and its input's size. */
typedef struct {
    size_t job;
    long long size;
} batch_next;

static int batch_cmp_next(const void *a, const void *b)
{
    const batch_next *x = a, *y = b;
    if (x->size != y->size)
        return x->size > y->size ? -1 : 1;
    return x->job < y->job ? -1 : x->job > y->job;
}

/* The jobs to do, the largest inputs first: the last jobs to start are
 * the shortest, so no worker waits long at the end for the other's. */
static batch_next *batch_order(const batch_plan *p, size_t *n)
{
    batch_next *o = malloc((p->count ? p->count : 1) * sizeof *o);
    *n = 0;
    if (!o)
        return NULL;
    for (size_t i = 0; i < p->count; i++) {
        struct stat st;
        if (p->jobs[i].state != BATCH_TODO)
            continue;
        o[*n].job = i;
        o[(*n)++].size = stat(p->jobs[i].in, &st) == 0 ? (long long)st.st_size : 0;
    }
    qsort(o, *n, sizeof *o, batch_cmp_next);
    return o;
}

int batch_run(batch_plan *p)
{
    int max = p->jobs_max;
    size_t norder = 0;
    batch_next *order = batch_order(p, &norder);
    batch_slot *slots = calloc((size_t)max, sizeof *slots);
    struct pollfd *pfd = calloc((size_t)max, sizeof *pfd);
    struct sigaction sa, old_int, old_term;
    size_t next = 0, todo = 0, done = 0, failed = 0;
    int running = 0, refused = 0;
    double t0 = mono_s(), drawn = 0;
    if (!slots || !pfd || !order) {
        free(order);
        free(slots);
        free(pfd);
        fprintf(stderr, "reflecta convert: out of memory\n");
        return -1;
    }
    for (size_t i = 0; i < p->count; i++)
        todo += p->jobs[i].state == BATCH_TODO;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = batch_on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    batch_stop = 0;
    for (int i = 0; i < max; i++)
        slots[i].pid = 0;
    for (;;) {
        /* Start jobs while there are free slots. */
        for (int i = 0; i < max && !batch_stop && !refused; i++) {
            if (slots[i].pid || next >= norder)
                continue;
            if (batch_spawn(p, order[next].job, &slots[i]) < 0) {
                fprintf(stderr, "reflecta convert: cannot start a worker: %s\n", strerror(errno));
                refused = 1;
                break;
            }
            next++;
            running++;
        }
        if (running == 0)
            break;
        if (batch_stop)
            for (int i = 0; i < max; i++)
                if (slots[i].pid)
                    kill(slots[i].pid, SIGTERM);
        int n = 0;
        for (int i = 0; i < max; i++)
            if (slots[i].pid && slots[i].fd >= 0)
                pfd[n++] = (struct pollfd){slots[i].fd, POLLIN, 0};
        if (poll(pfd, (nfds_t)n, 100) > 0)
            for (int i = 0; i < max; i++)
                for (int k = 0; k < n; k++)
                    if (slots[i].pid && pfd[k].fd == slots[i].fd && pfd[k].revents)
                        batch_drain(&slots[i]);
        /* Reap finished workers. */
        int status;
        pid_t pid = 0;
        /* A worker at the end of its stderr is waited for (it exits at
         * once); the others are polled, so none is reaped late. */
        for (int i = 0; i < max && pid == 0; i++)
            if (slots[i].pid && slots[i].eof)
                pid = waitpid(slots[i].pid, &status, 0);
        if (pid <= 0)
            pid = waitpid(-1, &status, WNOHANG);
        for (; pid > 0; pid = waitpid(-1, &status, WNOHANG)) {
            for (int i = 0; i < max; i++) {
                batch_slot *s = &slots[i];
                if (s->pid != pid)
                    continue;
                batch_drain(s);
                close(s->fd);
                s->fd = -1;
                batch_job *j = &p->jobs[s->job];
                j->seconds = mono_s() - s->start;
                if (WIFEXITED(status) && WEXITSTATUS(status) == CLI_OK) {
                    j->state = BATCH_DONE;
                    done++;
                } else if (batch_stop && WIFSIGNALED(status)) {
                    batch_remove_tmp(j, pid); /* interrupted: still to do */
                } else {
                    if (WIFSIGNALED(status))
                        batch_remove_tmp(j, pid);
                    j->state = BATCH_FAILED;
                    j->error = batch_message(s, status);
                    failed++;
                    done++;
                    if (WIFEXITED(status) && WEXITSTATUS(status) == CLI_USAGE)
                        refused = p->usage = 1; /* the options are wrong for every job */
                    if (!p->progress && !p->quiet)
                        fprintf(stderr, "failed: %s: %s\n", j->in, j->error ? j->error : "?");
                }
                s->pid = 0;
                running--;
            }
        }
        if (p->progress && (mono_s() - drawn > 0.1)) {
            batch_bar(p, done, failed, todo, t0, 0);
            drawn = mono_s();
        }
    }
    if (p->progress)
        batch_bar(p, done, failed, todo, t0, 1);
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    free(order);
    free(slots);
    free(pfd);
    return batch_stop || refused ? -1 : 0;
}

int batch_report(const batch_plan *p, double seconds, int interrupted)
{
    size_t n[4] = {0, 0, 0, 0};
    for (size_t i = 0; i < p->count; i++)
        n[p->jobs[i].state]++;
    if (!p->quiet || n[BATCH_FAILED] || interrupted)
        fprintf(stderr,
                "convert: %zu converted, %zu skipped (already complete), %zu failed, %zu not "
                "done, of %zu inputs in %.1f s (%s, %d jobs)\n",
                n[BATCH_DONE], n[BATCH_SKIPPED], n[BATCH_FAILED], n[BATCH_TODO], p->count, seconds,
                p->ext, p->jobs_max);
    if (n[BATCH_FAILED]) {
        size_t w = 5;
        for (size_t i = 0; i < p->count; i++)
            if (p->jobs[i].state == BATCH_FAILED && strlen(p->jobs[i].in) > w)
                w = strlen(p->jobs[i].in);
        w = w > 60 ? 60 : w;
        fprintf(stderr, "\nfailed inputs:\n  %-*s  error\n", (int)w, "input");
        for (size_t i = 0; i < p->count; i++)
            if (p->jobs[i].state == BATCH_FAILED)
                fprintf(stderr, "  %-*s  %s\n", (int)w, p->jobs[i].in,
                        p->jobs[i].error ? p->jobs[i].error : "?");
    }
    if (interrupted && n[BATCH_TODO])
        fprintf(stderr, "stopped: run the same command again to convert the %zu left\n",
                n[BATCH_TODO]);
    if (p->usage)
        return CLI_USAGE;
    return n[BATCH_FAILED] || interrupted ? CLI_FAIL : CLI_OK;
}
