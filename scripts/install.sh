#!/usr/bin/env bash
# Install libshaketray for C and C++ programs and their build systems (Linux, ELF):
#
#     bash scripts/install.sh PREFIX          # e.g. ~/.local, or /usr/local (then ldconfig)
#     DESTDIR=/tmp/stage bash scripts/install.sh /usr   # staged, for packagers
#
# writes
#   PREFIX/include/shaketray.h
#   PREFIX/lib/libshaketray.a
#   PREFIX/lib/libshaketray.so.X.Y.Z, its SONAME link and the link libshaketray.so
#   PREFIX/lib/pkgconfig/shaketray.pc                  pkg-config --cflags --libs shaketray
#   PREFIX/lib/cmake/shaketray/shaketrayConfig.cmake   find_package(shaketray) in CMake,
#   PREFIX/lib/cmake/shaketray/shaketrayConfigVersion.cmake   target shaketray::shaketray
#
# Versioning (the same as `cargo cinstall`'s default, so both install the same names): the
# file is libshaketray.so.MAJOR.MINOR.PATCH of the crate version; the SONAME is
# libshaketray.so.MAJOR from 1.0 on, and libshaketray.so.0.MINOR before (in 0.x a minor
# release may change the ABI, as Cargo's semver reads 0.x), so 0.1.0 is
# libshaketray.so.0.1.0 with SONAME libshaketray.so.0.1.
#
# The SONAME is a linker argument given to this build only (cargo rustc ... -- -C link-arg),
# built for the explicit host target so that it lands in target/<host>/release: a build.rs
# would put it into every `cargo build`, whose target/release/libshaketray.so then names a
# libshaketray.so.0.1 that nothing creates there, and the programs linked against
# target/release (ffi/tests/callers.sh, the README's flags) would no longer start.
set -euo pipefail
usage() { echo "usage: bash scripts/install.sh PREFIX   (a folder, absolute or relative to here)" >&2; exit 2; }
[ $# = 1 ] && [ -n "$1" ] || usage
[ "$(uname -s)" = Linux ] || {
    echo "scripts/install.sh installs ELF shared libraries (Linux); elsewhere use cargo cinstall" >&2
    exit 1
}
if [ -n "${DESTDIR:-}" ]; then
    case "$1" in /*) prefix=$1 ;; *) echo "with DESTDIR, PREFIX must be absolute" >&2; exit 2 ;; esac
else
    mkdir -p "$1"
    prefix=$(cd "$1" && pwd)
fi
dest=${DESTDIR:-}$prefix
CARGO=${CARGO:-cargo}
# PREFIX is relative to where the script was called from; the rest to the repository.
cd "$(dirname "$0")/.."

version=$("$CARGO" pkgid -p shaketray-ffi | sed 's/.*[#@]//')
IFS=. read -r major minor patch <<<"$version"
[[ "$major.$minor.$patch" =~ ^[0-9]+\.[0-9]+\.[0-9]+$ ]] || {
    echo "cannot read MAJOR.MINOR.PATCH from the crate version '$version'" >&2
    exit 1
}
if [ "$major" != 0 ]; then
    sover=$major
elif [ "$minor" != 0 ]; then
    sover=0.$minor
else
    sover=0.0.$patch
fi
soname=libshaketray.so.$sover
real=libshaketray.so.$major.$minor.$patch

host=$(rustc -vV | sed -n 's/^host: //p')
build=target/$host/release
log=$(mktemp)
trap 'rm -f "$log"' EXIT
echo "building libshaketray $version ($soname) for $host"
# --print native-static-libs: what libshaketray.a needs from the system, for Libs.private
# (cargo replays the note when the build is already fresh).
if ! "$CARGO" rustc --release -p shaketray-ffi --lib --crate-type cdylib,staticlib \
    --target "$host" -- -C link-arg=-Wl,-soname,"$soname" --print native-static-libs \
    >"$log" 2>&1; then
    cat "$log" >&2
    exit 1
fi
native=$(sed -n 's/^.*native-static-libs: *//p' "$log" | tail -n 1)
[ -n "$native" ] || { cat "$log" >&2; echo "rustc printed no native-static-libs" >&2; exit 1; }
got=$(readelf -d "$build/libshaketray.so" | sed -n 's/.*Library soname: \[\(.*\)\].*/\1/p')
[ "$got" = "$soname" ] || { echo "$build/libshaketray.so has SONAME '$got', not $soname" >&2; exit 1; }

install -d "$dest/include" "$dest/lib/pkgconfig" "$dest/lib/cmake/shaketray"
install -m 644 include/shaketray.h "$dest/include/shaketray.h"
install -m 644 "$build/libshaketray.a" "$dest/lib/libshaketray.a"
install -m 755 "$build/libshaketray.so" "$dest/lib/$real"
ln -sfn "$real" "$dest/lib/$soname"
ln -sfn "$soname" "$dest/lib/libshaketray.so"

# The system libraries are shared ones (libgcc_s has no archive), so Libs.private opens with
# -Wl,-Bdynamic: a link that put -Wl,-Bstatic before `pkg-config --static --libs` to take
# libshaketray.a over libshaketray.so beside it gets them as shared libraries.
cat >"$dest/lib/pkgconfig/shaketray.pc" <<EOF
# Written by shaketray's scripts/install.sh.
prefix=$prefix
exec_prefix=\${prefix}
libdir=\${exec_prefix}/lib
includedir=\${prefix}/include

Name: shaketray
Description: Binary granular mixtures on a horizontally oscillating tray (C library)
Version: $version
Cflags: -I\${includedir}
Libs: -L\${libdir} -lshaketray
# What libshaketray.a needs from the system (rustc --print native-static-libs).
Libs.private: -Wl,-Bdynamic $native
EOF

cmake_native=$(for flag in $native; do printf '%s;' "${flag#-l}"; done)
cat >"$dest/lib/cmake/shaketray/shaketrayConfig.cmake" <<EOF
# shaketray's CMake package, written by its scripts/install.sh. find_package(shaketray) gives
#   shaketray::shaketray  $real (SONAME $soname)
#   shaketray::static     libshaketray.a, with the system libraries it needs
# both with shaketray.h on the include path. Found relative to this file, so the prefix may move.
get_filename_component(_shaketray_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
foreach(_shaketray_file include/shaketray.h lib/$real lib/libshaketray.a)
    if(NOT EXISTS "\${_shaketray_prefix}/\${_shaketray_file}")
        set(shaketray_FOUND FALSE)
        set(shaketray_NOT_FOUND_MESSAGE "\${_shaketray_prefix}/\${_shaketray_file} is missing")
        return()
    endif()
endforeach()
if(NOT TARGET shaketray::shaketray)
    add_library(shaketray::shaketray SHARED IMPORTED)
    set_target_properties(shaketray::shaketray PROPERTIES
        IMPORTED_LOCATION "\${_shaketray_prefix}/lib/$real"
        IMPORTED_SONAME "$soname"
        INTERFACE_INCLUDE_DIRECTORIES "\${_shaketray_prefix}/include")
endif()
if(NOT TARGET shaketray::static)
    add_library(shaketray::static STATIC IMPORTED)
    set_target_properties(shaketray::static PROPERTIES
        IMPORTED_LOCATION "\${_shaketray_prefix}/lib/libshaketray.a"
        IMPORTED_LINK_INTERFACE_LANGUAGES C
        INTERFACE_INCLUDE_DIRECTORIES "\${_shaketray_prefix}/include"
        INTERFACE_LINK_LIBRARIES "${cmake_native%;}")
endif()
unset(_shaketray_file)
unset(_shaketray_prefix)
EOF

pointer_bytes=$(rustc --print cfg --target "$host" | sed -n 's/^target_pointer_width="\(.*\)"/\1/p')
cat >"$dest/lib/cmake/shaketray/shaketrayConfigVersion.cmake" <<EOF
# Which requested versions shaketray $version satisfies: the same ABI line, so the same
# major version from 1.0 on and the same 0.MINOR before (the SONAME's rule), at least the
# version asked for. Written by shaketray's scripts/install.sh.
set(PACKAGE_VERSION "$version")
set(PACKAGE_VERSION_COMPATIBLE FALSE)
set(PACKAGE_VERSION_EXACT FALSE)
if(NOT PACKAGE_FIND_VERSION OR PACKAGE_FIND_VERSION_RANGE)
    # No version, or a range (CMake 3.19+): any version, or the range's own bounds.
    if(NOT PACKAGE_FIND_VERSION_RANGE
       OR (PACKAGE_VERSION VERSION_GREATER_EQUAL PACKAGE_FIND_VERSION_MIN
           AND ((PACKAGE_FIND_VERSION_RANGE_MAX STREQUAL "INCLUDE"
                 AND PACKAGE_VERSION VERSION_LESS_EQUAL PACKAGE_FIND_VERSION_MAX)
                OR (PACKAGE_FIND_VERSION_RANGE_MAX STREQUAL "EXCLUDE"
                    AND PACKAGE_VERSION VERSION_LESS PACKAGE_FIND_VERSION_MAX))))
        set(PACKAGE_VERSION_COMPATIBLE TRUE)
    endif()
elseif(PACKAGE_FIND_VERSION VERSION_LESS_EQUAL PACKAGE_VERSION
       AND PACKAGE_FIND_VERSION_MAJOR EQUAL $major
       AND ($major GREATER 0 OR PACKAGE_FIND_VERSION_MINOR EQUAL $minor))
    set(PACKAGE_VERSION_COMPATIBLE TRUE)
    if(PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)
        set(PACKAGE_VERSION_EXACT TRUE)
    endif()
endif()
# A library for $pointer_bytes-bit pointers only.
if(CMAKE_SIZEOF_VOID_P AND NOT CMAKE_SIZEOF_VOID_P EQUAL $((pointer_bytes / 8)))
    set(PACKAGE_VERSION "\${PACKAGE_VERSION} ($pointer_bytes-bit)")
    set(PACKAGE_VERSION_UNSUITABLE TRUE)
endif()
EOF

echo "installed shaketray $version into ${DESTDIR:+$DESTDIR}$prefix:"
(cd "$dest" && ls -l include/shaketray.h lib/libshaketray* lib/pkgconfig/shaketray.pc \
    lib/cmake/shaketray/*.cmake | sed 's/^/  /')
