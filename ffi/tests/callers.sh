#!/usr/bin/env bash
# The C ABI's callers, built and run (tests/run-all.sh runs this):
#  - include/shaketray.h compiles alone as C99 and C++11 with -Wall -Wextra -Werror -pedantic;
#  - examples/c (linked statically and dynamically), examples/cpp (RAII wrapper) and
#    python/shaketray each run the default case for 1,000 steps, and their state hashes
#    and the Rust kernel's all equal paper_2d.steps_1000.hash in tests/golden/values.txt;
#  - ffi/tests/c/abi_test.c (bad input of every kind) and the C and C++ examples run under
#    valgrind memcheck with zero errors and no leaks;
#  - the same C and C++ programs built with -fsanitize=address,undefined against
#    libshaketray.a run with no ASan, LSan or UBSan report (ffi/tests/sanitizers.sh);
#  - a snapshot written after N steps by Rust, C, C++ or Python and restored in a fresh
#    process by each of them continues to exactly the uninterrupted 2N-step state, in 2D
#    and 1D (ffi/tests/snapshot_across.sh);
#  - the Python tests (python/tests) pass.
# Installs valgrind, numpy and pytest (and the sanitizer runtimes) when they are missing.
set -euo pipefail
cd "$(dirname "$0")/../.."

sub() { printf -- '--- %s\n' "$*"; }

if ! command -v valgrind >/dev/null 2>&1; then
    sub "installing valgrind"
    apt-get update -qq && apt-get install -y -qq valgrind
fi
if ! python3 -c 'import numpy, pytest' >/dev/null 2>&1; then
    sub "installing numpy and pytest"
    python3 -m pip install -q numpy pytest
fi

CC=${CC:-cc}
CXX=${CXX:-c++}
STRICT=(-Wall -Wextra -Werror -pedantic)
LIB=target/release
OUT=target/callers
# What a static Rust library needs from the system (rustc --print native-static-libs).
NATIVE=(-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc)
mkdir -p "$OUT"

sub "building libshaketray (release)"
cargo build --release -p shaketray-ffi --lib --example paper_default_rust

sub "the header alone, as C99 and as C++11"
printf '#include "shaketray.h"\nint main(void) { return shaketray_version() == 0; }\n' >"$OUT/header.c"
cp "$OUT/header.c" "$OUT/header.cpp"
"$CC" -std=c99 "${STRICT[@]}" -Iinclude -fsyntax-only "$OUT/header.c"
"$CXX" -std=c++11 "${STRICT[@]}" -Iinclude -fsyntax-only "$OUT/header.cpp"

sub "compiling the callers"
"$CC" -std=c99 "${STRICT[@]}" -Iinclude examples/c/paper_default.c \
    "$LIB/libshaketray.a" "${NATIVE[@]}" -o "$OUT/paper_default_static"
"$CC" -std=c99 "${STRICT[@]}" -Iinclude examples/c/paper_default.c \
    -L"$LIB" -lshaketray -Wl,-rpath,"$PWD/$LIB" -o "$OUT/paper_default_dynamic"
"$CXX" -std=c++11 "${STRICT[@]}" -Iinclude -Iexamples/cpp examples/cpp/paper_default.cpp \
    -L"$LIB" -lshaketray -Wl,-rpath,"$PWD/$LIB" -o "$OUT/paper_default_cpp"
"$CC" -std=c99 "${STRICT[@]}" -Iinclude ffi/tests/c/abi_test.c \
    "$LIB/libshaketray.a" "${NATIVE[@]}" -o "$OUT/abi_test"
if ldd "$OUT/paper_default_static" | grep -q libshaketray; then
    echo "paper_default_static should not load libshaketray.so" >&2
    exit 1
fi
ldd "$OUT/paper_default_dynamic" | grep -q "libshaketray.so => $PWD/$LIB/" || {
    echo "paper_default_dynamic does not load $LIB/libshaketray.so" >&2
    exit 1
}

sub "the C ABI tests and the C and C++ examples under valgrind memcheck"
MEMCHECK=(valgrind --error-exitcode=1 --leak-check=full --errors-for-leak-kinds=definite,possible)
"${MEMCHECK[@]}" "$OUT/abi_test"
"${MEMCHECK[@]}" -q "$OUT/paper_default_dynamic" 200 >/dev/null
"${MEMCHECK[@]}" -q "$OUT/paper_default_cpp" 200 >/dev/null

sub "the same hash from Rust, C (static and dynamic), C++ and Python after 1,000 steps"
golden=$(sed -n 's/^paper_2d\.steps_1000\.hash *= *//p' tests/golden/values.txt)
[ -n "$golden" ] || { echo "paper_2d.steps_1000.hash missing from tests/golden/values.txt" >&2; exit 1; }
hash_of() { "$@" | sed -n 's/^hash = //p'; }
declare -A hashes=(
    [rust]=$(hash_of "$LIB/examples/paper_default_rust" 1000)
    [c_static]=$(hash_of "$OUT/paper_default_static" 1000)
    [c_dynamic]=$(hash_of "$OUT/paper_default_dynamic" 1000)
    [cpp]=$(hash_of "$OUT/paper_default_cpp" 1000)
    [python]=$(SHAKETRAY_LIB="$PWD/$LIB/libshaketray.so" PYTHONPATH=python hash_of python3 -m shaketray 1000)
)
status=0
for who in rust c_static c_dynamic cpp python; do
    printf '%-10s %s\n' "$who" "${hashes[$who]}"
    [ "${hashes[$who]}" = "$golden" ] || status=1
done
printf '%-10s %s\n' golden "$golden"
[ "$status" = 0 ] || { echo "the hashes differ from the golden value" >&2; exit 1; }

sub "the C ABI tests and the C and C++ examples under ASan, LSan and UBSan"
bash ffi/tests/sanitizers.sh

sub "snapshots across processes and languages: N + N = 2N"
bash ffi/tests/snapshot_across.sh

sub "Python tests"
python3 -m pytest -q python/tests
