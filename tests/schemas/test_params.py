from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from schemas.params import SOURCE_NAMES, ParamsError, load_params

REPO = Path(__file__).resolve().parents[2]


def default_params() -> dict:
    return yaml.safe_load((REPO / "params.yaml").read_text())


def test_repo_params_are_valid():
    p = load_params(REPO / "params.yaml")
    assert set(p.sources) == set(SOURCE_NAMES)
    assert p.task == "t2i" and p.executor.workers >= 1


def _with(tmp_path: Path, edit) -> Path:
    raw = default_params()
    edit(raw)
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


BAD = {
    "misspelt key": (lambda p: p["synth"].update(scal=2), r"unknown key 'synth.scal' \(value 2\); allowed keys here: scale, seed"),
    "unknown top key": (lambda p: p.update(sead=1), r"unknown key 'sead'"),
    "wrong type": (lambda p: p["executor"].update(workers="many"), r"'executor.workers' = 'many' is not allowed: .*integer"),
    "out of range": (lambda p: p["synth"].update(scale=0), r"'synth.scale' = 0 is not allowed: .*greater than or equal to 1"),
    "bad choice": (lambda p: p.update(task="h2x"), r"'task' = 'h2x' is not allowed: .*'t2i'"),
    "unknown source": (lambda p: p["sources"].update(grabb={"root": "x"}), r"unknown source 'grabb'; allowed: grab"),
    "source key misspelt": (lambda p: p["sources"]["grab"].update(rot="x"), r"unknown key 'sources.grab.rot'.*allowed keys here: root"),
    "missing section": (lambda p: p.pop("body_models"), r"missing key 'body_models'"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_params_message_names_key_value_and_allowed(tmp_path, case):
    edit, pattern = BAD[case]
    path = _with(tmp_path, edit)
    with pytest.raises(ParamsError, match=pattern):
        load_params(path)


@pytest.mark.parametrize("case", ["misspelt key", "wrong type", "out of range"])
def test_cli_exits_2_before_any_work(tmp_path, case):
    edit, pattern = BAD[case]
    path = _with(tmp_path, edit)
    res = subprocess.run([sys.executable, "-m", "stages.cli", "params", "check", "-p", str(path)],
                         capture_output=True, text=True, cwd=REPO)
    assert res.returncode == 2, res.stderr
    assert "error:" in res.stderr and str(path) in res.stderr


def test_not_yaml_and_missing_file(tmp_path):
    bad = tmp_path / "params.yaml"
    bad.write_text("sources: [unclosed\n")
    with pytest.raises(ParamsError, match="not valid YAML"):
        load_params(bad)
    with pytest.raises(ParamsError, match="no params file"):
        load_params(tmp_path / "absent.yaml")
