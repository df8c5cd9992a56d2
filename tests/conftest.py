"""Shared fixtures. Tests build their own data or read the fixture build of this checkout
(`fixture_build`); nothing comes from the network."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
import uuid
from collections import Counter
from pathlib import Path

import pytest
import yaml
from filelock import FileLock

REPO = Path(__file__).resolve().parents[1]
SHARED_REAL = REPO.parent / "shared" / "real"
REQUIRE_BUILD = "INTERACT_REQUIRE_BUILD"  # set (CI, after `dvc repro`): a fixture_build skip fails
# Session fixtures that build many stages for several modules: their tests share one xdist
# worker, so that `pytest -n auto --dist loadgroup` builds each once. Every other test is
# grouped by its module (a module's fixtures are built once, too).
GROUPED_FIXTURES = ("fixture_build", "clean_build")
# The fixture_build tests of these modules form a second group, handed out last: the worker
# that takes it (once the rest of the suite is done) waits for the first group's build and
# reads it alongside, instead of idling while one worker runs every test of the build.
LATE_BUILD_MODULES = ("tests/stages/test_correct_stages.py",)
LATE_BUILD_GROUP = "fixture_build-late"


if os.environ.get("PYTEST_XDIST_WORKER"):  # one torch thread per xdist worker: -n auto fills the cores
    import torch

    torch.set_num_threads(1)


BUILD_LOG = REPO / ".fixture-build.log"
BUILD_LOCK = REPO / ".fixture-build.lock"  # held by the worker that runs the build
BUILD_DONE = REPO / ".fixture-build.done"  # {"run": test run id, "rc": exit code} of the last build
_build_seconds: list[float] = []
_LOCAL_RUN = uuid.uuid4().hex  # the run id where there is no xdist (one process)


def _run_id(config) -> str:
    """One id for every worker of this test run (xdist's testrunuid), else this process's."""
    return getattr(config, "workerinput", {}).get("testrunuid") or _LOCAL_RUN


def _build_rc(run: str) -> int | None:
    """The exit code of this run's build where a worker already ran it, else None."""
    try:
        done = json.loads(BUILD_DONE.read_text())
    except (OSError, ValueError):
        return None
    return done.get("rc") if done.get("run") == run else None


@pytest.fixture(scope="session")
def fixture_build(request) -> Path:
    """This checkout, with its SYNTHETIC fixture build (data/, metrics/) made by the
    README's main job, `dvc repro` with the default params, the first time a test asks for
    it: DVC rebuilds only what is out of date, so on a built checkout it costs a status
    check. Its output goes to .fixture-build.log. The workers of one run share it: the first
    to ask builds under a file lock, the others wait for it and read its exit code. Skips
    where params.yaml builds the real dataset (the tests never run a real build)."""
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    if not params.get("synthetic"):
        pytest.skip("params.yaml has synthetic: false (a real build); the fixture-build tests need the default params")
    bin_dir = Path(sys.executable).parent
    dvc = shutil.which("dvc", path=str(bin_dir)) or shutil.which("dvc")
    if dvc is None:
        pytest.fail("the fixture build needs DVC: install the project with `pip install -e '.[dev,synth]'`")
    run = _run_id(request.config)
    with FileLock(BUILD_LOCK):
        rc = _build_rc(run)
        if rc is None:
            started = time.perf_counter()
            with BUILD_LOG.open("w") as log:
                env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"}
                rc = subprocess.run([dvc, "repro"], cwd=REPO, env=env, stdout=log,
                                    stderr=subprocess.STDOUT).returncode
            _build_seconds.append(time.perf_counter() - started)
            with BUILD_LOG.open("a") as log:  # the last line, for CI (an xdist worker's summary is not printed)
                log.write(f"fixture build (`dvc repro`): {_build_seconds[-1]:.0f} s, exit {rc}\n")
            BUILD_DONE.write_text(json.dumps({"run": run, "rc": rc}))
    if rc != 0:
        pytest.fail(f"the fixture build `dvc repro` failed (exit {rc}); the end of {BUILD_LOG}:\n"
                    + BUILD_LOG.read_text()[-6000:])
    return REPO


def pytest_terminal_summary(terminalreporter):
    if _build_seconds:
        terminalreporter.write_line(f"fixture build (`dvc repro`, log in {BUILD_LOG.name}): {_build_seconds[0]:.0f} s")


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False  # the order pytest_collection_modifyitems makes is the schedule


def _group(item) -> str:
    names = getattr(item, "fixturenames", ())
    groups = [name for name in GROUPED_FIXTURES if name in names]
    if groups == ["fixture_build"] and item.nodeid.split("::")[0] in LATE_BUILD_MODULES:
        return LATE_BUILD_GROUP
    return groups[0] if groups else item.nodeid.split("::")[0]


def pytest_collection_modifyitems(config, items):
    for item in items:
        item.add_marker(pytest.mark.xdist_group(_group(item)))
    # xdist hands out groups in this order: the fixture build first (its worker runs `dvc
    # repro` while the others take the rest), then the largest groups, the late build group last
    size = Counter(_group(item) for item in items)

    def rank(item):
        group = _group(item)
        return (group == LATE_BUILD_GROUP) - (group == "fixture_build"), -size[group], group

    items.sort(key=rank)
    _niceness["build in this run"] = size["fixture_build"] > 0


# While one worker runs the fixture build, the others run their tests at a lower priority:
# the build (the longest path of the run) then takes the cores it can use, and the tests
# fill the ones it leaves idle (its single-process stages, DVC's bookkeeping between them).
BUILD_NICENESS = 10
_niceness: dict[str, bool] = {}


def pytest_runtest_setup(item):
    if (not os.environ.get("PYTEST_XDIST_WORKER") or not hasattr(os, "nice") or _niceness.get("lowered")
            or not _niceness.get("build in this run") or _group(item) in ("fixture_build", LATE_BUILD_GROUP)
            or _build_rc(_run_id(item.config)) is not None):
        return
    os.nice(BUILD_NICENESS)  # for the rest of this worker's session: a process cannot raise it back
    _niceness["lowered"] = True


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    skipped = report.skipped and not hasattr(report, "wasxfail")  # an expected failure is no skip
    if skipped and os.environ.get(REQUIRE_BUILD) and item.get_closest_marker("fixture_build"):
        report.outcome = "failed"
        report.longrepr = f"{REQUIRE_BUILD} is set, but this fixture_build test skipped: {report.longrepr}"
    return report


@pytest.fixture
def real_dir() -> Path:
    """../shared/real (public samples for tests only); skip when absent, as on a user's machine."""
    if not SHARED_REAL.is_dir():
        pytest.skip("../shared/real is absent (real public samples are not shipped)")
    return SHARED_REAL


@pytest.fixture
def one_torch_thread():
    """One torch thread for the test (a 2-core machine shared with other jobs)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def body_models_root(tmp_path_factory) -> Path:
    """The toolkit's SYNTHETIC SMPL-H / SMPL-X models, written once per test session."""
    from pipeline.synth.bodies import write_body_models

    root = tmp_path_factory.mktemp("synthetic-body-models")
    write_body_models(root)
    return root
