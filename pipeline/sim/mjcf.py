"""The MJCF scene of one clip: the humanoid of a body model and shape (bodies at the skeleton's
joints, three limited hinges each, PD position actuators with per-part gains, then an adhesion
actuator on each hand: the fingerless hand's grip), the object as a free body with convex collision and a mass from its volume, and the ground plane.

World frame as the release's: y up, metres, ground at y = 0 (gravity along -y). Sensors: the
world position of the 22 body joints, then of the object's centre (`SENSORS`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from pipeline.sim.geoms import Geom, body_geoms, hull_volume
from pipeline.sim.skeleton import BODY_JOINTS, N_BODY, RestSkeleton
from schemas.sim import SceneParams

PART = {1: "hip", 2: "hip", 4: "knee", 5: "knee", 7: "ankle", 8: "ankle", 10: "toe", 11: "toe",
        3: "torso", 6: "torso", 9: "torso", 12: "neck", 15: "head", 13: "collar", 14: "collar",
        16: "shoulder", 17: "shoulder", 18: "elbow", 19: "elbow", 20: "wrist", 21: "wrist"}
# hinge limits (degrees) about x, y, z per part: wide enough for the released motions (the
# converter clips targets into them), narrow enough to keep knees and elbows from folding back
LIMITS = {
    "hip": ((-160, 60), (-90, 90), (-90, 90)), "knee": ((-10, 170), (-40, 40), (-40, 40)),
    "ankle": ((-60, 60), (-60, 60), (-60, 60)), "toe": ((-45, 45), (-30, 30), (-30, 30)),
    "torso": ((-70, 70), (-70, 70), (-70, 70)), "neck": ((-80, 80), (-80, 80), (-80, 80)),
    "head": ((-80, 80), (-80, 80), (-80, 80)), "collar": ((-60, 60), (-60, 60), (-60, 60)),
    "shoulder": ((-180, 180), (-180, 180), (-180, 180)), "elbow": ((-170, 170), (-170, 170), (-170, 170)),
    "wrist": ((-100, 100), (-100, 100), (-100, 100)),
}
AXES = ("x", "y", "z")
SENSORS = (*BODY_JOINTS, "object")
# the hands that grip, in the order of the reference's contact columns (left, right): their
# adhesion actuators follow the 63 hinge actuators
GRIP_BODIES = ("left_wrist", "right_wrist")
N_HINGE_ACTUATORS = 3 * (N_BODY - 1)
# humanoid geoms touch the ground and the object, not each other (the skinned shapes overlap
# at rest); the object touches the ground and the humanoid
CONTACT = {"humanoid": (2, 1), "ground": (1, 2), "object": (1, 3)}


class SimModelError(ValueError):
    """A scene that cannot be built or compiled; the message names the clip's part at fault."""


@dataclass(frozen=True)
class ObjectShape:
    """The object's collision: ``parts`` convex vertex sets (P_i,3) in its template frame, and
    its mass (kg)."""

    name: str
    parts: tuple[np.ndarray, ...]
    mass: float


def object_shape(name: str, vertices: np.ndarray, faces: np.ndarray, scene: SceneParams) -> ObjectShape:
    """Collision parts and mass (density x hull volume) of an object template (V,3) / (F,3)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or not np.isfinite(vertices).all():
        raise SimModelError(f"object {name!r}: vertices of shape {vertices.shape}; expected finite (V,3)")
    if scene.collision == "coacd":
        from pipeline.sim.decompose import convex_parts

        parts = convex_parts(vertices, np.asarray(faces), scene.coacd_threshold)
    else:
        parts = (vertices,)
    volumes = [hull_volume(p) for p in parts]
    if sum(volumes) <= 1e-9:
        raise SimModelError(f"object {name!r}: its {len(vertices)} vertices span no volume (flat or "
                            "degenerate); expected a solid template for a convex collision hull")
    parts = tuple(p for p, v in zip(parts, volumes, strict=True) if v > 1e-12)
    return ObjectShape(name, parts, scene.object_density * sum(volumes))


def _vec(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(v))


def _geom(parent: ET.Element, g: Geom, name: str, density: float) -> None:
    attrs = dict(name=name, type=g.kind, size=_vec(g.size), density=f"{density:g}", **_contact("humanoid"))
    if g.kind == "capsule":
        attrs["fromto"] = _vec([*g.start, *g.end])
    else:
        attrs["pos"] = _vec(g.centre)
    ET.SubElement(parent, "geom", attrs)


def _contact(kind: str) -> dict[str, str]:
    contype, conaffinity = CONTACT[kind]
    return dict(contype=str(contype), conaffinity=str(conaffinity))


def scene_xml(skeleton: RestSkeleton, shape: ObjectShape, scene: SceneParams, model_name: str = "interact") -> str:
    """The MJCF document (str) of a humanoid of ``skeleton`` and the object ``shape``."""
    root = ET.Element("mujoco", model=model_name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep=f"{scene.timestep:.8g}", gravity="0 -9.81 0",
                  integrator="implicitfast")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", friction=f"{scene.friction:g} 0.005 0.0001", condim="3")
    ET.SubElement(default, "joint", armature=f"{scene.armature:g}", damping="0")
    asset = ET.SubElement(root, "asset")
    for i, part in enumerate(shape.parts):
        ET.SubElement(asset, "mesh", name=f"object_part{i}", vertex=_vec(part))
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 4 0", dir="0 -1 0", directional="true")
    ET.SubElement(world, "geom", name="ground", type="plane", size="0 0 0.05", zaxis="0 1 0",
                  **_contact("ground"))

    geoms = body_geoms(skeleton)
    bodies: dict[int, ET.Element] = {}
    for j, name in enumerate(BODY_JOINTS):
        parent = world if j == 0 else bodies[int(skeleton.parents[j])]
        body = ET.SubElement(parent, "body", name=name, pos=_vec(skeleton.offsets[j]))
        bodies[j] = body
        if j == 0:
            ET.SubElement(body, "freejoint", name="root")
        else:
            for axis, (lo, hi) in zip(AXES, LIMITS[PART[j]], strict=True):
                ET.SubElement(body, "joint", name=f"{name}_{axis}", type="hinge",
                              axis=_vec(np.eye(3)[AXES.index(axis)]), range=_vec(np.radians([lo, hi])))
        _geom(body, geoms[j], f"{name}_geom", scene.body_density)

    obj = ET.SubElement(world, "body", name="object")
    ET.SubElement(obj, "freejoint", name="object_root")
    per_part = shape.mass / len(shape.parts)
    for i, _ in enumerate(shape.parts):
        ET.SubElement(obj, "geom", name=f"object_geom{i}", type="mesh", mesh=f"object_part{i}",
                      mass=f"{per_part:.6g}", **_contact("object"))

    actuators = ET.SubElement(root, "actuator")
    for j in range(1, N_BODY):
        gain = scene.gains[PART[j]]
        for axis in AXES:
            joint = f"{BODY_JOINTS[j]}_{axis}"
            ET.SubElement(actuators, "position", name=joint, joint=joint, kp=f"{gain.kp:g}", kv=f"{gain.kd:g}",
                          inheritrange="1")
    for name in GRIP_BODIES:
        ET.SubElement(actuators, "adhesion", name=f"{name}_adhesion", body=name, gain=f"{scene.adhesion_gain:g}",
                      ctrlrange="0 1")
    sensors = ET.SubElement(root, "sensor")
    for name in SENSORS:
        ET.SubElement(sensors, "framepos", name=f"{name}_pos", objtype="xbody", objname=name)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def compile_scene(xml: str, what: str = "scene") -> mujoco.MjModel:
    """The compiled model of an MJCF document; a compile error is a `SimModelError` naming ``what``."""
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as err:
        raise SimModelError(f"{what}: the MJCF does not compile ({err})") from None


def hinge_addresses(model: mujoco.MjModel) -> np.ndarray:
    """(63,) the qpos address of each hinge actuator's joint: actuators follow the body model's
    joint order (x, y, z per joint), MuJoCo numbers joints depth-first through the body tree."""
    return model.jnt_qposadr[model.actuator_trnid[:N_HINGE_ACTUATORS, 0]].copy()


def free_address(model: mujoco.MjModel, name: str) -> int:
    """qpos address of the free joint ``name`` (root | object_root): position (3), quaternion (4)."""
    return int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])
