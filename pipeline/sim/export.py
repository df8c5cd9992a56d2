"""A clip as files a physics-based imitation trainer (PhysHOI-, InterMimic-style) can start
from: the MJCF scene and its reference motion.

- ``scene.xml``: the self-contained MJCF (meshes inline), y up, 30 Hz control = a whole number
  of its timesteps;
- ``reference.npz``: ``qpos`` (T,nq) / ``qvel`` (T,nv) of the scene per frame (humanoid free
  joint: position, wxyz quaternion; 63 hinges in MuJoCo's joint order; the object's free joint),
  ``pd_targets`` (T,65) in actuator order (63 hinges, then the left / right hand's adhesion: 1
  while the reference hand touches the object, ``grip`` (T,2)), ``key_positions`` (T,23,3) of ``key_bodies``,
  ``contact`` (T,2) left / right hand near the object, ``fps``, and the names of ``joints``
  (qpos order), ``actuators`` and ``key_bodies``;
- ``meta.json``: seq_id, body model, gender, object, mass, frames, whether the data is SYNTHETIC.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np

from pipeline.release.files import write_npz
from pipeline.sim.clips import SimClip
from pipeline.sim.mjcf import SENSORS
from pipeline.sim.reference import Reference
from pipeline.sim.scene import ClipScene


def export_clip(folder: Path, clip: SimClip, scene: ClipScene, reference: Reference) -> Path:
    """Write ``scene.xml``, ``reference.npz`` and ``meta.json`` of a clip into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model = scene.model
    (folder / "scene.xml").write_text(scene.xml + "\n")
    joints = [model.joint(i).name for i in range(model.njnt)]
    write_npz(folder / "reference.npz", {
        "qpos": reference.qpos, "qvel": reference.qvel, "pd_targets": reference.targets,
        "key_positions": reference.positions, "contact": reference.contact, "grip": reference.grip, "fps": np.float64(reference.fps),
        "joints": np.array(joints), "actuators": np.array([model.actuator(i).name for i in range(model.nu)]),
        "key_bodies": np.array(SENSORS),
    })
    meta = {"seq_id": clip.seq_id, "body_model": clip.family, "gender": clip.gender, "object": clip.object_name,
            "object_mass_kg": round(scene.shape.mass, 6), "frames": reference.n_frames, "fps": reference.fps,
            "timestep": model.opt.timestep, "mujoco": mujoco.__version__, "synthetic": clip.synthetic}
    (folder / "meta.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")
    return folder
