"""The five task datasets on a SYNTHETIC release (tests/bench/data/factories.py)."""

from __future__ import annotations

import pickle

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch
from torch.utils.data import DataLoader

from pipeline.bench.data import DATASETS, Normalisation, task_dataset
from pipeline.features.interaction import interaction_features
from pipeline.geometry.frames import heading_of_matrix
from pipeline.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle, rotation_6d_to_matrix
from pipeline.store import StageReader
from tests.bench.data.factories import BPS_POINTS, FEATURES

GROUPS = {"human": 231, "object": 9, "contact": 234}
LENGTH = {"t2i": 300, "a2i": 300, "o2h": 120, "h2o": 120, "p2f": 35}


def _index(release) -> list[dict]:
    return pq.read_table(release / "sequences.parquet").to_pylist()


@pytest.fixture(scope="module")
def raw(release):
    """Every task's train dataset in metres (no normalisation)."""
    return {t: task_dataset(t, release, "train", normalisation=None) for t in DATASETS}


@pytest.mark.parametrize("task", list(DATASETS))
def test_samples_have_the_task_length_groups_masks_and_object_bps(release, raw, task):
    sample = raw[task][0]
    L = LENGTH[task]
    for group, width in GROUPS.items():
        assert sample[group].shape == (L, width) and sample[group].dtype == np.float32
    assert sample["mask"].shape == (L,) and sample["mask"].dtype == bool
    assert sample["bps"].shape == (BPS_POINTS, 3)
    assert sample["frame_rotation"].shape == (3, 3) and sample["frame_translation"].shape == (3,)
    objects = StageReader(release).objects()
    np.testing.assert_array_equal(sample["bps"], objects[sample["object_id"]]["bps"])
    conditions = {"t2i": {"text"}, "a2i": {"text", "action", "action_index"}, "p2f": {"past"}}
    assert {"text", "action", "action_index", "past"} & set(sample) == conditions.get(task, set())


def test_text_samples_are_cropped_or_padded_to_300_frames_with_masks(raw):
    ds = raw["t2i"]
    by_id = {ds.clips[c]["seq_id"]: i for i, (c, _, _) in enumerate(ds.samples)}
    long, short = ds[by_id["grab/s1_mug_0"]], ds[by_id["grab/s1_mug_1"]]  # 320 and 90 frames
    assert long["length"] == 300 and long["mask"].all()
    assert short["length"] == 90 and short["mask"].sum() == 90 and short["mask"][:90].all()
    for group in GROUPS:
        assert not short[group][90:].any() and short[group][:90].any()


def test_p2f_marks_its_past_frames(raw):
    sample = raw["p2f"][1]
    assert sample["past"].tolist() == [True] * 10 + [False] * 25 and sample["mask"].all()


def test_a2i_gives_the_label_and_the_template_text(raw):
    sample = raw["a2i"][0]
    assert sample["action"] == "Lift" and raw["a2i"].actions[sample["action_index"]] == "Lift"
    assert sample["text"] == f"A person lifts the {sample['object_id']}."


def test_every_sample_starts_at_the_origin_facing_plus_z(release, raw):
    reader = StageReader(release)
    checked = 0
    for task in ("t2i", "o2h", "p2f"):
        ds = raw[task]
        for i in range(len(ds)):
            s = ds[i]
            first = reader.frames(s["seq_id"], ["joints", "body/global_orient"], s["start"], s["start"] + 1)
            R, t = s["frame_rotation"].astype(np.float64), s["frame_translation"].astype(np.float64)
            pelvis = R @ first["joints"][0, 0] + t
            np.testing.assert_allclose(pelvis[[0, 2]], 0, atol=1e-5)
            orient = torch.as_tensor(R) @ axis_angle_to_matrix(torch.as_tensor(first["body/global_orient"][0],
                                                                                 dtype=torch.float64))
            assert abs(float(heading_of_matrix(orient))) < 1e-5
            world = reader.frames(s["seq_id"], ["markers"], s["start"], s["start"] + s["length"])["markers"]
            human = s["human"][: s["length"]].reshape(-1, 77, 3)
            np.testing.assert_allclose(human, world @ R.T + t, atol=1e-4)
            checked += s["start"] > 0
    assert checked > 10  # windows that start inside their clip have a frame of their own


def test_window_features_are_those_of_the_window_in_its_own_frame(release, raw):
    """eta and the object pose of a window starting inside its clip, recomputed by the library
    from the window's canonical markers and object pose."""
    ds = raw["o2h"]
    i = next(i for i, (_, start, _) in enumerate(ds.samples) if start > 0)
    s = ds[i]
    points = StageReader(release).objects()[s["object_id"]]["sample_points"]
    markers = torch.as_tensor(s["human"].reshape(-1, 77, 3))
    rotation = matrix_to_axis_angle(rotation_6d_to_matrix(torch.as_tensor(s["object"][:, :6])))
    expected = interaction_features(markers, rotation, torch.as_tensor(s["object"][:, 6:]), torch.as_tensor(points),
                                    FEATURES)
    np.testing.assert_allclose(s["contact"], expected["eta_vector"].reshape(len(markers), -1), atol=1e-4)


@pytest.mark.parametrize(("task", "split"), [("t2i", "train"), ("t2i", "test"), ("o2h", "val"), ("h2o", "train")])
def test_the_task_split_column_decides_membership(release, task, split):
    ds = task_dataset(task, release, split, normalisation=None)
    expected = {r["seq_id"] for r in _index(release) if r[f"split_{task}"] == split}
    assert {c["seq_id"] for c in ds.clips} | set(ds.skipped) == expected
    assert {c["seq_id"] for c in ds.clips}.isdisjoint(ds.skipped)


def test_clips_a_task_cannot_use_are_listed_with_the_reason(raw, release):
    assert raw["t2i"].skipped == {}
    assert task_dataset("t2i", release, "test", normalisation=None).skipped == {"grab/s2_ball_1": "no text"}
    assert raw["a2i"].skipped == {"grab/s2_ball_0": "no action label"}
    assert raw["p2f"].skipped == {"grab/s1_mug_2": "30 frames, shorter than a sample (35)"}


def test_normalisation_is_fitted_on_the_train_split_only(release, raw):
    test = task_dataset("t2i", release, "test")
    norm = test.normalisation
    reader = StageReader(release)
    statics = reader.statics()

    def canonical_markers(rows):
        out = []
        for r in rows:
            i = reader.seq_ids.index(r["seq_id"])
            R, t = np.asarray(statics["canonical_rotation"][i]), np.asarray(statics["canonical_translation"][i])
            m = reader.frames(r["seq_id"], ["markers"], 0, min(r["n_frames"], 300))["markers"]
            out.append((m @ R.T + t).reshape(len(m), -1))
        return np.concatenate(out)

    train = canonical_markers([r for r in _index(release) if r["split_t2i"] == "train"])
    every = canonical_markers([r for r in _index(release) if r["text"]])
    np.testing.assert_allclose(norm.mean["human"], train.mean(axis=0), atol=1e-5)
    np.testing.assert_allclose(norm.std["human"], train.std(axis=0), rtol=1e-4)
    assert np.abs(every.mean(axis=0) - train.mean(axis=0)).max() > 1e-3  # the test clips would have moved it
    assert norm.n_frames == len(train)
    s = test[0]
    back = norm.denormalise("human", s["human"][s["mask"]])
    np.testing.assert_allclose(back, test.raw_sample(0)[0]["human"][s["mask"]], atol=1e-4)


def test_a_given_normalisation_is_used_and_checked(release, raw, tmp_path):
    fitted = task_dataset("o2h", release, "val").normalisation
    fitted.save(tmp_path / "o2h.npz")
    again = task_dataset("o2h", release, "val", normalisation=Normalisation.load(tmp_path / "o2h.npz"))
    np.testing.assert_array_equal(again[0]["human"], task_dataset("o2h", release, "val")[0]["human"])
    with pytest.raises(ValueError, match="normalisation of task 'o2h'.*this dataset is task 'h2o'"):
        task_dataset("h2o", release, "train", normalisation=fitted)


def _batches(ds, workers: int) -> list[dict]:
    return list(DataLoader(ds, batch_size=4, shuffle=False, num_workers=workers))


@pytest.mark.parametrize("task", ["t2i", "p2f"])
def test_two_workers_give_the_batches_one_process_gives(release, task):
    ds = task_dataset(task, release, "train")
    ds[0]  # a reader opened here must not be shared with the workers
    serial, parallel = _batches(ds, 0), _batches(pickle.loads(pickle.dumps(ds)), 2)
    assert len(serial) == len(parallel) == -(-len(ds) // 4)
    for a, b in zip(serial, parallel, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            if isinstance(a[key], torch.Tensor):
                assert torch.equal(a[key], b[key]), key
            else:
                assert a[key] == b[key], key
