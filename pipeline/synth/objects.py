"""SYNTHETIC object library: closed meshes named as the seven sources name their objects.

Every mesh is built from trimesh primitives united with manifold3d, so it is closed
(watertight); it is given y-up, in metres, and CENTRED at its vertex mean, i.e. in the
form the data contract stores templates in. Besides the mesh, each object carries the few
affordances the motion library needs to interact with it (where a hand grips a handle,
the height of a seat or a table top), expressed in the same centred frame.

The shapes are stand-ins of plausible size, not the real scans.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cache

import numpy as np
import trimesh

SOURCES = ("grab", "behave", "intercap", "chairs", "hodome", "omomo", "imhd")

# CHAIRS part names, in the order of the source's seven part slots.
CHAIR_PART_NAMES = ("head", "back", "arm_left", "arm_right", "seat", "base", "footrest")


@dataclass(frozen=True)
class Handle:
    """Where one hand grips the object: a cylinder of ``radius`` around ``axis`` through
    ``point`` (both (3,), centred template frame)."""

    point: np.ndarray
    axis: np.ndarray
    radius: float


@dataclass(frozen=True)
class ObjectSpec:
    """One object of one source.

    kind: how bodies interact with it: box (two hands on opposite sides), vessel (one hand
    around an upright body), sphere (one hand), ball (kicked), tool (one hand on
    ``handle``), seat (sat on: ``seat`` = (top height, rear z, front z) of the usable seat,
    the rear being the front face of the backrest), table (things rest on its top at
    ``top_y``).
    """

    source: str
    name: str
    kind: str
    mesh: trimesh.Trimesh
    handle: Handle | None = None
    seat: tuple[float, float, float] | None = None
    top_y: float | None = None

    @property
    def rest_height(self) -> float:
        """Height of the template origin when the object stands upright on the ground."""
        return float(-self.mesh.vertices[:, 1].min())


# ---------------------------------------------------------------- primitives (build frame:
# ground at y = 0, x to the object's left/right, z front/back; centred only at the end)


def _box(size: tuple[float, float, float], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=size)
    mesh.apply_translation(centre)
    return mesh


def _rod(radius: float, p0: tuple[float, float, float], p1: tuple[float, float, float],
         sections: int = 24) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, segment=np.array([p0, p1], float),
                                     sections=sections)


def _ball(radius: float, centre: tuple[float, float, float], subdivisions: int = 3,
          squash: float = 1.0) -> trimesh.Trimesh:
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    mesh.vertices[:, 1] *= squash
    mesh.apply_translation(centre)
    return mesh


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    if len(parts) == 1:
        return parts[0].copy()
    mesh = trimesh.boolean.union(parts, engine="manifold")
    mesh.merge_vertices()
    return mesh


def _grip(radius: float, p0: tuple[float, float, float], p1: tuple[float, float, float]) -> Handle:
    a, b = np.asarray(p0, float), np.asarray(p1, float)
    return Handle(point=(a + b) / 2, axis=(b - a) / np.linalg.norm(b - a), radius=radius)


# ---------------------------------------------------------------- shapes
# Each builder returns (parts, extras) in the build frame; extras hold the affordances.

Built = tuple[list[trimesh.Trimesh], dict]


def _crate(w: float, h: float, d: float) -> Callable[[], Built]:
    def build() -> Built:
        return [_box((w, h, d), (0, h / 2, 0))], {"kind": "box"}
    return build


def _vessel(radius: float, height: float, neck: float = 0.0, handle: bool = False) -> Callable[[], Built]:
    def build() -> Built:
        parts = [_rod(radius, (0, 0, 0), (0, height, 0), sections=32)]
        if neck:
            parts.append(_rod(radius * 0.4, (0, height - 0.005, 0), (0, height + neck, 0)))
        if handle:  # a squared loop on the -z side, clear of the grasp on the +-x sides
            t = 0.012
            parts += [_box((t, t, 0.035), (0, height * 0.75, -radius - 0.015)),
                      _box((t, t, 0.035), (0, height * 0.25, -radius - 0.015)),
                      _box((t, height * 0.5 + t, t), (0, height * 0.5, -radius - 0.03))]
        return parts, {"kind": "vessel"}
    return build


def _wineglass() -> Built:
    return [_rod(0.035, (0, 0, 0), (0, 0.006, 0)), _rod(0.005, (0, 0.004, 0), (0, 0.09, 0)),
            _rod(0.04, (0, 0.088, 0), (0, 0.18, 0), sections=32)], {"kind": "vessel"}


def _sphere_obj(radius: float, squash: float = 1.0, kind: str = "sphere") -> Callable[[], Built]:
    def build() -> Built:
        return [_ball(radius, (0, radius * squash, 0), subdivisions=3, squash=squash)], {"kind": kind}
    return build


def _toothpaste() -> Built:
    return [_box((0.18, 0.03, 0.045), (0, 0.015, 0)),
            _rod(0.01, (0.09, 0.015, 0), (0.11, 0.015, 0))], {"kind": "box"}


def _binoculars() -> Built:
    parts = [_rod(0.03, (x, 0.03, -0.06), (x, 0.03, 0.06)) for x in (-0.045, 0.045)]
    parts.append(_box((0.09, 0.02, 0.05), (0, 0.03, 0)))
    return parts, {"kind": "box"}


def _table(w: float, d: float, top: float, panels: bool = False) -> Callable[[], Built]:
    def build() -> Built:
        t = 0.04
        parts = [_box((w, t, d), (0, top - t / 2, 0))]
        if panels:
            parts += [_box((0.03, top - t, d * 0.9), (sx * (w / 2 - 0.04), (top - t) / 2, 0))
                      for sx in (-1, 1)]
        else:
            parts += [_box((0.04, top - t, 0.04), (sx * (w / 2 - 0.05), (top - t) / 2, sz * (d / 2 - 0.05)))
                      for sx in (-1, 1) for sz in (-1, 1)]
        return parts, {"kind": "table", "top_y": top}
    return build


def _chair_parts(seat_h: float = 0.45, back_h: float = 0.45, arms: bool = False, head: bool = False,
                 swivel: bool = False, footrest: bool = False, w: float = 0.46,
                 d: float = 0.44) -> dict[str, trimesh.Trimesh]:
    """Parts of a chair facing +z (a person sitting on it looks along +z)."""
    t = 0.04
    parts = {"seat": _box((w, t, d), (0, seat_h - t / 2, 0))}
    if swivel:
        base = [_rod(0.025, (0, 0.06, 0), (0, seat_h - t, 0)), _rod(0.04, (0, 0.02, 0), (0, 0.1, 0))]
        for k in range(5):
            a = 2 * np.pi * k / 5
            base.append(_box((0.05, 0.04, 0.30), (0.15 * np.sin(a), 0.02, 0.15 * np.cos(a))))
            base[-1].apply_transform(trimesh.transformations.rotation_matrix(
                a, (0, 1, 0), point=(0.15 * np.sin(a), 0.02, 0.15 * np.cos(a))))
        parts["base"] = _union(base)
    else:
        parts["base"] = _union([
            _box((0.04, seat_h - t, 0.04), (sx * (w / 2 - 0.03), (seat_h - t) / 2, sz * (d / 2 - 0.03)))
            for sx in (-1, 1) for sz in (-1, 1)])
    if back_h:
        parts["back"] = _box((w, back_h, 0.035), (0, seat_h + back_h / 2, -d / 2 + 0.0175))
    if head:
        parts["head"] = _box((w * 0.6, 0.16, 0.05), (0, seat_h + back_h + 0.08, -d / 2 + 0.02))
    if arms:
        for side, sx in (("arm_left", 1), ("arm_right", -1)):
            parts[side] = _union([
                _box((0.06, 0.03, d * 0.8), (sx * (w / 2 + 0.03), seat_h + 0.22, 0.0)),
                _box((0.04, 0.24, 0.04), (sx * (w / 2 + 0.03), seat_h + 0.11, d * 0.3))])
    if footrest:
        parts["footrest"] = _rod(0.015, (-0.18, 0.2, d / 2 + 0.02), (0.18, 0.2, d / 2 + 0.02))
    return parts


def _chair(**kwargs) -> Callable[[], Built]:
    def build() -> Built:
        parts = _chair_parts(**kwargs)
        d = kwargs.get("d", 0.44)
        rear = -d / 2 + (0.035 if kwargs.get("back_h", 0.45) else 0.0)
        return [parts[p] for p in CHAIR_PART_NAMES if p in parts], {
            "kind": "seat", "seat": (kwargs.get("seat_h", 0.45), rear, d / 2)}
    return build


def _stool(seat_h: float = 0.46, radius: float = 0.17) -> Callable[[], Built]:
    def build() -> Built:
        parts = [_rod(radius, (0, seat_h - 0.04, 0), (0, seat_h, 0), sections=32)]
        for k in range(4):
            a = np.pi / 4 + k * np.pi / 2
            parts.append(_rod(0.018, (0.8 * radius * np.cos(a), 0.0, 0.8 * radius * np.sin(a)),
                              (0.55 * radius * np.cos(a), seat_h - 0.03, 0.55 * radius * np.sin(a))))
        return parts, {"kind": "seat", "seat": (seat_h, -radius, radius)}
    return build


def _suitcase(w: float = 0.42, h: float = 0.62, d: float = 0.24) -> Callable[[], Built]:
    def build() -> Built:
        r, top = 0.012, h + 0.035
        parts = [_box((w, h, d), (0, h / 2, 0)), _rod(r, (-0.07, top, 0), (0.07, top, 0)),
                 _box((0.02, 0.045, 0.02), (-0.07, h + 0.015, 0)),
                 _box((0.02, 0.045, 0.02), (0.07, h + 0.015, 0))]
        return parts, {"kind": "tool", "handle": _grip(r, (-0.07, top, 0), (0.07, top, 0))}
    return build


def _toolbox() -> Built:
    w, h, d, r = 0.42, 0.2, 0.2, 0.012
    top = h + 0.05
    parts = [_box((w, h, d), (0, h / 2, 0)), _rod(r, (-0.09, top, 0), (0.09, top, 0)),
             _box((0.02, 0.06, 0.02), (-0.09, h + 0.025, 0)), _box((0.02, 0.06, 0.02), (0.09, h + 0.025, 0))]
    return parts, {"kind": "tool", "handle": _grip(r, (-0.09, top, 0), (0.09, top, 0))}


def _backpack() -> Built:
    w, h, d, r = 0.30, 0.42, 0.16, 0.01
    top = h + 0.03
    parts = [_box((w, h, d), (0, h / 2, 0)), _ball(0.15, (0, h * 0.55, 0.02), 2, squash=1.3),
             _rod(r, (-0.05, top, -0.03), (0.05, top, -0.03)),
             _box((0.016, 0.04, 0.016), (-0.05, h + 0.01, -0.03)),
             _box((0.016, 0.04, 0.016), (0.05, h + 0.01, -0.03))]
    return parts, {"kind": "tool", "handle": _grip(r, (-0.05, top, -0.03), (0.05, top, -0.03))}


def _racket(length: float = 0.68, head_r: float = 0.13) -> Callable[[], Built]:
    def build() -> Built:
        r, grip = 0.016, 0.2
        head = trimesh.creation.cylinder(radius=head_r, height=0.022, sections=40)
        head.vertices[:, 1] *= 1.3  # oval head in the racket's plane (x-y)
        head.apply_translation((0, length - head_r * 1.3, 0))
        parts = [_rod(r, (0, 0, 0), (0, grip, 0)), _rod(0.01, (0, grip - 0.01, 0), (0, length - 2.4 * head_r, 0)),
                 head]
        return parts, {"kind": "tool", "handle": _grip(r, (0, 0.02, 0), (0, grip - 0.02, 0))}
    return build


def _bat() -> Built:
    radii = (0.016, 0.018, 0.022, 0.027, 0.031, 0.033)
    seg = 0.84 / len(radii)
    parts = [_rod(r, (0, k * seg, 0), (0, (k + 1) * seg + 0.005, 0)) for k, r in enumerate(radii)]
    parts.append(_rod(0.024, (0, -0.01, 0), (0, 0.012, 0)))  # knob
    return parts, {"kind": "tool", "handle": _grip(radii[0], (0, 0.02, 0), (0, seg, 0))}


def _long_tool(length: float, head: tuple[float, float, float], r: float = 0.014,
               grip_at: float = 0.75) -> Callable[[], Built]:
    """A stick along +y with a head box at its lower end (broom, mop, golf club, vacuum)."""
    def build() -> Built:
        hw, hh, hd = head
        parts = [_rod(r, (0, hh * 0.5, 0), (0, length, 0)), _box((hw, hh, hd), (0, hh / 2, 0))]
        g = grip_at * length
        return parts, {"kind": "tool", "handle": _grip(r, (0, g - 0.06, 0), (0, g + 0.06, 0))}
    return build


def _pan() -> Built:
    r = 0.014
    parts = [_rod(0.12, (0, 0, 0), (0, 0.045, 0), sections=40), _rod(r, (0, 0.035, 0.11), (0, 0.05, 0.32))]
    return parts, {"kind": "tool", "handle": _grip(r, (0, 0.04, 0.2), (0, 0.048, 0.3))}


def _dumbbell() -> Built:
    r = 0.016
    parts = [_rod(r, (-0.16, 0, 0), (0.16, 0, 0)), _rod(0.06, (-0.15, 0, 0), (-0.09, 0, 0), sections=32),
             _rod(0.06, (0.09, 0, 0), (0.15, 0, 0), sections=32)]
    for p in parts:
        p.apply_translation((0, 0.06, 0))
    return parts, {"kind": "tool", "handle": _grip(r, (-0.05, 0.06, 0), (0.05, 0.06, 0))}


def _kettlebell() -> Built:
    r, top = 0.016, 0.28
    parts = [_ball(0.1, (0, 0.1, 0), 3), _rod(r, (-0.06, top, 0), (0.06, top, 0)),
             _rod(r, (-0.06, top, 0), (-0.07, 0.15, 0)), _rod(r, (0.06, top, 0), (0.07, 0.15, 0))]
    return parts, {"kind": "tool", "handle": _grip(r, (-0.04, top, 0), (0.04, top, 0))}


def _umbrella() -> Built:
    r = 0.014
    canopy = trimesh.creation.cone(radius=0.06, height=0.55, sections=24)
    canopy.apply_translation((0, 0.3, 0))
    canopy.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (1, 0, 0), point=(0, 0.3, 0)))
    parts = [_rod(0.006, (0, 0.0, 0), (0, 0.95, 0)), canopy, _rod(r, (0, 0.75, 0), (0, 0.95, 0))]
    return parts, {"kind": "tool", "handle": _grip(r, (0, 0.78, 0), (0, 0.92, 0))}


def _skateboard() -> Built:
    parts = [_box((0.2, 0.015, 0.8), (0, 0.07, 0))]
    parts += [_rod(0.027, (-0.1, 0.03, z), (0.1, 0.03, z)) for z in (-0.28, 0.28)]
    return parts, {"kind": "box"}


def _monitor() -> Built:
    parts = [_box((0.24, 0.015, 0.18), (0, 0.0075, 0)), _box((0.05, 0.16, 0.03), (0, 0.09, -0.03)),
             _box((0.56, 0.34, 0.03), (0, 0.32, -0.02))]
    return parts, {"kind": "box"}


def _pole_stand(height: float, base_r: float, top: Callable[[float], list[trimesh.Trimesh]]) -> Callable[[], Built]:
    def build() -> Built:
        r = 0.016
        parts = [_rod(base_r, (0, 0, 0), (0, 0.03, 0), sections=32), _rod(r, (0, 0.02, 0), (0, height, 0))]
        parts += top(height)
        g = 0.6 * height
        return parts, {"kind": "tool", "handle": _grip(r, (0, g - 0.06, 0), (0, g + 0.06, 0))}
    return build


def _lampshade(h: float) -> list[trimesh.Trimesh]:
    return [_rod(0.17, (0, h - 0.02, 0), (0, h + 0.22, 0), sections=32)]


def _hooks(h: float) -> list[trimesh.Trimesh]:
    return [_rod(0.012, (0, h - 0.05, 0), (0.22 * np.cos(a), h + 0.05, 0.22 * np.sin(a)))
            for a in (0.0, 2.1, 4.2)]


def _tripod() -> Built:
    h, r = 1.3, 0.016
    parts = [_box((0.1, 0.08, 0.1), (0, h, 0)), _rod(r, (0, h * 0.55, 0), (0, h, 0))]
    for a in (0.0, 2.1, 4.2):
        parts.append(_rod(0.012, (0, h * 0.58, 0), (0.35 * np.cos(a), 0.012, 0.35 * np.sin(a))))
    return parts, {"kind": "tool", "handle": _grip(r, (0, h * 0.72, 0), (0, h * 0.84, 0))}


def _trash(radius: float, height: float) -> Callable[[], Built]:
    def build() -> Built:
        return [_rod(radius, (0, 0, 0), (0, height, 0), sections=32)], {"kind": "box"}
    return build


# ---------------------------------------------------------------- the per-source library
# name -> builder; names as each source names its objects (InterCap by numeric id).

_CHAIRS_CHAIRS = {
    "17": {"seat_h": 0.46, "back_h": 0.5, "arms": True, "head": True, "swivel": True, "w": 0.52},
    "24": {"seat_h": 0.44, "back_h": 0.42, "arms": True, "w": 0.54},
    "46": {"seat_h": 0.45, "back_h": 0.0, "footrest": True, "w": 0.38, "d": 0.38},
}

_LIBRARY: dict[str, dict[str, Callable[[], Built]]] = {
    "grab": {
        "mug": _vessel(0.04, 0.1, handle=True), "cubesmall": _crate(0.05, 0.05, 0.05),
        "cubemedium": _crate(0.07, 0.07, 0.07), "apple": _sphere_obj(0.04, squash=0.9),
        "wineglass": _wineglass, "toothpaste": _toothpaste, "binoculars": _binoculars,
        "cylindermedium": _vessel(0.03, 0.12), "waterbottle": _vessel(0.035, 0.18, neck=0.04),
        "table": _table(1.0, 0.7, 0.76),
    },
    "behave": {
        "backpack": _backpack, "boxlarge": _crate(0.48, 0.42, 0.36), "boxmedium": _crate(0.40, 0.30, 0.30),
        "boxsmall": _crate(0.30, 0.24, 0.24), "chairwood": _chair(seat_h=0.45, back_h=0.45),
        "stool": _stool(), "tablesmall": _table(0.6, 0.5, 0.5), "yogaball": _sphere_obj(0.3, kind="ball"),
        "basketball": _sphere_obj(0.12, kind="ball"), "suitcase": _suitcase(), "trashbin": _trash(0.15, 0.36),
    },
    "intercap": {
        "01": _suitcase(0.40, 0.58, 0.22), "02": _skateboard, "03": _sphere_obj(0.11, kind="ball"),
        "04": _umbrella, "05": _racket(0.66, 0.12), "06": _toolbox, "07": _chair(seat_h=0.46, back_h=0.42),
        "08": _vessel(0.035, 0.2, neck=0.05), "09": _vessel(0.042, 0.11), "10": _stool(0.45, 0.16),
    },
    "chairs": {name: _chair(**kw) for name, kw in _CHAIRS_CHAIRS.items()},
    "hodome": {
        "baseball": _bat, "chair": _chair(seat_h=0.46, back_h=0.46), "desk": _table(1.2, 0.6, 0.74, panels=True),
        "suitcase": _suitcase(0.44, 0.66, 0.26), "dumbbell": _dumbbell, "box": _crate(0.42, 0.32, 0.32),
    },
    "omomo": {
        "largetable": _table(1.2, 0.7, 0.74), "smallbox": _crate(0.34, 0.28, 0.28),
        "largebox": _crate(0.52, 0.44, 0.40), "woodchair": _chair(seat_h=0.45, back_h=0.45),
        "plasticbox": _crate(0.50, 0.30, 0.36), "trashcan": _trash(0.18, 0.46), "monitor": _monitor,
        "floorlamp": _pole_stand(1.5, 0.16, _lampshade), "clothesstand": _pole_stand(1.65, 0.2, _hooks),
        "tripod": _tripod, "whitechair": _chair(seat_h=0.44, back_h=0.42, w=0.44),
        "suitcase": _suitcase(), "mop": _long_tool(1.25, (0.38, 0.03, 0.12)),
        "vacuum": _long_tool(1.05, (0.26, 0.09, 0.3), grip_at=0.85),
    },
    "imhd": {
        "baseball": _bat, "broom": _long_tool(1.2, (0.3, 0.08, 0.05)), "chair": _chair(seat_h=0.45, back_h=0.44),
        "dumbbell": _dumbbell, "golf": _long_tool(1.0, (0.1, 0.03, 0.04), r=0.013, grip_at=0.88),
        "kettlebell": _kettlebell, "pan": _pan, "skateboard": _skateboard, "suitcase": _suitcase(),
        "tennis": _racket(),
    },
}


def _check(source: str, name: str | None = None) -> None:
    if source not in _LIBRARY:
        raise KeyError(f"unknown source {source!r}: expected one of {sorted(_LIBRARY)}")
    if name is not None and name not in _LIBRARY[source]:
        raise KeyError(f"source {source!r} has no object {name!r}: expected one of {sorted(_LIBRARY[source])}")


def object_names(source: str) -> list[str]:
    """Names of the objects of ``source`` in this library, sorted."""
    _check(source)
    return sorted(_LIBRARY[source])


@cache
def _built(source: str, name: str) -> ObjectSpec:
    _check(source, name)
    parts, extras = _LIBRARY[source][name]()
    mesh = _union(parts)
    if not mesh.is_watertight:
        raise RuntimeError(f"object {source}/{name}: united mesh is not watertight")
    centre = mesh.vertices.mean(axis=0)
    mesh.apply_translation(-centre)
    handle = extras.get("handle")
    if handle is not None:
        handle = Handle(point=handle.point - centre, axis=handle.axis, radius=handle.radius)
    seat = extras.get("seat")
    if seat is not None:
        seat = (float(seat[0] - centre[1]), float(seat[1] - centre[2]), float(seat[2] - centre[2]))
    top_y = extras.get("top_y")
    return ObjectSpec(source=source, name=name, kind=extras["kind"], mesh=mesh, handle=handle, seat=seat,
                      top_y=None if top_y is None else float(top_y - centre[1]))


def object_spec(source: str, name: str) -> ObjectSpec:
    """The object with its affordances; its mesh is a fresh copy (safe to transform)."""
    spec = _built(source, name)
    return replace(spec, mesh=spec.mesh.copy())


def object_mesh(source: str, name: str) -> trimesh.Trimesh:
    """Closed, centred (vertex mean at the origin), y-up template of ``source``'s ``name``."""
    return _built(source, name).mesh.copy()


def chair_parts(name: str) -> dict[str, trimesh.Trimesh]:
    """The CHAIRS parts of chair ``name`` (keys among ``CHAIR_PART_NAMES``; absent parts are
    missing), each closed, in the frame of ``object_mesh('chairs', name)``: their union is
    that mesh."""
    _check("chairs", name)
    parts = _chair_parts(**_CHAIRS_CHAIRS[name])
    whole = _union([parts[p] for p in CHAIR_PART_NAMES if p in parts])
    centre = whole.vertices.mean(axis=0)
    out = {}
    for part in CHAIR_PART_NAMES:
        if part in parts:
            mesh = parts[part].copy()
            mesh.apply_translation(-centre)
            out[part] = mesh
    return out
