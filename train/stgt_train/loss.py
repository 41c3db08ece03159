"""The training objective of `host-tools/src/train/loss.rs`: masked joint MSE + counter MSE + the
optional guided-attention penalty, and the learning-rate schedule (`train/schedule.rs`). The
training-only hand terms (`auxiliary.py`), which candle does not implement, join through `extra`."""

from __future__ import annotations

import math

import torch

from .data import Batch


def learning_rate(step: int, total: int, lr_max: float, lr_min: float, warmup: int) -> float:
    """Before step `step` (0-based) of `total`: linear warm-up, then cosine decay to `lr_min`."""
    if step < warmup:
        return lr_max * (step + 1) / warmup
    span = max(total - warmup, 1)
    progress = min((step - warmup) / span, 1.0)
    return lr_min + 0.5 * (lr_max - lr_min) * (1.0 + math.cos(math.pi * progress))


def guide(lengths: list[tuple[int, int]], t_max: int, s_max: int, width: float) -> torch.Tensor:
    """`(B, 1, T, S)`: `1 - exp(-((n+1/2)/N - (t+1/2)/T)^2 / 2g^2)`, 0 on padding (DC-TTS)."""
    g = torch.zeros(len(lengths), 1, t_max, s_max, dtype=torch.float64)
    for i, (frames, glosses) in enumerate(lengths):
        t = (torch.arange(min(t_max, frames), dtype=torch.float64) + 0.5) / frames
        n = (torch.arange(min(s_max, glosses), dtype=torch.float64) + 0.5) / glosses
        x = n.unsqueeze(0) - t.unsqueeze(1)
        g[i, 0, : len(t), : len(n)] = 1.0 - torch.exp(-x * x / (2.0 * width * width))
    return g.to(torch.float32)


def objective(
    model: torch.nn.Module,
    batch: Batch,
    counter_weight: float,
    guided_attention: float = 0.0,
    guided_width: float = 0.2,
    denominators: tuple[torch.Tensor, torch.Tensor] | None = None,
    extra=None,
    samples: list | None = None,
    letters: float | None = None,
):
    """`(total, joint MSE)` of one batch.

    `extra` (an `auxiliary.Auxiliary`) adds the training-only hand terms, over `samples` (the
    batch's sequences) and `letters` (the global batch's letter count; this batch's if absent).

    `denominators` = (3 x sum of joint weights, sum of frame mask) of the whole global batch: with
    data-parallel ranks each holding part of it, every rank divides by the global sums, so the sum
    of the ranks' losses (DDP averages, the caller scales by the world size) is the loss of the
    whole batch, and so are the gradients.
    """
    alignment = [] if guided_attention > 0.0 else None
    hidden = [] if extra is not None and extra.needs_hidden else None
    joints, counter = model(batch.tokens, batch.gloss_mask, batch.inputs, alignment, hidden)
    if denominators is None:
        denom = (batch.weights.sum() * 3.0).clamp_min(1e-6)
        frames = batch.frame_mask.sum().clamp_min(1e-6)
    else:
        denom, frames = (d.clamp_min(1e-6) for d in denominators)
    joint = ((joints - batch.targets).square() * batch.weights).sum() / denom
    cmse = ((counter - batch.counter).square() * batch.frame_mask).sum() / frames
    total = joint + counter_weight * cmse
    if alignment:
        _, _, t, s = alignment[0].shape
        g = guide(batch.lengths, t, s, guided_width).to(joints.device)
        penalty = sum((a * g).sum() / frames / a.shape[1] for a in alignment)
        total = total + penalty * (guided_attention / len(alignment))
    if extra is not None and extra.active:
        if letters is None:
            letters = batch.gloss_mask.sum()
        total = total + extra.terms(joints, hidden[0] if hidden else None, batch, samples, frames, letters)
    return total, joint
