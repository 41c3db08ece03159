"""Two data-parallel processes (gloo, batch B/2 each) compute the gradient one process computes on B."""

from __future__ import annotations

import socket

import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from conftest import random_buffers, synthetic_samples, tiny_config
from stgt_train.data import vocabulary_index
from stgt_train.loss import objective
from stgt_train.model import Stgt
from stgt_train.trainer import Dist, rank_batch, self_feed

VOCAB = ["<pad>", "A", "B", "C"]
BATCH = 6
STEP = 40  # late enough for scheduled sampling to pick inputs


def gradients(d: Dist, cfg) -> dict[str, torch.Tensor]:
    torch.manual_seed(0)
    buffers = random_buffers()
    model = Stgt(cfg.model, len(VOCAB), buffers)
    net = torch.nn.parallel.DistributedDataParallel(model) if d.world > 1 else model
    samples = synthetic_samples(BATCH)
    rest = buffers["buffers.rest_frame"].numpy()
    batch, picked, den = rank_batch(
        samples, d, vocabulary_index(VOCAB), rest, buffers["buffers.joint_observed"], cfg.train, STEP
    )
    self_feed(model, batch, picked, cfg.train.self_feed_passes)
    loss, _ = objective(net, batch, cfg.train.counter_weight, cfg.train.guided_attention, cfg.train.guided_width, den)
    (loss * d.world).backward()
    return {n: p.grad.detach().clone() for n, p in model.named_parameters()}


def worker(rank: int, world: int, port: int, cfg, out):
    dist.init_process_group("gloo", init_method=f"tcp://127.0.0.1:{port}", rank=rank, world_size=world)
    torch.set_num_threads(1)
    grads = gradients(Dist(rank, world), cfg)
    if rank == 0:
        out.put({k: v.numpy() for k, v in grads.items()})
    dist.barrier()
    dist.destroy_process_group()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_average_to_the_one_process_gradient():
    cfg = tiny_config(steps=50, batch=BATCH, input_noise=0.05, self_feed=0.9, guided_attention=0.5)
    one = gradients(Dist(), cfg)
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    port = free_port()
    procs = [ctx.Process(target=worker, args=(r, 2, port, cfg, out)) for r in range(2)]
    for p in procs:
        p.start()
    two = out.get(timeout=300)
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    assert set(two) == set(one)
    worst = max(float((torch.from_numpy(two[k]) - one[k]).abs().max()) for k in one)
    scale = max(float(g.abs().max()) for g in one.values())
    assert scale > 1e-3, "gradients vanish: the comparison would be empty"
    assert worst <= 1e-5, f"DDP gradients differ from one process by {worst}"
