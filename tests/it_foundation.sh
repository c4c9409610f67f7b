#!/usr/bin/env bash
# Foundation, end to end through the command: info on real captures,
# csv -> .mocap -> csv, NTU two bodies -> .mocap -> .json, legacy output
# decoded by protoc, bad input refused with a position and no output left.
set -euo pipefail
bin=${RF_BIN:?}
data=${RF_TEST_DATA:?}
shared=${RF_SHARED_DATA:-}
tmp=${RF_TMP:-/tmp}/it_foundation
rm -rf "$tmp" && mkdir -p "$tmp"
fail=0
check() { # check NAME CMD...: runs CMD, reports
    if "${@:2}"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi
}

# 1. info on real KinectReader captures: frame count, duration and the gaps
#    agree with an independent reading of the timestamps.
csvs=("$data/Ges01_wavehand.csv")
if [ -n "$shared" ] && [ -d "$shared/kinect2_csv" ]; then
    csvs=("$shared"/kinect2_csv/*.csv)
else
    echo "note: ../shared/data absent; info checked on the vendored capture only"
fi
for f in "${csvs[@]}"; do
    "$bin" info --json "$f" >"$tmp/info.json"
    check "info $(basename "$f")" python3 - "$f" "$tmp/info.json" <<'PY'
import json, sys
path, info = sys.argv[1], json.load(open(sys.argv[2]))
ticks = [int(l.split(',')[0]) for l in open(path) if l.strip()]
frames = len(ticks)
dur = (ticks[-1] - ticks[0]) / 1e7
gaps = [(i, (b - a) / 1e4) for i, (a, b) in enumerate(zip(ticks, ticks[1:])) if (b - a) / 1e4 > 50.0]
ok = (info['format'] == 'csv' and info['frames'] == frames and abs(info['duration_s'] - dur) < 1e-5
      and info['gap_count'] == len(gaps) and info['dropped_frames'] >= len(gaps) and len(gaps) > 0
      and [g['after_frame'] for g in info['gaps']] == [g[0] for g in gaps]
      and all(abs(g['gap_ms'] - e[1]) < 0.01 for g, e in zip(info['gaps'], gaps))
      and abs(info['fps'] - (frames - 1) / dur) < 1e-3 and info['bodies'] == 1)
if not ok:
    print("info:", info, "\nexpected frames", frames, "duration", dur, "gaps", gaps)
sys.exit(0 if ok else 1)
PY
done

# 2. csv -> .mocap -> csv reproduces every value (positions 1e-6, states
#    exactly, timestamps within 1 µs).
src="$data/Ges01_wavehand.csv"
"$bin" convert -q "$src" "$tmp/a.mocap"
"$bin" convert -q "$tmp/a.mocap" "$tmp/a.csv"
check "csv -> mocap -> csv" python3 - "$src" "$tmp/a.csv" <<'PY'
import sys
a = [l.rstrip('\n').rstrip(',').split(',') for l in open(sys.argv[1]) if l.strip()]
b = [l.rstrip('\n').rstrip(',').split(',') for l in open(sys.argv[2]) if l.strip()]
assert len(a) == len(b) == 154, (len(a), len(b))
worst = 0.0
for ra, rb in zip(a, b):
    assert len(ra) == len(rb) == 101
    assert abs(int(ra[0]) - int(rb[0])) <= 10, (ra[0], rb[0])  # 1 µs = 10 ticks
    for j in range(25):
        for k in range(3):
            worst = max(worst, abs(float(ra[1 + 4 * j + k]) - float(rb[1 + 4 * j + k])))
        assert ra[4 + 4 * j] == rb[4 + 4 * j]
assert worst <= 1e-6, worst
print("  worst position difference", worst)
PY
mocap_bytes=$(stat -c %s "$tmp/a.mocap")
check "mocap smaller than csv" test "$mocap_bytes" -lt "$(stat -c %s "$src")"

# 3. NTU two bodies -> .mocap -> .json: both bodies, orientations intact.
"$bin" convert -q "$data/two_bodies.skeleton" "$tmp/two.mocap"
"$bin" convert -q "$tmp/two.mocap" "$tmp/two.json"
check "ntu -> mocap -> json" python3 - "$data/two_bodies.skeleton" "$tmp/two.json" <<'PY'
import json, sys
tok = open(sys.argv[1]).read().split()
doc = json.load(open(sys.argv[2]))
i = 0
def nxt():
    global i
    i += 1
    return tok[i - 1]
nframes = int(nxt())
assert len(doc['frames']) == nframes
bodies_seen = 0
for f in range(nframes):
    fr = doc['frames'][f]
    nb = int(nxt())
    assert len(fr['bodies']) == nb, (f, nb)
    for b in range(nb):
        bid = int(nxt()); [nxt() for _ in range(6)]; nxt(); nxt(); nxt()
        nj = int(nxt()); assert nj == 25
        body = fr['bodies'][b]
        assert body['id'] == bid
        bodies_seen = max(bodies_seen, nb)
        for j in range(25):
            v = [float(nxt()) for _ in range(11)]; st = int(nxt())
            jt = body['joints'][j]
            assert all(abs(p - q) <= 1e-6 for p, q in zip(jt['pos'], v[0:3])), (f, b, j)
            w, x, y, z = v[7:11]
            if w == x == y == z == 0:
                assert jt['rot'] is None, (f, b, j)
            else:
                q = jt['rot']
                n = (w * w + x * x + y * y + z * z) ** 0.5
                assert all(abs(p - e / n) <= 2e-6 for p, e in zip(q, (x, y, z, w))), (f, b, j, q)
            assert jt['state'] == ['NotTracked', 'Inferred', 'Tracked'][st]
assert bodies_seen == 2
assert i == len(tok)
PY

# 4. --legacy output decodes with protoc.
"$bin" convert -q "$src" "$tmp/legacy.mocap" --legacy
if command -v protoc >/dev/null; then
    check "legacy decodes with protoc" bash -c \
        "protoc --proto_path='$RF_PROTO_DIR' --decode=reflecta.legacy.MoCapData '$RF_PROTO_DIR/legacy.proto' <'$tmp/legacy.mocap' | grep -c SkeletonTransforms | grep -qx 3850"
    check "v2 decodes with protoc" bash -c \
        "protoc --proto_path='$RF_PROTO_DIR' --decode=reflecta.mocap.Take '$RF_PROTO_DIR/mocap.proto' <'$tmp/a.mocap' | grep -q 'magic: \"reflecta.mocap\"'"
else
    echo "note: protoc absent, protoc checks skipped"
fi
check "legacy reads back" bash -c "'$bin' info --json '$tmp/legacy.mocap' | grep -q '\"format\":\"mocap-legacy\",\"frames\":154'"

# 5. Bad input: one-line error with a position, non-zero exit, no output left.
printf '89810293609,0.1,0.2\n' >"$tmp/bad.csv"
set +e
"$bin" convert "$tmp/bad.csv" "$tmp/bad.mocap" 2>"$tmp/err.txt"
rc=$?
set -e
check "bad csv exits non-zero" test "$rc" -ne 0
check "bad csv error names file:line:col" grep -q "bad.csv:1:[0-9]*: " "$tmp/err.txt"
check "bad csv leaves no output" bash -c "! ls '$tmp'/bad.mocap* 2>/dev/null"
head -c 2000 "$tmp/a.mocap" >"$tmp/torn.mocap"
check "torn .mocap reports recovery" bash -c "'$bin' info '$tmp/torn.mocap' | grep -q 'recovered [0-9]* complete frames'"
check "unknown extension is a usage error" bash -c "'$bin' convert '$src' '$tmp/x.xyz' 2>/dev/null; test \$? -eq 2"
for verb in info convert; do
    check "$verb --help" bash -c "'$bin' $verb --help | grep -q usage"
done
exit $fail
