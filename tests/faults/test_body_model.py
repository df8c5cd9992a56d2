"""A body model file missing, or with the wrong vertex count, under body_models.root: the
SMPL-X male model, which one of the three clips (s1, male) needs.

What the stages do (documented here, not changed): markers checks every model its clips use
before any work, so it stops naming the file and what it expected and writes nothing; align
builds each clip's layer in the worker, so it rejects the clip of the broken model naming
the file and keeps the other two. Either way nothing else is lost: markers run again with
the model back writes every clip align passed on."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.faults.conftest import (
    N_SEQ,
    SEQ_IDS,
    SOURCE,
    fault_params,
    ledger,
    run_stage,
    stage_output,
)

BROKEN = Path("smplx") / "SMPLX_MALE.npz"
MALE = SEQ_IDS[1]  # make_sequences: odd clips are male


def _missing(path: Path) -> str:
    path.unlink()
    return f"no smplx male body model under {path.parents[1]}: looked for smplx/SMPLX_MALE.npz"


def _wrong_vertex_count(path: Path) -> str:
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["v_template"] = arrays["v_template"][:10000]
    np.savez(path, **arrays)
    return f"{path}: v_template has shape (10000, 3), expected (10475, 3) for smplx"


@pytest.mark.slow
@pytest.mark.parametrize("breakage", [_missing, _wrong_vertex_count], ids=["missing", "wrong vertex count"])
def test_a_broken_body_model_is_named_and_costs_only_its_clips(chain, tmp_path, body_models_root, breakage):
    bodies = Path(shutil.copytree(body_models_root, tmp_path / "bodies"))
    says = breakage(bodies / BROKEN)
    params = fault_params(tmp_path, bodies, **{"markers.cache_dir": str(chain / "cache")})
    # markers: a set-up check before any work
    out = tmp_path / "markers"
    res = run_stage("markers", params, stage_output(chain, "align"), out)
    assert res.returncode == 1, res.stderr[-3000:]
    text = " ".join(res.stderr.split())
    assert f"error: {says}" in text and "Traceback" not in text, text[-3000:]
    assert not out.exists()
    # align: the male clip rejected by name, the other two written
    src, aligned = stage_output(chain, "resample"), tmp_path / "align"
    res = run_stage("align", params, src, aligned)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"align {SOURCE}: {N_SEQ} in, {N_SEQ - 1} out, 1 rejected" in res.stderr
    reader, rejects = ledger(src, aligned)
    assert list(rejects) == [MALE] and rejects[MALE].startswith("BodyModelError: ") and says in rejects[MALE]
    assert [r["seq_id"].rsplit("_", 1)[0] for r in reader.index.to_pylist()] == [s for s in SEQ_IDS if s != MALE]
    if breakage is _missing:  # downstream, with the model back: every clip align passed on
        params = fault_params(tmp_path, body_models_root, **{"markers.cache_dir": str(chain / "cache")})
        res = run_stage("markers", params, aligned, out)
        assert res.returncode == 0, res.stderr[-3000:]
        assert ledger(aligned, out)[0].manifest().n_sequences == N_SEQ - 1
