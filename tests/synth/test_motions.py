"""The SYNTHETIC interaction library: plausible, deterministic, sampled at any frame rate.

The physical checks pose every fixture clip through smplx with the synthetic body models
and measure: the holding hands' distance to the object surface, the planted feet's
motion per frame at 30 fps, the body's lowest vertex, and where the object rests.
"""

from __future__ import annotations

import dataclasses

import igl
import numpy as np
import pytest

from pipeline.synth import motion_rig, motions
from pipeline.synth.motion_rig import SIDES, rig, rotvec_to_mat
from pipeline.synth.motions import ACTIONS, SOURCES, ClipSpec, fixture_clips
from pipeline.synth.objects import object_mesh
from pipeline.synth.preview import clip_vertices

CONTACT_M = 0.01       # holding hands within this of the object surface (either side)
FOOT_SLIDE_M = 0.01    # planted feet move less than this per frame at 30 fps
FPS = 30.0
SHARED = ("grab", "behave", "omomo")  # checked by default; the rest under -m slow


def _mesh_arrays(source: str, name: str):
    mesh = object_mesh(source, name)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces, np.int64)


def _signed_distance(points: np.ndarray, clip, frame: int, mesh) -> np.ndarray:
    """Signed distance (N,) of world points to the clip's object at ``frame`` (negative inside)."""
    rot = rotvec_to_mat(clip.object_rotation[frame])
    return igl.signed_distance((points - clip.object_translation[frame]) @ rot, *mesh)[0]


def physical_figures(spec: ClipSpec, root) -> dict[str, float]:
    """Max hand-surface distance while holding, max planted-foot motion per frame (and, as
    a check on that measure, max swinging-foot motion), lowest body vertex, object rest
    height error when not held."""
    scene = spec.sample_scene(FPS, root)
    clip = scene.clip
    body = rig(root, clip.body_model, clip.gender, clip.betas)
    mesh = _mesh_arrays(spec.source, spec.object)
    figures = {"hand_surface_m": 0.0, "foot_slide_m": 0.0, "lowest_vertex_m": np.inf, "rest_error_m": 0.0,
               "swing_foot_m": 0.0}
    held = np.flatnonzero(scene.holding.any(axis=1))[::5]
    pairs = np.flatnonzero(np.ones(clip.n_frames - 1, bool))[::6]
    frames = np.unique(np.r_[held, pairs, pairs + 1, np.arange(0, clip.n_frames, 10)])
    verts = dict(zip(frames, clip_vertices(clip, root, frames), strict=True))
    for t in held:
        for k, side in enumerate(SIDES):
            if scene.holding[t, k]:
                sd = _signed_distance(verts[t][body.hand_vertices[side]], clip, t, mesh)
                figures["hand_surface_m"] = max(figures["hand_surface_m"], abs(sd.min()))
    for k, side in enumerate(SIDES):
        ids = body.foot_vertices[side]
        sole = ids[body.vertices[ids, 1] < body.floor + 0.02]
        for t in pairs:
            step = np.linalg.norm(verts[t + 1][sole] - verts[t][sole], axis=1).max()
            key = "foot_slide_m" if scene.planted[t, k] and scene.planted[t + 1, k] else "swing_foot_m"
            figures[key] = max(figures[key], step)
    figures["lowest_vertex_m"] = min(v[:, 1].min() for v in verts.values())
    free = np.flatnonzero(~scene.holding.any(axis=1))
    if free.size:
        rot = rotvec_to_mat(clip.object_rotation[free])
        low = (np.einsum("tij,vj->tvi", rot, mesh[0]) + clip.object_translation[free, None])[:, :, 1].min(axis=1)
        floor = 0.0 if scene.support is None else low.min()  # a table top: flat, whatever its height
        figures["rest_error_m"] = float(np.abs(low - floor).max())
        if scene.support is not None:
            table = object_mesh(spec.source, scene.support[0])
            top = (table.vertices @ rotvec_to_mat(scene.support[1]).T + scene.support[2])[:, 1].max()
            figures["rest_error_m"] = float(np.abs(low - top).max())
    return figures


# ---------------------------------------------------------------- the library


@pytest.mark.parametrize("source", SOURCES)
def test_fixture_library_per_source(source):
    clips = fixture_clips(source)
    assert 2 <= len(clips) <= 3
    names = [c.name for c in clips]
    assert len(set(names)) == len(names), f"{source}: duplicate clip names {names}"
    for c in clips:
        frames = c.n_frames(FPS)
        assert 100 <= frames <= 400, f"{c.name}: {frames} frames at 30 fps"
        assert c.action in ACTIONS
        assert c.text.startswith("A person") and c.text.endswith("."), c.text
        assert c.body_model == motions.SOURCE_BODY_MODEL[source]
        assert len(c.betas) == 16 and np.abs(c.betas).max() > 0.05
        if c.body_model == "smplh":
            assert not np.any(c.betas[10:]), "SMPL-H clips use 10 shape coefficients"
    assert len({c.text for c in clips}) == len(clips), f"{source}: clips share a text"


def test_scale_multiplies_and_seed_varies():
    base = fixture_clips("behave")
    assert len(fixture_clips("behave", scale=3)) == 3 * len(base)
    assert len({c.name for c in fixture_clips("behave", scale=3)}) == 3 * len(base)
    assert fixture_clips("behave", seed=0) == base
    other = fixture_clips("behave", seed=1)
    assert [c.name for c in other] == [c.name for c in base] and other != base
    kinds = {c.kind for s in SOURCES for c in fixture_clips(s)}
    assert {"carry", "lift", "push", "carry_handle", "sit", "kick", "swing", "exercise", "drink"} <= kinds


def test_spec_is_checked():
    spec = fixture_clips("grab")[0]
    with pytest.raises(ValueError, match="duration"):
        dataclasses.replace(spec, duration=spec.duration + 1.0)
    with pytest.raises(ValueError, match="action"):
        dataclasses.replace(spec, action="Dance")


# ---------------------------------------------------------------- physical plausibility


def _check_physical(source, root):
    for spec in fixture_clips(source):
        f = physical_figures(spec, root)
        print(f"{source}/{spec.name} [{spec.kind}]: holding hand to surface max {f['hand_surface_m'] * 1e3:.2f} mm, "
              f"planted foot max {f['foot_slide_m'] * 1e3:.3f} mm/frame (swinging {f['swing_foot_m'] * 1e3:.0f}), "
              f"lowest vertex "
              f"{f['lowest_vertex_m'] * 1e3:.2f} mm, free object off its support {f['rest_error_m'] * 1e3:.2f} mm")
        assert f["hand_surface_m"] < CONTACT_M, f"{spec.name}: holding hand {f['hand_surface_m']:.4f} m off the surface"
        assert f["foot_slide_m"] < FOOT_SLIDE_M, f"{spec.name}: planted foot moved {f['foot_slide_m']:.4f} m/frame"
        if any(name in dict(spec.phases) for name in ("approach", "walk", "turn", "kick")):
            assert f["swing_foot_m"] > FOOT_SLIDE_M, f"{spec.name}: the feet never move ({f['swing_foot_m']:.4f} m)"
        assert -0.002 < f["lowest_vertex_m"] < 0.005, f"{spec.name}: lowest vertex at {f['lowest_vertex_m']:.4f} m"
        assert f["rest_error_m"] < 0.002, f"{spec.name}: free object {f['rest_error_m']:.4f} m off its support"


@pytest.mark.parametrize("source", SHARED)
def test_clean_clips_are_physical(source, body_models_root):
    _check_physical(source, body_models_root)


@pytest.mark.slow
@pytest.mark.parametrize("source", [s for s in SOURCES if s not in SHARED])
def test_clean_clips_are_physical_all_sources(source, body_models_root):
    _check_physical(source, body_models_root)


def test_hands_close_when_grasping(body_models_root):
    spec = next(c for c in fixture_clips("grab") if c.kind == "drink")
    scene = spec.sample_scene(FPS, body_models_root)
    holding = scene.holding[:, 1]
    curl = np.linalg.norm(scene.clip.right_hand_pose, axis=2).mean(axis=1)
    assert curl[holding].mean() > 1.5 * curl[~holding].mean(), "the right hand does not close round the mug"


# ---------------------------------------------------------------- time


def test_rates_agree_at_shared_times(body_models_root):
    spec = next(c for c in fixture_clips("behave") if c.kind == "carry")
    fast, slow, ten = (spec.sample(fps, body_models_root) for fps in (120, 30, 10))
    assert abs(fast.n_frames / 120 - slow.n_frames / 30) <= 1 / 30 and fast.fps == 120
    shared = min(slow.n_frames, (fast.n_frames + 3) // 4)
    for field in ("transl", "global_orient", "body_pose", "right_hand_pose", "object_rotation", "object_translation"):
        a, b = getattr(fast, field)[::4][:shared], getattr(slow, field)[:shared]
        assert np.allclose(a, b, atol=1e-9), f"{field}: 120 and 30 fps differ by {np.abs(a - b).max()}"
    shared = min(ten.n_frames, (slow.n_frames + 2) // 3)
    assert np.allclose(slow.object_translation[::3][:shared], ten.object_translation[:shared], atol=1e-9)


def test_sampling_is_deterministic(body_models_root):
    spec = fixture_clips("omomo")[0]
    first = spec.sample(FPS, body_models_root)
    motions._plan.cache_clear()
    motion_rig._rig.cache_clear()
    again = fixture_clips("omomo")[0].sample(FPS, body_models_root)
    for field in ("transl", "body_pose", "left_hand_pose", "object_translation", "object_rotation", "betas"):
        assert np.array_equal(getattr(first, field), getattr(again, field)), f"{field} differs between runs"
    assert (first.text, first.action, first.artifacts) == (again.text, again.action, {})


# ---------------------------------------------------------------- a clean truth: no body inside the object


@pytest.mark.parametrize("source", ("omomo", "imhd"))
def test_the_body_off_the_hands_stays_out_of_the_object(source, body_models_root):
    """The clean truth must be clean: knees, forearms, hips clear of boxes and dumbbells
    (these sources' kinds once sank the body 18-31 mm into them)."""
    from pipeline.synth.motion_clearance import CHECK_FPS, MAX_BODY_DEPTH_M, body_depth
    from pipeline.synth.motion_plan import evaluate

    for spec in fixture_clips(source):
        plan = spec.plan(body_models_root)
        frames = evaluate(plan, np.arange(0.0, spec.duration, 0.5 / CHECK_FPS))  # twice the build's check rate
        depth = body_depth(plan.rig, frames, *_mesh_arrays(source, spec.object))
        print(f"{source}/{spec.name} [{spec.kind}]: body off the hands at most {depth.max() * 1e3:.2f} mm inside")
        assert depth.max() <= MAX_BODY_DEPTH_M + 0.001, f"{spec.name}: {depth.max() * 1e3:.1f} mm inside at " \
                                                        f"t = {frames.t[np.argmax(depth)]:.2f} s"


def test_body_depth_measures_an_object_put_inside_the_body(body_models_root):
    from pipeline.synth.motion_clearance import body_depth
    from pipeline.synth.motion_plan import evaluate

    spec = fixture_clips("omomo")[2]  # the small box, held in front
    plan = spec.plan(body_models_root)
    frames = evaluate(plan, np.array([0.0, spec.duration / 2]))
    mesh = _mesh_arrays("omomo", spec.object)
    assert body_depth(plan.rig, frames, *mesh)[0] == 0.0  # resting on the floor before the lift
    pelvis = frames.transl + plan.rig.joints[0] - mesh[0].mean(axis=0)  # the box's centre at the pelvis
    inside = dataclasses.replace(frames, obj_rot=np.broadcast_to(np.eye(3), (2, 3, 3)).copy(), obj_pos=pelvis)
    assert (body_depth(plan.rig, inside, *mesh) > 0.05).all()


def test_a_kind_that_cannot_make_room_is_refused(body_models_root, monkeypatch):
    from pipeline.synth import motion_kinds

    monkeypatch.setattr(motion_kinds, "MAX_BODY_DEPTH_M", -1.0)  # no placement can clear this
    monkeypatch.setattr(motion_kinds, "CLEARANCE_STEPS", 2)
    spec = fixture_clips("omomo")[2]
    body = rig(body_models_root, spec.body_model, spec.gender, np.asarray(spec.betas))
    with pytest.raises(RuntimeError, match=r"lift with omomo/smallbox: the body sinks .* mm into the object at best "
                                           r"over \d+ placements"):
        motion_kinds.build(spec.kind, body, spec.source, spec.object, spec.phases, dict(spec.params))


def test_a_drink_at_the_table_makes_room_for_the_face(body_models_root):
    """GRAB's third repeat of the mug drink (scale >= 3, seed 0) once stopped the generator:
    the cup at the mouth sank its subject's face 3.5 mm into it, and table-top kinds had one
    placement. They step the held object forward now, as the roomy kinds do."""
    from pipeline.synth.motion_clearance import CHECK_FPS, MAX_BODY_DEPTH_M, body_depth
    from pipeline.synth.motion_plan import evaluate

    spec = next(s for s in fixture_clips("grab", scale=3) if s.name.startswith("mug_drink") and s.name.endswith("_3"))
    plan = spec.plan(body_models_root)
    frames = evaluate(plan, np.arange(0.0, spec.duration, 1.0 / CHECK_FPS))
    assert body_depth(plan.rig, frames, *_mesh_arrays("grab", spec.object)).max() <= MAX_BODY_DEPTH_M
