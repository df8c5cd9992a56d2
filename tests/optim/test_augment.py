"""augment_clip on the SYNTHETIC two-hand box clip (default 300 iterations, 60 frames)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.optim.augment import augment_clip
from pipeline.optim.filter import filter_clip
from pipeline.optim.offsets import draw_offset
from pipeline.quality.posed import POSE_KEYS
from schemas.optim import AugmentParams
from tests.optim.scenes import marker_error

CONTACT_CHANGE_MEAN = 0.003  # m: bound on the mean change of the parent's contact-vertex distances
CONTACT_CHANGE_P95 = 0.010  # m: ... and on its 95th percentile


@pytest.mark.parametrize("seed", [1, 2])
def test_augmented_clips_keep_their_contacts_while_the_body_moves(box, seed):
    out, r = augment_clip(box.frames, box.betas, box.layer, box.assets, seed=seed)
    body_moved = marker_error(out, box.frames, box)
    print(f"\nseed {seed}: offset {r['offset_m'] * 100:.1f} cm, contact-vertex distance change mean "
          f"{r['contact_distance_change_m'] * 1000:.2f} / p95 {r['contact_distance_change_p95_m'] * 1000:.2f} / max "
          f"{r['contact_distance_change_max_m'] * 1000:.2f} mm over {r['contact_vertices']} (frame, vertex) "
          f"pairs; markers moved {body_moved * 1000:.1f} mm; align error {r['align_error']:.4f}; "
          f"penetration {r['penetration_m']:.4f}; {r['seconds']:.1f} s")
    assert r["status"] == "augmented" and r["origin"] == "augmented"
    assert r["contact_distance_change_m"] < CONTACT_CHANGE_MEAN
    assert r["contact_distance_change_p95_m"] < CONTACT_CHANGE_P95
    assert body_moved > 0.5 * r["offset_m"]  # the body follows the object ...
    assert r["contact_joints"] < 22  # ... with the limbs in contact, not as a whole
    drift = np.abs(out["body/transl"] - box.frames["body/transl"]).max()
    assert drift < 0.25 * r["offset_m"]
    moved = out["object/translation"] - box.frames["object/translation"]
    assert np.allclose(moved, [r["offset_x_m"], r["offset_y_m"], r["offset_z_m"]], atol=1e-6)
    assert filter_clip(out, r) is None


def test_augmentation_is_seeded(box):
    params = AugmentParams(iterations=20)
    a, ra = augment_clip(box.frames, box.betas, box.layer, box.assets, params, seed=3)
    b, rb = augment_clip(box.frames, box.betas, box.layer, box.assets, params, seed=3)
    c, rc = augment_clip(box.frames, box.betas, box.layer, box.assets, params, seed=4)
    assert all(np.array_equal(a[k], b[k]) for k in POSE_KEYS) and ra["offset_m"] == rb["offset_m"]
    assert rc["offset_m"] != ra["offset_m"]


def test_objects_resting_on_the_ground_move_horizontally_only():
    params = AugmentParams()
    lifted = np.array([draw_offset(0.5, params, s) for s in range(50)])
    grounded = np.array([draw_offset(0.01, params, s) for s in range(50)])
    assert np.abs(lifted[:, 1]).max() > 0.5 * params.vertical_range_m and (grounded[:, 1] == 0).all()
    assert np.abs(grounded[:, [0, 2]]).max() <= params.horizontal_range_m


def test_a_diverging_alignment_is_reported_and_filtered_never_nan(box):
    out, r = augment_clip(box.frames, box.betas, box.layer, box.assets, AugmentParams(lr=1e4, iterations=5), seed=1)
    assert r["status"] == "diverged" and "grew past" in r["diverged"]
    assert all(np.isfinite(v).all() for v in out.values())
    assert filter_clip(out, r).startswith("failed alignment: diverged")


def test_a_parent_without_contact_is_not_augmented(box):
    frames = {k: v.copy() for k, v in box.frames.items()}
    frames["object/translation"][:, 0] += 2.0
    out, r = augment_clip(frames, box.betas, box.layer, box.assets, seed=1)
    assert r["status"] == "no_contact" and filter_clip(out, r).startswith("no contact")
    assert np.array_equal(out["body/body_pose"], frames["body/body_pose"])
