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

cargo fmt --all -- --check
# Release profile: the closed-loop tests solve tens of thousands of QPs.
cargo test --release --workspace --all-targets
cargo test --release --workspace --doc
