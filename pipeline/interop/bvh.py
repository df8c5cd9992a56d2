"""A clip's skeleton motion as BVH (Biovision hierarchy) text.

The hierarchy is the body model's joint tree at the clip's shape (smplx joint names), each
``OFFSET`` the rest offset from the parent joint, a leaf's ``End Site`` half its own offset
further on. The root has ``OFFSET 0 0 0`` and six channels, its position channels the posed
pelvis in the world (rest pelvis + smplx ``transl``); every joint rotates by
``Zrotation Yrotation Xrotation`` in degrees, i.e. ``R = Rz Ry Rx`` (BVH channels compose in
the order listed), the clip's local joint rotation. Units: metres, world y-up, as the release.
BVH has no skin: the mesh and the object are in the glTF export.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.interop.clip import BodyRig, ClipMotion

EULER_ORDER = "ZYX"  # intrinsic: R = Rz(a) Ry(b) Rx(c), written as Zrotation Yrotation Xrotation
ROTATION_CHANNELS = "Zrotation Yrotation Xrotation"


def euler_degrees(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle (...,3) -> (...,3) degrees (z, y, x) with ``R = Rz Ry Rx``."""
    flat = np.asarray(axis_angle, dtype=np.float64).reshape(-1, 3)
    return Rotation.from_rotvec(flat).as_euler(EULER_ORDER, degrees=True).reshape(np.shape(axis_angle))


def depth_first(parents: np.ndarray) -> list[int]:
    """Joint indices in hierarchy order (each joint before its children, children by index)."""
    children = {j: [c for c in range(len(parents)) if parents[c] == j] for j in range(len(parents))}
    order, stack = [], [0]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    return order


def bvh_text(rig: BodyRig, motion: ClipMotion) -> str:
    """The BVH file of ``motion`` on ``rig`` (BVH has no comments: `interact export bvh`
    labels a SYNTHETIC clip in the file name)."""
    parents = rig.parents
    offsets = rig.rest_joints - rig.rest_joints[np.maximum(parents, 0)]
    offsets[0] = 0.0
    has_children = {int(p) for p in parents[1:]}
    order = depth_first(parents)
    lines = ["HIERARCHY"]
    depth = {0: 0}

    def fmt(v) -> str:
        return " ".join(f"{x:.6f}" for x in v)

    open_blocks: list[int] = []  # joints whose block is still open
    for j in order:
        d = 0 if j == 0 else depth[int(parents[j])] + 1
        depth[j] = d
        while open_blocks and depth[open_blocks[-1]] >= d:
            closing = open_blocks.pop()
            lines.append("  " * depth[closing] + "}")
        pad = "  " * d
        name = rig.joint_names[j]
        lines.append(f"{pad}{'ROOT' if j == 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {fmt(offsets[j])}")
        channels = f"6 Xposition Yposition Zposition {ROTATION_CHANNELS}" if j == 0 else f"3 {ROTATION_CHANNELS}"
        lines.append(f"{pad}  CHANNELS {channels}")
        if j not in has_children:
            lines += [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {fmt(0.5 * offsets[j])}", f"{pad}  }}"]
        open_blocks.append(j)
    while open_blocks:
        lines.append("  " * depth[open_blocks.pop()] + "}")
    angles = euler_degrees(motion.rotations)[:, order]  # (T,J,3)
    values = np.concatenate([motion.root_position, angles.reshape(angles.shape[0], -1)], axis=1)
    lines += ["MOTION", f"Frames: {values.shape[0]}", f"Frame Time: {1.0 / motion.fps:.8f}"]
    lines += [fmt(row) for row in values]
    return "\n".join(lines) + "\n"


def write_bvh(rig: BodyRig, motion: ClipMotion, path: str | os.PathLike) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(bvh_text(rig, motion))
    os.replace(tmp, path)
    return path
