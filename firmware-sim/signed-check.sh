#!/usr/bin/env bash
# Signed updates end to end on the host (issue 25): an operator key from `host-tools keygen`, model
# and avatar files sealed with `host-tools seal`, and firmware-sim built with that key as a firmware
# is (STGT_TRUSTED_KEY), updating a simulated flash image through its A/B slots. Each refusal must
# name its reason, and the device must keep booting the newest verified pair. Called by .ci/run.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
target="${CARGO_TARGET_DIR:-target}"
cargo build -q --release -p host-tools
host_tools="$target/release/host-tools"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

"$host_tools" keygen --out "$work/operator"
"$host_tools" keygen --out "$work/other" >/dev/null
[ "$(stat -c %a "$work/operator.key")" = 600 ] || { echo "signed-check: the secret key is not mode 0600" >&2; exit 1; }
for v in 1 2 3; do
    "$host_tools" seal models/default.stgt --key "$work/operator.key" --content-version "$v" --out "$work/model-$v.stgt"
    "$host_tools" seal assets/avatar.stga --key "$work/operator.key" --content-version "$v" --out "$work/avatar-$v.stga"
done
"$host_tools" seal models/default.stgt --key "$work/other.key" --content-version 9 --out "$work/model-other.stgt" >/dev/null
# One payload byte changed after sealing, its CRC mended: only the signature can tell.
python3 - "$work/model-3.stgt" "$work/model-changed.stgt" <<'PY'
import struct, sys, zlib
b = bytearray(open(sys.argv[1], "rb").read())
b[14 + 500] ^= 0x01
n = struct.unpack_from("<I", b, 6)[0]
struct.pack_into("<I", b, 10, zlib.crc32(bytes(b[14:14 + n])))
open(sys.argv[2], "wb").write(b)
PY

# The device build: the key is a constant compiled in, so it gets a target dir of its own.
STGT_TRUSTED_KEY="$(cat "$work/operator.pub")" CARGO_TARGET_DIR="$target/keyed" \
    cargo build -q --release -p firmware-sim
device="$target/keyed/release/firmware-sim"
flash="$work/flash.img"

# expect STATUS PATTERN -- ARGS...: runs the keyed device, checks its exit status and one line.
expect() {
    local want_rc="$1" pattern="$2"
    shift 3
    local out rc=0
    out="$("$device" "$@" 2>&1)" || rc=$?
    echo "$out"
    [ "$rc" -eq "$want_rc" ] || { echo "signed-check: exit $rc, expected $want_rc: $*" >&2; exit 1; }
    grep -q -- "$pattern" <<<"$out" || { echo "signed-check: no line matching '$pattern': $*" >&2; exit 1; }
}
up() { echo "-- update: $*"; }
up model-1 + avatar-1
expect 0 "committed slot 0" -- update --flash "$flash" --model "$work/model-1.stgt" --avatar "$work/avatar-1.stga"
up model-2 + avatar-2
expect 0 "committed slot 1" -- update --flash "$flash" --model "$work/model-2.stgt" --avatar "$work/avatar-2.stga"
up "model-1 (downgrade) + avatar-1"
expect 1 "content version 1 is older than 2" -- update --flash "$flash" --model "$work/model-1.stgt" --avatar "$work/avatar-1.stga"
up "another key's model + avatar-3"
expect 1 "not by this device's key" -- update --flash "$flash" --model "$work/model-other.stgt" --avatar "$work/avatar-3.stga"
up "a changed model + avatar-3"
expect 1 "signature does not match" -- update --flash "$flash" --model "$work/model-changed.stgt" --avatar "$work/avatar-3.stga"
up "the unsigned bundled model + avatar-3"
expect 1 "not signed" -- update --flash "$flash" --model models/default.stgt --avatar "$work/avatar-3.stga"
up "model-3 + avatar-3, power cut after 400,000 bytes"
expect 1 "power cut" -- update --flash "$flash" --model "$work/model-3.stgt" --avatar "$work/avatar-3.stga" --cut-after 400000
expect 0 "slot 1 (record sequence 2): model signed by key .*, content version 2" -- boot --flash "$flash"
up "model-3 + avatar-3, again"
expect 0 "committed slot 0 (record sequence 3)" -- update --flash "$flash" --model "$work/model-3.stgt" --avatar "$work/avatar-3.stga"
expect 0 "content version 3" -- boot --flash "$flash"
# The profile report loads the model the same way.
expect 0 "signed files only" -- --profile imxrt1170 --model "$work/model-3.stgt"
expect 1 "not signed" -- --profile imxrt1170 --model models/default.stgt
echo "signed-check: passed"
