/*
 * bvh_hierarchy.c - the HIERARCHY section of a BVH file into the joint
 * array of an rf_bvh: ROOT, JOINT and End Site blocks, their OFFSET and
 * CHANNELS, with the nesting checked (bvh.c's tokenizer: bvh_impl.h).
 */
#include <stdlib.h>
#include <string.h>

#include "bvh_impl.h"
#include "reflecta/error.h"
#include "reflecta/sys/error.h"

const char *rf_bvh_channel_name(rf_bvh_channel c)
{
    static const char *const names[6] = {"Xposition", "Yposition", "Zposition",
                                         "Xrotation", "Yrotation", "Zrotation"};
    return (unsigned)c < 6 ? names[c] : "?";
}

static int bvh_channel_from(bvh_tok t, rf_bvh_channel *out)
{
    static const char *const lower[6] = {"xposition", "yposition", "zposition",
                                         "xrotation", "yrotation", "zrotation"};
    for (int c = 0; c < 6; c++)
        if (rf__bvh_tok_is(t, lower[c])) {
            *out = (rf_bvh_channel)c;
            return 1;
        }
    return 0;
}

static int build_name_ok(const bvh_lex *lx, bvh_tok t, const char *kw)
{
    if (t.n == 0)
        return rf__bvh_lex_fail(lx, RF_EPARSE, t.at, "%s without a name", kw);
    if (t.n >= sizeof((rf_bvh_joint *)0)->name)
        return rf__bvh_lex_fail(lx, RF_EPARSE, t.at, "joint name longer than %zu bytes",
                                sizeof((rf_bvh_joint *)0)->name - 1);
    for (size_t i = 0; i < t.n; i++) {
        unsigned char c = (unsigned char)t.s[i];
        if ((c < 0x20 && c != '\t') || c == 0x7f)
            return rf__bvh_lex_fail(lx, RF_EPARSE, rf__bvh_lex_pos_of(lx, t.s + i),
                                    "control character 0x%02x in a joint name", c);
    }
    return 0;
}

/* Opens a ROOT (kind 0), JOINT (1) or End Site (2) and its '{'. */
static int build_open(bvh_build *b, bvh_lex *lx, bvh_tok kw, int kind)
{
    static const char *const kinds[3] = {"ROOT", "JOINT", "End Site"};
    char show[32];
    int err;
    bvh_tok name = {0};
    if (kind == 0 && b->depth > 0)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "ROOT inside joint '%s' (missing '}'?)",
                                b->joints[b->stack[b->depth - 1].joint].name);
    if (kind != 0 && b->depth == 0)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "%s outside a ROOT block", kinds[kind]);
    if (b->depth > 0 && b->joints[b->stack[b->depth - 1].joint].is_end_site)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "%s inside an End Site", kinds[kind]);
    if (kind == 2) {
        bvh_tok site = rf__bvh_lex_name(lx);
        if (site.n != 0 && !rf__bvh_tok_is(site, "site"))
            return rf__bvh_lex_fail(lx, RF_EPARSE, site.at, "expected 'End Site', found 'End %.*s'",
                                    (int)(site.n < 24 ? site.n : 24), site.s);
    } else {
        name = rf__bvh_lex_name(lx);
        if ((err = build_name_ok(lx, name, kinds[kind])) < 0)
            return err;
    }
    if (b->count >= RF_BVH_MAX_JOINTS)
        return rf__bvh_lex_fail(lx, RF_ERANGE, kw.at, "more than %d joints (End Sites included)",
                                RF_BVH_MAX_JOINTS);
    bvh_tok brace = rf__bvh_lex_next(lx);
    if (!(brace.n == 1 && brace.s[0] == '{'))
        return rf__bvh_lex_fail(lx, brace.n ? RF_EPARSE : RF_ETRUNC, brace.at,
                                "expected '{' after %s%s%.*s (line %ld), found %s", kinds[kind],
                                name.n ? " " : "", (int)name.n, name.s, kw.at.line,
                                rf__bvh_lex_show(lx, brace.s, show, sizeof show));
    if (b->count == b->cap) {
        size_t cap = b->cap ? b->cap * 2 : 64;
        rf_bvh_joint *nj = realloc(b->joints, cap * sizeof *nj);
        if (!nj)
            return rf__bvh_lex_fail(lx, RF_ENOMEM, kw.at, "out of memory for %zu joints", cap);
        b->joints = nj;
        b->cap = cap;
    }
    rf_bvh_joint *j = &b->joints[b->count];
    memset(j, 0, sizeof *j);
    j->parent = b->depth ? (int)b->stack[b->depth - 1].joint : -1;
    j->first_channel = b->channels;
    if (kind == 2) {
        const char *pn = b->joints[j->parent].name;
        size_t keep = strlen(pn);
        if (keep > sizeof j->name - 5)
            keep = sizeof j->name - 5;
        memcpy(j->name, pn, keep);
        memcpy(j->name + keep, "_End", 5);
        j->is_end_site = 1;
    } else {
        memcpy(j->name, name.s, name.n);
        j->name[name.n] = '\0';
    }
    bvh_open *o = &b->stack[b->depth++];
    o->joint = b->count++;
    o->line = kw.at.line;
    o->has_offset = 0;
    o->has_channels = 0;
    return 0;
}

static int build_offset(bvh_build *b, bvh_lex *lx, bvh_tok kw)
{
    double v[3];
    int err;
    if (b->depth == 0)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "OFFSET outside a joint");
    bvh_open *o = &b->stack[b->depth - 1];
    if (o->has_offset)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "second OFFSET in joint '%s'",
                                b->joints[o->joint].name);
    for (int i = 0; i < 3; i++)
        if ((err = rf__bvh_lex_number(lx, &v[i], "OFFSET")) < 0)
            return err;
    b->joints[o->joint].offset = rf_vec3_make((float)v[0], (float)v[1], (float)v[2]);
    o->has_offset = 1;
    return 0;
}

static int build_channels(bvh_build *b, bvh_lex *lx, bvh_tok kw)
{
    char show[32];
    uint64_t n;
    int err;
    if (b->depth == 0)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "CHANNELS outside a joint");
    bvh_open *o = &b->stack[b->depth - 1];
    rf_bvh_joint *j = &b->joints[o->joint];
    if (j->is_end_site)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "CHANNELS in an End Site");
    if (o->has_channels)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "second CHANNELS in joint '%s'", j->name);
    if ((err = rf__bvh_lex_count(lx, 6, &n, "CHANNELS count")) < 0)
        return err;
    unsigned seen = 0;
    for (uint64_t i = 0; i < n; i++) {
        bvh_lex before = *lx;
        bvh_tok t = rf__bvh_lex_next(lx);
        rf_bvh_channel c;
        if (!bvh_channel_from(t, &c)) {
            /* A short list is reported where it ended (the CHANNELS line),
             * not at the next line's keyword. */
            bvh_pos at = t.at.line == before.line ? t.at : rf__bvh_lex_pos(&before);
            return rf__bvh_lex_fail(lx, RF_EPARSE, at,
                                    "CHANNELS %llu lists %llu channel names, then %s",
                                    (unsigned long long)n, (unsigned long long)i,
                                    rf__bvh_lex_show(lx, t.s, show, sizeof show));
        }
        if (seen & (1u << c))
            return rf__bvh_lex_fail(lx, RF_EPARSE, t.at, "channel %s repeated in joint '%s'",
                                    rf_bvh_channel_name(c), j->name);
        seen |= 1u << c;
        j->channels[i] = c;
    }
    j->channel_count = (int)n;
    j->first_channel = b->channels;
    b->channels += (size_t)n;
    o->has_channels = 1;
    /* A channel name after the list means the count is too small. */
    bvh_lex after = *lx;
    bvh_tok t = rf__bvh_lex_next(lx);
    rf_bvh_channel c;
    if (bvh_channel_from(t, &c))
        return rf__bvh_lex_fail(lx, RF_EPARSE, t.at,
                                "CHANNELS %llu is followed by a further channel %s",
                                (unsigned long long)n, rf_bvh_channel_name(c));
    *lx = after;
    return 0;
}

static int build_close(bvh_build *b, bvh_lex *lx, bvh_tok kw)
{
    if (b->depth == 0)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "'}' without a matching '{'");
    bvh_open *o = &b->stack[b->depth - 1];
    if (!o->has_offset)
        return rf__bvh_lex_fail(lx, RF_EPARSE, kw.at, "joint '%s' (line %ld) has no OFFSET",
                                b->joints[o->joint].name, o->line);
    b->depth--;
    return 0;
}

/* HIERARCHY ... up to and including the MOTION keyword. */
int rf__bvh_parse_hierarchy(bvh_build *b, bvh_lex *lx)
{
    char show[32];
    int err;
    bvh_tok t = rf__bvh_lex_next(lx);
    if (!rf__bvh_tok_is(t, "hierarchy"))
        return rf__bvh_lex_fail(lx, RF_EPARSE, t.at, "expected HIERARCHY, found %s",
                                rf__bvh_lex_show(lx, t.s, show, sizeof show));
    for (;;) {
        t = rf__bvh_lex_next(lx);
        if (t.n == 0) {
            if (b->depth > 0)
                return rf__bvh_lex_fail(
                    lx, RF_ETRUNC, t.at,
                    "file ends inside joint '%s' (line %ld): missing '}' and MOTION",
                    b->joints[b->stack[b->depth - 1].joint].name, b->stack[b->depth - 1].line);
            return rf__bvh_lex_fail(lx, RF_ETRUNC, t.at, "file ends before MOTION");
        }
        if (rf__bvh_tok_is(t, "root"))
            err = build_open(b, lx, t, 0);
        else if (rf__bvh_tok_is(t, "joint"))
            err = build_open(b, lx, t, 1);
        else if (rf__bvh_tok_is(t, "end"))
            err = build_open(b, lx, t, 2);
        else if (rf__bvh_tok_is(t, "offset"))
            err = build_offset(b, lx, t);
        else if (rf__bvh_tok_is(t, "channels"))
            err = build_channels(b, lx, t);
        else if (t.n == 1 && t.s[0] == '}')
            err = build_close(b, lx, t);
        else if (rf__bvh_tok_is(t, "motion")) {
            if (b->depth > 0)
                return rf__bvh_lex_fail(
                    lx, RF_EPARSE, t.at, "MOTION inside joint '%s' (line %ld): missing '}'",
                    b->joints[b->stack[b->depth - 1].joint].name, b->stack[b->depth - 1].line);
            if (b->count == 0)
                return rf__bvh_lex_fail(lx, RF_EPARSE, t.at, "MOTION before any ROOT");
            return 0;
        } else
            err = rf__bvh_lex_fail(lx, RF_EPARSE, t.at, "unexpected %s in the hierarchy",
                                   rf__bvh_lex_show(lx, t.s, show, sizeof show));
        if (err < 0)
            return err;
    }
}
