"""One process of a DDP training run on the CPU (gloo), started by torch.multiprocessing in
tests/bench/generate/test_train.py; it sets what torchrun would set and trains."""

from __future__ import annotations

import os
from pathlib import Path

import torch

from pipeline.bench.generate.train import train_generator


def train_process(rank: int, world: int, port: int, dataset, config, out_dir: Path, result_dir: Path) -> None:
    """Train as process ``rank`` of ``world``; write its history and final weights to result_dir/rank<k>.pt."""
    os.environ.update(RANK=str(rank), LOCAL_RANK=str(rank), WORLD_SIZE=str(world), MASTER_ADDR="127.0.0.1",
                      MASTER_PORT=str(port))
    torch.set_num_threads(1)
    result = train_generator(dataset, config, out_dir, seed=0, device="cpu")
    torch.save({"history": result.history, "state_dict": result.state_dict}, Path(result_dir) / f"rank{rank}.pt")
