/*
 * test_facemap.c - the face mapping tables, row by row, and the
 * frame-level mapper; a legacy .mocap with face frames mapped to ARKit and
 * Mixamo weights.
 *
 * The expected mappings are restated here as a specification (from
 * REFERENCE 1.4 for Mixamo, from the issue for ARKit and VRM) and checked
 * against the tables both ways, then every row is driven on its own and
 * the whole output compared with an evaluator of the specification.
 */
#include "test.h"
#include <math.h>

#include <stdint.h>

#include "reflecta/error.h"
#include "reflecta/face.h"
#include "reflecta/format.h"

/* ---- the specification ---- */

static const char *const unit_names[17] = {"JawOpen",
                                           "LipPucker",
                                           "JawSlideRight",
                                           "LipStretcherRight",
                                           "LipStretcherLeft",
                                           "LipCornerPullerLeft",
                                           "LipCornerPullerRight",
                                           "LipCornerDepressorLeft",
                                           "LipCornerDepressorRight",
                                           "LeftcheekPuff",
                                           "RightcheekPuff",
                                           "LefteyeClosed",
                                           "RighteyeClosed",
                                           "RighteyebrowLowerer",
                                           "LefteyebrowLowerer",
                                           "LowerlipDepressorLeft",
                                           "LowerlipDepressorRight"};
static const double ref_min[17] = {0, 0, -0.25, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -0.6, -0.6, 0, 0};
static const double ref_max[17] = {0.40, 0.80, 0.25, 0.80, 0.80, 0.95, 0.95, 0.75, 0.75,
                                   0.75, 0.75, 0.95, 0.95, 0.50, 0.50, 0.80, 0.80};

typedef struct {
    char kind; /* 'u' one unit, 'c' what two units share, 'x' one unit beyond the other */
    const char *unit, *unit2;
    char side; /* '*' whole, '+' x >= 0, '-' x < 0 (weight -w) */
    const char *target;
} spec_row;

static const spec_row mixamo_spec[] = {
    {'u', "JawOpen", NULL, '*', "Jaw_Down"},
    {'u', "LipCornerPullerLeft", NULL, '*', "Smile_Left"},
    {'u', "LipCornerPullerRight", NULL, '*', "Smile_Right"},
    {'u', "LipCornerDepressorLeft", NULL, '*', "Frown_Left"},
    {'u', "LipCornerDepressorRight", NULL, '*', "Frown_Right"},
    {'u', "LeftcheekPuff", NULL, '*', "CheekPuff_Left"},
    {'u', "RightcheekPuff", NULL, '*', "CheekPuff_Right"},
    {'u', "LefteyeClosed", NULL, '*', "Blink_Left"},
    {'u', "RighteyeClosed", NULL, '*', "Blink_Right"},
    {'u', "LowerlipDepressorLeft", NULL, '*', "LowerLipDown_Left"},
    {'u', "LowerlipDepressorRight", NULL, '*', "LowerLipDown_Right"},
    {'u', "JawSlideRight", NULL, '+', "Jaw_Right"},
    {'u', "JawSlideRight", NULL, '-', "Jaw_Left"},
    {'u', "RighteyebrowLowerer", NULL, '+', "BrowsDown_Right"},
    {'u', "RighteyebrowLowerer", NULL, '-', "BrowsUp_Right"},
    {'u', "LefteyebrowLowerer", NULL, '+', "BrowsDown_Left"},
    {'u', "LefteyebrowLowerer", NULL, '-', "BrowsUp_Left"},
};
static const char *const mixamo_unmapped[] = {"LipPucker", "LipStretcherRight", "LipStretcherLeft"};

static const spec_row arkit_spec[] = {
    {'u', "JawOpen", NULL, '*', "jawOpen"},
    {'u', "LipPucker", NULL, '*', "mouthPucker"},
    {'u', "JawSlideRight", NULL, '+', "jawRight"},
    {'u', "JawSlideRight", NULL, '-', "jawLeft"},
    {'u', "LipStretcherRight", NULL, '*', "mouthStretchRight"},
    {'u', "LipStretcherLeft", NULL, '*', "mouthStretchLeft"},
    {'u', "LipCornerPullerLeft", NULL, '*', "mouthSmileLeft"},
    {'u', "LipCornerPullerRight", NULL, '*', "mouthSmileRight"},
    {'u', "LipCornerDepressorLeft", NULL, '*', "mouthFrownLeft"},
    {'u', "LipCornerDepressorRight", NULL, '*', "mouthFrownRight"},
    {'u', "LeftcheekPuff", NULL, '*', "cheekPuff"},
    {'u', "RightcheekPuff", NULL, '*', "cheekPuff"},
    {'u', "LefteyeClosed", NULL, '*', "eyeBlinkLeft"},
    {'u', "RighteyeClosed", NULL, '*', "eyeBlinkRight"},
    {'u', "RighteyebrowLowerer", NULL, '+', "browDownRight"},
    {'u', "RighteyebrowLowerer", NULL, '-', "browOuterUpRight"},
    {'u', "RighteyebrowLowerer", NULL, '-', "browInnerUp"},
    {'u', "LefteyebrowLowerer", NULL, '+', "browDownLeft"},
    {'u', "LefteyebrowLowerer", NULL, '-', "browOuterUpLeft"},
    {'u', "LefteyebrowLowerer", NULL, '-', "browInnerUp"},
    {'u', "LowerlipDepressorLeft", NULL, '*', "mouthLowerDownLeft"},
    {'u', "LowerlipDepressorRight", NULL, '*', "mouthLowerDownRight"},
};

static const spec_row vrm_spec[] = {
    {'c', "LefteyeClosed", "RighteyeClosed", '*', "blink"},
    {'x', "LefteyeClosed", "RighteyeClosed", '*', "blinkLeft"},
    {'x', "RighteyeClosed", "LefteyeClosed", '*', "blinkRight"},
    {'u', "JawOpen", NULL, '*', "aa"},
    {'u', "LipPucker", NULL, '*', "ou"},
    {'c', "LipStretcherLeft", "LipStretcherRight", '*', "ih"},
    {'c', "LipCornerPullerLeft", "LipCornerPullerRight", '*', "happy"},
    {'c', "LipCornerDepressorLeft", "LipCornerDepressorRight", '*', "sad"},
    {'c', "RighteyebrowLowerer", "LefteyebrowLowerer", '+', "angry"},
    {'c', "RighteyebrowLowerer", "LefteyebrowLowerer", '-', "surprised"},
};
static const char *const vrm_unmapped[] = {"JawSlideRight", "LeftcheekPuff", "RightcheekPuff",
                                           "LowerlipDepressorLeft", "LowerlipDepressorRight"};

static int unit_index(const char *name)
{
    for (int u = 0; u < 17; u++)
        if (strcmp(unit_names[u], name) == 0)
            return u;
    return -1;
}

/* The shaped weight, from REFERENCE 1.4; fixed clamps x into the range. */
static double ref_shape(int u, double x, int fixed)
{
    if (fixed)
        x = fmin(fmax(x, ref_min[u]), ref_max[u]);
    if (x < 0 && ref_min[u] < 0)
        return -100.0 * pow(-x / -ref_min[u], 3.0);
    return 100.0 * pow(fabs(x) / ref_max[u], 3.0);
}

/* One spec row's value under units x; 0 when its side is unused. */
static int ref_part(int u, char side, const float *x, int fixed, double *v)
{
    double s = ref_shape(u, x[u], fixed);
    int pos = s > 0 || (s == 0 && x[u] >= 0);
    *v = side == '-' ? -s : s;
    return side == '*' || (side == '+' ? pos : !pos);
}

/* Evaluates the spec: out (n targets) holds the previous sample. */
static void ref_apply(const rf_face_map *map, const spec_row *spec, size_t n, const float *x,
                      int fixed, double *out)
{
    unsigned char written[64] = {0};
    if (fixed)
        for (size_t t = 0; t < map->target_count; t++)
            out[t] = 0;
    for (size_t i = 0; i < n; i++) {
        const spec_row *r = &spec[i];
        int t = rf_face_map_target_index(map, r->target);
        int u = unit_index(r->unit), u2 = r->unit2 ? unit_index(r->unit2) : -1;
        double a, b = 0, v;
        int used = ref_part(u, r->side, x, fixed, &a), used2 = 1;
        if (u2 >= 0)
            used2 = ref_part(u2, r->side, x, fixed, &b);
        if (r->kind == 'c') {
            used = used && used2;
            v = fmin(a, b);
        } else if (r->kind == 'x') {
            v = used2 ? a - fmin(a, b) : a;
        } else {
            v = a;
        }
        if (!used) {
            if (!fixed)
                continue;
            v = 0;
        }
        if (fixed)
            v = fmin(fmax(v, 0.0), 100.0);
        if (!written[t] || v > out[t])
            out[t] = v;
        written[t] = 1;
    }
}

/* ---- the tables against the spec ---- */

static int row_matches(const rf_face_map *map, const rf_face_map_row *row, const spec_row *s)
{
    char kind = row->kind == RF_FACE_ROW_COMMON ? 'c' : row->kind == RF_FACE_ROW_EXCESS ? 'x' : 'u';
    char side = row->part == RF_FACE_PART_POS ? '+' : row->part == RF_FACE_PART_NEG ? '-' : '*';
    return kind == s->kind && side == s->side && row->unit == unit_index(s->unit) &&
           row->unit2 == (s->unit2 ? unit_index(s->unit2) : -1) &&
           strcmp(map->targets[row->target], s->target) == 0;
}

static void check_table(const char *name, const spec_row *spec, size_t n,
                        const char *const *unmapped, size_t n_unmapped)
{
    const rf_face_map *map = rf_face_map_find(name);
    REQUIRE(map != NULL);
    size_t mapped = 0, none = 0;
    for (size_t r = 0; r < map->row_count; r++) {
        const rf_face_map_row *row = &map->rows[r];
        CHECK(row->note != NULL); /* every row says why */
        if (row->note)
            CHECK(row->note[0] != '\0');
        if (row->kind == RF_FACE_ROW_NONE) {
            int found = 0;
            for (size_t i = 0; i < n_unmapped; i++)
                found |= row->unit == unit_index(unmapped[i]);
            CHECK(found);
            none++;
            continue;
        }
        CHECK(row->gain == 1.0f);
        REQUIRE(row->target >= 0);
        REQUIRE((size_t)row->target < map->target_count);
        int found = 0;
        for (size_t i = 0; i < n; i++)
            found += row_matches(map, row, &spec[i]);
        if (found != 1)
            fprintf(stderr, "%s row %zu (%s -> %s) not in the spec\n", name, r,
                    unit_names[row->unit], map->targets[row->target]);
        CHECK(found == 1);
        mapped++;
    }
    CHECK(mapped == n);
    CHECK(none == n_unmapped);
    for (size_t i = 0; i < n; i++) {
        int found = 0;
        CHECK(rf_face_map_target_index(map, spec[i].target) >= 0);
        for (size_t r = 0; r < map->row_count; r++)
            found +=
                map->rows[r].kind != RF_FACE_ROW_NONE && row_matches(map, &map->rows[r], &spec[i]);
        if (found != 1)
            fprintf(stderr, "%s: spec row %s -> %s missing\n", name, spec[i].unit, spec[i].target);
        CHECK(found == 1);
    }
}

static void test_tables_match_spec(void)
{
    check_table("mixamo", mixamo_spec, sizeof mixamo_spec / sizeof *mixamo_spec, mixamo_unmapped,
                sizeof mixamo_unmapped / sizeof *mixamo_unmapped);
    check_table("arkit", arkit_spec, sizeof arkit_spec / sizeof *arkit_spec, NULL, 0);
    check_table("vrm", vrm_spec, sizeof vrm_spec / sizeof *vrm_spec, vrm_unmapped,
                sizeof vrm_unmapped / sizeof *vrm_unmapped);
}

/* Drives one spec row alone (its unit at half its side's range, shaped
 * 12.5; for an 'x' row the other unit at half and this one full) and
 * compares every target with the spec's evaluation and with the value the
 * row must give. */
static void drive_rows(const char *name, const spec_row *spec, size_t n)
{
    const rf_face_map *map = rf_face_map_find(name);
    rf_face_calib calib;
    rf_face_calib_init_original(&calib);
    REQUIRE(map != NULL);
    for (size_t i = 0; i < n; i++) {
        float x[17] = {0};
        float out[64];
        double want[64];
        int u = unit_index(spec[i].unit), u2 = spec[i].unit2 ? unit_index(spec[i].unit2) : -1;
        double half = spec[i].side == '-' ? 0.5 * ref_min[u] : 0.5 * ref_max[u];
        double expect = 12.5;
        x[u] = (float)half;
        if (spec[i].kind == 'c')
            x[u2] = (float)(spec[i].side == '-' ? 0.5 * ref_min[u2] : 0.5 * ref_max[u2]);
        if (spec[i].kind == 'x') {
            x[u] = (float)ref_max[u];
            x[u2] = (float)(0.5 * ref_max[u2]);
            expect = 87.5;
        }
        for (int fixed = 0; fixed <= 1; fixed++) {
            for (size_t t = 0; t < 64; t++) {
                out[t] = 0.0f;
                want[t] = 0.0;
            }
            CHECK(rf_face_map_apply(out, map, &calib, fixed ? RF_FACE_FIXED : RF_FACE_ORIGINAL,
                                    x) == 0);
            ref_apply(map, spec, n, x, fixed, want);
            int t = rf_face_map_target_index(map, spec[i].target);
            if (fabs(out[t] - expect) > 1e-3)
                fprintf(stderr, "%s row %s -> %s: %g, expected %g\n", name, spec[i].unit,
                        spec[i].target, (double)out[t], expect);
            CHECK_NEAR(out[t], expect, 1e-3);
            for (size_t k = 0; k < map->target_count; k++)
                CHECK_NEAR(out[k], want[k], 1e-3);
        }
    }
}

static void test_each_row(void)
{
    drive_rows("mixamo", mixamo_spec, sizeof mixamo_spec / sizeof *mixamo_spec);
    drive_rows("arkit", arkit_spec, sizeof arkit_spec / sizeof *arkit_spec);
    drive_rows("vrm", vrm_spec, sizeof vrm_spec / sizeof *vrm_spec);
}

static void test_unmapped_rows(void)
{
    const rf_face_map *map = rf_face_map_find("mixamo");
    rf_face_calib calib;
    rf_face_calib_init_original(&calib);
    for (size_t i = 0; i < sizeof mixamo_unmapped / sizeof *mixamo_unmapped; i++) {
        float x[17] = {0}, out[64] = {0};
        x[unit_index(mixamo_unmapped[i])] = 0.7f;
        rf_face_map_apply(out, map, &calib, RF_FACE_FIXED, x);
        for (size_t t = 0; t < map->target_count; t++)
            CHECK(out[t] == 0.0f);
    }
    map = rf_face_map_find("vrm");
    for (size_t i = 0; i < sizeof vrm_unmapped / sizeof *vrm_unmapped; i++) {
        float x[17] = {0}, out[64] = {0};
        x[unit_index(vrm_unmapped[i])] = -0.2f;
        rf_face_map_apply(out, map, &calib, RF_FACE_FIXED, x);
        x[unit_index(vrm_unmapped[i])] = 0.2f;
        rf_face_map_apply(out, map, &calib, RF_FACE_FIXED, x);
        for (size_t t = 0; t < map->target_count; t++)
            CHECK(out[t] == 0.0f);
    }
}

/* Random sequences through both behaviours, against the spec's evaluator
 * (state carried from sample to sample). */
static void test_sequences(void)
{
    static const struct {
        const char *name;
        const spec_row *spec;
        size_t n;
    } maps[] = {{"mixamo", mixamo_spec, sizeof mixamo_spec / sizeof *mixamo_spec},
                {"arkit", arkit_spec, sizeof arkit_spec / sizeof *arkit_spec},
                {"vrm", vrm_spec, sizeof vrm_spec / sizeof *vrm_spec}};
    rf_face_calib calib;
    rf_face_calib_init_original(&calib);
    uint32_t seed = 12345;
    for (size_t m = 0; m < 3; m++) {
        const rf_face_map *map = rf_face_map_find(maps[m].name);
        for (int fixed = 0; fixed <= 1; fixed++) {
            float out[64] = {0};
            double want[64] = {0};
            for (int step = 0; step < 200; step++) {
                float x[17];
                for (int u = 0; u < 17; u++) {
                    seed = seed * 1664525u + 1013904223u;
                    x[u] = (float)((seed >> 8) % 1700) / 1000.0f - 0.7f; /* -0.7 .. 1.0 */
                }
                rf_face_map_apply(out, map, &calib, fixed ? RF_FACE_FIXED : RF_FACE_ORIGINAL, x);
                ref_apply(map, maps[m].spec, maps[m].n, x, fixed, want);
                for (size_t t = 0; t < map->target_count; t++)
                    CHECK_NEAR(out[t], want[t], 1e-3 * fmax(1.0, fabs(want[t])));
                for (size_t t = 0; fixed && t < map->target_count; t++) {
                    CHECK(out[t] >= 0.0f);
                    CHECK(out[t] <= 100.0f);
                }
            }
        }
    }
}

/* The signed split by hand: the original keeps the unused shape. */
static void test_signed_split(void)
{
    const rf_face_map *mx = rf_face_map_find("mixamo");
    int right = rf_face_map_target_index(mx, "Jaw_Right");
    int left = rf_face_map_target_index(mx, "Jaw_Left");
    rf_face_calib calib;
    rf_face_calib_init_original(&calib);
    for (int fixed = 0; fixed <= 1; fixed++) {
        unsigned flags = fixed ? RF_FACE_FIXED : RF_FACE_ORIGINAL;
        float x[17] = {0}, out[64] = {0};
        x[RF_KF_JAW_SLIDE_RIGHT] = 0.125f;
        rf_face_map_apply(out, mx, &calib, flags, x);
        CHECK_NEAR(out[right], 12.5, 1e-3);
        CHECK(out[left] == 0.0f);
        x[RF_KF_JAW_SLIDE_RIGHT] = -0.25f;
        rf_face_map_apply(out, mx, &calib, flags, x);
        CHECK_NEAR(out[left], 100.0, 1e-3);
        CHECK_NEAR(out[right], fixed ? 0.0 : 12.5, 1e-3); /* the original's defect */
        x[RF_KF_JAW_SLIDE_RIGHT] = -0.5f;                 /* past the range */
        rf_face_map_apply(out, mx, &calib, flags, x);
        CHECK_NEAR(out[left], fixed ? 100.0 : 800.0, 1e-2);
        x[RF_KF_JAW_SLIDE_RIGHT] = 0.0f; /* rest: the positive side, 0 */
        rf_face_map_apply(out, mx, &calib, flags, x);
        CHECK(out[right] == 0.0f);
        CHECK_NEAR(out[left], fixed ? 0.0 : 800.0, 1e-2);
    }
    /* Flags one at a time. */
    float x[17] = {0}, out[64] = {0};
    x[RF_KF_JAW_SLIDE_RIGHT] = 0.5f;
    rf_face_map_apply(out, mx, &calib, RF_FACE_RESET_UNUSED, x);
    CHECK_NEAR(out[right], 800.0, 1e-2); /* not clamped */
    rf_face_map_apply(out, mx, &calib, RF_FACE_CLAMP, x);
    CHECK_NEAR(out[right], 100.0, 1e-3);
}

static void test_many_to_one_and_nan(void)
{
    const rf_face_map *ak = rf_face_map_find("arkit");
    rf_face_calib calib;
    rf_face_calib_init_original(&calib);
    float x[17] = {0}, out[64] = {0};
    x[RF_KF_LEFT_CHEEK_PUFF] = 0.375f;      /* 12.5 */
    x[RF_KF_RIGHT_CHEEK_PUFF] = 0.75f;      /* 100 */
    x[RF_KF_RIGHT_EYEBROW_LOWERER] = -0.3f; /* 12.5 up */
    x[RF_KF_LEFT_EYEBROW_LOWERER] = -0.6f;  /* 100 up */
    rf_face_map_apply(out, ak, &calib, RF_FACE_FIXED, x);
    CHECK_NEAR(out[rf_face_map_target_index(ak, "cheekPuff")], 100.0, 1e-3);
    CHECK_NEAR(out[rf_face_map_target_index(ak, "browInnerUp")], 100.0, 1e-3);
    CHECK_NEAR(out[rf_face_map_target_index(ak, "browOuterUpRight")], 12.5, 1e-3);
    CHECK_NEAR(out[rf_face_map_target_index(ak, "browOuterUpLeft")], 100.0, 1e-3);
    x[RF_KF_JAW_OPEN] = NAN;
    x[RF_KF_LIP_PUCKER] = INFINITY;
    CHECK(rf_face_map_apply(out, ak, &calib, RF_FACE_FIXED, x) == 2);
    CHECK(out[rf_face_map_target_index(ak, "jawOpen")] == 0.0f);
    CHECK(out[rf_face_map_target_index(ak, "mouthPucker")] == 0.0f);
    for (size_t t = 0; t < ak->target_count; t++)
        CHECK(isfinite(out[t]));
    /* VRM: the blinks add up to each eye. */
    const rf_face_map *vrm = rf_face_map_find("vrm");
    float y[17] = {0}, v[64] = {0};
    y[RF_KF_LEFT_EYE_CLOSED] = 0.95f;
    y[RF_KF_RIGHT_EYE_CLOSED] = 0.475f;
    rf_face_map_apply(v, vrm, &calib, RF_FACE_FIXED, y);
    CHECK_NEAR(v[rf_face_map_target_index(vrm, "blink")], 12.5, 1e-3);
    CHECK_NEAR(v[rf_face_map_target_index(vrm, "blinkLeft")], 87.5, 1e-3);
    CHECK_NEAR(v[rf_face_map_target_index(vrm, "blinkRight")], 0.0, 1e-3);
    /* The Kinect map passes the raw units. */
    const rf_face_map *kin = rf_face_map_find("kinect");
    float k[64] = {0};
    for (int u = 0; u < 17; u++)
        y[u] = (float)u * 0.1f - 0.8f;
    rf_face_map_apply(k, kin, &calib, RF_FACE_FIXED, y);
    CHECK(memcmp(k, y, sizeof y) == 0);
}

/* ---- names against the shared lists ---- */

/* Reads column col (0-based, tab-separated, after the index) of a names
 * file into names; returns the count, -1 when the file is absent. */
static int read_names(const char *file, int col, char names[][48], int max)
{
    char buf[1024];
    const char *path = test_shared_path(buf, sizeof buf, file);
    if (!path)
        return -1;
    FILE *fp = fopen(path, "r");
    if (!fp)
        return -1;
    char line[512];
    int n = 0;
    while (fgets(line, sizeof line, fp) && n < max) {
        if (line[0] == '#' || !strchr(line, '\t'))
            continue;
        char *f = strtok(line, "\t\r\n");
        for (int c = 0; f && c <= col; c++)
            f = strtok(NULL, "\t\r\n");
        if (f)
            snprintf(names[n++], 48, "%s", f);
    }
    fclose(fp);
    return n;
}

static void test_names_match_shared_lists(void)
{
    char names[64][48];
    const rf_face_map *mx = rf_face_map_find("mixamo"), *ak = rf_face_map_find("arkit"),
                      *kin = rf_face_map_find("kinect"), *vrm = rf_face_map_find("vrm");
    int n = read_names("names/mixamo_fuse_facial_blendshapes_50.txt", 0, names, 64);
    if (n < 0)
        TEST_SKIP("RF_SHARED_DATA names not found");
    CHECK(n == 50);
    CHECK(mx->target_count == 50);
    for (int i = 0; i < n && i < (int)mx->target_count; i++)
        CHECK(strcmp(names[i], mx->targets[i]) == 0);
    CHECK(mx->face_set == RF_FACE_CUSTOM);
    CHECK(mx->native_scale == 1.0f);

    n = read_names("names/arkit_52_blendshapes.txt", 0, names, 64);
    CHECK(n == 52);
    CHECK(ak->target_count == 52);
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    rf_take_meta_set_face(&meta, RF_FACE_ARKIT52);
    for (int i = 0; i < n && i < (int)ak->target_count; i++) {
        CHECK(strcmp(names[i], ak->targets[i]) == 0);
        CHECK(strcmp(meta.face_channel_names[i], ak->targets[i]) == 0);
    }
    CHECK(ak->face_set == RF_FACE_ARKIT52);
    CHECK(ak->native_scale == 0.01f);

    n = read_names("names/kinect2_face_shape_animations_17.txt", 0, names, 64);
    CHECK(n == 17);
    CHECK(kin->target_count == 17);
    for (int i = 0; i < n && i < 17; i++) {
        CHECK(strcmp(names[i], kin->targets[i]) == 0);
        CHECK(strcmp(names[i], rf_kinect_face_unit_name(i)) == 0);
        CHECK(strcmp(names[i], unit_names[i]) == 0);
    }
    /* VRM 1.0 expression presets. */
    static const char *const presets[18] = {
        "happy",      "angry",  "sad",      "relaxed",  "surprised", "aa",
        "ih",         "ou",     "ee",       "oh",       "blink",     "blinkLeft",
        "blinkRight", "lookUp", "lookDown", "lookLeft", "lookRight", "neutral"};
    CHECK(vrm->target_count == 18);
    for (size_t i = 0; i < 18 && i < vrm->target_count; i++)
        CHECK(strcmp(presets[i], vrm->targets[i]) == 0);
}

static void test_lookup(void)
{
    const rf_face_map *m = NULL;
    CHECK(rf_face_map_count() == 4);
    CHECK(strcmp(rf_face_map_at(0)->name, "mixamo") == 0);
    CHECK(rf_face_map_at(4) == NULL);
    CHECK(rf_face_map_lookup(&m, "arkit") == 0);
    CHECK(m == rf_face_map_find("arkit"));
    CHECK(rf_face_map_lookup(&m, "ARKit") == RF_ENOTFOUND);
    CHECK(strstr(rf_error_last()->message, "mixamo, arkit, vrm, kinect") != NULL);
    CHECK(rf_face_map_lookup(&m, NULL) == RF_ENOTFOUND);
    CHECK(rf_face_map_find("fuse") == NULL);
    CHECK(rf_face_map_target_index(rf_face_map_find("mixamo"), "JawForeward") == 17);
    CHECK(rf_face_map_target_index(rf_face_map_find("mixamo"), "JawForward") == -1);
}

/* ---- the frame-level mapper ---- */

static void test_mapper(void)
{
    rf_take_meta kin, meta;
    rf_frame f;
    rf_face_mapper *m = NULL;
    rf_take_meta_init_kinect(&kin);
    rf_take_meta_set_face(&kin, RF_FACE_KINECT17);
    REQUIRE(rf_frame_init(&f, kin.joint_count) == 0);

    /* Kinect -> ARKit: metadata and weights in ARKit's 0..1. */
    REQUIRE(rf_face_mapper_create(&m, &kin, "arkit", NULL, RF_FACE_FIXED) == 0);
    meta = kin;
    rf_face_mapper_meta(m, &meta);
    CHECK(meta.face_set == RF_FACE_ARKIT52);
    CHECK(meta.face_channel_count == 52);
    CHECK(strcmp(meta.face_channel_names[17], "jawOpen") == 0);
    CHECK(rf_take_meta_validate(&meta) == 0);
    rf_frame_clear(&f);
    f.flags = RF_FRAME_FACE;
    f.face.weights[RF_KF_JAW_OPEN] = 0.2f;
    f.face.weights[RF_KF_LEFT_EYE_CLOSED] = 0.95f;
    CHECK(rf_face_mapper_apply(m, &f) == 0);
    CHECK_NEAR(f.face.weights[17], 0.125, 1e-5);
    CHECK_NEAR(f.face.weights[0], 1.0, 1e-5);
    CHECK(f.face.weights[52] == 0.0f);
    /* A body-only frame passes untouched. */
    rf_frame_clear(&f);
    f.flags = RF_FRAME_BODY;
    f.face.weights[0] = 0.7f;
    rf_face_mapper_apply(m, &f);
    CHECK(f.face.weights[0] == 0.7f);
    rf_face_mapper_free(m);

    /* Kinect -> Mixamo, original behaviour: 0..100 and stale pairs. */
    REQUIRE(rf_face_mapper_create(&m, &kin, "mixamo", NULL, RF_FACE_ORIGINAL) == 0);
    meta = kin;
    rf_face_mapper_meta(m, &meta);
    CHECK(meta.face_set == RF_FACE_CUSTOM);
    CHECK(meta.face_channel_count == 50);
    CHECK(strcmp(meta.face_channel_names[22], "Jaw_Down") == 0);
    rf_frame_clear(&f);
    f.flags = RF_FRAME_FACE;
    f.face.weights[RF_KF_RIGHT_EYEBROW_LOWERER] = 0.25f;
    rf_face_mapper_apply(m, &f);
    CHECK_NEAR(f.face.weights[3], 12.5, 1e-3); /* BrowsDown_Right */
    rf_frame_clear(&f);
    f.flags = RF_FRAME_FACE;
    f.face.weights[RF_KF_RIGHT_EYEBROW_LOWERER] = -0.6f;
    rf_face_mapper_apply(m, &f);
    CHECK_NEAR(f.face.weights[9], 100.0, 1e-3); /* BrowsUp_Right */
    CHECK_NEAR(f.face.weights[3], 12.5, 1e-3);  /* stale, as the original */
    CHECK(rf_face_mapper_map(m) == rf_face_map_find("mixamo"));
    rf_face_mapper_free(m);

    /* VRM: custom names, 0..1. */
    REQUIRE(rf_face_mapper_create(&m, &kin, "vrm", NULL, RF_FACE_FIXED) == 0);
    meta = kin;
    rf_face_mapper_meta(m, &meta);
    CHECK(meta.face_channel_count == 18);
    CHECK(strcmp(meta.face_channel_names[5], "aa") == 0);
    rf_frame_clear(&f);
    f.flags = RF_FRAME_FACE;
    f.face.weights[RF_KF_JAW_OPEN] = 0.4f;
    rf_face_mapper_apply(m, &f);
    CHECK_NEAR(f.face.weights[5], 1.0, 1e-5);
    rf_face_mapper_free(m);

    /* Kinect -> Kinect: unchanged. */
    REQUIRE(rf_face_mapper_create(&m, &kin, "kinect", NULL, RF_FACE_FIXED) == 0);
    meta = kin;
    rf_face_mapper_meta(m, &meta);
    CHECK(memcmp(&meta, &kin, sizeof meta) == 0);
    rf_frame_clear(&f);
    f.flags = RF_FRAME_FACE;
    f.face.weights[RF_KF_JAW_SLIDE_RIGHT] = -0.9f;
    rf_face_mapper_apply(m, &f);
    CHECK(f.face.weights[RF_KF_JAW_SLIDE_RIGHT] == -0.9f);
    rf_face_mapper_free(m);

    /* ARKit input: to ARKit unchanged, to the others unsupported. */
    rf_take_meta ak = kin;
    rf_take_meta_set_face(&ak, RF_FACE_ARKIT52);
    REQUIRE(rf_face_mapper_create(&m, &ak, "arkit", NULL, RF_FACE_FIXED) == 0);
    rf_frame_clear(&f);
    f.flags = RF_FRAME_FACE;
    f.face.weights[17] = 0.33f;
    rf_face_mapper_apply(m, &f);
    CHECK(f.face.weights[17] == 0.33f);
    rf_face_mapper_free(m);
    m = NULL;
    /* To Mixamo by name: jawOpen is Jaw_Down, in Mixamo's 0..100. */
    REQUIRE(rf_face_mapper_create(&m, &ak, "mixamo", NULL, RF_FACE_FIXED) == 0);
    rf_face_mapper_apply(m, &f);
    CHECK(fabsf(f.face.weights[22] - 33.0f) < 1e-4f);
    rf_face_mapper_free(m);
    m = NULL;
    /* Named channels do not go back to Kinect units. */
    CHECK(rf_face_mapper_create(&m, &ak, "kinect", NULL, RF_FACE_FIXED) == RF_EUNSUP);
    CHECK(m == NULL);
    CHECK(strstr(rf_error_last()->message, "ARKit") != NULL);

    /* No face: a no-op. */
    rf_take_meta none;
    rf_take_meta_init_kinect(&none);
    REQUIRE(rf_face_mapper_create(&m, &none, "mixamo", NULL, RF_FACE_FIXED) == 0);
    meta = none;
    rf_face_mapper_meta(m, &meta);
    CHECK(meta.face_set == RF_FACE_NONE);
    CHECK(meta.face_channel_count == 0);
    CHECK(rf_face_mapper_map(m) == NULL);
    rf_face_mapper_free(m);

    /* Bad arguments. */
    CHECK(rf_face_mapper_create(&m, &kin, "blender", NULL, RF_FACE_FIXED) == RF_ENOTFOUND);
    rf_face_calib bad;
    rf_face_calib_init_original(&bad);
    bad.min[0] = 1.0f;
    CHECK(rf_face_mapper_create(&m, &kin, "arkit", &bad, RF_FACE_FIXED) == RF_ERANGE);
    /* A calibration of one's own changes the result. */
    rf_face_calib mine;
    rf_face_calib_init_original(&mine);
    mine.max[RF_KF_JAW_OPEN] = 0.2f;
    REQUIRE(rf_face_mapper_create(&m, &kin, "arkit", &mine, RF_FACE_FIXED) == 0);
    rf_frame_clear(&f);
    f.flags = RF_FRAME_FACE;
    f.face.weights[RF_KF_JAW_OPEN] = 0.2f;
    rf_face_mapper_apply(m, &f);
    CHECK_NEAR(f.face.weights[17], 1.0, 1e-5);
    rf_face_mapper_free(m);
    rf_frame_dispose(&f);
}

/* ---- a legacy .mocap with face frames ---- */

typedef struct {
    const char *name;
    double value;
} want_w;

/* Checks every target of a mapped frame: listed ones as given, the rest 0. */
static void check_weights(const char *what, const rf_take_meta *meta, const float *w,
                          const want_w *want, size_t n)
{
    for (size_t c = 0; c < meta->face_channel_count; c++) {
        double expect = 0.0;
        for (size_t i = 0; i < n; i++)
            if (strcmp(meta->face_channel_names[c], want[i].name) == 0)
                expect = want[i].value;
        if (fabs(w[c] - expect) > 1e-4 * fmax(1.0, fabs(expect))) {
            fprintf(stderr, "%s: %s = %g, expected %g\n", what, meta->face_channel_names[c],
                    (double)w[c], expect);
            CHECK(0);
        }
    }
    for (size_t i = 0; i < n; i++) {
        int found = 0;
        for (size_t c = 0; c < meta->face_channel_count; c++)
            found |= strcmp(meta->face_channel_names[c], want[i].name) == 0;
        CHECK(found);
    }
}

#define N(a) (sizeof(a) / sizeof((a)[0]))

/* Expected values: units of legacy_face_map.txtpb through the original's
 * Face.calib ranges and the cubic curve (worked out in that file). */
static const want_w mx_1[] = {
    {"Jaw_Down", 12.5},          {"Jaw_Right", 12.5},        {"Smile_Left", 12.5},
    {"Smile_Right", 100},        {"Frown_Left", 12.5},       {"Frown_Right", 100},
    {"CheekPuff_Left", 12.5},    {"CheekPuff_Right", 100},   {"Blink_Left", 12.5},
    {"Blink_Right", 100},        {"BrowsDown_Right", 12.5},  {"BrowsUp_Left", 12.5},
    {"LowerLipDown_Left", 12.5}, {"LowerLipDown_Right", 100}};
static const want_w mx_2_fixed[] = {
    {"Jaw_Down", 100}, {"Jaw_Left", 100}, {"BrowsUp_Right", 100}, {"BrowsDown_Left", 100}};
static const want_w mx_2_orig[] = {{"Jaw_Down", 337.5},       {"Jaw_Left", 100},
                                   {"Jaw_Right", 12.5},       {"BrowsUp_Right", 100},
                                   {"BrowsDown_Right", 12.5}, {"BrowsDown_Left", 100},
                                   {"BrowsUp_Left", 12.5}};
static const want_w mx_3_orig[] = {
    {"Jaw_Left", 100}, {"BrowsUp_Right", 100}, {"BrowsUp_Left", 12.5}};
static const want_w ak_1[] = {{"jawOpen", 0.125},        {"mouthPucker", 0.125},
                              {"jawRight", 0.125},       {"mouthStretchRight", 0.125},
                              {"mouthStretchLeft", 1},   {"mouthSmileLeft", 0.125},
                              {"mouthSmileRight", 1},    {"mouthFrownLeft", 0.125},
                              {"mouthFrownRight", 1},    {"cheekPuff", 1},
                              {"eyeBlinkLeft", 0.125},   {"eyeBlinkRight", 1},
                              {"browDownRight", 0.125},  {"browOuterUpLeft", 0.125},
                              {"browInnerUp", 0.125},    {"mouthLowerDownLeft", 0.125},
                              {"mouthLowerDownRight", 1}};
static const want_w ak_2_fixed[] = {{"jawOpen", 1},
                                    {"jawLeft", 1},
                                    {"browOuterUpRight", 1},
                                    {"browInnerUp", 1},
                                    {"browDownLeft", 1}};
static const want_w ak_2_orig[] = {
    {"jawOpen", 3.375}, {"jawLeft", 1},           {"jawRight", 0.125}, {"browOuterUpRight", 1},
    {"browInnerUp", 1}, {"browDownRight", 0.125}, {"browDownLeft", 1}, {"browOuterUpLeft", 0.125}};
static const want_w ak_3_orig[] = {{"mouthPucker", 0.125},
                                   {"jawLeft", 1},
                                   {"browOuterUpRight", 1},
                                   {"browInnerUp", 1},
                                   {"browOuterUpLeft", 0.125}};

static void test_legacy_face_to_arkit_and_mixamo(void)
{
    char txt[1024], mocap[1024], cmd[4096];
    const char *proto_dir = getenv("RF_PROTO_DIR");
    test_data_path(txt, sizeof txt, "legacy_face_map.txtpb");
    test_tmp_path(mocap, sizeof mocap, "legacy_face_map.mocap");
    snprintf(cmd, sizeof cmd,
             "protoc --encode=reflecta.legacy.MoCapData -I '%s' '%s/legacy.proto' < '%s' > '%s' "
             "2>/dev/null",
             proto_dir ? proto_dir : "proto", proto_dir ? proto_dir : "proto", txt, mocap);
    if (system(cmd) != 0) {
        printf("note: protoc could not encode %s: legacy face test skipped\n", txt);
        return;
    }
    rf_reader *r = NULL;
    int rc = rf_reader_open(&r, mocap, RF_FMT_UNKNOWN);
    if (rc == RF_EUNSUP) {
        printf("note: legacy reader not built yet (%s): legacy face test skipped\n",
               rf_error_last()->message);
        return;
    }
    if (rc < 0)
        fprintf(stderr, "legacy open: %s\n", rf_error_last()->message);
    REQUIRE(rc == 0);
    CHECK(rf_reader_format(r) == RF_FMT_MOCAP_LEGACY);
    const rf_take_meta *meta = rf_reader_meta(r);
    CHECK(meta->face_set == RF_FACE_KINECT17);
    CHECK(meta->face_channel_count == 17);

    static const struct {
        const char *map;
        unsigned flags;
        const want_w *want[3];
        size_t n[3];
    } runs[] = {
        {"mixamo", RF_FACE_FIXED, {mx_1, mx_2_fixed, NULL}, {N(mx_1), N(mx_2_fixed), 0}},
        {"mixamo",
         RF_FACE_ORIGINAL,
         {mx_1, mx_2_orig, mx_3_orig},
         {N(mx_1), N(mx_2_orig), N(mx_3_orig)}},
        {"arkit", RF_FACE_FIXED, {ak_1, ak_2_fixed, NULL}, {N(ak_1), N(ak_2_fixed), 0}},
        {"arkit",
         RF_FACE_ORIGINAL,
         {ak_1, ak_2_orig, ak_3_orig},
         {N(ak_1), N(ak_2_orig), N(ak_3_orig)}},
    };
    rf_face_mapper *mappers[N(runs)];
    rf_take_meta out_meta[N(runs)];
    for (size_t i = 0; i < N(runs); i++) {
        REQUIRE(rf_face_mapper_create(&mappers[i], meta, runs[i].map, NULL, runs[i].flags) == 0);
        out_meta[i] = *meta;
        rf_face_mapper_meta(mappers[i], &out_meta[i]);
    }
    rf_frame f, copy;
    REQUIRE(rf_frame_init(&f, meta->joint_count) == 0);
    REQUIRE(rf_frame_init(&copy, meta->joint_count) == 0);
    int faces = 0, bodies = 0;
    static const int64_t face_t[3] = {50000, 150000, 250000};
    while ((rc = rf_reader_next(r, &f)) > 0) {
        if (f.flags & RF_FRAME_BODY)
            bodies++;
        if (!(f.flags & RF_FRAME_FACE))
            continue;
        REQUIRE(faces < 3);
        CHECK(f.face.t_us == face_t[faces]);
        if (faces == 0) {
            CHECK(f.face.has_head);
            CHECK_NEAR(f.face.head_rot.y, 0.6, 1e-6);
            CHECK_NEAR(f.face.head_rot.w, 0.8, 1e-6);
        }
        for (size_t i = 0; i < N(runs); i++) {
            char what[64];
            rf_frame_copy(&copy, &f);
            rf_face_mapper_apply(mappers[i], &copy);
            snprintf(what, sizeof what, "%s %s face %d", runs[i].map,
                     runs[i].flags ? "fixed" : "original", faces + 1);
            check_weights(what, &out_meta[i], copy.face.weights, runs[i].want[faces],
                          runs[i].n[faces]);
        }
        faces++;
    }
    CHECK(rc == 0);
    CHECK(faces == 3);
    CHECK(bodies == 3);
    rf_reader_stats st;
    rf_reader_stats_get(r, &st);
    CHECK(st.repairs >= 1); /* the NaN weight */
    for (size_t i = 0; i < N(runs); i++)
        rf_face_mapper_free(mappers[i]);
    rf_frame_dispose(&copy);
    rf_frame_dispose(&f);
    rf_reader_free(r);

    /* Aligned to the body frames: the face at 0.1 s is halfway between
     * the first two face frames (JawOpen 0.2 and 0.6). */
    rf_take take;
    REQUIRE(rf_take_read_file(&take, mocap, RF_FMT_UNKNOWN) == 0);
    rf_face_track tr;
    REQUIRE(rf_face_track_init(&tr, &take) == 0);
    CHECK(tr.count == 3);
    rf_face face;
    int body_seen = 0;
    for (size_t i = 0; i < take.count; i++) {
        if (!(take.frames[i].flags & RF_FRAME_BODY))
            continue;
        int64_t t = take.frames[i].t_us;
        REQUIRE(rf_face_track_sample(&face, &tr, t, RF_FACE_LINEAR, 0) == 1);
        if (t == 100000) {
            CHECK_NEAR(face.weights[RF_KF_JAW_OPEN], 0.4, 1e-6);
            CHECK_NEAR(face.weights[RF_KF_JAW_SLIDE_RIGHT], -0.0625, 1e-6);
            body_seen++;
        }
        if (t == 300000) { /* after the last face: held */
            CHECK_NEAR(face.weights[RF_KF_LIP_PUCKER], -0.4, 1e-6);
            body_seen++;
        }
        REQUIRE(rf_face_track_sample(&face, &tr, t, RF_FACE_NEAREST, 0) == 1);
        CHECK(face.t_us == t - 50000);
    }
    CHECK(body_seen == 2);
    rf_face_track_dispose(&tr);
    rf_take_dispose(&take);
}

/* Names as VMC senders send them, and a mixed take mapped by name. */
static void test_names_and_mixed(void)
{
    const char *c = NULL;
    CHECK(rf_face_name_canonical("A", &c) == RF_FACE_VRM);
    CHECK(strcmp(c, "aa") == 0);
    CHECK(rf_face_name_canonical("Joy", &c) == RF_FACE_VRM);
    CHECK(strcmp(c, "happy") == 0);
    CHECK(rf_face_name_canonical("blink_l", &c) == RF_FACE_VRM);
    CHECK(strcmp(c, "blinkLeft") == 0);
    CHECK(rf_face_name_canonical("Blink", &c) == RF_FACE_VRM);
    CHECK(strcmp(c, "blink") == 0);
    CHECK(rf_face_name_canonical("surprised", &c) == RF_FACE_VRM);
    CHECK(strcmp(c, "surprised") == 0);
    CHECK(rf_face_name_canonical("JawOpen", &c) == RF_FACE_ARKIT52);
    CHECK(strcmp(c, "jawOpen") == 0);
    CHECK(rf_face_name_canonical("EYEBLINKLEFT", &c) == RF_FACE_ARKIT52);
    CHECK(strcmp(c, "eyeBlinkLeft") == 0);
    CHECK(rf_face_name_canonical("Tail", &c) == RF_FACE_CUSTOM);
    CHECK(c == NULL);
    CHECK(rf_face_name_canonical("", &c) == RF_FACE_CUSTOM);
    CHECK(rf_face_name_set("jawOpen") == RF_FACE_ARKIT52);
    CHECK(rf_face_name_set("aa") == RF_FACE_VRM);
    CHECK(rf_face_name_set("A") == RF_FACE_CUSTOM); /* only canonical names are a set's */
    CHECK(rf_face_name_set("JawOpen") == RF_FACE_KINECT17);
    CHECK(strcmp(rf_face_vrm0_name("aa"), "A") == 0);
    CHECK(rf_face_vrm0_name("surprised") == NULL);

    /* A mixed take (ARKit then VRM, as the vmc: source's) to ARKit: ARKit
     * channels pass, aa opens the jaw, blink closes both eyes; to VRM: the
     * presets pass, jawOpen gives aa, what both eyes share is blink. */
    rf_take_meta mx, vr;
    rf_take_meta_init_kinect(&mx);
    rf_take_meta_set_face(&mx, RF_FACE_ARKIT52);
    rf_take_meta_init_kinect(&vr);
    rf_take_meta_set_face(&vr, RF_FACE_VRM);
    for (size_t i = 0; i < vr.face_channel_count; i++)
        memcpy(mx.face_channel_names[52 + i], vr.face_channel_names[i], 40);
    mx.face_channel_count = 52 + vr.face_channel_count;
    mx.face_set = RF_FACE_MIXED;
    int aa = 52 + 5, blink = 52 + 10, happy = 52 + 0;
    rf_frame f;
    REQUIRE(rf_frame_init(&f, 25) == 0);
    rf_face_mapper *m = NULL;
    REQUIRE(rf_face_mapper_create(&m, &mx, "arkit", NULL, RF_FACE_FIXED) == 0);
    rf_take_meta out = mx;
    rf_face_mapper_meta(m, &out);
    CHECK(out.face_set == RF_FACE_ARKIT52);
    CHECK(out.face_channel_count == 52);
    f.flags = RF_FRAME_FACE;
    f.face.weights[aa] = 0.7f;
    f.face.weights[blink] = 0.4f;
    f.face.weights[7] = 0.9f; /* eyeBlinkRight sent as ARKit too: the larger wins */
    f.face.weights[happy] = 0.25f;
    f.face.weights[20] = 0.5f; /* mouthPucker passes */
    rf_face_mapper_apply(m, &f);
    CHECK(fabsf(f.face.weights[17] - 0.7f) < 1e-6f);  /* jawOpen */
    CHECK(fabsf(f.face.weights[0] - 0.4f) < 1e-6f);   /* eyeBlinkLeft */
    CHECK(fabsf(f.face.weights[7] - 0.9f) < 1e-6f);   /* eyeBlinkRight */
    CHECK(fabsf(f.face.weights[23] - 0.25f) < 1e-6f); /* mouthSmileLeft */
    CHECK(fabsf(f.face.weights[20] - 0.5f) < 1e-6f);
    CHECK(f.face.weights[60] == 0.0f); /* nothing past the 52 */
    rf_face_mapper_free(m);

    REQUIRE(rf_face_mapper_create(&m, &mx, "vrm", NULL, RF_FACE_FIXED) == 0);
    memset(f.face.weights, 0, sizeof f.face.weights);
    f.face.weights[17] = 0.6f;      /* jawOpen */
    f.face.weights[0] = 0.8f;       /* eyeBlinkLeft */
    f.face.weights[7] = 0.3f;       /* eyeBlinkRight */
    f.face.weights[52 + 2] = 0.45f; /* sad passes */
    rf_face_mapper_apply(m, &f);
    CHECK(fabsf(f.face.weights[5] - 0.6f) < 1e-6f);  /* aa */
    CHECK(fabsf(f.face.weights[10] - 0.3f) < 1e-6f); /* blink: what both share */
    CHECK(fabsf(f.face.weights[11] - 0.5f) < 1e-6f); /* blinkLeft: the left's excess */
    CHECK(f.face.weights[12] == 0.0f);
    CHECK(fabsf(f.face.weights[2] - 0.45f) < 1e-6f);
    rf_face_mapper_free(m);

    /* A custom take under VRM 0.x names and other cases (a CSV of a VMC
     * sender's names), with a name of its own: to ARKit, A opens the jaw
     * (with JawOpen: the larger), Blink_L and BLINK_R close the eyes; to
     * VRM, the presets pass under their 1.0 names. Tail reaches neither. */
    rf_take_meta v0;
    rf_take_meta_init_kinect(&v0);
    v0.face_set = RF_FACE_CUSTOM;
    v0.face_channel_count = 5;
    static const char *const v0n[5] = {"A", "Blink_L", "JawOpen", "Tail", "BLINK_R"};
    for (int i = 0; i < 5; i++)
        snprintf(v0.face_channel_names[i], 40, "%s", v0n[i]);
    REQUIRE(rf_face_mapper_create(&m, &v0, "arkit", NULL, RF_FACE_FIXED) == 0);
    memset(f.face.weights, 0, sizeof f.face.weights);
    f.face.weights[0] = 0.8f;  /* A */
    f.face.weights[1] = 0.6f;  /* Blink_L */
    f.face.weights[2] = 0.3f;  /* JawOpen */
    f.face.weights[3] = 1.0f;  /* Tail */
    f.face.weights[4] = 0.35f; /* BLINK_R */
    rf_face_mapper_apply(m, &f);
    CHECK(fabsf(f.face.weights[17] - 0.8f) < 1e-6f); /* jawOpen */
    CHECK(fabsf(f.face.weights[0] - 0.6f) < 1e-6f);  /* eyeBlinkLeft */
    CHECK(fabsf(f.face.weights[7] - 0.35f) < 1e-6f); /* eyeBlinkRight */
    rf_face_mapper_free(m);
    REQUIRE(rf_face_mapper_create(&m, &v0, "vrm", NULL, RF_FACE_FIXED) == 0);
    memset(f.face.weights, 0, sizeof f.face.weights);
    f.face.weights[0] = 0.8f;
    f.face.weights[1] = 0.6f;
    f.face.weights[4] = 0.35f;
    rf_face_mapper_apply(m, &f);
    CHECK(fabsf(f.face.weights[5] - 0.8f) < 1e-6f);   /* aa */
    CHECK(fabsf(f.face.weights[11] - 0.6f) < 1e-6f);  /* blinkLeft */
    CHECK(fabsf(f.face.weights[12] - 0.35f) < 1e-6f); /* blinkRight */
    rf_face_mapper_free(m);

    /* Custom names that reach no map: unsupported, with a message. */
    rf_take_meta cu;
    rf_take_meta_init_kinect(&cu);
    cu.face_set = RF_FACE_CUSTOM;
    cu.face_channel_count = 1;
    snprintf(cu.face_channel_names[0], 40, "Tail");
    m = NULL;
    CHECK(rf_face_mapper_create(&m, &cu, "arkit", NULL, RF_FACE_FIXED) == RF_EUNSUP);
    CHECK(!m);
    rf_frame_dispose(&f);
}

int main(int argc, char **argv)
{
    TEST_ARGS(argc, argv);
    RUN(test_tables_match_spec);
    RUN(test_each_row);
    RUN(test_unmapped_rows);
    RUN(test_sequences);
    RUN(test_signed_split);
    RUN(test_many_to_one_and_nan);
    RUN(test_names_match_shared_lists);
    RUN(test_lookup);
    RUN(test_mapper);
    RUN(test_names_and_mixed);
    RUN(test_legacy_face_to_arkit_and_mixamo);
    return TEST_EXIT();
}
