"""A full disk while a stage writes its output. Without root no tmpfs can be mounted, so the
stage runs in a subprocess under a small RLIMIT_FSIZE with SIGXFSZ ignored: every write past
the limit fails in the kernel with EFBIG, as a full disk fails with ENOSPC (both are
`DISK_FULL_ERRNOS`). As root (and where mount works), a second test fills a real small tmpfs.

Guards: the write error left the stage as a zarr traceback that named no output folder.
Now the stage exits 1 naming the output folder and the error, leaves no temporary folder,
and the previous output is intact; freed, the rerun writes every clip."""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests.faults.conftest import (
    N_SEQ,
    SOURCE,
    copy_output,
    fault_params,
    ledger,
    run_stage,
    stage_output,
)
from tests.stages.conftest import REPO, digest

FILE_SIZE_LIMIT = 2000  # bytes: below the stage's larger chunks, above its small metadata files


def _small_file_size_limit() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write then fails with EFBIG instead of killing
    resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_SIZE_LIMIT, FILE_SIZE_LIMIT))


@pytest.mark.slow
def test_a_full_disk_names_the_output_and_keeps_the_previous_one(chain, tmp_path, body_models_root):
    params = fault_params(tmp_path, body_models_root)
    src = stage_output(chain, "ingest")
    out = copy_output(chain, "resample", tmp_path / "resample")  # the previous run's output
    before = digest(out)
    res = subprocess.run([sys.executable, "-m", "stages.cli", "resample", "--source", SOURCE, "--in", str(src),
                          "--out", str(out), "-p", str(params)], capture_output=True, text=True, cwd=REPO,
                         env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}, preexec_fn=_small_file_size_limit,
                         timeout=300)
    assert res.returncode == 1, res.stderr[-3000:]
    text = " ".join(res.stderr.split())
    assert f"{out}: the stage's output could not be written: File too large" in text, text[-3000:]
    assert "Nothing was written (the previous output there is kept)" in text and "Traceback" not in text
    assert digest(out) == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".resample")) == []
    res = run_stage("resample", params, src, out)  # space again
    assert res.returncode == 0, res.stderr[-3000:]
    reader, rejects = ledger(src, out)
    assert reader.manifest().n_sequences == N_SEQ and not rejects


@pytest.fixture
def small_tmpfs(tmp_path):
    """mount(size): a tmpfs of ``size`` bytes mounted at tmp_path/disk (root only; skips
    elsewhere), unmounted after the test."""
    mounted: list[Path] = []

    def mount(size: int) -> Path:
        if os.geteuid() != 0 or shutil.which("mount") is None:
            pytest.skip("mounting a tmpfs needs root")
        disk = tmp_path / "disk"
        disk.mkdir()
        res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(disk)], capture_output=True,
                             text=True)
        if res.returncode != 0:
            pytest.skip(f"mount -t tmpfs failed here: {res.stderr.strip()}")
        mounted.append(disk)
        return disk

    yield mount
    for disk in mounted:
        subprocess.run(["umount", str(disk)], check=True)


def test_a_full_tmpfs_names_the_output_and_keeps_the_previous_one(chain, tmp_path, body_models_root, small_tmpfs):
    params = fault_params(tmp_path, body_models_root)
    src = stage_output(chain, "ingest")
    previous = stage_output(chain, "resample")
    size = sum(p.stat().st_size for p in previous.rglob("*") if p.is_file())
    disk = small_tmpfs(4 * size + (1 << 20))
    out = Path(shutil.copytree(previous, disk / "resample"))
    free = os.statvfs(disk)
    (disk / "filler").write_bytes(bytes(free.f_bavail * free.f_frsize - 16 * 1024))  # 16 KB left
    before = digest(out)
    res = run_stage("resample", params, src, out)
    assert res.returncode == 1, res.stderr[-3000:]
    text = " ".join(res.stderr.split())
    assert f"{out}: the stage's output could not be written: No space left on device" in text, text[-3000:]
    assert "Nothing was written (the previous output there is kept)" in text and "Traceback" not in text
    assert digest(out) == before and sorted(p.name for p in disk.iterdir()) == ["filler", "resample"]
