#!/usr/bin/env bash
# Sets up a fresh machine (scripts/setup.sh) and runs `mca` with the given arguments, e.g.
#   scripts/run.sh simulate --scenario step --algorithm fs --horizon 40 --solver generated --out out/step
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup.sh
cargo run --release --quiet -- "$@"
