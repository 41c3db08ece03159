#!/usr/bin/env python3
"""Check that .pose files written by host-tools load in pose-format's own reader with identical values.

CI invocation (.ci/run, from the repository root, after `python3 -m pip install pose-format`; CI skips
this step with a loud message only if PyPI is unreachable):

    python3 .ci/check_pose_python.py

Without --host-tools the script first runs `cargo build --release -p host-tools` (a no-op when it is
built) and uses ${CARGO_TARGET_DIR:-target}/release/host-tools.

For every real clip under tests/fixtures/lexicon/ it runs `host-tools pose convert CLIP --out TMP.pose`
(our v0.2 writer, 50-joint layout), and it builds a three-word corpus from those clips with
`host-tools data build`; it reads each clip, each converted file and each corpus sample with
pose-format's Python reader and with ours (`host-tools pose info FILE --dump-json -`); it also signs
a short text with `host-tools sign --pose` (the bundled int8 model and avatar) and checks that
pose-format reads the 50-joint sequence it writes. It compares
the header (version, canvas, component names, formats, point names, limbs, colours) and every data
and confidence value exactly (float32 equality, NaN equal to NaN). Extra .pose files given as arguments (e.g. a data set's samples, or
pose-format's conformance inputs) are compared too, without converting. Exits 1 on any mismatch,
2 when pose-format is not installed.
"""

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile

try:
    import numpy as np
    from pose_format import Pose
except ImportError as e:  # pragma: no cover - environment problem, not a mismatch
    print(f"check_pose_python: pose-format is not installed ({e}); run `pip install pose-format`", file=sys.stderr)
    sys.exit(2)

ROOT = pathlib.Path(__file__).resolve().parent.parent


def ours(host_tools: str, path: pathlib.Path) -> dict:
    out = subprocess.run(
        [host_tools, "pose", "info", str(path), "--dump-json", "-"],
        check=True, capture_output=True, text=True,
    ).stdout
    # The dump is the last line; the human-readable summary comes first.
    return json.loads(out.strip().splitlines()[-1])


def floats(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=np.float32)


def differing(a: np.ndarray, b: np.ndarray) -> int:
    """How many values differ (NaN equals NaN); every value when the sizes differ."""
    if a.shape != b.shape:
        return max(a.size, b.size)
    return int(np.sum(~((a == b) | (np.isnan(a) & np.isnan(b)))))


def compare(host_tools: str, path: pathlib.Path) -> list:
    problems = []
    mine = ours(host_tools, path)
    pose = Pose.read(path.read_bytes())
    h = pose.header

    def check(what, theirs, our):
        if theirs != our:
            problems.append(f"{what}: pose-format {theirs!r}, host-tools {our!r}")

    check("version", round(float(h.version), 3), float(mine["version"]))
    check("canvas", (h.dimensions.width, h.dimensions.height, h.dimensions.depth),
          (mine["width"], mine["height"], mine["depth"]))
    check("components", len(h.components), len(mine["components"]))
    for c, m in zip(h.components, mine["components"]):
        check(f"{c.name} name", c.name, m["name"])
        check(f"{c.name} format", c.format, m["format"])
        check(f"{c.name} points", list(c.points), m["points"])
        check(f"{c.name} limbs", [tuple(map(int, l)) for l in c.limbs], [tuple(l) for l in m["limbs"]])
        check(f"{c.name} colors", [tuple(map(int, x)) for x in c.colors], [tuple(x) for x in m["colors"]])
    frames, people, points, dims = pose.body.data.shape
    check("shape", (frames, people, points, dims), (mine["frames"], mine["people"], mine["points"], mine["dims"]))
    check("fps", float(np.float32(pose.body.fps)), float(np.float32(mine["fps"])))
    data = np.asarray(pose.body.data.data, dtype=np.float32).reshape(-1)
    conf = np.asarray(pose.body.confidence, dtype=np.float32).reshape(-1)
    for what, theirs, our in (("data", data, mine["data"]), ("confidence", conf, mine["confidence"])):
        n = differing(theirs, floats(our))
        if n:
            problems.append(f"{what}: {n} of {theirs.size} values differ")
    return problems


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--host-tools", help="path to a built host-tools binary (default: build it with cargo)")
    ap.add_argument("--fixtures", default=str(ROOT / "tests/fixtures/lexicon"),
                    help="directory searched recursively for real clips to convert")
    ap.add_argument("extra", nargs="*", type=pathlib.Path, help="more .pose files to compare as they are")
    args = ap.parse_args()

    if args.host_tools is None:
        subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "host-tools"], check=True, cwd=ROOT)
        target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
        args.host_tools = str((ROOT / target / "release" / "host-tools").resolve())

    clips = sorted(pathlib.Path(args.fixtures).rglob("*.pose"))
    if not clips:
        print(f"check_pose_python: no .pose clips under {args.fixtures}", file=sys.stderr)
        return 1
    failed = 0
    checked = 0
    with tempfile.TemporaryDirectory() as tmp:
        targets = []
        for clip in clips:
            out = pathlib.Path(tmp) / (clip.stem + ".50.pose")
            subprocess.run([args.host_tools, "pose", "convert", str(clip), "--out", str(out)],
                           check=True, capture_output=True)
            targets += [clip, out]
        # A tiny corpus from the German fixture letters (A, B, C, ß): `data build` output must load too.
        words = pathlib.Path(tmp) / "words.txt"
        words.write_text("Abc\nCab\nBaß\n", encoding="utf-8")
        subprocess.run([args.host_tools, "data", "build", "--lexicon", args.fixtures, "--words", str(words),
                        "--out", str(pathlib.Path(tmp) / "set"), "--split", "0.34,0.33,0.33",
                        "--speed-jitter", "0.1", "--scale-jitter", "0.05"],
                       check=True, capture_output=True)
        targets += sorted((pathlib.Path(tmp) / "set").rglob("*.pose"))
        # `sign --pose`: the sequence the GIF of `sign` is drawn from.
        signed = pathlib.Path(tmp) / "sign.pose"
        subprocess.run([args.host_tools, "sign", "--text", "Gleis drei Berlin", "--size", "64x48",
                        "--model", str(ROOT / "models/default.stgt"), "--avatar", str(ROOT / "assets/avatar.stga"),
                        "--out", str(pathlib.Path(tmp) / "sign.gif"), "--pose", str(signed)],
                       check=True, capture_output=True)
        shape = Pose.read(signed.read_bytes()).body.data.shape
        if shape[0] < 1 or shape[1:] != (1, 50, 3):
            print(f"MISMATCH {signed.name}: pose-format reads shape {shape}, expected (frames, 1, 50, 3)")
            failed += 1
        targets.append(signed)
        for path in targets + list(args.extra):
            problems = compare(args.host_tools, path)
            checked += 1
            status = "ok" if not problems else "MISMATCH"
            print(f"{status:8} {path.name}")
            for p in problems:
                print(f"         {p}")
            failed += bool(problems)
    print(f"check_pose_python: {checked - failed}/{checked} files identical in pose-format and host-tools")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
