#!/usr/bin/env bash
# bench/solve/run.sh BUILD_DIR [BASE_BIN] - `make bench`'s entry for the
# solve: runs results.sh, which writes bench/solve/RESULTS.md (fidelity
# against captures and synthetic truth, feet, and bench_solve's cost per
# frame, live and whole take). See README.md.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
exec bash "$here/results.sh" "$@"
