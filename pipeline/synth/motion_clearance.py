"""How deep a SYNTHETIC motion's body sinks into its object: the clean truth must not.

The kinds place objects where the posed hands (or feet, or seat) meet them, but the rest of
the body is free to pass through them: knees into a box lifted from the floor, the inner
plate of a dumbbell into the hip, a forearm into the side of a wide box. A truth that
penetrates is not clean, and a correction that mends it looks like one that moves the
data off the truth. The hands are left out here: `motion_grips.fit_grip` bounds them.
"""

from __future__ import annotations

import igl
import numpy as np

from pipeline.synth.motion_plan import Frames
from pipeline.synth.motion_rig import Rig, mat_to_rotvec, posed_vertices

MAX_BODY_DEPTH_M = 0.003  # the body off the hands may sink this far into the object ...
CHECK_FPS = 10.0  # ... in any frame at this rate


def body_depth(rig: Rig, frames: Frames, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per frame, how far (m, 0 when clear) the body's vertices off the hands sink into the
    object mesh (vertices (N,3), faces (F,3), template frame) posed by ``frames`` -> (T,)."""
    body = np.ones(rig.vertices.shape[0], bool)
    for side in ("left", "right"):
        body[rig.hand_vertices[side]] = False
    world = posed_vertices(rig, mat_to_rotvec(frames.local), frames.transl)[:, body]
    local = np.einsum("tvj,tjk->tvk", world - frames.obj_pos[:, None], frames.obj_rot)  # into the template frame
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    depth = np.zeros(local.shape[0])
    for k, pts in enumerate(local):
        near = pts[np.all((pts > lo) & (pts < hi), axis=1)]  # only points in the bounding box can be inside
        if near.shape[0]:
            depth[k] = max(0.0, -float(igl.signed_distance(near, vertices, faces)[0].min()))
    return depth
