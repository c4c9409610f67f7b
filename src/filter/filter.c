/*
 * filter.c - the filter primitives: averaging queue, DESP, quaternion DESP,
 * Holt (Kinect SDK joint filter), 1 Euro and a constant-acceleration Kalman
 * filter. Each is a caller-allocated state struct: constant time per sample,
 * no allocation, and a non-finite sample leaves the state untouched.
 *
 * Arithmetic is done in double and stored in float: the states are small
 * and a long take should not drift.
 */
#include "reflecta/filter.h"

#include <math.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#define DEG_PER_RAD (180.0 / RF_PI)
#define DEFAULT_DT  (1.0 / 30.0)

/* A usable quaternion sample: finite and not (nearly) zero. */
static int filter_quat_ok(rf_quat q)
{
    return rf_quat_is_finite(q) && rf_quat_length(q) > 1e-6f;
}

/* a^-1 * b with b moved into a's hemisphere: the rotation r with a*r = b
 * (a local, right-hand difference; a is a unit quaternion). */
static rf_quat filter_quat_local_between(rf_quat a, rf_quat b)
{
    return rf_quat_normalize(rf_quat_mul(rf_quat_conjugate(a), rf_quat_align(b, a)));
}

static float filter_angle_deg(rf_quat a, rf_quat b)
{
    return (float)(rf_quat_angle_between(a, b) * DEG_PER_RAD);
}

/* ==== averaging queue ==== */

int rf_average_init(rf_average *f, unsigned size)
{
    if (size < 1 || size > RF_AVERAGE_MAX)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "average size %u outside 1..%d", size,
                            RF_AVERAGE_MAX);
    memset(f, 0, sizeof *f);
    f->size = size;
    rf_average_reset(f);
    return 0;
}

void rf_average_reset(rf_average *f)
{
    f->count = 0;
    f->head = 0;
    f->last[0] = f->last[1] = f->last[2] = 0.0f;
    f->last[3] = 1.0f; /* identity for the quaternion form */
}

static void average_push(rf_average *f, const float *v)
{
    memcpy(f->slot[f->head], v, 4 * sizeof(float));
    f->head = (f->head + 1) % f->size;
    if (f->count < f->size)
        f->count++;
}

/* Index of the i-th queued sample, oldest first. */
static unsigned average_at(const rf_average *f, unsigned i)
{
    return (f->head + f->size - f->count + i) % f->size;
}

static void average_mean(rf_average *f, int dim)
{
    double s[3] = {0.0, 0.0, 0.0};
    for (unsigned i = 0; i < f->count; i++) {
        const float *v = f->slot[average_at(f, i)];
        for (int d = 0; d < dim; d++)
            s[d] += v[d];
    }
    for (int d = 0; d < dim; d++)
        f->last[d] = (float)(s[d] / (double)f->count);
}

float rf_average_float(rf_average *f, float x)
{
    if (!isfinite(x))
        return f->last[0];
    float v[4] = {x, 0.0f, 0.0f, 0.0f};
    average_push(f, v);
    average_mean(f, 1);
    return f->last[0];
}

rf_vec3 rf_average_vec3(rf_average *f, rf_vec3 x)
{
    if (rf_vec3_is_finite(x)) {
        float v[4] = {x.x, x.y, x.z, 0.0f};
        average_push(f, v);
        average_mean(f, 3);
    }
    return rf_vec3_make(f->last[0], f->last[1], f->last[2]);
}

rf_quat rf_average_quat(rf_average *f, rf_quat q)
{
    if (filter_quat_ok(q)) {
        rf_quat n = rf_quat_normalize(q);
        float v[4] = {n.x, n.y, n.z, n.w};
        average_push(f, v);
        double s[4] = {0.0, 0.0, 0.0, 0.0};
        for (unsigned i = 0; i < f->count; i++) {
            const float *u = f->slot[average_at(f, i)];
            double dot = s[0] * u[0] + s[1] * u[1] + s[2] * u[2] + s[3] * u[3];
            double sign = dot < 0.0 ? -1.0 : 1.0;
            for (int d = 0; d < 4; d++)
                s[d] += sign * u[d];
        }
        /* Sign-aligned unit samples never cancel: |s| >= 1. */
        rf_quat m =
            rf_quat_normalize(rf_quat_make((float)s[0], (float)s[1], (float)s[2], (float)s[3]));
        f->last[0] = m.x;
        f->last[1] = m.y;
        f->last[2] = m.z;
        f->last[3] = m.w;
    }
    return rf_quat_make(f->last[0], f->last[1], f->last[2], f->last[3]);
}

/* ==== DESP ==== */

int rf_desp_init(rf_desp *f, float alpha, float predict)
{
    if (!(alpha > 0.0f && alpha < 1.0f))
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "desp alpha %g outside (0, 1)", (double)alpha);
    if (!(predict >= 0.0f && predict <= 100.0f))
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "desp predict %g outside 0..100",
                            (double)predict);
    memset(f, 0, sizeof *f);
    f->alpha = alpha;
    f->predict = predict;
    return 0;
}

void rf_desp_reset(rf_desp *f)
{
    f->primed = 0;
    memset(f->s1, 0, sizeof f->s1);
    memset(f->s2, 0, sizeof f->s2);
    memset(f->last, 0, sizeof f->last);
}

static void desp_step(rf_desp *f, const float *x, int dim)
{
    double a = f->alpha;
    if (!f->primed) {
        for (int d = 0; d < dim; d++)
            f->s1[d] = f->s2[d] = x[d];
        f->primed = 1;
    } else {
        for (int d = 0; d < dim; d++) {
            double s1 = a * x[d] + (1.0 - a) * f->s1[d];
            f->s1[d] = (float)s1;
            f->s2[d] = (float)(a * s1 + (1.0 - a) * f->s2[d]);
        }
    }
    double k = a * f->predict / (1.0 - a);
    for (int d = 0; d < dim; d++)
        f->last[d] = (float)((2.0 + k) * f->s1[d] - (1.0 + k) * f->s2[d]);
}

float rf_desp_float(rf_desp *f, float x)
{
    if (isfinite(x))
        desp_step(f, &x, 1);
    return f->last[0];
}

rf_vec3 rf_desp_vec3(rf_desp *f, rf_vec3 x)
{
    if (rf_vec3_is_finite(x)) {
        float v[3] = {x.x, x.y, x.z};
        desp_step(f, v, 3);
    }
    return rf_vec3_make(f->last[0], f->last[1], f->last[2]);
}

/* ==== quaternion DESP ==== */

void rf_qdesp_params_preset(rf_qdesp_params *p, rf_qdesp_preset preset)
{
    static const float table[3][5] = {
        {0.5f, 0.5f, 0.5f, 0.05f, 0.04f}, /* Low */
        {0.5f, 0.1f, 0.5f, 0.1f, 0.1f},   /* Medium */
        {0.7f, 0.3f, 1.0f, 1.0f, 1.0f},   /* High, the original's default */
    };
    int i = preset >= RF_QDESP_LOW && preset <= RF_QDESP_HIGH ? (int)preset : RF_QDESP_HIGH;
    p->smoothing = table[i][0];
    p->correction = table[i][1];
    p->prediction = table[i][2];
    p->jitter_deg = table[i][3];
    p->maxdev_deg = table[i][4];
    p->forward_trend = 0;
}

static int qdesp_params_check(const rf_qdesp_params *p)
{
    if (!(p->smoothing >= 0.0f && p->smoothing <= 1.0f) ||
        !(p->correction >= 0.0f && p->correction <= 1.0f) ||
        !(p->prediction >= 0.0f && p->prediction <= 100.0f) || !(p->jitter_deg > 0.0f) ||
        !(p->maxdev_deg > 0.0f) || !isfinite(p->jitter_deg) || !isfinite(p->maxdev_deg))
        return rf_error_set(RF_EINVAL, NULL, 0, 0,
                            "qdesp parameters out of range (smoothing and correction 0..1, "
                            "prediction 0..100, jitter and maxdev > 0)");
    return 0;
}

int rf_qdesp_init(rf_qdesp *f, const rf_qdesp_params *p)
{
    int err = qdesp_params_check(p);
    if (err < 0)
        return err;
    memset(f, 0, sizeof *f);
    f->p = *p;
    rf_qdesp_reset(f);
    return 0;
}

void rf_qdesp_reset(rf_qdesp *f)
{
    f->primed = 0;
    f->f = f->t = f->last = rf_quat_identity();
}

rf_quat rf_qdesp_update(rf_qdesp *f, rf_quat q)
{
    if (!filter_quat_ok(q))
        return f->last;
    rf_quat v = rf_quat_normalize(q);
    if (!f->primed) {
        f->f = f->last = v;
        f->t = rf_quat_identity();
        f->primed = 1;
        return v;
    }
    const rf_qdesp_params *p = &f->p;
    rf_quat pf = f->f, pt = f->t;
    /* Jitter: small changes are pulled back towards the last estimate. */
    float a = filter_angle_deg(v, pf);
    rf_quat F = a <= p->jitter_deg ? rf_quat_slerp(pf, v, a / p->jitter_deg) : v;
    /* Double exponential smoothing towards the trend-extrapolated estimate. */
    F = rf_quat_slerp(F, rf_quat_mul(pf, pt), p->smoothing);
    rf_quat step =
        p->forward_trend ? filter_quat_local_between(pf, F) : filter_quat_local_between(F, pf);
    rf_quat T = rf_quat_slerp(pt, step, p->correction);
    rf_quat P = rf_quat_mul(F, rf_quat_slerp(rf_quat_identity(), T, p->prediction));
    float dev = filter_angle_deg(P, F);
    if (dev > p->maxdev_deg)
        P = rf_quat_slerp(F, P, p->maxdev_deg / dev);
    P = rf_quat_normalize(P);
    f->f = F;
    f->t = T;
    f->last = P;
    return P;
}

/* ==== Holt (Kinect SDK joint filter) ==== */

int rf_holt_params_preset(rf_holt_params *p, const char *name)
{
    static const struct {
        const char *name;
        float v[5];
    } table[] = {
        {"sdk18", {0.5f, 0.5f, 0.5f, 0.05f, 0.04f}}, {"v2", {0.25f, 0.25f, 0.25f, 0.03f, 0.05f}},
        {"low", {0.5f, 0.5f, 0.5f, 0.05f, 0.04f}},   {"medium", {0.5f, 0.1f, 0.5f, 0.1f, 0.1f}},
        {"high", {0.7f, 0.3f, 1.0f, 1.0f, 1.0f}},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        if (name && strcmp(name, table[i].name) == 0) {
            p->smoothing = table[i].v[0];
            p->correction = table[i].v[1];
            p->prediction = table[i].v[2];
            p->jitter = table[i].v[3];
            p->maxdev = table[i].v[4];
            p->fast = 0.0f;
            return 0;
        }
    }
    return rf_error_set(RF_EINVAL, NULL, 0, 0,
                        "unknown holt preset '%s' (valid: sdk18, v2, low, medium, high)",
                        name ? name : "");
}

int rf_holt_init(rf_holt *f, const rf_holt_params *p)
{
    if (!(p->smoothing >= 0.0f && p->smoothing <= 1.0f) ||
        !(p->correction >= 0.0f && p->correction <= 1.0f) ||
        !(p->prediction >= 0.0f && p->prediction <= 100.0f) || !(p->jitter > 0.0f) ||
        !(p->maxdev > 0.0f) || !isfinite(p->jitter) || !isfinite(p->maxdev) || !(p->fast >= 0.0f) ||
        !isfinite(p->fast))
        return rf_error_set(RF_EINVAL, NULL, 0, 0,
                            "holt parameters out of range (smoothing and correction 0..1, "
                            "prediction 0..100, jitter and maxdev > 0, fast >= 0)");
    memset(f, 0, sizeof *f);
    f->p = *p;
    return 0;
}

void rf_holt_reset(rf_holt *f)
{
    f->count = 0;
    f->raw = f->f = f->t = f->last = rf_vec3_make(0.0f, 0.0f, 0.0f);
}

rf_vec3 rf_holt_update(rf_holt *f, rf_vec3 x)
{
    if (!rf_vec3_is_finite(x))
        return f->last;
    const rf_holt_params *p = &f->p;
    rf_vec3 F, T;
    if (f->count == 0) {
        F = x;
        T = rf_vec3_make(0.0f, 0.0f, 0.0f);
    } else if (f->count == 1) {
        F = rf_vec3_scale(rf_vec3_add(x, f->raw), 0.5f);
        T = rf_vec3_lerp(f->t, rf_vec3_sub(F, f->f), p->correction);
    } else {
        float d = rf_vec3_distance(x, f->f);
        F = d <= p->jitter ? rf_vec3_lerp(f->f, x, d / p->jitter) : x;
        float sm = p->smoothing;
        if (p->fast > 0.0f) {
            float v = rf_vec3_length(f->t) / p->fast;
            sm /= 1.0f + v * v;
        }
        F = rf_vec3_lerp(F, rf_vec3_add(f->f, f->t), sm);
        T = rf_vec3_lerp(f->t, rf_vec3_sub(F, f->f), p->correction);
    }
    rf_vec3 P = rf_vec3_add(F, rf_vec3_scale(T, p->prediction));
    /* The prediction stays within maxdev of the raw sample. */
    rf_vec3 dv = rf_vec3_sub(P, x);
    float dd = rf_vec3_length(dv);
    if (dd > p->maxdev)
        P = rf_vec3_add(x, rf_vec3_scale(dv, p->maxdev / dd));
    f->raw = x;
    f->f = F;
    f->t = T;
    f->last = P;
    if (f->count < 2)
        f->count++;
    return P;
}

/* ==== 1 Euro ==== */

int rf_oneeuro_init(rf_oneeuro *f, const rf_oneeuro_params *p)
{
    if (!(p->mincutoff > 0.0f) || !(p->dcutoff > 0.0f) || !(p->beta >= 0.0f) ||
        !isfinite(p->mincutoff) || !isfinite(p->dcutoff) || !isfinite(p->beta) ||
        !(p->comp >= 0.0f && p->comp <= 1.0f))
        return rf_error_set(RF_EINVAL, NULL, 0, 0,
                            "oneeuro parameters out of range (mincutoff, dcutoff > 0; "
                            "beta >= 0; comp 0..1)");
    memset(f, 0, sizeof *f);
    f->p = *p;
    rf_oneeuro_reset(f);
    return 0;
}

void rf_oneeuro_reset(rf_oneeuro *f)
{
    f->primed = 0;
    memset(f->x, 0, sizeof f->x);
    memset(f->dx, 0, sizeof f->dx);
    memset(f->out, 0, sizeof f->out);
    f->x[3] = f->out[3] = 1.0f;
}

/* Smoothing factor of a first-order low-pass at cutoff Hz for a step dt. */
static double oneeuro_alpha(double cutoff, double dt)
{
    double tau = 1.0 / (2.0 * RF_PI * cutoff);
    return 1.0 / (1.0 + tau / dt);
}

static double oneeuro_dt(float dt)
{
    return isfinite(dt) && dt > 0.0f ? (double)dt : DEFAULT_DT;
}

/* The vector form over dim components; speed is the norm of the filtered
 * derivative. */
static void oneeuro_step(rf_oneeuro *f, const float *x, int dim, double dt)
{
    if (!f->primed) {
        for (int d = 0; d < dim; d++) {
            f->x[d] = f->out[d] = x[d];
            f->dx[d] = 0.0f;
        }
        f->primed = 1;
        return;
    }
    double ad = oneeuro_alpha(f->p.dcutoff, dt), speed2 = 0.0;
    for (int d = 0; d < dim; d++) {
        double dx = ((double)x[d] - f->x[d]) / dt;
        double edx = f->dx[d] + ad * (dx - f->dx[d]);
        f->dx[d] = (float)edx;
        speed2 += edx * edx;
    }
    double a = oneeuro_alpha(f->p.mincutoff + f->p.beta * sqrt(speed2), dt);
    double lead = (double)f->p.comp * (1.0 - a) / a * dt;
    for (int d = 0; d < dim; d++) {
        f->x[d] = (float)(f->x[d] + a * ((double)x[d] - f->x[d]));
        f->out[d] = (float)(f->x[d] + lead * f->dx[d]);
    }
}

float rf_oneeuro_float(rf_oneeuro *f, float x, float dt)
{
    if (isfinite(x))
        oneeuro_step(f, &x, 1, oneeuro_dt(dt));
    return f->out[0];
}

rf_vec3 rf_oneeuro_vec3(rf_oneeuro *f, rf_vec3 x, float dt)
{
    if (rf_vec3_is_finite(x)) {
        float v[3] = {x.x, x.y, x.z};
        oneeuro_step(f, v, 3, oneeuro_dt(dt));
    }
    return rf_vec3_make(f->out[0], f->out[1], f->out[2]);
}

rf_quat rf_oneeuro_quat(rf_oneeuro *f, rf_quat q, float dt_s)
{
    rf_quat prev = rf_quat_make(f->x[0], f->x[1], f->x[2], f->x[3]);
    if (!filter_quat_ok(q))
        return rf_quat_make(f->out[0], f->out[1], f->out[2], f->out[3]);
    rf_quat v = rf_quat_normalize(q);
    if (!f->primed) {
        f->x[0] = f->out[0] = v.x;
        f->x[1] = f->out[1] = v.y;
        f->x[2] = f->out[2] = v.z;
        f->x[3] = f->out[3] = v.w;
        memset(f->dx, 0, sizeof f->dx);
        f->primed = 1;
        return v;
    }
    double dt = oneeuro_dt(dt_s);
    /* Angular velocity in the filtered orientation's frame. */
    rf_vec3 w = rf_vec3_scale(rf_quat_log(filter_quat_local_between(prev, v)), (float)(1.0 / dt));
    double ad = oneeuro_alpha(f->p.dcutoff, dt);
    f->dx[0] = (float)(f->dx[0] + ad * (w.x - f->dx[0]));
    f->dx[1] = (float)(f->dx[1] + ad * (w.y - f->dx[1]));
    f->dx[2] = (float)(f->dx[2] + ad * (w.z - f->dx[2]));
    double speed = sqrt((double)f->dx[0] * f->dx[0] + (double)f->dx[1] * f->dx[1] +
                        (double)f->dx[2] * f->dx[2]);
    double a = oneeuro_alpha(f->p.mincutoff + f->p.beta * speed, dt);
    rf_quat x = rf_quat_slerp(prev, v, (float)a);
    f->x[0] = x.x;
    f->x[1] = x.y;
    f->x[2] = x.z;
    f->x[3] = x.w;
    float lead = (float)((double)f->p.comp * (1.0 - a) / a * dt);
    rf_quat out = rf_quat_mul(
        x, rf_quat_exp(rf_vec3_make(f->dx[0] * lead, f->dx[1] * lead, f->dx[2] * lead)));
    f->out[0] = out.x;
    f->out[1] = out.y;
    f->out[2] = out.z;
    f->out[3] = out.w;
    return out;
}

/* ==== constant-acceleration Kalman filter ==== */

/* Initial velocity and acceleration variances: wide enough for a limb
 * (a few m/s, tens of m/s^2) and for quaternion components. */
#define KALMAN_P0_VEL 10.0
#define KALMAN_P0_ACC 1000.0

int rf_kalman_init(rf_kalman *k, double q, double r)
{
    if (!(q > 0.0) || !(r > 0.0) || !isfinite(q) || !isfinite(r))
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "kalman q %g and r %g must be positive", q, r);
    memset(k, 0, sizeof *k);
    k->q = q;
    k->r = r;
    return 0;
}

void rf_kalman_reset(rf_kalman *k)
{
    k->primed = 0;
    memset(k->x, 0, sizeof k->x);
    memset(k->p, 0, sizeof k->p);
}

/* Full symmetric matrix from the stored upper triangle and back. */
static void kalman_unpack(const double *p, double m[3][3])
{
    m[0][0] = p[0];
    m[0][1] = m[1][0] = p[1];
    m[0][2] = m[2][0] = p[2];
    m[1][1] = p[3];
    m[1][2] = m[2][1] = p[4];
    m[2][2] = p[5];
}

void rf_kalman_predict(rf_kalman *k, double dt)
{
    if (!k->primed || !(dt > 0.0) || !isfinite(dt))
        return;
    double f[3][3] = {{1.0, dt, 0.5 * dt * dt}, {0.0, 1.0, dt}, {0.0, 0.0, 1.0}};
    double dt2 = dt * dt, dt3 = dt2 * dt, dt4 = dt3 * dt, dt5 = dt4 * dt;
    double q[3][3] = {{dt5 / 20.0, dt4 / 8.0, dt3 / 6.0},
                      {dt4 / 8.0, dt3 / 3.0, dt2 / 2.0},
                      {dt3 / 6.0, dt2 / 2.0, dt}};
    double p[3][3], fp[3][3], x[3];
    kalman_unpack(k->p, p);
    for (int i = 0; i < 3; i++) {
        x[i] = 0.0;
        for (int j = 0; j < 3; j++) {
            x[i] += f[i][j] * k->x[j];
            fp[i][j] = 0.0;
            for (int l = 0; l < 3; l++)
                fp[i][j] += f[i][l] * p[l][j];
        }
    }
    memcpy(k->x, x, sizeof x);
    double np[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0.0;
            for (int l = 0; l < 3; l++)
                s += fp[i][l] * f[j][l];
            np[i][j] = s + k->q * q[i][j];
        }
    k->p[0] = np[0][0];
    k->p[1] = np[0][1];
    k->p[2] = np[0][2];
    k->p[3] = np[1][1];
    k->p[4] = np[1][2];
    k->p[5] = np[2][2];
}

double rf_kalman_update(rf_kalman *k, double z, double scale)
{
    if (!isfinite(z))
        return 0.0;
    double r = k->r * (scale > 0.0 && isfinite(scale) ? scale : 1.0);
    if (!k->primed) {
        k->x[0] = z;
        k->x[1] = k->x[2] = 0.0;
        k->p[0] = r;
        k->p[1] = k->p[2] = k->p[4] = 0.0;
        k->p[3] = KALMAN_P0_VEL;
        k->p[5] = KALMAN_P0_ACC;
        k->primed = 1;
        return 0.0;
    }
    double s = k->p[0] + r, e = z - k->x[0];
    double g[3] = {k->p[0] / s, k->p[1] / s, k->p[2] / s};
    double c[3] = {k->p[0], k->p[1], k->p[2]}; /* first row of P before the update */
    for (int i = 0; i < 3; i++)
        k->x[i] += g[i] * e;
    k->p[0] -= g[0] * c[0];
    k->p[1] -= g[0] * c[1];
    k->p[2] -= g[0] * c[2];
    k->p[3] -= g[1] * c[1];
    k->p[4] -= g[1] * c[2];
    k->p[5] -= g[2] * c[2];
    return e * e / s;
}
