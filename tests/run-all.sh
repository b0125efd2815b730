#!/usr/bin/env bash
# Every test of shaketray: formatting, lints, the Rust tests in the debug and the release
# profile (the golden values must agree bit for bit in both). Installs what it needs.
#
#     bash tests/run-all.sh
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n=== %s\n' "$*"; }

step "toolchain components"
if ! cargo fmt --version >/dev/null 2>&1 || ! cargo clippy --version >/dev/null 2>&1; then
    rustup component add rustfmt clippy
fi

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy (warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings

step "Rust tests, debug profile"
cargo test --workspace

step "Rust tests, release profile"
cargo test --workspace --release

step "determinism: bare metal, aarch64 under qemu, target-cpu=native"
bash tests/determinism.sh

step "C ABI: header as C99/C++11, C (static, dynamic), C++, Python; valgrind; one hash"
bash ffi/tests/callers.sh

step "web page: headless chromium runs the served page to the golden hash and Phi"
bash tests/web.sh browser

step "installs: C through pkg-config and CMake (scripts/install.sh); Python through pip (fresh venvs)"
bash tests/install.sh

step "Slurm: a job array of docs/slurm-sweep.sh, SIGTERM mid-point and requeue; GNU parallel"
bash tests/slurm.sh

step "files for OVITO, ASE, ParaView and LAMMPS: the real readers, a state through LAMMPS"
bash tests/readers/run.sh

step "all tests passed"
