"""gltf_parts.py - where the bytes of a .glb are: JSON, mesh and skin
data, and the animation data by part (time inputs, rotation, translation
and weights outputs), each accessor counted once.

    python3 gltf_parts.py FILE.glb...      one line a file, bytes a part
"""
import json
import struct
import sys

SIZE = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
COMPS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def parts(path):
    data = open(path, "rb").read()
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    acc = doc.get("accessors", [])

    def nbytes(i):
        a = acc[i]
        return a["count"] * COMPS[a["type"]] * SIZE[a["componentType"]]
    role = {}
    channels = 0
    for anim in doc.get("animations", []):
        for ch in anim["channels"]:
            s = anim["samplers"][ch["sampler"]]
            role.setdefault(s["input"], "times")
            role.setdefault(s["output"], ch["target"]["path"])
            channels += 1
    out = {"file": len(data), "json": jlen, "times": 0, "rotation": 0, "translation": 0,
           "weights": 0, "channels": channels, "keys": 0}
    for i, r in role.items():
        out[r] += nbytes(i)
        if r == "times":
            out["keys"] += acc[i]["count"]
    out["anim"] = out["times"] + out["rotation"] + out["translation"] + out["weights"]
    out["other"] = len(data) - jlen - 28 - out["anim"]  # mesh, skin, padding
    return out


FIELDS = ["file", "json", "other", "anim", "times", "rotation", "translation", "weights",
          "channels", "keys"]

if __name__ == "__main__":
    print("%-28s " % "file" + " ".join("%9s" % f for f in FIELDS))
    for p in sys.argv[1:]:
        r = parts(p)
        print("%-28s " % p.split("/")[-1] + " ".join("%9d" % r[f] for f in FIELDS))
