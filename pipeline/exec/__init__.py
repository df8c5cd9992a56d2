"""Executors for per-sequence work: serial, a local process pool (fork or spawn), or Ray.

Workers return arrays; the stage process alone writes shards (one writer per shard).
"""

from pipeline.exec.executors import (
    Executor,
    ExecutorUnavailable,
    Outcome,
    ProcessExecutor,
    RayExecutor,
    SerialExecutor,
    make_executor,
)

__all__ = [
    "Executor",
    "ExecutorUnavailable",
    "Outcome",
    "ProcessExecutor",
    "RayExecutor",
    "SerialExecutor",
    "make_executor",
]
