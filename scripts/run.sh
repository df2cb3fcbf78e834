#!/usr/bin/env bash
# Runs `mca` with the given arguments (it is all Rust: cargo is the only requirement), e.g.
#   scripts/run.sh simulate --scenario step --algorithm fs --horizon 40 --solver generated --out out/step
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cargo >/dev/null; then
    echo "mca: cargo not found: install Rust with rustup first (https://rustup.rs)" >&2
    exit 1
fi
cargo run --release --quiet -- "$@"
