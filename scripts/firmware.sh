#!/usr/bin/env bash
# Builds the firmware for the Cortex-M4F (thumbv7em-none-eabihf), runs it on QEMU's mps2-an386
# with semihosting and -icount, and writes what it printed and its section sizes:
#   target/firmware/output.txt   one line per step (commands, status, iterations, SysTick ticks,
#                                work units), unbudgeted (`step`) and budgeted (`budgeted`)
#   target/firmware/size.txt     arm-none-eabi-size of the ELF
# Installs what it needs (Rust target, qemu-system-arm, binutils-arm-none-eabi) if missing.
# With MCA_FIRMWARE_SOLVERS set (a file written by mca_codegen::device::source, as the tests
# do), the firmware includes it instead of building the generator for its build script.
set -euo pipefail
cd "$(dirname "$0")/.."

rustup target add thumbv7em-none-eabihf >/dev/null 2>&1 || true
need=()
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
command -v arm-none-eabi-size >/dev/null || need+=(binutils-arm-none-eabi)
if [ ${#need[@]} -gt 0 ]; then
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get install -y "${need[@]}" >/dev/null 2>&1 \
        || { $SUDO apt-get update >/dev/null && $SUDO apt-get install -y "${need[@]}" >/dev/null; }
fi

out=target/firmware
mkdir -p "$out"
if [ -n "${MCA_FIRMWARE_SOLVERS:-}" ]; then
    (cd firmware && cargo build --release --quiet --no-default-features)
else
    (cd firmware && cargo build --release --quiet)
fi
elf=firmware/target/thumbv7em-none-eabihf/release/mca-firmware
arm-none-eabi-size "$elf" > "$out/size.txt"
# -icount shift=0: every instruction takes 1 ns of virtual time, so SysTick ticks count
# instructions (the firmware calibrates the ratio on a loop of known length).
timeout 600 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
    -icount shift=0 -semihosting-config enable=on,target=native \
    -kernel "$elf" > "$out/output.txt"
grep -q '^done$' "$out/output.txt"
echo "firmware: $(grep -cE '^(step|budgeted) ' "$out/output.txt") steps run on qemu mps2-an386; see $out/"
