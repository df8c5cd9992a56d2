"""`interact render`: a GIF with the frames asked for; an unknown clip named with close ids; a
predictions file's sample drawn, a bad one refused naming file and field."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from tests.render.conftest import truth_file
from tests.stages.conftest import REPO, interact, write_params


@pytest.mark.slow
def test_render_writes_the_frames_asked_for_and_names_close_ids(small_stage, body_models_root, tmp_path):
    params = write_params(tmp_path)
    (tmp_path / "bodies").symlink_to(body_models_root)
    out = tmp_path / "walk.gif"
    res = interact("render", "grab/walk_box_0", "--in", str(small_stage), "--frames", "2:6", "--size", "64x48",
                   "--out", str(out), "-p", str(params), cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    gif = Image.open(out)
    assert gif.format == "GIF" and gif.n_frames == 4 and gif.size == (64, 48)
    res = interact("render", "grab/walk_box_7", "--in", str(small_stage), "-p", str(params), cwd=REPO)
    assert res.returncode == 1
    assert str(small_stage) in res.stderr and "grab/walk_box_0" in res.stderr and "close ids" in res.stderr


def test_render_predictions_draws_the_sample_asked_for_and_refuses_a_bad_file(predicted_release, tmp_path):
    params = write_params(tmp_path)
    path, dataset = truth_file(predicted_release, tmp_path, "t2i", ("human", "object"))
    out = tmp_path / "sample.gif"
    res = interact("render", "--predictions", str(path), "--sample", "1", "--release", str(predicted_release),
                   "--every", "10", "--size", "64x48", "--out", str(out), "-p", str(params), cwd=REPO)
    assert res.returncode == 0, res.stderr[-3000:]
    n = dataset.samples[1][2]
    gif = Image.open(out)
    assert gif.format == "GIF" and gif.n_frames == len(range(0, n, 10)) and gif.size == (64, 48)
    assert f"sample 1 (t2i {dataset.clips[dataset.samples[1][0]]['seq_id']}@0, predicted human and object)" in res.stderr
    bad = tmp_path / "bad.npz"
    with np.load(path) as data:
        np.savez(bad, **{**{k: data[k] for k in data.files}, "human": data["human"][:, :10]})
    res = interact("render", "--predictions", str(bad), "--release", str(predicted_release), "--out",
                   str(tmp_path / "bad.gif"), "-p", str(params), cwd=REPO)
    assert res.returncode == 1 and str(bad) in res.stderr and "field 'human'" in res.stderr
    res = interact("render", "grab/s1_mug_1", "--predictions", str(path), "-p", str(params), cwd=REPO)
    assert res.returncode == 2 and "give no seq_id" in res.stderr
