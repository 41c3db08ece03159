"""A PyTorch run interrupted and resumed ends where the uninterrupted run ends, and refuses what
cannot be resumed."""

from __future__ import annotations

import json

import pytest
import torch

from conftest import run, tiny_config
from stgt_train import checkpoint as ckpt
from stgt_train.trainer import Options, TrainError, train


def start(host_tools, corpus, tmp_path, name, cfg):
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(cfg.to_json()))
    out = tmp_path / name
    run([host_tools, "train", "--init-only", "--data", corpus, "--config", path, "--out", out])
    return out, path


def test_a_resumed_run_equals_the_uninterrupted_one(host_tools, corpus, tmp_path):
    cfg = tiny_config(steps=4, eval_every=2)
    a, pa = start(host_tools, corpus, tmp_path, "full", cfg)
    b, pb = start(host_tools, corpus, tmp_path, "parts", cfg)
    full = train(Options(data=corpus, config=cfg, out=a, resume=True, config_path=pa, progress=False))
    first = train(Options(data=corpus, config=cfg, out=b, resume=True, config_path=pb, progress=False, stop_after=2))
    assert first.step == 2
    resumed = train(Options(data=corpus, config=cfg, out=b, resume=True, config_path=pb, progress=False))
    assert resumed.step == 4
    assert resumed.train_curve == full.train_curve and resumed.dev_curve == full.dev_curve
    wa, wb = ckpt.load_tensors(a / "last.safetensors"), ckpt.load_tensors(b / "last.safetensors")
    assert wa.keys() == wb.keys()
    assert all(torch.equal(wa[k], wb[k]) for k in wa)


def test_resume_refuses_another_train_config(host_tools, corpus, tmp_path):
    cfg = tiny_config()
    out, path = start(host_tools, corpus, tmp_path, "run", cfg)
    with pytest.raises(ckpt.CheckpointError, match="only steps may change"):
        train(Options(data=corpus, config=cfg.with_train(lr_max=1.0), out=out, resume=True, config_path=path, progress=False))


def test_a_new_run_refuses_a_directory_holding_one(host_tools, corpus, tmp_path):
    cfg = tiny_config()
    out, path = start(host_tools, corpus, tmp_path, "run", cfg)
    with pytest.raises(TrainError, match="already holds a training run"):
        train(Options(data=corpus, config=cfg, out=out, config_path=path, host_tools=str(host_tools), progress=False))
