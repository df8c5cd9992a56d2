"""A release written in the official InterAct processed layout, so that code written for
the official files reads our build; `pipeline.sources.interact_layout` reads it back.

``<out>/<dataset>/sequences/<id>/`` per clip (dataset: the official folder of the clip's
source, hodome -> neuraldome), with each dataset's own convention
(`pipeline.sources.interact_layout.DATASETS`, from the official process/ scripts):

- ``human.npz``: ``poses`` (T, 66 + 2 x hand width) = root, body, left hand, right hand,
  the hands as the official loader of that dataset expects them (full axis-angle, minus
  ``hands_mean`` where it poses with ``flat_hand_mean=False``; InterCap's 12 / GRAB's 24 PCA
  coefficients, the least-squares fit of the full hand, which loses what the first k
  components do not span: the largest loss is reported); ``betas`` (10 or 16: the dataset's
  count) or, for GRAB, ``vtemp`` (V,3) the shaped rest mesh of the clip (its template and
  betas baked in: exact, smplx's joints are regressed from the shaped mesh); ``trans``;
  ``gender``; and, beyond the official keys, ``native_name`` and ``subject`` (our clip's
  name and subject, which the folder name ``<id>``, the native name with ``/`` as ``_``,
  need not carry).
- ``object.npz``: ``angles``, ``trans``, ``name``; ``objects/<name>/<name>.obj`` the centred
  template. A clip whose object changes size (``object/scale`` not 1) has no such file and
  is listed as refused.
- ``text.txt``: ``caption#tokens#0.0#0.0`` lines joined by ``\\r`` (the captions, then the
  rephrased and the simplified forms); the tokens are ``word/OTHER`` (the official files
  carry spaCy part-of-speech tags; ``OTHER`` is the tag HumanML3D-style word vectorisers
  fall back on). ``action.txt`` ``A person <action> the <object>.`` and ``action.npy``, the
  one-hot over the official action list (process/process_text.py ``ActionSet``).

World y-up, ground at 0, 30 fps: the release's own. ``sequences_canonical`` and the derived
``markers.npy`` / ``joints.npy`` / ``motion.npy`` are not written (the official
canonicalize_human.py and motion_representation.py make them from these files).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from pipeline.interop.clip import body_rig
from pipeline.release.files import write_npz
from pipeline.render.scene import POSE_ARRAYS, clip_layer_of
from pipeline.sources.base import BodyModels
from pipeline.sources.interact_layout import DATASETS, OFFICIAL_NAMES, Convention
from pipeline.store import StageReader
from schemas.shards import OBJECT_SCALE

# process/process_text.py ActionSet: the order of action.npy's one-hot
OFFICIAL_ACTIONS = ("Rotate", "Move", "Carry", "Hold", "Play", "Manipulate", "Sit", "Bowling", "Lift", "Eat",
                    "Adjust", "Swing", "Pass", "Exercise", "Kick", "Drink")
SCALE_TOLERANCE = 1e-6


@dataclass
class LayoutReport:
    """What `write_interact_layout` wrote and what it could not."""

    written: dict[str, str] = field(default_factory=dict)       # seq_id -> <dataset>/sequences/<id>
    refused: dict[str, str] = field(default_factory=dict)       # seq_id -> why
    hand_loss_rad: dict[str, float] = field(default_factory=dict)  # seq_id -> largest PCA residual
    betas_dropped: dict[str, float] = field(default_factory=dict)  # seq_id -> largest |beta| cut


def official_hands(left: np.ndarray, right: np.ndarray, conv: Convention, pca: tuple[np.ndarray, ...]
                   ) -> tuple[np.ndarray, float]:
    """Full hands (T,15,3) x2 relative to the flat hand -> the dataset's hand values (T, 2w) and
    the largest loss (radians, 0 for full hands). ``pca``: `BodyModels.hand_pca`'s tuple."""
    comps_l, mean_l, comps_r, mean_r = pca
    out, loss = [], 0.0
    for hand, comps, mean in ((left, comps_l, mean_l), (right, comps_r, mean_r)):
        full = np.asarray(hand, dtype=np.float64).reshape(-1, 45)
        target = full if conv.flat_hand_mean else full - mean
        if conv.hand_pca is None:
            out.append(target)
            continue
        basis = comps[: conv.hand_pca]  # (k,45): smplx's full = coefficients @ basis (+ mean)
        coefficients = np.linalg.lstsq(basis.T, target.T, rcond=None)[0].T
        loss = max(loss, float(np.abs(coefficients @ basis - target).max(initial=0.0)))
        out.append(coefficients)
    return np.concatenate(out, axis=1), loss


def caption_lines(row: dict) -> str:
    """text.txt: every caption form as ``caption#word/OTHER ...#0.0#0.0``, ``\\r``-separated."""
    lines = []
    for key in ("text", "text_rephrased", "text_simplified"):
        for caption in row.get(key) or []:
            words = [w for w in "".join(c if c.isalpha() or c.isspace() else " " for c in caption).split()]
            lines.append(f"{caption}#{' '.join(f'{w.lower()}/OTHER' for w in words)}#0.0#0.0")
    return "\r".join(lines)


def write_interact_layout(release: str | os.PathLike, out: str | os.PathLike, body_models_root,
                          seq_ids: list[str] | None = None) -> LayoutReport:
    """Write the clips ``seq_ids`` (all by default) of a release folder under ``out``."""
    reader = StageReader(release)
    out = Path(out)
    models = BodyModels(str(body_models_root))
    report = LayoutReport()
    templates = reader.objects()
    names = POSE_ARRAYS + [OBJECT_SCALE] * (OBJECT_SCALE in reader.array_names)
    written_objects: set[tuple[str, str]] = set()
    for seq_id in seq_ids or reader.seq_ids:
        row = reader.row(seq_id)
        dataset = OFFICIAL_NAMES.get(row["source"])
        if dataset is None:
            report.refused[seq_id] = f"source {row['source']!r} has no official InterAct dataset"
            continue
        if row["object"] not in templates:
            report.refused[seq_id] = f"object {row['object']!r} has no template in {reader.path}"
            continue
        frames = {k: np.asarray(v, dtype=np.float64) for k, v in reader.frames(seq_id, names).items()}
        scale = frames.get(OBJECT_SCALE)
        if scale is not None and np.abs(scale - 1.0).max(initial=0.0) > SCALE_TOLERANCE:
            report.refused[seq_id] = (f"object/scale strays {np.abs(scale - 1.0).max():.3g} from 1 "
                                      "(the official layout has no object scale)")
            continue
        conv = DATASETS[dataset]
        hands, loss = official_hands(frames["body/left_hand_pose"], frames["body/right_hand_pose"], conv,
                                     models.hand_pca(row["body_model"], row["gender"]))
        n = frames["body/transl"].shape[0]
        poses = np.concatenate([frames["body/global_orient"], frames["body/body_pose"].reshape(n, 63), hands], 1)
        name = seq_id.partition("/")[2]
        # beyond the official keys (its loaders read only theirs): what our adapter restores
        human = {"poses": poses, "trans": frames["body/transl"], "gender": np.asarray(row["gender"]),
                 "native_name": np.asarray(name), "subject": np.asarray(row["subject"])}
        layer, betas = clip_layer_of(reader, seq_id, body_models_root)
        if conv.num_betas is None:
            human["vtemp"] = body_rig(layer, betas, row["gender"]).rest_vertices
        else:
            human["betas"] = np.zeros(conv.num_betas)
            kept = betas[: conv.num_betas]
            human["betas"][: kept.shape[0]] = kept
            cut = np.abs(betas[conv.num_betas:]).max(initial=0.0)
            if cut > 0:
                report.betas_dropped[seq_id] = float(cut)
        if loss > 0:
            report.hand_loss_rad[seq_id] = loss
        folder = out / dataset / "sequences" / name.replace("/", "_")  # official ids are one folder
        folder.mkdir(parents=True, exist_ok=True)
        write_npz(folder / "human.npz", human)
        write_npz(folder / "object.npz", {"angles": frames["object/rotation"], "trans": frames["object/translation"],
                                          "name": np.asarray(row["object"])})
        text = caption_lines(row)
        if text:
            (folder / "text.txt").write_text(text, encoding="utf-8")
        action = row.get("action")
        if action:
            subject = "chair" if dataset == "chairs" else row["object"].lower()
            (folder / "action.txt").write_text(f"A person {action.lower()} the {subject}.", encoding="utf-8")
            if action in OFFICIAL_ACTIONS:
                np.save(folder / "action.npy", np.eye(len(OFFICIAL_ACTIONS))[OFFICIAL_ACTIONS.index(action)])
        if (dataset, row["object"]) not in written_objects:
            obj = templates[row["object"]]
            mesh_dir = out / dataset / "objects" / row["object"]
            mesh_dir.mkdir(parents=True, exist_ok=True)
            mesh = trimesh.Trimesh(np.asarray(obj["vertices"], dtype=np.float64), np.asarray(obj["faces"]),
                                   process=False)
            mesh.export(mesh_dir / f"{row['object']}.obj")
            written_objects.add((dataset, row["object"]))
        report.written[seq_id] = f"{dataset}/sequences/{folder.name}"
    return report
