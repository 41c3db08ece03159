#!/usr/bin/env bash
# Builds the Cortex-M7 image and runs it under QEMU's mps2-an500 (Cortex-M7) with -icount shift=0,
# printing instruction counts per decoded and per drawn frame. Called by .ci/run and by
# `firmware-sim --qemu`'s instructions. Exit status 0: counted; 1: the image failed; 77: skipped
# because the target or QEMU is missing (said loudly; nothing depends on it).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
target=thumbv7em-none-eabihf

skip() {
    echo "m7/run.sh: SKIPPED: $*" >&2
    exit 77
}

rustup target list --installed 2>/dev/null | grep -qx "$target" ||
    skip "Rust target $target is not installed (rustup target add $target)"
command -v qemu-system-arm >/dev/null ||
    skip "qemu-system-arm is not installed (apt-get install qemu-system-arm)"

cargo build --release --manifest-path "$here/Cargo.toml" --target "$target"
elf="${CARGO_TARGET_DIR:-$here/target}/$target/release/stgt-m7"
size "$elf" 2>/dev/null || true

# -icount shift=0: one instruction = 1 ns of virtual time, which SysTick counts. Semihosting is the
# console and the exit; a hung image is stopped by the timeout.
timeout 300 qemu-system-arm -M mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial none \
    -semihosting-config enable=on,target=native -icount shift=0 -kernel "$elf"
