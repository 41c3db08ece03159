"""`python -m stgt_train` / `torchrun --nproc-per-node N -m stgt_train`: train the float STGT."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from . import config as config_mod
from .checkpoint import CheckpointError
from .data import DataError
from .trainer import Options, TrainError, train

EPILOG = """\
examples:
  python -m stgt_train --data data/gsg-12.5 --config configs/models/stgt.json --out runs/stgt
  python -m stgt_train --data data/gsg-12.5 --config configs/models/stgt.json --out runs/stgt --resume --steps 20000
  torchrun --nproc-per-node 2 -m stgt_train --data data/gsg-12.5 --config configs/models/stgt.json --out runs/stgt

The output directory is the checkpoint directory of docs/TENSORS.md: host-tools infer, eval,
convert-weights and check read it as it is, and `host-tools train --resume` continues it.
"""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m stgt_train",
        description="Train the float STGT with PyTorch (CPU or GPU, one process or torchrun DDP).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", type=Path, required=True, help="corpus directory written by `host-tools data build`")
    p.add_argument("--config", type=Path, required=True, help="model + train config JSON (configs/models/*.json, configs/experiments/*.json)")
    p.add_argument("--out", type=Path, required=True, help="checkpoint directory to create (or continue with --resume)")
    p.add_argument("--steps", type=int, help="total optimiser steps (overrides train.steps)")
    p.add_argument("--batch", type=int, help="global samples per step (overrides train.batch)")
    p.add_argument("--seed", type=int, help="seed of initialisation, batching and noise (overrides train.seed)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out (same config; --steps may extend it)")
    p.add_argument("--host-tools", default="host-tools", metavar="PATH",
                   help="the host-tools binary that writes the step-0 checkpoint (default: host-tools on PATH)")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"], help="where to train (auto: GPU if present)")
    p.add_argument("--threads", type=int, help="CPU threads per process (torch.set_num_threads)")
    p.add_argument("--snapshots", action="store_true", help="also keep the weights of every evaluation in --out/snapshots/")
    p.add_argument("--recogniser", type=Path, metavar="DIR",
                   help="frozen letter recogniser of the back_translation term (train one with another seed than the judge's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (one line per evaluation instead)")
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        cfg = config_mod.load(args.config)
        overrides = {k: v for k, v in (("steps", args.steps), ("batch", args.batch), ("seed", args.seed)) if v is not None}
        if overrides:
            cfg = cfg.with_train(**overrides)
            cfg.train.validate()
        if args.threads is not None:
            if args.threads < 1:
                raise config_mod.ConfigError("--threads must be at least 1")
            torch.set_num_threads(args.threads)
        state = train(Options(
            data=args.data, config=cfg, out=args.out, resume=args.resume, host_tools=args.host_tools,
            config_path=args.config, device=args.device, snapshots=args.snapshots, progress=not args.no_progress,
            recogniser=args.recogniser,
        ))
    except (config_mod.ConfigError, DataError, CheckpointError, TrainError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    last = state.dev_curve[-1][1] if state.dev_curve else float("nan")
    best = state.best_dev if state.best_dev is not None else float("nan")
    print(f"trained {state.step} steps in {state.seconds:.0f} s; dev loss {last:.5f} (best {best:.5f}); checkpoint in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
