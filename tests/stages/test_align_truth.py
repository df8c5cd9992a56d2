"""After align, every source's SYNTHETIC fixture matches its clean truth in the y-up world.

Camera-frame and per-date-calibrated sources have no absolute heading or horizontal
origin, so the comparison first fits a turn about the vertical plus a shift (Procrustes
restricted to yaw); everything else (up axis, tilt, ground height, scale, conventions) must
already agree. Frames compared are those where native and truth times coincide.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.body.forward import body_vertices
from pipeline.body.models import body_layer
from pipeline.motion.world import object_vertices
from pipeline.store import StageReader

SOURCES = ["grab", "behave", "intercap", "chairs", "hodome", "omomo", "imhd"]


def yaw_fit(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation about y and translation best taking points a (N,3) onto b (N,3)."""
    ca, cb = a.mean(0), b.mean(0)
    pa, pb = (a - ca)[:, [0, 2]], (b - cb)[:, [0, 2]]
    angle = np.arctan2((pa[:, 0] * pb[:, 1] - pa[:, 1] * pb[:, 0]).sum(), (pa * pb).sum())
    c, s = np.cos(angle), np.sin(angle)
    R = np.eye(3)
    R[np.ix_([0, 2], [0, 2])] = [[c, -s], [s, c]]  # a 2-D rotation of the (x, z) coordinates
    return R, cb - ca @ R.T


# Camera-frame sources are levelled by a ground plane fitted per sequence to the body's
# lowest points; on these short fixture clips that fit is off by up to a few degrees (or
# undetermined when the person barely moves), which is far above 1 mm. Known gap, see the
# README's status section: fit the plane per camera (all sequences of one capture set-up).
TILT_LIMITED = {"behave", "intercap", "chairs"}


@pytest.mark.slow
@pytest.mark.parametrize("source", [
    pytest.param(s, marks=pytest.mark.xfail(strict=True, reason="per-sequence ground-plane tilt fit is not exact"))
    if s in TILT_LIMITED else s
    for s in SOURCES
])
def test_aligned_fixture_matches_clean_truth(clean_build, source):
    aligned = StageReader(clean_build / "data" / "align" / source)
    truth = StageReader(clean_build / "sources" / "truth" / source)
    root = clean_build / "bodies"
    worst_body = worst_obj = 0.0
    checked = 0
    # which truth clip a native file holds: the writer recorded its files
    by_file = {f: sid for sid in truth.seq_ids for f in truth.row(sid)["files"]}

    def truth_id(row) -> str | None:
        named = [sid for sid in truth.seq_ids if sid == row["sequence"] or sid.startswith(row["sequence"] + "/")]
        if len(named) == 1:
            return named[0]
        item = row["item"].split("#")[0]
        hits = {sid for f, sid in by_file.items() if f == item or f.startswith(item.rstrip("/") + "/")}
        return hits.pop() if len(hits) == 1 else None

    rows = {c: aligned.row(c) for c in aligned.seq_ids}
    bases = {c: truth_id(r) for c, r in rows.items()}
    # a truth clip may be split over files (IMHD parts): times count from its first file
    origin: dict[str, float] = {}
    for c, base in bases.items():
        if base is not None:
            origin[base] = min(origin.get(base, np.inf), rows[c]["time_origin"])
    for clip_id, row in rows.items():
        base = bases[clip_id]
        if base is None:
            continue
        t_row = truth.row(base)
        start_s = row["time_origin"] - origin[base] + row["source_frames"][0] / row["source_fps"]
        offset = round(start_s * 30.0) + row["clip_start"]
        n = min(row["n_frames"], t_row["n_frames"] - offset)
        if n <= 0:
            continue
        step = 3 if source == "chairs" else 1  # 10 fps source: compare the native frames only
        sel = np.arange(0, n, step)
        a = {k: v[sel] for k, v in aligned.frames(clip_id).items()}
        t = {k: v[offset + sel] for k, v in truth.frames(base).items()}
        family, gender = t_row["body_model"], t_row["gender"]
        key = f"v_template/{row['subject']}"
        v_tpl = np.asarray(aligned.statics()[key][...]) if source == "grab" else None
        layer_a = body_layer(root, family, row["gender"], num_betas=10 if v_tpl is not None else 16,
                             v_template=v_tpl, dtype=torch.float64)
        layer_t = body_layer(root, family, gender, num_betas=16, dtype=torch.float64)
        va = body_vertices(layer_a, a, aligned.static(clip_id, "betas")[: layer_a.num_betas])
        vt = body_vertices(layer_t, t, truth.static(base, "betas"))
        R, shift = yaw_fit(va.reshape(-1, 3), vt.reshape(-1, 3))
        worst_body = max(worst_body, np.abs(va @ R.T + shift - vt).max())
        tpl_a = aligned.objects()[row["object"]]["vertices"]
        tpl_t = truth.objects()[t_row["object"]]["vertices"]
        oa = object_vertices(tpl_a, a["object/rotation"], a["object/translation"])
        ot = object_vertices(tpl_t, t["object/rotation"], t["object/translation"])
        worst_obj = max(worst_obj, np.abs(oa @ R.T + shift - ot).max())
        checked += 1
    print(f"{source}: {checked} clips, max body vertex error {worst_body * 1e3:.3f} mm, "
          f"object {worst_obj * 1e3:.3f} mm")
    assert checked > 0
    assert worst_body < 1e-3 and worst_obj < 1e-3
