"""The correct stage killed (SIGKILL) half-way and run again: the rerun corrects only the
clips the killed run had not finished (counted at the worker) and writes the bytes of an
uninterrupted run (`process_correct`), on the tiny SYNTHETIC input of conftest.py."""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import time

import pytest

import stages.correct
from pipeline.exec.resume import resume_dir
from pipeline.store import StageReader
from tests.exec.conftest import N_CLIPS, SOURCE, correct_params, correct_run, differing_files

pytestmark = pytest.mark.slow
KILL_WAIT_S = 240


def test_correct_killed_mid_run_resumes_only_the_rest(tiny_markers, body_models_root, process_correct, tmp_path,
                                                      monkeypatch):
    out = tmp_path / "correct"
    params = correct_params(tmp_path, body_models_root, tiny_markers)
    cmd = [sys.executable, "-m", "stages.cli", "correct", "--source", SOURCE, "--in",
           str(tiny_markers / "data" / "markers" / SOURCE), "--out", str(out), "--metrics", str(out.with_suffix(".json")),
           "-p", str(params)]
    stage = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + KILL_WAIT_S
        while not list(resume_dir(out).glob("*.pkl")):
            assert stage.poll() is None, f"the stage ended before its first checkpoint: {stage.stderr.read()[-2000:]}"
            assert time.monotonic() < deadline, "no checkpoint in time"
            time.sleep(0.02)
        os.kill(stage.pid, signal.SIGKILL)
        stage.wait(timeout=30)
    finally:
        if stage.poll() is None:
            stage.kill()
    assert stage.returncode == -signal.SIGKILL
    assert not out.exists()  # killed before its commit
    assert len(list(resume_dir(out).glob("*.pkl"))) == 1  # one clip of two finished

    calls: list[str] = []
    real_worker = stages.correct.correct_worker

    @functools.wraps(real_worker)
    def counted(task):
        calls.append(task.seq_id)
        return real_worker(task)

    monkeypatch.setattr(stages.correct, "correct_worker", counted)
    res = correct_run(tiny_markers, body_models_root, out)  # serial, in this process: the calls are seen
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"1 of {N_CLIPS} sequences from the checkpoints" in res.stderr, res.stderr[-2000:]
    assert len(calls) == N_CLIPS - 1 and calls[0] in StageReader(out).seq_ids
    assert differing_files(process_correct, out) == []
    assert process_correct.with_suffix(".json").read_bytes() == out.with_suffix(".json").read_bytes()
    assert not resume_dir(out).exists()
