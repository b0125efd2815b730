#!/usr/bin/env bash
# Determinism beyond this machine's default build: the kernel builds for a bare-metal
# target (no std, no allocator), and the golden values (tests/golden/values.txt) come out
# bit for bit the same on aarch64 under qemu, with -C target-cpu=native, and on wasm32 (the C
# ABI built for wasm32-unknown-unknown, run by node: tests/web.sh).
# Called by tests/run-all.sh; installs what it needs and fails loudly when it cannot.
set -euo pipefail
cd "$(dirname "$0")/.."

need() { echo "determinism: $*" >&2; exit 1; }

targets="thumbv7em-none-eabihf aarch64-unknown-linux-gnu"
for t in $targets; do
    if ! rustup target list --installed | grep -qx "$t"; then
        rustup target add "$t" || need "cannot install the Rust target $t (rustup target add $t)"
    fi
done
missing=""
command -v qemu-aarch64 >/dev/null || missing="$missing qemu-user"
command -v aarch64-linux-gnu-gcc >/dev/null || missing="$missing gcc-aarch64-linux-gnu"
[ -e /usr/aarch64-linux-gnu/lib/libc.so.6 ] || missing="$missing libc6-dev-arm64-cross"
if [ -n "$missing" ]; then
    echo "determinism: installing$missing"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing >/dev/null; } \
        || need "cannot install Debian packages:$missing"
fi

echo "--- bare metal: the kernel and a static-buffer demo build for thumbv7em-none-eabihf"
cargo build --release --target thumbv7em-none-eabihf -p shaketray-kernel
cargo build --release --manifest-path kernel/bare-metal/Cargo.toml --target thumbv7em-none-eabihf \
    --target-dir target/bare-metal

echo "--- aarch64 under qemu: golden values"
cargo test --release --target aarch64-unknown-linux-gnu -p shaketray-kernel --test golden

echo "--- x86_64 with -C target-cpu=native: golden values"
RUSTFLAGS="-C target-cpu=native" cargo test --release -p shaketray-kernel --test golden --target-dir target/native

echo "--- wasm32 under node: golden values through the C ABI"
bash tests/web.sh node

echo "determinism: bare-metal build, aarch64, target-cpu=native and wasm32 golden values all pass"
