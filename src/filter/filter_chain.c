/*
 * filter_chain.c - the filter chain's syntax: the table of stages and their
 * parameters (also what `reflecta filters` lists), the parser with its
 * error messages, and the canonical spelling of a chain. The chain at run
 * time is filter_run.c.
 */
#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "filter_impl.h"
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#define ERR_WHERE "filter chain"

/* ==== the table of stages ==== */

typedef enum {
    PT_FLOAT,   /* number in [lo, hi] (open ends where flagged) */
    PT_AUTO,    /* number, or "auto" (stored as 0) */
    PT_UINT,    /* whole number in [lo, hi] */
    PT_ON,      /* targets: pos, rot, face joined by '+' */
    PT_QPRESET, /* low, medium, high (qdesp) */
    PT_HPRESET, /* sdk18, v2, low, medium, high (holt) */
    PT_TREND    /* original, forward */
} param_type;

typedef struct {
    param_type type;
    size_t offset; /* into filter_stage */
    double lo, hi;
    int lo_open, hi_open;
} param_bind;

typedef struct {
    const char *name;
    filter_kind kind;
    unsigned on_allowed;
    const param_bind *bind; /* parallel to the public info's params */
} kind_def;

#define OFF(field) offsetof(filter_stage, field)
#define P_ON                                                                                       \
    {                                                                                              \
        PT_ON, OFF(on), 0, 0, 0, 0                                                                 \
    }
#define P_INFERRED                                                                                 \
    {                                                                                              \
        PT_FLOAT, OFF(inferred), 0.0, 1.0, 0, 0                                                    \
    }
#define I_INFERRED                                                                                 \
    {                                                                                              \
        "inferred", "0.5",                                                                         \
            "weight of an Inferred sample's change (1: as Tracked; smaller "                       \
            "smooths Inferred joints harder)"                                                      \
    }

static const rf_filter_param_info average_info[] = {
    {"size", "8", "queue length N, 1..32 (the paper used 8, the original code 4)"},
    {"on", "pos+rot", "what to filter: pos, rot, face, joined by '+'"},
    I_INFERRED};
static const param_bind average_bind[] = {
    {PT_UINT, OFF(avg_size), 1, RF_AVERAGE_MAX, 0, 0}, P_ON, P_INFERRED};

static const rf_filter_param_info desp_info[] = {
    {"alpha", "0.33", "smoothing, 0 < alpha < 1 (LaViola: 0.25..0.5; smaller is smoother)"},
    {"predict", "0", "prediction horizon tau in frames, fractional allowed"},
    {"on", "pos", "pos, face"},
    I_INFERRED};
static const param_bind desp_bind[] = {{PT_FLOAT, OFF(desp_alpha), 0.0, 1.0, 1, 1},
                                       {PT_FLOAT, OFF(desp_predict), 0.0, 100.0, 0, 0},
                                       P_ON,
                                       P_INFERRED};

static const rf_filter_param_info qdesp_info[] = {
    {"preset", "high", "low, medium or high (the original's presets; high was its default)"},
    {"smoothing", "preset", "0..1"},
    {"correction", "preset", "0..1"},
    {"prediction", "preset", "frames, 0..100"},
    {"jitter", "preset", "jitter radius, degrees"},
    {"maxdev", "preset", "largest deviation of the prediction, degrees"},
    {"trend", "original",
     "original (between(F, prevF): points back in time, as the original "
     "and the Kinect SDK sample) or forward"},
    {"on", "rot", "rot, face (the head)"},
    I_INFERRED};
static const param_bind qdesp_bind[] = {{PT_QPRESET, 0, 0, 0, 0, 0},
                                        {PT_FLOAT, OFF(qdesp.smoothing), 0.0, 1.0, 0, 0},
                                        {PT_FLOAT, OFF(qdesp.correction), 0.0, 1.0, 0, 0},
                                        {PT_FLOAT, OFF(qdesp.prediction), 0.0, 100.0, 0, 0},
                                        {PT_FLOAT, OFF(qdesp.jitter_deg), 0.0, 180.0, 1, 0},
                                        {PT_FLOAT, OFF(qdesp.maxdev_deg), 0.0, 180.0, 1, 0},
                                        {PT_TREND, OFF(qdesp.forward_trend), 0, 0, 0, 0},
                                        P_ON,
                                        P_INFERRED};

static const rf_filter_param_info holt_info[] = {
    {"preset", "sdk18",
     "sdk18 (Kinect SDK 1.8 defaults), v2 (Kinect v2 sample KinectJointFilter), or the "
     "original's low, medium, high read as metres"},
    {"smoothing", "preset", "0..1"},
    {"correction", "preset", "0..1"},
    {"prediction", "preset", "frames, 0..100"},
    {"jitter", "preset", "jitter radius, metres"},
    {"maxdev", "preset", "largest distance of the output from the raw sample, metres"},
    {"fast", "0",
     "speed in m/s at which the smoothing halves (smoothing / (1 + (v/fast)^2)): "
     "smooth at rest, follow fast motion; 0: constant, as the SDK"},
    {"on", "pos", "pos, face (the head)"},
    I_INFERRED};
static const param_bind holt_bind[] = {{PT_HPRESET, 0, 0, 0, 0, 0},
                                       {PT_FLOAT, OFF(holt.smoothing), 0.0, 1.0, 0, 0},
                                       {PT_FLOAT, OFF(holt.correction), 0.0, 1.0, 0, 0},
                                       {PT_FLOAT, OFF(holt.prediction), 0.0, 100.0, 0, 0},
                                       {PT_FLOAT, OFF(holt.jitter), 0.0, 10.0, 1, 0},
                                       {PT_FLOAT, OFF(holt.maxdev), 0.0, 10.0, 1, 0},
                                       {PT_FLOAT, OFF(holt_fast), 0.0, 1000.0, 0, 0},
                                       P_ON,
                                       P_INFERRED};

static const rf_filter_param_info oneeuro_info[] = {
    {"mincutoff", "1", "cutoff at rest, Hz (positions)"},
    {"beta", "0", "cutoff increase per m/s of speed (raise in x10 steps to cut lag)"},
    {"dcutoff", "1", "cutoff of the speed estimate, Hz"},
    {"rmincutoff", "1", "cutoff at rest for orientations, Hz"},
    {"rbeta", "0", "cutoff increase per rad/s of angular speed"},
    {"comp", "0",
     "lag compensation 0..1: lead the output by this share of the low-pass's "
     "own delay along its speed estimate (0: the paper's filter)"},
    {"on", "pos+rot", "pos, rot, face"},
    I_INFERRED};
static const param_bind oneeuro_bind[] = {{PT_FLOAT, OFF(oe_pos.mincutoff), 0.0, 1000.0, 1, 0},
                                          {PT_FLOAT, OFF(oe_pos.beta), 0.0, 1e6, 0, 0},
                                          {PT_FLOAT, OFF(oe_pos.dcutoff), 0.0, 1000.0, 1, 0},
                                          {PT_FLOAT, OFF(oe_rot.mincutoff), 0.0, 1000.0, 1, 0},
                                          {PT_FLOAT, OFF(oe_rot.beta), 0.0, 1e6, 0, 0},
                                          {PT_FLOAT, OFF(oe_pos.comp), 0.0, 1.0, 0, 0},
                                          P_ON,
                                          P_INFERRED};

static const rf_filter_param_info kalman_info[] = {
    {"q", "2000",
     "process noise at rest: jerk spectral density, m^2/s^5 (larger follows "
     "faster motion, smooths less)"},
    {"beta", "0",
     "growth of q with speed, q (1 + beta v^2) with v in m/s: smooth hard when "
     "still, follow when fast"},
    {"noise", "auto",
     "position noise, mm (auto: measured online per joint and axis, running "
     "median of second differences, robust to spikes)"},
    {"rq", "2000", "process noise for orientations at rest (quaternion units^2/s^5)"},
    {"rbeta", "0", "growth of rq with angular speed, per (rad/s)^2"},
    {"rnoise", "auto", "orientation noise, degrees (auto: measured online)"},
    {"predict", "0", "frames to extrapolate ahead (0: the filtered value)"},
    {"on", "pos+rot", "pos, rot"},
    I_INFERRED};
static const param_bind kalman_bind[] = {{PT_FLOAT, OFF(kalman.q), 0.0, 1e12, 1, 0},
                                         {PT_FLOAT, OFF(kalman.beta), 0.0, 1e12, 0, 0},
                                         {PT_AUTO, OFF(kalman.noise_mm), 0.0, 1e4, 0, 0},
                                         {PT_FLOAT, OFF(kalman.rq), 0.0, 1e12, 1, 0},
                                         {PT_FLOAT, OFF(kalman.rbeta), 0.0, 1e12, 0, 0},
                                         {PT_AUTO, OFF(kalman.rnoise_deg), 0.0, 180.0, 0, 0},
                                         {PT_FLOAT, OFF(kalman.predict), 0.0, 100.0, 0, 0},
                                         P_ON,
                                         P_INFERRED};

static const rf_filter_param_info deadband_info[] = {
    {"radius", "0.01",
     "metres: a change of d < radius moves the output by d^2/radius (the "
     "Kinect SDK's jitter radius alone); larger changes pass unchanged"},
    {"k", "0",
     "adaptive radius: at least k times the joint's noise, measured online from the "
     "running median of second differences (0: the fixed radius only)"},
    {"rradius", "1", "the same for orientations, degrees"},
    {"on", "pos+rot", "pos, rot, face (weights: radius in weight units)"}};
static const param_bind deadband_bind[] = {{PT_FLOAT, OFF(db_radius), 0.0, 10.0, 1, 0},
                                           {PT_FLOAT, OFF(db_k), 0.0, 100.0, 0, 0},
                                           {PT_FLOAT, OFF(db_rradius_deg), 0.0, 180.0, 1, 0},
                                           P_ON};

static const rf_filter_param_info outlier_info[] = {
    {"accel", "200",
     "largest acceleration of a joint, m/s^2: a sample farther than that from "
     "the constant-velocity prediction is rejected"},
    {"margin", "0.04", "noise allowance added to the acceleration bound, metres"},
    {"bone", "0.3", "bone-length tolerance, relative to the running length (0: off)"},
    {"rjump", "0",
     "degrees: an orientation this far from the constant-rate prediction is "
     "held (0: off); a rejected position holds its orientation too"},
    {"hold", "3", "consecutive rejections after which a jump is accepted as real"}};
static const param_bind outlier_bind[] = {{PT_FLOAT, OFF(outlier.accel), 0.0, 1e5, 1, 0},
                                          {PT_FLOAT, OFF(outlier.margin), 0.0, 10.0, 0, 0},
                                          {PT_FLOAT, OFF(outlier.bone), 0.0, 10.0, 0, 0},
                                          {PT_FLOAT, OFF(outlier.rjump), 0.0, 180.0, 0, 0},
                                          {PT_UINT, OFF(outlier.hold), 0, 1000, 0, 0}};

static const rf_filter_param_info fill_info[] = {
    {"max", "10", "longest gap bridged, frames (NotTracked joints, missing orientations)"},
    {"on", "pos+rot", "pos, rot"}};
static const param_bind fill_bind[] = {{PT_UINT, OFF(fill_max), 1, 100000, 0, 0}, P_ON};

static const rf_filter_param_info offline_info[] = {
    {"noise", "auto", "position noise, mm (auto: measured per joint and axis in the take)"},
    {"rnoise", "auto", "orientation noise, degrees (auto: measured)"},
    {"smooth", "1",
     "scale of the process noise the likelihood picks (<1 smoother, >1 "
     "closer to the input)"},
    {"outliers", "4", "reject samples this many robust sigmas off the first pass (0: off)"},
    {"jump", "0.05", "and at least this far off, metres (orientations: 0.5 rad per 0.05 m)"},
    {"gap", "30", "longest gap bridged, frames"},
    {"on", "pos+rot", "pos, rot, face"}};
static const param_bind offline_bind[] = {{PT_AUTO, OFF(offline.noise_mm), 0.0, 1e4, 0, 0},
                                          {PT_AUTO, OFF(offline.rnoise_deg), 0.0, 180.0, 0, 0},
                                          {PT_FLOAT, OFF(offline.smooth), 0.0, 1e6, 1, 0},
                                          {PT_FLOAT, OFF(offline.outliers), 0.0, 100.0, 0, 0},
                                          {PT_FLOAT, OFF(offline.jump), 0.0, 10.0, 0, 0},
                                          {PT_UINT, OFF(offline.gap), 0, 100000, 0, 0},
                                          P_ON};

#define N_(a) (sizeof(a) / sizeof((a)[0]))

static const rf_filter_info filter_infos[FK_COUNT] = {
    {"average", "mean of the last N samples (the original's averaging queue)", 0, average_info,
     N_(average_info)},
    {"desp", "double exponential smoothing-based prediction (LaViola 2003)", 0, desp_info,
     N_(desp_info)},
    {"qdesp", "the original's quaternion double exponential filter with presets", 0, qdesp_info,
     N_(qdesp_info)},
    {"holt", "Kinect SDK joint filter: Holt smoothing with jitter radius and max deviation", 0,
     holt_info, N_(holt_info)},
    {"oneeuro", "1 Euro filter: adaptive low-pass, less lag when fast (Casiez et al. 2012)", 0,
     oneeuro_info, N_(oneeuro_info)},
    {"kalman", "causal constant-acceleration Kalman filter, noise measured online per joint", 0,
     kalman_info, N_(kalman_info)},
    {"deadband",
     "soft dead band: holds still joints still, lets motion through (no lag for "
     "changes above the radius)",
     0, deadband_info, N_(deadband_info)},
    {"outlier", "reject jumps no body can make in a frame and bone-length breaks", 0, outlier_info,
     N_(outlier_info)},
    {"fill", "bridge NotTracked joints and missing orientations (flagged FILLED)", 0, fill_info,
     N_(fill_info)},
    {"offline",
     "zero-lag RTS smoother over the whole take, noise measured, outliers and gaps "
     "handled",
     1, offline_info, N_(offline_info)},
};

static const kind_def kind_defs[FK_COUNT] = {
    {"average", FK_AVERAGE, ON_POS | ON_ROT | ON_FACE, average_bind},
    {"desp", FK_DESP, ON_POS | ON_FACE, desp_bind},
    {"qdesp", FK_QDESP, ON_ROT | ON_FACE, qdesp_bind},
    {"holt", FK_HOLT, ON_POS | ON_FACE, holt_bind},
    {"oneeuro", FK_ONEEURO, ON_POS | ON_ROT | ON_FACE, oneeuro_bind},
    {"kalman", FK_KALMAN, ON_POS | ON_ROT, kalman_bind},
    {"deadband", FK_DEADBAND, ON_POS | ON_ROT | ON_FACE, deadband_bind},
    {"outlier", FK_OUTLIER, ON_POS, outlier_bind},
    {"fill", FK_FILL, ON_POS | ON_ROT, fill_bind},
    {"offline", FK_OFFLINE, ON_POS | ON_ROT | ON_FACE, offline_bind},
};

size_t rf_filter_list(const rf_filter_info **out)
{
    *out = filter_infos;
    return FK_COUNT;
}

static void stage_defaults(filter_stage *s, filter_kind kind)
{
    memset(s, 0, sizeof *s);
    s->kind = kind;
    s->inferred = 0.5f;
    s->avg_size = 8;
    s->desp_alpha = 0.33f;
    s->desp_predict = 0.0f;
    rf_qdesp_params_preset(&s->qdesp, RF_QDESP_HIGH);
    rf_holt_params_preset(&s->holt, "sdk18");
    s->oe_pos.mincutoff = s->oe_rot.mincutoff = 1.0f;
    s->oe_pos.beta = s->oe_rot.beta = 0.0f;
    s->oe_pos.dcutoff = s->oe_rot.dcutoff = 1.0f;
    s->db_radius = 0.01f;
    s->db_rradius_deg = 1.0f;
    s->kalman.q = 2000.0f;
    s->kalman.rq = 2000.0f;
    s->outlier.accel = 200.0f;
    s->outlier.margin = 0.04f;
    s->outlier.bone = 0.3f;
    s->outlier.rjump = 0.0f;
    s->outlier.hold = 3;
    s->fill_max = 10;
    s->offline.smooth = 1.0f;
    s->offline.outliers = 4.0f;
    s->offline.jump = 0.05f;
    s->offline.gap = 30;
    switch (kind) {
    case FK_DESP:
    case FK_HOLT:
    case FK_OUTLIER:
        s->on = ON_POS;
        break;
    case FK_QDESP:
        s->on = ON_ROT;
        break;
    default:
        s->on = ON_POS | ON_ROT;
        break;
    }
}

/* ==== parsing ==== */

static void names_of_params(char *buf, size_t size, const rf_filter_info *info)
{
    size_t n = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < info->param_count && n < size; i++)
        n += (size_t)snprintf(buf + n, size - n, "%s%s", i ? ", " : "", info->params[i].name);
}

static void names_of_kinds(char *buf, size_t size)
{
    size_t n = (size_t)snprintf(buf, size, "none, live");
    for (size_t i = 0; i < FK_COUNT && n < size; i++)
        n += (size_t)snprintf(buf + n, size - n, ", %s", filter_infos[i].name);
}

/* A token of the spec: [b, e) with its 1-based column. */
typedef struct {
    const char *b, *e;
    long col;
} tok;

static tok tok_trim(const char *b, const char *e, const char *spec)
{
    while (b < e && isspace((unsigned char)*b))
        b++;
    while (e > b && isspace((unsigned char)e[-1]))
        e--;
    tok t = {b, e, (long)(b - spec) + 1};
    return t;
}

static int tok_is(tok t, const char *word)
{
    size_t n = strlen(word);
    return (size_t)(t.e - t.b) == n && strncmp(t.b, word, n) == 0;
}

static int parse_fail(const char *spec, long col, const char *fmt, const char *a, const char *b,
                      const char *c)
{
    char msg[400];
    snprintf(msg, sizeof msg, fmt, a, b, c);
    return rf_error_set(RF_EINVAL, ERR_WHERE, 0, 0, "\"%s\", column %ld: %s", spec, col, msg);
}

static int parse_number(tok v, double *out)
{
    char buf[64];
    size_t n = (size_t)(v.e - v.b);
    if (n == 0 || n >= sizeof buf)
        return -1;
    memcpy(buf, v.b, n);
    buf[n] = '\0';
    char *end;
    double d = strtod(buf, &end);
    if (*end || !isfinite(d))
        return -1;
    *out = d;
    return 0;
}

static int parse_on(tok v, unsigned *out)
{
    unsigned on = 0;
    const char *p = v.b;
    while (p < v.e) {
        const char *q = p;
        while (q < v.e && *q != '+')
            q++;
        tok w = {p, q, 0};
        if (tok_is(w, "pos"))
            on |= ON_POS;
        else if (tok_is(w, "rot"))
            on |= ON_ROT;
        else if (tok_is(w, "face"))
            on |= ON_FACE;
        else
            return -1;
        p = q < v.e ? q + 1 : q;
    }
    if (!on)
        return -1;
    *out = on;
    return 0;
}

static int set_param(filter_stage *s, const kind_def *kd, const rf_filter_info *info, size_t pi,
                     tok v, const char *spec)
{
    const param_bind *b = &kd->bind[pi];
    const char *pname = info->params[pi].name;
    char val[64];
    snprintf(val, sizeof val, "%.*s", (int)(v.e - v.b), v.b);
    double d;
    unsigned on;
    char range[96];
    switch (b->type) {
    case PT_QPRESET:
        if (strcmp(val, "low") == 0)
            rf_qdesp_params_preset(&s->qdesp, RF_QDESP_LOW);
        else if (strcmp(val, "medium") == 0)
            rf_qdesp_params_preset(&s->qdesp, RF_QDESP_MEDIUM);
        else if (strcmp(val, "high") == 0)
            rf_qdesp_params_preset(&s->qdesp, RF_QDESP_HIGH);
        else
            return parse_fail(spec, v.col, "unknown %s preset '%s' (valid: low, medium, high)",
                              kd->name, val, "");
        return 0;
    case PT_HPRESET:
        if (rf_holt_params_preset(&s->holt, val) < 0)
            return parse_fail(spec, v.col,
                              "unknown %s preset '%s' (valid: sdk18, v2, low, medium, high)",
                              kd->name, val, "");
        return 0;
    case PT_TREND:
        if (strcmp(val, "original") == 0)
            s->qdesp.forward_trend = 0;
        else if (strcmp(val, "forward") == 0)
            s->qdesp.forward_trend = 1;
        else
            return parse_fail(spec, v.col, "%s trend '%s' is not original or forward", kd->name,
                              val, "");
        return 0;
    case PT_ON:
        if (parse_on(v, &on) < 0)
            return parse_fail(spec, v.col, "%s: on=%s: expected pos, rot, face joined by '+'",
                              kd->name, val, "");
        if (on & ~kd->on_allowed)
            return parse_fail(spec, v.col, "%s cannot filter '%s' (valid: %s)", kd->name, val,
                              info->params[pi].help);
        s->on = on;
        return 0;
    case PT_AUTO:
        if (strcmp(val, "auto") == 0) {
            *(float *)((char *)s + b->offset) = 0.0f;
            return 0;
        }
        /* fall through */
    case PT_FLOAT:
    case PT_UINT:
        break;
    }
    if (b->lo_open && b->hi_open)
        snprintf(range, sizeof range, "between %g and %g, exclusive", b->lo, b->hi);
    else if (b->lo_open)
        snprintf(range, sizeof range, "above %g, at most %g", b->lo, b->hi);
    else
        snprintf(range, sizeof range, "%g..%g%s", b->lo, b->hi,
                 b->type == PT_UINT ? ", whole" : "");
    if (parse_number(v, &d) < 0)
        return parse_fail(spec, v.col, "%s: '%s' is not a number%s", pname, val,
                          b->type == PT_AUTO ? " or auto" : "");
    if (d < b->lo || d > b->hi || (b->lo_open && d <= b->lo) || (b->hi_open && d >= b->hi) ||
        (b->type == PT_UINT && d != floor(d)))
        return parse_fail(spec, v.col, "%s=%s is out of range (%s)", pname, val, range);
    /* The value is stored as a float: one that rounds onto an open end (1e-300
     * to 0) would be accepted here and refused when its canonical form is read. */
    double fd = (double)(float)d;
    if (b->type != PT_UINT && ((b->lo_open && fd <= b->lo) || (b->hi_open && fd >= b->hi)))
        return parse_fail(spec, v.col, "%s=%s is out of range (%s, as a 32-bit float)", pname, val,
                          range);
    if (b->type == PT_UINT)
        *(unsigned *)((char *)s + b->offset) = (unsigned)d;
    else
        *(float *)((char *)s + b->offset) = (float)d;
    return 0;
}

/* Parses "k=v,k=v" (or a first bare value) for stage s. Presets first, so
 * that explicit parameters override them wherever they appear. */
static int parse_params(filter_stage *s, const kind_def *kd, tok params, const char *text,
                        const char *spec, long live_col)
{
    const rf_filter_info *info = &filter_infos[kd->kind];
    struct {
        size_t pi;
        tok v;
    } items[32];
    size_t n = 0;
    const char *p = params.b;
    while (p <= params.e && params.b < params.e) {
        const char *q = p;
        while (q < params.e && *q != ',')
            q++;
        tok item = tok_trim(p, q, text);
        if (live_col)
            item.col = live_col;
        if (item.b == item.e)
            return parse_fail(spec, item.col, "empty parameter in '%s'", kd->name, "", "");
        const char *eq = item.b;
        while (eq < item.e && *eq != '=')
            eq++;
        size_t pi = 0;
        tok v;
        if (eq == item.e) {
            if (n > 0)
                return parse_fail(spec, item.col, "%s: only the first value may omit its name",
                                  kd->name, "", "");
            v = item;
        } else {
            tok key = tok_trim(item.b, eq, text);
            v = tok_trim(eq + 1, item.e, text);
            if (live_col)
                key.col = v.col = live_col;
            for (pi = 0; pi < info->param_count; pi++)
                if (tok_is(key, info->params[pi].name))
                    break;
            if (pi == info->param_count) {
                char valid[256], kname[64];
                names_of_params(valid, sizeof valid, info);
                snprintf(kname, sizeof kname, "%.*s", (int)(key.e - key.b), key.b);
                return parse_fail(spec, key.col, "filter '%s' has no parameter '%s' (valid: %s)",
                                  kd->name, kname, valid);
            }
        }
        if (v.b == v.e)
            return parse_fail(spec, v.col, "%s: %s needs a value", kd->name, info->params[pi].name,
                              "");
        if (n == sizeof items / sizeof items[0])
            return parse_fail(spec, item.col, "too many parameters for '%s'", kd->name, "", "");
        items[n].pi = pi;
        items[n].v = v;
        n++;
        p = q + 1;
    }
    int err;
    for (int pass = 0; pass < 2; pass++)
        for (size_t i = 0; i < n; i++) {
            param_type t = kd->bind[items[i].pi].type;
            int is_preset = t == PT_QPRESET || t == PT_HPRESET;
            if (is_preset == (pass == 0) &&
                (err = set_param(s, kd, info, items[i].pi, items[i].v, spec)) < 0)
                return err;
        }
    return 0;
}

/*
 * Parses the stages of text into c. live_col is 0 for what the user typed;
 * inside the expansion of "live" it is the column of that word, so errors
 * point at it.
 */
static int parse_into(rf_chain *c, const char *text, const char *shown, long live_col)
{
    const char *p = text, *end = text + strlen(text);
    int err;
    while (p <= end) {
        const char *q = p;
        while (q < end && *q != ';')
            q++;
        tok st = tok_trim(p, q, text);
        const char *colon = st.b;
        while (colon < st.e && *colon != ':')
            colon++;
        tok name = tok_trim(st.b, colon, text);
        tok params = colon < st.e ? tok_trim(colon + 1, st.e, text) : tok_trim(st.e, st.e, text);
        if (live_col) {
            name.col = params.col = live_col;
        }
        char nm[64];
        snprintf(nm, sizeof nm, "%.*s", (int)(name.e - name.b), name.b);
        p = q + 1;
        if (st.b == st.e)
            continue; /* an empty stage (";;" or a trailing ';') */
        if (tok_is(name, "none") || tok_is(name, "live")) {
            if (colon < st.e)
                return parse_fail(shown, name.col, "'%s' takes no parameters", nm, "", "");
            if (tok_is(name, "live")) {
                if (live_col)
                    return parse_fail(shown, name.col, "'live' inside 'live'", "", "", "");
                if ((err = parse_into(c, RF_FILTER_DEFAULT_LIVE, shown, name.col)) < 0)
                    return err;
            }
            continue;
        }
        size_t k;
        for (k = 0; k < FK_COUNT; k++)
            if (tok_is(name, kind_defs[k].name))
                break;
        if (k == FK_COUNT) {
            char valid[256];
            names_of_kinds(valid, sizeof valid);
            return parse_fail(shown, name.col, "unknown filter '%s' (valid: %s)", nm, valid, "");
        }
        if (c->stage_count == CHAIN_MAX_STAGES)
            return parse_fail(shown, name.col, "more than %s stages", "16", "", "");
        filter_stage *s = &c->stages[c->stage_count];
        stage_defaults(s, kind_defs[k].kind);
        if ((err = parse_params(s, &kind_defs[k], params, text, shown, live_col)) < 0)
            return err;
        if (s->kind == FK_OFFLINE)
            c->needs_take = 1;
        c->stage_count++;
    }
    return 0;
}

/* ==== canonical form ==== */

/* Appends to buf[size] at *n; once full, only counts. */
static void put(char *buf, size_t size, size_t *n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int k = *n < size ? vsnprintf(buf + *n, size - *n, fmt, ap) : 0;
    va_end(ap);
    *n = k > 0 ? *n + (size_t)k : (*n < size ? *n : size);
}

/* Writes the canonical form into c->spec; returns its length (at least the
 * buffer's size when it did not fit). */
static size_t chain_canonical(rf_chain *c)
{
    char *buf = c->spec;
    size_t size = sizeof c->spec, n = 0;
    buf[0] = '\0';
    if (c->stage_count == 0)
        put(buf, size, &n, "none");
    for (size_t i = 0; i < c->stage_count && n < size; i++) {
        filter_stage *s = &c->stages[i];
        const kind_def *kd = &kind_defs[s->kind];
        const rf_filter_info *info = &filter_infos[s->kind];
        put(buf, size, &n, "%s%s", i ? ";" : "", kd->name);
        int first = 1;
        for (size_t pi = 0; pi < info->param_count && n < size; pi++) {
            const param_bind *b = &kd->bind[pi];
            if (b->type == PT_QPRESET || b->type == PT_HPRESET)
                continue; /* spelled out by the parameters it sets */
            put(buf, size, &n, "%s%s=", first ? ":" : ",", info->params[pi].name);
            first = 0;
            const void *f = (const char *)s + b->offset;
            if (b->type == PT_ON)
                put(buf, size, &n, "%s%s%s%s%s", s->on & ON_POS ? "pos" : "",
                    (s->on & ON_POS) && (s->on & (ON_ROT | ON_FACE)) ? "+" : "",
                    s->on & ON_ROT ? "rot" : "", (s->on & ON_ROT) && (s->on & ON_FACE) ? "+" : "",
                    s->on & ON_FACE ? "face" : "");
            else if (b->type == PT_TREND)
                put(buf, size, &n, "%s", s->qdesp.forward_trend ? "forward" : "original");
            else if (b->type == PT_UINT)
                put(buf, size, &n, "%u", *(const unsigned *)f);
            else if (b->type == PT_AUTO && *(const float *)f == 0.0f)
                put(buf, size, &n, "auto");
            else
                put(buf, size, &n, "%g", (double)*(const float *)f);
        }
    }
    return n;
}

int rf_chain_parse(rf_chain **out, const char *spec, const rf_take_meta *meta)
{
    rf_take_meta kinect;
    int err;
    if (!meta) {
        rf_take_meta_init_kinect(&kinect);
        meta = &kinect;
    }
    if ((err = rf_take_meta_validate(meta)) < 0)
        return err;
    rf_chain *c = calloc(1, sizeof *c);
    if (!c)
        return rf_error_set(RF_ENOMEM, ERR_WHERE, 0, 0, "out of memory for a filter chain");
    c->joint_count = meta->joint_count;
    memcpy(c->parents, meta->joint_parents, sizeof c->parents);
    rf_take_meta_order(meta, c->order);
    c->period_us = meta->nominal_fps > 0.0f ? (int64_t)llround(1e6 / (double)meta->nominal_fps)
                                            : 33333; /* Kinect v2: 30 fps */
    if (c->period_us < 1)
        c->period_us = 1;
    c->face_channels = meta->face_channel_count;
    if ((err = parse_into(c, spec ? spec : "", spec ? spec : "", 0)) < 0 ||
        (err = rf__chain_alloc_states(c)) < 0) {
        rf_chain_free(c);
        return err;
    }
    if (chain_canonical(c) >= sizeof c->spec) {
        rf_chain_free(c);
        return rf_error_set(RF_EINVAL, ERR_WHERE, 0, 0,
                            "filter chain \"%.60s...\": its canonical form is longer than %zu "
                            "characters",
                            spec, sizeof c->spec - 1);
    }
    rf_chain_reset(c);
    *out = c;
    return 0;
}
