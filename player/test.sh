#!/usr/bin/env bash
# The player's headless-browser test: installs its npm packages from package-lock.json and
# Debian's chromium (if missing), validates FILE.glb with the glTF-Validator, then plays it in
# headless Chromium and checks the avatar is drawn and moves (test.mjs).
# Usage: player/test.sh FILE.glb [OUT_DIR]. Exit 0 pass, 1 fail, 77 skipped (no chromium).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
glb="$(realpath "${1:?usage: player/test.sh FILE.glb [OUT_DIR]}")"
out="${2:-$here/test-out}"
(cd "$here" && npm ci --no-audit --no-fund --loglevel=error)
node "$here/validate.mjs" "$glb"
chromium="${CHROMIUM:-/usr/bin/chromium}"
if [ ! -x "$chromium" ]; then
  if ! { apt-get update -qq && apt-get install -y -qq chromium; } >/dev/null 2>&1 || [ ! -x "$chromium" ]; then
    echo "SKIPPED: player browser test: no chromium at $chromium and apt-get could not install it" >&2
    exit 77
  fi
fi
CHROMIUM="$chromium" node "$here/test.mjs" "$glb" "$out"
