from __future__ import annotations

import pytest
import torch

from pipeline.quality.distances import ObjectSDF
from pipeline.quality.posed import pose_clip
from pipeline.quality.self_contact import NECK, PELVIS, self_penetration, torso_radius
from pipeline.quality.surface import layer_surface


def test_hands_on_the_trunk_axis_count_and_a_held_pose_does_not(box_smplh):
    layer, surface = box_smplh.layer, layer_surface(box_smplh.layer)
    posed = pose_clip(box_smplh.frames, box_smplh.betas, layer, surface, ObjectSDF(box_smplh.assets))
    radius = torso_radius(posed.vertices, posed.joints, surface)
    assert 0.03 < radius < 0.2
    assert self_penetration(posed.vertices, posed.joints, surface, radius) == 0.0
    inside = posed.vertices.clone()
    axis_middle = (posed.joints[:, PELVIS] + posed.joints[:, NECK]) / 2
    right = torch.as_tensor(surface.right_hand)
    inside[:, right] = axis_middle[:, None]  # the right hand driven into the middle of the trunk
    assert self_penetration(inside, posed.joints, surface, radius) == pytest.approx(radius, abs=1e-5)
