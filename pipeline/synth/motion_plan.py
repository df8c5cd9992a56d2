"""A SYNTHETIC motion as a plan of continuous tracks, and its evaluation at any times.

A plan holds: eased keyframes of the body posture (pelvis offset, local joint rotations,
finger curl) relative to a moving root (ground point + heading); the root's moves and the
footsteps they imply; and the object's motion: at rest, carried (keyed relative to the
root, the hands following by IK), attached to a wrist, or rolling. Legs are always solved
by IK to the feet, so planted feet stay exactly where they were put down.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from pipeline.synth.motion_rig import (
    ELBOW_HINGE,
    KNEE_HINGE,
    PALM_NORMAL_REST,
    SIDES,
    J,
    Rig,
    axis_rotation,
    finger_curl,
    forward_kinematics,
    mat_to_rotvec,
    rotvec_to_mat,
    two_bone_ik,
    yaw_rotation,
)
from pipeline.synth.motion_tracks import (
    Foot,
    FootSwing,
    RootMove,
    ease_keys,
    plan_steps,
    root_path,
    slerp_keys,
    slerp_pair,
    smoothstep,
    step_phase,
)

N_BODY = 22
ARM_CHAIN = ("collar", "shoulder", "elbow", "wrist")
WALK_LOWER = 0.05    # pelvis lowered while walking, so that the legs reach the steps (m)
STEP = 0.25          # the root advances at most about this far per footstep (m)
BOB = 0.012          # pelvis bob while walking (m)
ARM_SWING = 0.3      # shoulder swing amplitude while walking (rad)
APPROACH = 0.06      # a reaching hand comes in from this far off the surface (m)


@dataclass(frozen=True)
class Posture:
    """Body posture relative to the root frame (y up, heading +z).

    rots (22,3,3): local rotations of the body joints; rots[0] is the pelvis relative to the
    heading; the leg joints are ignored (solved by IK). offset (3,): pelvis offset from its
    standing position above the root. curl (2,2): (finger, thumb) flexion of the (left,
    right) hand. swing: arm swing weight while walking.
    """

    rots: np.ndarray
    offset: np.ndarray
    curl: np.ndarray
    swing: float = 1.0

    def with_joint(self, joint: str, rot: np.ndarray) -> Posture:
        rots = self.rots.copy()
        rots[J[joint]] = rot
        return replace(self, rots=rots)

    def with_arm(self, side: str, rots: np.ndarray) -> Posture:
        """``rots`` (4,3,3): collar, shoulder, elbow, wrist."""
        out = self.rots.copy()
        for k, part in enumerate(ARM_CHAIN):
            out[J[f"{side}_{part}"]] = rots[k]
        return replace(self, rots=out)

    def arm(self, side: str) -> np.ndarray:
        return np.stack([self.rots[J[f"{side}_{p}"]] for p in ARM_CHAIN])

    def with_curl(self, side: str, curl: float, thumb: float | None = None) -> Posture:
        c = self.curl.copy()
        c[SIDES.index(side)] = (curl, curl if thumb is None else thumb)
        return replace(self, curl=c)


def pitch(angle: float) -> np.ndarray:
    """Rotation about +x (forward bend of the trunk) (3,3)."""
    return axis_rotation(np.array([1.0, 0.0, 0.0]), angle)[0]


def standing(rig: Rig) -> Posture:
    """Upright, arms hanging at the sides, hands relaxed."""
    rots = np.broadcast_to(np.eye(3), (N_BODY, 3, 3)).copy()
    for side, sign in (("left", -1.0), ("right", 1.0)):
        rots[J[f"{side}_shoulder"]] = axis_rotation(np.array([0.0, 0.0, 1.0]), sign * 1.2)[0]
        rots[J[f"{side}_elbow"]] = axis_rotation(ELBOW_HINGE[side], 0.25)[0]
    return Posture(rots=rots, offset=np.zeros(3), curl=np.full((2, 2), 0.3))


def bent(posture: Posture, s: float) -> Posture:
    """``posture`` lowered and bent forward at the hips by depth ``s`` (0 = upright, 1 = a deep
    squat with a hip hinge)."""
    out = replace(posture, offset=posture.offset + np.array([0.0, -0.42 * s, -0.12 * s]))
    out = out.with_joint("pelvis", pitch(0.75 * s))
    for j in ("spine1", "spine2", "spine3"):
        out = out.with_joint(j, pitch(0.15 * s))
    return out.with_joint("neck", pitch(-0.3 * s))


# ---------------------------------------------------------------- object motion


@dataclass(frozen=True)
class Carry:
    """The object keyed relative to the root over [t0, t1]: key ``times`` (K,), rotations
    (K,3,3) and positions (K,3) in the root frame."""

    times: np.ndarray
    rots: np.ndarray
    pos: np.ndarray


@dataclass(frozen=True)
class Grip:
    """One hand on the object: where its ``ref`` point (palm | hook, see `Rig.grip_point`)
    goes, ``point`` (3,), and the hand's rotation ``rot`` (3,3) (rest hand -> object frame),
    both in the object's template frame; the hand reaches in over [t_in, t_on], holds until
    t_off and withdraws until t_out."""

    side: str
    point: np.ndarray
    rot: np.ndarray
    t_in: float
    t_on: float
    t_off: float
    t_out: float
    ref: str = "palm"

    @property
    def normal(self) -> np.ndarray:
        """Palm normal in the object frame (points into the object)."""
        return self.rot @ PALM_NORMAL_REST


@dataclass(frozen=True)
class Roll:
    """A ball kicked at t0 along ``direction`` (3,) rolling ``distance`` with decay ``tau``."""

    t0: float
    direction: np.ndarray
    distance: float
    tau: float
    radius: float


@dataclass
class ObjectMotion:
    """Where the object is: ``rest`` world pose (R (3,3), t (3,)) until the first carry,
    ``carries`` in time order (the object rests where each one leaves it), an optional wrist
    ``attach`` (side, rot (3,3), point (3,)) for the whole clip, an optional ``roll``."""

    rest: tuple[np.ndarray, np.ndarray]
    carries: list[Carry] = field(default_factory=list)
    attach: tuple[str, np.ndarray, np.ndarray] | None = None
    roll: Roll | None = None


@dataclass
class Plan:
    """Everything that defines one clip's motion; ``evaluate`` samples it."""

    rig: Rig
    start: np.ndarray
    psi: float
    keys: list[tuple[float, Posture]]
    moves: list[RootMove]
    feet: dict[str, Foot]
    obj: ObjectMotion
    grips: list[Grip]
    duration: float
    support: tuple[str, np.ndarray, np.ndarray] | None = None
    seat: tuple[float, float] | None = None  # sitting interval (t0, t1): body on the object


# ---------------------------------------------------------------- evaluation


def stance_offsets(rig: Rig) -> dict[str, np.ndarray]:
    """Rest (x, z) of each ankle relative to the pelvis."""
    return {s: (rig.joints[J[f"{s}_ankle"]] - rig.joints[0])[[0, 2]] for s in SIDES}


def standing_height(rig: Rig) -> float:
    """Pelvis height above the ground in the rest pose with the lowest vertex at y = 0."""
    return float(rig.joints[0, 1] - rig.floor)


def to_world(pos2: np.ndarray, heading: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Root-frame points (T,3) -> world, root at ground point pos2 (T,2) with heading (T,)."""
    return np.einsum("tij,tj->ti", yaw_rotation(heading), local) + np.stack(
        [pos2[:, 0], np.zeros(len(pos2)), pos2[:, 1]], axis=1)


@dataclass(frozen=True)
class Frames:
    """A plan sampled at times ``t`` (T,): local joint rotations (T,J,3,3), smplx translation
    (T,3), object pose (T,3,3)+(T,3), hands holding (T,2), feet planted (T,2), body seated
    on the object (T,), and grip_normal (T,3): in the object frame, the direction from the
    body into the object at the contact (the right hand's palm normal, else the left's, or
    down into a seat; zero without contact)."""

    t: np.ndarray
    local: np.ndarray
    transl: np.ndarray
    obj_rot: np.ndarray
    obj_pos: np.ndarray
    holding: np.ndarray
    planted: np.ndarray
    grip_normal: np.ndarray
    seated: np.ndarray


def body_pose(rig: Rig, root2: np.ndarray, heading: np.ndarray, rots: np.ndarray, offset: np.ndarray,
              feet: dict[str, np.ndarray], curl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations (T,J,3,3) and smplx translation (T,3) of the body at root ground points
    root2 (T,2), headings (T,), posture rotations (T,22,3,3), pelvis offsets (T,3) (root
    frame), foot states per side (T,4) (x, lift, z, yaw) and (finger, thumb) flexion (T,2,2);
    legs by IK."""
    n = root2.shape[0]
    local = np.broadcast_to(np.eye(3), (n, rig.n_joints, 3, 3)).copy()
    local[:, :N_BODY] = rots
    pelvis_rot = yaw_rotation(heading) @ rots[:, 0]
    local[:, 0] = pelvis_rot
    pelvis = to_world(root2, heading, offset + np.array([0.0, standing_height(rig), 0.0]))
    transl = pelvis - rig.joints[0]
    ankle_height = rig.joints[J["left_ankle"], 1] - rig.floor
    for side in SIDES:
        hip, knee, ankle = (J[f"{side}_{p}"] for p in ("hip", "knee", "ankle"))
        state = feet[side]
        target = np.stack([state[:, 0], ankle_height + state[:, 1], state[:, 2]], axis=1)
        hip_pos = pelvis + np.einsum("tij,j->ti", pelvis_rot, rig.offset(hip, 0))
        foot_rot = yaw_rotation(state[:, 3])
        pole = foot_rot[:, :, 2]
        hip_rot, phi = two_bone_ik(hip_pos, pelvis_rot, rig.offset(knee, hip), rig.offset(ankle, knee),
                                   KNEE_HINGE, target, pole)
        knee_rot = axis_rotation(KNEE_HINGE, phi)
        local[:, hip], local[:, knee] = hip_rot, knee_rot
        local[:, ankle] = np.swapaxes(pelvis_rot @ hip_rot @ knee_rot, 1, 2) @ foot_rot
        local[:, J[f"{side}_foot"]] = np.eye(3)
    for k, side in enumerate(SIDES):
        hand = finger_curl(rig, side, curl[:, k, 0], curl[:, k, 1])
        local[:, rig.hand_joints[side]] = rotvec_to_mat(hand)
    return local, transl


def arm_ik(rig: Rig, side: str, world_rots: np.ndarray, world_pos: np.ndarray, heading: np.ndarray,
           palm_target: np.ndarray, hand_rot: np.ndarray, ref: str = "palm") -> np.ndarray:
    """Local (shoulder, elbow, wrist) rotations (T,3,3,3) that put the hand's ``ref`` point at
    ``palm_target`` (T,3) with the hand rotated by ``hand_rot`` (T,3,3) (from rest), given
    the current world rotations (T,J,3,3) / positions (T,J,3) of the upper body."""
    sh, el, wr, col = (J[f"{side}_{p}"] for p in ("shoulder", "elbow", "wrist", "collar"))
    wrist_target = palm_target - np.einsum("tij,j->ti", hand_rot, rig.grip_point(side, ref))
    out_sign = 1.0 if side == "left" else -1.0
    pole = np.einsum("tij,j->ti", yaw_rotation(heading), np.array([0.8 * out_sign, -1.0, -0.5]))
    sh_rot, phi = two_bone_ik(world_pos[:, sh], world_rots[:, col], rig.offset(el, sh), rig.offset(wr, el),
                              ELBOW_HINGE[side], wrist_target, pole)
    el_rot = axis_rotation(ELBOW_HINGE[side], phi)
    wr_rot = np.swapaxes(world_rots[:, col] @ sh_rot @ el_rot, 1, 2) @ hand_rot
    return np.stack([sh_rot, el_rot, wr_rot], axis=1)


def _carry_pose(carry: Carry, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rots = slerp_keys(carry.times, carry.rots[:, None], t)[:, 0]
    return rots, ease_keys(carry.times, carry.pos, t)


def object_pose(plan: Plan, t: np.ndarray, root2: np.ndarray, heading: np.ndarray,
                world_rots: np.ndarray, world_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Object rotation (T,3,3) and translation (T,3) at ``t``."""
    rot = np.broadcast_to(plan.obj.rest[0], (t.shape[0], 3, 3)).copy()
    pos = np.broadcast_to(plan.obj.rest[1], (t.shape[0], 3)).copy()
    for c in plan.obj.carries:
        inside = t >= c.times[0]
        tt = np.minimum(t[inside], c.times[-1])
        r_local, p_local = _carry_pose(c, tt)
        # after the carry the object rests where the root left it at the carry's end
        r2, h = root2[inside], heading[inside]
        after = t[inside] > c.times[-1]
        if after.any():
            r_end, h_end, _ = root_path(plan.moves, plan.start, plan.psi, np.array([c.times[-1]]))
            r2 = r2.copy()
            h = h.copy()
            r2[after], h[after] = r_end[0], h_end[0]
        rot[inside] = yaw_rotation(h) @ r_local
        pos[inside] = to_world(r2, h, p_local)
    if plan.obj.attach is not None:
        side, grip_rot, point = plan.obj.attach
        wr = J[f"{side}_wrist"]
        hand_rot = world_rots[:, wr]
        rot = hand_rot @ grip_rot.T
        palm = world_pos[:, wr] + np.einsum("tij,j->ti", hand_rot, plan.rig.palm_point[side])
        pos = palm - np.einsum("tij,j->ti", rot, point)
    if plan.obj.roll is not None:
        r = plan.obj.roll
        after = t > r.t0
        dist = r.distance * (1 - np.exp(-(t[after] - r.t0) / r.tau))
        pos[after] = plan.obj.rest[1] + dist[:, None] * r.direction
        axis = np.cross(np.array([0.0, 1.0, 0.0]), r.direction)
        rot[after] = axis_rotation(axis, dist / r.radius) @ plan.obj.rest[0]
    return rot, pos


def evaluate(plan: Plan, t: np.ndarray) -> Frames:
    """Sample ``plan`` at times ``t`` (T,) seconds."""
    t = np.asarray(t, float)
    rig = plan.rig
    key_t = np.array([k[0] for k in plan.keys])
    postures = [k[1] for k in plan.keys]
    rots = slerp_keys(key_t, np.stack([p.rots for p in postures]), t)
    offset = ease_keys(key_t, np.stack([p.offset for p in postures]), t)
    curl = ease_keys(key_t, np.stack([p.curl for p in postures]), t)
    swing = ease_keys(key_t, np.array([p.swing for p in postures]), t)
    root2, heading, walking = root_path(plan.moves, plan.start, plan.psi, t)
    phase = step_phase(plan.moves, t)
    offset = offset.copy()
    offset[:, 1] -= walking * BOB * np.sin(np.pi * phase) ** 2  # down only: legs never overstretch
    for side, sign in (("left", 1.0), ("right", -1.0)):
        angle = walking * swing * ARM_SWING * sign * np.sin(np.pi * phase)
        sh = J[f"{side}_shoulder"]
        rots[:, sh] = axis_rotation(np.array([1.0, 0.0, 0.0]), angle) @ rots[:, sh]
    feet, planted = {}, np.zeros((t.shape[0], 2), bool)
    for k, side in enumerate(SIDES):
        feet[side], planted[:, k] = plan.feet[side].state(t)
    local, transl = body_pose(rig, root2, heading, rots, offset, feet, curl)
    world_rots, world_pos = forward_kinematics(rig, local[:, :N_BODY], transl)  # hands move nothing held
    holding = np.zeros((t.shape[0], 2), bool)
    grip_normal = np.zeros((t.shape[0], 3))
    if plan.grips:
        obj_rot, obj_pos = object_pose(plan, t, root2, heading, world_rots, world_pos)
        for g in plan.grips:
            w = smoothstep((t - g.t_in) / (g.t_on - g.t_in)) * (1 - smoothstep((t - g.t_off) / (g.t_out - g.t_off)))
            active = w > 0
            if not active.any():
                continue
            gap = APPROACH * (1 - w[active])
            point = g.point[None] - gap[:, None] * g.normal[None]
            palm = np.einsum("tij,tj->ti", obj_rot[active], point) + obj_pos[active]
            hand_rot = obj_rot[active] @ g.rot
            ik = arm_ik(rig, g.side, world_rots[active], world_pos[active], heading[active], palm, hand_rot, g.ref)
            idx = [J[f"{g.side}_{p}"] for p in ("shoulder", "elbow", "wrist")]
            sub = local[active][:, idx]
            local_sub = local[active]
            local_sub[:, idx] = slerp_pair(sub, ik, w[active])
            local[active] = local_sub
            on = (t >= g.t_on) & (t <= g.t_off)
            holding[on, SIDES.index(g.side)] = True
        world_rots, world_pos = forward_kinematics(rig, local[:, :N_BODY], transl)
    obj_rot, obj_pos = object_pose(plan, t, root2, heading, world_rots, world_pos)
    for g in sorted(plan.grips, key=lambda g: g.side == "right"):  # the right hand wins
        grip_normal[(t >= g.t_on) & (t <= g.t_off)] = g.normal
    if plan.obj.attach is not None:
        side, grip_rot, _ = plan.obj.attach
        holding[:, SIDES.index(side)] = True
        grip_normal[:] = grip_rot @ PALM_NORMAL_REST
    seated = np.zeros(t.shape[0], bool)
    if plan.seat is not None:
        seated = (t >= plan.seat[0]) & (t <= plan.seat[1])
        # the body presses down into the seat
        grip_normal[seated] = np.einsum("tji,j->ti", obj_rot[seated], np.array([0.0, -1.0, 0.0]))
    return Frames(t=t, local=local, transl=transl, obj_rot=obj_rot, obj_pos=obj_pos, holding=holding,
                  planted=planted, grip_normal=grip_normal, seated=seated)


def foot_miss(plan: Plan, frames: Frames) -> np.ndarray:
    """Distance (T,2) between each ankle joint and where the plan put that foot (left,
    right): nonzero only where a leg cannot reach."""
    _, pos = forward_kinematics(plan.rig, frames.local[:, :N_BODY], frames.transl)
    ankle_height = plan.rig.joints[J["left_ankle"], 1] - plan.rig.floor
    out = np.zeros((frames.t.shape[0], 2))
    for k, side in enumerate(SIDES):
        state, _ = plan.feet[side].state(frames.t)
        target = np.stack([state[:, 0], ankle_height + state[:, 1], state[:, 2]], axis=1)
        out[:, k] = np.linalg.norm(pos[:, J[f"{side}_ankle"]] - target, axis=1)
    return out


def body_params(frames: Frames) -> dict[str, np.ndarray]:
    """smplx-style axis-angle parameters of sampled frames: global_orient (T,3), body_pose
    (T,21,3), left/right_hand_pose (T,15,3) (hand joints found by position in the tree)."""
    aa = mat_to_rotvec(frames.local)
    n_joints = aa.shape[1]
    first_hand = {55: 25, 52: 22}[n_joints]
    return {"global_orient": aa[:, 0], "body_pose": aa[:, 1:N_BODY],
            "left_hand_pose": aa[:, first_hand:first_hand + 15],
            "right_hand_pose": aa[:, first_hand + 15:first_hand + 30]}


# ---------------------------------------------------------------- building plans


class Director:
    """Builds a plan phase by phase: the body keeps its posture between calls, ``to`` blends
    to a new one, ``walk``/``turn`` move the root with footsteps."""

    def __init__(self, rig: Rig, start: np.ndarray, psi: float, posture: Posture):
        self.rig, self.start, self.psi0 = rig, np.asarray(start, float), float(psi)
        self.t, self.pos, self.psi = 0.0, self.start.copy(), float(psi)
        self.keys: list[tuple[float, Posture]] = [(0.0, posture)]
        self.moves: list[RootMove] = []
        self.stance = stance_offsets(rig)
        self.feet = {side: Foot(start=self.foot_state(side)) for side in SIDES}
        self.extra_swings: list[tuple[str, FootSwing]] = []
        self._after_move: Posture | None = None  # the posture a walk returns to once it ends

    @property
    def posture(self) -> Posture:
        return self._after_move if self._after_move is not None else self.keys[-1][1]

    def foot_state(self, side: str) -> np.ndarray:
        c, s = np.cos(self.psi), np.sin(self.psi)
        ox, oz = self.stance[side]
        return np.array([self.pos[0] + c * ox + s * oz, 0.0, self.pos[1] - s * ox + c * oz, self.psi])

    def to(self, dur: float, posture: Posture) -> float:
        """Blend to ``posture`` over ``dur`` seconds; returns the end time."""
        self._after_move = None
        self.t += dur
        self.keys.append((self.t, posture))
        return self.t

    def hold(self, dur: float) -> float:
        return self.to(dur, self.posture)

    def walk(self, dist: float, dur: float, arms_free: bool = True) -> float:
        """Walk ``dist`` metres straight ahead in ``dur`` seconds."""
        heading = np.array([np.sin(self.psi), np.cos(self.psi)])
        end = self.pos + dist * heading
        steps = max(2, int(np.ceil(dist / STEP)) + 1)
        self._move(end, self.psi, dur, steps, "right", arms_free)
        return self.t

    def turn(self, dpsi: float, dur: float, to: np.ndarray | None = None) -> float:
        """Turn by ``dpsi`` radians (positive: to the left) in small steps, on the spot or
        stepping over to the ground point ``to`` (2,)."""
        end = self.pos if to is None else np.asarray(to, float)
        steps = max(2, int(np.ceil(abs(dpsi) / 0.55)), int(np.ceil(np.linalg.norm(end - self.pos) / STEP)) + 1)
        self._move(end, self.psi + dpsi, dur, steps, "left" if dpsi > 0 else "right", True)
        return self.t

    def _move(self, end, psi1, dur, steps, lead, arms_free):
        # lowered from the start to the end of the move (the feet may stand apart until it
        # ends); the next phase rises again
        p = self.posture
        low = replace(p, offset=p.offset + np.array([0.0, -WALK_LOWER, 0.0]), swing=1.0 if arms_free else 0.0)
        t0 = self.t
        self.moves.append(RootMove(t0, t0 + dur, self.pos.copy(), np.asarray(end, float), self.psi, psi1, steps, lead))
        self.keys += [(t0 + min(0.3, dur / 3), low), (t0 + dur, low)]
        self.t, self.pos, self.psi = t0 + dur, np.asarray(end, float), psi1
        self._after_move = replace(p, swing=low.swing)

    def root_local_to_world(self, local: np.ndarray) -> np.ndarray:
        """A point (3,) in the current root frame -> world."""
        return to_world(self.pos[None], np.array([self.psi]), np.asarray(local, float)[None])[0]

    def plan(self, obj: ObjectMotion, grips: list[Grip], **extra) -> Plan:
        plan_steps(self.moves, self.feet, self.stance)
        for side, sw in self.extra_swings:
            self.feet[side].swings.append(sw)
        for foot in self.feet.values():
            foot.swings.sort(key=lambda s: s.t0)
        return Plan(rig=self.rig, start=self.start, psi=self.psi0, keys=self.keys, moves=self.moves,
                    feet=self.feet, obj=obj, grips=grips, duration=self.t, **extra)


def static_pose(rig: Rig, posture: Posture, root2=(0.0, 0.0), psi: float = 0.0,
                feet: dict[str, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations (1,J,3,3) and translation (1,3) of one posture at one root placement,
    the feet at their stance unless given ((4,) per side)."""
    root2 = np.asarray(root2, float)[None]
    heading = np.array([psi])
    if feet is None:
        c, s = np.cos(psi), np.sin(psi)
        feet = {}
        for side, (ox, oz) in stance_offsets(rig).items():
            feet[side] = np.array([root2[0, 0] + c * ox + s * oz, 0.0, root2[0, 1] - s * ox + c * oz, psi])
    return body_pose(rig, root2, heading, posture.rots[None], posture.offset[None],
                     {k: v[None] for k, v in feet.items()}, posture.curl[None])
