#!/usr/bin/env bash
# Builds the C examples against mca's C API with the system C compiler:
#   target/c/step_loop             examples/c/step_loop.c linked with libmca_capi.a
#   target/c/step_loop_no_malloc   the same, with examples/c/no_malloc.c failing every malloc
#   target/c/bad_calls             examples/c/bad_calls.c: invalid arguments get a result
#   target/c/allocates             the harness's control: a program that allocates (exits 3)
# Usage: scripts/c_example.sh   (then e.g. target/c/step_loop fs 40 1500 0 1)
# CC overrides the compiler (default cc); installs gcc from Debian when there is none.
# The examples link the f64 library built from this tree's tuning file.
set -euo pipefail
cd "$(dirname "$0")/.."

CC=${CC:-cc}
if ! command -v "$CC" >/dev/null; then
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get install -y gcc >/dev/null 2>&1 \
        || { $SUDO apt-get update >/dev/null && $SUDO apt-get install -y gcc >/dev/null; }
fi
# MCA_CAPI_LIB names a libmca_capi.a built already (the tests pass the one cargo test built
# beside them, which a separate `cargo build -p mca-capi` would build again).
lib=${MCA_CAPI_LIB:-}
if [ -z "$lib" ]; then
    cargo build --release --quiet -p mca-capi
    lib=target/release/libmca_capi.a
fi
# What the Rust standard library in the staticlib links against (rustc --print
# native-static-libs on Linux).
native="-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc"
# -ffp-contract=off: no fused multiply-add, so the C loop rounds as the Rust loop does.
flags="-std=c11 -O2 -Wall -Wextra -Werror -ffp-contract=off -Icapi/include"
out=target/c
mkdir -p "$out"
$CC $flags examples/c/step_loop.c "$lib" $native -o "$out/step_loop"
$CC $flags examples/c/step_loop.c examples/c/no_malloc.c "$lib" $native -o "$out/step_loop_no_malloc"
$CC $flags examples/c/bad_calls.c "$lib" $native -o "$out/bad_calls"
$CC $flags examples/c/allocates.c examples/c/no_malloc.c -o "$out/allocates"
echo "c_example: built step_loop, step_loop_no_malloc, bad_calls and allocates in $out"
