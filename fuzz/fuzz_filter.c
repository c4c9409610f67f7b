/*
 * fuzz_filter.c - --filter specs (filter_chain.c): the input is the spec.
 * A spec that parses must give a canonical form that parses again to the
 * same canonical form, and the chain must run over a short take (frame by
 * frame, or over the take for an offline stage) without a fault. Seeds in
 * fuzz/corpus/filter/.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reflecta/filter.h"
#include "reflecta/take.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define FRAMES 12

/* A body that walks and jitters, with a gap and a bad value. */
static void make_frame(rf_frame *f, int k, size_t joints)
{
    rf_frame_clear(f);
    f->t_us = (int64_t)k * 33333;
    f->flags = RF_FRAME_BODY;
    rf_body *b = rf_frame_add_body(f, 7);
    if (!b)
        return;
    b->state = RF_TRACK_TRACKED;
    for (size_t j = 0; j < joints; j++) {
        rf_joint *jt = &b->joints[j];
        jt->pos = rf_vec3_make(0.1f * (float)j + 0.01f * (float)k, 1.0f - 0.05f * (float)j,
                               2.0f + (float)((k * 7 + (int)j) % 5) * 0.003f);
        jt->state = (k == 5 && j == 3) ? RF_TRACK_NOT_TRACKED : RF_TRACK_TRACKED;
    }
    if (k == 8)
        b->joints[4].pos.x = 1e30f;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 1024)
        return 0;
    char spec[1025];
    memcpy(spec, data, size);
    spec[size] = 0;
    rf_take_meta meta;
    rf_take_meta_init_kinect(&meta);
    rf_chain *chain = NULL;
    if (rf_chain_parse(&chain, spec, &meta) != 0)
        return 0;
    size_t len = strlen(rf_chain_spec(chain));
    char *canon = malloc(len + 1);
    if (!canon)
        abort();
    memcpy(canon, rf_chain_spec(chain), len + 1);
    rf_chain *again = NULL;
    if (rf_chain_parse(&again, canon, &meta) != 0)
        abort(); /* the canonical form must parse */
    if (strcmp(rf_chain_spec(again), canon) != 0)
        abort(); /* and be a fixed point */
    rf_chain_free(again);
    free(canon);

    rf_frame f;
    if (rf_frame_init(&f, meta.joint_count) == 0) {
        if (rf_chain_needs_take(chain)) {
            rf_take take;
            if (rf_take_init(&take, &meta) == 0) {
                for (int k = 0; k < FRAMES; k++) {
                    make_frame(&f, k, meta.joint_count);
                    rf_take_append(&take, &f);
                }
                rf_chain_apply_take(chain, &take);
                rf_take_dispose(&take);
            }
        } else {
            for (int k = 0; k < FRAMES; k++) {
                make_frame(&f, k, meta.joint_count);
                rf_chain_apply(chain, &f);
            }
        }
        rf_frame_dispose(&f);
    }
    rf_chain_free(chain);
    return 0;
}
