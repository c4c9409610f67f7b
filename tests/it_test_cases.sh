#!/usr/bin/env bash
# The unit-test harness (tests/test.h): a test binary lists its cases
# (--list), runs only the cases named on its command line (with or without
# the test_ prefix), and fails when a name matches no case, so a typo never
# passes by running nothing. test_math is checked in full; every other unit
# test binary must list its cases and refuse an unknown name too. And no
# CHECK or REQUIRE joins conditions with a top-level && (a failure must say
# which condition failed: one condition a check).
set -euo pipefail
t=$(dirname "${RF_BIN:?}")/tests/test_math
[ -x "$t" ] || { echo "skip: no $t"; exit 77; }
tmp=${RF_TMP:-/tmp}/it_test_cases
rm -rf "$tmp" && mkdir -p "$tmp"
fail=0
ok() { echo "ok   $*"; }
bad() { echo "FAIL $*"; fail=1; }

"$t" --list >"$tmp/list"
n=$(wc -l <"$tmp/list")
[ "$n" -ge 2 ] && ok "--list names $n cases" || bad "--list names $n cases"
first=$(sed -n 1p "$tmp/list")
second=$(sed -n 2p "$tmp/list")

"$t" "$first" >"$tmp/one" 2>&1 || bad "$first alone failed: $(tail -3 "$tmp/one")"
ran=$(grep -c -e '^ok  ' -e '^FAIL' "$tmp/one" || true)
[ "$ran" = 1 ] && grep -qx "ok   test_$first" "$tmp/one" && ok "'test_math $first' runs that case only" ||
    bad "'test_math $first' ran $ran cases: $(cat "$tmp/one")"

"$t" "test_$second" "$first" >"$tmp/two" 2>&1 || bad "two cases failed"
ran=$(grep -c -e '^ok  ' -e '^FAIL' "$tmp/two" || true)
[ "$ran" = 2 ] && ok "two names (one with test_) run two cases" || bad "two names ran $ran cases"

if "$t" no_such_case >"$tmp/none" 2>&1; then
    bad "an unknown case name passed"
else
    grep -q "no test case named 'no_such_case'" "$tmp/none" && ok "an unknown case name fails and says so" ||
        bad "unknown case: $(cat "$tmp/none")"
fi
all=$("$t" | grep -c -e '^ok  ' -e '^FAIL' || true)
[ "$all" = "$n" ] && ok "no name runs all $n cases" || bad "no name ran $all of $n"
# Every unit test binary takes case names (TEST_ARGS): --list runs nothing,
# an unknown name fails, naming it, and runs no case.
for b in "$(dirname "$t")"/test_*; do
    [ -x "$b" ] && [ -f "$b" ] || continue
    name=$(basename "$b")
    listed=$("$b" --list 2>&1) || { bad "$name --list failed: $(echo "$listed" | tail -2)"; continue; }
    if [ -z "$listed" ] || echo "$listed" | grep -q -e '^ok  ' -e '^FAIL'; then
        bad "$name --list did not list its cases: $(echo "$listed" | head -3)"
        continue
    fi
    if "$b" no_such_case >"$tmp/$name.none" 2>&1; then
        bad "$name: an unknown case name passed (does its main call TEST_ARGS?)"
    elif grep -q -e '^ok  ' -e '^FAIL' "$tmp/$name.none" ||
        ! grep -q "no test case named 'no_such_case'" "$tmp/$name.none"; then
        bad "$name: an unknown case name ran cases or was not named: $(head -3 "$tmp/$name.none")"
    else
        ok "$name: $(echo "$listed" | wc -l) cases listed, an unknown name refused"
    fi
done
# One condition a check. The files of the other stages' current work are
# noted, not failed, until their owners split them (JOINED_PENDING).
src=${RF_SRC:?}
pending=${JOINED_PENDING:-test_solve.c test_ground.c test_keys.c test_anim.c test_gltf.c}
if joined=$(python3 - "$src"/tests/test_*.c <<'PY'
import re, sys
def conds(text):
    for m in re.finditer(r"(?m)^[ \t]*(CHECK|REQUIRE)\(", text):
        i, depth, quote, start = m.end(), 1, None, m.end()
        while depth and i < len(text):
            c = text[i]
            if quote:
                if c == "\\":
                    i += 1
                elif c == quote:
                    quote = None
            elif c in "\"'":
                quote = c
            elif c in "([{":
                depth += 1
            elif c in ")]}":
                depth -= 1
            elif depth == 1 and text.startswith("&&", i):
                rest = text[i + 2:].lstrip()
                if not (text[start:i].strip() == "0" and rest.startswith('"')):
                    yield text.count("\n", 0, m.start()) + 1, " ".join(text[m.start():].split("\n")[0].split())
                    break
            i += 1
for path in sys.argv[1:]:
    for line, what in conds(open(path).read()):
        print(f"{path.rsplit('/', 1)[-1]}:{line}: {what}")
PY
); then
    for f in $(echo "$joined" | cut -d: -f1 | sort -u); do
        n=$(echo "$joined" | grep -c "^$f:")
        case " $pending " in
        *" $f "*) echo "note $f: $n checks still join conditions with && (its owner's to split)" ;;
        *) bad "$f: $n checks join conditions with && (split them, one condition a check):"
           echo "$joined" | grep "^$f:" | head -5 | sed 's/^/    /' ;;
        esac
    done
    [ -n "$(echo "$joined" | grep -v -E "^($(echo $pending | tr ' ' '|')):" | grep .)" ] ||
        ok "one condition a check in every unit test (but: $pending)"
else
    bad "the && check did not run"
fi
exit $fail
