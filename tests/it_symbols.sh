#!/usr/bin/env bash
# What libreflecta shows a program that links it: every global symbol
# defined by the static libraries is rf_* (API, or rf__* internal) or a
# protobuf-c descriptor under reflecta__, so none collides with a host
# program's own; the shared library, when built, exports only the API.
# AddressSanitizer's one-definition-rule markers (__odr_asan.NAME, one per
# instrumented global) are the sanitizer's, not ours, and are not counted.
set -euo pipefail
build=$(dirname "${RF_BIN:?}")
command -v nm >/dev/null || { echo "skip: no nm"; exit 77; }
fail=0
for lib in "$build"/libreflecta*.a; do
    [ -f "$lib" ] || continue
    bad=$(nm -g --defined-only "$lib" | awk 'NF==3 {print $3}' |
        grep -v -e '^rf_' -e '^reflecta__' -e '^__odr_asan\.' | sort -u || true)
    if [ -n "$bad" ]; then
        echo "FAIL $(basename "$lib") defines $(echo "$bad" | wc -l) unprefixed globals" \
            "(make them static or name them rf__*):"
        echo "$bad" | head -40 | sed 's/^/    /'
        fail=1
    else
        echo "ok   $(basename "$lib"): $(nm -g --defined-only "$lib" | awk 'NF==3' | wc -l) globals, all rf_* or reflecta__*"
    fi
done
for so in "$build"/libreflecta*.so; do
    [ -f "$so" ] || continue
    bad=$(nm -D --defined-only "$so" | awk 'NF==3 {print $3}' |
        grep -v -e '^rf_[a-z0-9]' -e '^reflecta__' | sort -u || true)
    internal=$(nm -D --defined-only "$so" | awk 'NF==3 {print $3}' | grep -c '^rf__' || true)
    if [ -n "$bad" ] || [ "$internal" != 0 ]; then
        echo "FAIL $(basename "$so") exports non-API symbols ($internal rf__*):"
        { echo "$bad"; nm -D --defined-only "$so" | awk 'NF==3 {print $3}' | grep '^rf__' || true; } |
            head -40 | sed 's/^/    /'
        fail=1
    else
        echo "ok   $(basename "$so"): $(nm -D --defined-only "$so" | awk 'NF==3' | grep -c ' rf_') rf_* exported, $(nm -D --defined-only "$so" | grep -c ' reflecta__') reflecta__*, nothing else"
    fi
done
exit $fail
