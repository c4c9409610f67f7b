#!/usr/bin/env bash
# The tree matches docs/design.md (issue 14): every source file of src/ is
# named in the row of its own stage folder, every public header of
# include/reflecta/ is named, and every file the table names exists there.
set -euo pipefail
src=${RF_SRC:?}
cd "$src"
git rev-parse --is-inside-work-tree >/dev/null 2>&1 || { echo "skip: not a git checkout"; exit 77; }
python3 - <<'PY'
import re, subprocess, sys

files = subprocess.check_output(["git", "ls-files", "src", "include/reflecta"], text=True).split()
design = open("docs/design.md").read()
rows = {}
for line in design.splitlines():
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    if len(cells) < 4:
        continue
    m = re.search(r"`([a-z]+)/`", cells[1])
    if m:
        rows[m.group(1)] = (set(re.findall(r"`([A-Za-z_0-9]+\.c)`", cells[3])),
                            set(re.findall(r"`((?:sys/)?[a-z_0-9]+\.h)`", cells[2])))
bad = []
headers = set()
for folder, (cs, hs) in rows.items():
    headers |= hs
    for c in sorted(cs):
        if f"src/{folder}/{c}" not in files:
            bad.append(f"design.md names {c} in {folder}/, which has no such file")
for f in files:
    parts = f.split("/")
    if f.startswith("src/") and f.endswith(".c") and len(parts) == 3:
        folder, name = parts[1], parts[2]
        if folder not in rows:
            bad.append(f"{f}: its folder {folder}/ has no row in design.md")
        elif name not in rows[folder][0]:
            bad.append(f"{f} is not in design.md's {folder}/ row")
    elif f.startswith("include/reflecta/") and (f.endswith(".h") or f.endswith(".h.in")):
        name = f[len("include/reflecta/"):].removesuffix(".in")
        if name not in headers:
            bad.append(f"{f} is not among design.md's headers")
for h in sorted(headers):
    if f"include/reflecta/{h}" not in files and f"include/reflecta/{h}.in" not in files:
        bad.append(f"design.md names the header {h}, which does not exist")
for b in bad:
    print("FAIL", b)
n = sum(1 for f in files if f.startswith("src/") and f.endswith(".c"))
if not bad:
    print(f"ok   design.md names all {n} sources of src/ in their stage's row and all "
          f"{len(headers)} public headers, and nothing else")
sys.exit(1 if bad else 0)
PY
