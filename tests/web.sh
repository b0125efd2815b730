#!/usr/bin/env bash
# The web build (web/): the C ABI crate for wasm32-unknown-unknown.
#
#     bash tests/web.sh node      # node runs the wasm on the golden values (tests/determinism.sh)
#     bash tests/web.sh browser   # headless chromium loads the served page (tests/run-all.sh)
#     bash tests/web.sh measure   # steps per second of both presets in headless chromium
#
# Installs what it needs: the Rust target, node, chromium and chromedriver (Debian), and
# Selenium in a venv cached under ~/.cache/shaketray/ (no browser is ever downloaded).
set -euo pipefail
cd "$(dirname "$0")/.."

need() { echo "web: $*" >&2; exit 1; }
cache="${XDG_CACHE_HOME:-$HOME/.cache}/shaketray"

apt_install() {
    echo "web: installing $*"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null; } \
        || need "cannot install Debian packages: $*"
}

mode="${1:-browser}"
missing=""
command -v node >/dev/null || missing="$missing nodejs"
if [ "$mode" != node ]; then
    [ -x /usr/bin/chromium ] || missing="$missing chromium"
    [ -x /usr/bin/chromedriver ] || missing="$missing chromium-driver"
    python3 -c 'import ensurepip' 2>/dev/null || missing="$missing python3-venv"
fi
[ -z "$missing" ] || apt_install $missing

bash web/build.sh target/web

case "$mode" in
node)
    node tests/web/golden.mjs target/web/shaketray.wasm
    ;;
browser | measure)
    venv="$cache/selenium-venv"
    if ! "$venv/bin/python" -c 'import selenium' 2>/dev/null; then
        rm -rf "$venv"
        python3 -m venv "$venv" || need "cannot make a venv in $venv"
        "$venv/bin/pip" install -q 'selenium>=4.20,<5' || need "cannot install selenium into $venv"
    fi
    if [ "$mode" = browser ]; then
        "$venv/bin/python" tests/web/browser.py --site target/web --screenshot target/web-test/page.png
    else
        "$venv/bin/python" tests/web/browser.py --site target/web --measure "${MEASURE_SECONDS:-10}"
    fi
    ;;
*)
    need "unknown mode $mode (node, browser or measure)"
    ;;
esac
