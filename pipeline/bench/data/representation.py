"""The per-frame representation <h, o> of a sample: named groups of release arrays, each
flattened per frame and normalised with the task's train-split mean and std.

Default groups: ``human`` the 77 markers (T, 231), ``object`` its 6D rotation and
translation (T, 9), ``contact`` eta, the vector from each marker and the ground point to
the nearest object point (T, 234). Any array of `pipeline.bench.data.frames` can be
grouped instead.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from pipeline.release.files import write_npz
from pipeline.release.moments import RunningMoments, moments

Representation = Mapping[str, tuple[str, ...]]  # group -> release arrays, concatenated per frame
REPRESENTATION: dict[str, tuple[str, ...]] = {
    "human": ("markers",),
    "object": ("features/object_rot6d", "features/object_translation"),
    "contact": ("features/eta_vector",),
}


def group_values(arrays: Mapping[str, np.ndarray], representation: Representation) -> dict[str, np.ndarray]:
    """Release arrays name -> (T, ...) as groups name -> (T, D) float32, in group order."""
    out = {}
    for g, names in representation.items():
        parts = [np.asarray(arrays[n], dtype=np.float32).reshape(len(arrays[n]), -1) for n in names]
        out[g] = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)
    return out


@dataclass(frozen=True)
class Normalisation:
    """Per group mean (D,) and std (D,) over the valid frames of a task's train samples."""

    task: str
    mean: dict[str, np.ndarray]
    std: dict[str, np.ndarray]
    n_samples: int
    n_frames: int

    def normalise(self, group: str, x: np.ndarray) -> np.ndarray:
        """(..., D) -> (..., D) float32."""
        out = np.asarray(x, dtype=np.float32) - self.mean[group].astype(np.float32)
        out /= self.std[group].astype(np.float32)
        return out

    def denormalise(self, group: str, x: np.ndarray) -> np.ndarray:
        """(..., D) -> (..., D) in the release's units (metres, 6D rotations)."""
        return (np.asarray(x) * self.std[group] + self.mean[group]).astype(np.float32)

    def save(self, path: str | os.PathLike) -> None:
        arrays = {f"{g}/{k}": v for g in self.mean for k, v in (("mean", self.mean[g]), ("std", self.std[g]))}
        write_npz(path, {**arrays, "task": np.str_(self.task), "n_samples": np.int64(self.n_samples),
                         "n_frames": np.int64(self.n_frames)})

    def as_dict(self, groups: tuple[str, ...] | None = None) -> dict:
        """Plain lists and numbers (of ``groups``, default all): what a torch checkpoint stores."""
        groups = tuple(self.mean) if groups is None else groups
        return {"task": self.task, "n_samples": self.n_samples, "n_frames": self.n_frames,
                "mean": {g: self.mean[g].tolist() for g in groups}, "std": {g: self.std[g].tolist() for g in groups}}

    @classmethod
    def from_dict(cls, d: dict) -> Normalisation:
        """The inverse of `as_dict`."""
        return cls(d["task"], {g: np.asarray(v, dtype=np.float64) for g, v in d["mean"].items()},
                   {g: np.asarray(v, dtype=np.float64) for g, v in d["std"].items()}, int(d["n_samples"]),
                   int(d["n_frames"]))

    @classmethod
    def load(cls, path: str | os.PathLike) -> Normalisation:
        with np.load(path, allow_pickle=False) as data:
            groups = sorted({k.rsplit("/", 1)[0] for k in data.files if "/" in k})
            return cls(str(data["task"]), {g: data[f"{g}/mean"] for g in groups},
                       {g: data[f"{g}/std"] for g in groups}, int(data["n_samples"]), int(data["n_frames"]))


def fit_normalisation(task: str, samples: Iterable[tuple[dict[str, np.ndarray], np.ndarray]],
                      std_floor: float) -> Normalisation:
    """Mean and population std (floored at ``std_floor``) per group over the valid frames of
    ``samples``: (group -> (T, D) values, (T,) bool mask) each, in float64."""
    acc: dict[str, RunningMoments] = {}
    n_samples = 0
    for groups, mask in samples:
        n_samples += 1
        for g, x in groups.items():
            acc.setdefault(g, RunningMoments((x.shape[1],))).add(moments(x[mask]))
    mean, std = {}, {}
    for g, m in acc.items():
        mean[g], std[g] = m.result(std_floor)
    return Normalisation(task, mean, std, n_samples, next(iter(acc.values())).count if acc else 0)

