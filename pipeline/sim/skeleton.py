"""The simulated humanoid's skeleton: the body model's 22 body joints in the shaped rest pose,
and every vertex assigned to the body joint that moves it most.

Finger, jaw and eye joints are folded into their wrist / head: the simulated hand is one rigid
part (a PD-driven finger chain would add 90 hinges for contacts the synthetic and most real
references do not resolve).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from pipeline.body.forward import rest_shape
from pipeline.body.models import body_layer

BODY_JOINTS = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist",
)
N_BODY = len(BODY_JOINTS)


@dataclass(frozen=True)
class RestSkeleton:
    """joints (22,3) rest joint locations (y-up, metres); parents (22,) (-1 for the root);
    vertices (V,3) the shaped rest vertices; part (V,) the body joint each vertex belongs to."""

    family: str
    joints: np.ndarray
    parents: np.ndarray
    vertices: np.ndarray
    part: np.ndarray

    @property
    def offsets(self) -> np.ndarray:
        """(22,3) each joint minus its parent (the root: its own location)."""
        rel = self.joints.copy()
        rel[1:] -= self.joints[self.parents[1:]]
        return rel


def fold_to_body(parents: np.ndarray, n_body: int = N_BODY) -> np.ndarray:
    """(J,) the body joint (< n_body) each joint of a tree ``parents`` (J,) belongs to: itself,
    or its nearest ancestor among the body joints."""
    out = np.arange(len(parents))
    for j in range(len(parents)):
        k = j
        while k >= n_body:
            k = int(parents[k])
        out[j] = k
    return out


def rest_skeleton(root: str | os.PathLike, family: str, gender: str, betas: np.ndarray) -> RestSkeleton:
    """The shaped rest skeleton of a body model (``family`` smplh | smplx) for ``betas`` (B,)."""
    layer = body_layer(root, family, gender)
    vertices, joints = rest_shape(layer, np.asarray(betas, dtype=float).reshape(-1))
    parents = layer.parents.numpy().astype(np.int64)
    parents[0] = -1
    owner = fold_to_body(parents)
    weights = layer.lbs_weights.double().numpy()  # (V,J)
    body_weights = np.zeros((weights.shape[0], N_BODY))
    np.add.at(body_weights.T, owner, weights.T)
    return RestSkeleton(family, joints[:N_BODY].copy(), parents[:N_BODY].copy(), vertices,
                        body_weights.argmax(1))
