"""One interface, `Executor.map`, for running a function over many items.

`map` yields an `Outcome` per item in input order, holding either the value or the error,
so a stage decides per item whether to reject it (``on_error: skip``) or stop.
"""

from __future__ import annotations

import multiprocessing as mp
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn


@dataclass
class Outcome:
    item: Any
    value: Any = None
    error: BaseException | None = None
    traceback: str = ""

    @property
    def ok(self) -> bool:
        return self.error is None


def _call(fn: Callable, item: Any) -> Outcome:
    try:
        return Outcome(item, fn(item))
    except Exception as exc:  # the stage decides what an error means
        return Outcome(item, error=exc, traceback=traceback.format_exc())


class _Bar:
    def __init__(self, total: int, desc: str):
        self._progress = Progress(
            TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
            TimeRemainingColumn(),
        )
        self._progress.start()
        self._task = self._progress.add_task(desc, total=total)

    def advance(self) -> None:
        self._progress.advance(self._task)

    def stop(self) -> None:
        self._progress.stop()


class _ProgressMixin:
    progress: bool = True

    def _bar(self, total: int, desc: str) -> _Bar | None:
        # A bar only for work that runs longer than a moment.
        if not self.progress or total < 2:
            return None
        return _Bar(total, desc)


class Executor(_ProgressMixin):
    """Run ``fn`` over ``items``; results come back in input order."""

    def map(self, fn: Callable, items: Sequence, desc: str = "working") -> Iterator[Outcome]:
        raise NotImplementedError

    def close(self) -> None:
        pass


class SerialExecutor(Executor):
    def __init__(self, progress: bool = True):
        self.progress = progress

    def map(self, fn: Callable, items: Sequence, desc: str = "working") -> Iterator[Outcome]:
        bar = self._bar(len(items), desc)
        try:
            for item in items:
                yield _call(fn, item)
                if bar:
                    bar.advance()
        finally:
            if bar:
                bar.stop()


class ProcessExecutor(Executor):
    """A local pool of ``workers`` spawned processes (spawn: safe with torch and threads)."""

    def __init__(self, workers: int = 2, progress: bool = True):
        self.workers, self.progress = workers, progress

    def map(self, fn: Callable, items: Sequence, desc: str = "working") -> Iterator[Outcome]:
        if len(items) <= 1 or self.workers <= 1:
            yield from SerialExecutor(self.progress).map(fn, items, desc)
            return
        bar = self._bar(len(items), desc)
        ctx = mp.get_context("spawn")
        try:
            with ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx) as pool:
                futures = [pool.submit(_call, fn, item) for item in items]
                for future in futures:
                    yield future.result()
                    if bar:
                        bar.advance()
        finally:
            if bar:
                bar.stop()


class RayExecutor(Executor):
    """Ray tasks, for clusters (``pip install ray``; ``address`` of a running cluster or local)."""

    def __init__(self, address: str | None = None, num_cpus: int | None = None, progress: bool = True):
        try:
            import ray
        except ImportError as exc:
            raise RuntimeError(
                "executor.kind is 'ray' but ray is not installed: `pip install 'ray>=2.9'`"
            ) from exc
        self.ray, self.progress = ray, progress
        if not ray.is_initialized():
            ray.init(address=address, num_cpus=num_cpus, include_dashboard=False,
                     log_to_driver=False)

    def map(self, fn: Callable, items: Sequence, desc: str = "working") -> Iterator[Outcome]:
        remote = self.ray.remote(_call)
        refs = [remote.remote(fn, item) for item in items]
        bar = self._bar(len(items), desc)
        try:
            for ref in refs:
                yield self.ray.get(ref)
                if bar:
                    bar.advance()
        finally:
            if bar:
                bar.stop()

    def close(self) -> None:
        self.ray.shutdown()


def make_executor(kind: str = "process", workers: int = 2, progress: bool = True,
                  address: str | None = None) -> Executor:
    if kind == "serial":
        return SerialExecutor(progress)
    if kind == "process":
        return ProcessExecutor(workers, progress)
    if kind == "ray":
        return RayExecutor(address, workers, progress)
    raise ValueError(f"executor.kind={kind!r}: expected one of serial, process, ray")

