#!/usr/bin/env bash
# Builds the Cortex-M7 images (the default model's, the joint-token STGT's, the signature check's)
# and runs them under QEMU's mps2-an500 (Cortex-M7) with -icount shift=0, printing instruction counts
# per decoded and per drawn frame and per signature check. Called by .ci/run; `firmware-sim --qemu` runs the images it built. Exit status 0: counted; 1: the image failed; 77: skipped
# because the target or QEMU is missing (said loudly; nothing depends on it).
#
# `run.sh --ops` instead builds both model images with stgt-core's `op-profile` feature (in their
# own target directory, so the counted images stay as they are) and prints the instructions per
# frame of every decoder and draw operation (docs/BUDGETS.md, "Where the instructions go").
# `run.sh --alternatives` counts micromath's and fixed's versions of the core's sqrt and skinning
# blend (docs/BUDGETS.md, "micromath and fixed").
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

qemu() {
    timeout 300 qemu-system-arm -M mps2-an500 -cpu cortex-m7 -nographic -monitor none -serial none \
        -semihosting-config enable=on,target=native -icount shift=0 -kernel "$1" 2>&1
}

if [ "${1:-}" = "--alternatives" ]; then
    cargo build --release --manifest-path "$here/Cargo.toml" --target "$target" \
        --features alternatives --bin stgt-m7-alternatives
    qemu "${CARGO_TARGET_DIR:-$here/target}/$target/release/stgt-m7-alternatives"
    exit 0
fi

if [ "${1:-}" = "--ops" ]; then
    ops_dir="${CARGO_TARGET_DIR:-$here/target}/op-profile"
    cargo build --release --manifest-path "$here/Cargo.toml" --target "$target" \
        --features op-profile --target-dir "$ops_dir" --bin stgt-m7 --bin stgt-m7-joint
    for elf in "$ops_dir/$target/release/stgt-m7" "$ops_dir/$target/release/stgt-m7-joint"; do
        echo "== $elf (op-profile: each span adds its own ~dozen instructions)"
        qemu "$elf" | grep -E '^stgt-m7 (ops|counts)'
    done
    exit 0
fi

cargo build --release --manifest-path "$here/Cargo.toml" --target "$target"
out="${CARGO_TARGET_DIR:-$here/target}/$target/release"

# One image per bundled model. -icount shift=0: one instruction = 1 ns of virtual time, which
# SysTick counts. Semihosting is the console (on QEMU's stderr) and the exit; a hung image is
# stopped by the timeout.
for elf in "$out/stgt-m7" "$out/stgt-m7-joint"; do
    echo "== $elf"
    size "$elf" 2>/dev/null || true
    qemu "$elf"
done

# The signature check before a model is parsed (src/verify.rs): the sealed default model loads, a
# changed, foreign or older one is refused (the image exits 1 otherwise), each counted; the code
# size of the image minus its baseline's (the same without the check) is the verifier's flash.
for elf in "$out/stgt-m7-verify" "$out/stgt-m7-verify-baseline"; do
    echo "== $elf"
    qemu "$elf"
done
if command -v size >/dev/null; then
    with="$(size "$out/stgt-m7-verify" | awk 'NR == 2 { print $1 }')"
    without="$(size "$out/stgt-m7-verify-baseline" | awk 'NR == 2 { print $1 }')"
    echo "stgt-m7-verify: verifier flash $((with - without)) bytes (text $with with, $without without)"
fi
