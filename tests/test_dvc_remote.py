"""Sharing a build through a DVC remote (README, "sharing builds"), with the real `dvc` and
`git` CLIs and a local-folder remote: a small DVC project in a temporary folder whose two
stages write SYNTHETIC shards with the toolkit's own writer (`pipeline.store.StageWriter`);
`dvc repro` and `dvc push` in one clone, `git clone` and `dvc pull` into a fresh one give
the same bytes, and the fresh clone's `dvc repro` runs nothing; `dvc pull release` in
another clone gives the release alone."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DVC = shutil.which("dvc", path=str(Path(sys.executable).parent)) or shutil.which("dvc")

pytestmark = pytest.mark.slow

# Stage "markers" writes random SYNTHETIC clips; stage "release" re-writes them as the
# release. Each run appends its stage's name to $RUNS_LOG (outside the clones), so that a
# stage that ran in a clone is seen.
SHARDS_PY = '''
import os, sys
from pathlib import Path
import numpy as np
import yaml
from pipeline.store import StageReader, StageWriter

stage, out = sys.argv[1], Path(sys.argv[2])
with open(os.environ["RUNS_LOG"], "a") as log:
    log.write(stage + "\\n")
seed = yaml.safe_load(open("params.yaml"))["seed"]
with StageWriter(out, stage, "grab", synthetic=True) as writer:
    if stage == "markers":
        rng = np.random.default_rng(seed)
        clips = []
        for i in range(3):
            n = 20 + 5 * i
            row = dict(seq_id=f"grab/s{i}_mug_lift", source="grab", subject=f"s{i}", object="mug",
                       gender="male", body_model="smplx", fps=30.0, n_frames=n, text=["SYNTHETIC"])
            clips.append((row, {"body/transl": rng.standard_normal((n, 3)).astype(np.float32)},
                          {"betas": rng.standard_normal(16).astype(np.float32)}))
    else:
        reader = StageReader(sys.argv[3])
        clips = [({k: v for k, v in reader.row(s).items() if k not in ("frame_start", "frame_stop")},
                  reader.frames(s), {}) for s in reader.seq_ids]
    writer.n_input = len(clips)
    for row, frames, statics in clips:
        writer.add_sequence(row, frames, statics)
'''

DVC_YAML = '''stages:
  markers:
    cmd: python shards.py markers data/markers/grab
    deps: [shards.py]
    params: [seed]
    outs: [data/markers/grab]
  release:
    cmd: python shards.py release data/release/InterAct data/markers/grab
    deps: [shards.py, data/markers/grab]
    outs: [data/release/InterAct]
'''


def _env(tmp: Path) -> dict[str, str]:
    return {**os.environ, "RUNS_LOG": str(tmp / "runs.log"), "DVC_NO_ANALYTICS": "1",
            "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
            "PYTHONPATH": str(REPO), "GIT_AUTHOR_NAME": "test", "GIT_AUTHOR_EMAIL": "test@example.com",
            "GIT_COMMITTER_NAME": "test", "GIT_COMMITTER_EMAIL": "test@example.com", "GIT_CONFIG_GLOBAL": os.devnull}


def _sh(*cmd: str, cwd: Path, env: dict[str, str]) -> str:
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, f"{' '.join(cmd)} in {cwd}: {res.stdout[-2000:]}{res.stderr[-2000:]}"
    return res.stdout + res.stderr


def _files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.skipif(DVC is None or shutil.which("git") is None, reason="needs the dvc and git CLIs")
def test_push_from_one_clone_and_pull_into_a_fresh_one_gives_the_release_without_recomputing(tmp_path):
    env = _env(tmp_path)
    origin, remote, fresh = tmp_path / "origin", tmp_path / "remote", tmp_path / "fresh"
    origin.mkdir()
    (origin / "shards.py").write_text(SHARDS_PY)
    (origin / "dvc.yaml").write_text(DVC_YAML)
    (origin / "params.yaml").write_text("seed: 7\n")
    _sh("git", "init", "-q", cwd=origin, env=env)
    _sh(DVC, "init", "-q", cwd=origin, env=env)
    _sh(DVC, "remote", "add", "-d", "shared", str(remote), cwd=origin, env=env)
    _sh(DVC, "repro", cwd=origin, env=env)
    assert (tmp_path / "runs.log").read_text().split() == ["markers", "release"]
    _sh("git", "add", "-A", cwd=origin, env=env)  # in the temporary project only
    _sh("git", "commit", "-q", "-m", "fixture build", cwd=origin, env=env)
    _sh(DVC, "push", cwd=origin, env=env)
    assert any(p.is_file() for p in remote.rglob("*")), "dvc push wrote nothing to the remote folder"

    _sh("git", "clone", "-q", str(origin), str(fresh), cwd=tmp_path, env=env)
    # git carries dvc.lock (and DVC's .gitignore files under data/), not the data
    assert not (fresh / "data" / "release" / "InterAct").exists() and not (fresh / "data" / "markers" / "grab").exists()
    _sh(DVC, "pull", cwd=fresh, env=env)
    built = _files(origin / "data" / "release" / "InterAct")
    assert any(name.startswith("frames.zarr/") for name in built) and "sequences.parquet" in built
    assert _files(fresh / "data" / "release" / "InterAct") == built
    assert _files(fresh / "data" / "markers" / "grab") == _files(origin / "data" / "markers" / "grab")
    assert "up to date" in _sh(DVC, "status", cwd=fresh, env=env)
    _sh(DVC, "repro", cwd=fresh, env=env)
    assert (tmp_path / "runs.log").read_text().split() == ["markers", "release"]  # nothing ran in the clone
    only = tmp_path / "release-only"  # `dvc pull release`: the outputs of that stage alone
    _sh("git", "clone", "-q", str(origin), str(only), cwd=tmp_path, env=env)
    _sh(DVC, "pull", "release", cwd=only, env=env)
    assert _files(only / "data" / "release" / "InterAct") == built
    assert not (only / "data" / "markers" / "grab").exists()
