"""A predictions file's sample drawn: made by the library from a SYNTHETIC release clip's
own markers and object motion (tests/bench/data/factories.py: random-walk clips, not
captured motion), it reads back as that clip in its sample's frame and its frames show
the markers and the object where they project; a bad file is refused naming file and field."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.bench.scoring.predictions import PredictionsError
from pipeline.motion.world import frame_object_vertices
from pipeline.render.clip import View, clip_cameras, pictures, render_clip
from pipeline.render.frame import BODY_COLOUR, OBJECT_COLOUR
from pipeline.render.predicted import posed_object_6d, read_sample, sample_caption, sample_geometry
from pipeline.store import StageReader
from tests.render.conftest import truth_file

VIEW = View(width=96, height=72, supersample=1)


def _hue_of(pixel: np.ndarray, rgb) -> bool:
    """Whether an 8-bit pixel is a shade (any brightness) of ``rgb``."""
    p = pixel[:3].astype(float)
    rgb = np.asarray(rgb)
    return bool(p.sum() > 20 and (p @ rgb) / (np.linalg.norm(p) * np.linalg.norm(rgb)) > 0.995)


def test_a_sample_of_the_clips_own_motion_reads_back_as_the_clip_in_its_frame(predicted_release, tmp_path):
    path, dataset = truth_file(predicted_release, tmp_path, "t2i", ("human", "object"), text=True)
    c, start, n = dataset.samples[1]
    seq_id = dataset.clips[c]["seq_id"]
    sample = read_sample(path, predicted_release, sample=1)
    assert (sample.seq_id, sample.start, sample.task, sample.predicted) == (seq_id, start, "t2i", ("human", "object"))
    assert sample.synthetic and sample.markers.shape == (n, 77, 3) and sample.object_vertices.shape == (n, 8, 3)
    assert sample_caption(sample).startswith("SYNTHETIC  t2i ") and "SYNTHETIC text 1" in sample_caption(sample)
    # the world clip carried into the sample's frame by the dataset's own (R, t)
    reader = StageReader(predicted_release)
    frames = reader.frames(seq_id, None, start, start + n)
    _, _, R, t = dataset.raw_sample(1)
    np.testing.assert_allclose(sample.markers, frames["markers"] @ R.T + t, atol=1e-4)
    world_object = frame_object_vertices(reader.objects()[dataset.clips[c]["object"]]["vertices"], frames)
    np.testing.assert_allclose(sample.object_vertices, world_object @ R.T + t, atol=1e-4)


def test_the_frames_show_the_markers_and_the_object_where_they_project(predicted_release, tmp_path):
    path, _ = truth_file(predicted_release, tmp_path, "t2i", ("human", "object"))
    sample = read_sample(path, predicted_release)
    geometry = sample_geometry(sample, np.array([0, len(sample.markers) - 1]))
    assert (geometry.frames == sample.start + np.array([0, len(sample.markers) - 1])).all()
    cameras = clip_cameras(geometry, VIEW)
    for k, image in enumerate(pictures(geometry, VIEW)):
        ox, oy, _ = cameras[k].project(sample.object_vertices[geometry.frames[k] - sample.start].mean(0))
        assert _hue_of(image[int(oy), int(ox)], OBJECT_COLOUR), f"frame {k}: no object at its centre"
        near = [cameras[k].project(m) for m in sample.markers[geometry.frames[k] - sample.start]]
        drawn = [_hue_of(image[int(y), int(x)], BODY_COLOUR) for x, y, _ in near
                 if 0 <= x < VIEW.width and 0 <= y < VIEW.height]
        assert len(drawn) == 77 and sum(drawn) >= 0.9 * 77, f"frame {k}: {sum(drawn)} of 77 markers drawn there"
        assert not any(_hue_of(p, BODY_COLOUR) for p in image[:4, :4].reshape(-1, 3)), "camera too close"
    frames = list(render_clip(geometry, VIEW, sample_caption(sample)))
    assert len(frames) == 2 and not (frames[0][:12] == next(pictures(geometry, VIEW))[:12]).all(), "captioned"


def test_o2h_draws_the_release_object_beside_the_predicted_markers(predicted_release, tmp_path):
    path, dataset = truth_file(predicted_release, tmp_path, "o2h", ("human",), n=3)
    sample = read_sample(path, predicted_release, sample=2)
    c, start, n = dataset.samples[2]
    assert sample.predicted == ("human",) and start > 0 and sample.start == start
    groups, _, _, _ = dataset.raw_sample(2)
    np.testing.assert_allclose(sample.markers, groups["human"][:n].reshape(n, 77, 3), atol=1e-6)
    obj = StageReader(predicted_release).objects()[dataset.clips[c]["object"]]["vertices"]
    np.testing.assert_allclose(sample.object_vertices, posed_object_6d(obj, groups["object"][:n]), atol=1e-6)


def test_posed_object_6d_is_the_axis_angle_posing_of_the_same_rotation():
    template = np.array([[0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]])
    rotation = np.array([[0.0, np.pi / 2, 0.0]])  # +x -> -z about +y
    six_d = np.array([[0.0, 0.0, 1.0, 0.0, 1.0, 0.0]])  # first two rows of R_y(90)
    motion = np.concatenate([six_d, [[1.0, 2.0, 3.0]]], axis=1)
    expected = frame_object_vertices(template, {"object/rotation": rotation, "object/translation": [[1.0, 2.0, 3.0]]})
    np.testing.assert_allclose(posed_object_6d(template, motion), expected, atol=1e-12)
    np.testing.assert_allclose(posed_object_6d(template, motion)[0, 0], [1.0, 2.0, 2.9], atol=1e-12)


@pytest.mark.slow  # 5 s: each refusal opens the task's dataset
def test_a_bad_predictions_file_is_refused_naming_the_file_and_the_field(predicted_release, tmp_path):
    path, dataset = truth_file(predicted_release, tmp_path, "t2i", ("human", "object"))
    with np.load(path) as data:
        good = {k: data[k] for k in data.files}

    def refused(name: str, **changes) -> str:
        bad = tmp_path / f"{name}.npz"
        np.savez(bad, **{**good, **changes})
        with pytest.raises(PredictionsError) as err:
            read_sample(bad, predicted_release)
        assert str(bad) in str(err.value)
        return str(err.value)

    short = refused("short", object=good["object"][:, :, :6])
    assert "field 'object'" in short and "(2, 300, 9)" in short
    assert "field 'seq_id' [1] is 'grab/s1_mug_9'" in refused("clip", seq_id=np.array([good["seq_id"][0],
                                                                                        "grab/s1_mug_9"]))
    assert "field 'start' [0] is 3" in refused("start", start=np.array([3, 0]))
    assert "field 'task' is 'x2y'" in refused("task", task=np.str_("x2y"))
    assert "field 'human' holds NaN" in refused("nan", human=np.full_like(good["human"], np.nan))
    with pytest.raises(PredictionsError, match=r"--sample 2: the file holds 2 samples"):
        read_sample(path, predicted_release, sample=2)
    with pytest.raises(PredictionsError, match="no predictions file here"):
        read_sample(tmp_path / "none.npz", predicted_release)
