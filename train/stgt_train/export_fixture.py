"""Writes the fixture that holds host-tools' Rust port of the letter recogniser to this package.

`tests/fixtures/backtranslate/` gets:

- `recogniser/`: a recogniser checkpoint (`config.json`, `model.safetensors`, exactly as
  `recognise.save` writes them) with small random weights: width 8, hidden 6, kernel 3, five letters,
  random standardisation buffers and fallback points;
- `cases.json`: three short 50-joint input sequences (one of a single frame; masked joints, a NaN
  coordinate and a used joint never known, so every branch of `recognise.clean` runs), each with the
  log-probabilities PyTorch computes for it alone (a batch of one: no padding enters the convolutions)
  and the letters greedy decoding reads; and a corpus of hypothesis/reference letter sequences with
  the scores `metrics.scores` gives them.

The Rust tests (`host-tools/tests/backtranslate.rs`) compare against these numbers. Regenerate with

    cd train && PYTHONPATH=. python -m stgt_train.export_fixture --out ../tests/fixtures/backtranslate
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import torch

from . import metrics, recognise
from .model import JOINTS

VOCAB = ["A", "B", "C", "Ä", "ß"]
SEED = 12
#: Hypothesis / reference pairs for the metric check: exact, substitutions, a repeated letter,
#: an insertion, a short hypothesis (brevity penalty over the corpus), an empty one, multi-character
#: tokens.
METRIC_CORPUS = [
    ("BERLIN", "BERLIN"),
    ("BONN", "BERN"),
    ("KIEL", "KOELN"),
    ("AAAB", "AB"),
    ("ULM", "ULMEN"),
    ("", "ESSEN"),
    ("HAMBURG", "HAMBURG"),
    ("GIEßEN", "GIESEN"),
]


def _tokens(word: str) -> list[str]:
    return list(word)


def _sequences(rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """(frames (T, 50, 3), confidence (T, 50)) for T = 1, 6, 11, with unknown values."""
    out = []
    for t in (1, 6, 11):
        frames = rng.normal(0.0, 0.4, (t, JOINTS, 3)).astype(np.float32)
        conf = np.ones((t, JOINTS), np.float32)
        out.append((frames, conf))
    # The 6-frame sequence: the right elbow masked at the ends and in the middle (held, blended),
    # a NaN in a right-hand point (unknown though its confidence is 1), the nose never known
    # (the fallback), and a masked joint the features do not read.
    f, c = out[1]
    c[0, recognise.R_ELBOW] = 0.0
    c[2:4, recognise.R_ELBOW] = 0.0
    c[5, recognise.R_ELBOW] = 0.0
    f[3, recognise.R_HAND + 7, 1] = np.nan
    c[:, recognise.NOSE] = 0.0
    c[:, 9] = 0.0
    # The 11-frame sequence: the right wrist point known in frame 4 only (held on both sides).
    f, c = out[2]
    c[:, recognise.R_HAND] = 0.0
    c[4, recognise.R_HAND] = 1.0
    return out


def _json_frames(frames: np.ndarray) -> list:
    """Frames as nested lists, NaN as null (JSON has no NaN)."""
    return [[[None if math.isnan(v) else float(v) for v in j] for j in fr] for fr in frames.tolist()]


def build(out: Path) -> None:
    torch.manual_seed(SEED)
    rng = np.random.default_rng(SEED)
    cfg = recognise.Config(vocab=list(VOCAB), width=8, hidden=6, kernel=3, dropout=0.2)
    cfg.train_ids = ["FIXTURE"]
    model = recognise.Recogniser(cfg)
    with torch.no_grad():
        # Larger recurrent and output weights than the default initialisation, so the argmax
        # changes along a sequence and greedy decoding has letters, repeats and blanks to handle.
        for name, p in model.gru.named_parameters():
            if name.startswith("weight"):
                p.mul_(3.0)
        model.out.weight.mul_(12.0)
        model.out.bias.zero_()
        model.feat_mean.copy_(torch.from_numpy(rng.normal(0.0, 0.2, recognise.n_features()).astype(np.float32)))
        model.feat_std.copy_(torch.from_numpy(rng.uniform(0.3, 1.5, recognise.n_features()).astype(np.float32)))
        model.fallback.copy_(torch.from_numpy(rng.normal(0.0, 0.3, (len(recognise.USED), 2)).astype(np.float32)))
    model.eval()
    recognise.save(model, cfg, out / "recogniser")

    fallback = model.fallback.numpy()
    cases = []
    for frames, conf in _sequences(rng):
        x = recognise.clean(frames, conf, fallback)
        feats, lengths = recognise._pad([recognise.features(x)])
        with torch.no_grad():
            lp = model(feats, lengths)
        top2 = lp[0].topk(2, dim=-1).values
        margin = float((top2[:, 0] - top2[:, 1]).min())
        if margin < 1e-3:
            raise SystemExit(f"an argmax tie within {margin:g}: pick another SEED")
        letters = recognise.greedy(lp, lengths, cfg.vocab)[0]
        cases.append(
            {
                "frames": _json_frames(frames),
                "confidence": conf.tolist(),
                "log_probs": lp[0].tolist(),
                "letters": letters,
            }
        )
    hyps = [_tokens(h) for h, _ in METRIC_CORPUS]
    refs = [_tokens(r) for _, r in METRIC_CORPUS]
    fixture = {
        "about": "written by `python -m stgt_train.export_fixture` (train/stgt_train/export_fixture.py)",
        "sequences": cases,
        "metrics": {"hypotheses": hyps, "references": refs, "scores": metrics.scores(hyps, refs)},
    }
    (out / "cases.json").write_text(json.dumps(fixture, ensure_ascii=False, indent=None) + "\n")
    print(
        f"wrote {out}: {len(cases)} sequences read as "
        + ", ".join(repr("".join(c["letters"])) for c in cases)
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m stgt_train.export_fixture", description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, required=True, help="the fixture directory (tests/fixtures/backtranslate)")
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    build(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
