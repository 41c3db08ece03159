"""The training run: the recipe of `host-tools train` on PyTorch, one process or many (torchrun).

- The run starts from the checkpoint `host-tools train --init-only` writes (vocabulary, rest frame,
  graph buffers and the seeded initial weights all come from the Rust side, the one definition of
  each), so a run can move between this trainer and candle's in both directions with `--resume`.
- Each step's global batch is `batch_indices(seed, step)`, bit for bit the candle trainer's; with
  N data-parallel ranks, rank r takes its contiguous share and the loss is normalised by the whole
  batch's masks, so N processes compute the gradient one process would.
- Noise and scheduled-sampling picks are drawn per sequence from (seed, step, position in the
  batch): they do not depend on padding or on how the batch is split.
- Every `eval_every` steps rank 0 writes last.safetensors, optimizer.safetensors, state.json,
  loss.png, and model.safetensors when the dev loss is the best so far (optionally a snapshot per
  evaluation for curves).
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from tqdm import tqdm

from . import checkpoint as ckpt
from . import data as data_mod
from .auxiliary import Auxiliary, letter_spans
from .config import Config
from .loss import learning_rate, objective
from .model import JOINTS, Stgt


class TrainError(RuntimeError):
    """A run that cannot start or continue; the message says why."""


@dataclass
class Options:
    data: Path
    config: Config
    out: Path
    resume: bool = False
    host_tools: str = "host-tools"
    config_path: Path | None = None
    device: str = "auto"
    snapshots: bool = False
    progress: bool = True
    stop_after: int | None = None
    recogniser: Path | None = None  # the frozen recogniser of `back_translation` (not the judge)


@dataclass
class Dist:
    rank: int = 0
    world: int = 1

    @property
    def main(self) -> bool:
        return self.rank == 0


def _mix(*parts: int) -> int:
    """A 63-bit seed from integers (SplitMix64 over their sequence)."""
    rng = data_mod.SplitMix64(0)
    for p in parts:
        rng.state = (rng.state ^ (p & data_mod.SplitMix64.MASK)) & data_mod.SplitMix64.MASK
        rng.next_u64()
    return rng.next_u64() >> 1


def pick_device(name: str) -> torch.device:
    """`auto` is the GPU of this rank (LOCAL_RANK) where there is one, else the CPU."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda":
        local = int(os.environ.get("LOCAL_RANK", 0))
        torch.cuda.set_device(local)
        return torch.device("cuda", local)
    return torch.device(name)


def init_distributed(device: torch.device) -> Dist:
    """Joins the torchrun process group (NCCL on GPUs, gloo on CPUs), or runs as one process."""
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1:
        return Dist()
    dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return Dist(dist.get_rank(), dist.get_world_size())


def share(count: int, d: Dist) -> tuple[int, int]:
    """This rank's contiguous part `(start, len)` of `count` sequences."""
    base, extra = divmod(count, d.world)
    start = d.rank * base + min(d.rank, extra)
    return start, base + (1 if d.rank < extra else 0)


def perturb(batch: data_mod.Batch, seed: int, step: int, first: int, noise: float, share_p: float, observed):
    """Adds input noise and draws the self-feeding picks per sequence; returns the picks `(B, T, 1, 1)`."""
    b, t = batch.frame_mask.shape
    picked = torch.zeros(b, t, 1, 1)
    for i in range(b):
        g = torch.Generator().manual_seed(_mix(seed, step, first + i))
        n = min(batch.lengths[i][0], t)
        if noise > 0.0:
            batch.inputs[i, :n] += noise * torch.randn((n, JOINTS, 3), generator=g)
        if share_p > 0.0:
            u = torch.rand(n, generator=g)
            picked[i, 1:n, 0, 0] = (u[1:] < share_p).float()
    return picked * observed.view(1, 1, JOINTS, 1)


def rank_batch(samples, d: Dist, vocab_index, rest, observed, tc, step: int):
    """This rank's share of the global batch `samples` of `step`: the padded batch with its input
    noise, the self-feeding picks, and the global loss denominators."""
    full = data_mod.make_batch(samples, vocab_index, rest, tc.max_frames)
    denominators = (full.weights.sum() * 3.0, full.frame_mask.sum())
    first, count = share(len(samples), d)
    if d.world > 1:
        # Built from this rank's sequences alone: it pads only to its own longest.
        batch = data_mod.make_batch(samples[first : first + count], vocab_index, rest, tc.max_frames)
    else:
        batch = full
    feed_share = tc.self_feed * step / max(tc.steps, 1)
    picked = perturb(batch, tc.seed, step, first, tc.input_noise, feed_share, observed)
    return batch, picked, denominators


@torch.no_grad()
def self_feed(model, batch: data_mod.Batch, picked: torch.Tensor, passes: int) -> None:
    """Scheduled sampling (multi-pass, Mihaylova & Martins 2019): picked inputs become the model's
    own detached prediction of the previous frame, pass after pass."""
    if not picked.any():
        return
    truth = batch.inputs.clone()
    for _ in range(max(passes, 1)):
        pred, _ = model(batch.tokens, batch.gloss_mask, batch.inputs)
        shifted = torch.cat([truth[:, :1], pred[:, :-1]], dim=1)
        batch.inputs = shifted * picked + truth * (1.0 - picked)


def train_step(model, net, opt, samples, d: Dist, vocab_index, rest, observed, tc, step: int, device,
               extra: Auxiliary | None = None) -> float:
    """One optimiser step on the global batch `samples` of `step`; returns the batch's loss.
    `net` is `model`, or its DDP wrapper when there are several ranks; `extra` adds the
    training-only hand terms and steps the letter head."""
    batch, picked, denominators = rank_batch(samples, d, vocab_index, rest, observed, tc, step)
    batch, picked = batch.to(device), picked.to(device)
    first, count = share(len(samples), d)
    mine = samples[first : first + count]
    letters = torch.tensor(float(sum(len(s.glosses) for s in samples)), device=device)
    autocast = torch.autocast("cuda", dtype=torch.bfloat16) if device.type == "cuda" else nullcontext()
    with autocast:
        self_feed(model, batch, picked, tc.self_feed_passes)
        loss, _ = objective(
            net, batch, tc.counter_weight, tc.guided_attention, tc.guided_width,
            tuple(x.to(device) for x in denominators), extra, mine, letters,
        )
    # DDP averages gradients over ranks; each rank's loss is its share of the global sum.
    (loss * d.world).backward()
    lr = learning_rate(step, tc.steps, tc.lr_max, tc.lr_min, tc.warmup)
    for group in opt.param_groups:
        group["lr"] = lr
    opt.step()
    opt.zero_grad(set_to_none=True)
    if extra is not None:
        if d.world > 1 and extra.head is not None:
            # The head is outside DDP: average its gradients as DDP does the model's.
            for p in extra.head.parameters():
                if p.grad is not None:
                    dist.all_reduce(p.grad)
                    p.grad /= d.world
        extra.step(lr)
    lv = torch.tensor([float(loss.detach())], device=device)
    if d.world > 1:
        dist.all_reduce(lv)
    return float(lv)


def dev_loss(model, dev: list, vocab_index, rest, cfg, device) -> float:
    total, count = 0.0, 0
    with torch.no_grad():
        for i in range(0, len(dev), cfg.train.batch):
            chunk = dev[i : i + cfg.train.batch]
            batch = data_mod.make_batch(chunk, vocab_index, rest, cfg.train.max_frames).to(device)
            loss, _ = objective(model, batch, cfg.train.counter_weight)
            total += float(loss) * len(chunk)
            count += len(chunk)
    return total / count if count else float("nan")


def init_checkpoint(opts: Options) -> None:
    """Asks host-tools for the step-0 checkpoint (the one definition of graph, vocabulary, rest frame
    and initialisation)."""
    tc = opts.config.train
    cmd = [
        opts.host_tools, "train", "--init-only",
        "--data", str(opts.data), "--config", str(opts.config_path), "--out", str(opts.out),
        "--steps", str(tc.steps), "--batch", str(tc.batch), "--seed", str(tc.seed),
    ]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True)
    except FileNotFoundError:
        raise TrainError(
            f"cannot run {opts.host_tools!r}: build it (`cargo build --release -p host-tools --features float`) and pass "
            "--host-tools target/release/host-tools"
        ) from None
    if r.returncode != 0:
        raise TrainError(f"host-tools train --init-only failed: {r.stderr.strip()}")


def optimizer_state(opt: torch.optim.Optimizer, names: dict) -> dict[str, torch.Tensor]:
    out = {}
    for p, name in names.items():
        st = opt.state.get(p, {})
        out[f"m.{name}"] = st.get("exp_avg", torch.zeros_like(p))
        out[f"v.{name}"] = st.get("exp_avg_sq", torch.zeros_like(p))
    return out


def load_optimizer_state(opt, names: dict, saved: dict, step: int, origin: Path) -> None:
    for p, name in names.items():
        m, v = saved.get(f"m.{name}"), saved.get(f"v.{name}")
        if m is None or v is None:
            raise TrainError(f"{origin}: optimizer state lacks m./v.{name}")
        if m.shape != p.shape or v.shape != p.shape:
            raise TrainError(f"{origin}: optimizer state of {name} has shape {list(m.shape)}, expected {list(p.shape)}")
        opt.state[p] = {
            "step": torch.tensor(float(step)),
            "exp_avg": m.to(p.device).clone(),
            "exp_avg_sq": v.to(p.device).clone(),
        }


@dataclass
class Run:
    """A resumable run as loaded from its checkpoint directory."""

    model: Stgt
    opt: torch.optim.AdamW
    names: dict
    meta: dict
    buffers: dict
    state: ckpt.State

    @staticmethod
    def load(out: Path, cfg: Config, device) -> "Run":
        meta = ckpt.load_meta(out)
        tensors = ckpt.load_tensors(out / "last.safetensors")
        state = ckpt.load_state(out)
        buffers = {k: tensors[k] for k in ckpt.BUFFERS if k in tensors}
        missing = [k for k in ckpt.BUFFERS if k not in buffers]
        if missing:
            raise TrainError(f"{out / 'last.safetensors'}: missing buffer(s) {missing}")
        model = Stgt(cfg.model, len(meta["vocab"]), buffers)
        ckpt.assign(model, tensors, out / "last.safetensors")
        model.to(device)
        names = {p: n for n, p in model.named_parameters()}
        tc = cfg.train
        opt = torch.optim.AdamW(
            model.parameters(), lr=tc.lr_max, betas=(0.9, 0.999), eps=1e-8, weight_decay=tc.weight_decay
        )
        load_optimizer_state(opt, names, ckpt.load_tensors(out / "optimizer.safetensors"), state.step, out)
        return Run(model, opt, names, meta, buffers, state)


def train(opts: Options) -> ckpt.State:
    cfg, tc = opts.config, opts.config.train
    device = pick_device(opts.device)
    d = init_distributed(device)
    data = data_mod.load(opts.data)
    if not data.splits["train"]:
        raise TrainError("the data set has no training samples")
    out = Path(opts.out)
    if d.main:
        if opts.resume:
            if not (out / "state.json").exists():
                raise TrainError(f"--resume: no resumable run in {out}")
            ckpt.check_resumable(out, cfg, data.fps)
        else:
            if (out / "state.json").exists():
                raise TrainError(
                    f"{out} already holds a training run; pass --resume to continue it or choose another --out"
                )
            init_checkpoint(opts)
    if d.world > 1:
        dist.barrier()

    run = Run.load(out, cfg, device)
    model, opt, names, meta, buffers, state = run.model, run.opt, run.names, run.meta, run.buffers, run.state
    extra = Auxiliary(
        tc, cfg.model.d_model, meta["vocab"], letter_spans(opts.data) if tc.letter_head > 0.0 else None,
        opts.recogniser, device,
    )
    if extra.head is not None and (out / Auxiliary.FILE).exists():
        extra.load(ckpt.load_tensors(out / Auxiliary.FILE), state.step, out / Auxiliary.FILE)
    elif extra.head is not None and state.step > 0:
        raise TrainError(f"--resume: {out} has no {Auxiliary.FILE} with the letter head of step {state.step}")
    ddp = (
        torch.nn.parallel.DistributedDataParallel(model, device_ids=[device.index] if device.type == "cuda" else None)
        if d.world > 1
        else model
    )

    vocab_index = data_mod.vocabulary_index(meta["vocab"])
    rest = buffers["buffers.rest_frame"].numpy().reshape(JOINTS, 3)
    observed = buffers["buffers.joint_observed"].to(torch.float32)
    train_set = data.splits["train"]
    lengths = [len(s.frames) for s in train_set]
    dev = [s for s in data.splits["dev"] if all(g in vocab_index for g in s.glosses)]
    end = tc.steps if opts.stop_after is None else min(state.step + opts.stop_after, tc.steps)
    bar = tqdm(total=tc.steps, initial=state.step, disable=not (opts.progress and d.main), unit="step", dynamic_ncols=True)
    started, seconds_before = time.monotonic(), state.seconds
    window = [0.0, 0]
    terms: dict[str, float] = {}
    while state.step < end:
        step = state.step
        samples = [train_set[i] for i in data_mod.batch_indices(lengths, tc.batch, tc.seed, step)]
        lv = train_step(model, ddp, opt, samples, d, vocab_index, rest, observed, tc, step, device, extra)
        if not np.isfinite(lv):
            raise TrainError(f"training diverged at step {step}: loss {lv}")
        window[0] += lv
        window[1] += 1
        for k, v in extra.last.items():
            terms[k] = terms.get(k, 0.0) + v
        state.step += 1
        bar.update(1)
        bar.set_postfix_str(f"loss {lv:.5f}")
        if state.step % max(tc.eval_every, 1) == 0 or state.step == end:
            state.train_curve.append((state.step, window[0] / window[1]))
            shown = "".join(f"  {k} {v / window[1]:.5f}" for k, v in terms.items())
            window, terms = [0.0, 0], {}
            if d.main:
                model.eval()
                dv = dev_loss(model, dev, vocab_index, rest, cfg, device) if dev else state.train_curve[-1][1]
                model.train()
                state.dev_curve.append((state.step, dv))
                weights = {**model.state_dict(), **buffers}
                if state.best_dev is None or dv < state.best_dev:
                    state.best_dev = dv
                    ckpt.save(out, cfg, meta, weights, "model.safetensors")
                if opts.snapshots:
                    (out / "snapshots").mkdir(exist_ok=True)
                    ckpt.save_tensors(out / "snapshots" / f"step-{state.step:06d}.safetensors", weights)
                state.seconds = seconds_before + time.monotonic() - started
                ckpt.save(out, cfg, meta, weights, "last.safetensors")
                ckpt.save_tensors(out / "optimizer.safetensors", optimizer_state(opt, names))
                if extra.head is not None:
                    # Training-only: never in model.safetensors, which host-tools loads strictly.
                    ckpt.save_tensors(out / Auxiliary.FILE, extra.state())
                ckpt.write_atomic(out / "state.json", json.dumps(state.to_json(), indent=2).encode())
                ckpt.loss_png(out / "loss.png", state)
                line = f"step {state.step}: train {state.train_curve[-1][1]:.5f}  dev {dv:.5f}{shown}  ({state.seconds:.0f} s)"
                if bar.disable:
                    print(line, flush=True)
                else:
                    bar.write(line)
            if d.world > 1:
                dist.barrier()
    bar.close()
    if d.world > 1:
        dist.destroy_process_group()
    return state
