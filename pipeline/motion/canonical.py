"""Canonicalise a clip to its first frame: pelvis at the x-z origin, body facing +z.

One function, used by the feature builders and the benchmark loaders alike; it returns
the transform so callers can apply it to anything else in the clip's world (markers,
object vertices) and undo it.
"""

from __future__ import annotations

import numpy as np
import torch

from pipeline.geometry.frames import canonical_transform, heading_of_matrix
from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.motion.world import transform_sequence


def canonical_frame(global_orient0: np.ndarray, pelvis0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R (3,3), t (3,)) taking the first frame's pelvis (3,) to x-z origin and its facing to +z."""
    r0 = axis_angle_to_matrix(torch.as_tensor(np.asarray(global_orient0), dtype=torch.float64))
    heading = heading_of_matrix(r0)
    R, t = canonical_transform(torch.as_tensor(np.asarray(pelvis0), dtype=torch.float64), heading)
    return R.numpy(), t.numpy()


def canonicalize(frames: dict[str, np.ndarray], pelvis: np.ndarray, pelvis_rest: np.ndarray
                 ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Frame arrays of a clip expressed in its canonical frame, plus that frame's (R, t).

    ``pelvis`` (T,3) or (3,) is the posed root joint (its first frame is used); ``pelvis_rest``
    (3,) the shaped rest root joint J0 of the clip's body.
    """
    p0 = np.asarray(pelvis).reshape(-1, 3)[0]
    R, t = canonical_frame(np.asarray(frames["body/global_orient"])[0], p0)
    return transform_sequence(frames, R, t, pelvis_rest), R, t
