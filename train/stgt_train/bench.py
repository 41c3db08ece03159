"""`python -m stgt_train.bench`: seconds per training step, PyTorch beside candle, in one run.

For each config and thread count, both trainers run the same steps of the same run (the batches,
noise and self-feeding share of steps `start..`), from the same step-0 checkpoint: PyTorch here,
candle through `host-tools bench train` with RAYON_NUM_THREADS. Prints a markdown table (and
writes JSON with --json). Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from . import config as config_mod
from . import data as data_mod
from .model import JOINTS
from .trainer import Dist, Options, Run, init_checkpoint, train_step


def pytorch_seconds(data_dir: Path, cfg_path: Path, host_tools: str, start: int, warmup: int, steps: int) -> list[float]:
    cfg = config_mod.load(cfg_path)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        init_checkpoint(Options(data=data_dir, config=cfg, out=out, host_tools=host_tools, config_path=cfg_path))
        run = Run.load(out, cfg, torch.device("cpu"))
    data = data_mod.load(data_dir)
    train = data.splits["train"]
    lengths = [len(s.frames) for s in train]
    vocab_index = data_mod.vocabulary_index(run.meta["vocab"])
    rest = run.buffers["buffers.rest_frame"].numpy().reshape(JOINTS, 3)
    observed = run.buffers["buffers.joint_observed"]
    out = []
    for step in range(start, start + warmup + steps):
        samples = [train[i] for i in data_mod.batch_indices(lengths, cfg.train.batch, cfg.train.seed, step)]
        t = time.perf_counter()
        train_step(run.model, run.model, run.opt, samples, Dist(), vocab_index, rest, observed, cfg.train, step, torch.device("cpu"))
        if step >= start + warmup:
            out.append(time.perf_counter() - t)
    return out


def candle_seconds(data_dir: Path, cfg_path: Path, host_tools: str, threads: int, start: int, warmup: int, steps: int) -> list[float]:
    env = {**os.environ, "RAYON_NUM_THREADS": str(threads)}
    r = subprocess.run(
        [host_tools, "bench", "train", "--data", str(data_dir), "--config", str(cfg_path), "--start", str(start),
         "--warmup", str(warmup), "--steps", str(steps), "--json"],
        capture_output=True, text=True, env=env,
    )
    if r.returncode != 0:
        sys.exit(f"error: host-tools bench train failed: {r.stderr.strip()}")
    return json.loads(r.stdout)["seconds"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m stgt_train.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--data", type=Path, required=True, help="corpus directory")
    p.add_argument("--config", type=Path, action="append", required=True, help="config JSON (repeat for several)")
    p.add_argument("--threads", default="1,2", help="comma-separated thread counts (default 1,2)")
    p.add_argument("--host-tools", default="host-tools", metavar="PATH", help="the host-tools binary")
    p.add_argument("--start", type=int, default=0, help="first step of the run whose batches are timed")
    p.add_argument("--warmup", type=int, default=2, help="untimed steps before timing")
    p.add_argument("--steps", type=int, default=8, help="timed steps per cell")
    p.add_argument("--json", type=Path, help="also write the measurements here")
    args = p.parse_args(argv)
    threads = [int(t) for t in args.threads.split(",")]
    rows = []
    for cfg_path in args.config:
        for n in threads:
            torch.set_num_threads(n)
            pt = statistics.median(pytorch_seconds(args.data, cfg_path, args.host_tools, args.start, args.warmup, args.steps))
            ca = statistics.median(candle_seconds(args.data, cfg_path, args.host_tools, n, args.start, args.warmup, args.steps))
            rows.append({"config": str(cfg_path), "threads": n, "candle_s": ca, "pytorch_s": pt})
            print(f"{cfg_path} {n} thread(s): candle {ca:.3f} s, PyTorch {pt:.3f} s per step", file=sys.stderr, flush=True)
    print("| config | threads | candle s/step | PyTorch s/step | candle / PyTorch |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| `{r['config']}` | {r['threads']} | {r['candle_s']:.3f} | {r['pytorch_s']:.3f} | {r['candle_s'] / r['pytorch_s']:.2f}× |")
    for cfg_path in args.config:
        mine = [r for r in rows if r["config"] == str(cfg_path)]
        best_c = min(mine, key=lambda r: r["candle_s"])
        best_p = min(mine, key=lambda r: r["pytorch_s"])
        print(f"\n`{cfg_path}`, each at its best thread count: candle {best_c['candle_s']:.3f} s ({best_c['threads']}), "
              f"PyTorch {best_p['pytorch_s']:.3f} s ({best_p['threads']}): {best_c['candle_s'] / best_p['pytorch_s']:.2f}× faster")
    if args.json:
        args.json.write_text(json.dumps({"start": args.start, "steps": args.steps, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
