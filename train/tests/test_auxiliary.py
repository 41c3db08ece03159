"""The training-only hand terms (`auxiliary.py`, issue 9 item 6): each is zero or minimal where it
should be, its gradient reaches the model, its config weight round-trips, and nothing of it reaches
the checkpoint host-tools loads."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from conftest import ROOT, random_buffers, run, synthetic_samples, tiny_config
from stgt_train import auxiliary as aux
from stgt_train import checkpoint as ckpt
from stgt_train import config as config_mod
from stgt_train import recognise as rec
from stgt_train.data import make_batch, vocabulary_index
from stgt_train.loss import objective
from stgt_train.model import JOINTS, Stgt
from stgt_train.trainer import Options, train

JUDGE = ROOT / "models" / "recogniser"


def batch_of(samples, vocab):
    return make_batch(samples, vocabulary_index(vocab), np.zeros((JOINTS, 3), np.float32), 300)


# ---- bones ------------------------------------------------------------------------------------


def test_the_hand_trees_are_edges_of_the_graph_host_tools_builds(host_tools, corpus, tmp_path):
    cfg = tiny_config(graph="c")
    path = tmp_path / "c.json"
    path.write_text(json.dumps(cfg.to_json()))
    run([host_tools, "train", "--init-only", "--data", corpus, "--config", path, "--out", tmp_path / "run"])
    lsym = ckpt.load_tensors(tmp_path / "run" / "last.safetensors")["buffers.lsym"]
    assert len(aux.HAND_BONES) == 40 and len(set(aux.HAND_BONES)) == 40
    for p, c in aux.HAND_BONES:
        assert lsym[p, c] != 0 and lsym[c, p] != 0, (p, c)


def test_the_bone_loss_is_zero_on_the_target_and_grows_with_bent_fingers():
    t = torch.randn(2, 5, JOINTS, 3) * 0.2
    w = torch.ones(2, 5, JOINTS, 1)
    frames = torch.tensor(10.0)
    assert float(aux.bone_loss(t, t, w, frames)) == pytest.approx(0.0, abs=1e-6)
    bent = t.clone()
    bent[:, :, aux.R_HAND + 4] += 0.05  # a thumb tip moved
    small = float(aux.bone_loss(bent, t, w, frames))
    bent[:, :, aux.R_HAND + 4] += 0.2
    assert 0.0 < small < float(aux.bone_loss(bent, t, w, frames))
    # Scaling a hand about its wrist keeps every direction; only the length term sees it.
    scaled = t.clone()
    wrist = t[:, :, aux.R_HAND : aux.R_HAND + 1]
    scaled[:, :, aux.R_HAND : aux.R_HAND + 21] = wrist + 0.5 * (t[:, :, aux.R_HAND : aux.R_HAND + 21] - wrist)
    assert float(aux.bone_loss(scaled, t, w, frames)) > 0.0


def test_untracked_joints_add_no_bone_loss():
    t = torch.randn(1, 4, JOINTS, 3)
    pred = t.clone()
    pred[:, :, aux.L_HAND : aux.L_HAND + 21] = torch.randn(1, 4, 21, 3)  # the left hand, wrong
    w = torch.ones(1, 4, JOINTS, 1)
    w[:, :, aux.L_HAND : aux.L_HAND + 21] = 0.0  # and untracked, as in the gsg lexicon
    assert float(aux.bone_loss(pred, t, w, torch.tensor(4.0))) == pytest.approx(0.0, abs=1e-6)


def test_the_bone_loss_reaches_the_model():
    cfg = tiny_config(variant="pt", hand_bones=1.0)
    samples = synthetic_samples(3)
    vocab = ["<pad>", "A", "B", "C"]
    model = Stgt(cfg.model, len(vocab), random_buffers())
    extra = aux.Auxiliary(cfg.train, cfg.model.d_model, vocab)
    batch = batch_of(samples, vocab)
    with_term, joint = objective(model, batch, 1.0, extra=extra, samples=samples)
    without, _ = objective(model, batch, 1.0)
    assert float(with_term.detach()) > float(without.detach())
    with_term.backward()
    assert model.decoder.joint_out.weight.grad.abs().sum() > 0
    assert extra.last["bones"] > 0.0


# ---- letters ----------------------------------------------------------------------------------


def test_letter_targets_split_the_cross_fade_and_ignore_padding():
    s = synthetic_samples(1)[0]
    s.frames = s.frames[:1].repeat(10, 0)
    s.glosses = ["A", "B"]
    spans = {s.id: [(0, 6), (4, 10)]}
    t = aux.letter_targets([s], spans, {"A": 0, "B": 1, "C": 2}, 12)
    assert t.shape == (1, 12, 3)
    assert torch.allclose(t[0, :10].sum(-1), torch.ones(10))
    assert t[0, 0].tolist() == [1, 0, 0] and t[0, 5].tolist() == [0.5, 0.5, 0] and t[0, 9].tolist() == [0, 1, 0]
    assert t[0, 10:].abs().sum() == 0


def test_the_letter_loss_is_least_for_the_right_letter_and_trains_the_decoder():
    cfg = tiny_config(variant="pt", letter_head=1.0)
    samples = synthetic_samples(3)
    vocab = ["<pad>", "A", "B", "C"]
    spans = {s.id: [(i * len(s.frames) // len(s.glosses), (i + 1) * len(s.frames) // len(s.glosses))
                    for i in range(len(s.glosses))] for s in samples}
    model = Stgt(cfg.model, len(vocab), random_buffers())
    extra = aux.Auxiliary(cfg.train, cfg.model.d_model, vocab, spans)
    assert extra.needs_hidden and extra.letters == {"A": 0, "B": 1, "C": 2}
    batch = batch_of(samples, vocab)
    loss, _ = objective(model, batch, 1.0, extra=extra, samples=samples)
    loss.backward()
    assert extra.head.weight.grad.abs().sum() > 0
    assert model.decoder.layers[-1].ffn.fc2.weight.grad.abs().sum() > 0  # through the hidden state
    # A head that always says the right letter costs (almost) nothing.
    hidden = torch.zeros(1, 4, 3)
    hidden[0, :, 1] = 1.0
    head = torch.nn.Linear(3, 3)
    with torch.no_grad():
        head.weight.copy_(torch.eye(3) * 50.0)
        head.bias.zero_()
    right = torch.zeros(1, 4, 3)
    right[0, :, 1] = 1.0
    with torch.no_grad():
        assert float(aux.letter_loss(head, hidden, right, torch.tensor(4.0))) < 1e-6
        assert float(aux.letter_loss(head, hidden, right.roll(1, -1), torch.tensor(4.0))) > 10.0


def test_a_joint_token_decoder_gives_its_hidden_state_too():
    cfg = tiny_config(letter_head=1.0)
    samples = synthetic_samples(2)
    vocab = ["<pad>", "A", "B", "C"]
    model = Stgt(cfg.model, len(vocab), random_buffers())
    batch = batch_of(samples, vocab)
    hidden = []
    model(batch.tokens, batch.gloss_mask, batch.inputs, None, hidden)
    assert hidden[0].shape == (*batch.frame_mask.shape, cfg.model.d_model)


# ---- back-translation -------------------------------------------------------------------------


def test_features_by_hand_and_per_sequence_in_a_batch():
    # Two frames: the wrist 0.5 right of the neck, the elbow 0.25 below it; in frame 1 hand
    # point 1 moves 0.1 right and 0.2 down of the wrist (every other hand point on the wrist).
    x = np.zeros((2, len(rec.USED), 2), np.float32)
    x[:, rec.USED.index(rec.R_HAND):] = [0.5, 0.0]
    x[:, rec.USED.index(rec.R_ELBOW)] = [0.0, 0.25]
    x[1, rec.USED.index(rec.R_HAND) + 1] = [0.6, 0.2]
    f = rec.features(x)
    half = f.shape[1] // 2
    assert f.shape == (2, rec.n_features()) and half == 20 * 2 + 4
    expected = np.zeros((2, half), np.float32)
    expected[:, 40:44] = [0.5, 0.0, 0.0, 0.25]  # wrist - neck, elbow - neck
    expected[1, 0:2] = [0.1 * rec.HAND_SCALE, 0.2 * rec.HAND_SCALE]  # point 1 - wrist, scaled
    np.testing.assert_allclose(f[:, :half], expected, atol=1e-6)
    np.testing.assert_allclose(f[:, half:], [np.zeros(half), expected[1] - expected[0]], atol=1e-6)
    # In a batch, each sequence's features are its own (velocity does not cross sequences).
    batch = np.stack([x, x[::-1].copy()])
    got = rec.features_torch(torch.from_numpy(batch)).numpy()
    np.testing.assert_allclose(got[0], f, atol=1e-6)
    np.testing.assert_allclose(got[1], rec.features(x[::-1].copy()), atol=1e-6)


@pytest.mark.skipif(not (JUDGE / "model.safetensors").exists(), reason="no committed recogniser")
def test_the_back_translation_loss_prefers_the_recording_and_leaves_the_recogniser_frozen(tmp_path):
    model, cfg = rec.open_checkpoint(JUDGE)
    vocab = {g: k + 1 for k, g in enumerate(cfg.vocab)}
    # A "recording": the corpus's own ground truth of one word, when the corpus is here.
    data = ROOT / "data" / "gsg-12.5"
    if not (data / "manifest.json").exists():
        pytest.skip("no gsg-12.5 corpus")
    entry = json.loads((data / "manifest.json").read_text())["splits"]["dev"][0]
    from stgt_train.data import _read_sample

    s = _read_sample(data / entry["file"], entry)
    truth = torch.from_numpy(s.frames).unsqueeze(0).requires_grad_(True)
    mean = truth.detach().mean(1, keepdim=True).expand_as(truth).clone().requires_grad_(True)
    for p in model.parameters():
        p.requires_grad_(False)
    letters = torch.tensor(float(len(s.glosses)))
    good = aux.back_translation_loss(model, vocab, truth, [s], 300, letters)
    bad = aux.back_translation_loss(model, vocab, mean, [s], 300, letters)
    assert math.isfinite(float(good.detach())) and float(good.detach()) < float(bad.detach())
    bad.backward()
    assert mean.grad.abs().sum() > 0
    assert all(p.grad is None for p in model.parameters())


# ---- config and checkpoint --------------------------------------------------------------------


def test_the_weights_default_to_zero_round_trip_and_are_checked():
    base = json.loads((ROOT / "configs" / "models" / "default.json").read_text())
    plain = config_mod.from_json(base)
    assert (plain.train.hand_bones, plain.train.letter_head, plain.train.back_translation) == (0, 0, 0)
    assert "hand_bones" not in plain.to_json()["train"]  # a plain run's config.json is unchanged
    for name in config_mod.AUXILIARY:
        obj = json.loads(json.dumps(base))
        obj["train"][name] = 0.25
        cfg = config_mod.from_json(obj)
        assert getattr(cfg.train, name) == 0.25
        assert config_mod.from_json(cfg.to_json()) == cfg
        for bad in (-1.0, float("nan"), float("inf")):
            obj["train"][name] = bad
            with pytest.raises(config_mod.ConfigError, match=name):
                config_mod.from_json(obj)
    for path in sorted((ROOT / "configs").glob("*/*.json")):
        config_mod.load(path)


def test_candle_writes_the_step_0_checkpoint_but_refuses_to_train_the_terms(host_tools, corpus, tmp_path):
    cfg = tiny_config(variant="pt", hand_bones=0.5)
    path = tmp_path / "c.json"
    path.write_text(json.dumps(cfg.to_json()))
    run([host_tools, "train", "--init-only", "--data", corpus, "--config", path, "--out", tmp_path / "run"])
    r = run_failing([host_tools, "train", "--data", corpus, "--config", path, "--out", tmp_path / "run", "--resume"])
    assert "train.hand_bones" in r.stderr


def run_failing(cmd):
    import subprocess

    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    assert r.returncode != 0, f"{cmd} succeeded"
    return r


def test_a_run_with_every_term_saves_a_checkpoint_host_tools_loads_without_the_head(host_tools, corpus, tmp_path):
    back = 0.1 if (JUDGE / "model.safetensors").exists() else 0.0
    cfg = tiny_config(variant="pt", steps=4, eval_every=2, hand_bones=0.1, letter_head=0.1, back_translation=back)
    path = tmp_path / "c.json"
    path.write_text(json.dumps(cfg.to_json()))
    outs = {}
    for name, stop in (("full", None), ("parts", 2)):
        out = tmp_path / name
        run([host_tools, "train", "--init-only", "--data", corpus, "--config", path, "--out", out])
        opts = dict(data=corpus, config=cfg, out=out, resume=True, config_path=path, progress=False,
                    recogniser=JUDGE if back else None)
        state = train(Options(**opts, stop_after=stop))
        if stop:
            state = train(Options(**opts))
        outs[name] = (out, state)
    out, state = outs["full"]
    assert state.step == 4
    saved = ckpt.load_tensors(out / "model.safetensors")
    assert not any("letter" in k for k in saved)
    head = ckpt.load_tensors(out / aux.Auxiliary.FILE)
    assert set(head) == {f"{p}letter_head.{n}" for p in ("", "m.", "v.") for n in ("weight", "bias")}
    # The strict loader of host-tools reads the checkpoint and decodes from it.
    run([host_tools, "infer", "--checkpoint", out, "--glosses", "A", "--out", tmp_path / "a.pose", "--max-frames", "5"])
    # Resumed through the letter head's saved state, the run is the uninterrupted one.
    assert outs["parts"][1].train_curve == state.train_curve
    a, b = ckpt.load_tensors(out / "last.safetensors"), ckpt.load_tensors(outs["parts"][0] / "last.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)
