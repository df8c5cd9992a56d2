"""The native writers share no code with the readers (design.md: independence)."""

from __future__ import annotations

import ast
from pathlib import Path

import pipeline.synth.native as native

FORBIDDEN = ("pipeline.sources", "pipeline.geometry")


def test_writers_import_nothing_from_the_readers_or_geometry():
    modules = sorted(Path(native.__file__).parent.glob("*.py"))
    assert len(modules) >= 8
    for path in modules:
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
            for name in names:
                assert not name.startswith(FORBIDDEN), f"{path.name} imports {name}"
