"""`interact markers` on bad input, through the real CLI on a temporary project built from
the SYNTHETIC fixture: a body model that is missing, has the wrong vertex count or is of
the other family stops the stage naming the file and what was expected; a degenerate
object mesh rejects that object's clips with its name while the other clips go on."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import zarr

from pipeline.store import StageReader
from tests.stages.conftest import REPO, interact, write_params

SOURCE = "behave"  # SMPL-H clips, one object each


def _run_markers(folder: Path, aligned: Path, cache: Path):
    params = write_params(folder, **{"executor.kind": "serial"})
    raw = params.read_text().replace(str(folder / "cache"), str(cache))  # share the object-asset cache
    params.write_text(raw)
    return interact("markers", "--source", SOURCE, "--in", str(aligned), "--out", str(folder / "out"),
                    "--metrics", str(folder / "metrics.json"), "-p", str(params), cwd=REPO)


def _bodies(folder: Path, clean_build: Path) -> Path:
    bodies = folder / "bodies"
    shutil.copytree(clean_build / "bodies", bodies)
    return bodies


@pytest.mark.slow
def test_missing_body_model_stops_the_stage(clean_build, tmp_path):
    (tmp_path / "bodies").mkdir()
    res = _run_markers(tmp_path, clean_build / "data" / "align" / SOURCE, clean_build / "cache")
    out = res.stdout + res.stderr
    assert res.returncode == 1, out[-2000:]
    assert f"no smplh female body model under {tmp_path / 'bodies'}" in out
    assert "smplh/SMPLH_FEMALE.npz" in out and "body_models.root" in out
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.parametrize("fault", ["vertex_count", "other_family"])
def test_wrong_body_model_file_stops_the_stage(clean_build, tmp_path, fault):
    bodies = _bodies(tmp_path, clean_build)
    target = bodies / "smplh" / "SMPLH_FEMALE.npz"  # the first (family, gender) the stage checks
    if fault == "vertex_count":
        data = dict(np.load(target))
        data["v_template"] = data["v_template"][:-10]
        np.savez(target, **data)
        expected = f"{target}: v_template has shape (6880, 3), expected (6890, 3) for smplh"
    else:
        shutil.copy(bodies / "smplx" / "SMPLX_FEMALE.npz", target)
        expected = f"{target}: v_template has shape (10475, 3), expected (6890, 3) for smplh (that is a smplx model)"
    res = _run_markers(tmp_path, clean_build / "data" / "align" / SOURCE, clean_build / "cache")
    out = res.stdout + res.stderr
    assert res.returncode == 1, out[-2000:]
    assert expected in " ".join(out.split())
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_degenerate_object_rejects_its_clips_by_name(clean_build, tmp_path):
    aligned = tmp_path / "aligned"
    shutil.copytree(clean_build / "data" / "align" / SOURCE, aligned)
    reader = StageReader(aligned)
    objects = reader.index.column("object").to_pylist()
    bad = sorted(set(objects))[0]
    group = zarr.open_group(str(aligned / "objects.zarr"), mode="r+")
    flat = np.asarray(group[bad]["vertices"][...])
    flat[:, 1] = 0.0  # squashed flat: a surface with no inside
    group[bad]["vertices"][...] = flat
    _bodies(tmp_path, clean_build)
    res = _run_markers(tmp_path, aligned, clean_build / "cache")
    out = res.stdout + res.stderr
    assert res.returncode == 0, out[-3000:]
    assert f"object '{bad}': empty or degenerate mesh" in out
    rejects = pq.read_table(tmp_path / "out" / "rejects.parquet").to_pylist()
    bad_ids = {sid for sid, obj in zip(reader.seq_ids, objects, strict=True) if obj == bad}
    assert {r["item"] for r in rejects if r["stage"] == "markers"} >= bad_ids
    assert all(f"object '{bad}'" in r["reason"] for r in rejects if r["item"] in bad_ids)
    done = StageReader(tmp_path / "out")
    assert set(done.seq_ids) == set(reader.seq_ids) - bad_ids and done.seq_ids
