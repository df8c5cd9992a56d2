from __future__ import annotations

import numpy as np
import pytest

from pipeline.quality.clip import clip_quality
from pipeline.quality.surface import farthest_points, layer_surface, sample_body_surface
from tests.optim.scenes import with_artifacts


def test_sample_keeps_every_hand_vertex_and_accounts_for_every_mesh_vertex(ball):
    layer = ball.layer
    n_verts = layer.v_template.shape[0]
    s = layer_surface(layer, n_body=1000)
    dominant = layer.lbs_weights.numpy().argmax(axis=1)
    hand_joints = [20, 21, *range(dominant.max() - 29, dominant.max() + 1)]
    assert set(np.flatnonzero(np.isin(dominant, hand_joints))) == set(s.ids[s.hands])
    assert (~s.hands).sum() == 1000
    assert s.n_full == pytest.approx(n_verts)  # Voronoi cells partition the mesh
    assert np.all(np.diff(s.ids) > 0) and s.feet.any() and s.torso.any() and s.forearms.any()
    again = layer_surface(layer, n_body=1000)
    assert np.array_equal(again.ids, s.ids) and np.array_equal(again.weights, s.weights)


def test_farthest_points_spread_over_the_set():
    rng = np.random.default_rng(0)
    points = rng.uniform(size=(2000, 3))
    picked = farthest_points(points, 50)
    assert len(set(picked.tolist())) == 50
    random = rng.choice(2000, 50, replace=False)

    def coverage(ids):
        return np.linalg.norm(points[:, None] - points[ids][None], axis=-1).min(axis=1).max()

    assert coverage(picked) < coverage(random)


def test_hand_samples_carry_cell_weights(ball):
    template = ball.layer.v_template.numpy()
    weights = ball.layer.lbs_weights.numpy()
    s = sample_body_surface(template, weights, n_body=500, n_hand=100)
    assert s.left_hand.sum() == 100 and s.right_hand.sum() == 100
    assert s.weights[s.hands].sum() == pytest.approx(np.isin(weights.argmax(1), [20, 21, *range(25, 55)]).sum())


@pytest.mark.parametrize("artifact", [dict(offset=-0.02), dict(offset=0.03), dict(pose_noise=0.02, flat_hands=True)])
def test_sampled_surface_changes_no_figure_measurably(ball, artifact):
    """The figures over the 1,000-vertex body sample (+ all hand vertices) against the full mesh."""
    clip = with_artifacts(ball, **artifact)
    n_body = ball.layer.v_template.shape[0]  # more than the body has: every vertex, weight 1
    full = clip_quality(clip.frames, clip.betas, clip.layer, clip.assets,
                        surface=layer_surface(clip.layer, n_body=n_body))
    sampled = clip_quality(clip.frames, clip.betas, clip.layer, clip.assets)
    print(f"\n{artifact}: full mesh vs sample "
          + ", ".join(f"{k} {full[k]:.5f}/{sampled[k]:.5f}" for k in full))
    assert abs(full["penetration_m"] - sampled["penetration_m"]) < 0.001
    assert abs(full["contact_ratio"] - sampled["contact_ratio"]) < 0.1 * full["contact_ratio"] + 1e-3
    assert abs(full["hand_object_gap_m"] - sampled["hand_object_gap_m"]) < 1e-6  # every hand vertex kept
    assert full["jitter_joints"] == pytest.approx(sampled["jitter_joints"])
    assert abs(full["self_penetration_m"] - sampled["self_penetration_m"]) < 0.002


def test_sampled_surface_against_the_full_mesh_where_the_trunk_touches(box_smplh):
    """The box moved 38 cm back, into the trunk: body vertices, not hands, decide."""
    frames = {k: v.copy() for k, v in box_smplh.frames.items()}
    frames["object/translation"][:, 2] -= 0.38
    layer = box_smplh.layer
    full = clip_quality(frames, box_smplh.betas, layer, box_smplh.assets,
                        surface=layer_surface(layer, n_body=layer.v_template.shape[0]))
    sampled = clip_quality(frames, box_smplh.betas, layer, box_smplh.assets)
    print("\ntrunk contact: full mesh vs sample "
          + ", ".join(f"{k} {full[k]:.5f}/{sampled[k]:.5f}" for k in ("penetration_m", "contact_ratio")))
    assert full["penetration_m"] > 0.02
    assert abs(full["penetration_m"] - sampled["penetration_m"]) < 0.002
    assert abs(full["contact_ratio"] - sampled["contact_ratio"]) < 0.05 * full["contact_ratio"]
