/*
 * bench_solve.c - the cost of the bone solve per frame, live and whole
 * take, on a real capture (default tests/data/Ges01_wavehand.csv):
 *
 *   live      rf_solve_live_update for every frame (rest pose from the
 *             first 5 s, a 0.5 s window solved per frame): the VMC path
 *   single    rf_solve_body on a take of the one frame, per frame: the
 *             baseline (the viewer's live path before the live solver)
 *   take      rf_solve_body on the whole take, divided by its frames: the
 *             export path
 *
 * Prints key=value lines: ns per frame (median over --reps passes over the
 * take) for each, on the "mecanim" rig, and the ratios to single; for the
 * live path also the thread's CPU time per frame (live_cpu_ns), which a
 * busy machine does not inflate by the time spent waiting for a core.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/solve.h"
#include "reflecta/solve_live.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* CPU time of this thread: what the solve costs without the time spent
 * waiting for a core on a busy machine. */
static double cpu_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static int pass_live(const rf_take *take, const char *rig, double *ns, double *cpu)
{
    rf_solve_live *ls;
    int err = rf_solve_live_create(&ls, &take->meta, rig, NULL);
    if (err < 0)
        return err;
    rf_pose pose;
    double t0 = now_ns(), c0 = cpu_ns();
    for (size_t f = 0; f < take->count && err >= 0; f++)
        err = rf_solve_live_update(ls, &take->frames[f], 0, &pose);
    *ns = (now_ns() - t0) / (double)take->count;
    *cpu = (cpu_ns() - c0) / (double)take->count;
    rf_solve_live_free(ls);
    return err < 0 ? err : 0;
}

static int pass_single(const rf_take *take, const char *rig, uint64_t id, double *ns)
{
    rf_take one;
    int err = rf_take_init(&one, &take->meta);
    double t0 = now_ns();
    for (size_t f = 0; f < take->count && err >= 0; f++) {
        one.count = 0;
        if ((err = rf_take_append(&one, &take->frames[f])) < 0)
            break;
        rf_motion m;
        if ((err = rf_solve_body(&m, &one, id, rig, NULL)) == RF_ENOTFOUND) {
            err = 0;
            continue;
        }
        rf_motion_dispose(&m);
    }
    *ns = (now_ns() - t0) / (double)take->count;
    rf_take_dispose(&one);
    return err < 0 ? err : 0;
}

static int pass_take(const rf_take *take, const char *rig, uint64_t id, double *ns)
{
    rf_motion m;
    double t0 = now_ns();
    int err = rf_solve_body(&m, take, id, rig, NULL);
    *ns = (now_ns() - t0) / (double)take->count;
    if (err == 0)
        rf_motion_dispose(&m);
    return err;
}

int main(int argc, char **argv)
{
    const char *path = "tests/data/Ges01_wavehand.csv", *rig = "mecanim";
    int reps = 20;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--reps") == 0 && i + 1 < argc)
            reps = atoi(argv[++i]);
        else if (strcmp(argv[i], "--rig") == 0 && i + 1 < argc)
            rig = argv[++i];
        else
            path = argv[i];
    }
    if (reps < 1 || reps > 1000)
        reps = 20;
    rf_take take;
    char msg[512];
    if (rf_take_read_file(&take, path, RF_FMT_UNKNOWN) < 0) {
        fprintf(stderr, "bench_solve: %s\n", rf_error_format(msg, sizeof msg));
        return 1;
    }
    uint64_t id = 0;
    if (rf_take_body_ids(&take, &id, 1) == 0) {
        fprintf(stderr, "bench_solve: %s has no body\n", path);
        return 1;
    }
    double *live = malloc((size_t)reps * sizeof *live),
           *single = malloc((size_t)reps * sizeof *single),
           *whole = malloc((size_t)reps * sizeof *whole),
           *live_cpu = malloc((size_t)reps * sizeof *live_cpu);
    int err = live && single && whole && live_cpu ? 0 : RF_ENOMEM;
    for (int r = 0; r < reps && err >= 0; r++) {
        if ((err = pass_live(&take, rig, &live[r], &live_cpu[r])) < 0 ||
            (err = pass_single(&take, rig, id, &single[r])) < 0)
            break;
        err = pass_take(&take, rig, id, &whole[r]);
    }
    if (err < 0) {
        fprintf(stderr, "bench_solve: %s\n", rf_error_format(msg, sizeof msg));
        return 1;
    }
    double l = median(live, reps), s = median(single, reps), w = median(whole, reps);
    printf("file=%s\nframes=%zu\nrig=%s\nreps=%d\n", path, take.count, rig, reps);
    printf("live_ns=%.0f\nsingle_ns=%.0f\ntake_ns=%.0f\n", l, s, w);
    printf("live_cpu_ns=%.0f\n", median(live_cpu, reps));
    printf("live_over_single=%.2f\ntake_over_single=%.2f\n", l / s, w / s);
    printf("live_share_of_30fps=%.3f\n", l / (1e9 / 30.0) * 100.0);
    free(live);
    free(single);
    free(whole);
    free(live_cpu);
    rf_take_dispose(&take);
    return 0;
}
