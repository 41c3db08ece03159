"""`python -m stgt_train.curve`: the dev DTW-MJE of every snapshot of a run (`--snapshots`), decoded
honestly by candle (`host-tools eval`: from the rest frame, stopping on the model's own counter).

Results accumulate in RUN/curve.json (a snapshot already scored is not decoded again) and are drawn
to RUN/curve.png against steps and against training seconds, beside the other runs given with
--beside (each scored the same way) and the data set's two baselines.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from . import checkpoint as ckpt


def evaluate(host_tools: str, data: Path, run: Path, weights: Path, split: str) -> dict:
    """DTW-MJE of the model in `weights` (with the run's config and meta) and the baselines."""
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("config.json", "meta.json"):
            os.symlink((run / name).resolve(), Path(tmp) / name)
        os.symlink(weights.resolve(), Path(tmp) / "model.safetensors")
        r = subprocess.run(
            [host_tools, "eval", "--data", str(data), "--split", split, "--checkpoint", tmp, "--json"],
            capture_output=True, text=True,
        )
    if r.returncode != 0:
        raise RuntimeError(f"host-tools eval failed on {weights}: {r.stderr.strip()}")
    results = {x["method"]: x["dtw_mje"] for x in json.loads(r.stdout)["results"]}
    model = next(v for k, v in results.items() if k.startswith("float checkpoint"))
    return {"dtw_mje": model, "mean_pose": results["mean pose"], "nearest_word": results["nearest training word"]}


def score_run(host_tools: str, data: Path, run: Path, split: str, log: Path | None) -> dict:
    path = run / "curve.json"
    curve = json.loads(path.read_text()) if path.exists() else {"split": split, "points": []}
    if curve["split"] != split:
        raise SystemExit(f"error: {path} holds the {curve['split']} split, not {split}")
    done = {p["step"] for p in curve["points"]}
    seconds = {}
    if log is not None and log.exists():
        # The trainer's evaluation lines: "step N: train X  dev Y  (S s)".
        for m in re.finditer(r"step (\d+): train \S+\s+dev \S+\s+\((\d+) s\)", log.read_text(errors="replace")):
            seconds[int(m.group(1))] = float(m.group(2))
    for snap in sorted((run / "snapshots").glob("step-*.safetensors")):
        step = int(snap.stem.split("-")[1])
        if step in done:
            continue
        point = {"step": step, "seconds": seconds.get(step), **evaluate(host_tools, data, run, snap, split)}
        curve["points"].append(point)
        curve["points"].sort(key=lambda p: p["step"])
        ckpt.write_atomic(path, json.dumps(curve, indent=2).encode())
        print(f"{run.name} step {step}: dev DTW-MJE {point['dtw_mje']:.4f}", file=sys.stderr, flush=True)
    for p in curve["points"]:
        if p.get("seconds") is None and p["step"] in seconds:
            p["seconds"] = seconds[p["step"]]
    ckpt.write_atomic(path, json.dumps(curve, indent=2).encode())
    return curve


def plot(out: Path, curves: dict[str, dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), dpi=100, sharey=True)
    base = next(iter(curves.values()))["points"]
    for name, c in curves.items():
        pts = c["points"]
        axes[0].plot([p["step"] for p in pts], [p["dtw_mje"] for p in pts], marker=".", label=name)
        timed = [p for p in pts if p.get("seconds") is not None]
        axes[1].plot([p["seconds"] / 3600 for p in timed], [p["dtw_mje"] for p in timed], marker=".", label=name)
    if base:
        for ax in axes:
            ax.axhline(base[0]["nearest_word"], color="0.4", linestyle="--", label="nearest training word")
            ax.axhline(base[0]["mean_pose"], color="0.7", linestyle=":", label="mean pose")
    axes[0].set_xlabel("step")
    axes[1].set_xlabel("training hours (one CPU thread)")
    axes[0].set_ylabel(f"{next(iter(curves.values()))['split']} DTW-MJE (shoulder widths)")
    for ax in axes:
        ax.set_yscale("log")
        ax.grid(True, color="0.9")
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m stgt_train.curve", description=__doc__.split("\n\n")[0])
    p.add_argument("--data", type=Path, required=True, help="corpus directory")
    p.add_argument("--run", type=Path, action="append", required=True,
                   help="run directory trained with --snapshots (repeat to draw several)")
    p.add_argument("--log", type=Path, action="append", default=[],
                   help="the trainer's log of each --run, in order (for training seconds)")
    p.add_argument("--split", default="dev", choices=["dev", "test"], help="split to score (default dev)")
    p.add_argument("--host-tools", default="host-tools", metavar="PATH", help="the host-tools binary")
    p.add_argument("--png", type=Path, help="picture (default: curve.png in the first run)")
    args = p.parse_args(argv)
    logs = args.log + [None] * (len(args.run) - len(args.log))
    curves = {run.name: score_run(args.host_tools, args.data, run, args.split, log) for run, log in zip(args.run, logs)}
    plot(args.png or args.run[0] / "curve.png", curves)
    return 0


if __name__ == "__main__":
    sys.exit(main())
