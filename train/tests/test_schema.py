"""The PyTorch model against the network's one table (stgt-core `model::schema`, exported by
`host-tools schema`): every parameter and buffer a checkpoint of this trainer holds is one the table
names, with its shape, and nothing is missing; the variant table config.py reads is the export."""

from __future__ import annotations

import json
import subprocess

import pytest

from conftest import random_buffers, tiny_config
from stgt_train import checkpoint as ckpt
from stgt_train import config as config_mod
from stgt_train.model import Stgt

VOCAB = 6


def export(host_tools, *args) -> dict:
    out = subprocess.run([str(host_tools), "schema", *map(str, args), "--json"],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def test_the_variant_table_is_the_exported_one(host_tools):
    assert export(host_tools, "--variants") == config_mod.NETWORK


@pytest.mark.parametrize("variant", sorted(config_mod.BRANCHES))
@pytest.mark.parametrize("graph", config_mod.GRAPHS)
def test_the_model_holds_exactly_the_schemas_checkpoint_tensors(host_tools, tmp_path, variant, graph):
    cfg = tiny_config(variant, graph)
    path = tmp_path / "config.json"
    path.write_text(json.dumps(cfg.to_json()))
    schema = export(host_tools, "--config", path, "--vocab", VOCAB)
    want = {t["name"]: t["shape"] for t in schema["tensors"] if t["checkpoint"]}
    buffers = random_buffers()
    model = Stgt(cfg.model, VOCAB, buffers)
    have = {k: list(v.shape) for k, v in model.state_dict().items()}
    have.update({k: list(buffers[k].shape) for k in ckpt.BUFFERS})
    assert have == want
    # The device file adds each attention's four activation scales (and may add refine scales).
    device_only = {t["name"] for t in schema["tensors"] if not t["checkpoint"]}
    assert all(n.endswith("_scale") for n in device_only)
