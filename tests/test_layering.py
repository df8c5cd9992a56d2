"""The design's dependency rules (design.md, "Dependency rules") as import contracts.

The contracts live in pyproject.toml (`[tool.importlinter]`); `lint-imports` checks them over
every import statement of pipeline/, stages/ and schemas/, function-level ones included.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
PACKAGES = ("pipeline", "stages", "schemas")


def _lint_imports(root: Path) -> subprocess.CompletedProcess:
    # --no-cache: the verdict comes from the files as they are, never a cache of older ones
    return subprocess.run([str(LINT_IMPORTS), "--no-cache"], cwd=root, capture_output=True,
                          text=True, timeout=300)


def _contract_names() -> list[str]:
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]
    return [contract["name"] for contract in config["contracts"]]


def _verdicts(output: str) -> dict[str, str]:
    """contract name -> KEPT | BROKEN, from lint-imports' summary (long names wrap)."""
    flat = " ".join(output.split())
    verdicts = {}
    for name in _contract_names():
        for verdict in ("KEPT", "BROKEN"):
            if f"{name} {verdict}" in flat:
                verdicts[name] = verdict
    return verdicts


def test_import_contracts_hold():
    result = _lint_imports(REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    assert set(_verdicts(result.stdout).values()) == {"KEPT"}, result.stdout


# One import per contract that breaks it (and, as far as the rules allow, no other).
PLANTED = {
    "pipeline/_planted_stage.py": "import stages.render\n",
    "pipeline/_planted_generator.py": "import pipeline.synth.bodies\n",
    "stages/_planted_generator.py": "import pipeline.synth\n",
    "pipeline/geometry/_planted.py": "import pipeline.store\n",
    "pipeline/synth/_planted.py": "import pipeline.sources.common\n",
    "stages/_planted_stage.py": "import stages.render\n",
    "schemas/_planted.py": "import stages.common\n",
    "schemas/_planted_library.py": "import pipeline.geometry.rotations\n",
}


def test_each_contract_breaks_on_a_planted_import(tmp_path):
    """Guards against a contract that cannot fail (a module name that matches nothing, a
    wildcard that ignores too much): on a copy of the tree with one forbidden import planted per
    rule, every contract is reported BROKEN."""
    for package in PACKAGES:
        shutil.copytree(REPO / package, tmp_path / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    for path, text in PLANTED.items():
        (tmp_path / path).write_text(text)
    result = _lint_imports(tmp_path)
    assert result.returncode != 0, result.stdout + result.stderr
    verdicts = _verdicts(result.stdout)
    assert verdicts == {name: "BROKEN" for name in _contract_names()}, result.stdout
