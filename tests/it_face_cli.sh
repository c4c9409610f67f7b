#!/usr/bin/env bash
# convert --face on a legacy take with face frames: the channel sets and
# value ranges of each map; bad face options are usage errors.
set -euo pipefail
bin=${RF_BIN:?}
tmp=${RF_TMP:-/tmp}/it_face_cli
rm -rf "$tmp" && mkdir -p "$tmp"
command -v protoc >/dev/null || { echo "skipped: protoc absent"; exit 77; }
protoc --proto_path="$RF_PROTO_DIR" --encode=reflecta.legacy.MoCapData "$RF_PROTO_DIR/legacy.proto" \
    <"$RF_TEST_DATA/legacy_face_map.txtpb" >"$tmp/face.mocap"
fail=0
for map in arkit:52:1 mixamo:50:100 vrm:0:1 kinect:17:0; do
    IFS=: read -r name count top <<<"$map"
    "$bin" convert -q "$tmp/face.mocap" "$tmp/$name.json" --face "$name"
    if python3 - "$tmp/$name.json" "$count" "$top" <<'PY'; then echo "ok   --face $name"; else echo "FAIL --face $name"; fail=1; fi
import json, sys
doc = json.load(open(sys.argv[1])); count = int(sys.argv[2]); top = float(sys.argv[3])
names = doc['meta']['face_channels']
faces = [f['face'] for f in doc['frames'] if f['face']]
assert faces, "no face frames"
if count:
    assert len(names) == count, (len(names), count)
if top:
    vals = [v for f in faces for v in f['weights'].values()]
    assert all(0.0 <= v <= top for v in vals), (min(vals), max(vals))
    assert max(vals) > 0.0
print("  ", len(names), "channels,", len(faces), "face frames")
PY
done
"$bin" convert -q "$tmp/face.mocap" "$tmp/x.json" --face nosuch 2>/dev/null && fail=1
"$bin" convert -q "$tmp/face.mocap" "$tmp/x.json" --face-original 2>/dev/null && fail=1
"$bin" convert -q "$tmp/face.mocap" "$tmp/o.json" --face mixamo --face-original \
    --face-calib "$RF_TEST_DATA/Face.calib" || fail=1
exit $fail
