"""What the store refuses to do: typed errors whose message names the folder and what to do.

A stage turns any `StageRefused` into exit code 1 with its message (``stages.common.fail``).
Each error keeps its constructor arguments so that it crosses a process pool intact.
"""

from __future__ import annotations

import errno
import re
from collections import Counter

# What a full disk (or quota, or file size limit) makes a write fail with
DISK_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})


class StageRefused(RuntimeError):
    """The store will not go on; ``str(err)`` says where and what to do."""

    def __init__(self, *args):
        super().__init__(*args)
        self._args = args

    def __reduce__(self):
        return (type(self), self._args)


class OutputDirError(StageRefused):
    """An output folder that a stage may not replace (the user's files, its own input, a file)."""


class InputSourceError(StageRefused):
    """An input folder written for another source than the one the stage runs for."""


class NothingWritten(StageRefused):
    """Every input item was rejected (or there was none): the stage commits nothing.

    ``reasons`` counts the reject reasons; ``n_input == n_out + n_rejected`` holds with
    ``n_out == 0``.
    """

    def __init__(self, stage: str, source: str, out: str, n_input: int, reasons: dict[str, int]):
        super().__init__(stage, source, out, n_input, reasons)
        self.stage, self.source, self.out = stage, source, out
        self.n_input, self.n_out = n_input, 0
        self.reasons = Counter(reasons)
        self.n_rejected = sum(self.reasons.values())

    def __str__(self) -> str:
        head = f"{self.stage} {self.source}: {self.n_input} in, 0 out, {self.n_rejected} rejected"
        if not self.n_input:
            return f"{head}: the input holds no items; nothing written to {self.out}"
        kinds: Counter = Counter()
        example: dict[str, str] = {}
        for reason, count in self.reasons.items():  # the same reason for other items or sizes
            kind = re.sub(r"\d+(\.\d+)?", "#", reason)
            kinds[kind] += count
            example.setdefault(kind, reason)
        kind, count = kinds.most_common(1)[0] if kinds else ("", 0)
        others = len(kinds) - 1
        more = f"; {others} other kind{'s' * (others != 1)} of reason" if others > 0 else ""
        return (f"{head}: every input item was rejected, nothing written to {self.out} (a previous "
                f"output there is kept). Most common reason ({count} of {self.n_rejected}), e.g.: "
                f"{example.get(kind, '(none recorded)')}{more}")


class ShardIntegrityError(StageRefused):
    """A stage output whose shards are damaged: a missing or corrupt chunk, a bad frame range,
    a duplicate ``seq_id``. Never read as data."""

    def __init__(self, shard: str, array: str, clip: str | None, problem: str):
        super().__init__(shard, array, clip, problem)
        self.shard, self.array, self.clip, self.problem = shard, array, clip, problem

    def for_clip(self, clip: str) -> ShardIntegrityError:
        """The same error, naming the clip that was being read."""
        return ShardIntegrityError(self.shard, self.array, clip, self.problem)

    def __str__(self) -> str:
        clip = f", clip {self.clip!r}" if self.clip else ""
        return (f"{self.shard}: {self.array}{clip}: {self.problem}. The shard is damaged: rebuild it "
                f"(rerun the stage that wrote it, or `dvc repro`)")


class OutputWriteError(StageRefused):
    """The output could not be written for want of space (a full disk, a quota, a file size
    limit). Nothing was committed: the previous output, if any, is kept."""

    def __init__(self, out: str, problem: str, kept: bool):
        super().__init__(out, problem, kept)
        self.out, self.problem, self.kept = out, problem, kept

    def __str__(self) -> str:
        before = "the previous output there is kept" if self.kept else "no output folder was made"
        return (f"{self.out}: the stage's output could not be written: {self.problem}. Nothing was written "
                f"({before}); free space on that disk (or write elsewhere: --out, data_dir) and rerun the stage")
