"""Convex decomposition of an object mesh by coacd (the ``sim`` extra) for its collision."""

from __future__ import annotations

import numpy as np


def convex_parts(vertices: np.ndarray, faces: np.ndarray, threshold: float, seed: int = 0) -> tuple[np.ndarray, ...]:
    """The vertex sets (P_i,3) of the convex parts of a mesh (V,3) / (F,3) (coacd, concavity
    ``threshold``; seeded, so a rerun gives the same parts)."""
    try:
        import coacd
    except ImportError as err:
        raise ImportError("imitate.scene.collision: coacd needs the coacd package "
                          "(pip install 'interact-toolkit[sim]'), or set collision: hull") from err
    coacd.set_log_level("error")
    mesh = coacd.Mesh(np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64))
    parts = coacd.run_coacd(mesh, threshold=threshold, seed=seed)
    return tuple(np.asarray(v, dtype=np.float64) for v, _ in parts)
