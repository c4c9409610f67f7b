#!/usr/bin/env bash
# The command's help cannot drift from what it does (issue 14: convert's help
# once listed 3 of its 9 outputs, info's omitted .bvh, neither named Live
# Link Face CSV):
#  - every option a verb's --help lists is one its parser knows;
#  - convert's "out:" list is exactly the extensions convert writes (each
#    one tried on a fixture), and the unknown-output error lists the same;
#  - convert's and info's "in:" lists are the same, name every reader the
#    fixtures exercise (by the format info reports), and every fixture's
#    extension.
set -euo pipefail
bin=${RF_BIN:?}
data=${RF_TEST_DATA:?}
tmp=${RF_TMP:-/tmp}/it_cli_help
rm -rf "$tmp" && mkdir -p "$tmp"
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }

# 1. Every listed option parses: given a value when its help shows one, and
# followed by an unknown option, the command fails on the unknown one (or on
# the listed one's value), never with "unknown option" for the listed one;
# nothing runs, since the parser stops first.
verbs=$("$bin" --help | sed -n '/^commands:/,/^$/p' | awk 'NF > 1 {print $1}')
for verb in $verbs; do
    "$bin" "$verb" --help >"$tmp/$verb.help"
    # "  --name VALUE   help" or "  -q, --name   help", in the options part.
    sed -n '/options:$/,$p' "$tmp/$verb.help" |
        sed -nE 's/^ {2}(-[a-zA-Z], )?(--[a-z0-9-]+)( ([^ []+))?( {2,}.*)?$/\2 \4/p' >"$tmp/$verb.opts"
    [ -s "$tmp/$verb.opts" ] || { bad "$verb --help lists no options"; continue; }
    n=0
    while read -r o arg; do
        [ "$o" = --help ] && continue
        args=("$o")
        [ -n "$arg" ] && args+=(1)
        timeout 20 "$bin" "$verb" "${args[@]}" --zz-not-an-option </dev/null >"$tmp/out" 2>&1 && rc=0 || rc=$?
        if [ "$rc" = 0 ] || [ "$rc" = 124 ] || grep -q "unknown option '$o'" "$tmp/out"; then
            bad "$verb ${args[*]} (listed in its --help): exit $rc: $(head -2 "$tmp/out")"
        else
            n=$((n + 1))
        fi
    done <"$tmp/$verb.opts"
    ok "$verb: the $n options its --help lists all parse"
done

# 2. convert's output list against what convert writes.
list() { sed -n "/^$1:/,/^[a-z-]*:\$\|^--/p" "$2" | grep -oE '^  \.[a-z0-9]+' | tr -d ' ' | sort -u; }
list out "$tmp/convert.help" >"$tmp/out.help"
list in "$tmp/convert.help" >"$tmp/in.convert"
[ "$(wc -l <"$tmp/out.help")" -ge 9 ] || bad "convert --help lists $(wc -l <"$tmp/out.help") outputs"
# Candidates: every extension the help, the formats document or the
# unknown-output message mention.
"$bin" convert "$data/kinect_small.csv" "$tmp/x.zzz" >"$tmp/unknown" 2>&1 || true
grep -oE '\(\.[a-z0-9]+(, \.[a-z0-9]+)*\)' "$tmp/unknown" | grep -oE '\.[a-z0-9]+' | sort -u >"$tmp/out.error"
for e in $(cat "$tmp/out.help" "$tmp/out.error" | sort -u) .txt .fbx .c3d .trc .npz .usd; do
    if "$bin" convert -q "$data/kinect_small.csv" "$tmp/w$e" >"$tmp/conv.log" 2>&1 && [ -s "$tmp/w$e" ]; then
        echo "$e"
    fi
done | sort -u >"$tmp/out.works"
cmp -s "$tmp/out.help" "$tmp/out.works" && ok "convert --help's outputs are what it writes: $(tr '\n' ' ' <"$tmp/out.works")" ||
    bad "convert --help lists outputs $(tr '\n' ' ' <"$tmp/out.help"); it writes $(tr '\n' ' ' <"$tmp/out.works")"
cmp -s "$tmp/out.help" "$tmp/out.error" && ok "the unknown-output error lists the same" ||
    bad "the unknown-output error lists $(tr '\n' ' ' <"$tmp/out.error")"

# 3. The input lists: convert's and info's the same, covering every reader.
sed -n '/formats it reads:/,/^$/p' "$tmp/info.help" | grep -oE '^  \.[a-z0-9]+' | tr -d ' ' | sort -u >"$tmp/in.info"
cmp -s "$tmp/in.convert" "$tmp/in.info" && ok "info and convert list the same inputs: $(tr '\n' ' ' <"$tmp/in.info")" ||
    bad "inputs: convert $(tr '\n' ' ' <"$tmp/in.convert"), info $(tr '\n' ' ' <"$tmp/in.info")"
grep -qi 'live link face' "$tmp/convert.help" && grep -qi 'live link face' "$tmp/info.help" &&
    ok "both name Live Link Face CSV" || bad "Live Link Face CSV is not in both helps"
"$bin" convert -q "$data/kinect_small.csv" "$tmp/in.mocap"
"$bin" convert -q "$data/kinect_small.csv" "$tmp/in_legacy.mocap" --legacy
formats=""
for f in "$data"/*.csv "$data"/*.skeleton "$data"/*.bvh "$tmp/in.mocap" "$tmp/in_legacy.mocap"; do
    e=.${f##*.}
    grep -qx -- "$e" "$tmp/in.info" || bad "$(basename "$f"): $e is not among the inputs the helps list"
    fmt=$("$bin" info --json "$f" | python3 -c 'import json,sys; print(json.load(sys.stdin)["format"])')
    formats="$formats $fmt"
done
formats=$(echo "$formats" | tr ' ' '\n' | grep . | sort -u | tr '\n' ' ')
readers=$(sed -n '/^in:/,/^out:/p' "$tmp/convert.help" | grep -c '^  \.')
[ "$(echo "$formats" | wc -w)" = "$readers" ] && ok "the $readers readers listed are the $readers formats the fixtures read as: $formats" ||
    bad "convert --help lists $readers readers; the fixtures read as: $formats"
exit $fail
