"""One clip made ready for optimisation: device, tensors, rotations, the object's SDF.

``device="cuda"`` is honoured when torch sees a GPU and falls back to the CPU otherwise
(the report's ``device`` says which ran).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from pipeline.body.skinning import SubsetSkinner, full_pose
from pipeline.geometry.rotations import axis_angle_to_matrix
from pipeline.quality.distances import ObjectSDF
from pipeline.quality.posed import family_of, frame_tensors, local_rotations
from pipeline.quality.surface import SurfaceSample
from schemas.shards import OBJECT_SCALE


def pick_device(name: str) -> torch.device:
    """The device to run on: cuda only when asked for and present."""
    return torch.device("cuda" if name == "cuda" and torch.cuda.is_available() else "cpu")


@dataclass
class ClipContext:
    """A clip's pose tensors (float32, on ``device``) and what every step needs with them."""

    device: torch.device
    layer: object
    family: str
    tensors: dict[str, torch.Tensor]
    rotations: torch.Tensor  # (T,J,3,3) local joint rotations
    object_rotation: torch.Tensor  # (T,3,3)
    betas: torch.Tensor  # (B,)
    sdf: ObjectSDF
    object_points: torch.Tensor  # (P,3) template surface points
    object_scale: torch.Tensor | None = None  # (T,) the object's size over its template (None: 1)

    @property
    def n_frames(self) -> int:
        return int(self.rotations.shape[0])

    def posed(self, surface: SurfaceSample) -> tuple[torch.Tensor, torch.Tensor]:
        """Input vertices (T,K,3) of ``surface`` and their signed distances (T,K) to the object."""
        skinner = SubsetSkinner(self.layer, surface.ids).to(self.device)
        with torch.no_grad():
            verts, _ = skinner(self.betas, full_pose(self.tensors, self.family), self.tensors["body/transl"])
            sd = self.sdf(verts, self.object_rotation, self.tensors["object/translation"], scale=self.object_scale)
        return verts, sd

    def closest_distance(self, surface: SurfaceSample) -> float:
        """The smallest signed distance of the body to the object over the clip (m)."""
        return float(self.posed(surface)[1].min())


def prepare(frames: dict[str, np.ndarray], betas: np.ndarray, layer, object_assets: dict, device: str = "cpu",
            threads: int | None = None) -> ClipContext:
    """A `ClipContext` of one clip; ``layer`` (a float32 smplx layer) is moved to the device."""
    if layer.v_template.dtype != torch.float32:
        raise ValueError(f"body layer has dtype {layer.v_template.dtype}; the optimisation expects float32 "
                         "(pipeline.body.models.body_layer's default)")
    if threads is not None:
        torch.set_num_threads(threads)
    dev = pick_device(device)
    layer = layer.to(dev)
    family = family_of(layer)
    tensors = frame_tensors(frames, dtype=torch.float32, device=dev)
    if "sample_points" not in object_assets:
        raise KeyError("object assets: missing 'sample_points' (pipeline.objects.assets)")
    return ClipContext(
        device=dev, layer=layer, family=family, tensors=tensors,
        rotations=local_rotations(tensors, family),
        object_rotation=axis_angle_to_matrix(tensors["object/rotation"]),
        betas=torch.as_tensor(np.asarray(betas), dtype=torch.float32, device=dev).reshape(-1),
        sdf=ObjectSDF(object_assets, device=dev),
        object_points=torch.as_tensor(np.asarray(object_assets["sample_points"]), dtype=torch.float32, device=dev),
        object_scale=tensors.get(OBJECT_SCALE))
