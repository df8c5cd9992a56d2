"""Training the generator on a task's train split: Adam on the per-group x0 loss, checkpoints
that a restarted run resumes from, one process or torch DDP under torchrun.

What a step does depends only on (seed, step): its global batch (`batch_rows`: the items in
a seeded order per epoch, batch after batch across epochs), its timesteps, noise and text
drops (`step_noise`, drawn for the whole global batch), and the dropout stream (reseeded per
step and process). So a run resumed from its checkpoint at step k (model, Adam state) ends
with the weights of an uninterrupted one, and a DDP run of W processes, each taking its
contiguous B/W rows of the global batch and weighting its loss by its share of the batch's
valid frames, computes the single-process loss and gradient (but for the order of float sums
and the dropout masks).

A checkpoint is ``torch.save`` of a dict (`save_checkpoint`): ``format``, ``task``, ``seed``,
``step`` (steps done), ``config`` (the `GeneratorConfig` fields), ``layout`` (the target's
groups and widths), ``dims`` (the denoiser's condition widths), ``max_frames``,
``normalisation`` (the train split's, `Normalisation.as_dict`), ``representation``,
``marker_sets``, ``model`` and ``optimiser`` state dicts and ``history`` (the logged losses).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.distributed as dist
import torch.utils.data

from pipeline.bench.checkpoint import CheckpointError, read_checkpoint
from pipeline.bench.evaluator.run import TextEmbedder
from pipeline.bench.generate.conditioning import (
    TEXT_TASKS,
    TargetLayout,
    condition,
    group_weights,
    loss_mask,
    target,
    target_layout,
)
from pipeline.bench.generate.denoiser import Denoiser
from pipeline.bench.generate.diffusion import cosine_schedule, q_sample, x0_loss
from pipeline.bench.generate.presets import GeneratorConfig

CHECKPOINT_FORMAT = 2  # 2: p2f generates the change since the last past frame (Condition.relative)
CHECKPOINT = "checkpoint.pt"
# fields of the config a resumed run may change: they do not change the steps' trajectory
RESUMABLE_CHANGES = ("steps", "task_steps", "checkpoint_every", "log_every", "sample_steps", "guidance")
Log = Callable[[int, Mapping[str, float]], None]


@dataclass(frozen=True)
class TrainResult:
    state_dict: dict[str, torch.Tensor]
    history: list[dict[str, float]]  # {"step", "loss", <group>...} every log_every steps
    steps: int  # steps done, in all
    resumed_from: int | None  # the checkpoint's step this run started from (None: from scratch)


# -- what a step draws ------------------------------------------------------------------------
def seed_of(*keys: int) -> int:
    """A 63-bit seed from integer keys (numpy's SeedSequence: distinct keys, unrelated streams)."""
    return int(np.random.SeedSequence([int(k) for k in keys]).generate_state(2, np.uint64)[0] >> np.uint64(1))


def batch_rows(n_items: int, batch_size: int, step: int, seed: int) -> list[tuple[int, int]]:
    """(epoch, item) of the ``batch_size`` items of global batch ``step``: the items in a seeded
    order per epoch (every item once an epoch), the batches one after another across epochs."""
    if n_items < 1:
        raise ValueError("batch_rows: an empty dataset")
    orders: dict[int, np.ndarray] = {}
    out = []
    for position in range(step * batch_size, (step + 1) * batch_size):
        epoch, k = divmod(position, n_items)
        if epoch not in orders:
            orders[epoch] = np.random.default_rng([seed, epoch]).permutation(n_items)
        out.append((epoch, int(orders[epoch][k])))
    return out


def step_noise(seed: int, step: int, shape: tuple[int, int, int], n_steps: int, cond_drop: float
               ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(t (B,) long in [0, n_steps), noise ``shape`` (B, T, D), drop (B,) bool at rate
    ``cond_drop``) of global batch ``step``, on the CPU."""
    g = torch.Generator().manual_seed(seed_of(seed, step))
    t = torch.randint(0, n_steps, (shape[0],), generator=g)
    noise = torch.randn(shape, generator=g)
    drop = torch.rand(shape[0], generator=g) < cond_drop
    return t, noise, drop


# -- processes ---------------------------------------------------------------------------------
def process_group(device: torch.device) -> tuple[int, int, bool]:
    """(rank, world size, whether this call started the process group): torchrun's WORLD_SIZE
    above 1 starts one (gloo on the CPU, nccl on CUDA) unless it is already there."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    started = False
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        started = True
    if dist.is_initialized():
        return dist.get_rank(), dist.get_world_size(), started
    return 0, 1, started


def default_device() -> torch.device:
    """cuda:LOCAL_RANK where CUDA is there, else the CPU."""
    if torch.cuda.is_available():
        return torch.device(f"cuda:{int(os.environ.get('LOCAL_RANK', '0'))}")
    return torch.device("cpu")


def _all_sum(x: torch.Tensor, world: int) -> torch.Tensor:
    if world > 1:
        dist.all_reduce(x)
    return x


# -- texts -------------------------------------------------------------------------------------
def split_texts(dataset) -> list[str]:
    """Every text a sample of a text-task dataset can carry, sorted: t2i picks one of its
    clip's texts each epoch, a2i's is its clip's action sentence."""
    if dataset.task == "t2i":
        texts = {str(x) for clip in dataset.clips for x in clip["text"] or [] if str(x).strip()}
    else:
        texts = {dataset.condition(i, dataset.clips[c])["text"] for i, (c, _, _) in enumerate(dataset.samples)}
    return sorted(texts)


def text_table(dataset, embedder: TextEmbedder | None) -> dict[str, np.ndarray] | None:
    """text -> (E,) sentence embedding of every text of the dataset, encoded in one sorted call
    (so a resumed run embeds them as the first run did); None for a task without text."""
    if dataset.task not in TEXT_TASKS:
        return None
    if embedder is None:
        raise ValueError(f"task {dataset.task!r} is conditioned on text: give the sentence embedder "
                         f"(pipeline.text.embedding.SentenceEncoder)")
    texts = split_texts(dataset)
    return dict(zip(texts, np.asarray(embedder.encode(texts), dtype=np.float32), strict=True))


def sentences(table: Mapping[str, np.ndarray] | None, texts: Sequence[str] | None) -> torch.Tensor | None:
    """(B, E) embeddings of a batch's texts from `text_table` (None without text)."""
    if table is None:
        return None
    return torch.as_tensor(np.stack([table[t] for t in texts]))


# -- model and batches -------------------------------------------------------------------------
def build_denoiser(config: GeneratorConfig, layout: TargetLayout, dims: Mapping[str, int | None],
                   max_frames: int) -> Denoiser:
    """The config's Denoiser for targets of ``layout`` and conditions of ``dims`` (`Condition.dims`)."""
    return Denoiser(layout.n_features, latent=config.latent, layers=config.layers, heads=config.heads, ff=config.ff,
                    dropout=config.dropout, cond_drop=config.cond_drop, max_frames=max_frames, **dims)


class _EpochItems(torch.utils.data.Dataset):
    """Items keyed (epoch, index): the dataset's text pick depends on the epoch."""

    def __init__(self, dataset):
        self.dataset = dataset

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, key: tuple[int, int]) -> dict[str, Any]:
        self.dataset.epoch = key[0]
        return self.dataset[key[1]]


class _StepBatches(torch.utils.data.Sampler):
    """This process's rows of the global batches of steps [start, stop)."""

    def __init__(self, n_items: int, batch_size: int, seed: int, start: int, stop: int, rank: int, world: int):
        self.args = n_items, batch_size, seed
        self.start, self.stop, self.rank, self.per_rank = start, stop, rank, batch_size // world

    def __len__(self) -> int:
        return max(0, self.stop - self.start)

    def __iter__(self) -> Iterator[list[tuple[int, int]]]:
        n_items, batch_size, seed = self.args
        for step in range(self.start, self.stop):
            yield batch_rows(n_items, batch_size, step, seed)[self.rank * self.per_rank:
                                                                (self.rank + 1) * self.per_rank]


def _to(batch: Mapping[str, Any], device: torch.device) -> dict[str, Any]:
    return {k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}


def sample_layout(dataset, one_stage: bool) -> TargetLayout:
    """The target layout of a dataset's samples."""
    groups = dataset.raw_sample(0)[0]
    return target_layout(dataset.task, {g: x.shape[1] for g, x in groups.items()}, one_stage)


# -- checkpoints -------------------------------------------------------------------------------
def save_checkpoint(path: str | os.PathLike, checkpoint: Mapping[str, Any]) -> None:
    """Write a checkpoint dict (module docstring) atomically: a temporary file renamed into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(path.name + ".partial")
    torch.save({"format": CHECKPOINT_FORMAT, **checkpoint}, partial)
    os.replace(partial, path)


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """The checkpoint dict of ``path`` on the CPU; CheckpointError naming the file and what was expected."""
    return read_checkpoint(path, "a generator", CHECKPOINT_FORMAT, "train one with `interact train`")


def _check_resumable(path: Path, saved: Mapping[str, Any], expected: Mapping[str, Any]) -> None:
    for field, value in expected.items():
        found = saved.get(field)
        if isinstance(value, Mapping) and isinstance(found, Mapping):  # name the entry that differs
            keys = [k for k in {**found, **value} if not (field == "config" and k in RESUMABLE_CHANGES)]
            differ = [k for k in keys if found.get(k) != value.get(k)]
            field, found, value = ((f"{field}.{differ[0]}", found.get(differ[0]), value.get(differ[0])) if differ
                                   else (field, None, None))
        if found != value:
            raise CheckpointError(f"{path}: field {field!r} is {found!r}; this run has {value!r}. Resume with the "
                                  f"run's own settings, or train into another folder")


# -- training ----------------------------------------------------------------------------------
def train_generator(dataset, config: GeneratorConfig, out_dir: str | os.PathLike, *, seed: int = 0,
                    embedder: TextEmbedder | None = None, log: Log | None = None,
                    device: str | torch.device | None = None, workers: int = 0) -> TrainResult:
    """Train a Denoiser on a task dataset's samples (`pipeline.bench.data.task_dataset` of the
    train split, normalised) for ``config.steps_for(task)`` steps, writing ``out_dir``/checkpoint.pt every
    ``config.checkpoint_every`` steps and at the end; resume from that file where it is there.

    ``embedder`` encodes the texts of t2i / a2i. ``log(step, {"loss", <group>: x0 loss})`` every
    ``config.log_every`` steps (process 0 only); on resume the checkpoint's logged steps are
    replayed first, so a log begun afresh holds what an uninterrupted run's holds.
    Under torchrun (WORLD_SIZE > 1) each process trains its share of every global batch with
    DDP (gloo on the CPU); process 0 writes the checkpoints. ``workers``: DataLoader worker
    processes (0: read in this one).
    """
    device = default_device() if device is None else torch.device(device)
    rank, world, started = process_group(device)
    try:
        return _train(dataset, config, Path(out_dir), seed, embedder, log if rank == 0 else None, device, workers,
                      rank, world)
    finally:
        if started:
            dist.destroy_process_group()


def _train(dataset, config: GeneratorConfig, out_dir: Path, seed: int, embedder: TextEmbedder | None,
           log: Log | None, device: torch.device, workers: int, rank: int, world: int) -> TrainResult:
    task = dataset.task
    if config.batch_size % world:
        raise ValueError(f"GeneratorConfig.batch_size={config.batch_size}: the global batch must split evenly over "
                         f"the {world} DDP processes")
    if dataset.normalisation is None:
        raise ValueError(f"{dataset.release} (task {task!r}): the dataset is not normalised; train on "
                         f"normalisation='train'")
    layout = sample_layout(dataset, config.one_stage)
    table = text_table(dataset, embedder)
    first = torch.utils.data.default_collate([dataset[0]])
    dims = condition(task, first, layout, sentences(table, first.get("text"))).dims()
    length = dataset.spec.length
    run = {"task": task, "seed": seed, "config": asdict(config), "layout": layout.as_dict(), "dims": dims,
           "max_frames": length, "normalisation": dataset.normalisation.as_dict(),
           "representation": {g: list(v) for g, v in dataset.representation.items()},
           "marker_sets": dict(dataset.marker_sets)}

    torch.manual_seed(seed)
    model = build_denoiser(config, layout, dims, length).to(device)
    optimiser = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
    path = out_dir / CHECKPOINT
    start, history, resumed_from = 0, [], None
    if path.exists():
        saved = load_checkpoint(path)
        _check_resumable(path, saved, run)
        model.load_state_dict(saved["model"])
        optimiser.load_state_dict(saved["optimiser"])
        start, history, resumed_from = int(saved["step"]), list(saved["history"]), int(saved["step"])
        if log is not None:
            for entry in history:
                log(int(entry["step"]), {k: v for k, v in entry.items() if k != "step"})
    trained = torch.nn.parallel.DistributedDataParallel(model) if world > 1 else model
    alphas = cosine_schedule(config.diffusion_steps).to(device)
    n_steps = config.steps_for(task)
    slices = layout.slices
    weights = group_weights(layout, *config.loss_weights(task))
    loader = torch.utils.data.DataLoader(
        _EpochItems(dataset), batch_sampler=_StepBatches(len(dataset), config.batch_size, seed, start, n_steps, rank,
                                                         world), num_workers=workers)
    rows = slice(rank * config.batch_size // world, (rank + 1) * config.batch_size // world)

    def checkpoint(step: int) -> None:
        if rank == 0:
            save_checkpoint(path, {**run, "step": step, "model": model.state_dict(),
                                   "optimiser": optimiser.state_dict(), "history": history})
        if world > 1:
            dist.barrier()

    trained.train()
    for step, batch in enumerate(loader, start=start):
        batch = _to(batch, device)
        t, noise, drop = (v[rows].to(device) for v in step_noise(seed, step, (config.batch_size, length,
                                                                               layout.n_features),
                                                                 config.diffusion_steps, config.cond_drop))
        torch.manual_seed(seed_of(seed, step, rank))  # the dropout masks
        cond = condition(task, batch, layout, None if table is None else sentences(table, batch["text"]).to(device))
        x0 = cond.relative(target(batch, layout))
        pred = trained(q_sample(x0, t, noise, alphas), t, batch["mask"].bool(), cond.text, cond.frames,
                       drop_cond=drop, shape=cond.shape)
        counted = loss_mask(task, batch)
        total, parts = x0_loss(pred, x0, counted, slices, weights)
        # each process's mean weighted by its share of the global batch's counted frames: DDP's
        # mean of the processes' gradients is then the gradient of the global batch's loss
        n_local = counted.sum().to(total.dtype)
        n_global = _all_sum(n_local.detach().clone(), world).clamp(min=1)
        share = n_local / n_global
        optimiser.zero_grad()
        (total * share * world).backward()
        optimiser.step()
        done = step + 1
        if done % config.log_every == 0 or done == n_steps:
            figures = _all_sum(torch.stack([total.detach(), *(p.detach() for p in parts.values())]) * share, world)
            entry = {"step": done, "loss": float(figures[0]),
                     **{g: float(v) for g, v in zip(parts, figures[1:].tolist(), strict=True)}}
            history.append(entry)
            if log is not None:
                log(done, {k: v for k, v in entry.items() if k != "step"})
        if done % config.checkpoint_every == 0 or done == n_steps:
            checkpoint(done)
    return TrainResult({k: v.detach().cpu() for k, v in model.state_dict().items()}, history,
                       max(start, n_steps), resumed_from)


# -- logging -----------------------------------------------------------------------------------
@contextlib.contextmanager
def dvclive_log(log_dir: str | os.PathLike) -> Iterator[Log]:
    """A ``log`` for `train_generator` that writes a DVCLive folder (``train/loss`` and one
    ``train/<group>`` plot per group, metrics.json with the last values), begun afresh (a
    resumed run replays the earlier steps into it). A no-op but in process 0 (RANK)."""
    if int(os.environ.get("RANK", "0")) != 0:
        yield lambda step, metrics: None
        return
    from dvclive import Live  # here: it loads only when a run logs

    with Live(str(log_dir), save_dvc_exp=False, dvcyaml=None, report=None) as live:

        def log(step: int, metrics: Mapping[str, float]) -> None:
            live.step = step
            for name, value in metrics.items():
                live.log_metric(f"train/{name}", value)
            live.next_step()

        yield log
