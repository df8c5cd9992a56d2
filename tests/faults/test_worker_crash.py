"""A pool worker process that dies on one clip (SIGKILL of itself through the executor's test
hook `INTERACT_FAULT_CRASH_ON`, as the OOM killer or a crash in native code ends it), under
the process executor with two workers.

Guards: the dead worker broke the process pool, and `future.result()` raised
BrokenProcessPool out of the stage: a traceback naming no clip, and every clip lost, the
ones that had run included. Now the clip that kills its process is rejected naming it (or,
with on_error: fail, stops the stage naming it), and every other clip is written."""

from __future__ import annotations

import os
import signal

import pytest

from pipeline.exec import make_executor
from pipeline.exec.executors import CRASH_ON_ENV, WorkerDied
from pipeline.store import StageReader
from tests.faults.conftest import (
    N_SEQ,
    SEQ_IDS,
    SOURCE,
    fault_params,
    ledger,
    run_stage,
    stage_output,
)

POOL = {"executor.kind": "process", "executor.workers": 2}
CRASHING = SEQ_IDS[1]


def test_the_clip_that_kills_its_worker_is_rejected_by_name(chain, tmp_path, body_models_root, monkeypatch):
    monkeypatch.setenv(CRASH_ON_ENV, CRASHING)
    params = fault_params(tmp_path, body_models_root, **POOL)
    src = stage_output(chain, "ingest")
    out = tmp_path / "resample"
    res = run_stage("resample", params, src, out)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"resample {SOURCE}: {N_SEQ} in, {N_SEQ - 1} out, 1 rejected" in res.stderr, res.stderr[-3000:]
    reader, rejects = ledger(src, out)
    assert list(rejects) == [CRASHING]
    assert rejects[CRASHING].startswith(f"WorkerDied: {CRASHING}: the worker process running it died (killed by SIGKILL")
    assert reader.seq_ids == [s for s in SEQ_IDS if s != CRASHING]
    # the clips written are the clean run's, byte for byte in their frames
    clean = StageReader(stage_output(chain, "resample"))
    for sid in reader.seq_ids:
        for name, values in clean.frames(sid).items():
            assert (reader.frames(sid)[name] == values).all(), (sid, name)
    # downstream, on the same pool (the crashing clip is no longer there): the ledger holds
    aligned = tmp_path / "align"
    res = run_stage("align", params, out, aligned)
    assert res.returncode == 0, res.stderr[-3000:]
    reader, rejects = ledger(out, aligned)
    assert not rejects and reader.manifest().n_sequences == N_SEQ - 1


def test_with_on_error_fail_the_stage_stops_naming_the_clip(chain, tmp_path, body_models_root, monkeypatch):
    monkeypatch.setenv(CRASH_ON_ENV, CRASHING)
    params = fault_params(tmp_path, body_models_root, on_error="fail", **POOL)
    out = tmp_path / "resample"
    res = run_stage("resample", params, stage_output(chain, "ingest"), out)
    assert res.returncode == 1, res.stderr[-3000:]
    text = " ".join(res.stderr.split())
    assert f"resample {SOURCE}: {CRASHING}: {CRASHING}: the worker process running it died (killed by SIGKILL" in text, text
    assert "BrokenProcessPool" not in text and not out.exists()


def _dies_on(item: tuple[int, set[int]]) -> int:
    value, deadly = item
    if value in deadly:
        os.kill(os.getpid(), signal.SIGKILL)
    return value * 10


@pytest.mark.parametrize("deadly", [{0}, {2}, {5}, {1, 2}], ids=["first", "middle", "last", "two side by side"])
def test_the_pool_gives_every_other_item_back_in_order(deadly):
    """The executor alone: whichever items kill their process, each comes back as WorkerDied
    and every other item's value in input order (the pool is restarted after each death)."""
    items = [(v, deadly) for v in range(6)]
    outcomes = list(make_executor("process", workers=2, progress=False, start_method="fork").map(_dies_on, items))
    assert [o.item[0] for o in outcomes] == list(range(6))
    assert [o.value for o in outcomes] == [None if v in deadly else v * 10 for v in range(6)]
    assert [isinstance(o.error, WorkerDied) for o in outcomes] == [v in deadly for v in range(6)]
    assert all("killed by SIGKILL" in str(o.error) for o in outcomes if not o.ok)
