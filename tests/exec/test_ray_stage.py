"""`interact correct` on a real local Ray (`ray.init(num_cpus=2)`, the stage started as DVC
starts it) against the local process pool, on the tiny SYNTHETIC input of conftest.py: the
output folders agree byte for byte."""

from __future__ import annotations

import pytest

from tests.exec.conftest import SOURCE, correct_params, differing_files
from tests.stages.conftest import interact, interact_process

pytest.importorskip("ray")  # the `ray` extra

pytestmark = pytest.mark.slow


def test_correct_on_ray_matches_the_process_pool(tiny_markers, body_models_root, tmp_path):
    outs = {}
    for kind in ("process", "ray"):
        params = correct_params(tmp_path / kind, body_models_root, tiny_markers, executor={"kind": kind, "workers": 2})
        outs[kind] = tmp_path / kind / "correct"
        args = ("correct", "--source", SOURCE, "--in", str(tiny_markers / "data" / "markers" / SOURCE),
                "--out", str(outs[kind]), "--metrics", str(tmp_path / kind / "metrics.json"), "-p", str(params))
        res = (interact_process if kind == "ray" else interact)(*args, cwd=tmp_path)
        assert res.returncode == 0, f"{kind}: {res.stderr[-3000:]}"
        assert f"correct {SOURCE}: 2 in, 2 out, 0 rejected" in res.stderr, res.stderr[-2000:]
        assert ("Started a local Ray instance" in res.stderr) == (kind == "ray"), res.stderr[-2000:]
    files = sorted(p.relative_to(outs["ray"]) for p in outs["ray"].rglob("*") if p.is_file())
    assert any(str(f).startswith("frames.zarr/") for f in files) and len(files) > 10
    assert differing_files(outs["process"], outs["ray"]) == []
    assert (tmp_path / "process" / "metrics.json").read_bytes() == (tmp_path / "ray" / "metrics.json").read_bytes()
