#!/usr/bin/env bash
# Builds the freestanding proof, runs it, and checks the ELF for any trace of libc. Called by .ci/run.
#
# What "no libc" means here, each checked below:
# - the file is a static, non-PIE executable (ELF type EXEC) with no PT_INTERP and no dynamic section,
#   so no loader and no shared library can ever be mapped in;
# - it has no undefined symbols (`nm -u` is empty), so nothing is resolved from outside;
# - none of its symbols comes from glibc (`__libc_*`, `_IO_*`, `_dl_*`, `__errno_location`, `malloc`,
#   GLIBC version tags); memcpy & co. are ours (mem/), which `nm` shows as defined in .text if used.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bin="${CARGO_TARGET_DIR:-$here/target}/release/stgt-freestanding"

cargo test --release --manifest-path "$here/Cargo.toml" -p stgt-freestanding-mem
cargo build --release --manifest-path "$here/Cargo.toml"

fail() {
    echo "check.sh: $*" >&2
    exit 1
}

echo "size: $(stat -c %s "$bin") bytes (file), sections:"
size "$bin"

readelf -h "$bin" | grep -q 'Type:[[:space:]]*EXEC' || fail "not a non-PIE executable: $(readelf -h "$bin" | grep Type:)"
! readelf -lW "$bin" | grep -q INTERP || fail "has a PT_INTERP (dynamic loader)"
readelf -d "$bin" | grep -q 'no dynamic section' || fail "has a dynamic section"
undefined="$(nm -u "$bin")"
[ -z "$undefined" ] || fail "undefined symbols: $undefined"
libc="$(nm "$bin" | grep -E ' (__libc_|_IO_|_dl_|__errno_location|malloc|free|GLIBC)' || true)"
[ -z "$libc" ] || fail "libc symbols present: $libc"
echo "no libc: EXEC type, no PT_INTERP, no dynamic section, no undefined symbols, no glibc symbols"

# Exit status 0 is the proof; the binary prints its own summary or the typed error it hit.
out="$("$bin")" || fail "binary exited with status $?"
echo "$out"
# The real decoder must have produced frames of the embedded word.
decoded="$(echo "$out" | sed -n 's/.* \([0-9][0-9]*\) frames decoded.*/\1/p')"
[ "${decoded:-0}" -ge 1 ] || fail "the int8 decoder produced ${decoded:-no} frames (want >= 1)"
# The avatar frame must show the avatar: the upper body at 320x240 covers ~18,500 pixels; an empty,
# clipped or mis-framed frame would cover far fewer.
covered="$(echo "$out" | sed -n 's/.* \([0-9][0-9]*\) pixels covered.*/\1/p')"
[ "${covered:-0}" -gt 10000 ] || fail "avatar frame covers ${covered:-no} pixels (want > 10000)"
# The captioned frame must have been drawn from the embedded font.
echo "$out" | grep -q "captioned frame ok" || fail "no captioned frame"
