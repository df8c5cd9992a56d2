"""A full disk while a stage writes its output. A tmpfs cannot be mounted without root here,
so the stage runs in a subprocess under a small RLIMIT_FSIZE with SIGXFSZ ignored: every
write past the limit fails in the kernel with EFBIG, as a full disk fails with ENOSPC (both
are `DISK_FULL_ERRNOS`).

Guards: the write error left the stage as a zarr traceback that named no output folder.
Now the stage exits 1 naming the output folder and the error, leaves no temporary folder,
and the previous output is intact; freed, the rerun writes every clip."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys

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
