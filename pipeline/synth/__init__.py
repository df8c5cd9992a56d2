"""Synthetic stand-ins for licensed material: body models, interaction clips and the seven
sources' native file layouts. Everything here is SYNTHETIC test and demo data.

Independence rule: nothing in this package imports ``pipeline.sources`` (the readers), and
the readers import nothing from here. Writers are written from the published format
description alone, so a misread format cannot hide in code both sides share.
"""

from importlib.util import find_spec

# What the generator needs beyond the library's dependencies: pyproject's `synth` extra,
# distribution -> module (tests/synth/test_extra.py keeps the two equal). manifold3d makes
# the closed body and object meshes; rtree backs trimesh's ray and nearest-point queries.
EXTRA_MODULES = {"manifold3d": "manifold3d", "rtree": "rtree"}


def missing_modules() -> list[str]:
    """The distributions of the `synth` extra that are not installed."""
    return [dist for dist, module in EXTRA_MODULES.items() if find_spec(module) is None]
