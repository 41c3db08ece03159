"""The float STGT in PyTorch: the same function, parameter names and shapes as the candle model
(`host-tools/src/model/`, docs/TENSORS.md), so a checkpoint moves between the two unchanged.

Every module here mirrors one file there; the agreement tests (`tests/test_agreement.py`) hold the
two to 1e-4 on fixture batches. Attention logits are `(q / sqrt(d_k)) k^T + add`, where `add` carries
the graph bias (already scaled by 1/sqrt(d_k), as eq. 6 and eq. 8 divide it) and the -1e9 masks.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig

#: Additive logit for masked positions; finite so a fully masked row stays NaN-free (candle's MASKED).
MASKED = -1e9

#: Joints per frame (`stgt_core::graph::JOINTS`).
JOINTS = 50

#: The causal half of the temporal chain Laplacian row at offsets 0 and 1
#: (`stgt_core::graph::temporal_offset_bias`).
CHAIN = (1.0, -0.5)


def sinusoidal(start: int, length: int, d: int) -> torch.Tensor:
    """Rows `start..start+length` of eq. 4's encoding, `(length, d)`, computed in float64 as candle does."""
    p = torch.arange(start, start + length, dtype=torch.float64).unsqueeze(1)
    c = torch.arange(d)
    i2 = (c - c % 2).to(torch.float64)
    angle = p / torch.pow(torch.tensor(10000.0, dtype=torch.float64), i2 / d)
    pe = torch.where(c % 2 == 0, torch.sin(angle), torch.cos(angle))
    return pe.to(torch.float32)


def temporal_offsets(n: int) -> list[float]:
    """Chain-Laplacian row by offset `0..n` (1, -1/2, 0, ...)."""
    return [CHAIN[i] if i < len(CHAIN) else 0.0 for i in range(n)]


class Attention(nn.Module):
    """Multi-head attention with separate q/k/v/o projections (`attention.rs`)."""

    def __init__(self, d: int, heads: int):
        super().__init__()
        self.q = nn.Linear(d, d)
        self.k = nn.Linear(d, d)
        self.v = nn.Linear(d, d)
        self.o = nn.Linear(d, d)
        self.heads = heads
        self.scale = 1.0 / math.sqrt(d // heads)

    def split(self, x: torch.Tensor) -> torch.Tensor:
        n, length, d = x.shape
        return x.view(n, length, self.heads, d // self.heads).transpose(1, 2)

    def forward(
        self,
        x: torch.Tensor,
        src: torch.Tensor,
        add: torch.Tensor | None,
        need_weights: bool = False,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        q = self.split(self.q(x) * self.scale)
        k = self.split(self.k(src))
        v = self.split(self.v(src))
        # With a learnable `add` (the graph biases) the fused kernel falls back to a slow path that
        # scans the logits for fully masked rows; the plain composition is faster there.
        if need_weights or (add is not None and add.requires_grad):
            logits = q @ k.transpose(-1, -2)
            if add is not None:
                logits = logits + add
            weights = torch.softmax(logits, dim=-1)
            out = weights @ v
        else:
            # One fused kernel; q is already scaled, so the kernel's own scale is 1.
            weights = None
            out = F.scaled_dot_product_attention(q, k, v, attn_mask=add, scale=1.0)
        n, h, length, dk = out.shape
        out = out.transpose(1, 2).reshape(n, length, h * dk)
        return self.o(out), weights


class Ffn(nn.Module):
    """`fc2(relu(fc1(x)))`."""

    def __init__(self, d: int, hidden: int):
        super().__init__()
        self.fc1 = nn.Linear(d, hidden)
        self.fc2 = nn.Linear(hidden, d)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(torch.relu(self.fc1(x)))


class Gate(nn.Module):
    """Gated fusion of eq. 9-10: `out = gcn + sigmoid(w1 y + w2 gcn + w3 gsa) * (gsa - gcn)`."""

    def __init__(self, d: int):
        super().__init__()
        self.w1 = nn.Linear(d, d)
        self.w2 = nn.Linear(d, d, bias=False)
        self.w3 = nn.Linear(d, d, bias=False)

    def forward(self, y, gcn, gsa):
        gate = torch.sigmoid(self.w1(y) + self.w2(gcn) + self.w3(gsa))
        return gcn + gate * (gsa - gcn)


def _bias_values(init: str, lsym_like: torch.Tensor, diagonal: torch.Tensor) -> torch.Tensor:
    """The S-GSA / T-GSA bias start (`BiasInit`): `L_sym`, the normalised adjacency, or zeros."""
    if init == "lsym":
        return lsym_like.clone()
    if init == "adjacency":
        return torch.where(diagonal, torch.zeros_like(lsym_like), -lsym_like)
    return torch.zeros_like(lsym_like)


class Spatial(nn.Module):
    """S-GSA (eq. 6) and/or spatial GCN (eq. 7) over the joints of each frame, `(N, G, d)`."""

    def __init__(self, d, heads, branches, lsym: torch.Tensor, init: str):
        super().__init__()
        with_attn, with_gcn = branches
        g = lsym.shape[0]
        self.register_buffer("lsym", lsym.clone(), persistent=False)
        self.d = d
        if with_attn:
            one = _bias_values(init, lsym, torch.eye(g, dtype=torch.bool))
            self.bias = nn.Parameter(one.unsqueeze(0).repeat(heads, 1, 1))
            self.attn = Attention(d, heads)
        else:
            self.bias = None
            self.attn = None
        self.gcn = nn.Linear(d, d) if with_gcn else None
        self.gate = Gate(d) if with_attn and with_gcn else None

    def forward(self, y: torch.Tensor) -> torch.Tensor:
        gsa = gcn = None
        if self.attn is not None:
            gsa, _ = self.attn(y, y, (self.bias * self.attn.scale).unsqueeze(0))
        if self.gcn is not None:
            gcn = torch.sigmoid(self.gcn(torch.matmul(self.lsym, y)))
        if self.gate is not None:
            return self.gate(y, gcn, gsa)
        return gsa if gsa is not None else gcn


class Temporal(nn.Module):
    """Causal T-GSA (eq. 8, bias by relative offset) and/or temporal GCN over frames, `(N, T, d)`."""

    def __init__(self, d, heads, branches, max_offset: int, init: str):
        super().__init__()
        with_attn, with_gcn = branches
        self.max_offset = max_offset
        self.d = d
        chain = torch.tensor(temporal_offsets(max_offset))
        if with_attn:
            diagonal = torch.arange(max_offset) == 0
            one = _bias_values(init, chain, diagonal)
            self.bias = nn.Parameter(one.unsqueeze(0).repeat(heads, 1))
            self.attn = Attention(d, heads)
        else:
            self.bias = None
            self.attn = None
        self.gcn = nn.Linear(d, d) if with_gcn else None
        self.gate = Gate(d) if with_attn and with_gcn else None

    def logit_add(self, t: int, device) -> torch.Tensor:
        """`(h, t, t)`: the scaled relative-offset bias plus the causal mask."""
        i = torch.arange(t, device=device).unsqueeze(1)
        j = torch.arange(t, device=device).unsqueeze(0)
        idx = (i - j).clamp(0, self.max_offset - 1)
        mask = torch.where(j <= i, 0.0, MASKED).to(self.bias.dtype)
        return self.bias[:, idx] * self.attn.scale + mask

    def forward(self, y: torch.Tensor) -> torch.Tensor:
        t = y.shape[1]
        gsa = gcn = None
        if self.attn is not None:
            gsa, _ = self.attn(y, y, self.logit_add(t, y.device).unsqueeze(0))
        if self.gcn is not None:
            prev = F.pad(y[:, :-1], (0, 0, 1, 0))  # y_{t-1}, zero before the first frame
            gcn = torch.sigmoid(self.gcn(CHAIN[0] * y + CHAIN[1] * prev))
        if self.gate is not None:
            return self.gate(y, gcn, gsa)
        return gsa if gsa is not None else gcn


class EncoderBlock(nn.Module):
    def __init__(self, d, heads, ffn):
        super().__init__()
        self.self_attn = Attention(d, heads)
        self.norm1 = nn.LayerNorm(d)
        self.ffn = Ffn(d, ffn)
        self.norm2 = nn.LayerNorm(d)


class Encoder(nn.Module):
    """Gloss embedding * sqrt(d) + PE, post-LN self-attention blocks (`encoder.rs`)."""

    def __init__(self, vocab: int, cfg: ModelConfig):
        super().__init__()
        self.d = cfg.d_model
        self.embed = nn.Embedding(vocab, self.d)
        self.layers = nn.ModuleList(
            EncoderBlock(self.d, cfg.heads, cfg.ffn) for _ in range(cfg.encoder_layers)
        )

    def forward(self, tokens: torch.Tensor, key_add: torch.Tensor) -> torch.Tensor:
        s = tokens.shape[1]
        x = self.embed(tokens) * math.sqrt(self.d) + sinusoidal(0, s, self.d).to(tokens.device)
        for block in self.layers:
            x = block.norm1(x + block.self_attn(x, x, key_add)[0])
            x = block.norm2(x + block.ffn(x))
        return x


class JointBlock(nn.Module):
    def __init__(self, cfg: ModelConfig, lsym: torch.Tensor):
        super().__init__()
        d, h = cfg.d_model, cfg.heads
        self.spatial = Spatial(d, h, cfg.spatial_branches(), lsym, cfg.bias_init)
        self.norm_s = nn.LayerNorm(d)
        self.temporal = Temporal(d, h, cfg.temporal_branches(), cfg.max_offset, cfg.bias_init)
        self.norm_t = nn.LayerNorm(d)
        self.cross_attn = Attention(d, h)
        self.norm_c = nn.LayerNorm(d)
        self.ffn = Ffn(d, cfg.ffn)
        self.norm_f = nn.LayerNorm(d)


class JointDecoder(nn.Module):
    """Joint-token decoder of the STGT variants (`decoder.rs`): every joint of every frame a token."""

    def __init__(self, cfg: ModelConfig, lsym: torch.Tensor, laplacian_pe: torch.Tensor):
        super().__init__()
        d = cfg.d_model
        self.d = d
        self.register_buffer("laplacian_pe", laplacian_pe.clone(), persistent=False)
        self.joint_in = nn.Linear(3, d)
        self.pe_proj = nn.Linear(laplacian_pe.shape[1], d, bias=False)
        self.layers = nn.ModuleList(JointBlock(cfg, lsym) for _ in range(cfg.decoder_layers))
        self.joint_out = nn.Linear(d, 3)
        self.counter_out = nn.Linear(d, 1)

    def forward(self, memory, key_add, inputs, alignment: list | None, hidden: list | None = None):
        b, t, g, _ = inputs.shape
        d = self.d
        x = (
            self.joint_in(inputs)
            + self.pe_proj(self.laplacian_pe)
            + sinusoidal(0, t, d).to(inputs.device).unsqueeze(1)
        ).reshape(b * t, g, d)
        for blk in self.layers:
            y = blk.norm_s(x + blk.spatial(x))
            y = y.view(b, t, g, d).transpose(1, 2).reshape(b * g, t, d)
            y = blk.norm_t(y + blk.temporal(y))
            y = y.view(b, g * t, d)
            c, w = blk.cross_attn(y, memory, key_add, need_weights=alignment is not None)
            if alignment is not None:
                _, h, _, s = w.shape
                alignment.append(w.reshape(b, h * g, t, s))
            y = blk.norm_c(y + c)
            y = blk.norm_f(y + blk.ffn(y))
            x = y.view(b, g, t, d).transpose(1, 2).reshape(b * t, g, d)
        x = x.view(b, t, g, d)
        if hidden is not None:
            hidden.append(x.mean(2))
        return self.joint_out(x), self.counter_out(x.mean(2)).squeeze(-1)


class FrameBlock(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d, h = cfg.d_model, cfg.heads
        self.self_attn = Attention(d, h)
        self.norm1 = nn.LayerNorm(d)
        self.cross_attn = Attention(d, h)
        self.norm2 = nn.LayerNorm(d)
        self.ffn = Ffn(d, cfg.ffn)
        self.norm3 = nn.LayerNorm(d)


class FrameDecoder(nn.Module):
    """Frame-token decoder, the Progressive Transformers baseline (`pt.rs`)."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        d = cfg.d_model
        self.d = d
        self.frame_in = nn.Linear(JOINTS * 3, d)
        self.layers = nn.ModuleList(FrameBlock(cfg) for _ in range(cfg.decoder_layers))
        self.joint_out = nn.Linear(d, JOINTS * 3)
        self.counter_out = nn.Linear(d, 1)

    def forward(self, memory, key_add, inputs, alignment: list | None, hidden: list | None = None):
        b, t, g, c = inputs.shape
        i = torch.arange(t, device=inputs.device)
        mask = torch.where(i.unsqueeze(0) <= i.unsqueeze(1), 0.0, MASKED)
        x = self.frame_in(inputs.reshape(b, t, g * c)) + sinusoidal(0, t, self.d).to(inputs.device)
        for blk in self.layers:
            x = blk.norm1(x + blk.self_attn(x, x, mask)[0])
            cr, w = blk.cross_attn(x, memory, key_add, need_weights=alignment is not None)
            if alignment is not None:
                alignment.append(w)
            x = blk.norm2(x + cr)
            x = blk.norm3(x + blk.ffn(x))
        if hidden is not None:
            hidden.append(x)
        return self.joint_out(x).view(b, t, g, 3), self.counter_out(x).squeeze(-1)


class Stgt(nn.Module):
    """The whole model. `state_dict()` names equal the candle checkpoint's parameter names."""

    def __init__(self, cfg: ModelConfig, vocab_size: int, buffers: dict[str, torch.Tensor]):
        super().__init__()
        self.cfg = cfg
        self.encoder = Encoder(vocab_size, cfg)
        if cfg.variant == "pt":
            self.decoder = FrameDecoder(cfg)
        else:
            self.decoder = JointDecoder(cfg, buffers["buffers.lsym"], buffers["buffers.laplacian_pe"])

    def encode(self, tokens: torch.Tensor, gloss_mask: torch.Tensor):
        """Memory `(B, S, d)` and the key mask `(B, 1, 1, S)` (0 for glosses, -1e9 for padding)."""
        key_add = ((1.0 - gloss_mask) * MASKED)[:, None, None, :]
        return self.encoder(tokens, key_add), key_add

    def forward(self, tokens, gloss_mask, inputs, alignment: list | None = None, hidden: list | None = None):
        """Teacher-forced joints `(B, T, G, 3)` and counter `(B, T)` from inputs `(B, T, G, 3)`.
        A `hidden` list receives the decoder's last hidden state per frame `(B, T, d)` (the mean
        over joints for the joint-token decoders), for training-only heads."""
        memory, key_add = self.encode(tokens, gloss_mask)
        return self.decoder(memory, key_add, inputs, alignment, hidden)
