"""The 77-marker sets as data: vertex ids per body-model family, in InterAct marker order.

Packaged here: ``smplh`` and ``smplx``, the published InterAct ids on the real topologies
(the product's data). Any other name is looked up in the body-models folder as
``<body_models.root>/<name>.json``: the fixture generator (`interact synth-bodies`) writes
``synthetic_smplh`` / ``synthetic_smplx`` there, beside the synthetic models they were
picked on, so a set always matches the bodies of the same run. Marker k is the same place
in every set.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

N_MARKERS = 77
MARKER_SET_DIR = Path(__file__).resolve().parent
PACKAGED_MARKER_SETS = ("smplh", "smplx")


@dataclass(frozen=True)
class MarkerSet:
    """Vertex ids (77,) int64 of the markers, their names, and role -> marker indices."""

    family: str
    ids: np.ndarray
    names: tuple[str, ...]
    roles: dict[str, np.ndarray]
    description: str


def marker_set_path(name: str, body_models_root: str | os.PathLike | None = None) -> Path:
    """The file of marker set ``name``: a .json path as given, a packaged set (smplh, smplx),
    or ``<body_models_root>/<name>.json``."""
    if name.endswith(".json"):
        path = Path(name)
        if not path.is_file():
            raise ValueError(f"marker set file {path} does not exist")
        return path
    if name in PACKAGED_MARKER_SETS:
        return MARKER_SET_DIR / f"{name}.json"
    if body_models_root is None:
        raise ValueError(f"marker set {name!r}: not packaged (packaged: {', '.join(PACKAGED_MARKER_SETS)}) "
                         "and no body-models folder given to look in")
    path = Path(body_models_root) / f"{name}.json"
    if not path.is_file():
        hint = " (`interact synth-bodies` writes it with the synthetic models)" if name.startswith("synthetic_") else ""
        raise ValueError(f"marker set {name!r}: not packaged (packaged: {', '.join(PACKAGED_MARKER_SETS)}) "
                         f"and {path} does not exist{hint}; or give a .json path")
    return path


def load_marker_set(name: str, body_models_root: str | os.PathLike | None = None) -> MarkerSet:
    """Read marker set ``name`` (see `marker_set_path`) and check its fields."""
    path = marker_set_path(name, body_models_root)
    doc = json.loads(path.read_text())
    for key in ("family", "description", "ids", "names", "roles"):
        if key not in doc:
            raise ValueError(f"{path}: missing field {key!r}")
    ids = np.asarray(doc["ids"], dtype=np.int64)
    if ids.shape != (N_MARKERS,) or len(set(ids.tolist())) != N_MARKERS or ids.min() < 0:
        raise ValueError(f"{path}: 'ids' must be {N_MARKERS} distinct non-negative vertex ids, "
                         f"got shape {ids.shape} with {len(set(ids.tolist()))} distinct")
    if len(doc["names"]) != N_MARKERS:
        raise ValueError(f"{path}: 'names' must have {N_MARKERS} entries, got {len(doc['names'])}")
    roles = {}
    for role, members in doc["roles"].items():
        members = np.asarray(members, dtype=np.int64)
        if members.ndim != 1 or members.min() < 0 or members.max() >= N_MARKERS:
            raise ValueError(f"{path}: role {role!r} must list marker indices in [0, {N_MARKERS}), "
                             f"got {members.tolist()}")
        roles[role] = members
    return MarkerSet(doc["family"], ids, tuple(doc["names"]), roles, doc["description"])

