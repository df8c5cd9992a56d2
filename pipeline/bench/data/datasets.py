"""Torch datasets of the five kinematic tasks over a release folder, one class per task.

A sample is one clip (t2i, a2i) or one window of a clip (o2h, h2o, p2f), canonicalised to
its first frame (`pipeline.bench.data.frames`), as the groups of the representation
(`pipeline.bench.data.representation`), each (L, D) float32, normalised with the task's
train-split statistics and zero past a clip's end, with:

- ``mask`` (L,) bool: the frames that hold the clip (the rest is padding);
- ``seq_id``, ``start`` (first clip frame), ``length`` (valid frames);
- ``object_id`` (the release key) and ``bps`` (B,3): the object's BPS code;
- ``frame_rotation`` (3,3), ``frame_translation`` (3,): world -> sample frame;
- the task's condition: ``text`` (t2i: one of the clip's texts; a2i: 'A person <action>s
  the <object>.'), ``action`` and ``action_index`` (a2i, into `actions`), ``past`` (L,)
  bool (p2f: the past frames). o2h and h2o are conditioned on the groups themselves.

The split column of the task (``split_<task>``) decides which clips are in a dataset.
Clips a task cannot use (no text, no action label, shorter than a p2f window) are left out
and listed in `skipped`. A dataset pickles without its reader: each DataLoader worker
opens the release for itself on its first sample.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch.utils.data

from pipeline.bench.data.frames import POSITIONS, arrays_needed, frame_change, in_frame
from pipeline.bench.data.release import open_release
from pipeline.bench.data.representation import (
    REPRESENTATION,
    Normalisation,
    Representation,
    fit_normalisation,
    group_values,
)
from pipeline.bench.data.tasks import TASK_SPECS, TaskSpec, sample_windows
from pipeline.motion.canonical import canonical_frame
from pipeline.store import StageReader
from pipeline.text.labels import Verb, simple_sentence

FIRST_FRAME = ("body/global_orient", "joints")  # what a window's canonical frame is taken from


class TaskDataset(torch.utils.data.Dataset):
    """The samples of one task and split of a release (see the module docstring).

    ``normalisation``: "train" fits it on the task's train split (this dataset's own clips
    when it is the train split), a `Normalisation` is used as given (say, a checkpoint's),
    None leaves values in metres. ``seed`` and `epoch` pick a text per sample.
    """

    task: ClassVar[str]

    def __init__(self, release: str | os.PathLike, split: str, *, spec: TaskSpec | None = None,
                 representation: Representation = REPRESENTATION,
                 normalisation: Normalisation | str | None = "train", seed: int = 0):
        self.release, self.split = Path(release), split
        self.spec = spec or TASK_SPECS[self.task]
        self.representation = {g: tuple(names) for g, names in representation.items()}
        self.seed, self.epoch = seed, 0
        view = open_release(self.release, self.task, split)
        unknown = sorted({n for names in self.representation.values() for n in names} - set(view.arrays))
        if unknown:
            raise ValueError(f"{self.release} (task {self.task!r}, split {split!r}): the representation names "
                             f"arrays {unknown} the release lacks; it has {list(view.arrays)}")
        self.actions = view.actions
        self.marker_sets = view.marker_sets
        self.bps = view.bps
        self.clips: list[dict[str, Any]] = []
        self.skipped: dict[str, str] = {}
        self.samples: list[tuple[int, int, int]] = []  # (clip, start, valid frames)
        for row, canonical in zip(view.rows, view.canonical, strict=True):
            reason = self.unusable(row)
            windows = [] if reason else sample_windows(int(row["n_frames"]), self.spec)
            if not reason and not windows:
                reason = f"{row['n_frames']} frames, shorter than a sample ({self.spec.length})"
            if reason:
                self.skipped[row["seq_id"]] = reason
                continue
            self.clips.append({**row, "canonical": canonical})
            self.samples += [(len(self.clips) - 1, s, n) for s, n in windows]
        if not self.samples:
            raise ValueError(f"{self.release} (task {self.task!r}, split {split!r}): none of its "
                             f"{len(view.rows)} clips can be used: {sorted(set(self.skipped.values()))}")
        names = [n for g in self.representation.values() for n in g]
        self._arrays = arrays_needed(names)
        self._reader: StageReader | None = None
        self._pid: int | None = None
        self.normalisation: Normalisation | None = None
        if isinstance(normalisation, Normalisation):
            self.normalisation = self._checked(normalisation)
        elif normalisation == "train":
            train = self if split == "train" else type(self)(release, "train", spec=self.spec,
                                                             representation=representation, normalisation=None)
            self.normalisation = fit_normalisation(
                self.task, (train.raw_sample(i)[:2] for i in range(len(train))), view.std_floor)
        elif normalisation is not None:
            raise ValueError(f"normalisation={normalisation!r}: expected 'train', a Normalisation or None")

    # -- what a task adds ----------------------------------------------------------------
    def unusable(self, row: Mapping[str, Any]) -> str | None:
        """Why a clip of the split cannot be a sample of this task (None: it can)."""
        return None

    def condition(self, index: int, clip: Mapping[str, Any]) -> dict[str, Any]:
        """The task's condition of sample ``index`` beyond the groups."""
        return {}

    # -- reading -------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.samples)

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_reader": None, "_pid": None}

    @property
    def reader(self) -> StageReader:
        if self._reader is None or self._pid != os.getpid():  # a forked worker opens its own
            self._reader, self._pid = StageReader(self.release), os.getpid()
        return self._reader

    def read(self, seq_id: str, names: list[str], start: int, stop: int) -> dict[str, np.ndarray]:
        """Frames [start, stop) of one clip, name -> (stop-start, ...)."""
        return self.reader.frames(seq_id, names, start, stop)

    def raw_sample(self, index: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
        """(groups name -> (L, D) in metres, zero-padded; mask (L,); R (3,3), t (3,) world -> sample frame)."""
        groups, R, t = self._groups(index)
        return self._padded(groups), self._mask(index), R, t

    def __getitem__(self, index: int) -> dict[str, Any]:
        c, start, n = self.samples[index]
        clip = self.clips[c]
        groups, R, t = self._groups(index)
        if self.normalisation is not None:
            groups = {g: self.normalisation.normalise(g, x) for g, x in groups.items()}
        return {**self._padded(groups), "mask": self._mask(index), "seq_id": clip["seq_id"], "start": start,
                "length": n, "object_id": clip["object"], "bps": self.bps[clip["object"]],
                "frame_rotation": R.astype(np.float32), "frame_translation": t.astype(np.float32),
                **self.condition(index, clip)}

    def _groups(self, index: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """(groups name -> (n, D) of the valid frames, in metres; world -> sample frame R, t)."""
        c, start, n = self.samples[index]
        clip = self.clips[c]
        arrays = self.read(clip["seq_id"], self._arrays, start, start + n)
        R_c, t_c = clip["canonical"]
        if start == 0:  # the clip's own canonical frame, where the release keeps its features
            R, t = R_c, t_c
            features = {k: v for k, v in arrays.items() if k not in POSITIONS}
        else:
            first = self.read(clip["seq_id"], list(FIRST_FRAME), start, start + 1)
            R, t = canonical_frame(first["body/global_orient"][0], first["joints"][0, 0])
            features = in_frame({k: v for k, v in arrays.items() if k not in POSITIONS},
                                *frame_change(R, t, R_c, t_c))
        positions = in_frame({k: v for k, v in arrays.items() if k in POSITIONS}, R, t)
        return group_values({**features, **positions}, self.representation), R, t

    def _padded(self, groups: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = {}
        for g, x in groups.items():
            if len(x) == self.spec.length:
                out[g] = x
                continue
            out[g] = np.zeros((self.spec.length, x.shape[1]), dtype=np.float32)
            out[g][: len(x)] = x
        return out

    def _mask(self, index: int) -> np.ndarray:
        mask = np.zeros(self.spec.length, dtype=bool)
        mask[: self.samples[index][2]] = True
        return mask

    def _checked(self, norm: Normalisation) -> Normalisation:
        if norm.task != self.task or set(norm.mean) != set(self.representation):
            raise ValueError(f"normalisation of task {norm.task!r} with groups {sorted(norm.mean)}; this dataset "
                             f"is task {self.task!r} with groups {sorted(self.representation)}")
        return norm


class T2IDataset(TaskDataset):
    """text -> interaction: whole clips from their first frame, 300 frames, with a text."""

    task = "t2i"

    def unusable(self, row):
        return None if any(str(x).strip() for x in row["text"] or []) else "no text"

    def condition(self, index, clip):
        texts = [x for x in clip["text"] if str(x).strip()]
        pick = np.random.default_rng([self.seed, self.epoch, index]).integers(len(texts)) if len(texts) > 1 else 0
        return {"text": texts[int(pick)]}


class A2IDataset(TaskDataset):
    """action -> interaction: as t2i, conditioned on the action label and its template text."""

    task = "a2i"

    def unusable(self, row):
        return None if row["action"] else "no action label"

    def condition(self, index, clip):
        action = clip["action"]
        return {"action": action, "action_index": self.actions.index(action),
                "text": simple_sentence(Verb(action.lower()), clip["object_name"])}


class O2HDataset(TaskDataset):
    """object motion -> human: 120-frame windows (the object groups are the condition)."""

    task = "o2h"


class H2ODataset(TaskDataset):
    """human motion -> object: 120-frame windows (the human group is the condition)."""

    task = "h2o"


class P2FDataset(TaskDataset):
    """past -> future interaction: 35-frame windows, the first 10 frames the past."""

    task = "p2f"

    def condition(self, index, clip):
        past = np.zeros(self.spec.length, dtype=bool)
        past[: self.spec.past] = True
        return {"past": past}


DATASETS: dict[str, type[TaskDataset]] = {d.task: d for d in (T2IDataset, A2IDataset, O2HDataset, H2ODataset,
                                                                P2FDataset)}


def task_dataset(task: str, release: str | os.PathLike, split: str, **options) -> TaskDataset:
    """The dataset of ``task`` (t2i, a2i, o2h, h2o, p2f) and ``split`` of a release folder."""
    if task not in DATASETS:
        raise ValueError(f"{release} (task {task!r}, split {split!r}): unknown task; expected one of {list(DATASETS)}")
    return DATASETS[task](release, split, **options)
