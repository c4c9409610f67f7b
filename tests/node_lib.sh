# node_lib.sh - the tests' npm packages (tests/node, pinned by its
# package-lock.json). Source it with SRC set; then
#   node_peers_ready || ...   installs them once if needed (scripts/deps.sh
#                             --node, serialised with flock) and says whether
#                             node and the packages are there
#   "$NODE_MODULES/NAME"      a package's folder; NODE_PATH is set to it
NODE_MODULES="$SRC/tests/node/node_modules"
export NODE_PATH="$NODE_MODULES"

node_peers_ready() {
    command -v node >/dev/null 2>&1 || return 1
    if command -v npm >/dev/null 2>&1; then
        if command -v flock >/dev/null 2>&1; then
            flock "$SRC/tests/node/package-lock.json" "$SRC/scripts/deps.sh" --node >&2 || return 1
        else
            "$SRC/scripts/deps.sh" --node >&2 || return 1
        fi
    fi
    [ -f "$NODE_MODULES/.reflecta-lock.sha256" ]
}
