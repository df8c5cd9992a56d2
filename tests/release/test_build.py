"""The release build on SYNTHETIC split shards (random arrays written by the real StageWriter)."""

from __future__ import annotations

import json
import shutil
import tracemalloc
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline.release.build import ReleaseConfig, ReleaseFailed, build_releases
from pipeline.release.files import tree_sha256
from pipeline.release.index import INDEX_SCHEMA
from pipeline.release.inputs import load_quality
from pipeline.store import NothingWritten, StageReader
from pipeline.store.arrays import SHARD_FRAMES
from schemas.release import ReleaseManifest
from schemas.split import TASKS
from tests.release.factories import Clip, write_split

NORMALISE = ("markers", "joints", "features/*", "object/rotation", "object/translation")
TEST = {"t2i": "test", "a2i": "test", "h2o": "test", "p2f": "test"}


def _config(tmp: Path, **over) -> ReleaseConfig:
    quality, notes = load_quality(tmp / "quality", ["grab", "imhd", "omomo"])
    return ReleaseConfig(**{"version": "1.0", "normalise": NORMALISE, "std_floor": 1e-5, "synthetic": True,
                            "params_hash": "0" * 64, "quality": quality,
                            "marker_sets": {"smplh": "smplh", "smplx": "smplx"}, "notes": tuple(notes),
                            "progress": False, **over})


@pytest.fixture(scope="module")
def split(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("release-build")
    s = root / "split"
    write_split(s, "grab", [Clip("s1_mug_0"), Clip("s1_mug_1", splits={**TEST, "o2h": "val"}, n_frames=33),
                            Clip("s1_mug_0_aug0", parent="s1_mug_0"), Clip("s2_chair_0", subject="s2", object="chair"),
                            Clip("s2_chair_0_aug0", subject="s2", object="chair", parent="s2_chair_0",
                                 splits={"o2h": "test"})], seed=1)
    write_split(s, "imhd", [Clip("s1_chair_0", object="chair", n_frames=41, texts=2),
                            Clip("s1_golf_0", object="golf", splits={**TEST, "o2h": "test"}),
                            Clip("s1_bat_0", object="bat")], seed=2, objects=("chair", "golf"))
    write_split(s, "omomo", [Clip("sub1_box_0", object="box")], seed=3)
    shutil.rmtree(s / "omomo" / "frames.zarr" / "markers")  # a bad shard: the source lacks an array
    (root / "quality").mkdir()
    (root / "quality" / "grab.json").write_text(json.dumps({"raw": {"penetration_mm": 4.0},
                                                            "corrected": {"penetration_mm": 1.0}, "augmented": None}))
    return s


@pytest.fixture(scope="module")
def built(split) -> dict[str, ReleaseManifest]:
    return build_releases({n: split / n for n in ("grab", "imhd", "omomo")}, split.parent / "release",
                          _config(split.parent))


def _inputs(split):
    return {n: StageReader(split / n) for n in ("grab", "imhd")}


def test_every_input_clip_is_released_rejected_or_excluded_per_source(split, built):
    for name, m in built.items():
        folder = split.parent / "release" / name
        rejects = pq.read_table(folder / "rejects.parquet").to_pylist()
        index = pq.read_table(folder / "sequences.parquet").to_pylist()
        assert len(index) == m.n_sequences == m.totals.clips and len(rejects) == m.n_rejected
        for source, c in m.per_source.items():
            assert c.n_input == c.clips + c.n_rejected + c.n_excluded, (name, source)
            assert c.clips == sum(r["source"] == source for r in index)
            assert c.n_rejected == sum(r["item"].startswith(f"{source}/") for r in rejects)
    assert built["InterAct-X"].per_source["grab"].n_input == 5
    assert built["InterAct"].per_source["grab"].n_excluded == 2


def test_interact_has_no_augmented_clip_and_interact_x_has_all(split, built):
    base = pq.read_table(split.parent / "release" / "InterAct" / "sequences.parquet").to_pylist()
    x = pq.read_table(split.parent / "release" / "InterAct-X" / "sequences.parquet").to_pylist()
    assert {r["origin"] for r in base} == {"mocap"}
    released_inputs = {s for r in _inputs(split).values() for s in r.seq_ids} - {"imhd/s1_bat_0"}
    assert {r["seq_id"] for r in x} == released_inputs
    assert {r["seq_id"] for r in base} == {s for s in released_inputs if "_aug" not in s}
    assert built["InterAct-X"].totals.augmented == 2 and built["InterAct"].totals.augmented == 0


def test_index_has_the_papers_columns_and_types(split, built):
    table = pq.read_table(split.parent / "release" / "InterAct-X" / "sequences.parquet")
    for field in INDEX_SCHEMA:
        assert table.schema.field(field.name).type == field.type, field.name
    assert "file" not in table.column_names  # a local path is not released
    assert str(table.schema.field("penetration_mm").type) == "double"  # an upstream figure passes through
    row = table.to_pylist()[0]
    assert row["duration_s"] == pytest.approx(row["n_frames"] / row["fps"])


def test_objects_shared_by_two_sources_are_keyed_per_source(split, built):
    r = StageReader(split.parent / "release" / "InterAct-X")
    assert sorted(r.objects()) == ["golf", "grab.chair", "imhd.chair", "mug"]
    rows = {x["seq_id"]: x for x in r.index.to_pylist()}
    assert (rows["imhd/s1_chair_0"]["object"], rows["imhd/s1_chair_0"]["object_name"]) == ("imhd.chair", "chair")
    np.testing.assert_array_equal(r.objects()["imhd.chair"]["vertices"],
                                  StageReader(split / "imhd").objects()["chair"]["vertices"])
    assert "'<source>.<name>'" in built["InterAct-X"].object_keys
    statics = r.statics()
    assert sorted(k for k, _ in statics["v_template"].arrays()) == ["grab.s1", "imhd.s1", "s2"]


def test_frames_and_statics_are_the_inputs(split):
    r = StageReader(split.parent / "release" / "InterAct")
    src = StageReader(split / "imhd")
    for name in ("markers", "features/eta_distance", "time"):
        np.testing.assert_array_equal(r.frames("imhd/s1_chair_0", [name])[name],
                                      src.frames("imhd/s1_chair_0", [name])[name])
    np.testing.assert_array_equal(r.static("imhd/s1_chair_0", "betas"), src.static("imhd/s1_chair_0", "betas"))


def test_bad_shard_and_missing_template_end_in_rejects_with_reasons(split, built):
    rejects = {r["item"]: r for r in pq.read_table(split.parent / "release" / "InterAct-X" / "rejects.parquet").to_pylist()}
    assert set(rejects) == {"omomo/sub1_box_0", "imhd/s1_bat_0"}
    assert "markers" in rejects["omomo/sub1_box_0"]["reason"] and "missing" in rejects["omomo/sub1_box_0"]["reason"]
    assert "'object'" in rejects["imhd/s1_bat_0"]["reason"] and "bat" in rejects["imhd/s1_bat_0"]["reason"]
    assert built["InterAct-X"].per_source["omomo"].clips == 0


def test_normalisation_is_numpys_mean_and_std_over_train_clips_only(split, built):
    inputs = _inputs(split)
    for name in ("InterAct", "InterAct-X"):
        folder = split.parent / "release" / name
        index = pq.read_table(folder / "sequences.parquet").to_pylist()
        for task in TASKS:
            train = [r["seq_id"] for r in index if r[f"split_{task}"] == "train"]
            with np.load(folder / "normalisation" / f"{task}.npz") as z:
                assert z["seq_ids"].tolist() == train
                assert not set(train) & {r["seq_id"] for r in index if r[f"split_{task}"] != "train"}
                assert int(z["n_frames"]) == sum(r["n_frames"] for r in index if r["seq_id"] in train)
                for array in ("markers", "joints", "features/eta_distance", "object/translation"):
                    every = np.concatenate([inputs[s.split("/")[0]].frames(s, [array])[array] for s in train])
                    every = every.astype(np.float64)
                    np.testing.assert_allclose(z[f"{array}/mean"], every.mean(axis=0), rtol=1e-10)
                    np.testing.assert_allclose(z[f"{array}/std"], np.maximum(every.std(axis=0), 1e-5), rtol=1e-9)
            assert built[name].normalisation[task].n_clips == len(train)
    with np.load(split.parent / "release" / "InterAct-X" / "normalisation" / "t2i.npz") as z:
        assert "grab/s1_mug_1" not in z["seq_ids"].tolist() and "imhd/s1_golf_0" not in z["seq_ids"].tolist()
        assert "body/transl/mean" not in z.files  # only the arrays of release.normalise


def test_manifest_says_synthetic_quality_and_absence(built):
    m = built["InterAct-X"]
    assert m.synthetic and m.description.startswith("SYNTHETIC")
    assert m.quality["grab"]["corrected"] == {"penetration_mm": 1.0} and m.quality["imhd"] is None
    assert any("imhd.json" in n and "absent" in n for n in m.notes)
    assert m.per_source["grab"].input_hash and m.per_source["omomo"].readable
    assert m.splits["t2i"] == {"train": 5, "val": 0, "test": 2}  # grab/s1_mug_1 and imhd/s1_golf_0 are test


def test_rerun_gives_the_same_bytes(split, built, tmp_path):
    again = build_releases({n: split / n for n in ("grab", "imhd", "omomo")}, tmp_path / "release",
                           _config(split.parent))
    assert again == built
    for name in ("InterAct", "InterAct-X"):
        assert tree_sha256(tmp_path / "release" / name) == tree_sha256(split.parent / "release" / name), name


def test_on_error_fail_stops_naming_the_source(split, tmp_path):
    with pytest.raises(ReleaseFailed, match="omomo.*markers"):
        build_releases({n: split / n for n in ("grab", "omomo")}, tmp_path / "release",
                       _config(split.parent, on_error="fail"))
    assert not (tmp_path / "release").exists()


def test_an_unreadable_index_rejects_the_folder(split, tmp_path):
    broken = tmp_path / "split"
    shutil.copytree(split / "grab", broken / "grab")
    (broken / "grab" / "sequences.parquet").write_bytes(b"not parquet")
    with pytest.raises(NothingWritten, match="source grab not released"):  # no source left: no release
        build_releases({"grab": broken / "grab"}, tmp_path / "release", _config(split.parent))
    assert not (tmp_path / "release").exists()
    m = build_releases({"grab": broken / "grab", "imhd": split / "imhd"}, tmp_path / "release",
                       _config(split.parent))["InterAct"]
    rejects = pq.read_table(tmp_path / "release" / "InterAct" / "rejects.parquet").to_pylist()
    grab = [r for r in rejects if r["item"] == "grab"]  # imhd's own rejects are its clips
    assert len(grab) == 1 and "sequences.parquet" in grab[0]["reason"]
    assert all(r["item"].startswith("imhd/") for r in rejects if r["item"] != "grab")
    assert m.per_source["grab"].n_input == m.per_source["grab"].n_rejected == 1
    assert not m.per_source["grab"].readable


def _wide_frames(clip: Clip, rng: np.random.Generator) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """One frame array (zarr's cost is per chunk written), 78 floats a frame (the frames
    outweigh the rest of the release's memory)."""
    return ({"features/eta_distance": rng.standard_normal((clip.n_frames, 78)).astype(np.float32)},
            {"betas": rng.standard_normal(16).astype(np.float32)})


def _peak_traced_bytes(folder: Path, clips: int, frames: int) -> tuple[int, int]:
    """(peak bytes traced while releasing ``clips`` clips of ``frames`` frames, their frame bytes)."""
    write_split(folder / "split", "grab", [Clip(f"s1_mug_{i}", n_frames=frames) for i in range(clips)],
                motion=_wide_frames)
    tracemalloc.start()
    try:
        build_releases({"grab": folder / "split" / "grab"}, folder / "release", _config(folder))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert StageReader(folder / "release" / "InterAct").manifest().n_frames == clips * frames
    return peak, clips * frames * 78 * 4


@pytest.mark.slow
def test_memory_does_not_grow_with_the_clips_released(tmp_path):
    # 1 and 2 shards' worth of frames (SHARD_FRAMES rows each): a release that held every
    # clip's frames would need 2x the memory for the second; one that streams clip by clip
    # holds at most the writers' shard buffers and one clip, the same for both
    per_clip = SHARD_FRAMES // 4
    small, _ = _peak_traced_bytes(tmp_path / "small", 4, per_clip)
    large, _ = _peak_traced_bytes(tmp_path / "large", 8, per_clip)
    assert large < 1.2 * small, (small, large)
