"""Pose a body model over a sequence's frame arrays (smplx's full forward pass, chunked).

The heavy per-frame work of later stages uses the marker-only skinning path; this full
pass serves the stages that need every vertex (ground contact, alignment checks).
"""

from __future__ import annotations

import numpy as np
import torch


def _params(frames: dict[str, np.ndarray], sl: slice, betas: np.ndarray, family: str, dtype) -> dict:
    def t(name: str, width: int) -> torch.Tensor:
        return torch.as_tensor(np.asarray(frames[name][sl]).reshape(-1, width), dtype=dtype)

    n = np.asarray(frames["body/transl"][sl]).shape[0]
    p = dict(
        transl=t("body/transl", 3), global_orient=t("body/global_orient", 3),
        body_pose=t("body/body_pose", 63), left_hand_pose=t("body/left_hand_pose", 45),
        right_hand_pose=t("body/right_hand_pose", 45),
        betas=torch.as_tensor(np.asarray(betas), dtype=dtype).reshape(1, -1).expand(n, -1),
    )
    if family == "smplx":
        zeros3 = torch.zeros(n, 3, dtype=dtype)
        p.update(jaw_pose=zeros3, leye_pose=zeros3, reye_pose=zeros3,
                 expression=torch.zeros(n, 10, dtype=dtype))
    return p


@torch.no_grad()
def body_vertices(layer, frames: dict[str, np.ndarray], betas: np.ndarray,
                  chunk: int = 256, joints: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Posed vertices (T,V,3) (and joints (T,J,3) with ``joints``) of a sequence.

    ``layer`` comes from `pipeline.body.models.body_layer`; ``betas`` (B,) must have the
    layer's ``num_betas`` entries.
    """
    family = "smplx" if hasattr(layer, "expression") else "smplh"
    n = np.asarray(frames["body/transl"]).shape[0]
    betas = np.asarray(betas)[: layer.num_betas]
    verts, jts = [], []
    for start in range(0, n, chunk):
        out = layer(**_params(frames, slice(start, start + chunk), betas, family, layer.shapedirs.dtype))
        verts.append(out.vertices.double().numpy())
        jts.append(out.joints.double().numpy())
    v = np.concatenate(verts) if verts else np.zeros((0, layer.v_template.shape[0], 3))
    if joints:
        return v, np.concatenate(jts)
    return v


@torch.no_grad()
def rest_shape(layer, betas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The shaped rest pose of ``layer`` for betas (B,) (the first num_betas used; fewer are
    zeros): vertices (V,3) and joints (J,3), float64."""
    dtype = layer.shapedirs.dtype
    b = torch.as_tensor(np.asarray(betas)[: layer.num_betas], dtype=dtype).reshape(1, -1)
    from smplx.lbs import blend_shapes, vertices2joints

    v = layer.v_template[None] + blend_shapes(b, layer.shapedirs[..., : b.shape[1]])
    return v[0].double().numpy(), vertices2joints(layer.J_regressor, v)[0].double().numpy()


def rest_pelvis(layer, betas: np.ndarray) -> np.ndarray:
    """The root joint J0 (3,) of the shaped rest pose (what smplx rotates the body about)."""
    return rest_shape(layer, betas)[1][0]
