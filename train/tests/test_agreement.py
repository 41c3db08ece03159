"""One model, three implementations: a checkpoint the PyTorch trainer writes (at initialisation and
after a few steps) runs in candle (`host-tools forward`) with the same teacher-forced outputs, for
every variant and graph, and the int8 device path (`convert-weights`, `check`) takes it as it is."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file, save_file

from conftest import run, tiny_config
from stgt_train import checkpoint as ckpt
from stgt_train import data as data_mod
from stgt_train.model import Stgt
from stgt_train.trainer import Options, train

#: Max abs difference of joints (shoulder widths) and counter between PyTorch and candle.
TOLERANCE = 1e-4

CASES = [
    ("pt", "c+m"),
    ("s-gsa+gcn", "c+m"),
    ("gcn+t-gsa", "c+m"),
    ("st-gsa", "c+m"),
    ("st-gsa+gcn", "c+m"),
    ("st-gsa+gcn", "c"),
]


def write_config(cfg, path: Path) -> Path:
    path.write_text(json.dumps(cfg.to_json(), indent=2))
    return path


def fixture_batch(corpus: Path, meta: dict, rest: torch.Tensor) -> data_mod.Batch:
    """Three training sequences of different lengths, with input noise (any input must agree)."""
    samples = sorted(data_mod.load(corpus).splits["train"], key=lambda s: len(s.frames))
    pick = [samples[0], samples[len(samples) // 2], samples[-1]]
    batch = data_mod.make_batch(pick, data_mod.vocabulary_index(meta["vocab"]), rest.numpy(), 300)
    batch.inputs += 0.05 * torch.randn(batch.inputs.shape, generator=torch.Generator().manual_seed(7))
    return batch


def compare(host_tools, out: Path, weights: str, corpus: Path, tmp: Path) -> float:
    cfg = ckpt.config_mod.load(out / "config.json")
    meta = ckpt.load_meta(out)
    tensors = ckpt.load_tensors(out / weights)
    model = Stgt(cfg.model, len(meta["vocab"]), tensors)
    ckpt.assign(model, tensors, out / weights)
    batch = fixture_batch(corpus, meta, tensors["buffers.rest_frame"])
    with torch.no_grad():
        joints, counter = model(batch.tokens, batch.gloss_mask, batch.inputs)
    save_file({"tokens": batch.tokens, "gloss_mask": batch.gloss_mask, "inputs": batch.inputs}, str(tmp / "batch.safetensors"))
    run([host_tools, "forward", "--checkpoint", out, "--weights", weights,
         "--batch", tmp / "batch.safetensors", "--out", tmp / "candle.safetensors"])
    theirs = load_file(str(tmp / "candle.safetensors"))
    assert theirs["joints"].shape == joints.shape and theirs["counter"].shape == counter.shape
    valid = batch.frame_mask.bool()
    assert float(joints[valid].std()) > 1e-2, "outputs are nearly constant: the comparison would be empty"
    return max(
        float((theirs["joints"] - joints)[valid].abs().max()),
        float((theirs["counter"] - counter)[valid].abs().max()),
    )


@pytest.mark.parametrize("variant,graph", CASES)
def test_pytorch_checkpoints_run_unchanged_in_candle(host_tools, corpus, tmp_path, variant, graph):
    cfg = tiny_config(variant, graph, steps=3, eval_every=3)
    path = write_config(cfg, tmp_path / "config.json")
    out = tmp_path / "ckpt"
    run([host_tools, "train", "--init-only", "--data", corpus, "--config", path, "--out", out])
    assert compare(host_tools, out, "last.safetensors", corpus, tmp_path) <= TOLERANCE

    # Three PyTorch steps on top; the file it writes is what candle now reads.
    init = ckpt.load_tensors(out / "last.safetensors")
    state = train(Options(data=corpus, config=cfg, out=out, resume=True, config_path=path, progress=False))
    assert state.step == 3
    trained = ckpt.load_tensors(out / "last.safetensors")
    assert all(torch.equal(trained[k], init[k]) == k.startswith("buffers.") for k in init)
    assert compare(host_tools, out, "last.safetensors", corpus, tmp_path) <= TOLERANCE


def test_candle_resumes_a_pytorch_run_and_the_device_path_takes_it(host_tools, corpus, tmp_path):
    cfg = tiny_config(steps=3, eval_every=3)
    path = write_config(cfg, tmp_path / "config.json")
    out = tmp_path / "ckpt"
    run([host_tools, "train", "--init-only", "--data", corpus, "--config", path, "--out", out])
    train(Options(data=corpus, config=cfg, out=out, resume=True, config_path=path, progress=False))
    longer = write_config(cfg.with_train(steps=5), tmp_path / "config5.json")
    run([host_tools, "train", "--resume", "--data", corpus, "--config", longer, "--out", out])
    assert ckpt.load_state(out).step == 5
    stgt = tmp_path / "tiny.stgt"
    run([host_tools, "convert-weights", "--checkpoint", out, "--calibration", corpus, "--samples", "2", "--out", stgt])
    assert stgt.stat().st_size > 0
