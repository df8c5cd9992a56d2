"""One interface, `Executor.map`, for running a function over many items.

`map` yields an `Outcome` per item in input order, holding either the value or the error,
so a stage decides per item whether to reject it (``on_error: skip``) or stop.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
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


# Linux prctl option: the kernel sends this signal when the parent dies (<linux/prctl.h>)
PR_SET_PDEATHSIG = 1
PARENT_POLL_S = 0.5


def exit_with_parent(parent_pid: int) -> None:
    """Pool-worker initializer: the worker dies with the stage process, even on ``kill -9``.

    Linux: the kernel kills it (``prctl(PR_SET_PDEATHSIG, SIGKILL)``); the parent may
    have died before that call, hence the ppid check after it. Elsewhere, and as a second
    guard, a daemon thread exits when the worker is handed to another parent. (The signal
    fires when the parent *thread* that started the worker ends: `ProcessExecutor.map`
    starts and drains its pool in one thread.)
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # no prctl: the watchdog below still holds
    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="exit-with-parent").start()


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def start_method(asked: str = "auto", worker_threads: int = 1) -> str:
    """The multiprocessing start method of a local pool. ``auto``: fork where the platform
    has it, this process has not initialised CUDA and the workers run torch on one thread
    (``worker_threads``), else spawn. A forked worker starts in milliseconds; a spawned one
    re-imports torch and the stage, seconds per worker and stage. zarr resets itself in a
    forked child; CUDA does not, nor does the OpenMP pool behind torch's CPU threads, which
    deadlocks a child that enters a parallel region after the parent has used one (hence
    `fork_worker_init` runs a forked worker's torch on one thread)."""
    if asked != "auto":
        return asked
    if "fork" not in mp.get_all_start_methods() or worker_threads > 1:
        return "spawn"
    torch = sys.modules.get("torch")
    cuda_ready = torch is not None and torch.cuda.is_initialized()
    return "spawn" if cuda_ready else "fork"


def fork_worker_init(parent_pid: int) -> None:
    """Initializer of a forked pool worker: `exit_with_parent`, and torch on one thread (its
    OpenMP pool does not survive the fork)."""
    exit_with_parent(parent_pid)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


# Test hook (tests/faults): a pool worker given the item whose seq_id this names kills its
# own process, as a crash in native code or the kernel's OOM killer would.
CRASH_ON_ENV = "INTERACT_FAULT_CRASH_ON"


class WorkerDied(RuntimeError):
    """The process running an item ended without returning (killed, out of memory, a crash
    in native code)."""


def _pool_call(fn: Callable, item: Any) -> Outcome:
    """`_call` in a pool worker (where the `CRASH_ON_ENV` hook applies)."""
    crash_on = os.environ.get(CRASH_ON_ENV)
    if crash_on and crash_on == getattr(item, "seq_id", None):
        os.kill(os.getpid(), signal.SIGKILL)
    return _call(fn, item)


def _item_name(item: Any) -> str:
    return str(getattr(item, "seq_id", item))


def _died(item: Any, exitcode: int | None) -> Outcome:
    how = f"killed by {signal.Signals(-exitcode).name}" if exitcode and exitcode < 0 else f"exit code {exitcode}"
    err = WorkerDied(f"{_item_name(item)}: the worker process running it died ({how}: out of memory, a crash in "
                     "native code or a kill); the other items ran in other processes")
    return Outcome(item, error=err, traceback=str(err))


def _send_outcome(conn, init: Callable, parent_pid: int, fn: Callable, item: Any) -> None:
    init(parent_pid)
    conn.send(_pool_call(fn, item))
    conn.close()


class ProcessExecutor(Executor):
    """A local pool of ``workers`` processes (`start_method`); the workers exit with the
    stage process (`exit_with_parent`).

    A worker process that dies (killed, out of memory, a native crash) breaks the pool and
    every item it had not finished: the first of those then runs alone in a process of its
    own, so that an item that kills its process is told apart from the ones that were only
    beside it (it comes back as a `WorkerDied` error naming it), and the rest go on in a new pool."""

    def __init__(self, workers: int = 2, progress: bool = True, method: str = "auto", worker_threads: int = 1):
        self.workers, self.progress, self.method, self.worker_threads = workers, progress, method, worker_threads

    def map(self, fn: Callable, items: Sequence, desc: str = "working") -> Iterator[Outcome]:
        if len(items) <= 1 or self.workers <= 1:
            yield from SerialExecutor(self.progress).map(fn, items, desc)
            return
        method = start_method(self.method, self.worker_threads)
        ctx = mp.get_context(method)
        init = fork_worker_init if method == "fork" else exit_with_parent
        bar = None
        done = 0
        try:
            while done < len(items):
                for outcome in self._until_broken(fn, items[done:], ctx, init):
                    bar = bar or self._bar(len(items), desc)  # its refresh thread after the workers forked
                    done += 1
                    yield outcome
                    if bar:
                        bar.advance()
                if done < len(items):  # the pool broke before items[done] came back
                    outcome = self._alone(fn, items[done], ctx, init)
                    bar = bar or self._bar(len(items), desc)
                    yield outcome
                    done += 1
                    if bar:
                        bar.advance()
        finally:
            if bar:
                bar.stop()

    def _until_broken(self, fn: Callable, items: Sequence, ctx, init: Callable) -> Iterator[Outcome]:
        """The outcomes of ``items`` in order from one pool, until a worker process dies."""
        with ProcessPoolExecutor(max_workers=min(self.workers, len(items)), mp_context=ctx, initializer=init,
                                 initargs=(os.getpid(),)) as pool:
            futures = [pool.submit(_pool_call, fn, item) for item in items]
            for future in futures:
                try:
                    yield future.result()
                except BrokenProcessPool:
                    return

    def _alone(self, fn: Callable, item: Any, ctx, init: Callable) -> Outcome:
        """``fn(item)`` in a process of its own: its outcome, or `WorkerDied` with how it ended."""
        receive, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_send_outcome, args=(send, init, os.getpid(), fn, item), daemon=True)
        proc.start()
        send.close()
        try:
            outcome = receive.recv()
        except EOFError:  # the process ended without sending
            outcome = None
        finally:
            receive.close()
        proc.join()
        return outcome if outcome is not None else _died(item, proc.exitcode)


class ExecutorUnavailable(RuntimeError):
    """The executor that params ask for cannot run here (e.g. ray is not installed)."""


def ray_init_args(address: str | None, num_cpus: int) -> dict[str, Any]:
    """The `ray.init` arguments for ``executor.address``: None (or ``local``) starts a local
    Ray of ``num_cpus`` CPUs; any other address (``auto``: the cluster this machine runs,
    else ``host:port`` / ``ray://host:port``) joins a running cluster, which has its own
    CPUs (Ray refuses ``num_cpus`` when joining)."""
    common = {"include_dashboard": False, "log_to_driver": False}
    if address in (None, "local"):
        return {**common, "num_cpus": num_cpus}
    return {**common, "address": address}


def ray_task_options(gpus_per_task: float, cluster_gpus: float, cpus_per_task: int = 1) -> dict[str, float]:
    """Resources each Ray task asks for: ``cpus_per_task`` CPUs (the torch threads of a
    worker), and ``gpus_per_task`` GPUs where the cluster has any (a task asking for a GPU on
    a cluster without one never starts; the stage then runs on the CPU, as
    `stages.common.note_device` says)."""
    options = {"num_cpus": cpus_per_task}
    if gpus_per_task > 0 and cluster_gpus > 0:
        options["num_gpus"] = min(gpus_per_task, cluster_gpus)
    return options


def _ray_call(fn: Callable, item: Any, threads: int = 1) -> Outcome:
    """`_call` in a Ray task, torch on ``threads`` threads as in a pool worker (the same
    float reductions in the same order, so the same bytes as the local executor)."""
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(threads)
    return _call(fn, item)


class RayExecutor(Executor):
    """Ray tasks of ``worker_threads`` CPUs each (``pip install -e '.[ray]'``). ``address``: see `ray_init_args`;
    ``gpus_per_task`` > 0 when the stage's device is cuda (`ray_task_options`). A Ray this
    executor started is shut down by `close`; one that was running already is left alone."""

    def __init__(self, address: str | None = None, num_cpus: int = 2, progress: bool = True,
                 gpus_per_task: float = 0.0, worker_threads: int = 1):
        try:
            import ray
        except ImportError:
            raise ExecutorUnavailable(
                "executor.kind is 'ray' but the package 'ray' is not installed: install the extra "
                "with `pip install -e '.[ray]'` (or `pip install 'ray>=2.9'`), or set "
                "executor.kind: process in params.yaml"
            ) from None
        self.ray, self.progress = ray, progress
        self.started = not ray.is_initialized()
        if self.started:
            try:
                ray.init(**ray_init_args(address, num_cpus))
            except (ConnectionError, RuntimeError) as err:
                raise ExecutorUnavailable(
                    f"executor.address={address!r}: cannot start or join Ray: {err} (start a cluster with "
                    "`ray start --head`, or set executor.address: null for a local Ray)") from None
        gpus = ray.cluster_resources().get("GPU", 0.0)
        self.threads = worker_threads
        self.options = ray_task_options(gpus_per_task, gpus, worker_threads)

    def map(self, fn: Callable, items: Sequence, desc: str = "working") -> Iterator[Outcome]:
        remote = self.ray.remote(_ray_call).options(**self.options)
        fn_ref = self.ray.put(fn)  # shipped once, not once per task
        refs = [remote.remote(fn_ref, item, self.threads) for item in items]
        bar = self._bar(len(items), desc)
        done = 0
        try:
            for item, ref in zip(items, refs, strict=True):
                try:
                    outcome = self.ray.get(ref)
                except self.ray.exceptions.RayError as err:  # the worker died (e.g. out of memory)
                    outcome = Outcome(item, error=err, traceback=str(err))
                done += 1
                yield outcome
                if bar:
                    bar.advance()
        finally:
            if bar:
                bar.stop()
            for ref in refs[done:]:  # a stage that stopped early (on_error: fail) leaves no task running
                self.ray.cancel(ref, force=True)

    def close(self) -> None:
        if self.started and self.ray.is_initialized():
            self.ray.shutdown()


def make_executor(kind: str = "process", workers: int = 2, progress: bool = True,
                  address: str | None = None, start_method: str = "auto", worker_threads: int = 1,
                  gpus_per_task: float = 0.0) -> Executor:
    """The executor of ``executor.kind``; ``gpus_per_task`` counts only on Ray (a local
    pool's workers see the machine's GPUs as they are)."""
    if kind == "serial":
        return SerialExecutor(progress)
    if kind == "process":
        return ProcessExecutor(workers, progress, start_method, worker_threads)
    if kind == "ray":
        return RayExecutor(address, workers, progress, gpus_per_task, worker_threads)
    raise ValueError(f"executor.kind={kind!r}: expected one of serial, process, ray")

