"""Checkpoints of a per-sequence stage (pipeline/exec/resume.py): what the fingerprint sees,
the working folder's life, and `run_sequence_stage` stopped half-way and run again on a
small random input (tests/store/factories.py), against an uninterrupted run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pipeline.exec import SerialExecutor
from pipeline.exec.resume import Checkpoints, canonical, folder_files, resume_dir, run_fingerprint
from pipeline.exec.stage_loop import SequenceResult, SequenceTask, load_sequence, run_sequence_stage
from pipeline.store import StageWriter
from tests.exec.conftest import differing_files
from tests.store.factories import make_sequences

REPO = Path(__file__).resolve().parents[2]
N_SEQ = 5
STOP_AT = 3  # the interrupted run stops at the third sequence


@dataclass(frozen=True)
class Scale:
    factor: float
    names: frozenset = frozenset({"body/transl", "body/global_orient"})


def scaled(task: SequenceTask) -> SequenceResult:
    """The sequence with the config's arrays multiplied by its factor."""
    row, frames, statics = load_sequence(task)
    return SequenceResult(outputs=[({**row, "scaled": task.config.factor},
                                    {k: v * task.config.factor if k in task.config.names else v
                                     for k, v in frames.items()}, statics)])


class Interrupted(BaseException):
    """What a kill looks like from inside the process: not an `Exception`, so no item's error."""


def counting(calls: list[str], stop_at: int | None = None):
    """`scaled`, noting each sequence it ran in ``calls``; stopped (`Interrupted`) at its
    ``stop_at``-th call."""
    def worker(task: SequenceTask) -> SequenceResult:
        if stop_at is not None and len(calls) + 1 == stop_at:
            raise Interrupted
        calls.append(task.seq_id)
        return scaled(task)
    # the same name as `scaled`: the checkpoints' fingerprint names the worker
    worker.__module__, worker.__qualname__ = scaled.__module__, scaled.__qualname__
    return worker


@pytest.fixture
def stage_input(tmp_path) -> Path:
    folder = tmp_path / "markers" / "grab"
    with StageWriter(folder, "markers", "grab", synthetic=True) as w:
        w.n_input = N_SEQ
        for row, frames, statics in make_sequences(N_SEQ, seed=3, min_frames=20, max_frames=60):
            w.add_sequence(row, frames, statics)
    return folder


def _run(src: Path, out: Path, worker, factor: float = 2.0):
    return run_sequence_stage(stage="correct", source="grab", in_dir=src, out_dir=out, worker=worker,
                              executor=SerialExecutor(progress=False), config=Scale(factor), resume=True)


def test_a_stopped_stage_reruns_only_the_rest_and_writes_the_same_bytes(stage_input, tmp_path, capsys):
    reference = tmp_path / "uninterrupted"
    _run(stage_input, reference, scaled)
    out = tmp_path / "correct" / "grab"
    first: list[str] = []
    with pytest.raises(Interrupted):
        _run(stage_input, out, counting(first, stop_at=STOP_AT))
    assert not out.exists() and len(first) == STOP_AT - 1
    assert len(list(resume_dir(out).glob("*.pkl"))) == STOP_AT - 1
    second: list[str] = []
    writer = _run(stage_input, out, counting(second))
    assert len(second) == N_SEQ - (STOP_AT - 1) and not set(first) & set(second)
    assert f"{STOP_AT - 1} of {N_SEQ} sequences from the checkpoints" in capsys.readouterr().err
    assert writer.n_sequences == N_SEQ
    assert differing_files(reference, out) == []
    assert not resume_dir(out).exists()  # committed: the working folder is gone


def test_other_settings_or_another_input_start_over(stage_input, tmp_path, capsys):
    out = tmp_path / "correct" / "grab"
    with pytest.raises(Interrupted):
        _run(stage_input, out, counting([], stop_at=STOP_AT))
    calls: list[str] = []
    _run(stage_input, out, counting(calls), factor=3.0)  # another factor: nothing reused
    assert len(calls) == N_SEQ
    assert "were of another settings: starting over" in capsys.readouterr().err
    with pytest.raises(Interrupted):
        _run(stage_input, out, counting([], stop_at=STOP_AT), factor=3.0)
    os.utime(stage_input / "sequences.parquet", ns=(1, 1))  # the input rebuilt (or checked out again)
    calls = []
    _run(stage_input, out, counting(calls), factor=3.0)
    assert len(calls) == N_SEQ
    assert "were of another input: starting over" in capsys.readouterr().err


def test_fingerprint_sees_settings_input_and_worker_but_not_the_process(stage_input, tmp_path):
    base = run_fingerprint("correct", "grab", stage_input, scaled, Scale(2.0))
    assert base == run_fingerprint("correct", "grab", stage_input, scaled, Scale(2.0))
    assert base != run_fingerprint("correct", "grab", stage_input, scaled, Scale(2.5))
    assert base != run_fingerprint("correct", "grab", stage_input, load_sequence, Scale(2.0))
    assert base != run_fingerprint("augment", "grab", stage_input, scaled, Scale(2.0))
    # the same in another process, whose string hashes (hence set orders) differ
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from tests.exec.test_resume import Scale, scaled; "
            "from pipeline.exec.resume import run_fingerprint; import json; "
            "print(json.dumps(run_fingerprint('correct', 'grab', sys.argv[2], scaled, Scale(2.0))))")
    res = subprocess.run([sys.executable, "-c", code, str(REPO), str(stage_input)], capture_output=True, text=True,
                         env={**os.environ, "PYTHONHASHSEED": "12345"}, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert json.loads(res.stdout) == base


def test_canonical_sorts_sets_and_keys_and_hashes_arrays(tmp_path):
    assert canonical({"b": 1, "a": {3, 1, 2}}) == canonical({"a": {2, 3, 1}, "b": 1})
    a = np.arange(6, dtype=np.float32)
    assert canonical(a) == canonical(a.copy()) != canonical(a.astype(np.float64))
    limits = tmp_path / "limits.json"
    limits.write_text("[1]")
    before = canonical(limits)
    limits.write_text("[1, 2]")  # a settings file that changed
    assert canonical(limits) != before
    modules: set[str] = set()
    canonical(Scale(1.0), modules)
    assert modules == {__name__}


def test_checkpoints_of_another_fingerprint_are_dropped(tmp_path):
    folder = tmp_path / ".grab.resume"
    one, two = {"input": "1", "code": "c"}, {"input": "2", "code": "c"}
    cp = Checkpoints(folder, one)
    assert not folder.exists()  # nothing saved, no folder
    cp.save("grab/a", {"x": np.ones(3)})
    (folder / ".half.pkl.tmp-123").write_bytes(b"\x80")  # what a kill mid-write leaves
    again = Checkpoints(folder, one)
    assert again.has("grab/a") and not again.has("grab/b")
    assert np.array_equal(again.load("grab/a")["x"], np.ones(3))
    assert not list(folder.glob(".*.tmp-*"))
    assert not again.stale
    other = Checkpoints(folder, two)
    assert not other.has("grab/a") and other.stale == ["input"]


def test_folder_files_sees_size_and_time(tmp_path):
    (tmp_path / "a").write_bytes(b"12")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b").write_bytes(b"3")
    files = folder_files(tmp_path)
    assert [(f, s) for f, s, _ in files] == [("a", 2), ("sub/b", 1)]
