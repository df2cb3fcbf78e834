#!/usr/bin/env bash
# Builds the C firmware (examples/c/firmware: mca's C API in f32, no C library) for the
# Cortex-M4F with Debian's arm-none-eabi-gcc, links it with libmca_capi.a built for
# thumbv7em-none-eabihf (features f32 and panic-handler, N = 25 and 40), runs it on QEMU's
# mps2-an386 with semihosting and writes
#   target/c-firmware/output.txt   what it printed (one line per step)
#   target/c-firmware/size.txt     arm-none-eabi-size of the ELF
# Installs what it needs (Rust target, gcc-arm-none-eabi, qemu-system-arm) if missing.
set -euo pipefail
cd "$(dirname "$0")/.."

rustup target add thumbv7em-none-eabihf >/dev/null 2>&1 || true
need=()
command -v arm-none-eabi-gcc >/dev/null || need+=(gcc-arm-none-eabi)
command -v qemu-system-arm >/dev/null || need+=(qemu-system-arm)
if [ ${#need[@]} -gt 0 ]; then
    SUDO=""
    [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get install -y --no-install-recommends "${need[@]}" >/dev/null 2>&1 \
        || { $SUDO apt-get update >/dev/null \
            && $SUDO apt-get install -y --no-install-recommends "${need[@]}" >/dev/null; }
fi

MCA_CAPI_HORIZONS=25,40 cargo build --release --quiet -p mca-capi \
    --target thumbv7em-none-eabihf --features f32,panic-handler
lib=target/thumbv7em-none-eabihf/release/libmca_capi.a
out=target/c-firmware
mkdir -p "$out"
src=examples/c/firmware
# -ffp-contract=off: no fused multiply-add, so the loop rounds as the Rust loop does.
arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 \
    -std=c11 -O2 -Wall -Wextra -Werror -ffp-contract=off -ffreestanding -nostdlib \
    -DMCA_F32 -Icapi/include -T "$src/link.ld" -Wl,--gc-sections -Wl,--no-warn-execstack \
    "$src/startup.c" "$src/main.c" "$lib" -lgcc -o "$out/firmware.elf"
arm-none-eabi-size "$out/firmware.elf" > "$out/size.txt"
timeout 600 qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
    -semihosting-config enable=on,target=native -kernel "$out/firmware.elf" > "$out/output.txt"
grep -q '^done$' "$out/output.txt"
echo "c_firmware: $(grep -c '^step' "$out/output.txt") steps run on qemu mps2-an386; see $out/"
