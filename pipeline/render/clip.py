"""The frames of one clip: body mesh and object, a camera following the person, a caption."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw

from pipeline.render.camera import Camera, follow_path, heading
from pipeline.render.frame import BODY_COLOUR, OBJECT_COLOUR, draw
from pipeline.render.scene import ClipGeometry


@dataclass(frozen=True)
class View:
    """Image size and camera placement of a rendering."""

    width: int = 480
    height: int = 360
    fov_deg: float = 40.0
    supersample: int = 2
    azimuth_deg: float = 40.0     # turned from the body's front to its right
    elevation_deg: float = 15.0
    min_radius: float = 1.0       # m: the smallest scene half-size the camera frames


def clip_cameras(geometry: ClipGeometry, view: View) -> list[Camera]:
    """One camera per frame of ``geometry``, following its pelvis (see `follow_path`)."""
    step = float(np.median(np.diff(geometry.frames))) if len(geometry.frames) > 1 else 1.0
    eyes, targets = follow_path(geometry.pelvis, float(heading(geometry.global_orient[:1])[0]),
                                scene_radius(geometry, view.min_radius), view.fov_deg,
                                geometry.fps / max(step, 1.0), view.azimuth_deg, view.elevation_deg)
    return [Camera(eye=e, target=t, width=view.width, height=view.height, fov_deg=view.fov_deg)
            for e, t in zip(eyes, targets, strict=True)]


def scene_radius(geometry: ClipGeometry, minimum: float) -> float:
    """Half-size (m) the camera must frame: farthest body or object vertex from the pelvis."""
    parts = [geometry.body_vertices] + ([geometry.object_vertices] if geometry.object_vertices is not None else [])
    reach = max(float(np.linalg.norm(p - geometry.pelvis[:, None], axis=-1).max()) for p in parts)
    return max(minimum, 1.05 * reach)


def render_clip(geometry: ClipGeometry, view: View = View(), caption: str | None = None) -> Iterator[np.ndarray]:
    """Frames (H,W,3) uint8 of the clip, one per entry of ``geometry.frames``.

    Each frame carries the caption (the clip id and time; SYNTHETIC first when the shards
    say so) and a thin time bar along its bottom edge.
    """
    n = len(geometry.frames)
    text = caption if caption is not None else default_caption(geometry)
    for k, image in enumerate(pictures(geometry, view)):
        t = geometry.frames[k] / geometry.fps
        yield annotate(image, f"{text}  t={t:.2f}s" if text else "", (k + 1) / n)


def pictures(geometry: ClipGeometry, view: View) -> Iterator[np.ndarray]:
    """The bare frames (H,W,3) uint8 of the clip: meshes and ground, nothing written on them."""
    for k, camera in enumerate(clip_cameras(geometry, view)):
        meshes = [(geometry.body_vertices[k], geometry.body_faces, BODY_COLOUR, True)]
        if geometry.object_vertices is not None:
            meshes.append((geometry.object_vertices[k], geometry.object_faces, OBJECT_COLOUR))
        yield draw(meshes, camera, view.supersample)


def default_caption(geometry: ClipGeometry) -> str:
    return ("SYNTHETIC  " if geometry.synthetic else "") + geometry.seq_id


def annotate(image: np.ndarray, text: str, progress: float | None) -> np.ndarray:
    """``image`` with ``text`` at its top left and a time bar of ``progress`` (0..1) at its bottom."""
    picture = Image.fromarray(image)
    pen = ImageDraw.Draw(picture)
    if text:
        box = pen.textbbox((4, 3), text)
        pen.rectangle((box[0] - 2, box[1] - 2, box[2] + 2, box[3] + 2), fill=(255, 255, 255))
        pen.text((4, 3), text, fill=(20, 20, 20))
    if progress is not None:
        h, w = image.shape[:2]
        pen.rectangle((0, h - 3, int(round(progress * (w - 1))), h - 1), fill=(60, 60, 60))
    return np.asarray(picture)


def strip(geometry: ClipGeometry, view: View) -> np.ndarray:
    """The clip's frames side by side (H, W * T, 3) uint8, uncaptioned: a thumbnail strip."""
    return np.concatenate(list(pictures(geometry, view)), axis=1)
