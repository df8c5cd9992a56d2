"""`pipeline.interop.gltf`: the .glb passes the Khronos validator, and read back with pygltflib
(an independent reader) and skinned by the glTF rules, its body matches our forward pass."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch

from pipeline.body.forward import body_vertices
from pipeline.body.skinning import SubsetSkinner, full_pose
from pipeline.geometry.rotations import quaternion_to_matrix
from pipeline.interop.clip import read_clip
from pipeline.interop.gltf import influence_sets, quaternions_xyzw, write_glb
from pipeline.motion.world import frame_object_vertices
from pipeline.render.scene import POSE_ARRAYS, clip_layer_of
from pipeline.store import StageReader
from tests.interop.conftest import CLIPS

pygltflib = pytest.importorskip("pygltflib", reason="pygltflib reads the .glb back (the dev extra)")

# where `npm install gltf-validator` put the package (CI: `npm install --prefix ~/.cache/interact/npm
# gltf-validator`); NODE_PATH, when set, is searched first
VALIDATOR_HOME = Path.home() / ".cache" / "interact" / "npm" / "node_modules"
VALIDATE_JS = """
const v = require('gltf-validator'); const fs = require('fs');
v.validateBytes(new Uint8Array(fs.readFileSync(process.argv[2])), {maxIssues: 100})
  .then(r => console.log(JSON.stringify(r.issues)))
  .catch(e => { console.error(String(e)); process.exit(3); });
"""
COMPONENT = {5126: np.float32, 5121: np.uint8, 5123: np.uint16, 5125: np.uint32}
WIDTH = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def _node_env() -> dict[str, str] | None:
    node = shutil.which("node")
    if node is None:
        return None
    paths = [p for p in os.environ.get("NODE_PATH", "").split(os.pathsep) if p] + [str(VALIDATOR_HOME)]
    env = {**os.environ, "NODE_PATH": os.pathsep.join(paths)}
    found = subprocess.run([node, "-e", "require.resolve('gltf-validator')"], env=env, capture_output=True)
    return env if found.returncode == 0 else None


@pytest.fixture(scope="module")
def glbs(release_dir, body_models_root, tmp_path_factory) -> dict[str, Path]:
    reader = StageReader(release_dir)
    out = tmp_path_factory.mktemp("glb")
    return {s: write_glb(read_clip(reader, s, body_models_root), out / f"{s.replace('/', '_')}.glb")
            for s in reader.seq_ids}


def test_glb_passes_the_khronos_validator(glbs, tmp_path):
    env = _node_env()
    if env is None:
        pytest.skip(f"node or the gltf-validator npm package is absent (install: npm install --prefix "
                    f"{VALIDATOR_HOME.parent} gltf-validator)")
    script = tmp_path / "validate.js"
    script.write_text(VALIDATE_JS)
    for seq_id, path in glbs.items():
        run = subprocess.run(["node", str(script), str(path)], env=env, capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        issues = json.loads(run.stdout)
        assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, (seq_id, issues["messages"])


def _accessor(gltf, index: int) -> np.ndarray:
    acc = gltf.accessors[index]
    view = gltf.bufferViews[acc.bufferView]
    blob = gltf.binary_blob()
    dtype = np.dtype(COMPONENT[acc.componentType])
    width = WIDTH[acc.type]
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    flat = np.frombuffer(blob, dtype=dtype, count=acc.count * width, offset=start)
    return flat.reshape(acc.count, width) if width > 1 else flat


def _local_matrix(translation, rotation, scale) -> np.ndarray:
    m = np.eye(4)
    q = torch.as_tensor(np.asarray(rotation, dtype=np.float64)[[3, 0, 1, 2]])
    m[:3, :3] = quaternion_to_matrix(q).numpy() * np.asarray(scale, dtype=np.float64)[None]
    m[:3, 3] = translation
    return m


def _world_matrices(gltf, key: int) -> list[np.ndarray]:
    """Every node's world matrix at animation keyframe ``key``."""
    trs = [{"translation": n.translation or [0, 0, 0], "rotation": n.rotation or [0, 0, 0, 1],
            "scale": n.scale or [1, 1, 1]} for n in gltf.nodes]
    for anim in gltf.animations:
        for channel in anim.channels:
            trs[channel.target.node][channel.target.path] = _accessor(gltf, anim.samplers[channel.sampler].output)[key]
    parent = {c: i for i, n in enumerate(gltf.nodes) for c in (n.children or [])}
    world: dict[int, np.ndarray] = {}

    def of(i: int) -> np.ndarray:
        if i not in world:
            local = _local_matrix(**trs[i])
            world[i] = local if i not in parent else of(parent[i]) @ local
        return world[i]

    return [of(i) for i in range(len(gltf.nodes))]


def _skinned(gltf, key: int) -> np.ndarray:
    """Body vertices (V,3) at ``key`` by the glTF spec's skinning: sum_i w_i (G_ji IBM_ji) v."""
    node = next(n for n in gltf.nodes if n.skin is not None)
    skin, prim = gltf.skins[node.skin], gltf.meshes[node.mesh].primitives[0]
    world = _world_matrices(gltf, key)
    inverse_bind = _accessor(gltf, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    joint_mats = np.stack([world[n] for n in skin.joints]) @ inverse_bind  # (J,4,4)
    rest = _accessor(gltf, prim.attributes.POSITION).astype(np.float64)
    attrs = prim.attributes.__dict__
    out = np.zeros_like(rest)
    s = 0
    while attrs.get(f"JOINTS_{s}") is not None:
        joints, weights = _accessor(gltf, attrs[f"JOINTS_{s}"]), _accessor(gltf, attrs[f"WEIGHTS_{s}"])
        for i in range(4):
            m = joint_mats[joints[:, i].astype(np.int64)]
            out += weights[:, i, None] * (np.einsum("vab,vb->va", m[:, :3, :3], rest) + m[:, :3, 3])
        s += 1
    return out


@pytest.mark.parametrize("seq_id", list(CLIPS))
def test_skinned_vertices_match_the_forward_pass(glbs, release_dir, body_models_root, seq_id):
    gltf = pygltflib.GLTF2().load(str(glbs[seq_id]))
    reader = StageReader(release_dir)
    n = int(reader.row(seq_id)["n_frames"])
    keys = [0, n // 2, n - 1]
    frames = {k: np.asarray(v, dtype=np.float64) for k, v in reader.frames(seq_id, POSE_ARRAYS).items()}
    layer, betas = clip_layer_of(reader, seq_id, body_models_root)
    skinner = SubsetSkinner(layer, np.arange(layer.v_template.shape[0]))
    skinner.has_correctives = False  # what a skinned mesh can carry
    t = {k: torch.as_tensor(v[keys]) for k, v in frames.items()}
    with torch.no_grad():
        ours, _ = skinner(torch.as_tensor(betas), full_pose(t, layer_family(layer)), t["body/transl"])
    full = body_vertices(layer, {k: v[keys] for k, v in frames.items()}, betas)
    for i, key in enumerate(keys):
        got = _skinned(gltf, key)
        err = np.linalg.norm(got - ours[i].double().numpy(), axis=1).max()
        gap = np.linalg.norm(full[i] - ours[i].double().numpy(), axis=1).max()
        print(f"{seq_id} frame {key}: glTF vs LBS without correctives {err * 1e3:.4f} mm; "
              f"full smplx pass vs that {gap * 1e3:.4f} mm")
        assert err < 1e-3


def layer_family(layer) -> str:
    return "smplx" if hasattr(layer, "expression") else "smplh"


def test_object_node_and_ground(glbs, release_dir):
    seq_id = next(iter(CLIPS))
    gltf = pygltflib.GLTF2().load(str(glbs[seq_id]))
    reader = StageReader(release_dir)
    frames = reader.frames(seq_id)
    template = reader.objects()["box"]["vertices"]
    node = next(i for i, n in enumerate(gltf.nodes) if n.name == "object box")
    rest = _accessor(gltf, gltf.meshes[gltf.nodes[node].mesh].primitives[0].attributes.POSITION)
    for key in (0, 5):
        m = _world_matrices(gltf, key)[node]
        got = rest @ m[:3, :3].T + m[:3, 3]
        want = frame_object_vertices(template, frames, rows=slice(key, key + 1))[0]
        assert np.abs(got - want).max() < 1e-5
    ground = next(n for n in gltf.nodes if n.name == "ground")
    corners = _accessor(gltf, gltf.meshes[ground.mesh].primitives[0].attributes.POSITION)
    assert np.all(corners[:, 1] == 0.0)
    assert gltf.asset.extras["synthetic"] is True and "SYNTHETIC" in gltf.scenes[0].name


def test_influence_sets_keep_every_weight():
    rng = np.random.default_rng(0)
    w = np.zeros((50, 55))
    for row in w:  # 1 to 7 influences per vertex
        row[rng.choice(55, rng.integers(1, 8), replace=False)] = rng.random()
    w /= w.sum(1, keepdims=True)
    joints, weights = influence_sets(w)
    assert joints.shape == (50, 8) and joints.dtype == np.uint8
    back = np.zeros_like(w)
    np.add.at(back, (np.repeat(np.arange(50), 8), joints.reshape(-1).astype(int)), weights.reshape(-1))
    assert np.abs(back - w).max() < 1e-6
    assert np.abs(weights.astype(np.float64).sum(1) - 1).max() < 1e-7


def test_quaternions_stay_on_one_hemisphere():
    axis = np.array([0.0, 1.0, 0.0])
    angles = np.linspace(0, 3 * np.pi, 40)  # past pi the shortest quaternion would flip sign
    q = quaternions_xyzw(angles[:, None] * axis)
    assert np.all(np.einsum("tc,tc->t", q[1:], q[:-1]) > 0)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
