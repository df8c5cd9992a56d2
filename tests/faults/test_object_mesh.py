"""Object meshes that are no closed surface, from the source on: the ball a flat sheet (no
extent along y: it encloses no volume, so it has no inside for the signed distance), the box
with two of its triangles gone (not watertight). resample and align carry objects through;
markers builds each object's assets (surface points, BPS, SDF grid) and is where they count.

What the stages do (documented here, not changed): the flat ball is rejected with the clip
that uses it, naming the object, its shapes and what was expected; the open box is kept with
a warning naming it (its SDF sign comes from the winding number). The correct stage after
markers gets the two other clips and keeps the ledger."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from pipeline.optim.hand_limits import hand_limits_from_stages, save_hand_limits
from tests.faults.conftest import (
    CHAIN,
    N_SEQ,
    OBJECTS,
    SEQ_IDS,
    SOURCE,
    fault_params,
    ingest_shard,
    ledger,
    run_stage,
)

FAST_CORRECT = {"correct.body_iterations": 2, "correct.hand_iterations": 2, "correct.threads": 1}


def _flat_sheet() -> trimesh.Trimesh:
    grid = np.stack(np.meshgrid(np.linspace(-0.06, 0.06, 3), np.linspace(-0.06, 0.06, 3)), -1).reshape(-1, 2)
    vertices = np.column_stack([grid[:, 0], np.zeros(len(grid)), grid[:, 1]])
    faces = [[r * 3 + c, r * 3 + c + 1, r * 3 + c + 3] for r in range(2) for c in range(2)]
    faces += [[r * 3 + c + 1, r * 3 + c + 4, r * 3 + c + 3] for r in range(2) for c in range(2)]
    return trimesh.Trimesh(vertices, faces, process=False)


def _open_box() -> trimesh.Trimesh:
    box = OBJECTS["box"]
    return trimesh.Trimesh(box.vertices, box.faces[2:], process=False)


@pytest.mark.slow
def test_a_mesh_without_volume_costs_its_clip_and_an_open_one_is_kept_with_a_warning(tmp_path, body_models_root):
    params = fault_params(tmp_path, body_models_root, **FAST_CORRECT)
    previous = ingest_shard(tmp_path / "ingest", {**OBJECTS, "ball": _flat_sheet(), "box": _open_box()})
    for stage in (*CHAIN, "markers"):
        out = tmp_path / stage
        res = run_stage(stage, params, previous, out)
        assert res.returncode == 0, res.stderr[-3000:]
        reader, rejects = ledger(previous, out)
        previous = out
        if stage != "markers":
            assert not rejects and set(reader.objects()) == set(OBJECTS)
    text = " ".join(res.stderr.split())
    assert f"markers {SOURCE}: {N_SEQ} in, {N_SEQ - 1} out, 1 rejected" in text, text[-3000:]
    assert "warning: mesh 'box' is not watertight" in text
    ball = f"{SEQ_IDS[list(OBJECTS).index('ball')]}_0"  # its clip after align
    assert list(rejects) == [ball]
    assert rejects[ball].startswith("object 'ball' rejected: object 'ball': empty or degenerate mesh (vertices (9, 3), "
                                    "faces (8, 3)): extent [0.12, 0.0, 0.12] m")
    assert "expected a surface that encloses a volume" in rejects[ball]
    assert set(reader.objects()) == {"box", "can"} and "sdf_values" in reader.objects()["box"]
    # downstream: correct on the two clips markers passed on
    limits = tmp_path / "data" / "hand_limits" / "hand_limits.json"
    limits.parent.mkdir(parents=True)
    save_hand_limits(hand_limits_from_stages([tmp_path / "align"]), limits)
    res = run_stage("correct", params, previous, tmp_path / "correct", "--metrics", str(tmp_path / "correct.json"))
    assert res.returncode == 0, res.stderr[-3000:]
    reader, rejects = ledger(previous, tmp_path / "correct")
    assert reader.manifest().n_sequences == N_SEQ - 1 and not rejects
