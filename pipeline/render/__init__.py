"""Offscreen rendering of clips: body mesh + object + ground plane, pure-software z-buffer.

`raster` (triangles -> pixels), `camera` (pinhole camera, follow path), `frame` (one
picture of meshes over the ground), `scene` (a clip's posed meshes from any stage's
shards), `clip` (the frames of a clip), `video` (MP4 / GIF); `markers` (the 77 markers as
spheres and bones) and `predicted` (a predictions file's sample as a clip to draw; imported
from there, as it loads the benchmark's datasets).
"""

from pipeline.render.camera import Camera
from pipeline.render.clip import View, render_clip
from pipeline.render.frame import draw
from pipeline.render.scene import ClipGeometry, clip_geometry
from pipeline.render.video import write_video

__all__ = ["Camera", "ClipGeometry", "View", "clip_geometry", "draw", "render_clip", "write_video"]
