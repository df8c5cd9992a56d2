"""Two builds compared by their lock files (`interact dag compare`), on two small DVC projects
built by the real `dvc repro`: a stage that writes the same bytes from the same inputs, and
one that writes random bytes (a nondeterministic stage)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pipeline.dag.locks import compare_builds, locked_entries
from stages.dag_cmd import app

DVC = shutil.which("dvc", path=str(Path(sys.executable).parent)) or shutil.which("dvc")

STAGES = '''stages:
  clips:
    cmd: python -c "import pathlib; pathlib.Path('data').mkdir(exist_ok=True); pathlib.Path('data/clips.txt').write_text('SYNTHETIC ' * 3)"
    outs: [data/clips.txt]
  noise:
    cmd: python -c "import os, pathlib; pathlib.Path('data/noise.bin').write_bytes(os.urandom(16))"
    deps: [data/clips.txt]
    outs: [data/noise.bin]
  release:
    cmd: python -c "import pathlib; pathlib.Path('data/release.txt').write_text(pathlib.Path('data/noise.bin').read_bytes().hex())"
    deps: [data/noise.bin]
    outs: [data/release.txt]
'''


def _built(folder: Path) -> Path:
    folder.mkdir()
    (folder / "dvc.yaml").write_text(STAGES)
    for cmd in ([DVC, "init", "--no-scm", "-q"], [DVC, "repro", "-q"]):
        res = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stdout + res.stderr
    return folder


@pytest.fixture(scope="module")
def two_builds(tmp_path_factory) -> tuple[Path, Path]:
    if DVC is None:
        pytest.skip("needs the dvc CLI (pip install -e '.[dev]')")
    tmp = tmp_path_factory.mktemp("builds")
    return _built(tmp / "first"), _built(tmp / "second")


def test_outputs_are_compared_by_hash_and_a_nondeterministic_stage_is_found(two_builds):
    first, second = two_builds
    outs = locked_entries(first)
    assert sorted(k[1:] for k in outs) == [("clips", "data/clips.txt"), ("noise", "data/noise.bin"),
                                           ("release", "data/release.txt")]
    result = compare_builds(first, second)
    assert [e.stage for e in result.same] == ["clips"]
    assert result.differing_stages() == ["noise", "release"]
    # noise made other bytes from the same inputs; release only followed it
    assert result.from_same_inputs == {"noise"}
    assert compare_builds(first, first).differ == []


def test_a_stage_whose_params_differ_is_not_called_nondeterministic(two_builds, tmp_path):
    first, _ = two_builds
    other = tmp_path / "other"
    shutil.copytree(first, other)
    lock = other / "dvc.lock"
    # the lock as DVC writes it for a stage with `params: [seed]` run at another value
    text = lock.read_text().replace("  noise:\n", "  noise:\n    params:\n      params.yaml:\n        seed: 1\n", 1)
    lock.write_text(text.replace(locked_entries(first)[("dvc.lock", "noise", "data/noise.bin")].hash, "0" * 32))
    result = compare_builds(first, other)
    assert result.differing_stages() == ["noise"] and result.from_same_inputs == set()


def test_the_command_names_the_differing_stages_and_honours_allow(two_builds):
    first, second = two_builds
    res = CliRunner().invoke(app, ["compare", str(second), "--root", str(first)])
    assert res.exit_code == 1, res.output
    assert "1 of 3 outputs of 3 stages hash the same" in res.output
    assert "differs: noise data/noise.bin from the same inputs" in res.output
    assert "2 stages differ between the two builds: noise, release" in res.output
    ok = CliRunner().invoke(app, ["compare", str(second), "--root", str(first), "--allow", "noise",
                                  "--allow", "release"])
    assert ok.exit_code == 0 and "the two builds agree (allowed to differ: noise, release)" in ok.output


def test_a_lock_file_dvc_would_not_read_is_named(tmp_path):
    (tmp_path / "dvc.yaml").write_text(STAGES)
    (tmp_path / "dvc.lock").write_text("schema: '2.0'\nstages: [clips]\n")
    with pytest.raises(ValueError, match=r"dvc.lock: field 'stages': expected a mapping"):
        locked_entries(tmp_path)
    res = CliRunner().invoke(app, ["compare", str(tmp_path), "--root", str(tmp_path)])
    assert res.exit_code == 1 and "dvc.lock" in res.output
