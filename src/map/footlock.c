/*
 * footlock.c - feet held where they stand during floor contacts, by
 * two-bone leg IK on a solved motion (footlock.h).
 */
#include "reflecta/footlock.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"
#include "reflecta/ground.h"
#include "reflecta/kinect.h"
#include "reflecta/skeleton.h"
#include "footlock_priv.h"

/* Metres (or m/s) that decide whether a contact is held (leg_locks). */
#define DRIFT        0.03f  /* a foot that moves further glides from place to place */
#define SCATTER      0.15f  /* one that strays this far from that is not held */
#define GLIDE_MAX    0.10f  /* nor one that would glide faster (m/s): a step */
#define OUT_OF_REACH 0.15f  /* nor a lock this far beyond the leg's reach */
#define SLIDE_US     250000 /* a sliding foot follows its mean over +-0.25 s */
#define DROP_SPAN    3      /* samples a root drop is smoothed over, either side */
#define PIVOT_FROM   0.01f  /* a foot out of reach rises flat this far, then lifts its heel */
void rf_footlock_options_init(rf_footlock_options *opt)
{
    opt->release = 4;
    opt->clearance = 0.0f;
    opt->max_shift = 0.0f;
    opt->max_off_floor = 0.10f;
    opt->max_drop = 0.10f;
    opt->heel_lift = 0.045f;
}

void rf_footlock_contacts(uint8_t *out, const rf_motion *m, const rf_take *take)
{
    size_t i = 0;
    memset(out, 0, m->count);
    for (size_t f = 0; f < take->count && i < m->count; f++) {
        const rf_frame *fr = &take->frames[f];
        if (!(fr->flags & RF_FRAME_BODY))
            continue;
        for (uint32_t b = 0; b < fr->body_count; b++) {
            if (fr->bodies[b].id != m->body_id)
                continue;
            while (i < m->count && m->t_us[i] < fr->t_us)
                i++;
            if (i < m->count && m->t_us[i] == fr->t_us)
                out[i] = fr->bodies[b].contact;
            break;
        }
    }
}

static int find_joint_bone(const rf_rig *rig, int joint)
{
    for (size_t i = 0; i < rig->count; i++)
        if (rig->bones[i].joint == joint)
            return (int)i;
    return -1;
}

leg rf__footlock_leg_of(const rf_rig *rig, int side)
{
    leg l = {-1, -1, -1, -1, 0, 0};
    if (!rig->kinect)
        return l;
    int hip = side == RF_LEFT ? RF_KJ_HIP_LEFT : RF_KJ_HIP_RIGHT;
    int up = rf_rig_bone_for_joint(rig, hip);
    int low = rf_rig_bone_for_joint(rig, hip + 1);
    int foot = rf_rig_bone_for_joint(rig, hip + 2);
    int toe = find_joint_bone(rig, hip + 3);
    if (up <= 0 || low < 0 || foot < 0 || toe < 0 || rig->bones[low].parent != up ||
        rig->bones[foot].parent != low || rig->bones[toe].parent != foot)
        return l;
    l.up = up;
    l.low = low;
    l.foot = foot;
    l.toe = toe;
    l.a = rf_vec3_length(rig->bones[low].offset);
    l.b = rf_vec3_length(rig->bones[foot].offset);
    return l;
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

static float percentile(float *v, size_t n, float q)
{
    qsort(v, n, sizeof *v, cmp_float);
    size_t k = (size_t)(q * (float)(n - 1) + 0.5f);
    return v[k < n ? k : n - 1];
}

static void fk_sample(const rf_motion *m, size_t i, rf_pose *pose, rf_vec3 *wp, rf_quat *wr)
{
    rf_motion_pose(m, i, pose);
    rf_rig_fk(&m->rig, pose, wp, wr);
}

/* The smallest t >= 0 with |D + up t| = r, from dn = D . up and
 * disc = dn^2 - |D|^2 + r^2 >= 0: how far to raise a point straight up
 * to bring it to distance r. */
static float lift_root(float dn, float disc)
{
    float r = sqrtf(disc), t1 = -dn - r, t2 = -dn + r;
    return t1 >= 0 ? t1 : t2 > 0 ? t2 : 0.0f;
}

int rf__footlock_pivot_ankle(rf_vec3 *ankle, rf_vec3 H, float reach, rf_vec3 P, float len,
                             rf_vec3 up)
{
    rf_vec3 f = rf_vec3_sub(P, *ankle);
    f = rf_vec3_sub(f, rf_vec3_scale(up, rf_vec3_dot(f, up)));
    if (!(len > 1e-4f) || rf_vec3_length(f) < 1e-4f)
        return 0;
    f = rf_vec3_normalize(f);
    rf_vec3 side = rf_vec3_cross(up, f), hp = rf_vec3_sub(H, P), ap = rf_vec3_sub(*ankle, P);
    float off = rf_vec3_dot(hp, side), r2 = reach * reach - off * off;
    /* In the plane: x along f, y along up, the toe at the origin. */
    float hx = rf_vec3_dot(hp, f), hy = rf_vec3_dot(hp, up), d = sqrtf(hx * hx + hy * hy);
    if (r2 <= 0 || d < 1e-6f)
        return 0;
    float r = sqrtf(r2);
    if (d > len + r || d < fabsf(len - r))
        return 0;
    float a = (len * len - r2 + d * d) / (2 * d), hh = len * len - a * a;
    hh = hh > 0 ? sqrtf(hh) : 0;
    float bx = a * hx / d, by = a * hy / d, px = -hy / d, py = hx / d;
    float ax = rf_vec3_dot(ap, f), ay = rf_vec3_dot(ap, up);
    float x1 = bx + hh * px, y1 = by + hh * py, x2 = bx - hh * px, y2 = by - hh * py;
    int first = (x1 - ax) * (x1 - ax) + (y1 - ay) * (y1 - ay) <=
                (x2 - ax) * (x2 - ax) + (y2 - ay) * (y2 - ay);
    float x = first ? x1 : x2, y = first ? y1 : y2;
    *ankle = rf_vec3_add(P, rf_vec3_add(rf_vec3_scale(f, x), rf_vec3_scale(up, y)));
    return 1;
}

/* Two-bone IK of leg l of sample i towards s->target, s->target_rot. */
void rf__footlock_ik(const rf_rig *rig, rf_quat *local, const leg *l, const leg_sample *s,
                     const rf_vec3 *wp, const rf_quat *wr, rf_vec3 up)
{
    rf_vec3 H = wp[l->up], K = wp[l->low], A = wp[l->foot];
    rf_quat Wp = wr[rig->bones[l->up].parent], Wu = wr[l->up], Wl = wr[l->low];
    float a = l->a, b = l->b;
    /* Out of reach: the heel lifts about the toe, which stays where the
     * lock puts it (rf__footlock_pivot_ankle), rather than the ankle sliding towards
     * the hip; where even the toe is out of reach, the ankle rises
     * straight above its target. */
    rf_vec3 goal = s->target, D = rf_vec3_sub(goal, H), toe_at = goal;
    float reach = REACH * (a + b), dn = rf_vec3_dot(D, up);
    float disc = dn * dn - rf_vec3_dot(D, D) + reach * reach;
    int pivot = 0;
    float rise = disc >= 0 ? lift_root(dn, disc) : INFINITY;
    if (rf_vec3_length(D) > reach && rise > PIVOT_FROM) {
        /* the foot raised PIVOT_FROM, then the heel about the toe */
        rf_vec3 low = rf_vec3_add(goal, rf_vec3_scale(up, PIVOT_FROM));
        toe_at = rf_vec3_add(low, rf_quat_rotate(s->target_rot, rig->bones[l->toe].offset));
        rf_vec3 g = low;
        pivot = rf__footlock_pivot_ankle(&g, H, reach, toe_at,
                                         rf_vec3_length(rig->bones[l->toe].offset), up);
        /* never a heel swung down below its lock (a hip behind the foot) */
        if (pivot && rf_vec3_dot(rf_vec3_sub(g, low), up) < -1e-3f)
            pivot = 0;
        if (pivot)
            goal = g;
    }
    if (rf_vec3_length(D) > reach && !pivot && disc >= 0)
        goal = rf_vec3_add(goal, rf_vec3_scale(up, rise));
    rf_vec3 ht = rf_vec3_sub(goal, H);
    float c = rf_vec3_length(ht);
    if (!(c > 1e-6f) || a < 1e-6f || b < 1e-6f)
        return;
    rf_vec3 u = rf_vec3_scale(ht, 1.0f / c);
    float cmin = fabsf(a - b) + 1e-4f, cmax = REACH * (a + b);
    c = c < cmin ? cmin : c > cmax ? cmax : c;
    rf_vec3 T = rf_vec3_add(H, rf_vec3_scale(u, c));
    /* The bending direction: where the knee is off the hip-ankle line, else
     * the knee's forward (+Z of the upper leg, knees bend forward). */
    rf_vec3 ha = rf_vec3_sub(A, H), hk = rf_vec3_sub(K, H);
    float hal = rf_vec3_length(ha);
    rf_vec3 pole = rf_quat_rotate(Wu, rf_vec3_make(0, 0, 1));
    if (hal > 1e-6f) {
        rf_vec3 ua = rf_vec3_scale(ha, 1.0f / hal);
        rf_vec3 off = rf_vec3_sub(hk, rf_vec3_scale(ua, rf_vec3_dot(hk, ua)));
        if (rf_vec3_length(off) > 0.02f * a)
            pole = off;
    }
    rf_vec3 v = rf_vec3_sub(pole, rf_vec3_scale(u, rf_vec3_dot(pole, u)));
    if (rf_vec3_length(v) < 1e-6f)
        return;
    v = rf_vec3_normalize(v);
    float ca = (a * a + c * c - b * b) / (2 * a * c);
    ca = ca < -1 ? -1 : ca > 1 ? 1 : ca;
    float sa = sqrtf(1 - ca * ca);
    rf_vec3 K2 = rf_vec3_add(H, rf_vec3_add(rf_vec3_scale(u, a * ca), rf_vec3_scale(v, a * sa)));
    rf_quat d1 = rf_quat_from_to(hk, rf_vec3_sub(K2, H));
    rf_quat Wu2 = rf_quat_normalize(rf_quat_mul(d1, Wu));
    rf_vec3 A1 = rf_vec3_add(K2, rf_quat_rotate(d1, rf_vec3_sub(A, K)));
    rf_quat d2 = rf_quat_from_to(rf_vec3_sub(A1, K2), rf_vec3_sub(T, K2));
    rf_quat Wl2 = rf_quat_normalize(rf_quat_mul(d2, rf_quat_mul(d1, Wl)));
    local[l->up] = rf_quat_normalize(rf_quat_mul(rf_quat_conjugate(Wp), Wu2));
    local[l->low] = rf_quat_normalize(rf_quat_mul(rf_quat_conjugate(Wu2), Wl2));
    /* An ankle the leg cannot reach: the heel lifts, the toe stays where
     * the lock puts it across the floor (raised straight up as little as
     * the foot's length needs). */
    rf_quat foot = s->target_rot;
    if (pivot) {
        rf_vec3 off = rf_quat_rotate(foot, rig->bones[l->toe].offset), to = rf_vec3_sub(toe_at, T);
        if (rf_vec3_length(to) > 1e-4f && rf_vec3_length(off) > 1e-4f)
            foot = rf_quat_normalize(rf_quat_mul(rf_quat_from_to(off, to), foot));
    } else if (rf_vec3_distance(T, s->target) > 1e-3f) {
        rf_vec3 off = rf_quat_rotate(foot, rig->bones[l->toe].offset);
        float len = rf_vec3_length(off);
        rf_vec3 toe = rf_vec3_add(s->target, off), Dt = rf_vec3_sub(toe, T);
        float tn = rf_vec3_dot(Dt, up), td = tn * tn - rf_vec3_dot(Dt, Dt) + len * len;
        if (td >= 0)
            toe = rf_vec3_add(toe, rf_vec3_scale(up, lift_root(tn, td)));
        rf_vec3 to = rf_vec3_sub(toe, T);
        if (rf_vec3_length(to) > 1e-4f && len > 1e-4f)
            foot = rf_quat_normalize(rf_quat_mul(rf_quat_from_to(off, to), foot));
    }
    local[l->foot] = rf_quat_normalize(rf_quat_mul(rf_quat_conjugate(Wl2), foot));
}

/* The lowest height of a foot with its ankle at p turned by r. */
float rf__footlock_foot_low(const floor_ctx *fc, const rf_rig *rig, const leg *l, rf_vec3 p,
                            rf_quat r)
{
    float ha = height(fc, p);
    float ht = height(fc, rf_vec3_add(p, rf_quat_rotate(r, rig->bones[l->toe].offset)));
    return ha < ht ? ha : ht;
}

/* The median across the floor of the ankles of n leg samples. */
static rf_vec3 floor_median(const floor_ctx *fc, const leg_sample *s, size_t n, float *tmp)
{
    float med[3];
    for (int c = 0; c < 3; c++) {
        for (size_t i = 0; i < n; i++) {
            rf_vec3 q = on_floor(fc, s[i].ankle);
            tmp[i] = c == 0 ? q.x : c == 1 ? q.y : q.z;
        }
        med[c] = percentile(tmp, n, 0.5f);
    }
    return on_floor(fc, rf_vec3_make(med[0], med[1], med[2]));
}

/* A lock's place across the floor: p0 until sample i0, p1 from i1, in
 * between at an even pace; or, with path, path[i - a] for the run's
 * samples a..b (the nearest end outside). */
typedef struct {
    rf_vec3 p0, p1;
    size_t i0, i1;
    const rf_vec3 *path;
    size_t a, b;
} glide;

static rf_vec3 glide_at(const glide *g, size_t i)
{
    if (g->path)
        return g->path[(i < g->a ? g->a : i > g->b ? g->b : i) - g->a];
    if (i <= g->i0 || g->i1 <= g->i0)
        return i <= g->i0 ? g->p0 : g->p1;
    if (i >= g->i1)
        return g->p1;
    return rf_vec3_lerp(g->p0, g->p1, (float)(i - g->i0) / (float)(g->i1 - g->i0));
}

/* A sliding foot's path: the mean across the floor of the solved ankles
 * within SLIDE_US of each sample of the run a..b, into path[0..b-a]. */
static void slide_path(const rf_motion *m, const floor_ctx *fc, const leg_sample *s, size_t a,
                       size_t b, rf_vec3 *path)
{
    size_t lo = a, hi = a;
    rf_vec3 sum = rf_vec3_make(0, 0, 0);
    for (size_t i = a; i <= b; i++) {
        while (hi <= b && m->t_us[hi] - m->t_us[i] <= SLIDE_US)
            sum = rf_vec3_add(sum, on_floor(fc, s[hi++].ankle));
        while (m->t_us[i] - m->t_us[lo] > SLIDE_US)
            sum = rf_vec3_sub(sum, on_floor(fc, s[lo++].ankle));
        path[i - a] = rf_vec3_scale(sum, 1.0f / (float)(hi - lo));
    }
}

/* A contact run a..b not held: its bits go (the take's contacts are what
 * the export locked); the next run's search starts after it. */
static size_t drop_run(uint8_t *contact, size_t a, size_t b, uint8_t bit)
{
    for (size_t i = a; i <= b; i++)
        contact[i] &= (uint8_t)~bit;
    return b + 1;
}

/* Locks of the contact runs of one leg: fills w, target, target_rot. */
static int leg_locks(const rf_motion *m, const leg *l, uint8_t *contact, uint8_t bit,
                     const floor_ctx *fc, int release, float clearance, float max_off,
                     leg_sample *s)
{
    size_t n = m->count;
    float *tmp = malloc((n ? n : 1) * 2 * sizeof *tmp);
    rf_vec3 *path = malloc((n ? n : 1) * sizeof *path);
    if (!tmp || !path) {
        free(tmp);
        free(path);
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the foot lock");
    }
    for (size_t i = 0; i < n; i++) {
        s[i].w = 0;
        s[i].target = s[i].ankle;
        s[i].target_rot = s[i].foot_rot;
    }
    for (size_t a = 0; a < n;) {
        if (!(contact[a] & bit)) {
            a++;
            continue;
        }
        size_t b = a;
        while (b + 1 < n && (contact[b + 1] & bit))
            b++;
        size_t k = b - a + 1;
        /* Where: the median across the floor; a foot that slides in the
         * capture (the median of the contact's last third more than DRIFT
         * from that of its first: noise does not move the medians, a slide
         * does) follows its mean over +-SLIDE_US instead (slide_path), so
         * the noise of the solve goes and the slide stays. A contact a
         * tenth of which strays more than SCATTER from that, or that would
         * glide faster than GLIDE_MAX (a step, not a stance), is not held
         * (only kept out of the floor). */
        size_t third = k >= 6 ? k / 3 : k;
        glide g = {floor_median(fc, s + a, third, tmp),
                   floor_median(fc, s + a + (k - third), third, tmp),
                   a + third / 2,
                   b - third / 2,
                   NULL,
                   a,
                   b};
        float moved = rf_vec3_distance(g.p0, g.p1);
        double dur = (double)(m->t_us[g.i1] - m->t_us[g.i0]) * 1e-6;
        if (moved <= DRIFT) {
            g.p0 = g.p1 = floor_median(fc, s + a, k, tmp);
        } else {
            slide_path(m, fc, s, a, b, path);
            g.path = path;
        }
        for (size_t i = 0; i < k; i++)
            tmp[i] = rf_vec3_distance(on_floor(fc, s[a + i].ankle), glide_at(&g, a + i));
        if (percentile(tmp, k, 0.9f) > SCATTER ||
            (moved > DRIFT && !(dur > 0 && moved / dur <= GLIDE_MAX))) {
            a = drop_run(contact, a, b, bit);
            continue;
        }
        /* The foot's turn: that of the sample whose toe points nearest the
         * median toe direction (means of rotations with a free twist can
         * point the toe anywhere). */
        rf_vec3 toe_off = m->rig.bones[l->toe].offset, med_toe;
        float mt[3];
        for (int c = 0; c < 3; c++) {
            for (size_t i = 0; i < k; i++) {
                rf_vec3 v = rf_quat_rotate(s[a + i].foot_rot, toe_off);
                tmp[i] = c == 0 ? v.x : c == 1 ? v.y : v.z;
            }
            mt[c] = percentile(tmp, k, 0.5f);
        }
        med_toe = rf_vec3_make(mt[0], mt[1], mt[2]);
        size_t best = a;
        float best_d = INFINITY;
        for (size_t i = a; i <= b; i++) {
            float dd = rf_vec3_distance(rf_quat_rotate(s[i].foot_rot, toe_off), med_toe);
            if (dd < best_d) {
                best_d = dd;
                best = i;
            }
        }
        /* How high: the ankle as solved (a low percentile: the sensor's
         * SpineBase rising lifts the solved feet), the lowest point of the
         * foot as solved but not below the floor; the toe pitched so that
         * both hold. */
        for (size_t i = 0; i < k; i++)
            tmp[i] = height(fc, s[a + i].ankle);
        float ank_h = percentile(tmp, k, 0.2f);
        for (size_t i = 0; i < k; i++)
            tmp[i] = rf__footlock_foot_low(fc, &m->rig, l, s[a + i].ankle, s[a + i].foot_rot);
        float low = percentile(tmp, k, 0.2f);
        if (low > max_off) { /* the solved foot does not stand there: no lock */
            a = drop_run(contact, a, b, bit);
            continue;
        }
        low = low < clearance ? clearance : low;
        ank_h = ank_h < low ? low : ank_h;
        rf_quat rot = s[best].foot_rot;
        rf_vec3 v = rf_quat_rotate(rot, toe_off);
        float len = rf_vec3_length(v), vn = rf_vec3_dot(v, fc->n);
        rf_vec3 vh = rf_vec3_sub(v, rf_vec3_scale(fc->n, vn));
        float want_n = low - ank_h; /* the toe this far above the ankle (<= 0) */
        if (fabsf(want_n - vn) > 1e-4f && len > 1e-4f && rf_vec3_length(vh) > 1e-4f) {
            want_n = want_n < -len ? -len : want_n;
            float hl = sqrtf(len * len - want_n * want_n);
            rf_vec3 v2 =
                rf_vec3_add(rf_vec3_scale(rf_vec3_normalize(vh), hl), rf_vec3_scale(fc->n, want_n));
            rot = rf_quat_normalize(rf_quat_mul(rf_quat_from_to(v, v2), rot));
        }
        float toe_h = ank_h + rf_vec3_dot(rf_quat_rotate(rot, toe_off), fc->n);
        float lift = ank_h + (toe_h < low ? low - toe_h : 0);
        /* A lock the leg cannot reach from where the solve puts the hip
         * (legs the sensor guessed, folded away from the floor) is not
         * held: the foot would be dragged after the hip. */
        for (size_t i = 0; i < k; i++) {
            rf_vec3 at = rf_vec3_add(glide_at(&g, a + i), rf_vec3_scale(fc->n, lift));
            tmp[i] = rf_vec3_distance(s[a + i].hip, at) - (l->a + l->b);
        }
        if (percentile(tmp, k, 0.9f) > OUT_OF_REACH) {
            a = drop_run(contact, a, b, bit);
            continue;
        }
        /* Blend in over `release` samples before, out over as many after;
         * held as much as the solved ankle stays near (soft_hold). */
        size_t from = a >= (size_t)release ? a - (size_t)release : 0;
        size_t to = b + (size_t)release < n ? b + (size_t)release : n - 1;
        float *hold = tmp + n; /* from..to */
        for (size_t i = from; i <= to; i++) {
            /* the solved ankle's mean over +-SOFT_SPAN samples: noise
             * does not move it much, a step does */
            size_t p = i > from + SOFT_SPAN ? i - SOFT_SPAN : from;
            size_t q = i + SOFT_SPAN < to ? i + SOFT_SPAN : to;
            rf_vec3 mean = rf_vec3_make(0, 0, 0);
            for (size_t j = p; j <= q; j++)
                mean = rf_vec3_add(mean, s[j].ankle);
            mean = rf_vec3_scale(mean, 1.0f / (float)(q - p + 1));
            hold[i - from] = soft_hold(fc, mean, glide_at(&g, i));
        }
        /* Only a foot that arrives late or leaves early lets go: from the
         * middle of the run outwards the hold is the most it is anywhere
         * nearer that end (a dip the foot comes back from is noise). */
        size_t mid = (a + b) / 2 - from, last = to - from;
        for (size_t i = 1; i <= mid; i++)
            hold[i] = hold[i] > hold[i - 1] ? hold[i] : hold[i - 1];
        for (size_t i = last; i-- > mid;)
            hold[i] = hold[i] > hold[i + 1] ? hold[i] : hold[i + 1];
        for (size_t i = from; i <= to; i++) {
            float w = hold[i - from];
            if (i < a)
                w *= smoothstep((float)(release + 1 - (int)(a - i)) / (float)(release + 1));
            else if (i > b)
                w *= smoothstep((float)(release + 1 - (int)(i - b)) / (float)(release + 1));
            if (w <= s[i].w)
                continue;
            s[i].w = w;
            rf_vec3 lock = rf_vec3_add(glide_at(&g, i), rf_vec3_scale(fc->n, lift));
            s[i].target = rf_vec3_lerp(s[i].ankle, lock, w);
            s[i].target_rot = rf_quat_slerp(s[i].foot_rot, rot, w);
        }
        a = b + 1;
    }
    free(tmp);
    free(path);
    return 0;
}

/* The root lowering that lets the leg reach its target from hip H. */
static float reach_drop(const floor_ctx *fc, rf_vec3 H, rf_vec3 T, float reach)
{
    rf_vec3 D = rf_vec3_sub(H, T);
    float d2 = rf_vec3_dot(D, D), r2 = reach * reach;
    if (d2 <= r2)
        return 0.0f;
    float an = rf_vec3_dot(D, fc->n);
    float disc = an * an - (d2 - r2);
    if (disc < 0)
        return an > 0 ? an : 0.0f;
    float drop = an - sqrtf(disc);
    return drop > 0 ? drop : 0.0f;
}

/* How far the heel of leg sample ls lifts about its toe (rf__footlock_pivot_ankle)
 * with the hip lowered by d: the ankle's height above its lock's. */
static float heel_at(const floor_ctx *fc, const rf_rig *rig, const leg *l, const leg_sample *ls,
                     float reach, float d)
{
    rf_vec3 H = rf_vec3_sub(ls->hip, rf_vec3_scale(fc->n, d)), D = rf_vec3_sub(ls->target, H);
    if (rf_vec3_length(D) <= reach)
        return 0.0f;
    float dn = rf_vec3_dot(D, fc->n), disc = dn * dn - rf_vec3_dot(D, D) + reach * reach;
    float rise = disc >= 0 ? lift_root(dn, disc) : INFINITY;
    if (rise <= PIVOT_FROM)
        return rise;
    rf_vec3 A = rf_vec3_add(ls->target, rf_vec3_scale(fc->n, PIVOT_FROM)), low = A;
    rf_vec3 off = rf_quat_rotate(ls->target_rot, rig->bones[l->toe].offset);
    if (!rf__footlock_pivot_ankle(&A, H, reach, rf_vec3_add(low, off), rf_vec3_length(off),
                                  fc->n) ||
        height(fc, A) < height(fc, low) - 1e-3f)
        return rise;
    return height(fc, A) - height(fc, ls->target);
}

/* The least root drop (at most full, which lets the leg reach its lock)
 * that keeps the heel within lift of its lock: bisection. */
static float heel_drop(const floor_ctx *fc, const rf_rig *rig, const leg *l, const leg_sample *ls,
                       float reach, float full, float lift)
{
    if (heel_at(fc, rig, l, ls, reach, 0) <= lift)
        return 0.0f;
    float lo = 0, hi = full;
    for (int it = 0; it < 16; it++) {
        float mid = 0.5f * (lo + hi);
        if (heel_at(fc, rig, l, ls, reach, mid) <= lift)
            hi = mid;
        else
            lo = mid;
    }
    return hi;
}

/* The root's drop where only reach needs it: drop[n..2n) the need of each
 * sample (capped at max), its running maximum over +-DROP_SPAN samples
 * averaged over as many (never below the need, no step) into drop[2n..3n). */
static void reach_only(float *drop, size_t n, float max)
{
    float *need = drop + n, *out = drop + 2 * n, *peak = drop;
    for (size_t i = 0; i < n; i++) {
        float v = 0;
        for (long d = -DROP_SPAN; d <= DROP_SPAN; d++) {
            long j = (long)i + d;
            if (j >= 0 && j < (long)n && need[j] > v)
                v = need[j];
        }
        peak[i] = v > max ? max : v;
    }
    for (size_t i = 0; i < n; i++) {
        double sum = 0;
        for (long d = -DROP_SPAN; d <= DROP_SPAN; d++) {
            long j = (long)i + d;
            sum += peak[j < 0 ? 0 : j >= (long)n ? (long)n - 1 : j];
        }
        out[i] = (float)(sum / (2 * DROP_SPAN + 1));
    }
}

/* The signed shift of the root along -n that puts hip H at distance ext
 * from T (the nearer solution), 0 when none. */
static float root_shift(const floor_ctx *fc, rf_vec3 H, rf_vec3 T, float ext)
{
    rf_vec3 D = rf_vec3_sub(H, T);
    float an = rf_vec3_dot(D, fc->n);
    float disc = an * an - (rf_vec3_dot(D, D) - ext * ext);
    if (disc < 0)
        return an;
    float r = sqrtf(disc);
    float d1 = an - r, d2 = an + r;
    return fabsf(d1) < fabsf(d2) ? d1 : d2;
}

int rf_footlock_apply(rf_motion *m, uint8_t *contact, int mirror, const float plane[4],
                      const rf_footlock_options *opt, rf_footlock_stats *stats)
{
    rf_footlock_options o;
    rf_footlock_stats st;
    memset(&st, 0, sizeof st);
    if (opt)
        o = *opt;
    else
        rf_footlock_options_init(&o);
    if (stats)
        *stats = st;
    size_t n = m->count;
    leg legs[2] = {rf__footlock_leg_of(&m->rig, RF_LEFT), rf__footlock_leg_of(&m->rig, RF_RIGHT)};
    if (n == 0 || (legs[0].up < 0 && legs[1].up < 0))
        return 0;
    floor_ctx fc = {plane, rf_vec3_make(plane[0], plane[1], plane[2])};
    leg_sample *s = malloc(2 * n * sizeof *s);
    float *drop = calloc(3 * n, sizeof *drop);
    rf_vec3 *wp = malloc(RF_MAX_JOINTS * sizeof *wp);
    rf_quat *wr = malloc(RF_MAX_JOINTS * sizeof *wr);
    rf_pose *pose = malloc(sizeof *pose);
    int err = 0;
    if (!s || !drop || !wp || !wr || !pose) {
        err = rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the foot lock");
        goto out;
    }
    /* 1. FK of the legs as solved. */
    for (size_t i = 0; i < n; i++) {
        fk_sample(m, i, pose, wp, wr);
        for (int k = 0; k < 2; k++) {
            if (legs[k].up < 0)
                continue;
            leg_sample *ls = &s[k * n + i];
            ls->ankle = wp[legs[k].foot];
            ls->hip = wp[legs[k].up];
            ls->foot_rot = wr[legs[k].foot];
        }
    }
    /* 2. The locks; the rig's left leg is the performer's right when mirrored. */
    for (int k = 0; k < 2; k++) {
        if (legs[k].up < 0)
            continue;
        int perf = mirror ? 1 - k : k;
        uint8_t bit = perf == RF_LEFT ? RF_CONTACT_LEFT : RF_CONTACT_RIGHT;
        if ((err = leg_locks(m, &legs[k], contact, bit, &fc, o.release, o.clearance,
                             o.max_off_floor, &s[k * n])) < 0)
            goto out;
    }
    /* 3. Move the root along the floor's normal. By default (max_shift 0)
     * only where a locked leg cannot reach its lock with the heel within
     * heel_lift (heel_drop), smoothed (reach_only), at most max_drop.
     * With max_shift (--plant-feet): so that each locked leg keeps the
     * extension it was solved with (the knee as it bends in the data, the
     * error going to the root rather than to a knee bent far forward): the
     * deeper of the two legs' needs, weighted by the lock, averaged over
     * +-release samples, and never less than what lets a locked leg reach
     * at all. */
    for (size_t i = 0; i < n; i++) {
        int any = 0;
        float want = 0, need = 0;
        for (int k = 0; k < 2; k++) {
            const leg_sample *ls = &s[k * n + i];
            if (legs[k].up < 0 || ls->w <= 0)
                continue;
            float full = REACH * (legs[k].a + legs[k].b);
            float ext = rf_vec3_distance(ls->hip, ls->ankle);
            ext = ext > full ? full : ext;
            float d = ls->w * root_shift(&fc, ls->hip, ls->target, ext);
            want = !any || d > want ? d : want;
            float nd = reach_drop(&fc, ls->hip, ls->target, full);
            if (o.max_shift <= 0 && nd > 0)
                nd = heel_drop(&fc, &m->rig, &legs[k], ls, full, nd, o.heel_lift);
            need = nd > need ? nd : need;
            any = 1;
        }
        drop[i] = want;
        drop[n + i] = need;
    }
    int r = o.release > 0 ? o.release : 1;
    if (o.max_shift <= 0 && o.max_drop > 0)
        reach_only(drop, n, o.max_drop);
    for (size_t i = 0; o.max_shift > 0 && i < n; i++) {
        double sum = 0;
        for (int d = -r; d <= r; d++) {
            long j = (long)i + d;
            j = j < 0 ? 0 : j >= (long)n ? (long)n - 1 : j;
            sum += drop[(size_t)j];
        }
        float v = (float)(sum / (2 * r + 1));
        v = drop[n + i] > 0 && v < drop[n + i] ? drop[n + i] : v;
        drop[2 * n + i] = v > o.max_shift ? o.max_shift : v < -o.max_shift ? -o.max_shift : v;
    }
    for (size_t i = 0; i < n; i++) {
        float d = drop[2 * n + i];
        if (d == 0)
            continue;
        m->root[i] = rf_vec3_sub(m->root[i], rf_vec3_scale(fc.n, d));
        st.lowered++;
        st.max_lower = fabsf(d) > st.max_lower ? fabsf(d) : st.max_lower;
    }
    /* 4. IK: locked legs to their targets, any foot out of the floor. */
    for (size_t i = 0; i < n; i++) {
        fk_sample(m, i, pose, wp, wr);
        int changed = 0;
        for (int k = 0; k < 2; k++) {
            const leg *l = &legs[k];
            if (l->up < 0)
                continue;
            leg_sample ls = s[k * n + i];
            if (ls.w <= 0) {
                ls.target = wp[l->foot];
                ls.target_rot = wr[l->foot];
            }
            float low = rf__footlock_foot_low(&fc, &m->rig, l, ls.target, ls.target_rot);
            int lift = low < o.clearance - 1e-5f;
            if (lift) {
                ls.target = rf_vec3_add(ls.target, rf_vec3_scale(fc.n, o.clearance - low));
                st.lifted++;
            }
            if (ls.w > 0)
                st.locked++;
            if (ls.w <= 0 && !lift)
                continue;
            if (changed)
                fk_sample(m, i, pose, wp, wr);
            rf__footlock_ik(&m->rig, m->local + i * m->rig.count, l, &ls, wp, wr, fc.n);
            changed = 1;
        }
    }
out:
    free(s);
    free(drop);
    free(wp);
    free(wr);
    free(pose);
    if (stats && err == 0)
        *stats = st;
    return err;
}
