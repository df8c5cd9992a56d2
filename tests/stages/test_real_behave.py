"""The real BEHAVE sequence in ../shared/real/behave (skipped when absent) through ingest,
resample and align, posed with the toolkit's SYNTHETIC SMPL-H model."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import yaml
from scipy.spatial.transform import Rotation

from pipeline.body.forward import body_vertices
from pipeline.body.models import body_layer
from pipeline.motion.world import object_vertices
from pipeline.store import StageReader
from tests.stages.conftest import REPO, interact, write_params


@pytest.mark.slow
@pytest.mark.real
def test_real_behave_ingests_and_aligns(real_dir, tmp_path, body_models_root):
    params = write_params(tmp_path, **{"executor.kind": "serial"})
    raw = yaml.safe_load(params.read_text())
    raw["sources"] = {"behave": {"root": str(real_dir / "behave")}}
    raw["body_models"]["root"] = str(body_models_root)
    params.write_text(yaml.safe_dump(raw))
    for stage in ("ingest", "resample", "align"):
        res = interact(stage, "--source", "behave", "-p", str(params), cwd=REPO)
        assert res.returncode == 0, res.stderr[-3000:]
    ingested = StageReader(tmp_path / "data" / "ingest" / "behave")
    (seq,) = ingested.seq_ids
    row = ingested.row(seq)
    assert (row["n_frames"], row["fps"]) == (1408, 30.0)
    aligned = StageReader(tmp_path / "data" / "align" / "behave")
    layer = body_layer(body_models_root, "smplh", row["gender"], num_betas=10, dtype=torch.float64)
    first = True
    head_up, worn, near = [], 0, 0
    template = aligned.objects()["backpack"]["vertices"]
    for clip in sorted(aligned.seq_ids, key=lambda c: aligned.row(c)["clip_start"]):
        frames = aligned.frames(clip)
        verts, joints = body_vertices(layer, frames, aligned.static(clip, "betas")[:10], joints=True)
        obj = object_vertices(template, frames["object/rotation"], frames["object/translation"])
        if first:
            lowest = min(verts[:30, :, 1].min(), obj[:30, :, 1].min())
            print(f"lowest vertex over the first 30 frames: y = {lowest * 1e3:.3f} mm")
            assert abs(lowest) < 1e-3
            first = False
        head_up.append(joints[:, 15, 1] > joints[:, 0, 1])  # head above pelvis
        centre = obj.mean(axis=1)
        # worn: behind the body (pelvis frame, SMPL faces +z), between pelvis and neck height
        pelvis_rot = Rotation.from_rotvec(frames["body/global_orient"]).as_matrix()
        local = np.einsum("tji,tj->ti", pelvis_rot, centre - joints[:, 0])
        on_back = (local[:, 2] < 0) & (centre[:, 1] > joints[:, 0, 1]) & (centre[:, 1] < joints[:, 12, 1])
        dist = np.linalg.norm(centre - joints[:, 9], axis=1)  # spine3
        worn += int(on_back.sum())
        near += int((dist[on_back] < 0.5).sum())
    up = np.concatenate(head_up).mean()
    print(f"head above pelvis in {up:.1%} of frames; backpack within 0.5 m of the spine in "
          f"{near}/{worn} worn frames")
    assert up > 0.95
    assert worn > 100 and near == worn
