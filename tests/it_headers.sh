#!/usr/bin/env bash
# The public headers as a C or C++ program sees them: each compiles on its
# own in C11 and C++17 (so a header includes what it uses and carries
# RF_BEGIN_DECL/RF_END_DECL), and a C++ program calling a library
# function links against C symbols (no name mangling).
set -euo pipefail
src=${RF_SRC:?}
build=$(dirname "${RF_BIN:?}")
tmp=${RF_TMP:-/tmp}/it_headers
rm -rf "$tmp" && mkdir -p "$tmp"
cxx=$(command -v c++ || command -v g++ || command -v clang++ || true)
[ -n "$cxx" ] || { echo "skip: no C++ compiler"; exit 77; }
inc=(-I "$src/include" -I "$build/include")
fail=0
for h in "$src"/include/reflecta/*.h "$src"/include/reflecta/sys/*.h; do
    [ -f "$h" ] || continue
    name=${h#"$src"/include/}
    printf '#include "%s"\n#include "%s"\n' "$name" "$name" >"$tmp/one.c"
    if ! cc -std=c11 -Wall -Wextra -Werror -fsyntax-only "${inc[@]}" "$tmp/one.c" 2>"$tmp/err"; then
        echo "FAIL C11 $name"; cat "$tmp/err"; fail=1
    fi
    cp "$tmp/one.c" "$tmp/one.cpp"
    if ! "$cxx" -std=c++17 -Wall -Wextra -Werror -fsyntax-only "${inc[@]}" "$tmp/one.cpp" 2>"$tmp/err"; then
        echo "FAIL C++17 $name"; cat "$tmp/err"; fail=1
    fi
    grep -q RF_BEGIN_DECL "$h" || [ "$name" = reflecta/common.h ] || [ "$name" = reflecta/reflecta.h ] ||
        { echo "FAIL $name has no RF_BEGIN_DECL"; fail=1; }
done
# The umbrella, from C++: calls link with C linkage against the static library.
cat >"$tmp/prog.cpp" <<'CPP'
#include <reflecta/reflecta.h>
#include <cstdio>
#include <cstring>
int main()
{
    std::printf("%s %s\n", rf_version_string(), rf_strerror(RF_EPARSE));
    return std::strcmp(rf_version_string(), RF_VERSION_STRING) != 0;
}
CPP
lib="$build/libreflecta.a"
# A sanitizer build's library needs the sanitizer runtimes at link time.
san=()
grep -qs '^RF_SANITIZE:BOOL=ON' "$build/CMakeCache.txt" && san=(-fsanitize=address,undefined)
if [ -f "$lib" ]; then
    if "$cxx" -std=c++17 -Wall -Werror "${san[@]}" "${inc[@]}" "$tmp/prog.cpp" -o "$tmp/prog" "$lib" \
        $(pkg-config --libs libprotobuf-c) -lm -pthread 2>"$tmp/err" && "$tmp/prog" >"$tmp/out"; then
        grep -qx "$(sed -n 's/^project(reflecta VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt") malformed input" "$tmp/out" ||
            { echo "FAIL version/strerror: $(cat "$tmp/out")"; fail=1; }
        echo "ok   C++ program linked: $(cat "$tmp/out")"
    else
        echo "FAIL C++ program"; cat "$tmp/err"; fail=1
    fi
fi
[ $fail = 0 ] && echo "ok   every public header compiles alone in C11 and C++17"
# The version comes from project(VERSION) through version.h: no source
# writes it out (the live Hello, .mocap headers and --version use it).
lit=$(grep -rnE '"(reflecta )?[0-9]+\.[0-9]+\.[0-9]+"' "$src/src" --include='*.c' --include='*.h' || true)
if [ -n "$lit" ]; then
    echo "FAIL a version written out instead of RF_VERSION_STRING:"; echo "$lit" | head -5; fail=1
else
    echo "ok   no source writes the version out (RF_VERSION_STRING)"
fi
exit $fail
