"""Shared fixtures. Tests build their own data or read the fixture build of this checkout
(`repo_build`); nothing comes from the network."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SHARED_REAL = REPO.parent / "shared" / "real"
REQUIRE_BUILD = "INTERACT_REQUIRE_BUILD"  # set (CI, after `dvc repro`): a fixture_build skip fails
# Session fixtures that build many stages for several modules: their tests share one xdist
# worker, so that `pytest -n auto --dist loadgroup` builds each once. Every other test is
# grouped by its module (a module's fixtures are built once, too).
GROUPED_FIXTURES = ("clean_build",)


if os.environ.get("PYTEST_XDIST_WORKER"):  # one torch thread per xdist worker: -n auto fills the cores
    import torch

    torch.set_num_threads(1)


@functools.cache
def repo_build(*stages: str) -> Path | None:
    """This checkout when its SYNTHETIC fixture build (`dvc repro` with the default params)
    holds ``stages`` (DVC stage names, e.g. ``markers@grab``) up to date with everything
    upstream of them (`dvc status --with-deps`); None otherwise (no build, a stale one, or
    the real dataset). Tests that start from built shards copy them from here instead of
    building their own."""
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    dvc = shutil.which("dvc", path=str(Path(sys.executable).parent)) or shutil.which("dvc")
    if not params.get("synthetic") or dvc is None or not (REPO / params["data_dir"]).is_dir():
        return None
    res = subprocess.run([dvc, "status", "--with-deps", *stages], cwd=REPO, capture_output=True, text=True)
    return REPO if res.returncode == 0 and "up to date" in res.stdout else None


def pytest_collection_modifyitems(config, items):
    for item in items:
        groups = [name for name in GROUPED_FIXTURES if name in getattr(item, "fixturenames", ())]
        item.add_marker(pytest.mark.xdist_group(groups[0] if groups else item.nodeid.split("::")[0]))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    if report.skipped and os.environ.get(REQUIRE_BUILD) and item.get_closest_marker("fixture_build"):
        report.outcome = "failed"
        report.longrepr = f"{REQUIRE_BUILD} is set, but this fixture_build test skipped: {report.longrepr}"
    return report


@pytest.fixture
def real_dir() -> Path:
    """../shared/real (public samples for tests only); skip when absent, as on a user's machine."""
    if not SHARED_REAL.is_dir():
        pytest.skip("../shared/real is absent (real public samples are not shipped)")
    return SHARED_REAL


@pytest.fixture(scope="session")
def body_models_root(tmp_path_factory) -> Path:
    """The toolkit's SYNTHETIC SMPL-H / SMPL-X models, written once per test session."""
    from pipeline.synth.bodies import write_body_models

    root = tmp_path_factory.mktemp("synthetic-body-models")
    write_body_models(root)
    return root
