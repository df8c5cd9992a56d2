"""Everything a clip derives from its poses: markers, joints, canonical frame, interaction
features. One function, `derived_arrays`, used by every stage that writes or changes poses
(markers, correct, augment), so the derived arrays never disagree with the poses.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import torch

from pipeline.body.models import body_layer
from pipeline.body.skinning import SubsetSkinner, full_pose
from pipeline.features.interaction import FeatureConfig, interaction_features
from pipeline.motion.canonical import canonical_frame
from pipeline.motion.world import transform_sequence
from pipeline.store import StageReader
from schemas.shards import OBJECT_SCALE

# the 52 joints both families share: 22 body + 2 x 15 hand (SMPL-X's jaw and eyes dropped)
SHARED_JOINTS = {"smplh": list(range(52)), "smplx": list(range(22)) + list(range(25, 55))}


def body_shape(row: dict, template_keys: Iterable[str]) -> tuple[int, str | None]:
    """(num_betas, statics key of the subject's v_template or None) of a clip's body layer.

    A subject with its own template (GRAB) takes the layer's first 10 betas on top of it;
    the others take the row's ``num_betas`` (16 when the row does not say).
    """
    key = f"v_template/{row['subject']}"
    if key in set(template_keys):
        return 10, key
    return int(row.get("num_betas") or 16), None


def clip_layer(root: str, family: str, gender: str, num_betas: int, template_key: str | None, stage_dir: str):
    """The float32 smplx layer of a clip (`body_shape` gives ``num_betas`` and
    ``template_key``; the subject's v_template is read from ``stage_dir``'s statics)."""
    v_template = None
    if template_key is not None:
        v_template = np.asarray(StageReader(stage_dir).statics()[template_key][...])
    return body_layer(root, family, gender, num_betas=num_betas, v_template=v_template)


def derived_arrays(frames: dict[str, np.ndarray], betas: np.ndarray, skinner: SubsetSkinner, family: str,
                   sample_points: np.ndarray, features: FeatureConfig
                   ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(frame arrays, per-clip statics) derived from one clip's poses.

    frames: the contract pose arrays of the clip (T, ...), ``object/scale`` where it has one; betas (B,) as the skinner takes
    them; skinner over the marker vertex ids (77,); sample_points (P,3) on the object
    template. Frame arrays: ``markers`` (T,77,3), ``joints`` (T,52,3), ``features/<name>``
    (see `interaction_features`, computed in the clip's canonical frame); statics:
    ``canonical_rotation`` (3,3), ``canonical_translation`` (3,).
    """
    t = {k: torch.as_tensor(np.asarray(v)) for k, v in frames.items()}
    with torch.no_grad():
        markers, joints = skinner(torch.as_tensor(np.asarray(betas)), full_pose(t, family), t["body/transl"])
    markers, joints = markers.numpy(), joints[:, SHARED_JOINTS[family]].numpy()
    R, tr = canonical_frame(frames["body/global_orient"][0], joints[0, 0])
    canon = transform_sequence(frames, R, tr, np.zeros(3))  # object pose only is used from here
    scale = canon.get(OBJECT_SCALE)
    feats = interaction_features(
        torch.as_tensor(markers @ R.T + tr), torch.as_tensor(canon["object/rotation"]),
        torch.as_tensor(canon["object/translation"]), torch.as_tensor(sample_points), features,
        None if scale is None else torch.as_tensor(np.asarray(scale)),
    )
    out = {"markers": markers, "joints": joints}
    out.update({f"features/{k}": v.numpy().astype(np.float32) for k, v in feats.items()})
    return out, {"canonical_rotation": R, "canonical_translation": tr}
