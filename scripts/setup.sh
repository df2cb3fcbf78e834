#!/usr/bin/env bash
# Installs what the tests build beyond Rust: Debian's cmake, for the bundled C sources of
# OSQP 0.6 (the comparison solver of `mca bench`, the `osqp` feature, which scripts/test.sh
# enables; the product itself needs no C toolchain). Source it: it also exports
# CMAKE_POLICY_VERSION_MINIMUM, which CMake 4 needs for OSQP's old minimum version.
if ! command -v cargo >/dev/null; then
    echo "mca: cargo not found: install Rust with rustup first (https://rustup.rs)" >&2
    return 1 2>/dev/null || exit 1
fi
if ! command -v cmake >/dev/null; then
    if command -v apt-get >/dev/null; then
        SUDO=""
        [ "$(id -u)" -ne 0 ] && SUDO="sudo"
        $SUDO apt-get install -y cmake >/dev/null 2>&1 \
            || { $SUDO apt-get update >/dev/null && $SUDO apt-get install -y cmake >/dev/null; }
    else
        echo "mca: cmake not found and no apt-get: install cmake first" >&2
        return 1 2>/dev/null || exit 1
    fi
fi
export CMAKE_POLICY_VERSION_MINIMUM=3.5
