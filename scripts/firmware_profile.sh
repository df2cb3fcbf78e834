#!/usr/bin/env bash
# Instructions per function of the firmware's loop on QEMU (mps2-an386, -icount shift=0):
# runs the ELF that scripts/firmware.sh built with QEMU's translation-block trace piped into
# scripts/firmware_profile.py, which prints the functions by instructions executed and the
# call sites of library memory copies. A few minutes (the trace is several GB, never stored).
# Usage: scripts/firmware.sh && scripts/firmware_profile.sh [TOP] [--lines]
set -euo pipefail
cd "$(dirname "$0")/.."
elf=firmware/target/thumbv7em-none-eabihf/release/mca-firmware
[ -f "$elf" ] || { echo "no $elf: run scripts/firmware.sh first" >&2; exit 2; }
fifo=$(mktemp -u)
mkfifo "$fifo"
trap 'rm -f "$fifo"' EXIT
python3 scripts/firmware_profile.py "$elf" "${1:-25}" ${2:-} < "$fifo" &
reader=$!
timeout 1800 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
    -icount shift=0 -semihosting-config enable=on,target=native \
    -d in_asm,exec,nochain -D "$fifo" -kernel "$elf" > /dev/null
wait "$reader"
