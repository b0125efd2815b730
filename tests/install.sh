#!/usr/bin/env bash
# shaketray installed as its users install it (tests/run-all.sh runs this):
#
#     bash tests/install.sh [c]
#
# C and C++: scripts/install.sh into a temporary prefix, then
#  - the SONAME of the installed library (readelf -d) and its links;
#  - examples/c built through `pkg-config --cflags --libs shaketray`, dynamic and with
#    `pkg-config --static` (libshaketray.a), and examples/cpp dynamic;
#  - a three-line CMake project (find_package(shaketray), shaketray::shaketray) and the same
#    with shaketray::static, with the system's cmake; find_package(shaketray 0.2) is refused;
#  - the dynamic programs load the installed library by its SONAME, the static ones don't
#    load it, and every one prints the golden hash of tests/golden/values.txt;
#  - SHAKETRAY_VERSION_MAJOR/_MINOR/_PATCH of the installed header equal shaketray_version().
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

sub() { printf -- '--- %s\n' "$*"; }
fail() { echo "FAIL: $*" >&2; exit 1; }
# Run a command with its output shown only when it fails.
quiet() {
    local log
    log=$(mktemp)
    if ! "$@" >"$log" 2>&1; then
        cat "$log" >&2
        rm -f "$log"
        fail "$*"
    fi
    rm -f "$log"
}

parts=("$@")
[ ${#parts[@]} -gt 0 ] || parts=(c)
for part in "${parts[@]}"; do
    case "$part" in c) ;; *) echo "usage: bash tests/install.sh [c]" >&2; exit 2 ;; esac
done

golden=$(sed -n 's/^paper_2d\.steps_1000\.hash *= *//p' tests/golden/values.txt)
[ -n "$golden" ] || fail "paper_2d.steps_1000.hash missing from tests/golden/values.txt"
work=$(mktemp -d "${TMPDIR:-/tmp}/shaketray-install.XXXXXX")
trap 'rm -rf "$work"' EXIT

# The hash line of a program's output must be the golden one.
check_hash() {
    local who=$1 out
    shift
    out=$("$@") || fail "$who exited with $?"
    local hash
    hash=$(sed -n 's/^hash = //p' <<<"$out")
    printf '%-24s %s\n' "$who" "$hash"
    [ "$hash" = "$golden" ] || fail "$who printed hash '$hash', the golden value is $golden"
}

test_c() {
    local prefix=$work/prefix cc=${CC:-cc} cxx=${CXX:-c++}
    local strict=(-Wall -Wextra -Werror -pedantic)
    for tool in pkg-config cmake readelf; do
        command -v "$tool" >/dev/null 2>&1 || {
            sub "installing $tool"
            apt-get update -qq && apt-get install -y -qq pkgconf cmake binutils >/dev/null
        }
    done

    sub "scripts/install.sh $prefix"
    quiet bash scripts/install.sh "$prefix"
    local version soname real
    version=$(cargo pkgid -p shaketray-ffi | sed 's/.*[#@]//')
    real=libshaketray.so.$version
    soname=$(readelf -d "$prefix/lib/$real" | sed -n 's/.*Library soname: \[\(.*\)\].*/\1/p')
    echo "SONAME of lib/$real: $soname"
    # The crate is 0.x: the ABI line is 0.MINOR (scripts/install.sh).
    [ "$soname" = "libshaketray.so.${version%.*}" ] || fail "SONAME '$soname', expected libshaketray.so.${version%.*}"
    [ "$(readlink "$prefix/lib/$soname")" = "$real" ] || fail "lib/$soname does not link to $real"
    [ "$(readlink -f "$prefix/lib/libshaketray.so")" = "$prefix/lib/$real" ] ||
        fail "lib/libshaketray.so does not lead to $real"
    for f in include/shaketray.h lib/libshaketray.a lib/pkgconfig/shaketray.pc \
        lib/cmake/shaketray/shaketrayConfig.cmake lib/cmake/shaketray/shaketrayConfigVersion.cmake; do
        [ -f "$prefix/$f" ] || fail "$f was not installed"
    done
    cmp -s include/shaketray.h "$prefix/include/shaketray.h" || fail "the installed header differs"

    export PKG_CONFIG_PATH=$prefix/lib/pkgconfig
    [ "$(pkg-config --modversion shaketray)" = "$version" ] || fail "pkg-config --modversion shaketray"
    local libdir bin=$work/bin
    libdir=$(pkg-config --variable=libdir shaketray)
    mkdir -p "$bin"

    sub "examples/c and examples/cpp through pkg-config"
    # shellcheck disable=SC2046  # pkg-config's words are flags
    {
        "$cc" -std=c99 "${strict[@]}" examples/c/paper_default.c \
            $(pkg-config --cflags --libs shaketray) -Wl,-rpath,"$libdir" -o "$bin/c_dynamic"
        "$cc" -std=c99 "${strict[@]}" examples/c/paper_default.c \
            $(pkg-config --cflags shaketray) -Wl,-Bstatic $(pkg-config --static --libs shaketray) \
            -o "$bin/c_static"
        "$cxx" -std=c++11 "${strict[@]}" -Iexamples/cpp examples/cpp/paper_default.cpp \
            $(pkg-config --cflags --libs shaketray) -Wl,-rpath,"$libdir" -o "$bin/cpp_dynamic"
        "$cc" -std=c99 "${strict[@]}" ffi/tests/c/version.c \
            $(pkg-config --cflags --libs shaketray) -Wl,-rpath,"$libdir" -o "$bin/version"
    }
    echo "static: $cc ... $(pkg-config --cflags shaketray) -Wl,-Bstatic $(pkg-config --static --libs shaketray)"

    sub "a CMake project: find_package(shaketray), shaketray::shaketray and shaketray::static"
    local project=$work/cmake-project
    mkdir -p "$project"
    cat >"$project/CMakeLists.txt" <<EOF
cmake_minimum_required(VERSION 3.16)
project(tray C)
find_package(shaketray $version REQUIRED)
add_executable(tray $root/examples/c/paper_default.c)
target_link_libraries(tray PRIVATE shaketray::shaketray)
add_executable(tray_static $root/examples/c/paper_default.c)
target_link_libraries(tray_static PRIVATE shaketray::static)
EOF
    cmake --version | sed -n 1p
    quiet cmake -S "$project" -B "$project/build" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release
    quiet cmake --build "$project/build"
    cp "$project/build/tray" "$bin/cmake_dynamic"
    cp "$project/build/tray_static" "$bin/cmake_static"

    local refused=$work/cmake-refused
    mkdir -p "$refused"
    printf 'cmake_minimum_required(VERSION 3.16)\nproject(refused NONE)\nfind_package(shaketray 0.2 REQUIRED)\n' \
        >"$refused/CMakeLists.txt"
    if cmake -S "$refused" -B "$refused/build" -DCMAKE_PREFIX_PATH="$prefix" >"$refused/log" 2>&1; then
        fail "find_package(shaketray 0.2) accepted shaketray $version"
    fi
    grep -q "$version" "$refused/log" || { cat "$refused/log"; fail "the refusal does not name $version"; }
    echo "find_package(shaketray 0.2) is refused (shaketray $version is 0.1)"

    sub "the dynamic programs load $soname from the prefix; the static ones load no libshaketray"
    # (Outputs are read whole: `cmd | grep -q` can fail under pipefail when grep stops early.)
    local dynamic loaded
    for p in c_dynamic cpp_dynamic cmake_dynamic version; do
        dynamic=$(readelf -d "$bin/$p")
        loaded=$(ldd "$bin/$p")
        grep -q "Shared library: \[$soname\]" <<<"$dynamic" || fail "$p does not need $soname"
        grep -q "$soname => $libdir/$soname" <<<"$loaded" || {
            echo "$loaded"
            fail "$p does not load $libdir/$soname"
        }
    done
    for p in c_static cmake_static; do
        dynamic=$(readelf -d "$bin/$p")
        if grep -q 'Shared library: \[libshaketray' <<<"$dynamic"; then
            fail "$p needs libshaketray.so"
        fi
    done

    sub "each prints the golden hash after 1,000 steps; the header's version is the library's"
    for p in c_dynamic c_static cpp_dynamic cmake_dynamic cmake_static; do
        check_hash "$p" "$bin/$p" 1000
    done
    printf '%-24s %s\n' golden "$golden"
    "$bin/version" || fail "SHAKETRAY_VERSION_* differ from shaketray_version()"
}

for part in "${parts[@]}"; do
    start=$SECONDS
    "test_$part"
    echo "($part: $((SECONDS - start)) s)"
done
