"""Seconds per 300-frame SMPL-X clip for correction (full body + hands) and augmentation.

On the toolkit's SYNTHETIC SMPL-X model and a SYNTHETIC fixture clip (OMOMO-style
large-box carry, both hands, walking; sampled to 300 frames at 30 fps) with BEHAVE-like
artifacts injected (jitter, flat hands, the box sunk into the hands), default iterations,
on ``--threads`` CPU threads. Next to it, in the same run, a naive loop that poses the
body with smplx's full forward pass (all 10,475 vertices) in every iteration and takes the
same losses over the full mesh: it is timed for a few iterations per step and
extrapolated to the default iterations (the output says so). The hand step's penetration
and contact terms take every hand vertex, in the fast runs as in the naive one. Peak memory is the process's
maximum resident set after the fast runs (before the naive loop). Goals: <= 30 s per clip
correction, <= 20 s augmentation, >= 5x the naive loop, peak <= 4 GB.
"""

from __future__ import annotations

import argparse
import contextlib
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

import pipeline.optim.augment as augment_module
import pipeline.optim.full_body as full_body_module
import pipeline.optim.hands as hands_module
from pipeline.body.models import body_layer
from pipeline.body.skinning import SubsetSkinner
from pipeline.geometry.bps import bps_basis
from pipeline.geometry.frames import object_frame
from pipeline.geometry.rotations import matrix_to_axis_angle
from pipeline.objects.assets import AssetConfig, compute_assets
from pipeline.optim.augment import augment_clip
from pipeline.optim.correct import correct_clip
from pipeline.optim.hand_limits import estimate_hand_limits
from pipeline.optim.hands import hand_surface
from pipeline.quality.surface import hand_joint_ids
from pipeline.synth.artifacts import ARTIFACT_PROFILES, inject_artifacts
from pipeline.synth.bodies import write_body_models
from pipeline.synth.motions import fixture_clips
from pipeline.synth.objects import object_mesh
from schemas.optim import AugmentParams, CorrectParams

N_FRAMES = 300
INTERACT_X_HOURS = 30.7


def synthetic_clip(root: Path):
    """(frames, betas, layer, assets) of a 300-frame SMPL-X carry clip with artifacts."""
    spec = next(s for s in fixture_clips("omomo") if s.kind == "carry")
    fps = 30.0 * (N_FRAMES + 2) / spec.n_frames(30.0)  # slowed so the clip spans 300 frames
    scene = spec.sample_scene(fps, root)
    artifacts = {**ARTIFACT_PROFILES["behave"], "penetration_m": 0.02}
    clip = inject_artifacts(scene.clip, artifacts, seed=0, contacts=scene)
    frames = {
        "body/transl": clip.transl, "body/global_orient": clip.global_orient, "body/body_pose": clip.body_pose,
        "body/left_hand_pose": clip.left_hand_pose, "body/right_hand_pose": clip.right_hand_pose,
        "object/rotation": clip.object_rotation, "object/translation": clip.object_translation,
    }
    frames = {k: np.asarray(v[:N_FRAMES], dtype=np.float32) for k, v in frames.items()}
    layer = body_layer(root, "smplx", clip.gender, num_betas=16)
    mesh = object_mesh("omomo", spec.object)
    assets = compute_assets(np.asarray(mesh.vertices), np.asarray(mesh.faces), bps_basis(64, seed=0).double().numpy(),
                            AssetConfig(bps_dense_points=2000), spec.object)
    return frames, np.asarray(clip.betas, dtype=np.float32), layer, assets


def grab_hand_limits(root: Path):
    """The hand step's prior as the hand-limits stage estimates it, from the clean hands of
    the SYNTHETIC GRAB fixture clips."""
    clips = [spec.sample(30.0, root) for spec in fixture_clips("grab")]
    return estimate_hand_limits(np.concatenate([c.left_hand_pose for c in clips]),
                                np.concatenate([c.right_hand_pose for c in clips]),
                                source="SYNTHETIC: GRAB fixture clips")


# ------------------------------------------------------------------ the naive baseline


class _RecordingSkinner(SubsetSkinner):
    """A SubsetSkinner that remembers its layer and vertex ids, for the naive stand-ins."""

    def __init__(self, layer, vertex_ids):
        super().__init__(layer, vertex_ids)
        self.layer, self.ids = layer, torch.as_tensor(np.asarray(vertex_ids))


def _smplx_full_pass(layer, betas: torch.Tensor, rotations: torch.Tensor, transl: torch.Tensor):
    """smplx's forward pass on every vertex (axis-angle in, as smplx.SMPLX takes it) from
    local rotations (N,55,3,3)."""
    n = rotations.shape[0]
    aa = matrix_to_axis_angle(rotations)
    left, right = hand_joint_ids(rotations.shape[1])
    out = layer(betas=betas.reshape(1, -1).expand(n, -1), global_orient=aa[:, 0], body_pose=aa[:, 1:22].reshape(n, -1),
                jaw_pose=aa[:, 22], leye_pose=aa[:, 23], reye_pose=aa[:, 24],
                left_hand_pose=aa[:, left].reshape(n, -1), right_hand_pose=aa[:, right].reshape(n, -1), transl=transl,
                expression=torch.zeros(n, layer.num_expression_coeffs))
    return out.vertices, out.joints[:, : rotations.shape[1]]


class NaiveSkinning(torch.nn.Module):
    """Stand-in for FixedShapeSkinning: the full pass, then the subset's rows."""

    def __init__(self, skinner: _RecordingSkinner, betas: torch.Tensor):
        super().__init__()
        self.layer, self.ids, self.betas = skinner.layer, skinner.ids, betas

    def forward(self, rotations, transl):
        verts, joints = _smplx_full_pass(self.layer, self.betas, rotations, transl)
        return verts[:, self.ids], joints


class NaiveHands(torch.nn.Module):
    """Stand-in for HandSkinning: the full pass with new finger rotations."""

    def __init__(self, skinner: _RecordingSkinner, betas, body_rotations, transl, object_pose=None):
        super().__init__()
        self.layer, self.ids, self.betas = skinner.layer, skinner.ids, betas
        self.body, self.transl, self.object_pose = body_rotations, transl, object_pose
        left, right = hand_joint_ids(body_rotations.shape[1])
        self.fingers = left + right

    def forward(self, finger_rotations):
        rotations = self.body.clone()
        rotations[:, self.fingers] = finger_rotations
        verts = _smplx_full_pass(self.layer, self.betas, rotations, self.transl)[0][:, self.ids]
        # the naive way into the object's frame: every vertex, every iteration
        return verts if self.object_pose is None else object_frame(verts, *self.object_pose)


@contextlib.contextmanager
def naive_body_model():
    """Every optimisation step poses the body with smplx's full forward pass."""
    saved = [(m, name, getattr(m, name)) for m, name in (
        (full_body_module, "FixedShapeSkinning"), (full_body_module, "SubsetSkinner"),
        (hands_module, "HandSkinning"), (hands_module, "SubsetSkinner"),
        (augment_module, "FixedShapeSkinning"), (augment_module, "SubsetSkinner"))]
    full_body_module.FixedShapeSkinning = augment_module.FixedShapeSkinning = NaiveSkinning
    hands_module.HandSkinning = NaiveHands
    full_body_module.SubsetSkinner = hands_module.SubsetSkinner = augment_module.SubsetSkinner = _RecordingSkinner
    try:
        yield
    finally:
        for module, name, value in saved:
            setattr(module, name, value)


# ------------------------------------------------------------------ timing


def _timed(fn) -> tuple[float, dict]:
    start = time.perf_counter()
    _, report = fn()
    return time.perf_counter() - start, report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--naive-iterations", type=int, default=3, help="iterations per step timed in the naive loop")
    ap.add_argument("--repeats", type=int, default=2, help="fast runs per figure (the best is reported)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    root = Path(tempfile.mkdtemp(prefix="interact-bench-bodies-"))
    write_body_models(root)
    frames, betas, layer, assets = synthetic_clip(root)
    limits = grab_hand_limits(root)
    correct, augment = CorrectParams(), AugmentParams()
    full_mesh = dict(surface_vertices=20000, body_hand_vertices=None)

    fast_correct = min((_timed(lambda: correct_clip(frames, betas, layer, assets, correct, limits))
                        for _ in range(args.repeats)), key=lambda x: x[0])
    fast_augment = min((_timed(lambda: augment_clip(frames, betas, layer, assets, augment, seed=0))
                        for _ in range(args.repeats)), key=lambda x: x[0])
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    c_report, a_report = fast_correct[1], fast_augment[1]

    # naive: per-iteration cost of each step from two short runs, so set-up cancels
    k = args.naive_iterations

    def naive_correct(body, hand):
        params = CorrectParams(body_iterations=body, hand_iterations=hand, **full_mesh)
        return _timed(lambda: correct_clip(frames, betas, layer, assets, params, limits))

    with naive_body_model():
        b1, bk = naive_correct(1, 0)[1], naive_correct(1 + k, 0)[1]
        h1, hk = naive_correct(0, 1)[1], naive_correct(0, 1 + k)[1]
        a1 = _timed(lambda: augment_clip(frames, betas, layer, assets, AugmentParams(iterations=1, hand_vertices=None),
                                         seed=0))
        ak = _timed(lambda: augment_clip(frames, betas, layer, assets,
                                         AugmentParams(iterations=1 + k, hand_vertices=None), seed=0))
    naive_body_it = (bk["body_seconds"] - b1["body_seconds"]) / k
    naive_hand_it = (hk["hand_seconds"] - h1["hand_seconds"]) / k
    naive_aug_it = (ak[0] - a1[0]) / k
    naive_correct_s = (b1["body_seconds"] - naive_body_it) + correct.body_iterations * naive_body_it \
        + (h1["hand_seconds"] - naive_hand_it) + correct.hand_iterations * naive_hand_it \
        + (c_report["seconds"] - c_report["body_seconds"] - c_report["hand_seconds"])
    naive_augment_s = (a1[0] - naive_aug_it) + augment.iterations * naive_aug_it

    clips = INTERACT_X_HOURS * 3600 * 30 / N_FRAMES
    per_clip = fast_correct[0] + fast_augment[0]
    print(f"SYNTHETIC SMPL-X model, {N_FRAMES}-frame SYNTHETIC carry clip with artifacts, {args.threads} CPU threads, "
          f"torch {torch.__version__}")
    print(f"correction (full body {correct.body_iterations} it + hands {correct.hand_iterations} it on every hand "
          f"vertex, {hand_surface(layer).ids.size} of them) "
          f"{fast_correct[0]:7.1f} s/clip  (goal <= 30)  [full body {c_report['body_seconds']:.1f} s, hands "
          f"{c_report['hand_seconds']:.1f} s]")
    print(f"augmentation ({augment.iterations} it)                         {fast_augment[0]:7.1f} s/clip  (goal <= 20)"
          f"  [status {a_report['status']}, align error {a_report['align_error']:.3f}]")
    print(f"naive loop, smplx full forward pass + full-mesh losses every iteration, EXTRAPOLATED from {k} timed "
          f"iterations per step: correction {naive_correct_s:7.1f} s/clip, augmentation {naive_augment_s:7.1f} s/clip")
    print(f"  per iteration naive / fast: full body {naive_body_it * 1000:.0f} / "
          f"{c_report['body_seconds'] / correct.body_iterations * 1000:.0f} ms, hands {naive_hand_it * 1000:.0f} / "
          f"{c_report['hand_seconds'] / correct.hand_iterations * 1000:.0f} ms, augmentation "
          f"{naive_aug_it * 1000:.0f} ms")
    print(f"speed-up: correction {naive_correct_s / fast_correct[0]:5.1f}x, augmentation "
          f"{naive_augment_s / fast_augment[0]:5.1f}x  (goal >= 5x)")
    print(f"peak memory (max RSS of the fast runs) {peak_mb:7.0f} MB  (goal <= 4096)")
    print(f"figures: penetration {c_report['before_penetration_m']:.4f} -> {c_report['after_penetration_m']:.4f} m, "
          f"contact ratio {c_report['before_contact_ratio']:.4f} -> {c_report['after_contact_ratio']:.4f}, "
          f"jitter {c_report['before_jitter_joints']:.1f} -> {c_report['after_jitter_joints']:.1f} m/s^2, object jitter "
          f"{c_report['before_jitter_object']:.2f} -> {c_report['after_jitter_object']:.2f} m/s^2")
    print(f"InterAct-X: {INTERACT_X_HOURS} h = {clips:,.0f} clips of {N_FRAMES} frames; correction + augmentation "
          f"{per_clip:.1f} s/clip -> {clips * per_clip / 3600:,.1f} h on one {args.threads}-thread worker = "
          f"{clips * per_clip * args.threads / 3600:,.1f} CPU-hours")


if __name__ == "__main__":
    main()
