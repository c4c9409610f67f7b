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
#include "opt.h"
#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/export.h"
#include "reflecta/face.h"
#include "reflecta/filter.h"
#include "reflecta/format.h"
#include "reflecta/ground.h"
#include "reflecta/keys.h"
#include "reflecta/sys/format.h"

const cli_opt convert_opts[] = {
    CLI_OPT_TEXT("options:\n"),
    {"--legacy", 0, OPT_LEGACY, NULL, "write the original Reflecta .mocap (one MoCapData message)",
     NULL, 0},
    {"--body", 0, OPT_BODY, "N",
     "single-body outputs (.csv, legacy): body index N in each\n"
     "frame (default: the first tracked body)",
     "a body index 0..5", 0},
    {"--csv-style", 0, OPT_CSV_STYLE, "STYLE",
     "kinect (default: KinectReader columns) or wide (a header,\n"
     "time_s then <joint>_x,_y,_z)",
     "kinect or wide", 0},
    {"--rig", 0, OPT_RIG, "RIG",
     ".bvh: kinect (default: the Kinect JointType names, SpineBase\n"
     "the root, Clavicle and ThumbBase bones above the shoulders\n"
     "and thumbs), mecanim (Unity HumanBodyBones) or mixamo\n"
     "(mixamorig:Hips, ...); a .bvh input keeps its own skeleton",
     "kinect, mecanim or mixamo", 0},
    {"--fps", 0, OPT_FPS, "N",
     ".bvh: resample to N frames a second (default: the take's\n"
     "nominal rate); dropped frames are interpolated",
     "a rate", 0},
    {"--units", 0, OPT_UNITS, "cm|m", ".bvh: centimetres (default) or metres", "cm or m", 0},
    {"--channel-order", 0, OPT_CHANNEL_ORDER, "O",
     ".bvh: rotation channel order, e.g. ZXY (default), ZYX", "XYZ, XZY, YXZ, YZX, ZXY or ZYX", 0},
    {"--mirror", 0, OPT_MIRROR, NULL, ".bvh: mirror left and right (the original's live view)",
     NULL, 0},
    {"--no-mirror", 0, OPT_NO_MIRROR, NULL, ".bvh: do not mirror (default for exports)", NULL, 0},
    {"--calibration", 0, OPT_CALIBRATION, "C",
     ".bvh: the original's calibrated path with the preset\n"
     "reflecta-2015 or a calibration file (needs orientations)",
     "reflecta-2015 or a file", 0},
    {"--space", 0, OPT_SPACE, "SPACE",
     ".bvh, .anim, .glb/.gltf: standard (default: the origin under\n"
     "the performer's first position on the floor, +Y up, facing\n"
     "the target's forward: +Z for glTF and BVH, Unity's +Z) or\n"
     "camera (the sensor's space, as captured)",
     "standard or camera", 0},
    {"--no-foot-lock", 0, OPT_NO_FOOT_LOCK, NULL,
     ".bvh, .anim, .glb/.gltf: do not hold the feet during floor\n"
     "contacts (default: locked by leg IK, never below the floor)",
     NULL, 0},
    {"--plant-feet", 0, OPT_PLANT_FEET, NULL,
     ".bvh, .anim, .glb/.gltf: lower the root (up to 15 cm) where the\n"
     "captured hips rise beyond the legs' reach, so that locked feet\n"
     "stay on the floor (Kinect stretches the legs of a performer who\n"
     "raises an arm; default: the root follows the capture and the\n"
     "heels lift)",
     NULL, 0},
    {"--contacts", 0, OPT_CONTACTS, NULL,
     ".mocap, .json: write the floor and the feet's floor contacts\n"
     "(detected as every animation export does) into the take\n"
     "(default: the take as read)",
     NULL, 0},
    {"--face", 0, OPT_FACE, "MAP",
     "map face channels: mixamo (Fuse 50, 0..100), arkit (ARKit 52,\n"
     "0..1), vrm (VRM 1.0 presets, 0..1), kinect (raw units)",
     "mixamo, arkit, vrm or kinect", 0},
    {"--face-calib", 0, OPT_FACE_CALIB, "FILE",
     "Kinect face ranges: the original's Face.calib XML or a text file\n"
     "of NAME MIN MAX lines (default: the original's ranges)",
     "a file", 0},
    {"--face-original", 0, OPT_FACE_ORIGINAL, NULL,
     "as the 2015 program: no clamping, and the unused shape of a\n"
     "signed pair keeps its last value",
     NULL, 0},
    {"--face-path", 0, OPT_FACE_PATH, "PATH",
     ".anim: transform path of the face mesh (default Body)", NULL, 0},
    {"--anim-style", 0, OPT_ANIM_STYLE, "STYLE",
     ".anim: unity (default) or reflecta-2015 (the original wizard:\n"
     "localRotation.x/y/z/w curves at 25 fps under --avatar-root,\n"
     "face shapes as blendShape.Facial_Blends.<name>)",
     "unity or reflecta-2015", 0},
    {"--avatar-root", 0, OPT_AVATAR_ROOT, "NAME",
     ".anim, reflecta-2015: the avatar's root (default AvatarFemale)", NULL, 0},
    {"--paths", 0, OPT_PATHS, "FILE",
     ".anim: the avatar's own transform paths, one a line (PATH, its\n"
     "last part naming the bone, or BONE = PATH)",
     NULL, 0},
    {"--legacy-clip", 0, OPT_LEGACY_CLIP, NULL,
     ".anim: a legacy clip (m_Legacy 1, the Animation component)", NULL, 0},
    {"--mesh", 0, OPT_MESH, "M",
     ".fbx, .glb/.gltf: mannequin (default: the skinned figure, the\n"
     "face as blend shapes) or none (the skeleton and its animation only)",
     "mannequin or none", 0},
    {"--avatar", 0, OPT_AVATAR, "FILE.glb",
     ".vrm: make this glTF binary avatar (Unity, Mixamo or VRM bone\n"
     "names, facing +Z in a T-pose) a VRM instead of the mannequin;\n"
     "its licence fields are VRM's most restrictive",
     NULL, 0},
    {"--keys", 0, OPT_KEYS, "all|reduce[:DEG[,MM]]",
     ".anim, .glb/.gltf: keyframes. reduce (default: 0.5 degrees,\n"
     "1 mm) keeps the keys that hold every joint's FK within DEG\n"
     "degrees and MM millimetres of all of them at every frame,\n"
     "blend shapes within 0.5%; all keeps a key every frame",
     "all, reduce, reduce:DEG or reduce:DEG,MM", 0},
    {"--filter", 0, OPT_FILTER, "CHAIN",
     "noise filter chain ('reflecta filters' lists the stages). Default:\n"
     "none for take formats (.mocap, .csv, .json: the data as read),\n"
     "offline (the zero-lag smoother) for animation exports (.bvh)",
     "a chain (see 'reflecta filters')", 0},
    {"--quiet", 'q', OPT_QUIET, NULL, "no summary line", NULL, 0},
    CLI_OPT_HELP,
    CLI_OPT_TEXT("\n"
                 "The output is written to a temporary file and renamed into place when complete:\n"
                 "a failed conversion leaves nothing behind.\n\n"
                 "A .bvh output of several bodies: OUT gets body 1, and <stem>.body1.bvh,\n"
                 "<stem>.body2.bvh, ... are written beside it, one per body in order of\n"
                 "appearance; --body N writes only the N-th body (0-based) to OUT. A .bvh to\n"
                 ".bvh conversion without --rig, --fps, --units, --channel-order, --mirror,\n"
                 "--calibration or --body copies the document as it is (every value kept).\n"
                 "\n"
                 "batch (many takes; IN: files, directories searched for takes, globs):\n"),
    {"--out-dir", 0, OPT_OUT_DIR, "DIR",
     "write DIR/<name>.EXT per input (a directory's inputs keep\n"
     "their paths below it)",
     NULL, CLI_OPT_BATCH},
    {"--to", 0, OPT_TO, "EXT", "the output format: an extension of the 'out' list above", NULL,
     CLI_OPT_BATCH},
    {"--list", 0, OPT_LIST, "FILE", "inputs from FILE, one a line ('-' stdin; '#' comments)", NULL,
     CLI_OPT_BATCH},
    {"--jobs", 0, OPT_JOBS, "N", "worker processes (default: the number of cores)", NULL,
     CLI_OPT_BATCH},
    {"--shard", 0, OPT_SHARD, "K/N", "only the K-th of N shares of the sorted inputs (clusters)",
     NULL, CLI_OPT_BATCH},
    {"--force", 0, OPT_FORCE, NULL, "convert again outputs that are already complete", NULL,
     CLI_OPT_BATCH},
    CLI_OPT_TEXT(
        "  Outputs that exist and pass a completeness check (footer, length) are skipped,\n"
        "  so a stopped batch resumes; failures are listed at the end (exit status 1).\n"),
    CLI_OPT_END};

void cmd_convert_help(void)
{
    printf("usage: reflecta convert IN OUT [options]\n"
           "       reflecta convert IN... --out-dir DIR --to EXT [batch options] [options]\n\n"
           "Converts a take; formats come from the extensions (inputs are also recognised\n"
           "by their first bytes).\n"
           "in:\n");
    cli_formats_help(1);
    printf("out:\n");
    cli_formats_help(0);
    printf("--rig (default mecanim for .anim, glTF and .fbx), --fps, --body, --mirror,\n"
           "--calibration and --face apply to every animation export as to .bvh.\n\n");
    cli_opts_help(convert_opts);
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

/* Per frame, after filtering and before writing: the face mapping, and
 * with --contacts the contacts of the frame at the same time in the take
 * they were detected on. */
typedef struct {
    rf_reader *r;
    rf_face_mapper *fm;
    int progress;
    time_t last;
    const rf_take *contacts;
    size_t at; /* the contacts take's frame last matched */
} convert_ctx;

static void copy_contacts(convert_ctx *cx, rf_frame *frame)
{
    const rf_take *t = cx->contacts;
    if (!(frame->flags & RF_FRAME_BODY))
        return;
    if (cx->at >= t->count || t->frames[cx->at].t_us > frame->t_us)
        cx->at = 0;
    while (cx->at < t->count &&
           (t->frames[cx->at].t_us < frame->t_us || !(t->frames[cx->at].flags & RF_FRAME_BODY)))
        cx->at++;
    const rf_frame *src =
        cx->at < t->count && t->frames[cx->at].t_us == frame->t_us ? &t->frames[cx->at] : NULL;
    for (uint32_t b = 0; b < frame->body_count; b++) {
        frame->bodies[b].contact = 0;
        for (uint32_t k = 0; src && k < src->body_count; k++)
            if (src->bodies[k].id == frame->bodies[b].id)
                frame->bodies[b].contact = src->bodies[k].contact;
    }
}

static int convert_each(void *user, rf_frame *frame)
{
    convert_ctx *cx = user;
    if (cx->fm)
        rf_face_mapper_apply(cx->fm, frame);
    if (cx->contacts)
        copy_contacts(cx, frame);
    return 0;
}

/* --contacts: the input read whole, its floor (the source's or fitted) and
 * the contacts every animation export would use. */
static int detect_contacts(rf_take *take, const char *in, long *count)
{
    if (rf_take_read_file(take, in, RF_FMT_UNKNOWN) < 0)
        return cli_fail_last();
    float plane[4];
    int err = take->meta.joint_set == RF_JOINTS_KINECT2 ? rf_ground_floor(plane, take) : RF_EINVAL;
    if (err == RF_EINVAL || err == RF_ENOTFOUND) {
        rf_take_dispose(take);
        return cli_usage_error("convert", "--contacts: %s has %s", in,
                               err == RF_EINVAL ? "no Kinect joints (its own hierarchy)"
                                                : "no foot samples to find the floor by");
    }
    if (err < 0 || (*count = rf_ground_contacts(take, plane, NULL)) < 0) {
        rf_take_dispose(take);
        return cli_fail_last();
    }
    memcpy(take->meta.floor, plane, sizeof plane);
    take->meta.has_floor = 1;
    return CLI_OK;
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
    int quiet = 0, err, rc = CLI_OK, bvh_changes = 0, contacts = 0;
    rf_take ctake;
    long ccount = 0;
    const char *filter_spec = NULL; /* NULL: the output format's default */
    rf_chain *chain = NULL;
    rf_write_options opt;
    if (batch_wanted(argc, argv))
        return cmd_convert_batch(argc, argv);
    rf_write_options_init(&opt);
    cli_args p;
    cli_args_init(&p, "convert", convert_opts, argc, argv);
    for (int id; (id = cli_args_next(&p)) != CLI_END;) {
        const char *v = p.value;
        switch (id) {
        case CLI_BAD:
            return CLI_USAGE;
        case CLI_OPERAND:
            if (!in)
                in = v;
            else if (!out)
                out = v;
            else
                return cli_usage_error("convert", "too many arguments ('%s')", v);
            break;
        case OPT_LEGACY:
            opt.flags |= RF_WRITE_LEGACY;
            break;
        case OPT_BODY:
            if (parse_int(v, 0, RF_MAX_BODIES - 1, &opt.body) < 0)
                return cli_usage_error("convert", "--body needs a body index 0..%d",
                                       RF_MAX_BODIES - 1);
            break;
        case OPT_CSV_STYLE:
            if (strcmp(v, "kinect") == 0)
                opt.csv_style = RF_CSV_KINECT;
            else if (strcmp(v, "wide") == 0)
                opt.csv_style = RF_CSV_WIDE;
            else
                return cli_usage_error("convert", "unknown csv style '%s' (kinect, wide)", v);
            break;
        case OPT_RIG:
            if (strcmp(v, "kinect") != 0 && strcmp(v, "mecanim") != 0 && strcmp(v, "mixamo") != 0)
                return cli_usage_error("convert", "unknown rig '%s' (kinect, mecanim, mixamo)", v);
            opt.rig = v;
            bvh_changes = 1;
            break;
        case OPT_FPS: {
            char *end;
            double fps = strtod(v, &end);
            if (!*v || *end || !(fps >= 0.1 && fps <= 10000.0))
                return cli_usage_error("convert", "--fps needs a rate 0.1..10000, not '%s'", v);
            opt.fps = (float)fps;
            bvh_changes = 1;
            break;
        }
        case OPT_UNITS:
            if (strcmp(v, "m") == 0)
                opt.units_m = 1;
            else if (strcmp(v, "cm") == 0)
                opt.units_m = 0;
            else
                return cli_usage_error("convert", "unknown units '%s' (cm, m)", v);
            bvh_changes = 1;
            break;
        case OPT_CHANNEL_ORDER: {
            rf_euler_order order;
            if (rf_euler_order_parse(&order, v) < 0)
                return cli_usage_error("convert", "--channel-order needs %s", p.opt->need);
            opt.channel_order = v;
            bvh_changes = 1;
            break;
        }
        case OPT_MIRROR:
            opt.mirror = 1;
            bvh_changes = 1;
            break;
        case OPT_NO_MIRROR:
            opt.mirror = 0;
            break;
        case OPT_SPACE:
            if (strcmp(v, "standard") != 0 && strcmp(v, "camera") != 0)
                return cli_usage_error("convert", "--space needs %s", p.opt->need);
            opt.space_camera = strcmp(v, "camera") == 0;
            bvh_changes = 1;
            break;
        case OPT_NO_FOOT_LOCK:
            opt.no_foot_lock = 1;
            bvh_changes = 1;
            break;
        case OPT_PLANT_FEET:
            opt.plant_feet = 1;
            bvh_changes = 1;
            break;
        case OPT_CALIBRATION:
            opt.calibration = v;
            bvh_changes = 1;
            break;
        case OPT_CONTACTS:
            contacts = 1;
            break;
        case OPT_FACE:
            if (!rf_face_map_find(v))
                return cli_usage_error("convert", "--face needs %s", p.opt->need);
            opt.face_map = v;
            break;
        case OPT_FACE_CALIB:
            face_calib_path = v;
            break;
        case OPT_FACE_ORIGINAL:
            face_flags = RF_FACE_ORIGINAL;
            break;
        case OPT_FILTER:
            filter_spec = v;
            break;
        case OPT_FACE_PATH:
            opt.face_path = v;
            break;
        case OPT_AVATAR_ROOT:
            opt.avatar_root = v;
            break;
        case OPT_PATHS:
            opt.paths_file = v;
            break;
        case OPT_ANIM_STYLE:
            if (strcmp(v, "unity") != 0 && strcmp(v, "reflecta-2015") != 0)
                return cli_usage_error("convert", "--anim-style needs %s", p.opt->need);
            opt.anim_style = v;
            break;
        case OPT_MESH:
            if (strcmp(v, "none") != 0 && strcmp(v, "mannequin") != 0)
                return cli_usage_error("convert", "--mesh needs %s", p.opt->need);
            opt.no_mesh = strcmp(v, "none") == 0;
            break;
        case OPT_LEGACY_CLIP:
            opt.legacy_clip = 1;
            break;
        case OPT_AVATAR:
            opt.avatar = v;
            break;
        case OPT_KEYS:
            if (rf_keys_options_parse(NULL, v) < 0)
                return cli_usage_error("convert", "--keys needs %s (%s)", p.opt->need,
                                       rf_error_last()->message);
            opt.keys = v;
            break;
        case OPT_QUIET:
            quiet = 1;
            break;
        default: /* the batch's options: batch_wanted sent those to batch.c */
            return cli_usage_error("convert", "%s is an option of a batch (--out-dir)", p.arg_text);
        }
    }
    if (!in || !out)
        return cli_usage_error("convert", "needs IN and OUT");
    if ((face_calib_path || face_flags != RF_FACE_FIXED) && !opt.face_map)
        return cli_usage_error("convert", "--face-calib and --face-original need --face");
    rf_format ofmt = rf_format_from_path(out);
    if (ofmt == RF_FMT_UNKNOWN) {
        char list[256];
        return cli_usage_error("convert", "unknown output format for '%s' (%s)", out,
                               rf_format_list(list, sizeof list, RF_FORMAT_WRITE, 1, NULL));
    }
    if (opt.avatar && ofmt != RF_FMT_VRM)
        return cli_usage_error("convert", "--avatar is for a .vrm output ('%s')", out);

    /* Take formats keep the data as read; animation exports are smoothed. */
    int take_format = ofmt == RF_FMT_MOCAP || ofmt == RF_FMT_MOCAP_LEGACY || ofmt == RF_FMT_KCSV ||
                      ofmt == RF_FMT_JSON;
    if (contacts && ofmt != RF_FMT_MOCAP && ofmt != RF_FMT_JSON)
        return cli_usage_error("convert", "--contacts: %s cannot carry contacts (.mocap, .json)",
                               out);
    if (contacts && (opt.flags & RF_WRITE_LEGACY))
        return cli_usage_error("convert", "--contacts: the legacy .mocap cannot carry contacts");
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

    if (contacts && (rc = detect_contacts(&ctake, in, &ccount)) != CLI_OK)
        return rc;
    rf_reader *r = NULL;
    rf_writer *w = NULL;
    rf_frame frame;
    uint64_t frames = 0;
    if (rf_reader_open(&r, in, RF_FMT_UNKNOWN) < 0) {
        if (contacts)
            rf_take_dispose(&ctake);
        return cli_fail_last();
    }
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
    if (contacts) {
        out_meta.has_floor = 1;
        memcpy(out_meta.floor, ctake.meta.floor, sizeof out_meta.floor);
    }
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
    convert_ctx cx = {r, fm, isatty(STDERR_FILENO) && !quiet, time(NULL), contacts ? &ctake : NULL,
                      0};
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
        if (contacts)
            fprintf(stderr, "contacts: %ld foot samples on the floor %s\n", ccount,
                    meta->has_floor ? "(the source's floor)" : "(the floor fitted to the feet)");
    }
done:
    if (contacts)
        rf_take_dispose(&ctake);
    rf_chain_free(chain);
    rf_face_mapper_free(fm);
    rf_frame_dispose(&frame);
    rf_reader_free(r);
    return rc;
}
