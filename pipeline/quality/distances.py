"""Signed distances from posed body points to a posed object, through the object's SDF grid.

The grid lives in the object's template frame (`pipeline.objects.assets`), so points are
taken into that frame, ``p_obj = R^T (p - t) / s``, looked up and scaled back by ``s`` (the
object's per-frame size relative to its template, ``object/scale``); negative inside.
Unsigned distance to the surface is the absolute value (an upper bound outside the grid's
box, where nothing is close enough to matter).
"""

from __future__ import annotations

import numpy as np
import torch

from pipeline.geometry.frames import object_frame, posed_object_points
from pipeline.geometry.sdf import sdf_lookup

__all__ = ["ASSET_KEYS", "ObjectSDF", "object_frame", "posed_object_points"]

ASSET_KEYS = ("sdf_values", "sdf_origin", "sdf_spacing")


class ObjectSDF:
    """An object's SDF grid as tensors on one device; ``assets`` from `object_assets`."""

    def __init__(self, assets: dict[str, np.ndarray], dtype=torch.float32, device: str | torch.device = "cpu"):
        missing = [k for k in ASSET_KEYS if k not in assets]
        if missing:
            raise KeyError(f"object assets: missing {missing}; expected {ASSET_KEYS} (pipeline.objects.assets)")
        self.values = torch.as_tensor(np.asarray(assets["sdf_values"]), dtype=dtype, device=device)
        self.origin = torch.as_tensor(np.asarray(assets["sdf_origin"]), dtype=dtype, device=device)
        self.spacing = float(np.asarray(assets["sdf_spacing"]))

    def __call__(self, points: torch.Tensor, rotation: torch.Tensor, translation: torch.Tensor,
                 where: torch.Tensor | None = None, scale: torch.Tensor | None = None) -> torch.Tensor:
        """Signed distance (N,K) of world points (N,K,3) to the object posed by R (N,3,3), t (N,3)
        and scale s (N,) (None: 1); with ``where`` (N,K) bool only at those points, flattened (P,)."""
        local = object_frame(points, rotation, translation, scale)
        if where is not None:
            local = local[where]
        distance = self.lookup(local)
        if scale is None:
            return distance
        per_point = scale.to(distance.dtype)[:, None].expand(points.shape[:2])
        return distance * (per_point[where] if where is not None else per_point)

    def lookup(self, local: torch.Tensor) -> torch.Tensor:
        """Signed distance (...) at points (...,3) already in the object's frame."""
        return sdf_lookup(self.values, self.origin, self.spacing, local)
