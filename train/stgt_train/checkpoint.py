"""The checkpoint directory of docs/TENSORS.md, read and written exactly as `host-tools` does:
config.json, meta.json, model.safetensors (best dev loss), last.safetensors + optimizer.safetensors +
state.json (resume), loss.png. Every file goes to a unique temporary name and is renamed into place,
so an interrupted run never leaves a half-written file."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from . import config as config_mod

BUFFERS = ("buffers.lsym", "buffers.laplacian_pe", "buffers.rest_frame", "buffers.joint_observed")


class CheckpointError(ValueError):
    """A checkpoint directory that cannot be used; the message names the file."""


@dataclass
class State:
    """`state.json` (`host_tools::train::State`)."""

    step: int = 0
    best_dev: float | None = None
    train_curve: list = field(default_factory=list)
    dev_curve: list = field(default_factory=list)
    seconds: float = 0.0

    def to_json(self) -> dict:
        return {
            "step": self.step,
            "best_dev": self.best_dev,
            "train_curve": [[s, v] for s, v in self.train_curve],
            "dev_curve": [[s, v] for s, v in self.dev_curve],
            "seconds": self.seconds,
        }


def write_atomic(path: Path, data: bytes) -> None:
    """Writes `data` to `path` through a unique temporary file in the same directory."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_tensors(path: Path, tensors: dict[str, torch.Tensor]) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        save_file({k: v.detach().to("cpu", torch.float32).contiguous() for k, v in tensors.items()}, tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_tensors(path: Path) -> dict[str, torch.Tensor]:
    try:
        return load_file(str(path))
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such file") from None
    except (SafetensorError, OSError) as e:
        raise CheckpointError(f"reading {path}: expected a safetensors file ({e})") from None


def load_json(path: Path):
    try:
        return json.loads(Path(path).read_text())
    except OSError:
        raise CheckpointError(f"reading {path}: no such file") from None
    except json.JSONDecodeError as e:
        raise CheckpointError(f"{path}: not JSON ({e})") from None


def load_meta(dir: Path) -> dict:
    meta = load_json(Path(dir) / "meta.json")
    if not isinstance(meta, dict) or not isinstance(meta.get("vocab"), list) or "fps" not in meta:
        raise CheckpointError(f"{Path(dir) / 'meta.json'}: expected {{\"vocab\": [...], \"fps\": ...}}")
    if not meta["vocab"] or meta["vocab"][0] != "<pad>":
        raise CheckpointError(f"{Path(dir) / 'meta.json'}: the vocabulary must start with <pad>")
    return meta


def load_state(dir: Path) -> State:
    obj = load_json(Path(dir) / "state.json")
    try:
        return State(
            step=int(obj["step"]),
            best_dev=obj["best_dev"],
            train_curve=[tuple(x) for x in obj["train_curve"]],
            dev_curve=[tuple(x) for x in obj["dev_curve"]],
            seconds=float(obj["seconds"]),
        )
    except (KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"{Path(dir) / 'state.json'}: expected the training state ({e})") from None


def assign(model: torch.nn.Module, tensors: dict[str, torch.Tensor], origin: Path) -> None:
    """Copies every parameter of `model` from `tensors`; names and shapes must all match."""
    own = model.state_dict()
    for name, param in own.items():
        if name not in tensors:
            raise CheckpointError(f"{origin}: missing tensor {name}")
        if tuple(tensors[name].shape) != tuple(param.shape):
            raise CheckpointError(
                f"{origin}: tensor {name} has shape {list(tensors[name].shape)}, expected {list(param.shape)}"
            )
        if not torch.isfinite(tensors[name]).all():
            raise CheckpointError(f"{origin}: tensor {name} holds NaN or infinity")
    model.load_state_dict({k: tensors[k] for k in own}, strict=True)


def save(dir: Path, cfg: config_mod.Config, meta: dict, tensors: dict[str, torch.Tensor], weights: str) -> None:
    """Writes config.json, meta.json and `weights` (parameters + buffers) into `dir`."""
    dir = Path(dir)
    dir.mkdir(parents=True, exist_ok=True)
    write_atomic(dir / "config.json", json.dumps(cfg.to_json(), indent=2).encode())
    write_atomic(dir / "meta.json", json.dumps(meta, indent=2).encode())
    save_tensors(dir / weights, tensors)


def loss_png(path: Path, state: State) -> None:
    """Train (blue) and dev (red) loss against step, log y."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=100)
    if state.train_curve:
        ax.plot(*zip(*state.train_curve), color="tab:blue", label="train")
    if state.dev_curve:
        ax.plot(*zip(*state.dev_curve), color="tab:red", label="dev")
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.grid(True, which="major", color="0.85")
    ax.legend()
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(dir=Path(path).parent, prefix=".loss.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        Path(tmp).unlink(missing_ok=True)


def check_resumable(dir: Path, cfg: config_mod.Config, fps: float) -> None:
    """The run in `dir` must have the same model config, the same train config but for `steps`,
    and the data set's fps."""
    saved = config_mod.load(Path(dir) / "config.json")
    meta = load_meta(dir)
    if meta["fps"] != fps:
        raise CheckpointError(f"--resume: {dir} was trained at {meta['fps']} fps, the data set is at {fps} fps")
    if saved.model != cfg.model:
        raise CheckpointError(f"--resume: {dir} was trained with a different model config")
    if saved.with_train(steps=cfg.train.steps).train != cfg.train:
        raise CheckpointError(f"--resume: train config differs from {dir} (only steps may change)")
