"""Shape checks of metric inputs, so that a wrong array fails with its name and expected shape.

A spec such as ``"...,T,M,3"`` lists one entry per axis: a letter names a size that must
agree across the arguments of one call, a number is a fixed size, and a leading ``...``
stands for any leading axes (the same ones for every argument whose spec has it).
"""

from __future__ import annotations

from typing import Any

import numpy as np

LEADING = "..."


def check_shapes(metric: str, **arguments: tuple[Any, str]) -> dict[str, Any]:
    """Check each ``name=(array, spec)`` in order; returns the sizes bound to the letters
    (and to ``"..."`` the leading axes). Raises ValueError naming the metric, the argument,
    its expected shape (with the sizes earlier arguments fixed) and the shape it has."""
    sizes: dict[str, Any] = {}
    for name, (value, spec) in arguments.items():
        shape = tuple(int(s) for s in np.shape(value))
        axes = spec.split(",")
        leading = axes[0] == LEADING
        axes = axes[1:] if leading else axes
        known = {a: sizes[a] for a in [LEADING, *axes] if a in sizes}
        fixed = f" with {', '.join(f'{a}={v}' for a, v in known.items())}" if known else ""
        problem = ValueError(f"{metric}: {name} must have shape ({spec}){fixed}, got {shape}")
        if len(shape) < len(axes) or (not leading and len(shape) != len(axes)):
            raise problem
        bound = [(LEADING, shape[: len(shape) - len(axes)])] if leading else []
        bound += zip(axes, shape[len(shape) - len(axes):], strict=True)
        for axis, size in bound:
            if size != (int(axis) if axis.isdigit() else sizes.setdefault(axis, size)):
                raise problem
    return sizes
