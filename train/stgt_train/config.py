"""The model + train config JSON of `configs/models/*.json` and `configs/experiments/*.json`, read
with the rules of `host-tools/src/model/config.rs`: unknown fields are rejected, defaults match,
ranges are checked."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

#: The network's tables as the Rust side defines them (`host-tools schema --variants --json`
#: writes this file; a host-tools test keeps it equal to the export).
NETWORK = json.loads(Path(__file__).with_name("network.json").read_text())


def _branches(sub):
    return None if sub is None else (sub["attention"], sub["gcn"])


#: Variant -> (spatial branches, temporal branches) as (attention, GCN); `pt` has neither.
BRANCHES = {
    name: None if v["spatial"] is None else (_branches(v["spatial"]), _branches(v["temporal"]))
    for name, v in NETWORK["variants"].items()
}
GRAPHS = tuple(NETWORK["graphs"])
BIAS_INITS = tuple(NETWORK["bias_inits"])
#: The optional weights of the training-only hand terms (`auxiliary.py`), all 0 by default.
AUXILIARY = ("hand_bones", "letter_head", "back_translation")


class ConfigError(ValueError):
    """A config no model or run can be built from; the message names the file and the field."""


@dataclass(frozen=True)
class ModelConfig:
    variant: str
    graph: str
    d_model: int
    heads: int
    encoder_layers: int
    decoder_layers: int
    ffn: int
    laplacian_pe: int
    max_offset: int
    bias_init: str

    def spatial_branches(self):
        return BRANCHES[self.variant][0]

    def temporal_branches(self):
        return BRANCHES[self.variant][1]

    def validate(self) -> None:
        if self.variant not in BRANCHES:
            raise ConfigError(f"unknown variant {self.variant!r}; expected one of {list(BRANCHES)}")
        if self.graph not in GRAPHS:
            raise ConfigError(f"unknown graph {self.graph!r}; expected one of {list(GRAPHS)}")
        if self.bias_init not in BIAS_INITS:
            raise ConfigError(f"unknown bias_init {self.bias_init!r}; expected one of {list(BIAS_INITS)}")
        if self.d_model <= 0 or self.heads <= 0:
            raise ConfigError("d_model and heads must be positive")
        if self.d_model % self.heads:
            raise ConfigError(f"d_model {self.d_model} is not divisible by heads {self.heads}")
        if self.ffn <= 0:
            raise ConfigError("ffn must be positive")
        if self.max_offset < 2:
            raise ConfigError("max_offset must be at least 2")
        if not 1 <= self.laplacian_pe < 50:
            raise ConfigError("laplacian_pe must be in 1..50")


@dataclass(frozen=True)
class TrainConfig:
    steps: int
    batch: int
    lr_max: float
    lr_min: float
    warmup: int
    weight_decay: float
    input_noise: float
    counter_weight: float
    eval_every: int
    seed: int
    max_frames: int
    self_feed: float = 0.0
    self_feed_passes: int = 1
    guided_attention: float = 0.0
    guided_width: float = 0.2
    # Training-only terms on the hands (auxiliary.py, issue 9 item 6); 0 leaves them out.
    hand_bones: float = 0.0
    letter_head: float = 0.0
    back_translation: float = 0.0

    def validate(self) -> None:
        if self.batch <= 0:
            raise ConfigError("batch must be positive")
        if not 0.0 <= self.self_feed <= 1.0:
            raise ConfigError("self_feed must be in 0..=1")
        if not (self.guided_attention >= 0.0 and self.guided_attention != float("inf")):
            raise ConfigError("guided_attention must be a finite weight >= 0")
        for name in AUXILIARY:
            w = getattr(self, name)
            if not (isinstance(w, (int, float)) and 0.0 <= w < float("inf")):
                raise ConfigError(f"{name} must be a finite weight >= 0")
        if not (0.0 < self.guided_width < float("inf")):
            raise ConfigError("guided_width must be positive")
        if self.max_frames <= 0:
            raise ConfigError("max_frames must be positive")


@dataclass(frozen=True)
class Config:
    model: ModelConfig
    train: TrainConfig = field()

    def to_json(self) -> dict:
        train = dataclasses.asdict(self.train)
        # At 0 the auxiliary weights are left out, so a plain run's config.json is what it was
        # before they existed and older host-tools still read it.
        for name in AUXILIARY:
            if train[name] == 0.0:
                del train[name]
        return {"model": dataclasses.asdict(self.model), "train": train}

    def with_train(self, **changes) -> "Config":
        return Config(self.model, dataclasses.replace(self.train, **changes))


def _build(cls, obj, where: str):
    if not isinstance(obj, dict):
        raise ConfigError(f"{where}: expected an object")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(obj) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {unknown}")
    try:
        return cls(**obj)
    except TypeError as e:  # a required field is missing
        raise ConfigError(f"{where}: {e}") from None


def from_json(obj, origin: str = "config") -> Config:
    """A validated config from parsed JSON; `origin` names the file in errors."""
    if not isinstance(obj, dict) or set(obj) != {"model", "train"}:
        raise ConfigError(f"{origin}: expected {{\"model\": ..., \"train\": ...}} (see configs/models/default.json)")
    cfg = Config(_build(ModelConfig, obj["model"], f"{origin}: model"), _build(TrainConfig, obj["train"], f"{origin}: train"))
    try:
        cfg.model.validate()
        cfg.train.validate()
    except ConfigError as e:
        raise ConfigError(f"{origin}: {e}") from None
    return cfg


def load(path: Path) -> Config:
    """Reads and validates a config file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ConfigError(f"reading config {path}: {e.strerror}") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"{path}: not JSON ({e})") from None
    return from_json(obj, str(path))
