"""The kinds of SYNTHETIC interaction: each builds a motion plan from a body rig, an object
and timing/placement parameters.

Kinds: carry (two hands, walking), lift (two hands, in place), push, carry_handle (one
hand on a handle, walking), sit, kick, swing, exercise, and the GRAB-like table-top ones
(drink, tabletop_lift, tabletop_pass). Geometry is laid out in the root frame of the place
where the interaction happens (y up, heading +z, the body's left +x) and placed in the
world by the root's path. Objects are put where the posed hands (or feet, or seat) meet
them, so that contact holds by construction.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import replace

import numpy as np

from pipeline.synth.motion_clearance import CHECK_FPS, MAX_BODY_DEPTH_M, body_depth
from pipeline.synth.motion_grips import back_point, fit_grip, handle_grip, side_grip, side_point
from pipeline.synth.motion_plan import (
    Carry,
    Director,
    Grip,
    ObjectMotion,
    Plan,
    Posture,
    Roll,
    arm_ik,
    bent,
    body_pose,
    evaluate,
    pitch,
    stance_offsets,
    standing,
    standing_height,
    static_pose,
    to_world,
)
from pipeline.synth.motion_rig import (
    SIDES,
    J,
    Rig,
    axis_rotation,
    forward_kinematics,
    hand_rotation,
    mat_to_rotvec,
    posed_vertices,
    yaw_rotation,
)
from pipeline.synth.motion_tracks import FootSwing
from pipeline.synth.objects import ObjectSpec, object_spec

SEAT_CLEARANCE = 0.01  # between the back and the backrest (m)
TURN_SHORT = 0.2  # the turn before sitting starts this far in front of the sitting spot (m)
SEAT_JOINTS = [J[j] for j in ("pelvis", "left_hip", "right_hip", "spine1")]  # what sits on a seat
SIT_BACK = (-0.46, -0.42, -0.38, -0.34, -0.30, -0.26, -0.22)  # pelvis behind the feet when seated, tried in turn (m)
CLEARANCE_STEP_M = 0.04  # a roomier placement (`build`) moves the object this much farther
CLEARANCE_STEPS = 8  # ... tried this many times
REACH = 0.95  # fraction of the full arm length a target may ask for
FOLDED = 0.3  # ... and the least (the elbow bent to about 145 degrees)


class Phases:
    """A clip's phases, (name, seconds) in time order, taken one by one by a builder; the
    clip's duration is their sum, so a builder must take every phase, in order."""

    def __init__(self, phases: tuple[tuple[str, float], ...]):
        self._queue = list(phases)

    def take(self, name: str) -> float:
        if not self._queue or self._queue[0][0] != name:
            got = self._queue[0][0] if self._queue else "nothing"
            raise ValueError(f"clip phases: expected {name!r} next, found {got!r}")
        return float(self._queue.pop(0)[1])

    def has(self, name: str) -> bool:
        return bool(self._queue) and self._queue[0][0] == name

    def done(self) -> None:
        if self._queue:
            raise ValueError(f"clip phases left over: {self._queue}")


# ---------------------------------------------------------------- geometry helpers


def _yaw(psi: float) -> np.ndarray:
    return yaw_rotation(np.array([psi]))[0]


_UPPER: dict[tuple[int, int], tuple[Rig, Posture, np.ndarray, np.ndarray]] = {}


def _upper_body(rig: Rig, posture: Posture) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (22,3,3) and positions (22,3) of the body joints of ``posture`` at the
    root frame origin (legs unposed: they move nothing above the pelvis)."""
    key = (id(rig), id(posture))
    hit = _UPPER.get(key)
    if hit is not None and hit[0] is rig and hit[1] is posture:  # reach searches ask again and again
        return hit[2], hit[3]
    pelvis = posture.offset + np.array([0.0, standing_height(rig), 0.0])
    rots, pos = forward_kinematics(rig, posture.rots[None], (pelvis - rig.joints[0])[None])
    if len(_UPPER) > 256:
        _UPPER.clear()
    _UPPER[key] = (rig, posture, rots[0], pos[0])
    return rots[0], pos[0]


def _arm_length(rig: Rig, side: str) -> float:
    sh, el, wr = (J[f"{side}_{p}"] for p in ("shoulder", "elbow", "wrist"))
    return float(np.linalg.norm(rig.offset(el, sh)) + np.linalg.norm(rig.offset(wr, el)))


def _reachable(rig: Rig, posture: Posture, targets: list[tuple[str, np.ndarray, np.ndarray]],
               ref: str = "palm") -> bool:
    """Whether each (side, target (3,) of the ``ref`` point, hand rotation (3,3)) lies within reach."""
    return all(r == 0 for r in _reach_excess(rig, posture, targets, ref))


def _reach_excess(rig: Rig, posture: Posture, targets: list[tuple[str, np.ndarray, np.ndarray]],
                  ref: str = "palm") -> list[int]:
    """Per target: +1 beyond reach, -1 closer than the folded arm allows, 0 reachable."""
    _, pos = _upper_body(rig, posture)
    out = []
    for side, palm, hand_rot in targets:
        wrist = palm - hand_rot @ rig.grip_point(side, ref)
        d = np.linalg.norm(wrist - pos[J[f"{side}_shoulder"]])
        length = _arm_length(rig, side)
        out.append(1 if d > REACH * length else -1 if d < FOLDED * length else 0)
    return out


def _choose(candidates: Iterable, feasible: Callable[[object], bool], what: str):
    """The first of ``candidates`` (taken lazily) that is ``feasible``."""
    tried = 0
    for c in candidates:
        tried += 1
        if feasible(c):
            return c
    raise RuntimeError(f"no reachable {what} among {tried} candidates")


def _set_arm(rig: Rig, posture: Posture, side: str, palm: np.ndarray, hand_rot: np.ndarray,
             ref: str = "palm") -> Posture:
    """``posture`` with the ``side`` arm solved by IK to put the hand's ``ref`` point at
    ``palm`` (root frame) with rotation ``hand_rot``."""
    rots, pos = _upper_body(rig, posture)
    ik = arm_ik(rig, side, rots[None], pos[None], np.zeros(1), palm[None], hand_rot[None], ref)[0]
    arm = posture.arm(side)
    arm[1:] = ik
    return posture.with_arm(side, arm)


def _toe_z(rig: Rig) -> float:
    """How far the toes reach ahead of the pelvis at rest."""
    ids = np.r_[rig.foot_vertices["left"], rig.foot_vertices["right"]]
    return float(rig.vertices[ids, 2].max() - rig.joints[0, 2])


def _world(director: Director, rot_local: np.ndarray, pos_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return _yaw(director.psi) @ rot_local, director.root_local_to_world(pos_local)


def lean(posture: Posture, s: float) -> Posture:
    """``posture`` leaning over a table by ``s`` (0 upright, 1 strongly bent at hips and spine)."""
    out = replace(posture, offset=posture.offset + np.array([0.0, -0.08 * s, -0.08 * s]))
    out = out.with_joint("pelvis", pitch(0.6 * s))
    for j in ("spine1", "spine2", "spine3"):
        out = out.with_joint(j, pitch(0.15 * s))
    return out.with_joint("neck", pitch(-0.2 * s))


def _open(posture: Posture, sides=SIDES, curl: float = 0.3) -> Posture:
    """``posture`` with relaxed hands."""
    for side in sides:
        posture = posture.with_curl(side, curl)
    return posture


def _reaching(posture: Posture, curl: dict[str, tuple[float, float]]) -> Posture:
    """``posture`` with the hands half open before closing to ``curl``."""
    for side, (fingers, thumb) in curl.items():
        posture = posture.with_curl(side, 0.5 * fingers, min(thumb, 0.5 * thumb))
    return posture


# ---------------------------------------------------------------- two-handed boxes


def _box_grips(rig: Rig, obj: ObjectSpec, pos: np.ndarray, posture: Posture,
               clearance: int = 0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Palm point and hand rotation (object frame) of both hands on the +-x sides of a box
    standing level at ``pos`` (root frame, yaw 0), fingers continuing each arm's line. Each
    ``clearance`` step grips nearer the near face: on a box wider than the shoulders the
    forearm, on the arm's line, runs inside the box's side behind the palm."""
    v = obj.mesh.vertices
    y = v[:, 1].min() + 0.7 * (v[:, 1].max() - v[:, 1].min())
    depth = max(0.35 - 0.08 * clearance, 0.03)  # the near half, as people hold boxes
    z = v[:, 2].min() + depth * (v[:, 2].max() - v[:, 2].min())
    _, joints = _upper_body(rig, posture)
    grips = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        point = side_point(obj.mesh, sign, y, z)
        normal = np.array([-sign, 0.0, 0.0])
        along = point + pos - joints[J[f"{side}_shoulder"]]
        along = along - (along @ normal) * normal
        grips[side] = (point, hand_rotation(side, along, normal))
    return grips


def _grip_targets(grips: dict, pos: np.ndarray, rot: np.ndarray | None = None) -> list:
    """Reach targets (side, palm (3,), hand rotation (3,3)) of ``grips`` on an object at pos."""
    rot = np.eye(3) if rot is None else rot
    return [(side, rot @ p + pos, rot @ r) for side, (p, r) in grips.items()]


def _closed(posture: Posture, curl: dict[str, tuple[float, float]]) -> Posture:
    for side, (c, thumb) in curl.items():
        posture = posture.with_curl(side, c, thumb)
    return posture


def _box_pickup(rig: Rig, obj: ObjectSpec, base: Posture, clearance: int = 0):
    """Where a box rests in front of the feet and the crouch that reaches its sides:
    (rest position (3,) root frame, crouched posture with both arms on the box, grips, curls).
    Each ``clearance`` step puts the box CLEARANCE_STEP_M farther from the toes (room for
    the knees)."""
    v = obj.mesh.vertices
    pos = np.array([0.0, obj.rest_height, _toe_z(rig) + 0.06 + CLEARANCE_STEP_M * clearance - v[:, 2].min()])

    def feasible(s):
        p = bent(base, s)
        return _reachable(rig, p, _grip_targets(_box_grips(rig, obj, pos, p, clearance), pos))

    s = _choose(list(np.linspace(0.0, 1.3, 27)), feasible, f"crouch for {obj.name}")
    crouch = bent(base, s)
    grips, curl = _fitted(rig, obj, _box_grips(rig, obj, pos, crouch, clearance))
    for side, (point, rot) in grips.items():
        crouch = _set_arm(rig, crouch, side, point + pos, rot)
    return pos, crouch, grips, curl


def _fitted(rig: Rig, obj: ObjectSpec, grips: dict, ref: str = "palm") -> tuple[dict, dict]:
    """``grips`` (side -> (point, rot)) fitted to the object by `fit_grip`, and their curls."""
    fitted, curl = {}, {}
    for side, (point, rot) in grips.items():
        point, curl[side] = fit_grip(rig, side, point, rot, obj.mesh, ref)
        fitted[side] = (point, rot)
    return fitted, curl


def _held_in_front(rig: Rig, obj: ObjectSpec, grips: dict, base: Posture, clearance: int = 0) -> np.ndarray:
    """Root-frame position of a box held level in front of an upright body, its near face
    clear of the belly; each ``clearance`` step holds it CLEARANCE_STEP_M farther forward
    (room for the forearms along its sides)."""
    v = obj.mesh.vertices
    z = 0.2 + CLEARANCE_STEP_M * clearance - v[:, 2].min()
    h0 = standing_height(rig)
    cands = [np.array([0.0, h0 + dy, z + dz]) for dy in np.linspace(-0.25, 0.35, 25) for dz in (0.0, 0.04, 0.08)]
    return _choose(cands, lambda p: _reachable(rig, base, _grip_targets(grips, p)), f"carry height for {obj.name}")


def _within_reach(rig: Rig, posture: Posture, grips: dict, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """``pos`` (root frame) of an object held by ``grips`` at rotation ``rot``, pulled
    towards the shoulders in 1 cm steps until every grip is within reach."""
    _, joints = _upper_body(rig, posture)
    shoulders = np.mean([joints[J[f"{side}_shoulder"]] for side in grips], axis=0)
    for _ in range(100):
        excess = _reach_excess(rig, posture, _grip_targets(grips, pos, rot))
        if not any(excess):
            return pos
        pos = pos + 0.01 * max(excess, key=abs) * (shoulders - pos) / np.linalg.norm(shoulders - pos)
    raise RuntimeError("held object cannot be brought within reach")


def _grips(grips: dict, t_in: float, t_on: float, t_off: float, t_out: float) -> list[Grip]:
    return [Grip(side, point, rot, t_in, t_on, t_off, t_out) for side, (point, rot) in grips.items()]


def _pick_up(d: Director, ph: Phases, reach: Posture, closed: Posture, upright: Posture,
             rest_local: np.ndarray, held_local: np.ndarray, obj_rot: np.ndarray):
    """Crouch to the object, close the hands, stand up with it: (t_in, t_on, carry keys)."""
    crouch = ph.take("crouch")
    t_in = d.t + 0.35 * crouch
    t_on = d.to(crouch, reach)
    d.to(ph.take("grip"), closed)
    keys = [(t_on, obj_rot, rest_local), (d.t, obj_rot, rest_local)]
    d.to(ph.take("lift"), upright)
    keys.append((d.t, obj_rot, held_local))
    return t_in, t_on, keys


def _put_down(d: Director, ph: Phases, reach: Posture, closed: Posture, stand: Posture, keys: list,
              rest_local: np.ndarray, held_local: np.ndarray, obj_rot: np.ndarray):
    """Crouch with the object, set it down, let go and stand up: (t_off, t_out)."""
    keys.append((d.t, obj_rot, held_local))
    d.to(ph.take("putdown"), closed)
    keys.append((d.t, obj_rot, rest_local))
    t_off = d.to(ph.take("grip"), reach)
    t_out = d.to(ph.take("release"), _open(stand, curl=0.3))
    return t_off, t_out


def _carry(keys: list) -> Carry:
    return Carry(times=np.array([k[0] for k in keys]), rots=np.stack([k[1] for k in keys]),
                 pos=np.stack([k[2] for k in keys]))


def _begin(rig: Rig, ph: Phases, p: dict, posture: Posture) -> Director:
    """A director at the clip's start placement (p: x, z, psi) holding ``posture`` for the
    'stand' phase, then walking the 'approach' phase if there is one."""
    d = Director(rig, np.array([p.get("x", 0.0), p.get("z", 0.0)]), p.get("psi", 0.0), posture)
    d.hold(ph.take("stand"))
    if ph.has("approach"):
        d.walk(p["approach_dist"], ph.take("approach"))
    return d


def _walk_or_turn(d: Director, ph: Phases, p: dict, arms_free: bool) -> None:
    if ph.has("walk"):
        d.walk(p["walk_dist"], ph.take("walk"), arms_free=arms_free)
    if ph.has("turn"):
        d.turn(p["turn"], ph.take("turn"))


def build_carry(rig: Rig, obj: ObjectSpec, ph: Phases, p: dict) -> Plan:
    """(Walk to) a box, lift it with both hands, (carry it and) put it down."""
    stand = standing(rig)
    d = _begin(rig, ph, p, stand)
    rest_local, crouch, grips, curl = _box_pickup(rig, obj, stand, p.get("clearance", 0))
    rest = _world(d, np.eye(3), rest_local)
    held_local = _held_in_front(rig, obj, grips, stand, p.get("clearance", 0))
    reach = _reaching(crouch, curl)
    closed = _closed(reach, curl)
    upright = replace(_closed(stand, curl), swing=0.0)
    for s in SIDES:
        upright = upright.with_arm(s, closed.arm(s))
    t_in, t_on, keys = _pick_up(d, ph, reach, closed, upright, rest_local, held_local, np.eye(3))
    d.hold(ph.take("settle"))
    _walk_or_turn(d, ph, p, arms_free=False)
    d.hold(ph.take("settle"))
    t_off, t_out = _put_down(d, ph, reach, closed, stand, keys, rest_local, held_local, np.eye(3))
    d.hold(ph.take("end"))
    ph.done()
    return d.plan(ObjectMotion(rest=rest, carries=[_carry(keys)]), _grips(grips, t_in, t_on, t_off, t_out))


def build_push(rig: Rig, obj: ObjectSpec, ph: Phases, p: dict) -> Plan:
    """Put both hands on the back of an object standing on the ground and push it forward."""
    stand = standing(rig)
    d = _begin(rig, ph, p, stand)
    v = obj.mesh.vertices
    top, width = v[:, 1].max(), v[:, 0].max() - v[:, 0].min()
    y = top - 0.12 * (top - v[:, 1].min())
    grips = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        point, outward = back_point(obj.mesh, sign * min(0.16, 0.3 * width), y)
        grips[side] = (point, hand_rotation(side, np.array([0.0, 1.0, 0.2]), -outward))
    grips, curl = _fitted(rig, obj, grips)

    def rest_at(gap):
        return np.array([0.0, obj.rest_height, gap - v[:, 2].min()])

    cands = sorted(((gap, s) for gap in (0.45, 0.4, 0.5, 0.35, 0.55) for s in np.linspace(0.0, 1.2, 25)),
                   key=lambda c: c[1])
    gap, s = _choose(cands, lambda c: _reachable(rig, bent(stand, c[1]), _grip_targets(grips, rest_at(c[0]))),
                     f"push posture for {obj.name}")
    rest_local = rest_at(gap)
    posture = replace(bent(stand, s), swing=0.0)
    for side, (point, rot) in grips.items():
        posture = _set_arm(rig, posture, side, point + rest_local, rot)
    rest = _world(d, np.eye(3), rest_local)
    reach = _reaching(posture, curl)
    dur = ph.take("reach")
    t_in = d.t + 0.35 * dur
    t_on = d.to(dur, reach)
    d.to(ph.take("grip"), _closed(reach, curl))
    d.walk(p["walk_dist"], ph.take("walk"), arms_free=False)
    d.hold(ph.take("settle"))
    t_off = d.to(ph.take("grip"), reach)
    t_out = d.to(ph.take("release"), _open(stand, curl=0.3))
    d.hold(ph.take("end"))
    ph.done()
    carry = Carry(times=np.array([t_on, t_off]), rots=np.stack([np.eye(3)] * 2), pos=np.stack([rest_local] * 2))
    return d.plan(ObjectMotion(rest=rest, carries=[carry]), _grips(grips, t_in, t_on, t_off, t_out))


# ---------------------------------------------------------------- one hand on a handle


def build_carry_handle(rig: Rig, obj: ObjectSpec, ph: Phases, p: dict) -> Plan:
    """Pick an object up by its handle with the right hand, walk with it, put it down."""
    stand = standing(rig)
    d = _begin(rig, ph, p, stand)
    # the handle runs along the walking direction, beside the right thigh
    obj_rot = _yaw(-np.pi / 2) if abs(obj.handle.axis[0]) > 0.5 else np.eye(3)
    point, hand_rot_obj = handle_grip("right", obj, obj_rot.T @ np.array([1.0, 0.0, 0.0]),
                                       obj_rot.T @ np.array([0.0, 0.0, 1.0]))
    point, curl_right = fit_grip(rig, "right", point, hand_rot_obj, obj.mesh, "hook")
    _, joints = _upper_body(rig, stand)
    handle_w = obj_rot @ obj.handle.point
    v = obj.mesh.vertices @ obj_rot.T
    # the object's inner side clears the thigh (x of the hip joint minus a thigh's girth)
    x_inner = joints[J["right_hip"], 0] - 0.13
    x_hand = min(joints[J["right_shoulder"], 0] - 0.1, x_inner - (v[:, 0].max() - handle_w[0]))

    def place(lift):
        pos = np.array([x_hand - handle_w[0], obj.rest_height + lift, 0.05 - handle_w[2]])
        return [("right", obj_rot @ point + pos, obj_rot @ hand_rot_obj)], pos

    s = _choose(list(np.linspace(0.0, 1.3, 27)), lambda s: _reachable(rig, bent(stand, s), place(0.0)[0], "hook"),
                f"crouch for {obj.name}")
    rest_local = place(0.0)[1]
    lift = _choose(list(np.linspace(0.05, 0.5, 19)), lambda h: _reachable(rig, stand, place(h)[0], "hook"),
                   f"carry height for {obj.name}")
    held_local = place(lift)[1]
    crouch = _set_arm(rig, bent(stand, s), "right", obj_rot @ point + rest_local, obj_rot @ hand_rot_obj, "hook")
    curl = {"right": curl_right}
    rest = _world(d, obj_rot, rest_local)
    reach = _closed(crouch, curl)  # a hook grip comes in already bent
    closed = _closed(reach, curl)
    upright = replace(_closed(stand, curl).with_arm("right", closed.arm("right")), swing=0.0)
    t_in, t_on, keys = _pick_up(d, ph, reach, closed, upright, rest_local, held_local, obj_rot)
    d.hold(ph.take("settle"))
    _walk_or_turn(d, ph, p, arms_free=False)
    d.hold(ph.take("settle"))
    t_off, t_out = _put_down(d, ph, reach, closed, stand, keys, rest_local, held_local, obj_rot)
    d.hold(ph.take("end"))
    ph.done()
    grips = [Grip("right", point, hand_rot_obj, t_in, t_on, t_off, t_out, ref="hook")]
    return d.plan(ObjectMotion(rest=rest, carries=[_carry(keys)]), grips)


# ---------------------------------------------------------------- sitting


def _vertices(rig: Rig, local: np.ndarray, transl: np.ndarray) -> np.ndarray:
    """Posed vertices (T,V,3) of local rotations (T,J,3,3) and translation (T,3)."""
    return posed_vertices(rig, mat_to_rotvec(local), transl)


def _hands_on_thighs(rig: Rig, posture: Posture) -> Posture:
    _, pos = _upper_body(rig, posture)
    for side in SIDES:
        hip, knee = pos[J[f"{side}_hip"]], pos[J[f"{side}_knee"]]
        palm = hip + 0.65 * (knee - hip) + np.array([0.0, 0.085, 0.0])
        rot = hand_rotation(side, np.array([0.0, -0.2, 1.0]), np.array([0.0, -1.0, 0.0]))
        posture = _set_arm(rig, posture, side, palm, rot)
    return posture


def _leaning_back(sit: Posture) -> Posture:
    return sit.with_joint("spine1", pitch(-0.06)).with_joint("spine2", pitch(-0.06)).with_joint("neck", pitch(-0.15))


def _seat_gaps(rig: Rig, posture: Posture, heights: np.ndarray, chair: ObjectSpec,
               chair_pos: np.ndarray) -> np.ndarray:
    """For ``posture`` with its pelvis offset at each of ``heights`` (H,): the lowest point of
    the buttocks and thighs over the usable seat (chair at ``chair_pos``, root frame) minus
    the seat's top height -> (H,)."""
    n = heights.shape[0]
    offsets = np.tile(posture.offset, (n, 1))
    offsets[:, 1] = heights
    feet = {side: np.tile([ox, 0.0, oz, 0.0], (n, 1)) for side, (ox, oz) in stance_offsets(rig).items()}
    local, transl = body_pose(rig, np.zeros((n, 2)), np.zeros(n), np.tile(posture.rots, (n, 1, 1, 1)), offsets,
                              feet, np.tile(posture.curl, (n, 1, 1)))
    verts = posed_vertices(rig, mat_to_rotvec(local), transl)
    seat_y, rear, front = chair.seat
    v = chair.mesh.vertices
    half = 0.5 * (v[:, 0].max() - v[:, 0].min())
    sitting_on = np.isin(rig.model.lbs_weights.numpy().argmax(axis=1), SEAT_JOINTS)
    rel = verts[:, sitting_on] - chair_pos
    over = (np.abs(rel[..., 0]) < half) & (rel[..., 2] > rear) & (rel[..., 2] < front)
    return np.where(over, rel[..., 1], np.inf).min(axis=1) - seat_y


def _seated(rig: Rig, obj: ObjectSpec, stand: Posture, back: float) -> tuple[Posture, np.ndarray, Posture] | None:
    """Sitting with the pelvis ``back`` (negative) behind the feet: (the seated posture, the
    chair's position under it (root frame), the half-way posture of sitting down), or None.

    The chair goes with its backrest just behind the back (leaning back included), a stool
    with its rim just behind the buttocks; the pelvis goes as low as it can without the buttocks or thighs sinking into the seat. Where
    no height avoids that (the thighs slope down into the seat's front edge, for short legs
    on a high seat), the seat moves back under the thighs, as long as it stays under the
    buttocks.
    """
    seat_y, rear, front = obj.seat
    guess = obj.rest_height + seat_y + 0.1 - standing_height(rig)
    base = replace(stand, offset=np.array([0.0, guess, back]))
    base = base.with_joint("pelvis", pitch(-0.1)).with_joint("spine1", pitch(0.08)).with_joint("spine2", pitch(0.06))
    first = _hands_on_thighs(rig, base)
    upper = rig.vertices[:, 1] > rig.joints[0, 1] - 0.2  # trunk, arms, head at rest
    poses = [_vertices(rig, *static_pose(rig, q))[0] for q in (first, _leaning_back(first))]
    butt_z = poses[0][np.isin(rig.model.lbs_weights.numpy().argmax(axis=1), SEAT_JOINTS), 2].min()
    backrest = obj.mesh.vertices[:, 1].max() > seat_y + 0.1
    rear_z = min(v[upper, 2].min() for v in poses) if backrest else butt_z  # what the seat's rear goes behind
    chair_pos = np.array([0.0, obj.rest_height, rear_z - SEAT_CLEARANCE - rear])
    while chair_pos[2] + front > butt_z + 0.2:
        heights = np.linspace(guess - 0.2, guess + 0.2, 41)
        gaps = _seat_gaps(rig, base, heights, obj, chair_pos)
        ok = np.flatnonzero(gaps >= 0)
        if ok.size:
            lo = heights[max(ok[0] - 1, 0)]
            fine = np.linspace(lo, heights[ok[0]], 21)
            height = fine[np.flatnonzero(_seat_gaps(rig, base, fine, obj, chair_pos) >= 0)[0]]
            sit = _hands_on_thighs(rig, replace(base, offset=np.array([0.0, height, back])))
            lower = replace(stand, offset=np.array([0.0, 0.6 * height, 0.45 * back]))
            lower = lower.with_joint("pelvis", pitch(0.55)).with_joint("spine1", pitch(0.15)).with_joint(
                "spine2", pitch(0.1))
            return sit, chair_pos, lower
        chair_pos = chair_pos - np.array([0.0, 0.0, 0.02])
    return None


def _feet_reached(rig: Rig, posture: Posture, tol: float = 1e-4) -> bool:
    """Whether the legs of ``posture`` reach the feet at their stance (not stretched short)."""
    local, transl = static_pose(rig, posture)
    _, pos = forward_kinematics(rig, local[:, :22], transl)
    ankle_height = rig.joints[J["left_ankle"], 1] - rig.floor
    for side, (ox, oz) in stance_offsets(rig).items():
        if np.linalg.norm(pos[0, J[f"{side}_ankle"]] - np.array([ox, ankle_height, oz])) > tol:
            return False
    return True


def build_sit(rig: Rig, obj: ObjectSpec, ph: Phases, p: dict) -> Plan:
    """Walk to a seat, turn round, sit down on it, sit (lean back), and stand up again."""
    stand = standing(rig)
    def feasible(c):
        return c is not None and _feet_reached(rig, c[0]) and _feet_reached(rig, c[2])

    sit, chair_pos, lower = _choose((_seated(rig, obj, stand, dz) for dz in SIT_BACK), feasible,
                                    f"sitting posture on {obj.name}")
    psi_sit = p.get("psi", 0.0)
    spot = np.array([p.get("x", 0.0), p.get("z", 0.0)])
    dist = p["approach_dist"]
    # walk up to short of the sitting spot facing the seat, then turn round, stepping back
    # onto the spot, so that the seat is behind
    facing = np.array([np.sin(psi_sit), np.cos(psi_sit)])
    start = spot + (dist + TURN_SHORT) * facing
    d = Director(rig, start, psi_sit + np.pi, stand)
    d.hold(ph.take("stand"))
    d.walk(dist, ph.take("approach"))
    d.turn(np.pi, ph.take("turn"), to=spot)
    d.hold(ph.take("settle"))
    dur = ph.take("sitdown")
    d.to(0.55 * dur, lower)
    t_seated = d.to(0.45 * dur, sit)
    d.hold(ph.take("sitting"))
    if ph.has("lean"):
        dur = ph.take("lean")
        d.to(dur / 2, _leaning_back(sit))
        d.to(dur / 2, sit)
    t_rise = d.t
    if ph.has("standup"):
        dur = ph.take("standup")
        d.to(0.45 * dur, lower)
        d.to(0.55 * dur, stand)
    d.hold(ph.take("end"))
    ph.done()
    rest = (_yaw(psi_sit), to_world(spot[None], np.array([psi_sit]), chair_pos[None])[0])
    return d.plan(ObjectMotion(rest=rest), [], seat=(t_seated, t_rise))


# ---------------------------------------------------------------- kicking


def build_kick(rig: Rig, obj: ObjectSpec, ph: Phases, p: dict) -> Plan:
    """Walk up to a ball and kick it with the right foot; the ball rolls away."""
    stand = standing(rig)
    d = _begin(rig, ph, p, stand)
    d.hold(ph.take("settle"))
    foot = d.foot_state("right")
    fwd = np.array([np.sin(d.psi), 0.0, np.cos(d.psi)])
    shift = replace(stand, offset=np.array([0.05, -0.03, 0.0])).with_joint("spine1", pitch(-0.06))
    kick = ph.take("kick")
    t0 = d.to(0.3 * kick, shift)
    way = np.stack([foot + np.r_[a * fwd[0], lift, a * fwd[2], 0.0]
                    for a, lift in ((0.0, 0.0), (-0.3, 0.14), (0.22, 0.05), (0.42, 0.2), (0.0, 0.0))])
    d.extra_swings.append(("right", FootSwing(t0, t0 + 0.7 * kick, way)))
    d.to(0.7 * kick, stand)
    d.hold(ph.take("end"))
    ph.done()
    t_kick = t0 + 0.35 * kick  # the contact waypoint is halfway through the swing
    plan = d.plan(ObjectMotion(rest=(np.eye(3), np.zeros(3))), [])
    fr = evaluate(plan, np.array([t_kick]))
    verts = _vertices(rig, fr.local, fr.transl)[0, rig.foot_vertices["right"]]
    toe = verts[np.argmax(verts @ fwd)]
    r = 0.5 * (obj.mesh.vertices[:, 1].max() - obj.mesh.vertices[:, 1].min())
    h = min(toe[1], 0.9 * r)
    centre = toe + fwd * np.sqrt(max(r**2 - (r - h) ** 2, 0.0))
    centre[1] = obj.rest_height
    plan.obj = ObjectMotion(rest=(np.eye(3), centre),
                            roll=Roll(t0=t_kick, direction=fwd, distance=p["roll_dist"],
                                      tau=0.9 / (1.0 + 0.5 * p.get("clearance", 0)), radius=r))
    return plan


# ---------------------------------------------------------------- held tools: swing, exercise


def _tool_posture(rig: Rig, posture: Posture, side: str, palm_rel: np.ndarray, normal: np.ndarray,
                  thumb: np.ndarray) -> Posture:
    """``posture`` with the ``side`` palm at ``palm_rel`` from that shoulder (root frame),
    the palm facing ``normal``, the thumb along ``thumb``."""
    _, pos = _upper_body(rig, posture)
    thumb = thumb / np.linalg.norm(thumb)
    normal = normal - (normal @ thumb) * thumb
    fingers = np.cross(normal, thumb) if side == "right" else np.cross(thumb, normal)
    return _set_arm(rig, posture, side, pos[J[f"{side}_shoulder"]] + palm_rel, hand_rotation(side, fingers, normal))


def _twist(posture: Posture, angle: float) -> Posture:
    """``posture`` with the trunk turned by ``angle`` about the vertical (positive: left)."""
    turn = axis_rotation(np.array([0.0, 1.0, 0.0]), angle / 3)[0]
    for j in ("spine1", "spine2", "spine3"):
        posture = posture.with_joint(j, turn @ posture.rots[J[j]])
    return posture


# right-hand forehand: palm offset from the shoulder (direction), palm normal, thumb, trunk twist
SWING_KEYS = {
    "ready": ((0.25, -0.55, 0.6), (1.0, 0.0, 0.0), (0.0, 0.7, 0.7), 0.0),
    "back": ((-0.55, -0.35, -0.35), (0.6, 0.0, 0.5), (-0.2, 0.6, -0.8), -0.5),
    "hit": ((-0.2, -0.5, 0.65), (0.0, 0.0, 1.0), (-1.0, 0.15, 0.25), 0.1),
    "follow": ((0.55, -0.1, 0.5), (0.5, 0.0, -0.6), (0.5, 0.6, 0.6), 0.5),
}


def build_swing(rig: Rig, obj: ObjectSpec, ph: Phases, p: dict) -> Plan:
    """Hold a racket or bat in the right hand and swing it (forehand), repeatedly."""
    point, rot = handle_grip("right", obj, np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]))
    point, curl_right = fit_grip(rig, "right", point, rot, obj.mesh)
    curl = {"right": curl_right}
    reach = 0.85 * _arm_length(rig, "right")
    poses = {}
    for name, (rel, normal, thumb, twist) in SWING_KEYS.items():
        rel = np.asarray(rel) / np.linalg.norm(rel) * reach
        posture = _tool_posture(rig, _twist(standing(rig), twist), "right", rel, np.asarray(normal, float),
                                np.asarray(thumb, float))
        poses[name] = _closed(posture, curl)
    d = _begin(rig, ph, p, poses["ready"])
    while ph.has("backswing"):
        d.to(ph.take("backswing"), poses["back"])
        d.to(ph.take("hit"), poses["hit"])
        d.to(ph.take("follow"), poses["follow"])
        d.hold(ph.take("settle"))
        d.to(ph.take("recover"), poses["ready"])
    d.hold(ph.take("end"))
    ph.done()
    return d.plan(ObjectMotion(rest=(np.eye(3), np.zeros(3)), attach=("right", rot, point)), [])


def build_exercise(rig: Rig, obj: ObjectSpec, ph: Phases, p: dict) -> Plan:
    """Hammer curls (palm facing the thigh, thumb forward: the weights swing beside the body,
    not through it) with a dumbbell or kettlebell held in the right hand."""
    point, rot = handle_grip("right", obj, np.array([0.0, 0.0, 1.0]), np.array([-1.0, 0.0, 0.0]))
    point, curl_right = fit_grip(rig, "right", point, rot, obj.mesh)
    curl = {"right": curl_right}
    step = p.get("clearance", 0)  # each step: the hand 3 cm farther out
    out = -0.1 - 0.03 * step
    length = _arm_length(rig, "right")
    medial = np.array([1.0, 0.0, 0.0])  # the right palm faces the body
    # down: the arm hangs, thumb forward; up: the forearm raised in front (elbow at the side),
    # thumb up and back, at right angles to the forearm
    rel = np.array([out, -1.0, 0.12])
    down = _tool_posture(rig, standing(rig), "right", rel / np.linalg.norm(rel) * 0.9 * length, medial,
                         np.array([0.0, 0.0, 1.0]))
    down = replace(_closed(down, curl), swing=0.0)
    up = _tool_posture(rig, down, "right", np.array([out, -0.12, 0.25]) * length / 0.55, medial,
                       np.array([0.0, 0.7, -0.7]))
    d = _begin(rig, ph, p, down)
    while ph.has("up"):
        d.to(ph.take("up"), up)
        d.hold(ph.take("top"))
        d.to(ph.take("down"), down)
        d.hold(ph.take("bottom"))
    d.hold(ph.take("end"))
    ph.done()
    return d.plan(ObjectMotion(rest=(np.eye(3), np.zeros(3)), attach=("right", rot, point)), [])


# ---------------------------------------------------------------- GRAB-like table top


def _tabletop_path(use: str, rig: Rig, obj: ObjectSpec, rest_local: np.ndarray, holding: Posture,
                   clearance: int = 0) -> list:
    """Object poses (rot, pos) in the root frame after lift, use, hold, use (back); each
    ``clearance`` step holds the object CLEARANCE_STEP_M farther forward (room for a body
    that would touch it)."""
    v = obj.mesh.vertices
    room = CLEARANCE_STEP_M * clearance
    if use == "drink":  # the rim at the mouth, tilted towards the face
        _, joints = _upper_body(rig, holding)
        cup = joints[J["head"]] + np.array([0.0, -0.06 - 0.5 * (v[:, 1].max() - v[:, 1].min()), 0.12 + room])
        lifted = (np.eye(3), rest_local + np.array([0.0, 0.15, -0.05 + room]))
        at_mouth = (axis_rotation(np.array([1.0, 0.0, 0.0]), -0.9)[0], cup)
        return [lifted, at_mouth, at_mouth, lifted]
    if use == "inspect":  # lift it and turn it to look at it
        up = rest_local + np.array([0.05, 0.25, -0.05 + room])
        turned = (_yaw(1.2), up + np.array([0.0, 0.05, 0.0]))
        return [(np.eye(3), up), turned, turned, (np.eye(3), up)]
    # offer it forward, as if passing it
    up = rest_local + np.array([0.1, 0.2, room])
    out = (np.eye(3), np.array([0.05, standing_height(rig) + 0.1, 0.48 + room]))
    return [(np.eye(3), up), out, out, (np.eye(3), up)]


def build_tabletop(rig: Rig, obj: ObjectSpec, ph: Phases, p: dict, table: ObjectSpec, use: str) -> Plan:
    """At a table: reach for the object with the right hand, pick it up and ``use`` it
    (drink | inspect | pass), put it back where it was, let go."""
    stand = standing(rig)
    tv = table.mesh.vertices
    table_local = np.array([0.0, table.rest_height, _toe_z(rig) + 0.06 - tv[:, 2].min()])
    front = table_local[2] + tv[:, 2].min()
    top = table_local[1] + table.top_y
    point, hand_rot = side_grip(obj)
    point, curl_right = fit_grip(rig, "right", point, hand_rot, obj.mesh)

    def rest_at(dz):
        return np.array([-0.13, top + obj.rest_height, front + dz])

    cands = [(dz, s) for s in np.linspace(0.0, 1.0, 21) for dz in (0.14, 0.12, 0.17, 0.1, 0.2)]
    dz, s = _choose(cands, lambda c: _reachable(rig, lean(stand, c[1]), [("right", point + rest_at(c[0]), hand_rot)]),
                    f"table-top reach for {obj.name}")
    rest_local = rest_at(dz)
    reach = _set_arm(rig, replace(lean(stand, s), swing=0.0), "right", point + rest_local, hand_rot)
    curl = {"right": curl_right}
    reach = _reaching(reach, curl)
    closed = _closed(reach, curl)
    holding = _closed(replace(lean(stand, 0.3 * s), swing=0.0), curl)
    d = _begin(rig, ph, p, stand)
    dur = ph.take("reach")
    t_in = d.t + 0.3 * dur
    t_on = d.to(dur, reach)
    d.to(ph.take("grip"), closed)
    keys = [(t_on, np.eye(3), rest_local), (d.t, np.eye(3), rest_local)]
    t = d.t
    grip = {"right": (point, hand_rot)}
    for name, (rot, pos) in zip(("lift", "use", "hold", "use"),
                                _tabletop_path(use, rig, obj, rest_local, holding, p.get("clearance", 0)), strict=True):
        t += ph.take(name)
        keys.append((t, rot, _within_reach(rig, holding, grip, rot, pos)))
    d.to(keys[2][0] - d.t, holding)
    d.hold(t - d.t)
    d.to(ph.take("putdown"), closed)
    keys.append((d.t, np.eye(3), rest_local))
    t_off = d.to(ph.take("grip"), reach)
    t_out = d.to(ph.take("release"), stand)
    d.hold(ph.take("end"))
    ph.done()
    rest = _world(d, np.eye(3), rest_local)
    support = (table.name, *_world(d, np.eye(3), table_local))
    grips = [Grip("right", point, hand_rot, t_in, t_on, t_off, t_out)]
    return d.plan(ObjectMotion(rest=rest, carries=[_carry(keys)]), grips, support=support)


BUILDERS = {
    "carry": build_carry, "lift": build_carry, "push": build_push, "carry_handle": build_carry_handle,
    "sit": build_sit, "kick": build_kick, "swing": build_swing, "exercise": build_exercise,
}
TABLETOP_USES = {"drink": "drink", "tabletop_lift": "inspect", "tabletop_pass": "pass"}
KINDS = tuple(BUILDERS) + tuple(TABLETOP_USES)
ROOMY = ("carry", "lift", "exercise", "kick", *TABLETOP_USES)  # kinds whose builder reads params["clearance"]


def build(kind: str, rig: Rig, source: str, obj_name: str, phases: tuple, params: dict) -> Plan:
    """The plan of one clip of ``kind`` with ``source``'s object ``obj_name``, its body off
    the hands clear of the object (`motion_clearance.MAX_BODY_DEPTH_M`): the kinds that can
    make room (ROOMY) are built again a `clearance` step roomier until it is."""
    obj = object_spec(source, obj_name)
    if kind in TABLETOP_USES:
        table = object_spec(source, "table")
        builder = lambda ph, p: build_tabletop(rig, obj, ph, p, table, TABLETOP_USES[kind])  # noqa: E731
    elif kind in BUILDERS:
        builder = lambda ph, p: BUILDERS[kind](rig, obj, ph, p)  # noqa: E731
    else:
        raise KeyError(f"unknown motion kind {kind!r}: expected one of {sorted(KINDS)}")
    mesh = (np.asarray(obj.mesh.vertices, float), np.asarray(obj.mesh.faces, np.int64))
    depths = []
    for step in range(CLEARANCE_STEPS if kind in ROOMY else 1):
        try:
            plan = builder(Phases(phases), {**params, "clearance": step})
        except RuntimeError:  # this much room puts the object out of reach
            break
        depths.append(body_depth(rig, evaluate(plan, np.arange(0.0, plan.duration, 1.0 / CHECK_FPS)), *mesh).max())
        if depths[-1] <= MAX_BODY_DEPTH_M:
            return plan
    if not depths:
        return builder(Phases(phases), dict(params))  # raises why the plan cannot be built
    raise RuntimeError(f"{kind} with {source}/{obj_name}: the body sinks {1e3 * min(depths):.1f} mm into the object "
                       f"at best over {len(depths)} placements (at most {1e3 * MAX_BODY_DEPTH_M:.0f} mm)")
