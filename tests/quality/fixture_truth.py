"""How far a stage's clips of the SYNTHETIC fixture build lie from the clean truth.

synth-sources keeps the clean clips (``<sources_dir>/truth/<source>``, 30 fps, the
toolkit's own world); a clip of a later stage holds a cut of one of them, in the y-up
world of align, at the frames the native files hold. As in tests/stages/test_align_truth.py
(whose matching this follows and whose helpers it uses), each clip is compared at those
native frames after a turn about the vertical plus a shift fitted once per clip, on the
raw (markers-stage) markers against the truth's, and applied to every version of the clip
(raw and corrected alike), so that each is measured in the same frame.

For a source that stores no hand pose (CHAIRS, OMOMO) the truth's hands are the flat ones
its reader gives (the truth is what the format carries), not the clean motion's: there is no
truth for the fingers, and the correction's hand step is meant to pose them. The fingertip
markers are left out of those sources' marker error.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import torch

from pipeline.body.forward import body_vertices
from pipeline.body.marker_sets import load_marker_set
from pipeline.body.models import body_layer
from pipeline.geometry.sdf import SDFGrid
from pipeline.motion.world import frame_object_vertices
from pipeline.objects.assets import AssetConfig
from pipeline.quality.clip import clip_quality
from pipeline.store import StageReader
from tests.native_release import NO_HANDS
from tests.stages.test_align_truth import match_truth, shared_vertices, truth_window, yaw_fit


@dataclass(frozen=True)
class TruthClip:
    """One stage clip matched to its truth: the native frames ``sel`` of the clip, the truth's
    markers (S,M,3) and object vertices (S,V,3) there, the object's vertex pairs, and the yaw
    fit (R, shift) that takes the clip's world onto the truth's."""

    clip_id: str
    sel: np.ndarray
    markers: np.ndarray
    object_vertices: np.ndarray
    object_pairs: tuple[np.ndarray, np.ndarray]
    rotation: np.ndarray
    shift: np.ndarray
    compared: np.ndarray  # the markers with a truth (K,) indices into the set
    frames: dict  # the truth's contract frame arrays at ``sel`` (its own world)
    betas: np.ndarray
    layer: object  # the truth body's smplx layer
    object_name: str

    def marker_error(self, markers: np.ndarray) -> float:
        """Mean per-marker position error (m) of a version's markers (T,M,3), over ``compared``."""
        m = markers[self.sel][:, self.compared] @ self.rotation.T + self.shift
        return float(np.linalg.norm(m - self.markers, axis=-1).mean())

    def object_error(self, template: np.ndarray, frames: dict[str, np.ndarray]) -> float:
        """Mean object vertex position error (m) of a version's object track (its contract
        ``object/*`` frame arrays, with ``object/scale`` where it has one)."""
        ia, it = self.object_pairs
        v = frame_object_vertices(template, frames, self.sel)[:, ia]
        return float(np.linalg.norm(v @ self.rotation.T + self.shift - self.object_vertices[:, it], axis=-1).mean())


@cache
def _marker_ids(root: str, family: str, set_name: str) -> np.ndarray:
    return np.asarray(load_marker_set(set_name, Path(root)).ids)


@cache
def _compared(root: str, set_name: str, hands: bool) -> np.ndarray:
    """The markers of the set that have a truth: all, or all but the fingertips."""
    mset = load_marker_set(set_name, Path(root))
    tips = set() if hands else {int(i) for role in ("left_fingertips", "right_fingertips")
                                 for i in mset.roles.get(role, ())}
    return np.array([i for i in range(len(mset.ids)) if i not in tips])


def truth_clips(raw_dir: Path, sources_dir: Path, bodies: Path, marker_sets: dict[str, str]) -> dict[str, TruthClip]:
    """Every clip of ``raw_dir`` (a markers-stage output) matched to its truth clip."""
    raw = StageReader(raw_dir)
    source = raw.row(raw.seq_ids[0])["source"]
    truth = StageReader(sources_dir / "truth" / source)
    written = json.loads((sources_dir / source / "SYNTHETIC.json").read_text())["clips"]
    written_by_id = {f"{source}/{name}": c for c in written for name in (c["clip"], c["native_name"])}
    rows = {c: raw.row(c) for c in raw.seq_ids}
    bases, origin = match_truth(truth, rows)
    out = {}
    for clip_id, row in rows.items():
        base = bases[clip_id]
        if base is None:
            continue
        t_row = truth.row(base)
        offset, sel = truth_window(row, t_row, origin[base], written_by_id[base])
        if sel.size < 3:
            continue
        t = {k: v[offset + sel] for k, v in truth.frames(base).items()}
        family = t_row["body_model"]
        layer = body_layer(bodies, family, t_row["gender"], num_betas=16, dtype=torch.float64)
        compared = _compared(str(bodies), marker_sets[family], source not in NO_HANDS)
        ids = _marker_ids(str(bodies), family, marker_sets[family])[compared]
        truth_markers = body_vertices(layer, t, truth.static(base, "betas"))[:, ids]
        raw_markers = raw.frames(clip_id, ["markers"])["markers"][sel][:, compared]
        rotation, shift = yaw_fit(raw_markers.reshape(-1, 3), truth_markers.reshape(-1, 3))
        tpl_a = raw.objects()[row["object"]]["vertices"]
        tpl_t = truth.objects()[t_row["object"]]["vertices"]
        pairs = (np.arange(len(tpl_a)), np.arange(len(tpl_t))) if tpl_a.shape == tpl_t.shape else \
            shared_vertices(tpl_a, tpl_t)
        truth_object = frame_object_vertices(tpl_t, t)
        out[clip_id] = TruthClip(clip_id, sel, truth_markers, truth_object, pairs, rotation, shift, compared, t,
                                 truth.static(base, "betas"), layer, t_row["object"])
    return out


def truth_errors(stage_dir: Path, clips: dict[str, TruthClip], seq_ids=None) -> dict[str, tuple[float, float]]:
    """seq_id -> (marker error, object error) in metres of the clips of ``stage_dir``."""
    reader = StageReader(stage_dir)
    objects = reader.objects()
    out = {}
    for sid in seq_ids or reader.seq_ids:
        if sid not in clips:
            continue
        names = [n for n in ("markers", "object/rotation", "object/translation", "object/scale")
                 if n in reader.array_names]
        f = reader.frames(sid, names)
        template = objects[reader.row(sid)["object"]]["vertices"]
        out[sid] = (clips[sid].marker_error(f["markers"]), clips[sid].object_error(template, f))
    return out


def truth_contact_ratios(clips: dict[str, TruthClip], sources_dir: Path, source: str) -> dict[str, float]:
    """seq_id -> the clean truth's contact ratio (`pipeline.quality.clip.clip_quality`) at the
    clip's frames, with the truth's own object meshes."""
    objects = StageReader(sources_dir / "truth" / source).objects()
    sdf = {}
    out = {}
    for sid, c in clips.items():
        if c.object_name not in sdf:
            o = objects[c.object_name]
            grid = SDFGrid.from_mesh(np.asarray(o["vertices"], np.float64), np.asarray(o["faces"], np.int64),
                                     spacing=AssetConfig.sdf_spacing, padding=AssetConfig.sdf_padding, name=c.object_name)
            sdf[c.object_name] = {"sdf_values": np.asarray(grid.values, np.float32),
                                  "sdf_origin": np.asarray(grid.origin, np.float64),
                                  "sdf_spacing": np.asarray(grid.spacing, np.float64)}
        out[sid] = clip_quality(c.frames, c.betas, c.layer, sdf[c.object_name])["contact_ratio"]
    return out
