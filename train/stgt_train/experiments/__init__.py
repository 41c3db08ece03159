"""The experiment drivers behind docs/RESULTS.md, run from train/ (or anywhere with the package
installed):

    python -m stgt_train.experiments.ablation      # issue 12: the paper's decoder ablation
    python -m stgt_train.experiments.remedies      # issue 9: the hand-shape remedies
    python -m stgt_train.experiments.languages     # issue 14: one shared model against 19 small ones
    python -m stgt_train.experiments.rest_timing   # the rest pose's rise and fall (host-tools/src/rest.rs)

The training drivers take their configs from configs/experiments/ and train into the checkout's
runs/ (scratch, ignored by git); the small results the docs cite are kept in docs/runs/
(docs/runs/README.md).
"""

from __future__ import annotations

from pathlib import Path


def repo_root() -> Path:
    """The checkout the drivers work in: three levels above this file (train/stgt_train/experiments/)
    when run from train/ or an editable install, else the working directory or the nearest folder
    above it that holds configs/models/ (a regular install)."""
    here = Path(__file__).resolve().parents[3]
    cwd = Path.cwd().resolve()
    for d in (here, cwd, *cwd.parents):
        if (d / "configs" / "models").is_dir():
            return d
    raise SystemExit("stgt_train.experiments: run inside a checkout of the repository (no configs/models/ found)")
