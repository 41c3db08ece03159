#!/usr/bin/env python3
"""Issue 9 item 6, "crisp hand shapes, not averages": trains the baseline and each remedy on the
same shortened schedule (`configs/experiments/remedy-*.json`, 7,500 steps, seed 1) and scores every
run on the dev words, then prints the table of docs/RESULTS.md. From train/ (or anywhere with the
package installed):

    python3 -m stgt_train.experiments.remedies                 # every run not yet done, then the table
    python3 -m stgt_train.experiments.remedies --only base bones
    python3 -m stgt_train.experiments.remedies --table         # only the table, from runs/remedy/*/result.json

Per run (outputs under runs/remedy/<name>/, scratch that git ignores; one at a time, `nice -n 10`,
one thread):

- training: `python -m stgt_train --config configs/experiments/remedy-<name>.json --threads 1` (the
  back-translation run adds `--recogniser runs/remedy/recogniser-seed1`);
- dev DTW-MJE: `host-tools eval --data data/gsg-12.5 --checkpoint DIR --split dev`;
- dev back-translation: `host-tools infer --checkpoint DIR --glosses "<the entry's letters>"` for each
  dev word into DIR/dev-poses/<the entry's file name>, then
  `python -m stgt_train.recognise score --split dev --poses DIR/dev-poses --json` with each judge;
- the right hand alone, from the same dev poses (`hand_scores`): its shape's DTW error and how
  much its shape varies against the recordings (an averaged hand varies less).

The judges are `models/recogniser` (seed 0, the committed one every RESULTS table uses) and
`runs/remedy/recogniser-seed2`; the back-translation loss uses `runs/remedy/recogniser-seed1`, so
no judge is the recogniser a model was trained to please. Both extra recognisers are trained here
(`python -m stgt_train.recognise train --seed N`, training split only) when missing.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from stgt_train.experiments import repo_root

ROOT = repo_root()
DATA = ROOT / "data" / "gsg-12.5"
#: One binary for every run of the table ($STGT_HOST_TOOLS: a pinned copy, so a rebuild of the
#: working tree during the experiment cannot change how later runs are scored).
HOST = Path(os.environ.get("STGT_HOST_TOOLS", ROOT / "target" / "release" / "host-tools")).resolve()
OUT = ROOT / "runs" / "remedy"
JUDGES = {"seed 0": ROOT / "models" / "recogniser", "seed 2": OUT / "recogniser-seed2"}
LOSS_RECOGNISER = OUT / "recogniser-seed1"

#: name -> (config, what the row says, extra trainer arguments)
RUNS = {
    "base": ("remedy-base.json", "baseline: MSE + counter (`configs/experiments/remedy-base.json`)", []),
    "base-seed2": ("remedy-base-seed2.json", "baseline again, seed 2 (run-to-run spread; every other row is seed 1)", []),
    "bones": ("remedy-bones.json", "+ hand bone length and direction (`hand_bones` 0.01)", []),
    "bones-low": ("remedy-bones-low.json", "+ hand bones at a tenth of the weight (`hand_bones` 0.001)", []),
    "letters": ("remedy-letters.json", "+ per-frame letter head (`letter_head` 0.003)", []),
    "letters-seed2": ("remedy-letters-seed2.json", "+ letter head, seed 2 (`letter_head` 0.003)", []),
    "backtrans": ("remedy-backtrans.json", "+ frozen back-translation CTC (`back_translation` 0.01, recogniser seed 1)",
                  ["--recogniser", str(LOSS_RECOGNISER)]),
}

ENV = {**os.environ, "RAYON_NUM_THREADS": "1", "PYTHONPATH": str(ROOT / "train")}


def sh(cmd: list, **kw) -> subprocess.CompletedProcess:
    print("+", " ".join(map(str, cmd)), file=sys.stderr, flush=True)
    r = subprocess.run(["nice", "-n", "10", *map(str, cmd)], env=ENV, text=True, capture_output=True, **kw)
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(map(str, cmd))}\n{r.stdout}\n{r.stderr}")
    return r


def recogniser(path: Path, seed: int) -> None:
    if (path / "model.safetensors").exists():
        return
    sh([sys.executable, "-m", "stgt_train.recognise", "train", "--data", DATA, "--out", path,
        "--seed", seed, "--threads", 1], cwd=ROOT / "train")


def hand_scores(poses: Path, entries: list) -> dict:
    """Two measures of the right hand alone (the hand the gsg lexicon tracks), over the dev words:

    - `hand_dtw`: the hand shape's error, its 20 points relative to the wrist point, mean Euclidean
      distance per frame after DTW alignment, normalised by the path length (DTW-MJE's definition,
      host-tools/src/eval.rs, on these points only; shoulder widths);
    - `hand_spread`: how far the hand shapes move from their mean, decoded / recorded (the root mean
      square distance of each frame's hand shape from the mean hand shape of all dev frames of the
      same source): an average of letters is a hand that changes little, below 1.
    """
    sys.path.insert(0, str(ROOT / "train"))
    import numpy as np
    from stgt_train.data import _read_sample

    hand = list(range(30, 50))  # R_HAND + 1 ..= R_HAND + 20 (core/src/graph/joints.rs)
    wrist = 29

    def shape(sample):
        known = (sample.confidence[:, hand] > 0) & (sample.confidence[:, [wrist]] > 0)
        return sample.frames[:, hand] - sample.frames[:, [wrist]], known

    errors, got, ref = [], [], []
    for e in entries:
        truth, known = shape(_read_sample(DATA / e["file"], e))
        pred, _ = shape(_read_sample(poses / Path(e["file"]).name, e))
        # cost[i, j]: mean over the points known in recorded frame j of |pred_i - truth_j|.
        d = np.linalg.norm(pred[:, None] - truth[None], axis=-1)
        w = known[None].astype(np.float64)
        cost = (d * w).sum(-1) / np.maximum(w.sum(-1), 1)
        n, m = cost.shape
        acc = np.full((n + 1, m + 1), np.inf)
        steps = np.zeros((n + 1, m + 1))
        acc[0, 0] = 0.0
        for i in range(1, n + 1):
            for j in range(1, m + 1):
                k = min((acc[i - 1, j - 1], 0), (acc[i - 1, j], 1), (acc[i, j - 1], 2))[1]
                pi, pj = [(i - 1, j - 1), (i - 1, j), (i, j - 1)][k]
                acc[i, j] = acc[pi, pj] + cost[i - 1, j - 1]
                steps[i, j] = steps[pi, pj] + 1
        errors.append(acc[n, m] / steps[n, m])
        got.append(pred.reshape(len(pred), -1))
        ref.append(truth[known.all(-1)].reshape(-1, len(hand) * 3))
    got, ref = np.concatenate(got), np.concatenate(ref)

    def spread(x):
        return float(np.sqrt(((x - x.mean(0)) ** 2).sum(-1).mean()))

    return {"hand_dtw": float(np.mean(errors)), "hand_spread": spread(got) / spread(ref)}


def trained(run: Path, config: Path) -> bool:
    steps = json.loads(config.read_text())["train"]["steps"]
    state = run / "state.json"
    return state.exists() and json.loads(state.read_text())["step"] >= steps


def score(name: str) -> dict:
    config, label, extra = RUNS[name]
    cfg = ROOT / "configs" / "experiments" / config
    run = OUT / name
    if not trained(run, cfg):
        if "--recogniser" in extra:
            recogniser(LOSS_RECOGNISER, 1)
        resume = ["--resume"] if (run / "state.json").exists() else []
        with open(OUT / f"{name}.log", "a") as log:
            print("+ train", name, file=sys.stderr, flush=True)
            subprocess.run(
                ["nice", "-n", "10", sys.executable, "-m", "stgt_train", "--data", DATA, "--config", cfg,
                 "--out", run, "--host-tools", HOST, "--threads", "1", "--no-progress", *resume, *extra],
                cwd=ROOT / "train", env=ENV, stdout=log, stderr=subprocess.STDOUT, check=True,
            )
    state = json.loads((run / "state.json").read_text())
    ev = sh([HOST, "eval", "--data", DATA, "--checkpoint", run, "--split", "dev"]).stdout
    # `float checkpoint (pt)   0.0559   76`: method, DTW-MJE, words.
    mje = [float(m.group(1)) for line in ev.splitlines() if line.startswith("float checkpoint")
           for m in [re.search(r"\)\s+([0-9]+\.[0-9]+)\s+[0-9]+\s*$", line)] if m]
    if len(mje) != 1:
        sys.exit(f"cannot read the checkpoint's DTW-MJE from host-tools eval:\n{ev}")
    poses = run / "dev-poses"
    poses.mkdir(exist_ok=True)
    entries = json.loads((DATA / "manifest.json").read_text())["splits"]["dev"]
    started = time.monotonic()
    for e in entries:
        sh([HOST, "infer", "--checkpoint", run, "--glosses", " ".join(e["glosses"]),
            "--out", poses / Path(e["file"]).name])
    infer_s = time.monotonic() - started
    ler = {}
    for judge, path in JUDGES.items():
        recogniser(path, int(judge.split()[-1]))
        r = json.loads(sh([sys.executable, "-m", "stgt_train.recognise", "score", "--data", DATA,
                           "--recogniser", path, "--split", "dev", "--poses", poses, "--json"],
                          cwd=ROOT / "train").stdout)
        ler[judge] = {k: r[k] for k in ("ler", "bleu1", "bleu4", "rouge_l")}
    hands = hand_scores(poses, entries)
    result = {
        **hands,
        "run": name, "label": label, "config": f"configs/experiments/{config}", "steps": state["step"],
        "train_seconds": state["seconds"], "best_dev_loss": state["best_dev"],
        "dev_dtw_mje": mje[0], "judges": ler, "infer_seconds": infer_s,
    }
    (run / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    return result


def table() -> str:
    rows = ["| run (7,500 steps of batch 16) | dev loss (best, teacher-forced) | dev DTW-MJE | "
            "dev LER, judge seed 0 | dev LER, judge seed 2 | right-hand shape DTW error | hand-shape spread | "
            "training s |",
            "|---|---|---|---|---|---|---|---|"]
    for name in RUNS:
        path = OUT / name / "result.json"
        if not path.exists():
            rows.append(f"| {RUNS[name][1]} | not run | | | | | | |")
            continue
        r = json.loads(path.read_text())
        j = r["judges"]
        rows.append(
            f"| {RUNS[name][1]} | {r['best_dev_loss']:.5f} | {r['dev_dtw_mje']:.4f} | {j['seed 0']['ler']:.3f} | "
            f"{j['seed 2']['ler']:.3f} | {r['hand_dtw']:.4f} | {r['hand_spread']:.2f} | {r['train_seconds']:,.0f} |"
        )
    return "\n".join(rows)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--only", nargs="+", choices=list(RUNS))
    p.add_argument("--table", action="store_true", help="print the table only")
    a = p.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    if not a.table:
        for name in a.only or RUNS:
            if (OUT / name / "result.json").exists() and not a.only:
                continue
            print(json.dumps(score(name)), flush=True)
    print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
