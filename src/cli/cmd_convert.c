/*
 * cmd_convert.c - `reflecta convert IN OUT`: source -> sink, one frame at a
 * time, formats chosen by extension.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "batch.h"
#include "cli.h"
#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/export.h"
#include "reflecta/face.h"
#include "reflecta/filter.h"
#include "reflecta/format.h"
#include "reflecta/keys.h"

void cmd_convert_help(void)
{
    printf(
        "usage: reflecta convert IN OUT [options]\n"
        "       reflecta convert IN... --out-dir DIR --to EXT [batch options] [options]\n\n"
        "Converts a take; formats come from the extensions.\n"
        "  in:  .mocap (v2 or the original 2015 format, detected), .skeleton (NTU RGB+D),\n"
        "       .csv (Microsoft KinectReader), .bvh\n"
        "  out: .mocap (v2; --legacy for the original), .csv, .json, .bvh (a rig, resampled)\n"
        "       .anim (Unity AnimationClip), .glb / .gltf (glTF 2.0 with a mannequin); --rig\n"
        "       (default mecanim for these), --fps, --body, --mirror, --calibration and\n"
        "       --face apply to them as to .bvh; .fbx (binary FBX 7.4: the rig, one\n"
        "       animation stack per body, the mannequin with the face as blend shapes)\n\n"
        "options:\n"
        "  --legacy            write the original Reflecta .mocap (one MoCapData message)\n"
        "  --body N            single-body outputs (.csv, legacy): body index N in each\n"
        "                      frame (default: the first tracked body)\n"
        "  --csv-style STYLE   kinect (default: KinectReader columns) or wide (a header,\n"
        "                      time_s then <joint>_x,_y,_z)\n"
        "  --rig RIG           .bvh: kinect (default: the Kinect JointType names, SpineBase\n"
        "                      the root), mecanim (Unity HumanBodyBones) or mixamo\n"
        "                      (mixamorig:Hips, ...); a .bvh input keeps its own skeleton\n"
        "  --fps N             .bvh: resample to N frames a second (default: the take's\n"
        "                      nominal rate); dropped frames are interpolated\n"
        "  --units cm|m        .bvh: centimetres (default) or metres\n"
        "  --channel-order O   .bvh: rotation channel order, e.g. ZXY (default), ZYX\n"
        "  --mirror            .bvh: mirror left and right (the original's live view)\n"
        "  --no-mirror         .bvh: do not mirror (default for exports)\n"
        "  --calibration C     .bvh: the original's calibrated path with the preset\n"
        "                      reflecta-2015 or a calibration file (needs orientations)\n"
        "  --space SPACE       .bvh, .anim, .glb/.gltf: standard (default: the origin under\n"
        "                      the performer's first position on the floor, +Y up, facing\n"
        "                      the target's forward: +Z for glTF and BVH, Unity's +Z) or\n"
        "                      camera (the sensor's space, as captured)\n"
        "  --no-foot-lock      .bvh, .anim, .glb/.gltf: do not hold the feet during floor\n"
        "                      contacts (default: locked by leg IK, never below the floor)\n"
        "  --face MAP          map face channels: mixamo (Fuse 50, 0..100), arkit (ARKit 52,\n"
        "                      0..1), vrm (VRM 1.0 presets, 0..1), kinect (raw units)\n"
        "  --face-calib FILE   Kinect face ranges: the original's Face.calib XML or a text file\n"
        "                      of NAME MIN MAX lines (default: the original's ranges)\n"
        "  --face-original     as the 2015 program: no clamping, and the unused shape of a\n"
        "                      signed pair keeps its last value\n"
        "  --face-path PATH    .anim: transform path of the face mesh (default Body)\n"
        "  --anim-style STYLE  .anim: unity (default) or reflecta-2015 (the original wizard:\n"
        "                      localRotation.x/y/z/w curves at 25 fps under --avatar-root,\n"
        "                      face shapes as blendShape.Facial_Blends.<name>)\n"
        "  --avatar-root NAME  .anim, reflecta-2015: the avatar's root (default AvatarFemale)\n"
        "  --paths FILE        .anim: the avatar's own transform paths, one a line (PATH, its\n"
        "                      last part naming the bone, or BONE = PATH)\n"
        "  --legacy-clip       .anim: a legacy clip (m_Legacy 1, the Animation component)\n"
        "  --mesh M            .fbx: mannequin (default: the skinned figure, the face as\n"
        "                      blend shapes) or none (the skeleton and its animation only)\n"
        "");
    /* (two strings: C99 compilers need only take 4095 characters one) */
    printf(
        "  --keys all|reduce[:DEG[,MM]]\n"
        "                      .anim, .glb/.gltf: keyframes. reduce (default: 0.5 degrees,\n"
        "                      1 mm) keeps the keys that hold every joint's FK within DEG\n"
        "                      degrees and MM millimetres of all of them at every frame,\n"
        "                      blend shapes within 0.5%%; all keeps a key every frame\n"
        "  --filter CHAIN      noise filter chain ('reflecta filters' lists the stages). Default:\n"
        "                      none for take formats (.mocap, .csv, .json: the data as read),\n"
        "                      offline (the zero-lag smoother) for animation exports (.bvh)\n"
        "  -q, --quiet         no summary line\n"

        "  -h, --help          this help\n\n"
        "The output is written to a temporary file and renamed into place when complete:\n"
        "a failed conversion leaves nothing behind.\n\n"
        "A .bvh output of several bodies: OUT gets body 1, and <stem>.body1.bvh,\n"
        "<stem>.body2.bvh, ... are written beside it, one per body in order of\n"
        "appearance; --body N writes only the N-th body (0-based) to OUT. A .bvh to\n"
        ".bvh conversion without --rig, --fps, --units, --channel-order, --mirror,\n"
        "--calibration or --body copies the document as it is (every value kept).\n");
    batch_help();
}

static int bvh_doc_write(FILE *fp, void *ctx)
{
    return rf_bvh_write(fp, ctx);
}

/* .bvh to .bvh without changes: the raw document, read and written back. */
static int convert_bvh_raw(const char *in, const char *out, int quiet)
{
    rf_bvh bvh;
    if (rf_bvh_read_file(&bvh, in) < 0)
        return cli_fail_last();
    if (rf_export_write_file(out, bvh_doc_write, &bvh) < 0) {
        rf_bvh_dispose(&bvh);
        return cli_fail_last();
    }
    if (!quiet)
        fprintf(stderr, "converted %zu frames: %s (bvh) -> %s (bvh, the document unchanged)\n",
                bvh.frame_count, in, out);
    rf_bvh_dispose(&bvh);
    return CLI_OK;
}

static int parse_int(const char *s, int lo, int hi, int *out)
{
    char *end;
    long v = strtol(s, &end, 10);
    if (!*s || *end || v < lo || v > hi)
        return -1;
    *out = (int)v;
    return 0;
}

/* Per frame, after filtering and before writing: the face mapping. */
typedef struct {
    rf_reader *r;
    rf_face_mapper *fm;
    int progress;
    time_t last;
} convert_ctx;

static int convert_each(void *user, rf_frame *frame)
{
    convert_ctx *cx = user;
    if (cx->fm)
        rf_face_mapper_apply(cx->fm, frame);
    return 0;
}

static void convert_progress(void *user, uint64_t frames)
{
    convert_ctx *cx = user;
    if (!cx->progress || time(NULL) == cx->last)
        return;
    rf_reader_stats rs;
    rf_reader_stats_get(cx->r, &rs);
    cx->last = time(NULL);
    fprintf(stderr, "\rconvert: %llu frames (%.0f%%)", (unsigned long long)frames,
            rs.file_bytes ? 100.0 * (double)rs.bytes / (double)rs.file_bytes : 0.0);
}

int cmd_convert(int argc, char **argv)
{
    const char *in = NULL, *out = NULL;
    const char *face_calib_path = NULL;
    unsigned face_flags = RF_FACE_FIXED;
    rf_face_calib face_calib;
    rf_face_mapper *fm = NULL;
    int quiet = 0, err, rc = CLI_OK, bvh_changes = 0;
    const char *filter_spec = NULL; /* NULL: the output format's default */
    rf_chain *chain = NULL;
    rf_write_options opt;
    if (batch_wanted(argc, argv))
        return cmd_convert_batch(argc, argv);
    rf_write_options_init(&opt);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--legacy") == 0) {
            opt.flags |= RF_WRITE_LEGACY;
        } else if (strcmp(a, "--body") == 0) {
            if (i + 1 >= argc || parse_int(argv[++i], 0, RF_MAX_BODIES - 1, &opt.body) < 0)
                return cli_usage_error("convert", "--body needs a body index 0..%d",
                                       RF_MAX_BODIES - 1);
        } else if (strcmp(a, "--csv-style") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("convert", "--csv-style needs kinect or wide");
            const char *s = argv[++i];
            if (strcmp(s, "kinect") == 0)
                opt.csv_style = RF_CSV_KINECT;
            else if (strcmp(s, "wide") == 0)
                opt.csv_style = RF_CSV_WIDE;
            else
                return cli_usage_error("convert", "unknown csv style '%s' (kinect, wide)", s);
        } else if (strcmp(a, "--rig") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("convert", "--rig needs kinect, mecanim or mixamo");
            opt.rig = argv[++i];
            if (strcmp(opt.rig, "kinect") != 0 && strcmp(opt.rig, "mecanim") != 0 &&
                strcmp(opt.rig, "mixamo") != 0)
                return cli_usage_error("convert", "unknown rig '%s' (kinect, mecanim, mixamo)",
                                       opt.rig);
            bvh_changes = 1;
        } else if (strcmp(a, "--fps") == 0) {
            char *end;
            if (i + 1 >= argc)
                return cli_usage_error("convert", "--fps needs a rate");
            const char *s = argv[++i];
            double v = strtod(s, &end);
            if (!*s || *end || !(v >= 0.1 && v <= 10000.0))
                return cli_usage_error("convert", "--fps needs a rate 0.1..10000, not '%s'", s);
            opt.fps = (float)v;
            bvh_changes = 1;
        } else if (strcmp(a, "--units") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("convert", "--units needs cm or m");
            const char *s = argv[++i];
            if (strcmp(s, "m") == 0)
                opt.units_m = 1;
            else if (strcmp(s, "cm") == 0)
                opt.units_m = 0;
            else
                return cli_usage_error("convert", "unknown units '%s' (cm, m)", s);
            bvh_changes = 1;
        } else if (strcmp(a, "--channel-order") == 0) {
            rf_euler_order order;
            if (i + 1 >= argc || rf_euler_order_parse(&order, argv[i + 1]) < 0)
                return cli_usage_error("convert", "--channel-order needs XYZ, XZY, YXZ, YZX, "
                                                  "ZXY or ZYX");
            opt.channel_order = argv[++i];
            bvh_changes = 1;
        } else if (strcmp(a, "--mirror") == 0) {
            opt.mirror = 1;
            bvh_changes = 1;
        } else if (strcmp(a, "--no-mirror") == 0) {
            opt.mirror = 0;
        } else if (strcmp(a, "--space") == 0) {
            if (i + 1 >= argc ||
                (strcmp(argv[i + 1], "standard") != 0 && strcmp(argv[i + 1], "camera") != 0))
                return cli_usage_error("convert", "--space needs standard or camera");
            opt.space_camera = strcmp(argv[++i], "camera") == 0;
            bvh_changes = 1;
        } else if (strcmp(a, "--no-foot-lock") == 0) {
            opt.no_foot_lock = 1;
            bvh_changes = 1;
        } else if (strcmp(a, "--calibration") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("convert", "--calibration needs reflecta-2015 or a file");
            opt.calibration = argv[++i];
            bvh_changes = 1;
        } else if (strcmp(a, "--face") == 0) {
            if (i + 1 >= argc || !rf_face_map_find(argv[i + 1]))
                return cli_usage_error("convert", "--face needs mixamo, arkit, vrm or kinect");
            opt.face_map = argv[++i];
        } else if (strcmp(a, "--face-calib") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("convert", "--face-calib needs a file");
            face_calib_path = argv[++i];
        } else if (strcmp(a, "--face-original") == 0) {
            face_flags = RF_FACE_ORIGINAL;
        } else if (strcmp(a, "--filter") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("convert",
                                       "--filter needs a chain (see 'reflecta filters')");
            filter_spec = argv[++i];
        } else if (strcmp(a, "--face-path") == 0 || strcmp(a, "--avatar-root") == 0 ||
                   strcmp(a, "--paths") == 0) {
            if (i + 1 >= argc)
                return cli_usage_error("convert", "%s needs a value", a);
            const char *v = argv[++i];
            if (strcmp(a, "--face-path") == 0)
                opt.face_path = v;
            else if (strcmp(a, "--avatar-root") == 0)
                opt.avatar_root = v;
            else
                opt.paths_file = v;
        } else if (strcmp(a, "--anim-style") == 0) {
            if (i + 1 >= argc ||
                (strcmp(argv[i + 1], "unity") != 0 && strcmp(argv[i + 1], "reflecta-2015") != 0))
                return cli_usage_error("convert", "--anim-style needs unity or reflecta-2015");
            opt.anim_style = argv[++i];
        } else if (strcmp(a, "--mesh") == 0) {
            if (i + 1 >= argc ||
                (strcmp(argv[i + 1], "none") != 0 && strcmp(argv[i + 1], "mannequin") != 0))
                return cli_usage_error("convert", "--mesh needs mannequin or none");
            opt.no_mesh = strcmp(argv[++i], "none") == 0;
        } else if (strcmp(a, "--legacy-clip") == 0) {
            opt.legacy_clip = 1;
        } else if (strcmp(a, "--keys") == 0) {
            if (i + 1 >= argc || rf_keys_options_parse(NULL, argv[i + 1]) < 0)
                return cli_usage_error("convert",
                                       "--keys needs all, reduce, reduce:DEG or "
                                       "reduce:DEG,MM (%s)",
                                       i + 1 < argc ? rf_error_last()->message : "missing");
            opt.keys = argv[++i];
        } else if (strcmp(a, "-q") == 0 || strcmp(a, "--quiet") == 0) {
            quiet = 1;
        } else if (a[0] == '-' && a[1]) {
            return cli_usage_error("convert", "unknown option '%s'", a);
        } else if (!in) {
            in = a;
        } else if (!out) {
            out = a;
        } else {
            return cli_usage_error("convert", "too many arguments ('%s')", a);
        }
    }
    if (!in || !out)
        return cli_usage_error("convert", "needs IN and OUT");
    if ((face_calib_path || face_flags != RF_FACE_FIXED) && !opt.face_map)
        return cli_usage_error("convert", "--face-calib and --face-original need --face");
    rf_format ofmt = rf_format_from_path(out);
    if (ofmt == RF_FMT_UNKNOWN)
        return cli_usage_error("convert", "unknown output format for '%s' (.mocap, .csv, .json)",
                               out);

    /* Take formats keep the data as read; animation exports are smoothed. */
    int take_format = ofmt == RF_FMT_MOCAP || ofmt == RF_FMT_MOCAP_LEGACY || ofmt == RF_FMT_KCSV ||
                      ofmt == RF_FMT_JSON;
    int filter_given = filter_spec != NULL;
    if (!filter_spec)
        filter_spec = take_format ? "none" : RF_FILTER_DEFAULT_OFFLINE;
    /* A bad chain is a usage error, before any file is touched. */
    if (rf_chain_parse(&chain, filter_spec, NULL) < 0) {
        char buf[1024];
        return cli_usage_error("convert", "%s", rf_error_format(buf, sizeof buf));
    }
    int unfiltered = rf_chain_stage_count(chain) == 0;
    rf_chain_free(chain);
    chain = NULL;

    if (ofmt == RF_FMT_BVH && rf_format_from_path(in) == RF_FMT_BVH && !bvh_changes &&
        opt.body < 0 && (!filter_given || unfiltered))
        return convert_bvh_raw(in, out, quiet);

    rf_reader *r = NULL;
    rf_writer *w = NULL;
    rf_frame frame;
    uint64_t frames = 0;
    if (rf_reader_open(&r, in, RF_FMT_UNKNOWN) < 0)
        return cli_fail_last();
    const rf_take_meta *meta = rf_reader_meta(r);
    if (rf_frame_init(&frame, meta->joint_count) < 0) {
        rf_reader_free(r);
        return cli_fail_last();
    }
    if (!unfiltered && rf_chain_parse(&chain, filter_spec, meta) < 0) {
        rc = cli_fail_last();
        goto done;
    }
    rf_take_meta out_meta = *meta;
    if (opt.face_map) {
        if ((face_calib_path && rf_face_calib_read_file(&face_calib, face_calib_path, 0) < 0) ||
            rf_face_mapper_create(&fm, meta, opt.face_map, face_calib_path ? &face_calib : NULL,
                                  face_flags) < 0) {
            rc = cli_fail_last();
            goto done;
        }
        rf_face_mapper_meta(fm, &out_meta);
    }
    if (rf_writer_open(&w, out, ofmt, &out_meta, &opt) < 0) {
        rc = cli_fail_last();
        goto done;
    }
    convert_ctx cx = {r, fm, isatty(STDERR_FILENO) && !quiet, time(NULL)};
    err = rf_chain_run(chain, r, w, convert_each, convert_progress, &cx, &frames);
    if (cx.progress)
        fprintf(stderr, "\r\033[K");
    if (err < 0) {
        rc = cli_fail_last();
        rf_writer_abort(w);
        goto done;
    }
    if (rf_writer_close(w) < 0) {
        rc = cli_fail_last();
        goto done;
    }
    if (!quiet) {
        rf_reader_stats rs;
        rf_reader_stats_get(r, &rs);
        fprintf(stderr, "converted %llu frames: %s (%s) -> %s (%s)%s\n", (unsigned long long)frames,
                in, rf_format_name(rf_reader_format(r)), out,
                (opt.flags & RF_WRITE_LEGACY) ? "mocap-legacy" : rf_format_name(ofmt),
                rs.torn_tail ? "; input ended inside a frame (recovered the complete ones)" : "");
        if (chain) {
            rf_chain_stats cs;
            rf_chain_stats_get(chain, &cs);
            fprintf(stderr,
                    "filter %s: %llu bad values and %llu timestamps repaired, %llu outliers "
                    "rejected, %llu samples bridged\n",
                    filter_spec, (unsigned long long)cs.bad_values,
                    (unsigned long long)cs.time_repairs, (unsigned long long)cs.outliers,
                    (unsigned long long)cs.filled);
        }
    }
done:
    rf_chain_free(chain);
    rf_face_mapper_free(fm);
    rf_frame_dispose(&frame);
    rf_reader_free(r);
    return rc;
}
