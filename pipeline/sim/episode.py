"""One tracking episode: start the scene in the reference's first frame, let a controller set
the PD targets at each control step (30 Hz), simulate at the scene's rate, stop on termination
or instability."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from pipeline.sim.metrics import Limits, frame_errors, terminated
from pipeline.sim.reference import Reference, positions_of


class Controller(Protocol):
    def control(self, data: mujoco.MjData, step: int) -> np.ndarray:
        """The controls (nu,) held from frame ``step`` to frame ``step + 1``: PD targets (63), then
        the hands' adhesion (2)."""


@dataclass(frozen=True)
class Episode:
    """targets (K,nu) the controls applied per control step (PD targets, hands' adhesion); positions (K+1,23,3) the
    simulated key-body / object positions at frames 0..K; unstable: why the simulation was
    stopped as diverged (None if it was not)."""

    targets: np.ndarray
    positions: np.ndarray
    unstable: str | None


def substeps(model: mujoco.MjModel, fps: float) -> int:
    """Simulation steps per control step; the scene's timestep must divide 1/fps."""
    n = round(1.0 / (fps * model.opt.timestep))
    if n < 1 or abs(n * model.opt.timestep * fps - 1.0) > 1e-6:
        raise ValueError(f"timestep {model.opt.timestep:g} s does not divide a control step of 1/{fps:g} s; "
                         "set imitate.scene.timestep to 1/(30 k)")
    return n


def start(model: mujoco.MjModel, reference: Reference) -> mujoco.MjData:
    """Scene data in the reference's first frame, moving at its first velocities."""
    data = mujoco.MjData(model)
    data.qpos[:] = reference.qpos[0]
    data.qvel[:] = reference.qvel[0]
    data.ctrl[:] = reference.targets[0]
    mujoco.mj_forward(model, data)
    return data


def instability(model: mujoco.MjModel, data: mujoco.MjData) -> str | None:
    """Why the simulation has diverged, or None."""
    if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
        return f"non-finite state at t = {data.time:.3f} s"
    if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
        return f"MuJoCo reported bad accelerations at t = {data.time:.3f} s"
    if np.abs(data.qvel).max() > 1e3:
        return f"velocities above 1000 (rad or m)/s at t = {data.time:.3f} s"
    return None


def run_episode(model: mujoco.MjModel, reference: Reference, controller: Controller, limits: Limits) -> Episode:
    """Track ``reference`` with ``controller`` until its last frame, a termination or divergence."""
    data = start(model, reference)
    n_sub = substeps(model, reference.fps)
    targets, qpos = [], [data.qpos.copy()]
    reason, scratch = None, mujoco.MjData(model)
    for step in range(reference.n_frames - 1):
        ctrl = controller.control(data, step)
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=n_sub)
        targets.append(np.array(ctrl))
        reason = instability(model, data)
        if reason is not None:
            break
        qpos.append(data.qpos.copy())
        body, obj = frame_errors(positions_of(model, qpos[-1][None], scratch), reference.positions[step + 1][None])
        if terminated(float(body[0]), float(obj[0]), limits):
            break
    return Episode(np.array(targets).reshape(-1, model.nu), positions_of(model, np.array(qpos)), reason)


class OpenLoopPD:
    """The lower bound: the reference's own hinge angles as PD targets and its hand contacts as
    grip, no feedback."""

    def __init__(self, reference: Reference):
        self.reference = reference

    def control(self, data: mujoco.MjData, step: int) -> np.ndarray:
        return self.reference.targets[step + 1]
