#!/usr/bin/env bash
# shaketray installed as its users install it (tests/run-all.sh runs this):
#
#     bash tests/install.sh [c] [python]      (both when none is named)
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
#
# Python: in a fresh venv in a temporary folder, `pip install ./python` (setuptools-rust builds
# the library into the package); python/tests then pass against the installed package, with the
# checkout's python/ off the path, and `python -m shaketray` prints the golden hash; the same
# after pip uninstall and a new install built from scratch; and `pip wheel ./python` gives a
# wheel (with the library and py.typed) that passes them in another fresh venv, where
# mypy --strict finds the package's hints complete and sees them from a caller. The wheels
# pip needs are cached in ~/.cache/shaketray/pip-wheels, so reruns stay offline.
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
[ ${#parts[@]} -gt 0 ] || parts=(c python)
for part in "${parts[@]}"; do
    case "$part" in c | python) ;; *) echo "usage: bash tests/install.sh [c] [python]" >&2; exit 2 ;; esac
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

test_python() {
    local py=${PYTHON:-python3}
    local wheels=${SHAKETRAY_PIP_WHEELS:-$HOME/.cache/shaketray/pip-wheels}
    local needs=("setuptools>=77" "setuptools-rust>=1.9" numpy pytest mypy)
    # The build backend, numpy and pytest come from a folder of wheels outside the checkout,
    # filled from PyPI the first time: every pip below runs with --no-index.
    if "$py" -m pip download -q --no-index --find-links "$wheels" -d "$wheels" "${needs[@]}" >/dev/null 2>&1; then
        echo "setuptools, setuptools-rust, numpy, pytest, mypy: cached wheels in $wheels"
    else
        sub "downloading setuptools, setuptools-rust, numpy, pytest and mypy from PyPI into $wheels"
        mkdir -p "$wheels"
        quiet "$py" -m pip download -q -d "$wheels" "${needs[@]}"
    fi
    export PIP_NO_INDEX=1 PIP_FIND_LINKS=$wheels PIP_DISABLE_PIP_VERSION_CHECK=1
    # Built for the explicit host target, as scripts/install.sh builds (target/<host>/release:
    # the kernel is compiled once for both), so that target/release stays as cargo build left it.
    local host
    host=$(rustc -vV | sed -n 's/^host: //p')
    export CARGO_BUILD_TARGET=$host
    local built=${CARGO_TARGET_DIR:-$root/target}/$host/release/libshaketray.so
    unset SHAKETRAY_LIB PYTHONPATH

    fresh_venv() {
        "$py" -m venv "$1"
        quiet "$1/bin/python" -m pip install -q pytest
    }
    # The Python tests against the installed package, from a folder outside the checkout.
    installed_tests() {
        local venv=$1 who=$2
        (cd "$work" && SHAKETRAY_TEST_INSTALLED=1 "$venv/bin/python" -m pytest -q \
            -p no:cacheprovider "$root/python/tests") || fail "the Python tests ($who)"
        check_hash "python ($who)" env -C "$work" "$venv/bin/python" -m shaketray 1000
    }
    # No leftovers of an earlier build in python/ (setuptools' build folder).
    clean_build() { rm -rf python/build python/shaketray.egg-info; }

    sub "pip install ./python into a fresh venv"
    local venv=$work/venv-pip
    fresh_venv "$venv"
    clean_build
    quiet "$venv/bin/python" -m pip install ./python
    installed_tests "$venv" "pip install"

    sub "pip uninstall, then pip install again (a new build)"
    quiet "$venv/bin/python" -m pip uninstall -y shaketray
    if (cd "$work" && "$venv/bin/python" -c "import shaketray" 2>/dev/null); then
        fail "shaketray still imports after pip uninstall"
    fi
    clean_build
    rm -f "$built" # so that cargo builds it again
    quiet "$venv/bin/python" -m pip install ./python
    [ -f "$built" ] || fail "the reinstall did not build $built"
    installed_tests "$venv" "reinstalled"

    sub "pip wheel ./python, and the wheel into another fresh venv"
    local wheelhouse=$work/wheelhouse
    clean_build
    quiet "$venv/bin/python" -m pip wheel --no-deps -w "$wheelhouse" ./python
    local wheel
    wheel=$(echo "$wheelhouse"/shaketray-*.whl)
    [ -f "$wheel" ] || fail "pip wheel made no shaketray wheel"
    "$py" - "$wheel" <<'PY' || fail "the wheel lacks the library or py.typed"
import sys, zipfile
names = zipfile.ZipFile(sys.argv[1]).namelist()
print(sys.argv[1].rsplit("/", 1)[1] + ":", ", ".join(n for n in names if not n.endswith("/RECORD")))
assert any(n.startswith("shaketray/libshaketray") and n.endswith(".so") for n in names)
assert "shaketray/py.typed" in names
PY
    local venv2=$work/venv-wheel
    fresh_venv "$venv2"
    quiet "$venv2/bin/python" -m pip install "$wheel"
    installed_tests "$venv2" "wheel"

    sub "the type hints as a type checker sees them (mypy --strict, py.typed)"
    quiet "$venv2/bin/python" -m pip install -q mypy
    local mypy=("$venv2/bin/python" -m mypy --strict --cache-dir "$work/mypy-cache")
    (cd "$work" && quiet "${mypy[@]}" -p shaketray)
    cat >"$work/typed_use.py" <<'PY'
import shaketray

sim = shaketray.Simulation().set_area_fractions(0.30, 0.25, seed=1)
state_hash: int = sim.state_hash
time: str = sim.time
PY
    local found
    found=$(cd "$work" && "${mypy[@]}" typed_use.py 2>&1) && fail "mypy accepted a float as a str"
    # Without py.typed mypy would skip the package and find no mismatch.
    [ "$found" = 'typed_use.py:5: error: Incompatible types in assignment (expression has type "float", variable has type "str")  [assignment]
Found 1 error in 1 file (checked 1 source file)' ] || { echo "$found"; fail "mypy did not see the hints"; }
    echo "mypy --strict -p shaketray: no issues; a float used as a str: the one error"
    clean_build
}

for part in "${parts[@]}"; do
    start=$SECONDS
    "test_$part"
    echo "($part: $((SECONDS - start)) s)"
done
