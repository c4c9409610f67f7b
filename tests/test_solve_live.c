/*
 * test_solve_live.c - the live solve (solve_live.h) against the captured
 * joints and against the whole-take solve: a real capture fed frame by
 * frame, FK of every live pose compared with the tracked joints; the same
 * without orientations (a position-only source); a new body, a time step
 * back and frames without a body; bad arguments.
 */
#include "test.h"

#include "reflecta/filter.h"
#include "reflecta/solve.h"
#include "reflecta/solve_live.h"

#define WARMUP 8 /* samples before the error is counted */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct {
    double mean, p95;
    size_t n;
} fk_err;

/* Error of FK(pose) against frame f's tracked joints of the body (export
 * frame), appended to errs. */
static size_t pose_errors(const rf_rig *rig, const rf_pose *pose, const rf_body *body, double *errs)
{
    rf_vec3 world[RF_MAX_JOINTS];
    rf_rig_fk(rig, pose, world, NULL);
    size_t n = 0;
    for (size_t b = 0; b < rig->count; b++) {
        int k = rig->bones[b].joint;
        if (k < 0 || rig->bones[b].end_site || body->joints[k].state != RF_TRACK_TRACKED)
            continue;
        rf_vec3 want = rf_solve_map_position(body->joints[k].pos, 0);
        errs[n++] = (double)rf_vec3_distance(world[b], want);
    }
    return n;
}

static fk_err summarize(double *errs, size_t n)
{
    fk_err e = {0, 0, n};
    if (!n)
        return e;
    for (size_t i = 0; i < n; i++)
        e.mean += errs[i];
    e.mean /= (double)n;
    qsort(errs, n, sizeof *errs, cmp_double);
    e.p95 = errs[(size_t)(0.95 * (double)(n - 1))];
    return e;
}

/* Live and whole-take FK errors of a take's first body on a rig. */
static void live_vs_offline(const rf_take *take, const char *rig, fk_err *live, fk_err *offline,
                            size_t *twisted, double *angle)
{
    double asum = 0.0;
    size_t an = 0;
    uint64_t id = 0;
    rf_take_body_ids(take, &id, 1);
    double *le = malloc(take->count * RF_KJ_COUNT * sizeof *le);
    double *oe = malloc(take->count * RF_KJ_COUNT * sizeof *oe);
    size_t ln = 0, on = 0, sample = 0;
    rf_solve_live *ls = NULL;
    rf_motion m;
    *twisted = 0;
    CHECK(rf_solve_live_create(&ls, &take->meta, rig, NULL) == 0);
    CHECK(rf_solve_body(&m, take, id, rig, NULL) == 0);
    for (size_t f = 0; ls && le && oe && f < take->count; f++) {
        rf_pose pose;
        const rf_frame *fr = &take->frames[f];
        int rc = rf_solve_live_update(ls, fr, id, &pose);
        CHECK(rc >= 0);
        if (rc != 1)
            continue;
        const rf_body *body = NULL;
        for (uint32_t b = 0; b < fr->body_count; b++)
            if (fr->bodies[b].id == id)
                body = &fr->bodies[b];
        CHECK(body != NULL);
        if (!body)
            continue;
        if (sample >= WARMUP) {
            ln += pose_errors(rf_solve_live_rig(ls), &pose, body, le + ln);
            rf_pose op;
            rf_motion_pose(&m, sample, &op);
            on += pose_errors(&m.rig, &op, body, oe + on);
            for (size_t b = 0; b < m.rig.count; b++) {
                if (m.rig.bones[b].end_site || m.rig.bones[b].finger)
                    continue;
                asum += (double)rf_quat_angle_between(pose.local[b], op.local[b]);
                an++;
            }
        }
        for (size_t b = 1; b < rf_solve_live_rig(ls)->count; b++)
            if (fabsf(pose.local[b].w) < 0.995f)
                (*twisted)++;
        sample++;
    }
    CHECK(sample == m.count);
    *live = summarize(le, ln);
    *offline = summarize(oe, on);
    *angle = an ? asum / (double)an : 0.0;
    rf_motion_dispose(&m);
    rf_solve_live_free(ls);
    free(le);
    free(oe);
}

static int read_take(rf_take *take, const char *name)
{
    char path[512];
    test_data_path(path, sizeof path, name);
    int err = rf_take_read_file(take, path, RF_FMT_UNKNOWN);
    char msg[512];
    if (err < 0)
        fprintf(stderr, "%s: %s\n", path, rf_error_format(msg, sizeof msg));
    return err;
}

/* A real capture, frame by frame: FK reproduces the tracked joints about as
 * well as the whole-take solve does, with and without orientations. */
static void capture(const char *name)
{
    rf_take take;
    REQUIRE(read_take(&take, name) == 0);
    static const char *const rigs[] = {"kinect", "mecanim", "mixamo"};
    printf("  %s, %zu frames\n", name, take.count);
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) /* a position-only source */
            for (size_t f = 0; f < take.count; f++)
                for (uint32_t b = 0; b < take.frames[f].body_count; b++)
                    for (size_t k = 0; k < RF_KJ_COUNT; k++)
                        take.frames[f].bodies[b].joints[k].flags &= (uint8_t)~RF_JOINT_HAS_ROT;
        for (size_t r = 0; r < 3; r++) {
            fk_err live, off;
            size_t twisted;
            double angle;
            live_vs_offline(&take, rigs[r], &live, &off, &twisted, &angle);
            printf("  %s%s: live mean %.1f mm p95 %.1f mm, whole take mean %.1f mm p95 %.1f mm"
                   " (%zu joints), %zu turned bones, %.2f deg from the whole take's\n",
                   rigs[r], pass ? " (positions only)" : "", live.mean * 1e3, live.p95 * 1e3,
                   off.mean * 1e3, off.p95 * 1e3, live.n, twisted, angle * 180.0 / RF_PI);
            /* The live fit's four iterations on its newest sample and the
             * whole take's passes land on the same joints but not on the
             * same turns the joints leave open (a straight limb's twist):
             * 3.0-5.0 degrees mean here (4.7-4.9 with two iterations). */
            CHECK(angle * 180.0 / RF_PI < 5.5);
            CHECK(live.n > 1000);
            /* The fit (issue 13): on Ges01 the whole take is at 7.2-9.5 mm
             * mean, 21-25 mm p95 (no alignment), the live solve within
             * 0.3 cm of it: 0.0-0.2 mm with the rest pose re-estimated as
             * the samples come (0.6 mm when it was held from the 1st,
             * 2nd, 4th, ... sample on). */
            CHECK(off.mean < 0.0115);
            CHECK(live.mean < 0.012);
            CHECK(live.p95 < 0.033);
            CHECK(live.mean < off.mean + 0.0004);
            CHECK(twisted > take.count * 5);
        }
    }
    rf_take_dispose(&take);
}

static void test_capture(void)
{
    capture("Ges01_wavehand.csv"); /* KinectReader: positions only */
    capture("ntu_pose.skeleton");  /* NTU: with orientations */
}

/* Ges06 (fast arms): the live solve's rest pose, re-estimated every few
 * samples, keeps its FK within 1.4 mm mean of the whole take's (1.0 mm;
 * 1.8 mm with the rest held from the 1st, 2nd, 4th, ... sample on). */
static void test_rest_online(void)
{
    rf_take take;
    REQUIRE(read_take(&take, "Ges06_chickenwing.csv") == 0);
    fk_err live, off;
    size_t twisted;
    double angle;
    live_vs_offline(&take, "kinect", &live, &off, &twisted, &angle);
    printf("  Ges06: live mean %.2f mm, whole take %.2f mm\n", live.mean * 1e3, off.mean * 1e3);
    CHECK(live.n > 1000);
    CHECK(live.mean < off.mean + 0.0014);
    rf_take_dispose(&take);
}

/* Mean FK error (m) against the raw capture's tracked joints of the
 * kinect rig solved live on take run through the causal chain spec, and of
 * the whole-take solve of it through the offline smoother; samples from
 * WARMUP on. */
static void chain_gap(const rf_take *raw, const char *spec, double *live_mean, double *off_mean)
{
    *live_mean = 1.0;
    *off_mean = 0.0;
    rf_take a, b;
    rf_chain *ca = NULL, *cb = NULL;
    REQUIRE(rf_take_init(&a, &raw->meta) == 0);
    REQUIRE(rf_take_init(&b, &raw->meta) == 0);
    for (size_t f = 0; f < raw->count; f++) {
        REQUIRE(rf_take_append(&a, &raw->frames[f]) == 0);
        REQUIRE(rf_take_append(&b, &raw->frames[f]) == 0);
    }
    REQUIRE(rf_chain_parse(&ca, spec, &raw->meta) == 0);
    REQUIRE(rf_chain_parse(&cb, RF_FILTER_DEFAULT_OFFLINE, &raw->meta) == 0);
    CHECK(rf_chain_apply_take(ca, &a) == 0);
    CHECK(rf_chain_apply_take(cb, &b) == 0);
    uint64_t id = 0;
    rf_take_body_ids(raw, &id, 1);
    rf_solve_live *ls = NULL;
    rf_motion m;
    REQUIRE(rf_solve_live_create(&ls, &a.meta, "kinect", NULL) == 0);
    REQUIRE(rf_solve_body(&m, &b, id, "kinect", NULL) == 0);
    double *le = malloc(raw->count * RF_KJ_COUNT * sizeof *le);
    double *oe = malloc(raw->count * RF_KJ_COUNT * sizeof *oe);
    size_t ln = 0, on = 0, sample = 0;
    for (size_t f = 0; le && oe && f < raw->count; f++) {
        rf_pose pose, op;
        int rc = rf_solve_live_update(ls, &a.frames[f], id, &pose);
        CHECK(rc >= 0);
        if (rc != 1 || sample >= m.count)
            continue;
        const rf_body *body = &raw->frames[f].bodies[0];
        if (sample >= WARMUP) {
            ln += pose_errors(rf_solve_live_rig(ls), &pose, body, le + ln);
            rf_motion_pose(&m, sample, &op);
            on += pose_errors(&m.rig, &op, body, oe + on);
        }
        sample++;
    }
    CHECK(ln > 1000);
    CHECK(on == ln);
    *live_mean = summarize(le, ln).mean;
    *off_mean = summarize(oe, on).mean;
    free(le);
    free(oe);
    rf_motion_dispose(&m);
    rf_solve_live_free(ls);
    rf_chain_free(ca);
    rf_chain_free(cb);
    rf_take_dispose(&a);
    rf_take_dispose(&b);
}

/* The live path as serve runs it (the live chain, then the live solve)
 * against the default export's (the offline smoother, the whole-take
 * solve), on the fixtures (no alignment: the export frame): issue 13 wants
 * the live within 3 mm. The chain tuned on the live solve is 1.6 and 2.0 mm
 * over; with a 2 cm max deviation and 0.4 frames of prediction in its Holt
 * stage it was 2.0 and 2.4 mm over. The kinect rig's clavicles and thumb
 * bases lowered both paths (Ges01 live 11.5 to 10.2 mm, whole take 10.0 to
 * 8.3; Ges06 12.0 to 10.8, 9.9 to 8.8), the whole take more on Ges01: 1.9
 * mm over. */
static void test_live_chain(void)
{
    static const char *const takes[] = {"Ges01_wavehand.csv", "Ges06_chickenwing.csv"};
    static const double bound[] = {0.0021, 0.00225};
    for (int t = 0; t < 2; t++) {
        rf_take take;
        REQUIRE(read_take(&take, takes[t]) == 0);
        double live = 1.0, off = 0.0;
        chain_gap(&take, "live", &live, &off);
        printf("  %s: live chain + live solve %.2f mm, offline + whole take %.2f mm\n", takes[t],
               live * 1e3, off * 1e3);
        CHECK(live < off + bound[t]);
        rf_take_dispose(&take);
    }
}

/* Another body starts over; so do a step back in time and a long gap;
 * frames without the body give 0 and leave the pose alone. */
static void test_restarts(void)
{
    rf_take take;
    REQUIRE(read_take(&take, "Ges01_wavehand.csv") == 0);
    REQUIRE(take.count > 40);
    rf_solve_live *ls;
    REQUIRE(rf_solve_live_create(&ls, &take.meta, "mecanim", NULL) == 0);
    rf_pose pose;
    uint64_t id = take.frames[0].bodies[0].id;
    for (size_t f = 0; f < 40; f++)
        CHECK(rf_solve_live_update(ls, &take.frames[f], 0, &pose) == 1);
    CHECK(rf_solve_live_body(ls) == id);
    float scale = rf_solve_live_scale(ls);
    CHECK(scale > 0.5f);
    CHECK(scale < 2.0f);

    /* No body: 0, pose untouched. */
    rf_frame empty;
    REQUIRE(rf_frame_init(&empty, RF_KJ_COUNT) == 0);
    empty.flags = RF_FRAME_BODY;
    pose.root = rf_vec3_make(9, 9, 9);
    CHECK(rf_solve_live_update(ls, &empty, 0, &pose) == 0);
    CHECK(pose.root.x == 9.0f);
    /* A body id not in the frame: 0. */
    CHECK(rf_solve_live_update(ls, &take.frames[40], id + 1, &pose) == 0);

    /* Another performer: the solver follows the new id. */
    rf_frame other;
    REQUIRE(rf_frame_init(&other, RF_KJ_COUNT) == 0);
    rf_frame_copy(&other, &take.frames[41]);
    other.bodies[0].id = id + 7;
    CHECK(rf_solve_live_update(ls, &other, 0, &pose) == 1);
    CHECK(rf_solve_live_body(ls) == id + 7);
    /* A step back in time and a gap still solve. */
    CHECK(rf_solve_live_update(ls, &take.frames[2], 0, &pose) == 1);
    other.t_us = take.frames[2].t_us + 5000000;
    CHECK(rf_solve_live_update(ls, &other, 0, &pose) == 1);
    for (size_t b = 0; b < rf_solve_live_rig(ls)->count; b++)
        CHECK(fabsf(rf_quat_length(pose.local[b]) - 1.0f) < 1e-3f);
    rf_solve_live_reset(ls);
    CHECK(rf_solve_live_body(ls) == 0);
    rf_frame_dispose(&other);
    rf_frame_dispose(&empty);
    rf_solve_live_free(ls);
    rf_take_dispose(&take);
}

/* A face tracker's head yaw turns the Head bone: Ges01 played three times
 * in a row with a face whose head yaws +-0.4 rad (period 2 s), through the
 * live solve, compared once the rest pose and offsets are held (after 5 s). */
static void test_head_from_face(void)
{
    rf_take one, take;
    REQUIRE(read_take(&one, "Ges01_wavehand.csv") == 0);
    rf_take_meta_set_face(&one.meta, RF_FACE_KINECT17);
    REQUIRE(rf_take_init(&take, &one.meta) == 0);
    int64_t span = one.frames[one.count - 1].t_us - one.frames[0].t_us + 33333;
    for (int k = 0; k < 3; k++)
        for (size_t f = 0; f < one.count; f++) {
            CHECK(rf_take_append(&take, &one.frames[f]) == 0);
            take.frames[take.count - 1].t_us += k * span;
        }
    rf_take_dispose(&one);
    rf_solve_live *ls;
    REQUIRE(rf_solve_live_create(&ls, &take.meta, "mecanim", NULL) == 0);
    int head = rf_rig_find(rf_solve_live_rig(ls), "Head");
    REQUIRE(head > 0);
    double sxy = 0, sxx = 0, syy = 0;
    size_t n = 0;
    for (size_t f = 0; f < take.count; f++) {
        rf_frame *fr = &take.frames[f];
        double yaw = 0.4 * sin(2.0 * RF_PI * (double)fr->t_us / 2e6);
        fr->flags |= RF_FRAME_FACE;
        fr->face.has_head = 1;
        fr->face.head_rot = rf_quat_from_axis_angle(rf_vec3_make(0, 1, 0), (float)yaw);
        rf_pose pose;
        CHECK(rf_solve_live_update(ls, fr, 0, &pose) == 1);
        rf_quat q = pose.local[head];
        double got = 2.0 * atan2((double)q.y, (double)q.w); /* its turn about the neck */
        if (fr->t_us - take.frames[0].t_us > 5500000) {
            sxy += got * yaw;
            sxx += yaw * yaw;
            syy += got * got;
            n++;
        }
    }
    double r = sxy / sqrt(sxx * syy), gain = sxy / sxx;
    printf("  head yaw: correlation %.3f, gain %.2f over %zu frames\n", r, gain, n);
    CHECK(r > 0.9);
    CHECK(gain > 0.7);
    CHECK(gain < 1.3);
    rf_solve_live_free(ls);
    rf_take_dispose(&take);
}

static void test_bad_arguments(void)
{
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    rf_solve_live *ls = NULL;
    CHECK(rf_solve_live_create(&ls, &meta, "no-such-rig", NULL) == RF_EINVAL);
    CHECK(rf_solve_live_create(&ls, &meta, "custom", NULL) == RF_EINVAL);
    meta.joint_set = RF_JOINTS_CUSTOM;
    CHECK(rf_solve_live_create(&ls, &meta, "mecanim", NULL) == RF_EINVAL);
    CHECK(ls == NULL);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_capture);
    RUN(test_rest_online);
    RUN(test_live_chain);
    RUN(test_restarts);
    RUN(test_head_from_face);
    RUN(test_bad_arguments);
    return TEST_EXIT();
}
