/*
 * view_impl.h - internal: the rf_view object, shared by view.c (posing,
 * face, camera, drawing), viseme.c (the speaking mouth) and live.c (the
 * live loop, takes).
 */
#ifndef REFLECTA_VIEW_IMPL_H
#define REFLECTA_VIEW_IMPL_H

#include "viewer.h"

#include "reflecta/face.h"
#include "reflecta/solve.h"
#include "reflecta/solve_live.h"
#include "reflecta/view.h"

/* A face channel driving a morph target of a mesh. */
typedef struct {
    size_t mesh, morph;
    int channel;
    float gain;
} view_link;

/* The speaking mouth's blend (viseme.c): the mouth shapes' weights, then
 * the overlay (0: the tracked face has the mouth, 1: the visemes have it).
 * Times are nanoseconds on the clock of rf_view_set_viseme. */
#define VIEW_MOUTH_SLOTS (RF_VIEW_MOUTH_COUNT + 1)
typedef struct {
    float from[VIEW_MOUTH_SLOTS], to[VIEW_MOUTH_SLOTS]; /* the ease under way */
    float now[VIEW_MOUTH_SLOTS];                        /* at clock_ns */
    int64_t ramp_ns;                                    /* when the ease began */
    int64_t last_ns;                                    /* when the last viseme came */
    int64_t clock_ns;                                   /* the latest time seen */
    int clocked;                                        /* clock_ns is set */
    int speaking;                                       /* a viseme holds the mouth */
} view_mouth;

struct rf_view {
    rf_view_options opt; /* strings owned below; camera and calibration not kept */
    char *avatar_path, *map_path;
    view_gl *gl;
    rf_rig rig; /* the Mecanim rig poses come on */
    int bone_head, bone_neck, bone_arm;
    avatar av;
    int have_avatar;
    av_poser poser;
    int have_poser;
    float hip_height; /* the avatar's, its units */
    /* the body */
    rf_solve_options solve;
    rf_solve_live *live; /* the live path's bone solve, made at the first body */
    rf_calibration cal;
    rf_quat world[RF_MAX_JOINTS]; /* the rig's posed world rotations */
    int posed;
    rf_vec3 root_ref, root_delta; /* the first root seen; the move since, avatar units */
    int has_ref;
    /* the face */
    rf_face_mapper *mapper;
    rf_take_meta face_in, face_out; /* the stream's channels, the mapped ones */
    int face_ready;
    float face_unit; /* mapped weight to 0..1 */
    view_link *links;
    size_t link_count;
    rf_frame face_frame; /* the last face sample, mapped */
    int have_face_frame;
    int tracked; /* face_frame holds a sample for the links */
    /* the speaking mouth */
    view_mouth mouth;
    view_link *mouth_links; /* channel: an rf_view_mouth shape; grouped by morph */
    size_t mouth_link_count;
    /* the camera */
    rf_vec3 cam_target;
    float cam_dist, cam_step;
};

/* Poses the avatar from a pose of rig (a Mecanim rig refitted to a
 * performer performer_scale times the default one). */
void rf__view_pose_rig(rf_view *v, const rf_rig *rig, const rf_pose *pose, float performer_scale);
/* Drives the morph targets from one face sample of a stream with meta. */
int rf__view_set_face(rf_view *v, const rf_take_meta *meta, const rf_face *face);

/* ---- viseme.c ---- */

/* Links from the avatar's morph rules whose source is a mouth channel to
 * their targets, grouped by target; *out is the caller's to free. */
int rf__mouth_links(view_link **out, size_t *count, const avatar *av);
void rf__mouth_init(view_mouth *m);
/* Takes viseme as the target from t_ns (advancing the blend to t_ns
 * first): 1 when that moved m->now, 0, or RF_EINVAL outside 0..21 (m
 * untouched). */
int rf__mouth_viseme(view_mouth *m, int viseme, int64_t t_ns);
/* Advances the blend to t_ns; 1 when m->now changed. */
int rf__mouth_advance(view_mouth *m, int64_t t_ns);
/* 1 while visemes have some of the mouth. */
int rf__mouth_active(const view_mouth *m);

#endif
