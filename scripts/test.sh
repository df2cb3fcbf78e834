#!/usr/bin/env bash
# Installs what the tests need on a fresh machine, then runs the whole test suite.
# Usage: scripts/test.sh   (from anywhere; exits non-zero on any failure)
set -euo pipefail
cd "$(dirname "$0")/.."

# The Rust toolchain is the machine's (rustup); rustfmt checks formatting.
if ! command -v cargo >/dev/null; then
    echo "scripts/test.sh: cargo not found: install Rust with rustup first" >&2
    exit 1
fi
rustup component add rustfmt >/dev/null 2>&1 || true

# OSQP 0.6 (the comparison solver of `mca bench`) builds its bundled C sources with cmake.
if ! command -v cmake >/dev/null; then
    if command -v apt-get >/dev/null; then
        SUDO=""
        [ "$(id -u)" -ne 0 ] && SUDO="sudo"
        $SUDO apt-get install -y cmake >/dev/null 2>&1 \
            || { $SUDO apt-get update >/dev/null && $SUDO apt-get install -y cmake >/dev/null; }
    else
        echo "scripts/test.sh: cmake not found and no apt-get: install cmake first" >&2
        exit 1
    fi
fi
# CMake 4 dropped compatibility with the bundled OSQP's minimum version; this restores it.
export CMAKE_POLICY_VERSION_MINIMUM=3.5

cargo fmt --all -- --check
(cd firmware && cargo fmt -- --check)
# tests/firmware.rs runs scripts/firmware.sh, which installs the thumbv7em-none-eabihf target,
# qemu-system-arm and binutils-arm-none-eabi when they are missing.
# Release profile: the closed-loop tests solve tens of thousands of QPs.
cargo test --release --workspace --all-targets
cargo test --release --workspace --doc
