#!/usr/bin/env bash
# Installs what the tests need on a fresh machine, then runs the whole test suite.
# Usage: scripts/test.sh   (from anywhere; exits non-zero on any failure)
set -euo pipefail
cd "$(dirname "$0")/.."

# Rust is the machine's (rustup); scripts/setup.sh adds cmake (for OSQP's bundled C sources).
source scripts/setup.sh
rustup component add rustfmt >/dev/null 2>&1 || true

cargo fmt --all -- --check
(cd firmware && cargo fmt -- --check)
# tests/firmware.rs runs scripts/firmware.sh, which installs the thumbv7em-none-eabihf target,
# qemu-system-arm and binutils-arm-none-eabi when they are missing.
# The `suite` profile (Cargo.toml: the release profile's optimisation, without its fat LTO):
# the closed-loop tests solve tens of thousands of QPs. The `osqp` feature adds OSQP to the
# benchmark (and builds its C sources: the reason for cmake above).
cargo test --profile suite --workspace --all-targets --features mca/osqp
cargo test --profile suite --workspace --doc --features mca/osqp
