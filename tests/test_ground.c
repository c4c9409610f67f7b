/*
 * test_ground.c - the floor, foot contacts, the standard space and the
 * foot lock (ground.h, footlock.h) on real captures: the vendored Ges01
 * and, where present, the shared Kinect v2 captures; a side view with a
 * tilted camera made from Ges01; contacts and the floor through .mocap and
 * the take JSON.
 *
 *   test_ground --contact-take IN OUT.mocap   IN with its floor and contacts,
 *                                             for it_ground.sh
 */
#include "test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/export.h"
#include "reflecta/footlock.h"
#include "reflecta/format.h"
#include "reflecta/ground.h"
#include "reflecta/kinect.h"
#include "reflecta/skeleton.h"
#include "reflecta/solve_live.h"

/* Foot skate (horizontal travel of the ankle and the toe during contact,
 * per second of contact), penetration (deepest point below the floor
 * during contact) and the lowest toe of a grounded body. */
typedef struct {
    double skate_cm_s, pen_mm, lowest_toe, contact_s, toe_travel, ankle_travel;
    double toe_cm_s, ankle_cm_s;
    double toe_high, heel_rise; /* during contact: the highest toe; the heel above its median */
    size_t contact_samples;
} ground_figures;

#define HEEL_DOWN 0.01 /* m above its lowest in contact: a heel on the floor */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int joint_bone(const rf_rig *rig, int joint)
{
    for (size_t i = 0; i < rig->count; i++)
        if (rig->bones[i].joint == joint)
            return (int)i;
    return -1;
}

static float plane_h(const float *p, rf_vec3 v)
{
    return p[0] * v.x + p[1] * v.y + p[2] * v.z + p[3];
}

static rf_vec3 horizontal(const float *p, rf_vec3 v)
{
    rf_vec3 n = rf_vec3_make(p[0], p[1], p[2]);
    return rf_vec3_sub(v, rf_vec3_scale(n, rf_vec3_dot(n, v)));
}

static ground_figures measure(const rf_export_body *eb)
{
    ground_figures g;
    memset(&g, 0, sizeof g);
    g.lowest_toe = 1e9;
    const rf_motion *m = &eb->motion;
    const rf_rig *rig = &m->rig;
    int ankle[2] = {joint_bone(rig, RF_KJ_ANKLE_LEFT), joint_bone(rig, RF_KJ_ANKLE_RIGHT)};
    int toe[2] = {joint_bone(rig, RF_KJ_FOOT_LEFT), joint_bone(rig, RF_KJ_FOOT_RIGHT)};
    static const uint8_t bit[2] = {RF_CONTACT_LEFT, RF_CONTACT_RIGHT};
    rf_vec3 prev[2][2], wp[RF_MAX_JOINTS];
    double *heel[2] = {malloc((m->count + 1) * sizeof(double)),
                       malloc((m->count + 1) * sizeof(double))};
    size_t nheel[2] = {0, 0};
    if (!heel[0] || !heel[1])
        abort();
    /* Where each heel stands: its lowest height in contact. */
    double low_ankle[2] = {1e9, 1e9};
    for (size_t i = 0; i < m->count; i++) {
        rf_pose pose;
        rf_motion_pose(m, i, &pose);
        rf_rig_fk(rig, &pose, wp, NULL);
        for (int k = 0; k < 2; k++)
            if (eb->contact[i] & bit[k])
                low_ankle[k] = fmin(low_ankle[k], plane_h(eb->floor, wp[ankle[k]]));
    }
    for (size_t i = 0; i < m->count; i++) {
        rf_pose pose;
        rf_motion_pose(m, i, &pose);
        rf_rig_fk(rig, &pose, wp, NULL);
        for (int k = 0; k < 2; k++) {
            float th = plane_h(eb->floor, wp[toe[k]]);
            g.lowest_toe = th < g.lowest_toe ? th : g.lowest_toe;
            if (!(eb->contact[i] & bit[k]))
                continue;
            g.contact_samples++;
            g.toe_high = fmax(g.toe_high, th);
            heel[k][nheel[k]++] = plane_h(eb->floor, wp[ankle[k]]);
            float low = fminf(th, plane_h(eb->floor, wp[ankle[k]]));
            g.pen_mm = fmax(g.pen_mm, -1000.0 * low);
            if (i > 0 && (eb->contact[i - 1] & bit[k])) {
                double dt = (double)(m->t_us[i] - m->t_us[i - 1]) * 1e-6;
                for (int j = 0; j < 2; j++) {
                    /* The ankle counts while the heel is down: a heel the
                     * leg cannot reach lifts about the held toe and the
                     * ankle swings forward with it (footlock.h). */
                    if (!j && plane_h(eb->floor, wp[ankle[k]]) - low_ankle[k] > HEEL_DOWN)
                        continue;
                    rf_vec3 p = wp[j ? toe[k] : ankle[k]];
                    double d = rf_vec3_distance(horizontal(eb->floor, p),
                                                horizontal(eb->floor, prev[k][j]));
                    if (j)
                        g.toe_travel += d;
                    else
                        g.ankle_travel += d;
                }
                g.contact_s += dt;
            }
        }
        for (int k = 0; k < 2; k++) {
            prev[k][0] = wp[ankle[k]];
            prev[k][1] = wp[toe[k]];
        }
    }
    /* The heel: how far above where it stands (its median in contact). */
    for (int k = 0; k < 2; k++) {
        if (nheel[k]) {
            qsort(heel[k], nheel[k], sizeof(double), cmp_double);
            g.heel_rise = fmax(g.heel_rise, heel[k][nheel[k] - 1] - heel[k][nheel[k] / 2]);
        }
        free(heel[k]);
    }
    /* Skate: the worse of the ankle's and the toe's. */
    g.toe_cm_s = g.contact_s > 0 ? 100.0 * g.toe_travel / g.contact_s : 0;
    g.ankle_cm_s = g.contact_s > 0 ? 100.0 * g.ankle_travel / g.contact_s : 0;
    g.skate_cm_s = fmax(g.toe_cm_s, g.ankle_cm_s);
    return g;
}

/* Solves the first body of take as the exporters do. */
static int ground_body(rf_export_body *eb, rf_take *take, int lock, int camera)
{
    rf_write_options wo;
    rf_solve_options so;
    uint64_t id;
    rf_write_options_init(&wo);
    rf_solve_options_init(&so);
    wo.no_foot_lock = !lock;
    wo.space_camera = camera;
    if (rf_take_body_ids(take, &id, 1) < 1)
        return -1;
    return rf_export_solve(eb, take, id, "mecanim", &so, &wo, rf_vec3_make(0, 0, 1));
}

/* The Done-when figures of one standing capture. */
static void check_capture(const char *path, const char *name)
{
    rf_take take;
    rf_export_body before, after;
    REQUIRE(rf_take_read_file(&take, path, RF_FMT_UNKNOWN) == 0);
    REQUIRE(ground_body(&before, &take, 0, 0) == 0);
    REQUIRE(ground_body(&after, &take, 1, 0) == 0);
    /* The same contacts for both: those detected into the take. */
    rf_footlock_contacts(before.contact, &before.motion, &take);
    ground_figures b = measure(&before), a = measure(&after);
    /* The lock moves the legs, not far: every bone of every sample within
     * 12 cm of the unlocked solve (a leg turned over is metres off). */
    double far = 0;
    for (size_t i = 0; i < after.motion.count; i++) {
        rf_pose pa, pb;
        rf_vec3 wa[RF_MAX_JOINTS], wb[RF_MAX_JOINTS];
        rf_motion_pose(&after.motion, i, &pa);
        rf_motion_pose(&before.motion, i, &pb);
        rf_rig_fk(&after.motion.rig, &pa, wa, NULL);
        rf_rig_fk(&before.motion.rig, &pb, wb, NULL);
        for (size_t k = 0; k < after.motion.rig.count; k++)
            far = fmax(far, rf_vec3_distance(wa[k], wb[k]));
    }
    printf("  %-26s the lock moves a bone at most %.1f cm\n", name, 100 * far);
    CHECK(far < 0.12);
    rf_pose pose;
    rf_vec3 wp[RF_MAX_JOINTS];
    rf_motion_pose(&after.motion, 0, &pose);
    rf_rig_fk(&after.motion.rig, &pose, wp, NULL);
    double share = (double)a.contact_samples / (2.0 * (double)after.motion.count);
    printf("  %-26s toe %.2f -> %.2f, ankle %.2f -> %.2f cm/s\n", name, b.toe_cm_s, a.toe_cm_s,
           b.ankle_cm_s, a.ankle_cm_s);
    printf("  %-26s contact %3.0f%% of foot samples; skate %.2f -> %.2f cm/s; penetration "
           "%.1f -> %.1f mm; lowest toe %+.1f -> %+.1f mm; hips at (%.3f, %.3f, %.3f) m\n",
           name, 100 * share, b.skate_cm_s, a.skate_cm_s, b.pen_mm, a.pen_mm, 1000 * b.lowest_toe,
           1000 * a.lowest_toe, (double)wp[0].x, (double)wp[0].y, (double)wp[0].z);
    printf("  %-26s during contact: the toe at most %.1f mm above the floor, the heel at most "
           "%.1f mm above where it stands (%.1f, %.1f unlocked)\n",
           name, 1000 * a.toe_high, 1000 * a.heel_rise, 1000 * b.toe_high, 1000 * b.heel_rise);
    /* Standing captures: the feet are on the floor most of the time; a
     * foot the leg cannot reach (Ges01's hips rise 9 cm while it stands)
     * keeps its toe down and lifts the heel a little, the root dropping
     * for the rest (footlock.h). */
    CHECK(share > 0.3);
    CHECK(a.toe_high <= 0.035);
    CHECK(a.heel_rise <= 0.035);
    CHECK(a.skate_cm_s <= 1.0);
    CHECK(a.pen_mm <= 5.0);
    CHECK(a.lowest_toe > -0.005);
    CHECK(a.lowest_toe < 0.02);
    /* The origin under the first position, the floor y = 0. */
    CHECK(after.standard);
    CHECK(fabsf(after.floor[1] - 1.0f) < 1e-4f && fabsf(after.floor[3]) < 1e-4f);
    CHECK(hypot(wp[0].x, wp[0].z) < 0.03);
    CHECK(wp[0].y > 0.6f && wp[0].y < 1.2f);
    rf_export_body_dispose(&before);
    rf_export_body_dispose(&after);
    rf_take_dispose(&take);
}

static void test_ges01(void)
{
    char path[512];
    test_data_path(path, sizeof path, "Ges01_wavehand.csv");
    check_capture(path, "Ges01 (tests/data)");
}

static void test_shared(void)
{
    static const char *const names[] = {"Ges01_wavehand.csv",     "Ges02_balancinghands.csv",
                                        "Ges03_drawlines.csv",    "Ges04_comehere.csv",
                                        "Ges05_demopoint.csv",    "Ges06_chickenwing.csv",
                                        "KinectReader_joints.csv"};
    char rel[128], path[512];
    int found = 0;
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        snprintf(rel, sizeof rel, "kinect2_csv/%s", names[i]);
        if (!test_shared_path(path, sizeof path, rel))
            continue;
        found++;
        if (i == 6) {
            /* Legs inferred (out of view) nearly throughout: few contacts, no lock
             * of guessed feet, the figure where the solve puts it. */
            rf_take take;
            rf_export_body a, b;
            REQUIRE(rf_take_read_file(&take, path, RF_FMT_UNKNOWN) == 0);
            REQUIRE(ground_body(&b, &take, 0, 0) == 0);
            REQUIRE(ground_body(&a, &take, 1, 0) == 0);
            ground_figures g = measure(&a);
            printf("  %-26s contact %zu foot samples; skate %.2f cm/s, penetration %.1f mm\n",
                   names[i], g.contact_samples, g.skate_cm_s, g.pen_mm);
            CHECK(g.skate_cm_s <= 1.0);
            CHECK(g.pen_mm <= 5.0);
            rf_export_body_dispose(&a);
            rf_export_body_dispose(&b);
            rf_take_dispose(&take);
            continue;
        }
        check_capture(path, names[i]);
    }
    if (!found)
        printf("  (../shared/data absent: the shared captures not checked)\n");
}

/* Ges01 seen by a camera 40 degrees to the side, tilted down 20 degrees
 * and 1 m higher: the same floor, and the same standard-space motion. */
static void test_side_view(void)
{
    char path[512];
    rf_take take, side;
    test_data_path(path, sizeof path, "Ges01_wavehand.csv");
    REQUIRE(rf_take_read_file(&take, path, RF_FMT_UNKNOWN) == 0);
    REQUIRE(rf_take_read_file(&side, path, RF_FMT_UNKNOWN) == 0);
    rf_quat turn = rf_quat_mul(rf_quat_from_axis_angle(rf_vec3_make(1, 0, 0), 0.35f),
                               rf_quat_from_axis_angle(rf_vec3_make(0, 1, 0), 0.70f));
    rf_vec3 shift = rf_vec3_make(0.4f, -1.0f, 0.5f);
    for (size_t f = 0; f < side.count; f++)
        for (uint32_t b = 0; b < side.frames[f].body_count; b++)
            for (int j = 0; j < RF_KJ_COUNT; j++) {
                rf_joint *jt = &side.frames[f].bodies[b].joints[j];
                jt->pos = rf_vec3_add(rf_quat_rotate(turn, jt->pos), shift);
                if (jt->flags & RF_JOINT_HAS_ROT)
                    jt->rot = rf_quat_mul(turn, jt->rot);
            }
    float p0[4], p1[4];
    REQUIRE(rf_ground_floor(p0, &take) == 0);
    REQUIRE(rf_ground_floor(p1, &side) == 0);
    rf_vec3 n0 = rf_quat_rotate(turn, rf_vec3_make(p0[0], p0[1], p0[2]));
    float ang = acosf(fminf(1.0f, rf_vec3_dot(n0, rf_vec3_make(p1[0], p1[1], p1[2]))));
    printf("  side view: floor normal %.2f deg from the frontal one's, sensor height %.3f m "
           "(frontal %.3f m)\n",
           (double)(ang * 180 / RF_PI_F), (double)p1[3], (double)p0[3]);
    CHECK(ang < 2.0f * RF_PI_F / 180);
    rf_export_body a, b;
    REQUIRE(ground_body(&a, &take, 1, 0) == 0);
    REQUIRE(ground_body(&b, &side, 1, 0) == 0);
    REQUIRE(a.motion.count == b.motion.count);
    double worst = 0;
    rf_vec3 wa[RF_MAX_JOINTS], wb[RF_MAX_JOINTS];
    for (size_t i = 0; i < a.motion.count; i++) {
        rf_pose pa, pb;
        rf_motion_pose(&a.motion, i, &pa);
        rf_motion_pose(&b.motion, i, &pb);
        rf_rig_fk(&a.motion.rig, &pa, wa, NULL);
        rf_rig_fk(&b.motion.rig, &pb, wb, NULL);
        for (size_t k = 0; k < a.motion.rig.count; k++)
            worst = fmax(worst, rf_vec3_distance(wa[k], wb[k]));
    }
    printf("  side view: standard-space FK within %.2f cm of the frontal take's\n", 100 * worst);
    CHECK(worst < 0.03);
    ground_figures g = measure(&b);
    printf("  side view: skate %.2f cm/s, penetration %.1f mm\n", g.skate_cm_s, g.pen_mm);
    CHECK(g.skate_cm_s <= 1.0);
    CHECK(g.pen_mm <= 5.0);
    /* Camera space keeps the sensor's frame: the hips where the solve put them. */
    rf_export_body c;
    REQUIRE(ground_body(&c, &side, 0, 1) == 0);
    CHECK(!c.standard);
    rf_pose pc;
    rf_motion_pose(&c.motion, 0, &pc);
    CHECK(hypot(pc.root.x, pc.root.z) > 1.0);
    rf_export_body_dispose(&a);
    rf_export_body_dispose(&b);
    rf_export_body_dispose(&c);
    rf_take_dispose(&take);
    rf_take_dispose(&side);
}

/* Contacts flip with hysteresis: a foot rising slowly leaves the floor
 * above off_height, not at on_height. */
static void test_hysteresis(void)
{
    rf_take_meta meta;
    rf_frame fr;
    rf_take_meta_init_kinect(&meta);
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    float plane[4] = {0, 1, 0, 1.0f}; /* floor at y = -1 */
    rf_contact_detector *cd;
    REQUIRE(rf_contact_detector_create(&cd, plane, NULL) == 0);
    float off_at = -1, on_at = -1;
    int was_on = 0; /* the first sample has no speed yet: no contact */
    for (int i = 0; i < 120; i++) {
        rf_frame_clear(&fr);
        fr.flags = RF_FRAME_BODY;
        fr.t_us = (int64_t)i * 33333;
        rf_body *b = rf_frame_add_body(&fr, 7);
        /* Up 0.2 m over 2 s, then down again. */
        float h = i < 60 ? 0.2f * (float)i / 60 : 0.2f * (float)(120 - i) / 60;
        for (int j = 0; j < RF_KJ_COUNT; j++)
            b->joints[j].state = RF_TRACK_TRACKED;
        b->joints[RF_KJ_FOOT_LEFT].pos = rf_vec3_make(0, -1 + h, 2);
        b->joints[RF_KJ_ANKLE_LEFT].pos = rf_vec3_make(0, -0.94f + h, 2);
        b->joints[RF_KJ_FOOT_RIGHT].pos = rf_vec3_make(0.2f, -0.5f, 2);
        rf_contact_detector_update(cd, &fr);
        int on = (b->contact & RF_CONTACT_LEFT) != 0;
        CHECK(i > 0 || !on);
        if (!on && was_on && off_at < 0 && i < 60)
            off_at = h;
        was_on |= on;
        if (on && off_at >= 0 && on_at < 0 && i >= 60)
            on_at = h;
        CHECK(!(b->contact & RF_CONTACT_RIGHT)); /* 0.5 m up */
    }
    printf("  hysteresis: off at %.3f m, on again at %.3f m\n", (double)off_at, (double)on_at);
    CHECK(off_at > 0.099f);
    CHECK(off_at < 0.11f);
    CHECK(on_at > 0.05f);
    CHECK(on_at < 0.061f);
    rf_contact_detector_free(cd);
    rf_frame_dispose(&fr);
}

/* A foot the sensor lost for a while comes back moving fast at floor
 * height: its speed is unknown until it has two samples, never taken as
 * zero (a walking take's swing foot was locked for 0.1 s from that). */
static void test_hidden_foot(void)
{
    rf_frame fr;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    float plane[4] = {0, 1, 0, 1.0f};
    rf_contact_detector *cd;
    REQUIRE(rf_contact_detector_create(&cd, plane, NULL) == 0);
    int spurious = 0;
    for (int i = 0; i < 20; i++) {
        rf_frame_clear(&fr);
        fr.flags = RF_FRAME_BODY;
        fr.t_us = (int64_t)i * 33333;
        rf_body *b = rf_frame_add_body(&fr, 3);
        for (int j = 0; j < RF_KJ_COUNT; j++)
            b->joints[j].state = RF_TRACK_TRACKED;
        float x = 2.0f * (float)i / 30.0f; /* 2 m/s along the floor */
        int hidden = i >= 5 && i < 10;
        for (int j = RF_KJ_ANKLE_LEFT; j <= RF_KJ_FOOT_LEFT; j++)
            b->joints[j].state = hidden ? RF_TRACK_NOT_TRACKED : RF_TRACK_TRACKED;
        b->joints[RF_KJ_FOOT_LEFT].pos = rf_vec3_make(x, -0.98f, 2);
        b->joints[RF_KJ_ANKLE_LEFT].pos = rf_vec3_make(x - 0.05f, -0.93f, 2);
        b->joints[RF_KJ_FOOT_RIGHT].pos = rf_vec3_make(0.2f, -0.5f, 2);
        rf_contact_detector_update(cd, &fr);
        spurious += (b->contact & RF_CONTACT_LEFT) != 0;
    }
    printf("  a fast foot, hidden 5 frames: %d frames of contact\n", spurious);
    CHECK(spurious == 0);
    rf_contact_detector_free(cd);
    rf_frame_dispose(&fr);
}

/* Legs folded up by the sensor (Kinect v2 calls them Tracked when the
 * legs are out of view: the "feet" at knee height, 0.2 m below the hips)
 * say nothing about the floor; the inferred feet of extended legs do. */
/* A standing foot hidden for half a second (the far leg of a side view:
 * its Ankle and Foot Inferred, their guesses wandering a couple of cm):
 * the whole-take contact holds through it; one that steps away while
 * hidden is not held past where it left. */
static void test_hidden_stance(void)
{
    rf_take_meta meta;
    rf_take take;
    rf_frame fr;
    rf_take_meta_init_kinect(&meta);
    REQUIRE(rf_take_init(&take, &meta) == 0);
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    for (int i = 0; i < 90; i++) {
        rf_frame_clear(&fr);
        fr.flags = RF_FRAME_BODY;
        fr.t_us = (int64_t)i * 33333;
        rf_body *b = rf_frame_add_body(&fr, 7);
        for (int j = 0; j < RF_KJ_COUNT; j++) {
            b->joints[j].state = RF_TRACK_TRACKED;
            b->joints[j].pos = rf_vec3_make(0, 0, 2);
        }
        /* The left foot stands, hidden in frames 20..34 (wandering 2 cm);
         * then, hidden again from 55, it steps 40 cm away by frame 65. */
        int hidden = (i >= 20 && i < 35) || i >= 55;
        float wander = hidden ? 0.02f * sinf((float)i) : 0.0f;
        float step = i < 55 ? 0.0f : i < 65 ? 0.04f * (float)(i - 55) : 0.4f;
        for (int j = RF_KJ_ANKLE_LEFT; j <= RF_KJ_FOOT_LEFT; j++)
            b->joints[j].state = hidden ? RF_TRACK_INFERRED : RF_TRACK_TRACKED;
        b->joints[RF_KJ_ANKLE_LEFT].pos = rf_vec3_make(-0.1f + wander + step, -0.93f, 2.0f);
        b->joints[RF_KJ_FOOT_LEFT].pos = rf_vec3_make(-0.1f + wander + step, -0.99f, 1.9f);
        b->joints[RF_KJ_ANKLE_RIGHT].pos = rf_vec3_make(0.1f, -0.93f, 2.0f);
        b->joints[RF_KJ_FOOT_RIGHT].pos = rf_vec3_make(0.1f, -0.99f, 1.9f);
        REQUIRE(rf_take_append(&take, &fr) == 0);
    }
    float plane[4] = {0, 1, 0, 1.0f};
    REQUIRE(rf_ground_contacts(&take, plane, NULL) > 0);
    int held = 0, stepped = 0;
    for (int i = 20; i < 35; i++)
        held += (take.frames[i].bodies[0].contact & RF_CONTACT_LEFT) != 0;
    for (int i = 60; i < 90; i++)
        stepped += (take.frames[i].bodies[0].contact & RF_CONTACT_LEFT) != 0;
    printf("  a standing foot hidden 15 frames: %d in contact; one stepping away hidden: %d of "
           "30 after it left\n",
           held, stepped);
    CHECK(held == 15);
    CHECK(stepped == 0);
    rf_frame_dispose(&fr);
    rf_take_dispose(&take);
}

static void test_folded_legs(void)
{
    rf_take_meta meta;
    rf_frame fr;
    rf_take_meta_init_kinect(&meta);
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    rf_floor_fit *fit;
    REQUIRE(rf_floor_fit_create(&fit) == 0);
    for (int i = 0; i < 60; i++) {
        rf_frame_clear(&fr);
        fr.flags = RF_FRAME_BODY;
        fr.t_us = (int64_t)i * 33333;
        rf_body *b = rf_frame_add_body(&fr, 5);
        int folded = i < 20;
        for (int j = 0; j < RF_KJ_COUNT; j++)
            b->joints[j].state = folded ? RF_TRACK_TRACKED : RF_TRACK_INFERRED;
        for (int k = 0; k < 2; k++) {
            int hip = k ? RF_KJ_HIP_RIGHT : RF_KJ_HIP_LEFT;
            float x = k ? 0.1f : -0.1f, dz = 0.01f * (float)(i % 7);
            b->joints[hip].pos = rf_vec3_make(x, -0.5f, 1.2f);
            b->joints[hip + 1].pos =
                folded ? rf_vec3_make(x, -0.55f, 0.8f) : rf_vec3_make(x, -0.88f, 1.2f);
            b->joints[hip + 2].pos =
                folded ? rf_vec3_make(x, -0.62f, 1.1f + dz) : rf_vec3_make(x, -1.2f, 1.2f + dz);
            b->joints[hip + 3].pos =
                folded ? rf_vec3_make(x, -0.66f, 1.0f + dz) : rf_vec3_make(x, -1.25f, 1.1f + dz);
        }
        REQUIRE(rf_floor_fit_add(fit, &fr, &meta) == 0);
    }
    float plane[4];
    REQUIRE(rf_floor_fit_solve(fit, plane) == 0);
    printf("  folded tracked legs, then extended inferred ones: floor %.3f m below the camera\n",
           (double)plane[3]);
    CHECK(plane[3] > 1.2f && plane[3] < 1.3f);
    rf_floor_fit_free(fit);
    rf_frame_dispose(&fr);
}

/* Floor and contacts through .mocap and the take JSON. */
static int write_take(const rf_take *take, const char *path)
{
    rf_writer *w;
    int err = rf_writer_open(&w, path, RF_FMT_UNKNOWN, &take->meta, NULL);
    if (err < 0)
        return err;
    for (size_t f = 0; f < take->count && err == 0; f++)
        err = rf_writer_write(w, &take->frames[f]);
    return err < 0 ? (rf_writer_abort(w), err) : rf_writer_close(w);
}

static int contact_take(const char *in, const char *out)
{
    rf_take take;
    float plane[4];
    int err = rf_take_read_file(&take, in, RF_FMT_UNKNOWN);
    if (err == 0 && (err = rf_ground_floor(plane, &take)) >= 0) {
        memcpy(take.meta.floor, plane, sizeof plane);
        take.meta.has_floor = 1;
        err = rf_ground_contacts(&take, plane, NULL) < 0 ? -1 : write_take(&take, out);
    }
    if (err < 0)
        fprintf(stderr, "%s\n", rf_error_last()->message);
    if (err == 0 || take.count)
        rf_take_dispose(&take);
    return err < 0 ? 1 : 0;
}

static void test_round_trip(void)
{
    char in[512], out[512], js[512];
    rf_take take, back;
    float plane[4];
    test_data_path(in, sizeof in, "Ges01_wavehand.csv");
    test_tmp_path(out, sizeof out, "test_ground.mocap");
    test_tmp_path(js, sizeof js, "test_ground.json");
    REQUIRE(rf_take_read_file(&take, in, RF_FMT_UNKNOWN) == 0);
    REQUIRE(rf_ground_floor(plane, &take) == 0);
    memcpy(take.meta.floor, plane, sizeof plane);
    take.meta.has_floor = 1;
    long on = rf_ground_contacts(&take, plane, NULL);
    CHECK(on > 0);
    /* A pattern of every value on a few samples. */
    for (size_t f = 0; f < 4 && f < take.count; f++)
        take.frames[f].bodies[0].contact = (uint8_t)f;
    REQUIRE(write_take(&take, out) == 0);
    REQUIRE(rf_take_read_file(&back, out, RF_FMT_UNKNOWN) == 0);
    CHECK(back.meta.has_floor);
    for (int k = 0; k < 4; k++)
        CHECK_NEAR(back.meta.floor[k], plane[k], 1e-6);
    size_t same = 0, n = 0;
    for (size_t f = 0; f < take.count && f < back.count; f++)
        for (uint32_t b = 0; b < take.frames[f].body_count; b++, n++)
            same += back.frames[f].bodies[b].contact == take.frames[f].bodies[b].contact;
    CHECK(n > 0);
    CHECK(same == n);
    /* The source's floor is the one used. */
    float p2[4];
    CHECK(rf_ground_floor(p2, &back) == 1);
    REQUIRE(write_take(&take, js) == 0);
    char *text = test_slurp(js, NULL);
    REQUIRE(text);
    CHECK(strstr(text, "\"contact\":{\"left\":true,\"right\":true}") != NULL);
    CHECK(strstr(text, "\"contact\":{\"left\":true,\"right\":false}") != NULL);
    CHECK(strstr(text, "\"floor\":[") != NULL);
    free(text);
    /* A contact with unknown bits is refused, naming the body. */
    take.frames[0].bodies[0].contact = 4;
    CHECK(write_take(&take, out) == RF_EINVAL);
    CHECK(strstr(rf_error_last()->message, "contact") != NULL);
    rf_take_dispose(&take);
    rf_take_dispose(&back);
}

/* Live: the pose of each frame as VMC out sends it, from the first frame,
 * during the contacts the whole-take detector finds (what bench/solve
 * scores the exports by): the toes held (skate), none in the floor. The
 * lock before this session had no floor for its first 3 s and let go on
 * the detector's breaks in a stance: 4.6 cm/s on Ges06. The knees: no
 * further than 4 cm from where the solve puts them. *out: the skate. */
static void live_figures(const char *path, const char *name, int lock, double *out)
{
    rf_take take, ref;
    rf_solve_live *ls;
    rf_footlock_live *fl;
    REQUIRE(rf_take_read_file(&take, path, RF_FMT_UNKNOWN) == 0);
    REQUIRE(rf_take_read_file(&ref, path, RF_FMT_UNKNOWN) == 0);
    float plane[4], floor[4];
    REQUIRE(rf_ground_floor(plane, &ref) >= 0);
    REQUIRE(rf_ground_contacts(&ref, plane, NULL) > 0);
    rf_ground_plane_to_export(floor, plane, 0);
    REQUIRE(rf_solve_live_create(&ls, &take.meta, "mecanim", NULL) == 0);
    REQUIRE(rf_footlock_live_create(&fl, 0) == 0);
    double travel = 0, time_s = 0, pen = 0, knee = 0;
    rf_vec3 prev[2] = {{0, 0, 0}, {0, 0, 0}};
    uint8_t prev_on = 0;
    int64_t prev_t = 0;
    for (size_t f = 0; f < take.count; f++) {
        rf_pose pose;
        uint64_t id = take.frames[f].body_count ? take.frames[f].bodies[0].id : 0;
        if (rf_solve_live_update(ls, &take.frames[f], id, &pose) != 1)
            continue;
        const rf_rig *rig = rf_solve_live_rig(ls);
        rf_vec3 wp[RF_MAX_JOINTS], free_wp[RF_MAX_JOINTS];
        rf_rig_fk(rig, &pose, free_wp, NULL);
        if (lock)
            REQUIRE(rf_footlock_live_apply(fl, rig, &take.frames[f], &take.meta, id, &pose) >= 0);
        uint8_t on = ref.frames[f].body_count ? ref.frames[f].bodies[0].contact : 0;
        rf_rig_fk(rig, &pose, wp, NULL);
        for (int k = 0; k < 2; k++) {
            uint8_t bit = k ? RF_CONTACT_RIGHT : RF_CONTACT_LEFT;
            rf_vec3 toe = wp[joint_bone(rig, k ? RF_KJ_FOOT_RIGHT : RF_KJ_FOOT_LEFT)];
            int kb = joint_bone(rig, k ? RF_KJ_KNEE_RIGHT : RF_KJ_KNEE_LEFT);
            if (on & bit)
                knee = fmax(knee, rf_vec3_distance(wp[kb], free_wp[kb]));
            if ((on & bit) && (prev_on & bit)) {
                travel += rf_vec3_distance(horizontal(floor, toe), horizontal(floor, prev[k]));
                time_s += (double)(take.frames[f].t_us - prev_t) * 1e-6;
            }
            if (on & bit)
                pen = fmax(pen, -1000.0 * plane_h(floor, toe));
            prev[k] = toe;
        }
        prev_on = on;
        prev_t = take.frames[f].t_us;
    }
    double skate = time_s > 0 ? 100 * travel / time_s : 0;
    printf("  live %-21s %s: toe skate %.2f cm/s over %.1f foot-seconds, penetration %.1f mm, "
           "knee moved by the lock up to %.1f cm\n",
           name, lock ? "locked" : "free  ", skate, time_s, pen, 100 * knee);
    CHECK(time_s > 1.0);
    if (lock) {
        CHECK(skate <= 1.0);
        CHECK(pen <= 5.0);
        /* A lock placed before the live rig's legs were measured bent a
         * straight knee 7.5 cm forward on Ges02 (keep_bend). */
        CHECK(knee <= 0.04);
    }
    rf_footlock_live_free(fl);
    rf_solve_live_free(ls);
    rf_take_dispose(&take);
    rf_take_dispose(&ref);
    if (out)
        *out = skate;
}

static void test_live(void)
{
    char path[512];
    static const char *const fixtures[] = {"Ges01_wavehand.csv", "Ges06_chickenwing.csv"};
    for (size_t i = 0; i < 2; i++) {
        test_data_path(path, sizeof path, fixtures[i]);
        double free_skate = 0, held = 1e9;
        live_figures(path, fixtures[i], 0, &free_skate);
        live_figures(path, fixtures[i], 1, &held);
        CHECK(held < 0.5 * free_skate); /* the lock does the holding */
    }
    /* Every shared capture with feet in contact (standing, frontal). */
    static const char *const shared[] = {"Ges01_wavehand",  "Ges02_balancinghands",
                                         "Ges03_drawlines", "Ges04_comehere",
                                         "Ges05_demopoint", "Ges06_chickenwing"};
    for (size_t i = 0; i < sizeof shared / sizeof shared[0]; i++) {
        char rel[96];
        snprintf(rel, sizeof rel, "kinect2_csv/%s.csv", shared[i]);
        if (test_shared_path(path, sizeof path, rel))
            live_figures(path, shared[i], 1, NULL);
    }
}

int main(int argc, char **argv)
{
    if (argc == 4 && strcmp(argv[1], "--contact-take") == 0)
        return contact_take(argv[2], argv[3]);
    TEST_ARGS(argc, argv);
    RUN(test_ges01);
    RUN(test_shared);
    RUN(test_side_view);
    RUN(test_hysteresis);
    RUN(test_hidden_foot);
    RUN(test_hidden_stance);
    RUN(test_folded_legs);
    RUN(test_round_trip);
    RUN(test_live);
    return TEST_EXIT();
}
