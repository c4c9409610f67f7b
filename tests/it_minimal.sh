#!/usr/bin/env bash
# The library without its optional stages: a build configured with
# RF_WITH_LIVE=OFF RF_WITH_VOICE=OFF RF_WITH_VIEW=OFF (its own tree under
# $RF_TMP, unsanitized, -O0) builds, passes its unit tests (test_mocap and
# test_legacy without their sweeps over every byte of a file, which the
# main build runs), converts a take, and neither libreflecta.so nor the command links SDL2,
# PocketSphinx, espeak-ng, ALSA, liblo, assimp, EGL or OpenGL: only
# protobuf-c, cJSON, expat and zlib (and libc, libm). Then the live stage
# without voice (RF_WITH_VOICE=OFF RF_WITH_VIEW=OFF, a second tree): the
# command links, serve streams to tap, and --voice is refused with the reason
# before anything is written (socket, token file, --frames-out).
set -euo pipefail
src=${RF_SRC:?}
tmp=${RF_TMP:-/tmp}/it_minimal
command -v cmake >/dev/null || { echo "skip: no cmake"; exit 77; }
mkdir -p "$tmp"
b=$tmp/build
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }
# -O0 without debug information: it builds in a third of Release's time, and
# what is checked here (the options, the links, the unit tests) does not
# depend on the optimizer. A tree configured otherwise is made anew.
grep -qs '^CMAKE_C_FLAGS_DEBUG:STRING=-O0$' "$b/CMakeCache.txt" || rm -rf "$b"
[ -f "$b/CMakeCache.txt" ] || cmake -S "$src" -B "$b" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_C_FLAGS_DEBUG=-O0 \
    -DRF_WITH_LIVE=OFF -DRF_WITH_VOICE=OFF -DRF_WITH_VIEW=OFF >"$tmp/configure.log" 2>&1 ||
    { bad "configure"; tail -20 "$tmp/configure.log"; exit 1; }
ok "configures with RF_WITH_LIVE=OFF RF_WITH_VOICE=OFF RF_WITH_VIEW=OFF"
grep -q '#define RF_HAVE_LIVE  0' "$b/include/reflecta/version.h" &&
    grep -q '#define RF_HAVE_VOICE 0' "$b/include/reflecta/version.h" &&
    grep -q '#define RF_HAVE_VIEW  0' "$b/include/reflecta/version.h" &&
    ok "version.h says RF_HAVE_LIVE/VOICE/VIEW 0" || bad "version.h: $(grep RF_HAVE "$b/include/reflecta/version.h")"
units=$(cd "$b" && ctest -N -R '^test_' -E '^test_(mocap|legacy)$' | sed -n 's/^ *Test *#[0-9]*: //p' | tr '\n' ' ')
# shellcheck disable=SC2086
cmake --build "$b" -j"${RF_JOBS:-2}" --target reflecta_shared reflecta_cli $units test_mocap test_legacy >"$tmp/build.log" 2>&1 ||
    { bad "build"; grep -E 'error|Error' "$tmp/build.log" | head -20; exit 1; }
ok "builds the library, the command and $(echo $units | wc -w) unit tests"
(cd "$b" && ctest -R '^test_' -E '^test_(mocap|legacy)$' -j"${RF_JOBS:-2}" --timeout 240 --output-on-failure >"$tmp/ctest.log" 2>&1) &&
    ok "its unit tests pass ($(grep -c 'Passed' "$tmp/ctest.log") passed, $(grep -c 'Not Run\|Skipped' "$tmp/ctest.log") skipped)" ||
    { bad "unit tests"; tail -30 "$tmp/ctest.log"; }
# The two slow ones: every case but the sweeps over every byte of a file
# (the same reader code as the main build's, minutes at -O0).
for t in test_mocap test_legacy; do
    cases=$("$b/tests/$t" --list | grep -v -x -e torn_tail_every_byte -e corruption -e errors | tr '\n' ' ')
    # shellcheck disable=SC2086
    if "$b/tests/$t" $cases >"$tmp/$t.log" 2>&1; then
        ok "$t: $(echo $cases | wc -w) cases pass ($(tail -1 "$tmp/$t.log"))"
    else
        bad "$t"; grep -v '^ok  ' "$tmp/$t.log" | tail -20
    fi
done
for bin in "$b/libreflecta.so" "$b/reflecta"; do
    libs=$(ldd "$bin" | awk '{print $1}' | tr '\n' ' ')
    heavy=$(echo "$libs" | tr ' ' '\n' | grep -E 'SDL2|pocketsphinx|sphinxbase|espeak|asound|liblo\.|assimp|EGL|GL\.|OpenGL' || true)
    [ -z "$heavy" ] && ok "$(basename "$bin") links none of the optional stages' libraries" ||
        bad "$(basename "$bin") links $(echo $heavy)"
    echo "$libs" | grep -q protobuf-c || bad "$(basename "$bin") does not link protobuf-c ($libs)"
done
out=$("$b/reflecta" --help)
echo "$out" | grep -q ' convert ' && ! echo "$out" | grep -qE ' (serve|view|voice-test) ' &&
    ok "the command offers convert, and not serve, view or voice-test" || bad "commands: $out"
"$b/reflecta" convert -q "$src/tests/data/Ges01_wavehand.csv" "$tmp/wave.bvh" --rig mixamo &&
    [ -s "$tmp/wave.bvh" ] && ok "convert writes a BVH" || bad "convert"

# Live without voice (and without the viewer).
lb=$tmp/live-novoice
grep -qs '^CMAKE_C_FLAGS_DEBUG:STRING=-O0$' "$lb/CMakeCache.txt" || rm -rf "$lb"
[ -f "$lb/CMakeCache.txt" ] || cmake -S "$src" -B "$lb" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_C_FLAGS_DEBUG=-O0 \
    -DRF_WITH_LIVE=ON -DRF_WITH_VOICE=OFF -DRF_WITH_VIEW=OFF -DRF_SHARED=OFF >"$tmp/live-configure.log" 2>&1 ||
    { bad "configure RF_WITH_LIVE=ON RF_WITH_VOICE=OFF"; tail -20 "$tmp/live-configure.log"; exit 1; }
if cmake --build "$lb" -j"${RF_JOBS:-2}" --target reflecta_cli >"$tmp/live-build.log" 2>&1; then
    ok "RF_WITH_LIVE=ON RF_WITH_VOICE=OFF RF_WITH_VIEW=OFF builds the command"
    lr=$lb/reflecta
    out=$("$lr" --help)
    echo "$out" | grep -q ' serve ' && echo "$out" | grep -q ' tap ' && ! echo "$out" | grep -qE ' (view|voice-test|say) ' &&
        ok "it offers serve and tap, and not view, voice-test or say" || bad "commands: $out"
    libs=$(ldd "$lr" | awk '{print $1}' | tr '\n' ' ')
    heavy=$(echo "$libs" | tr ' ' '\n' | grep -E 'pocketsphinx|sphinxbase|espeak|assimp|EGL|GL\.|OpenGL' || true)
    [ -z "$heavy" ] && ok "it links none of the voice stage's or the viewer's libraries" || bad "it links $(echo $heavy)"
    # Refused before anything is written: no token file in the runtime dir
    # (one is written, then removed, when the refusal comes late), no
    # --frames-out file, no socket.
    rm -rf "$tmp/xdg" "$tmp/v.y4m" "$tmp/v.sock"
    mkdir -m 700 "$tmp/xdg"
    if XDG_RUNTIME_DIR=$tmp/xdg "$lr" serve --source synthetic --voice --duration 1 --listen "unix:$tmp/v.sock" \
        --frames-out "$tmp/v.y4m" --no-keys </dev/null >"$tmp/voice.log" 2>&1; then
        bad "serve --voice ran without a voice stage"
    elif ! grep -q 'no voice stage' "$tmp/voice.log"; then
        bad "serve --voice: $(tail -2 "$tmp/voice.log")"
    elif grep -q 'control token\|listening' "$tmp/voice.log" || [ -e "$tmp/v.y4m" ] || [ -e "$tmp/v.sock" ] ||
        [ -n "$(ls -A "$tmp/xdg")" ]; then
        bad "serve --voice wrote before it refused: $(grep -c 'control token' "$tmp/voice.log") token lines," \
            "$(cd "$tmp" && ls -d v.y4m v.sock xdg/* 2>/dev/null | tr '\n' ' ')"
    else
        ok "serve --voice is refused before it writes anything: $(grep -o 'this build has no voice stage[^:]*' "$tmp/voice.log" | head -1)"
    fi
    sock=$tmp/live.sock
    rm -f "$sock"
    "$lr" serve --source synthetic --listen "unix:$sock" --duration 15 -q >"$tmp/serve.log" 2>&1 &
    spid=$!
    for _ in $(seq 100); do [ -S "$sock" ] && break; sleep 0.1; done
    "$lr" tap "unix:$sock" --count 30 --timeout 10 --summary >"$tmp/tap.log" 2>&1 || true
    kill "$spid" 2>/dev/null || true
    wait "$spid" 2>/dev/null || true
    if grep -qE '(^| )30 frames' "$tmp/tap.log"; then
        ok "serve streams to tap: $(head -1 "$tmp/tap.log")"
    else
        bad "tap of serve: $(cat "$tmp/tap.log") / $(tail -3 "$tmp/serve.log")"
    fi
else
    bad "RF_WITH_LIVE=ON RF_WITH_VOICE=OFF RF_WITH_VIEW=OFF: the command does not build"
    grep -E 'error|undefined' "$tmp/live-build.log" | head -20
fi
exit $fail
