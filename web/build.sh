#!/usr/bin/env bash
# Build the page: the C ABI crate for wasm32-unknown-unknown, plus the static files, into
# one folder (default target/web) that any static server can serve:
#
#     bash web/build.sh && python3 -m http.server --bind 127.0.0.1 --directory target/web 8000
#
# No bundler and no JS build step: the page loads shaketray.wasm and ES modules as they are.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/web}"

if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
    rustup target add wasm32-unknown-unknown
fi
# Without the release profile's debug info: 0.26 MB instead of 2.5 MB.
CARGO_PROFILE_RELEASE_DEBUG=0 CARGO_PROFILE_RELEASE_STRIP=debuginfo \
    cargo build --quiet -p shaketray-ffi --release --target wasm32-unknown-unknown

mkdir -p "$out"
cp "${CARGO_TARGET_DIR:-target}/wasm32-unknown-unknown/release/shaketray.wasm" "$out/"
cp web/index.html web/style.css web/app.js web/worker.js web/shaketray.js "$out/"
echo "web: the page is in $out ($(du -k "$out/shaketray.wasm" | cut -f1) kB of wasm)"
