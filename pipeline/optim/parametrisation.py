"""The free variables of the optimisation steps and how they map back to contract arrays.

Rotations are optimised in the continuous 6D form (first two rows of the matrix,
Gram-Schmidt back to a rotation), translations in metres. The body's first 22 joints
(global orient + 21 body joints, shared by SMPL-H and SMPL-X) are free; the joints after
them (SMPL-X jaw and eyes, the hands) keep their rotations unless the hand step frees them.

The object's change is a smooth curve, not a free value per frame: the offsets from the
input are a uniform cubic B-spline over the frames (control points ``knot_frames`` apart).
Free per frame, the object chased the noisy hands frame by frame and gained jitter; a
spline can only move it by offsets that vary over a few knots, so the captured track keeps
its own high-frequency content, nothing is added to it.
"""

from __future__ import annotations

import math

import torch

from pipeline.geometry.rotations import (
    matrix_to_axis_angle,
    matrix_to_rotation_6d,
    rotation_6d_to_matrix,
)

BODY_JOINTS = 22


class BodyPose(torch.nn.Module):
    """rot6d (T,22,6) and transl (T,3) free; the other joints' rotations (T,J-22,3,3) fixed.

    The free variables are offsets from the input scaled per joint by ``step_scale`` (22,)
    and ``transl_scale``: Adam steps every variable by about its learning rate whatever its
    gradient, so these scales are how a loop makes some joints move slower than others.
    """

    def __init__(self, rotations: torch.Tensor, transl: torch.Tensor, step_scale: torch.Tensor | None = None,
                 transl_scale: float = 1.0):
        super().__init__()
        anchor = matrix_to_rotation_6d(rotations[:, :BODY_JOINTS]).detach().clone()
        self.register_buffer("anchor", anchor)
        self.register_buffer("anchor_transl", transl.detach().clone())
        scale = torch.ones(BODY_JOINTS, dtype=anchor.dtype) if step_scale is None else step_scale.to(anchor.dtype)
        self.register_buffer("step_scale", scale.reshape(1, BODY_JOINTS, 1).to(anchor.device))
        self.transl_scale = float(transl_scale)
        self.delta = torch.nn.Parameter(torch.zeros_like(anchor))
        self.delta_transl = torch.nn.Parameter(torch.zeros_like(self.anchor_transl))
        self.register_buffer("fixed", rotations[:, BODY_JOINTS:].detach().clone())

    @property
    def rot6d(self) -> torch.Tensor:
        return self.anchor + self.step_scale * self.delta

    @property
    def transl(self) -> torch.Tensor:
        return self.anchor_transl + self.transl_scale * self.delta_transl

    def rotations(self) -> torch.Tensor:
        """Local rotations (T,J,3,3) of every joint."""
        return torch.cat([rotation_6d_to_matrix(self.rot6d), self.fixed], dim=1)

    def arrays(self) -> dict[str, torch.Tensor]:
        """The contract's body/transl, body/global_orient (T,3), body/body_pose (T,21,3)."""
        with torch.no_grad():
            aa = matrix_to_axis_angle(rotation_6d_to_matrix(self.rot6d))
            return {"body/transl": self.transl.detach().clone(), "body/global_orient": aa[:, 0],
                    "body/body_pose": aa[:, 1:BODY_JOINTS]}


def cubic_bspline_basis(n_frames: int, knot_frames: int) -> torch.Tensor:
    """(T,C) weights of C uniform cubic B-spline control points at T frames, knots
    ``knot_frames`` apart from frame 0; each row sums to 1 (a constant offset is one value
    on every control point). ``knot_frames`` 1 still smooths (use it for tests)."""
    if n_frames < 1 or knot_frames < 1:
        raise ValueError(f"cubic_bspline_basis: n_frames {n_frames} and knot_frames {knot_frames} must be >= 1")
    u = torch.arange(n_frames, dtype=torch.float64) / knot_frames
    segment = torch.clamp(u.floor(), max=max(math.ceil((n_frames - 1) / knot_frames) - 1, 0)).long()
    t = u - segment
    weights = torch.stack([(1 - t) ** 3, 3 * t**3 - 6 * t**2 + 4, -3 * t**3 + 3 * t**2 + 3 * t + 1, t**3], dim=1) / 6
    n_control = int(segment.max()) + 4
    basis = torch.zeros(n_frames, n_control, dtype=torch.float64)
    rows = torch.arange(n_frames)[:, None]
    basis[rows, segment[:, None] + torch.arange(4)] = weights
    return basis.float()


class ObjectPose(torch.nn.Module):
    """rot6d (T,6) and translation (T,3) of the object: the input plus offsets that are a
    cubic B-spline with control points ``knot_frames`` apart (the free variables)."""

    def __init__(self, rotation: torch.Tensor, translation: torch.Tensor, knot_frames: int = 10):
        super().__init__()
        anchor = matrix_to_rotation_6d(rotation).detach().clone()
        self.register_buffer("anchor", anchor)
        self.register_buffer("anchor_translation", translation.detach().clone())
        basis = cubic_bspline_basis(anchor.shape[0], knot_frames).to(anchor)
        self.register_buffer("basis", basis)
        self.delta = torch.nn.Parameter(anchor.new_zeros(basis.shape[1], 6))
        self.delta_translation = torch.nn.Parameter(anchor.new_zeros(basis.shape[1], 3))

    @property
    def rot6d(self) -> torch.Tensor:
        return self.anchor + self.basis @ self.delta

    @property
    def translation(self) -> torch.Tensor:
        return self.anchor_translation + self.basis @ self.delta_translation

    def rotation(self) -> torch.Tensor:
        return rotation_6d_to_matrix(self.rot6d)

    def arrays(self) -> dict[str, torch.Tensor]:
        """The contract's object/rotation (T,3) axis-angle and object/translation (T,3)."""
        with torch.no_grad():
            return {"object/rotation": matrix_to_axis_angle(self.rotation()),
                    "object/translation": self.translation.clone()}
