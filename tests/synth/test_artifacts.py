"""Injected artifacts: recorded magnitudes that measure back out of the clip geometry."""

from __future__ import annotations

import dataclasses

import igl
import numpy as np
import pytest

from pipeline.synth.artifacts import ARTIFACT_PROFILES, contact_weight, inject_artifacts
from pipeline.synth.motion_rig import rig, rotvec_to_mat
from pipeline.synth.motions import SOURCES, fixture_clips
from pipeline.synth.objects import object_mesh, object_spec
from pipeline.synth.preview import clip_vertices

FIELDS = ("transl", "global_orient", "body_pose", "left_hand_pose", "right_hand_pose", "object_rotation",
          "object_translation")


@pytest.fixture(scope="module")
def box_scene(body_models_root):
    """A two-handed box carry (flat palms on flat faces)."""
    spec = next(c for c in fixture_clips("behave") if c.kind == "carry")
    return spec, spec.sample_scene(30, body_models_root)


@pytest.fixture(scope="module")
def seat_scene(body_models_root):
    spec = next(c for c in fixture_clips("behave") if c.kind == "sit")
    return spec, spec.sample_scene(30, body_models_root)


def _plateau(scene) -> np.ndarray:
    touching = np.linalg.norm(scene.contact_normal, axis=1) > 0.5
    return np.flatnonzero(contact_weight(touching, scene.clip.fps) >= 1.0)[::8]


def _surface_distance(clip, root, source, frames, vertex_ids) -> np.ndarray:
    """Per frame, the signed distance of the nearest of ``vertex_ids`` to the object (F,)."""
    mesh = object_mesh(source, clip.object_name)
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces, np.int64)
    verts = clip_vertices(clip, root, frames)
    rot = rotvec_to_mat(clip.object_rotation[frames])
    return np.array([igl.signed_distance((verts[k][vertex_ids] - clip.object_translation[t]) @ rot[k], v, f)[0].min()
                     for k, t in enumerate(frames)])


def test_contact_weight_ramps_and_plateaus():
    mask = np.zeros(40, bool)
    mask[5:30] = True
    w = contact_weight(mask, fps=10.0, ramp_s=0.3)
    assert np.all(w[~mask] == 0) and np.all(w[7:28] == 1.0)
    assert 0 < w[5] < w[6] < 1 and 0 < w[29] < w[28] < 1


@pytest.mark.parametrize(("key", "distance", "sign"), [("gap_m", 0.03, 1.0), ("penetration_m", 0.02, -1.0)])
def test_hand_gap_and_penetration_measure_as_injected(box_scene, body_models_root, key, distance, sign):
    spec, scene = box_scene
    clean = scene.clip
    hand = rig(body_models_root, clean.body_model, clean.gender, clean.betas).hand_vertices["right"]
    frames = _plateau(scene)
    dirty = inject_artifacts(clean, {key: distance}, seed=0, contacts=scene)
    before = _surface_distance(clean, body_models_root, spec.source, frames, hand)
    after = _surface_distance(dirty, body_models_root, spec.source, frames, hand)
    change = after - before
    name = "hand_object_gap_m" if key == "gap_m" else "penetration_m"
    print(f"{key} injected {distance * 100:.1f} cm: right hand-surface distance changed by "
          f"{change.mean() * 100:.2f} cm (min {change.min() * 100:.2f}, max {change.max() * 100:.2f}) "
          f"over {frames.size} contact frames")
    assert dirty.artifacts == {name: distance}
    assert np.allclose(change, sign * distance, atol=0.002), f"measured {change} for injected {sign * distance}"


def test_seat_penetration_measures_as_injected(seat_scene, body_models_root):
    spec, scene = seat_scene
    clip = scene.clip
    frames = _plateau(scene)
    # the body points over the seat's inner part (away from its edges, where a signed
    # distance measures to the edge instead of the top)
    seat = object_spec(spec.source, clip.object_name)
    seat_y, rear, front = seat.seat
    half = 0.5 * np.ptp(seat.mesh.vertices[:, 0])
    verts = clip_vertices(clip, body_models_root, frames[:1])[0]
    local = (verts - clip.object_translation[frames[0]]) @ rotvec_to_mat(clip.object_rotation[frames[0]])
    inner = np.flatnonzero((np.abs(local[:, 0]) < half - 0.05) & (local[:, 2] > rear + 0.05)
                           & (local[:, 2] < front - 0.05) & (local[:, 1] < seat_y + 0.05))
    assert inner.size, "nobody sits on the seat"
    # (less than half the 4 cm seat: deeper, the nearest surface is the seat's underside)
    dirty = inject_artifacts(clip, {"penetration_m": 0.015}, seed=0, contacts=scene)
    before = _surface_distance(clip, body_models_root, spec.source, frames, inner)
    after = _surface_distance(dirty, body_models_root, spec.source, frames, inner)
    print(f"seat penetration injected 1.5 cm: the body over the seat measured {-(after - before).mean() * 100:.2f} "
          f"cm deeper ({inner.size} vertices, clean distance {before.mean() * 100:.2f} cm)")
    assert np.allclose(after - before, -0.015, atol=0.002)


def test_jitter_has_the_recorded_spread(box_scene):
    clean = box_scene[1].clip
    spec = {"jitter": {"pose_std_rad": 0.02, "transl_std_m": 0.005, "object_transl_std_m": 0.004}}
    dirty = inject_artifacts(clean, spec, seed=3)
    pose = np.concatenate([(dirty.body_pose - clean.body_pose).ravel(), (dirty.global_orient - clean.global_orient).ravel()])
    transl = (dirty.transl - clean.transl).ravel()
    obj = (dirty.object_translation - clean.object_translation).ravel()
    print(f"jitter recorded 0.02 rad / 5 mm / 4 mm, measured {pose.std():.4f} rad / {transl.std() * 1e3:.2f} mm / "
          f"{obj.std() * 1e3:.2f} mm")
    assert dirty.artifacts == {"jitter_pose_std_rad": 0.02, "jitter_transl_std_m": 0.005,
                               "jitter_object_transl_std_m": 0.004}
    assert abs(pose.std() - 0.02) < 0.001 and abs(transl.std() - 0.005) < 0.0005 and abs(obj.std() - 0.004) < 0.0005
    assert abs(pose.mean()) < 0.001


@pytest.mark.parametrize("mode", ["flat", "missing"])
def test_hands_flattened_or_missing(box_scene, mode):
    clean = box_scene[1].clip
    dirty = inject_artifacts(clean, {"hands": mode}, seed=0)
    assert not dirty.left_hand_pose.any() and not dirty.right_hand_pose.any()
    removed = np.linalg.norm(np.concatenate([clean.left_hand_pose, clean.right_hand_pose], axis=1), axis=2).mean()
    assert dirty.artifacts == {f"{mode}_hands": 1.0, f"{mode}_hands_mean_angle_rad": pytest.approx(removed)}
    assert removed > 0.05 and np.array_equal(dirty.body_pose, clean.body_pose)


def test_clean_clip_is_kept_and_seeds_decide(box_scene):
    spec, scene = box_scene
    clean = scene.clip
    before = {k: getattr(clean, k).copy() for k in FIELDS}
    profile = ARTIFACT_PROFILES["behave"]
    a = inject_artifacts(clean, profile, seed=5, contacts=scene)
    b = inject_artifacts(clean, profile, seed=5, contacts=scene)
    c = inject_artifacts(clean, profile, seed=6, contacts=scene)
    assert all(np.array_equal(getattr(clean, k), before[k]) for k in FIELDS) and clean.artifacts == {}
    assert all(np.array_equal(getattr(a, k), getattr(b, k)) for k in FIELDS)
    assert not np.array_equal(a.body_pose, c.body_pose)
    assert a.artifacts == b.artifacts and a.n_frames == clean.n_frames


@pytest.mark.parametrize("source", SOURCES)
def test_every_source_has_a_profile_that_applies(source, body_models_root):
    spec = fixture_clips(source)[0]
    scene = spec.sample_scene(30, body_models_root)
    profile = ARTIFACT_PROFILES[source]
    dirty = inject_artifacts(scene.clip, profile, seed=0, contacts=scene)
    touches = bool(np.linalg.norm(scene.contact_normal, axis=1).max() > 0.5)
    expected = set()
    if "hands" in profile:
        expected |= {f"{profile['hands']}_hands", f"{profile['hands']}_hands_mean_angle_rad"}
    if touches:
        expected |= {"hand_object_gap_m"} if "gap_m" in profile else set()
        expected |= {"penetration_m"} if "penetration_m" in profile else set()
    expected |= {f"jitter_{k}" for k in profile.get("jitter", {})}
    assert set(dirty.artifacts) == expected, f"{source}: recorded {sorted(dirty.artifacts)}"


def test_bad_specs_are_refused(box_scene):
    clean = box_scene[1].clip
    with pytest.raises(ValueError, match="unknown keys"):
        inject_artifacts(clean, {"noise": 1.0}, seed=0)
    with pytest.raises(ValueError, match="contacts"):
        inject_artifacts(clean, {"gap_m": 0.01}, seed=0)
    with pytest.raises(ValueError, match="hands"):
        inject_artifacts(clean, {"hands": "fist"}, seed=0)
    short = dataclasses.replace(box_scene[1], contact_normal=box_scene[1].contact_normal[:10])
    with pytest.raises(ValueError, match="frames"):
        inject_artifacts(clean, {"gap_m": 0.01}, seed=0, contacts=short)
