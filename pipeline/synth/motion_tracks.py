"""Continuous functions of time behind the SYNTHETIC motions: eased keyframes, root paths
and footsteps.

Everything here maps times ``t`` (T,) in seconds to values, so that one clip can be
sampled at any frame rate and two rates agree exactly at the times they share.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation


def smoothstep(u: np.ndarray) -> np.ndarray:
    """C1 ease from 0 to 1 on [0, 1] (clamped outside)."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def _segment(times: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index i (T,) of the key interval [times[i], times[i+1]] holding each t, and the eased
    fraction s (T,) within it; before the first / after the last key, s is 0 / 1."""
    if times.size == 1:
        return np.zeros(t.shape, int), np.zeros(t.shape)
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    span = times[i + 1] - times[i]
    u = np.where(span > 0, (t - times[i]) / np.where(span > 0, span, 1.0), 1.0)
    return i, smoothstep(u)


def ease_keys(times: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Values (K,...) at key ``times`` (K,), eased between keys, sampled at ``t`` (T,) -> (T,...)."""
    i, s = _segment(np.asarray(times, float), np.asarray(t, float))
    s = s.reshape(-1, *([1] * (values.ndim - 1)))
    return (1 - s) * values[i] + s * values[i + 1 if values.shape[0] > 1 else i]


def _slerp_quats(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Slerp of unit quaternions q0, q1 (T,N,4) by fractions s (T,) -> (T,N,4)."""
    dot = (q0 * q1).sum(-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    omega = np.arccos(np.abs(dot).clip(max=1.0))
    s = s[:, None, None]
    small = omega < 1e-6
    sin_o = np.where(small, 1.0, np.sin(omega))
    w0 = np.where(small, 1 - s, np.sin((1 - s) * omega) / sin_o)
    w1 = np.where(small, s, np.sin(s * omega) / sin_o)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _quats(rots: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(rots.reshape(-1, 3, 3)).as_quat().reshape(*rots.shape[:-2], 4)


def _mats(quats: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(quats.reshape(-1, 4)).as_matrix().reshape(*quats.shape[:-1], 3, 3)


def slerp_keys(times: np.ndarray, rots: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Rotation matrices (K,N,3,3) at key ``times`` (K,), slerped (eased) between keys, at
    ``t`` (T,) -> (T,N,3,3)."""
    quats = _quats(rots)
    i, s = _segment(np.asarray(times, float), np.asarray(t, float))
    return _mats(_slerp_quats(quats[i], quats[np.minimum(i + 1, len(quats) - 1)], s))


def slerp_pair(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Per-frame slerp from rotations a to b (T,N,3,3) by weights w (T,) in [0, 1]."""
    return _mats(_slerp_quats(_quats(a), _quats(b), np.asarray(w, float)))


def trapezoid(u: np.ndarray, ramp: float) -> np.ndarray:
    """Fraction of a path covered at time fraction u (T,) with a trapezoidal speed profile that
    accelerates over the first and brakes over the last ``ramp`` (0 < ramp <= 0.5) of the time."""
    u = np.clip(u, 0.0, 1.0)
    vmax = 1.0 / (1.0 - ramp)
    head = vmax * u**2 / (2 * ramp)
    tail = 1.0 - vmax * (1.0 - u) ** 2 / (2 * ramp)
    return np.where(u < ramp, head, np.where(u > 1 - ramp, tail, vmax * (u - ramp / 2)))


# ---------------------------------------------------------------- root path

RAMP_S = 0.35  # a root move speeds up and slows down over this long (s)



@dataclass(frozen=True)
class RootMove:
    """The root (pelvis ground point (2,) as (x, z), heading psi about +y) moving from
    (p0, psi0) to (p1, psi1) over [t0, t1] in ``steps`` footsteps (0 = no steps: feet planted)."""

    t0: float
    t1: float
    p0: np.ndarray
    p1: np.ndarray
    psi0: float
    psi1: float
    steps: int
    lead: str = "right"  # foot of the first step


def root_path(moves: list[RootMove], start: np.ndarray, psi: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Root ground point (T,2), heading (T,) and walking phase weight (T,) (1 inside a
    stepping move, for bob and arm swing) at ``t`` (T,)."""
    pos = np.broadcast_to(np.asarray(start, float), (t.shape[0], 2)).copy()
    heading = np.full(t.shape[0], float(psi))
    walking = np.zeros(t.shape[0])
    for m in moves:
        after = t >= m.t1
        pos[after], heading[after] = m.p1, m.psi1
        inside = (t > m.t0) & (t < m.t1)
        u = (t[inside] - m.t0) / (m.t1 - m.t0)
        ramp = min(0.5, RAMP_S / (m.t1 - m.t0))
        frac = trapezoid(u, ramp)
        pos[inside] = m.p0 + frac[:, None] * (m.p1 - m.p0)
        heading[inside] = m.psi0 + smoothstep(u) * (m.psi1 - m.psi0)
        walking[inside] = 1.0 if m.steps else 0.0
    return pos, heading, walking


def step_phase(moves: list[RootMove], t: np.ndarray) -> np.ndarray:
    """Phase (T,) that advances by 1 per footstep inside stepping moves and is whole outside."""
    phase = np.zeros(t.shape[0])
    base = 0.0
    for m in moves:
        if not m.steps:
            continue
        phase[t >= m.t1] = base + m.steps
        inside = (t > m.t0) & (t < m.t1)
        phase[inside] = base + m.steps * (t[inside] - m.t0) / (m.t1 - m.t0)
        base += m.steps
    return phase


# ---------------------------------------------------------------- feet


@dataclass(frozen=True)
class FootSwing:
    """A foot off the ground over [t0, t1], through ``waypoints`` (K,4) rows (x, lift, z, yaw)
    from its take-off to its landing state (lift 0 at both ends)."""

    t0: float
    t1: float
    waypoints: np.ndarray

    def at(self, t: np.ndarray) -> np.ndarray:
        """(T,4) state inside the swing."""
        u = np.clip((t - self.t0) / (self.t1 - self.t0), 0, 1)
        w = self.waypoints
        if w.shape[0] == 2:  # a plain step: eased travel and a sine lift
            s = smoothstep(u)[:, None]
            state = (1 - s) * w[0] + s * w[1]
            state[:, 1] = w[0, 1] + np.sin(np.pi * u) * LIFT
            return state
        return _catmull_rom(w, smoothstep(u))


LIFT = 0.07  # swing foot clearance of a plain step (m)


def _catmull_rom(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Uniform Catmull-Rom curve through ``points`` (K,D) at u (T,) in [0,1] -> (T,D)."""
    k = points.shape[0] - 1
    x = u * k
    i = np.clip(np.floor(x).astype(int), 0, k - 1)
    s = (x - i)[:, None]
    p = np.concatenate([points[:1], points, points[-1:]])
    p0, p1, p2, p3 = p[i], p[i + 1], p[i + 2], p[i + 3]
    return 0.5 * ((2 * p1) + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s**2
                  + (-p0 + 3 * p1 - 3 * p2 + p3) * s**3)


@dataclass
class Foot:
    """One foot: its initial planted state (x, 0, z, yaw) and its swings in time order."""

    start: np.ndarray
    swings: list[FootSwing] = field(default_factory=list)

    def state(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T,4) state (x, lift, z, yaw) and (T,) planted flag at ``t``."""
        state = np.broadcast_to(self.start, (t.shape[0], 4)).copy()
        planted = np.ones(t.shape[0], bool)
        for sw in self.swings:
            state[t >= sw.t1] = sw.waypoints[-1]
            inside = (t > sw.t0) & (t < sw.t1)
            state[inside] = sw.at(t[inside])
            planted[inside] = False
        return state, planted

    def last(self) -> np.ndarray:
        return self.swings[-1].waypoints[-1] if self.swings else self.start


def plan_steps(moves: list[RootMove], feet: dict[str, Foot], stance: dict[str, np.ndarray]) -> None:
    """Add to ``feet`` the footsteps of every stepping move: each step lands the swinging foot
    at its ``stance`` offset (x, z) from the root half a step ahead in time, and a foot's last
    step of a move lands it at its stance at the move's end."""
    for m in moves:
        if not m.steps:
            continue
        dt = (m.t1 - m.t0) / m.steps
        order = [m.lead, "left" if m.lead == "right" else "right"]
        last_step = {order[(m.steps - 1) % 2]: m.steps - 1, order[(m.steps - 2) % 2]: m.steps - 2}
        for k in range(m.steps):
            side = order[k % 2]
            t_land = m.t0 + (k + 1) * dt
            tau = m.t1 if k == last_step.get(side) else min(t_land + dt / 2, m.t1)
            p, h, _ = root_path([m], m.p0, m.psi0, np.array([tau]))
            c, s = np.cos(h[0]), np.sin(h[0])
            off = stance[side]
            x = p[0, 0] + c * off[0] + s * off[1]
            z = p[0, 1] - s * off[0] + c * off[1]
            target = np.array([x, 0.0, z, h[0]])
            feet[side].swings.append(FootSwing(t_land - dt, t_land, np.stack([feet[side].last(), target])))
