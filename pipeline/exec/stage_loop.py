"""The loop every per-sequence stage runs: read each input sequence, transform it in a
worker, write what comes back (or reject it) in input order.

A worker gets a picklable `SequenceTask` and returns a `SequenceResult`: zero or more
output sequences (a sequence may be split into clips) and rejects for parts it dropped.
The stage process alone writes the output (one writer per shard).
`copy_with_columns` is the loop of a stage that only adds index columns (annotate, split).

Refused before any work: an input written for another source, an output folder the stage
may not replace (`pipeline.store.output`). A damaged input shard stops the stage whatever
``on_error`` says (it is not a bad item: rebuild the shard); a stage whose every input
item is rejected commits nothing (`NothingWritten`).

Resumable where the stage asks (``resume``; the long stages, correct and augment, through
`pipeline.optim.clip_stage`): each sequence's result is checkpointed as it arrives; a rerun
after a kill loads the finished sequences and runs only the rest, and writes the same bytes
as an uninterrupted run (results are written in input order either way).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
from rich.console import Console

from pipeline.exec.executors import Executor, Outcome, SerialExecutor
from pipeline.exec.resume import Checkpoints, resume_dir, run_fingerprint
from pipeline.store import StageReader, StageWriter
from pipeline.store.errors import NothingWritten, StageRefused

FRAME_COLUMNS = ("frame_start", "frame_stop")
_console = Console(stderr=True, soft_wrap=True)


@dataclass(frozen=True)
class SequenceTask:
    in_dir: str
    seq_id: str
    config: Any = None  # the stage's own settings (a pydantic model or a dict)


@dataclass
class SequenceResult:
    outputs: list[tuple[dict, dict[str, np.ndarray], dict[str, np.ndarray]]] = field(default_factory=list)
    rejects: list[tuple[str, str]] = field(default_factory=list)  # (item, reason)


@lru_cache(maxsize=4)
def open_reader(in_dir: str) -> StageReader:
    """One reader per input folder per process (workers reuse it across tasks)."""
    return StageReader(in_dir)


def load_sequence(task: SequenceTask) -> tuple[dict, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(row without frame columns, frame arrays, per-sequence statics) of the task's sequence."""
    reader = open_reader(task.in_dir)
    row = {k: v for k, v in reader.row(task.seq_id).items() if k not in FRAME_COLUMNS}
    statics_group = reader.statics()
    seq_ids = statics_group.attrs.get("seq_ids", [])
    statics = {}
    if task.seq_id in seq_ids:
        i = seq_ids.index(task.seq_id)
        statics = {name: np.asarray(arr[i]) for name, arr in statics_group.arrays()}
    return row, reader.frames(task.seq_id), statics


class StageFailed(RuntimeError):
    """A sequence failed and the stage was asked to stop (on_error: fail)."""


def run_sequence_stage(
    *,
    stage: str,
    source: str,
    in_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    worker: Callable[[SequenceTask], SequenceResult],
    executor: Executor,
    config: Any = None,
    on_error: str = "skip",
    objects: dict[str, dict[str, np.ndarray]] | None = None,
    skip: dict[str, str] | None = None,
    tables: dict[str, pa.Table] | None = None,
    force: bool = False,
    resume: bool = False,
) -> StageWriter:
    """Run ``worker`` over every sequence of ``in_dir`` and write ``out_dir``.

    Objects and non-sequence statics (e.g. v_template/<subject>) are carried over unless
    ``objects`` replaces them. Sequences in ``skip`` (seq_id -> reason) are rejected without
    running; ``tables`` (file name -> Parquet table) are written beside the shards; ``force``
    lets the stage replace another stage's output folder; ``resume``: checkpoint each
    sequence's result in the stage's working folder (`pipeline.exec.resume.resume_dir`) and
    take those of an earlier, killed run with the same fingerprint (the folder is removed
    once the output is committed). Returns the (closed) writer, whose counts reconcile:
    every input sequence is in the output (possibly as several clips) or in rejects.
    """
    reader = StageReader(in_dir, source=source)
    reader.check_shards()
    if not reader.seq_ids:
        raise NothingWritten(stage, source, str(out_dir), 0, {})
    skip = skip or {}
    tasks = [SequenceTask(str(Path(in_dir).resolve()), sid, config) for sid in reader.seq_ids
             if sid not in skip]
    carried = reader.objects() if objects is None else objects
    statics = reader.statics()
    per_seq = set(dict(statics.arrays())) if statics.attrs.get("seq_ids") else set()
    shared = {f"{g}/{k}": np.asarray(a[...]) for g, sub in statics.groups() for k, a in sub.arrays()}
    shared.update({k: np.asarray(a[...]) for k, a in statics.arrays() if k not in per_seq})
    with StageWriter(out_dir, stage, source, synthetic=reader.synthetic, inputs=[in_dir], force=force) as writer:
        writer.n_input = len(tasks) + len(skip)
        for sid, reason in sorted(skip.items()):
            writer.reject(sid, reason)
        checkpoints = Checkpoints(resume_dir(out_dir), run_fingerprint(stage, source, in_dir, worker, config)) \
            if resume else None
        for outcome in _outcomes(worker, tasks, executor, checkpoints, f"{stage} {source}"):
            sid = outcome.item.seq_id
            if not outcome.ok:
                if isinstance(outcome.error, StageRefused):  # e.g. a damaged input shard
                    raise outcome.error
                if on_error == "fail":
                    raise StageFailed(f"{stage} {source}: {sid}: {outcome.error}\n{outcome.traceback}")
                writer.reject(sid, f"{type(outcome.error).__name__}: {outcome.error}")
                continue
            result: SequenceResult = outcome.value
            for row, frames, seq_statics in result.outputs:
                writer.add_sequence(row, frames, seq_statics)
            for item, reason in result.rejects:
                writer.reject(item, reason)
            if not result.outputs and not result.rejects:
                writer.reject(sid, "the stage produced nothing for this sequence")
        for name, arrays in sorted(carried.items()):
            writer.add_object(name, arrays)
        for filename, table in sorted((tables or {}).items()):
            writer.add_table(filename, table)
        for key, value in sorted(shared.items()):
            writer.add_static(key, value)
    if checkpoints is not None:  # the output is committed: nothing left to resume
        checkpoints.remove()
    return writer


def _outcomes(worker: Callable[[SequenceTask], SequenceResult], tasks: list[SequenceTask], executor: Executor,
              checkpoints: Checkpoints | None, desc: str) -> Iterator[Outcome]:
    """The outcome of every task in input order: from ``checkpoints`` where an earlier run
    saved it, else from ``executor`` (which runs only those), saved as it arrives. Failures
    are not saved: a rerun tries them again."""
    if checkpoints is None:
        yield from executor.map(worker, tasks, desc)
        return
    if checkpoints.stale:
        _console.print(f"{desc}: the checkpoints of an earlier run in {checkpoints.folder} were of another "
                       f"{', '.join(checkpoints.stale)}: starting over", highlight=False)
    saved = {t.seq_id for t in tasks if checkpoints.has(t.seq_id)}
    if saved:
        _console.print(f"{desc}: {len(saved)} of {len(tasks)} sequences from the checkpoints of an earlier run "
                       f"in {checkpoints.folder} (delete that folder to start over)", highlight=False)
    computed = executor.map(worker, [t for t in tasks if t.seq_id not in saved], desc)
    for task in tasks:
        if task.seq_id in saved:
            yield Outcome(task, checkpoints.load(task.seq_id))
            continue
        outcome = next(computed)
        if outcome.ok:
            checkpoints.save(task.seq_id, outcome.value)
        yield outcome


def add_columns_worker(task: SequenceTask) -> SequenceResult:
    """The sequence unchanged, its index row extended by ``task.config[seq_id]``."""
    row, frames, statics = load_sequence(task)
    return SequenceResult(outputs=[({**row, **task.config[task.seq_id]}, frames, statics)])


def copy_with_columns(stage: str, source: str, in_dir: Path, out_dir: Path, columns: dict[str, dict],
                      progress: bool, tables: dict[str, pa.Table] | None = None, force: bool = False) -> StageWriter:
    """Write ``out_dir`` = ``in_dir`` with per-clip index columns added (and ``tables``
    beside the shards, in the same atomic commit). Serial on purpose: the frames are copied
    unchanged, so workers would only add pickling of ``columns``."""
    return run_sequence_stage(stage=stage, source=source, in_dir=in_dir, out_dir=out_dir,
                              worker=add_columns_worker, executor=SerialExecutor(progress=progress),
                              config=columns, on_error="fail", tables=tables, force=force)
