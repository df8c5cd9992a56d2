"""`interact correct` on a real local Ray (`ray.init(num_cpus=2)`, the stage started as DVC
starts it) against the local process pool, on the tiny SYNTHETIC input of conftest.py: the
output folders agree byte for byte."""

from __future__ import annotations

import pytest

from tests.exec.conftest import N_CLIPS, SOURCE, correct_run, differing_files
from tests.stages.conftest import interact_process

pytest.importorskip("ray")  # the `ray` extra

pytestmark = pytest.mark.slow


def test_correct_on_ray_matches_the_process_pool(tiny_markers, body_models_root, process_correct, tmp_path):
    out = tmp_path / "correct"
    res = correct_run(tiny_markers, body_models_root, out, run=interact_process,
                      executor={"kind": "ray", "workers": 2})
    assert res.returncode == 0, res.stderr[-3000:]
    assert "Started a local Ray instance" in res.stderr, res.stderr[-2000:]
    assert f"correct {SOURCE}: {N_CLIPS} in, {N_CLIPS} out, 0 rejected" in res.stderr, res.stderr[-2000:]
    files = [p for p in out.rglob("*") if p.is_file()]
    assert any("frames.zarr" in p.parts for p in files) and len(files) > 10
    assert differing_files(process_correct, out) == []
    assert process_correct.with_suffix(".json").read_bytes() == out.with_suffix(".json").read_bytes()
