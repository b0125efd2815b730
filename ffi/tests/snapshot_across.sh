#!/usr/bin/env bash
# N + N = 2N across processes and languages: a snapshot written after N steps by one
# program (Rust straight through the kernel, C, C++ or Python through the C ABI), saved to
# a file, restored by a fresh process of each of the four, and stepped N more, gives
# exactly the state of an uninterrupted 2N-step run. For the 2D default case
# (0.30, 0.25, seed 1) and the 1D block (8 L + 16 S). Also: the four uninterrupted runs
# agree, the four writers' hashes at N agree, and their snapshots hold the same bytes (the
# writer's informational capacity field and the checksum aside). No hash is written down
# here: every value is compared with the same value computed another way.
#
# Called by ffi/tests/callers.sh; runs alone too (builds what it needs):
#     bash ffi/tests/snapshot_across.sh            # N = 500 (2D), 5000 (1D)
#     SNAPSHOT_N_2D=1000 SNAPSHOT_N_1D=20000 bash ffi/tests/snapshot_across.sh
set -euo pipefail
cd "$(dirname "$0")/../.."

N2=${SNAPSHOT_N_2D:-500}
N1=${SNAPSHOT_N_1D:-5000}
CC=${CC:-cc}
CXX=${CXX:-c++}
STRICT=(-Wall -Wextra -Werror -pedantic)
LIB=target/release
OUT=target/callers/across
NATIVE=(-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc)
mkdir -p "$OUT"

sub() { printf -- '--- %s\n' "$*"; }

sub "snapshot across: building the four ends"
cargo build --release -q -p shaketray-ffi --lib --example snapshot_across
"$CC" -std=c99 "${STRICT[@]}" -Iinclude ffi/tests/across/across.c \
    "$LIB/libshaketray.a" "${NATIVE[@]}" -o "$OUT/across_c"
"$CXX" -std=c++11 "${STRICT[@]}" -Iinclude -Iexamples/cpp ffi/tests/across/across.cpp \
    -L"$LIB" -lshaketray -Wl,-rpath,"$PWD/$LIB" -o "$OUT/across_cpp"

LANGS=(rust c cpp python)
end() {
    local who=$1
    shift
    case $who in
        rust) "$LIB/examples/snapshot_across" "$@" ;;
        c) "$OUT/across_c" "$@" ;;
        cpp) "$OUT/across_cpp" "$@" ;;
        python) SHAKETRAY_LIB="$PWD/$LIB/libshaketray.so" python3 ffi/tests/across/across.py "$@" ;;
    esac
}
# The hash an end prints; a failing end (or one that prints no hash) fails the script.
hash_of() {
    local out
    out=$(end "$@") || { echo "snapshot across: '$*' failed" >&2; return 1; }
    out=$(sed -n 's/^hash = //p' <<<"$out")
    [ -n "$out" ] || { echo "snapshot across: '$*' printed no hash" >&2; return 1; }
    printf '%s\n' "$out"
}
# A snapshot's bytes without the writer's capacity (offset 16, 8 bytes) and checksum.
state_bytes() { head -c 16 "$1"; tail -c +25 "$1" | head -c -8; }

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
failures=()

for case in 2d 1d; do
    if [ "$case" = 2d ]; then n=$N2; key=paper_2d; else n=$N1; key=line_1d; fi
    sub "snapshot across, $case: $n + $n = $((2 * n)) steps"

    # The uninterrupted runs, one process each.
    ref=""
    for who in "${LANGS[@]}"; do
        h=$(hash_of "$who" run "$case" $((2 * n)))
        printf '  %-7s %d steps straight: %s\n' "$who" $((2 * n)) "$h"
        if [ -z "$ref" ]; then
            ref=$h
        elif [ "$h" != "$ref" ]; then
            failures+=("$case: the uninterrupted $((2 * n))-step run gives $h in $who, $ref in ${LANGS[0]}")
        fi
    done
    # For information only: kernel/tests/golden.rs judges the kernel against the golden file (which
    # follows the kernel's arithmetic); this test compares the engines with each other.
    golden=$(sed -n "s/^$key\.steps_$((2 * n))\.hash *= *//p" tests/golden/values.txt)
    if [ "$golden" = "$ref" ]; then
        printf '  (equal to %s.steps_%d.hash in tests/golden/values.txt)\n' "$key" $((2 * n))
    elif [ -n "$golden" ]; then
        printf '  (note: tests/golden/values.txt has %s.steps_%d.hash = %s)\n' "$key" $((2 * n)) "$golden"
    fi

    # The writers: N steps, snapshot to a file.
    mid=""
    for who in "${LANGS[@]}"; do
        h=$(hash_of "$who" write "$case" "$n" "$TMP/$case.$who.snap")
        [ -s "$TMP/$case.$who.snap" ] || failures+=("$case: $who wrote no snapshot")
        if [ -z "$mid" ]; then
            mid=$h
        elif [ "$h" != "$mid" ]; then
            failures+=("$case: after $n steps $who is at $h, ${LANGS[0]} at $mid")
        fi
        if ! cmp -s <(state_bytes "$TMP/$case.${LANGS[0]}.snap") <(state_bytes "$TMP/$case.$who.snap"); then
            failures+=("$case: the snapshot $who wrote differs from ${LANGS[0]}'s (beyond the capacity field)")
        fi
    done
    printf '  after %d steps: %s; snapshots of %d bytes, the same state bytes from all four\n' \
        "$n" "$mid" "$(wc -c <"$TMP/$case.${LANGS[0]}.snap")"

    # Every writer's file restored by every reader, in a fresh process, N more steps.
    printf '  %-16s' "writer \\ reader"
    printf ' %-8s' "${LANGS[@]}"
    printf '\n'
    for w in "${LANGS[@]}"; do
        printf '  %-16s' "$w"
        for r in "${LANGS[@]}"; do
            if h=$(hash_of "$r" resume "$TMP/$case.$w.snap" "$n"); then
                if [ "$h" = "$ref" ]; then
                    printf ' %-8s' "="
                else
                    printf ' %-8s' "DIFFERS"
                    failures+=("$case: written by $w, restored by $r and stepped $n: $h, uninterrupted: $ref")
                fi
            else
                printf ' %-8s' "FAILED"
                failures+=("$case: written by $w, restored by $r: the reader failed")
            fi
        done
        printf '\n'
    done
    printf '  (= : the hash after restore + %d steps equals the uninterrupted %s)\n' "$n" "$ref"
done

if [ "${#failures[@]}" -gt 0 ]; then
    echo "snapshot across: FAILED" >&2
    printf '  %s\n' "${failures[@]}" >&2
    exit 1
fi
echo "snapshot across: all 2 x 16 writer/reader pairs continue bit-identically"
