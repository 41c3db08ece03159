"""Shared fixtures: a tiny model config, synthetic samples, and the host-tools binary."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch

from stgt_train import config as config_mod
from stgt_train.data import Sample
from stgt_train.model import JOINTS

ROOT = Path(__file__).resolve().parents[2]


def tiny_config(variant: str = "st-gsa+gcn", graph: str = "c+m", **train) -> config_mod.Config:
    cfg = config_mod.load(ROOT / "configs" / "models" / "tiny.json")
    model = config_mod.ModelConfig(**{**cfg.model.__dict__, "variant": variant, "graph": graph})
    return config_mod.Config(model, cfg.train).with_train(**train)


def synthetic_samples(n: int, seed: int = 0) -> list[Sample]:
    """Sequences of different lengths over the glosses A, B, C with a few unobserved joints."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        t = int(rng.integers(5, 14))
        glosses = [str(g) for g in rng.choice(["A", "B", "C"], size=int(rng.integers(1, 5)))]
        frames = rng.normal(size=(t, JOINTS, 3)).astype(np.float32) * 0.3
        conf = (rng.random((t, JOINTS)) > 0.1).astype(np.float32)
        out.append(Sample(id=f"s{i}", glosses=glosses, frames=frames, confidence=conf))
    return out


def random_buffers(seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    a = (torch.rand(JOINTS, JOINTS, generator=g) < 0.06).float()
    a = ((a + a.T) > 0).float().fill_diagonal_(0)
    deg = a.sum(1).clamp_min(1)
    lsym = torch.eye(JOINTS) - a / torch.sqrt(deg[:, None] * deg[None, :])
    return {
        "buffers.lsym": lsym,
        "buffers.laplacian_pe": torch.randn(JOINTS, 4, generator=g),
        "buffers.rest_frame": torch.randn(JOINTS, 3, generator=g) * 0.1,
        "buffers.joint_observed": (torch.rand(JOINTS, generator=g) > 0.05).float(),
    }


def host_tools_binary() -> Path | None:
    """The release host-tools of this checkout ($STGT_HOST_TOOLS overrides), or None."""
    env = os.environ.get("STGT_HOST_TOOLS")
    if env:
        return Path(env)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    path = target / "release" / "host-tools"
    return path if path.exists() else None


@pytest.fixture(scope="session")
def host_tools() -> Path:
    path = host_tools_binary()
    if path is None:
        pytest.fail("host-tools is not built: run `cargo build --release -p host-tools --features float` (or set STGT_HOST_TOOLS)")
    return path


@pytest.fixture(scope="session")
def corpus(host_tools, tmp_path_factory) -> Path:
    """The CI smoke corpus: real gsg fixture clips spelled into words."""
    out = tmp_path_factory.mktemp("corpus") / "data"
    subprocess.run(
        [str(host_tools), "data", "build", "--lexicon", str(ROOT / "tests/fixtures/lexicon"),
         "--words", str(ROOT / "tests/fixtures/smoke-words.txt"), "--out", str(out)],
        check=True, capture_output=True,
    )
    return out


def run(cmd: list, **kw) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{r.stdout}\n{r.stderr}"
    return r

