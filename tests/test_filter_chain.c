/*
 * test_filter_chain.c - the filter chain: its syntax and the errors that list
 * the valid names, every stage over frames (dead band, Kalman, outliers, gap
 * bridging, face weights), bodies kept apart by tracking id, robustness to
 * bad input (a NaN mid-stream leaves later outputs finite and equal to a
 * run without it; zero quaternions; time running backwards), the offline
 * smoother, the jitter meter and reader-to-writer runs.
 */
#include "test.h"

#include <stdint.h>

#include "reflecta/error.h"
#include "reflecta/filter.h"

#define DEG (RF_PI / 180.0)

/* Rotation about +Z by deg degrees, and back. */
static rf_quat rz(double deg)
{
    return rf_quat_from_axis_angle(rf_vec3_make(0, 0, 1), (float)(deg * DEG));
}

static double rz_deg(rf_quat q)
{
    if (q.w < 0)
        q = rf_quat_negate(q);
    return 2.0 * atan2((double)q.z, (double)q.w) / DEG;
}

/* A deterministic normal variate (Box-Muller on a small LCG). */
static double gauss(uint64_t *s)
{
    double u[2];
    for (int i = 0; i < 2; i++) {
        *s = *s * 6364136223846793005ull + 1442695040888963407ull;
        u[i] = ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u[0])) * cos(2.0 * RF_PI * u[1]);
}

/* The dead band: a change d below the radius r moves by d^2 / r. */
static void test_deadband(void)
{
    rf_chain *c = NULL;
    rf_frame fr;
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    REQUIRE(rf_chain_parse(&c, "deadband:radius=0.01,rradius=10", &meta) == 0);
    const float in[4] = {0.0f, 0.004f, 0.05f, 0.0505f};
    /* 0; 0.004 -> 0.004 * 0.4 = 0.0016; 0.05 (far) -> 0.05; 0.0505 ->
     * 0.05 + 0.0005 * 0.05 = 0.050025 */
    const double want[4] = {0.0, 0.0016, 0.05, 0.050025};
    for (int i = 0; i < 4; i++) {
        rf_frame_clear(&fr);
        fr.t_us = i * 33333;
        fr.flags = RF_FRAME_BODY;
        rf_body *b = rf_frame_add_body(&fr, 1);
        b->joints[0].state = RF_TRACK_TRACKED;
        b->joints[0].pos = rf_vec3_make(in[i], 0, 0);
        b->joints[1].state = RF_TRACK_TRACKED;
        b->joints[1].rot = rz(i == 1 ? 4.0 : 0.0);
        b->joints[1].flags = RF_JOINT_HAS_ROT;
        REQUIRE(rf_chain_apply(c, &fr) == 0);
        CHECK_NEAR(fr.bodies[0].joints[0].pos.x, want[i], 1e-6);
        if (i == 1) /* 4 degrees of 10: 4 * 0.4 = 1.6 */
            CHECK_NEAR(rz_deg(fr.bodies[0].joints[1].rot), 1.6, 1e-3);
    }
    rf_chain_free(c);
    rf_frame_dispose(&fr);
}

/* The causal Kalman stage: no lag on a constant-velocity ramp, and the
 * noise reduction its steady state predicts on a still joint; it measures
 * the noise itself. */
static void test_kalman_stage(void)
{
    rf_chain *c = NULL;
    rf_frame fr;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    REQUIRE(rf_chain_parse(&c, "kalman:q=2,on=pos", NULL) == 0);
    uint64_t seed = 3;
    double e_in = 0, e_out = 0, ramp = 0;
    for (int i = 0; i < 300; i++) {
        rf_frame_clear(&fr);
        fr.t_us = i * 33333;
        fr.flags = RF_FRAME_BODY;
        rf_body *b = rf_frame_add_body(&fr, 1);
        double noise = 0.003 * gauss(&seed);
        b->joints[0].state = b->joints[1].state = RF_TRACK_TRACKED;
        b->joints[0].pos = rf_vec3_make((float)noise, 0, 0);
        b->joints[1].pos = rf_vec3_make((float)(0.5 * i / 30.0), 0, 0); /* 0.5 m/s */
        REQUIRE(rf_chain_apply(c, &fr) == 0);
        if (i >= 100) {
            e_in += noise * noise;
            e_out += pow(fr.bodies[0].joints[0].pos.x, 2);
            ramp += fabs(fr.bodies[0].joints[1].pos.x - 0.5 * i / 30.0);
        }
    }
    /* The still joint: the steady-state filter at q 2, r (3 mm)^2 passes
     * 0.54 of the noise variance (worked out from the Riccati recursion);
     * the stage measures r itself, so allow some slack. */
    CHECK(e_out > 0.40 * e_in);
    CHECK(e_out < 0.68 * e_in);
    if (!(e_out > 0.40 * e_in && e_out < 0.68 * e_in))
        fprintf(stderr, "kalman stage: noise variance ratio %.3f\n", e_out / e_in);
    CHECK(ramp / 200.0 < 1e-4); /* the ramp: followed without lag */
    rf_chain_free(c);
    rf_frame_dispose(&fr);
}

/* ==== the chain ==== */

/* A frame with one body of the 25 Kinect joints, all Tracked. */
static void frame_body(rf_frame *fr, int64_t t, uint64_t id, float x)
{
    rf_frame_clear(fr);
    fr->t_us = t;
    fr->flags = RF_FRAME_BODY;
    rf_body *b = rf_frame_add_body(fr, id);
    for (int j = 0; j < RF_KJ_COUNT; j++) {
        b->joints[j].pos = rf_vec3_make(x + 0.01f * (float)j, 1.0f, 2.0f);
        b->joints[j].state = RF_TRACK_TRACKED;
        if (!rf_kinect_joint_is_leaf(j)) {
            b->joints[j].rot = rz(10.0 * x);
            b->joints[j].flags = RF_JOINT_HAS_ROT;
        }
    }
}

static int parse_fails_with(const char *spec, const char *a, const char *b)
{
    rf_chain *c = NULL;
    int err = rf_chain_parse(&c, spec, NULL);
    const char *msg = rf_error_last()->message;
    int ok = err == RF_EINVAL && c == NULL && strstr(msg, a) && (!b || strstr(msg, b));
    if (!ok)
        fprintf(stderr, "spec \"%s\": err %d, message: %s\n", spec, err, msg);
    rf_chain_free(c);
    return ok;
}

static int canonical_is(const char *spec, const char *want)
{
    rf_chain *c = NULL;
    if (rf_chain_parse(&c, spec, NULL) < 0) {
        fprintf(stderr, "spec \"%s\": %s\n", spec, rf_error_last()->message);
        return 0;
    }
    int ok = strcmp(rf_chain_spec(c), want) == 0;
    if (!ok)
        fprintf(stderr, "spec \"%s\" -> \"%s\", expected \"%s\"\n", spec, rf_chain_spec(c), want);
    rf_chain_free(c);
    return ok;
}

/* The canonical form of a long chain is whole and reads back as itself
 * (fuzz_filter found a 16-stage chain whose form was cut at 1023 characters). */
static int round_trips(const char *spec)
{
    rf_chain *c = NULL, *again = NULL;
    if (rf_chain_parse(&c, spec, NULL) < 0) {
        fprintf(stderr, "spec \"%s\": %s\n", spec, rf_error_last()->message);
        return 0;
    }
    int ok = rf_chain_parse(&again, rf_chain_spec(c), NULL) == 0 &&
             strcmp(rf_chain_spec(again), rf_chain_spec(c)) == 0;
    if (!ok)
        fprintf(stderr, "spec \"%s\": canonical \"%s\" does not read back\n", spec,
                rf_chain_spec(c));
    rf_chain_free(again);
    rf_chain_free(c);
    return ok;
}

static void test_chain_long(void)
{
    CHECK(round_trips("oneeuro:91;desp;live;outlier;live;average;kalman"));
    char spec[1024] = "";
    for (int i = 0; i < 16; i++)
        strcat(spec, i ? ";kalman" : "kalman");
    CHECK(round_trips(spec));
    strcat(spec, ";kalman");
    CHECK(parse_fails_with(spec, "more than 16 stages", NULL));
}

static void test_chain_syntax(void)
{
    CHECK(
        canonical_is("desp:alpha=0.33,predict=1", "desp:alpha=0.33,predict=1,on=pos,inferred=0.5"));
    CHECK(canonical_is("average:8", "average:size=8,on=pos+rot,inferred=0.5"));
    CHECK(canonical_is(" average : 4 , on = rot ", "average:size=4,on=rot,inferred=0.5"));
    CHECK(canonical_is("qdesp:preset=high", "qdesp:smoothing=0.7,correction=0.3,prediction=1,"
                                            "jitter=1,maxdev=1,trend=original,on=rot,"
                                            "inferred=0.5"));
    /* A preset is applied first wherever it stands; explicit values win. */
    CHECK(canonical_is("qdesp:jitter=2,preset=low", "qdesp:smoothing=0.5,correction=0.5,"
                                                    "prediction=0.5,jitter=2,maxdev=0.04,"
                                                    "trend=original,on=rot,inferred=0.5"));
    CHECK(canonical_is("holt:preset=v2", "holt:smoothing=0.25,correction=0.25,prediction=0.25,"
                                         "jitter=0.03,maxdev=0.05,fast=0,on=pos,inferred=0.5"));
    CHECK(canonical_is("oneeuro:mincutoff=1,beta=0.5", "oneeuro:mincutoff=1,beta=0.5,dcutoff=1,"
                                                       "rmincutoff=1,rbeta=0,comp=0,on=pos+rot,"
                                                       "inferred=0.5"));
    CHECK(canonical_is("offline", "offline:noise=auto,rnoise=auto,smooth=1,outliers=4,"
                                  "jump=0.05,gap=30,on=pos+rot"));
    CHECK(canonical_is("kalman:q=50,noise=2,on=pos", "kalman:q=50,beta=0,noise=2,rq=2000,rbeta=0,"
                                                     "rnoise=auto,predict=0,on=pos,inferred=0.5"));
    CHECK(canonical_is("deadband:0.02", "deadband:radius=0.02,k=0,rradius=1,on=pos+rot"));
    CHECK(canonical_is("none", "none"));
    CHECK(canonical_is("", "none"));
    CHECK(canonical_is("outlier;fill:max=5;desp", "outlier:accel=200,margin=0.04,bone=0.3,"
                                                  "rjump=0,hold=3;fill:max=5,on=pos+rot;"
                                                  "desp:alpha=0.33,predict=0,on=pos,inferred=0.5"));
    CHECK(canonical_is("none;average:2;", "average:size=2,on=pos+rot,inferred=0.5"));

    rf_chain *c = NULL, *d = NULL;
    REQUIRE(rf_chain_parse(&c, "live", NULL) == 0);
    REQUIRE(rf_chain_parse(&d, RF_FILTER_DEFAULT_LIVE, NULL) == 0);
    CHECK(strcmp(rf_chain_spec(c), rf_chain_spec(d)) == 0);
    CHECK(!rf_chain_needs_take(c));
    rf_chain_free(c);
    rf_chain_free(d);
    REQUIRE(rf_chain_parse(&c, "outlier;offline", NULL) == 0);
    CHECK(rf_chain_needs_take(c));
    CHECK(rf_chain_stage_count(c) == 2);
    rf_chain_free(c);

    /* Errors name the culprit and list the valid choices. */
    CHECK(parse_fails_with("blur", "unknown filter 'blur'",
                           "none, live, average, desp, qdesp, holt, oneeuro, kalman, deadband, "
                           "outlier, fill, offline"));
    CHECK(parse_fails_with("average;blur:3", "column 9", "unknown filter 'blur'"));
    CHECK(parse_fails_with("desp:beta=1", "filter 'desp' has no parameter 'beta'",
                           "valid: alpha, predict, on, inferred"));
    CHECK(parse_fails_with("desp:alpha=1", "alpha=1 is out of range", NULL));
    CHECK(parse_fails_with("desp:alpha=abc", "'abc' is not a number", NULL));
    /* Values that round onto an open end as 32-bit floats (fuzz_filter found
     * 1e-300: accepted, then its canonical form "q=0" was refused). */
    CHECK(parse_fails_with("kalman:q=1e-300", "q=1e-300 is out of range", "32-bit float"));
    CHECK(parse_fails_with("desp:alpha=0.999999999", "out of range", "32-bit float"));
    CHECK(parse_fails_with("average:0", "size=0 is out of range", "1..32"));
    CHECK(parse_fails_with("average:8,9", "only the first value", NULL));
    CHECK(parse_fails_with("average:2.5", "out of range", NULL));
    CHECK(parse_fails_with("qdesp:preset=ultra", "unknown qdesp preset 'ultra'",
                           "low, medium, high"));
    CHECK(parse_fails_with("holt:preset=x", "unknown holt preset 'x'", "sdk18, v2"));
    CHECK(parse_fails_with("holt:on=rot", "holt cannot filter 'rot'", NULL));
    CHECK(parse_fails_with("desp:alpha=", "needs a value", NULL));
    CHECK(parse_fails_with("none:3", "'none' takes no parameters", NULL));
    CHECK(parse_fails_with("oneeuro:on=elbow", "on=elbow", NULL));
    CHECK(parse_fails_with("desp:alpha=nan", "not a number", NULL));

    const rf_filter_info *info;
    size_t n = rf_filter_list(&info);
    CHECK(n == 10);
    for (size_t i = 0; i < n; i++) {
        CHECK(info[i].name);
        CHECK(info[i].summary);
        CHECK(info[i].param_count > 0);
        for (size_t k = 0; k < info[i].param_count; k++) {
            CHECK(info[i].params[k].name);
            CHECK(info[i].params[k].defval);
            CHECK(info[i].params[k].help);
        }
    }
}

/* The chain applies its primitive per joint, and keeps bodies apart. */
static void test_chain_matches_primitive(void)
{
    rf_chain *c = NULL;
    rf_frame fr;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    REQUIRE(rf_chain_parse(&c, "desp:alpha=0.5,predict=1", NULL) == 0);
    rf_desp ref[2];
    rf_desp_init(&ref[0], 0.5f, 1.0f);
    rf_desp_init(&ref[1], 0.5f, 1.0f);
    for (int i = 0; i < 20; i++) {
        /* Two bodies that swap places in the body array every frame. */
        rf_frame_clear(&fr);
        fr.t_us = i * 33333;
        fr.flags = RF_FRAME_BODY;
        for (int k = 0; k < 2; k++) {
            uint64_t id = (uint64_t)((i + k) % 2 ? 7 : 9);
            rf_body *b = rf_frame_add_body(&fr, id);
            for (int j = 0; j < RF_KJ_COUNT; j++) {
                b->joints[j].state = RF_TRACK_TRACKED;
                b->joints[j].pos = rf_vec3_make(id == 7 ? (float)i : -(float)(i * i), 0, 0);
            }
        }
        REQUIRE(rf_chain_apply(c, &fr) == 0);
        for (int k = 0; k < 2; k++) {
            rf_body *b = &fr.bodies[k];
            int r = b->id == 7 ? 0 : 1;
            float want = rf_desp_float(&ref[r], r == 0 ? (float)i : -(float)(i * i));
            CHECK_NEAR(b->joints[5].pos.x, want, 1e-4);
        }
    }
    rf_chain_free(c);
    rf_frame_dispose(&fr);
}

/* NaN, Inf and zero quaternions mid-stream never poison a filter: later
 * outputs are finite and equal a run without the bad sample. */
static void test_nan_robust(void)
{
    static const char *specs[] = {"average:4",
                                  "kalman:q=100",
                                  "deadband:radius=0.01,k=4",
                                  "oneeuro:beta=1,comp=1",
                                  "desp:alpha=0.33,predict=1",
                                  "qdesp:preset=high",
                                  "qdesp:preset=low,trend=forward",
                                  "holt:preset=sdk18",
                                  "oneeuro:mincutoff=1,beta=0.5",
                                  "outlier;fill",
                                  "live",
                                  "outlier;fill;holt;desp;average;qdesp;oneeuro"};
    rf_frame fr, clean;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    REQUIRE(rf_frame_init(&clean, RF_KJ_COUNT) == 0);
    for (size_t s = 0; s < sizeof specs / sizeof specs[0]; s++) {
        rf_chain *c = NULL, *r = NULL;
        REQUIRE(rf_chain_parse(&c, specs[s], NULL) == 0);
        REQUIRE(rf_chain_parse(&r, specs[s], NULL) == 0);
        int finite = 1, same = 1;
        for (int i = 0; i < 60; i++) {
            float x = 0.02f * (float)i;
            frame_body(&fr, i * 33333, 1, x);
            frame_body(&clean, i * 33333, 1, x);
            if (i == 20) {
                fr.bodies[0].joints[4].pos.x = NAN;
                fr.bodies[0].joints[4].rot = rf_quat_make(0, 0, 0, 0);
                fr.bodies[0].joints[5].pos.y = INFINITY;
                fr.bodies[0].joints[5].rot.w = NAN;
                fr.bodies[0].joints[6].state = 9;
            }
            REQUIRE(rf_chain_apply(c, &fr) == 0);
            if (i != 20)
                REQUIRE(rf_chain_apply(r, &clean) == 0);
            for (int j = 0; j < RF_KJ_COUNT; j++) {
                const rf_joint *jt = &fr.bodies[0].joints[j];
                finite = finite && rf_vec3_is_finite(jt->pos) && rf_quat_is_finite(jt->rot);
                /* Joints 4..6 skipped frame 20, as the clean run did; without
                 * a fill stage (which bridges them) they must match it. */
                if (i > 20 && j >= 4 && j <= 6 && !strstr(specs[s], "fill") &&
                    !strstr(specs[s], "live")) {
                    const rf_joint *cj = &clean.bodies[0].joints[j];
                    same = same && rf_vec3_distance(jt->pos, cj->pos) < 1e-5f;
                    if (j < 6)
                        same = same && rf_quat_angle_between(jt->rot, cj->rot) < 1e-4f;
                }
            }
        }
        rf_chain_stats st;
        rf_chain_stats_get(c, &st);
        CHECK(finite);
        CHECK(same);
        CHECK(st.bad_values >= 4);
        if (!finite || !same)
            fprintf(stderr, "  in chain %s\n", specs[s]);
        rf_chain_free(c);
        rf_chain_free(r);
    }
    rf_frame_dispose(&fr);
    rf_frame_dispose(&clean);
}

static void test_time_repair(void)
{
    rf_chain *c = NULL;
    rf_frame fr;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    REQUIRE(rf_chain_parse(&c, "oneeuro:beta=1", NULL) == 0);
    const int64_t t[6] = {0, 33333, 33333, 20000, 100000, 133333};
    int64_t last = -1;
    int ordered = 1, finite = 1;
    for (int i = 0; i < 6; i++) {
        frame_body(&fr, t[i], 1, 0.1f * (float)i);
        REQUIRE(rf_chain_apply(c, &fr) == 0);
        ordered = ordered && fr.t_us > last;
        last = fr.t_us;
        finite = finite && rf_vec3_is_finite(fr.bodies[0].joints[0].pos);
    }
    rf_chain_stats st;
    rf_chain_stats_get(c, &st);
    CHECK(ordered);
    CHECK(finite);
    CHECK(st.time_repairs == 2);
    CHECK(st.frames == 6);
    rf_chain_free(c);
    rf_frame_dispose(&fr);
}

static void test_fill_and_outlier(void)
{
    rf_chain *c = NULL;
    rf_frame fr;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    REQUIRE(rf_chain_parse(&c, "outlier;fill:max=3", NULL) == 0);
    int spike_ok = 0, filled = 0, unfilled = 0, rot_held = 0, back = 0;
    for (int i = 0; i < 40; i++) {
        frame_body(&fr, i * 33333, 1, 0.01f * (float)i);
        if (i == 10) {
            fr.bodies[0].joints[7].pos.y += 0.5f; /* a glitch on HandLeft */
            fr.bodies[0].joints[7].rot = rz(60.0);
        }
        if (i >= 28 && i < 34)
            fr.bodies[0].joints[3].pos.y += 0.5f; /* a long glitch on Head: 6 frames */
        if (i >= 20 && i < 25)
            fr.bodies[0].joints[11].state = RF_TRACK_NOT_TRACKED; /* 5 frames lost */
        REQUIRE(rf_chain_apply(c, &fr) == 0);
        const rf_joint *h = &fr.bodies[0].joints[7];
        if (i == 10) {
            spike_ok = fabsf(h->pos.y - 1.0f) < 0.01f && (h->flags & RF_JOINT_FILLED) &&
                       h->state == RF_TRACK_INFERRED;
            rot_held = fabs(rz_deg(h->rot) - 10.0 * 0.09) < 0.01;
        }
        /* Three frames rejected, the fourth taken as real; the return to
         * where it was is taken at once (the glitch has ended). */
        if (i == 34)
            back = !(fr.bodies[0].joints[3].flags & RF_JOINT_FILLED) &&
                   fabsf(fr.bodies[0].joints[3].pos.y - 1.0f) < 1e-4f;
        const rf_joint *r = &fr.bodies[0].joints[11];
        if (i >= 20 && i < 23)
            filled += (r->flags & RF_JOINT_FILLED) && r->state == RF_TRACK_INFERRED &&
                      fabsf(r->pos.x - (0.2f + 0.11f)) < 0.02f;
        if (i >= 23 && i < 25)
            unfilled += r->state == RF_TRACK_NOT_TRACKED && !(r->flags & RF_JOINT_FILLED);
    }
    rf_chain_stats st;
    rf_chain_stats_get(c, &st);
    CHECK(spike_ok);
    CHECK(rot_held);
    CHECK(back);
    CHECK(filled == 3);
    CHECK(unfilled == 2);
    CHECK(st.outliers == 4);
    CHECK(st.filled == 3);
    rf_chain_free(c);
    rf_frame_dispose(&fr);
}

static void test_offline(void)
{
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    meta.nominal_fps = 30.0f;
    rf_take take;
    rf_frame fr;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    rf_take_init(&take, &meta);
    uint64_t seed = 42;
    const int n = 300;
    for (int i = 0; i < n; i++) {
        double t = i / 30.0;
        frame_body(&fr, (int64_t)(t * 1e6), 3, 0.0f);
        for (int j = 0; j < RF_KJ_COUNT; j++) {
            rf_joint *jt = &fr.bodies[0].joints[j];
            jt->pos.x = (float)(0.3 * sin(2 * RF_PI * 0.5 * t + j) + 0.004 * gauss(&seed));
            if (jt->flags & RF_JOINT_HAS_ROT)
                jt->rot = rz(30.0 * sin(2 * RF_PI * 0.5 * t + j) + 2.0 * gauss(&seed));
        }
        if (i == 100)
            fr.bodies[0].joints[3].pos.x += 0.3f;
        if (i >= 150 && i < 155)
            fr.bodies[0].joints[4].state = RF_TRACK_NOT_TRACKED;
        if (i == 200)
            fr.bodies[0].joints[5].pos.x = NAN;
        REQUIRE(rf_take_append(&take, &fr) == 0);
    }
    rf_chain *c = NULL;
    REQUIRE(rf_chain_parse(&c, "offline", &meta) == 0);
    CHECK(rf_chain_apply(c, &fr) == RF_EUNSUP);
    REQUIRE(rf_chain_apply_take(c, &take) == 0);
    double se = 0, se_rot = 0, lagged = 0;
    size_t m = 0, mr = 0;
    int finite = 1;
    for (int i = 5; i < n - 5; i++) {
        double t = i / 30.0;
        for (int j = 0; j < RF_KJ_COUNT; j++) {
            const rf_joint *jt = &take.frames[i].bodies[0].joints[j];
            double truth = 0.3 * sin(2 * RF_PI * 0.5 * t + j);
            double later = 0.3 * sin(2 * RF_PI * 0.5 * (t - 1.0 / 30.0) + j);
            finite = finite && rf_vec3_is_finite(jt->pos);
            se += (jt->pos.x - truth) * (jt->pos.x - truth);
            lagged += (jt->pos.x - later) * (jt->pos.x - later);
            m++;
            if (jt->flags & RF_JOINT_HAS_ROT) {
                double e = rz_deg(jt->rot) - 30.0 * sin(2 * RF_PI * 0.5 * t + j);
                se_rot += e * e;
                mr++;
            }
        }
    }
    double rmse = sqrt(se / (double)m), rmse_rot = sqrt(se_rot / (double)mr);
    CHECK(finite);
    CHECK(rmse < 0.0025);                         /* the noise was 4 mm */
    CHECK(rmse < 0.5 * sqrt(lagged / (double)m)); /* no lag: a frame's shift is worse */
    CHECK(rmse_rot < 1.2);                        /* the noise was 2 degrees */
    const rf_joint *g = &take.frames[152].bodies[0].joints[4];
    CHECK((g->flags & RF_JOINT_FILLED));
    CHECK(g->state == RF_TRACK_INFERRED);
    CHECK(fabs(take.frames[100].bodies[0].joints[3].pos.x -
               0.3 * sin(2 * RF_PI * 0.5 * 100 / 30.0 + 3)) < 0.01);
    rf_chain_stats st;
    rf_chain_stats_get(c, &st);
    CHECK(st.outliers >= 1);
    CHECK(st.filled >= 5);
    CHECK(st.bad_values == 1);
    CHECK(st.frames == (uint64_t)n);
    if (getenv("RF_TEST_VERBOSE") || rmse >= 0.0025 || rmse_rot >= 1.2)
        fprintf(stderr, "offline rmse %.5f m (lagged %.5f), %.3f deg; outliers %llu filled %llu\n",
                rmse, sqrt(lagged / (double)m), rmse_rot, (unsigned long long)st.outliers,
                (unsigned long long)st.filled);
    rf_chain_free(c);
    rf_take_dispose(&take);
    rf_frame_dispose(&fr);
}

static void test_face_weights(void)
{
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_KINECT17);
    rf_chain *c = NULL;
    rf_frame fr;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    REQUIRE(rf_chain_parse(&c, "average:2,on=face", &meta) == 0);
    const float w[3] = {0.2f, 0.4f, NAN};
    const double want[3] = {0.2, 0.3, 0.3};
    for (int i = 0; i < 3; i++) {
        rf_frame_clear(&fr);
        fr.t_us = i * 33333;
        fr.flags = RF_FRAME_FACE;
        fr.face.t_us = fr.t_us;
        fr.face.weights[0] = w[i];
        REQUIRE(rf_chain_apply(c, &fr) == 0);
        CHECK_NEAR(fr.face.weights[0], want[i], 1e-6);
    }
    rf_chain_free(c);
    rf_frame_dispose(&fr);
}

static void test_jitter_meter(void)
{
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    rf_jitter *jm = NULL;
    rf_frame fr;
    REQUIRE(rf_frame_init(&fr, RF_KJ_COUNT) == 0);
    REQUIRE(rf_jitter_create(&jm, &meta, 0.0f) == 0);
    uint64_t seed = 7;
    for (int i = 0; i < 400; i++) {
        frame_body(&fr, i * 33333, 1, 0.0f);
        for (int j = 0; j < RF_KJ_COUNT; j++) {
            rf_joint *jt = &fr.bodies[0].joints[j];
            jt->pos.x += (float)(0.002 * gauss(&seed));
            if (j >= 20)
                jt->pos.y += (float)(0.5 * sin(i / 5.0)); /* moving: not still */
        }
        rf_jitter_add(jm, &fr);
    }
    rf_jitter_result r;
    rf_jitter_result_get(jm, &r);
    /* White noise s on one axis: E|d2| = s sqrt(6) sqrt(2/pi) = 3.909 mm. */
    CHECK_NEAR(r.still_mm, 3.909, 0.3);
    CHECK(r.all_mm > r.still_mm);
    CHECK(r.still_triples > 0);
    CHECK(r.still_triples < r.all_triples);
    rf_jitter_free(jm);
    rf_frame_dispose(&fr);
}

static int count_each(void *user, rf_frame *frame)
{
    (void)frame;
    (*(uint64_t *)user)++;
    return 0;
}

/* rf_chain_run: the fixture capture through a live and an offline chain
 * into a CSV, read back: every frame there, finite, filtered. */
static void test_chain_run(void)
{
    char in[1024], out[1024];
    test_data_path(in, sizeof in, "Ges01_wavehand.csv");
    static const char *specs[] = {"live", "offline", "none"};
    for (int s = 0; s < 3; s++) {
        rf_reader *r = NULL;
        rf_writer *w = NULL;
        rf_chain *c = NULL;
        uint64_t frames = 0, each = 0;
        REQUIRE(rf_reader_open(&r, in, RF_FMT_UNKNOWN) == 0);
        const rf_take_meta *meta = rf_reader_meta(r);
        REQUIRE(rf_chain_parse(&c, specs[s], meta) == 0);
        test_tmp_path(out, sizeof out, "filter_run.csv");
        REQUIRE(rf_writer_open(&w, out, RF_FMT_UNKNOWN, meta, NULL) == 0);
        CHECK(rf_chain_run(c, r, w, count_each, NULL, &each, &frames) == 0);
        CHECK(rf_writer_close(w) == 0);
        CHECK(frames == 154);
        CHECK(each == 154);
        rf_take a, b;
        REQUIRE(rf_take_read_file(&a, in, RF_FMT_UNKNOWN) == 0);
        REQUIRE(rf_take_read_file(&b, out, RF_FMT_UNKNOWN) == 0);
        CHECK(b.count == a.count);
        double diff = 0;
        int finite = 1;
        for (size_t i = 0; i < a.count && i < b.count; i++)
            for (int j = 0; j < RF_KJ_COUNT; j++) {
                rf_vec3 p = b.frames[i].bodies[0].joints[j].pos;
                finite = finite && rf_vec3_is_finite(p);
                diff += rf_vec3_distance(p, a.frames[i].bodies[0].joints[j].pos);
            }
        CHECK(finite);
        /* Filtered chains change the data (by millimetres), "none" keeps it. */
        if (s < 2)
            CHECK(diff / (double)(a.count * RF_KJ_COUNT) > 1e-4);
        else
            CHECK(diff / (double)(a.count * RF_KJ_COUNT) < 1e-5);
        rf_take_dispose(&a);
        rf_take_dispose(&b);
        rf_chain_free(c);
        rf_reader_free(r);
    }
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_deadband);
    RUN(test_kalman_stage);
    RUN(test_chain_syntax);
    RUN(test_chain_long);
    RUN(test_chain_matches_primitive);
    RUN(test_nan_robust);
    RUN(test_time_repair);
    RUN(test_fill_and_outlier);
    RUN(test_offline);
    RUN(test_face_weights);
    RUN(test_jitter_meter);
    RUN(test_chain_run);
    return TEST_EXIT();
}
