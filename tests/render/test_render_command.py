"""`interact render`: a GIF with the frames asked for; an unknown clip named with close ids."""

from __future__ import annotations

import pytest
from PIL import Image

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
