/*
 * calibration.c - the reflecta-2015 path's per-joint calibration
 * quaternions (solve.h): the identity, the "reflecta-2015" preset
 * (REFERENCE 1.3) and calibration text files, read and written.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/error.h"
#include "reflecta/kinect.h"
#include "reflecta/solve.h"
#include "reflecta/sys/error.h"

void rf_calibration_identity(rf_calibration *cal)
{
    for (int k = 0; k < RF_KJ_COUNT; k++)
        cal->q[k] = rf_quat_identity();
}

int rf_calibration_preset(rf_calibration *out, const char *name)
{
    /* REFERENCE 1.3, axis-angle in degrees; Up = +Y, Right = +X. */
    static const struct {
        int joint;
        float x, y, z, deg;
    } r2015[] = {
        {RF_KJ_SHOULDER_LEFT, 0, 1, 0, -180}, {RF_KJ_SHOULDER_RIGHT, 0, 1, 0, 180},
        {RF_KJ_ELBOW_LEFT, 0, 1, 0, -90},     {RF_KJ_ELBOW_RIGHT, 0, 1, 0, 90},
        {RF_KJ_WRIST_LEFT, 0, 1, 0, 180},     {RF_KJ_WRIST_RIGHT, 0, 1, 0, -180},
        {RF_KJ_HAND_LEFT, 0, 1, 0, 90},       {RF_KJ_HAND_RIGHT, 0, 1, 0, -90},
        {RF_KJ_KNEE_LEFT, 0, 1, 0, 90},       {RF_KJ_ANKLE_LEFT, 0, 1, 0, 90},
        {RF_KJ_KNEE_RIGHT, 0, 1, 0, -90},     {RF_KJ_ANKLE_RIGHT, 0, 1, 0, -90},
        {RF_KJ_FOOT_LEFT, 1, 0, 0, -90},      {RF_KJ_FOOT_RIGHT, 1, 0, 0, -90},
    };
    if (!name || strcmp(name, "reflecta-2015") != 0)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "unknown calibration preset '%s'",
                            name ? name : "(null)");
    rf_calibration_identity(out);
    for (size_t i = 0; i < sizeof r2015 / sizeof r2015[0]; i++) {
        /* Exact halves of the angle, so the +-180 degree entries come out as
         * pure quaternions (w = 0) rather than w = -4e-8. */
        double h = (double)r2015[i].deg * RF_PI / 360.0;
        float s = (float)sin(h), c = fabs(r2015[i].deg) == 180.0f ? 0.0f : (float)cos(h);
        out->q[r2015[i].joint] = rf_quat_make(r2015[i].x * s, r2015[i].y * s, r2015[i].z * s, c);
    }
    return 0;
}

/* A line cursor for the calibration text. */
typedef struct {
    const char *p, *end, *line_start, *name;
    long line;
} cal_lex;

static int cal_token(cal_lex *lx, const char **tok, size_t *len)
{
    while (lx->p < lx->end && (*lx->p == ' ' || *lx->p == '\t' || *lx->p == '\r'))
        lx->p++;
    if (lx->p < lx->end && *lx->p == '#')
        while (lx->p < lx->end && *lx->p != '\n')
            lx->p++;
    *tok = lx->p;
    while (lx->p < lx->end && !strchr(" \t\r\n#", *lx->p))
        lx->p++;
    *len = (size_t)(lx->p - *tok);
    return *len > 0;
}

static long cal_col(const cal_lex *lx, const char *at)
{
    return (long)(at - lx->line_start) + 1;
}

static int cal_number(cal_lex *lx, float *out)
{
    const char *tok;
    size_t len;
    char buf[64], *end;
    if (!cal_token(lx, &tok, &len))
        return rf_error_set(RF_EPARSE, lx->name, lx->line, cal_col(lx, tok), "expected a number");
    if (len >= sizeof buf)
        return rf_error_set(RF_EPARSE, lx->name, lx->line, cal_col(lx, tok), "number too long");
    memcpy(buf, tok, len);
    buf[len] = '\0';
    errno = 0;
    double v = strtod(buf, &end);
    if (*end || errno || !isfinite(v) || fabs(v) > 1e6)
        return rf_error_set(RF_EPARSE, lx->name, lx->line, cal_col(lx, tok), "bad number '%s'",
                            buf);
    *out = (float)v;
    return 0;
}

int rf_calibration_parse(rf_calibration *out, const char *text, size_t len, const char *name)
{
    cal_lex lx = {text, text + len, text, name ? name : "calibration", 1};
    rf_calibration cal;
    int header = 0, err;
    rf_calibration_identity(&cal);
    while (lx.p < lx.end) {
        const char *tok;
        size_t n;
        if (cal_token(&lx, &tok, &n)) {
            char word[48];
            if (n >= sizeof word)
                return rf_error_set(RF_EPARSE, lx.name, lx.line, cal_col(&lx, tok),
                                    "name too long");
            memcpy(word, tok, n);
            word[n] = '\0';
            if (!header) {
                float version;
                if (strcmp(word, "reflecta-calibration") != 0)
                    return rf_error_set(RF_EPARSE, lx.name, lx.line, cal_col(&lx, tok),
                                        "expected the header 'reflecta-calibration 1'");
                if ((err = cal_number(&lx, &version)) < 0)
                    return err;
                if (version != 1.0f)
                    return rf_error_set(RF_EUNSUP, lx.name, lx.line, 0,
                                        "calibration version %g (this reads 1)", (double)version);
                header = 1;
            } else {
                int k = rf_kinect_joint_from_name(word);
                float v[4];
                if (k < 0)
                    return rf_error_set(RF_EPARSE, lx.name, lx.line, cal_col(&lx, tok),
                                        "unknown joint '%s' (Kinect JointType names)", word);
                const char *save = lx.p, *kw;
                size_t kn;
                int axis = cal_token(&lx, &kw, &kn) && kn == 4 && memcmp(kw, "axis", 4) == 0;
                if (!axis)
                    lx.p = save;
                for (int i = 0; i < 4; i++)
                    if ((err = cal_number(&lx, &v[i])) < 0)
                        return err;
                rf_quat q = axis ? rf_quat_from_axis_angle(rf_vec3_make(v[0], v[1], v[2]),
                                                           v[3] * (float)RF_PI / 180.0f)
                                 : rf_quat_make(v[0], v[1], v[2], v[3]);
                if ((axis && !(rf_vec3_length(rf_vec3_make(v[0], v[1], v[2])) > 1e-6f)) ||
                    !(rf_quat_length(q) > 1e-6f))
                    return rf_error_set(RF_EPARSE, lx.name, lx.line, cal_col(&lx, tok),
                                        "joint %s: zero rotation", word);
                cal.q[k] = rf_quat_normalize(q);
            }
            if (cal_token(&lx, &tok, &n))
                return rf_error_set(RF_EPARSE, lx.name, lx.line, cal_col(&lx, tok),
                                    "unexpected '%.*s' at the end of the line",
                                    (int)(n < 24 ? n : 24), tok);
        }
        if (lx.p < lx.end) {
            if (*lx.p != '\n')
                return rf_error_set(RF_EPARSE, lx.name, lx.line, cal_col(&lx, lx.p),
                                    "unexpected character");
            lx.p++;
            lx.line++;
            lx.line_start = lx.p;
        }
    }
    if (!header)
        return rf_error_set(RF_EPARSE, lx.name, 1, 1, "empty calibration (no header)");
    *out = cal;
    return 0;
}

int rf_calibration_read_file(rf_calibration *out, const char *path)
{
    FILE *fp = fopen(path, "rb");
    char *text;
    size_t len = 0, cap = 1 << 14;
    int err;
    if (!fp)
        return rf_error_set(RF_EIO, path, 0, 0, "cannot open: %s", strerror(errno));
    text = malloc(cap);
    if (!text) {
        fclose(fp);
        return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
    }
    /* A calibration is a few hundred bytes; 1 MB is surely not one. */
    while (len < cap) {
        size_t got = fread(text + len, 1, cap - len, fp);
        len += got;
        if (got == 0)
            break;
        if (len == cap && cap < (1u << 20)) {
            char *nt = realloc(text, cap * 2);
            if (!nt) {
                free(text);
                fclose(fp);
                return rf_error_set(RF_ENOMEM, path, 0, 0, "out of memory");
            }
            text = nt;
            cap *= 2;
        }
    }
    if (ferror(fp))
        err = rf_error_set(RF_EIO, path, 0, 0, "read error");
    else if (len == cap)
        err = rf_error_set(RF_ERANGE, path, 0, 0, "too large for a calibration file");
    else
        err = rf_calibration_parse(out, text, len, path);
    free(text);
    fclose(fp);
    return err;
}

int rf_calibration_write(FILE *fp, const rf_calibration *cal)
{
    fprintf(fp, "reflecta-calibration 1\n"
                "# Per Kinect joint: the calibration quaternion x y z w (identity if absent).\n"
                "# local = inverse(Q_parent * C_parent) * (Q_joint * C_joint)\n");
    for (int k = 0; k < RF_KJ_COUNT; k++) {
        rf_quat q = cal->q[k];
        fprintf(fp, "%s %.9g %.9g %.9g %.9g\n", rf_kinect_joint_name(k), (double)q.x, (double)q.y,
                (double)q.z, (double)q.w);
    }
    return ferror(fp) ? rf_error_set(RF_EIO, NULL, 0, 0, "write error") : 0;
}

int rf_calibration_load(rf_calibration *out, const char *preset_or_path)
{
    if (preset_or_path && strcmp(preset_or_path, "reflecta-2015") == 0)
        return rf_calibration_preset(out, preset_or_path);
    if (!preset_or_path)
        return rf_error_set(RF_EINVAL, NULL, 0, 0, "no calibration named");
    return rf_calibration_read_file(out, preset_or_path);
}
