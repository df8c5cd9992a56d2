from __future__ import annotations

import torch

from pipeline.optim.runtime import pick_device, prepare


def test_cuda_only_when_asked_and_present():
    assert pick_device("cpu").type == "cpu"
    assert pick_device("cuda").type == ("cuda" if torch.cuda.is_available() else "cpu")


def test_prepare_holds_the_clip_as_rotations_and_the_object_grid(ball):
    ctx = prepare(ball.frames, ball.betas, ball.layer, ball.assets, threads=2)
    assert ctx.family == "smplx" and ctx.n_frames == ball.n_frames
    assert ctx.rotations.shape == (ball.n_frames, 55, 3, 3) and ctx.object_rotation.shape == (ball.n_frames, 3, 3)
    assert torch.get_num_threads() == 2
