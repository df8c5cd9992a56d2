"""A sample's canonical frame, and the release's arrays expressed in it.

Each sample is canonicalised to its own first frame (`pipeline.motion.canonical.canonical_frame`:
pelvis at the x-z origin, body facing +z). The release stores ``markers`` and ``joints``
in the world and the interaction features (`pipeline.features.interaction`) in the clip's
canonical frame (its first frame's; statics ``canonical_rotation`` / ``canonical_translation``).
A window that starts later has its own frame; the features are carried into it by the
change between the two frames rather than recomputed (the nearest-point search behind eta
costs tens of milliseconds per window, a training loader's whole budget). That change is a
yaw about +y and an x-z translation, under which heights, distances, contact labels and
points in the object's frame do not change.
"""

from __future__ import annotations

import numpy as np
import torch

from pipeline.features.interaction import forward_velocity
from pipeline.geometry.frames import compose_transforms, invert_transform
from pipeline.geometry.rotations import matrix_to_rotation_6d, rotation_6d_to_matrix

# how each feature of `interaction_features` moves under a change of frame
FEATURE_KINDS: dict[str, str] = {
    "marker_velocity": "vector",
    "eta_vector": "vector",
    "object_translation_velocity": "vector",
    "object_translation": "point",
    "object_rot6d": "rot6d",
    "object_rot6d_velocity": "rot6d_velocity",
    "foot_height": "invariant",
    "foot_contact": "invariant",
    "eta_distance": "invariant",
    "eta_point": "invariant",
}
POSITIONS = ("markers", "joints")  # world positions in the release
FEATURES = "features/"
ROT6D = f"{FEATURES}object_rot6d"


def frame_change(rotation: np.ndarray, translation: np.ndarray, from_rotation: np.ndarray,
                 from_translation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The map from one frame of the world to another: both given as world -> frame
    (R (3,3), t (3,)); returns (R, t) taking 'from' coordinates to the first frame's."""
    f64 = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float64)  # noqa: E731
    inv = invert_transform(f64(from_rotation), f64(from_translation))
    R, t = compose_transforms(f64(rotation), f64(translation), *inv)
    return R.numpy(), t.numpy()


def arrays_needed(names: list[str] | tuple[str, ...]) -> list[str]:
    """The release arrays `in_frame` needs for ``names``: a rotation velocity is taken again
    from the rotations, so those come along."""
    out = list(dict.fromkeys(names))
    if any(_kind(n) == "rot6d_velocity" for n in out) and ROT6D not in out:
        out.append(ROT6D)
    return out


def in_frame(arrays: dict[str, np.ndarray], rotation: np.ndarray, translation: np.ndarray
             ) -> dict[str, np.ndarray]:
    """Release arrays of one sample, name -> (T, ...), in another frame, float32.

    Names are ``markers`` / ``joints`` (points) or ``features/<feature>``; ``rotation``
    (3,3) and ``translation`` (3,) map the arrays' frame to the sample's (a yaw and an x-z
    shift). The rotation velocity is the forward difference of the new rotations over the
    sample (last frame repeating the one before), as `interaction_features` takes it over
    a clip, so ``features/object_rot6d`` must be among ``arrays`` with it.
    """
    R = np.asarray(rotation, dtype=np.float32)
    t = np.asarray(translation, dtype=np.float32)
    out, rot6d = {}, None
    for name, value in arrays.items():
        kind = _kind(name)
        x = np.asarray(value, dtype=np.float32)
        if kind == "invariant":
            out[name] = x
        elif kind == "vector":  # numpy, not torch: thread wake-ups cost more than these small products
            out[name] = (x.reshape(-1, 3) @ R.T).reshape(x.shape)
        elif kind == "point":
            out[name] = (x.reshape(-1, 3) @ R.T + t).reshape(x.shape)
        elif kind == "rot6d":
            rot6d = matrix_to_rotation_6d(torch.as_tensor(R) @ rotation_6d_to_matrix(torch.as_tensor(x)))
            out[name] = rot6d.numpy()
    for name in arrays:
        if _kind(name) == "rot6d_velocity":
            if rot6d is None:
                raise ValueError(f"{name}: taken again from {ROT6D} in the new frame; give both (arrays_needed)")
            out[name] = forward_velocity(rot6d).numpy()
    return out


def _kind(name: str) -> str:
    if name in POSITIONS:
        return "point"
    kind = FEATURE_KINDS.get(name.removeprefix(FEATURES)) if name.startswith(FEATURES) else None
    if kind is None:
        raise ValueError(f"release array {name!r}: no rule to express it in a sample's frame; expected one of "
                         f"{list(POSITIONS)} or features/<{'|'.join(FEATURE_KINDS)}>")
    return kind
