#!/usr/bin/env bash
# it_files_harden: files are never clobbered, errors say where and why
# (issue 18):
#  6. a symlink planted at convert's temporary name (OUT.tmpPID, the old
#     predictable one) is not followed: its target stays as it was;
#  9. a directory given as input is "is a directory";
# 10. a 0-byte .mocap is an error that says it is empty;
# 11. an output name of 255 characters works (the temporary fits NAME_MAX).
set -uo pipefail
: "${RF_BIN:?}" "${RF_TMP:?}" "${RF_TEST_DATA:?}"
d="$RF_TMP/it_files_harden.$$"
rm -rf "$d"
mkdir -p "$d"
trap 'rm -rf "$d"' EXIT
fail=0
check() { if [ "$1" = 0 ]; then echo "ok   $2"; else echo "FAIL $2"; fail=1; fi; }
in="$RF_TEST_DATA/Ges01_wavehand.csv"
[ -f "$in" ] || in=$(ls "$RF_TEST_DATA"/*.csv | head -1)

# 6. the link is planted at the temporary name this very process would use.
echo "victim" >"$d/victim.txt"
bash -c 'ln -s "$1/victim.txt" "$1/out.json.tmp$$"; exec "$2" convert -q "$3" "$1/out.json"' \
    _ "$d" "$RF_BIN" "$in"
rc=$?
[ "$(cat "$d/victim.txt")" = victim ] && [ "$rc" = 0 ] && [ -s "$d/out.json" ]
check $? "a link at the temporary name is not followed (victim: $(head -c 20 "$d/victim.txt"))"
! ls -a "$d" | grep -q '^\.out\.json\.'
check $? "no temporary file is left behind"

# 9. a directory as input.
mkdir -p "$d/adir.mocap"
out=$("$RF_BIN" info "$d/adir.mocap" 2>&1)
[ $? != 0 ] && grep -q "adir.mocap.*is a directory" <<<"$out"
check $? "a directory as input: $out"

# 10. an empty take.
: >"$d/empty.mocap"
out=$("$RF_BIN" info "$d/empty.mocap" 2>&1)
[ $? != 0 ] && grep -q "empty.mocap.*empty" <<<"$out"
check $? "a 0-byte .mocap is an error: $out"

# 11. a 255-character name.
name=$(printf 'n%.0s' $(seq 250)).bvh
"$RF_BIN" convert -q "$in" "$d/$name" 2>"$d/long.err"
rc=$?
[ "$rc" = 0 ] && [ -s "$d/$name" ]
check $? "an output name of ${#name} characters works ($(head -c 120 "$d/long.err"))"

[ "$fail" = 0 ] && echo "1 passed, 0 failed" || echo "0 passed, 1 failed"
exit "$fail"
