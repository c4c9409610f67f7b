/*
 * score.c - solve_score: how far an exported BVH (`--rig kinect`) is from a
 * reference take: the captured joints, or the truth of a solve_truth take.
 *
 * Our FK of the BVH (rf_bvh_fk: it agrees with Blender's import within
 * 0.02 mm, tests/it_bvh_blender.sh) against the reference's joints at the
 * BVH's frame times (linear between two reference frames that both have the
 * joint in the wanted state and are at most 50 ms apart), after one
 * similarity alignment (rotation, translation, scale; Umeyama) for the
 * whole take. Prints key=value lines: mean, p95, max (cm), samples, the
 * scale; per joint "joint NAME mean p95 samples"; and feet on the floor:
 * skate, penetration and lift of the Foot joints during the contacts that
 * Reflecta's detector finds in the reference (see feet() and README.md).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/bvh.h"
#include "reflecta/error.h"
#include "reflecta/format.h"
#include "reflecta/ground.h"
#include "reflecta/kinect.h"
#include "reflecta/solve.h"
#include "reflecta/sys/error.h"
#include "score_live.h"
#include "score_plain.h"

#define TOOL "solve_score"
#define NJ   RF_KJ_COUNT

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double pct(double *v, size_t n, double q)
{
    if (!n)
        return NAN;
    qsort(v, n, sizeof *v, cmp_d);
    size_t k = (size_t)ceil(q * (double)n);
    return v[k ? k - 1 : 0];
}

/* The reference's joint k of body slot b at time t (us), or 0. */
static int ref_at(const rf_take *take, uint64_t id, int k, int64_t t, int want_tracked,
                  rf_vec3 *out)
{
    size_t lo = 0, hi = take->count ? take->count - 1 : 0;
    if (!take->count || t < take->frames[0].t_us - 1 || t > take->frames[hi].t_us + 1)
        return 0;
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (take->frames[mid].t_us <= t)
            lo = mid;
        else
            hi = mid;
    }
    const rf_joint *ja = NULL, *jb = NULL;
    for (int s = 0; s < 2; s++) {
        const rf_frame *fr = &take->frames[s ? hi : lo];
        const rf_joint *j = NULL;
        for (uint32_t b = 0; b < fr->body_count; b++)
            if (fr->bodies[b].id == id)
                j = &fr->bodies[b].joints[k];
        if (!j || (want_tracked ? j->state != RF_TRACK_TRACKED : j->state == RF_TRACK_NOT_TRACKED))
            return 0;
        if (s)
            jb = j;
        else
            ja = j;
    }
    int64_t ta = take->frames[lo].t_us, tb = take->frames[hi].t_us;
    if (llabs(t - ta) <= 1) {
        *out = ja->pos;
        return 1;
    }
    if (llabs(t - tb) <= 1) {
        *out = jb->pos;
        return 1;
    }
    if (tb - ta > 50000)
        return 0;
    *out = rf_vec3_lerp(ja->pos, jb->pos, (float)((double)(t - ta) / (double)(tb - ta)));
    return 1;
}

/* Similarity transform dst ~ s R src + t (Umeyama 1991), via Horn's
 * quaternion for R; returns s. */
static double similarity(const rf_vec3 *src, const rf_vec3 *dst, size_t n, double r[3][3],
                         double t[3])
{
    double cs[3] = {0}, cd[3] = {0};
    for (size_t i = 0; i < n; i++) {
        cs[0] += src[i].x, cs[1] += src[i].y, cs[2] += src[i].z;
        cd[0] += dst[i].x, cd[1] += dst[i].y, cd[2] += dst[i].z;
    }
    for (int a = 0; a < 3; a++)
        cs[a] /= (double)n, cd[a] /= (double)n;
    double m[3][3] = {{0}}, vs = 0;
    for (size_t i = 0; i < n; i++) {
        double a[3] = {src[i].x - cs[0], src[i].y - cs[1], src[i].z - cs[2]};
        double b[3] = {dst[i].x - cd[0], dst[i].y - cd[1], dst[i].z - cd[2]};
        for (int p = 0; p < 3; p++) {
            vs += a[p] * a[p];
            for (int q = 0; q < 3; q++)
                m[p][q] += a[p] * b[q];
        }
    }
    double xx = m[0][0], xy = m[0][1], xz = m[0][2], yx = m[1][0], yy = m[1][1], yz = m[1][2],
           zx = m[2][0], zy = m[2][1], zz = m[2][2];
    double nm[4][4] = {{xx + yy + zz, yz - zy, zx - xz, xy - yx},
                       {yz - zy, xx - yy - zz, xy + yx, zx + xz},
                       {zx - xz, xy + yx, -xx + yy - zz, yz + zy},
                       {xy - yx, zx + xz, yz + zy, -xx - yy + zz}};
    /* The largest eigenvector by power iteration on nm + c I (c makes it
     * positive definite). */
    double c = fabs(xx) + fabs(yy) + fabs(zz) + fabs(xy) + fabs(xz) + fabs(yx) + fabs(yz) +
               fabs(zx) + fabs(zy) + 1e-12;
    double q[4] = {1, 0.01, 0.01, 0.01};
    for (int it = 0; it < 2000; it++) {
        double nq[4];
        for (int i = 0; i < 4; i++) {
            nq[i] = c * q[i];
            for (int j = 0; j < 4; j++)
                nq[i] += nm[i][j] * q[j];
        }
        double l = sqrt(nq[0] * nq[0] + nq[1] * nq[1] + nq[2] * nq[2] + nq[3] * nq[3]);
        for (int i = 0; i < 4; i++)
            q[i] = nq[i] / l;
    }
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double rr[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                       {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                       {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
    memcpy(r, rr, sizeof rr);
    /* s = trace(R^T M^T) / var(src): sum over i of b . R a. */
    double num = 0;
    for (size_t i = 0; i < n; i++) {
        double a[3] = {src[i].x - cs[0], src[i].y - cs[1], src[i].z - cs[2]};
        double b[3] = {dst[i].x - cd[0], dst[i].y - cd[1], dst[i].z - cd[2]};
        for (int p = 0; p < 3; p++)
            num += b[p] * (r[p][0] * a[0] + r[p][1] * a[1] + r[p][2] * a[2]);
    }
    double s = vs > 0 ? num / vs : 1.0;
    for (int p = 0; p < 3; p++)
        t[p] = cd[p] - s * (r[p][0] * cs[0] + r[p][1] * cs[1] + r[p][2] * cs[2]);
    return s;
}

static rf_vec3 apply(double r[3][3], const double t[3], double s, rf_vec3 p)
{
    double v[3];
    for (int a = 0; a < 3; a++)
        v[a] = s * (r[a][0] * p.x + r[a][1] * p.y + r[a][2] * p.z) + t[a];
    return rf_vec3_make((float)v[0], (float)v[1], (float)v[2]);
}

/* Body id in the take's frame nearest t (us; the earlier of two as near),
 * or NULL when that frame is more than within us away or lacks it. */
static const rf_body *body_near(const rf_take *take, uint64_t id, int64_t t, int64_t within)
{
    if (!take->count)
        return NULL;
    size_t lo = 0, hi = take->count;
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (take->frames[mid].t_us <= t)
            lo = mid;
        else
            hi = mid;
    }
    size_t best = lo;
    if (lo + 1 < take->count &&
        llabs(take->frames[lo + 1].t_us - t) < llabs(take->frames[lo].t_us - t))
        best = lo + 1;
    const rf_frame *fr = &take->frames[best];
    if (llabs(fr->t_us - t) > within)
        return NULL;
    for (uint32_t b = 0; b < fr->body_count; b++)
        if (fr->bodies[b].id == id)
            return &fr->bodies[b];
    return NULL;
}

/* The state of joint k of body id in the take's frame nearest t (us):
 * 0 Tracked, 1 Inferred, 2 NotTracked or no frame within 20 ms. */
static int state_at(const rf_take *take, uint64_t id, int k, int64_t t)
{
    const rf_body *b = body_near(take, id, t, 20000);
    if (!b)
        return 2;
    return b->joints[k].state == RF_TRACK_TRACKED    ? 0
           : b->joints[k].state == RF_TRACK_INFERRED ? 1
                                                     : 2;
}

/* The contacts (RF_CONTACT_*) of body id in the reference frame nearest t
 * (within 50 ms), or 0. */
static uint8_t contact_at(const rf_take *take, uint64_t id, int64_t t)
{
    const rf_body *b = body_near(take, id, t, 50000);
    return b ? b->contact : 0;
}

/* The median height above the floor of the reference's joint k (an
 * ankle) at the frame times tf during its contacts (bit): where it stands,
 * whatever the sensor's noise does to it frame by frame; NAN when none. */
static double stand_height(const rf_take *ref, uint64_t id, int k, uint8_t bit,
                           const float plane[4], const int64_t *tf, size_t nf)
{
    double *h = malloc((nf + 1) * sizeof *h), out = NAN;
    size_t m = 0;
    for (size_t f = 0; h && f < nf; f++) {
        rf_vec3 c;
        if ((contact_at(ref, id, tf[f]) & bit) && ref_at(ref, id, k, tf[f], 0, &c))
            h[m++] = rf_ground_height(plane, c);
    }
    if (m)
        out = pct(h, m, 0.5);
    free(h);
    return out;
}

/*
 * Feet, during the contacts Reflecta detects in the reference (ground.h:
 * its floor, the source's or fitted, and rf_ground_contacts, the detector
 * every export uses): skate is the mean horizontal speed of our Foot joint,
 * aligned into the reference's space; penetration its mean depth below the
 * floor; lift how much higher above the floor it is than the reference's
 * Foot joint at the same time, on average, and at most (a foot that floats
 * while it should stand); heel lift how much higher our Ankle joint is than
 * the reference's while it stands (the median of its heights during the
 * foot's contacts: the sensor's ankle wanders by a centimetre or two),
 * on average and at most (a heel lifted about its toe). Prints nothing when the reference has no
 * floor or no contacts.
 */
static void feet(rf_take *ref, uint64_t id, const rf_vec3 *ours, size_t nf, const int64_t *tf,
                 double r[3][3], const double t[3], double s, int frames)
{
    float plane[4];
    if (nf < 3 || rf_ground_floor(plane, ref) < 0 || rf_ground_contacts(ref, plane, NULL) <= 0)
        return;
    rf_vec3 n = rf_vec3_make(plane[0], plane[1], plane[2]);
    double skate = 0, pen = 0, pen_max = 0, lift = 0, lift_max = 0, heel = 0, heel_max = 0, dur = 0;
    size_t contact = 0, lifted = 0, heeled = 0;
    for (int side = 0; side < 2; side++) {
        int k = side ? RF_KJ_FOOT_RIGHT : RF_KJ_FOOT_LEFT;
        uint8_t bit = side ? RF_CONTACT_RIGHT : RF_CONTACT_LEFT;
        double stand = stand_height(ref, id, k - 1, bit, plane, tf, nf);
        for (size_t f = 0; f + 1 < nf; f++) {
            int64_t ta = tf[f], tb = tf[f + 1];
            if (!(contact_at(ref, id, ta) & bit) || !(contact_at(ref, id, tb) & bit))
                continue;
            rf_vec3 a = apply(r, t, s, ours[f * NJ + k]),
                    b = apply(r, t, s, ours[(f + 1) * NJ + k]);
            rf_vec3 d = rf_vec3_sub(b, a);
            d = rf_vec3_sub(d, rf_vec3_scale(n, rf_vec3_dot(d, n)));
            skate += rf_vec3_length(d);
            if (frames)
                printf("skate %lld %s %.3f\n", (long long)tb, side ? "right" : "left",
                       100 * rf_vec3_length(d));
            dur += (double)(tb - ta) * 1e-6;
            double h = 0.5 * (rf_ground_height(plane, a) + rf_ground_height(plane, b));
            if (h < 0)
                pen -= h;
            if (-h > pen_max)
                pen_max = -h;
            rf_vec3 c;
            if (ref_at(ref, id, k, ta, 0, &c)) {
                double l = rf_ground_height(plane, a) - rf_ground_height(plane, c);
                lift += l;
                lift_max = l > lift_max ? l : lift_max;
                lifted++;
            }
            /* The heel: our Ankle joint above the reference's standing one
             * (the toe may hold while the heel lifts). */
            if (!isnan(stand)) {
                rf_vec3 ha = apply(r, t, s, ours[f * NJ + k - 1]);
                double l = rf_ground_height(plane, ha) - stand;
                heel += l;
                heel_max = l > heel_max ? l : heel_max;
                heeled++;
                if (frames)
                    printf("heel %zu %s %.2f\n", f, side ? "right" : "left", 1000 * l);
            }
            contact++;
        }
    }
    printf("contact_share=%.3f\nskate_cms=%.3f\npenetration_mm=%.2f\npenetration_max_mm=%.2f\n"
           "lift_mm=%.2f\nlift_max_mm=%.2f\nheel_lift_mm=%.2f\nheel_lift_max_mm=%.2f\n",
           (double)contact / (2.0 * (double)(nf - 1)), dur > 0 ? 100 * skate / dur : 0.0,
           contact ? 1000 * pen / (double)contact : 0.0, 1000 * pen_max,
           lifted ? 1000 * lift / (double)lifted : 0.0, 1000 * lift_max,
           heeled ? 1000 * heel / (double)heeled : 0.0, 1000 * heel_max);
}

/* Prints "KIND NAME [NAME2] mean p95 samples" (cm) for the errors whose
 * joint is k and whose state is st (a NULL array or -1: any); nothing when
 * none. tmp: n scratch values. */
static void group(const char *kind, const char *name, const char *name2, const double *err,
                  size_t n, double *tmp, const int *joint_of, int k, const int *state_of, int st)
{
    size_t m = 0;
    double sum = 0;
    for (size_t i = 0; i < n; i++)
        if ((!joint_of || k < 0 || joint_of[i] == k) &&
            (!state_of || st < 0 || state_of[i] == st)) {
            tmp[m++] = err[i];
            sum += err[i];
        }
    if (!m)
        return;
    printf("%s %s%s%s %.3f %.3f %zu\n", kind, name, name2 ? " " : "", name2 ? name2 : "",
           100 * sum / (double)m, 100 * pct(tmp, m, 0.95), m);
}

/* Our FK of a `--rig kinect` BVH: nf x NJ joints (metres) at the BVH's
 * frame times from t0. 0 or <0 (rf_error_last). */
static int load_bvh(const char *path, int64_t t0, rf_vec3 **ours, int64_t **tf, size_t *nf)
{
    rf_bvh bvh;
    int err = rf_bvh_read_file(&bvh, path);
    if (err < 0)
        return err;
    int map[NJ];
    for (int k = 0; k < NJ; k++) {
        map[k] = -1;
        for (size_t j = 0; j < bvh.joint_count; j++)
            if (!strcmp(bvh.joints[j].name, rf_kinect_joint_name(k)))
                map[k] = (int)j;
        if (map[k] < 0) {
            err = rf_error_set(RF_EINVAL, path, 0, 0, "no bone %s (export with --rig kinect)",
                               rf_kinect_joint_name(k));
            rf_bvh_dispose(&bvh);
            return err;
        }
    }
    size_t n = bvh.frame_count;
    rf_vec3 *fk = malloc((bvh.joint_count + 1) * sizeof *fk);
    *ours = malloc((n * NJ + 1) * sizeof **ours);
    *tf = malloc((n + 1) * sizeof **tf);
    if (!fk || !*ours || !*tf) {
        free(fk), free(*ours), free(*tf);
        rf_bvh_dispose(&bvh);
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    }
    double unit = rf_bvh_unit_scale(&bvh);
    for (size_t f = 0; f < n; f++) {
        rf_bvh_fk(&bvh, f, fk, NULL);
        (*tf)[f] = t0 + (int64_t)llround((double)f * bvh.frame_time * 1e6);
        for (int k = 0; k < NJ; k++)
            (*ours)[f * NJ + k] = rf_vec3_scale(fk[map[k]], (float)unit);
    }
    free(fk);
    rf_bvh_dispose(&bvh);
    *nf = n;
    return 0;
}

/* The live path's joints for the take at path (score_live.c). */
static int load_live(const char *path, uint64_t id, const char *filter, int lock, rf_vec3 **ours,
                     int64_t **tf, size_t *nf)
{
    rf_take take;
    int err = rf_take_read_file(&take, path, RF_FMT_UNKNOWN);
    if (err < 0)
        return err;
    err = score_live(&take, id, filter, lock, ours, tf, nf);
    rf_take_dispose(&take);
    return err;
}

/* The plain fit's joints for the take at path (score_plain.c). */
static int load_plain(const char *path, uint64_t id, rf_vec3 **ours, int64_t **tf, size_t *nf)
{
    rf_take take;
    int err = rf_take_read_file(&take, path, RF_FMT_UNKNOWN);
    if (err < 0)
        return err;
    err = score_plain(&take, id, ours, tf, nf);
    rf_take_dispose(&take);
    return err;
}

static void usage(FILE *fp)
{
    fprintf(fp,
            "usage: solve_score EXPORT.bvh REFERENCE [--body N] [--all-states]\n"
            "       solve_score --live TAKE REFERENCE [--filter SPEC] [--no-foot-lock] ...\n"
            "       solve_score --plain TAKE REFERENCE ...\n\n"
            "Our FK of a `--rig kinect` BVH against the reference take's joints after one\n"
            "similarity alignment. REFERENCE: any take (a capture: its Tracked joints; a\n"
            "solve_truth truth: every joint). --body N: the N-th body of the reference in\n"
            "order of first appearance (default 0). --all-states: Inferred joints count too.\n"
            "--take TAKE: also the error split by the joint's state in TAKE (the noisy take\n"
            "of a truth: tracked, inferred, lost), as \"state NAME mean p95 samples\" lines,\n"
            "and \"ray STATE along across\": the mean error along the sensor's ray and across it.\n"
            "--frames: also \"frame F mean max\" lines, the error per BVH frame.\n"
            "--live: score the live path instead of an export: TAKE through the causal\n"
            "filter chain SPEC (default \"live\", as serve), rf_solve_live_update onto the\n"
            "kinect rig and the live foot lock (--no-foot-lock: without), frame by frame.\n"
            "--plain: score issue 13's plain fit of TAKE instead (free joints, median bone\n"
            "lengths, alternating projections onto them and the Tracked joints per frame).\n"
            "Prints key=value lines (cm, cm/s, mm); see bench/solve/README.md.\n");
}

int main(int argc, char **argv)
{
    const char *bvh_path = NULL, *ref_path = NULL, *take_path = NULL;
    const char *filter = "live";
    int body = 0, tracked = 1, frames = 0, live = 0, lock = 1, plain = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(argv[i], "--body") && i + 1 < argc) {
            body = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--all-states")) {
            tracked = 0;
        } else if (!strcmp(argv[i], "--take") && i + 1 < argc) {
            take_path = argv[++i];
        } else if (!strcmp(argv[i], "--frames")) {
            frames = 1;
        } else if (!strcmp(argv[i], "--live")) {
            live = 1;
        } else if (!strcmp(argv[i], "--plain")) {
            plain = 1;
        } else if (!strcmp(argv[i], "--no-foot-lock")) {
            lock = 0;
        } else if (!strcmp(argv[i], "--filter") && i + 1 < argc) {
            filter = argv[++i];
        } else if (argv[i][0] == '-') {
            fprintf(stderr, TOOL ": unknown option %s\n", argv[i]);
            return 2;
        } else if (!bvh_path) {
            bvh_path = argv[i];
        } else if (!ref_path) {
            ref_path = argv[i];
        } else {
            usage(stderr);
            return 2;
        }
    }
    if (!bvh_path || !ref_path) {
        usage(stderr);
        return 2;
    }
    char msg[512];
    rf_take ref;
    if (rf_take_read_file(&ref, ref_path, RF_FMT_UNKNOWN) < 0) {
        fprintf(stderr, TOOL ": %s\n", rf_error_format(msg, sizeof msg));
        return 1;
    }
    uint64_t ids[RF_MAX_BODIES * 8];
    size_t nid = rf_take_body_ids(&ref, ids, sizeof ids / sizeof ids[0]);
    if (body < 0 || (size_t)body >= nid) {
        fprintf(stderr, TOOL ": %s has %zu bodies; no body %d\n", ref_path, nid, body);
        rf_take_dispose(&ref);
        return 1;
    }
    /* Ours: count x NJ joints at times tf, from the BVH or the live path. */
    rf_vec3 *ours = NULL;
    int64_t *tf = NULL;
    size_t nf = 0;
    if ((live    ? load_live(bvh_path, ids[body], filter, lock, &ours, &tf, &nf)
         : plain ? load_plain(bvh_path, ids[body], &ours, &tf, &nf)
                 : load_bvh(bvh_path, ref.count ? ref.frames[0].t_us : 0, &ours, &tf, &nf)) < 0) {
        fprintf(stderr, TOOL ": %s\n", rf_error_format(msg, sizeof msg));
        rf_take_dispose(&ref);
        return 1;
    }
    size_t cap = nf * NJ;
    rf_vec3 *src = malloc((cap + 1) * sizeof *src), *dst = malloc((cap + 1) * sizeof *dst);
    int *joint_of = malloc((cap + 1) * sizeof *joint_of);
    int *state_of = malloc((cap + 1) * sizeof *state_of);
    size_t *frame_of = malloc((cap + 1) * sizeof *frame_of);
    rf_take noisy;
    int have_noisy = 0;
    if (take_path) {
        if (rf_take_read_file(&noisy, take_path, RF_FMT_UNKNOWN) < 0) {
            fprintf(stderr, TOOL ": %s\n", rf_error_format(msg, sizeof msg));
            free(tf), free(ours), free(src), free(dst), free(joint_of), free(state_of);
            free(frame_of);
            rf_take_dispose(&ref);
            return 1;
        }
        have_noisy = 1;
    }
    size_t n = 0;
    for (size_t f = 0; f < nf; f++) {
        for (int k = 0; k < NJ; k++) {
            rf_vec3 p;
            if (!ref_at(&ref, ids[body], k, tf[f], tracked, &p))
                continue;
            src[n] = ours[f * NJ + k];
            dst[n] = p;
            joint_of[n] = k;
            frame_of[n] = f;
            state_of[n] = have_noisy ? state_at(&noisy, ids[body], k, tf[f]) : 0;
            n++;
        }
    }
    if (n < 10) {
        fprintf(stderr, TOOL ": only %zu joint samples to compare\n", n);
        free(tf);
        free(ours);
        free(src);
        free(dst);
        free(joint_of);
        free(state_of);
        free(frame_of);
        if (have_noisy)
            rf_take_dispose(&noisy);
        rf_take_dispose(&ref);
        return 1;
    }
    double r[3][3], t[3];
    double s = similarity(src, dst, n, r, t);
    double *err = malloc(n * sizeof *err), *tmp = malloc(n * sizeof *tmp), sum = 0, mx = 0;
    for (size_t i = 0; i < n; i++) {
        err[i] = rf_vec3_distance(apply(r, t, s, src[i]), dst[i]);
        sum += err[i];
        if (err[i] > mx)
            mx = err[i];
    }
    printf("samples=%zu\nscale=%.4f\nmean_cm=%.3f\n", n, s, 100 * sum / (double)n);
    memcpy(tmp, err, n * sizeof *tmp);
    printf("p95_cm=%.3f\nmax_cm=%.3f\n", 100 * pct(tmp, n, 0.95), 100 * mx);
    for (int k = 0; k < NJ; k++)
        group("joint", rf_kinect_joint_name(k), NULL, err, n, tmp, joint_of, k, NULL, -1);
    static const char *const state_name[3] = {"tracked", "inferred", "lost"};
    for (int st = 0; have_noisy && st < 3; st++)
        group("state", state_name[st], NULL, err, n, tmp, NULL, -1, state_of, st);
    /* With --take: the error split along the sensor's ray through the
     * reference joint (depth) and across it, by state. */
    for (int st = 0; have_noisy && st < 3; st++) {
        double al = 0, ac = 0;
        size_t m = 0;
        for (size_t i = 0; i < n; i++) {
            if (state_of[i] != st)
                continue;
            rf_vec3 e = rf_vec3_sub(apply(r, t, s, src[i]), dst[i]);
            double l = rf_vec3_length(dst[i]);
            if (!(l > 1e-6))
                continue;
            double along = rf_vec3_dot(e, dst[i]) / l;
            double len = rf_vec3_length(e);
            al += fabs(along);
            ac += sqrt(fmax(len * len - along * along, 0.0));
            m++;
        }
        if (m)
            printf("ray %s %.3f %.3f\n", state_name[st], 100 * al / (double)m,
                   100 * ac / (double)m);
    }
    for (int k = 0; have_noisy && frames && k < NJ; k++)
        for (int st = 0; st < 3; st++)
            group("jstate", rf_kinect_joint_name(k), state_name[st], err, n, tmp, joint_of, k,
                  state_of, st);
    for (size_t i = 0; frames && i < n;) {
        size_t f = frame_of[i], m = 0;
        double js = 0, jm = 0;
        for (; i < n && frame_of[i] == f; i++, m++) {
            js += err[i];
            jm = err[i] > jm ? err[i] : jm;
        }
        printf("frame %zu %.3f %.3f\n", f, 100 * js / (double)m, 100 * jm);
    }
    feet(&ref, ids[body], ours, nf, tf, r, t, s, frames);
    free(err);
    free(tmp);
    free(tf);
    free(ours);
    free(src);
    free(dst);
    free(joint_of);
    free(state_of);
    free(frame_of);
    if (have_noisy)
        rf_take_dispose(&noisy);
    rf_take_dispose(&ref);
    return 0;
}
