from __future__ import annotations

import os
import pickle

import joblib
import numpy as np
import pytest

from pipeline.io.safe_pickle import UnsafePickleError, load_npz, load_pickle


class _Payload:
    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_arrays_dicts_and_joblib_load(tmp_path):
    np.savez(tmp_path / "g.npz", body=np.array({"params": {"transl": np.ones((5, 3))}}, dtype=object),
             framerate=np.array(120.0))
    data = load_npz(tmp_path / "g.npz")
    assert data["body"]["params"]["transl"].shape == (5, 3) and float(data["framerate"]) == 120.0
    for compress in (0, 3):
        joblib.dump({0: {"trans": np.arange(12.0).reshape(4, 3)}}, tmp_path / "o.p", compress=compress)
        assert load_pickle(tmp_path / "o.p")[0]["trans"].sum() == 66.0
    with open(tmp_path / "x.pkl", "wb") as f:
        pickle.dump({"a": np.arange(3), "b": [np.float32(2.0)], "c": (1, "x")}, f, protocol=2)
    assert load_pickle(tmp_path / "x.pkl")["c"] == (1, "x")


@pytest.mark.parametrize("kind", ["pkl", "joblib", "npz"])
def test_malicious_payload_is_refused_and_never_runs(tmp_path, kind):
    marker = tmp_path / "pwned"
    path = tmp_path / f"evil.{kind}"
    if kind == "pkl":
        path.write_bytes(pickle.dumps({"x": _Payload(str(marker))}))
        load = load_pickle
    elif kind == "joblib":
        joblib.dump({"x": _Payload(str(marker))}, path)
        load = load_pickle
    else:
        np.savez(path, body=np.array([_Payload(str(marker))], dtype=object))
        load = load_npz
    with pytest.raises(UnsafePickleError, match=r"refused to unpickle global '(posix|os)\.system'") as err:
        load(path)
    assert str(path) in str(err.value)
    assert not marker.exists()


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
    path.write_bytes(pickle.dumps({"v_template": _Payload(str(marker))}, protocol=2))
    with pytest.raises(UnsafePickleError, match=r"'(posix|os)\.system'"):
        load_pickle(path, body_model=True)
    assert not marker.exists()
