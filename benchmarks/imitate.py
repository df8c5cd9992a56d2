"""Imitation in MuJoCo on CPU: simulated seconds per wall second and wall seconds per tracked
150-frame clip, open-loop PD (the baseline) next to the sampling MPC tracker, same run.

The clip is SYNTHETIC: the first 150 frames (5 s at 30 fps: stand, walk, crouch) of the fixture
generator's hodome suitcase clip, on the generator's synthetic SMPL-X model, with a 20 cm box
resting aside as the scene's object. Termination is switched off so that every run simulates
the whole clip (the episode's own success under the 0.5 m rules is printed beside it).
Goal: a 150-frame clip in <= 60 s on two CPU cores. Run: python benchmarks/imitate.py
"""

from __future__ import annotations

import argparse
import tempfile
import time

import mujoco
import numpy as np

from pipeline.sim.episode import OpenLoopPD, run_episode, substeps
from pipeline.sim.metrics import Limits, score
from pipeline.sim.mpc import PredictiveSampling
from pipeline.sim.reference import build_reference
from pipeline.sim.scene import clip_scene
from pipeline.synth.bodies import write_body_models
from pipeline.synth.motions import fixture_clips
from schemas.sim import MPCParams, SceneParams

BOX = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.1, 0.1)])
NO_TERMINATION = Limits(body_error=np.inf, object_error=np.inf)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--threads", type=int, default=2, help="mujoco.rollout threads")
    parser.add_argument("--samples", type=int, default=MPCParams().samples)
    parser.add_argument("--horizon", type=int, default=MPCParams().horizon)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as root:
        write_body_models(root)
        spec = next(c for c in fixture_clips("hodome") if "suitcase" in c.name)
        clip = spec.sample(30.0, root)
        n = min(args.frames, clip.n_frames)
        frames = {"body/transl": clip.transl[:n], "body/global_orient": clip.global_orient[:n],
                  "body/body_pose": clip.body_pose[:n], "object/rotation": np.zeros((n, 3)),
                  "object/translation": np.tile([3.0, 0.1, 0.0], (n, 1))}
        scene = clip_scene(root, clip.body_model, clip.gender, np.asarray(clip.betas), "box", BOX,
                           np.zeros((0, 3), int), SceneParams(), what="synthetic/benchmark")
    model = scene.model
    ref = build_reference(model, scene.skeleton, frames, BOX, contact_distance=0.1)
    clip_s = (n - 1) / 30.0
    print(f"clip: SYNTHETIC hodome suitcase, {n} frames ({clip_s:.2f} s), {clip.body_model}; scene nq {model.nq}, "
          f"nu {model.nu}, timestep {model.opt.timestep:.5f} s ({substeps(model, 30.0)} per control step)")

    data = mujoco.MjData(model)
    data.qpos[:] = ref.qpos[0]
    steps = int(round(clip_s / model.opt.timestep))
    start = time.perf_counter()
    mujoco.mj_step(model, data, nstep=steps)
    raw = time.perf_counter() - start
    print(f"mj_step, one thread: {clip_s / raw:.1f} simulated s per wall s ({raw / steps * 1e6:.0f} us per step)")

    limits = Limits()
    start = time.perf_counter()
    pd = run_episode(model, ref, OpenLoopPD(ref), NO_TERMINATION)
    pd_s = time.perf_counter() - start
    pd_score = score(pd.positions, ref.positions, limits)
    print(f"open-loop PD: {pd_s:.2f} s per {n}-frame clip ({clip_s / pd_s:.1f} simulated s per wall s); "
          f"success {pd_score.success}, frames {pd_score.frames}/{n}, body error {pd_score.body_error_mm:.0f} mm")

    params = MPCParams(samples=args.samples, horizon=args.horizon, threads=args.threads)
    start = time.perf_counter()
    with PredictiveSampling(model, ref, params) as mpc:
        episode = run_episode(model, ref, mpc, NO_TERMINATION)
    mpc_s = time.perf_counter() - start
    rolled = sum(min(params.horizon, n - 1 - t) for t in range(n - 1)) * params.samples / 30.0
    s = score(episode.positions, ref.positions, limits)
    print(f"MPC ({params.samples} samples x {params.horizon} steps, {params.threads} threads): {mpc_s:.1f} s per "
          f"{n}-frame clip ({(rolled + clip_s) / mpc_s:.1f} simulated s per wall s in rollouts, "
          f"{clip_s / mpc_s:.3f} clip s per wall s); success {s.success}, frames {s.frames}/{n}, "
          f"body error {s.body_error_mm:.0f} mm; goal <= 60 s: {'met' if mpc_s <= 60 else 'missed'}")


if __name__ == "__main__":
    main()
