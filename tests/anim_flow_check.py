"""anim_flow_check.py CLIP - YAML flow style in a Unity clip only in the
shapes Unity writes itself.

Unity's own files put flow mappings in two places: as a field's value, a
flat mapping of scalars ({x: 0, y: 0, z: 0, w: 1}, {fileID: 0}), and as the
items of a block sequence (a Transform's "m_Children:" with "- {fileID: 4}"
items, a Renderer's "- {fileID: 2100000, guid: ..., type: 2}" materials).
UnityYAML's manual: "Mappings: UnityYAML supports both flow and block
styles". A reduced clip writes its one-component keys (m_EditorCurves,
m_FloatCurves) as such items. Checks that every flow mapping of CLIP is
one of the two, flat (scalars only, no nested collection), and that the
clip has keys written that way; exit 1 otherwise.
"""
import re
import sys

FLAT = re.compile(r"^ *(- |[A-Za-z_][A-Za-z0-9_.]*: )\{[^{}\[\]]*\}$")


def main(path):
    lines = [l.rstrip("\n") for l in open(path) if "{" in l]
    bad = [l for l in lines if not FLAT.match(l)]
    items = sum(1 for l in lines if l.lstrip().startswith("- {serializedVersion: 3, time:"))
    name = path.split("/")[-1]
    if bad or items == 0:
        print("FAIL: %s: %d flow mappings not a flat value or item (%r), %d keys as items" %
              (name, len(bad), bad[:1], items))
        return 1
    print("ok   %s: %d flow mappings, all flat values or items (%d keys as items)" %
          (name, len(lines), items))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
