"""MP4 and GIF files with the frames asked for."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from pipeline.render.video import write_video


def _frames(n: int, h: int = 34, w: int = 47) -> list[np.ndarray]:
    out = []
    for k in range(n):
        f = np.full((h, w, 3), 255, np.uint8)
        f[:, : 4 * (k + 1)] = (200, 40, 40)
        out.append(f)
    return out


def test_mp4_has_the_frame_count_and_size(tmp_path):
    import imageio_ffmpeg

    path = tmp_path / "clip.mp4"
    assert write_video(_frames(7), path, fps=10) == 7
    assert path.read_bytes()[4:8] == b"ftyp"
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(path))
    assert n == 7 and abs(secs - 0.7) < 0.05
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == (48, 34), "odd width padded to even for yuv420p"
    first = np.frombuffer(next(reader), np.uint8).reshape(34, 48, 3)
    assert first[17, 1, 0] > 150 and first[17, 1, 1] < 100, "the first frame's red band came through"


def test_gif_has_the_frame_count(tmp_path):
    path = tmp_path / "clip.gif"
    assert write_video(_frames(5), path, fps=25) == 5
    gif = Image.open(path)
    assert gif.format == "GIF" and gif.n_frames == 5 and gif.info["duration"] == 40


def test_unknown_format_and_no_frames_are_refused(tmp_path):
    with pytest.raises(ValueError, match="expected one of"):
        write_video(_frames(2), tmp_path / "clip.avi", fps=10)
    with pytest.raises(ValueError, match="no frames"):
        write_video([], tmp_path / "clip.gif", fps=10)
