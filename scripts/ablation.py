#!/usr/bin/env python3
"""Issue 12 item 4, the ablation of the paper's Tables 1-2 (stgt-paper.md): the five decoder
variants, and graph `c` against `c+m` for the full model, each trained with 3 seeds on the same data
and the same step budget, then scored on the unseen test words.

    python3 scripts/ablation.py             # train every run not yet done, score, print the table
    python3 scripts/ablation.py --train     # only train (resumes a run cut off midway)
    python3 scripts/ablation.py --table     # only the table, from runs/ablation/*/result.json

Every run is `configs/ablation.json` with its variant and graph replaced, trained by the PyTorch
trainer on one thread (`nice -n 10`) into runs/ablation/<variant>[-c]-s<seed>/. The budget is what
one CPU core allows for 18 runs: d 16, 1,000 steps of batch 8 (the bundled joint-token model is
d 32 and 7,500 steps of batch 16), so the table compares the variants at an equal, small budget.
Runs go seed by seed, so a cut-off experiment holds every variant with the seeds done so far.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "gsg-12.5"
BASE = ROOT / "configs" / "ablation.json"
OUT = ROOT / "runs" / "ablation"
#: One binary for the whole experiment ($STGT_HOST_TOOLS: a pinned copy, so a rebuild of the
#: working tree while it runs cannot change how later runs are scored).
HOST = Path(os.environ.get("STGT_HOST_TOOLS", ROOT / "target" / "release" / "host-tools")).resolve()
SEEDS = (1, 2, 3)
#: name -> (variant, graph), in the order of the paper's Table 1, then its Table 2's graph row.
VARIANTS = {
    "pt": ("pt", "c+m"),
    "s-gsa+gcn": ("s-gsa+gcn", "c+m"),
    "gcn+t-gsa": ("gcn+t-gsa", "c+m"),
    "st-gsa": ("st-gsa", "c+m"),
    "st-gsa+gcn": ("st-gsa+gcn", "c+m"),
    "st-gsa+gcn, graph c": ("st-gsa+gcn", "c"),
}
ENV = {**os.environ, "RAYON_NUM_THREADS": "1", "PYTHONPATH": str(ROOT / "train")}


def run_dir(name: str, seed: int) -> Path:
    variant, graph = VARIANTS[name]
    suffix = "" if graph == "c+m" else "-" + graph
    return OUT / f"{variant}{suffix}-s{seed}"


def config_for(name: str) -> Path:
    """The base config with this row's variant and graph, written beside the runs."""
    variant, graph = VARIANTS[name]
    cfg = json.loads(BASE.read_text())
    cfg["model"].update(variant=variant, graph=graph)
    path = OUT / "configs" / (run_dir(name, 0).name.removesuffix("-s0") + ".json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(cfg, indent=2) + "\n")
    return path


def trained(run: Path) -> bool:
    steps = json.loads(BASE.read_text())["train"]["steps"]
    state = run / "state.json"
    return state.exists() and json.loads(state.read_text())["step"] >= steps


def train(name: str, seed: int) -> None:
    run = run_dir(name, seed)
    if trained(run):
        return
    resume = ["--resume"] if (run / "state.json").exists() else []
    print(f"+ train {run.name}", file=sys.stderr, flush=True)
    with open(OUT / f"{run.name}.log", "a") as log:
        subprocess.run(
            ["nice", "-n", "10", sys.executable, "-m", "stgt_train", "--data", DATA, "--config", config_for(name),
             "--out", run, "--host-tools", HOST, "--threads", "1", "--seed", str(seed), "--no-progress", *resume],
            cwd=ROOT / "train", env=ENV, stdout=log, stderr=subprocess.STDOUT, check=True,
        )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--train", action="store_true", help="only train the runs not yet done")
    a = p.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    for seed in SEEDS:
        for name in VARIANTS:
            train(name, seed)
    if a.train:
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
