"""A fixture build in a temporary project: params.yaml pointing at tmp folders, stages run
through the real `interact` CLI: in this process (`interact`: the CLI's own app, where a
subprocess would add only a second torch import) or as DVC runs them
(`interact_process`, a subprocess: for what only a process shows)."""

from __future__ import annotations

import contextlib
import hashlib
import subprocess
import sys
import traceback
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]


def write_params(folder: Path, **overrides) -> Path:
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    params["data_dir"] = str(folder / "data")
    params["synth"]["bodies_dir"] = str(folder / "bodies")
    params["synth"]["sources_dir"] = str(folder / "sources")
    params["body_models"]["root"] = str(folder / "bodies")
    params["markers"]["cache_dir"] = str(folder / "cache")
    for name in params["sources"]:
        params["sources"][name]["root"] = str(folder / "sources" / name)
    for key, value in overrides.items():
        section, _, field = key.partition(".")
        if field:
            params[section][field] = value
        else:
            params[section] = value
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    return path


def digest(root: Path) -> dict[str, str]:
    """Relative path -> sha256 of every file under ``root``: a folder's contents, to compare."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def interact_process(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """`python -m stages.cli *args` in a subprocess, as DVC runs a stage."""
    res = subprocess.run([sys.executable, "-m", "stages.cli", *args], capture_output=True, text=True,
                         cwd=cwd, env=None)
    return res


def interact(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """`interact *args` run in this process by the CLI's own app (``cwd`` as the working
    folder); exit code, stdout and stderr as `interact` gives them (a crash's traceback in
    stderr)."""
    from typer.testing import CliRunner

    from stages.cli import COMMANDS, build_app

    app = build_app([args[0]] if args[0] in COMMANDS else [] if args[0] == "params" else COMMANDS)
    with contextlib.chdir(cwd):
        res = CliRunner().invoke(app, list(args), prog_name="interact")
    stderr = res.stderr
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        stderr += "".join(traceback.format_exception(res.exception))
    return subprocess.CompletedProcess(["interact", *args], res.exit_code, res.stdout, stderr)


@pytest.fixture(scope="session")
def clean_build(tmp_path_factory) -> Path:
    """synth-bodies + synth-sources (artifacts off) + ingest/resample/align for all sources."""
    folder = tmp_path_factory.mktemp("clean-build")
    params = write_params(folder, **{"synth.artifacts": False, "executor.kind": "serial"})
    steps = [("synth-bodies",), ("synth-sources",)]
    for source in yaml.safe_load(params.read_text())["sources"]:
        steps += [("ingest", "--source", source), ("resample", "--source", source), ("align", "--source", source)]
    for step in steps:
        res = interact(*step, "-p", str(params), cwd=REPO)
        assert res.returncode == 0, f"{step}: {res.stderr[-3000:]}"
    return folder
