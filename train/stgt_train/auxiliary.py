"""Training-only loss terms against regression to the mean on the hands (issue 9 item 6).

Each term has a train-config weight that defaults to 0; at 0 the term is not computed and the run is
the plain recipe of `loss.objective`, bit for bit. None of them changes the model that is saved:

- `hand_bones`: bone length and bone direction of the two hand trees (`core/src/graph/edges.rs`
  `hand_tree`, the OpenPose hand: five chains of four from the wrist point). MSE on joint
  positions is minimised by the average of the letters a frame could show, which shortens and bends
  the fingers towards each other; a length and an angle term per bone penalise that average
  directly (the length term relative to the recorded bone, so short finger bones count as much as
  long ones). Weighted by the confidence of both end points, so the untracked left hand of the gsg
  lexicon adds nothing.
- `letter_head`: a linear layer on the decoder's last hidden state predicts, for every frame, the
  letter the recording shows there (the manifest's `meta.letters[i].frames`, end exclusive; in the
  cross-fade between two letters the target is half each). The head exists only in training: its
  weights and optimiser moments live in `aux.safetensors`, never in `model.safetensors`.
- `back_translation`: the CTC loss of a frozen letter recogniser (`recognise.py`) reading the
  model's teacher-forced joints against the word's letters. The recogniser that judges a run must be another checkpoint (another seed):
  otherwise the model is graded by the function it was trained to please.

Every term is a sum over this rank's sequences divided by a count of the whole global batch
(frames, or letters), like `loss.objective`, so data-parallel ranks add up to the one-process loss.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from . import recognise as rec
from .data import DataError, Sample
from .model import JOINTS

#: The first (wrist) point of each hand (`core/src/graph/joints.rs`).
R_HAND = rec.R_HAND
L_HAND = R_HAND - rec.HAND_POINTS


def hand_tree(base: int) -> list[tuple[int, int]]:
    """(parent, child) of the 20 bones of the hand whose wrist point is `base` (edges.rs `hand_tree`)."""
    out = []
    for finger in range(5):
        first = base + 1 + 4 * finger
        out += [(base, first), (first, first + 1), (first + 1, first + 2), (first + 2, first + 3)]
    return out


#: Both hands' bones, left then right, as in `CONNECTIVITY`.
HAND_BONES = hand_tree(L_HAND) + hand_tree(R_HAND)
_PARENT = torch.tensor([p for p, _ in HAND_BONES])
_CHILD = torch.tensor([c for _, c in HAND_BONES])

#: A recorded bone shorter than this (shoulder widths) is measured in absolute terms instead.
BONE_FLOOR = 0.01
#: Squared length added under the square root (and the cosine's floor), so a zero-length bone has a gradient.
DIRECTION_EPS = 1e-6


def bone_loss(joints: torch.Tensor, targets: torch.Tensor, weights: torch.Tensor, frames: torch.Tensor) -> torch.Tensor:
    """Sum over frames and hand bones of `(|p| - |q|)^2 / max(|q|, floor)^2 + (1 - cos(p, q))`,
    each weighted by both end points' confidence, divided by `frames` x bones.

    `joints`, `targets`: `(B, T, G, 3)`; `weights`: `(B, T, G, 1)`; `frames`: the global frame count.
    """
    parent, child = _PARENT.to(joints.device), _CHILD.to(joints.device)
    p = joints[:, :, child] - joints[:, :, parent]
    q = targets[:, :, child] - targets[:, :, parent]
    w = weights[:, :, child, 0] * weights[:, :, parent, 0]
    lp = p.square().sum(-1).add(DIRECTION_EPS).sqrt()
    lq = q.square().sum(-1).add(DIRECTION_EPS).sqrt()
    length = (lp - lq).square() / lq.clamp_min(BONE_FLOOR).square()
    direction = 1.0 - F.cosine_similarity(p, q, dim=-1, eps=DIRECTION_EPS)
    return ((length + direction) * w).sum() / (frames * len(HAND_BONES))


def letter_spans(data_dir: Path) -> dict[str, list[tuple[int, int]]]:
    """Sequence id -> `(start, end)` frames of each of its letters, in the order of its glosses
    (the manifest's `meta.letters`; the clip's own `letter` name, e.g. `ü` for the gloss `Ü`, is
    not used)."""
    path = Path(data_dir) / "manifest.json"
    try:
        m = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise DataError(f"reading {path}: {e}") from None
    out = {}
    for entries in m.get("splits", {}).values():
        for e in entries:
            try:
                out[e["id"]] = [(int(l["frames"][0]), int(l["frames"][1])) for l in e["meta"]["letters"]]
                ok = len(out[e["id"]]) == len(e["glosses"])
            except (KeyError, TypeError, IndexError, ValueError):
                ok = False
            if not ok:
                raise DataError(
                    f"{path}: entry {e.get('id')!r} lacks meta.letters[].frames for each of its glosses "
                    "(letter_head needs a corpus built by `host-tools data build`)"
                ) from None
    return out


def letter_targets(samples: list[Sample], spans: dict, letters: dict[str, int], t_max: int) -> torch.Tensor:
    """`(B, T, L)`: per frame the share of each letter the recording shows (rows sum to 1 on the
    frames of a sequence, 0 on padding)."""
    out = torch.zeros(len(samples), t_max, len(letters))
    for i, s in enumerate(samples):
        if s.id not in spans:
            raise DataError(f"sample {s.id}: no letter spans in the manifest")
        n = min(len(s.frames), t_max)
        if len(spans[s.id]) != len(s.glosses):
            raise DataError(f"sample {s.id}: {len(spans[s.id])} letter spans for {len(s.glosses)} glosses")
        for (start, end), letter in zip(spans[s.id], s.glosses):
            if letter not in letters:
                raise DataError(f"sample {s.id}: letter {letter!r} is not in the training vocabulary")
            out[i, max(start, 0) : min(end, n), letters[letter]] += 1.0
        out[i, :n] /= out[i, :n].sum(-1, keepdim=True).clamp_min(1.0)
    return out


def letter_loss(head: nn.Module, hidden: torch.Tensor, targets: torch.Tensor, frames: torch.Tensor) -> torch.Tensor:
    """Soft cross-entropy of `head(hidden)` `(B, T, L)` against `targets`, summed over frames, / `frames`."""
    logp = F.log_softmax(head(hidden), dim=-1)
    return -(targets * logp).sum() / frames


def back_translation_loss(recogniser: rec.Recogniser, vocab: dict[str, int], joints: torch.Tensor,
                          samples: list[Sample], max_frames: int, letters: torch.Tensor) -> torch.Tensor:
    """CTC loss of the frozen `recogniser` reading `joints` `(B, T, G, 3)` against each sequence's
    letters, summed over sequences, / `letters` (the global letter count)."""
    b, t = joints.shape[:2]
    lengths = torch.tensor([max(min(len(s.frames), max_frames, t), 1) for s in samples])
    x = joints[:, :, rec.USED, :2]
    mask = (torch.arange(t, device=joints.device)[None, :] < lengths.to(joints.device)[:, None])[..., None, None]
    # Beyond a sequence's end the joints are padding; hold its last frame so no feature jumps.
    last = x[torch.arange(b), (lengths - 1).clamp_min(0).to(joints.device)].unsqueeze(1)
    x = torch.where(mask, x, last)
    feats = rec.features_torch(x)
    lp = recogniser(feats, lengths)
    try:
        tgt = torch.tensor([vocab[g] for s in samples for g in s.glosses])
    except KeyError as e:
        raise DataError(f"letter {e.args[0]!r} is not in the recogniser's vocabulary") from None
    tlen = torch.tensor([len(s.glosses) for s in samples])
    ctc = F.ctc_loss(lp.transpose(0, 1).float(), tgt, lengths, tlen, blank=rec.BLANK, reduction="sum", zero_infinity=True)
    return ctc / letters


class Auxiliary:
    """The weighted auxiliary terms of one run and the training-only state they need (the letter
    head and its AdamW moments, the frozen recogniser)."""

    FILE = "aux.safetensors"

    def __init__(self, tc, d_model: int, vocab: list[str], spans: dict | None = None,
                 recogniser: Path | None = None, device=None):
        self.tc = tc
        self.spans = spans
        self.head = None
        self.opt = None
        self.recogniser = None
        self.last: dict[str, float] = {}
        if tc.letter_head > 0.0:
            if spans is None:
                raise DataError("letter_head needs the corpus's letter spans")
            self.letters = {g: i - 1 for i, g in enumerate(vocab) if i > 0}  # vocab[0] is <pad>
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(tc.seed)
                self.head = nn.Linear(d_model, len(self.letters)).to(device)
            self.opt = torch.optim.AdamW(self.head.parameters(), lr=tc.lr_max, betas=(0.9, 0.999), eps=1e-8,
                                         weight_decay=tc.weight_decay)
        if tc.back_translation > 0.0:
            if recogniser is None:
                raise DataError("back_translation > 0 needs --recogniser DIR (a checkpoint that is not the judge)")
            model, cfg = rec.open_checkpoint(Path(recogniser))
            for p in model.parameters():
                p.requires_grad_(False)
            # Training mode without dropout: the same function as eval mode, and a cuDNN GRU can
            # only be differentiated in training mode.
            self.recogniser = model.to(device).train()
            for m in self.recogniser.modules():
                if isinstance(m, nn.Dropout):
                    m.eval()
            self.rec_vocab = {g: k + 1 for k, g in enumerate(cfg.vocab)}

    @property
    def active(self) -> bool:
        return self.tc.hand_bones > 0.0 or self.head is not None or self.recogniser is not None

    @property
    def needs_hidden(self) -> bool:
        return self.head is not None

    def terms(self, joints, hidden, batch, samples, frames, letters) -> torch.Tensor:
        """The weighted sum of the active terms of one batch (`samples` are its sequences)."""
        total = joints.new_zeros(())
        self.last = {}
        if self.tc.hand_bones > 0.0:
            v = bone_loss(joints, batch.targets, batch.weights, frames)
            self.last["bones"] = float(v.detach())
            total = total + self.tc.hand_bones * v
        if self.head is not None:
            tgt = letter_targets(samples, self.spans, self.letters, joints.shape[1]).to(joints.device)
            v = letter_loss(self.head, hidden, tgt, frames)
            self.last["letters"] = float(v.detach())
            total = total + self.tc.letter_head * v
        if self.recogniser is not None:
            v = back_translation_loss(self.recogniser, self.rec_vocab, joints, samples, self.tc.max_frames, letters)
            self.last["ctc"] = float(v.detach())
            total = total + self.tc.back_translation * v
        return total

    def step(self, lr: float) -> None:
        if self.opt is not None:
            for group in self.opt.param_groups:
                group["lr"] = lr
            self.opt.step()
            self.opt.zero_grad(set_to_none=True)

    def state(self) -> dict[str, torch.Tensor]:
        """The letter head's weights and AdamW moments (empty without a head)."""
        if self.head is None:
            return {}
        out = {}
        for name, p in self.head.named_parameters():
            st = self.opt.state.get(p, {})
            out[f"letter_head.{name}"] = p.detach()
            out[f"m.letter_head.{name}"] = st.get("exp_avg", torch.zeros_like(p))
            out[f"v.letter_head.{name}"] = st.get("exp_avg_sq", torch.zeros_like(p))
        return out

    def load(self, saved: dict[str, torch.Tensor], step: int, origin: Path) -> None:
        if self.head is None:
            return
        for name, p in self.head.named_parameters():
            keys = [f"letter_head.{name}", f"m.letter_head.{name}", f"v.letter_head.{name}"]
            missing = [k for k in keys if k not in saved]
            if missing:
                raise DataError(f"{origin}: lacks {missing}")
            if any(tuple(saved[k].shape) != tuple(p.shape) for k in keys):
                raise DataError(f"{origin}: letter head {name} has another shape than {list(p.shape)}")
            with torch.no_grad():
                p.copy_(saved[keys[0]])
            if step > 0:
                self.opt.state[p] = {
                    "step": torch.tensor(float(step)),
                    "exp_avg": saved[keys[1]].to(p.device).clone(),
                    "exp_avg_sq": saved[keys[2]].to(p.device).clone(),
                }


__all__ = [
    "Auxiliary", "HAND_BONES", "JOINTS", "back_translation_loss", "bone_loss", "hand_tree",
    "letter_loss", "letter_spans", "letter_targets",
]
