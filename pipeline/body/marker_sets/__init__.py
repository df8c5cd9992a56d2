"""The 77-marker sets as data: vertex ids per body-model family, in InterAct marker order.

One JSON file per family in this folder: ``smplh`` and ``smplx`` (the published InterAct
ids on the real topologies) and ``synthetic_smplh`` / ``synthetic_smplx`` (the same
anatomical places on the toolkit's synthetic models). Marker k is the same place in all.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

N_MARKERS = 77
MARKER_SET_DIR = Path(__file__).resolve().parent
MARKER_SET_NAMES = ("smplh", "smplx", "synthetic_smplh", "synthetic_smplx")


@dataclass(frozen=True)
class MarkerSet:
    """Vertex ids (77,) int64 of the markers, their names, and role -> marker indices."""

    family: str
    ids: np.ndarray
    names: tuple[str, ...]
    roles: dict[str, np.ndarray]
    description: str


def load_marker_set(name: str) -> MarkerSet:
    """Read ``<name>.json`` from this folder (or a marker-set .json path) and check its fields."""
    if name.endswith(".json"):
        path = Path(name)
        if not path.is_file():
            raise ValueError(f"marker set file {path} does not exist")
    elif name not in MARKER_SET_NAMES:
        raise ValueError(f"marker set {name!r}: expected one of {MARKER_SET_NAMES} or a .json path")
    else:
        path = MARKER_SET_DIR / f"{name}.json"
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
