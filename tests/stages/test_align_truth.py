"""After align, every source's SYNTHETIC fixture matches its clean truth in the y-up world.

Camera-frame and per-date-calibrated sources have no absolute heading or horizontal
origin, so the comparison first fits a turn about the vertical plus a shift (Procrustes
restricted to yaw); everything else (up axis, tilt, scale, conventions) must already agree.
Frames compared are those where native and truth times coincide: the native files' frames
(``SYNTHETIC.json`` lists the clip frames each writer kept), not those resampling filled in
across BEHAVE's dropped frames or between CHAIRS' 10 fps rows; of those, every
``FRAME_STRIDE``-th (a convention, offset or time-base error moves every frame; the full
body meshes of every frame were most of this module's 175 s in CI).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from scipy.spatial import cKDTree

from pipeline.body.forward import body_vertices
from pipeline.body.models import body_layer
from pipeline.motion.world import frame_object_vertices
from pipeline.store import StageReader

FRAME_STRIDE = 3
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


def native_frames(clip: dict, source_fps: float) -> set[int]:
    """30 fps truth frames of a ``SYNTHETIC.json`` clip that a native file holds."""
    scaled = np.asarray(clip["frames"], dtype=float) * 30.0 / source_fps
    return {int(round(f)) for f in scaled if abs(f - round(f)) < 1e-6}


def shared_vertices(a: np.ndarray, b: np.ndarray, tol: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (ia, ib) of the vertices two centred templates (Va,3) / (Vb,3) of one
    object share, when their vertex lists differ (CHAIRS: the release's per-part meshes
    against the fixture's whole mesh) and so do their centres: matched after the shift
    between the centres (the median offset of nearest vertices)."""
    tree, shift = cKDTree(b), np.zeros(3)
    for _ in range(10):
        _, nn = tree.query(a + shift)
        shift = np.median(b[nn] - a, axis=0)
    dist, nn = tree.query(a + shift)
    ia = np.flatnonzero(dist < tol)
    return ia, nn[ia]


def truth_window(row: dict, truth_row: dict, origin: float, written: dict) -> tuple[int, np.ndarray]:
    """(first truth frame of the clip ``row``, the clip's frames (K,) that fall on a native
    frame the fixture writer kept): the clip's start in the truth clip ``truth_row``
    (30 fps, time origin ``origin``), ``written`` its SYNTHETIC.json entry."""
    start_s = row["time_origin"] - origin + row["source_frames"][0] / row["source_fps"]
    offset = round(start_s * 30.0) + row["clip_start"]
    n = min(row["n_frames"], truth_row["n_frames"] - offset)
    kept = native_frames(written, row["source_fps"])
    return offset, np.array([i for i in range(max(n, 0)) if offset + i in kept], dtype=np.int64)


def match_truth(truth, rows: dict[str, dict]) -> tuple[dict[str, str | None], dict[str, float]]:
    """(clip id -> the truth clip it was cut from, or None; truth clip -> its time origin).

    A native file names its truth clip through the writer's record of files; a truth clip
    split over files (IMHD parts) counts time from its first file."""
    by_file = {f: sid for sid in truth.seq_ids for f in truth.row(sid)["files"]}

    def truth_id(row) -> str | None:
        named = [sid for sid in truth.seq_ids if sid == row["sequence"] or sid.startswith(row["sequence"] + "/")]
        if len(named) == 1:
            return named[0]
        item = row["item"].split("#")[0]
        hits = {sid for f, sid in by_file.items() if f == item or f.startswith(item.rstrip("/") + "/")}
        return hits.pop() if len(hits) == 1 else None

    bases = {c: truth_id(r) for c, r in rows.items()}
    origin: dict[str, float] = {}
    for c, base in bases.items():
        if base is not None:
            origin[base] = min(origin.get(base, np.inf), rows[c]["time_origin"])
    return bases, origin


@pytest.mark.slow
@pytest.mark.parametrize("source", SOURCES)
def test_aligned_fixture_matches_clean_truth(clean_build, source):
    aligned = StageReader(clean_build / "data" / "align" / source)
    truth = StageReader(clean_build / "sources" / "truth" / source)
    root = clean_build / "bodies"
    worst_body = worst_obj = 0.0
    checked = 0
    written = json.loads((clean_build / "sources" / source / "SYNTHETIC.json").read_text())["clips"]
    written_by_id = {f"{source}/{name}": c for c in written for name in (c["clip"], c["native_name"])}
    rows = {c: aligned.row(c) for c in aligned.seq_ids}
    bases, origin = match_truth(truth, rows)
    layers: dict[tuple, object] = {}
    for clip_id, row in rows.items():
        base = bases[clip_id]
        if base is None:
            continue
        t_row = truth.row(base)
        offset, sel = truth_window(row, t_row, origin[base], written_by_id[base])
        sel = sel[::FRAME_STRIDE]
        if sel.size == 0:
            continue
        a = {k: v[sel] for k, v in aligned.frames(clip_id).items()}
        t = {k: v[offset + sel] for k, v in truth.frames(base).items()}
        family, gender = t_row["body_model"], t_row["gender"]
        key = f"v_template/{row['subject']}"
        v_tpl = np.asarray(aligned.statics()[key][...]) if source == "grab" else None
        if (family, row["gender"], key) not in layers:  # a layer per body, not per clip
            layers[family, row["gender"], key] = body_layer(
                root, family, row["gender"], num_betas=10 if v_tpl is not None else 16, v_template=v_tpl,
                dtype=torch.float64)
        if (family, gender) not in layers:
            layers[family, gender] = body_layer(root, family, gender, num_betas=16, dtype=torch.float64)
        layer_a, layer_t = layers[family, row["gender"], key], layers[family, gender]
        va = body_vertices(layer_a, a, aligned.static(clip_id, "betas")[: layer_a.num_betas])
        vt = body_vertices(layer_t, t, truth.static(base, "betas"))
        R, shift = yaw_fit(va.reshape(-1, 3), vt.reshape(-1, 3))
        worst_body = max(worst_body, np.abs(va @ R.T + shift - vt).max())
        tpl_a = aligned.objects()[row["object"]]["vertices"]
        tpl_t = truth.objects()[t_row["object"]]["vertices"]
        oa = frame_object_vertices(tpl_a, a)  # with object/scale (OMOMO)
        ot = frame_object_vertices(tpl_t, t)
        if tpl_a.shape != tpl_t.shape:
            ia, it = shared_vertices(tpl_a, tpl_t)
            assert len(ia) >= 0.8 * min(len(tpl_a), len(tpl_t)), f"{clip_id}: templates share {len(ia)} vertices"
            oa, ot = oa[:, ia], ot[:, it]
        worst_obj = max(worst_obj, np.abs(oa @ R.T + shift - ot).max())
        checked += 1
    print(f"{source}: {checked} clips, max body vertex error {worst_body * 1e3:.3f} mm, "
          f"object {worst_obj * 1e3:.3f} mm")
    assert checked > 0
    assert worst_body < 1e-3 and worst_obj < 1e-3
