#!/usr/bin/env python3
"""The README's pictures of `sign --text BERLIN`, each one frame of the GIF itself (so what the
README shows is what a screen shows, palette included):

- docs/img/sign-berlin.png: the middle frame of the letter B, default avatar, 320x240;
- docs/img/sign-berlin-l-{default,male,lod2,640}.png: the middle frame of the letter L with the
  default avatar, the male avatar of README's `import-avatar` line, at `--lod 2`, and at 640x480;
- docs/img/sign-caption-{gsg,jos}.png: `--caption`, the L of "Berlin Hbf" and the meem of
  Jordanian "عمان" (Amman) with the 19-language model.

    python3 scripts/readme_pictures.py

Builds host-tools; the male avatar needs `pip` and network once (import-avatar fetches anny).
Needs Pillow.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
HOST = ROOT / "target" / "release" / "host-tools"


def run(*args) -> str:
    r = subprocess.run([str(a) for a in args], capture_output=True, text=True, cwd=ROOT)
    if r.returncode != 0:
        sys.exit(f"{' '.join(map(str, args))} failed:\n{r.stderr}")
    return r.stdout


def letter_frame(gif: Path, report: dict, letter: str) -> Image.Image:
    """The GIF frame in the middle of `letter`'s span (it lasts until the next letter starts)."""
    letters = report["letters"]
    k = next(i for i, l in enumerate(letters) if l["letter"] == letter)
    start = letters[k]["frame"]
    end = letters[k + 1]["frame"] if k + 1 < len(letters) else report["frames"]
    im = Image.open(gif)
    im.seek((start + end) // 2)
    return im.convert("RGB")


def main() -> None:
    run("cargo", "build", "-q", "--release", "-p", "host-tools")
    img = ROOT / "docs" / "img"
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        male = tmp / "male.stga"
        run(HOST, "import-avatar", "--body", "male", "--skin", "tan", "--shirt", "#7a2e2e", "--out", male)
        multi = ["--model", "models/multi.stgt", "--language", "jos"]
        shots = [
            ("sign-berlin.png", "BERLIN", "B", []),
            ("sign-berlin-l-default.png", "BERLIN", "L", []),
            ("sign-berlin-l-male.png", "BERLIN", "L", ["--avatar", male]),
            ("sign-berlin-l-lod2.png", "BERLIN", "L", ["--lod", "2"]),
            ("sign-berlin-l-640.png", "BERLIN", "L", ["--size", "640x480"]),
            ("sign-caption-gsg.png", "Berlin Hbf", "L", ["--caption"]),
            ("sign-caption-jos.png", "عمان", "م", ["--caption", *multi]),
        ]
        for name, text, letter, extra in shots:
            gif = tmp / (name + ".gif")
            report = json.loads(run(HOST, "sign", "--text", text, "--json", "--out", gif, *extra))
            letter_frame(gif, report, letter).save(img / name, optimize=True)
            print(f"wrote docs/img/{name} ({letter} of {text}{' ' + ' '.join(map(str, extra)) if extra else ''})")


if __name__ == "__main__":
    main()
