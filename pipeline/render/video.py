"""Write frames to an MP4 (H.264 through imageio-ffmpeg's bundled ffmpeg) or a GIF (Pillow)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

FORMATS = (".mp4", ".gif")


def write_video(frames: Iterable[np.ndarray], path: str | Path, fps: float) -> int:
    """Write frames (H,W,3) uint8 to ``path`` (.mp4 or .gif); returns the number written.

    MP4 frames need even sizes for yuv420p, so odd sizes are padded by one white pixel.
    GIF frame times are whole centiseconds. Pillow merges a GIF frame equal to the one
    before into it, so frames meant to be counted must differ (`clip.render_clip`'s
    caption carries the time, so its frames always do).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: unknown video format {path.suffix!r}; expected one of {FORMATS}")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        return _write_gif(frames, path, fps)
    import imageio_ffmpeg

    writer, n = None, 0
    try:
        for frame in frames:
            frame = _even(np.ascontiguousarray(frame, dtype=np.uint8))
            if writer is None:
                writer = imageio_ffmpeg.write_frames(
                    str(path), (frame.shape[1], frame.shape[0]), fps=fps, codec="libx264",
                    pix_fmt_out="yuv420p", macro_block_size=1, quality=7,
                    ffmpeg_log_level="error")
                writer.send(None)
            writer.send(frame)
            n += 1
    finally:
        if writer is not None:
            writer.close()
    if n == 0:
        raise ValueError(f"{path}: no frames to write")
    return n


def _even(frame: np.ndarray) -> np.ndarray:
    h, w = frame.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return frame
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), constant_values=255)


def _write_gif(frames: Iterable[np.ndarray], path: Path, fps: float) -> int:
    from PIL import Image

    pictures = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    if not pictures:
        raise ValueError(f"{path}: no frames to write")
    duration = max(20, int(round(100.0 / fps)) * 10)
    pictures[0].save(path, save_all=True, append_images=pictures[1:], duration=duration, loop=0,
                     optimize=False, disposal=1)
    return len(pictures)
