/*
 * solve_fit.c - the bone solve as a fit (solve.h): per sample, the rig's
 * root translation and the rotations of every bone that moves a captured
 * joint are refined so that FK of the rig lands on the captured joints.
 *
 * The problem. Unknowns: the root translation t and one small rotation
 * w_b per moving bone b (a world-frame rotation of b's subtree about b's
 * origin, applied as local_b <- exp(W_parent^-1 w_b) local_b). Residuals:
 * FK(joint k) - captured(k) for every Kinect joint k at a bone's origin,
 * weighted by the caller (tracking state, filled flag). The loss is
 * robust (Cauchy, scale FIT_SCALE_M): a joint far beyond the scale pulls
 * less the further off it is, so one wrong joint does not drag its chain
 * (a Huber loss, whose pull stays constant, let a tracked elbow 30 cm off
 * drag the hand further than the direction solve alone did).
 *
 * The method. Gauss-Newton from the direction-based solve (the initial
 * guess: it carries the twists from the sensor and the neighbours, the
 * holds and the spin guards), with the analytic Jacobian of FK positions:
 * d FK(k) / d w_b = -[FK(k) - origin_b]x for every ancestor b of k's bone,
 * the identity for t. The normal equations are damped (Levenberg,
 * FIT_DAMP_M2 on every rotation) so that a rotation the joints do not see
 * (the twist of a straight limb, a bone whose joints are all lost) stays
 * where the initial guess put it, and solved by Cholesky. Bones the
 * initial guess interpolated or held over lost joints (RF__POSE_HELD) are
 * held here too, unless a joint they carry directly is compared: the
 * guess also interpolates over inferred joints it will not use (a far arm
 * hidden for a second at a side view), and holding those left the arm up
 * to 14 cm off where the inferred joints placed it within 3 cm across the
 * sensor's ray. Bones it posed on inferred joints are free. A bone whose
 * own joints are all inferred is pulled toward the previous sample's
 * rotation (FIT_TEMPORAL_M2): depth is what such joints leave open, and
 * the previous sample's answer is the coherent one; a hidden leg is also
 * kept near the pelvis's sagittal plane (FIT_LEG_W). Iteratively
 * reweighted for the loss. A few iterations converge: the guess is close.
 */
#include <math.h>
#include <string.h>

#include "reflecta/solve.h"
#include "solve_priv.h"

/* Scale of the Cauchy loss, metres. */
#define FIT_SCALE_M 0.05
/* Damping of every rotation (m^2 per rad^2): a lever of 3 cm. */
#define FIT_DAMP_M2 1e-3
/* A bone whose own joints are all inferred (compared across the ray
 * only: how deep a hidden elbow or knee is, the joints do not say) is
 * also pulled toward the previous sample's rotation (m^2 per rad^2: a
 * lever of 6 cm), so it keeps its configuration rather than turning to the
 * mirror image that fits as well. On the synthetic side views (bench/solve)
 * 1e-3 and 1.6e-2 do worse; the shared captures move within 0.02 cm. */
#define FIT_TEMPORAL_M2 4e-3
/* The warm start is taken unless the guess costs a third less: where the
 * joints leave a pose open, the previous sample's answer is the coherent
 * one (on the synthetic side views, bench/solve: 0.02 cm lower mean true
 * error, up to 0.07 on a 90-degree take; 3 costs there). */
#define FIT_WARM_PREFER 1.5
/* Anatomy where the sensor does not see a leg (its knee or ankle
 * inferred, nothing tracked at the bone's end): a leg bends in the
 * pelvis's sagittal plane (hips turn and spread little next to how far
 * they flex). At a side view the far leg is hidden and the sensor's ray
 * through its knee and ankle grazes the thigh and the shin, so their depth
 * is what the joints leave open: the hidden end's offset across that plane
 * counts with this weight (a tracked joint's is 1). */
#define FIT_LEG_W 0.1
/* A bone the direction solve held or interpolated (its joints lost)
 * stays held: a damping that no joint outweighs. */
#define FIT_HOLD_M2 1e2

int rf__fit_init(rf__fit_model *fm, const rf_rig *rig)
{
    memset(fm, 0, sizeof *fm);
    fm->rig = rig;
    for (size_t b = 0; b < RF_MAX_JOINTS; b++)
        fm->pidx[b] = -1;
    if (!rig->kinect || rig->count == 0)
        return 0;
    /* Targets: the Kinect joints at a bone's origin. */
    uint8_t moves[RF_MAX_JOINTS] = {0};
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        int b = rf_rig_bone_for_joint(rig, k);
        if (b < 0)
            continue;
        fm->tbone[fm->nt] = (int16_t)b;
        fm->tjoint[fm->nt] = (int16_t)k;
        fm->nt++;
        for (int a = rig->bones[b].parent; a >= 0; a = rig->bones[a].parent)
            moves[a] = 1;
    }
    /* Parameters: the root (always), then every bone above a target that
     * is not a finger (hand states pose those). */
    for (size_t b = 0; b < rig->count; b++) {
        const rf_rig_bone *bone = &rig->bones[b];
        if (b != 0 && (!moves[b] || bone->end_site || bone->finger))
            continue;
        if (fm->np >= RF__FIT_MAX_PARAMS)
            break;
        fm->pbone[fm->np] = (int16_t)b;
        fm->pidx[b] = (int16_t)fm->np;
        fm->np++;
    }
    for (int i = 0; i < fm->nt; i++) {
        int n = 0;
        for (int a = rig->bones[fm->tbone[i]].parent; a >= 0; a = rig->bones[a].parent)
            if (fm->pidx[a] >= 0 && n < RF__FIT_MAX_DEPTH)
                fm->tanc[i][n++] = (int8_t)fm->pidx[a];
        fm->ntanc[i] = (int8_t)n;
    }
    fm->dim = 3 + 3 * fm->np;
    for (size_t b = 0; b < rig->count; b++) {
        int target = 0;
        for (int i = 0; i < fm->nt; i++)
            target |= fm->tbone[i] == (int)b;
        if (fm->pidx[b] >= 0 || target)
            fm->fk[fm->nfk++] = (int16_t)b;
    }
    /* Block positions, children first: moving bone q at np - 1 - q, the
     * translation last (at np), an ancestor of every block. */
    for (int q = 0; q < fm->np; q++) {
        int P = fm->np - 1 - q;
        for (int a = rig->bones[fm->pbone[q]].parent; a >= 0; a = rig->bones[a].parent)
            if (fm->pidx[a] >= 0 && fm->nanc[P] < RF__FIT_MAX_DEPTH) {
                int A = fm->np - 1 - fm->pidx[a];
                fm->anc[P][fm->nanc[P]++] = (int8_t)A;
                fm->desc[A][fm->ndesc[A]++] = (int8_t)P;
            }
        fm->anc[P][fm->nanc[P]++] = (int8_t)fm->np;
        fm->desc[fm->np][fm->ndesc[fm->np]++] = (int8_t)P;
    }
    return fm->np > 0;
}

/*
 * Solves h x = b in place (x in b) by a Cholesky factorization that follows
 * the rig's tree. Block P (3 unknowns) couples only with its ancestors and
 * descendants (two bones move a common joint only when one is above the
 * other) and with the translation, the last block; the blocks are ordered
 * children first, so the factor has no fill beyond that pattern and only
 * those entries are computed. Entries outside it are zero in h and stay
 * zero. Returns 0 when h is not positive definite.
 */
static int tree_cholesky_solve(const rf__fit_model *fm, double *h, double *b, int stride)
{
    int dim = fm->dim;
    for (int P = 0; P <= fm->np; P++) {
        const int8_t *desc = fm->desc[P];
        int nd = fm->ndesc[P];
        for (int c = 0; c < 3; c++) {
            int j = 3 * P + c;
            double *lj = &h[j * stride];
            double d = lj[j];
            for (int q = 0; q < nd; q++)
                for (int k = 3 * desc[q]; k < 3 * desc[q] + 3; k++)
                    d -= lj[k] * lj[k];
            for (int k = 3 * P; k < j; k++)
                d -= lj[k] * lj[k];
            if (!(d > 1e-18))
                return 0;
            d = sqrt(d);
            lj[j] = d;
            /* Rows below: the rest of this block, then the ancestors. */
            for (int a = -1; a < fm->nanc[P]; a++) {
                int i0 = a < 0 ? j + 1 : 3 * fm->anc[P][a];
                int i1 = a < 0 ? 3 * P + 3 : i0 + 3;
                for (int i = i0; i < i1; i++) {
                    double *li = &h[i * stride];
                    double s = li[j];
                    for (int q = 0; q < nd; q++)
                        for (int k = 3 * desc[q]; k < 3 * desc[q] + 3; k++)
                            s -= li[k] * lj[k];
                    for (int k = 3 * P; k < j; k++)
                        s -= li[k] * lj[k];
                    li[j] = s / d;
                }
            }
        }
    }
    for (int i = 0; i < dim; i++) {
        double s = b[i];
        for (int k = 0; k < i; k++)
            s -= h[i * stride + k] * b[k];
        b[i] = s / h[i * stride + i];
    }
    for (int i = dim - 1; i >= 0; i--) {
        double s = b[i];
        for (int k = i + 1; k < dim; k++)
            s -= h[k * stride + i] * b[k];
        b[i] = s / h[i * stride + i];
    }
    return 1;
}

/* FK of the bones the fit reads: the moving bones and the targets. */
static void fit_fk(const rf__fit_model *fm, const rf_pose *pose, rf_vec3 *pos, rf_quat *wrot)
{
    const rf_rig *rig = fm->rig;
    for (int i = 0; i < fm->nfk; i++) {
        int b = fm->fk[i], p = rig->bones[b].parent;
        const rf_rig_bone *bone = &rig->bones[b];
        if (p < 0) {
            pos[b] = rf_vec3_add(pose->root, bone->offset);
            wrot[b] = pose->local[b];
        } else {
            pos[b] = rf_vec3_add(pos[p], rf_quat_rotate(wrot[p], bone->offset));
            wrot[b] = rf_quat_mul(wrot[p], pose->local[b]);
        }
    }
}

/* Adds w * m to the 3x3 block at rows r, columns c. */
static void add_block(double *h, int stride, int r, int c, const double m[9], double w)
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            h[(r + i) * stride + c + j] += w * m[i * 3 + j];
}

/* The Cauchy loss of a joint e metres off, and its IRLS weight. */
static double rho(double e)
{
    return 0.5 * FIT_SCALE_M * FIT_SCALE_M * log(1.0 + e * e / (FIT_SCALE_M * FIT_SCALE_M));
}

static double irls(double e)
{
    return 1.0 / (1.0 + e * e / (FIT_SCALE_M * FIT_SCALE_M));
}

/*
 * The weighted length of residual r of a target at t: |r| where the joint
 * is compared in full (share 1), else the component of r along the
 * sensor's ray through t counted share times, squared, where the fitted
 * joint lies behind t; in front of it r counts in full. A joint the body
 * hides is seen where it projects, at the depth of what hides it: in
 * front of where it is, and how far is not known. Sets *rd to r along the
 * ray d (unit, from the sensor at the origin to t; 0 where r counts in
 * full).
 */
static double weighted_norm(const double r[3], rf_vec3 t, double share, double d[3], double *rd)
{
    double rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    *rd = 0.0;
    d[0] = d[1] = d[2] = 0.0;
    if (share >= 1.0)
        return sqrt(rr);
    double l = sqrt((double)t.x * t.x + (double)t.y * t.y + (double)t.z * t.z);
    if (!(l > 1e-6))
        return sqrt(rr);
    d[0] = t.x / l, d[1] = t.y / l, d[2] = t.z / l;
    *rd = r[0] * d[0] + r[1] * d[1] + r[2] * d[2];
    if (*rd < 0.0) {
        d[0] = d[1] = d[2] = 0.0;
        *rd = 0.0;
        return sqrt(rr);
    }
    double e2 = rr + (share - 1.0) * *rd * *rd;
    return sqrt(e2 > 0.0 ? e2 : 0.0);
}

/* The robust loss of pose. */
static double fit_cost(const rf__fit_model *fm, const rf_pose *pose, const rf_vec3 *target,
                       const float *weight, const float *ray_share)
{
    rf_vec3 pos[RF_MAX_JOINTS];
    rf_quat wrot[RF_MAX_JOINTS];
    double cost = 0.0;
    fit_fk(fm, pose, pos, wrot);
    for (int i = 0; i < fm->nt; i++) {
        int k = fm->tjoint[i];
        double w = weight[k];
        if (!(w > 0.0))
            continue;
        rf_vec3 p = pos[fm->tbone[i]];
        double r[3] = {p.x - target[k].x, p.y - target[k].y, p.z - target[k].z}, d[3], rd;
        cost += w * rho(weighted_norm(r, target[k], ray_share ? ray_share[k] : 1.0, d, &rd));
    }
    return cost;
}

double rf__fit_pose(const rf__fit_model *fm, rf_pose *pose, const rf_vec3 *target,
                    const float *weight, const float *ray_share, int iterations,
                    const rf_pose *prev)
{
    /* Held: the guess held or interpolated the bone over lost joints, or
     * over inferred ones it would not follow (RF__POSE_FREE). */
    uint8_t held[RF__FIT_MAX_PARAMS];
    for (int q = 0; q < fm->np; q++)
        held[q] = (pose->flags[fm->pbone[q]] & (RF__POSE_HELD | RF__POSE_FREE)) == RF__POSE_HELD;
    /* The warm start: the previous sample's fit, with the bones this
     * sample's guess holds taken from the guess, unless the guess fits
     * clearly better (FIT_WARM_PREFER). */
    if (prev && fm->np > 0) {
        rf_pose warm = *pose;
        warm.root = prev->root;
        for (int q = 0; q < fm->np; q++) {
            int b = fm->pbone[q];
            if (!held[q])
                warm.local[b] = prev->local[b];
        }
        if (fit_cost(fm, &warm, target, weight, ray_share) <
            FIT_WARM_PREFER * fit_cost(fm, pose, target, weight, ray_share)) {
            memcpy(pose->local, warm.local, sizeof pose->local);
            pose->root = warm.root;
        }
    }
    enum { S = RF__FIT_MAX_DIM };
    static _Thread_local double h[S * S];
    double g[S];
    rf_vec3 pos[RF_MAX_JOINTS];
    rf_quat wrot[RF_MAX_JOINTS];
    const rf_rig *rig = fm->rig;
    int dim = fm->dim, np = fm->np, T = 3 * np;
    double cost = 0.0;
    if (np == 0)
        return 0.0;
    /* Bones whose own joints are inferred, none tracked: FIT_TEMPORAL_M2. */
    double lam_t = FIT_TEMPORAL_M2;
    uint8_t unseen[RF__FIT_MAX_PARAMS], seen[RF__FIT_MAX_PARAMS];
    memset(unseen, 0, sizeof unseen);
    memset(seen, 0, sizeof seen);
    for (int i = 0; ray_share && i < fm->nt; i++) {
        int k = fm->tjoint[i];
        if (fm->ntanc[i] == 0 || !(weight[k] > 0.0f))
            continue;
        if (ray_share[k] < 1.0f)
            unseen[fm->tanc[i][0]] = 1;
        else
            seen[fm->tanc[i][0]] = 1;
    }
    for (int q = 0; q < np; q++)
        unseen[q] = unseen[q] && !seen[q];
    /* The leg prior (FIT_LEG_W): a thigh whose knee is hidden, a shin
     * whose ankle is hidden; each the moving bone and the bone at its end. */
    int leg_q[4], leg_end[4], nleg = 0;
    for (int q = 0; ray_share && FIT_LEG_W > 0.0 && q < np; q++) {
        int b = fm->pbone[q], k = rig->bones[b].joint;
        if (!unseen[q] || held[q] || nleg >= 4 || rig->bones[b].parent < 0)
            continue;
        if (k != RF_KJ_HIP_LEFT && k != RF_KJ_HIP_RIGHT && k != RF_KJ_KNEE_LEFT &&
            k != RF_KJ_KNEE_RIGHT)
            continue;
        int end = rf_rig_bone_for_joint(rig, k == RF_KJ_HIP_LEFT    ? RF_KJ_KNEE_LEFT
                                             : k == RF_KJ_HIP_RIGHT ? RF_KJ_KNEE_RIGHT
                                             : k == RF_KJ_KNEE_LEFT ? RF_KJ_ANKLE_LEFT
                                                                    : RF_KJ_ANKLE_RIGHT);
        if (end < 0)
            continue;
        leg_q[nleg] = q;
        leg_end[nleg++] = end;
    }
    for (int it = 0; it < iterations; it++) {
        fit_fk(fm, pose, pos, wrot);
        cost = 0.0;
        int used = 0;
        /* Only h's lower triangle is built: tree_cholesky_solve reads no
         * other entry. */
        for (int i = 0; i < dim; i++) {
            memset(&h[i * S], 0, (size_t)(i + 1) * sizeof h[0]);
            g[i] = 0.0;
        }
        for (int i = 0; i < fm->nt; i++) {
            int k = fm->tjoint[i];
            double w = weight[k];
            if (!(w > 0.0))
                continue;
            rf_vec3 p = pos[fm->tbone[i]];
            double r[3] = {p.x - target[k].x, p.y - target[k].y, p.z - target[k].z}, d[3], rd;
            double share = ray_share ? ray_share[k] : 1.0;
            double e = weighted_norm(r, target[k], share, d, &rd);
            cost += w * rho(e);
            w *= irls(e);
            used++;
            /* The weight matrix w (I + (share - 1) d d^T): the isotropic
             * terms below, then its rank-one part (wd, with J^T d). */
            double wd = share < 1.0 ? w * (share - 1.0) : 0.0;
            /* Lever arms from the ancestors' origins, and their rows. */
            double u[RF__FIT_MAX_DEPTH][3];
            int row[RF__FIT_MAX_DEPTH];
            int na = fm->ntanc[i];
            for (int a = 0; a < na; a++) {
                int q = fm->tanc[i][a];
                rf_vec3 o = pos[fm->pbone[q]];
                u[a][0] = p.x - o.x;
                u[a][1] = p.y - o.y;
                u[a][2] = p.z - o.z;
                row[a] = 3 * (np - 1 - q);
            }
            /* Translation: J = I. */
            for (int c = 0; c < 3; c++) {
                h[(T + c) * S + T + c] += w;
                g[T + c] += w * r[c] + wd * rd * d[c];
                for (int e2 = 0; wd != 0.0 && e2 < 3; e2++)
                    h[(T + c) * S + T + e2] += wd * d[c] * d[e2];
            }
            /* J_a^T d = u x d. */
            double cd[RF__FIT_MAX_DEPTH][3];
            for (int a = 0; wd != 0.0 && a < na; a++) {
                cd[a][0] = u[a][1] * d[2] - u[a][2] * d[1];
                cd[a][1] = u[a][2] * d[0] - u[a][0] * d[2];
                cd[a][2] = u[a][0] * d[1] - u[a][1] * d[0];
            }
            for (int a = 0; a < na; a++) {
                int ra = row[a];
                const double *ua = u[a];
                /* J_a = -[u]x: J_a^T r = u x r; J_t^T J_a = -[u]x. */
                g[ra + 0] += w * (ua[1] * r[2] - ua[2] * r[1]);
                g[ra + 1] += w * (ua[2] * r[0] - ua[0] * r[2]);
                g[ra + 2] += w * (ua[0] * r[1] - ua[1] * r[0]);
                double tj[9] = {0, ua[2], -ua[1], -ua[2], 0, ua[0], ua[1], -ua[0], 0};
                add_block(h, S, T, ra, tj, w);
                if (wd != 0.0) {
                    const double *ca = cd[a];
                    for (int c = 0; c < 3; c++)
                        g[ra + c] += wd * rd * ca[c];
                    double m1[9];
                    for (int x = 0; x < 3; x++)
                        for (int y = 0; y < 3; y++)
                            m1[x * 3 + y] = d[x] * ca[y];
                    add_block(h, S, T, ra, m1, wd);
                    for (int b = 0; b <= a; b++) {
                        double m2[9];
                        for (int x = 0; x < 3; x++)
                            for (int y = 0; y < 3; y++)
                                m2[x * 3 + y] = ca[x] * cd[b][y];
                        add_block(h, S, ra, row[b], m2, wd);
                    }
                }
                /* Ancestors come nearest first: row[b] <= row[a] for b <= a. */
                for (int b = 0; b <= a; b++) {
                    const double *vb = u[b];
                    /* J_a^T J_b = (u.v) I - v u^T. */
                    double uv = ua[0] * vb[0] + ua[1] * vb[1] + ua[2] * vb[2];
                    double m[9];
                    for (int x = 0; x < 3; x++)
                        for (int y = 0; y < 3; y++)
                            m[x * 3 + y] = (x == y ? uv : 0.0) - vb[x] * ua[y];
                    add_block(h, S, ra, row[b], m, w);
                }
            }
        }
        if (used == 0)
            break;
        /* Damp, solve H d = -g. */
        for (int q = 0; q < np; q++) {
            double d = held[q] ? FIT_HOLD_M2 : FIT_DAMP_M2;
            for (int c = 3 * (np - 1 - q); c < 3 * (np - q); c++)
                h[c * S + c] += d;
            if (!(prev && lam_t > 0.0 && unseen[q] && !held[q]))
                continue;
            /* Toward the previous sample's rotation: delta, a world-frame
             * turn of the subtree, takes local to prev's local. */
            int b = fm->pbone[q], par = rig->bones[b].parent, c = 3 * (np - 1 - q);
            rf_quat dq = rf_quat_mul(prev->local[b], rf_quat_inverse(pose->local[b]));
            if (dq.w < 0.0f)
                dq = rf_quat_make(-dq.x, -dq.y, -dq.z, -dq.w);
            rf_vec3 lv = rf_quat_log(dq);
            rf_vec3 dv = par < 0 ? lv : rf_quat_rotate(wrot[par], lv);
            g[c] -= lam_t * dv.x;
            g[c + 1] -= lam_t * dv.y;
            g[c + 2] -= lam_t * dv.z;
            for (int k = c; k < c + 3; k++)
                h[k * S + k] += lam_t;
        }
        /* The leg in the pelvis's sagittal plane: the hidden end's offset
         * from the bone's origin along the lateral axis of the frame above
         * the leg (the thigh's parent), r = (end - origin) . l, moves with
         * the bone and every moving bone between it and that frame: dr/dw
         * = (end - origin) x l for each. */
        for (int i = 0; i < nleg; i++) {
            int q = leg_q[i], b = fm->pbone[q];
            int k = rig->bones[b].joint;
            int thigh = k == RF_KJ_HIP_LEFT || k == RF_KJ_HIP_RIGHT ? b : rig->bones[b].parent;
            int pelvis = rig->bones[thigh].parent;
            if (pelvis < 0)
                continue;
            rf_vec3 l = rf_quat_rotate(wrot[pelvis], rf_vec3_make(1, 0, 0));
            rf_vec3 u = rf_vec3_sub(pos[leg_end[i]], pos[b]);
            double r = (double)rf_vec3_dot(u, l);
            rf_vec3 jv = rf_vec3_cross(u, l);
            double j3[3] = {jv.x, jv.y, jv.z};
            int rows[2], nr = 0;
            for (int a = b; nr < 2; a = rig->bones[a].parent) {
                if (fm->pidx[a] >= 0)
                    rows[nr++] = 3 * (np - 1 - fm->pidx[a]);
                if (a == thigh)
                    break;
            }
            for (int x = 0; x < nr; x++) {
                for (int c = 0; c < 3; c++)
                    g[rows[x] + c] += FIT_LEG_W * r * j3[c];
                for (int y = 0; y < nr; y++)
                    for (int c = 0; c < 3 && rows[y] <= rows[x]; c++)
                        for (int e = 0; e < 3; e++)
                            h[(rows[x] + c) * S + rows[y] + e] += FIT_LEG_W * j3[c] * j3[e];
            }
        }
        for (int c = T; c < T + 3; c++)
            h[c * S + c] += 1e-9;
        for (int i = 0; i < dim; i++)
            g[i] = -g[i];
        if (!tree_cholesky_solve(fm, h, g, S))
            break;
        pose->root =
            rf_vec3_add(pose->root, rf_vec3_make((float)g[T], (float)g[T + 1], (float)g[T + 2]));
        for (int q = 0; q < np; q++) {
            int b = fm->pbone[q], par = rig->bones[b].parent, c = 3 * (np - 1 - q);
            rf_vec3 wv = rf_vec3_make((float)g[c], (float)g[c + 1], (float)g[c + 2]);
            /* The root rotates about its origin; the translation above
             * already moves it, so turning the root keeps world[0]. */
            rf_vec3 lv = par < 0 ? wv : rf_quat_rotate(rf_quat_inverse(wrot[par]), wv);
            pose->local[b] = rf_quat_normalize(rf_quat_mul(rf_quat_exp(lv), pose->local[b]));
        }
    }
    return cost;
}
