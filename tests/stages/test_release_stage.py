"""`interact release` in a temporary project, on SYNTHETIC split shards (tests/release/factories.py)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline.release.files import tree_sha256
from pipeline.release.index import INDEX_SCHEMA
from schemas.release import ReleaseManifest
from schemas.split import TASKS
from tests.release.factories import Clip, write_split
from tests.stages.conftest import REPO, interact, write_params

CONTRACT = ("sequences.parquet", "frames.zarr", "statics.zarr", "objects.zarr", "rejects.parquet", "manifest.json")


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("release-stage")
    sources = {name: {"root": str(folder / "sources" / name)} for name in ("behave", "grab", "intercap")}
    params = write_params(folder, sources=sources, **{"executor.progress": False,
                                                      "release.quality_dir": str(folder / "quality")})
    split = folder / "data" / "split"
    write_split(split, "grab", [Clip("s1_cup_0", object="cup"), Clip("s1_cup_0_aug0", object="cup", parent="s1_cup_0"),
                                Clip("s2_cup_1", subject="s2", object="cup", splits={"t2i": "test", "a2i": "test"})])
    write_split(split, "behave", [Clip("sub01_chair_0", object="chair", subject="sub01", n_frames=40),
                                  Clip("sub01_chair_0_aug0", object="chair", subject="sub01", parent="sub01_chair_0")],
                seed=1)
    write_split(split, "intercap", [Clip("sub01_chair_0", object="chair", subject="sub01")], seed=2)
    # a bad shard: intercap's markers shard cut short, so its clip cannot be read
    shard = next(p for p in (split / "intercap" / "frames.zarr" / "markers" / "c").rglob("*") if p.is_file())
    shard.write_bytes(shard.read_bytes()[:-40])
    (folder / "quality").mkdir()
    (folder / "quality" / "grab.json").write_text(json.dumps({"raw": {"contact": 0.5}, "corrected": {"contact": 0.7},
                                                             "augmented": {"contact": 0.68}}))
    res = interact("release", "-p", str(params), "--metrics", str(folder / "metrics.json"), cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    return folder


def test_both_releases_in_the_contract_layout_with_normalisation(project):
    for name in ("InterAct", "InterAct-X"):
        folder = project / "data" / "release" / name
        assert all((folder / f).exists() for f in CONTRACT), name
        assert sorted(p.name for p in (folder / "normalisation").iterdir()) == sorted(f"{t}.npz" for t in TASKS)
        table = pq.read_table(folder / "sequences.parquet")
        assert table.schema.names[: len(INDEX_SCHEMA)] == INDEX_SCHEMA.names
        assert all(table.schema.field(f.name).type == f.type for f in INDEX_SCHEMA)


def test_counts_reconcile_and_augmented_only_in_interact_x(project):
    metrics = json.loads((project / "metrics.json").read_text())
    assert metrics["synthetic"] is True
    for name in ("InterAct", "InterAct-X"):
        m = ReleaseManifest.model_validate_json((project / "data" / "release" / name / "manifest.json").read_text())
        assert m.synthetic and "SYNTHETIC" in m.description
        assert metrics[name]["clips"] == m.totals.clips == m.n_sequences
        assert sum(c.clips for c in m.per_source.values()) == m.totals.clips
        for c in m.per_source.values():
            assert c.n_input == c.clips + c.n_rejected + c.n_excluded
        origins = set(pq.read_table(project / "data" / "release" / name / "sequences.parquet").column("origin").to_pylist())
        assert origins == ({"mocap"} if name == "InterAct" else {"mocap", "augmented"})
    assert metrics["InterAct-X"]["augmented"] == 2 and metrics["InterAct"]["augmented"] == 0


def test_shared_object_names_are_keyed_per_source(project):
    m = json.loads((project / "data" / "release" / "InterAct" / "manifest.json").read_text())
    keys = {(o["source"], o["name"]): o["key"] for o in m["object_list"]}
    assert keys == {("behave", "chair"): "behave.chair", ("intercap", "chair"): "intercap.chair",
                    ("grab", "cup"): "cup"}


def test_a_bad_shard_ends_in_rejects_with_a_reason(project):
    rejects = pq.read_table(project / "data" / "release" / "InterAct" / "rejects.parquet").to_pylist()
    assert [r["item"] for r in rejects] == ["intercap/sub01_chair_0"]
    assert "frames.zarr/markers" in rejects[0]["reason"] and "cannot be read" in rejects[0]["reason"]
    assert rejects[0]["stage"] == "release" and rejects[0]["file"].endswith("split/intercap")


def test_normalisation_uses_train_rows_only(project):
    with np.load(project / "data" / "release" / "InterAct" / "normalisation" / "t2i.npz") as z:
        assert z["seq_ids"].tolist() == ["behave/sub01_chair_0", "grab/s1_cup_0"]
    with np.load(project / "data" / "release" / "InterAct-X" / "normalisation" / "o2h.npz") as z:
        assert len(z["seq_ids"]) == 5 and int(z["n_frames"]) == 20 * 4 + 40


def test_rerun_is_byte_identical(project, tmp_path):
    params = project / "params.yaml"
    res = interact("release", "-p", str(params), "--out", str(tmp_path / "again"),
                   "--metrics", str(tmp_path / "m.json"), cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    for name in ("InterAct", "InterAct-X"):
        assert tree_sha256(tmp_path / "again" / name) == tree_sha256(project / "data" / "release" / name)
    assert (tmp_path / "m.json").read_bytes() == (project / "metrics.json").read_bytes()


def test_on_error_fail_stops_naming_the_clip_and_writes_nothing(project, tmp_path):
    strict = write_params(tmp_path, sources={n: {"root": "x"} for n in ("grab", "intercap")}, on_error="fail",
                          data_dir=str(project / "data"), **{"release.quality_dir": str(project / "quality")})
    res = interact("release", "-p", str(strict), "--out", str(tmp_path / "strict"),
                   "--metrics", str(tmp_path / "s.json"), cwd=REPO)
    assert res.returncode == 1 and "intercap/sub01_chair_0" in res.stderr
    assert not (tmp_path / "strict").exists()
