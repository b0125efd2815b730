#!/usr/bin/env bash
# The C ABI's C and C++ callers under AddressSanitizer (with LeakSanitizer) and
# UndefinedBehaviorSanitizer: ffi/tests/c/abi_test.c (bad input of every kind, threads,
# caller memory), examples/c/paper_default.c, examples/cpp/paper_default.cpp and the C and
# C++ ends of the snapshot test (ffi/tests/across), each built with
# -fsanitize=address,undefined and linked against the static libshaketray.a. Any report
# fails the run (abort_on_error, halt_on_error, -fno-sanitize-recover).
#
# What is instrumented is the C and C++ side: every access the callers make to memory the
# library hands them or fills (buffers, messages, snapshots, the handles' memory through
# posix_memalign), their allocations (LSan), and the library's own heap allocations, which
# go through the intercepted malloc/free. The Rust code of libshaketray is not compiled with
# instrumentation (its accesses inside its own allocations are not checked here; the cargo-
# fuzz target ffi/fuzz/fuzz_targets/c_abi.rs covers them with ASan on the Rust side).
#
# Called by ffi/tests/callers.sh (after it builds target/release/libshaketray.a); alone:
#     cargo build --release -p shaketray-ffi && bash ffi/tests/sanitizers.sh
# Installs the sanitizer runtimes (libasan8, libubsan1) when the compiler cannot link them.
set -euo pipefail
cd "$(dirname "$0")/../.."

CC=${CC:-cc}
CXX=${CXX:-c++}
LIB=target/release
OUT=target/callers/sanitizers
NATIVE=(-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc)
SAN=(-g -O1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
STRICT=(-Wall -Wextra -Werror -pedantic)
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
mkdir -p "$OUT"

sub() { printf -- '--- %s\n' "$*"; }
need() { echo "sanitizers: $*" >&2; exit 1; }

[ -f "$LIB/libshaketray.a" ] || need "$LIB/libshaketray.a is missing (cargo build --release -p shaketray-ffi)"

# The sanitizers must work here, and catch what they are for: a heap overflow, a leak,
# signed overflow. A toolchain that builds the programs but detects nothing would make
# every run below pass vacuously.
canary() {
    local what=$1 expect=$2 code=$3 log
    printf '%s\n' "$code" >"$OUT/canary_$what.c"
    "$CC" "${SAN[@]}" "$OUT/canary_$what.c" -o "$OUT/canary_$what" 2>"$OUT/canary_$what.log" ||
        return 2
    # In a subshell that outlives it, so that the shell's "Aborted" notice goes to the log.
    if ("$OUT/canary_$what" && true) >"$OUT/canary_$what.log" 2>&1; then
        return 1
    fi
    log=$(cat "$OUT/canary_$what.log")
    [[ $log == *"$expect"* ]] || return 1
}
canaries() {
    canary heap "AddressSanitizer: heap-buffer-overflow" \
        '#include <stdlib.h>
int main(int argc, char **argv) { volatile char *p = malloc(7 + argc); (void)argv; p[7 + argc] = 1; free((void *)p); return 0; }' &&
        canary leak "LeakSanitizer: detected memory leaks" \
            '#include <stdlib.h>
void *volatile keep;
__attribute__((noinline)) static void lose(void) { keep = malloc(77); keep = NULL; }
int main(void) { lose(); return 0; }' &&
        canary ub "signed integer overflow" \
            '#include <limits.h>
#include <stdio.h>
int main(int argc, char **argv) { int x = INT_MAX; (void)argv; x += argc; printf("%d\n", x); return 0; }'
}

sub "sanitizers: checking that ASan, LSan and UBSan work with $CC"
if ! canaries; then
    echo "sanitizers: the runtimes seem missing; installing libasan8 libubsan1"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libasan8 libubsan1 >/dev/null; } ||
        need "cannot install libasan8 and libubsan1"
    canaries || need "$CC -fsanitize=address,undefined does not build or does not detect the canaries (see $OUT/canary_*.log)"
fi

sub "sanitizers: building abi_test, the C and C++ examples and the snapshot ends"
"$CC" -std=c99 "${STRICT[@]}" "${SAN[@]}" -Iinclude ffi/tests/c/abi_test.c \
    "$LIB/libshaketray.a" "${NATIVE[@]}" -o "$OUT/abi_test"
"$CC" -std=c99 "${STRICT[@]}" "${SAN[@]}" -Iinclude examples/c/paper_default.c \
    "$LIB/libshaketray.a" "${NATIVE[@]}" -o "$OUT/paper_default"
"$CXX" -std=c++11 "${STRICT[@]}" "${SAN[@]}" -Iinclude -Iexamples/cpp examples/cpp/paper_default.cpp \
    "$LIB/libshaketray.a" "${NATIVE[@]}" -o "$OUT/paper_default_cpp"
"$CC" -std=c99 "${STRICT[@]}" "${SAN[@]}" -Iinclude ffi/tests/across/across.c \
    "$LIB/libshaketray.a" "${NATIVE[@]}" -o "$OUT/across_c"
"$CXX" -std=c++11 "${STRICT[@]}" "${SAN[@]}" -Iinclude -Iexamples/cpp ffi/tests/across/across.cpp \
    "$LIB/libshaketray.a" "${NATIVE[@]}" -o "$OUT/across_cpp"
for exe in abi_test paper_default paper_default_cpp across_c across_cpp; do
    symbols=$(nm "$OUT/$exe")
    [[ $symbols == *__asan_report* ]] || need "$exe is not instrumented by ASan"
    [[ $symbols == *__ubsan_handle* ]] || need "$exe is not instrumented by UBSan"
done

# Run one program; a sanitizer report (or any failure) ends the script with its log.
run() {
    local name=$1 log
    shift
    log="$OUT/$name.log"
    if ! "$@" >"$log" 2>&1; then
        cat "$log" >&2
        need "$name failed under ASan/UBSan (log above, $log)"
    fi
    if grep -qE 'Sanitizer|runtime error' "$log"; then
        cat "$log" >&2
        need "$name: a sanitizer reported (log above)"
    fi
    printf '  %-36s clean: %s\n' "$name" "$(tail -n 1 "$log")"
}

sub "sanitizers: running (ASAN_OPTIONS=$ASAN_OPTIONS, UBSAN_OPTIONS=$UBSAN_OPTIONS)"
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
run abi_test "$OUT/abi_test"
run "paper_default (C) 300 steps" "$OUT/paper_default" 300
run "paper_default (C++) 300 steps" "$OUT/paper_default_cpp" 300
for dim in 2d 1d; do
    run "across (C) write $dim" "$OUT/across_c" write "$dim" 100 "$TMP/$dim.c.snap"
    run "across (C++) write $dim" "$OUT/across_cpp" write "$dim" 100 "$TMP/$dim.cpp.snap"
    run "across (C) resume C++ $dim" "$OUT/across_c" resume "$TMP/$dim.cpp.snap" 100
    run "across (C++) resume C $dim" "$OUT/across_cpp" resume "$TMP/$dim.c.snap" 100
done
echo "sanitizers: no AddressSanitizer, LeakSanitizer or UndefinedBehaviorSanitizer report"
