#!/usr/bin/env python3
"""One word signed in several languages by one model, one row per language and one column per
letter (each letter's middle frame): the README's picture of the 19-language model.

    python3 scripts/language_frames.py --text Roma --languages ase ise --out docs/img/roma-ase-ise.png

Frames come from `host-tools sign --model MODEL --language L --text WORD --json --png-dir DIR --out X.gif`
(the int8 device decoder, the same IK and renderer as every GIF); the letters and where each
starts are the report's. Needs Pillow.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

ROOT = Path(__file__).resolve().parents[1]


def letter_frames(host: Path, model: Path, language: str, text: str, size: str, tmp: Path) -> list:
    """(letter, PIL image of its middle frame) for each letter of `text` signed in `language`."""
    pngs = tmp / language
    r = subprocess.run(
        [host, "sign", "--model", model, "--language", language, "--text", text, "--json",
         "--png-dir", pngs, "--size", size, "--out", tmp / f"{language}.gif"],
        capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"host-tools sign --language {language} failed:\n{r.stderr}")
    report = json.loads(r.stdout)
    letters = report["letters"]
    # A letter lasts until the next one starts; the last until the word's decoded frames end
    # (the rest pose after it is not the letter).
    ends = [l["frame"] for l in letters[1:]]
    ends.append(round(report["decoded_frames"] * report["fps"] / report["model_fps"]))
    out = []
    for l, end in zip(letters, ends):
        mid = (l["frame"] + max(end, l["frame"] + 1) - 1) // 2
        out.append((l["letter"], Image.open(pngs / f"frame_{mid:04d}.png").convert("RGB")))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--text", required=True)
    p.add_argument("--languages", nargs="+", required=True, help="signed-language codes, one row each")
    p.add_argument("--model", type=Path, default=ROOT / "models" / "multi.stgt")
    p.add_argument("--host-tools", type=Path, default=ROOT / "target" / "release" / "host-tools")
    p.add_argument("--size", default="240x240", help="each frame, WxH")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = [(lang, letter_frames(a.host_tools, a.model, lang, a.text, a.size, Path(tmp)))
                for lang in a.languages]
    w, h = rows[0][1][0][1].size
    label, caption = 48, 20
    cols = max(len(r) for _, r in rows)
    sheet = Image.new("RGB", (label + cols * w, len(rows) * (h + caption)), "white")
    draw = ImageDraw.Draw(sheet)
    for i, (lang, frames) in enumerate(rows):
        y = i * (h + caption)
        draw.text((6, y + h // 2), lang, fill="black")
        for j, (letter, img) in enumerate(frames):
            sheet.paste(img, (label + j * w, y))
            draw.text((label + j * w + w // 2 - 4, y + h + 4), letter, fill="black")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(a.out)
    print(f"wrote {a.out} ({sheet.size[0]}x{sheet.size[1]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
