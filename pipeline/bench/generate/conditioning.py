"""What the generator predicts and what it is conditioned on, per task: pure functions from a
collated batch of a task dataset (`pipeline.bench.data.datasets`: groups ``human`` (B, T, 231),
``object`` (B, T, 9), ``contact`` (B, T, 234) normalised, ``mask`` (B, T), ``bps`` (B, P, 3),
``past`` (B, T) for p2f) to the model's target and condition.

The target x (B, T, D) is the groups the task generates followed by eta, the ``contact``
group, in the order human, object, contact (the paper's <h, o, eta>):

    t2i, a2i, p2f: <h, o, eta>     o2h: <h, eta>     h2o: <o, eta>

The 1-stage baseline is the same with eta left out. The condition (`Condition`):

- ``text`` (B, E): the sentence embedding of the sample's text (t2i: one of the clip's texts;
  a2i: "A person [action]s the [object]." as the dataset writes it), made by the frozen
  Sentence-BERT the project ships (`pipeline.text.embedding.SentenceEncoder`); the condition
  dropped for classifier-free guidance;
- ``shape`` (B, 3P): the object's BPS code (the release's, the same the evaluator reads), in
  every task, never dropped;
- ``frames`` (B, T, S): per frame, o2h the object group, h2o the human group, p2f the past
  frames of x relative to the last past one (zero on the future frames), a past flag, the
  last past frame of x itself, and the constant-velocity continuation of the past relative
  to it (k times the last past step on the k-th future frame, zero on the past ones);
- ``known``, ``known_mask`` (B, T, D): p2f's past frames of x relative to the last past one,
  for inpainting at sampling;
- ``origin`` (B, 1, D): p2f's last past frame of x. p2f's model generates x - origin, the
  change since the last seen frame (`Condition.relative`; `Condition.absolute` undoes it), so
  that a model that has learnt nothing continues the past where it ends instead of jumping
  to the train split's mean pose (a trained model's first future frame was 0.15 m off).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import torch

from pipeline.bench.scoring.predictions import PREDICTED
from pipeline.bench.scoring.score import TEXT_TASKS

GENERATED = PREDICTED  # the motion groups a task generates (beside eta): those its predictions file holds
CONTACT = "contact"  # eta: the vector from each marker and the ground point to the nearest object point
PER_FRAME: dict[str, tuple[str, ...]] = {"o2h": ("object",), "h2o": ("human",)}  # the groups given per frame
INPAINT_TASKS = ("p2f",)

Batch = Mapping[str, torch.Tensor]


@dataclass(frozen=True)
class TargetLayout:
    """The groups of x in order and their widths; x's columns are the groups side by side."""

    task: str
    groups: tuple[str, ...]
    widths: tuple[int, ...]

    @property
    def n_features(self) -> int:
        return sum(self.widths)

    @property
    def slices(self) -> dict[str, slice]:
        """group -> its columns of x (what `diffusion.x0_loss` takes)."""
        ends = torch.tensor(self.widths).cumsum(0).tolist()
        return {g: slice(end - w, end) for g, w, end in zip(self.groups, self.widths, ends, strict=True)}

    def split(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """x (..., D) -> group -> (..., D_g)."""
        if x.shape[-1] != self.n_features:
            raise ValueError(f"{self.task} target: {x.shape[-1]} features; expected {self.n_features} "
                             f"({dict(zip(self.groups, self.widths, strict=True))})")
        return {g: x[..., s] for g, s in self.slices.items()}

    def as_dict(self) -> dict:
        return {"task": self.task, "groups": list(self.groups), "widths": list(self.widths)}

    @classmethod
    def from_dict(cls, d: Mapping) -> TargetLayout:
        return cls(str(d["task"]), tuple(d["groups"]), tuple(int(w) for w in d["widths"]))


def target_groups(task: str, one_stage: bool = False) -> tuple[str, ...]:
    """The groups of the target x of ``task``, in order (eta last, left out by ``one_stage``)."""
    if task not in GENERATED:
        raise ValueError(f"task {task!r}: expected one of {list(GENERATED)}")
    return GENERATED[task] + (() if one_stage else (CONTACT,))


def target_layout(task: str, widths: Mapping[str, int], one_stage: bool = False) -> TargetLayout:
    """The layout of x from the groups' widths (group -> D_g, as a dataset sample has them)."""
    groups = target_groups(task, one_stage)
    missing = [g for g in (*groups, *PER_FRAME.get(task, ())) if g not in widths]
    if missing:
        raise ValueError(f"{task} target: the samples lack the groups {missing}; they have {sorted(widths)} "
                         f"(pipeline.bench.data.representation.REPRESENTATION names human, object and contact)")
    return TargetLayout(task, groups, tuple(int(widths[g]) for g in groups))


def group_weights(layout: TargetLayout, object_weight: float, contact_weight: float) -> dict[str, float]:
    """group -> x0-loss weight: human 1, object ``object_weight``, eta ``contact_weight``
    (relative to the human's; the paper: 0.9 in t2i, 0.5 in o2h / h2o)."""
    weight = {"human": 1.0, "object": float(object_weight), CONTACT: float(contact_weight)}
    return {g: weight[g] for g in layout.groups}


def target(batch: Batch, layout: TargetLayout) -> torch.Tensor:
    """x (B, T, D): the batch's groups of ``layout`` side by side."""
    return torch.cat([batch[g] for g in layout.groups], dim=-1)


def loss_mask(task: str, batch: Batch) -> torch.Tensor:
    """(B, T) bool: the frames the x0 loss counts: the valid ones, for p2f the future ones."""
    mask = batch["mask"].bool()
    return mask & ~batch["past"].bool() if task in INPAINT_TASKS else mask


@dataclass(frozen=True)
class Condition:
    """What the denoiser is given beside x_t (the module docstring): text (B, E) or None,
    shape (B, 3P), frames (B, T, S) or None, known and known_mask (B, T, D) or None, origin
    (B, 1, D) or None."""

    text: torch.Tensor | None
    shape: torch.Tensor
    frames: torch.Tensor | None
    known: torch.Tensor | None = None
    known_mask: torch.Tensor | None = None
    origin: torch.Tensor | None = None

    def relative(self, x: torch.Tensor) -> torch.Tensor:
        """x (B, T, D) -> what the model generates: x - origin (x itself without an origin)."""
        return x if self.origin is None else x - self.origin

    def absolute(self, x: torch.Tensor) -> torch.Tensor:
        """The inverse of `relative`: a generated (B, T, D) -> x."""
        return x if self.origin is None else x + self.origin

    def dims(self) -> dict[str, int | None]:
        """The Denoiser's cond_dim, seq_cond_dim and shape_dim for conditions like this one."""
        return {"cond_dim": None if self.text is None else self.text.shape[-1],
                "seq_cond_dim": None if self.frames is None else self.frames.shape[-1],
                "shape_dim": self.shape.shape[-1]}

    def rows(self, rows: slice | torch.Tensor) -> Condition:
        """The condition of some of the batch's samples."""
        pick = lambda x: None if x is None else x[rows]  # noqa: E731
        return Condition(pick(self.text), self.shape[rows], pick(self.frames), pick(self.known),
                         pick(self.known_mask), pick(self.origin))


def condition(task: str, batch: Batch, layout: TargetLayout, sentence: torch.Tensor | None = None) -> Condition:
    """The task's condition of a batch (module docstring); ``sentence`` (B, E), the embeddings
    of the batch's texts, is required for t2i and a2i and refused for the others."""
    if (sentence is not None) != (task in TEXT_TASKS):
        raise ValueError(f"{task} condition: a sentence embedding is "
                         f"{'needed' if task in TEXT_TASKS else 'not a condition'} here (the text tasks are "
                         f"{TEXT_TASKS}); got {None if sentence is None else tuple(sentence.shape)}")
    mask = batch["mask"].bool()
    shape = batch["bps"].reshape(len(mask), -1).float()
    if sentence is not None and sentence.shape[0] != len(mask):
        raise ValueError(f"{task} condition: {sentence.shape[0]} sentence embeddings for a batch of {len(mask)}")
    frames = known = known_mask = origin = None
    if task in PER_FRAME:
        frames = torch.cat([batch[g] for g in PER_FRAME[task]], dim=-1) * mask[..., None]
    elif task in INPAINT_TASKS:
        past = batch["past"].bool() & mask
        if not bool(past.any(dim=1).all()):
            raise ValueError(f"{task} condition: a sample without a valid past frame")
        x = target(batch, layout)
        rows = torch.arange(len(x), device=x.device)
        last = past.shape[1] - 1 - past.flip(1).int().argmax(dim=1)  # each sample's last past frame
        origin = x[rows, last][:, None]
        velocity = origin[:, 0] - x[rows, (last - 1).clamp(min=0)]  # per frame; 0 with one past frame
        ahead = (torch.arange(x.shape[1], device=x.device)[None] - last[:, None]).clamp(min=0)
        known, known_mask = (x - origin) * past[..., None], past[..., None].expand_as(x)
        frames = torch.cat([known, past[..., None].to(x.dtype), origin.expand_as(x) * mask[..., None],
                            ahead[..., None] * velocity[:, None] * mask[..., None]], dim=-1)
    return Condition(None if sentence is None else sentence.float(), shape, frames, known, known_mask, origin)
