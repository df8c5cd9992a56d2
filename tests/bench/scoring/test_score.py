"""Scoring on a SYNTHETIC release (tests/bench/scoring/conftest.py): the ground truth scores
itself perfectly, and predictions with a known error give that error. The SYNTHETIC
clips keep the object about 0.5 m in front of the body, so no frame is a true contact."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from pipeline.bench.evaluator.model import SENTENCE_DIM, TINY
from pipeline.bench.evaluator.run import fit_evaluator, save_checkpoint
from pipeline.bench.scoring.score import (
    HANDS,
    ground_truth_predictions,
    score_predictions,
    scored_dataset,
)
from pipeline.geometry.rotations import (
    axis_angle_to_matrix,
    matrix_to_rotation_6d,
    rotation_6d_to_matrix,
)
from pipeline.store import StageReader
from tests.bench.evaluator.clips import CLIPS
from tests.text.fakes import BagOfWordsEncoder

KINEMATIC = ("o2h", "h2o", "p2f", "t2i", "a2i")
HUMAN_TASKS, OBJECT_TASKS = ("o2h", "p2f", "t2i", "a2i"), ("h2o", "p2f", "t2i", "a2i")


@pytest.fixture(scope="module")
def truth(release):
    return {task: ground_truth_predictions(task, release) for task in KINEMATIC}


def with_groups(predictions, **groups):
    return dataclasses.replace(predictions, groups={**predictions.groups, **groups})


def shifted_markers(human: np.ndarray, offset, frames=slice(None)) -> np.ndarray:
    """human (N, L, 231) with every marker of ``frames`` moved by offset (3,)."""
    out = human.reshape(*human.shape[:2], 77, 3).copy()
    out[:, frames] += np.asarray(offset, dtype=np.float32)
    return out.reshape(human.shape)


@pytest.mark.parametrize("task", KINEMATIC)
def test_the_ground_truth_scores_itself_perfectly(release, truth, task):
    report = score_predictions(task, release, truth[task])
    m = report["metrics"]
    assert report["n_samples"] == len(truth[task].seq_id)
    assert (m["contact_precision"], m["contact_recall"], m["contact_accuracy"], m["contact_F1"]) == (1, 1, 1, 1)
    if task in HUMAN_TASKS:
        assert m["MPMPE_m"] == 0.0 and m["local_MPMPE_m"] == 0.0 and m["foot_sliding_m"] > 0
    if task in OBJECT_TASKS:
        assert m["T_err_m"] == 0.0 and m["quaternion_error"] == 0.0 and m["rotation_angle_rad"] == 0.0
        assert m["O_err"] == pytest.approx(0.0, abs=1e-12)
    assert ("MPMPE_m" in m) == (task in HUMAN_TASKS) and ("T_err_m" in m) == (task in OBJECT_TASKS)
    assert "no SDF grid" in report["not_computed"]["penetration_m"]  # the SYNTHETIC objects carry none
    if task in ("t2i", "a2i"):
        assert "FID" not in m and "needs the trained evaluator" in report["not_computed"]["FID"]
        assert "one per sample" in report["not_computed"]["Multimodality"]


@pytest.mark.parametrize("task", ["o2h", "p2f"])
def test_markers_off_by_d_metres_give_mpmpe_d(release, truth, task):
    gt = truth[task]
    offset = np.array([0.03, 0.0, -0.04])  # d = 0.05 m
    m = score_predictions(task, release, with_groups(gt, human=shifted_markers(gt.groups["human"], offset)))["metrics"]
    base = score_predictions(task, release, gt)["metrics"]
    assert m["MPMPE_m"] == pytest.approx(0.05, rel=1e-5)
    assert m["local_MPMPE_m"] == pytest.approx(0.0, abs=1e-6)  # a rigid shift is no pose error
    assert m["foot_sliding_m"] == pytest.approx(base["foot_sliding_m"], abs=1e-6)  # nor sliding


def test_p2f_scores_the_future_frames_only(release, truth):
    gt = truth["p2f"]
    past = with_groups(gt, human=shifted_markers(gt.groups["human"], [1.0, 0, 0], slice(0, 10)))
    future = with_groups(gt, human=shifted_markers(gt.groups["human"], [1.0, 0, 0], slice(10, None)))
    assert score_predictions("p2f", release, past)["metrics"]["MPMPE_m"] == 0.0
    assert score_predictions("p2f", release, future)["metrics"]["MPMPE_m"] == pytest.approx(1.0, rel=1e-5)


def test_an_object_off_by_d_metres_and_theta_radians_gives_those_errors(release, truth):
    gt = truth["h2o"]
    obj = torch.as_tensor(gt.groups["object"], dtype=torch.float64)
    theta = 0.3
    turn = axis_angle_to_matrix(torch.tensor([0.0, theta, 0.0], dtype=torch.float64))
    rot6d = matrix_to_rotation_6d(turn @ rotation_6d_to_matrix(obj[..., :6]))
    moved = torch.cat([rot6d, obj[..., 6:] + torch.tensor([0.0, 0.2, 0.0], dtype=torch.float64)], dim=-1)
    m = score_predictions("h2o", release, with_groups(gt, object=moved.float().numpy()))["metrics"]
    assert m["T_err_m"] == pytest.approx(0.2, rel=1e-5)
    assert m["rotation_angle_rad"] == pytest.approx(theta, rel=1e-4)
    assert m["O_err"] == pytest.approx(2 * np.sqrt(2) * np.sin(theta / 2), rel=1e-4)


def test_an_object_held_at_a_fingertip_is_a_predicted_contact_on_every_frame(release, truth):
    """h2o: the predicted object's first sample point on fingertip marker HANDS[0] on every
    frame (the truth's markers), where the truth has no contact: precision 0 (every
    predicted contact wrong), recall 1 (none missed), accuracy 0, F1 0."""
    gt = truth["h2o"]
    points = StageReader(release).objects()
    obj = torch.as_tensor(gt.groups["object"], dtype=torch.float64)
    R = rotation_6d_to_matrix(obj[..., :6])  # (N, L, 3, 3)
    dataset = scored_dataset("h2o", release)
    markers = np.stack([dataset.raw_sample(i)[0]["human"] for i in range(len(dataset))])
    tip = torch.as_tensor(markers, dtype=torch.float64).reshape(*obj.shape[:2], 77, 3)[:, :, HANDS[0]]
    objects = [points[o]["sample_points"][0] for o in object_keys(release, gt)]
    p0 = torch.as_tensor(np.stack(objects), dtype=torch.float64)[:, None, :, None]  # (N, 1, 3, 1)
    translation = tip - (R @ p0)[..., 0]
    held = torch.cat([obj[..., :6], translation], dim=-1).float().numpy()
    m = score_predictions("h2o", release, with_groups(gt, object=held))["metrics"]
    assert (m["contact_precision"], m["contact_recall"], m["contact_accuracy"], m["contact_F1"]) == (0, 1, 0, 0)


def object_keys(release, predictions):
    rows = {r["seq_id"]: r["object"] for r in StageReader(release).index.select(["seq_id", "object"]).to_pylist()}
    return [rows[s] for s in predictions.seq_id]


def test_predictions_of_another_task_are_refused(release, truth):
    with pytest.raises(ValueError, match="predictions of task 'o2h'; expected 'h2o'"):
        score_predictions("h2o", release, truth["o2h"])


@pytest.fixture(scope="module")
def checkpoint(release, tmp_path_factory):
    """A TINY evaluator trained one epoch on the SYNTHETIC release (texts by the bag-of-words stand-in)."""
    torch.set_num_threads(1)
    state, scores, _ = fit_evaluator(release, TINY, 0, 1, 4, BagOfWordsEncoder(SENTENCE_DIM))
    path = tmp_path_factory.mktemp("scoring-checkpoint") / "checkpoint.pt"
    save_checkpoint(path, state, scores["config"], scores["inputs"])
    return path


def test_text_metrics_with_a_checkpoint(release, truth, checkpoint):
    encoder = BagOfWordsEncoder(SENTENCE_DIM)
    gt = score_predictions("t2i", release, truth["t2i"], checkpoint, encoder)
    m, n = gt["metrics"], gt["n_samples"]
    assert m["FID"] == pytest.approx(0.0, abs=1e-6)  # the test split against itself
    assert all(m[k] * n == pytest.approx(round(m[k] * n)) for k in ("R@1", "R@2", "R@3"))  # one batch of n
    assert 0 <= m["R@1"] <= m["R@2"] <= m["R@3"] <= 1 and m["MM_Dist"] > 0 and m["Diversity"] > 0
    assert "FID" not in gt["not_computed"] and "Multimodality" in gt["not_computed"]
    off = with_groups(truth["t2i"], human=shifted_markers(truth["t2i"].groups["human"], [0.5, 0, 0]))
    assert score_predictions("t2i", release, off, checkpoint, encoder)["metrics"]["FID"] > 1e-3


def test_text_metrics_read_the_checkpoints_normalisation_not_the_releases(release, truth, checkpoint, tmp_path):
    """The checkpoint's train statistics normalise what it embeds: changed in the checkpoint,
    the figures change; the release's own statistics are not refitted in their place."""
    encoder = BagOfWordsEncoder(SENTENCE_DIM)
    saved = torch.load(checkpoint, weights_only=True)
    norm = saved["inputs"]["normalisation"]
    norm["std"]["human"] = [2 * x for x in norm["std"]["human"]]
    other = tmp_path / "other-statistics.pt"
    torch.save(saved, other)
    first = score_predictions("t2i", release, truth["t2i"], checkpoint, encoder)["metrics"]
    again = score_predictions("t2i", release, truth["t2i"], checkpoint, encoder)["metrics"]
    moved = score_predictions("t2i", release, truth["t2i"], other, encoder)["metrics"]
    assert again == first
    assert moved["MM_Dist"] != pytest.approx(first["MM_Dist"], rel=1e-4)


def test_penetration_and_contact_ratio_where_the_objects_carry_an_sdf(tmp_path, monkeypatch):
    """SYNTHETIC objects whose SDF grid reads -0.01 m everywhere in a 40 m box (every marker
    is inside it): every marker penetrates by 0.01 m and is within the 0.02 m contact band."""
    import tests.bench.data.factories as factories

    plain = factories.object_assets

    def with_sdf(name, rng):
        return {**plain(name, rng), "sdf_values": np.full((2, 2, 2), -0.01, dtype=np.float32),
                "sdf_origin": np.full(3, -20.0, dtype=np.float32), "sdf_spacing": np.float32(40.0)}

    monkeypatch.setattr(factories, "object_assets", with_sdf)
    release = factories.build_release(tmp_path, CLIPS) / "InterAct"
    report = score_predictions("o2h", release, ground_truth_predictions("o2h", release))
    assert report["metrics"]["penetration_m"] == pytest.approx(0.01, rel=1e-5)
    assert report["metrics"]["contact_ratio"] == 1.0
    assert "penetration_m" not in report["not_computed"]


def test_predictions_that_miss_a_sample_are_refused(release, truth):
    gt = truth["o2h"]
    fewer = dataclasses.replace(gt, seq_id=gt.seq_id[1:], start=gt.start[1:],
                                groups={g: v[1:] for g, v in gt.groups.items()})
    with pytest.raises(ValueError, match=r"predictions of 4 samples lack 1 of the 5 o2h test samples"):
        score_predictions("o2h", release, fewer)
