/*
 * math.c - vectors, quaternions, matrices and Euler angles.
 *
 * Storage is float; anything that loses precision easily (normalization,
 * slerp, Euler extraction, matrix conversions, inversion) is computed in
 * double and rounded once at the end. See math.h for the conventions.
 */
#include "reflecta/math.h"

#include "reflecta/error.h"

#include <math.h>

/* ---- internal double-precision helpers ---- */

typedef struct {
    double x, y, z;
} dvec3;

typedef struct {
    double x, y, z, w;
} dquat;

static const dquat dq_identity = {0.0, 0.0, 0.0, 1.0};

/*
 * Below this cos(middle angle) an Euler decomposition is treated as gimbal
 * locked. It is about ten float ulps of a quaternion component: a float
 * quaternion cannot resolve the middle angle more finely than that, and the
 * rotation error the locked branch introduces is at most about this angle.
 */
#define EULER_LOCK_EPS 1e-6

/*
 * Below this angle between the two unit 4-vectors (half the rotation angle
 * between the ends) slerp degrades to nlerp, which is then exact to double
 * precision and avoids dividing by a tiny sin.
 */
#define SLERP_NLERP_EPS 1e-6

/*
 * |det| below this fraction of the product of the column lengths (the
 * Hadamard bound, reached by orthogonal matrices) counts as singular.
 */
#define MAT4_SINGULAR_EPS 1e-12

static dvec3 dv_from(rf_vec3 v)
{
    dvec3 r = {v.x, v.y, v.z};
    return r;
}

static rf_vec3 dv_to(dvec3 v)
{
    rf_vec3 r = {(float)v.x, (float)v.y, (float)v.z};
    return r;
}

static double dv_dot(dvec3 a, dvec3 b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

static dvec3 dv_cross(dvec3 a, dvec3 b)
{
    dvec3 r = {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return r;
}

static dvec3 dv_scale(dvec3 a, double s)
{
    dvec3 r = {a.x * s, a.y * s, a.z * s};
    return r;
}

static double dv_length(dvec3 a)
{
    return sqrt(dv_dot(a, a));
}

static int d_finite3(double x, double y, double z)
{
    return isfinite(x) && isfinite(y) && isfinite(z);
}

static dquat dq_from(rf_quat q)
{
    dquat r = {q.x, q.y, q.z, q.w};
    return r;
}

static rf_quat dq_to(dquat q)
{
    rf_quat r = {(float)q.x, (float)q.y, (float)q.z, (float)q.w};
    return r;
}

static dquat dq_make(double x, double y, double z, double w)
{
    dquat r = {x, y, z, w};
    return r;
}

static double dq_dot(dquat a, dquat b)
{
    return a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w;
}

static dquat dq_neg(dquat q)
{
    return dq_make(-q.x, -q.y, -q.z, -q.w);
}

static dquat dq_conj(dquat q)
{
    return dq_make(-q.x, -q.y, -q.z, q.w);
}

static dquat dq_mul(dquat a, dquat b)
{
    return dq_make(a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                   a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                   a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
                   a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z);
}

/* Unit quaternion; zero length or non-finite input gives identity. */
static dquat dq_normalize(dquat q)
{
    double len = sqrt(dq_dot(q, q));
    if (!(len > 0.0) || !isfinite(len))
        return dq_identity;
    return dq_make(q.x / len, q.y / len, q.z / len, q.w / len);
}

/* Rotation angle of any non-zero quaternion (scale does not matter). */
static double dq_angle(dquat q)
{
    double s = sqrt(q.x * q.x + q.y * q.y + q.z * q.z);
    return 2.0 * atan2(s, fabs(q.w));
}

/* Rotation about a principal axis (0 = X, 1 = Y, 2 = Z). */
static dquat dq_axis(int axis, double angle)
{
    double s = sin(0.5 * angle), c = cos(0.5 * angle);
    dquat r = {0.0, 0.0, 0.0, c};
    if (axis == 0)
        r.x = s;
    else if (axis == 1)
        r.y = s;
    else
        r.z = s;
    return r;
}

/* Row-major r[row][col] rotation matrix of a quaternion (normalized first). */
static void dq_to_rows(dquat q, double r[3][3])
{
    q = dq_normalize(q);
    double xx = q.x * q.x, yy = q.y * q.y, zz = q.z * q.z;
    double xy = q.x * q.y, xz = q.x * q.z, yz = q.y * q.z;
    double wx = q.w * q.x, wy = q.w * q.y, wz = q.w * q.z;
    r[0][0] = 1.0 - 2.0 * (yy + zz);
    r[0][1] = 2.0 * (xy - wz);
    r[0][2] = 2.0 * (xz + wy);
    r[1][0] = 2.0 * (xy + wz);
    r[1][1] = 1.0 - 2.0 * (xx + zz);
    r[1][2] = 2.0 * (yz - wx);
    r[2][0] = 2.0 * (xz - wy);
    r[2][1] = 2.0 * (yz + wx);
    r[2][2] = 1.0 - 2.0 * (xx + yy);
}

/*
 * Quaternion of a row-major rotation matrix: the trace branch when the
 * trace is positive, else the branch of the largest diagonal element, so
 * the divisor is never small. Normalized; non-finite input gives identity.
 */
static dquat dq_from_rows(double r[3][3])
{
    double tr = r[0][0] + r[1][1] + r[2][2];
    dquat q;
    if (!isfinite(tr))
        return dq_identity;
    if (tr > 0.0) {
        double s = 2.0 * sqrt(tr + 1.0); /* 4w */
        q = dq_make((r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s,
                    0.25 * s);
    } else if (r[0][0] >= r[1][1] && r[0][0] >= r[2][2]) {
        double s = 2.0 * sqrt(fmax(1.0 + r[0][0] - r[1][1] - r[2][2], 0.0)); /* 4x */
        if (!(s > 0.0))
            return dq_identity;
        q = dq_make(0.25 * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s,
                    (r[2][1] - r[1][2]) / s);
    } else if (r[1][1] >= r[2][2]) {
        double s = 2.0 * sqrt(fmax(1.0 + r[1][1] - r[0][0] - r[2][2], 0.0)); /* 4y */
        if (!(s > 0.0))
            return dq_identity;
        q = dq_make((r[0][1] + r[1][0]) / s, 0.25 * s, (r[1][2] + r[2][1]) / s,
                    (r[0][2] - r[2][0]) / s);
    } else {
        double s = 2.0 * sqrt(fmax(1.0 + r[2][2] - r[0][0] - r[1][1], 0.0)); /* 4z */
        if (!(s > 0.0))
            return dq_identity;
        q = dq_make((r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25 * s,
                    (r[1][0] - r[0][1]) / s);
    }
    return dq_normalize(q);
}

/* ---- vec3 ---- */

rf_vec3 rf_vec3_make(float x, float y, float z)
{
    rf_vec3 r = {x, y, z};
    return r;
}

rf_vec3 rf_vec3_add(rf_vec3 a, rf_vec3 b)
{
    return rf_vec3_make(a.x + b.x, a.y + b.y, a.z + b.z);
}

rf_vec3 rf_vec3_sub(rf_vec3 a, rf_vec3 b)
{
    return rf_vec3_make(a.x - b.x, a.y - b.y, a.z - b.z);
}

rf_vec3 rf_vec3_scale(rf_vec3 a, float s)
{
    return rf_vec3_make(a.x * s, a.y * s, a.z * s);
}

float rf_vec3_dot(rf_vec3 a, rf_vec3 b)
{
    return (float)dv_dot(dv_from(a), dv_from(b));
}

rf_vec3 rf_vec3_cross(rf_vec3 a, rf_vec3 b)
{
    /* Products of floats are exact in double: one rounding per component. */
    return dv_to(dv_cross(dv_from(a), dv_from(b)));
}

float rf_vec3_length(rf_vec3 a)
{
    return (float)dv_length(dv_from(a));
}

float rf_vec3_distance(rf_vec3 a, rf_vec3 b)
{
    dvec3 d = {(double)a.x - b.x, (double)a.y - b.y, (double)a.z - b.z};
    return (float)dv_length(d);
}

rf_vec3 rf_vec3_normalize(rf_vec3 a)
{
    dvec3 d = dv_from(a);
    double len = dv_length(d);
    if (!(len > 0.0) || !isfinite(len))
        return rf_vec3_make(0.0f, 0.0f, 0.0f);
    return dv_to(dv_scale(d, 1.0 / len));
}

/* (1 - t) a + t b: exact at both ends. */
rf_vec3 rf_vec3_lerp(rf_vec3 a, rf_vec3 b, float t)
{
    double u = 1.0 - (double)t;
    dvec3 r = {u * a.x + (double)t * b.x, u * a.y + (double)t * b.y, u * a.z + (double)t * b.z};
    return dv_to(r);
}

rf_vec3 rf_vec3_mean(const rf_vec3 *v, size_t n)
{
    dvec3 s = {0.0, 0.0, 0.0};
    if (!v || n == 0)
        return rf_vec3_make(0.0f, 0.0f, 0.0f);
    for (size_t i = 0; i < n; i++) {
        s.x += v[i].x;
        s.y += v[i].y;
        s.z += v[i].z;
    }
    return dv_to(dv_scale(s, 1.0 / (double)n));
}

int rf_vec3_is_finite(rf_vec3 a)
{
    return isfinite(a.x) && isfinite(a.y) && isfinite(a.z);
}

/* ---- quaternions ---- */

rf_quat rf_quat_identity(void)
{
    return rf_quat_make(0.0f, 0.0f, 0.0f, 1.0f);
}

rf_quat rf_quat_make(float x, float y, float z, float w)
{
    rf_quat r = {x, y, z, w};
    return r;
}

rf_quat rf_quat_mul(rf_quat a, rf_quat b)
{
    return dq_to(dq_mul(dq_from(a), dq_from(b)));
}

rf_quat rf_quat_conjugate(rf_quat q)
{
    return rf_quat_make(-q.x, -q.y, -q.z, q.w);
}

/* conj(q) / |q|^2, so non-unit quaternions invert exactly too. */
rf_quat rf_quat_inverse(rf_quat q)
{
    dquat d = dq_from(q);
    double n2 = dq_dot(d, d);
    if (!(n2 > 0.0) || !isfinite(n2))
        return rf_quat_identity();
    d = dq_conj(d);
    return dq_to(dq_make(d.x / n2, d.y / n2, d.z / n2, d.w / n2));
}

float rf_quat_dot(rf_quat a, rf_quat b)
{
    return (float)dq_dot(dq_from(a), dq_from(b));
}

float rf_quat_length(rf_quat q)
{
    dquat d = dq_from(q);
    return (float)sqrt(dq_dot(d, d));
}

rf_quat rf_quat_normalize(rf_quat q)
{
    return dq_to(dq_normalize(dq_from(q)));
}

rf_quat rf_quat_negate(rf_quat q)
{
    return rf_quat_make(-q.x, -q.y, -q.z, -q.w);
}

rf_quat rf_quat_align(rf_quat q, rf_quat ref)
{
    return dq_dot(dq_from(q), dq_from(ref)) < 0.0 ? rf_quat_negate(q) : q;
}

/*
 * 2 atan2(|v|, |w|) stays accurate for tiny angles, where acos(w) loses
 * everything, and accepts non-unit input. Non-finite input gives NaN.
 */
float rf_quat_angle(rf_quat q)
{
    if (!rf_quat_is_finite(q))
        return NAN;
    return (float)dq_angle(dq_from(q));
}

/* Angle of b * conj(a); the |w| in dq_angle picks the shorter way round. */
float rf_quat_angle_between(rf_quat a, rf_quat b)
{
    if (!rf_quat_is_finite(a) || !rf_quat_is_finite(b))
        return NAN;
    return (float)dq_angle(dq_mul(dq_from(b), dq_conj(dq_from(a))));
}

static dquat dq_nlerp(dquat a, dquat b, double t)
{
    double u = 1.0 - t;
    return dq_normalize(
        dq_make(u * a.x + t * b.x, u * a.y + t * b.y, u * a.z + t * b.z, u * a.w + t * b.w));
}

/*
 * Both ends are normalized first; b is negated when dot(a, b) < 0 so the
 * path is the shorter one (then slerp(a, b, 1) == -b, the same rotation).
 * t outside [0, 1] extrapolates along the same great circle.
 */
rf_quat rf_quat_slerp(rf_quat a, rf_quat b, float t)
{
    dquat qa = dq_normalize(dq_from(a)), qb = dq_normalize(dq_from(b));
    if (dq_dot(qa, qb) < 0.0)
        qb = dq_neg(qb);
    /* Angle between the 4-vectors, accurate at both small and large angles. */
    dquat df = dq_make(qa.x - qb.x, qa.y - qb.y, qa.z - qb.z, qa.w - qb.w);
    dquat sm = dq_make(qa.x + qb.x, qa.y + qb.y, qa.z + qb.z, qa.w + qb.w);
    double omega = 2.0 * atan2(sqrt(dq_dot(df, df)), sqrt(dq_dot(sm, sm)));
    if (omega < SLERP_NLERP_EPS)
        return dq_to(dq_nlerp(qa, qb, t));
    double so = sin(omega);
    double wa = sin((1.0 - (double)t) * omega) / so, wb = sin((double)t * omega) / so;
    return dq_to(dq_normalize(dq_make(wa * qa.x + wb * qb.x, wa * qa.y + wb * qb.y,
                                      wa * qa.z + wb * qb.z, wa * qa.w + wb * qb.w)));
}

rf_quat rf_quat_nlerp(rf_quat a, rf_quat b, float t)
{
    dquat qa = dq_normalize(dq_from(a)), qb = dq_normalize(dq_from(b));
    if (dq_dot(qa, qb) < 0.0)
        qb = dq_neg(qb);
    return dq_to(dq_nlerp(qa, qb, t));
}

/* d = b * a^-1, taken with w >= 0; d * a equals b up to sign. */
rf_quat rf_quat_between(rf_quat a, rf_quat b)
{
    dquat qa = dq_normalize(dq_from(a)), qb = dq_normalize(dq_from(b));
    dquat d = dq_mul(qb, dq_conj(qa));
    if (d.w < 0.0)
        d = dq_neg(d);
    return dq_to(dq_normalize(d));
}

/*
 * With c = from x to and d = from . to (exact-ish in double from float
 * input), the rotation is normalize(c, |from||to| + d). When d < 0 the
 * scalar part is rewritten as |c|^2 / (|from||to| - d) (Lagrange's
 * identity) so it does not cancel near the antiparallel case; only an
 * exactly zero cross product needs the explicit perpendicular axis.
 */
rf_quat rf_quat_from_to(rf_vec3 from, rf_vec3 to)
{
    dvec3 f = dv_from(from), t = dv_from(to);
    double ff = dv_dot(f, f), tt = dv_dot(t, t);
    if (!(ff > 0.0) || !(tt > 0.0) || !isfinite(ff) || !isfinite(tt))
        return rf_quat_identity();
    double ft = sqrt(ff) * sqrt(tt);
    dvec3 c = dv_cross(f, t);
    double d = dv_dot(f, t), cc = dv_dot(c, c);
    if (cc == 0.0) {
        if (d >= 0.0)
            return rf_quat_identity();
        /* Half turn about from x (the basis axis least aligned with from). */
        double ax = fabs(f.x), ay = fabs(f.y), az = fabs(f.z);
        dvec3 e = {0.0, 0.0, 0.0};
        if (ax <= ay && ax <= az)
            e.x = 1.0;
        else if (ay <= az)
            e.y = 1.0;
        else
            e.z = 1.0;
        dvec3 p = dv_cross(f, e);
        p = dv_scale(p, 1.0 / dv_length(p));
        return dq_to(dq_make(p.x, p.y, p.z, 0.0));
    }
    double w = d >= 0.0 ? ft + d : cc / (ft - d);
    return dq_to(dq_normalize(dq_make(c.x, c.y, c.z, w)));
}

/* The axis need not be unit; a zero or non-finite axis gives identity. */
rf_quat rf_quat_from_axis_angle(rf_vec3 axis, float angle)
{
    dvec3 a = dv_from(axis);
    double len = dv_length(a);
    if (!(len > 0.0) || !isfinite(len) || !isfinite(angle))
        return rf_quat_identity();
    double s = sin(0.5 * (double)angle) / len;
    return dq_to(dq_make(a.x * s, a.y * s, a.z * s, cos(0.5 * (double)angle)));
}

void rf_quat_to_axis_angle(rf_quat q, rf_vec3 *axis, float *angle)
{
    dquat d = dq_normalize(dq_from(q));
    if (d.w < 0.0)
        d = dq_neg(d);
    double s = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    rf_vec3 ax = rf_vec3_make(1.0f, 0.0f, 0.0f);
    double an = 0.0;
    if (s > 0.0) {
        ax = rf_vec3_make((float)(d.x / s), (float)(d.y / s), (float)(d.z / s));
        an = 2.0 * atan2(s, d.w);
    }
    if (axis)
        *axis = ax;
    if (angle)
        *angle = (float)an;
}

/*
 * v' = v + 2w (u x v) + 2 u x (u x v) with q normalized first, so a
 * non-unit q rotates like its direction (q v q^-1); zero q is identity.
 */
rf_vec3 rf_quat_rotate(rf_quat q, rf_vec3 v)
{
    dquat d = dq_normalize(dq_from(q));
    dvec3 u = {d.x, d.y, d.z}, p = dv_from(v);
    dvec3 c = dv_scale(dv_cross(u, p), 2.0);
    dvec3 cc = dv_cross(u, c);
    dvec3 r = {p.x + d.w * c.x + cc.x, p.y + d.w * c.y + cc.y, p.z + d.w * c.z + cc.z};
    return dv_to(r);
}

/*
 * Inputs are summed as given (a longer quaternion weighs more); each is
 * negated first when it points away from the running sum. A sum that
 * cancels to zero gives identity.
 */
rf_quat rf_quat_average(const rf_quat *q, size_t n)
{
    dquat s = {0.0, 0.0, 0.0, 0.0};
    if (!q || n == 0)
        return rf_quat_identity();
    for (size_t i = 0; i < n; i++) {
        dquat d = dq_from(q[i]);
        if (dq_dot(s, d) < 0.0)
            d = dq_neg(d);
        s = dq_make(s.x + d.x, s.y + d.y, s.z + d.z, s.w + d.w);
    }
    return dq_to(dq_normalize(s));
}

int rf_quat_is_finite(rf_quat q)
{
    return isfinite(q.x) && isfinite(q.y) && isfinite(q.z) && isfinite(q.w);
}

/*
 * q is normalized and taken with w >= 0, so the result has length in
 * [0, pi] and log(q) == log(-q). Non-finite q gives the zero vector.
 */
rf_vec3 rf_quat_log(rf_quat q)
{
    dquat d = dq_normalize(dq_from(q));
    if (d.w < 0.0)
        d = dq_neg(d);
    double s = sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
    if (!(s > 0.0))
        return rf_vec3_make(0.0f, 0.0f, 0.0f);
    double k = 2.0 * atan2(s, d.w) / s;
    dvec3 r = {d.x * k, d.y * k, d.z * k};
    return dv_to(r);
}

/* Unit quaternion of a rotation vector; non-finite input gives identity. */
rf_quat rf_quat_exp(rf_vec3 rotvec)
{
    dvec3 r = dv_from(rotvec);
    double a = dv_length(r);
    if (!(a > 0.0) || !isfinite(a))
        return rf_quat_identity();
    double k = sin(0.5 * a) / a;
    return dq_to(dq_normalize(dq_make(r.x * k, r.y * k, r.z * k, cos(0.5 * a))));
}

/* ---- Euler angles ---- */

/* Principal axes of each order, in application order. */
static const int euler_axes[6][3] = {
    {0, 1, 2}, /* XYZ */
    {0, 2, 1}, /* XZY */
    {1, 0, 2}, /* YXZ */
    {1, 2, 0}, /* YZX */
    {2, 0, 1}, /* ZXY */
    {2, 1, 0}, /* ZYX */
};

static const char *const euler_names[6] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};

static int euler_valid(rf_euler_order order)
{
    return (int)order >= 0 && (int)order < 6;
}

rf_quat rf_quat_from_euler(rf_euler_order order, rf_vec3 angles)
{
    if (!euler_valid(order))
        return rf_quat_identity();
    const int *ax = euler_axes[order];
    dquat q = dq_mul(dq_mul(dq_axis(ax[0], angles.x), dq_axis(ax[1], angles.y)),
                     dq_axis(ax[2], angles.z));
    return dq_to(dq_normalize(q));
}

/*
 * For R = Ri(a) Rj(b) Rk(c) with (i, j, k) a permutation of the axes and
 * s = +1 for a cyclic one (XYZ, YZX, ZXY), -1 otherwise:
 *   R[i][k] = s sin b,  cos b = |(R[i][i], R[i][j])|,
 *   a = atan2(-s R[j][k], R[k][k]),  c = atan2(-s R[i][j], R[i][i]).
 * At gimbal lock (cos b ~ 0) R reduces to Ri(a') Rj(b), whose column j is
 * Ri(a') e_j, so a' = atan2(s R[k][j], R[j][j]) and c = 0.
 * Results: a, c in [-pi, pi], b in [-pi/2, pi/2]. Invalid order gives zero.
 */
rf_vec3 rf_quat_to_euler(rf_euler_order order, rf_quat q)
{
    if (!euler_valid(order))
        return rf_vec3_make(0.0f, 0.0f, 0.0f);
    const int *ax = euler_axes[order];
    int i = ax[0], j = ax[1], k = ax[2];
    double s = (j == (i + 1) % 3) ? 1.0 : -1.0;
    double r[3][3];
    dq_to_rows(dq_from(q), r);

    double sb = s * r[i][k];
    double cb = sqrt(r[i][i] * r[i][i] + r[i][j] * r[i][j]);
    double a, b = atan2(sb, cb), c;
    if (cb < EULER_LOCK_EPS) {
        a = atan2(s * r[k][j], r[j][j]);
        c = 0.0;
    } else {
        a = atan2(-s * r[j][k], r[k][k]);
        c = atan2(-s * r[i][j], r[i][i]);
    }
    if (!d_finite3(a, b, c))
        return rf_vec3_make(0.0f, 0.0f, 0.0f);
    return rf_vec3_make((float)a, (float)b, (float)c);
}

rf_quat rf_quat_from_euler_zxy(float z, float x, float y)
{
    return rf_quat_from_euler(RF_EULER_ZXY, rf_vec3_make(z, x, y));
}

rf_vec3 rf_quat_to_euler_zxy(rf_quat q)
{
    return rf_quat_to_euler(RF_EULER_ZXY, q);
}

static char ascii_upper(char ch)
{
    return (ch >= 'a' && ch <= 'z') ? (char)(ch - 'a' + 'A') : ch;
}

/* Exactly three letters; *out is written only on success. */
int rf_euler_order_parse(rf_euler_order *out, const char *name)
{
    if (!out || !name)
        return RF_EINVAL;
    for (int o = 0; o < 6; o++) {
        const char *e = euler_names[o];
        int n = 0;
        while (n < 3 && name[n] && ascii_upper(name[n]) == e[n])
            n++;
        if (n == 3 && name[3] == '\0') {
            *out = (rf_euler_order)o;
            return 0;
        }
    }
    return RF_EINVAL;
}

/* NULL for a value outside the enum. */
const char *rf_euler_order_name(rf_euler_order order)
{
    return euler_valid(order) ? euler_names[order] : NULL;
}

/* ---- matrices ---- */

rf_mat3 rf_mat3_identity(void)
{
    rf_mat3 r = {{{1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 1.0f}}};
    return r;
}

rf_mat3 rf_mat3_mul(rf_mat3 a, rf_mat3 b)
{
    rf_mat3 r;
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++) {
            double s = 0.0;
            for (int k = 0; k < 3; k++)
                s += (double)a.m[k][row] * b.m[c][k];
            r.m[c][row] = (float)s;
        }
    return r;
}

rf_vec3 rf_mat3_mul_vec3(rf_mat3 m, rf_vec3 v)
{
    dvec3 r;
    r.x = (double)m.m[0][0] * v.x + (double)m.m[1][0] * v.y + (double)m.m[2][0] * v.z;
    r.y = (double)m.m[0][1] * v.x + (double)m.m[1][1] * v.y + (double)m.m[2][1] * v.z;
    r.z = (double)m.m[0][2] * v.x + (double)m.m[1][2] * v.y + (double)m.m[2][2] * v.z;
    return dv_to(r);
}

rf_mat3 rf_mat3_transpose(rf_mat3 m)
{
    rf_mat3 r;
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++)
            r.m[c][row] = m.m[row][c];
    return r;
}

/* q is normalized first; zero or non-finite q gives identity. */
rf_mat3 rf_mat3_from_quat(rf_quat q)
{
    double r[3][3];
    rf_mat3 m;
    dq_to_rows(dq_from(q), r);
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++)
            m.m[c][row] = (float)r[row][c];
    return m;
}

rf_quat rf_quat_from_mat3(rf_mat3 m)
{
    double r[3][3];
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++)
            r[row][c] = m.m[c][row];
    return dq_to(dq_from_rows(r));
}

rf_mat4 rf_mat4_identity(void)
{
    rf_mat4 r = {{{1.0f, 0.0f, 0.0f, 0.0f},
                  {0.0f, 1.0f, 0.0f, 0.0f},
                  {0.0f, 0.0f, 1.0f, 0.0f},
                  {0.0f, 0.0f, 0.0f, 1.0f}}};
    return r;
}

rf_mat4 rf_mat4_mul(rf_mat4 a, rf_mat4 b)
{
    rf_mat4 r;
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            double s = 0.0;
            for (int k = 0; k < 4; k++)
                s += (double)a.m[k][row] * b.m[c][k];
            r.m[c][row] = (float)s;
        }
    return r;
}

/* Columns 0..2 are the rotation's columns scaled by s.x, s.y, s.z. */
rf_mat4 rf_mat4_from_trs(rf_vec3 t, rf_quat r, rf_vec3 s)
{
    double rows[3][3];
    double sc[3] = {s.x, s.y, s.z};
    rf_mat4 m;
    dq_to_rows(dq_from(r), rows);
    for (int c = 0; c < 3; c++) {
        for (int row = 0; row < 3; row++)
            m.m[c][row] = (float)(rows[row][c] * sc[c]);
        m.m[c][3] = 0.0f;
    }
    m.m[3][0] = t.x;
    m.m[3][1] = t.y;
    m.m[3][2] = t.z;
    m.m[3][3] = 1.0f;
    return m;
}

/*
 * M (p, 1), divided by the resulting w when that is neither 1 nor 0 (it
 * is exactly 1 for affine matrices such as rf_mat4_from_trs).
 */
rf_vec3 rf_mat4_mul_point(rf_mat4 m, rf_vec3 p)
{
    double h[4];
    for (int row = 0; row < 4; row++)
        h[row] = (double)m.m[0][row] * p.x + (double)m.m[1][row] * p.y + (double)m.m[2][row] * p.z +
                 (double)m.m[3][row];
    dvec3 r = {h[0], h[1], h[2]};
    if (h[3] != 1.0 && h[3] != 0.0)
        r = dv_scale(r, 1.0 / h[3]);
    return dv_to(r);
}

/*
 * General inverse by Gauss-Jordan elimination with partial pivoting, in
 * double. "Singular" means a zero or non-finite determinant, or one below
 * MAT4_SINGULAR_EPS of the Hadamard bound (the product of the column
 * lengths), which is scale-independent so small uniform scales still invert.
 */
rf_mat4 rf_mat4_inverse(rf_mat4 m)
{
    double a[4][8]; /* [row][col]: the matrix, then the identity */
    double det = 1.0, bound = 1.0;
    rf_mat4 r;
    for (int c = 0; c < 4; c++) {
        double n2 = 0.0;
        for (int row = 0; row < 4; row++) {
            a[row][c] = m.m[c][row];
            a[row][c + 4] = (row == c) ? 1.0 : 0.0;
            n2 += a[row][c] * a[row][c];
        }
        bound *= sqrt(n2);
    }
    if (!(bound > 0.0) || !isfinite(bound))
        return rf_mat4_identity();
    for (int c = 0; c < 4; c++) {
        int p = c;
        for (int row = c + 1; row < 4; row++)
            if (fabs(a[row][c]) > fabs(a[p][c]))
                p = row;
        if (a[p][c] == 0.0)
            return rf_mat4_identity();
        if (p != c) {
            for (int k = 0; k < 8; k++) {
                double t = a[c][k];
                a[c][k] = a[p][k];
                a[p][k] = t;
            }
            det = -det;
        }
        double piv = a[c][c];
        det *= piv;
        for (int k = 0; k < 8; k++)
            a[c][k] /= piv;
        for (int row = 0; row < 4; row++) {
            if (row == c || a[row][c] == 0.0)
                continue;
            double f = a[row][c];
            for (int k = 0; k < 8; k++)
                a[row][k] -= f * a[c][k];
        }
    }
    if (!isfinite(det) || fabs(det) < MAT4_SINGULAR_EPS * bound)
        return rf_mat4_identity();
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++)
            r.m[c][row] = (float)a[row][c + 4];
    return r;
}
