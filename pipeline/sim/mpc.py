"""Sampling-based model-predictive tracking (MuJoCo MPC's "predictive sampling") on CPU threads:
at each control step perturb the nominal PD-target offsets over a short horizon, roll every
candidate out with `mujoco.rollout`, keep the cheapest by a body + object + contact tracking
cost, apply its first step and shift it into the next step's nominal. The hands' adhesion is held
at the reference's contact indicator in every candidate."""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import rollout

from pipeline.sim.episode import substeps
from pipeline.sim.mjcf import N_HINGE_ACTUATORS
from pipeline.sim.reference import HANDS, Reference
from pipeline.sim.skeleton import N_BODY
from schemas.sim import MPCParams


def tracking_cost(predicted: np.ndarray, reference: np.ndarray, contact: np.ndarray,
                  params: MPCParams) -> np.ndarray:
    """(K,) summed over the horizon: body_weight x mean squared key-body error + object_weight x
    squared object error + contact_weight x mean squared hand-to-object vector error over the
    hands in reference contact. predicted (K,H,23,3), reference (H,23,3), contact (H,2)."""
    body = ((predicted[:, :, :N_BODY] - reference[:, :N_BODY]) ** 2).sum(-1).mean(-1)
    obj = ((predicted[:, :, N_BODY] - reference[:, N_BODY]) ** 2).sum(-1)
    hands = list(HANDS)
    sim_vec = predicted[:, :, hands] - predicted[:, :, N_BODY, None]
    ref_vec = reference[:, hands] - reference[:, N_BODY, None]
    gap = ((sim_vec - ref_vec) ** 2).sum(-1)  # (K,H,2)
    inter = (gap * contact).sum(-1) / np.maximum(contact.sum(-1), 1)
    total = params.body_weight * body + params.object_weight * obj + params.contact_weight * inter
    return total.sum(-1)


class PredictiveSampling:
    """The MPC tracker of one reference in one compiled scene (`Controller`). ``close`` (or a
    ``with`` block) ends its rollout threads."""

    def __init__(self, model: mujoco.MjModel, reference: Reference, params: MPCParams):
        self.model, self.reference, self.params = model, reference, params
        self.n_sub = substeps(model, reference.fps)
        self.rng = np.random.default_rng(params.seed)
        self.nominal = np.zeros((params.horizon, model.nu))
        self.lo, self.hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
        self.pool = rollout.Rollout(nthread=params.threads)
        self.datas = [mujoco.MjData(model) for _ in range(params.threads)]
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state = np.empty(mujoco.mj_stateSize(model, self.spec))

    def __enter__(self) -> PredictiveSampling:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def close(self) -> None:
        self.pool.close()

    def candidates(self, horizon: int) -> np.ndarray:
        """(K,horizon,nu) control offsets: the nominal, no offset at all, and K-2 perturbations of
        the PD targets (the adhesion columns stay 0: grip is the reference's)."""
        k = self.params.samples
        nominal = self.nominal[:horizon]
        knots = min(self.params.knots, horizon)
        noise = self.rng.standard_normal((max(k - 2, 0), knots, self.model.nu)) * self.params.noise
        if knots < horizon:  # smooth perturbations: linear between knots spread over the horizon
            at = np.linspace(0, knots - 1, horizon)
            lo = np.floor(at).astype(int)
            hi = np.minimum(lo + 1, knots - 1)
            w = (at - lo)[None, :, None]
            noise = noise[:, lo] * (1 - w) + noise[:, hi] * w
        noise[..., N_HINGE_ACTUATORS:] = 0.0  # the grip follows the reference's contacts, never sampled
        return np.concatenate([nominal[None], np.zeros((1, horizon, self.model.nu)), nominal + noise])[:k]

    def control(self, data: mujoco.MjData, step: int) -> np.ndarray:
        ref = self.reference
        horizon = min(self.params.horizon, ref.n_frames - 1 - step)
        frames = slice(step + 1, step + 1 + horizon)
        offsets = self.candidates(horizon)
        targets = np.clip(ref.targets[frames] + offsets, self.lo, self.hi)  # (K,H,nu)
        mujoco.mj_getState(self.model, data, self.state, self.spec)
        ctrl = np.repeat(targets, self.n_sub, axis=1)
        _, sensors = self.pool.rollout(self.model, self.datas, self.state[None], ctrl)
        # a step's sensors are read before its integration: the last substep's reading lags
        # the frame by one timestep (3 ms at 300 Hz), far below the errors scored
        at_frames = sensors[:, self.n_sub - 1::self.n_sub].reshape(len(offsets), horizon, -1, 3)
        cost = tracking_cost(at_frames, ref.positions[frames], ref.contact[frames], self.params)
        best = int(np.argmin(cost))
        chosen = targets[best] - ref.targets[frames]
        self.nominal = np.concatenate([chosen[1:], chosen[-1:], np.zeros((self.params.horizon, self.model.nu))])
        self.nominal = self.nominal[: self.params.horizon]
        return targets[best, 0]
