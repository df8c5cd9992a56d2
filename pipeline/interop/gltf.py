"""A clip as one binary glTF 2.0 file (.glb): the skinned body, the object, the ground.

- Body: the rig's joints as a node tree (smplx joint names; each node's translation its rest
  offset from the parent, the root's the posed pelvis), one skinned mesh of the shaped rest
  vertices with the model's skin weights (``JOINTS_n`` / ``WEIGHTS_n``, as many sets of four
  as the model's most-influenced vertex needs, so no weight is dropped) and inverse bind
  matrices ``translate(-J_j)``. The animation has one rotation channel per joint (the clip's
  local rotations) and the root's translation channel: a viewer's skinning then reproduces
  smplx's forward pass without pose correctives (`pipeline.interop.clip`).
- Object: its centred template as a node animated in translation, rotation and scale
  (``s R v + t``).
- Ground: a square at y = 0 under the clip.

Keyframes are the clip's frames at its fps, interpolation LINEAR (glTF slerps rotations;
consecutive quaternions are kept on one hemisphere). World y-up, metres: glTF's own axes.
"""

from __future__ import annotations

import json
import os
import struct
from pathlib import Path

import numpy as np
import torch

from pipeline.geometry.rotations import axis_angle_to_quaternion
from pipeline.interop.clip import ExportClip

FLOAT, UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT = 5126, 5121, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
TYPES = {1: "SCALAR", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
GROUND_MARGIN = 1.0  # metres of ground around the clip's pelvis path


def quaternions_xyzw(axis_angle: np.ndarray) -> np.ndarray:
    """Axis-angle (T,...,3) -> unit quaternions (T,...,4) in glTF's x, y, z, w order, each frame
    on the hemisphere of the frame before it (so that slerp between keys takes the short way)."""
    q = axis_angle_to_quaternion(torch.as_tensor(np.asarray(axis_angle, dtype=np.float64))).numpy()
    q = q[..., [1, 2, 3, 0]]
    if q.shape[0] > 1:
        dots = np.einsum("t...c,t...c->t...", q[1:], q[:-1])
        flips = np.cumprod(np.where(dots < 0, -1.0, 1.0), axis=0)
        q[1:] *= flips[..., None]
    return q


def influence_sets(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Skin weights (V,J) -> joint indices (V,4S) uint8/uint16 and weights (V,4S) float32, S the
    fewest sets of four that hold every vertex's non-zero weights; each row sums to 1 in
    float32 (its largest weight takes the rounding) and unused slots are joint 0, weight 0."""
    w = np.asarray(weights, dtype=np.float64)
    n_sets = max(1, -(-int((w > 0).sum(1).max()) // 4))
    k = 4 * n_sets
    order = np.argsort(-w, axis=1, kind="stable")[:, :k]
    kept = np.take_along_axis(w, order, axis=1)
    kept = kept / kept.sum(1, keepdims=True)
    joints = np.where(kept > 0, order, 0)
    out = kept.astype(np.float32)
    rest = out[:, 1:].astype(np.float64).sum(1)
    out[:, 0] = (1.0 - rest).astype(np.float32)
    dtype = np.uint8 if w.shape[1] <= 256 else np.uint16
    return joints.astype(dtype), out


class _Buffer:
    """The binary chunk and its accessors, one buffer view each, 4-byte aligned."""

    def __init__(self):
        self.data = bytearray()
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def add(self, array: np.ndarray, component: int, target: int | None = None,
            bounds: bool = False) -> int:
        array = np.ascontiguousarray(array)
        width = 1 if array.ndim == 1 else int(np.prod(array.shape[1:]))
        offset = len(self.data)
        self.data += array.tobytes()
        self.data += b"\0" * (-len(self.data) % 4)
        view = {"buffer": 0, "byteOffset": offset, "byteLength": array.nbytes}
        if target is not None:
            view["target"] = target
        self.views.append(view)
        accessor = {"bufferView": len(self.views) - 1, "componentType": component,
                    "count": int(array.shape[0]), "type": TYPES[width]}
        if bounds:
            flat = array.reshape(array.shape[0], -1)
            accessor["min"] = [float(x) for x in flat.min(0)]
            accessor["max"] = [float(x) for x in flat.max(0)]
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def _material(name: str, rgb: tuple[float, float, float]) -> dict:
    return {"name": name, "doubleSided": True,
            "pbrMetallicRoughness": {"baseColorFactor": [*rgb, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.8}}


def gltf_document(clip: ExportClip) -> tuple[dict, bytes]:
    """(glTF JSON, binary buffer) of ``clip``."""
    rig, motion = clip.rig, clip.motion
    n_frames, n_joints = motion.rotations.shape[:2]
    buf = _Buffer()
    times = buf.add((np.arange(n_frames) / motion.fps).astype(np.float32), FLOAT, bounds=True)

    # nodes: 0..J-1 the joints, then body mesh, object, ground; the skeleton root and the
    # meshes are the scene's roots (a skinned mesh ignores its parents' transforms)
    joint_node = np.arange(n_joints)
    nodes: list[dict] = []
    roots: list[int] = []
    offsets = rig.rest_joints - rig.rest_joints[np.maximum(rig.parents, 0)]
    offsets[0] = motion.root_position[0]
    for j in range(n_joints):
        nodes.append({"name": rig.joint_names[j], "translation": [float(x) for x in offsets[j]]})
    for j in range(1, n_joints):
        nodes[joint_node[rig.parents[j]]].setdefault("children", []).append(int(joint_node[j]))
    roots.append(int(joint_node[0]))

    joints, weights = influence_sets(rig.weights)
    attributes = {"POSITION": buf.add(rig.rest_vertices.astype(np.float32), FLOAT, ARRAY_BUFFER, bounds=True)}
    for s in range(joints.shape[1] // 4):
        attributes[f"JOINTS_{s}"] = buf.add(joints[:, 4 * s:4 * s + 4], UNSIGNED_BYTE if joints.dtype == np.uint8
                                            else UNSIGNED_SHORT, ARRAY_BUFFER)
        attributes[f"WEIGHTS_{s}"] = buf.add(weights[:, 4 * s:4 * s + 4], FLOAT, ARRAY_BUFFER)
    meshes = [{"name": f"body ({rig.family}, {rig.gender})", "primitives": [{
        "attributes": attributes, "material": 0,
        "indices": buf.add(rig.faces.reshape(-1).astype(np.uint32), UNSIGNED_INT, ELEMENT_ARRAY_BUFFER)}]}]
    inverse_bind = np.tile(np.eye(4), (n_joints, 1, 1))
    inverse_bind[:, :3, 3] = -rig.rest_joints
    skin = {"name": "body skeleton", "skeleton": int(joint_node[0]), "joints": [int(n) for n in joint_node],
            "inverseBindMatrices": buf.add(inverse_bind.transpose(0, 2, 1).reshape(n_joints, 16).astype(np.float32),
                                           FLOAT)}
    body_node = len(nodes)
    nodes.append({"name": "body", "mesh": 0, "skin": 0})
    roots.append(body_node)

    samplers, channels = [], []

    def animate(node: int, path: str, values: np.ndarray) -> None:
        samplers.append({"input": times, "interpolation": "LINEAR",
                         "output": buf.add(values.astype(np.float32), FLOAT)})
        channels.append({"sampler": len(samplers) - 1, "target": {"node": int(node), "path": path}})

    quats = quaternions_xyzw(motion.rotations)  # (T,J,4)
    animate(joint_node[0], "translation", motion.root_position)
    for j in range(n_joints):
        animate(joint_node[j], "rotation", quats[:, j])

    materials = [_material("body", (0.55, 0.62, 0.75))]
    obj = clip.object
    if obj is not None:
        materials.append(_material("object", (0.85, 0.55, 0.3)))
        meshes.append({"name": obj.name, "primitives": [{
            "attributes": {"POSITION": buf.add(obj.vertices.astype(np.float32), FLOAT, ARRAY_BUFFER, bounds=True)},
            "indices": buf.add(obj.faces.reshape(-1).astype(np.uint32), UNSIGNED_INT, ELEMENT_ARRAY_BUFFER),
            "material": len(materials) - 1}]})
        object_node = len(nodes)
        nodes.append({"name": f"object {obj.name}", "mesh": len(meshes) - 1})
        roots.append(object_node)
        animate(object_node, "translation", obj.translation)
        animate(object_node, "rotation", quaternions_xyzw(obj.rotation))
        if obj.scale is not None:
            animate(object_node, "scale", np.repeat(np.asarray(obj.scale, dtype=np.float64).reshape(-1, 1), 3, 1))

    materials.append(_material("ground", (0.8, 0.8, 0.78)))
    centre = motion.root_position[:, [0, 2]].mean(0)
    half = np.abs(motion.root_position[:, [0, 2]] - centre).max() + GROUND_MARGIN
    x0, z0, x1, z1 = centre[0] - half, centre[1] - half, centre[0] + half, centre[1] + half
    corners = np.array([[x0, 0, z0], [x0, 0, z1], [x1, 0, z1], [x1, 0, z0]], dtype=np.float32)
    meshes.append({"name": "ground", "primitives": [{
        "attributes": {"POSITION": buf.add(corners, FLOAT, ARRAY_BUFFER, bounds=True)},
        "indices": buf.add(np.array([0, 1, 2, 0, 2, 3], dtype=np.uint32), UNSIGNED_INT, ELEMENT_ARRAY_BUFFER),
        "material": len(materials) - 1}]})
    nodes.append({"name": "ground", "mesh": len(meshes) - 1})
    roots.append(len(nodes) - 1)

    extras = {"seq_id": clip.seq_id, "body_model": rig.family, "gender": rig.gender, "fps": motion.fps,
              "synthetic": clip.synthetic,
              "note": "body skinned without pose correctives (linear blend skinning of the shaped rest mesh)"}
    if clip.synthetic:
        extras["warning"] = "SYNTHETIC data and SYNTHETIC body model from the toolkit's fixture build"
    doc = {
        "asset": {"version": "2.0", "generator": "InterAct toolkit (interact export gltf)", "extras": extras},
        "scene": 0, "scenes": [{"name": f"{clip.seq_id}{' (SYNTHETIC)' if clip.synthetic else ''}", "nodes": roots}], "nodes": nodes, "meshes": meshes,
        "materials": materials, "skins": [skin],
        "animations": [{"name": clip.seq_id, "samplers": samplers, "channels": channels}],
        "accessors": buf.accessors, "bufferViews": buf.views, "buffers": [{"byteLength": len(buf.data)}],
    }
    return doc, bytes(buf.data)


def glb_bytes(doc: dict, binary: bytes) -> bytes:
    """A GLB container: 12-byte header, the JSON chunk (space-padded), the BIN chunk."""
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary = binary + b"\0" * (-len(binary) % 4)
    length = 12 + 8 + len(text) + 8 + len(binary)
    return (struct.pack("<III", 0x46546C67, 2, length) + struct.pack("<II", len(text), 0x4E4F534A) + text
            + struct.pack("<II", len(binary), 0x004E4942) + binary)


def write_glb(clip: ExportClip, path: str | os.PathLike) -> Path:
    """Write ``clip`` as a .glb at ``path`` (through a temporary file beside it)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(glb_bytes(*gltf_document(clip)))
    os.replace(tmp, path)
    return path
