/*
 * ground.c - the floor of a take and the feet's contacts with it
 * (ground.h).
 */
#include "reflecta/ground.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"
#include "reflecta/kinect.h"
#include "ground_priv.h"

#define FIT_MIN_FEET     5
#define FIT_UP_MAX_DEG   30.0  /* a body up further from the camera's +Y is not trusted */
#define FIT_TILT_DEG     12.0  /* a plane through the feet may turn the normal this much */
#define FIT_SPREAD_M     0.25  /* feet spread over this to fit a plane through them */
#define FIT_CELL_M       0.25f /* cells of floor for that plane */
#define FIT_CELL_MIN     5     /* foot samples a cell needs */
#define FIT_CELL_SCALE_M 0.03  /* the plane's robust scale */
#define FIT_CELL_RIDGE_M 0.15  /* spreads much under this leave up's tilt */
#define FIT_LEG_EXTENDED 0.6   /* of a leg's length from hip to ankle (leg_folded) */

/* ---- the floor ---- */

struct rf_floor_fit {
    rf_vec3 *feet; /* tracked foot joint positions */
    size_t nfeet, capfeet;
    rf_vec3 *guess; /* inferred ones, used only without enough tracked */
    size_t nguess, capguess;
    rf_vec3 *ups; /* body up directions: SpineShoulder - mid ankles */
    size_t nups, capups;
};

int rf_floor_fit_create(rf_floor_fit **out)
{
    *out = calloc(1, sizeof **out);
    return *out ? 0 : rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the floor");
}

void rf_floor_fit_free(rf_floor_fit *fit)
{
    if (!fit)
        return;
    free(fit->feet);
    free(fit->guess);
    free(fit->ups);
    free(fit);
}

static int push(rf_vec3 **arr, size_t *n, size_t *cap, rf_vec3 v)
{
    if (*n == *cap) {
        size_t nc = *cap ? 2 * *cap : 256;
        rf_vec3 *p = realloc(*arr, nc * sizeof *p);
        if (!p)
            return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the floor");
        *arr = p;
        *cap = nc;
    }
    (*arr)[(*n)++] = v;
    return 0;
}

static int joint_ok(const rf_joint *j)
{
    return j->state != RF_TRACK_NOT_TRACKED && rf_vec3_is_finite(j->pos);
}

/* A leg whose ankle is nearer its hip than FIT_LEG_EXTENDED of the leg's
 * length: bent far (a squat) or folded up by the sensor when the legs are
 * out of view, which Kinect v2 may still call Tracked. Its foot says
 * nothing about the floor. foot: RF_KJ_FOOT_LEFT or _RIGHT. */
static int leg_folded(const rf_joint *j, int foot)
{
    const rf_joint *hip = &j[foot - 3], *knee = &j[foot - 2], *ankle = &j[foot - 1];
    if (!joint_ok(hip) || !joint_ok(knee) || !joint_ok(ankle))
        return 0;
    float len = rf_vec3_distance(hip->pos, knee->pos) + rf_vec3_distance(knee->pos, ankle->pos);
    return rf_vec3_distance(hip->pos, ankle->pos) < FIT_LEG_EXTENDED * len;
}

int rf_floor_fit_add(rf_floor_fit *fit, const rf_frame *frame, const rf_take_meta *meta)
{
    if (meta->joint_set != RF_JOINTS_KINECT2 || !(frame->flags & RF_FRAME_BODY))
        return 0;
    for (uint32_t b = 0; b < frame->body_count; b++) {
        const rf_joint *j = frame->bodies[b].joints;
        if (frame->bodies[b].state == RF_TRACK_NOT_TRACKED)
            continue;
        static const int feet[2] = {RF_KJ_FOOT_LEFT, RF_KJ_FOOT_RIGHT};
        for (int k = 0; k < 2; k++) {
            const rf_joint *fj = &j[feet[k]];
            if (!joint_ok(fj) || leg_folded(j, feet[k]))
                continue;
            int err = fj->state == RF_TRACK_TRACKED
                          ? push(&fit->feet, &fit->nfeet, &fit->capfeet, fj->pos)
                          : push(&fit->guess, &fit->nguess, &fit->capguess, fj->pos);
            if (err < 0)
                return RF_ENOMEM;
        }
        const rf_joint *ss = &j[RF_KJ_SPINE_SHOULDER], *al = &j[RF_KJ_ANKLE_LEFT],
                       *ar = &j[RF_KJ_ANKLE_RIGHT];
        if (ss->state == RF_TRACK_TRACKED && al->state == RF_TRACK_TRACKED &&
            ar->state == RF_TRACK_TRACKED) {
            rf_vec3 mid = rf_vec3_scale(rf_vec3_add(al->pos, ar->pos), 0.5f);
            rf_vec3 up = rf_vec3_sub(ss->pos, mid);
            if (rf_vec3_length(up) > 0.3f &&
                push(&fit->ups, &fit->nups, &fit->capups, rf_vec3_normalize(up)) < 0)
                return RF_ENOMEM;
        }
    }
    return 0;
}

size_t rf_floor_fit_count(const rf_floor_fit *fit)
{
    return fit->nfeet + fit->nguess;
}

static int cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* Median of each component (sorts a copy). */
static rf_vec3 median3(const rf_vec3 *v, size_t n, float *tmp)
{
    float out[3];
    for (int c = 0; c < 3; c++) {
        for (size_t i = 0; i < n; i++)
            tmp[i] = c == 0 ? v[i].x : c == 1 ? v[i].y : v[i].z;
        qsort(tmp, n, sizeof *tmp, cmp_float);
        out[c] = n % 2 ? tmp[n / 2] : 0.5f * (tmp[n / 2 - 1] + tmp[n / 2]);
    }
    return rf_vec3_make(out[0], out[1], out[2]);
}

/* The floor's height along up: the mean of the lowest 5-20% of the feet's
 * heights (robust to a few samples far below). */
static float low_height(const rf_vec3 *feet, size_t n, rf_vec3 up, float *tmp)
{
    for (size_t i = 0; i < n; i++)
        tmp[i] = rf_vec3_dot(up, feet[i]);
    qsort(tmp, n, sizeof *tmp, cmp_float);
    size_t a = n / 20, b = n / 5;
    if (b <= a)
        b = a + 1;
    double s = 0;
    for (size_t i = a; i < b; i++)
        s += tmp[i];
    return (float)(s / (double)(b - a));
}

/* A foot sample in the floor's cells (cell_plane). */
typedef struct {
    int cu, cv;    /* the cell */
    float u, v, w; /* across the floor, and up */
} cell_sample;

static int cmp_cell(const void *a, const void *b)
{
    const cell_sample *x = a, *y = b;
    if (x->cu != y->cu)
        return (x->cu > y->cu) - (x->cu < y->cu);
    if (x->cv != y->cv)
        return (x->cv > y->cv) - (x->cv < y->cv);
    return (x->w > y->w) - (x->w < y->w);
}

/* The determinant of a 3x3, expanded along its first row. */
static double det3(double m[3][3])
{
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

/*
 * The floor's normal from the feet's low samples where they cover an
 * area: the feet split into FIT_CELL_M cells across the floor (as up sees
 * it), each cell with FIT_CELL_MIN samples gives its low point (the 10th
 * percentile of its heights, at its samples' mean place), and a plane
 * w = a u + b v + c through those, robust (Cauchy, FIT_CELL_SCALE_M) and
 * ridge-damped, so that a direction the cells do not spread along keeps
 * up's tilt. 1 and *out, or 0 with fewer than 3 cells spread over
 * FIT_SPREAD_M; RF_ENOMEM.
 */
static int cell_plane(const rf_vec3 *feet, size_t n, rf_vec3 up, rf_vec3 *out)
{
    rf_vec3 e1 = fabsf(up.x) < 0.9f ? rf_vec3_make(1, 0, 0) : rf_vec3_make(0, 0, 1);
    e1 = rf_vec3_normalize(rf_vec3_sub(e1, rf_vec3_scale(up, rf_vec3_dot(e1, up))));
    rf_vec3 e2 = rf_vec3_cross(up, e1);
    cell_sample *cs = malloc((n ? n : 1) * sizeof *cs);
    double *cu = malloc((n ? n : 1) * 4 * sizeof *cu);
    if (!cs || !cu) {
        free(cs);
        free(cu);
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the floor");
    }
    for (size_t i = 0; i < n; i++) {
        cs[i].u = rf_vec3_dot(e1, feet[i]);
        cs[i].v = rf_vec3_dot(e2, feet[i]);
        cs[i].w = rf_vec3_dot(up, feet[i]);
        cs[i].cu = (int)floorf(cs[i].u / FIT_CELL_M);
        cs[i].cv = (int)floorf(cs[i].v / FIT_CELL_M);
    }
    qsort(cs, n, sizeof *cs, cmp_cell);
    /* One low point per cell: u, v, w, weight. */
    size_t nc = 0;
    for (size_t i = 0; i < n;) {
        size_t j = i;
        double su = 0, sv = 0;
        while (j < n && cs[j].cu == cs[i].cu && cs[j].cv == cs[i].cv) {
            su += cs[j].u;
            sv += cs[j].v;
            j++;
        }
        size_t k = j - i;
        if (k >= FIT_CELL_MIN) {
            cu[4 * nc] = su / (double)k;
            cu[4 * nc + 1] = sv / (double)k;
            cu[4 * nc + 2] = cs[i + k / 10].w; /* sorted by w within the cell */
            cu[4 * nc + 3] = sqrt((double)k);
            nc++;
        }
        i = j;
    }
    free(cs);
    double mu = 0, mv = 0, sw = 0;
    for (size_t c = 0; c < nc; c++) {
        mu += cu[4 * c + 3] * cu[4 * c];
        mv += cu[4 * c + 3] * cu[4 * c + 1];
        sw += cu[4 * c + 3];
    }
    double spread = 0;
    if (sw > 0) {
        mu /= sw;
        mv /= sw;
        for (size_t c = 0; c < nc; c++) {
            double du = cu[4 * c] - mu, dv = cu[4 * c + 1] - mv;
            double d = sqrt(du * du + dv * dv);
            spread = d > spread ? d : spread;
        }
    }
    if (nc < 3 || spread < FIT_SPREAD_M) {
        free(cu);
        return 0;
    }
    /* Weighted least squares on (du, dv, 1), ridge on the slopes,
     * reweighted for a robust fit. */
    double a = 0, b = 0, c0 = 0;
    for (int it = 0; it < 4; it++) {
        double m[3][3] = {{0}}, r[3] = {0};
        for (size_t c = 0; c < nc; c++) {
            double x[3] = {cu[4 * c] - mu, cu[4 * c + 1] - mv, 1.0};
            double e = cu[4 * c + 2] - (a * x[0] + b * x[1] + c0);
            double w = cu[4 * c + 3];
            if (it > 0)
                w /= 1.0 + e * e / (FIT_CELL_SCALE_M * FIT_CELL_SCALE_M);
            for (int p = 0; p < 3; p++) {
                r[p] += w * x[p] * cu[4 * c + 2];
                for (int q = 0; q < 3; q++)
                    m[p][q] += w * x[p] * x[q];
            }
        }
        double ridge = m[2][2] * FIT_CELL_RIDGE_M * FIT_CELL_RIDGE_M;
        m[0][0] += ridge;
        m[1][1] += ridge;
        /* Cramer's rule on the 3x3: column j replaced by r gives unknown j. */
        double det = det3(m), sol[3];
        if (!(fabs(det) > 1e-18))
            break;
        for (int j = 0; j < 3; j++) {
            double mj[3][3];
            memcpy(mj, m, sizeof mj);
            for (int p = 0; p < 3; p++)
                mj[p][j] = r[p];
            sol[j] = det3(mj) / det;
        }
        a = sol[0];
        b = sol[1];
        c0 = sol[2];
    }
    free(cu);
    /* w = a u + b v + c: the normal is up - a e1 - b e2. */
    *out = rf_vec3_normalize(
        rf_vec3_sub(up, rf_vec3_add(rf_vec3_scale(e1, (float)a), rf_vec3_scale(e2, (float)b))));
    return 1;
}

int rf_floor_fit_solve(const rf_floor_fit *fit, float plane[4])
{
    size_t n = fit->nfeet;
    const rf_vec3 *feet = fit->feet;
    if (n < FIT_MIN_FEET) {
        n = fit->nguess;
        feet = fit->guess;
    }
    if (n < FIT_MIN_FEET)
        return rf_error_set(RF_ENOTFOUND, NULL, 0, 0,
                            "too few foot samples (%zu) to find the floor", n);
    size_t tn = n > fit->nups ? n : fit->nups;
    float *tmp = malloc(tn * sizeof *tmp);
    if (!tmp)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the floor");
    rf_vec3 cam_up = rf_vec3_make(0, 1, 0), up = cam_up;
    if (fit->nups >= FIT_MIN_FEET) {
        rf_vec3 u = rf_vec3_normalize(median3(fit->ups, fit->nups, tmp));
        if (rf_vec3_dot(u, cam_up) > (float)cos(FIT_UP_MAX_DEG * RF_PI / 180.0))
            up = u;
    }
    float h = low_height(feet, n, up, tmp);
    /* Feet that cover an area: a plane through the low samples of each
     * patch of floor they stood on (cells across the floor; the body's up
     * may lean, and a small tilt lifts far feet by many centimetres). */
    rf_vec3 tilted;
    if (cell_plane(feet, n, up, &tilted) == 1 &&
        rf_vec3_dot(tilted, up) > (float)cos(FIT_TILT_DEG * RF_PI / 180.0)) {
        up = tilted;
        h = low_height(feet, n, up, tmp);
    }
    free(tmp);
    plane[0] = up.x;
    plane[1] = up.y;
    plane[2] = up.z;
    plane[3] = -h;
    return 0;
}

float rf_ground_height(const float plane[4], rf_vec3 p)
{
    return plane[0] * p.x + plane[1] * p.y + plane[2] * p.z + plane[3];
}

int rf_ground_floor(float plane[4], const rf_take *take)
{
    if (take->meta.joint_set != RF_JOINTS_KINECT2)
        return rf_error_set(RF_ENOTFOUND, NULL, 0, 0, "no floor for a take without Kinect feet");
    if (take->meta.has_floor) {
        memcpy(plane, take->meta.floor, 4 * sizeof *plane);
        return 1;
    }
    rf_floor_fit *fit;
    int err = rf_floor_fit_create(&fit);
    for (size_t f = 0; err == 0 && f < take->count; f++)
        err = rf_floor_fit_add(fit, &take->frames[f], &take->meta);
    if (err == 0)
        err = rf_floor_fit_solve(fit, plane);
    rf_floor_fit_free(fit);
    return err;
}

/* ---- contacts ---- */

void rf_contact_options_init(rf_contact_options *opt)
{
    opt->on_height = 0.06f;
    opt->off_height = 0.10f;
    opt->on_speed = 0.25f;
    opt->off_speed = 0.50f;
    opt->min_us = 100000;
}

#define CD_RING      16
#define CD_SLOTS     (2 * RF_MAX_BODIES)
#define CD_SPAN      100000 /* speed over the last 0.1 s */
#define CD_GAP_US    500000 /* a body unseen this long starts over */
#define CD_RISE      0.065f /* the Ankle above the Foot joint, m, until measured */
#define CD_RISE_RATE 0.05f  /* how fast its measure follows */

typedef struct {
    uint64_t id;
    int used;
    int64_t t[CD_RING];
    rf_vec3 p[2][CD_RING];                   /* per foot: the mean of Foot and Ankle */
    rf_vec3 a[2][CD_RING];                   /* per foot: the Ankle */
    uint8_t ok[2][CD_RING], aok[2][CD_RING]; /* p usable; the Ankle tracked */
    float rise[2];  /* the Ankle's height above the Foot joint, both tracked */
    size_t n, head; /* samples in the ring; the next write */
    uint8_t contact;
    int64_t last_t;
} cd_slot;

struct rf_contact_detector {
    float plane[4];
    rf_contact_options opt;
    cd_slot slot[CD_SLOTS];
    uint64_t tick;
};

int rf_contact_detector_create(rf_contact_detector **out, const float plane[4],
                               const rf_contact_options *opt)
{
    rf_contact_detector *cd = calloc(1, sizeof *cd);
    if (!cd)
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for the contact detector");
    memcpy(cd->plane, plane, sizeof cd->plane);
    if (opt)
        cd->opt = *opt;
    else
        rf_contact_options_init(&cd->opt);
    *out = cd;
    return 0;
}

void rf_contact_detector_free(rf_contact_detector *cd)
{
    free(cd);
}

void rf__contact_detector_set_plane(rf_contact_detector *cd, const float plane[4])
{
    memcpy(cd->plane, plane, sizeof cd->plane);
}

static cd_slot *cd_find(rf_contact_detector *cd, uint64_t id, int64_t t)
{
    cd_slot *free_slot = NULL, *oldest = &cd->slot[0];
    for (int i = 0; i < CD_SLOTS; i++) {
        cd_slot *s = &cd->slot[i];
        if (s->used && s->id == id) {
            if (t - s->last_t > CD_GAP_US || t < s->last_t)
                s->n = s->head = 0, s->contact = 0;
            return s;
        }
        if (!s->used && !free_slot)
            free_slot = s;
        if (s->used && s->last_t < oldest->last_t)
            oldest = s;
    }
    cd_slot *s = free_slot ? free_slot : oldest;
    memset(s, 0, sizeof *s);
    s->used = 1;
    s->id = id;
    return s;
}

/* Horizontal speed of foot k over the last CD_SPAN (or as far back as its
 * samples go unbroken), or -1 when unknown: no earlier sample of that foot
 * in the ring. A foot that was just hidden is not taken to stand still. */
static float cd_speed(const rf_contact_detector *cd, const cd_slot *s, int k, int by_ankle)
{
    size_t now = (s->head + CD_RING - 1) % CD_RING, far = now;
    const uint8_t *ok = by_ankle ? s->aok[k] : s->ok[k];
    const rf_vec3 *p = by_ankle ? s->a[k] : s->p[k];
    if (!ok[now])
        return -1.0f;
    for (size_t back = 1; back < s->n; back++) {
        size_t i = (s->head + CD_RING - 1 - back) % CD_RING;
        if (!ok[i])
            break;
        far = i;
        if (s->t[now] - s->t[i] >= CD_SPAN)
            break;
    }
    int64_t dt = s->t[now] - s->t[far];
    if (far == now || dt <= 0)
        return -1.0f;
    rf_vec3 d = rf_vec3_sub(p[now], p[far]);
    rf_vec3 nrm = rf_vec3_make(cd->plane[0], cd->plane[1], cd->plane[2]);
    d = rf_vec3_sub(d, rf_vec3_scale(nrm, rf_vec3_dot(d, nrm)));
    return rf_vec3_length(d) / (float)((double)dt * 1e-6);
}

void rf_contact_detector_update(rf_contact_detector *cd, rf_frame *frame)
{
    static const int foot[2] = {RF_KJ_FOOT_LEFT, RF_KJ_FOOT_RIGHT};
    static const int ankle[2] = {RF_KJ_ANKLE_LEFT, RF_KJ_ANKLE_RIGHT};
    static const uint8_t bit[2] = {RF_CONTACT_LEFT, RF_CONTACT_RIGHT};
    if (!(frame->flags & RF_FRAME_BODY) || frame->joint_count_ < RF_KJ_COUNT)
        return;
    for (uint32_t b = 0; b < frame->body_count; b++) {
        rf_body *body = &frame->bodies[b];
        cd_slot *s = cd_find(cd, body->id, frame->t_us);
        s->last_t = frame->t_us;
        size_t w = s->head;
        s->t[w] = frame->t_us;
        for (int k = 0; k < 2; k++) {
            const rf_joint *fj = &body->joints[foot[k]], *aj = &body->joints[ankle[k]];
            /* Inferred feet (hidden by the other leg in a side view, out of
             * view) are guesses: they count only near the floor, never far
             * below it (see below). */
            s->ok[k][w] = body->state != RF_TRACK_NOT_TRACKED && joint_ok(fj) &&
                          (fj->state == RF_TRACK_TRACKED || aj->state == RF_TRACK_TRACKED);
            s->p[k][w] =
                joint_ok(aj) ? rf_vec3_scale(rf_vec3_add(fj->pos, aj->pos), 0.5f) : fj->pos;
            s->a[k][w] = aj->pos;
            s->aok[k][w] = body->state != RF_TRACK_NOT_TRACKED && aj->state == RF_TRACK_TRACKED &&
                           rf_vec3_is_finite(aj->pos);
            if (s->aok[k][w] && fj->state == RF_TRACK_TRACKED && rf_vec3_is_finite(fj->pos)) {
                float r =
                    rf_ground_height(cd->plane, aj->pos) - rf_ground_height(cd->plane, fj->pos);
                s->rise[k] = s->rise[k] == 0 ? r : s->rise[k] + CD_RISE_RATE * (r - s->rise[k]);
            }
        }
        s->head = (s->head + 1) % CD_RING;
        if (s->n < CD_RING)
            s->n++;
        for (int k = 0; k < 2; k++) {
            if (!s->ok[k][w]) {
                s->contact &= (uint8_t)~bit[k];
                continue;
            }
            /* A guessed Foot beside a tracked Ankle (the far foot of a side
             * view): the Ankle says how high and how fast, less its usual
             * height above the Foot joint. */
            int by_ankle = body->joints[foot[k]].state != RF_TRACK_TRACKED && s->aok[k][w];
            float h = by_ankle ? rf_ground_height(cd->plane, body->joints[ankle[k]].pos) -
                                     (s->rise[k] != 0 ? s->rise[k] : CD_RISE)
                               : rf_ground_height(cd->plane, body->joints[foot[k]].pos);
            float v = cd_speed(cd, s, k, by_ankle);
            if (s->contact & bit[k]) {
                if (h > cd->opt.off_height || h < -cd->opt.off_height || v > cd->opt.off_speed)
                    s->contact &= (uint8_t)~bit[k];
            } else if (h < cd->opt.on_height && h > -cd->opt.off_height && v >= 0.0f &&
                       v < cd->opt.on_speed) {
                s->contact |= bit[k];
            }
        }
        body->contact = s->contact;
    }
}

#define GROW_HIDDEN_US   500000 /* a contact grows into a hidden foot's samples up to 0.5 s */
#define GROW_HIDDEN_MOVE 0.08f  /* while its guessed ankle stays within 8 cm */

/* Whole takes: bridges short breaks, then drops short contacts, of one
 * body's foot: idx[] are its samples (frame indices, body slots). */
static long contacts_clean(rf_take *take, const size_t *fi, const uint8_t *bi, size_t n,
                           uint8_t bit, int64_t min_us)
{
#define SAMPLE(i) (take->frames[fi[i]].bodies[bi[i]])
#define TIME(i)   (take->frames[fi[i]].t_us)
    /* Bridge: a break between two contacts shorter than min_us. */
    size_t last_on = (size_t)-1;
    for (size_t i = 0; i < n; i++) {
        if (!(SAMPLE(i).contact & bit))
            continue;
        if (last_on != (size_t)-1 && i > last_on + 1 && TIME(i) - TIME(last_on) <= min_us)
            for (size_t j = last_on + 1; j < i; j++)
                SAMPLE(j).contact |= bit;
        last_on = i;
    }
    /* Grow: a contact into the samples next to it where the sensor could
     * not see the foot (its Ankle and Foot not Tracked: the far leg of a
     * side view; the detector needs one) while the guessed ankle stays
     * within GROW_HIDDEN_MOVE of the contact's end, up to GROW_HIDDEN_US. */
    int ankle = bit == RF_CONTACT_LEFT ? RF_KJ_ANKLE_LEFT : RF_KJ_ANKLE_RIGHT;
#define HIDDEN(i)                                                                                  \
    (SAMPLE(i).joints[ankle].state != RF_TRACK_TRACKED &&                                          \
     SAMPLE(i).joints[ankle + 1].state != RF_TRACK_TRACKED)
    for (size_t i = 0; i < n;) {
        if (!(SAMPLE(i).contact & bit)) {
            i++;
            continue;
        }
        size_t j = i;
        while (j + 1 < n && (SAMPLE(j + 1).contact & bit))
            j++;
        rf_vec3 at = SAMPLE(i).joints[ankle].pos;
        for (size_t k = i; k-- > 0 && !(SAMPLE(k).contact & bit) && HIDDEN(k) &&
                           TIME(i) - TIME(k) <= GROW_HIDDEN_US &&
                           rf_vec3_distance(SAMPLE(k).joints[ankle].pos, at) <= GROW_HIDDEN_MOVE;)
            SAMPLE(k).contact |= bit;
        at = SAMPLE(j).joints[ankle].pos;
        size_t k = j + 1;
        for (; k < n && !(SAMPLE(k).contact & bit) && HIDDEN(k) &&
               TIME(k) - TIME(j) <= GROW_HIDDEN_US &&
               rf_vec3_distance(SAMPLE(k).joints[ankle].pos, at) <= GROW_HIDDEN_MOVE;
             k++)
            SAMPLE(k).contact |= bit;
        i = k;
    }
#undef HIDDEN
    /* Drop: contacts shorter than two thirds of min_us. */
    long on = 0;
    for (size_t i = 0; i < n;) {
        if (!(SAMPLE(i).contact & bit)) {
            i++;
            continue;
        }
        size_t j = i;
        while (j + 1 < n && (SAMPLE(j + 1).contact & bit))
            j++;
        if ((TIME(j) - TIME(i)) * 3 < min_us * 2)
            for (size_t k = i; k <= j; k++)
                SAMPLE(k).contact &= (uint8_t)~bit;
        else
            on += (long)(j - i + 1);
        i = j + 1;
    }
    return on;
#undef SAMPLE
#undef TIME
}

long rf_ground_contacts(rf_take *take, const float plane[4], const rf_contact_options *opt)
{
    rf_contact_options o;
    if (opt)
        o = *opt;
    else
        rf_contact_options_init(&o);
    rf_contact_detector *cd = NULL;
    if (rf_contact_detector_create(&cd, plane, &o) < 0)
        return RF_ENOMEM;
    for (size_t f = 0; f < take->count; f++) {
        rf_frame *fr = &take->frames[f];
        for (uint32_t b = 0; b < fr->body_count; b++)
            fr->bodies[b].contact = 0;
        if (take->meta.joint_set == RF_JOINTS_KINECT2)
            rf_contact_detector_update(cd, fr);
    }
    rf_contact_detector_free(cd);
    if (take->meta.joint_set != RF_JOINTS_KINECT2)
        return 0;
    uint64_t ids[64];
    size_t nid = rf_take_body_ids(take, ids, 64);
    nid = nid > 64 ? 64 : nid;
    size_t *fi = malloc((take->count ? take->count : 1) * sizeof *fi);
    uint8_t *bi = malloc(take->count ? take->count : 1);
    if (!fi || !bi) {
        free(fi);
        free(bi);
        return rf_error_set(RF_ENOMEM, NULL, 0, 0, "out of memory for contacts");
    }
    long on = 0;
    for (size_t k = 0; k < nid; k++) {
        size_t n = 0;
        for (size_t f = 0; f < take->count; f++) {
            const rf_frame *fr = &take->frames[f];
            if (!(fr->flags & RF_FRAME_BODY))
                continue;
            for (uint32_t b = 0; b < fr->body_count; b++)
                if (fr->bodies[b].id == ids[k]) {
                    fi[n] = f;
                    bi[n++] = (uint8_t)b;
                    break;
                }
        }
        on += contacts_clean(take, fi, bi, n, RF_CONTACT_LEFT, o.min_us);
        on += contacts_clean(take, fi, bi, n, RF_CONTACT_RIGHT, o.min_us);
    }
    free(fi);
    free(bi);
    return on;
}

int rf_ground_has_contacts(const rf_take *take)
{
    for (size_t f = 0; f < take->count; f++)
        for (uint32_t b = 0; b < take->frames[f].body_count; b++)
            if (take->frames[f].bodies[b].contact)
                return 1;
    return 0;
}
