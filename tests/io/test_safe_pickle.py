from __future__ import annotations

import json
import os
import pickle
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import joblib
import numpy as np
import pytest
from packaging.version import Version

from pipeline.io.safe_pickle import UnsafePickleError, load_npz, load_pickle
from tests.io.crafted_files import (
    CRAFTED,
    LEGITIMATE,
    Payload,
    crafted_files,
    legitimate_files,
    load,
    same,
)


def test_protocol_2_pickle_of_builtin_containers(tmp_path):
    with open(tmp_path / "x.pkl", "wb") as f:
        pickle.dump({"a": np.arange(3), "b": [np.float32(2.0)], "c": (1, "x"), "d": {1, 2}}, f, protocol=2)
    value = load_pickle(tmp_path / "x.pkl")
    assert value["c"] == (1, "x") and value["d"] == {1, 2} and value["b"] == [np.float32(2.0)]


@pytest.mark.parametrize("name", CRAFTED)
def test_malicious_payload_is_refused_and_never_runs(tmp_path, name):
    """Guards issue 11 (2): an object array inside a joblib file was unpickled by joblib < 1.6
    with a plain ``pickle.load`` and ran its payload (see the lowest-versions test below)."""
    marker = tmp_path / "pwned"
    path, body_model = crafted_files(tmp_path, marker)[name]
    with pytest.raises(UnsafePickleError, match=r"refused to unpickle global '(posix|os)\.system'") as err:
        load(path, body_model)
    assert str(path) in str(err.value)
    assert not marker.exists()


@pytest.mark.parametrize("name", LEGITIMATE)
def test_legitimate_files_load_as_written(tmp_path, name):
    path, value = legitimate_files(tmp_path)[name]
    assert same(load(path), value)


def test_truncated_and_not_an_archive(tmp_path):
    good = tmp_path / "x.pkl"
    good.write_bytes(pickle.dumps({"a": np.arange(100.0)}, protocol=4))
    cut = tmp_path / "cut.pkl"
    cut.write_bytes(good.read_bytes()[:-40])
    with pytest.raises(pickle.UnpicklingError, match=str(cut)):
        load_pickle(cut)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable .npz"):
        load_npz(tmp_path / "bad.npz")


def _joblib_wrapper_pickle(shape, dtype) -> bytes:
    """A pickled joblib array wrapper claiming ``shape`` and ``dtype``, followed (as joblib
    writes it) by a zero padding length and 16 data bytes."""
    wrapper = joblib.numpy_pickle.NumpyArrayWrapper(np.ndarray, shape, "C", dtype)
    stream = pickle.dumps(wrapper, protocol=2)
    assert stream.endswith(b"b.")  # BUILD of the wrapper, then STOP: the data goes between
    return stream[:-1] + bytes(17) + b"."


def test_joblib_array_claiming_more_data_than_the_file_holds(tmp_path):
    """A wrapper's shape is read from the file: 8 TB claimed, 16 bytes present, an error naming
    the file (not a MemoryError, not an 8 TB allocation)."""
    path = tmp_path / "huge.p"
    path.write_bytes(_joblib_wrapper_pickle((10**12,), np.dtype("f8")))
    with pytest.raises(pickle.UnpicklingError, match=rf"{path}: .*file ends inside an array's data"):
        load_pickle(path)
    path.write_bytes(_joblib_wrapper_pickle((2,), "f8"))
    with pytest.raises(pickle.UnpicklingError, match=rf"{path}: .*joblib array with dtype 'f8'.*expected a numpy dtype"):
        load_pickle(path)
    path.write_bytes(_joblib_wrapper_pickle((2,), np.dtype("f8")))
    assert load_pickle(path).tolist() == [0.0, 0.0]


@pytest.mark.filterwarnings("ignore:The file .* joblib version less than 0.10")
def test_joblib_cut_inside_an_array_and_old_format(tmp_path):
    good, cut = tmp_path / "good.p", tmp_path / "cut.p"
    joblib.dump({0: {"trans": np.arange(3000.0)}}, good)
    cut.write_bytes(good.read_bytes()[:2000])
    with pytest.raises(pickle.UnpicklingError, match=rf"{cut}: .*file ends inside an array's data"):
        load_pickle(cut)
    old = tmp_path / "old.pkl"
    old.write_bytes(b"ZF0x00000000000000" + bytes(32))  # joblib < 0.10's zfile prefix
    with pytest.raises(pickle.UnpicklingError, match=rf"{old}: a joblib < 0.10 file"):
        load_pickle(old)


def _chumpy_like_pickle() -> bytes:
    """Protocol-2 bytes of {'v': <chumpy.ch.Ch with x>}, written by hand (chumpy is not installed)."""
    x = pickle.dumps(np.arange(6.0).reshape(2, 3), protocol=2)
    assert x.startswith(b"\x80\x02") and x.endswith(b".")
    return (b"\x80\x02}X\x01\x00\x00\x00v" + b"cchumpy.ch\nCh\n)\x81}X\x01\x00\x00\x00x"
            + x[2:-1] + b"sbs.")


def test_chumpy_arrays_only_in_body_model_mode(tmp_path):
    path = tmp_path / "model.pkl"
    path.write_bytes(_chumpy_like_pickle())
    with pytest.raises(UnsafePickleError, match=r"refused to unpickle global 'chumpy.ch.Ch'"):
        load_pickle(path)
    value = load_pickle(path, body_model=True)["v"]
    assert type(value) is np.ndarray and value.shape == (2, 3) and value.sum() == 15.0


def test_body_model_mode_still_refuses_other_globals(tmp_path):
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps({"v_template": Payload(str(marker))}, protocol=2))
    with pytest.raises(UnsafePickleError, match=r"'(posix|os)\.system'"):
        load_pickle(path, body_model=True)
    assert not marker.exists()


REPO = Path(__file__).resolve().parents[2]
# what pip prints when it cannot reach an index (as opposed to a version it cannot find)
UNREACHABLE = ("NewConnectionError", "Failed to establish a new connection", "Network is unreachable",
               "Temporary failure in name resolution", "ConnectTimeout", "ProxyError", "SSLError")


def _lowest_allowed(name: str) -> str:
    """The ``>=`` bound of ``name`` in pyproject's dependencies (the lowest version it allows)."""
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    (spec,) = [d for d in deps if re.match(rf"{name}\b", d)]
    found = re.search(r">=\s*([0-9][0-9.]*)", spec)
    assert found, f"pyproject's {spec!r} names no lowest version"
    return found.group(1)


@pytest.mark.parametrize("libraries", [
    pytest.param(("joblib",), id="joblib"),  # about 4 s: a small wheel
    pytest.param(("joblib", "numpy"), id="joblib+numpy", marks=pytest.mark.slow),  # about 10 s
])
def test_crafted_files_run_nothing_under_the_lowest_allowed_versions(tmp_path, libraries):
    """Guards issue 11 (2): under joblib 1.5.0 (allowed by pyproject's ``joblib>=1.3``), an
    object array in a joblib file was read with a plain ``pickle.load`` and a crafted OMOMO
    file ran its payload. The lowest versions pyproject allows are installed into a temporary
    target; a subprocess with it first on PYTHONPATH writes the files with them and loads them."""
    pins = {name: _lowest_allowed(name) for name in libraries}
    target = tmp_path / "site"
    pip = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--only-binary", ":all:",
         "--retries", "1", "--timeout", "30", "--target", str(target),
         *(f"{name}=={version}" for name, version in pins.items())],
        capture_output=True, text=True, timeout=600,
    )
    if pip.returncode != 0:
        unreachable = [line for line in pip.stderr.splitlines() if any(s in line for s in UNREACHABLE)]
        if unreachable:
            pytest.skip(f"pip cannot reach the package index to install {pins} into a temporary "
                        f"target: {unreachable[-1].strip()}")
        pytest.fail(f"pip install {pins} failed:\n{pip.stderr}")
    paths = [str(target), str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])]
    run = subprocess.run(
        [sys.executable, str(REPO / "tests" / "io" / "crafted_files.py"), str(tmp_path / "files")],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(paths)}, cwd=tmp_path,
        capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    for name, version in pins.items():  # the subprocess ran the versions installed for it
        assert Version(report[name]["version"]) == Version(version), report[name]
        assert Path(report[name]["file"]).is_relative_to(target), report[name]
    assert not report["marker_created"], report["crafted"]
    for name in CRAFTED:
        outcome = report["crafted"][name]
        assert outcome["refused"], (name, outcome)
        assert outcome["global"] in ("posix.system", "os.system") and outcome["file"] in outcome["error"]
    assert report["legitimate"] == dict.fromkeys(LEGITIMATE, "same")
