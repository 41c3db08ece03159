"""The corpus directory `host-tools data build` writes (manifest.json + {train,dev,test}/*.pose), read
with pose-format, and the batches of `host-tools/src/train/` (`loss.rs` `make_batch`,
`schedule.rs` `batch_indices`)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from pose_format import Pose

from .model import JOINTS

MANIFEST_VERSION = 1
SPLITS = ("train", "dev", "test")


class DataError(ValueError):
    """A corpus that cannot be read; the message names the file."""


@dataclass
class Sample:
    id: str
    glosses: list[str]
    frames: np.ndarray  # (T, G, 3) float32, shoulder widths, neck at the origin
    confidence: np.ndarray  # (T, G) float32, 0 where unknown


@dataclass
class Dataset:
    fps: float
    splits: dict[str, list[Sample]]


def _read_sample(path: Path, entry: dict) -> Sample:
    try:
        pose = Pose.read(path.read_bytes())
    except OSError as e:
        raise DataError(f"reading {path}: {e.strerror}") from None
    except Exception as e:  # pose-format raises bare struct/value errors on bad files
        raise DataError(f"{path}: not a readable .pose file ({e})") from None
    data = np.asarray(pose.body.data.data, dtype=np.float32)
    conf = np.asarray(pose.body.confidence, dtype=np.float32)
    if data.ndim != 4 or data.shape[2] != JOINTS or data.shape[3] != 3:
        raise DataError(f"{path}: expected the 50-joint XYZ layout, got data of shape {data.shape}")
    if data.shape[1] < 1 and data.shape[0] > 0:
        raise DataError(f"{path}: no people in the file")
    return Sample(
        id=entry["id"],
        glosses=list(entry["glosses"]),
        frames=np.ascontiguousarray(data[:, 0]),
        confidence=np.ascontiguousarray(conf[:, 0]),
    )


def load(dir: Path) -> Dataset:
    """Reads every split of a corpus directory."""
    dir = Path(dir)
    path = dir / "manifest.json"
    try:
        m = json.loads(path.read_text())
    except OSError:
        raise DataError(f"reading {path} (build one with `host-tools data build`)") from None
    except json.JSONDecodeError as e:
        raise DataError(f"{path} is not a data-set manifest ({e})") from None
    if m.get("format") != "stgt-dataset" or m.get("version") != MANIFEST_VERSION:
        raise DataError(
            f"{path}: format {m.get('format')!r} version {m.get('version')}, "
            f"expected stgt-dataset version {MANIFEST_VERSION}"
        )
    if m.get("joints") != JOINTS:
        raise DataError(f"{path}: {m.get('joints')} joints, expected {JOINTS}")
    splits = {
        name: [_read_sample(dir / e["file"], e) for e in m["splits"].get(name, [])] for name in SPLITS
    }
    return Dataset(fps=float(m["fps"]), splits=splits)


class SplitMix64:
    """`host_tools::rng::Rng` (over `stgt_core::hash::SplitMix64`), bit for bit, so batches
    follow the candle trainer's order."""

    MASK = (1 << 64) - 1

    def __init__(self, seed: int):
        self.state = (seed ^ 0x5DEECE66D1CE4E5B) & self.MASK

    def next_u64(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & self.MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & self.MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & self.MASK
        return z ^ (z >> 31)

    def below(self, n: int) -> int:
        return self.next_u64() % n

    def shuffle(self, items: list) -> None:
        for i in range(len(items) - 1, 0, -1):
            j = self.below(i + 1)
            items[i], items[j] = items[j], items[i]


def batch_indices(lengths: list[int], batch: int, seed: int, step: int) -> list[int]:
    """Sample indices of `step`: a permutation per epoch, sorted by length within windows of 8
    batches (less padding), batches shuffled (`train::batch_indices`)."""
    n = len(lengths)
    per_epoch = max(-(-n // batch), 1)
    epoch = step // per_epoch
    rng = SplitMix64(((seed * 0x9E3779B9) + epoch + 1) & SplitMix64.MASK)
    order = list(range(n))
    rng.shuffle(order)
    for w in range(0, n, batch * 8):
        order[w : w + batch * 8] = sorted(order[w : w + batch * 8], key=lambda i: lengths[i])
    batches = [order[i : i + batch] for i in range(0, n, batch)]
    rng.shuffle(batches)
    # Rust's swap_remove(k) returns element k.
    return batches[step % per_epoch]


@dataclass
class Batch:
    tokens: torch.Tensor  # (B, S) int64
    gloss_mask: torch.Tensor  # (B, S)
    inputs: torch.Tensor  # (B, T, G, 3)
    targets: torch.Tensor  # (B, T, G, 3)
    weights: torch.Tensor  # (B, T, G, 1)
    frame_mask: torch.Tensor  # (B, T)
    counter: torch.Tensor  # (B, T)
    lengths: list[tuple[int, int]]  # full frame count and gloss count per sequence

    def to(self, device) -> "Batch":
        moved = {k: (v.to(device) if isinstance(v, torch.Tensor) else v) for k, v in vars(self).items()}
        return Batch(**moved)


def vocabulary_index(vocab: list[str]) -> dict[str, int]:
    return {g: i for i, g in enumerate(vocab) if i > 0}


def make_batch(
    samples: list[Sample],
    vocab_index: dict[str, int],
    rest: np.ndarray,
    max_frames: int,
    noise_std: float = 0.0,
    generator: torch.Generator | None = None,
) -> Batch:
    """A padded batch: input t is frame t-1 with unknown joints blended to the rest frame (the rest
    frame before frame 0 and after the end), targets cut at `max_frames`, counter t/(T-1)."""
    b = len(samples)
    s_max = max([len(s.glosses) for s in samples] + [1])
    t_max = max([min(len(s.frames), max_frames) for s in samples] + [1])
    tokens = np.zeros((b, s_max), np.int64)
    gmask = np.zeros((b, s_max), np.float32)
    inputs = np.broadcast_to(rest, (b, t_max, JOINTS, 3)).copy()
    targets = np.zeros((b, t_max, JOINTS, 3), np.float32)
    weights = np.zeros((b, t_max, JOINTS, 1), np.float32)
    fmask = np.zeros((b, t_max), np.float32)
    counter = np.zeros((b, t_max), np.float32)
    lengths = []
    for i, s in enumerate(samples):
        try:
            ids = [vocab_index[g] for g in s.glosses]
        except KeyError as e:
            raise DataError(f"sample {s.id}: unknown gloss {e.args[0]!r}") from None
        tokens[i, : len(ids)] = ids
        gmask[i, : len(ids)] = 1.0
        n = len(s.frames)
        t_len = min(n, max_frames)
        lengths.append((n, len(s.glosses)))
        c = np.clip(s.confidence[: t_len - 1], 0.0, 1.0)[..., None] if t_len > 1 else None
        if c is not None:
            inputs[i, 1:t_len] = c * s.frames[: t_len - 1] + (1.0 - c) * rest
        if 0 < t_len < t_max:
            # Input t_len is still frame t_len-1 (Rust: `t > t_len` only goes to rest).
            c_last = np.clip(s.confidence[t_len - 1], 0.0, 1.0)[:, None]
            inputs[i, t_len] = c_last * s.frames[t_len - 1] + (1.0 - c_last) * rest
        targets[i, :t_len] = s.frames[:t_len]
        weights[i, :t_len, :, 0] = np.clip(s.confidence[:t_len], 0.0, 1.0)
        fmask[i, :t_len] = 1.0
        counter[i, :t_len] = np.arange(t_len) / (n - 1) if n > 1 else 1.0
    batch = Batch(
        tokens=torch.from_numpy(tokens),
        gloss_mask=torch.from_numpy(gmask),
        inputs=torch.from_numpy(inputs.astype(np.float32)),
        targets=torch.from_numpy(targets),
        weights=torch.from_numpy(weights),
        frame_mask=torch.from_numpy(fmask),
        counter=torch.from_numpy(counter),
        lengths=lengths,
    )
    if noise_std > 0.0:
        batch.inputs += noise_std * torch.randn(batch.inputs.shape, generator=generator)
    return batch
